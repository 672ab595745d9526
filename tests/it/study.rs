//! Accuracy and cost studies: observed orders against the nominal ones on every smooth problem,
//! user tableaux, the fit's detection of pre-asymptotic and round-off levels, work-precision
//! counters, and the `convergence` / `cost` commands (JSON shapes, bad input).

use stepwise::study::convergence::{ConvergenceStudy, smooth_cases};

/// The issue: observed orders within ±0.1 of nominal.
const ORDER_TOL: f64 = 0.1;

#[test]
fn observed_orders_match_nominal_on_every_smooth_problem() {
    let study = ConvergenceStudy::default();
    let mut bad = Vec::new();
    for case in smooth_cases() {
        for scheme in stepwise::scheme::catalogue() {
            let c = study.run(&scheme, &case).unwrap();
            let nominal = scheme.nominal_order().unwrap() as f64;
            let q: Vec<String> = c.local_orders().iter().map(|q| format!("{q:.2}")).collect();
            let cls: Vec<&str> = c.levels.iter().map(|l| &l.class.as_str()[..2]).collect();
            match c.observed_order() {
                Ok(p) if (p - nominal).abs() <= ORDER_TOL => {
                    eprintln!("ok  {:>18} {:>16} {p:.3} {q:?} {cls:?}", c.id, c.problem)
                }
                other => {
                    eprintln!("BAD {:>18} {:>16} {other:?} {q:?} {cls:?}", c.id, c.problem);
                    bad.push(format!("{} on {}: {other:?}", c.id, c.problem));
                }
            }
        }
    }
    assert!(bad.is_empty(), "{bad:#?}");
}
