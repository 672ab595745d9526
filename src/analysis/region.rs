//! Stability regions as data: the set `|R(z)| ≤ 1` inside a box of the z-plane, as polished
//! boundary polylines and as filled rings. No drawing happens here (see `crate::plot`).
//!
//! The method: sample `f(z) = ln|R(z)|` on a grid, run marching squares on `f` (saddles decided by
//! the value at the cell centre), and polish every crossing onto `|R(z)| = 1` by a bracketed
//! Illinois (regula falsi) iteration along its grid edge. Crossings lie exactly on the boundary,
//! at any resolution; the grid only decides how densely the curve is sampled and which pieces
//! connect. Segments are oriented with the stable side on their left, so they link into chains
//! (ending on the box edge) and closed loops, and the filled part of the box is assembled from them
//! and from pieces of the box edge.
//!
//! Everything is generic over the amplification function `Fn(Complex64) -> Complex64`, so a
//! *measured* amplification factor (from an integrator) plugs in as well as the exact `R = P/Q`.
//!
//! ```
//! use stepwise::analysis::StabilityFunction;
//! use stepwise::analysis::region::{Bounds, stability_region};
//! let fe = StabilityFunction::from_tableau(stepwise::scheme::forward_euler().tableau());
//! let region = stability_region(|z| fe.amplification(z), Bounds::new((-3.0, 1.0), (-2.0, 2.0)).unwrap(), 200);
//! for curve in &region.boundary {
//!     for z in &curve.points {
//!         assert!(((z + 1.0).norm() - 1.0).abs() < 1e-9); // |z + 1| = 1
//!     }
//! }
//! ```

use super::amplification::StabilityFunction;
use super::{Limit, imag_stability_limit, real_stability_limit};
use crate::error::Error;
use num_complex::Complex64;
use std::collections::{HashMap, HashSet};

/// The largest grid resolution accepted (cells along the longer side of the box).
pub const MAX_RESOLUTION: usize = 10_000;

/// The default resolution: cells along the longer side of the box.
pub const DEFAULT_RESOLUTION: usize = 240;

/// Check a user's grid resolution: 1..=[`MAX_RESOLUTION`].
pub fn check_resolution(n: usize) -> Result<usize, Error> {
    if n == 0 || n > MAX_RESOLUTION {
        Err(Error::Input(format!(
            "resolution must lie in 1..={MAX_RESOLUTION}, got {n}"
        )))
    } else {
        Ok(n)
    }
}

/// `ln|R|` is clamped to ±this so poles and zeros of R stay usable grid values.
const CLAMP: f64 = 50.0;

/// A node counts as stable when `ln|R| < −STABLE_MARGIN`: points where `|R| = 1` to round-off
/// (the trapezoidal rule on the imaginary axis) are then consistently on the unstable side, and
/// crossings are polished onto `ln|R| = −STABLE_MARGIN`, within 1e-12 of `|R| = 1`.
const STABLE_MARGIN: f64 = 1e-13;

/// A box `[re.0, re.1] × [im.0, im.1]` in the z-plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Real range (min, max).
    pub re: (f64, f64),
    /// Imaginary range (min, max).
    pub im: (f64, f64),
}

impl Bounds {
    /// A validated box: finite ranges with min < max.
    pub fn new(re: (f64, f64), im: (f64, f64)) -> Result<Self, Error> {
        for (name, (lo, hi)) in [("real", re), ("imaginary", im)] {
            if !(lo.is_finite() && hi.is_finite()) {
                return Err(Error::Input(format!(
                    "{name} range must be finite, got {lo},{hi}"
                )));
            }
            if lo >= hi {
                return Err(Error::Input(format!(
                    "{name} range {lo},{hi} is empty or inverted: need MIN < MAX"
                )));
            }
        }
        Ok(Self { re, im })
    }

    /// Parse a range typed as `MIN,MAX` (`-3,1`); `what` names it in errors. Emptiness and
    /// order are checked by [`Bounds::new`].
    pub fn parse_range(what: &str, s: &str) -> Result<(f64, f64), Error> {
        let (a, b) = s.split_once(',').ok_or_else(|| {
            Error::Input(format!("{what}: expected MIN,MAX (like -3,1), got `{s}`"))
        })?;
        let num = |t: &str| {
            t.trim().parse::<f64>().map_err(|_| {
                Error::Input(format!(
                    "{what}: cannot read `{}` as a number in `{s}`",
                    t.trim()
                ))
            })
        };
        Ok((num(a)?, num(b)?))
    }

    /// Width of the real range.
    pub fn width(&self) -> f64 {
        self.re.1 - self.re.0
    }

    /// Height of the imaginary range.
    pub fn height(&self) -> f64 {
        self.im.1 - self.im.0
    }

    /// The smallest box containing both.
    pub fn union(&self, other: &Bounds) -> Bounds {
        Bounds {
            re: (self.re.0.min(other.re.0), self.re.1.max(other.re.1)),
            im: (self.im.0.min(other.im.0), self.im.1.max(other.im.1)),
        }
    }

    /// The box scaled by `k > 0` about the origin.
    pub fn scaled(&self, k: f64) -> Bounds {
        Bounds {
            re: (self.re.0 * k, self.re.1 * k),
            im: (self.im.0 * k, self.im.1 * k),
        }
    }

    /// True when `z` lies in the box (edges included).
    pub fn contains(&self, z: Complex64) -> bool {
        (self.re.0..=self.re.1).contains(&z.re) && (self.im.0..=self.im.1).contains(&z.im)
    }
}

/// A piece of the boundary `|R(z)| = 1`: a closed loop, or an open chain ending on the box edge.
/// The stable side is on the left when walking the points in order.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    /// The polished points, in order (a closed loop does not repeat its first point).
    pub points: Vec<Complex64>,
    /// True for a closed loop.
    pub closed: bool,
}

/// The stable part of a box: its boundary curves and the filled rings.
#[derive(Debug, Clone, PartialEq)]
pub struct Region {
    /// The box the region was computed in.
    pub bounds: Bounds,
    /// The boundary `|R| = 1` inside the box, polished.
    pub boundary: Vec<Curve>,
    /// Closed rings whose interior (non-zero winding) is the stable part of the box: outer rings
    /// counter-clockwise, holes clockwise. Pieces of the box edge are included where the stable set
    /// reaches it.
    pub rings: Vec<Vec<Complex64>>,
}

impl Region {
    /// The boundary as `[[[re, im], …], …]` (one array of points per curve; closed loops repeat
    /// their first point at the end).
    pub fn boundary_points(&self) -> Vec<Vec<[f64; 2]>> {
        self.boundary
            .iter()
            .map(|c| {
                let mut v: Vec<[f64; 2]> = c.points.iter().map(|z| [z.re, z.im]).collect();
                if c.closed
                    && let Some(&first) = v.first()
                {
                    v.push(first);
                }
                v
            })
            .collect()
    }

    /// True when nothing in the box is stable.
    pub fn is_empty(&self) -> bool {
        self.rings.is_empty()
    }
}

fn level<F: Fn(Complex64) -> Complex64>(amp: &F, z: Complex64) -> f64 {
    let r = amp(z);
    let v = 0.5 * r.norm_sqr().ln() + STABLE_MARGIN;
    if v.is_nan() {
        CLAMP // 0/0 or a blown-up measurement: unstable
    } else {
        v.clamp(-CLAMP, CLAMP)
    }
}

/// The root of `level` on the segment from `a` (stable, `fa < 0`) to `b` (`fb ≥ 0`).
fn polish<F: Fn(Complex64) -> Complex64>(
    amp: &F,
    a: Complex64,
    b: Complex64,
    fa: f64,
    fb: f64,
) -> Complex64 {
    // Parameter t along [a, b]; Illinois variant of regula falsi, bisection as a fallback.
    let (mut t0, mut t1, mut f0, mut f1) = (0.0f64, 1.0f64, fa, fb);
    let mut side = 0i8;
    let len = (b - a).norm();
    let tol = 1e-15 * (1.0 + a.norm().max(b.norm())) / len.max(1e-300);
    for _ in 0..100 {
        if t1 - t0 <= tol {
            break;
        }
        let mut t = if f0.abs() < CLAMP && f1.abs() < CLAMP {
            (t0 * f1 - t1 * f0) / (f1 - f0)
        } else {
            0.5 * (t0 + t1)
        };
        if !(t > t0 && t < t1) {
            t = 0.5 * (t0 + t1);
        }
        let ft = level(amp, a + (b - a) * t);
        if ft < 0.0 {
            t0 = t;
            f0 = ft;
            if side == -1 {
                f1 *= 0.5;
            }
            side = -1;
        } else {
            if ft == 0.0 {
                t0 = t;
                t1 = t;
                break;
            }
            t1 = t;
            f1 = ft;
            if side == 1 {
                f0 *= 0.5;
            }
            side = 1;
        }
    }
    let t = if f0.abs() <= f1.abs() { t0 } else { t1 };
    a + (b - a) * t
}

/// The stable set `|R(z)| ≤ 1` of `amp` in `bounds`, on a grid of `resolution` cells along the
/// longer side (square cells; clamped to 2..=[`MAX_RESOLUTION`]).
pub fn stability_region<F: Fn(Complex64) -> Complex64>(
    amp: F,
    bounds: Bounds,
    resolution: usize,
) -> Region {
    let res = resolution.clamp(2, MAX_RESOLUTION) as f64;
    let (w, h) = (bounds.width(), bounds.height());
    let (nx, ny) = if w >= h {
        (res as usize, ((res * (h / w)).round() as usize).max(2))
    } else {
        (((res * (w / h)).round() as usize).max(2), res as usize)
    };
    let hx = w / nx as f64;
    let hy = h / ny as f64;
    let node = |i: usize, j: usize| {
        // The last node is the box corner exactly.
        let x = if i == nx {
            bounds.re.1
        } else {
            bounds.re.0 + i as f64 * hx
        };
        let y = if j == ny {
            bounds.im.1
        } else {
            bounds.im.0 + j as f64 * hy
        };
        Complex64::new(x, y)
    };
    // Edge ids: horizontal edge (i, j)–(i+1, j) is j·nx + i; vertical edge (i, j)–(i, j+1) is
    // H + j·(nx+1) + i. Only edges the boundary crosses are stored (maps keyed by edge id, never
    // iterated, so the output order is the scan order), and the grid values are kept two rows at a
    // time: memory grows with the boundary's length, not with the grid.
    let stride = nx + 1;
    let n_h = nx * (ny + 1);
    let mut point: HashMap<usize, Complex64> = HashMap::new();
    let mut next_of_start: HashMap<usize, usize> = HashMap::new();
    let mut starts: Vec<usize> = Vec::new();
    let row = |j: usize| -> Vec<f64> { (0..=nx).map(|i| level(&amp, node(i, j))).collect() };
    let mut lower = row(0);
    let corner_inside = lower[0] < 0.0;
    for j in 0..ny {
        let upper = row(j + 1);
        for i in 0..nx {
            // Corners counter-clockwise: (i,j), (i+1,j), (i+1,j+1), (i,j+1); edge k joins corner k
            // to corner k+1: bottom, right, top, left.
            let fc = [lower[i], lower[i + 1], upper[i + 1], upper[i]];
            let c = fc.map(|v| v < 0.0);
            if c.iter().all(|&v| v) || c.iter().all(|&v| !v) {
                continue;
            }
            let zc = [
                node(i, j),
                node(i + 1, j),
                node(i + 1, j + 1),
                node(i, j + 1),
            ];
            let edges = [
                j * nx + i,
                n_h + j * stride + i + 1,
                (j + 1) * nx + i,
                n_h + j * stride + i,
            ];
            let mut ensure = |k: usize| {
                let (a, b) = (k, (k + 1) % 4);
                point.entry(edges[k]).or_insert_with(|| {
                    if c[a] {
                        polish(&amp, zc[a], zc[b], fc[a], fc[b])
                    } else {
                        polish(&amp, zc[b], zc[a], fc[b], fc[a])
                    }
                });
            };
            let start_edges: Vec<usize> = (0..4).filter(|&k| c[k] && !c[(k + 1) % 4]).collect();
            let pairs: Vec<(usize, usize)> = if start_edges.len() == 1 {
                let e = (0..4)
                    .find(|&k| !c[k] && c[(k + 1) % 4])
                    .expect("one end edge");
                vec![(start_edges[0], e)]
            } else {
                // Saddle: the centre decides whether the stable corners connect.
                let centre = node(i, j) + Complex64::new(0.5 * hx, 0.5 * hy);
                let centre_in = level(&amp, centre) < 0.0;
                start_edges
                    .iter()
                    .map(|&s| (s, if centre_in { (s + 1) % 4 } else { (s + 3) % 4 }))
                    .collect()
            };
            for (s, e) in pairs {
                ensure(s);
                ensure(e);
                next_of_start.insert(edges[s], edges[e]);
                starts.push(edges[s]);
            }
        }
        lower = upper;
    }
    // Which edges some segment ends on: chains start where no segment ends.
    let is_end: HashSet<usize> = starts.iter().map(|s| next_of_start[s]).collect();
    let mut used: HashSet<usize> = HashSet::new();
    let mut boundary = Vec::new();
    let follow = |s0: usize, closed: bool, used: &mut HashSet<usize>| {
        let mut pts = Vec::new();
        let mut e = s0;
        loop {
            used.insert(e);
            push_distinct(&mut pts, point[&e]);
            let n = next_of_start[&e];
            if n == s0 || used.contains(&n) {
                break;
            }
            if !next_of_start.contains_key(&n) {
                // The chain leaves the box here.
                push_distinct(&mut pts, point[&n]);
                break;
            }
            e = n;
        }
        if closed && pts.len() > 1 && dist(pts[0], pts[pts.len() - 1]) == 0.0 {
            pts.pop();
        }
        Curve {
            points: pts,
            closed,
        }
    };
    for &s in &starts {
        if !used.contains(&s) && !is_end.contains(&s) {
            boundary.push(follow(s, false, &mut used));
        }
    }
    for &s in &starts {
        if !used.contains(&s) {
            let c = follow(s, true, &mut used);
            if c.points.len() >= 3 {
                boundary.push(c);
            }
        }
    }
    let rings = assemble_rings(&boundary, &bounds, corner_inside);
    Region {
        bounds,
        boundary,
        rings,
    }
}

fn dist(a: Complex64, b: Complex64) -> f64 {
    (a - b).norm()
}

fn push_distinct(pts: &mut Vec<Complex64>, p: Complex64) {
    if pts.last().is_none_or(|&q| dist(p, q) > 0.0) {
        pts.push(p);
    }
}

/// Position along the box edge, counter-clockwise from the lower-left corner.
fn perimeter_param(b: &Bounds, z: Complex64) -> f64 {
    let (w, h) = (b.width(), b.height());
    let d = [
        (z.im - b.im.0).abs(),
        (z.re - b.re.1).abs(),
        (z.im - b.im.1).abs(),
        (z.re - b.re.0).abs(),
    ];
    let side = (0..4)
        .min_by(|&a, &c| d[a].total_cmp(&d[c]))
        .expect("four sides");
    match side {
        0 => (z.re - b.re.0).clamp(0.0, w),
        1 => w + (z.im - b.im.0).clamp(0.0, h),
        2 => w + h + (b.re.1 - z.re).clamp(0.0, w),
        _ => 2.0 * w + h + (b.im.1 - z.im).clamp(0.0, h),
    }
}

fn corners(b: &Bounds) -> [(f64, Complex64); 4] {
    let (w, h) = (b.width(), b.height());
    [
        (0.0, Complex64::new(b.re.0, b.im.0)),
        (w, Complex64::new(b.re.1, b.im.0)),
        (w + h, Complex64::new(b.re.1, b.im.1)),
        (2.0 * w + h, Complex64::new(b.re.0, b.im.1)),
    ]
}

/// Rings of the stable set: closed loops as they are, open chains joined along the box edge
/// counter-clockwise (the stable side is on the left of each chain, so the box edge just after a
/// chain's exit is stable).
fn assemble_rings(curves: &[Curve], b: &Bounds, corner_inside: bool) -> Vec<Vec<Complex64>> {
    let mut rings: Vec<Vec<Complex64>> = curves
        .iter()
        .filter(|c| c.closed)
        .map(|c| c.points.clone())
        .collect();
    let open: Vec<&Curve> = curves
        .iter()
        .filter(|c| !c.closed && c.points.len() >= 2)
        .collect();
    if open.is_empty() {
        if corner_inside {
            rings.insert(0, corners(b).iter().map(|c| c.1).collect());
        }
        return rings;
    }
    let perim = 2.0 * (b.width() + b.height());
    let start_s: Vec<f64> = open
        .iter()
        .map(|c| perimeter_param(b, c.points[0]))
        .collect();
    let mut done = vec![false; open.len()];
    for first in 0..open.len() {
        if done[first] {
            continue;
        }
        let mut ring = Vec::new();
        let mut k = first;
        loop {
            done[k] = true;
            ring.extend_from_slice(&open[k].points);
            let end = *open[k].points.last().expect("non-empty");
            let s_end = perimeter_param(b, end);
            // The next chain start counter-clockwise from s_end.
            let ahead = |s: f64| {
                let d = s - s_end;
                if d < 0.0 { d + perim } else { d }
            };
            let next = (0..open.len())
                .min_by(|&a, &c| ahead(start_s[a]).total_cmp(&ahead(start_s[c])))
                .expect("at least one chain");
            let gap = ahead(start_s[next]);
            let mut cs: Vec<(f64, Complex64)> = corners(b)
                .iter()
                .map(|&(s, z)| (ahead(s), z))
                .filter(|&(d, _)| d > 0.0 && d < gap)
                .collect();
            cs.sort_by(|a, c| a.0.total_cmp(&c.0));
            ring.extend(cs.into_iter().map(|c| c.1));
            if done[next] {
                break;
            }
            k = next;
        }
        rings.push(ring);
    }
    rings
}

/// A "nice" number ≥ `x` for box edges: a multiple of 0.5 (or 0.1 below 1, 5 above 20).
fn round_up(x: f64) -> f64 {
    let step = if x <= 1.0 {
        0.1
    } else if x <= 20.0 {
        0.5
    } else {
        5.0
    };
    (x / step - 1e-9).ceil() * step
}

/// An a-priori radius containing the boundary `|R| = 1` when it is bounded: Fujiwara's root bound
/// for `P(z) − w`, |w| ≤ 1 (explicit methods), or ten times the largest root of P and Q.
fn search_radius(r: &StabilityFunction) -> f64 {
    let mut rad: f64 = 1.0;
    for p in [r.numerator(), r.denominator()] {
        for z in p.roots() {
            if z.norm().is_finite() {
                rad = rad.max(z.norm());
            }
        }
    }
    if r.is_polynomial() {
        let c = r.numerator().coeffs();
        let q = r.denominator().coeffs()[0];
        let n = c.len() - 1;
        let lead = (c[n] / q).abs();
        let fuji = (0..n)
            .map(|k| {
                let ck = (c[k] / q).abs() + if k == 0 { 1.0 } else { 0.0 };
                (ck / lead).powf(1.0 / (n - k) as f64)
            })
            .fold(0.0, f64::max);
        return (2.0 * fuji).max(1.0);
    }
    10.0 * rad
}

/// A box showing the scheme's whole stability region with a margin when it is bounded; for
/// unbounded regions (implicit methods) a box showing the whole instability region with its
/// stable surroundings (Backward Euler's disk `|z − 1| ≤ 1`), or `[−3, 3]²` around the imaginary
/// axis when the boundary itself is unbounded (the trapezoidal rule). The box always contains the
/// origin and the real and imaginary stability limits, and is symmetric about the real axis.
pub fn auto_bounds(r: &StabilityFunction) -> Bounds {
    let rad = search_radius(r);
    let coarse = Bounds {
        re: (-rad, rad),
        im: (-rad, rad),
    };
    let amp = |z| r.amplification(z);
    let first = stability_region(amp, coarse, 160);
    let edge = 2.0 * (2.0 * rad / 160.0);
    let touches = |z: &Complex64| z.re.abs() > rad - edge || z.im.abs() > rad - edge;
    let curve_points = |reg: &Region| -> Vec<Complex64> {
        reg.boundary
            .iter()
            .flat_map(|c| c.points.iter().copied())
            .collect()
    };
    let pts = curve_points(&first);
    if pts.is_empty() || pts.iter().any(touches) {
        return Bounds {
            re: (-3.0, 3.0),
            im: (-3.0, 3.0),
        };
    }
    let unbounded_stable = first.rings.iter().any(|ring| {
        ring.iter()
            .any(|z| z.re.abs() >= rad - 1e-9 || z.im.abs() >= rad - 1e-9)
    });
    let extents = |pts: &[Complex64]| {
        let mut lo = Complex64::new(0.0, 0.0);
        let mut hi = Complex64::new(0.0, 0.0);
        for z in pts {
            lo = Complex64::new(lo.re.min(z.re), lo.im.min(z.im));
            hi = Complex64::new(hi.re.max(z.re), hi.im.max(z.im));
        }
        (lo, hi)
    };
    // Refine the extents on a box just around the curve.
    let (lo, hi) = extents(&pts);
    let pad = 0.25 * (hi.re - lo.re).max(hi.im - lo.im) + edge;
    let near = Bounds {
        re: (lo.re - pad, hi.re + pad),
        im: (lo.im - pad, hi.im + pad),
    };
    let (mut lo, mut hi) = extents(&curve_points(&stability_region(amp, near, 200)));
    if let Limit::Finite(x) = real_stability_limit(r) {
        lo.re = lo.re.min(-x);
    }
    if let Limit::Finite(y) = imag_stability_limit(r) {
        hi.im = hi.im.max(y);
    }
    let im = hi.im.max(-lo.im);
    let span = (hi.re - lo.re).max(2.0 * im);
    // Stable surroundings of a bounded instability region get a wider margin.
    let margin = if unbounded_stable { 0.35 } else { 0.08 } * span;
    let re0 = -round_up(-(lo.re - margin).min(-margin));
    let re1 = round_up((hi.re + margin).max(margin));
    let im1 = round_up(im + margin);
    Bounds {
        re: (re0, re1),
        im: (-im1, im1),
    }
}

/// [`stability_region`] of an exact stability function in [`auto_bounds`], or in `bounds`.
pub fn exact_region(r: &StabilityFunction, bounds: Option<Bounds>, resolution: usize) -> Region {
    let b = bounds.unwrap_or_else(|| auto_bounds(r));
    stability_region(|z| r.amplification(z), b, resolution)
}

/// True when `z` lies in the box of `region` (a convenience for tests and tools).
pub fn in_box(region: &Region, z: Complex64) -> bool {
    region.bounds.contains(z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scheme;

    fn region_of(s: &crate::scheme::Scheme, res: usize) -> Region {
        exact_region(&StabilityFunction::from_tableau(s.tableau()), None, res)
    }

    #[test]
    fn forward_euler_circle_and_bounds() {
        let r = region_of(&scheme::forward_euler(), 200);
        assert_eq!(r.boundary.len(), 1);
        assert!(r.boundary[0].closed);
        for z in &r.boundary[0].points {
            assert!(((z + 1.0).norm() - 1.0).abs() < 1e-9, "{z}");
        }
        assert!(r.bounds.re.0 < -2.0 && r.bounds.re.1 > 0.0);
        assert!(r.bounds.im.0 < -1.0 && r.bounds.im.1 > 1.0);
        // The loop goes counter-clockwise around the stable disk (stable side on the left).
        let pts = &r.boundary[0].points;
        let area: f64 = (0..pts.len())
            .map(|k| {
                let (a, b) = (pts[k], pts[(k + 1) % pts.len()]);
                a.re * b.im - b.re * a.im
            })
            .sum::<f64>()
            / 2.0;
        assert!((area - std::f64::consts::PI).abs() < 0.01, "{area}");
    }

    #[test]
    fn backward_euler_is_box_with_a_hole() {
        let r = region_of(&scheme::backward_euler(), 200);
        assert_eq!(r.boundary.len(), 1);
        for z in &r.boundary[0].points {
            assert!(((z - 1.0).norm() - 1.0).abs() < 1e-9, "{z}");
        }
        assert!(r.bounds.re.1 > 2.0 && r.bounds.re.0 < 0.0);
        assert_eq!(r.rings.len(), 2);
        let signed = |pts: &[Complex64]| -> f64 {
            (0..pts.len())
                .map(|k| {
                    let (a, b) = (pts[k], pts[(k + 1) % pts.len()]);
                    a.re * b.im - b.re * a.im
                })
                .sum::<f64>()
                / 2.0
        };
        let total: f64 = r.rings.iter().map(|g| signed(g)).sum();
        let box_area = r.bounds.width() * r.bounds.height();
        assert!((total - (box_area - std::f64::consts::PI)).abs() < 0.01);
    }

    #[test]
    fn trapezoid_boundary_is_the_imaginary_axis() {
        let r = region_of(&scheme::trapezoid(), 120);
        assert_eq!(r.boundary.len(), 1);
        assert!(!r.boundary[0].closed);
        for z in &r.boundary[0].points {
            assert!(z.re.abs() < 1e-9, "{z}");
        }
        // The filled ring is the left half of the box.
        assert_eq!(r.rings.len(), 1);
        assert!(r.rings[0].iter().all(|z| z.re <= 1e-9));
    }

    #[test]
    fn rejects_bad_bounds() {
        assert!(Bounds::new((1.0, 1.0), (0.0, 1.0)).is_err());
        assert!(Bounds::new((0.0, 1.0), (2.0, -1.0)).is_err());
        assert!(Bounds::new((f64::NAN, 1.0), (0.0, 1.0)).is_err());
    }
}
