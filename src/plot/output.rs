//! SVG documents rendered into a `String`, and atomic file writes (through [`crate::io`]).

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

/// Check, before a long computation, that [`write_atomic`] will be able to write `path`: it is
/// not a folder and its nearest existing folder accepts a new file ([`crate::io::check_writable`]).
pub fn check_writable(path: &Path) -> Result<(), PlotError> {
    crate::io::check_writable(path).map_err(super::io_err)
}

/// Write `contents` to `path` all-or-nothing ([`crate::io::write_file`]): a uniquely named
/// temporary file, then a rename, so an existing file is never left half-written and concurrent
/// writers never collide.
pub fn write_atomic(path: &Path, contents: impl AsRef<[u8]>) -> Result<(), PlotError> {
    crate::io::write_file(path, contents.as_ref()).map_err(super::io_err)
}
