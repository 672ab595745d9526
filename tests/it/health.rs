//! Particle health: diverging runs warn (exit 0), NaN particles are removed and counted, and
//! healthy runs stay silent.

use std::process::Command;
use stepwise::particles::{Attribute, Scene, simulate};

fn scene_path(name: &str) -> String {
    format!("{}/scenes/{name}", env!("CARGO_MANIFEST_DIR"))
}

fn particles(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_particles"))
        .args(args)
        .output()
        .expect("the binary runs")
}

#[test]
fn forward_euler_on_stiff_drag_warns_of_divergence_and_exits_0() {
    let o = particles(&[&scene_path("stiff-drag.toml")]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    let warning = err
        .lines()
        .find(|l| l.starts_with("warning: the run is diverging"))
        .unwrap_or_else(|| panic!("no divergence warning in {err:?}"));
    assert!(warning.contains("forward-euler"), "{warning}");
    // |1 + λΔt| = |1 − 100/24| = 3.1667 per frame, read off the farthest particle.
    assert!(warning.contains("×3.167 per frame"), "{warning}");
    assert!(
        !String::from_utf8_lossy(&o.stdout).is_empty(),
        "the summary still prints"
    );
}

#[test]
fn stable_runs_and_every_shipped_scene_do_not_warn() {
    let stiff = scene_path("stiff-drag.toml");
    let mut runs = vec![vec![
        stiff.clone(),
        "--scheme".into(),
        "backward-euler".into(),
    ]];
    for s in ["campfire", "fountain", "rain", "snow", "smoke"] {
        runs.push(vec![scene_path(&format!("{s}.toml"))]);
    }
    for args in runs {
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = particles(&a);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{a:?}: {err}");
        assert!(!err.contains("warning"), "{a:?}: {err}");
    }
}

#[test]
fn nan_particles_are_removed_and_counted_and_the_run_goes_on() {
    let src = std::fs::read_to_string(scene_path("campfire.toml")).unwrap();
    let scene = Scene::parse(&src, "campfire.toml").unwrap();
    let run = |poison: bool| {
        let (mut w, _) = scene.build(None, None).unwrap();
        for k in 0..3 {
            let bad = poison && k == 1;
            w.particles.push(|a| match a {
                Attribute::Position if bad => vec![f64::NAN, 0.5, 0.0],
                Attribute::Position => vec![0.1 * f64::from(k), 0.2, 0.0],
                Attribute::Temperature => vec![1500.0],
                _ => vec![0.0; a.width()],
            });
        }
        let sim = simulate(&mut w, 24, false).unwrap();
        (sim, w)
    };
    let (clean, _) = run(false);
    let (sick, w) = run(true);
    assert_eq!(clean.removed_non_finite, 0);
    assert_eq!(sick.removed_non_finite, 1);
    // Every remaining particle is finite, and the others moved exactly as without the NaN one.
    let pos = w.particles.column(Attribute::Position).unwrap();
    assert!(pos.iter().all(|v| v.is_finite()));
    let first = |s: &stepwise::particles::Simulation, id: u64| {
        let f = &s.frames[23];
        let i = f.ids().iter().position(|&j| j == id).unwrap();
        f.column(Attribute::Position).unwrap()[3 * i..3 * i + 3].to_vec()
    };
    assert_eq!(first(&clean, 0), first(&sick, 0));
    assert_eq!(first(&clean, 2), first(&sick, 2));
    let d = stepwise::particles::health::diagnose(&sick, [-1.0, 1.0, 0.0, 2.0]);
    assert_eq!(d.removed_non_finite, 1);
    assert!(d.warnings("rk4", 0.1)[0].contains("1 particle(s) had a non-finite state"));
}
