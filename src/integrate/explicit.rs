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
    update(x, w, save, None, terms)
}

/// [`update_in_place`] when the slope `first.1` is not needed after the step: it is the first
/// term (coefficient `first.0`), and the old `x` is saved over it in the same pass, which
/// reads it anyway. That is one array written less than with a separate save buffer (a
/// memory stream fewer: Forward Euler's update reads x and k and writes both, as a
/// hand-written loop that keeps the old state would). Same bits as [`update_in_place`] with
/// `first` as the first term. Returns whether the new `x` is finite; the old `x` is in
/// `first.1` either way.
pub(super) fn update_in_place_over_slope<'a>(
    x: &mut [f64],
    w: f64,
    first: (f64, &mut [f64]),
    rest: impl IntoIterator<Item = (f64, &'a [f64])>,
) -> bool {
    update(x, w, first.1, Some(first.0), rest)
}

/// `x ← w x [+ a₀ save] + Σ c_j t_j`, the old `x` into `save`; `a0 = Some(a₀)` when `save`
/// holds the first term on entry.
fn update<'a>(
    x: &mut [f64],
    w: f64,
    save: &mut [f64],
    a0: Option<f64>,
    terms: impl IntoIterator<Item = (f64, &'a [f64])>,
) -> bool {
    let n = x.len();
    let save = &mut save[..n];
    let mut it = terms.into_iter();
    let mut g: [(f64, &[f64]); 4] = [(0.0, &[]); 4];
    // with the first term in `save`, three more fit in the first pass
    let room = if a0.is_some() { 3 } else { 4 };
    let mut len = 0;
    while len < room {
        match it.next() {
            Some(t) => {
                g[len] = t;
                len += 1;
            }
            None => break,
        }
    }
    let bad = match (a0, len) {
        (None, 0) => pass::<0, false>(x, w, save, 0.0, &g),
        (None, 1) => pass::<1, false>(x, w, save, 0.0, &g),
        (None, 2) => pass::<2, false>(x, w, save, 0.0, &g),
        (None, 3) => pass::<3, false>(x, w, save, 0.0, &g),
        (None, _) => pass::<4, false>(x, w, save, 0.0, &g),
        (Some(a), 0) => pass::<0, true>(x, w, save, a, &g),
        (Some(a), 1) => pass::<1, true>(x, w, save, a, &g),
        (Some(a), 2) => pass::<2, true>(x, w, save, a, &g),
        (Some(a), _) => pass::<3, true>(x, w, save, a, &g),
    };
    if len < room {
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

/// One fused pass: `x ← w x [+ a0 save] + Σ_{j<N} g_j`, the old `x` into `save` (the sum
/// left to right, as written out by hand: the same bits for every `N`). Returns the
/// non-finite flags or-ed.
#[inline(always)]
fn pass<const N: usize, const FIRST_IN_SAVE: bool>(
    x: &mut [f64],
    w: f64,
    save: &mut [f64],
    a0: f64,
    g: &[(f64, &[f64]); 4],
) -> u64 {
    let n = x.len();
    let save = &mut save[..n];
    let c: [f64; N] = std::array::from_fn(|j| g[j].0);
    let p: [&[f64]; N] = std::array::from_fn(|j| &g[j].1[..n]);
    let mut bad = 0u64;
    for i in 0..n {
        let o = x[i];
        let mut v = w * o;
        if FIRST_IN_SAVE {
            v += a0 * save[i];
        }
        for j in 0..N {
            v += c[j] * p[j][i];
        }
        save[i] = o;
        x[i] = v;
        bad |= non_finite(v);
    }
    bad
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
    fn update_over_the_slope_gives_the_same_bits_and_keeps_the_old_state_in_it() {
        let bufs: Vec<Vec<f64>> = (0..7)
            .map(|j| {
                (0..5)
                    .map(|i| ((i * 5 + j * 3) as f64 * 0.37).sin())
                    .collect()
            })
            .collect();
        for m in 1..=7 {
            let x0: Vec<f64> = (0..5).map(|i| 1.0 / (1.0 + i as f64)).collect();
            let coef: Vec<f64> = (0..m).map(|j| 0.1 * (1 + j) as f64 / 3.0).collect();
            let terms = || coef.iter().zip(&bufs).map(|(&c, b)| (c, b.as_slice()));
            let (mut want, mut save) = (x0.clone(), vec![0.0; 5]);
            assert!(update_in_place(&mut want, 0.75, &mut save, terms()));
            let (mut x, mut slope) = (x0.clone(), bufs[0].clone());
            let ok =
                update_in_place_over_slope(&mut x, 0.75, (coef[0], &mut slope), terms().skip(1));
            assert!(ok);
            let bits = |v: &[f64]| v.iter().map(|a| a.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&x), bits(&want), "{m} terms");
            assert_eq!(slope, x0);
        }
        let (mut x, mut slope) = (vec![f64::MAX, 1.0], vec![f64::MAX, 0.0]);
        assert!(!update_in_place_over_slope(
            &mut x,
            1.0,
            (2.0, &mut slope),
            []
        ));
        assert_eq!(slope, vec![f64::MAX, 1.0]);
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
