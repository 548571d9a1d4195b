//! Markdown pages: tables and number formatting for `reports/`.

use std::fmt::Write as _;
use std::path::Path;

/// A Markdown table built row by row.
#[derive(Debug, Clone, Default)]
pub struct Table {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Table {
    /// A table with these column headers.
    pub fn new<S: AsRef<str>>(header: &[S]) -> Self {
        Self {
            header: header.iter().map(|s| s.as_ref().to_owned()).collect(),
            rows: Vec::new(),
        }
    }

    /// Appends a row (as many cells as headers).
    pub fn row<S: AsRef<str>>(&mut self, cells: &[S]) {
        assert_eq!(cells.len(), self.header.len(), "row width");
        self.rows
            .push(cells.iter().map(|s| s.as_ref().to_owned()).collect());
    }

    /// The table as Markdown.
    pub fn render(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "| {} |", self.header.join(" | "));
        let _ = writeln!(s, "|{}|", vec![" --- "; self.header.len()].join("|"));
        for r in &self.rows {
            let _ = writeln!(s, "| {} |", r.join(" | "));
        }
        s
    }
}

/// `v` with `digits` significant digits (plain notation for 1e-3 ≤ |v| < 1e5;
/// the integer part of a plain number is never rounded, so 1234.6 with 3
/// digits reads 1235).
pub fn sig(v: f64, digits: usize) -> String {
    if !v.is_finite() {
        return "—".into();
    }
    if v == 0.0 {
        return "0".into();
    }
    let mag = v.abs().log10().floor() as i32;
    if !(-3..5).contains(&mag) {
        return format!("{:.*e}", digits.saturating_sub(1), v);
    }
    let decimals = (digits as i32 - 1 - mag).max(0) as usize;
    format!("{v:.decimals$}")
}

/// `v` as C's and Python's `%.{precision}g`: `precision` significant digits,
/// trailing zeros removed, scientific notation (`1.5e-05`, `2e+06`) when the
/// exponent is below −4 or not below the precision; `nan`, `inf`, `-inf`.
pub fn fmt_g(v: f64, precision: usize) -> String {
    if v.is_nan() {
        return "nan".into();
    }
    if v.is_infinite() {
        return if v > 0.0 { "inf".into() } else { "-inf".into() };
    }
    let p = precision.max(1);
    let sci = format!("{:.*e}", p - 1, v);
    let (mantissa, exp) = sci.split_once('e').expect("{:e} has an exponent");
    let exp: i32 = exp.parse().expect("{:e} exponent is an integer");
    let strip = |s: &str| -> String {
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s.to_string()
        }
    };
    if exp < -4 || exp >= p as i32 {
        let sign = if exp < 0 { '-' } else { '+' };
        format!("{}e{sign}{:02}", strip(mantissa), exp.abs())
    } else {
        strip(&format!("{:.*}", (p as i32 - 1 - exp) as usize, v))
    }
}

/// `v` with `decimals` decimals as Python's `%.{decimals}f` (`nan`, `inf`).
pub fn fmt_f(v: f64, decimals: usize) -> String {
    if v.is_nan() {
        "nan".into()
    } else if v.is_infinite() {
        if v > 0.0 {
            "inf".into()
        } else {
            "-inf".into()
        }
    } else {
        format!("{v:.decimals$}")
    }
}

/// A fraction as a percentage with `decimals` decimals and its sign.
pub fn pct(fraction: f64, decimals: usize) -> String {
    if !fraction.is_finite() {
        return "—".into();
    }
    format!("{:+.*} %", decimals, 100.0 * fraction)
}

/// Writes a page, creating its directory.
pub fn write_page(path: &Path, text: &str) -> std::io::Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    std::fs::write(path, text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formatting() {
        assert_eq!(sig(0.012345, 3), "0.0123");
        assert_eq!(sig(1234.6, 3), "1235");
        assert_eq!(sig(1.5e-5, 2), "1.5e-5");
        assert_eq!(sig(f64::NAN, 3), "—");
        assert_eq!(pct(0.0123, 1), "+1.2 %");
        let mut t = Table::new(&["a", "b"]);
        t.row(&["1", "2"]);
        assert_eq!(t.render(), "| a | b |\n| --- | --- |\n| 1 | 2 |\n");
    }

    #[test]
    fn fmt_g_matches_printf() {
        assert_eq!(fmt_g(51.68, 4), "51.68");
        assert_eq!(fmt_g(10693.1, 6), "10693.1");
        assert_eq!(fmt_g(12345.6, 4), "1.235e+04");
        assert_eq!(fmt_g(0.000015, 2), "1.5e-05");
        assert_eq!(fmt_g(0.0001, 3), "0.0001");
        assert_eq!(fmt_g(175.0, 4), "175");
        assert_eq!(fmt_g(9.96, 2), "10");
        assert_eq!(fmt_g(0.0, 3), "0");
        assert_eq!(fmt_g(f64::NAN, 3), "nan");
        assert_eq!(fmt_f(f64::NAN, 2), "nan");
        assert_eq!(fmt_f(2.345, 1), "2.3");
    }
}
