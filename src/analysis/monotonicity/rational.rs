//! Certified threshold factors: exact decisions of "is R absolutely monotonic at −x?".
//!
//! R is absolutely monotonic on `[−x, 0]` exactly when R has no pole there and every Taylor
//! coefficient `c_k` of `R(−x + w)` is ≥ 0; the set of such x is an interval `[0, C]`, C the
//! threshold factor. Two exact deciders:
//!
//! * **Polynomial R of any degree** ([`IntegerPoly`]): the coefficients of `P(−x + w)` are
//!   finitely many; one Taylor shift in integer arithmetic decides them all.
//! * **Rational R** ([`certified_threshold`]):
//!   - *No positive real pole*: if all `c_k ≥ 0`, Pringsheim's theorem puts a pole of R on the
//!     positive real axis of w at the radius of convergence, i.e. at a real point `−x + ρ`,
//!     which must lie right of 0 (R is finite on `[−x, 0]`). So when R (reduced) has no
//!     positive real pole — Gauss, Radau IIA, Lobatto IIIC of two stages have only complex
//!     poles — no x ≥ 0 is good: the threshold factor is exactly 0.
//!   - *Diagonally implicit tableaux*: `Q = Π (1 − α_j z)^{μ_j}` with the exact diagonal entries
//!     α_j, so R has the exact partial fractions `R = S + Σ_j Σ_m A_jm (1 − α_j z)^{−m}`, and
//!     `c_k = s_k + Σ_j β_j^k π_j(k)` with `β_j = α_j/(1 + α_j x)` and `π_j` a polynomial in k.
//!     The pole with the largest `|β_j|` dominates: from some K on, `π_*` is positive and
//!     non-decreasing (exact Sturm test) and beats the others' bound `θ_j^k M_j (k+1)^{μ_j−1}`
//!     (exact comparison at K, decreasing from K on), and the coefficients before K are
//!     computed exactly. Anything the proof cannot settle counts as *not* good, so the
//!     reported radius stays a lower bound.
//!
//! # References
//! A. Pringsheim, "Über Functionen, welche in gewissen Punkten endliche Differentialquotienten
//! jeder endlichen Ordnung, aber kein endliches Differentialquotienten unendlicher Ordnung
//! besitzen", Math. Ann. 44 (1894) (the positive-real singularity of a series with
//! non-negative coefficients); J. F. B. M. Kraaijevanger, "Absolute monotonicity of polynomials
//! occurring in the numerical solution of initial value problems", Numer. Math. 48 (1986).

use super::super::Limit;
use super::super::amplification::StabilityFunction;
use super::super::exact_poly::{ExactPoly, Extent, first_sign_change, series_quotient_exact};
use super::certify_largest_good;
use crate::scheme::exact::Exact;
use num_bigint::BigInt;
use num_integer::Integer;
use num_rational::BigRational;
use num_traits::{One, Signed, Zero};
use std::cmp::Ordering;

/// A polynomial with rational coefficients as one integer polynomial and a positive common
/// denominator (dropped: only signs matter).
pub(crate) struct IntegerPoly {
    c: Vec<BigInt>,
}

impl IntegerPoly {
    /// `p/q` for a constant q, when every coefficient is rational.
    pub(crate) fn new(p: &ExactPoly, q: &ExactPoly) -> Option<Self> {
        let q0 = q.coeffs().first()?.as_rational()?.clone();
        if q.degree() != Some(0) || q0.is_zero() {
            return None;
        }
        let rats: Vec<BigRational> = p
            .coeffs()
            .iter()
            .map(|v| v.as_rational().map(|r| r / &q0))
            .collect::<Option<_>>()?;
        let l = rats.iter().fold(BigInt::one(), |l, r| l.lcm(r.denom()));
        Some(Self {
            c: rats.iter().map(|r| r.numer() * (&l / r.denom())).collect(),
        })
    }

    /// From integer coefficients (increasing powers).
    pub(crate) fn from_integers(c: Vec<BigInt>) -> Self {
        Self { c }
    }

    /// True when every Taylor coefficient of the polynomial at `−x` (`x ≥ 0` rational) is ≥ 0.
    ///
    /// With `x = a/b`: `P(−a/b + w)` has the signs of the coefficients of
    /// `G(v − a)`, `G(y) = Σ c_k b^{n−k} y^k` (substitute `w = v/b` and clear `b^n`), and the
    /// shift by the integer `−a` is synthetic division in integers.
    pub(crate) fn shift_nonnegative(&self, x: &BigRational) -> bool {
        if x.is_negative() {
            return false;
        }
        let n = self.c.len().saturating_sub(1);
        let (a, b) = (x.numer(), x.denom());
        let mut bpow = BigInt::one();
        let mut g: Vec<BigInt> = vec![BigInt::zero(); n + 1];
        for k in (0..=n).rev() {
            g[k] = &self.c[k] * &bpow;
            bpow *= b;
        }
        let t = -a;
        for i in 0..n {
            for j in (i..n).rev() {
                let add = &t * &g[j + 1];
                g[j] += add;
            }
        }
        g.iter().all(|v| !v.is_negative())
    }
}

/// One pole of R: `α` (the pole is at `1/α`) and the partial-fraction coefficients `A_m` of
/// `(1 − α z)^{−m}`, m = 1..=μ.
struct Pole {
    alpha: Exact,
    a: Vec<Exact>,
}

/// `R = S + Σ_j Σ_m A_jm (1 − α_j z)^{−m}` exactly.
struct PartialFractions {
    s: ExactPoly,
    poles: Vec<Pole>,
}

/// `binom(k + m, m)` as a polynomial in k.
fn binomial_in_k(m: usize) -> ExactPoly {
    (1..=m).fold(ExactPoly::constant(Exact::one()), |acc, i| {
        let f = Exact::frac(1, i as i64);
        acc.mul(&ExactPoly::new(vec![&Exact::int(i as i64) * &f, f]))
    })
}

impl PartialFractions {
    /// From P, Q and the diagonal of a diagonally implicit tableau (`Q = Π (1 − a_ii z)`,
    /// checked); `None` when Q is not that product.
    fn new(p: &ExactPoly, q: &ExactPoly, diagonal: &[Exact]) -> Option<Self> {
        let mut distinct: Vec<(Exact, usize)> = Vec::new();
        for d in diagonal.iter().filter(|d| !d.is_zero()) {
            match distinct.iter_mut().find(|(v, _)| v == d) {
                Some((_, m)) => *m += 1,
                None => distinct.push((d.clone(), 1)),
            }
        }
        let one = Exact::one();
        let factor = |alpha: &Exact| ExactPoly::new(vec![one.clone(), -alpha]);
        let product = distinct
            .iter()
            .fold(ExactPoly::constant(one.clone()), |acc, (al, m)| {
                (0..*m).fold(acc, |acc, _| acc.mul(&factor(al)))
            });
        if &product != q {
            return None;
        }
        let s = p.div_rem(q).0;
        let mut poles = Vec::new();
        for (j, (alpha, mu)) in distinct.iter().enumerate() {
            // u = 1 − α z, z = (1 − u)/α.
            let inv = alpha.inv()?;
            let pz = p.compose_linear(&inv, &-&inv);
            let mut d = ExactPoly::constant(one.clone());
            for (i, (other, m)) in distinct.iter().enumerate() {
                if i == j {
                    continue;
                }
                let ratio = other * &inv;
                let lin = ExactPoly::new(vec![&one - &ratio, ratio]);
                for _ in 0..*m {
                    d = d.mul(&lin);
                }
            }
            let g = series_quotient_exact(&pz, &d, *mu);
            // A_m = g_{μ−m}.
            let a = (1..=*mu).map(|m| g[mu - m].clone()).collect();
            poles.push(Pole {
                alpha: alpha.clone(),
                a,
            });
        }
        Some(Self { s, poles })
    }

    /// True when every `r ≥ 0` is good: no polynomial part, every pole at a positive `1/α`,
    /// every coefficient ≥ 0 (each term of every `c_k` is then ≥ 0).
    fn good_for_every_radius(&self) -> bool {
        self.s.is_zero()
            && self.poles.iter().all(|p| {
                p.alpha.sign() == Ordering::Greater
                    && p.a.iter().all(|v| v.sign() != Ordering::Less)
            })
    }

    /// The exact decision at a rational radius `x ≥ 0` (false also when unproven).
    fn good(&self, x: &BigRational) -> bool {
        if x.is_negative() {
            return false;
        }
        let xe = Exact::rational(x.clone());
        let one = Exact::one();
        let mut terms = Vec::new();
        for pole in &self.poles {
            if pole.a.iter().all(Exact::is_zero) {
                continue;
            }
            let den = &one + &(&pole.alpha * &xe);
            if den.sign() != Ordering::Greater {
                return false; // a pole in [−x, 0]
            }
            let u = den.inv().expect("positive");
            let beta = &pole.alpha * &u;
            let mut pi = ExactPoly::new(vec![]);
            let mut bound = Exact::zero();
            let mut upow = u.clone();
            for (m0, am) in pole.a.iter().enumerate() {
                let w = am * &upow;
                bound = &bound + &w.abs();
                pi = pi.add_scaled(&binomial_in_k(m0), &w);
                upow = &upow * &u;
            }
            terms.push(Term {
                beta,
                pi,
                bound,
                degree: pole.a.len() - 1,
            });
        }
        let s_shift = super::super::exact_poly::shift_argument(&self.s, &-x);
        let n0 = s_shift.coeffs().len();
        let coeff = |k: usize, powers: &[Exact]| -> Exact {
            let mut c = s_shift.coeffs().get(k).cloned().unwrap_or_else(Exact::zero);
            for (t, bp) in terms.iter().zip(powers) {
                c = &c + &(bp * &t.pi.eval(&Exact::int(k as i64)));
            }
            c
        };
        if terms.is_empty() {
            return s_shift.coeffs().iter().all(|c| c.sign() != Ordering::Less);
        }
        // The dominant pole: the largest |β|, strictly.
        let abs: Vec<Exact> = terms.iter().map(|t| t.beta.abs()).collect();
        let star = (0..terms.len())
            .max_by(|&i, &j| abs[i].cmp(&abs[j]))
            .expect("non-empty");
        if (0..terms.len()).any(|j| j != star && abs[j] == abs[star])
            || terms[star].beta.sign() != Ordering::Greater
        {
            return false;
        }
        let Some(k_tail) = tail_start(&terms, star, n0.max(1)) else {
            return false;
        };
        let mut powers: Vec<Exact> = vec![one.clone(); terms.len()];
        // One pole (SDIRK2, TR-BDF2): past the polynomial part `c_k = β^k π(k)` with β > 0
        // (checked above), whose sign is π(k)'s, without the powers β^k (k·53 bits each).
        let single = terms.len() == 1;
        for k in 0..k_tail {
            if single && k >= n0 {
                if terms[0].pi.eval(&Exact::int(k as i64)).sign() == Ordering::Less {
                    return false;
                }
                continue;
            }
            if coeff(k, &powers).sign() == Ordering::Less {
                return false;
            }
            for (p, t) in powers.iter_mut().zip(&terms) {
                *p = &*p * &t.beta;
            }
        }
        true
    }
}

/// One pole's share of `c_k` at a fixed radius: `β^k π(k)`, with `|π(k)| ≤ bound·(k+1)^degree`.
struct Term {
    beta: Exact,
    pi: ExactPoly,
    bound: Exact,
    degree: usize,
}

/// The most coefficients computed exactly before the tail proof must take over.
const MAX_EXACT_TERMS: usize = 4096;

/// A rational upper bound `≥ x` (for `x ≥ 0`), a double.
fn rational_above(x: &Exact) -> Option<BigRational> {
    let mut f = x.to_f64();
    for _ in 0..8 {
        let r = BigRational::from_float(f)?;
        if Exact::rational(r.clone()) >= *x {
            return Some(r);
        }
        f = f.next_up();
    }
    None
}

/// The first K ≥ `from` (doubling) from which the dominant term provably wins: `π_*` positive
/// and non-decreasing on `[K, ∞)`, each other term's bound `θ_j^k M_j (k+1)^{d_j}` decreasing
/// from K on, and their sum at K at most `π_*(K)`.
fn tail_start(terms: &[Term], star: usize, from: usize) -> Option<usize> {
    let (beta_star, pi_star) = (&terms[star].beta, &terms[star].pi);
    let one = Exact::one();
    let delta = pi_star
        .compose_linear(&one, &one)
        .add_scaled(pi_star, &Exact::int(-1));
    let thetas: Vec<Option<BigRational>> = terms
        .iter()
        .enumerate()
        .map(|(j, t)| {
            (j != star)
                .then(|| rational_above(&(&t.beta.abs() * &beta_star.inv().expect("β* > 0"))))
                .flatten()
        })
        .collect();
    let mut k = from;
    while k <= MAX_EXACT_TERMS {
        let ke = Exact::int(k as i64);
        let pk = pi_star.eval(&ke);
        let rising = pk.sign() == Ordering::Greater
            && first_sign_change(&delta.compose_linear(&ke, &one)) == Extent::Unbounded;
        if rising {
            let k1 = BigRational::from_integer(BigInt::from(k + 1));
            let growth = (&k1 + BigRational::one()) / &k1;
            let mut sum = Exact::zero();
            let mut ok = true;
            for (j, t) in terms.iter().enumerate() {
                let (bound, degree) = (&t.bound, &t.degree);
                if j == star {
                    continue;
                }
                let Some(theta) = &thetas[j] else {
                    return None;
                };
                if theta >= &BigRational::one() {
                    return None;
                }
                let decreasing = theta * num_traits::pow(growth.clone(), *degree);
                if decreasing > BigRational::one() {
                    ok = false;
                    break;
                }
                let t = num_traits::pow(theta.clone(), k) * num_traits::pow(k1.clone(), *degree);
                sum = &sum + &(bound * &Exact::rational(t));
            }
            if ok && sum <= pk {
                return Some(k);
            }
        }
        k *= 2;
    }
    None
}

/// The threshold factor of a rational R, certified when the structure above applies: 0 with
/// no positive real pole; unbounded when every partial-fraction term is non-negative for every
/// radius; otherwise the largest radius proven good near the floating-point `estimate`
/// (bounded above by the exact extents in `bound`). `None` when neither applies.
pub(crate) fn certified_threshold(
    r: &StabilityFunction,
    p: &ExactPoly,
    q: &ExactPoly,
    bound: Limit,
    estimate: impl FnOnce() -> Limit,
) -> Option<Limit> {
    let g = p.gcd(q);
    let q_red = q.div_rem(&g).0;
    if q_red.degree().is_none_or(|d| d == 0) {
        return None;
    }
    if q_red.count_positive_roots() == 0 {
        return Some(Limit::Finite(0.0));
    }
    if let Some(l) = super::cubic::cubic_threshold(&p.div_rem(&g).0, &q_red) {
        return Some(l);
    }
    let pf = PartialFractions::new(p, q, r.exact_diagonal()?)?;
    if pf.good_for_every_radius() {
        return Some(Limit::Unbounded);
    }
    let est = match estimate() {
        Limit::Finite(e) => e,
        Limit::Unbounded => bound.finite()?,
    };
    certify_largest_good(est, |x| Some(pf.good(x)))
}
