//! The one command: parse, check the budget, simulate, render into a staging folder, then move
//! the frames and the dump into place together.

use crate::cli::{Cli, Format};
use std::io::IsTerminal;
use stepwise::io::Output;
use stepwise::particles::render;
use stepwise::particles::scene::{MethodSpec, check_stem};
use stepwise::particles::{Scene, SceneError, scene::EFFECTS, simulate_with_progress};

pub use crate::failure::Failure;

pub fn run(cli: Cli) -> Result<(), Failure> {
    if cli.list_effects {
        for (name, params, what) in EFFECTS {
            println!("{name}");
            if !params.is_empty() {
                println!("    parameters: {params}");
            }
            println!("    {what}");
        }
        return Ok(());
    }
    let path = cli
        .scene
        .as_ref()
        .ok_or_else(|| Failure::Usage("no scene file given".into()))?;
    let mut scene = Scene::load(path)?;
    let shown = path.display().to_string();
    let in_scene = |m: String| Failure::Usage(format!("{shown}: {m}"));
    if let Some(fps) = cli.fps {
        scene.scene.fps.0 = fps;
    }
    if let Some(dt) = cli.dt {
        scene.scene.dt = dt;
    }
    if let Some(t) = &cli.tableau {
        scene.scene.scheme = MethodSpec(stepwise::scheme::from_toml_file(t)?.into());
    }
    let name = match &scene.scene.name {
        Some(n) => n.0.clone(),
        None => path
            .file_stem()
            .map_or_else(|| "scene".into(), |s| s.to_string_lossy().into_owned()),
    };
    check_stem(&name).map_err(|m| in_scene(format!("output {m}; set `name` in [scene]")))?;
    let frames = cli.frames.unwrap_or(scene.scene.frames);
    scene
        .budget(frames)
        .and_then(|b| b.check_outputs(cli.out.is_some(), cli.dump.is_some()))
        .map_err(in_scene)?;
    // Refuse unusable output paths before the run, not after it.
    if let Some(out) = &cli.out {
        Output::new().path_for(&out.join(format!("{name}.probe")))?;
    } else {
        eprintln!(
            "note: no --out given, so no frames are written; add --out DIR (and --format svg|png|gif) to write them"
        );
    }
    if let Some(dump) = &cli.dump {
        stepwise::io::check_writable(dump)?;
    }
    let (mut world, notes) = scene
        .build(cli.seed, cli.scheme.clone())
        .map_err(|source| SceneError::World {
            path: shown.clone(),
            source: Box::new(source),
        })?;
    for n in &notes {
        eprintln!("note: {n}");
    }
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
    // A progress bar on stderr, only when a person watches a terminal (never in pipes or tests).
    let bar = (std::io::stdout().is_terminal() && std::io::stderr().is_terminal() && frames >= 24)
        .then(|| indicatif::ProgressBar::new(u64::from(frames)));
    let sim = simulate_with_progress(&mut world, frames, cli.dump.is_some(), |k| {
        if let Some(b) = &bar {
            b.set_position(u64::from(k));
        }
    });
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let sim = sim.map_err(|source| {
        Failure::Run(
            SceneError::World {
                path: shown.clone(),
                source: Box::new(source),
            }
            .to_string(),
        )
    })?;
    let params = scene.render.params(world.frame_dt());
    let health = stepwise::particles::health::diagnose(&sim, params.view);
    let s = world.stats;
    let mean_dt = world.frame_dt() * f64::from(frames) / s.integration.steps.max(1) as f64;
    for w in health.warnings(world.scheme().id(), mean_dt) {
        eprintln!("warning: {w}");
    }
    let mut output = Output::new();
    if let Some(out) = &cli.out {
        let at = |dst: &std::path::Path, e: &dyn std::fmt::Display| {
            Failure::Usage(format!("{}: {e}", dst.display()))
        };
        match cli.format {
            Format::Svg => {
                for (k, f) in sim.frames.iter().enumerate() {
                    let dst = out.join(format!("{name}_{:04}.svg", k + 1));
                    let prev = k.checked_sub(1).map(|j| &sim.frames[j]);
                    let svg = render::svg_frame(f, prev, &world.colliders, &params)
                        .map_err(|e| at(&dst, &e))?;
                    output.add(&dst, svg.as_bytes())?;
                }
            }
            Format::Png => {
                for (k, f) in sim.frames.iter().enumerate() {
                    let dst = out.join(format!("{name}_{:04}.png", k + 1));
                    let prev = k.checked_sub(1).map(|j| &sim.frames[j]);
                    let png = render::png_frame(f, prev, &world.colliders, &params)
                        .map_err(|e| at(&dst, &e))?;
                    output.add(&dst, &png)?;
                }
            }
            Format::Gif => {
                let dst = out.join(format!("{name}.gif"));
                let delay = (1000.0 / world.fps).round().clamp(10.0, 10_000.0) as u32;
                let gif = render::gif_bytes(&sim.frames, &world.colliders, &params, delay)
                    .map_err(|e| at(&dst, &e))?;
                output.add(&dst, &gif)?;
            }
        }
    }
    if let (Some(dump), Some(csv)) = (&cli.dump, &sim.dump) {
        output.add(dump, csv.as_bytes())?;
    }
    // Everything rendered: move it into place together (or, on failure, nothing).
    output.commit()?;
    let steps = match (world.substeps(), world.dt_policy()) {
        (Some(n), _) => format!(
            "{n} substep(s) per frame (Δt = {:.6} s)",
            world.frame_dt() / f64::from(n)
        ),
        (None, stepwise::integrate::DtPolicy::Adaptive { rtol, atol }) => format!(
            "error-based Δt (rtol {rtol:e}, atol {atol:e}): {} steps, {} rejected (mean Δt = {mean_dt:.6} s)",
            s.integration.steps, s.integration.rejected_steps
        ),
        (None, _) => format!("{} steps (mean Δt = {mean_dt:.6} s)", s.integration.steps),
    };
    println!(
        "{name}: {frames} frames at {} fps, scheme {}, {steps}; born {}, died {}, live {}; {} velocity evaluations, {} collisions",
        world.fps,
        world.scheme().id(),
        s.born,
        s.died,
        world.particles.len(),
        s.integration.v_evaluations,
        s.collisions
    );
    Ok(())
}

/// The most substeps (frames × substeps per frame) one run may take.
const MAX_SUBSTEPS_PER_RUN: u64 = 10_000_000;
