//! `stability-plot blowup`: the lecture's dx/dt = −x demo.

use super::{Failure, fmt_num, print_json};
use crate::cli::BlowupArgs;
use stepwise::analysis::StabilityFunction;
use stepwise::numbers::format_complex;

pub fn run(args: BlowupArgs) -> Result<(), Failure> {
    let scheme = match &args.tableau {
        Some(path) => stepwise::scheme::from_toml_file(path)?,
        None => stepwise::scheme::by_spec(&args.scheme)?,
    };
    let rows = stepwise::blowup::run(&scheme, args.lambda, args.dt, args.steps)?;
    if rows.len() <= args.steps {
        eprintln!(
            "note: x_n overflows after step {}: the table ends at the last finite value",
            rows.len() - 1
        );
    }
    if args.json {
        return print_json(&rows);
    }
    let r = StabilityFunction::from_tableau(scheme.tableau()).amplification(args.lambda * args.dt);
    let mut out = format!(
        "{} on dx/dt = λx, λ = {}, Δt = {}, x(0) = 1; R(λΔt) = {}",
        scheme.name(),
        format_complex(args.lambda),
        args.dt,
        format_complex(r)
    );
    out.push('\n');
    let cells: Vec<[String; 5]> = rows
        .iter()
        .map(|row| {
            [
                row.n.to_string(),
                fmt_num(row.t),
                row.x.to_string(),
                row.exact.to_string(),
                fmt_num(row.error),
            ]
        })
        .collect();
    let header = ["n", "t", "x_n", "exact e^(λt)", "|x_n - exact|"];
    let widths: Vec<usize> = (0..5)
        .map(|c| {
            cells
                .iter()
                .map(|r| r[c].chars().count())
                .chain([header[c].chars().count()])
                .max()
                .unwrap_or(0)
        })
        .collect();
    let line = |cells: &[String]| {
        cells
            .iter()
            .zip(&widths)
            .map(|(c, w)| format!("{c:>w$}"))
            .collect::<Vec<_>>()
            .join("  ")
    };
    out.push_str(&line(&header.map(String::from)));
    out.push('\n');
    for c in &cells {
        out.push_str(&line(c));
        out.push('\n');
    }
    super::print_text(&out)
}
