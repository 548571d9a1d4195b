//! Studies: one base scene run over a table of overrides (`mps sweep`).
//!
//! A study file names a base scene and what to vary:
//!
//! ```toml
//! scene = "runup_wall.toml"          # relative to the study file
//! [vary]                             # the Cartesian product of the lists
//! "fluid.initial.height" = [0.1, 0.15]
//! "numerics.particle_spacing" = [0.05, 0.025]
//! [[rows]]                           # and/or explicit rows
//! "fluid.initial.height" = 0.2
//! ```
//!
//! Every row is a set of `--set KEY=VALUE` overrides of the base scene.
//! All rows are validated before any runs; each run writes to its own
//! directory `run_NNNN`, and a run whose `summary.json` says it completed
//! the same scene (by its hash) is not run again, so a killed study
//! continues where it stopped. `study.csv` gathers one row per run.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::run::scene_hash;
use crate::scene::{available_memory, gib, Scene, SceneError};

/// The study file as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyFile {
    /// The base scene, relative to the study file.
    pub scene: PathBuf,
    /// Keys and the lists of values whose Cartesian product is run.
    #[serde(default)]
    pub vary: BTreeMap<String, Vec<toml::Value>>,
    /// Explicit rows: key = value tables.
    #[serde(default)]
    pub rows: Vec<BTreeMap<String, toml::Value>>,
    /// How the study runs on a Slurm cluster (`mps sweep --emit slurm`).
    #[serde(default)]
    pub slurm: SlurmOptions,
}

/// The job-array settings of a study.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SlurmOptions {
    /// Time limit of one array task (one run), Slurm's `--time` format.
    /// Default `"01:00:00"`.
    #[serde(default = "default_task_time")]
    pub time: String,
}

impl Default for SlurmOptions {
    fn default() -> Self {
        Self {
            time: default_task_time(),
        }
    }
}

fn default_task_time() -> String {
    "01:00:00".into()
}

/// One run of a study: its overrides and its resolved scene.
#[derive(Debug, Clone)]
pub struct StudyRun {
    /// Index of the run (its directory is `run_NNNN`).
    pub index: usize,
    /// (key, value) overrides, in the study's key order.
    pub sets: Vec<(String, String)>,
    /// The base scene with the overrides applied, validated.
    pub scene: Scene,
    /// Its hash ([`scene_hash`]).
    pub hash: String,
}

/// A study, expanded and validated.
#[derive(Debug, Clone)]
pub struct Study {
    /// The base scene file.
    pub scene_path: PathBuf,
    /// Every key that some run sets, in order (the columns of `study.csv`).
    pub keys: Vec<String>,
    /// The runs.
    pub runs: Vec<StudyRun>,
    /// The job-array settings.
    pub slurm: SlurmOptions,
}

/// What is wrong with a study.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// The file could not be read or parsed.
    #[error("{file}: {message}")]
    File {
        /// The study file.
        file: String,
        /// What is wrong.
        message: String,
    },
    /// A run's scene is invalid.
    #[error("{file}: run {index} ({sets}): {source}")]
    Run {
        /// The study file.
        file: String,
        /// The run's index.
        index: usize,
        /// Its overrides, `KEY=VALUE, ...`.
        sets: String,
        /// The scene's error, naming the key.
        #[source]
        source: Box<SceneError>,
    },
}

impl Study {
    /// Reads, expands and validates the study file `path`: every run's
    /// scene is loaded with its overrides and checked (including the size
    /// guard against the memory available) before anything runs.
    pub fn load(path: &Path) -> Result<Study, StudyError> {
        let file = path.display().to_string();
        let err = |message: String| StudyError::File {
            file: file.clone(),
            message,
        };
        let text = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
        let spec: StudyFile = toml::from_str(&text).map_err(|e| err(e.message().to_owned()))?;
        if let Some((key, _)) = spec.vary.iter().find(|(_, v)| v.is_empty()) {
            return Err(err(format!(
                "vary.{key:?} is an empty list: give at least one value"
            )));
        }
        check_task_time(&spec.slurm.time).map_err(&err)?;
        if spec.vary.is_empty() && spec.rows.is_empty() {
            return Err(err("nothing to run: give a [vary] table or [[rows]]".into()));
        }
        let scene_path = path.parent().unwrap_or(Path::new("")).join(&spec.scene);
        let mut rows: Vec<Vec<(String, String)>> = product(&spec.vary);
        rows.extend(spec.rows.iter().map(|r| {
            r.iter()
                .map(|(k, v)| (k.clone(), v.to_string()))
                .collect::<Vec<_>>()
        }));
        let mut keys: Vec<String> = Vec::new();
        for (k, _) in rows.iter().flatten() {
            if !keys.contains(k) {
                keys.push(k.clone());
            }
        }
        let available = available_memory();
        let mut runs = Vec::with_capacity(rows.len());
        for (index, sets) in rows.into_iter().enumerate() {
            let flat: Vec<String> = sets.iter().map(|(k, v)| format!("{k}={v}")).collect();
            let run_err = |source| StudyError::Run {
                file: file.clone(),
                index,
                sets: flat.join(", "),
                source: Box::new(source),
            };
            let scene = Scene::load_with(&scene_path, &flat).map_err(run_err)?;
            scene.validate().map_err(run_err)?;
            if let Some(a) = available {
                scene
                    .size_estimate()
                    .fits(a, &scene.file_label())
                    .map_err(run_err)?;
            }
            let hash = scene_hash(&scene);
            runs.push(StudyRun {
                index,
                sets,
                scene,
                hash,
            });
        }
        Ok(Study {
            scene_path,
            keys,
            runs,
            slurm: spec.slurm,
        })
    }

    /// One line on the study's size, for the progress output: from
    /// [`Scene::size_estimate`] of every run.
    pub fn describe(&self) -> String {
        let (mut particle_steps, mut bytes) = (0.0, 0.0f64);
        for r in &self.runs {
            let e = r.scene.size_estimate();
            particle_steps += e.particle_steps();
            bytes = bytes.max(e.bytes);
        }
        format!(
            "{} runs of {}: about {:.2e} particle-steps in all, at most {} of memory per run",
            self.runs.len(),
            self.scene_path.display(),
            particle_steps,
            gib(bytes)
        )
    }
}

/// The Slurm job-array script of a study: task i runs
/// `EXE sweep STUDY --out DIR --task i`, one row of the study, and logs to
/// `DIR/slurm_JOB_i.log`. Slurm does not create the directory of
/// `--output` (a task whose log cannot be opened fails), so the caller
/// creates `dir` before submitting.
pub fn slurm_script(
    study: &Study,
    exe: &Path,
    study_file: &Path,
    dir: &Path,
    name: &str,
) -> String {
    let n = study.runs.len();
    let (exe, study_file, dir) = (
        exe.display().to_string(),
        study_file.display().to_string(),
        dir.display().to_string(),
    );
    format!(
        "#!/bin/bash\n\
         # The study {study} as a Slurm job array, one run per task; written by `mps sweep --emit slurm`.\n\
         # Submit: sbatch --wait THIS_FILE; then: {exe_sh} sweep {study_sh} --out {dir_sh} --collect\n\
         #SBATCH --job-name={job}\n\
         #SBATCH --array=0-{last}\n\
         #SBATCH --ntasks=1\n\
         #SBATCH --time={time}\n\
         #SBATCH --output={log}\n\
         exec {exe_sh} sweep {study_sh} --out {dir_sh} --task \"$SLURM_ARRAY_TASK_ID\"\n",
        study = study_file,
        job = sbatch_quote(name),
        last = n.saturating_sub(1),
        time = study.slurm.time,
        // `%` starts Slurm's file-name patterns: a literal one is `%%`.
        log = sbatch_quote(&format!("{}/slurm_%A_%a.log", dir.replace('%', "%%"))),
        exe_sh = sh_quote(&exe),
        study_sh = sh_quote(&study_file),
        dir_sh = sh_quote(&dir),
    )
}

/// A word for the shell: single-quoted, a `'` inside written `'\''`.
fn sh_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// An `#SBATCH` option's value: sbatch reads a double-quoted value whole,
/// spaces included.
fn sbatch_quote(s: &str) -> String {
    format!("\"{s}\"")
}

/// Checks `slurm.time` against Slurm's `--time` formats, so that a typo is
/// refused with the study rather than by sbatch after submission.
fn check_task_time(time: &str) -> Result<(), String> {
    let numbers = |s: &str, max: usize| {
        let parts: Vec<&str> = s.split(':').collect();
        parts.len() <= max
            && parts
                .iter()
                .all(|p| !p.is_empty() && p.bytes().all(|b| b.is_ascii_digit()))
    };
    let ok = match time.split_once('-') {
        // days-hours[:minutes[:seconds]]
        Some((days, rest)) => numbers(days, 1) && numbers(rest, 3),
        // minutes, minutes:seconds or hours:minutes:seconds
        None => numbers(time, 3),
    };
    if ok {
        Ok(())
    } else {
        Err(format!(
            "slurm.time = {time:?} is not a Slurm time limit: write MM, MM:SS, HH:MM:SS, D-HH, D-HH:MM or D-HH:MM:SS"
        ))
    }
}

/// The Cartesian product of the lists of `vary`, first key slowest.
fn product(vary: &BTreeMap<String, Vec<toml::Value>>) -> Vec<Vec<(String, String)>> {
    let mut rows: Vec<Vec<(String, String)>> = if vary.is_empty() {
        Vec::new()
    } else {
        vec![Vec::new()]
    };
    for (key, values) in vary {
        rows = rows
            .into_iter()
            .flat_map(|row| {
                values.iter().map(move |v| {
                    let mut r = row.clone();
                    r.push((key.clone(), v.to_string()));
                    r
                })
            })
            .collect();
    }
    rows
}

/// How many runs at once by default: the cores available.
pub fn available_jobs() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Threads of one run's pool when `jobs` runs share the cores:
/// ceil(cores / jobs), at least one. The numerics give the same bits at any
/// thread count, so this changes the wall time only.
pub fn threads_per_job(jobs: usize) -> usize {
    available_jobs().div_ceil(jobs.max(1)).max(1)
}

/// The executor of a study: `work(i)` for every `i` in `0..n`, at most
/// `jobs` at once, each on its own thread, in index order; `done(i,
/// result, running)` is called on the calling thread as each finishes (in
/// the order they finish), with the number of runs still running. After an
/// error from `done` no further run starts; those running finish and the
/// error is returned. A run that panics panics the caller once the others
/// finish.
pub fn execute<T: Send, E>(
    n: usize,
    jobs: usize,
    work: impl Fn(usize) -> T + Sync,
    mut done: impl FnMut(usize, T, usize) -> Result<(), E>,
) -> Result<(), E> {
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    let (next, running) = (AtomicUsize::new(0), AtomicUsize::new(0));
    let stop = AtomicBool::new(false);
    std::thread::scope(|scope| {
        let (tx, rx) = std::sync::mpsc::channel();
        for _ in 0..jobs.clamp(1, n.max(1)) {
            let tx = tx.clone();
            let (next, running, stop, work) = (&next, &running, &stop, &work);
            scope.spawn(move || loop {
                if stop.load(Ordering::SeqCst) {
                    break;
                }
                running.fetch_add(1, Ordering::SeqCst);
                let i = next.fetch_add(1, Ordering::SeqCst);
                if i >= n {
                    running.fetch_sub(1, Ordering::SeqCst);
                    break;
                }
                let value = work(i);
                running.fetch_sub(1, Ordering::SeqCst);
                if tx.send((i, value)).is_err() {
                    break;
                }
            });
        }
        // Only the workers hold senders: the loop ends when all have
        // finished (or one panicked, which the scope then re-raises).
        drop(tx);
        let mut result = Ok(());
        for (i, value) in rx {
            if result.is_ok() {
                if let Err(e) = done(i, value, running.load(Ordering::SeqCst)) {
                    stop.store(true, Ordering::SeqCst);
                    result = Err(e);
                }
            }
        }
        result
    })
}

/// The directory of run `index` under the study's output `dir`.
pub fn run_dir(dir: &Path, index: usize) -> PathBuf {
    dir.join(format!("run_{index:04}"))
}

/// Whether `dir` holds a completed run of the scene with `hash`.
pub fn completed(dir: &Path, hash: &str) -> bool {
    let Ok(text) = std::fs::read_to_string(dir.join("summary.json")) else {
        return false;
    };
    let Ok(j) = serde_json::from_str::<serde_json::Value>(&text) else {
        return false;
    };
    j["scene_hash"] == hash && j["status"]["state"] == "completed"
}

/// `study.csv` of the runs in `dir`: one row per run with its overrides,
/// status, wall time, particle-steps and every numeric figure of its
/// probes' summaries (`PROBE.FIELD`). A run without a summary is listed
/// with status `not run`.
pub fn table(study: &Study, dir: &Path) -> String {
    let summaries: Vec<Option<serde_json::Value>> = study
        .runs
        .iter()
        .map(|r| {
            let text = std::fs::read_to_string(run_dir(dir, r.index).join("summary.json")).ok()?;
            serde_json::from_str(&text).ok()
        })
        .collect();
    let figures: Vec<BTreeMap<String, f64>> = summaries
        .iter()
        .map(|s| s.as_ref().map(probe_figures).unwrap_or_default())
        .collect();
    let mut columns: Vec<String> = Vec::new();
    for f in &figures {
        for k in f.keys() {
            if !columns.contains(k) {
                columns.push(k.clone());
            }
        }
    }
    let mut out = String::from("run");
    for k in study.keys.iter().chain(
        ["status", "wall_time_s", "particle_steps"]
            .map(String::from)
            .iter(),
    ) {
        out.push(',');
        out.push_str(&csv_field(k));
    }
    for c in &columns {
        out.push(',');
        out.push_str(&csv_field(c));
    }
    out.push('\n');
    for ((run, summary), figs) in study.runs.iter().zip(&summaries).zip(&figures) {
        let mut row = vec![run.index.to_string()];
        for k in &study.keys {
            let v = run
                .sets
                .iter()
                .find(|(key, _)| key == k)
                .map(|s| s.1.clone());
            row.push(csv_field(&v.unwrap_or_default()));
        }
        match summary {
            Some(j) => {
                row.push(csv_field(
                    j["status"]["state"].as_str().unwrap_or("unknown"),
                ));
                row.push(j["wall_time_s"].to_string());
                let p = &j["particles"];
                let n: u64 = ["fluid", "wall", "dummy"]
                    .iter()
                    .filter_map(|k| p[k].as_u64())
                    .sum();
                row.push((n * j["steps"].as_u64().unwrap_or(0)).to_string());
            }
            None => row.extend(["not run".to_string(), String::new(), String::new()]),
        }
        for c in &columns {
            row.push(figs.get(c).map_or(String::new(), |v| v.to_string()));
        }
        out.push_str(&row.join(","));
        out.push('\n');
    }
    out
}

/// The numeric fields of each probe's summary, as `PROBE.FIELD`.
fn probe_figures(summary: &serde_json::Value) -> BTreeMap<String, f64> {
    let mut out = BTreeMap::new();
    for p in summary["probes"].as_array().into_iter().flatten() {
        let name = p["name"].as_str().unwrap_or("probe");
        for (k, v) in p.as_object().into_iter().flatten() {
            if let Some(x) = v.as_f64() {
                out.insert(format!("{name}.{k}"), x);
            }
        }
    }
    out
}

/// A CSV field, quoted when it holds a comma or a quote.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_owned()
    }
}

#[cfg(test)]
mod tests {
    use super::{check_task_time, execute};
    use std::sync::atomic::{AtomicUsize, Ordering};

    #[test]
    fn the_executor_runs_every_index_once_with_at_most_jobs_at_once() {
        let (now, peak) = (AtomicUsize::new(0), AtomicUsize::new(0));
        let mut seen = Vec::new();
        let work = |i: usize| {
            let k = now.fetch_add(1, Ordering::SeqCst) + 1;
            peak.fetch_max(k, Ordering::SeqCst);
            std::thread::sleep(std::time::Duration::from_millis(20));
            now.fetch_sub(1, Ordering::SeqCst);
            i * i
        };
        execute(7, 3, work, |i, sq, running| {
            assert_eq!(sq, i * i);
            assert!(running <= 3);
            seen.push(i);
            Ok::<(), ()>(())
        })
        .unwrap();
        seen.sort();
        assert_eq!(seen, (0..7).collect::<Vec<_>>());
        assert!(peak.load(Ordering::SeqCst) <= 3);
        // One job: strictly one after another.
        peak.store(0, Ordering::SeqCst);
        execute(3, 1, work, |_, _, running| {
            assert!(running <= 1);
            Ok::<(), ()>(())
        })
        .unwrap();
        assert_eq!(peak.load(Ordering::SeqCst), 1);
    }

    #[test]
    fn an_error_from_done_starts_no_further_run() {
        use std::sync::atomic::AtomicBool;
        let started = AtomicUsize::new(0);
        let refused = AtomicBool::new(false);
        let r = execute(
            10,
            1,
            |i| {
                started.fetch_add(1, Ordering::SeqCst);
                // A run that starts before run 1's result is handled lasts
                // until well after it is, so that the stop is set before the
                // worker asks for the next run, however the threads are
                // scheduled. Run 2 may or may not have started by then.
                if i >= 2 {
                    while !refused.load(Ordering::SeqCst) {
                        std::thread::yield_now();
                    }
                    std::thread::sleep(std::time::Duration::from_millis(100));
                }
            },
            |i, _, _| {
                if i == 1 {
                    refused.store(true, Ordering::SeqCst);
                    Err(i)
                } else {
                    Ok(())
                }
            },
        );
        assert_eq!(r, Err(1));
        // Runs 0 and 1, and at most run 2, which may have started while run
        // 1's result was on its way back.
        let n = started.load(Ordering::SeqCst);
        assert!((2..=3).contains(&n), "{n} runs started");
    }

    #[test]
    fn task_times_take_slurms_formats_only() {
        // sbatch --time: MM, MM:SS, HH:MM:SS, D-HH, D-HH:MM, D-HH:MM:SS.
        for ok in ["30", "30:00", "01:00:00", "2-12", "2-12:30", "2-12:30:00"] {
            assert_eq!(check_task_time(ok), Ok(()), "{ok}");
        }
        for bad in [
            "",
            "1h",
            "1:2:3:4",
            "1-",
            "-1",
            "1-2-3",
            "1:",
            "1-2:3:4:5",
            "1.5",
        ] {
            let e = check_task_time(bad).unwrap_err();
            assert!(e.starts_with("slurm.time = "), "{bad}: {e}");
        }
    }
}
