//! One run of a scene file, as the `particles` command does it: load the scene and apply the
//! overrides, check the budget and the outputs before the run, build and step the world, then
//! render the frames and the dump into an [`Output`] that the caller commits (all files or none).
//! Nothing here prints: notes, warnings and the summary line are returned as strings.
//!
//! ```
//! use stepwise::particles::run::{SceneRequest, SceneRun};
//! let request = SceneRequest {
//!     frames: Some(3),
//!     ..SceneRequest::new(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/campfire.toml"))
//! };
//! let prepared = SceneRun::prepare(&request).unwrap();
//! // no --out: nothing to draw, and the notes say so
//! assert!(prepared.notes[0].starts_with("no --out given"));
//! let done = prepared.run(|_| {}).unwrap();
//! assert!(done.output.is_empty());
//! assert_eq!(done.simulation.frames.len(), 3);
//! assert!(done.summary.starts_with("campfire: 3 frames at 24 fps"));
//! ```

use super::render;
use super::scene::{MethodSpec, check_stem};
use super::{ParticleWorld, Scene, SceneError, Simulation, WorldScheme, simulate_with_progress};
use crate::error::SchemeError;
use crate::integrate::DtPolicy;
use crate::io::{IoError, Output};
use std::path::{Path, PathBuf};

/// The most substeps (frames × substeps per frame) one run may take.
pub const MAX_SUBSTEPS_PER_RUN: u64 = 10_000_000;

/// How the frames are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FrameFormat {
    /// One SVG per frame, `NAME_0001.svg`, … (deterministic text).
    #[default]
    Svg,
    /// One PNG per frame, `NAME_0001.png`, ….
    Png,
    /// One animated GIF of all frames, `NAME.gif`.
    Gif,
}

/// What to run: a scene file and the command's overrides (a plain struct; [`SceneRequest::new`]
/// has no overrides and no outputs).
#[derive(Debug, Clone)]
pub struct SceneRequest {
    /// The scene file.
    pub scene: PathBuf,
    /// Frames to run (the scene's `frames` when `None`).
    pub frames: Option<u32>,
    /// Frames per second (the scene's `fps` when `None`).
    pub fps: Option<f64>,
    /// The Δt policy (the scene's `dt` when `None`).
    pub dt: Option<super::scene::DtSpec>,
    /// The random seed (the scene's `seed` when `None`).
    pub seed: Option<u64>,
    /// The integration method (the scene's `scheme` when `None`).
    pub scheme: Option<WorldScheme>,
    /// A Butcher tableau file replacing the scene's scheme.
    pub tableau: Option<PathBuf>,
    /// The folder the frames are written into (none drawn when `None`).
    pub out: Option<PathBuf>,
    /// How the frames are written.
    pub format: FrameFormat,
    /// The CSV dump's file (no dump when `None`).
    pub dump: Option<PathBuf>,
}

impl SceneRequest {
    /// The scene file as it is: no overrides, no frames drawn, no dump.
    pub fn new(scene: impl Into<PathBuf>) -> Self {
        Self {
            scene: scene.into(),
            frames: None,
            fps: None,
            dt: None,
            seed: None,
            scheme: None,
            tableau: None,
            out: None,
            format: FrameFormat::Svg,
            dump: None,
        }
    }
}

/// Why a scene run stopped. All but [`Failed`](Self::Failed) are the caller's input
/// ([`is_bad_input`](Self::is_bad_input)).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SceneRunError {
    /// The scene file cannot be read or used, or its world cannot be set up.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The tableau file is unusable.
    #[error(transparent)]
    Scheme(#[from] SchemeError),
    /// An output path is unusable, or writing failed.
    #[error(transparent)]
    Io(#[from] IoError),
    /// The scene asks for more than a run may do (name, budget, substeps), naming the file.
    #[error("{path}: {message}")]
    InScene {
        /// The scene file as given.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// A frame could not be drawn.
    #[error("{path}: {message}")]
    Render {
        /// The file being drawn.
        path: String,
        /// What went wrong.
        message: String,
    },
    /// The run started and failed (a world error while stepping).
    #[error(transparent)]
    Failed(SceneError),
}

impl SceneRunError {
    /// Whether the input is at fault (the CLI's exit 2) rather than the run (exit 1).
    pub fn is_bad_input(&self) -> bool {
        !matches!(self, Self::Failed(_))
    }
}

/// A scene loaded, checked and built, ready to [`run`](Self::run).
#[derive(Debug)]
pub struct SceneRun {
    /// The scene, with the overrides applied.
    pub scene: Scene,
    /// The world built from it.
    pub world: ParticleWorld,
    /// The output name (the scene's `name`, or the file's stem): `NAME_0001.svg`, `NAME.gif`.
    pub name: String,
    /// Frames to run.
    pub frames: u32,
    /// Notes for the user: no frames drawn without an output folder, the Δt policy's decisions.
    pub notes: Vec<String>,
    shown: String,
    out: Option<PathBuf>,
    format: FrameFormat,
    dump: Option<PathBuf>,
}

/// A finished run: the world after the last frame, the frames, and what to write and say.
#[derive(Debug)]
pub struct SceneOutput {
    /// The world after the last frame.
    pub world: ParticleWorld,
    /// The frames and the dump.
    pub simulation: Simulation,
    /// The frame files and the dump, staged: [`Output::commit`] moves them into place together.
    pub output: Output,
    /// Warnings from the run's health check (diverging, stiff, removed particles).
    pub warnings: Vec<String>,
    /// One line: frames, fps, scheme, Δt, births, deaths, live particles, v-evaluations,
    /// collisions.
    pub summary: String,
}

impl SceneRun {
    /// Load the scene, apply the overrides, and check before anything is stepped: the output
    /// name, the work and memory budget, the output folder and the dump's path, the world, and
    /// the substeps of the whole run (at most [`MAX_SUBSTEPS_PER_RUN`]; an error-based Δt gets
    /// a step cap per frame that keeps it within that).
    pub fn prepare(request: &SceneRequest) -> Result<Self, SceneRunError> {
        let path = &request.scene;
        let mut scene = Scene::load(path)?;
        let shown = path.display().to_string();
        let in_scene = |message: String| SceneRunError::InScene {
            path: shown.clone(),
            message,
        };
        if let Some(fps) = request.fps {
            scene.scene.fps.0 = fps;
        }
        if let Some(dt) = request.dt {
            scene.scene.dt = dt;
        }
        if let Some(t) = &request.tableau {
            scene.scene.scheme = MethodSpec(crate::scheme::from_toml_file(t)?.into());
        }
        let name = match &scene.scene.name {
            Some(n) => n.0.clone(),
            None => path
                .file_stem()
                .map_or_else(|| "scene".into(), |s| s.to_string_lossy().into_owned()),
        };
        check_stem(&name).map_err(|m| in_scene(format!("output {m}; set `name` in [scene]")))?;
        let frames = request.frames.unwrap_or(scene.scene.frames);
        scene
            .budget(frames)
            .and_then(|b| b.check_outputs(request.out.is_some(), request.dump.is_some()))
            .map_err(in_scene)?;
        let mut notes = Vec::new();
        // Refuse unusable output paths before the run, not after it.
        if let Some(out) = &request.out {
            Output::new().path_for(&out.join(format!("{name}.probe")))?;
        } else {
            notes.push(
                "no --out given, so no frames are written; add --out DIR (and --format svg|png|gif) to write them"
                    .to_string(),
            );
        }
        if let Some(dump) = &request.dump {
            crate::io::check_writable(dump)?;
        }
        let (mut world, built) =
            scene
                .build(request.seed, request.scheme.clone())
                .map_err(|source| SceneError::World {
                    path: shown.clone(),
                    source: Box::new(source),
                })?;
        notes.extend(built);
        // an error-based Δt: the step cap per frame keeps the run within the same limit
        if world.max_substeps_per_frame().is_none() {
            let cap = (MAX_SUBSTEPS_PER_RUN / u64::from(frames)).min(world.params().max_steps);
            let params = world.params().with_max_steps(cap.max(1));
            world
                .set_params(params)
                .map_err(|e| in_scene(e.to_string()))?;
        }
        if let Some(per_frame) = world.max_substeps_per_frame() {
            let steps = u64::from(frames).saturating_mul(per_frame);
            if steps > MAX_SUBSTEPS_PER_RUN {
                return Err(in_scene(format!(
                    "{frames} frames × {per_frame} substeps = {steps} substeps; at most {MAX_SUBSTEPS_PER_RUN} per run are allowed"
                )));
            }
        }
        Ok(Self {
            scene,
            world,
            name,
            frames,
            notes,
            shown,
            out: request.out.clone(),
            format: request.format,
            dump: request.dump.clone(),
        })
    }

    /// Step every frame (calling `progress(k)` after frame k), check the run's health, and
    /// render the frames and the dump into a staged [`Output`]. Nothing is written here.
    pub fn run(self, progress: impl FnMut(u32)) -> Result<SceneOutput, SceneRunError> {
        let Self {
            scene,
            mut world,
            name,
            frames,
            shown,
            out,
            format,
            dump,
            ..
        } = self;
        let sim = simulate_with_progress(&mut world, frames, dump.is_some(), progress).map_err(
            |source| {
                SceneRunError::Failed(SceneError::World {
                    path: shown.clone(),
                    source: Box::new(source),
                })
            },
        )?;
        let params = scene.render.params(world.frame_dt());
        let health = super::health::diagnose(&sim, params.view);
        let s = world.stats;
        let mean_dt = world.frame_dt() * f64::from(frames) / s.integration.steps.max(1) as f64;
        let warnings = health.warnings(world.scheme().id(), mean_dt);
        let mut output = Output::new();
        if let Some(out) = &out {
            render_frames(&mut output, &sim, &world, &params, format, out, &name)?;
        }
        if let (Some(dump), Some(csv)) = (&dump, &sim.dump) {
            output.add(dump, csv.as_bytes())?;
        }
        let summary = summary(&world, &name, frames, mean_dt);
        Ok(SceneOutput {
            world,
            simulation: sim,
            output,
            warnings,
            summary,
        })
    }
}

/// The frames of `sim` as files in `out`, staged into `output`.
fn render_frames(
    output: &mut Output,
    sim: &Simulation,
    world: &ParticleWorld,
    params: &render::RenderParams,
    format: FrameFormat,
    out: &Path,
    name: &str,
) -> Result<(), SceneRunError> {
    let at = |dst: &Path, message: String| SceneRunError::Render {
        path: dst.display().to_string(),
        message,
    };
    match format {
        FrameFormat::Svg => {
            for (k, f) in sim.frames.iter().enumerate() {
                let dst = out.join(format!("{name}_{:04}.svg", k + 1));
                let prev = k.checked_sub(1).map(|j| &sim.frames[j]);
                let svg = render::svg_frame(f, prev, &world.colliders, params)
                    .map_err(|e| at(&dst, e))?;
                output.add(&dst, svg.as_bytes())?;
            }
        }
        FrameFormat::Png => {
            for (k, f) in sim.frames.iter().enumerate() {
                let dst = out.join(format!("{name}_{:04}.png", k + 1));
                let prev = k.checked_sub(1).map(|j| &sim.frames[j]);
                let png = render::png_frame(f, prev, &world.colliders, params)
                    .map_err(|e| at(&dst, e))?;
                output.add(&dst, &png)?;
            }
        }
        FrameFormat::Gif => {
            let dst = out.join(format!("{name}.gif"));
            let delay = (1000.0 / world.fps).round().clamp(10.0, 10_000.0) as u32;
            let gif = render::gif_bytes(&sim.frames, &world.colliders, params, delay)
                .map_err(|e| at(&dst, e))?;
            output.add(&dst, &gif)?;
        }
    }
    Ok(())
}

/// The run's one-line summary.
fn summary(world: &ParticleWorld, name: &str, frames: u32, mean_dt: f64) -> String {
    let s = world.stats;
    let steps = match (world.substeps(), world.dt_policy()) {
        (Some(n), _) => format!(
            "{n} substep(s) per frame (Δt = {:.6} s)",
            world.frame_dt() / f64::from(n)
        ),
        (None, DtPolicy::Adaptive { rtol, atol }) => format!(
            "error-based Δt (rtol {rtol:e}, atol {atol:e}): {} steps, {} rejected (mean Δt = {mean_dt:.6} s)",
            s.integration.steps, s.integration.rejected_steps
        ),
        (None, _) => format!("{} steps (mean Δt = {mean_dt:.6} s)", s.integration.steps),
    };
    format!(
        "{name}: {frames} frames at {} fps, scheme {}, {steps}; born {}, died {}, live {}; {} velocity evaluations, {} collisions",
        world.fps,
        world.scheme().id(),
        s.born,
        s.died,
        world.particles.len(),
        s.integration.v_evaluations,
        s.collisions
    )
}

/// The `--list-effects` text: every effect a scene may use, its parameters, what it does.
///
/// ```
/// let text = stepwise::particles::run::effects_listing();
/// assert!(text.lines().count() >= 2 * stepwise::particles::scene::EFFECTS.len());
/// ```
pub fn effects_listing() -> String {
    let mut text = String::new();
    for (name, params, what) in super::scene::EFFECTS {
        text.push_str(&format!("{name}\n"));
        if !params.is_empty() {
            text.push_str(&format!("    parameters: {params}\n"));
        }
        text.push_str(&format!("    {what}\n"));
    }
    text
}
