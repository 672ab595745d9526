//! SVG documents rendered into a `String`, and atomic file writes.

use super::{PlotError, SCALE};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Render an SVG of `size` display pixels into a string. Drawing happens on a canvas [`SCALE`]
/// times larger (plotters' backend coordinates are whole pixels, so this keeps curves smooth) and
/// the document's `width`/`height` are set back to `size`, keeping the larger `viewBox`.
pub fn render_svg<F>(size: (u32, u32), draw: F) -> Result<String, PlotError>
where
    F: FnOnce(&DrawingArea<SVGBackend<'_>, Shift>) -> Result<(), PlotError>,
{
    let canvas = (size.0 * SCALE, size.1 * SCALE);
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, canvas).into_drawing_area();
        root.fill(&WHITE).map_err(super::draw_err)?;
        draw(&root)?;
        root.present().map_err(super::draw_err)?;
    }
    let from = format!("width=\"{}\" height=\"{}\"", canvas.0, canvas.1);
    let to = format!("width=\"{}\" height=\"{}\"", size.0, size.1);
    Ok(buf.replacen(&from, &to, 1))
}

/// Check, before a long computation, that [`write_atomic`] will be able to write `path`: its
/// folder exists and accepts a new file (a probe temp file is created and removed).
pub fn check_writable(path: &Path) -> Result<(), PlotError> {
    let name = path
        .file_name()
        .ok_or_else(|| PlotError::Input(format!("{}: not a file name", path.display())))?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let probe = dir.join(format!(".{}.tmp", name.to_string_lossy()));
    std::fs::write(&probe, b"").map_err(|e| PlotError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    })?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// Write `contents` to `path` atomically: a temporary file in the same directory, then a rename,
/// so an existing file is never left half-written.
pub fn write_atomic(path: &Path, contents: impl AsRef<[u8]>) -> Result<(), PlotError> {
    let io = |e: std::io::Error| PlotError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    };
    let name = path
        .file_name()
        .ok_or_else(|| PlotError::Input(format!("{}: not a file name", path.display())))?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let tmp = dir.join(format!(".{}.tmp", name.to_string_lossy()));
    if let Err(e) = std::fs::write(&tmp, contents) {
        let _ = std::fs::remove_file(&tmp);
        return Err(io(e));
    }
    if let Err(e) = std::fs::rename(&tmp, path) {
        let _ = std::fs::remove_file(&tmp);
        return Err(io(e));
    }
    Ok(())
}
