//! The cost of `stability-plot info`'s analysis: the whole catalogue (issue #15: under 50 ms)
//! and many-stage explicit tableaux (issue #14: 100 stages under 1 s, 400 under 10 s), with
//! one RK4 analysis as the in-process baseline the others are reported against.
//!
//! Run: `cargo bench --bench analysis -- --warm-up-time 1 --measurement-time 2`

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use stepwise::analysis::analyze;
use stepwise::scheme::exact::Exact;
use stepwise::scheme::{ButcherTableau, Scheme, catalogue, rk4};

/// Ketcheson's optimal s-stage second-order SSP method: `a_ij = 1/(s−1)` below the diagonal,
/// `b_i = 1/s`, entries exact.
fn ssp_s2(s: usize) -> Scheme {
    let a = (0..s)
        .map(|i| {
            (0..s)
                .map(|j| {
                    if j < i {
                        Exact::frac(1, s as i64 - 1)
                    } else {
                        Exact::zero()
                    }
                })
                .collect()
        })
        .collect();
    let b = vec![Exact::frac(1, s as i64); s];
    let t = ButcherTableau::from_exact(a, b, None).expect("a valid tableau");
    Scheme::new(format!("ssp{s}-2"), "SSP(s,2)", "many-stage benchmark", t)
}

fn bench(c: &mut Criterion) {
    let base = rk4();
    c.bench_function("analyze/rk4 (baseline)", |b| {
        b.iter(|| analyze(black_box(&base), &[], 0.9).unwrap())
    });
    let all = catalogue();
    c.bench_function("analyze/catalogue, one scheme after another", |b| {
        b.iter(|| {
            for s in &all {
                black_box(analyze(s, &[], 0.9).unwrap());
            }
        })
    });
    c.bench_function("analyze/catalogue in parallel (info --scheme all)", |b| {
        b.iter(|| black_box(stepwise::analysis::analyze_all(&all, &[], 0.9, false).unwrap()))
    });
    let mut group = c.benchmark_group("analyze/many-stage");
    group.sample_size(10);
    // 40 stages was slower than 100 (the exact SSP check by dense rational Gauss–Jordan ran
    // only up to 40 stages). `cargo bench` passes `--bench`; `cargo test --benches` runs each
    // bench once in the test profile, where 400 stages takes tens of seconds: it is skipped
    // there and measured only by `cargo bench`.
    let bench_mode = std::env::args().any(|a| a == "--bench");
    let sizes: &[usize] = if bench_mode {
        &[32, 40, 100, 400]
    } else {
        &[32, 40, 100]
    };
    for &s in sizes {
        let scheme = ssp_s2(s);
        group.bench_with_input(BenchmarkId::from_parameter(s), &scheme, |b, scheme| {
            b.iter(|| analyze(black_box(scheme), &[], 0.9).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
