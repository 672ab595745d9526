//! The Butcher tableau `(A, b, c)`: the canonical data of a Runge–Kutta method.
//!
//! One step of an s-stage method on `dx/dt = v(x, t)` is
//! `k_i = v(x_n + Δt Σ_j a_ij k_j, t_n + c_i Δt)`, `x_{n+1} = x_n + Δt Σ_i b_i k_i`.
//! The method is explicit when A is strictly lower triangular, diagonally implicit when A is lower
//! triangular with a non-zero diagonal, and fully implicit otherwise.

use super::exact::{Exact, join_fields};
use crate::error::TableauError;

/// The most stages a tableau may have: the analysis costs grow like s³ (order conditions, R's
/// coefficients) and every step of an integrator like s²; a file this large is still far below
/// [`crate::io::MAX_INPUT_BYTES`].
pub const MAX_STAGES: usize = 500;

/// A validated Butcher tableau. Fields are private so that `c` can never drift from `A`.
/// When the tableau was written exactly (fractions, decimals, `sqrt(…)`), it also carries the
/// exact entries ([`ButcherTableau::exact`]) and the floats are their nearest doubles.
#[derive(Debug, Clone, PartialEq)]
pub struct ButcherTableau {
    a: Vec<Vec<f64>>,
    b: Vec<f64>,
    c: Vec<f64>,
    exact: Option<ExactTableau>,
    embedded: Option<Embedded>,
    /// The method as published, when the floats are the roundings of longer decimals
    /// ([`ButcherTableau::published`]).
    published: Option<std::sync::Arc<ExactTableau>>,
}

/// Embedded weights `b̂` of a pair: a second solution `x̂ = x_n + Δt Σ b̂_i K_i` from the same
/// stages, whose difference from the propagated one `x_{n+1}` is the local error estimate.
#[derive(Debug, Clone, PartialEq)]
struct Embedded {
    b_hat: Vec<f64>,
    /// The order the literature (or the tableau file) claims for `b̂`; the analysis checks it.
    order: Option<u32>,
}

/// The exact entries of a tableau, all in one field ℚ(√d).
#[derive(Debug, Clone, PartialEq)]
pub struct ExactTableau {
    /// The stage matrix A, as rows.
    pub a: Vec<Vec<Exact>>,
    /// The weights b.
    pub b: Vec<Exact>,
    /// The nodes c.
    pub c: Vec<Exact>,
    /// The square-free d of the field ℚ(√d) (1: every entry is rational).
    pub field: u64,
    /// The embedded weights b̂ of a pair, when the tableau has them.
    pub b_hat: Option<Vec<Exact>>,
}

/// A rational tableau over one common denominator per part: `A = Â/D` and `b = b̂/E` with
/// integer `Â` (its nonzero entries only, row by row) and `b̂`: the form the gcd-free integer
/// paths of the analysis (stability polynomial, order conditions) compute in.
#[derive(Debug, Clone)]
pub(crate) struct IntegerTableau {
    /// The common denominator `D` of A.
    pub d: num_bigint::BigInt,
    /// Per row, `(j, Â_ij)` for the nonzero entries.
    pub rows: Vec<Vec<(usize, num_bigint::BigInt)>>,
    /// The common denominator `E` of b.
    pub e: num_bigint::BigInt,
    /// `b̂ = E b`.
    pub b: Vec<num_bigint::BigInt>,
}

impl ExactTableau {
    /// The tableau over common denominators ([`IntegerTableau`]); `None` unless every entry
    /// is rational and each common denominator stays within 4096 bits.
    pub(crate) fn integer_form(&self) -> Option<IntegerTableau> {
        use num_bigint::BigInt;
        use num_integer::Integer;
        if self.field != 1 {
            return None;
        }
        let lcm = |vals: &mut dyn Iterator<Item = &Exact>| -> Option<BigInt> {
            let mut l = BigInt::from(1);
            for v in vals {
                l = l.lcm(v.as_rational()?.denom());
                if l.bits() > 4096 {
                    return None;
                }
            }
            Some(l)
        };
        let d = lcm(&mut self.a.iter().flatten())?;
        let e = lcm(&mut self.b.iter())?;
        let int = |v: &Exact, k: &BigInt| -> BigInt {
            let r = v.as_rational().expect("rational: checked by lcm");
            r.numer() * (k / r.denom())
        };
        let rows = self
            .a
            .iter()
            .map(|row| {
                row.iter()
                    .enumerate()
                    .filter(|(_, v)| !v.is_zero())
                    .map(|(j, v)| (j, int(v, &d)))
                    .collect()
            })
            .collect();
        let b = self.b.iter().map(|v| int(v, &e)).collect();
        Some(IntegerTableau { d, rows, e, b })
    }

    /// True when `c` is exactly the row sums of A.
    pub fn c_is_row_sum(&self) -> bool {
        self.a
            .iter()
            .zip(&self.c)
            .all(|(r, ci)| &Exact::sum(r) == ci)
    }
}

impl ButcherTableau {
    /// Build a tableau from its rows of A, its weights b and optionally its nodes c (default: the
    /// row sums of A). Every row of A must have one entry per stage.
    ///
    /// ```
    /// # use stepwise::scheme::ButcherTableau;
    /// let heun = ButcherTableau::new(vec![vec![0.0, 0.0], vec![1.0, 0.0]], vec![0.5, 0.5], None).unwrap();
    /// assert_eq!(heun.c(), &[0.0, 1.0]);
    /// assert!(heun.is_explicit());
    /// ```
    pub fn new(a: Vec<Vec<f64>>, b: Vec<f64>, c: Option<Vec<f64>>) -> Result<Self, TableauError> {
        let s = a.len();
        if s == 0 || b.is_empty() {
            return Err(TableauError::Empty);
        }
        if s > MAX_STAGES || b.len() > MAX_STAGES {
            return Err(TableauError::TooManyStages {
                stages: s.max(b.len()),
                max: MAX_STAGES,
            });
        }
        for (row, r) in a.iter().enumerate() {
            if r.len() != s {
                return Err(TableauError::NotSquare {
                    row,
                    len: r.len(),
                    stages: s,
                });
            }
        }
        if b.len() != s {
            return Err(TableauError::WrongLength {
                name: "b",
                len: b.len(),
                stages: s,
            });
        }
        let c = match c {
            Some(c) if c.len() != s => {
                return Err(TableauError::WrongLength {
                    name: "c",
                    len: c.len(),
                    stages: s,
                });
            }
            Some(c) => c,
            None => a.iter().map(|r| r.iter().sum()).collect(),
        };
        let check = |name: String, value: f64| {
            if value.is_finite() {
                Ok(())
            } else {
                Err(TableauError::NonFinite { name, value })
            }
        };
        for (i, r) in a.iter().enumerate() {
            for (j, &v) in r.iter().enumerate() {
                check(format!("a[{i}][{j}]"), v)?;
            }
        }
        for (i, &v) in b.iter().enumerate() {
            check(format!("b[{i}]"), v)?;
        }
        for (i, &v) in c.iter().enumerate() {
            check(format!("c[{i}]"), v)?;
        }
        Ok(Self {
            a,
            b,
            c,
            exact: None,
            embedded: None,
            published: None,
        })
    }

    /// The same tableau with embedded weights `b̂` (one per stage, finite) and, optionally, the
    /// order the literature claims for them. For an exact tableau use
    /// [`with_embedded_exact`](Self::with_embedded_exact) to keep `b̂` exact too.
    ///
    /// ```
    /// # use stepwise::scheme::ButcherTableau;
    /// let heun = ButcherTableau::explicit(&[&[], &[1.0]], &[0.5, 0.5]).unwrap();
    /// let pair = heun.clone().with_embedded(vec![1.0, 0.0], Some(1)).unwrap(); // Heun–Euler 2(1)
    /// assert_eq!(pair.b_hat(), Some(&[1.0, 0.0][..]));
    /// assert_eq!(pair.embedded().unwrap().b(), &[1.0, 0.0]);
    /// assert!(heun.with_embedded(vec![1.0], None).is_err());
    /// ```
    pub fn with_embedded(
        mut self,
        b_hat: Vec<f64>,
        order: Option<u32>,
    ) -> Result<Self, TableauError> {
        let s = self.stages();
        if b_hat.len() != s {
            return Err(TableauError::WrongLength {
                name: "b_hat",
                len: b_hat.len(),
                stages: s,
            });
        }
        if let Some((i, &value)) = b_hat.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(TableauError::NonFinite {
                name: format!("b_hat[{i}]"),
                value,
            });
        }
        if let Some(e) = &mut self.exact {
            // float b̂: A, b and c stay exact, the embedded method is analysed in floats
            e.b_hat = None;
        }
        self.embedded = Some(Embedded { b_hat, order });
        Ok(self)
    }

    /// [`with_embedded`](Self::with_embedded) with exact `b̂` (in the tableau's field ℚ(√d));
    /// on a float tableau only the nearest doubles are kept.
    pub fn with_embedded_exact(
        self,
        b_hat: Vec<Exact>,
        order: Option<u32>,
    ) -> Result<Self, TableauError> {
        let floats = b_hat.iter().map(Exact::to_f64).collect();
        let exact = self.exact.clone();
        let mut t = self.with_embedded(floats, order)?;
        if let Some(mut e) = exact {
            let d = b_hat
                .iter()
                .try_fold(e.field, |d, v| join_fields(d, v.field()));
            let Some(d) = d else {
                let (i, v) = b_hat
                    .iter()
                    .enumerate()
                    .find(|(_, v)| join_fields(e.field, v.field()).is_none())
                    .expect("some entry has another root");
                return Err(TableauError::MixedRoots {
                    first: format!("A and b (sqrt({}))", e.field),
                    second: format!("b_hat[{i}] (sqrt({}))", v.field()),
                });
            };
            e.field = d;
            e.b_hat = Some(b_hat);
            t.exact = Some(e);
        }
        Ok(t)
    }

    /// The embedded weights `b̂`, when the tableau is a pair.
    pub fn b_hat(&self) -> Option<&[f64]> {
        self.embedded.as_ref().map(|e| e.b_hat.as_slice())
    }

    /// The order claimed for `b̂` (by the catalogue's citation or the tableau file), if any; the
    /// order from the order conditions is [`analysis::order_report`](crate::analysis::order_report)
    /// of [`embedded`](Self::embedded).
    pub fn embedded_order(&self) -> Option<u32> {
        self.embedded.as_ref().and_then(|e| e.order)
    }

    /// The embedded method `(A, b̂, c)` as a tableau of its own (exact when this one is), for its
    /// order conditions and its stability function; `None` without `b̂`.
    pub fn embedded(&self) -> Option<ButcherTableau> {
        let emb = self.embedded.as_ref()?;
        let exact = self.exact.as_ref().and_then(|e| {
            Some(ExactTableau {
                a: e.a.clone(),
                b: e.b_hat.clone()?,
                c: e.c.clone(),
                field: e.field,
                b_hat: None,
            })
        });
        Some(ButcherTableau {
            a: self.a.clone(),
            b: emb.b_hat.clone(),
            c: self.c.clone(),
            exact,
            embedded: None,
            published: None,
        })
    }

    /// First same as last: an explicit tableau whose first stage is `v(x_n, t_n)` (row 0 of A is
    /// zero, `c_0 = 0`) and whose last stage is `v(x_{n+1}, t_{n+1})` (the last row of A is b,
    /// `c_s = 1`), so one step's last slope is the next step's first and an accepted step costs
    /// `s − 1` v-evaluations (Bogacki–Shampine, Dormand–Prince, Tsitouras).
    pub fn is_fsal(&self) -> bool {
        let s = self.stages();
        s >= 2
            && self.is_explicit()
            && self.c[0] == 0.0
            && self.c[s - 1].to_bits() == 1f64.to_bits()
            && self.a[s - 1] == self.b
            && match &self.exact {
                Some(e) => e.a[s - 1] == e.b,
                None => true,
            }
    }

    /// A tableau from exact entries (same shape rules as [`ButcherTableau::new`]); the float
    /// entries are the nearest doubles. Every entry with a square root must use the same root.
    ///
    /// ```
    /// # use stepwise::scheme::ButcherTableau;
    /// # use stepwise::numbers::parse_exact;
    /// let e = |s: &str| parse_exact(s).unwrap();
    /// let t = ButcherTableau::from_exact(vec![vec![e("0"), e("0")], vec![e("2/3"), e("0")]],
    ///     vec![e("1/4"), e("3/4")], None).unwrap();
    /// assert_eq!(t.exact().unwrap().c[1].to_string(), "2/3");
    /// ```
    pub fn from_exact(
        a: Vec<Vec<Exact>>,
        b: Vec<Exact>,
        c: Option<Vec<Exact>>,
    ) -> Result<Self, TableauError> {
        let floats = |v: &[Exact]| v.iter().map(Exact::to_f64).collect::<Vec<f64>>();
        let mut t = Self::new(
            a.iter().map(|r| floats(r)).collect(),
            floats(&b),
            c.as_ref().map(|c| floats(c)),
        )?;
        let names = (0..a.len())
            .flat_map(|i| (0..a.len()).map(move |j| (format!("a[{i}][{j}]"), i, Some(j))))
            .chain((0..b.len()).map(|i| (format!("b[{i}]"), i, None)));
        let mut field: Option<(u64, String)> = None;
        for (name, i, j) in names {
            let v = match j {
                Some(j) => &a[i][j],
                None => &b[i],
            };
            if v.field() == 1 {
                continue;
            }
            match &field {
                None => field = Some((v.field(), name)),
                Some((d, first)) if join_fields(*d, v.field()).is_none() => {
                    return Err(TableauError::MixedRoots {
                        first: format!("{first} (sqrt({d}))"),
                        second: format!("{name} (sqrt({}))", v.field()),
                    });
                }
                Some(_) => {}
            }
        }
        let c = match c {
            Some(c) => c,
            None => a.iter().map(Exact::sum).collect(),
        };
        let d = field.map_or(1, |f| f.0);
        if let Some((i, v)) = c
            .iter()
            .enumerate()
            .find(|(_, v)| join_fields(d, v.field()).is_none())
        {
            return Err(TableauError::MixedRoots {
                first: format!("A and b (sqrt({d}))"),
                second: format!("c[{i}] (sqrt({}))", v.field()),
            });
        }
        t.c = floats(&c);
        t.exact = Some(ExactTableau {
            a,
            b,
            c,
            field: d,
            b_hat: None,
        });
        Ok(t)
    }

    /// The exact entries, when the tableau was written exactly.
    pub fn exact(&self) -> Option<&ExactTableau> {
        self.exact.as_ref()
    }

    /// The method as published, for a float tableau whose entries are the nearest doubles of
    /// longer published decimals (Tsitouras 5(4)): those decimals read as exact rationals. The
    /// doubles are what the integrators step with and what the order conditions are checked on;
    /// the certified limits of the analysis are those of this exact tableau (see
    /// [`crate::analysis::Analysis::certified`]).
    pub fn published(&self) -> Option<&ExactTableau> {
        self.published.as_deref()
    }

    /// The same float tableau carrying the exact tableau it was rounded from
    /// ([`published`](Self::published)); `None` when the tableau is exact already, the shapes
    /// differ, or some double of A or b is not the nearest double of its published entry.
    pub(crate) fn with_published(mut self, published: ExactTableau) -> Option<Self> {
        let s = self.stages();
        let rounds_to = |x: &[f64], e: &[Exact]| {
            x.len() == e.len()
                && x.iter()
                    .zip(e)
                    .all(|(x, e)| x.to_bits() == e.to_f64().to_bits())
        };
        let fits = self.exact.is_none()
            && published.a.len() == s
            && self
                .a
                .iter()
                .zip(&published.a)
                .all(|(x, e)| rounds_to(x, e))
            && rounds_to(&self.b, &published.b);
        fits.then(|| {
            self.published = Some(std::sync::Arc::new(published));
            self
        })
    }

    /// An explicit tableau from the strictly-lower rows of A, written as in a paper: row i lists
    /// `a_i0 … a_i,i-1` (row 0 is empty). Shorter rows are padded with zeros.
    pub fn explicit(rows: &[&[f64]], b: &[f64]) -> Result<Self, TableauError> {
        let s = b.len();
        let a = (0..s)
            .map(|i| {
                let mut r = vec![0.0; s];
                if let Some(given) = rows.get(i) {
                    if given.len() > i {
                        return Err(TableauError::NotSquare {
                            row: i,
                            len: given.len(),
                            stages: s,
                        });
                    }
                    r[..given.len()].copy_from_slice(given);
                }
                Ok(r)
            })
            .collect::<Result<Vec<_>, _>>()?;
        if rows.len() > s {
            return Err(TableauError::WrongLength {
                name: "b",
                len: s,
                stages: rows.len(),
            });
        }
        Self::new(a, b.to_vec(), None)
    }

    /// The number of stages s.
    pub fn stages(&self) -> usize {
        self.b.len()
    }

    /// The stage matrix A, as rows.
    pub fn a(&self) -> &[Vec<f64>] {
        &self.a
    }

    /// The weights b.
    pub fn b(&self) -> &[f64] {
        &self.b
    }

    /// The nodes c (the fraction of the step at which each stage evaluates v).
    pub fn c(&self) -> &[f64] {
        &self.c
    }

    /// True when A is strictly lower triangular: every stage is an explicit function of earlier ones.
    pub fn is_explicit(&self) -> bool {
        self.a
            .iter()
            .enumerate()
            .all(|(i, r)| r[i..].iter().all(|&v| v == 0.0))
    }

    /// True when A is lower triangular (explicit or diagonally implicit): stages can be solved one
    /// after another, each an equation of the system's size.
    pub fn is_diagonally_implicit(&self) -> bool {
        self.a
            .iter()
            .enumerate()
            .all(|(i, r)| r[i + 1..].iter().all(|&v| v == 0.0))
    }

    /// True when the nodes c equal the row sums of A (to round-off), the usual simplifying
    /// assumption under which the order conditions below are stated.
    pub fn c_is_row_sum(&self) -> bool {
        self.a.iter().zip(&self.c).all(|(r, &ci)| {
            let sum: f64 = r.iter().sum();
            (sum - ci).abs() <= 1e-14 * (1.0 + ci.abs())
        })
    }
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // exact values are intended: fractions, roots at integers
mod tests {
    use super::*;

    #[test]
    fn a_published_tableau_must_round_to_the_doubles() {
        let digits = crate::scheme::published_digits("tsitouras5").unwrap();
        let exact = digits.exact_tableau();
        let t = crate::scheme::tsitouras5().tableau().clone();
        assert!(t.published().is_some());
        let plain = ButcherTableau::new(t.a().to_vec(), t.b().to_vec(), None).unwrap();
        assert!(plain.published().is_none());
        assert!(plain.clone().with_published(exact.clone()).is_some());
        // One double an ulp off its decimal: refused.
        let mut a = t.a().to_vec();
        a[3][1] = a[3][1].next_up();
        let off = ButcherTableau::new(a, t.b().to_vec(), None).unwrap();
        assert!(off.with_published(exact.clone()).is_none());
        let mut b = t.b().to_vec();
        b[0] = b[0].next_down();
        let off = ButcherTableau::new(t.a().to_vec(), b, None).unwrap();
        assert!(off.with_published(exact.clone()).is_none());
        // An exact tableau has no use for one; nor a tableau of another shape.
        let e = |v: i64| Exact::int(v);
        let exact_t = ButcherTableau::from_exact(vec![vec![e(0)]], vec![e(1)], None).unwrap();
        assert!(exact_t.with_published(exact.clone()).is_none());
        let one = ButcherTableau::new(vec![vec![0.0]], vec![1.0], None).unwrap();
        assert!(one.with_published(exact).is_none());
        // The embedded method (float b̂) does not inherit it.
        assert!(t.embedded().unwrap().published().is_none());
    }

    #[test]
    fn rejects_bad_shapes() {
        assert_eq!(
            ButcherTableau::new(vec![], vec![], None),
            Err(TableauError::Empty)
        );
        assert!(matches!(
            ButcherTableau::new(vec![vec![0.0], vec![1.0, 0.0]], vec![0.5, 0.5], None),
            Err(TableauError::NotSquare {
                row: 0,
                len: 1,
                stages: 2
            })
        ));
        assert!(matches!(
            ButcherTableau::new(vec![vec![1.0]], vec![0.5, 0.5], None),
            Err(TableauError::WrongLength { name: "b", .. })
        ));
        assert!(matches!(
            ButcherTableau::new(vec![vec![1.0]], vec![1.0], Some(vec![1.0, 0.0])),
            Err(TableauError::WrongLength { name: "c", .. })
        ));
        assert!(matches!(
            ButcherTableau::new(vec![vec![f64::NAN]], vec![1.0], None),
            Err(TableauError::NonFinite { .. })
        ));
        assert!(ButcherTableau::explicit(&[&[], &[1.0, 2.0]], &[0.5, 0.5]).is_err());
    }

    #[test]
    fn kinds() {
        let be = ButcherTableau::new(vec![vec![1.0]], vec![1.0], None).unwrap();
        assert!(!be.is_explicit());
        assert!(be.is_diagonally_implicit());
        let gauss = ButcherTableau::new(
            vec![vec![0.25, -0.1], vec![0.6, 0.25]],
            vec![0.5, 0.5],
            None,
        )
        .unwrap();
        assert!(!gauss.is_diagonally_implicit());
    }
}
