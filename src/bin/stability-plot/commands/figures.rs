//! `stability-plot figures` (and no arguments): the whole lecture figure set.

use super::Failure;
use crate::cli::FiguresArgs;

pub fn run(args: FiguresArgs) -> Result<(), Failure> {
    let paths = stepwise::plot::write_all(&args.out)?;
    println!("wrote {} figures into {}", paths.len(), args.out.display());
    Ok(())
}
