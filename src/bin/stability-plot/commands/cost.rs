//! `stability-plot cost`: the work-precision table and the cheapest scheme for a target error.

use super::convergence::resolve_cases;
use super::{Failure, Progress, print_json, print_text, resolve_schemes, study_failure};
use crate::cli::{CostArgs, CostBy};
use stepwise::study::convergence::ConvergenceStudy;
use stepwise::study::cost::{CostMeasure, CostReport, CostStudy, WorkPrecision, rank};

/// `--target-error` and `--repeats` in range.
fn check_numbers(args: &CostArgs) -> Result<(), Failure> {
    if !(args.target_error > 0.0 && args.target_error.is_finite()) {
        return Err(Failure::Usage(format!(
            "--target-error must be positive and finite, got {}",
            args.target_error
        )));
    }
    if !(1..=1000).contains(&args.repeats) {
        return Err(Failure::Usage(format!(
            "--repeats must be 1 to 1000, got {}",
            args.repeats
        )));
    }
    Ok(())
}

pub fn run(args: CostArgs) -> Result<(), Failure> {
    if let Some(path) = &args.output {
        // Refuse an unwritable output before the study runs, not after.
        stepwise::plot::check_writable(path)?;
    }
    let schemes = resolve_schemes(&args.schemes, true)?;
    check_numbers(&args)?;
    let conv = ConvergenceStudy::default().with_levels(args.levels);
    conv.validate().map_err(study_failure)?;
    let study = CostStudy::default()
        .with_convergence(conv)
        .with_repeats(args.repeats);
    let case = resolve_cases(std::slice::from_ref(&args.problem))?.remove(0);
    let by = match args.by {
        CostBy::Seconds => CostMeasure::Seconds,
        CostBy::Evaluations => CostMeasure::Evaluations,
    };
    // wall time only when asked for: the default output is deterministic
    let timed = by == CostMeasure::Seconds;
    let mut progress = Progress::new(schemes.len() as u64, args.json);
    let mut wp = WorkPrecision {
        problem: case.name().to_string(),
        rows: Vec::new(),
    };
    for scheme in &schemes {
        progress.begin(scheme.id());
        let rows = study.run_scheme(scheme, &case, timed);
        wp.rows.extend(rows.map_err(study_failure)?);
        progress.inc();
    }
    progress.finish();
    if let Some(path) = &args.output {
        let svg = stepwise::plot::study::work_precision_figure(&wp, timed)
            .map_err(|e| Failure::Run(e.to_string()))?;
        super::write_on_success(path, &svg)?;
    }
    let ranking = rank(&wp, args.target_error, by).map_err(study_failure);
    let ids: Vec<&str> = schemes.iter().map(|s| s.id()).collect();
    let report = CostReport {
        wp: &wp,
        frames: case.frames(),
        repeats: args.repeats,
        by,
        target: args.target_error,
        ranking: ranking.as_deref().ok(),
        schemes: &ids,
    };
    if args.json {
        print_json(&report.json())?;
    } else {
        print_text(&report.text())?;
    }
    ranking.map(|_| ())
}
