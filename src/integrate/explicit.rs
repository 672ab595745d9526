//! Explicit Runge–Kutta driven by the tableau, and the Shu–Osher path.
//!
//! Butcher form: `Y_i = x_n + Δt Σ_{j<i} a_ij K_j`, `K_i = v(Y_i, t_n + c_i Δt)`,
//! `x_{n+1} = x_n + Δt Σ_i b_i K_i`.
//! Shu–Osher form (TVD-RK3 as the lecture writes it): `y_0 = x_n`,
//! `y_i = Σ_{j<i} (α_ij y_j + Δt β_ij v(y_j))`, `x_{n+1} = y_s`.
//!
//! Every linear combination is one fused pass over memory for up to four terms (zero
//! coefficients skipped), which is what keeps the generic step close to a hand-written loop.

use super::{Stats, System};
use crate::scheme::{ButcherTableau, ShuOsher};

/// `out = Σ c_j t_j` over `terms`, fused four terms per pass.
pub(super) fn lincomb<'a>(out: &mut [f64], terms: impl IntoIterator<Item = (f64, &'a [f64])>) {
    let mut it = terms.into_iter();
    let mut first = true;
    loop {
        let mut g: [(f64, &[f64]); 4] = [(0.0, &[]); 4];
        let mut len = 0;
        while len < 4 {
            match it.next() {
                Some(t) => {
                    g[len] = t;
                    len += 1;
                }
                None => break,
            }
        }
        if len == 0 {
            if first {
                out.fill(0.0);
            }
            return;
        }
        let n = out.len();
        if first {
            match len {
                1 => {
                    let (a, x) = (g[0].0, &g[0].1[..n]);
                    for i in 0..n {
                        out[i] = a * x[i];
                    }
                }
                2 => {
                    let (a, x, b, y) = (g[0].0, &g[0].1[..n], g[1].0, &g[1].1[..n]);
                    for i in 0..n {
                        out[i] = a * x[i] + b * y[i];
                    }
                }
                3 => {
                    let (a, x, b, y) = (g[0].0, &g[0].1[..n], g[1].0, &g[1].1[..n]);
                    let (c, z) = (g[2].0, &g[2].1[..n]);
                    for i in 0..n {
                        out[i] = a * x[i] + b * y[i] + c * z[i];
                    }
                }
                _ => {
                    let (a, x, b, y) = (g[0].0, &g[0].1[..n], g[1].0, &g[1].1[..n]);
                    let (c, z, d, w) = (g[2].0, &g[2].1[..n], g[3].0, &g[3].1[..n]);
                    for i in 0..n {
                        out[i] = a * x[i] + b * y[i] + c * z[i] + d * w[i];
                    }
                }
            }
        } else {
            for &(a, x) in &g[..len] {
                let x = &x[..n];
                for i in 0..n {
                    out[i] += a * x[i];
                }
            }
        }
        first = false;
        if len < 4 {
            return;
        }
    }
}

/// True when every entry is finite (vectorisable: `v · 0` is NaN exactly for NaN and ±∞).
pub(super) fn all_finite(v: &[f64]) -> bool {
    let mut acc = [0.0f64; 8];
    let chunks = v.chunks_exact(8);
    let rest = chunks.remainder();
    for c in chunks {
        for i in 0..8 {
            acc[i] += c[i] * 0.0;
        }
    }
    let tail: f64 = rest.iter().map(|x| x * 0.0).sum();
    (acc.iter().sum::<f64>() + tail) == 0.0
}

/// One explicit Butcher step from `(t, x)`: stage slopes into `k`, the new state into `out`.
#[allow(clippy::too_many_arguments)]
pub(super) fn butcher_step<S: System + ?Sized>(
    sys: &S,
    tab: &ButcherTableau,
    t: f64,
    x: &[f64],
    dt: f64,
    k: &mut [Vec<f64>],
    y: &mut [f64],
    out: &mut [f64],
    stats: &mut Stats,
) {
    let (a, b, c) = (tab.a(), tab.b(), tab.c());
    for i in 0..tab.stages() {
        let (done, rest) = k.split_at_mut(i);
        let row = &a[i][..i];
        let ti = t + c[i] * dt;
        if row.iter().all(|&aij| aij == 0.0) {
            sys.velocity(ti, x, &mut rest[0]);
        } else {
            lincomb(
                y,
                std::iter::once((1.0, x)).chain(
                    row.iter()
                        .zip(done.iter())
                        .filter(|(aij, _)| **aij != 0.0)
                        .map(|(&aij, kj)| (dt * aij, kj.as_slice())),
                ),
            );
            sys.velocity(ti, y, &mut rest[0]);
        }
        stats.v_evaluations += 1;
    }
    lincomb(
        out,
        std::iter::once((1.0, x)).chain(
            b.iter()
                .zip(k.iter())
                .filter(|(bi, _)| **bi != 0.0)
                .map(|(&bi, ki)| (dt * bi, ki.as_slice())),
        ),
    );
}

/// One Shu–Osher step: `f[j] = v(y_j)`, intermediate states `y_1 … y_{s−1}` in `ys`, and
/// `y_s = x_{n+1}` into `out`. `c` are the stage times of the equivalent Butcher form.
#[allow(clippy::too_many_arguments)]
pub(super) fn shu_osher_step<S: System + ?Sized>(
    sys: &S,
    form: &ShuOsher,
    c: &[f64],
    t: f64,
    x: &[f64],
    dt: f64,
    f: &mut [Vec<f64>],
    ys: &mut [Vec<f64>],
    out: &mut [f64],
    stats: &mut Stats,
) {
    let s = form.stages();
    sys.velocity(t, x, &mut f[0]);
    stats.v_evaluations += 1;
    for i in 1..=s {
        let (alpha, beta) = (&form.alpha()[i - 1], &form.beta()[i - 1]);
        let (prev, rest) = ys.split_at_mut(i - 1);
        let target: &mut [f64] = if i == s { out } else { &mut rest[0] };
        let state = |j: usize| -> &[f64] { if j == 0 { x } else { &prev[j - 1] } };
        let fs = &f[..i];
        lincomb(
            target,
            (0..i)
                .filter(|&j| alpha[j] != 0.0)
                .map(|j| (alpha[j], state(j)))
                .chain(
                    (0..i)
                        .filter(|&j| beta[j] != 0.0)
                        .map(|j| (dt * beta[j], fs[j].as_slice())),
                ),
        );
        if i < s {
            let (_, fr) = f.split_at_mut(i);
            sys.velocity(t + c[i] * dt, &rest[0], &mut fr[0]);
            stats.v_evaluations += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lincomb_matches_a_plain_sum_for_every_group_size() {
        let bufs: Vec<Vec<f64>> = (0..9)
            .map(|j| (0..5).map(|i| (i * 7 + j * 3) as f64 * 0.25).collect())
            .collect();
        for m in 0..=9 {
            let coef: Vec<f64> = (0..m).map(|j| 1.0 + j as f64).collect();
            let mut out = vec![f64::NAN; 5];
            lincomb(
                &mut out,
                coef.iter().zip(&bufs).map(|(&c, b)| (c, b.as_slice())),
            );
            for (i, o) in out.iter().enumerate() {
                let want: f64 = (0..m).map(|j| coef[j] * bufs[j][i]).sum();
                approx::assert_relative_eq!(*o, want, max_relative = 1e-15);
            }
        }
    }

    #[test]
    fn all_finite_sees_nan_and_infinity_anywhere() {
        let mut v = vec![1.0; 21];
        assert!(all_finite(&v));
        for i in [0, 7, 8, 20] {
            v[i] = f64::NAN;
            assert!(!all_finite(&v));
            v[i] = f64::NEG_INFINITY;
            assert!(!all_finite(&v));
            v[i] = 1.0;
        }
    }
}
