//! How to advance a real system `dx/dt = v(x, t)`: the [`System`] trait, the [`Stepper`] built
//! from any [`Scheme`](crate::scheme::Scheme), its [`StepParams`] and [`Stats`] counters, and the
//! lecture's frame-landing time stepping ([`frames`]).
//!
//! * Explicit tableaux run stage by stage from the Butcher tableau; schemes defined in Shu–Osher
//!   form (TVD-RK3) run in that form, as the lecture writes them.
//! * Diagonally implicit tableaux (Backward Euler, trapezoid, implicit midpoint, SDIRK2, any DIRK)
//!   solve each stage `Y = base + h v(Y)` by Newton's method, damped by Deuflhard's natural
//!   monotonicity test, and the controller halves Δt when Newton fails (then grows it back by at
//!   most 2× per step). [`ImplicitSolve::Linearised`] is the lecture's semi-implicit variant
//!   (one linearised step per stage). Fully implicit tableaux (Gauss–Legendre, Radau IIA) solve
//!   all stages at once by the same Newton on the `s·n` coupled unknowns (dense systems only).
//! * Every method implements the open [`Method`] trait ([`method`]); the [`Stepper`]'s one
//!   controller ([`frames`]) owns time: Δt policy, frame landing, retries, the step budget.
//! * Second-order motion (`x' = v, v' = a`, declared by [`System::partition`]) can also be
//!   stepped by splitting methods — symplectic Euler, velocity Verlet, Forest–Ruth
//!   ([`symplectic`]).
//! * Linear solves are dense LU (nalgebra) or per-block LU for systems whose Jacobian is
//!   block-diagonal ([`System::jacobian_block_size`]), which never forms an N × N matrix.
//!
//! ```
//! use stepwise::integrate::{Stepper, StepParams};
//! use stepwise::study::problems::Problem;
//! let p: Problem = "decay".parse().unwrap();
//! let mut stepper = Stepper::new(&stepwise::scheme::rk4(), StepParams::default()).unwrap();
//! let (mut t, mut x) = (0.0, p.initial_state());
//! for _ in 0..10 {
//!     stepper.step(&p, &mut t, &mut x, 0.1).unwrap();
//! }
//! assert!((x[0] - (-1.0f64).exp()).abs() < 1e-6);
//! assert_eq!(stepper.stats().v_evaluations, 40); // RK4 × 10 steps
//! ```
//!
//! # References
//! R. Bridson, CS533D "Particle Systems" (Newton's method for B.E., time stepping algorithm).

/// The four [`Method`](method::Method) accessors every tableau-backed method has alike, from
/// its `scheme: Scheme` and `r: StabilityFunction` fields (one definition instead of four copies).
macro_rules! tableau_method_accessors {
    () => {
        fn id(&self) -> &str {
            self.scheme.id()
        }
        fn clone_box(&self) -> Box<dyn Method> {
            Box::new(self.clone())
        }
        fn stability_function(&self) -> Option<&StabilityFunction> {
            Some(&self.r)
        }
        fn scheme(&self) -> Option<&Scheme> {
            Some(&self.scheme)
        }
    };
}

pub mod block;
mod explicit;
pub mod frames;
mod implicit;
pub mod linear;
pub mod method;
mod newton;
mod stepper;
pub mod symplectic;

pub use frames::{DtPolicy, Frame, FrameSteps, Frames, StepHook, Tolerance, landing_dt};
pub use method::{
    DiagonallyImplicitRk, ExplicitRk, FullyImplicitRk, Method, Partition, ShuOsherRk, StepContext,
    StepFailure, StepReport, method_for,
};
pub(crate) use stepper::ComplexLinear;
pub use stepper::{Stepper, measured_amplification};
pub use symplectic::{SplittingMethod, method_by_spec};

use crate::error::StepError;
use serde::Serialize;

/// A first-order system `dx/dt = v(x, t)` with state `x ∈ ℝⁿ`.
///
/// Implementors write v into a caller-provided buffer, so stepping allocates nothing per
/// evaluation. The dimension may change between steps (particles are born and die), never during
/// one.
pub trait System {
    /// Number of unknowns n.
    fn dim(&self) -> usize;

    /// Write `v(x, t)` into `out` (both of length [`dim`](Self::dim)).
    fn velocity(&self, t: f64, x: &[f64], out: &mut [f64]);

    /// Write the Jacobian `∂v/∂x` at `(x, t)` into `jac` (n × n, column-major, zeroed by the
    /// caller) and return `true`; the default returns `false`, meaning "use finite differences".
    fn jacobian(&self, _t: f64, _x: &[f64], _jac: &mut nalgebra::DMatrix<f64>) -> bool {
        false
    }

    /// `Some(b)` when `∂v/∂x` is block-diagonal with `n / b` blocks of size `b × b` along the
    /// diagonal (component `i` of v depends only on the components of x in the same block):
    /// many independent particles. Implicit steps then store and solve only the blocks (O(n b)
    /// memory), and finite differences need only `b` evaluations of v. Default `None` (dense).
    fn jacobian_block_size(&self) -> Option<usize> {
        None
    }

    /// With [`jacobian_block_size`](Self::jacobian_block_size) `= Some(b)`: write the diagonal
    /// blocks into `blocks` (`n / b` blocks one after another, each `b × b` column-major, zeroed by
    /// the caller) and return `true`. The default returns `false`: finite differences.
    fn block_jacobian(&self, _t: f64, _x: &[f64], _blocks: &mut [f64]) -> bool {
        false
    }

    /// Where positions and velocities sit, for a second-order system `x' = v, v' = a`
    /// (partitioned methods such as symplectic Euler or velocity Verlet need it). Default
    /// `None`: a plain first-order system.
    fn partition(&self) -> Option<Partition> {
        None
    }

    /// The block kernel of a system of independent particles evaluated a block of
    /// particles at a time ([`block::Particles`] hands it out), which the block-wise explicit
    /// stepper [`block::BlockRk`] needs. Default `None`.
    fn blocks(&self) -> Option<&dyn block::BlockStep> {
        None
    }
}

/// How an implicit stage equation `Y = base + h v(Y)` is solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ImplicitSolve {
    /// Newton's method to convergence (the lecture's "Newton's Method: B.E."), with the line
    /// search when [`StepParams::line_search`] is on and Δt halving on failure.
    Newton,
    /// The lecture's semi-implicit step: one linearised solve
    /// `(I − h ∂v/∂x(base)) ΔY = h v(base)`, `Y = base + ΔY`, no convergence test. For Backward
    /// Euler this is exactly `x_{n+1} = x_n + Δt (v(x_n) + ∂v/∂x (x_{n+1} − x_n))`.
    Linearised,
}

/// Parameters of a step (rapier's `IntegrationParameters`): a plain `Copy` struct with defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepParams {
    /// Relative tolerance of Newton: it stops when every component of the correction satisfies
    /// `|ΔYₑ| ≤ newton_tol · max(|baseₑ|, |Yₑ|) + newton_atol`. Unitless, default `1e-10`.
    pub newton_tol: f64,
    /// Absolute part of Newton's tolerance (state units), default `f64::MIN_POSITIVE`
    /// (≈ 2.2·10⁻³⁰⁸): a state that decays into the subnormal range converges instead of
    /// failing, and anything larger is solved to `newton_tol` relative accuracy.
    pub newton_atol: f64,
    /// Newton iterations allowed per stage before the step counts as failed. Default 50.
    pub max_newton_iters: u32,
    /// Damp Newton (the lecture's "include line-search for more robustness"): choose
    /// `0 < λ ≤ 1` (halving from 1) by Deuflhard's natural monotonicity test, which never
    /// refuses a full step that makes the (simplified) Newton correction shrink. Default `true`.
    pub line_search: bool,
    /// Backtracks (reductions of λ, by Deuflhard's prediction, at least halving) allowed per
    /// Newton iteration before the step counts as failed and the controller halves Δt instead.
    /// Default 3: a step that needs heavier damping is cheaper to retry at half the size.
    pub max_backtracks: u32,
    /// How deep the controller may halve Δt after failed steps (the lecture's remedy): `k`
    /// allows steps down to `Δt / 2^k`. Δt then grows back by at most 2× per accepted step.
    /// Default 16 (Δt/65 536: Van der Pol's jumps at μ = 1000 need Δt ≈ 10⁻⁴ from Δt = 1).
    pub max_halvings: u32,
    /// The most steps one run may take (projected before every step from the current Δt and
    /// the time left, for every Δt policy). Default 10⁸.
    pub max_steps: u64,
    /// The most work one run may do, in evaluations of v plus evaluations of the Jacobian
    /// ([`Stats::work`]), projected before every step from the steps still needed and the work
    /// per step so far (for every Δt policy). Default 10⁷: about a second or two on a small
    /// system, whatever the step costs (a stability-based Δt evaluates a Jacobian every step,
    /// so the step cap alone would allow minutes).
    pub max_work: u64,
    /// Fudge factor in (0, 1] scaling the stability-based Δt. Default 0.9.
    pub fudge: f64,
    /// Newton to convergence, or the semi-implicit single linearised solve. Default Newton.
    pub implicit: ImplicitSolve,
}

impl Default for StepParams {
    fn default() -> Self {
        Self {
            newton_tol: 1e-10,
            newton_atol: f64::MIN_POSITIVE,
            max_newton_iters: 50,
            line_search: true,
            max_backtracks: 3,
            max_halvings: 16,
            max_steps: 100_000_000,
            max_work: 10_000_000,
            fudge: crate::analysis::DEFAULT_FUDGE,
            implicit: ImplicitSolve::Newton,
        }
    }
}

impl StepParams {
    /// Set [`newton_tol`](Self::newton_tol).
    pub fn with_newton_tol(mut self, tol: f64) -> Self {
        self.newton_tol = tol;
        self
    }
    /// Set [`newton_atol`](Self::newton_atol).
    pub fn with_newton_atol(mut self, atol: f64) -> Self {
        self.newton_atol = atol;
        self
    }
    /// Set [`max_steps`](Self::max_steps).
    pub fn with_max_steps(mut self, n: u64) -> Self {
        self.max_steps = n;
        self
    }
    /// Set [`max_work`](Self::max_work).
    pub fn with_max_work(mut self, n: u64) -> Self {
        self.max_work = n;
        self
    }
    /// Set [`max_newton_iters`](Self::max_newton_iters).
    pub fn with_max_newton_iters(mut self, n: u32) -> Self {
        self.max_newton_iters = n;
        self
    }
    /// Turn the line search on or off.
    pub fn with_line_search(mut self, on: bool) -> Self {
        self.line_search = on;
        self
    }
    /// Set [`max_backtracks`](Self::max_backtracks).
    pub fn with_max_backtracks(mut self, n: u32) -> Self {
        self.max_backtracks = n;
        self
    }
    /// Set [`max_halvings`](Self::max_halvings) (0: never retry).
    pub fn with_max_halvings(mut self, n: u32) -> Self {
        self.max_halvings = n;
        self
    }
    /// Set the [`fudge`](Self::fudge) factor.
    pub fn with_fudge(mut self, fudge: f64) -> Self {
        self.fudge = fudge;
        self
    }
    /// Choose how implicit stages are solved.
    pub fn with_implicit(mut self, how: ImplicitSolve) -> Self {
        self.implicit = how;
        self
    }

    /// Check every field's range.
    pub fn validate(&self) -> Result<(), StepError> {
        let bad = |name, value, expected| {
            Err(StepError::BadParameter {
                name,
                value,
                expected,
            })
        };
        if !(self.newton_tol > 0.0 && self.newton_tol.is_finite()) {
            return bad("newton_tol", self.newton_tol, "positive and finite");
        }
        if !(self.newton_atol > 0.0 && self.newton_atol.is_finite()) {
            return bad("newton_atol", self.newton_atol, "positive and finite");
        }
        if self.max_steps == 0 {
            return bad("max_steps", 0.0, "at least 1");
        }
        if self.max_work == 0 {
            return bad("max_work", 0.0, "at least 1");
        }
        if self.max_newton_iters == 0 {
            return bad("max_newton_iters", 0.0, "at least 1");
        }
        if !(self.fudge > 0.0 && self.fudge <= 1.0) {
            return bad("fudge", self.fudge, "in (0, 1]");
        }
        if self.max_halvings > 60 {
            return bad("max_halvings", self.max_halvings as f64, "at most 60");
        }
        Ok(())
    }
}

/// Counters readable after a run (argmin's counts, russell's `Stats`). Tests assert on them.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct Stats {
    /// Accepted steps (a step that was halved counts once per accepted substep).
    pub steps: u64,
    /// Evaluations of v (including those inside finite-difference Jacobians).
    pub v_evaluations: u64,
    /// Jacobian evaluations (analytic or finite-difference).
    pub jacobian_evaluations: u64,
    /// Linear solves `(I − h J) Δ = r`.
    pub linear_solves: u64,
    /// Newton iterations over all implicit stages.
    pub newton_iterations: u64,
    /// Halvings of the damping factor λ of Newton's method.
    pub line_search_backtracks: u64,
    /// Steps rejected (Newton failed; with an error-based Δt also steps whose error was too
    /// large) and retried.
    pub rejected_steps: u64,
    /// Times the controller halved Δt for a retry (equal to `rejected_steps` today: each
    /// rejection halves once). After a halving Δt grows back by at most 2× per accepted step
    /// toward the requested Δt, so one failure costs a few extra steps, not a halving again at
    /// the next full-size attempt.
    pub halvings: u64,
}

impl Stats {
    /// The work done, as the budget [`StepParams::max_work`] counts it: evaluations of v
    /// (finite-difference Jacobians included) plus Jacobian evaluations.
    ///
    /// ```
    /// # use stepwise::integrate::Stats;
    /// let s = Stats { v_evaluations: 40, jacobian_evaluations: 10, ..Stats::default() };
    /// assert_eq!(s.work(), 50);
    /// ```
    pub fn work(&self) -> u64 {
        self.v_evaluations + self.jacobian_evaluations
    }

    /// The counts since `earlier` (field by field `self − earlier`).
    pub fn minus(&self, earlier: &Stats) -> Stats {
        Stats {
            steps: self.steps - earlier.steps,
            v_evaluations: self.v_evaluations - earlier.v_evaluations,
            jacobian_evaluations: self.jacobian_evaluations - earlier.jacobian_evaluations,
            linear_solves: self.linear_solves - earlier.linear_solves,
            newton_iterations: self.newton_iterations - earlier.newton_iterations,
            line_search_backtracks: self.line_search_backtracks - earlier.line_search_backtracks,
            rejected_steps: self.rejected_steps - earlier.rejected_steps,
            halvings: self.halvings - earlier.halvings,
        }
    }

    /// Add `other`'s counts field by field.
    pub fn add(&mut self, other: &Stats) {
        self.steps += other.steps;
        self.v_evaluations += other.v_evaluations;
        self.jacobian_evaluations += other.jacobian_evaluations;
        self.linear_solves += other.linear_solves;
        self.newton_iterations += other.newton_iterations;
        self.line_search_backtracks += other.line_search_backtracks;
        self.rejected_steps += other.rejected_steps;
        self.halvings += other.halvings;
    }
}
