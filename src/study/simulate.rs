//! A built-in problem stepped frame by frame and summarised, as `stability-plot simulate`
//! prints it: the Δt the controller used and why, the error against the exact solution at
//! every frame, and warnings for a run that is stable but inaccurate, or diverging.
//!
//! Frames are handed to a callback one at a time and not kept: the summary is tallied as the
//! run goes, so the memory of a run does not grow with its frame count.
//!
//! ```
//! use stepwise::integrate::{DtPolicy, StepParams};
//! use stepwise::study::problems::Problem;
//! use stepwise::study::simulate::Simulation;
//! let problem = Problem::by_name("decay").unwrap();
//! let sim = Simulation {
//!     scheme: &stepwise::scheme::rk4(),
//!     problem: &problem,
//!     policy: DtPolicy::Constant(0.1),
//!     params: StepParams::default(),
//!     t_end: 1.0,
//!     frames: 1,
//! };
//! let mut last = None;
//! let summary = sim.run(|f| last = Some((f.t, f.x[0]))).unwrap();
//! assert_eq!(last.unwrap().0, 1.0);
//! assert_eq!((summary.stats.steps, summary.stats.v_evaluations), (10, 40));
//! assert_eq!(summary.dt_used.as_deref(), Some("0.1 (10 steps per frame)"));
//! ```

use crate::analysis::StableDt;
use crate::error::StepError;
use crate::integrate::{DtPolicy, FrameSteps, Stats, StepParams, Stepper};
use crate::numbers::format_number as fmt_num;
use crate::scheme::Scheme;
use crate::study::problems::Problem;

/// The most frames a simulation prints (each is a line of output).
pub const MAX_FRAMES: usize = 100_000;

/// Relative error above which a run is called inaccurate.
const INACCURATE: f64 = 0.01;
/// Growth of |x| above which a run without a known solution is called diverging.
const DIVERGING: f64 = 1e6;

/// One simulation: a scheme on a problem from 0 to `t_end`, `frames` equal frames.
#[derive(Debug, Clone, Copy)]
pub struct Simulation<'a> {
    /// The scheme stepped.
    pub scheme: &'a Scheme,
    /// The problem.
    pub problem: &'a Problem,
    /// How the controller picks Δt.
    pub policy: DtPolicy,
    /// Newton, the fudge factor, the budgets.
    pub params: StepParams,
    /// The end time (positive, finite).
    pub t_end: f64,
    /// Number of frames after the initial state, `1..=MAX_FRAMES`.
    pub frames: usize,
}

/// One frame as the callback of [`Simulation::run`] sees it.
#[derive(Debug, Clone, Copy)]
pub struct FrameRow<'a> {
    /// Frame number (0 is the initial state).
    pub index: usize,
    /// The frame time.
    pub t: f64,
    /// The state.
    pub x: &'a [f64],
    /// `max |x − exact|` when the problem has an exact solution.
    pub error: Option<f64>,
    /// What the controller did since the frame before.
    pub steps: &'a FrameSteps,
}

/// What a whole run did.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// The frame interval `t_end / frames`.
    pub frame_dt: f64,
    /// The Δt used when every frame took the same steps, as `0.1 (10 steps per frame)`;
    /// `None` when it varied from frame to frame.
    pub dt_used: Option<String>,
    /// Why the controller took the Δt it took, in words.
    pub dt_reason: String,
    /// A run that succeeded but is inaccurate or diverging says so here.
    pub warnings: Vec<String>,
    /// The counters of the whole run.
    pub stats: Stats,
}

/// A frame's steps as `0.1` or `0.05–0.1`; `–` for frame 0.
pub fn format_dt_range(f: &FrameSteps) -> String {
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

/// `a+bi` with 10 significant digits; an imaginary part at round-off level is dropped.
fn fmt_complex(z: num_complex::Complex64) -> String {
    if z.im.abs() <= 1e-12 * z.re.abs() {
        fmt_num(z.re)
    } else {
        let sign = if z.im < 0.0 { '−' } else { '+' };
        format!("{}{sign}{}i", fmt_num(z.re), fmt_num(z.im.abs()))
    }
}

fn fmt_sci(v: f64) -> String {
    format!("{v:.3e}")
}

fn size(x: &[f64]) -> f64 {
    x.iter().fold(0.0, |m: f64, v| m.max(v.abs()))
}

/// The summary, tallied frame by frame (frames after the first: `first` and the flags; all
/// frames: sizes and errors).
#[derive(Debug, Default)]
struct Tally {
    first: Option<FrameSteps>,
    uniform: bool,
    rejected: u64,
    recovering: u64,
    any_shortened: bool,
    all_shortened: bool,
    bound_varies: bool,
    tight: Option<(usize, StableDt)>,
    last_bound: Option<StableDt>,
    start_size: f64,
    reached: f64,
    exact_size: f64,
    max_error: f64,
    has_errors: bool,
}

impl Tally {
    fn frame(&mut self, index: usize, x: &[f64], exact: Option<&[f64]>, f: &FrameSteps) {
        let s = size(x);
        if index == 0 {
            self.start_size = s;
        }
        self.reached = self.reached.max(s);
        if let Some(e) = exact {
            self.exact_size = self.exact_size.max(size(e));
        }
        if index == 0 {
            return;
        }
        match self.first {
            None => {
                self.first = Some(*f);
                self.uniform = true;
                self.all_shortened = true;
            }
            Some(first) => {
                self.uniform &= f.steps == first.steps
                    && same(f.dt_min, first.dt_min)
                    && same(f.dt_max, first.dt_max);
                self.bound_varies |= f.bound != first.bound;
            }
        }
        self.rejected += f.rejected;
        self.recovering += f.recovering;
        self.any_shortened |= f.frame_shortened > 0;
        self.all_shortened &= f.frame_shortened == f.steps;
        self.last_bound = f.bound;
        // the tightest stability bound of the run
        match (f.bound, self.tight) {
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
            (Some(b), _) => self.tight = Some((index, b)),
            (None, _) => {}
        }
    }

    /// The Δt used, when every frame took the same steps.
    fn dt_used(&self) -> Option<String> {
        let first = self.first?;
        self.uniform.then(|| {
            let per = if first.steps == 1 { "step" } else { "steps" };
            format!(
                "{} ({} {per} per frame)",
                format_dt_range(&first),
                first.steps
            )
        })
    }

    /// Why the controller took the Δt it took.
    fn reason(&self, policy: DtPolicy, frame_dt: f64) -> String {
        let mut why = match policy {
            DtPolicy::Constant(dt) if dt > frame_dt && self.all_shortened => format!(
                "the fixed Δt = {} is longer than the frame interval {}, so every step is \
                 clamped to land on the frame time: the Δt used is not {}",
                fmt_num(dt),
                fmt_num(frame_dt),
                fmt_num(dt)
            ),
            DtPolicy::Constant(dt) if self.any_shortened => format!(
                "fixed Δt = {}; steps near a frame time are shortened to land on it (the last \
                 step lands on the frame; one that would leave a sliver is split into two halves)",
                fmt_num(dt)
            ),
            DtPolicy::Constant(dt) => format!("fixed Δt = {}, as given", fmt_num(dt)),
            DtPolicy::FrameFraction(f) => format!("a fraction {} of the frame", fmt_num(f)),
            DtPolicy::Adaptive { rtol, atol } => format!(
                "error-based: each step's weighted RMS error estimate within atol {} + rtol {} × \
                 |x| (PI controller; {} steps rejected); steps near a frame time are shortened \
                 to land on it",
                fmt_num(atol),
                fmt_num(rtol),
                self.rejected
            ),
            DtPolicy::Stable => self.stable_reason(frame_dt),
        };
        if self.rejected > 0 && !matches!(policy, DtPolicy::Adaptive { .. }) {
            why.push_str(&format!(
                "; {} attempts rejected (Newton failed) and retried at half the Δt, which then \
                 grows back by at most 2× per step ({} steps below the Δt asked for)",
                self.rejected, self.recovering
            ));
        }
        why
    }

    fn stable_reason(&self, frame_dt: f64) -> String {
        let fudge = self.first.map_or(f64::NAN, |f| f.fudge);
        match self.tight {
            Some((
                k,
                StableDt::Finite {
                    dt,
                    recommended,
                    limiting,
                },
            )) => {
                let mut s = format!(
                    "stability-based: fudge {} × the largest stable Δt {} along the ray of the \
                     limiting eigenvalue λ = {} (Gershgorin bound on the Jacobian's spectrum at \
                     the start of each step) = {}",
                    fmt_num(fudge),
                    fmt_num(dt),
                    fmt_complex(limiting),
                    fmt_num(recommended)
                );
                if self.bound_varies {
                    s.push_str(&format!(
                        " (the tightest bound of the run, in frame {k}; it changes with the state)"
                    ));
                }
                if self.all_shortened && recommended > frame_dt {
                    s.push_str(&format!(
                        "; longer than the frame interval {}, so every step is clamped to land \
                         on the frame time",
                        fmt_num(frame_dt)
                    ));
                } else if self.any_shortened {
                    s.push_str("; steps near a frame time are shortened to land on it");
                }
                s
            }
            _ => "stability-based: every Δt is stable for this scheme on the Jacobian's \
                  eigenvalues, so each step runs to the frame time"
                .to_string(),
        }
    }

    /// Warnings for a run whose error or growth shows it is inaccurate or diverging.
    fn warnings(&self, policy: DtPolicy) -> Vec<String> {
        let mut out = Vec::new();
        if self.has_errors && self.exact_size > 0.0 {
            if self.reached > 10.0 * self.exact_size {
                out.push(format!(
                    "diverging: |x| reaches {} while the solution stays below {}",
                    fmt_sci(self.reached),
                    fmt_sci(self.exact_size)
                ));
            } else if self.max_error > INACCURATE * self.exact_size {
                let stable = if policy == DtPolicy::Stable {
                    "stable but "
                } else {
                    ""
                };
                out.push(format!(
                    "{stable}inaccurate: max error {} relative to the solution's size {} \
                     ({:.0}%); a smaller Δt{} would help",
                    fmt_sci(self.max_error),
                    fmt_sci(self.exact_size),
                    100.0 * self.max_error / self.exact_size,
                    match (policy, self.last_bound) {
                        (DtPolicy::Stable, Some(StableDt::Finite { .. })) =>
                            " (--fudge, or a fixed --dt)",
                        (DtPolicy::Stable, _) =>
                            " (a fixed --dt: every Δt is stable here, so the frame sets it)",
                        _ => "",
                    }
                ));
            }
        } else if self.start_size > 0.0 && self.reached > DIVERGING * self.start_size {
            out.push(format!(
                "diverging: |x| grows from {} to {}",
                fmt_sci(self.start_size),
                fmt_sci(self.reached)
            ));
        }
        out
    }
}

impl Simulation<'_> {
    /// The stepper for this run, after the checks that need no stepping: the parameters, the
    /// policy's number, the frame count and end time, and for a fixed Δt the step cap and the
    /// work budget (errors here are bad input).
    pub fn stepper(&self) -> Result<Stepper, StepError> {
        let stepper = Stepper::new(self.scheme, self.params)?;
        self.policy.validate()?;
        if !(self.t_end > 0.0 && self.t_end.is_finite()) {
            return Err(StepError::BadFrames {
                what: "end time",
                value: self.t_end,
            });
        }
        if self.frames == 0 || self.frames > MAX_FRAMES {
            return Err(StepError::BadFrames {
                what: "frame count (1..=100000)",
                value: self.frames as f64,
            });
        }
        if let DtPolicy::Constant(dt) = self.policy {
            stepper.check_fixed_dt(0.0, self.t_end, dt)?;
        }
        Ok(stepper)
    }

    /// Step through every frame, calling `on_frame` at each (frame 0, the initial state,
    /// first), and return the summary. On error nothing more is called.
    pub fn run(&self, mut on_frame: impl FnMut(FrameRow<'_>)) -> Result<Summary, StepError> {
        let mut stepper = self.stepper()?;
        let frame_dt = self.t_end / self.frames as f64;
        let mut tally = Tally::default();
        let problem = self.problem;
        for f in stepper.frames(
            problem,
            0.0,
            problem.initial_state(),
            frame_dt,
            self.frames,
            self.policy,
        ) {
            let f = f?;
            let exact = problem.exact(f.t);
            let error = exact.as_ref().map(|e| {
                e.iter()
                    .zip(&f.x)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max)
            });
            if let Some(e) = error {
                tally.has_errors = true;
                tally.max_error = tally.max_error.max(e);
            }
            tally.frame(f.index, &f.x, exact.as_deref(), &f.steps);
            on_frame(FrameRow {
                index: f.index,
                t: f.t,
                x: &f.x,
                error,
                steps: &f.steps,
            });
        }
        Ok(Summary {
            frame_dt,
            dt_used: tally.dt_used(),
            dt_reason: tally.reason(self.policy, frame_dt),
            warnings: tally.warnings(self.policy),
            stats: *stepper.stats(),
        })
    }
}
