//! The numbers in the book's exercise solutions (the `<details>` blocks), computed independently
//! here: each test names its chapter and exercise.

use num_complex::Complex64;
use stepwise::analysis::{
    Limit, StabilityFunction, StableDt, imag_stability_limit, is_a_stable, is_l_stable,
    max_stable_dt, monotone_limit, real_stability_limit,
};
use stepwise::scheme::Scheme;

fn r(s: &Scheme) -> StabilityFunction {
    StabilityFunction::from_tableau(s.tableau())
}

fn finite(l: Limit) -> f64 {
    l.finite().expect("a finite limit")
}

#[test]
fn why_2_eleven_of_sixteen_catalogue_schemes_are_explicit() {
    let all = stepwise::scheme::catalogue();
    assert_eq!(all.len(), 16);
    let explicit: Vec<_> = all
        .iter()
        .filter(|s| s.tableau().is_explicit())
        .map(|s| s.id().to_string())
        .collect();
    assert_eq!(
        explicit,
        [
            "forward-euler",
            "midpoint",
            "heun",
            "modified-euler",
            "rk3",
            "tvd-rk3",
            "rk4",
            "heun-euler",
            "bogacki-shampine",
            "dormand-prince",
            "tsitouras5"
        ]
    );
}

#[test]
fn particles_1_cooling_at_30_is_stable_but_not_monotone_at_24_fps() {
    let fe = r(&stepwise::scheme::forward_euler());
    let frame = 1.0 / 24.0;
    let StableDt::Finite { dt, .. } =
        max_stable_dt(&fe, &[Complex64::new(-30.0, 0.0)], 0.9).unwrap()
    else {
        panic!()
    };
    assert!((dt - 2.0 / 30.0).abs() < 1e-15 && frame < dt);
    let factor = fe.amplification_real(-30.0 * frame);
    assert!((factor + 0.25).abs() < 1e-15, "{factor}");
    assert!(frame > finite(monotone_limit(&fe)) / 30.0);
}

/// Run `particles` on `scene_text` (written to a temporary file) with `args`; its summary line.
fn particles_summary(scene_text: &str, args: &[&str]) -> String {
    let tmp = tempfile::tempdir().unwrap();
    let scene = tmp.path().join("scene.toml");
    std::fs::write(&scene, scene_text).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_particles"))
        .arg(&scene)
        .args(["--out", tmp.path().join("frames").to_str().unwrap()])
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The number after `word ` in a summary line (`born 242,` → 242).
fn count(summary: &str, word: &str) -> u64 {
    let i = summary
        .find(&format!("{word} "))
        .unwrap_or_else(|| panic!("{word} in {summary}"));
    summary[i + word.len() + 1..]
        .chars()
        .take_while(char::is_ascii_digit)
        .collect::<String>()
        .parse()
        .unwrap()
}

fn campfire() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/campfire.toml")).unwrap()
}

#[test]
fn particle_scenes_1_campfire_births_match_two_to_three_a_frame() {
    let text = campfire();
    assert!(text.contains("frames = 96\n"));
    let summary = particles_summary(&text, &[]);
    assert!(summary.contains("96 frames at 24 fps"), "{summary}");
    let born = count(&summary, "born");
    assert!((192..=288).contains(&born), "{born}");
    assert!(born.abs_diff(240) <= 10, "about 240: {born}");
}

/// The smallest `temperature` of a `--dump` CSV.
fn coldest(csv: &str) -> f64 {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "temperature").unwrap();
    lines
        .map(|l| l.split(',').nth(col).unwrap().parse::<f64>().unwrap())
        .fold(f64::INFINITY, f64::min)
}

fn particles_dump(scene_text: &str, args: &[&str]) -> String {
    let tmp = tempfile::tempdir().unwrap();
    let dump = tmp.path().join("d.csv");
    let mut all = args.to_vec();
    let d = dump.to_str().unwrap().to_string();
    all.extend(["--dump", d.as_str()]);
    particles_summary(scene_text, &all);
    std::fs::read_to_string(&dump).unwrap()
}

#[test]
fn particle_scenes_3_forward_euler_above_the_monotone_limit_undershoots_the_air() {
    let text = campfire();
    assert!(text.contains("rate = 0.7 ") && text.contains("threshold = 850 "));
    assert!(text.contains("ambient = 300 "));
    let fast = text.replacen("rate = 0.7 ", "rate = 30 ", 1); // cΔt = 1.25
    let fe = particles_summary(&fast, &["--scheme", "forward-euler", "--frames", "12"]);
    assert!(count(&fe, "born") > 20, "{fe}");
    // Only sparks born in the last frame, less than 1/c before its end, are still alive: their
    // first (partial) step had cτ < 1. At most one frame's births (2–3).
    assert!(count(&fe, "live") <= 3, "{fe}");
    let fe24 = particles_summary(&fast, &["--scheme", "forward-euler", "--frames", "24"]);
    assert!(count(&fe24, "born") > 2 * count(&fe, "born") - 5);
    assert!(count(&fe24, "live") <= 3, "{fe24}");
    // The exact excess 1600 e^(−30 t) reaches 550 K (850 K) within the frame: t ≈ 0.036 s.
    let t = (1600.0f64 / 550.0).ln() / 30.0;
    assert!((t - 0.036).abs() < 5e-4 && t < 1.0 / 24.0);
    assert!((1.0 - 30.0 / 24.0 + 0.25f64).abs() < 1e-15);
    assert!((300.0 - 0.25 * 1600.0 + 100.0f64).abs() < 1e-12);
    // With a 1 K threshold: Forward Euler undershoots far below the air, RK4 never does.
    let watch = fast.replacen("threshold = 850 ", "threshold = 1 ", 1);
    let fe_csv = particles_dump(&watch, &["--scheme", "forward-euler", "--frames", "12"]);
    assert!(coldest(&fe_csv) < 100.0, "{}", coldest(&fe_csv));
    let fe_run = particles_summary(&watch, &["--scheme", "forward-euler", "--frames", "12"]);
    assert!(
        count(&fe_run, "died") > 0,
        "some sparks fell below 1 K: {fe_run}"
    );
    let rk4_csv = particles_dump(&watch, &["--frames", "12"]);
    assert!(coldest(&rk4_csv) >= 300.0, "{}", coldest(&rk4_csv));
    let rk4 = r(&stepwise::scheme::rk4()).amplification_real(-1.25);
    assert!((rk4 - 0.31).abs() < 0.005, "{rk4}");
}

#[test]
fn particle_scenes_stiff_drag_stable_needs_three_substeps() {
    let fe = r(&stepwise::scheme::forward_euler());
    let StableDt::Finite { recommended, .. } =
        max_stable_dt(&fe, &[Complex64::new(-100.0, 0.0)], 0.9).unwrap()
    else {
        panic!()
    };
    assert!((recommended - 0.9 * 0.02).abs() < 1e-15);
    let ratio = (1.0 / 24.0) / recommended;
    assert!((ratio - 2.31).abs() < 0.005, "{ratio}");
    assert_eq!(ratio.ceil(), 3.0);
    let scene = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenes/stiff-drag.toml"
    ))
    .unwrap()
    .replace("dt = \"frame\"\n", "dt = \"stable\"\n");
    let s = particles_summary(&scene, &["--frames", "2"]);
    assert!(s.contains("3 substep(s) per frame"), "{s}");
}

#[test]
fn forward_euler_1_a_toml_tableau_analyses_like_the_catalogue() {
    let user = stepwise::scheme::from_toml_str("a = [[0]]\nb = [1]\n", "fe").unwrap();
    let a = stepwise::analysis::analyze(&user, &[], 0.9).unwrap();
    let b = stepwise::analysis::analyze(&stepwise::scheme::forward_euler(), &[], 0.9).unwrap();
    assert_eq!(a.order, 1);
    assert_eq!(a.real_stability_limit, b.real_stability_limit);
    assert_eq!(a.imag_stability_limit, b.imag_stability_limit);
    assert_eq!(a.real_stability_limit, Limit::Finite(2.0));
    assert_eq!(a.imag_stability_limit, Limit::Finite(0.0));
    assert_eq!(monotone_limit(&r(&user)), Limit::Finite(1.0));
}

#[test]
fn forward_euler_2_sign_changes_exactly_above_dt_one() {
    let fe = r(&stepwise::scheme::forward_euler());
    for dt in [0.5, 0.99, 1.01, 1.5, 2.5] {
        let f = fe.amplification_real(-dt);
        assert!((f - (1.0 - dt)).abs() < 1e-15);
        assert_eq!(f < 0.0, dt > 1.0);
    }
}

fn decay_error(scheme: &Scheme, steps: usize) -> f64 {
    let rows = stepwise::blowup::run(scheme, Complex64::new(-1.0, 0.0), 1.0 / steps as f64, steps)
        .unwrap();
    rows.last().unwrap().error
}

#[test]
fn error_1_halving_dt_divides_the_error_by_two_to_the_order() {
    for (s, expect) in [
        (stepwise::scheme::midpoint(), 4.0),
        (stepwise::scheme::rk4(), 16.0),
    ] {
        let ratio = decay_error(&s, 100) / decay_error(&s, 200);
        assert!((ratio / expect - 1.0).abs() < 0.01, "{}: {ratio}", s.id());
    }
}

#[test]
fn error_2_forward_euler_at_dt_0_2_is_about_ten_percent_low() {
    let e = decay_error(&stepwise::scheme::forward_euler(), 5);
    let rel = e / (-1.0f64).exp();
    assert!((rel - 0.109).abs() < 0.001, "{rel}");
    assert!((0.8f64.powi(5) - 0.328).abs() < 0.001);
}

#[test]
fn test_equation_1_backward_euler_positive_trapezoid_flips() {
    let be = r(&stepwise::scheme::backward_euler()).amplification_real(-11.0);
    let tr = r(&stepwise::scheme::trapezoid()).amplification_real(-11.0);
    assert!((be - 1.0 / 12.0).abs() < 1e-15);
    assert!((tr + 9.0 / 13.0).abs() < 1e-15);
    assert!((tr + 0.692).abs() < 5e-4);
}

#[test]
fn test_equation_2_forward_euler_rotation_grows_by_1_645() {
    let rows = stepwise::blowup::run(
        &stepwise::scheme::forward_euler(),
        Complex64::new(0.0, 1.0),
        0.1,
        100,
    )
    .unwrap();
    let stepwise::blowup::Value::Complex { re, im } = rows.last().unwrap().x else {
        panic!("complex")
    };
    let amp = re.hypot(im);
    assert!((amp - 1.01f64.powi(50)).abs() < 1e-12);
    assert!((amp - 1.645).abs() < 5e-4, "{amp}");
}

#[test]
fn stability_region_1_forward_euler_at_minus_4() {
    let fe = r(&stepwise::scheme::forward_euler());
    let StableDt::Finite {
        dt, recommended, ..
    } = max_stable_dt(&fe, &[Complex64::new(-4.0, 0.0)], 0.9).unwrap()
    else {
        panic!()
    };
    assert!((dt - 0.5).abs() < 1e-15 && (recommended - 0.45).abs() < 1e-15);
}

#[test]
fn stability_region_2_rk4_limits() {
    let rk4 = r(&stepwise::scheme::rk4());
    assert!((finite(real_stability_limit(&rk4)) - 2.785).abs() < 5e-4);
    assert!((finite(imag_stability_limit(&rk4)) - 2.0 * 2f64.sqrt()).abs() < 1e-12);
}

#[test]
fn stability_region_zero_stability_numbers() {
    // |x_n| at t = 100 and t = 1000 with Δt = 0.01: (1 + 10⁻⁴)^(n/2).
    let amp = |n: f64| (1.0f64 + 1e-4).powf(n / 2.0);
    assert!((amp(10_000.0) - 1.65).abs() < 0.005);
    assert!((amp(100_000.0) - 148.0).abs() < 0.5);
}

#[test]
fn runge_kutta_1_alpha_one_balances_the_axes() {
    let me = r(&stepwise::scheme::by_spec("modified-euler:alpha=1").unwrap());
    assert!((finite(real_stability_limit(&me)) - 1.0).abs() < 1e-12);
    assert!((finite(imag_stability_limit(&me)) - 1.0).abs() < 1e-12);
}

#[test]
fn runge_kutta_2_imaginary_reach_per_evaluation() {
    let per = |s: Scheme| finite(imag_stability_limit(&r(&s))) / s.stages() as f64;
    let rk4 = per(stepwise::scheme::rk4());
    let rk3 = per(stepwise::scheme::rk3());
    let tvd = per(stepwise::scheme::tvd_rk3());
    let me = per(stepwise::scheme::by_spec("modified-euler:alpha=2/3").unwrap());
    assert!((rk4 - 0.707).abs() < 5e-4 && (rk3 - 0.577).abs() < 5e-4 && (me - 0.433).abs() < 5e-4);
    assert!((rk3 - tvd).abs() < 1e-12);
    assert!(rk4 > rk3 && rk3 > me);
    // The whole modified Euler family peaks at α = 1 with 0.5 per evaluation.
    let best = (50..=100)
        .map(|k| {
            let s =
                stepwise::scheme::by_spec(&format!("modified-euler:alpha={}", k as f64 / 100.0))
                    .unwrap();
            per(s)
        })
        .fold(0.0, f64::max);
    assert!((best - 0.5).abs() < 1e-9, "{best}");
    for s in [
        stepwise::scheme::forward_euler(),
        stepwise::scheme::midpoint(),
        stepwise::scheme::heun(),
    ] {
        assert_eq!(imag_stability_limit(&r(&s)), Limit::Finite(0.0));
    }
}

#[test]
fn time_steps_1_forward_euler_has_no_stable_step_for_a_rotation() {
    let fe = r(&stepwise::scheme::forward_euler());
    let eig = [Complex64::new(0.0, 10.0), Complex64::new(0.0, -10.0)];
    assert!(matches!(
        max_stable_dt(&fe, &eig, 0.9).unwrap(),
        StableDt::NoneStable { .. }
    ));
    let rk4 = r(&stepwise::scheme::rk4());
    let StableDt::Finite { dt, .. } = max_stable_dt(&rk4, &eig, 0.9).unwrap() else {
        panic!()
    };
    assert!((dt - 8f64.sqrt() / 10.0).abs() < 1e-12 && (dt - 0.283).abs() < 5e-4);
}

/// The lecture's algorithm for one frame, by `landing_dt`: the steps taken.
fn trace(t_frame: f64, good: f64) -> Vec<f64> {
    let (mut t, mut steps) = (0.0, Vec::new());
    loop {
        let (dt, done) = stepwise::integrate::landing_dt(t, t_frame, good);
        steps.push(dt);
        if done {
            break;
        }
        t += dt;
    }
    steps
}

#[test]
fn time_steps_2_the_half_remainder_branch() {
    let f = 1.0 / 24.0;
    let s = trace(f, 0.018);
    assert_eq!(s.len(), 3);
    assert_eq!(s[0], 0.018);
    assert!((s[1] - 0.011833).abs() < 5e-7 && (s[2] - s[1]).abs() < 1e-15);
    // Without the branch: 0.018, 0.018 and a sliver of 0.00567.
    assert!((f - 0.036 - 0.00567).abs() < 5e-6);
    // With 0.015 the half branch never fires: three steps, the last one clamped.
    let s = trace(f, 0.015);
    assert_eq!(&s[..2], &[0.015, 0.015]);
    assert!((s[2] - (f - 0.03)).abs() < 1e-15);
}

#[test]
fn implicit_1_backward_euler_damps_growing_physics_for_dt_above_two() {
    let be = r(&stepwise::scheme::backward_euler());
    for dt in [0.5, 1.5, 1.99] {
        assert!(be.amplification_real(dt).abs() > 1.0);
    }
    for dt in [2.01, 3.0, 10.0] {
        assert!(be.amplification_real(dt).abs() < 1.0);
    }
    assert!((be.amplification_real(3.0) + 0.5).abs() < 1e-15);
}

#[test]
fn implicit_2_sdirk2_is_l_stable_but_monotone_only_to_one_plus_root_two() {
    let s = r(&stepwise::scheme::sdirk2());
    assert!(is_a_stable(&s) && is_l_stable(&s));
    assert!((finite(monotone_limit(&s)) - (1.0 + 2f64.sqrt())).abs() < 1e-10);
    assert!((1.0 + 2f64.sqrt() - 2.414).abs() < 5e-4);
}

#[test]
fn trapezoid_1_the_tableau_as_toml() {
    let text = "a = [[0, 0], [\"1/2\", \"1/2\"]]\nb = [\"1/2\", \"1/2\"]\n";
    let s = stepwise::scheme::from_toml_str(text, "trapezoid").unwrap();
    assert!(
        s.tableau().a()[0].iter().all(|&a| a == 0.0),
        "first stage explicit"
    );
    let a = stepwise::analysis::analyze(&s, &[], 0.9).unwrap();
    assert_eq!(a.order, 2);
    let f = r(&s);
    assert!(is_a_stable(&f) && !is_l_stable(&f));
    assert_eq!(monotone_limit(&f), Limit::Finite(2.0));
}

#[test]
fn trapezoid_stiff_drag_factor() {
    let tr = r(&stepwise::scheme::trapezoid()).amplification_real(-100.0 / 24.0);
    assert!(tr < 0.0 && (tr.abs() - 0.35).abs() < 0.005, "{tr}");
}

#[test]
fn monotonicity_1_cooling_at_50() {
    let fe = r(&stepwise::scheme::forward_euler());
    assert_eq!(monotone_limit(&fe), Limit::Finite(1.0));
    let dt = 1.0 / 50.0;
    assert!(fe.amplification_real(-50.0 * dt) >= 0.0);
    assert!(fe.amplification_real(-50.0 * dt * 1.01) < 0.0);
    assert!(((1.0 / 24.0) / dt).ceil() == 3.0 && (1.0 / 24.0) / dt > 2.0);
}

#[test]
fn tableaux_1_gauss_two_stage_from_decimals() {
    let text = "a = [[\"1/4\", \"1/4 - sqrt(3)/6\"], [\"1/4 + sqrt(3)/6\", \"1/4\"]]\n\
                b = [\"1/2\", \"1/2\"]\n";
    let s = stepwise::scheme::from_toml_str(text, "gauss2").unwrap();
    let a = stepwise::analysis::analyze(&s, &[], 0.9).unwrap();
    assert_eq!((a.order, a.order_exact), (4, true));
    // The decimals of the exercise's note: an exact order below 4, and a warning.
    let decimals = "a = [[\"1/4\", -0.038675134594812866], [0.5386751345948129, \"1/4\"]]\n\
                    b = [\"1/2\", \"1/2\"]\n";
    let d = stepwise::scheme::from_toml_str(decimals, "gauss2").unwrap();
    let ad = stepwise::analysis::analyze(&d, &[], 0.9).unwrap();
    assert!(
        ad.order < 4
            && ad
                .warnings
                .iter()
                .any(|w| w.contains("are these decimals exact?"))
    );
    let f = r(&s);
    assert!(is_a_stable(&f) && !is_l_stable(&f));
    let at_inf = f.at_infinity().unwrap();
    assert!((at_inf - 1.0).abs() < 1e-12, "{at_inf}");
    for y in [0.5, 3.0, 40.0] {
        assert!((f.amplification(Complex64::new(0.0, y)).norm() - 1.0).abs() < 1e-12);
    }
    // R = (1 + z/2 + z²/12)/(1 − z/2 + z²/12)
    let z = Complex64::new(-0.7, 0.4);
    let exact = (1.0 + z / 2.0 + z * z / 12.0) / (1.0 - z / 2.0 + z * z / 12.0);
    assert!((f.amplification(z) - exact).norm() < 1e-12);
}

#[test]
fn accuracy_cost_2_ralston_is_twice_as_cheap_as_heun_on_the_logistic_problem() {
    use stepwise::study::convergence::{Case, ConvergenceStudy};
    use stepwise::study::cost::{CostMeasure, CostStudy, rank};
    let ralston = stepwise::scheme::from_toml_str(
        "a = [[0, 0], [\"2/3\", 0]]\nb = [\"1/4\", \"3/4\"]\n",
        "ralston",
    )
    .unwrap();
    let case = Case::by_spec("logistic").unwrap();
    let order = ConvergenceStudy::default()
        .run(&ralston, &case)
        .unwrap()
        .observed_order()
        .unwrap();
    assert!((order - 2.0).abs() < 0.1, "{order}");
    let wp = CostStudy::default()
        .run(&[ralston, stepwise::scheme::heun()], &case, false)
        .unwrap();
    let best = rank(&wp, 1e-5, CostMeasure::Evaluations).unwrap();
    assert_eq!(best.len(), 2);
    assert_eq!(best[0].row.id, "ralston", "{best:?}");
    assert_eq!(best[1].row.id, "heun");
    assert_eq!(best[1].ratio, 2.0); // one ladder level: half the evaluations
    // The same R(z) for both.
    let (a, b) = (r(&stepwise::scheme::heun()), r(&wp_scheme_ralston()));
    let z = Complex64::new(-0.4, 0.9);
    assert!((a.amplification(z) - b.amplification(z)).norm() < 1e-15);
}

fn wp_scheme_ralston() -> Scheme {
    stepwise::scheme::from_toml_str("a = [[0, 0], [\"2/3\", 0]]\nb = [\"1/4\", \"3/4\"]\n", "r")
        .unwrap()
}

#[test]
fn accuracy_cost_3_rk4_needs_tiny_steps_on_stiff_decay() {
    let rk4 = r(&stepwise::scheme::rk4());
    let dt = finite(real_stability_limit(&rk4)) / 1e6;
    assert!(dt < 2.8e-6 && dt > 2.78e-6);
    assert!(dt < 0.1 / 2f64.powi(9));
}

#[test]
fn which_scheme_1_cloth_substeps() {
    let rk4 = r(&stepwise::scheme::rk4());
    let eig = [
        Complex64::new(-4000.0, 0.0),
        Complex64::new(0.0, 200.0),
        Complex64::new(0.0, -200.0),
    ];
    let StableDt::Finite {
        dt, recommended, ..
    } = max_stable_dt(&rk4, &eig, 0.9).unwrap()
    else {
        panic!()
    };
    assert!((dt - finite(real_stability_limit(&rk4)) / 4000.0).abs() < 1e-15);
    assert!((dt - 6.96e-4).abs() < 5e-7);
    assert!((finite(imag_stability_limit(&rk4)) / 200.0 - 0.0141).abs() < 5e-5);
    let frame = 1.0 / 24.0;
    assert_eq!((frame / dt).ceil(), 60.0);
    assert_eq!((frame / recommended).ceil(), 67.0);
    assert_eq!(4.0 * (frame / recommended).ceil(), 268.0);
}

/// The largest |v − wind| in the last frame of a stiff-drag `--dump` CSV (wind (1, 0, 0)).
fn last_frame_slip(csv: &str) -> f64 {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let (f, vx, vy, vz) = (
        col("frame"),
        col("velocity_x"),
        col("velocity_y"),
        col("velocity_z"),
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let last = rows.iter().map(|r| r[f]).fold(0.0, f64::max);
    rows.iter()
        .filter(|r| (r[f] - last).abs() < 0.5)
        .map(|r| ((r[vx] - 1.0).powi(2) + r[vy].powi(2) + r[vz].powi(2)).sqrt())
        .fold(0.0, f64::max)
}

#[test]
fn particle_scenes_stiff_drag_explodes_with_forward_euler_and_rides_the_wind_with_backward_euler() {
    let scene = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenes/stiff-drag.toml"
    ))
    .unwrap();
    let fe = last_frame_slip(&particles_dump(&scene, &["--frames", "6"]));
    let be = last_frame_slip(&particles_dump(
        &scene,
        &["--frames", "6", "--scheme", "backward-euler"],
    ));
    assert!(fe > 100.0, "Forward Euler's slip grows ×3.17 a frame: {fe}");
    assert!(be < 2.0, "Backward Euler: {be}");
    let z = -100.0 / 24.0;
    assert!(((1.0f64 + z).abs() - 3.17).abs() < 0.005);
}
