//! Tableaux from TOML files.
//!
//! ```toml
//! name = "Ralston's RK2"          # optional; the file name is used otherwise
//! order = 2                       # optional nominal order, checked by the analysis
//! a = [[0, 0], ["2/3", 0]]        # rows of A; numbers or exact fractions as strings
//! b = ["1/4", "3/4"]
//! c = [0, "2/3"]                  # optional; default: the row sums of A
//! b_hat = [1, 0]                  # optional embedded weights of a pair (error estimate)
//! embedded_order = 1              # optional nominal order of b_hat, checked by the analysis
//! ```
//!
//! Entries are exact: integers, decimals as written (`0.1` is 1/10, not the nearest double),
//! and strings with fractions and square roots (`"1/4 - sqrt(3)/6"`, see
//! [`crate::numbers::parse_exact`]), so the analysis can decide order conditions and `R(z)`
//! exactly. Decimals that only approximate an irrational coefficient are diagnosed by the
//! analysis ("order conditions hold only to …").
//!
//! Errors name the file and the line of the offending entry.

use super::exact::Exact;
use super::{ButcherTableau, Scheme};
use crate::error::SchemeError;
use crate::numbers::parse_exact;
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
    b_hat: Option<Vec<Spanned<Entry>>>,
    embedded_order: Option<u32>,
}

fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

/// Read a scheme from a TOML tableau file; its id is the file stem. Only regular files of at
/// most [`crate::io::MAX_INPUT_BYTES`] are read (a FIFO or a device is refused before reading).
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
    let stages = parsed.a.len().max(parsed.b.len());
    if stages > super::MAX_STAGES {
        return Err(file_err(format!(
            "tableau has {stages} stages; at most {} are accepted",
            super::MAX_STAGES
        )));
    }
    // Entries are read exactly: integers, decimals as written (`0.1` is 1/10), and strings
    // holding fractions or expressions with sqrt.
    let value = |what: String, e: &Spanned<Entry>| -> Result<Exact, SchemeError> {
        // Counted only on error: counting for every entry is quadratic in the file size.
        let line = || line_of(text, e.span().start);
        let v = match e.get_ref() {
            Entry::Int(i) => Exact::int(*i),
            Entry::Float(f) if !f.is_finite() => {
                return Err(file_err(format!(
                    "line {}: {what} is not finite ({f})",
                    line()
                )));
            }
            Entry::Float(f) => {
                let literal: String = text
                    .get(e.span())
                    .unwrap_or_default()
                    .chars()
                    .filter(|&c| c != '_')
                    .collect();
                match parse_exact(&literal) {
                    Ok(v) => v,
                    Err(_) => Exact::from_f64(*f).expect("finite"),
                }
            }
            Entry::Text(s) => {
                parse_exact(s).map_err(|err| file_err(format!("line {}: {what}: {err}", line())))?
            }
        };
        let f = v.to_f64();
        if f.is_finite() {
            Ok(v)
        } else {
            Err(file_err(format!(
                "line {}: {what} is not finite ({f})",
                line()
            )))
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
        .collect::<Result<Vec<Vec<Exact>>, _>>()?;
    let b = parsed
        .b
        .iter()
        .enumerate()
        .map(|(i, e)| value(format!("b[{i}]"), e))
        .collect::<Result<Vec<Exact>, _>>()?;
    let vector = |name: &str, v: &Option<Vec<Spanned<Entry>>>| match v {
        Some(v) => v
            .iter()
            .enumerate()
            .map(|(i, e)| value(format!("{name}[{i}]"), e))
            .collect::<Result<Vec<Exact>, _>>()
            .map(Some),
        None => Ok(None),
    };
    let c = vector("c", &parsed.c)?;
    let b_hat = vector("b_hat", &parsed.b_hat)?;
    if b_hat.is_none() && parsed.embedded_order.is_some() {
        return Err(file_err(
            "`embedded_order` is given but `b_hat` is not".to_string(),
        ));
    }
    let mut tableau = ButcherTableau::from_exact(a, b, c).map_err(|e| file_err(e.to_string()))?;
    if let Some(b_hat) = b_hat {
        tableau = tableau
            .with_embedded_exact(b_hat, parsed.embedded_order)
            .map_err(|e| file_err(e.to_string()))?;
    }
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
        let e = s.tableau().exact().unwrap();
        assert_eq!(e.c[1].to_string(), "2/3");
        assert_eq!(e.b[1].to_string(), "3/4");
    }

    #[test]
    fn reads_roots_and_decimals_exactly() {
        let s = from_toml_str(
            "a = [[\"1/4\", \"1/4 - sqrt(3)/6\"], [\"1/4 + sqrt(3)/6\", 0.25]]\nb = [0.5, 1_0e-1]\n",
            "gauss",
        )
        .unwrap();
        let e = s.tableau().exact().unwrap();
        assert_eq!(e.field, 3);
        assert_eq!(e.c[0].to_string(), "1/2 - sqrt(3)/6");
        assert_eq!(e.b[1].to_string(), "1");
        let e = from_toml_str(
            "a = [[\"sqrt(2)\", 0], [0, \"sqrt(3)\"]]\nb = [1, 0]\n",
            "t",
        )
        .unwrap_err();
        assert!(e.to_string().contains("different square roots"), "{e}");
    }

    #[test]
    fn reads_embedded_weights_exactly() {
        let s = from_toml_str(
            "a = [[0, 0], [1, 0]]\nb = [\"1/2\", 0.5]\nb_hat = [1, 0]\nembedded_order = 1\n",
            "heun-euler",
        )
        .unwrap();
        assert_eq!(s.tableau().b_hat(), Some(&[1.0, 0.0][..]));
        assert_eq!(s.tableau().embedded_order(), Some(1));
        let e = s.tableau().exact().unwrap();
        assert_eq!(e.b_hat.as_ref().unwrap()[0].to_string(), "1");
        let e =
            from_toml_str("a = [[0, 0], [1, 0]]\nb = [0.5, 0.5]\nb_hat = [1]\n", "t").unwrap_err();
        assert!(e.to_string().contains("`b_hat` has 1 entries"), "{e}");
        let e = from_toml_str(
            "a = [[0, 0], [1, 0]]\nb = [0.5, 0.5]\nb_hat = [1,\n \"1/x\"]\n",
            "t",
        )
        .unwrap_err();
        assert!(e.to_string().contains("line 4: b_hat[1]"), "{e}");
        let e = from_toml_str("a = [[1]]\nb = [1]\nembedded_order = 1\n", "t").unwrap_err();
        assert!(e.to_string().contains("`b_hat` is not"), "{e}");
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
