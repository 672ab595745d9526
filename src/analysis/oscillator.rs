//! What a splitting method does on the oscillator `x'' = −ω²x − γx'`: pure functions of a
//! [`SplittingScheme`]'s coefficients (no stepping, no drawing).
//!
//! In the variables `y = (ωx, v)` a drift of `c h` is `D = [[1, c w], [0, 1]]` and a kick of
//! `d h` is `K = [[1, 0], [−d w, 1 − d g]]`, with `w = ωΔt` and `g = γΔt`: a step multiplies `y`
//! by the **amplification matrix** `M(w, g) = K_k D_k ⋯ K_1 D_1`, the 2 × 2 counterpart of a
//! Runge–Kutta method's `R(z)`. It depends on `ωΔt` and `γΔt` only.
//!
//! Undamped (`g = 0`) every factor has determinant 1, so `det M = 1` and the eigenvalues are the
//! roots of `μ² − tr M · μ + 1`: on the unit circle while `|tr M| < 2` (the motion stays
//! bounded, the energy error too), real with one of modulus > 1 once `|tr M| > 2`. `tr M` is a
//! polynomial in `w` ([`trace_polynomial`]), so the **stability interval** `0 < ωΔt < w*` is
//! the first positive root of `tr M = ±2` after which `|tr M|` exceeds 2
//! ([`stability_bound`]): exactly 2 for symplectic Euler and Verlet (`tr M = 2 − w²`), and
//! ≈ 1.5734 for Forest–Ruth and Yoshida's triple jump (the root of a degree-6 polynomial; the
//! triple jump's middle step of `(1 − 2θ)Δt ≈ −1.70Δt` is what makes it shorter than 2).
//!
//! Because `M(w)` is not a normal matrix, a product `M(w₂) M(w₁)` of two stable steps can grow
//! ([`alternating_growth`]): Wright's varying-Δt instability, which a scalar `R(z)` cannot
//! show since `|R(z₁) R(z₂)| = |R(z₁)| |R(z₂)| ≤ 1`.

use super::{Limit, Polynomial};
use crate::scheme::SplittingScheme;
use num_complex::Complex64;
use serde::Serialize;

/// A real 2 × 2 matrix, rows first.
pub type Matrix2 = [[f64; 2]; 2];

fn mat_mul(a: &Matrix2, b: &Matrix2) -> Matrix2 {
    [
        [
            a[0][0] * b[0][0] + a[0][1] * b[1][0],
            a[0][0] * b[0][1] + a[0][1] * b[1][1],
        ],
        [
            a[1][0] * b[0][0] + a[1][1] * b[1][0],
            a[1][0] * b[0][1] + a[1][1] * b[1][1],
        ],
    ]
}

/// The amplification matrix `M(ωΔt, γΔt)` of one step in the variables `(ωx, v)`.
///
/// ```
/// # use stepwise::analysis::oscillator::amplification_matrix;
/// let m = amplification_matrix(&stepwise::scheme::verlet(), 0.5, 0.0);
/// // half kick, drift, half kick: [[1 − w²/2, w], [−w (1 − w²/4), 1 − w²/2]]
/// assert_eq!(m, [[0.875, 0.5], [-0.46875, 0.875]]);
/// ```
pub fn amplification_matrix(s: &SplittingScheme, w: f64, g: f64) -> Matrix2 {
    let mut m = [[1.0, 0.0], [0.0, 1.0]];
    for (c, d) in s.pairs() {
        if c != 0.0 {
            m = mat_mul(&[[1.0, c * w], [0.0, 1.0]], &m);
        }
        if d != 0.0 {
            m = mat_mul(&[[1.0, 0.0], [-d * w, 1.0 - d * g]], &m);
        }
    }
    m
}

/// The two eigenvalues of a 2 × 2 matrix (the pair `μ₁, μ₂` with `μ₁ + μ₂ = tr`,
/// `μ₁ μ₂ = det`).
pub fn eigenvalues(m: &Matrix2) -> [Complex64; 2] {
    let tr = m[0][0] + m[1][1];
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    let disc = Complex64::new(tr * tr / 4.0 - det, 0.0).sqrt();
    let half = Complex64::new(tr / 2.0, 0.0);
    [half + disc, half - disc]
}

/// The largest eigenvalue modulus.
pub fn spectral_radius(m: &Matrix2) -> f64 {
    let [a, b] = eigenvalues(m);
    a.norm().max(b.norm())
}

/// The spectral norm `‖M‖₂` (the largest growth of `|y|` in one step, over all `y`).
pub fn spectral_norm(m: &Matrix2) -> f64 {
    // largest eigenvalue of MᵀM
    let (a, b, c, d) = (m[0][0], m[0][1], m[1][0], m[1][1]);
    let p = a * a + c * c;
    let q = a * b + c * d;
    let r = b * b + d * d;
    let mean = 0.5 * (p + r);
    (mean + (0.25 * (p - r) * (p - r) + q * q).sqrt()).sqrt()
}

/// The entries of the undamped `M(w)` as polynomials in `w = ωΔt`, rows first.
pub fn amplification_polynomials(s: &SplittingScheme) -> [[Polynomial; 2]; 2] {
    let one = || Polynomial::constant(1.0);
    let zero = || Polynomial::new(vec![]);
    let mut m = [[one(), zero()], [zero(), one()]];
    let apply = |m: &[[Polynomial; 2]; 2], f: &[[Polynomial; 2]; 2]| {
        let e = |i: usize, j: usize| {
            f[i][0]
                .mul(&m[0][j])
                .add_scaled(&f[i][1].mul(&m[1][j]), 1.0)
        };
        [[e(0, 0), e(0, 1)], [e(1, 0), e(1, 1)]]
    };
    for (c, d) in s.pairs() {
        if c != 0.0 {
            let f = [[one(), Polynomial::new(vec![0.0, c])], [zero(), one()]];
            m = apply(&m, &f);
        }
        if d != 0.0 {
            let f = [[one(), zero()], [Polynomial::new(vec![0.0, -d]), one()]];
            m = apply(&m, &f);
        }
    }
    m
}

/// `tr M(w)` as a polynomial in `w = ωΔt` (undamped).
///
/// ```
/// # use stepwise::analysis::oscillator::trace_polynomial;
/// assert_eq!(trace_polynomial(&stepwise::scheme::verlet()).coeffs(), &[2.0, 0.0, -1.0]);
/// ```
pub fn trace_polynomial(s: &SplittingScheme) -> Polynomial {
    let m = amplification_polynomials(s);
    m[0][0].add_scaled(&m[1][1], 1.0)
}

/// Newton on `p` from `x` (a simple root: quadratic convergence to the nearest double).
fn polish(p: &Polynomial, mut x: f64) -> f64 {
    let d = p.derivative();
    for _ in 0..60 {
        let dv = d.eval(x);
        if dv == 0.0 {
            break;
        }
        let step = p.eval(x) / dv;
        x -= step;
        if step.abs() <= 2.0 * f64::EPSILON * x.abs() {
            break;
        }
    }
    x
}

/// The stability interval on `ωΔt` of the undamped oscillator: the largest `w*` such that
/// `|tr M(w)| < 2` for all `0 < w < w*` (the eigenvalues of `M` stay distinct on the unit
/// circle). `w*` is the first positive root of `tr M − 2` or `tr M + 2` after which `|tr M|`
/// exceeds 2 (a root where `|tr M|` only touches 2 and turns back is passed over), each root
/// polished by Newton's method on the polynomial.
///
/// ```
/// # use stepwise::analysis::{Limit, oscillator::stability_bound};
/// assert_eq!(stability_bound(&stepwise::scheme::verlet()), Limit::Finite(2.0));
/// let fr = stability_bound(&stepwise::scheme::forest_ruth()).finite().unwrap();
/// assert!((fr - 1.5734019474).abs() < 1e-9);
/// ```
pub fn stability_bound(s: &SplittingScheme) -> Limit {
    let tr = trace_polynomial(s);
    let minus = tr.add_scaled(&Polynomial::constant(1.0), -2.0);
    let plus = tr.add_scaled(&Polynomial::constant(1.0), 2.0);
    let mut cands: Vec<f64> = Vec::new();
    for p in [&minus, &plus] {
        for r in p.roots() {
            if r.re > 1e-9 && r.im.abs() <= 1e-7 * r.re.max(1.0) {
                cands.push(polish(p, r.re));
            }
        }
    }
    cands.sort_by(f64::total_cmp);
    cands.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * b.abs());
    let outside = |w: f64| tr.eval(w).abs() > 2.0;
    for (k, &r) in cands.iter().enumerate() {
        let next = cands.get(k + 1).copied().unwrap_or(2.0 * r + 1.0);
        if outside(0.5 * (r + next)) {
            return Limit::Finite(r);
        }
    }
    Limit::Unbounded
}

/// The largest `w*` with spectral radius `ρ(M(w, ζw)) ≤ 1` for all `0 < w ≤ w*`, at damping
/// ratio `γ/ω = zeta > 0` (so `γΔt = ζ ωΔt`): scanned in steps of 10⁻³ up to `w_max`, the first
/// crossing refined by bisection to 10⁻¹³. `Unbounded` when no crossing is found up to `w_max`.
/// (With damping the kick's `1 − dγΔt` makes `det M < 1` and the bound a root of a non-polynomial
/// condition on the eigenvalues, hence the numerical search.)
pub fn damped_stability_bound(s: &SplittingScheme, zeta: f64, w_max: f64) -> Limit {
    let grows = |w: f64| spectral_radius(&amplification_matrix(s, w, zeta * w)) > 1.0 + 1e-13;
    let h = 1e-3;
    let steps = (w_max / h).ceil() as usize;
    let mut lo = 0.0;
    for k in 1..=steps {
        let w = k as f64 * h;
        if grows(w) {
            let mut hi = w;
            while hi - lo > 1e-13 {
                let mid = 0.5 * (lo + hi);
                if grows(mid) { hi = mid } else { lo = mid }
            }
            return Limit::Finite(lo);
        }
        lo = w;
    }
    Limit::Unbounded
}

/// The order of the method on the undamped oscillator: the largest `p` such that the Taylor
/// coefficients of `M(w)` agree with the exact rotation `[[cos w, sin w], [−sin w, cos w]]` up to
/// `w^p` (to 10⁻¹² relative), checked up to [`MAX_OSCILLATOR_ORDER`].
///
/// ```
/// # use stepwise::analysis::oscillator::oscillator_order;
/// assert_eq!(oscillator_order(&stepwise::scheme::verlet()), 2);
/// assert_eq!(oscillator_order(&stepwise::scheme::forest_ruth()), 4);
/// ```
pub fn oscillator_order(s: &SplittingScheme) -> u32 {
    let m = amplification_polynomials(s);
    // Taylor coefficients of cos and sin
    let mut fact = 1.0;
    for k in 0..=(MAX_OSCILLATOR_ORDER as usize + 1) {
        if k > 0 {
            fact *= k as f64;
        }
        let (cos_k, sin_k) = match k % 4 {
            0 => (1.0 / fact, 0.0),
            1 => (0.0, 1.0 / fact),
            2 => (-1.0 / fact, 0.0),
            _ => (0.0, -1.0 / fact),
        };
        let exact = [[cos_k, sin_k], [-sin_k, cos_k]];
        for i in 0..2 {
            for j in 0..2 {
                let got = m[i][j].coeffs().get(k).copied().unwrap_or(0.0);
                let want = exact[i][j];
                if (got - want).abs() > 1e-12 * want.abs().max(1.0 / fact) {
                    return (k as u32).saturating_sub(1);
                }
            }
        }
    }
    MAX_OSCILLATOR_ORDER
}

/// The highest order [`oscillator_order`] checks.
pub const MAX_OSCILLATOR_ORDER: u32 = 10;

/// The growth per pair of steps when Δt alternates so that `ωΔt` is `w1`, `w2`, `w1`, `w2`, …:
/// the spectral radius of `M(w2) M(w1)` (undamped). Above 1 although each step alone is stable
/// when `M` is not normal (Wright's varying-Δt instability).
///
/// ```
/// # use stepwise::analysis::oscillator::alternating_growth;
/// let v = stepwise::scheme::verlet();
/// assert!(alternating_growth(&v, 0.5, 1.9) > 1.85); // both below the bound 2
/// assert!((alternating_growth(&v, 0.5, 0.5) - 1.0).abs() < 1e-12);
/// ```
pub fn alternating_growth(s: &SplittingScheme, w1: f64, w2: f64) -> f64 {
    let p = mat_mul(
        &amplification_matrix(s, w2, 0.0),
        &amplification_matrix(s, w1, 0.0),
    );
    spectral_radius(&p)
}

/// The damping ratios `γ/ω` for which [`analyze_splitting`] reports a damped bound.
pub const DAMPING_RATIOS: [f64; 4] = [0.1, 0.5, 1.0, 2.0];

/// The damped stability bound at one damping ratio.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DampedBound {
    /// `γ/ω`.
    pub gamma_over_omega: f64,
    /// The largest stable `ωΔt` (`null`: none found up to 20).
    pub omega_dt: Limit,
}

/// Everything `stability-plot info` reports about a splitting scheme.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SplittingAnalysis {
    /// The scheme id.
    pub id: String,
    /// The display name.
    pub name: String,
    /// One line.
    pub description: String,
    /// Where it comes from.
    pub citation: String,
    /// Always `"splitting"` (Runge–Kutta analyses have `explicit`/`implicit` instead).
    pub kind: &'static str,
    /// Drift coefficients `cᵢ`.
    pub drift: Vec<f64>,
    /// Kick coefficients `dᵢ`.
    pub kick: Vec<f64>,
    /// Evaluations of the acceleration per step for a force of the positions alone.
    pub evaluations_per_step: usize,
    /// The last kick is reused as the next step's first.
    pub first_same_as_last: bool,
    /// The order on the oscillator ([`oscillator_order`]).
    pub order: u32,
    /// The order the literature claims.
    pub nominal_order: Option<u32>,
    /// `tr M(ωΔt)` in increasing powers of `ωΔt`.
    pub trace_polynomial: Vec<f64>,
    /// The stability interval on `ωΔt`, undamped ([`stability_bound`]).
    pub stability_bound: Limit,
    /// The bound at each of [`DAMPING_RATIOS`].
    pub damped: Vec<DampedBound>,
    /// Diagnoses (a declared order the analysis does not confirm).
    pub warnings: Vec<String>,
}

/// Analyse a splitting scheme on the oscillator.
///
/// ```
/// # use stepwise::analysis::{Limit, oscillator::analyze_splitting};
/// let a = analyze_splitting(&stepwise::scheme::symplectic_euler());
/// assert_eq!((a.order, a.stability_bound), (1, Limit::Finite(2.0)));
/// ```
pub fn analyze_splitting(s: &SplittingScheme) -> SplittingAnalysis {
    let order = oscillator_order(s);
    let mut warnings = Vec::new();
    if let Some(n) = s.nominal_order()
        && n != order
    {
        warnings.push(format!(
            "{}: declared order {n}, but the oscillator gives {order}",
            s.id()
        ));
    }
    SplittingAnalysis {
        id: s.id().to_string(),
        name: s.name().to_string(),
        description: s.description().to_string(),
        citation: s.citation().to_string(),
        kind: "splitting",
        drift: s.drift().to_vec(),
        kick: s.kick().to_vec(),
        evaluations_per_step: s.kicks_per_step(true),
        first_same_as_last: s.first_same_as_last(),
        order,
        nominal_order: s.nominal_order(),
        trace_polynomial: trace_polynomial(s).coeffs().to_vec(),
        stability_bound: stability_bound(s),
        damped: DAMPING_RATIOS
            .iter()
            .map(|&z| DampedBound {
                gamma_over_omega: z,
                omega_dt: damped_stability_bound(s, z, 20.0),
            })
            .collect(),
        warnings,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scheme::{forest_ruth, splitting_catalogue, symplectic_euler_x, verlet, yoshida4};

    #[test]
    fn polynomial_entries_match_the_matrix_products() {
        for s in splitting_catalogue() {
            let p = amplification_polynomials(&s);
            for w in [0.1, 0.7, 1.9] {
                let m = amplification_matrix(&s, w, 0.0);
                for i in 0..2 {
                    for j in 0..2 {
                        assert!((p[i][j].eval(w) - m[i][j]).abs() < 1e-13, "{}", s.id());
                    }
                }
            }
        }
    }

    #[test]
    fn undamped_determinant_is_one_and_damped_is_the_product_of_kicks() {
        for s in splitting_catalogue() {
            for (w, g) in [(0.3, 0.0), (1.2, 0.0), (0.3, 0.05), (1.0, 0.4)] {
                let m = amplification_matrix(&s, w, g);
                let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
                let want: f64 = s.kick().iter().map(|d| 1.0 - d * g).product();
                assert!(
                    (det - want).abs() < 1e-13,
                    "{} {w} {g}: {det} vs {want}",
                    s.id()
                );
            }
        }
    }

    #[test]
    fn bounds_from_the_trace_polynomial() {
        for s in [
            verlet(),
            crate::scheme::symplectic_euler(),
            symplectic_euler_x(),
        ] {
            let b = stability_bound(&s).finite().unwrap();
            assert!((b - 2.0).abs() <= 1e-12, "{}: {b}", s.id());
        }
        let fr = stability_bound(&forest_ruth()).finite().unwrap();
        let y = stability_bound(&yoshida4()).finite().unwrap();
        // adjoint methods have the same trace
        assert!((fr - y).abs() < 1e-12);
        // independent check: |tr| ≤ 2 just below, > 2 just above, from the matrix products
        let tr = |w: f64| {
            let m = amplification_matrix(&forest_ruth(), w, 0.0);
            m[0][0] + m[1][1]
        };
        assert!(tr(fr - 1e-9).abs() < 2.0 && tr(fr + 1e-9).abs() > 2.0);
        for k in 1..1000 {
            let w = fr * k as f64 / 1000.0;
            assert!(tr(w).abs() < 2.0, "|tr| ≥ 2 at {w} below the bound");
        }
    }

    #[test]
    fn damped_bound_tends_to_the_undamped_one() {
        let b = damped_stability_bound(&verlet(), 1e-6, 20.0)
            .finite()
            .unwrap();
        assert!((b - 2.0).abs() < 1e-5, "{b}");
        // symplectic Euler (kick first) at γ/ω = 1: the kick factor 1 − γΔt reaches −1 no later
        // than ωΔt = 2; the bound is a genuine computation, below 2
        let se = damped_stability_bound(&crate::scheme::symplectic_euler(), 1.0, 20.0);
        let se = se.finite().unwrap();
        assert!(se > 0.5 && se <= 2.0, "{se}");
        let m = amplification_matrix(&crate::scheme::symplectic_euler(), se + 1e-9, se + 1e-9);
        assert!(spectral_radius(&m) > 1.0);
    }
}
