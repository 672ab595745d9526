//! Certified first sign changes of integer polynomials of any degree: the exact isolation behind
//! every limit of a many-stage method (margin degree above
//! [`MAX_EXACT_MARGIN_DEGREE`](super::MAX_EXACT_MARGIN_DEGREE), where Sturm sequences over ℚ
//! grow too large).
//!
//! The sign of `f` changes exactly at its roots of odd multiplicity, the roots of its *odd part*
//! (Yun's square-free decomposition). Here the gcds are computed modulo word-sized primes and
//! lifted by the Chinese remainder theorem (Brown), and every lifted factor is confirmed by an
//! exact division over ℤ, so the odd part is exact. Its first positive root is isolated by
//! Descartes' rule of signs with bisection (Vincent–Collins–Akritas): the number of sign
//! variations of `(1 + y)ⁿ q(1/(1 + y))` bounds the roots of q in (0, 1) and equals it when it is
//! 0 or 1, so no root is missed. The isolating interval is then bisected on the exact sign of the
//! odd part to relative width 2⁻⁵², and the reported limit is its lower end: never above the
//! truth. Touching points (Chebyshev methods touch |R| = 1 at s − 1 interior points) are even
//! roots, which the odd part does not have, so they are no special case.
//!
//! # References
//! W. S. Brown, "On Euclid's algorithm and the computation of polynomial greatest common
//! divisors", J. ACM 18 (1971); D. Y. Y. Yun, "On square-free decomposition algorithms", SYMSAC
//! 1976; G. E. Collins and A. G. Akritas, "Polynomial real root isolation using Descartes' rule
//! of signs", SYMSAC 1976.

use super::exact_poly::{Extent, bisect_bracket};
use crate::scheme::exact::gcd_big;
use num_bigint::BigInt;
use num_integer::Integer;
use num_rational::BigRational;
use num_traits::{One, Signed, ToPrimitive, Zero};
use std::cmp::Ordering;

/// A polynomial with integer coefficients, increasing powers, without trailing zeros.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct IntPoly {
    c: Vec<BigInt>,
}

impl IntPoly {
    /// From coefficients in increasing powers (trailing zeros dropped).
    pub fn new(mut c: Vec<BigInt>) -> Self {
        while c.last().is_some_and(Zero::is_zero) {
            c.pop();
        }
        Self { c }
    }

    /// A positive multiple of a rational polynomial, with coprime integer coefficients: the
    /// same roots and the same signs.
    pub fn from_rationals(r: &[BigRational]) -> Self {
        // lcm(l, d) = l·d/gcd(d, l mod d): the remainder first, the binary gcd on small numbers.
        let l = r.iter().fold(BigInt::one(), |l, v| {
            let d = v.denom();
            let g = gcd_big(d, &(&l % d));
            l / g * d
        });
        Self::new(r.iter().map(|v| v.numer() * (&l / v.denom())).collect()).primitive()
    }

    /// The coefficients, increasing powers.
    pub fn coeffs(&self) -> &[BigInt] {
        &self.c
    }

    /// The degree, `None` for the zero polynomial.
    pub fn degree(&self) -> Option<usize> {
        self.c.len().checked_sub(1)
    }

    fn one() -> Self {
        Self::new(vec![BigInt::one()])
    }

    /// Divided by the (positive) gcd of its coefficients.
    fn primitive(&self) -> Self {
        // Smallest coefficients first, remainders before each binary gcd, and a stop at 1 (the
        // usual case): the content of a polynomial with thousand-bit coefficients costs little.
        let mut order: Vec<&BigInt> = self.c.iter().filter(|v| !v.is_zero()).collect();
        order.sort_by_key(|v| v.bits());
        let mut g = BigInt::zero();
        for v in order {
            g = if g.is_zero() {
                v.abs()
            } else {
                gcd_big(&g, &(v % &g))
            };
            if g.is_one() {
                return self.clone();
            }
        }
        if g.is_zero() || g.is_one() {
            return self.clone();
        }
        Self::new(self.c.iter().map(|v| v / &g).collect())
    }

    fn derivative(&self) -> Self {
        Self::new(
            self.c
                .iter()
                .enumerate()
                .skip(1)
                .map(|(k, v)| v * BigInt::from(k))
                .collect(),
        )
    }

    /// The product.
    pub fn mul(&self, other: &Self) -> Self {
        if self.c.is_empty() || other.c.is_empty() {
            return Self::new(vec![]);
        }
        let mut out = vec![BigInt::zero(); self.c.len() + other.c.len() - 1];
        for (i, a) in self.c.iter().enumerate() {
            if a.is_zero() {
                continue;
            }
            for (j, b) in other.c.iter().enumerate() {
                if !b.is_zero() {
                    out[i + j] += a * b;
                }
            }
        }
        Self::new(out)
    }

    /// `self + k·other`.
    pub fn add_scaled(&self, other: &Self, k: &BigInt) -> Self {
        let n = self.c.len().max(other.c.len());
        Self::new(
            (0..n)
                .map(|i| {
                    let a = self.c.get(i).cloned().unwrap_or_default();
                    match other.c.get(i) {
                        Some(b) => a + k * b,
                        None => a,
                    }
                })
                .collect(),
        )
    }

    /// The exact sign of `p(x)`, by Horner's rule on `x = a/b` cleared of denominators.
    ///
    /// A floating-point Horner evaluation with a rigorous error bound decides first
    /// ([`Self::float_sign_at`]); the exact evaluation runs only when that bound does not
    /// separate the value from 0 (near a root), so the answer is always the exact sign.
    pub fn sign_at(&self, x: &BigRational) -> Ordering {
        match self.float_sign_at(x) {
            Some(s) => s,
            None => self.exact_sign_at(x),
        }
    }

    /// The sign of `p(x)` when a floating-point evaluation decides it, else `None`.
    ///
    /// The coefficients, scaled by one power of two so that the largest is about 2⁹⁰⁰, are
    /// rounded to doubles (relative error ≤ 2⁻⁵², from their leading 64 bits), x to its nearest
    /// double (≤ 2⁻⁵³), and p is evaluated by Horner's rule together with `Σ|c_i||x|^i`. The
    /// three errors (coefficients, x, Horner: Higham, *Accuracy and Stability of Numerical
    /// Algorithms*, §5.1) total less than `(3n + 3)·2⁻⁵³·Σ|c_i||x|^i` for n coefficients; the
    /// sign is reported only when the computed value exceeds `(8n + 16)·2⁻⁵³` times that sum
    /// (plus an absolute allowance for underflow). `None` near a root, for x beyond 2^±64, and
    /// when a non-zero coefficient is 2¹⁸⁰⁰ times smaller than the largest (it would vanish in
    /// the scaling).
    pub fn float_sign_at(&self, x: &BigRational) -> Option<Ordering> {
        let n = self.c.len();
        let top = self.c.iter().map(BigInt::bits).max()? as i64;
        let shift = top - 900;
        let xf = crate::scheme::exact::rational_to_f64(x);
        let size = xf.abs();
        if !(xf == 0.0 || (size >= 2f64.powi(-64) && size <= 2f64.powi(64))) {
            return None;
        }
        let (mut acc, mut mag) = (0.0f64, 0.0f64);
        for v in self.c.iter().rev() {
            let c = scaled_to_f64(v, shift)?;
            acc = acc * xf + c;
            mag = mag * size + c.abs();
        }
        if !(acc.is_finite() && mag.is_finite()) {
            return None;
        }
        let tiny = f64::from_bits(1);
        let bound = mag * ((8 * n + 16) as f64 * f64::EPSILON / 2.0) + (4 * n) as f64 * tiny;
        if acc > bound {
            Some(Ordering::Greater)
        } else if acc < -bound {
            Some(Ordering::Less)
        } else {
            None
        }
    }

    /// The exact sign of `p(x)` by homogeneous Horner in integers.
    fn exact_sign_at(&self, x: &BigRational) -> Ordering {
        let (a, b) = (x.numer(), x.denom());
        let Some(last) = self.c.last() else {
            return Ordering::Equal;
        };
        // Σ c_i a^i b^{n−i} has the sign of p(a/b) (b > 0).
        let mut acc = last.clone();
        let mut bpow = BigInt::one();
        for v in self.c.iter().rev().skip(1) {
            bpow *= b;
            acc = acc * a + v * &bpow;
        }
        acc.sign_ordering()
    }

    /// `self / d` when d divides self exactly over ℤ.
    fn div_exact(&self, d: &Self) -> Option<Self> {
        let dn = d.c.len().checked_sub(1)?;
        if self.c.len() < d.c.len() {
            return self.c.is_empty().then(|| self.clone());
        }
        let lead = &d.c[dn];
        let mut r = self.c.clone();
        let mut q = vec![BigInt::zero(); r.len() - dn];
        for k in (0..q.len()).rev() {
            let (f, rem) = r[k + dn].div_rem(lead);
            if !rem.is_zero() {
                return None;
            }
            if !f.is_zero() {
                for (j, dj) in d.c.iter().enumerate() {
                    if !dj.is_zero() {
                        r[k + j] -= &f * dj;
                    }
                }
            }
            q[k] = f;
        }
        r[..dn].iter().all(Zero::is_zero).then(|| Self::new(q))
    }

    /// The primitive greatest common divisor (positive leading coefficient), by modular gcds
    /// lifted with the Chinese remainder theorem and confirmed by exact division; `None` when
    /// the lift does not settle within Mignotte's coefficient bound (it always should).
    pub fn gcd(&self, other: &Self) -> Option<Self> {
        if other.c.is_empty() {
            return Some(self.primitive().positive_lead());
        }
        if self.c.is_empty() {
            return Some(other.primitive().positive_lead());
        }
        if self.c.len() == 1 || other.c.len() == 1 || self.coprime_mod_one_prime(other) {
            return Some(Self::one());
        }
        let (f, g) = (self.primitive(), other.primitive());
        let (lf, lg) = (f.c.last().expect("non-zero"), g.c.last().expect("non-zero"));
        let lc = gcd_big(lf, lg);
        // Mignotte: a factor's coefficients, scaled to leading coefficient lc, stay below
        // lc·2^deg·‖f‖; the modulus must exceed twice that.
        let norm_bits = |p: &Self| p.c.iter().map(|v| v.bits()).max().unwrap_or(0);
        let deg = f.c.len().min(g.c.len()) as u64;
        let cap =
            lc.bits() + deg + norm_bits(&f).min(norm_bits(&g)) + 64 + (deg as f64).log2() as u64;
        // Coefficients of lc·h/lc(h) in symmetric residues modulo the product of the primes
        // so far; once a prime changes none of them, the candidate is tested by exact division.
        let mut acc: Option<(usize, Vec<BigInt>, BigInt)> = None;
        for p in Primes::new() {
            if reduce(lf, p) == 0 || reduce(lg, p) == 0 {
                continue;
            }
            let h = gcd_mod(&f.reduce(p), &g.reduce(p), p);
            let d = h.len() - 1;
            if d == 0 {
                return Some(Self::one());
            }
            let lcp = reduce(&lc, p);
            let h: Vec<u64> = h.iter().map(|&v| mul_mod(v, lcp, p)).collect();
            let settled = match &mut acc {
                Some((deg, ..)) if d > *deg => continue, // an unlucky prime
                Some((deg, coeffs, modulus)) if d == *deg => !crt_step(coeffs, modulus, &h, p),
                _ => {
                    let sym = |v: u64| {
                        if v > p / 2 {
                            BigInt::from(v) - BigInt::from(p)
                        } else {
                            BigInt::from(v)
                        }
                    };
                    acc = Some((d, h.iter().map(|&v| sym(v)).collect(), p.into()));
                    false
                }
            };
            let (_, coeffs, modulus) = acc.as_ref().expect("set above");
            if settled {
                let cand = Self::new(coeffs.clone()).primitive().positive_lead();
                if f.div_exact(&cand).is_some() && g.div_exact(&cand).is_some() {
                    return Some(cand);
                }
            }
            if modulus.bits() > 2 * cap + 2 {
                return None;
            }
        }
        None
    }

    /// True when the gcd modulo the first prime that divides neither leading coefficient is a
    /// constant: then the polynomials are coprime over ℚ (a common factor h of degree ≥ 1 would
    /// divide both modulo p with its degree kept, as p does not divide h's leading coefficient,
    /// a divisor of theirs). Decides the usual case (`gcd(f, f')` of a square-free f) without
    /// the contents, whose gcds on thousand-bit coefficients cost more than the rest.
    fn coprime_mod_one_prime(&self, other: &Self) -> bool {
        let (lf, lg) = (self.c.last(), other.c.last());
        let Some(p) = Primes::new().take(8).find(|&p| {
            lf.is_some_and(|v| reduce(v, p) != 0) && lg.is_some_and(|v| reduce(v, p) != 0)
        }) else {
            return false;
        };
        gcd_mod(&self.reduce(p), &other.reduce(p), p).len() == 1
    }

    fn positive_lead(self) -> Self {
        if self.c.last().is_some_and(Signed::is_negative) {
            Self::new(self.c.into_iter().map(|v| -v).collect())
        } else {
            self
        }
    }

    fn reduce(&self, p: u64) -> Vec<u64> {
        let mut v: Vec<u64> = self.c.iter().map(|c| reduce(c, p)).collect();
        while v.last() == Some(&0) {
            v.pop();
        }
        v
    }

    /// The square-free polynomial whose roots are the roots of odd multiplicity of `self`
    /// (Yun's algorithm with modular gcds): where `self` changes sign. `None` if a gcd did not
    /// settle.
    pub fn odd_part(&self) -> Option<Self> {
        let f = self.primitive();
        if f.c.len() <= 1 {
            return Some(Self::one());
        }
        let fp = f.derivative();
        let g = f.gcd(&fp)?;
        if g.c.len() == 1 {
            return Some(f);
        }
        let mut b = f.div_exact(&g)?;
        let c = fp.div_exact(&g)?;
        let mut d = c.add_scaled(&b.derivative(), &BigInt::from(-1));
        let mut out = Self::one();
        let mut i = 1usize;
        while b.c.len() > 1 {
            let a = b.gcd(&d)?;
            if i % 2 == 1 {
                out = out.mul(&a);
            }
            b = b.div_exact(&a)?;
            let c = d.div_exact(&a)?;
            d = c.add_scaled(&b.derivative(), &BigInt::from(-1));
            i += 1;
            if i > 4096 {
                return None;
            }
        }
        Some(out.primitive())
    }
}

/// `v·2^(−shift)` as a double with relative error at most 2⁻⁵² (its leading 64 bits, rounded),
/// for `v·2^(−shift)` of at most 2⁹⁰⁰; `None` when a non-zero value is below 2⁻⁹⁰⁰ (it would
/// lose its relative accuracy to underflow).
fn scaled_to_f64(v: &BigInt, shift: i64) -> Option<f64> {
    if v.is_zero() {
        return Some(0.0);
    }
    let bits = v.bits() as i64;
    let drop = (bits - 64).max(0);
    let e = drop - shift;
    if bits - shift < -900 || bits - shift > 901 {
        return None;
    }
    let lead = (v.magnitude() >> drop as usize).to_u64()? as f64;
    // 2^e exactly (a normal double: −964 ≤ e ≤ 900).
    let pow = f64::from_bits(((e + 1023) as u64) << 52);
    Some(if v.is_negative() {
        -lead * pow
    } else {
        lead * pow
    })
}

trait SignOrdering {
    fn sign_ordering(&self) -> Ordering;
}

impl SignOrdering for BigInt {
    fn sign_ordering(&self) -> Ordering {
        self.cmp(&BigInt::zero())
    }
}

// ---- Arithmetic modulo word-sized primes.

fn mul_mod(a: u64, b: u64, p: u64) -> u64 {
    ((u128::from(a) * u128::from(b)) % u128::from(p)) as u64
}

fn pow_mod(mut a: u64, mut e: u64, p: u64) -> u64 {
    let mut r = 1u64;
    while e > 0 {
        if e & 1 == 1 {
            r = mul_mod(r, a, p);
        }
        a = mul_mod(a, a, p);
        e >>= 1;
    }
    r
}

fn reduce(c: &BigInt, p: u64) -> u64 {
    let r = (c.magnitude() % p).to_u64().expect("below p");
    if c.is_negative() && r != 0 { p - r } else { r }
}

/// Deterministic Miller–Rabin for 64-bit n (the first twelve prime bases suffice).
fn is_prime(n: u64) -> bool {
    if n < 2 {
        return false;
    }
    const BASES: [u64; 12] = [2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37];
    for p in BASES {
        if n.is_multiple_of(p) {
            return n == p;
        }
    }
    let (mut d, mut r) = (n - 1, 0);
    while d.is_multiple_of(2) {
        d /= 2;
        r += 1;
    }
    'bases: for a in BASES {
        let mut x = pow_mod(a, d, n);
        if x == 1 || x == n - 1 {
            continue;
        }
        for _ in 1..r {
            x = mul_mod(x, x, n);
            if x == n - 1 {
                continue 'bases;
            }
        }
        return false;
    }
    true
}

/// The primes below 2⁶², descending.
struct Primes {
    next: u64,
}

impl Primes {
    fn new() -> Self {
        Self {
            next: (1u64 << 62) - 1,
        }
    }
}

impl Iterator for Primes {
    type Item = u64;
    fn next(&mut self) -> Option<u64> {
        while self.next > 3 {
            let n = self.next;
            self.next -= 2;
            if is_prime(n) {
                return Some(n);
            }
        }
        None
    }
}

/// The monic gcd of two polynomials over ℤ/p (coefficients increasing, trimmed).
fn gcd_mod(a: &[u64], b: &[u64], p: u64) -> Vec<u64> {
    let (mut a, mut b) = (a.to_vec(), b.to_vec());
    while !b.is_empty() {
        let inv = pow_mod(*b.last().expect("non-empty"), p - 2, p);
        while a.len() >= b.len() {
            let f = mul_mod(*a.last().expect("non-empty"), inv, p);
            let shift = a.len() - b.len();
            for (j, &bj) in b.iter().enumerate() {
                let t = mul_mod(f, bj, p);
                let x = &mut a[shift + j];
                *x = if *x >= t { *x - t } else { *x + p - t };
            }
            while a.last() == Some(&0) {
                a.pop();
            }
            if a.is_empty() {
                break;
            }
        }
        std::mem::swap(&mut a, &mut b);
    }
    let inv = pow_mod(*a.last().expect("a ≠ 0"), p - 2, p);
    a.iter().map(|&v| mul_mod(v, inv, p)).collect()
}

/// One Chinese-remainder step on symmetric residues modulo `m` (|c| ≤ m/2) with new residues
/// modulo p; true when some coefficient changed.
fn crt_step(coeffs: &mut [BigInt], m: &mut BigInt, h: &[u64], p: u64) -> bool {
    let m_inv = pow_mod(reduce(m, p), p - 2, p);
    let mut changed = false;
    for (c, &r) in coeffs.iter_mut().zip(h) {
        let diff = (r + p - reduce(c, p)) % p;
        let t = mul_mod(diff, m_inv, p);
        if t != 0 {
            changed = true;
            let t = if t > p / 2 {
                BigInt::from(t) - BigInt::from(p)
            } else {
                BigInt::from(t)
            };
            *c += &*m * t;
        }
    }
    *m *= BigInt::from(p);
    changed
}

// ---- Descartes' rule of signs with bisection.

fn variations(c: &[BigInt]) -> usize {
    let mut last = Ordering::Equal;
    let mut n = 0;
    for s in c.iter().map(SignOrdering::sign_ordering) {
        if s != Ordering::Equal {
            if last != Ordering::Equal && s != last {
                n += 1;
            }
            last = s;
        }
    }
    n
}

/// `q(y + 1)` in place (O(n²) additions).
fn shift_one(q: &mut [BigInt]) {
    let n = q.len();
    for i in 0..n.saturating_sub(1) {
        for j in (i..n - 1).rev() {
            let (lo, hi) = q.split_at_mut(j + 1);
            lo[j] += &hi[0];
        }
    }
}

/// An upper bound on the number of roots of q in (0, 1), exact when 0 or 1.
fn descartes(q: &[BigInt]) -> usize {
    if variations(q) == 0 {
        return 0; // no positive root at all
    }
    let mut t: Vec<BigInt> = q.iter().rev().cloned().collect();
    shift_one(&mut t);
    variations(&t)
}

/// `2ⁿ q(y/2)`, divided by the largest common power of two.
fn half(q: &[BigInt]) -> Vec<BigInt> {
    let n = q.len() - 1;
    let mut out: Vec<BigInt> = q.iter().enumerate().map(|(i, v)| v << (n - i)).collect();
    let tz = out
        .iter()
        .filter_map(BigInt::trailing_zeros)
        .min()
        .unwrap_or(0);
    if tz > 0 {
        for v in &mut out {
            *v >>= tz;
        }
    }
    out
}

/// The first positive root of a square-free polynomial.
enum Leftmost {
    /// No positive root.
    None,
    /// Exactly this rational.
    Exact(BigRational),
    /// The only root in `(lo, hi)`.
    Between(BigRational, BigRational),
}

fn pow2(k: i64) -> BigRational {
    if k >= 0 {
        BigRational::from_integer(BigInt::one() << (k as usize))
    } else {
        BigRational::new(BigInt::one(), BigInt::one() << ((-k) as usize))
    }
}

/// The first root of the square-free `u` (u(0) ≠ 0) on `(0, ∞)`; `None` past the depth cap.
fn leftmost_positive_root(u: &IntPoly) -> Option<Leftmost> {
    let n = u.c.len() - 1;
    let lead_bits = u.c[n].bits() as i64;
    // Fujiwara: every root has |z| < 2 max_i |c_{n−i}/c_n|^{1/i} < 2^k.
    let k = 1
        + (1..=n)
            .filter(|&i| !u.c[n - i].is_zero())
            .map(|i| {
                let e = u.c[n - i].bits() as i64 - lead_bits + 1;
                -((-e).div_euclid(i as i64))
            })
            .max()
            .unwrap_or(0);
    // q(x) = u(2^k x), integer: roots in (0, 1).
    let q: Vec<BigInt> =
        u.c.iter()
            .enumerate()
            .map(|(i, v)| {
                if k >= 0 {
                    v << (k as usize * i)
                } else {
                    v << ((-k) as usize * (n - i))
                }
            })
            .collect();
    enum Node {
        Interval(Vec<BigInt>, BigInt, u32),
        Root(BigInt, u32),
    }
    let at = |c: &BigInt, d: u32| BigRational::from_integer(c.clone()) * pow2(k - i64::from(d));
    let mut stack = vec![Node::Interval(q, BigInt::zero(), 0)];
    while let Some(node) = stack.pop() {
        let (q, c, d) = match node {
            Node::Root(c, d) => return Some(Leftmost::Exact(at(&c, d))),
            Node::Interval(q, c, d) => (q, c, d),
        };
        match descartes(&q) {
            0 => continue,
            1 => {
                let c1: BigInt = &c + 1;
                return Some(Leftmost::Between(at(&c, d), at(&c1, d)));
            }
            _ if d >= 4000 => return None,
            _ => {}
        }
        let left = half(&q);
        let mut right = left.clone();
        shift_one(&mut right);
        let (c2, d2) = (&c << 1usize, d + 1);
        let mid: BigInt = &c2 + 1;
        if right[0].is_zero() {
            // The midpoint is a root; the right half's polynomial loses that factor y.
            right.remove(0);
            stack.push(Node::Interval(right, mid.clone(), d2));
            stack.push(Node::Root(mid, d2));
        } else {
            stack.push(Node::Interval(right, mid, d2));
        }
        stack.push(Node::Interval(left, c2, d2));
    }
    Some(Leftmost::None)
}

/// Where `p ≥ 0` ends on `τ ≥ 0`, certified (see the module documentation): the exact first
/// sign change lies in the returned bracket. `None` when a modular gcd did not settle or the
/// bisection passed its depth cap (then nothing is certified).
pub fn first_sign_change_int(p: &IntPoly) -> Option<Extent> {
    let zero = BigRational::zero();
    let Some(k) = p.c.iter().position(|v| !v.is_zero()) else {
        return Some(Extent::Unbounded);
    };
    if p.c[k].is_negative() {
        return Some(Extent::Finite {
            lo: zero.clone(),
            hi: zero,
        });
    }
    let u = IntPoly::new(p.c[k..].to_vec()).odd_part()?;
    if u.c.len() <= 1 {
        return Some(Extent::Unbounded);
    }
    let sign = |x: &BigRational| u.sign_at(x);
    match leftmost_positive_root(&u)? {
        Leftmost::None => Some(Extent::Unbounded),
        Leftmost::Exact(x) => Some(Extent::Finite {
            lo: x.clone(),
            hi: x,
        }),
        Leftmost::Between(lo, hi) => {
            let s_lo = sign(&lo);
            Some(bisect_bracket(lo, hi, s_lo, &sign))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::exact_poly::{ExactPoly, first_sign_change};
    use crate::scheme::exact::Exact;

    fn ip(c: &[i64]) -> IntPoly {
        IntPoly::new(c.iter().map(|&v| BigInt::from(v)).collect())
    }

    #[test]
    fn gcd_and_odd_part() {
        let t1 = ip(&[-1, 1]);
        let t3 = ip(&[-3, 1]);
        let t5 = ip(&[-5, 2]);
        let q = t1.mul(&t1).mul(&t3).mul(&t3).mul(&t3).mul(&t5);
        assert_eq!(q.odd_part().unwrap(), t3.mul(&t5));
        assert_eq!(q.gcd(&t1.mul(&t5)).unwrap(), t1.mul(&t5));
        assert_eq!(t3.gcd(&t5).unwrap(), IntPoly::one());
    }

    /// A seeded 64-bit generator (SplitMix64) for the random cases below.
    fn splitmix(state: &mut u64) -> u64 {
        *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = *state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// A random integer of about `bits` bits with a random sign.
    fn big(state: &mut u64, bits: usize) -> BigInt {
        let mut v = BigInt::zero();
        for _ in 0..bits.div_ceil(64) {
            v = (v << 64usize) + BigInt::from(splitmix(state));
        }
        v >>= (bits.div_ceil(64) * 64 - bits) as u64;
        if splitmix(state).is_multiple_of(2) {
            -v
        } else {
            v
        }
    }

    #[test]
    fn the_float_filter_never_contradicts_the_exact_sign() {
        // Random polynomials with coefficients of 1–3000 bits (Tsitouras 5's margins have
        // about 2800), each times a linear factor (b x − a), at random rationals, at the exact
        // root a/b (value 0: the filter must stand aside) and a few ulps from it (the filter
        // must not guess), at 0 and at points beyond 2^±64 (out of its range).
        let mut state = 15;
        let (mut decided, mut total, mut at_roots) = (0, 0, 0);
        for case in 0..300 {
            let deg = 1 + case % 13;
            let bits = [1, 20, 64, 65, 300, 1700, 3000][case % 7];
            let mut c: Vec<BigInt> = (0..=deg).map(|_| big(&mut state, bits)).collect();
            if case % 5 == 0 {
                c[deg / 2] = BigInt::zero();
            }
            if c[deg].is_zero() {
                c[deg] = BigInt::one();
            }
            let a = big(&mut state, 40);
            let b: BigInt = BigInt::from(splitmix(&mut state) >> 20) + 1;
            let root = BigRational::new(a.clone(), b.clone());
            let p = IntPoly::new(c).mul(&IntPoly::new(vec![-a, b]));
            let eps = BigRational::new(BigInt::one(), BigInt::one() << 60usize);
            let mut points = vec![
                root.clone(),
                &root + &eps * &root,
                &root - &eps * &root,
                BigRational::zero(),
                BigRational::from_integer(BigInt::one() << 70usize),
            ];
            for _ in 0..6 {
                let n = big(&mut state, 50);
                let d: BigInt = BigInt::from(splitmix(&mut state) >> 14) + 1;
                points.push(BigRational::new(n, d));
            }
            for x in &points {
                let exact = p.exact_sign_at(x);
                total += 1;
                match p.float_sign_at(x) {
                    Some(s) => {
                        decided += 1;
                        assert_eq!(s, exact, "case {case} at {x}");
                    }
                    None if x == &root => at_roots += 1,
                    None => {}
                }
                assert_eq!(p.sign_at(x), exact);
            }
            assert_eq!(p.exact_sign_at(&root), Ordering::Equal);
        }
        // The filter stood aside at every exact root and decided most other points.
        assert_eq!(at_roots, 300);
        assert!(decided * 10 > total * 6, "{decided} of {total}");
    }

    #[test]
    fn the_one_prime_coprimality_test_only_answers_for_coprime_pairs() {
        // (2x − 1)(x + 3) and (2x − 1)(x − 5): a common factor, found by the full gcd.
        let f = ip(&[-1, 2]).mul(&ip(&[3, 1]));
        let g = ip(&[-1, 2]).mul(&ip(&[-5, 1]));
        assert!(!f.coprime_mod_one_prime(&g));
        assert_eq!(f.gcd(&g).unwrap(), ip(&[-1, 2]));
        // Coprime, with big coefficients: decided by one prime, the gcd is 1.
        let mut state = 7;
        let h = IntPoly::new((0..8).map(|_| big(&mut state, 2000)).collect());
        let k = IntPoly::new((0..6).map(|_| big(&mut state, 2000)).collect());
        assert!(h.coprime_mod_one_prime(&k));
        assert_eq!(h.gcd(&k).unwrap(), IntPoly::one());
        // A square with big coefficients keeps its factor: odd part of h²·(x − 2) is (x − 2)
        // times nothing of h.
        let sq = h.mul(&h).mul(&ip(&[-2, 1]));
        assert!(!sq.coprime_mod_one_prime(&sq.derivative()));
        assert_eq!(sq.odd_part().unwrap(), ip(&[-2, 1]));
    }

    #[test]
    fn agrees_with_sturm() {
        // (τ − 1)² (τ − 3)³ (2τ − 5)(τ² + 1): changes sign at 5/2 first.
        let q = ip(&[-1, 1])
            .mul(&ip(&[-1, 1]))
            .mul(&ip(&[-3, 1]))
            .mul(&ip(&[-3, 1]))
            .mul(&ip(&[-3, 1]))
            .mul(&ip(&[-5, 2]))
            .mul(&ip(&[1, 0, 1]));
        let e = first_sign_change_int(&q).unwrap();
        let ex = ExactPoly::new(
            q.coeffs()
                .iter()
                .map(|v| Exact::rational(BigRational::from_integer(v.clone())))
                .collect(),
        );
        assert_eq!(e.limit(), first_sign_change(&ex).limit());
        assert_eq!(e.limit(), crate::analysis::Limit::Finite(2.5));
    }
}
