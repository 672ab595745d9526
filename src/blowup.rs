//! The lecture's blow-up demo: a scheme stepping the test equation `dx/dt = λx`, `x(0) = 1`,
//! against the exact `e^{λt}`. With Forward Euler, λ = −1 and Δt = 11 it prints
//! 1, −10, 100, −1000, … instead of 1, 1.7·10⁻⁵, 2.8·10⁻¹⁰.
//!
//! Steps are taken by solving the scheme's stage equations (explicit stages in order, implicit
//! stages by a complex linear solve, Shu–Osher forms as written), not by evaluating `R(z)`, so the
//! demo also checks the analysis: one step must multiply x by exactly `R(λΔt)`.

use crate::error::Error;
use crate::scheme::Scheme;
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;
use serde::Serialize;

/// One step of `scheme` on `dx/dt = λx` from `x` with `z = λΔt`: `x_{n+1}`.
///
/// ```
/// # use num_complex::Complex64;
/// let fe = stepwise::scheme::forward_euler();
/// let x1 = stepwise::blowup::linear_step(&fe, Complex64::new(-11.0, 0.0), Complex64::new(1.0, 0.0));
/// assert_eq!(x1, Complex64::new(-10.0, 0.0));
/// ```
pub fn linear_step(scheme: &Scheme, z: Complex64, x: Complex64) -> Complex64 {
    if let Some(form) = scheme.shu_osher() {
        // y_i = Σ_j α_ij y_j + Δt β_ij λ y_j
        let mut y = vec![x];
        for (ra, rb) in form.alpha().iter().zip(form.beta()) {
            let yi = ra
                .iter()
                .zip(rb)
                .zip(&y)
                .map(|((&a, &b), &yj)| a * yj + b * z * yj)
                .sum();
            y.push(yi);
        }
        return *y.last().expect("at least one stage");
    }
    let t = scheme.tableau();
    let s = t.stages();
    // Stage slopes k_i = λ (x + Δt Σ_j a_ij k_j); write Δt k_i = κ_i: κ = z (x 𝟙 + A κ).
    let kappa: Vec<Complex64> = if t.is_explicit() {
        let mut k = Vec::with_capacity(s);
        for i in 0..s {
            let acc: Complex64 = (0..i).map(|j| t.a()[i][j] * k[j]).sum();
            k.push(z * (x + acc));
        }
        k
    } else {
        let m = DMatrix::from_fn(s, s, |i, j| {
            let delta = if i == j { 1.0 } else { 0.0 };
            Complex64::new(delta, 0.0) - z * t.a()[i][j]
        });
        let rhs = DVector::from_element(s, z * x);
        match m.lu().solve(&rhs) {
            Some(k) => k.iter().copied().collect(),
            None => vec![Complex64::new(f64::NAN, f64::NAN); s],
        }
    };
    x + t
        .b()
        .iter()
        .zip(&kappa)
        .map(|(&b, &k)| b * k)
        .sum::<Complex64>()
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

/// Run the demo: `steps` steps of size `dt` from `x_0 = 1` (rows for n = 0 … steps).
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
    let z = lambda * dt;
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
        x = linear_step(scheme, z, x);
    }
    Ok(rows)
}
