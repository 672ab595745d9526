//! Diagonally implicit stages by Newton's method with the lecture's line search.
//!
//! Stage i of a DIRK tableau is `Y_i = base_i + h v(Y_i, t_n + c_i Δt)` with
//! `base_i = x_n + Δt Σ_{j<i} a_ij K_j` and `h = Δt a_ii`; for Backward Euler `base = x_n` and
//! `h = Δt`, and Newton is exactly the lecture's "Newton's Method: B.E.":
//! start from `Y⁰ = base`, solve `(I − h ∂v/∂x(Y^k)) ΔY = base + h v(Y^k) − Y^k`, update
//! `Y^{k+1} = Y^k + α ΔY` with `0 < α ≤ 1` halved until `‖base + h v(Y^{k+1}) − Y^{k+1}‖`
//! decreases (the line search), and stop when that residual is small. `K_i = v(Y_i)` is the last
//! evaluation of the residual, so a converged stage costs no extra v.

use super::linear::JacobianWork;
use super::{ImplicitSolve, Stats, StepParams, System};
use crate::scheme::ButcherTableau;

/// Why an attempted step failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Failure {
    /// v is not finite at the start of the step: halving cannot help.
    NonFinite,
    /// Newton (or the linear solve) failed: retry with a smaller Δt.
    Newton,
}

/// Scratch vectors for the Newton iterations, sized once per dimension.
#[derive(Debug, Clone, Default)]
pub(super) struct NewtonWork {
    pub base: Vec<f64>,
    pub v: Vec<f64>,
    pub res: Vec<f64>,
    pub dx: Vec<f64>,
    pub trial: Vec<f64>,
    pub v_trial: Vec<f64>,
    pub res_trial: Vec<f64>,
}

impl NewtonWork {
    pub fn resize(&mut self, n: usize) {
        for b in [
            &mut self.base,
            &mut self.v,
            &mut self.res,
            &mut self.dx,
            &mut self.trial,
            &mut self.v_trial,
            &mut self.res_trial,
        ] {
            b.clear();
            b.resize(n, 0.0);
        }
    }
}

fn norm2(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn norm_inf(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// `res = base + h v − y`.
fn residual(res: &mut [f64], base: &[f64], h: f64, v: &[f64], y: &[f64]) {
    for (((r, b), v), y) in res.iter_mut().zip(base).zip(v).zip(y) {
        *r = b + h * v - y;
    }
}

/// One DIRK step from `(t, x)`: slopes into `k`, stage states in `y`, the new state into `out`.
#[allow(clippy::too_many_arguments)]
pub(super) fn dirk_step<S: System + ?Sized>(
    sys: &S,
    tab: &ButcherTableau,
    params: &StepParams,
    t: f64,
    x: &[f64],
    dt: f64,
    k: &mut [Vec<f64>],
    y: &mut [f64],
    out: &mut [f64],
    w: &mut NewtonWork,
    jac: &mut JacobianWork,
    stats: &mut Stats,
) -> Result<(), Failure> {
    let (a, b, c) = (tab.a(), tab.b(), tab.c());
    for i in 0..tab.stages() {
        let (done, rest) = k.split_at_mut(i);
        let row = &a[i][..i];
        let ti = t + c[i] * dt;
        let base_is_x = row.iter().all(|&aij| aij == 0.0);
        if base_is_x {
            w.base.copy_from_slice(x);
        } else {
            super::explicit::lincomb(
                &mut w.base,
                std::iter::once((1.0, x)).chain(
                    row.iter()
                        .zip(done.iter())
                        .filter(|(aij, _)| **aij != 0.0)
                        .map(|(&aij, kj)| (dt * aij, kj.as_slice())),
                ),
            );
        }
        let h = dt * a[i][i];
        let ki = &mut rest[0];
        // Y⁰ = base (for Backward Euler, the lecture's x⁰ = x_n)
        y.copy_from_slice(&w.base);
        sys.velocity(ti, y, ki);
        stats.v_evaluations += 1;
        if !super::explicit::all_finite(ki) {
            return Err(if base_is_x {
                Failure::NonFinite
            } else {
                Failure::Newton
            });
        }
        if h == 0.0 {
            continue; // an explicit stage (the trapezoid's first): K_i = v(base)
        }
        solve_stage(sys, params, ti, h, y, ki, w, jac, stats)?;
    }
    super::explicit::lincomb(
        out,
        std::iter::once((1.0, x)).chain(
            b.iter()
                .zip(k.iter())
                .filter(|(bi, _)| **bi != 0.0)
                .map(|(&bi, ki)| (dt * bi, ki.as_slice())),
        ),
    );
    Ok(())
}

/// Newton on `Y = base + h v(Y)` from `y = base` with `v = v(y)` already evaluated; on success
/// `y` is the stage state and `v` its slope.
#[allow(clippy::too_many_arguments)]
fn solve_stage<S: System + ?Sized>(
    sys: &S,
    params: &StepParams,
    t: f64,
    h: f64,
    y: &mut [f64],
    v: &mut Vec<f64>,
    w: &mut NewtonWork,
    jac: &mut JacobianWork,
    stats: &mut Stats,
) -> Result<(), Failure> {
    residual(&mut w.res, &w.base, h, v, y);
    let mut rnorm = norm2(&w.res);
    let linearised = params.implicit == ImplicitSolve::Linearised;
    for iter in 0..=params.max_newton_iters {
        if !linearised && norm_inf(&w.res) <= params.newton_tol * norm_inf(y).max(1.0) {
            return Ok(());
        }
        if iter == params.max_newton_iters {
            return Err(Failure::Newton);
        }
        stats.newton_iterations += 1;
        // (I − h ∂v/∂x(Y^k)) ΔY = base + h v(Y^k) − Y^k
        if jac.evaluate(sys, t, y, v, stats).is_err() || !jac.factor(h) {
            return Err(Failure::Newton);
        }
        w.dx.copy_from_slice(&w.res);
        if !jac.solve(&mut w.dx, stats) {
            return Err(Failure::Newton);
        }
        let mut alpha = 1.0;
        let mut backtracks = 0;
        loop {
            for ((tr, yv), d) in w.trial.iter_mut().zip(y.iter()).zip(&w.dx) {
                *tr = yv + alpha * d;
            }
            sys.velocity(t, &w.trial, &mut w.v_trial);
            stats.v_evaluations += 1;
            residual(&mut w.res_trial, &w.base, h, &w.v_trial, &w.trial);
            let tnorm = norm2(&w.res_trial);
            let finite = tnorm.is_finite();
            if linearised || !params.line_search {
                if !finite {
                    return Err(Failure::Newton);
                }
                break;
            }
            if finite && tnorm < rnorm {
                break;
            }
            if backtracks >= params.max_backtracks {
                return Err(Failure::Newton);
            }
            backtracks += 1;
            stats.line_search_backtracks += 1;
            alpha *= 0.5;
        }
        y.copy_from_slice(&w.trial);
        std::mem::swap(v, &mut w.v_trial);
        std::mem::swap(&mut w.res, &mut w.res_trial);
        rnorm = norm2(&w.res);
        if linearised {
            return Ok(());
        }
    }
    Err(Failure::Newton)
}
