//! `stability-plot convergence`: the Δt ladder, errors and observed order per scheme and problem.

use super::{Failure, Progress, print_json, print_text, resolve_schemes, study_failure};
use crate::cli::ConvergenceArgs;
use stepwise::study::convergence::{
    self as conv, Case, Convergence, ConvergenceReport, ConvergenceStudy,
};
use stepwise::study::problems::{Problem, SMOOTH};

/// The cases named by `--problem` (default: the smooth set).
pub fn resolve_cases(problems: &[String]) -> Result<Vec<Case<Problem>>, Failure> {
    let specs: Vec<String> = if problems.is_empty() {
        SMOOTH.iter().map(|s| s.to_string()).collect()
    } else {
        problems.to_vec()
    };
    specs
        .iter()
        .map(|spec| {
            let p = Problem::by_name(spec)?;
            Case::from_problem(spec.trim(), p, conv::DEFAULT_FRAMES).map_err(study_failure)
        })
        .collect()
}

pub fn run(args: ConvergenceArgs) -> Result<(), Failure> {
    if let Some(path) = &args.output {
        // Refuse an unwritable output before the study runs, not after.
        stepwise::plot::check_writable(path)?;
    }
    let mut schemes = resolve_schemes(&args.schemes, true)?;
    if args.schemes.schemes.is_empty() && args.schemes.tableaux.is_empty() {
        // the default set leaves out the fifth-order pairs (see --help)
        schemes.retain(|s| conv::in_default_set(s.nominal_order()));
    }
    ConvergenceStudy::default()
        .with_levels(args.levels)
        .validate()
        .map_err(study_failure)?;
    let cases = resolve_cases(&args.problems)?;
    let mut progress = Progress::new((cases.len() * schemes.len()) as u64, args.json);
    let mut results: Vec<Convergence> = Vec::new();
    for case in &cases {
        for scheme in &schemes {
            progress.begin(&format!("{} on {}", scheme.id(), case.name()));
            let study = ConvergenceStudy::for_order(scheme.nominal_order(), args.levels);
            results.push(study.run(scheme, case).map_err(study_failure)?);
            progress.inc();
        }
    }
    progress.finish();
    if let Some(path) = &args.output {
        let names: Vec<&str> = cases.iter().map(|c| c.name()).collect();
        let svg = stepwise::plot::study::convergence_figure(&conv::panels(&names, &results))
            .map_err(|e| Failure::Run(e.to_string()))?;
        super::write_on_success(path, &svg)?;
    }
    if args.json {
        print_json(
            &results
                .iter()
                .map(ConvergenceReport::from)
                .collect::<Vec<_>>(),
        )?;
    } else {
        print_text(&conv::report_text(&results))?;
    }
    conv::untrustworthy(&results).map_or(Ok(()), |m| Err(Failure::Run(m)))
}
