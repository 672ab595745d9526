//! `energy.svg` (the energy study of [`crate::study::energy`]) and `wright.svg` (Wright's
//! varying-Δt instability, from [`crate::study::energy::wright_runs`]). Drawing only.

use super::lines::pow10_label;
use super::{
    GRID, HouseMesh, LegendEntry, MARGIN_RIGHT, MARGIN_TOP, PlotError, Swatch, X_LABEL, chart_on,
    draw_err, draw_legend, draw_title, fmt_num, px, render_svg, series_style,
};
use crate::study::energy::{EnergyProblem, EnergyRun, STUDY_PERIODS, energy_study};
use plotters::prelude::*;

const TITLE: u32 = 44;
const PLOT: (u32, u32) = (420, 320);
const Y_LABEL: u32 = 72;
const LEGEND_H: u32 = 170;

/// At most this many points per series: the largest error in each of this many log-spaced
/// bins of frames (so a bounded error stays visibly bounded, and the file stays small).
const BINS: usize = 160;

/// `(log₁₀ frame, log₁₀ error)`: per log-spaced bin of frames, the largest error in it.
fn binned(errors: &[f64]) -> Vec<(f64, f64)> {
    let n = errors.len();
    if n == 0 {
        return Vec::new();
    }
    let top = (n as f64).log10();
    let mut out = Vec::new();
    let mut start = 0usize;
    for b in 1..=BINS {
        let end = (10f64.powf(top * b as f64 / BINS as f64).round() as usize).clamp(start + 1, n);
        if end <= start {
            continue;
        }
        let m = errors[start..end].iter().copied().fold(0.0, f64::max);
        out.push(((end as f64).log10(), m.max(1e-300).log10()));
        start = end;
        if start >= n {
            break;
        }
    }
    out
}

fn label(id: &str) -> &str {
    match id {
        "forward-euler" => "Forward Euler",
        "rk4" => "RK4",
        "symplectic-euler" => "symplectic Euler",
        "verlet" => "velocity Verlet",
        "forest-ruth" => "Forest–Ruth",
        s => s,
    }
}

fn describe(r: &EnergyRun) -> String {
    let last = fmt_num(*r.energy_error.last().unwrap_or(&f64::NAN), 2);
    let first = fmt_num(r.first_frame_error(), 2);
    let name = label(&r.method);
    match (r.blew_up_in_frame, r.behaviour()) {
        (Some(f), _) => format!("{name}: blows up in period {f}"),
        (_, "monotone") => format!("{name}: drifts monotonically, {first} → {last}"),
        (_, "bounded") => format!(
            "{name}: bounded, max/first = {}",
            fmt_num(r.max_error() / r.first_frame_error(), 3)
        ),
        _ => format!("{name}: grows, {first} → {last} (E → 0: escaping)"),
    }
}

/// `energy.svg`: the largest relative energy error per period against the period, on both
/// problems, for every method of the study.
pub fn energy_figure() -> Result<String, PlotError> {
    let runs = energy_study(STUDY_PERIODS).map_err(|e| PlotError::Input(e.to_string()))?;
    let chart_w = Y_LABEL + PLOT.0 + MARGIN_RIGHT;
    let chart_h = MARGIN_TOP + PLOT.1 + X_LABEL;
    let (y0, y1) = (-8.0, 1.0);
    let x1 = (STUDY_PERIODS as f64).log10() + 0.05;
    render_svg((2 * chart_w, TITLE + chart_h + LEGEND_H), |root| {
        let (head, rest) = root.split_vertically(px(TITLE));
        draw_title(
            &head,
            "Energy error over 10⁴ periods at the same Δt: symplectic methods stay bounded",
        )?;
        let (charts, legend) = rest.split_vertically(px(chart_h));
        let (left, right) = charts.split_horizontally(px(chart_w));
        let (legend_l, legend_r) = legend.split_horizontally(px(chart_w));
        for (area, leg, problem) in [
            (&left, &legend_l, EnergyProblem::Spring),
            (&right, &legend_r, EnergyProblem::Kepler),
        ] {
            let these: Vec<&EnergyRun> = runs.iter().filter(|r| r.problem == problem).collect();
            let dt = these.first().map_or(f64::NAN, |r| r.dt);
            let what = match problem {
                EnergyProblem::Spring => format!("spring x'' = −x, ωΔt = {}", fmt_num(dt, 2)),
                EnergyProblem::Kepler => {
                    format!("Kepler orbit, e = 0.5, Δt = {}", fmt_num(dt, 2))
                }
            };
            let mut c = chart_on(area, -0.05..x1, y0..y1, Y_LABEL)?;
            c.configure_mesh()
                .x_labels(6)
                .y_labels(8)
                .x_label_formatter(&|v| {
                    if (v - v.round()).abs() < 1e-9 {
                        pow10_label(*v)
                    } else {
                        String::new()
                    }
                })
                .y_label_formatter(&|v| pow10_label(*v))
                .house(
                    &format!("period ({what})"),
                    "max |E − E₀| / |E₀| in the period",
                    GRID.stroke_width(px(1)),
                )
                .draw()
                .map_err(draw_err)?;
            let mut entries = Vec::new();
            for (k, r) in these.iter().enumerate() {
                let (color, _) = series_style(k);
                let pts: Vec<(f64, f64)> = binned(&r.energy_error)
                    .into_iter()
                    .map(|(x, y)| (x, y.clamp(y0, y1)))
                    .collect();
                c.draw_series(std::iter::once(PathElement::new(
                    pts,
                    color.stroke_width(px(2)),
                )))
                .map_err(draw_err)?;
                entries.push(LegendEntry {
                    color,
                    swatch: Swatch::Line,
                    lines: vec![describe(r)],
                });
            }
            draw_legend(leg, None, &entries)?;
        }
        Ok(())
    })
}

/// `wright.svg`: |y_n| of the oscillator under velocity Verlet with ωΔt constant or alternating,
/// and RK4 (a scalar R) under the same alternation.
pub fn wright_figure() -> Result<String, PlotError> {
    let runs = crate::study::energy::wright_runs().map_err(|e| PlotError::Input(e.to_string()))?;
    let chart_w = Y_LABEL + PLOT.0 + MARGIN_RIGHT;
    let chart_h = MARGIN_TOP + PLOT.1 + X_LABEL;
    let steps = runs.first().map_or(0, |r| r.norms.len() - 1) as f64;
    let top = runs
        .iter()
        .flat_map(|r| r.norms.iter())
        .fold(1.0f64, |m, v| m.max(*v))
        .log10()
        .ceil()
        .max(1.0);
    let (y0, y1) = (-2.5, top + 0.2);
    let entries: Vec<LegendEntry> = runs
        .iter()
        .enumerate()
        .map(|(k, r)| LegendEntry {
            color: series_style(k).0,
            swatch: Swatch::Line,
            lines: vec![
                r.label.clone(),
                format!(
                    "|y| = {} after {} steps",
                    fmt_num(*r.norms.last().unwrap_or(&f64::NAN), 3),
                    r.norms.len() - 1
                ),
            ],
        })
        .collect();
    render_svg((chart_w + 300, TITLE + chart_h), |root| {
        let (head, rest) = root.split_vertically(px(TITLE));
        draw_title(
            &head,
            "Two stable steps, alternated, grow: Verlet on x'' = −x (Wright)",
        )?;
        let (chart, leg) = rest.split_horizontally(px(chart_w));
        let mut c = chart_on(&chart, 0.0..steps, y0..y1, Y_LABEL)?;
        c.configure_mesh()
            .x_labels(8)
            .y_labels(8)
            .x_label_formatter(&|v| fmt_num(*v, 3))
            .y_label_formatter(&|v| pow10_label(*v))
            .house("step n", "|y_n| = |(ωx, v)|", GRID.stroke_width(px(1)))
            .draw()
            .map_err(draw_err)?;
        for (k, r) in runs.iter().enumerate() {
            let (color, dashed) = series_style(k);
            let pts: Vec<(f64, f64)> = r
                .norms
                .iter()
                .enumerate()
                .map(|(n, v)| (n as f64, v.log10().clamp(y0, y1)))
                .collect();
            let style = if dashed {
                color.mix(0.7).stroke_width(px(2))
            } else {
                color.stroke_width(px(2))
            };
            c.draw_series(std::iter::once(PathElement::new(pts, style)))
                .map_err(draw_err)?;
        }
        draw_legend(&leg, None, &entries)
    })
}
