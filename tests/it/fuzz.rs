//! The fuzzing harness (issue 14): property tests that feed random bytes and random mutations of
//! every shipped scene and of tableau files into the scene and tableau parsers, random command
//! lines into both binaries' argument parsing (in process, through the binaries' own `cli.rs`),
//! and mutated scenes into the `particles` binary itself. Each input must give `Ok` or a typed
//! error — never a panic — within the hang guard, and every error must read as one line.
//!
//! `cargo fuzz` targets for the two parsers live in `fuzz/` (`cargo +nightly fuzz run scene`);
//! they need a nightly toolchain and cargo-fuzz, which the stable-only CI does not install, so
//! these proptests are what `cargo test` runs.

use proptest::prelude::*;
use std::sync::mpsc;
use std::time::Duration;

#[allow(dead_code, unused_imports)]
#[path = "../../src/bin/stability-plot/cli.rs"]
mod plot_cli;

#[allow(dead_code, unused_imports)]
#[path = "../../src/bin/particles/cli.rs"]
mod particles_cli;

#[allow(dead_code)]
#[path = "../../src/bin/shared/plumbing.rs"]
mod plumbing;

/// Hang guard for one input (not a speed assertion: a parse takes microseconds).
const HANG: Duration = Duration::from_secs(30);

/// Run `f` on a thread; a panic or a run past [`HANG`] fails the property.
fn guarded<T: Send + 'static>(what: &str, f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = mpsc::channel();
    let h = std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    match rx.recv_timeout(HANG) {
        Ok(v) => {
            h.join().expect("no panic");
            v
        }
        Err(mpsc::RecvTimeoutError::Timeout) => panic!("hang on {what}"),
        Err(mpsc::RecvTimeoutError::Disconnected) => panic!("panic on {what}"),
    }
}

fn shipped_scenes() -> Vec<String> {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes");
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| std::fs::read_to_string(e.unwrap().path()).unwrap())
        .collect();
    v.sort();
    assert!(v.len() >= 5, "every shipped scene");
    v
}

fn tableaux() -> Vec<String> {
    let mut v = vec![
        "a = [[0, 0], [\"2/3\", 0]]\nb = [\"1/4\", \"3/4\"]\n".to_string(),
        "name = \"Gauss\"\norder = 4\na = [[0.25, -0.0386751345948129], [0.5386751345948129, 0.25]]\nb = [0.5, 0.5]\nc = [0.2113248654051871, 0.7886751345948129]\n".to_string(),
        "a = [[0,0,0,0],[0.5,0,0,0],[0,0.5,0,0],[0,0,1,0]]\nb = [\"1/6\",\"1/3\",\"1/3\",\"1/6\"]\n".to_string(),
    ];
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/tableaux");
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "toml") {
                v.push(std::fs::read_to_string(p).unwrap());
            }
        }
    }
    v
}

/// Values a careless or malicious user types.
const HOSTILE: &[&str] = &[
    "0",
    "-1",
    "1e308",
    "-1e308",
    "1e-320",
    "nan",
    "inf",
    "-inf",
    "4294967296",
    "18446744073709551616",
    "\"1/0\"",
    "\"1/24\"",
    "\"x\"",
    "[]",
    "[1, 2]",
    "[1, 2, 3, 4]",
    "{}",
    "{ mean = 1 }",
    "true",
    "\"\"",
    "\"../x\"",
    "1e7",
    "100001",
    "0.5",
];

/// One edit of a text: delete, insert, replace a value with a hostile one, duplicate or drop a
/// line, truncate.
#[derive(Debug, Clone)]
enum Edit {
    Delete(usize, usize),
    Insert(usize, String),
    Value(usize, usize),
    DuplicateLine(usize),
    DropLine(usize),
    Truncate(usize),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<usize>(), 1..40usize).prop_map(|(a, n)| Edit::Delete(a, n)),
        (any::<usize>(), "[ -~\n\\[\\]{}=\",.]{1,12}").prop_map(|(a, s)| Edit::Insert(a, s)),
        (any::<usize>(), 0..HOSTILE.len()).prop_map(|(a, k)| Edit::Value(a, k)),
        any::<usize>().prop_map(Edit::DuplicateLine),
        any::<usize>().prop_map(Edit::DropLine),
        any::<usize>().prop_map(Edit::Truncate),
    ]
}

fn apply(text: &str, edits: &[Edit]) -> String {
    let mut s = text.to_string();
    let at = |s: &str, a: usize| {
        let mut i = if s.is_empty() { 0 } else { a % (s.len() + 1) };
        while !s.is_char_boundary(i) {
            i -= 1;
        }
        i
    };
    for e in edits {
        match e {
            Edit::Delete(a, n) => {
                let i = at(&s, *a);
                let j = at(&s, i + n);
                if j > i {
                    s.replace_range(i..j, "");
                }
            }
            Edit::Insert(a, t) => {
                let i = at(&s, *a);
                s.insert_str(i, t);
            }
            Edit::Value(a, k) => {
                // Replace the value after the `=` of some line.
                let lines: Vec<&str> = s.lines().collect();
                if lines.is_empty() {
                    continue;
                }
                let l = a % lines.len();
                let mut out: Vec<String> = lines.iter().map(|x| x.to_string()).collect();
                if let Some((key, _)) = lines[l].split_once('=') {
                    out[l] = format!("{key}= {}", HOSTILE[*k]);
                }
                s = out.join("\n");
            }
            Edit::DuplicateLine(a) | Edit::DropLine(a) => {
                let mut lines: Vec<String> = s.lines().map(String::from).collect();
                if lines.is_empty() {
                    continue;
                }
                let l = a % lines.len();
                if matches!(e, Edit::DuplicateLine(_)) {
                    let dup = lines[l].clone();
                    lines.insert(l, dup);
                } else {
                    lines.remove(l);
                }
                s = lines.join("\n");
            }
            Edit::Truncate(a) => {
                let i = at(&s, *a);
                s.truncate(i);
            }
        }
    }
    s
}

/// A scene parses to `Ok` or a typed error; an `Ok` scene's budget, world and (when small) a
/// couple of frames run without panicking; every error is one line.
fn exercise_scene(text: String) {
    use stepwise::particles::{Scene, simulate};
    guarded("a scene", move || match Scene::parse(&text, "fuzz.toml") {
        Err(e) => assert!(!e.to_string().contains('\n'), "multi-line error: {e}"),
        Ok(scene) => {
            let frames = scene.scene.frames.clamp(1, 3);
            let Ok(budget) = scene.budget(frames) else {
                return;
            };
            if let Ok((mut world, _)) = scene.build(None, None)
                && budget.peak_live <= 20_000
                && world.max_substeps_per_frame().is_some_and(|n| n <= 200)
            {
                let _ = simulate(&mut world, frames, true);
            }
        }
    });
}

fn exercise_tableau(text: String) {
    guarded("a tableau", move || {
        if let Err(e) = stepwise::scheme::from_toml_str(&text, "fuzz") {
            assert!(!e.to_string().contains('\n'), "multi-line error: {e}");
        }
    });
}

/// Words command lines are made of: every flag of both binaries, values hostile and sane.
const WORDS: &[&str] = &[
    "info",
    "blowup",
    "figures",
    "region",
    "simulate",
    "convergence",
    "cost",
    "--scheme",
    "--tableau",
    "--eigenvalue",
    "--fudge",
    "--json",
    "--lambda",
    "--dt",
    "--steps",
    "--out",
    "-o",
    "--output",
    "--re",
    "--im",
    "--resolution",
    "--per-evaluation",
    "--measured",
    "--monotonicity",
    "--problem",
    "--t-end",
    "--frames",
    "--fps",
    "--seed",
    "--format",
    "--dump",
    "--list-effects",
    "--levels",
    "--repeats",
    "--by",
    "--target-error",
    "--no-line-search",
    "--semi-implicit",
    "rk4",
    "all",
    "modified-euler:alpha=0.6,alpha=0.7",
    "decay:lambda=1,lambda=2",
    "-1",
    "0",
    "1e308",
    "nan",
    "1/24",
    "1/0",
    "-3+4i",
    "a\nb",
    "-1e308,1e308",
    "4294967295",
    "18446744073709551616",
    "svg",
    "gif",
    "stable",
    "auto",
    "--",
    "-",
    "",
    "--help=x",
    "--frames=-1",
    "scene.toml",
    "\u{7f}",
    "é",
];

fn command_line() -> impl Strategy<Value = Vec<String>> {
    proptest::collection::vec(
        prop_oneof![
            4 => (0..WORDS.len()).prop_map(|k| WORDS[k].to_string()),
            1 => "[ -~]{0,10}",
        ],
        0..8,
    )
}

/// clap parses or gives an error that renders as one `error:` line (help and version aside).
fn exercise_args<P: clap::Parser + std::fmt::Debug>(bin: &str, args: Vec<String>) {
    let mut argv = vec![bin.to_string()];
    argv.extend(args);
    let what = format!("{argv:?}");
    guarded(&what.clone(), move || {
        if let Err(e) = P::try_parse_from(&argv) {
            use clap::error::ErrorKind;
            if matches!(
                e.kind(),
                ErrorKind::DisplayHelp
                    | ErrorKind::DisplayVersion
                    | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
            ) {
                return;
            }
            let line = plumbing::clap_message(&e);
            assert!(
                !line.contains('\n') && line.starts_with("error: ") && line.len() > 8,
                "{what}: {line:?}"
            );
            assert!(!line.contains("Usage:"), "{what}: {line}");
        }
    });
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn random_bytes_into_the_scene_parser(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        exercise_scene(String::from_utf8_lossy(&bytes).into_owned());
    }

    #[test]
    fn random_bytes_into_the_tableau_parser(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        exercise_tableau(String::from_utf8_lossy(&bytes).into_owned());
    }

    #[test]
    fn mutated_shipped_scenes(k in 0..5usize, edits in proptest::collection::vec(edit(), 1..6)) {
        let scenes = shipped_scenes();
        exercise_scene(apply(&scenes[k % scenes.len()], &edits));
    }

    #[test]
    fn mutated_tableau_files(k in 0..16usize, edits in proptest::collection::vec(edit(), 1..6)) {
        let t = tableaux();
        exercise_tableau(apply(&t[k % t.len()], &edits));
    }

    #[test]
    fn random_command_lines_of_stability_plot(args in command_line()) {
        exercise_args::<plot_cli::Cli>("stability-plot", args);
    }

    #[test]
    fn random_command_lines_of_particles(args in command_line()) {
        exercise_args::<particles_cli::Cli>("particles", args);
    }
}

proptest! {
    // Each case starts the binary: fewer cases.
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// The whole `particles` binary on a mutated shipped scene, writing into a fresh folder:
    /// exit 0 with frames, or exit 1/2 with one error line, nothing on stdout and no file left.
    #[test]
    fn the_particles_binary_on_mutated_scenes(k in 0..5usize, edits in proptest::collection::vec(edit(), 1..4)) {
        let scenes = shipped_scenes();
        let text = apply(&scenes[k % scenes.len()], &edits);
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("m.toml"), &text).unwrap();
        let out = dir.path().join("out");
        let o = guarded("the particles binary", {
            let (scene, out) = (dir.path().join("m.toml"), out.clone());
            move || {
                std::process::Command::new(env!("CARGO_BIN_EXE_particles"))
                    .arg(scene)
                    .args(["--frames", "2", "--out"])
                    .arg(out)
                    .output()
                    .unwrap()
            }
        });
        let code = o.status.code();
        let err = String::from_utf8_lossy(&o.stderr);
        prop_assert!(matches!(code, Some(0..=2)), "{code:?} {err}\n{text}");
        if code != Some(0) {
            prop_assert!(o.stdout.is_empty());
            prop_assert_eq!(err.lines().count(), 1, "{}", err);
            prop_assert!(!out.exists(), "a failed run left {}", out.display());
            let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
            prop_assert_eq!(names.len(), 1, "only the scene is left: {:?}", names);
        }
    }
}
