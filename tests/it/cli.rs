//! Drives the binary: outputs of `info` and `blowup`, and every bad input → one line, exit 2.

use crate::common::{run_cli, stderr, stdout};
use serde_json::Value;

#[test]
fn info_json_has_every_key_for_every_scheme() {
    let o = run_cli(&["info", "--scheme", "all", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).expect("stdout is JSON only");
    let arr = v.as_array().unwrap();
    assert_eq!(arr.len(), stepwise::scheme::SchemeId::ALL.len());
    assert_eq!(arr.len(), 16); // the 11 of the lecture and the five embedded pairs
    for obj in arr {
        for key in [
            "id",
            "name",
            "stages",
            "order",
            "explicit",
            "stability_function",
            "real_stability_limit",
            "imag_stability_limit",
            "monotone_limit",
            "threshold_factor",
            "ssp_coefficient",
            "a_stable",
            "l_stable",
        ] {
            assert!(obj.get(key).is_some(), "missing {key} in {obj}");
        }
        assert!(obj["stability_function"]["numerator"].is_array());
        assert!(obj["stability_function"]["denominator"].is_array());
    }
    let be = arr.iter().find(|o| o["id"] == "backward-euler").unwrap();
    assert!(be["real_stability_limit"].is_null(), "unbounded is null");
    assert!(be["imag_stability_limit"].is_null());
    assert_eq!(be["l_stable"], Value::Bool(true));
    let rk4 = arr.iter().find(|o| o["id"] == "rk4").unwrap();
    assert_eq!(
        rk4["stability_function"]["numerator"][4].as_f64(),
        Some(1.0 / 24.0)
    );
}

#[test]
fn info_with_eigenvalues_gives_a_stable_dt_or_says_none() {
    let o = run_cli(&[
        "info",
        "--scheme",
        "forward-euler",
        "--eigenvalue",
        "-10",
        "--fudge",
        "0.5",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    let dt = &v[0]["max_stable_dt"];
    assert_eq!(dt["dt"].as_f64(), Some(0.2));
    assert_eq!(dt["recommended"].as_f64(), Some(0.1));
    let o = run_cli(&["info", "--scheme", "forward-euler", "--eigenvalue", "2.5i"]);
    assert!(o.status.success());
    assert!(stdout(&o).contains("no Δt > 0 is stable"), "{}", stdout(&o));
}

#[test]
fn info_reads_a_tableau_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ralston.toml");
    std::fs::write(
        &path,
        "a = [[0, 0], [\"2/3\", 0]]\nb = [\"1/4\", \"3/4\"]\n",
    )
    .unwrap();
    let o = run_cli(&["info", "--tableau", path.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v[0]["id"], "ralston");
    assert_eq!(v[0]["order"], 2);
    assert_eq!(v[0]["real_stability_limit"].as_f64(), Some(2.0));
}

#[test]
fn blowup_prints_the_lecture_sequence() {
    let o = run_cli(&["blowup"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    let xs: Vec<&str> = out
        .lines()
        .skip(2)
        .map(|l| l.split_whitespace().nth(2).unwrap())
        .collect();
    assert_eq!(xs, ["1", "-10", "100", "-1000", "10000", "-100000"]);
    let o = run_cli(&["blowup", "--json"]);
    let rows: Value = serde_json::from_str(&stdout(&o)).unwrap();
    let xs: Vec<f64> = rows
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["x"].as_f64().unwrap())
        .collect();
    assert_eq!(xs, [1.0, -10.0, 100.0, -1000.0, 10000.0, -100000.0]);
    for r in rows.as_array().unwrap() {
        let (x, exact) = (r["x"].as_f64().unwrap(), r["exact"].as_f64().unwrap());
        assert_eq!(r["t"].as_f64().unwrap(), 11.0 * r["n"].as_f64().unwrap());
        assert!((r["error"].as_f64().unwrap() - (x - exact).abs()).abs() <= 1e-12 * x.abs());
    }
}

#[test]
fn implicit_schemes_stay_bounded_on_the_blowup_input() {
    for (scheme, r) in [("backward-euler", 1.0 / 12.0), ("trapezoid", -4.5 / 6.5)] {
        let o = run_cli(&["blowup", "--scheme", scheme, "--steps", "30", "--json"]);
        assert!(o.status.success(), "{}", stderr(&o));
        let rows: Value = serde_json::from_str(&stdout(&o)).unwrap();
        for row in rows.as_array().unwrap() {
            let n = row["n"].as_f64().unwrap() as i32;
            let x = row["x"].as_f64().unwrap();
            assert!(x.abs() <= 1.0, "{scheme}: |x| grew to {x}");
            // x_n = R(−11)ⁿ with R the scheme's amplification factor.
            let want = f64::powi(r, n);
            assert!(
                (x - want).abs() <= 1e-13 * want.abs().max(1e-300) * (n as f64 + 1.0),
                "{scheme} n={n}: {x} vs {want}"
            );
        }
    }
}

#[test]
fn help_explains_with_examples() {
    for args in [
        vec!["--help"],
        vec!["info", "--help"],
        vec!["blowup", "--help"],
    ] {
        let o = run_cli(&args);
        assert!(o.status.success());
        assert!(stdout(&o).contains("Example"), "{args:?} help has examples");
    }
}

/// Each bad input: exit status 2, a one-line error naming the problem, no panic.
#[test]
fn bad_input_is_one_line_and_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let not_square = write("ns.toml", "a = [[0, 0], [1]]\nb = [0.5, 0.5]\n");
    let wrong_b = write("wb.toml", "a = [[0, 0], [1, 0]]\nb = [1]\n");
    let wrong_c = write("wc.toml", "a = [[0, 0], [1, 0]]\nb = [0.5, 0.5]\nc = [0]\n");
    let malformed = write("bad.toml", "a = [[0, 0],\n[1, 0]]\nb = [0.5, 0.5\n");
    let bad_fraction = write("frac.toml", "a = [[0, 0],\n[\"1/x\", 0]]\nb = [0.5, 0.5]\n");
    let missing = dir.path().join("nope.toml").to_str().unwrap().to_string();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["info", "--scheme", "rk5"], "known: forward-euler"),
        (
            vec!["info", "--scheme", "modified-euler:alpha=1.5"],
            "alpha",
        ),
        (vec!["info", "--scheme", "modified-euler:alpha=0"], "alpha"),
        (vec!["info", "--scheme", "modified-euler:beta=0.5"], "beta"),
        (vec!["info", "--scheme", "rk4:alpha=0.5"], "no parameters"),
        (vec!["info", "--eigenvalue", "nan"], "complex"),
        (vec!["info", "--eigenvalue", "3+"], "complex"),
        (vec!["info", "--eigenvalue", "inf"], "complex"),
        (vec!["info", "--fudge", "1.5"], "fudge"),
        (
            vec!["info", "--fudge", "NaN", "--eigenvalue", "-1"],
            "fudge",
        ),
        (vec!["info", "--tableau", &not_square], "not square"),
        (vec!["info", "--tableau", &wrong_b], "`b` has 1 entries"),
        (vec!["info", "--tableau", &wrong_c], "`c` has 1 entries"),
        (vec!["info", "--tableau", &malformed], "line 3"),
        (vec!["info", "--tableau", &bad_fraction], "line 2"),
        (vec!["info", "--tableau", &missing], "nope.toml"),
        (vec!["blowup", "--dt", "0"], "Δt"),
        (vec!["blowup", "--dt", "-1"], "Δt"),
        (vec!["blowup", "--dt", "nan"], "Δt"),
        (vec!["blowup", "--lambda", "x"], "complex"),
        (vec!["blowup", "--scheme", "euler"], "unknown scheme"),
        (vec!["blowup", "--steps", "100000000"], "steps"),
        (vec!["frobnicate"], "unrecognized"),
        (
            vec!["convergence", "-o", "/nonexistent-dir/c.svg"],
            "nonexistent-dir",
        ),
        (
            vec!["cost", "-o", "/nonexistent-dir/c.svg"],
            "nonexistent-dir",
        ),
    ];
    for (args, needle) in cases {
        let o = run_cli(&args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
        assert!(
            err.contains(needle),
            "{args:?}: `{err}` should mention `{needle}`"
        );
        assert_eq!(
            err.trim_end().lines().count(),
            1,
            "{args:?}: one line, got {err}"
        );
        assert!(stdout(&o).is_empty(), "{args:?}: nothing on stdout");
    }
}
