//! `tvd-burgers.svg`: RK3 against TVD-RK3 (and Forward Euler) on the nonlinear Burgers
//! experiment of [`crate::study::tvd`]: the profile after the run, and the new maximum
//! `max u − 1` after every step.

use super::{
    AXIS, GRID, HouseMesh, LegendEntry, PlotError, Swatch, chart_on, draw_err, draw_legend,
    draw_title, fmt_num, px, render_svg, series_style,
};
use super::{MARGIN_RIGHT, MARGIN_TOP, X_LABEL};
use crate::study::tvd::{StepExperiment, TvdRun, compared_schemes, run, step_profile};
use plotters::prelude::*;

const TITLE: u32 = 44;
const PLOT: (u32, u32) = (400, 330);
const Y_LABEL: u32 = 70;
const LEGEND_H: u32 = 120;

/// The figure's data: one run per compared scheme on the default experiment.
pub fn tvd_data() -> Result<Vec<TvdRun>, PlotError> {
    let exp = StepExperiment::default();
    compared_schemes()
        .iter()
        .map(|s| run(s, &exp).map_err(|e| PlotError::Input(e.to_string())))
        .collect()
}

/// `tvd-burgers.svg`.
pub fn tvd_figure() -> Result<String, PlotError> {
    let exp = StepExperiment::default();
    let runs = tvd_data()?;
    let n = exp.system.cells;
    let x = |i: usize| (i as f64 + 0.5) / n as f64;
    // the overshoot in units of 1e-5
    let unit = 1e-5;
    let top = runs
        .iter()
        .map(|r| (r.highest() - 1.0) / unit)
        .fold(1.0, f64::max)
        * 1.15;
    let chart_w = Y_LABEL + PLOT.0 + MARGIN_RIGHT;
    let chart_h = MARGIN_TOP + PLOT.1 + X_LABEL;
    let mut entries: Vec<LegendEntry> = runs
        .iter()
        .enumerate()
        .map(|(k, r)| LegendEntry {
            color: series_style(k).0,
            swatch: Swatch::Line,
            lines: vec![format!(
                "{}: highest u − 1 = {}",
                r.scheme,
                fmt_num(r.highest() - 1.0, 3)
            )],
        })
        .collect();
    entries.push(LegendEntry {
        color: AXIS,
        swatch: Swatch::Dashed,
        lines: vec!["initial square wave".into()],
    });
    render_svg((2 * chart_w, TITLE + chart_h + LEGEND_H), |root| {
        let (head, rest) = root.split_vertically(px(TITLE));
        draw_title(
            &head,
            &format!(
                "Burgers, MUSCL–MC, CFL {}: RK3 makes new extrema, TVD-RK3 does not",
                fmt_num(exp.cfl, 2)
            ),
        )?;
        let (charts, legend) = rest.split_vertically(px(chart_h));
        let (left, right) = charts.split_horizontally(px(chart_w));
        // left: the profiles after the run
        let mut c = chart_on(&left, 0.0..1.0, -1.3..1.3, Y_LABEL)?;
        c.configure_mesh()
            .x_labels(6)
            .y_labels(6)
            .x_label_formatter(&|v| fmt_num(*v, 2))
            .y_label_formatter(&|v: &f64| fmt_num(if v.abs() < 1e-12 { 0.0 } else { *v }, 2))
            .house(
                &format!("x (u after {} steps)", exp.steps),
                "u",
                GRID.stroke_width(px(1)),
            )
            .draw()
            .map_err(draw_err)?;
        let initial: Vec<(f64, f64)> = step_profile(n)
            .iter()
            .enumerate()
            .map(|(i, &u)| (x(i), u))
            .collect();
        super::dashed_pixels(
            root,
            &initial
                .iter()
                .map(|&p| c.backend_coord(&p))
                .collect::<Vec<_>>(),
            AXIS.stroke_width(px(1)),
        )?;
        for (k, r) in runs.iter().enumerate() {
            let pts: Vec<(f64, f64)> = r
                .profile
                .iter()
                .enumerate()
                .map(|(i, &u)| (x(i), u))
                .collect();
            c.draw_series(std::iter::once(PathElement::new(
                pts,
                series_style(k).0.stroke_width(px(2)),
            )))
            .map_err(draw_err)?;
        }
        // right: the new maximum after every step
        let steps = exp.steps as f64;
        let mut c = chart_on(&right, 0.0..steps, -0.05 * top..top, Y_LABEL)?;
        c.configure_mesh()
            .x_labels(6)
            .y_labels(7)
            .x_label_formatter(&|v| fmt_num(*v, 3))
            .y_label_formatter(&|v: &f64| fmt_num(if v.abs() < 1e-12 { 0.0 } else { *v }, 2))
            .house("step n", "max u − 1 (×10⁻⁵)", GRID.stroke_width(px(1)))
            .draw()
            .map_err(draw_err)?;
        for (k, r) in runs.iter().enumerate() {
            let pts: Vec<(f64, f64)> = r
                .max
                .iter()
                .enumerate()
                .map(|(s, &m)| (s as f64, ((m - 1.0) / unit).max(-0.05 * top)))
                .collect();
            let w = if k == 1 { 3 } else { 2 };
            c.draw_series(std::iter::once(PathElement::new(
                pts,
                series_style(k).0.stroke_width(px(w)),
            )))
            .map_err(draw_err)?;
        }
        draw_legend(&legend, None, &entries)
    })
}
