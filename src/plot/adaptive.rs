//! `adaptive.svg`: the adaptive study ([`crate::study::adaptive`]) as bars — per problem and
//! target error, the v-evaluations of the cheapest (a) constant Δt, (b) stability-based Δt with
//! fudge and (c) adaptive run reaching the target, on a logarithmic axis, the winner marked
//! with how much cheaper it is than the runner-up.

use super::study::decade_label;
use super::{
    AXIS, GRID, HouseMesh, LegendEntry, PlotError, Swatch, chart_on, draw_err, draw_legend,
    draw_title, px, render_svg, text,
};
use crate::study::adaptive::{AdaptiveReport, AdaptiveStudy, Approach, ProblemResult};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// The colour of each approach (Okabe–Ito blue, vermillion, bluish green).
fn color(a: Approach) -> RGBColor {
    match a {
        Approach::Constant => super::PALETTE[0],
        Approach::Stable => super::PALETTE[1],
        Approach::Adaptive => super::PALETTE[2],
    }
}

const TITLE: u32 = 44;
const NAMES: u32 = 150;
const PANEL_W: u32 = 540;
const BAR: f64 = 0.8;
const GROUP: f64 = 3.0 + 1.0;
const ROW_PX: u32 = 17;
const LEGEND_H: u32 = 80;

/// The default study's figure.
pub fn adaptive_default_figure() -> Result<String, PlotError> {
    let report = AdaptiveStudy::default()
        .run()
        .map_err(|e| PlotError::Input(e.to_string()))?;
    adaptive_figure(&report)
}

/// The study's results for `target`, problems in order.
fn for_target(report: &AdaptiveReport, target: f64) -> Vec<&ProblemResult> {
    report
        .results
        .iter()
        .filter(|r| r.target.to_bits() == target.to_bits())
        .collect()
}

/// One panel: one target, every problem.
fn panel(
    area: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
    results: &[&ProblemResult],
    x: (f64, f64),
) -> Result<(), PlotError> {
    let target = results.first().map_or(0.0, |r| r.target);
    let (top, rest) = area.split_vertically(px(30));
    top.draw(&Text::new(
        format!("target error {target:e}"),
        (px(NAMES + PANEL_W / 2) as i32, px(8) as i32),
        text(15).pos(Pos::new(HPos::Center, VPos::Top)),
    ))
    .map_err(draw_err)?;
    let rows = results.len() as f64 * GROUP;
    let mut chart = chart_on(&rest, x.0..x.1, rows..0.0, NAMES)?;
    chart
        .configure_mesh()
        .x_labels((x.1 - x.0) as usize + 1)
        .x_label_formatter(&decade_label)
        .y_labels(0)
        .disable_y_mesh()
        .house(
            "v-evaluations to reach the target (log scale)",
            "",
            GRID.stroke_width(px(1)),
        )
        .draw()
        .map_err(draw_err)?;
    let (bx, by) = rest.get_base_pixel();
    let grey = RGBColor(0x60, 0x60, 0x60);
    for (g, r) in results.iter().enumerate() {
        let y0 = g as f64 * GROUP + 0.5;
        let (nx, ny) = chart.backend_coord(&(x.0, y0 + 1.0));
        rest.draw(&Text::new(
            r.problem.clone(),
            (nx - bx - px(8) as i32, ny - by),
            text(13).pos(Pos::new(HPos::Right, VPos::Center)),
        ))
        .map_err(draw_err)?;
        let frames = format!("{} frames", r.frames);
        rest.draw(&Text::new(
            frames,
            (nx - bx - px(8) as i32, ny - by + px(16) as i32),
            text(11)
                .pos(Pos::new(HPos::Right, VPos::Center))
                .color(&grey),
        ))
        .map_err(draw_err)?;
        for (k, a) in r.approaches.iter().enumerate() {
            let yc = y0 + k as f64;
            let (ya, yb) = (yc - BAR / 2.0 + 0.5, yc + BAR / 2.0 + 0.5);
            let label_at = |chart: &super::Chart<'_, '_>, xv: f64| {
                let (tx, ty) = chart.backend_coord(&(xv, yc + 0.5));
                (tx - bx + px(5) as i32, ty - by)
            };
            let best = a.best();
            let (label, xe) = match (a.measured, best) {
                (false, _) => ("not measured on this problem".to_string(), x.0),
                (true, None) => ("never reaches the target".to_string(), x.0),
                (true, Some(run)) => {
                    let xe = (run.v_evaluations.max(1) as f64).log10();
                    chart
                        .draw_series([Rectangle::new(
                            [(x.0, ya), (xe, yb)],
                            color(a.approach).mix(0.85).filled(),
                        )])
                        .map_err(draw_err)?;
                    let mut l = format!(
                        "{} {}: {}",
                        run.scheme,
                        run.setting.describe(),
                        run.v_evaluations
                    );
                    if r.winner == Some(a.approach) {
                        if let Some(next) = r.ratios.iter().map(|q| q.1).min_by(f64::total_cmp) {
                            l.push_str(&format!("  ◀ wins, {next:.1}× cheaper"));
                        } else {
                            l.push_str("  ◀ the only one");
                        }
                    }
                    (l, xe)
                }
            };
            let c = if best.is_some() && a.measured {
                RGBColor(0x20, 0x20, 0x20)
            } else {
                grey
            };
            rest.draw(&Text::new(
                label,
                label_at(&chart, xe),
                text(11).pos(Pos::new(HPos::Left, VPos::Center)).color(&c),
            ))
            .map_err(draw_err)?;
        }
        if g > 0 {
            let yl = g as f64 * GROUP + 0.25;
            chart
                .draw_series([PathElement::new(
                    vec![(x.0, yl), (x.1, yl)],
                    AXIS.mix(0.4).stroke_width(px(1)),
                )])
                .map_err(draw_err)?;
        }
    }
    Ok(())
}

/// The figure of a report: one panel per target, side by side.
pub fn adaptive_figure(report: &AdaptiveReport) -> Result<String, PlotError> {
    let mut targets: Vec<f64> = Vec::new();
    for r in &report.results {
        if !targets.contains(&r.target) {
            targets.push(r.target);
        }
    }
    if targets.is_empty() {
        return Err(PlotError::Input("no adaptive-study results to draw".into()));
    }
    let problems = for_target(report, targets[0]).len() as u32;
    let costs = report.results.iter().flat_map(|r| {
        r.approaches
            .iter()
            .filter_map(|a| a.best().map(|b| (b.v_evaluations.max(1) as f64).log10()))
    });
    let (lo, hi) = costs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    let (lo, hi) = if lo.is_finite() {
        (lo.floor().min(1.0), hi.ceil() + 2.0)
    } else {
        (1.0, 4.0)
    };
    let chart_h = 30 + super::MARGIN_TOP + ROW_PX * (GROUP as u32) * problems + super::X_LABEL;
    let w = (NAMES + PANEL_W + super::MARGIN_RIGHT) * targets.len() as u32;
    let h = TITLE + chart_h + LEGEND_H;
    render_svg((w, h), |root| {
        let (top, rest) = root.split_vertically(px(TITLE));
        draw_title(
            &top,
            &format!(
                "Is adaptivity worth it? Cost to reach the error at every frame ({} fps)",
                report.fps
            ),
        )?;
        let (charts, legend) = rest.split_vertically(px(chart_h));
        let panels = charts.split_evenly((1, targets.len()));
        for (area, &t) in panels.iter().zip(&targets) {
            panel(area, &for_target(report, t), (lo, hi))?;
        }
        let entries: Vec<LegendEntry> = Approach::ALL
            .iter()
            .map(|&a| LegendEntry {
                color: color(a),
                swatch: Swatch::Region,
                lines: vec![
                    match a {
                        Approach::Constant => "(a) best constant Δt per scheme (m steps per frame)",
                        Approach::Stable => {
                            "(b) stability-based Δt × the largest fudge that reaches it"
                        }
                        Approach::Adaptive => {
                            "(c) adaptive pair at the loosest tolerance that reaches it"
                        }
                    }
                    .to_string(),
                ],
            })
            .collect();
        let (l1, l2) = legend.split_horizontally(px(w / 2));
        draw_legend(&l1, None, &entries)?;
        draw_legend(
            &l2,
            None,
            &[LegendEntry {
                color: AXIS,
                swatch: Swatch::Note,
                lines: vec![
                    "error: max over frames, relative to each component's range".into(),
                    "cost: v-evaluations of the run (Newton's included)".into(),
                    "each bar: the cheapest scheme of that approach".into(),
                ],
            }],
        )
    })
}
