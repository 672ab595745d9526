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
use crate::simd::{F64x8, LANES, cos_fast};
use std::f64::consts::TAU;
use std::fmt::Debug;

/// A prescribed velocity field `u(x, t)` (m/s).
///
/// A field is evaluated a block of [`LANES`] particles at a time: the batch methods
/// ([`add_velocity`](Self::add_velocity), [`add_velocity_soa`](Self::add_velocity_soa)) gather
/// the particles into [`F64x8`] lanes and call [`velocity_lanes`](Self::velocity_lanes) inside
/// [`simd::dispatch`](crate::simd::dispatch), so a field that implements `velocity_lanes` with
/// `F64x8` arithmetic (and the vectorised `sin`/`cos`/`exp` of [`crate::simd`]) runs as wide
/// as the CPU allows. A simple field implements [`velocity_at`](Self::velocity_at) only: the
/// default `velocity_lanes` calls it lane by lane.
///
/// ```
/// use stepwise::particles::Field;
/// use stepwise::simd::F64x8;
/// /// A shear flow u = (sin y, 0, 0).
/// #[derive(Debug)]
/// struct Shear;
/// impl Field for Shear {
///     fn name(&self) -> &'static str { "shear" }
///     fn velocity_at(&self, x: [f64; 3], _t: f64) -> [f64; 3] {
///         [stepwise::simd::sin_cos(x[1]).0, 0.0, 0.0]
///     }
///     fn jacobian_bound(&self) -> f64 { 1.0 }
///     #[inline(always)]
///     fn velocity_lanes(&self, _t: F64x8, x: [F64x8; 3]) -> [F64x8; 3] {
///         [x[1].sin(), F64x8::ZERO, F64x8::ZERO]
///     }
/// }
/// let pos: Vec<f64> = (0..30).map(|i| 0.1 * i as f64).collect();
/// let mut out = vec![0.0; 30];
/// Shear.add_velocity(&[0.0; 10], &pos, &mut out);
/// for i in 0..10 {
///     assert_eq!(out[3 * i], Shear.velocity_at([pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]], 0.0)[0]);
/// }
/// ```
pub trait Field: Debug + Send + Sync {
    /// The effect's name in scene files.
    fn name(&self) -> &'static str;

    /// `u(x, t)` at one point.
    fn velocity_at(&self, x: [f64; 3], t: f64) -> [f64; 3];

    /// A bound on the spectral norm of `∂u/∂x` over all `x`, `t` (1/s), for the stable Δt.
    fn jacobian_bound(&self) -> f64;

    /// `u` at [`LANES`] points at once: lane `l` of `x[c]` is component `c` of point `l`, lane
    /// `l` of `t` its time; returns the components the same way. The default calls
    /// [`velocity_at`](Self::velocity_at) lane by lane (the same bits as point by point).
    /// Mark an implementation `#[inline(always)]` so it compiles for the instruction set
    /// [`simd::dispatch`](crate::simd::dispatch) selects.
    #[inline(always)]
    fn velocity_lanes(&self, t: F64x8, x: [F64x8; 3]) -> [F64x8; 3] {
        let mut u = [F64x8::ZERO; 3];
        for l in 0..LANES {
            let v = self.velocity_at([x[0].0[l], x[1].0[l], x[2].0[l]], t.0[l]);
            for c in 0..3 {
                u[c].0[l] = v[c];
            }
        }
        u
    }

    /// Add `u(xᵢ, tᵢ)` into `out` for a batch (`pos` and `out` interleaved xyz, one `t` per
    /// particle): [`velocity_lanes`](Self::velocity_lanes) a block at a time in the widest
    /// instruction set. Called once per batch, so the per-block calls are statically
    /// dispatched.
    fn add_velocity(&self, t: &[f64], pos: &[f64], out: &mut [f64]) {
        crate::simd::dispatch(
            #[inline(always)]
            || {
                for (b, tb) in t.chunks(LANES).enumerate() {
                    let first = b * LANES;
                    let live = tb.len();
                    let tl = F64x8::from_fn(|l| tb[l.min(live - 1)]);
                    let x = std::array::from_fn(|c| {
                        F64x8::from_fn(|l| pos[3 * (first + l.min(live - 1)) + c])
                    });
                    let u = self.velocity_lanes(tl, x);
                    for l in 0..live {
                        for c in 0..3 {
                            out[3 * (first + l) + c] += u[c].0[l];
                        }
                    }
                }
            },
        )
    }

    /// [`add_velocity`](Self::add_velocity) for coordinates stored as three arrays
    /// (structure of arrays): `out[c][i] += u_c(x[·][i], t[i])`.
    fn add_velocity_soa(&self, t: &[f64], x: [&[f64]; 3], out: [&mut [f64]; 3]) {
        let [ox, oy, oz] = out;
        crate::simd::dispatch(
            #[inline(always)]
            || {
                for (b, tb) in t.chunks(LANES).enumerate() {
                    let first = b * LANES;
                    let live = tb.len();
                    let tl = F64x8::from_fn(|l| tb[l.min(live - 1)]);
                    let xl = x.map(|xc| F64x8::from_fn(|l| xc[first + l.min(live - 1)]));
                    let u = self.velocity_lanes(tl, xl);
                    for l in 0..live {
                        ox[first + l] += u[0].0[l];
                        oy[first + l] += u[1].0[l];
                        oz[first + l] += u[2].0[l];
                    }
                }
            },
        )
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

/// One Fourier mode `a sin(ω·x + φ + ν t)` of potential component `comp`, with its curl
/// polarisation `b = a (ω × e_comp)`: the mode adds `b cos(ω·x + φ + ν t)` to the velocity.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Mode {
    omega: [f64; 3],
    b: [f64; 3],
    amplitude: f64,
    phase: f64,
    drift: f64,
    comp: usize,
}

/// Particles evaluated together by [`CurlNoise::add_velocity`]: one mode at a time over a block
/// of this many particles, so the inner loops run over short arrays the compiler vectorises.
const BLOCK: usize = 64;

/// Particles per inner group of [`CurlNoise::lanes`] (a multiple divides [`BLOCK`]).
const CURL_LANES: usize = 4;

/// Curl-noise turbulence: `u = ∇ × ψ`, ψ a smooth random vector potential (Bridson et al. 2007).
///
/// Each component `ψ_c = Σ_m a_m sin(ω_m·x + φ_m + ν_m t)` sums `modes` random-direction waves
/// per octave; octave o has wavelength `scale / 2^o` and amplitude halved. `speed` sets the
/// root-mean-square speed of the flow; `evolution` (1/s) how fast the pattern changes in time.
///
/// The curl is analytic: each wave adds `a_m cos(θ_m) (ω_m × e_c)`, a plane shear wave whose
/// polarisation is perpendicular to ω_m, so every term is divergence-free on its own. One cosine
/// per wave (`3 · octaves · modes` per evaluation), computed by a branch-free polynomial, is the
/// whole cost; batches are evaluated a block of particles at a time so the loops vectorise.
#[derive(Debug, Clone, PartialEq)]
pub struct CurlNoise {
    modes: Vec<Mode>,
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
        let mut raw: Vec<Mode> = Vec::new();
        // Each mode contributes a curl of magnitude a|ω| with a random direction; the mean square
        // of the sum is Σ a²|ω|² (2/3 on average per projected axis), normalised below.
        let mut power = 0.0;
        for comp in 0..3 {
            for o in 0..octaves {
                let k = TAU / scale * f64::from(1u32 << o);
                let a = 0.5f64.powi(o as i32) / k;
                for _ in 0..modes {
                    let d = rng.unit_vector();
                    raw.push(Mode {
                        omega: d.map(|c| c * k),
                        b: [0.0; 3],
                        amplitude: a,
                        phase: rng.range(0.0, TAU),
                        drift: evolution * rng.range(0.5, 1.5),
                        comp,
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
        // ‖∂u/∂x‖ ≤ Σ_m ‖b_m ω_mᵀ‖ = Σ_m |a_m| |ω_m × e_c| |ω_m| ≤ Σ_m |a_m| |ω_m|².
        let mut bound = 0.0;
        for m in &mut raw {
            m.amplitude *= norm;
            let mut e = [0.0; 3];
            e[m.comp] = 1.0;
            m.b = super::emit::cross(m.omega, e).map(|c| c * m.amplitude);
            let k2 = m.omega.iter().map(|w| w * w).sum::<f64>();
            bound += m.amplitude.abs() * k2;
        }
        CurlNoise { modes: raw, bound }
    }

    /// The potential ψ at `(x, t)` (for tests: the curl of it is the velocity).
    pub fn potential(&self, x: [f64; 3], t: f64) -> [f64; 3] {
        let mut psi = [0.0; 3];
        for m in &self.modes {
            let th =
                m.omega[0] * x[0] + m.omega[1] * x[1] + m.omega[2] * x[2] + m.phase + m.drift * t;
            psi[m.comp] += m.amplitude * th.sin();
        }
        psi
    }

    /// `u` for `N` particles (coordinate arrays), every mode summed in the same order in
    /// every lane, so a point gets the same bits alone or in a block. The lanes are the inner
    /// loop (one SIMD register for N = 4) and the modes the outer one, so the sums stay in
    /// registers and consecutive modes' independent cosines overlap in the pipeline.
    #[inline(always)]
    fn lanes<const N: usize>(&self, t: &[f64; N], x: &[[f64; N]; 3]) -> [[f64; N]; 3] {
        let mut u = [[0.0; N]; 3];
        for m in &self.modes {
            let [wx, wy, wz] = m.omega;
            let [bx, by, bz] = m.b;
            for i in 0..N {
                // ω·x + (φ + ν t), one rounding per term
                let th = wz.mul_add(
                    x[2][i],
                    wy.mul_add(x[1][i], wx.mul_add(x[0][i], m.drift.mul_add(t[i], m.phase))),
                );
                let c = cos_fast(th);
                u[0][i] = bx.mul_add(c, u[0][i]);
                u[1][i] = by.mul_add(c, u[1][i]);
                u[2][i] = bz.mul_add(c, u[2][i]);
            }
        }
        u
    }

    /// The batch loop of [`Field::add_velocity`], inlined into each instruction-set variant.
    #[inline(always)]
    fn add_velocity_blocks(&self, t: &[f64], pos: &[f64], out: &mut [f64]) {
        for (k, tb) in t.chunks(BLOCK).enumerate() {
            let first = k * BLOCK;
            let nb = tb.len();
            let mut tt = [0.0; BLOCK];
            let mut x = [[0.0; BLOCK]; 3];
            tt[..nb].copy_from_slice(tb);
            for (i, p) in pos[3 * first..3 * (first + nb)].chunks_exact(3).enumerate() {
                x[0][i] = p[0];
                x[1][i] = p[1];
                x[2][i] = p[2];
            }
            let mut u = [[0.0; BLOCK]; 3];
            for g in (0..BLOCK).step_by(CURL_LANES) {
                let tg: &[f64; CURL_LANES] = tt[g..g + CURL_LANES].try_into().expect("CURL_LANES");
                let xg = std::array::from_fn(|c| {
                    <[f64; CURL_LANES]>::try_from(&x[c][g..g + CURL_LANES]).expect("CURL_LANES")
                });
                let ug = self.lanes(tg, &xg);
                for c in 0..3 {
                    u[c][g..g + CURL_LANES].copy_from_slice(&ug[c]);
                }
            }
            for (i, o) in out[3 * first..3 * (first + nb)]
                .chunks_exact_mut(3)
                .enumerate()
            {
                o[0] += u[0][i];
                o[1] += u[1][i];
                o[2] += u[2][i];
            }
        }
    }
}

impl Field for CurlNoise {
    fn name(&self) -> &'static str {
        "curl-noise"
    }
    fn velocity_at(&self, x: [f64; 3], t: f64) -> [f64; 3] {
        let u = self.lanes(&[t], &[[x[0]], [x[1]], [x[2]]]);
        [u[0][0], u[1][0], u[2][0]]
    }
    fn jacobian_bound(&self) -> f64 {
        self.bound
    }
    #[inline(always)]
    fn velocity_lanes(&self, t: F64x8, x: [F64x8; 3]) -> [F64x8; 3] {
        self.lanes(&t.0, &x.map(|c| c.0)).map(F64x8)
    }
    fn add_velocity(&self, t: &[f64], pos: &[f64], out: &mut [f64]) {
        // the widest instruction set; no fused multiply-add is formed, so the bits equal the
        // baseline build's
        crate::simd::dispatch(
            #[inline(always)]
            || self.add_velocity_blocks(t, pos, out),
        );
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
    fn curl_noise_batch_equals_pointwise() {
        // A batch crossing block boundaries gets the same bits as one point at a time.
        let f = CurlNoise::new(0.7, 0.35, 2, 4, 1.0, 3);
        let n = 2 * BLOCK + 5;
        let pos: Vec<f64> = (0..3 * n).map(|i| (0.37 * i as f64).sin() * 2.0).collect();
        let t: Vec<f64> = (0..n).map(|i| 0.01 * i as f64).collect();
        let mut out = vec![0.5; 3 * n];
        f.add_velocity(&t, &pos, &mut out);
        for i in 0..n {
            let u = f.velocity_at([pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]], t[i]);
            for c in 0..3 {
                assert_eq!(out[3 * i + c].to_bits(), (0.5 + u[c]).to_bits());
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
