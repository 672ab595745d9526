//! Stability limits on the real and imaginary axes, along any ray, and A-/L-stability.
//!
//! Along a ray `z = dτ` (τ ≥ 0) the method is stable exactly where
//! `|Q(dτ)|² − |P(dτ)|² ≥ 0`, a real polynomial in τ; every limit below is the first point where
//! that polynomial turns negative, found by [`nonneg_extent`] from its exact roots.

use super::Limit;
use super::amplification::StabilityFunction;
use super::poly::{march, nonneg_extent_refined};
use num_complex::Complex64;

/// The largest τ such that `|R(dτ')| ≤ 1` for all `τ' ∈ [0, τ]`.
pub fn ray_stability_limit(r: &StabilityFunction, d: Complex64) -> Limit {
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
    if imag_stability_limit(r) != Limit::Unbounded || r.at_infinity().is_none() {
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
