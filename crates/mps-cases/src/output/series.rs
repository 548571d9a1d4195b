//! Probe time series as CSV: `#` comment lines, one header, one row per call.
//!
//! ```text
//! # Crest position of the run-up wave.
//! # Probe: free-surface particle of largest x.
//! time_s,crest_x_m,crest_y_m
//! 0.0,1.25,0.4
//! 0.01,1.2512,0.40031
//! ```
//!
//! Each header is `NAME_UNIT` (or `NAME` for an empty unit). Values are
//! written in the shortest form that reads back to the same `f64` (the csv
//! crate's `ryu` formatting). Each row is flushed to the file before
//! [`SeriesWriter::push`] returns, so a run stopped at any step leaves a valid
//! CSV ending with the last complete row. Read it back with
//! `csv::ReaderBuilder::new().comment(Some(b'#'))`.

use std::collections::HashSet;
use std::fs::{self, File};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use super::OutputError;

/// Writes one probe time series to a CSV file, row by row.
#[derive(Debug)]
pub struct SeriesWriter {
    path: PathBuf,
    writer: csv::Writer<File>,
    headers: Vec<String>,
    rows: usize,
}

impl SeriesWriter {
    /// Creates (or truncates) the CSV file `path`, creating its parent
    /// directories if needed, and writes the header.
    ///
    /// `columns` are `(name, unit)` pairs, e.g. `[("time", "s"), ("crest_x",
    /// "m")]` giving the header `time_s,crest_x_m`; by convention the first
    /// column is the time. Names must be non-empty; names and units may use
    /// printable ASCII except whitespace, `,`, `"` and `#` (so `m/s` and
    /// `m^2` are fine), and the resulting headers must be distinct
    /// ([`OutputError::InvalidName`] otherwise).
    pub fn create(path: impl AsRef<Path>, columns: &[(&str, &str)]) -> Result<Self, OutputError> {
        Self::create_with_comments(path, &[], columns)
    }

    /// Like [`create`](Self::create), with a block of comment lines before
    /// the header describing the probe (source, definition, units).
    ///
    /// Each entry of `comments` becomes one line `# TEXT`; an entry holding
    /// newlines becomes several such lines, an empty one a bare `#`.
    pub fn create_with_comments(
        path: impl AsRef<Path>,
        comments: &[&str],
        columns: &[(&str, &str)],
    ) -> Result<Self, OutputError> {
        let path = path.as_ref().to_path_buf();
        let headers = headers(&path, columns)?;
        if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            fs::create_dir_all(parent).map_err(OutputError::io(parent))?;
        }
        let file = File::create(&path).map_err(OutputError::io(&path))?;
        let mut out = BufWriter::new(file);
        for line in comments.iter().flat_map(|c| c.split('\n')) {
            let line = line.trim_end_matches('\r');
            let written = if line.is_empty() {
                writeln!(out, "#")
            } else {
                writeln!(out, "# {line}")
            };
            written.map_err(OutputError::io(&path))?;
        }
        let file = out.into_inner().map_err(|e| OutputError::Io {
            path: path.clone(),
            source: e.into_error(),
        })?;
        let mut writer = csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(file);
        let csv_err = |source| OutputError::Csv {
            path: path.clone(),
            source,
        };
        writer.write_record(&headers).map_err(csv_err)?;
        writer.flush().map_err(OutputError::io(&path))?;
        Ok(Self {
            path,
            writer,
            headers,
            rows: 0,
        })
    }

    /// Appends one row and flushes it to the file.
    ///
    /// Fails without writing anything if `values` does not have one entry per
    /// column ([`OutputError::RowLength`]) or holds a NaN or an infinity
    /// ([`OutputError::NonFiniteValue`], naming the first such column).
    pub fn push(&mut self, values: &[f64]) -> Result<(), OutputError> {
        if values.len() != self.headers.len() {
            return Err(OutputError::RowLength {
                path: self.path.clone(),
                row: self.rows,
                expected: self.headers.len(),
                found: values.len(),
            });
        }
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(OutputError::NonFiniteValue {
                path: self.path.clone(),
                column: self.headers[i].clone(),
                row: self.rows,
                value: values[i],
            });
        }
        self.writer
            .serialize(values)
            .map_err(|source| OutputError::Csv {
                path: self.path.clone(),
                source,
            })?;
        self.writer.flush().map_err(OutputError::io(&self.path))?;
        self.rows += 1;
        Ok(())
    }

    /// The CSV file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The column headers, `NAME_UNIT`, in order.
    pub fn headers(&self) -> &[String] {
        &self.headers
    }

    /// Number of data rows written so far.
    pub fn rows(&self) -> usize {
        self.rows
    }
}

/// Builds and checks the `NAME_UNIT` headers.
fn headers(path: &Path, columns: &[(&str, &str)]) -> Result<Vec<String>, OutputError> {
    let invalid = |name: &str, reason| OutputError::InvalidName {
        path: path.to_path_buf(),
        name: name.to_owned(),
        reason,
    };
    if columns.is_empty() {
        return Err(invalid("", "a series needs at least one column"));
    }
    let allowed = |s: &str| {
        s.chars()
            .all(|c| c.is_ascii_graphic() && !matches!(c, ',' | '"' | '#'))
    };
    let mut seen = HashSet::new();
    let mut headers = Vec::with_capacity(columns.len());
    for &(name, unit) in columns {
        if name.is_empty() {
            return Err(invalid(name, "empty column name"));
        }
        if !allowed(name) {
            return Err(invalid(
                name,
                "column names use printable ASCII without whitespace, ',', '\"' or '#'",
            ));
        }
        if !allowed(unit) {
            return Err(invalid(
                unit,
                "units use printable ASCII without whitespace, ',', '\"' or '#'",
            ));
        }
        let header = if unit.is_empty() {
            name.to_owned()
        } else {
            format!("{name}_{unit}")
        };
        if !seen.insert(header.clone()) {
            return Err(invalid(&header, "duplicate column"));
        }
        headers.push(header);
    }
    Ok(headers)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reader(path: &Path) -> csv::Reader<File> {
        csv::ReaderBuilder::new()
            .comment(Some(b'#'))
            .from_path(path)
            .unwrap()
    }

    const COLUMNS: [(&str, &str); 4] = [
        ("time", "s"),
        ("crest_x", "m"),
        ("u", "m/s"),
        ("courant", ""),
    ];

    #[test]
    fn header_comments_and_values_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("probes/crest.csv");
        let comments = ["Crest position.", "", "Probe: largest x\nof the surface."];
        let mut w = SeriesWriter::create_with_comments(&path, &comments, &COLUMNS).unwrap();
        assert_eq!(w.headers(), ["time_s", "crest_x_m", "u_m/s", "courant"]);
        let rows = [
            [0.0, 1.25, -0.0, 0.2],
            [0.1, 1.0 / 3.0, 1e-300, 0.25],
            [0.2, 6.02214076e23, -2.5e-310, f64::MAX],
        ];
        for row in &rows {
            w.push(row).unwrap();
        }
        assert_eq!(w.rows(), 3);

        let text = fs::read_to_string(&path).unwrap();
        let lines: Vec<_> = text.lines().collect();
        assert_eq!(
            lines[..5],
            [
                "# Crest position.",
                "#",
                "# Probe: largest x",
                "# of the surface.",
                "time_s,crest_x_m,u_m/s,courant"
            ]
        );

        let mut r = reader(&path);
        assert_eq!(
            r.headers().unwrap(),
            vec!["time_s", "crest_x_m", "u_m/s", "courant"]
        );
        let read: Vec<Vec<f64>> = r
            .records()
            .map(|rec| rec.unwrap().iter().map(|s| s.parse().unwrap()).collect())
            .collect();
        assert_eq!(read.len(), rows.len());
        for (got, want) in read.iter().zip(&rows) {
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(got), bits(want));
        }
    }

    #[test]
    fn each_row_is_on_disk_when_push_returns() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.csv");
        let mut w = SeriesWriter::create(&path, &COLUMNS[..2]).unwrap();
        assert_eq!(fs::read_to_string(&path).unwrap(), "time_s,crest_x_m\n");
        for k in 0..3 {
            w.push(&[k as f64, 0.5]).unwrap();
            // Read while the writer is still open, as after a killed run.
            assert_eq!(reader(&path).records().count(), k + 1);
        }
    }

    #[test]
    fn wrong_length_and_non_finite_rows_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.csv");
        let mut w = SeriesWriter::create(&path, &COLUMNS).unwrap();
        w.push(&[0.0, 1.0, 2.0, 3.0]).unwrap();
        match w.push(&[0.0, 1.0]) {
            Err(OutputError::RowLength {
                row: 1,
                expected: 4,
                found: 2,
                ..
            }) => {}
            other => panic!("expected RowLength, got {other:?}"),
        }
        for (bad, column) in [
            (f64::NAN, "u_m/s"),
            (f64::INFINITY, "u_m/s"),
            (f64::NEG_INFINITY, "u_m/s"),
        ] {
            let err = w.push(&[0.1, 1.0, bad, f64::NAN]).unwrap_err();
            match &err {
                OutputError::NonFiniteValue {
                    column: c, row: 1, ..
                } => assert_eq!(c, column),
                other => panic!("expected NonFiniteValue, got {other:?}"),
            }
            let msg = err.to_string();
            assert!(msg.contains(column) && msg.contains("s.csv"), "{msg}");
        }
        assert_eq!(w.rows(), 1);
        assert_eq!(reader(&path).records().count(), 1);
    }

    #[test]
    fn bad_column_names_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.csv");
        let cases: [&[(&str, &str)]; 6] = [
            &[],
            &[("", "s")],
            &[("a,b", "s")],
            &[("a", "m s")],
            &[("#t", "s")],
            &[("x", "m"), ("x_m", "")],
        ];
        for columns in cases {
            assert!(
                matches!(
                    SeriesWriter::create(&path, columns),
                    Err(OutputError::InvalidName { .. })
                ),
                "{columns:?}"
            );
        }
        assert!(!path.exists(), "nothing is created for refused columns");
    }
}
