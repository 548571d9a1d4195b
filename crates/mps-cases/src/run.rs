//! Running a scene: build it, step [`mps_core::Simulation`] to the end time,
//! sample the probes ([`crate::probe`]), write the outputs and
//! `summary.json`, and return the summary with every series as typed data
//! ([`RunOutput`]). A caller can also watch the particle state after every
//! step ([`RunOptions::observer`]).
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
//! - `checkpoint.bin` when `output.checkpoint_interval > 0`: the state to
//!   continue from with [`resume`] (`mps run --resume DIR`), replaced
//!   atomically at each checkpoint ([`crate::checkpoint`]);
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
//! - A checkpoint is written after the first step ending at or after each
//!   multiple of `output.checkpoint_interval` (after that step's row and
//!   snapshot); a resumed run continues after that step.

use std::fs;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use mps_core::{ConfigError, Simulation, StepError, StepRecord};
use serde::Serialize;

use crate::checkpoint::{
    self, scene_differences, Checkpoint, CheckpointError, Decoder, Encoder, RestoreError, RunLoop,
    SceneMismatch,
};
use crate::output::{write_vtp, OutputError, SnapshotWriter};
use crate::probe::{self, Context, Counts, Frame, GlobalProbe, GlobalSample, Outputs, Probe};
pub use crate::probe::{
    CrestAt, FrontAt, GlobalSummary, PressureAverage, ProbeRecord, ProbeSummary, ProfileAt,
};
use crate::scene::{Prepared, Scene, SceneError, Warning};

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

/// Called after every accepted step with the simulation and the step's
/// record, e.g. to read the particle state during the run. It cannot change
/// the stepping.
pub type StepObserver<'a> = &'a mut dyn FnMut(&Simulation, &StepRecord);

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
    /// Called after every accepted step (after the probes have seen it).
    pub observer: Option<StepObserver<'a>>,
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

/// `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Version of the solver (the mps-cases crate).
    pub solver_version: String,
    /// Scene name.
    pub scene_name: String,
    /// FNV-1a 64-bit hash of the resolved scene's TOML text, without the
    /// output directory and the checkpoint interval (`fnv1a64:` + 16 hex
    /// digits).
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
    /// Kinetic energy the initial projection removed from the initial
    /// velocity, J/m (`numerics.initial_projection`; absent without it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub initial_projection_removed_j_per_m: Option<f64>,
    /// Probe figures, in the scene's order.
    pub probes: Vec<ProbeSummary>,
    /// Files written (relative to the output directory).
    pub files: Vec<String>,
}

/// Field by field with a variant tag first (`crate::stored`).
impl crate::checkpoint::Persist for Status {
    fn save(&self, e: &mut Encoder) {
        match self {
            Status::Running => e.put(&0u8),
            Status::Completed => e.put(&1u8),
            Status::StepLimit { steps } => {
                e.put(&2u8);
                e.put(steps);
            }
            Status::Stopped {
                step,
                particle,
                message,
            } => {
                e.put(&3u8);
                e.put(step);
                e.put(particle);
                e.put(message);
            }
        }
    }
    fn load(d: &mut Decoder<'_>) -> Result<Self, checkpoint::DecodeError> {
        Ok(match d.get::<u8>()? {
            0 => Status::Running,
            1 => Status::Completed,
            2 => Status::StepLimit { steps: d.get()? },
            3 => Status::Stopped {
                step: d.get()?,
                particle: d.get()?,
                message: d.get()?,
            },
            t => return Err(d.error(format!("status tag {t} is not 0–3"))),
        })
    }
}

/// Field by field; the scene as its TOML text, read back by
/// [`Scene::from_toml_str`] (`crate::stored`).
impl crate::checkpoint::Persist for Summary {
    fn save(&self, e: &mut Encoder) {
        e.put(&self.solver_version);
        e.put(&self.scene_name);
        e.put(&self.scene_hash);
        e.put(&self.scene.to_toml());
        e.put(&self.warnings);
        e.put(&self.status);
        e.put(&self.wall_time_s);
        e.put(&self.steps);
        e.put(&self.simulated_time_s);
        e.put(&self.particles);
        e.put(&self.still_level_m);
        e.put(&self.global);
        e.put(&self.initial_projection_removed_j_per_m);
        e.put(&self.probes);
        e.put(&self.files);
    }
    fn load(d: &mut Decoder<'_>) -> Result<Self, checkpoint::DecodeError> {
        let (solver_version, scene_name, scene_hash) = (d.get()?, d.get()?, d.get()?);
        let text: String = d.get()?;
        let scene = Scene::from_toml_str(&text)
            .map_err(|e| d.error(format!("the stored scene does not read back: {e}")))?;
        Ok(Self {
            solver_version,
            scene_name,
            scene_hash,
            scene,
            warnings: d.get()?,
            status: d.get()?,
            wall_time_s: d.get()?,
            steps: d.get()?,
            simulated_time_s: d.get()?,
            particles: d.get()?,
            still_level_m: d.get()?,
            global: d.get()?,
            initial_projection_removed_j_per_m: d.get()?,
            probes: d.get()?,
            files: d.get()?,
        })
    }
}

crate::checkpoint::persist_fields!(RunOutput {
    summary,
    global,
    probes
});

/// Why a run failed. Outputs written before the failure stay valid, and
/// `summary.json` records it (except for [`RunError::Scene`], a checkpoint
/// that [`resume`] refuses before touching any file, and a failure to
/// create the output directory).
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
        /// What the run recorded up to the failed step (its summary says
        /// how it stopped).
        output: Box<RunOutput>,
    },
    /// The run cannot be resumed from its checkpoint.
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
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
/// scene's TOML without the output directory and the checkpoint interval
/// (neither changes the results).
pub fn scene_hash(scene: &Scene) -> String {
    let mut s = scene.resolved();
    s.output.directory = None;
    s.output.checkpoint_interval = 0.0;
    format!("fnv1a64:{:016x}", fnv1a64(s.to_toml().as_bytes()))
}

/// What a completed run returns: the summary (as in `summary.json`) and
/// every series as typed data, row for row the CSV files.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOutput {
    /// The summary.
    pub summary: Summary,
    /// The rows of `global.csv`.
    pub global: Vec<GlobalSample>,
    /// Each probe's series, in the scene's order.
    pub probes: Vec<ProbeRecord>,
}

impl RunOutput {
    /// The record of the probe named `name`.
    pub fn probe(&self, name: &str) -> Option<&ProbeRecord> {
        self.probes.iter().find(|p| p.name() == name)
    }
}

/// Runs `scene` to its end time (see the [module docs](self)).
pub fn run(scene: &Scene, options: RunOptions<'_>) -> Result<RunOutput, RunError> {
    run_prepared(scene.prepare()?, options)
}

/// Runs a scene that [`Scene::prepare`] checked and built.
pub fn run_prepared(
    prepared: Prepared<'_>,
    options: RunOptions<'_>,
) -> Result<RunOutput, RunError> {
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
    // A checkpoint of an earlier run in this directory no longer matches
    // its files.
    let stale = Checkpoint::path(&out_dir);
    match fs::remove_file(&stale) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            return Err(RunError::Output {
                scene: scene.name.clone(),
                source: OutputError::Io {
                    path: stale,
                    source: e,
                },
            })
        }
        _ => {}
    }
    let sim = Simulation::new(particles, config).map_err(|source| RunError::Config {
        scene: scene.name.clone(),
        source,
    })?;
    execute(scene, sim, warnings, out_dir, None, options)
}

/// Continues the run whose output directory is `dir` from its last
/// checkpoint (`mps run --resume DIR`, `docs/method.md` §8.4): the scene is
/// the one stored in the checkpoint; the CSV series are rewritten up to the
/// checkpoint from the rows it holds and continued, snapshots after it are
/// written again, and the outputs and `summary.json` (but its wall time)
/// end as those of an uninterrupted run.
///
/// Refused when the checkpoint is missing, damaged or written by another
/// solver version, when `dir/summary.json` records another scene, and when
/// `expected` (the scene the caller means to continue) is another scene.
pub fn resume(
    dir: &Path,
    expected: Option<&Scene>,
    options: RunOptions<'_>,
) -> Result<RunOutput, RunError> {
    let checkpoint = Checkpoint::read(dir)?;
    let path = Checkpoint::path(dir);
    let mut scene =
        Scene::from_toml_str(&checkpoint.scene).map_err(|e| CheckpointError::Corrupt {
            path: path.clone(),
            what: format!("its scene does not read back: {e}"),
        })?;
    if scene_hash(&scene) != checkpoint.scene_hash {
        return Err(CheckpointError::Corrupt {
            path,
            what: "its scene does not match the hash stored with it".into(),
        }
        .into());
    }
    check_summary_scene(dir, &scene, &checkpoint.scene_hash)?;
    if let Some(other) = expected {
        let hash = scene_hash(other);
        if hash != checkpoint.scene_hash {
            return Err(CheckpointError::OtherScene(Box::new(SceneMismatch {
                path,
                found: scene.name.clone(),
                found_hash: checkpoint.scene_hash.clone(),
                against: format!("the scene given ({})", other.file_label()),
                expected: other.name.clone(),
                expected_hash: hash,
                differences: scene_differences(&comparable(other), &comparable(&scene), 6),
            }))
            .into());
        }
    }
    scene.output.directory = Some(dir.to_path_buf());
    let Prepared {
        config, warnings, ..
    } = scene.prepare()?;
    let sim = Simulation::from_state(checkpoint.simulation.clone(), config).map_err(|source| {
        RunError::Config {
            scene: scene.name.clone(),
            source,
        }
    })?;
    let options = RunOptions {
        out_dir: Some(dir.to_path_buf()),
        ..options
    };
    execute(
        &scene,
        sim,
        warnings,
        dir.to_path_buf(),
        Some(checkpoint),
        options,
    )
}

/// The scene as its hash sees it (resolved, without the output directory
/// and the checkpoint interval), as JSON for [`scene_differences`].
fn comparable(scene: &Scene) -> serde_json::Value {
    let mut s = scene.resolved();
    s.output.directory = None;
    s.output.checkpoint_interval = 0.0;
    serde_json::to_value(&s).expect("a scene serialises to JSON")
}

/// Refuses a checkpoint whose scene is not the one `dir/summary.json`
/// records (another run was started in the directory since). A directory
/// without a readable summary is left to the checkpoint alone.
fn check_summary_scene(dir: &Path, scene: &Scene, hash: &str) -> Result<(), CheckpointError> {
    let file = dir.join("summary.json");
    let Some(summary) = fs::read_to_string(&file)
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
    else {
        return Ok(());
    };
    let recorded = summary["scene_hash"].as_str().unwrap_or_default();
    if recorded.is_empty() || recorded == hash {
        return Ok(());
    }
    let mut other = summary["scene"].clone();
    if let Some(output) = other.get_mut("output").and_then(|o| o.as_object_mut()) {
        output.remove("directory");
        output.remove("checkpoint_interval");
    }
    Err(CheckpointError::OtherScene(Box::new(SceneMismatch {
        path: Checkpoint::path(dir),
        found: scene.name.clone(),
        found_hash: hash.to_owned(),
        against: file.display().to_string(),
        expected: summary["scene_name"].as_str().unwrap_or("?").to_owned(),
        expected_hash: recorded.to_owned(),
        differences: scene_differences(&other, &comparable(scene), 6),
    })))
}

/// Runs `sim` of `scene` to the end, fresh or from `checkpoint`, writing
/// to `out_dir`.
fn execute(
    scene: &Scene,
    sim: Simulation,
    warnings: Vec<Warning>,
    out_dir: PathBuf,
    checkpoint: Option<Checkpoint>,
    options: RunOptions<'_>,
) -> Result<RunOutput, RunError> {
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
        particles: probe::counts(&sim.particles),
        still_level_m: scene.still_level(),
        global: GlobalSummary::default(),
        probes: Vec::new(),
        initial_projection_removed_j_per_m: None,
        files: Vec::new(),
    };
    write_summary(&out_dir, &summary).map_err(out_err)?;
    let mut runner = Runner::new(scene, sim, &out_dir, &summary.scene_hash).map_err(out_err)?;
    let resumed = match checkpoint {
        Some(c) => Some(runner.restore(c)?),
        None => None,
    };
    let started = Instant::now();
    let outcome = runner.run(options, started, resumed);
    summary.wall_time_s = runner.wall_before + started.elapsed().as_secs_f64();
    summary.steps = runner.sim.steps();
    summary.simulated_time_s = runner.sim.time();
    summary.probes = runner.probes.iter().map(|p| p.summary()).collect();
    summary.initial_projection_removed_j_per_m = runner.sim.initial_projection_removed();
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
                runner.files.push("failure.vtp".into());
            }
            Err(Failure::Step { time, error })
        }
        Err(Failure::Output(source)) => {
            summary.status = Status::Stopped {
                step: None,
                particle: None,
                message: source.to_string(),
            };
            Err(Failure::Output(source))
        }
    };
    let Runner {
        global,
        probes,
        mut files,
        ..
    } = runner;
    let (global_summary, global_rows) = global.finish();
    summary.global = global_summary;
    files.push("summary.json".into());
    summary.files = files;
    write_summary(&out_dir, &summary).map_err(out_err)?;
    let output = RunOutput {
        summary,
        global: global_rows,
        probes: probes.into_iter().map(|p| p.into_record()).collect(),
    };
    match result {
        Ok(()) => Ok(output),
        Err(Failure::Step { time, error }) => Err(RunError::Step {
            scene: name,
            time,
            source: error,
            out_dir,
            output: Box::new(output),
        }),
        Err(Failure::Output(source)) => Err(RunError::Output {
            scene: name,
            source,
        }),
    }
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

struct Runner<'s> {
    scene: &'s Scene,
    sim: Simulation,
    dir: PathBuf,
    hash: String,
    ctx: Context,
    global: GlobalProbe,
    probes: Vec<Box<dyn Probe>>,
    snapshots: Option<SnapshotWriter>,
    files: Vec<String>,
    /// Wall time of the run before this process took it up (a resumed
    /// run's), s.
    wall_before: f64,
}

impl<'s> Runner<'s> {
    fn new(scene: &'s Scene, sim: Simulation, dir: &Path, hash: &str) -> Result<Self, OutputError> {
        let ctx = Context::new(scene, hash);
        let mut files = Vec::new();
        let mut out = Outputs::new(dir, &mut files);
        let global = GlobalProbe::new(
            &sim.particles,
            sim.particle_mass(),
            scene.fluid.gravity,
            &ctx,
            &mut out,
        )?;
        let probes = scene
            .probes
            .iter()
            .map(|spec| probe::build(spec, &ctx, &mut out))
            .collect::<Result<Vec<_>, _>>()?;
        let snapshots = if scene.output.snapshot_interval > 0.0 {
            Some(SnapshotWriter::new(dir, "particles")?)
        } else {
            None
        };
        Ok(Self {
            scene,
            sim,
            dir: dir.to_path_buf(),
            hash: hash.to_owned(),
            ctx,
            global,
            probes,
            snapshots,
            files,
            wall_before: 0.0,
        })
    }

    fn run(
        &mut self,
        options: RunOptions<'_>,
        started: Instant,
        resumed: Option<RunLoop>,
    ) -> Result<Status, Failure> {
        let RunOptions {
            max_steps,
            mut progress,
            mut observer,
            ..
        } = options;
        let end = self.scene.numerics.end_time;
        let sample = self.scene.output.sample_interval;
        let snap = self.scene.output.snapshot_interval;
        let every = self.scene.output.checkpoint_interval;
        let mut lp = match resumed {
            Some(lp) => lp,
            None => {
                self.sample(None)?;
                self.listed_at_start()?;
                if let Some(w) = self.snapshots.as_mut() {
                    w.write(0.0, &self.sim.particles)?;
                    self.files.push("particles.pvd".into());
                }
                RunLoop {
                    next_sample: sample,
                    next_snapshot: snap,
                    next_checkpoint: every,
                    last_sampled: true,
                    last_record: None,
                }
            }
        };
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
            {
                let mut frame = Frame::new(&self.sim.particles, t0, &self.ctx);
                for p in self.probes.iter_mut() {
                    p.before_step(&mut frame, t0 + dt);
                }
            }
            let rec = match self.sim.step() {
                Ok(rec) => rec,
                Err(error) => {
                    self.global.failed(&self.sim.particles);
                    return Err(Failure::Step { time: t0, error });
                }
            };
            self.global.after_step(&rec);
            self.after_step(t0)?;
            lp.last_record = Some(StepRecord {
                timing: Default::default(),
                ..rec
            });
            let t = rec.time;
            lp.last_sampled = false;
            if t >= lp.next_sample || t >= end {
                self.sample(Some(&rec))?;
                lp.last_sampled = true;
                lp.next_sample = advance(lp.next_sample, sample, t);
            }
            if let Some(w) = self.snapshots.as_mut() {
                if t >= lp.next_snapshot {
                    w.write(t, &self.sim.particles)?;
                    lp.next_snapshot = advance(lp.next_snapshot, snap, t);
                }
            }
            if every > 0.0 && t >= lp.next_checkpoint {
                lp.next_checkpoint = advance(lp.next_checkpoint, every, t);
                self.checkpoint(&lp, started)?;
            }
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
            if let Some(cb) = observer.as_mut() {
                cb(&self.sim, &rec);
            }
        };
        if !lp.last_sampled {
            self.sample(lp.last_record.as_ref())?;
        }
        Ok(status)
    }

    /// Replaces the checkpoint with the state after the current step, the
    /// run loop standing at `lp`.
    fn checkpoint(&mut self, lp: &RunLoop, started: Instant) -> Result<(), OutputError> {
        if !self.files.iter().any(|f| f == checkpoint::FILE) {
            self.files.push(checkpoint::FILE.into());
        }
        let encode = |save: &dyn Fn(&mut Encoder)| {
            let mut e = Encoder::new();
            save(&mut e);
            e.into_bytes()
        };
        Checkpoint {
            solver_version: env!("CARGO_PKG_VERSION").to_owned(),
            scene_hash: self.hash.clone(),
            scene: self.scene.to_toml(),
            wall_time_s: self.wall_before + started.elapsed().as_secs_f64(),
            simulation: self.sim.state(),
            run: lp.clone(),
            files: self.files.clone(),
            snapshots: self
                .snapshots
                .as_ref()
                .map_or_else(Vec::new, |w| w.entries().to_vec()),
            global: encode(&|e| self.global.save(e)),
            probes: (self.scene.probes.iter().zip(&self.probes))
                .map(|(spec, p)| (spec.name().to_owned(), encode(&|e| p.save(e))))
                .collect(),
        }
        .write(&self.dir)
    }

    /// Takes up the run where `c` left it: the probes' states (their series
    /// rewritten up to then), the files and snapshots written; returns the
    /// run loop's state.
    fn restore(&mut self, c: Checkpoint) -> Result<RunLoop, CheckpointError> {
        let path = Checkpoint::path(&self.dir);
        let corrupt = |what: String| CheckpointError::Corrupt {
            path: path.clone(),
            what,
        };
        let names: Vec<&str> = self.scene.probes.iter().map(|p| p.name()).collect();
        let stored: Vec<&str> = c.probes.iter().map(|p| p.0.as_str()).collect();
        if names != stored {
            return Err(corrupt(format!(
                "it holds the probes {stored:?}, its scene has {names:?}"
            )));
        }
        let section =
            |name: &str,
             bytes: &[u8],
             restore: &mut dyn FnMut(&mut Decoder<'_>) -> Result<(), RestoreError>| {
                let mut d = Decoder::new(bytes);
                match restore(&mut d).and_then(|()| Ok(d.finish()?)) {
                    Ok(()) => Ok(()),
                    Err(RestoreError::Decode(e)) => Err(corrupt(format!("probe `{name}`: {e}"))),
                    Err(RestoreError::Output(e)) => Err(CheckpointError::Output(e)),
                }
            };
        section("global", &c.global, &mut |d| self.global.restore(d))?;
        for (p, (name, bytes)) in self.probes.iter_mut().zip(&c.probes) {
            section(name, bytes, &mut |d| p.restore(d))?;
        }
        if let Some(w) = self.snapshots.as_mut() {
            w.restore(c.snapshots)?;
        }
        self.files = c.files;
        self.wall_before = c.wall_time_s;
        Ok(c.run)
    }

    /// Listed times at t = 0 (or before the first step's start).
    fn listed_at_start(&mut self) -> Result<(), OutputError> {
        let mut frame = Frame::new(&self.sim.particles, self.sim.time(), &self.ctx);
        let mut out = Outputs::new(&self.dir, &mut self.files);
        for p in self.probes.iter_mut() {
            p.start(&mut frame, &mut out)?;
        }
        Ok(())
    }

    /// The probes after the step from `t0`.
    fn after_step(&mut self, t0: f64) -> Result<(), OutputError> {
        let mut frame = Frame::new(&self.sim.particles, self.sim.time(), &self.ctx);
        let mut out = Outputs::new(&self.dir, &mut self.files);
        for p in self.probes.iter_mut() {
            p.after_step(&mut frame, t0, &mut out)?;
        }
        Ok(())
    }

    /// One row of every series at the current state.
    fn sample(&mut self, rec: Option<&StepRecord>) -> Result<(), OutputError> {
        let mut frame = Frame::new(&self.sim.particles, self.sim.time(), &self.ctx);
        self.global.sample(&frame, rec)?;
        for p in self.probes.iter_mut() {
            p.sample(&mut frame)?;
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
