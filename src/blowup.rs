//! The lecture's blow-up demo: a scheme stepping the test equation `dx/dt = λx`, `x(0) = 1`,
//! against the exact `e^{λt}`. With Forward Euler, λ = −1 and Δt = 11 it prints
//! 1, −10, 100, −1000, … instead of 1, 1.7·10⁻⁵, 2.8·10⁻¹⁰.
//!
//! Steps are taken by the crate's one time stepper ([`Stepper`], through the scheme's
//! [`Method`](crate::integrate::Method)) on the real 2 × 2 form of `dx/dt = λx`, not by
//! evaluating `R(z)`, so the demo also checks the analysis: one step must multiply x by `R(λΔt)`.

use crate::error::{Error, StepError};
use crate::integrate::{StepParams, Stepper};
use crate::scheme::Scheme;
use num_complex::Complex64;
use serde::Serialize;

/// The stepper of the demo: Newton converged to round-off (the system is linear, so one
/// iteration solves it), no retries.
fn stepper(scheme: &Scheme) -> Result<Stepper, StepError> {
    // one exact linear solve per implicit stage: the system is linear, so this is Newton's
    // answer without a convergence test that could fail
    let params = StepParams::default()
        .with_newton_tol(1e-14)
        .with_max_halvings(0)
        .with_implicit(crate::integrate::ImplicitSolve::Linearised);
    Stepper::new(scheme, params)
}

/// One step of `stepper` on `dx/dt = λx` (as the real system `(u, w)' = (a u − b w, b u + a w)`)
/// from `x` with step `dt`; `None` when the result is not finite.
fn step(stepper: &mut Stepper, lambda: Complex64, dt: f64, x: Complex64) -> Option<Complex64> {
    let sys = crate::integrate::ComplexLinear { lambda };
    let (mut t, mut s) = (0.0, [x.re, x.im]);
    stepper.step(&sys, &mut t, &mut s, dt).ok()?;
    Some(Complex64::new(s[0], s[1]))
}

/// One step of `scheme` on `dx/dt = λx` from `x` with `z = λΔt` (Δt = 1, λ = z): `x_{n+1}`, or
/// NaN when the step fails (the result overflows).
///
/// ```
/// # use num_complex::Complex64;
/// let fe = stepwise::scheme::forward_euler();
/// let x1 = stepwise::blowup::linear_step(&fe, Complex64::new(-11.0, 0.0), Complex64::new(1.0, 0.0));
/// assert_eq!(x1, Complex64::new(-10.0, 0.0));
/// ```
pub fn linear_step(scheme: &Scheme, z: Complex64, x: Complex64) -> Complex64 {
    stepper(scheme)
        .ok()
        .and_then(|mut st| step(&mut st, z, 1.0, x))
        .unwrap_or(Complex64::new(f64::NAN, f64::NAN))
}

/// A value that is a plain number when real, `{"re", "im"}` otherwise.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Value {
    /// A real value.
    Real(f64),
    /// A complex value.
    Complex {
        /// Real part.
        re: f64,
        /// Imaginary part.
        im: f64,
    },
}

impl Value {
    fn of(z: Complex64, real: bool) -> Self {
        if real {
            Value::Real(z.re)
        } else {
            Value::Complex { re: z.re, im: z.im }
        }
    }
}

impl std::fmt::Display for Value {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Value::Real(v) if v != 0.0 && !(1e-4..1e16).contains(&v.abs()) => write!(f, "{v:e}"),
            Value::Real(v) => write!(f, "{v}"),
            Value::Complex { re, im } => write!(
                f,
                "{}",
                crate::numbers::format_complex(Complex64::new(re, im))
            ),
        }
    }
}

/// One row of the demo table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Row {
    /// Step number.
    pub n: usize,
    /// Time `n Δt`.
    pub t: f64,
    /// The scheme's `x_n`.
    pub x: Value,
    /// `e^{λ t_n}`.
    pub exact: Value,
    /// `|x_n − e^{λ t_n}|`.
    pub error: f64,
}

/// Run the demo: `steps` steps of size `dt` from `x_0 = 1` (rows for n = 0 … steps). When
/// the state overflows the table ends at the last finite row (fewer than `steps + 1` rows).
///
/// ```
/// let rows = stepwise::blowup::run(&stepwise::scheme::forward_euler(), num_complex::Complex64::new(-1.0, 0.0), 11.0, 5).unwrap();
/// let xs: Vec<String> = rows.iter().map(|r| r.x.to_string()).collect();
/// assert_eq!(xs, ["1", "-10", "100", "-1000", "10000", "-100000"]);
/// ```
pub fn run(scheme: &Scheme, lambda: Complex64, dt: f64, steps: usize) -> Result<Vec<Row>, Error> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(Error::Input(format!(
            "Δt must be a positive finite number, got {dt}"
        )));
    }
    if !(lambda.re.is_finite() && lambda.im.is_finite()) {
        return Err(Error::Input(format!("λ must be finite, got {lambda}")));
    }
    if steps > 1_000_000 {
        return Err(Error::Input(format!("at most 1000000 steps, got {steps}")));
    }
    let real = lambda.im == 0.0;
    let mut st = stepper(scheme).map_err(|e| Error::Input(e.to_string()))?;
    let mut x = Complex64::new(1.0, 0.0);
    let mut rows = Vec::with_capacity(steps + 1);
    for n in 0..=steps {
        let t = n as f64 * dt;
        let exact = (lambda * t).exp();
        rows.push(Row {
            n,
            t,
            x: Value::of(x, real),
            exact: Value::of(exact, real),
            error: (x - exact).norm(),
        });
        if n == steps {
            break;
        }
        match step(&mut st, lambda, dt, x) {
            Some(next) => x = next,
            None => break, // overflowed: the table ends here
        }
    }
    Ok(rows)
}
