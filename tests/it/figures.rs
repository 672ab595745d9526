//! The lecture figures: staleness of the committed `figures/`, boundary data against analytic
//! values, monotonicity marks, SVG content, and bad input to `region` / `figures`.

use crate::common::{LIMIT_RTOL, assert_rel, run_cli, stderr, stdout};
use num_complex::Complex64;
use std::path::Path;
use stepwise::analysis::StabilityFunction;
use stepwise::analysis::region::{Bounds, Region, auto_bounds, exact_region, stability_region};
use stepwise::plot::region::MonotonicityData;
use stepwise::scheme::{Scheme, forward_euler, rk3, rk4};

fn region(s: &Scheme, bounds: Option<Bounds>, res: usize) -> Region {
    exact_region(&StabilityFunction::from_tableau(s.tableau()), bounds, res)
}

/// Newton on a real polynomial (coefficients in increasing powers) from `x`.
fn newton(c: &[f64], mut x: f64) -> f64 {
    for _ in 0..100 {
        let (mut p, mut d) = (0.0, 0.0);
        for &ck in c.iter().rev() {
            d = d * x + p;
            p = p * x + ck;
        }
        let step = p / d;
        x -= step;
        if step.abs() < 1e-16 * x.abs().max(1.0) {
            break;
        }
    }
    x
}

#[test]
fn committed_figures_are_fresh() {
    let committed = Path::new(env!("CARGO_MANIFEST_DIR")).join("figures");
    let tmp = tempfile::tempdir().unwrap();
    let written = stepwise::plot::write_all(tmp.path()).unwrap();
    assert_eq!(
        written.len(),
        stepwise::plot::figure_names().len() + stepwise::particles::render::HERO_SCENES.len()
    );
    for path in &written {
        let name = path.file_name().unwrap();
        let fresh = std::fs::read(path).unwrap();
        let old = std::fs::read(committed.join(name)).unwrap_or_else(|_| {
            panic!(
                "figures/{} is missing: run `cargo run --release --bin stability-plot`",
                name.to_string_lossy()
            )
        });
        assert!(
            fresh == old,
            "figures/{} is stale: run `cargo run --release --bin stability-plot`",
            name.to_string_lossy()
        );
        assert!(fresh.len() < 150_000, "{name:?} is {} bytes", fresh.len());
    }
    // No temporary files are left behind.
    let left: Vec<_> = std::fs::read_dir(tmp.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

#[test]
fn figure_names_follow_the_book() {
    let names = stepwise::plot::figure_names();
    for id in stepwise::scheme::SchemeId::ALL {
        assert!(names.contains(&format!("stability-{}.svg", id.as_str())));
        assert!(names.contains(&format!("monotonicity-{}.svg", id.as_str())));
    }
    for n in [
        "stability-modified-euler.svg",
        "stability-explicit-rk.svg",
        "stability-modified-euler-family.svg",
        "stability-per-evaluation.svg",
        "monotonicity-real-axis.svg",
        "blowup.svg",
        "oscillation.svg",
        "stiff-drag.svg",
        "convergence.svg",
        "work-precision.svg",
        "tvd-burgers.svg",
        "zero-stability.svg",
        "energy.svg",
        "wright.svg",
        "adaptive.svg",
    ] {
        assert!(names.iter().any(|x| x == n), "{n}");
    }
    assert_eq!(names.len(), 2 * stepwise::scheme::SchemeId::ALL.len() + 14);
}

/// The stiff-drag figure places the shipped scene's z = λΔt = −(k/m)/24 (k/m = 100 in
/// scenes/stiff-drag.toml) and Forward Euler's amplification there, |1 + z| = 76/24.
#[test]
fn stiff_drag_figure_marks_the_scene_point() {
    let svg = stepwise::plot::render_figure("stiff-drag.svg").unwrap();
    let z = -100.0 / 24.0;
    assert!(svg.contains(&format!("z = {z:.2}")), "marks z = {z:.2}");
    assert!(svg.contains(&format!("|R_FE| = {:.2}", (1.0f64 + z).abs())));
}

#[test]
fn forward_euler_boundary_is_the_unit_circle_about_minus_one() {
    for res in [40, 240, 1000] {
        let r = region(&forward_euler(), None, res);
        assert_eq!(r.boundary.len(), 1);
        assert!(r.boundary[0].closed, "the whole disk is in view");
        assert!(r.boundary[0].points.len() > res / 4);
        for z in &r.boundary[0].points {
            assert!(((z + 1.0).norm() - 1.0).abs() < 1e-9, "res {res}: {z}");
        }
    }
}

#[test]
fn rk4_boundary_crosses_the_axes_at_the_analytic_points() {
    // R(x) = 1 ⇔ x (24 + 12x + 4x² + x³) = 0; the real root of the cubic.
    let x_real = newton(&[24.0, 12.0, 4.0, 1.0], -2.8);
    assert!((x_real - -2.785293563405282).abs() < 1e-12);
    // Grid lines on both axes: 0 is a node coordinate (h = 0.01).
    let b = Bounds::new((-3.0, 1.0), (-3.0, 3.0)).unwrap();
    let r = region(&rk4(), Some(b), 600);
    let pts: Vec<Complex64> = r
        .boundary
        .iter()
        .flat_map(|c| c.points.iter().copied())
        .collect();
    let on_imag: Vec<f64> = pts
        .iter()
        .filter(|z| z.re.abs() < 1e-12 && z.im.abs() > 1.0)
        .map(|z| z.im)
        .collect();
    assert_eq!(on_imag.len(), 2, "{on_imag:?}");
    for y in on_imag {
        assert!((y.abs() - 8f64.sqrt()).abs() < 1e-9, "{y}");
    }
    let on_real: Vec<f64> = pts
        .iter()
        .filter(|z| z.im.abs() < 1e-12 && z.re < -1.0)
        .map(|z| z.re)
        .collect();
    assert_eq!(on_real.len(), 1, "{on_real:?}");
    assert!((on_real[0] - x_real).abs() < 1e-9, "{}", on_real[0]);
    // And every boundary point has |R| = 1.
    let f = StabilityFunction::from_tableau(rk4().tableau());
    for z in &pts {
        assert!((f.amplification(*z).norm() - 1.0).abs() < 1e-11, "{z}");
    }
}

#[test]
fn automatic_bounds_show_whole_bounded_regions() {
    for s in stepwise::scheme::catalogue()
        .into_iter()
        .filter(|s| s.is_explicit())
    {
        let f = StabilityFunction::from_tableau(s.tableau());
        let b = auto_bounds(&f);
        let r = stability_region(|z| f.amplification(z), b, 200);
        assert!(
            r.boundary.iter().all(|c| c.closed),
            "{}: the boundary leaves the box {b:?}",
            s.id()
        );
        let lim = stepwise::analysis::real_stability_limit(&f)
            .finite()
            .unwrap();
        assert!(b.re.0 < -lim && b.re.1 > 0.0, "{}: {b:?}", s.id());
    }
    // Backward Euler: the instability disk |z − 1| ≤ 1 is in view, with stable surroundings.
    let be = region(&stepwise::scheme::backward_euler(), None, 200);
    assert!(be.bounds.re.0 < 0.0 && be.bounds.re.1 > 2.0);
    assert!(be.bounds.im.0 < -1.0 && be.bounds.im.1 > 1.0);
    assert!(be.boundary[0].closed);
}

#[test]
fn measured_amplification_plugs_in() {
    // One Forward Euler step of dx/dt = λx taken by the stage machinery, not by R(z).
    let fe = forward_euler();
    let amp = |z: Complex64| stepwise::blowup::linear_step(&fe, z, Complex64::new(1.0, 0.0));
    let r = stability_region(amp, Bounds::new((-2.5, 0.5), (-1.5, 1.5)).unwrap(), 120);
    assert_eq!(r.boundary.len(), 1);
    for z in &r.boundary[0].points {
        assert!(((z + 1.0).norm() - 1.0).abs() < 1e-9);
    }
}

#[test]
fn monotonicity_marks() {
    let fe = MonotonicityData::of_scheme(&forward_euler());
    assert!((fe.monotone_mark().unwrap() - -1.0).abs() < 1e-12);
    assert!((fe.real_mark().unwrap() - -2.0).abs() < 1e-12);
    // RK3: R(x) = 1 + x + x²/2 + x³/6 turns negative at its real root.
    let root = newton(&[1.0, 1.0, 0.5, 1.0 / 6.0], -1.6);
    assert!(root < -1.5 && root > -1.7);
    let d = MonotonicityData::of_scheme(&rk3());
    assert_rel(d.monotone_mark().unwrap(), root, LIMIT_RTOL);
    assert!(d.x_range >= 2.5, "the real stability limit is in view");
    // Samples lie on R.
    for &(x, y) in &d.samples {
        let r = 1.0 + x + x * x / 2.0 + x * x * x / 6.0;
        assert!((y - r).abs() < 1e-12 * (1.0 + r.abs()));
    }
    let be = MonotonicityData::of_scheme(&stepwise::scheme::backward_euler());
    assert_eq!(be.monotone_mark(), None);
}

#[test]
fn svg_content_names_the_schemes_and_limits() {
    let svg = stepwise::plot::render_figure("stability-explicit-rk.svg").unwrap();
    for name in [
        "Forward Euler",
        "Explicit midpoint (RK2)",
        "Kutta&apos;s RK3", // SVG text escapes the apostrophe
        "Classic RK4",
    ] {
        assert!(svg.contains(name), "{name}");
    }
    let rt8 = format!("{:.3}", 8f64.sqrt());
    assert!(svg.contains(&format!("imag limit {rt8}")), "RK4's 2√2");
    assert!(svg.contains("Re(λΔt)") && svg.contains("Im(λΔt)"));
    assert!(svg.starts_with("<svg"));
    assert!(svg.contains("<polygon"), "regions are filled paths");
    assert_eq!(
        svg,
        stepwise::plot::render_figure("stability-explicit-rk.svg").unwrap(),
        "deterministic"
    );
    let fam = stepwise::plot::render_figure("stability-modified-euler-family.svg").unwrap();
    for a in ["0.5", "0.6", "2/3", "0.75", "1"] {
        assert!(fam.contains(&format!("Modified Euler (α = {a})")), "{a}");
    }
    let mono = stepwise::plot::render_figure("monotonicity-tvd-rk3.svg").unwrap();
    assert!(mono.contains("SSP coefficient 1"));
    assert!(mono.contains("monotone limit"));
    let blow = stepwise::plot::render_figure("blowup.svg").unwrap();
    assert!(blow.contains("Forward Euler") && blow.contains("Backward Euler"));
    assert!(blow.contains("(−10)ⁿ"));
    assert!(stepwise::plot::render_figure("nope.svg").is_err());
}

#[test]
fn forward_euler_figure_has_equal_scale() {
    let b = region(&forward_euler(), None, 100).bounds;
    let (w, h) = stepwise::plot::region::plane_size(&b, 640, 520);
    let (kx, ky) = (w as f64 / b.width(), h as f64 / b.height());
    assert!((kx - ky).abs() / kx < 0.01, "{kx} vs {ky}");
}

// ---- the binary: `region` and `figures` ----

#[track_caller]
fn assert_usage_error(args: &[&str], what: &str) {
    let o = run_cli(args);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
    let err = stderr(&o);
    assert_eq!(
        err.trim_end().lines().count(),
        1,
        "{args:?}: one line: {err}"
    );
    assert!(
        err.contains(what),
        "{args:?}: `{err}` should mention `{what}`"
    );
}

#[test]
fn region_rejects_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r.svg");
    let o = out.to_str().unwrap();
    assert_usage_error(
        &["region", "--scheme", "rk4", "--re", "1,1", "-o", o],
        "empty",
    );
    assert_usage_error(
        &["region", "--scheme", "rk4", "--re", "2,-1", "-o", o],
        "inverted",
    );
    assert_usage_error(
        &[
            "region", "--scheme", "rk4", "--re", "-3,1", "--im", "3,-3", "-o", o,
        ],
        "inverted",
    );
    assert_usage_error(&["region", "--scheme", "rk4", "--re", "x,1", "-o", o], "x");
    assert_usage_error(
        &["region", "--scheme", "rk4", "--resolution", "0", "-o", o],
        "resolution",
    );
    assert_usage_error(
        &[
            "region",
            "--scheme",
            "rk4",
            "--resolution",
            "10001",
            "-o",
            o,
        ],
        "resolution",
    );
    assert_usage_error(&["region", "--scheme", "rk5", "-o", o], "unknown scheme");
    assert_usage_error(&["region", "-o", o], "--scheme");
    assert_usage_error(
        &[
            "region",
            "--scheme",
            "rk4",
            "-o",
            "/nonexistent-stepwise-dir/r.svg",
        ],
        "nonexistent-stepwise-dir",
    );
    assert!(!out.exists(), "nothing written on bad input");
}

#[test]
fn region_never_leaves_a_half_written_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("keep.svg");
    std::fs::write(&out, "previous figure").unwrap();
    let o = out.to_str().unwrap();
    assert_usage_error(
        &["region", "--scheme", "rk4", "--resolution", "0", "-o", o],
        "resolution",
    );
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "previous figure");
    // A target that cannot be replaced (a non-empty directory): error, directory intact, no temp.
    let target = dir.path().join("taken.svg");
    std::fs::create_dir(&target).unwrap();
    std::fs::write(target.join("inside"), "x").unwrap();
    assert_usage_error(
        &["region", "--scheme", "rk4", "-o", target.to_str().unwrap()],
        "taken.svg",
    );
    assert!(target.join("inside").exists());
    let tmps: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(tmps.is_empty(), "{tmps:?}");
    // A good run replaces the file whole.
    let o2 = run_cli(&[
        "region",
        "--scheme",
        "forward-euler",
        "--scheme",
        "rk4",
        "-o",
        o,
    ]);
    assert_eq!(o2.status.code(), Some(0), "{}", stderr(&o2));
    let svg = std::fs::read_to_string(&out).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    assert!(svg.contains("Classic RK4"));
}

#[test]
fn region_json_prints_polished_boundaries() {
    let o = run_cli(&[
        "region",
        "--scheme",
        "forward-euler",
        "--scheme",
        "rk4",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let arr = v.as_array().unwrap();
    assert_eq!(arr.len(), 2);
    assert_eq!(arr[0]["id"], "forward-euler");
    assert_eq!(arr[1]["id"], "rk4");
    let curves = arr[0]["boundary"].as_array().unwrap();
    assert_eq!(curves.len(), 1);
    let pts = curves[0].as_array().unwrap();
    assert!(pts.len() > 50);
    assert_eq!(
        pts.first(),
        pts.last(),
        "a closed loop repeats its first point"
    );
    for p in pts {
        let (re, im) = (p[0].as_f64().unwrap(), p[1].as_f64().unwrap());
        assert!((Complex64::new(re + 1.0, im).norm() - 1.0).abs() < 1e-9);
    }
}

#[test]
fn figures_command_writes_the_set_and_rejects_bad_folders() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("figs");
    let o = run_cli(&["figures", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_dir(&out).unwrap().count(),
        stepwise::plot::figure_names().len() + stepwise::particles::render::HERO_SCENES.len()
    );
    let file = dir.path().join("plain-file");
    std::fs::write(&file, "x").unwrap();
    let bad = file.join("sub");
    assert_usage_error(&["figures", "--out", bad.to_str().unwrap()], "plain-file");
}

/// `region --measured` draws the region of the implementation (one real 2×2 step per grid point,
/// Newton and all); its polished boundary must lie on |R(z)| = 1 of the analysis.
#[test]
fn measured_region_boundary_lies_on_the_exact_boundary() {
    use stepwise::analysis::StabilityFunction;
    for id in ["rk4", "sdirk2", "backward-euler"] {
        let o = crate::common::run_cli(&[
            "region",
            "--scheme",
            id,
            "--measured",
            "--resolution",
            "120",
            "--json",
        ]);
        assert!(o.status.success(), "{}", crate::common::stderr(&o));
        let v: serde_json::Value = serde_json::from_str(&crate::common::stdout(&o)).unwrap();
        let r = StabilityFunction::from_tableau(stepwise::scheme::by_spec(id).unwrap().tableau());
        let curves = v[0]["boundary"].as_array().unwrap();
        assert!(!curves.is_empty(), "{id}: a boundary was found");
        for p in curves.iter().flat_map(|c| c.as_array().unwrap()) {
            let z = num_complex::Complex64::new(p[0].as_f64().unwrap(), p[1].as_f64().unwrap());
            let m = r.amplification(z).norm();
            assert!(
                (m - 1.0).abs() < 1e-8,
                "{id}: |R({z})| = {m} on the measured boundary"
            );
        }
    }
    let o = crate::common::run_cli(&["region", "--scheme", "rk4", "--measured", "--monotonicity"]);
    assert_eq!(o.status.code(), Some(2));
}
