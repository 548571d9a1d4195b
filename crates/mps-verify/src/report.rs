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
}
