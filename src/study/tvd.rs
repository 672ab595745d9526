//! Total variation under a nonlinear problem: why TVD-RK3 is not just "another RK3".
//!
//! On the linear test equation every explicit three-stage third-order method has the same
//! `R(z) = 1 + z + z²/2 + z³/6`: RK3 (Kutta's) and TVD-RK3 cannot be told apart there. They differ
//! on nonlinear problems. This module solves Burgers' equation `u_t + (u²/2)_x = 0` on the
//! periodic unit interval from a square wave (u = 1 on `[¼, ¾)`, −1 elsewhere: a shock and a
//! transonic rarefaction) with a high-resolution finite-volume semi-discretisation
//! `du/dt = L(u)`: MUSCL reconstruction with the monotonised-central (MC) slope limiter and the
//! exact Godunov flux. `L` is strongly nonlinear (the limiter and the upwind direction switch on
//! the data).
//!
//! TVD-RK3 is a convex combination of Forward Euler steps (SSP coefficient 1): whenever Forward
//! Euler steps keep the total variation `TV(u) = Σ |u_{i+1} − u_i|` from growing, so does
//! TVD-RK3 at the same Δt — no new maximum above 1, no new minimum below −1. Kutta's RK3 has a
//! negative coefficient (its third stage is `x_n − Δt k₁ + 2Δt k₂`, a backward-in-time Forward
//! Euler step on k₁): its SSP coefficient is 0, and at a step where Forward Euler is still TVD it
//! creates new extrema. [`run`] measures all three, step by step.
//!
//! # References
//! S. Gottlieb, C.-W. Shu, "Total variation diminishing Runge–Kutta schemes", Math. Comp. 67
//! (1998); C.-W. Shu, S. Osher, JCP 77 (1988); B. van Leer, JCP 32 (1979) (MUSCL, MC limiter).

use crate::error::StudyError;
use crate::integrate::{StepParams, Stepper, System};
use crate::scheme::Scheme;

/// Burgers' equation `u_t + (u²/2)_x = 0` on the periodic unit interval with `cells` cells:
/// `du_i/dt = −(F_{i+½} − F_{i−½})/Δx` with the Godunov flux `F` of the MUSCL face values
/// `u_i + ½ σ_i` (left) and `u_{i+1} − ½ σ_{i+1}` (right), `σ_i = mc(u_i − u_{i−1}, u_{i+1} − u_i)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LimitedBurgers {
    /// Number of cells (≥ 3).
    pub cells: usize,
}

/// The monotonised-central limiter: `0` when `a` and `b` differ in sign, else the one of
/// `2a`, `2b`, `(a + b)/2` smallest in magnitude.
pub fn mc_limiter(a: f64, b: f64) -> f64 {
    if a * b <= 0.0 {
        0.0
    } else {
        a.signum() * (2.0 * a.abs()).min(2.0 * b.abs()).min(0.5 * (a + b).abs())
    }
}

/// The exact (Godunov) flux of Burgers' equation between the states `l` and `r`.
pub fn godunov_flux(l: f64, r: f64) -> f64 {
    let f = |u: f64| 0.5 * u * u;
    if l <= r {
        // rarefaction: the minimum of f over [l, r]
        if l > 0.0 {
            f(l)
        } else if r < 0.0 {
            f(r)
        } else {
            0.0
        }
    } else {
        // shock: the maximum of f over [r, l]
        f(l).max(f(r))
    }
}

impl LimitedBurgers {
    /// The cell width `Δx = 1/cells`.
    pub fn dx(&self) -> f64 {
        1.0 / self.cells as f64
    }
}

impl System for LimitedBurgers {
    fn dim(&self) -> usize {
        self.cells
    }

    fn velocity(&self, _t: f64, u: &[f64], out: &mut [f64]) {
        let n = u.len();
        let at = |i: isize| u[i.rem_euclid(n as isize) as usize];
        let slope = |i: isize| mc_limiter(at(i) - at(i - 1), at(i + 1) - at(i));
        // F_{i+½} from the face values on either side
        let flux = |i: isize| godunov_flux(at(i) + 0.5 * slope(i), at(i + 1) - 0.5 * slope(i + 1));
        let scale = -1.0 / self.dx();
        let mut left = flux(-1);
        for (i, o) in out.iter_mut().enumerate() {
            let right = flux(i as isize);
            *o = scale * (right - left);
            left = right;
        }
    }
}

/// Total variation `Σ |u_{i+1} − u_i|` of a periodic grid function.
pub fn total_variation(u: &[f64]) -> f64 {
    let n = u.len();
    (0..n).map(|i| (u[(i + 1) % n] - u[i]).abs()).sum()
}

/// The square wave: 1 on cells whose centre lies in `[¼, ¾)`, −1 elsewhere (TV = 4).
pub fn step_profile(cells: usize) -> Vec<f64> {
    (0..cells)
        .map(|i| {
            let x = (i as f64 + 0.5) / cells as f64;
            if (0.25..0.75).contains(&x) { 1.0 } else { -1.0 }
        })
        .collect()
}

/// One experiment: the square wave stepped at a fixed CFL number `max|u| Δt/Δx = Δt/Δx`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepExperiment {
    /// The grid.
    pub system: LimitedBurgers,
    /// `Δt/Δx` (max |u| = 1).
    pub cfl: f64,
    /// Number of steps.
    pub steps: usize,
}

impl Default for StepExperiment {
    /// 100 cells, CFL 0.9 (Forward Euler is still TVD there), 100 steps (to t = 0.9).
    fn default() -> Self {
        StepExperiment {
            system: LimitedBurgers { cells: 100 },
            cfl: 0.9,
            steps: 100,
        }
    }
}

impl StepExperiment {
    /// The time step `cfl · Δx`.
    pub fn dt(&self) -> f64 {
        self.cfl * self.system.dx()
    }

    fn validate(&self) -> Result<(), StudyError> {
        let bad = |name, value: f64, expected| {
            Err(StudyError::BadParameter {
                name,
                value,
                expected,
            })
        };
        if !(3..=100_000).contains(&self.system.cells) {
            return bad("cells", self.system.cells as f64, "in 3..=100000");
        }
        if !(self.cfl > 0.0 && self.cfl <= 10.0) {
            return bad("cfl", self.cfl, "in (0, 10]");
        }
        if !(1..=1_000_000).contains(&self.steps) {
            return bad("steps", self.steps as f64, "in 1..=1000000");
        }
        Ok(())
    }
}

/// A run's measurements after every step (index 0 is the initial profile).
#[derive(Debug, Clone, PartialEq)]
pub struct TvdRun {
    /// The scheme's id.
    pub scheme: String,
    /// Total variation after each step.
    pub total_variation: Vec<f64>,
    /// Maximum of u after each step.
    pub max: Vec<f64>,
    /// Minimum of u after each step.
    pub min: Vec<f64>,
    /// The final profile.
    pub profile: Vec<f64>,
}

impl TvdRun {
    /// The largest one-step growth of the total variation, `max_n (TV_{n+1} − TV_n)` (≤ 0 up to
    /// round-off for a TVD run).
    pub fn max_tv_increase(&self) -> f64 {
        self.total_variation
            .windows(2)
            .map(|w| w[1] - w[0])
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// The largest value of u over the run.
    pub fn highest(&self) -> f64 {
        self.max.iter().fold(f64::NEG_INFINITY, |a, &b| a.max(b))
    }

    /// The smallest value of u over the run.
    pub fn lowest(&self) -> f64 {
        self.min.iter().fold(f64::INFINITY, |a, &b| a.min(b))
    }

    /// How far the run left the initial range [−1, 1]: `max(max u − 1, −1 − min u)` over all
    /// steps, clamped at 0 (0: no new extremum).
    pub fn overshoot(&self) -> f64 {
        (self.highest() - 1.0).max(-1.0 - self.lowest()).max(0.0)
    }

    /// The first step after which u left [−1, 1] by more than `tol`, if any.
    pub fn first_new_extremum(&self, tol: f64) -> Option<usize> {
        self.max
            .iter()
            .zip(&self.min)
            .position(|(&hi, &lo)| hi > 1.0 + tol || lo < -1.0 - tol)
    }
}

/// Step the experiment with `scheme` and measure TV, max and min after every step.
pub fn run(scheme: &Scheme, exp: &StepExperiment) -> Result<TvdRun, StudyError> {
    exp.validate()?;
    let mut stepper = Stepper::new(scheme, StepParams::default())?;
    let mut u = step_profile(exp.system.cells);
    let mut t = 0.0;
    let dt = exp.dt();
    let extent = |u: &[f64]| {
        u.iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
                (lo.min(x), hi.max(x))
            })
    };
    let (lo, hi) = extent(&u);
    let mut out = TvdRun {
        scheme: scheme.id().to_string(),
        total_variation: vec![total_variation(&u)],
        max: vec![hi],
        min: vec![lo],
        profile: Vec::new(),
    };
    for _ in 0..exp.steps {
        stepper.step(&exp.system, &mut t, &mut u, dt)?;
        let (lo, hi) = extent(&u);
        out.total_variation.push(total_variation(&u));
        out.max.push(hi);
        out.min.push(lo);
    }
    out.profile = u;
    Ok(out)
}

/// Below this a TV increase or an overshoot is round-off (the data are O(1), 100 cells).
pub const ROUND_OFF: f64 = 1e-12;

/// The schemes the experiment compares: Forward Euler (the building block), RK3, TVD-RK3.
pub fn compared_schemes() -> [Scheme; 3] {
    [
        crate::scheme::forward_euler(),
        crate::scheme::rk3(),
        crate::scheme::tvd_rk3(),
    ]
}

/// The book's table: Forward Euler, RK3 and TVD-RK3 on `exp` (TV growth, range, first new
/// extremum).
pub fn report(exp: &StepExperiment) -> Result<String, StudyError> {
    let mut text = format!(
        "Burgers, square wave u = ±1, MUSCL + MC limiter + Godunov flux: {} cells, \
         CFL {}, {} steps\n",
        exp.system.cells, exp.cfl, exp.steps
    );
    text.push_str(&format!(
        "{:<14} {:>7} {:>15} {:>13} {:>14} {:>10}\n",
        "scheme", "TV end", "max TV growth", "max u", "min u", "new ext."
    ));
    for scheme in compared_schemes() {
        let r = run(&scheme, exp)?;
        let first = r
            .first_new_extremum(ROUND_OFF)
            .map_or_else(|| "never".to_string(), |n| format!("step {n}"));
        let rise = r.max_tv_increase();
        let rise = if rise <= ROUND_OFF {
            "< 1e-12".to_string()
        } else {
            format!("{rise:.3e}")
        };
        text.push_str(&format!(
            "{:<14} {:>7.4} {:>15} {:>13.9} {:>14.9} {:>10}\n",
            r.scheme,
            r.total_variation.last().unwrap(),
            rise,
            r.highest(),
            r.lowest(),
            first
        ));
    }
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Equal to round-off (the crate denies exact float comparison).
    fn same(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-15 * b.abs().max(1.0)
    }

    #[test]
    fn mc_limiter_is_zero_at_extrema_and_central_on_smooth_data() {
        assert!(same(mc_limiter(1.0, -1.0), 0.0));
        assert!(same(mc_limiter(0.0, 5.0), 0.0));
        assert!(same(mc_limiter(1.0, 1.2), 1.1)); // central difference
        assert!(same(mc_limiter(0.1, 1.0), 0.2)); // twice the smaller slope
        assert!(same(mc_limiter(-1.0, -0.1), -0.2));
    }

    #[test]
    fn godunov_flux_is_upwind_and_sonic_aware() {
        assert!(same(godunov_flux(2.0, 3.0), 2.0)); // both right-moving: the left state
        assert!(same(godunov_flux(-3.0, -2.0), 2.0)); // both left-moving: the right state
        assert!(same(godunov_flux(-1.0, 1.0), 0.0)); // transonic rarefaction
        assert!(same(godunov_flux(1.0, -2.0), 2.0)); // shock: the larger flux
    }

    #[test]
    fn constant_state_is_a_steady_state() {
        let sys = LimitedBurgers { cells: 7 };
        let mut v = vec![1.0; 7];
        sys.velocity(0.0, &[0.3; 7], &mut v);
        assert!(v.iter().all(|&x| x.abs() < 1e-300));
    }

    #[test]
    fn smooth_data_gives_minus_u_ux() {
        // Consistency: for smooth positive data L(u) ≈ −u u_x.
        let n = 400;
        let sys = LimitedBurgers { cells: n };
        let tau = 2.0 * std::f64::consts::PI;
        let x = |i: usize| (i as f64 + 0.5) / n as f64;
        let u: Vec<f64> = (0..n).map(|i| 2.0 + (tau * x(i)).sin()).collect();
        let mut v = vec![0.0; n];
        sys.velocity(0.0, &u, &mut v);
        for (i, vi) in v.iter().enumerate() {
            let exact = -(2.0 + (tau * x(i)).sin()) * tau * (tau * x(i)).cos();
            assert!(
                (vi - exact).abs() < 0.02 * 3.0 * tau,
                "cell {i}: {vi} vs {exact}"
            );
        }
    }

    #[test]
    fn conservative_the_sum_of_u_is_kept() {
        let r = run(&crate::scheme::tvd_rk3(), &StepExperiment::default()).unwrap();
        let sum: f64 = r.profile.iter().sum();
        assert!(sum.abs() < 1e-10, "Σu = {sum}"); // the square wave has Σu = 0
    }

    #[test]
    fn bad_parameters_are_refused() {
        let e = StepExperiment {
            cfl: f64::NAN,
            ..Default::default()
        };
        assert!(run(&crate::scheme::rk3(), &e).is_err());
        let e = StepExperiment {
            system: LimitedBurgers { cells: 2 },
            ..Default::default()
        };
        assert!(run(&crate::scheme::rk3(), &e).is_err());
    }
}
