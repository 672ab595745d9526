//! `stability-plot simulate`: a built-in problem stepped frame by frame.

use super::{Failure, fmt_num, print_json, print_text};
use crate::cli::SimulateArgs;
use serde::Serialize;
use stepwise::analysis::StableDt;
use stepwise::error::StepError;
use stepwise::integrate::{DtPolicy, Frame, FrameSteps, ImplicitSolve, Stats, StepParams, Stepper};
use stepwise::study::problems::Problem;

#[derive(Serialize)]
struct FrameJson {
    t: f64,
    x: Vec<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    error: Option<f64>,
    /// Accepted steps from the frame before.
    steps: u64,
    #[serde(skip_serializing_if = "Option::is_none")]
    dt_min: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    dt_max: Option<f64>,
}

#[derive(Serialize)]
struct Output {
    scheme: String,
    problem: String,
    /// The Δt used when every frame took the same steps.
    dt_used: Option<String>,
    dt_reason: String,
    warnings: Vec<String>,
    frames: Vec<FrameJson>,
    stats: Stats,
}

/// `--rtol` when not given (SciPy's and MATLAB's default).
const DEFAULT_RTOL: f64 = 1e-3;
/// `--atol` when not given (SciPy's and MATLAB's default).
const DEFAULT_ATOL: f64 = 1e-6;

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
    let (method, name) = match (&args.tableau, &args.scheme) {
        (Some(path), _) => {
            let s = stepwise::scheme::from_toml_file(path)?;
            (stepwise::integrate::method_for(&s), s.name().to_string())
        }
        (None, Some(spec)) => {
            let name = match stepwise::scheme::splitting_by_id(spec) {
                Some(s) => s.name().to_string(),
                None => stepwise::scheme::by_spec(spec)?.name().to_string(),
            };
            (stepwise::integrate::method_by_spec(spec)?, name)
        }
        (None, None) => return Err(Failure::Usage("give --scheme ID or --tableau FILE".into())),
    };
    let problem = Problem::by_name(&args.problem)?;
    let policy = match args.dt.trim() {
        "stable" => DtPolicy::Stable,
        "adaptive" => DtPolicy::Adaptive {
            rtol: args.rtol.unwrap_or(DEFAULT_RTOL),
            atol: args.atol.unwrap_or(DEFAULT_ATOL),
        },
        s => {
            let dt: f64 = s.parse().map_err(|_| {
                Failure::Usage(format!(
                    "--dt must be a positive number or `stable`, got `{s}`"
                ))
            })?;
            DtPolicy::Constant(dt)
        }
    };
    if let Some(split) = args
        .scheme
        .as_deref()
        .and_then(stepwise::scheme::splitting_by_id)
    {
        use stepwise::integrate::System;
        if problem.partition().is_none() {
            return Err(Failure::Usage(format!(
                "{} is a splitting method for second-order motion (x' = v, v' = a): problem `{}` \
                 is first order; use it on spring or van-der-pol, or pick a Runge–Kutta scheme",
                split.id(),
                problem.name()
            )));
        }
        if policy == DtPolicy::Stable {
            let bound = stepwise::analysis::oscillator::stability_bound(&split);
            return Err(Failure::Usage(format!(
                "{} has no R(z), so no stability-based Δt: on an oscillator of frequency ω it is \
                 stable for ωΔt < {bound} (info --scheme {}); give --dt",
                split.id(),
                split.id()
            )));
        }
    }
    if !matches!(policy, DtPolicy::Adaptive { .. }) && (args.rtol.is_some() || args.atol.is_some())
    {
        return Err(Failure::Usage(
            "--rtol and --atol are the tolerances of --dt adaptive; give --dt adaptive".into(),
        ));
    }
    if matches!(policy, DtPolicy::Adaptive { .. })
        && method
            .scheme()
            .is_none_or(|s| s.tableau().b_hat().is_none())
    {
        return Err(Failure::Usage(format!(
            "--dt adaptive needs an error estimate, and {} has no embedded weights b_hat; use a \
             pair (dormand-prince, bogacki-shampine, tsitouras5, heun-euler, tr-bdf2) or a \
             tableau with b_hat",
            method.id()
        )));
    }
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
    let mut stepper = Stepper::with_method(method, params).map_err(classify)?;
    let id = stepper.id().to_string();
    policy.validate().map_err(classify)?;
    if let DtPolicy::Constant(dt) = policy {
        // the step cap and the work budget, known before the run: bad input (exit 2)
        stepper
            .check_fixed_dt(0.0, t_end, dt)
            .map_err(|e| Failure::Usage(e.to_string()))?;
    }
    let frame_dt = t_end / args.frames as f64;
    let mut frames: Vec<Frame> = Vec::with_capacity(args.frames + 1);
    let mut failure = None;
    for f in stepper.frames(
        &problem,
        0.0,
        problem.initial_state(),
        frame_dt,
        args.frames,
        policy,
    ) {
        match f {
            Ok(f) => frames.push(f),
            Err(e) => failure = Some(e),
        }
    }
    let stats = *stepper.stats();
    if let Some(e) = failure {
        return Err(match classify(e) {
            Failure::Run(m) => Failure::Run(format!("{id} on {}: {m}", problem.name())),
            other => other,
        });
    }
    let errors: Vec<Option<f64>> = frames
        .iter()
        .map(|f| {
            problem.exact(f.t).map(|e| {
                e.iter()
                    .zip(&f.x)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max)
            })
        })
        .collect();
    let used = dt_used(&frames[1..]);
    let why = dt_reason(policy, &frames[1..], frame_dt);
    let warnings = accuracy_warnings(&problem, &frames, &errors, policy);
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    if args.json {
        return print_json(&Output {
            scheme: id.clone(),
            problem: problem.name().to_string(),
            dt_used: used.clone(),
            dt_reason: why,
            warnings,
            frames: frames
                .iter()
                .zip(&errors)
                .map(|(f, &error)| FrameJson {
                    t: f.t,
                    x: f.x.clone(),
                    error,
                    steps: f.steps.steps,
                    dt_min: (f.steps.steps > 0).then_some(f.steps.dt_min),
                    dt_max: (f.steps.steps > 0).then_some(f.steps.dt_max),
                })
                .collect(),
            stats,
        });
    }
    let requested = match policy {
        DtPolicy::Constant(dt) => fmt_num(dt),
        DtPolicy::Adaptive { rtol, atol } => {
            format!("adaptive (rtol {}, atol {})", fmt_num(rtol), fmt_num(atol))
        }
        _ => "stable".to_string(),
    };
    let mut text = format!(
        "{} on {} to t = {}, {} frames {} apart, Δt = {requested}\n",
        name,
        problem.name(),
        fmt_num(t_end),
        args.frames,
        fmt_num(frame_dt),
    );
    let varies = used.is_none();
    match &used {
        Some(u) => text.push_str(&format!("Δt used: {u}\n")),
        None => text.push_str("Δt used: varies from frame to frame (the steps and Δt columns)\n"),
    }
    text.push_str(&format!("  why: {why}\n"));
    let err_head = if problem.exact(0.0).is_some() {
        "  max |x - exact|"
    } else {
        ""
    };
    let step_head = if varies {
        format!("  {:>5}  {:>23}", "steps", "Δt")
    } else {
        String::new()
    };
    text.push_str(&format!(
        "{:>6}  {:>16}{step_head}  x{err_head}\n",
        "frame", "t"
    ));
    for (f, e) in frames.iter().zip(&errors) {
        let xs: Vec<String> = f.x.iter().map(|v| format!("{v:.10e}")).collect();
        let e = e.map(|e| format!("  {e:.3e}")).unwrap_or_default();
        let st = if varies {
            format!("  {:>5}  {:>23}", f.steps.steps, fmt_range(&f.steps))
        } else {
            String::new()
        };
        text.push_str(&format!(
            "{:>6}  {:>16}{st}  [{}]{e}\n",
            f.index,
            fmt_num(f.t),
            xs.join(", ")
        ));
    }
    text.push_str(&format!(
        "steps {}, v-evaluations {}, Jacobians {}, linear solves {}, Newton iterations {}, \
         line-search backtracks {}, rejected steps {}, halvings {}\n",
        stats.steps,
        stats.v_evaluations,
        stats.jacobian_evaluations,
        stats.linear_solves,
        stats.newton_iterations,
        stats.line_search_backtracks,
        stats.rejected_steps,
        stats.halvings
    ));
    print_text(&text)
}

/// A frame's steps as `0.1` or `0.05–0.1`; `–` for frame 0.
fn fmt_range(f: &FrameSteps) -> String {
    if f.steps == 0 {
        "–".to_string()
    } else if same(f.dt_min, f.dt_max) {
        fmt_num(f.dt_max)
    } else {
        format!("{}–{}", fmt_num(f.dt_min), fmt_num(f.dt_max))
    }
}

/// Equal to the printed precision (10 significant digits).
fn same(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-10 * a.abs().max(b.abs())
}

/// The Δt used, when every frame took the same steps: `0.1 (1 step per frame)`; `None` when it
/// varies from frame to frame.
fn dt_used(frames: &[Frame]) -> Option<String> {
    let first = frames.first()?.steps;
    let uniform = frames.iter().all(|f| {
        f.steps.steps == first.steps
            && same(f.steps.dt_min, first.dt_min)
            && same(f.steps.dt_max, first.dt_max)
    });
    uniform.then(|| {
        let per = if first.steps == 1 { "step" } else { "steps" };
        format!("{} ({} {per} per frame)", fmt_range(&first), first.steps)
    })
}

/// Why the controller took the Δt it took, from what it recorded.
fn dt_reason(policy: DtPolicy, frames: &[Frame], frame_dt: f64) -> String {
    let rejected: u64 = frames.iter().map(|f| f.steps.rejected).sum();
    let by_frame = |f: &FrameSteps| f.frame_shortened > 0;
    let mut why = match policy {
        DtPolicy::Constant(dt)
            if dt > frame_dt
                && frames
                    .iter()
                    .all(|f| f.steps.frame_shortened == f.steps.steps) =>
        {
            format!(
                "the fixed Δt = {} is longer than the frame interval {}, so every step is \
                 clamped to land on the frame time: the Δt used is not {}",
                fmt_num(dt),
                fmt_num(frame_dt),
                fmt_num(dt)
            )
        }
        DtPolicy::Constant(dt) if frames.iter().any(|f| by_frame(&f.steps)) => format!(
            "fixed Δt = {}; steps near a frame time are shortened to land on it (the last step \
             lands on the frame; one that would leave a sliver is split into two halves)",
            fmt_num(dt)
        ),
        DtPolicy::Constant(dt) => format!("fixed Δt = {}, as given", fmt_num(dt)),
        DtPolicy::FrameFraction(f) => format!("a fraction {} of the frame", fmt_num(f)),
        DtPolicy::Adaptive { rtol, atol } => format!(
            "error-based: each step's weighted RMS error estimate within atol {} + rtol {} × |x| \
             (PI controller; {} steps rejected); steps near a frame time are shortened to land on it",
            fmt_num(atol),
            fmt_num(rtol),
            frames.iter().map(|f| f.steps.rejected).sum::<u64>()
        ),
        DtPolicy::Stable => {
            // the tightest bound over the run
            let mut tight: Option<(usize, StableDt)> = None;
            for f in frames {
                match (f.steps.bound, tight) {
                    (
                        Some(StableDt::Finite { recommended, .. }),
                        Some((
                            _,
                            StableDt::Finite {
                                recommended: old, ..
                            },
                        )),
                    ) if recommended >= old => {}
                    (Some(StableDt::Unbounded), Some(_)) => {}
                    (Some(b), _) => tight = Some((f.index, b)),
                    (None, _) => {}
                }
            }
            let fudge = frames.first().map_or(f64::NAN, |f| f.steps.fudge);
            let varies = frames
                .iter()
                .any(|f| f.steps.bound != frames[0].steps.bound);
            match tight {
                Some((
                    k,
                    StableDt::Finite {
                        dt,
                        recommended,
                        limiting,
                    },
                )) => {
                    let mut s = format!(
                        "stability-based: fudge {} × the largest stable Δt {} along the ray of \
                         the limiting eigenvalue λ = {} (Gershgorin bound on the Jacobian's \
                         spectrum at the start of each step) = {}",
                        fmt_num(fudge),
                        fmt_num(dt),
                        fmt_complex(limiting),
                        fmt_num(recommended)
                    );
                    if varies {
                        s.push_str(&format!(
                            " (the tightest bound of the run, in frame {k}; it changes with the state)"
                        ));
                    }
                    if frames
                        .iter()
                        .all(|f| f.steps.frame_shortened == f.steps.steps)
                        && recommended > frame_dt
                    {
                        s.push_str(&format!(
                            "; longer than the frame interval {}, so every step is clamped to \
                             land on the frame time",
                            fmt_num(frame_dt)
                        ));
                    } else if frames.iter().any(|f| by_frame(&f.steps)) {
                        s.push_str("; steps near a frame time are shortened to land on it");
                    }
                    s
                }
                _ => "stability-based: every Δt is stable for this scheme on the Jacobian's \
                      eigenvalues, so each step runs to the frame time"
                    .to_string(),
            }
        }
    };
    if rejected > 0 && !matches!(policy, DtPolicy::Adaptive { .. }) {
        why.push_str(&format!(
            "; {rejected} attempts rejected (Newton failed) and retried at half the Δt, \
             which then grows back by at most 2× per step ({} steps below the Δt asked for)",
            frames.iter().map(|f| f.steps.recovering).sum::<u64>()
        ));
    }
    why
}

/// `a+bi` with 10 significant digits; an imaginary part at round-off level is dropped.
fn fmt_complex(z: num_complex::Complex64) -> String {
    if z.im.abs() <= 1e-12 * z.re.abs() {
        fmt_num(z.re)
    } else {
        let sign = if z.im < 0.0 { '−' } else { '+' };
        format!("{}{sign}{}i", fmt_num(z.re), fmt_num(z.im.abs()))
    }
}

/// Relative error above which a run is called inaccurate.
const INACCURATE: f64 = 0.01;
/// Growth of |x| above which a run without a known solution is called diverging.
const DIVERGING: f64 = 1e6;

/// Warnings for a run that succeeded but whose error or growth shows it is inaccurate or
/// diverging.
fn accuracy_warnings(
    problem: &Problem,
    frames: &[Frame],
    errors: &[Option<f64>],
    policy: DtPolicy,
) -> Vec<String> {
    let size = |x: &[f64]| x.iter().fold(0.0, |m: f64, v| m.max(v.abs()));
    let reached = frames.iter().map(|f| size(&f.x)).fold(0.0, f64::max);
    let mut out = Vec::new();
    let exact_size = frames
        .iter()
        .filter_map(|f| problem.exact(f.t))
        .map(|e| size(&e))
        .fold(0.0, f64::max);
    let max_error = errors.iter().flatten().fold(0.0, |m: f64, &e| m.max(e));
    if errors.iter().any(Option::is_some) && exact_size > 0.0 {
        if reached > 10.0 * exact_size {
            out.push(format!(
                "diverging: |x| reaches {} while the solution stays below {}",
                fmt_sci(reached),
                fmt_sci(exact_size)
            ));
        } else if max_error > INACCURATE * exact_size {
            let stable = if policy == DtPolicy::Stable {
                "stable but "
            } else {
                ""
            };
            out.push(format!(
                "{stable}inaccurate: max error {} relative to the solution's size {} ({:.0}%); \
                 a smaller Δt{} would help",
                fmt_sci(max_error),
                fmt_sci(exact_size),
                100.0 * max_error / exact_size,
                match (policy, frames.last().and_then(|f| f.steps.bound)) {
                    (DtPolicy::Stable, Some(StableDt::Finite { .. })) =>
                        " (--fudge, or a fixed --dt)",
                    (DtPolicy::Stable, _) =>
                        " (a fixed --dt: every Δt is stable here, so the frame sets it)",
                    _ => "",
                }
            ));
        }
    } else {
        let start = size(&frames[0].x);
        if start > 0.0 && reached > DIVERGING * start {
            out.push(format!(
                "diverging: |x| grows from {} to {}",
                fmt_sci(start),
                fmt_sci(reached)
            ));
        }
    }
    out
}

fn fmt_sci(v: f64) -> String {
    format!("{v:.3e}")
}
