//! The one Newton iteration of every implicit stage solve: diagonally implicit stages one at a
//! time and the coupled stages of fully implicit tableaux, both as `F(Z) = base + h A V(Z) − Z = 0`.
//!
//! * **Weighted norm.** Every component has its own weight
//!   `wₑ = rtol·max(|baseₑ|, |Zₑ|, 10⁻⁶‖base‖∞) + atol`
//!   ([`StepParams::newton_tol`], [`StepParams::newton_atol`]); the iteration has converged when
//!   the Newton correction satisfies `maxₑ |ΔZₑ| / wₑ ≤ 1`. A small component (Robertson's
//!   y₂ ≈ 10⁻⁵ beside y₁ ≈ 1) is solved to the same relative accuracy as a large one, and a state
//!   that decays into the subnormal range converges on the absolute part instead of failing.
//! * **Damping** ([`StepParams::line_search`]): Deuflhard's natural monotonicity test. After a
//!   trial `Z + λΔ` the *simplified* correction `Δ̄ = M⁻¹ F(Z + λΔ)` (same factorisation, no new
//!   Jacobian) is computed, and the trial is taken when `‖Δ̄‖_w ≤ (1 − λ/4) ‖Δ‖_w`; otherwise λ is
//!   halved. The test is affine invariant (scaling an equation by the stiffness does not change
//!   it), so a stiff component cannot dominate the merit function the way it dominates
//!   `‖F‖₂`, and a full step that plain Newton would take is never refused because the residual
//!   grew on the way to convergence. When λ = 1 was taken and `‖Δ̄‖_w ≤ 1`, `Z + Δ̄` is the
//!   converged value: the check costs one linear solve and saves a Jacobian.
//!   Two more rules of NLEQ-ERR make failing cheap and damping short:
//!   - *Shrinking corrections.* Every iteration first tries λ = 1; but a Newton correction
//!     larger than the previous iteration's (`‖Δₖ₊₁‖_w > ‖Δₖ‖_w`) means the iteration is
//!     not contracting at this Δt (the Jacobian changes faster than the iterate moves: Van der
//!     Pol at a fold, where the root of the step lies across the jump). The solve then gives up
//!     at once and the controller halves Δt, instead of backtracking towards λ → 0 iteration
//!     after iteration (Van der Pol μ = 1000, Backward Euler, Δt = 0.1 to t = 10: 7 032 →
//!     4 177 v-evaluations; plain Newton takes 10 722).
//!   - *A-priori damping.* When λ = 1 is refused, the first backtrack goes to Deuflhard's
//!     prediction from the previous iteration, `λ = ‖Δₖ‖ ‖Δ̄ₖ₊₁‖ λₖ / (‖Δ̄ₖ₊₁ − Δₖ₊₁‖ ‖Δₖ₊₁‖)`,
//!     when it is smaller than the a-posteriori one: `dx/dt = −atan x` at Δt = 100 converges in
//!     12 v-evaluations instead of 24.
//! * Without damping it is plain Newton (`Z ← Z + Δ`) with the same convergence test; the
//!   semi-implicit variant ([`ImplicitSolve::Linearised`]) takes exactly one correction.
//!
//! **Where the damping costs more than plain Newton.** The damped iteration refuses Newton
//! paths that wander (corrections growing and shrinking for a dozen iterations) and lets the
//! controller halve Δt instead; plain Newton follows them, and sometimes they converge. In
//! every such case we found, they converge to a root the solution does not pass through, or
//! the scheme is far outside its regime either way (tests in `tests/it/integrate.rs`):
//! - Backward Euler on Van der Pol μ = 1000 at Δt = 1: plain Newton converges on every step,
//!   to the repelling middle branch (a spurious period-2 orbit x ≈ ±0.7057 of the Backward
//!   Euler map); damped, the run halves at the folds and follows the relaxation oscillation.
//!   (Measured over 3000 frames with `stability-plot simulate`: 1.35M v-evaluations against
//!   57k, for the oscillation instead of the spurious orbit.)
//! - TR-BDF2 on the same problem at Δt = 0.1: plain Newton jumps to x ≈ −6, three times
//!   outside the limit cycle; damped, the run keeps oscillating within |x| < 3, at more
//!   v-evaluations.
//! - The trapezoid rule on Robertson at Δt = 100 (R(−∞) = −1: the stiff mode is not damped):
//!   both runs leave the physical states (y₁ < 0 by t = 10⁴), the damped one at more than 5×
//!   the work. Backward Euler at the same Δt stays physical and costs no more damped.
//!
//! On the cases the damping exists for (`dx/dt = −atan x` at Δt = 100, Robertson in ten
//! Backward Euler steps within a budget of 20 iterations) it is what makes the step succeed,
//! and on Van der Pol at Δt = 0.1 it costs no more than plain Newton (under 5,000
//! v-evaluations over 100 frames) while plain Newton lands on the middle branch there too.
//!
//! # References
//! P. Deuflhard, *Newton Methods for Nonlinear Problems* (Springer 2004), §3.3 (NLEQ-ERR);
//! E. Hairer, G. Wanner, *Solving ODEs II*, §IV.8 (stopping criteria, stage recovery).

use super::{ImplicitSolve, Stats, StepParams};
use crate::error::StepError;

/// Why an attempted step failed.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum StepFailure {
    /// Report and stop; the controller does not retry (a malformed system, a bad argument).
    Error(StepError),
    /// v is not finite at the start of the step: a smaller Δt cannot help.
    NonFinite,
    /// The step did not succeed at this Δt (Newton failed, the result was not finite):
    /// the controller halves Δt and retries.
    Retry,
}

impl From<StepError> for StepFailure {
    fn from(e: StepError) -> Self {
        StepFailure::Error(e)
    }
}

/// A nonlinear system `F(Z) = 0` of stage equations, as the Newton loop sees it.
pub(super) trait StageEquations {
    /// `V = v(Z)` (counting evaluations); false when not finite.
    fn velocities(&mut self, z: &[f64], v: &mut [f64], stats: &mut Stats) -> bool;
    /// `F = base + h A V − Z`.
    fn residual(&self, z: &[f64], v: &[f64], f: &mut [f64]);
    /// Jacobian(s) at `(Z, V)` and the factorisation of `M = I − h A ⊗ J`; Ok(false) if singular.
    fn factor(&mut self, z: &[f64], v: &[f64], stats: &mut Stats) -> Result<bool, StepError>;
    /// `r ← M⁻¹ r` with the last factorisation; false when it failed.
    fn solve(&mut self, r: &mut [f64], stats: &mut Stats) -> bool;
    /// The reference size of component `e` (`|baseₑ|`) for its weight.
    fn reference(&self, e: usize) -> f64;
}

/// Scratch of one Newton solve, sized once per dimension.
#[derive(Debug, Clone, Default)]
pub(super) struct NewtonWork {
    f: Vec<f64>,
    dz: Vec<f64>,
    bar: Vec<f64>,
    trial: Vec<f64>,
    v_trial: Vec<f64>,
    w: Vec<f64>,
}

impl NewtonWork {
    pub fn resize(&mut self, len: usize) {
        for b in [
            &mut self.f,
            &mut self.dz,
            &mut self.bar,
            &mut self.trial,
            &mut self.v_trial,
            &mut self.w,
        ] {
            b.clear();
            b.resize(len, 0.0);
        }
    }
}

/// Components smaller than this fraction of the largest are solved to that absolute level
/// (`newton_tol · FLOOR · ‖base‖∞`), so an exactly zero component of a large state does not
/// demand a correction below round-off of the Jacobian.
const FLOOR: f64 = 1e-6;

/// `maxₑ |dₑ| / wₑ` (NaN propagates as +∞).
fn weighted(d: &[f64], w: &[f64]) -> f64 {
    d.iter().zip(w).fold(0.0f64, |m, (d, w)| {
        let r = d.abs() / w;
        if r.is_nan() { f64::INFINITY } else { m.max(r) }
    })
}

/// `maxₑ |aₑ − c·bₑ| / wₑ` (NaN propagates as +∞).
fn weighted_difference(a: &[f64], b: &[f64], c: f64, w: &[f64]) -> f64 {
    a.iter().zip(b).zip(w).fold(0.0f64, |m, ((a, b), w)| {
        let r = (a - c * b).abs() / w;
        if r.is_nan() { f64::INFINITY } else { m.max(r) }
    })
}

/// Solve the stage equations from `z` (the predictor) with `v = v(z)` already evaluated. On
/// success `z` holds the solution and `v` the velocities at the last iterate evaluated (callers
/// recover slopes from `z`, not `v`, see Hairer–Wanner §IV.8).
pub(super) fn solve<E: StageEquations>(
    eq: &mut E,
    z: &mut [f64],
    v: &mut [f64],
    w: &mut NewtonWork,
    params: &StepParams,
    stats: &mut Stats,
) -> Result<(), StepFailure> {
    let linearised = params.implicit == ImplicitSolve::Linearised;
    let damped = params.line_search && !linearised;
    eq.residual(z, v, &mut w.f);
    let floor = FLOOR * (0..z.len()).map(|e| eq.reference(e)).fold(0.0, f64::max);
    // the previous damped iteration: its correction's size ‖Δₖ‖ and damping λₖ (its simplified
    // correction Δ̄ₖ₊₁ is still in `w.bar`)
    let mut previous: Option<(f64, f64)> = None;
    for _ in 0..params.max_newton_iters {
        stats.newton_iterations += 1;
        for (e, (wt, zv)) in w.w.iter_mut().zip(z.iter()).enumerate() {
            *wt = params.newton_tol * eq.reference(e).max(zv.abs()).max(floor) + params.newton_atol;
        }
        if !eq.factor(z, v, stats)? {
            return Err(StepFailure::Retry);
        }
        w.dz.copy_from_slice(&w.f);
        if !eq.solve(&mut w.dz, stats) {
            return Err(StepFailure::Retry);
        }
        let size = weighted(&w.dz, &w.w);
        if linearised || size <= 1.0 {
            for (zv, d) in z.iter_mut().zip(&w.dz) {
                *zv += d;
            }
            return Ok(());
        }
        if !size.is_finite() {
            return Err(StepFailure::Retry);
        }
        // Deuflhard's a-priori damping factor for this iteration (+∞: none)
        let mut prior = f64::INFINITY;
        if let (true, Some((size_prev, lambda_prev))) = (damped, previous) {
            // Shrinking corrections: a Newton correction larger than the one before means the
            // Jacobian changed faster than the iterate moved (Van der Pol at a fold, no root
            // within reach): the iteration is diverging at this Δt, and a retry at half the Δt
            // is cheaper than backtracking towards λ → 0 iteration after iteration.
            if size > size_prev {
                return Err(StepFailure::Retry);
            }
            // NLEQ-ERR's prediction from Δ̄ₖ₊₁ (old Jacobian) and Δₖ₊₁ (new one):
            // μ = ‖Δₖ‖ ‖Δ̄ₖ₊₁‖ λₖ / (‖Δ̄ₖ₊₁ − Δₖ₊₁‖ ‖Δₖ₊₁‖). It is used only once λ = 1 has
            // been tried and refused (so a full step is never skipped), as the first backtrack.
            let dev = weighted_difference(&w.bar, &w.dz, 1.0, &w.w);
            let mu = size_prev * weighted(&w.bar, &w.w) * lambda_prev / (dev * size);
            if mu.is_finite() && mu > 0.0 {
                prior = mu;
            }
        }
        let mut lambda = 1.0;
        let mut backtracks = 0u32;
        loop {
            for ((tr, zv), d) in w.trial.iter_mut().zip(z.iter()).zip(&w.dz) {
                *tr = zv + lambda * d;
            }
            let finite = eq.velocities(&w.trial, &mut w.v_trial, stats);
            // the next λ to try: Deuflhard's prediction where it is available, else half
            let mut next = 0.5 * lambda;
            let accept = if !damped {
                if !finite {
                    return Err(StepFailure::Retry);
                }
                true
            } else if finite {
                eq.residual(&w.trial, &w.v_trial, &mut w.bar);
                // The simplified correction Δ̄ = M⁻¹ F(Z + λΔ) and natural monotonicity: a full
                // step only has to shrink the correction; a damped one must shrink it in
                // proportion (Deuflhard's restricted test).
                let bound = if backtracks == 0 {
                    1.0
                } else {
                    1.0 - 0.25 * lambda
                };
                let solved = eq.solve(&mut w.bar, stats);
                let bar = weighted(&w.bar, &w.w);
                if solved && bar.is_finite() {
                    // Deuflhard's a-posteriori estimate of the nonlinearity,
                    // μ = ½‖Δ‖λ² / ‖Δ̄ − (1 − λ)Δ‖, predicts the damping that would pass
                    let dev = weighted_difference(&w.bar, &w.dz, 1.0 - lambda, &w.w);
                    let mu = 0.5 * size * lambda * lambda / dev;
                    if mu.is_finite() && mu > 0.0 {
                        next = next.min(mu).max(0.01 * lambda);
                    }
                }
                if backtracks == 0 && prior < next {
                    next = prior;
                }
                solved && bar < bound * size
            } else {
                false
            };
            if accept {
                break;
            }
            if backtracks >= params.max_backtracks {
                return Err(StepFailure::Retry);
            }
            backtracks += 1;
            stats.line_search_backtracks += 1;
            lambda = next;
        }
        z.copy_from_slice(&w.trial);
        v.copy_from_slice(&w.v_trial);
        if damped && backtracks == 0 && weighted(&w.bar, &w.w) <= 1.0 {
            for (zv, d) in z.iter_mut().zip(&w.bar) {
                *zv += d;
            }
            return Ok(());
        }
        if damped {
            previous = Some((size, lambda));
        }
        eq.residual(z, v, &mut w.f);
    }
    Err(StepFailure::Retry)
}
