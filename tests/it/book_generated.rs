//! Every command output and table the book quotes is generated here, by the real binaries or the
//! library, into `book/src/generated/*.txt`; the chapters `{{#include}}` those files. This test
//! fails when a committed file differs from a fresh run (the book would quote stale output).
//!
//! Regenerate them all with ONE command (after any change to an output):
//!
//! ```text
//! STEPWISE_UPDATE=1 cargo test --test it generated
//! ```

use std::path::{Path, PathBuf};
use std::process::Command;

use stepwise::study::convergence::Case;
use stepwise::study::cost::{CostMeasure, CostStudy, rank};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn generated_dir() -> PathBuf {
    root().join("book/src/generated")
}

/// Which binary a listing runs.
#[derive(Clone, Copy)]
enum Bin {
    StabilityPlot,
    Particles,
}

impl Bin {
    fn name(self) -> &'static str {
        match self {
            Bin::StabilityPlot => "stability-plot",
            Bin::Particles => "particles",
        }
    }
    fn exe(self) -> &'static str {
        match self {
            Bin::StabilityPlot => env!("CARGO_BIN_EXE_stability-plot"),
            Bin::Particles => env!("CARGO_BIN_EXE_particles"),
        }
    }
}

/// `$ BIN ARGS` followed by what the run printed (stdout, then stderr) and, for a failing run,
/// its exit status. `shown` replaces the argument list in the `$` line when the run needs a
/// temporary path the reader does not care about.
fn transcript(bin: Bin, args: &[&str], shown: Option<&str>) -> String {
    let out = Command::new(bin.exe())
        .args(args)
        .current_dir(root())
        .output()
        .expect("the binary runs");
    let mut text = format!(
        "$ {} {}\n",
        bin.name(),
        shown.map_or_else(|| args.join(" "), str::to_string)
    );
    text.push_str(&String::from_utf8_lossy(&out.stdout));
    text.push_str(&String::from_utf8_lossy(&out.stderr));
    if !out.status.success() {
        text.push_str(&format!(
            "[exit status {}]\n",
            out.status.code().unwrap_or(-1)
        ));
    }
    text
}

fn sp(args: &[&str]) -> String {
    transcript(Bin::StabilityPlot, args, None)
}

/// A particle run that writes its frames into a throw-away folder, shown as `frames/`.
fn particles_run(scene: &Path, extra: &[&str], shown_scene: &str, note: &str) -> String {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().to_str().unwrap().to_string();
    let scene = scene.to_str().unwrap().to_string();
    let mut args = vec![scene.as_str(), "--out", out.as_str()];
    args.extend_from_slice(extra);
    let shown = std::iter::once(shown_scene)
        .chain(["--out", "frames/"])
        .chain(extra.iter().copied())
        .collect::<Vec<_>>()
        .join(" ")
        + note;
    transcript(Bin::Particles, &args, Some(&shown))
}

/// `scenes/stiff-drag.toml` with its `dt = "frame"` line replaced.
fn stiff_drag_with(dir: &Path, dt_lines: &str, file: &str) -> PathBuf {
    let text = std::fs::read_to_string(root().join("scenes/stiff-drag.toml")).unwrap();
    assert!(text.contains("dt = \"frame\"\n"), "stiff-drag.toml changed");
    let path = dir.join(file);
    std::fs::write(&path, text.replace("dt = \"frame\"\n", dt_lines)).unwrap();
    path
}

/// The `--by evaluations` ranking of `stability-plot cost` for the whole catalogue on the vortex,
/// from the library (the binary's table also has a wall-time column, which is not reproducible).
fn cost_ranking() -> String {
    let case = Case::by_spec("vortex").unwrap();
    let schemes = stepwise::scheme::catalogue();
    let wp = CostStudy::default().run(&schemes, &case, false).unwrap();
    let best = rank(&wp, 1e-6, CostMeasure::Evaluations).unwrap();
    let mut text = String::from(
        "# stability-plot cost --problem vortex --target-error 1e-6 --by evaluations\n\
         # (its ranking, without the wall-time column)\n",
    );
    text.push_str(&format!(
        "{:<18} {:>12} {:>10} {:>8} {:>7}\n",
        "scheme", "Δt", "error", "v-evals", "× cost"
    ));
    for b in &best {
        text.push_str(&format!(
            "{:<18} {:>12.6e} {:>10.3e} {:>8} {:>7.2}\n",
            b.row.id, b.row.dt, b.row.error, b.row.v_evaluations, b.ratio
        ));
    }
    let missing: Vec<_> = schemes
        .iter()
        .map(|s| s.id().to_string())
        .filter(|id| best.iter().all(|b| &b.row.id != id))
        .collect();
    text.push_str(&format!(
        "not reaching the target on this ladder: {}\n",
        missing.join(", ")
    ));
    text
}

/// Every generated file: its name and how it is produced.
fn listings() -> Vec<(&'static str, String)> {
    let tmp = tempfile::tempdir().unwrap();
    let stable = stiff_drag_with(tmp.path(), "dt = \"stable\"\n", "stiff-drag.toml");
    let auto = stiff_drag_with(
        tmp.path(),
        "dt = \"auto\"\nmax_substeps = 2\n",
        "stiff-drag-auto.toml",
    );
    vec![
        ("blowup.txt", sp(&["blowup"])),
        ("info.txt", sp(&["info"])),
        ("info-rk3.txt", sp(&["info", "--scheme", "rk3"])),
        ("info-sdirk2.txt", sp(&["info", "--scheme", "sdirk2"])),
        ("info-splitting.txt", sp(&["info", "--scheme", "splitting"])),
        ("energy.txt", sp(&["energy"])),
        (
            "simulate-stiff-decay-trapezoid.txt",
            sp(&[
                "simulate",
                "--scheme",
                "trapezoid",
                "--problem",
                "stiff-decay",
                "--dt",
                "1",
                "--t-end",
                "10",
            ]),
        ),
        (
            "simulate-stiff-decay-backward-euler.txt",
            sp(&[
                "simulate",
                "--scheme",
                "backward-euler",
                "--problem",
                "stiff-decay",
                "--dt",
                "1",
                "--t-end",
                "10",
            ]),
        ),
        (
            "info-rk4-damped-spring.txt",
            sp(&[
                "info",
                "--scheme",
                "rk4",
                "--eigenvalue",
                "-1+10i",
                "--eigenvalue",
                "-1-10i",
                "--fudge",
                "0.5",
            ]),
        ),
        (
            "info-fe-cooling-30.txt",
            sp(&["info", "--scheme", "forward-euler", "--eigenvalue", "-30"]),
        ),
        (
            "info-fe-minus-4.txt",
            sp(&["info", "--scheme", "forward-euler", "--eigenvalue", "-4"]),
        ),
        (
            "info-fe-rotation-10.txt",
            sp(&[
                "info",
                "--scheme",
                "forward-euler",
                "--eigenvalue=0+10i",
                "--eigenvalue=0-10i",
            ]),
        ),
        (
            "simulate-spring-rk4.txt",
            sp(&[
                "simulate",
                "--scheme",
                "rk4",
                "--problem",
                "spring",
                "--dt",
                "stable",
                "--frames",
                "24",
            ]),
        ),
        (
            "simulate-spring-fe.txt",
            sp(&[
                "simulate",
                "--scheme",
                "forward-euler",
                "--problem",
                "spring",
                "--dt",
                "stable",
            ]),
        ),
        (
            "simulate-vdp.txt",
            sp(&[
                "simulate",
                "--scheme",
                "backward-euler",
                "--problem",
                "van-der-pol:mu=1000",
                "--dt",
                "0.1",
            ]),
        ),
        (
            "simulate-vdp-no-line-search.txt",
            sp(&[
                "simulate",
                "--scheme",
                "backward-euler",
                "--problem",
                "van-der-pol:mu=1000",
                "--dt",
                "0.1",
                "--no-line-search",
            ]),
        ),
        (
            "simulate-robertson-semi-implicit.txt",
            sp(&[
                "simulate",
                "--scheme",
                "backward-euler",
                "--problem",
                "robertson",
                "--semi-implicit",
            ]),
        ),
        (
            "simulate-robertson-newton.txt",
            sp(&[
                "simulate",
                "--scheme",
                "backward-euler",
                "--problem",
                "robertson",
            ]),
        ),
        (
            "convergence-fe-rotation.txt",
            sp(&[
                "convergence",
                "--scheme",
                "forward-euler",
                "--problem",
                "rotation",
            ]),
        ),
        ("cost-vortex.txt", cost_ranking()),
        (
            "convergence-rk4-rotation-12.txt",
            sp(&[
                "convergence",
                "--scheme",
                "rk4",
                "--problem",
                "rotation",
                "--levels",
                "12",
            ]),
        ),
        (
            "convergence-rk4-stiff-decay.txt",
            sp(&["convergence", "--scheme", "rk4", "--problem", "stiff-decay"]),
        ),
        (
            "convergence-fifth-order-vdp.txt",
            sp(&[
                "convergence",
                "--scheme",
                "dormand-prince",
                "--scheme",
                "tsitouras5",
                "--problem",
                "van-der-pol:mu=1",
            ]),
        ),
        (
            "particles-campfire.txt",
            particles_run(
                &root().join("scenes/campfire.toml"),
                &["--format", "svg"],
                "scenes/campfire.toml",
                "",
            ),
        ),
        (
            "particles-stiff-drag-stable.txt",
            particles_run(
                &stable,
                &["--frames", "4"],
                "stiff-drag.toml",
                "\n# (stiff-drag.toml: scenes/stiff-drag.toml with dt = \"stable\")",
            ),
        ),
        (
            "particles-stiff-drag-auto.txt",
            particles_run(
                &auto,
                &["--frames", "4"],
                "stiff-drag-auto.toml",
                "\n# (scenes/stiff-drag.toml with dt = \"auto\" and max_substeps = 2)",
            ),
        ),
        ("adaptive-study.txt", sp(&["adaptive"])),
        ("tvd-step.txt", stepwise_tvd_table()),
        ("zero-stability.txt", zero_stability_table()),
        ("limits-stability-plot.txt", help_limits(Bin::StabilityPlot)),
        ("limits-particles.txt", help_limits(Bin::Particles)),
        (
            "work-budget.txt",
            sp(&[
                "simulate",
                "--scheme",
                "rk4",
                "--problem",
                "van-der-pol:mu=1e6",
                "--frames",
                "2",
            ]),
        ),
        (
            "step-cap.txt",
            sp(&[
                "simulate",
                "--scheme",
                "rk4",
                "--problem",
                "decay",
                "--dt",
                "1e-320",
            ]),
        ),
    ]
}

/// The "Limits" paragraph of a binary's `--help` (from its `Limits` line to the next blank
/// line), so the book lists exactly the limits the tool enforces and prints.
fn help_limits(bin: Bin) -> String {
    let out = Command::new(bin.exe())
        .arg("--help")
        .output()
        .expect("the binary runs");
    let help = String::from_utf8(out.stdout).expect("help is UTF-8");
    let start = help.find("Limits").expect("--help has a Limits paragraph");
    let para = help[start..].split("\n\n").next().unwrap_or_default();
    format!("$ {} --help   # the Limits paragraph\n{para}\n", bin.name())
}

fn stepwise_tvd_table() -> String {
    stepwise::study::tvd::report(&stepwise::study::tvd::StepExperiment::default()).unwrap()
}

fn modulus(v: stepwise::blowup::Value) -> f64 {
    match v {
        stepwise::blowup::Value::Real(x) => x.abs(),
        stepwise::blowup::Value::Complex { re, im } => re.hypot(im),
    }
}

/// Forward Euler on the rotation `dx/dt = i x`, `x(0) = 1`, by `stepwise::blowup::run`: at a
/// fixed end time the error falls like Δt (convergence); at a fixed Δt the amplitude grows
/// without bound as t grows (no absolute stability on the imaginary axis).
fn zero_stability_table() -> String {
    let fe = stepwise::scheme::forward_euler();
    let i = num_complex::Complex64::new(0.0, 1.0);
    let mut text = String::from(
        "Forward Euler on dx/dt = i x, x(0) = 1 (|exact| = 1 for all t)\n\
         fixed end time t = 1, Δt → 0 (convergence):\n",
    );
    text.push_str(&format!(
        "{:>8} {:>7} {:>14} {:>12} {:>10}\n",
        "Δt", "steps", "|x_n| at t=1", "error", "ratio"
    ));
    let mut prev: Option<f64> = None;
    for steps in [10usize, 20, 40, 80, 160, 320, 640, 1280] {
        let dt = 1.0 / steps as f64;
        let rows = stepwise::blowup::run(&fe, i, dt, steps).unwrap();
        let last = rows.last().unwrap();
        let ratio = prev.map_or_else(String::new, |p| format!("{:.4}", p / last.error));
        text.push_str(&format!(
            "{:>8} {:>7} {:>14.9} {:>12.4e} {:>10}\n",
            format!("1/{steps}"),
            steps,
            modulus(last.x),
            last.error,
            ratio
        ));
        prev = Some(last.error);
    }
    text.push_str("fixed Δt = 0.01, t → ∞ (absolute stability):\n");
    text.push_str(&format!("{:>8} {:>10} {:>14}\n", "t", "steps", "|x_n|"));
    let rows = stepwise::blowup::run(&fe, i, 0.01, 100_000).unwrap();
    for t in [1usize, 10, 100, 1000] {
        let r = &rows[t * 100];
        text.push_str(&format!("{:>8} {:>10} {:>14.6}\n", t, r.n, modulus(r.x)));
    }
    text
}

#[test]
fn generated_book_outputs_are_fresh() {
    let dir = generated_dir();
    let update = std::env::var_os("STEPWISE_UPDATE").is_some_and(|v| v == "1");
    let listings = listings();
    let mut stale = Vec::new();
    for (name, text) in &listings {
        assert!(
            !text.contains(std::env::temp_dir().to_str().unwrap()),
            "{name} shows a temporary path:\n{text}"
        );
        let path = dir.join(name);
        let old = std::fs::read_to_string(&path).ok();
        if old.as_deref() != Some(text.as_str()) {
            if update {
                std::fs::create_dir_all(&dir).unwrap();
                let tmp = path.with_extension("txt.tmp");
                std::fs::write(&tmp, text).unwrap();
                std::fs::rename(&tmp, &path).unwrap();
            } else {
                stale.push(*name);
            }
        }
    }
    assert!(
        stale.is_empty(),
        "book/src/generated/ is stale ({}): run `STEPWISE_UPDATE=1 cargo test --test it generated`",
        stale.join(", ")
    );
    // No leftover file: every generated file is produced here, and every one is included.
    let book = std::fs::read_dir(root().join("book/src"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .map(|p| std::fs::read_to_string(p).unwrap())
        .collect::<String>();
    for entry in std::fs::read_dir(&dir).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        assert!(
            listings.iter().any(|(n, _)| *n == name),
            "book/src/generated/{name} is not produced by this test: delete it"
        );
        assert!(
            book.contains(&format!("{{{{#include generated/{name}}}}}")),
            "book/src/generated/{name} is included by no chapter"
        );
    }
}

/// Determinism: the same listing twice gives the same bytes (otherwise the staleness check would
/// be noise).
#[test]
fn generated_listings_are_deterministic() {
    assert_eq!(cost_ranking(), cost_ranking());
    assert_eq!(sp(&["blowup"]), sp(&["blowup"]));
}
