//! The Jacobian `J = ∂v/∂x`, the linear solves `(I − h J) Δ = r` of implicit stages, and a bound
//! on J's spectrum for the stability-based Δt.
//!
//! Two storages:
//! * **dense**: an n × n `DMatrix`, factored by nalgebra's LU with partial pivoting (the
//!   lecture's "if small, use LAPACK");
//! * **block-diagonal** ([`System::jacobian_block_size`]): `n / b` blocks of `b × b`, each
//!   factored by its own partial-pivoting LU. Memory is `O(n b)`, never `O(n²)`, so a
//!   100 000-particle implicit step needs a few megabytes. Finite differences perturb component
//!   `k` of every block at once, so the whole Jacobian costs `b` evaluations of v.
//!
//! The spectrum bound: each (block of the) Jacobian is balanced by a diagonal similarity with
//! powers of two (Parlett–Reinsch, exact in floating point), then every eigenvalue lies in a
//! Gershgorin disc `|λ − J_ii| ≤ Σ_{j≠i} |J_ij|`. Points sampled on the disc boundaries, with any
//! positive real part clipped to 0 (the lecture's assumption that real physics has `Re λ ≤ 0`),
//! are the candidate eigenvalues handed to [`max_stable_dt`](crate::analysis::max_stable_dt);
//! per direction only the largest candidate is kept, so a million discs give at most a few dozen
//! rays.

use super::{Stats, System};
use crate::error::StepError;
use nalgebra::{DMatrix, DVectorViewMut, Dyn, LU};
use num_complex::Complex64;

/// The largest dimension given a dense Jacobian (4096² doubles = 128 MiB, twice with its LU).
pub const MAX_DENSE: usize = 4096;

/// How the Jacobian is stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Structure {
    /// One n × n matrix.
    Dense,
    /// `n / b` diagonal blocks of size `b`.
    Blocks(usize),
}

/// The Jacobian, its factorisation, and finite-difference scratch, sized once per dimension.
#[derive(Debug, Clone)]
pub struct JacobianWork {
    n: usize,
    structure: Structure,
    dense: DMatrix<f64>,
    lu: Option<LU<f64, Dyn, Dyn>>,
    blocks: Vec<f64>,
    block_lu: Vec<f64>,
    pivots: Vec<usize>,
    fd_x: Vec<f64>,
    fd_v: Vec<f64>,
}

impl Default for JacobianWork {
    fn default() -> Self {
        Self {
            n: usize::MAX,
            structure: Structure::Dense,
            dense: DMatrix::zeros(0, 0),
            lu: None,
            blocks: Vec::new(),
            block_lu: Vec::new(),
            pivots: Vec::new(),
            fd_x: Vec::new(),
            fd_v: Vec::new(),
        }
    }
}

impl JacobianWork {
    /// Size the storage for `sys` (allocates only when the dimension or structure changed).
    pub fn prepare<S: System + ?Sized>(&mut self, sys: &S) -> Result<(), StepError> {
        let n = sys.dim();
        let structure = match sys.jacobian_block_size() {
            None => Structure::Dense,
            Some(b) if b > 0 && n.is_multiple_of(b) => Structure::Blocks(b),
            Some(b) => {
                return Err(StepError::JacobianShape {
                    expected: format!("blocks whose size divides n = {n}"),
                    got: format!("block size {b}"),
                });
            }
        };
        if n == self.n && structure == self.structure {
            return Ok(());
        }
        if structure == Structure::Dense && n > MAX_DENSE {
            return Err(StepError::DenseTooLarge {
                n,
                limit: MAX_DENSE,
                gib: (n as f64).powi(2) * 8.0 / (1u64 << 30) as f64,
            });
        }
        self.n = n;
        self.structure = structure;
        self.lu = None;
        match structure {
            Structure::Dense => {
                self.dense = DMatrix::zeros(n, n);
                self.blocks = Vec::new();
                self.block_lu = Vec::new();
                self.pivots = Vec::new();
            }
            Structure::Blocks(b) => {
                self.dense = DMatrix::zeros(0, 0);
                self.blocks = vec![0.0; n * b];
                self.block_lu = vec![0.0; n * b];
                self.pivots = vec![0; n];
            }
        }
        self.fd_x = vec![0.0; n];
        self.fd_v = vec![0.0; n];
        Ok(())
    }

    /// The dense Jacobian last evaluated (empty for block storage).
    pub fn dense(&self) -> &DMatrix<f64> {
        &self.dense
    }

    /// The storage in use.
    pub fn structure(&self) -> Structure {
        self.structure
    }

    /// Evaluate `J(t, x)`: the system's analytic Jacobian, or finite differences around `v0 =
    /// v(t, x)` (which the caller has already computed).
    pub fn evaluate<S: System + ?Sized>(
        &mut self,
        sys: &S,
        t: f64,
        x: &[f64],
        v0: &[f64],
        stats: &mut Stats,
    ) -> Result<(), StepError> {
        stats.jacobian_evaluations += 1;
        let n = self.n;
        match self.structure {
            Structure::Dense => {
                self.dense.fill(0.0);
                if sys.jacobian(t, x, &mut self.dense) {
                    if self.dense.shape() != (n, n) {
                        let (r, c) = self.dense.shape();
                        let got = format!("{r}×{c}");
                        self.dense = DMatrix::zeros(n, n);
                        return Err(StepError::JacobianShape {
                            expected: format!("{n}×{n}"),
                            got,
                        });
                    }
                    return Ok(());
                }
                self.fd_x.copy_from_slice(x);
                for (j, &xj) in x.iter().enumerate() {
                    let h = fd_step(xj);
                    self.fd_x[j] = xj + h;
                    let h = self.fd_x[j] - xj;
                    sys.velocity(t, &self.fd_x, &mut self.fd_v);
                    stats.v_evaluations += 1;
                    for (i, (vp, v)) in self.fd_v.iter().zip(v0).enumerate() {
                        self.dense[(i, j)] = (vp - v) / h;
                    }
                    self.fd_x[j] = xj;
                }
                Ok(())
            }
            Structure::Blocks(b) => {
                self.blocks.fill(0.0);
                if sys.block_jacobian(t, x, &mut self.blocks) {
                    if self.blocks.len() != n * b {
                        let got = format!("{} block entries", self.blocks.len());
                        self.blocks = vec![0.0; n * b];
                        return Err(StepError::JacobianShape {
                            expected: format!("{} block entries", n * b),
                            got,
                        });
                    }
                    return Ok(());
                }
                for k in 0..b {
                    self.fd_x.copy_from_slice(x);
                    for p in (k..n).step_by(b) {
                        self.fd_x[p] = x[p] + fd_step(x[p]);
                    }
                    sys.velocity(t, &self.fd_x, &mut self.fd_v);
                    stats.v_evaluations += 1;
                    for (blk, base) in (0..n).step_by(b).enumerate() {
                        let h = self.fd_x[base + k] - x[base + k];
                        let col = &mut self.blocks[blk * b * b + k * b..blk * b * b + (k + 1) * b];
                        for (r, c) in col.iter_mut().enumerate() {
                            *c = (self.fd_v[base + r] - v0[base + r]) / h;
                        }
                    }
                }
                Ok(())
            }
        }
    }

    /// Form and factor `M = I − h J`; `false` when M is singular or not finite.
    pub fn factor(&mut self, h: f64) -> bool {
        let n = self.n;
        match self.structure {
            Structure::Dense => {
                let m = DMatrix::from_fn(n, n, |i, j| {
                    let id = if i == j { 1.0 } else { 0.0 };
                    id - h * self.dense[(i, j)]
                });
                if m.iter().any(|v| !v.is_finite()) {
                    self.lu = None;
                    return false;
                }
                let lu = m.lu();
                let ok = lu.is_invertible();
                self.lu = Some(lu);
                ok
            }
            Structure::Blocks(b) => {
                for (blk, (m, piv)) in self
                    .block_lu
                    .chunks_exact_mut(b * b)
                    .zip(self.pivots.chunks_exact_mut(b))
                    .enumerate()
                {
                    let j = &self.blocks[blk * b * b..(blk + 1) * b * b];
                    for (e, (mv, jv)) in m.iter_mut().zip(j).enumerate() {
                        let id = if e % (b + 1) == 0 { 1.0 } else { 0.0 };
                        *mv = id - h * jv;
                    }
                    if !lu_in_place(m, piv, b) {
                        return false;
                    }
                }
                true
            }
        }
    }

    /// Solve `M Δ = r` in place with the last factorisation; `false` when it failed.
    pub fn solve(&self, rhs: &mut [f64], stats: &mut Stats) -> bool {
        stats.linear_solves += 1;
        match self.structure {
            Structure::Dense => match &self.lu {
                Some(lu) => {
                    let n = rhs.len();
                    let mut view = DVectorViewMut::from_slice(rhs, n);
                    lu.solve_mut(&mut view) && rhs.iter().all(|v| v.is_finite())
                }
                None => false,
            },
            Structure::Blocks(b) => {
                for ((m, piv), r) in self
                    .block_lu
                    .chunks_exact(b * b)
                    .zip(self.pivots.chunks_exact(b))
                    .zip(rhs.chunks_exact_mut(b))
                {
                    lu_solve(m, piv, b, r);
                }
                rhs.iter().all(|v| v.is_finite())
            }
        }
    }

    /// Candidate eigenvalues bounding the spectrum of the last evaluated Jacobian (see the module
    /// docs), at most [`SpectrumBound::BINS`] of them.
    pub fn spectrum_candidates(&self) -> Vec<Complex64> {
        let mut bound = SpectrumBound::new();
        let mut scratch = Vec::new();
        match self.structure {
            Structure::Dense => {
                scratch.extend_from_slice(self.dense.as_slice());
                bound.add_matrix(&mut scratch, self.n);
            }
            Structure::Blocks(b) => {
                for blk in self.blocks.chunks_exact(b * b) {
                    scratch.clear();
                    scratch.extend_from_slice(blk);
                    bound.add_matrix(&mut scratch, b);
                }
            }
        }
        bound.candidates()
    }
}

/// The finite-difference increment for a component of size `x`: `√ε · max(1, |x|)`.
fn fd_step(x: f64) -> f64 {
    f64::EPSILON.sqrt() * x.abs().max(1.0)
}

/// LU with partial pivoting of a `b × b` column-major block, in place; `false` when singular.
fn lu_in_place(m: &mut [f64], piv: &mut [usize], b: usize) -> bool {
    for k in 0..b {
        let mut p = k;
        let mut best = m[k * b + k].abs();
        for i in k + 1..b {
            let v = m[k * b + i].abs();
            if v > best {
                best = v;
                p = i;
            }
        }
        if !(best > 0.0 && best.is_finite()) {
            return false;
        }
        piv[k] = p;
        if p != k {
            for j in 0..b {
                m.swap(j * b + k, j * b + p);
            }
        }
        let d = m[k * b + k];
        for i in k + 1..b {
            m[k * b + i] /= d;
        }
        for j in k + 1..b {
            let f = m[j * b + k];
            if f != 0.0 {
                for i in k + 1..b {
                    m[j * b + i] -= m[k * b + i] * f;
                }
            }
        }
    }
    true
}

/// Solve with a block factored by [`lu_in_place`].
fn lu_solve(m: &[f64], piv: &[usize], b: usize, r: &mut [f64]) {
    for (k, &p) in piv.iter().enumerate() {
        r.swap(k, p);
    }
    for k in 0..b {
        let rk = r[k];
        for i in k + 1..b {
            r[i] -= m[k * b + i] * rk;
        }
    }
    for k in (0..b).rev() {
        r[k] /= m[k * b + k];
        let rk = r[k];
        for i in 0..k {
            r[i] -= m[k * b + i] * rk;
        }
    }
}

/// The largest candidate eigenvalue per direction of the closed left half-plane.
#[derive(Debug, Clone)]
pub struct SpectrumBound {
    bins: Vec<Option<Complex64>>,
}

impl Default for SpectrumBound {
    fn default() -> Self {
        Self::new()
    }
}

impl SpectrumBound {
    /// Directions kept (bins of the angle in `[π/2, 3π/2]`).
    pub const BINS: usize = 64;
    /// Points sampled on each Gershgorin circle.
    pub const SAMPLES: usize = 16;

    /// No candidates yet.
    pub fn new() -> Self {
        Self {
            bins: vec![None; Self::BINS + 1],
        }
    }

    /// Add a candidate eigenvalue; a positive real part is clipped to 0.
    pub fn add(&mut self, z: Complex64) {
        let z = Complex64::new(z.re.min(0.0), z.im);
        let r = z.norm();
        if r.is_nan() || r <= 0.0 || !r.is_finite() {
            return;
        }
        // angle measured from the positive imaginary axis through −1 to the negative one
        let phi = z.im.atan2(z.re).rem_euclid(std::f64::consts::TAU) - std::f64::consts::FRAC_PI_2;
        let bin = ((phi / std::f64::consts::PI) * Self::BINS as f64)
            .round()
            .clamp(0.0, Self::BINS as f64) as usize;
        if self.bins[bin].is_none_or(|old| old.norm() < r) {
            self.bins[bin] = Some(z);
        }
    }

    /// Add the Gershgorin circles of a balanced copy of the `k × k` column-major matrix `m`
    /// (overwritten by the balancing).
    pub fn add_matrix(&mut self, m: &mut [f64], k: usize) {
        balance(m, k);
        for i in 0..k {
            let centre = m[i * k + i];
            let radius: f64 = (0..k).filter(|&j| j != i).map(|j| m[j * k + i].abs()).sum();
            if radius == 0.0 {
                self.add(Complex64::new(centre, 0.0));
                continue;
            }
            for &(c, s) in circle_samples() {
                self.add(Complex64::new(centre + radius * c, radius * s));
            }
        }
    }

    /// The candidates, one per non-empty direction.
    pub fn candidates(&self) -> Vec<Complex64> {
        self.bins.iter().flatten().copied().collect()
    }
}

/// `(cos θ, sin θ)` at the [`SpectrumBound::SAMPLES`] angles `θ = 2πk / SAMPLES`, computed once.
fn circle_samples() -> &'static [(f64, f64); SpectrumBound::SAMPLES] {
    static SAMPLES: std::sync::OnceLock<[(f64, f64); SpectrumBound::SAMPLES]> =
        std::sync::OnceLock::new();
    SAMPLES.get_or_init(|| {
        std::array::from_fn(|k| {
            let th = std::f64::consts::TAU * k as f64 / SpectrumBound::SAMPLES as f64;
            (th.cos(), th.sin())
        })
    })
}

/// Parlett–Reinsch balancing of a `k × k` column-major matrix by powers of two (an exact
/// similarity, so the eigenvalues are unchanged and the Gershgorin discs shrink).
fn balance(m: &mut [f64], k: usize) {
    for _sweep in 0..20 {
        let mut changed = false;
        for i in 0..k {
            let c: f64 = (0..k).filter(|&j| j != i).map(|j| m[i * k + j].abs()).sum();
            let r: f64 = (0..k).filter(|&j| j != i).map(|j| m[j * k + i].abs()).sum();
            if c == 0.0 || r == 0.0 || !c.is_finite() || !r.is_finite() {
                continue;
            }
            // Numerical Recipes' `balanc` with radix 2: find f = 2^k with c f ≈ r / f.
            let s = c + r;
            let (mut cc, mut f) = (c, 1.0f64);
            while cc < r / 2.0 && f < 1e150 {
                f *= 2.0;
                cc *= 4.0;
            }
            while cc > r * 2.0 && f > 1e-150 {
                f /= 2.0;
                cc /= 4.0;
            }
            // scale column i by f and row i by 1/f when that reduces the norm noticeably
            let (cf, rf) = (c * f, r / f);
            if cf + rf < 0.95 * s {
                changed = true;
                for j in 0..k {
                    m[i * k + j] *= f; // column i
                    m[j * k + i] /= f; // row i
                }
            }
        }
        if !changed {
            break;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn block_lu_solves_a_pivoting_system() {
        // [[0, 2], [3, 1]] x = [4, 5] → x = (1, 2); needs a row swap
        let mut m = vec![0.0, 3.0, 2.0, 1.0];
        let mut piv = vec![0; 2];
        assert!(lu_in_place(&mut m, &mut piv, 2));
        let mut r = vec![4.0, 5.0];
        lu_solve(&m, &piv, 2, &mut r);
        approx::assert_relative_eq!(r[0], 1.0, epsilon = 1e-15);
        approx::assert_relative_eq!(r[1], 2.0, epsilon = 1e-15);
        let mut sing = vec![1.0, 2.0, 2.0, 4.0];
        assert!(!lu_in_place(&mut sing, &mut piv, 2));
    }

    #[test]
    fn balanced_gershgorin_of_a_stiff_spring_is_tight() {
        // [[0, 1], [−10⁴, 0]] (column-major): eigenvalues ±100 i
        let mut m = vec![0.0, -1e4, 1.0, 0.0];
        let mut b = SpectrumBound::new();
        b.add_matrix(&mut m, 2);
        let rmax = b.candidates().iter().map(|z| z.norm()).fold(0.0, f64::max);
        assert!((100.0..=200.0).contains(&rmax), "radius {rmax}");
    }
}
