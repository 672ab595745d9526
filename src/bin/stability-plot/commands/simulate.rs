//! `stability-plot simulate`: a built-in problem stepped frame by frame.

use super::{Failure, fmt_num, print_json};
use crate::cli::SimulateArgs;
use serde::Serialize;
use stepwise::error::StepError;
use stepwise::integrate::frames::check_step_budget;
use stepwise::integrate::{DtPolicy, ImplicitSolve, Stats, StepParams, Stepper};
use stepwise::study::problems::Problem;

#[derive(Serialize)]
struct FrameJson {
    t: f64,
    x: Vec<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    error: Option<f64>,
}

#[derive(Serialize)]
struct Output {
    scheme: String,
    problem: String,
    frames: Vec<FrameJson>,
    stats: Stats,
}

/// Bad input (exit 2) or a failed run (exit 1).
fn classify(e: StepError) -> Failure {
    match e {
        StepError::BadDt { .. } | StepError::BadFrames { .. } | StepError::BadParameter { .. } => {
            Failure::Usage(e.to_string())
        }
        _ => Failure::Run(e.to_string()),
    }
}

pub fn run(args: SimulateArgs) -> Result<(), Failure> {
    let scheme = match (&args.tableau, &args.scheme) {
        (Some(path), _) => stepwise::scheme::from_toml_file(path)?,
        (None, Some(spec)) => stepwise::scheme::by_spec(spec)?,
        (None, None) => return Err(Failure::Usage("give --scheme ID or --tableau FILE".into())),
    };
    let problem = Problem::by_name(&args.problem)?;
    let policy = match args.dt.trim() {
        "stable" => DtPolicy::Stable,
        s => {
            let dt: f64 = s.parse().map_err(|_| {
                Failure::Usage(format!(
                    "--dt must be a positive number or `stable`, got `{s}`"
                ))
            })?;
            DtPolicy::Constant(dt)
        }
    };
    let t_end = args.t_end.unwrap_or(problem.default_t_end());
    if !(t_end > 0.0 && t_end.is_finite()) {
        return Err(Failure::Usage(format!(
            "--t-end must be positive and finite, got {t_end}"
        )));
    }
    if args.frames == 0 {
        return Err(Failure::Usage("--frames must be at least 1, got 0".into()));
    }
    const MAX_FRAMES: usize = 1_000_000;
    if args.frames > MAX_FRAMES {
        return Err(Failure::Usage(format!(
            "--frames must be at most {MAX_FRAMES}, got {}",
            args.frames
        )));
    }
    let mut params = StepParams::default()
        .with_fudge(args.fudge)
        .with_line_search(!args.no_line_search);
    if args.semi_implicit {
        params = params.with_implicit(ImplicitSolve::Linearised);
    }
    let mut stepper = Stepper::new(&scheme, params).map_err(classify)?;
    policy.validate().map_err(classify)?;
    if let DtPolicy::Constant(dt) = policy {
        // the controller's step cap, known before the run: bad input (exit 2)
        check_step_budget(0.0, t_end, dt, params.max_steps)
            .map_err(|e| Failure::Usage(e.to_string()))?;
    }
    let frame_dt = t_end / args.frames as f64;
    let mut x = problem.initial_state();
    let mut frames = Vec::new();
    if !args.json {
        println!(
            "{} on {} to t = {}, {} frames, Δt = {}",
            scheme.name(),
            problem.name(),
            fmt_num(t_end),
            args.frames,
            args.dt
        );
        let err_head = if problem.exact(0.0).is_some() {
            "  max |x - exact|"
        } else {
            ""
        };
        println!("{:>6}  {:>16}  x{err_head}", "frame", "t");
    }
    let json = args.json;
    let result = stepper.run_frames(
        &problem,
        0.0,
        &mut x,
        frame_dt,
        args.frames,
        policy,
        |k, t, x| {
            let error = problem.exact(t).map(|e| {
                e.iter()
                    .zip(x)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max)
            });
            if json {
                frames.push(FrameJson {
                    t,
                    x: x.to_vec(),
                    error,
                });
            } else {
                let xs: Vec<String> = x.iter().map(|v| format!("{v:.10e}")).collect();
                let e = error.map(|e| format!("  {e:.3e}")).unwrap_or_default();
                println!("{k:>6}  {:>16}  [{}]{e}", fmt_num(t), xs.join(", "));
            }
        },
    );
    let stats = *stepper.stats();
    if let Err(e) = result {
        return Err(match classify(e) {
            Failure::Run(m) => Failure::Run(format!("{} on {}: {m}", scheme.id(), problem.name())),
            other => other,
        });
    }
    if json {
        return print_json(&Output {
            scheme: scheme.id().to_string(),
            problem: problem.name().to_string(),
            frames,
            stats,
        });
    }
    println!(
        "steps {}, v-evaluations {}, Jacobians {}, linear solves {}, Newton iterations {}, \
         line-search backtracks {}, rejected steps {}, halvings {}",
        stats.steps,
        stats.v_evaluations,
        stats.jacobian_evaluations,
        stats.linear_solves,
        stats.newton_iterations,
        stats.line_search_backtracks,
        stats.rejected_steps,
        stats.halvings
    );
    Ok(())
}
