//! What a method *does* on the test equation `dx/dt = λx`: pure functions of a tableau.
//!
//! One step multiplies x by the amplification factor `R(z)`, `z = λΔt`
//! ([`StabilityFunction`]). Everything the lecture reads off a stability plot is computed here
//! exactly from the polynomials P and Q of `R = P/Q`: the stability intervals on the real and
//! imaginary axes, the monotone interval, the threshold factor, the SSP coefficient, A- and
//! L-stability, and the stable Δt for given eigenvalues. No drawing happens here.

mod amplification;
pub mod exact_poly;
pub mod isolate;
mod monotonicity;
mod order;
pub mod oscillator;
pub mod polar;
pub mod poly;
pub mod region;
mod stability;
mod timestep;

pub use amplification::{
    LONG_COEFFICIENT_BITS, MAX_EXACT_MARGIN_DEGREE, MAX_EXACT_WORK, StabilityFunction,
};
pub use monotonicity::{monotone_limit, ssp_coefficient, threshold_factor};
pub use order::{
    MAX_CHECKED_ORDER, OrderReport, order_of_accuracy, order_report, stability_order, tree_counts,
};
pub use poly::Polynomial;
pub use stability::{
    MAX_INTEGER_MARGIN_DEGREE, exact_ray_extent, float_ray_stability_limit, imag_stability_limit,
    is_a_stable, is_l_stable, ray_stability_limit, real_stability_limit, stable_again_from,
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
    /// Coefficients of P (nearest doubles).
    pub numerator: Vec<f64>,
    /// Coefficients of Q (nearest doubles).
    pub denominator: Vec<f64>,
    /// Exact coefficients of P (`"1/6"`, `"1/2 - sqrt(3)/6"`), when the tableau is exact.
    pub numerator_exact: Option<Vec<String>>,
    /// Exact coefficients of Q, when the tableau is exact.
    pub denominator_exact: Option<Vec<String>>,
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
    /// When no Δt > 0 up to some T is stable but every Δt ≥ T is (Backward Euler on λ > 0,
    /// T = 2/λ): that T (rounded up), for the ruling eigenvalue.
    pub stable_from: Option<f64>,
    /// True when the ruling eigenvalue has `Re λ > 0`: the exact solution grows.
    pub exact_solution_grows: bool,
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
    /// True when the order conditions were decided in exact arithmetic.
    pub order_exact: bool,
    /// The order claimed by the literature or declared in the tableau file, if known.
    pub nominal_order: Option<u32>,
    /// True when R's coefficients are exact and every limit below is certified: a lower bound of
    /// its exact value within 1e-12 relative. The real, imaginary and monotone limits are
    /// certified for every exact R (Sturm sequences up to margin degree 40, integer isolation
    /// beyond it for rational coefficients). The threshold factor of a rational R is certified
    /// when R has no positive real pole (it is then 0), when Q is a cubic with one real pole
    /// that dominates (three-stage Radau IIA: the distance-equality point), or the tableau is
    /// diagonally implicit (exact partial fractions); for other rational R it is a
    /// floating-point Taylor test and this is false. The SSP coefficient is certified when
    /// Kraaijevanger's conditions are decided exactly at the reported double (they hold) and
    /// at the next one (they fail) within [`monotonicity::MAX_EXACT_SSP_WORK`] (SSP(s,2) up to
    /// the parser's 500 stages; dense many-stage tableaux whose coefficient is not a simple
    /// rational may exceed it, and this is then false although the stability limits are still
    /// certified). False also for float tableaux and for tableaux too large for exact
    /// arithmetic — except a float tableau that carries the decimals it was rounded from
    /// ([`ButcherTableau::published`](crate::scheme::ButcherTableau::published): Tsitouras
    /// 5(4)), whose limits are certified for the method *as published*, its decimals read as
    /// exact rationals (the doubles it steps with differ from them by round-off, and their
    /// exact R by about 1e-16; [`StabilityFunction::certified_exact`]).
    pub certified: bool,
    /// Diagnoses for the user (a declared order that disagrees, decimals that are not exact).
    pub warnings: Vec<String>,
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
    /// The embedded weights b̂ of a pair, when the scheme has them.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub embedded: Option<EmbeddedAnalysis>,
}

/// What the analysis says of the embedded weights b̂ of a pair (the `embedded` object of
/// `info --json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EmbeddedAnalysis {
    /// The order of `(A, b̂, c)` from the order conditions.
    pub order: u32,
    /// True when those conditions were decided in exact arithmetic.
    pub order_exact: bool,
    /// The order claimed for b̂ by the literature or the tableau file, if known.
    pub nominal_order: Option<u32>,
    /// The order of the error estimate `x_{n+1} − x̂_{n+1}` minus one: `min(p, p̂)`; the
    /// error controller's exponent is `1/(this + 1)`.
    pub estimate_order: u32,
    /// First same as last: the last stage is the next step's first (one v-evaluation saved per
    /// accepted step).
    pub fsal: bool,
    /// The full analysis of the embedded method (its stability function and limits), when asked
    /// for ([`analyze_embedded`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub analysis: Option<Box<Analysis>>,
}

/// [`analyze`] (or [`analyze_embedded`] when `embedded`) of every scheme, the schemes
/// analysed in parallel on rayon's pool (each analysis is a pure function of its scheme, so
/// the results, in the order of `schemes`, do not depend on the threads); the error is the
/// one of the first failing scheme in that order.
///
/// ```
/// let all = stepwise::scheme::catalogue();
/// let many = stepwise::analysis::analyze_all(&all, &[], 0.9, false).unwrap();
/// let one = stepwise::analysis::analyze(&all[3], &[], 0.9).unwrap();
/// assert_eq!(serde_json::to_string(&many[3]).unwrap(), serde_json::to_string(&one).unwrap());
/// ```
pub fn analyze_all(
    schemes: &[Scheme],
    eigenvalues: &[Complex64],
    fudge: f64,
    embedded: bool,
) -> Result<Vec<Analysis>, AnalysisError> {
    use rayon::prelude::*;
    let results: Vec<Result<Analysis, AnalysisError>> = schemes
        .par_iter()
        .map(|s| {
            if embedded {
                analyze_embedded(s, eigenvalues, fudge)
            } else {
                analyze(s, eigenvalues, fudge)
            }
        })
        .collect();
    results.into_iter().collect()
}

/// [`analyze`], and for a pair also the embedded method's own analysis (stability function,
/// limits) in [`EmbeddedAnalysis::analysis`].
///
/// ```
/// # use stepwise::analysis::analyze_embedded;
/// let a = analyze_embedded(&stepwise::scheme::bogacki_shampine(), &[], 0.9).unwrap();
/// let e = a.embedded.unwrap();
/// assert_eq!((a.order, e.order, e.estimate_order, e.fsal), (3, 2, 2, true));
/// assert_eq!(e.analysis.unwrap().stability_order, 2);
/// ```
pub fn analyze_embedded(
    scheme: &Scheme,
    eigenvalues: &[Complex64],
    fudge: f64,
) -> Result<Analysis, AnalysisError> {
    let mut a = analyze(scheme, eigenvalues, fudge)?;
    if let (Some(e), Some(inner)) = (a.embedded.as_mut(), scheme.embedded_scheme()) {
        e.analysis = Some(Box::new(analyze(&inner, eigenvalues, fudge)?));
    }
    Ok(a)
}

/// The embedded part of [`analyze`]: b̂'s order from the order conditions.
fn embedded_analysis(
    scheme: &Scheme,
    order: u32,
    warnings: &mut Vec<String>,
) -> Option<EmbeddedAnalysis> {
    let t = scheme.tableau();
    let inner = t.embedded()?;
    let report = order_report(&inner);
    let nominal = t.embedded_order();
    if let Some(declared) = nominal
        && declared != report.order
    {
        warnings.push(format!(
            "{}: declared embedded order {declared}, but the order conditions of b̂ give {}",
            scheme.id(),
            report.order
        ));
    }
    Some(EmbeddedAnalysis {
        order: report.order,
        order_exact: report.exact,
        nominal_order: nominal,
        estimate_order: order.min(report.order),
        fsal: t.is_fsal(),
        analysis: None,
    })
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
        Some(stable_dt_json(&r, eigenvalues, fudge)?)
    };
    let order = order_report(t);
    let mut warnings = Vec::new();
    if let Some(declared) = scheme.nominal_order()
        && declared != order.order
    {
        warnings.push(format!(
            "{}: declared order {declared}, but the order conditions give {}",
            scheme.id(),
            order.order
        ));
    }
    if order.near_order > order.order {
        warnings.push(format!(
            "{}: order conditions of order {} hold only to {:.0e}: are these decimals exact? \
             (order {} {})",
            scheme.id(),
            order.near_order,
            order.near_residual,
            order.order,
            if order.exact { "exactly" } else { "to 1e-12" }
        ));
    }
    let embedded = embedded_analysis(scheme, order.order, &mut warnings);
    let exact_strings = |p: Option<&exact_poly::ExactPoly>| {
        p.map(|p| p.coeffs().iter().map(|c| c.to_string()).collect::<Vec<_>>())
    };
    // Each limit once: the monotone limit needs the real one, A-stability the imaginary one,
    // the SSP coefficient the threshold factor (only when its cheap tests pass).
    let (real, real_certified) = stability::ray_limit_certified(&r, Complex64::new(-1.0, 0.0));
    let (imag, imag_certified) = stability::ray_limit_certified(&r, Complex64::new(0.0, 1.0));
    let (monotone, monotone_certified) = monotonicity::monotone_limit_certified(&r, real);
    let (threshold, threshold_certified) =
        monotonicity::threshold_factor_certified(&r, Some(monotone));
    let a_stable = stability::is_a_stable_given(&r, imag);
    let (ssp, ssp_certified) = monotonicity::ssp_coefficient_certified(t, || threshold);
    let certified = r.certified_exact().is_some()
        && real_certified
        && imag_certified
        && monotone_certified
        && threshold_certified
        && ssp_certified;
    Ok(Analysis {
        id: scheme.id().to_string(),
        name: scheme.name().to_string(),
        description: scheme.description().to_string(),
        stages: scheme.stages(),
        evaluations_per_step: scheme.evaluations_per_step(),
        order: order.order,
        order_exact: order.exact,
        nominal_order: scheme.nominal_order(),
        certified,
        warnings,
        stability_order: stability_order(&r),
        explicit: t.is_explicit(),
        stability_function: StabilityFunctionJson {
            numerator: r.numerator().coeffs().to_vec(),
            denominator: r.denominator().coeffs().to_vec(),
            numerator_exact: exact_strings(r.exact().map(|e| e.0)),
            denominator_exact: exact_strings(r.exact().map(|e| e.1)),
        },
        real_stability_limit: real,
        imag_stability_limit: imag,
        monotone_limit: monotone,
        threshold_factor: threshold,
        ssp_coefficient: ssp,
        a_stable,
        l_stable: stability::is_l_stable_given(&r, a_stable),
        max_stable_dt,
        embedded,
    })
}

/// The stable-Δt part of [`analyze`].
fn stable_dt_json(
    r: &StabilityFunction,
    eigenvalues: &[Complex64],
    fudge: f64,
) -> Result<StableDtJson, AnalysisError> {
    let fmt = crate::numbers::format_complex;
    let dt = max_stable_dt(r, eigenvalues, fudge)?;
    let eigen = eigenvalues.iter().copied().map(fmt).collect();
    let mut out = StableDtJson {
        eigenvalues: eigen,
        fudge,
        stable: true,
        dt: None,
        recommended: None,
        limiting_eigenvalue: None,
        stable_from: None,
        exact_solution_grows: false,
    };
    match dt {
        StableDt::Unbounded => {}
        StableDt::Finite {
            dt,
            recommended,
            limiting,
        } => {
            out.dt = Some(dt);
            out.recommended = Some(recommended);
            out.limiting_eigenvalue = Some(fmt(limiting));
            out.exact_solution_grows = limiting.re > 0.0;
        }
        StableDt::NoneStable { eigenvalue } => {
            out.stable = false;
            out.limiting_eigenvalue = Some(fmt(eigenvalue));
            out.stable_from = stable_again_from(r, eigenvalue);
            out.exact_solution_grows = eigenvalue.re > 0.0;
        }
    }
    Ok(out)
}
