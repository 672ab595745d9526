//! Convergence-order studies: run a scheme on a problem with a known solution over a ladder of
//! time steps `Δt_k = Δt₀ / 2ᵏ`, measure the error, and fit the observed order `p` in
//! `error ≈ C Δtᵖ` by least squares on the asymptotic part of the ladder.
//!
//! * The error of a level is the max norm `max_f ‖x_f − x(t_f)‖∞` over the frame times
//!   `t_f = f T / F` (`f = 1 … F`, the final time included); the final-time error is kept too.
//!   Every level lands exactly on every frame (`Δt` divides the frame interval).
//! * The local orders `q_k = log₂(e_k / e_{k+1})` tend to `p` as `Δt → 0`. The asymptotic part
//!   is the longest run of consecutive levels whose local orders agree to [`AGREEMENT`] (and
//!   are at least [`MIN_LOCAL_ORDER`]). Coarser levels are *pre-asymptotic* (or *failed*: the
//!   run blew up or Newton gave up); finer ones, and any level whose error is at round-off
//!   (`ROUNDOFF_FACTOR · ε · √steps · max‖x‖`) or at the accuracy of a computed reference, are
//!   *round-off* levels. Neither kind enters the fit.
//! * Fewer than [`MIN_ASYMPTOTIC`] asymptotic levels is an error
//!   ([`StudyError::TooFewAsymptoticLevels`]), never a number.
//!
//! Any [`System`] can be studied: build a [`Case`] from it, its initial state, its end time and
//! its exact solution.
//!
//! ```
//! use stepwise::study::convergence::{Case, ConvergenceStudy};
//! use stepwise::integrate::System;
//! struct Growth; // x' = x, x = eᵗ
//! impl System for Growth {
//!     fn dim(&self) -> usize { 1 }
//!     fn velocity(&self, _t: f64, x: &[f64], out: &mut [f64]) { out[0] = x[0]; }
//! }
//! let case = Case::new("growth", Growth, vec![1.0], 1.0, 10, |t| vec![t.exp()]).unwrap();
//! let c = ConvergenceStudy::default().run(&stepwise::scheme::heun(), &case).unwrap();
//! assert!((c.observed_order().unwrap() - 2.0).abs() < 0.1);
//! ```
//!
//! # References
//! E. Hairer, S. P. Nørsett and G. Wanner, Solving Ordinary Differential Equations I, 2nd ed.,
//! Springer 1993, §II.1 (global error `O(Δtᵖ)`) and §II.4 (numerical experiments, work-precision).

use crate::error::{StepError, StudyError};
use crate::integrate::{Stats, StepParams, Stepper, System};
use crate::scheme::Scheme;
use crate::study::precise::{self, DoubleDouble, PreciseProblem, PreciseStepper, PreciseTableau};
use crate::study::problems::{Problem, SMOOTH};
use serde::Serialize;
use std::sync::OnceLock;

/// Default number of levels of the Δt ladder.
pub const DEFAULT_LEVELS: usize = 10;
/// The fewest levels a study may have (the issue: at least 6 halvings' worth of data).
pub const MIN_LEVELS: usize = 6;
/// The most levels a study may have (2¹⁹ times the coarsest step count).
pub const MAX_LEVELS: usize = 20;
/// Default number of frames (error measurement times) over `[0, T]`.
pub const DEFAULT_FRAMES: usize = 10;
/// Schemes of this nominal order and above reach double-precision round-off within about three
/// levels of the default ladder (one step per frame at the coarsest), and on most smooth
/// problems before their local orders settle: they are measured on
/// [`ConvergenceStudy::high_order`]'s ladder, in double-double arithmetic.
pub const HIGH_ORDER: u32 = 5;
/// Frames per measurement interval of the high-order ladder: half the default case's
/// [`DEFAULT_FRAMES`], so the error is measured at T/2 and T.
pub const HIGH_ORDER_FRAMES_PER_STEP: u64 = 5;
/// Steps per interval at the coarsest level of the high-order ladder: Δt₀ = 5/16 of a frame.
/// (Coarser levels are pre-asymptotic for the fifth-order pairs on every smooth problem; the
/// last of them to settle, Van der Pol at μ = 1, needs its finest level near 1/4600 of a
/// frame.)
pub const HIGH_ORDER_STEPS: u64 = 16;
/// Levels per halving of Δt on the high-order ladder (Δt shrinks by about √2 per level).
pub const HIGH_ORDER_LEVELS_PER_HALVING: u32 = 2;
/// Levels of the high-order ladder ([`MAX_LEVELS`]): Δt from 5/16 of a frame to about 1/4600
/// of a frame, 9.5 halvings.
pub const HIGH_ORDER_LEVELS: usize = 20;
/// The finest levels above round-off whose local orders [`Convergence::drifting_at_round_off`]
/// reads (three local orders).
pub const DRIFT_LEVELS: usize = 4;
/// The fewest asymptotic levels (three local orders) a trustworthy fit needs.
pub const MIN_ASYMPTOTIC: usize = 4;
/// Local orders within an asymptotic run differ by at most this.
pub const AGREEMENT: f64 = 0.1;
/// Local orders below this mean the error is not decreasing: not asymptotic.
pub const MIN_LOCAL_ORDER: f64 = 0.5;
/// A level whose error is below `ROUNDOFF_FACTOR · ε · √steps · max‖x‖∞` is at round-off.
pub const ROUNDOFF_FACTOR: f64 = 100.0;
/// A level whose error is below `REFERENCE_MARGIN ·` the reference's accuracy measures the
/// reference rather than the scheme.
pub const REFERENCE_MARGIN: f64 = 30.0;

/// What a study runs: a system, its initial state, the time span `[0, T]`, the number of
/// frames, and the exact (or reference) solution at the frame times, computed once.
#[derive(Debug, Clone)]
pub struct Case<S> {
    name: String,
    system: S,
    x0: Vec<f64>,
    t_end: f64,
    frames: usize,
    solution: Vec<Vec<f64>>,
    tolerance: f64,
    /// The built-in problem in double-double, when the case is one ([`Case::from_problem`]).
    precise: Option<PreciseProblem>,
    /// Its solution at the frame times in double-double and that solution's accuracy,
    /// computed on first use (`None` inside: the problem has none).
    precise_cache: OnceLock<Option<(Vec<Vec<DoubleDouble>>, f64)>>,
}

impl<S: System> Case<S> {
    /// A case from any system with its exact solution `exact(t)` (evaluated once per frame).
    pub fn new(
        name: impl Into<String>,
        system: S,
        x0: Vec<f64>,
        t_end: f64,
        frames: usize,
        exact: impl Fn(f64) -> Vec<f64>,
    ) -> Result<Self, StudyError> {
        check_span(t_end, frames)?;
        let solution = frame_times(t_end, frames).into_iter().map(exact).collect();
        Self::checked(name.into(), system, x0, t_end, frames, solution, 0.0)
    }

    fn checked(
        name: String,
        system: S,
        x0: Vec<f64>,
        t_end: f64,
        frames: usize,
        solution: Vec<Vec<f64>>,
        tolerance: f64,
    ) -> Result<Self, StudyError> {
        let n = system.dim();
        if x0.len() != n {
            return Err(StepError::DimensionMismatch {
                expected: n,
                got: x0.len(),
            }
            .into());
        }
        if let Some(bad) = solution.iter().find(|s| s.len() != n) {
            return Err(StepError::DimensionMismatch {
                expected: n,
                got: bad.len(),
            }
            .into());
        }
        Ok(Self {
            name,
            system,
            x0,
            t_end,
            frames,
            solution,
            tolerance,
            precise: None,
            precise_cache: OnceLock::new(),
        })
    }

    /// Declare the solution a reference accurate to `tolerance` (max norm): levels whose error
    /// is within [`REFERENCE_MARGIN`] of it are not fitted.
    pub fn with_tolerance(mut self, tolerance: f64) -> Self {
        self.tolerance = tolerance.max(0.0);
        self
    }

    /// The case's name (a problem spec such as `van-der-pol:mu=1`).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The system.
    pub fn system(&self) -> &S {
        &self.system
    }

    /// The initial state.
    pub fn initial_state(&self) -> &[f64] {
        &self.x0
    }

    /// The end time T.
    pub fn t_end(&self) -> f64 {
        self.t_end
    }

    /// The number of frames F.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// The frame times `f T / F`, `f = 1 … F`.
    pub fn frame_times(&self) -> Vec<f64> {
        frame_times(self.t_end, self.frames)
    }

    /// The solution at the frame times in double-double and its accuracy (0 when exact), when
    /// the problem has one in that arithmetic ([`PreciseProblem::solution_at`]); computed once.
    pub fn precise_solution(&self) -> Option<&(Vec<Vec<DoubleDouble>>, f64)> {
        let problem = self.precise.as_ref()?;
        self.precise_cache
            .get_or_init(|| problem.solution_at(&self.precise_frame_times()))
            .as_ref()
    }

    /// The frame times `f T / F` in double-double (`T` the double end time, exactly).
    pub fn precise_frame_times(&self) -> Vec<DoubleDouble> {
        let (t, n) = (
            DoubleDouble::from(self.t_end),
            DoubleDouble::from(self.frames as f64),
        );
        (1..=self.frames)
            .map(|f| t * DoubleDouble::from(f as f64) / n)
            .collect()
    }

    /// The solution at the frame times.
    pub fn solution(&self) -> &[Vec<f64>] {
        &self.solution
    }

    /// The solution's accuracy (0 when exact).
    pub fn tolerance(&self) -> f64 {
        self.tolerance
    }
}

impl Case<Problem> {
    /// A built-in problem over its default end time, named `name` (its spec), with the exact
    /// solution or the computed reference ([`Problem::solution_at`]).
    pub fn from_problem(
        name: impl Into<String>,
        problem: Problem,
        frames: usize,
    ) -> Result<Self, StudyError> {
        let t_end = problem.default_t_end();
        check_span(t_end, frames)?;
        let name = name.into();
        let solution = problem
            .solution_at(&frame_times(t_end, frames))
            .ok_or_else(|| StudyError::NoSolution {
                problem: name.clone(),
                known: SMOOTH.join(", "),
            })?;
        let tolerance = problem.solution_tolerance();
        let x0 = problem.initial_state();
        let precise = PreciseProblem::of(&problem);
        let mut case = Self::checked(name, problem, x0, t_end, frames, solution, tolerance)?;
        case.precise = Some(precise);
        Ok(case)
    }

    /// A built-in problem by spec (`decay`, `van-der-pol:mu=1`) with [`DEFAULT_FRAMES`].
    pub fn by_spec(spec: &str) -> Result<Self, crate::Error> {
        let problem = Problem::by_name(spec)?;
        Ok(Self::from_problem(spec.trim(), problem, DEFAULT_FRAMES)?)
    }
}

/// The cases of the built-in smooth problems ([`SMOOTH`]), in that order.
pub fn smooth_cases() -> Vec<Case<Problem>> {
    SMOOTH
        .iter()
        .map(|s| Case::by_spec(s).expect("the smooth problems have solutions"))
        .collect()
}

fn check_span(t_end: f64, frames: usize) -> Result<(), StudyError> {
    if !(t_end > 0.0 && t_end.is_finite()) {
        return Err(StudyError::BadParameter {
            name: "end time",
            value: t_end,
            expected: "positive and finite",
        });
    }
    if frames == 0 || frames > 10_000 {
        return Err(StudyError::BadParameter {
            name: "frames",
            value: frames as f64,
            expected: "1 to 10000",
        });
    }
    Ok(())
}

fn frame_times(t_end: f64, frames: usize) -> Vec<f64> {
    (1..=frames)
        .map(|f| t_end * f as f64 / frames as f64)
        .collect()
}

/// How a level of the ladder enters the fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum LevelClass {
    /// Too coarse: outside the asymptotic regime.
    PreAsymptotic,
    /// The step failed (non-finite state, Newton gave up): unstable at this Δt.
    Failed,
    /// In the asymptotic regime: used by the fit.
    Asymptotic,
    /// Too fine: the error is at round-off or at the reference's accuracy.
    RoundOff,
}

impl LevelClass {
    /// The words the tables print.
    pub fn as_str(self) -> &'static str {
        match self {
            LevelClass::PreAsymptotic => "pre-asymptotic",
            LevelClass::Failed => "failed",
            LevelClass::Asymptotic => "asymptotic",
            LevelClass::RoundOff => "round-off",
        }
    }
}

/// One level of the ladder.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Level {
    /// The time step.
    pub dt: f64,
    /// Steps taken (`frames × steps per frame`).
    pub steps: u64,
    /// `max_f ‖x_f − x(t_f)‖∞` over the frame times; `∞` when the run failed.
    pub error: f64,
    /// `‖x_F − x(T)‖∞` at the final time; `∞` when the run failed.
    pub final_error: f64,
    /// The round-off (or reference) floor below which this level is not fitted.
    pub floor: f64,
    /// How the level enters the fit.
    pub class: LevelClass,
    /// The stepper's counters for this level.
    pub stats: Stats,
    /// Why the run failed, when it did.
    pub failure: Option<String>,
}

/// The least-squares fit `log₂ e = p log₂ Δt + log₂ C` on the asymptotic levels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OrderFit {
    /// The observed order p.
    pub order: f64,
    /// The constant C in `e ≈ C Δtᵖ`.
    pub constant: f64,
    /// First (coarsest) asymptotic level.
    pub first: usize,
    /// Last (finest) asymptotic level.
    pub last: usize,
}

/// A scheme's convergence on one case.
#[derive(Debug, Clone, PartialEq)]
pub struct Convergence {
    /// The scheme's id.
    pub id: String,
    /// The scheme's display name.
    pub name: String,
    /// The case's name.
    pub problem: String,
    /// The order the scheme claims.
    pub nominal_order: Option<u32>,
    /// The arithmetic the levels were stepped in.
    pub arithmetic: Arithmetic,
    /// The ladder, coarsest first.
    pub levels: Vec<Level>,
    /// The fit, or why there is no trustworthy one.
    pub fit: Result<OrderFit, StudyError>,
}

impl Convergence {
    /// The observed order, or the reason it cannot be trusted.
    pub fn observed_order(&self) -> Result<f64, StudyError> {
        self.fit.as_ref().map(|f| f.order).map_err(Clone::clone)
    }

    /// When the fit is refused while the error was still converging: the first and last of the
    /// local orders of the finest [`DRIFT_LEVELS`] levels above round-off, when they move
    /// strictly one way (by at least 0.01 in all) and the next level is at round-off. Then the
    /// scheme's asymptotic regime lies below the round-off floor on this problem: a finer
    /// ladder cannot help in double precision (the fifth-order pairs on most smooth problems,
    /// which [`ConvergenceStudy::high_order`] therefore steps in double-double; see
    /// `fifth_order_regime_on_decay_lies_below_double_precision_round_off` in the tests).
    ///
    /// ```
    /// # use stepwise::study::convergence::{Arithmetic, Case, ConvergenceStudy};
    /// let case = Case::by_spec("vortex").unwrap();
    /// let ts = stepwise::scheme::tsitouras5();
    /// // the high-order ladder from 4 steps per interval over 18 levels, in doubles
    /// let study = ConvergenceStudy::high_order()
    ///     .with_arithmetic(Arithmetic::Double)
    ///     .with_steps_per_frame(4)
    ///     .with_levels(18);
    /// let c = study.run(&ts, &case).unwrap();
    /// let (from, to) = c.drifting_at_round_off().unwrap();
    /// assert!(from > to && to > 5.1); // still falling towards 5 at round-off
    /// // in double-double (the high-order study's default) it fits
    /// let c = ConvergenceStudy::high_order().run(&ts, &case).unwrap();
    /// assert!((c.observed_order().unwrap() - 5.0).abs() < 0.1);
    /// ```
    pub fn drifting_at_round_off(&self) -> Option<(f64, f64)> {
        if self.fit.is_ok() {
            return None;
        }
        let usable = self
            .levels
            .iter()
            .position(|l| l.class == LevelClass::RoundOff)?;
        if usable < DRIFT_LEVELS
            || self.levels[usable - DRIFT_LEVELS..usable]
                .iter()
                .any(|l| l.class == LevelClass::Failed)
        {
            return None;
        }
        let q = &self.local_orders()[usable - DRIFT_LEVELS..usable - 1];
        if q.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let (first, last) = (q[0], q[q.len() - 1]);
        let falling = q.windows(2).all(|w| w[1] < w[0]);
        let rising = q.windows(2).all(|w| w[1] > w[0]);
        ((falling || rising) && (last - first).abs() >= 0.01).then_some((first, last))
    }

    /// The local orders `log₂(e_k / e_{k+1})` between consecutive levels (NaN where a level
    /// failed).
    pub fn local_orders(&self) -> Vec<f64> {
        self.levels
            .windows(2)
            .map(|w| local_order(w[0].error, w[1].error, w[0].dt, w[1].dt))
            .collect()
    }
}

/// The local order `log(e₀/e₁) / log(Δt₀/Δt₁)` of two levels (a halving ladder's ratio taken
/// as exactly 2, so its local orders are `log₂(e₀/e₁)` to the bit).
fn local_order(e0: f64, e1: f64, dt0: f64, dt1: f64) -> f64 {
    let r = (dt0 / dt1).log2();
    let r = if (r - 1.0).abs() <= 1e-12 { 1.0 } else { r };
    (e0 / e1).log2() / r
}

/// The arithmetic a study steps in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Arithmetic {
    /// Doubles, by the [`Stepper`] every other part of the toolkit uses.
    #[default]
    Double,
    /// Double-double ([`crate::study::precise`]) for explicit tableaux on built-in problems
    /// (other schemes and cases step in doubles): round-off about 10⁻³² instead of 10⁻¹⁶, the
    /// same rule for the floor with `ε =` [`precise::EPSILON`].
    DoubleDouble,
}

impl Arithmetic {
    /// The words the reports print.
    pub fn as_str(self) -> &'static str {
        match self {
            Arithmetic::Double => "double",
            Arithmetic::DoubleDouble => "double-double",
        }
    }

    /// The machine epsilon of the round-off floor.
    pub fn epsilon(self) -> f64 {
        match self {
            Arithmetic::Double => f64::EPSILON,
            Arithmetic::DoubleDouble => precise::EPSILON,
        }
    }
}

/// The settings of a convergence study (a plain struct with `with_*` setters).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConvergenceStudy {
    /// Levels of the ladder, [`MIN_LEVELS`]`..=`[`MAX_LEVELS`]. Default [`DEFAULT_LEVELS`].
    pub levels: usize,
    /// Steps per frame at the coarsest level (doubling per level). Default 1.
    pub steps_per_frame: u64,
    /// Frames one measurement interval spans (default 1). With `F > 1` the ladder starts at
    /// `Δt₀ = F` frames (over `steps_per_frame`), longer than a frame, and every level is
    /// measured at every `F`-th frame time only — the same times at every level, the ones the
    /// coarsest level lands on. `F` must divide the case's frames.
    pub frames_per_step: u64,
    /// Levels per halving of Δt (default 1: Δt halves from level to level). With `L > 1`
    /// level k takes `round(m₀ 2^{k/L})` steps per interval (m₀ =
    /// [`steps_per_frame`](Self::steps_per_frame)), so Δt shrinks by about `2^{1/L}` per level
    /// and the local orders are `log(e_k/e_{k+1}) / log(Δt_k/Δt_{k+1})`: more levels between
    /// the pre-asymptotic end and round-off, each run of agreeing local orders spanning a
    /// shorter range of Δt. The step counts must increase strictly.
    pub levels_per_halving: u32,
    /// Asymptotic levels a trustworthy fit needs. Default [`MIN_ASYMPTOTIC`].
    pub min_asymptotic: usize,
    /// Stepping parameters. Default: Newton to `1e-13` relative and no Δt halving, so every
    /// level takes exactly the steps of its ladder (a failed Newton marks the level failed).
    pub params: StepParams,
    /// The arithmetic of the runs. Default [`Arithmetic::Double`];
    /// [`high_order`](Self::high_order) steps explicit tableaux on built-in problems in
    /// [`Arithmetic::DoubleDouble`].
    pub arithmetic: Arithmetic,
}

impl Default for ConvergenceStudy {
    fn default() -> Self {
        Self {
            levels: DEFAULT_LEVELS,
            steps_per_frame: 1,
            frames_per_step: 1,
            levels_per_halving: 1,
            min_asymptotic: MIN_ASYMPTOTIC,
            params: StepParams::default()
                .with_newton_tol(1e-13)
                .with_max_halvings(0),
            arithmetic: Arithmetic::Double,
        }
    }
}

impl ConvergenceStudy {
    /// Set the number of levels.
    pub fn with_levels(mut self, levels: usize) -> Self {
        self.levels = levels;
        self
    }

    /// The ladder for schemes of [`HIGH_ORDER`] and above, in [`Arithmetic::DoubleDouble`]:
    /// measured every [`HIGH_ORDER_FRAMES_PER_STEP`] frames, from [`HIGH_ORDER_STEPS`] steps
    /// per interval (Δt₀ = 5/16 of a frame), Δt shrinking by √2 per level
    /// ([`HIGH_ORDER_LEVELS_PER_HALVING`]) over [`HIGH_ORDER_LEVELS`] levels; the asymptotic run
    /// must span three halvings of Δt (7 levels), as four levels of the default ladder do.
    ///
    /// Why this arithmetic and this ladder: the local orders tend to p as
    /// `q_k = p + O(Δt_k)` (the next term of the error expansion `C_p Δtᵖ + C_{p+1} Δtᵖ⁺¹`),
    /// and for the fifth-order pairs on most smooth problems `C₆/C₅` is large (Tsitouras's pair
    /// makes its fifth-order error terms small on purpose), so the local orders come within
    /// 0.05 of 5 only where the error is 10⁻¹⁴ … 10⁻²⁰, below the round-off floor of a
    /// double-precision run (`ROUNDOFF_FACTOR · ε · √steps`, about 10⁻¹³). In double-double
    /// that floor is about 10⁻²⁸, so the ladder can go on to where the local orders have
    /// settled; its coarse end starts where they are no longer wildly pre-asymptotic.
    ///
    /// ```
    /// # use stepwise::study::convergence::{Arithmetic, Case, ConvergenceStudy};
    /// let case = Case::by_spec("rotation").unwrap();
    /// let dp = stepwise::scheme::dormand_prince();
    /// let c = ConvergenceStudy::high_order().run(&dp, &case).unwrap();
    /// assert_eq!(c.arithmetic, Arithmetic::DoubleDouble);
    /// assert!((c.observed_order().unwrap() - 5.0).abs() < 0.1);
    /// // 5 frames of 2π/10 in 16 steps: Δt₀ = π/16
    /// assert!((c.levels[0].dt - std::f64::consts::PI / 16.0).abs() < 1e-15);
    /// assert_eq!(c.levels[1].steps, 2 * 23); // round(16√2) steps on each of 2 intervals
    /// ```
    pub fn high_order() -> Self {
        Self {
            levels: HIGH_ORDER_LEVELS,
            steps_per_frame: HIGH_ORDER_STEPS,
            frames_per_step: HIGH_ORDER_FRAMES_PER_STEP,
            levels_per_halving: HIGH_ORDER_LEVELS_PER_HALVING,
            // the asymptotic run must span 3 halvings of Δt, as the default ladder's 4 levels do
            min_asymptotic: 3 * HIGH_ORDER_LEVELS_PER_HALVING as usize + 1,
            arithmetic: Arithmetic::DoubleDouble,
            ..Self::default()
        }
    }

    /// The ladder for a scheme of this nominal order: [`high_order`](Self::high_order) from
    /// [`HIGH_ORDER`] up (the default ladder reaches round-off within about three levels),
    /// otherwise the default ladder with `levels` levels.
    ///
    /// ```
    /// # use stepwise::study::convergence::ConvergenceStudy;
    /// assert_eq!(ConvergenceStudy::for_order(Some(5), 8), ConvergenceStudy::high_order());
    /// assert_eq!(ConvergenceStudy::for_order(None, 8).levels, 8);
    /// ```
    pub fn for_order(nominal_order: Option<u32>, levels: usize) -> Self {
        if nominal_order.is_some_and(|p| p >= HIGH_ORDER) {
            Self::high_order()
        } else {
            Self::default().with_levels(levels)
        }
    }

    /// Set the frames per measurement interval ([`frames_per_step`](Self::frames_per_step)).
    pub fn with_frames_per_step(mut self, frames: u64) -> Self {
        self.frames_per_step = frames;
        self
    }

    /// Set the steps per frame at the coarsest level.
    pub fn with_steps_per_frame(mut self, steps: u64) -> Self {
        self.steps_per_frame = steps;
        self
    }

    /// Set the asymptotic levels a fit needs (at least 2).
    pub fn with_min_asymptotic(mut self, levels: usize) -> Self {
        self.min_asymptotic = levels;
        self
    }

    /// Set the stepping parameters.
    pub fn with_params(mut self, params: StepParams) -> Self {
        self.params = params;
        self
    }

    /// Set the arithmetic of the runs.
    pub fn with_arithmetic(mut self, arithmetic: Arithmetic) -> Self {
        self.arithmetic = arithmetic;
        self
    }

    /// Check every field's range.
    pub fn validate(&self) -> Result<(), StudyError> {
        if !(MIN_LEVELS..=MAX_LEVELS).contains(&self.levels) {
            return Err(StudyError::BadParameter {
                name: "levels",
                value: self.levels as f64,
                expected: "6 to 20 (halvings of Δt)",
            });
        }
        if !(1..=1 << 20).contains(&self.steps_per_frame) {
            return Err(StudyError::BadParameter {
                name: "steps per frame",
                value: self.steps_per_frame as f64,
                expected: "1 to 2²⁰",
            });
        }
        if !(1..=8).contains(&self.levels_per_halving) {
            return Err(StudyError::BadParameter {
                name: "levels per halving",
                value: f64::from(self.levels_per_halving),
                expected: "1 to 8",
            });
        }
        if (1..self.levels).any(|k| self.steps_per_frame_at(k) <= self.steps_per_frame_at(k - 1)) {
            return Err(StudyError::BadParameter {
                name: "steps per frame",
                value: self.steps_per_frame as f64,
                expected: "large enough that the step counts increase from level to level (at least 3 for 2 levels per halving)",
            });
        }
        if !(1..=10_000).contains(&self.frames_per_step) {
            return Err(StudyError::BadParameter {
                name: "frames per step",
                value: self.frames_per_step as f64,
                expected: "1 to 10000",
            });
        }
        if self.min_asymptotic < 2 || self.min_asymptotic > self.levels {
            return Err(StudyError::BadParameter {
                name: "min asymptotic levels",
                value: self.min_asymptotic as f64,
                expected: "at least 2 and at most the number of levels",
            });
        }
        self.params.validate()?;
        Ok(())
    }

    /// Steps per measurement interval ([`frames_per_step`](Self::frames_per_step) frames; one
    /// frame by default) at level `k`.
    pub fn steps_per_frame_at(&self, k: usize) -> u64 {
        match self.levels_per_halving {
            0 | 1 => self.steps_per_frame << k,
            l => (self.steps_per_frame as f64 * (k as f64 / f64::from(l)).exp2()).round() as u64,
        }
    }

    /// Δt at level `k` for `case`.
    pub fn dt_at<S: System>(&self, case: &Case<S>, k: usize) -> f64 {
        case.t_end / case.frames as f64 * self.frames_per_step as f64
            / self.steps_per_frame_at(k) as f64
    }

    /// The measurement intervals of `case`: its frames over [`frames_per_step`](Self::frames_per_step),
    /// or an error when that does not divide them.
    pub fn intervals<S: System>(&self, case: &Case<S>) -> Result<usize, StudyError> {
        let f = self.frames_per_step as usize;
        if f == 0 || !case.frames.is_multiple_of(f) {
            return Err(StudyError::BadParameter {
                name: "frames per step",
                value: f as f64,
                expected: "a divisor of the case's frames",
            });
        }
        Ok(case.frames / f)
    }

    /// Run `scheme` on `case` over the whole ladder and fit the order. An untrustworthy fit is
    /// reported in [`Convergence::fit`]; `Err` is for bad settings or a malformed system.
    pub fn run<S: System>(
        &self,
        scheme: &Scheme,
        case: &Case<S>,
    ) -> Result<Convergence, StudyError> {
        self.validate()?;
        let intervals = self.intervals(case)?;
        let f = self.frames_per_step as usize;
        // the exact solution at the measured frames (every f-th)
        let measured: Vec<Vec<f64>> = case
            .solution
            .iter()
            .skip(f - 1)
            .step_by(f)
            .cloned()
            .collect();
        let scale = case
            .solution
            .iter()
            .flatten()
            .chain(&case.x0)
            .fold(1.0f64, |m, v| m.max(v.abs()));
        // double-double when asked for and possible: an explicit tableau on a built-in problem
        // with a solution in that arithmetic
        let precise = match self.arithmetic {
            Arithmetic::Double => None,
            Arithmetic::DoubleDouble => PreciseTableau::of(scheme)
                .and_then(|tab| Some((tab, case.precise.as_ref()?, case.precise_solution()?))),
        };
        let (arithmetic, tolerance) = match &precise {
            Some((_, _, (_, tol))) => (Arithmetic::DoubleDouble, *tol),
            None => (Arithmetic::Double, case.tolerance),
        };
        let mut levels = Vec::with_capacity(self.levels);
        let mut out = Vec::new();
        for k in 0..self.levels {
            let m = self.steps_per_frame_at(k);
            let steps = m * intervals as u64;
            let floor = (ROUNDOFF_FACTOR * arithmetic.epsilon() * (steps as f64).sqrt() * scale)
                .max(REFERENCE_MARGIN * tolerance);
            let (error, final_error, failure, stats) = match &precise {
                Some((tab, problem, (solution, _))) => {
                    run_precise_level(tab, problem, case, self.frames_per_step, m, solution)
                }
                None => {
                    let mut stepper = Stepper::new(scheme, self.params)?;
                    let run = run_level(&mut stepper, case, self.frames_per_step, m, &mut out);
                    let (error, final_error, failure) = match run {
                        Ok(()) => {
                            let errs = frame_errors(&out, &measured);
                            let last = *errs.last().expect("at least one frame");
                            let max = errs.iter().copied().fold(0.0, f64::max);
                            if max.is_finite() {
                                (max, last, None)
                            } else {
                                (
                                    f64::INFINITY,
                                    f64::INFINITY,
                                    Some("non-finite state".into()),
                                )
                            }
                        }
                        Err(e) if is_level_failure(&e) => {
                            (f64::INFINITY, f64::INFINITY, Some(e.to_string()))
                        }
                        Err(e) => return Err(e.into()),
                    };
                    (error, final_error, failure, *stepper.stats())
                }
            };
            levels.push(Level {
                dt: self.dt_at(case, k),
                steps,
                error,
                final_error,
                floor,
                class: LevelClass::PreAsymptotic,
                stats,
                failure,
            });
        }
        let errors: Vec<f64> = levels.iter().map(|l| l.error).collect();
        let dts: Vec<f64> = levels.iter().map(|l| l.dt).collect();
        let floors: Vec<f64> = levels.iter().map(|l| l.floor).collect();
        let (classes, fit) = fit_order(&dts, &errors, &floors, self.min_asymptotic);
        for (l, c) in levels.iter_mut().zip(classes) {
            l.class = c;
        }
        Ok(Convergence {
            id: scheme.id().to_string(),
            name: scheme.name().to_string(),
            problem: case.name.clone(),
            nominal_order: scheme.nominal_order(),
            arithmetic,
            levels,
            fit,
        })
    }
}

/// One level in double-double ([`crate::study::precise`]): `m` equal steps per interval of
/// `frames_per_step` frames, each step's start time from its index as in [`run_level`]; the
/// max-norm error over the measured frames and at the last, why it failed, and the counters.
fn run_precise_level<S>(
    tab: &PreciseTableau,
    problem: &PreciseProblem,
    case: &Case<S>,
    frames_per_step: u64,
    m: u64,
    solution: &[Vec<DoubleDouble>],
) -> (f64, f64, Option<String>, Stats) {
    type D = DoubleDouble;
    let per = frames_per_step.max(1) as usize;
    let (t_end, frames) = (D::from(case.t_end), D::from(case.frames as f64));
    let dt = t_end / frames * D::from(per as f64) / D::from(m as f64);
    let mut stepper = PreciseStepper::new(tab.clone(), problem.initial_state().len());
    let mut x = problem.initial_state().to_vec();
    let mut errors = Vec::new();
    for f in (0..case.frames).step_by(per) {
        let t0 = t_end * D::from(f as f64) / frames;
        for i in 0..m {
            let t = t0 + D::from(i as f64) * dt;
            if !stepper.step(problem, t, &mut x, dt) {
                let failure = Some("non-finite state".to_string());
                return (f64::INFINITY, f64::INFINITY, failure, stepper.stats);
            }
        }
        let exact = &solution[f + per - 1];
        errors.push(
            x.iter()
                .zip(exact)
                .fold(0.0f64, |e, (&a, &b)| e.max((a - b).abs().to_f64())),
        );
    }
    let last = *errors.last().expect("at least one frame");
    let max = errors.iter().copied().fold(0.0, f64::max);
    (max, last, None, stepper.stats)
}

/// Step failures that say "this Δt is too large for this scheme", not "the system is broken".
pub(crate) fn is_level_failure(e: &StepError) -> bool {
    matches!(
        e,
        StepError::NonFiniteState { .. }
            | StepError::NewtonDiverged { .. }
            | StepError::NoStableDt { .. }
    )
}

/// Step `case` from its initial state with `m` equal steps per interval of `frames_per_step`
/// frames (equal up to an ulp: each from one index time to the next), landing exactly on the
/// frame time ending every interval; the states there go into `out`. (The frame-landing controller of
/// [`crate::integrate::frames`] would do the same with a constant Δt, except that its
/// "half the remainder" rule may split the last step of a frame when the accumulated time
/// falls an ulp short; here each step's start time is computed from its index instead.)
pub(crate) fn run_level<S: System>(
    stepper: &mut Stepper,
    case: &Case<S>,
    frames_per_step: u64,
    m: u64,
    out: &mut Vec<Vec<f64>>,
) -> Result<(), StepError> {
    out.clear();
    let per = frames_per_step.max(1) as usize;
    let frame_dt = case.t_end / case.frames as f64 * per as f64;
    let dt = frame_dt / m as f64;
    let mut x = case.x0.clone();
    let frame_time = |f: usize| case.t_end * f as f64 / case.frames as f64;
    for f in (0..case.frames).step_by(per) {
        let (t0, t1) = (frame_time(f), frame_time(f + per));
        // step i runs from t0 + iΔt to the next index time (the interval's end for the last),
        // with Δt the difference of the two: an exact difference of nearby doubles, so the
        // step ends on the next index time to the bit, where the next step starts, and a
        // first-same-as-last pair reuses its last slope there (with Δt itself, t + Δt misses
        // the index time by an ulp on some steps and the first stage is evaluated again)
        let time = |i: u64| if i == m { t1 } else { t0 + i as f64 * dt };
        for i in 0..m {
            let (mut t, end) = (time(i), time(i + 1));
            let h = end - t;
            stepper.step(&case.system, &mut t, &mut x, h)?;
        }
        out.push(x.clone());
    }
    Ok(())
}

/// `‖x_f − x(t_f)‖∞` per frame (∞ when non-finite).
pub(crate) fn frame_errors(states: &[Vec<f64>], solution: &[Vec<f64>]) -> Vec<f64> {
    states
        .iter()
        .zip(solution)
        .map(|(x, e)| {
            x.iter().zip(e).fold(0.0f64, |m, (a, b)| {
                let d = (a - b).abs();
                if d.is_nan() { f64::INFINITY } else { m.max(d) }
            })
        })
        .collect()
}

/// Classify the levels of a ladder and fit the order on its asymptotic part.
///
/// `dts` halve from level to level; `errors` are the measured errors (`∞` for a failed run);
/// `floors` the round-off floor of each level. Levels at or below their floor, and every finer
/// level after the first such one, are round-off. Among the rest, the asymptotic part is the
/// longest run of consecutive levels (ties: the finer run) whose local orders are at least
/// [`MIN_LOCAL_ORDER`] and differ by at most [`AGREEMENT`]; coarser levels are pre-asymptotic,
/// finer ones round-off. Fewer than `min_asymptotic` asymptotic levels is an error.
///
/// ```
/// # use stepwise::study::convergence::{fit_order, LevelClass};
/// let dts: Vec<f64> = (0..8).map(|k| 0.1 / 2f64.powi(k)).collect();
/// let mut errors: Vec<f64> = dts.iter().map(|h| 3.0 * h.powi(2)).collect();
/// errors[0] = 1.0; // pre-asymptotic
/// errors[7] = 1e-16; // at round-off
/// let (classes, fit) = fit_order(&dts, &errors, &[1e-14; 8], 4);
/// let fit = fit.unwrap();
/// assert!((fit.order - 2.0).abs() < 1e-12 && (fit.constant - 3.0).abs() < 1e-9);
/// assert_eq!((classes[0], classes[7]), (LevelClass::PreAsymptotic, LevelClass::RoundOff));
/// assert_eq!((fit.first, fit.last), (1, 6));
/// ```
pub fn fit_order(
    dts: &[f64],
    errors: &[f64],
    floors: &[f64],
    min_asymptotic: usize,
) -> (Vec<LevelClass>, Result<OrderFit, StudyError>) {
    let n = dts.len().min(errors.len()).min(floors.len());
    let mut classes = vec![LevelClass::PreAsymptotic; n];
    let mut usable = n; // levels [0, usable) are above round-off
    for k in 0..n {
        if errors[k] <= floors[k] {
            usable = k;
            break;
        }
    }
    for c in classes.iter_mut().skip(usable) {
        *c = LevelClass::RoundOff;
    }
    for k in 0..usable {
        if !(errors[k].is_finite() && errors[k] > 0.0) {
            classes[k] = LevelClass::Failed;
        }
    }
    let q = |k: usize| local_order(errors[k], errors[k + 1], dts[k], dts[k + 1]);
    // The longest run [i, j] of usable, finite levels with agreeing local orders.
    let mut best: Option<(usize, usize)> = None;
    for i in 0..usable {
        if classes[i] == LevelClass::Failed {
            continue;
        }
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        let mut j = i;
        while j + 1 < usable && classes[j + 1] != LevelClass::Failed {
            let qk = q(j);
            let (nlo, nhi) = (lo.min(qk), hi.max(qk));
            if qk.is_nan() || qk < MIN_LOCAL_ORDER || nhi - nlo > AGREEMENT {
                break;
            }
            (lo, hi) = (nlo, nhi);
            j += 1;
        }
        if j > i && best.is_none_or(|(bi, bj)| j - i >= bj - bi) {
            best = Some((i, j));
        }
    }
    let asymptotic = best.map_or(0, |(i, j)| j - i + 1);
    if let Some((i, j)) = best {
        for c in &mut classes[i..=j] {
            *c = LevelClass::Asymptotic;
        }
        for c in &mut classes[j + 1..usable] {
            if *c != LevelClass::Failed {
                *c = LevelClass::RoundOff;
            }
        }
    }
    if asymptotic < min_asymptotic.max(2) {
        let count = |c: LevelClass| classes.iter().filter(|&&x| x == c).count();
        let err = StudyError::TooFewAsymptoticLevels {
            asymptotic,
            needed: min_asymptotic.max(2),
            levels: n,
            pre_asymptotic: count(LevelClass::PreAsymptotic) + count(LevelClass::Failed),
            round_off: count(LevelClass::RoundOff),
        };
        // Without a trustworthy run nothing is asymptotic.
        for c in classes.iter_mut() {
            if *c == LevelClass::Asymptotic {
                *c = LevelClass::PreAsymptotic;
            }
        }
        return (classes, Err(err));
    }
    let (i, j) = best.expect("a run exists");
    let pts: Vec<(f64, f64)> = (i..=j).map(|k| (dts[k].log2(), errors[k].log2())).collect();
    let m = pts.len() as f64;
    let (sx, sy) = pts.iter().fold((0.0, 0.0), |(a, b), (x, y)| (a + x, b + y));
    let (mx, my) = (sx / m, sy / m);
    let (sxx, sxy) = pts.iter().fold((0.0, 0.0), |(a, b), (x, y)| {
        (a + (x - mx) * (x - mx), b + (x - mx) * (y - my))
    });
    let order = sxy / sxx;
    let constant = (my - order * mx).exp2();
    (
        classes,
        Ok(OrderFit {
            order,
            constant,
            first: i,
            last: j,
        }),
    )
}

// ------------------------------------------------------- the report of `stability-plot convergence`

/// Whether a scheme of this nominal order is in the default set of the `convergence` command:
/// below [`HIGH_ORDER`], or of unknown order. The fifth-order pairs are left out of the default
/// set for its cost: [`ConvergenceStudy::high_order`] runs them in double-double arithmetic
/// on a 20-level ladder reaching 46 000 steps (about 4 s for both pairs on the six smooth
/// problems); name them with `--scheme`.
///
/// ```
/// # use stepwise::study::convergence::in_default_set;
/// assert!(in_default_set(Some(4)) && in_default_set(None) && !in_default_set(Some(5)));
/// ```
pub fn in_default_set(nominal_order: Option<u32>) -> bool {
    nominal_order.is_none_or(|p| p < HIGH_ORDER)
}

/// One level as the JSON report prints it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LevelReport {
    /// The time step.
    pub dt: f64,
    /// The error, `None` (JSON `null`) when the run failed.
    pub error: Option<f64>,
}

/// One study as the JSON report prints it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConvergenceReport {
    /// The scheme's id.
    pub id: String,
    /// The case's name.
    pub problem: String,
    /// The order the scheme claims.
    pub nominal_order: Option<u32>,
    /// The observed order, `None` when the fit is not trustworthy.
    pub observed_order: Option<f64>,
    /// The arithmetic of the runs (left out when double).
    #[serde(skip_serializing_if = "is_double")]
    pub arithmetic: Arithmetic,
    /// The ladder, coarsest first.
    pub levels: Vec<LevelReport>,
}

fn is_double(a: &Arithmetic) -> bool {
    *a == Arithmetic::Double
}

impl From<&Convergence> for ConvergenceReport {
    fn from(r: &Convergence) -> Self {
        Self {
            id: r.id.clone(),
            problem: r.problem.clone(),
            nominal_order: r.nominal_order,
            observed_order: r.observed_order().ok(),
            arithmetic: r.arithmetic,
            levels: r
                .levels
                .iter()
                .map(|l| LevelReport {
                    dt: l.dt,
                    error: l.error.is_finite().then_some(l.error),
                })
                .collect(),
        }
    }
}

fn fmt_e(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.3e}")
    } else {
        "failed".into()
    }
}

/// The text report: per study its levels (Δt, steps, error, final error, local order,
/// v-evaluations, class), then one summary line per study.
pub fn report_text(results: &[Convergence]) -> String {
    let mut text = String::new();
    for r in results {
        let nominal = r
            .nominal_order
            .map_or("unknown".to_string(), |p| p.to_string());
        let observed = match &r.fit {
            Ok(f) => format!(
                "observed {:.3} (fit on levels {}–{})",
                f.order, f.first, f.last
            ),
            Err(_) => "observed: not trustworthy".to_string(),
        };
        let arithmetic = match r.arithmetic {
            Arithmetic::Double => "",
            Arithmetic::DoubleDouble => ", in double-double arithmetic",
        };
        text.push_str(&format!(
            "{} on {}: nominal order {nominal}, {observed}{arithmetic}\n",
            r.id, r.problem
        ));
        text.push_str(&format!(
            "  {:>5}  {:>12}  {:>10}  {:>11}  {:>11}  {:>7}  {:>8}  class\n",
            "level", "Δt", "steps", "error", "final error", "order", "v-evals"
        ));
        let q = r.local_orders();
        for (k, l) in r.levels.iter().enumerate() {
            let order = if k == 0 || !q[k - 1].is_finite() {
                "".to_string()
            } else {
                format!("{:.3}", q[k - 1])
            };
            text.push_str(&format!(
                "  {k:>5}  {:>12.6e}  {:>10}  {:>11}  {:>11}  {order:>7}  {:>8}  {}\n",
                l.dt,
                l.steps,
                fmt_e(l.error),
                fmt_e(l.final_error),
                l.stats.v_evaluations,
                l.class.as_str()
            ));
        }
        text.push('\n');
    }
    text.push_str(&format!(
        "{:<34} {:<18} {:>7} {:>9}\n",
        "scheme", "problem", "nominal", "observed"
    ));
    for r in results {
        text.push_str(&format!(
            "{:<34} {:<18} {:>7} {:>9}\n",
            r.id,
            r.problem,
            r.nominal_order.map_or("?".to_string(), |p| p.to_string()),
            r.observed_order()
                .map_or("—".to_string(), |p| format!("{p:.3}"))
        ));
    }
    text
}

/// The studies grouped by case, in the order of `cases` (one figure panel each).
pub fn panels(cases: &[&str], results: &[Convergence]) -> Vec<(String, Vec<Convergence>)> {
    cases
        .iter()
        .map(|&c| {
            let of_case = results.iter().filter(|r| r.problem == c).cloned().collect();
            (c.to_string(), of_case)
        })
        .collect()
}

/// The one-line message for the studies whose fit is not trustworthy (`None` when all are).
pub fn untrustworthy(results: &[Convergence]) -> Option<String> {
    let failed: Vec<String> = results
        .iter()
        .filter_map(|r| {
            r.fit
                .as_ref()
                .err()
                .map(|e| match r.drifting_at_round_off() {
                    Some((from, to)) => format!(
                        "{} on {}: {e}; the local orders are still {} ({from:.2} → {to:.2}) where \
                         the error reaches round-off: on this problem the scheme's asymptotic \
                         regime lies below double-precision round-off",
                        r.id,
                        r.problem,
                        if to < from { "falling" } else { "rising" }
                    ),
                    None => format!("{} on {}: {e}", r.id, r.problem),
                })
        })
        .collect();
    match failed.len() {
        0 => None,
        1 => Some(failed[0].clone()),
        n => Some(format!(
            "{n} fits are not trustworthy; first: {}",
            failed[0]
        )),
    }
}
