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

const EXP: u64 = 0x7ff0_0000_0000_0000;

/// 1 when `v` is NaN or ±∞ (all exponent bits set), else 0: an integer test that vectorises.
#[inline(always)]
fn non_finite(v: f64) -> u64 {
    ((v.to_bits() & EXP) == EXP) as u64
}

/// True when every entry is finite.
pub(super) fn all_finite(v: &[f64]) -> bool {
    v.iter().fold(0u64, |bad, &x| bad | non_finite(x)) == 0
}

/// The final update of a step, in place: `x ← w x + Σ c_j t_j`, fused four terms per pass,
/// saving the old `x` into `save` in the same pass (so a non-finite result can be undone
/// exactly). Returns whether the new `x` is finite.
pub(super) fn update_in_place<'a>(
    x: &mut [f64],
    w: f64,
    save: &mut [f64],
    terms: impl IntoIterator<Item = (f64, &'a [f64])>,
) -> bool {
    let n = x.len();
    let save = &mut save[..n];
    let mut it = terms.into_iter();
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
    let mut bad = 0u64;
    match len {
        0 => {
            for i in 0..n {
                let o = x[i];
                save[i] = o;
                let v = w * o;
                x[i] = v;
                bad |= non_finite(v);
            }
        }
        1 => {
            let (a, p) = (g[0].0, &g[0].1[..n]);
            for i in 0..n {
                let o = x[i];
                save[i] = o;
                let v = w * o + a * p[i];
                x[i] = v;
                bad |= non_finite(v);
            }
        }
        2 => {
            let (a, p, b, q) = (g[0].0, &g[0].1[..n], g[1].0, &g[1].1[..n]);
            for i in 0..n {
                let o = x[i];
                save[i] = o;
                let v = w * o + a * p[i] + b * q[i];
                x[i] = v;
                bad |= non_finite(v);
            }
        }
        3 => {
            let (a, p, b, q) = (g[0].0, &g[0].1[..n], g[1].0, &g[1].1[..n]);
            let (c, r) = (g[2].0, &g[2].1[..n]);
            for i in 0..n {
                let o = x[i];
                save[i] = o;
                let v = w * o + a * p[i] + b * q[i] + c * r[i];
                x[i] = v;
                bad |= non_finite(v);
            }
        }
        _ => {
            let (a, p, b, q) = (g[0].0, &g[0].1[..n], g[1].0, &g[1].1[..n]);
            let (c, r, d, u) = (g[2].0, &g[2].1[..n], g[3].0, &g[3].1[..n]);
            for i in 0..n {
                let o = x[i];
                save[i] = o;
                let v = w * o + a * p[i] + b * q[i] + c * r[i] + d * u[i];
                x[i] = v;
                bad |= non_finite(v);
            }
        }
    }
    if len < 4 {
        return bad == 0;
    }
    let rest: Vec<(f64, &[f64])> = it.collect();
    if rest.is_empty() {
        return bad == 0;
    }
    // more than four terms (tableaux with more than four stages): further passes
    for (a, p) in rest {
        let p = &p[..n];
        for i in 0..n {
            x[i] += a * p[i];
        }
    }
    all_finite(x)
}

/// The stages of an explicit Butcher step from `(t, x)`: slopes into `k` (the update
/// `x + Δt Σ b_i K_i` is left to the caller). With `first_known`, `k[0]` already holds
/// `v(x, t)` (first same as last) and is not evaluated again. `y` is left holding the last
/// stage's state.
#[allow(clippy::too_many_arguments)]
pub(super) fn butcher_stages<S: System + ?Sized>(
    sys: &S,
    tab: &ButcherTableau,
    t: f64,
    x: &[f64],
    dt: f64,
    k: &mut [Vec<f64>],
    y: &mut [f64],
    stats: &mut Stats,
    first_known: bool,
) {
    let (a, c) = (tab.a(), tab.c());
    for i in usize::from(first_known)..tab.stages() {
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
}

/// The local error estimate `e = Δt Σ dᵢ Kᵢ` (`d = b − b̂`) into `out`.
pub(super) fn error_vector(dt: f64, d: &[f64], k: &[Vec<f64>], out: &mut [f64]) {
    lincomb(
        out,
        d.iter()
            .zip(k)
            .filter(|(di, _)| **di != 0.0)
            .map(|(&di, ki)| (dt * di, ki.as_slice())),
    );
}

/// The weighted RMS norm of an error estimate,
/// `√(mean_e (err_e / (atol + rtol·max(|x_e|, |x̂_e|)))²)` (Hairer–Nørsett–Wanner II.4 (4.11),
/// SciPy's `solve_ivp`); ≤ 1 means "within tolerance". NaN is reported as +∞.
pub(super) fn weighted_rms(err: &[f64], x_old: &[f64], x_new: &[f64], rtol: f64, atol: f64) -> f64 {
    let n = err.len();
    if n == 0 {
        return 0.0;
    }
    let mut sum = 0.0;
    for e in 0..n {
        let scale = atol + rtol * x_old[e].abs().max(x_new[e].abs());
        let r = err[e] / scale;
        sum += r * r;
    }
    let v = (sum / n as f64).sqrt();
    if v.is_nan() { f64::INFINITY } else { v }
}

/// The stages of a Shu–Osher step: `f[j] = v(y_j)` and the intermediate states
/// `y_1 … y_{s−1}` in `ys`; the last row (`y_s = x_{n+1}`) is left to the caller. `c` are the
/// stage times of the equivalent Butcher form.
#[allow(clippy::too_many_arguments)]
pub(super) fn shu_osher_stages<S: System + ?Sized>(
    sys: &S,
    form: &ShuOsher,
    c: &[f64],
    t: f64,
    x: &[f64],
    dt: f64,
    f: &mut [Vec<f64>],
    ys: &mut [Vec<f64>],
    stats: &mut Stats,
) {
    let s = form.stages();
    sys.velocity(t, x, &mut f[0]);
    stats.v_evaluations += 1;
    for i in 1..s {
        let (alpha, beta) = (&form.alpha()[i - 1], &form.beta()[i - 1]);
        let (prev, rest) = ys.split_at_mut(i - 1);
        let target: &mut [f64] = &mut rest[0];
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
        let (_, fr) = f.split_at_mut(i);
        sys.velocity(t + c[i] * dt, &rest[0], &mut fr[0]);
        stats.v_evaluations += 1;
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
    fn update_in_place_matches_a_plain_sum_and_saves_the_old_state() {
        let bufs: Vec<Vec<f64>> = (0..7)
            .map(|j| (0..5).map(|i| (i * 5 + j * 3) as f64 * 0.5).collect())
            .collect();
        for m in 0..=7 {
            let x0: Vec<f64> = (0..5).map(|i| 1.0 + i as f64).collect();
            let mut x = x0.clone();
            let mut save = vec![0.0; 5];
            let coef: Vec<f64> = (0..m).map(|j| 0.25 * (1 + j) as f64).collect();
            let ok = update_in_place(
                &mut x,
                0.5,
                &mut save,
                coef.iter().zip(&bufs).map(|(&c, b)| (c, b.as_slice())),
            );
            assert!(ok);
            assert_eq!(save, x0);
            for i in 0..5 {
                let want: f64 = 0.5 * x0[i] + (0..m).map(|j| coef[j] * bufs[j][i]).sum::<f64>();
                approx::assert_relative_eq!(x[i], want, max_relative = 1e-15);
            }
        }
        let mut x = vec![f64::MAX, 1.0];
        let mut save = vec![0.0; 2];
        assert!(!update_in_place(
            &mut x,
            1.0,
            &mut save,
            [(2.0, &[f64::MAX, 0.0][..])]
        ));
        assert_eq!(save, vec![f64::MAX, 1.0]);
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
