//! TEMPORARY: a minimal tableau-driven Runge–Kutta loop, used only until the shared `Stepper`
//! lands on the `integrate` branch; then this file is deleted and the world steps through it.
//!
//! Explicit stages are evaluated in order; diagonally implicit stages (`a_ij = 0` for `j > i`)
//! are solved by Newton's method with a block-diagonal Jacobian. Particles do not interact, so
//! ∂v/∂x is block diagonal with one `d × d` block per particle, and perturbing component `c` of
//! every particle at once gives column `c` of every block in one evaluation (d evaluations for
//! the whole Jacobian, instead of n).

use super::ParticleOde;
use crate::integrate::System;
use crate::scheme::Scheme;

/// Why a step failed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum StepFail {
    /// Newton did not converge on stage `stage`.
    Newton { stage: usize },
}

/// Scratch for one scheme; buffers grow to the largest state seen.
#[derive(Debug)]
pub(crate) struct Rk {
    a: Vec<Vec<f64>>,
    b: Vec<f64>,
    c: Vec<f64>,
    k: Vec<Vec<f64>>,
    y: Vec<f64>,
    f: Vec<f64>,
    fp: Vec<f64>,
    yp: Vec<f64>,
    jac: Vec<f64>,
    /// Velocity evaluations so far.
    pub evaluations: u64,
}

const NEWTON_TOL: f64 = 1e-12;
const NEWTON_MAX: usize = 12;

impl Rk {
    /// Scratch for `scheme`; None when the tableau is not diagonally implicit.
    pub fn new(scheme: &Scheme) -> Option<Self> {
        let t = scheme.tableau();
        if !t.is_diagonally_implicit() && !t.is_explicit() {
            return None;
        }
        Some(Rk {
            a: t.a().to_vec(),
            b: t.b().to_vec(),
            c: t.c().to_vec(),
            k: vec![Vec::new(); t.stages()],
            y: Vec::new(),
            f: Vec::new(),
            fp: Vec::new(),
            yp: Vec::new(),
            jac: Vec::new(),
            evaluations: 0,
        })
    }

    /// One step of size `h` from `(t, x)`; `x` is overwritten.
    pub fn step(
        &mut self,
        sys: &ParticleOde<'_>,
        t: f64,
        x: &mut [f64],
        h: f64,
    ) -> Result<(), StepFail> {
        let n = x.len();
        let s = self.b.len();
        for k in &mut self.k {
            k.resize(n, 0.0);
        }
        self.y.resize(n, 0.0);
        for i in 0..s {
            // base = x + h Σ_{j<i} a_ij k_j
            self.y.copy_from_slice(x);
            for j in 0..i {
                let aij = self.a[i][j];
                if aij != 0.0 {
                    for (y, k) in self.y.iter_mut().zip(&self.k[j]) {
                        *y += h * aij * k;
                    }
                }
            }
            let ti = t + self.c[i] * h;
            let gamma = h * self.a[i][i];
            if gamma == 0.0 {
                let mut k = std::mem::take(&mut self.k[i]);
                sys.velocity(ti, &self.y, &mut k);
                self.evaluations += 1;
                self.k[i] = k;
            } else {
                self.solve_stage(sys, ti, gamma, i)?;
            }
        }
        for i in 0..s {
            let bi = self.b[i];
            if bi != 0.0 {
                for (xv, k) in x.iter_mut().zip(&self.k[i]) {
                    *xv += h * bi * k;
                }
            }
        }
        Ok(())
    }

    /// Solve `Y = base + γ v(t, Y)` (base in `self.y`), leaving `k_i = (Y − base)/γ`.
    fn solve_stage(
        &mut self,
        sys: &ParticleOde<'_>,
        t: f64,
        gamma: f64,
        stage: usize,
    ) -> Result<(), StepFail> {
        let n = self.y.len();
        let d = sys.block();
        let base = self.y.clone();
        let mut y = base.clone();
        self.f.resize(n, 0.0);
        self.fp.resize(n, 0.0);
        self.yp.resize(n, 0.0);
        self.jac.resize(n * d, 0.0);
        let mut converged = false;
        for _ in 0..NEWTON_MAX {
            sys.velocity(t, &y, &mut self.f);
            self.evaluations += 1;
            // residual r = Y − base − γ f, kept in fp
            let mut rmax: f64 = 0.0;
            let mut ymax: f64 = 0.0;
            for idx in 0..n {
                let r = y[idx] - base[idx] - gamma * self.f[idx];
                self.fp[idx] = r;
                rmax = rmax.max(r.abs());
                ymax = ymax.max(y[idx].abs());
            }
            if !rmax.is_finite() {
                break;
            }
            if rmax <= NEWTON_TOL * (1.0 + ymax) {
                converged = true;
                break;
            }
            let residual = self.fp.clone();
            // Coloured finite differences: column c of every block at once.
            for c in 0..d {
                self.yp.copy_from_slice(&y);
                for p in 0..n / d {
                    let idx = p * d + c;
                    self.yp[idx] += 1e-7 * (1.0 + y[idx].abs());
                }
                sys.velocity(t, &self.yp, &mut self.fp);
                self.evaluations += 1;
                for p in 0..n / d {
                    let eps = self.yp[p * d + c] - y[p * d + c];
                    for r in 0..d {
                        let dv = (self.fp[p * d + r] - self.f[p * d + r]) / eps;
                        let delta = if r == c { 1.0 } else { 0.0 };
                        self.jac[p * d * d + r * d + c] = delta - gamma * dv;
                    }
                }
            }
            for p in 0..n / d {
                let blk = &mut self.jac[p * d * d..(p + 1) * d * d];
                let mut rhs = residual[p * d..(p + 1) * d].to_vec();
                if !solve_dense(blk, &mut rhs, d) {
                    return Err(StepFail::Newton { stage });
                }
                for r in 0..d {
                    y[p * d + r] -= rhs[r];
                }
            }
        }
        if !converged {
            return Err(StepFail::Newton { stage });
        }
        let k = &mut self.k[stage];
        for idx in 0..n {
            k[idx] = (y[idx] - base[idx]) / gamma;
        }
        Ok(())
    }
}

/// Gaussian elimination with partial pivoting on a row-major `d × d` block; false if singular.
fn solve_dense(m: &mut [f64], rhs: &mut [f64], d: usize) -> bool {
    for col in 0..d {
        let piv = (col..d)
            .max_by(|&i, &j| m[i * d + col].abs().total_cmp(&m[j * d + col].abs()))
            .expect("non-empty");
        if m[piv * d + col].abs() < 1e-300 {
            return false;
        }
        if piv != col {
            for k in 0..d {
                m.swap(piv * d + k, col * d + k);
            }
            rhs.swap(piv, col);
        }
        for row in col + 1..d {
            let f = m[row * d + col] / m[col * d + col];
            if f != 0.0 {
                for k in col..d {
                    m[row * d + k] -= f * m[col * d + k];
                }
                rhs[row] -= f * rhs[col];
            }
        }
    }
    for row in (0..d).rev() {
        let mut s = rhs[row];
        for k in row + 1..d {
            s -= m[row * d + k] * rhs[k];
        }
        rhs[row] = s / m[row * d + row];
    }
    true
}
