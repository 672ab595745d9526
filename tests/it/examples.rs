//! The shipped example tableaux (`examples/tableaux/`) and every `--help` example, run as
//! written.

use std::path::{Path, PathBuf};
use std::process::Command;
use stepwise::analysis::order_of_accuracy;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn bins() -> [(&'static str, &'static str); 2] {
    [
        ("stability-plot", env!("CARGO_BIN_EXE_stability-plot")),
        ("particles", env!("CARGO_BIN_EXE_particles")),
    ]
}

fn output(exe: &str, args: &[&str], dir: &Path) -> std::process::Output {
    Command::new(exe)
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the binary runs")
}

/// The `--help` texts of a binary: its own and every subcommand's.
fn help_texts(exe: &str) -> Vec<String> {
    let top = String::from_utf8(output(exe, &["--help"], root()).stdout).unwrap();
    let mut texts = vec![top.clone()];
    let subcommands = top
        .lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .filter_map(|l| l.split_whitespace().next())
        .filter(|s| *s != "help")
        .map(str::to_string)
        .collect::<Vec<_>>();
    for s in subcommands {
        let o = output(exe, &[&s, "--help"], root());
        assert!(o.status.success(), "{s} --help");
        texts.push(String::from_utf8(o.stdout).unwrap());
    }
    texts
}

/// Every example command line in the help texts of `name`: lines that start with the binary's
/// name, without their trailing `# comment`.
fn examples(name: &str, exe: &str) -> Vec<Vec<String>> {
    let mut out: Vec<Vec<String>> = Vec::new();
    for text in help_texts(exe) {
        for line in text.lines() {
            let line = line.trim();
            let Some(rest) = line.strip_prefix(name) else {
                continue;
            };
            if !(rest.is_empty() || rest.starts_with(' ')) {
                continue;
            }
            let cmd = rest.split(" #").next().unwrap_or("");
            let args: Vec<String> = cmd.split_whitespace().map(str::to_string).collect();
            if !out.contains(&args) {
                out.push(args);
            }
        }
    }
    out
}

/// A scratch folder to run examples in (their output files land there), with the repository's
/// `examples/` and `scenes/` linked in, as in a clone.
fn scratch() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    for d in ["examples", "scenes"] {
        std::os::unix::fs::symlink(root().join(d), dir.path().join(d)).unwrap();
    }
    dir
}

#[test]
fn every_help_example_runs_as_written() {
    let dir = scratch();
    let mut all: Vec<(&str, String, Vec<String>)> = Vec::new();
    for (name, exe) in bins() {
        for args in examples(name, exe) {
            all.push((name, exe.to_string(), args));
        }
    }
    let stability = all.iter().filter(|e| e.0 == "stability-plot").count();
    assert!(
        stability >= 20,
        "only {stability} stability-plot examples found"
    );
    let tableau_examples = all
        .iter()
        .filter(|e| e.2.iter().any(|a| a.starts_with("examples/tableaux/")))
        .count();
    assert!(tableau_examples >= 2, "{tableau_examples}");
    // Two at a time (the machine has two cores).
    let failures: Vec<String> = std::thread::scope(|s| {
        let half = all.len().div_ceil(2);
        let hs: Vec<_> = all
            .chunks(half)
            .map(|chunk| {
                let dir = dir.path();
                s.spawn(move || {
                    chunk
                        .iter()
                        .filter_map(|(name, exe, args)| {
                            let a: Vec<&str> = args.iter().map(String::as_str).collect();
                            let o = output(exe, &a, dir);
                            (!o.status.success()).then(|| {
                                format!(
                                    "`{name} {}` exited {:?}: {}",
                                    args.join(" "),
                                    o.status.code(),
                                    String::from_utf8_lossy(&o.stderr).trim()
                                )
                            })
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        hs.into_iter().flat_map(|h| h.join().unwrap()).collect()
    });
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn every_file_a_help_text_names_exists() {
    let mut named = 0;
    for (_, exe) in bins() {
        for text in help_texts(exe) {
            for word in text.split(|c: char| c.is_whitespace() || c == '`' || c == ',') {
                let word = word
                    .trim_start_matches('(')
                    .trim_end_matches(['.', ')', ':']);
                if word.ends_with(".toml") && word.contains('/') {
                    named += 1;
                    assert!(
                        root().join(word).is_file(),
                        "help names {word}, not shipped"
                    );
                }
            }
        }
    }
    assert!(named >= 4, "{named}");
}

/// Published orders: Ralston (1962); Hairer, Nørsett & Wanner I, tables II.1.2 and II.7.3;
/// Hairer & Wanner II, table IV.5.5; Bogacki & Shampine (1989).
const SHIPPED: [(&str, u32, usize); 6] = [
    ("ralston2.toml", 2, 2),
    ("ralston3.toml", 3, 3),
    ("gauss-legendre2.toml", 4, 2),
    ("radau-iia2.toml", 3, 2),
    ("bogacki-shampine.toml", 3, 4),
    ("three-eighths.toml", 4, 4),
];

fn shipped(file: &str) -> stepwise::scheme::Scheme {
    stepwise::scheme::from_toml_file(&root().join("examples/tableaux").join(file))
        .unwrap_or_else(|e| panic!("{file}: {e}"))
}

#[test]
fn shipped_tableaux_have_their_published_order() {
    let mut files: Vec<PathBuf> = std::fs::read_dir(root().join("examples/tableaux"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    let mut want: Vec<&str> = SHIPPED.iter().map(|s| s.0).collect();
    want.sort_unstable();
    let have: Vec<String> = files
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(have, want);
    for (file, order, stages) in SHIPPED {
        let s = shipped(file);
        assert_eq!(s.tableau().stages(), stages, "{file}");
        assert_eq!(
            order_of_accuracy(s.tableau()),
            order,
            "{file}: order conditions"
        );
        assert_eq!(
            s.nominal_order(),
            Some(order),
            "{file}: the file's own claim"
        );
    }
    // The implicit ones are implicit, the rest explicit.
    for (file, implicit) in [
        ("gauss-legendre2.toml", true),
        ("radau-iia2.toml", true),
        ("ralston3.toml", false),
        ("three-eighths.toml", false),
    ] {
        assert_eq!(!shipped(file).is_explicit(), implicit, "{file}");
    }
}

#[test]
#[allow(clippy::excessive_precision)] // 40-digit references, rounded once by the compiler
fn gauss_legendre_decimals_are_the_f64_nearest_the_surds() {
    let s = shipped("gauss-legendre2.toml");
    let t = s.tableau();
    // 1/4 ∓ √3/6 to 40 digits, each rounded once (0.25 − √3/6 in f64 is two roundings).
    let a = t.a();
    #[allow(clippy::excessive_precision)]
    let want: [[f64; 2]; 2] = [
        [0.25, -0.038_675_134_594_812_882_254_574_390_250_978_73],
        [0.538_675_134_594_812_882_254_574_390_250_978_73, 0.25],
    ];
    for i in 0..2 {
        for j in 0..2 {
            assert_eq!(a[i][j].to_bits(), want[i][j].to_bits(), "a[{i}][{j}]");
        }
    }
    assert_eq!(
        t.c()[0].to_bits(),
        0.211_324_865_405_187_117_745_425_609_749_021_27f64.to_bits()
    );
    assert_eq!(
        t.c()[1].to_bits(),
        0.788_675_134_594_812_882_254_574_390_250_978_73f64.to_bits()
    );
}
