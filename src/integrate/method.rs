//! The open [`Method`] trait: one step of a time-stepping method, dispatched by the
//! [`Stepper`](super::Stepper)'s controller. Every catalogue scheme runs through it
//! ([`method_for`]): explicit tableaux ([`ExplicitRk`]), Shu–Osher forms ([`ShuOsherRk`]),
//! diagonally implicit tableaux ([`DiagonallyImplicitRk`]) and fully implicit ones
//! ([`FullyImplicitRk`]); a user adds a method in their own crate by implementing it and handing
//! it to [`Stepper::with_method`](super::Stepper::with_method).
//!
//! A method only *attempts* a step of the size it is given; the controller owns time: it picks
//! Δt from the policy, lands on frames, halves after a [`StepFailure::Retry`] and grows back,
//! counts steps, and enforces the step budget.
//!
//! # How the next methods plug in (design notes)
//! * **Error estimates (embedded pairs, adaptive Δt).** [`Method::try_step`] returns a
//!   [`StepReport`] whose [`error`](StepReport::error) is the method's local error estimate in
//!   the weighted norm `maxₑ |errₑ| / (atol + rtol·max(|xₑ|, |x̂ₑ|))` (≤ 1 means "within
//!   tolerance"), `None` for methods without one. An embedded pair (Heun–Euler,
//!   Bogacki–Shampine, Dormand–Prince) writes the higher-order solution into `x` and the
//!   estimate into the report; an error-based Δt policy in the controller then rejects a step
//!   with `error > 1` by restoring the saved state (the controller already keeps it for
//!   non-finite results), counts it in [`Stats::rejected_steps`](super::Stats::rejected_steps),
//!   and proposes `Δt·min(5, max(0.2, 0.9·err^{−1/(p+1)}))` (PI control adds the previous
//!   error's exponent). Landing on frames is unchanged: the landing clamp only shortens the
//!   proposal, and the controller keeps its own unclamped proposal to resume from after the
//!   frame (the same way it keeps the Newton recovery cap today).
//! * **FSAL.** A method may keep state between steps (Bogacki–Shampine reuses its last stage's
//!   v as the next first stage). The controller calls [`Method::reset`] whenever the state was
//!   changed from outside between steps (a collision, births, a new dimension, a rejected step),
//!   so a cached slope is never used for a different state; [`StepContext::velocity`] counts
//!   the evaluations actually made, so the saved evaluation shows in
//!   [`Stats::v_evaluations`](super::Stats::v_evaluations).
//! * **Partitioned and second-order methods** (symplectic Euler, velocity Verlet, Forest–Ruth:
//!   [`SplittingMethod`](super::symplectic::SplittingMethod)) need to know which components
//!   are positions and which velocities: [`System::partition`] describes that layout
//!   ([`Partition`]; particles report `[x, v, …]` blocks) and what a drift and a kick may
//!   reuse, and such a method refuses a system without one by returning
//!   [`StepFailure::Error`] with [`StepError::Unsupported`](crate::error::StepError::Unsupported).
//! * **Stability-based Δt** reads [`Method::stability_function`]; a method without one (a
//!   symplectic method, whose linear stability is not a rational `R(z)` of the tableau) gets
//!   [`StepError::Unsupported`](crate::error::StepError::Unsupported) for `DtPolicy::Stable` and can use every other policy.

use super::explicit::{
    all_finite, butcher_stages, error_vector, shu_osher_stages, update_in_place,
    update_in_place_over_slope, weighted_rms,
};
use super::linear::JacobianWork;
pub use super::newton::StepFailure;
use super::{Stats, StepParams, System};
use crate::analysis::StabilityFunction;
use crate::scheme::{ButcherTableau, Scheme};

/// What a successful attempt reports.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepReport {
    /// The local error estimate in the weighted norm (≤ 1: within tolerance), for methods that
    /// have one (embedded pairs); `None` otherwise.
    pub error: Option<f64>,
}

/// Where the positions and velocities of a second-order system sit in its state: the state is
/// `n / block` blocks of `block` floats, each with positions at `position..position + width`
/// and velocities at `velocity..velocity + width` (other entries, e.g. a temperature, are first
/// order).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Partition {
    /// Floats per block.
    pub block: usize,
    /// Offset of the positions in a block.
    pub position: usize,
    /// Offset of the velocities in a block.
    pub velocity: usize,
    /// Number of position (and velocity) components per block.
    pub width: usize,
    /// True when the positions' rate is exactly the velocity entries (`dx/dt = v` in the
    /// system's own time): a drift then reads `v` from the state and costs no evaluation.
    /// False when `dx/dt` is some other function of the velocities alone (particles in a
    /// normalised time have `dx/ds = τ v`): a drift then takes `dx/dt` from an evaluation of
    /// [`System::velocity`] at the current velocities.
    pub rate_is_velocity: bool,
    /// True when the acceleration (or any non-position rate) depends on the velocities or on
    /// the other non-position entries (drag, damping, a temperature): a kick then evaluates
    /// after every change of those, and no acceleration is reused from one step to the next.
    /// False for forces of the positions and time alone (springs, gravity): a last kick that
    /// follows the last drift is reused as the next step's first (first same as last).
    pub acceleration_reads_velocity: bool,
}

impl Partition {
    /// A mechanical system `dx/dt = v`, `dv/dt = a(x, t)` (a force of the positions alone):
    /// the state is `[x (width), v (width)]`, one block.
    ///
    /// ```
    /// # use stepwise::integrate::Partition;
    /// let p = Partition::mechanical(3);
    /// assert_eq!((p.block, p.position, p.velocity), (6, 0, 3));
    /// assert!(p.rate_is_velocity && !p.acceleration_reads_velocity);
    /// ```
    pub fn mechanical(width: usize) -> Self {
        Self {
            block: 2 * width,
            position: 0,
            velocity: width,
            width,
            rate_is_velocity: true,
            acceleration_reads_velocity: false,
        }
    }
}

/// What a method may use during an attempt: the step parameters, the counters, and the shared
/// Jacobian storage (sized for the system before the attempt when the method
/// [`is_implicit`](Method::is_implicit)).
#[derive(Debug)]
pub struct StepContext<'a> {
    /// The step parameters.
    pub params: &'a StepParams,
    /// The counters: a method counts its own Newton iterations, Jacobians and linear solves;
    /// [`velocity`](Self::velocity) counts evaluations.
    pub stats: &'a mut Stats,
    pub(super) jac: &'a mut JacobianWork,
    /// The tolerances of an error-based Δt ([`DtPolicy::Adaptive`](super::DtPolicy::Adaptive)):
    /// when set, a method with an error estimate reports it in [`StepReport::error`] as the
    /// weighted RMS norm with these tolerances. `None`: no estimate is wanted (and none is
    /// computed).
    pub tolerance: Option<super::frames::Tolerance>,
}

impl StepContext<'_> {
    /// `out = v(t, x)`, counted in [`Stats::v_evaluations`]. Returns whether `out` is finite.
    pub fn velocity(&mut self, sys: &dyn System, t: f64, x: &[f64], out: &mut [f64]) -> bool {
        sys.velocity(t, x, out);
        self.stats.v_evaluations += 1;
        all_finite(out)
    }
}

/// One step of a time-stepping method (see the module docs). Implementations hold their own
/// scratch space; the state is borrowed per call.
pub trait Method: std::fmt::Debug + Send + Sync {
    /// A short id for messages (`rk4`, `heun-euler`).
    fn id(&self) -> &str;
    /// A boxed copy (a [`Stepper`](super::Stepper) is `Clone`; particles copy it per chunk).
    fn clone_box(&self) -> Box<dyn Method>;
    /// True when the method solves implicit equations: the controller then sizes the Jacobian
    /// storage in [`StepContext`] for the system before each attempt.
    fn is_implicit(&self) -> bool {
        false
    }
    /// The linear stability function `R(z)`, when the method has one: the stability-based Δt.
    fn stability_function(&self) -> Option<&StabilityFunction> {
        None
    }
    /// The catalogue scheme this method steps, if any.
    fn scheme(&self) -> Option<&Scheme> {
        None
    }
    /// Size the scratch space for dimension `n` (called when the dimension changes, before the
    /// first attempt at it).
    fn resize(&mut self, n: usize);
    /// Forget anything carried from the previous step (FSAL slopes): the state was changed
    /// from outside. The default does nothing.
    fn reset(&mut self) {}
    /// The order q of the method's local error estimate (`‖x_{n+1} − x̂_{n+1}‖ = O(Δt^{q+1})`,
    /// `q = min(p, p̂)` for an embedded pair), or `None` when it has no estimate: the
    /// error-based Δt needs one. The default is `None`.
    fn error_order(&self) -> Option<u32> {
        None
    }
    /// The controller rejected the step just attempted (its error was too large) and put back
    /// the state the attempt started from: a method with FSAL data may keep the first slope of
    /// that state. The default forgets everything ([`reset`](Self::reset)).
    fn reject_step(&mut self) {
        self.reset();
    }
    /// Attempt one step of size `dt` from `(t, x)`. On `Ok`, `x` is the new state (finite);
    /// on `Err`, `x` must be exactly the state it was called with.
    fn try_step(
        &mut self,
        sys: &dyn System,
        ctx: &mut StepContext<'_>,
        t: f64,
        x: &mut [f64],
        dt: f64,
    ) -> Result<StepReport, StepFailure>;
}

impl Clone for Box<dyn Method> {
    fn clone(&self) -> Self {
        self.clone_box()
    }
}

/// The method that steps `scheme`: Shu–Osher form when it has one, else explicit,
/// diagonally implicit or fully implicit by its tableau.
pub fn method_for(scheme: &Scheme) -> Box<dyn Method> {
    let tab = scheme.tableau();
    if scheme.shu_osher().is_some() {
        Box::new(ShuOsherRk::new(scheme))
    } else if tab.is_explicit() {
        Box::new(ExplicitRk::new(scheme))
    } else if tab.is_diagonally_implicit() {
        Box::new(super::implicit::DiagonallyImplicitRk::new(scheme))
    } else {
        Box::new(super::implicit::FullyImplicitRk::new(scheme))
    }
}

pub use super::implicit::{DiagonallyImplicitRk, FullyImplicitRk};

/// `x ← x + Δt Σ bᵢ Kᵢ` in place, saving the old state in `save`; false if not finite (then
/// `x` is restored).
pub(super) fn butcher_update(
    tab: &ButcherTableau,
    k: &[Vec<f64>],
    x: &mut [f64],
    save: &mut [f64],
    dt: f64,
) -> bool {
    let terms = tab
        .b()
        .iter()
        .zip(k)
        .filter(|(bi, _)| **bi != 0.0)
        .map(|(&bi, ki)| (dt * bi, ki.as_slice()));
    if update_in_place(x, 1.0, save, terms) {
        true
    } else {
        x.copy_from_slice(&save[..x.len()]);
        false
    }
}

/// [`butcher_update`] when the slopes are not needed after the step (no error estimate, no
/// first-same-as-last): the old state is saved over the first slope with a nonzero weight
/// instead of into `save` (one array written less per step; the same bits). False if not
/// finite (then `x` is restored from that slope's buffer).
pub(super) fn butcher_update_over_slopes(
    tab: &ButcherTableau,
    k: &mut [Vec<f64>],
    x: &mut [f64],
    save: &mut [f64],
    dt: f64,
) -> bool {
    let b = tab.b();
    let Some(j) = b.iter().position(|&bi| bi != 0.0) else {
        return butcher_update(tab, k, x, save, dt);
    };
    let (head, tail) = k.split_at_mut(j + 1);
    let rest = b[j + 1..]
        .iter()
        .zip(tail.iter())
        .filter(|(bi, _)| **bi != 0.0)
        .map(|(&bi, ki)| (dt * bi, ki.as_slice()));
    if update_in_place_over_slope(x, 1.0, (dt * b[j], &mut head[j]), rest) {
        true
    } else {
        x.copy_from_slice(&head[j][..x.len()]);
        false
    }
}

/// The embedded pair of a tableau as the stepping needs it: `d = b − b̂` (exactly, then
/// rounded, when the tableau is exact) and the estimate's order `min(p, p̂)` from the order
/// conditions.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct ErrorWeights {
    pub d: Vec<f64>,
    pub order: u32,
}

impl ErrorWeights {
    pub fn of(tab: &ButcherTableau) -> Option<Self> {
        let b_hat = tab.b_hat()?;
        let d = match tab.exact().and_then(|e| Some((e, e.b_hat.as_ref()?))) {
            Some((e, bh)) => e.b.iter().zip(bh).map(|(b, h)| (b - h).to_f64()).collect(),
            None => tab.b().iter().zip(b_hat).map(|(b, h)| b - h).collect(),
        };
        let p = crate::analysis::order_report(tab).order;
        let p_hat = crate::analysis::order_report(&tab.embedded()?).order;
        Some(Self {
            d,
            order: p.min(p_hat),
        })
    }
}

/// What an FSAL method knows of `v` at the current state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Fsal {
    /// Nothing: evaluate the first stage.
    Unknown,
    /// `k[0]` is `v` at the current state (a rejected attempt started there).
    First,
    /// `k[s−1]` is `v` at the current state (the last accepted step ended there).
    Last,
}

/// An explicit Runge–Kutta tableau, stage by stage. A pair ([`ButcherTableau::b_hat`])
/// reports its error estimate when the controller asks for one; a first-same-as-last pair
/// ([`ButcherTableau::is_fsal`]) reuses its last slope as the next step's first, and its new
/// state is the last stage's state exactly, so that slope is `v(x_{n+1}, t_n + Δt)` bit for bit.
#[derive(Debug, Clone)]
pub struct ExplicitRk {
    scheme: Scheme,
    r: StabilityFunction,
    k: Vec<Vec<f64>>,
    y: Vec<f64>,
    save: Vec<f64>,
    err: Vec<f64>,
    weights: Option<ErrorWeights>,
    fsal: bool,
    known: Fsal,
    /// The time at which the known slope was evaluated.
    known_t: f64,
    /// The start time of the last accepted attempt.
    attempt_t: f64,
}

/// Bit-for-bit equality of two states.
pub(super) fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(p, q)| p.to_bits() == q.to_bits())
}

impl ExplicitRk {
    /// The method for an explicit `scheme` (its Butcher tableau).
    pub fn new(scheme: &Scheme) -> Self {
        Self {
            r: StabilityFunction::from_tableau(scheme.tableau()),
            weights: ErrorWeights::of(scheme.tableau()),
            fsal: scheme.tableau().is_fsal(),
            scheme: scheme.clone(),
            k: Vec::new(),
            y: Vec::new(),
            save: Vec::new(),
            err: Vec::new(),
            known: Fsal::Unknown,
            known_t: f64::NAN,
            attempt_t: f64::NAN,
        }
    }
}

impl Method for ExplicitRk {
    tableau_method_accessors!();
    fn resize(&mut self, n: usize) {
        self.k = vec![vec![0.0; n]; self.scheme.stages()];
        self.y = vec![0.0; n];
        self.save = vec![0.0; n];
        self.err = vec![0.0; n];
        self.known = Fsal::Unknown;
    }
    fn reset(&mut self) {
        self.known = Fsal::Unknown;
    }
    fn error_order(&self) -> Option<u32> {
        self.weights.as_ref().map(|w| w.order)
    }
    fn reject_step(&mut self) {
        // k[0] is v at the state the attempt started from, which the controller put back
        self.known = if self.fsal {
            Fsal::First
        } else {
            Fsal::Unknown
        };
        self.known_t = self.attempt_t;
    }
    fn try_step(
        &mut self,
        sys: &dyn System,
        ctx: &mut StepContext<'_>,
        t: f64,
        x: &mut [f64],
        dt: f64,
    ) -> Result<StepReport, StepFailure> {
        let tab = self.scheme.tableau();
        let s = tab.stages();
        // the remembered slope counts only for exactly the state and time it was taken at (a
        // caller may change x between steps without telling)
        let known = match std::mem::replace(&mut self.known, Fsal::Unknown) {
            _ if !self.fsal || t.to_bits() != self.known_t.to_bits() => Fsal::Unknown,
            Fsal::Last if same_bits(x, &self.y) => Fsal::Last,
            Fsal::First if same_bits(x, &self.save) => Fsal::First,
            _ => Fsal::Unknown,
        };
        if known == Fsal::Last {
            self.k.swap(0, s - 1);
        }
        let first_known = known != Fsal::Unknown;
        butcher_stages(
            sys,
            tab,
            t,
            x,
            dt,
            &mut self.k,
            &mut self.y,
            ctx.stats,
            first_known,
        );
        if self.fsal {
            // x_{n+1} is the last stage's state (its row of A is b)
            self.save.copy_from_slice(x);
            x.copy_from_slice(&self.y);
            if !all_finite(x) {
                x.copy_from_slice(&self.save);
                return Err(StepFailure::NonFinite);
            }
        } else if self.weights.is_some() && ctx.tolerance.is_some() {
            // the error estimate needs the slopes and the old state after the update
            if !butcher_update(tab, &self.k, x, &mut self.save, dt) {
                return Err(StepFailure::NonFinite);
            }
        } else if !butcher_update_over_slopes(tab, &mut self.k, x, &mut self.save, dt) {
            return Err(StepFailure::NonFinite);
        }
        let error = match (&self.weights, ctx.tolerance) {
            (Some(w), Some(tol)) => {
                error_vector(dt, &w.d, &self.k, &mut self.err);
                Some(weighted_rms(&self.err, &self.save, x, tol.rtol, tol.atol))
            }
            _ => None,
        };
        if self.fsal {
            self.known = Fsal::Last;
            // the last stage was evaluated at t + c_s Δt = t + Δt
            self.known_t = t + tab.c()[s - 1] * dt;
            self.attempt_t = t;
        }
        Ok(StepReport { error })
    }
}

/// A scheme in Shu–Osher form (TVD-RK3), run in that form.
#[derive(Debug, Clone)]
pub struct ShuOsherRk {
    scheme: Scheme,
    r: StabilityFunction,
    f: Vec<Vec<f64>>,
    ys: Vec<Vec<f64>>,
    y: Vec<f64>,
}

impl ShuOsherRk {
    /// The method for `scheme`'s Shu–Osher form (panics if it has none; see [`method_for`]).
    pub fn new(scheme: &Scheme) -> Self {
        assert!(
            scheme.shu_osher().is_some(),
            "ShuOsherRk needs a Shu–Osher form"
        );
        Self {
            r: StabilityFunction::from_tableau(scheme.tableau()),
            scheme: scheme.clone(),
            f: Vec::new(),
            ys: Vec::new(),
            y: Vec::new(),
        }
    }
}

impl Method for ShuOsherRk {
    tableau_method_accessors!();
    fn resize(&mut self, n: usize) {
        let s = self.scheme.stages();
        self.f = vec![vec![0.0; n]; s];
        self.ys = vec![vec![0.0; n]; s.saturating_sub(1)];
        self.y = vec![0.0; n];
    }
    fn try_step(
        &mut self,
        sys: &dyn System,
        ctx: &mut StepContext<'_>,
        t: f64,
        x: &mut [f64],
        dt: f64,
    ) -> Result<StepReport, StepFailure> {
        let form = self.scheme.shu_osher().expect("checked in new");
        let c = self.scheme.tableau().c();
        shu_osher_stages(sys, form, c, t, x, dt, &mut self.f, &mut self.ys, ctx.stats);
        // x ← α_s0 x + Σ_{j≥1} α_sj y_j + Δt Σ β_sj v(y_j)
        let s = form.stages();
        let (alpha, beta) = (&form.alpha()[s - 1], &form.beta()[s - 1]);
        let ys = &self.ys;
        let terms = (1..s)
            .filter(|&j| alpha[j] != 0.0)
            .map(|j| (alpha[j], ys[j - 1].as_slice()))
            .chain(
                (0..s)
                    .filter(|&j| beta[j] != 0.0)
                    .map(|j| (dt * beta[j], self.f[j].as_slice())),
            );
        if !update_in_place(x, alpha[0], &mut self.y, terms) {
            x.copy_from_slice(&self.y);
            return Err(StepFailure::NonFinite);
        }
        Ok(StepReport::default())
    }
}
