//! A scene: everything a run needs, read from one TOML file.
//!
//! ```toml
//! name = "solitary_channel"
//!
//! [domain]
//! width = 7.5          # m, wall row to wall row
//! wall_height = 1.0    # m
//!
//! [fluid]
//! depth = 0.5          # m
//! initial = { kind = "solitary_wave", height = 0.2, crest_x = 2.5, velocity = "paper" }
//!
//! [numerics]
//! particle_spacing = 0.045454545454545456   # m (= 0.5 / 11)
//! end_time = 1.0                            # s
//! viscosity = { kind = "none" }
//!
//! [[probes]]
//! kind = "crest"
//! name = "crest"
//! times = [0.24, 0.51, 0.75, 1.0]
//!
//! [output]
//! sample_interval = 0.01   # s
//! ```
//!
//! Every field states its unit and default below; required fields say so.
//! Unknown keys are errors. The one resolution knob is
//! `numerics.particle_spacing`: the radii of influence are multiples of it and
//! the time-step bound follows from it, so any scene can be refined with
//! `--set numerics.particle_spacing=...`.
//!
//! Coordinates follow [`mps_core::geometry`]: the bed's wall row is y = 0,
//! the left wall's column x = 0, the right wall's x = `domain.width`; fluid
//! sits on the lattice x = i l0, y = k l0 (i, k ≥ 1), so a depth h that is a
//! multiple of l0 puts the top row at y = h.

use std::collections::HashSet;
use std::fmt;
use std::path::{Path, PathBuf};

use mps_core::geometry::{dummy_layers_for, Tank};
use mps_core::{
    Bounds, ConfigError, Method, Particles, SolverConfig, TankWalls, TimeStep, ValidConfig, Vec2,
};
use serde::{Deserialize, Serialize};

use crate::solitary::SolitaryWave;

/// Largest target Courant number Cr = Δt V_max / l0 accepted for the
/// adaptive time step, and largest `max_courant` of a fixed one.
///
/// The explicit predictor and the particle motion of MPS become unstable
/// well before Cr = 1 (a particle would cross its neighbour's spacing in one
/// step); 0.5 is the usual hard ceiling. `docs/method.md` §3.6 (the paper) recommends
/// Cr ≤ 0.1, so values above [`COURANT_RECOMMENDED`] pass with a warning.
pub const COURANT_LIMIT: f64 = 0.5;

/// Courant number above which validation warns (method §3.6: Cr ≤ 0.1).
pub const COURANT_RECOMMENDED: f64 = 0.1;

/// Fewest particle spacings per wave height, column width or height, and
/// still-water depth that validation accepts.
pub const MIN_PARTICLES_PER_HEIGHT: f64 = 4.0;

/// Breaking limit of a solitary wave, H/h (McCowan 1894: 0.78); above it the
/// initial condition is not a wave of permanent form, so validation warns.
pub const BREAKING_LIMIT: f64 = 0.78;

/// Fraction of H at which the tail of a solitary wave counts as its end:
/// validation warns when η at a wall exceeds it (the wave is truncated).
pub const TAIL_FRACTION: f64 = 0.01;

/// A complete scene (see the [module docs](self)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Name of the scene (required); names the default output directory
    /// `out/<name>` and the summary. Letters, digits, `_`, `-` and `.`.
    pub name: String,
    /// The tank.
    pub domain: Domain,
    /// The water and its initial state.
    pub fluid: Fluid,
    /// Resolution, methods and run length.
    pub numerics: Numerics,
    /// Probes sampled during the run. Default: none (the global series
    /// `global.csv` is always written).
    #[serde(default)]
    pub probes: Vec<ProbeSpec>,
    /// Where and how often to write. Default: see [`Output`].
    #[serde(default)]
    pub output: Output,
    /// The file the scene was read from, for error messages (not part of
    /// the scene's data).
    #[serde(skip)]
    pub source: Option<PathBuf>,
}

/// A rectangular tank with vertical walls (built by [`mps_core::geometry::Tank`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Domain {
    /// Inner width, wall row to wall row, m (required). Should be a multiple
    /// of the spacing; otherwise the right wall sits at the nearest multiple
    /// (warning).
    pub width: f64,
    /// Height of the side walls above the bed, m (required); must exceed the
    /// highest initial water level.
    pub wall_height: f64,
    /// Room above the walls, m, in which fluid may splash; a fluid particle
    /// leaving the box (tank + wall layers, up to `wall_height + headroom`)
    /// stops the run with `StepError::LeftDomain`. Default: `wall_height`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub headroom: Option<f64>,
}

/// The fluid and its initial condition.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fluid {
    /// Density ρ, kg/m³. Default 1000 (fresh water).
    #[serde(default = "default_density")]
    pub density: f64,
    /// Gravity g, m/s², acting in −y. Default 9.81.
    #[serde(default = "default_gravity")]
    pub gravity: f64,
    /// Still-water depth h, m (required): > 0, except for a dam break,
    /// where 0 means a dry bed and h > 0 a wet bed of that depth.
    pub depth: f64,
    /// Initial condition. Default `{ kind = "still_water" }`.
    #[serde(default)]
    pub initial: InitialCondition,
}

fn default_density() -> f64 {
    1000.0
}
fn default_gravity() -> f64 {
    9.81
}

/// The initial state of the water.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum InitialCondition {
    /// Water at rest, 0 < y ≤ h across the tank.
    #[default]
    StillWater,
    /// A solitary wave (method §6): η(x) = H / cosh²((x − x0) / sqrt(4h³/(3H))),
    /// fluid in 0 < y ≤ h + η(x), horizontal velocity uniform over the depth
    /// (see [`SolitaryVelocity`]), v = 0.
    SolitaryWave {
        /// Wave height H above still water, m (required).
        height: f64,
        /// Crest position x0, m (required).
        crest_x: f64,
        /// Which velocity profile. Default `"paper"`.
        #[serde(default)]
        velocity: SolitaryVelocity,
    },
    /// A water column against the left wall, 0 < x ≤ `column_width`,
    /// 0 < y ≤ `column_height`, at rest; beyond it water of `fluid.depth`
    /// (0: a dry bed).
    DamBreak {
        /// Width of the column, m (required).
        column_width: f64,
        /// Height of the column, m (required).
        column_height: f64,
    },
}

/// Horizontal velocity of the solitary-wave initial condition (method §6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum SolitaryVelocity {
    /// The paper's u = (η / h) sqrt(g h); larger than the mass-consistent
    /// value by sqrt(1 + H/h) at the crest.
    #[default]
    Paper,
    /// u = c η / (h + η), c = sqrt(g (h + H)): mass conservation in the frame
    /// moving with the crest.
    MassConsistent,
}

/// Resolution, method choices and run length.
///
/// Not `deny_unknown_fields` (serde cannot combine it with `flatten`): the
/// scene's reader refuses unknown keys itself (see [`Scene::from_toml_str`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Numerics {
    /// Initial particle spacing l0, m (required): the one resolution knob.
    pub particle_spacing: f64,
    /// End of the run, s (required, > 0).
    pub end_time: f64,
    /// Kernel, radii, viscosity, surface threshold, collision, time step,
    /// pressure solve, gradient and skin, as keys of this table; each
    /// default is [`Method::default`]'s. The time step's `max_dt` defaults to
    /// Cr l0 / sqrt(g h_max), h_max the highest initial water level (the
    /// long-wave celerity there); a Cr above [`COURANT_LIMIT`] is an error.
    #[serde(flatten)]
    pub method: Method,
    /// Keep fluid on the inner side of the tank's wall rows as well
    /// ([`mps_core::TankWalls`]: the collision rule applied to the
    /// continuous faces, which extend upwards without limit). Default true;
    /// false leaves containment to the wall particles alone, through which
    /// fast particles can slip.
    #[serde(default = "yes")]
    pub wall_faces: bool,
}

fn yes() -> bool {
    true
}

/// A tank wall.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WallSide {
    /// The wall at x = 0.
    Left,
    /// The wall at x = `domain.width`.
    Right,
}

/// How a pressure probe estimates p at its point from nearby particles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum PressureEstimator {
    /// Σ w_j p_j / Σ w_j (quartic spline weight of radius `radius`).
    /// Biased by the pressure gradient when the neighbourhood is one-sided
    /// (a point on the bed sees only the water above it).
    #[default]
    KernelAverage,
    /// Weighted least-squares fit p ≈ a + b (x − x_p) + c (y − y_p) with the
    /// same weights; the estimate is a. Exact for a linear (e.g.
    /// hydrostatic) field even on a one-sided neighbourhood.
    LinearFit,
}

/// One probe. Each writes `NAME.csv` (or, for profiles, one CSV per time)
/// and reduces to figures in `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ProbeSpec {
    /// Crest position and height above still water
    /// ([`crate::probe::crest_fit`]).
    Crest {
        /// Probe name (required): the file stem of its CSV.
        name: String,
        /// Half-width of the fit window, in columns (l0): the parabola is
        /// fitted to 2 × window + 1 columns. Default 3; 0 takes the highest
        /// column and its two neighbours only.
        #[serde(default = "default_crest_window")]
        window: usize,
        /// Times, s, at which the summary reports the crest (interpolated
        /// between the two steps around each time). Default none.
        #[serde(default)]
        times: Vec<f64>,
    },
    /// Highest water on a wall above still water ([`crate::probe::runup`]).
    Runup {
        /// Probe name (required).
        name: String,
        /// Which wall (required): `"left"` or `"right"`.
        wall: WallSide,
        /// Width of the band next to the wall, in units of l0. Default 1.5.
        #[serde(default = "default_band")]
        band: f64,
    },
    /// Free-surface elevation η(x) at listed times
    /// ([`crate::probe::surface_profile`]), one CSV per time.
    Profile {
        /// Probe name (required).
        name: String,
        /// Times, s (required, at least one).
        times: Vec<f64>,
    },
    /// Pressure at a point ([`crate::probe::pressure_at`]).
    Pressure {
        /// Probe name (required).
        name: String,
        /// The point (x, y), m (required), inside the tank.
        point: [f64; 2],
        /// Radius of the weight, in units of l0. Default 2.5.
        #[serde(default = "default_pressure_radius")]
        radius: f64,
        /// Estimator. Default `"kernel_average"`.
        #[serde(default)]
        estimator: PressureEstimator,
        /// Time window [from, to], s, over which the summary averages the
        /// pressure (every step, weighted by Δt). Default: no average.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        average: Option<[f64; 2]>,
    },
    /// Leading edge of the main fluid body ([`crate::probe::surge_front`]).
    SurgeFront {
        /// Probe name (required).
        name: String,
        /// Times, s, at which the summary reports the front (interpolated).
        /// Default none.
        #[serde(default)]
        times: Vec<f64>,
    },
}

fn default_crest_window() -> usize {
    3
}
fn default_band() -> f64 {
    1.5
}
fn default_pressure_radius() -> f64 {
    2.5
}

impl ProbeSpec {
    /// The probe's name.
    pub fn name(&self) -> &str {
        match self {
            ProbeSpec::Crest { name, .. }
            | ProbeSpec::Runup { name, .. }
            | ProbeSpec::Profile { name, .. }
            | ProbeSpec::Pressure { name, .. }
            | ProbeSpec::SurgeFront { name, .. } => name,
        }
    }

    /// The listed times of the probe, s (empty for run-up and pressure).
    pub fn times(&self) -> &[f64] {
        match self {
            ProbeSpec::Crest { times, .. }
            | ProbeSpec::Profile { times, .. }
            | ProbeSpec::SurgeFront { times, .. } => times,
            ProbeSpec::Runup { .. } | ProbeSpec::Pressure { .. } => &[],
        }
    }
}

/// What is written, where and how often.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Output {
    /// Output directory. Default `out/<name>`, relative to the working
    /// directory; `mps run --out DIR` overrides it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub directory: Option<PathBuf>,
    /// Interval between VTK snapshots, s. Default 0: none.
    #[serde(default)]
    pub snapshot_interval: f64,
    /// Interval between rows of the probe CSVs, s. Default 0.01; 0 writes
    /// every step.
    #[serde(default = "default_sample_interval")]
    pub sample_interval: f64,
}

fn default_sample_interval() -> f64 {
    0.01
}

impl Default for Output {
    fn default() -> Self {
        Self {
            directory: None,
            snapshot_interval: 0.0,
            sample_interval: default_sample_interval(),
        }
    }
}

/// Something valid but doubtful about a scene.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Warning {
    /// The key concerned, e.g. `fluid.initial.height`.
    pub key: String,
    /// What is doubtful and what to do about it.
    pub message: String,
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "`{}`: {}", self.key, self.message)
    }
}

/// Why a scene could not be read, overridden, validated or built.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file could not be read.
    #[error("{path}: {source}", path = path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The TOML is malformed or does not describe a scene (unknown key,
    /// missing field, wrong type); the message says where.
    #[error("{file}: {message}")]
    Parse {
        /// The file (or `<string>`).
        file: String,
        /// The parser's message, naming the key.
        message: String,
    },
    /// A `--set KEY=VALUE` override could not be applied.
    #[error("{file}: override `{spec}`: {message}")]
    Override {
        /// The file (or `<string>`).
        file: String,
        /// The override as given.
        spec: String,
        /// What is wrong, naming the key.
        message: String,
    },
    /// A value is out of range.
    #[error("{file}: `{key}`: {message}")]
    Invalid {
        /// The file (or `<string>`).
        file: String,
        /// The key, e.g. `numerics.particle_spacing`.
        key: String,
        /// What is wrong and what to change.
        message: String,
    },
}

/// The TOML value of an override's right-hand side: a TOML value if it
/// parses as one, else (a bare word such as `koshizuka1996`) a string.
fn parse_value(text: &str) -> Result<toml::Value, String> {
    let text = text.trim();
    if text.is_empty() {
        return Err("empty value".into());
    }
    match toml::from_str::<toml::Table>(&format!("v = {text}")) {
        Ok(mut t) => Ok(t.remove("v").expect("key v was just parsed")),
        Err(e) => {
            let bare = text
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.' | '/'));
            if bare {
                Ok(toml::Value::String(text.to_owned()))
            } else {
                Err(format!(
                    "value `{text}` is not a TOML value: {}",
                    e.message()
                ))
            }
        }
    }
}

/// Sets the dotted `key` in `table` to `value`, creating missing tables on
/// the way. A numeric segment indexes an array (`probes.0.radius`).
fn set_dotted(table: &mut toml::Table, key: &str, value: toml::Value) -> Result<(), String> {
    let parts: Vec<&str> = key.split('.').map(str::trim).collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(format!("key `{key}` has an empty segment"));
    }
    let (last, parents) = parts.split_last().expect("split yields one part at least");
    let Some((first, rest)) = parents.split_first() else {
        table.insert((*last).to_owned(), value);
        return Ok(());
    };
    let mut cursor: &mut toml::Value = table
        .entry((*first).to_owned())
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    for (depth, part) in rest.iter().enumerate() {
        let at = &parents[..=depth];
        cursor = match cursor {
            toml::Value::Table(t) => t
                .entry((*part).to_owned())
                .or_insert_with(|| toml::Value::Table(toml::Table::new())),
            toml::Value::Array(a) => index(a, part, at)?,
            _ => return Err(not_a_table(at, part)),
        };
    }
    match cursor {
        toml::Value::Table(t) => {
            t.insert((*last).to_owned(), value);
        }
        toml::Value::Array(a) => *index(a, last, parents)? = value,
        _ => return Err(not_a_table(parents, last)),
    }
    Ok(())
}

fn index<'a>(
    a: &'a mut [toml::Value],
    part: &str,
    at: &[&str],
) -> Result<&'a mut toml::Value, String> {
    let path = at.join(".");
    let Ok(i) = part.parse::<usize>() else {
        return Err(format!(
            "`{path}` is a list: index it with a number, e.g. `{path}.0`"
        ));
    };
    let len = a.len();
    a.get_mut(i).ok_or_else(|| {
        format!("`{path}.{i}`: index {i} is out of range (the list has {len} entries)")
    })
}

fn not_a_table(at: &[&str], part: &str) -> String {
    format!(
        "`{}` is a value, not a table: it has no key `{part}`",
        at.join(".")
    )
}

/// The first key of `input` that `known` (the scene written back out, every
/// field present) lacks: a key that deserialisation ignored, as
/// `(dotted path, the nearest known key at that level)`.
///
/// Serde cannot refuse these itself: `deny_unknown_fields` does not combine
/// with the `flatten` of [`Numerics::method`], and it is not enforced on the
/// variants of internally tagged enums (a `gamma` under `ppe.source = { kind
/// = "number_density" }` passes silently). `serde_ignored` misses both as
/// well (such keys are buffered, never handed to it as ignored), so every
/// scene is compared with its serialisation instead.
fn unknown_key(
    input: &toml::Table,
    known: &toml::Table,
    at: &str,
) -> Option<(String, Option<String>)> {
    for (k, v) in input {
        let path = if at.is_empty() {
            k.clone()
        } else {
            format!("{at}.{k}")
        };
        let Some(w) = known.get(k) else {
            return Some((path, nearest_key(k, known)));
        };
        match (v, w) {
            (toml::Value::Table(a), toml::Value::Table(b)) => {
                if let Some(found) = unknown_key(a, b, &path) {
                    return Some(found);
                }
            }
            (toml::Value::Array(a), toml::Value::Array(b)) => {
                for (i, (x, y)) in a.iter().zip(b).enumerate() {
                    if let (toml::Value::Table(x), toml::Value::Table(y)) = (x, y) {
                        if let Some(found) = unknown_key(x, y, &format!("{path}.{i}")) {
                            return Some(found);
                        }
                    }
                }
            }
            _ => {}
        }
    }
    None
}

/// The key of `known` closest to `key` (at most 2 edits, or one of them
/// starts with the other), if any.
fn nearest_key(key: &str, known: &toml::Table) -> Option<String> {
    known
        .keys()
        .map(|k| (edit_distance(key, k), k))
        .filter(|(d, k)| *d <= 2 || k.starts_with(key) || key.starts_with(k.as_str()))
        .min_by_key(|(d, _)| *d)
        .map(|(_, k)| k.clone())
}

/// Levenshtein distance of two short strings, in characters.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let next = (diagonal + usize::from(ca != cb))
                .min(row[j] + 1)
                .min(row[j + 1] + 1);
            diagonal = row[j + 1];
            row[j + 1] = next;
        }
    }
    row[b.len()]
}

/// `Err` naming the first key of `input` that `scene` does not have.
fn refuse_unknown_keys(input: &toml::Table, scene: &Scene) -> Result<(), String> {
    let known = toml::Table::try_from(scene).expect("a scene serialises to TOML");
    match unknown_key(input, &known, "") {
        None => Ok(()),
        Some((key, nearest)) => {
            let hint = nearest.map_or(String::new(), |k| format!("did you mean `{k}`? "));
            Err(format!(
                "unknown key `{key}`: no such field here ({hint}check the spelling, and that it belongs to the chosen `kind`)"
            ))
        }
    }
}

/// Deserialises a scene from TOML text and refuses keys it ignored.
fn scene_from_text(text: &str) -> Result<Scene, toml::de::Error> {
    let input: toml::Table = toml::from_str(text)?;
    let scene: Scene = toml::from_str(text).map_err(|e| match method_key_error(&input) {
        Some(message) => serde::de::Error::custom(message),
        None => e,
    })?;
    refuse_unknown_keys(&input, &scene).map_err(serde::de::Error::custom)?;
    Ok(scene)
}

/// Deserialises a scene from a table and refuses keys it ignored.
fn scene_from_table(table: toml::Table) -> Result<Scene, String> {
    let scene: Scene = table.clone().try_into().map_err(|e: toml::de::Error| {
        method_key_error(&table).unwrap_or_else(|| e.message().trim_end().to_owned())
    })?;
    refuse_unknown_keys(&table, &scene)?;
    Ok(scene)
}

/// The first `[numerics]` key whose value [`Method`] cannot take, and why:
/// `flatten` buffers the table, so serde's own error does not name the key.
fn method_key_error(input: &toml::Table) -> Option<String> {
    let numerics = input.get("numerics")?.as_table()?;
    numerics.iter().find_map(|(key, value)| {
        let one = toml::Table::from_iter([(key.clone(), value.clone())]);
        one.try_into::<Method>()
            .err()
            .map(|e| format!("`numerics.{key}`: {}", e.message().trim_end()))
    })
}

impl Scene {
    /// Parses a scene from TOML text (no overrides).
    pub fn from_toml_str(text: &str) -> Result<Self, SceneError> {
        Self::from_toml_str_with(text, &[], None)
    }

    /// Reads a scene file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, SceneError> {
        Self::load_with(path, &[])
    }

    /// Reads a scene file and applies `KEY=VALUE` overrides in order
    /// (see [`Scene::apply_override`]).
    pub fn load_with(path: impl AsRef<Path>, overrides: &[String]) -> Result<Self, SceneError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str_with(&text, overrides, Some(path))
    }

    /// Parses TOML text and applies overrides; `source` names the file in
    /// error messages.
    ///
    /// If the text alone is a valid scene, each override is applied to the
    /// complete scene (defaults filled in), so `numerics.radii.laplacian=4`
    /// works without a `[numerics.radii]` table in the file; otherwise the
    /// overrides are set in the file's table before it is read, so an
    /// override can supply a field the file lacks.
    pub fn from_toml_str_with(
        text: &str,
        overrides: &[String],
        source: Option<&Path>,
    ) -> Result<Self, SceneError> {
        let file = file_label(source);
        let parse_err = |e: toml::de::Error| SceneError::Parse {
            file: file.clone(),
            message: e.to_string().trim_end().to_owned(),
        };
        match scene_from_text(text) {
            Ok(mut scene) => {
                scene.source = source.map(Path::to_path_buf);
                for spec in overrides {
                    scene.apply_override(spec)?;
                }
                Ok(scene)
            }
            Err(e) if overrides.is_empty() => Err(parse_err(e)),
            Err(first) => {
                let mut table: toml::Table = toml::from_str(text).map_err(parse_err)?;
                for spec in overrides {
                    let (key, value) =
                        split_override(spec).map_err(|message| SceneError::Override {
                            file: file.clone(),
                            spec: spec.clone(),
                            message,
                        })?;
                    set_dotted(&mut table, key, value).map_err(|message| SceneError::Override {
                        file: file.clone(),
                        spec: spec.clone(),
                        message,
                    })?;
                }
                let mut scene = scene_from_table(table).map_err(|e| SceneError::Parse {
                    file: file.clone(),
                    message: format!(
                        "{e} (after the overrides {}; without them: {})",
                        overrides.join(" "),
                        first.message()
                    ),
                })?;
                scene.source = source.map(Path::to_path_buf);
                Ok(scene)
            }
        }
    }

    /// Applies one override `KEY=VALUE`, e.g.
    /// `numerics.particle_spacing=0.02` or
    /// `numerics.viscosity={ kind = "constant_eddy", nu_t = 0.002 }`.
    ///
    /// The scene is written to a TOML table, the dotted key set (missing
    /// tables are created; a numeric segment indexes a list, as in
    /// `probes.0.radius`), and the table read back. VALUE is parsed as a TOML
    /// value; a bare word that is not one (`koshizuka1996`) is taken as a
    /// string. An unknown key is an error naming it; on any error the scene
    /// is left unchanged.
    pub fn apply_override(&mut self, spec: &str) -> Result<(), SceneError> {
        let file = file_label(self.source.as_deref());
        let err = |message: String| SceneError::Override {
            file: file.clone(),
            spec: spec.to_owned(),
            message,
        };
        let (key, value) = split_override(spec).map_err(err)?;
        let mut table = toml::Table::try_from(&*self).map_err(|e| err(e.to_string()))?;
        set_dotted(&mut table, key, value).map_err(err)?;
        let mut scene = scene_from_table(table).map_err(|e| {
            // A message that starts with a key names it already.
            err(if e.starts_with('`') {
                e
            } else {
                format!("`{key}`: {e}")
            })
        })?;
        scene.source = self.source.take();
        *self = scene;
        Ok(())
    }

    /// The label of the scene's file in messages (`<string>` if none).
    pub fn file_label(&self) -> String {
        file_label(self.source.as_deref())
    }

    /// Particle spacing l0, m.
    pub fn spacing(&self) -> f64 {
        self.numerics.particle_spacing
    }

    /// Dummy layers behind each wall: [`dummy_layers_for`] the larger radius.
    pub fn dummy_layers(&self) -> usize {
        let r = &self.numerics.method.radii;
        dummy_layers_for(r.number_density.max(r.laplacian))
    }

    /// The tank of the lattice.
    pub fn tank(&self) -> Tank {
        Tank {
            width: self.domain.width,
            wall_height: self.domain.wall_height,
            l0: self.spacing(),
            dummy_layers: self.dummy_layers(),
        }
    }

    /// x of the right wall's column, m: `domain.width` rounded to a multiple
    /// of l0.
    pub fn right_wall_x(&self) -> f64 {
        self.tank().columns() as f64 * self.spacing()
    }

    /// x of a wall, m.
    pub fn wall_x(&self, wall: WallSide) -> f64 {
        match wall {
            WallSide::Left => 0.0,
            WallSide::Right => self.right_wall_x(),
        }
    }

    /// Still-water level of the lattice, m: the top row at or below h
    /// (h itself when it is a multiple of l0). Probes measure elevations
    /// above it, so still water reads η = 0 at any spacing.
    pub fn still_level(&self) -> f64 {
        let l0 = self.spacing();
        (self.fluid.depth / l0 + 1e-6).floor() * l0
    }

    /// Highest initial water level, m (h + H for a solitary wave, the
    /// larger of column height and depth for a dam break).
    pub fn max_initial_level(&self) -> f64 {
        let h = self.fluid.depth;
        match self.fluid.initial {
            InitialCondition::StillWater => h,
            InitialCondition::SolitaryWave { height, .. } => h + height,
            InitialCondition::DamBreak { column_height, .. } => column_height.max(h),
        }
    }

    /// Headroom above the walls, m (default: the wall height).
    pub fn headroom(&self) -> f64 {
        self.domain.headroom.unwrap_or(self.domain.wall_height)
    }

    /// Δt_max of the adaptive step, s: as given, or Cr l0 / sqrt(g h_max).
    /// None for a fixed step.
    pub fn max_dt(&self) -> Option<f64> {
        match self.numerics.method.time_step {
            TimeStep::Adaptive {
                courant, max_dt, ..
            } => Some(max_dt.unwrap_or_else(|| {
                courant * self.spacing() / (self.fluid.gravity * self.max_initial_level()).sqrt()
            })),
            TimeStep::Fixed { .. } => None,
        }
    }

    /// The output directory: `output.directory` or `out/<name>`.
    pub fn output_dir(&self) -> PathBuf {
        self.output
            .directory
            .clone()
            .unwrap_or_else(|| Path::new("out").join(&self.name))
    }

    /// The scene with every derived default written out (Δt_max, headroom,
    /// output directory): what a run records.
    pub fn resolved(&self) -> Scene {
        let mut s = self.clone();
        s.numerics.method = self.resolved_method();
        s.domain.headroom = Some(self.headroom());
        s.output.directory = Some(self.output_dir());
        s
    }

    /// The resolved scene as TOML text.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a scene always serialises to TOML")
    }

    /// The solitary-wave parameters, if that is the initial condition:
    /// (H, x0, velocity profile).
    fn solitary(&self) -> Option<(f64, f64, SolitaryVelocity)> {
        match self.fluid.initial {
            InitialCondition::SolitaryWave {
                height,
                crest_x,
                velocity,
            } => Some((height, crest_x, velocity)),
            _ => None,
        }
    }

    /// Initial free-surface elevation η(x) above h, m (0 unless a solitary wave).
    pub fn initial_eta(&self, x: f64) -> f64 {
        match self.solitary() {
            Some((big_h, x0, _)) => solitary_wave(self.fluid.depth, big_h, x0).eta(x),
            None => 0.0,
        }
    }

    /// Checks every value; returns the warnings, or the first error. Each
    /// message names the file and the key, and says what to change.
    pub fn validate(&self) -> Result<Vec<Warning>, SceneError> {
        self.checked().map(|(_, warnings)| warnings)
    }

    /// The one place a scene is checked: its own rules, then the solver's
    /// ([`SolverConfig::validate`]), whose errors are named by scene key.
    fn checked(&self) -> Result<(ValidConfig, Vec<Warning>), SceneError> {
        let mut v = Validator {
            file: self.file_label(),
            warnings: Vec::new(),
        };
        self.check(&mut v)?;
        self.check_time_step(&mut v)?;
        self.check_probes(&mut v)?;
        let config = self
            .solver_config()
            .validate()
            .map_err(|e| v.error(scene_key(&e), e.message))?;
        Ok((config, v.warnings))
    }

    fn check(&self, v: &mut Validator) -> Result<(), SceneError> {
        let name_ok = !self.name.is_empty()
            && self
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'))
            && self.name != "."
            && self.name != "..";
        if !name_ok {
            return Err(v.error(
                "name",
                format!(
                    "{:?} must be non-empty and use only letters, digits, `_`, `-` and `.` (it names the output directory)",
                    self.name
                ),
            ));
        }
        let l0 = self.spacing();
        v.positive("numerics.particle_spacing", l0, "m")?;
        v.positive("numerics.end_time", self.numerics.end_time, "s")?;
        v.positive("fluid.density", self.fluid.density, "kg/m³")?;
        v.positive("fluid.gravity", self.fluid.gravity, "m/s²")?;
        v.positive("domain.width", self.domain.width, "m")?;
        v.positive("domain.wall_height", self.domain.wall_height, "m")?;
        if let Some(room) = self.domain.headroom {
            if !(room.is_finite() && room >= 0.0) {
                return Err(v.error(
                    "domain.headroom",
                    format!("must be finite and >= 0 m, got {room}"),
                ));
            }
        }
        let width = self.domain.width;
        let columns = width / l0;
        if columns < 2.0 * MIN_PARTICLES_PER_HEIGHT {
            return Err(v.error(
                "numerics.particle_spacing",
                format!(
                    "{l0} m gives only {columns:.1} spacings across the {width} m tank; use at most {:.4} m",
                    width / (2.0 * MIN_PARTICLES_PER_HEIGHT)
                ),
            ));
        }
        if (columns - columns.round()).abs() > 1e-6 {
            v.warn(
                "domain.width",
                format!(
                    "{width} m is not a multiple of the spacing {l0} m: the right wall sits at x = {:.6} m",
                    self.right_wall_x()
                ),
            );
        }
        let h = self.fluid.depth;
        let dam = matches!(self.fluid.initial, InitialCondition::DamBreak { .. });
        if !h.is_finite() || h < 0.0 || (h == 0.0 && !dam) {
            return Err(v.error(
                "fluid.depth",
                format!("must be > 0 m (0 is allowed only for a dam break on a dry bed), got {h}"),
            ));
        }
        if h > 0.0 {
            let rows = h / l0;
            if rows < MIN_PARTICLES_PER_HEIGHT {
                return Err(v.error(
                    "numerics.particle_spacing",
                    format!(
                        "{l0} m resolves the depth {h} m with only {rows:.1} particles; use at most {:.4} m (h / {MIN_PARTICLES_PER_HEIGHT})",
                        h / MIN_PARTICLES_PER_HEIGHT
                    ),
                ));
            }
            if (rows - rows.round()).abs() > 1e-6 {
                v.warn(
                    "fluid.depth",
                    format!(
                        "{h} m is not a multiple of the spacing {l0} m ({rows:.3} rows): the still-water surface of the lattice is at y = {:.6} m, and probes measure elevations from there",
                        self.still_level()
                    ),
                );
            }
        }
        let level = self.max_initial_level();
        if self.domain.wall_height <= level {
            return Err(v.error(
                "domain.wall_height",
                format!(
                    "{} m is not above the highest initial water level {level:.4} m; raise it (run-up needs room: for a solitary wave about h + 2.5 H)",
                    self.domain.wall_height
                ),
            ));
        }
        match self.fluid.initial {
            InitialCondition::StillWater => {}
            InitialCondition::SolitaryWave {
                height, crest_x, ..
            } => self.check_solitary(v, height, crest_x)?,
            InitialCondition::DamBreak {
                column_width,
                column_height,
            } => {
                v.positive("fluid.initial.column_width", column_width, "m")?;
                v.positive("fluid.initial.column_height", column_height, "m")?;
                if column_width > width - l0 {
                    return Err(v.error(
                        "fluid.initial.column_width",
                        format!(
                            "{column_width} m does not fit the {width} m tank with room to flow; make it at most {:.4} m or widen domain.width",
                            width - l0
                        ),
                    ));
                }
                for (key, size) in [
                    ("fluid.initial.column_width", column_width),
                    ("fluid.initial.column_height", column_height),
                ] {
                    let n = size / l0;
                    if n < MIN_PARTICLES_PER_HEIGHT {
                        return Err(v.error(
                            "numerics.particle_spacing",
                            format!(
                                "{l0} m resolves {key} = {size} m with only {n:.1} particles; use at most {:.4} m",
                                size / MIN_PARTICLES_PER_HEIGHT
                            ),
                        ));
                    }
                }
                if h >= column_height {
                    return Err(v.error(
                        "fluid.depth",
                        format!(
                            "the wet-bed depth {h} m must be below the column height {column_height} m (0 for a dry bed)"
                        ),
                    ));
                }
            }
        }
        if self
            .output
            .directory
            .as_ref()
            .is_some_and(|d| d.as_os_str().is_empty())
        {
            return Err(v.error(
                "output.directory",
                "is empty; omit it for out/<name>".into(),
            ));
        }
        for (key, value) in [
            ("output.snapshot_interval", self.output.snapshot_interval),
            ("output.sample_interval", self.output.sample_interval),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(v.error(
                    key,
                    format!(
                        "must be finite and >= 0 s (0: {}), got {value}",
                        if key.ends_with("snapshot_interval") {
                            "no snapshots"
                        } else {
                            "every step"
                        }
                    ),
                ));
            }
        }
        Ok(())
    }

    fn check_solitary(&self, v: &mut Validator, big_h: f64, x0: f64) -> Result<(), SceneError> {
        let l0 = self.spacing();
        let h = self.fluid.depth;
        let width = self.right_wall_x();
        v.positive("fluid.initial.height", big_h, "m")?;
        let per_height = big_h / l0;
        if per_height < MIN_PARTICLES_PER_HEIGHT {
            return Err(v.error(
                "numerics.particle_spacing",
                format!(
                    "{l0} m is too coarse for the wave height H = {big_h} m: it gets {per_height:.2} particles per wave height, at least {MIN_PARTICLES_PER_HEIGHT} are needed; use a spacing of at most {:.4} m",
                    big_h / MIN_PARTICLES_PER_HEIGHT
                ),
            ));
        }
        let ratio = big_h / h;
        if ratio > BREAKING_LIMIT {
            v.warn(
                "fluid.initial.height",
                format!(
                    "H/h = {ratio:.3} exceeds the breaking limit {BREAKING_LIMIT}: no solitary wave of permanent form exists, expect breaking"
                ),
            );
        }
        if !x0.is_finite() {
            return Err(v.error("fluid.initial.crest_x", format!("must be finite, got {x0}")));
        }
        let k = (4.0 * h * h * h / (3.0 * big_h)).sqrt();
        // Half-width at η = H/2: cosh² = 2.
        let half = k * (2f64.sqrt()).acosh();
        if x0 - half < 0.0 || x0 + half > width {
            let fits = 2.0 * half <= width;
            let advice = if fits {
                format!(
                    "put the crest between {:.3} m and {:.3} m",
                    half,
                    width - half
                )
            } else {
                format!(
                    "the wave's upper half is {:.3} m wide: widen domain.width beyond that",
                    2.0 * half
                )
            };
            return Err(v.error(
                "fluid.initial.crest_x",
                format!(
                    "the wave does not fit the tank: with the crest at x0 = {x0} m the part above H/2 spans {:.3}..{:.3} m, outside 0..{width:.3} m; {advice}",
                    x0 - half,
                    x0 + half
                ),
            ));
        }
        // Tails: warn when η at a wall exceeds TAIL_FRACTION H.
        let tail = k * (1.0 / TAIL_FRACTION).sqrt().acosh();
        let at_left = solitary_wave(h, big_h, x0).eta(0.0) / big_h;
        let at_right = solitary_wave(h, big_h, x0).eta(width) / big_h;
        if at_left > TAIL_FRACTION || at_right > TAIL_FRACTION {
            // ∫ sech² = k tanh: the share of the wave's excess volume inside.
            let inside = 0.5 * (((width - x0) / k).tanh() + (x0 / k).tanh());
            v.warn(
                "fluid.initial.crest_x",
                format!(
                    "the wave is truncated: η = {:.1} % of H at the left wall, {:.1} % at the right wall ({:.0} % of its volume is inside); its tails reach {} % of H {tail:.2} m from the crest, so a whole wave needs x0 in {tail:.2}..{:.2} m{}",
                    100.0 * at_left,
                    100.0 * at_right,
                    100.0 * inside,
                    100.0 * TAIL_FRACTION,
                    width - tail,
                    if 2.0 * tail > width {
                        format!(" (impossible in this {width:.2} m tank)")
                    } else {
                        String::new()
                    }
                ),
            );
        }
        Ok(())
    }

    fn check_time_step(&self, v: &mut Validator) -> Result<(), SceneError> {
        match self.numerics.method.time_step {
            TimeStep::Adaptive {
                courant,
                max_dt,
                viscous_number,
            } => {
                v.positive("numerics.time_step.courant", courant, "")?;
                if courant > COURANT_LIMIT {
                    return Err(v.error(
                        "numerics.time_step.courant",
                        format!(
                            "Cr = {courant} is above the stability limit {COURANT_LIMIT}; use at most {COURANT_LIMIT} (docs/method.md §3.6 recommends {COURANT_RECOMMENDED})"
                        ),
                    ));
                }
                if courant > COURANT_RECOMMENDED {
                    v.warn(
                        "numerics.time_step.courant",
                        format!(
                            "Cr = {courant} is above the recommended {COURANT_RECOMMENDED} (docs/method.md §3.6); expect noisier pressure"
                        ),
                    );
                }
                if let Some(dt) = max_dt {
                    v.positive("numerics.time_step.max_dt", dt, "s")?;
                }
                v.positive("numerics.time_step.viscous_number", viscous_number, "")?;
            }
            TimeStep::Fixed { dt, max_courant } => {
                v.positive("numerics.time_step.dt", dt, "s")?;
                v.positive("numerics.time_step.max_courant", max_courant, "")?;
                if max_courant > COURANT_LIMIT {
                    return Err(v.error(
                        "numerics.time_step.max_courant",
                        format!(
                            "{max_courant} is above the stability limit {COURANT_LIMIT}; use at most {COURANT_LIMIT}"
                        ),
                    ));
                }
                let speed = self.velocity_scale();
                let estimate = dt * speed / self.spacing();
                if estimate > max_courant {
                    v.warn(
                        "numerics.time_step.dt",
                        format!(
                            "Δt = {dt} s with the velocity scale {speed:.3} m/s (free fall from the highest water level, or the initial speed) gives Cr ≈ {estimate:.3} > max_courant = {max_courant}: the run will likely stop; use Δt ≤ {:.3e} s or the adaptive step",
                            max_courant * self.spacing() / speed
                        ),
                    );
                }
            }
        }
        Ok(())
    }

    /// A velocity scale of the flow, m/s: the larger of the free-fall speed
    /// sqrt(2 g h_max) and the initial speed (for the fixed-Δt check).
    pub fn velocity_scale(&self) -> f64 {
        let fall = (2.0 * self.fluid.gravity * self.max_initial_level()).sqrt();
        let initial = match self.solitary() {
            Some((big_h, x0, profile)) => {
                solitary_wave(self.fluid.depth, big_h, x0).velocity(profile, self.fluid.gravity, x0)
            }
            None => 0.0,
        };
        fall.max(initial)
    }

    fn check_probes(&self, v: &mut Validator) -> Result<(), SceneError> {
        let mut names = HashSet::new();
        let end = self.numerics.end_time;
        for (i, probe) in self.probes.iter().enumerate() {
            let key = |field: &str| format!("probes[{i}].{field}");
            let name = probe.name();
            let ok = !name.is_empty()
                && name != "global"
                && name != "summary"
                && name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-'));
            if !ok {
                return Err(v.error(
                    key("name"),
                    format!(
                        "{name:?} must be non-empty, use only letters, digits, `_` and `-` (it is a file name), and not be `global` or `summary`"
                    ),
                ));
            }
            if !names.insert(name.to_owned()) {
                return Err(v.error(
                    key("name"),
                    format!("{name:?} is used by an earlier probe; names must be distinct (they name the CSV files)"),
                ));
            }
            for &t in probe.times() {
                if !(t.is_finite() && (0.0..=end).contains(&t)) {
                    return Err(v.error(
                        key("times"),
                        format!("time {t} s is outside the run 0..{end} s (numerics.end_time)"),
                    ));
                }
            }
            match probe {
                ProbeSpec::Profile { times, .. } if times.is_empty() => {
                    return Err(v.error(key("times"), "list at least one time, s".into()));
                }
                ProbeSpec::Runup { band, .. } if !(band.is_finite() && *band >= 0.5) => {
                    return Err(v.error(
                        key("band"),
                        format!("must be >= 0.5 (units of l0) so the band holds the wall-adjacent column, got {band}"),
                    ));
                }
                ProbeSpec::Pressure {
                    point,
                    radius,
                    average,
                    ..
                } => {
                    let (w, top) = (self.right_wall_x(), self.domain.wall_height);
                    if !(point.iter().all(|c| c.is_finite())
                        && (0.0..=w).contains(&point[0])
                        && (0.0..=top).contains(&point[1]))
                    {
                        return Err(v.error(
                            key("point"),
                            format!(
                                "({}, {}) m is outside the tank 0..{w:.3} × 0..{top} m",
                                point[0], point[1]
                            ),
                        ));
                    }
                    if !(radius.is_finite() && *radius >= 1.0) {
                        return Err(v.error(
                            key("radius"),
                            format!(
                                "must be >= 1 (units of l0) to reach any particle, got {radius}"
                            ),
                        ));
                    }
                    if let Some([a, b]) = *average {
                        if !(a.is_finite() && b.is_finite() && 0.0 <= a && a < b && b <= end) {
                            return Err(v.error(
                                key("average"),
                                format!("[{a}, {b}] s must satisfy 0 <= from < to <= end_time = {end} s"),
                            ));
                        }
                    }
                }
                _ => {}
            }
        }
        Ok(())
    }

    /// The solver options of this scene: the fluid, l0, the numerics'
    /// [`Method`] with Δt_max resolved ([`Scene::max_dt`]), the tank faces
    /// unless `wall_faces = false`, and bounds = the tank box (wall and
    /// dummy layers included) up to `wall_height + headroom`.
    pub fn solver_config(&self) -> SolverConfig {
        let l0 = self.spacing();
        let margin = (self.dummy_layers() as f64 + 1.0) * l0;
        SolverConfig {
            l0,
            density: self.fluid.density,
            gravity: self.fluid.gravity,
            method: self.resolved_method(),
            bounds: Some(Bounds {
                min: [-margin, -margin],
                max: [
                    self.right_wall_x() + margin,
                    self.domain.wall_height + self.headroom(),
                ],
            }),
            walls: self
                .numerics
                .wall_faces
                .then(|| TankWalls::new(0.0, self.right_wall_x(), 0.0)),
        }
    }

    /// The numerics' method choices with Δt_max written out.
    fn resolved_method(&self) -> Method {
        let mut method = self.numerics.method;
        if let TimeStep::Adaptive { max_dt, .. } = &mut method.time_step {
            *max_dt = self.max_dt();
        }
        method
    }

    /// Checks every value once and builds the initial particles and the
    /// validated solver options: what a run starts from.
    pub fn prepare(&self) -> Result<Prepared<'_>, SceneError> {
        let (config, warnings) = self.checked()?;
        Ok(Prepared {
            scene: self,
            particles: self.particles(),
            config,
            warnings,
        })
    }

    /// Validates the scene and builds the initial particles (fluid first,
    /// then walls and dummies) and the solver options.
    pub fn build(&self) -> Result<(Particles, ValidConfig), SceneError> {
        self.prepare().map(|p| (p.particles, p.config))
    }

    /// The initial particles: fluid first, then walls and dummies.
    fn particles(&self) -> Particles {
        let tank = self.tank();
        let mut p = Particles::new();
        let h = self.fluid.depth;
        let (g, width) = (self.fluid.gravity, self.right_wall_x());
        match self.fluid.initial {
            InitialCondition::StillWater => {
                tank.add_fluid(&mut p, 0.0, width, |_| h, |_, _| Vec2::zeros());
            }
            InitialCondition::SolitaryWave {
                height,
                crest_x,
                velocity,
            } => {
                let wave = solitary_wave(h, height, crest_x);
                tank.add_fluid(
                    &mut p,
                    0.0,
                    width,
                    |x| h + wave.eta(x),
                    |x, _| Vec2::new(wave.velocity(velocity, g, x), 0.0),
                );
            }
            InitialCondition::DamBreak {
                column_width,
                column_height,
            } => {
                tank.add_fluid(
                    &mut p,
                    0.0,
                    column_width,
                    |_| column_height,
                    |_, _| Vec2::zeros(),
                );
                if h > 0.0 {
                    let start = column_width + 0.5 * self.spacing();
                    tank.add_fluid(&mut p, start, width, |_| h, |_, _| Vec2::zeros());
                }
            }
        }
        tank.add_walls(&mut p);
        p
    }
}

/// A scene checked and built by [`Scene::prepare`].
#[derive(Debug, Clone)]
pub struct Prepared<'a> {
    /// The scene.
    pub scene: &'a Scene,
    /// The initial particles (fluid first, then walls and dummies).
    pub particles: Particles,
    /// The solver options, validated.
    pub config: ValidConfig,
    /// What validation found doubtful.
    pub warnings: Vec<Warning>,
}

/// The scene key of a solver option: the fluid's and the spacing's have
/// their own tables, the method's are keys of `[numerics]`.
fn scene_key(e: &ConfigError) -> String {
    match e.field.as_str() {
        "l0" => "numerics.particle_spacing".into(),
        "density" | "gravity" => format!("fluid.{}", e.field),
        field if field.starts_with("walls") => "numerics.wall_faces".into(),
        field if field.starts_with("bounds") => "domain".into(),
        field => format!("numerics.{field}"),
    }
}

/// The solitary wave of depth `h`, height `big_h`, crest at `x0`.
fn solitary_wave(h: f64, big_h: f64, x0: f64) -> SolitaryWave {
    SolitaryWave {
        depth: h,
        height: big_h,
        crest_x: x0,
    }
}

fn file_label(source: Option<&Path>) -> String {
    source
        .map(|p| p.display().to_string())
        .unwrap_or_else(|| "<string>".into())
}

fn split_override(spec: &str) -> Result<(&str, toml::Value), String> {
    let Some((key, value)) = spec.split_once('=') else {
        return Err("expected KEY=VALUE, e.g. numerics.particle_spacing=0.02".into());
    };
    let key = key.trim();
    if key.is_empty() {
        return Err("the key before `=` is empty".into());
    }
    Ok((key, parse_value(value)?))
}

struct Validator {
    file: String,
    warnings: Vec<Warning>,
}

impl Validator {
    fn error(&self, key: impl Into<String>, message: String) -> SceneError {
        SceneError::Invalid {
            file: self.file.clone(),
            key: key.into(),
            message,
        }
    }

    fn warn(&mut self, key: &str, message: String) {
        self.warnings.push(Warning {
            key: key.into(),
            message,
        });
    }

    fn positive(&self, key: &str, value: f64, unit: &str) -> Result<(), SceneError> {
        if value.is_finite() && value > 0.0 {
            Ok(())
        } else {
            let unit = if unit.is_empty() {
                String::new()
            } else {
                format!(" {unit}")
            };
            Err(self.error(key, format!("must be finite and > 0{unit}, got {value}")))
        }
    }
}
