//! `stability-plot cost`: the work-precision table and the cheapest scheme for a target error.

use super::convergence::resolve_cases;
use super::{Failure, Progress, print_json, print_text, resolve_schemes, study_failure};
use crate::cli::{CostArgs, CostBy};
use serde::Serialize;
use stepwise::study::convergence::ConvergenceStudy;
use stepwise::study::cost::{CostMeasure, CostRow, CostStudy, WorkPrecision, rank};

#[derive(Serialize)]
struct RowJson {
    id: String,
    dt: f64,
    error: f64,
    v_evaluations: u64,
    /// Median wall time (with `--by seconds` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    seconds: Option<f64>,
    /// (max − min)/median of the timed samples (with `--by seconds` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    spread: Option<f64>,
}

impl From<&CostRow> for RowJson {
    fn from(r: &CostRow) -> Self {
        Self {
            id: r.id.clone(),
            dt: r.dt,
            error: r.error,
            v_evaluations: r.v_evaluations,
            seconds: r.timing.map(|t| t.median),
            spread: r.timing.map(|t| t.spread()),
        }
    }
}

#[derive(Serialize)]
struct Output {
    /// `evaluations` or `seconds`.
    by: &'static str,
    rows: Vec<RowJson>,
    cheapest: Option<RowJson>,
    /// With `--by seconds`: the cheapest and the runner-up cannot be told apart.
    #[serde(skip_serializing_if = "Option::is_none")]
    within_noise: Option<bool>,
}

/// Seconds in a readable unit.
fn fmt_secs(s: f64) -> String {
    if s < 1e-3 {
        format!("{:.1} µs", s * 1e6)
    } else if s < 1.0 {
        format!("{:.2} ms", s * 1e3)
    } else {
        format!("{s:.3} s")
    }
}

pub fn run(args: CostArgs) -> Result<(), Failure> {
    if let Some(path) = &args.output {
        // Refuse an unwritable output before the study runs, not after.
        stepwise::plot::check_writable(path)?;
    }
    let schemes = resolve_schemes(&args.schemes, true)?;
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
        wp.rows.extend(
            study
                .run_scheme(scheme, &case, timed)
                .map_err(study_failure)?,
        );
        progress.inc();
    }
    progress.finish();
    if let Some(path) = &args.output {
        let svg = stepwise::plot::study::work_precision_figure(&wp, timed)
            .map_err(|e| Failure::Run(e.to_string()))?;
        super::write_on_success(path, &svg)?;
    }
    let ranking = rank(&wp, args.target_error, by).map_err(study_failure);
    let noise = ranking.as_ref().ok().and_then(|r| {
        let (first, next) = (r.first()?, r.get(1)?);
        timed.then(|| next.within_noise_of(first))
    });
    if args.json {
        print_json(&Output {
            by: if timed { "seconds" } else { "evaluations" },
            rows: wp.rows.iter().map(RowJson::from).collect(),
            cheapest: ranking.as_ref().ok().map(|r| RowJson::from(&r[0].row)),
            within_noise: noise,
        })?;
        return ranking.map(|_| ());
    }
    let secs = |r: &CostRow| fmt_secs(r.timing.map_or(f64::NAN, |t| t.median));
    let mut text = if timed {
        format!(
            "work-precision on {} (error: max norm over {} frame times; seconds: median of {} samples, spread = (max − min)/median)\n",
            wp.problem,
            case.frames(),
            args.repeats
        )
    } else {
        format!(
            "work-precision on {} (error: max norm over {} frame times; cost: v-evaluations, deterministic; --by seconds for wall time)\n",
            wp.problem,
            case.frames(),
        )
    };
    let time_head = if timed {
        format!(" {:>12} {:>7}", "seconds", "spread")
    } else {
        String::new()
    };
    text.push_str(&format!(
        "{:<30} {:>12} {:>11} {:>9} {:>9} {:>8}{time_head}\n",
        "scheme", "Δt", "error", "v-evals", "Newton", "solves"
    ));
    for r in &wp.rows {
        let time = match r.timing {
            Some(t) => format!(" {:>12} {:>6.0}%", fmt_secs(t.median), 100.0 * t.spread()),
            None => String::new(),
        };
        text.push_str(&format!(
            "{:<30} {:>12.6e} {:>11.3e} {:>9} {:>9} {:>8}{time}\n",
            r.id, r.dt, r.error, r.v_evaluations, r.stats.newton_iterations, r.stats.linear_solves,
        ));
    }
    if let Ok(ranking) = &ranking {
        let c = &ranking[0];
        let measure = match by {
            CostMeasure::Seconds => "median wall time",
            CostMeasure::Evaluations => "v-evaluations",
        };
        let time = if timed {
            format!(", {}", secs(&c.row))
        } else {
            String::new()
        };
        text.push_str(&format!(
            "\ntarget error {:e}: cheapest by {measure} is {} (Δt = {:.6e}, error {:.3e}, {} v-evaluations{time})\n",
            args.target_error, c.row.id, c.row.dt, c.row.error, c.row.v_evaluations,
        ));
        if let Some(next) = ranking.get(1) {
            text.push_str(&format!(
                "  {:.2}× cheaper than the runner-up, {}",
                next.ratio, next.row.id
            ));
            if noise == Some(true) {
                let (a, b) = (
                    c.row.timing.expect("timed"),
                    next.row.timing.expect("timed"),
                );
                text.push_str(&format!(
                    " — within the noise: the samples overlap ({}: {} to {}; {}: {} to {}), so the order may change from run to run; --by evaluations is exact",
                    c.row.id,
                    fmt_secs(a.min),
                    fmt_secs(a.max),
                    next.row.id,
                    fmt_secs(b.min),
                    fmt_secs(b.max)
                ));
            } else if noise == Some(false) {
                text.push_str(" (beyond the noise: the timed samples do not overlap)");
            }
            text.push('\n');
        }
        let time_head = if timed {
            format!(" {:>12}", "seconds")
        } else {
            String::new()
        };
        text.push_str(&format!(
            "{:<30} {:>12} {:>11} {:>9}{time_head} {:>7}\n",
            "scheme", "Δt", "error", "v-evals", "× cost"
        ));
        for ch in ranking {
            let time = if timed {
                format!(" {:>12}", secs(&ch.row))
            } else {
                String::new()
            };
            let mark = if std::ptr::eq(ch, c) || !ch.within_noise_of(c) {
                ""
            } else {
                "  ≈ (within the noise of the cheapest)"
            };
            text.push_str(&format!(
                "{:<30} {:>12.6e} {:>11.3e} {:>9}{time} {:>7.2}{mark}\n",
                ch.row.id, ch.row.dt, ch.row.error, ch.row.v_evaluations, ch.ratio
            ));
        }
        let missing: Vec<&str> = schemes
            .iter()
            .map(|s| s.id())
            .filter(|id| !ranking.iter().any(|c| c.row.id == *id))
            .collect();
        if !missing.is_empty() {
            text.push_str(&format!(
                "not reaching the target on this ladder: {}\n",
                missing.join(", ")
            ));
        }
    }
    print_text(&text)?;
    ranking.map(|_| ())
}
