//! Built-in named problems shared by the tests, studies, the book and the CLI, each with its
//! exact solution (or a published reference value) where one exists.
//!
//! | name | system | x(0) | exact |
//! |---|---|---|---|
//! | `decay` | `x' = λx`, λ = −1 (`decay:lambda=L`) | 1 | `e^{λt}` |
//! | `stiff-decay` | `x' = λx`, λ = −10⁶ | 1 | `e^{λt}` |
//! | `rotation` | `(x, y)' = ω(−y, x)`, ω = 1 | (1, 0) | `(cos ωt, sin ωt)` |
//! | `cubic-decay` | `x' = −x³` | 10 | `x₀ / √(1 + 2x₀²t)` |
//! | `spring` | `(x, u)' = (u, −k x)`, k = 10⁴ (`spring:k=K`): stiff linear spring | (1, 0) | `(cos ωt, −ω sin ωt)`, `ω = √k` |
//! | `van-der-pol` | `(x, y)' = (y, μ((1 − x²) y − x))`, μ = 1000 (`van-der-pol:mu=M`); period ≈ 1.61 | (2, 0) | none |
//! | `robertson` | Robertson's chemical kinetics (3 species) | (1, 0, 0) | reference at t = 40 |
//! | `time-dependent` | `x' = cos(t) x` | 1 | `e^{sin t}` |
//! | `logistic` | `x' = x (1 − x)` | 0.1 | `1 / (1 + 9 e^{−t})` |
//! | `vortex` | a particle in the vortex `v = (−y, x) / (1 + x² + y²)` | (1/2, 0) | rotation at `ω = 1/(1 + r₀²) = 4/5` |
//!
//! Van der Pol with `μ ≤ 10` (not stiff) has a tight reference instead of a closed form:
//! [`Problem::solution_at`] computes it once by RK4 at `Δt ≈ 2⁻¹⁰` and `2⁻¹¹` combined by
//! Richardson extrapolation, accurate to about 10⁻¹² ([`REFERENCE_TOLERANCE`]).
//!
//! # References
//! H. H. Robertson, "The solution of a set of reaction rate equations", in Numerical Analysis,
//! Academic Press 1966; E. Hairer and G. Wanner, Solving Ordinary Differential Equations II,
//! Springer 1996, §IV.1 (Robertson, Van der Pol) and §IV.10 (the reference value at t = 40).

use crate::error::ProblemError;
use crate::integrate::System;
use nalgebra::DMatrix;

/// Which built-in problem, with its parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum ProblemKind {
    /// `x' = λx` (`decay`, and `stiff-decay` with λ = −10⁶).
    Decay {
        /// The rate λ.
        lambda: f64,
    },
    /// `(x, y)' = ω(−y, x)`: pure rotation, eigenvalues ±iω.
    Rotation {
        /// Angular speed ω.
        omega: f64,
    },
    /// `x' = −x³`.
    CubicDecay,
    /// `(x, u)' = (u, −k x)`: a stiff linear spring, eigenvalues ±i√k.
    Spring {
        /// Stiffness k.
        k: f64,
    },
    /// The Van der Pol oscillator in Hairer & Wanner's scaling `(x, y)' = (y, μ((1 − x²)y − x))`
    /// (their ε = 1/μ): for large μ, slow phases along `y = x/(1 − x²)` and jumps at `|x| = 1`,
    /// period ≈ `3 − 2 ln 2 ≈ 1.61` whatever μ; the fast time scale is `1/μ`.
    VanDerPol {
        /// Stiffness parameter μ.
        mu: f64,
    },
    /// Robertson's chemical kinetics: `y₁' = −0.04y₁ + 10⁴y₂y₃`,
    /// `y₂' = 0.04y₁ − 10⁴y₂y₃ − 3·10⁷y₂²`, `y₃' = 3·10⁷y₂²`.
    Robertson,
    /// `x' = cos(t) x`: linear with a time-dependent coefficient; `x = x₀ e^{sin t}`.
    TimeDependent,
    /// `x' = x (1 − x)`: logistic growth; `x = 1 / (1 + (1/x₀ − 1) e^{−t})`.
    Logistic,
    /// A particle advected by the smooth vortex `v(x, y) = (−y, x) / (1 + x² + y²)`: it keeps its
    /// radius r₀ and turns at the constant angular speed `ω = 1/(1 + r₀²)`.
    Vortex,
}

/// The built-in problem names.
pub const NAMES: [&str; 10] = [
    "decay",
    "stiff-decay",
    "rotation",
    "cubic-decay",
    "spring",
    "van-der-pol",
    "robertson",
    "time-dependent",
    "logistic",
    "vortex",
];

/// The smooth problems of the convergence and work-precision studies, as specs: each has an
/// exact solution, or (Van der Pol at μ = 1) a tight reference.
pub const SMOOTH: [&str; 6] = [
    "decay",
    "rotation",
    "time-dependent",
    "logistic",
    "van-der-pol:mu=1",
    "vortex",
];

/// Accuracy of the computed Van der Pol reference (max norm), see [`Problem::solution_at`].
pub const REFERENCE_TOLERANCE: f64 = 1e-12;

/// The largest μ for which [`Problem::solution_at`] computes a Van der Pol reference (beyond it
/// the problem is stiff and RK4 at a tiny step would be slow).
pub const REFERENCE_MAX_MU: f64 = 10.0;

/// A named problem: a [`System`] with an initial state, a default end time and, where one
/// exists, the exact solution.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    name: String,
    kind: ProblemKind,
    x0: Vec<f64>,
    t_end: f64,
}

impl Problem {
    /// The problem of `kind` with its default initial state and end time.
    pub fn new(kind: ProblemKind) -> Self {
        let (name, x0, t_end) = match kind {
            ProblemKind::Decay { lambda } if lambda <= -1e5 => ("stiff-decay", vec![1.0], 1.0),
            ProblemKind::Decay { .. } => ("decay", vec![1.0], 1.0),
            ProblemKind::Rotation { .. } => ("rotation", vec![1.0, 0.0], std::f64::consts::TAU),
            ProblemKind::CubicDecay => ("cubic-decay", vec![10.0], 100.0),
            ProblemKind::Spring { .. } => ("spring", vec![1.0, 0.0], 1.0),
            ProblemKind::VanDerPol { .. } => ("van-der-pol", vec![2.0, 0.0], 5.0),
            ProblemKind::Robertson => ("robertson", vec![1.0, 0.0, 0.0], 40.0),
            ProblemKind::TimeDependent => ("time-dependent", vec![1.0], 5.0),
            ProblemKind::Logistic => ("logistic", vec![0.1], 10.0),
            ProblemKind::Vortex => ("vortex", vec![0.5, 0.0], std::f64::consts::TAU),
        };
        Self {
            name: name.to_string(),
            kind,
            x0,
            t_end,
        }
    }

    /// A problem from a spec: a name, optionally with parameters (`van-der-pol:mu=100`,
    /// `decay:lambda=-3`, `spring:k=1e6`, `rotation:omega=2`).
    ///
    /// ```
    /// # use stepwise::study::problems::Problem;
    /// let p = Problem::by_name("van-der-pol:mu=10").unwrap();
    /// assert_eq!(p.name(), "van-der-pol");
    /// assert!(Problem::by_name("lorenz").unwrap_err().to_string().contains("known: decay"));
    /// ```
    pub fn by_name(spec: &str) -> Result<Self, ProblemError> {
        let spec = spec.trim();
        let (name, params) = match spec.split_once(':') {
            Some((n, p)) => (n, Some(p)),
            None => (spec, None),
        };
        let (mut kind, keys): (ProblemKind, &[&str]) = match name {
            "decay" => (ProblemKind::Decay { lambda: -1.0 }, &["lambda"]),
            "stiff-decay" => (ProblemKind::Decay { lambda: -1e6 }, &[]),
            "rotation" => (ProblemKind::Rotation { omega: 1.0 }, &["omega"]),
            "cubic-decay" => (ProblemKind::CubicDecay, &[]),
            "spring" => (ProblemKind::Spring { k: 1e4 }, &["k"]),
            "van-der-pol" => (ProblemKind::VanDerPol { mu: 1000.0 }, &["mu"]),
            "robertson" => (ProblemKind::Robertson, &[]),
            "time-dependent" => (ProblemKind::TimeDependent, &[]),
            "logistic" => (ProblemKind::Logistic, &[]),
            "vortex" => (ProblemKind::Vortex, &[]),
            _ => {
                return Err(ProblemError::UnknownProblem {
                    name: name.to_string(),
                    known: NAMES.join(", "),
                });
            }
        };
        let bad = |message: String| ProblemError::BadParameter {
            name: name.to_string(),
            message,
        };
        let mut seen: Vec<&str> = Vec::new();
        for kv in params.into_iter().flat_map(|p| p.split(',')) {
            let (key, value) = kv
                .split_once('=')
                .ok_or_else(|| bad(format!("expected key=value, got `{kv}`")))?;
            let key = key.trim();
            if seen.contains(&key) {
                return Err(bad(format!("parameter `{key}` given twice")));
            }
            seen.push(key);
            if !keys.contains(&key) {
                return Err(bad(format!(
                    "unknown parameter `{key}` (takes: {})",
                    if keys.is_empty() {
                        "none".to_string()
                    } else {
                        keys.join(", ")
                    }
                )));
            }
            let v = crate::numbers::parse_fraction(value.trim()).map_err(|e| bad(e.to_string()))?;
            if !v.is_finite() {
                return Err(bad(format!("{key} must be finite, got {v}")));
            }
            match &mut kind {
                ProblemKind::Decay { lambda } => *lambda = v,
                ProblemKind::Rotation { omega } => *omega = v,
                ProblemKind::Spring { k } if v > 0.0 => *k = v,
                ProblemKind::VanDerPol { mu } if v >= 0.0 => *mu = v,
                _ => return Err(bad(format!("{key} must be positive, got {v}"))),
            }
        }
        let mut p = Self::new(kind);
        p.name = name.to_string();
        Ok(p)
    }

    /// The problem's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Which problem, with its parameters.
    pub fn kind(&self) -> ProblemKind {
        self.kind
    }

    /// The default initial state `x(0)`.
    pub fn initial_state(&self) -> Vec<f64> {
        self.x0.clone()
    }

    /// The default end time (a few time constants or periods).
    pub fn default_t_end(&self) -> f64 {
        self.t_end
    }

    /// The exact solution from the default initial state at `t ≥ 0`, where one exists.
    pub fn exact(&self, t: f64) -> Option<Vec<f64>> {
        match self.kind {
            ProblemKind::Decay { lambda } => Some(vec![self.x0[0] * (lambda * t).exp()]),
            ProblemKind::Rotation { omega } => Some(vec![(omega * t).cos(), (omega * t).sin()]),
            ProblemKind::CubicDecay => {
                let x0 = self.x0[0];
                Some(vec![x0 / (1.0 + 2.0 * x0 * x0 * t).sqrt()])
            }
            ProblemKind::Spring { k } => {
                let w = k.sqrt();
                Some(vec![(w * t).cos(), -w * (w * t).sin()])
            }
            ProblemKind::TimeDependent => Some(vec![self.x0[0] * t.sin().exp()]),
            ProblemKind::Logistic => {
                let x0 = self.x0[0];
                Some(vec![1.0 / (1.0 + (1.0 / x0 - 1.0) * (-t).exp())])
            }
            ProblemKind::Vortex => {
                let (x0, y0) = (self.x0[0], self.x0[1]);
                let w = t / (1.0 + x0 * x0 + y0 * y0);
                let (s, c) = w.sin_cos();
                Some(vec![c * x0 - s * y0, s * x0 + c * y0])
            }
            ProblemKind::VanDerPol { .. } | ProblemKind::Robertson => None,
        }
    }

    /// The solution at each of `times` (sorted, `≥ 0`): the exact one where it exists, else for
    /// Van der Pol with `μ ≤` [`REFERENCE_MAX_MU`] a reference computed once here by RK4 at
    /// steps of about 2⁻¹⁰ and half that, Richardson-extrapolated (`(16 x_{h/2} − x_h)/15`),
    /// accurate to [`REFERENCE_TOLERANCE`]; `None` otherwise (Robertson's published value is
    /// at t = 40 only, see [`reference`](Self::reference)).
    ///
    /// ```
    /// # use stepwise::study::problems::Problem;
    /// let p = Problem::by_name("logistic").unwrap();
    /// let x = p.solution_at(&[0.0, 10.0]).unwrap();
    /// assert!((x[1][0] - 1.0 / (1.0 + 9.0 * (-10.0f64).exp())).abs() < 1e-15);
    /// assert!(Problem::by_name("van-der-pol").unwrap().solution_at(&[1.0]).is_none()); // μ = 1000
    /// ```
    pub fn solution_at(&self, times: &[f64]) -> Option<Vec<Vec<f64>>> {
        if times.windows(2).any(|w| w[1] < w[0]) || times.iter().any(|t| t.is_nan() || *t < 0.0) {
            return None;
        }
        if self.exact(0.0).is_some() {
            return times.iter().map(|&t| self.exact(t)).collect();
        }
        match self.kind {
            ProblemKind::VanDerPol { mu } if mu <= REFERENCE_MAX_MU => {
                let coarse = self.rk4_reference(times, 1024.0)?;
                let fine = self.rk4_reference(times, 2048.0)?;
                Some(
                    coarse
                        .iter()
                        .zip(&fine)
                        .map(|(c, f)| {
                            c.iter()
                                .zip(f)
                                .map(|(c, f)| (16.0 * f - c) / 15.0)
                                .collect()
                        })
                        .collect(),
                )
            }
            _ => None,
        }
    }

    /// The accuracy of [`solution_at`](Self::solution_at): 0 for an exact solution,
    /// [`REFERENCE_TOLERANCE`] for a computed reference.
    pub fn solution_tolerance(&self) -> f64 {
        if self.exact(0.0).is_some() {
            0.0
        } else {
            REFERENCE_TOLERANCE
        }
    }

    /// RK4 through `times` with about `per_unit` equal steps per unit time between them.
    fn rk4_reference(&self, times: &[f64], per_unit: f64) -> Option<Vec<Vec<f64>>> {
        use crate::integrate::{StepParams, Stepper};
        let mut stepper = Stepper::new(&crate::scheme::rk4(), StepParams::default()).ok()?;
        let (mut t, mut x) = (0.0, self.initial_state());
        let mut out = Vec::with_capacity(times.len());
        for &target in times {
            let n = ((target - t) * per_unit).ceil().max(0.0) as u64;
            if n > 0 {
                let (start, dt) = (t, (target - t) / n as f64);
                for i in 0..n {
                    let mut ti = start + i as f64 * dt;
                    stepper.step(self, &mut ti, &mut x, dt).ok()?;
                }
            }
            t = target;
            out.push(x.clone());
        }
        Some(out)
    }

    /// A published reference value `(t, x(t))` for problems without a closed form: Robertson at
    /// t = 40, `(0.7158270687, 0.9185534764·10⁻⁵, 0.2841637457)` (Hairer & Wanner II, §IV.10).
    pub fn reference(&self) -> Option<(f64, Vec<f64>)> {
        match self.kind {
            ProblemKind::Robertson => {
                Some((40.0, vec![0.7158270687, 0.9185534764e-5, 0.2841637457]))
            }
            _ => None,
        }
    }
}

impl std::str::FromStr for Problem {
    type Err = ProblemError;
    fn from_str(s: &str) -> Result<Self, ProblemError> {
        Problem::by_name(s)
    }
}

impl System for Problem {
    fn dim(&self) -> usize {
        self.x0.len()
    }

    fn velocity(&self, t: f64, x: &[f64], out: &mut [f64]) {
        match self.kind {
            ProblemKind::Decay { lambda } => out[0] = lambda * x[0],
            ProblemKind::Rotation { omega } => {
                out[0] = -omega * x[1];
                out[1] = omega * x[0];
            }
            ProblemKind::CubicDecay => out[0] = -x[0] * x[0] * x[0],
            ProblemKind::Spring { k } => {
                out[0] = x[1];
                out[1] = -k * x[0];
            }
            ProblemKind::VanDerPol { mu } => {
                out[0] = x[1];
                out[1] = mu * ((1.0 - x[0] * x[0]) * x[1] - x[0]);
            }
            ProblemKind::Robertson => {
                let (a, b, c) = (x[0], x[1], x[2]);
                out[0] = -0.04 * a + 1e4 * b * c;
                out[2] = 3e7 * b * b;
                out[1] = 0.04 * a - 1e4 * b * c - 3e7 * b * b;
            }
            ProblemKind::TimeDependent => out[0] = t.cos() * x[0],
            ProblemKind::Logistic => out[0] = x[0] * (1.0 - x[0]),
            ProblemKind::Vortex => {
                let g = 1.0 / (1.0 + x[0] * x[0] + x[1] * x[1]);
                out[0] = -x[1] * g;
                out[1] = x[0] * g;
            }
        }
    }

    fn jacobian(&self, t: f64, x: &[f64], jac: &mut DMatrix<f64>) -> bool {
        match self.kind {
            ProblemKind::Decay { lambda } => jac[(0, 0)] = lambda,
            ProblemKind::Rotation { omega } => {
                jac[(0, 1)] = -omega;
                jac[(1, 0)] = omega;
            }
            ProblemKind::CubicDecay => jac[(0, 0)] = -3.0 * x[0] * x[0],
            ProblemKind::Spring { k } => {
                jac[(0, 1)] = 1.0;
                jac[(1, 0)] = -k;
            }
            ProblemKind::VanDerPol { mu } => {
                jac[(0, 1)] = 1.0;
                jac[(1, 0)] = mu * (-2.0 * x[0] * x[1] - 1.0);
                jac[(1, 1)] = mu * (1.0 - x[0] * x[0]);
            }
            ProblemKind::Robertson => {
                let (b, c) = (x[1], x[2]);
                jac[(0, 0)] = -0.04;
                jac[(0, 1)] = 1e4 * c;
                jac[(0, 2)] = 1e4 * b;
                jac[(1, 0)] = 0.04;
                jac[(1, 1)] = -1e4 * c - 6e7 * b;
                jac[(1, 2)] = -1e4 * b;
                jac[(2, 1)] = 6e7 * b;
            }
            ProblemKind::TimeDependent => jac[(0, 0)] = t.cos(),
            ProblemKind::Logistic => jac[(0, 0)] = 1.0 - 2.0 * x[0],
            ProblemKind::Vortex => {
                let g = 1.0 / (1.0 + x[0] * x[0] + x[1] * x[1]);
                let g2 = 2.0 * g * g;
                jac[(0, 0)] = x[0] * x[1] * g2;
                jac[(0, 1)] = -g + x[1] * x[1] * g2;
                jac[(1, 0)] = g - x[0] * x[0] * g2;
                jac[(1, 1)] = -x[0] * x[1] * g2;
            }
        }
        true
    }

    /// The second-order problems, `x' = v`, `v' = a` (splitting methods can step them): the
    /// spring (a force of x alone) and Van der Pol (its acceleration reads v).
    fn partition(&self) -> Option<crate::integrate::Partition> {
        let p = crate::integrate::Partition::mechanical(1);
        match self.kind {
            ProblemKind::Spring { .. } => Some(p),
            ProblemKind::VanDerPol { .. } => Some(crate::integrate::Partition {
                acceleration_reads_velocity: true,
                ..p
            }),
            _ => None,
        }
    }
}
