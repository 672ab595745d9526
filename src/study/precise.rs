//! The convergence study in double-double arithmetic: explicit tableaux stepped on the built-in
//! problems with about 32 significant digits, so a fifth-order scheme's asymptotic regime,
//! which on most smooth problems lies below double-precision round-off (errors of 10⁻¹⁴ …
//! 10⁻²⁰ before its local orders settle on 5), becomes visible.
//!
//! * [`DoubleDouble`]: an unevaluated sum `hi + lo` of two doubles (`|lo| ≤ ulp(hi)/2`), with
//!   the error-free transformations of Dekker and Knuth (two-sum, FMA two-product) for `+ − × ÷`,
//!   `sqrt`, and `exp`, `sin`, `cos` by argument reduction and Taylor series. Its unit
//!   round-off is about 2⁻¹⁰⁶; [`EPSILON`] (2⁻¹⁰⁴) is the machine epsilon the round-off floor
//!   uses, conservatively.
//! * [`PreciseTableau`]: an explicit tableau's entries in double-double, from its exact
//!   rational entries (Dormand–Prince) or its published decimal digits (Tsitouras 5(4), see
//!   [`crate::scheme::published_digits`]); a tableau known only in doubles is taken as its doubles
//!   (whose order conditions then hold only to about 10⁻¹⁶).
//! * [`PreciseProblem`]: a built-in problem's velocity, initial state and exact solution in
//!   double-double; Van der Pol with `μ ≤` [`REFERENCE_MAX_MU`] gets a reference computed here
//!   by double-double RK4 (see [`PreciseProblem::solution_at`]).
//!
//! [`ConvergenceStudy`](super::convergence::ConvergenceStudy) runs a level in this arithmetic
//! when its [`Arithmetic`](super::convergence::Arithmetic) is
//! [`DoubleDouble`](super::convergence::Arithmetic::DoubleDouble), the scheme is explicit and
//! the case is a built-in problem: the floor below which a level counts as round-off is then
//! the same rule (`ROUNDOFF_FACTOR · ε · √steps · max‖x‖∞`) with `ε =` [`EPSILON`].
//!
//! ```
//! use stepwise::study::precise::DoubleDouble as Dd;
//! let third = Dd::from(1.0) / Dd::from(3.0);
//! // 1/3 to about 32 digits: 3·(1/3) − 1 is far below a double's ε
//! assert!((third * Dd::from(3.0) - Dd::from(1.0)).to_f64().abs() < 1e-31);
//! assert!((Dd::from(1.0).exp().hi() - std::f64::consts::E).abs() <= f64::EPSILON);
//! ```
//!
//! # References
//! T. J. Dekker, "A floating-point technique for extending the available precision", Numer.
//! Math. 18 (1971); Y. Hida, X. S. Li and D. H. Bailey, "Library for double-double and
//! quad-double arithmetic" (QD), 2007 (the algorithms of `+`, `×`, `÷`, `sqrt`).

use crate::integrate::Stats;
use crate::scheme::{Scheme, exact::rational_to_f64};
use crate::study::problems::{Problem, ProblemKind, REFERENCE_MAX_MU};
use num_rational::BigRational;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// The machine epsilon the double-double round-off floor uses: 2⁻¹⁰⁴ (four times the unit
/// round-off 2⁻¹⁰⁶ of the algorithms here, which lose a few units in the last place).
pub const EPSILON: f64 = 4.930380657631324e-32;

/// A double-double number `hi + lo` (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd, Default)]
pub struct DoubleDouble {
    hi: f64,
    lo: f64,
}

/// `(s, e)` with `s = fl(a + b)` and `a + b = s + e` exactly (Knuth's two-sum).
#[inline]
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

/// [`two_sum`] when `|a| ≥ |b|` (Dekker's fast two-sum).
#[inline]
fn quick_two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    (s, b - (s - a))
}

/// `(p, e)` with `p = fl(a b)` and `a b = p + e` exactly (by the fused multiply-add).
#[inline]
fn two_prod(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    (p, a.mul_add(b, -p))
}

impl DoubleDouble {
    /// Zero.
    pub const ZERO: Self = Self { hi: 0.0, lo: 0.0 };
    /// One.
    pub const ONE: Self = Self { hi: 1.0, lo: 0.0 };
    /// π/2 to double-double accuracy.
    pub const FRAC_PI_2: Self = Self {
        hi: std::f64::consts::FRAC_PI_2,
        lo: 6.123233995736766e-17,
    };
    /// ln 2 to double-double accuracy.
    pub const LN_2: Self = Self {
        hi: std::f64::consts::LN_2,
        lo: 2.3190468138462996e-17,
    };

    /// The number `hi + lo` (renormalised, so `|lo| ≤ ulp(hi)/2`).
    pub fn new(hi: f64, lo: f64) -> Self {
        let (hi, lo) = two_sum(hi, lo);
        Self { hi, lo }
    }

    /// The leading double.
    pub fn hi(self) -> f64 {
        self.hi
    }

    /// The trailing double.
    pub fn lo(self) -> f64 {
        self.lo
    }

    /// The nearest double.
    pub fn to_f64(self) -> f64 {
        self.hi + self.lo
    }

    /// True when both parts are finite.
    pub fn is_finite(self) -> bool {
        self.hi.is_finite() && self.lo.is_finite()
    }

    /// `|self|`.
    pub fn abs(self) -> Self {
        if self.hi < 0.0 || (self.hi == 0.0 && self.lo < 0.0) {
            -self
        } else {
            self
        }
    }

    /// `self · 2ⁿ` (exact).
    pub fn ldexp(self, n: i32) -> Self {
        let f = 2f64.powi(n);
        Self {
            hi: self.hi * f,
            lo: self.lo * f,
        }
    }

    /// A rational number to double-double accuracy (the nearest double, then the nearest double
    /// to the remainder).
    pub fn from_rational(r: &BigRational) -> Self {
        let hi = rational_to_f64(r);
        match BigRational::from_float(hi) {
            Some(h) => Self::new(hi, rational_to_f64(&(r - h))),
            None => Self { hi, lo: 0.0 },
        }
    }

    /// A decimal numeral (`-0.0084806554923569885444268742502307746751`, `1e-3`) to
    /// double-double accuracy, exactly as a rational number and then rounded; `None` when it is
    /// not one.
    pub fn parse_decimal(s: &str) -> Option<Self> {
        let s = s.trim();
        let (mantissa, exponent) = match s.split_once(['e', 'E']) {
            Some((m, e)) => (m, e.parse::<i32>().ok()?),
            None => (s, 0),
        };
        let (neg, digits) = match mantissa.strip_prefix('-') {
            Some(rest) => (true, rest),
            None => (false, mantissa.strip_prefix('+').unwrap_or(mantissa)),
        };
        let (int, frac) = digits.split_once('.').unwrap_or((digits, ""));
        if int.is_empty() && frac.is_empty()
            || !(int.bytes().chain(frac.bytes())).all(|c| c.is_ascii_digit())
            || int.len() + frac.len() > 400
            || exponent.unsigned_abs() > 400
        {
            return None;
        }
        let n: num_bigint::BigInt = format!("{int}{frac}").parse().ok()?;
        let n = if neg { -n } else { n };
        let shift = exponent - frac.len() as i32;
        let ten = num_bigint::BigInt::from(10);
        let r = if shift >= 0 {
            BigRational::from_integer(n * num_traits::pow(ten, shift as usize))
        } else {
            BigRational::new(n, num_traits::pow(ten, (-shift) as usize))
        };
        Some(Self::from_rational(&r))
    }

    /// `√self` (NaN for negative numbers; one Newton step from the double square root).
    pub fn sqrt(self) -> Self {
        if self.hi <= 0.0 {
            return if self.hi == 0.0 {
                Self::ZERO
            } else {
                Self::from(f64::NAN)
            };
        }
        let x = 1.0 / self.hi.sqrt();
        let ax = Self::from(self.hi * x);
        let (sq, e) = two_prod(ax.hi, ax.hi);
        let diff = (self - Self::new(sq, e)).hi * (x * 0.5);
        ax + Self::from(diff)
    }

    /// `e^self`: `self = k ln 2 + r` with `|r| ≤ ln 2 / 2`, `e^r` by its Taylor series to
    /// below 2⁻¹¹⁰, times `2ᵏ`. Overflows to +∞ and underflows to 0 as a double would.
    pub fn exp(self) -> Self {
        if self.hi.is_nan() {
            return self;
        }
        if self.hi > 709.0 {
            return Self::from(f64::INFINITY);
        }
        if self.hi < -745.0 {
            return Self::ZERO;
        }
        let k = (self.hi / Self::LN_2.hi).round();
        let r = self - Self::LN_2 * Self::from(k);
        let (mut term, mut sum) = (Self::ONE, Self::ONE);
        for n in 1..40 {
            term = term * r / Self::from(f64::from(n));
            sum = sum + term;
            if term.hi.abs() < 1e-34 {
                break;
            }
        }
        sum.ldexp(k as i32)
    }

    /// `(sin self, cos self)`: `self = k π/2 + r` with `|r| ≤ π/4`, Taylor series of both to
    /// below 2⁻¹¹⁰, rotated by the quadrant k. Accurate to double-double precision for
    /// `|self|` up to about 10⁶ (the reduction uses π/2 to 106 bits).
    pub fn sin_cos(self) -> (Self, Self) {
        if !self.is_finite() {
            let nan = Self::from(f64::NAN);
            return (nan, nan);
        }
        let k = (self.hi / Self::FRAC_PI_2.hi).round();
        let r = self - Self::FRAC_PI_2 * Self::from(k);
        let r2 = r * r;
        // sin r = r Σ (−r²)ⁿ/(2n+1)!, cos r = Σ (−r²)ⁿ/(2n)!
        let (mut s_term, mut s) = (r, r);
        let (mut c_term, mut c) = (Self::ONE, Self::ONE);
        for n in 1..30 {
            let n = f64::from(n);
            s_term = -(s_term * r2) / Self::from((2.0 * n) * (2.0 * n + 1.0));
            c_term = -(c_term * r2) / Self::from((2.0 * n - 1.0) * (2.0 * n));
            s = s + s_term;
            c = c + c_term;
            if c_term.hi.abs() < 1e-34 && s_term.hi.abs() < 1e-34 {
                break;
            }
        }
        match (k as i64).rem_euclid(4) {
            0 => (s, c),
            1 => (c, -s),
            2 => (-s, -c),
            _ => (-c, s),
        }
    }

    /// `sin self` (see [`sin_cos`](Self::sin_cos)).
    pub fn sin(self) -> Self {
        self.sin_cos().0
    }

    /// `cos self` (see [`sin_cos`](Self::sin_cos)).
    pub fn cos(self) -> Self {
        self.sin_cos().1
    }
}

impl From<f64> for DoubleDouble {
    fn from(v: f64) -> Self {
        Self { hi: v, lo: 0.0 }
    }
}

impl Neg for DoubleDouble {
    type Output = Self;
    fn neg(self) -> Self {
        Self {
            hi: -self.hi,
            lo: -self.lo,
        }
    }
}

impl Add for DoubleDouble {
    type Output = Self;
    /// QD's accurate ("IEEE") double-double addition.
    fn add(self, b: Self) -> Self {
        let (s1, s2) = two_sum(self.hi, b.hi);
        let (t1, t2) = two_sum(self.lo, b.lo);
        let (s1, s2) = quick_two_sum(s1, s2 + t1);
        let (hi, lo) = quick_two_sum(s1, s2 + t2);
        if hi.is_finite() {
            Self { hi, lo }
        } else {
            Self::from(self.hi + b.hi)
        }
    }
}

impl Sub for DoubleDouble {
    type Output = Self;
    fn sub(self, b: Self) -> Self {
        self + (-b)
    }
}

impl Mul for DoubleDouble {
    type Output = Self;
    fn mul(self, b: Self) -> Self {
        let (p1, p2) = two_prod(self.hi, b.hi);
        let p2 = p2 + (self.hi * b.lo + self.lo * b.hi);
        let (hi, lo) = quick_two_sum(p1, p2);
        if hi.is_finite() {
            Self { hi, lo }
        } else {
            Self::from(self.hi * b.hi)
        }
    }
}

impl Div for DoubleDouble {
    type Output = Self;
    /// QD's accurate division (three quotient digits).
    fn div(self, b: Self) -> Self {
        let q1 = self.hi / b.hi;
        if !q1.is_finite() {
            return Self::from(q1);
        }
        let r = self - b * Self::from(q1);
        let q2 = r.hi / b.hi;
        let r = r - b * Self::from(q2);
        let q3 = r.hi / b.hi;
        let (q1, q2) = quick_two_sum(q1, q2);
        Self { hi: q1, lo: q2 } + Self::from(q3)
    }
}

/// An explicit tableau's entries in double-double (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct PreciseTableau {
    /// The strictly lower rows of A (row i has i entries).
    pub a: Vec<Vec<DoubleDouble>>,
    /// The weights b.
    pub b: Vec<DoubleDouble>,
    /// The nodes c.
    pub c: Vec<DoubleDouble>,
    /// First same as last: the last row of A is b and `c_s = 1` (the last slope is the next
    /// step's first).
    pub fsal: bool,
    /// Where the entries came from: `"exact"` (rational), `"digits"` (published decimals) or
    /// `"double"` (the tableau's doubles taken as exact).
    pub source: &'static str,
}

impl PreciseTableau {
    /// The tableau of an explicit `scheme`, or `None` when it is not explicit (or its exact
    /// entries are irrational: ℚ(√d) tableaux are taken from their doubles only when they
    /// have no exact form at all).
    pub fn of(scheme: &Scheme) -> Option<Self> {
        let tab = scheme.tableau();
        if !tab.is_explicit() {
            return None;
        }
        let s = tab.stages();
        let fsal = tab.is_fsal();
        if let Some(e) = tab.exact() {
            if e.field != 1 {
                return None;
            }
            let q =
                |v: &crate::scheme::exact::Exact| v.as_rational().map(DoubleDouble::from_rational);
            return Some(Self {
                a: (0..s)
                    .map(|i| e.a[i][..i].iter().map(q).collect::<Option<Vec<_>>>())
                    .collect::<Option<Vec<_>>>()?,
                b: e.b.iter().map(q).collect::<Option<Vec<_>>>()?,
                c: e.c.iter().map(q).collect::<Option<Vec<_>>>()?,
                fsal,
                source: "exact",
            });
        }
        if let Some(d) = crate::scheme::published_digits(scheme.id()) {
            let p = |v: &&str| DoubleDouble::parse_decimal(v).expect("catalogue digits");
            let t = Self {
                a: d.a.iter().map(|r| r.iter().map(p).collect()).collect(),
                b: d.b.iter().map(p).collect(),
                c: d.c.iter().map(p).collect(),
                fsal,
                source: "digits",
            };
            // the digits are the scheme's only if they round to its doubles
            let same = |x: &[DoubleDouble], y: &[f64]| {
                x.len() == y.len()
                    && x.iter()
                        .zip(y)
                        .all(|(a, b)| a.to_f64().to_bits() == b.to_bits())
            };
            if (0..s).all(|i| same(&t.a[i], &tab.a()[i][..i]))
                && same(&t.b, tab.b())
                && same(&t.c, tab.c())
            {
                return Some(t);
            }
        }
        Some(Self {
            a: (0..s)
                .map(|i| tab.a()[i][..i].iter().map(|&v| v.into()).collect())
                .collect(),
            b: tab.b().iter().map(|&v| v.into()).collect(),
            c: tab.c().iter().map(|&v| v.into()).collect(),
            fsal,
            source: "double",
        })
    }

    /// The number of stages.
    pub fn stages(&self) -> usize {
        self.b.len()
    }
}

/// A built-in problem in double-double: velocity, initial state and solution (see the module
/// docs). Built by [`PreciseProblem::of`].
#[derive(Debug, Clone, PartialEq)]
pub struct PreciseProblem {
    kind: ProblemKind,
    x0: Vec<DoubleDouble>,
}

/// Steps per unit time of the coarsest of the three double-double RK4 runs behind the Van der
/// Pol reference (the others take twice and four times as many).
pub const REFERENCE_STEPS_PER_UNIT: f64 = 4096.0;

/// The accuracy (max norm) of the double-double Van der Pol reference at `μ ≤ 10` over its
/// default span: RK4 at 2⁻¹², 2⁻¹³ and 2⁻¹⁴ extrapolated twice (Richardson on the h⁴ and the
/// h⁵ term) leaves an `O(Δt⁶)` error. Measured on `van-der-pol:mu=1`: the same
/// extrapolation from 2⁻¹¹ differs from it by 3.1·10⁻²³, 63× its own error (the h⁶ ratio), so
/// this one is accurate to about 5·10⁻²⁵; the test
/// `van_der_pol_reference_is_accurate_to_its_tolerance` checks it against the extrapolation
/// from 2⁻¹³.
pub const REFERENCE_TOLERANCE: f64 = 1e-23;

impl PreciseProblem {
    /// The double-double form of `problem`, from its default initial state.
    pub fn of(problem: &Problem) -> Self {
        Self {
            kind: problem.kind(),
            x0: problem
                .initial_state()
                .into_iter()
                .map(DoubleDouble::from)
                .collect(),
        }
    }

    /// The initial state.
    pub fn initial_state(&self) -> &[DoubleDouble] {
        &self.x0
    }

    /// `out = v(t, x)` in double-double.
    pub fn velocity(&self, t: DoubleDouble, x: &[DoubleDouble], out: &mut [DoubleDouble]) {
        type D = DoubleDouble;
        match self.kind {
            ProblemKind::Decay { lambda } => out[0] = D::from(lambda) * x[0],
            ProblemKind::Rotation { omega } => {
                out[0] = -(D::from(omega) * x[1]);
                out[1] = D::from(omega) * x[0];
            }
            ProblemKind::CubicDecay => out[0] = -(x[0] * x[0] * x[0]),
            ProblemKind::Spring { k } => {
                out[0] = x[1];
                out[1] = -(D::from(k) * x[0]);
            }
            ProblemKind::VanDerPol { mu } => {
                out[0] = x[1];
                out[1] = D::from(mu) * ((D::ONE - x[0] * x[0]) * x[1] - x[0]);
            }
            ProblemKind::Robertson => {
                let (a, b, c) = (x[0], x[1], x[2]);
                let (k1, k2, k3) = (D::from(0.04), D::from(1e4), D::from(3e7));
                out[0] = -(k1 * a) + k2 * b * c;
                out[2] = k3 * b * b;
                out[1] = k1 * a - k2 * b * c - k3 * b * b;
            }
            ProblemKind::TimeDependent => out[0] = t.cos() * x[0],
            ProblemKind::Logistic => out[0] = x[0] * (D::ONE - x[0]),
            ProblemKind::Vortex => {
                let g = D::ONE / (D::ONE + x[0] * x[0] + x[1] * x[1]);
                out[0] = -(x[1] * g);
                out[1] = x[0] * g;
            }
        }
    }

    /// The exact solution at `t`, where the problem has one (as [`Problem::exact`]).
    pub fn exact(&self, t: DoubleDouble) -> Option<Vec<DoubleDouble>> {
        type D = DoubleDouble;
        let x0 = &self.x0;
        Some(match self.kind {
            ProblemKind::Decay { lambda } => vec![x0[0] * (D::from(lambda) * t).exp()],
            ProblemKind::Rotation { omega } => {
                let (s, c) = (D::from(omega) * t).sin_cos();
                vec![c, s]
            }
            ProblemKind::CubicDecay => {
                vec![x0[0] / (D::ONE + D::from(2.0) * x0[0] * x0[0] * t).sqrt()]
            }
            ProblemKind::Spring { k } => {
                let w = D::from(k).sqrt();
                let (s, c) = (w * t).sin_cos();
                vec![c, -(w * s)]
            }
            ProblemKind::TimeDependent => vec![x0[0] * t.sin().exp()],
            ProblemKind::Logistic => {
                vec![D::ONE / (D::ONE + (D::ONE / x0[0] - D::ONE) * (-t).exp())]
            }
            ProblemKind::Vortex => {
                let w = t / (D::ONE + x0[0] * x0[0] + x0[1] * x0[1]);
                let (s, c) = w.sin_cos();
                vec![c * x0[0] - s * x0[1], s * x0[0] + c * x0[1]]
            }
            ProblemKind::VanDerPol { .. } | ProblemKind::Robertson => return None,
        })
    }

    /// The solution at `times` (sorted, `≥ 0`) and its accuracy: the exact one (accuracy 0), or
    /// for Van der Pol with `μ ≤` [`REFERENCE_MAX_MU`] the double-double RK4 reference
    /// ([`richardson_reference`](Self::richardson_reference) from
    /// [`REFERENCE_STEPS_PER_UNIT`]), accurate to [`REFERENCE_TOLERANCE`], computed once per
    /// process for each μ and set of times; `None` otherwise.
    pub fn solution_at(&self, times: &[DoubleDouble]) -> Option<(Vec<Vec<DoubleDouble>>, f64)> {
        if times.windows(2).any(|w| w[1] < w[0])
            || times.iter().any(|t| t.hi.is_nan() || t.hi < 0.0)
        {
            return None;
        }
        if self.exact(DoubleDouble::ZERO).is_some() {
            let x = times
                .iter()
                .map(|&t| self.exact(t))
                .collect::<Option<_>>()?;
            return Some((x, 0.0));
        }
        match self.kind {
            ProblemKind::VanDerPol { mu } if mu <= REFERENCE_MAX_MU => {
                type Cache = Vec<(Vec<u64>, Option<Vec<Vec<DoubleDouble>>>)>;
                static CACHE: std::sync::Mutex<Cache> = std::sync::Mutex::new(Vec::new());
                let key: Vec<u64> = std::iter::once(mu.to_bits())
                    .chain(
                        self.x0
                            .iter()
                            .flat_map(|v| [v.hi.to_bits(), v.lo.to_bits()]),
                    )
                    .chain(times.iter().flat_map(|t| [t.hi.to_bits(), t.lo.to_bits()]))
                    .collect();
                let mut cache = CACHE.lock().unwrap_or_else(|e| e.into_inner());
                let x = match cache.iter().find(|(k, _)| *k == key) {
                    Some((_, x)) => x.clone(),
                    None => {
                        let x = self.richardson_reference(times, REFERENCE_STEPS_PER_UNIT);
                        if cache.len() >= 16 {
                            cache.remove(0);
                        }
                        cache.push((key, x.clone()));
                        x
                    }
                };
                Some((x?, REFERENCE_TOLERANCE))
            }
            _ => None,
        }
    }

    /// RK4 at about `P = per_unit`, `2P` and `4P` steps per unit time between `times`
    /// (`x₁, x₂, x₄`), extrapolated twice: `y_k = (16 x_{2k} − x_k)/15` removes the `h⁴` term,
    /// `(32 y₂ − y₁)/31` the `h⁵` term, leaving `O(h⁶)`.
    pub fn richardson_reference(
        &self,
        times: &[DoubleDouble],
        per_unit: f64,
    ) -> Option<Vec<Vec<DoubleDouble>>> {
        let runs = [1.0, 2.0, 4.0].map(|f| self.rk4_through(times, f * per_unit));
        let [Some(x1), Some(x2), Some(x4)] = runs else {
            return None;
        };
        let d = DoubleDouble::from;
        let once = |c: DoubleDouble, f: DoubleDouble| (d(16.0) * f - c) / d(15.0);
        Some(
            (0..times.len())
                .map(|i| {
                    (0..x1[i].len())
                        .map(|e| {
                            let (y1, y2) = (once(x1[i][e], x2[i][e]), once(x2[i][e], x4[i][e]));
                            (d(32.0) * y2 - y1) / d(31.0)
                        })
                        .collect()
                })
                .collect(),
        )
    }

    fn rk4_through(&self, times: &[DoubleDouble], per_unit: f64) -> Option<Vec<Vec<DoubleDouble>>> {
        let rk4 = PreciseTableau::of(&crate::scheme::rk4())?;
        let mut stepper = PreciseStepper::new(rk4, self.x0.len());
        let (mut t, mut x) = (DoubleDouble::ZERO, self.x0.clone());
        let mut out = Vec::with_capacity(times.len());
        for &target in times {
            let n = ((target - t).to_f64() * per_unit).ceil().max(0.0) as u64;
            if n > 0 {
                let dt = (target - t) / DoubleDouble::from(n as f64);
                let start = t;
                for i in 0..n {
                    let ti = start + dt * DoubleDouble::from(i as f64);
                    if !stepper.step(self, ti, &mut x, dt) {
                        return None;
                    }
                }
            }
            t = target;
            out.push(x.clone());
        }
        Some(out)
    }
}

/// An explicit Runge–Kutta step in double-double, stage by stage (a first-same-as-last
/// tableau reuses its last slope, as [`crate::integrate::ExplicitRk`] does), counting steps and
/// v-evaluations in [`Stats`].
#[derive(Debug, Clone)]
pub struct PreciseStepper {
    tab: PreciseTableau,
    k: Vec<Vec<DoubleDouble>>,
    y: Vec<DoubleDouble>,
    /// `k[s−1]` is the slope at the current state and time (FSAL).
    last_known: bool,
    /// The counters.
    pub stats: Stats,
}

impl PreciseStepper {
    /// A stepper for `tab` on a system of dimension `n`.
    pub fn new(tab: PreciseTableau, n: usize) -> Self {
        let s = tab.stages();
        Self {
            tab,
            k: vec![vec![DoubleDouble::ZERO; n]; s],
            y: vec![DoubleDouble::ZERO; n],
            last_known: false,
            stats: Stats::default(),
        }
    }

    /// One step of size `dt` from `(t, x)`; false (and `x` unchanged) when the new state is
    /// not finite. Consecutive calls must continue from the state the previous one returned
    /// (the FSAL slope is reused).
    pub fn step(
        &mut self,
        problem: &PreciseProblem,
        t: DoubleDouble,
        x: &mut [DoubleDouble],
        dt: DoubleDouble,
    ) -> bool {
        let s = self.tab.stages();
        let first = if self.tab.fsal && self.last_known {
            self.k.swap(0, s - 1);
            1
        } else {
            0
        };
        for i in first..s {
            let (done, rest) = self.k.split_at_mut(i);
            let ti = t + self.tab.c[i] * dt;
            for (e, ye) in self.y.iter_mut().enumerate() {
                let mut v = x[e];
                for (aij, kj) in self.tab.a[i].iter().zip(done.iter()) {
                    if aij.hi != 0.0 {
                        v = v + dt * *aij * kj[e];
                    }
                }
                *ye = v;
            }
            problem.velocity(ti, &self.y, &mut rest[0]);
            self.stats.v_evaluations += 1;
        }
        let new: Vec<DoubleDouble> = if self.tab.fsal {
            self.y.clone()
        } else {
            (0..x.len())
                .map(|e| {
                    self.tab
                        .b
                        .iter()
                        .zip(&self.k)
                        .filter(|(bi, _)| bi.hi != 0.0)
                        .fold(x[e], |v, (bi, ki)| v + dt * *bi * ki[e])
                })
                .collect()
        };
        if !new.iter().all(|v| v.is_finite()) {
            self.last_known = false;
            return false;
        }
        x.copy_from_slice(&new);
        self.last_known = self.tab.fsal;
        self.stats.steps += 1;
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    type D = DoubleDouble;

    /// `|a − b| ≤ tol · |b|`, with `b` given as 40 decimal digits (computed independently, in
    /// 45-digit arithmetic).
    fn close(a: D, digits: &str, tol: f64) {
        let b = D::parse_decimal(digits).unwrap();
        let d = (a - b).abs().to_f64();
        assert!(d <= tol * b.abs().to_f64(), "{a:?} vs {digits}: {d:e}");
    }

    #[test]
    fn arithmetic_and_functions_reach_about_32_digits() {
        let tol = 1e-30;
        close(
            D::ONE.exp(),
            "2.718281828459045235360287471352662497757",
            tol,
        );
        close(
            D::from(-10.0).exp(),
            "0.00004539992976248485153559151556055061023792",
            tol,
        );
        close(
            D::from(5.5).exp(),
            "244.6919322642203879151889495118393501842",
            tol,
        );
        close(
            D::from(-0.3).exp(),
            "0.7408182206817178742916082359446519848763",
            tol,
        );
        close(
            D::ONE.cos(),
            "0.5403023058681397174009366074429766037323",
            tol,
        );
        close(
            D::ONE.sin(),
            "0.8414709848078965066525023216302989996226",
            tol,
        );
        close(
            D::from(100.0).sin(),
            "-0.506365641109758793656557610459785432065",
            tol,
        );
        close(
            D::from(100.0).cos(),
            "0.8623188722876839341019385139508425355101",
            tol,
        );
        close(
            D::from(-2.5).sin(),
            "-0.5984721441039564940518547021861622717036",
            tol,
        );
        close(
            D::from(-2.5).cos(),
            "-0.8011436155469337148335027904673516644286",
            tol,
        );
        close(
            D::from(5.0).sin().exp(),
            "0.3833049951722714053006742989927169943242",
            tol,
        );
        close(
            D::from(2.0).sqrt(),
            "1.41421356237309504880168872420969807857",
            tol,
        );
        // the double 2π: its half is π less about 1.2e-16, where sine is the remainder
        let half_tau = D::from(std::f64::consts::TAU) / D::from(2.0);
        close(
            half_tau.cos(),
            "-0.9999999999999999999999999999999925012011",
            tol,
        );
        close(
            half_tau.sin(),
            "1.224646799147353177226065932274997997083e-16",
            1e-15,
        );
        // exact operations
        let third = D::ONE / D::from(3.0);
        assert!((third * D::from(3.0) - D::ONE).abs().to_f64() < 1e-32);
        assert!(D::from(f64::MAX).exp().to_f64().is_infinite());
        assert_eq!(D::from(-1e4).exp(), D::ZERO);
        assert!(D::from(-1.0).sqrt().to_f64().is_nan());
        assert!(!D::from(f64::NAN).sin().is_finite());
    }

    #[test]
    fn decimals_and_rationals_round_to_the_nearest_double_double() {
        let r = BigRational::new(1.into(), 10.into());
        let tenth = D::from_rational(&r);
        assert_eq!(tenth.hi().to_bits(), 0.1f64.to_bits());
        // 0.1 − fl(0.1) = −5.551115123125783e-18 (to 16 digits)
        assert!((tenth.lo() + 5.551115123125783e-18).abs() < 1e-32);
        assert_eq!(D::parse_decimal("0.1"), Some(tenth));
        assert_eq!(D::parse_decimal("1e-1"), Some(tenth));
        assert_eq!(D::parse_decimal("-25e-2"), Some(D::from(-0.25)));
        for bad in ["", "-", "1.2.3", "0x1", "1e", "nan"] {
            assert_eq!(D::parse_decimal(bad), None, "{bad}");
        }
    }

    #[test]
    fn precise_tableaux_come_from_exact_entries_or_published_digits() {
        let dp = PreciseTableau::of(&crate::scheme::dormand_prince()).unwrap();
        assert_eq!((dp.source, dp.fsal, dp.stages()), ("exact", true, 7));
        let ts = PreciseTableau::of(&crate::scheme::tsitouras5()).unwrap();
        assert_eq!((ts.source, ts.fsal), ("digits", true));
        // the consistency condition Σ b = 1 to double-double accuracy (the doubles: ~1e-16)
        for t in [&dp, &ts] {
            let sum = t.b.iter().fold(D::ZERO, |s, &b| s + b);
            assert!((sum - D::ONE).abs().to_f64() < 1e-30, "{sum:?}");
        }
        let doubles: f64 = crate::scheme::tsitouras5().tableau().b().iter().sum();
        assert!((doubles - 1.0).abs() > 1e-18);
        assert!(PreciseTableau::of(&crate::scheme::backward_euler()).is_none());
    }
}
