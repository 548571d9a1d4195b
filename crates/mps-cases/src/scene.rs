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

use std::fmt;
use std::path::{Path, PathBuf};

use mps_core::geometry::{dummy_layers_for, ColumnFill, Tank};
use mps_core::{Bounds, Method, Particles, SolverConfig, TankWalls, TimeStep, ValidConfig, Vec2};
use serde::{Deserialize, Serialize};

pub use crate::probe::{
    CrestSpec, GaugeSpec, PressureEstimator, PressureSpec, ProfileSpec, RunupSpec, SurfaceMethod,
    SurgeFrontSpec, WallForceSpec, WaveFitSpec,
};
use crate::solitary::SolitaryWave;

mod checks;
mod overrides;
mod size;

pub use size::{available_memory, gib, SizeEstimate};

pub(crate) use checks::ProbeCheck;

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
    /// A solitary wave (method §6): η(x) = H / cosh²((x − x0) / k), k as
    /// [`SolitaryProfile`] says, fluid in 0 < y ≤ h + η(x), velocity as
    /// [`SolitaryVelocity`] says.
    SolitaryWave {
        /// Wave height H above still water, m (required).
        height: f64,
        /// Crest position x0, m (required).
        crest_x: f64,
        /// Which velocity field. Default `"divergence_free"` (the
        /// consistent scheme's start, method §6, §7.7).
        #[serde(default)]
        velocity: SolitaryVelocity,
        /// The width of the profile. Default `"serre"`.
        #[serde(default)]
        profile: SolitaryProfile,
        /// How the columns are filled up to h + η. Default `"stretched"`
        /// (method §6).
        #[serde(default)]
        columns: ColumnFill,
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
    Paper,
    /// u = c η / (h + η), c the profile's celerity (sqrt(g (h + H)) for the
    /// sech² profiles): mass conservation in the frame moving with the
    /// crest; v = 0.
    MassConsistent,
    /// The mass-consistent u with v = −y ∂u/∂x: divergence-free, and tangent
    /// to the surface in the frame moving with the crest (Serre's field).
    /// The default.
    #[default]
    DivergenceFree,
}

/// Width of the solitary wave's sech² profile (method §6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum SolitaryProfile {
    /// k = sqrt(4 h³ / (3 H)): the first-order (Boussinesq) wave, the paper's.
    FirstOrder,
    /// k = sqrt(4 h² (h + H) / (3 H)): the solitary wave of the Serre
    /// (Green–Naghdi) equations, wider by sqrt(1 + H/h), close to the
    /// higher-order theories' width at large H/h. The default.
    #[default]
    Serre,
    /// The third-order solitary wave of Euler's equations (Grimshaw 1971,
    /// Fenton 1972): sech² with the corrections in ε² s² t², ε³ s² t² and
    /// ε³ s⁴ t², and its celerity; it holds some 9 % less water than Serre's
    /// wave of the same height at H/h = 0.4 (method §6).
    ThirdOrder,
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

impl WallSide {
    /// "left" or "right", as in the scene file.
    pub fn name(self) -> &'static str {
        match self {
            WallSide::Left => "left",
            WallSide::Right => "right",
        }
    }
}

/// One probe. Each writes `NAME.csv` (or, for profiles, one CSV per time)
/// and reduces to figures in `summary.json`. Each kind's fields, defaults
/// and checks live with the probe, in [`crate::probe`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ProbeSpec {
    /// Crest position and height above still water.
    Crest(CrestSpec),
    /// Highest water on a wall above still water.
    Runup(RunupSpec),
    /// Free-surface elevation η(x) at listed times, one CSV per time.
    Profile(ProfileSpec),
    /// Pressure at a point.
    Pressure(PressureSpec),
    /// Leading edge of the main fluid body.
    SurgeFront(SurgeFrontSpec),
    /// Water-surface elevation η(t) at fixed x: wave gauges.
    Gauge(GaugeSpec),
    /// Horizontal force of the water on a wall.
    WallForce(WallForceSpec),
    /// Height, position and width of the fitted sech² wave.
    WaveFit(WaveFitSpec),
}

impl ProbeSpec {
    /// The probe's name.
    pub fn name(&self) -> &str {
        match self {
            ProbeSpec::Crest(s) => &s.name,
            ProbeSpec::Runup(s) => &s.name,
            ProbeSpec::Profile(s) => &s.name,
            ProbeSpec::Pressure(s) => &s.name,
            ProbeSpec::SurgeFront(s) => &s.name,
            ProbeSpec::Gauge(s) => &s.name,
            ProbeSpec::WallForce(s) => &s.name,
            ProbeSpec::WaveFit(s) => &s.name,
        }
    }

    /// The listed times of the probe, s (empty for run-up, pressure and
    /// wall force).
    pub fn times(&self) -> &[f64] {
        match self {
            ProbeSpec::Crest(s) => &s.times,
            ProbeSpec::Profile(s) => &s.times,
            ProbeSpec::SurgeFront(s) => &s.times,
            ProbeSpec::WaveFit(s) => &s.times,
            ProbeSpec::Runup(_)
            | ProbeSpec::Pressure(_)
            | ProbeSpec::Gauge(_)
            | ProbeSpec::WallForce(_) => &[],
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
    /// Interval between checkpoints, s of simulated time. Default 0: none.
    /// At the first step ending at or after each multiple, the run replaces
    /// `checkpoint.bin` in its output directory, from which `mps run
    /// --resume DIR` continues bit for bit (`docs/method.md` §8.4). Not part
    /// of the scene's hash: checkpoints do not change the results.
    #[serde(default)]
    pub checkpoint_interval: f64,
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
            checkpoint_interval: 0.0,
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

crate::checkpoint::persist_fields!(Warning { key, message });

impl crate::checkpoint::Persist for WallSide {
    fn save(&self, e: &mut crate::checkpoint::Encoder) {
        e.put(&(*self == WallSide::Right));
    }
    fn load(
        d: &mut crate::checkpoint::Decoder<'_>,
    ) -> Result<Self, crate::checkpoint::DecodeError> {
        Ok(if d.get::<bool>()? {
            WallSide::Right
        } else {
            WallSide::Left
        })
    }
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

impl Scene {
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

    /// The solitary wave and its velocity field, if that is the initial
    /// condition.
    pub fn solitary(&self) -> Option<(SolitaryWave, SolitaryVelocity)> {
        match self.fluid.initial {
            InitialCondition::SolitaryWave {
                height,
                crest_x,
                velocity,
                profile,
                ..
            } => Some((
                SolitaryWave {
                    depth: self.fluid.depth,
                    height,
                    crest_x,
                    profile,
                },
                velocity,
            )),
            _ => None,
        }
    }

    /// Initial free-surface elevation η(x) above h, m (0 unless a solitary wave).
    pub fn initial_eta(&self, x: f64) -> f64 {
        match self.solitary() {
            Some((wave, _)) => wave.eta(x),
            None => 0.0,
        }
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

    /// The numerics' method choices with Δt_max and the density
    /// reference's relaxation rate written out.
    fn resolved_method(&self) -> Method {
        let mut method = self.numerics.method;
        method.ppe.projection = method.ppe.projection.resolved();
        if let TimeStep::Adaptive { max_dt, .. } = &mut method.time_step {
            *max_dt = self.max_dt();
        }
        method
    }

    /// Checks every value once and builds the initial particles and the
    /// validated solver options: what a run starts from.
    pub fn prepare(&self) -> Result<Prepared<'_>, SceneError> {
        let (config, warnings) = self.checked()?;
        // Before any particle is built: a slip of the spacing must not
        // exhaust the machine.
        if let Some(available) = available_memory() {
            self.size_estimate().fits(available, &self.file_label())?;
        }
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
            InitialCondition::SolitaryWave { columns, .. } => {
                let (wave, field) = self.solitary().expect("a solitary wave");
                tank.fill(
                    columns,
                    &mut p,
                    0.0,
                    width,
                    |x| h + wave.eta(x),
                    |x, y| {
                        let (u, v) = wave.velocity(field, g, x, y);
                        Vec2::new(u, v)
                    },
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

fn file_label(source: Option<&Path>) -> String {
    source
        .map(|p| p.display().to_string())
        .unwrap_or_else(|| "<string>".into())
}
