//! Birth and death: the seeded random source, emitters (Reeves 1983) and death rules.
//!
//! An emitter has its own emission clock of period `period` (Reeves' "frame"; the lecture's
//! campfire adds 2–3 sparks every 1/24 s). In each period it emits
//! `N = mean + U(−1, 1) · variance` particles (rounded stochastically so that the expected count
//! is exactly `mean`), at birth times drawn uniformly inside the period. Births and initial
//! attributes are drawn from the emitter's own random stream in birth order, so the particles a
//! scene makes do not depend on the output frame rate at all; the world then advances each particle
//! only from its exact birth time.
//!
//! # References
//! * W. T. Reeves, "Particle systems — a technique for modeling a class of fuzzy objects",
//!   SIGGRAPH 1983, §2.1 (mean ± variance per frame).
//! * M. E. O'Neill, "PCG: a family of simple fast space-efficient statistically good algorithms
//!   for random number generation", 2014 (the generator behind [`SceneRng`]).

use super::attributes::{Attribute, AttributeSet};
use rand_core::RngCore;
use rand_pcg::Pcg64;
use std::collections::VecDeque;

/// A portable, reproducible random source: PCG-XSL-RR 128/64 (`rand_pcg::Pcg64`), whose output
/// sequence is specified bit for bit and identical on every platform. Floats are made from the
/// top 53 bits of each word by our own code, so no library's distribution code can change them.
#[derive(Debug, Clone)]
pub struct SceneRng(Pcg64);

impl SceneRng {
    /// The stream `stream` of the scene seed `seed` (each emitter and noise field has its own).
    pub fn new(seed: u64, stream: u64) -> Self {
        let state = (u128::from(seed) << 64) | 0x853c_49e6_748f_ea9b;
        let mut rng = Pcg64::new(
            state,
            0xa02b_dbf7_bb3c_0a7a_c28f_a6a6_a9b0_1dc5 ^ u128::from(stream),
        );
        // Discard one word so nearby seeds decorrelate immediately.
        rng.next_u64();
        SceneRng(rng)
    }

    /// Uniform on `[0, 1)` with 53 random bits.
    pub fn uniform(&mut self) -> f64 {
        (self.0.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform on `[lo, hi)`.
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// Standard normal (Box–Muller, one value per call).
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform(); // (0, 1]
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// A uniformly distributed unit vector.
    pub fn unit_vector(&mut self) -> [f64; 3] {
        let z = self.range(-1.0, 1.0);
        let phi = self.range(0.0, std::f64::consts::TAU);
        let r = (1.0 - z * z).max(0.0).sqrt();
        [r * phi.cos(), r * phi.sin(), z]
    }
}

/// Where an emitter places newborn particles.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// Every particle at `center`.
    Point {
        /// The point (m).
        center: [f64; 3],
    },
    /// Uniform in the axis-aligned box `center ± half_size`.
    Box {
        /// Box centre (m).
        center: [f64; 3],
        /// Half extents (m), each ≥ 0.
        half_size: [f64; 3],
    },
    /// Uniform in the ball of `radius` around `center`.
    Sphere {
        /// Ball centre (m).
        center: [f64; 3],
        /// Radius (m) ≥ 0.
        radius: f64,
    },
    /// Uniform on the disk of `radius` around `center`, perpendicular to `normal`.
    Disk {
        /// Disk centre (m).
        center: [f64; 3],
        /// Radius (m) ≥ 0.
        radius: f64,
        /// Normal (need not be unit, must be non-zero).
        normal: [f64; 3],
    },
}

impl Shape {
    /// A random point of the shape.
    pub fn sample(&self, rng: &mut SceneRng) -> [f64; 3] {
        match *self {
            Shape::Point { center } => center,
            Shape::Box { center, half_size } => {
                std::array::from_fn(|k| center[k] + half_size[k] * rng.range(-1.0, 1.0))
            }
            Shape::Sphere { center, radius } => {
                let d = rng.unit_vector();
                let r = radius * rng.uniform().cbrt();
                std::array::from_fn(|k| center[k] + r * d[k])
            }
            Shape::Disk {
                center,
                radius,
                normal,
            } => {
                let (e1, e2) = basis(normal);
                let r = radius * rng.uniform().sqrt();
                let phi = rng.range(0.0, std::f64::consts::TAU);
                let (c, s) = (r * phi.cos(), r * phi.sin());
                std::array::from_fn(|k| center[k] + c * e1[k] + s * e2[k])
            }
        }
    }
}

/// Two unit vectors spanning the plane perpendicular to `n`.
fn basis(n: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    let n = n.map(|c| c / len);
    let a = if n[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let e1 = normalize(cross(n, a));
    let e2 = cross(n, e1);
    (e1, e2)
}

pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

pub(crate) fn normalize(a: [f64; 3]) -> [f64; 3] {
    let l = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    a.map(|c| c / l)
}

/// A scalar initial value: `mean + U(−1, 1) · spread` (Reeves' mean ± variance).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scalar {
    /// Mean.
    pub mean: f64,
    /// Half-width of the uniform spread, ≥ 0.
    pub spread: f64,
}

impl Scalar {
    /// A fixed value.
    pub fn fixed(v: f64) -> Self {
        Scalar {
            mean: v,
            spread: 0.0,
        }
    }

    fn sample(&self, rng: &mut SceneRng) -> f64 {
        if self.spread > 0.0 {
            self.mean + self.spread * rng.range(-1.0, 1.0)
        } else {
            self.mean
        }
    }
}

/// A vector initial value: `mean + U(−1, 1) · spread` per component.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vector {
    /// Mean (per component).
    pub mean: [f64; 3],
    /// Half-width of the uniform spread per component, each ≥ 0.
    pub spread: [f64; 3],
}

impl Vector {
    fn sample(&self, rng: &mut SceneRng) -> [f64; 3] {
        std::array::from_fn(|k| {
            if self.spread[k] > 0.0 {
                self.mean[k] + self.spread[k] * rng.range(-1.0, 1.0)
            } else {
                self.mean[k]
            }
        })
    }
}

/// One particle about to be born.
#[derive(Debug, Clone, PartialEq)]
pub struct Birth {
    /// Exact birth time (s).
    pub time: f64,
    /// Initial position.
    pub position: [f64; 3],
    /// Initial velocity (zero when the emitter sets none).
    pub velocity: [f64; 3],
    /// Initial temperature, if set.
    pub temperature: Option<f64>,
    /// Lifetime, if set.
    pub lifetime: Option<f64>,
    /// Radius, if set.
    pub radius: Option<f64>,
    /// Mass, if set.
    pub mass: Option<f64>,
}

impl Birth {
    /// The floats of attribute `a` for [`Particles::push`](super::Particles::push); age starts at 0.
    pub fn value(&self, a: Attribute, defaults: &Defaults) -> Vec<f64> {
        match a {
            Attribute::Position => self.position.to_vec(),
            Attribute::Velocity => self.velocity.to_vec(),
            Attribute::Age => vec![0.0],
            Attribute::Lifetime => vec![self.lifetime.unwrap_or(f64::INFINITY)],
            Attribute::Temperature => vec![self.temperature.unwrap_or(defaults.temperature)],
            Attribute::Radius => vec![self.radius.unwrap_or(defaults.radius)],
            Attribute::Mass => vec![self.mass.unwrap_or(1.0)],
        }
    }
}

/// Values of attributes an emitter does not set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Defaults {
    /// Temperature (K) of particles born without one (the cooling ambient).
    pub temperature: f64,
    /// Drawing radius (m).
    pub radius: f64,
}

/// An emitter: a rate per period with variation, a shape, and initial attribute distributions.
#[derive(Debug, Clone)]
pub struct Emitter {
    /// Emission period (s): Reeves' frame. Must be > 0.
    pub period: f64,
    /// Mean particles per period, ≥ 0.
    pub mean: f64,
    /// Variation of the count per period (uniform ±), ≥ 0.
    pub variance: f64,
    /// Emission starts at this time (s).
    pub start: f64,
    /// Emission stops at this time (s); infinite by default.
    pub stop: f64,
    /// Where particles are born.
    pub shape: Shape,
    /// Initial velocity distribution, if particles have velocity.
    pub velocity: Option<Vector>,
    /// Initial temperature distribution (K).
    pub temperature: Option<Scalar>,
    /// Lifetime distribution (s).
    pub lifetime: Option<Scalar>,
    /// Radius distribution (m).
    pub radius: Option<Scalar>,
    /// Mass distribution (kg).
    pub mass: Option<Scalar>,
    rng: SceneRng,
    next_period: u64,
    pending: VecDeque<Birth>,
}

impl Emitter {
    /// An emitter of `mean ± variance` particles per `period` at `shape`, drawing from stream
    /// `stream` of `seed`. Set the distributions through the public fields.
    pub fn new(
        period: f64,
        mean: f64,
        variance: f64,
        shape: Shape,
        seed: u64,
        stream: u64,
    ) -> Self {
        Emitter {
            period,
            mean,
            variance,
            start: 0.0,
            stop: f64::INFINITY,
            shape,
            velocity: None,
            temperature: None,
            lifetime: None,
            radius: None,
            mass: None,
            rng: SceneRng::new(seed, stream),
            next_period: 0,
            pending: VecDeque::new(),
        }
    }

    /// The attributes this emitter writes.
    pub fn writes(&self) -> AttributeSet {
        let mut s = AttributeSet::new().with(Attribute::Position);
        if self.velocity.is_some() {
            s.insert(Attribute::Velocity);
        }
        if self.temperature.is_some() {
            s.insert(Attribute::Temperature);
        }
        if self.lifetime.is_some() {
            s.insert(Attribute::Lifetime);
            s.insert(Attribute::Age);
        }
        if self.radius.is_some() {
            s.insert(Attribute::Radius);
        }
        if self.mass.is_some() {
            s.insert(Attribute::Mass);
        }
        s
    }

    /// Every birth with time in `(t0, t1]`, in birth order (`t0 < t1`; at `t0 = 0` a birth at 0 is
    /// included).
    pub fn births(&mut self, t0: f64, t1: f64, out: &mut Vec<Birth>) {
        loop {
            while let Some(b) = self.pending.front() {
                if b.time > t1 {
                    return;
                }
                let b = self.pending.pop_front().expect("front exists");
                if b.time > t0 || (t0 <= 0.0 && b.time >= t0) {
                    out.push(b);
                }
            }
            let p0 = self.start + self.next_period as f64 * self.period;
            if p0 > t1 || p0 >= self.stop {
                return;
            }
            self.fill_period(p0);
        }
    }

    fn fill_period(&mut self, p0: f64) {
        self.next_period += 1;
        let x = self.mean + self.variance * self.rng.range(-1.0, 1.0);
        let n = (x + self.rng.uniform()).floor().max(0.0) as usize;
        let mut times: Vec<f64> = (0..n)
            .map(|_| p0 + self.period * self.rng.uniform())
            .collect();
        times.sort_by(f64::total_cmp);
        for time in times {
            if time >= self.stop {
                continue;
            }
            let rng = &mut self.rng;
            let position = self.shape.sample(rng);
            let velocity = self.velocity.map_or([0.0; 3], |v| v.sample(rng));
            let temperature = self.temperature.map(|s| s.sample(rng));
            let lifetime = self.lifetime.map(|s| s.sample(rng));
            let radius = self.radius.map(|s| s.sample(rng));
            let mass = self.mass.map(|s| s.sample(rng));
            self.pending.push_back(Birth {
                time,
                position,
                velocity,
                temperature,
                lifetime,
                radius,
                mass,
            });
        }
    }
}

/// When a particle dies. Checked at the end of every frame.
#[derive(Debug, Clone, PartialEq)]
pub enum Death {
    /// Age over lifetime.
    Age,
    /// Temperature below `threshold` (K): "kill when too cold to glow visibly".
    Cold {
        /// Glow threshold (K).
        threshold: f64,
    },
    /// Position outside the axis-aligned box `[min, max]`.
    Region {
        /// Lower corner (m).
        min: [f64; 3],
        /// Upper corner (m).
        max: [f64; 3],
    },
}

impl Death {
    /// The attributes this rule reads.
    pub fn reads(&self) -> &'static [Attribute] {
        match self {
            Death::Age => &[Attribute::Age, Attribute::Lifetime],
            Death::Cold { .. } => &[Attribute::Temperature],
            Death::Region { .. } => &[Attribute::Position],
        }
    }

    /// Mark dead particles in `alive` (never revives one).
    pub fn apply(&self, p: &super::Particles, alive: &mut [bool]) {
        match self {
            Death::Age => {
                let (Some(age), Some(life)) =
                    (p.column(Attribute::Age), p.column(Attribute::Lifetime))
                else {
                    return;
                };
                for i in 0..alive.len() {
                    alive[i] &= age[i] <= life[i];
                }
            }
            Death::Cold { threshold } => {
                let Some(temp) = p.column(Attribute::Temperature) else {
                    return;
                };
                for i in 0..alive.len() {
                    alive[i] &= temp[i] >= *threshold;
                }
            }
            Death::Region { min, max } => {
                let pos = p.column(Attribute::Position).expect("always stored");
                for i in 0..alive.len() {
                    let q = &pos[3 * i..3 * i + 3];
                    alive[i] &= (0..3).all(|k| q[k] >= min[k] && q[k] <= max[k]);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_stay_within_mean_plus_minus_variance_and_average_to_mean() {
        let mut e = Emitter::new(
            1.0 / 24.0,
            2.5,
            0.5,
            Shape::Point { center: [0.0; 3] },
            7,
            0,
        );
        let mut total = 0;
        for f in 0..2400 {
            let mut out = Vec::new();
            e.births(f as f64 / 24.0, (f + 1) as f64 / 24.0, &mut out);
            assert!((2..=3).contains(&out.len()), "frame {f}: {}", out.len());
            total += out.len();
        }
        let mean = total as f64 / 2400.0;
        assert!((mean - 2.5).abs() < 0.05, "mean {mean}");
    }

    #[test]
    fn uniform_is_in_unit_interval_and_reproducible() {
        let mut a = SceneRng::new(3, 1);
        let mut b = SceneRng::new(3, 1);
        let mut c = SceneRng::new(3, 2);
        let xs: Vec<f64> = (0..100).map(|_| a.uniform()).collect();
        let ys: Vec<f64> = (0..100).map(|_| b.uniform()).collect();
        let zs: Vec<f64> = (0..100).map(|_| c.uniform()).collect();
        assert!(xs.iter().all(|&x| (0.0..1.0).contains(&x)));
        assert!(xs.iter().zip(&ys).all(|(x, y)| x.to_bits() == y.to_bits()));
        assert!(xs.iter().zip(&zs).any(|(x, z)| x.to_bits() != z.to_bits()));
    }

    #[test]
    fn disk_points_lie_on_the_disk() {
        let s = Shape::Disk {
            center: [1.0, 2.0, 3.0],
            radius: 0.5,
            normal: [0.0, 1.0, 0.0],
        };
        let mut rng = SceneRng::new(1, 0);
        for _ in 0..200 {
            let p = s.sample(&mut rng);
            assert!((p[1] - 2.0).abs() < 1e-12);
            let r = ((p[0] - 1.0).powi(2) + (p[2] - 3.0).powi(2)).sqrt();
            assert!(r <= 0.5 + 1e-12);
        }
    }
}
