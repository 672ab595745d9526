//! `stability-plot explore`: the interactive stability explorer as one self-contained HTML page,
//! the book's explorer files, or the data as JSON.

use super::{Failure, print_text};
use clap::Args;
use std::path::PathBuf;

/// Arguments of `explore`.
#[derive(Debug, Args)]
#[command(verbatim_doc_comment)]
/// Examples:
///   stability-plot explore -o explorer.html        # open it in a browser, offline
///   stability-plot explore --book book/src/explorer # the book's data, script and snippets
///   stability-plot explore --json                  # the data: R = P/Q, boundaries, limits
pub struct ExploreArgs {
    /// The HTML file to write (data, script and style inline; no network).
    /// Example: -o explorer.html
    #[arg(
        short = 'o',
        long = "output",
        default_value = "explorer.html",
        value_name = "FILE.html",
        verbatim_doc_comment
    )]
    pub output: PathBuf,
    /// Write the book's explorer files (data.js, explorer.js, explorer.css, one snippet per
    /// chapter) into this folder instead of the page.
    /// Example: --book book/src/explorer
    #[arg(long, value_name = "DIR", verbatim_doc_comment)]
    pub book: Option<PathBuf>,
    /// Print the explorer's data as JSON instead of writing files.
    #[arg(long, conflicts_with = "book")]
    pub json: bool,
}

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
        std::fs::create_dir_all(&dir)
            .map_err(|e| Failure::Usage(format!("--book {}: {e}", dir.display())))?;
        let files = page::book_files(&explorer_data().map_err(|e| Failure::Run(e.to_string()))?)?;
        for (name, contents) in &files {
            stepwise::plot::write_atomic(&dir.join(name), contents)?;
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
