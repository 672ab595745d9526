//! # stepwise
//!
//! Time integration for animation physics, after the lecture "Particle Systems" (R. Bridson,
//! CS533D): the exact stability analysis of any Runge–Kutta tableau, the lecture's figures, and
//! (growing) integrators and particle systems built on the same data.
//!
//! ## Module map
//! * [`scheme`] — what a method *is*: Butcher tableaux, Shu–Osher forms, the catalogue, TOML files.
//! * [`analysis`] — what a method *does* on `dx/dt = λx`: `R(z)`, stability and monotonicity
//!   limits, order, stable Δt.
//! * [`integrate`] — how to advance a real system `dx/dt = v(x, t)`: [`integrate::Stepper`].
//! * [`study`] — built-in problems with exact solutions; convergence-order and work-precision
//!   studies.
//! * [`particles`] — particle systems (SoA attributes, emitters, fields, forces, collisions,
//!   TOML scenes, blackbody rendering) stepped by [`integrate`].
//! * [`io`] — bounded reading of input files and all-or-nothing output.
//! * [`explore`] — the interactive stability explorer: the analysis as JSON, and its web page.
//! * [`numbers`] — parsing fractions and complex numbers as users type them.
//! * [`error`] — one error enum per layer.
//!
//! ## Symbols
//! | symbol | meaning |
//! |---|---|
//! | `x`, `v(x, t)` | state and velocity: `dx/dt = v(x, t)` |
//! | `Δt`, `λ`, `z = λΔt` | time step, eigenvalue of `∂v/∂x`, the point in the complex plane |
//! | `s`, `A`, `b`, `c` | stages and Butcher tableau |
//! | `R(z) = P(z)/Q(z)` | amplification factor (stability function) |
//! | `p` | order of accuracy |
//!
//! ## Quick start
//! ```
//! use stepwise::analysis::{StabilityFunction, real_stability_limit, Limit};
//! let fe = stepwise::scheme::forward_euler();
//! let r = StabilityFunction::from_tableau(fe.tableau());
//! assert_eq!(real_stability_limit(&r), Limit::Finite(2.0)); // Δt < 2/|λ|
//! ```
#![warn(missing_docs)]
#![deny(clippy::float_cmp)]

pub mod analysis;
pub mod blowup;
pub mod error;
pub mod explore;
pub mod integrate;
pub mod io;
pub mod numbers;
pub mod particles;
pub mod plot;
pub mod scheme;
pub mod simd;
pub mod study;

pub use error::Error;

/// Every Rust block of the book runs as a doctest (`cargo test --doc`).
#[cfg(doctest)]
mod book {
    #[doc = include_str!("../book/src/intro.md")]
    struct Intro;
    #[doc = include_str!("../book/src/why.md")]
    struct Why;
    #[doc = include_str!("../book/src/particles.md")]
    struct Particles;
    #[doc = include_str!("../book/src/particle-scenes.md")]
    struct ParticleScenes;
    #[doc = include_str!("../book/src/forward-euler.md")]
    struct ForwardEuler;
    #[doc = include_str!("../book/src/error.md")]
    struct Error;
    #[doc = include_str!("../book/src/test-equation.md")]
    struct TestEquation;
    #[doc = include_str!("../book/src/stability-region.md")]
    struct StabilityRegion;
    #[doc = include_str!("../book/src/runge-kutta.md")]
    struct RungeKutta;
    #[doc = include_str!("../book/src/time-steps.md")]
    struct TimeSteps;
    #[doc = include_str!("../book/src/implicit.md")]
    struct Implicit;
    #[doc = include_str!("../book/src/trapezoid.md")]
    struct Trapezoid;
    #[doc = include_str!("../book/src/monotonicity.md")]
    struct Monotonicity;
    #[doc = include_str!("../book/src/tableaux.md")]
    struct Tableaux;
    #[doc = include_str!("../book/src/accuracy-cost.md")]
    struct AccuracyCost;
    #[doc = include_str!("../book/src/which-scheme.md")]
    struct WhichScheme;
    #[doc = include_str!("../book/src/verlet.md")]
    struct Verlet;
    #[doc = include_str!("../book/src/adaptivity.md")]
    struct Adaptivity;
    #[doc = include_str!("../book/src/limits.md")]
    struct Limits;
}
