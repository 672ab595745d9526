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
pub mod field;
pub mod force;
pub mod health;
pub mod render;
pub mod scene;

pub use attributes::{Attribute, AttributeSet, Particles};
pub use collide::Collider;
pub use emit::{Death, Defaults, Emitter, SceneRng, Shape};
pub use field::{CurlNoise, Field, Plume, Vortex, Wind};
pub use force::{Cooling, Drag, Force, ForceInput, Gravity, Spring};
pub use scene::{Scene, SceneError};

use crate::analysis::{StabilityFunction, StableDt, max_stable_dt};
use crate::error::StepError;
use crate::integrate::{StepParams, Stepper, System};
use crate::scheme::Scheme;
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

/// How many substeps a frame takes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DtPolicy {
    /// A fixed number of equal substeps per frame (1: Δt = the frame time).
    Substeps(u32),
    /// The largest substep (s); the frame is split into equal substeps no longer than it.
    Max(f64),
    /// The stability bound of the scheme for the active effects' eigenvalues, times `fudge`.
    Stable {
        /// Fudge factor in (0, 1].
        fudge: f64,
    },
    /// As `Stable`, but when the explicit scheme would need more than `max_substeps`, switch to
    /// the implicit `fallback` scheme (Backward Euler by default).
    Auto {
        /// Fudge factor in (0, 1].
        fudge: f64,
    },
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
    scheme: Scheme,
    params: StepParams,
    /// Substeps per frame, resolved from the Δt policy by [`resolve_substeps`](Self::resolve_substeps).
    pub substeps: u32,
    /// Values for attributes emitters do not set.
    pub defaults: Defaults,
    /// Frames per second.
    pub fps: f64,
    /// Frames computed so far; the current time is `frame / fps`.
    pub frame: u64,
    /// Counters.
    pub stats: Stats,
    stepper: Option<Stepper>,
}

impl ParticleWorld {
    /// A builder for a world stepping `scheme` at `fps` frames per second, with no effects, the
    /// documented [`WorldBuilder`] defaults, and storage columns exactly for the attributes its
    /// parts declare.
    pub fn builder(scheme: Scheme, fps: f64) -> WorldBuilder {
        WorldBuilder {
            scheme,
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
            params: StepParams::default().with_newton_tol(NEWTON_TOL),
        }
    }

    /// The integration scheme.
    pub fn scheme(&self) -> &Scheme {
        &self.scheme
    }

    /// Switch the integration scheme; it takes effect from the next frame (the stepper is
    /// rebuilt).
    pub fn set_scheme(&mut self, scheme: Scheme) {
        self.scheme = scheme;
        self.stepper = None;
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

    /// Resolve `policy` into [`substeps`](Self::substeps) (and, for `Auto`, possibly switch to
    /// `fallback`). Returns notes for the user (e.g. "forward-euler needs 40 substeps …").
    pub fn resolve_substeps(
        &mut self,
        policy: DtPolicy,
        max_substeps: u32,
        fallback: &Scheme,
    ) -> Result<Vec<String>, ParticleError> {
        let frame = self.frame_dt();
        let mut notes = Vec::new();
        let policy = match policy {
            DtPolicy::Max(dt) if frame / dt > f64::from(MAX_SUBSTEPS) => {
                return Err(ParticleError::TooManySubsteps {
                    substeps: frame / dt,
                    limit: MAX_SUBSTEPS,
                });
            }
            p => p,
        };
        self.substeps = match policy {
            DtPolicy::Substeps(n) => n.clamp(1, MAX_SUBSTEPS),
            DtPolicy::Max(dt) => (frame / dt).ceil().max(1.0) as u32,
            DtPolicy::Stable { fudge } | DtPolicy::Auto { fudge } => {
                let n = self.stable_substeps(&self.scheme, fudge)?;
                if n > max_substeps {
                    if matches!(policy, DtPolicy::Auto { .. }) && self.scheme.is_explicit() {
                        let m = self.stable_substeps(fallback, fudge)?.min(max_substeps);
                        notes.push(format!(
                            "{} would need {n} substeps per frame (more than {max_substeps}); using {} with {m}",
                            self.scheme.id(),
                            fallback.id()
                        ));
                        self.scheme = fallback.clone();
                        self.stepper = None;
                        m
                    } else {
                        notes.push(format!(
                            "{} needs {n} substeps per frame (more than {max_substeps}) to be stable; an implicit scheme such as {} would not",
                            self.scheme.id(),
                            fallback.id()
                        ));
                        n
                    }
                } else {
                    n
                }
            }
        };
        if self.substeps > MAX_SUBSTEPS {
            return Err(ParticleError::TooManySubsteps {
                substeps: f64::from(self.substeps),
                limit: MAX_SUBSTEPS,
            });
        }
        Ok(notes)
    }

    fn stable_substeps(&self, scheme: &Scheme, fudge: f64) -> Result<u32, ParticleError> {
        let r = StabilityFunction::from_tableau(scheme.tableau());
        let ev = self.eigenvalues();
        match max_stable_dt(&r, &ev, fudge.clamp(1e-6, 1.0)) {
            Ok(StableDt::Unbounded) => Ok(1),
            Ok(StableDt::Finite { recommended, .. }) => {
                let n = (self.frame_dt() / recommended).ceil();
                Ok(if n.is_finite() {
                    n.clamp(1.0, f64::from(u32::MAX)) as u32
                } else {
                    1
                })
            }
            Ok(StableDt::NoneStable { eigenvalue }) => Err(ParticleError::NoneStable {
                scheme: scheme.id().to_string(),
                eigenvalue: format!("{eigenvalue}"),
            }),
            Err(_) => Ok(1),
        }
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
        let mut start = vec![t0; n_old];
        self.particles.reserve(births.len());
        for b in &births {
            let defaults = self.defaults;
            self.particles.push(|a| b.value(a, &defaults));
            start.push(b.time.max(t0));
        }
        self.stats.born += births.len() as u64;
        let n = self.particles.len();
        let tau: Vec<f64> = start.iter().map(|&s| t1 - s).collect();

        // 2. Gather the ODE state.
        let lay = self.layout();
        let d = lay.block;
        let mut x = vec![0.0; n * d];
        {
            let pos = self
                .particles
                .column(Attribute::Position)
                .expect("always stored");
            gather::<3>(&mut x, d, 0, pos);
            if let Some(o) = lay.vel {
                let vel = self.particles.column(Attribute::Velocity).expect("dynamic");
                gather::<3>(&mut x, d, o, vel);
            }
            if let Some(o) = lay.temp {
                let temp = self
                    .particles
                    .column(Attribute::Temperature)
                    .expect("cooling");
                gather::<1>(&mut x, d, o, temp);
            }
        }

        // 3. Integrate in s ∈ [0, 1] with collisions after each substep.
        if self.stepper.is_none() {
            let params = self.params;
            self.stepper =
                Some(
                    Stepper::new(&self.scheme, params).map_err(|source| ParticleError::Step {
                        frame: self.frame,
                        t: t0,
                        scheme: self.scheme.id().to_string(),
                        source,
                    })?,
                );
        }
        let m = self.substeps.max(1);
        let mass = self.particles.column(Attribute::Mass);
        let stepper = self.stepper.as_mut().expect("set above");
        let run = Substeps {
            substeps: m,
            colliders: &self.colliders,
            layout: lay,
            frame: self.frame,
            t0,
            fps: self.fps,
            scheme: self.scheme.id(),
        };
        let ode = |first: usize, count: usize| ParticleOde {
            fields: &self.fields,
            forces: &self.forces,
            cooling: self.cooling.as_ref(),
            layout: lay,
            start: &start[first..first + count],
            tau: &tau[first..first + count],
            mass: mass.map(|m| &m[first..first + count]),
        };
        let (counts, collisions) = if stepper.is_implicit() || n <= CHUNK {
            let before = *stepper.stats();
            let collisions = run
                .integrate(stepper, &ode(0, n), &mut x)
                .map_err(|(_, e)| e)?;
            (stepper.stats().minus(&before), collisions)
        } else {
            // Explicit stages are elementwise and particles independent, so each chunk of
            // particles can take the whole frame on its own stepper while its state stays in
            // cache: the same bits as stepping all at once, in one pass over memory instead
            // of one per stage. (Implicit steps stay global: a failed Newton solve halves Δt
            // for everyone.)
            let template = stepper.clone();
            let results: Vec<_> = x
                .par_chunks_mut(CHUNK * d)
                .enumerate()
                .map_init(
                    || template.clone(),
                    |st, (c, xc)| {
                        let before = *st.stats();
                        let r = run.integrate(st, &ode(c * CHUNK, xc.len() / d), xc);
                        r.map(|col| (st.stats().minus(&before), col))
                    },
                )
                .collect();
            // The error of the earliest substep (then the first chunk), as the global loop
            // would have met it. Every chunk takes the same steps with the same evaluations of
            // its part of v: the batch's counts are one chunk's.
            let mut evaluations = crate::integrate::Stats::default();
            let mut collisions = 0;
            let mut first_err: Option<(u32, ParticleError)> = None;
            for r in results {
                match r {
                    Ok((e, col)) => {
                        evaluations = e;
                        collisions += col;
                    }
                    Err((k, e)) => {
                        if first_err.as_ref().is_none_or(|(k0, _)| k < *k0) {
                            first_err = Some((k, e));
                        }
                    }
                }
            }
            if let Some((_, e)) = first_err {
                return Err(e);
            }
            (evaluations, collisions)
        };
        let _ = m;
        self.stats.particle_steps += counts.steps * n as u64;
        self.stats.integration.add(&counts);
        self.stats.collisions += collisions;

        // 4. Scatter back, age, kill.
        {
            let pos = self
                .particles
                .column_mut(Attribute::Position)
                .expect("always stored");
            scatter::<3>(&x, d, 0, pos);
        }
        if let Some(o) = lay.vel {
            let vel = self
                .particles
                .column_mut(Attribute::Velocity)
                .expect("dynamic");
            scatter::<3>(&x, d, o, vel);
        }
        if let Some(o) = lay.temp {
            let temp = self
                .particles
                .column_mut(Attribute::Temperature)
                .expect("cooling");
            scatter::<1>(&x, d, o, temp);
        }
        if let Some(age) = self.particles.column_mut(Attribute::Age) {
            for (a, t) in age.iter_mut().zip(&tau) {
                *a += t;
            }
        }
        let mut alive = vec![true; n];
        for rule in &self.deaths {
            rule.apply(&self.particles, &mut alive);
        }
        self.stats.died += self.particles.retain(&alive) as u64;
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
/// round-off); one substep per frame until [`ParticleWorld::resolve_substeps`] is called.
#[derive(Debug)]
pub struct WorldBuilder {
    scheme: Scheme,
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
            substeps: 1,
            defaults,
            fps,
            frame: 0,
            stats: Stats::default(),
            stepper: None,
        })
    }
}

/// Where each part of a particle's ODE state sits in its block.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Layout {
    block: usize,
    vel: Option<usize>,
    temp: Option<usize>,
}

/// The substep loop of one frame, shared by the global and the per-chunk integration.
struct Substeps<'a> {
    substeps: u32,
    colliders: &'a [Collider],
    layout: Layout,
    frame: u64,
    t0: f64,
    fps: f64,
    scheme: &'a str,
}

impl Substeps<'_> {
    /// Integrate `x` (the blocks of `ode`'s particles) over s ∈ [0, 1] with collisions after
    /// each substep, through the one controller (`m` equal substeps, each ending at exactly
    /// `k/m`); returns the collision count, or the failing substep and its error.
    fn integrate(
        &self,
        stepper: &mut Stepper,
        ode: &ParticleOde<'_>,
        x: &mut [f64],
    ) -> Result<u64, (u32, ParticleError)> {
        let d = self.layout.block;
        let n = x.len() / d;
        let m = self.substeps;
        let mut hook = Collide {
            colliders: self.colliders,
            layout: self.layout,
            prev: if self.colliders.is_empty() {
                Vec::new()
            } else {
                vec![0.0; 3 * n]
            },
            collisions: 0,
            steps: 0,
        };
        let mut s = 0.0;
        let policy = crate::integrate::DtPolicy::FrameFraction(1.0 / f64::from(m));
        let res = stepper.advance_to_with(ode, &mut s, x, 1.0, 1.0, policy, &mut hook);
        let k = hook.steps;
        let ds = 1.0 / f64::from(m);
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
    prev: Vec<f64>,
    collisions: u64,
    steps: u32,
}

impl crate::integrate::StepHook for Collide<'_> {
    fn before_step(&mut self, x: &[f64]) {
        if self.colliders.is_empty() {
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
        let d = self.layout.block;
        let before = self.collisions;
        for (blk, p) in x.chunks_exact_mut(d).zip(self.prev.chunks_exact(3)) {
            let p = [p[0], p[1], p[2]];
            let (pos, rest) = blk.split_at_mut(3);
            let mut vel = self.layout.vel.map(|_| &mut rest[..3]);
            for c in self.colliders {
                if c.resolve(p, pos, vel.as_deref_mut()) {
                    self.collisions += 1;
                }
            }
        }
        self.collisions > before
    }
}

#[derive(Debug, Default)]
struct Scratch {
    t: Vec<f64>,
    pos: Vec<f64>,
    vel: Vec<f64>,
    flow: Vec<f64>,
    acc: Vec<f64>,
}

/// The world's particles as one [`System`] in normalised time (see the module docs).
#[derive(Debug)]
pub(crate) struct ParticleOde<'a> {
    fields: &'a [Box<dyn Field>],
    forces: &'a [Box<dyn Force>],
    cooling: Option<&'a Cooling>,
    layout: Layout,
    start: &'a [f64],
    tau: &'a [f64],
    mass: Option<&'a [f64]>,
}

impl System for ParticleOde<'_> {
    fn dim(&self) -> usize {
        self.start.len() * self.layout.block
    }

    /// Particles do not interact: ∂v/∂x has one block per particle, so implicit schemes solve
    /// only those blocks and finite differences need `block` evaluations, not `n`.
    fn jacobian_block_size(&self) -> Option<usize> {
        Some(self.layout.block)
    }

    /// Second-order motion: `[x (3), v (3), …]` blocks.
    fn partition(&self) -> Option<crate::integrate::Partition> {
        self.layout.vel.map(|velocity| crate::integrate::Partition {
            block: self.layout.block,
            position: 0,
            velocity,
            width: 3,
            // dx/ds = τ v in normalised time; drag reads v, buoyancy the temperature
            rate_is_velocity: false,
            acceleration_reads_velocity: true,
        })
    }

    fn velocity(&self, s: f64, x: &[f64], out: &mut [f64]) {
        let d = self.layout.block;
        let n = self.start.len();
        if n <= CHUNK {
            self.velocity_chunk(s, 0, x, out, &mut Scratch::default());
            return;
        }
        // Particles are independent: chunks run on rayon's pool, each writing only its own
        // part of `out`, so the result is the same bits whatever the number of threads.
        out.par_chunks_mut(CHUNK * d)
            .zip(x.par_chunks(CHUNK * d))
            .enumerate()
            .for_each_init(Scratch::default, |sc, (k, (o, xc))| {
                self.velocity_chunk(s, k * CHUNK, xc, o, sc);
            });
    }
}

/// Particles per parallel work item.
const CHUNK: usize = 2048;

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

impl ParticleOde<'_> {
    /// `v` for the particles `first..first + x.len() / block`.
    fn velocity_chunk(&self, s: f64, first: usize, x: &[f64], out: &mut [f64], sc: &mut Scratch) {
        let d = self.layout.block;
        let n = x.len() / d;
        let start = &self.start[first..first + n];
        let tau = &self.tau[first..first + n];
        sc.t.clear();
        sc.t.extend(start.iter().zip(tau).map(|(t0, tau)| t0 + s * tau));
        if d == 3 && self.layout.vel.is_none() {
            // First-order motion alone: the state is the positions, so the fields read `x` and
            // add straight into `out` (no copies); `out = τ Σ u` as below, the same bits.
            out.fill(0.0);
            for f in self.fields {
                f.add_velocity(&sc.t, x, out);
            }
            for (o, t) in out.chunks_exact_mut(3).zip(tau) {
                for v in o {
                    *v *= t;
                }
            }
            return;
        }
        sc.pos.resize(3 * n, 0.0);
        for i in 0..n {
            sc.pos[3 * i..3 * i + 3].copy_from_slice(&x[i * d..i * d + 3]);
        }
        let need_flow = !self.fields.is_empty()
            && (self.layout.vel.is_none() || self.forces.iter().any(|f| f.needs_flow()));
        sc.flow.clear();
        sc.flow.resize(3 * n, 0.0);
        if need_flow {
            for f in self.fields {
                f.add_velocity(&sc.t, &sc.pos, &mut sc.flow);
            }
        }
        match self.layout.vel {
            None => {
                for i in 0..n {
                    for c in 0..3 {
                        out[i * d + c] = tau[i] * sc.flow[3 * i + c];
                    }
                }
            }
            Some(o) => {
                sc.vel.resize(3 * n, 0.0);
                for i in 0..n {
                    sc.vel[3 * i..3 * i + 3].copy_from_slice(&x[i * d + o..i * d + o + 3]);
                }
                sc.acc.clear();
                sc.acc.resize(3 * n, 0.0);
                let input = ForceInput {
                    t: &sc.t,
                    position: &sc.pos,
                    velocity: &sc.vel,
                    flow: &sc.flow,
                    mass: self.mass.map(|m| &m[first..first + n]),
                };
                for f in self.forces {
                    f.add_acceleration(&input, &mut sc.acc);
                }
                for i in 0..n {
                    for c in 0..3 {
                        out[i * d + c] = tau[i] * sc.vel[3 * i + c];
                        out[i * d + o + c] = tau[i] * sc.acc[3 * i + c];
                    }
                }
            }
        }
        if let (Some(o), Some(cool)) = (self.layout.temp, self.cooling) {
            for i in 0..n {
                out[i * d + o] = tau[i] * cool.rate_of_change(x[i * d + o]);
            }
        }
    }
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
