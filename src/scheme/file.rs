//! Tableaux from TOML files.
//!
//! ```toml
//! name = "Ralston's RK2"          # optional; the file name is used otherwise
//! order = 2                       # optional nominal order, checked by the analysis
//! a = [[0, 0], ["2/3", 0]]        # rows of A; numbers or exact fractions as strings
//! b = ["1/4", "3/4"]
//! c = [0, "2/3"]                  # optional; default: the row sums of A
//! ```
//!
//! Errors name the file and the line of the offending entry.

use super::{ButcherTableau, Scheme};
use crate::error::SchemeError;
use crate::numbers::parse_fraction;
use serde::Deserialize;
use std::path::Path;
use toml::Spanned;

#[derive(Deserialize)]
#[serde(untagged)]
enum Entry {
    Int(i64),
    Float(f64),
    Text(String),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TableauFile {
    name: Option<String>,
    description: Option<String>,
    order: Option<u32>,
    a: Vec<Vec<Spanned<Entry>>>,
    b: Vec<Spanned<Entry>>,
    c: Option<Vec<Spanned<Entry>>>,
}

/// The most stages a tableau file may have (the analysis and the stepper's work grow as s² to
/// s³; a file this large is still far below [`crate::io::MAX_INPUT_BYTES`]).
pub const MAX_STAGES: usize = 500;

fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

/// Read a scheme from a TOML tableau file; its id is the file stem.
pub fn from_toml_file(path: &Path) -> Result<Scheme, SchemeError> {
    let shown = path.display().to_string();
    let text = crate::io::read_text(path).map_err(|e| SchemeError::File {
        path: shown.clone(),
        message: e.message,
    })?;
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    from_toml_str(&text, &stem).map_err(|e| match e {
        SchemeError::File { message, .. } => SchemeError::File {
            path: shown,
            message,
        },
        other => SchemeError::File {
            path: shown,
            message: other.to_string(),
        },
    })
}

/// Read a scheme from TOML text, with `id` as its id (errors carry `path: <id>`).
pub fn from_toml_str(text: &str, id: &str) -> Result<Scheme, SchemeError> {
    let file_err = |message: String| SchemeError::File {
        path: id.to_string(),
        message,
    };
    let parsed: TableauFile = toml::from_str(text)
        .map_err(|e| file_err(e.to_string().lines().collect::<Vec<_>>().join(" ")))?;
    if parsed.a.len() > MAX_STAGES {
        return Err(file_err(format!(
            "{} stages: at most {MAX_STAGES} are allowed",
            parsed.a.len()
        )));
    }
    let value = |what: String, e: &Spanned<Entry>| -> Result<f64, SchemeError> {
        let line = line_of(text, e.span().start);
        let v = match e.get_ref() {
            Entry::Int(i) => *i as f64,
            Entry::Float(f) => *f,
            Entry::Text(s) => {
                parse_fraction(s).map_err(|err| file_err(format!("line {line}: {what}: {err}")))?
            }
        };
        if v.is_finite() {
            Ok(v)
        } else {
            Err(file_err(format!("line {line}: {what} is not finite ({v})")))
        }
    };
    let a = parsed
        .a
        .iter()
        .enumerate()
        .map(|(i, row)| {
            row.iter()
                .enumerate()
                .map(|(j, e)| value(format!("a[{i}][{j}]"), e))
                .collect()
        })
        .collect::<Result<Vec<Vec<f64>>, _>>()?;
    let b = parsed
        .b
        .iter()
        .enumerate()
        .map(|(i, e)| value(format!("b[{i}]"), e))
        .collect::<Result<Vec<f64>, _>>()?;
    let c = match &parsed.c {
        Some(c) => Some(
            c.iter()
                .enumerate()
                .map(|(i, e)| value(format!("c[{i}]"), e))
                .collect::<Result<Vec<f64>, _>>()?,
        ),
        None => None,
    };
    let tableau = ButcherTableau::new(a, b, c).map_err(|e| file_err(e.to_string()))?;
    let name = parsed.name.unwrap_or_else(|| id.to_string());
    let description = parsed
        .description
        .unwrap_or_else(|| "User tableau loaded from a TOML file".to_string());
    let mut scheme = Scheme::new(id, name, description, tableau);
    if let Some(p) = parsed.order {
        scheme = scheme.with_nominal_order(p);
    }
    Ok(scheme)
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // exact values are intended: fractions, roots at integers
mod tests {
    use super::*;

    #[test]
    fn reads_fractions_and_defaults() {
        let s = from_toml_str(
            "a = [[0, 0], [\"2/3\", 0]]\nb = [\"1/4\", 0.75]\n",
            "ralston",
        )
        .unwrap();
        assert_eq!(s.tableau().c(), &[0.0, 2.0 / 3.0]);
        assert_eq!(s.tableau().b(), &[0.25, 0.75]);
        assert_eq!(s.name(), "ralston");
    }

    #[test]
    fn errors_name_the_line() {
        let e = from_toml_str("a = [[0, 0],\n [\"2/x\", 0]]\nb = [1, 0]\n", "t").unwrap_err();
        assert!(e.to_string().contains("line 2"), "{e}");
        let e = from_toml_str("a = [[0, 0], [1, 0]]\nb = [1, 0\n", "t").unwrap_err();
        assert!(e.to_string().contains("line"), "{e}");
        let e = from_toml_str("a = [[0, 0], [1]]\nb = [1, 0]\n", "t").unwrap_err();
        assert!(e.to_string().contains("not square"), "{e}");
        let e = from_toml_str("a = [[1]]\nb = [1]\nfoo = 3\n", "t").unwrap_err();
        assert!(e.to_string().contains("foo"), "{e}");
        let e = from_toml_str("a = [[nan]]\nb = [1]\n", "t").unwrap_err();
        assert!(e.to_string().contains("not finite"), "{e}");
    }
}
