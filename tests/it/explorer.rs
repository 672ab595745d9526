//! The interactive explorer: its data against the library (and closed forms), the committed book
//! files against a regeneration, the `explore` command, and the pages in headless Chromium
//! (synthetic pointer and keyboard input, |R| printed by the page against the library).

use crate::common::{LIMIT_RTOL, assert_rel, run_cli, stderr, stdout};
use num_complex::Complex64;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};
use stepwise::analysis::{
    Limit, StabilityFunction, imag_stability_limit, monotone_limit, real_stability_limit,
};
use stepwise::explore::{ExplorerData, SchemeData, explorer_data, page};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn data() -> ExplorerData {
    explorer_data().unwrap()
}

fn limit_eq(a: Limit, b: Limit) {
    match (a, b) {
        (Limit::Finite(x), Limit::Finite(y)) => assert_rel(x, y, LIMIT_RTOL),
        (Limit::Unbounded, Limit::Unbounded) => {}
        _ => panic!("{a:?} vs {b:?}"),
    }
}

/// |R(z)| of a scheme spec (an explorer id is a catalogue spec), from the library.
fn library_abs(spec: &str, z: Complex64) -> f64 {
    let s = stepwise::scheme::by_spec(spec).unwrap();
    StabilityFunction::from_tableau(s.tableau())
        .amplification(z)
        .norm()
}

#[test]
fn book_explorer_files_are_fresh() {
    let dir = root().join("book/src/explorer");
    let files = page::book_files(&data()).unwrap();
    let hint = "run `cargo run --release --bin stability-plot` (the default figure command)";
    for (name, fresh) in &files {
        let old = std::fs::read_to_string(dir.join(name))
            .unwrap_or_else(|_| panic!("book/src/explorer/{name} is missing: {hint}"));
        assert!(old == *fresh, "book/src/explorer/{name} is stale: {hint}");
    }
    let mut on_disk: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    on_disk.sort();
    let mut expected: Vec<String> = files.iter().map(|(n, _)| n.clone()).collect();
    expected.sort();
    assert_eq!(on_disk, expected, "stray files in book/src/explorer");
    // Each chapter includes its snippet.
    for (chapter, _) in page::book_widgets() {
        let md = std::fs::read_to_string(root().join(format!("book/src/{chapter}.md"))).unwrap();
        assert!(
            md.contains(&format!("{{{{#include explorer/{chapter}.html}}}}")),
            "{chapter}.md does not include its explorer"
        );
    }
}

fn check_scheme(d: &SchemeData, spec: &str) {
    let s = stepwise::scheme::by_spec(spec).unwrap();
    let r = StabilityFunction::from_tableau(s.tableau());
    assert_eq!(d.id, s.id());
    assert_eq!(d.numerator, r.numerator().coeffs());
    assert_eq!(d.denominator, r.denominator().coeffs());
    limit_eq(d.real_stability_limit, real_stability_limit(&r));
    limit_eq(d.imag_stability_limit, imag_stability_limit(&r));
    limit_eq(d.monotone_limit, monotone_limit(&r));
    // Boundary points lie on |R| = 1 up to their 6-decimal rounding (|Δz| ≤ 0.71e-6).
    let mut n = 0;
    for curve in &d.boundary {
        for &[re, im] in curve {
            let z = Complex64::new(re, im);
            let h = 1e-7;
            let slope = ((r.amplification(z + h).norm() - r.amplification(z - h).norm())
                / (2.0 * h))
                .hypot(
                    (r.amplification(z + Complex64::new(0.0, h)).norm()
                        - r.amplification(z - Complex64::new(0.0, h)).norm())
                        / (2.0 * h),
                );
            let off = (r.amplification(z).norm() - 1.0).abs();
            assert!(
                off <= 0.75e-6 * slope + 1e-11,
                "{spec}: |R({z})| − 1 = {off:e} (slope {slope})"
            );
            n += 1;
        }
    }
    // Every scheme but the A-stable ones with |R| = 1 on the whole imaginary axis has a curve
    // of real length in the box; the trapezoid's is the axis itself (two points).
    assert!(n >= 2, "{spec}: {n} boundary points");
    assert!(!d.rings.is_empty(), "{spec}: nothing stable in the box");
}

#[test]
fn data_is_the_library_analysis() {
    let d = data();
    let ids: Vec<&str> = d.schemes.iter().map(|s| s.id.as_str()).collect();
    let catalogue: Vec<String> = stepwise::scheme::catalogue()
        .iter()
        .map(|s| s.id().to_string())
        .filter(|id| id != "modified-euler")
        .collect();
    assert_eq!(ids, catalogue);
    for s in &d.schemes {
        check_scheme(s, &s.id);
    }
    // Forward Euler's boundary is the circle |z + 1| = 1 (to the rounding).
    let fe = &d.schemes[0];
    let pts: Vec<[f64; 2]> = fe.boundary.iter().flatten().copied().collect();
    assert!(pts.len() > 40, "{} points", pts.len());
    for [re, im] in pts {
        assert!(((Complex64::new(re, im) + 1.0).norm() - 1.0).abs() < 1e-6);
    }
    // The JSON keeps every coefficient exactly (the page evaluates R from these).
    let json: Value = serde_json::from_str(&stepwise::explore::data_json(&d).unwrap()).unwrap();
    let rk4 = json["schemes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["id"] == "rk4")
        .unwrap();
    let coeffs: Vec<f64> = rk4["numerator"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(coeffs, [1.0, 1.0, 0.5, 1.0 / 6.0, 1.0 / 24.0]);
    assert!(json["schemes"][6]["real_stability_limit"].is_null()); // backward Euler: unbounded
}

#[test]
fn modified_euler_family_is_the_library_at_every_alpha() {
    // x* = x + αΔt v, x⁺ = x + Δt v(x*): R = 1 + z + αz², affine in α.
    let fam = data().family;
    assert_eq!(fam.range, stepwise::explore::FAMILY_RANGE);
    assert_eq!(fam.default, 2.0 / 3.0);
    assert_eq!(fam.numerator, vec![[1.0, 0.0], [1.0, 0.0], [0.0, 1.0]]);
    assert_eq!(fam.denominator, vec![1.0]);
    for alpha in [0.01, 0.1, 0.125, 0.3, 0.5, 2.0 / 3.0, 0.9, 1.0] {
        let s = stepwise::scheme::modified_euler(alpha).unwrap();
        let r = StabilityFunction::from_tableau(s.tableau());
        let p: Vec<f64> = fam.numerator.iter().map(|c| c[0] + c[1] * alpha).collect();
        assert_eq!(p, r.numerator().coeffs(), "α = {alpha}");
    }
}

/// The closed-form axis limits of R = 1 + z + αz²: on the real axis R = 1 at z = −1/α, and
/// R = −1 has real roots only for α ≤ 1/8 (at α = 1/8 a double root, where R touches −1 and
/// stays stable); on the imaginary axis |R|² = 1 + (α² y² − 2α + 1) y².
fn modified_euler_limits(a: f64) -> (f64, f64) {
    let real = if a >= 0.125 {
        1.0 / a
    } else {
        (1.0 - (1.0 - 8.0 * a).sqrt()) / (2.0 * a)
    };
    let imag = if a >= 0.5 {
        (2.0 * a - 1.0).sqrt() / a
    } else {
        0.0
    };
    (real, imag)
}

#[test]
fn modified_euler_limits_match_their_closed_form() {
    for a in [0.05, 0.1, 0.125, 0.3, 0.5, 0.6, 2.0 / 3.0, 0.9, 1.0] {
        let r =
            StabilityFunction::from_tableau(stepwise::scheme::modified_euler(a).unwrap().tableau());
        let (real, imag) = modified_euler_limits(a);
        assert_rel(real_stability_limit(&r).finite().unwrap(), real, LIMIT_RTOL);
        let got = imag_stability_limit(&r).finite().unwrap();
        assert!(
            (got - imag).abs() <= LIMIT_RTOL * imag.max(1e-300),
            "α={a}: {got} vs {imag}"
        );
    }
}

/// The distance from `p` to the segment `a`–`b`.
fn to_segment(p: Complex64, a: Complex64, b: Complex64) -> f64 {
    let ab = b - a;
    let t = if ab.norm_sqr() > 0.0 {
        (((p - a) * ab.conj()).re / ab.norm_sqr()).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + ab * t)).norm()
}

/// The page's own trace of modified Euler at α = 0.3 (the self-test's `alpha-continuous` step):
/// every point on |R| = 1 by the library's R, the library's boundary within 10⁻³ of the page's
/// segments and back, and the page's axis limits the library's to 1e-9.
fn check_family_trace(name: &str, step: &Value) {
    use stepwise::analysis::region::{Bounds, stability_region};
    let alpha = step["alpha"].as_f64().unwrap();
    assert_eq!(alpha, 0.3, "{name}");
    let fam = &step["family"];
    assert_eq!(fam["id"], "modified-euler:alpha=0.3", "{name}");
    let r = StabilityFunction::from_tableau(
        stepwise::scheme::by_spec("modified-euler:alpha=0.3")
            .unwrap()
            .tableau(),
    );
    let (real, imag) = (
        real_stability_limit(&r).finite().unwrap(),
        imag_stability_limit(&r).finite().unwrap(),
    );
    let js_real = fam["real"].as_f64().unwrap();
    let js_imag = fam["imag"].as_f64().unwrap();
    assert!(
        (js_real - real).abs() <= 1e-9 * real,
        "{name}: real {js_real} vs {real}"
    );
    assert!(
        (js_imag - imag).abs() <= 1e-9,
        "{name}: imag {js_imag} vs {imag}"
    );
    assert_rel(real, modified_euler_limits(0.3).0, LIMIT_RTOL);
    let pts: Vec<Complex64> = fam["boundary"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| Complex64::new(p[0].as_f64().unwrap(), p[1].as_f64().unwrap()))
        .collect();
    assert!(pts.len() > 100, "{name}: {} points", pts.len());
    assert!(
        fam["cells"].as_u64().unwrap() > 100,
        "{name}: no filled cells"
    );
    for z in &pts {
        let off = (r.amplification(*z).norm() - 1.0).abs();
        assert!(off < 1e-10, "{name}: |R({z})| − 1 = {off:e}");
    }
    let segs: Vec<(Complex64, Complex64)> = pts.chunks(2).map(|c| (c[0], c[1])).collect();
    let v = stepwise::explore::VIEW;
    let lib = stability_region(
        |z| r.amplification(z),
        Bounds::new((v.0[0], v.0[1]), (v.1[0], v.1[1])).unwrap(),
        stepwise::explore::RESOLUTION,
    );
    let lib_pts: Vec<Complex64> = lib.boundary.iter().flat_map(|c| c.points.clone()).collect();
    assert!(lib_pts.len() > 100);
    for p in &lib_pts {
        let d = segs
            .iter()
            .map(|(a, b)| to_segment(*p, *a, *b))
            .fold(f64::INFINITY, f64::min);
        assert!(
            d < 1e-3,
            "{name}: library point {p} is {d} from the page's curve"
        );
    }
    let lib_segs: Vec<(Complex64, Complex64)> = lib
        .boundary
        .iter()
        .flat_map(|c| {
            let n = c.points.len();
            let m = if c.closed { n } else { n - 1 };
            (0..m).map(move |k| (c.points[k], c.points[(k + 1) % n]))
        })
        .collect();
    for p in &pts {
        let d = lib_segs
            .iter()
            .map(|(a, b)| to_segment(*p, *a, *b))
            .fold(f64::INFINITY, f64::min);
        assert!(
            d < 1e-3,
            "{name}: page point {p} is {d} from the library's curve"
        );
    }
}

#[test]
fn scene_data_is_the_stiff_drag_scene() {
    // scenes/stiff-drag.toml: k/m = 100 /s drag, 24 fps.
    let d = data();
    let scene = d.scenes.iter().find(|s| s.id == "stiff-drag").unwrap();
    assert_eq!(scene.eigenvalues[scene.limiting], [-100.0, 0.0]);
    assert_rel(scene.frame_dt, 1.0 / 24.0, 1e-15);
    // particle-scenes.md: λΔt leaves Forward Euler's disc once Δt > 2/100 s; Backward Euler and
    // the trapezoid keep |R| ≤ 1 at every Δt.
    let by_id = |id: &str| d.schemes.iter().find(|s| s.id == id).unwrap();
    let lambda = scene.eigenvalues[scene.limiting][0].abs();
    let fe_limit = by_id("forward-euler")
        .real_stability_limit
        .finite()
        .unwrap();
    assert_rel(fe_limit / lambda, 2.0 / 100.0, 1e-15);
    assert!(by_id("backward-euler").a_stable && by_id("trapezoid").a_stable);
    let md = std::fs::read_to_string(root().join("book/src/particle-scenes.md")).unwrap();
    assert!(md.contains("Δt > 2/100 s"));
}

#[test]
fn explore_command_writes_a_self_contained_deterministic_page() {
    let tmp = tempfile::tempdir().unwrap();
    let a = tmp.path().join("a.html");
    let b = tmp.path().join("b.html");
    for p in [&a, &b] {
        let o = run_cli(&["explore", "-o", p.to_str().unwrap()]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(stdout(&o).contains("wrote"));
    }
    let html = std::fs::read_to_string(&a).unwrap();
    assert_eq!(html.as_bytes(), std::fs::read(&b).unwrap().as_slice());
    // Self-contained: no external resource of any kind.
    for needle in ["http://", "https://", "src=", "href=", "@import", "url("] {
        assert!(!html.contains(needle), "the page contains {needle:?}");
    }
    assert!(html.contains(page::SCRIPT) && html.contains(page::STYLE));
    assert!(html.contains("window.STEPWISE_EXPLORER = {"));
    assert!(html.len() < 600_000, "{} bytes", html.len());
    // --json is the same data.
    let o = run_cli(&["explore", "--json"]);
    assert!(o.status.success());
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["family"]["numerator"].as_array().unwrap().len(), 3);
    // --book writes the book's file set.
    let book = tmp.path().join("book-files");
    let o = run_cli(&["explore", "--book", book.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    for (name, contents) in page::book_files(&data()).unwrap() {
        assert!(
            std::fs::read_to_string(book.join(&name)).unwrap() == contents,
            "{name}"
        );
    }
}

#[test]
fn the_default_figure_command_refreshes_the_explorer_files() {
    let bin = env!("CARGO_BIN_EXE_stability-plot");
    let tmp = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(tmp.path().join("book/src")).unwrap();
    let o = Command::new(bin).current_dir(tmp.path()).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("explorer files into book/src/explorer"),
        "{}",
        stdout(&o)
    );
    for (name, contents) in page::book_files(&data()).unwrap() {
        let path = tmp.path().join("book/src/explorer").join(&name);
        assert!(
            std::fs::read_to_string(&path).unwrap() == contents,
            "{name}"
        );
    }
    assert!(tmp.path().join("figures").is_dir());
    // Outside a repository (no book/src) only the figures are written.
    let bare = tempfile::tempdir().unwrap();
    let o = Command::new(bin).current_dir(bare.path()).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!bare.path().join("book").exists());
}

#[test]
fn explore_command_rejects_bad_output_and_keeps_the_old_file() {
    let tmp = tempfile::tempdir().unwrap();
    let missing = tmp.path().join("no/such/dir/x.html");
    let o = run_cli(&["explore", "-o", missing.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_eq!(stderr(&o).trim().lines().count(), 1, "{}", stderr(&o));
    let file = tmp.path().join("f");
    std::fs::write(&file, "keep").unwrap();
    let o = run_cli(&["explore", "--book", file.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("not a folder"), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "keep");
    let o = run_cli(&["explore", "--json", "--book", "x"]);
    assert_eq!(o.status.code(), Some(2));
}

// ---- headless Chromium ---------------------------------------------------------------------

/// The browser: `$STEPWISE_CHROMIUM`, else Debian's `/usr/bin/chromium`.
fn chromium() -> Option<PathBuf> {
    let p = std::env::var_os("STEPWISE_CHROMIUM")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("/usr/bin/chromium"));
    p.is_file().then_some(p)
}

/// Missing tools fail the test under CI (`CI` set, as `.ci/run` does) and skip it otherwise.
fn missing(what: &str) {
    if std::env::var_os("CI").is_some() {
        panic!("{what} is missing (CI is set): .ci/run installs it");
    }
    eprintln!("SKIPPED explorer browser test: {what} is missing (set CI to make this an error)");
}

/// Run a command with a deadline; its output (stdout and stderr go through files, so a large
/// DOM dump cannot fill a pipe while we wait).
fn run_with_deadline(cmd: &mut Command, secs: u64) -> Output {
    let dir = tempfile::tempdir().unwrap();
    let (out_path, err_path) = (dir.path().join("stdout"), dir.path().join("stderr"));
    let mut child = cmd
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&out_path).unwrap())
        .stderr(std::fs::File::create(&err_path).unwrap())
        .spawn()
        .expect("the browser starts");
    let deadline = Instant::now() + Duration::from_secs(secs);
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            panic!(
                "{cmd:?} ran over {secs} s; stderr: {}",
                std::fs::read_to_string(&err_path).unwrap_or_default()
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    Output {
        status,
        stdout: std::fs::read(&out_path).unwrap(),
        stderr: std::fs::read(&err_path).unwrap(),
    }
}

/// A minimal static HTTP server for the built book on 127.0.0.1 (mdBook's pages are meant to
/// be served; file:// blocks some of their requests). Returns the base URL.
fn serve(dir: PathBuf) -> String {
    use std::io::{BufRead, BufReader, Write};
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap();
    std::thread::spawn(move || {
        for stream in listener.incoming() {
            let Ok(mut stream) = stream else { continue };
            let dir = dir.clone();
            std::thread::spawn(move || {
                let mut reader = BufReader::new(stream.try_clone().unwrap());
                let mut request = String::new();
                if reader.read_line(&mut request).is_err() {
                    return;
                }
                let mut line = String::new();
                while reader.read_line(&mut line).is_ok_and(|n| n > 2) {
                    line.clear();
                }
                let path = request.split_whitespace().nth(1).unwrap_or("/");
                let path = path.split(['?', '#']).next().unwrap_or("/");
                let rel = path.trim_start_matches('/');
                let file = dir.join(if rel.is_empty() { "index.html" } else { rel });
                let ok = !rel.contains("..") && file.is_file();
                let body = if ok {
                    std::fs::read(&file).unwrap()
                } else {
                    b"not found".to_vec()
                };
                let kind = match file.extension().and_then(|e| e.to_str()) {
                    Some("html") => "text/html; charset=utf-8",
                    Some("js") => "text/javascript; charset=utf-8",
                    Some("css") => "text/css; charset=utf-8",
                    Some("svg") => "image/svg+xml",
                    Some("png") => "image/png",
                    Some("json") => "application/json",
                    Some("woff2") => "font/woff2",
                    _ => "application/octet-stream",
                };
                let status = if ok { "200 OK" } else { "404 Not Found" };
                let head = format!(
                    "HTTP/1.1 {status}\r\nContent-Type: {kind}\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
                    body.len()
                );
                let _ = stream.write_all(head.as_bytes());
                let _ = stream.write_all(&body);
            });
        }
    });
    format!("http://{addr}")
}

fn headless(exe: &Path, profile: &Path) -> Command {
    let mut c = Command::new(exe);
    c.args([
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
        "--hide-scrollbars",
        "--window-size=1200,1100",
        "--enable-logging=stderr",
        "--v=0",
        "--virtual-time-budget=4000",
    ])
    .arg(format!("--user-data-dir={}", profile.display()));
    c
}

/// The page's self-test result and its console lines.
fn selftest(exe: &Path, page: &str) -> (Value, Vec<String>) {
    let profile = tempfile::tempdir().unwrap();
    let url = format!("{page}#selftest");
    let out = run_with_deadline(
        headless(exe, profile.path()).arg("--dump-dom").arg(&url),
        60,
    );
    let dom = String::from_utf8_lossy(&out.stdout);
    let console: Vec<String> = String::from_utf8_lossy(&out.stderr)
        .lines()
        .filter(|l| l.contains(":CONSOLE"))
        .map(str::to_string)
        .collect();
    let start = dom
        .find(r#"<pre id="stepwise-selftest""#)
        .unwrap_or_else(|| panic!("{url}: no self-test result in the page; console: {console:?}"));
    let body = &dom[start..];
    let body = &body[body.find('>').unwrap() + 1..body.find("</pre>").unwrap()];
    let text = body
        .replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&amp;", "&");
    (serde_json::from_str(&text).unwrap(), console)
}

fn screenshot(exe: &Path, page: &str, png: &Path) {
    let profile = tempfile::tempdir().unwrap();
    let url = format!("{page}#selftest&screenshot");
    let out = run_with_deadline(
        headless(exe, profile.path())
            .arg(format!("--screenshot={}", png.display()))
            .arg(&url),
        60,
    );
    let bytes = std::fs::read(png).unwrap_or_else(|_| {
        panic!(
            "no screenshot of {url}: {}",
            String::from_utf8_lossy(&out.stderr)
        )
    });
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    assert!(
        bytes.len() > 30_000,
        "{} is {} bytes: blank?",
        png.display(),
        bytes.len()
    );
}

fn z_of(step: &Value) -> Complex64 {
    let f = |k: &str| step[k].as_str().unwrap().parse::<f64>().unwrap();
    Complex64::new(f("re"), f("im"))
}

/// Check one page's self-test: no errors, and every printed |R| is the library's at that z.
fn check_selftest(name: &str, result: &Value, console: &[String], scene: bool) {
    assert!(console.is_empty(), "{name}: console output {console:?}");
    assert_eq!(
        result["errors"].as_array().unwrap().len(),
        0,
        "{name}: {result}"
    );
    assert_eq!(result["styled"], true, "{name}: explorer.css not applied");
    let steps = result["steps"].as_array().unwrap();
    let labels: Vec<&str> = steps.iter().map(|s| s["label"].as_str().unwrap()).collect();
    assert_eq!(
        labels,
        [
            "initial",
            "pointer",
            "keyboard",
            "alpha",
            "alpha-continuous",
            "dt",
            "lambda"
        ],
        "{name}"
    );
    let mut checked = 0;
    for step in steps {
        let z = z_of(step);
        let rows = step["rows"].as_array().unwrap();
        assert!(!rows.is_empty(), "{name}: no scheme shown");
        for row in rows {
            let id = row["id"].as_str().unwrap();
            let printed: f64 = row["abs"].as_str().unwrap().parse().unwrap();
            let lib = library_abs(id, z);
            assert!(
                (printed - lib).abs() <= 1e-9 * lib.max(1.0),
                "{name} {}: printed |R| = {printed} for {id} at z = {z}, library {lib}",
                step["label"]
            );
            checked += 1;
        }
    }
    assert!(checked >= 10, "{name}: {checked} values checked");
    let (z0, zp, zk) = (z_of(&steps[0]), z_of(&steps[1]), z_of(&steps[2]));
    // The pointer moved the point to where it was released (to a pixel).
    let target = Complex64::new(
        steps[1]["target"][0].as_f64().unwrap(),
        steps[1]["target"][1].as_f64().unwrap(),
    );
    let pixel = steps[1]["pixel"].as_f64().unwrap();
    assert!(
        (zp - z0).norm() > 20.0 * pixel,
        "{name}: the pointer did not move z"
    );
    assert!(
        (zp - target).norm() < 1.5 * pixel,
        "{name}: {zp} vs {target}"
    );
    assert_eq!(
        steps[2]["focused"], true,
        "{name}: the plane does not take focus"
    );
    // Arrow keys in the widget stay there (mdBook turns the page on Left/Right); other keys
    // (mdBook's `s` for search) still reach the page, and do not move the point.
    assert_eq!(
        steps[2]["reached_document"],
        serde_json::json!(["x"]),
        "{name}"
    );
    assert_eq!(steps[2]["other_keys_moved"], false, "{name}");
    if scene {
        // λ is the scene's; the arrows scale Δt: Left Left Up Shift+Down = 2^(−2/8 + 1/8 − 1/32).
        let dt = |k: usize| steps[k]["dt"].as_str().unwrap().parse::<f64>().unwrap();
        assert_rel(
            dt(2),
            dt(1) * 2f64.powf(-2.0 / 8.0 + 1.0 / 8.0 - 1.0 / 32.0),
            1e-12,
        );
        assert_rel(zk.re, -100.0 * dt(2), 1e-12);
        assert!(zk.im.abs() < 1e-12);
        assert_rel(zp.re, 0.5 * z0.re, 1.5 * pixel / z0.re.abs());
    } else {
        // Left Left Up Shift+Down: Δz = −2h + (1 − 0.1)h i.
        let h = steps[2]["step"].as_f64().unwrap();
        let want = Complex64::new(-2.0 * h, 0.9 * h);
        assert!(
            ((zk - zp) - want).norm() < 1e-12,
            "{name}: Δz = {}",
            zk - zp
        );
    }
    // α moved to 1 (when modified Euler is shown): the row is the α = 1 scheme's.
    let alpha_ids: Vec<&str> = steps[3]["rows"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|r| r["id"].as_str())
        .filter(|id| id.starts_with("modified-euler"))
        .collect();
    assert!(
        alpha_ids.iter().all(|id| *id == "modified-euler:alpha=1"),
        "{name}: {alpha_ids:?}"
    );
    check_family_trace(name, &steps[4]);
    // The Δt slider changed z along its ray.
    let zd = z_of(&steps[5]);
    assert!(
        (zd - zk).norm() > 1e-3,
        "{name}: the Δt slider did not move z"
    );
    assert!((zd.arg() - zk.arg()).abs() < 1e-12, "{name}: Δt changed λ");
    // λ typed in: z = λΔt at the same Δt; a scene's λ cannot be changed.
    let zl = z_of(&steps[6]);
    let dt: f64 = steps[6]["dt"].as_str().unwrap().parse().unwrap();
    if scene {
        assert_eq!(zl, zd, "{name}: the scene's λ was changed");
    } else {
        assert!(
            (zl - Complex64::new(-20.0, 10.0) * dt).norm() < 1e-12,
            "{name}: {zl}"
        );
    }
}

#[test]
fn explorer_works_in_headless_chromium_on_the_page_and_in_the_book() {
    let Some(exe) = chromium() else {
        return missing("chromium (/usr/bin/chromium; apt-get install chromium)");
    };
    let tmp = tempfile::tempdir().unwrap();
    let standalone = tmp.path().join("explorer.html");
    let o = run_cli(&["explore", "-o", standalone.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    // The standalone page is opened as a reader would: straight from the file.
    let mut pages: Vec<(String, String, bool)> = vec![(
        "standalone".into(),
        format!("file://{}", standalone.display()),
        false,
    )];
    // The built book: mdBook must copy the explorer's files next to the chapters.
    let book = tmp.path().join("book");
    match Command::new("mdbook")
        .arg("build")
        .arg(root().join("book"))
        .arg("-d")
        .arg(&book)
        .output()
    {
        Err(_) => missing("mdbook (cargo install mdbook --version 0.4.52 --locked)"),
        Ok(out) => {
            assert!(
                out.status.success(),
                "mdbook build: {}",
                String::from_utf8_lossy(&out.stderr)
            );
            for (name, contents) in page::book_files(&data()).unwrap() {
                if !name.ends_with(".html") {
                    let copied = std::fs::read_to_string(book.join("explorer").join(&name))
                        .unwrap_or_else(|_| panic!("the built book lacks explorer/{name}"));
                    assert!(
                        copied == contents,
                        "the built book's explorer/{name} differs"
                    );
                }
            }
            let base = serve(book.clone());
            for (chapter, widget) in page::book_widgets() {
                let html = book.join(format!("{chapter}.html"));
                let text = std::fs::read_to_string(&html).unwrap();
                assert!(
                    text.contains(&widget.element()),
                    "{chapter}.html lacks the widget"
                );
                let url = format!("{base}/{chapter}.html");
                pages.push((chapter.to_string(), url, widget.scene.is_some()));
            }
        }
    }
    let shots = Path::new(env!("CARGO_TARGET_TMPDIR")).join("explorer");
    std::fs::create_dir_all(&shots).unwrap();
    std::thread::scope(|s| {
        for (name, path, scene) in &pages {
            let (exe, shots) = (&exe, &shots);
            s.spawn(move || {
                let (result, console) = selftest(exe, path);
                check_selftest(name, &result, &console, *scene);
                assert_eq!(result["scene"].is_string(), *scene, "{name}");
                assert_eq!(result["widgets"], 1, "{name}");
                let png = shots.join(format!("{name}.png"));
                screenshot(exe, path, &png);
                eprintln!("explorer screenshot: {}", png.display());
            });
        }
    });
}
