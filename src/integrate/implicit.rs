//! Implicit Runge–Kutta methods: diagonally implicit tableaux stage by stage, fully implicit
//! ones on all stages at once, both solved by the one [`newton`](super::newton) iteration.
//!
//! Stage i of a DIRK tableau is `Y_i = base_i + h v(Y_i, t_n + c_i Δt)` with
//! `base_i = x_n + Δt Σ_{j<i} a_ij K_j` and `h = Δt a_ii`; for Backward Euler `base = x_n` and
//! `h = Δt`, and Newton is exactly the lecture's "Newton's Method: B.E.": start from
//! `Y⁰ = base`, solve `(I − h ∂v/∂x(Y^k)) ΔY = base + h v(Y^k) − Y^k`, update `Y^{k+1} = Y^k + λ ΔY`.
//! `K_i = (Y_i − base_i)/h` rather than `v(Y_i)`: the same at convergence, but it does not
//! amplify the Newton error by the stiffness (Hairer & Wanner II, §IV.8), so a stiffly accurate
//! method returns exactly `x_{n+1} = Y_s`.
//!
//! A fully implicit tableau (Gauss–Legendre, Radau IIA, Lobatto IIIC) solves
//! `Y_i = x_n + Δt Σ_j a_ij v(Y_j)` for all `s·n` unknowns with the Newton matrix
//! `I − Δt A ⊗ J(Y_j)` (dense, `(s·n)²`). The slopes are recovered the same way,
//! `Δt K = A⁻¹ (Y − 𝟙 x_n)`, and a stiffly accurate tableau (last row of A equal to b) returns
//! its last stage.

use super::explicit::{error_vector, weighted_rms};
use super::linear::JacobianWork;
use super::method::{
    ErrorWeights, Fsal, Method, StepContext, StepReport, butcher_update, same_bits,
};
use super::newton::{self, NewtonWork, StageEquations, StepFailure};
use super::{Stats, System};
use crate::analysis::StabilityFunction;
use crate::error::StepError;
use crate::scheme::Scheme;
use nalgebra::{DMatrix, Dyn, LU};

/// Newton's tolerance under an error-based Δt, as a fraction of the step's tolerances.
const NEWTON_KAPPA: f64 = 0.01;

/// One DIRK stage `Y = base + h v(Y, t)` for the Newton loop.
struct DirkStage<'a> {
    sys: &'a dyn System,
    jac: &'a mut JacobianWork,
    base: &'a [f64],
    t: f64,
    h: f64,
}

impl StageEquations for DirkStage<'_> {
    fn velocities(&mut self, z: &[f64], v: &mut [f64], stats: &mut Stats) -> bool {
        self.sys.velocity(self.t, z, v);
        stats.v_evaluations += 1;
        super::explicit::all_finite(v)
    }
    fn residual(&self, z: &[f64], v: &[f64], f: &mut [f64]) {
        for (((r, b), v), y) in f.iter_mut().zip(self.base).zip(v).zip(z) {
            *r = b + self.h * v - y;
        }
    }
    fn factor(&mut self, z: &[f64], v: &[f64], stats: &mut Stats) -> Result<bool, StepError> {
        self.jac.evaluate(self.sys, self.t, z, v, stats)?;
        Ok(self.jac.factor(self.h))
    }
    fn solve(&mut self, r: &mut [f64], stats: &mut Stats) -> bool {
        self.jac.solve(r, stats)
    }
    fn reference(&self, e: usize) -> f64 {
        self.base[e].abs()
    }
}

/// A diagonally implicit (lower-triangular) tableau, one Newton solve per implicit stage.
#[derive(Debug, Clone)]
pub struct DiagonallyImplicitRk {
    scheme: Scheme,
    r: StabilityFunction,
    k: Vec<Vec<f64>>,
    y: Vec<f64>,
    base: Vec<f64>,
    v: Vec<f64>,
    save: Vec<f64>,
    err: Vec<f64>,
    work: NewtonWork,
    stiffly_accurate: bool,
    weights: Option<ErrorWeights>,
    /// Explicit first stage `v(x_n, t_n)`, stiffly accurate, `c_s = 1`: the last slope is the
    /// next step's first (used under an error-based Δt).
    fsal: bool,
    known: Fsal,
    known_t: f64,
    attempt_t: f64,
    last: Vec<f64>,
}

impl DiagonallyImplicitRk {
    /// The method for a diagonally implicit `scheme`.
    pub fn new(scheme: &Scheme) -> Self {
        Self {
            r: StabilityFunction::from_tableau(scheme.tableau()),
            scheme: scheme.clone(),
            k: Vec::new(),
            y: Vec::new(),
            base: Vec::new(),
            v: Vec::new(),
            save: Vec::new(),
            err: Vec::new(),
            work: NewtonWork::default(),
            weights: ErrorWeights::of(scheme.tableau()),
            fsal: {
                let tab = scheme.tableau();
                let s = tab.stages();
                s >= 2
                    && tab.a()[0].iter().all(|&v| v == 0.0)
                    && tab.c()[0] == 0.0
                    && tab.c()[s - 1].to_bits() == 1f64.to_bits()
                    && tab.a()[s - 1] == tab.b()
                    && tab.a()[s - 1][s - 1] != 0.0
            },
            known: Fsal::Unknown,
            known_t: f64::NAN,
            attempt_t: f64::NAN,
            last: Vec::new(),
            stiffly_accurate: {
                let tab = scheme.tableau();
                let s = tab.stages();
                tab.a()[s - 1] == tab.b() && tab.a()[s - 1][s - 1] != 0.0
            },
        }
    }
}

impl Method for DiagonallyImplicitRk {
    tableau_method_accessors!();
    fn is_implicit(&self) -> bool {
        true
    }
    fn resize(&mut self, n: usize) {
        self.k = vec![vec![0.0; n]; self.scheme.stages()];
        for b in [
            &mut self.y,
            &mut self.base,
            &mut self.v,
            &mut self.save,
            &mut self.err,
            &mut self.last,
        ] {
            b.clear();
            b.resize(n, 0.0);
        }
        self.work.resize(n);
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
        let (a, c) = (tab.a(), tab.c());
        // Under an error-based Δt, Newton need only be well below the step's error tolerance
        // (κ = 1/100 of it; Hairer–Wanner II §IV.8), not at the fixed default of 1e-10.
        let params = match ctx.tolerance {
            Some(tol) => ctx
                .params
                .with_newton_tol(ctx.params.newton_tol.max(NEWTON_KAPPA * tol.rtol))
                .with_newton_atol(ctx.params.newton_atol.max(NEWTON_KAPPA * tol.atol)),
            None => *ctx.params,
        };
        let adaptive = ctx.tolerance.is_some();
        let s = tab.stages();
        // FSAL (under an error-based Δt): the last slope, for exactly this state and time
        let known = std::mem::replace(&mut self.known, Fsal::Unknown);
        let known = match known {
            _ if !(self.fsal && adaptive) || t.to_bits() != self.known_t.to_bits() => Fsal::Unknown,
            Fsal::Last if same_bits(x, &self.last) => Fsal::Last,
            Fsal::First if same_bits(x, &self.save) => Fsal::First,
            _ => Fsal::Unknown,
        };
        if known == Fsal::Last {
            self.k.swap(0, s - 1);
        }
        let first_known = known != Fsal::Unknown;
        for i in 0..tab.stages() {
            let (done, rest) = self.k.split_at_mut(i);
            let row = &a[i][..i];
            let ti = t + c[i] * dt;
            let base_is_x = row.iter().all(|&aij| aij == 0.0);
            if base_is_x {
                self.base.copy_from_slice(x);
            } else {
                super::explicit::lincomb(
                    &mut self.base,
                    std::iter::once((1.0, &*x)).chain(
                        row.iter()
                            .zip(done.iter())
                            .filter(|(aij, _)| **aij != 0.0)
                            .map(|(&aij, kj)| (dt * aij, kj.as_slice())),
                    ),
                );
            }
            let h = dt * a[i][i];
            let ki = &mut rest[0];
            if i == 0 && first_known {
                continue; // K_1 = v(x_n, t_n), kept from the step before (FSAL)
            }
            // Y⁰ = base (for Backward Euler, the lecture's x⁰ = x_n); under an error-based
            // Δt, the previous stage's slope carried on, Y⁰ = base + h K_{i−1}, a better start
            // that saves Newton iterations
            self.y.copy_from_slice(&self.base);
            if adaptive && i > 0 && a[i][i] != 0.0 {
                let h = dt * a[i][i];
                for (y, kp) in self.y.iter_mut().zip(&done[i - 1]) {
                    *y += h * kp;
                }
            }
            if !ctx.velocity(sys, ti, &self.y, ki) {
                return Err(if base_is_x {
                    StepFailure::NonFinite
                } else {
                    StepFailure::Retry
                });
            }
            if h == 0.0 {
                continue; // an explicit stage (the trapezoid's first): K_i = v(base)
            }
            self.v.copy_from_slice(ki);
            let mut eq = DirkStage {
                sys,
                jac: &mut *ctx.jac,
                base: &self.base,
                t: ti,
                h,
            };
            newton::solve(
                &mut eq,
                &mut self.y,
                &mut self.v,
                &mut self.work,
                &params,
                ctx.stats,
            )?;
            for ((k, yv), b) in ki.iter_mut().zip(&self.y).zip(&self.base) {
                *k = (yv - b) / h;
            }
        }
        if self.stiffly_accurate {
            // x_{n+1} = Y_s exactly (the trapezoid, SDIRK2, Backward Euler): no cancellation
            // between a huge explicit stage and its implicit correction
            self.save.copy_from_slice(x);
            x.copy_from_slice(&self.y);
        } else if !butcher_update(tab, &self.k, x, &mut self.save, dt) {
            return Err(StepFailure::Retry);
        }
        let error = match (&self.weights, ctx.tolerance) {
            (Some(w), Some(tol)) => {
                // The plain estimate Δt Σ (bᵢ − b̂ᵢ) Kᵢ, unfiltered: Shampine's filter
                // (I − Δt d J)⁻¹ cost a linear solve per step and, on stiff Van der Pol, took
                // as many steps and a larger global error (tests/it/adaptive.rs).
                error_vector(dt, &w.d, &self.k, &mut self.err);
                Some(weighted_rms(&self.err, &self.save, x, tol.rtol, tol.atol))
            }
            _ => None,
        };
        if self.fsal && adaptive {
            // K_s = (Y_s − base_s)/h is the slope at x_{n+1} = Y_s, t_n + Δt (Hairer–Wanner
            // §IV.8: better than v(Y_s), which amplifies the Newton error by the stiffness)
            self.known = Fsal::Last;
            self.known_t = t + c[s - 1] * dt;
            self.attempt_t = t;
            self.last.copy_from_slice(x);
        }
        Ok(StepReport { error })
    }
    fn error_order(&self) -> Option<u32> {
        self.weights.as_ref().map(|w| w.order)
    }
    fn reset(&mut self) {
        self.known = Fsal::Unknown;
    }
    fn reject_step(&mut self) {
        // k[0] is v at the state the attempt started from (saved in `save`)
        self.known = if self.fsal {
            Fsal::First
        } else {
            Fsal::Unknown
        };
        self.known_t = self.attempt_t;
    }
}

/// The coupled stages `Y_i = x + Δt Σ_j a_ij v(Y_j)` for the Newton loop.
struct CoupledStages<'a> {
    sys: &'a dyn System,
    jac: &'a mut JacobianWork,
    a: &'a [Vec<f64>],
    c: &'a [f64],
    x: &'a [f64],
    t: f64,
    dt: f64,
    big: &'a mut DMatrix<f64>,
    lu: &'a mut Option<LU<f64, Dyn, Dyn>>,
}

impl StageEquations for CoupledStages<'_> {
    fn velocities(&mut self, z: &[f64], v: &mut [f64], stats: &mut Stats) -> bool {
        let n = self.x.len();
        for (i, (zi, vi)) in z.chunks_exact(n).zip(v.chunks_exact_mut(n)).enumerate() {
            self.sys.velocity(self.t + self.c[i] * self.dt, zi, vi);
            stats.v_evaluations += 1;
        }
        super::explicit::all_finite(v)
    }
    fn residual(&self, z: &[f64], v: &[f64], f: &mut [f64]) {
        let n = self.x.len();
        for (i, fi) in f.chunks_exact_mut(n).enumerate() {
            for e in 0..n {
                let mut acc = self.x[e] - z[i * n + e];
                for (j, aij) in self.a[i].iter().enumerate() {
                    if *aij != 0.0 {
                        acc += self.dt * aij * v[j * n + e];
                    }
                }
                fi[e] = acc;
            }
        }
    }
    fn factor(&mut self, z: &[f64], v: &[f64], stats: &mut Stats) -> Result<bool, StepError> {
        let n = self.x.len();
        let s = self.a.len();
        for j in 0..s {
            let (zj, vj) = (&z[j * n..(j + 1) * n], &v[j * n..(j + 1) * n]);
            self.jac
                .evaluate(self.sys, self.t + self.c[j] * self.dt, zj, vj, stats)?;
            let jm = self.jac.dense();
            for i in 0..s {
                let f = self.dt * self.a[i][j];
                for col in 0..n {
                    for row in 0..n {
                        let id = if i == j && row == col { 1.0 } else { 0.0 };
                        self.big[(i * n + row, j * n + col)] = id - f * jm[(row, col)];
                    }
                }
            }
        }
        if self.big.iter().any(|v| !v.is_finite()) {
            *self.lu = None;
            return Ok(false);
        }
        let lu = self.big.clone().lu();
        let ok = lu.is_invertible();
        *self.lu = Some(lu);
        Ok(ok)
    }
    fn solve(&mut self, r: &mut [f64], stats: &mut Stats) -> bool {
        stats.linear_solves += 1;
        let Some(lu) = self.lu.as_ref() else {
            return false;
        };
        let m = r.len();
        let mut view = nalgebra::DVectorViewMut::from_slice(r, m);
        lu.solve_mut(&mut view) && r.iter().all(|v| v.is_finite())
    }
    fn reference(&self, e: usize) -> f64 {
        self.x[e % self.x.len()].abs()
    }
}

/// A fully implicit tableau (A with entries above the diagonal): Newton on all `s·n` stage
/// unknowns at once with a dense `(s·n)²` matrix. Refuses systems that declare a block-diagonal
/// Jacobian ([`StepError::Unsupported`]): for many particles use a diagonally implicit scheme.
#[derive(Debug, Clone)]
pub struct FullyImplicitRk {
    scheme: Scheme,
    r: StabilityFunction,
    /// `A⁻¹` (row-major), when A is invertible: slopes from stages without amplifying errors.
    a_inv: Option<Vec<Vec<f64>>>,
    stiffly_accurate: bool,
    z: Vec<f64>,
    v: Vec<f64>,
    k: Vec<Vec<f64>>,
    save: Vec<f64>,
    big: DMatrix<f64>,
    lu: Option<LU<f64, Dyn, Dyn>>,
    work: NewtonWork,
}

impl FullyImplicitRk {
    /// The method for a fully implicit `scheme`.
    pub fn new(scheme: &Scheme) -> Self {
        let tab = scheme.tableau();
        let s = tab.stages();
        let a = DMatrix::from_fn(s, s, |i, j| tab.a()[i][j]);
        let a_inv = a
            .try_inverse()
            .filter(|m| m.iter().all(|v| v.is_finite()))
            .map(|m| {
                (0..s)
                    .map(|i| (0..s).map(|j| m[(i, j)]).collect())
                    .collect()
            });
        let stiffly_accurate = tab.a()[s - 1] == tab.b();
        Self {
            r: StabilityFunction::from_tableau(tab),
            scheme: scheme.clone(),
            a_inv,
            stiffly_accurate,
            z: Vec::new(),
            v: Vec::new(),
            k: Vec::new(),
            save: Vec::new(),
            big: DMatrix::zeros(0, 0),
            lu: None,
            work: NewtonWork::default(),
        }
    }
}

impl Method for FullyImplicitRk {
    tableau_method_accessors!();
    fn is_implicit(&self) -> bool {
        true
    }
    fn resize(&mut self, n: usize) {
        let s = self.scheme.stages();
        self.z = vec![0.0; s * n];
        self.v = vec![0.0; s * n];
        self.k = vec![vec![0.0; n]; s];
        self.save = vec![0.0; n];
        self.big = DMatrix::zeros(s * n, s * n);
        self.lu = None;
        self.work.resize(s * n);
    }
    fn try_step(
        &mut self,
        sys: &dyn System,
        ctx: &mut StepContext<'_>,
        t: f64,
        x: &mut [f64],
        dt: f64,
    ) -> Result<StepReport, StepFailure> {
        if sys.jacobian_block_size().is_some() {
            return Err(StepFailure::Error(StepError::Unsupported {
                scheme: self.scheme.id().to_string(),
                reason: "a fully implicit tableau couples its stages into one dense (s·n)² Newton \
                         matrix, and this system declares a block-diagonal Jacobian; use a \
                         diagonally implicit scheme (backward-euler, sdirk2, …)"
                    .to_string(),
            }));
        }
        let tab = self.scheme.tableau();
        let (s, n) = (tab.stages(), x.len());
        // Z⁰: every stage starts at x_n
        for zi in self.z.chunks_exact_mut(n) {
            zi.copy_from_slice(x);
        }
        let mut eq = CoupledStages {
            sys,
            jac: &mut *ctx.jac,
            a: tab.a(),
            c: tab.c(),
            x,
            t,
            dt,
            big: &mut self.big,
            lu: &mut self.lu,
        };
        if !eq.velocities(&self.z, &mut self.v, ctx.stats) {
            return Err(StepFailure::NonFinite);
        }
        newton::solve(
            &mut eq,
            &mut self.z,
            &mut self.v,
            &mut self.work,
            ctx.params,
            ctx.stats,
        )?;
        if self.stiffly_accurate {
            self.save.copy_from_slice(x);
            x.copy_from_slice(&self.z[(s - 1) * n..]);
            if !super::explicit::all_finite(x) {
                x.copy_from_slice(&self.save);
                return Err(StepFailure::Retry);
            }
            return Ok(StepReport::default());
        }
        match &self.a_inv {
            // Δt K_i = Σ_j (A⁻¹)_ij (Y_j − x)
            Some(ai) => {
                for (i, ki) in self.k.iter_mut().enumerate() {
                    for e in 0..n {
                        let mut acc = 0.0;
                        for (j, aij) in ai[i].iter().enumerate() {
                            acc += aij * (self.z[j * n + e] - x[e]);
                        }
                        ki[e] = acc / dt;
                    }
                }
            }
            // a singular A (no stage recovery): the slopes at the converged stages
            None => {
                for (i, ki) in self.k.iter_mut().enumerate() {
                    let zi = &self.z[i * n..(i + 1) * n];
                    if !ctx.velocity(sys, t + tab.c()[i] * dt, zi, ki) {
                        return Err(StepFailure::Retry);
                    }
                }
            }
        }
        if !butcher_update(tab, &self.k, x, &mut self.save, dt) {
            return Err(StepFailure::Retry);
        }
        Ok(StepReport::default())
    }
}
