//! The stability limit along every direction, tabulated once per stability function: the
//! *polar table* behind the stepper's stability-based Δt ([`PolarTable`]).
//!
//! The table holds the ray limit ([`float_ray_stability_limit`]) along the grid directions
//! `θ_k = kπ/N` (`N =` [`POLAR_DIVISIONS`], `k = −N … N`; the real and imaginary axes are grid
//! directions), and for every *sector* `[θ_k, θ_{k+1}]` a proved *edge*: radii `r_a ≤ ρ(θ_k)`,
//! `r_b ≤ ρ(θ_{k+1})` such that `|R(z)| ≤ 1` on the whole region
//! `{re^{iφ} : φ ∈ [θ_k, θ_{k+1}], 0 ≤ r ≤ r(φ)}`, `r(φ)` linear in φ from `r_a` to `r_b`. So
//! `r(θ)` is a lower bound of the ray limit along *every* direction θ of the sector, not only
//! the two grid rays (the smaller of the two grid limits is not: where the region's boundary
//! comes closest to the origin between two grid rays, it is slightly above the limit there).
//!
//! **Why the edge is safe** (given the grid rays' limits): R is analytic on the region (no
//! pole of R lies in it — a pole in the sector caps both radii below its modulus), so by the
//! maximum principle `|R|` on the region is at most its maximum on the region's boundary: the
//! two grid-ray segments `[0, r_a e^{iθ_k}]`, `[0, r_b e^{iθ_{k+1}}]` (stable, since the radii
//! are at most the ray limits) and the edge. The edge is checked in floating point with
//! rigorous bounds: on a piece of it of half-angle α around `z_c = r(φ_c)e^{iφ_c}`, every point
//! lies within `δ = (|r'| + r(φ_c))α` of `z_c`, and every segment between them within
//! `|z| ≤ ρ = max(r_a, r_b)`, so `|P| ≤ |P(z_c)| + δ·Σ j|p_j|ρ^{j−1}` and
//! `|Q| ≥ |Q(z_c)| − δ·Σ j|q_j|ρ^{j−1}` (each widened by the rounding of the Horner sums); the
//! piece passes when the first bound is below the second, and is halved otherwise. The radii
//! tried are the two grid limits shrunk by `2⁻³⁰`, then by growing factors up to `2⁻¹⁰`; where
//! that does not pass (the boundary bends between the grid rays) the sector is split at its
//! middle direction, whose ray limit is root-found, each half proved the same way, down to
//! [`MAX_SPLITS`] splits (`π/2¹²`); there any shrink is tried, then a circular arc at the
//! smaller limit. So the proved edge is piecewise linear and follows the boundary to about
//! 2⁻¹⁰ of the grid limits. A sector between two
//! unbounded rays is unbounded when R is bounded at infinity with `|R(∞)| ≤ 1` (the same
//! argument on the Riemann sphere); a sector with a zero grid limit has radius 0. Where no
//! radius passes (a many-stage method, whose monomial coefficients make the bounds useless) the
//! sector falls back to the smaller grid limit and is marked uncertified ([`Sector::certified`]).
//!
//! **What is not certified**: the grid rays' limits are [`float_ray_stability_limit`]'s (about
//! 1e-10 relative from the exact limits on the catalogue, checked by tests), and the direction
//! of an eigenvalue is its `atan2` in doubles.
//!
//! Tables are shared process-wide ([`PolarTable::shared`]): every stepper of the same
//! stability function fills and reads the same table, so a study of many runs root-finds each
//! direction once. Every entry is a pure function of R and its index, so the order in which
//! threads fill a table changes no value.
//!
//! ```
//! # use stepwise::analysis::{Limit, StabilityFunction, ray_stability_limit};
//! # use stepwise::analysis::polar::PolarTable;
//! # use num_complex::Complex64;
//! let rk4 = StabilityFunction::from_tableau(stepwise::scheme::rk4().tableau());
//! let table = PolarTable::new(&rk4);
//! // the negative real axis is a grid direction: its exact limit 2.7853…
//! let Limit::Finite(real) = table.limit(std::f64::consts::PI) else { panic!() };
//! assert!((real - 2.785293563405282).abs() < 1e-10);
//! // between grid directions: a lower bound of the (exactly isolated) limit, within 1e-3
//! let theta = 2.0_f64;
//! let Limit::Finite(exact) = ray_stability_limit(&rk4, Complex64::from_polar(1.0, theta)) else { panic!() };
//! let Limit::Finite(bound) = table.limit(theta) else { panic!() };
//! assert!(bound <= exact && bound > exact * (1.0 - 1e-3));
//! ```

use super::{Limit, StabilityFunction, float_ray_stability_limit};
use num_complex::Complex64;
use std::sync::{Arc, Mutex, OnceLock, PoisonError};

/// Grid directions per π: the grid is `θ_k = kπ/N`, `k = −N … N` (0.7° apart).
pub const POLAR_DIVISIONS: i64 = 256;

/// The angle between neighbouring grid directions, `π / N`.
pub const POLAR_STEP: f64 = std::f64::consts::PI / POLAR_DIVISIONS as f64;

/// How many tables [`PolarTable::shared`] keeps (the oldest is dropped beyond).
pub const SHARED_TABLES: usize = 64;

/// How many times a sector's edge is split in two where a straight edge between its ends
/// would cost more than 2⁻¹⁰ (down to `π/2¹²`, the angular resolution of a finer grid).
pub const MAX_SPLITS: u32 = 4;

/// The largest number of arc pieces one arc check evaluates before giving up on that radius.
const ARC_BUDGET: u32 = 4096;

/// The shrink factors tried, in order, on the smaller grid limit of a sector (`ρ = c(1 − s)`).
const SHRINKS: [f64; 16] = [
    9.313225746154785e-10, // 2⁻³⁰
    9.5367431640625e-7,    // 2⁻²⁰
    6.103515625e-5,        // 2⁻¹⁴
    2.44140625e-4,         // 2⁻¹²
    4.8828125e-4,          // 2⁻¹¹
    9.765625e-4,           // 2⁻¹⁰
    3.90625e-3,            // 2⁻⁸
    1.5625e-2,             // 2⁻⁶
    0.0625,
    0.25,
    0.5,
    0.75,
    0.875,
    0.9375,
    0.984375,
    0.9990234375,
];

/// One straight piece of a sector's proved edge: the radius goes linearly from `r_from` at
/// angle `from` to `r_to` at angle `to`, and `|R| ≤ 1` on the whole region below it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Edge {
    /// The first angle.
    pub from: f64,
    /// The last angle.
    pub to: f64,
    /// The radius at `from`.
    pub r_from: f64,
    /// The radius at `to`.
    pub r_to: f64,
}

/// One sector's proved region (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Sector {
    /// The smallest radius of the region (per unit |λ|: a stable `|λ|Δt` for every direction of
    /// the sector).
    pub limit: Limit,
    /// The proved edge, piece by piece in increasing angle, covering the sector (empty: the
    /// radius is [`limit`](Self::limit) across the sector).
    pub edge: Vec<Edge>,
    /// Proved by the maximum principle (see the module docs); otherwise the smaller of the two
    /// grid limits, as accurate as they are but not a bound between them.
    pub certified: bool,
}

/// The ray limits of one stability function along the grid directions and the certified
/// radius of every sector between them, each computed on first use (thread-safe).
pub struct PolarTable {
    r: StabilityFunction,
    /// The poles of R (roots of Q), computed once.
    poles: Vec<Complex64>,
    /// `rays[k]`: the ray limit along `θ_k`, `k = 0 … N` (and `θ_{−k}`).
    rays: Vec<OnceLock<Limit>>,
    /// `sectors[k]`: the sector `[θ_k, θ_{k+1}]`, `k = 0 … N − 1` (and its mirror image).
    sectors: Vec<OnceLock<Sector>>,
}

impl std::fmt::Debug for PolarTable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PolarTable")
            .field("rays_computed", &self.rays_computed())
            .field("sectors_computed", &self.sectors_computed())
            .finish()
    }
}

/// The process-wide tables of [`PolarTable::shared`], keyed by the bits of what the ray limits
/// are computed from.
static SHARED: Mutex<Vec<(Vec<u64>, Arc<PolarTable>)>> = Mutex::new(Vec::new());

impl PolarTable {
    /// An empty table for `r` (nothing is computed until asked for).
    pub fn new(r: &StabilityFunction) -> Self {
        let poles = if r.denominator().degree().unwrap_or(0) > 0 {
            r.denominator().roots()
        } else {
            Vec::new()
        };
        let n = POLAR_DIVISIONS as usize;
        Self {
            r: r.clone(),
            poles,
            rays: (0..=n).map(|_| OnceLock::new()).collect(),
            sectors: (0..n).map(|_| OnceLock::new()).collect(),
        }
    }

    /// The table of `r` shared by the whole process (made on first use; the last
    /// [`SHARED_TABLES`] stability functions are kept).
    pub fn shared(r: &StabilityFunction) -> Arc<Self> {
        let key = r.float_identity();
        let mut all = SHARED.lock().unwrap_or_else(PoisonError::into_inner);
        if let Some((_, t)) = all.iter().find(|(k, _)| *k == key) {
            return t.clone();
        }
        let table = Arc::new(Self::new(r));
        if all.len() >= SHARED_TABLES {
            all.remove(0);
        }
        all.push((key, table.clone()));
        table
    }

    /// The stability function tabulated.
    pub fn stability_function(&self) -> &StabilityFunction {
        &self.r
    }

    /// The angle of grid direction `k` (`kπ/N`).
    pub fn angle(k: i64) -> f64 {
        k as f64 * POLAR_STEP
    }

    /// The unit vector of grid direction `k` (the axes exactly).
    fn direction(k: i64) -> Complex64 {
        const N: i64 = POLAR_DIVISIONS;
        const HALF: i64 = POLAR_DIVISIONS / 2;
        match k {
            0 => Complex64::new(1.0, 0.0),
            HALF => Complex64::new(0.0, 1.0),
            N => Complex64::new(-1.0, 0.0),
            k if k == -HALF => Complex64::new(0.0, -1.0),
            k if k == -N => Complex64::new(-1.0, 0.0),
            _ => {
                let a = Self::angle(k);
                Complex64::new(a.cos(), a.sin())
            }
        }
    }

    /// The ray limit along grid direction `k ∈ [−N, N]` ([`float_ray_stability_limit`]). R has
    /// real coefficients, so direction `−k` is the mirror image of `k` and shares its entry.
    pub fn ray(&self, k: i64) -> Limit {
        let k = k.clamp(-POLAR_DIVISIONS, POLAR_DIVISIONS).abs();
        *self.rays[k as usize]
            .get_or_init(|| float_ray_stability_limit(&self.r, Self::direction(k)))
    }

    /// The sector `[θ_k, θ_{k+1}]`, `k ∈ [−N, N − 1]` (see the module docs); a sector below the
    /// real axis is the mirror image of one above it, `[θ_{−k−1}, θ_{−k}]`, and is returned as
    /// that one (its angles positive).
    pub fn sector(&self, k: i64) -> &Sector {
        let k = k.clamp(-POLAR_DIVISIONS, POLAR_DIVISIONS - 1);
        let k = if k < 0 { -k - 1 } else { k };
        self.sectors[k as usize].get_or_init(|| self.compute_sector(k))
    }

    /// A lower bound of the stability limit along the direction of angle `theta` (radians, in
    /// `[−π, π]`; per unit |λ|): the grid ray's limit on a grid direction, the radius of the
    /// sector's proved edge at θ between grid directions. The same for `−θ` (conjugate
    /// directions have the same limit).
    pub fn limit(&self, theta: f64) -> Limit {
        let theta = theta.abs().min(std::f64::consts::PI);
        let u = theta / POLAR_STEP;
        if u <= u.floor() {
            return self.ray(u as i64);
        }
        let sector = self.sector((u.floor() as i64).min(POLAR_DIVISIONS - 1));
        match sector
            .edge
            .iter()
            .find(|e| theta <= e.to)
            .or(sector.edge.last())
        {
            // the edge's radius at θ, rounded down (the edge is proved, not only its ends)
            Some(e) => {
                let f = ((theta - e.from) / (e.to - e.from)).clamp(0.0, 1.0);
                let r = (e.r_from + (e.r_to - e.r_from) * f).min(e.r_from.max(e.r_to));
                Limit::Finite(r * (1.0 - 1e-12))
            }
            None => sector.limit,
        }
    }

    /// How many grid rays have been computed so far.
    pub fn rays_computed(&self) -> usize {
        self.rays.iter().filter(|c| c.get().is_some()).count()
    }

    /// How many sectors have been computed so far.
    pub fn sectors_computed(&self) -> usize {
        self.sectors.iter().filter(|c| c.get().is_some()).count()
    }

    fn compute_sector(&self, k: i64) -> Sector {
        let (la, lb) = (self.ray(k), self.ray(k + 1));
        let (a, b) = (Self::angle(k), Self::angle(k + 1));
        let fallback = Sector {
            limit: la.min(lb),
            edge: Vec::new(),
            certified: false,
        };
        // A pole in (or at the edge of) the sector caps the radius below its modulus.
        let slack = 1e-9;
        let mut cap = Limit::Unbounded;
        for p in &self.poles {
            let angle = p.im.atan2(p.re);
            if angle >= a - slack && angle <= b + slack {
                cap = cap.min(Limit::Finite(p.norm() * (1.0 - 1e-9)));
            }
        }
        let (ca, cb) = (la.min(cap), lb.min(cap));
        let proved = |edge: Vec<Edge>| Sector {
            limit: Limit::Finite(
                edge.iter()
                    .map(|e| e.r_from.min(e.r_to))
                    .fold(f64::INFINITY, f64::min),
            ),
            edge,
            certified: true,
        };
        match (ca, cb) {
            (Limit::Finite(x), _) | (_, Limit::Finite(x)) if x <= 0.0 => Sector {
                limit: Limit::Finite(0.0),
                edge: Vec::new(),
                certified: true,
            },
            (Limit::Unbounded, Limit::Unbounded) => {
                if self.r.at_infinity().is_some_and(|v| v <= 1.0 + 1e-12) {
                    Sector {
                        limit: Limit::Unbounded,
                        edge: Vec::new(),
                        certified: true,
                    }
                } else {
                    fallback
                }
            }
            (Limit::Finite(ra), Limit::Finite(rb)) => {
                let mut edge = Vec::new();
                if self.refine((a, ra), (b, rb), cap, 0, &mut edge) {
                    proved(edge)
                } else {
                    fallback
                }
            }
            (Limit::Finite(c), Limit::Unbounded) | (Limit::Unbounded, Limit::Finite(c)) => {
                let mut edge = Vec::new();
                if self.arc((a, b), c, &mut edge) {
                    proved(edge)
                } else {
                    fallback
                }
            }
        }
    }

    /// Prove a straight edge from `(a, ra)` to `(b, rb)` (radii at most the ray limits there),
    /// shrunk by at most 2⁻¹⁰; failing that, split at the middle direction (its ray limit
    /// root-found) down to [`MAX_SPLITS`] levels (`π/2¹²`), and at the last level any shrink
    /// or a circular arc. Pushes the proved pieces onto `edge`.
    fn refine(
        &self,
        (a, ra): (f64, f64),
        (b, rb): (f64, f64),
        cap: Limit,
        depth: u32,
        edge: &mut Vec<Edge>,
    ) -> bool {
        let last = depth >= MAX_SPLITS;
        for &s in SHRINKS.iter().filter(|&&s| last || s <= 1.0 / 1024.0) {
            let (ea, eb) = (ra * (1.0 - s), rb * (1.0 - s));
            if self.edge_within(ea, eb, a, b) {
                edge.push(Edge {
                    from: a,
                    to: b,
                    r_from: ea,
                    r_to: eb,
                });
                return true;
            }
        }
        if last {
            return self.arc((a, b), ra.min(rb), edge);
        }
        let mid = 0.5 * (a + b);
        let rm = float_ray_stability_limit(&self.r, Complex64::from_polar(1.0, mid)).min(cap);
        match rm {
            Limit::Finite(rm) if rm <= 0.0 => {
                // a direction with no stable step: radius 0 on this part of the sector
                edge.push(Edge {
                    from: a,
                    to: b,
                    r_from: 0.0,
                    r_to: 0.0,
                });
                true
            }
            Limit::Finite(rm) => {
                self.refine((a, ra), (mid, rm), cap, depth + 1, edge)
                    && self.refine((mid, rm), (b, rb), cap, depth + 1, edge)
            }
            Limit::Unbounded => {
                let rm = ra.max(rb);
                self.refine((a, ra), (mid, rm), cap, depth + 1, edge)
                    && self.refine((mid, rm), (b, rb), cap, depth + 1, edge)
            }
        }
    }

    /// Prove a circular arc over `[a, b]` at the largest shrunk radius `c(1 − s)` that passes.
    fn arc(&self, (a, b): (f64, f64), c: f64, edge: &mut Vec<Edge>) -> bool {
        match SHRINKS
            .iter()
            .map(|s| c * (1.0 - s))
            .find(|&rho| self.edge_within(rho, rho, a, b))
        {
            Some(rho) => {
                edge.push(Edge {
                    from: a,
                    to: b,
                    r_from: rho,
                    r_to: rho,
                });
                true
            }
            None => false,
        }
    }

    /// True when `|R(z)| ≤ 1` is proved on the edge `z(φ) = r(φ)e^{iφ}`, `φ ∈ [a, b]`, with
    /// `r` linear from `ra` at `a` to `rb` at `b` (see the module docs).
    fn edge_within(&self, ra: f64, rb: f64, a: f64, b: f64) -> bool {
        let (p, q) = (self.r.numerator(), self.r.denominator());
        // sizes on |z| ≤ max(ra, rb), which holds the whole edge and every segment between two
        // of its points (a hair beyond, for the rounding of the points)
        let outer = ra.max(rb) * (1.0 + 1e-12);
        let (pa, qa) = (p.abs().eval(outer), q.abs().eval(outer));
        let (dp, dq) = (
            p.derivative().abs().eval(outer),
            q.derivative().abs().eval(outer),
        );
        let gamma = |deg: Option<usize>| 4.0 * (deg.unwrap_or(0) as f64 + 2.0) * f64::EPSILON;
        let (ep, eq) = (gamma(p.degree()) * pa, gamma(q.degree()) * qa);
        if !(pa.is_finite() && qa.is_finite() && dp.is_finite() && dq.is_finite()) {
            return false;
        }
        let slope = (rb - ra).abs() / (b - a);
        let radius = |phi: f64| ra + (rb - ra) * ((phi - a) / (b - a));
        let mut pieces = vec![(a, b)];
        let mut budget = ARC_BUDGET;
        while let Some((lo, hi)) = pieces.pop() {
            if budget == 0 {
                return false;
            }
            budget -= 1;
            let c = 0.5 * (lo + hi);
            let rc = radius(c);
            let z = Complex64::from_polar(rc, c);
            let (pz, qz) = (p.eval_complex(z).norm(), q.eval_complex(z).norm());
            // every point of the piece within δ of z: |r(φ) − r_c| + r_c|φ − φ_c| (arc ≥
            // chord), plus z's own rounding
            let half = 0.5 * (hi - lo);
            let delta = ((slope + rc) * half + 8.0 * f64::EPSILON * outer) * (1.0 + 1e-12);
            let p_hi = (pz + ep + dp * delta) * (1.0 + 1e-12);
            let q_lo = (qz - eq - dq * delta) * (1.0 - 1e-12);
            if p_hi <= q_lo {
                continue;
            }
            if pz - ep > qz + eq || hi - lo < 1e-15 {
                return false;
            }
            pieces.push((lo, c));
            pieces.push((c, hi));
        }
        true
    }
}
