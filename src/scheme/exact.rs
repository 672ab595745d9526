//! Exact tableau entries: numbers `a + b·√d` with rational `a`, `b` and a square-free integer
//! `d ≥ 2` — the field ℚ(√d) that holds every coefficient of the lecture's methods and of the
//! classic implicit ones (Gauss–Legendre's `1/4 − √3/6`, SDIRK2's `γ = 1 − 1/√2`, Radau IIA's
//! `(4 − √6)/10`).
//!
//! Rationals are `num-rational`'s arbitrary-precision [`BigRational`]: a fraction typed as
//! `"1/3"` stays 1/3, so order conditions and `R = P/Q` can be decided exactly rather than "to
//! 1e-12". One tableau lives in one field: every entry with a root uses the same `d`
//! ([`Exact::field`]); arithmetic between two different roots panics, and the parsers refuse such
//! input with a message instead.

use num_bigint::{BigInt, BigUint};
use num_integer::Integer;
use num_rational::BigRational;
use num_traits::{One, Signed, ToPrimitive, Zero};
use std::cmp::Ordering;

/// An exact real number `a + b·√d` (`d = 1` and `b = 0` for a rational).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Exact {
    a: BigRational,
    b: BigRational,
    d: u64,
}

/// The field two values live in together (`1` is ℚ), or `None` for two different roots.
pub fn join_fields(d1: u64, d2: u64) -> Option<u64> {
    match (d1, d2) {
        (1, d) | (d, 1) => Some(d),
        (x, y) if x == y => Some(x),
        _ => None,
    }
}

impl Exact {
    /// A rational number.
    pub fn rational(r: BigRational) -> Self {
        Self {
            a: r,
            b: BigRational::zero(),
            d: 1,
        }
    }

    /// The integer `n`.
    pub fn int(n: i64) -> Self {
        Self::rational(BigRational::from_integer(BigInt::from(n)))
    }

    /// The fraction `p/q` (`q ≠ 0`).
    pub fn frac(p: i64, q: i64) -> Self {
        Self::rational(BigRational::new(BigInt::from(p), BigInt::from(q)))
    }

    /// Zero.
    pub fn zero() -> Self {
        Self::int(0)
    }

    /// One.
    pub fn one() -> Self {
        Self::int(1)
    }

    /// `a + b·√d`; `d` must be square-free (≥ 2) unless `b = 0`.
    pub fn with_root(a: BigRational, b: BigRational, d: u64) -> Self {
        if b.is_zero() || d == 1 {
            Self::rational(a + b)
        } else {
            Self { a, b, d }
        }
    }

    /// The exact value of a binary floating-point number (a dyadic rational); `None` for NaN
    /// and infinities.
    pub fn from_f64(x: f64) -> Option<Self> {
        BigRational::from_float(x).map(Self::rational)
    }

    /// The rational part `a`.
    pub fn rational_part(&self) -> &BigRational {
        &self.a
    }

    /// The coefficient `b` of `√d`.
    pub fn root_part(&self) -> &BigRational {
        &self.b
    }

    /// The square-free `d` of the field ℚ(√d) (1 for a rational).
    pub fn field(&self) -> u64 {
        self.d
    }

    /// The value as a rational, when it is one.
    pub fn as_rational(&self) -> Option<&BigRational> {
        self.b.is_zero().then_some(&self.a)
    }

    /// True for 0.
    pub fn is_zero(&self) -> bool {
        self.a.is_zero() && self.b.is_zero()
    }

    /// The exact sign: `a + b√d` compared with 0 (by `a²` against `b²d` when the parts
    /// disagree, in integers: `p²s²` against `r²dq²` for `a = p/q`, `b = r/s`).
    pub fn sign(&self) -> Ordering {
        let sa = self.a.cmp(&BigRational::zero());
        let sb = self.b.cmp(&BigRational::zero());
        if sb == Ordering::Equal || sa == sb {
            return if sa == Ordering::Equal { sb } else { sa };
        }
        if sa == Ordering::Equal {
            return sb;
        }
        let ps = self.a.numer() * self.b.denom();
        let rq = self.b.numer() * self.a.denom();
        match (&ps * &ps).cmp(&(&rq * &rq * BigInt::from(self.d))) {
            Ordering::Greater => sa,
            Ordering::Less => sb,
            Ordering::Equal => Ordering::Equal,
        }
    }

    /// `|x|`.
    pub fn abs(&self) -> Self {
        if self.sign() == Ordering::Less {
            -self
        } else {
            self.clone()
        }
    }

    /// The nearest double, computed without cancellation (`(a² − b²d)/(a − b√d)` when the two
    /// parts have opposite signs).
    pub fn to_f64(&self) -> f64 {
        if self.b.is_zero() {
            return rational_to_f64(&self.a);
        }
        // √d to 256 bits (an exact integer square root), then one correctly rounded division.
        let scale = BigInt::one() << 512usize;
        let root = (BigInt::from(self.d) * &scale).sqrt();
        let approx = &self.a + &self.b * BigRational::new(root, BigInt::one() << 256usize);
        rational_to_f64(&approx)
    }

    /// `1/x`, or `None` for 0.
    pub fn inv(&self) -> Option<Self> {
        if self.is_zero() {
            return None;
        }
        if self.b.is_zero() {
            return Some(Self::rational(self.a.recip()));
        }
        let dd = BigRational::from_integer(BigInt::from(self.d));
        let b2d = rat_mul(&rat_mul(&self.b, &self.b), &dd);
        let norm = rat_add(&rat_mul(&self.a, &self.a), &-b2d).recip();
        Some(Self::with_root(
            rat_mul(&self.a, &norm),
            -rat_mul(&self.b, &norm),
            self.d,
        ))
    }

    /// `x^n`.
    pub fn pow(&self, n: u32) -> Self {
        let mut out = Self::one();
        for _ in 0..n {
            out = &out * self;
        }
        out
    }

    /// `Σ xᵢ`. Rationals are added on one unreduced denominator (equal denominators, as in a
    /// row of a many-stage tableau, just add numerators) and reduced once at the end.
    pub fn sum<'a>(values: impl IntoIterator<Item = &'a Exact>) -> Exact {
        let mut num = BigInt::zero();
        let mut den = BigInt::one();
        let mut rest = Exact::zero();
        for v in values {
            match v.as_rational() {
                Some(r) if r.is_zero() => {}
                Some(r) if r.denom() == &den => num += r.numer(),
                Some(r) => {
                    num = num * r.denom() + r.numer() * &den;
                    den *= r.denom();
                }
                None => rest = &rest + v,
            }
        }
        &rest + &Exact::rational(BigRational::new(num, den))
    }

    /// The number of bits in its numerators and denominators: a measure of its cost.
    pub fn bits(&self) -> u64 {
        self.a.numer().bits()
            + self.a.denom().bits()
            + self.b.numer().bits()
            + self.b.denom().bits()
    }
}

/// The double nearest a rational, also when numerator and denominator overflow `f64`.
pub fn rational_to_f64(r: &BigRational) -> f64 {
    let (n, d) = (r.numer(), r.denom());
    // Both exact in a double: one correctly rounded division.
    if n.bits() <= 53 && d.bits() <= 53 {
        return n.to_f64().unwrap_or(0.0) / d.to_f64().unwrap_or(1.0);
    }
    if n.is_zero() {
        return 0.0;
    }
    // Scale to 64 significant bits of the quotient, then by the power of two.
    let shift = n.bits() as i64 - d.bits() as i64 - 64;
    let (num, den) = if shift >= 0 {
        (n.clone(), d << shift as usize)
    } else {
        (n << (-shift) as usize, d.clone())
    };
    let (q, r) = num.div_rem(&den);
    // A sticky bit for a non-zero remainder makes the one rounding of 64 bits to 53 correct.
    let q = if r.is_zero() { q } else { q | BigInt::one() };
    let m = q.to_f64().unwrap_or(0.0);
    let e = shift.clamp(-2000, 2000) as i32;
    // Two steps so 2^e never overflows on its own.
    m * 2f64.powi(e / 2) * 2f64.powi(e - e / 2)
}

fn field_of(x: &Exact, y: &Exact) -> u64 {
    join_fields(x.d, y.d).unwrap_or_else(|| {
        panic!(
            "exact arithmetic between √{} and √{}: one tableau lives in one field",
            x.d, y.d
        )
    })
}

/// The gcd of two integers by Lehmer's algorithm (Knuth, TAOCP vol. 2, §4.5.2, Algorithm L):
/// Euclid's steps are simulated on the leading 63 bits in machine words and applied to the
/// full numbers as one 2×2 combination, and the last 64 bits go by a binary gcd in a word.
/// num-integer's binary gcd on big numbers allocates a new number at every shift (O(n) steps
/// of O(n) words each, with an allocation per step); exact arithmetic in ℚ and ℚ(√d) spends
/// most of its time in the gcds that keep fractions reduced.
pub fn gcd_big(a: &BigInt, b: &BigInt) -> BigInt {
    BigInt::from(gcd_uint(a.magnitude().clone(), b.magnitude().clone()))
}

/// `n/d` in lowest terms (`d ≠ 0`), reduced by [`gcd_big`]: the same value as
/// `BigRational::new`, whose binary gcd costs far more on numbers of thousands of bits.
pub(crate) fn reduced(n: BigInt, d: BigInt) -> BigRational {
    assert!(!d.is_zero(), "a zero denominator");
    if n.is_zero() {
        return BigRational::zero();
    }
    let g = gcd_big(&n, &d);
    let (n, d) = if g.is_one() { (n, d) } else { (n / &g, d / &g) };
    if d.is_negative() {
        BigRational::new_raw(-n, -d)
    } else {
        BigRational::new_raw(n, d)
    }
}

/// [`gcd_big`] on magnitudes.
fn gcd_uint(mut a: BigUint, mut b: BigUint) -> BigUint {
    if a < b {
        std::mem::swap(&mut a, &mut b);
    }
    while !b.is_zero() {
        let n = a.bits();
        if n <= 64 {
            let (x, y) = (a.to_u64().expect("64 bits"), b.to_u64().expect("64 bits"));
            return BigUint::from(gcd_u64(x, y));
        }
        let shift = n - 63;
        let lead = |v: &BigUint| (v >> shift).to_u64().expect("63 bits") as i128;
        let (mut x, mut y) = (lead(&a), lead(&b));
        // u' = A·u + B·v, v' = C·u + D·v while the quotients of the leading bits are certain.
        let (mut ca, mut cb, mut cc, mut cd) = (1i128, 0i128, 0i128, 1i128);
        while y + cc != 0 && y + cd != 0 {
            let q = (x + ca) / (y + cc);
            if q != (x + cb) / (y + cd) {
                break;
            }
            (ca, cc) = (cc, ca - q * cc);
            (cb, cd) = (cd, cb - q * cd);
            (x, y) = (y, x - q * y);
        }
        if cb == 0 {
            let r = &a % &b;
            a = b;
            b = r;
        } else {
            let (u, v) = (BigInt::from(a), BigInt::from(b));
            let next_a = &u * ca + &v * cb;
            let next_b = u * cc + v * cd;
            a = next_a.into_parts().1;
            b = next_b.into_parts().1;
        }
    }
    a
}

/// The gcd of two words by the binary algorithm.
fn gcd_u64(mut a: u64, mut b: u64) -> u64 {
    if a == 0 {
        return b;
    }
    if b == 0 {
        return a;
    }
    let shift = (a | b).trailing_zeros();
    a >>= a.trailing_zeros();
    loop {
        b >>= b.trailing_zeros();
        if a > b {
            std::mem::swap(&mut a, &mut b);
        }
        b -= a;
        if b == 0 {
            return a << shift;
        }
    }
}

/// `x·y` for reduced rationals, reduced by cross gcds ([`gcd_big`]).
fn rat_mul(x: &BigRational, y: &BigRational) -> BigRational {
    if x.is_zero() || y.is_zero() {
        return BigRational::zero();
    }
    let g1 = gcd_big(x.numer(), y.denom());
    let g2 = gcd_big(y.numer(), x.denom());
    BigRational::new_raw(
        (x.numer() / &g1) * (y.numer() / &g2),
        (x.denom() / &g2) * (y.denom() / &g1),
    )
}

/// `x + y` for reduced rationals (Knuth's method, gcds by [`gcd_big`]).
fn rat_add(x: &BigRational, y: &BigRational) -> BigRational {
    if x.is_zero() {
        return y.clone();
    }
    if y.is_zero() {
        return x.clone();
    }
    let (b, d) = (x.denom(), y.denom());
    let g = gcd_big(b, d);
    let t = x.numer() * (d / &g) + y.numer() * (b / &g);
    if t.is_zero() {
        return BigRational::zero();
    }
    let g2 = gcd_big(&t, &g);
    BigRational::new_raw(t / &g2, (b / &g) * (d / &g2))
}

impl std::ops::Add for &Exact {
    type Output = Exact;
    fn add(self, o: &Exact) -> Exact {
        let d = field_of(self, o);
        Exact::with_root(rat_add(&self.a, &o.a), rat_add(&self.b, &o.b), d)
    }
}

impl std::ops::Sub for &Exact {
    type Output = Exact;
    fn sub(self, o: &Exact) -> Exact {
        let d = field_of(self, o);
        Exact::with_root(rat_add(&self.a, &-&o.a), rat_add(&self.b, &-&o.b), d)
    }
}

impl std::ops::Mul for &Exact {
    type Output = Exact;
    fn mul(self, o: &Exact) -> Exact {
        let d = field_of(self, o);
        if self.b.is_zero() && o.b.is_zero() {
            return Exact::rational(rat_mul(&self.a, &o.a));
        }
        let dd = BigRational::from_integer(BigInt::from(d));
        let bb = rat_mul(&rat_mul(&self.b, &o.b), &dd);
        Exact::with_root(
            rat_add(&rat_mul(&self.a, &o.a), &bb),
            rat_add(&rat_mul(&self.a, &o.b), &rat_mul(&self.b, &o.a)),
            d,
        )
    }
}

impl std::ops::Neg for &Exact {
    type Output = Exact;
    fn neg(self) -> Exact {
        Exact::with_root(-&self.a, -&self.b, self.d)
    }
}

impl std::ops::Neg for Exact {
    type Output = Exact;
    fn neg(self) -> Exact {
        -&self
    }
}

impl PartialOrd for Exact {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Exact {
    /// Exact comparison (panics for two different roots, like the arithmetic).
    fn cmp(&self, other: &Self) -> Ordering {
        (self - other).sign()
    }
}

fn fmt_rational(r: &BigRational) -> String {
    if r.is_integer() {
        r.numer().to_string()
    } else {
        format!("{}/{}", r.numer(), r.denom())
    }
}

impl std::fmt::Display for Exact {
    /// The form the parser reads back: `1/4 - sqrt(3)/6`, `-1/2`, `sqrt(2)`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.b.is_zero() {
            return f.write_str(&fmt_rational(&self.a));
        }
        let root = {
            let m = self.b.abs();
            let (n, d) = (m.numer(), m.denom());
            let head = if n.is_one() {
                format!("sqrt({})", self.d)
            } else {
                format!("{n}*sqrt({})", self.d)
            };
            if d.is_one() {
                head
            } else {
                format!("{head}/{d}")
            }
        };
        let neg = self.b.is_negative();
        if self.a.is_zero() {
            write!(f, "{}{root}", if neg { "-" } else { "" })
        } else {
            write!(
                f,
                "{} {} {root}",
                fmt_rational(&self.a),
                if neg { "-" } else { "+" }
            )
        }
    }
}

/// `√r` for a rational `r ≥ 0` whose numerator × denominator fits in 64 bits, as `c·√d` with
/// `d` square-free; `None` when it does not fit.
pub fn sqrt_rational(r: &BigRational) -> Option<Exact> {
    if r.is_negative() {
        return None;
    }
    if r.is_zero() {
        return Some(Exact::zero());
    }
    // √(p/q) = √(pq)/q.
    let n = (r.numer() * r.denom()).to_u64()?;
    let (outside, inside) = split_square(n);
    let coef = BigRational::new(BigInt::from(outside), r.denom().clone());
    Some(if inside == 1 {
        Exact::rational(coef)
    } else {
        Exact::with_root(BigRational::zero(), coef, inside)
    })
}

/// `n = k²·m` with m square-free: returns `(k, m)`.
fn split_square(mut n: u64) -> (u64, u64) {
    let (mut k, mut m) = (1u64, 1u64);
    let mut p = 2u64;
    // After every prime up to ∛n is divided out, what is left has at most two prime factors.
    while p.saturating_mul(p).saturating_mul(p) <= n {
        while n.is_multiple_of(p * p) {
            n /= p * p;
            k *= p;
        }
        if n.is_multiple_of(p) {
            n /= p;
            m *= p;
        }
        p += if p == 2 { 1 } else { 2 };
    }
    let s = n.isqrt();
    if s * s == n {
        k = k.saturating_mul(s);
    } else {
        m = m.saturating_mul(n);
    }
    (k, m)
}

/// The nonzero entries of `row` as `(index, value)`, in order: a sparse row of a tableau.
pub(crate) fn nonzero_entries(row: &[Exact]) -> Vec<(usize, Exact)> {
    row.iter()
        .enumerate()
        .filter(|(_, v)| !v.is_zero())
        .map(|(j, v)| (j, v.clone()))
        .collect()
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // exact values are intended
mod tests {
    use super::*;

    #[test]
    fn field_arithmetic() {
        let half_root3 = sqrt_rational(&BigRational::new(3.into(), 4.into())).unwrap();
        assert_eq!(half_root3.to_string(), "sqrt(3)/2");
        let g = &Exact::frac(1, 4) - &(&half_root3 * &Exact::frac(1, 3));
        assert_eq!(g.to_string(), "1/4 - sqrt(3)/6");
        assert_eq!((&g * &g.inv().unwrap()), Exact::one());
        assert_eq!(g.sign(), Ordering::Less);
        // 1/4 − √3/6 to 40 digits; within one ulp (6.9e-18).
        assert!((g.to_f64() - -0.038_675_134_594_812_88).abs() <= 7e-18);
        assert_eq!(split_square(72), (6, 2));
        assert_eq!(split_square(1_000_003u64 * 1_000_003), (1_000_003, 1));
        let r2 = sqrt_rational(&BigRational::from_integer(8.into())).unwrap();
        assert_eq!(&r2 * &r2, Exact::int(8));
    }

    /// Lehmer's gcd against num-integer's binary gcd: zero, signs, equal values, powers of
    /// two, the 64-bit boundary, sizes that differ by hundreds of bits, and products of
    /// large powers with a big common factor (many Lehmer steps before the word gcd).
    #[test]
    fn reduced_agrees_with_bigrational_new() {
        let mut x: u64 = 3;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        let ten = BigInt::from(10).pow(85);
        for k in 0..200 {
            let common = BigInt::from(next() >> (k % 64));
            let n: BigInt =
                BigInt::from(next()) * &common * BigInt::from(if k % 3 == 0 { -1 } else { 1 });
            let d = if k % 4 == 0 {
                ten.clone()
            } else {
                BigInt::from(next() | 1) * &common * BigInt::from(if k % 5 == 0 { -1 } else { 1 })
            };
            if d.is_zero() {
                continue;
            }
            let r = reduced(n.clone(), d.clone());
            assert_eq!(r, BigRational::new(n, d.clone()));
            assert!(r.denom().is_positive());
        }
        assert_eq!(
            reduced(BigInt::zero(), BigInt::from(-7)),
            BigRational::zero()
        );
        assert_eq!(
            reduced(BigInt::from(6), BigInt::from(-4)),
            BigRational::new(BigInt::from(-3), BigInt::from(2))
        );
    }

    #[test]
    fn lehmer_gcd_agrees_with_the_binary_gcd() {
        let p = |b: u32, e: u32| BigInt::from(b).pow(e);
        let common = &p(3, 41) * &p(13, 7) + BigInt::one();
        let mut cases = vec![
            (BigInt::zero(), BigInt::zero()),
            (BigInt::zero(), p(7, 30)),
            (-p(2, 100), p(2, 64)),
            (p(7, 40), -p(7, 40)),
            (BigInt::from(u64::MAX), BigInt::from(u64::MAX - 2)),
            ((BigInt::one() << 64usize) + 1u8, BigInt::from(u64::MAX)),
            (p(3, 400), p(5, 3)),
            (&p(3, 90) * &common, &p(11, 50) * &common),
            (&p(2, 70) * &common * 6u8, &p(2, 65) * &common * 9u8),
        ];
        // Deterministic pseudo-random pairs of 60–900 bits with a random common factor.
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for _ in 0..200 {
            let (wa, wb, wg) = (1 + next() % 12, 1 + next() % 12, next() % 4);
            let mut num =
                |words: u64| (0..words).fold(BigInt::zero(), |acc, _| (acc << 64usize) + next());
            let g = num(wg) + 1u8;
            let (a, b) = (num(wa) * &g, num(wb) * &g);
            cases.push((a, b));
        }
        for (a, b) in cases {
            assert_eq!(gcd_big(&a, &b), a.gcd(&b), "gcd({a}, {b})");
        }
        assert_eq!(gcd_u64(0, 0), 0);
        assert_eq!(gcd_u64(48, 180), 12);
    }

    /// The sign of `a + b√d` when the parts disagree, decided in integers, against the
    /// square comparison in rationals and the nearest double.
    #[test]
    fn sign_of_mixed_parts() {
        let r = |p: i64, q: i64| BigRational::new(p.into(), q.into());
        for (a, b, d) in [
            (r(7, 5), r(-1, 1), 2u64),
            (r(-7, 5), r(1, 1), 2),
            (r(3, 2), r(-1, 1), 2),
            (r(-99, 70), r(1, 1), 2),
            (r(-577, 408), r(1, 1), 2),
            (r(2, 1), r(-1, 1), 4),
            (r(1, 4), r(-1, 6), 3),
        ] {
            let x = Exact::with_root(a.clone(), b.clone(), d);
            let a2 = &a * &a;
            let b2d = &b * &b * BigRational::from_integer(d.into());
            let want = match a2.cmp(&b2d) {
                Ordering::Greater => a.cmp(&BigRational::zero()),
                Ordering::Less => b.cmp(&BigRational::zero()),
                Ordering::Equal => Ordering::Equal,
            };
            assert_eq!(x.sign(), want, "{x}");
            if want != Ordering::Equal {
                assert_eq!(x.to_f64().partial_cmp(&0.0), Some(want), "{x}");
            }
        }
    }

    #[test]
    fn to_f64_is_accurate_under_cancellation() {
        // 1 − √2·(1/√2 − tiny): the parts cancel.
        let x = Exact::with_root(
            BigRational::from_integer(1000001.into()),
            BigRational::from_integer((-707107).into()),
            2,
        );
        let want = 1000001.0 - 707107.0 * 2f64.sqrt();
        assert!((x.to_f64() - want).abs() <= 1e-9 * want.abs());
        assert_eq!(
            rational_to_f64(&BigRational::new(1.into(), BigInt::from(3u8).pow(700))),
            0.0
        );
        let big = BigRational::new(BigInt::from(10u8).pow(400), BigInt::from(10u8).pow(399));
        assert!((rational_to_f64(&big) - 10.0).abs() < 1e-14);
    }
}
