//! [`Stepper`]: one [`Method`] and the one controller that owns every loop over time (see
//! [`frames`](super::frames) for the landing rule). It holds only scratch space, counters and
//! the controller's memory (the Newton recovery cap, the cached stability limits); the state is
//! borrowed per call (diffsol's and rapier's shape).

use super::linear::JacobianWork;
use super::method::{Method, StepContext, StepFailure, method_for};
use super::{Stats, StepParams, System};
use crate::analysis::polar::PolarTable;
use crate::analysis::{Limit, StabilityFunction, StableDt, float_ray_stability_limit};
use crate::error::StepError;
use crate::scheme::Scheme;
use nalgebra::DMatrix;
use num_complex::Complex64;

/// Advances a [`System`] with one [`Method`]. Stage buffers are allocated when the dimension
/// changes, never per step.
///
/// ```
/// # use stepwise::integrate::{Stepper, StepParams, System};
/// struct Decay;
/// impl System for Decay {
///     fn dim(&self) -> usize { 1 }
///     fn velocity(&self, _t: f64, x: &[f64], out: &mut [f64]) { out[0] = -1e6 * x[0]; }
/// }
/// let mut be = Stepper::new(&stepwise::scheme::backward_euler(), StepParams::default()).unwrap();
/// let (mut t, mut x) = (0.0, vec![1.0]);
/// be.step(&Decay, &mut t, &mut x, 1.0).unwrap();
/// assert!(x[0] > 0.0 && (x[0] - 1.0 / (1.0 + 1e6)).abs() < 1e-15);
/// ```
#[derive(Debug, Clone)]
pub struct Stepper {
    method: Box<dyn Method>,
    pub(super) params: StepParams,
    pub(super) stats: Stats,
    n: usize,
    pub(super) jac: JacobianWork,
    pub(super) v0: Vec<f64>,
    pub(super) step_index: u64,
    jac_needed: bool,
    /// After a failed step: the largest Δt allowed next, and how many halvings deep it is.
    pub(super) recovery: Option<(f64, u32)>,
    /// The last attempt was rejected (the next accepted step does not grow Δt).
    pub(super) just_rejected: bool,
    /// Newton solves per step (implicit stages of a DIRK tableau; 1 for a coupled solve).
    solves_per_step: u64,
    /// What the controller did over the latest frame (see [`Stepper::frame_steps`]).
    pub(super) frame_steps: super::frames::FrameSteps,
    /// The error-based controller's memory (its proposal and the previous error), kept from
    /// one frame to the next.
    pub(super) adaptive: Option<super::frames::AdaptiveState>,
    /// The state before an error-controlled attempt, put back when it is rejected.
    pub(super) x_save: Vec<f64>,
    /// The method's polar table of stability limits (the process-wide one of its stability
    /// function, [`PolarTable::shared`]; `None` until the first stability-based Δt).
    polar: Option<std::sync::Arc<PolarTable>>,
}

/// The Newton solves one step of `tab` makes: its implicit diagonal stages (DIRK), or one
/// coupled solve (fully implicit), or none (explicit).
fn implicit_solves(tab: &crate::scheme::ButcherTableau) -> u64 {
    if tab.is_explicit() {
        0
    } else if tab.is_diagonally_implicit() {
        (0..tab.stages()).filter(|&i| tab.a()[i][i] != 0.0).count() as u64
    } else {
        1
    }
    .max(1)
}

/// A [`System`] behind a reference, as a sized type (so any `S: ?Sized` becomes `&dyn System`).
struct AsDyn<'a, S: ?Sized>(&'a S);

impl<S: System + ?Sized> System for AsDyn<'_, S> {
    fn dim(&self) -> usize {
        self.0.dim()
    }
    #[inline]
    fn velocity(&self, t: f64, x: &[f64], out: &mut [f64]) {
        self.0.velocity(t, x, out)
    }
    fn jacobian(&self, t: f64, x: &[f64], jac: &mut DMatrix<f64>) -> bool {
        self.0.jacobian(t, x, jac)
    }
    fn jacobian_block_size(&self) -> Option<usize> {
        self.0.jacobian_block_size()
    }
    fn block_jacobian(&self, t: f64, x: &[f64], blocks: &mut [f64]) -> bool {
        self.0.block_jacobian(t, x, blocks)
    }
    fn partition(&self) -> Option<super::Partition> {
        self.0.partition()
    }
    fn blocks(&self) -> Option<&dyn super::block::BlockStep> {
        self.0.blocks()
    }
}

/// Call `f` with `sys` as `&dyn System`.
pub(super) fn with_dyn<S: System + ?Sized, R>(sys: &S, f: impl FnOnce(&dyn System) -> R) -> R {
    f(&AsDyn(sys))
}

impl Stepper {
    /// A stepper for a catalogue or user `scheme` ([`method_for`]): explicit tableaux stage by
    /// stage (Shu–Osher forms in that form), lower-triangular (DIRK) tableaux by Newton per
    /// stage, fully implicit tableaux (2-stage Gauss, Radau IIA) by Newton on all `s·n` stage
    /// unknowns at once with a dense `(s·n)²` matrix. That last path refuses systems that
    /// declare a block-diagonal Jacobian ([`StepError::Unsupported`] at the first step): for
    /// many particles use a diagonally implicit scheme.
    pub fn new(scheme: &Scheme, params: StepParams) -> Result<Self, StepError> {
        Self::with_method(method_for(scheme), params)
    }

    /// A stepper for any [`Method`], e.g. one defined outside this crate.
    pub fn with_method(method: Box<dyn Method>, params: StepParams) -> Result<Self, StepError> {
        params.validate()?;
        let solves_per_step = method.scheme().map_or(1, |s| implicit_solves(s.tableau()));
        Ok(Self {
            method,
            params,
            stats: Stats::default(),
            n: usize::MAX,
            jac: JacobianWork::default(),
            v0: Vec::new(),
            step_index: 0,
            jac_needed: false,
            recovery: None,
            just_rejected: false,
            solves_per_step,
            frame_steps: super::frames::FrameSteps::none(),
            adaptive: None,
            x_save: Vec::new(),
            polar: None,
        })
    }

    /// The method being stepped.
    pub fn method(&self) -> &dyn Method {
        &*self.method
    }

    pub(super) fn method_mut(&mut self) -> &mut dyn Method {
        &mut *self.method
    }

    /// The catalogue scheme being stepped (`None` for a user [`Method`] without one).
    pub fn scheme(&self) -> Option<&Scheme> {
        self.method.scheme()
    }

    /// The method's id (`rk4`, or a user method's).
    pub fn id(&self) -> &str {
        self.method.id()
    }

    /// The method's stability function `R(z)`, used by the stability-based Δt.
    pub fn stability_function(&self) -> Option<&StabilityFunction> {
        self.method.stability_function()
    }

    /// The step parameters.
    pub fn params(&self) -> &StepParams {
        &self.params
    }

    /// Replace the step parameters.
    pub fn set_params(&mut self, params: StepParams) -> Result<(), StepError> {
        params.validate()?;
        self.params = params;
        Ok(())
    }

    /// The counters since construction (or the last [`reset_stats`](Self::reset_stats)).
    pub fn stats(&self) -> &Stats {
        &self.stats
    }

    /// Zero the counters.
    pub fn reset_stats(&mut self) {
        self.stats = Stats::default();
    }

    /// True when the method has implicit stages (needs Jacobians and linear solves).
    pub fn is_implicit(&self) -> bool {
        self.method.is_implicit()
    }

    /// The largest Δt the controller allows after failed Newton solves (`None`: no failure is
    /// being recovered from). It halves on each failure and doubles on each accepted step until
    /// it reaches the requested Δt.
    pub fn recovery_dt(&self) -> Option<f64> {
        self.recovery.map(|(dt, _)| dt)
    }

    /// Tell the method that the state was changed between steps (FSAL data is dropped).
    pub fn state_changed(&mut self) {
        self.method.reset();
    }

    pub(super) fn ensure(&mut self, sys: &dyn System, len: usize) -> Result<(), StepError> {
        let n = sys.dim();
        if len != n {
            return Err(StepError::DimensionMismatch {
                expected: n,
                got: len,
            });
        }
        if self.is_implicit() || self.jac_needed {
            self.jac.prepare(sys)?;
        }
        if n != self.n {
            self.method.resize(n);
            self.method.reset();
            self.v0 = vec![0.0; n];
            self.x_save = vec![0.0; n];
            self.n = n;
        }
        Ok(())
    }

    /// The least work ([`Stats::work`]) one step of the method can cost: one evaluation per
    /// explicit stage; an implicit solve adds a Jacobian and at least one more evaluation per
    /// stage it solves for. 1 for a user method without a tableau.
    pub fn min_work_per_step(&self) -> u64 {
        match self.method.scheme() {
            None => 1,
            Some(s) => {
                let tab = s.tableau();
                let stages = tab.stages() as u64;
                if tab.is_explicit() {
                    stages
                } else if tab.is_diagonally_implicit() {
                    stages + 2 * self.solves_per_step
                } else {
                    3 * stages
                }
            }
        }
    }

    /// The step cap and the work budget of a run from `t0` to `end` at the fixed `dt`, checked
    /// before it starts (the same errors the controller gives when it projects them during the
    /// run, so a caller can call them bad input): [`StepError::TooManySteps`], or
    /// [`StepError::TooMuchWork`] at the method's least work per step.
    ///
    /// ```
    /// # use stepwise::integrate::{Stepper, StepParams};
    /// let st = Stepper::new(&stepwise::scheme::rk4(), StepParams::default()).unwrap();
    /// assert!(st.check_fixed_dt(0.0, 1.0, 1e-6).is_ok()); // 10⁶ steps, 4·10⁶ evaluations
    /// let e = st.check_fixed_dt(0.0, 1.0, 1e-7).unwrap_err(); // 4·10⁷ evaluations
    /// assert!(e.to_string().contains("the work budget"), "{e}");
    /// ```
    pub fn check_fixed_dt(&self, t0: f64, end: f64, dt: f64) -> Result<(), StepError> {
        super::frames::check_step_budget(t0, end, dt, self.params.max_steps)?;
        let steps = ((end - t0) / dt).ceil();
        let per_step = self.min_work_per_step() as f64;
        if steps * per_step > self.params.max_work as f64 {
            return Err(StepError::TooMuchWork {
                t: t0,
                dt,
                why: "fixed",
                end,
                steps,
                work: steps * per_step,
                limit: self.params.max_work,
            });
        }
        Ok(())
    }

    /// The work budget ([`StepParams::max_work`]) before a step at `(t, dt)`: the work so far
    /// in the run plus `remaining` steps at the run's average work per step (at the method's
    /// least, plus a v-evaluation and a Jacobian for the stability-based Δt, until the run has
    /// taken 100 steps or spent a hundredth of the budget).
    pub(super) fn check_work(
        &self,
        budget: &super::frames::Budget,
        remaining: f64,
        policy: super::DtPolicy,
        (t, dt, why): (f64, f64, &'static str),
    ) -> Result<(), StepError> {
        let limit = self.params.max_work;
        let done = (self.stats.work() - budget.start_work) as f64;
        let taken = (self.stats.steps - budget.start_steps) as f64;
        let least = self.min_work_per_step() as f64
            + if policy == super::DtPolicy::Stable {
                2.0
            } else {
                0.0
            };
        let per_step = if taken >= 100.0 || done * 100.0 >= limit as f64 {
            done / taken.max(1.0)
        } else {
            least
        };
        let work = done + remaining * per_step;
        if work > limit as f64 {
            return Err(StepError::TooMuchWork {
                t,
                dt,
                why,
                end: budget.horizon,
                steps: remaining,
                work,
                limit,
            });
        }
        Ok(())
    }

    /// One attempt of the method (no retry): `Ok(true)` accepted, `Ok(false)` retry at a
    /// smaller Δt, `Err` stop. On anything but `Ok(true)` `x` is unchanged.
    pub(super) fn attempt(
        &mut self,
        sys: &dyn System,
        t: f64,
        x: &mut [f64],
        dt: f64,
    ) -> Result<bool, StepError> {
        let accepted = self.try_attempt(sys, t, x, dt, None)?.is_some();
        if accepted {
            self.stats.steps += 1;
            self.step_index += 1;
        }
        Ok(accepted)
    }

    /// One attempt with the error estimate wanted at `tolerance`: `Ok(Some(report))` when the
    /// method succeeded (not counted as a step: the caller decides on acceptance),
    /// `Ok(None)` retry at a smaller Δt (x unchanged), `Err` stop.
    pub(super) fn try_attempt(
        &mut self,
        sys: &dyn System,
        t: f64,
        x: &mut [f64],
        dt: f64,
        tolerance: Option<super::frames::Tolerance>,
    ) -> Result<Option<super::method::StepReport>, StepError> {
        self.ensure(sys, x.len())?;
        let mut ctx = StepContext {
            params: &self.params,
            stats: &mut self.stats,
            jac: &mut self.jac,
            tolerance,
        };
        let r = self.method.try_step(sys, &mut ctx, t, x, dt);
        match r {
            Ok(report) => Ok(Some(report)),
            Err(StepFailure::Retry) => {
                self.method.reset();
                Ok(None)
            }
            Err(StepFailure::NonFinite) => Err(StepError::NonFiniteState {
                step: self.step_index,
                t,
            }),
            Err(StepFailure::Error(e)) => Err(e),
        }
    }

    /// One step of size `dt` from `(t, x)`: on success `x` is the new state and `t = t + dt`
    /// exactly as `t + dt` rounds.
    ///
    /// This is the controller on the interval `[t, t + dt]`: an implicit step whose Newton
    /// iteration fails is retried at half the size, and the following substeps grow back by
    /// at most 2× per accepted substep toward `dt` (up to [`StepParams::max_halvings`] halvings
    /// deep; [`Stats::halvings`] counts them). The recovery carries over to the next call. A
    /// state or v that becomes NaN or infinite stops with [`StepError::NonFiniteState`]; on
    /// every error `x` and `t` keep the last good values.
    pub fn step<S: System + ?Sized>(
        &mut self,
        sys: &S,
        t: &mut f64,
        x: &mut [f64],
        dt: f64,
    ) -> Result<(), StepError> {
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(StepError::BadDt { dt });
        }
        if !t.is_finite() {
            return Err(StepError::NonFiniteState {
                step: self.step_index,
                t: *t,
            });
        }
        let t_end = *t + dt;
        with_dyn(sys, |sys| {
            if self.recovery.is_none() {
                // the step of exactly the size asked for (not `t_end − t`, which is Δt rounded
                // to the resolution of t: a run of step() calls must advance the state by n Δt)
                if self.attempt(sys, *t, x, dt)? {
                    *t = t_end;
                    return Ok(());
                }
                self.reject(*t, dt)?;
            }
            let budget = super::frames::Budget::new(t_end, &self.stats);
            let policy = super::DtPolicy::Constant(dt);
            self.advance(sys, t, x, t_end, dt, policy, &mut (), budget)
                .map(|_| ())
        })
    }

    /// The stability-based Δt at `(t, x)`: the Jacobian's spectrum bounded by balanced
    /// Gershgorin discs (see [`linear`](super::linear)), then the method's largest stable Δt
    /// along those rays with the fudge factor. The limit along each direction comes from the
    /// stability function's [`PolarTable`]: root-found once per process on a grid of
    /// directions `π/2⁸` apart; a direction between two grid directions takes the radius of a
    /// region between them on which `|R| ≤ 1` is proved, never above the limit along it (a real
    /// negative or imaginary spectrum needs one root finding for the whole process).
    /// Costs one v-evaluation and one Jacobian.
    pub fn stable_dt<S: System + ?Sized>(
        &mut self,
        sys: &S,
        t: f64,
        x: &[f64],
    ) -> Result<StableDt, StepError> {
        with_dyn(sys, |sys| self.stable_dt_dyn(sys, t, x))
    }

    pub(super) fn stable_dt_dyn(
        &mut self,
        sys: &dyn System,
        t: f64,
        x: &[f64],
    ) -> Result<StableDt, StepError> {
        if self.method.stability_function().is_none() {
            return Err(StepError::Unsupported {
                scheme: self.id().to_string(),
                reason: "it has no stability function R(z), so no stability-based Δt; give a Δt"
                    .to_string(),
            });
        }
        self.jac_needed = true;
        self.ensure(sys, x.len())?;
        sys.velocity(t, x, &mut self.v0);
        self.stats.v_evaluations += 1;
        if !super::explicit::all_finite(&self.v0) {
            return Err(StepError::NonFiniteState {
                step: self.step_index,
                t,
            });
        }
        self.jac.evaluate(sys, t, x, &self.v0, &mut self.stats)?;
        let candidates = self.jac.spectrum_candidates();
        let res = self.cached_stable_dt(&candidates)?;
        if let StableDt::NoneStable { eigenvalue } = res {
            // the catalogue schemes with a stable Δt along every candidate's ray
            let suggestion = crate::scheme::catalogue()
                .iter()
                .filter(|s| {
                    let r = StabilityFunction::from_tableau(s.tableau());
                    candidates.iter().all(|z| {
                        *z == Complex64::new(0.0, 0.0)
                            || !matches!(float_ray_stability_limit(&r, *z), Limit::Finite(t) if t <= 0.0)
                    })
                })
                .map(|s| s.id().to_string())
                .collect::<Vec<_>>()
                .join(", ");
            return Err(StepError::NoStableDt {
                scheme: self.id().to_string(),
                eigenvalue,
                suggestion,
                t,
            });
        }
        Ok(res)
    }

    /// A lower bound of the stability limit along the direction of angle `theta` (per unit
    /// |λ|), from the method's polar table: the root-found limit on the grid directions
    /// `kπ/2⁸` (which include the real and imaginary axes), and between them the radius of a
    /// region on which `|R| ≤ 1` is proved ([`crate::analysis::polar`]). Each entry is computed
    /// once per process.
    fn direction_limit(&mut self, theta: f64) -> Limit {
        let method = &self.method;
        self.polar
            .get_or_insert_with(|| {
                PolarTable::shared(method.stability_function().expect("checked by caller"))
            })
            .limit(theta)
    }

    /// [`max_stable_dt`](crate::analysis::max_stable_dt) with the per-direction limits from the
    /// cache.
    fn cached_stable_dt(&mut self, eigenvalues: &[Complex64]) -> Result<StableDt, StepError> {
        let mut best: Option<(f64, Complex64)> = None;
        for &lambda in eigenvalues {
            let size = lambda.norm();
            if !(size.is_finite() && lambda.re.is_finite() && lambda.im.is_finite()) {
                return Err(StepError::BadParameter {
                    name: "eigenvalue estimate",
                    value: size,
                    expected: "finite (the Jacobian has non-finite entries)",
                });
            }
            if size == 0.0 {
                continue;
            }
            let limit = self.direction_limit(lambda.im.atan2(lambda.re));
            match limit {
                Limit::Unbounded => {}
                Limit::Finite(tau) if tau <= 0.0 => {
                    return Ok(StableDt::NoneStable { eigenvalue: lambda });
                }
                Limit::Finite(tau) => {
                    let dt = tau / size;
                    if best.is_none_or(|(b, _)| dt < b) {
                        best = Some((dt, lambda));
                    }
                }
            }
        }
        Ok(match best {
            None => StableDt::Unbounded,
            Some((dt, limiting)) => StableDt::Finite {
                dt,
                recommended: self.params.fudge * dt,
                limiting,
            },
        })
    }
}

/// `dx/dt = λx` for complex `λ = a + ib`, written as the real 2 × 2 system
/// `(u, w)' = (a u − b w, b u + a w)` with its analytic Jacobian.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ComplexLinear {
    pub lambda: Complex64,
}

impl System for ComplexLinear {
    fn dim(&self) -> usize {
        2
    }
    fn velocity(&self, _t: f64, x: &[f64], out: &mut [f64]) {
        let (a, b) = (self.lambda.re, self.lambda.im);
        out[0] = a * x[0] - b * x[1];
        out[1] = b * x[0] + a * x[1];
    }
    fn jacobian(&self, _t: f64, _x: &[f64], jac: &mut DMatrix<f64>) -> bool {
        let (a, b) = (self.lambda.re, self.lambda.im);
        jac[(0, 0)] = a;
        jac[(0, 1)] = -b;
        jac[(1, 0)] = b;
        jac[(1, 1)] = a;
        true
    }
}

/// The amplification factor *measured from the implementation*: one step (Δt = 1, Newton and
/// all) of the real 2 × 2 form of `dx/dt = λx` with `λ = z`, from `(1, 0)`, read as `x₁ + i y₁`.
/// For a correct stepper it equals `R(z)` from the analysis.
///
/// ```
/// # use num_complex::Complex64;
/// let z = Complex64::new(-1.5, 0.5);
/// let be = stepwise::scheme::backward_euler();
/// let m = stepwise::integrate::measured_amplification(&be, z).unwrap();
/// assert!((m - 1.0 / (1.0 - z)).norm() < 1e-13);
/// ```
pub fn measured_amplification(scheme: &Scheme, z: Complex64) -> Result<Complex64, StepError> {
    if !(z.re.is_finite() && z.im.is_finite()) {
        return Err(StepError::BadParameter {
            name: "z",
            value: if z.re.is_finite() { z.im } else { z.re },
            expected: "finite",
        });
    }
    let params = StepParams::default()
        .with_newton_tol(1e-14)
        .with_max_halvings(0);
    let mut stepper = Stepper::new(scheme, params)?;
    let (mut t, mut x) = (0.0, [1.0, 0.0]);
    stepper.step(&ComplexLinear { lambda: z }, &mut t, &mut x, 1.0)?;
    Ok(Complex64::new(x[0], x[1]))
}
