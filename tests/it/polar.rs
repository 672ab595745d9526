//! The polar table of stability limits behind the stepper's stability-based Δt
//! (`stepwise::analysis::polar`): between grid directions a lower bound of the exact limit,
//! where the smaller of the two neighbouring grid limits is not; shared by every stepper.

use num_complex::Complex64;
use stepwise::analysis::polar::{POLAR_DIVISIONS, POLAR_STEP, PolarTable};
use stepwise::analysis::{
    Limit, StabilityFunction, float_ray_stability_limit, ray_stability_limit,
};
use stepwise::integrate::{StepParams, Stepper};
use stepwise::scheme::{self, Scheme};
use stepwise::study::problems::Problem;

fn sf(s: &Scheme) -> StabilityFunction {
    StabilityFunction::from_tableau(s.tableau())
}

fn finite(l: Limit) -> f64 {
    l.finite()
        .unwrap_or_else(|| panic!("expected a finite limit, got {l:?}"))
}

/// Angles strictly between grid directions, spread over the upper half-plane (the table is
/// symmetric in use, R having real coefficients) with emphasis on the left half.
fn off_grid_angles(count: usize) -> Vec<f64> {
    (0..count)
        .map(|i| {
            // a golden-ratio sequence in (0.45π, π): never a grid direction
            let u = ((i as f64 + 1.0) * 0.618_033_988_749_895).fract();
            std::f64::consts::PI * (0.45 + 0.55 * u)
        })
        .filter(|t| (t / POLAR_STEP).fract() != 0.0)
        .collect()
}

#[test]
fn between_grid_directions_the_table_is_a_lower_bound_of_the_exact_limit() {
    // exact tableaux: the reference is the exactly isolated limit (a lower bound within 2⁻⁵²)
    for s in [
        scheme::forward_euler(),
        scheme::rk3(),
        scheme::rk4(),
        scheme::bogacki_shampine(),
        scheme::dormand_prince(),
        scheme::heun_euler(),
    ] {
        let r = sf(&s);
        let table = PolarTable::new(&r);
        for theta in off_grid_angles(6) {
            let d = Complex64::from_polar(1.0, theta);
            let exact = ray_stability_limit(&r, d);
            let got = table.limit(theta);
            let k = (theta / POLAR_STEP).floor() as i64;
            assert!(table.sector(k).certified, "{} at θ = {theta}", s.id());
            match (got, exact) {
                (Limit::Finite(g), Limit::Finite(e)) => assert!(
                    g <= e && g >= e * (1.0 - 1e-2),
                    "{} at θ = {theta}: table {g}, exact {e}",
                    s.id()
                ),
                (Limit::Finite(g), Limit::Unbounded) => assert!(g >= 0.0),
                (g, e) => panic!("{} at θ = {theta}: table {g:?}, exact {e:?}", s.id()),
            }
        }
    }
}

#[test]
fn implicit_and_float_tableaux_get_certified_sectors_too() {
    // Backward Euler and the SDIRK pair: unbounded in the left half-plane (A-stable, R bounded
    // at ∞), bounded by the pole side in the right; Tsitouras (a float tableau): lower bound of
    // a bisection on |R| along the ray.
    for s in [scheme::backward_euler(), scheme::tr_bdf2()] {
        let r = sf(&s);
        let table = PolarTable::new(&r);
        for theta in off_grid_angles(4) {
            let k = (theta / POLAR_STEP).floor() as i64;
            let sector = table.sector(k);
            assert!(sector.certified, "{} at θ = {theta}", s.id());
            if theta > std::f64::consts::FRAC_PI_2 + POLAR_STEP {
                assert_eq!(sector.limit, Limit::Unbounded, "{} at θ = {theta}", s.id());
            }
        }
    }
    let tsit = scheme::tsitouras5();
    let r = sf(&tsit);
    let table = PolarTable::new(&r);
    for theta in off_grid_angles(8) {
        let d = Complex64::from_polar(1.0, theta);
        let got = finite(table.limit(theta));
        // the first τ on a fine sampling where |R(dτ)| > 1, bisected: an independent reference
        let out = |t: f64| r.amplification(d * t).norm() > 1.0 + 1e-13;
        let mut hi = 1e-3;
        while !out(hi) {
            hi += 1e-3;
        }
        let mut lo = hi - 1e-3;
        for _ in 0..60 {
            let m = 0.5 * (lo + hi);
            if out(m) { hi = m } else { lo = m }
        }
        assert!(
            got <= hi && got >= lo * (1.0 - 1e-2) - 1e-9,
            "tsitouras5 at θ = {theta}: table {got}, bisection {lo}"
        );
    }
}

#[test]
fn the_smaller_neighbouring_grid_limit_overestimates_where_the_boundary_dips_between_them() {
    // Where the boundary of the stability region comes closest to the origin between two
    // grid rays (a strict local minimum of the ray limit), the smaller of the two grid
    // limits (the stepper's former rule) is above the exact limit there; the table is not.
    let mut found = Vec::new();
    for s in [
        scheme::rk4(),
        scheme::rk3(),
        scheme::dormand_prince(),
        scheme::bogacki_shampine(),
    ] {
        let r = sf(&s);
        let table = PolarTable::new(&r);
        let ray = |k: i64| finite(table.ray(k));
        // grid rays of the upper left quadrant where the limit has a strict local minimum
        let Some(k) = (POLAR_DIVISIONS / 2 + 2..POLAR_DIVISIONS - 1)
            .find(|&k| ray(k) < ray(k - 1) && ray(k) < ray(k + 1))
        else {
            continue;
        };
        // golden-section search for the minimum of the limit on [θ_{k−1}, θ_{k+1}]
        let at = |t: f64| finite(float_ray_stability_limit(&r, Complex64::from_polar(1.0, t)));
        let (mut a, mut b) = (PolarTable::angle(k - 1), PolarTable::angle(k + 1));
        let g = 0.618_033_988_749_895;
        for _ in 0..80 {
            let (c, d) = (b - g * (b - a), a + g * (b - a));
            if at(c) < at(d) { b = d } else { a = c }
        }
        let theta = 0.5 * (a + b);
        let bin = (theta / POLAR_STEP).floor() as i64;
        if (theta / POLAR_STEP).fract() == 0.0 {
            continue;
        }
        let exact = finite(ray_stability_limit(&r, Complex64::from_polar(1.0, theta)));
        let old = ray(bin).min(ray(bin + 1));
        let new = finite(table.limit(theta));
        assert!(
            new <= exact,
            "{}: table {new} above the exact {exact}",
            s.id()
        );
        assert!(
            new >= exact * (1.0 - 1e-2),
            "{}: table {new} vs {exact}",
            s.id()
        );
        assert!(
            old > exact,
            "{}: at the dip θ = {theta} the former rule {old} is not above the exact {exact}",
            s.id()
        );
        found.push(s.id().to_string());
    }
    assert!(!found.is_empty(), "no scheme with a dip between grid rays");
}

#[test]
fn steppers_of_one_scheme_share_one_table_and_root_find_each_direction_once() {
    // A scheme no other test steps with the stability-based Δt: bogacki-shampine's R on the
    // vortex, whose Jacobian turns with the particle.
    let s = scheme::bogacki_shampine();
    let r = sf(&s);
    let table = PolarTable::shared(&r);
    assert!(std::sync::Arc::ptr_eq(&table, &PolarTable::shared(&r)));
    let p = Problem::by_name("vortex").unwrap();
    let run = || {
        let mut st = Stepper::new(&s, StepParams::default()).unwrap();
        let mut x = p.initial_state();
        let mut dts = Vec::new();
        for k in 0..20 {
            let t = k as f64 * 0.3;
            let dt = st.stable_dt(&p, t, &x).unwrap();
            dts.push(format!("{dt:?}"));
            let mut tt = t;
            st.step(&p, &mut tt, &mut x, 0.3).unwrap();
        }
        dts
    };
    let first = run();
    let (rays, sectors) = (table.rays_computed(), table.sectors_computed());
    assert!(rays >= 2 && sectors >= 1, "{rays} rays, {sectors} sectors");
    // a second stepper asks for the same directions: nothing new is root-found
    let second = run();
    assert_eq!(first, second);
    assert_eq!(
        (table.rays_computed(), table.sectors_computed()),
        (rays, sectors)
    );
}

#[test]
fn the_proved_edges_cost_little_against_the_grid_limits() {
    // RK4, the upper left quadrant: every sector's proved region reaches at least
    // (1 − 2⁻¹⁰) of the smaller grid limit (most of them 1 − 2⁻¹⁴)
    let r = sf(&scheme::rk4());
    let table = PolarTable::new(&r);
    let (mut tight, mut all) = (0, 0);
    for k in POLAR_DIVISIONS / 2..POLAR_DIVISIONS {
        let s = table.sector(k);
        let m = finite(table.ray(k).min(table.ray(k + 1)));
        let got = finite(s.limit);
        assert!(s.certified && got <= m, "sector {k}: {s:?} vs {m}");
        assert!(got >= m * (1.0 - 1.0 / 1024.0), "sector {k}: {got} vs {m}");
        all += 1;
        if got >= m * (1.0 - 1.0 / 16384.0) {
            tight += 1;
        }
    }
    assert!(tight * 4 >= all * 3, "{tight} of {all} within 2⁻¹⁴");
}
