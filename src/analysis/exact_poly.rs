//! Polynomials with exact coefficients in ℚ(√d), and the certified answer to "how far from 0
//! does `p(τ) ≥ 0` hold?" by Sturm sequences.
//!
//! Every limit the analysis reports for an exact tableau is the first sign change of such a
//! polynomial on `τ > 0` (the margin `|Q|² − |P|²` along a ray, `P·Q` at `−τ`, the numerators of
//! R's derivatives). The sign of `p` changes exactly at its roots of odd multiplicity, which are
//! the roots of the square-free *odd part* `h` of `p` (Yun's square-free decomposition, exact
//! gcds). A Sturm sequence of `h` counts its roots in any interval, so the first root is
//! isolated without a chance of missing one — tangencies (|R| touching 1), multiple roots and
//! roots at 1e-9 are just cases — and then bisected on the exact sign of `h` to relative width
//! 2⁻⁵². The reported limit is the lower end: never above the truth.
//!
//! # References
//! C. Sturm, "Mémoire sur la résolution des équations numériques", 1835;
//! D. Y. Y. Yun, "On square-free decomposition algorithms", SYMSAC 1976.

use super::Limit;
use super::isolate::IntPoly;
use super::poly::Polynomial;
use crate::scheme::exact::{Exact, rational_to_f64};
use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, Zero};
use std::cmp::Ordering;

/// A polynomial `Σ c_k x^k` with exact coefficients, in increasing powers, without trailing zeros.
#[derive(Debug, Clone, PartialEq)]
pub struct ExactPoly {
    c: Vec<Exact>,
}

impl ExactPoly {
    /// From coefficients in increasing powers (trailing zeros dropped).
    pub fn new(mut c: Vec<Exact>) -> Self {
        while c.last().is_some_and(Exact::is_zero) {
            c.pop();
        }
        Self { c }
    }

    /// The constant `v`.
    pub fn constant(v: Exact) -> Self {
        Self::new(vec![v])
    }

    /// The coefficients, increasing powers.
    pub fn coeffs(&self) -> &[Exact] {
        &self.c
    }

    /// The degree, `None` for the zero polynomial.
    pub fn degree(&self) -> Option<usize> {
        self.c.len().checked_sub(1)
    }

    /// True for the zero polynomial.
    pub fn is_zero(&self) -> bool {
        self.c.is_empty()
    }

    /// The nearest-double coefficients.
    pub fn to_float(&self) -> Polynomial {
        Polynomial::new(self.c.iter().map(Exact::to_f64).collect())
    }

    /// `self + k·other`.
    pub fn add_scaled(&self, other: &Self, k: &Exact) -> Self {
        let n = self.c.len().max(other.c.len());
        let zero = Exact::zero();
        Self::new(
            (0..n)
                .map(|i| {
                    let a = self.c.get(i).unwrap_or(&zero);
                    match other.c.get(i) {
                        Some(b) if !b.is_zero() => a + &(k * b),
                        _ => a.clone(),
                    }
                })
                .collect(),
        )
    }

    /// The product.
    pub fn mul(&self, other: &Self) -> Self {
        if self.is_zero() || other.is_zero() {
            return Self::new(vec![]);
        }
        let mut out = vec![Exact::zero(); self.c.len() + other.c.len() - 1];
        for (i, a) in self.c.iter().enumerate() {
            if a.is_zero() {
                continue;
            }
            for (j, b) in other.c.iter().enumerate() {
                if !b.is_zero() {
                    out[i + j] = &out[i + j] + &(a * b);
                }
            }
        }
        Self::new(out)
    }

    /// Every coefficient times `k`.
    pub fn scale(&self, k: &Exact) -> Self {
        Self::new(self.c.iter().map(|v| v * k).collect())
    }

    /// `p(k x)`.
    pub fn scale_argument(&self, k: &Exact) -> Self {
        let mut pow = Exact::one();
        let mut out = Vec::with_capacity(self.c.len());
        for v in &self.c {
            out.push(v * &pow);
            pow = &pow * k;
        }
        Self::new(out)
    }

    /// The derivative.
    pub fn derivative(&self) -> Self {
        Self::new(
            self.c
                .iter()
                .enumerate()
                .skip(1)
                .map(|(k, v)| v * &Exact::int(k as i64))
                .collect(),
        )
    }

    /// The value at `x`, by Horner's rule.
    pub fn eval(&self, x: &Exact) -> Exact {
        self.c
            .iter()
            .rev()
            .fold(Exact::zero(), |acc, v| &(&acc * x) + v)
    }

    /// The exact sign of `p(x)` at a rational `x`.
    pub fn sign_at(&self, x: &BigRational) -> Ordering {
        self.eval(&Exact::rational(x.clone())).sign()
    }

    /// Quotient and remainder of the division by a non-zero `d`.
    pub fn div_rem(&self, d: &Self) -> (Self, Self) {
        let dn = d.degree().expect("division by the zero polynomial");
        let lead_inv = d.c[dn].inv().expect("a non-zero leading coefficient");
        let mut r = self.c.clone();
        if r.len() <= dn {
            return (Self::new(vec![]), self.clone());
        }
        let mut q = vec![Exact::zero(); r.len() - dn];
        for k in (0..q.len()).rev() {
            let f = &r[k + dn] * &lead_inv;
            if !f.is_zero() {
                for (j, dj) in d.c.iter().enumerate() {
                    if !dj.is_zero() {
                        r[k + j] = &r[k + j] - &(&f * dj);
                    }
                }
            }
            q[k] = f;
        }
        r.truncate(dn);
        (Self::new(q), Self::new(r))
    }

    /// The polynomial divided by its leading coefficient.
    fn monic(&self) -> Self {
        match self.c.last() {
            Some(l) => self.scale(&l.inv().expect("non-zero")),
            None => self.clone(),
        }
    }

    /// The polynomial divided by the absolute value of its leading coefficient (keeps signs).
    fn unit_lead(&self) -> Self {
        match self.c.last() {
            Some(l) => self.scale(&l.abs().inv().expect("non-zero")),
            None => self.clone(),
        }
    }

    /// The monic greatest common divisor.
    pub fn gcd(&self, other: &Self) -> Self {
        let (mut a, mut b) = (self.monic(), other.monic());
        while !b.is_zero() {
            let r = a.div_rem(&b).1.monic();
            a = b;
            b = r;
        }
        a
    }

    /// The square-free polynomial whose roots are the roots of odd multiplicity of `self`
    /// (Yun's algorithm): where `self` changes sign.
    pub fn odd_part(&self) -> Self {
        if self.degree().is_none_or(|d| d == 0) {
            return Self::constant(Exact::one());
        }
        let d = self.derivative();
        let a0 = self.gcd(&d);
        let mut b = self.div_rem(&a0).0;
        let mut c = d.div_rem(&a0).0;
        let mut out = Self::constant(Exact::one());
        let mut i = 1;
        while b.degree().is_some_and(|d| d > 0) {
            let dd = c.add_scaled(&b.derivative(), &Exact::int(-1));
            let a = b.gcd(&dd);
            if i % 2 == 1 {
                out = out.mul(&a);
            }
            b = b.div_rem(&a).0;
            c = dd.div_rem(&a).0;
            i += 1;
            if i > 4096 {
                break;
            }
        }
        out.monic()
    }
}

impl ExactPoly {
    /// `p(a + b·u)` as a polynomial in u.
    pub fn compose_linear(&self, a: &Exact, b: &Exact) -> Self {
        let lin = Self::new(vec![a.clone(), b.clone()]);
        self.c.iter().rev().fold(Self::new(vec![]), |acc, v| {
            acc.mul(&lin)
                .add_scaled(&Self::constant(v.clone()), &Exact::one())
        })
    }

    /// The number of distinct real roots in `(0, ∞)`, of any multiplicity (Sturm on the
    /// square-free part).
    pub fn count_positive_roots(&self) -> usize {
        if self.degree().is_none_or(|d| d == 0) {
            return 0;
        }
        let g = self.gcd(&self.derivative());
        let h = self.div_rem(&g).0;
        if h.degree().is_none_or(|d| d == 0) {
            return 0;
        }
        let s = Sturm::new(&h);
        let at_zero = s.at(&BigRational::zero());
        // A root at 0 itself is not counted: variations drop only past it.
        at_zero.saturating_sub(s.at_infinity())
    }
}

/// The first `n` Taylor coefficients of `p/q` at 0 (`q(0) ≠ 0`), exactly.
pub fn series_quotient_exact(p: &ExactPoly, q: &ExactPoly, n: usize) -> Vec<Exact> {
    let q0 = q.c[0].inv().expect("q(0) ≠ 0");
    let mut r: Vec<Exact> = Vec::with_capacity(n);
    for k in 0..n {
        let mut v = p.c.get(k).cloned().unwrap_or_else(Exact::zero);
        for j in 1..=k.min(q.c.len().saturating_sub(1)) {
            if !q.c[j].is_zero() {
                v = &v - &(&q.c[j] * &r[k - j]);
            }
        }
        r.push(&v * &q0);
    }
    r
}

/// The Sturm sequence of a square-free polynomial: `S₀ = h`, `S₁ = h'`, `S_{k+1} = −rem(S_{k−1}, S_k)`,
/// each scaled by a positive constant.
struct Sturm {
    seq: Vec<ExactPoly>,
    /// For rational coefficients, positive integer multiples of `seq` (same signs).
    ints: Vec<Option<IntPoly>>,
}

/// A positive integer multiple of a polynomial with rational coefficients (the same signs
/// everywhere), whose sign at a rational comes by homogeneous Horner in integers without the
/// gcd that every step of a rational Horner takes.
fn integer_multiple(p: &ExactPoly) -> Option<IntPoly> {
    let r: Vec<BigRational> =
        p.c.iter()
            .map(|v| v.as_rational().cloned())
            .collect::<Option<_>>()?;
    Some(IntPoly::from_rationals(&r))
}

/// The exact sign of `p` at `x`, through its integer multiple when there is one.
fn sign_with(p: &ExactPoly, int: Option<&IntPoly>, x: &BigRational) -> Ordering {
    match int {
        Some(i) => i.sign_at(x),
        None => p.sign_at(x),
    }
}

impl Sturm {
    fn new(h: &ExactPoly) -> Self {
        let mut seq = vec![h.unit_lead(), h.derivative().unit_lead()];
        while let [.., a, b] = seq.as_slice() {
            if b.degree().is_none_or(|d| d == 0) {
                break;
            }
            let r = a.div_rem(b).1;
            if r.is_zero() {
                break;
            }
            seq.push(r.scale(&Exact::int(-1)).unit_lead());
        }
        let ints = seq.iter().map(integer_multiple).collect();
        Self { seq, ints }
    }

    fn variations(signs: impl Iterator<Item = Ordering>) -> usize {
        let mut last = Ordering::Equal;
        let mut n = 0;
        for s in signs.filter(|s| *s != Ordering::Equal) {
            if last != Ordering::Equal && s != last {
                n += 1;
            }
            last = s;
        }
        n
    }

    /// Sign variations at `x`.
    fn at(&self, x: &BigRational) -> usize {
        Self::variations(
            self.seq
                .iter()
                .zip(&self.ints)
                .map(|(p, i)| sign_with(p, i.as_ref(), x)),
        )
    }

    /// Sign variations at +∞ (the signs of the leading coefficients).
    fn at_infinity(&self) -> usize {
        Self::variations(
            self.seq
                .iter()
                .map(|p| p.c.last().map_or(Ordering::Equal, Exact::sign)),
        )
    }
}

/// Where `p ≥ 0` ends on `τ ≥ 0`: the exact first sign change lies in `[lo, hi]`
/// (`lo = hi = 0` when p is negative right after 0).
#[derive(Debug, Clone, PartialEq)]
pub enum Extent {
    /// `p ≥ 0` on the whole half-line.
    Unbounded,
    /// The first sign change lies in `[lo, hi]`, with `hi − lo ≤ 2⁻⁵² lo`.
    Finite {
        /// A lower bound (the reported limit).
        lo: BigRational,
        /// An upper bound.
        hi: BigRational,
    },
}

impl Extent {
    /// The limit as a double rounded *down*: never above the exact value.
    pub fn limit(&self) -> Limit {
        match self {
            Extent::Unbounded => Limit::Unbounded,
            Extent::Finite { lo, .. } => Limit::Finite(floor_f64(lo)),
        }
    }

    /// The smaller of two extents (each end the smaller of the two).
    pub fn min(self, other: Extent) -> Extent {
        match (self, other) {
            (Extent::Unbounded, e) | (e, Extent::Unbounded) => e,
            (Extent::Finite { lo: a, hi: b }, Extent::Finite { lo: c, hi: d }) => Extent::Finite {
                lo: a.min(c),
                hi: b.min(d),
            },
        }
    }

    /// The extent of `√τ`: the ends rounded outwards to doubles whose squares bracket them.
    pub fn sqrt(self) -> Extent {
        let Extent::Finite { lo, hi } = self else {
            return self;
        };
        let square = |f: f64| BigRational::from_float(f).map(|x| &x * &x);
        let mut a = rational_to_f64(&lo).sqrt();
        while a > 0.0 && square(a).is_none_or(|x| x > lo) {
            a = a.next_down();
        }
        let mut b = rational_to_f64(&hi).sqrt();
        while square(b).is_some_and(|x| x < hi) {
            b = b.next_up();
        }
        let lo_root = BigRational::from_float(a.max(0.0)).unwrap_or_else(BigRational::zero);
        // √hi ≤ max(hi, 1) when the double overflows.
        let hi_root = BigRational::from_float(b).unwrap_or_else(|| hi.max(BigRational::one()));
        Extent::Finite {
            lo: lo_root,
            hi: hi_root,
        }
    }

    /// The extent in units scaled by `1/k` (`k > 0`): for a ray through λ with τ in units of 1/|λ|.
    pub fn scaled(self, k: &BigRational) -> Self {
        match self {
            Extent::Unbounded => Extent::Unbounded,
            Extent::Finite { lo, hi } => Extent::Finite {
                lo: lo * k,
                hi: hi * k,
            },
        }
    }
}

/// The largest double `≤ x` (for `x ≥ 0`).
pub fn floor_f64(x: &BigRational) -> f64 {
    let mut f = rational_to_f64(x);
    for _ in 0..4 {
        match BigRational::from_float(f) {
            Some(e) if &e > x => f = f.next_down(),
            _ => break,
        }
    }
    f.max(0.0)
}

/// The largest double `≥ x`'s neighbour below is ≤ x: the smallest double `≥ x`.
pub fn ceil_f64(x: &BigRational) -> f64 {
    let mut f = rational_to_f64(x);
    for _ in 0..4 {
        match BigRational::from_float(f) {
            Some(e) if &e < x => f = f.next_up(),
            _ => break,
        }
    }
    f
}

fn two() -> BigRational {
    BigRational::from_integer(BigInt::from(2))
}

/// The largest `T` with `p(τ) ≥ 0` on `[0, T]`, certified: see the module documentation.
///
/// ```
/// # use stepwise::analysis::exact_poly::{ExactPoly, Extent, first_sign_change};
/// # use stepwise::scheme::exact::Exact;
/// // (1 − τ)²(2 − τ): touches 0 at 1, changes sign at 2.
/// let p = ExactPoly::new(vec![Exact::int(2), Exact::int(-5), Exact::int(4), Exact::int(-1)]);
/// assert_eq!(first_sign_change(&p).limit(), stepwise::analysis::Limit::Finite(2.0));
/// ```
pub fn first_sign_change(p: &ExactPoly) -> Extent {
    if p.is_zero() {
        return Extent::Unbounded;
    }
    let zero = BigRational::zero();
    let k = p.c.iter().take_while(|v| v.is_zero()).count();
    if p.c[k].sign() == Ordering::Less {
        return Extent::Finite {
            lo: zero.clone(),
            hi: zero,
        };
    }
    let p0 = ExactPoly::new(p.c[k..].to_vec());
    let h = p0.odd_part();
    if h.degree().is_none_or(|d| d == 0) {
        return Extent::Unbounded;
    }
    let sturm = Sturm::new(&h);
    let at_zero = sturm.at(&zero);
    if at_zero == sturm.at_infinity() {
        return Extent::Unbounded;
    }
    // Roots in (0, x].
    let count = |x: &BigRational| at_zero - sturm.at(x);
    // A power of two with a root below it and none below half of it.
    let mut hi = BigRational::one();
    if count(&hi) == 0 {
        for _ in 0..4096 {
            hi = &hi * two();
            if count(&hi) > 0 {
                break;
            }
        }
    } else {
        for _ in 0..4096 {
            let half = &hi / two();
            if count(&half) == 0 {
                break;
            }
            hi = half;
        }
    }
    let mut lo = &hi / two();
    // Isolate the first root: (lo, hi] holds exactly one.
    for _ in 0..256 {
        if count(&hi) == 1 {
            break;
        }
        let mid = (&lo + &hi) / two();
        if count(&mid) >= 1 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    // Then bisect on the sign of h, which differs at the two ends of an isolating interval:
    // first in floating point, confirmed by exact signs a few ulps either side (two exact
    // evaluations instead of fifty), and exactly where that confirmation fails.
    let h_int = integer_multiple(&h);
    let sign = |x: &BigRational| sign_with(&h, h_int.as_ref(), x);
    let s_lo = sign(&lo);
    if let Some(tight) = float_bracket(&h, &lo, &hi, s_lo, &sign) {
        return tight;
    }
    bisect_bracket(lo, hi, s_lo, &sign)
}

/// Bisect `(lo, hi]`, which holds the only sign change of a polynomial whose exact sign is
/// `sign` (`s_lo` at `lo`), to relative width 2⁻⁵³, then take the largest double left of the
/// change as the lower end (a double may be the root itself: limits such as 2 or 1 are exact).
pub(crate) fn bisect_bracket(
    mut lo: BigRational,
    mut hi: BigRational,
    s_lo: Ordering,
    sign: &dyn Fn(&BigRational) -> Ordering,
) -> Extent {
    let tol = BigRational::new(BigInt::one(), BigInt::one() << 53usize);
    for _ in 0..2048 {
        if &hi - &lo <= &lo * &tol {
            break;
        }
        let mid = (&lo + &hi) / two();
        match sign(&mid) {
            Ordering::Equal => {
                return Extent::Finite {
                    lo: mid.clone(),
                    hi: mid,
                };
            }
            s if s == s_lo => lo = mid,
            _ => hi = mid,
        }
    }
    // The doubles inside [lo, hi]: one may be the root itself (limits such as 2 or 1 are
    // exact), and the largest one left of the root is the best lower bound.
    let mut f = ceil_f64(&lo);
    for _ in 0..8 {
        let Some(x) = BigRational::from_float(f) else {
            break;
        };
        if x > hi {
            break;
        }
        match sign(&x) {
            Ordering::Equal => {
                return Extent::Finite {
                    lo: x.clone(),
                    hi: x,
                };
            }
            s if s == s_lo => lo = x,
            _ => {
                hi = x;
                break;
            }
        }
        f = f.next_up();
    }
    Extent::Finite { lo, hi }
}

/// A bracket of the single root of `h` in `(lo, hi]` a few ulps wide, from a floating-point
/// bisection confirmed by exact signs; `None` when the floats cannot confirm one.
fn float_bracket(
    h: &ExactPoly,
    lo: &BigRational,
    hi: &BigRational,
    s_lo: Ordering,
    sign: &dyn Fn(&BigRational) -> Ordering,
) -> Option<Extent> {
    let hf = h.to_float();
    let (mut a, mut b) = (ceil_f64(lo), floor_f64(hi));
    if !(a < b && a.is_finite() && b.is_finite()) {
        return None;
    }
    let fa_sign = hf.eval(a) > 0.0;
    for _ in 0..1100 {
        let m = 0.5 * (a + b);
        if m <= a || m >= b {
            break;
        }
        if (hf.eval(m) > 0.0) == fa_sign {
            a = m;
        } else {
            b = m;
        }
    }
    let x = a;
    for ulps in [1u32, 8, 256] {
        let (mut l, mut u) = (x, x);
        for _ in 0..ulps {
            l = l.next_down();
            u = u.next_up();
        }
        let (Some(lr), Some(ur)) = (BigRational::from_float(l), BigRational::from_float(u)) else {
            return None;
        };
        if &lr < lo || &ur > hi {
            return None;
        }
        let (sl, su) = (sign(&lr), sign(&ur));
        if sl == s_lo && su != s_lo {
            if su == Ordering::Equal {
                return Some(Extent::Finite {
                    lo: ur.clone(),
                    hi: ur,
                });
            }
            // The largest double left of the root is the best lower bound: walk up to it.
            let mut lo_best = lr;
            let mut f = l.next_up();
            while f < u {
                let fr = BigRational::from_float(f)?;
                match sign(&fr) {
                    Ordering::Equal => {
                        return Some(Extent::Finite {
                            lo: fr.clone(),
                            hi: fr,
                        });
                    }
                    sg if sg == s_lo => lo_best = fr,
                    _ => {
                        return Some(Extent::Finite {
                            lo: lo_best,
                            hi: fr,
                        });
                    }
                }
                f = f.next_up();
                if ulps > 8 {
                    break;
                }
            }
            return Some(Extent::Finite {
                lo: lo_best,
                hi: ur,
            });
        }
    }
    None
}

/// `p(x + a)` (a Taylor shift), exactly.
pub fn shift_argument(p: &ExactPoly, a: &BigRational) -> ExactPoly {
    let a = Exact::rational(a.clone());
    let x_plus_a = ExactPoly::new(vec![a, Exact::one()]);
    p.c.iter().rev().fold(ExactPoly::new(vec![]), |acc, v| {
        acc.mul(&x_plus_a)
            .add_scaled(&ExactPoly::constant(v.clone()), &Exact::one())
    })
}

/// The number of distinct real roots of a square-free `h` in `(a, b]` (for tests and checks).
pub fn count_roots(h: &ExactPoly, a: &BigRational, b: &BigRational) -> usize {
    let s = Sturm::new(h);
    s.at(a).saturating_sub(s.at(b))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(c: &[i64]) -> ExactPoly {
        ExactPoly::new(c.iter().map(|&v| Exact::int(v)).collect())
    }

    #[test]
    fn odd_part_and_extents() {
        // (τ − 1)² (τ − 3)³ (τ − 5): sign changes at 3 and 5 only.
        let t1 = p(&[-1, 1]);
        let t3 = p(&[-3, 1]);
        let t5 = p(&[-5, 1]);
        let q = t1.mul(&t1).mul(&t3).mul(&t3).mul(&t3).mul(&t5);
        assert_eq!(q.odd_part(), t3.mul(&t5));
        // q(0) = 1·(−27)·(−5) > 0: q ≥ 0 up to 3 (through the touching root 1); −q < 0 at once.
        let neg = q.scale(&Exact::int(-1));
        assert_eq!(first_sign_change(&q).limit(), Limit::Finite(3.0));
        assert_eq!(first_sign_change(&neg).limit(), Limit::Finite(0.0));
        assert_eq!(first_sign_change(&p(&[1, 0, 1])), Extent::Unbounded);
        // A tiny root: 1e-30 − τ.
        let tiny = ExactPoly::new(vec![
            Exact::rational(BigRational::new(1.into(), BigInt::from(10).pow(30))),
            Exact::int(-1),
        ]);
        match first_sign_change(&tiny).limit() {
            Limit::Finite(x) => assert!(x <= 1e-30 && x > 1e-30 * (1.0 - 1e-15), "{x}"),
            l => panic!("{l:?}"),
        }
        assert_eq!(
            count_roots(&t3.mul(&t5), &BigRational::zero(), &two().pow(3)),
            2
        );
    }
}
