//! Reference data: laboratory maximum run-up of a solitary wave on a
//! vertical wall (`docs/method.md` §7.3).
//!
//! The data live in `data/runup_vertical_wall_experiments.csv`, a CSV with
//! `#` header lines that state the source (Chan & Street 1970, J. Comput.
//! Phys. 6:68–94, Fig. 11), how it was digitised and its uncertainty,
//! followed by the columns `H_over_h,R_over_h`. The same file is compiled
//! into the crate ([`RunupData::embedded`]) so the harness runs from any
//! directory.

use std::path::Path;

use serde::Deserialize;

/// Path of the run-up data relative to the workspace root.
pub const RUNUP_CSV: &str = "data/runup_vertical_wall_experiments.csv";

const RUNUP_CSV_TEXT: &str = include_str!("../../../data/runup_vertical_wall_experiments.csv");

/// Why reference data could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ReferenceError {
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The CSV is malformed (bad header, missing column, unparsable number).
    #[error("{path}, line {line}: {message}")]
    Csv {
        /// The file.
        path: String,
        /// 1-based line in the file (0 when unknown).
        line: u64,
        /// What the CSV reader reported.
        message: String,
    },
    /// A row parsed but its values are not usable.
    #[error("{path}, line {line}: {reason}")]
    Invalid {
        /// The file.
        path: String,
        /// 1-based line in the file.
        line: u64,
        /// What is wrong with the row.
        reason: String,
    },
    /// The file has no data rows.
    #[error("{path}: no data rows")]
    Empty {
        /// The file.
        path: String,
    },
}

/// One laboratory measurement.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
pub struct RunupPoint {
    /// Wave height over still-water depth, H/h (dimensionless); CSV column
    /// `H_over_h`.
    #[serde(rename = "H_over_h")]
    pub h_over_h: f64,
    /// Maximum run-up on the wall above still water over depth, R/h
    /// (dimensionless); CSV column `R_over_h`.
    #[serde(rename = "R_over_h")]
    pub r_over_h: f64,
}

/// The run-up data set: its provenance and its points, in file order
/// (increasing H/h; repeat experiments share an H/h).
#[derive(Debug, Clone, PartialEq)]
pub struct RunupData {
    /// The `#` header lines of the file without the leading `# `: citation,
    /// figure, digitisation, uncertainty. Reports should quote them.
    pub source: Vec<String>,
    /// The measurements.
    pub points: Vec<RunupPoint>,
}

impl RunupData {
    /// Reads the data from a CSV file with `#` comment lines and the columns
    /// `H_over_h,R_over_h`.
    ///
    /// # Errors
    /// The file cannot be read, a row is malformed or has a value that is not
    /// a finite positive number, or there are no rows; the error names the
    /// file and the line.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ReferenceError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| ReferenceError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::parse(&text, &path.display().to_string())
    }

    /// The copy of [`RUNUP_CSV`] compiled into the crate.
    ///
    /// # Panics
    /// Only if the compiled-in file is malformed, which the tests rule out.
    pub fn embedded() -> Self {
        Self::parse(RUNUP_CSV_TEXT, &format!("{RUNUP_CSV} (embedded)"))
            .unwrap_or_else(|e| panic!("embedded run-up data: {e}"))
    }

    /// Parses CSV text; `origin` names it in errors.
    ///
    /// # Errors
    /// As [`RunupData::load`].
    pub fn parse(text: &str, origin: &str) -> Result<Self, ReferenceError> {
        let source = text
            .lines()
            .filter_map(|l| l.strip_prefix('#'))
            .map(|l| l.strip_prefix(' ').unwrap_or(l).trim_end().to_string())
            .collect();
        let mut reader = csv::ReaderBuilder::new()
            .comment(Some(b'#'))
            .trim(csv::Trim::All)
            .from_reader(text.as_bytes());
        let csv_error = |e: csv::Error| ReferenceError::Csv {
            path: origin.to_string(),
            line: e.position().map_or(0, |p| p.line()),
            message: e.to_string(),
        };
        let headers = reader.headers().map_err(csv_error)?.clone();
        let mut points = Vec::new();
        for record in reader.records() {
            let record = record.map_err(csv_error)?;
            let line = record.position().map_or(0, |p| p.line());
            let point: RunupPoint =
                record
                    .deserialize(Some(&headers))
                    .map_err(|e| ReferenceError::Csv {
                        path: origin.to_string(),
                        line,
                        message: e.to_string(),
                    })?;
            for (name, v) in [("H_over_h", point.h_over_h), ("R_over_h", point.r_over_h)] {
                if !(v.is_finite() && v > 0.0) {
                    return Err(ReferenceError::Invalid {
                        path: origin.to_string(),
                        line,
                        reason: format!("{name} = {v} is not a finite positive number"),
                    });
                }
            }
            points.push(point);
        }
        if points.is_empty() {
            return Err(ReferenceError::Empty {
                path: origin.to_string(),
            });
        }
        Ok(Self { source, points })
    }

    /// R/h of the single measurement at H/h = `h_over_h` (within 1e-9).
    ///
    /// # Errors
    /// No measurement at that H/h, or repeat experiments there (which one
    /// would be arbitrary).
    pub fn single_at(&self, h_over_h: f64) -> anyhow::Result<f64> {
        let at = self.in_range(h_over_h - 1e-9, h_over_h + 1e-9);
        match at.as_slice() {
            [p] => Ok(p.r_over_h),
            [] => anyhow::bail!("no laboratory run-up at H/h = {h_over_h}"),
            _ => anyhow::bail!(
                "{} laboratory run-ups at H/h = {h_over_h}: no single value",
                at.len()
            ),
        }
    }

    /// The points with lo <= H/h <= hi (inclusive), in file order.
    pub fn in_range(&self, lo: f64, hi: f64) -> Vec<RunupPoint> {
        self.points
            .iter()
            .filter(|p| p.h_over_h >= lo && p.h_over_h <= hi)
            .copied()
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_data_has_21_points_16_in_range_and_its_attribution() {
        let data = RunupData::embedded();
        assert_eq!(data.points.len(), 21);
        assert_eq!(data.in_range(0.29, 0.61).len(), 16);
        assert_eq!(
            data.points[0],
            RunupPoint {
                h_over_h: 0.10,
                r_over_h: 0.18
            }
        );
        assert_eq!(
            data.points[20],
            RunupPoint {
                h_over_h: 0.65,
                r_over_h: 1.76
            }
        );
        assert!(data
            .source
            .iter()
            .any(|l| l.contains("Chan") && l.contains("Street")));
        assert!(data
            .source
            .iter()
            .all(|l| !l.starts_with('#') && !l.starts_with(' ')));
        // The two repeat experiments at H/h = 0.55 (docs/method.md §7.3).
        let at_055: Vec<f64> = data
            .in_range(0.55, 0.55)
            .iter()
            .map(|p| p.r_over_h)
            .collect();
        assert_eq!(at_055, vec![1.36, 1.51]);
    }

    #[test]
    fn single_at_finds_one_measurement_and_refuses_repeats() {
        let data = RunupData::parse(
            "H_over_h,R_over_h\n0.30,0.6\n0.41,1.02\n0.55,1.36\n0.55,1.51\n",
            "t.csv",
        )
        .unwrap();
        assert_eq!(data.single_at(0.41).unwrap(), 1.02);
        assert!(data.single_at(0.55).is_err());
        assert!(data.single_at(0.42).is_err());
    }

    #[test]
    fn load_reads_the_workspace_file_identically() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../..")
            .join(RUNUP_CSV);
        assert_eq!(RunupData::load(path).unwrap(), RunupData::embedded());
    }

    #[test]
    fn errors_name_the_file_and_the_line() {
        let text = "# a comment\nH_over_h,R_over_h\n0.1,0.2\n0.3,abc\n";
        let err = RunupData::parse(text, "test.csv").unwrap_err();
        let msg = err.to_string();
        assert!(matches!(err, ReferenceError::Csv { line: 4, .. }), "{msg}");
        assert!(msg.starts_with("test.csv, line 4:"), "{msg}");

        let err = RunupData::parse("H_over_h,R_over_h\n0.1,0.2\nNaN,1.0\n", "t.csv").unwrap_err();
        assert!(
            matches!(err, ReferenceError::Invalid { line: 3, .. }),
            "{err}"
        );

        let err = RunupData::parse("H_over_h,R_wrong\n0.1,0.2\n", "t.csv").unwrap_err();
        assert!(err.to_string().contains("R_over_h"), "{err}");

        let err = RunupData::parse("# only\nH_over_h,R_over_h\n", "t.csv").unwrap_err();
        assert!(matches!(err, ReferenceError::Empty { .. }), "{err}");

        let err = RunupData::load("no-such-dir/runup.csv").unwrap_err();
        assert!(err.to_string().contains("no-such-dir/runup.csv"), "{err}");
    }
}
