//! `stability-plot simulate`: a built-in problem stepped frame by frame
//! ([`stepwise::study::simulation`] runs it and writes the table and the JSON).

use super::{Failure, print_json, print_text};
use crate::cli::SimulateArgs;
use stepwise::study::simulation::{Simulation, SimulationRequest};

pub fn run(args: SimulateArgs) -> Result<(), Failure> {
    let request = SimulationRequest {
        tableau: args.tableau,
        scheme: args.scheme,
        problem: args.problem,
        dt: args.dt,
        rtol: args.rtol,
        atol: args.atol,
        t_end: args.t_end,
        frames: args.frames,
        fudge: args.fudge,
        line_search: !args.no_line_search,
        semi_implicit: args.semi_implicit,
    };
    let run = Simulation::new(&request)
        .and_then(Simulation::run)
        .map_err(|e| {
            if e.is_bad_input() {
                Failure::Usage(e.to_string())
            } else {
                Failure::Run(e.to_string())
            }
        })?;
    for w in &run.warnings {
        eprintln!("warning: {w}");
    }
    if args.json {
        print_json(&run.report())
    } else {
        print_text(&run.text())
    }
}
