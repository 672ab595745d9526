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
}

impl ExactTableau {
    /// True when `c` is exactly the row sums of A.
    pub fn c_is_row_sum(&self) -> bool {
        self.a.iter().zip(&self.c).all(|(r, ci)| {
            let sum = r.iter().fold(Exact::zero(), |acc, v| &acc + v);
            &sum == ci
        })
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
        })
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
            None => a
                .iter()
                .map(|r| r.iter().fold(Exact::zero(), |acc, v| &acc + v))
                .collect(),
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
        t.exact = Some(ExactTableau { a, b, c, field: d });
        Ok(t)
    }

    /// The exact entries, when the tableau was written exactly.
    pub fn exact(&self) -> Option<&ExactTableau> {
        self.exact.as_ref()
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
