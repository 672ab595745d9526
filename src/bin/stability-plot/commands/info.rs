//! `stability-plot info`: the analysis of each scheme, as a table or JSON.

use super::{Failure, fmt_limit, fmt_num, print_json, resolve_schemes};
use crate::cli::InfoArgs;
use stepwise::analysis::{Analysis, analyze, analyze_embedded};
use stepwise::numbers::{format_polynomial, parse_exact};

pub fn run(args: InfoArgs) -> Result<(), Failure> {
    if !(args.fudge > 0.0 && args.fudge <= 1.0) {
        return Err(stepwise::error::AnalysisError::BadFudge(args.fudge).into());
    }
    let schemes = resolve_schemes(&args.schemes, true)?;
    let analyses = schemes
        .iter()
        .map(|s| {
            if args.embedded {
                analyze_embedded(s, &args.eigenvalues, args.fudge)
            } else {
                analyze(s, &args.eigenvalues, args.fudge)
            }
        })
        .collect::<Result<Vec<_>, _>>()?;
    for a in &analyses {
        for w in &a.warnings {
            eprintln!("warning: {w}");
        }
    }
    if args.json {
        return print_json(&analyses);
    }
    // the embedded methods as rows of their own, after their pair
    let rows: Vec<Analysis> = analyses
        .iter()
        .flat_map(|a| {
            let inner = a.embedded.as_ref().and_then(|e| e.analysis.as_deref());
            std::iter::once(a.clone()).chain(inner.cloned())
        })
        .collect();
    super::print_text(&table(&rows))
}

/// The pair line of a scheme with embedded weights: b̂'s order, the estimate's, FSAL.
fn embedded_line(a: &Analysis) -> Option<String> {
    let e = a.embedded.as_ref()?;
    let declared = match e.nominal_order {
        Some(p) => format!(" (declared {p})"),
        None => String::new(),
    };
    let fsal = if e.fsal {
        format!(
            "; FSAL: {} v-evaluations per accepted step",
            a.evaluations_per_step
        )
    } else {
        String::new()
    };
    Some(format!(
        "{}: embedded b̂ of order {}{declared} from the order conditions, error estimate of order {} (controller exponent 1/{}){fsal}\n",
        a.id,
        e.order,
        e.estimate_order,
        e.estimate_order + 1
    ))
}

/// Longest exact coefficient the table prints; longer ones (decimals read exactly) are shown
/// as decimals, and stay exact in `--json`.
const MAX_EXACT_CELL: usize = 24;

/// The exact polynomial when the analysis has it (and it is short), else the decimals.
fn poly_text(exact: Option<&Vec<String>>, float: &[f64]) -> String {
    let exact = exact.filter(|cs| cs.iter().all(|c| c.len() <= MAX_EXACT_CELL));
    let parsed = exact.and_then(|cs| {
        cs.iter()
            .map(|c| parse_exact(c).ok())
            .collect::<Option<Vec<_>>>()
    });
    match parsed {
        Some(cs) => format_polynomial(&cs, "z"),
        None => poly_string(float),
    }
}

fn poly_string(c: &[f64]) -> String {
    let mut out = String::new();
    for (k, &v) in c.iter().enumerate() {
        if v == 0.0 && k > 0 {
            continue;
        }
        let mag = fmt_num(v.abs());
        let coef = if v.abs() == 1.0 {
            String::new()
        } else {
            format!("{mag} ")
        };
        let term = match k {
            0 => mag,
            1 => format!("{coef}z"),
            _ => format!("{coef}z^{k}"),
        };
        if out.is_empty() {
            out = if v < 0.0 { format!("-{term}") } else { term };
        } else {
            out.push_str(if v < 0.0 { " - " } else { " + " });
            out.push_str(&term);
        }
    }
    out
}

fn table(analyses: &[Analysis]) -> String {
    let header = [
        "scheme",
        "s",
        "p",
        "kind",
        "real",
        "imag",
        "monotone",
        "threshold",
        "ssp",
        "A",
        "L",
    ];
    let mut rows: Vec<Vec<String>> = vec![header.iter().map(|s| s.to_string()).collect()];
    let yes = |b: bool| if b { "yes" } else { "no" }.to_string();
    for a in analyses {
        rows.push(vec![
            a.id.clone(),
            a.stages.to_string(),
            a.order.to_string(),
            if a.explicit { "explicit" } else { "implicit" }.to_string(),
            fmt_limit(a.real_stability_limit),
            fmt_limit(a.imag_stability_limit),
            fmt_limit(a.monotone_limit),
            fmt_limit(a.threshold_factor),
            fmt_limit(a.ssp_coefficient),
            yes(a.a_stable),
            yes(a.l_stable),
        ]);
    }
    let widths: Vec<usize> = (0..header.len())
        .map(|c| rows.iter().map(|r| r[c].chars().count()).max().unwrap_or(0))
        .collect();
    let mut out = String::new();
    for (i, r) in rows.iter().enumerate() {
        let line: Vec<String> = r
            .iter()
            .zip(&widths)
            .enumerate()
            .map(|(c, (cell, w))| {
                let pad = w - cell.chars().count();
                if c == 0 {
                    format!("{cell}{}", " ".repeat(pad))
                } else {
                    format!("{}{cell}", " ".repeat(pad))
                }
            })
            .collect();
        out.push_str(line.join("  ").trim_end());
        out.push('\n');
        if i == 0 {
            out.push_str(&"-".repeat(widths.iter().sum::<usize>() + 2 * (widths.len() - 1)));
            out.push('\n');
        }
    }
    out.push_str(
        "\nreal/imag: stability interval on each axis (|R| <= 1); monotone: 0 <= R <= 1 on [-r, 0];\n\
         threshold: absolute monotonicity radius of R; ssp: SSP coefficient of the method.\n\n",
    );
    for a in analyses {
        let sf = &a.stability_function;
        let num = poly_text(sf.numerator_exact.as_ref(), &sf.numerator);
        let den = poly_text(sf.denominator_exact.as_ref(), &sf.denominator);
        let wrap = |p: String| {
            if p.contains(' ') { format!("({p})") } else { p }
        };
        if den == "1" {
            out.push_str(&format!("{}: R(z) = {num}\n", a.id));
        } else {
            out.push_str(&format!("{}: R(z) = {} / {}\n", a.id, wrap(num), wrap(den)));
        }
        if let Some(line) = embedded_line(a) {
            out.push_str(&line);
        }
        if let Some(dt) = &a.max_stable_dt {
            let grows = if dt.exact_solution_grows {
                "; the exact solution grows"
            } else {
                ""
            };
            let msg = match (dt.stable, dt.dt, dt.recommended) {
                (false, _, _) if dt.stable_from.is_some() => {
                    let from = fmt_num(dt.stable_from.unwrap_or_default());
                    format!(
                        "|R| <= 1 only for Δt >= {from}; no Δt in (0, {from}) is stable (λ = {}){grows}",
                        dt.limiting_eigenvalue.as_deref().unwrap_or("?")
                    )
                }
                (false, _, _) => format!(
                    "no Δt > 0 is stable: λ = {} leaves the stability region at once; try a scheme stable there{grows}",
                    dt.limiting_eigenvalue.as_deref().unwrap_or("?")
                ),
                (true, Some(max), Some(rec)) => {
                    format!(
                        "largest stable Δt = {} (set by λ = {}); recommended Δt = {} (fudge {})",
                        fmt_num(max),
                        dt.limiting_eigenvalue.as_deref().unwrap_or("?"),
                        fmt_num(rec),
                        dt.fudge
                    ) + grows
                }
                _ => "every Δt > 0 is stable for these eigenvalues".to_string(),
            };
            out.push_str(&format!("    λ = {}: {msg}\n", dt.eigenvalues.join(", ")));
        }
    }
    out
}
