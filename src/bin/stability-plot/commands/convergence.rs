//! `stability-plot convergence`: the Δt ladder, errors and observed order per scheme and problem.

use super::{Failure, Progress, print_json, print_text, resolve_schemes, study_failure};
use crate::cli::ConvergenceArgs;
use serde::Serialize;
use stepwise::study::convergence::{Case, Convergence, ConvergenceStudy, HIGH_ORDER};
use stepwise::study::problems::{Problem, SMOOTH};

#[derive(Serialize)]
struct LevelJson {
    dt: f64,
    error: Option<f64>,
}

#[derive(Serialize)]
struct StudyJson {
    id: String,
    problem: String,
    nominal_order: Option<u32>,
    observed_order: Option<f64>,
    levels: Vec<LevelJson>,
}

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
            Case::from_problem(spec.trim(), p, stepwise::study::convergence::DEFAULT_FRAMES)
                .map_err(study_failure)
        })
        .collect()
}

fn fmt_e(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.3e}")
    } else {
        "failed".into()
    }
}

pub fn run(args: ConvergenceArgs) -> Result<(), Failure> {
    if let Some(path) = &args.output {
        // Refuse an unwritable output before the study runs, not after.
        stepwise::plot::check_writable(path)?;
    }
    let mut schemes = resolve_schemes(&args.schemes, true)?;
    if args.schemes.schemes.is_empty() && args.schemes.tableaux.is_empty() {
        // The default set leaves out the fifth-order pairs: even on their own ladder (below)
        // most of the smooth problems give no trustworthy fit for them (see --help).
        schemes.retain(|s| s.nominal_order().is_none_or(|p| p < HIGH_ORDER));
    }
    // fifth order and above: the high-order ladder (the default one reaches round-off within
    // about three levels)
    let study_for = |s: &stepwise::scheme::Scheme| {
        if s.nominal_order().is_some_and(|p| p >= HIGH_ORDER) {
            ConvergenceStudy::high_order()
        } else {
            ConvergenceStudy::default().with_levels(args.levels)
        }
    };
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
            results.push(study_for(scheme).run(scheme, case).map_err(study_failure)?);
            progress.inc();
        }
    }
    progress.finish();
    if let Some(path) = &args.output {
        let panels: Vec<(String, Vec<Convergence>)> = cases
            .iter()
            .map(|c| {
                (
                    c.name().to_string(),
                    results
                        .iter()
                        .filter(|r| r.problem == c.name())
                        .cloned()
                        .collect(),
                )
            })
            .collect();
        let svg = stepwise::plot::study::convergence_figure(&panels)
            .map_err(|e| Failure::Run(e.to_string()))?;
        super::write_on_success(path, &svg)?;
    }
    if args.json {
        let out: Vec<StudyJson> = results
            .iter()
            .map(|r| StudyJson {
                id: r.id.clone(),
                problem: r.problem.clone(),
                nominal_order: r.nominal_order,
                observed_order: r.observed_order().ok(),
                levels: r
                    .levels
                    .iter()
                    .map(|l| LevelJson {
                        dt: l.dt,
                        error: l.error.is_finite().then_some(l.error),
                    })
                    .collect(),
            })
            .collect();
        print_json(&out)?;
    } else {
        let mut text = String::new();
        for r in &results {
            let nominal = r
                .nominal_order
                .map_or("unknown".to_string(), |p| p.to_string());
            let observed = match &r.fit {
                Ok(f) => format!(
                    "observed {:.3} (fit on levels {}–{})",
                    f.order, f.first, f.last
                ),
                Err(_) => "observed: not trustworthy".to_string(),
            };
            text.push_str(&format!(
                "{} on {}: nominal order {nominal}, {observed}\n",
                r.id, r.problem
            ));
            text.push_str(&format!(
                "  {:>5}  {:>12}  {:>10}  {:>11}  {:>11}  {:>7}  {:>8}  class\n",
                "level", "Δt", "steps", "error", "final error", "order", "v-evals"
            ));
            let q = r.local_orders();
            for (k, l) in r.levels.iter().enumerate() {
                let order = if k == 0 || !q[k - 1].is_finite() {
                    "".to_string()
                } else {
                    format!("{:.3}", q[k - 1])
                };
                text.push_str(&format!(
                    "  {k:>5}  {:>12.6e}  {:>10}  {:>11}  {:>11}  {order:>7}  {:>8}  {}\n",
                    l.dt,
                    l.steps,
                    fmt_e(l.error),
                    fmt_e(l.final_error),
                    l.stats.v_evaluations,
                    l.class.as_str()
                ));
            }
            text.push('\n');
        }
        text.push_str(&format!(
            "{:<34} {:<18} {:>7} {:>9}\n",
            "scheme", "problem", "nominal", "observed"
        ));
        for r in &results {
            text.push_str(&format!(
                "{:<34} {:<18} {:>7} {:>9}\n",
                r.id,
                r.problem,
                r.nominal_order.map_or("?".to_string(), |p| p.to_string()),
                r.observed_order()
                    .map_or("—".to_string(), |p| format!("{p:.3}"))
            ));
        }
        print_text(&text)?;
    }
    let failed: Vec<String> = results
        .iter()
        .filter_map(|r| {
            r.fit
                .as_ref()
                .err()
                .map(|e| match r.drifting_at_round_off() {
                    Some((from, to)) => format!(
                        "{} on {}: {e}; the local orders are still {} ({from:.2} → {to:.2}) where \
                         the error reaches round-off: on this problem the scheme's asymptotic \
                         regime lies below double-precision round-off",
                        r.id,
                        r.problem,
                        if to < from { "falling" } else { "rising" }
                    ),
                    None => format!("{} on {}: {e}", r.id, r.problem),
                })
        })
        .collect();
    match failed.len() {
        0 => Ok(()),
        1 => Err(Failure::Run(failed[0].clone())),
        n => Err(Failure::Run(format!(
            "{n} fits are not trustworthy; first: {}",
            failed[0]
        ))),
    }
}
