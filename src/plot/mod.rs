//! All drawing: the lecture's figures as SVG, through plotters' SVG backend. This module reads the
//! analysis ([`crate::analysis`], [`crate::analysis::region`]) and the demos ([`crate::blowup`]);
//! it never computes a stability property itself.
//!
//! * [`region`] — stability and monotonicity region figures.
//! * [`lines`] — the blow-up and oscillation demos.
//! * [`study`] — convergence and work-precision figures.
//! * [`adaptive`] — the adaptive study: constant, stability-based and adaptive Δt compared.
//! * [`tvd`] — RK3 against TVD-RK3 on a nonlinear problem.
//! * [`zero_stability`] — Forward Euler on a rotation: unstable at fixed Δt, yet convergent.
//! * [`energy`] — the energy study (symplectic methods against RK4) and Wright's varying-Δt
//!   instability.
//! * [`output`] — SVG to a `String`, atomic writes.
//!
//! Text uses plotters' naive font (a `<text>` element with a generic family), so no font file or
//! system library is needed to build or to render. Colours are the Okabe–Ito palette, safe for
//! colour-blind readers and distinguishable in greyscale print together with the dash patterns.
//! Output is deterministic: whole-pixel coordinates on a [`SCALE`]× canvas, fixed number formats,
//! and no hash-map iteration.
//!
//! ```
//! let svg = stepwise::plot::render_figure("stability-forward-euler.svg").unwrap();
//! assert!(svg.contains("Forward Euler"));
//! ```

pub mod adaptive;
pub mod energy;
pub mod lines;
pub mod output;
pub mod region;
pub mod study;
pub mod tvd;
pub mod zero_stability;

pub use output::{check_writable, render_svg, write_atomic};

use crate::scheme::{Scheme, SchemeId};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::{Path, PathBuf};

/// The canvas is this many times the displayed size (plotters draws on whole pixels).
pub const SCALE: u32 = 2;

/// A drawing or output failure.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PlotError {
    /// Plotters reported a drawing error.
    #[error("drawing failed: {0}")]
    Draw(String),
    /// A file could not be written.
    #[error("{path}: {message}")]
    Io {
        /// The path involved.
        path: String,
        /// What went wrong.
        message: String,
    },
    /// Invalid input (ranges, resolution, unknown figure).
    #[error("{0}")]
    Input(String),
}

pub(crate) fn draw_err<E: std::fmt::Display>(e: E) -> PlotError {
    PlotError::Draw(e.to_string())
}

/// The Okabe–Ito palette (without yellow, which is too light on white): blue, vermillion, bluish
/// green, reddish purple, orange, sky blue, black.
pub const PALETTE: [RGBColor; 7] = [
    RGBColor(0x00, 0x72, 0xB2),
    RGBColor(0xD5, 0x5E, 0x00),
    RGBColor(0x00, 0x9E, 0x73),
    RGBColor(0xCC, 0x79, 0xA7),
    RGBColor(0xE6, 0x9F, 0x00),
    RGBColor(0x56, 0xB4, 0xE9),
    RGBColor(0x00, 0x00, 0x00),
];

/// Colours for the series after two rounds of [`PALETTE`] (solid, then dashed), so that no
/// two of the first 16 series look alike: brown and mid grey, dashed.
const EXTRA: [RGBColor; 2] = [RGBColor(0x8C, 0x56, 0x1A), RGBColor(0x66, 0x66, 0x66)];

/// Series `k`'s colour and whether it is dashed (after the palette runs out, and for repeats).
pub fn series_style(k: usize) -> (RGBColor, bool) {
    let n = PALETTE.len();
    if k < 2 * n {
        (PALETTE[k % n], k >= n)
    } else {
        (EXTRA[(k - 2 * n) % EXTRA.len()], true)
    }
}

/// Grid and frame greys.
pub(crate) const GRID: RGBColor = RGBColor(0xE4, 0xE4, 0xE4);
pub(crate) const AXIS: RGBColor = RGBColor(0x80, 0x80, 0x80);

/// Font family of every label (a generic family: the viewer picks its sans-serif font).
pub(crate) const FONT: &str = "sans-serif";

/// A display size scaled to the canvas.
pub(crate) fn px(v: u32) -> u32 {
    v * SCALE
}

/// A display size scaled to the canvas, signed.
pub(crate) fn pxi(v: i32) -> i32 {
    v * SCALE as i32
}

/// A text style of `size` display pixels.
pub(crate) fn text(size: u32) -> TextStyle<'static> {
    TextStyle::from((FONT, px(size) as f64).into_font())
}

/// Space above a chart's plotting area (display pixels).
pub(crate) const MARGIN_TOP: u32 = 12;
/// Space right of a chart's plotting area (display pixels).
pub(crate) const MARGIN_RIGHT: u32 = 20;
/// Height of the x-axis label area (display pixels).
pub(crate) const X_LABEL: u32 = 50;

/// A chart on the SVG backend with two `f64` axes.
pub(crate) type Chart<'a, 'b> = ChartContext<
    'a,
    SVGBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// A chart in `area` over `x × y` with the house margins and a y-label area `y_label` wide.
pub(crate) fn chart_on<'a, 'b>(
    area: &'a DrawingArea<SVGBackend<'b>, Shift>,
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
    y_label: u32,
) -> Result<Chart<'a, 'b>, PlotError> {
    ChartBuilder::on(area)
        .margin_top(px(MARGIN_TOP))
        .margin_right(px(MARGIN_RIGHT))
        .x_label_area_size(px(X_LABEL))
        .y_label_area_size(px(y_label))
        .build_cartesian_2d(x, y)
        .map_err(draw_err)
}

/// The house style of every chart's mesh, as one call in the builder chain: tick-label and
/// axis-description sizes, the axis descriptions, no minor grid, `grid` for the major grid.
pub(crate) trait HouseMesh {
    /// Apply the house style.
    fn house(&mut self, x_desc: &str, y_desc: &str, grid: ShapeStyle) -> &mut Self;
}

impl<X: plotters::coord::ranged1d::Ranged, Y: plotters::coord::ranged1d::Ranged, DB: DrawingBackend>
    HouseMesh for plotters::chart::MeshStyle<'_, '_, X, Y, DB>
{
    fn house(&mut self, x_desc: &str, y_desc: &str, grid: ShapeStyle) -> &mut Self {
        self.label_style(text(13))
            .axis_desc_style(text(15))
            .x_desc(x_desc)
            .y_desc(y_desc)
            .light_line_style(WHITE.mix(0.0))
            .bold_line_style(grid)
            .axis_style(AXIS.stroke_width(px(1)))
    }
}

/// A number with `sig` significant digits, trailing zeros trimmed, no exponent for ordinary
/// magnitudes, and a real minus sign.
pub fn fmt_num(v: f64, sig: usize) -> String {
    if v == 0.0 {
        return "0".into();
    }
    if !v.is_finite() {
        return "∞".into();
    }
    let mag = v.abs().log10().floor() as i32;
    let s = if (-4..6).contains(&mag) {
        let digits = (sig as i32 - 1 - mag).max(0) as usize;
        let s = format!("{v:.digits$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        format!("{:.*e}", sig.saturating_sub(1), v)
    };
    s.replace('-', "−")
}

/// A limit for a legend: 4 significant digits, or `∞`.
pub fn fmt_limit(l: crate::analysis::Limit) -> String {
    match l {
        crate::analysis::Limit::Finite(v) => fmt_num(v, 4),
        crate::analysis::Limit::Unbounded => "∞".into(),
    }
}

/// One legend entry: a swatch and up to a few lines of text.
#[derive(Debug, Clone)]
pub struct LegendEntry {
    /// Swatch colour.
    pub color: RGBColor,
    /// How the swatch is drawn.
    pub swatch: Swatch,
    /// The first line (bold-ish: the name), then detail lines.
    pub lines: Vec<String>,
}

/// How a legend swatch looks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Swatch {
    /// A filled square with a solid border (a region).
    Region,
    /// A filled square with a dashed border (a region of a repeated or late series).
    RegionDashed,
    /// A solid line.
    Line,
    /// A dashed line.
    Dashed,
    /// A pale band (background shading).
    Band,
    /// A filled dot.
    Dot,
    /// Nothing: a text-only note.
    Note,
}

/// Draw a legend into `area` from the top-left, in display pixels.
pub(crate) fn draw_legend(
    area: &DrawingArea<SVGBackend<'_>, Shift>,
    title: Option<&str>,
    entries: &[LegendEntry],
) -> Result<(), PlotError> {
    let mut y = 8i32;
    let x0 = 10i32;
    let at = |x: i32, y: i32| (pxi(x), pxi(y));
    if let Some(t) = title {
        area.draw(&Text::new(
            t.to_string(),
            at(x0, y),
            text(14).pos(Pos::new(HPos::Left, VPos::Top)),
        ))
        .map_err(draw_err)?;
        y += 24;
    }
    for e in entries {
        let sw = (x0, y + 2, x0 + 22, y + 16);
        let c = e.color;
        let stroke = |w: u32| ShapeStyle::from(&c).stroke_width(px(w));
        match e.swatch {
            Swatch::Region | Swatch::RegionDashed => {
                area.draw(&Rectangle::new(
                    [at(sw.0, sw.1), at(sw.2, sw.3)],
                    c.mix(0.3).filled(),
                ))
                .map_err(draw_err)?;
                if e.swatch == Swatch::Region {
                    area.draw(&Rectangle::new([at(sw.0, sw.1), at(sw.2, sw.3)], stroke(2)))
                        .map_err(draw_err)?;
                } else {
                    dashed_pixels(
                        area,
                        &[
                            at(sw.0, sw.1),
                            at(sw.2, sw.1),
                            at(sw.2, sw.3),
                            at(sw.0, sw.3),
                            at(sw.0, sw.1),
                        ],
                        stroke(2),
                    )?;
                }
            }
            Swatch::Band => {
                area.draw(&Rectangle::new(
                    [at(sw.0, sw.1), at(sw.2, sw.3)],
                    c.filled(),
                ))
                .map_err(draw_err)?;
                area.draw(&Rectangle::new(
                    [at(sw.0, sw.1), at(sw.2, sw.3)],
                    ShapeStyle::from(&AXIS).stroke_width(px(1)),
                ))
                .map_err(draw_err)?;
            }
            Swatch::Line => {
                area.draw(&PathElement::new(
                    vec![at(sw.0, y + 9), at(sw.2, y + 9)],
                    stroke(3),
                ))
                .map_err(draw_err)?;
            }
            Swatch::Dashed => {
                dashed_pixels(area, &[at(sw.0, y + 9), at(sw.2, y + 9)], stroke(3))?;
            }
            Swatch::Dot => {
                area.draw(&Circle::new(at(x0 + 11, y + 9), px(5), c.filled()))
                    .map_err(draw_err)?;
            }
            Swatch::Note => {}
        }
        for (k, line) in e.lines.iter().enumerate() {
            let size = if k == 0 && e.swatch != Swatch::Note {
                14
            } else {
                12
            };
            area.draw(&Text::new(
                line.clone(),
                at(x0 + 30, y + 2),
                text(size)
                    .pos(Pos::new(HPos::Left, VPos::Top))
                    .color(&RGBColor(0x20, 0x20, 0x20)),
            ))
            .map_err(draw_err)?;
            y += if k == 0 && e.swatch != Swatch::Note {
                19
            } else {
                16
            };
        }
        y += 8;
    }
    Ok(())
}

/// A dashed polyline in canvas pixels (dashes of 7 and gaps of 4 display pixels, the pattern
/// running on across vertices).
pub(crate) fn dashed_pixels(
    area: &DrawingArea<SVGBackend<'_>, Shift>,
    pts: &[(i32, i32)],
    style: ShapeStyle,
) -> Result<(), PlotError> {
    let (dash, gap) = (px(7) as f64, px(4) as f64);
    let mut on = true;
    let mut left = dash;
    let mut cur: Vec<(i32, i32)> = pts.first().copied().into_iter().collect();
    let flush = |cur: &mut Vec<(i32, i32)>| -> Result<(), PlotError> {
        if cur.len() >= 2 {
            area.draw(&PathElement::new(std::mem::take(cur), style))
                .map_err(draw_err)?;
        }
        cur.clear();
        Ok(())
    };
    for w in pts.windows(2) {
        let (a, b) = (
            (w[0].0 as f64, w[0].1 as f64),
            (w[1].0 as f64, w[1].1 as f64),
        );
        let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
        let mut s = 0.0;
        while len - s > left {
            s += left;
            let p = (
                (a.0 + (b.0 - a.0) * s / len).round() as i32,
                (a.1 + (b.1 - a.1) * s / len).round() as i32,
            );
            if on {
                cur.push(p);
                flush(&mut cur)?;
            } else {
                cur.push(p);
            }
            on = !on;
            left = if on { dash } else { gap };
        }
        left -= len - s;
        if on {
            cur.push(w[1]);
        }
    }
    if on {
        flush(&mut cur)?;
    }
    Ok(())
}

/// Draw a centred title into `area`.
pub(crate) fn draw_title(
    area: &DrawingArea<SVGBackend<'_>, Shift>,
    title: &str,
) -> Result<(), PlotError> {
    let (w, _) = area.dim_in_pixel();
    area.draw(&Text::new(
        title.to_string(),
        ((w / 2) as i32, pxi(12)),
        text(18).pos(Pos::new(HPos::Center, VPos::Top)),
    ))
    .map_err(draw_err)
}

/// The modified Euler parameters of `stability-modified-euler-family.svg`.
pub const MODIFIED_EULER_FAMILY: [f64; 5] = [0.5, 0.6, 2.0 / 3.0, 0.75, 1.0];

/// Every figure of the lecture set, by file name, in a fixed order.
pub fn figure_names() -> Vec<String> {
    let mut v: Vec<String> = SchemeId::ALL
        .iter()
        .map(|id| format!("stability-{}.svg", id.as_str()))
        .collect();
    v.push("stability-explicit-rk.svg".into());
    v.push("stability-modified-euler-family.svg".into());
    v.push("stability-per-evaluation.svg".into());
    v.extend(
        SchemeId::ALL
            .iter()
            .map(|id| format!("monotonicity-{}.svg", id.as_str())),
    );
    v.push("monotonicity-real-axis.svg".into());
    v.push("blowup.svg".into());
    v.push("oscillation.svg".into());
    v.push("stiff-drag.svg".into());
    v.push("convergence.svg".into());
    v.push("work-precision.svg".into());
    v.push("tvd-burgers.svg".into());
    v.push("zero-stability.svg".into());
    v.push("energy.svg".into());
    v.push("wright.svg".into());
    v.push("adaptive.svg".into());
    v
}

fn scheme_for(name: &str, prefix: &str) -> Option<Scheme> {
    let id = name.strip_prefix(prefix)?.strip_suffix(".svg")?;
    SchemeId::ALL
        .iter()
        .find(|s| s.as_str() == id)
        .map(|s| s.scheme())
}

/// Render one figure of the set by its file name.
pub fn render_figure(name: &str) -> Result<String, PlotError> {
    match name {
        "stability-explicit-rk.svg" => region::explicit_rk_figure(),
        "stability-modified-euler-family.svg" => region::modified_euler_family_figure(),
        "stability-per-evaluation.svg" => region::per_evaluation_figure(),
        "monotonicity-real-axis.svg" => region::monotonicity_real_axis_figure(),
        "blowup.svg" => lines::blowup_figure(),
        "oscillation.svg" => lines::oscillation_figure(),
        "stiff-drag.svg" => region::stiff_drag_figure(),
        "convergence.svg" => study::convergence_default_figure(),
        "work-precision.svg" => study::work_precision_default_figure(),
        "tvd-burgers.svg" => tvd::tvd_figure(),
        "zero-stability.svg" => zero_stability::zero_stability_figure(),
        "energy.svg" => energy::energy_figure(),
        "wright.svg" => energy::wright_figure(),
        "adaptive.svg" => adaptive::adaptive_default_figure(),
        _ => {
            if let Some(s) = scheme_for(name, "stability-") {
                region::stability_figure(&s)
            } else if let Some(s) = scheme_for(name, "monotonicity-") {
                region::monotonicity_figure(&s)
            } else {
                Err(PlotError::Input(format!("unknown figure `{name}`")))
            }
        }
    }
}

/// Render the whole set: `(file name, SVG)` in [`figure_names`] order (two threads).
pub fn render_all() -> Result<Vec<(String, String)>, PlotError> {
    let names = figure_names();
    let threads = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
        .clamp(1, 4);
    let mut slots: Vec<Option<Result<String, PlotError>>> = vec![None; names.len()];
    std::thread::scope(|scope| {
        let chunks: Vec<_> = slots
            .chunks_mut(names.len().div_ceil(threads))
            .enumerate()
            .map(|(c, chunk)| {
                let names = &names;
                let start = c * names.len().div_ceil(threads);
                scope.spawn(move || {
                    for (k, slot) in chunk.iter_mut().enumerate() {
                        *slot = Some(render_figure(&names[start + k]));
                    }
                })
            })
            .collect();
        for h in chunks {
            h.join().expect("a figure thread panicked");
        }
    });
    names
        .into_iter()
        .zip(slots)
        .map(|(n, s)| Ok((n, s.expect("every slot rendered")?)))
        .collect()
}

/// Write the whole set into `dir` (created if missing), all-or-nothing: every figure is rendered
/// and staged first ([`crate::io::Output`]), then all are moved into place; on any failure `dir`
/// is left as it was. Returns the paths.
pub fn write_all(dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
    if std::fs::metadata(dir).is_ok_and(|m| !m.is_dir()) {
        return Err(PlotError::Io {
            path: dir.display().to_string(),
            message: "is not a directory".into(),
        });
    }
    let figures = render_all()?;
    let mut out = crate::io::Output::new();
    for (name, svg) in &figures {
        out.add(&dir.join(name), svg.as_bytes()).map_err(io_err)?;
    }
    // The hero image of every shipped particle scene (PNG).
    for (name, png) in crate::particles::render::hero_images().map_err(PlotError::Input)? {
        out.add(&dir.join(name), &png).map_err(io_err)?;
    }
    out.commit().map_err(io_err)
}

/// A file error of [`crate::io`] as a plot error.
pub(crate) fn io_err(e: crate::io::IoError) -> PlotError {
    PlotError::Io {
        path: e.path,
        message: e.message,
    }
}
