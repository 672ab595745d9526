//! The named schemes of the lecture, one function each, coefficients written as rows.
//!
//! | id | scheme | order | stages |
//! |---|---|---|---|
//! | `forward-euler` | Forward Euler | 1 | 1 |
//! | `midpoint` | explicit midpoint (RK2) | 2 | 2 |
//! | `heun` | Heun's RK2 | 2 | 2 |
//! | `modified-euler` | the lecture's modified Euler, `alpha` in (0, 1], default 2/3 | 1 (2 at α = 1/2) | 2 |
//! | `rk3` | Kutta's third-order method | 3 | 3 |
//! | `tvd-rk3` | Shu–Osher TVD-RK3 | 3 | 3 |
//! | `rk4` | classic RK4 | 4 | 4 |
//! | `backward-euler` | Backward Euler | 1 | 1 |
//! | `trapezoid` | trapezoidal rule | 2 | 2 |
//! | `implicit-midpoint` | implicit midpoint rule | 2 | 1 |
//! | `sdirk2` | L-stable SDIRK, γ = 1 − 1/√2 | 2 | 2 |
//!
//! Embedded pairs (b̂ gives the local error estimate `x_{n+1} − x̂_{n+1}`; the propagated
//! solution uses b, written p(p̂)):
//!
//! | id | pair | order (embedded) | stages (v-evaluations per accepted step) |
//! |---|---|---|---|
//! | `heun-euler` | Heun–Euler | 2(1) | 2 (2) |
//! | `bogacki-shampine` | Bogacki–Shampine, FSAL (MATLAB ode23) | 3(2) | 4 (3) |
//! | `dormand-prince` | Dormand–Prince, FSAL (MATLAB ode45, SciPy RK45) | 5(4) | 7 (6) |
//! | `tsitouras5` | Tsitouras, FSAL (DifferentialEquations.jl's Tsit5) | 5(4) | 7 (6) |
//! | `tr-bdf2` | TR-BDF2, L-stable ESDIRK, γ = 2 − √2 (MATLAB ode23tb) | 2(3) | 3 (1 explicit + 2 solves) |

use super::exact::Exact;
use super::{ButcherTableau, Scheme, ShuOsher};
use crate::error::SchemeError;
use crate::numbers::parse_exact;

/// The catalogue's ids, as an enum. [`SchemeId::as_str`] is the id users type.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum SchemeId {
    /// `forward-euler`
    ForwardEuler,
    /// `midpoint`
    Midpoint,
    /// `heun`
    Heun,
    /// `modified-euler`
    ModifiedEuler,
    /// `rk3`
    Rk3,
    /// `tvd-rk3`
    TvdRk3,
    /// `rk4`
    Rk4,
    /// `backward-euler`
    BackwardEuler,
    /// `trapezoid`
    Trapezoid,
    /// `implicit-midpoint`
    ImplicitMidpoint,
    /// `sdirk2`
    Sdirk2,
    /// `heun-euler`
    HeunEuler,
    /// `bogacki-shampine`
    BogackiShampine,
    /// `dormand-prince`
    DormandPrince,
    /// `tsitouras5`
    Tsitouras5,
    /// `tr-bdf2`
    TrBdf2,
}

impl SchemeId {
    /// Every catalogue entry: the lecture's schemes in its order (explicit first, then
    /// implicit), then the embedded pairs (explicit first, then implicit).
    pub const ALL: [SchemeId; 16] = [
        SchemeId::ForwardEuler,
        SchemeId::Midpoint,
        SchemeId::Heun,
        SchemeId::ModifiedEuler,
        SchemeId::Rk3,
        SchemeId::TvdRk3,
        SchemeId::Rk4,
        SchemeId::BackwardEuler,
        SchemeId::Trapezoid,
        SchemeId::ImplicitMidpoint,
        SchemeId::Sdirk2,
        SchemeId::HeunEuler,
        SchemeId::BogackiShampine,
        SchemeId::DormandPrince,
        SchemeId::Tsitouras5,
        SchemeId::TrBdf2,
    ];

    /// The kebab-case id.
    pub fn as_str(self) -> &'static str {
        match self {
            SchemeId::ForwardEuler => "forward-euler",
            SchemeId::Midpoint => "midpoint",
            SchemeId::Heun => "heun",
            SchemeId::ModifiedEuler => "modified-euler",
            SchemeId::Rk3 => "rk3",
            SchemeId::TvdRk3 => "tvd-rk3",
            SchemeId::Rk4 => "rk4",
            SchemeId::BackwardEuler => "backward-euler",
            SchemeId::Trapezoid => "trapezoid",
            SchemeId::ImplicitMidpoint => "implicit-midpoint",
            SchemeId::Sdirk2 => "sdirk2",
            SchemeId::HeunEuler => "heun-euler",
            SchemeId::BogackiShampine => "bogacki-shampine",
            SchemeId::DormandPrince => "dormand-prince",
            SchemeId::Tsitouras5 => "tsitouras5",
            SchemeId::TrBdf2 => "tr-bdf2",
        }
    }

    /// The scheme with default parameters.
    pub fn scheme(self) -> Scheme {
        match self {
            SchemeId::ForwardEuler => forward_euler(),
            SchemeId::Midpoint => midpoint(),
            SchemeId::Heun => heun(),
            SchemeId::ModifiedEuler => {
                modified_euler(2.0 / 3.0).expect("the default alpha is in range")
            }
            SchemeId::Rk3 => rk3(),
            SchemeId::TvdRk3 => tvd_rk3(),
            SchemeId::Rk4 => rk4(),
            SchemeId::BackwardEuler => backward_euler(),
            SchemeId::Trapezoid => trapezoid(),
            SchemeId::ImplicitMidpoint => implicit_midpoint(),
            SchemeId::Sdirk2 => sdirk2(),
            SchemeId::HeunEuler => heun_euler(),
            SchemeId::BogackiShampine => bogacki_shampine(),
            SchemeId::DormandPrince => dormand_prince(),
            SchemeId::Tsitouras5 => tsitouras5(),
            SchemeId::TrBdf2 => tr_bdf2(),
        }
    }
}

impl std::str::FromStr for SchemeId {
    type Err = SchemeError;
    fn from_str(s: &str) -> Result<Self, SchemeError> {
        SchemeId::ALL
            .into_iter()
            .find(|id| id.as_str() == s)
            .ok_or_else(|| SchemeError::UnknownScheme {
                id: s.to_string(),
                known: known_ids(),
            })
    }
}

/// The catalogue ids, comma separated (used by the "unknown scheme" error).
pub fn known_ids() -> String {
    SchemeId::ALL.map(SchemeId::as_str).join(", ")
}

/// Every catalogue scheme with default parameters.
pub fn catalogue() -> Vec<Scheme> {
    SchemeId::ALL.into_iter().map(SchemeId::scheme).collect()
}

/// A scheme from a spec: an id, optionally followed by `:key=value,key=value`
/// (`modified-euler:alpha=0.6`, `modified-euler:alpha=3/4`).
///
/// ```
/// # use stepwise::scheme::by_spec;
/// let s = by_spec("modified-euler:alpha=0.6").unwrap();
/// assert_eq!(s.tableau().a()[1][0], 0.6);
/// assert!(by_spec("rk5").unwrap_err().to_string().contains("known: forward-euler"));
/// ```
pub fn by_spec(spec: &str) -> Result<Scheme, SchemeError> {
    let spec = spec.trim();
    let (id, params) = match spec.split_once(':') {
        Some((id, p)) => (id, Some(p)),
        None => (spec, None),
    };
    if let Some(split) = super::splitting_by_id(id) {
        return Err(SchemeError::NotATableau {
            id: split.id().to_string(),
        });
    }
    let id: SchemeId = id.parse()?;
    let Some(params) = params else {
        return Ok(id.scheme());
    };
    let bad = |message: String| SchemeError::BadParameter {
        id: id.as_str().into(),
        message,
    };
    if id != SchemeId::ModifiedEuler {
        return Err(bad(format!("takes no parameters (got `{params}`)")));
    }
    let mut alpha = None;
    for kv in params.split(',') {
        match kv.split_once('=') {
            Some(("alpha", _)) if alpha.is_some() => {
                return Err(bad("parameter `alpha` given twice".into()));
            }
            Some(("alpha", v)) => {
                let e = parse_exact(v).map_err(|e| bad(format!("alpha: {e}")))?;
                if !e.to_f64().is_finite() {
                    return Err(bad(format!("alpha: `{v}` is not finite")));
                }
                alpha = Some(e);
            }
            Some((k, _)) => return Err(bad(format!("unknown parameter `{k}` (known: alpha)"))),
            None => return Err(bad(format!("expected key=value, got `{kv}`"))),
        }
    }
    modified_euler_exact(alpha.unwrap_or_else(|| Exact::frac(2, 3)))
}

fn entry(s: &str) -> Exact {
    parse_exact(s).expect("catalogue entries are valid expressions")
}

/// An explicit tableau from the strictly-lower rows of A, entries written exactly.
fn explicit(rows: &[&[&str]], b: &[&str]) -> ButcherTableau {
    let s = b.len();
    let a = (0..s)
        .map(|i| {
            (0..s)
                .map(|j| {
                    rows.get(i)
                        .and_then(|r| r.get(j))
                        .map_or(Exact::zero(), |v| entry(v))
                })
                .collect()
        })
        .collect();
    ButcherTableau::from_exact(a, b.iter().map(|v| entry(v)).collect(), None)
        .expect("catalogue tableaux are valid")
}

/// A full tableau, entries written exactly.
fn implicit(a: &[&[&str]], b: &[&str]) -> ButcherTableau {
    let a = a
        .iter()
        .map(|r| r.iter().map(|v| entry(v)).collect())
        .collect();
    ButcherTableau::from_exact(a, b.iter().map(|v| entry(v)).collect(), None)
        .expect("catalogue tableaux are valid")
}

/// Forward Euler: `x_{n+1} = x_n + Δt v(x_n, t_n)`.
pub fn forward_euler() -> Scheme {
    Scheme::new(
        "forward-euler",
        "Forward Euler",
        "Simplest method; first choice unless the problem has oscillation or rotation",
        explicit(&[&[]], &["1"]),
    )
    .with_citation("L. Euler, Institutionum calculi integralis, 1768")
    .with_nominal_order(1)
}

/// Explicit midpoint (RK2): a half Forward Euler step, then a full step with v at the midpoint.
pub fn midpoint() -> Scheme {
    Scheme::new(
        "midpoint",
        "Explicit midpoint (RK2)",
        "Second order with a larger stability region, but still not stable on the imaginary axis",
        explicit(&[&[], &["1/2"]], &["0", "1"]),
    )
    .with_citation(
        "C. Runge, Über die numerische Auflösung von Differentialgleichungen, Math. Ann. 46, 1895",
    )
    .with_nominal_order(2)
}

/// Heun's RK2: Forward Euler predictor, trapezoidal corrector.
pub fn heun() -> Scheme {
    Scheme::new(
        "heun",
        "Heun's RK2",
        "Trapezoidal predictor-corrector: average v at both ends of a Forward Euler step",
        explicit(&[&[], &["1"]], &["1/2", "1/2"]),
    )
    .with_citation("K. Heun, Neue Methoden zur approximativen Integration, Z. Math. Phys. 45, 1900")
    .with_nominal_order(2)
}

/// The lecture's "modified Euler" with parameter α ∈ (0, 1]:
/// `x_a = x_n + αΔt v(x_n)`, `x_{n+1} = x_n + Δt v(x_a)`. First order unless α = 1/2 (midpoint).
pub fn modified_euler(alpha: f64) -> Result<Scheme, SchemeError> {
    if (alpha - 2.0 / 3.0).abs() < 1e-15 {
        return modified_euler_exact(Exact::frac(2, 3));
    }
    if [0.5f64, 1.0].iter().any(|v| v.total_cmp(&alpha).is_eq()) {
        return modified_euler_exact(Exact::from_f64(alpha).expect("finite"));
    }
    modified_euler_with(alpha, explicit_float(alpha))
}

/// [`modified_euler`] with an exactly known α (`alpha=3/4` typed on the command line).
pub fn modified_euler_exact(alpha: Exact) -> Result<Scheme, SchemeError> {
    let a = alpha.to_f64();
    let t = ButcherTableau::from_exact(
        vec![
            vec![Exact::zero(), Exact::zero()],
            vec![alpha, Exact::zero()],
        ],
        vec![Exact::zero(), Exact::one()],
        None,
    )
    .map_err(|_| SchemeError::AlphaOutOfRange(a))?;
    modified_euler_with(a, t)
}

/// The shortest text that reads back as `x` (`0.6`, `1e-320`, `1`).
fn short(x: f64) -> String {
    let s = format!("{x:?}");
    s.strip_suffix(".0").map(str::to_string).unwrap_or(s)
}

fn explicit_float(alpha: f64) -> ButcherTableau {
    ButcherTableau::explicit(&[&[], &[alpha]], &[0.0, 1.0]).expect("a valid 2-stage tableau")
}

fn modified_euler_with(alpha: f64, tableau: ButcherTableau) -> Result<Scheme, SchemeError> {
    if !(alpha > 0.0 && alpha <= 1.0) {
        return Err(SchemeError::AlphaOutOfRange(alpha));
    }
    let default = (alpha - 2.0 / 3.0).abs() < 1e-15;
    let id = if default {
        "modified-euler".to_string()
    } else {
        format!("modified-euler:alpha={}", short(alpha))
    };
    let name = if default {
        "Modified Euler (α = 2/3)".to_string()
    } else {
        format!("Modified Euler (α = {})", short(alpha))
    };
    Ok(Scheme::new(
        id,
        name,
        "Loses second order to gain the imaginary axis; α trades imaginary against real stability",
        tableau,
    )
    .with_citation("R. Bridson, CS533D lecture notes (not an official name)")
    .with_nominal_order(if (alpha - 0.5).abs() < 1e-15 { 2 } else { 1 }))
}

/// Kutta's classic third-order method.
pub fn rk3() -> Scheme {
    Scheme::new(
        "rk3",
        "Kutta's RK3",
        "Third order; RK3 and up naturally include part of the imaginary axis",
        explicit(&[&[], &["1/2"], &["-1", "2"]], &["1/6", "2/3", "1/6"]),
    )
    .with_citation("W. Kutta, Beitrag zur näherungsweisen Integration totaler Differentialgleichungen, Z. Math. Phys. 46, 1901")
    .with_nominal_order(3)
}

/// Shu–Osher TVD-RK3, kept in the lecture's form: two Forward Euler steps, an average with x_n,
/// a third Forward Euler step, and a final average.
pub fn tvd_rk3() -> Scheme {
    // y1 = x_n + Δt v(x_n)
    // y2 = 3/4 x_n + 1/4 (y1 + Δt v(y1))
    // x_{n+1} = 1/3 x_n + 2/3 (y2 + Δt v(y2))
    let form = ShuOsher::new(
        vec![
            vec![1.0],
            vec![3.0 / 4.0, 1.0 / 4.0],
            vec![1.0 / 3.0, 0.0, 2.0 / 3.0],
        ],
        vec![vec![1.0], vec![0.0, 1.0 / 4.0], vec![0.0, 0.0, 2.0 / 3.0]],
    )
    .expect("TVD-RK3's Shu–Osher form is valid");
    Scheme::from_shu_osher(
        "tvd-rk3",
        "TVD-RK3 (Shu–Osher)",
        "A combination of Forward Euler steps and averaging: fine whenever Forward Euler is, even for nonlinear problems",
        form,
    )
    .with_exact_tableau(explicit(
        &[&[], &["1"], &["1/4", "1/4"]],
        &["1/6", "1/6", "2/3"],
    ))
    .with_citation("C.-W. Shu and S. Osher, J. Comput. Phys. 77, 1988")
    .with_nominal_order(3)
}

/// Classic RK4.
pub fn rk4() -> Scheme {
    Scheme::new(
        "rk4",
        "Classic RK4",
        "Often most bang for the buck: the general-purpose workhorse",
        explicit(
            &[&[], &["1/2"], &["0", "1/2"], &["0", "0", "1"]],
            &["1/6", "2/6", "2/6", "1/6"],
        ),
    )
    .with_citation("W. Kutta, Z. Math. Phys. 46, 1901")
    .with_nominal_order(4)
}

/// Backward Euler: `x_{n+1} = x_n + Δt v(x_{n+1}, t_{n+1})`.
pub fn backward_euler() -> Scheme {
    Scheme::new(
        "backward-euler",
        "Backward Euler",
        "The simplest implicit method: almost always works, but may over-damp",
        implicit(&[&["1"]], &["1"]),
    )
    .with_citation("A.-L. Cauchy (implicit Euler); see Hairer & Wanner, Solving ODEs II, 1996")
    .with_nominal_order(1)
}

/// The trapezoidal rule: half a Forward Euler step followed by half a Backward Euler step.
pub fn trapezoid() -> Scheme {
    Scheme::new(
        "trapezoid",
        "Trapezoidal rule",
        "Stable on exactly the left half-plane, like the physics; beware oscillation when not monotone",
        implicit(&[&["0", "0"], &["1/2", "1/2"]], &["1/2", "1/2"]),
    )
    .with_citation("J. Crank and P. Nicolson, Proc. Camb. Phil. Soc. 43, 1947")
    .with_nominal_order(2)
}

/// The implicit midpoint rule: `x_{n+1} = x_n + Δt v((x_n + x_{n+1})/2, t_n + Δt/2)`.
pub fn implicit_midpoint() -> Scheme {
    Scheme::new(
        "implicit-midpoint",
        "Implicit midpoint rule",
        "One-stage Gauss method: symplectic, keeps |x| under pure rotation",
        implicit(&[&["1/2"]], &["1"]),
    )
    .with_citation("Gauss–Legendre collocation, s = 1; see Hairer, Lubich & Wanner, Geometric Numerical Integration, 2006")
    .with_nominal_order(2)
}

/// Two-stage, second-order, L-stable SDIRK with γ = 1 − 1/√2 (stiffly accurate: b is A's last row).
pub fn sdirk2() -> Scheme {
    let (g, one_minus_g) = ("1 - 1/sqrt(2)", "1/sqrt(2)");
    Scheme::new(
        "sdirk2",
        "SDIRK2 (γ = 1 − 1/√2)",
        "L-stable and second order: damps stiff modes like Backward Euler with less over-damping",
        implicit(&[&[g, "0"], &[one_minus_g, g]], &[one_minus_g, g]),
    )
    .with_citation("R. Alexander, Diagonally implicit Runge–Kutta methods for stiff ODEs, SIAM J. Numer. Anal. 14, 1977")
    .with_nominal_order(2)
}

/// `b̂` written exactly, with its published order, on an exact tableau.
fn with_b_hat(t: ButcherTableau, b_hat: &[&str], order: u32) -> ButcherTableau {
    t.with_embedded_exact(b_hat.iter().map(|v| entry(v)).collect(), Some(order))
        .expect("catalogue pairs are valid")
}

/// Heun–Euler 2(1): Heun's RK2 propagates, Forward Euler (b̂ = (1, 0)) estimates the error.
pub fn heun_euler() -> Scheme {
    Scheme::new(
        "heun-euler",
        "Heun–Euler 2(1)",
        "The smallest embedded pair: Heun's RK2 with Forward Euler's answer as the error estimate",
        with_b_hat(explicit(&[&[], &["1"]], &["1/2", "1/2"]), &["1", "0"], 1),
    )
    .with_citation("E. Hairer, S. P. Nørsett, G. Wanner, Solving ODEs I, 2nd ed., Springer 1993, §II.4 (embedded formulas)")
    .with_nominal_order(2)
}

/// Bogacki–Shampine 3(2), first same as last (MATLAB's ode23).
pub fn bogacki_shampine() -> Scheme {
    Scheme::new(
        "bogacki-shampine",
        "Bogacki–Shampine 3(2)",
        "Third order with a second-order estimate; FSAL: three v-evaluations per accepted step",
        with_b_hat(
            explicit(
                &[&[], &["1/2"], &["0", "3/4"], &["2/9", "1/3", "4/9"]],
                &["2/9", "1/3", "4/9", "0"],
            ),
            &["7/24", "1/4", "1/3", "1/8"],
            2,
        ),
    )
    .with_citation("P. Bogacki and L. F. Shampine, A 3(2) pair of Runge–Kutta formulas, Appl. Math. Lett. 2(4), 1989")
    .with_nominal_order(3)
}

/// Dormand–Prince 5(4), first same as last (MATLAB's ode45, SciPy's RK45): the fifth-order
/// solution propagates (local extrapolation).
pub fn dormand_prince() -> Scheme {
    let b = [
        "35/384",
        "0",
        "500/1113",
        "125/192",
        "-2187/6784",
        "11/84",
        "0",
    ];
    Scheme::new(
        "dormand-prince",
        "Dormand–Prince 5(4)",
        "The general-purpose adaptive method (ode45, RK45): fifth order, fourth-order estimate, FSAL",
        with_b_hat(
            explicit(
                &[
                    &[],
                    &["1/5"],
                    &["3/40", "9/40"],
                    &["44/45", "-56/15", "32/9"],
                    &["19372/6561", "-25360/2187", "64448/6561", "-212/729"],
                    &["9017/3168", "-355/33", "46732/5247", "49/176", "-5103/18656"],
                    &b[..6],
                ],
                &b,
            ),
            &["5179/57600", "0", "7571/16695", "393/640", "-92097/339200", "187/2100", "1/40"],
            4,
        ),
    )
    .with_citation("J. R. Dormand and P. J. Prince, A family of embedded Runge–Kutta formulae, J. Comput. Appl. Math. 6(1), 1980")
    .with_nominal_order(5)
}

/// Published decimal digits of a tableau given in decimals (Tsitouras 5(4)): the rows of A
/// below the diagonal, b and c, as printed (more digits than a double holds). The scheme's
/// doubles are these rounded; the double-double study ([`crate::study::precise`]) reads them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PublishedDigits {
    /// Rows of A below the diagonal (row i has i entries).
    pub a: &'static [&'static [&'static str]],
    /// The weights b.
    pub b: &'static [&'static str],
    /// The nodes c.
    pub c: &'static [&'static str],
}

impl PublishedDigits {
    /// The digits read as exact rationals (every decimal is one): the method as published, of
    /// which the catalogue's double tableau is the rounding ([`ButcherTableau::published`]).
    ///
    /// ```
    /// let d = stepwise::scheme::published_digits("tsitouras5").unwrap();
    /// let e = d.exact_tableau();
    /// // The nodes are the row sums only to the printed digits, and b sums to 1 − 1.4e-85.
    /// let sum = e.b.iter().fold(stepwise::scheme::exact::Exact::zero(), |s, v| &s + v);
    /// assert!(sum != stepwise::scheme::exact::Exact::one() && (sum.to_f64() - 1.0).abs() < 1e-80);
    /// ```
    pub fn exact_tableau(&self) -> super::ExactTableau {
        let read = |v: &str| parse_exact(v).expect("a published decimal");
        let s = self.b.len();
        let a = self
            .a
            .iter()
            .map(|row| {
                let mut r: Vec<Exact> = row.iter().map(|v| read(v)).collect();
                r.resize(s, Exact::zero());
                r
            })
            .collect();
        super::ExactTableau {
            a,
            b: self.b.iter().map(|v| read(v)).collect(),
            c: self.c.iter().map(|v| read(v)).collect(),
            field: 1,
            b_hat: None,
        }
    }
}

/// The published digits of the catalogue scheme `id`, when its tableau is given in decimals.
pub fn published_digits(id: &str) -> Option<&'static PublishedDigits> {
    match id {
        "tsitouras5" => Some(&TSITOURAS5_DIGITS),
        _ => None,
    }
}

/// Tsitouras 5(4)'s A, b and c as published (DifferentialEquations.jl's tableau digits).
/// Tsitouras 5(4)'s weights b as published (the last row of A is its first six).
const TSITOURAS5_B: [&str; 7] = [
    "0.09646076681806522951816731316512876333711995238157997181903319145764851595234062815396",
    "0.01",
    "0.4798896504144995747752495322905965199130404621990332488332634944254542060153074523509",
    "1.379008574103741893192274821856872770756462643091360525934940067397245698027561293331",
    "-3.290069515436080679901047585711363850115683290894936158531296799594813811049925401677",
    "2.324710524099773982415355918398765796109060233222962411944060046314465391054716027841",
    "0",
];

static TSITOURAS5_DIGITS: PublishedDigits = PublishedDigits {
    a: &[
        &[],
        &["0.161"],
        &[
            "-0.008480655492356988544426874250230774675121177393430391537369234245294192976164141156943",
            "0.3354806554923569885444268742502307746751211773934303915373692342452941929761641411569",
        ],
        &[
            "2.897153057105493432130432594192938764924887287701866490314866693455023795137503079289",
            "-6.359448489975074843148159912383825625952700647415626703305928850207288721235210244366",
            "4.362295432869581411017727318190886861027813359713760212991062156752264926097707165077",
        ],
        &[
            "5.325864828439256604428877920840511317836476253097040101202360397727981648835607691791",
            "-11.74888356406282787774717033978577296188744178259862899288666928009020615663593781589",
            "7.495539342889836208304604784564358155658679161518186721010132816213648793440552049753",
            "-0.09249506636175524925650207933207191611349983406029535244034750452930469056411389539635",
        ],
        &[
            "5.861455442946420028659251486982647890394337666164814434818157239052507339770711679748",
            "-12.92096931784710929170611868178335939541780751955743459166312250439928519268343184452",
            "8.159367898576158643180400794539253485181918321135053305748355423955009222648673734986",
            "-0.07158497328140099722453054252582973869127213147363544882721139659546372402303777878835",
            "-0.02826905039406838290900305721271224146717633626879770007617876201276764571291579142206",
        ],
        TSITOURAS5_B.split_at(6).0,
    ],
    b: &TSITOURAS5_B,
    c: &[
        "0",
        "0.161",
        "0.327",
        "0.9",
        "0.9800255409045096857298102862870245954942137979563024768854764293221195950761080302604",
        "1",
        "1",
    ],
};

/// Tsitouras 5(4), first same as last (DifferentialEquations.jl's default `Tsit5`). Published
/// as decimals (not exact fractions), so the tableau is in floating point and its order
/// conditions are decided to 1e-12: the digits below are the 85-digit values of the paper's
/// construction (as in OrdinaryDiffEq.jl), each read as its nearest double. The tableau also
/// carries those decimals read exactly ([`ButcherTableau::published`]): the stability and
/// monotonicity limits of the analysis are certified for the method as published.
pub fn tsitouras5() -> Scheme {
    let f = |v: &str| -> f64 { v.parse().expect("a decimal") };
    let row = |r: &[&str]| r.iter().map(|v| f(v)).collect::<Vec<f64>>();
    let d = &TSITOURAS5_DIGITS;
    let rows: Vec<Vec<f64>> = d.a.iter().map(|r| row(r)).collect();
    let b_hat = vec![
        f(
            "0.09468075576583945807478876255758922856117527357724631226139574065785592789071067303271",
        ),
        f(
            "0.009183565540343253096776363936645313759813746240984095238905939532922955247253608687270",
        ),
        f(
            "0.4877705284247615707855642599631228241516691959761363774365216240304071651579571959813",
        ),
        f("1.234297566930478985655109673884237654035539930748192848315425833500484878378061439761"),
        f(
            "-2.707712349983525454881109975059321670689605166938197378763992255714444407154902012702",
        ),
        f("1.866628418170587035753719399566211498666255505244122593996591602841258328965767580089"),
        1.0 / 66.0,
    ];
    let rows: Vec<&[f64]> = rows.iter().map(Vec::as_slice).collect();
    let c = row(d.c);
    let t = ButcherTableau::explicit(&rows, &row(d.b)).expect("a valid 7-stage tableau");
    let t = ButcherTableau::new(t.a().to_vec(), t.b().to_vec(), Some(c))
        .and_then(|t| t.with_embedded(b_hat, Some(4)))
        .expect("a valid pair")
        .with_published(d.exact_tableau())
        .expect("the doubles are the published digits rounded");
    Scheme::new(
        "tsitouras5",
        "Tsitouras 5(4)",
        "A 5(4) FSAL pair with smaller error constants than Dormand–Prince (DifferentialEquations.jl's default)",
        t,
    )
    .with_citation("Ch. Tsitouras, Runge–Kutta pairs of order 5(4) satisfying only the first column simplifying assumption, Comput. Math. Appl. 62(2), 2011")
    .with_nominal_order(5)
}

/// TR-BDF2 with γ = 2 − √2 (MATLAB's ode23tb): a trapezoidal stage to t_n + γΔt, then BDF2
/// to t_{n+1}, written as a three-stage ESDIRK (explicit first stage, both implicit stages with
/// diagonal d = γ/2). L-stable and stiffly accurate; the embedded b̂ is third order (Hosea and
/// Shampine), so the estimate is of the propagated second-order solution's error.
pub fn tr_bdf2() -> Scheme {
    // γ = 2 − √2, d = γ/2 = 1 − √2/2, w = √2/4
    let (d, w) = ("1 - sqrt(2)/2", "sqrt(2)/4");
    Scheme::new(
        "tr-bdf2",
        "TR-BDF2 2(3)",
        "L-stable one-step method for stiff problems: trapezoid then BDF2, with a third-order error estimate",
        with_b_hat(
            implicit(&[&["0", "0", "0"], &[d, d, "0"], &[w, w, d]], &[w, w, d]),
            // ((1 − w)/3, (3w + 1)/3, d/3)
            &["1/3 - sqrt(2)/12", "1/3 + sqrt(2)/4", "1/3 - sqrt(2)/6"],
            3,
        ),
    )
    .with_citation("M. E. Hosea and L. F. Shampine, Analysis and implementation of TR-BDF2, Appl. Numer. Math. 20, 1996; R. E. Bank et al., IEEE Trans. CAD 4, 1985")
    .with_nominal_order(2)
}
