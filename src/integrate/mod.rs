//! How to advance a real system `dx/dt = v(x, t)`: the [`System`] trait every integrator steps.
//!
//! (The steppers themselves are being built; this module fixes the interface they share with the
//! studies and the particle systems.)

/// A first-order system `dx/dt = v(x, t)` with state `x ∈ ℝⁿ`.
///
/// Implementors write v into a caller-provided buffer, so stepping allocates nothing per
/// evaluation. The dimension may change between steps (particles are born and die), never during
/// one.
pub trait System {
    /// Number of unknowns n.
    fn dim(&self) -> usize;

    /// Write `v(x, t)` into `out` (both of length [`dim`](Self::dim)).
    fn velocity(&self, t: f64, x: &[f64], out: &mut [f64]);

    /// Write the Jacobian `∂v/∂x` at `(x, t)` into `jac` (n × n, column-major, zeroed by the
    /// caller) and return `true`; the default returns `false`, meaning "use finite differences".
    fn jacobian(&self, _t: f64, _x: &[f64], _jac: &mut nalgebra::DMatrix<f64>) -> bool {
        false
    }
}
