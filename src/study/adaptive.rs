//! The study that answers the lecture's *"Adaptive error based: usually not worth the trouble
//! in graphics"*: on a set of problems whose output times are frames (24 per second), the cost
//! in v-evaluations to reach a target error at every frame time, for
//!
//! * **(a) the best constant Δt** per scheme: `m` equal steps per frame, the smallest `m` that
//!   reaches the target (doubling from one step per frame, then bisection on `m`);
//! * **(b) the stability-based Δt with fudge** per scheme ([`DtPolicy::Stable`]: the Jacobian's
//!   spectrum bounded at every step, the scheme's largest stable Δt times
//!   [`StepParams::fudge`]): the largest fudge factor on the ladder `0.9 · 2⁻ᵏ` (then bisected)
//!   that reaches the target;
//! * **(c) the adaptive pair** ([`DtPolicy::Adaptive`]) at the loosest tolerance on the ladder
//!   `rtol = 10⁻² · 2⁻ᵏ` (then bisected) that reaches the target, `atol = rtol ·` the smallest
//!   component scale. On the campfire the particle world's own `dt = "adaptive"` (one error
//!   norm over every spark's position and temperature, `atol = rtol`).
//!
//! Every run goes through the one controller ([`Stepper::run_frames`], or the particle world's
//! frame stepping for the campfire), so every approach lands exactly on every frame and pays
//! for it. Costs are the runs' own counters ([`Stats::v_evaluations`], including Newton's
//! evaluations and, for the stability-based Δt, the evaluation before every step); Jacobian
//! evaluations are reported beside them.
//!
//! **The error** of a run is the largest error over the frame times, component by component
//! relative to that component's largest magnitude over the reference run (Robertson's
//! y₂ ≈ 10⁻⁵ counts as much as y₁ ≈ 1; Van der Pol's fast y as much as x). For the campfire it is
//! the particles' positions relative to the largest coordinate reached and their temperatures
//! relative to the hottest spark, over the sparks alive in both runs (matched by id).
//!
//! **References**: exact solutions where they exist; otherwise RK4 at a tiny step and half of
//! it, Richardson-extrapolated ([`rk4_richardson`]); for the campfire, RK4 at
//! [`CAMPFIRE_REFERENCE_SUBSTEPS`] substeps per frame. The tests check each reference against
//! a finer one (and Robertson's against the published value at t = 40).
//!
//! ```
//! use stepwise::study::adaptive::{OdeCase, Setting, best_constant};
//! let case = OdeCase::new("decay", 1.0).unwrap();
//! let run = case.run(&stepwise::scheme::forward_euler(), Setting::Constant { steps_per_frame: 4 });
//! assert_eq!(run.steps, 4 * 24); // 24 frames, 4 steps each
//! let best = best_constant(&case, &stepwise::scheme::rk4(), 1e-6).unwrap();
//! assert_eq!(best.setting, Setting::Constant { steps_per_frame: 1 }); // one step per frame
//! assert_eq!(best.v_evaluations, 4 * 24);
//! ```
//!
//! # References
//! R. Bridson, CS533D "Particle Systems" (selecting time steps); E. Hairer, S. P. Nørsett and
//! G. Wanner, Solving Ordinary Differential Equations I, §II.4 (work-precision diagrams).

use crate::analysis::{StabilityFunction, StableDt, max_stable_dt};
use crate::error::{StepError, StudyError};
use crate::integrate::{DtPolicy, Stats, StepParams, Stepper, System};
use crate::particles::{Attribute, ParticleWorld, Scene};
use crate::scheme::Scheme;
use crate::study::problems::Problem;
use serde::Serialize;

/// Frames per second: the output times of every problem are `k / FPS`.
pub const FPS: f64 = 24.0;

/// The default target errors (relative, see the module docs): `1e-3` (a fraction of a pixel
/// on a frame a thousand pixels high: what an animation needs) and `1e-6` (a numerical one).
pub const TARGETS: [f64; 2] = [1e-3, 1e-6];

/// The problems of the study, as `(spec, end time in s)`; `campfire` is the scene
/// `scenes/campfire.toml` over [`CAMPFIRE_FRAMES`] frames.
pub const PROBLEMS: [(&str, f64); 7] = [
    ("decay", 1.0),
    ("rotation", std::f64::consts::TAU),
    ("van-der-pol:mu=1", 5.0),
    ("van-der-pol:mu=1000", 3.0),
    ("robertson", 40.0),
    ("vortex", std::f64::consts::TAU),
    ("campfire", CAMPFIRE_FRAMES as f64 / FPS),
];

/// The most steps one run of an ODE problem may take (the controller's step cap): a scheme that
/// needs more to reach the target is reported as not reaching it.
pub const MAX_STEPS: u64 = 100_000;

/// The most substeps per frame one campfire run may take.
pub const CAMPFIRE_MAX_SUBSTEPS: u32 = 64;

/// Frames of the campfire run (2 s: the sparks' population is at its steady state).
pub const CAMPFIRE_FRAMES: u32 = 48;

/// Substeps per frame of the campfire's RK4 reference.
pub const CAMPFIRE_REFERENCE_SUBSTEPS: u32 = 32;

/// The fudge factors of (b): `FUDGE_START · 2⁻ᵏ` for `k = 0 ..= FUDGE_HALVINGS`.
pub const FUDGE_START: f64 = 0.9;
/// See [`FUDGE_START`].
pub const FUDGE_HALVINGS: u32 = 10;

/// Bisection steps after a ladder has bracketed the target (resolution 2^(1/2^BISECTIONS) on
/// the fudge and tolerance ladders, `m / 2^BISECTIONS` on the steps per frame).
pub const BISECTIONS: u32 = 4;

/// The tolerances of (c): `rtol = TOL_START · 2⁻ᵏ` for `k = 0 ..= TOL_HALVINGS` (then
/// bisected), with `atol = rtol ·` the smallest component scale of the problem.
pub const TOL_START: f64 = 1e-2;
/// See [`TOL_START`].
pub const TOL_HALVINGS: u32 = 34;

/// How a run picks Δt.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Setting {
    /// `steps_per_frame` equal steps per frame: Δt = frame / m.
    Constant {
        /// m.
        steps_per_frame: u64,
    },
    /// The stability-based Δt times `fudge`.
    Stable {
        /// The fudge factor in (0, 1].
        fudge: f64,
    },
    /// The error-based Δt ([`DtPolicy::Adaptive`]) of an embedded pair.
    Adaptive {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance.
        atol: f64,
    },
}

impl Setting {
    /// The approach this setting belongs to.
    pub fn approach(&self) -> Approach {
        match self {
            Setting::Constant { .. } => Approach::Constant,
            Setting::Stable { .. } => Approach::Stable,
            Setting::Adaptive { .. } => Approach::Adaptive,
        }
    }

    /// A short description: `Δt = frame/3`, `stable × 0.45`.
    pub fn describe(&self) -> String {
        match *self {
            Setting::Constant { steps_per_frame: 1 } => "Δt = frame".to_string(),
            Setting::Constant { steps_per_frame } => format!("Δt = frame/{steps_per_frame}"),
            Setting::Stable { fudge } => format!("stable Δt × {}", short(fudge)),
            Setting::Adaptive { rtol, .. } => format!("rtol {rtol:.2e}"),
        }
    }
}

/// A number with 3 significant digits for labels.
fn short(v: f64) -> String {
    let s = format!("{v:.3}");
    if v >= 1e-2 {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{v:.2e}")
    }
}

/// The three ways of choosing Δt the study compares.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Approach {
    /// (a) the best constant Δt.
    Constant,
    /// (b) the stability-based Δt with fudge.
    Stable,
    /// (c) the adaptive pair.
    Adaptive,
}

impl Approach {
    /// All three, in the order (a), (b), (c).
    pub const ALL: [Approach; 3] = [Approach::Constant, Approach::Stable, Approach::Adaptive];

    /// The words the tables print.
    pub fn as_str(self) -> &'static str {
        match self {
            Approach::Constant => "constant Δt",
            Approach::Stable => "stable Δt × fudge",
            Approach::Adaptive => "adaptive",
        }
    }
}

/// One run: its setting, its error at the frame times and its counters.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Run {
    /// The scheme's id.
    pub scheme: String,
    /// How Δt was chosen.
    pub setting: Setting,
    /// The largest relative error over the frame times (`∞` when the run failed).
    pub error: f64,
    /// v-evaluations of the whole run.
    pub v_evaluations: u64,
    /// Jacobian evaluations of the whole run.
    pub jacobian_evaluations: u64,
    /// Accepted steps.
    pub steps: u64,
    /// Rejected steps (failed Newton solves).
    pub rejected: u64,
    /// For [`Setting::Stable`]: every Δt was stable at every step (the fudge changes nothing).
    pub unbounded: bool,
    /// Why the run failed, when it did.
    pub failure: Option<String>,
    /// What kind of failure, for the searches.
    pub failure_kind: Option<FailureKind>,
}

/// Why a run failed, as far as the searches care.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum FailureKind {
    /// It would need more steps than the cap allows: a smaller Δt would need even more.
    Budget,
    /// The scheme has no stable Δt for the Jacobian's spectrum (or no stability function): no
    /// fudge helps.
    NoStableDt,
    /// Anything else (blew up, Newton failed): a smaller Δt may help.
    Other,
}

impl FailureKind {
    fn of(e: &StepError) -> Self {
        match e {
            StepError::TooManySteps { .. } | StepError::StepCapReached { .. } => {
                FailureKind::Budget
            }
            StepError::NoStableDt { .. } | StepError::Unsupported { .. } => FailureKind::NoStableDt,
            _ => FailureKind::Other,
        }
    }
}

impl Run {
    fn failed(scheme: &Scheme, setting: Setting, why: String, kind: FailureKind) -> Self {
        Self {
            scheme: scheme.id().to_string(),
            setting,
            error: f64::INFINITY,
            v_evaluations: 0,
            jacobian_evaluations: 0,
            steps: 0,
            rejected: 0,
            unbounded: false,
            failure: Some(why),
            failure_kind: Some(kind),
        }
    }

    fn with_stats(scheme: &Scheme, setting: Setting, error: f64, stats: &Stats) -> Self {
        Self {
            scheme: scheme.id().to_string(),
            setting,
            error,
            v_evaluations: stats.v_evaluations,
            jacobian_evaluations: stats.jacobian_evaluations,
            steps: stats.steps,
            rejected: stats.rejected_steps,
            unbounded: false,
            failure: None,
            failure_kind: None,
        }
    }

    /// The run reached `target`.
    pub fn reaches(&self, target: f64) -> bool {
        self.failure.is_none() && self.error <= target
    }

    /// The run failed because it would need more steps than allowed.
    fn over_budget(&self) -> bool {
        self.failure_kind == Some(FailureKind::Budget)
    }
}

/// A problem of the study: runs a scheme with a [`Setting`] and measures the error at the frame
/// times against its reference.
pub trait StudyCase: Send + Sync {
    /// The problem's name (a problem spec, or `campfire`).
    fn name(&self) -> &str;
    /// Number of frames.
    fn frames(&self) -> usize;
    /// One run.
    fn run(&self, scheme: &Scheme, setting: Setting) -> Run;
    /// Only explicit schemes are studied on this problem (default `false`).
    fn explicit_only(&self) -> bool {
        false
    }
    /// Runs of [`Setting::Adaptive`] are possible on this problem (default `true`).
    fn adaptive_available(&self) -> bool {
        true
    }
    /// The absolute tolerance that goes with a relative one (default: equal).
    fn atol_for(&self, rtol: f64) -> f64 {
        rtol
    }
}

/// A built-in [`Problem`] over `[0, T]` with frames at `k / FPS` and its reference there.
#[derive(Debug, Clone)]
pub struct OdeCase {
    spec: String,
    problem: Problem,
    frames: usize,
    reference: Vec<Vec<f64>>,
    scale: Vec<f64>,
    max_steps: u64,
    templates: Templates,
}

/// Per scheme, a stepper whose cache of stability limits along directions of the spectrum has
/// been filled at the reference states (or why the scheme has no stable Δt there).
type Templates = std::sync::Arc<std::sync::Mutex<Vec<(String, Result<Stepper, StepError>)>>>;

/// RK4 from `x0` at `t = 0` through `times` (sorted, after 0) with `n = ⌈(tₖ − tₖ₋₁)·per_unit⌉`
/// equal steps between consecutive times and again with `2n`, Richardson-extrapolated
/// (`(16 x_{h/2} − x_h) / 15`): fifth-order accurate where the solution is smooth on the step.
pub fn rk4_richardson<S: System>(
    sys: &S,
    x0: &[f64],
    times: &[f64],
    per_unit: f64,
) -> Result<Vec<Vec<f64>>, StepError> {
    let run = |refine: u64| -> Result<Vec<Vec<f64>>, StepError> {
        let mut stepper = Stepper::new(&crate::scheme::rk4(), StepParams::default())?;
        let (mut t, mut x) = (0.0, x0.to_vec());
        let mut out = Vec::with_capacity(times.len());
        for &target in times {
            let n = ((target - t) * per_unit).ceil().max(1.0) as u64 * refine;
            let (start, dt) = (t, (target - t) / n as f64);
            for i in 0..n {
                let mut ti = start + i as f64 * dt;
                stepper.step(sys, &mut ti, &mut x, dt)?;
            }
            t = target;
            out.push(x.clone());
        }
        Ok(out)
    };
    let (coarse, fine) = (run(1)?, run(2)?);
    Ok(coarse
        .iter()
        .zip(&fine)
        .map(|(c, f)| {
            c.iter()
                .zip(f)
                .map(|(c, f)| (16.0 * f - c) / 15.0)
                .collect()
        })
        .collect())
}

/// Steps per unit time of the RK4 references of problems without an exact solution.
fn reference_resolution(problem: &Problem) -> f64 {
    match problem.kind() {
        crate::study::problems::ProblemKind::VanDerPol { mu } => {
            (2048.0 * mu.max(1.0)).min(65536.0)
        }
        crate::study::problems::ProblemKind::Robertson => 8192.0,
        _ => 4096.0,
    }
}

impl OdeCase {
    /// The problem `spec` over `[0, ⌈T·FPS⌉ / FPS]` with its reference at the frame times.
    pub fn new(spec: &str, t_end: f64) -> Result<Self, crate::Error> {
        let problem = Problem::by_name(spec)?;
        if !(t_end > 0.0 && t_end * FPS <= 10_000.0) {
            return Err(StudyError::BadParameter {
                name: "end time",
                value: t_end,
                expected: "positive, at most 10000 frames",
            }
            .into());
        }
        let frames = (t_end * FPS).ceil() as usize;
        let times: Vec<f64> = (1..=frames).map(|k| k as f64 / FPS).collect();
        let reference = match problem.exact(0.0) {
            Some(_) => times
                .iter()
                .map(|&t| problem.exact(t).expect("exact"))
                .collect(),
            None => rk4_richardson(
                &problem,
                &problem.initial_state(),
                &times,
                reference_resolution(&problem),
            )
            .map_err(StudyError::from)?,
        };
        let n = problem.dim();
        let scale = (0..n)
            .map(|i| {
                let m = reference
                    .iter()
                    .map(|x| x[i].abs())
                    .fold(problem.initial_state()[i].abs(), f64::max);
                if m > 0.0 { m } else { 1.0 }
            })
            .collect();
        Ok(Self {
            spec: spec.to_string(),
            problem,
            frames,
            reference,
            scale,
            max_steps: MAX_STEPS,
            templates: Default::default(),
        })
    }

    /// A stepper for the stability-based Δt with its limits along the spectrum's directions
    /// already root-found at every reference state (exact root finding is the expensive part of
    /// [`Stepper::stable_dt`]; the cache changes no result, only the time), made once per
    /// scheme; a clone with zero counters and no step taken.
    fn stable_template(&self, scheme: &Scheme) -> Result<Stepper, StepError> {
        let mut templates = self
            .templates
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        if let Some((_, t)) = templates.iter().find(|(id, _)| id == scheme.id()) {
            return t.clone();
        }
        let made = (|| {
            let mut st = Stepper::new(scheme, StepParams::default())?;
            let mut states = vec![(0.0, self.problem.initial_state())];
            states.extend(
                self.reference
                    .iter()
                    .enumerate()
                    .map(|(k, x)| ((k + 1) as f64 / FPS, x.clone())),
            );
            for (t, x) in &states {
                st.stable_dt(&self.problem, *t, x)?;
            }
            st.reset_stats();
            Ok(st)
        })();
        templates.push((scheme.id().to_string(), made.clone()));
        made
    }

    /// Set the step cap of every run (default [`MAX_STEPS`]).
    pub fn with_max_steps(mut self, max_steps: u64) -> Self {
        self.max_steps = max_steps.max(1);
        self
    }

    /// The problem.
    pub fn problem(&self) -> &Problem {
        &self.problem
    }

    /// The reference at the frame times `k / FPS`, `k = 1 …`.
    pub fn reference(&self) -> &[Vec<f64>] {
        &self.reference
    }

    /// Each component's largest magnitude over the reference (the error's scale).
    pub fn scale(&self) -> &[f64] {
        &self.scale
    }

    /// The relative error of `states` at the frame times (`∞` if any is not finite).
    pub fn error_of(&self, states: &[Vec<f64>]) -> f64 {
        let mut e = 0.0f64;
        for (x, r) in states.iter().zip(&self.reference) {
            for ((a, b), s) in x.iter().zip(r).zip(&self.scale) {
                let d = (a - b).abs() / s;
                if !d.is_finite() {
                    return f64::INFINITY;
                }
                e = e.max(d);
            }
        }
        e
    }

    /// One run (see [`StudyCase::run`]).
    pub fn run(&self, scheme: &Scheme, setting: Setting) -> Run {
        let mut params = StepParams::default().with_max_steps(self.max_steps);
        let policy = match setting {
            Setting::Constant { steps_per_frame } => {
                if steps_per_frame == 0 {
                    return Run::failed(
                        scheme,
                        setting,
                        "0 steps per frame".into(),
                        FailureKind::Other,
                    );
                }
                DtPolicy::FrameFraction(1.0 / steps_per_frame as f64)
            }
            Setting::Stable { fudge } => {
                params = params.with_fudge(fudge);
                DtPolicy::Stable
            }
            Setting::Adaptive { rtol, atol } => DtPolicy::Adaptive { rtol, atol },
        };
        let made = match setting {
            Setting::Stable { .. } => self.stable_template(scheme).and_then(|mut s| {
                s.set_params(params)?;
                Ok(s)
            }),
            _ => Stepper::new(scheme, params),
        };
        let mut stepper = match made {
            Ok(s) => s,
            Err(e) => return Run::failed(scheme, setting, e.to_string(), FailureKind::of(&e)),
        };
        let mut states = Vec::with_capacity(self.frames);
        let mut unbounded = matches!(setting, Setting::Stable { .. });
        for frame in stepper.frames(
            &self.problem,
            0.0,
            self.problem.initial_state(),
            1.0 / FPS,
            self.frames,
            policy,
        ) {
            match frame {
                Ok(f) if f.index == 0 => {}
                Ok(f) => {
                    unbounded &= matches!(f.steps.bound, Some(StableDt::Unbounded));
                    states.push(f.x);
                }
                Err(e) => {
                    return Run::failed(scheme, setting, e.to_string(), FailureKind::of(&e));
                }
            }
        }
        let mut run = Run::with_stats(scheme, setting, self.error_of(&states), stepper.stats());
        run.unbounded = unbounded;
        run
    }
}

/// What a campfire run yields: the sparks at every frame, the counters and whether every Δt
/// was stable; or why it failed.
type SceneRun = Result<(Vec<Sparks>, Stats, bool), (String, FailureKind)>;

impl StudyCase for OdeCase {
    fn name(&self) -> &str {
        &self.spec
    }
    fn frames(&self) -> usize {
        self.frames
    }
    /// `rtol ·` the smallest component scale (Robertson's y₂ ≈ 10⁻⁵ is resolved as finely,
    /// relatively, as y₁).
    fn atol_for(&self, rtol: f64) -> f64 {
        rtol * self.scale.iter().copied().fold(f64::INFINITY, f64::min)
    }
    fn run(&self, scheme: &Scheme, setting: Setting) -> Run {
        OdeCase::run(self, scheme, setting)
    }
}

/// The sparks at one frame: ids (ascending), positions, temperatures.
#[derive(Debug, Clone, PartialEq)]
struct Sparks {
    ids: Vec<u64>,
    position: Vec<f64>,
    temperature: Vec<f64>,
}

/// The campfire scene (`scenes/campfire.toml`) as a study problem: its particle world stepped
/// through the world's own frame stepping (the one controller), the sparks compared by id with
/// an RK4 reference at [`CAMPFIRE_REFERENCE_SUBSTEPS`] substeps per frame.
#[derive(Debug, Clone)]
pub struct SceneCase {
    name: String,
    scene: Scene,
    frames: u32,
    reference: Vec<Sparks>,
    position_scale: f64,
    temperature_scale: f64,
    max_substeps: u32,
}

impl SceneCase {
    /// The shipped campfire scene over [`CAMPFIRE_FRAMES`] frames.
    pub fn campfire() -> Result<Self, StudyError> {
        let src = include_str!("../../scenes/campfire.toml");
        let scene = Scene::parse(src, "scenes/campfire.toml").map_err(|e| StudyError::Scene {
            scene: "campfire".into(),
            message: e.to_string(),
        })?;
        Self::new("campfire", scene, CAMPFIRE_FRAMES)
    }

    /// A scene over `frames` frames, with its RK4 reference; the scene's own scheme and Δt
    /// policy are ignored (each run sets them).
    pub fn new(name: &str, scene: Scene, frames: u32) -> Result<Self, StudyError> {
        let err = |message: String| StudyError::Scene {
            scene: name.to_string(),
            message,
        };
        scene.budget(frames).map_err(err)?;
        let mut case = Self {
            name: name.to_string(),
            scene,
            frames,
            reference: Vec::new(),
            position_scale: 1.0,
            temperature_scale: 1.0,
            max_substeps: CAMPFIRE_MAX_SUBSTEPS,
        };
        let (reference, _, _) = case
            .simulate(
                &crate::scheme::rk4(),
                DtPolicy::FrameFraction(1.0 / f64::from(CAMPFIRE_REFERENCE_SUBSTEPS)),
                None,
                CAMPFIRE_REFERENCE_SUBSTEPS,
            )
            .map_err(|(e, _)| err(e))?;
        let max_abs = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let scale = |f: &dyn Fn(&Sparks) -> f64| {
            let s = reference.iter().map(f).fold(0.0, f64::max);
            if s > 0.0 { s } else { 1.0 }
        };
        case.position_scale = scale(&|s| max_abs(&s.position));
        case.temperature_scale = scale(&|s| max_abs(&s.temperature));
        case.reference = reference;
        Ok(case)
    }

    /// Set the most substeps per frame a run may take (default [`CAMPFIRE_MAX_SUBSTEPS`]).
    pub fn with_max_substeps(mut self, n: u32) -> Self {
        self.max_substeps = n.max(1);
        self
    }

    /// The largest coordinate any reference spark reaches (m): the position error's scale.
    pub fn position_scale(&self) -> f64 {
        self.position_scale
    }

    /// Sparks alive at each reference frame.
    pub fn reference_counts(&self) -> Vec<usize> {
        self.reference.iter().map(|s| s.ids.len()).collect()
    }

    /// The world of the scene with `scheme`, stepped `frames` frames with `policy` (and the
    /// stability-based Δt's `fudge`).
    fn simulate(
        &self,
        scheme: &Scheme,
        policy: DtPolicy,
        fudge: Option<f64>,
        max_substeps: u32,
    ) -> SceneRun {
        use crate::particles::ParticleError;
        let kind = |e: &ParticleError| match e {
            ParticleError::TooManySubsteps { .. } => FailureKind::Budget,
            ParticleError::NoneStable { .. } => FailureKind::NoStableDt,
            ParticleError::Step {
                source: StepError::StepCapReached { .. } | StepError::TooManySteps { .. },
                ..
            } => FailureKind::Budget,
            _ => FailureKind::Other,
        };
        let fail = |e: ParticleError| (e.to_string(), kind(&e));
        let (mut world, _notes): (ParticleWorld, _) = self
            .scene
            .build(None, Some(scheme.clone().into()))
            .map_err(fail)?;
        if let Some(f) = fudge {
            let p = world.params().with_fudge(f);
            world
                .set_params(p)
                .map_err(|e| (e.to_string(), FailureKind::Other))?;
        }
        // an error-based run may take as many steps per frame as the constant ones at most
        let p = world.params().with_max_steps(u64::from(max_substeps));
        world
            .set_params(p)
            .map_err(|e| (e.to_string(), FailureKind::Other))?;
        world
            .set_dt_policy(policy, max_substeps, None)
            .map_err(fail)?;
        if let Some(n) = world.substeps()
            && n > max_substeps
        {
            return Err((
                format!(
                    "{} needs {n} substeps per frame; at most {max_substeps} substeps per frame are allowed",
                    scheme.id(),
                ),
                FailureKind::Budget,
            ));
        }
        let unbounded = match (policy, fudge) {
            (DtPolicy::Stable, Some(fudge)) => matches!(
                max_stable_dt(
                    &StabilityFunction::from_tableau(scheme.tableau()),
                    &world.eigenvalues(),
                    fudge
                ),
                Ok(StableDt::Unbounded)
            ),
            _ => false,
        };
        let mut out = Vec::with_capacity(self.frames as usize);
        for _ in 0..self.frames {
            world.step_frame().map_err(fail)?;
            let p = &world.particles;
            out.push(Sparks {
                ids: p.ids().to_vec(),
                position: p
                    .column(Attribute::Position)
                    .map(<[f64]>::to_vec)
                    .unwrap_or_default(),
                temperature: p
                    .column(Attribute::Temperature)
                    .map(<[f64]>::to_vec)
                    .unwrap_or_default(),
            });
        }
        Ok((out, world.stats.integration, unbounded))
    }

    /// The relative error of `frames` against the reference over the sparks alive in both.
    fn error_of(&self, frames: &[Sparks]) -> f64 {
        let mut e = 0.0f64;
        for (a, r) in frames.iter().zip(&self.reference) {
            let (mut i, mut j) = (0, 0);
            while i < a.ids.len() && j < r.ids.len() {
                match a.ids[i].cmp(&r.ids[j]) {
                    std::cmp::Ordering::Less => i += 1,
                    std::cmp::Ordering::Greater => j += 1,
                    std::cmp::Ordering::Equal => {
                        for c in 0..3 {
                            let d = (a.position[3 * i + c] - r.position[3 * j + c]).abs();
                            e = e.max(d / self.position_scale);
                        }
                        if let (Some(x), Some(y)) = (a.temperature.get(i), r.temperature.get(j)) {
                            e = e.max((x - y).abs() / self.temperature_scale);
                        }
                        if !e.is_finite() {
                            return f64::INFINITY;
                        }
                        i += 1;
                        j += 1;
                    }
                }
            }
        }
        e
    }
}

impl StudyCase for SceneCase {
    fn name(&self) -> &str {
        &self.name
    }
    fn frames(&self) -> usize {
        self.frames as usize
    }
    /// The campfire is not stiff (RK4's stable Δt is longer than a frame): implicit schemes
    /// would pay Newton and finite-difference Jacobians per spark for nothing.
    fn explicit_only(&self) -> bool {
        true
    }
    fn run(&self, scheme: &Scheme, setting: Setting) -> Run {
        let (policy, fudge) = match setting {
            Setting::Constant { steps_per_frame } => {
                if steps_per_frame > u64::from(self.max_substeps) {
                    return Run::failed(
                        scheme,
                        setting,
                        format!(
                            "{steps_per_frame} substeps per frame; at most {} substeps per frame are allowed",
                            self.max_substeps
                        ),
                        FailureKind::Budget,
                    );
                }
                (
                    DtPolicy::FrameFraction(1.0 / steps_per_frame.max(1) as f64),
                    None,
                )
            }
            Setting::Stable { fudge } => (DtPolicy::Stable, Some(fudge)),
            Setting::Adaptive { rtol, atol } => (DtPolicy::Adaptive { rtol, atol }, None),
        };
        match self.simulate(scheme, policy, fudge, self.max_substeps) {
            Ok((frames, stats, unbounded)) => {
                let mut run = Run::with_stats(scheme, setting, self.error_of(&frames), &stats);
                run.unbounded = unbounded;
                run
            }
            Err((why, kind)) => Run::failed(scheme, setting, why, kind),
        }
    }
}

/// The cheapest of `runs` reaching `target`.
fn cheapest<'a>(runs: impl IntoIterator<Item = &'a Run>, target: f64) -> Option<Run> {
    runs.into_iter()
        .filter(|r| r.reaches(target))
        .min_by_key(|r| r.v_evaluations)
        .cloned()
}

/// (a): the cheapest constant Δt = frame / m reaching `target`: m doubles from 1 until a run
/// reaches it (or the step cap is reached: `None`), then [`BISECTIONS`] bisections on m between
/// the last failing and the first succeeding m; the cheapest run reaching the target.
pub fn best_constant(case: &dyn StudyCase, scheme: &Scheme, target: f64) -> Option<Run> {
    let run = |m: u64| case.run(scheme, Setting::Constant { steps_per_frame: m });
    let mut runs = Vec::new();
    let (mut lo, mut hi) = (0u64, 1u64);
    loop {
        let r = run(hi);
        let (reached, over) = (r.reaches(target), r.over_budget());
        runs.push(r);
        if reached {
            break;
        }
        if over || hi >= 1 << 40 {
            return None;
        }
        (lo, hi) = (hi, 2 * hi);
    }
    for _ in 0..BISECTIONS {
        if hi - lo <= 1 {
            break;
        }
        let mid = lo + (hi - lo) / 2;
        let r = run(mid);
        if r.reaches(target) {
            hi = mid;
        } else {
            lo = mid;
        }
        runs.push(r);
    }
    cheapest(&runs, target)
}

/// (b): the largest fudge on the ladder `FUDGE_START · 2⁻ᵏ` whose stability-based run reaches
/// `target`, refined by [`BISECTIONS`] bisections in log fudge; `None` when no fudge does
/// (or every Δt is stable, so the fudge changes nothing, or the step cap is reached).
pub fn best_stable(case: &dyn StudyCase, scheme: &Scheme, target: f64) -> Option<Run> {
    halving_ladder(
        FUDGE_START,
        FUDGE_HALVINGS,
        target,
        |fudge| case.run(scheme, Setting::Stable { fudge }),
        |r| r.unbounded,
    )
}

/// (c): the loosest tolerance on the ladder `TOL_START · 2⁻ᵏ` at which the pair's adaptive
/// run reaches `target`, refined by [`BISECTIONS`] bisections in log tolerance; `None` when no
/// tolerance does (or the step cap is reached first).
pub fn best_adaptive(case: &dyn StudyCase, pair: &Scheme, target: f64) -> Option<Run> {
    halving_ladder(
        TOL_START,
        TOL_HALVINGS,
        target,
        |rtol| {
            case.run(
                pair,
                Setting::Adaptive {
                    rtol,
                    atol: case.atol_for(rtol),
                },
            )
        },
        |_| false,
    )
}

/// The search of (b) and (c): run at `start · 2⁻ᵏ` for k = 0..=`halvings` until a run reaches
/// `target` (stopping with `None` at the step cap, at "no stable Δt", or when `stop` says the
/// parameter changes nothing), then [`BISECTIONS`] bisections in log parameter between the
/// first reaching value and the one before it; the cheapest reaching run.
fn halving_ladder(
    start: f64,
    halvings: u32,
    target: f64,
    run: impl Fn(f64) -> Run,
    stop: impl Fn(&Run) -> bool,
) -> Option<Run> {
    let mut runs = Vec::new();
    let mut hi = start;
    let mut lo = None;
    for k in 0..=halvings {
        let p = start * 0.5f64.powi(k as i32);
        let r = run(p);
        let stopped = stop(&r)
            || matches!(
                r.failure_kind,
                Some(FailureKind::Budget | FailureKind::NoStableDt)
            );
        let reached = r.reaches(target);
        runs.push(r);
        if reached {
            lo = Some(p);
            break;
        }
        if stopped {
            return None;
        }
        hi = p;
    }
    let mut lo = lo?; // reaches
    if lo < hi {
        for _ in 0..BISECTIONS {
            let mid = (lo * hi).sqrt();
            let r = run(mid);
            if r.reaches(target) {
                lo = mid;
            } else {
                hi = mid;
            }
            runs.push(r);
        }
    }
    cheapest(&runs, target)
}

/// The schemes of (a) and (b): explicit and implicit catalogue schemes of orders 1 to 5
/// (Bogacki–Shampine, Dormand–Prince and TR-BDF2 at a constant Δt too, for comparison with
/// their adaptive use).
pub fn study_schemes() -> Vec<Scheme> {
    use crate::scheme::*;
    vec![
        forward_euler(),
        heun(),
        rk3(),
        bogacki_shampine(),
        rk4(),
        dormand_prince(),
        backward_euler(),
        trapezoid(),
        sdirk2(),
        tr_bdf2(),
    ]
}

/// The embedded pairs of (c): Heun–Euler 2(1), Bogacki–Shampine 3(2), Dormand–Prince 5(4),
/// Tsitouras 5(4) and the L-stable TR-BDF2 pair for stiff problems.
pub fn study_pairs() -> Vec<Scheme> {
    use crate::scheme::*;
    vec![
        heun_euler(),
        bogacki_shampine(),
        dormand_prince(),
        tsitouras5(),
        tr_bdf2(),
    ]
}

/// One approach's best on one problem for one target: the cheapest scheme and setting, and
/// every scheme's best.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ApproachResult {
    /// Which approach.
    pub approach: Approach,
    /// Whether it was measured (the adaptive controller may be missing).
    pub measured: bool,
    /// Each scheme's cheapest run reaching the target (schemes that never reach it are left
    /// out; see `not_reached`).
    pub per_scheme: Vec<Run>,
    /// Schemes that do not reach the target (within the step cap and the ladders).
    pub not_reached: Vec<String>,
}

impl ApproachResult {
    /// The cheapest run of all schemes.
    pub fn best(&self) -> Option<&Run> {
        self.per_scheme.iter().min_by_key(|r| r.v_evaluations)
    }
}

/// The study's answer on one problem for one target.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ProblemResult {
    /// The problem.
    pub problem: String,
    /// Frames (output times `k / FPS`).
    pub frames: usize,
    /// The target error.
    pub target: f64,
    /// (a), (b), (c).
    pub approaches: Vec<ApproachResult>,
    /// The cheapest approach among the measured ones, when any reaches the target.
    pub winner: Option<Approach>,
    /// For each other measured approach that reaches the target, its best cost over the
    /// winner's: `(approach, ratio)`.
    pub ratios: Vec<(Approach, f64)>,
}

impl ProblemResult {
    /// The result of `approach`.
    pub fn approach(&self, approach: Approach) -> Option<&ApproachResult> {
        self.approaches.iter().find(|a| a.approach == approach)
    }

    /// One sentence: who wins and by how much.
    pub fn verdict(&self) -> String {
        let Some(w) = self.winner else {
            return format!(
                "{}, target {:e}: no approach reaches the target",
                self.problem, self.target
            );
        };
        let best = self
            .approach(w)
            .and_then(ApproachResult::best)
            .expect("winner");
        let mut s = format!(
            "{}, target {:e}: {} wins ({} {}, {} v-evaluations)",
            self.problem,
            self.target,
            w.as_str(),
            best.scheme,
            best.setting.describe(),
            best.v_evaluations
        );
        for (a, ratio) in &self.ratios {
            s.push_str(&format!("; {:.2}× cheaper than {}", ratio, a.as_str()));
        }
        for a in &self.approaches {
            if !a.measured {
                s.push_str(&format!("; {} not measured", a.approach.as_str()));
            } else if a.per_scheme.is_empty() {
                s.push_str(&format!("; {} never reaches it", a.approach.as_str()));
            }
        }
        s
    }
}

/// The whole study: every problem, every target.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AdaptiveReport {
    /// Frames per second of the output times.
    pub fps: f64,
    /// Per problem and target, problems in order, targets in order within each.
    pub results: Vec<ProblemResult>,
    /// Total v-evaluations of every run of the study (searches and references excluded).
    pub study_v_evaluations: u64,
}

/// The settings of the study.
#[derive(Debug, Clone, PartialEq)]
pub struct AdaptiveStudy {
    /// The problems, `(spec, end time)`; `campfire` is the scene.
    pub problems: Vec<(String, f64)>,
    /// The target errors.
    pub targets: Vec<f64>,
    /// The schemes of (a) and (b).
    pub schemes: Vec<Scheme>,
    /// The embedded pairs of (c).
    pub pairs: Vec<Scheme>,
}

impl Default for AdaptiveStudy {
    fn default() -> Self {
        Self {
            problems: PROBLEMS.iter().map(|(s, t)| (s.to_string(), *t)).collect(),
            targets: TARGETS.to_vec(),
            schemes: study_schemes(),
            pairs: study_pairs(),
        }
    }
}

/// Count the v-evaluations of every run a search makes.
struct Counting<'a> {
    case: &'a dyn StudyCase,
    total: std::sync::atomic::AtomicU64,
    memo: std::sync::Mutex<Vec<(String, Setting, Run)>>,
}

impl StudyCase for Counting<'_> {
    fn name(&self) -> &str {
        self.case.name()
    }
    fn frames(&self) -> usize {
        self.case.frames()
    }
    fn atol_for(&self, rtol: f64) -> f64 {
        self.case.atol_for(rtol)
    }
    fn run(&self, scheme: &Scheme, setting: Setting) -> Run {
        let lock = || {
            self.memo
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner)
        };
        if let Some((_, _, r)) = lock()
            .iter()
            .find(|(id, s, _)| id == scheme.id() && *s == setting)
        {
            return r.clone();
        }
        let r = self.case.run(scheme, setting);
        self.total
            .fetch_add(r.v_evaluations, std::sync::atomic::Ordering::Relaxed);
        lock().push((scheme.id().to_string(), setting, r.clone()));
        r
    }
}

/// A study problem by spec: `campfire`, or a built-in problem.
pub fn case_by_spec(spec: &str, t_end: f64) -> Result<Box<dyn StudyCase>, crate::Error> {
    if spec.trim() == "campfire" {
        return Ok(Box::new(SceneCase::campfire()?));
    }
    Ok(Box::new(OdeCase::new(spec.trim(), t_end)?))
}

/// The most problems and targets one study takes (each costs up to a few seconds).
pub const MAX_PROBLEMS: usize = 10;
/// See [`MAX_PROBLEMS`].
pub const MAX_TARGETS: usize = 4;

impl AdaptiveStudy {
    /// The study on `specs` (the study's span for its own problems, the default end time for
    /// other built-in problems; `campfire` is the scene); an empty list keeps the default set.
    ///
    /// ```
    /// # use stepwise::study::adaptive::AdaptiveStudy;
    /// let s = AdaptiveStudy::default().with_problems(&["vortex", "spring"]).unwrap();
    /// assert_eq!(s.problems[1], ("spring".to_string(), 1.0));
    /// assert!(AdaptiveStudy::default().with_problems(&["lorenz"]).is_err());
    /// ```
    pub fn with_problems(mut self, specs: &[impl AsRef<str>]) -> Result<Self, crate::Error> {
        if specs.is_empty() {
            return Ok(self);
        }
        self.problems = specs
            .iter()
            .map(|spec| {
                let spec = spec.as_ref().trim();
                if let Some((_, t)) = PROBLEMS.iter().find(|(s, _)| *s == spec) {
                    return Ok((spec.to_string(), *t));
                }
                let p = Problem::by_name(spec)?;
                Ok((spec.to_string(), p.default_t_end()))
            })
            .collect::<Result<_, crate::Error>>()?;
        Ok(self)
    }

    /// Set the target errors (an empty list keeps the default ones).
    pub fn with_targets(mut self, targets: &[f64]) -> Self {
        if !targets.is_empty() {
            self.targets = targets.to_vec();
        }
        self
    }

    /// Check the settings.
    pub fn validate(&self) -> Result<(), StudyError> {
        if self.problems.len() > MAX_PROBLEMS {
            return Err(StudyError::BadParameter {
                name: "problems",
                value: self.problems.len() as f64,
                expected: "at most 10",
            });
        }
        if self.targets.len() > MAX_TARGETS {
            return Err(StudyError::BadParameter {
                name: "target errors",
                value: self.targets.len() as f64,
                expected: "at most 4",
            });
        }
        if let Some(&t) = self.targets.iter().find(|t| !(**t > 0.0 && **t < 1.0)) {
            return Err(StudyError::BadParameter {
                name: "target error",
                value: t,
                expected: "in (0, 1): a relative error",
            });
        }
        if self.targets.is_empty() || self.problems.is_empty() || self.schemes.is_empty() {
            return Err(StudyError::BadParameter {
                name: "problems, targets or schemes",
                value: 0.0,
                expected: "at least one of each",
            });
        }
        Ok(())
    }

    /// Run the study (problems in parallel; the result does not depend on the thread count).
    pub fn run(&self) -> Result<AdaptiveReport, crate::Error> {
        use rayon::prelude::*;
        self.validate()?;
        let cases: Vec<Box<dyn StudyCase>> = self
            .problems
            .par_iter()
            .map(|(spec, t)| case_by_spec(spec, *t))
            .collect::<Result<_, _>>()?;
        let per_problem: Vec<(Vec<ProblemResult>, u64)> = cases
            .par_iter()
            .map(|case| self.run_case(case.as_ref()))
            .collect();
        let study_v_evaluations = per_problem.iter().map(|p| p.1).sum();
        Ok(AdaptiveReport {
            fps: FPS,
            results: per_problem.into_iter().flat_map(|p| p.0).collect(),
            study_v_evaluations,
        })
    }

    /// Every target on one problem; also the v-evaluations of all its runs.
    pub fn run_case(&self, case: &dyn StudyCase) -> (Vec<ProblemResult>, u64) {
        let counting = Counting {
            case,
            total: 0.into(),
            memo: Default::default(),
        };
        let results = self
            .targets
            .iter()
            .map(|&target| {
                let search = |approach: Approach| {
                    let mut per_scheme = Vec::new();
                    let mut not_reached = Vec::new();
                    let measured = approach != Approach::Adaptive || case.adaptive_available();
                    let list = if approach == Approach::Adaptive {
                        &self.pairs
                    } else {
                        &self.schemes
                    };
                    for s in list
                        .iter()
                        .filter(|s| measured && (s.is_explicit() || !case.explicit_only()))
                    {
                        let best = match approach {
                            Approach::Constant => best_constant(&counting, s, target),
                            Approach::Stable => best_stable(&counting, s, target),
                            Approach::Adaptive => best_adaptive(&counting, s, target),
                        };
                        match best {
                            Some(r) => per_scheme.push(r),
                            None => not_reached.push(s.id().to_string()),
                        }
                    }
                    ApproachResult {
                        approach,
                        measured,
                        per_scheme,
                        not_reached,
                    }
                };
                let approaches: Vec<ApproachResult> =
                    Approach::ALL.iter().map(|&a| search(a)).collect();
                let best: Vec<(Approach, u64)> = approaches
                    .iter()
                    .filter(|a| a.measured)
                    .filter_map(|a| a.best().map(|r| (a.approach, r.v_evaluations)))
                    .collect();
                let winner = best.iter().min_by_key(|b| b.1).copied();
                let ratios = winner.map_or_else(Vec::new, |(w, cost)| {
                    best.iter()
                        .filter(|b| b.0 != w)
                        .map(|b| (b.0, b.1 as f64 / cost.max(1) as f64))
                        .collect()
                });
                ProblemResult {
                    problem: case.name().to_string(),
                    frames: case.frames(),
                    target,
                    approaches,
                    winner: winner.map(|w| w.0),
                    ratios,
                }
            })
            .collect();
        let total = counting.total.load(std::sync::atomic::Ordering::Relaxed);
        (results, total)
    }
}
