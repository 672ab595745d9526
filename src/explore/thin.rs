//! Thinning a polyline (Douglas–Peucker): fewer points for the page, every kept point an
//! original (polished) one.

use num_complex::Complex64;

/// Distance from `p` to the segment `[a, b]`.
fn segment_distance(p: Complex64, a: Complex64, b: Complex64) -> f64 {
    let d = b - a;
    let len2 = d.norm_sqr();
    if len2 == 0.0 {
        return (p - a).norm();
    }
    let t = (((p - a) * d.conj()).re / len2).clamp(0.0, 1.0);
    (p - (a + d * t)).norm()
}

/// The points of `points` that Douglas–Peucker keeps at `tolerance`: the first and last always,
/// and every point farther than `tolerance` from the chord of the kept points around it. The
/// thinned polyline stays within `tolerance` of the original one.
///
/// ```
/// use num_complex::Complex64 as C;
/// let line: Vec<C> = (0..=10).map(|k| C::new(k as f64, 0.0)).collect();
/// assert_eq!(stepwise::explore::thin_polyline(&line, 1e-9), vec![C::new(0.0, 0.0), C::new(10.0, 0.0)]);
/// ```
pub fn thin_polyline(points: &[Complex64], tolerance: f64) -> Vec<Complex64> {
    if points.len() <= 2 {
        return points.to_vec();
    }
    let mut keep = vec![false; points.len()];
    keep[0] = true;
    keep[points.len() - 1] = true;
    let mut stack = vec![(0, points.len() - 1)];
    while let Some((i, j)) = stack.pop() {
        let (mut far, mut worst) = (i, 0.0);
        for k in i + 1..j {
            let d = segment_distance(points[k], points[i], points[j]);
            if d > worst {
                (far, worst) = (k, d);
            }
        }
        // A closed loop has its first and last point equal: the farthest point splits it.
        if worst > tolerance || (far > i && points[i] == points[j]) {
            keep[far] = true;
            stack.push((i, far));
            stack.push((far, j));
        }
    }
    points
        .iter()
        .zip(keep)
        .filter_map(|(&p, k)| k.then_some(p))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thinned_circle_stays_within_tolerance_and_keeps_originals() {
        let n = 2000;
        let circle: Vec<Complex64> = (0..=n)
            .map(|k| Complex64::from_polar(1.0, std::f64::consts::TAU * k as f64 / n as f64))
            .collect();
        let tol = 1e-4;
        let thin = thin_polyline(&circle, tol);
        assert!(thin.len() < n / 5, "{} points kept", thin.len());
        assert!(thin.len() > 20);
        for p in &thin {
            assert!(circle.contains(p));
        }
        // Every original point lies within tol of the thinned polyline.
        for p in &circle {
            let d = thin
                .windows(2)
                .map(|w| segment_distance(*p, w[0], w[1]))
                .fold(f64::INFINITY, f64::min);
            assert!(d <= tol * (1.0 + 1e-9), "{d}");
        }
        assert_eq!(thin.first(), circle.first());
        assert_eq!(thin.last(), circle.last());
    }

    #[test]
    fn a_corner_is_kept() {
        let pts = [
            Complex64::new(0.0, 0.0),
            Complex64::new(1.0, 0.0),
            Complex64::new(2.0, 0.0),
            Complex64::new(2.0, 1.0),
        ];
        assert_eq!(thin_polyline(&pts, 1e-6).len(), 3);
    }
}
