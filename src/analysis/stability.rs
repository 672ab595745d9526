//! Stability limits on the real and imaginary axes, along any ray, and A-/L-stability.
//!
//! Along a ray `z = dτ` (τ ≥ 0) the method is stable exactly where
//! `|Q(dτ)|² − |P(dτ)|² ≥ 0`, a real polynomial in τ; every limit below is the first point where
//! that polynomial turns negative.
//!
//! For an exact tableau (fractions, decimals, `sqrt`) the polynomial has exact coefficients
//! (the direction `d` is a double, hence an exact dyadic rational) and its first sign change is
//! isolated by a Sturm sequence ([`first_sign_change`]): the reported limit is a lower bound of
//! the exact value within 2⁻⁵² relative, along every ray, including rays that hug the imaginary
//! axis and regions that pinch or touch |R| = 1. A float tableau that carries the decimals it
//! was rounded from (Tsitouras 5(4), [`ButcherTableau::published`]) gets the same certificate
//! for those decimals read exactly (on P's integer form, [`super::isolate`]). Other tableaux
//! given only as floats, or too large for exact arithmetic, use the floating-point root finder
//! [`nonneg_extent`], which has no such guarantee.
//!
//! [`ButcherTableau::published`]: crate::scheme::ButcherTableau::published
//!
//! [`first_sign_change`]: super::exact_poly::first_sign_change
//! [`nonneg_extent`]: super::poly::nonneg_extent

use super::Limit;
use super::amplification::StabilityFunction;
use super::exact_poly::{ExactPoly, Extent, first_sign_change};
use super::isolate::{IntPoly, first_sign_change_int};
use super::poly::{march, nonneg_extent_refined};
use num_complex::Complex64;

/// The largest τ such that `|R(dτ')| ≤ 1` for all `τ' ∈ [0, τ]`.
pub fn ray_stability_limit(r: &StabilityFunction, d: Complex64) -> Limit {
    ray_limit_certified(r, d).0
}

/// [`ray_stability_limit`] and whether it is certified (isolated exactly, see
/// [`exact_ray_extent`]).
pub(crate) fn ray_limit_certified(r: &StabilityFunction, d: Complex64) -> (Limit, bool) {
    if d.re == 0.0 && d.im == 0.0 {
        return (Limit::Unbounded, true);
    }
    if let Some(extent) = exact_ray_extent(r, d) {
        return (extent.limit(), true);
    }
    (float_ray_stability_limit(r, d), false)
}

/// [`ray_stability_limit`] in floating point only, without the exact isolation: the roots of
/// the margin polynomial polished on `|Q| − |P|` (sampled through the stages for many-stage
/// explicit methods). Agrees with the exact limit to about 1e-10 relative on the catalogue but
/// is not certified; it costs microseconds where the exact isolation of a double's direction
/// costs up to a tenth of a second. The stepper's stability-based Δt uses it (the result is
/// multiplied by a fudge factor anyway).
///
/// ```
/// # use stepwise::analysis::{StabilityFunction, float_ray_stability_limit, Limit};
/// # use num_complex::Complex64;
/// let rk4 = StabilityFunction::from_tableau(stepwise::scheme::rk4().tableau());
/// let Limit::Finite(x) = float_ray_stability_limit(&rk4, Complex64::new(-1.0, 0.0)) else { panic!() };
/// assert!((x - 2.785293563405282).abs() < 1e-10);
/// ```
pub fn float_ray_stability_limit(r: &StabilityFunction, d: Complex64) -> Limit {
    if d.re == 0.0 && d.im == 0.0 {
        return Limit::Unbounded;
    }
    if let Some(s) = r.stage_count() {
        return sampled_ray_limit(r, d, s);
    }
    // Work along the unit direction: with |d| in the powers of the margin polynomial its
    // coefficients would span |d|^{2s} and its roots lose every digit.
    let size = d.norm();
    if !(size > 0.0 && size.is_finite()) {
        return Limit::Unbounded;
    }
    let unit = d / size;
    let (margin, scale) = r.ray_margin(unit);
    let direct = |t: f64| {
        let z = unit * t;
        let (q, p) = (
            r.denominator().eval_complex(z).norm(),
            r.numerator().eval_complex(z).norm(),
        );
        (q - p) / (q + p).max(f64::MIN_POSITIVE)
    };
    match nonneg_extent_refined(&margin, &scale, &direct) {
        Limit::Finite(t) => Limit::Finite(t / size),
        // |R| → ∞ (a non-constant polynomial, or deg P > deg Q): no ray is stable forever, so a
        // crossing lost to cancellation is searched for by doubling along the ray.
        Limit::Unbounded if r.at_infinity().is_none_or(|v| v > 1.0) => {
            let mut far = 1.0;
            while direct(far) >= 0.0 && far < 1e300 {
                far *= 2.0;
            }
            Limit::Finite(march(&direct, 0.0, far, 4096).unwrap_or(far) / size)
        }
        Limit::Unbounded => Limit::Unbounded,
    }
}

/// The ray limit of a many-stage explicit method, sampled on `|R|` evaluated through its stages
/// (accurate where the monomial coefficients cancel) and bisected on its sign: 4096 samples
/// crowding towards 0, out to past `2s²/|d|` (the longest real interval an s-stage method
/// can have) or wherever `|R| > 1` for certain. Not certified: a dip narrower than the sample
/// spacing can be missed.
fn sampled_ray_limit(r: &StabilityFunction, d: Complex64, s: usize) -> Limit {
    let margin = |t: f64| {
        let a = r.amplification(d * t).norm();
        if a.is_finite() {
            (1.0 - a) / (1.0 + a)
        } else {
            -1.0
        }
    };
    let mut far = 2.0 * (s * s) as f64 / d.norm() * 1.01;
    for _ in 0..2000 {
        if margin(far) < 0.0 || far > 1e300 {
            break;
        }
        far *= 2.0;
    }
    Limit::Finite(march(&margin, 0.0, far, 4096).unwrap_or(far))
}

/// The certified extent of `|R(dτ)| ≤ 1` from 0, when R and `d` are exact (see the module docs):
/// Sturm sequences up to margin degree [`MAX_EXACT_MARGIN_DEGREE`]; beyond it, for rational
/// coefficients, the integer isolation of [`super::isolate`] (modular odd part, Descartes
/// bisection) — on P's integer form for a polynomial R of any degree (also below degree 40 when
/// its coefficients are longer than [`LONG_COEFFICIENT_BITS`]), on the exact margin for a
/// rational R up to margin degree [`MAX_INTEGER_MARGIN_DEGREE`]. `None` when not exact (or in
/// ℚ(√d) beyond degree 40).
///
/// [`MAX_EXACT_MARGIN_DEGREE`]: super::MAX_EXACT_MARGIN_DEGREE
/// [`LONG_COEFFICIENT_BITS`]: super::LONG_COEFFICIENT_BITS
pub fn exact_ray_extent(r: &StabilityFunction, d: Complex64) -> Option<Extent> {
    if !r.prefers_integer_isolation()
        && let Some(m) = r.exact_ray_margin(d)
    {
        return Some(first_sign_change(&m));
    }
    if let Some(form) = r.integer_form() {
        return form.ray_extent(d);
    }
    let m = r.exact_ray_margin_upto(d, MAX_INTEGER_MARGIN_DEGREE)?;
    first_sign_change_int(&IntPoly::from_rationals(&rational_coeffs(&m)?))
}

/// The highest margin degree of a non-polynomial rational R whose roots are isolated exactly
/// (the margin itself costs O(deg²) operations on rationals; Q ≠ 1 needs an implicit tableau,
/// whose exact R is limited to about 25 stages anyway).
pub const MAX_INTEGER_MARGIN_DEGREE: usize = 120;

/// The coefficients as rationals, when they all are.
pub(crate) fn rational_coeffs(p: &ExactPoly) -> Option<Vec<num_rational::BigRational>> {
    p.coeffs()
        .iter()
        .map(|c| c.as_rational().cloned())
        .collect()
}

/// Where a ray that leaves the stability region at once comes back for good: the smallest
/// `T > 0` with `|R(dτ)| ≤ 1` for every `τ ≥ T`, when the margin changes sign exactly once on
/// `τ > 0` (Backward Euler on `λ > 0`: `T = 2/λ`). A lower bound of the exact value is
/// returned rounded *up* (every reported Δt is stable). `None` when not exact, or not so.
pub fn stable_again_from(r: &StabilityFunction, d: Complex64) -> Option<f64> {
    let m = r.exact_ray_margin(d)?;
    let flipped = m.scale(&crate::scheme::exact::Exact::int(-1));
    // −m ≥ 0 right after 0 ends where m turns non-negative; m must stay so beyond.
    match first_sign_change(&flipped) {
        Extent::Finite { hi, .. } if hi > num_traits::Zero::zero() => {
            let shifted = super::exact_poly::shift_argument(&m, &hi);
            match first_sign_change(&shifted) {
                Extent::Unbounded => Some(super::exact_poly::ceil_f64(&hi)),
                _ => None,
            }
        }
        _ => None,
    }
}

/// The largest r with `|R(x)| ≤ 1` on all of `[−r, 0]`.
///
/// ```
/// # use stepwise::analysis::{StabilityFunction, real_stability_limit, Limit};
/// let fe = StabilityFunction::from_tableau(stepwise::scheme::forward_euler().tableau());
/// assert_eq!(real_stability_limit(&fe), Limit::Finite(2.0));
/// ```
pub fn real_stability_limit(r: &StabilityFunction) -> Limit {
    ray_stability_limit(r, Complex64::new(-1.0, 0.0))
}

/// The largest y with `|R(iy')| ≤ 1` for all `|y'| ≤ y` (R has real coefficients, so the axis is
/// symmetric); 0 when no part of the imaginary axis is stable.
pub fn imag_stability_limit(r: &StabilityFunction) -> Limit {
    ray_stability_limit(r, Complex64::new(0.0, 1.0))
}

/// A-stable: `|R(z)| ≤ 1` on the whole left half-plane. By the maximum principle this holds
/// exactly when R has no pole with `Re z ≤ 0` and `|R(iy)| ≤ 1` on the whole imaginary axis.
pub fn is_a_stable(r: &StabilityFunction) -> bool {
    is_a_stable_given(r, imag_stability_limit(r))
}

/// [`is_a_stable`] given the imaginary stability limit.
pub(crate) fn is_a_stable_given(r: &StabilityFunction, imag: Limit) -> bool {
    if imag != Limit::Unbounded || r.at_infinity().is_none() {
        return false;
    }
    r.denominator()
        .roots()
        .iter()
        .all(|z| z.re > 1e-12 * z.norm())
}

/// L-stable: A-stable and `R(z) → 0` as `z → ∞`, so the stiffest modes are damped in one step.
pub fn is_l_stable(r: &StabilityFunction) -> bool {
    is_a_stable(r) && r.at_infinity() == Some(0.0)
}

/// [`is_l_stable`] given A-stability.
pub(crate) fn is_l_stable_given(r: &StabilityFunction, a_stable: bool) -> bool {
    a_stable && r.at_infinity() == Some(0.0)
}
