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

/// The order of accuracy of a tableau: the largest p ≤ [`MAX_CHECKED_ORDER`] such that every
/// order condition of order ≤ p holds (to 1e-12 relative to the size of the terms). When c is not
/// the row sums of A, the quadrature conditions `bᵀc^{k−1} = 1/k` are required as well.
///
/// ```
/// # use stepwise::analysis::order_of_accuracy;
/// assert_eq!(order_of_accuracy(stepwise::scheme::rk4().tableau()), 4);
/// assert_eq!(order_of_accuracy(stepwise::scheme::tvd_rk3().tableau()), 3);
/// ```
pub fn order_of_accuracy(t: &ButcherTableau) -> u32 {
    let s = t.stages();
    let (a, b) = (t.a(), t.b());
    let all = trees(MAX_CHECKED_ORDER as usize);
    // Elementary weights Φ(t) and the same with |A|, |b| for the tolerance.
    let mut phi: Vec<Vec<f64>> = Vec::with_capacity(all.len());
    let mut phi_abs: Vec<Vec<f64>> = Vec::with_capacity(all.len());
    let mut order = MAX_CHECKED_ORDER;
    for tree in &all {
        let mut g = vec![1.0; s];
        let mut g_abs = vec![1.0; s];
        for &child in &tree.children {
            for i in 0..s {
                g[i] *= (0..s).map(|j| a[i][j] * phi[child][j]).sum::<f64>();
                g_abs[i] *= (0..s)
                    .map(|j| a[i][j].abs() * phi_abs[child][j])
                    .sum::<f64>();
            }
        }
        let lhs: f64 = b.iter().zip(&g).map(|(x, y)| x * y).sum();
        let scale: f64 =
            b.iter().zip(&g_abs).map(|(x, y)| x.abs() * y).sum::<f64>() + 1.0 / tree.density;
        if (lhs - 1.0 / tree.density).abs() > 1e-12 * scale {
            order = order.min(tree.order as u32 - 1);
        }
        phi.push(g);
        phi_abs.push(g_abs);
    }
    if !t.c_is_row_sum() {
        for k in 1..=order {
            let lhs: f64 = b
                .iter()
                .zip(t.c())
                .map(|(bi, ci)| bi * ci.powi(k as i32 - 1))
                .sum();
            if (lhs - 1.0 / k as f64).abs() > 1e-12 * (1.0 + lhs.abs()) {
                return k - 1;
            }
        }
    }
    order
}

/// The largest p (≤ 16) such that `R(z) = e^z + O(z^{p+1})`: the order the method has on linear
/// constant-coefficient problems. It is at least the order of accuracy, and can exceed it.
pub fn stability_order(r: &StabilityFunction) -> u32 {
    let n = 17;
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
