//! Running a scene: build it, step [`mps_core::Simulation`] to the end time,
//! sample the probes, write the outputs and `summary.json`.
//!
//! Files in the output directory:
//!
//! - `global.csv`: time, Δt, Courant number, PPE iterations, particle
//!   counts, energies (always written);
//! - `NAME.csv` for each crest, run-up, pressure and surge-front probe, and
//!   `NAME_tT.TTTT.csv` (x, η) for each time of a profile probe;
//! - `particles.pvd` and `particles_NNNNNN.vtp` when
//!   `output.snapshot_interval > 0` (the first at t = 0);
//! - `failure.vtp`: the particles as they were when a step failed (if
//!   their values are finite);
//! - `summary.json` ([`Summary`]): written with status `running` before the
//!   first step and rewritten at the end, also after an error, so an
//!   interrupted run always leaves one.
//!
//! Timing rules:
//!
//! - Δt is the solver's own (adaptive or fixed); the run stops at the first
//!   step whose end time reaches `numerics.end_time`, so **the last step
//!   overshoots the end time by less than one Δt** (Δt is not clipped: a
//!   shorter last step would change the Courant number of that step only).
//! - The CSV series get a row at t = 0, at the first step ending at or after
//!   each multiple of `output.sample_interval` (0: every step), and at the
//!   final step; the `time_s` column is the actual time of the row.
//! - Values at listed times (crest, surge front, profiles) are linear
//!   interpolations between the two steps bracketing each time, so they are
//!   not biased by the step size.
//! - Run-up maxima and pressure time averages use every step (the average
//!   weighted by Δt), not only the sampled rows.

use std::fs;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use mps_core::{ConfigError, Particles, Simulation, StepError, StepRecord, Vec2};
use serde::Serialize;

use crate::output::{write_vtp, OutputError, SeriesWriter, SnapshotWriter};
use crate::probe::{self, Counts, Crest, SurfacePoint};
use crate::scene::{Prepared, PressureEstimator, ProbeSpec, Scene, SceneError, WallSide, Warning};

/// Where a run is, passed to the progress callback after every step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// Simulated time, s.
    pub time: f64,
    /// End time of the run, s.
    pub end_time: f64,
    /// Steps done.
    pub steps: usize,
    /// Δt of the last step, s.
    pub dt: f64,
    /// Courant number of the last step.
    pub courant: f64,
    /// Wall-clock time since the first step started.
    pub elapsed: Duration,
}

/// Options of [`run`].
#[derive(Default)]
pub struct RunOptions<'a> {
    /// Output directory; None: the scene's ([`Scene::output_dir`]).
    pub out_dir: Option<PathBuf>,
    /// Stop after this many steps (status `step_limit`); None: run to the
    /// end time. For smoke tests.
    pub max_steps: Option<usize>,
    /// Called after every step.
    pub progress: Option<&'a mut dyn FnMut(&Progress)>,
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "state", rename_all = "snake_case")]
pub enum Status {
    /// Still running (the summary written before the first step).
    Running,
    /// Reached the end time.
    Completed,
    /// Stopped at the step limit of [`RunOptions::max_steps`].
    StepLimit {
        /// The limit.
        steps: usize,
    },
    /// Stopped by an error.
    Stopped {
        /// The step that failed, if a step failed.
        step: Option<usize>,
        /// The particle concerned, if any.
        particle: Option<usize>,
        /// What went wrong and what to change.
        message: String,
    },
}

/// A crest at one time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CrestAt {
    /// Time, s.
    pub time: f64,
    /// Crest position, m.
    pub x: f64,
    /// Crest height above still water, m.
    pub height: f64,
}

/// A front position at one time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FrontAt {
    /// Time, s.
    pub time: f64,
    /// Front position x, m.
    pub x: f64,
}

/// A profile written at one time.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ProfileAt {
    /// Time, s.
    pub time: f64,
    /// CSV file (relative to the output directory).
    pub file: String,
    /// Columns in the profile.
    pub columns: usize,
}

/// A pressure average over a time window.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PressureAverage {
    /// Window start, s.
    pub from: f64,
    /// Window end, s.
    pub to: f64,
    /// Time covered by steps with a value (less than to − from if the run
    /// stopped early), s.
    pub covered: f64,
    /// Δt-weighted mean pressure, Pa.
    pub mean_pa: f64,
    /// mean_pa / hydrostatic_pa (when the hydrostatic pressure is > 0).
    pub over_hydrostatic: Option<f64>,
}

/// What each probe reduces to.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ProbeSummary {
    /// Crest tracker.
    Crest {
        /// Probe name.
        name: String,
        /// Crest at the listed times reached.
        at: Vec<CrestAt>,
        /// Crest at the end of the run.
        last: Option<CrestAt>,
    },
    /// Run-up gauge.
    Runup {
        /// Probe name.
        name: String,
        /// Which wall.
        wall: WallSide,
        /// Maximum run-up R above still water over every step, m.
        max_m: Option<f64>,
        /// R / h.
        max_over_depth: Option<f64>,
        /// Time of the maximum, s.
        time_of_max: Option<f64>,
    },
    /// Surface profiles.
    Profile {
        /// Probe name.
        name: String,
        /// The profiles written.
        at: Vec<ProfileAt>,
    },
    /// Pressure probe.
    Pressure {
        /// Probe name.
        name: String,
        /// The point, m.
        point: [f64; 2],
        /// Hydrostatic pressure ρ g (still level − y) at the point, Pa.
        hydrostatic_pa: f64,
        /// Pressure at the end of the run, Pa.
        last_pa: Option<f64>,
        /// Time average, if a window was given.
        average: Option<PressureAverage>,
    },
    /// Surge front.
    SurgeFront {
        /// Probe name.
        name: String,
        /// Front at the listed times reached.
        at: Vec<FrontAt>,
        /// Front at the end of the run.
        last: Option<FrontAt>,
    },
}

/// Global figures of a run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct GlobalSummary {
    /// Fluid particles at the start.
    pub fluid_initial: usize,
    /// Fluid particles at the end.
    pub fluid_final: usize,
    /// Kinetic energy at the start, J/m.
    pub kinetic_initial: f64,
    /// Kinetic energy at the end, J/m.
    pub kinetic_final: f64,
    /// Largest kinetic energy of any step, J/m.
    pub kinetic_max: f64,
    /// Potential energy at the end minus at the start, J/m.
    pub potential_change: f64,
    /// Smallest Δt, s.
    pub dt_min: f64,
    /// Largest Δt, s.
    pub dt_max: f64,
    /// Largest Courant number of any step.
    pub courant_max: f64,
    /// PPE iterations, all steps.
    pub ppe_iterations_total: usize,
    /// Most PPE iterations of one step.
    pub ppe_iterations_max: usize,
    /// Fluid particles stopped or put back by the tank faces, summed over
    /// all steps (`numerics.wall_faces`; 0 when off).
    pub wall_contacts_total: usize,
}

/// `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Version of the solver (the mps-cases crate).
    pub solver_version: String,
    /// Scene name.
    pub scene_name: String,
    /// FNV-1a 64-bit hash of the resolved scene's TOML text, without the
    /// output directory (`fnv1a64:` + 16 hex digits).
    pub scene_hash: String,
    /// The resolved scene (every default written out).
    pub scene: Scene,
    /// Validation warnings.
    pub warnings: Vec<Warning>,
    /// How the run ended.
    pub status: Status,
    /// Wall-clock time, s.
    pub wall_time_s: f64,
    /// Steps completed (a failed step is not counted).
    pub steps: usize,
    /// Simulated time reached by the completed steps, s.
    pub simulated_time_s: f64,
    /// Initial particles by kind.
    pub particles: Counts,
    /// Still-water level of the lattice, m.
    pub still_level_m: f64,
    /// Global figures.
    pub global: GlobalSummary,
    /// Probe figures, in the scene's order.
    pub probes: Vec<ProbeSummary>,
    /// Files written (relative to the output directory).
    pub files: Vec<String>,
}

/// Why a run failed. Outputs written before the failure stay valid, and
/// `summary.json` records it (except for [`RunError::Scene`] and a failure
/// to create the output directory).
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The scene is invalid.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The solver refused the options.
    #[error("scene `{scene}`: {source}")]
    Config {
        /// Scene name.
        scene: String,
        /// The solver's message.
        source: ConfigError,
    },
    /// A step failed.
    #[error("scene `{scene}` stopped at t = {time:.5} s: {source} (outputs up to then are in {dir}; summary.json records the failure)", dir = out_dir.display())]
    Step {
        /// Scene name.
        scene: String,
        /// Simulated time before the failed step, s.
        time: f64,
        /// The solver's error: which step, which particle, what went wrong.
        source: StepError,
        /// The output directory.
        out_dir: PathBuf,
    },
    /// Writing an output failed.
    #[error("scene `{scene}`: {source}")]
    Output {
        /// Scene name.
        scene: String,
        /// The writer's error, naming the file.
        source: OutputError,
    },
}

/// FNV-1a, 64 bit.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The hash of a scene recorded in summaries: [`fnv1a64`] of the resolved
/// scene's TOML without the output directory.
pub fn scene_hash(scene: &Scene) -> String {
    let mut s = scene.resolved();
    s.output.directory = None;
    format!("fnv1a64:{:016x}", fnv1a64(s.to_toml().as_bytes()))
}

/// Runs `scene` to its end time (see the [module docs](self)).
pub fn run(scene: &Scene, options: RunOptions<'_>) -> Result<Summary, RunError> {
    run_prepared(scene.prepare()?, options)
}

/// Runs a scene that [`Scene::prepare`] checked and built.
pub fn run_prepared(prepared: Prepared<'_>, options: RunOptions<'_>) -> Result<Summary, RunError> {
    let Prepared {
        scene,
        particles,
        config,
        warnings,
    } = prepared;
    let out_dir = options
        .out_dir
        .clone()
        .unwrap_or_else(|| scene.output_dir());
    let mut resolved = scene.resolved();
    resolved.output.directory = Some(out_dir.clone());
    let name = scene.name.clone();
    let out_err = |source| RunError::Output {
        scene: name.clone(),
        source,
    };
    fs::create_dir_all(&out_dir)
        .map_err(OutputError::io(&out_dir))
        .map_err(out_err)?;
    let counts0 = probe::counts(&particles);
    let mut summary = Summary {
        solver_version: env!("CARGO_PKG_VERSION").to_owned(),
        scene_name: scene.name.clone(),
        scene_hash: scene_hash(scene),
        scene: resolved,
        warnings,
        status: Status::Running,
        wall_time_s: 0.0,
        steps: 0,
        simulated_time_s: 0.0,
        particles: counts0,
        still_level_m: scene.still_level(),
        global: GlobalSummary::default(),
        probes: Vec::new(),
        files: Vec::new(),
    };
    write_summary(&out_dir, &summary).map_err(out_err)?;
    let sim = Simulation::new(particles, config).map_err(|source| RunError::Config {
        scene: name.clone(),
        source,
    })?;
    let mut runner = Runner::new(scene, sim, &out_dir, &summary.scene_hash).map_err(out_err)?;
    let started = Instant::now();
    let outcome = runner.run(options.max_steps, options.progress, started);
    summary.wall_time_s = started.elapsed().as_secs_f64();
    summary.steps = runner.sim.steps();
    summary.simulated_time_s = runner.sim.time();
    summary.global = runner.global;
    if !summary.global.dt_min.is_finite() {
        summary.global.dt_min = 0.0;
    }
    summary.probes = runner.probes.iter().map(|p| p.summary()).collect();
    summary.files = runner.files.clone();
    let result = match outcome {
        Ok(status) => {
            summary.status = status;
            Ok(())
        }
        Err(Failure::Step { time, error }) => {
            let (step, particle) = step_and_particle(&error);
            // The solver counts only completed steps (summary.steps above).
            summary.simulated_time_s = time;
            summary.status = Status::Stopped {
                step: Some(step),
                particle,
                message: error.to_string(),
            };
            let fail = out_dir.join("failure.vtp");
            if write_vtp(&fail, runner.sim.time(), &runner.sim.particles).is_ok() {
                summary.files.push("failure.vtp".into());
            }
            Err(RunError::Step {
                scene: name.clone(),
                time,
                source: error,
                out_dir: out_dir.clone(),
            })
        }
        Err(Failure::Output(source)) => {
            summary.status = Status::Stopped {
                step: None,
                particle: None,
                message: source.to_string(),
            };
            Err(RunError::Output {
                scene: name.clone(),
                source,
            })
        }
    };
    summary.files.push("summary.json".into());
    write_summary(&out_dir, &summary).map_err(out_err)?;
    result.map(|()| summary)
}

fn step_and_particle(e: &StepError) -> (usize, Option<usize>) {
    match *e {
        StepError::NonFinite { step, particle, .. }
        | StepError::LeftDomain { step, particle, .. } => (step, Some(particle)),
        StepError::CourantExceeded { step, .. } | StepError::Ppe { step, .. } => (step, None),
    }
}

/// Writes `summary.json` atomically (temporary file, then rename).
fn write_summary(dir: &Path, summary: &Summary) -> Result<(), OutputError> {
    let path = dir.join("summary.json");
    let tmp = dir.join(".summary.json.tmp");
    let mut text = serde_json::to_string_pretty(summary).expect("summary serialises to JSON");
    text.push('\n');
    fs::write(&tmp, text).map_err(OutputError::io(&tmp))?;
    fs::rename(&tmp, &path).map_err(OutputError::io(&path))
}

enum Failure {
    Step { time: f64, error: StepError },
    Output(OutputError),
}

impl From<OutputError> for Failure {
    fn from(e: OutputError) -> Self {
        Failure::Output(e)
    }
}

/// What a probe needs to look at the particles.
#[derive(Clone, Copy)]
struct Geometry {
    l0: f64,
    still_level: f64,
    depth: f64,
    rho_g: f64,
}

/// Per-state cache of the main body.
struct Frame<'a> {
    particles: &'a Particles,
    geo: Geometry,
    body: Option<Vec<usize>>,
}

impl<'a> Frame<'a> {
    fn new(particles: &'a Particles, geo: Geometry) -> Self {
        Self {
            particles,
            geo,
            body: None,
        }
    }

    fn body(&mut self) -> &[usize] {
        let (p, l0) = (self.particles, self.geo.l0);
        self.body.get_or_insert_with(|| probe::main_body(p, l0))
    }

    fn profile(&mut self) -> Vec<SurfacePoint> {
        let geo = self.geo;
        let p = self.particles;
        probe::surface_profile(p, self.body(), geo.l0, geo.still_level)
    }

    fn crest(&mut self, window: usize) -> Option<Crest> {
        let l0 = self.geo.l0;
        probe::crest_fit(&self.profile(), l0, window)
    }

    fn front(&mut self) -> Option<f64> {
        let p = self.particles;
        probe::surge_front(p, self.body())
    }

    fn runup(&mut self, wall_x: f64, band: f64) -> Option<f64> {
        let (p, level) = (self.particles, self.geo.still_level);
        probe::runup(p, self.body(), wall_x, band, level)
    }
}

/// A value at a listed time, interpolated between the states before and
/// after the step that crosses it.
#[derive(Clone)]
enum Listed {
    Crest(Option<Crest>),
    Front(Option<f64>),
    Profile(Vec<SurfacePoint>),
}

fn lerp(a: f64, b: f64, s: f64) -> f64 {
    a + (b - a) * s
}

fn interpolate(before: Listed, after: Listed, s: f64) -> Listed {
    match (before, after) {
        (Listed::Crest(a), Listed::Crest(b)) => Listed::Crest(match (a, b) {
            (Some(a), Some(b)) => Some(Crest {
                x: lerp(a.x, b.x, s),
                height: lerp(a.height, b.height, s),
            }),
            (a, b) => {
                if s < 0.5 {
                    a.or(b)
                } else {
                    b.or(a)
                }
            }
        }),
        (Listed::Front(a), Listed::Front(b)) => Listed::Front(match (a, b) {
            (Some(a), Some(b)) => Some(lerp(a, b, s)),
            (a, b) => {
                if s < 0.5 {
                    a.or(b)
                } else {
                    b.or(a)
                }
            }
        }),
        (Listed::Profile(a), Listed::Profile(b)) => {
            // Merge by column; a column present on one side only keeps its value.
            let mut out: Vec<SurfacePoint> = Vec::with_capacity(a.len().max(b.len()));
            let (mut i, mut j) = (0, 0);
            let key = |p: &SurfacePoint, l0: f64| (p.x / l0).round() as i64;
            let l0 = a
                .windows(2)
                .chain(b.windows(2))
                .map(|w| w[1].x - w[0].x)
                .fold(f64::INFINITY, f64::min);
            let l0 = if l0.is_finite() && l0 > 0.0 { l0 } else { 1.0 };
            while i < a.len() || j < b.len() {
                match (a.get(i), b.get(j)) {
                    (Some(pa), Some(pb)) if key(pa, l0) == key(pb, l0) => {
                        out.push(SurfacePoint {
                            x: pa.x,
                            eta: lerp(pa.eta, pb.eta, s),
                        });
                        i += 1;
                        j += 1;
                    }
                    (Some(pa), Some(pb)) if key(pa, l0) < key(pb, l0) => {
                        out.push(*pa);
                        i += 1;
                    }
                    (Some(_), Some(pb)) => {
                        out.push(*pb);
                        j += 1;
                    }
                    (Some(pa), None) => {
                        out.push(*pa);
                        i += 1;
                    }
                    (None, Some(pb)) => {
                        out.push(*pb);
                        j += 1;
                    }
                    (None, None) => break,
                }
            }
            Listed::Profile(out)
        }
        (_, after) => after,
    }
}

/// One probe's writer and reductions.
struct ProbeState {
    spec: ProbeSpec,
    series: Option<SeriesWriter>,
    /// Listed times not yet reached, ascending.
    pending: Vec<f64>,
    crest_at: Vec<CrestAt>,
    front_at: Vec<FrontAt>,
    profiles: Vec<ProfileAt>,
    last_crest: Option<CrestAt>,
    last_front: Option<FrontAt>,
    runup_max: Option<(f64, f64)>,
    last_pressure: Option<f64>,
    /// (Σ p Δt, Σ Δt) inside the averaging window.
    pressure_sum: (f64, f64),
    wall_x: f64,
    geo: Geometry,
}

impl ProbeState {
    fn summary(&self) -> ProbeSummary {
        let name = self.spec.name().to_owned();
        match &self.spec {
            ProbeSpec::Crest { .. } => ProbeSummary::Crest {
                name,
                at: self.crest_at.clone(),
                last: self.last_crest,
            },
            ProbeSpec::Runup { wall, .. } => ProbeSummary::Runup {
                name,
                wall: *wall,
                max_m: self.runup_max.map(|m| m.1),
                max_over_depth: self
                    .runup_max
                    .filter(|_| self.geo.depth > 0.0)
                    .map(|m| m.1 / self.geo.depth),
                time_of_max: self.runup_max.map(|m| m.0),
            },
            ProbeSpec::Profile { .. } => ProbeSummary::Profile {
                name,
                at: self.profiles.clone(),
            },
            ProbeSpec::Pressure { point, average, .. } => {
                let hydrostatic = self.geo.rho_g * (self.geo.still_level - point[1]).max(0.0);
                let average = average.map(|[from, to]| {
                    let (sum, covered) = self.pressure_sum;
                    let mean = if covered > 0.0 { sum / covered } else { 0.0 };
                    PressureAverage {
                        from,
                        to,
                        covered,
                        mean_pa: mean,
                        over_hydrostatic: (hydrostatic > 0.0 && covered > 0.0)
                            .then(|| mean / hydrostatic),
                    }
                });
                ProbeSummary::Pressure {
                    name,
                    point: *point,
                    hydrostatic_pa: hydrostatic,
                    last_pa: self.last_pressure,
                    average,
                }
            }
            ProbeSpec::SurgeFront { .. } => ProbeSummary::SurgeFront {
                name,
                at: self.front_at.clone(),
                last: self.last_front,
            },
        }
    }

    fn pressure(&self, p: &Particles) -> Option<f64> {
        match self.spec {
            ProbeSpec::Pressure {
                point,
                radius,
                estimator,
                ..
            } => pressure_probe(p, point, radius * self.geo.l0, estimator),
            _ => None,
        }
    }

    /// The value this probe reports at a listed time, from one state.
    fn listed(&self, frame: &mut Frame<'_>) -> Listed {
        match self.spec {
            ProbeSpec::Crest { window, .. } => Listed::Crest(frame.crest(window)),
            ProbeSpec::SurgeFront { .. } => Listed::Front(frame.front()),
            _ => Listed::Profile(frame.profile()),
        }
    }
}

fn pressure_probe(
    p: &Particles,
    point: [f64; 2],
    radius: f64,
    estimator: PressureEstimator,
) -> Option<f64> {
    probe::pressure_at(p, Vec2::new(point[0], point[1]), radius, estimator)
}

struct Runner<'s> {
    scene: &'s Scene,
    sim: Simulation,
    dir: PathBuf,
    geo: Geometry,
    probes: Vec<ProbeState>,
    global_csv: SeriesWriter,
    global: GlobalSummary,
    snapshots: Option<SnapshotWriter>,
    files: Vec<String>,
    mass: f64,
}

impl<'s> Runner<'s> {
    fn new(scene: &'s Scene, sim: Simulation, dir: &Path, hash: &str) -> Result<Self, OutputError> {
        let geo = Geometry {
            l0: scene.spacing(),
            still_level: scene.still_level(),
            depth: scene.fluid.depth,
            rho_g: scene.fluid.density * scene.fluid.gravity,
        };
        let head = format!(
            "scene {} ({hash}), mps-cases {}",
            scene.name,
            env!("CARGO_PKG_VERSION")
        );
        let level = format!(
            "elevations are above the still-water level of the lattice, y = {} m",
            geo.still_level
        );
        let mut files = Vec::new();
        let global_csv = SeriesWriter::create_with_comments(
            dir.join("global.csv"),
            &[
                &head,
                "global figures after each sampled step (dt, courant, ppe_iterations: of that step; 0 at t = 0)",
                "energies are per metre of depth; potential energy from y = 0 (the bed's wall row)",
            ],
            &[
                ("time", "s"),
                ("dt", "s"),
                ("courant", ""),
                ("ppe_iterations", ""),
                ("fluid", ""),
                ("surface", ""),
                ("max_speed", "m/s"),
                ("kinetic_energy", "J/m"),
                ("potential_energy", "J/m"),
            ],
        )?;
        files.push("global.csv".into());
        let mut probes = Vec::new();
        for spec in &scene.probes {
            let name = spec.name();
            let path = dir.join(format!("{name}.csv"));
            let series = match spec {
                ProbeSpec::Crest { .. } => Some(SeriesWriter::create_with_comments(
                    &path,
                    &[
                        &head,
                        "crest tracker: top of each lattice column of the main fluid body; crest = vertex of the least-squares parabola over the columns around the highest running mean (probe::crest_fit)",
                        &level,
                    ],
                    &[("time", "s"), ("crest_x", "m"), ("crest_height", "m")],
                )?),
                ProbeSpec::Runup { wall, band, .. } => Some(SeriesWriter::create_with_comments(
                    &path,
                    &[
                        &head,
                        &format!(
                            "run-up on the {} wall (x = {} m): highest main-body fluid particle within {band} l0 of the wall; max_runup over every step so far",
                            match wall { WallSide::Left => "left", WallSide::Right => "right" },
                            scene.wall_x(*wall)
                        ),
                        &level,
                    ],
                    &[("time", "s"), ("runup", "m"), ("max_runup", "m")],
                )?),
                ProbeSpec::Pressure {
                    point,
                    radius,
                    estimator,
                    ..
                } => Some(SeriesWriter::create_with_comments(
                    &path,
                    &[
                        &head,
                        &format!(
                            "pressure at ({}, {}) m: {} of fluid and wall particles within {radius} l0 (quartic spline weight)",
                            point[0],
                            point[1],
                            match estimator {
                                PressureEstimator::KernelAverage => "kernel-weighted average",
                                PressureEstimator::LinearFit => "weighted least-squares linear fit",
                            }
                        ),
                    ],
                    &[("time", "s"), ("pressure", "Pa")],
                )?),
                ProbeSpec::SurgeFront { .. } => Some(SeriesWriter::create_with_comments(
                    &path,
                    &[
                        &head,
                        "surge front: largest x of the main fluid body (fluid particles linked closer than 1.5 l0, largest group)",
                    ],
                    &[("time", "s"), ("front_x", "m")],
                )?),
                ProbeSpec::Profile { .. } => None,
            };
            if series.is_some() {
                files.push(format!("{name}.csv"));
            }
            let mut pending: Vec<f64> = spec.times().to_vec();
            pending.sort_by(f64::total_cmp);
            pending.dedup();
            let wall_x = match spec {
                ProbeSpec::Runup { wall, .. } => scene.wall_x(*wall),
                _ => 0.0,
            };
            probes.push(ProbeState {
                spec: spec.clone(),
                series,
                pending,
                crest_at: Vec::new(),
                front_at: Vec::new(),
                profiles: Vec::new(),
                last_crest: None,
                last_front: None,
                runup_max: None,
                last_pressure: None,
                pressure_sum: (0.0, 0.0),
                wall_x,
                geo,
            });
        }
        let snapshots = if scene.output.snapshot_interval > 0.0 {
            Some(SnapshotWriter::new(dir, "particles")?)
        } else {
            None
        };
        let mass = sim.particle_mass();
        Ok(Self {
            scene,
            sim,
            dir: dir.to_path_buf(),
            geo,
            probes,
            global_csv,
            global: GlobalSummary::default(),
            snapshots,
            files,
            mass,
        })
    }

    fn run(
        &mut self,
        max_steps: Option<usize>,
        mut progress: Option<&mut dyn FnMut(&Progress)>,
        started: Instant,
    ) -> Result<Status, Failure> {
        let end = self.scene.numerics.end_time;
        let sample = self.scene.output.sample_interval;
        let snap = self.scene.output.snapshot_interval;
        let g = self.scene.fluid.gravity;
        let g0 = probe::global(&self.sim.particles, 0.0, self.mass, g, None);
        self.global = GlobalSummary {
            fluid_initial: g0.counts.fluid,
            fluid_final: g0.counts.fluid,
            kinetic_initial: g0.kinetic_energy,
            kinetic_final: g0.kinetic_energy,
            kinetic_max: g0.kinetic_energy,
            dt_min: f64::INFINITY,
            ..Default::default()
        };
        let potential0 = g0.potential_energy;
        self.sample(None)?;
        self.listed_at_start()?;
        if let Some(w) = self.snapshots.as_mut() {
            w.write(0.0, &self.sim.particles)?;
            self.files.push("particles.pvd".into());
        }
        let mut next_sample = sample;
        let mut next_snap = snap;
        let mut last_sampled = true;
        let mut last_rec: Option<StepRecord> = None;
        let status = loop {
            if self.sim.time() >= end {
                break Status::Completed;
            }
            if max_steps.is_some_and(|m| self.sim.steps() >= m) {
                break Status::StepLimit {
                    steps: self.sim.steps(),
                };
            }
            let t0 = self.sim.time();
            let dt = self.sim.next_dt();
            // Listed times this step crosses: values before the step.
            let crossing: Vec<(usize, f64, Listed)> = {
                let mut frame = Frame::new(&self.sim.particles, self.geo);
                let mut out = Vec::new();
                for (k, pr) in self.probes.iter().enumerate() {
                    for &t in pr.pending.iter().take_while(|&&t| t <= t0 + dt) {
                        out.push((k, t, pr.listed(&mut frame)));
                    }
                }
                out
            };
            let rec = match self.sim.step() {
                Ok(rec) => rec,
                Err(error) => {
                    self.global.potential_change =
                        probe::energy(&self.sim.particles, self.mass, g).1 - potential0;
                    return Err(Failure::Step { time: t0, error });
                }
            };
            self.after_step(&rec, t0, crossing)?;
            last_rec = Some(rec);
            let t = rec.time;
            last_sampled = false;
            if t >= next_sample || t >= end {
                self.sample(Some(&rec))?;
                last_sampled = true;
                next_sample = advance(next_sample, sample, t);
            }
            if let Some(w) = self.snapshots.as_mut() {
                if t >= next_snap {
                    w.write(t, &self.sim.particles)?;
                    next_snap = advance(next_snap, snap, t);
                }
            }
            self.global.potential_change = rec.potential_energy - potential0;
            if let Some(cb) = progress.as_mut() {
                cb(&Progress {
                    time: t,
                    end_time: end,
                    steps: rec.step,
                    dt: rec.dt,
                    courant: rec.courant,
                    elapsed: started.elapsed(),
                });
            }
        };
        if !last_sampled {
            self.sample(last_rec.as_ref())?;
        }
        Ok(status)
    }

    /// Listed times at t = 0 (or before the first step's start).
    fn listed_at_start(&mut self) -> Result<(), OutputError> {
        let t0 = self.sim.time();
        let mut frame = Frame::new(&self.sim.particles, self.geo);
        let mut done = Vec::new();
        for (k, pr) in self.probes.iter().enumerate() {
            for &t in pr.pending.iter().take_while(|&&t| t <= t0) {
                done.push((k, t, pr.listed(&mut frame)));
            }
        }
        for (k, t, v) in done {
            self.record_listed(k, t, v)?;
        }
        Ok(())
    }

    fn after_step(
        &mut self,
        rec: &StepRecord,
        t0: f64,
        crossing: Vec<(usize, f64, Listed)>,
    ) -> Result<(), OutputError> {
        let gs = &mut self.global;
        gs.fluid_final = rec.fluid;
        gs.kinetic_final = rec.kinetic_energy;
        gs.kinetic_max = gs.kinetic_max.max(rec.kinetic_energy);
        gs.dt_min = gs.dt_min.min(rec.dt);
        gs.dt_max = gs.dt_max.max(rec.dt);
        gs.courant_max = gs.courant_max.max(rec.courant);
        gs.ppe_iterations_total += rec.ppe_iterations;
        gs.ppe_iterations_max = gs.ppe_iterations_max.max(rec.ppe_iterations);
        gs.wall_contacts_total += rec.wall_contacts;
        let t = rec.time;
        let mut done = Vec::new();
        {
            let p = &self.sim.particles;
            let mut frame = Frame::new(p, self.geo);
            for pr in self.probes.iter_mut() {
                match pr.spec {
                    ProbeSpec::Runup { band, .. } => {
                        if let Some(r) = frame.runup(pr.wall_x, band * pr.geo.l0) {
                            if pr.runup_max.is_none_or(|m| r > m.1) {
                                pr.runup_max = Some((t, r));
                            }
                        }
                    }
                    ProbeSpec::Pressure {
                        average: Some([from, to]),
                        ..
                    } => {
                        // Steps ending inside the window, weighted by the
                        // part of Δt inside it.
                        let w = (t.min(to) - t0.max(from)).max(0.0);
                        if w > 0.0 && t > from {
                            if let Some(v) = pr.pressure(p) {
                                pr.pressure_sum.0 += v * w;
                                pr.pressure_sum.1 += w;
                            }
                        }
                    }
                    _ => {}
                }
            }
            for (k, time, before) in crossing {
                let after = self.probes[k].listed(&mut frame);
                let s = if t > t0 {
                    ((time - t0) / (t - t0)).clamp(0.0, 1.0)
                } else {
                    1.0
                };
                done.push((k, time, interpolate(before, after, s)));
            }
        }
        for (k, time, v) in done {
            self.record_listed(k, time, v)?;
        }
        Ok(())
    }

    fn record_listed(&mut self, k: usize, time: f64, value: Listed) -> Result<(), OutputError> {
        let pr = &mut self.probes[k];
        if let Some(pos) = pr.pending.iter().position(|&t| t == time) {
            pr.pending.remove(pos);
        }
        match value {
            Listed::Crest(Some(c)) => pr.crest_at.push(CrestAt {
                time,
                x: c.x,
                height: c.height,
            }),
            Listed::Front(Some(x)) => pr.front_at.push(FrontAt { time, x }),
            Listed::Profile(points) => {
                let file = format!("{}_t{time:.4}.csv", pr.spec.name());
                let mut w = SeriesWriter::create_with_comments(
                    self.dir.join(&file),
                    &[
                        &format!("scene {}, free-surface profile at t = {time} s (interpolated between the two steps around it)", self.scene.name),
                        "eta: top of each lattice column (width l0) of the main fluid body, above the still-water level",
                        &format!("still-water level of the lattice: y = {} m", self.geo.still_level),
                    ],
                    &[("x", "m"), ("eta", "m")],
                )?;
                for pt in &points {
                    w.push(&[pt.x, pt.eta])?;
                }
                pr.profiles.push(ProfileAt {
                    time,
                    file: file.clone(),
                    columns: points.len(),
                });
                self.files.push(file);
            }
            Listed::Crest(None) | Listed::Front(None) => {}
        }
        Ok(())
    }

    /// One row of every series at the current state.
    fn sample(&mut self, rec: Option<&StepRecord>) -> Result<(), OutputError> {
        let t = self.sim.time();
        let p = &self.sim.particles;
        let g = probe::global(p, t, self.mass, self.scene.fluid.gravity, rec);
        self.global_csv.push(&[
            t,
            g.dt,
            g.courant,
            g.ppe_iterations as f64,
            g.counts.fluid as f64,
            g.surface as f64,
            g.max_speed,
            g.kinetic_energy,
            g.potential_energy,
        ])?;
        let mut frame = Frame::new(p, self.geo);
        for pr in self.probes.iter_mut() {
            let pressure = pr.pressure(p);
            let Some(w) = pr.series.as_mut() else {
                continue;
            };
            match pr.spec {
                ProbeSpec::Crest { window, .. } => {
                    if let Some(c) = frame.crest(window) {
                        w.push(&[t, c.x, c.height])?;
                        pr.last_crest = Some(CrestAt {
                            time: t,
                            x: c.x,
                            height: c.height,
                        });
                    }
                }
                ProbeSpec::Runup { band, .. } => {
                    if let Some(r) = frame.runup(pr.wall_x, band * pr.geo.l0) {
                        if pr.runup_max.is_none_or(|m| r > m.1) {
                            pr.runup_max = Some((t, r));
                        }
                        let max = pr.runup_max.map_or(r, |m| m.1);
                        w.push(&[t, r, max])?;
                    }
                }
                ProbeSpec::Pressure { .. } => {
                    if let Some(v) = pressure {
                        w.push(&[t, v])?;
                        pr.last_pressure = Some(v);
                    }
                }
                ProbeSpec::SurgeFront { .. } => {
                    if let Some(x) = frame.front() {
                        w.push(&[t, x])?;
                        pr.last_front = Some(FrontAt { time: t, x });
                    }
                }
                ProbeSpec::Profile { .. } => {}
            }
        }
        Ok(())
    }
}

/// The next sampling time after `t`: `next` advanced by whole `interval`s
/// (0: sample every step).
fn advance(next: f64, interval: f64, t: f64) -> f64 {
    if interval <= 0.0 {
        return t;
    }
    let mut n = next;
    while n <= t {
        n += interval;
    }
    n
}
