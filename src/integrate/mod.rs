//! How to advance a real system `dx/dt = v(x, t)`: the [`System`] trait, the [`Stepper`] built
//! from any [`Scheme`](crate::scheme::Scheme), its [`StepParams`] and [`Stats`] counters, and the
//! lecture's frame-landing time stepping ([`frames`]).
//!
//! * Explicit tableaux run stage by stage from the Butcher tableau; schemes defined in Shu–Osher
//!   form (TVD-RK3) run in that form, as the lecture writes them.
//! * Diagonally implicit tableaux (Backward Euler, trapezoid, implicit midpoint, SDIRK2, any DIRK)
//!   solve each stage `Y = base + h v(Y)` by Newton's method with the lecture's line search, and
//!   halve Δt when Newton fails. [`ImplicitSolve::Linearised`] is the lecture's semi-implicit
//!   variant (one linearised step per stage). Fully implicit tableaux (Gauss–Legendre) solve
//!   all stages at once by Newton on the `s·n` coupled unknowns (dense systems only).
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

mod explicit;
pub mod frames;
mod implicit;
pub mod linear;
mod stepper;

pub use frames::{DtPolicy, Frame, Frames, landing_dt};
pub use stepper::{Stepper, measured_amplification};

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
    /// Newton stops when the stage residual `‖base + h v(Y) − Y‖∞` is at most
    /// `newton_tol · (‖base‖∞ + |h| ‖v(Y)‖∞ + ‖Y‖∞)`, relative to the size of its own terms.
    /// Unitless, default `1e-10`.
    pub newton_tol: f64,
    /// Newton iterations allowed per stage before the step counts as failed. Default 50.
    pub max_newton_iters: u32,
    /// Choose `0 < α ≤ 1` (halving from 1) that reduces the residual norm, as the lecture's
    /// "include line-search for more robustness". Default `true`.
    pub line_search: bool,
    /// Backtracks (halvings of α) allowed per Newton iteration before the step counts as
    /// failed (and Δt is halved). Default 30 (α ≥ 2⁻³⁰ ≈ 10⁻⁹).
    pub max_backtracks: u32,
    /// How often a failed step may be retried with Δt halved (the lecture's remedy), nested:
    /// `k` allows substeps down to `Δt / 2^k`. Default 10.
    pub max_halvings: u32,
    /// Fudge factor in (0, 1] scaling the stability-based Δt. Default 0.9.
    pub fudge: f64,
    /// Newton to convergence, or the semi-implicit single linearised solve. Default Newton.
    pub implicit: ImplicitSolve,
}

impl Default for StepParams {
    fn default() -> Self {
        Self {
            newton_tol: 1e-10,
            max_newton_iters: 50,
            line_search: true,
            max_backtracks: 30,
            max_halvings: 10,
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
    /// Halvings of the line-search α.
    pub line_search_backtracks: u64,
    /// Steps (or substeps) rejected because Newton failed.
    pub rejected_steps: u64,
    /// Times Δt was halved for a retry (equal to `rejected_steps`: each rejection halves once).
    pub halvings: u64,
}
