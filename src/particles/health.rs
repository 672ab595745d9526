//! Particle health: particles whose state is not finite are removed and counted, particles that
//! escape far beyond the view are counted, and a run whose particles escape is diagnosed as
//! diverging (an unstable scheme at the scene's Δt, like Forward Euler on stiff drag), so the
//! command can warn instead of drawing an empty picture in silence.

use super::{Attribute, Particles, Simulation};
use std::collections::BTreeSet;

/// A particle farther than this many view diagonals from the view's centre has escaped: no
/// effect in view moves that far within a shot, an unstable scheme's particles get there fast
/// (growing by `|R(λΔt)|` per step).
pub const ESCAPE_FACTOR: f64 = 1e3;

/// Remove every particle with a NaN or infinite value in any column (a `lifetime` of +∞ is
/// legitimate: "never dies by age"); returns how many were removed. Ids of the others are kept.
pub fn remove_non_finite(p: &mut Particles) -> usize {
    let n = p.len();
    let mut alive = vec![true; n];
    for a in p.attributes().iter() {
        let w = a.width();
        let col = p.column(a).expect("listed attribute");
        for (i, ok) in alive.iter_mut().enumerate() {
            let v = &col[i * w..(i + 1) * w];
            let finite = if a == Attribute::Lifetime {
                v.iter().all(|x| !x.is_nan() && *x != f64::NEG_INFINITY)
            } else {
                v.iter().all(|x| x.is_finite())
            };
            *ok &= finite;
        }
    }
    if alive.iter().all(|&a| a) {
        return 0;
    }
    p.retain(&alive)
}

/// The escape distance of a view `[x_min, x_max, y_min, y_max]`: [`ESCAPE_FACTOR`] diagonals.
pub fn escape_distance(view: [f64; 4]) -> f64 {
    ESCAPE_FACTOR * (view[1] - view[0]).hypot(view[3] - view[2])
}

/// What [`diagnose`] found in a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Diagnosis {
    /// Particles removed because their state was not finite.
    pub removed_non_finite: u64,
    /// Distinct particles that were ever farther than `escape_distance` from the view centre.
    pub escaped: usize,
    /// Distinct particles in the run's frames.
    pub seen: usize,
    /// The escape distance used (m).
    pub escape_distance: f64,
    /// The largest distance from the view centre in the last frame (m).
    pub farthest: f64,
    /// How much the farthest particle's distance grew over the last frame, if it was in both.
    pub growth_per_frame: Option<f64>,
}

impl Diagnosis {
    /// True when some particle escaped: the run is diverging.
    pub fn diverging(&self) -> bool {
        self.escaped > 0
    }

    /// The warnings to print (empty when the run is healthy).
    pub fn warnings(&self, scheme: &str, dt: f64) -> Vec<String> {
        let mut w = Vec::new();
        if self.removed_non_finite > 0 {
            w.push(format!(
                "{} particle(s) had a non-finite state (NaN or ∞) and were removed",
                self.removed_non_finite
            ));
        }
        if self.diverging() {
            let growth = self
                .growth_per_frame
                .map_or_else(String::new, |g| format!(", growing ×{g:.3} per frame"));
            w.push(format!(
                "the run is diverging: {} of {} particles escaped beyond {:.3e} m of the view (farthest {:.3e} m{growth}); {scheme} is unstable at Δt = {dt:.6} s for this scene: try an implicit scheme (--scheme backward-euler) or dt = \"stable\"",
                self.escaped, self.seen, self.escape_distance, self.farthest
            ));
        }
        w
    }
}

fn distance(p: &[f64], centre: [f64; 2]) -> f64 {
    ((p[0] - centre[0]).powi(2) + (p[1] - centre[1]).powi(2) + p[2].powi(2)).sqrt()
}

/// Diagnose a run from its frames: escaped particles (by id, over all frames), the farthest one
/// and its growth over the last frame, and the non-finite removals the simulation counted.
pub fn diagnose(sim: &Simulation, view: [f64; 4]) -> Diagnosis {
    let centre = [0.5 * (view[0] + view[1]), 0.5 * (view[2] + view[3])];
    let limit = escape_distance(view);
    let mut escaped = BTreeSet::new();
    let mut seen = BTreeSet::new();
    for f in &sim.frames {
        let pos = f.column(Attribute::Position).expect("always stored");
        for (id, p) in f.ids().iter().zip(pos.chunks_exact(3)) {
            seen.insert(*id);
            if distance(p, centre) > limit {
                escaped.insert(*id);
            }
        }
    }
    let (mut farthest, mut growth) = (0.0, None);
    if let Some(last) = sim.frames.last() {
        let pos = last.column(Attribute::Position).expect("always stored");
        let far = pos
            .chunks_exact(3)
            .enumerate()
            .map(|(i, p)| (i, distance(p, centre)))
            .max_by(|a, b| a.1.total_cmp(&b.1));
        if let Some((i, d)) = far {
            farthest = d;
            let id = last.ids()[i];
            if let Some(prev) = sim.frames.len().checked_sub(2).map(|k| &sim.frames[k]) {
                let ppos = prev.column(Attribute::Position).expect("always stored");
                if let Ok(j) = prev.ids().binary_search(&id) {
                    let before = distance(&ppos[3 * j..3 * j + 3], centre);
                    if before > 0.0 {
                        growth = Some(d / before);
                    }
                }
            }
        }
    }
    Diagnosis {
        removed_non_finite: sim.removed_non_finite,
        escaped: escaped.len(),
        seen: seen.len(),
        escape_distance: limit,
        farthest,
        growth_per_frame: growth,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::AttributeSet;

    fn cloud(rows: &[[f64; 4]]) -> Particles {
        let set = AttributeSet::new()
            .with(Attribute::Position)
            .with(Attribute::Temperature);
        let mut p = Particles::new(set);
        for r in rows {
            p.push(|a| match a {
                Attribute::Position => r[..3].to_vec(),
                _ => vec![r[3]],
            });
        }
        p
    }

    #[test]
    fn non_finite_particles_are_removed_and_counted_others_kept_in_order() {
        let mut p = cloud(&[
            [0.0, 0.0, 0.0, 1000.0],
            [f64::NAN, 0.0, 0.0, 1000.0],
            [1.0, 2.0, 3.0, 900.0],
            [0.0, f64::INFINITY, 0.0, 1000.0],
            [0.0, 0.0, 0.0, f64::NAN],
            [5.0, 5.0, 5.0, 800.0],
        ]);
        assert_eq!(remove_non_finite(&mut p), 3);
        assert_eq!(p.ids(), &[0, 2, 5]);
        assert_eq!(
            p.column(Attribute::Temperature).unwrap(),
            &[1000.0, 900.0, 800.0]
        );
        // Healthy particles: nothing removed.
        assert_eq!(remove_non_finite(&mut p), 0);
        assert_eq!(p.len(), 3);
    }

    #[test]
    fn an_infinite_lifetime_is_healthy() {
        let set = AttributeSet::new()
            .with(Attribute::Position)
            .with(Attribute::Lifetime)
            .with(Attribute::Age);
        let mut p = Particles::new(set);
        for life in [f64::INFINITY, f64::NAN, 2.0] {
            p.push(|a| match a {
                Attribute::Position => vec![0.0; 3],
                Attribute::Lifetime => vec![life],
                _ => vec![0.0],
            });
        }
        assert_eq!(remove_non_finite(&mut p), 1);
        assert_eq!(p.ids(), &[0, 2]);
    }

    #[test]
    fn escaping_particles_are_counted_by_id_with_their_growth() {
        let view = [-1.0, 1.0, -1.0, 1.0];
        let far = escape_distance(view);
        assert!((far - 1e3 * 8f64.sqrt()).abs() < 1e-9);
        // Particle 1 leaves, growing ×3 per frame; particle 0 stays near the view.
        let frames = vec![
            cloud(&[[0.1, 0.0, 0.0, 1.0], [0.0, far / 9.0, 0.0, 1.0]]),
            cloud(&[[0.1, 0.0, 0.0, 1.0], [0.0, far / 3.0, 0.0, 1.0]]),
            cloud(&[[0.1, 0.0, 0.0, 1.0], [0.0, far * 1.01, 0.0, 1.0]]),
        ];
        let sim = Simulation {
            frames,
            dump: None,
            removed_non_finite: 0,
        };
        let d = diagnose(&sim, view);
        assert!(d.diverging());
        assert_eq!((d.escaped, d.seen), (1, 2));
        assert!((d.growth_per_frame.unwrap() - 3.03).abs() < 1e-9);
        let w = d.warnings("forward-euler", 0.5);
        assert_eq!(w.len(), 1);
        assert!(
            w[0].contains("diverging") && w[0].contains("1 of 2"),
            "{w:?}"
        );
        // Just inside the escape distance: healthy, no warning.
        let sim = Simulation {
            frames: vec![cloud(&[[0.0, far * 0.99, 0.0, 1.0]])],
            dump: None,
            removed_non_finite: 0,
        };
        let d = diagnose(&sim, view);
        assert!(!d.diverging() && d.warnings("rk4", 0.1).is_empty());
    }
}
