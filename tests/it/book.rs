//! The book and the figures stay in step: every image the book references exists in `figures/`,
//! and every committed figure is used by the book or the README.

use std::collections::BTreeSet;
use std::path::Path;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// Every `figures/NAME.svg` mentioned in a text.
fn figure_refs(text: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut rest = text;
    while let Some(i) = rest.find("figures/") {
        let tail = &rest[i + "figures/".len()..];
        let end = tail
            .find(|c: char| !(c.is_ascii_alphanumeric() || c == '-' || c == '.' || c == '_'))
            .unwrap_or(tail.len());
        let name = tail[..end].trim_end_matches('.');
        if name.ends_with(".svg") || name.ends_with(".png") || name.ends_with(".gif") {
            out.insert(name.to_string());
        }
        rest = &tail[end..];
    }
    out
}

#[test]
fn book_images_exist_and_every_figure_is_used() {
    let src = root().join("book/src");
    let mut used = BTreeSet::new();
    for entry in std::fs::read_dir(&src).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "md") {
            let text = std::fs::read_to_string(&path).unwrap();
            for name in figure_refs(&text) {
                assert!(
                    root().join("figures").join(&name).is_file(),
                    "{} references missing figures/{name}",
                    path.display()
                );
                used.insert(name);
            }
        }
    }
    used.extend(figure_refs(
        &std::fs::read_to_string(root().join("README.md")).unwrap(),
    ));
    for entry in std::fs::read_dir(root().join("figures")).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        assert!(
            used.contains(&name),
            "figures/{name} is used by neither the book nor the README"
        );
    }
    // The book reads figures through this link, so mdBook copies them into the built book.
    assert!(
        src.join("figures").join("blowup.svg").is_file(),
        "book/src/figures must lead to figures/"
    );
}

#[test]
fn summary_lists_every_chapter_and_lib_rs_tests_each() {
    let summary = std::fs::read_to_string(root().join("book/src/SUMMARY.md")).unwrap();
    let lib = std::fs::read_to_string(root().join("src/lib.rs")).unwrap();
    for entry in std::fs::read_dir(root().join("book/src")).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        if name.ends_with(".md") && name != "SUMMARY.md" {
            assert!(
                summary.contains(&format!("({name})")),
                "SUMMARY.md does not list {name}"
            );
            assert!(
                lib.contains(&format!("book/src/{name}")),
                "src/lib.rs does not doctest {name}"
            );
        }
    }
}
