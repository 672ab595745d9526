//! Collisions with a ground plane and spheres, with restitution and friction.
//!
//! A collision is detected on the segment from a particle's position before a substep to its
//! position after it, so a particle can never pass through a collider between two checks
//! (no tunnelling, whatever the Δt). On contact the particle is put back on the outside
//! (its penetration reflected and scaled by the restitution e), the normal velocity becomes
//! `−e v_n` and the tangential velocity is scaled by `1 − friction`.

/// A static collider.
#[derive(Debug, Clone, PartialEq)]
pub enum Collider {
    /// The half-space `y ≥ height` is free; the plane `y = height` is the ground.
    Ground {
        /// Ground height (m).
        height: f64,
        /// Restitution e ∈ [0, 1].
        restitution: f64,
        /// Friction ∈ [0, 1]: the fraction of tangential velocity lost per bounce.
        friction: f64,
    },
    /// A solid ball.
    Sphere {
        /// Centre (m).
        center: [f64; 3],
        /// Radius (m) > 0.
        radius: f64,
        /// Restitution e ∈ [0, 1].
        restitution: f64,
        /// Friction ∈ [0, 1].
        friction: f64,
    },
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

impl Collider {
    /// Resolve a collision of the particle that moved from `prev` to `pos` during a substep;
    /// `vel` is its velocity (absent for first-order motion). Returns true on contact.
    pub fn resolve(&self, prev: [f64; 3], pos: &mut [f64], vel: Option<&mut [f64]>) -> bool {
        match *self {
            Collider::Ground {
                height,
                restitution,
                friction,
            } => {
                if pos[1] >= height {
                    return false;
                }
                let n = [0.0, 1.0, 0.0];
                let depth = height - pos[1];
                pos[1] = height + restitution * depth;
                respond(n, vel, restitution, friction);
                true
            }
            Collider::Sphere {
                center,
                radius,
                restitution,
                friction,
            } => {
                let p1 = [pos[0], pos[1], pos[2]];
                let d = [p1[0] - prev[0], p1[1] - prev[1], p1[2] - prev[2]];
                let f = [
                    prev[0] - center[0],
                    prev[1] - center[1],
                    prev[2] - center[2],
                ];
                // |f + s d|² = r² for the first s in [0, 1].
                let a = dot(d, d);
                let b = 2.0 * dot(f, d);
                let c = dot(f, f) - radius * radius;
                let hit = if c <= 0.0 {
                    Some(0.0) // started inside (born inside): push out from where it is now
                } else if a > 0.0 {
                    let disc = b * b - 4.0 * a * c;
                    if disc < 0.0 {
                        None
                    } else {
                        let s = (-b - disc.sqrt()) / (2.0 * a);
                        (0.0..=1.0).contains(&s).then_some(s)
                    }
                } else {
                    None
                };
                let Some(s) = hit else {
                    return false;
                };
                let contact = if c <= 0.0 {
                    p1
                } else {
                    [prev[0] + s * d[0], prev[1] + s * d[1], prev[2] + s * d[2]]
                };
                let mut n = [
                    contact[0] - center[0],
                    contact[1] - center[1],
                    contact[2] - center[2],
                ];
                let ln = dot(n, n).sqrt();
                if ln == 0.0 {
                    n = [0.0, 1.0, 0.0];
                } else {
                    n = n.map(|x| x / ln);
                }
                // Depth the particle would have gone past the surface, reflected and damped.
                let depth = ((radius - dist(p1, center)).max(0.0)) * restitution;
                for k in 0..3 {
                    pos[k] = center[k] + n[k] * (radius + depth);
                }
                respond(n, vel, restitution, friction);
                true
            }
        }
    }
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

fn respond(n: [f64; 3], vel: Option<&mut [f64]>, restitution: f64, friction: f64) {
    let Some(v) = vel else {
        return;
    };
    let vn = v[0] * n[0] + v[1] * n[1] + v[2] * n[2];
    if vn >= 0.0 {
        // Already separating: only friction would apply on resting contact; leave it.
        return;
    }
    for k in 0..3 {
        let normal = vn * n[k];
        let tangential = v[k] - normal;
        v[k] = -restitution * normal + (1.0 - friction) * tangential;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ground_bounce_reflects_normal_velocity() {
        let g = Collider::Ground {
            height: 0.0,
            restitution: 0.5,
            friction: 0.25,
        };
        let mut pos = [1.0, -0.2, 0.0];
        let mut vel = [2.0, -4.0, 0.0];
        assert!(g.resolve([1.0, 0.1, 0.0], &mut pos, Some(&mut vel)));
        assert!((pos[1] - 0.1).abs() < 1e-15);
        assert!((vel[1] - 2.0).abs() < 1e-15 && (vel[0] - 1.5).abs() < 1e-15);
    }

    #[test]
    fn fast_particle_cannot_tunnel_through_a_sphere() {
        let s = Collider::Sphere {
            center: [0.0; 3],
            radius: 1.0,
            restitution: 0.0,
            friction: 0.0,
        };
        // From x = −5 to x = +5 in one substep: straight through the ball.
        let mut pos = [5.0, 0.0, 0.0];
        let mut vel = [100.0, 0.0, 0.0];
        assert!(s.resolve([-5.0, 0.0, 0.0], &mut pos, Some(&mut vel)));
        assert!(
            (pos[0] + 1.0).abs() < 1e-12,
            "stopped at the entry point: {pos:?}"
        );
        assert!(vel[0].abs() < 1e-12);
    }
}
