//! Hostile invocations of both binaries (issue 14): a table of more than 60 command lines, one per
//! class of the issue and more. Each must end within the hang guard with exactly one line on
//! stderr (`error: …` naming the problem), nothing on stdout, the documented exit code (2 bad
//! input, 1 failed run), and the whole working folder — output folders, the files outside them,
//! temp files — byte-identical before and after. Plus the successes that must stay successes:
//! broken pipes, concurrent runs into one folder, the budget against real runs.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Hang guard: a run still going after this long is killed and reported as a hang. Not a speed
/// assertion: most cases take well under a second; the slowest, `figures` into a folder that
/// cannot take them, renders the whole figure set first (the adaptive and energy studies
/// included), which in the test profile on a loaded 2-core machine took over a minute.
const HANG: Duration = Duration::from_secs(300);

#[derive(Clone, Copy, Debug)]
enum Bin {
    Plot,
    Particles,
}

impl Bin {
    fn path(self) -> &'static str {
        match self {
            Bin::Plot => env!("CARGO_BIN_EXE_stability-plot"),
            Bin::Particles => env!("CARGO_BIN_EXE_particles"),
        }
    }
}

/// What a run left: exit code (None when killed), stdout, stderr, wall time.
struct Ran {
    code: Option<i32>,
    stdout: Vec<u8>,
    stderr: String,
    secs: f64,
}

/// Run `bin args` in `cwd`, its output captured in files outside `cwd`, killed after [`HANG`].
fn run_in(bin: Bin, args: &[String], cwd: &Path) -> Ran {
    let logs = tempfile::tempdir().unwrap();
    let (o, e) = (logs.path().join("out"), logs.path().join("err"));
    let start = Instant::now();
    let mut child = Command::new(bin.path())
        .args(args)
        .current_dir(cwd)
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&o).unwrap())
        .stderr(std::fs::File::create(&e).unwrap())
        .spawn()
        .expect("the binary runs");
    let code = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status.code();
        }
        if start.elapsed() > HANG {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    Ran {
        code,
        stdout: std::fs::read(&o).unwrap(),
        stderr: String::from_utf8_lossy(&std::fs::read(&e).unwrap()).into_owned(),
        secs: start.elapsed().as_secs_f64(),
    }
}

/// Every path under `dir` with its bytes (folders with none), sorted.
fn snapshot(dir: &Path) -> Vec<(PathBuf, Option<Vec<u8>>)> {
    let mut v = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let e = e.unwrap();
            let p = e.path();
            let t = e.file_type().unwrap();
            if t.is_dir() {
                v.push((p.clone(), None));
                stack.push(p);
            } else if t.is_file() {
                v.push((p.clone(), Some(std::fs::read(&p).unwrap())));
            } else {
                v.push((p.clone(), Some(b"<special>".to_vec())));
            }
        }
    }
    v.sort();
    v
}

const EMIT: &str = "[[emitter]]\nrate = 2\nshape = { kind = \"point\", center = [0, 0, 0] }\n";

/// The working folder every case runs in: output folders with files already in them, and the
/// hostile input files.
fn fixture() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let write = |name: &str, text: &str| {
        let p = d.join(name);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, text).unwrap();
    };
    write("out/old.svg", "<svg>old</svg>");
    write("out/s_0001.svg", "old frame 1");
    write("out/file.txt", "a file, not a folder");
    std::fs::create_dir_all(d.join("out/adir")).unwrap();
    std::fs::create_dir_all(d.join("out/sub")).unwrap();
    // A folder where frame 4 of scene `s` must go.
    std::fs::create_dir_all(d.join("out/blocked/s_0004.svg")).unwrap();
    std::fs::create_dir_all(d.join("out/blocked/s_0004.png")).unwrap();
    write("out/blocked/s_0001.svg", "old");
    // A figure folder with a folder where one figure must go.
    write("out/figs/stability-rk4.svg", "old figure");
    std::fs::create_dir_all(d.join("out/figs/blowup.svg")).unwrap();
    // Scenes.
    write(
        "s.toml",
        &format!("[scene]\nname = \"s\"\nframes = 6\n{EMIT}"),
    );
    let scene = |name: &str, body: &str| write(name, &format!("{body}\n{EMIT}"));
    write("quiet.toml", "[scene]\nframes = 2\n");
    scene("fudge0.toml", "[scene]\nfudge = 0\ndt = \"stable\"");
    write(
        "mass-neg.toml",
        "[[emitter]]\nrate = 1\nmass = { mean = -1 }\nshape = { kind = \"point\", center = [0, 0, 0] }\n",
    );
    write(
        "octaves.toml",
        "[[field]]\nkind = \"curl-noise\"\nscale = 1\nspeed = 1\noctaves = 9\n",
    );
    scene("substeps0.toml", "[scene]\nsubsteps = 0");
    scene("substeps-big.toml", "[scene]\nsubsteps = 100001");
    scene("width0.toml", "[render]\nwidth = 0");
    scene("width-big.toml", "[render]\nwidth = 100000");
    scene("height0.toml", "[render]\nheight = 0");
    scene("color4.toml", "[render]\ncolor = [1, 1, 1, 1]");
    scene("color-neg.toml", "[render]\ncolor = [1, -1, 1]");
    write("render-array.toml", "render = [1, 2]\n");
    write(
        "lifetime-array.toml",
        "[[emitter]]\nrate = 1\nlifetime = [1, 2]\nshape = { kind = \"point\", center = [0, 0, 0] }\n",
    );
    scene("name-dotdot.toml", "[scene]\nname = \"../outside\"");
    scene("name-abs.toml", "[scene]\nname = \"/tmp/stepwise-abs\"");
    scene(
        "name-long.toml",
        &format!("[scene]\nname = \"{}\"", "n".repeat(300)),
    );
    scene("name-empty.toml", "[scene]\nname = \"\"");
    scene("name-newline.toml", "[scene]\nname = \"a\\nb\"");
    scene("fps-tiny.toml", "[scene]\nfps = 1e-300\nframes = 2");
    scene("fps-zero.toml", "[scene]\nfps = 0");
    scene("fps-nan.toml", "[scene]\nfps = nan");
    write(
        "period-tiny.toml",
        "[scene]\nframes = 2\n[[emitter]]\nrate = 1\nperiod = 1e-9\nshape = { kind = \"point\", center = [0, 0, 0] }\n",
    );
    write(
        "rate-max.toml",
        "[scene]\nframes = 2\n[[emitter]]\nrate = 1e7\nshape = { kind = \"point\", center = [0, 0, 0] }\n",
    );
    write(
        "rate-over.toml",
        "[[emitter]]\nrate = 1e8\nshape = { kind = \"point\", center = [0, 0, 0] }\n",
    );
    scene("frames-huge.toml", "[scene]\nframes = 4294967295");
    scene("frames-neg.toml", "[scene]\nframes = -1");
    scene("frames-zero.toml", "[scene]\nframes = 0");
    scene("unknown-key.toml", "[scene]\nfsp = 24");
    scene("bad-scheme.toml", "[scene]\nscheme = \"rk5\"");
    scene("dt-neg.toml", "[scene]\ndt = -1");
    scene("dt-tiny.toml", "[scene]\ndt = 1e-12");
    write("syntax.toml", "[scene\nfps = 24\n");
    write(
        "vec4.toml",
        "[[emitter]]\nrate = 1\nshape = { kind = \"point\", center = [0, 0, 0, 0] }\n",
    );
    write("dup-key.toml", "[scene]\nfps = 24\nfps = 30\n");
    // A run that fails: forward Euler on an absurdly stiff spring overflows to infinity.
    write(
        "blows-up.toml",
        "[scene]\nname = \"s\"\nframes = 24\nscheme = \"forward-euler\"\n[[emitter]]\nrate = 2\nshape = { kind = \"point\", center = [1, 0, 0] }\nvelocity = { mean = [0, 0, 0] }\n[[force]]\nkind = \"spring\"\nanchor = [0, 0, 0]\nstiffness = 1e300\n",
    );
    // Tableaux.
    write(
        "ok.toml",
        "a = [[0, 0], [\"2/3\", 0]]\nb = [\"1/4\", \"3/4\"]\n",
    );
    let s = 600;
    let row = format!("[{}]", vec!["0"; s].join(","));
    write(
        "stages600.toml",
        &format!(
            "a = [{}]\nb = [{}]\n",
            vec![row.as_str(); s].join(",\n"),
            vec!["0"; s].join(",")
        ),
    );
    write("big.toml", &format!("# {}\n", "x".repeat(5 << 20)));
    write("tableau-syntax.toml", "a = [[0, 0], [1, 0]\nb = [1, 0]\n");
    write("tableau-nan.toml", "a = [[nan]]\nb = [1]\n");
    write("tableau-empty.toml", "a = []\nb = []\n");
    std::fs::write(d.join("binary.toml"), [0xff, 0xfe, 0x00, 0x41]).unwrap();
    let fifo = d.join("fifo.toml");
    let made = Command::new("mkfifo").arg(&fifo).status();
    assert!(
        made.is_ok_and(|s| s.success()),
        "mkfifo makes the FIFO case"
    );
    dir
}

/// (binary, arguments, exit code, a word the error line must contain).
fn cases() -> Vec<(Bin, Vec<String>, i32, &'static str)> {
    use Bin::{Particles as P, Plot};
    let v = |s: &[&str]| s.iter().map(|a| a.to_string()).collect::<Vec<_>>();
    vec![
        // clap's own errors: one line naming the argument, no usage block, values escaped.
        (Plot, v(&["simulate", "--scheme", "rk4"]), 2, "--problem"),
        (
            Plot,
            v(&[
                "simulate",
                "--scheme",
                "rk4",
                "--problem",
                "decay",
                "--frames",
                "-1",
            ]),
            2,
            "whole number ≥ 0",
        ),
        (
            Plot,
            v(&[
                "simulate",
                "--scheme",
                "rk4",
                "--problem",
                "decay",
                "--frames",
                "2.5",
            ]),
            2,
            "whole number",
        ),
        (Plot, v(&["info", "--bogus"]), 2, "--bogus"),
        (Plot, v(&["info", "--fudge", "1\n2"]), 2, "1\\n2"),
        (Plot, v(&["info", "--scheme", "rk\n4"]), 2, "rk\\n4"),
        (Plot, v(&["region", "--scheme", "rk4", "--out"]), 2, "--out"),
        (Plot, v(&["nonsense"]), 2, "nonsense"),
        (Plot, v(&["blowup", "--steps", "-3"]), 2, "--steps"),
        (Plot, v(&["convergence", "--levels", "-1"]), 2, "--levels"),
        (
            Plot,
            v(&[
                "simulate",
                "--scheme",
                "rk4",
                "--tableau",
                "ok.toml",
                "--problem",
                "decay",
            ]),
            2,
            "--tableau",
        ),
        // Values out of range.
        (
            Plot,
            v(&[
                "simulate",
                "--scheme",
                "rk4",
                "--problem",
                "decay",
                "--frames",
                "0",
            ]),
            2,
            "frames",
        ),
        (
            Plot,
            v(&[
                "simulate",
                "--scheme",
                "rk4",
                "--problem",
                "decay",
                "--frames",
                "1000001",
            ]),
            2,
            "frames",
        ),
        (
            Plot,
            v(&[
                "simulate",
                "--scheme",
                "rk4",
                "--problem",
                "decay",
                "--dt",
                "2.5e-9",
            ]),
            2,
            "steps",
        ),
        (
            Plot,
            v(&[
                "simulate",
                "--scheme",
                "rk4",
                "--problem",
                "decay",
                "--dt",
                "-1",
            ]),
            2,
            "Δt",
        ),
        // Within the step cap but over the work budget (a Jacobian every step): at once.
        (
            Plot,
            v(&[
                "simulate",
                "--scheme",
                "rk4",
                "--problem",
                "van-der-pol:mu=1e6",
                "--frames",
                "2",
            ]),
            1,
            "work budget",
        ),
        (
            Plot,
            v(&[
                "simulate",
                "--scheme",
                "rk4",
                "--problem",
                "rotation:omega=1e6",
            ]),
            1,
            "work budget",
        ),
        (
            Plot,
            v(&[
                "simulate",
                "--scheme",
                "rk4",
                "--problem",
                "decay",
                "--dt",
                "1e-320",
            ]),
            2,
            "more than 1e308 steps",
        ),
        (
            Plot,
            v(&[
                "simulate",
                "--scheme",
                "rk4",
                "--problem",
                "decay",
                "--t-end",
                "1e308",
            ]),
            1,
            "to t = 1e308 would take 3.989e307 steps",
        ),
        (
            Plot,
            v(&[
                "simulate",
                "--scheme",
                "backward-euler",
                "--problem",
                "robertson",
                "--dt",
                "1e-2",
                "--t-end",
                "1e5",
            ]),
            2,
            "work budget",
        ),
        (
            Plot,
            v(&[
                "simulate",
                "--scheme",
                "rk4",
                "--problem",
                "decay",
                "--dt",
                "nan",
            ]),
            2,
            "Δt",
        ),
        (
            Plot,
            v(&[
                "simulate",
                "--scheme",
                "rk4",
                "--problem",
                "decay",
                "--t-end",
                "-1",
            ]),
            2,
            "--t-end",
        ),
        (
            Plot,
            v(&["simulate", "--scheme", "rk4", "--problem", "nope"]),
            2,
            "unknown problem",
        ),
        (
            Plot,
            v(&["simulate", "--scheme", "rk5", "--problem", "decay"]),
            2,
            "unknown scheme",
        ),
        (
            Plot,
            v(&["info", "--scheme", "rk4", "--fudge", "0"]),
            2,
            "fudge",
        ),
        (Plot, v(&["info", "--eigenvalue", "1+"]), 2, "complex"),
        (Plot, v(&["blowup", "--steps", "2000000"]), 2, "steps"),
        (Plot, v(&["blowup", "--dt", "nan"]), 2, "Δt"),
        (Plot, v(&["convergence", "--levels", "3"]), 2, "levels"),
        (Plot, v(&["cost", "--repeats", "0"]), 2, "repeats"),
        // Duplicate parameters.
        (
            Plot,
            v(&["info", "--scheme", "modified-euler:alpha=0.6,alpha=0.7"]),
            2,
            "twice",
        ),
        (
            Plot,
            v(&[
                "simulate",
                "--scheme",
                "rk4",
                "--problem",
                "decay:lambda=1,lambda=2",
            ]),
            2,
            "twice",
        ),
        // Regions: overflowing widths name the right axis; absurd grids.
        (
            Plot,
            v(&[
                "region",
                "--scheme",
                "rk4",
                "--re=-1e308,1e308",
                "--im=-1,1",
                "-o",
                "out/x.svg",
            ]),
            2,
            "--re",
        ),
        (
            Plot,
            v(&[
                "region",
                "--scheme",
                "rk4",
                "--re=-1e308,1e308",
                "-o",
                "out/x.svg",
            ]),
            2,
            "--re",
        ),
        (
            Plot,
            v(&[
                "region",
                "--scheme",
                "rk4",
                "--im=-1e308,1e308",
                "-o",
                "out/x.svg",
            ]),
            2,
            "--im",
        ),
        (
            Plot,
            v(&["region", "--scheme", "rk4", "--re=1,0", "-o", "out/x.svg"]),
            2,
            "inverted",
        ),
        (
            Plot,
            v(&["region", "--scheme", "rk4", "--re=nan,1", "-o", "out/x.svg"]),
            2,
            "finite",
        ),
        (
            Plot,
            v(&[
                "region",
                "--scheme",
                "rk4",
                "--resolution",
                "0",
                "-o",
                "out/x.svg",
            ]),
            2,
            "resolution",
        ),
        (
            Plot,
            v(&[
                "region",
                "--scheme",
                "rk4",
                "--resolution",
                "100000",
                "-o",
                "out/x.svg",
            ]),
            2,
            "resolution",
        ),
        (Plot, v(&["region", "-o", "out/x.svg"]), 2, "--scheme"),
        (
            Plot,
            v(&[
                "region",
                "--scheme",
                "rk4",
                "--measured",
                "--monotonicity",
                "-o",
                "out/x.svg",
            ]),
            2,
            "--measured",
        ),
        (
            Plot,
            v(&[
                "region",
                "--scheme",
                "rk4",
                "--measured",
                "--resolution",
                "5000",
                "-o",
                "out/x.svg",
            ]),
            2,
            "at most 1000",
        ),
        // Output paths that cannot be written: refused, nothing changes.
        (
            Plot,
            v(&["region", "--scheme", "rk4", "-o", "out/adir"]),
            2,
            "directory",
        ),
        (
            Plot,
            v(&["region", "--scheme", "rk4", "-o", "missing-dir/x.svg"]),
            2,
            "missing-dir",
        ),
        (
            Plot,
            v(&["region", "--scheme", "rk4", "-o", "out/file.txt/x.svg"]),
            2,
            "not a directory",
        ),
        (Plot, v(&["figures", "--out", "out/figs"]), 2, "blowup.svg"),
        (
            Plot,
            v(&["figures", "--out", "out/file.txt"]),
            2,
            "not a directory",
        ),
        // Failed runs: exit 1, nothing on stdout, no figure written.
        (
            Plot,
            v(&[
                "convergence",
                "--scheme",
                "rk4",
                "--problem",
                "stiff-decay",
                "-o",
                "out/c.svg",
            ]),
            1,
            "not trustworthy",
        ),
        (
            Plot,
            v(&[
                "cost",
                "--scheme",
                "forward-euler",
                "--problem",
                "decay",
                "--target-error",
                "1e-12",
                "--repeats",
                "1",
                "--by",
                "evaluations",
                "-o",
                "out/cost.svg",
            ]),
            1,
            "target error",
        ),
        // Bounded reading of tableau files.
        (
            Plot,
            v(&["info", "--tableau", "fifo.toml"]),
            2,
            "not a regular file",
        ),
        (
            Plot,
            v(&["info", "--tableau", "/dev/zero"]),
            2,
            "not a regular file",
        ),
        (
            Plot,
            v(&["info", "--tableau", "/dev/urandom"]),
            2,
            "not a regular file",
        ),
        (
            Plot,
            v(&["info", "--tableau", "big.toml"]),
            2,
            "larger than the limit",
        ),
        (
            Plot,
            v(&["info", "--tableau", "stages600.toml"]),
            2,
            "at most 500",
        ),
        (Plot, v(&["info", "--tableau", "out"]), 2, "directory"),
        (
            Plot,
            v(&["info", "--tableau", "missing.toml"]),
            2,
            "missing.toml",
        ),
        (Plot, v(&["info", "--tableau", "binary.toml"]), 2, "UTF-8"),
        (
            Plot,
            v(&["info", "--tableau", "tableau-syntax.toml"]),
            2,
            "tableau-syntax.toml",
        ),
        (
            Plot,
            v(&["info", "--tableau", "tableau-nan.toml"]),
            2,
            "not finite",
        ),
        (
            Plot,
            v(&["info", "--tableau", "tableau-empty.toml"]),
            2,
            "no stages",
        ),
        (
            Plot,
            v(&["simulate", "--tableau", "fifo.toml", "--problem", "decay"]),
            2,
            "not a regular file",
        ),
        // particles: arguments.
        (P, v(&[]), 2, "<SCENE>"),
        (
            P,
            v(&["s.toml", "--frames", "4294967295", "--out", "out"]),
            2,
            "--frames",
        ),
        (
            P,
            v(&["s.toml", "--frames", "-1", "--out", "out"]),
            2,
            "--frames",
        ),
        (P, v(&["s.toml", "--fps", "0", "--out", "out"]), 2, "--fps"),
        (P, v(&["s.toml", "--dt", "-1", "--out", "out"]), 2, "--dt"),
        (
            P,
            v(&["s.toml", "--scheme", "nope", "--out", "out"]),
            2,
            "unknown scheme",
        ),
        (
            P,
            v(&["s.toml", "--scheme", "rk4", "--tableau", "ok.toml"]),
            2,
            "--tableau",
        ),
        (
            P,
            v(&["s.toml", "--tableau", "stages600.toml", "--out", "out"]),
            2,
            "at most 500",
        ),
        (P, v(&["s.toml", "--bogus"]), 2, "--bogus"),
        (P, v(&["s.toml", "--format", "jpeg\nx"]), 2, "jpeg\\nx"),
        // particles: files read.
        (
            P,
            v(&["fifo.toml", "--out", "out"]),
            2,
            "not a regular file",
        ),
        (
            P,
            v(&["/dev/zero", "--out", "out"]),
            2,
            "not a regular file",
        ),
        (
            P,
            v(&["/dev/urandom", "--out", "out"]),
            2,
            "not a regular file",
        ),
        (
            P,
            v(&["big.toml", "--out", "out"]),
            2,
            "larger than the limit",
        ),
        (P, v(&["out", "--out", "out"]), 2, "directory"),
        (P, v(&["binary.toml", "--out", "out"]), 2, "UTF-8"),
        (P, v(&["syntax.toml", "--out", "out"]), 2, "syntax.toml:"),
        // particles: memory and work budget, before anything is allocated.
        (
            P,
            v(&["fps-tiny.toml", "--out", "out"]),
            2,
            "emission periods",
        ),
        (
            P,
            v(&["period-tiny.toml", "--out", "out"]),
            2,
            "emission periods",
        ),
        (P, v(&["rate-max.toml", "--out", "out"]), 2, "alive at once"),
        (P, v(&["rate-over.toml", "--out", "out"]), 2, "rate"),
        (P, v(&["frames-huge.toml", "--out", "out"]), 2, "frames"),
        (
            P,
            v(&[
                "quiet.toml",
                "--frames",
                "100000",
                "--dt",
                "1e-5",
                "--out",
                "out",
            ]),
            2,
            "substeps",
        ),
        (P, v(&["dt-tiny.toml", "--out", "out"]), 2, "substeps"),
        // particles: every value range checked.
        (P, v(&["substeps0.toml", "--out", "out"]), 2, "substeps"),
        (P, v(&["substeps-big.toml", "--out", "out"]), 2, "substeps"),
        (P, v(&["width0.toml", "--out", "out"]), 2, "width"),
        (P, v(&["width-big.toml", "--out", "out"]), 2, "width"),
        (P, v(&["height0.toml", "--out", "out"]), 2, "height"),
        (P, v(&["color4.toml", "--out", "out"]), 2, "exactly 3"),
        (P, v(&["color-neg.toml", "--out", "out"]), 2, "color"),
        (P, v(&["render-array.toml", "--out", "out"]), 2, "render"),
        (
            P,
            v(&["lifetime-array.toml", "--out", "out"]),
            2,
            "lifetime",
        ),
        (P, v(&["vec4.toml", "--out", "out"]), 2, "exactly 3"),
        (P, v(&["fps-zero.toml", "--out", "out"]), 2, "fps"),
        (P, v(&["fps-nan.toml", "--out", "out"]), 2, "fps"),
        (P, v(&["frames-neg.toml", "--out", "out"]), 2, "frames"),
        (
            P,
            v(&["frames-zero.toml", "--out", "out"]),
            2,
            "1 to 100000 frames",
        ),
        (P, v(&["unknown-key.toml", "--out", "out"]), 2, "fsp"),
        (P, v(&["bad-scheme.toml", "--out", "out"]), 2, "rk5"),
        (P, v(&["dt-neg.toml", "--out", "out"]), 2, "dt"),
        (P, v(&["dup-key.toml", "--out", "out"]), 2, "fps"),
        (P, v(&["fudge0.toml", "--out", "out"]), 2, "fudge"),
        (P, v(&["mass-neg.toml", "--out", "out"]), 2, "mass"),
        (P, v(&["octaves.toml", "--out", "out"]), 2, "octaves"),
        // particles: output paths only from --out; names are plain stems.
        (
            P,
            v(&["name-dotdot.toml", "--out", "out"]),
            2,
            "plain file stem",
        ),
        (
            P,
            v(&["name-abs.toml", "--out", "out", "--format", "gif"]),
            2,
            "plain file stem",
        ),
        (P, v(&["name-long.toml", "--out", "out"]), 2, "64"),
        (P, v(&["name-empty.toml", "--out", "out"]), 2, "name"),
        (P, v(&["name-newline.toml", "--out", "out"]), 2, "a\\nb"),
        // particles: all-or-nothing output.
        (
            P,
            v(&["s.toml", "--out", "out", "--dump", "/proc/x.csv"]),
            2,
            "/proc/x.csv",
        ),
        (
            P,
            v(&["s.toml", "--out", "out", "--dump", "out/adir"]),
            2,
            "directory",
        ),
        (P, v(&["s.toml", "--out", "out/blocked"]), 2, "s_0004.svg"),
        (
            P,
            v(&["s.toml", "--out", "out/file.txt"]),
            2,
            "not a directory",
        ),
        (
            P,
            v(&["s.toml", "--out", "out/blocked", "--format", "png"]),
            2,
            "s_0004.png",
        ),
        // particles: a run that fails exits 1 and writes nothing.
        (
            P,
            v(&["blows-up.toml", "--out", "out", "--dump", "out/d.csv"]),
            1,
            "non-finite",
        ),
    ]
}

#[test]
fn hostile_invocations_fail_cleanly_and_change_nothing() {
    let dir = fixture();
    let table = cases();
    assert!(table.len() >= 60, "{} cases", table.len());
    let mut problems = Vec::new();
    for (bin, args, code, needle) in &table {
        let before = snapshot(dir.path());
        let r = run_in(*bin, args, dir.path());
        let after = snapshot(dir.path());
        let what = format!("{bin:?} {args:?}");
        if r.code.is_none() {
            problems.push(format!("{what}: hang (killed after {:.0} s)", r.secs));
            continue;
        }
        if r.code != Some(*code) {
            problems.push(format!(
                "{what}: exit {:?}, want {code}: {}",
                r.code, r.stderr
            ));
        }
        if !r.stdout.is_empty() {
            problems.push(format!(
                "{what}: stdout not empty: {}",
                String::from_utf8_lossy(&r.stdout)
            ));
        }
        let lines: Vec<&str> = r.stderr.lines().collect();
        if lines.len() != 1 || !lines[0].starts_with("error: ") {
            problems.push(format!(
                "{what}: stderr is not one `error:` line: {:?}",
                r.stderr
            ));
        } else if !lines[0].contains(needle) {
            problems.push(format!("{what}: `{}` does not name `{needle}`", lines[0]));
        }
        if before != after {
            let changed: Vec<String> = after
                .iter()
                .filter(|e| !before.contains(e))
                .chain(before.iter().filter(|e| !after.contains(e)))
                .map(|(p, _)| p.display().to_string())
                .collect();
            problems.push(format!("{what}: the folder changed: {changed:?}"));
        }
    }
    assert!(
        !Path::new("/tmp/stepwise-abs.gif").exists(),
        "an absolute scene name wrote outside --out"
    );
    assert!(
        problems.is_empty(),
        "{} of {} cases:\n{}",
        problems.len(),
        table.len(),
        problems.join("\n")
    );
}

#[test]
fn a_closed_pipe_ends_quietly() {
    for (bin, args) in [
        (
            Bin::Plot,
            vec![
                "simulate",
                "--scheme",
                "rk4",
                "--problem",
                "decay",
                "--frames",
                "1000",
            ],
        ),
        (Bin::Plot, vec!["info", "--scheme", "all"]),
        (Bin::Particles, vec!["--list-effects"]),
    ] {
        let mut child = Command::new(bin.path())
            .args(&args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // `| head -0`: the reader is gone before anything is written.
        drop(child.stdout.take());
        let mut err = String::new();
        child
            .stderr
            .take()
            .unwrap()
            .read_to_string(&mut err)
            .unwrap();
        let status = child.wait().unwrap();
        assert!(status.success(), "{args:?}: {status} {err}");
        assert!(err.is_empty(), "{args:?}: {err}");
    }
}

#[test]
fn concurrent_runs_into_one_folder_all_succeed() {
    let dir = fixture();
    let d = dir.path().to_path_buf();
    let runs: Vec<_> = (0..4)
        .map(|k| {
            let d = d.clone();
            std::thread::spawn(move || {
                let (bin, args) = if k % 2 == 0 {
                    (
                        Bin::Plot,
                        vec![
                            "region",
                            "--scheme",
                            "rk4",
                            "--resolution",
                            "40",
                            "-o",
                            "out/sub/r.svg",
                        ],
                    )
                } else {
                    (
                        Bin::Particles,
                        vec!["s.toml", "--out", "out/sub", "--frames", "3"],
                    )
                };
                let args: Vec<String> = args.iter().map(|s| s.to_string()).collect();
                run_in(bin, &args, &d)
            })
        })
        .collect();
    for r in runs {
        let r = r.join().unwrap();
        assert_eq!(r.code, Some(0), "{}", r.stderr);
    }
    let mut names: Vec<String> = std::fs::read_dir(d.join("out/sub"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        ["r.svg", "s_0001.svg", "s_0002.svg", "s_0003.svg"],
        "no staging folder left"
    );
    let leftovers: Vec<_> = snapshot(&d)
        .into_iter()
        .filter(|(p, _)| p.to_string_lossy().contains(".stepwise-"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

#[test]
fn a_successful_run_replaces_frames_and_prints_its_summary() {
    let dir = fixture();
    let r = run_in(
        Bin::Particles,
        &["s.toml", "--out", "out", "--dump", "out/s.csv"].map(String::from),
        dir.path(),
    );
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(String::from_utf8_lossy(&r.stdout).starts_with("s: 6 frames"));
    assert_ne!(
        std::fs::read(dir.path().join("out/s_0001.svg")).unwrap(),
        b"old frame 1"
    );
    for k in 1..=6 {
        assert!(dir.path().join(format!("out/s_{k:04}.svg")).is_file());
    }
    assert!(dir.path().join("out/s.csv").is_file());
    assert_eq!(
        std::fs::read(dir.path().join("out/old.svg")).unwrap(),
        b"<svg>old</svg>"
    );
    // Without --out: nothing written, and stderr says how to write frames.
    let before = snapshot(dir.path());
    let r = run_in(Bin::Particles, &["s.toml".to_string()], dir.path());
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(
        r.stderr.contains("no frames are written") && r.stderr.contains("--out DIR"),
        "{}",
        r.stderr
    );
    assert_eq!(snapshot(dir.path()), before);
}

#[test]
fn fractions_are_accepted_wherever_a_time_is_given() {
    let dir = fixture();
    std::fs::write(
        dir.path().join("frac.toml"),
        "[scene]\nframes = 2\ndt = \"1/96\"\n[[emitter]]\nrate = 1\nperiod = \"1/48\"\nstart = \"1/96\"\nlifetime = { mean = \"1/2\" }\nshape = { kind = \"point\", center = [0, 0, 0] }\n",
    )
    .unwrap();
    let r = run_in(Bin::Particles, &["frac.toml".to_string()], dir.path());
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    // Δt = 1/96 s at 24 fps: 4 substeps per frame.
    let out = String::from_utf8_lossy(&r.stdout).into_owned();
    assert!(out.contains("4 substep(s) per frame"), "{out}");
    let r = run_in(
        Bin::Particles,
        &["frac.toml", "--fps", "1/12", "--dt", "frame"].map(String::from),
        dir.path(),
    );
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(String::from_utf8_lossy(&r.stdout).contains("at 0.08333333333333333 fps"));
    let r = run_in(
        Bin::Plot,
        &[
            "simulate",
            "--scheme",
            "rk4",
            "--problem",
            "decay",
            "--dt",
            "1/100",
            "--t-end",
            "1/2",
            "--frames",
            "5",
            "--json",
        ]
        .map(String::from),
        dir.path(),
    );
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let v: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert_eq!(
        v["frames"].as_array().unwrap().last().unwrap()["t"].as_f64(),
        Some(0.5)
    );
}

#[test]
fn a_scene_without_any_table_runs_on_defaults() {
    let dir = fixture();
    std::fs::write(dir.path().join("empty.toml"), "").unwrap();
    let r = run_in(Bin::Particles, &["empty.toml".to_string()], dir.path());
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(String::from_utf8_lossy(&r.stdout).starts_with("empty: 48 frames at 24 fps"));
}

#[test]
fn the_particle_budget_bounds_real_runs_from_above() {
    use stepwise::particles::{Scene, simulate};
    for entry in std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes")).unwrap() {
        let path = entry.unwrap().path();
        let scene = Scene::load(&path).unwrap();
        let frames = scene.scene.frames;
        let budget = scene.budget(frames).unwrap();
        let (mut world, _) = scene.build(None, None).unwrap();
        let sim = simulate(&mut world, frames, false).unwrap();
        let peak = sim.frames.iter().map(|f| f.len() as u64).max().unwrap_or(0);
        let total: u64 = sim.frames.iter().map(|f| f.len() as u64).sum();
        assert!(
            peak <= budget.peak_live,
            "{}: {peak} > {}",
            path.display(),
            budget.peak_live
        );
        assert!(
            total <= budget.particle_frames,
            "{}: {total} > {}",
            path.display(),
            budget.particle_frames
        );
        // The bound is an upper bound, not a wild one: within 20× of the real count.
        assert!(
            budget.particle_frames <= 20 * total.max(10),
            "{}: bound {} for {total}",
            path.display(),
            budget.particle_frames
        );
    }
}
