//! `stability-plot simulate`: a built-in problem stepped frame by frame
//! ([`stepwise::study::simulate`]), printed as a table or JSON.

use super::{Failure, fmt_num, print_text};
use crate::cli::SimulateArgs;
use serde::Serialize;
use stepwise::error::StepError;
use stepwise::integrate::{DtPolicy, ImplicitSolve, Stats, StepParams};
use stepwise::study::problems::Problem;
use stepwise::study::simulate::{FrameRow, MAX_FRAMES, Simulation, Summary, format_dt_range};

#[derive(Serialize)]
struct FrameJson<'a> {
    t: f64,
    x: &'a [f64],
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
struct Output<'a> {
    scheme: &'a str,
    problem: &'a str,
    /// The Δt used when every frame took the same steps.
    dt_used: &'a Option<String>,
    dt_reason: &'a str,
    warnings: &'a [String],
    frames: [(); 0],
    stats: &'a Stats,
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
    let scheme = match (&args.tableau, &args.scheme) {
        (Some(path), _) => stepwise::scheme::from_toml_file(path)?,
        (None, Some(spec)) => stepwise::scheme::by_spec(spec)?,
        (None, None) => return Err(Failure::Usage("give --scheme ID or --tableau FILE".into())),
    };
    let problem = Problem::by_name(&args.problem)?;
    let policy = match args.dt.trim() {
        "stable" => DtPolicy::Stable,
        "adaptive" => DtPolicy::Adaptive {
            rtol: args.rtol.unwrap_or(DEFAULT_RTOL),
            atol: args.atol.unwrap_or(DEFAULT_ATOL),
        },
        s => DtPolicy::Constant(s.parse().map_err(|_| {
            Failure::Usage(format!(
                "--dt must be a positive number or `stable`, got `{s}`"
            ))
        })?),
    };
    if !matches!(policy, DtPolicy::Adaptive { .. }) && (args.rtol.is_some() || args.atol.is_some())
    {
        return Err(Failure::Usage(
            "--rtol and --atol are the tolerances of --dt adaptive; give --dt adaptive".into(),
        ));
    }
    if matches!(policy, DtPolicy::Adaptive { .. }) && scheme.tableau().b_hat().is_none() {
        return Err(Failure::Usage(format!(
            "--dt adaptive needs an error estimate, and {} has no embedded weights b_hat; use a \
             pair (dormand-prince, bogacki-shampine, tsitouras5, heun-euler, tr-bdf2) or a \
             tableau with b_hat",
            scheme.id()
        )));
    }
    let t_end = args.t_end.unwrap_or(problem.default_t_end());
    if !(t_end > 0.0 && t_end.is_finite()) {
        return Err(Failure::Usage(format!(
            "--t-end must be positive and finite, got {t_end}"
        )));
    }
    if !(1..=MAX_FRAMES).contains(&args.frames) {
        return Err(Failure::Usage(format!(
            "--frames must be in 1..={MAX_FRAMES}, got {}",
            args.frames
        )));
    }
    let mut params = StepParams::default()
        .with_fudge(args.fudge)
        .with_line_search(!args.no_line_search);
    if args.semi_implicit {
        params = params.with_implicit(ImplicitSolve::Linearised);
    }
    let sim = Simulation {
        scheme: &scheme,
        problem: &problem,
        policy,
        params,
        t_end,
        frames: args.frames,
    };
    // checks before stepping (the step cap and work budget of a fixed Δt) are bad input
    sim.stepper().map_err(|e| Failure::Usage(e.to_string()))?;
    // each frame is formatted as it comes: only its text is kept
    let with_error = problem.exact(0.0).is_some();
    let mut json = String::new();
    let mut rows: Vec<[String; 3]> = Vec::new();
    let summary = sim
        .run(|f| {
            if args.json {
                json_frame(&mut json, &f);
            } else {
                rows.push(text_frame(&f));
            }
        })
        .map_err(|e| match classify(e) {
            Failure::Run(m) => Failure::Run(format!("{} on {}: {m}", scheme.id(), problem.name())),
            other => other,
        })?;
    for w in &summary.warnings {
        eprintln!("warning: {w}");
    }
    if args.json {
        return print_json_with_frames(scheme.id(), problem.name(), &summary, &json);
    }
    let varies = summary.dt_used.is_none();
    let mut text = header(
        &args,
        scheme.name(),
        problem.name(),
        &summary,
        t_end,
        policy,
    );
    let err_head = if with_error { "  max |x - exact|" } else { "" };
    let step_head = if varies {
        format!("  {:>5}  {:>23}", "steps", "Δt")
    } else {
        String::new()
    };
    text.push_str(&format!(
        "{:>6}  {:>16}{step_head}  x{err_head}\n",
        "frame", "t"
    ));
    for [head, steps, tail] in &rows {
        text.push_str(head);
        if varies {
            text.push_str(steps);
        }
        text.push_str(tail);
    }
    drop(rows);
    let s = summary.stats;
    text.push_str(&format!(
        "steps {}, v-evaluations {}, Jacobians {}, linear solves {}, Newton iterations {}, \
         line-search backtracks {}, rejected steps {}, halvings {}\n",
        s.steps,
        s.v_evaluations,
        s.jacobian_evaluations,
        s.linear_solves,
        s.newton_iterations,
        s.line_search_backtracks,
        s.rejected_steps,
        s.halvings
    ));
    print_text(&text)
}

/// The lines above the table: what was run, the Δt used and why.
fn header(
    args: &SimulateArgs,
    scheme: &str,
    problem: &str,
    summary: &Summary,
    t_end: f64,
    policy: DtPolicy,
) -> String {
    let requested = match policy {
        DtPolicy::Constant(dt) => fmt_num(dt),
        DtPolicy::Adaptive { rtol, atol } => {
            format!("adaptive (rtol {}, atol {})", fmt_num(rtol), fmt_num(atol))
        }
        _ => "stable".to_string(),
    };
    let mut text = format!(
        "{scheme} on {problem} to t = {}, {} frames {} apart, Δt = {requested}\n",
        fmt_num(t_end),
        args.frames,
        fmt_num(summary.frame_dt),
    );
    match &summary.dt_used {
        Some(u) => text.push_str(&format!("Δt used: {u}\n")),
        None => text.push_str("Δt used: varies from frame to frame (the steps and Δt columns)\n"),
    }
    text.push_str(&format!("  why: {}\n", summary.dt_reason));
    text
}

/// One table row in three parts: frame and time, the steps and Δt columns (shown when Δt
/// varies), the state and error.
fn text_frame(f: &FrameRow<'_>) -> [String; 3] {
    let xs: Vec<String> = f.x.iter().map(|v| format!("{v:.10e}")).collect();
    let e = f.error.map(|e| format!("  {e:.3e}")).unwrap_or_default();
    [
        format!("{:>6}  {:>16}", f.index, fmt_num(f.t)),
        format!("  {:>5}  {:>23}", f.steps.steps, format_dt_range(f.steps)),
        format!("  [{}]{e}\n", xs.join(", ")),
    ]
}

/// One frame of the JSON `frames` array, pretty-printed at its depth (four spaces in).
fn json_frame(out: &mut String, f: &FrameRow<'_>) {
    let steps = f.steps.steps;
    let frame = FrameJson {
        t: f.t,
        x: f.x,
        error: f.error,
        steps,
        dt_min: (steps > 0).then_some(f.steps.dt_min),
        dt_max: (steps > 0).then_some(f.steps.dt_max),
    };
    let s = serde_json::to_string_pretty(&frame).expect("plain numbers serialise");
    if !out.is_empty() {
        out.push_str(",\n");
    }
    for (i, line) in s.lines().enumerate() {
        if i > 0 {
            out.push('\n');
        }
        out.push_str("    ");
        out.push_str(line);
    }
}

/// The whole JSON object, with the frames formatted as they came spliced into its `frames`.
fn print_json_with_frames(
    scheme: &str,
    problem: &str,
    summary: &Summary,
    frames: &str,
) -> Result<(), Failure> {
    let head = Output {
        scheme,
        problem,
        dt_used: &summary.dt_used,
        dt_reason: &summary.dt_reason,
        warnings: &summary.warnings,
        frames: [],
        stats: &summary.stats,
    };
    let s = serde_json::to_string_pretty(&head).map_err(|e| Failure::Run(e.to_string()))?;
    let empty = "\"frames\": [],";
    let at = s
        .find(empty)
        .ok_or_else(|| Failure::Run("JSON layout".to_string()))?;
    let mut text = String::with_capacity(s.len() + frames.len() + 16);
    text.push_str(&s[..at]);
    text.push_str("\"frames\": [\n");
    text.push_str(frames);
    text.push_str("\n  ],");
    text.push_str(&s[at + empty.len()..]);
    text.push('\n');
    print_text(&text)
}
