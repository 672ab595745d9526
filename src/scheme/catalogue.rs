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
}

impl SchemeId {
    /// Every catalogue entry, in the lecture's order (explicit first, then implicit).
    pub const ALL: [SchemeId; 11] = [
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
