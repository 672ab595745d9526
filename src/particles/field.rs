//! Prescribed velocity fields `u(x, t)`: first-order motion `dx/dt = u(x, t)`, and the velocity
//! that linear drag pulls toward.
//!
//! * [`Wind`]: uniform `u = w`.
//! * [`Vortex`]: `u = Γ (â × d⊥) / (|d⊥|² + r_c²)` about an axis â through a centre, `d⊥` the part
//!   of `x − centre` perpendicular to â (divergence-free).
//! * [`CurlNoise`]: turbulence as the curl of a smooth random vector potential ψ (Bridson et al.
//!   2007). Since `∇·(∇×ψ) = 0`, the flow is divergence-free by construction: smoke neither
//!   piles up nor empties. ψ is a random-phase Fourier series (a smooth band-limited noise) whose
//!   derivatives are analytic, so the curl carries no finite-difference error.
//! * [`Plume`]: a rising column `u = (0, w e^{−r²/R²}, 0)`, r the horizontal distance from the
//!   plume axis (divergence-free, since it does not vary with height).
//!
//! Each field declares a bound `L ≥ ‖∂u/∂x‖` used for the stability-based Δt.
//!
//! # References
//! * R. Bridson, J. Houriham, M. Nordenstam, "Curl-noise for procedural fluid flow",
//!   SIGGRAPH 2007, §2 (velocity as the curl of a potential), §4 (rising plume).

use super::attributes::Attribute;
use super::emit::SceneRng;
use std::f64::consts::TAU;
use std::fmt::Debug;

/// A prescribed velocity field `u(x, t)` (m/s).
pub trait Field: Debug + Send + Sync {
    /// The effect's name in scene files.
    fn name(&self) -> &'static str;

    /// `u(x, t)` at one point.
    fn velocity_at(&self, x: [f64; 3], t: f64) -> [f64; 3];

    /// A bound on the spectral norm of `∂u/∂x` over all `x`, `t` (1/s), for the stable Δt.
    fn jacobian_bound(&self) -> f64;

    /// Add `u(xᵢ, tᵢ)` into `out` for a batch (`pos` and `out` interleaved xyz, one `t` per
    /// particle). Called once per batch, so the per-particle loop is statically dispatched.
    fn add_velocity(&self, t: &[f64], pos: &[f64], out: &mut [f64]) {
        for (i, &ti) in t.iter().enumerate() {
            let u = self.velocity_at([pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]], ti);
            out[3 * i] += u[0];
            out[3 * i + 1] += u[1];
            out[3 * i + 2] += u[2];
        }
    }

    /// The attributes the field reads (position).
    fn reads(&self) -> &'static [Attribute] {
        &[Attribute::Position]
    }
}

/// Uniform wind `u = velocity`.
#[derive(Debug, Clone, PartialEq)]
pub struct Wind {
    /// Wind velocity (m/s).
    pub velocity: [f64; 3],
}

impl Field for Wind {
    fn name(&self) -> &'static str {
        "wind"
    }
    fn velocity_at(&self, _x: [f64; 3], _t: f64) -> [f64; 3] {
        self.velocity
    }
    fn jacobian_bound(&self) -> f64 {
        0.0
    }
}

/// A vortex about `axis` through `center` with circulation-like `strength` and core radius.
#[derive(Debug, Clone, PartialEq)]
pub struct Vortex {
    /// A point on the axis (m).
    pub center: [f64; 3],
    /// Axis direction (unit; normalised by the scene loader).
    pub axis: [f64; 3],
    /// Γ (m²/s): tangential speed is `Γ r / (r² + r_c²)`.
    pub strength: f64,
    /// Core radius `r_c` (m) > 0.
    pub core: f64,
}

impl Field for Vortex {
    fn name(&self) -> &'static str {
        "vortex"
    }
    fn velocity_at(&self, x: [f64; 3], _t: f64) -> [f64; 3] {
        let a = self.axis;
        let d = [
            x[0] - self.center[0],
            x[1] - self.center[1],
            x[2] - self.center[2],
        ];
        let along = d[0] * a[0] + d[1] * a[1] + d[2] * a[2];
        let p = [
            d[0] - along * a[0],
            d[1] - along * a[1],
            d[2] - along * a[2],
        ];
        let r2 = p[0] * p[0] + p[1] * p[1] + p[2] * p[2];
        let s = self.strength / (r2 + self.core * self.core);
        let c = super::emit::cross(a, p);
        [s * c[0], s * c[1], s * c[2]]
    }
    fn jacobian_bound(&self) -> f64 {
        // |∂u/∂x| ≤ 2Γ/r_c² (attained near the core).
        2.0 * self.strength.abs() / (self.core * self.core)
    }
}

/// A rising plume: upward speed `rise · exp(−r²/R²)` around the vertical axis through `center`.
#[derive(Debug, Clone, PartialEq)]
pub struct Plume {
    /// A point on the plume axis (m); the axis is vertical (y).
    pub center: [f64; 3],
    /// Plume radius R (m) > 0.
    pub radius: f64,
    /// Upward speed on the axis (m/s).
    pub rise: f64,
}

impl Field for Plume {
    fn name(&self) -> &'static str {
        "plume"
    }
    fn velocity_at(&self, x: [f64; 3], _t: f64) -> [f64; 3] {
        let dx = x[0] - self.center[0];
        let dz = x[2] - self.center[2];
        let q = (dx * dx + dz * dz) / (self.radius * self.radius);
        [0.0, self.rise * (-q).exp(), 0.0]
    }
    fn jacobian_bound(&self) -> f64 {
        // max_r |d/dr e^{−r²/R²}| = √2 e^{−1/2} / R.
        self.rise.abs() * std::f64::consts::SQRT_2 * (-0.5f64).exp() / self.radius
    }
}

/// One Fourier mode `a sin(ω·x + φ + ν t)` of one potential component.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Mode {
    omega: [f64; 3],
    amplitude: f64,
    phase: f64,
    drift: f64,
}

/// Curl-noise turbulence: `u = ∇ × ψ`, ψ a smooth random vector potential (Bridson et al. 2007).
///
/// Each component `ψ_c = Σ_m a_m sin(ω_m·x + φ_m + ν_m t)` sums `modes` random-direction waves
/// per octave; octave o has wavelength `scale / 2^o` and amplitude halved. `speed` sets the
/// root-mean-square speed of the flow; `evolution` (1/s) how fast the pattern changes in time.
#[derive(Debug, Clone, PartialEq)]
pub struct CurlNoise {
    modes: [Vec<Mode>; 3],
    bound: f64,
}

impl CurlNoise {
    /// A field with `octaves` octaves of `modes` waves per potential component, the largest of
    /// wavelength `scale` (m), root-mean-square speed about `speed` (m/s), drawn from `seed`.
    pub fn new(
        scale: f64,
        speed: f64,
        octaves: u32,
        modes: u32,
        evolution: f64,
        seed: u64,
    ) -> Self {
        let mut rng = SceneRng::new(seed, 0xc0de);
        let mut raw: [Vec<Mode>; 3] = Default::default();
        // Each mode contributes a curl of magnitude a|ω| with a random direction; the mean square
        // of the sum is Σ a²|ω|² (2/3 on average per projected axis), normalised below.
        let mut power = 0.0;
        for comp in &mut raw {
            for o in 0..octaves {
                let k = TAU / scale * f64::from(1u32 << o);
                let a = 0.5f64.powi(o as i32) / k;
                for _ in 0..modes {
                    let d = rng.unit_vector();
                    comp.push(Mode {
                        omega: d.map(|c| c * k),
                        amplitude: a,
                        phase: rng.range(0.0, TAU),
                        drift: evolution * rng.range(0.5, 1.5),
                    });
                    power += 0.5 * a * a * k * k * (2.0 / 3.0);
                }
            }
        }
        let norm = if power > 0.0 {
            speed / power.sqrt()
        } else {
            0.0
        };
        let mut bound = 0.0;
        for comp in &mut raw {
            for m in comp.iter_mut() {
                m.amplitude *= norm;
                let k2 = m.omega.iter().map(|w| w * w).sum::<f64>();
                bound += m.amplitude.abs() * k2;
            }
        }
        CurlNoise { modes: raw, bound }
    }

    /// `∇ψ_c` at `(x, t)`.
    fn gradient(&self, c: usize, x: [f64; 3], t: f64) -> [f64; 3] {
        let mut g = [0.0; 3];
        for m in &self.modes[c] {
            let th =
                m.omega[0] * x[0] + m.omega[1] * x[1] + m.omega[2] * x[2] + m.phase + m.drift * t;
            let s = m.amplitude * th.cos();
            g[0] += s * m.omega[0];
            g[1] += s * m.omega[1];
            g[2] += s * m.omega[2];
        }
        g
    }

    /// The potential ψ at `(x, t)` (for tests: the curl of it is the velocity).
    pub fn potential(&self, x: [f64; 3], t: f64) -> [f64; 3] {
        std::array::from_fn(|c| {
            self.modes[c]
                .iter()
                .map(|m| {
                    let th = m.omega[0] * x[0]
                        + m.omega[1] * x[1]
                        + m.omega[2] * x[2]
                        + m.phase
                        + m.drift * t;
                    m.amplitude * th.sin()
                })
                .sum()
        })
    }
}

impl Field for CurlNoise {
    fn name(&self) -> &'static str {
        "curl-noise"
    }
    fn velocity_at(&self, x: [f64; 3], t: f64) -> [f64; 3] {
        let gx = self.gradient(0, x, t);
        let gy = self.gradient(1, x, t);
        let gz = self.gradient(2, x, t);
        [gz[1] - gy[2], gx[2] - gz[0], gy[0] - gx[1]]
    }
    fn jacobian_bound(&self) -> f64 {
        self.bound
    }
}

/// The central-difference divergence `Σ_k (u_k(x + h e_k) − u_k(x − h e_k)) / 2h`.
pub fn divergence(field: &dyn Field, x: [f64; 3], t: f64, h: f64) -> f64 {
    (0..3)
        .map(|k| {
            let mut p = x;
            let mut m = x;
            p[k] += h;
            m[k] -= h;
            (field.velocity_at(p, t)[k] - field.velocity_at(m, t)[k]) / (2.0 * h)
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn curl_noise_velocity_is_the_curl_of_its_potential() {
        // Independent check: finite-difference curl of ψ against the analytic curl.
        let f = CurlNoise::new(1.0, 1.0, 2, 4, 0.3, 5);
        let h = 1e-5;
        for i in 0..20 {
            let x = [0.1 * i as f64, 0.37 * i as f64 - 1.0, 0.05 * i as f64];
            let d = |k: usize, c: usize| {
                let mut p = x;
                let mut m = x;
                p[k] += h;
                m[k] -= h;
                (f.potential(p, 0.7)[c] - f.potential(m, 0.7)[c]) / (2.0 * h)
            };
            let curl = [d(1, 2) - d(2, 1), d(2, 0) - d(0, 2), d(0, 1) - d(1, 0)];
            let u = f.velocity_at(x, 0.7);
            for k in 0..3 {
                assert!((u[k] - curl[k]).abs() < 1e-6, "{u:?} vs {curl:?}");
            }
        }
    }

    #[test]
    fn vortex_speed_matches_formula() {
        let v = Vortex {
            center: [0.0; 3],
            axis: [0.0, 0.0, 1.0],
            strength: 2.0,
            core: 0.5,
        };
        let u = v.velocity_at([1.0, 0.0, 3.0], 0.0);
        // Γ r/(r² + r_c²) = 2/(1.25) along +y.
        assert!((u[1] - 1.6).abs() < 1e-14 && u[0].abs() < 1e-14 && u[2].abs() < 1e-14);
    }
}
