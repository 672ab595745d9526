//! The one command: parse, simulate, then write frames and the dump atomically.

use crate::cli::{Cli, Format};
use std::error::Error;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use stepwise::particles::render::{self, RenderParams};
use stepwise::particles::{Scene, SceneError, scene::EFFECTS, simulate_with_progress};

pub fn run(cli: Cli) -> Result<(), Box<dyn Error>> {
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
    let path = cli.scene.as_ref().ok_or("no scene file given")?;
    let scene = Scene::load(path)?;
    let shown = path.display().to_string();
    let (mut world, notes) = scene
        .build(cli.seed, cli.scheme.clone())
        .map_err(|source| SceneError::World {
            path: shown.clone(),
            source: Box::new(source),
        })?;
    for n in &notes {
        eprintln!("note: {n}");
    }
    let frames = cli.frames.unwrap_or(scene.scene.frames);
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
    let sim = sim.map_err(|source| SceneError::World {
        path: shown.clone(),
        source: Box::new(source),
    })?;
    let name = scene.scene.name.clone().unwrap_or_else(|| {
        path.file_stem()
            .map_or_else(|| "scene".into(), |s| s.to_string_lossy().into_owned())
    });
    let r = &scene.render;
    let params = RenderParams {
        width: r.width.clamp(1, 8192),
        height: r.height.clamp(1, 8192),
        view: r.view.map(|v| v.0),
        color: r.color.map(|c| (c.0 * 255.0).round() as u8),
        radius: r.radius.0,
        exposure: r.exposure.0,
        white_temperature: r.white_temperature.0,
    };
    if let Some(out) = &cli.out {
        std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
        match cli.format {
            Format::Svg => {
                for (k, f) in sim.frames.iter().enumerate() {
                    let svg = render::svg_frame(f, &world.colliders, &params)?;
                    write_atomic(
                        &out.join(format!("{name}_{:04}.svg", k + 1)),
                        svg.as_bytes(),
                    )?;
                }
            }
            Format::Png => {
                for (k, f) in sim.frames.iter().enumerate() {
                    let dst = out.join(format!("{name}_{:04}.png", k + 1));
                    let tmp = tmp_path(&dst);
                    render::png_frame(&tmp, f, &world.colliders, &params)
                        .map_err(|e| format!("{}: {e}", dst.display()))?;
                    rename(&tmp, &dst)?;
                }
            }
            Format::Gif => {
                let dst = out.join(format!("{name}.gif"));
                let tmp = tmp_path(&dst);
                let delay = (1000.0 / world.fps).round().clamp(10.0, 10_000.0) as u32;
                render::gif_frames(&tmp, &sim.frames, &world.colliders, &params, delay)
                    .map_err(|e| format!("{}: {e}", dst.display()))?;
                rename(&tmp, &dst)?;
            }
        }
    }
    if let (Some(dump), Some(csv)) = (&cli.dump, &sim.dump) {
        write_atomic(dump, csv.as_bytes())?;
    }
    let s = world.stats;
    println!(
        "{name}: {frames} frames at {} fps, scheme {}, {} substep(s) per frame (Δt = {:.6} s); born {}, died {}, live {}; {} velocity evaluations, {} collisions",
        world.fps,
        world.scheme().id(),
        world.substeps,
        world.frame_dt() / f64::from(world.substeps),
        s.born,
        s.died,
        world.particles.len(),
        s.integration.v_evaluations,
        s.collisions
    );
    Ok(())
}

/// `dir/.name.tmp.ext`: same directory (so rename is atomic), same extension (encoders use it).
fn tmp_path(dst: &Path) -> PathBuf {
    let name = dst
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    let (stem, ext) = name.rsplit_once('.').unwrap_or((&name, ""));
    dst.with_file_name(format!(".{stem}.tmp.{ext}"))
}

fn rename(tmp: &Path, dst: &Path) -> Result<(), String> {
    std::fs::rename(tmp, dst).map_err(|e| {
        let _ = std::fs::remove_file(tmp);
        format!("{}: {e}", dst.display())
    })
}

fn write_atomic(dst: &Path, bytes: &[u8]) -> Result<(), String> {
    let tmp = tmp_path(dst);
    std::fs::write(&tmp, bytes).map_err(|e| format!("{}: {e}", dst.display()))?;
    rename(&tmp, dst)
}
