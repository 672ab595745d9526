//! Diagonally implicit stages by Newton's method with the lecture's line search.
//!
//! Stage i of a DIRK tableau is `Y_i = base_i + h v(Y_i, t_n + c_i Δt)` with
//! `base_i = x_n + Δt Σ_{j<i} a_ij K_j` and `h = Δt a_ii`; for Backward Euler `base = x_n` and
//! `h = Δt`, and Newton is exactly the lecture's "Newton's Method: B.E.":
//! start from `Y⁰ = base`, solve `(I − h ∂v/∂x(Y^k)) ΔY = base + h v(Y^k) − Y^k`, update
//! `Y^{k+1} = Y^k + α ΔY` with `0 < α ≤ 1` halved until `‖base + h v(Y^{k+1}) − Y^{k+1}‖`
//! decreases (the line search; by at least the fraction `10⁻⁴ α`, Armijo's rule, so a stall at a
//! non-zero local minimum of the residual fails quickly and Δt is halved), and stop when that
//! residual is small. `K_i = v(Y_i)` is the last
//! recovered as `(Y_i − base_i)/h`, so a converged stage costs no extra v and the stiffness does not
//! amplify the Newton residual into the result.

use super::linear::JacobianWork;
use super::{ImplicitSolve, Stats, StepParams, System};
use crate::error::StepError;
use crate::scheme::ButcherTableau;
use nalgebra::DMatrix;

/// Why an attempted step failed.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Failure {
    /// The system itself is malformed (a Jacobian of the wrong shape): report, do not retry.
    Error(StepError),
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

/// Armijo's constant: accept α when the residual norm drops by at least the fraction `ARMIJO α`.
const ARMIJO: f64 = 1e-4;

fn norm2(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn norm_inf(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// The size of the terms of the residual, `‖base‖∞ + |h| ‖v‖∞ + ‖y‖∞`: Newton's tolerance is
/// relative to it, so tiny states (a stiff decay at 10⁻¹⁸) are solved as accurately as large
/// ones, and round-off in `h v` never blocks convergence.
fn residual_scale(base: &[f64], h: f64, v: &[f64], y: &[f64]) -> f64 {
    norm_inf(base) + h.abs() * norm_inf(v) + norm_inf(y)
}

/// `res = base + h v − y`.
fn residual(res: &mut [f64], base: &[f64], h: f64, v: &[f64], y: &[f64]) {
    for (((r, b), v), y) in res.iter_mut().zip(base).zip(v).zip(y) {
        *r = b + h * v - y;
    }
}

/// The stages of a DIRK step from `(t, x)`: slopes into `k`, stage states in `y` (the update
/// `x + Δt Σ b_i K_i` is left to the caller).
#[allow(clippy::too_many_arguments)]
pub(super) fn dirk_stages<S: System + ?Sized>(
    sys: &S,
    tab: &ButcherTableau,
    params: &StepParams,
    t: f64,
    x: &[f64],
    dt: f64,
    k: &mut [Vec<f64>],
    y: &mut [f64],
    w: &mut NewtonWork,
    jac: &mut JacobianWork,
    stats: &mut Stats,
) -> Result<(), Failure> {
    let (a, c) = (tab.a(), tab.c());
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
        // K_i = (Y_i − base_i)/h rather than v(Y_i): the same at convergence, but it does not
        // amplify the Newton residual by the stiffness (Hairer & Wanner II, §IV.8), so a
        // stiffly accurate method returns exactly x_{n+1} = Y_s, and the semi-implicit variant
        // returns its linearised Y.
        for ((k, yv), b) in ki.iter_mut().zip(y.iter()).zip(&w.base) {
            *k = (yv - b) / h;
        }
    }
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
        if !linearised && norm_inf(&w.res) <= params.newton_tol * residual_scale(&w.base, h, v, y) {
            return Ok(());
        }
        if iter == params.max_newton_iters {
            return Err(Failure::Newton);
        }
        stats.newton_iterations += 1;
        // (I − h ∂v/∂x(Y^k)) ΔY = base + h v(Y^k) − Y^k
        jac.evaluate(sys, t, y, v, stats).map_err(Failure::Error)?;
        if !jac.factor(h) {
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
            // "choose 0 < α ≤ 1 that reduces the residual", with Armijo's sufficient decrease so
            // that a stalled iteration (a non-zero local minimum of the residual) fails fast
            if finite && tnorm <= (1.0 - ARMIJO * alpha) * rnorm {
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

/// Scratch for fully implicit tableaux: the `s·n` stacked stages and their Newton matrix.
#[derive(Debug, Clone, Default)]
pub(super) struct CoupledWork {
    z: Vec<f64>,
    v: Vec<f64>,
    res: Vec<f64>,
    dz: Vec<f64>,
    trial: Vec<f64>,
    v_trial: Vec<f64>,
    res_trial: Vec<f64>,
}

impl CoupledWork {
    pub fn resize(&mut self, len: usize) {
        for b in [
            &mut self.z,
            &mut self.v,
            &mut self.res,
            &mut self.dz,
            &mut self.trial,
            &mut self.v_trial,
            &mut self.res_trial,
        ] {
            b.clear();
            b.resize(len, 0.0);
        }
    }
}

/// `F_i = x + Δt Σ_j a_ij V_j − Y_i` for the stacked stages.
fn coupled_residual(res: &mut [f64], x: &[f64], a: &[Vec<f64>], dt: f64, v: &[f64], z: &[f64]) {
    let n = x.len();
    for (i, ri) in res.chunks_exact_mut(n).enumerate() {
        let yi = &z[i * n..(i + 1) * n];
        for e in 0..n {
            let mut acc = x[e] - yi[e];
            for (j, aij) in a[i].iter().enumerate() {
                if *aij != 0.0 {
                    acc += dt * aij * v[j * n + e];
                }
            }
            ri[e] = acc;
        }
    }
}

/// The stages of a fully implicit tableau (A with entries above the diagonal, e.g. Gauss–
/// Legendre): Newton on all `s·n` stage unknowns at once,
/// `(I − Δt A ⊗ J(Y_j)) ΔZ = F(Z)` with the per-stage Jacobians `J(Y_j)` (block `(i, j)` is
/// `δ_ij I − Δt a_ij J(Y_j)`), the same line search and stopping rule as the diagonal stages.
/// Dense only: the Newton matrix has `(s·n)²` entries.
#[allow(clippy::too_many_arguments)]
#[allow(clippy::needless_range_loop)] // stage i addresses slices i·n..(i+1)·n of several buffers
pub(super) fn coupled_stages<S: System + ?Sized>(
    sys: &S,
    tab: &ButcherTableau,
    params: &StepParams,
    t: f64,
    x: &[f64],
    dt: f64,
    k: &mut [Vec<f64>],
    w: &mut CoupledWork,
    jac: &mut JacobianWork,
    stats: &mut Stats,
) -> Result<(), Failure> {
    let (a, c) = (tab.a(), tab.c());
    let (s, n) = (tab.stages(), x.len());
    let m = s * n;
    // Z⁰: every stage starts at x_n
    for i in 0..s {
        w.z[i * n..(i + 1) * n].copy_from_slice(x);
        sys.velocity(t + c[i] * dt, x, &mut w.v[i * n..(i + 1) * n]);
        stats.v_evaluations += 1;
    }
    if !super::explicit::all_finite(&w.v) {
        return Err(Failure::NonFinite);
    }
    let amax = a.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    coupled_residual(&mut w.res, x, a, dt, &w.v, &w.z);
    let mut rnorm = norm2(&w.res);
    let linearised = params.implicit == ImplicitSolve::Linearised;
    let mut big = DMatrix::<f64>::zeros(m, m);
    for iter in 0..=params.max_newton_iters {
        let scale = norm_inf(x) + dt * amax * s as f64 * norm_inf(&w.v) + norm_inf(&w.z);
        if !linearised && norm_inf(&w.res) <= params.newton_tol * scale {
            for (i, ki) in k.iter_mut().enumerate() {
                ki.copy_from_slice(&w.v[i * n..(i + 1) * n]);
            }
            return Ok(());
        }
        if iter == params.max_newton_iters {
            return Err(Failure::Newton);
        }
        stats.newton_iterations += 1;
        big.fill(0.0);
        for j in 0..s {
            let (yj, vj) = (&w.z[j * n..(j + 1) * n], &w.v[j * n..(j + 1) * n]);
            jac.evaluate(sys, t + c[j] * dt, yj, vj, stats)
                .map_err(Failure::Error)?;
            let jm = jac.dense();
            for i in 0..s {
                let f = dt * a[i][j];
                for col in 0..n {
                    for row in 0..n {
                        let id = if i == j && row == col { 1.0 } else { 0.0 };
                        big[(i * n + row, j * n + col)] = id - f * jm[(row, col)];
                    }
                }
            }
        }
        if big.iter().any(|v| !v.is_finite()) {
            return Err(Failure::Newton);
        }
        let lu = big.clone().lu();
        w.dz.copy_from_slice(&w.res);
        stats.linear_solves += 1;
        {
            let mut view = nalgebra::DVectorViewMut::from_slice(&mut w.dz, m);
            if !lu.solve_mut(&mut view) {
                return Err(Failure::Newton);
            }
        }
        let mut alpha = 1.0;
        let mut backtracks = 0;
        loop {
            for ((tr, z), d) in w.trial.iter_mut().zip(&w.z).zip(&w.dz) {
                *tr = z + alpha * d;
            }
            for i in 0..s {
                sys.velocity(
                    t + c[i] * dt,
                    &w.trial[i * n..(i + 1) * n],
                    &mut w.v_trial[i * n..(i + 1) * n],
                );
                stats.v_evaluations += 1;
            }
            coupled_residual(&mut w.res_trial, x, a, dt, &w.v_trial, &w.trial);
            let tnorm = norm2(&w.res_trial);
            let finite = tnorm.is_finite();
            if linearised || !params.line_search {
                if !finite {
                    return Err(Failure::Newton);
                }
                break;
            }
            if finite && tnorm <= (1.0 - ARMIJO * alpha) * rnorm {
                break;
            }
            if backtracks >= params.max_backtracks {
                return Err(Failure::Newton);
            }
            backtracks += 1;
            stats.line_search_backtracks += 1;
            alpha *= 0.5;
        }
        std::mem::swap(&mut w.z, &mut w.trial);
        std::mem::swap(&mut w.v, &mut w.v_trial);
        std::mem::swap(&mut w.res, &mut w.res_trial);
        rnorm = norm2(&w.res);
        if linearised {
            for (i, ki) in k.iter_mut().enumerate() {
                ki.copy_from_slice(&w.v[i * n..(i + 1) * n]);
            }
            return Ok(());
        }
    }
    Err(Failure::Newton)
}
