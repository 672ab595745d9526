//! Particle worlds on integrate's Δt policies and methods: splitting methods (velocity Verlet)
//! for scenes with forces, the error-based Δt (`dt = "adaptive"`), and the refusals of what a
//! scheme cannot do.

use stepwise::error::StepError;
use stepwise::integrate::DtPolicy;
use stepwise::particles::{
    Attribute, Gravity, ParticleError, ParticleWorld, Scene, Spring, WorldScheme,
};

/// Round-off allowance for quantities of size ~10 after ≤ 200 steps.
const ROUND_OFF: f64 = 1e-12;

fn scheme(spec: &str) -> WorldScheme {
    spec.parse().unwrap()
}

fn projectile(spec: &str, policy: DtPolicy) -> ParticleWorld {
    let mut w = ParticleWorld::builder(scheme(spec), 24.0)
        .force(Box::new(Gravity {
            g: [0.0, -9.81, 0.0],
        }))
        .build()
        .unwrap();
    w.set_dt_policy(policy, 1000, None).unwrap();
    w.particles.push(|a| match a {
        Attribute::Position => vec![0.5, 1.0, -0.25],
        Attribute::Velocity => vec![3.0, 8.0, 1.0],
        _ => vec![0.0; a.width()],
    });
    w
}

fn exact_projectile(t: f64) -> ([f64; 3], [f64; 3]) {
    (
        [0.5 + 3.0 * t, 1.0 + 8.0 * t - 0.5 * 9.81 * t * t, -0.25 + t],
        [3.0, 8.0 - 9.81 * t, 1.0],
    )
}

fn assert_projectile(w: &ParticleWorld, t: f64, tol: f64, what: &str) {
    let (x, v) = exact_projectile(t);
    let p = w.particles.column(Attribute::Position).unwrap();
    let u = w.particles.column(Attribute::Velocity).unwrap();
    for k in 0..3 {
        assert!((p[k] - x[k]).abs() < tol, "{what}: x {p:?} vs {x:?}");
        assert!((u[k] - v[k]).abs() < tol, "{what}: v {u:?} vs {v:?}");
    }
}

#[test]
fn verlet_projectile_is_exact_and_costs_one_force_evaluation_per_step() {
    // Velocity Verlet integrates constant acceleration exactly: x and v are polynomials of
    // degree 2 and 1 in t, and its half kicks and drift reproduce them.
    for (frames, substeps) in [(48u64, 1u64), (24, 4)] {
        let policy = DtPolicy::FrameFraction(1.0 / substeps as f64);
        let mut w = projectile("verlet", policy);
        assert_eq!(w.substeps(), Some(substeps as u32));
        for _ in 0..frames {
            w.step_frame().unwrap();
        }
        let t = frames as f64 / 24.0;
        assert_projectile(&w, t, ROUND_OFF * 10.0, "verlet");
        let s = w.stats.integration;
        // one evaluation per step (the last kick's acceleration is the next step's first),
        // plus the first kick of each frame (a frame starts from a new state: births, deaths)
        assert_eq!(s.steps, frames * substeps);
        assert_eq!(s.v_evaluations, frames * (substeps + 1), "{s:?}");
        assert_eq!(w.stats.particle_steps, frames * substeps);
    }
    // symplectic Euler (first order) is not exact: the check above can fail
    let mut w = projectile("symplectic-euler", DtPolicy::FrameFraction(1.0));
    for _ in 0..48 {
        w.step_frame().unwrap();
    }
    let y = w.particles.column(Attribute::Position).unwrap()[1];
    assert!((y - exact_projectile(2.0).0[1]).abs() > 1e-2, "{y}");
}

/// A particle on an undamped spring of stiffness `k` (unit mass) from x = 1 at rest.
fn spring(spec: &str, k: f64, policy: DtPolicy) -> ParticleWorld {
    let mut w = ParticleWorld::builder(scheme(spec), 24.0)
        .force(Box::new(Spring {
            anchor: [0.0; 3],
            stiffness: k,
            damping: 0.0,
        }))
        .build()
        .unwrap();
    w.set_dt_policy(policy, 1000, None).unwrap();
    w.particles.push(|a| match a {
        Attribute::Position => vec![1.0, 0.0, 0.0],
        _ => vec![0.0; a.width()],
    });
    w
}

fn energy(w: &ParticleWorld, k: f64) -> f64 {
    let x = w.particles.column(Attribute::Position).unwrap()[0];
    let v = w.particles.column(Attribute::Velocity).unwrap()[0];
    0.5 * v * v + 0.5 * k * x * x
}

#[test]
fn verlet_keeps_a_springs_energy_bounded_where_forward_euler_grows() {
    // ω = 12 rad/s at 24 fps: ωΔt = 0.5, 240 frames ≈ 19 periods.
    let k = 144.0;
    let e0 = 0.5 * k;
    let one = DtPolicy::FrameFraction(1.0);
    let mut verlet = spring("verlet", k, one);
    let mut euler = spring("forward-euler", k, one);
    let mut first_period = 0.0f64;
    let mut worst = 0.0f64;
    for frame in 1..=240 {
        verlet.step_frame().unwrap();
        euler.step_frame().unwrap();
        let err = (energy(&verlet, k) / e0 - 1.0).abs();
        if frame <= 13 {
            first_period = first_period.max(err);
        }
        worst = worst.max(err);
    }
    // Verlet: the energy error oscillates, O((ωΔt)²), and does not grow from period to period
    assert!(first_period > 1e-3 && first_period < 0.1, "{first_period}");
    assert!(worst <= 1.5 * first_period, "{worst} vs {first_period}");
    // Forward Euler: |1 + iωΔt|² = 1.25 per step
    let growth = energy(&euler, k) / e0;
    let expected = 1.25f64.powi(240);
    assert!(
        (growth / expected - 1.0).abs() < 1e-9,
        "{growth} vs {expected}"
    );
    // one evaluation per step plus one per frame, against forward Euler's one per step
    assert_eq!(verlet.stats.integration.v_evaluations, 480);
    assert_eq!(euler.stats.integration.v_evaluations, 240);
}

#[test]
fn verlet_stable_dt_is_the_oscillator_bound_and_holds_just_below_it() {
    // ω = 144 rad/s: ω × frame = 6. Verlet is stable for ωΔt ≤ 2: with fudge 0.9 the bound
    // gives ceil(6 / 1.8) = 4 substeps.
    let k = 144.0f64 * 144.0;
    let mut w = spring("verlet", k, DtPolicy::Stable);
    assert_eq!(w.params().fudge, 0.9);
    assert_eq!(w.substeps(), Some(4));
    for _ in 0..100 {
        w.step_frame().unwrap();
    }
    assert!(energy(&w, k) < 2.0 * 0.5 * k, "bounded at ωΔt = 1.5");
    // two substeps: ωΔt = 3 > 2, the amplitude grows every step
    let mut w = spring("verlet", k, DtPolicy::FrameFraction(0.5));
    for _ in 0..20 {
        w.step_frame().unwrap();
    }
    assert!(energy(&w, k) > 1e6 * 0.5 * k, "{}", energy(&w, k));
}

#[test]
fn splitting_methods_are_refused_where_they_do_not_apply() {
    // first-order motion (fields only): no velocity to kick
    let src = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/snow.toml"))
        .unwrap()
        .replace("scheme = \"midpoint\"", "scheme = \"verlet\"");
    let e = Scene::parse(&src, "snow.toml")
        .unwrap()
        .build(None, None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("verlet") && e.contains("no forces"), "{e}");
    assert!(!e.contains('\n') && !e.contains("  "), "{e}");
    // dt = "stable" with drag: the oscillator bound does not cover it
    let src = "[scene]\nscheme = \"verlet\"\ndt = \"stable\"\n[[force]]\nkind = \"drag\"\nk = 2\n";
    let e = Scene::parse(src, "drag.toml")
        .unwrap()
        .build(None, None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("oscillator bound") && e.contains("drag"), "{e}");
    assert!(!e.contains("  "), "{e}");
    // ... but gravity and undamped springs are fine
    let src = "[scene]\nscheme = \"leapfrog\"\ndt = \"stable\"\n[[force]]\nkind = \"spring\"\nanchor = [0, 0, 0]\nstiffness = 20736\n[[force]]\nkind = \"gravity\"\n";
    let (w, _) = Scene::parse(src, "ok.toml")
        .unwrap()
        .build(None, None)
        .unwrap();
    assert_eq!((w.scheme().id(), w.substeps()), ("verlet", Some(4)));
}

#[test]
fn adaptive_dt_lands_on_every_frame_and_counts_its_work() {
    // Dormand–Prince is exact on the projectile (degree 2): whatever steps the controller
    // takes, each frame must end exactly at its frame time for x and v to match.
    let tol = DtPolicy::Adaptive {
        rtol: 1e-6,
        atol: 1e-9,
    };
    let mut w = projectile("dormand-prince", tol);
    assert_eq!((w.substeps(), w.max_substeps_per_frame()), (None, None));
    for _ in 0..48 {
        w.step_frame().unwrap();
    }
    assert_projectile(&w, 2.0, ROUND_OFF * 10.0, "dormand-prince");
    // A spring at ω = 12 (ωΔt = 0.5 per frame): the error follows the tolerance, and a tighter
    // tolerance costs more steps.
    let k = 144.0;
    let run = |rtol: f64| {
        let mut w = spring("dormand-prince", k, DtPolicy::Adaptive { rtol, atol: rtol });
        for _ in 0..48 {
            w.step_frame().unwrap();
        }
        let x = w.particles.column(Attribute::Position).unwrap()[0];
        ((x - 24.0f64.cos()).abs(), w.stats.integration)
    };
    let (loose, s_loose) = run(1e-4);
    let (tight, s_tight) = run(1e-9);
    assert!(tight < 1e-6 && tight < loose, "{tight} vs {loose}");
    assert!(s_tight.steps > s_loose.steps, "{s_tight:?} vs {s_loose:?}");
    // FSAL: 6 new evaluations per attempt, rejected ones included; the first stage of each
    // frame (a new state) and the starting-step estimate's 2 once per run
    let attempts = s_tight.steps + s_tight.rejected_steps;
    assert_eq!(s_tight.v_evaluations, 6 * attempts + 48 + 2, "{s_tight:?}");
}

#[test]
fn adaptive_dt_has_a_step_cap_and_needs_an_error_estimate() {
    let mut w = spring(
        "dormand-prince",
        144.0,
        DtPolicy::Adaptive {
            rtol: 1e-12,
            atol: 1e-14,
        },
    );
    let p = w.params().with_max_steps(3);
    w.set_params(p).unwrap();
    let e = w.step_frame().unwrap_err();
    assert!(
        matches!(
            e,
            ParticleError::Step {
                source: StepError::StepCapReached { .. },
                ..
            }
        ),
        "{e}"
    );
    assert!(!e.to_string().contains('\n'), "{e}");
    // rk4 has no embedded weights
    let src = "[scene]\ndt = \"adaptive\"\n[[force]]\nkind = \"gravity\"\n";
    let e = Scene::parse(src, "a.toml")
        .unwrap()
        .build(None, None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("rk4") && e.contains("error estimate"), "{e}");
    assert!(!e.contains("  "), "{e}");
    // the pair runs
    let src = src.replace("[scene]\n", "[scene]\nscheme = \"bogacki-shampine\"\n");
    Scene::parse(&src, "a.toml")
        .unwrap()
        .build(None, None)
        .unwrap();
}

#[test]
fn scene_tolerances_are_checked_and_named() {
    let bad = [
        ("dt = \"adaptive\"\nrtol = 1", "rtol", "[0, 1)"),
        ("dt = \"adaptive\"\nrtol = -1e-3", "rtol", "[0, 1)"),
        ("dt = \"adaptive\"\natol = 0", "atol", "> 0"),
        ("dt = \"adaptive\"\natol = \"nan\"", "atol", ""),
        ("rtol = 1e-3", "rtol", "dt = \"adaptive\""),
        ("dt = \"stable\"\natol = 1e-3", "atol", "dt = \"adaptive\""),
    ];
    for (lines, key, says) in bad {
        let src = format!("[scene]\nscheme = \"dormand-prince\"\n{lines}\n");
        let e = Scene::parse(&src, "t.toml").unwrap_err();
        let text = e.to_string();
        assert!(text.contains(&format!("key `{key}`")), "{lines}: {text}");
        assert!(text.contains(says), "{lines}: {text}");
        assert!(!text.contains('\n'), "{text}");
    }
    let src = "[scene]\nscheme = \"dormand-prince\"\ndt = \"adaptive\"\nrtol = 1e-5\natol = 1e-8\n";
    let s = Scene::parse(src, "t.toml").unwrap();
    assert_eq!(
        s.dt_policy(),
        DtPolicy::Adaptive {
            rtol: 1e-5,
            atol: 1e-8
        }
    );
}
