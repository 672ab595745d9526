//! Stability and monotonicity region figures: filled regions `|R(z)| ≤ 1` with polished
//! boundaries, at equal scale on both axes, with the limits marked and written in the legend.

use super::{
    AXIS, GRID, HouseMesh, LegendEntry, PlotError, Swatch, dashed_pixels, draw_err, draw_legend,
    draw_title, fmt_limit, fmt_num, px, render_svg, series_style,
};
use super::{MARGIN_RIGHT, MARGIN_TOP, X_LABEL, chart_on};
use crate::analysis::region::{Bounds, DEFAULT_RESOLUTION, Region, auto_bounds, stability_region};
use crate::analysis::{
    Limit, StabilityFunction, imag_stability_limit, monotone_limit, real_stability_limit,
    ssp_coefficient, threshold_factor,
};
use crate::scheme::Scheme;
use num_complex::Complex64;
use plotters::coord::Shift;
use plotters::prelude::*;

pub(crate) use super::Chart;

/// A point marked on a region figure.
#[derive(Debug, Clone, PartialEq)]
pub enum Mark {
    /// The real stability limit `−r` (a dot on the real axis).
    Real(f64),
    /// The imaginary stability limit `±y` (triangles on the imaginary axis).
    Imag(f64),
    /// A point `z = λΔt` of interest (a black ring with its label next to it).
    Point {
        /// Where.
        z: Complex64,
        /// What it is.
        label: String,
    },
}

/// One region drawn on a figure: its data, its name and legend details, and its style.
#[derive(Debug, Clone)]
pub struct RegionLayer {
    /// The legend's first line.
    pub name: String,
    /// Further legend lines (limits).
    pub details: Vec<String>,
    /// The region data.
    pub region: Region,
    /// Points marked in the layer's colour.
    pub marks: Vec<Mark>,
    /// The colour of fill, boundary and marks.
    pub color: RGBColor,
    /// Whether the boundary is dashed (so a curve drawn over an identical one stays visible).
    pub dashed: bool,
}

impl RegionLayer {
    /// The layer of a scheme's exact `R`, in `bounds` (default: automatic), with its real and
    /// imaginary stability limits marked and in the legend. With `per_evaluation`, the region of
    /// `R(s·w)` in `w = z/s`, s = v-evaluations per step, and the limits divided by s.
    pub fn of_scheme(
        scheme: &Scheme,
        bounds: Option<Bounds>,
        resolution: usize,
        per_evaluation: bool,
    ) -> RegionLayer {
        let r = StabilityFunction::from_tableau(scheme.tableau());
        let s = if per_evaluation {
            scheme.evaluations_per_step() as f64
        } else {
            1.0
        };
        let b = bounds.unwrap_or_else(|| auto_bounds(&r).scaled(1.0 / s));
        let region = stability_region(|w| r.amplification(w * s), b, resolution);
        let scale = |l: Limit| match l {
            Limit::Finite(v) => Limit::Finite(v / s),
            Limit::Unbounded => Limit::Unbounded,
        };
        let (re, im) = (
            scale(real_stability_limit(&r)),
            scale(imag_stability_limit(&r)),
        );
        let mut marks = Vec::new();
        if let Limit::Finite(x) = re
            && x > 0.0
        {
            marks.push(Mark::Real(x));
        }
        if let Limit::Finite(y) = im
            && y > 0.0
        {
            marks.push(Mark::Imag(y));
        }
        let name = if per_evaluation {
            let n = scheme.evaluations_per_step();
            format!(
                "{} ({n} evaluation{})",
                scheme.name(),
                if n == 1 { "" } else { "s" }
            )
        } else {
            scheme.name().to_string()
        };
        let per = if per_evaluation {
            "per evaluation: "
        } else {
            ""
        };
        RegionLayer {
            name,
            details: vec![format!(
                "{per}real limit {}, imag limit {}",
                fmt_limit(re),
                fmt_limit(im)
            )],
            region,
            marks,
            color: series_style(0).0,
            dashed: false,
        }
    }
}

/// Styles for series `0..n` whose stability functions are `rs`: palette colours in order, dashed
/// past the palette or when an earlier series has the same R (then `Some(earlier index)`).
pub fn overlay_styles(rs: &[StabilityFunction]) -> Vec<(RGBColor, bool, Option<usize>)> {
    rs.iter()
        .enumerate()
        .map(|(k, r)| {
            let same = (0..k).find(|&j| same_function(&rs[j], r));
            let (c, dashed) = series_style(k);
            (c, dashed || same.is_some(), same)
        })
        .collect()
}

fn same_function(a: &StabilityFunction, b: &StabilityFunction) -> bool {
    let eq = |x: &[f64], y: &[f64]| {
        x.len() == y.len()
            && x.iter()
                .zip(y)
                .all(|(u, v)| (u - v).abs() <= 1e-13 * (1.0 + u.abs()))
    };
    eq(a.numerator().coeffs(), b.numerator().coeffs())
        && eq(a.denominator().coeffs(), b.denominator().coeffs())
}

/// Plot-area size in display pixels for `b` at equal scale within `max_w × max_h`.
pub fn plane_size(b: &Bounds, max_w: u32, max_h: u32) -> (u32, u32) {
    let k = (max_w as f64 / b.width()).min(max_h as f64 / b.height());
    (
        (b.width() * k).round() as u32,
        (b.height() * k).round() as u32,
    )
}

const Y_LABEL: u32 = 58;
const TITLE: u32 = 44;
const LEGEND_W: u32 = 340;

/// Ramer–Douglas–Peucker simplification with tolerance `eps` (data units); keeps the ends.
fn simplify(pts: &[Complex64], eps: f64) -> Vec<Complex64> {
    if pts.len() < 3 {
        return pts.to_vec();
    }
    let mut keep = vec![false; pts.len()];
    keep[0] = true;
    keep[pts.len() - 1] = true;
    let mut stack = vec![(0usize, pts.len() - 1)];
    while let Some((a, b)) = stack.pop() {
        if b <= a + 1 {
            continue;
        }
        let (p, q) = (pts[a], pts[b]);
        let d = q - p;
        let len = d.norm();
        let (mut best, mut at) = (0.0, a);
        for (k, z) in pts.iter().enumerate().take(b).skip(a + 1) {
            let dist = if len > 0.0 {
                ((z - p).im * d.re - (z - p).re * d.im).abs() / len
            } else {
                (z - p).norm()
            };
            if dist > best {
                best = dist;
                at = k;
            }
        }
        if best > eps {
            keep[at] = true;
            stack.push((a, at));
            stack.push((at, b));
        }
    }
    pts.iter()
        .zip(&keep)
        .filter(|(_, k)| **k)
        .map(|(z, _)| *z)
        .collect()
}

fn closed_simplify(pts: &[Complex64], eps: f64) -> Vec<Complex64> {
    if pts.len() < 4 {
        return pts.to_vec();
    }
    // Split at the point farthest from the first so both halves are simplified with fixed ends.
    let far = (1..pts.len())
        .max_by(|&a, &b| {
            (pts[a] - pts[0])
                .norm()
                .total_cmp(&(pts[b] - pts[0]).norm())
        })
        .expect("non-empty");
    let mut first = simplify(&pts[..=far], eps);
    let mut tail: Vec<Complex64> = pts[far..].to_vec();
    tail.push(pts[0]);
    let second = simplify(&tail, eps);
    first.pop();
    first.extend_from_slice(&second[..second.len() - 1]);
    first
}

/// The rings of a region as one polygon: rings joined by zero-width bridges to the first ring's
/// first point (non-zero winding keeps the holes open).
fn keyhole(rings: &[Vec<Complex64>], eps: f64) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::new();
    let Some(anchor) = rings.first().and_then(|r| r.first()).copied() else {
        return out;
    };
    for ring in rings {
        let ring = closed_simplify(ring, eps);
        if ring.is_empty() {
            continue;
        }
        out.extend(ring.iter().map(|z| (z.re, z.im)));
        out.push((ring[0].re, ring[0].im));
        out.push((anchor.re, anchor.im));
    }
    out
}

fn fmt_tick(v: &f64) -> String {
    fmt_num(if v.abs() < 1e-12 { 0.0 } else { *v }, 4)
}

/// Build a chart of `b` on `area` (sized for equal scale by [`plane_size`]) with axes, grid and
/// the coordinate axes through the origin.
fn plane_chart<'a, 'b>(
    area: &'a DrawingArea<SVGBackend<'b>, Shift>,
    b: &Bounds,
    plot: (u32, u32),
    x_desc: &str,
    y_desc: &str,
) -> Result<Chart<'a, 'b>, PlotError> {
    let mut chart = chart_on(area, b.re.0..b.re.1, b.im.0..b.im.1, Y_LABEL)?;
    chart
        .configure_mesh()
        .x_labels((plot.0 / 45).max(4) as usize)
        .y_labels((plot.1 / 45).max(4) as usize)
        .x_label_formatter(&fmt_tick)
        .y_label_formatter(&fmt_tick)
        .house(x_desc, y_desc, GRID.stroke_width(px(1)))
        .draw()
        .map_err(draw_err)?;
    Ok(chart)
}

fn draw_axes_lines(chart: &mut Chart<'_, '_>, b: &Bounds) -> Result<(), PlotError> {
    let style = AXIS.stroke_width(px(1));
    if b.im.0 < 0.0 && b.im.1 > 0.0 {
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(b.re.0, 0.0), (b.re.1, 0.0)],
                style,
            )))
            .map_err(draw_err)?;
    }
    if b.re.0 < 0.0 && b.re.1 > 0.0 {
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(0.0, b.im.0), (0.0, b.im.1)],
                style,
            )))
            .map_err(draw_err)?;
    }
    Ok(())
}

/// Draw a polyline in data coordinates, solid or dashed, simplified in canvas pixels (points
/// within 0.1 pixel of the drawn line are dropped).
pub(crate) fn draw_curve(
    chart: &mut Chart<'_, '_>,
    pts: Vec<(f64, f64)>,
    style: ShapeStyle,
    dashed: bool,
) -> Result<(), PlotError> {
    if pts.len() < 2 {
        return Ok(());
    }
    let area = chart.plotting_area();
    let (x0, y0) = area.get_base_pixel();
    let pix: Vec<Complex64> = pts
        .iter()
        .map(|&p| {
            let (x, y) = area.map_coordinate(&p);
            Complex64::new((x - x0) as f64, (y - y0) as f64)
        })
        .collect();
    let local: Vec<(i32, i32)> = simplify(&pix, 0.1)
        .iter()
        .map(|z| (z.re as i32, z.im as i32))
        .collect();
    let plain = area.strip_coord_spec();
    if dashed {
        dashed_pixels(&plain, &local, style)
    } else {
        plain
            .draw(&PathElement::new(local, style))
            .map_err(draw_err)
    }
}

/// Data units per canvas pixel of a chart.
fn unit_per_pixel(b: &Bounds, plot: (u32, u32)) -> f64 {
    b.width() / px(plot.0) as f64
}

/// Fill and outline the layers on a chart; returns nothing, draws marks too.
fn draw_layers(
    chart: &mut Chart<'_, '_>,
    b: &Bounds,
    plot: (u32, u32),
    layers: &[RegionLayer],
    fill_alpha: f64,
) -> Result<(), PlotError> {
    let eps = 0.1 * unit_per_pixel(b, plot);
    for layer in layers {
        let c = layer.color;
        let poly = keyhole(&layer.region.rings, eps);
        if poly.len() >= 3 {
            chart
                .draw_series(std::iter::once(Polygon::new(
                    poly,
                    c.mix(fill_alpha).filled(),
                )))
                .map_err(draw_err)?;
        }
    }
    draw_axes_lines(chart, b)?;
    for layer in layers {
        let (c, dashed) = (layer.color, layer.dashed);
        let style = c.stroke_width(px(2));
        for curve in &layer.region.boundary {
            let mut pts = if curve.closed {
                closed_simplify(&curve.points, eps)
            } else {
                simplify(&curve.points, eps)
            };
            if curve.closed
                && let Some(&f) = pts.first()
            {
                pts.push(f);
            }
            draw_curve(
                chart,
                pts.iter().map(|z| (z.re, z.im)).collect(),
                style,
                dashed,
            )?;
        }
    }
    for layer in layers {
        let c = layer.color;
        for m in &layer.marks {
            match *m {
                Mark::Real(x) if -x >= b.re.0 => {
                    chart
                        .draw_series([
                            Circle::new((-x, 0.0), px(5), WHITE.filled()),
                            Circle::new((-x, 0.0), px(4), c.filled()),
                        ])
                        .map_err(draw_err)?;
                }
                Mark::Point { z, ref label } if b.contains(z) => {
                    chart
                        .draw_series([
                            Circle::new((z.re, z.im), px(6), BLACK.filled()),
                            Circle::new((z.re, z.im), px(4), WHITE.filled()),
                        ])
                        .map_err(draw_err)?;
                    let dy = if z.im >= 0.0 { 0.06 } else { -0.06 } * b.height();
                    chart
                        .draw_series(std::iter::once(Text::new(
                            label.clone(),
                            (z.re, z.im + dy),
                            ("sans-serif", px(12)).into_font().color(&BLACK),
                        )))
                        .map_err(draw_err)?;
                }
                Mark::Imag(y) if y <= b.im.1 => {
                    chart
                        .draw_series([
                            TriangleMarker::new((0.0, y), px(7), WHITE.filled()),
                            TriangleMarker::new((0.0, y), px(5), c.filled()),
                            TriangleMarker::new((0.0, -y), px(7), WHITE.filled()),
                            TriangleMarker::new((0.0, -y), px(5), c.filled()),
                        ])
                        .map_err(draw_err)?;
                }
                _ => {}
            }
        }
    }
    Ok(())
}

fn legend_height(entries: &[LegendEntry], title: bool) -> u32 {
    let lines: u32 = entries
        .iter()
        .map(|e| 19 + 16 * (e.lines.len().saturating_sub(1) as u32) + 8)
        .sum();
    lines + 20 + if title { 24 } else { 0 }
}

/// A complex-plane figure of `layers` in `bounds`: title, equal-scale chart, legend on the right.
pub fn region_figure(
    title: &str,
    bounds: &Bounds,
    layers: &[RegionLayer],
    notes: &[String],
) -> Result<String, PlotError> {
    let plot = plane_size(bounds, 640, 520);
    let chart_w = Y_LABEL + plot.0 + MARGIN_RIGHT;
    let chart_h = MARGIN_TOP + plot.1 + X_LABEL;
    let fill_alpha = if layers.len() == 1 { 0.3 } else { 0.1 };
    let mut entries: Vec<LegendEntry> = layers
        .iter()
        .map(|l| {
            let (color, dashed) = (l.color, l.dashed);
            let mut lines = vec![l.name.clone()];
            lines.extend(l.details.iter().cloned());
            LegendEntry {
                color,
                swatch: if dashed {
                    Swatch::RegionDashed
                } else {
                    Swatch::Region
                },
                lines,
            }
        })
        .collect();
    let mut note_lines = vec!["shaded: |R(λΔt)| ≤ 1 (stable)".to_string()];
    if layers.iter().any(|l| {
        l.marks
            .iter()
            .any(|m| matches!(m, Mark::Real(_) | Mark::Imag(_)))
    }) {
        note_lines.push("● real limit, ▲ imaginary limit".into());
    }
    note_lines.extend(notes.iter().cloned());
    entries.push(LegendEntry {
        color: AXIS,
        swatch: Swatch::Note,
        lines: note_lines,
    });
    let height = TITLE + chart_h.max(legend_height(&entries, false));
    let width = chart_w + LEGEND_W;
    render_svg((width, height), |root| {
        let (top, rest) = root.split_vertically(px(TITLE));
        draw_title(&top, title)?;
        let (left, right) = rest.split_horizontally(px(chart_w));
        let (left, _) = left.split_vertically(px(chart_h));
        let mut chart = plane_chart(&left, bounds, plot, "Re(λΔt)", "Im(λΔt)")?;
        draw_layers(&mut chart, bounds, plot, layers, fill_alpha)?;
        draw_legend(&right, None, &entries)
    })
}

fn union_bounds(layers: &[RegionLayer]) -> Option<Bounds> {
    layers
        .iter()
        .map(|l| l.region.bounds)
        .reduce(|a, b| a.union(&b))
}

/// `stability-<id>.svg`: one scheme's region, limits marked and in the legend.
pub fn stability_figure(scheme: &Scheme) -> Result<String, PlotError> {
    let layer = RegionLayer::of_scheme(scheme, None, DEFAULT_RESOLUTION, false);
    let b = layer.region.bounds;
    let mut notes = Vec::new();
    let r = StabilityFunction::from_tableau(scheme.tableau());
    if real_stability_limit(&r) == Limit::Unbounded {
        notes.push("the stable region continues beyond the frame".into());
    }
    region_figure(
        &format!("Stability region: {}", scheme.name()),
        &b,
        &[layer],
        &notes,
    )
}

/// Overlay several schemes in one box (default: the union of their automatic boxes).
pub fn overlay_figure(
    title: &str,
    schemes: &[Scheme],
    bounds: Option<Bounds>,
    resolution: usize,
    per_evaluation: bool,
) -> Result<String, PlotError> {
    let layers = overlay_layers(schemes, bounds, resolution, per_evaluation);
    overlay_figure_of_layers(title, &layers, per_evaluation)
}

/// Draw already computed layers (e.g. regions measured from the stepper) in one box.
pub fn overlay_figure_of_layers(
    title: &str,
    layers: &[RegionLayer],
    per_evaluation: bool,
) -> Result<String, PlotError> {
    let b = union_bounds(layers).ok_or_else(|| PlotError::Input("no scheme to draw".into()))?;
    let notes = if per_evaluation {
        vec!["axes: λΔt per v-evaluation".to_string()]
    } else {
        vec![]
    };
    region_figure(title, &b, layers, &notes)
}

/// The layers of an overlay: every scheme in one common box.
pub fn overlay_layers(
    schemes: &[Scheme],
    bounds: Option<Bounds>,
    resolution: usize,
    per_evaluation: bool,
) -> Vec<RegionLayer> {
    let b = bounds.or_else(|| {
        schemes
            .iter()
            .map(|s| {
                let r = StabilityFunction::from_tableau(s.tableau());
                let k = if per_evaluation {
                    s.evaluations_per_step() as f64
                } else {
                    1.0
                };
                auto_bounds(&r).scaled(1.0 / k)
            })
            .reduce(|a, b| a.union(&b))
    });
    let rs: Vec<StabilityFunction> = schemes
        .iter()
        .map(|s| StabilityFunction::from_tableau(s.tableau()))
        .collect();
    schemes
        .iter()
        .zip(overlay_styles(&rs))
        .map(|(s, (color, dashed, same))| {
            let mut layer = RegionLayer::of_scheme(s, b, resolution, per_evaluation);
            layer.color = color;
            layer.dashed = dashed;
            if let Some(j) = same {
                layer
                    .details
                    .push(format!("same R(z) as {}", schemes[j].name()));
            }
            layer
        })
        .collect()
}

/// `stiff-drag.svg`: the shipped stiff-drag scene (`scenes/stiff-drag.toml`, drag `λ = −k/m`) on
/// the stability plot: `z = λΔt` at the frame Δt, outside Forward Euler's disk and inside
/// Backward Euler's region, and at the substeps the stability-based Δt would take.
pub fn stiff_drag_figure() -> Result<String, PlotError> {
    let src = include_str!("../../scenes/stiff-drag.toml");
    let scene = crate::particles::Scene::parse(src, "scenes/stiff-drag.toml")
        .map_err(|e| PlotError::Input(e.to_string()))?;
    let (world, _) = scene
        .build(None, None)
        .map_err(|e| PlotError::Input(e.to_string()))?;
    let lambda = world
        .eigenvalues()
        .into_iter()
        .fold(Complex64::new(0.0, 0.0), |a, b| {
            if b.norm() > a.norm() { b } else { a }
        });
    let dt = world.frame_dt();
    let fe = crate::scheme::forward_euler();
    let r_fe = StabilityFunction::from_tableau(fe.tableau());
    let stable =
        match crate::analysis::max_stable_dt(&r_fe, &[lambda], crate::analysis::DEFAULT_FUDGE) {
            Ok(crate::analysis::StableDt::Finite { recommended, .. }) => recommended,
            _ => dt,
        };
    let substeps = (dt / stable).ceil().max(1.0);
    let b = Bounds::new((-5.0, 3.0), (-2.25, 2.25)).map_err(|e| PlotError::Input(e.to_string()))?;
    let schemes = [fe, crate::scheme::backward_euler()];
    let mut layers = overlay_layers(&schemes, Some(b), DEFAULT_RESOLUTION, false);
    let z_frame = lambda * dt;
    let z_sub = lambda * (dt / substeps);
    let amp = |z: Complex64| r_fe.amplification(z).norm();
    layers[0].marks = vec![
        Mark::Point {
            z: z_frame,
            label: format!(
                "frame Δt: z = {:.2}, |R_FE| = {:.2}",
                z_frame.re,
                amp(z_frame)
            ),
        },
        Mark::Point {
            z: z_sub,
            label: format!("{substeps} substeps: z = {:.2}", z_sub.re),
        },
    ];
    layers[1].marks.clear();
    let notes = vec![format!(
        "λ = {} /s (drag k/m), Δt = 1/{} s",
        lambda.re,
        (1.0 / dt).round()
    )];
    region_figure(
        "Stiff drag on the stability plot: z = λΔt",
        &b,
        &layers,
        &notes,
    )
}

/// `stability-explicit-rk.svg`: Forward Euler, midpoint, RK3 and RK4.
pub fn explicit_rk_figure() -> Result<String, PlotError> {
    use crate::scheme::{forward_euler, midpoint, rk3, rk4};
    overlay_figure(
        "Explicit Runge–Kutta: RK3 and RK4 include part of the imaginary axis",
        &[forward_euler(), midpoint(), rk3(), rk4()],
        None,
        DEFAULT_RESOLUTION,
        false,
    )
}

/// `stability-modified-euler-family.svg`: α ∈ {0.5, 0.6, 2/3, 0.75, 1}.
pub fn modified_euler_family_figure() -> Result<String, PlotError> {
    let schemes: Vec<Scheme> = super::MODIFIED_EULER_FAMILY
        .iter()
        .map(|&a| crate::scheme::modified_euler(a).expect("α in (0, 1]"))
        .collect();
    overlay_figure(
        "Modified Euler: α trades the real axis against the imaginary axis",
        &schemes,
        None,
        DEFAULT_RESOLUTION,
        false,
    )
}

/// `stability-per-evaluation.svg`: the explicit schemes scaled by 1/(v-evaluations per step).
pub fn per_evaluation_figure() -> Result<String, PlotError> {
    let schemes: Vec<Scheme> = crate::scheme::catalogue()
        .into_iter()
        .filter(|s| s.is_explicit())
        .collect();
    overlay_figure(
        "Stability per v-evaluation: regions scaled by 1/(evaluations per step)",
        &schemes,
        None,
        DEFAULT_RESOLUTION,
        true,
    )
}

/// The data a monotonicity figure shows: the limits, and `R(x)` sampled on `[−x_range, 0]`.
#[derive(Debug, Clone, PartialEq)]
pub struct MonotonicityData {
    /// The scheme's display name.
    pub name: String,
    /// Largest r with `|R| ≤ 1` on `[−r, 0]`.
    pub real_limit: Limit,
    /// Largest r with `0 ≤ R ≤ 1` on `[−r, 0]`.
    pub monotone_limit: Limit,
    /// Absolute monotonicity radius of R: the contractivity disk is `|z + r| ≤ r`.
    pub threshold_factor: Limit,
    /// The method's SSP coefficient.
    pub ssp_coefficient: Limit,
    /// The real-axis panel shows `[−x_range, 0]`.
    pub x_range: f64,
    /// `(x, R(x))` samples, x increasing from `−x_range` to 0.
    pub samples: Vec<(f64, f64)>,
}

impl MonotonicityData {
    /// The data of `scheme`'s monotonicity figure.
    pub fn of_scheme(scheme: &Scheme) -> Self {
        let r = StabilityFunction::from_tableau(scheme.tableau());
        let real_limit = real_stability_limit(&r);
        let monotone = monotone_limit(&r);
        let x_range = match (real_limit, monotone) {
            (Limit::Finite(a), m) => 1.25 * a.max(m.finite().unwrap_or(0.0)),
            (Limit::Unbounded, Limit::Finite(m)) if m > 0.0 => 4.0 * m,
            _ => 10.0,
        };
        let x_range = nice_up(x_range);
        Self::with_range(scheme, x_range)
    }

    fn with_range(scheme: &Scheme, x_range: f64) -> Self {
        let r = StabilityFunction::from_tableau(scheme.tableau());
        let n = 600;
        let samples = (0..=n)
            .map(|k| {
                let x = -x_range + x_range * k as f64 / n as f64;
                (x, r.amplification_real(x))
            })
            .collect();
        Self {
            name: scheme.name().to_string(),
            real_limit: real_stability_limit(&r),
            monotone_limit: monotone_limit(&r),
            threshold_factor: threshold_factor(&r),
            ssp_coefficient: ssp_coefficient(scheme.tableau()),
            x_range,
            samples,
        }
    }

    /// Where the monotone limit is marked on the real axis (`−monotone_limit`), if finite.
    pub fn monotone_mark(&self) -> Option<f64> {
        self.monotone_limit.finite().map(|m| -m)
    }

    /// Where the real stability limit is marked (`−real_limit`), if finite.
    pub fn real_mark(&self) -> Option<f64> {
        self.real_limit.finite().map(|m| -m)
    }
}

fn nice_up(x: f64) -> f64 {
    let mag = 10f64.powf(x.log10().floor());
    for m in [1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0] {
        if m * mag >= x * (1.0 - 1e-12) {
            return m * mag;
        }
    }
    10.0 * mag
}

const Y_MAX: f64 = 1.6;

/// Runs of a sampled curve inside `|y| ≤ ymax`, cut where it leaves (crossings interpolated).
fn clip_runs(samples: &[(f64, f64)], ymax: f64) -> Vec<Vec<(f64, f64)>> {
    let mut runs = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    let inside = |y: f64| y.is_finite() && y.abs() <= ymax;
    for w in samples.windows(2) {
        let (a, b) = (w[0], w[1]);
        match (inside(a.1), inside(b.1)) {
            (true, true) => {
                if cur.is_empty() {
                    cur.push(a);
                }
                cur.push(b);
            }
            (true, false) | (false, true) => {
                let (i, o) = if inside(a.1) { (a, b) } else { (b, a) };
                let lim = if o.1 > 0.0 { ymax } else { -ymax };
                let t = if o.1.is_finite() {
                    (lim - i.1) / (o.1 - i.1)
                } else {
                    0.0
                };
                let p = (i.0 + t * (o.0 - i.0), lim);
                if inside(a.1) {
                    if cur.is_empty() {
                        cur.push(a);
                    }
                    cur.push(p);
                    runs.push(std::mem::take(&mut cur));
                } else {
                    cur.push(p);
                    cur.push(b);
                }
            }
            (false, false) => {}
        }
    }
    if cur.len() >= 2 {
        runs.push(cur);
    }
    runs
}

fn band_colors() -> [(RGBColor, f64); 3] {
    [
        (RGBColor(0x00, 0x9E, 0x73), 0.16), // monotone
        (RGBColor(0xE6, 0x9F, 0x00), 0.20), // oscillating sign
        (RGBColor(0x70, 0x70, 0x70), 0.22), // unstable
    ]
}

fn blend(c: RGBColor, a: f64) -> RGBColor {
    let m = |v: u8| (255.0 - (255.0 - v as f64) * a).round() as u8;
    RGBColor(m(c.0), m(c.1), m(c.2))
}

fn real_axis_chart<'a, 'b>(
    area: &'a DrawingArea<SVGBackend<'b>, Shift>,
    x_range: f64,
    plot: (u32, u32),
) -> Result<Chart<'a, 'b>, PlotError> {
    let mut chart = chart_on(area, -x_range..0.0, -Y_MAX..Y_MAX, Y_LABEL)?;
    let [mono, osc, unst] = band_colors();
    let bands = [
        ((0.0, 1.0), mono),
        ((-1.0, 0.0), osc),
        ((1.0, Y_MAX), unst),
        ((-Y_MAX, -1.0), unst),
    ];
    chart
        .draw_series(bands.iter().map(|&((y0, y1), (c, a))| {
            Rectangle::new([(-x_range, y0), (0.0, y1)], blend(c, a).filled())
        }))
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .x_labels((plot.0 / 70).max(4) as usize)
        .y_labels(9)
        .x_label_formatter(&fmt_tick)
        .y_label_formatter(&fmt_tick)
        .house(
            "x = λΔt (negative real)",
            "R(x)",
            WHITE.mix(0.5).stroke_width(px(1)),
        )
        .draw()
        .map_err(draw_err)?;
    Ok(chart)
}

fn vline(
    chart: &mut Chart<'_, '_>,
    x: f64,
    style: ShapeStyle,
    dashed: bool,
) -> Result<(), PlotError> {
    draw_curve(chart, vec![(x, -Y_MAX), (x, Y_MAX)], style, dashed)
}

fn band_legend() -> Vec<LegendEntry> {
    let [mono, osc, unst] = band_colors();
    vec![
        LegendEntry {
            color: blend(mono.0, mono.1),
            swatch: Swatch::Band,
            lines: vec!["0 ≤ R ≤ 1: monotone decay".into()],
        },
        LegendEntry {
            color: blend(osc.0, osc.1),
            swatch: Swatch::Band,
            lines: vec!["−1 ≤ R < 0: stable, sign flips".into()],
        },
        LegendEntry {
            color: blend(unst.0, unst.1),
            swatch: Swatch::Band,
            lines: vec!["|R| > 1: unstable".into()],
        },
    ]
}

const MONO_MARK: RGBColor = RGBColor(0x00, 0x6B, 0x4E);
const DISK: RGBColor = RGBColor(0xCC, 0x79, 0xA7);
const REAL_MARK: RGBColor = RGBColor(0xD5, 0x5E, 0x00);

/// `monotonicity-<id>.svg`: `R(x)` on the negative real axis with the monotone / oscillating /
/// unstable bands and the limits marked, beside the complex plane with the stability region, the
/// monotone interval and the contractivity disk `|z + r| ≤ r`.
pub fn monotonicity_figure(scheme: &Scheme) -> Result<String, PlotError> {
    let data = MonotonicityData::of_scheme(scheme);
    let r = StabilityFunction::from_tableau(scheme.tableau());
    let mut b = auto_bounds(&r);
    if let Limit::Finite(t) = data.threshold_factor
        && t > 0.0
    {
        b = b.union(&Bounds {
            re: (-2.2 * t, 0.2 * t),
            im: (-1.2 * t, 1.2 * t),
        });
    }
    let region = stability_region(|z| r.amplification(z), b, DEFAULT_RESOLUTION);
    let layer = RegionLayer {
        name: scheme.name().to_string(),
        details: vec![],
        region,
        marks: vec![],
        color: series_style(0).0,
        dashed: false,
    };
    let plane = plane_size(&b, 520, 400);
    let line_plot = (440, plane.1.max(300));
    let left_w = Y_LABEL + line_plot.0 + MARGIN_RIGHT;
    let mid_w = Y_LABEL + plane.0 + MARGIN_RIGHT;
    let chart_h = MARGIN_TOP + line_plot.1.max(plane.1) + X_LABEL;
    let mut entries = vec![LegendEntry {
        color: series_style(0).0,
        swatch: Swatch::Line,
        lines: vec![format!("R(x), {}", scheme.name())],
    }];
    entries.extend(band_legend());
    entries.push(LegendEntry {
        color: MONO_MARK,
        swatch: Swatch::Line,
        lines: vec![
            format!("monotone limit {}", fmt_limit(data.monotone_limit)),
            "0 ≤ R ≤ 1 on [−limit, 0]".into(),
        ],
    });
    entries.push(LegendEntry {
        color: REAL_MARK,
        swatch: Swatch::Dashed,
        lines: vec![format!(
            "real stability limit {}",
            fmt_limit(data.real_limit)
        )],
    });
    entries.push(LegendEntry {
        color: series_style(0).0,
        swatch: Swatch::Region,
        lines: vec!["stable region |R(z)| ≤ 1".into()],
    });
    let disk_line = match data.threshold_factor {
        Limit::Finite(t) if t > 0.0 => format!("|z + r| ≤ r, r = {}", fmt_num(t, 4)),
        Limit::Finite(_) => "none (threshold factor 0)".into(),
        Limit::Unbounded => "whole left half-plane (r = ∞)".into(),
    };
    entries.push(LegendEntry {
        color: DISK,
        swatch: Swatch::Dashed,
        lines: vec![
            "contractivity disk".into(),
            disk_line,
            format!("threshold factor {}", fmt_limit(data.threshold_factor)),
        ],
    });
    entries.push(LegendEntry {
        color: AXIS,
        swatch: Swatch::Note,
        lines: vec![format!(
            "SSP coefficient {}",
            fmt_limit(data.ssp_coefficient)
        )],
    });
    let height = TITLE + chart_h.max(legend_height(&entries, false));
    let width = left_w + mid_w + LEGEND_W;
    let title = format!("Monotonicity: {}", scheme.name());
    render_svg((width, height), |root| {
        let (top, rest) = root.split_vertically(px(TITLE));
        draw_title(&top, &title)?;
        let (left, rest) = rest.split_horizontally(px(left_w));
        let (mid, right) = rest.split_horizontally(px(mid_w));
        let (left, _) = left.split_vertically(px(MARGIN_TOP + line_plot.1 + X_LABEL));
        let (mid, _) = mid.split_vertically(px(MARGIN_TOP + plane.1 + X_LABEL));
        // Real-axis panel.
        let mut chart = real_axis_chart(&left, data.x_range, line_plot)?;
        if let Some(x) = data.real_mark()
            && x >= -data.x_range
        {
            vline(&mut chart, x, REAL_MARK.stroke_width(px(2)), true)?;
        }
        if let Some(x) = data.monotone_mark()
            && x >= -data.x_range
        {
            vline(&mut chart, x, MONO_MARK.stroke_width(px(2)), false)?;
        }
        for run in clip_runs(&data.samples, Y_MAX) {
            draw_curve(
                &mut chart,
                run,
                series_style(0).0.stroke_width(px(3)),
                false,
            )?;
        }
        // Complex-plane panel.
        let mut plane_chart_ = plane_chart(&mid, &b, plane, "Re(λΔt)", "Im(λΔt)")?;
        draw_layers(
            &mut plane_chart_,
            &b,
            plane,
            std::slice::from_ref(&layer),
            0.3,
        )?;
        if let Limit::Finite(t) = data.threshold_factor
            && t > 0.0
        {
            let circle: Vec<(f64, f64)> = (0..=180)
                .map(|k| {
                    let a = std::f64::consts::TAU * k as f64 / 180.0;
                    (-t + t * a.cos(), t * a.sin())
                })
                .collect();
            draw_curve(&mut plane_chart_, circle, DISK.stroke_width(px(2)), true)?;
        }
        let m_end = match data.monotone_limit {
            Limit::Finite(m) => (-m).max(b.re.0),
            Limit::Unbounded => b.re.0,
        };
        if m_end < 0.0 {
            draw_curve(
                &mut plane_chart_,
                vec![(m_end, 0.0), (0.0, 0.0)],
                MONO_MARK.stroke_width(px(5)),
                false,
            )?;
        }
        draw_legend(&right, None, &entries)
    })
}

/// `monotonicity-real-axis.svg`: `R(x)` of every catalogue scheme on the negative real axis,
/// with the bands and each monotone limit marked by a dot.
pub fn monotonicity_real_axis_figure() -> Result<String, PlotError> {
    let schemes = crate::scheme::catalogue();
    monotonicity_overlay_figure("Monotonicity on the negative real axis", &schemes, 6.0)
}

/// `R(x)` of several schemes on `[−x_range, 0]` with the bands; monotone limits as dots.
pub fn monotonicity_overlay_figure(
    title: &str,
    schemes: &[Scheme],
    x_range: f64,
) -> Result<String, PlotError> {
    let data: Vec<MonotonicityData> = schemes
        .iter()
        .map(|s| MonotonicityData::with_range(s, x_range))
        .collect();
    let plot = (620u32, 480u32);
    let chart_w = Y_LABEL + plot.0 + MARGIN_RIGHT;
    let chart_h = MARGIN_TOP + plot.1 + X_LABEL;
    let rs: Vec<StabilityFunction> = schemes
        .iter()
        .map(|s| StabilityFunction::from_tableau(s.tableau()))
        .collect();
    let styles = overlay_styles(&rs);
    let mut entries: Vec<LegendEntry> = data
        .iter()
        .zip(&styles)
        .map(|(d, &(color, dashed, same))| {
            let mut detail = format!(
                "monotone limit {}, real limit {}",
                fmt_limit(d.monotone_limit),
                fmt_limit(d.real_limit)
            );
            if let Some(j) = same {
                detail = format!("same R as {}", data[j].name);
            }
            LegendEntry {
                color,
                swatch: if dashed { Swatch::Dashed } else { Swatch::Line },
                lines: vec![d.name.clone(), detail],
            }
        })
        .collect();
    entries.extend(band_legend());
    entries.push(LegendEntry {
        color: AXIS,
        swatch: Swatch::Note,
        lines: vec!["● monotone limit: R leaves [0, 1]".into()],
    });
    let legend_w = LEGEND_W;
    let height = TITLE + chart_h.max(legend_height(&entries, false));
    let width = chart_w + legend_w;
    render_svg((width, height), |root| {
        let (top, rest) = root.split_vertically(px(TITLE));
        draw_title(&top, title)?;
        let (left, right) = rest.split_horizontally(px(chart_w));
        let (left, _) = left.split_vertically(px(chart_h));
        let mut chart = real_axis_chart(&left, x_range, plot)?;
        for (d, &(c, dashed, _)) in data.iter().zip(&styles) {
            for run in clip_runs(&d.samples, Y_MAX) {
                draw_curve(&mut chart, run, c.stroke_width(px(2)), dashed)?;
            }
        }
        for (k, (d, &(c, _, _))) in data.iter().zip(&styles).enumerate() {
            if let Some(x) = d.monotone_mark()
                && x >= -x_range
            {
                let y = schemes_r(&schemes[k], x);
                chart
                    .draw_series([
                        Circle::new((x, y), px(6), WHITE.filled()),
                        Circle::new((x, y), px(5), c.filled()),
                    ])
                    .map_err(draw_err)?;
            }
        }
        draw_legend(&right, None, &entries)
    })
}

fn schemes_r(s: &Scheme, x: f64) -> f64 {
    StabilityFunction::from_tableau(s.tableau())
        .amplification_real(x)
        .clamp(-Y_MAX, Y_MAX)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn simplify_keeps_corners_and_drops_collinear_points() {
        let pts: Vec<Complex64> = (0..=10)
            .map(|k| Complex64::new(k as f64, 0.0))
            .chain((1..=10).map(|k| Complex64::new(10.0, k as f64)))
            .collect();
        let s = simplify(&pts, 1e-9);
        assert_eq!(
            s,
            vec![
                Complex64::new(0.0, 0.0),
                Complex64::new(10.0, 0.0),
                Complex64::new(10.0, 10.0)
            ]
        );
    }

    #[test]
    fn clip_runs_cuts_at_the_frame() {
        let s = [(0.0, 0.0), (1.0, 2.0), (2.0, 0.0)];
        let runs = clip_runs(&s, 1.0);
        assert_eq!(runs.len(), 2);
        assert_eq!(runs[0], vec![(0.0, 0.0), (0.5, 1.0)]);
        assert_eq!(runs[1], vec![(1.5, 1.0), (2.0, 0.0)]);
    }
}
