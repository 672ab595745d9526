//! Parsing of the numbers users type: exact fractions (`"1/6"`) and complex numbers (`-3+4i`).
//!
//! One parser serves the command line, the tableau files and the tests, so every place reports
//! the same error text.

use crate::error::AnalysisError;
use crate::scheme::exact::{Exact, join_fields, sqrt_rational};
use num_bigint::BigInt;
use num_complex::Complex64;
use num_rational::BigRational;

/// Parse a real number, a fraction or an exact expression (see [`parse_exact`]) to the nearest
/// `f64`, e.g. `"1/6"`, `"-2/3"`, `"0.25"`, `"1e-3"`, `"1 - 1/sqrt(2)"`. The exact value is
/// rounded once, so `"1/3"` is the `f64` nearest 1/3.
///
/// ```
/// # use stepwise::numbers::parse_fraction;
/// assert_eq!(parse_fraction("1/4").unwrap(), 0.25);
/// assert!(parse_fraction("1/0").is_err());
/// ```
pub fn parse_fraction(s: &str) -> Result<f64, AnalysisError> {
    let value = parse_exact(s).map_err(|_| AnalysisError::BadNumber(s.to_string()))?;
    let v = value.to_f64();
    if v.is_finite() {
        Ok(v)
    } else {
        Err(AnalysisError::BadNumber(s.to_string()))
    }
}

/// Longest expression [`parse_exact`] reads.
pub const MAX_EXPRESSION_LEN: usize = 256;

/// Largest decimal exponent in a number [`parse_exact`] reads (`1e-400` is refused).
pub const MAX_EXPONENT: i64 = 400;

/// Parse an exact number as people write tableau entries: decimals (read exactly: `0.1` is
/// 1/10), fractions, `+ - * /`, parentheses and `sqrt(…)` of a non-negative rational, e.g.
/// `"1/4 - sqrt(3)/6"`, `"(4 - sqrt(6))/10"`, `"1 - 1/sqrt(2)"`, `"2.5e-3"`. Every root in one
/// expression must be of the same number (up to square factors: `sqrt(8)` is `2*sqrt(2)`).
///
/// ```
/// # use stepwise::numbers::parse_exact;
/// let g = parse_exact("1/4 - sqrt(3)/6").unwrap();
/// assert_eq!(g.to_string(), "1/4 - sqrt(3)/6");
/// assert_eq!(parse_exact("0.1").unwrap().to_string(), "1/10");
/// assert!(parse_exact("sqrt(2) + sqrt(3)").is_err());
/// ```
pub fn parse_exact(s: &str) -> Result<Exact, AnalysisError> {
    let bad = |reason: &str| AnalysisError::BadExpression {
        text: s
            .chars()
            .take(60)
            .collect::<String>()
            .escape_debug()
            .to_string(),
        reason: reason.to_string(),
    };
    if s.len() > MAX_EXPRESSION_LEN {
        return Err(bad(&format!("longer than {MAX_EXPRESSION_LEN} characters")));
    }
    if let Some(v) = simple_fraction(s) {
        return Ok(v);
    }
    let mut p = ExprParser {
        chars: s.chars().collect(),
        pos: 0,
        depth: 0,
    };
    if p.peek().is_none() {
        return Err(bad("empty"));
    }
    let v = p.expr().map_err(|e| bad(&e))?;
    if p.peek().is_some() {
        return Err(bad(&format!("unexpected `{}`", p.chars[p.pos])));
    }
    Ok(v)
}

/// `[-]digits` or `[-]digits/digits` with a non-zero denominator, both below 10¹⁸ (a
/// many-stage tableau is mostly such entries): the value without the general parser.
fn simple_fraction(s: &str) -> Option<Exact> {
    let digits = |t: &str| -> Option<i64> {
        (!t.is_empty() && t.len() <= 18 && t.bytes().all(|b| b.is_ascii_digit()))
            .then(|| t.parse().ok())
            .flatten()
    };
    let (neg, body) = match s.strip_prefix('-') {
        Some(rest) => (true, rest),
        None => (false, s),
    };
    let (p, q) = match body.split_once('/') {
        Some((p, q)) => (digits(p)?, digits(q)?),
        None => (digits(body)?, 1),
    };
    (q != 0).then(|| Exact::frac(if neg { -p } else { p }, q))
}

/// Recursive descent over `expr := term (± term)*`, `term := unary (*|/ unary)*`,
/// `unary := ±unary | number | sqrt(expr) | √atom | (expr)`.
struct ExprParser {
    chars: Vec<char>,
    pos: usize,
    depth: usize,
}

impl ExprParser {
    /// The next character after any whitespace (whitespace separates tokens, never digits:
    /// `1 2` is an error, not 12).
    fn peek(&mut self) -> Option<char> {
        while self.chars.get(self.pos).is_some_and(|c| c.is_whitespace()) {
            self.pos += 1;
        }
        self.chars.get(self.pos).copied()
    }

    /// The next character itself.
    fn raw(&self) -> Option<char> {
        self.chars.get(self.pos).copied()
    }

    fn combine(x: &Exact, y: &Exact) -> Result<(), String> {
        join_fields(x.field(), y.field())
            .map(|_| ())
            .ok_or_else(|| format!("mixes sqrt({}) and sqrt({})", x.field(), y.field()))
    }

    fn expr(&mut self) -> Result<Exact, String> {
        let mut v = self.term()?;
        while let Some(op @ ('+' | '-')) = self.peek() {
            self.pos += 1;
            let t = self.term()?;
            Self::combine(&v, &t)?;
            v = if op == '+' { &v + &t } else { &v - &t };
        }
        Ok(v)
    }

    fn term(&mut self) -> Result<Exact, String> {
        let mut v = self.unary()?;
        while let Some(op @ ('*' | '/')) = self.peek() {
            self.pos += 1;
            let t = self.unary()?;
            Self::combine(&v, &t)?;
            v = if op == '*' {
                &v * &t
            } else {
                &v * &t.inv().ok_or("division by zero")?
            };
            if v.bits() > 4096 {
                return Err("numbers too large".into());
            }
        }
        Ok(v)
    }

    fn unary(&mut self) -> Result<Exact, String> {
        self.depth += 1;
        if self.depth > 32 {
            return Err("nested too deeply".into());
        }
        let v = match self.peek() {
            Some('-') => {
                self.pos += 1;
                -self.unary()?
            }
            Some('+') => {
                self.pos += 1;
                self.unary()?
            }
            _ => self.atom()?,
        };
        self.depth -= 1;
        Ok(v)
    }

    fn atom(&mut self) -> Result<Exact, String> {
        match self.peek() {
            None => Err("ends too early".into()),
            Some('(') => {
                self.pos += 1;
                let v = self.expr()?;
                self.expect(')')?;
                Ok(v)
            }
            Some('√') => {
                self.pos += 1;
                let v = self.atom()?;
                Self::root(&v)
            }
            Some(c) if c.is_ascii_alphabetic() => {
                let start = self.pos;
                while self.raw().is_some_and(|c| c.is_ascii_alphabetic()) {
                    self.pos += 1;
                }
                let name: String = self.chars[start..self.pos].iter().collect();
                if name != "sqrt" {
                    return Err(format!("unknown name `{name}` (only sqrt)"));
                }
                self.expect('(')?;
                let v = self.expr()?;
                self.expect(')')?;
                Self::root(&v)
            }
            Some(_) => self.number(),
        }
    }

    fn root(v: &Exact) -> Result<Exact, String> {
        let r = v
            .as_rational()
            .ok_or("sqrt of a number that is not rational")?;
        sqrt_rational(r).ok_or_else(|| {
            if v.sign() == std::cmp::Ordering::Less {
                "sqrt of a negative number".to_string()
            } else {
                "number under sqrt too large (numerator × denominator must fit in 64 bits)"
                    .to_string()
            }
        })
    }

    fn expect(&mut self, c: char) -> Result<(), String> {
        if self.peek() == Some(c) {
            self.pos += 1;
            Ok(())
        } else {
            Err(format!("expected `{c}`"))
        }
    }

    /// A decimal number `123`, `1.25`, `.5`, `2e-3`, read exactly.
    fn number(&mut self) -> Result<Exact, String> {
        let mut digits = String::new();
        let mut frac_digits = 0i64;
        let mut seen_point = false;
        while let Some(c) = self.raw() {
            if c.is_ascii_digit() {
                digits.push(c);
                if seen_point {
                    frac_digits += 1;
                }
            } else if c == '.' && !seen_point {
                seen_point = true;
            } else {
                break;
            }
            self.pos += 1;
        }
        if digits.is_empty() {
            return Err(match self.raw() {
                Some(c) => format!("unexpected `{c}`"),
                None => "ends too early".into(),
            });
        }
        let mut exp = 0i64;
        if matches!(self.raw(), Some('e' | 'E')) {
            self.pos += 1;
            let neg = match self.raw() {
                Some('-') => {
                    self.pos += 1;
                    true
                }
                Some('+') => {
                    self.pos += 1;
                    false
                }
                _ => false,
            };
            let start = self.pos;
            while self.raw().is_some_and(|c| c.is_ascii_digit()) && self.pos - start < 6 {
                self.pos += 1;
            }
            let e: String = self.chars[start..self.pos].iter().collect();
            exp = e
                .parse()
                .map_err(|_| "exponent without digits".to_string())?;
            if neg {
                exp = -exp;
            }
        }
        let exp = exp - frac_digits;
        let significant = digits.trim_start_matches('0').len() as i64;
        if exp.abs() > MAX_EXPONENT + 40 || significant + exp > MAX_EXPONENT {
            return Err(format!("exponent beyond ±{MAX_EXPONENT}"));
        }
        if significant > 0 && significant + exp < -MAX_EXPONENT {
            return Err(format!("exponent beyond ±{MAX_EXPONENT}"));
        }
        let m: BigInt = digits.parse().map_err(|_| "bad digits".to_string())?;
        let ten = BigInt::from(10u8);
        let r = if exp >= 0 {
            BigRational::from_integer(m * ten.pow(exp as u32))
        } else {
            crate::scheme::exact::reduced(m, ten.pow((-exp) as u32))
        };
        Ok(Exact::rational(r))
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

/// A polynomial with exact coefficients (increasing powers of `var`) as people write it:
/// `1 + z + z^2/2 + z^3/6`, `1 - z/2 + z^2/12`, `1 + (1 - sqrt(2))z`.
///
/// ```
/// # use stepwise::numbers::{format_polynomial, parse_exact};
/// let c: Vec<_> = ["1", "-1/2", "0", "3/4"].iter().map(|s| parse_exact(s).unwrap()).collect();
/// assert_eq!(format_polynomial(&c, "z"), "1 - z/2 + 3z^3/4");
/// ```
pub fn format_polynomial(coeffs: &[Exact], var: &str) -> String {
    let mut out = String::new();
    for (k, c) in coeffs.iter().enumerate() {
        if c.is_zero() {
            continue;
        }
        let negative = c.sign() == std::cmp::Ordering::Less;
        let m = if negative { -c } else { c.clone() };
        let power = match k {
            0 => String::new(),
            1 => var.to_string(),
            _ => format!("{var}^{k}"),
        };
        let term = match (k, m.as_rational()) {
            (0, _) => m.to_string(),
            (_, Some(r)) => {
                let (n, d) = (r.numer(), r.denom());
                let head = if n == &BigInt::from(1) {
                    power
                } else {
                    format!("{n}{power}")
                };
                if d == &BigInt::from(1) {
                    head
                } else {
                    format!("{head}/{d}")
                }
            }
            (_, None) => format!("({m}){power}"),
        };
        if out.is_empty() {
            out = if negative { format!("-{term}") } else { term };
        } else {
            out.push_str(if negative { " - " } else { " + " });
            out.push_str(&term);
        }
    }
    if out.is_empty() { "0".to_string() } else { out }
}

/// A number for messages and tables: up to 10 significant digits without trailing zeros
/// between 10⁻⁴ and 10¹⁰ (`0.1`, `2.5`, `1234.5678`), scientific outside (`1.000000000e-5`).
///
/// ```
/// # use stepwise::numbers::format_number;
/// assert_eq!(format_number(0.1), "0.1");
/// assert_eq!(format_number(1.0 / 3.0), "0.333333333");
/// assert_eq!(format_number(1e-5), "1.000000000e-5");
/// ```
pub fn format_number(v: f64) -> String {
    if v == 0.0 || (1e-4..1e10).contains(&v.abs()) {
        let digits = (9 - v.abs().log10().floor().max(0.0) as i32).max(0) as usize;
        let s = format!("{v:.digits$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        format!("{v:.9e}")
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
        assert_eq!(parse_fraction("1/2/3").unwrap(), 1.0 / 6.0);
        for s in [
            "", "1/", "a/2", "1/0", "nan", "inf", "1e999", "sqrt(-1)", "2**3", "(1",
        ] {
            assert!(parse_fraction(s).is_err(), "{s} should fail");
        }
    }

    #[test]
    fn exact_expressions() {
        for (s, want) in [
            ("1/4 - sqrt(3)/6", "1/4 - sqrt(3)/6"),
            ("(4 - sqrt(6))/10", "2/5 - sqrt(6)/10"),
            ("1 - 1/sqrt(2)", "1 - sqrt(2)/2"),
            ("sqrt(8)", "2*sqrt(2)"),
            ("sqrt(1/2)", "sqrt(2)/2"),
            ("√3", "sqrt(3)"),
            ("-2.5e-3", "-1/400"),
            ("0.1 + 0.2", "3/10"),
            ("sqrt(2)*sqrt(2)", "2"),
            ("1/(1 + sqrt(2))", "-1 + sqrt(2)"),
        ] {
            assert_eq!(parse_exact(s).unwrap().to_string(), want, "{s}");
            assert_eq!(parse_exact(want).unwrap().to_string(), want);
        }
        for s in [
            "sqrt(2)+sqrt(3)",
            "sqrt(sqrt(2))",
            "1/(sqrt(2)-sqrt(2))",
            "x",
            "1e-999",
            "((((((((((((((((((((((((((((((((((1))))))))))))))))))))))))))))))))))",
        ] {
            assert!(parse_exact(s).is_err(), "{s} should fail");
        }
    }
}
