//! [`Stepper`]: built from a [`Scheme`], holds only scratch space and counters; the state is
//! borrowed per call (diffsol's and rapier's shape).

use super::explicit::{all_finite, butcher_stages, shu_osher_stages, update_in_place};
use super::implicit::{CoupledWork, Failure, NewtonWork, coupled_stages, dirk_stages};
use super::linear::JacobianWork;
use super::{Stats, StepParams, System};
use crate::analysis::{StabilityFunction, StableDt, max_stable_dt};
use crate::error::StepError;
use crate::scheme::Scheme;
use nalgebra::DMatrix;
use num_complex::Complex64;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Engine {
    Explicit,
    ShuOsher,
    Dirk,
    Coupled,
}

/// Advances a [`System`] with one scheme. Stage buffers are allocated when the dimension
/// changes, never per step.
///
/// ```
/// # use stepwise::integrate::{Stepper, StepParams, System};
/// struct Decay;
/// impl System for Decay {
///     fn dim(&self) -> usize { 1 }
///     fn velocity(&self, _t: f64, x: &[f64], out: &mut [f64]) { out[0] = -1e6 * x[0]; }
/// }
/// let mut be = Stepper::new(&stepwise::scheme::backward_euler(), StepParams::default()).unwrap();
/// let (mut t, mut x) = (0.0, vec![1.0]);
/// be.step(&Decay, &mut t, &mut x, 1.0).unwrap();
/// assert!(x[0] > 0.0 && (x[0] - 1.0 / (1.0 + 1e6)).abs() < 1e-15);
/// ```
#[derive(Debug, Clone)]
pub struct Stepper {
    scheme: Scheme,
    engine: Engine,
    params: StepParams,
    stats: Stats,
    r: StabilityFunction,
    n: usize,
    k: Vec<Vec<f64>>,
    ys: Vec<Vec<f64>>,
    y: Vec<f64>,
    newton: NewtonWork,
    coupled: CoupledWork,
    pub(super) jac: JacobianWork,
    pub(super) v0: Vec<f64>,
    step_index: u64,
    jac_needed: bool,
}

impl Stepper {
    /// A stepper for `scheme`. Explicit tableaux run stage by stage (Shu–Osher forms in that
    /// form); lower-triangular (DIRK) tableaux by Newton per stage; fully implicit tableaux (A
    /// with entries above the diagonal, e.g. 2-stage Gauss) by Newton on all `s·n` stage
    /// unknowns at once with a dense `(s·n)²` matrix. That last path refuses systems that declare
    /// a block-diagonal Jacobian ([`StepError::Unsupported`] at the first step): for many
    /// particles use a diagonally implicit scheme.
    pub fn new(scheme: &Scheme, params: StepParams) -> Result<Self, StepError> {
        params.validate()?;
        let tab = scheme.tableau();
        let engine = if scheme.shu_osher().is_some() {
            Engine::ShuOsher
        } else if tab.is_explicit() {
            Engine::Explicit
        } else if tab.is_diagonally_implicit() {
            Engine::Dirk
        } else {
            Engine::Coupled
        };
        Ok(Self {
            r: StabilityFunction::from_tableau(tab),
            scheme: scheme.clone(),
            engine,
            params,
            stats: Stats::default(),
            n: usize::MAX,
            k: Vec::new(),
            ys: Vec::new(),
            y: Vec::new(),
            newton: NewtonWork::default(),
            coupled: CoupledWork::default(),
            jac: JacobianWork::default(),
            v0: Vec::new(),
            step_index: 0,
            jac_needed: false,
        })
    }

    /// The scheme being stepped.
    pub fn scheme(&self) -> &Scheme {
        &self.scheme
    }

    /// The scheme's stability function `R(z)`, used by the stability-based Δt.
    pub fn stability_function(&self) -> &StabilityFunction {
        &self.r
    }

    /// The step parameters.
    pub fn params(&self) -> &StepParams {
        &self.params
    }

    /// Replace the step parameters.
    pub fn set_params(&mut self, params: StepParams) -> Result<(), StepError> {
        params.validate()?;
        self.params = params;
        Ok(())
    }

    /// The counters since construction (or the last [`reset_stats`](Self::reset_stats)).
    pub fn stats(&self) -> &Stats {
        &self.stats
    }

    /// Zero the counters.
    pub fn reset_stats(&mut self) {
        self.stats = Stats::default();
    }

    /// True when the scheme has implicit stages (needs Jacobians and linear solves).
    pub fn is_implicit(&self) -> bool {
        matches!(self.engine, Engine::Dirk | Engine::Coupled)
    }

    pub(super) fn ensure<S: System + ?Sized>(
        &mut self,
        sys: &S,
        len: usize,
    ) -> Result<(), StepError> {
        let n = sys.dim();
        if len != n {
            return Err(StepError::DimensionMismatch {
                expected: n,
                got: len,
            });
        }
        if self.engine == Engine::Coupled && sys.jacobian_block_size().is_some() {
            return Err(StepError::Unsupported {
                scheme: self.scheme.id().to_string(),
                reason: "a fully implicit tableau couples its stages into one dense (s·n)² Newton \
                         matrix, and this system declares a block-diagonal Jacobian; use a \
                         diagonally implicit scheme (backward-euler, sdirk2, …)"
                    .to_string(),
            });
        }
        if self.is_implicit() || self.jac_needed {
            self.jac.prepare(sys)?;
        }
        if n == self.n {
            return Ok(());
        }
        let s = self.scheme.stages();
        self.k = vec![vec![0.0; n]; s];
        self.ys = if self.engine == Engine::ShuOsher {
            vec![vec![0.0; n]; s.saturating_sub(1)]
        } else {
            Vec::new()
        };
        self.y = vec![0.0; n];
        self.v0 = vec![0.0; n];
        if self.engine == Engine::Dirk {
            self.newton.resize(n);
        }
        if self.engine == Engine::Coupled {
            self.coupled.resize(s * n);
        }
        self.n = n;
        Ok(())
    }

    /// One step of size `dt` from `(t, x)`: on success `x` is the new state and `t = t + dt`.
    ///
    /// An implicit step whose Newton iteration fails is retried as two steps of `dt / 2` (nested
    /// up to [`StepParams::max_halvings`] times; [`Stats::halvings`] counts them). A state or v
    /// that becomes NaN or infinite stops with [`StepError::NonFiniteState`]; on every error `x`
    /// and `t` keep the last good values.
    pub fn step<S: System + ?Sized>(
        &mut self,
        sys: &S,
        t: &mut f64,
        x: &mut [f64],
        dt: f64,
    ) -> Result<(), StepError> {
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(StepError::BadDt { dt });
        }
        self.ensure(sys, x.len())?;
        // (a non-finite x is caught by the result check, without a pass over x here)
        if !t.is_finite() {
            return Err(StepError::NonFiniteState {
                step: self.step_index,
                t: *t,
            });
        }
        let t_end = *t + dt;
        self.advance(sys, *t, x, dt, 0)?;
        *t = t_end;
        Ok(())
    }

    fn advance<S: System + ?Sized>(
        &mut self,
        sys: &S,
        t: f64,
        x: &mut [f64],
        dt: f64,
        depth: u32,
    ) -> Result<(), StepError> {
        match self.attempt(sys, t, x, dt) {
            Ok(()) => {
                if !self.finish(x, dt) {
                    x.copy_from_slice(&self.y); // undo exactly: the last good state
                    if self.is_implicit() && depth < self.params.max_halvings {
                        self.stats.rejected_steps += 1;
                        return self.halve(sys, t, x, dt, depth);
                    }
                    return Err(StepError::NonFiniteState {
                        step: self.step_index,
                        t,
                    });
                }
                self.stats.steps += 1;
                self.step_index += 1;
                Ok(())
            }
            Err(Failure::Error(e)) => Err(e),
            Err(Failure::NonFinite) => Err(StepError::NonFiniteState {
                step: self.step_index,
                t,
            }),
            Err(Failure::Newton) => {
                self.stats.rejected_steps += 1;
                if depth >= self.params.max_halvings {
                    return Err(StepError::NewtonDiverged {
                        t,
                        dt,
                        halvings: depth,
                    });
                }
                self.halve(sys, t, x, dt, depth)
            }
        }
    }

    fn halve<S: System + ?Sized>(
        &mut self,
        sys: &S,
        t: f64,
        x: &mut [f64],
        dt: f64,
        depth: u32,
    ) -> Result<(), StepError> {
        self.stats.halvings += 1;
        let half = 0.5 * dt;
        self.advance(sys, t, x, half, depth + 1)?;
        self.advance(sys, t + half, x, dt - half, depth + 1)
    }

    fn attempt<S: System + ?Sized>(
        &mut self,
        sys: &S,
        t: f64,
        x: &[f64],
        dt: f64,
    ) -> Result<(), Failure> {
        let tab = self.scheme.tableau();
        match self.engine {
            Engine::Explicit => {
                butcher_stages(
                    sys,
                    tab,
                    t,
                    x,
                    dt,
                    &mut self.k,
                    &mut self.y,
                    &mut self.stats,
                );
                Ok(())
            }
            Engine::ShuOsher => {
                let form = self
                    .scheme
                    .shu_osher()
                    .expect("engine chosen from the form");
                shu_osher_stages(
                    sys,
                    form,
                    tab.c(),
                    t,
                    x,
                    dt,
                    &mut self.k,
                    &mut self.ys,
                    &mut self.stats,
                );
                Ok(())
            }
            Engine::Dirk => dirk_stages(
                sys,
                tab,
                &self.params,
                t,
                x,
                dt,
                &mut self.k,
                &mut self.y,
                &mut self.newton,
                &mut self.jac,
                &mut self.stats,
            ),
            Engine::Coupled => coupled_stages(
                sys,
                tab,
                &self.params,
                t,
                x,
                dt,
                &mut self.k,
                &mut self.coupled,
                &mut self.jac,
                &mut self.stats,
            ),
        }
    }

    /// The final update of a step, in place, with the old state saved in `self.y`: Butcher
    /// `x ← x + Δt Σ b_i K_i`, Shu–Osher `x ← α_s0 x + Σ_{j≥1} α_sj y_j + Δt Σ β_sj v(y_j)`.
    /// Returns whether the new state is finite.
    fn finish(&mut self, x: &mut [f64], dt: f64) -> bool {
        let tab = self.scheme.tableau();
        match self.scheme.shu_osher() {
            Some(form) => {
                let s = form.stages();
                let (alpha, beta) = (&form.alpha()[s - 1], &form.beta()[s - 1]);
                let ys = &self.ys;
                let terms = (1..s)
                    .filter(|&j| alpha[j] != 0.0)
                    .map(|j| (alpha[j], ys[j - 1].as_slice()))
                    .chain(
                        (0..s)
                            .filter(|&j| beta[j] != 0.0)
                            .map(|j| (dt * beta[j], self.k[j].as_slice())),
                    );
                update_in_place(x, alpha[0], &mut self.y, terms)
            }
            None => {
                let terms = tab
                    .b()
                    .iter()
                    .zip(&self.k)
                    .filter(|(bi, _)| **bi != 0.0)
                    .map(|(&bi, ki)| (dt * bi, ki.as_slice()));
                update_in_place(x, 1.0, &mut self.y, terms)
            }
        }
    }

    /// The stability-based Δt at `(t, x)`: the Jacobian's spectrum bounded by balanced
    /// Gershgorin discs (see [`linear`](super::linear)), then [`max_stable_dt`] of this scheme
    /// along those rays with the fudge factor. Costs one v-evaluation and one Jacobian.
    pub fn stable_dt<S: System + ?Sized>(
        &mut self,
        sys: &S,
        t: f64,
        x: &[f64],
    ) -> Result<StableDt, StepError> {
        self.jac_needed = true;
        self.ensure(sys, x.len())?;
        sys.velocity(t, x, &mut self.v0);
        self.stats.v_evaluations += 1;
        if !all_finite(&self.v0) {
            return Err(StepError::NonFiniteState {
                step: self.step_index,
                t,
            });
        }
        self.jac.evaluate(sys, t, x, &self.v0, &mut self.stats)?;
        let candidates = self.jac.spectrum_candidates();
        let res = max_stable_dt(&self.r, &candidates, self.params.fudge).map_err(|_| {
            StepError::BadParameter {
                name: "fudge",
                value: self.params.fudge,
                expected: "in (0, 1]",
            }
        })?;
        if let StableDt::NoneStable { eigenvalue } = res {
            let suggestion = crate::scheme::catalogue()
                .iter()
                .filter(|s| {
                    let r = StabilityFunction::from_tableau(s.tableau());
                    !matches!(
                        max_stable_dt(&r, &candidates, self.params.fudge),
                        Ok(StableDt::NoneStable { .. }) | Err(_)
                    )
                })
                .map(|s| s.id().to_string())
                .collect::<Vec<_>>()
                .join(", ");
            return Err(StepError::NoStableDt {
                scheme: self.scheme.id().to_string(),
                eigenvalue,
                suggestion,
            });
        }
        Ok(res)
    }
}

/// `dx/dt = λx` for complex `λ = a + ib`, written as the real 2 × 2 system
/// `(u, w)' = (a u − b w, b u + a w)` with its analytic Jacobian.
#[derive(Debug, Clone, Copy)]
struct ComplexLinear {
    lambda: Complex64,
}

impl System for ComplexLinear {
    fn dim(&self) -> usize {
        2
    }
    fn velocity(&self, _t: f64, x: &[f64], out: &mut [f64]) {
        let (a, b) = (self.lambda.re, self.lambda.im);
        out[0] = a * x[0] - b * x[1];
        out[1] = b * x[0] + a * x[1];
    }
    fn jacobian(&self, _t: f64, _x: &[f64], jac: &mut DMatrix<f64>) -> bool {
        let (a, b) = (self.lambda.re, self.lambda.im);
        jac[(0, 0)] = a;
        jac[(0, 1)] = -b;
        jac[(1, 0)] = b;
        jac[(1, 1)] = a;
        true
    }
}

/// The amplification factor *measured from the implementation*: one step (Δt = 1, Newton and
/// all) of the real 2 × 2 form of `dx/dt = λx` with `λ = z`, from `(1, 0)`, read as `x₁ + i y₁`.
/// For a correct stepper it equals `R(z)` from the analysis.
///
/// ```
/// # use num_complex::Complex64;
/// let z = Complex64::new(-1.5, 0.5);
/// let be = stepwise::scheme::backward_euler();
/// let m = stepwise::integrate::measured_amplification(&be, z).unwrap();
/// assert!((m - 1.0 / (1.0 - z)).norm() < 1e-13);
/// ```
pub fn measured_amplification(scheme: &Scheme, z: Complex64) -> Result<Complex64, StepError> {
    if !(z.re.is_finite() && z.im.is_finite()) {
        return Err(StepError::BadParameter {
            name: "z",
            value: if z.re.is_finite() { z.im } else { z.re },
            expected: "finite",
        });
    }
    let params = StepParams::default()
        .with_newton_tol(1e-14)
        .with_max_halvings(0);
    let mut stepper = Stepper::new(scheme, params)?;
    let (mut t, mut x) = (0.0, [1.0, 0.0]);
    stepper.step(&ComplexLinear { lambda: z }, &mut t, &mut x, 1.0)?;
    Ok(Complex64::new(x[0], x[1]))
}
