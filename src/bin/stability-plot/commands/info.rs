//! `stability-plot info`: the analysis of each scheme, as a table or JSON.

use super::{Failure, fmt_limit, fmt_num, print_json, resolve_schemes};
use crate::cli::InfoArgs;
use stepwise::analysis::oscillator::{DAMPING_RATIOS, SplittingAnalysis, analyze_splitting};
use stepwise::analysis::{Analysis, analyze_all};
use stepwise::numbers::{format_polynomial, parse_exact};

pub fn run(args: InfoArgs) -> Result<(), Failure> {
    if !(args.fudge > 0.0 && args.fudge <= 1.0) {
        return Err(stepwise::error::AnalysisError::BadFudge(args.fudge).into());
    }
    let (splittings, rk_args) = super::split_off_splitting(&args.schemes);
    let schemes =
        if splittings.is_empty() || !rk_args.schemes.is_empty() || !rk_args.tableaux.is_empty() {
            resolve_schemes(&rk_args, splittings.is_empty())?
        } else {
            Vec::new()
        };
    let analyses = analyze_all(&schemes, &args.eigenvalues, args.fudge, args.embedded)?;
    if !splittings.is_empty() && !args.eigenvalues.is_empty() {
        return Err(Failure::Usage(
            "--eigenvalue applies to Runge–Kutta schemes; a splitting scheme's stability \
             interval is on ωΔt for the oscillator x'' = −ω²x (printed without --eigenvalue)"
                .into(),
        ));
    }
    let split: Vec<SplittingAnalysis> = splittings.iter().map(analyze_splitting).collect();
    for w in analyses
        .iter()
        .flat_map(|a| &a.warnings)
        .chain(split.iter().flat_map(|a| &a.warnings))
    {
        eprintln!("warning: {w}");
    }
    if args.json {
        #[derive(serde::Serialize)]
        #[serde(untagged)]
        enum Any<'a> {
            Rk(&'a Analysis),
            Splitting(&'a SplittingAnalysis),
        }
        let all: Vec<Any> = analyses
            .iter()
            .map(Any::Rk)
            .chain(split.iter().map(Any::Splitting))
            .collect();
        return print_json(&all);
    }
    // the embedded methods as rows of their own, after their pair
    let rows: Vec<Analysis> = analyses
        .iter()
        .flat_map(|a| {
            let inner = a.embedded.as_ref().and_then(|e| e.analysis.as_deref());
            std::iter::once(a.clone()).chain(inner.cloned())
        })
        .collect();
    let mut text = String::new();
    if !rows.is_empty() {
        text.push_str(&table(&rows));
    }
    if !split.is_empty() {
        text.push_str(&splitting_table(&split));
    }
    super::print_text(&text)
}

/// The splitting schemes' analysis on the oscillator.
fn splitting_table(analyses: &[SplittingAnalysis]) -> String {
    let mut header = vec![
        "scheme".to_string(),
        "pairs".into(),
        "evals".into(),
        "p".into(),
        "ωΔt bound".into(),
    ];
    header.extend(
        DAMPING_RATIOS
            .iter()
            .map(|z| format!("γ/ω={}", fmt_num(*z))),
    );
    let mut rows = vec![header];
    for a in analyses {
        let mut r = vec![
            a.id.clone(),
            a.drift.len().to_string(),
            a.evaluations_per_step.to_string(),
            a.order.to_string(),
            fmt_limit(a.stability_bound),
        ];
        r.extend(a.damped.iter().map(|d| fmt_limit(d.omega_dt)));
        rows.push(r);
    }
    let mut out = super::align(&rows);
    out.push_str(
        "\nsplitting methods for x' = v, v' = a(x, v, t), analysed on the oscillator x'' = −ω²x − γx':\n\
         one step multiplies (ωx, v) by the 2×2 amplification matrix M(ωΔt, γΔt);\n\
         ωΔt bound: |tr M| < 2 (eigenvalues on the unit circle) for 0 < ωΔt < bound, undamped;\n\
         γ/ω=…: the largest ωΔt with spectral radius ≤ 1 at that damping ratio;\n\
         evals: force evaluations per step (a force of the positions alone); p: order on the oscillator.\n\n",
    );
    for a in analyses {
        let cs: Vec<f64> = a.trace_polynomial.clone();
        out.push_str(&format!(
            "{}: tr M(w) = {}, w = ωΔt; drift c = [{}], kick d = [{}]\n",
            a.id,
            poly_string(&cs).replace('z', "w"),
            a.drift
                .iter()
                .map(|v| fmt_num(*v))
                .collect::<Vec<_>>()
                .join(", "),
            a.kick
                .iter()
                .map(|v| fmt_num(*v))
                .collect::<Vec<_>>()
                .join(", "),
        ));
    }
    out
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
    let mut out = super::align(&rows);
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
