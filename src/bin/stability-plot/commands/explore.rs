//! `stability-plot explore`: the interactive stability explorer as one self-contained HTML page,
//! the book's explorer files, or the data as JSON.

use super::{Failure, print_text};
pub use crate::cli::ExploreArgs;

pub fn run(args: ExploreArgs) -> Result<(), Failure> {
    use stepwise::explore::{data_json, explorer_data, page};
    if args.json {
        let data = explorer_data().map_err(|e| Failure::Run(e.to_string()))?;
        return print_text(&format!("{}\n", data_json(&data)?));
    }
    if let Some(dir) = args.book {
        if dir.exists() && !dir.is_dir() {
            return Err(Failure::Usage(format!(
                "--book {}: not a folder",
                dir.display()
            )));
        }
        let files = page::book_files(&explorer_data().map_err(|e| Failure::Run(e.to_string()))?)?;
        for (name, contents) in &files {
            // All files or none, when the command succeeds (the folder is created then).
            super::write_on_success(&dir.join(name), contents)?;
        }
        println!(
            "wrote {} explorer files into {}",
            files.len(),
            dir.display()
        );
        return Ok(());
    }
    stepwise::plot::check_writable(&args.output)?;
    let data = explorer_data().map_err(|e| Failure::Run(e.to_string()))?;
    let html = page::standalone_html(&data)?;
    stepwise::plot::write_atomic(&args.output, &html)?;
    println!("wrote {}", args.output.display());
    Ok(())
}
