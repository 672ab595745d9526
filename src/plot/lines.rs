//! Line figures: the lecture's blow-up demo and "Monotonicity and implicit methods".

use super::{
    AXIS, GRID, HouseMesh, LegendEntry, PlotError, Swatch, draw_err, draw_legend, draw_title,
    fmt_num, px, render_svg, series_style,
};
use super::{MARGIN_RIGHT, MARGIN_TOP, X_LABEL, chart_on};
use crate::blowup::{Row, Value};
use crate::scheme::{Scheme, backward_euler, forward_euler, trapezoid};
use num_complex::Complex64;
use plotters::prelude::*;

const TITLE: u32 = 44;
const LEGEND_W: u32 = 340;
const PLOT: (u32, u32) = (620, 420);
const Y_LABEL: u32 = 62;

fn real(v: Value) -> f64 {
    match v {
        Value::Real(x) => x,
        Value::Complex { re, .. } => re,
    }
}

/// One scheme's demo run on `dx/dt = λx`, `x(0) = 1`.
#[derive(Debug, Clone, PartialEq)]
pub struct DemoSeries {
    /// The legend's first line.
    pub name: String,
    /// Time step.
    pub dt: f64,
    /// `(t_n, x_n)`.
    pub points: Vec<(f64, f64)>,
    /// The amplification factor per step.
    pub factor: f64,
}

impl DemoSeries {
    /// Step `scheme` `steps` times with `dt` on `dx/dt = λx` (λ real).
    pub fn run(scheme: &Scheme, lambda: f64, dt: f64, steps: usize) -> Result<Self, PlotError> {
        let rows: Vec<Row> = crate::blowup::run(scheme, Complex64::new(lambda, 0.0), dt, steps)
            .map_err(|e| PlotError::Input(e.to_string()))?;
        let points: Vec<(f64, f64)> = rows.iter().map(|r| (r.t, real(r.x))).collect();
        let factor = points.get(1).map(|p| p.1).unwrap_or(1.0);
        Ok(Self {
            name: scheme.name().to_string(),
            dt,
            points,
            factor,
        })
    }
}

/// `10^k` with a superscript exponent.
pub(crate) fn pow10_label(k: f64) -> String {
    let k = k.round() as i64;
    let sup = |c: char| match c {
        '-' => '⁻',
        '0' => '⁰',
        '1' => '¹',
        '2' => '²',
        '3' => '³',
        '4' => '⁴',
        '5' => '⁵',
        '6' => '⁶',
        '7' => '⁷',
        '8' => '⁸',
        _ => '⁹',
    };
    format!("10{}", k.to_string().chars().map(sup).collect::<String>())
}

/// The blow-up demo's data: Forward Euler, Backward Euler and the trapezoidal rule with Δt = 11
/// on `dx/dt = −x` (5 steps).
pub fn blowup_data() -> Result<Vec<DemoSeries>, PlotError> {
    [forward_euler(), backward_euler(), trapezoid()]
        .iter()
        .map(|s| DemoSeries::run(s, -1.0, 11.0, 5))
        .collect()
}

/// `blowup.svg`: `log₁₀|x|` against t, filled markers where x > 0 and open ones where x < 0, so
/// the sign flips stay visible on the log scale; the exact `e^{−t}` as a line.
pub fn blowup_figure() -> Result<String, PlotError> {
    let series = blowup_data()?;
    let t_max = series[0].points.last().map(|p| p.0).unwrap_or(55.0);
    let (y0, y1) = (-26.0, 6.0);
    let mut entries: Vec<LegendEntry> = series
        .iter()
        .enumerate()
        .map(|(k, s)| LegendEntry {
            color: series_style(k).0,
            swatch: Swatch::Dot,
            lines: vec![
                format!("{}, Δt = {}", s.name, fmt_num(s.dt, 3)),
                format!("x_n = ({})ⁿ", fmt_num(s.factor, 4)),
            ],
        })
        .collect();
    entries.push(LegendEntry {
        color: RGBColor(0x30, 0x30, 0x30),
        swatch: Swatch::Line,
        lines: vec!["exact x = e^(−t)".into()],
    });
    entries.push(LegendEntry {
        color: AXIS,
        swatch: Swatch::Note,
        lines: vec![
            "filled marker: x > 0".into(),
            "open marker: x < 0 (sign flip)".into(),
        ],
    });
    let chart_w = Y_LABEL + PLOT.0 + MARGIN_RIGHT;
    let chart_h = MARGIN_TOP + PLOT.1 + X_LABEL;
    render_svg((chart_w + LEGEND_W, TITLE + chart_h), |root| {
        let (top, rest) = root.split_vertically(px(TITLE));
        draw_title(
            &top,
            "Blow-up: dx/dt = −x, x(0) = 1, with Δt = 11 (log scale of |x|)",
        )?;
        let (left, right) = rest.split_horizontally(px(chart_w));
        let mut chart = chart_on(&left, -1.0..t_max + 2.0, y0..y1, Y_LABEL)?;
        chart
            .configure_mesh()
            .x_labels(12)
            .y_labels(9)
            .x_label_formatter(&|v| fmt_num(*v, 3))
            .y_label_formatter(&|v| pow10_label(*v))
            .house("t", "|x|", GRID.stroke_width(px(1)))
            .draw()
            .map_err(draw_err)?;
        // log₁₀ e^{−t} = −t / ln 10: a straight line.
        let exact = vec![(0.0, 0.0), (t_max, -t_max / std::f64::consts::LN_10)];
        chart
            .draw_series(std::iter::once(PathElement::new(
                exact,
                RGBColor(0x30, 0x30, 0x30).stroke_width(px(2)),
            )))
            .map_err(draw_err)?;
        for (k, s) in series.iter().enumerate() {
            let c = series_style(k).0;
            let pts: Vec<(f64, f64)> = s
                .points
                .iter()
                .map(|&(t, x)| (t, x.abs().log10().clamp(y0, y1)))
                .collect();
            chart
                .draw_series(std::iter::once(PathElement::new(
                    pts.clone(),
                    c.mix(0.6).stroke_width(px(1)),
                )))
                .map_err(draw_err)?;
            for (&(t, x), &(_, ly)) in s.points.iter().zip(&pts) {
                let style = if x >= 0.0 {
                    c.filled()
                } else {
                    c.stroke_width(px(2))
                };
                chart
                    .draw_series([
                        Circle::new((t, ly), px(6), WHITE.filled()),
                        Circle::new((t, ly), px(5), style),
                    ])
                    .map_err(draw_err)?;
            }
        }
        draw_legend(&right, None, &entries)
    })
}

/// The oscillation demo's data on the stiff decay `dx/dt = −10x`: Forward Euler at its stability
/// limit Δt = 0.2 (R = −1), the trapezoidal rule and Backward Euler with Δt = 1 (R = −2/3 and
/// 1/11).
pub fn oscillation_data() -> Result<Vec<DemoSeries>, PlotError> {
    Ok(vec![
        DemoSeries::run(&forward_euler(), -10.0, 0.2, 30)?,
        DemoSeries::run(&trapezoid(), -10.0, 1.0, 6)?,
        DemoSeries::run(&backward_euler(), -10.0, 1.0, 6)?,
    ])
}

/// `oscillation.svg`: the lecture's "Monotonicity and implicit methods".
pub fn oscillation_figure() -> Result<String, PlotError> {
    let series = oscillation_data()?;
    let t_max = 6.0;
    let mut entries: Vec<LegendEntry> = series
        .iter()
        .enumerate()
        .map(|(k, s)| LegendEntry {
            color: series_style(k).0,
            swatch: Swatch::Line,
            lines: vec![
                format!("{}, Δt = {}", s.name, fmt_num(s.dt, 3)),
                format!("R = {} per step", fmt_num(s.factor, 4)),
            ],
        })
        .collect();
    entries.push(LegendEntry {
        color: RGBColor(0x30, 0x30, 0x30),
        swatch: Swatch::Line,
        lines: vec!["exact x = e^(−10t)".into()],
    });
    entries.push(LegendEntry {
        color: AXIS,
        swatch: Swatch::Note,
        lines: vec![
            "Forward Euler at its limit: x₀, −x₀, x₀, …".into(),
            "trapezoid: stable, but oscillates".into(),
            "Backward Euler: smooth decay, no sign flips".into(),
        ],
    });
    let chart_w = Y_LABEL + PLOT.0 + MARGIN_RIGHT;
    let chart_h = MARGIN_TOP + PLOT.1 + X_LABEL;
    render_svg((chart_w + LEGEND_W, TITLE + chart_h), |root| {
        let (top, rest) = root.split_vertically(px(TITLE));
        draw_title(
            &top,
            "Monotonicity and implicit methods: dx/dt = −10x, x(0) = 1",
        )?;
        let (left, right) = rest.split_horizontally(px(chart_w));
        let mut chart = chart_on(&left, -0.1..t_max + 0.1, -1.25..1.25, Y_LABEL)?;
        chart
            .configure_mesh()
            .x_labels(13)
            .y_labels(11)
            .x_label_formatter(&|v| fmt_num(*v, 3))
            .y_label_formatter(&|v: &f64| fmt_num(if v.abs() < 1e-12 { 0.0 } else { *v }, 3))
            .house("t", "x", GRID.stroke_width(px(1)))
            .draw()
            .map_err(draw_err)?;
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(-0.1, 0.0), (t_max + 0.1, 0.0)],
                AXIS.stroke_width(px(1)),
            )))
            .map_err(draw_err)?;
        let exact: Vec<(f64, f64)> = (0..=300)
            .map(|k| {
                let t = t_max * k as f64 / 300.0;
                (t, (-10.0 * t).exp())
            })
            .collect();
        chart
            .draw_series(std::iter::once(PathElement::new(
                exact,
                RGBColor(0x30, 0x30, 0x30).stroke_width(px(2)),
            )))
            .map_err(draw_err)?;
        for (k, s) in series.iter().enumerate() {
            let c = series_style(k).0;
            let w = if k == 0 { 1 } else { 3 };
            chart
                .draw_series(std::iter::once(PathElement::new(
                    s.points.clone(),
                    c.stroke_width(px(w)),
                )))
                .map_err(draw_err)?;
            chart
                .draw_series(s.points.iter().map(|&p| Circle::new(p, px(4), c.filled())))
                .map_err(draw_err)?;
        }
        draw_legend(&right, None, &entries)
    })
}
