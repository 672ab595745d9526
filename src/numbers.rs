//! Parsing of the numbers users type: exact fractions (`"1/6"`) and complex numbers (`-3+4i`).
//!
//! One parser serves the command line, the tableau files and the tests, so every place reports
//! the same error text.

use crate::error::AnalysisError;
use num_complex::Complex64;

/// Parse a real number or a fraction `p/q` (each side a decimal number), e.g. `"1/6"`, `"-2/3"`,
/// `"0.25"`, `"1e-3"`. The quotient is rounded once, so `"1/3"` is the `f64` nearest 1/3.
///
/// ```
/// # use stepwise::numbers::parse_fraction;
/// assert_eq!(parse_fraction("1/4").unwrap(), 0.25);
/// assert!(parse_fraction("1/0").is_err());
/// ```
pub fn parse_fraction(s: &str) -> Result<f64, AnalysisError> {
    let bad = || AnalysisError::BadNumber(s.to_string());
    let t = s.trim();
    let value = match t.split_once('/') {
        Some((p, q)) => {
            let p: f64 = p.trim().parse().map_err(|_| bad())?;
            let q: f64 = q.trim().parse().map_err(|_| bad())?;
            if q == 0.0 {
                return Err(bad());
            }
            p / q
        }
        None => t.parse().map_err(|_| bad())?,
    };
    if value.is_finite() {
        Ok(value)
    } else {
        Err(bad())
    }
}

/// Parse a complex number written `a`, `bi`, `a+bi`, `a-bi` (also `i`, `-i`, `a+i`, and `j` for
/// `i`), e.g. `-3+4i`, `2.5i`, `-1e6`, `1e-3-2e2i`. NaN and infinities are refused.
///
/// ```
/// # use stepwise::numbers::parse_complex;
/// # use num_complex::Complex64;
/// assert_eq!(parse_complex("-3+4i").unwrap(), Complex64::new(-3.0, 4.0));
/// assert_eq!(parse_complex("2.5i").unwrap(), Complex64::new(0.0, 2.5));
/// assert!(parse_complex("nan").is_err());
/// ```
pub fn parse_complex(s: &str) -> Result<Complex64, AnalysisError> {
    let bad = || AnalysisError::BadComplex(s.to_string());
    let t: String = s.chars().filter(|c| !c.is_whitespace()).collect();
    if t.is_empty() {
        return Err(bad());
    }
    let real_part = |x: &str| -> Result<f64, AnalysisError> {
        let v: f64 = x.parse().map_err(|_| bad())?;
        if v.is_finite() { Ok(v) } else { Err(bad()) }
    };
    let imag_part = |x: &str| -> Result<f64, AnalysisError> {
        match x {
            "" | "+" => Ok(1.0),
            "-" => Ok(-1.0),
            _ => real_part(x),
        }
    };
    let Some(body) = t.strip_suffix('i').or_else(|| t.strip_suffix('j')) else {
        return Ok(Complex64::new(real_part(&t)?, 0.0));
    };
    // Split at the last sign that is not the first character and not an exponent's sign.
    let bytes = body.as_bytes();
    let split = (1..bytes.len())
        .rev()
        .find(|&k| (bytes[k] == b'+' || bytes[k] == b'-') && !matches!(bytes[k - 1], b'e' | b'E'));
    match split {
        Some(k) => Ok(Complex64::new(
            real_part(&body[..k])?,
            imag_part(&body[k..])?,
        )),
        None => Ok(Complex64::new(0.0, imag_part(body)?)),
    }
}

/// Format a complex number the way [`parse_complex`] reads it back (`-3+4i`).
pub fn format_complex(z: Complex64) -> String {
    match (z.re == 0.0, z.im == 0.0) {
        (_, true) => format!("{}", z.re),
        (true, false) => format!("{}i", z.im),
        _ if z.im < 0.0 => format!("{}-{}i", z.re, -z.im),
        _ => format!("{}+{}i", z.re, z.im),
    }
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // exact values are intended: fractions, roots at integers
mod tests {
    use super::*;

    #[test]
    fn complex_forms() {
        let c = |a, b| Complex64::new(a, b);
        for (s, z) in [
            ("-3+4i", c(-3.0, 4.0)),
            ("2.5i", c(0.0, 2.5)),
            ("-1e6", c(-1e6, 0.0)),
            ("i", c(0.0, 1.0)),
            ("-i", c(0.0, -1.0)),
            ("1-i", c(1.0, -1.0)),
            ("1e-3-2e2i", c(1e-3, -200.0)),
            ("-2e-3i", c(0.0, -2e-3)),
            (" 1 + 2j ", c(1.0, 2.0)),
        ] {
            assert_eq!(parse_complex(s).unwrap(), z, "{s}");
            assert_eq!(parse_complex(&format_complex(z)).unwrap(), z);
        }
        for s in ["", "x", "1+", "nan", "inf", "1+nani", "3ii", "+-2i"] {
            assert!(parse_complex(s).is_err(), "{s} should fail");
        }
    }

    #[test]
    fn fractions() {
        assert_eq!(parse_fraction("-2/3").unwrap(), -2.0 / 3.0);
        assert_eq!(parse_fraction(" 1 / 6 ").unwrap(), 1.0 / 6.0);
        for s in ["", "1/", "a/2", "1/0", "nan", "1/2/3"] {
            assert!(parse_fraction(s).is_err(), "{s} should fail");
        }
    }
}
