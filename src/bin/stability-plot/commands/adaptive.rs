//! `stability-plot adaptive`: is adaptivity worth it? The study's table (or JSON) and figure.

use super::{Failure, print_json, print_text, study_failure};
use crate::cli::AdaptiveArgs;
use stepwise::study::adaptive::{AdaptiveStudy, FPS, Run};

fn fmt_run(r: &Run) -> String {
    format!(
        "{:<15} {:<20} {:>10.3e} {:>9} {:>9}",
        r.scheme,
        r.setting.describe(),
        r.error,
        r.v_evaluations,
        r.jacobian_evaluations
    )
}

pub fn run(args: AdaptiveArgs) -> Result<(), Failure> {
    if let Some(path) = &args.output {
        stepwise::plot::check_writable(path)?;
    }
    let study = AdaptiveStudy::default()
        .with_problems(&args.problems)?
        .with_targets(&args.targets);
    study.validate().map_err(study_failure)?;
    let report = study.run().map_err(|e| match e {
        stepwise::Error::Study(e) => study_failure(e),
        e => Failure::Usage(e.to_string()),
    })?;
    if let Some(path) = &args.output {
        let svg = stepwise::plot::adaptive::adaptive_figure(&report)
            .map_err(|e| Failure::Run(e.to_string()))?;
        super::write_on_success(path, &svg)?;
    }
    if args.json {
        return print_json(&report);
    }
    let mut text = format!(
        "cost in v-evaluations to reach the target error at every frame ({FPS} fps); error: max over the frames, relative to each component's range\n"
    );
    text.push_str(&format!(
        "{:<20} {:>6} {:<18} {:<15} {:<20} {:>10} {:>9} {:>9}\n",
        "problem", "target", "approach", "scheme", "setting", "error", "v-evals", "Jacobians"
    ));
    for r in &report.results {
        for (k, a) in r.approaches.iter().enumerate() {
            let (p, t) = if k == 0 {
                (r.problem.clone(), format!("{:e}", r.target))
            } else {
                (String::new(), String::new())
            };
            let row = match (a.measured, a.best()) {
                (false, _) => "not measured on this problem".to_string(),
                (true, None) => "no scheme reaches the target".to_string(),
                (true, Some(run)) => fmt_run(run),
            };
            text.push_str(&format!(
                "{p:<20} {t:>6} {:<18} {row}\n",
                a.approach.as_str()
            ));
        }
    }
    text.push('\n');
    for r in &report.results {
        text.push_str(&r.verdict());
        text.push('\n');
    }
    print_text(&text)
}
