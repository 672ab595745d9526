//! The Shu–Osher form: an explicit method written as convex combinations of Forward Euler steps.
//!
//! Stages are `y_0 = x_n` and, for `i = 1 … s`,
//! `y_i = Σ_{j<i} (α_ij y_j + Δt β_ij v(y_j, t_n + c_j Δt))`, with `x_{n+1} = y_s`.
//! When every `α_ij ≥ 0` and `β_ij ≥ 0`, each stage is a convex combination of Forward Euler steps
//! `y_j + Δt (β_ij/α_ij) v(y_j)`, so the method keeps any convex property (monotonicity, TVD) that
//! Forward Euler keeps with step `Δt · min α_ij/β_ij`: that ratio is the SSP coefficient this form
//! certifies.
//!
//! # References
//! C.-W. Shu and S. Osher, "Efficient implementation of essentially non-oscillatory
//! shock-capturing schemes", J. Comput. Phys. 77 (1988) 439–471.

use super::ButcherTableau;
use crate::error::TableauError;

/// An explicit method in Shu–Osher form. Row `i - 1` of `alpha` and `beta` holds the `i`
/// coefficients that build stage `y_i` from `y_0 … y_{i-1}`.
#[derive(Debug, Clone, PartialEq)]
pub struct ShuOsher {
    alpha: Vec<Vec<f64>>,
    beta: Vec<Vec<f64>>,
}

impl ShuOsher {
    /// Build and validate: row `i` (0-based) of both arrays has `i + 1` entries, every α row sums to
    /// 1 (consistency), and all entries are finite.
    pub fn new(alpha: Vec<Vec<f64>>, beta: Vec<Vec<f64>>) -> Result<Self, TableauError> {
        let shape = |m: String| Err(TableauError::ShuOsherShape(m));
        if alpha.is_empty() || alpha.len() != beta.len() {
            return shape(format!(
                "α has {} rows and β has {}",
                alpha.len(),
                beta.len()
            ));
        }
        for (i, (ra, rb)) in alpha.iter().zip(&beta).enumerate() {
            if ra.len() != i + 1 || rb.len() != i + 1 {
                return shape(format!("row {i} of α and β must have {} entries", i + 1));
            }
            if ra.iter().chain(rb).any(|v| !v.is_finite()) {
                return shape(format!("row {i} has a non-finite coefficient"));
            }
            let sum: f64 = ra.iter().sum();
            if (sum - 1.0).abs() > 1e-14 {
                return shape(format!("row {i} of α sums to {sum}, not 1"));
            }
        }
        Ok(Self { alpha, beta })
    }

    /// The number of stages (v-evaluations per step).
    pub fn stages(&self) -> usize {
        self.alpha.len()
    }

    /// The α coefficients, row `i - 1` building stage `y_i`.
    pub fn alpha(&self) -> &[Vec<f64>] {
        &self.alpha
    }

    /// The β coefficients (multiplying `Δt v(y_j)`), same layout as [`alpha`](Self::alpha).
    pub fn beta(&self) -> &[Vec<f64>] {
        &self.beta
    }

    /// The same method as a Butcher tableau: writing `y_i = x_n + Δt Σ_k a_ik v(y_k)`, the rows
    /// follow `a_i = Σ_j α_ij a_j + β_i`.
    pub fn to_butcher(&self) -> ButcherTableau {
        let s = self.stages();
        // rows[i] expresses y_i; y_0 = x_n has no v terms.
        let mut rows = vec![vec![0.0; s]; s + 1];
        for i in 1..=s {
            let mut r = vec![0.0; s];
            for j in 0..i {
                let (alpha, beta) = (self.alpha[i - 1][j], self.beta[i - 1][j]);
                for (rk, yk) in r.iter_mut().zip(&rows[j]) {
                    *rk += alpha * yk;
                }
                r[j] += beta;
            }
            rows[i] = r;
        }
        let b = rows.pop().expect("s + 1 rows");
        ButcherTableau::new(rows, b, None).expect("a valid Shu–Osher form gives a valid tableau")
    }

    /// The SSP coefficient this particular form certifies: `min α_ij / β_ij` over entries with
    /// `β_ij > 0` (`None` when some coefficient is negative, so the form certifies nothing). The
    /// method's true SSP coefficient (see `analysis::ssp_coefficient`) is at least this.
    pub fn certified_ssp(&self) -> Option<f64> {
        let mut r = f64::INFINITY;
        for (ra, rb) in self.alpha.iter().zip(&self.beta) {
            for (&a, &b) in ra.iter().zip(rb) {
                if a < 0.0 || b < 0.0 {
                    return None;
                }
                if b > 0.0 {
                    r = r.min(a / b);
                }
            }
        }
        Some(r)
    }
}
