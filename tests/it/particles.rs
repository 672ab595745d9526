//! Particle systems: storage, determinism, exactness where theory promises it, frame-rate
//! independence, stiffness, and the `particles` binary's handling of bad scene files.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use stepwise::integrate::DtPolicy;
use stepwise::particles::field::divergence;
use stepwise::particles::{Attribute, CurlNoise, Field, Gravity, ParticleWorld, Scene, simulate};
use stepwise::scheme::by_spec;

/// Implicit stages are solved by Newton to a relative residual of 1e-12: that, not round-off,
/// bounds their agreement.
const NEWTON_TOL: f64 = 1e-9;

/// Round-off allowance for quantities of size ~10 after ≤ 200 steps.
const ROUND_OFF: f64 = 1e-12;

fn scene_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(name)
}

fn load(name: &str) -> Scene {
    Scene::load(&scene_path(name)).expect("shipped scenes parse")
}

fn run_particles(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_particles"))
        .args(args)
        .output()
        .expect("the binary runs")
}

#[test]
fn columns_exist_only_for_declared_attributes() {
    let (rain, _) = load("rain.toml").build(None, None).unwrap();
    assert!(rain.particles.column(Attribute::Temperature).is_none());
    assert!(rain.particles.column(Attribute::Velocity).is_some());
    let (fire, _) = load("campfire.toml").build(None, None).unwrap();
    assert!(fire.particles.column(Attribute::Temperature).is_some());
    // First-order motion in the smoke: no velocity column, no age.
    assert!(fire.particles.column(Attribute::Velocity).is_none());
    assert!(fire.particles.column(Attribute::Age).is_none());
    // Memory: id + position (3) + temperature (1) = 5 × 8 bytes.
    assert_eq!(fire.particles.bytes_per_particle(), 40);
}

fn projectile_world(scheme: &str, fps: f64, substeps: u32) -> ParticleWorld {
    let mut w = ParticleWorld::builder(by_spec(scheme).unwrap(), fps)
        .force(Box::new(Gravity {
            g: [0.0, -9.81, 0.0],
        }))
        .build()
        .unwrap();
    w.set_dt_policy(
        DtPolicy::FrameFraction(1.0 / f64::from(substeps)),
        1000,
        None,
    )
    .unwrap();
    w.particles.push(|a| match a {
        Attribute::Position => vec![0.5, 1.0, -0.25],
        Attribute::Velocity => vec![3.0, 8.0, 1.0],
        _ => vec![0.0; a.width()],
    });
    w
}

fn exact_projectile(t: f64) -> [f64; 3] {
    [0.5 + 3.0 * t, 1.0 + 8.0 * t - 0.5 * 9.81 * t * t, -0.25 + t]
}

#[test]
fn gravity_projectile_is_exact_for_order_two_and_up() {
    // x(t) is quadratic in t; every scheme of order ≥ 2 integrates it without truncation error.
    for scheme in [
        "midpoint",
        "heun",
        "rk3",
        "tvd-rk3",
        "rk4",
        "trapezoid",
        "sdirk2",
    ] {
        let tol = if by_spec(scheme).unwrap().is_explicit() {
            ROUND_OFF * 10.0
        } else {
            NEWTON_TOL
        };
        let mut w = projectile_world(scheme, 24.0, 1);
        for _ in 0..48 {
            w.step_frame().unwrap();
        }
        let p = w.particles.column(Attribute::Position).unwrap();
        let e = exact_projectile(2.0);
        for k in 0..3 {
            assert!((p[k] - e[k]).abs() < tol, "{scheme}: {p:?} vs {e:?}");
        }
    }
}

#[test]
fn forward_euler_projectile_error_is_first_order() {
    // Forward Euler: y_n = y₀ + v₀t + ½gt² − ½ g t Δt exactly, so the error is ½|g| T Δt.
    let t_end = 2.0;
    let mut errs = Vec::new();
    for substeps in [1u32, 2, 4] {
        let mut w = projectile_world("forward-euler", 24.0, substeps);
        for _ in 0..48 {
            w.step_frame().unwrap();
        }
        let y = w.particles.column(Attribute::Position).unwrap()[1];
        let dt = 1.0 / 24.0 / f64::from(substeps);
        let err = (y - exact_projectile(t_end)[1]).abs();
        assert!(
            (err - 0.5 * 9.81 * t_end * dt).abs() < 1e-9,
            "Δt {dt}: error {err}"
        );
        errs.push(err);
    }
    assert!((errs[0] / errs[1] - 2.0).abs() < 1e-6 && (errs[1] / errs[2] - 2.0).abs() < 1e-6);
}

#[test]
fn cooling_follows_the_schemes_amplification_factor() {
    // dT/dt = −c (T − Ta): one RK4 step multiplies T − Ta by R(z) = 1 + z + z²/2 + z³/6 + z⁴/24.
    let src = "[scene]\nfps = 10\nscheme = \"rk4\"\n[cooling]\nrate = 2.0\nambient = 300\n";
    let scene = Scene::parse(src, "cool.toml").unwrap();
    let (mut w, _) = scene.build(None, None).unwrap();
    w.particles.push(|a| match a {
        Attribute::Temperature => vec![1800.0],
        _ => vec![0.0; a.width()],
    });
    for _ in 0..20 {
        w.step_frame().unwrap();
    }
    let z: f64 = -2.0 * 0.1;
    let r = 1.0 + z + z * z / 2.0 + z.powi(3) / 6.0 + z.powi(4) / 24.0;
    let expect = 300.0 + 1500.0 * r.powi(20);
    let t = w.particles.column(Attribute::Temperature).unwrap()[0];
    assert!((t - expect).abs() < 1e-10, "{t} vs {expect}");
    // …and close to the exact solution 300 + 1500 e^{−4}.
    assert!((t - (300.0 + 1500.0 * (-4.0f64).exp())).abs() < 0.01);
}

/// (id, position) of every live particle after `frames` frames at `fps`.
fn state_at(scene: &str, fps: f64, frames: u32) -> Vec<(u64, [f64; 3])> {
    let src = std::fs::read_to_string(scene_path(scene)).unwrap();
    let src = src
        .replacen("fps = 24", &format!("fps = {fps}"), 1)
        .replacen("fps = 30", &format!("fps = {fps}"), 1);
    let scene = Scene::parse(&src, scene).unwrap();
    let (mut w, _) = scene.build(None, None).unwrap();
    simulate(&mut w, frames, false).unwrap();
    let p = w.particles.column(Attribute::Position).unwrap();
    w.particles
        .ids()
        .iter()
        .enumerate()
        .map(|(i, &id)| (id, [p[3 * i], p[3 * i + 1], p[3 * i + 2]]))
        .collect()
}

#[test]
fn emission_and_motion_do_not_depend_on_the_frame_rate() {
    // A gravity-only jet without colliders: RK4 is exact, so particles born at their exact
    // sub-frame times must agree to round-off at t = 1 s whatever the frame rate.
    let jet = "[scene]\nfps = 24\nscheme = \"rk4\"\n[[emitter]]\nrate = 2.5\nvariance = 0.5\nshape = { kind = \"sphere\", center = [0, 0, 0], radius = 0.2 }\nvelocity = { mean = [1, 6, 0], spread = [0.5, 0.5, 0.5] }\n[[force]]\nkind = \"gravity\"\n";
    let run = |fps: f64| {
        let scene = Scene::parse(
            &jet.replacen("fps = 24", &format!("fps = {fps}"), 1),
            "jet.toml",
        )
        .unwrap();
        let (mut w, _) = scene.build(None, None).unwrap();
        simulate(&mut w, fps as u32, false).unwrap();
        let p = w.particles.column(Attribute::Position).unwrap().to_vec();
        (w.particles.ids().to_vec(), p)
    };
    let (ids24, p24) = run(24.0);
    assert!(
        ids24.len() >= 48,
        "one second at 2–3 per 1/24 s: {}",
        ids24.len()
    );
    for fps in [30.0, 60.0] {
        let (ids, p) = run(fps);
        assert_eq!(ids, ids24, "same births at {fps} fps");
        for (a, b) in p.iter().zip(&p24) {
            assert!((a - b).abs() < 1e-11, "{fps} fps: {a} vs {b}");
        }
    }
}

#[test]
fn campfire_agrees_across_frame_rates_up_to_integration_error() {
    // Curl noise: not exact, but RK4's error at these Δt is far below a millimetre.
    let a = state_at("campfire.toml", 24.0, 24);
    let b = state_at("campfire.toml", 60.0, 60);
    let mut common = 0;
    for (id, pa) in &a {
        if let Some((_, pb)) = b.iter().find(|(j, _)| j == id) {
            common += 1;
            let d = (0..3).map(|k| (pa[k] - pb[k]).abs()).fold(0.0, f64::max);
            assert!(d < 1e-3, "spark {id}: {pa:?} vs {pb:?}");
        }
    }
    assert!(
        common * 10 >= a.len() * 9 && !a.is_empty(),
        "{common} of {}",
        a.len()
    );
}

#[test]
fn curl_noise_is_divergence_free() {
    let f = CurlNoise::new(0.7, 0.35, 2, 4, 1.0, 11);
    let h = 1e-4;
    let l = f.jacobian_bound();
    let mut max_div: f64 = 0.0;
    let mut max_partial: f64 = 0.0;
    for i in 0..200 {
        let s = f64::from(i);
        let x = [
            (s * 0.618).sin(),
            (s * 0.414).cos() + 0.5,
            (s * 0.732).sin() * 0.3,
        ];
        max_div = max_div.max(divergence(&f, x, 0.3 * s, h).abs());
        let mut p = x;
        let mut m = x;
        p[0] += h;
        m[0] -= h;
        let dudx = (f.velocity_at(p, 0.3 * s)[0] - f.velocity_at(m, 0.3 * s)[0]) / (2.0 * h);
        max_partial = max_partial.max(dudx.abs());
    }
    // Each partial derivative is O(L), yet their sum vanishes up to the O(h² L k²) difference error.
    assert!(max_partial > 0.05 * l, "{max_partial} vs bound {l}");
    assert!(max_div < 1e-6 * l, "divergence {max_div} (bound {l})");
}

#[test]
fn stiff_drag_explodes_with_forward_euler_and_not_with_backward_euler() {
    let scene = load("stiff-drag.toml");
    let max_speed = |w: &ParticleWorld| {
        w.particles
            .column(Attribute::Velocity)
            .unwrap()
            .iter()
            .fold(0.0f64, |m, v| m.max(v.abs()))
    };
    let (mut fe, _) = scene.build(None, None).unwrap();
    simulate(&mut fe, 48, false).unwrap();
    assert!(
        max_speed(&fe) > 1e6,
        "forward Euler at λΔt = −4.17 must blow up"
    );
    let (mut be, _) = scene
        .build(None, Some(by_spec("backward-euler").unwrap().into()))
        .unwrap();
    simulate(&mut be, 48, false).unwrap();
    // Backward Euler relaxes toward the wind (speed 1) from initial speeds ≤ 3.
    assert!(max_speed(&be) < 3.5, "{}", max_speed(&be));
    // dt = "auto": the explicit scheme would need 3 substeps with the fudge 0.9 (limit 2/100 s)
    // at max_substeps = 2, so the run switches to backward Euler and says so.
    let auto = std::fs::read_to_string(scene_path("stiff-drag.toml"))
        .unwrap()
        .replace("dt = \"frame\"", "dt = \"auto\"\nmax_substeps = 2");
    let (w, notes) = Scene::parse(&auto, "auto.toml")
        .unwrap()
        .build(None, None)
        .unwrap();
    assert_eq!(w.scheme().id(), "backward-euler");
    assert!(
        notes
            .iter()
            .any(|n| n.contains("forward-euler") && n.contains("backward-euler")),
        "{notes:?}"
    );
    // dt = "stable" keeps forward Euler with enough substeps: ceil((1/24) / (0.9 · 2/100)) = 3.
    let stable = auto.replace("dt = \"auto\"", "dt = \"stable\"");
    let (mut w, _) = Scene::parse(&stable, "stable.toml")
        .unwrap()
        .build(None, None)
        .unwrap();
    assert_eq!(w.substeps(), Some(3));
    simulate(&mut w, 48, false).unwrap();
    assert!(max_speed(&w) < 3.5);
}

#[test]
fn same_seed_gives_byte_identical_dumps_and_frames() {
    let dir = tempfile::tempdir().unwrap();
    let scene = scene_path("campfire.toml");
    let scene = scene.to_str().unwrap();
    let mut dumps = Vec::new();
    for (k, seed) in ["7", "7", "8"].iter().enumerate() {
        let out = dir.path().join(format!("out{k}"));
        let dump = dir.path().join(format!("d{k}.csv"));
        let o = run_particles(&[
            scene,
            "--frames",
            "30",
            "--seed",
            seed,
            "--out",
            out.to_str().unwrap(),
            "--dump",
            dump.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let frame = std::fs::read(out.join("campfire_0030.svg")).unwrap();
        dumps.push((std::fs::read(dump).unwrap(), frame));
    }
    assert!(dumps[0].0.len() > 1000);
    assert_eq!(dumps[0], dumps[1], "same seed, same bytes");
    assert_ne!(dumps[0].0, dumps[2].0, "another seed, other sparks");
}

#[test]
fn png_and_gif_frames_are_written() {
    let dir = tempfile::tempdir().unwrap();
    let scene = scene_path("fountain.toml");
    for fmt in ["png", "gif"] {
        let o = run_particles(&[
            scene.to_str().unwrap(),
            "--frames",
            "3",
            "--format",
            fmt,
            "--out",
            dir.path().to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let png = std::fs::read(dir.path().join("fountain_0003.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let gif = std::fs::read(dir.path().join("fountain.gif")).unwrap();
    assert_eq!(&gif[..3], b"GIF");
    // No temporary files are left behind.
    assert!(
        std::fs::read_dir(dir.path()).unwrap().all(|e| !e
            .unwrap()
            .file_name()
            .to_string_lossy()
            .contains(".tmp"))
    );
}

#[test]
fn bad_scene_files_exit_2_naming_file_line_and_key_and_write_nothing() {
    let base = "[scene]\nfps = 24\n\n[[emitter]]\nrate = 2.5\nshape = { kind = \"point\", center = [0, 0, 0] }\n";
    let cases: &[(&str, String, usize, &str)] = &[
        (
            "unknown key",
            base.replace("fps = 24", "fps = 24\nspeed = 3"),
            3,
            "speed",
        ),
        (
            "negative rate",
            base.replace("rate = 2.5", "rate = -1"),
            5,
            "rate",
        ),
        ("NaN", base.replace("rate = 2.5", "rate = nan"), 5, "rate"),
        (
            "absurd rate",
            base.replace("rate = 2.5", "rate = 1e12"),
            5,
            "rate",
        ),
        (
            "missing tableau file",
            base.replace("fps = 24", "fps = 24\ntableau = \"nope.toml\""),
            3,
            "tableau",
        ),
        (
            "wrong type",
            base.replace("rate = 2.5", "rate = \"lots\""),
            5,
            "rate",
        ),
        (
            "unknown scheme",
            base.replace("fps = 24", "fps = 24\nscheme = \"rk5\""),
            3,
            "scheme",
        ),
        (
            "unknown effect",
            format!("{base}\n[[force]]\nkind = \"antigravity\"\n"),
            9,
            "kind",
        ),
        (
            "restitution > 1",
            format!("{base}\n[[collider]]\nkind = \"ground\"\nrestitution = 1.5\n"),
            10,
            "restitution",
        ),
    ];
    let dir = tempfile::tempdir().unwrap();
    for (what, src, line, key) in cases {
        let path = dir.path().join("bad.toml");
        std::fs::write(&path, src).unwrap();
        let out = dir.path().join("frames");
        let dump = dir.path().join("dump.csv");
        let o = run_particles(&[
            path.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--dump",
            dump.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{what}: {err}");
        assert!(err.contains(&format!("bad.toml:{line}:")), "{what}: {err}");
        assert!(err.contains(&format!("key `{key}`")), "{what}: {err}");
        assert_eq!(err.lines().count(), 1, "{what}: one line: {err}");
        assert!(!out.exists() && !dump.exists(), "{what}: no partial output");
    }
}

#[test]
fn list_effects_names_every_effect() {
    let o = run_particles(&["--list-effects"]);
    assert!(o.status.success());
    let s = String::from_utf8_lossy(&o.stdout);
    for name in [
        "curl-noise",
        "plume",
        "vortex",
        "wind",
        "gravity",
        "drag",
        "spring",
        "[cooling]",
        "death age",
        "death cold",
        "death region",
        "collider ground",
        "collider sphere",
        "shape disk",
    ] {
        assert!(s.contains(name), "missing {name}");
    }
}

#[test]
fn bad_values_inside_effect_tables_name_their_own_line() {
    let src = "[scene]\n\n[[emitter]]\nrate = 1\nshape = { kind = \"sphere\", center = [0, 0, 0], radius = -2 }\n\n[[collider]]\nkind = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nfriction = 7\n";
    let e = Scene::parse(src, "t.toml").unwrap_err().to_string();
    assert!(
        e.starts_with("t.toml:5:") && e.contains("key `radius`"),
        "{e}"
    );
    let src = src.replace("radius = -2", "radius = 2");
    let e = Scene::parse(&src, "t.toml").unwrap_err().to_string();
    assert!(
        e.starts_with("t.toml:11:") && e.contains("key `friction`"),
        "{e}"
    );
}

#[test]
fn threads_do_not_change_a_single_bit() {
    // More particles than one parallel chunk, so rayon splits the batch.
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let (mut w, _) = load("campfire.toml").build(None, None).unwrap();
        for i in 0..5000 {
            let f = f64::from(i);
            w.particles.push(|a| match a {
                Attribute::Position => vec![(f * 0.37).sin() * 0.3, (f * 0.11).cos() + 1.0, 0.0],
                Attribute::Temperature => vec![1500.0 + f * 0.01],
                _ => vec![0.0; a.width()],
            });
        }
        pool.install(|| simulate(&mut w, 5, true))
            .unwrap()
            .dump
            .unwrap()
    };
    assert_eq!(run(1), run(2));
}

#[test]
fn fountain_drops_never_pass_through_the_ground_or_the_sphere() {
    let (mut w, _) = load("fountain.toml").build(None, None).unwrap();
    let mut collisions = 0;
    for _ in 0..120 {
        w.step_frame().unwrap();
        let p = w.particles.column(Attribute::Position).unwrap();
        for q in p.chunks_exact(3) {
            assert!(q[1] >= 0.0, "below the ground: {q:?}");
            let d = ((q[0] - 0.6).powi(2) + (q[1] - 0.4).powi(2) + q[2].powi(2)).sqrt();
            assert!(d >= 0.4 - 1e-12, "inside the sphere: {q:?}");
        }
        collisions = w.stats.collisions;
    }
    assert!(collisions > 100, "the jet does hit things: {collisions}");
}

#[test]
fn undamped_spring_follows_the_trapezoid_amplification() {
    // a = −ω² (x − anchor): eigenvalues ±iω. The trapezoid rule's |R(iωΔt)| = 1, and its phase
    // per step is 2 atan(ωΔt/2): after n steps x = cos(2n atan(ωΔt/2)) exactly.
    let src = "[scene]\nfps = 24\nscheme = \"trapezoid\"\n[[force]]\nkind = \"spring\"\nanchor = [0, 0, 0]\nstiffness = 16\n";
    let (mut w, _) = Scene::parse(src, "spring.toml")
        .unwrap()
        .build(None, None)
        .unwrap();
    w.particles.push(|a| match a {
        Attribute::Position => vec![1.0, 0.0, 0.0],
        _ => vec![0.0; a.width()],
    });
    for _ in 0..48 {
        w.step_frame().unwrap();
    }
    let x = w.particles.column(Attribute::Position).unwrap()[0];
    let theta = 2.0 * (4.0 / 24.0 / 2.0f64).atan();
    assert!((x - (48.0 * theta).cos()).abs() < NEWTON_TOL, "{x}");
}

#[test]
fn a_scene_may_use_a_tableau_file_and_too_small_a_dt_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("ralston.toml"),
        "a = [[0, 0], [\"2/3\", 0]]\nb = [\"1/4\", \"3/4\"]\n",
    )
    .unwrap();
    let scene = dir.path().join("s.toml");
    std::fs::write(
        &scene,
        "[scene]\ntableau = \"ralston.toml\"\n[[force]]\nkind = \"gravity\"\n",
    )
    .unwrap();
    let s = Scene::load(&scene).unwrap();
    let rk = s.scene.scheme.0.runge_kutta().unwrap();
    assert!((rk.tableau().a()[1][0] - 2.0 / 3.0).abs() < 1e-15);
    // Order 2: the projectile is exact through the file's scheme too.
    let (mut w, _) = s.build(None, None).unwrap();
    w.particles.push(|a| match a {
        Attribute::Position => vec![0.5, 1.0, -0.25],
        Attribute::Velocity => vec![3.0, 8.0, 1.0],
        _ => vec![0.0; a.width()],
    });
    for _ in 0..24 {
        w.step_frame().unwrap();
    }
    let y = w.particles.column(Attribute::Position).unwrap()[1];
    assert!(
        (y - exact_projectile(1.0)[1]).abs() < ROUND_OFF * 10.0,
        "{y}"
    );
    std::fs::write(&scene, "[scene]\ndt = 1e-9\n").unwrap();
    let o = run_particles(&[scene.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("substeps per frame"));
}

#[test]
fn memory_per_particle_stays_within_20_percent_of_the_active_attributes() {
    // The campfire with a high emission rate: thousands of sparks born and dying every frame.
    let src = std::fs::read_to_string(scene_path("campfire.toml"))
        .unwrap()
        .replace("rate = 2.5 ", "rate = 400 ");
    let (mut w, _) = Scene::parse(&src, "big.toml")
        .unwrap()
        .build(None, None)
        .unwrap();
    for _ in 0..60 {
        w.step_frame().unwrap();
        let p = &w.particles;
        if p.len() > 1000 {
            let ratio = p.allocated_bytes() as f64 / (p.bytes_per_particle() * p.len()) as f64;
            assert!(
                ratio <= 1.2,
                "allocated {} for {} sparks: ratio {ratio}",
                p.allocated_bytes(),
                p.len()
            );
        }
    }
    assert!(w.particles.len() > 10_000, "{}", w.particles.len());
}

#[test]
fn every_shipped_scene_runs_and_its_death_rules_hold() {
    for name in [
        "campfire.toml",
        "rain.toml",
        "snow.toml",
        "fountain.toml",
        "stiff-drag.toml",
    ] {
        let scene = load(name);
        let (mut w, _) = scene.build(None, None).unwrap();
        let frames = scene.scene.frames;
        simulate(&mut w, frames, false).unwrap();
        assert!(w.stats.born > 0, "{name}");
        if let Some(t) = w.particles.column(Attribute::Temperature) {
            // campfire: every live spark still glows, and the cold ones were removed.
            assert!(t.iter().all(|&t| t >= 850.0), "{name}");
            assert!(w.stats.died > 0, "{name}");
        }
    }
    let (mut rain, _) = load("rain.toml").build(None, None).unwrap();
    simulate(&mut rain, 72, false).unwrap();
    assert!(rain.stats.died > 0, "drops leave through the ground");
    let p = rain.particles.column(Attribute::Position).unwrap();
    assert!(p.chunks_exact(3).all(|q| q[1] >= 0.0));
}

#[test]
fn switching_the_scheme_after_a_frame_takes_effect() {
    // Backward Euler for one frame, then Forward Euler: the second frame must be exactly a
    // Forward Euler frame from the state after the first (and not Backward Euler's).
    let mut w = projectile_world("backward-euler", 24.0, 1);
    w.step_frame().unwrap();
    let after_one: Vec<f64> = w.particles.column(Attribute::Velocity).unwrap().to_vec();
    let pos_one: Vec<f64> = w.particles.column(Attribute::Position).unwrap().to_vec();
    w.set_scheme(by_spec("forward-euler").unwrap());
    assert_eq!(w.scheme().id(), "forward-euler");
    w.step_frame().unwrap();
    let p = w.particles.column(Attribute::Position).unwrap();
    // Forward Euler: x₂ = x₁ + Δt v₁ (gravity only changes v)
    let dt = 1.0 / 24.0;
    for k in 0..3 {
        assert_eq!(p[k], pos_one[k] + dt * after_one[k], "component {k}");
    }
    // Backward Euler would have used v₂ = v₁ + Δt g: visibly different in y
    let be_y = pos_one[1] + dt * (after_one[1] - dt * 9.81);
    assert!((p[1] - be_y).abs() > 1e-4);
}

#[test]
fn step_params_reach_the_worlds_stepper_and_counters_are_the_controllers() {
    use stepwise::integrate::StepParams;
    let mut w = projectile_world("backward-euler", 24.0, 3);
    assert_eq!(w.params().newton_tol, 1e-12, "the documented default");
    // a Newton budget of 0 iterations is refused up front, not silently ignored
    assert!(
        w.set_params(StepParams::default().with_max_newton_iters(0))
            .is_err()
    );
    w.set_params(StepParams::default().with_max_steps(2))
        .unwrap();
    // 3 substeps per frame, but at most 2 steps per run: the controller's cap stops the frame
    let e = w.step_frame().unwrap_err().to_string();
    assert!(e.contains("step cap"), "{e}");
    let mut w = projectile_world("rk4", 24.0, 3);
    for _ in 0..4 {
        w.step_frame().unwrap();
    }
    let s = w.stats.integration;
    assert_eq!(
        (s.steps, s.v_evaluations),
        (12, 48),
        "3 substeps × 4 frames, 4 stages"
    );
    assert_eq!(w.stats.particle_steps, 12);
}
