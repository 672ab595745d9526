//! The adaptive study (issue #11 item 4, `study::adaptive`): its runs count what they do, its searches find what
//! they claim, its references are tight, and its command and figure behave.

use crate::common::{run_cli, stderr, stdout};
use stepwise::study::adaptive::{
    AdaptiveStudy, Approach, BISECTIONS, FPS, OdeCase, SceneCase, Setting, StudyCase,
    best_constant, best_stable, rk4_richardson,
};

#[test]
fn a_constant_run_takes_m_steps_per_frame_and_its_error_is_the_analytic_one() {
    let case = OdeCase::new("decay", 1.0).unwrap();
    assert_eq!(case.frames(), 24);
    let rk4 = case.run(
        &stepwise::scheme::rk4(),
        Setting::Constant { steps_per_frame: 3 },
    );
    assert_eq!(rk4.steps, 72);
    assert_eq!(rk4.v_evaluations, 4 * 72);
    assert_eq!((rk4.jacobian_evaluations, rk4.rejected), (0, 0));
    // independent: Forward Euler's x_k = (1 − h)^{3k}, error max_k |x_k − e^{−t_k}| (scale 1)
    let fe = case.run(
        &stepwise::scheme::forward_euler(),
        Setting::Constant { steps_per_frame: 3 },
    );
    let h = 1.0 / FPS / 3.0;
    let expected = (1..=24)
        .map(|k| ((1.0 - h).powi(3 * k) - (-(k as f64) / FPS).exp()).abs())
        .fold(0.0, f64::max);
    assert!(
        (fe.error - expected).abs() <= 1e-9 * expected,
        "{} vs {expected}",
        fe.error
    );
    assert_eq!(fe.v_evaluations, 72);
}

#[test]
fn the_constant_search_finds_the_smallest_steps_per_frame() {
    // Forward Euler on x' = −x: error at frame k is |(1 − h)^{km} − e^{−t_k}|, decreasing in m.
    let case = OdeCase::new("decay", 1.0).unwrap();
    let fe = stepwise::scheme::forward_euler();
    for target in [1e-2, 1e-3, 6e-4] {
        let error = |m: u64| {
            let h = 1.0 / FPS / m as f64;
            (1..=24)
                .map(|k| ((1.0 - h).powi(k * m as i32) - (-(k as f64) / FPS).exp()).abs())
                .fold(0.0, f64::max)
        };
        let smallest = (1..).find(|&m| error(m) <= target).unwrap();
        assert!(smallest <= 1 << BISECTIONS, "bisection resolves it exactly");
        let best = best_constant(&case, &fe, target).unwrap();
        assert_eq!(
            best.setting,
            Setting::Constant {
                steps_per_frame: smallest
            },
            "target {target}"
        );
        assert!(best.error <= target && best.v_evaluations == 24 * smallest);
    }
    // a target the cap forbids: not reached, and the search stops at the cap
    let capped = OdeCase::new("decay", 1.0).unwrap().with_max_steps(1000);
    assert!(best_constant(&capped, &fe, 1e-9).is_none());
}

#[test]
fn the_stable_policy_counts_its_estimate_and_the_fudge_search_stops_when_every_dt_is_stable() {
    // RK4 on the stiff spring (ω = 100): Δt ≈ 0.9 · 2.83/100 ≈ 0.025 < frame, one v-evaluation
    // and one Jacobian per step for the estimate.
    let case = OdeCase::new("spring", 1.0).unwrap();
    let run = case.run(&stepwise::scheme::rk4(), Setting::Stable { fudge: 0.9 });
    assert!(run.failure.is_none(), "{:?}", run.failure);
    assert!(run.steps >= 2 * 24, "{} steps", run.steps);
    assert_eq!(run.v_evaluations, 5 * run.steps);
    assert_eq!(run.jacobian_evaluations, run.steps);
    assert!(!run.unbounded);
    // Forward Euler has no stable Δt on ±100i: a failure, never reached
    let fe = case.run(
        &stepwise::scheme::forward_euler(),
        Setting::Stable { fudge: 0.9 },
    );
    assert!(fe.failure.is_some() && !fe.reaches(1.0));
    // Backward Euler on decay: every Δt stable, one step per frame, fudge irrelevant
    let decay = OdeCase::new("decay", 1.0).unwrap();
    let be = stepwise::scheme::backward_euler();
    let run = decay.run(&be, Setting::Stable { fudge: 0.9 });
    assert!(run.unbounded && run.steps == 24);
    assert!(best_stable(&decay, &be, 1e-9).is_none());
    // RK4 on the spring reaches 1e-3 at some fudge ≤ 0.9, and a larger one on the ladder fails
    let best = best_stable(&case, &stepwise::scheme::rk4(), 1e-6).unwrap();
    let Setting::Stable { fudge } = best.setting else {
        panic!()
    };
    assert!(best.error <= 1e-6 && fudge <= 0.9);
    if fudge < 0.9 {
        let looser = case.run(
            &stepwise::scheme::rk4(),
            Setting::Stable {
                fudge: (fudge * 2.0).min(0.9),
            },
        );
        assert!(!looser.reaches(1e-6), "{looser:?}");
    }
}

#[test]
fn the_stiff_references_agree_with_finer_ones_and_the_published_value() {
    // Van der Pol μ = 1000 over [0, 3]: the reference against one at half the step.
    let case = OdeCase::new("van-der-pol:mu=1000", 3.0).unwrap();
    let times: Vec<f64> = (1..=case.frames()).map(|k| k as f64 / FPS).collect();
    let p = case.problem();
    let finer = rk4_richardson(p, &p.initial_state(), &times, 2.0 * 65536.0).unwrap();
    let d = case.error_of(&finer);
    assert!(d < 1e-9, "Van der Pol reference differs by {d:e}");
    // Robertson to t = 40: the published value (Hairer & Wanner II, §IV.10)
    let rob = OdeCase::new("robertson", 40.0).unwrap();
    let (t, published) = rob.problem().reference().unwrap();
    assert_eq!(rob.frames() as f64, t * FPS);
    let last = rob.reference().last().unwrap();
    for (i, (a, b)) in last.iter().zip(&published).enumerate() {
        assert!(
            (a - b).abs() <= 1e-9 * b.abs(),
            "y{} = {a} vs published {b}",
            i + 1
        );
    }
}

#[test]
fn the_campfire_runs_count_and_converge() {
    let case = SceneCase::campfire().unwrap();
    assert_eq!(case.frames(), 48);
    assert!(case.reference_counts().iter().all(|&n| n > 0));
    let rk4 = stepwise::scheme::rk4();
    let one = case.run(&rk4, Setting::Constant { steps_per_frame: 1 });
    let two = case.run(&rk4, Setting::Constant { steps_per_frame: 2 });
    assert_eq!((one.steps, two.steps), (48, 96));
    assert_eq!((one.v_evaluations, two.v_evaluations), (4 * 48, 4 * 96));
    // fourth order: halving Δt divides the error by about 16
    assert!(
        one.error > 8.0 * two.error && two.error > 0.0,
        "{one:?} {two:?}"
    );
    // the cap: more substeps than allowed is a failure naming it
    let capped = case.clone().with_max_substeps(4);
    let r = capped.run(&rk4, Setting::Constant { steps_per_frame: 8 });
    assert!(r.failure.unwrap().contains("at most 4 substeps per frame"));
    // (c): the world's error-based Δt; a tighter tolerance costs more and errs less
    let dp = stepwise::scheme::dormand_prince();
    let adaptive = |rtol: f64| case.run(&dp, Setting::Adaptive { rtol, atol: rtol });
    let (loose, tight) = (adaptive(1e-3), adaptive(1e-6));
    assert!(
        loose.failure.is_none() && tight.failure.is_none(),
        "{loose:?} {tight:?}"
    );
    assert!(tight.error < loose.error, "{loose:?} {tight:?}");
    assert!(tight.steps > loose.steps && tight.v_evaluations > loose.v_evaluations);
    // FSAL: 6 new evaluations per attempt, the first stage of each frame (a new state: births)
    // and the starting step's 2 once
    let attempts = tight.steps + tight.rejected;
    assert_eq!(tight.v_evaluations, 6 * attempts + 48 + 2, "{tight:?}");
    // the step cap of an adaptive run is the substep cap: a failure naming it
    let r = capped.run(
        &dp,
        Setting::Adaptive {
            rtol: 1e-9,
            atol: 1e-9,
        },
    );
    assert!(
        r.failure.as_deref().is_some_and(|f| f.contains("step cap")),
        "{r:?}"
    );
}

#[test]
fn the_study_picks_a_winner_from_the_runs_it_reports() {
    let study = AdaptiveStudy::default()
        .with_problems(&["decay", "rotation"])
        .unwrap()
        .with_targets(&[1e-3]);
    let report = study.run().unwrap();
    assert_eq!(report.results.len(), 2);
    for r in &report.results {
        let w = r.winner.expect("someone reaches 1e-3");
        let best = r.approach(w).unwrap().best().unwrap().v_evaluations;
        for a in r.approaches.iter().filter(|a| a.measured) {
            for run in &a.per_scheme {
                assert!(run.reaches(1e-3), "{run:?}");
                assert!(run.v_evaluations >= best);
            }
        }
        for (a, ratio) in &r.ratios {
            let other = r.approach(*a).unwrap().best().unwrap().v_evaluations;
            assert!((ratio - other as f64 / best as f64).abs() < 1e-12 && *ratio >= 1.0);
        }
        // one step per frame is the least anyone can do: ≥ frames v-evaluations
        assert!(best >= r.frames as u64);
        assert!(r.verdict().contains("wins"));
    }
    // deterministic: the same report again
    assert_eq!(study.run().unwrap(), report);
    let _ = Approach::ALL;
}

#[test]
fn the_command_prints_json_and_refuses_bad_input() {
    let out = run_cli(&[
        "adaptive",
        "--problem",
        "decay",
        "--target-error",
        "1e-3",
        "--json",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_str(&stdout(&out)).unwrap();
    assert_eq!(v["results"][0]["problem"], "decay");
    assert_eq!(v["results"][0]["frames"], 24);
    assert!(v["results"][0]["approaches"][0]["per_scheme"].is_array());
    for (args, needle) in [
        (&["adaptive", "--target-error", "0"][..], "target error"),
        (&["adaptive", "--target-error", "2"][..], "target error"),
        (&["adaptive", "--target-error", "nan"][..], "target error"),
        (&["adaptive", "--problem", "lorenz"][..], "unknown problem"),
        (
            &[
                "adaptive",
                "--target-error",
                "1e-1",
                "--target-error",
                "1e-2",
                "--target-error",
                "1e-3",
                "--target-error",
                "1e-4",
                "--target-error",
                "1e-5",
            ][..],
            "at most 4",
        ),
    ] {
        let out = run_cli(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", stderr(&out));
        assert!(stdout(&out).is_empty());
        let e = stderr(&out);
        assert!(e.to_lowercase().contains(needle), "{args:?}: {e}");
        assert_eq!(e.trim().lines().count(), 1, "{e}");
    }
}

/// The claims of the book's chapter "When is adaptivity worth it?", checked against the
/// verdict lines of the generated study output it quotes (kept fresh by
/// `generated_book_outputs_are_fresh`).
#[test]
fn the_chapters_claims_hold_for_the_generated_study() {
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("book/src/generated/adaptive-study.txt"),
    )
    .unwrap();
    let verdict = |problem: &str, target: &str| -> String {
        let head = format!("{problem}, target {target}: ");
        text.lines()
            .find(|l| l.starts_with(&head))
            .unwrap_or_else(|| panic!("no verdict for {head}"))
            .to_string()
    };
    assert!(verdict("van-der-pol:mu=1", "1e-3").contains(": constant Δt wins"));
    for target in ["1e-3", "1e-6"] {
        for p in ["decay", "rotation", "vortex", "campfire"] {
            let v = verdict(p, target);
            assert!(v.contains(": constant Δt wins"), "{v}");
        }
        for p in ["van-der-pol:mu=1000", "robertson"] {
            let v = verdict(p, target);
            assert!(v.contains(": adaptive wins"), "{v}");
        }
    }
    // the stability-based Δt wins only narrowly: every ratio of such a verdict below 1.1
    for l in text
        .lines()
        .filter(|l| l.contains(": stable Δt × fudge wins"))
    {
        for part in l.split("; ").skip(1) {
            if let Some((r, _)) = part.split_once("× cheaper") {
                assert!(r.trim().parse::<f64>().unwrap() < 1.1, "{l}");
            }
        }
    }
}
