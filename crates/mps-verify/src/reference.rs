//! Reference data: laboratory maximum run-up of a solitary wave on a
//! vertical wall (`docs/method.md` §7.3), and the surge front of a dam
//! break (§7.4).
//!
//! The run-up data live in `data/runup_vertical_wall_experiments.csv`, a
//! CSV with `#` header lines that state the source (Chan & Street 1970,
//! J. Comput. Phys. 6:68–94, Fig. 11), how it was digitised and its
//! uncertainty, followed by the columns `H_over_h,R_over_h`. The dam-break
//! front lives in `data/martin_moyce_1952_n2_2_front.csv` (Martin & Moyce
//! 1952, the column of aspect ratio n² = 2), `#` header lines with its
//! source and normalisation, then the columns `T,Z`. Both files are
//! compiled into the crate ([`RunupData::embedded`],
//! [`SurgeFrontData::embedded`]) so the harness runs from any directory.

use std::path::Path;

use serde::de::DeserializeOwned;
use serde::Deserialize;

/// Path of the run-up data relative to the workspace root.
pub const RUNUP_CSV: &str = "data/runup_vertical_wall_experiments.csv";

const RUNUP_CSV_TEXT: &str = include_str!("../../../data/runup_vertical_wall_experiments.csv");

/// Path of the dam-break surge-front data relative to the workspace root.
pub const SURGE_FRONT_CSV: &str = "data/martin_moyce_1952_n2_2_front.csv";

const SURGE_FRONT_CSV_TEXT: &str = include_str!("../../../data/martin_moyce_1952_n2_2_front.csv");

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
        let (text, origin) = read(path.as_ref())?;
        Self::parse(&text, &origin)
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
        let Parsed { source, rows } = parse_points(text, origin, |p: &RunupPoint| {
            [("H_over_h", p.h_over_h), ("R_over_h", p.r_over_h)]
        })?;
        let points = rows.into_iter().map(|(_, p)| p).collect();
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

/// The text of the file `path` and its name for errors.
fn read(path: &Path) -> Result<(String, String), ReferenceError> {
    let origin = path.display().to_string();
    match std::fs::read_to_string(path) {
        Ok(text) => Ok((text, origin)),
        Err(source) => Err(ReferenceError::Io {
            path: origin,
            source,
        }),
    }
}

/// A parsed reference CSV.
struct Parsed<T> {
    /// The `#` header lines without the leading `# `.
    source: Vec<String>,
    /// The rows with their 1-based line numbers.
    rows: Vec<(u64, T)>,
}

/// The header lines and the rows of a reference CSV; every value of a row,
/// named by `values`, must be a finite positive number. `origin` names the
/// text in errors.
fn parse_points<T: DeserializeOwned, const N: usize>(
    text: &str,
    origin: &str,
    values: impl Fn(&T) -> [(&'static str, f64); N],
) -> Result<Parsed<T>, ReferenceError> {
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
        let point: T = record
            .deserialize(Some(&headers))
            .map_err(|e| ReferenceError::Csv {
                path: origin.to_string(),
                line,
                message: e.to_string(),
            })?;
        for (name, v) in values(&point) {
            if !(v.is_finite() && v > 0.0) {
                return Err(ReferenceError::Invalid {
                    path: origin.to_string(),
                    line,
                    reason: format!("{name} = {v} is not a finite positive number"),
                });
            }
        }
        points.push((line, point));
    }
    if points.is_empty() {
        return Err(ReferenceError::Empty {
            path: origin.to_string(),
        });
    }
    Ok(Parsed {
        source,
        rows: points,
    })
}

/// One point of a dam-break surge front, in the normalisation of Martin &
/// Moyce (1952): L the initial column width, n² its height over L.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
pub struct SurgeFrontPoint {
    /// Time T = n t sqrt(g / L) (dimensionless; t sqrt(2 g / L) for
    /// n² = 2); CSV column `T`.
    #[serde(rename = "T")]
    pub t: f64,
    /// Front distance from the back wall over L, Z = x / L; CSV column `Z`.
    #[serde(rename = "Z")]
    pub z: f64,
}

/// The dam-break surge front of Martin & Moyce (1952), column of aspect
/// ratio n² = 2: its provenance and its points in file order.
#[derive(Debug, Clone, PartialEq)]
pub struct SurgeFrontData {
    /// The `#` header lines without the leading `# `: citation,
    /// normalisation, where the numbers were taken from. Reports should
    /// quote them.
    pub source: Vec<String>,
    /// The measurements, in increasing T.
    pub points: Vec<SurgeFrontPoint>,
}

impl SurgeFrontData {
    /// Reads the data from a CSV file with `#` comment lines and the
    /// columns `T,Z`.
    ///
    /// # Errors
    /// As [`RunupData::load`], and T not strictly increasing.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ReferenceError> {
        let (text, origin) = read(path.as_ref())?;
        Self::parse(&text, &origin)
    }

    /// The copy of [`SURGE_FRONT_CSV`] compiled into the crate.
    ///
    /// # Panics
    /// Only if the compiled-in file is malformed, which the tests rule out.
    pub fn embedded() -> Self {
        Self::parse(
            SURGE_FRONT_CSV_TEXT,
            &format!("{SURGE_FRONT_CSV} (embedded)"),
        )
        .unwrap_or_else(|e| panic!("embedded surge-front data: {e}"))
    }

    /// Parses CSV text; `origin` names it in errors.
    ///
    /// # Errors
    /// As [`SurgeFrontData::load`].
    pub fn parse(text: &str, origin: &str) -> Result<Self, ReferenceError> {
        let Parsed { source, rows } =
            parse_points(text, origin, |p: &SurgeFrontPoint| [("T", p.t), ("Z", p.z)])?;
        // The page interpolates the model at each T: distinct times, in order.
        if let Some(w) = rows.windows(2).find(|w| w[1].1.t <= w[0].1.t) {
            return Err(ReferenceError::Invalid {
                path: origin.to_string(),
                line: w[1].0,
                reason: format!(
                    "T = {} does not increase on the previous row's T = {}",
                    w[1].1.t, w[0].1.t
                ),
            });
        }
        let points = rows.into_iter().map(|(_, p)| p).collect();
        Ok(Self { source, points })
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
    fn embedded_surge_front_parses_is_monotone_and_quotes_its_source() {
        let data = SurgeFrontData::embedded();
        assert_eq!(data.points.len(), 15);
        assert_eq!(data.points[0], SurgeFrontPoint { t: 0.41, z: 1.11 });
        assert_eq!(data.points[14], SurgeFrontPoint { t: 3.33, z: 4.11 });
        // The front only advances: T and Z both increase.
        assert!(data
            .points
            .windows(2)
            .all(|w| w[1].t > w[0].t && w[1].z > w[0].z));
        assert!(data
            .source
            .iter()
            .any(|l| l.contains("Martin") && l.contains("Moyce")));
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../..")
            .join(SURGE_FRONT_CSV);
        assert_eq!(SurgeFrontData::load(path).unwrap(), data);
    }

    #[test]
    fn surge_front_times_must_increase() {
        let err = SurgeFrontData::parse("T,Z\n0.5,1.2\n0.5,1.3\n", "t.csv").unwrap_err();
        assert!(
            matches!(err, ReferenceError::Invalid { line: 3, .. })
                && err.to_string().contains("does not increase"),
            "{err}"
        );
        let err = SurgeFrontData::parse("T,Y\n0.5,1.2\n", "t.csv").unwrap_err();
        assert!(err.to_string().contains('Z'), "{err}");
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
