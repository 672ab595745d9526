//! A built-in problem stepped frame by frame with one method: what `stability-plot simulate`
//! runs and prints, as data.
//!
//! A [`SimulationRequest`] holds the command's words (scheme or tableau file, problem spec, Δt as
//! a number, `stable` or `adaptive`, end time, frames, fudge factor, Newton options);
//! [`Simulation::new`] checks them, in the command's order, and [`Simulation::run`] steps the
//! problem through the one controller to every frame time. The [`SimulationRun`] it returns
//! carries the frames, the error against the exact solution at each, the counters, the Δt used,
//! why the controller took it, and warnings for a run that succeeded but is inaccurate or
//! diverging; [`SimulationRun::text`] and [`SimulationRun::report`] are the command's table and
//! JSON. Nothing here prints.
//!
//! ```
//! use stepwise::study::simulation::{Simulation, SimulationRequest};
//! let request = SimulationRequest {
//!     scheme: Some("rk4".into()),
//!     problem: "decay".into(),
//!     dt: "0.1".into(),
//!     t_end: Some(1.0),
//!     frames: 1,
//!     ..SimulationRequest::default()
//! };
//! let run = Simulation::new(&request).unwrap().run().unwrap();
//! // the lecture's landing: ten steps of 0.1 land on the frame time, four evaluations each
//! assert_eq!((run.stats.steps, run.stats.v_evaluations), (10, 40));
//! assert_eq!(run.dt_used.as_deref(), Some("0.1 (10 steps per frame)"));
//! assert!(run.errors[1].unwrap() < 1e-6 && run.warnings.is_empty());
//! ```

use crate::analysis::StableDt;
use crate::error::SimulationError;
use crate::integrate::{
    DtPolicy, Frame, FrameSteps, ImplicitSolve, Method, Stats, StepParams, Stepper, System,
};
use crate::numbers::format_number as fmt_num;
use crate::study::problems::Problem;
use serde::Serialize;
use std::path::PathBuf;

/// The relative tolerance of `--dt adaptive` when none is given (SciPy's and MATLAB's default).
pub const DEFAULT_RTOL: f64 = 1e-3;
/// The absolute tolerance of `--dt adaptive` when none is given (SciPy's and MATLAB's default).
pub const DEFAULT_ATOL: f64 = 1e-6;
/// The most frames one simulation may print.
pub const MAX_FRAMES: usize = 1_000_000;
/// Relative error above which a run is called inaccurate.
pub const INACCURATE: f64 = 0.01;
/// Growth of |x| above which a run without a known solution is called diverging.
pub const DIVERGING: f64 = 1e6;

/// What to simulate, in the words of the `simulate` command (a plain struct: fill the fields,
/// then [`Simulation::new`] checks them). Default: no method, no problem, `dt = "stable"`, the
/// problem's own end time, 10 frames, fudge 0.9, Newton with the line search.
#[derive(Debug, Clone, PartialEq)]
pub struct SimulationRequest {
    /// A Butcher tableau file (TOML); taken before [`scheme`](Self::scheme) when both are given.
    pub tableau: Option<PathBuf>,
    /// A catalogue spec (`rk4`, `modified-euler:alpha=0.6`) or a splitting method (`verlet`).
    pub scheme: Option<String>,
    /// The built-in problem, optionally with parameters (`van-der-pol:mu=1000`).
    pub problem: String,
    /// The time step: a positive number or fraction, `stable` or `adaptive`.
    pub dt: String,
    /// The relative tolerance of `adaptive` ([`DEFAULT_RTOL`] when `None`); only with `adaptive`.
    pub rtol: Option<f64>,
    /// The absolute tolerance of `adaptive` ([`DEFAULT_ATOL`] when `None`); only with `adaptive`.
    pub atol: Option<f64>,
    /// The end time (the problem's [`default_t_end`](Problem::default_t_end) when `None`).
    pub t_end: Option<f64>,
    /// Frames between 0 and the end time, `1..=`[`MAX_FRAMES`].
    pub frames: usize,
    /// The fudge factor of the stability-based Δt, in (0, 1].
    pub fudge: f64,
    /// Damp Newton's method (the line search); `false` for plain Newton.
    pub line_search: bool,
    /// One linearised solve per implicit stage instead of Newton.
    pub semi_implicit: bool,
}

impl Default for SimulationRequest {
    fn default() -> Self {
        Self {
            tableau: None,
            scheme: None,
            problem: String::new(),
            dt: "stable".into(),
            rtol: None,
            atol: None,
            t_end: None,
            frames: 10,
            fudge: 0.9,
            line_search: true,
            semi_implicit: false,
        }
    }
}

/// A checked simulation, ready to [`run`](Self::run).
#[derive(Debug)]
pub struct Simulation {
    /// The problem.
    pub problem: Problem,
    /// The method's name (the scheme's or the tableau file's).
    pub name: String,
    /// The Δt policy.
    pub policy: DtPolicy,
    /// The end time.
    pub t_end: f64,
    /// The number of frames after the initial state.
    pub frames: usize,
    stepper: Stepper,
}

impl Simulation {
    /// Check a request and build its stepper. The checks run in this order, the first failing
    /// one is reported: the method, the problem, the Δt, a splitting method's fit to the problem
    /// and to the Δt, tolerances without `adaptive`, `adaptive` without an error estimate, the
    /// end time, the frames, the step parameters, the Δt policy, and (for a fixed Δt) the step
    /// cap and the work budget over the run.
    pub fn new(request: &SimulationRequest) -> Result<Self, SimulationError> {
        let (method, name) = method_and_name(request)?;
        let problem = Problem::by_name(&request.problem)?;
        let policy = match request.dt.trim() {
            "stable" => DtPolicy::Stable,
            "adaptive" => DtPolicy::Adaptive {
                rtol: request.rtol.unwrap_or(DEFAULT_RTOL),
                atol: request.atol.unwrap_or(DEFAULT_ATOL),
            },
            s => DtPolicy::Constant(
                s.parse()
                    .map_err(|_| SimulationError::BadDt(s.to_string()))?,
            ),
        };
        if let Some(split) = request
            .scheme
            .as_deref()
            .filter(|_| request.tableau.is_none())
            .and_then(crate::scheme::splitting_by_id)
        {
            if problem.partition().is_none() {
                return Err(SimulationError::SplittingOnFirstOrder {
                    id: split.id().to_string(),
                    problem: problem.name().to_string(),
                });
            }
            if policy == DtPolicy::Stable {
                return Err(SimulationError::SplittingHasNoStableDt {
                    id: split.id().to_string(),
                    bound: crate::analysis::oscillator::stability_bound(&split),
                });
            }
        }
        let adaptive = matches!(policy, DtPolicy::Adaptive { .. });
        if !adaptive && (request.rtol.is_some() || request.atol.is_some()) {
            return Err(SimulationError::TolerancesWithoutAdaptive);
        }
        if adaptive
            && method
                .scheme()
                .is_none_or(|s| s.tableau().b_hat().is_none())
        {
            return Err(SimulationError::NoErrorEstimate {
                id: method.id().to_string(),
            });
        }
        let t_end = request.t_end.unwrap_or(problem.default_t_end());
        if !(t_end > 0.0 && t_end.is_finite()) {
            return Err(SimulationError::BadEndTime(t_end));
        }
        if request.frames == 0 {
            return Err(SimulationError::NoFrames);
        }
        if request.frames > MAX_FRAMES {
            return Err(SimulationError::TooManyFrames {
                frames: request.frames,
                max: MAX_FRAMES,
            });
        }
        let mut params = StepParams::default()
            .with_fudge(request.fudge)
            .with_line_search(request.line_search);
        if request.semi_implicit {
            params = params.with_implicit(ImplicitSolve::Linearised);
        }
        let stepper = Stepper::with_method(method, params).map_err(SimulationError::Setup)?;
        policy.validate().map_err(SimulationError::Setup)?;
        if let DtPolicy::Constant(dt) = policy {
            stepper
                .check_fixed_dt(0.0, t_end, dt)
                .map_err(SimulationError::OverBudget)?;
        }
        Ok(Self {
            problem,
            name,
            policy,
            t_end,
            frames: request.frames,
            stepper,
        })
    }

    /// The interval between frames, `t_end / frames`.
    pub fn frame_dt(&self) -> f64 {
        self.t_end / self.frames as f64
    }

    /// Step from the problem's initial state at t = 0 to every frame time. A failure after the
    /// start is [`SimulationError::Failed`] (or [`SimulationError::Setup`] for a Δt or parameter
    /// the controller refused).
    pub fn run(mut self) -> Result<SimulationRun, SimulationError> {
        let frame_dt = self.frame_dt();
        let id = self.stepper.id().to_string();
        let mut frames: Vec<Frame> = Vec::with_capacity(self.frames + 1);
        let mut failure = None;
        for f in self.stepper.frames(
            &self.problem,
            0.0,
            self.problem.initial_state(),
            frame_dt,
            self.frames,
            self.policy,
        ) {
            match f {
                Ok(f) => frames.push(f),
                Err(e) => failure = Some(e),
            }
        }
        match failure {
            Some(e) if e.is_bad_input() => return Err(SimulationError::Setup(e)),
            Some(e) => {
                return Err(SimulationError::Failed {
                    id,
                    problem: self.problem.name().to_string(),
                    source: e,
                });
            }
            None => {}
        }
        let errors: Vec<Option<f64>> = frames
            .iter()
            .map(|f| {
                self.problem.exact(f.t).map(|e| {
                    e.iter()
                        .zip(&f.x)
                        .map(|(a, b)| (a - b).abs())
                        .fold(0.0, f64::max)
                })
            })
            .collect();
        let dt_used = dt_used(&frames[1..]);
        let dt_reason = dt_reason(self.policy, &frames[1..], frame_dt);
        let warnings = accuracy_warnings(&self.problem, &frames, &errors, self.policy);
        Ok(SimulationRun {
            scheme: id,
            stats: *self.stepper.stats(),
            name: self.name,
            problem: self.problem,
            policy: self.policy,
            t_end: self.t_end,
            frame_dt,
            frames,
            errors,
            dt_used,
            dt_reason,
            warnings,
        })
    }
}

/// The method a request names, and its name.
fn method_and_name(
    request: &SimulationRequest,
) -> Result<(Box<dyn Method>, String), SimulationError> {
    match (&request.tableau, &request.scheme) {
        (Some(path), _) => {
            let s = crate::scheme::from_toml_file(path)?;
            Ok((crate::integrate::method_for(&s), s.name().to_string()))
        }
        (None, Some(spec)) => {
            let name = match crate::scheme::splitting_by_id(spec) {
                Some(s) => s.name().to_string(),
                None => crate::scheme::by_spec(spec)?.name().to_string(),
            };
            Ok((crate::integrate::method_by_spec(spec)?, name))
        }
        (None, None) => Err(SimulationError::NoMethod),
    }
}

/// A finished simulation: the frames and what the command reports about them.
#[derive(Debug, Clone)]
pub struct SimulationRun {
    /// The method's id.
    pub scheme: String,
    /// The method's name.
    pub name: String,
    /// The problem.
    pub problem: Problem,
    /// The Δt policy.
    pub policy: DtPolicy,
    /// The end time.
    pub t_end: f64,
    /// The interval between frames.
    pub frame_dt: f64,
    /// The frames, the initial state first.
    pub frames: Vec<Frame>,
    /// Per frame, the max-norm error against the exact solution (`None` where there is none).
    pub errors: Vec<Option<f64>>,
    /// The counters of the whole run.
    pub stats: Stats,
    /// The Δt used when every frame took the same steps (`0.1 (1 step per frame)`), `None` when
    /// it varies from frame to frame.
    pub dt_used: Option<String>,
    /// Why the controller took the Δt it took, from what it recorded.
    pub dt_reason: String,
    /// Warnings for a run that succeeded but is inaccurate or diverging.
    pub warnings: Vec<String>,
}

/// One frame as the JSON report prints it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrameReport {
    /// The frame time.
    pub t: f64,
    /// The state.
    pub x: Vec<f64>,
    /// The max-norm error against the exact solution, where there is one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<f64>,
    /// Accepted steps from the frame before.
    pub steps: u64,
    /// The shortest of those steps (none for frame 0).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dt_min: Option<f64>,
    /// The longest of those steps (none for frame 0).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dt_max: Option<f64>,
}

/// A simulation as the JSON report prints it (`simulate --json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SimulationReport {
    /// The method's id.
    pub scheme: String,
    /// The problem's name.
    pub problem: String,
    /// The Δt used when every frame took the same steps.
    pub dt_used: Option<String>,
    /// Why the controller took that Δt.
    pub dt_reason: String,
    /// Warnings for an inaccurate or diverging run.
    pub warnings: Vec<String>,
    /// The frames, the initial state first.
    pub frames: Vec<FrameReport>,
    /// The counters of the whole run.
    pub stats: Stats,
}

impl SimulationRun {
    /// The JSON report.
    pub fn report(&self) -> SimulationReport {
        SimulationReport {
            scheme: self.scheme.clone(),
            problem: self.problem.name().to_string(),
            dt_used: self.dt_used.clone(),
            dt_reason: self.dt_reason.clone(),
            warnings: self.warnings.clone(),
            frames: self
                .frames
                .iter()
                .zip(&self.errors)
                .map(|(f, &error)| FrameReport {
                    t: f.t,
                    x: f.x.clone(),
                    error,
                    steps: f.steps.steps,
                    dt_min: (f.steps.steps > 0).then_some(f.steps.dt_min),
                    dt_max: (f.steps.steps > 0).then_some(f.steps.dt_max),
                })
                .collect(),
            stats: self.stats,
        }
    }

    /// The text report: a heading (method, problem, end time, frames, the Δt asked for), the
    /// Δt used and why, one row per frame (time, the steps and Δt range when they vary, the
    /// state, the error), then the counters.
    pub fn text(&self) -> String {
        let stats = &self.stats;
        let requested = match self.policy {
            DtPolicy::Constant(dt) => fmt_num(dt),
            DtPolicy::Adaptive { rtol, atol } => {
                format!("adaptive (rtol {}, atol {})", fmt_num(rtol), fmt_num(atol))
            }
            _ => "stable".to_string(),
        };
        let mut text = format!(
            "{} on {} to t = {}, {} frames {} apart, Δt = {requested}\n",
            self.name,
            self.problem.name(),
            fmt_num(self.t_end),
            self.frames.len() - 1,
            fmt_num(self.frame_dt),
        );
        let varies = self.dt_used.is_none();
        match &self.dt_used {
            Some(u) => text.push_str(&format!("Δt used: {u}\n")),
            None => {
                text.push_str("Δt used: varies from frame to frame (the steps and Δt columns)\n")
            }
        }
        text.push_str(&format!("  why: {}\n", self.dt_reason));
        let err_head = if self.problem.exact(0.0).is_some() {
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
        for (f, e) in self.frames.iter().zip(&self.errors) {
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
        text
    }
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
        DtPolicy::Stable => stable_reason(frames, frame_dt, by_frame),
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

/// [`dt_reason`] for the stability-based Δt: the tightest bound over the run.
fn stable_reason(
    frames: &[Frame],
    frame_dt: f64,
    by_frame: impl Fn(&FrameSteps) -> bool,
) -> String {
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

/// `a+bi` with 10 significant digits; an imaginary part at round-off level is dropped.
fn fmt_complex(z: num_complex::Complex64) -> String {
    if z.im.abs() <= 1e-12 * z.re.abs() {
        fmt_num(z.re)
    } else {
        let sign = if z.im < 0.0 { '−' } else { '+' };
        format!("{}{sign}{}i", fmt_num(z.re), fmt_num(z.im.abs()))
    }
}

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
