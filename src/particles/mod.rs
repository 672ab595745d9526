//! Particle systems on top of [`integrate`](crate::integrate): the lecture's campfire sparks,
//! rain, snow and fountains, composed from small effects.
//!
//! Each particle has a position and only the attributes its scene's effects declare
//! ([`Particles`], structure of arrays). Per frame the [`ParticleWorld`]:
//! 1. asks every [`Emitter`] for the births of the frame, each at its exact sub-frame time;
//! 2. advances every particle from `max(t_frame, t_birth)` to the next frame time with the scene's
//!    scheme, as one [`System`](crate::integrate::System) in a normalised time `s ∈ [0, 1]`:
//!    particle i, with start `t₀ᵢ` and duration `τᵢ`, obeys `dy/ds = τᵢ f(y, t₀ᵢ + s τᵢ)`. A
//!    Runge–Kutta step of size Δs on that system is exactly a step of size `τᵢ Δs` on particle i,
//!    so all particles, old and newborn, step together (with an explicit scheme, each chunk of
//!    particles takes the whole frame on its own copy of the stepper, in parallel: the same bits,
//!    since explicit stages are elementwise);
//! 3. resolves collisions after every substep (segment tests: no tunnelling);
//! 4. ages the particles and removes the dead (one compaction pass; ids are stable).
//!
//! The ODE state of a particle is `[x (3), v (3) for second-order motion, T for cooling]`. Which
//! of these exist is decided by the effects ([`Motion`]): a scene with only fields moves particles
//! by `dx/dt = u(x, t)`; a scene with forces integrates `dx/dt = v, dv/dt = a`.
//!
//! # References
//! * R. Bridson, CS533D lecture "Particle Systems" (particle basics, the campfire example).
//! * W. T. Reeves, "Particle systems", SIGGRAPH 1983.

mod attributes;
pub mod collide;
pub mod emit;
mod fast;
pub mod field;
pub mod force;
pub mod health;
pub mod render;
pub mod run;
pub mod scene;

pub use attributes::{Attribute, AttributeSet, Particles};
pub use collide::Collider;
pub use emit::{Death, Defaults, Emitter, SceneRng, Shape};
pub use field::{CurlNoise, Field, Plume, Vortex, Wind};
pub use force::{Cooling, Drag, Force, ForceInput, ForceInputSoa, Gravity, Spring};
pub use scene::{Scene, SceneError};

use crate::analysis::{Limit, StabilityFunction, StableDt, max_stable_dt};
use crate::error::{SchemeError, StepError};
use crate::integrate::{DtPolicy, Method, SplittingMethod, StepParams, Stepper, System};
use crate::scheme::{Scheme, SplittingScheme};
use num_complex::Complex64;
use rayon::prelude::*;
use std::fmt::Write as _;

/// Newton tolerance for implicit stages (relative residual): tight, so that implicit schemes
/// also reproduce exactly-integrable motion (a projectile) to near round-off.
const NEWTON_TOL: f64 = 1e-12;

/// The most substeps per frame any Δt policy may ask for.
pub const MAX_SUBSTEPS: u32 = 100_000;

/// How positions move: decided explicitly by the scene (bevy_hanabi's `MotionIntegration`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Motion {
    /// First order: `dx/dt = u(x, t)`, the sum of the fields; no velocity attribute.
    Advect,
    /// Second order: `dx/dt = v`, `dv/dt = Σ forces`, integrated together by the scheme.
    Dynamic,
}

/// The world's integration method: a Runge–Kutta [`Scheme`] (any motion, any Δt policy) or a
/// splitting method ([`SplittingScheme`]: symplectic Euler, velocity Verlet, Forest–Ruth,
/// Yoshida) for second-order motion ([`Motion::Dynamic`]) only.
///
/// ```
/// use stepwise::particles::WorldScheme;
/// let v: WorldScheme = "leapfrog".parse().unwrap();
/// assert_eq!((v.id(), v.is_splitting()), ("verlet", true));
/// let rk: WorldScheme = "rk4".parse().unwrap();
/// assert!(!rk.is_splitting() && !rk.has_error_estimate());
/// assert!("dormand-prince".parse::<WorldScheme>().unwrap().has_error_estimate());
/// assert!("rk5".parse::<WorldScheme>().unwrap_err().to_string().contains("verlet"));
/// ```
#[derive(Debug, Clone)]
// one per world, cloned only when a world is built: no point boxing the tableau
#[allow(clippy::large_enum_variant)]
pub enum WorldScheme {
    /// A Butcher tableau: explicit, diagonally or fully implicit, or an embedded pair.
    RungeKutta(Scheme),
    /// A drift–kick splitting of `x' = v, v' = a` (see [`SplittingMethod`]).
    Splitting(SplittingScheme),
}

impl WorldScheme {
    /// The scheme's id (`rk4`, `verlet`, …).
    pub fn id(&self) -> &str {
        match self {
            WorldScheme::RungeKutta(s) => s.id(),
            WorldScheme::Splitting(s) => s.id(),
        }
    }

    /// True for a splitting method.
    pub fn is_splitting(&self) -> bool {
        matches!(self, WorldScheme::Splitting(_))
    }

    /// True when no stage is implicit (splitting methods are explicit).
    pub fn is_explicit(&self) -> bool {
        match self {
            WorldScheme::RungeKutta(s) => s.is_explicit(),
            WorldScheme::Splitting(_) => true,
        }
    }

    /// True for an embedded pair (a tableau with `b_hat`): the schemes `dt = "adaptive"` needs.
    pub fn has_error_estimate(&self) -> bool {
        matches!(self, WorldScheme::RungeKutta(s) if s.tableau().embedded().is_some())
    }

    /// The Runge–Kutta scheme, if it is one.
    pub fn runge_kutta(&self) -> Option<&Scheme> {
        match self {
            WorldScheme::RungeKutta(s) => Some(s),
            WorldScheme::Splitting(_) => None,
        }
    }

    /// The method the one controller steps.
    pub fn method(&self) -> Box<dyn Method> {
        match self {
            WorldScheme::RungeKutta(s) => crate::integrate::method_for(s),
            WorldScheme::Splitting(s) => Box::new(SplittingMethod::new(s.clone())),
        }
    }
}

impl From<Scheme> for WorldScheme {
    fn from(s: Scheme) -> Self {
        WorldScheme::RungeKutta(s)
    }
}

impl From<SplittingScheme> for WorldScheme {
    fn from(s: SplittingScheme) -> Self {
        WorldScheme::Splitting(s)
    }
}

impl std::str::FromStr for WorldScheme {
    type Err = SchemeError;

    /// A splitting id (`verlet`, `leapfrog`, `forest-ruth`, …) or any catalogue spec
    /// ([`by_spec`](crate::scheme::by_spec)); an unknown id lists both.
    fn from_str(spec: &str) -> Result<Self, Self::Err> {
        if let Some(s) = crate::scheme::splitting_by_id(spec) {
            return Ok(WorldScheme::Splitting(s));
        }
        let m = crate::integrate::method_by_spec(spec)?;
        match m.scheme() {
            Some(s) => Ok(WorldScheme::RungeKutta(s.clone())),
            None => crate::scheme::by_spec(spec).map(WorldScheme::RungeKutta),
        }
    }
}

/// Errors while running a world.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ParticleError {
    /// The state became NaN or infinite.
    #[error(
        "state became non-finite in frame {frame} (t = {t} s, scheme {scheme}, Δt = {dt} s); the scheme is unstable at this Δt: try an implicit scheme such as backward-euler or dt = \"stable\""
    )]
    NonFinite {
        /// The frame being computed.
        frame: u64,
        /// Its start time.
        t: f64,
        /// The scheme id.
        scheme: String,
        /// The substep.
        dt: f64,
    },
    /// The shared stepper failed (Newton divergence after Δt halvings, a bad scheme).
    #[error("frame {frame} (t = {t} s), scheme {scheme}: {source}")]
    Step {
        /// The frame being computed.
        frame: u64,
        /// Its start time.
        t: f64,
        /// The scheme id.
        scheme: String,
        /// The stepper's error.
        source: StepError,
    },
    /// The Δt policy asks for more substeps per frame than [`MAX_SUBSTEPS`].
    #[error(
        "the Δt policy needs {substeps} substeps per frame, more than the limit {limit}; use a larger dt or an implicit scheme"
    )]
    TooManySubsteps {
        /// Substeps asked for.
        substeps: f64,
        /// The limit.
        limit: u32,
    },
    /// The scheme cannot run this world with this Δt policy (a splitting method without forces,
    /// `dt = "adaptive"` without an error estimate, `dt = "stable"` without a stability analysis
    /// for the splitting method and these effects).
    #[error("scheme `{scheme}`: {reason}")]
    Unsupported {
        /// The scheme id.
        scheme: String,
        /// Why, and what to do instead.
        reason: String,
    },
    /// No Δt > 0 is stable for the scheme and the effects' eigenvalues.
    #[error(
        "no Δt is stable for scheme `{scheme}` with eigenvalue {eigenvalue}; choose another scheme"
    )]
    NoneStable {
        /// The scheme id.
        scheme: String,
        /// The offending eigenvalue.
        eigenvalue: String,
    },
}

/// Counters of a run: the particle events, and the integration counters of the one
/// controller ([`integrate::Stats`](crate::integrate::Stats), the same type every stepper
/// reports).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Stats {
    /// Frames computed.
    pub frames: u64,
    /// Particle-substeps (Σ over substeps of the live count).
    pub particle_steps: u64,
    /// Particles born.
    pub born: u64,
    /// Particles removed.
    pub died: u64,
    /// Collisions resolved.
    pub collisions: u64,
    /// The controller's counters for the whole batch: `steps` are substeps (one per substep of
    /// a frame, whatever the number of parallel chunks), `v_evaluations` are evaluations of the
    /// whole batch's v, Newton iterations, rejected steps and halvings as for any stepper.
    pub integration: crate::integrate::Stats,
}

/// A particle world: rapier's `PhysicsWorld` shape, with `pub` parts and [`step_frame`](Self::step_frame).
#[derive(Debug)]
pub struct ParticleWorld {
    /// The live particles.
    pub particles: Particles,
    /// Emitters, in scene order.
    pub emitters: Vec<Emitter>,
    /// Velocity fields (summed).
    pub fields: Vec<Box<dyn Field>>,
    /// Forces (summed; present ⇒ [`Motion::Dynamic`]).
    pub forces: Vec<Box<dyn Force>>,
    /// Temperature cooling, if any.
    pub cooling: Option<Cooling>,
    /// Death rules.
    pub deaths: Vec<Death>,
    /// Colliders.
    pub colliders: Vec<Collider>,
    /// First or second order motion.
    pub motion: Motion,
    scheme: WorldScheme,
    params: StepParams,
    /// The Δt policy asked for, in seconds ([`set_dt_policy`](Self::set_dt_policy)).
    dt: DtPolicy,
    /// The policy the controller runs over each frame, in the normalised time `s ∈ [0, 1]`.
    frame_policy: DtPolicy,
    /// Equal substeps per frame, when the policy comes to that.
    substeps: Option<u32>,
    /// Values for attributes emitters do not set.
    pub defaults: Defaults,
    /// Frames per second.
    pub fps: f64,
    /// Frames computed so far; the current time is `frame / fps`.
    pub frame: u64,
    /// Counters.
    pub stats: Stats,
    stepper: Option<Stepper>,
    /// One per thread of the explicit chunked integration: a copy of the stepper and the
    /// chunk's state and scratch, kept from frame to frame (rebuilt with the stepper).
    workers: Vec<Worker>,
}

impl ParticleWorld {
    /// A builder for a world stepping `scheme` at `fps` frames per second, with no effects, the
    /// documented [`WorldBuilder`] defaults, and storage columns exactly for the attributes its
    /// parts declare.
    pub fn builder(scheme: impl Into<WorldScheme>, fps: f64) -> WorldBuilder {
        WorldBuilder {
            scheme: scheme.into(),
            fps,
            emitters: Vec::new(),
            fields: Vec::new(),
            forces: Vec::new(),
            cooling: None,
            deaths: Vec::new(),
            colliders: Vec::new(),
            defaults: Defaults {
                temperature: 300.0,
                radius: 0.01,
            },
            params: StepParams::default()
                .with_newton_tol(NEWTON_TOL)
                .with_max_steps(u64::from(MAX_SUBSTEPS)),
        }
    }

    /// The integration scheme.
    pub fn scheme(&self) -> &WorldScheme {
        &self.scheme
    }

    /// Switch the integration scheme; it takes effect from the next frame (the stepper is
    /// rebuilt, and a scheme that cannot run the world fails that frame). The Δt policy is
    /// kept as it was resolved: call [`set_dt_policy`](Self::set_dt_policy) again for a
    /// stability-based Δt of the new scheme.
    pub fn set_scheme(&mut self, scheme: impl Into<WorldScheme>) {
        self.scheme = scheme.into();
        self.stepper = None;
    }

    /// The Δt policy asked for ([`set_dt_policy`](Self::set_dt_policy); one step per frame,
    /// `FrameFraction(1)`, until then).
    pub fn dt_policy(&self) -> DtPolicy {
        self.dt
    }

    /// The most steps a frame takes under the Δt policy (`None` for an error-based Δt, which
    /// the step cap [`StepParams::max_steps`] bounds per frame instead): the substeps, or for a
    /// constant Δt not dividing the frame one more than `frame/Δt` rounded up (the lecture's
    /// half-remainder rule may split the last step).
    pub fn max_substeps_per_frame(&self) -> Option<u64> {
        match (self.substeps, self.frame_policy) {
            (Some(n), _) => Some(u64::from(n)),
            (None, DtPolicy::FrameFraction(f) | DtPolicy::Constant(f)) => {
                Some((1.0 / f).ceil() as u64 + 1)
            }
            (None, _) => None,
        }
    }

    /// Equal substeps per frame when the Δt policy comes to that (a fraction `1/n` of the frame,
    /// a Δt dividing the frame, a stability-based Δt); `None` for an error-based Δt or a Δt that
    /// does not divide the frame (the controller's landing rule then sets the last steps).
    pub fn substeps(&self) -> Option<u32> {
        self.substeps
    }

    /// The step parameters of the stepper (Newton tolerance, damping, halvings, step cap).
    pub fn params(&self) -> &StepParams {
        &self.params
    }

    /// Replace the step parameters; they take effect from the next frame.
    pub fn set_params(&mut self, params: StepParams) -> Result<(), StepError> {
        params.validate()?;
        self.params = params;
        self.stepper = None;
        Ok(())
    }

    /// The current time `frame / fps` (s).
    pub fn time(&self) -> f64 {
        self.frame as f64 / self.fps
    }

    /// The frame time `1 / fps` (s).
    pub fn frame_dt(&self) -> f64 {
        1.0 / self.fps
    }

    /// Eigenvalues of the active effects' Jacobian (for the stable Δt): drag −k/m, springs,
    /// cooling −c, and for first-order motion `±L, ±iL` with L the fields' Jacobian bound.
    pub fn eigenvalues(&self) -> Vec<Complex64> {
        let min_mass = if self.particles.column(Attribute::Mass).is_some() {
            self.emitters
                .iter()
                .map(|e| e.mass.map_or(1.0, |m| m.mean - m.spread))
                .fold(f64::INFINITY, f64::min)
                .max(1e-12)
        } else {
            1.0
        };
        let mut ev = Vec::new();
        for f in &self.forces {
            ev.extend(f.eigenvalues(min_mass));
        }
        if let Some(c) = &self.cooling {
            ev.extend(c.eigenvalues());
        }
        let l: f64 = self.fields.iter().map(|f| f.jacobian_bound()).sum();
        if self.motion == Motion::Advect && l > 0.0 {
            ev.push(Complex64::new(-l, 0.0));
            ev.push(Complex64::new(0.0, l));
        }
        ev.retain(|z| z.norm() > 0.0);
        ev
    }

    /// Set the Δt policy: the same [`DtPolicy`] every [`Stepper`] runs, over each frame:
    ///
    /// * [`FrameFraction(f)`](DtPolicy::FrameFraction) and [`Constant(Δt)`](DtPolicy::Constant)
    ///   (seconds) as for any system: Δt = frame/n takes exactly n steps on every frame, other
    ///   Δt land on the frame by the lecture's rule;
    /// * [`Stable`](DtPolicy::Stable): the scheme's stable Δt for the effects' eigenvalues
    ///   ([`eigenvalues`](Self::eigenvalues), analytic, so computed once here rather than from a
    ///   Jacobian at every step) times [`StepParams::fudge`], as equal substeps; for a splitting
    ///   method the oscillator bound on `ωΔt` ([`oscillator::stability_bound`](crate::analysis::oscillator::stability_bound)),
    ///   which applies to undamped springs and gravity only — other effects are refused. When
    ///   more than `max_substeps` substeps are needed and `fallback` is given (the scenes'
    ///   `dt = "auto"`), an explicit scheme is replaced by `fallback`; without it a note says so;
    /// * [`Adaptive`](DtPolicy::Adaptive): the error controller, for a scheme with an error
    ///   estimate (an embedded pair), over the whole batch at once (one error norm over every
    ///   particle, so the steps do not depend on how particles are split between threads).
    ///
    /// Returns notes for the user (e.g. "forward-euler needs 40 substeps …").
    pub fn set_dt_policy(
        &mut self,
        policy: DtPolicy,
        max_substeps: u32,
        fallback: Option<&Scheme>,
    ) -> Result<Vec<String>, ParticleError> {
        policy
            .validate()
            .map_err(|source| self.step_error(source))?;
        self.check_scheme(policy)?;
        let frame = self.frame_dt();
        let limit = f64::from(MAX_SUBSTEPS);
        let too_many = |substeps: f64| ParticleError::TooManySubsteps {
            substeps,
            limit: MAX_SUBSTEPS,
        };
        // n when `per_frame` is within round-off of the whole number n
        let whole = |per_frame: f64| {
            let n = per_frame.round();
            ((per_frame - n).abs() <= 1e-12 * n && n >= 1.0).then_some(n as u32)
        };
        let mut notes = Vec::new();
        let (frame_policy, substeps) = match policy {
            DtPolicy::FrameFraction(f) => {
                if 1.0 / f > limit {
                    return Err(too_many(1.0 / f));
                }
                (DtPolicy::FrameFraction(f), whole(1.0 / f))
            }
            DtPolicy::Constant(dt) => {
                if frame / dt > limit {
                    return Err(too_many(frame / dt));
                }
                (DtPolicy::Constant(dt * self.fps), whole(frame / dt))
            }
            DtPolicy::Stable => {
                let fudge = self.params.fudge;
                let n = self.stable_substeps(&self.scheme, fudge)?;
                let n = if n > max_substeps {
                    match fallback {
                        Some(fb) if self.scheme.is_explicit() => {
                            let fb = WorldScheme::from(fb.clone());
                            let m = self.stable_substeps(&fb, fudge)?.min(max_substeps);
                            notes.push(format!(
                                "{} would need {n} substeps per frame (more than {max_substeps}); using {} with {m}",
                                self.scheme.id(),
                                fb.id()
                            ));
                            self.scheme = fb;
                            self.stepper = None;
                            m
                        }
                        _ => {
                            notes.push(format!(
                                "{} needs {n} substeps per frame (more than {max_substeps}) to be stable; an implicit scheme such as {} would not",
                                self.scheme.id(),
                                fallback.map_or("backward-euler", |f| f.id())
                            ));
                            n
                        }
                    }
                } else {
                    n
                };
                if n > MAX_SUBSTEPS {
                    return Err(too_many(f64::from(n)));
                }
                (DtPolicy::FrameFraction(1.0 / f64::from(n)), Some(n))
            }
            DtPolicy::Adaptive { .. } => (policy, None),
        };
        self.dt = policy;
        self.frame_policy = frame_policy;
        self.substeps = substeps;
        Ok(notes)
    }

    /// A stepper error at the current frame.
    fn step_error(&self, source: StepError) -> ParticleError {
        ParticleError::Step {
            frame: self.frame,
            t: self.time(),
            scheme: self.scheme.id().to_string(),
            source,
        }
    }

    /// Refuse what the scheme cannot do: a splitting method without forces, an error-based Δt
    /// without an error estimate.
    fn check_scheme(&self, policy: DtPolicy) -> Result<(), ParticleError> {
        let refuse = |reason: &str| {
            Err(ParticleError::Unsupported {
                scheme: self.scheme.id().to_string(),
                reason: reason.to_string(),
            })
        };
        if self.scheme.is_splitting() && self.motion == Motion::Advect {
            return refuse(
                "a splitting method steps second-order motion (x' = v, v' = a), and this world has \
                 no forces (first-order motion dx/dt = u(x, t)); use a Runge–Kutta scheme such as rk4",
            );
        }
        if matches!(policy, DtPolicy::Adaptive { .. }) && !self.scheme.has_error_estimate() {
            return refuse(
                "dt = \"adaptive\" needs an error estimate: use an embedded pair (dormand-prince, \
                 bogacki-shampine, tsitouras5, heun-euler, tr-bdf2, or a tableau with b_hat)",
            );
        }
        Ok(())
    }

    fn stable_substeps(&self, scheme: &WorldScheme, fudge: f64) -> Result<u32, ParticleError> {
        let ev = self.eigenvalues();
        let recommended = match scheme {
            WorldScheme::RungeKutta(scheme) => {
                let r = StabilityFunction::from_tableau(scheme.tableau());
                match max_stable_dt(&r, &ev, fudge.clamp(1e-6, 1.0)) {
                    Ok(StableDt::Finite { recommended, .. }) => recommended,
                    Ok(StableDt::NoneStable { eigenvalue }) => {
                        return Err(ParticleError::NoneStable {
                            scheme: scheme.id().to_string(),
                            eigenvalue: format!("{eigenvalue}"),
                        });
                    }
                    Ok(StableDt::Unbounded) | Err(_) => return Ok(1),
                }
            }
            WorldScheme::Splitting(s) => {
                // The oscillator analysis: x'' = −ω²x is stable for ωΔt below the bound; it
                // says nothing of damping, drag or cooling (their kicks are other maps).
                if let Some(z) = ev.iter().find(|z| z.re != 0.0) {
                    return Err(ParticleError::Unsupported {
                        scheme: s.id().to_string(),
                        reason: format!(
                            "dt = \"stable\" for a splitting method uses the oscillator bound on ωΔt, \
                 which covers undamped springs and gravity only, not the eigenvalue {z} \
                 (drag, damping or cooling); give dt = \"frame\" with substeps or a Δt"
                        ),
                    });
                }
                let w = ev.iter().map(|z| z.im.abs()).fold(0.0, f64::max);
                match crate::analysis::oscillator::stability_bound(s) {
                    Limit::Finite(b) if w > 0.0 => fudge.clamp(1e-6, 1.0) * b / w,
                    _ => return Ok(1),
                }
            }
        };
        let n = (self.frame_dt() / recommended).ceil();
        Ok(if n.is_finite() {
            n.clamp(1.0, f64::from(u32::MAX)) as u32
        } else {
            1
        })
    }

    /// The ODE layout: floats per particle and offsets of velocity and temperature.
    fn layout(&self) -> Layout {
        let mut d = 3;
        let vel = (self.motion == Motion::Dynamic).then(|| {
            d += 3;
            3
        });
        let temp = self.cooling.is_some().then(|| {
            d += 1;
            d - 1
        });
        Layout {
            block: d,
            vel,
            temp,
        }
    }

    /// Advance one frame: emit, integrate, collide, age, kill.
    ///
    /// With an explicit scheme the particles are integrated a chunk at a time: each chunk's
    /// attributes are copied into a small per-thread state (positions, velocities, temperatures
    /// one after another), stepped over the whole frame through the one controller, and copied
    /// back with the ages advanced, so no whole-state copy is made and the scratch per thread
    /// is bounded. On an error the world is left mid-frame (some chunks advanced) and the error
    /// of the earliest substep (then the first chunk) is returned.
    pub fn step_frame(&mut self) -> Result<(), ParticleError> {
        let t0 = self.time();
        let t1 = (self.frame + 1) as f64 / self.fps;
        // 1. Births of this frame, every emitter, ordered by time (ties: emitter order).
        let mut births = Vec::new();
        for e in &mut self.emitters {
            let mut b = Vec::new();
            e.births(t0, t1, &mut b);
            births.extend(b);
        }
        births.sort_by(|a, b| a.time.total_cmp(&b.time));
        let n_old = self.particles.len();
        self.particles.reserve(births.len());
        let mut born = Vec::with_capacity(births.len());
        for b in &births {
            let defaults = self.defaults;
            self.particles.push(|a| b.value(a, &defaults));
            born.push(b.time.max(t0));
        }
        self.stats.born += births.len() as u64;
        let n = self.particles.len();
        let times = Times {
            t0,
            t1,
            n_old,
            born: &born,
        };

        // 2. Integrate in s ∈ [0, 1] with collisions after each substep.
        if self.stepper.is_none() {
            self.check_scheme(self.frame_policy)?;
            let stepper = Stepper::with_method(self.scheme.method(), self.params)
                .map_err(|source| self.step_error(source))?;
            self.stepper = Some(stepper);
            self.workers.clear();
        }
        let lay = self.layout();
        let run = Substeps {
            policy: self.frame_policy,
            colliders: &self.colliders,
            layout: lay,
            frame: self.frame,
            t0,
            fps: self.fps,
            scheme: self.scheme.id(),
        };
        let effects = Effects {
            fields: &self.fields,
            forces: &self.forces,
            cooling: self.cooling.as_ref(),
            layout: lay,
            scaled: self.scheme.is_splitting(),
        };
        let stepper = self.stepper.as_mut().expect("set above");
        // An error-based Δt runs over the whole batch: one error norm, one step sequence,
        // whatever the number of threads.
        let whole = stepper.is_implicit() || matches!(self.frame_policy, DtPolicy::Adaptive { .. });
        let (counts, collisions) = if whole {
            integrate_whole(stepper, &run, effects, &times, &mut self.particles)?
        } else if fast::supports(stepper) {
            fast::integrate(stepper, &run, effects, &times, &mut self.particles)?
        } else {
            integrate_chunks(
                stepper,
                &mut self.workers,
                &run,
                effects,
                &times,
                &mut self.particles,
            )?
        };
        self.stats.particle_steps += counts.steps * n as u64;
        self.stats.integration.add(&counts);
        self.stats.collisions += collisions;

        // 3. Kill.
        if !self.deaths.is_empty() {
            let mut alive = vec![true; n];
            for rule in &self.deaths {
                rule.apply(&self.particles, &mut alive);
            }
            self.stats.died += self.particles.retain(&alive) as u64;
        }
        self.particles.shrink();
        self.frame += 1;
        self.stats.frames += 1;
        Ok(())
    }

    /// The CSV header of [`dump_rows`](Self::dump_rows): `frame,time,id` then every stored
    /// attribute (vectors as `_x,_y,_z`).
    pub fn dump_header(&self) -> String {
        let mut h = String::from("frame,time,id");
        for a in self.particles.attributes().iter() {
            if a.width() == 3 {
                for c in ["x", "y", "z"] {
                    let _ = write!(h, ",{}_{c}", a.name());
                }
            } else {
                let _ = write!(h, ",{}", a.name());
            }
        }
        h.push('\n');
        h
    }

    /// One CSV row per live particle at the current frame (shortest round-trip float format, so
    /// equal states give equal bytes).
    pub fn dump_rows(&self, out: &mut String) {
        let p = &self.particles;
        let t = self.time();
        let cols: Vec<(Attribute, &[f64])> = p
            .attributes()
            .iter()
            .map(|a| (a, p.column(a).expect("stored")))
            .collect();
        for (i, id) in p.ids().iter().enumerate() {
            let _ = write!(out, "{},{t},{id}", self.frame);
            for (a, col) in &cols {
                let w = a.width();
                for v in &col[i * w..(i + 1) * w] {
                    let _ = write!(out, ",{v}");
                }
            }
            out.push('\n');
        }
    }
}

/// Builds a [`ParticleWorld`] (rapier's `IntegrationParameters` shape: every part optional,
/// documented defaults). Defaults: no emitters, fields, forces, cooling, deaths or colliders;
/// [`Defaults`] of 300 K and radius 0.01; [`StepParams::default`] with a Newton tolerance of
/// 10⁻¹² (tight, so implicit schemes reproduce exactly integrable motion, a projectile, to near
/// round-off) and a step cap of [`MAX_SUBSTEPS`] per frame (every Δt policy; an error-based Δt
/// that would need more fails with a message); one step per frame (`DtPolicy::FrameFraction(1)`) until
/// [`ParticleWorld::set_dt_policy`] is called.
#[derive(Debug)]
pub struct WorldBuilder {
    scheme: WorldScheme,
    fps: f64,
    emitters: Vec<Emitter>,
    fields: Vec<Box<dyn Field>>,
    forces: Vec<Box<dyn Force>>,
    cooling: Option<Cooling>,
    deaths: Vec<Death>,
    colliders: Vec<Collider>,
    defaults: Defaults,
    params: StepParams,
}

impl WorldBuilder {
    /// Add an emitter.
    pub fn emitter(mut self, e: Emitter) -> Self {
        self.emitters.push(e);
        self
    }
    /// Add emitters.
    pub fn emitters(mut self, e: impl IntoIterator<Item = Emitter>) -> Self {
        self.emitters.extend(e);
        self
    }
    /// Add a velocity field (fields are summed).
    pub fn field(mut self, f: Box<dyn Field>) -> Self {
        self.fields.push(f);
        self
    }
    /// Add velocity fields.
    pub fn fields(mut self, f: impl IntoIterator<Item = Box<dyn Field>>) -> Self {
        self.fields.extend(f);
        self
    }
    /// Add a force (any force makes the motion second order).
    pub fn force(mut self, f: Box<dyn Force>) -> Self {
        self.forces.push(f);
        self
    }
    /// Add forces.
    pub fn forces(mut self, f: impl IntoIterator<Item = Box<dyn Force>>) -> Self {
        self.forces.extend(f);
        self
    }
    /// Set the temperature cooling.
    pub fn cooling(mut self, c: Option<Cooling>) -> Self {
        self.cooling = c;
        self
    }
    /// Add death rules.
    pub fn deaths(mut self, d: impl IntoIterator<Item = Death>) -> Self {
        self.deaths.extend(d);
        self
    }
    /// Add colliders.
    pub fn colliders(mut self, c: impl IntoIterator<Item = Collider>) -> Self {
        self.colliders.extend(c);
        self
    }
    /// Values for attributes emitters do not set.
    pub fn defaults(mut self, d: Defaults) -> Self {
        self.defaults = d;
        self
    }
    /// The fudge factor of a stability-based Δt ([`StepParams::fudge`], validated by
    /// [`build`](Self::build)).
    pub fn fudge(mut self, fudge: f64) -> Self {
        self.params.fudge = fudge;
        self
    }
    /// The step parameters (validated by [`build`](Self::build)).
    pub fn params(mut self, p: StepParams) -> Self {
        self.params = p;
        self
    }

    /// The world; an error when the step parameters are out of range.
    pub fn build(self) -> Result<ParticleWorld, StepError> {
        self.params.validate()?;
        let WorldBuilder {
            scheme,
            fps,
            emitters,
            fields,
            forces,
            cooling,
            deaths,
            colliders,
            defaults,
            params,
        } = self;
        let motion = if forces.is_empty() {
            Motion::Advect
        } else {
            Motion::Dynamic
        };
        let mut set = AttributeSet::new().with(Attribute::Position);
        if motion == Motion::Dynamic {
            set.insert(Attribute::Velocity);
        }
        for f in &fields {
            set.extend(f.reads());
        }
        for f in &forces {
            set.extend(f.reads());
        }
        if cooling.is_some() {
            set.insert(Attribute::Temperature);
        }
        for d in &deaths {
            set.extend(d.reads());
        }
        for e in &emitters {
            for a in e.writes().iter() {
                // Emitters only fill columns someone uses; velocity without forces is unused, but
                // radius and mass are read by rendering and forces respectively.
                if a != Attribute::Velocity || motion == Motion::Dynamic {
                    set.insert(a);
                }
            }
        }
        if set.contains(Attribute::Lifetime) || set.contains(Attribute::Age) {
            set.insert(Attribute::Age);
            set.insert(Attribute::Lifetime);
        }
        Ok(ParticleWorld {
            particles: Particles::new(set),
            emitters,
            fields,
            forces,
            cooling,
            deaths,
            colliders,
            motion,
            scheme,
            params,
            dt: DtPolicy::FrameFraction(1.0),
            frame_policy: DtPolicy::FrameFraction(1.0),
            substeps: Some(1),
            defaults,
            fps,
            frame: 0,
            stats: Stats::default(),
            stepper: None,
            workers: Vec::new(),
        })
    }
}

/// Where each part of a particle's ODE state sits: `block` floats per particle, the velocity
/// (second-order motion) and the temperature (cooling) at these offsets of a particle's block.
///
/// Two layouts use these offsets. The whole state (implicit schemes) is one block per particle,
/// `[x (3), v (3), T]`. A chunk of `n` particles (explicit schemes) holds each part for every
/// particle, one part after another, the part at offset `o` starting at `o·n`: `[x₀ x₁ … xₙ₋₁,
/// v₀ … vₙ₋₁, T₀ … Tₙ₋₁]`, so that each part is the slice the effects read and write, and
/// copying a chunk in and out of the attribute columns is one block copy per part.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Layout {
    block: usize,
    vel: Option<usize>,
    temp: Option<usize>,
}

impl Layout {
    /// The parts as `(offset, width)`: position, then velocity and temperature if present.
    fn parts(self) -> impl Iterator<Item = (usize, usize)> {
        std::iter::once((0, 3))
            .chain(self.vel.map(|o| (o, 3)))
            .chain(self.temp.map(|o| (o, 1)))
    }
}

/// When each particle's integration over a frame starts and how long it lasts: the frame
/// `[t0, t1]` for the particles alive before it, `[max(t_birth, t0), t1]` for the newborns
/// (stored after them, in `born` order).
#[derive(Debug, Clone, Copy)]
struct Times<'a> {
    t0: f64,
    t1: f64,
    n_old: usize,
    born: &'a [f64],
}

impl Times<'_> {
    /// Start times `t₀ᵢ` and durations `τᵢ` of the particles `first..first + count`.
    fn fill(&self, first: usize, count: usize, start: &mut Vec<f64>, tau: &mut Vec<f64>) {
        start.clear();
        tau.clear();
        for i in first..first + count {
            let s = if i < self.n_old {
                self.t0
            } else {
                self.born[i - self.n_old]
            };
            start.push(s);
            tau.push(self.t1 - s);
        }
    }
}

/// The effects that make up `v`, shared by every chunk.
#[derive(Debug, Clone, Copy)]
struct Effects<'a> {
    fields: &'a [Box<dyn Field>],
    forces: &'a [Box<dyn Force>],
    cooling: Option<&'a Cooling>,
    layout: Layout,
    /// The velocity entries of the ODE state hold `τᵢ vᵢ` (the velocity in normalised time),
    /// so that `dx/ds` is the velocity entry itself: a splitting method's drift then costs no
    /// evaluation (velocity Verlet: one evaluation per step). A kick `w += d Δs τ² a` is then
    /// exactly the kick `v += d (τΔs) a` of the particle's own step, and a drift likewise.
    scaled: bool,
}

impl Effects<'_> {
    /// True when a rate other than the positions' reads the velocities or another entry
    /// besides the positions (drag, a damped spring, cooling): no acceleration is reused
    /// across a kick then.
    fn couples_velocity(&self) -> bool {
        self.cooling.is_some()
            || self
                .forces
                .iter()
                .any(|f| f.reads_velocity() || f.reads().contains(&Attribute::Temperature))
    }

    /// The partition of a state whose block is `block` floats with velocities at `velocity`,
    /// `width` of them.
    fn partition(
        &self,
        block: usize,
        velocity: usize,
        width: usize,
    ) -> crate::integrate::Partition {
        crate::integrate::Partition {
            block,
            position: 0,
            velocity,
            width,
            // dx/ds = τ v in normalised time, unless the state holds τ v itself
            rate_is_velocity: self.scaled,
            acceleration_reads_velocity: !self.scaled || self.couples_velocity(),
        }
    }
}

/// The substep loop of one frame, shared by the whole-state and the per-chunk integration.
struct Substeps<'a> {
    /// The Δt policy in the normalised time s ∈ [0, 1] of the frame.
    policy: DtPolicy,
    colliders: &'a [Collider],
    layout: Layout,
    frame: u64,
    t0: f64,
    fps: f64,
    scheme: &'a str,
}

impl Substeps<'_> {
    /// The substep in s the policy asks for (what a failure reports, in seconds ÷ fps).
    fn substep(&self, stepper: &Stepper) -> f64 {
        match self.policy {
            DtPolicy::FrameFraction(f) | DtPolicy::Constant(f) => f.min(1.0),
            DtPolicy::Stable | DtPolicy::Adaptive { .. } => stepper.adaptive_dt().unwrap_or(1.0),
        }
    }

    /// Integrate `x` (the state of `ode`'s particles, in the chunk layout when `chunked`, else
    /// one block per particle) over s ∈ [0, 1] with collisions after each substep, through the
    /// one controller (`m` equal substeps, each ending at exactly `k/m`); `prev` is the
    /// collisions' scratch. Returns the collision count, or the failing substep and its error.
    fn integrate<S: System>(
        &self,
        stepper: &mut Stepper,
        ode: &S,
        x: &mut [f64],
        prev: &mut Vec<f64>,
        chunked: bool,
    ) -> Result<u64, (u32, ParticleError)> {
        let n = x.len() / self.layout.block;
        if !self.colliders.is_empty() {
            prev.resize(3 * n, 0.0);
        }
        let mut hook = Collide {
            colliders: self.colliders,
            layout: self.layout,
            chunked,
            prev,
            collisions: 0,
            steps: 0,
        };
        let mut s = 0.0;
        let res = stepper.advance_to_with(ode, &mut s, x, 1.0, 1.0, self.policy, &mut hook);
        debug_assert!(
            res.is_err() || s.to_bits() == 1f64.to_bits(),
            "the frame is landed on exactly"
        );
        let k = hook.steps;
        let ds = self.substep(stepper);
        match res {
            Ok(_) => Ok(hook.collisions),
            Err(StepError::NonFiniteState { .. }) => Err((
                k,
                ParticleError::NonFinite {
                    frame: self.frame,
                    t: self.t0,
                    scheme: self.scheme.to_string(),
                    dt: ds / self.fps,
                },
            )),
            Err(source) => Err((
                k,
                ParticleError::Step {
                    frame: self.frame,
                    t: self.t0,
                    scheme: self.scheme.to_string(),
                    source,
                },
            )),
        }
    }
}

/// The collisions after every substep, as a [`StepHook`](crate::integrate::StepHook): segment
/// tests from the positions before the step to those after.
struct Collide<'a> {
    colliders: &'a [Collider],
    layout: Layout,
    chunked: bool,
    prev: &'a mut Vec<f64>,
    collisions: u64,
    steps: u32,
}

impl Collide<'_> {
    fn resolve(&mut self, p: &[f64], pos: &mut [f64], mut vel: Option<&mut [f64]>) {
        let p = [p[0], p[1], p[2]];
        for c in self.colliders {
            if c.resolve(p, pos, vel.as_deref_mut()) {
                self.collisions += 1;
            }
        }
    }
}

impl crate::integrate::StepHook for Collide<'_> {
    fn before_step(&mut self, x: &[f64]) {
        if self.colliders.is_empty() {
            return;
        }
        if self.chunked {
            let n = self.prev.len();
            self.prev.copy_from_slice(&x[..n]);
            return;
        }
        let d = self.layout.block;
        for (p, blk) in self.prev.chunks_exact_mut(3).zip(x.chunks_exact(d)) {
            p.copy_from_slice(&blk[..3]);
        }
    }

    fn after_step(&mut self, _t: f64, x: &mut [f64]) -> bool {
        self.steps += 1;
        if self.colliders.is_empty() {
            return false;
        }
        let before = self.collisions;
        let prev = std::mem::take(self.prev);
        if self.chunked {
            let (ps, rest) = x.split_at_mut(prev.len());
            let mut vs = self
                .layout
                .vel
                .map(|_| rest[..prev.len()].chunks_exact_mut(3));
            for (pos, p) in ps.chunks_exact_mut(3).zip(prev.chunks_exact(3)) {
                let vel = vs.as_mut().and_then(Iterator::next);
                self.resolve(p, pos, vel);
            }
        } else {
            for (blk, p) in x
                .chunks_exact_mut(self.layout.block)
                .zip(prev.chunks_exact(3))
            {
                let (pos, rest) = blk.split_at_mut(3);
                let vel = self.layout.vel.map(|_| &mut rest[..3]);
                self.resolve(p, pos, vel);
            }
        }
        *self.prev = prev;
        self.collisions > before
    }
}

/// Per-thread scratch of the velocity evaluation, sized once per chunk size.
#[derive(Debug, Clone, Default)]
struct Scratch {
    /// Each particle's time `t₀ᵢ + s τᵢ`.
    t: Vec<f64>,
    /// The fields' velocity, when a force needs it.
    flow: Vec<f64>,
    /// Zeros: the flow a force sees when none is needed (never written).
    zeros: Vec<f64>,
    /// The velocities `w / τ` when the state holds `w = τ v` ([`Effects::scaled`]).
    velocity: Vec<f64>,
    /// The whole-state layout's chunk of `x` and `v` in the chunk layout.
    x: Vec<f64>,
    out: Vec<f64>,
}

/// `dy/ds` for a chunk of particles in normalised time (see the module docs), the state in the
/// chunk layout: `out = τ v(x, t₀ + s τ)` part by part, effects reading and writing the parts'
/// slices directly.
#[allow(clippy::too_many_arguments)]
fn chunk_velocity(
    e: &Effects<'_>,
    start: &[f64],
    tau: &[f64],
    mass: Option<&[f64]>,
    s: f64,
    x: &[f64],
    out: &mut [f64],
    sc: &mut Scratch,
) {
    let n = start.len();
    sc.t.clear();
    sc.t.extend(start.iter().zip(tau).map(|(t0, tau)| t0 + s * tau));
    let (xp, xr) = x.split_at(3 * n);
    let (op, or) = out.split_at_mut(3 * n);
    let (xt, ot) = match e.layout.vel {
        None => {
            op.fill(0.0);
            for f in e.fields {
                f.add_velocity(&sc.t, xp, op);
            }
            scale(op, tau);
            (xr, or)
        }
        Some(_) => {
            let (xv, xt) = xr.split_at(3 * n);
            let (ov, ot) = or.split_at_mut(3 * n);
            let xv = if e.scaled {
                // the state holds w = τ v: dx/ds = w, and the forces see v = w / τ
                op.copy_from_slice(xv);
                if e.couples_velocity() {
                    sc.velocity.clear();
                    sc.velocity.extend_from_slice(xv);
                    unscale(&mut sc.velocity, tau);
                    &sc.velocity[..]
                } else {
                    xv
                }
            } else {
                for ((o, v), t) in op.chunks_exact_mut(3).zip(xv.chunks_exact(3)).zip(tau) {
                    o[0] = t * v[0];
                    o[1] = t * v[1];
                    o[2] = t * v[2];
                }
                xv
            };
            let flow: &[f64] = if !e.fields.is_empty() && e.forces.iter().any(|f| f.needs_flow()) {
                sc.flow.clear();
                sc.flow.resize(3 * n, 0.0);
                for f in e.fields {
                    f.add_velocity(&sc.t, xp, &mut sc.flow);
                }
                &sc.flow
            } else {
                if sc.zeros.len() < 3 * n {
                    sc.zeros.resize(3 * n, 0.0);
                }
                &sc.zeros[..3 * n]
            };
            ov.fill(0.0);
            let input = ForceInput {
                t: &sc.t,
                position: xp,
                velocity: xv,
                flow,
                mass,
            };
            for f in e.forces {
                f.add_acceleration(&input, ov);
            }
            scale(ov, tau);
            if e.scaled {
                // dw/ds = τ² a
                scale(ov, tau);
            }
            (xt, ot)
        }
    };
    if let Some(cool) = e.cooling {
        for ((o, &temp), t) in ot.iter_mut().zip(xt).zip(tau) {
            *o = t * cool.rate_of_change(temp);
        }
    }
}

/// `v ← v / τᵢ` for every particle's three components (0 for a particle with τᵢ = 0, which
/// does not move).
fn unscale(v: &mut [f64], tau: &[f64]) {
    for (o, t) in v.chunks_exact_mut(3).zip(tau) {
        for c in o {
            *c = if *t > 0.0 { *c / t } else { 0.0 };
        }
    }
}

/// `v ← τᵢ v` for every particle's three components.
fn scale(v: &mut [f64], tau: &[f64]) {
    for (o, t) in v.chunks_exact_mut(3).zip(tau) {
        o[0] *= t;
        o[1] *= t;
        o[2] *= t;
    }
}

/// A chunk of particles as one [`System`] in normalised time, its state in the chunk layout
/// (explicit schemes; see [`Layout`]).
struct ChunkOde<'a> {
    effects: Effects<'a>,
    start: &'a [f64],
    tau: &'a [f64],
    mass: Option<&'a [f64]>,
    scratch: std::cell::RefCell<&'a mut Scratch>,
}

impl System for ChunkOde<'_> {
    fn dim(&self) -> usize {
        self.start.len() * self.effects.layout.block
    }

    /// Second-order motion: all positions, then all velocities (one block).
    fn partition(&self) -> Option<crate::integrate::Partition> {
        let n = self.start.len();
        self.effects
            .layout
            .vel
            .map(|_| self.effects.partition(self.dim(), 3 * n, 3 * n))
    }

    fn velocity(&self, s: f64, x: &[f64], out: &mut [f64]) {
        let mut sc = self.scratch.borrow_mut();
        chunk_velocity(
            &self.effects,
            self.start,
            self.tau,
            self.mass,
            s,
            x,
            out,
            &mut sc,
        );
    }
}

/// The world's particles as one [`System`] in normalised time, one block per particle
/// (implicit schemes: Newton solves per block).
#[derive(Debug)]
pub(crate) struct ParticleOde<'a> {
    effects: Effects<'a>,
    start: &'a [f64],
    tau: &'a [f64],
    mass: Option<&'a [f64]>,
}

impl System for ParticleOde<'_> {
    fn dim(&self) -> usize {
        self.start.len() * self.effects.layout.block
    }

    /// Particles do not interact: ∂v/∂x has one block per particle, so implicit schemes solve
    /// only those blocks and finite differences need `block` evaluations, not `n`.
    fn jacobian_block_size(&self) -> Option<usize> {
        Some(self.effects.layout.block)
    }

    /// Second-order motion: `[x (3), v (3), …]` blocks.
    fn partition(&self) -> Option<crate::integrate::Partition> {
        let lay = self.effects.layout;
        lay.vel
            .map(|velocity| self.effects.partition(lay.block, velocity, 3))
    }

    fn velocity(&self, s: f64, x: &[f64], out: &mut [f64]) {
        let d = self.effects.layout.block;
        // Particles are independent: chunks run on rayon's pool, each writing only its own
        // part of `out`, so the result is the same bits whatever the number of threads.
        out.par_chunks_mut(CHUNK * d)
            .zip(x.par_chunks(CHUNK * d))
            .enumerate()
            .for_each_init(Scratch::default, |sc, (k, (o, xc))| {
                let (a, b) = (k * CHUNK, k * CHUNK + xc.len() / d);
                let lay = self.effects.layout;
                let (mut cx, mut co) = (std::mem::take(&mut sc.x), std::mem::take(&mut sc.out));
                cx.resize(xc.len(), 0.0);
                co.resize(xc.len(), 0.0);
                to_chunk_layout(lay, xc, &mut cx);
                let mass = self.mass.map(|m| &m[a..b]);
                let (start, tau) = (&self.start[a..b], &self.tau[a..b]);
                chunk_velocity(&self.effects, start, tau, mass, s, &cx, &mut co, sc);
                to_block_layout(lay, &co, o);
                (sc.x, sc.out) = (cx, co);
            });
    }
}

/// Particles per chunk (the unit of parallel work, and of the explicit integration).
const CHUNK: usize = 2048;

/// One block per particle (`blocks`) into the chunk layout (`chunk`): a pure permutation.
fn to_chunk_layout(lay: Layout, blocks: &[f64], chunk: &mut [f64]) {
    let d = lay.block;
    let n = blocks.len() / d;
    for (o, w) in lay.parts() {
        let part = &mut chunk[o * n..(o + w) * n];
        for (blk, c) in blocks.chunks_exact(d).zip(part.chunks_exact_mut(w)) {
            c.copy_from_slice(&blk[o..o + w]);
        }
    }
}

/// The inverse of [`to_chunk_layout`].
fn to_block_layout(lay: Layout, chunk: &[f64], blocks: &mut [f64]) {
    let d = lay.block;
    let n = blocks.len() / d;
    for (o, w) in lay.parts() {
        let part = &chunk[o * n..(o + w) * n];
        for (blk, c) in blocks.chunks_exact_mut(d).zip(part.chunks_exact(w)) {
            blk[o..o + w].copy_from_slice(c);
        }
    }
}

/// Copy the `W` floats per particle of `col` into offset `o` of each `d`-float block of `x`,
/// chunks of particles in parallel (a pure copy: the same bits on any number of threads).
fn gather<const W: usize>(x: &mut [f64], d: usize, o: usize, col: &[f64]) {
    x.par_chunks_mut(CHUNK * d)
        .zip(col.par_chunks(CHUNK * W))
        .for_each(|(xc, cc)| {
            for (blk, v) in xc.chunks_exact_mut(d).zip(cc.chunks_exact(W)) {
                blk[o..o + W].copy_from_slice(v);
            }
        });
}

/// The inverse of [`gather`]: offset `o` of each block of `x` back into `col`.
fn scatter<const W: usize>(x: &[f64], d: usize, o: usize, col: &mut [f64]) {
    col.par_chunks_mut(CHUNK * W)
        .zip(x.par_chunks(CHUNK * d))
        .for_each(|(cc, xc)| {
            for (v, blk) in cc.chunks_exact_mut(W).zip(xc.chunks_exact(d)) {
                v.copy_from_slice(&blk[o..o + W]);
            }
        });
}

/// The columns of a run of particles `first..first + len` that the integration reads or
/// writes (velocity and temperature only when they are part of the ODE state).
struct Columns<'a> {
    first: usize,
    len: usize,
    position: &'a mut [f64],
    velocity: Option<&'a mut [f64]>,
    temperature: Option<&'a mut [f64]>,
    age: Option<&'a mut [f64]>,
    mass: Option<&'a [f64]>,
}

impl<'a> Columns<'a> {
    fn of(p: &'a mut Particles, lay: Layout) -> Self {
        let len = p.len();
        let mut cols = p.columns_mut();
        let mut take = |a: Attribute| cols[a.index()].take();
        Columns {
            first: 0,
            len,
            position: take(Attribute::Position).expect("always stored"),
            velocity: take(Attribute::Velocity).filter(|_| lay.vel.is_some()),
            temperature: take(Attribute::Temperature).filter(|_| lay.temp.is_some()),
            age: take(Attribute::Age),
            mass: take(Attribute::Mass).map(shared),
        }
    }

    /// The first `k` particles, removed from `self`.
    fn split_off(&mut self, k: usize) -> Columns<'a> {
        fn cut<'a>(c: &mut &'a mut [f64], k: usize) -> &'a mut [f64] {
            let (a, b) = std::mem::take(c).split_at_mut(k);
            *c = b;
            a
        }
        let mass = self.mass.map(|m| m.split_at(k));
        self.mass = mass.map(|(_, b)| b);
        let head = Columns {
            first: self.first,
            len: k,
            position: cut(&mut self.position, 3 * k),
            velocity: self.velocity.as_mut().map(|c| cut(c, 3 * k)),
            temperature: self.temperature.as_mut().map(|c| cut(c, k)),
            age: self.age.as_mut().map(|c| cut(c, k)),
            mass: mass.map(|(a, _)| a),
        };
        self.first += k;
        self.len -= k;
        head
    }
}

/// A mutable column, read only.
fn shared(c: &mut [f64]) -> &[f64] {
    c
}

/// One thread's part of the chunked integration: its copy of the stepper (stage buffers for
/// one chunk), the chunk's state and times, and the velocity and collision scratch. Kept from
/// frame to frame, so a frame allocates nothing per chunk.
#[derive(Debug, Clone)]
struct Worker {
    stepper: Stepper,
    x: Vec<f64>,
    start: Vec<f64>,
    tau: Vec<f64>,
    prev: Vec<f64>,
    scratch: Scratch,
}

/// What a worker did: the counters of one chunk (every chunk takes the same steps with the
/// same evaluations of its part of v), the collisions, and the earliest failure.
#[derive(Debug, Default)]
struct ChunkRuns {
    counts: Option<crate::integrate::Stats>,
    collisions: u64,
    failure: Option<(u32, ParticleError)>,
}

impl ChunkRuns {
    /// Keep the failure of the earliest substep (ties: the one met first).
    fn fail(&mut self, k: u32, e: ParticleError) {
        if self.failure.as_ref().is_none_or(|(k0, _)| k < *k0) {
            self.failure = Some((k, e));
        }
    }
}

impl Worker {
    /// Integrate `cols` chunk by chunk: copy each chunk's parts in, take the whole frame, copy
    /// them back and advance the ages. A failed chunk is left as it was.
    fn run(
        &mut self,
        mut cols: Columns<'_>,
        run: &Substeps<'_>,
        effects: Effects<'_>,
        times: &Times<'_>,
    ) -> ChunkRuns {
        let lay = effects.layout;
        let mut out = ChunkRuns::default();
        loop {
            let m = cols.len.min(CHUNK);
            let c = cols.split_off(m);
            times.fill(c.first, m, &mut self.start, &mut self.tau);
            self.x.resize(lay.block * m, 0.0);
            self.x[..3 * m].copy_from_slice(c.position);
            if let (Some(o), Some(v)) = (lay.vel, &c.velocity) {
                let w = &mut self.x[o * m..(o + 3) * m];
                w.copy_from_slice(v);
                if effects.scaled {
                    scale(w, &self.tau);
                }
            }
            if let (Some(o), Some(temp)) = (lay.temp, &c.temperature) {
                self.x[o * m..(o + 1) * m].copy_from_slice(temp);
            }
            // a chunk is a new state for the method (no slope carried over from another)
            self.stepper.state_changed();
            let before = *self.stepper.stats();
            let ode = ChunkOde {
                effects,
                start: &self.start,
                tau: &self.tau,
                mass: c.mass,
                scratch: std::cell::RefCell::new(&mut self.scratch),
            };
            match run.integrate(&mut self.stepper, &ode, &mut self.x, &mut self.prev, true) {
                Ok(collisions) => {
                    out.counts = Some(self.stepper.stats().minus(&before));
                    out.collisions += collisions;
                    c.position.copy_from_slice(&self.x[..3 * m]);
                    if let (Some(o), Some(v)) = (lay.vel, c.velocity) {
                        let w = &self.x[o * m..(o + 3) * m];
                        if effects.scaled {
                            // v = w / τ; a particle with τ = 0 did not move and keeps its v
                            for ((v, w), t) in
                                v.chunks_exact_mut(3).zip(w.chunks_exact(3)).zip(&self.tau)
                            {
                                if *t > 0.0 {
                                    for k in 0..3 {
                                        v[k] = w[k] / t;
                                    }
                                }
                            }
                        } else {
                            v.copy_from_slice(w);
                        }
                    }
                    if let (Some(o), Some(temp)) = (lay.temp, c.temperature) {
                        temp.copy_from_slice(&self.x[o * m..(o + 1) * m]);
                    }
                    if let Some(age) = c.age {
                        for (a, t) in age.iter_mut().zip(&self.tau) {
                            *a += t;
                        }
                    }
                }
                Err((k, e)) => out.fail(k, e),
            }
            if cols.len == 0 {
                return out;
            }
        }
    }
}

/// The explicit integration: the particles split into runs of whole chunks, one run per
/// rayon thread (each with its [`Worker`]); every particle gets the same bits on any number
/// of threads, since explicit stages are elementwise and particles independent.
fn integrate_chunks(
    template: &Stepper,
    workers: &mut Vec<Worker>,
    run: &Substeps<'_>,
    effects: Effects<'_>,
    times: &Times<'_>,
    particles: &mut Particles,
) -> Result<(crate::integrate::Stats, u64), ParticleError> {
    let n = particles.len();
    let chunks = n.div_ceil(CHUNK);
    let runs = rayon::current_num_threads().clamp(1, chunks.max(1));
    if workers.len() < runs {
        workers.resize_with(runs, || Worker {
            stepper: template.clone(),
            x: Vec::new(),
            start: Vec::new(),
            tau: Vec::new(),
            prev: Vec::new(),
            scratch: Scratch::default(),
        });
    }
    let mut rest = Columns::of(particles, effects.layout);
    let parts: Vec<Columns<'_>> = (0..runs)
        .map(|r| {
            let end = ((r + 1) * chunks / runs * CHUNK).min(n);
            rest.split_off(end - rest.first)
        })
        .collect();
    let results: Vec<ChunkRuns> = parts
        .into_par_iter()
        .zip(workers[..runs].par_iter_mut())
        .map(|(cols, w)| w.run(cols, run, effects, times))
        .collect();
    let mut all = ChunkRuns::default();
    for r in results {
        all.counts = all.counts.or(r.counts);
        all.collisions += r.collisions;
        if let Some((k, e)) = r.failure {
            all.fail(k, e);
        }
    }
    match all.failure {
        Some((_, e)) => Err(e),
        None => Ok((all.counts.unwrap_or_default(), all.collisions)),
    }
}

/// The implicit integration: the whole state at once, one block per particle (a failed Newton
/// solve halves Δt for every particle).
fn integrate_whole(
    stepper: &mut Stepper,
    run: &Substeps<'_>,
    effects: Effects<'_>,
    times: &Times<'_>,
    particles: &mut Particles,
) -> Result<(crate::integrate::Stats, u64), ParticleError> {
    let lay = effects.layout;
    debug_assert!(!effects.scaled, "splitting methods are explicit: chunked");
    let (n, d) = (particles.len(), lay.block);
    let (mut start, mut tau) = (Vec::new(), Vec::new());
    times.fill(0, n, &mut start, &mut tau);
    let mut x = vec![0.0; n * d];
    // a new state for the method (births, deaths, another frame's normalised time)
    stepper.state_changed();
    let before = *stepper.stats();
    let collisions = {
        let mut cols = Columns::of(particles, lay);
        gather::<3>(&mut x, d, 0, cols.position);
        if let (Some(o), Some(v)) = (lay.vel, &cols.velocity) {
            gather::<3>(&mut x, d, o, v);
        }
        if let (Some(o), Some(temp)) = (lay.temp, &cols.temperature) {
            gather::<1>(&mut x, d, o, temp);
        }
        let ode = ParticleOde {
            effects,
            start: &start,
            tau: &tau,
            mass: cols.mass,
        };
        let collisions = run
            .integrate(stepper, &ode, &mut x, &mut Vec::new(), false)
            .map_err(|(_, e)| e)?;
        scatter::<3>(&x, d, 0, cols.position);
        if let (Some(o), Some(v)) = (lay.vel, cols.velocity.as_deref_mut()) {
            scatter::<3>(&x, d, o, v);
        }
        if let (Some(o), Some(temp)) = (lay.temp, cols.temperature.as_deref_mut()) {
            scatter::<1>(&x, d, o, temp);
        }
        if let Some(age) = cols.age.as_deref_mut() {
            for (a, t) in age.iter_mut().zip(&tau) {
                *a += t;
            }
        }
        collisions
    };
    Ok((stepper.stats().minus(&before), collisions))
}

/// The result of [`simulate`]: one snapshot per frame and, if asked, the CSV dump.
#[derive(Debug, Clone)]
pub struct Simulation {
    /// The particles after each frame (frame k at time k/fps, k = 1..=frames).
    pub frames: Vec<Particles>,
    /// The CSV dump (header + one row per live particle per frame), when requested.
    pub dump: Option<String>,
    /// Particles removed because their state was not finite ([`health::remove_non_finite`]).
    pub removed_non_finite: u64,
}

/// Run `frames` frames of `world`, keeping snapshots (and the dump when `dump`); nothing is
/// written anywhere, so a failure leaves no partial output.
pub fn simulate(
    world: &mut ParticleWorld,
    frames: u32,
    dump: bool,
) -> Result<Simulation, ParticleError> {
    simulate_with_progress(world, frames, dump, |_| {})
}

/// [`simulate`], calling `progress(k)` after frame k (1-based), e.g. to drive a progress bar.
pub fn simulate_with_progress(
    world: &mut ParticleWorld,
    frames: u32,
    dump: bool,
    mut progress: impl FnMut(u32),
) -> Result<Simulation, ParticleError> {
    let mut out = Vec::with_capacity(frames as usize);
    let mut csv = dump.then(|| world.dump_header());
    let mut removed = health::remove_non_finite(&mut world.particles) as u64;
    for k in 0..frames {
        world.step_frame()?;
        removed += health::remove_non_finite(&mut world.particles) as u64;
        if let Some(csv) = csv.as_mut() {
            world.dump_rows(csv);
        }
        out.push(world.snapshot());
        progress(k + 1);
    }
    Ok(Simulation {
        frames: out,
        dump: csv,
        removed_non_finite: removed,
    })
}
