//! `stability-plot energy`: the energy study as a table or JSON.

use super::{Failure, align, fmt_num, print_json, print_text, study_failure};
use crate::cli::EnergyArgs;
use stepwise::study::energy::energy_study;

pub fn run(args: EnergyArgs) -> Result<(), Failure> {
    let runs = energy_study(args.periods).map_err(study_failure)?;
    if args.json {
        return print_json(&runs);
    }
    let sci = |v: f64| format!("{v:.3e}");
    let mut rows = vec![
        [
            "problem",
            "method",
            "Δt",
            "steps",
            "v-evals",
            "first period",
            "max",
            "max/first",
            "last period",
            "drift",
            "max |ΔL|/L",
        ]
        .map(String::from)
        .to_vec(),
    ];
    for r in &runs {
        let blown = r.blew_up_in_frame.map(|f| format!("blew up in period {f}"));
        rows.push(vec![
            r.problem.name().to_string(),
            r.method.clone(),
            fmt_num(r.dt),
            r.steps.to_string(),
            r.v_evaluations.to_string(),
            sci(r.first_frame_error()),
            sci(r.max_error()),
            format!("{:.3}", r.max_error() / r.first_frame_error()),
            sci(*r.energy_error.last().unwrap_or(&f64::NAN)),
            blown.unwrap_or_else(|| r.behaviour().to_string()),
            if r.angular_momentum_error.is_empty() {
                "–".to_string()
            } else {
                sci(r.max_angular_momentum_error())
            },
        ]);
    }
    let mut text = align(&rows);
    let frames = runs.first().map_or(0, |r| r.frames);
    text.push_str(&format!(
        "\nrelative energy error |E − E₀|/|E₀|, largest per period (a frame of whole steps lasting at \
         least one period; {frames} frames on the spring); drift: monotone when every period's \
         largest error exceeds the one before, bounded when none exceeds 1.5 × the first period's, \
         grows otherwise; a run stops once the error passes 1e3.\n"
    ));
    print_text(&text)
}
