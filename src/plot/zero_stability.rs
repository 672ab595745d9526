//! `zero-stability.svg`: Forward Euler on the rotation `dx/dt = i x` (from
//! [`crate::blowup::run`]). Left: at a fixed Δt the amplitude grows without bound as t grows
//! (no absolute stability on the imaginary axis). Right: at a fixed end time the error falls
//! like Δt (zero stability, hence convergence).

use super::{
    AXIS, GRID, HouseMesh, LegendEntry, PlotError, Swatch, chart_on, draw_err, draw_legend,
    draw_title, fmt_num, px, render_svg, series_style,
};
use super::{MARGIN_RIGHT, MARGIN_TOP, X_LABEL};
use crate::blowup::{Row, Value};
use crate::scheme::forward_euler;
use num_complex::Complex64;
use plotters::prelude::*;

const TITLE: u32 = 44;
const PLOT: (u32, u32) = (400, 330);
const Y_LABEL: u32 = 70;
const LEGEND_H: u32 = 150;

/// The fixed time steps of the left panel.
pub const FIXED_DTS: [f64; 3] = [0.1, 0.03, 0.01];
/// The end time of the left panel.
pub const T_LONG: f64 = 200.0;
/// Steps to t = 1 on the right panel (Δt = 1/steps).
pub const LADDER: [usize; 8] = [10, 20, 40, 80, 160, 320, 640, 1280];

fn modulus(v: Value) -> f64 {
    match v {
        Value::Real(x) => x.abs(),
        Value::Complex { re, im } => re.hypot(im),
    }
}

fn rotation(dt: f64, steps: usize) -> Result<Vec<Row>, PlotError> {
    crate::blowup::run(&forward_euler(), Complex64::new(0.0, 1.0), dt, steps)
        .map_err(|e| PlotError::Input(e.to_string()))
}

/// One long run: its Δt and the points `(t, ln |x_n|)`.
pub type LongRun = (f64, Vec<(f64, f64)>);

/// Left panel: `(t, ln |x_n|)` for each Δt of [`FIXED_DTS`] up to [`T_LONG`] (the last point is
/// the first step at or after [`T_LONG`]).
pub fn long_run_data() -> Result<Vec<LongRun>, PlotError> {
    FIXED_DTS
        .iter()
        .map(|&dt| {
            let steps = (T_LONG / dt).round() as usize;
            let rows = rotation(dt, steps)?;
            let every = (steps / 200).max(1);
            let mut pts: Vec<(f64, f64)> = rows
                .iter()
                .step_by(every)
                .map(|r| (r.t, modulus(r.x).ln()))
                .collect();
            if !steps.is_multiple_of(every) {
                let r = rows.last().expect("steps ≥ 1");
                pts.push((r.t, modulus(r.x).ln()));
            }
            Ok((dt, pts))
        })
        .collect()
}

/// Right panel: `(Δt, error at t = 1)` for each level of [`LADDER`].
pub fn convergence_data() -> Result<Vec<(f64, f64)>, PlotError> {
    LADDER
        .iter()
        .map(|&n| {
            let dt = 1.0 / n as f64;
            let rows = rotation(dt, n)?;
            Ok((dt, rows.last().map_or(f64::NAN, |r| r.error)))
        })
        .collect()
}

/// `zero-stability.svg`.
pub fn zero_stability_figure() -> Result<String, PlotError> {
    let long = long_run_data()?;
    let conv = convergence_data()?;
    let chart_w = Y_LABEL + PLOT.0 + MARGIN_RIGHT;
    let chart_h = MARGIN_TOP + PLOT.1 + X_LABEL;
    let top = long
        .iter()
        .flat_map(|(_, p)| p.iter().map(|q| q.1))
        .fold(1.0, f64::max)
        * 1.1;
    let mut entries: Vec<LegendEntry> = long
        .iter()
        .enumerate()
        .map(|(k, (dt, pts))| LegendEntry {
            color: series_style(k).0,
            swatch: Swatch::Line,
            lines: vec![format!(
                "Δt = {}: |x| = {} at t = {}",
                fmt_num(*dt, 2),
                fmt_num(pts.last().map_or(f64::NAN, |p| p.1.exp()), 3),
                fmt_num(T_LONG, 3)
            )],
        })
        .collect();
    entries.push(LegendEntry {
        color: RGBColor(0x30, 0x30, 0x30),
        swatch: Swatch::Dot,
        lines: vec!["error at t = 1 (right); grey line: slope 1 (first order)".into()],
    });
    render_svg((2 * chart_w, TITLE + chart_h + LEGEND_H), |root| {
        let (head, rest) = root.split_vertically(px(TITLE));
        draw_title(
            &head,
            "Forward Euler on dx/dt = ix: unstable at every fixed Δt, yet convergent",
        )?;
        let (charts, legend) = rest.split_vertically(px(chart_h));
        let (left, right) = charts.split_horizontally(px(chart_w));
        let mut c = chart_on(&left, 0.0..T_LONG, -0.05 * top..top, Y_LABEL)?;
        c.configure_mesh()
            .x_labels(6)
            .y_labels(6)
            .x_label_formatter(&|v| fmt_num(*v, 3))
            .y_label_formatter(&|v: &f64| fmt_num(if v.abs() < 1e-12 { 0.0 } else { *v }, 2))
            .house(
                "t (fixed Δt, t → ∞)",
                "ln |x_n|  (exact: 0)",
                GRID.stroke_width(px(1)),
            )
            .draw()
            .map_err(draw_err)?;
        for (k, (_, pts)) in long.iter().enumerate() {
            c.draw_series(std::iter::once(PathElement::new(
                pts.clone(),
                series_style(k).0.stroke_width(px(2)),
            )))
            .map_err(draw_err)?;
        }
        // right: log10(error) against log10(Δt)
        let lx: Vec<(f64, f64)> = conv.iter().map(|&(d, e)| (d.log10(), e.log10())).collect();
        let (x0, x1) = (lx.last().unwrap().0 - 0.2, lx[0].0 + 0.2);
        let (y0, y1) = (lx.last().unwrap().1 - 0.8, lx[0].1 + 0.4);
        let mut c = chart_on(&right, x0..x1, y0..y1, Y_LABEL)?;
        // decades only: 10^k at integer k
        let pow = |v: &f64| {
            if (v - v.round()).abs() < 1e-9 {
                format!("1e{}", fmt_num(v.round(), 2))
            } else {
                String::new()
            }
        };
        c.configure_mesh()
            .x_labels(12)
            .y_labels(12)
            .x_label_formatter(&pow)
            .y_label_formatter(&pow)
            .house(
                "Δt (fixed t = 1, Δt → 0)",
                "error at t = 1",
                GRID.stroke_width(px(1)),
            )
            .draw()
            .map_err(draw_err)?;
        let (a, b) = (lx[0], *lx.last().unwrap());
        c.draw_series(std::iter::once(PathElement::new(
            // slope 1, half a decade below the data
            vec![(a.0, a.1 - 0.5), (b.0, a.1 - 0.5 + (b.0 - a.0))],
            AXIS.stroke_width(px(1)),
        )))
        .map_err(draw_err)?;
        let ink = RGBColor(0x30, 0x30, 0x30);
        c.draw_series(std::iter::once(PathElement::new(
            lx.clone(),
            ink.stroke_width(px(2)),
        )))
        .map_err(draw_err)?;
        c.draw_series(lx.iter().map(|&p| Circle::new(p, px(4), ink.filled())))
            .map_err(draw_err)?;
        draw_legend(&legend, None, &entries)
    })
}
