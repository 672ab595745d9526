//! The stiff-drag scene on the stability plot: `z = λΔt` for drag `λ = −k/m = −100 /s` at the
//! frame Δt = 1/24 s (outside Forward Euler's disc `|1 + z| ≤ 1`, inside Backward Euler's region
//! `|1 − z| ≥ 1`) and at the 3 substeps of `dt = "stable"`.
//!
//! `cargo run --example stiff_drag_z -- book/src/stiff-drag-z.svg`

use plotters::prelude::*;
use stepwise::analysis::StabilityFunction;
use stepwise::particles::Scene;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "book/src/stiff-drag-z.svg".into());
    let scene = Scene::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenes/stiff-drag.toml"
    )))?;
    let (world, _) = scene.build(None, None)?;
    let lambda = world.eigenvalues()[0].re; // −k/m from the scene's drag
    let dt = world.frame_dt();
    let fe = StabilityFunction::from_tableau(stepwise::scheme::forward_euler().tableau());
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (640, 360)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption("stiff drag: z = λΔt, λ = −k/m", ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(40)
            .build_cartesian_2d(-5.0..3.0, -2.25..2.25)?;
        chart
            .configure_mesh()
            .x_desc("Re z")
            .y_desc("Im z")
            .draw()?;
        let circle = |cx: f64| {
            (0..=200).map(move |i| {
                let a = std::f64::consts::TAU * f64::from(i) / 200.0;
                (cx + a.cos(), a.sin())
            })
        };
        chart
            .draw_series(std::iter::once(Polygon::new(
                circle(-1.0).collect::<Vec<_>>(),
                BLUE.mix(0.2),
            )))?
            .label("forward Euler stable: |1 + z| ≤ 1")
            .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 15, y + 5)], BLUE.mix(0.2).filled()));
        chart
            .draw_series(LineSeries::new(circle(1.0), RED))?
            .label("backward Euler unstable only inside |1 − z| < 1")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 15, y)], RED));
        for (z, label) in [
            (lambda * dt, "frame Δt = 1/24 s"),
            (lambda * dt / 3.0, "3 substeps (dt = \"stable\")"),
        ] {
            let r = fe.amplification_real(z).abs();
            chart.draw_series(std::iter::once(Circle::new((z, 0.0), 5, BLACK.filled())))?;
            chart.draw_series(std::iter::once(Text::new(
                format!("z = {z:.2}: {label}, |R_FE| = {r:.2}"),
                (z + 0.1, if z < -3.0 { 0.35 } else { -0.35 }),
                ("sans-serif", 13),
            )))?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()?;
        root.present()?;
    }
    let tmp = format!("{out}.tmp");
    std::fs::write(&tmp, svg)?;
    std::fs::rename(&tmp, &out)?;
    Ok(())
}
