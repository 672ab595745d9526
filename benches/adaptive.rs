//! The whole adaptive study (`stability-plot adaptive`, issue #11 item 4: under 10 s on this
//! machine), timed end to end, against a baseline in the same run: 10⁶ RK4 steps on decay
//! through the same controller. Prints each problem's time too.
//!
//! Run: `cargo bench --bench adaptive` (three repeats, the median reported).

use std::time::Instant;
use stepwise::integrate::{DtPolicy, StepParams, Stepper};
use stepwise::study::adaptive::{AdaptiveStudy, PROBLEMS};
use stepwise::study::problems::Problem;

fn seconds(f: impl FnOnce()) -> f64 {
    let start = Instant::now();
    f();
    start.elapsed().as_secs_f64()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    // `cargo bench` passes `--bench`; `cargo test --benches` runs it once as a smoke test.
    let repeats = if std::env::args().any(|a| a == "--bench") {
        3
    } else {
        1
    };
    let baseline = median(
        (0..repeats)
            .map(|_| {
                seconds(|| {
                    let p = Problem::by_name("decay").unwrap();
                    let mut st =
                        Stepper::new(&stepwise::scheme::rk4(), StepParams::default()).unwrap();
                    let mut x = p.initial_state();
                    st.run_frames(
                        &p,
                        0.0,
                        &mut x,
                        1.0,
                        1,
                        DtPolicy::Constant(1e-6),
                        |_, _, _| {},
                    )
                    .unwrap();
                    std::hint::black_box(&x);
                })
            })
            .collect(),
    );
    let mut whole = Vec::new();
    let mut evaluations = 0;
    for _ in 0..repeats {
        whole.push(seconds(|| {
            let r = AdaptiveStudy::default().run().unwrap();
            evaluations = r.study_v_evaluations;
        }));
    }
    let t = median(whole.clone());
    println!(
        "adaptive study (7 problems × 2 targets): median {t:.3} s of {repeats} (min {:.3}, max {:.3}); {evaluations} v-evaluations in its runs",
        whole.iter().copied().fold(f64::INFINITY, f64::min),
        whole.iter().copied().fold(0.0, f64::max),
    );
    println!(
        "baseline 1e6 RK4 steps on decay: {baseline:.3} s; study / baseline = {:.1}",
        t / baseline
    );
    for (spec, _) in PROBLEMS {
        let s = seconds(|| {
            AdaptiveStudy::default()
                .with_problems(&[spec])
                .unwrap()
                .run()
                .unwrap();
        });
        println!("  {spec:<22} {s:.3} s (alone)");
    }
    println!("under 10 s: {}", if t < 10.0 { "yes" } else { "NO" });
}
