//! Forces for second-order motion `dx/dt = v`, `dv/dt = a(x, v, t)`, and cooling.
//!
//! * [`Gravity`]: `a = g`.
//! * [`Drag`]: `a = (k/m) (u(x, t) − v)`, linear drag toward the fields' velocity u. Its Jacobian
//!   has the eigenvalue `λ = −k/m`: for large k/m the motion is stiff, and Forward Euler needs
//!   `Δt < 2m/k`.
//! * [`Spring`]: `a = −(k/m)(x − anchor) − (c/m) v`, eigenvalues the roots of
//!   `λ² + (c/m)λ + k/m = 0` (imaginary `±i√(k/m)` without damping).
//! * [`Cooling`]: `dT/dt = −c (T − T_ambient)`, eigenvalue `−c`, integrated by the same scheme as
//!   the motion.
//!
//! Each force declares the attributes it reads and its eigenvalues, from which the stable Δt is
//! computed.

use super::attributes::Attribute;
use crate::simd::LANES;
use num_complex::Complex64;
use std::fmt::Debug;

/// What a force sees for a batch of particles (all slices interleaved xyz, `n` particles).
#[derive(Debug, Clone, Copy)]
pub struct ForceInput<'a> {
    /// Time of each particle (s).
    pub t: &'a [f64],
    /// Positions.
    pub position: &'a [f64],
    /// Velocities.
    pub velocity: &'a [f64],
    /// The fields' velocity `u(x, t)` at each particle (zeros when the scene has no field).
    pub flow: &'a [f64],
    /// Masses, when the scene stores them (otherwise every mass is 1 kg).
    pub mass: Option<&'a [f64]>,
}

/// [`ForceInput`] for coordinates stored as three arrays (structure of arrays): component `c`
/// of particle `i` is `position[c][i]` (and likewise for the velocity and the flow). Every
/// slice has one entry per particle.
#[derive(Debug, Clone, Copy)]
pub struct ForceInputSoa<'a> {
    /// Time of each particle (s).
    pub t: &'a [f64],
    /// Positions, one array per component.
    pub position: [&'a [f64]; 3],
    /// Velocities, one array per component.
    pub velocity: [&'a [f64]; 3],
    /// The fields' velocity `u(x, t)`, one array per component (zeros when no force needs it
    /// or the scene has no field).
    pub flow: [&'a [f64]; 3],
    /// Masses, when the scene stores them (otherwise every mass is 1 kg).
    pub mass: Option<&'a [f64]>,
}

/// A force per unit mass acting on every particle.
pub trait Force: Debug + Send + Sync {
    /// The effect's name in scene files.
    fn name(&self) -> &'static str;

    /// Add the acceleration of every particle into `out` (interleaved xyz).
    fn add_acceleration(&self, input: &ForceInput<'_>, out: &mut [f64]);

    /// [`add_acceleration`](Self::add_acceleration) for a batch stored as three arrays per
    /// vector (structure of arrays, the layout the fused particle stepping keeps a block of
    /// particles in): `out[c][i] += a_c(particle i)`. The default transposes groups of
    /// [`LANES`] particles into [`ForceInput`] and calls `add_acceleration`, so a force that
    /// implements only that gets the same bits either way; the built-in forces add lane loops
    /// that vectorise.
    fn add_acceleration_soa(&self, input: &ForceInputSoa<'_>, out: [&mut [f64]; 3]) {
        let n = input.t.len();
        let [ox, oy, oz] = out;
        let out = [ox, oy, oz];
        for first in (0..n).step_by(LANES) {
            let m = LANES.min(n - first);
            let mut pos = [0.0; 3 * LANES];
            let mut vel = [0.0; 3 * LANES];
            let mut flow = [0.0; 3 * LANES];
            let mut acc = [0.0; 3 * LANES];
            for i in 0..m {
                for c in 0..3 {
                    pos[3 * i + c] = input.position[c][first + i];
                    vel[3 * i + c] = input.velocity[c][first + i];
                    flow[3 * i + c] = input.flow[c][first + i];
                    acc[3 * i + c] = out[c][first + i];
                }
            }
            let group = ForceInput {
                t: &input.t[first..first + m],
                position: &pos[..3 * m],
                velocity: &vel[..3 * m],
                flow: &flow[..3 * m],
                mass: input.mass.map(|mass| &mass[first..first + m]),
            };
            self.add_acceleration(&group, &mut acc[..3 * m]);
            for i in 0..m {
                for c in 0..3 {
                    out[c][first + i] = acc[3 * i + c];
                }
            }
        }
    }

    /// The attributes the force reads (beyond position and velocity, which second-order motion
    /// always stores).
    fn reads(&self) -> &'static [Attribute] {
        &[]
    }

    /// True when the force needs the fields' velocity.
    fn needs_flow(&self) -> bool {
        false
    }

    /// True when the acceleration depends on the particle's velocity (drag, damping). The
    /// default says yes, which is always safe; a force of the positions and time alone says
    /// no, so that a splitting method reuses its last acceleration as the next first (velocity
    /// Verlet: one evaluation per step).
    fn reads_velocity(&self) -> bool {
        true
    }

    /// Eigenvalues of the force's Jacobian, for the lightest particle `min_mass`.
    fn eigenvalues(&self, min_mass: f64) -> Vec<Complex64>;

    /// The acceleration when it is one constant vector for every particle, at every time
    /// and state and for every mass (uniform gravity): `add_acceleration` then adds exactly
    /// this to every particle. The fused stepping of a scene whose only effects are such
    /// forces keeps each particle in registers and calls no effect at all. The default,
    /// `None`, is always safe.
    fn constant_acceleration(&self) -> Option<[f64; 3]> {
        None
    }
}

/// Uniform gravity.
#[derive(Debug, Clone, PartialEq)]
pub struct Gravity {
    /// Acceleration (m/s²), e.g. `[0, −9.81, 0]`.
    pub g: [f64; 3],
}

impl Force for Gravity {
    fn name(&self) -> &'static str {
        "gravity"
    }
    fn add_acceleration(&self, input: &ForceInput<'_>, out: &mut [f64]) {
        let _ = input;
        for a in out.chunks_exact_mut(3) {
            a[0] += self.g[0];
            a[1] += self.g[1];
            a[2] += self.g[2];
        }
    }
    fn add_acceleration_soa(&self, input: &ForceInputSoa<'_>, out: [&mut [f64]; 3]) {
        let n = input.t.len();
        for (o, g) in out.into_iter().zip(self.g) {
            for a in &mut o[..n] {
                *a += g;
            }
        }
    }
    fn reads_velocity(&self) -> bool {
        false
    }
    fn eigenvalues(&self, _min_mass: f64) -> Vec<Complex64> {
        Vec::new()
    }
    fn constant_acceleration(&self) -> Option<[f64; 3]> {
        Some(self.g)
    }
}

fn mass_of(mass: Option<&[f64]>, i: usize) -> f64 {
    mass.map_or(1.0, |m| m[i])
}

/// Linear drag toward the fields' velocity.
#[derive(Debug, Clone, PartialEq)]
pub struct Drag {
    /// Drag coefficient k (kg/s); the rate is k/m.
    pub k: f64,
}

impl Force for Drag {
    fn name(&self) -> &'static str {
        "drag"
    }
    fn add_acceleration(&self, input: &ForceInput<'_>, out: &mut [f64]) {
        for (i, a) in out.chunks_exact_mut(3).enumerate() {
            let r = self.k / mass_of(input.mass, i);
            for (c, ac) in a.iter_mut().enumerate() {
                *ac += r * (input.flow[3 * i + c] - input.velocity[3 * i + c]);
            }
        }
    }
    fn add_acceleration_soa(&self, input: &ForceInputSoa<'_>, out: [&mut [f64]; 3]) {
        let n = input.t.len();
        for (c, o) in out.into_iter().enumerate() {
            let (u, v) = (&input.flow[c][..n], &input.velocity[c][..n]);
            match input.mass {
                None => {
                    let r = self.k / 1.0;
                    for i in 0..n {
                        o[i] += r * (u[i] - v[i]);
                    }
                }
                Some(m) => {
                    for i in 0..n {
                        o[i] += self.k / m[i] * (u[i] - v[i]);
                    }
                }
            }
        }
    }
    fn reads(&self) -> &'static [Attribute] {
        &[Attribute::Velocity]
    }
    fn needs_flow(&self) -> bool {
        true
    }
    fn eigenvalues(&self, min_mass: f64) -> Vec<Complex64> {
        vec![Complex64::new(-self.k / min_mass, 0.0)]
    }
}

/// A damped spring pulling every particle toward `anchor`.
#[derive(Debug, Clone, PartialEq)]
pub struct Spring {
    /// Anchor point (m).
    pub anchor: [f64; 3],
    /// Stiffness k (N/m).
    pub stiffness: f64,
    /// Damping c (kg/s).
    pub damping: f64,
}

impl Force for Spring {
    fn name(&self) -> &'static str {
        "spring"
    }
    fn add_acceleration(&self, input: &ForceInput<'_>, out: &mut [f64]) {
        for (i, a) in out.chunks_exact_mut(3).enumerate() {
            let m = mass_of(input.mass, i);
            for (c, ac) in a.iter_mut().enumerate() {
                *ac += -(self.stiffness / m) * (input.position[3 * i + c] - self.anchor[c])
                    - (self.damping / m) * input.velocity[3 * i + c];
            }
        }
    }
    fn add_acceleration_soa(&self, input: &ForceInputSoa<'_>, out: [&mut [f64]; 3]) {
        let n = input.t.len();
        for (c, o) in out.into_iter().enumerate() {
            let (x, v, anchor) = (
                &input.position[c][..n],
                &input.velocity[c][..n],
                self.anchor[c],
            );
            for i in 0..n {
                let m = input.mass.map_or(1.0, |m| m[i]);
                o[i] += -(self.stiffness / m) * (x[i] - anchor) - (self.damping / m) * v[i];
            }
        }
    }
    fn reads_velocity(&self) -> bool {
        self.damping != 0.0
    }
    fn eigenvalues(&self, min_mass: f64) -> Vec<Complex64> {
        // λ² + βλ + ω² = 0.
        let beta = self.damping / min_mass;
        let w2 = self.stiffness / min_mass;
        let disc = Complex64::new(beta * beta - 4.0 * w2, 0.0).sqrt();
        vec![(-beta + disc) / 2.0, (-beta - disc) / 2.0]
    }
}

/// Newtonian cooling `dT/dt = −rate (T − ambient)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Cooling {
    /// Rate c (1/s) ≥ 0.
    pub rate: f64,
    /// Ambient temperature (K).
    pub ambient: f64,
}

impl Cooling {
    /// `dT/dt` at temperature `temp`.
    pub fn rate_of_change(&self, temp: f64) -> f64 {
        -self.rate * (temp - self.ambient)
    }

    /// The eigenvalue `−c`.
    pub fn eigenvalues(&self) -> Vec<Complex64> {
        vec![Complex64::new(-self.rate, 0.0)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn undamped_spring_eigenvalues_are_imaginary() {
        let s = Spring {
            anchor: [0.0; 3],
            stiffness: 4.0,
            damping: 0.0,
        };
        let ev = s.eigenvalues(1.0);
        assert!(
            ev.iter()
                .all(|l| l.re.abs() < 1e-15 && (l.im.abs() - 2.0).abs() < 1e-15)
        );
    }
}
