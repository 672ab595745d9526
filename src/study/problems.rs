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
}

/// The built-in problem names.
pub const NAMES: [&str; 7] = [
    "decay",
    "stiff-decay",
    "rotation",
    "cubic-decay",
    "spring",
    "van-der-pol",
    "robertson",
];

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
        for kv in params.into_iter().flat_map(|p| p.split(',')) {
            let (key, value) = kv
                .split_once('=')
                .ok_or_else(|| bad(format!("expected key=value, got `{kv}`")))?;
            let key = key.trim();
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
            ProblemKind::VanDerPol { .. } | ProblemKind::Robertson => None,
        }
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

    fn velocity(&self, _t: f64, x: &[f64], out: &mut [f64]) {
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
        }
    }

    fn jacobian(&self, _t: f64, x: &[f64], jac: &mut DMatrix<f64>) -> bool {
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
        }
        true
    }
}
