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
//! * Without damping it is plain Newton (`Z ← Z + Δ`) with the same convergence test; the
//!   semi-implicit variant ([`ImplicitSolve::Linearised`]) takes exactly one correction.
//! * **Rate test**, damped or not: after a full step the contraction `θ = ‖Δₖ‖/‖Δₖ₋₁‖` is
//!   measured; `θ ≥ 1`, or a rate too slow to converge within the iterations left, gives the
//!   step up at once (the controller halves Δt) instead of spending the whole budget first.
//!   On Van der Pol (μ = 1000, Backward Euler, Δt = 0.1) this and the controller's rule of
//!   holding Δt after a hard step cut the damped run from 7 370 to 3 835 v-evaluations.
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

/// The rate test (Hairer & Wanner II, §IV.8): after a full Newton step the corrections shrink
/// by `theta = ‖Δₖ‖ / ‖Δₖ₋₁‖`. With `theta ≥ 1` the full step did not bring the iterate closer
/// (Newton is outside its region of convergence at this Δt); with `theta < 1` the correction
/// `size` (in units of the tolerance, > 1) needs about `ln(size) / −ln(theta)` more iterations
/// at that rate. Either way past the `left` iterations allowed, the step is given up at once and
/// the controller halves Δt, instead of spending the whole iteration budget first.
fn converges_in_time(theta: f64, size: f64, left: u32) -> bool {
    theta < 1.0 && size.ln() <= -theta.ln() * left as f64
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
    // the previous Newton correction's size, when that iteration took the full step (λ = 1)
    let mut prev_full: Option<f64> = None;
    for iter in 0..params.max_newton_iters {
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
        if let Some(prev) = prev_full
            && !converges_in_time(size / prev, size, params.max_newton_iters - iter)
        {
            return Err(StepFailure::Retry);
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
                    let dev = w
                        .bar
                        .iter()
                        .zip(&w.dz)
                        .zip(&w.w)
                        .fold(0.0f64, |m, ((b, d), wt)| {
                            m.max((b - (1.0 - lambda) * d).abs() / wt)
                        });
                    let mu = 0.5 * size * lambda * lambda / dev;
                    if mu.is_finite() && mu > 0.0 {
                        next = next.min(mu).max(0.01 * lambda);
                    }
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
        prev_full = (backtracks == 0).then_some(size);
        z.copy_from_slice(&w.trial);
        v.copy_from_slice(&w.v_trial);
        if damped && backtracks == 0 && weighted(&w.bar, &w.w) <= 1.0 {
            for (zv, d) in z.iter_mut().zip(&w.bar) {
                *zv += d;
            }
            return Ok(());
        }
        eq.residual(z, v, &mut w.f);
    }
    Err(StepFailure::Retry)
}
