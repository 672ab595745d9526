//! What a method *does* on the test equation `dx/dt = λx`: pure functions of a tableau.
//!
//! One step multiplies x by the amplification factor `R(z)`, `z = λΔt`
//! ([`StabilityFunction`]). Everything the lecture reads off a stability plot is computed here
//! exactly from the polynomials P and Q of `R = P/Q`: the stability intervals on the real and
//! imaginary axes, the monotone interval, the threshold factor, the SSP coefficient, A- and
//! L-stability, and the stable Δt for given eigenvalues. No drawing happens here.

mod amplification;
mod monotonicity;
mod order;
pub mod poly;
pub mod region;
mod stability;
mod timestep;

pub use amplification::StabilityFunction;
pub use monotonicity::{monotone_limit, ssp_coefficient, threshold_factor};
pub use order::{MAX_CHECKED_ORDER, order_of_accuracy, stability_order, tree_counts};
pub use poly::Polynomial;
pub use stability::{
    imag_stability_limit, is_a_stable, is_l_stable, ray_stability_limit, real_stability_limit,
};
pub use timestep::{DEFAULT_FUDGE, StableDt, max_stable_dt};

use crate::error::AnalysisError;
use crate::scheme::Scheme;
use num_complex::Complex64;
use serde::Serialize;

/// A stability or monotonicity limit: a finite number, or unbounded (never "a large number").
/// Serialises as a JSON number, or `null` when unbounded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Limit {
    /// The limit is this finite value.
    Finite(f64),
    /// There is no limit.
    Unbounded,
}

impl Limit {
    /// The smaller of two limits.
    pub fn min(self, other: Limit) -> Limit {
        match (self, other) {
            (Limit::Finite(a), Limit::Finite(b)) => Limit::Finite(a.min(b)),
            (Limit::Finite(a), Limit::Unbounded) | (Limit::Unbounded, Limit::Finite(a)) => {
                Limit::Finite(a)
            }
            (Limit::Unbounded, Limit::Unbounded) => Limit::Unbounded,
        }
    }

    /// The finite value, if any.
    pub fn finite(self) -> Option<f64> {
        match self {
            Limit::Finite(v) => Some(v),
            Limit::Unbounded => None,
        }
    }
}

impl std::fmt::Display for Limit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Limit::Finite(v) => write!(f, "{v}"),
            Limit::Unbounded => write!(f, "unbounded"),
        }
    }
}

impl Serialize for Limit {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Limit::Finite(v) => s.serialize_f64(*v),
            Limit::Unbounded => s.serialize_none(),
        }
    }
}

/// `R = P/Q` as JSON: coefficients in increasing powers of z.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StabilityFunctionJson {
    /// Coefficients of P.
    pub numerator: Vec<f64>,
    /// Coefficients of Q.
    pub denominator: Vec<f64>,
}

/// The stable Δt as JSON: `dt` and `recommended` are `null` when unbounded; `stable` is false when
/// no Δt > 0 is stable.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StableDtJson {
    /// The eigenvalues, as typed back (`-3+4i`).
    pub eigenvalues: Vec<String>,
    /// The fudge factor used.
    pub fudge: f64,
    /// Whether some Δt > 0 is stable.
    pub stable: bool,
    /// The largest stable Δt (`null` when unbounded or none).
    pub dt: Option<f64>,
    /// `fudge × dt`.
    pub recommended: Option<f64>,
    /// The eigenvalue that sets the limit (or, when none is stable, the one that rules it out).
    pub limiting_eigenvalue: Option<String>,
}

/// Everything `stability-plot info` reports about a scheme.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Analysis {
    /// The scheme id.
    pub id: String,
    /// The display name.
    pub name: String,
    /// One line from the lecture.
    pub description: String,
    /// Number of stages s.
    pub stages: usize,
    /// v-evaluations per explicit step (stage solves for implicit schemes).
    pub evaluations_per_step: usize,
    /// Order of accuracy from the order conditions (checked up to [`MAX_CHECKED_ORDER`]).
    pub order: u32,
    /// The order claimed by the literature, if known.
    pub nominal_order: Option<u32>,
    /// The order of R(z) as an approximation of e^z.
    pub stability_order: u32,
    /// True when A is strictly lower triangular.
    pub explicit: bool,
    /// R = P/Q.
    pub stability_function: StabilityFunctionJson,
    /// Largest r with |R| ≤ 1 on [−r, 0].
    pub real_stability_limit: Limit,
    /// Largest y with |R| ≤ 1 on [−iy, iy].
    pub imag_stability_limit: Limit,
    /// Largest r with 0 ≤ R ≤ 1 on [−r, 0].
    pub monotone_limit: Limit,
    /// Absolute monotonicity radius of R.
    pub threshold_factor: Limit,
    /// Kraaijevanger's SSP coefficient of the method.
    pub ssp_coefficient: Limit,
    /// |R| ≤ 1 on the left half-plane.
    pub a_stable: bool,
    /// A-stable and R(∞) = 0.
    pub l_stable: bool,
    /// Stable Δt for the requested eigenvalues, when some were given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_stable_dt: Option<StableDtJson>,
}

/// Analyse a scheme; with eigenvalues, also the stable Δt after `fudge`.
///
/// ```
/// # use stepwise::analysis::{analyze, Limit};
/// let a = analyze(&stepwise::scheme::rk4(), &[], 0.9).unwrap();
/// assert_eq!(a.order, 4);
/// assert!((a.imag_stability_limit.finite().unwrap() - 8f64.sqrt()).abs() < 1e-14);
/// ```
pub fn analyze(
    scheme: &Scheme,
    eigenvalues: &[Complex64],
    fudge: f64,
) -> Result<Analysis, AnalysisError> {
    let t = scheme.tableau();
    let r = StabilityFunction::from_tableau(t);
    let max_stable_dt = if eigenvalues.is_empty() {
        None
    } else {
        let fmt = crate::numbers::format_complex;
        let dt = max_stable_dt(&r, eigenvalues, fudge)?;
        let eigen = eigenvalues.iter().copied().map(fmt).collect();
        Some(match dt {
            StableDt::Unbounded => StableDtJson {
                eigenvalues: eigen,
                fudge,
                stable: true,
                dt: None,
                recommended: None,
                limiting_eigenvalue: None,
            },
            StableDt::Finite {
                dt,
                recommended,
                limiting,
            } => StableDtJson {
                eigenvalues: eigen,
                fudge,
                stable: true,
                dt: Some(dt),
                recommended: Some(recommended),
                limiting_eigenvalue: Some(fmt(limiting)),
            },
            StableDt::NoneStable { eigenvalue } => StableDtJson {
                eigenvalues: eigen,
                fudge,
                stable: false,
                dt: None,
                recommended: None,
                limiting_eigenvalue: Some(fmt(eigenvalue)),
            },
        })
    };
    Ok(Analysis {
        id: scheme.id().to_string(),
        name: scheme.name().to_string(),
        description: scheme.description().to_string(),
        stages: scheme.stages(),
        evaluations_per_step: scheme.evaluations_per_step(),
        order: order_of_accuracy(t),
        nominal_order: scheme.nominal_order(),
        stability_order: stability_order(&r),
        explicit: t.is_explicit(),
        stability_function: StabilityFunctionJson {
            numerator: r.numerator().coeffs().to_vec(),
            denominator: r.denominator().coeffs().to_vec(),
        },
        real_stability_limit: real_stability_limit(&r),
        imag_stability_limit: imag_stability_limit(&r),
        monotone_limit: monotone_limit(&r),
        threshold_factor: threshold_factor(&r),
        ssp_coefficient: ssp_coefficient(t),
        a_stable: is_a_stable(&r),
        l_stable: is_l_stable(&r),
        max_stable_dt,
    })
}
