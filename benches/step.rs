//! One step of each scheme on a 10⁶-unknown linear system, with hand-written slice loops doing
//! the same arithmetic in the same group (the issue asks the generic explicit step to run at
//! ≥ 70% of them), and a 10⁵-particle block-diagonal implicit step.
//!
//! Run: `cargo bench --bench step -- --warm-up-time 1 --measurement-time 3`. It first prints
//! the hand/generic ratios of Forward Euler and RK4 from alternated rounds (one run, the same
//! machine load for both); `cargo bench --bench step -- alternated` prints only those.

use criterion::{BatchSize, BenchmarkId, Criterion, criterion_group};
use nalgebra::DMatrix;
use std::hint::black_box;
use stepwise::integrate::{StepParams, Stepper, System};
use stepwise::scheme;

const N: usize = 1_000_000;
const PARTICLES: usize = 100_000;

/// A seeded, portable pseudo-random sequence in [0, 1) (64-bit LCG, Knuth's constants).
fn seeded(n: usize, seed: u64) -> Vec<f64> {
    let mut s = seed;
    (0..n)
        .map(|_| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        })
        .collect()
}

/// `dx/dt = D x`, D the 1-D diffusion stencil `(x_{i−1} − 2x_i + x_{i+1})` (zero boundary).
struct Diffusion {
    n: usize,
}

impl System for Diffusion {
    fn dim(&self) -> usize {
        self.n
    }
    #[inline]
    fn velocity(&self, _t: f64, x: &[f64], out: &mut [f64]) {
        let n = self.n;
        let (x, out) = (&x[..n], &mut out[..n]);
        out[0] = -2.0 * x[0] + x[1];
        for i in 1..n - 1 {
            out[i] = x[i - 1] - 2.0 * x[i] + x[i + 1];
        }
        out[n - 1] = x[n - 2] - 2.0 * x[n - 1];
    }
}

/// `dx_i/dt = λ_i x_i` with seeded rates in [−10, −0.1]: a 10⁶-unknown linear system whose
/// Jacobian is diagonal (blocks of 1), so implicit schemes can step it too.
struct Diagonal {
    lambda: Vec<f64>,
}

impl System for Diagonal {
    fn dim(&self) -> usize {
        self.lambda.len()
    }
    fn velocity(&self, _t: f64, x: &[f64], out: &mut [f64]) {
        for ((o, x), l) in out.iter_mut().zip(x).zip(&self.lambda) {
            *o = l * x;
        }
    }
    fn jacobian_block_size(&self) -> Option<usize> {
        Some(1)
    }
    fn block_jacobian(&self, _t: f64, _x: &[f64], blocks: &mut [f64]) -> bool {
        blocks.copy_from_slice(&self.lambda);
        true
    }
}

/// 10⁵ independent particles in 3-D with a nonlinear drag: `dx/dt = −c x |x|` per component
/// triple (blocks of 3, Jacobian by finite differences over the blocks).
struct Particles {
    c: Vec<f64>,
}

impl System for Particles {
    fn dim(&self) -> usize {
        3 * self.c.len()
    }
    fn velocity(&self, _t: f64, x: &[f64], out: &mut [f64]) {
        for ((o, p), c) in out.chunks_exact_mut(3).zip(x.chunks_exact(3)).zip(&self.c) {
            let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
            o[0] = -c * r * p[0];
            o[1] = -c * r * p[1];
            o[2] = -c * r * p[2];
        }
    }
    fn jacobian(&self, _t: f64, _x: &[f64], _jac: &mut DMatrix<f64>) -> bool {
        false
    }
    fn jacobian_block_size(&self) -> Option<usize> {
        Some(3)
    }
}

/// Forward Euler by hand: `k = v(x)`, `x += Δt k`.
fn hand_forward_euler(sys: &Diffusion, x: &mut [f64], k: &mut [f64], dt: f64) {
    sys.velocity(0.0, x, k);
    for (x, k) in x.iter_mut().zip(k.iter()) {
        *x += dt * k;
    }
}

/// Classic RK4 by hand over plain slices, stage combinations fused.
fn hand_rk4(sys: &Diffusion, x: &mut [f64], k: &mut [Vec<f64>; 4], y: &mut [f64], dt: f64) {
    let [k1, k2, k3, k4] = k;
    sys.velocity(0.0, x, k1);
    for ((y, x), k) in y.iter_mut().zip(x.iter()).zip(k1.iter()) {
        *y = x + 0.5 * dt * k;
    }
    sys.velocity(0.5 * dt, y, k2);
    for ((y, x), k) in y.iter_mut().zip(x.iter()).zip(k2.iter()) {
        *y = x + 0.5 * dt * k;
    }
    sys.velocity(0.5 * dt, y, k3);
    for ((y, x), k) in y.iter_mut().zip(x.iter()).zip(k3.iter()) {
        *y = x + dt * k;
    }
    sys.velocity(dt, y, k4);
    let (a, b) = (dt / 6.0, dt / 3.0);
    for i in 0..x.len() {
        x[i] += a * k1[i] + b * k2[i] + b * k3[i] + a * k4[i];
    }
}

fn explicit(c: &mut Criterion) {
    let sys = Diffusion { n: N };
    let x0 = seeded(N, 0);
    let dt = 0.1; // inside every explicit scheme's stability limit for |λ| ≤ 4
    let mut g = c.benchmark_group("explicit step, 10^6 unknowns");
    g.sample_size(20);
    {
        let mut x = x0.clone();
        let mut k = vec![0.0; N];
        g.bench_function("forward-euler (hand-written)", |b| {
            b.iter(|| hand_forward_euler(&sys, black_box(&mut x), &mut k, dt))
        });
    }
    {
        let mut x = x0.clone();
        let mut k = [vec![0.0; N], vec![0.0; N], vec![0.0; N], vec![0.0; N]];
        let mut y = vec![0.0; N];
        g.bench_function("rk4 (hand-written)", |b| {
            b.iter(|| hand_rk4(&sys, black_box(&mut x), &mut k, &mut y, dt))
        });
    }
    for s in scheme::catalogue().into_iter().filter(|s| s.is_explicit()) {
        let mut st = Stepper::new(&s, StepParams::default()).unwrap();
        let mut x = x0.clone();
        let mut t = 0.0;
        g.bench_function(BenchmarkId::new("generic", s.id()), |b| {
            b.iter(|| st.step(&sys, &mut t, black_box(&mut x), dt).unwrap())
        });
    }
    g.finish();
}

fn implicit(c: &mut Criterion) {
    let mut g = c.benchmark_group("implicit step");
    g.sample_size(10);
    let lambda: Vec<f64> = seeded(N, 1).iter().map(|u| -0.1 - 9.9 * u).collect();
    let diag = Diagonal { lambda };
    let x0 = seeded(N, 2);
    for s in scheme::catalogue().into_iter().filter(|s| !s.is_explicit()) {
        let mut st = Stepper::new(&s, StepParams::default()).unwrap();
        // each sample starts from the same state (repeated steps would decay into subnormals)
        g.bench_function(BenchmarkId::new("10^6 diagonal linear", s.id()), |b| {
            b.iter_batched_ref(
                || x0.clone(),
                |x| st.step(&diag, &mut 0.0, black_box(x), 0.5).unwrap(),
                BatchSize::LargeInput,
            )
        });
    }
    let parts = Particles {
        c: seeded(PARTICLES, 3).iter().map(|u| 1.0 + u).collect(),
    };
    let p0: Vec<f64> = seeded(3 * PARTICLES, 4)
        .iter()
        .map(|u| 2.0 * u - 1.0)
        .collect();
    for s in [scheme::backward_euler(), scheme::sdirk2()] {
        let mut st = Stepper::new(&s, StepParams::default()).unwrap();
        g.bench_function(
            BenchmarkId::new("10^5 particles, 3x3 blocks", s.id()),
            |b| {
                b.iter_batched_ref(
                    || p0.clone(),
                    |x| st.step(&parts, &mut 0.0, black_box(x), 0.1).unwrap(),
                    BatchSize::LargeInput,
                )
            },
        );
    }
    g.finish();
}

/// The stability-based Δt per step (issue: ≈ 0.35 ms per step with root finding every step;
/// keep it under 50 µs): one step of RK4 on rotation at ω = 10³ with `DtPolicy::Stable`.
fn stable_dt(c: &mut Criterion) {
    use stepwise::integrate::DtPolicy;
    use stepwise::study::problems::Problem;
    let p = Problem::by_name("rotation:omega=1e3").unwrap();
    let mut g = c.benchmark_group("stable dt");
    let mut st = Stepper::new(&scheme::rk4(), StepParams::default()).unwrap();
    let mut x = p.initial_state();
    let mut t = 0.0;
    g.bench_function("rk4 rotation omega=1e3, one step", |b| {
        b.iter(|| {
            // one frame of exactly one stable step's length
            let dt = match st.stable_dt(&p, t, &x).unwrap() {
                stepwise::analysis::StableDt::Finite { recommended, .. } => recommended,
                _ => unreachable!(),
            };
            let end = t + dt;
            st.advance_to(&p, &mut t, black_box(&mut x), end, dt, DtPolicy::Stable)
                .unwrap()
        })
    });
    g.finish();
}

/// The ratio from one run: rounds of `STEPS` hand-written Forward Euler steps and
/// `STEPS` generic ones, alternated so that both see the same machine load; the ratio of the
/// median round times (hand / generic: ≥ 0.70 asked for) is printed, for RK4 too. Both
/// contestants start from the same state; Forward Euler's must end on the same bits.
fn alternated(quick: bool) {
    const STEPS: usize = 10;
    let (n, rounds) = if quick { (1000, 1) } else { (N, 15) };
    let sys = Diffusion { n };
    let x0 = seeded(n, 0);
    let dt = 0.1;
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let time = |f: &mut dyn FnMut()| {
        let start = std::time::Instant::now();
        f();
        start.elapsed().as_secs_f64()
    };
    for s in [scheme::forward_euler(), scheme::rk4()] {
        let mut st = Stepper::new(&s, StepParams::default()).unwrap();
        let (mut xh, mut xg, mut t) = (x0.clone(), x0.clone(), 0.0);
        let mut k = [vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]];
        let mut y = vec![0.0; n];
        let (mut hand, mut generic) = (Vec::new(), Vec::new());
        for _ in 0..rounds {
            hand.push(time(&mut || {
                for _ in 0..STEPS {
                    if s.id() == "forward-euler" {
                        hand_forward_euler(&sys, black_box(&mut xh), &mut k[0], dt);
                    } else {
                        hand_rk4(&sys, black_box(&mut xh), &mut k, &mut y, dt);
                    }
                }
            }));
            generic.push(time(&mut || {
                for _ in 0..STEPS {
                    st.step(&sys, &mut t, black_box(&mut xg), dt).unwrap();
                }
            }));
        }
        if s.id() == "forward-euler" {
            // the same arithmetic in the same order
            assert!(xh.iter().zip(&xg).all(|(a, b)| a.to_bits() == b.to_bits()));
        }
        let (h, g) = (median(hand), median(generic));
        println!(
            "alternated, {n} unknowns, {rounds} rounds of {STEPS} steps: {} hand-written {:.3} ms/step, generic {:.3} ms/step, hand/generic = {:.2}",
            s.id(),
            1e3 * h / STEPS as f64,
            1e3 * g / STEPS as f64,
            h / g
        );
    }
}

criterion_group!(benches, explicit, implicit, stable_dt);

fn main() {
    // `cargo bench` passes `--bench`; `cargo test --benches` runs this without: one small round
    alternated(!std::env::args().any(|a| a == "--bench"));
    benches();
    Criterion::default().configure_from_args().final_summary();
}
