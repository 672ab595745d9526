//! Accuracy and cost figures, drawn from [`crate::study`] data: convergence (log-log error
//! against Δt with reference slopes and the observed order in the legend) and work-precision
//! (error against v-evaluations, and against wall time on request).
//!
//! Both axes are logarithmic: the chart runs in `log₁₀` coordinates with `10ᵏ` tick labels, so
//! the drawing is deterministic and a slope on the page is an order.

use super::lines::pow10_label;
use super::region::{Chart, draw_curve};
use super::{
    AXIS, GRID, HouseMesh, LegendEntry, PlotError, Swatch, draw_err, draw_legend, draw_title, px,
    render_svg, series_style, text,
};
use super::{MARGIN_RIGHT, MARGIN_TOP, X_LABEL, chart_on};
use crate::scheme::catalogue;
use crate::study::convergence::{
    Arithmetic, Case, Convergence, ConvergenceStudy, DEFAULT_LEVELS, LevelClass,
};
use crate::study::cost::{CostStudy, WorkPrecision};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// The problem of the committed `convergence.svg` and `work-precision.svg`.
pub const FIGURE_PROBLEM: &str = "vortex";

const TITLE: u32 = 44;
const LEGEND_W: u32 = 330;
const PLOT: (u32, u32) = (600, 440);
const Y_LABEL: u32 = 62;
/// Errors below this are not drawn (round-off).
const Y_FLOOR: f64 = -16.0;
/// The same for a panel with studies in double-double arithmetic (their round-off is ~10⁻³²).
const Y_FLOOR_DOUBLE_DOUBLE: f64 = -24.0;

/// Every catalogue scheme's convergence on [`FIGURE_PROBLEM`] with the ladder for its order
/// ([`ConvergenceStudy::for_order`]: the default one, and for the fifth-order pairs the
/// high-order ladder in double-double arithmetic).
pub fn convergence_data() -> Result<Vec<Convergence>, PlotError> {
    let case = Case::by_spec(FIGURE_PROBLEM).map_err(|e| PlotError::Input(e.to_string()))?;
    catalogue()
        .iter()
        .map(|s| {
            ConvergenceStudy::for_order(s.nominal_order(), DEFAULT_LEVELS)
                .run(s, &case)
                .map_err(|e| PlotError::Input(e.to_string()))
        })
        .collect()
}

/// Every catalogue scheme's work-precision rows on [`FIGURE_PROBLEM`], untimed (byte-stable).
pub fn work_precision_data() -> Result<WorkPrecision, PlotError> {
    let case = Case::by_spec(FIGURE_PROBLEM).map_err(|e| PlotError::Input(e.to_string()))?;
    CostStudy::default()
        .run(&catalogue(), &case, false)
        .map_err(|e| PlotError::Input(e.to_string()))
}

/// `convergence.svg`: every catalogue scheme on [`FIGURE_PROBLEM`].
pub fn convergence_default_figure() -> Result<String, PlotError> {
    convergence_figure(&[(FIGURE_PROBLEM.to_string(), convergence_data()?)])
}

/// `work-precision.svg`: error against v-evaluations on [`FIGURE_PROBLEM`].
pub fn work_precision_default_figure() -> Result<String, PlotError> {
    work_precision_figure(&work_precision_data()?, false)
}

/// `(lo, hi)` widened to whole decades around the finite values, clamped to `[floor, ∞)`.
fn decades(values: impl Iterator<Item = f64>, floor: f64) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (floor, floor + 1.0);
    }
    let lo = lo.max(floor).floor();
    let hi = hi.ceil().max(lo + 1.0);
    (lo, hi)
}

/// Integer-decade tick labels only (plotters picks step 1 when asked for one label per decade).
pub(crate) fn decade_label(v: &f64) -> String {
    if (v - v.round()).abs() < 1e-9 {
        pow10_label(*v)
    } else {
        String::new()
    }
}

fn mesh(
    chart: &mut Chart<'_, '_>,
    x: (f64, f64),
    y: (f64, f64),
    x_desc: &str,
    y_desc: &str,
) -> Result<(), PlotError> {
    chart
        .configure_mesh()
        .x_labels((x.1 - x.0) as usize + 1)
        .y_labels((y.1 - y.0) as usize + 1)
        .x_label_formatter(&decade_label)
        .y_label_formatter(&decade_label)
        .house(x_desc, y_desc, GRID.stroke_width(px(1)))
        .draw()
        .map_err(draw_err)
}

/// Markers: filled where the point is used (asymptotic), open otherwise.
fn marker(
    chart: &mut Chart<'_, '_>,
    p: (f64, f64),
    color: RGBColor,
    filled: bool,
) -> Result<(), PlotError> {
    let style = if filled {
        color.filled()
    } else {
        color.stroke_width(px(2))
    };
    chart
        .draw_series([
            Circle::new(p, px(5), WHITE.filled()),
            Circle::new(p, px(4), style),
        ])
        .map_err(draw_err)?;
    Ok(())
}

/// The legend's observed-order line.
fn order_line(c: &Convergence) -> String {
    let nominal = c.nominal_order.map_or("?".into(), |p| p.to_string());
    match &c.fit {
        Ok(f) if c.arithmetic == Arithmetic::DoubleDouble => {
            format!("order {nominal}, observed {:.2} (double-double)", f.order)
        }
        Ok(f) => format!("order {nominal}, observed {:.2}", f.order),
        Err(_) => format!("order {nominal}, observed: not trustworthy"),
    }
}

fn convergence_panel(
    area: &DrawingArea<SVGBackend<'_>, Shift>,
    problem: &str,
    studies: &[Convergence],
    multi: bool,
) -> Result<(), PlotError> {
    let (top, rest) = area.split_vertically(px(TITLE));
    draw_title(
        &top,
        &if multi {
            format!("Convergence on {problem}: error against Δt")
        } else {
            format!("Convergence on {problem}: max error at the frame times against Δt (log-log)")
        },
    )?;
    let chart_w = Y_LABEL + PLOT.0 + MARGIN_RIGHT;
    let (left, right) = rest.split_horizontally(px(chart_w));
    let x = decades(
        studies
            .iter()
            .flat_map(|c| c.levels.iter().map(|l| l.dt.log10())),
        -12.0,
    );
    let y_floor = if studies
        .iter()
        .any(|c| c.arithmetic == Arithmetic::DoubleDouble)
    {
        Y_FLOOR_DOUBLE_DOUBLE
    } else {
        Y_FLOOR
    };
    let y = decades(
        studies
            .iter()
            .flat_map(|c| c.levels.iter().map(|l| l.error.log10())),
        y_floor,
    );
    let mut chart = chart_on(&left, x.0..x.1, y.0..y.1, Y_LABEL)?;
    mesh(&mut chart, x, y, "Δt", "max error")?;
    // Reference slopes: one per nominal order, half a decade below that order's lowest curve at
    // the coarsest level, over the ladder (clipped at the bottom).
    let mut orders: Vec<u32> = studies.iter().filter_map(|c| c.nominal_order).collect();
    orders.sort_unstable();
    orders.dedup();
    let grey = RGBColor(0x70, 0x70, 0x70);
    for &p in &orders {
        let group = studies.iter().filter(|c| c.nominal_order == Some(p));
        let anchor = group
            .filter_map(|c| {
                let l = c.levels.iter().find(|l| l.error.is_finite())?;
                Some((l.dt.log10(), l.error.log10()))
            })
            .min_by(|a, b| a.1.total_cmp(&b.1));
        let Some((xa, ya)) = anchor else { continue };
        let ya = ya - 0.5;
        let xf = studies
            .iter()
            .flat_map(|c| c.levels.iter().map(|l| l.dt.log10()))
            .fold(f64::INFINITY, f64::min);
        // y = ya + p (x − xa), stopped at the bottom of the chart
        let x_bottom = xa + (y.0 + 0.05 - ya) / p as f64;
        let xe = xf.max(x_bottom);
        if xe >= xa || ya > y.1 {
            continue;
        }
        let ye = ya + p as f64 * (xe - xa);
        draw_curve(
            &mut chart,
            vec![(xa, ya), (xe, ye)],
            grey.stroke_width(px(1)),
            true,
        )?;
        // the label below the middle of the line
        let (tx, ty) = chart.backend_coord(&(0.5 * (xa + xe), 0.5 * (ya + ye)));
        let (bx, by) = left.get_base_pixel();
        left.draw(&Text::new(
            format!("slope {p}"),
            (tx - bx + px(6) as i32, ty - by + px(2) as i32),
            text(12).pos(Pos::new(HPos::Left, VPos::Top)).color(&grey),
        ))
        .map_err(draw_err)?;
    }
    let mut entries = Vec::new();
    for (k, c) in studies.iter().enumerate() {
        let (color, dashed) = series_style(k);
        let pts: Vec<(f64, f64, bool)> = c
            .levels
            .iter()
            .filter(|l| l.error.is_finite() && l.error.log10() >= y.0)
            .map(|l| {
                (
                    l.dt.log10(),
                    l.error.log10(),
                    l.class == LevelClass::Asymptotic,
                )
            })
            .collect();
        draw_curve(
            &mut chart,
            pts.iter().map(|p| (p.0, p.1)).collect(),
            color.stroke_width(px(2)),
            dashed,
        )?;
        for &(px_, py, used) in &pts {
            marker(&mut chart, (px_, py), color, used)?;
        }
        entries.push(LegendEntry {
            color,
            swatch: if dashed { Swatch::Dashed } else { Swatch::Line },
            lines: vec![c.name.clone(), order_line(c)],
        });
    }
    entries.push(LegendEntry {
        color: AXIS,
        swatch: Swatch::Note,
        lines: vec![
            "filled: asymptotic levels (fitted)".into(),
            "open: pre-asymptotic or round-off".into(),
            format!(
                "grey dashed: slope{} {}",
                if orders.len() == 1 { "" } else { "s" },
                orders
                    .iter()
                    .map(|p| p.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        ],
    });
    draw_legend(&right, None, &entries)
}

/// Log-log error against Δt, one panel per `(problem, studies)`, stacked.
pub fn convergence_figure(panels: &[(String, Vec<Convergence>)]) -> Result<String, PlotError> {
    if panels.is_empty() {
        return Err(PlotError::Input("no convergence data to draw".into()));
    }
    let n = panels.iter().map(|p| p.1.len()).max().unwrap_or(1) as u32;
    // The legend needs ~43 px per scheme plus the note.
    let panel_h = (TITLE + MARGIN_TOP + PLOT.1 + X_LABEL).max(TITLE + 43 * n + 80);
    let w = Y_LABEL + PLOT.0 + MARGIN_RIGHT + LEGEND_W;
    let multi = panels.len() > 1;
    render_svg((w, panel_h * panels.len() as u32), |root| {
        let areas = root.split_evenly((panels.len(), 1));
        for (area, (problem, studies)) in areas.iter().zip(panels) {
            convergence_panel(area, problem, studies, multi)?;
        }
        Ok(())
    })
}

fn cost_panel(
    area: &DrawingArea<SVGBackend<'_>, Shift>,
    wp: &WorkPrecision,
    ids: &[String],
    seconds: bool,
) -> Result<(), PlotError> {
    let cost = |r: &crate::study::cost::CostRow| -> f64 {
        if seconds {
            r.timing.map_or(f64::NAN, |t| t.median).log10()
        } else {
            (r.v_evaluations as f64).log10()
        }
    };
    let x = decades(wp.rows.iter().map(cost), -12.0);
    let y = decades(wp.rows.iter().map(|r| r.error.log10()), Y_FLOOR);
    let mut chart = chart_on(area, x.0..x.1, y.0..y.1, Y_LABEL)?;
    mesh(
        &mut chart,
        x,
        y,
        if seconds {
            "median wall time per run (s)"
        } else {
            "v-evaluations"
        },
        "max error",
    )?;
    for (k, id) in ids.iter().enumerate() {
        let (color, dashed) = series_style(k);
        let pts: Vec<(f64, f64)> = wp
            .rows
            .iter()
            .filter(|r| &r.id == id && r.error.log10() >= y.0)
            .map(|r| (cost(r), r.error.log10()))
            .filter(|p| p.0.is_finite())
            .collect();
        draw_curve(&mut chart, pts.clone(), color.stroke_width(px(2)), dashed)?;
        for p in pts {
            marker(&mut chart, p, color, true)?;
        }
    }
    Ok(())
}

/// Work-precision: error against v-evaluations; with `timed`, a second panel against median
/// wall time (not byte-stable: only on request).
pub fn work_precision_figure(wp: &WorkPrecision, timed: bool) -> Result<String, PlotError> {
    let mut ids: Vec<String> = Vec::new();
    let mut names: Vec<String> = Vec::new();
    for r in &wp.rows {
        if !ids.contains(&r.id) {
            ids.push(r.id.clone());
            names.push(r.name.clone());
        }
    }
    if ids.is_empty() {
        return Err(PlotError::Input("no work-precision rows to draw".into()));
    }
    let chart_w = Y_LABEL + PLOT.0 + MARGIN_RIGHT;
    let chart_h = MARGIN_TOP + PLOT.1 + X_LABEL;
    let panels = if timed { 2 } else { 1 };
    let h = (TITLE + chart_h * panels).max(TITLE + 26 * ids.len() as u32 + 90);
    render_svg((chart_w + LEGEND_W, h), |root| {
        let (top, rest) = root.split_vertically(px(TITLE));
        draw_title(
            &top,
            &format!(
                "Work-precision on {}: max error against cost (lower left is better)",
                wp.problem
            ),
        )?;
        let (left, right) = rest.split_horizontally(px(chart_w));
        if timed {
            let (a, b) = left.split_vertically(px(chart_h));
            cost_panel(&a, wp, &ids, false)?;
            cost_panel(&b, wp, &ids, true)?;
        } else {
            cost_panel(&left, wp, &ids, false)?;
        }
        let mut entries: Vec<LegendEntry> = names
            .iter()
            .enumerate()
            .map(|(k, name)| {
                let (color, dashed) = series_style(k);
                LegendEntry {
                    color,
                    swatch: if dashed { Swatch::Dashed } else { Swatch::Line },
                    lines: vec![name.clone()],
                }
            })
            .collect();
        entries.push(LegendEntry {
            color: AXIS,
            swatch: Swatch::Note,
            lines: vec![
                "one point per Δt of the ladder".into(),
                "implicit: Newton's v-evaluations".into(),
                "and finite differences included".into(),
            ],
        });
        draw_legend(&right, None, &entries)
    })
}
