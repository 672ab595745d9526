//! The stability function `R(z) = P(z)/Q(z)` of a Runge–Kutta method, exactly from its tableau.
//!
//! One step of the method on the test equation `dx/dt = λx` multiplies x by `R(z)`, `z = λΔt`:
//! the amplification factor. From the tableau,
//! `P(z) = det(I − zA + z𝟙bᵀ)`, `Q(z) = det(I − zA)`.
//! For explicit methods Q = 1 and `P(z) = 1 + Σ_k (bᵀA^{k−1}𝟙) z^k`, a polynomial of degree ≤ s;
//! polynomials must blow up as z grows, which is why every explicit method has a stability limit.
//!
//! # References
//! E. Hairer and G. Wanner, Solving Ordinary Differential Equations II, 2nd ed., Springer 1996,
//! Section IV.3, Proposition 3.2 (the determinant formula).

use super::exact_poly::{ExactPoly, Extent};
use super::isolate::{IntPoly, first_sign_change_int};
use super::poly::Polynomial;
use crate::scheme::ButcherTableau;
use crate::scheme::exact::Exact;
use num_bigint::BigInt;
use num_complex::Complex64;
use num_integer::Integer;
use num_rational::BigRational;
use num_traits::{One, Signed, Zero};

/// The most field operations spent on the exact P and Q of one tableau (about s·nnz(A) for an
/// explicit tableau, s⁴ for an implicit one); beyond it R is computed in floating point only.
pub const MAX_EXACT_WORK: usize = 400_000;

/// The highest degree of `|Q|² − |P|²` whose roots are isolated exactly (Sturm sequences);
/// beyond it the floating-point root finder is used.
pub const MAX_EXACT_MARGIN_DEGREE: usize = 40;

/// Below this fraction of its a-priori bound, a computed coefficient of P or Q is an exact zero
/// (it arises from cancellation, e.g. SDIRK2's `z²` term of P, which vanishes for γ = 1 − 1/√2).
const COEFF_RTOL: f64 = 1e-13;

/// `R(z) = P(z)/Q(z)`, numerator and denominator in increasing powers of z, `P(0) = Q(0) = 1`.
#[derive(Debug, Clone, PartialEq)]
pub struct StabilityFunction {
    p: Polynomial,
    q: Polynomial,
    exact: Option<(ExactPoly, ExactPoly)>,
    stages: Option<std::sync::Arc<ExplicitStages>>,
    /// The exact diagonal of a diagonally implicit tableau: `Q = Π (1 − a_ii z)`, so the poles
    /// of R are known exactly (used by the certified threshold factor).
    diagonal: Option<Vec<Exact>>,
    /// P on an integer scale, for the exact isolation of many-stage limits (and of a float
    /// tableau's published P).
    integer: Option<std::sync::Arc<IntegerForm>>,
    /// The exact P and Q of a float tableau's published decimals
    /// ([`ButcherTableau::published`]), behind its certified limits.
    published: Option<std::sync::Arc<(ExactPoly, ExactPoly)>>,
    /// True when the exact limits are isolated on [`Self::integer`] although the margins are
    /// of Sturm's degrees: P's coefficients are longer than [`LONG_COEFFICIENT_BITS`].
    prefer_integer: bool,
}

/// Past this many bits in a numerator or denominator of an exact polynomial P (Q = 1), its
/// limits are isolated on P's integer form ([`super::isolate`]: modular gcds, Descartes) rather
/// than by Sturm sequences over ℚ, whose remainders grow with the coefficients: Tsitouras 5's
/// 85-digit decimals as a tableau file give coefficients of up to 1420 bits, 2 s by Sturm and
/// milliseconds by the integer isolation. Tableaux of fractions and short decimals stay far
/// below it.
pub const LONG_COEFFICIENT_BITS: u64 = 1024;

/// A rational polynomial R on a scale where its coefficients are integers:
/// `P(Dσ) = N(σ)/N(0)` with coprime integer coefficients of N, `N(0) > 0` and `D > 0` (the
/// common denominator of an explicit tableau's A, which keeps N small: for SSP(s,2),
/// `N(σ) = s + (s−1)((1 + σ)^s − 1)`-like binomials instead of `(s−1)^s`-sized numerators).
/// Every limit of a many-stage method is the first sign change of an integer polynomial built
/// from N ([`super::isolate`]).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct IntegerForm {
    /// N.
    pub(crate) n: IntPoly,
    /// D.
    pub(crate) scale: BigInt,
}

impl IntegerForm {
    fn new(p: &ExactPoly, scale: BigInt) -> Option<Self> {
        let d = BigRational::from_integer(scale.clone());
        let mut pow = BigRational::one();
        let mut r = Vec::with_capacity(p.coeffs().len());
        for v in p.coeffs() {
            // On the scale 1 the coefficients as they are (a product reduces by a gcd).
            r.push(if scale.is_one() {
                v.as_rational()?.clone()
            } else {
                v.as_rational()? * &pow
            });
            pow *= &d;
        }
        let n = IntPoly::from_rationals(&r);
        n.coeffs()
            .first()?
            .is_positive()
            .then_some(Self { n, scale })
    }

    /// `N(±σ)` (`negate`: the minus sign).
    fn along_real(&self, negate: bool) -> IntPoly {
        IntPoly::new(
            self.n
                .coeffs()
                .iter()
                .enumerate()
                .map(|(k, v)| if negate && k % 2 == 1 { -v } else { v.clone() })
                .collect(),
        )
    }

    /// The certified extent of `R(−τ) ≥ 0` from 0 (τ in R's own variable).
    pub(crate) fn nonnegative_extent(&self) -> Option<Extent> {
        let d = BigRational::from_integer(self.scale.clone());
        first_sign_change_int(&self.along_real(true)).map(|e| e.scaled(&d))
    }

    /// The certified extent of `|R(dτ)| ≤ 1` from 0 along the ray of direction `d`.
    pub(crate) fn ray_extent(&self, d: Complex64) -> Option<Extent> {
        let (dr, di) = (
            BigRational::from_float(d.re)?,
            BigRational::from_float(d.im)?,
        );
        let scale = BigRational::from_integer(self.scale.clone());
        let n0 = self.n.coeffs()[0].clone();
        let c0 = IntPoly::new(vec![n0.clone()]);
        if di.is_zero() {
            // R(dτ) = N(∓σ)/N(0) with σ = |d|τ/D: |R| ≤ 1 exactly where N(0) ∓ N(∓σ) ≥ 0.
            let m = self.along_real(dr.is_negative());
            let minus = c0.add_scaled(&m, &BigInt::from(-1));
            let plus = c0.add_scaled(&m, &BigInt::one());
            let e = first_sign_change_int(&minus)?.min(first_sign_change_int(&plus)?);
            return Some(e.scaled(&(scale / dr.abs())));
        }
        if dr.is_zero() {
            // |N(iσ)|² = E(σ²)² + σ² O(σ²)²: a margin of degree s in t = σ².
            let part = |odd: usize| {
                IntPoly::new(
                    self.n
                        .coeffs()
                        .iter()
                        .skip(odd)
                        .step_by(2)
                        .enumerate()
                        .map(|(j, v)| if j % 2 == 1 { -v } else { v.clone() })
                        .collect(),
                )
            };
            let (e, o) = (part(0), part(1));
            let t_o2 = IntPoly::new(vec![BigInt::zero(), BigInt::one()]).mul(&o.mul(&o));
            let margin = IntPoly::new(vec![&n0 * &n0])
                .add_scaled(&e.mul(&e), &BigInt::from(-1))
                .add_scaled(&t_o2, &BigInt::from(-1));
            let ext = first_sign_change_int(&margin)?.sqrt();
            return Some(ext.scaled(&(scale / di.abs())));
        }
        // d = w/L with a Gaussian integer w: σ = dτ/D = wρ, ρ = τ/(LD); the margin
        // N(0)² − |Σ c_k w^k ρ^k|² has degree 2s.
        let l = dr.denom().lcm(di.denom());
        let (wr, wi) = ((&dr * &l).to_integer(), (&di * &l).to_integer());
        let (mut pr, mut pi) = (BigInt::one(), BigInt::zero());
        let (mut re, mut im) = (Vec::new(), Vec::new());
        for c in self.n.coeffs() {
            re.push(c * &pr);
            im.push(c * &pi);
            let nr = &pr * &wr - &pi * &wi;
            pi = &pr * &wi + &pi * &wr;
            pr = nr;
        }
        let (re, im) = (IntPoly::new(re), IntPoly::new(im));
        let margin = IntPoly::new(vec![&n0 * &n0])
            .add_scaled(&re.mul(&re), &BigInt::from(-1))
            .add_scaled(&im.mul(&im), &BigInt::from(-1));
        let ext = first_sign_change_int(&margin)?;
        Some(ext.scaled(&(BigRational::from_integer(l) * scale)))
    }
}

/// Above this many stages an explicit method's R is evaluated through its stages (see
/// [`StabilityFunction::has_stage_evaluation`]): the monomial coefficients of a degree-100
/// polynomial cancel catastrophically (`(1 + z/99)^100` at z = −198 loses every digit).
pub const STAGE_EVALUATION_ABOVE: usize = 16;

/// The stages of an explicit tableau, for evaluating `R(z) = 1 + z bᵀ g` with
/// `g_i = 1 + z Σ_{j<i} a_ij g_j`: exactly how the method treats `dx/dt = λx`, as well
/// conditioned as the method itself.
#[derive(Debug, Clone, PartialEq)]
struct ExplicitStages {
    /// Row i holds `(j, a_ij)` for the non-zero entries.
    rows: Vec<Vec<(usize, f64)>>,
    b: Vec<f64>,
}

impl ExplicitStages {
    fn eval<T>(&self, z: T) -> T
    where
        T: Copy
            + std::ops::Add<Output = T>
            + std::ops::Mul<Output = T>
            + std::ops::Mul<f64, Output = T>
            + From<f64>,
    {
        let mut g: Vec<T> = Vec::with_capacity(self.b.len());
        for row in &self.rows {
            let sum = row.iter().fold(T::from(0.0), |acc, &(j, a)| acc + g[j] * a);
            g.push(T::from(1.0) + z * sum);
        }
        let sum = self
            .b
            .iter()
            .zip(&g)
            .fold(T::from(0.0), |acc, (&b, &gi)| acc + gi * b);
        T::from(1.0) + z * sum
    }
}

impl StabilityFunction {
    /// From numerator and denominator polynomials.
    pub fn new(p: Polynomial, q: Polynomial) -> Self {
        Self {
            p,
            q,
            exact: None,
            stages: None,
            diagonal: None,
            integer: None,
            published: None,
            prefer_integer: false,
        }
    }

    /// From exact numerator and denominator polynomials (the floats are their nearest doubles).
    pub fn from_exact(p: ExactPoly, q: ExactPoly) -> Self {
        let mut r = Self::from_exact_unscaled(p, q);
        r.integer = r.integer_form_at(BigInt::one());
        r
    }

    fn from_exact_unscaled(p: ExactPoly, q: ExactPoly) -> Self {
        Self {
            p: p.to_float(),
            q: q.to_float(),
            exact: Some((p, q)),
            stages: None,
            diagonal: None,
            integer: None,
            published: None,
            prefer_integer: false,
        }
    }

    /// The [`IntegerForm`] at scale D, for a polynomial R with rational coefficients beyond
    /// [`MAX_EXACT_MARGIN_DEGREE`].
    /// Of the scales 1 and D, the one with the smaller integer coefficients is kept: D (the
    /// common denominator of A) suits SSP(s,2), whose p_k have denominators (s−1)^{k−1}, but not
    /// a chain tableau, whose p_k are products of different entries.
    fn integer_form_at(&self, scale: BigInt) -> Option<std::sync::Arc<IntegerForm>> {
        let (p, q) = self.exact()?;
        if q.degree() != Some(0) || 2 * p.degree().unwrap_or(0) <= MAX_EXACT_MARGIN_DEGREE {
            return None;
        }
        let p = p.scale(&q.coeffs()[0].inv().expect("Q(0) ≠ 0"));
        let plain = IntegerForm::new(&p, BigInt::one())?;
        // D^k grows by bits(D) per power: only a small D can pay off.
        if scale.is_one() || scale.bits() > 64 {
            return Some(std::sync::Arc::new(plain));
        }
        let size = |f: &IntegerForm| f.n.coeffs().iter().map(|v| v.bits()).sum::<u64>();
        let scaled = IntegerForm::new(&p, scale).filter(|f| size(f) < size(&plain));
        Some(std::sync::Arc::new(scaled.unwrap_or(plain)))
    }

    /// The exact P and Q, when the tableau was exact and small enough (see [`MAX_EXACT_WORK`]).
    pub fn exact(&self) -> Option<(&ExactPoly, &ExactPoly)> {
        self.exact.as_ref().map(|(p, q)| (p, q))
    }

    /// The exact P and Q the certified limits are those of: [`exact`](Self::exact) for an exact
    /// tableau; for an explicit float tableau that carries its published decimals
    /// ([`ButcherTableau::published`]: Tsitouras 5(4)) the R of those decimals read exactly,
    /// while [`numerator`](Self::numerator) stays the R of the doubles (what the method steps
    /// with). Its limits are isolated on P's integer form ([`super::isolate`]).
    ///
    /// ```
    /// # use stepwise::analysis::StabilityFunction;
    /// let r = StabilityFunction::from_tableau(stepwise::scheme::tsitouras5().tableau());
    /// assert!(r.exact().is_none());
    /// let (p, q) = r.certified_exact().unwrap();
    /// assert_eq!((p.degree(), q.degree()), (Some(6), Some(0)));
    /// // Σb of the decimals is 1 − 1.4e-85; of the doubles, 1 − 2.2e-16.
    /// assert_ne!(p.coeffs()[1], stepwise::scheme::exact::Exact::one());
    /// assert_eq!(p.coeffs()[1].to_f64(), 1.0);
    /// assert_eq!(r.numerator().coeffs()[1], 1.0 - f64::EPSILON);
    /// ```
    pub fn certified_exact(&self) -> Option<(&ExactPoly, &ExactPoly)> {
        self.exact()
            .or_else(|| self.published.as_deref().map(|(p, q)| (p, q)))
    }

    /// The stability function of a tableau.
    ///
    /// ```
    /// # use stepwise::analysis::StabilityFunction;
    /// let r = StabilityFunction::from_tableau(stepwise::scheme::rk4().tableau());
    /// let want = [1.0, 1.0, 0.5, 1.0 / 6.0, 1.0 / 24.0];
    /// for (got, want) in r.numerator().coeffs().iter().zip(want) {
    ///     approx::assert_relative_eq!(*got, want, max_relative = 1e-15);
    /// }
    /// assert_eq!(r.denominator().coeffs(), &[1.0]);
    /// ```
    pub fn from_tableau(t: &ButcherTableau) -> Self {
        let mut r = Self::from_tableau_coefficients(t);
        if r.exact.is_some()
            && !t.is_explicit()
            && t.is_diagonally_implicit()
            && let Some(e) = t.exact()
        {
            r.diagonal = Some((0..t.stages()).map(|i| e.a[i][i].clone()).collect());
        }
        // The common denominator of A keeps the integer form of P small.
        let scale = t
            .exact()
            .filter(|e| e.field == 1)
            .and_then(|e| {
                e.a.iter().flatten().try_fold(BigInt::one(), |l, v| {
                    v.as_rational().map(|r| l.lcm(r.denom()))
                })
            })
            .unwrap_or_else(BigInt::one);
        r.integer = r.integer_form_at(scale);
        if r.integer.is_none()
            && let Some((p, q)) = r.exact()
            && q.degree() == Some(0)
            && q.coeffs()[0] == Exact::one()
            && p.coeffs().iter().any(|c| {
                c.as_rational()
                    .is_some_and(|v| v.numer().bits().max(v.denom().bits()) > LONG_COEFFICIENT_BITS)
            })
            && let Some(form) = IntegerForm::new(p, BigInt::one())
        {
            r.integer = Some(std::sync::Arc::new(form));
            r.prefer_integer = true;
        }
        if r.exact.is_none()
            && let Some((p, form)) = published_polynomial(t)
        {
            r.integer = Some(std::sync::Arc::new(form));
            r.published = Some(std::sync::Arc::new((p, ExactPoly::constant(Exact::one()))));
        }
        if t.is_explicit() && t.stages() > STAGE_EVALUATION_ABOVE {
            r.stages = Some(std::sync::Arc::new(ExplicitStages {
                rows: t
                    .a()
                    .iter()
                    .map(|row| {
                        row.iter()
                            .enumerate()
                            .filter(|(_, v)| **v != 0.0)
                            .map(|(j, &v)| (j, v))
                            .collect()
                    })
                    .collect(),
                b: t.b().to_vec(),
            }));
        }
        r
    }

    /// True when R is evaluated through the stages of an explicit tableau of more than
    /// [`STAGE_EVALUATION_ABOVE`] stages rather than from P's coefficients.
    pub fn has_stage_evaluation(&self) -> bool {
        self.stages.is_some()
    }

    /// The bits of everything the floating-point analysis reads (P's and Q's coefficients, the
    /// stages of a stage-evaluated method): equal keys give equal float ray limits.
    pub(crate) fn float_identity(&self) -> Vec<u64> {
        let mut key = vec![self.p.coeffs().len() as u64, self.q.coeffs().len() as u64];
        key.extend(
            self.p
                .coeffs()
                .iter()
                .chain(self.q.coeffs())
                .map(|c| c.to_bits()),
        );
        if let Some(st) = &self.stages {
            key.push(st.rows.len() as u64);
            for row in &st.rows {
                key.push(row.len() as u64);
                key.extend(row.iter().flat_map(|&(j, a)| [j as u64, a.to_bits()]));
            }
            key.extend(st.b.iter().map(|b| b.to_bits()));
        }
        key
    }

    /// The exact diagonal of A when the tableau is exact and diagonally implicit
    /// (`Q = Π (1 − a_ii z)`).
    pub(crate) fn exact_diagonal(&self) -> Option<&[Exact]> {
        self.diagonal.as_deref()
    }

    /// P on an integer scale, for a polynomial R with rational coefficients whose margins are
    /// beyond [`MAX_EXACT_MARGIN_DEGREE`] (or whose coefficients are longer than
    /// [`LONG_COEFFICIENT_BITS`], or which comes from published decimals).
    pub(crate) fn integer_form(&self) -> Option<&IntegerForm> {
        self.integer.as_deref()
    }

    /// True when the limits of an exact R are isolated on its integer form although its margins
    /// are of Sturm's degrees (coefficients longer than [`LONG_COEFFICIENT_BITS`]).
    pub(crate) fn prefers_integer_isolation(&self) -> bool {
        self.prefer_integer
    }

    /// The number of stages behind the stage evaluation, if any.
    pub(crate) fn stage_count(&self) -> Option<usize> {
        self.stages.as_ref().map(|s| s.b.len())
    }

    fn from_tableau_coefficients(t: &ButcherTableau) -> Self {
        if let Some(r) = exact_from_tableau(t) {
            return r;
        }
        let s = t.stages();
        let (a, b) = (t.a(), t.b());
        if t.is_explicit() {
            // p_k = bᵀ A^{k-1} 𝟙, computed as repeated products with A (exact zeros stay exact).
            let mut v = vec![1.0; s];
            let mut p = vec![1.0];
            for _ in 0..s {
                p.push(b.iter().zip(&v).map(|(x, y)| x * y).sum());
                v = (0..s)
                    .map(|i| (0..s).map(|j| a[i][j] * v[j]).sum())
                    .collect();
            }
            return Self::new(Polynomial::new(p), Polynomial::constant(1.0));
        }
        let m_q: Vec<Vec<f64>> = a.to_vec();
        let m_p: Vec<Vec<f64>> = (0..s)
            .map(|i| (0..s).map(|j| a[i][j] - b[j]).collect())
            .collect();
        Self::new(det_i_minus_zm(&m_p), det_i_minus_zm(&m_q))
    }

    /// The numerator P.
    pub fn numerator(&self) -> &Polynomial {
        &self.p
    }

    /// The denominator Q.
    pub fn denominator(&self) -> &Polynomial {
        &self.q
    }

    /// The amplification factor `R(z)` at complex `z = λΔt`.
    ///
    /// ```
    /// # use stepwise::analysis::StabilityFunction;
    /// # use num_complex::Complex64;
    /// let fe = StabilityFunction::from_tableau(stepwise::scheme::forward_euler().tableau());
    /// assert_eq!(fe.amplification(Complex64::new(-11.0, 0.0)), Complex64::new(-10.0, 0.0));
    /// ```
    pub fn amplification(&self, z: Complex64) -> Complex64 {
        match &self.stages {
            Some(st) => st.eval(z),
            None => self.p.eval_complex(z) / self.q.eval_complex(z),
        }
    }

    /// R at a real point.
    pub fn amplification_real(&self, x: f64) -> f64 {
        match &self.stages {
            Some(st) => st.eval(x),
            None => self.p.eval(x) / self.q.eval(x),
        }
    }

    /// The Taylor coefficients of R about a real `x0` (the first `n`), through the stages of a
    /// large explicit tableau (truncated power series in `w = z − x0`); `None` otherwise.
    pub(crate) fn stage_taylor(&self, x0: f64, n: usize) -> Option<Vec<f64>> {
        let st = self.stages.as_ref()?;
        // g_i(w) = 1 + (x0 + w) Σ_j a_ij g_j(w), a polynomial of degree ≤ i in w; truncated
        // to n terms, the work is about s³/6.
        let times_z = |v: &[f64], len: usize| -> Vec<f64> {
            let at = |i: usize| v.get(i).copied().unwrap_or(0.0);
            (0..len)
                .map(|k| x0 * at(k) + if k > 0 { at(k - 1) } else { 0.0 })
                .collect::<Vec<f64>>()
        };
        let mut g: Vec<Vec<f64>> = Vec::with_capacity(st.b.len());
        for (i, row) in st.rows.iter().enumerate() {
            let len = (i + 1).min(n);
            let mut sum = vec![0.0; len];
            for &(j, a) in row {
                for (s, v) in sum.iter_mut().zip(&g[j]) {
                    *s += a * v;
                }
            }
            let mut gi = times_z(&sum, len);
            gi[0] += 1.0;
            g.push(gi);
        }
        let len = (st.b.len() + 1).min(n);
        let mut sum = vec![0.0; len];
        for (&b, gi) in st.b.iter().zip(&g) {
            for (s, v) in sum.iter_mut().zip(gi) {
                *s += b * v;
            }
        }
        let mut out = times_z(&sum, len);
        out[0] += 1.0;
        out.resize(n, 0.0);
        Some(out)
    }

    /// True when R is a polynomial (Q constant): every explicit method.
    pub fn is_polynomial(&self) -> bool {
        self.q.degree() == Some(0)
    }

    /// The first `n` Taylor coefficients of R about 0.
    pub fn taylor(&self, n: usize) -> Vec<f64> {
        series_quotient(self.p.coeffs(), self.q.coeffs(), n)
    }

    /// `lim_{|z|→∞} |R(z)|`: 0 when deg P < deg Q, `None` (infinite) when deg P > deg Q.
    pub fn at_infinity(&self) -> Option<f64> {
        let (dp, dq) = (self.p.degree().unwrap_or(0), self.q.degree().unwrap_or(0));
        match dp.cmp(&dq) {
            std::cmp::Ordering::Less => Some(0.0),
            std::cmp::Ordering::Equal => Some((self.p.coeffs()[dp] / self.q.coeffs()[dq]).abs()),
            std::cmp::Ordering::Greater => None,
        }
    }

    /// `|Q(dτ)|² − |P(dτ)|²` with exact coefficients, for exact R and a direction `d` (every
    /// double is an exact dyadic rational), when its degree is at most
    /// [`MAX_EXACT_MARGIN_DEGREE`].
    pub fn exact_ray_margin(&self, d: Complex64) -> Option<ExactPoly> {
        self.exact_ray_margin_upto(d, MAX_EXACT_MARGIN_DEGREE)
    }

    /// [`Self::exact_ray_margin`] up to margin degree `max_degree`.
    pub(crate) fn exact_ray_margin_upto(
        &self,
        d: Complex64,
        max_degree: usize,
    ) -> Option<ExactPoly> {
        let (p, q) = self.exact()?;
        let deg = 2 * p.degree().unwrap_or(0).max(q.degree().unwrap_or(0));
        if deg > max_degree {
            return None;
        }
        let (dr, di) = (Exact::from_f64(d.re)?, Exact::from_f64(d.im)?);
        let parts = |c: &ExactPoly| {
            // c_k d^k = re_k + i im_k, with d^k carried along.
            let (mut pr, mut pi) = (Exact::one(), Exact::zero());
            let (mut re, mut im) = (Vec::new(), Vec::new());
            for v in c.coeffs() {
                re.push(v * &pr);
                im.push(v * &pi);
                let nr = &(&pr * &dr) - &(&pi * &di);
                pi = &(&pr * &di) + &(&pi * &dr);
                pr = nr;
            }
            (ExactPoly::new(re), ExactPoly::new(im))
        };
        let square = |c: &ExactPoly| {
            let (re, im) = parts(c);
            re.mul(&re).add_scaled(&im.mul(&im), &Exact::one())
        };
        Some(square(q).add_scaled(&square(p), &Exact::int(-1)))
    }

    /// `|Q(dτ)|² − |P(dτ)|²` as a real polynomial in τ ≥ 0 along the ray of direction `d`, with
    /// the matching term-magnitude polynomial: `|R(dτ)| ≤ 1` exactly where it is ≥ 0.
    pub fn ray_margin(&self, d: Complex64) -> (Polynomial, Polynomial) {
        let (pp, ps) = modulus_squared(self.p.coeffs(), d);
        let (qq, qs) = modulus_squared(self.q.coeffs(), d);
        (qq.add_scaled(&pp, -1.0), qs.add_scaled(&ps, 1.0))
    }
}

/// The exact R of an exact tableau: `p_k = bᵀA^{k−1}𝟙` for explicit ones, Faddeev–LeVerrier in
/// ℚ(√d) otherwise; `None` beyond [`MAX_EXACT_WORK`].
fn exact_from_tableau(t: &ButcherTableau) -> Option<StabilityFunction> {
    let e = t.exact()?;
    let s = t.stages();
    let (a, b) = (&e.a, &e.b);
    if t.is_explicit() {
        let nnz: usize = a
            .iter()
            .map(|r| r.iter().filter(|v| !v.is_zero()).count())
            .sum();
        // Rational entries: integers on a common denominator, no gcd per product (40 stages:
        // half of `info`'s time went into the rational products below).
        if let Some(p) = explicit_integer_path(e, nnz) {
            return Some(StabilityFunction::from_exact_unscaled(
                p,
                ExactPoly::constant(Exact::one()),
            ));
        }
        if s.saturating_mul(nnz + s) > MAX_EXACT_WORK {
            return None;
        }
        // the nonzero entries of each row once: s steps of `nnz` products, not s³ zero tests
        let sparse = crate::scheme::exact::nonzero_entries;
        let rows: Vec<_> = a.iter().map(|r| sparse(r)).collect();
        let b = sparse(b);
        let mut v = vec![Exact::one(); s];
        let mut p = vec![Exact::one()];
        for _ in 0..s {
            p.push(dot(&b, &v));
            v = rows.iter().map(|row| dot(row, &v)).collect();
        }
        return Some(StabilityFunction::from_exact_unscaled(
            ExactPoly::new(p),
            ExactPoly::constant(Exact::one()),
        ));
    }
    if s.saturating_pow(4) > MAX_EXACT_WORK {
        return None;
    }
    let m_p: Vec<Vec<Exact>> = a
        .iter()
        .map(|r| r.iter().zip(b).map(|(x, y)| x - y).collect())
        .collect();
    Some(StabilityFunction::from_exact_unscaled(
        exact_det_i_minus_zm(&m_p),
        exact_det_i_minus_zm(a),
    ))
}

/// The exact P of an explicit float tableau's published decimals
/// ([`ButcherTableau::published`]) and its [`IntegerForm`]: every limit of the published
/// method is then the first sign change of an integer polynomial. Sturm sequences over ℚ on
/// its 1420-bit coefficients would cost about two seconds (Tsitouras 5); the integer isolation
/// costs milliseconds.
fn published_polynomial(t: &ButcherTableau) -> Option<(ExactPoly, IntegerForm)> {
    let e = t.published().filter(|_| t.is_explicit())?;
    let nnz = e.a.iter().flatten().filter(|v| !v.is_zero()).count();
    let p = explicit_integer_path(e, nnz)?;
    // On the scale 1 (the limits in R's own variable: the threshold factor's largest good
    // radius is then a double itself, not a double times D rounded down).
    let form = IntegerForm::new(&p, BigInt::one())?;
    Some((p, form))
}

/// The most stages for which an explicit rational tableau beyond [`MAX_EXACT_WORK`] still gets
/// its exact P, by integer arithmetic on a common denominator (see [`explicit_integer_path`]):
/// every tableau the parser accepts.
pub const MAX_INTEGER_PATH_STAGES: usize = crate::scheme::MAX_STAGES;

/// The most 64-bit word operations spent on [`explicit_integer_path`] (about 10 s at
/// [`MAX_INTEGER_PATH_STAGES`] stages with 32-bit denominators); beyond it P is float only.
pub const MAX_INTEGER_PATH_WORDS: f64 = 5e9;

/// `p_k = bᵀA^{k−1}𝟙` for a rational explicit tableau of at most [`MAX_INTEGER_PATH_STAGES`]
/// stages: with `A = Â/D`, `b = b̂/E` (integer Â, b̂), `v_k = Â v_{k−1}` are integer vectors and
/// `p_k = b̂ᵀ v_{k−1} / (E D^{k−1})`; no gcd is taken on the way. `v_k` vanishes in its first k
/// entries (A is strictly lower triangular), so the work is about `s·nnz/3` multiply-adds of
/// numbers growing by `log₂(D·s)` bits per step (bounded by [`MAX_INTEGER_PATH_WORDS`]).
fn explicit_integer_path(e: &crate::scheme::ExactTableau, nnz: usize) -> Option<ExactPoly> {
    use num_bigint::BigInt;
    let s = e.b.len();
    if e.field != 1 || s > MAX_INTEGER_PATH_STAGES || nnz > s * s {
        return None;
    }
    let crate::scheme::IntegerTableau {
        d,
        rows,
        e: eb,
        b: bh,
    } = e.integer_form()?;
    // Work estimate: s/3 · nnz products of numbers of about s·(bits(D) + log₂ s)/2 bits.
    let entry_bits = rows
        .iter()
        .flatten()
        .map(|(_, a)| a.bits())
        .max()
        .unwrap_or(1) as f64;
    let growth = entry_bits + (s as f64).log2() + 1.0;
    let words = s as f64 / 3.0 * nnz as f64 * (s as f64 * growth / 2.0 / 64.0 + 1.0);
    if words > MAX_INTEGER_PATH_WORDS {
        return None;
    }
    let mut v: Vec<BigInt> = vec![BigInt::from(1); s];
    let mut p = vec![Exact::one()];
    let mut den = eb.clone();
    for _ in 0..s {
        let num: BigInt = bh
            .iter()
            .zip(&v)
            .filter(|(_, y)| !y.is_zero())
            .map(|(x, y)| x * y)
            .sum();
        p.push(Exact::rational(crate::scheme::exact::reduced(
            num,
            den.clone(),
        )));
        // In place: unit entries (SSP(s,2)'s Â is all ones) are additions, no temporaries.
        // v vanishes before its first nonzero entry (the k-th after k steps): skip those
        // columns of each row (sorted by column) without looking at them.
        let mut tmp = BigInt::zero();
        let first = v.iter().position(|x| !x.is_zero()).unwrap_or(s);
        v = rows
            .iter()
            .map(|row| {
                let mut acc = BigInt::zero();
                let start = row.partition_point(|(j, _)| *j < first);
                for (j, a) in &row[start..] {
                    let vj = &v[*j];
                    if vj.is_zero() {
                        continue;
                    }
                    if a.is_one() {
                        acc += vj;
                    } else {
                        tmp.clone_from(vj);
                        tmp *= a;
                        acc += &tmp;
                    }
                }
                acc
            })
            .collect();
        den *= &d;
    }
    Some(ExactPoly::new(p))
}

/// `Σ xⱼ yⱼ` over the nonzero entries `(j, xⱼ)` of a sparse row.
fn dot(x: &[(usize, Exact)], y: &[Exact]) -> Exact {
    x.iter()
        .filter(|(j, _)| !y[*j].is_zero())
        .fold(Exact::zero(), |acc, (j, a)| &acc + &(a * &y[*j]))
}

/// `det(I − zM)` exactly, by the Faddeev–LeVerrier recursion (divisions by k only).
#[allow(non_snake_case)]
fn exact_det_i_minus_zm(m: &[Vec<Exact>]) -> ExactPoly {
    let s = m.len();
    let matmul = |X: &Vec<Vec<Exact>>, Y: &Vec<Vec<Exact>>| -> Vec<Vec<Exact>> {
        (0..s)
            .map(|i| {
                (0..s)
                    .map(|j| {
                        (0..s)
                            .filter(|&k| !X[i][k].is_zero() && !Y[k][j].is_zero())
                            .fold(Exact::zero(), |acc, k| &acc + &(&X[i][k] * &Y[k][j]))
                    })
                    .collect()
            })
            .collect()
    };
    let M: Vec<Vec<Exact>> = m.to_vec();
    let mut out = vec![Exact::one()];
    let mut Mk: Vec<Vec<Exact>> = (0..s)
        .map(|i| {
            (0..s)
                .map(|j| if i == j { Exact::one() } else { Exact::zero() })
                .collect()
        })
        .collect();
    for k in 1..=s {
        let AM = matmul(&M, &Mk);
        let tr = (0..s).fold(Exact::zero(), |acc, i| &acc + &AM[i][i]);
        let c = -&(&tr * &Exact::frac(1, k as i64));
        // char poly det(λI − M) = Σ c_{s−k} λ^{s−k}; det(I − zM) = Σ_k c_{s−k} z^k.
        out.push(c.clone());
        Mk = AM;
        for (i, row) in Mk.iter_mut().enumerate() {
            row[i] = &row[i] + &c;
        }
    }
    ExactPoly::new(out)
}

/// `|Σ c_k (dτ)^k|²` as a polynomial in τ (real coefficients), and its term-magnitude bound.
fn modulus_squared(c: &[f64], d: Complex64) -> (Polynomial, Polynomial) {
    let n = c.len();
    if n == 0 {
        return (Polynomial::new(vec![]), Polynomial::new(vec![]));
    }
    let pow: Vec<Complex64> = (0..n).map(|k| d.powu(k as u32)).collect();
    let mut v = vec![0.0; 2 * n - 1];
    let mut s = vec![0.0; 2 * n - 1];
    for j in 0..n {
        for k in 0..n {
            let term = c[j] * c[k] * (pow[j] * pow[k].conj()).re;
            v[j + k] += term;
            s[j + k] += (c[j] * c[k]).abs() * d.norm().powi((j + k) as i32);
        }
    }
    (Polynomial::new(v), Polynomial::new(s))
}

/// `det(I − zM)` by the Faddeev–LeVerrier recursion on M's characteristic polynomial, with
/// coefficients that cancel below their a-priori bound `C(s,k) ρ^k` set to zero.
#[allow(non_snake_case)]
fn det_i_minus_zm(m: &[Vec<f64>]) -> Polynomial {
    let s = m.len();
    let matmul = |X: &Vec<Vec<f64>>, Y: &Vec<Vec<f64>>| -> Vec<Vec<f64>> {
        (0..s)
            .map(|i| {
                (0..s)
                    .map(|j| (0..s).map(|k| X[i][k] * Y[k][j]).sum())
                    .collect()
            })
            .collect()
    };
    let M: Vec<Vec<f64>> = m.to_vec();
    // char poly det(λI − M) = λ^s + c_{s-1} λ^{s-1} + … + c_0; det(I − zM) = Σ_k c_{s-k} z^k.
    let mut coeff = vec![0.0; s + 1];
    coeff[s] = 1.0;
    let mut Mk: Vec<Vec<f64>> = (0..s)
        .map(|i| (0..s).map(|j| f64::from(i == j)).collect())
        .collect();
    for k in 1..=s {
        let AM = matmul(&M, &Mk);
        let tr: f64 = (0..s).map(|i| AM[i][i]).sum();
        let c = -tr / k as f64;
        coeff[s - k] = c;
        Mk = AM;
        for (i, row) in Mk.iter_mut().enumerate() {
            row[i] += c;
        }
    }
    let rho = m
        .iter()
        .map(|r| r.iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let mut binom = 1.0;
    let mut out = Vec::with_capacity(s + 1);
    for k in 0..=s {
        let v = coeff[s - k];
        let bound = binom * rho.powi(k as i32);
        out.push(if k > 0 && v.abs() <= COEFF_RTOL * bound {
            0.0
        } else {
            v
        });
        binom = binom * (s - k) as f64 / (k + 1) as f64;
    }
    Polynomial::new(out)
}

/// Taylor coefficients of `p/q` (q(0) ≠ 0) up to order n − 1.
pub(crate) fn series_quotient(p: &[f64], q: &[f64], n: usize) -> Vec<f64> {
    let mut r = vec![0.0; n];
    for k in 0..n {
        let mut v = p.get(k).copied().unwrap_or(0.0);
        for j in 1..=k.min(q.len().saturating_sub(1)) {
            v -= q[j] * r[k - j];
        }
        r[k] = v / q[0];
    }
    r
}
