//! The certified threshold factor of a rational R whose denominator is a cubic with one real
//! root and a complex pair (three-stage Radau IIA, R the (2,3) Padé approximant).
//!
//! With simple poles and no polynomial part, `R(z) = Σ_j r_j/(z − p_j)` and the Taylor
//! coefficients at −x are `c_k = −Σ_j r_j/(p_j + x)^{k+1}`. Let a > 0 be the real pole and
//! `p, p̄` the complex pair. If `−r_a > 2|r_p|`, then as long as `|p + x| ≥ a + x`,
//! `c_k (a + x)^{k+1} ≥ −r_a − 2|r_p| > 0` for every k: R is absolutely monotonic at −x. Once
//! `|p + x| < a + x` the nearest singularity of `R(−x + w)` is not on the positive real axis,
//! which Pringsheim's theorem forbids for a series with non-negative coefficients. So the
//! threshold factor is exactly the x where the two distances agree,
//! `x* = (|p|² − a²)/(2(a − Re p))`, and with Vieta (`a + 2 Re p = S₁`, `a|p|² = S₃`) a rational
//! function of a: `x* = (S₃/a − a²)/(3a − S₁)`. a is bracketed to 2⁻¹⁵⁰ by exact bisection,
//! and x*, the residues and the dominance test are evaluated in rational interval arithmetic:
//! every step is exact, the reported value is the lower end, a lower bound.
//!
//! For Radau IIA 3 (`Q = 1 − 3z/5 + 3z²/20 − z³/60`): a = 3.6378342527…, −r_a = 18.297…,
//! 2|r_p| = 17.425…, x* = 1.7034162669870646… — the float Taylor test on 200 coefficients said
//! 1.712, above the truth (past x* the negative coefficients appear only at large k).

use super::super::Limit;
use super::super::exact_poly::{ExactPoly, floor_f64};
use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, Signed, Zero};
use std::cmp::Ordering;

/// A closed interval of rationals.
#[derive(Clone, Debug)]
struct Iv {
    lo: BigRational,
    hi: BigRational,
}

impl Iv {
    fn point(x: BigRational) -> Self {
        Self {
            lo: x.clone(),
            hi: x,
        }
    }
    fn add(&self, o: &Self) -> Self {
        Self {
            lo: &self.lo + &o.lo,
            hi: &self.hi + &o.hi,
        }
    }
    fn neg(&self) -> Self {
        Self {
            lo: -&self.hi,
            hi: -&self.lo,
        }
    }
    fn sub(&self, o: &Self) -> Self {
        self.add(&o.neg())
    }
    fn mul(&self, o: &Self) -> Self {
        let p = [
            &self.lo * &o.lo,
            &self.lo * &o.hi,
            &self.hi * &o.lo,
            &self.hi * &o.hi,
        ];
        let lo = p.iter().min().expect("four").clone();
        let hi = p.iter().max().expect("four").clone();
        Self { lo, hi }
    }
    /// `1/self` when 0 is outside.
    fn inv(&self) -> Option<Self> {
        if self.lo.is_positive() || self.hi.is_negative() {
            Some(Self {
                lo: self.hi.recip(),
                hi: self.lo.recip(),
            })
        } else {
            None
        }
    }
    fn div(&self, o: &Self) -> Option<Self> {
        Some(self.mul(&o.inv()?))
    }
}

/// `F(b + ic)` as `U + i c V` for rational F, with b and c² given as intervals:
/// `|F|² = U² + c² V²`.
fn modulus_squared(f: &[BigRational], b: &Iv, c2: &Iv) -> Iv {
    // z^k = u_k + i c v_k: u_{k+1} = b u_k − c² v_k, v_{k+1} = u_k + b v_k.
    let zero = Iv::point(BigRational::zero());
    let (mut u, mut v) = (Iv::point(BigRational::one()), zero.clone());
    let (mut uu, mut vv) = (zero.clone(), zero);
    for coef in f {
        let k = Iv::point(coef.clone());
        uu = uu.add(&k.mul(&u));
        vv = vv.add(&k.mul(&v));
        let nu = b.mul(&u).sub(&c2.mul(&v));
        v = u.add(&b.mul(&v));
        u = nu;
    }
    uu.mul(&uu).add(&c2.mul(&vv.mul(&vv)))
}

fn eval(f: &[BigRational], x: &Iv) -> Iv {
    f.iter()
        .rev()
        .fold(Iv::point(BigRational::zero()), |acc, c| {
            acc.mul(x).add(&Iv::point(c.clone()))
        })
}

/// The threshold factor of a reduced `R = P/Q` with `deg P < deg Q = 3`, rational
/// coefficients, Q with one real root a > 0 and a complex pair, when the real pole dominates
/// (`−r_a > 2|r_p|`, see the module documentation); `None` otherwise.
pub(super) fn cubic_threshold(p: &ExactPoly, q: &ExactPoly) -> Option<Limit> {
    let rat = |e: &ExactPoly| -> Option<Vec<BigRational>> {
        e.coeffs()
            .iter()
            .map(|c| c.as_rational().cloned())
            .collect()
    };
    let (pc, qc) = (rat(p)?, rat(q)?);
    if qc.len() != 4 || pc.len() >= 4 {
        return None;
    }
    // z³ + e2 z² + e1 z + e0, and the discriminant of the cubic: negative ⇔ one real root.
    let lead = qc[3].clone();
    let (e0, e1, e2) = (&qc[0] / &lead, &qc[1] / &lead, &qc[2] / &lead);
    let n = |v: i64| BigRational::from_integer(BigInt::from(v));
    let disc = n(18) * &e2 * &e1 * &e0 - n(4) * &e2 * &e2 * &e2 * &e0 + &e2 * &e2 * &e1 * &e1
        - n(4) * &e1 * &e1 * &e1
        - n(27) * &e0 * &e0;
    if !disc.is_negative() {
        return None;
    }
    let monic = [e0.clone(), e1.clone(), e2.clone(), BigRational::one()];
    let sign = |x: &BigRational| {
        monic
            .iter()
            .rev()
            .fold(BigRational::zero(), |acc, c| acc * x + c)
            .cmp(&BigRational::zero())
    };
    // The real root: the monic cubic is negative below it and positive above.
    if sign(&BigRational::zero()) != Ordering::Less {
        return None; // a ≤ 0: no positive real pole (handled by the caller)
    }
    let mut hi = BigRational::one();
    for _ in 0..4096 {
        if sign(&hi) != Ordering::Less {
            break;
        }
        hi = &hi * n(2);
    }
    let mut lo = BigRational::zero();
    for _ in 0..400 {
        if &hi - &lo <= &hi / (BigRational::from_integer(BigInt::one() << 150usize)) {
            break;
        }
        let mid = (&lo + &hi) / n(2);
        match sign(&mid) {
            Ordering::Less => lo = mid,
            Ordering::Greater => hi = mid,
            Ordering::Equal => {
                lo = mid.clone();
                hi = mid;
            }
        }
    }
    let a = Iv { lo, hi };
    // Vieta: S₁ = a + 2 Re p = −e2, S₃ = a|p|² = −e0.
    let (s1, s3) = (Iv::point(-e2), Iv::point(-e0));
    let m = s3.div(&a)?; // |p|²
    let b = s1
        .sub(&a)
        .mul(&Iv::point(BigRational::new(1.into(), 2.into())));
    let c2 = m.sub(&b.mul(&b));
    if !c2.lo.is_positive() || !a.sub(&b).lo.is_positive() {
        return None; // the complex pole is never the nearer one: not this case
    }
    // Residues r = P(p)/Q'(p); |r_p|² = |P(p)|²/|Q'(p)|².
    let dq: Vec<BigRational> = qc
        .iter()
        .enumerate()
        .skip(1)
        .map(|(k, c)| c * n(k as i64))
        .collect();
    let r_a = eval(&pc, &a).div(&eval(&dq, &a))?;
    let rp2 = modulus_squared(&pc, &b, &c2).div(&modulus_squared(&dq, &b, &c2))?;
    // −r_a > 0 and r_a² > 4|r_p|².
    if !r_a.hi.is_negative() || r_a.mul(&r_a).lo <= &rp2.hi * n(4) {
        return None;
    }
    let x = m.sub(&a.mul(&a)).div(&a.mul(&Iv::point(n(3))).sub(&s1))?;
    if !x.hi.is_positive() {
        return Some(Limit::Finite(0.0));
    }
    if !x.lo.is_positive() {
        return None;
    }
    Some(Limit::Finite(floor_f64(&x.lo)))
}
