//! Monotonicity: the monotone interval, the threshold factor of R, and the SSP coefficient of the
//! method.
//!
//! * `monotone_limit`: the largest r with `0 ≤ R(x) ≤ 1` on `[−r, 0]` — on the test equation with
//!   real negative λ the numerical solution decays without sign flips (the lecture's
//!   "Monotonicity" slide).
//! * `threshold_factor`: the largest r such that R is absolutely monotonic on `[−r, 0]` (R and all
//!   its derivatives ≥ 0). Then R maps the disk `|z + r| ≤ r` into the unit disk and the method is
//!   contractive there for any linear problem that Forward Euler keeps contractive at step `Δt/r`.
//! * `ssp_coefficient`: the same radius for the *method* (Kraaijevanger's absolute monotonicity
//!   radius of the tableau), which governs nonlinear problems: the method keeps monotone any
//!   problem that Forward Euler keeps monotone, at C times Forward Euler's step.
//!
//! # References
//! J. F. B. M. Kraaijevanger, "Absolute monotonicity of polynomials occurring in the numerical
//! solution of initial value problems", Numer. Math. 48 (1986) 303–322;
//! J. F. B. M. Kraaijevanger, "Contractivity of Runge–Kutta methods", BIT 31 (1991) 482–528;
//! D. I. Ketcheson, "Computation of optimal monotonicity preserving general linear methods",
//! Math. Comp. 78 (2009), Section 2 (the K-matrix formulation used here).

use super::Limit;
use super::amplification::{MAX_EXACT_MARGIN_DEGREE, StabilityFunction, series_quotient};
use super::exact_poly::{ExactPoly, first_sign_change, floor_f64};
use super::isolate::{IntPoly, first_sign_change_int};
use super::poly::{Polynomial, march, nonneg_extent, nonneg_extent_refined};
use super::stability::real_stability_limit;
use super::stability::{MAX_INTEGER_MARGIN_DEGREE, rational_coeffs};
use crate::scheme::ButcherTableau;
use crate::scheme::exact::Exact;
use num_bigint::BigInt;
use num_integer::Integer;
use num_rational::BigRational;
use num_traits::{One, Signed, Zero};

use nalgebra::DMatrix;

mod cubic;
mod rational;

/// The largest r with `0 ≤ R(x) ≤ 1` for all `x ∈ [−r, 0]`.
///
/// ```
/// # use stepwise::analysis::{StabilityFunction, monotone_limit, Limit};
/// let fe = StabilityFunction::from_tableau(stepwise::scheme::forward_euler().tableau());
/// assert_eq!(monotone_limit(&fe), Limit::Finite(1.0));
/// ```
pub fn monotone_limit(r: &StabilityFunction) -> Limit {
    monotone_limit_within(r, real_stability_limit(r))
}

/// [`monotone_limit`] given the real stability limit (computed once by the caller).
pub(crate) fn monotone_limit_within(r: &StabilityFunction, real: Limit) -> Limit {
    monotone_limit_certified(r, real).0
}

/// [`monotone_limit_within`] and whether the sign part `R(−τ) ≥ 0` was isolated exactly (the
/// real limit passed in carries its own certificate).
pub(crate) fn monotone_limit_certified(r: &StabilityFunction, real: Limit) -> (Limit, bool) {
    if let Some((p, q)) = exact_small(r) {
        let m1 = Exact::int(-1);
        let pq = p.scale_argument(&m1).mul(&q.scale_argument(&m1));
        return (real.min(first_sign_change(&pq).limit()), true);
    }
    if let Some(e) = r.integer_form().and_then(|f| f.nonnegative_extent()) {
        return (real.min(e.limit()), true);
    }
    if let Some((p, q)) = r.exact()
        && p.degree().unwrap_or(0) + q.degree().unwrap_or(0) <= MAX_INTEGER_MARGIN_DEGREE
    {
        let m1 = Exact::int(-1);
        let pq = p.scale_argument(&m1).mul(&q.scale_argument(&m1));
        if let Some(e) =
            rational_coeffs(&pq).and_then(|c| first_sign_change_int(&IntPoly::from_rationals(&c)))
        {
            return (real.min(e.limit()), true);
        }
    }
    (monotone_limit_float(r, real), false)
}

/// [`monotone_limit_within`] in floating point (float tableaux, ℚ(√d) beyond degree 40).
fn monotone_limit_float(r: &StabilityFunction, real: Limit) -> Limit {
    if r.has_stage_evaluation() {
        // Sampled on R(−τ) through the stages, as far as the real limit.
        let Limit::Finite(x) = real else {
            return real;
        };
        let value = |t: f64| {
            let v = r.amplification_real(-t);
            v / (1.0 + v.abs())
        };
        return march(&value, 0.0, x, 4096).map_or(real, Limit::Finite);
    }
    let p = r.numerator().scale_argument(-1.0);
    let q = r.denominator().scale_argument(-1.0);
    let (pa, qa) = (p.abs(), q.abs());
    let direct = |t: f64| {
        (p.eval(t) * q.eval(t)) / (pa.eval(t.abs()) * qa.eval(t.abs())).max(f64::MIN_POSITIVE)
    };
    let sign = nonneg_extent_refined(&p.mul(&q), &p.abs().mul(&q.abs()), &direct);
    real.min(sign)
}

/// The exact P and Q when their degrees allow exact root isolation.
fn exact_small(r: &StabilityFunction) -> Option<(&ExactPoly, &ExactPoly)> {
    let (p, q) = r.exact()?;
    let deg = p.degree().unwrap_or(0) + q.degree().unwrap_or(0);
    (deg <= MAX_EXACT_MARGIN_DEGREE && !r.prefers_integer_isolation()).then_some((p, q))
}

/// The exact numerators of `R^{(k)}(−τ)`, k = 0..=k_max (see [`derivative_numerators`]).
fn exact_derivative_numerators(p: &ExactPoly, q: &ExactPoly, k_max: usize) -> Vec<ExactPoly> {
    let dq = q.derivative();
    let mut n = p.clone();
    let mut out = Vec::new();
    for k in 0..=k_max {
        out.push(n.scale_argument(&Exact::int(-1)));
        n = n
            .derivative()
            .mul(q)
            .add_scaled(&n.mul(&dq), &Exact::int(-((k + 1) as i64)));
    }
    out
}

/// `R^{(k)}(−τ)` numerators for k = 0..=k_max as polynomials in τ, with their term scales, using
/// `R^{(k)} = N_k / Q^{k+1}`, `N_{k+1} = N_k' Q − (k+1) N_k Q'`.
fn derivative_numerators(r: &StabilityFunction, k_max: usize) -> Vec<(Polynomial, Polynomial)> {
    let q = r.denominator();
    let dq = q.derivative();
    let mut n = r.numerator().clone();
    let mut n_abs = n.abs();
    let mut out = Vec::new();
    for k in 0..=k_max {
        out.push((n.scale_argument(-1.0), n_abs.clone()));
        let next = n
            .derivative()
            .mul(q)
            .add_scaled(&n.mul(&dq), -((k + 1) as f64));
        n_abs = n_abs
            .derivative()
            .mul(&q.abs())
            .add_scaled(&n_abs.mul(&dq.abs()), (k + 1) as f64);
        n = next;
    }
    out
}

/// Taylor coefficients of R about `x0` (n of them), and their term scales.
fn taylor_at(r: &StabilityFunction, x0: f64, n: usize) -> Vec<f64> {
    let shift = |p: &Polynomial| -> Vec<f64> {
        // p(x0 + h) coefficients in h: c_k = p^{(k)}(x0)/k!
        let mut d = p.clone();
        let mut out = Vec::new();
        let mut fact = 1.0;
        for k in 0..=p.degree().unwrap_or(0) {
            if k > 0 {
                fact *= k as f64;
            }
            out.push(d.eval(x0) / fact);
            d = d.derivative();
        }
        out
    };
    series_quotient(&shift(r.numerator()), &shift(r.denominator()), n)
}

/// Whether every Taylor coefficient of R at `−rad` (the first `n` of them) is ≥ 0, allowing for
/// round-off relative to the largest coefficient's size at that order.
fn absolutely_monotone_at(r: &StabilityFunction, rad: f64, n: usize) -> bool {
    nonnegative_coefficients(&taylor_at(r, -rad, n))
}

/// Every coefficient ≥ 0 up to round-off relative to its neighbours' size.
fn nonnegative_coefficients(c: &[f64]) -> bool {
    // Round-off in c_k is of the size of its neighbours (the recurrence mixes them), so a
    // coefficient counts as negative when it is below −1e-12 of its local scale. A tolerance
    // relative to the largest coefficient would let geometrically decaying negative
    // coefficients of high order pass.
    (0..c.len()).all(|k| {
        let lo = k.saturating_sub(1);
        let hi = (k + 1).min(c.len() - 1);
        let local = c[lo..=hi].iter().map(|v| v.abs()).fold(0.0_f64, f64::max);
        c[k] >= -1e-12 * local
    })
}

/// The threshold factor (absolute monotonicity radius) of R: the largest r such that R and all its
/// derivatives are ≥ 0 on `[−r, 0]`. Since a Taylor expansion about `−r` with non-negative
/// coefficients stays non-negative to its right, this is the largest r at which every derivative
/// of R is ≥ 0, and the set of good r is an interval.
///
/// For exact tableaux the result is certified, a lower bound within 2⁻⁴⁶ relative:
/// * polynomial R (explicit methods): the smallest of the exact non-negativity extents of the
///   finitely many derivatives (Sturm), or, past margin degree 40, the largest radius at which
///   one integer Taylor shift of P shows every coefficient ≥ 0;
/// * rational R: exactly 0 when R has no positive real pole (Pringsheim); for Q a cubic with a
///   dominant real pole and a complex pair (three-stage Radau IIA) the point where the complex
///   poles become the nearer ones (`cubic.rs`); and for diagonally implicit tableaux an exact
///   decision from R's partial fractions (`rational.rs`).
///
/// Other rational R (fully implicit with real poles beyond these cases, float tableaux) fall
/// back to checking 200 Taylor coefficients at −r in floating point and bisecting to round-off,
/// which is not a proof (for Radau IIA 3 it said 1.712, above the exact 1.70342).
///
/// ```
/// # use stepwise::analysis::{StabilityFunction, threshold_factor, Limit};
/// let rk4 = StabilityFunction::from_tableau(stepwise::scheme::rk4().tableau());
/// assert_eq!(threshold_factor(&rk4), Limit::Finite(1.0));
/// ```
pub fn threshold_factor(r: &StabilityFunction) -> Limit {
    threshold_factor_given(r, None)
}

/// [`threshold_factor`], reusing the monotone limit when the caller has it.
pub(crate) fn threshold_factor_given(r: &StabilityFunction, monotone: Option<Limit>) -> Limit {
    threshold_factor_certified(r, monotone).0
}

/// [`threshold_factor`] and whether it is certified (a lower bound of the exact value within
/// 2⁻⁴⁶ relative, decided in exact arithmetic).
pub(crate) fn threshold_factor_certified(
    r: &StabilityFunction,
    monotone: Option<Limit>,
) -> (Limit, bool) {
    let deg_p = r.numerator().degree().unwrap_or(0);
    let k_max = if r.is_polynomial() { deg_p } else { 6 };
    if let Some(form) = r.integer_form() {
        // Many stages (P of degree > 20, where the integer form exists), exact: on P's
        // integer form, τ = Dσ, the Taylor shifts run on N's small coefficients at dyadic σ;
        // the largest good σ (a double) times D, rounded down, is a lower bound of the
        // threshold factor (the good set is an interval from 0). One shift per radius
        // replaces the Sturm extents of s derivatives (SSP(40,2): 40% of `info`).
        let n = rational::IntegerPoly::from_integers(form.n.coeffs().to_vec());
        let d = BigRational::from_integer(form.scale.clone());
        let limit = match largest_good_dyadic(|x| n.shift_nonnegative(x)) {
            Limit::Finite(sigma) => Limit::Finite(floor_f64(
                &(BigRational::from_float(sigma).expect("finite") * d),
            )),
            Limit::Unbounded => Limit::Unbounded,
        };
        return (limit, true);
    }
    if let Some((p, q)) = exact_small(r) {
        // Certified: each extent is a lower bound of its exact value.
        let exact_bound = || {
            exact_derivative_numerators(p, q, k_max)
                .iter()
                .chain(std::iter::once(&q.scale_argument(&Exact::int(-1))))
                .map(|n| first_sign_change(n).limit())
                .fold(Limit::Unbounded, Limit::min)
        };
        if r.is_polynomial() {
            return (exact_bound(), true);
        }
        const TERMS: usize = 200;
        let float = |bound: Limit| largest_good(bound, |rad| absolutely_monotone_at(r, rad, TERMS));
        // The exact decisions below settle the value; the estimate they start from needs only
        // a floating-point bound (the exact extents in ℚ(√d) cost more than the rest of the
        // analysis of SDIRK2 or TR-BDF2).
        let bound = float_derivative_bound(r, k_max);
        if let Some(l) = rational::certified_threshold(r, p, q, bound, || float(bound)) {
            return (l, true);
        }
        // Not certified either way: the floating-point search below the floating-point bound
        // (the exact extents would only bound an estimate, at a cost that grows steeply with
        // the coefficients' length: seconds for a Gauss tableau typed as 17-digit decimals).
        return (float(bound), false);
    }
    if let Some((p, q)) = r.exact()
        && r.is_polynomial()
        && let Some(p) = rational::IntegerPoly::new(p, q)
    {
        // Many stages, exact: R is absolutely monotonic at −x exactly when every Taylor
        // coefficient of P at −x is ≥ 0, decided by an integer Taylor shift (O(s²)).
        return (largest_good_dyadic(|x| p.shift_nonnegative(x)), true);
    }
    if let Some(s) = r.stage_count() {
        // Many stages: bisection on the Taylor coefficients at −r computed through the stages,
        // below the monotone limit (absolute monotonicity implies 0 ≤ R ≤ 1).
        let bound = monotone.unwrap_or_else(|| monotone_limit(r));
        let good = |rad: f64| {
            r.stage_taylor(-rad, s + 1)
                .is_some_and(|c| nonnegative_coefficients(&c))
        };
        return (largest_good(bound, good), false);
    }
    let bound = float_derivative_bound(r, k_max);
    if r.is_polynomial() {
        return (bound, false);
    }
    const TERMS: usize = 200;
    (
        largest_good(bound, |rad| absolutely_monotone_at(r, rad, TERMS)),
        false,
    )
}

/// The smallest floating-point non-negativity extent of `R^{(k)}(−τ)`, k = 0..=k_max, and of
/// `Q(−τ)` (poles on `[−r, 0]` would break the expansion: Q must stay positive).
fn float_derivative_bound(r: &StabilityFunction, k_max: usize) -> Limit {
    let bound = derivative_numerators(r, k_max)
        .iter()
        .map(|(n, s)| nonneg_extent(n, s))
        .fold(Limit::Unbounded, Limit::min);
    let q = r.denominator().scale_argument(-1.0);
    bound.min(nonneg_extent(&q, &q.abs()))
}

/// The largest r ≤ `bound` with `good(r)`, for a predicate that holds on an interval `[0, C]`:
/// `bound` itself when it is good, otherwise bisection to round-off. With an unbounded bound the
/// radius doubles until `good` fails; a predicate still true at 1e15 is reported as unbounded.
fn largest_good(bound: Limit, good: impl Fn(f64) -> bool) -> Limit {
    let (mut lo, mut hi) = match bound {
        Limit::Finite(b) if good(b) => return Limit::Finite(b),
        Limit::Finite(b) => (0.0, b),
        Limit::Unbounded => {
            let (mut lo, mut rad) = (0.0, 1.0);
            loop {
                if !good(rad) {
                    break (lo, rad);
                }
                if rad > 1e15 {
                    return Limit::Unbounded;
                }
                lo = rad;
                rad *= 2.0;
            }
        }
    };
    // Relative precision 1e-15; a radius below 1e-300 is zero (the conditions fail for every r > 0).
    while hi - lo > 1e-15 * hi && hi > 1e-300 {
        let mid = 0.5 * (lo + hi);
        if good(mid) { lo = mid } else { hi = mid }
    }
    Limit::Finite(lo)
}

/// Kraaijevanger's conditions at radius `r`, in Ketcheson's form with
/// `K = [[A, 0], [bᵀ, 0]]`: `I + rK` invertible, `K (I + rK)⁻¹ ≥ 0` and `r K (I + rK)⁻¹ 𝟙 ≤ 𝟙`,
/// each entry allowed its own round-off bound.
#[allow(non_snake_case)]
fn ssp_conditions_hold(K: &DMatrix<f64>, r: f64) -> bool {
    let n = K.nrows();
    let M = DMatrix::<f64>::identity(n, n) + K * r;
    let Some(Minv) = M.lu().try_inverse() else {
        return false;
    };
    let X = K * &Minv;
    let bound = K.abs() * Minv.abs();
    let slack = 64.0 * f64::EPSILON * n as f64;
    for i in 0..n {
        let mut row = 0.0;
        let mut row_bound = 0.0;
        for j in 0..n {
            if X[(i, j)] < -slack * bound[(i, j)] {
                return false;
            }
            row += X[(i, j)];
            row_bound += bound[(i, j)];
        }
        if r * row > 1.0 + slack * (1.0 + r * row_bound) {
            return false;
        }
    }
    true
}

/// The SSP coefficient C of the method (its absolute monotonicity radius): the largest r for which
/// Kraaijevanger's conditions hold. It never exceeds the threshold factor of R, which bounds the
/// bisection; [`Limit::Unbounded`] for methods such as Backward Euler that are monotone at every
/// step size (possible only for order ≤ 1).
///
/// ```
/// # use stepwise::analysis::{ssp_coefficient, Limit};
/// assert_eq!(ssp_coefficient(stepwise::scheme::tvd_rk3().tableau()), Limit::Finite(1.0));
/// assert_eq!(ssp_coefficient(stepwise::scheme::rk4().tableau()), Limit::Finite(0.0));
/// assert_eq!(ssp_coefficient(stepwise::scheme::backward_euler().tableau()), Limit::Unbounded);
/// ```
#[allow(non_snake_case)]
pub fn ssp_coefficient(t: &ButcherTableau) -> Limit {
    ssp_coefficient_within(t, || threshold_factor(&StabilityFunction::from_tableau(t)))
}

/// [`ssp_coefficient`] given the threshold factor of R (an upper bound, computed by the caller
/// only when needed).
pub(crate) fn ssp_coefficient_within(
    t: &ButcherTableau,
    threshold: impl FnOnce() -> Limit,
) -> Limit {
    ssp_coefficient_certified(t, threshold).0
}

/// [`ssp_coefficient_within`] and whether it is certified: for an exact tableau, a double at
/// which Kraaijevanger's conditions hold exactly while they fail exactly at the next double
/// (so a lower bound of C within one ulp), or 0 when they fail exactly at r = 0. False for
/// float tableaux and when the exact decision would exceed [`MAX_EXACT_SSP_WORK`]; the value
/// is then the floating-point bisection's.
#[allow(non_snake_case)]
pub(crate) fn ssp_coefficient_certified(
    t: &ButcherTableau,
    threshold: impl FnOnce() -> Limit,
) -> (Limit, bool) {
    let s = t.stages();
    let mut K = DMatrix::<f64>::zeros(s + 1, s + 1);
    for i in 0..s {
        for j in 0..s {
            K[(i, j)] = t.a()[i][j];
        }
        K[(s, i)] = t.b()[i];
    }
    // A float tableau's published decimals, if any: C of the method as published.
    let exact = t
        .exact()
        .or_else(|| t.published())
        .map(|e| ExactSsp::new(&e.a, &e.b, t.is_explicit()));
    if let Some(x) = &exact {
        // r = 0: K ≥ 0 exactly (no work to speak of).
        if x.decide(&BigRational::zero()) == Some(false) {
            return (Limit::Finite(0.0), true);
        }
    } else if !ssp_conditions_hold(&K, 0.0) {
        return (Limit::Finite(0.0), false);
    }
    // Explicit: K is strictly lower triangular and (I + rK)⁻¹K comes by forward substitution
    // in O(n·nnz) instead of an LU inverse and two dense products.
    let rows: Vec<Vec<(usize, f64)>> = (0..=s)
        .map(|i| {
            (0..=s)
                .filter(|&j| K[(i, j)] != 0.0)
                .map(|j| (j, K[(i, j)]))
                .collect()
        })
        .collect();
    let explicit = t.is_explicit();
    let holds = |r: f64| {
        if explicit {
            ssp_conditions_hold_lower(&rows, r)
        } else {
            ssp_conditions_hold(&K, r)
        }
    };
    let float = match threshold() {
        // C ≤ the threshold factor of R.
        Limit::Finite(0.0) => return (Limit::Finite(0.0), exact.is_some()),
        bound => largest_good(bound, holds),
    };
    match (float, exact) {
        (Limit::Finite(c), Some(x)) => {
            // A floating-point 0 is confirmed by the exact failure at the smallest double.
            let tiny = f64::from_bits(1);
            let estimate = if c > 0.0 {
                c
            } else {
                match x.decide(&BigRational::from_float(tiny).expect("finite")) {
                    Some(false) => return (Limit::Finite(0.0), true),
                    Some(true) => tiny,
                    None => return (float, false),
                }
            };
            match certify_largest_good(estimate, |r| x.decide(r)) {
                Some(l) => (l, true),
                None => (float, false),
            }
        }
        // Unbounded (Backward Euler): the threshold factor's certificate speaks for it.
        (l, x) => (l, x.is_some()),
    }
}

/// [`ssp_conditions_hold`] for a strictly lower triangular K given by its sparse rows:
/// `X_i = K_i − r Σ_j K_ij X_j` with the matching bound `B_i = |K_i| + r Σ_j |K_ij| B_j`.
fn ssp_conditions_hold_lower(rows: &[Vec<(usize, f64)>], r: f64) -> bool {
    let n = rows.len();
    let slack = 64.0 * f64::EPSILON * n as f64;
    let mut x: Vec<Vec<f64>> = Vec::with_capacity(n);
    let mut bound: Vec<Vec<f64>> = Vec::with_capacity(n);
    for row in rows {
        let mut xi = vec![0.0; n];
        let mut bi = vec![0.0; n];
        for &(j, k) in row {
            xi[j] += k;
            bi[j] += k.abs();
            for m in 0..n {
                xi[m] -= r * k * x[j][m];
                bi[m] += r * k.abs() * bound[j][m];
            }
        }
        let (mut sum, mut sum_bound) = (0.0, 0.0);
        for m in 0..n {
            if xi[m] < -slack * bi[m] {
                return false;
            }
            sum += xi[m];
            sum_bound += bi[m];
        }
        if r * sum > 1.0 + slack * (1.0 + r * sum_bound) {
            return false;
        }
        x.push(xi);
        bound.push(bi);
    }
    true
}

/// The most work spent on exact decisions of Kraaijevanger's conditions for one tableau, in
/// 64-bit words per multiply-add (explicit rational tableaux, integer arithmetic) or words²
/// (ℚ(√d) and implicit tableaux, whose rational arithmetic reduces by gcds); beyond it the SSP
/// coefficient stays the floating-point bisection's and is not certified. SSP(400,2), whose
/// conditions at its coefficient 399 involve mostly exact zeros, needs about 2·10⁷; a dense
/// 400-stage X at a 53-bit radius about 2·10⁹ per test (refused).
pub const MAX_EXACT_SSP_WORK: u64 = 500_000_000;

/// Kraaijevanger's conditions decided exactly at rational radii, with a shared work budget.
struct ExactSsp {
    /// K's rows as (column, entry) for its nonzero entries.
    rows: Vec<Vec<(usize, Exact)>>,
    /// For an explicit rational tableau, `K = K̂/D` with integer K̂ (sparse rows) and D.
    integer: Option<IntegerRows>,
    explicit: bool,
    work: std::cell::Cell<u64>,
}

impl ExactSsp {
    /// `K = [[A, 0], [bᵀ, 0]]`.
    fn new(a: &[Vec<Exact>], b: &[Exact], explicit: bool) -> Self {
        let sparse = crate::scheme::exact::nonzero_entries;
        let mut rows: Vec<Vec<(usize, Exact)>> = a.iter().map(|r| sparse(r)).collect();
        rows.push(sparse(b));
        let integer = explicit.then(|| integer_rows(&rows)).flatten();
        Self {
            rows,
            integer,
            explicit,
            work: std::cell::Cell::new(0),
        }
    }

    /// Charge `units`; false once the budget is spent.
    fn charge_units(&self, units: u64) -> bool {
        let w = self.work.get().saturating_add(units);
        self.work.set(w);
        w <= MAX_EXACT_SSP_WORK
    }

    /// Charge one multiply-add of `x` and `y`; false once the budget is spent.
    fn charge(&self, x: &Exact, y: &Exact) -> bool {
        let words = (x.bits() + y.bits()) / 64 + 1;
        let w = self.work.get().saturating_add(words * words);
        self.work.set(w);
        w <= MAX_EXACT_SSP_WORK
    }

    /// The conditions at `r ≥ 0`: `X = (I + rK)⁻¹K ≥ 0` (which equals `K(I + rK)⁻¹`) and
    /// `r X 𝟙 ≤ 𝟙`, exactly; `None` when the work budget ran out.
    fn decide(&self, r: &BigRational) -> Option<bool> {
        if r.is_zero() {
            // X = K: the conditions are K ≥ 0.
            return Some(
                self.rows
                    .iter()
                    .flatten()
                    .all(|(_, v)| v.sign() != std::cmp::Ordering::Less),
            );
        }
        if let Some((rows, d)) = &self.integer {
            return self.decide_lower_integer(rows, d, r);
        }
        let r = Exact::rational(r.clone());
        if self.explicit {
            self.decide_lower(&r)
        } else {
            self.decide_dense(&r)
        }
    }

    /// Forward substitution, row by row: `X_i = K_i − r Σ_{m<i} K_im X_m`. Rows are kept
    /// sparse (at an optimal radius many entries of X vanish exactly) and the first row with
    /// a negative entry or too large a sum ends the test.
    fn decide_lower(&self, r: &Exact) -> Option<bool> {
        let n = self.rows.len();
        let one = Exact::one();
        let mut x: Vec<Vec<(usize, Exact)>> = Vec::with_capacity(n);
        for row in &self.rows {
            let mut acc = vec![Exact::zero(); n];
            for (j, kij) in row {
                acc[*j] = &acc[*j] + kij;
                if r.is_zero() {
                    continue;
                }
                let f = r * kij;
                for (m, xjm) in &x[*j] {
                    if !self.charge(&f, xjm) {
                        return None;
                    }
                    acc[*m] = &acc[*m] - &(&f * xjm);
                }
            }
            let mut sum = Exact::zero();
            let mut xi = Vec::new();
            for (m, v) in acc.into_iter().enumerate() {
                if v.is_zero() {
                    continue;
                }
                if v.sign() == std::cmp::Ordering::Less {
                    return Some(false);
                }
                sum = &sum + &v;
                xi.push((m, v));
            }
            if r * &sum > one {
                return Some(false);
            }
            x.push(xi);
        }
        Some(true)
    }

    /// [`Self::decide_lower`] for a rational K in integers, without a gcd: with `K = K̂/D`,
    /// `r = p/q` and `σ = D(qD)^{n−1}`, every row of X has a denominator dividing
    /// `D(qD)^i | σ`, so `Z = σX` is an integer matrix with
    /// `Z_i = (σ/D) K̂_i − p (Σ_{j<i} K̂_ij Z_j)/(qD)` (an exact division), `X ≥ 0 ⇔ Z ≥ 0` and
    /// `r X_i 𝟙 ≤ 1 ⇔ p Z_i 𝟙 ≤ qσ`. Each multiply-add is charged its words.
    fn decide_lower_integer(
        &self,
        rows: &[Vec<(usize, BigInt)>],
        d: &BigInt,
        r: &BigRational,
    ) -> Option<bool> {
        let n = rows.len();
        let (p, q) = (r.numer(), r.denom());
        let qd = q * d;
        let sigma_over_d = num_traits::pow(qd.clone(), n.saturating_sub(1));
        let q_sigma = q * &sigma_over_d * d;
        let words = |x: &BigInt| x.bits() / 64 + 1;
        if !self.charge_units(words(&q_sigma) * n as u64) {
            return None;
        }
        let mut z: Vec<Vec<(usize, BigInt)>> = Vec::with_capacity(n);
        let mut tmp = BigInt::zero();
        for row in rows {
            let mut acc = vec![BigInt::zero(); n];
            if !p.is_zero() {
                for (j, kij) in row {
                    for (m, zjm) in &z[*j] {
                        if !self.charge_units(words(zjm)) {
                            return None;
                        }
                        if kij.is_one() {
                            acc[*m] += zjm;
                        } else {
                            tmp.clone_from(zjm);
                            tmp *= kij;
                            acc[*m] += &tmp;
                        }
                    }
                }
            }
            let mut sum = BigInt::zero();
            let mut zi = Vec::new();
            let mut k_row = row.iter().peekable();
            for (m, v) in acc.into_iter().enumerate() {
                let mut v = if v.is_zero() {
                    v
                } else {
                    let t = -(v * p);
                    let (quot, rem) = t.div_rem(&qd);
                    debug_assert!(rem.is_zero(), "σX is an integer matrix");
                    quot
                };
                if let Some((_, k)) = k_row.next_if(|(j, _)| *j == m) {
                    v += k * &sigma_over_d;
                }
                if v.is_zero() {
                    continue;
                }
                if v.is_negative() {
                    return Some(false);
                }
                sum += &v;
                zi.push((m, v));
            }
            if sum * p > q_sigma {
                return Some(false);
            }
            z.push(zi);
        }
        Some(true)
    }

    /// Gauss–Jordan on `[I + rK | K]` (implicit tableaux).
    fn decide_dense(&self, r: &Exact) -> Option<bool> {
        let n = self.rows.len();
        let mut m: Vec<Vec<Exact>> = (0..n)
            .map(|i| {
                let mut row = vec![Exact::zero(); 2 * n];
                row[i] = Exact::one();
                for (j, v) in &self.rows[i] {
                    row[*j] = &row[*j] + &(r * v);
                    row[n + j] = v.clone();
                }
                row
            })
            .collect();
        for col in 0..n {
            let piv = (col..n).find(|&i| !m[i][col].is_zero())?;
            m.swap(col, piv);
            let inv = m[col][col].inv().expect("non-zero pivot");
            let pivot_row: Vec<Exact> = m[col].iter().map(|v| v * &inv).collect();
            for (i, row) in m.iter_mut().enumerate() {
                if i != col && !row[col].is_zero() {
                    let f = row[col].clone();
                    for (x, p) in row.iter_mut().zip(&pivot_row) {
                        if !p.is_zero() {
                            if !self.charge(&f, p) {
                                return None;
                            }
                            *x = &*x - &(&f * p);
                        }
                    }
                }
            }
            m[col] = pivot_row;
        }
        Some(m.iter().all(|row| {
            let x = &row[n..];
            x.iter().all(|v| v.sign() != std::cmp::Ordering::Less) && {
                let sum = x.iter().fold(Exact::zero(), |acc, v| &acc + v);
                (r * &sum) <= Exact::one()
            }
        }))
    }
}

/// Sparse integer rows K̂ (column, entry) and the common denominator D of `K = K̂/D`.
type IntegerRows = (Vec<Vec<(usize, BigInt)>>, BigInt);

/// `K = K̂/D` for sparse rational rows: integer rows and the common denominator D (at most
/// 4096 bits), or `None`.
fn integer_rows(rows: &[Vec<(usize, Exact)>]) -> Option<IntegerRows> {
    let mut d = BigInt::one();
    for (_, v) in rows.iter().flatten() {
        d = d.lcm(v.as_rational()?.denom());
        if d.bits() > 4096 {
            return None;
        }
    }
    let int = rows
        .iter()
        .map(|row| {
            row.iter()
                .map(|(j, v)| {
                    let r = v.as_rational().expect("rational");
                    (*j, r.numer() * (&d / r.denom()))
                })
                .collect()
        })
        .collect();
    Some((int, d))
}

/// The simplest rational within 2⁻⁴⁰ relative of `x > 0` with a denominator below 2¹⁶, if
/// any: the first continued-fraction convergent of x that close. Optimal methods often have
/// such coefficients (SSP(s,2): s − 1), where an exact test costs little.
fn simple_rational_near(x: f64) -> Option<BigRational> {
    let target = BigRational::from_float(x)?;
    let tol = &target / BigRational::from_integer(BigInt::one() << 40usize);
    let (mut p0, mut q0, mut p1, mut q1) =
        (BigInt::zero(), BigInt::one(), BigInt::one(), BigInt::zero());
    let mut rest = target.clone();
    for _ in 0..64 {
        let a = rest.numer().div_floor(rest.denom());
        let (p2, q2) = (&a * &p1 + &p0, &a * &q1 + &q0);
        if q2.bits() > 16 {
            return None;
        }
        let c = BigRational::new(p2.clone(), q2.clone());
        if num_traits::Signed::abs(&(&c - &target)) <= tol {
            return Some(c);
        }
        let frac = &rest - BigRational::from_integer(a);
        if frac.is_zero() {
            return None;
        }
        rest = frac.recip();
        (p0, q0, p1, q1) = (p1, q1, p2, q2);
    }
    None
}

/// The largest double with `good` (a predicate true on an interval `[0, C]`, decided
/// exactly), from the floating-point `estimate`: first the simplest rational near it
/// ([`simple_rational_near`]) and, when that is good, the double after it; otherwise a
/// galloping search over the doubles from the estimate (steps of 1, 4, 16, … ulps) and a
/// bisection on their bit patterns. Every radius tested is a double or that simple rational,
/// so the exact tests stay small (53-bit radii, not products of bisection midpoints). The
/// result is a double where `good` holds and whose successor fails: a lower bound of C within
/// one ulp (0 when nothing down to 0 is good). `None` when `good` gives up (`None`).
fn certify_largest_good(
    estimate: f64,
    mut good: impl FnMut(&BigRational) -> Option<bool>,
) -> Option<Limit> {
    if !(estimate > 0.0 && estimate.is_finite()) {
        return Some(Limit::Finite(0.0));
    }
    let max = f64::MAX.to_bits();
    // lo: a good double's bits; hi: a failing one's.
    let (mut lo, mut hi): (Option<u64>, Option<u64>) = (None, None);
    if let Some(q) = simple_rational_near(estimate) {
        // good(q) makes floor(q) good; a failing q makes every double from q on fail.
        let d = floor_f64(&q);
        if good(&q)? {
            lo = Some(d.to_bits());
        } else if BigRational::from_float(d).as_ref() == Some(&q) {
            hi = Some(d.to_bits());
        } else {
            hi = Some(d.next_up().to_bits());
        }
    }
    let mut at = |bits: u64| good(&BigRational::from_float(f64::from_bits(bits)).expect("finite"));
    let mut x = estimate.to_bits();
    if let Some(l) = lo {
        x = l + 1; // the successor of a good simple rational first: the common case
    }
    if let Some(h) = hi {
        x = x.min(h.saturating_sub(1));
    }
    let mut step = 1u64;
    while lo.is_none() || hi.is_none() {
        if at(x)? {
            lo = Some(x);
            if hi.is_none() {
                if x >= max {
                    return Some(Limit::Finite(f64::MAX));
                }
                x = x.saturating_add(step).min(max);
            }
        } else {
            hi = Some(x);
            if lo.is_none() {
                if x == 0 {
                    return Some(Limit::Finite(0.0));
                }
                x = x.saturating_sub(step);
            }
        }
        if let (Some(l), None) = (lo, hi) {
            x = x.max(l + 1);
        }
        step = step.saturating_mul(4);
    }
    let (mut lo, mut hi) = (lo.expect("bracketed"), hi.expect("bracketed"));
    while hi > lo + 1 {
        let m = lo + (hi - lo) / 2;
        if at(m)? {
            lo = m;
        } else {
            hi = m;
        }
    }
    Some(Limit::Finite(f64::from_bits(lo)))
}

/// The largest radius with `good` (true on an interval `[0, C]`, decided exactly) found by
/// bisection on dyadic rationals: 0 when `good(0)` fails; else a bracket `[2^(k−1), 2^k]` from
/// integer radii; when the double after `2^(k−1)` fails, that power of two; else 50 halvings
/// (each adds one bit to the radius, so the exact test stays cheap: its cost grows with the
/// radius's bits), then [`best_double`]. A lower bound within 2⁻⁵⁰ relative.
fn largest_good_dyadic(good: impl Fn(&BigRational) -> bool) -> Limit {
    let two = BigRational::from_integer(2.into());
    if !good(&BigRational::zero()) {
        return Limit::Finite(0.0);
    }
    let (mut lo, mut hi) = (BigRational::zero(), BigRational::one());
    let mut bracketed = false;
    for _ in 0..1100 {
        if !good(&hi) {
            bracketed = true;
            break;
        }
        lo = hi.clone();
        hi = &hi * &two;
    }
    if !bracketed {
        return Limit::Unbounded;
    }
    // A power of two is often the answer itself (SSP(s,2) on its integer scale: σ = 1): then
    // the double after it fails, and one test replaces the halvings.
    let l = floor_f64(&lo);
    if l > 0.0
        && BigRational::from_float(l).as_ref() == Some(&lo)
        && BigRational::from_float(l.next_up()).is_some_and(|x| !good(&x))
    {
        return Limit::Finite(l);
    }
    for _ in 0..50 {
        let mid = (&lo + &hi) / &two;
        if good(&mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    best_double(&lo, &hi, good)
}

/// The largest good double in `[lo, hi)` given that `lo` is good: a bisection on the bit
/// patterns of the doubles between them (ordered like the values for x ≥ 0), so a limit such
/// as 2.4 comes out as the double nearest below 12/5 rather than some ulps lower.
fn best_double(lo: &BigRational, hi: &BigRational, good: impl Fn(&BigRational) -> bool) -> Limit {
    let (mut a, mut b) = (floor_f64(lo).to_bits(), floor_f64(hi).to_bits());
    let good_bits =
        |bits: u64| BigRational::from_float(f64::from_bits(bits)).is_some_and(|x| good(&x));
    if b > a && good_bits(b) {
        return Limit::Finite(f64::from_bits(b));
    }
    while b > a + 1 {
        let m = a + (b - a) / 2;
        if good_bits(m) { a = m } else { b = m }
    }
    Limit::Finite(f64::from_bits(a))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::cell::Cell;

    /// The largest double at most p/q, computed independently of `floor_f64`.
    fn largest_double_below(p: i64, q: i64) -> f64 {
        let want = BigRational::new(p.into(), q.into());
        let mut x = p as f64 / q as f64;
        while BigRational::from_float(x).unwrap() > want {
            x = x.next_down();
        }
        x
    }

    /// The search returns the largest double where the predicate holds, from estimates above,
    /// below and at it, and counts few exact tests when the estimate is within some ulps.
    #[test]
    fn certified_search_finds_the_largest_good_double() {
        let c = BigRational::new(12.into(), 5.into());
        let want = largest_double_below(12, 5);
        for (estimate, most_calls) in [
            (2.4, 3),
            (want, 3),
            (want.next_up().next_up().next_up(), 8),
            (want - 1e-14, 12),
            (2.4 * (1.0 + 4.6e-8), 60),
            (2.4 * (1.0 - 3e-9), 60),
        ] {
            let calls = Cell::new(0);
            let got = certify_largest_good(estimate, |x| {
                calls.set(calls.get() + 1);
                Some(x <= &c)
            });
            assert_eq!(got, Some(Limit::Finite(want)), "from {estimate}");
            assert!(
                calls.get() <= most_calls,
                "{} tests from {estimate}",
                calls.get()
            );
        }
        // An irrational boundary (no simple rational near it): √2 by x² ≤ 2.
        let two = BigRational::from_integer(2.into());
        let got = certify_largest_good(std::f64::consts::SQRT_2 * (1.0 + 1e-10), |x| {
            Some(x * x <= two)
        });
        let r = std::f64::consts::SQRT_2;
        let want = if r * r > 2.0 { r.next_down() } else { r };
        let w = BigRational::from_float(want).unwrap();
        let up = BigRational::from_float(want.next_up()).unwrap();
        assert!(&w * &w <= two && &up * &up > two);
        assert_eq!(got, Some(Limit::Finite(want)));
        // Nothing good: 0. A predicate that gives up: None.
        assert_eq!(
            certify_largest_good(1.0, |x| Some(x.is_zero())),
            Some(Limit::Finite(0.0))
        );
        assert_eq!(certify_largest_good(1.0, |_| None), None);
    }

    #[test]
    fn simple_rationals_near_a_double() {
        let q = |p: i64, d: i64| Some(BigRational::new(p.into(), d.into()));
        assert_eq!(simple_rational_near(399.0), q(399, 1));
        assert_eq!(simple_rational_near(399.0f64.next_down()), q(399, 1));
        assert_eq!(simple_rational_near(80.0 / 3.0), q(80, 3));
        assert_eq!(simple_rational_near(1.5064948768), None);
        assert_eq!(simple_rational_near(std::f64::consts::SQRT_2), None);
    }

    /// The exact decision of Kraaijevanger's conditions on SSP(s,2), `A = L/(s−1)`, `b = 𝟙/s`:
    /// `X = K(I + rK)⁻¹` has entries `(1 − c)^k/(s−1)` and `(1 − c)^k/s` with `c = r/(s−1)`, so
    /// they hold at r = s − 1 and fail above it. The work charged at the coefficient stays
    /// small (most entries of X vanish there) and a failing radius ends early.
    #[test]
    fn exact_ssp_decision_on_ssp_s2() {
        let s = 60usize;
        let h = Exact::frac(1, s as i64 - 1);
        let a: Vec<Vec<Exact>> = (0..s)
            .map(|i| {
                (0..s)
                    .map(|j| if j < i { h.clone() } else { Exact::zero() })
                    .collect()
            })
            .collect();
        let b = vec![Exact::frac(1, s as i64); s];
        let x = ExactSsp::new(&a, &b, true);
        assert!(x.integer.is_some());
        let at = |v: f64| BigRational::from_float(v).unwrap();
        let work = |r: f64| {
            let before = x.work.get();
            let holds = x.decide(&at(r));
            (holds, x.work.get() - before)
        };
        let (holds, at_coefficient) = work(59.0);
        assert_eq!(holds, Some(true));
        let (holds, above) = work(59.0f64.next_up());
        assert_eq!(holds, Some(false));
        let (holds, below) = work(58.5);
        assert_eq!(holds, Some(true));
        assert!(
            10 * at_coefficient < below && 20 * above < below,
            "work at C {at_coefficient}, above {above}, dense below {below}"
        );
        // The dense implicit path agrees on the same K.
        let dense = ExactSsp::new(&a, &b, false);
        for v in [0.0, 30.0, 59.0, 59.0f64.next_up(), 60.0] {
            assert_eq!(dense.decide(&at(v)), x.decide(&at(v)), "r = {v}");
        }
    }
}
