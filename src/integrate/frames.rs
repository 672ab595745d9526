//! Time stepping to frame times: the lecture's "Example Time Stepping Algorithm", run by the
//! one controller ([`Stepper::advance_to`]) for every Δt policy.
//!
//! ```text
//! done = false
//! while not done:
//!     find good Δt                               (a DtPolicy, capped after a Newton failure)
//!     if t + Δt ≥ t_frame:       Δt = t_frame − t, done = true
//!     else if t + 1.5Δt ≥ t_frame: Δt = 0.5 (t_frame − t)
//!     process time step; t = t + Δt
//! write out frame data, continue to the next frame
//! ```
//! The landing step sets `t = t_frame` exactly (bit for bit), and the half-remainder rule
//! avoids a sliver step: no step is shorter than half the one before it, except the landing
//! on a frame when the remainder is that short.
//!
//! **Round-off.** Written literally, the test `t + Δt ≥ t_frame` misses: after nine steps of
//! 0.1, `t = 0.8999999999999999`, so `t + 0.1 < 1` by one ulp and the half-remainder rule
//! splits the last step in two (11 steps instead of 10). The controller therefore (1) computes
//! the end of each step of a run of equal Δt from the run's start, `t_n = t_a + n Δt` (one
//! product and one sum, not n accumulated sums), and (2) treats an end within
//! `4 ε (|t_frame| + |t_frame − t_start|)` of the frame as the frame. The first bounds the
//! round-off of `t_n` by a few ulps of t plus n times the rounding of Δt (at most ε·frame); the
//! second absorbs exactly that. So Δt = frame/k takes exactly k steps on every frame, at any
//! frame rate and frame count (tested for k up to 64 over 1000 frames at six frame rates).
//!
//! **Failures.** When an implicit step's Newton iteration fails, the controller retries at half
//! the Δt and then lets Δt grow back by at most 2× per accepted step toward the requested one
//! (up to [`StepParams::max_halvings`] halvings deep), instead of returning to the full Δt at
//! once and failing on the same fast transition again.
//!
//! **Error-based Δt** ([`DtPolicy::Adaptive`]). The "good Δt" is the error controller's
//! proposal. A method with an error estimate (an embedded pair, [`Method::error_order`] = q)
//! reports the weighted RMS norm `err = √(mean_e (e_e / (atol + rtol·max(|x_e|, |x̂_e|)))²)` of
//! its estimate; a step with `err ≤ 1` is accepted, one with `err > 1` is rejected (the state is
//! put back, counted in [`Stats::rejected_steps`](super::Stats::rejected_steps)) and retried at
//! `Δt·max(0.2, 0.9·err^{−1/(q+1)})`. After an accepted step the next proposal is the PI
//! controller of Gustafsson and Söderlind,
//! `Δt·clamp(0.9·err_n^{−0.7/(q+1)}·err_{n−1}^{0.4/(q+1)}, 0.2, 5)` (no growth right after a
//! rejection). A failed Newton solve is handled by the same controller: it is a rejection whose
//! retry is at half the Δt (also counted in [`Stats::halvings`](super::Stats::halvings)); more
//! than [`StepParams::max_halvings`] in a row stop the run. The first proposal is Hairer's
//! starting step (SciPy's `select_initial_step`; two v-evaluations).
//!
//! The landing rule above clamps the proposal near a frame; a step the frame made shorter does
//! not feed the controller, so after the frame the run resumes from the controller's own
//! proposal, not from the clamped step. The proposal is kept from one
//! [`advance_to`](Stepper::advance_to) to the next (a new [`run_frames`](Stepper::run_frames)
//! or [`frames`](Stepper::frames) run starts afresh, and so do new tolerances). The step cap
//! counts attempts (accepted + rejected): reaching [`StepParams::max_steps`] stops with
//! [`StepError::StepCapReached`]; a proposal below the resolution of t stops with
//! [`StepError::StepTooSmall`].
//!
//! **Budget.** Before every step the controller projects the steps still needed to the run's
//! end at the current Δt; more than [`StepParams::max_steps`] stops the run at once with
//! [`StepError::TooManySteps`] naming the time, the Δt and why it was chosen — for every policy,
//! so a stability-based Δt of 10⁻¹⁰ fails in microseconds instead of running for hours. The
//! same projection in work ([`Stats::work`](super::Stats::work): evaluations of v and of the
//! Jacobian) against [`StepParams::max_work`] bounds the wall time of runs whose steps are
//! costly (a stability-based Δt evaluates a Jacobian every step): [`StepError::TooMuchWork`].

#[allow(unused_imports)]
use super::{Method, StepParams};
use super::{Stats, Stepper, System};
use crate::analysis::StableDt;
use crate::error::StepError;

/// How the "good Δt" of the lecture's algorithm is found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DtPolicy {
    /// A fixed Δt (seconds).
    Constant(f64),
    /// A fraction of the frame interval: `FrameFraction(0.125)` is "1/8th of a frame".
    FrameFraction(f64),
    /// Stability-based: the Jacobian's spectrum bounded at the current state, the scheme's
    /// largest stable Δt along those rays, times [`StepParams::fudge`](super::StepParams::fudge).
    /// When every Δt is stable (an A-stable scheme on decaying modes) the step runs to the frame.
    ///
    /// The bound is taken at the start of each step, so it is the lecture's heuristic, not a
    /// guarantee: a nonlinear system whose Jacobian grows within a step (Van der Pol during a
    /// jump) can still go unstable, and eigenvalues with a positive real part (growing physics)
    /// are treated as if on the imaginary axis. Costs one v-evaluation and one Jacobian per step.
    Stable,
    /// Error-based: the error controller's Δt for a method with an error estimate (an embedded
    /// pair: `dormand-prince`, `bogacki-shampine`, `tsitouras5`, `heun-euler`, `tr-bdf2`, or a
    /// tableau with `b_hat`), keeping the weighted RMS error of each step within
    /// `atol + rtol·|x|` (see the [module docs](self)).
    Adaptive {
        /// Relative tolerance, in [0, 1).
        rtol: f64,
        /// Absolute tolerance (state units), positive.
        atol: f64,
    },
}

/// The tolerances of an error-based Δt, as a method sees them ([`StepContext::tolerance`](super::StepContext::tolerance)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
}

/// Safety factor of the error controller: the proposal aims at 0.9 of the tolerance.
pub const SAFETY: f64 = 0.9;
/// Largest growth of Δt from one accepted step to the next.
pub const MAX_GROWTH: f64 = 5.0;
/// Largest shrink of Δt after an accepted or rejected step.
pub const MIN_SHRINK: f64 = 0.2;
/// The PI controller's exponents, `α/(q+1)` on the current error and `β/(q+1)` on the previous
/// (Gustafsson's 0.7 and 0.4; Hairer–Wanner II §IV.2).
pub const PI_ALPHA: f64 = 0.7;
/// See [`PI_ALPHA`].
pub const PI_BETA: f64 = 0.4;

/// The error controller's memory between steps (and frames).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct AdaptiveState {
    tol: Tolerance,
    /// The next proposal.
    h: f64,
    /// The previous accepted step's error (≥ 10⁻⁴), for the PI term.
    err_prev: f64,
    /// The last attempt was rejected: the next accepted step does not grow Δt.
    rejected: bool,
    /// Newton failures in a row.
    newton_failures: u32,
}

impl DtPolicy {
    /// Check the policy's number.
    pub fn validate(&self) -> Result<(), StepError> {
        match *self {
            DtPolicy::Constant(dt) if !(dt > 0.0 && dt.is_finite()) => Err(StepError::BadDt { dt }),
            DtPolicy::FrameFraction(f) if !(f > 0.0 && f.is_finite()) => {
                Err(StepError::BadFrames {
                    what: "frame fraction",
                    value: f,
                })
            }
            DtPolicy::Adaptive { rtol, .. }
                if !(rtol.is_finite() && (0.0..1.0).contains(&rtol)) =>
            {
                Err(StepError::BadParameter {
                    name: "rtol",
                    value: rtol,
                    expected: "in [0, 1)",
                })
            }
            DtPolicy::Adaptive { atol, .. } if !(atol > 0.0 && atol.is_finite()) => {
                Err(StepError::BadParameter {
                    name: "atol",
                    value: atol,
                    expected: "positive and finite",
                })
            }
            _ => Ok(()),
        }
    }
}

/// The lecture's clamp: the step to take from `t` towards `t_frame` when the good step is `dt`,
/// and whether it lands on the frame.
///
/// ```
/// # use stepwise::integrate::landing_dt;
/// assert_eq!(landing_dt(0.0, 1.0, 0.3), (0.3, false));
/// assert_eq!(landing_dt(0.6, 1.0, 0.3), (0.2, false)); // 0.6 + 0.45 ≥ 1: half the remainder
/// assert_eq!(landing_dt(0.8, 1.0, 0.3), (0.19999999999999996, true));
/// ```
pub fn landing_dt(t: f64, t_frame: f64, dt: f64) -> (f64, bool) {
    if t + dt >= t_frame {
        (t_frame - t, true)
    } else if t + 1.5 * dt >= t_frame {
        (0.5 * (t_frame - t), false)
    } else {
        (dt, false)
    }
}

/// What the controller did over one frame (one call of [`Stepper::advance_to`], or one frame
/// of [`Stepper::run_frames`] / [`Stepper::frames`]): the Δt it took and why, for messages
/// ("Δt = 0.1: the requested 1 clamped to the frame").
///
/// ```
/// # use stepwise::integrate::{DtPolicy, StepParams, Stepper};
/// # use stepwise::study::problems::Problem;
/// let p = Problem::by_name("stiff-decay").unwrap();
/// let mut st = Stepper::new(&stepwise::scheme::backward_euler(), StepParams::default()).unwrap();
/// let (mut t, mut x) = (0.0, p.initial_state());
/// st.advance_to(&p, &mut t, &mut x, 0.1, 0.1, DtPolicy::Constant(1.0)).unwrap();
/// let f = st.frame_steps();
/// assert_eq!((f.steps, f.dt_max, f.requested), (1, 0.1, 1.0));
/// assert!(f.clamped()); // every step shorter than the Δt asked for
/// assert_eq!((f.frame_shortened, f.recovering), (1, 0)); // by the frame, not a Newton failure
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameSteps {
    /// Accepted steps.
    pub steps: u64,
    /// Shortest accepted step (`+∞` when none).
    pub dt_min: f64,
    /// Longest accepted step (0 when none).
    pub dt_max: f64,
    /// The policy's "good Δt", smallest over the frame, before the Newton recovery cap and the
    /// landing clamp (`+∞` when every Δt is stable).
    pub requested: f64,
    /// For [`DtPolicy::Stable`]: the tightest bound met in the frame (the one with the smallest
    /// recommended Δt: the largest stable Δt, the limiting eigenvalue, the recommended Δt after
    /// the fudge), or [`StableDt::Unbounded`] when every bound was.
    pub bound: Option<StableDt>,
    /// The fudge factor the recommended Δt was multiplied by.
    pub fudge: f64,
    /// Attempts rejected (Newton failed) and retried at half the Δt.
    pub rejected: u64,
    /// Accepted steps that the frame made shorter than the Δt asked for (the landing on the
    /// frame time, or the half-remainder rule).
    pub frame_shortened: u64,
    /// Accepted steps capped below the Δt asked for after a failed Newton solve.
    pub recovering: u64,
}

impl FrameSteps {
    /// Nothing done yet (frame 0).
    pub const fn none() -> Self {
        Self {
            steps: 0,
            dt_min: f64::INFINITY,
            dt_max: 0.0,
            requested: f64::INFINITY,
            bound: None,
            fudge: f64::NAN,
            rejected: 0,
            frame_shortened: 0,
            recovering: 0,
        }
    }

    /// Every accepted step was shorter than the Δt asked for: the frame spacing (or a Newton
    /// failure) set the Δt, not the policy.
    pub fn clamped(&self) -> bool {
        self.steps > 0 && self.dt_max < self.requested * (1.0 - 1e-12)
    }

    /// Some step was shorter than the Δt asked for (landing on the frame, the half-remainder
    /// rule, or a Newton failure).
    pub fn shortened(&self) -> bool {
        self.steps > 0 && self.dt_min < self.requested * (1.0 - 1e-12)
    }

    fn record_policy(&mut self, good: f64, bound: Option<StableDt>) {
        self.requested = self.requested.min(good);
        match (bound, self.bound) {
            (
                Some(StableDt::Finite { recommended, .. }),
                Some(StableDt::Finite {
                    recommended: old, ..
                }),
            ) if recommended >= old => {}
            (Some(StableDt::Unbounded), Some(_)) => {}
            (Some(b), _) => self.bound = Some(b),
            (None, _) => {}
        }
    }

    fn record_step(&mut self, dt: f64, good: f64, recovering: bool) {
        self.steps += 1;
        if recovering {
            self.recovering += 1;
        }
        if dt < good * (1.0 - 1e-12) {
            self.frame_shortened += 1;
        }
        self.dt_min = self.dt_min.min(dt);
        self.dt_max = self.dt_max.max(dt);
    }
}

/// The state at one frame time.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Frame number (0 is the initial state).
    pub index: usize,
    /// The frame time `t_0 + index · frame_dt`, hit exactly.
    pub t: f64,
    /// The state at `t`.
    pub x: Vec<f64>,
    /// What the controller did to get there from the frame before ([`FrameSteps::none`] for
    /// frame 0).
    pub steps: FrameSteps,
}

fn check_frames(frame_dt: f64, frames: usize) -> Result<(), StepError> {
    if !(frame_dt > 0.0 && frame_dt.is_finite()) {
        return Err(StepError::BadFrames {
            what: "frame interval",
            value: frame_dt,
        });
    }
    if frames == 0 {
        return Err(StepError::BadFrames {
            what: "frame count",
            value: 0.0,
        });
    }
    Ok(())
}

/// Called by the controller around every accepted step (the particles' collisions). Both
/// methods default to doing nothing; `()` is the hook that does nothing.
pub trait StepHook {
    /// Before the attempt of a step from state `x`.
    fn before_step(&mut self, _x: &[f64]) {}
    /// After an accepted step to time `t`; may change `x` (then return `true`, so that a method
    /// with first-same-as-last data forgets it).
    fn after_step(&mut self, _t: f64, _x: &mut [f64]) -> bool {
        false
    }
}

impl StepHook for () {}

/// Why the controller took the Δt it took (for messages).
fn reason(policy: DtPolicy, recovering: bool) -> &'static str {
    if recovering {
        return "halved after a failed Newton solve";
    }
    match policy {
        DtPolicy::Constant(_) => "fixed",
        DtPolicy::FrameFraction(_) => "a fraction of the frame",
        DtPolicy::Stable => "stability-based",
        DtPolicy::Adaptive { .. } => "error-based",
    }
}

/// The step cap checked before a run with a fixed Δt: the same error (and message) the
/// controller gives when it projects the cap during a run.
///
/// ```
/// # use stepwise::integrate::frames::check_step_budget;
/// assert!(check_step_budget(0.0, 1.0, 1e-3, 1000).is_ok());
/// let e = check_step_budget(0.0, 1.0, 1e-3, 999).unwrap_err();
/// assert!(e.to_string().contains("1.000e3 steps; at most 9.99e2 are allowed"));
/// ```
pub fn check_step_budget(t0: f64, end: f64, dt: f64, max_steps: u64) -> Result<(), StepError> {
    let steps = ((end - t0) / dt).ceil();
    if steps > max_steps as f64 {
        return Err(StepError::TooManySteps {
            t: t0,
            dt,
            why: "fixed",
            end,
            steps,
            limit: max_steps,
        });
    }
    Ok(())
}

/// The step budget of one run: at most `max_steps` accepted steps from `start_steps` on, to
/// the run's end time `horizon` (for an error-based Δt: accepted plus rejected attempts, from
/// `start_rejected` on).
#[derive(Debug, Clone, Copy)]
pub(super) struct Budget {
    pub horizon: f64,
    pub start_steps: u64,
    /// [`Stats::work`](super::Stats::work) at the run's start.
    pub start_work: u64,
    pub start_rejected: u64,
}

impl Budget {
    /// A run to `horizon` counted from the counters `stats`.
    pub fn new(horizon: f64, stats: &Stats) -> Self {
        Self {
            horizon,
            start_steps: stats.steps,
            start_rejected: stats.rejected_steps,
            start_work: stats.work(),
        }
    }
}

impl Stepper {
    /// Book a rejected attempt of size `dt` at `t`: the next Δt is at most half of it, unless
    /// the halvings are used up.
    pub(super) fn reject(&mut self, t: f64, dt: f64) -> Result<(), StepError> {
        self.stats.rejected_steps += 1;
        let depth = self.recovery.map_or(0, |(_, d)| d);
        if depth >= self.params.max_halvings {
            return Err(StepError::NewtonDiverged {
                t,
                dt,
                halvings: depth,
            });
        }
        self.stats.halvings += 1;
        self.recovery = Some((0.5 * dt, depth + 1));
        self.just_rejected = true;
        Ok(())
    }

    /// What the controller did over the latest frame (the latest call of
    /// [`advance_to`](Self::advance_to), or the latest frame of a frame run): the Δt it took
    /// and why.
    pub fn frame_steps(&self) -> &FrameSteps {
        &self.frame_steps
    }

    /// The "good Δt" of `policy` at `(t, x)` for a frame of length `frame_dt` (`+∞` when every
    /// Δt is stable), before the Newton recovery cap and the landing clamp, and the stability
    /// bound it came from.
    fn policy_dt(
        &mut self,
        sys: &dyn System,
        t: f64,
        x: &[f64],
        frame_dt: f64,
        policy: DtPolicy,
    ) -> Result<(f64, Option<StableDt>), StepError> {
        Ok(match policy {
            DtPolicy::Constant(dt) => (dt, None),
            DtPolicy::FrameFraction(f) => (f * frame_dt, None),
            DtPolicy::Stable => {
                let b = self.stable_dt_dyn(sys, t, x)?;
                match b {
                    StableDt::Finite { recommended, .. } => (recommended, Some(b)),
                    _ => (f64::INFINITY, Some(b)),
                }
            }
            DtPolicy::Adaptive { .. } => (self.adaptive.map_or(f64::INFINITY, |a| a.h), None),
        })
    }

    /// The error controller's current proposal for the next step (`None` before the first
    /// error-based step of a run).
    pub fn adaptive_dt(&self) -> Option<f64> {
        self.adaptive.map(|a| a.h)
    }

    /// Hairer's starting step for an error estimate of order `q` (Hairer–Nørsett–Wanner I
    /// §II.4; SciPy's `select_initial_step`), at most `span`. Two v-evaluations.
    fn initial_step(
        &mut self,
        sys: &dyn System,
        t: f64,
        x: &[f64],
        tol: Tolerance,
        q: u32,
        span: f64,
    ) -> Result<f64, StepError> {
        let n = x.len();
        let rms = |v: &mut dyn Iterator<Item = f64>| -> f64 {
            let (sum, count) = v.fold((0.0, 0usize), |(s, c), r| (s + r * r, c + 1));
            if count == 0 {
                0.0
            } else {
                (sum / count as f64).sqrt()
            }
        };
        let scale = |e: usize| tol.atol + tol.rtol * x[e].abs();
        sys.velocity(t, x, &mut self.v0);
        self.stats.v_evaluations += 1;
        if !super::explicit::all_finite(&self.v0) {
            return Err(StepError::NonFiniteState {
                step: self.step_index,
                t,
            });
        }
        let d0 = rms(&mut (0..n).map(|e| x[e] / scale(e)));
        let d1 = rms(&mut (0..n).map(|e| self.v0[e] / scale(e)));
        let h0 = if d0 < 1e-5 || d1 < 1e-5 {
            1e-6
        } else {
            0.01 * d0 / d1
        }
        .min(span);
        for ((y, xe), fe) in self.x_save.iter_mut().zip(x).zip(&self.v0) {
            *y = xe + h0 * fe;
        }
        let mut f1 = vec![0.0; n];
        sys.velocity(t + h0, &self.x_save[..n], &mut f1);
        self.stats.v_evaluations += 1;
        let d2 = rms(&mut (0..n).map(|e| (f1[e] - self.v0[e]) / scale(e))) / h0;
        let h1 = if !(d2.is_finite()) {
            h0
        } else if d1 <= 1e-15 && d2 <= 1e-15 {
            (h0 * 1e-3).max(1e-6)
        } else {
            (0.01 / d1.max(d2)).powf(1.0 / (f64::from(q) + 1.0))
        };
        Ok((100.0 * h0).min(h1).min(span))
    }

    /// The error-based controller on one frame (see the module docs).
    #[allow(clippy::too_many_arguments)]
    fn advance_adaptive(
        &mut self,
        sys: &dyn System,
        t: &mut f64,
        x: &mut [f64],
        t_frame: f64,
        tol: Tolerance,
        hook: &mut dyn StepHook,
        budget: Budget,
    ) -> Result<u64, StepError> {
        let Some(q) = self.method().error_order() else {
            return Err(StepError::Unsupported {
                scheme: self.id().to_string(),
                reason: "it has no error estimate (no embedded weights b_hat), so no error-based \
                         Δt; use a pair (dormand-prince, bogacki-shampine, tsitouras5, heun-euler, \
                         tr-bdf2, or a tableau with b_hat) or give a Δt"
                    .to_string(),
            });
        };
        let k = f64::from(q) + 1.0;
        let start = *t;
        let slack = 4.0 * f64::EPSILON * (t_frame.abs() + (t_frame - start).abs());
        let n = x.len();
        let mut steps = 0;
        self.frame_steps = FrameSteps {
            fudge: self.params.fudge,
            ..FrameSteps::none()
        };
        while *t < t_frame {
            self.ensure(sys, n)?;
            let mut st = match self.adaptive {
                Some(st) if st.tol == tol => st,
                _ => AdaptiveState {
                    tol,
                    h: self.initial_step(sys, *t, x, tol, q, budget.horizon - *t)?,
                    err_prev: 1.0,
                    rejected: false,
                    newton_failures: 0,
                },
            };
            let h = st.h;
            if !(h > 8.0 * f64::EPSILON * t.abs() && h.is_finite() && *t + h > *t) {
                return Err(StepError::StepTooSmall { t: *t, dt: h });
            }
            self.frame_steps.record_policy(h, None);
            // (end, lands on the frame, shortened by the frame)
            let (end, lands, clamped) = if *t + h >= t_frame - slack {
                (t_frame, true, *t + h > t_frame + slack)
            } else if *t + 1.5 * h >= t_frame {
                // the lecture's half-remainder rule: two equal steps instead of a sliver
                (*t + 0.5 * (t_frame - *t), false, true)
            } else {
                (*t + h, false, false)
            };
            let dt = end - *t;
            if dt.is_nan() || dt <= 0.0 {
                return Err(StepError::StepTooSmall { t: *t, dt });
            }
            let attempts = (self.stats.steps - budget.start_steps)
                + (self.stats.rejected_steps - budget.start_rejected);
            if attempts >= self.params.max_steps {
                return Err(StepError::StepCapReached {
                    t: *t,
                    dt: h,
                    rtol: tol.rtol,
                    atol: tol.atol,
                    end: budget.horizon,
                    attempts,
                    limit: self.params.max_steps,
                });
            }
            self.x_save[..n].copy_from_slice(x);
            hook.before_step(x);
            match self.try_attempt(sys, *t, x, dt, Some(tol))? {
                Some(report) => {
                    let err = report.error.unwrap_or(f64::INFINITY);
                    if err <= 1.0 {
                        *t = if lands { t_frame } else { end };
                        self.stats.steps += 1;
                        self.step_index += 1;
                        self.frame_steps.record_step(dt, h, false);
                        steps += 1;
                        // the PI controller
                        let e = err.max(1e-10);
                        let mut fac =
                            SAFETY * e.powf(-PI_ALPHA / k) * st.err_prev.powf(PI_BETA / k);
                        fac = fac.clamp(MIN_SHRINK, MAX_GROWTH);
                        if st.rejected {
                            fac = fac.min(1.0);
                        }
                        if !clamped {
                            st.h = dt * fac;
                            st.err_prev = err.max(1e-4);
                        } else if fac < 1.0 {
                            // a step the frame shortened keeps the controller's own proposal,
                            // unless even the shorter step was near the tolerance
                            st.h = st.h.min(dt * fac);
                        }
                        st.rejected = false;
                        st.newton_failures = 0;
                        self.adaptive = Some(st);
                        if hook.after_step(*t, x) {
                            self.state_changed();
                        }
                    } else {
                        x.copy_from_slice(&self.x_save[..n]);
                        self.method_mut().reject_step();
                        self.stats.rejected_steps += 1;
                        self.frame_steps.rejected += 1;
                        let fac = if err.is_finite() {
                            (SAFETY * err.powf(-1.0 / k)).clamp(MIN_SHRINK, 1.0)
                        } else {
                            MIN_SHRINK
                        };
                        st.h = dt * fac;
                        st.rejected = true;
                        self.adaptive = Some(st);
                    }
                }
                None => {
                    // Newton failed (x is unchanged): the same controller, at half the Δt
                    self.stats.rejected_steps += 1;
                    self.stats.halvings += 1;
                    self.frame_steps.rejected += 1;
                    st.newton_failures += 1;
                    if st.newton_failures > self.params.max_halvings {
                        return Err(StepError::NewtonDiverged {
                            t: *t,
                            dt,
                            halvings: st.newton_failures - 1,
                        });
                    }
                    st.h = 0.5 * dt;
                    st.rejected = true;
                    self.adaptive = Some(st);
                }
            }
        }
        Ok(steps)
    }

    /// Advance `(t, x)` to `t_frame` by the lecture's algorithm; returns the number of steps.
    /// On return `t == t_frame` exactly. `frame_dt` is the frame length used by
    /// [`DtPolicy::FrameFraction`]. The step budget ([`StepParams::max_steps`]) counts from
    /// this call to `t_frame`.
    pub fn advance_to<S: System + ?Sized>(
        &mut self,
        sys: &S,
        t: &mut f64,
        x: &mut [f64],
        t_frame: f64,
        frame_dt: f64,
        policy: DtPolicy,
    ) -> Result<u64, StepError> {
        self.advance_to_with(sys, t, x, t_frame, frame_dt, policy, &mut ())
    }

    /// [`advance_to`](Self::advance_to) with a [`StepHook`] called around every accepted step.
    #[allow(clippy::too_many_arguments)]
    pub fn advance_to_with<S: System + ?Sized>(
        &mut self,
        sys: &S,
        t: &mut f64,
        x: &mut [f64],
        t_frame: f64,
        frame_dt: f64,
        policy: DtPolicy,
        hook: &mut dyn StepHook,
    ) -> Result<u64, StepError> {
        let budget = Budget::new(t_frame, &self.stats);
        super::stepper::with_dyn(sys, |sys| {
            self.advance(sys, t, x, t_frame, frame_dt, policy, hook, budget)
        })
    }

    /// The controller: every loop over time in the crate is this one.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn advance(
        &mut self,
        sys: &dyn System,
        t: &mut f64,
        x: &mut [f64],
        t_frame: f64,
        frame_dt: f64,
        policy: DtPolicy,
        hook: &mut dyn StepHook,
        budget: Budget,
    ) -> Result<u64, StepError> {
        policy.validate()?;
        if !t_frame.is_finite() {
            return Err(StepError::BadFrames {
                what: "frame time",
                value: t_frame,
            });
        }
        if let DtPolicy::Adaptive { rtol, atol } = policy {
            let tol = Tolerance { rtol, atol };
            return self.advance_adaptive(sys, t, x, t_frame, tol, hook, budget);
        }
        let start = *t;
        // Round-off allowed between the frame time and the end of the step that should land on
        // it: each step's end is `anchor + n Δt` (one product and one sum from the frame's
        // start, not n accumulated sums), so it is within a few ulps of the frame time plus
        // the rounding of Δt itself times n (≤ ε·frame). Four ulps of both is ample, and far
        // below any Δt the controller would otherwise take.
        let slack = 4.0 * f64::EPSILON * (t_frame.abs() + (t_frame - start).abs());
        let mut steps = 0;
        self.frame_steps = FrameSteps {
            fudge: self.params.fudge,
            ..FrameSteps::none()
        };
        // the run of equal Δt the current step belongs to: its start, its Δt, steps so far
        let (mut anchor, mut run_dt, mut run_n) = (start, f64::NAN, 0.0);
        while *t < t_frame {
            let (mut good, bound) = self.policy_dt(sys, *t, x, frame_dt, policy)?;
            self.frame_steps.record_policy(good, bound);
            let recovering = self.recovery.is_some_and(|(cap, _)| cap < good);
            let requested = good;
            if let Some((cap, _)) = self.recovery {
                good = good.min(cap);
            }
            if good.to_bits() != run_dt.to_bits() {
                (anchor, run_dt, run_n) = (*t, good, 0.0);
            }
            let next = anchor + (run_n + 1.0) * good;
            let (end, lands) = if next >= t_frame - slack {
                (t_frame, true)
            } else if *t + 1.5 * good >= t_frame {
                // the lecture's half-remainder rule: two equal steps instead of a sliver
                run_dt = f64::NAN;
                (*t + 0.5 * (t_frame - *t), false)
            } else {
                (next, false)
            };
            let taken = (self.stats.steps - budget.start_steps) as f64;
            let needed = taken + ((budget.horizon - *t) / good.min(budget.horizon - *t)).ceil();
            if needed > self.params.max_steps as f64 {
                return Err(StepError::TooManySteps {
                    t: *t,
                    dt: good,
                    why: reason(policy, recovering),
                    end: budget.horizon,
                    steps: needed,
                    limit: self.params.max_steps,
                });
            }
            let why = reason(policy, recovering);
            // the work at the Δt the policy asks for: a Δt halved after a failed Newton solve
            // grows back, so it is not projected over the rest of the run
            let left = ((budget.horizon - *t) / requested.min(budget.horizon - *t)).ceil();
            self.check_work(&budget, left, policy, (*t, requested, why))?;
            let dt = end - *t;
            if dt.is_nan() || dt <= 0.0 || end <= *t {
                // Δt below the resolution of t: would loop forever
                return Err(StepError::BadDt { dt });
            }
            hook.before_step(x);
            if self.attempt(sys, *t, x, dt)? {
                *t = if lands { t_frame } else { end };
                self.frame_steps.record_step(dt, good, recovering);
                run_n += 1.0;
                steps += 1;
                if let Some((cap, depth)) = self.recovery {
                    // grow back by at most 2× per accepted step toward the requested Δt; not
                    // on the first step after a rejection (Hairer–Nørsett–Wanner's rule: the
                    // size that just failed is not retried at once), nor after a step whose
                    // Newton solve was hard (near the edge of its reach at this Δt)
                    let hold = std::mem::take(&mut self.just_rejected);
                    if hold {
                        self.recovery = Some((cap, depth));
                    } else {
                        self.recovery = (depth > 1).then_some((2.0 * cap, depth - 1));
                    }
                }
                if hook.after_step(*t, x) {
                    self.state_changed();
                }
            } else {
                self.frame_steps.rejected += 1;
                self.reject(*t, dt)?;
            }
        }
        Ok(steps)
    }

    /// Step from `t0` through `frames` frames of length `frame_dt`, calling `on_frame(index, t,
    /// x)` at `t0` and at every frame time `t0 + k · frame_dt`. On error `x` holds the last good
    /// state. The step budget ([`StepParams::max_steps`]) covers the whole run.
    #[allow(clippy::too_many_arguments)]
    pub fn run_frames<S: System + ?Sized>(
        &mut self,
        sys: &S,
        t0: f64,
        x: &mut [f64],
        frame_dt: f64,
        frames: usize,
        policy: DtPolicy,
        mut on_frame: impl FnMut(usize, f64, &[f64]),
    ) -> Result<(), StepError> {
        check_frames(frame_dt, frames)?;
        policy.validate()?;
        let budget = Budget::new(t0 + frames as f64 * frame_dt, &self.stats);
        // a new run: the error controller starts afresh
        self.adaptive = None;
        super::stepper::with_dyn(sys, |sys| {
            let mut t = t0;
            on_frame(0, t, x);
            for k in 1..=frames {
                let t_frame = t0 + k as f64 * frame_dt;
                self.advance(sys, &mut t, x, t_frame, frame_dt, policy, &mut (), budget)?;
                on_frame(k, t, x);
            }
            Ok(())
        })
    }

    /// The frames as an iterator (frame 0, the initial state, first). After an error the
    /// iterator yields it once and then ends.
    pub fn frames<'a, S: System + ?Sized>(
        &'a mut self,
        sys: &'a S,
        t0: f64,
        x0: Vec<f64>,
        frame_dt: f64,
        frames: usize,
        policy: DtPolicy,
    ) -> Frames<'a, S> {
        let error = check_frames(frame_dt, frames)
            .and_then(|()| policy.validate())
            .err();
        let budget = Budget::new(t0 + frames as f64 * frame_dt, &self.stats);
        self.adaptive = None;
        Frames {
            stepper: self,
            sys,
            t0,
            t: t0,
            x: x0,
            frame_dt,
            frames,
            next: 0,
            policy,
            error,
            finished: false,
            budget,
        }
    }
}

/// An iterator over [`Frame`]s; see [`Stepper::frames`].
pub struct Frames<'a, S: System + ?Sized> {
    stepper: &'a mut Stepper,
    sys: &'a S,
    t0: f64,
    t: f64,
    x: Vec<f64>,
    frame_dt: f64,
    frames: usize,
    next: usize,
    policy: DtPolicy,
    error: Option<StepError>,
    finished: bool,
    budget: Budget,
}

impl<S: System + ?Sized> Frames<'_, S> {
    /// The state after the last frame yielded (the last good state after an error).
    pub fn state(&self) -> (f64, &[f64]) {
        (self.t, &self.x)
    }
}

impl<S: System + ?Sized> Iterator for Frames<'_, S> {
    type Item = Result<Frame, StepError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.finished {
            return None;
        }
        if let Some(e) = self.error.take() {
            self.finished = true;
            return Some(Err(e));
        }
        if self.next > self.frames {
            self.finished = true;
            return None;
        }
        let k = self.next;
        if k > 0 {
            let t_frame = self.t0 + k as f64 * self.frame_dt;
            let (stepper, t, x) = (&mut *self.stepper, &mut self.t, &mut self.x);
            let (frame_dt, policy, budget) = (self.frame_dt, self.policy, self.budget);
            let r = super::stepper::with_dyn(self.sys, |sys| {
                stepper.advance(sys, t, x, t_frame, frame_dt, policy, &mut (), budget)
            });
            if let Err(e) = r {
                self.finished = true;
                return Some(Err(e));
            }
        }
        self.next += 1;
        Some(Ok(Frame {
            index: k,
            t: self.t,
            x: self.x.clone(),
            steps: if k > 0 {
                self.stepper.frame_steps
            } else {
                FrameSteps::none()
            },
        }))
    }
}
