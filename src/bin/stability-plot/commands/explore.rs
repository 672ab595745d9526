//! `stability-plot explore`: the interactive stability explorer as one self-contained HTML page,
//! the book's explorer files, or the data as JSON.

use super::{Failure, print_text};
use crate::cli::ExploreArgs;

pub fn run(args: ExploreArgs) -> Result<(), Failure> {
    use stepwise::explore::{data_json, explorer_data, page};
    if args.json {
        let data = explorer_data().map_err(|e| Failure::Run(e.to_string()))?;
        return print_text(&format!("{}\n", data_json(&data)?));
    }
    if let Some(dir) = args.book {
        return write_book_files(&dir);
    }
    stepwise::plot::check_writable(&args.output)?;
    let data = explorer_data().map_err(|e| Failure::Run(e.to_string()))?;
    let html = page::standalone_html(&data)?;
    stepwise::plot::write_atomic(&args.output, &html)?;
    print_text(&format!("wrote {}\n", args.output.display()))
}

/// The book's explorer files into `dir` (created if missing), all or none.
pub fn write_book_files(dir: &std::path::Path) -> Result<(), Failure> {
    use stepwise::explore::{explorer_data, page};
    if dir.exists() && !dir.is_dir() {
        return Err(Failure::Usage(format!(
            "--book {}: not a folder",
            dir.display()
        )));
    }
    std::fs::create_dir_all(dir)
        .map_err(|e| Failure::Usage(format!("--book {}: {e}", dir.display())))?;
    let files = page::book_files(&explorer_data().map_err(|e| Failure::Run(e.to_string()))?)?;
    let mut out = stepwise::io::Output::new();
    for (name, contents) in &files {
        out.add(&dir.join(name), contents.as_bytes())?;
    }
    out.commit()?;
    print_text(&format!(
        "wrote {} explorer files into {}\n",
        files.len(),
        dir.display()
    ))
}
