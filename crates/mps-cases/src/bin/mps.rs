//! `mps`: run or check a scene file.
//!
//! ```text
//! mps run SCENE.toml [--set KEY=VALUE]... [--out DIR] [--quiet]
//! mps run --resume DIR [SCENE.toml [--set KEY=VALUE]...] [--quiet]
//! mps check SCENE.toml [--set KEY=VALUE]...
//! mps sweep STUDY.toml [--jobs N] [--out DIR]
//! ```

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use mps_cases::checkpoint::Checkpoint;
use mps_cases::probe;
use mps_cases::run::{self, ProbeSummary, Progress, RunOptions, Status, Summary};
use mps_cases::scene::Prepared;
use mps_cases::study::{self, Study, StudyRun};
use mps_cases::Scene;

/// 2D MPS solver for water waves: runs the scenes described by TOML files.
#[derive(Parser)]
#[command(name = "mps", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scene: probes to CSV, snapshots to VTK, summary.json.
    Run {
        /// The scene file (with `--resume`: optional, checked against the
        /// checkpoint's scene).
        #[arg(required_unless_present = "resume")]
        scene: Option<PathBuf>,
        /// Override a scene key, e.g. `--set numerics.particle_spacing=0.02`
        /// or `--set 'numerics.viscosity={kind="constant_eddy",nu_t=0.002}'`
        /// (VALUE is a TOML value; a bare word is a string). A list entry is
        /// indexed as `probes.0.radius` or `'probes[0].radius'`. Repeatable.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Output directory (default: the scene's, `out/<name>`).
        #[arg(long, value_name = "DIR", conflicts_with = "resume")]
        out: Option<PathBuf>,
        /// Continue the run in DIR from its last checkpoint (written when
        /// `output.checkpoint_interval` > 0), with the scene stored there.
        #[arg(long, value_name = "DIR")]
        resume: Option<PathBuf>,
        /// No progress output.
        #[arg(long)]
        quiet: bool,
    },
    /// Validate a scene and print it resolved, with particle counts and
    /// warnings, without running it.
    Check {
        /// The scene file.
        scene: PathBuf,
        /// Override a scene key (as for `run`). Repeatable.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Run a study: a base scene over a table of overrides, as parallel
    /// processes; completed runs are skipped, so re-running continues a
    /// stopped study. Writes `study.csv` (one row per run).
    Sweep {
        /// The study file (see `mps_cases::study`).
        study: PathBuf,
        /// Runs at once (default: the cores available).
        #[arg(long)]
        jobs: Option<usize>,
        /// Output directory (default `out/<study file name>`).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Run only row K of the study (a task of a job array); writes no
        /// study.csv.
        #[arg(long, value_name = "K", conflicts_with_all = ["collect", "emit"])]
        task: Option<usize>,
        /// Run nothing: assemble study.csv from the runs already in the
        /// output directory (after a job array).
        #[arg(long, conflicts_with = "emit")]
        collect: bool,
        /// Run nothing: write the study as a job array for a scheduler
        /// (`slurm`) into DIR, as `DIR/sweep.sbatch`.
        #[arg(long, num_args = 2, value_names = ["KIND", "DIR"])]
        emit: Option<Vec<String>>,
    },
}

fn main() -> ExitCode {
    let result = match Cli::parse().command {
        Command::Run {
            scene,
            set,
            out,
            resume,
            quiet,
        } => match resume {
            Some(dir) => resume_run(dir, scene, set, quiet),
            None => run_scene(scene.expect("clap requires a scene"), set, out, quiet),
        },
        Command::Check { scene, set } => check(scene, set),
        Command::Sweep {
            study,
            jobs,
            out,
            task,
            collect,
            emit,
        } => Mode::of(task, collect, emit).and_then(|mode| sweep(study, jobs, out, mode)),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // A wrong key or a missing file is the user's to fix, not a
            // program bug: the message alone, whatever RUST_BACKTRACE says.
            eprintln!("error: {}", error_message(&e));
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes, each said once: a cause whose text the
/// message already holds is left out.
fn error_message(e: &anyhow::Error) -> String {
    let mut text = e.to_string();
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !text.contains(&c) {
            text.push_str(&format!("\n  caused by: {c}"));
        }
    }
    text
}

fn load(path: &PathBuf, set: &[String]) -> Result<Scene> {
    Ok(Scene::load_with(path, set)?)
}

fn check(path: PathBuf, set: Vec<String>) -> Result<()> {
    let scene = load(&path, &set)?;
    let Prepared {
        particles,
        config,
        warnings,
        ..
    } = scene.prepare()?;
    let c = probe::counts(&particles);
    println!("# {} — resolved scene\n", path.display());
    println!("{}", scene.resolved().to_toml());
    println!(
        "# particles: {} fluid, {} wall, {} dummy ({} in all)",
        c.fluid,
        c.wall,
        c.dummy,
        particles.len()
    );
    println!(
        "# l0 = {} m, r_e = {} / {} l0 (number density / Laplacian), {} dummy layers, still-water level y = {} m",
        config.l0,
        config.radii.number_density,
        config.radii.laplacian,
        scene.dummy_layers(),
        scene.still_level()
    );
    println!("# time step: {:?}", config.time_step);
    if let Some(b) = config.bounds {
        println!(
            "# domain bounds: x {:.4}..{:.4} m, y {:.4}..{:.4} m",
            b.min[0], b.max[0], b.min[1], b.max[1]
        );
    }
    let size = scene.size_estimate();
    println!(
        "# estimated: {:.3e} particles, about {:.2e} particle-steps, {} of memory ({} available)",
        size.particles(),
        size.particle_steps(),
        mps_cases::scene::gib(size.bytes),
        mps_cases::scene::available_memory().map_or("unknown".into(), mps_cases::scene::gib)
    );
    println!("# scene hash: {}", run::scene_hash(&scene));
    if warnings.is_empty() {
        println!("# no warnings");
    }
    for w in &warnings {
        println!("# warning: {w}");
    }
    Ok(())
}

fn run_scene(path: PathBuf, set: Vec<String>, out: Option<PathBuf>, quiet: bool) -> Result<()> {
    let scene = load(&path, &set)?;
    let prepared = scene.prepare()?;
    if !quiet {
        for w in &prepared.warnings {
            eprintln!("warning: {w}");
        }
    }
    let result = with_progress(scene.numerics.end_time, quiet, |report| {
        run::run_prepared(
            prepared,
            RunOptions {
                out_dir: out.clone(),
                max_steps: None,
                progress: Some(report),
                observer: None,
            },
        )
    });
    let dir = out.unwrap_or_else(|| scene.output_dir());
    let summary = result
        .with_context(|| format!("running {}", path.display()))?
        .summary;
    if !quiet {
        print_summary(&summary, &dir);
    }
    Ok(())
}

/// `mps run --resume DIR [SCENE]`: continues the run in `dir` from its
/// checkpoint; a scene given must be the checkpoint's.
fn resume_run(dir: PathBuf, scene: Option<PathBuf>, set: Vec<String>, quiet: bool) -> Result<()> {
    let expected = scene.map(|path| load(&path, &set)).transpose()?;
    if expected.is_none() && !set.is_empty() {
        anyhow::bail!(
            "--set with --resume needs the scene file, to check it against the checkpoint: a resumed run continues the scene it started with"
        );
    }
    // The end time for the progress line, from the checkpoint's scene.
    let end = Checkpoint::read(&dir)
        .ok()
        .and_then(|c| Scene::from_toml_str(&c.scene).ok())
        .map_or(1.0, |s| s.numerics.end_time);
    let result = with_progress(end, quiet, |report| {
        run::resume(
            &dir,
            expected.as_ref(),
            RunOptions {
                progress: Some(report),
                ..RunOptions::default()
            },
        )
    });
    let summary = result
        .with_context(|| format!("resuming {}", dir.display()))?
        .summary;
    if !quiet {
        print_summary(&summary, &dir);
    }
    Ok(())
}

/// Calls `f` with a progress reporter for a run to `end` s: a bar on a
/// terminal, a line every 5 % otherwise, nothing when `quiet`.
fn with_progress<T>(end: f64, quiet: bool, f: impl FnOnce(&mut dyn FnMut(&Progress)) -> T) -> T {
    let terminal = std::io::stderr().is_terminal();
    let bar = (!quiet && terminal).then(|| {
        let bar = ProgressBar::new(1000);
        bar.set_style(
            ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {bar:40} {percent:>3}% {msg} ETA {eta}",
            )
            .expect("valid template"),
        );
        bar.enable_steady_tick(Duration::from_millis(200));
        bar
    });
    let mut next_line = 0.0;
    let mut start = None;
    let mut report = |p: &Progress| {
        if quiet {
            return;
        }
        if let Some(bar) = &bar {
            bar.set_position(((p.time / p.end_time).min(1.0) * 1000.0) as u64);
            bar.set_message(format!(
                "t = {:.4}/{} s, {} steps, Δt {:.2e} s, Cr {:.3}",
                p.time, p.end_time, p.steps, p.dt, p.courant
            ));
        } else if p.time >= next_line {
            let frac = p.time / p.end_time;
            // From where this process started (a resumed run's checkpoint).
            let from = *start.get_or_insert((p.time - p.dt) / p.end_time);
            let eta = if frac > from {
                p.elapsed.as_secs_f64() * (1.0 - frac).max(0.0) / (frac - from)
            } else {
                0.0
            };
            eprintln!(
                "{:5.1} %  t = {:.4} s  steps {}  Δt {:.2e} s  Cr {:.3}  wall {:.1} s  ETA {:.0} s",
                100.0 * frac.min(1.0),
                p.time,
                p.steps,
                p.dt,
                p.courant,
                p.elapsed.as_secs_f64(),
                eta
            );
            while next_line <= p.time {
                next_line += 0.05 * end;
            }
        }
    };
    let result = f(&mut report);
    if let Some(bar) = &bar {
        bar.finish_and_clear();
    }
    result
}

fn print_summary(s: &Summary, dir: &std::path::Path) {
    let status = match &s.status {
        Status::Completed => "completed".to_owned(),
        other => format!("{other:?}"),
    };
    println!(
        "{}: {status}, {} steps to t = {:.4} s in {:.1} s wall time; {} fluid particles; outputs in {}",
        s.scene_name,
        s.steps,
        s.simulated_time_s,
        s.wall_time_s,
        s.particles.fluid,
        dir.display()
    );
    let g = &s.global;
    println!(
        "  kinetic energy {:.4e} → {:.4e} J/m (max {:.4e}), Δt {:.2e}..{:.2e} s, Cr max {:.3}, PPE iterations {} (max {} per step), wall-face contacts {}",
        g.kinetic_initial,
        g.kinetic_final,
        g.kinetic_max,
        g.dt_min,
        g.dt_max,
        g.courant_max,
        g.ppe_iterations_total,
        g.ppe_iterations_max,
        g.wall_contacts_total
    );
    for p in &s.probes {
        match p {
            ProbeSummary::Crest { name, at, last } => {
                for c in at.iter().chain(last) {
                    println!(
                        "  {name}: t = {:.4} s  crest x = {:.4} m  height = {:.4} m",
                        c.time, c.x, c.height
                    );
                }
            }
            ProbeSummary::Runup {
                name,
                max_m,
                max_over_depth,
                time_of_max,
                ..
            } => {
                if let (Some(r), Some(rh), Some(t)) = (max_m, max_over_depth, time_of_max) {
                    println!("  {name}: max run-up R = {r:.4} m, R/h = {rh:.4} at t = {t:.4} s");
                }
            }
            ProbeSummary::Profile { name, at } => {
                for a in at {
                    println!("  {name}: t = {:.4} s → {}", a.time, a.file);
                }
            }
            ProbeSummary::Pressure {
                name,
                hydrostatic_pa,
                last_pa,
                average,
                ..
            } => {
                if let Some(a) = average {
                    println!(
                        "  {name}: mean p over {}..{} s = {:.1} Pa, ρ g (h − y) = {:.1} Pa, ratio {}",
                        a.from,
                        a.to,
                        a.mean_pa,
                        hydrostatic_pa,
                        a.over_hydrostatic
                            .map_or("-".to_owned(), |r| format!("{r:.4}"))
                    );
                } else if let Some(p) = last_pa {
                    println!("  {name}: last p = {p:.1} Pa");
                }
            }
            ProbeSummary::SurgeFront { name, at, last } => {
                for f in at.iter().chain(last) {
                    println!("  {name}: t = {:.4} s  front x = {:.4} m", f.time, f.x);
                }
            }
            ProbeSummary::WaveFit { name, at, last } => {
                for w in at.iter().chain(last) {
                    println!(
                        "  {name}: t = {:.4} s  sech² fit x0 = {:.4} m  A = {:.4} m  k = {:.4} m  rms residual {:.2e} m",
                        w.time, w.x, w.height, w.width, w.rms
                    );
                }
            }
            ProbeSummary::Gauge { name, gauges } => {
                for g in gauges {
                    println!(
                        "  {name}: x = {:.4} m  highest η = {:.4} m at t = {:.4} s",
                        g.x, g.max_eta, g.time_of_max
                    );
                }
            }
            ProbeSummary::WallForce {
                name,
                max_n_per_m,
                time_of_max,
                hydrostatic_n_per_m,
                ..
            } => {
                if let (Some(f), Some(t)) = (max_n_per_m, time_of_max) {
                    println!(
                        "  {name}: max wall force {f:.1} N/m at t = {t:.4} s (hydrostatic ρ g h²/2 = {hydrostatic_n_per_m:.1} N/m)"
                    );
                }
            }
        }
    }
}

/// What `mps sweep` does.
enum Mode {
    /// Run every row not yet completed, then write study.csv.
    All,
    /// Run one row.
    Task(usize),
    /// Write study.csv from the runs on disk.
    Collect,
    /// Write a job-array script into the directory.
    EmitSlurm(PathBuf),
}

impl Mode {
    fn of(task: Option<usize>, collect: bool, emit: Option<Vec<String>>) -> Result<Mode> {
        Ok(match (task, collect, emit) {
            (Some(k), _, _) => Mode::Task(k),
            (_, true, _) => Mode::Collect,
            (_, _, Some(e)) => match e.as_slice() {
                [kind, dir] if kind == "slurm" => Mode::EmitSlurm(PathBuf::from(dir)),
                [kind, _] => anyhow::bail!("--emit {kind}: the scheduler must be `slurm`"),
                _ => anyhow::bail!("--emit takes a scheduler and a directory: --emit slurm DIR"),
            },
            _ => Mode::All,
        })
    }
}

fn sweep(path: PathBuf, jobs: Option<usize>, out: Option<PathBuf>, mode: Mode) -> Result<()> {
    let study = Study::load(&path)?;
    let stem = path
        .file_stem()
        .map_or("study".into(), |s| s.to_string_lossy());
    let dir = out.unwrap_or_else(|| PathBuf::from("out").join(stem.as_ref()));
    let jobs = jobs.unwrap_or_else(study::available_jobs).max(1);
    let exe = std::env::current_exe().context("locating the mps executable")?;
    let selected: Vec<&StudyRun> = match mode {
        Mode::EmitSlurm(to) => {
            // Absolute paths: the tasks start in the scheduler's directory.
            let abs = |p: &std::path::Path| std::path::absolute(p).unwrap_or(p.to_path_buf());
            let script = study::slurm_script(&study, &exe, &abs(&path), &abs(&dir), &stem);
            // The tasks' logs go to the output directory: Slurm needs it to exist.
            for d in [&to, &dir] {
                std::fs::create_dir_all(d).with_context(|| format!("creating {}", d.display()))?;
            }
            let file = to.join("sweep.sbatch");
            std::fs::write(&file, script).with_context(|| format!("writing {}", file.display()))?;
            println!("{}", file.display());
            return Ok(());
        }
        Mode::Collect => return write_table(&study, &dir),
        Mode::Task(k) => {
            let n = study.runs.len();
            let run = study.runs.get(k).with_context(|| {
                format!(
                    "--task {k} is out of range: the study has {n} runs (0..={})",
                    n.saturating_sub(1)
                )
            })?;
            vec![run]
        }
        Mode::All => study.runs.iter().collect(),
    };
    let one_task = selected.len() == 1 && study.runs.len() > 1;
    eprintln!("sweep: {} → {}", study.describe(), dir.display());
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let (todo, done): (Vec<&StudyRun>, Vec<&StudyRun>) = selected
        .into_iter()
        .partition(|r| !study::completed(&study::run_dir(&dir, r.index), &r.hash));
    let total = todo.len() + done.len();
    let mut finished = done.len();
    let mut failed = Vec::new();
    // One line for the whole study: rewritten in place on a terminal, a
    // new line per change in a log.
    let tty = std::io::stderr().is_terminal();
    let mut last = None;
    let mut progress = |finished: usize, running: usize, failed: usize| {
        if last == Some((finished, running, failed)) {
            return;
        }
        last = Some((finished, running, failed));
        let line = format!(
            "sweep: {finished}/{total} done ({} skipped), {running} running, {failed} failed",
            done.len()
        );
        if tty {
            eprint!("\r{line}   ");
        } else {
            eprintln!("{line}");
        }
    };
    // Each run is a child process (`mps run`), waited for by one of the
    // executor's threads.
    let child = |k: usize| -> Result<bool> {
        let r = todo[k];
        let mut cmd = std::process::Command::new(&exe);
        let run_dir = study::run_dir(&dir, r.index);
        // A killed run with a checkpoint of its scene continues from it.
        if Checkpoint::read(&run_dir).is_ok_and(|c| c.scene_hash == r.hash) {
            cmd.arg("run").arg("--resume").arg(&run_dir);
        } else {
            cmd.arg("run").arg(&study.scene_path);
            for (k, v) in &r.sets {
                cmd.arg("--set").arg(format!("{k}={v}"));
            }
            cmd.arg("--out").arg(&run_dir);
        }
        cmd.arg("--quiet");
        cmd.stdout(std::process::Stdio::null());
        let status = cmd
            .status()
            .with_context(|| format!("starting run {}", r.index))?;
        Ok(status.success())
    };
    if !todo.is_empty() {
        progress(finished, jobs.min(todo.len()), 0);
    }
    study::execute(todo.len(), jobs, child, |k, success, running| {
        finished += 1;
        if !success? {
            failed.push(todo[k].index);
        }
        progress(finished, running, failed.len());
        anyhow::Ok(())
    })?;
    progress(finished, 0, failed.len());
    if tty {
        eprintln!();
    }
    if !one_task {
        write_table(&study, &dir)?;
    }
    if !failed.is_empty() {
        anyhow::bail!(
            "{} of {total} runs stopped ({}); their summary.json says why",
            failed.len(),
            failed
                .iter()
                .map(|i| study::run_dir(&dir, *i).display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    Ok(())
}

/// Writes `study.csv` of the runs in `dir`, whole and then renamed: a kill
/// never leaves half a table.
fn write_table(study: &Study, dir: &std::path::Path) -> Result<()> {
    let table = dir.join("study.csv");
    let tmp = dir.join("study.csv.tmp");
    std::fs::write(&tmp, study::table(study, dir))
        .with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, &table).with_context(|| format!("writing {}", table.display()))?;
    println!("{}", table.display());
    Ok(())
}
