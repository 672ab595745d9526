//! Splitting (partitioned, symplectic) methods for second-order motion `dx/dt = v`,
//! `dv/dt = a(x, v, t)`, as data: two coefficient lists.
//!
//! A step of size `h` is a sequence of `k` pairs: a **drift** `x ← x + cᵢ h v` (positions move
//! with the current velocities), then a **kick** `v ← v + dᵢ h a(x, v, t)` (velocities change
//! with the acceleration at the current positions), for `i = 1, …, k` (Yoshida's notation,
//! Phys. Lett. A 150, 1990). A zero coefficient skips that half of the pair. Consistency is
//! `Σ cᵢ = Σ dᵢ = 1`. For a force that does not depend on `v`, each drift and each kick is the
//! exact flow of one half of the Hamiltonian `H = |v|²/2 + U(x)`, so every composition is
//! symplectic; each kick and each drift also keeps `x × v` when the force is central, so the
//! composition conserves angular momentum up to round-off.
//!
//! | id | method | c | d | order | kicks |
//! |---|---|---|---|---|---|
//! | `symplectic-euler` | kick then drift (semi-implicit Euler: v first, as games step) | 0, 1 | 1, 0 | 1 | 1 |
//! | `symplectic-euler-x` | drift then kick (x first) | 1 | 1 | 1 | 1 |
//! | `verlet` | velocity Verlet / Störmer–Verlet / leapfrog: kick ½, drift, kick ½ | 0, 1 | ½, ½ | 2 | 1 (first same as last) |
//! | `forest-ruth` | Forest–Ruth 4th order: drift-first composition of three Verlet steps | θ/2, (1−θ)/2, (1−θ)/2, θ/2 | θ, 1−2θ, θ, 0 | 4 | 3 |
//! | `yoshida4` | Yoshida's triple jump of velocity Verlet (kick first; Forest–Ruth's adjoint) | 0, θ, 1−2θ, θ | θ/2, (1−θ)/2, (1−θ)/2, θ/2 | 4 | 3 (first same as last) |
//!
//! with `θ = 1/(2 − 2^{1/3})` (Forest & Ruth, Physica D 43, 1990; Yoshida 1990). "Kicks" counts
//! the evaluations of `a` per step when the force does not depend on `v` (a last kick that
//! follows the last drift is reused as the next step's first kick).
//!
//! The aliases `velocity-verlet`, `stormer-verlet` and `leapfrog` name `verlet`.
//!
//! The linear analysis on the oscillator (amplification matrix, stability interval on `ωΔt`)
//! is [`crate::analysis::oscillator`]; the stepping is
//! [`crate::integrate::symplectic`].

use crate::error::SchemeError;

/// The most pairs a splitting scheme may have.
pub const MAX_PAIRS: usize = 64;

/// A splitting method as data: drift coefficients `c` and kick coefficients `d` (see the module
/// docs), plus metadata.
#[derive(Debug, Clone, PartialEq)]
pub struct SplittingScheme {
    id: String,
    name: String,
    description: String,
    citation: String,
    nominal_order: Option<u32>,
    drift: Vec<f64>,
    kick: Vec<f64>,
}

impl SplittingScheme {
    /// A scheme from its coefficient lists: `drift[i]` then `kick[i]` for each pair. Both lists
    /// have the same length `1..=MAX_PAIRS`, every entry is finite, and each list sums to 1
    /// (within 1e-12).
    pub fn new(
        id: impl Into<String>,
        name: impl Into<String>,
        description: impl Into<String>,
        drift: Vec<f64>,
        kick: Vec<f64>,
    ) -> Result<Self, SchemeError> {
        let id = id.into();
        let bad = |message: String| SchemeError::BadParameter {
            id: id.clone(),
            message,
        };
        if drift.len() != kick.len() {
            return Err(bad(format!(
                "{} drift coefficients but {} kick coefficients (one of each per pair)",
                drift.len(),
                kick.len()
            )));
        }
        if drift.is_empty() || drift.len() > MAX_PAIRS {
            return Err(bad(format!(
                "needs 1 to {MAX_PAIRS} pairs, got {}",
                drift.len()
            )));
        }
        for (what, list) in [("drift", &drift), ("kick", &kick)] {
            if let Some(v) = list.iter().find(|v| !v.is_finite()) {
                return Err(bad(format!("{what} coefficient {v} is not finite")));
            }
            let sum: f64 = list.iter().sum();
            if (sum - 1.0).abs() > 1e-12 {
                return Err(bad(format!(
                    "the {what} coefficients sum to {sum}, not 1 (inconsistent)"
                )));
            }
        }
        Ok(Self {
            id,
            name: name.into(),
            description: description.into(),
            citation: String::new(),
            nominal_order: None,
            drift,
            kick,
        })
    }

    super::scheme_metadata!();

    /// The drift coefficients `cᵢ`.
    pub fn drift(&self) -> &[f64] {
        &self.drift
    }

    /// The kick coefficients `dᵢ`.
    pub fn kick(&self) -> &[f64] {
        &self.kick
    }

    /// The pairs `(cᵢ, dᵢ)` in order.
    pub fn pairs(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.drift.iter().copied().zip(self.kick.iter().copied())
    }

    /// True when the last kick follows the last drift and the first kick comes before any
    /// drift: for a force that does not depend on `v`, the last kick's acceleration is the
    /// next step's first (first same as last).
    pub fn first_same_as_last(&self) -> bool {
        let last_kick = self.kick.iter().rposition(|&d| d != 0.0);
        let last_drift = self.drift.iter().rposition(|&c| c != 0.0);
        let first_kick = self.kick.iter().position(|&d| d != 0.0);
        let first_drift = self.drift.iter().position(|&c| c != 0.0);
        matches!((last_kick, last_drift, first_kick, first_drift),
            (Some(lk), Some(ld), Some(fk), Some(fd)) if lk >= ld && fk < fd)
    }

    /// Evaluations of the acceleration per step: one per nonzero kick, one fewer when the
    /// first is the same as the last ([`first_same_as_last`](Self::first_same_as_last)) and
    /// the force does not depend on `v`.
    pub fn kicks_per_step(&self, velocity_independent: bool) -> usize {
        let kicks = self.kick.iter().filter(|&&d| d != 0.0).count();
        if velocity_independent && self.first_same_as_last() {
            kicks - 1
        } else {
            kicks
        }
    }
}

/// Forest–Ruth's / Yoshida's `θ = 1/(2 − 2^{1/3})` ≈ 1.3512.
pub fn forest_ruth_theta() -> f64 {
    1.0 / (2.0 - 2f64.cbrt())
}

/// Symplectic Euler, velocity first: `v ← v + h a(x)`, then `x ← x + h v` (the
/// "semi-implicit Euler" of game engines).
pub fn symplectic_euler() -> SplittingScheme {
    SplittingScheme::new(
        "symplectic-euler",
        "Symplectic Euler (v first)",
        "kick then drift: v += Δt a(x), then x += Δt v with the new v",
        vec![0.0, 1.0],
        vec![1.0, 0.0],
    )
    .expect("valid")
    .with_citation("E. Hairer, C. Lubich, G. Wanner, Geometric Numerical Integration, 2006, §I.1.2")
    .with_nominal_order(1)
}

/// Symplectic Euler, position first: `x ← x + h v`, then `v ← v + h a(x)` with the new x.
pub fn symplectic_euler_x() -> SplittingScheme {
    SplittingScheme::new(
        "symplectic-euler-x",
        "Symplectic Euler (x first)",
        "drift then kick: x += Δt v, then v += Δt a(x) at the new x",
        vec![1.0],
        vec![1.0],
    )
    .expect("valid")
    .with_citation("E. Hairer, C. Lubich, G. Wanner, Geometric Numerical Integration, 2006, §I.1.2")
    .with_nominal_order(1)
}

/// Velocity Verlet (Störmer–Verlet, leapfrog): half kick, drift, half kick.
pub fn verlet() -> SplittingScheme {
    SplittingScheme::new(
        "verlet",
        "Velocity Verlet (leapfrog)",
        "half kick, drift, half kick: one force evaluation per step, second order, symplectic",
        vec![0.0, 1.0],
        vec![0.5, 0.5],
    )
    .expect("valid")
    .with_citation(
        "L. Verlet, Phys. Rev. 159, 1967; W. C. Swope et al., J. Chem. Phys. 76, 1982 (velocity form)",
    )
    .with_nominal_order(2)
}

/// Forest–Ruth's fourth-order method (drift first).
pub fn forest_ruth() -> SplittingScheme {
    let th = forest_ruth_theta();
    SplittingScheme::new(
        "forest-ruth",
        "Forest–Ruth (4th order)",
        "three Verlet steps of θΔt, (1 − 2θ)Δt, θΔt, θ = 1/(2 − 2^(1/3)); the middle one runs backwards",
        vec![th / 2.0, (1.0 - th) / 2.0, (1.0 - th) / 2.0, th / 2.0],
        vec![th, 1.0 - 2.0 * th, th, 0.0],
    )
    .expect("valid")
    .with_citation("E. Forest, R. D. Ruth, Physica D 43, 105–117, 1990")
    .with_nominal_order(4)
}

/// Yoshida's fourth-order triple jump of velocity Verlet (kick first).
pub fn yoshida4() -> SplittingScheme {
    let th = forest_ruth_theta();
    SplittingScheme::new(
        "yoshida4",
        "Yoshida triple jump (4th order)",
        "velocity Verlet steps of θΔt, (1 − 2θ)Δt, θΔt (Forest–Ruth's adjoint: kicks first)",
        vec![0.0, th, 1.0 - 2.0 * th, th],
        vec![th / 2.0, (1.0 - th) / 2.0, (1.0 - th) / 2.0, th / 2.0],
    )
    .expect("valid")
    .with_citation("H. Yoshida, Phys. Lett. A 150, 262–268, 1990")
    .with_nominal_order(4)
}

/// Every splitting scheme of the catalogue, in order of accuracy.
pub fn splitting_catalogue() -> Vec<SplittingScheme> {
    vec![
        symplectic_euler(),
        symplectic_euler_x(),
        verlet(),
        forest_ruth(),
        yoshida4(),
    ]
}

/// The splitting ids, comma separated.
pub fn splitting_ids() -> String {
    splitting_catalogue()
        .iter()
        .map(|s| s.id().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

/// The splitting scheme named `id` (or an alias: `velocity-verlet`, `stormer-verlet`,
/// `leapfrog`), `None` when there is none.
///
/// ```
/// # use stepwise::scheme::splitting_by_id;
/// assert_eq!(splitting_by_id("leapfrog").unwrap().id(), "verlet");
/// assert!(splitting_by_id("rk4").is_none());
/// ```
pub fn splitting_by_id(id: &str) -> Option<SplittingScheme> {
    let id = match id.trim() {
        "velocity-verlet" | "stormer-verlet" | "leapfrog" => "verlet",
        s => s,
    };
    splitting_catalogue().into_iter().find(|s| s.id() == id)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_coefficients_are_refused_with_the_reason() {
        let e = SplittingScheme::new("x", "x", "x", vec![0.5], vec![1.0]).unwrap_err();
        assert!(
            e.to_string().contains("drift coefficients sum to 0.5"),
            "{e}"
        );
        let e = SplittingScheme::new("x", "x", "x", vec![1.0], vec![0.5, 0.5]).unwrap_err();
        assert!(e.to_string().contains("one of each per pair"), "{e}");
        let e = SplittingScheme::new("x", "x", "x", vec![], vec![]).unwrap_err();
        assert!(e.to_string().contains("needs 1 to 64 pairs"), "{e}");
        let e = SplittingScheme::new("x", "x", "x", vec![f64::NAN], vec![1.0]).unwrap_err();
        assert!(e.to_string().contains("not finite"), "{e}");
    }

    #[test]
    fn first_same_as_last_only_where_the_last_kick_follows_the_last_drift() {
        let fsal: Vec<_> = splitting_catalogue()
            .iter()
            .map(|s| {
                (
                    s.id().to_string(),
                    s.first_same_as_last(),
                    s.kicks_per_step(true),
                )
            })
            .collect();
        let want = [
            ("symplectic-euler", false, 1),
            ("symplectic-euler-x", false, 1),
            ("verlet", true, 1),
            ("forest-ruth", false, 3),
            ("yoshida4", true, 3),
        ];
        for ((id, f, k), (wid, wf, wk)) in fsal.iter().zip(want) {
            assert_eq!((id.as_str(), *f, *k), (wid, wf, wk));
        }
        assert_eq!(verlet().kicks_per_step(false), 2);
    }
}
