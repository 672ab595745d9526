//! Order of accuracy from the order conditions (Butcher's rooted trees), and the order to which
//! `R(z)` approximates `e^z`.
//!
//! A method has order p when `bᵀ Φ(t) = 1/γ(t)` for every rooted tree t with at most p vertices,
//! where the elementary weight `Φ(t)` is built from the children of the root:
//! `Φ(•) = 𝟙`, `Φ([t₁ … t_m]) = Π_i (A Φ(t_i))` (products entry by entry), and the density is
//! `γ(•) = 1`, `γ(t) = |t| Π_i γ(t_i)`. There are 1, 1, 2, 4, 9, 20, 48, 115 trees of orders 1–8.
//!
//! # References
//! J. C. Butcher, Numerical Methods for Ordinary Differential Equations, 3rd ed., Wiley 2016,
//! Section 31 (Table 311(I) of trees, densities and elementary weights);
//! E. Hairer, S. P. Nørsett, G. Wanner, Solving ODEs I, Section II.2, Table 2.2.

use super::amplification::StabilityFunction;
use crate::scheme::ButcherTableau;
use crate::scheme::exact::Exact;

/// Orders are checked up to this; a method satisfying every condition reports this value.
pub const MAX_CHECKED_ORDER: u32 = 8;

/// A rooted tree, as the indices (into the tree list) of its root's children, non-increasing.
#[derive(Debug, Clone)]
struct Tree {
    order: usize,
    children: Vec<usize>,
    density: f64,
}

/// All rooted trees up to `max_order` vertices, ordered by number of vertices.
fn trees(max_order: usize) -> Vec<Tree> {
    let mut all: Vec<Tree> = vec![Tree {
        order: 1,
        children: vec![],
        density: 1.0,
    }];
    for n in 2..=max_order {
        let mut multisets = Vec::new();
        children_multisets(&all, n - 1, all.len(), &mut vec![], &mut multisets);
        for children in multisets {
            let density = n as f64 * children.iter().map(|&c| all[c].density).product::<f64>();
            all.push(Tree {
                order: n,
                children,
                density,
            });
        }
    }
    all
}

/// Multisets of trees (indices `< bound`, non-increasing) whose orders sum to `remaining`.
fn children_multisets(
    all: &[Tree],
    remaining: usize,
    bound: usize,
    current: &mut Vec<usize>,
    out: &mut Vec<Vec<usize>>,
) {
    if remaining == 0 {
        out.push(current.clone());
        return;
    }
    for idx in (0..bound).rev() {
        if all[idx].order <= remaining {
            current.push(idx);
            children_multisets(all, remaining - all[idx].order, idx + 1, current, out);
            current.pop();
        }
    }
}

/// The number of rooted trees of each order 1..=n (1, 1, 2, 4, 9, 20, 48, 115, …).
pub fn tree_counts(n: usize) -> Vec<usize> {
    let t = trees(n);
    (1..=n)
        .map(|k| t.iter().filter(|x| x.order == k).count())
        .collect()
}

/// Relative residual below which an order condition holds in floating point.
const ORDER_RTOL: f64 = 1e-12;

/// Relative residual below which an order condition "nearly" holds: decimals that approximate
/// an irrational coefficient to 7 digits meet their conditions to about 1e-7.
const NEAR_RTOL: f64 = 1e-5;

/// The order of a tableau and how it was decided.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrderReport {
    /// The order of accuracy (exact when `exact`).
    pub order: u32,
    /// True when every order condition up to `order` (and the first failing one) was decided in
    /// exact arithmetic.
    pub exact: bool,
    /// The order whose conditions all hold to within 1e-5 relative: above `order` when the
    /// entries are decimals approximating an exact method.
    pub near_order: u32,
    /// The largest relative residual among the conditions of orders `order + 1 ..= near_order`
    /// (0 when `near_order == order`).
    pub near_residual: f64,
}

/// The order of accuracy of a tableau: the largest p ≤ [`MAX_CHECKED_ORDER`] such that every
/// order condition of order ≤ p holds — exactly, for a tableau with exact entries (see
/// [`order_report`]), otherwise to 1e-12 relative to the size of the terms. When c is not the
/// row sums of A, the quadrature conditions `bᵀc^{k−1} = 1/k` are required as well.
///
/// ```
/// # use stepwise::analysis::order_of_accuracy;
/// assert_eq!(order_of_accuracy(stepwise::scheme::rk4().tableau()), 4);
/// assert_eq!(order_of_accuracy(stepwise::scheme::tvd_rk3().tableau()), 3);
/// ```
pub fn order_of_accuracy(t: &ButcherTableau) -> u32 {
    order_report(t).order
}

/// The order with its diagnosis: exact when the tableau is exact, and the order that decimals
/// only nearly reach.
pub fn order_report(t: &ButcherTableau) -> OrderReport {
    let residuals = float_residuals(t);
    let order_at = |tol: f64| {
        residuals
            .iter()
            .find(|(_, r)| *r > tol)
            .map_or(MAX_CHECKED_ORDER, |(k, _)| k - 1)
    };
    let float_order = order_at(ORDER_RTOL);
    let near_order = order_at(NEAR_RTOL);
    let (order, exact) = match exact_order(t, float_order) {
        Some(p) => (p, true),
        None => (float_order, false),
    };
    let near_residual = residuals
        .iter()
        .filter(|(k, _)| *k > order && *k <= near_order)
        .map(|(_, r)| *r)
        .fold(0.0, f64::max);
    OrderReport {
        order,
        exact,
        near_order: near_order.max(order),
        near_residual,
    }
}

/// `(order of the condition, relative residual)` of the order conditions in floating point,
/// tree by tree, then the quadrature conditions when c is not the row sums of A. Trees of
/// orders above the first one with a residual beyond [`NEAR_RTOL`] are skipped (neither the
/// order nor the near order can pass it), and `AΦ(t)` is computed once per tree, on A's
/// nonzero entries.
fn float_residuals(t: &ButcherTableau) -> Vec<(u32, f64)> {
    let s = t.stages();
    let (a, b) = (t.a(), t.b());
    let all = trees(MAX_CHECKED_ORDER as usize);
    let rows: Vec<Vec<(usize, f64)>> = a
        .iter()
        .map(|r| {
            r.iter()
                .enumerate()
                .filter(|(_, v)| **v != 0.0)
                .map(|(j, &v)| (j, v))
                .collect()
        })
        .collect();
    // AΦ(t) and |A||Φ(t)| (for the tolerance), per tree, when a parent needs them.
    let mut a_phi: Vec<Option<(Vec<f64>, Vec<f64>)>> = vec![None; all.len()];
    let mut phi: Vec<(Vec<f64>, Vec<f64>)> = Vec::with_capacity(all.len());
    let mut out = Vec::with_capacity(all.len());
    let mut failed_at: Option<usize> = None;
    for tree in &all {
        if failed_at.is_some_and(|k| tree.order > k) {
            break;
        }
        let mut g = vec![1.0; s];
        let mut g_abs = vec![1.0; s];
        for &child in &tree.children {
            if a_phi[child].is_none() {
                let (p, p_abs) = &phi[child];
                let prod = |abs: bool| -> Vec<f64> {
                    rows.iter()
                        .map(|row| {
                            row.iter()
                                .map(|&(j, v)| if abs { v.abs() * p_abs[j] } else { v * p[j] })
                                .sum()
                        })
                        .collect()
                };
                a_phi[child] = Some((prod(false), prod(true)));
            }
            let (ap, ap_abs) = a_phi[child].as_ref().expect("just computed");
            for i in 0..s {
                g[i] *= ap[i];
                g_abs[i] *= ap_abs[i];
            }
        }
        let lhs: f64 = b.iter().zip(&g).map(|(x, y)| x * y).sum();
        let scale: f64 =
            b.iter().zip(&g_abs).map(|(x, y)| x.abs() * y).sum::<f64>() + 1.0 / tree.density;
        let residual = (lhs - 1.0 / tree.density).abs() / scale;
        if residual > NEAR_RTOL && failed_at.is_none() {
            failed_at = Some(tree.order);
        }
        out.push((tree.order as u32, residual));
        phi.push((g, g_abs));
    }
    if !t.c_is_row_sum() {
        for k in 1..=MAX_CHECKED_ORDER {
            let lhs: f64 = b
                .iter()
                .zip(t.c())
                .map(|(bi, ci)| bi * ci.powi(k as i32 - 1))
                .sum();
            out.push((k, (lhs - 1.0 / k as f64).abs() / (1.0 + lhs.abs())));
        }
    }
    out.sort_by_key(|(k, _)| *k);
    out
}

/// The exact order, checking the conditions of orders `1 ..= guess + 1` (the floating-point
/// order bounds the exact one: an exact condition holds to round-off in floats). `None` when
/// the tableau is not exact or the work would exceed about 4·[`MAX_EXACT_WORK`].
///
/// [`MAX_EXACT_WORK`]: super::MAX_EXACT_WORK
fn exact_order(t: &ButcherTableau, guess: u32) -> Option<u32> {
    let e = t.exact()?;
    let s = t.stages();
    let top = (guess + 1).min(MAX_CHECKED_ORDER) as usize;
    let all: Vec<Tree> = trees(top);
    let nnz: usize =
        e.a.iter()
            .map(|r| r.iter().filter(|v| !v.is_zero()).count())
            .sum();
    if all.len().saturating_mul(nnz + s) > 4 * super::MAX_EXACT_WORK {
        return None;
    }
    let mut order = top as u32;
    if let Some(p) = integer_tree_order(e, &all) {
        order = order.min(p);
    } else {
        order = order.min(field_tree_order(e, &all));
    }
    if !e.c_is_row_sum() {
        for k in 1..=order {
            let lhs =
                e.b.iter()
                    .zip(&e.c)
                    .fold(Exact::zero(), |acc, (bi, ci)| &acc + &(bi * &ci.pow(k - 1)));
            if &lhs * &Exact::int(k as i64) != Exact::one() {
                return Some(k - 1);
            }
        }
    }
    Some(order)
}

/// The order from the tree conditions in ℚ(√d) arithmetic (`top` when all of them hold).
fn field_tree_order(e: &crate::scheme::ExactTableau, all: &[Tree]) -> u32 {
    let s = e.b.len();
    let mut order = all.last().map_or(0, |t| t.order as u32);
    let mut phi: Vec<Vec<Exact>> = Vec::with_capacity(all.len());
    // AΦ(t) once per tree that is somebody's child.
    let mut a_phi: Vec<Option<Vec<Exact>>> = vec![None; all.len()];
    for tree in all {
        let mut g = vec![Exact::one(); s];
        for &child in &tree.children {
            if a_phi[child].is_none() {
                a_phi[child] = Some(
                    e.a.iter()
                        .map(|row| {
                            row.iter()
                                .zip(&phi[child])
                                .filter(|(x, y)| !x.is_zero() && !y.is_zero())
                                .fold(Exact::zero(), |acc, (x, y)| &acc + &(x * y))
                        })
                        .collect(),
                );
            }
            let ag = a_phi[child].as_ref().expect("just computed");
            for (gi, agi) in g.iter_mut().zip(ag) {
                *gi = &*gi * agi;
            }
        }
        let lhs =
            e.b.iter()
                .zip(&g)
                .fold(Exact::zero(), |acc, (x, y)| &acc + &(x * y));
        let density = Exact::int(tree.density as i64);
        if &lhs * &density != Exact::one() {
            order = order.min(tree.order as u32 - 1);
        }
        phi.push(g);
    }
    order
}

/// The order from the tree conditions of a rational tableau in integers, without a gcd:
/// with `A = Â/D` and `b = b̂/B` (integer Â, b̂), `Φ(t) = φ(t)/D^{|t|−1}` with integer
/// `φ(t) = Π_i Â φ(t_i)`, and `bᵀΦ(t) = 1/γ(t)` reads `γ(t)·b̂ᵀφ(t) = B·D^{|t|−1}`. `None` when
/// the tableau is not rational or a common denominator passes 4096 bits.
fn integer_tree_order(e: &crate::scheme::ExactTableau, all: &[Tree]) -> Option<u32> {
    use num_bigint::BigInt;
    use num_traits::{One, Zero};
    if e.field != 1 {
        return None;
    }
    let crate::scheme::IntegerTableau {
        d,
        rows,
        e: bd,
        b: bh,
    } = e.integer_form()?;
    let s = e.b.len();
    let mut order = all.last().map_or(0, |t| t.order as u32);
    let mut phi: Vec<Vec<BigInt>> = Vec::with_capacity(all.len());
    let mut a_phi: Vec<Option<Vec<BigInt>>> = vec![None; all.len()];
    let mut d_pow = vec![BigInt::one()];
    for tree in all {
        let mut g = vec![BigInt::one(); s];
        for &child in &tree.children {
            if a_phi[child].is_none() {
                let p = &phi[child];
                a_phi[child] = Some(
                    rows.iter()
                        .map(|row| {
                            row.iter()
                                .filter(|(j, _)| !p[*j].is_zero())
                                .fold(BigInt::zero(), |acc, (j, a)| acc + a * &p[*j])
                        })
                        .collect(),
                );
            }
            let ag = a_phi[child].as_ref().expect("just computed");
            for (gi, agi) in g.iter_mut().zip(ag) {
                *gi *= agi;
            }
        }
        while d_pow.len() < tree.order {
            let next = d_pow.last().expect("non-empty") * &d;
            d_pow.push(next);
        }
        let lhs: BigInt = bh
            .iter()
            .zip(&g)
            .filter(|(x, _)| !x.is_zero())
            .fold(BigInt::zero(), |acc, (x, y)| acc + x * y);
        if lhs * BigInt::from(tree.density as i64) != &bd * &d_pow[tree.order - 1] {
            order = order.min(tree.order as u32 - 1);
        }
        phi.push(g);
    }
    Some(order)
}

/// The largest p (≤ 16) such that `R(z) = e^z + O(z^{p+1})`: the order the method has on linear
/// constant-coefficient problems. It is at least the order of accuracy, and can exceed it.
pub fn stability_order(r: &StabilityFunction) -> u32 {
    let n = 17;
    if let Some((p, q)) = r.exact() {
        // Exact Taylor coefficients of P/Q against 1/k!.
        let (p, q) = (p.coeffs(), q.coeffs());
        let q0 = q[0].inv().expect("Q(0) = 1");
        let mut t: Vec<Exact> = Vec::with_capacity(n + 1);
        let mut fact = 1i64;
        for k in 0..=n {
            let mut v = p.get(k).cloned().unwrap_or_else(Exact::zero);
            for j in 1..=k.min(q.len().saturating_sub(1)) {
                v = &v - &(&q[j] * &t[k - j]);
            }
            let v = &v * &q0;
            if k > 0 {
                fact *= k as i64;
            }
            if v != Exact::frac(1, fact) {
                return k.saturating_sub(1) as u32;
            }
            t.push(v);
        }
        return n as u32;
    }
    let taylor = r.taylor(n + 1);
    let mut fact = 1.0;
    for (k, &t) in taylor.iter().enumerate().take(n + 1) {
        if k > 0 {
            fact *= k as f64;
        }
        let want = 1.0 / fact;
        if (t - want).abs() > 1e-12 * want.max(1e-300) + 1e-15 {
            return k.saturating_sub(1) as u32;
        }
    }
    n as u32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tree_counts_match_oeis_a000081() {
        assert_eq!(tree_counts(8), vec![1, 1, 2, 4, 9, 20, 48, 115]);
    }

    #[test]
    fn densities_of_order_four() {
        // Butcher's table: the four trees of order 4 have densities 4, 8, 12, 24.
        let mut d: Vec<f64> = trees(4)
            .iter()
            .filter(|t| t.order == 4)
            .map(|t| t.density)
            .collect();
        d.sort_by(f64::total_cmp);
        assert_eq!(d, vec![4.0, 8.0, 12.0, 24.0]);
    }
}
