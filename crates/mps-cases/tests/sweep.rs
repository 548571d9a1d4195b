//! `mps sweep`: a study's runs, its table, continuing it, and bad studies.

use std::path::Path;
use std::process::Command;

mod common;
use common::study;

fn sweep(study: &Path, out: &Path) -> (bool, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_mps"))
        .args(["sweep", study.to_str().unwrap(), "--jobs", "2", "--out"])
        .arg(out)
        .output()
        .expect("mps runs");
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn a_two_by_two_study_runs_four_scenes_and_a_second_call_skips_them() {
    let dir = tempfile::tempdir().unwrap();
    let s = study(
        dir.path(),
        "scene = \"tiny.toml\"\n[vary]\n\"numerics.end_time\" = [0.02, 0.03]\n\"fluid.depth\" = [0.2, 0.25]\n",
    );
    let out = dir.path().join("out");
    let (ok, err) = sweep(&s, &out);
    assert!(ok, "{err}");
    let table = std::fs::read_to_string(out.join("study.csv")).unwrap();
    let lines: Vec<&str> = table.lines().collect();
    assert_eq!(lines.len(), 5, "{table}");
    assert!(
        lines[0]
            .starts_with("run,fluid.depth,numerics.end_time,status,wall_time_s,particle_steps,"),
        "{}",
        lines[0]
    );
    assert!(lines[0].contains("level.max_m"), "{}", lines[0]);
    // The Cartesian product, first key slowest, every run completed.
    for (line, (depth, end)) in
        lines[1..]
            .iter()
            .zip([(0.2, 0.02), (0.2, 0.03), (0.25, 0.02), (0.25, 0.03)])
    {
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!(
            (f[1].parse::<f64>().unwrap(), f[2].parse::<f64>().unwrap()),
            (depth, end)
        );
        assert_eq!(f[3], "completed", "{line}");
        assert!(f[5].parse::<u64>().unwrap() > 0, "{line}");
    }
    // Each run is the scene with its overrides: its summary holds them.
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run_0003/summary.json")).unwrap())
            .unwrap();
    assert_eq!(j["scene"]["fluid"]["depth"], 0.25);
    assert_eq!(j["scene"]["numerics"]["end_time"], 0.03);
    // Again: nothing runs, and the table is the same but for nothing.
    let before = std::fs::metadata(out.join("run_0000/summary.json"))
        .unwrap()
        .modified()
        .unwrap();
    let (ok, err) = sweep(&s, &out);
    assert!(ok, "{err}");
    assert!(err.contains("(4 skipped)"), "{err}");
    let after = std::fs::metadata(out.join("run_0000/summary.json"))
        .unwrap()
        .modified()
        .unwrap();
    assert_eq!(before, after);
    assert_eq!(
        std::fs::read_to_string(out.join("study.csv")).unwrap(),
        table
    );
    // A run lost (as after a kill) is run again, alone.
    std::fs::remove_dir_all(out.join("run_0002")).unwrap();
    let (ok, err) = sweep(&s, &out);
    assert!(ok, "{err}");
    assert!(err.contains("(3 skipped)"), "{err}");
    let again = std::fs::read_to_string(out.join("study.csv")).unwrap();
    assert_eq!(without_wall_time(&again), without_wall_time(&table));
}

#[test]
fn bad_studies_are_refused_by_name_and_write_nothing() {
    for (text, named) in [
        (
            "scene = \"tiny.toml\"\n[vray]\n\"fluid.depth\" = [0.2]\n",
            "vray",
        ),
        (
            "scene = \"tiny.toml\"\n[vary]\n\"fluid.depth\" = []\n",
            "empty list",
        ),
        ("scene = \"tiny.toml\"\n", "nothing to run"),
        (
            "scene = \"tiny.toml\"\n[vary]\n\"numerics.particle_spacing\" = [0.05, -1.0]\n",
            "run 1 (numerics.particle_spacing=-1.0)",
        ),
        (
            "scene = \"tiny.toml\"\n[[rows]]\n\"fluid.dpeth\" = 0.2\n",
            "dpeth",
        ),
        (
            "scene = \"missing.toml\"\n[[rows]]\n\"fluid.depth\" = 0.2\n",
            "missing.toml",
        ),
        (
            "scene = \"tiny.toml\"\nslurm = { time = \"1h\" }\n[[rows]]\n\"fluid.depth\" = 0.2\n",
            "slurm.time = \"1h\" is not a Slurm time limit",
        ),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let s = study(dir.path(), text);
        let out = dir.path().join("out");
        let (ok, err) = sweep(&s, &out);
        assert!(!ok, "{text}");
        assert!(err.contains(named), "{text}: {err}");
        assert!(!out.exists(), "{text}: wrote {}", out.display());
    }
}

fn mps(args: &[&str]) -> (bool, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_mps"))
        .args(args)
        .output()
        .expect("mps runs");
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn a_job_array_runs_one_row_per_task_and_collect_gives_the_local_table() {
    let dir = tempfile::tempdir().unwrap();
    let s = study(
        dir.path(),
        "scene = \"tiny.toml\"\nslurm = { time = \"00:10:00\" }\n[vary]\n\"fluid.depth\" = [0.2, 0.25]\n\"numerics.end_time\" = [0.02, 0.03]\n",
    );
    let (s, array, local) = (
        s.to_str().unwrap().to_owned(),
        dir.path().join("array"),
        dir.path().join("local"),
    );
    // The script: one task per row, each running that row.
    let scripts = dir.path().join("slurm");
    let (ok, _, err) = mps(&[
        "sweep",
        &s,
        "--out",
        array.to_str().unwrap(),
        "--emit",
        "slurm",
        scripts.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let script = std::fs::read_to_string(scripts.join("sweep.sbatch")).unwrap();
    assert!(script.starts_with("#!/bin/bash\n"), "{script}");
    assert!(script.contains("#SBATCH --array=0-3\n"), "{script}");
    assert!(script.contains("#SBATCH --time=00:10:00\n"), "{script}");
    assert!(
        script.contains("--task \"$SLURM_ARRAY_TASK_ID\""),
        "{script}"
    );
    // The tasks log into the output directory, which Slurm needs to exist.
    assert!(
        script.contains(&format!(
            "#SBATCH --output=\"{}/slurm_%A_%a.log\"\n",
            array.display()
        )),
        "{script}"
    );
    assert_eq!(
        std::fs::read_dir(&array).unwrap().count(),
        0,
        "emitting runs nothing"
    );
    // What each task does, one after another here.
    for k in ["3", "0", "2", "1"] {
        let (ok, _, err) = mps(&["sweep", &s, "--out", array.to_str().unwrap(), "--task", k]);
        assert!(ok, "{err}");
        assert!(!array.join("study.csv").exists(), "a task writes no table");
    }
    let (ok, _, err) = mps(&["sweep", &s, "--out", array.to_str().unwrap(), "--collect"]);
    assert!(ok, "{err}");
    let (ok, _, err) = mps(&["sweep", &s, "--out", local.to_str().unwrap(), "--jobs", "2"]);
    assert!(ok, "{err}");
    let strip = |t: String| -> Vec<String> {
        t.lines()
            .map(|l| {
                let mut f: Vec<&str> = l.split(',').collect();
                f.remove(4); // wall time
                f.join(",")
            })
            .collect()
    };
    let read = |d: &Path| std::fs::read_to_string(d.join("study.csv")).unwrap();
    assert_eq!(strip(read(&array)), strip(read(&local)));
    // A task out of range is refused and runs nothing.
    let (ok, _, err) = mps(&[
        "sweep",
        &s,
        "--out",
        dir.path().join("x").to_str().unwrap(),
        "--task",
        "4",
    ]);
    assert!(!ok);
    assert!(
        err.contains("--task 4 is out of range: the study has 4 runs"),
        "{err}"
    );
    assert!(!dir.path().join("x").exists());
    let (ok, _, err) = mps(&["sweep", &s, "--emit", "pbs", "d"]);
    assert!(!ok && err.contains("slurm"), "{err}");
}

/// The table without its wall-time column, which differs from run to run.
fn without_wall_time(table: &str) -> Vec<String> {
    let header = table.lines().next().unwrap_or_default();
    let column = header
        .split(',')
        .position(|c| c == "wall_time_s")
        .expect("a wall_time_s column");
    table
        .lines()
        .map(|l| {
            let mut f: Vec<&str> = l.split(',').collect();
            f.remove(column);
            f.join(",")
        })
        .collect()
}

fn state(run: &Path) -> Option<String> {
    let text = std::fs::read_to_string(run.join("summary.json")).ok()?;
    let j: serde_json::Value = serde_json::from_str(&text).ok()?;
    j["status"]["state"].as_str().map(str::to_string)
}

#[test]
fn a_study_killed_after_its_first_run_continues_to_the_uninterrupted_table() {
    use std::os::unix::process::CommandExt;
    use std::time::{Duration, Instant};
    let dir = tempfile::tempdir().unwrap();
    let s = study(
        dir.path(),
        // About half a second each: time for the kill to land mid-study.
        "scene = \"tiny.toml\"\n[vary]\n\"numerics.end_time\" = [8.0, 9.0, 10.0]\n",
    );
    let whole = dir.path().join("whole");
    let (ok, err) = sweep(&s, &whole);
    assert!(ok, "{err}");

    // One run at a time, in a process group of its own so that the kill
    // takes the running `mps run` child with it.
    let out = dir.path().join("out");
    let mut child = Command::new(env!("CARGO_BIN_EXE_mps"))
        .args(["sweep", s.to_str().unwrap(), "--jobs", "1", "--out"])
        .arg(&out)
        .stderr(std::process::Stdio::null())
        .process_group(0)
        .spawn()
        .unwrap();
    let runs = || (0..3).map(|k| out.join(format!("run_{k:04}")));
    let completed = || {
        runs()
            .filter(|r| state(r).as_deref() == Some("completed"))
            .count()
    };
    let start = Instant::now();
    while completed() == 0 {
        assert!(child.try_wait().unwrap().is_none(), "the study ended first");
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "no run completed"
        );
        std::thread::sleep(Duration::from_millis(1));
    }
    let killed = Command::new("kill")
        .args(["-KILL", "--", &format!("-{}", child.id())])
        .status()
        .unwrap();
    assert!(killed.success());
    child.wait().unwrap();
    let done = completed();
    assert!(done < 3, "the kill came after the whole study");
    assert!(!out.join("study.csv").exists());

    let (ok, err) = sweep(&s, &out);
    assert!(ok, "{err}");
    assert!(err.contains(&format!("({done} skipped)")), "{err}");
    let read = |d: &Path| std::fs::read_to_string(d.join("study.csv")).unwrap();
    assert_eq!(
        without_wall_time(&read(&out)),
        without_wall_time(&read(&whole))
    );
}

#[test]
fn a_study_too_large_for_the_machine_is_refused_with_its_estimate() {
    let dir = tempfile::tempdir().unwrap();
    let s = study(
        dir.path(),
        "scene = \"tiny.toml\"\n[vary]\n\"numerics.particle_spacing\" = [0.05, 1e-6]\n",
    );
    let out = dir.path().join("out");
    let start = std::time::Instant::now();
    let (ok, err) = sweep(&s, &out);
    assert!(!ok);
    assert!(err.contains("run 1"), "{err}");
    assert!(err.contains("particles") && err.contains("GiB"), "{err}");
    assert!(!out.exists(), "wrote {}", out.display());
    // Not a speed figure: a guard against building the 2e11 particles (the
    // hang this replaced grew past 4 GB in 15 s).
    assert!(start.elapsed() < std::time::Duration::from_secs(10));
}

#[test]
fn a_task_out_of_range_is_refused_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let s = study(
        dir.path(),
        "scene = \"tiny.toml\"\n[vary]\n\"fluid.depth\" = [0.2, 0.25]\n",
    );
    let out = dir.path().join("out");
    let (ok, _, err) = mps(&[
        "sweep",
        s.to_str().unwrap(),
        "--task",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!ok);
    assert!(err.contains("--task 2 is out of range"), "{err}");
    assert!(err.contains("2 runs"), "{err}");
    assert!(!out.exists(), "wrote {}", out.display());
}
