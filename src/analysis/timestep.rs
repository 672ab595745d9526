//! Selecting a stable time step for given eigenvalues: the lecture's "stability based" Δt.
//!
//! For each eigenvalue λ of the Jacobian, `λΔt` must stay in the stability region along its ray
//! `{λτ : 0 ≤ τ ≤ Δt}`; the largest such Δt is the ray limit of `|R(λτ)| ≤ 1`, and the stable Δt
//! for a set of eigenvalues is the smallest of them. The lecture then scales it back by a fudge
//! factor (0.9, 0.5) because the linear analysis rests on dubious assumptions.

use super::Limit;
use super::amplification::StabilityFunction;
use super::stability::ray_stability_limit;
use crate::error::AnalysisError;
use num_complex::Complex64;

/// The default fudge factor applied to the largest stable Δt.
pub const DEFAULT_FUDGE: f64 = 0.9;

/// The answer to "how large may Δt be for these eigenvalues?".
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StableDt {
    /// Every Δt > 0 is stable (e.g. Backward Euler on decaying modes, or all λ = 0).
    Unbounded,
    /// The largest stable Δt and the recommended one after the fudge factor.
    Finite {
        /// The largest Δt with every λΔt in the stability region along its ray.
        dt: f64,
        /// `fudge × dt`.
        recommended: f64,
        /// The eigenvalue that sets the limit.
        limiting: Complex64,
    },
    /// No Δt > 0 is stable: the scheme's region contains no part of this eigenvalue's ray
    /// (Forward Euler on an imaginary eigenvalue).
    NoneStable {
        /// The offending eigenvalue.
        eigenvalue: Complex64,
    },
}

/// The largest stable Δt for the given eigenvalues, and the recommended Δt after `fudge ∈ (0, 1]`.
///
/// ```
/// # use stepwise::analysis::{StabilityFunction, max_stable_dt, StableDt};
/// # use num_complex::Complex64;
/// let fe = StabilityFunction::from_tableau(stepwise::scheme::forward_euler().tableau());
/// let dt = max_stable_dt(&fe, &[Complex64::new(-10.0, 0.0)], 0.9).unwrap();
/// assert!(matches!(dt, StableDt::Finite { dt, .. } if (dt - 0.2).abs() < 1e-15));
/// let rot = max_stable_dt(&fe, &[Complex64::new(0.0, 1.0)], 0.9).unwrap();
/// assert!(matches!(rot, StableDt::NoneStable { .. }));
/// ```
pub fn max_stable_dt(
    r: &StabilityFunction,
    eigenvalues: &[Complex64],
    fudge: f64,
) -> Result<StableDt, AnalysisError> {
    if !(fudge > 0.0 && fudge <= 1.0) {
        return Err(AnalysisError::BadFudge(fudge));
    }
    let mut best: Option<(f64, Complex64)> = None;
    for &lambda in eigenvalues {
        if !(lambda.re.is_finite() && lambda.im.is_finite()) {
            return Err(AnalysisError::NonFinite {
                what: "eigenvalue",
                value: format!("{lambda}"),
            });
        }
        if lambda.norm() == 0.0 {
            continue;
        }
        match ray_stability_limit(r, lambda) {
            Limit::Unbounded => {}
            Limit::Finite(t) if t <= 0.0 => return Ok(StableDt::NoneStable { eigenvalue: lambda }),
            Limit::Finite(t) => {
                if best.is_none_or(|(b, _)| t < b) {
                    best = Some((t, lambda));
                }
            }
        }
    }
    Ok(match best {
        None => StableDt::Unbounded,
        Some((dt, limiting)) => StableDt::Finite {
            dt,
            recommended: fudge * dt,
            limiting,
        },
    })
}
