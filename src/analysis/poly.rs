//! Real polynomials: evaluation at real and complex points, arithmetic, roots, and the one
//! sign question every stability limit reduces to.
//!
//! Coefficients are stored in increasing powers: `[c0, c1, c2]` is `c0 + c1 z + c2 z²`.

use super::Limit;
use nalgebra::DMatrix;
use num_complex::Complex64;

/// Relative size below which a computed coefficient is taken to be an exact zero: the coefficient
/// is compared with the sum of the magnitudes of the terms that produced it (its *scale*). This is
/// the catalogue issue's "relative tolerance of 1e-12 on |R| ≤ 1".
pub const CANCELLATION_RTOL: f64 = 1e-12;

/// A real polynomial in increasing powers.
#[derive(Debug, Clone, PartialEq)]
pub struct Polynomial {
    coeffs: Vec<f64>,
}

impl Polynomial {
    /// From coefficients in increasing powers. Trailing zeros are dropped; the zero polynomial
    /// has no coefficients.
    pub fn new(mut coeffs: Vec<f64>) -> Self {
        while coeffs.last() == Some(&0.0) {
            coeffs.pop();
        }
        Self { coeffs }
    }

    /// The constant polynomial `c`.
    pub fn constant(c: f64) -> Self {
        Self::new(vec![c])
    }

    /// Coefficients in increasing powers (no trailing zeros).
    pub fn coeffs(&self) -> &[f64] {
        &self.coeffs
    }

    /// The degree (`None` for the zero polynomial).
    pub fn degree(&self) -> Option<usize> {
        self.coeffs.len().checked_sub(1)
    }

    /// True for the zero polynomial.
    pub fn is_zero(&self) -> bool {
        self.coeffs.is_empty()
    }

    /// Value at a real point (Horner).
    pub fn eval(&self, x: f64) -> f64 {
        self.coeffs.iter().rev().fold(0.0, |acc, &c| acc * x + c)
    }

    /// Value at a complex point (Horner).
    pub fn eval_complex(&self, z: Complex64) -> Complex64 {
        self.coeffs
            .iter()
            .rev()
            .fold(Complex64::new(0.0, 0.0), |acc, &c| acc * z + c)
    }

    /// The derivative.
    pub fn derivative(&self) -> Self {
        Self::new(
            self.coeffs
                .iter()
                .enumerate()
                .skip(1)
                .map(|(k, &c)| k as f64 * c)
                .collect(),
        )
    }

    /// The polynomial with every coefficient replaced by its magnitude: evaluated at `|x|`, it
    /// bounds the size of the terms summed to get `p(x)`.
    pub fn abs(&self) -> Self {
        Self::new(self.coeffs.iter().map(|c| c.abs()).collect())
    }

    /// `p(s·z)` as a polynomial in z.
    pub fn scale_argument(&self, s: f64) -> Self {
        let mut f = 1.0;
        Self::new(
            self.coeffs
                .iter()
                .map(|&c| {
                    let v = c * f;
                    f *= s;
                    v
                })
                .collect(),
        )
    }

    /// The product.
    pub fn mul(&self, other: &Self) -> Self {
        if self.is_zero() || other.is_zero() {
            return Self::new(vec![]);
        }
        let mut out = vec![0.0; self.coeffs.len() + other.coeffs.len() - 1];
        for (i, &a) in self.coeffs.iter().enumerate() {
            for (j, &b) in other.coeffs.iter().enumerate() {
                out[i + j] += a * b;
            }
        }
        Self::new(out)
    }

    /// `self + k·other`.
    pub fn add_scaled(&self, other: &Self, k: f64) -> Self {
        let n = self.coeffs.len().max(other.coeffs.len());
        let get = |v: &[f64], i: usize| v.get(i).copied().unwrap_or(0.0);
        Self::new(
            (0..n)
                .map(|i| get(&self.coeffs, i) + k * get(&other.coeffs, i))
                .collect(),
        )
    }

    /// Zero every coefficient that is at most `rtol` times the matching coefficient of `scale`
    /// (the magnitudes of the terms it was computed from).
    pub fn cancel(&self, scale: &Self, rtol: f64) -> Self {
        Self::new(
            self.coeffs
                .iter()
                .enumerate()
                .map(|(k, &c)| {
                    let s = scale.coeffs.get(k).copied().unwrap_or(0.0);
                    if c.abs() <= rtol * s { 0.0 } else { c }
                })
                .collect(),
        )
    }

    /// Every complex root, each polished by Newton's method on the polynomial itself.
    /// Multiple roots come back as clusters of nearby values.
    pub fn roots(&self) -> Vec<Complex64> {
        let Some(n) = self.degree() else {
            return vec![];
        };
        // Leading zero roots are exact.
        let zeros = self.coeffs.iter().take_while(|&&c| c == 0.0).count();
        let c = &self.coeffs[zeros..];
        let m = n - zeros;
        let mut roots = vec![Complex64::new(0.0, 0.0); zeros];
        if m == 0 {
            return roots;
        }
        let lead = c[m];
        let mut comp = DMatrix::<f64>::zeros(m, m);
        for i in 1..m {
            comp[(i, i - 1)] = 1.0;
        }
        for i in 0..m {
            comp[(i, m - 1)] = -c[i] / lead;
        }
        let reduced = Polynomial::new(c.to_vec());
        let d = reduced.derivative();
        // The QR iteration is bounded; when it cycles, Aberth's iteration takes over. nalgebra's
        // double-shift QR has no exceptional shifts, so a spectrum symmetric about 0 (an even
        // polynomial: every margin along the imaginary axis) makes it cycle until the cap; the
        // cap is LAPACK's (dlahqr: 30 sweeps per eigenvalue, at least 300), where 10,000 took
        // 17 ms for the 12th-degree imaginary margin of Tsitouras 5.
        let guesses: Vec<Complex64> = match nalgebra::linalg::Schur::try_new(
            comp,
            f64::EPSILON,
            MAX_QR_SWEEPS_PER_ROOT * m.max(10),
        ) {
            Some(schur) => schur.complex_eigenvalues().iter().copied().collect(),
            None => aberth(&reduced),
        };
        for z0 in guesses {
            roots.push(polish_complex(&reduced, &d, z0));
        }
        roots
    }
}

/// The QR sweeps allowed per root before [`Polynomial::roots`] falls back to Aberth's
/// iteration (LAPACK's dlahqr uses 30).
const MAX_QR_SWEEPS_PER_ROOT: usize = 30;

/// All roots by the Aberth–Ehrlich simultaneous iteration, from points on a circle of the
/// Cauchy root bound (a fallback for the companion-matrix eigenvalues).
fn aberth(p: &Polynomial) -> Vec<Complex64> {
    let c = p.coeffs();
    let n = c.len() - 1;
    let lead = c[n];
    let radius = 1.0 + c[..n].iter().map(|v| (v / lead).abs()).fold(0.0, f64::max);
    let d = p.derivative();
    let mut z: Vec<Complex64> = (0..n)
        .map(|k| {
            Complex64::from_polar(
                0.5 * radius,
                2.0 * std::f64::consts::PI * (k as f64 + 0.25) / n as f64,
            )
        })
        .collect();
    for _ in 0..500 {
        let mut moved = 0.0_f64;
        for k in 0..n {
            let ratio = p.eval_complex(z[k]) / d.eval_complex(z[k]);
            let repulsion: Complex64 = (0..n)
                .filter(|&j| j != k)
                .map(|j| 1.0 / (z[k] - z[j]))
                .sum();
            let step = ratio / (1.0 - ratio * repulsion);
            if step.re.is_finite() && step.im.is_finite() {
                z[k] -= step;
                moved = moved.max(step.norm() / (1.0 + z[k].norm()));
            }
        }
        if moved < 1e-15 {
            break;
        }
    }
    z
}

fn polish_complex(p: &Polynomial, d: &Polynomial, mut z: Complex64) -> Complex64 {
    let mut fz = p.eval_complex(z).norm();
    for _ in 0..50 {
        let dz = d.eval_complex(z);
        if dz.norm() == 0.0 {
            break;
        }
        let step = p.eval_complex(z) / dz;
        let cand = z - step;
        let fc = p.eval_complex(cand).norm();
        if fc >= fz || fc.is_nan() {
            break;
        }
        z = cand;
        fz = fc;
        if step.norm() <= 1e-16 * z.norm() {
            break;
        }
    }
    z
}

/// Newton on the real line from `x`, stopping when the value stops decreasing.
fn polish_real(p: &Polynomial, mut x: f64) -> f64 {
    let d = p.derivative();
    let mut fx = p.eval(x).abs();
    for _ in 0..100 {
        let dx = d.eval(x);
        if dx == 0.0 {
            break;
        }
        let cand = x - p.eval(x) / dx;
        let fc = p.eval(cand).abs();
        if fc >= fx || fc.is_nan() {
            break;
        }
        x = cand;
        fx = fc;
        if fx == 0.0 {
            break;
        }
    }
    x
}

/// Sign of `p(x)` with values within `CANCELLATION_RTOL` of the term scale counted as zero:
/// -1, 0 or +1.
fn sign_at(p: &Polynomial, scale: &Polynomial, x: f64) -> i8 {
    let v = p.eval(x);
    let s = scale.eval(x.abs());
    if v.abs() <= CANCELLATION_RTOL * s {
        0
    } else if v > 0.0 {
        1
    } else {
        -1
    }
}

/// The largest `T` such that `p(τ) ≥ 0` for every `τ ∈ [0, T]`, or [`Limit::Unbounded`] when
/// `p ≥ 0` on the whole half-line.
///
/// `scale` holds, coefficient by coefficient, the magnitudes of the terms `p` was computed from
/// (for an exactly known `p`, pass `p.abs()`). Coefficients that cancel to within
/// [`CANCELLATION_RTOL`] of their scale count as exact zeros, and values that do likewise count as
/// touching zero, not crossing it: this is what keeps a limit that sits behind a double root
/// (where `p` touches zero and turns back) from being reported early.
///
/// The answer is located exactly: candidates are the polished real roots; the sign of `p` is
/// tested between consecutive candidates (where it is far from zero); and the crossing point is
/// polished as a simple root of the derivative of the right order when it is a multiple root.
pub fn nonneg_extent(p: &Polynomial, scale: &Polynomial) -> Limit {
    let abs = p.abs();
    nonneg_extent_refined(p, scale, &|x| {
        p.eval(x) / abs.eval(x.abs()).max(f64::MIN_POSITIVE)
    })
}

/// [`nonneg_extent`], with the crossing point refined on `margin`, a function with the sign of
/// `p`, scaled relative to the size of its terms (so that |margin| ≤ 1), that is better conditioned to evaluate near the crossing (for `|Q|² − |P|²`, the
/// difference `|Q| − |P|` of two Horner evaluations, instead of a polynomial of twice the degree
/// whose monomial coefficients cancel). Refinement brackets the crossing within 1e-4 relative and
/// bisects on the sign of `margin`; where no sign change of `margin` is found nearby (a root of
/// even multiplicity in `margin`), the polished root of `p` stands.
pub fn nonneg_extent_refined(
    p: &Polynomial,
    scale: &Polynomial,
    margin: &dyn Fn(f64) -> f64,
) -> Limit {
    let leading_negative = p
        .cancel(scale, CANCELLATION_RTOL)
        .coeffs
        .last()
        .is_some_and(|&c| c < 0.0);
    // Beyond every root the sign is the leading coefficient's: a bound for the last crossing.
    let bound = root_bound(p);
    let (limit, mult) = nonneg_extent_unrefined(p, scale);
    match limit {
        Limit::Finite(x) if x > 0.0 => {
            // Safety net against a crossing the roots missed (ill-conditioned high degree):
            // the margin itself is sampled on [0, x], and an earlier sign change wins.
            if let Some(earlier) = march(margin, 0.0, x, 512) {
                return Limit::Finite(earlier);
            }
            // A multiple root was polished on the derivative where it is simple; bisecting on the
            // sign of the margin there would stop in the round-off band around it.
            let x = if mult == 1 {
                refine_crossing(x, margin)
            } else {
                x
            };
            // A crossing must be followed by negative margin; if not, it was spurious.
            let beyond = |f: f64| margin(x * (1.0 + f)) < 0.0;
            if beyond(1e-9) || beyond(1e-6) || beyond(1e-3) {
                Limit::Finite(x)
            } else {
                march(margin, x, bound.max(2.0 * x), 4096).map_or(Limit::Unbounded, Limit::Finite)
            }
        }
        Limit::Unbounded if leading_negative => {
            march(margin, 0.0, bound, 4096).map_or(Limit::Unbounded, Limit::Finite)
        }
        Limit::Unbounded => {
            // Safety net: an "unbounded" answer is checked by sampling the margin out to the root
            // bound (beyond it the sign is that of the leading coefficient, here positive).
            march(margin, 0.0, bound.min(1e12), 8192).map_or(Limit::Unbounded, Limit::Finite)
        }
        l => l,
    }
}

/// Relative margin below which [`march`] sees a sign change rather than round-off.
const MARGIN_RTOL: f64 = 1e-12;

/// Cauchy's bound on the moduli of the roots of `p` (after dividing out powers of τ).
fn root_bound(p: &Polynomial) -> f64 {
    let c = &p.coeffs;
    let Some(&lead) = c.last() else { return 1.0 };
    1.0 + c[..c.len() - 1]
        .iter()
        .map(|v| (v / lead).abs())
        .fold(0.0, f64::max)
        .min(1e300)
}

/// The first point in `(from, to]` where `margin` turns negative, sampled at `n` points that
/// crowd towards `from`, then bisected on the sign of `margin` to round-off.
pub(super) fn march(margin: &dyn Fn(f64) -> f64, from: f64, to: f64, n: usize) -> Option<f64> {
    let mut prev = from;
    for j in 1..=n {
        let u = j as f64 / n as f64;
        let t = from + (to - from) * u * u * u;
        if t <= prev {
            continue;
        }
        // `margin` is relative to the size of its terms: below −1e-12 is a real sign change,
        // not round-off at a point where |R| touches 1.
        if margin(t) < -MARGIN_RTOL {
            return Some(bisect_sign(margin, prev, t).0);
        }
        prev = t;
    }
    None
}

/// Bisect `[lo, hi]` (with `margin(lo) ≥ 0 > margin(hi)`) on the sign of `margin` until the
/// interval stops shrinking; returns the final `(lo, hi)`.
fn bisect_sign(margin: &dyn Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> (f64, f64) {
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if margin(mid) >= 0.0 {
            lo = mid
        } else {
            hi = mid
        }
    }
    (lo, hi)
}

fn refine_crossing(x: f64, margin: &dyn Fn(f64) -> f64) -> f64 {
    // Scale-aware and bounded: at a subnormal x, 1e-12·x is 0 and would never grow.
    let mut delta = (1e-12 * x).max(f64::MIN_POSITIVE);
    for _ in 0..24 {
        if delta > 1e-4 * x {
            break;
        }
        let (a, b) = (x - delta, x + delta);
        if margin(a) >= 0.0 && margin(b) < 0.0 {
            let (lo, hi) = bisect_sign(margin, a, b);
            return 0.5 * (lo + hi);
        }
        delta *= 4.0;
    }
    x
}

/// The limit from the roots of `p`, and the multiplicity of the crossing root (1 when none).
fn nonneg_extent_unrefined(p: &Polynomial, scale: &Polynomial) -> (Limit, usize) {
    let p = p.cancel(scale, CANCELLATION_RTOL);
    if p.is_zero() {
        return (Limit::Unbounded, 1);
    }
    let m = p.coeffs.iter().take_while(|&&c| c == 0.0).count();
    if p.coeffs[m] < 0.0 {
        return (Limit::Finite(0.0), 1);
    }
    // Divide out τ^m: the remaining polynomial is positive at 0.
    let q = Polynomial::new(p.coeffs[m..].to_vec());
    let qs = Polynomial::new(
        scale
            .coeffs
            .get(m..)
            .map(<[f64]>::to_vec)
            .unwrap_or_default(),
    );
    let roots = q.roots();
    let mut cands: Vec<(f64, usize)> = Vec::new();
    let mut near_real: Vec<f64> = roots
        .iter()
        .filter(|z| z.re > 0.0 && z.im.abs() <= 1e-3 * z.norm())
        .map(|z| z.re)
        .collect();
    near_real.sort_by(f64::total_cmp);
    // Cluster roots that agree to 1e-3 relative: a root of multiplicity k splits by about
    // ε^{1/k}, 1e-4 for a quadruple root.
    for x in near_real {
        match cands.last_mut() {
            Some((c, k)) if (x - *c).abs() <= 1e-3 * x.abs().max(*c) => {
                *c = (*c * *k as f64 + x) / (*k as f64 + 1.0);
                *k += 1;
            }
            _ => cands.push((x, 1)),
        }
    }
    for i in 0..cands.len() {
        let (x, mult) = cands[i];
        let next = cands.get(i + 1).map(|c| c.0).unwrap_or(2.0 * x + 1.0);
        let probe = 0.5 * (x + next);
        if sign_at(&q, &qs, probe) < 0 {
            return (Limit::Finite(locate_crossing(&q, x, mult)), mult);
        }
    }
    (Limit::Unbounded, 1)
}

/// Polish a root of multiplicity `mult` near `x`: Newton on the `(mult − 1)`-th derivative, where
/// the root is simple; kept only if it lands nearby.
fn locate_crossing(q: &Polynomial, x: f64, mult: usize) -> f64 {
    let simple = polish_real(q, x);
    if mult <= 1 {
        return simple;
    }
    let mut d = q.clone();
    for _ in 1..mult {
        d = d.derivative();
    }
    let polished = polish_real(&d, x);
    if (polished - x).abs() <= 1e-3 * x.abs() {
        polished
    } else {
        simple
    }
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // exact values are intended: fractions, roots at integers
mod tests {
    use super::*;

    fn p(c: &[f64]) -> Polynomial {
        Polynomial::new(c.to_vec())
    }

    #[test]
    fn aberth_agrees_with_known_roots() {
        let mut r: Vec<f64> = aberth(&p(&[6.0, -7.0, 0.0, 1.0]))
            .iter()
            .map(|z| z.re)
            .collect();
        r.sort_by(f64::total_cmp);
        for (a, b) in r.iter().zip([-3.0, 1.0, 2.0]) {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
    }

    #[test]
    fn roots_of_a_cubic() {
        // (x - 1)(x - 2)(x + 3) = x³ - 7x + 6
        let mut r: Vec<f64> = p(&[6.0, -7.0, 0.0, 1.0])
            .roots()
            .iter()
            .map(|z| z.re)
            .collect();
        r.sort_by(f64::total_cmp);
        for (a, b) in r.iter().zip([-3.0, 1.0, 2.0]) {
            assert!((a - b).abs() < 1e-14, "{a} vs {b}");
        }
    }

    /// An even polynomial, `(x² − 1/4)(x² + 4)(x² − 9)`: its companion matrix's spectrum is
    /// symmetric about 0 and nalgebra's QR cycles on it, at the capped sweeps and at 10,000
    /// alike, so the roots come from Aberth's iteration, and they are right.
    #[test]
    fn roots_of_an_even_polynomial_where_the_qr_cycles() {
        let q = p(&[-0.25, 0.0, 1.0])
            .mul(&p(&[4.0, 0.0, 1.0]))
            .mul(&p(&[-9.0, 0.0, 1.0]));
        let m = 6;
        let mut comp = DMatrix::<f64>::zeros(m, m);
        for i in 1..m {
            comp[(i, i - 1)] = 1.0;
        }
        for i in 0..m {
            comp[(i, m - 1)] = -q.coeffs()[i];
        }
        let qr = |cap| nalgebra::linalg::Schur::try_new(comp.clone(), f64::EPSILON, cap);
        assert!(qr(MAX_QR_SWEEPS_PER_ROOT * m.max(10)).is_none());
        assert!(qr(10_000).is_none());
        let roots = q.roots();
        let want = [
            Complex64::new(-3.0, 0.0),
            Complex64::new(-0.5, 0.0),
            Complex64::new(0.0, -2.0),
            Complex64::new(0.0, 2.0),
            Complex64::new(0.5, 0.0),
            Complex64::new(3.0, 0.0),
        ];
        assert_eq!(roots.len(), 6);
        for w in want {
            assert!(
                roots.iter().any(|z| (z - w).norm() < 1e-12),
                "{w} not among {roots:?}"
            );
        }
    }

    #[test]
    fn extent_simple_and_touching() {
        // 1 - τ: extent 1.
        assert_eq!(
            nonneg_extent(&p(&[1.0, -1.0]), &p(&[1.0, 1.0])),
            Limit::Finite(1.0)
        );
        // (1 - τ)² (2 - τ): touches at 1, crosses at 2.
        let q = p(&[1.0, -2.0, 1.0]).mul(&p(&[2.0, -1.0]));
        match nonneg_extent(&q, &q.abs()) {
            Limit::Finite(x) => assert!((x - 2.0).abs() < 1e-12, "{x}"),
            l => panic!("{l:?}"),
        }
        // (τ - 3)³ · (-1): positive before 3, negative after, triple root.
        let t = p(&[-3.0, 1.0]);
        let q = t.mul(&t).mul(&t);
        let q = q.add_scaled(&q, -2.0); // negate
        match nonneg_extent(&q, &q.abs()) {
            Limit::Finite(x) => assert!((x - 3.0).abs() < 1e-10, "{x}"),
            l => panic!("{l:?}"),
        }
        // 1 + τ²: unbounded; -τ: zero.
        assert_eq!(
            nonneg_extent(&p(&[1.0, 0.0, 1.0]), &p(&[1.0, 0.0, 1.0])),
            Limit::Unbounded
        );
        assert_eq!(
            nonneg_extent(&p(&[0.0, -1.0]), &p(&[0.0, 1.0])),
            Limit::Finite(0.0)
        );
    }
}
