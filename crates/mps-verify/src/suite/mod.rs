//! The validation suite (`docs/method.md` §7–9): each page module has a
//! `compute` that runs its scenes and compares them with theory or
//! experiment, returning a typed result, and a `render` that writes one page
//! under `reports/` with its plots from that result and adds the headline
//! numbers that the index and the snapshot test use. [`run_all`] passes the
//! results one page needs from another explicitly.

pub mod convergence;
pub mod dam_break;
pub mod runup;
pub mod scheme;
pub mod solitary;
pub mod solitary_long;
pub mod stability;
pub mod still;
pub mod tradeoff;

use anyhow::Context as _;
use mps_cases::checkpoint::Checkpoint;
use mps_cases::run::{run, RunError, RunOptions, RunOutput, StepObserver, Summary};
use mps_cases::scene::{available_memory, SizeEstimate};
use mps_cases::stored::{self, StoredRun};
use mps_cases::study;
use mps_cases::Scene;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The shipped scene files, embedded so the suite runs from anywhere.
pub mod scenes {
    /// `solitary_channel.toml` (docs/method.md §7.2).
    pub const CHANNEL: &str = include_str!("../../../mps-cases/scenes/solitary_channel.toml");
    /// `runup_wall.toml` (docs/method.md §7.3).
    pub const RUNUP: &str = include_str!("../../../mps-cases/scenes/runup_wall.toml");
    /// `runup_wall_long.toml` (docs/method.md §7.5).
    pub const RUNUP_LONG: &str = include_str!("../../../mps-cases/scenes/runup_wall_long.toml");
    /// `solitary_long.toml` (docs/method.md §7.6).
    pub const CHANNEL_LONG: &str = include_str!("../../../mps-cases/scenes/solitary_long.toml");
    /// `still_water.toml` (docs/method.md §7.1).
    pub const STILL: &str = include_str!("../../../mps-cases/scenes/still_water.toml");
    /// `still_water_shallow.toml` (docs/method.md §7.1).
    pub const STILL_SHALLOW: &str =
        include_str!("../../../mps-cases/scenes/still_water_shallow.toml");
    /// `dam_break.toml` (docs/method.md §7.4).
    pub const DAM_BREAK: &str = include_str!("../../../mps-cases/scenes/dam_break.toml");
}

/// Solver variants that change nothing but round-off-level detail (each
/// converges to 1e-8 or tighter): (name, label tag, override). The spread of
/// a run repeated with them is how much of the answer the chaotic particle
/// motion leaves undetermined, the error bar of a single run (docs/method.md §9).
pub const SOLVER_VARIANTS: [(&str, &str, &str); 2] = [
    (
        "Jacobi-PCG, 1e-8",
        "jacobi",
        r#"numerics.ppe.solver={kind="conjugate_gradient",preconditioner="jacobi"}"#,
    ),
    (
        "AMG-PCG, 1e-10",
        "tol10",
        r#"numerics.ppe.solver={kind="conjugate_gradient",tolerance=1e-10}"#,
    ),
];

/// Resolutions and case lists: the full profile for `reports/`, the quick
/// one for tests and CI.
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    /// "full" or "quick".
    pub name: &'static str,
    /// Spacing of the solitary channel runs, m.
    pub channel_spacing: f64,
    /// Spacing of the run-up sweep, m.
    pub runup_spacing: f64,
    /// H/h of the run-up sweep (gaps ≤ 0.05 so every lab point in range
    /// can be interpolated, never extrapolated).
    pub runup_grid: Vec<f64>,
    /// H/h at which the run-up is repeated with the solver variants of
    /// [`SOLVER_VARIANTS`] (its round-off error bar).
    pub runup_ensemble_grid: Vec<f64>,
    /// H/h at which the long-tank sweep of the default scheme is repeated
    /// with [`SOLVER_VARIANTS`] (the headline's round-off error bar; it
    /// holds [`runup::STUDY_RATIO`], the convergence study's).
    pub long_runup_ensemble_grid: Vec<f64>,
    /// Spacing of the long-tank run-up sweep (docs/method.md §7.5), m.
    pub long_runup_spacing: f64,
    /// H/h of the long-tank sweep (gaps ≤ 0.05; its RMSE covers the
    /// laboratory points within the grid's span).
    pub long_runup_grid: Vec<f64>,
    /// Spacing of the long channel (docs/method.md §7.6), m.
    pub long_channel_spacing: f64,
    /// How many of [`SOLVER_VARIANTS`] repeat the long channel (its
    /// round-off error bar).
    pub long_channel_variants: usize,
    /// Still water: h / l0.
    pub still_per_depth: f64,
    /// Still water: end time, s (averages over its second half).
    pub still_end: f64,
    /// Convergence spacings, coarse to fine, m.
    pub convergence_spacings: Vec<f64>,
    /// Spacings of the speed–accuracy study, m.
    pub tradeoff_spacings: Vec<f64>,
    /// The spacing at which the speed–accuracy study varies the other settings, m.
    pub tradeoff_base: f64,
    /// Length of the long still-water run of the stability matrix, s.
    pub long_still_end: f64,
    /// Spacing of the dam break, m.
    pub dam_break_spacing: f64,
    /// The scheme study's h / l0, coarse to fine: whole numbers, so that
    /// still water's lattice rows fill the depth h exactly (a row at
    /// k l0 ≤ h; at h/l0 = 14.1 the water stood 1 % short of h).
    pub scheme_per_depth: Vec<f64>,
    /// The scheme study's still-water end time, s.
    pub scheme_still_end: f64,
}

impl Profile {
    /// The full profile (reports/).
    pub fn full() -> Self {
        Self {
            name: "full",
            channel_spacing: 0.5 / 11.0,
            runup_spacing: 0.025,
            runup_grid: vec![0.29, 0.33, 0.37, 0.41, 0.45, 0.49, 0.53, 0.57, 0.61],
            runup_ensemble_grid: vec![0.29, 0.33, 0.37, 0.41, 0.45, 0.49, 0.53, 0.57, 0.61],
            long_runup_ensemble_grid: vec![0.33, 0.41, 0.49, 0.57],
            long_runup_spacing: 0.025,
            long_runup_grid: vec![0.29, 0.33, 0.37, 0.41, 0.45, 0.49, 0.53, 0.57, 0.61],
            long_channel_spacing: 0.5 / 11.0,
            long_channel_variants: SOLVER_VARIANTS.len(),
            still_per_depth: 20.0,
            still_end: 4.0,
            convergence_spacings: vec![0.05, 0.025, 0.0125],
            tradeoff_spacings: vec![0.05, 0.5 / 15.0, 0.025],
            tradeoff_base: 0.5 / 15.0,
            long_still_end: 20.0,
            // The scene's own: 20 × 40 particles in the column.
            dam_break_spacing: 0.0073,
            scheme_per_depth: vec![10.0, 20.0, 40.0],
            scheme_still_end: 10.0,
        }
    }

    /// The quick profile (tests, CI): coarse spacings, fewer cases.
    pub fn quick() -> Self {
        Self {
            name: "quick",
            channel_spacing: 0.05,
            // The coarsest spacing that resolves H/h = 0.29 with 4 particles per H.
            runup_spacing: 0.5 / 15.0,
            runup_grid: vec![0.29, 0.33, 0.37, 0.41, 0.45, 0.49, 0.53, 0.57, 0.61],
            runup_ensemble_grid: vec![0.33, 0.45, 0.57],
            // The long tank (about 2.3 times the 3 m tank's cost per run) at
            // H = 4 l0 from H/h = 0.41 up, so that it adds about 30 s.
            long_runup_spacing: 0.05,
            long_runup_grid: vec![0.41, 0.45, 0.49, 0.53, 0.57, 0.61],
            long_runup_ensemble_grid: vec![0.41, 0.53],
            // The coarsest spacing for H = 0.2 m (4 particles per H); one
            // variant (a two-member spread) keeps the long channel near 70 s.
            long_channel_spacing: 0.05,
            long_channel_variants: 1,
            still_per_depth: 10.0,
            still_end: 2.0,
            // h/l0 = 10, 14, 20 (h = 0.5 m): whole numbers, as the scheme
            // study's.
            convergence_spacings: vec![0.05, 0.5 / 14.0, 0.025],
            tradeoff_spacings: vec![0.05, 0.5 / 14.0],
            tradeoff_base: 0.05,
            long_still_end: 5.0,
            // 10 × 20 particles in the column.
            dam_break_spacing: 0.0146,
            scheme_per_depth: vec![10.0, 14.0, 20.0],
            scheme_still_end: 4.0,
        }
    }
}

/// Where the suite writes: pages and plots, and the runs' own outputs.
pub struct Suite {
    /// The profile.
    pub profile: Profile,
    /// Report directory (pages and PNGs).
    pub reports: PathBuf,
    /// Directory for the runs' CSVs and summaries.
    pub work: PathBuf,
    /// Prints one progress line.
    pub log: Box<dyn FnMut(&str)>,
    /// Runs already done in this suite, by label (a case may reuse another's).
    pub cache: std::collections::HashMap<String, (Vec<String>, Outcome)>,
    /// How many planned runs [`run_all`] executes at once.
    pub jobs: usize,
    /// Reuse a run's stored output ([`mps_cases::stored`]) when this build
    /// stored it for the same scene, instead of running it again (runs
    /// observed during their steps always run). Default false.
    pub resume: bool,
    /// Whether the planned runs have been executed: from then on a
    /// [`Suite::run`] outside the plan is an error, so a page and its plan
    /// cannot drift apart.
    prefetched: bool,
}

/// One run a page declares up front (its `plan`): label, base scene text
/// and overrides, as [`Suite::run`] takes them.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// Label (also the run's directory name).
    pub label: String,
    /// Scene TOML text.
    pub base: &'static str,
    /// `key=value` overrides.
    pub overrides: Vec<String>,
}

impl RunSpec {
    /// A run of `base` with `overrides` labelled `label`.
    pub fn new(label: impl Into<String>, base: &'static str, overrides: Vec<String>) -> Self {
        Self {
            label: label.into(),
            base,
            overrides,
        }
    }

    /// The same run with the solver variant (`tag`, `set`) of
    /// [`SOLVER_VARIANTS`]: labelled `<label>_<tag>`, `set` added last.
    pub fn with_solver_variant(&self, tag: &str, set: &str) -> Self {
        let mut spec = self.clone();
        spec.label = format!("{}_{tag}", self.label);
        spec.overrides.push(set.to_string());
        spec
    }
}

/// A run [`Suite::prefetch`] has still to do: its spec, its settings
/// (name first) and its estimated size (None: the scene does not load).
struct Todo<'a> {
    spec: &'a RunSpec,
    all: Vec<String>,
    size: Option<SizeEstimate>,
}

/// A planned label whose physics another planned run has: (label,
/// settings, the label that runs it).
type Shared = (String, Vec<String>, String);

impl Todo<'_> {
    fn particle_steps(&self) -> f64 {
        self.size.map_or(0.0, |e| e.particle_steps())
    }
}

/// One scene run: what it recorded, and how it stopped if it did.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// Label (also the run's directory name).
    pub label: String,
    /// The summary and every series, typed: of the whole run if it
    /// completed, up to the failed step if a step failed; None if the run
    /// was refused before its first step.
    pub output: Option<RunOutput>,
    /// Why it stopped (validation or a failed step), if it did.
    pub error: Option<String>,
    /// The run's output directory.
    pub dir: PathBuf,
    /// Wall-clock time, s.
    pub wall_s: f64,
}

impl Outcome {
    /// The output of a completed run, or an error saying why it stopped.
    pub fn completed(&self) -> anyhow::Result<&RunOutput> {
        match (&self.output, &self.error) {
            (Some(output), None) => Ok(output),
            _ => Err(anyhow::anyhow!(
                "run `{}` stopped: {}",
                self.label,
                self.error.as_deref().unwrap_or("?")
            )),
        }
    }

    /// The summary of a completed run.
    pub fn summary(&self) -> Option<&Summary> {
        self.completed().ok().map(|o| &o.summary)
    }

    /// Particle-steps (all particles × steps): the cost measure of the reports.
    pub fn particle_steps(&self) -> Option<f64> {
        self.summary().map(|s| {
            let c = s.particles;
            ((c.fluid + c.wall + c.dummy) * s.steps) as f64
        })
    }
}

impl Suite {
    /// A suite of `profile` writing pages to `reports` and runs to `work`,
    /// executing up to `jobs` planned runs at once.
    pub fn new(
        profile: Profile,
        reports: PathBuf,
        work: PathBuf,
        log: Box<dyn FnMut(&str)>,
        jobs: usize,
    ) -> Self {
        Self {
            profile,
            reports,
            work,
            log,
            cache: Default::default(),
            jobs,
            resume: false,
            prefetched: false,
        }
    }

    /// Runs `base` (scene TOML text) with `overrides` (`key=value`) as `label`.
    /// A run that stops is an [`Outcome`] with its reason, not an error;
    /// a failure to write outputs is an error.
    pub fn run(
        &mut self,
        label: &str,
        base: &str,
        overrides: &[String],
    ) -> anyhow::Result<Outcome> {
        let all = settings(label, overrides);
        if let Some((ov, o)) = self.cache.get(label) {
            anyhow::ensure!(ov == &all, "run label `{label}` reused with other settings");
            return Ok(o.clone());
        }
        anyhow::ensure!(
            !self.prefetched,
            "run `{label}` is not in its page's plan: add it there (or observe it with run_observed)"
        );
        let o = self.run_uncached(label, base, &all, None)?;
        self.cache.insert(label.to_string(), (all, o.clone()));
        Ok(o)
    }

    /// Runs a planned run (see [`run`](Self::run)).
    pub fn run_spec(&mut self, spec: &RunSpec) -> anyhow::Result<Outcome> {
        self.run(&spec.label, spec.base, &spec.overrides)
    }

    /// The runs of `specs` still to do, longest first (by estimated
    /// particle-steps), and the labels that share one of them.
    fn schedule<'a>(&self, specs: &'a [RunSpec]) -> anyhow::Result<(Vec<Todo<'a>>, Vec<Shared>)> {
        let mut todo: Vec<Todo<'a>> = Vec::new();
        // The physics of each run to do ([`physics_hash`]), and the runs
        // whose physics one of them already has: (label, settings, the
        // label that runs it). Two pages that plan the same run under two
        // labels share it.
        let mut physics: Vec<Option<String>> = Vec::new();
        let mut shared: Vec<Shared> = Vec::new();
        for spec in specs {
            let all = settings(&spec.label, &spec.overrides);
            // A run planned twice (or done already) runs once, if it is
            // the same run.
            let earlier = self
                .cache
                .get(&spec.label)
                .map(|c| &c.0)
                .or_else(|| {
                    todo.iter()
                        .find(|t| t.spec.label == spec.label)
                        .map(|t| &t.all)
                })
                .or_else(|| shared.iter().find(|t| t.0 == spec.label).map(|t| &t.1));
            if let Some(ov) = earlier {
                anyhow::ensure!(
                    ov == &all,
                    "run label `{}` reused with other settings",
                    spec.label
                );
                continue;
            }
            // A scene that does not load is refused when it runs.
            let scene = Scene::from_toml_str_with(spec.base, &all, None).ok();
            let key = scene.as_ref().map(physics_hash);
            let runs_it = key
                .as_ref()
                .and_then(|key| physics.iter().position(|p| p.as_ref() == Some(key)));
            if let Some(k) = runs_it {
                shared.push((spec.label.clone(), all, todo[k].spec.label.clone()));
                continue;
            }
            let size = scene.map(|s| s.size_estimate());
            todo.push(Todo { spec, all, size });
            physics.push(key);
        }
        // The longest first, so that the last to finish are short.
        todo.sort_by(|a, b| b.particle_steps().total_cmp(&a.particle_steps()));
        Ok((todo, shared))
    }

    /// The runs [`prefetch`](Self::prefetch) would execute for `specs`,
    /// in its order (longest first), each with its size estimated from
    /// its scene (`mps check`'s estimate; None for a scene that does not
    /// load, which is refused when it runs). Runs nothing.
    pub fn planned(
        &self,
        specs: &[RunSpec],
    ) -> anyhow::Result<Vec<(String, Option<SizeEstimate>)>> {
        let (todo, _) = self.schedule(specs)?;
        Ok(todo
            .into_iter()
            .map(|t| (t.spec.label.clone(), t.size))
            .collect())
    }

    /// Executes every run of `specs` not yet done, up to [`Suite::jobs`]
    /// at once (fewer if the largest would not fit in the memory available
    /// together), through the study executor [`study::execute`], each on
    /// its own thread pool; each outcome goes to the cache, where the
    /// pages' [`run`](Self::run) finds it (docs/method.md §7). The results
    /// are bit for bit those of the runs one after another. Prints one
    /// line per finished run.
    pub fn prefetch(&mut self, specs: &[RunSpec]) -> anyhow::Result<()> {
        let (todo, shared) = self.schedule(specs)?;
        let jobs = jobs_that_fit(
            self.jobs,
            todo.iter()
                .map(|t| t.size.map_or(0.0, |e| e.bytes))
                .collect(),
            available_memory(),
        );
        let threads = study::threads_per_job(jobs);
        let (n, name) = (todo.len(), self.profile.name);
        (self.log)(&format!(
            "[{name}] {n} planned runs ({} more share one of them), {jobs} at a time, {threads} thread(s) each",
            shared.len()
        ));
        let (work, resume) = (self.work.clone(), self.resume);
        let (todo, cache, log) = (&todo, &mut self.cache, &mut self.log);
        let mut finished = 0;
        study::execute(
            n,
            jobs,
            |k| {
                let Todo { spec, all, .. } = &todo[k];
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .context("starting a run's thread pool")?;
                pool.install(|| execute_run(&work, &spec.label, spec.base, all, None, resume))
            },
            |k, outcome, _| {
                let o = outcome?;
                finished += 1;
                log(&format!(
                    "[{name}] {} ({:.1} s; {finished}/{n} planned)",
                    o.label, o.wall_s
                ));
                cache.insert(o.label.clone(), (todo[k].all.clone(), o));
                anyhow::Ok(())
            },
        )?;
        for (label, all, runs_it) in shared {
            let mut o = self.cache[&runs_it].1.clone();
            o.label = label.clone();
            self.cache.insert(label, (all, o));
        }
        self.prefetched = true;
        Ok(())
    }

    /// Like [`run`](Self::run), calling `observer` after every accepted
    /// step (to read the particle state during the run). The label must be
    /// new: a cached run would not call it.
    pub fn run_observed(
        &mut self,
        label: &str,
        base: &str,
        overrides: &[String],
        observer: StepObserver<'_>,
    ) -> anyhow::Result<Outcome> {
        anyhow::ensure!(
            !self.cache.contains_key(label),
            "run `{label}` has already run: its steps cannot be observed again"
        );
        let all = settings(label, overrides);
        let o = self.run_uncached(label, base, &all, Some(observer))?;
        self.cache.insert(label.to_string(), (all, o.clone()));
        Ok(o)
    }

    fn run_uncached(
        &mut self,
        label: &str,
        base: &str,
        all: &[String],
        observer: Option<StepObserver<'_>>,
    ) -> anyhow::Result<Outcome> {
        (self.log)(&format!("[{}] {label}", self.profile.name));
        execute_run(&self.work, label, base, all, observer, self.resume)
    }

    /// Path of a report file.
    pub fn page(&self, name: &str) -> PathBuf {
        self.reports.join(name)
    }
}

/// Checkpoints an unobserved run writes over its end time, so that a suite
/// stopped in the middle of a long run continues it with `--resume`.
const CHECKPOINTS_PER_RUN: f64 = 20.0;

/// The file in a run's directory that names the build and scene that
/// started it: a checkpoint there is continued only by that build.
const STARTED_BY: &str = "started_by.txt";

/// What [`STARTED_BY`] holds for `scene_hash` in this build.
fn started_by(scene_hash: &str) -> String {
    format!("{} {scene_hash}\n", stored::SOURCE_FINGERPRINT)
}

/// Whether `dir` holds a checkpoint of `scene_hash` that this build
/// started (so continuing it gives the bits of an unbroken run, §8.4).
fn resumable(dir: &Path, scene_hash: &str) -> bool {
    std::fs::read_to_string(dir.join(STARTED_BY)).is_ok_and(|s| s == started_by(scene_hash))
        && Checkpoint::read(dir).is_ok_and(|c| c.scene_hash == scene_hash)
}

/// Runs one scene as `label` into `work/label`: a run that stops is an
/// [`Outcome`] with its reason, a failure to write outputs an error. An
/// unobserved run writes checkpoints ([`CHECKPOINTS_PER_RUN`]) and stores
/// its outcome there ([`mps_cases::stored`]); with `resume`, one this build
/// stored for the same scene is read back instead of run, and one this
/// build started and left with a checkpoint continues from it.
fn execute_run(
    work: &Path,
    label: &str,
    base: &str,
    all: &[String],
    observer: Option<StepObserver<'_>>,
    resume: bool,
) -> anyhow::Result<Outcome> {
    let dir = work.join(label);
    let start = Instant::now();
    let outcome = |output, error, wall_s| Outcome {
        label: label.into(),
        output,
        error,
        dir: dir.clone(),
        wall_s,
    };
    let mut scene = match Scene::from_toml_str_with(base, all, None) {
        Ok(s) => s,
        Err(e) => {
            return Ok(outcome(
                None,
                Some(format!("refused by validation: {e}")),
                0.0,
            ))
        }
    };
    let scene_hash = mps_cases::run::scene_hash(&scene);
    let observed = observer.is_some();
    let mut continued = false;
    if !observed {
        if resume {
            if let Some(s) = stored::load(&dir, &scene_hash) {
                return Ok(outcome(Some(s.output), s.error, s.wall_s));
            }
            continued = resumable(&dir, &scene_hash);
        }
        if scene.output.checkpoint_interval == 0.0 {
            scene.output.checkpoint_interval = scene.numerics.end_time / CHECKPOINTS_PER_RUN;
        }
        if !continued {
            std::fs::create_dir_all(&dir)
                .and_then(|()| std::fs::write(dir.join(STARTED_BY), started_by(&scene_hash)))
                .with_context(|| format!("run `{label}`: writing {}", dir.display()))?;
        }
    }
    let options = RunOptions {
        out_dir: Some(dir.clone()),
        observer,
        ..RunOptions::default()
    };
    let result = if continued {
        mps_cases::run::resume(&dir, Some(&scene), options)
    } else {
        run(&scene, options)
    };
    let mut wall_s = start.elapsed().as_secs_f64();
    let (output, error) = match result {
        Ok(output) => (output, None),
        Err(e @ RunError::Step { .. }) => {
            let error = e.to_string();
            let RunError::Step { output, .. } = e else {
                unreachable!("matched as a failed step")
            };
            (*output, Some(error))
        }
        Err(e @ (RunError::Scene(_) | RunError::Config { .. })) => {
            return Ok(outcome(None, Some(e.to_string()), wall_s))
        }
        Err(e) => return Err(e).with_context(|| format!("run `{label}`")),
    };
    if continued {
        // Its summary adds the time before the checkpoint.
        wall_s = output.summary.wall_time_s;
    }
    if observed {
        return Ok(outcome(Some(output), error, wall_s));
    }
    let s = StoredRun {
        fingerprint: stored::SOURCE_FINGERPRINT.to_string(),
        scene_hash,
        output,
        error,
        wall_s,
    };
    stored::store(&dir, &s)
        .with_context(|| format!("run `{label}`: storing its output in {}", dir.display()))?;
    // The stored outcome supersedes the last checkpoint (tens of MB for the
    // largest runs, whose kept multigrid matrix it holds).
    let checkpoint = Checkpoint::path(&dir);
    match std::fs::remove_file(&checkpoint) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            return Err(e)
                .with_context(|| format!("run `{label}`: removing {}", checkpoint.display()))
        }
        _ => {}
    }
    Ok(outcome(Some(s.output), s.error, wall_s))
}

/// How many of runs needing `bytes` (largest first) can run at once,
/// at most `jobs`: the `k` largest together within `available` (unknown:
/// `jobs`). At least one; a single run too large is refused by its own
/// size guard.
fn jobs_that_fit(jobs: usize, mut bytes: Vec<f64>, available: Option<f64>) -> usize {
    bytes.sort_by(|a, b| b.total_cmp(a));
    let Some(available) = available else {
        return jobs.max(1);
    };
    let mut k = jobs.clamp(1, bytes.len().max(1));
    while k > 1 && bytes.iter().take(k).sum::<f64>() > available {
        k -= 1;
    }
    k
}

/// The settings of a run labelled `label`: its name, then `overrides`.
/// What a run computes: the hash of its resolved scene without its name
/// (the suite names a run by its label) and without what
/// [`mps_cases::run::scene_hash`] leaves out.
fn physics_hash(scene: &Scene) -> String {
    let mut s = scene.clone();
    s.name = String::new();
    mps_cases::run::scene_hash(&s)
}

fn settings(label: &str, overrides: &[String]) -> Vec<String> {
    let mut all = vec![format!("name=\"{label}\"")];
    all.extend_from_slice(overrides);
    all
}

/// The workspace root (this crate lives in crates/mps-verify).
pub fn workspace_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap_or_else(|_| PathBuf::from("."))
}

/// `path` relative to the workspace root when it lies inside it (what the
/// pages print: no absolute paths), else as given.
pub fn workspace_relative(path: &Path) -> String {
    let full = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
    match full.strip_prefix(workspace_root()) {
        Ok(rel) => rel.display().to_string(),
        Err(_) => path.display().to_string(),
    }
}

/// `text` with every absolute path into the workspace written relative to
/// its root (run errors name their output folder).
pub fn without_workspace_root(text: &str) -> String {
    text.replace(&format!("{}/", workspace_root().display()), "")
}

/// The headline numbers of every case, for the index page and the snapshot test.
#[derive(Debug, Clone, Default)]
pub struct Headlines {
    /// (name, value, rounding note) in page order.
    pub entries: Vec<(String, String)>,
}

impl Headlines {
    /// The value of `name` as a number, if it is one.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.entries
            .iter()
            .find(|(k, _)| k == name)
            .and_then(|(_, v)| v.parse().ok())
    }

    /// Adds a number rounded to `digits` significant digits.
    pub fn num(&mut self, name: &str, value: f64, digits: usize) {
        self.entries
            .push((name.into(), crate::report::sig(value, digits)));
    }

    /// Adds a text value.
    pub fn text(&mut self, name: &str, value: impl Into<String>) {
        self.entries.push((name.into(), value.into()));
    }

    /// `name: value` lines.
    pub fn render(&self) -> String {
        self.entries
            .iter()
            .map(|(k, v)| format!("{k}: {v}\n"))
            .collect()
    }
}

/// A page of the report, named on the command line (`--pages`) by its
/// file's stem.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Page {
    /// `solitary.md`: the channel and the long channel.
    Solitary,
    /// `runup.md`: run-up on a wall, both tanks, the round-off ensembles.
    Runup,
    /// `still_water.md`.
    StillWater,
    /// `convergence.md` (needs the run-up page's long-tank ensemble).
    Convergence,
    /// `speed_accuracy.md`.
    SpeedAccuracy,
    /// `stability.md` (needs the convergence study's finest channel run).
    Stability,
    /// `dam_break.md`.
    DamBreak,
    /// `scheme.md`.
    Scheme,
}

impl Page {
    /// Every page, in the index's order.
    pub const ALL: [Page; 8] = [
        Page::Solitary,
        Page::Runup,
        Page::StillWater,
        Page::Convergence,
        Page::SpeedAccuracy,
        Page::Stability,
        Page::DamBreak,
        Page::Scheme,
    ];

    /// The page's name: its file's stem.
    pub fn name(self) -> &'static str {
        match self {
            Page::Solitary => "solitary",
            Page::Runup => "runup",
            Page::StillWater => "still_water",
            Page::Convergence => "convergence",
            Page::SpeedAccuracy => "speed_accuracy",
            Page::Stability => "stability",
            Page::DamBreak => "dam_break",
            Page::Scheme => "scheme",
        }
    }

    /// The page named `name`, or an error listing the names.
    pub fn parse(name: &str) -> anyhow::Result<Page> {
        Page::ALL
            .into_iter()
            .find(|p| p.name() == name)
            .ok_or_else(|| {
                let names: Vec<_> = Page::ALL.iter().map(|p| p.name()).collect();
                anyhow::anyhow!("no page `{name}`: the pages are {}", names.join(", "))
            })
    }

    /// The page whose result this one reads.
    fn prerequisite(self) -> Option<Page> {
        match self {
            Page::Convergence => Some(Page::Runup),
            Page::Stability => Some(Page::Convergence),
            _ => None,
        }
    }

    /// `pages` with the pages they read, in the index's order.
    pub fn with_prerequisites(pages: &[Page]) -> Vec<Page> {
        let mut want: Vec<Page> = pages.to_vec();
        let mut k = 0;
        while k < want.len() {
            if let Some(q) = want[k].prerequisite() {
                if !want.contains(&q) {
                    want.push(q);
                }
            }
            k += 1;
        }
        Page::ALL.into_iter().filter(|p| want.contains(p)).collect()
    }
}

/// Every run the pages declare up front, in page order: all but those
/// read during the run by an observer (still water, the pressure
/// snapshots), which the pages run themselves, one after another.
pub fn plan(p: &Profile) -> anyhow::Result<Vec<RunSpec>> {
    plan_pages(p, &Page::ALL)
}

/// The runs `pages` and the pages they read ([`Page::with_prerequisites`])
/// plan up front.
pub fn plan_pages(p: &Profile, pages: &[Page]) -> anyhow::Result<Vec<RunSpec>> {
    let mut specs = Vec::new();
    for page in Page::with_prerequisites(pages) {
        match page {
            Page::Solitary => specs.extend(solitary::plan(p)),
            Page::Runup => specs.extend(runup::plan(p)?),
            // Its runs are observed during their steps, so not planned.
            Page::StillWater => {}
            Page::Convergence => specs.extend(convergence::plan(p)?),
            Page::SpeedAccuracy => specs.extend(tradeoff::plan(p)?),
            Page::Stability => specs.extend(stability::plan(p)?),
            Page::DamBreak => specs.extend(dam_break::plan(p)),
            Page::Scheme => specs.extend(scheme::plan(p)?),
        }
    }
    Ok(specs)
}

/// Runs every case and writes every page and `index.md`: first the
/// planned runs, up to [`Suite::jobs`] at once ([`Suite::prefetch`]), then
/// the pages.
pub fn run_all(suite: &mut Suite) -> anyhow::Result<Headlines> {
    run_pages(suite, &Page::ALL)
}

/// Runs the cases of `pages` and of the pages they read
/// ([`Page::with_prerequisites`]), writes those pages, and rewrites
/// `index.md` with their sections; the sections of the other pages are
/// kept from the index as it was (each page names the solver build that
/// wrote it).
pub fn run_pages(suite: &mut Suite, pages: &[Page]) -> anyhow::Result<Headlines> {
    std::fs::create_dir_all(&suite.reports)?;
    let pages = Page::with_prerequisites(pages);
    let has = |p: Page| pages.contains(&p);
    let mut h = Headlines::default();
    let t0 = Instant::now();
    suite.prefetch(&plan_pages(&suite.profile, &pages)?)?;
    let mut written = Vec::new();
    if has(Page::Solitary) {
        let r = solitary::compute(suite)?;
        written.push(solitary::render(&r, suite, &mut h)?);
    }
    let runup = if has(Page::Runup) {
        let r = runup::compute(suite)?;
        written.push(runup::render(&r, suite, &mut h)?);
        Some(r)
    } else {
        None
    };
    if has(Page::StillWater) {
        let r = still::compute(suite)?;
        written.push(still::render(&r, suite, &mut h)?);
    }
    let conv = if has(Page::Convergence) {
        // The convergence page compares grid differences with the run-up page's round-off spread.
        let runup = runup
            .as_ref()
            .context("the convergence page reads the run-up page")?;
        let r = convergence::compute(suite, runup)?;
        written.push(convergence::render(&r, suite, &mut h)?);
        Some(r)
    } else {
        None
    };
    if has(Page::SpeedAccuracy) {
        let r = tradeoff::compute(suite)?;
        written.push(tradeoff::render(&r, suite, &mut h)?);
    }
    if has(Page::Stability) {
        // The stability matrix reports the convergence study's finest channel run.
        let conv = conv
            .as_ref()
            .context("the stability page reads the convergence page")?;
        let r = stability::compute(suite, &conv.finest_channel)?;
        written.push(stability::render(&r, suite, &mut h)?);
    }
    if has(Page::DamBreak) {
        let r = dam_break::compute(suite)?;
        written.push(dam_break::render(&r, suite, &mut h)?);
    }
    if has(Page::Scheme) {
        let r = scheme::compute(suite)?;
        written.push(scheme::render(&r, suite, &mut h)?);
    }
    for page in &written {
        stamp_build(&suite.page(page.file), suite.profile.name)?;
    }
    write_index(
        suite,
        &written,
        t0.elapsed().as_secs_f64(),
        pages.len() < Page::ALL.len(),
    )?;
    Ok(h)
}

/// Ends a written page with the build and profile that wrote it, so that a
/// page kept from an earlier invocation (`--pages`) says where it is from.
fn stamp_build(page: &Path, profile: &str) -> anyhow::Result<()> {
    let mut text =
        std::fs::read_to_string(page).with_context(|| format!("reading {}", page.display()))?;
    if !text.ends_with('\n') {
        text.push('\n');
    }
    text.push_str(&format!(
        "\n---\n\nWritten by the validation suite, profile `{profile}`, with the solver sources `{}` (mps_cases::stored::SOURCE_FINGERPRINT: pages with the same fingerprint come from the same solver).\n",
        stored::SOURCE_FINGERPRINT
    ));
    std::fs::write(page, text).with_context(|| format!("writing {}", page.display()))
}

/// The sections of an index (`## [title](file)` up to the next `## `), by
/// file; other sections are left out.
fn index_sections(index: &str) -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = Vec::new();
    let mut current: Option<(String, String)> = None;
    for line in index.split_inclusive('\n') {
        if line.starts_with("## ") {
            out.extend(current.take());
            let file = line
                .strip_prefix("## [")
                .and_then(|l| l.split_once("](").map(|(_, rest)| rest))
                .and_then(|rest| rest.split_once(')').map(|(f, _)| f.to_string()));
            current = file.map(|f| (f, String::new()));
        }
        if let Some((_, text)) = current.as_mut() {
            text.push_str(line);
        }
    }
    out.extend(current);
    out
}

/// What a case page contributes to the index.
pub struct PageSummary {
    /// Page file name.
    pub file: &'static str,
    /// Title.
    pub title: &'static str,
    /// Headline lines (Markdown).
    pub lines: Vec<String>,
}

/// Writes `index.md`: the sections of `pages`, and with `partial` those of
/// the other pages kept from the index as it was.
fn write_index(
    suite: &Suite,
    pages: &[PageSummary],
    wall_s: f64,
    partial: bool,
) -> anyhow::Result<()> {
    // A run shared by several labels (or read back by `--resume`) counts
    // once, with the wall time it took when it ran.
    let mut dirs = std::collections::BTreeMap::new();
    for (_, o) in suite.cache.values() {
        dirs.insert(o.dir.clone(), o.wall_s);
    }
    let run_s: f64 = dirs.values().sum();
    let mut s = String::new();
    s.push_str("# MPS solver: validation report\n\n");
    let names: Vec<_> = pages
        .iter()
        .map(|p| p.file.trim_end_matches(".md"))
        .collect();
    let (selection, recomputed) = if partial {
        (
            format!(" --pages {}", names.join(",")),
            format!(
                "The sections of its pages ({}) are recomputed by that command; the other sections are kept from the index as it was, \
                 and each page ends with the solver build that wrote it",
                names.join(", ")
            ),
        )
    } else {
        (
            String::new(),
            "Every number below is recomputed by that command".to_string(),
        )
    };
    s.push_str(&format!(
        "Generated by `cargo run --release -p mps-verify --{}{selection} --jobs {}` (profile `{}`: {} runs taking {:.0} s of wall time on this machine \
         summed over the runs, up to {} at a time; this invocation {:.0} s{}; the numbers do not depend on it). \
         {recomputed}; the method is docs/method.md §1–6, the benchmarks, probes and metrics §7–9.\n\n",
        if suite.profile.name == "quick" { " --quick" } else { "" },
        suite.jobs,
        suite.profile.name,
        dirs.len(),
        run_s,
        suite.jobs,
        wall_s,
        if suite.resume { ", reading back with `--resume` the runs an earlier one had finished" } else { "" },
    ));
    let kept = if partial {
        index_sections(&std::fs::read_to_string(suite.page("index.md")).unwrap_or_default())
    } else {
        Vec::new()
    };
    for page in Page::ALL {
        let file = format!("{}.md", page.name());
        if let Some(p) = pages.iter().find(|p| p.file == file) {
            s.push_str(&format!("## [{}]({})\n\n", p.title, p.file));
            for l in &p.lines {
                s.push_str(&format!("- {l}\n"));
            }
            s.push('\n');
        } else if let Some((_, text)) = kept.iter().find(|(f, _)| *f == file) {
            s.push_str(text);
        }
    }
    s.push_str(&format!(
        "## Tuned coefficients, in plain words\n\n\
         - Scheme: the solver's default, the consistent scheme of docs/method.md §7.7, everywhere unless a page says otherwise: the exact projection (§4) \
         with the mixed source of Tanaka & Masunaga (2010), γ = 0.2 (the density term measured from each particle's start and its shifts, the shifts' part relaxing back at a = {} /s, §4.4, chosen on the scheme page), \
         stabilisation ε = 0.05, negative pressures kept; advective shifting A = 0.1 (§3.8, chosen on the channel, scheme page); a solitary wave starts as \
         Serre's wave on stretched columns with its divergence-free velocity, projected once (§6). The paper's scheme (the approximate projection with the \
         number-density source of §3.3, negative pressures clamped, the first-order wave on the lattice) runs where a page sets it beside the default, \
         and in the 3 m run-up tank, the paper's reproduction. No relaxation factor in the pressure solve and no artificial compressibility.\n\
         - Collision: Koshizuka et al. (1998), distance 0.5 l0, restitution 0.2 (literature values, not tuned).\n\
         - Free surface: β = 0.97 (docs/method.md §3.2) where the approximate projection flags the surface; the exact projection flags none (§4).\n\
         - Kernel and radii: quartic spline (the paper's), r_e = 3.1 l0 for every operator (the paper gives no r_e; 2.5, 3.1 and 4.0 and the classic kernel are compared in the speed–accuracy page).\n\
         - Time step: Courant number 0.1 (docs/method.md §3.6). PPE: CG preconditioned by smoothed-aggregation multigrid (one V(1,1) cycle; the hierarchy built once every {} solves and followed by particle in between, §5) to a relative residual of 1e-8.\n\
         - Eddy viscosity ν_t = 0.002 m²/s where a run says so (the paper's value for its channel case); otherwise inviscid.\n",
        crate::report::sig(mps_core::Projection::exact().reference_relaxation(), 2),
        mps_core::config::ppe::DEFAULT_MULTIGRID_REUSE,
    ));
    crate::report::write_page(&suite.page("index.md"), &s)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_inside_the_workspace_are_printed_relative_to_it() {
        let root = workspace_root();
        assert_eq!(
            workspace_relative(&root.join("target/verify-runs/quick")),
            "target/verify-runs/quick"
        );
        // A path that does not resolve under the root is printed as given.
        assert_eq!(
            workspace_relative(Path::new("no-such-dir/runs")),
            "no-such-dir/runs"
        );
    }

    #[test]
    fn messages_name_workspace_paths_relative_to_the_root() {
        let msg = format!(
            "outputs up to then are in {}; see {}/x",
            workspace_root().join("target/runs/a").display(),
            workspace_root().display()
        );
        assert_eq!(
            without_workspace_root(&msg),
            "outputs up to then are in target/runs/a; see x"
        );
    }

    /// A suite of the quick profile writing to a fresh temporary folder.
    fn scratch_suite(name: &str, jobs: usize) -> Suite {
        let root = std::env::temp_dir().join(format!("mps-verify-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        Suite::new(
            Profile::quick(),
            root.join("reports"),
            root.join("runs"),
            Box::new(|_| {}),
            jobs,
        )
    }

    /// A second invocation on `suite`'s folders, with `--resume` or not.
    fn invoked_again(suite: &Suite, resume: bool) -> Suite {
        let mut s = Suite::new(
            Profile::quick(),
            suite.reports.clone(),
            suite.work.clone(),
            Box::new(|_| {}),
            1,
        );
        s.resume = resume;
        s
    }

    /// An outcome without what depends on the machine's load and the
    /// folder: wall times and the output directory.
    fn without_timing(mut o: Outcome) -> Outcome {
        o.wall_s = 0.0;
        o.dir = PathBuf::new();
        if let Some(out) = &mut o.output {
            out.summary.wall_time_s = 0.0;
            out.summary.scene.output.directory = None;
        }
        o
    }

    #[test]
    fn a_resumed_suite_reads_back_the_runs_a_stopped_one_finished() {
        let dam = |end: &str| {
            RunSpec::new(
                "dam",
                scenes::DAM_BREAK,
                vec![
                    "numerics.particle_spacing=0.0146".into(),
                    format!("numerics.end_time={end}"),
                    "output.snapshot_interval=0".into(),
                ],
            )
        };
        let mut first = scratch_suite("resume", 1);
        let done = first.run_spec(&dam("0.3")).unwrap();
        assert!(done.completed().is_ok(), "{:?}", done.error);
        let again = |resume: bool| invoked_again(&first, resume);
        // Read back, not run: the same outcome to the wall time.
        let mut resumed = again(true);
        resumed.prefetch(&[dam("0.3")]).unwrap();
        assert_eq!(resumed.run_spec(&dam("0.3")).unwrap(), done);
        // Another scene under the same label runs.
        let longer = again(true).run_spec(&dam("0.35")).unwrap();
        assert!(longer.summary().unwrap().steps > done.summary().unwrap().steps);
        // Without resume, the same scene runs again: another wall time.
        let rerun = again(false).run_spec(&dam("0.3")).unwrap();
        assert_ne!(rerun.wall_s, done.wall_s);
        assert_eq!(without_timing(rerun), without_timing(done));
        let _ = std::fs::remove_dir_all(first.work.parent().unwrap());
    }

    /// A run stopped after a checkpoint (here by a step limit, as a kill
    /// would) continues from it under `--resume` when this build started it,
    /// and ends as the unbroken run; a checkpoint another build started is
    /// not continued.
    #[test]
    fn a_resumed_suite_continues_a_stopped_run_from_its_checkpoint() {
        let spec = RunSpec::new(
            "dam",
            scenes::DAM_BREAK,
            vec![
                "numerics.particle_spacing=0.0146".into(),
                "numerics.end_time=0.3".into(),
                "output.snapshot_interval=0".into(),
            ],
        );
        let mut first = scratch_suite("continue-whole", 1);
        let whole = first.run_spec(&spec).unwrap();
        assert!(whole.completed().is_ok(), "{:?}", whole.error);

        let stopped = scratch_suite("continue", 1);
        let dir = stopped.work.join("dam");
        let all = settings(&spec.label, &spec.overrides);
        let mut scene = Scene::from_toml_str_with(spec.base, &all, None).unwrap();
        scene.output.checkpoint_interval = scene.numerics.end_time / CHECKPOINTS_PER_RUN;
        let hash = mps_cases::run::scene_hash(&scene);
        let steps = whole.summary().unwrap().steps;
        let partial = run(
            &scene,
            RunOptions {
                out_dir: Some(dir.clone()),
                max_steps: Some(steps / 2),
                ..RunOptions::default()
            },
        )
        .unwrap();
        assert!(partial.summary.steps < steps);
        let at = Checkpoint::read(&dir).unwrap().simulation.steps;
        assert!(at > 0 && at <= steps / 2, "a checkpoint at step {at}");

        // Another build's checkpoint is not continued.
        std::fs::write(dir.join(STARTED_BY), "fnv1a64:0 other\n").unwrap();
        assert!(!resumable(&dir, &hash));
        std::fs::write(dir.join(STARTED_BY), started_by(&hash)).unwrap();
        assert!(resumable(&dir, &hash));

        let continued = invoked_again(&stopped, true).run_spec(&spec).unwrap();
        assert!(continued.wall_s >= partial.summary.wall_time_s);
        assert!(
            !Checkpoint::path(&dir).exists(),
            "the stored outcome replaces the checkpoint"
        );
        assert_eq!(without_timing(continued), without_timing(whole));
        for s in [&first, &stopped] {
            let _ = std::fs::remove_dir_all(s.work.parent().unwrap());
        }
    }

    #[test]
    fn two_labels_of_the_same_physics_share_one_run() {
        let dam = |label: &str, name: &str| {
            let mut spec = RunSpec::new(
                label,
                scenes::DAM_BREAK,
                vec![
                    "numerics.particle_spacing=0.0146".into(),
                    "numerics.end_time=0.3".into(),
                ],
            );
            spec.overrides.push(format!("name=\"{name}\""));
            spec
        };
        let mut suite = scratch_suite("shared", 1);
        let (a, b) = (dam("a", "x"), dam("b", "y"));
        suite.prefetch(&[a.clone(), b.clone()]).unwrap();
        let (oa, ob) = (suite.run_spec(&a).unwrap(), suite.run_spec(&b).unwrap());
        assert_eq!((oa.label.as_str(), ob.label.as_str()), ("a", "b"));
        assert_eq!(
            Outcome {
                label: "a".into(),
                ..ob
            },
            oa
        );
        assert!(suite.work.join("a").is_dir() && !suite.work.join("b").exists());
        let _ = std::fs::remove_dir_all(suite.work.parent().unwrap());
    }

    #[test]
    fn prefetched_runs_equal_the_runs_one_after_another() {
        // Two short runs, a dam break and a run-up (moving surfaces, wall
        // forces), so that the series move.
        let specs = [
            RunSpec::new(
                "dam",
                scenes::DAM_BREAK,
                vec![
                    "numerics.particle_spacing=0.0146".into(),
                    "numerics.end_time=0.3".into(),
                    "output.snapshot_interval=0".into(),
                ],
            ),
            RunSpec::new(
                "runup",
                scenes::RUNUP,
                [
                    runup::overrides(0.6, 0.075).unwrap(),
                    vec![
                        "numerics.end_time=0.6".into(),
                        "output.snapshot_interval=0".into(),
                    ],
                ]
                .concat(),
            ),
        ];
        let mut one_by_one = scratch_suite("sequential", 1);
        let expected: Vec<Outcome> = specs
            .iter()
            .map(|s| one_by_one.run_spec(s).map(without_timing))
            .collect::<anyhow::Result<_>>()
            .unwrap();
        for e in &expected {
            let out = e.completed().unwrap();
            assert!(out.global.len() > 3 && !out.probes.is_empty());
        }
        for jobs in [2, 1] {
            let mut suite = scratch_suite(&format!("prefetch-{jobs}"), jobs);
            suite.prefetch(&specs).unwrap();
            for (s, e) in specs.iter().zip(&expected) {
                // Bit for bit: every series and summary figure.
                assert_eq!(
                    &without_timing(suite.run_spec(s).unwrap()),
                    e,
                    "{}",
                    s.label
                );
            }
            // After the prefetch, a run outside the plan is refused.
            let err = suite
                .run("unplanned", scenes::DAM_BREAK, &specs[0].overrides)
                .unwrap_err();
            assert!(err.to_string().contains("not in its page's plan"), "{err}");
            // A planned label with other settings is refused too.
            assert!(suite.run("dam", scenes::DAM_BREAK, &[]).is_err());
            let _ = std::fs::remove_dir_all(suite.work.parent().unwrap());
        }
        let _ = std::fs::remove_dir_all(one_by_one.work.parent().unwrap());
    }

    #[test]
    fn parallel_runs_are_limited_by_the_memory_of_the_largest() {
        let gb = 1e9;
        // The two largest (3 + 2 GB) do not fit in 4.5 GB: one at a time.
        assert_eq!(
            jobs_that_fit(3, vec![1.0 * gb, 3.0 * gb, 2.0 * gb], Some(4.5 * gb)),
            1
        );
        assert_eq!(
            jobs_that_fit(3, vec![1.0 * gb, 3.0 * gb, 2.0 * gb], Some(5.0 * gb)),
            2
        );
        assert_eq!(
            jobs_that_fit(3, vec![1.0 * gb, 3.0 * gb, 2.0 * gb], Some(6.0 * gb)),
            3
        );
        // Never more jobs than runs, never fewer than one.
        assert_eq!(jobs_that_fit(8, vec![gb, gb], Some(100.0 * gb)), 2);
        assert_eq!(jobs_that_fit(2, vec![9.0 * gb], Some(gb)), 1);
        // Memory unknown: as asked.
        assert_eq!(jobs_that_fit(4, vec![gb; 8], None), 4);
    }

    #[test]
    fn no_label_is_planned_with_two_settings_in_either_profile() {
        for p in [Profile::quick(), Profile::full()] {
            let mut seen = std::collections::HashMap::new();
            for s in plan(&p).unwrap() {
                let earlier = seen.insert(s.label.clone(), (s.base, s.overrides.clone()));
                assert!(
                    earlier.is_none_or(|e| e == (s.base, s.overrides.clone())),
                    "profile {}: `{}`",
                    p.name,
                    s.label
                );
            }
        }
    }

    #[test]
    fn pages_are_named_by_their_files_and_bring_the_pages_they_read() {
        for page in Page::ALL {
            assert_eq!(Page::parse(page.name()).unwrap(), page);
        }
        let err = Page::parse("runups").unwrap_err().to_string();
        assert!(
            err.contains("no page `runups`") && err.contains("dam_break"),
            "{err}"
        );
        assert_eq!(
            Page::with_prerequisites(&[Page::Stability, Page::DamBreak]),
            [
                Page::Runup,
                Page::Convergence,
                Page::Stability,
                Page::DamBreak
            ]
        );
        assert_eq!(Page::with_prerequisites(&[Page::Scheme]), [Page::Scheme]);
        // Every page together plans what the whole suite plans.
        let p = Profile::quick();
        assert_eq!(plan_pages(&p, &Page::ALL).unwrap(), plan(&p).unwrap());
        assert!(plan_pages(&p, &[Page::DamBreak]).unwrap().len() < plan(&p).unwrap().len());
    }

    #[test]
    fn the_plan_lists_each_run_once_longest_first_with_its_scene_estimate() {
        let suite = scratch_suite("planned", 1);
        let specs = plan(&suite.profile).unwrap();
        let runs = suite.planned(&specs).unwrap();
        assert!(runs.len() > 10 && runs.len() <= specs.len());
        let sizes: Vec<f64> = runs
            .iter()
            .map(|(label, e)| {
                e.unwrap_or_else(|| panic!("`{label}` does not load"))
                    .particle_steps()
            })
            .collect();
        assert!(sizes.windows(2).all(|w| w[0] >= w[1]), "{sizes:?}");
        // The first is the scene's own estimate.
        let (label, _) = &runs[0];
        let spec = specs.iter().find(|s| &s.label == label).unwrap();
        let scene =
            Scene::from_toml_str_with(spec.base, &settings(label, &spec.overrides), None).unwrap();
        assert_eq!(scene.size_estimate().particle_steps(), sizes[0]);
        // Nothing ran.
        assert!(suite.cache.is_empty() && !suite.work.exists());
    }

    #[test]
    fn a_partial_index_rewrites_its_pages_sections_and_keeps_the_others() {
        let suite = scratch_suite("partial-index", 1);
        let old = "# MPS solver: validation report\n\nGenerated by an earlier run.\n\n\
                   ## [Solitary wave](solitary.md)\n\n- old solitary line\n\n\
                   ## [Run-up](runup.md)\n\n- old run-up line\n\n\
                   ## Tuned coefficients, in plain words\n\n- old coefficients\n";
        crate::report::write_page(&suite.page("index.md"), old).unwrap();
        let runup = PageSummary {
            file: "runup.md",
            title: "Run-up",
            lines: vec!["new run-up line".into()],
        };
        write_index(&suite, &[runup], 1.0, true).unwrap();
        let new = std::fs::read_to_string(suite.page("index.md")).unwrap();
        assert!(new.contains("--pages runup"), "{new}");
        assert!(
            new.contains("## [Solitary wave](solitary.md)\n\n- old solitary line\n\n"),
            "{new}"
        );
        assert!(
            new.contains("- new run-up line") && !new.contains("old run-up line"),
            "{new}"
        );
        // The sections stay in the index's order, and the coefficients are written once, anew.
        assert!(new.find("solitary.md").unwrap() < new.find("runup.md").unwrap());
        assert_eq!(new.matches("## Tuned coefficients").count(), 1);
        assert!(!new.contains("old coefficients"));
        // A whole suite's index keeps nothing.
        let solitary = PageSummary {
            file: "solitary.md",
            title: "Solitary wave",
            lines: vec!["new solitary line".into()],
        };
        write_index(&suite, &[solitary], 1.0, false).unwrap();
        let whole = std::fs::read_to_string(suite.page("index.md")).unwrap();
        assert!(
            !whole.contains("run-up line") && !whole.contains("--pages"),
            "{whole}"
        );
    }

    #[test]
    fn a_written_page_ends_with_the_build_that_wrote_it() {
        let suite = scratch_suite("stamp", 1);
        let page = suite.page("x.md");
        crate::report::write_page(&page, "# X\n\nbody").unwrap();
        stamp_build(&page, "quick").unwrap();
        let text = std::fs::read_to_string(&page).unwrap();
        assert!(text.starts_with("# X\n\nbody\n\n---\n"), "{text}");
        assert!(text.contains(stored::SOURCE_FINGERPRINT) && text.contains("profile `quick`"));
    }

    #[test]
    fn a_label_planned_twice_with_other_settings_is_refused_before_anything_runs() {
        let mut suite = scratch_suite("twice", 1);
        let a = RunSpec::new("a", scenes::STILL, vec![]);
        let b = RunSpec::new("a", scenes::STILL, vec!["numerics.end_time=3.0".into()]);
        let err = suite.prefetch(&[a, b]).unwrap_err();
        assert!(
            err.to_string().contains("reused with other settings"),
            "{err}"
        );
        assert!(suite.cache.is_empty());
    }

    #[test]
    fn headlines_round_and_render_in_order() {
        let mut h = Headlines::default();
        h.num("a", 0.123456, 3);
        h.text("b", "stopped");
        assert_eq!(h.get("a"), Some(0.123));
        assert_eq!(h.get("b"), None);
        assert_eq!(h.render(), "a: 0.123\nb: stopped\n");
    }
}
