//! Running scenes: outputs, summary, listed times, and failures that leave
//! valid files behind.

use std::path::Path;

use mps_cases::probe::{pressure_at, wall_force, ProbeRecord};
use mps_cases::run::{run, RunError, RunOptions};
use mps_cases::scene::PressureEstimator;
use mps_cases::Scene;
use mps_core::{Simulation, StepError, StepRecord, Vec2};

/// A coarse, quick solitary wave (a few hundred fluid particles).
const WAVE: &str = r#"
name = "quick_wave"

[domain]
width = 3.0
wall_height = 0.8

[fluid]
depth = 0.3
initial = { kind = "solitary_wave", height = 0.2, crest_x = 1.5, velocity = "mass_consistent" }

[numerics]
particle_spacing = 0.05
end_time = 0.06
ppe = { source = { kind = "mixed", gamma = 0.2 } }

[[probes]]
kind = "crest"
name = "crest"
times = [0.0, 0.03]

[[probes]]
kind = "profile"
name = "profile"
times = [0.02, 0.06]

[[probes]]
kind = "runup"
name = "runup"
wall = "right"

[[probes]]
kind = "pressure"
name = "bed"
point = [1.5, 0.0]
estimator = "linear_fit"
average = [0.02, 0.06]

[[probes]]
kind = "surge_front"
name = "front"
times = [0.03]

[[probes]]
kind = "gauge"
name = "gauges"
x = [1.0, 1.5, 2.0]

[[probes]]
kind = "wall_force"
name = "force"
wall = "right"

[[probes]]
kind = "wave_fit"
name = "fit"
times = [0.0, 0.03]

[output]
sample_interval = 0.02
snapshot_interval = 0.03
"#;

/// The header of `global.csv`.
const GLOBAL_HEADER: [&str; 9] = [
    "time_s",
    "dt_s",
    "courant",
    "ppe_iterations",
    "fluid",
    "surface",
    "max_speed_m/s",
    "kinetic_energy_J/m",
    "potential_energy_J/m",
];

fn scene(sets: &[&str]) -> Scene {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Scene::from_toml_str_with(WAVE, &sets, None).unwrap()
}

fn summary(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).expect("summary.json exists");
    serde_json::from_str(&text).expect("summary.json is valid JSON")
}

/// Rows of a probe CSV (comment lines skipped), checking the header.
fn rows(path: &Path, header: &[&str]) -> Vec<Vec<f64>> {
    let mut r = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .from_path(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let h: Vec<String> = r.headers().unwrap().iter().map(str::to_owned).collect();
    assert_eq!(h, header, "{}", path.display());
    r.records()
        .map(|rec| rec.unwrap().iter().map(|v| v.parse().unwrap()).collect())
        .collect()
}

#[test]
fn a_run_writes_series_snapshots_and_summary() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let s = scene(&[]);
    let mut calls = 0;
    let mut cb = |p: &mps_cases::run::Progress| {
        calls += 1;
        assert!(p.time > 0.0 && p.end_time == 0.06);
    };
    let sum = run(
        &s,
        RunOptions {
            out_dir: Some(out.clone()),
            max_steps: None,
            progress: Some(&mut cb),
            observer: None,
        },
    )
    .unwrap()
    .summary;
    assert_eq!(calls, sum.steps);
    // The last step overshoots the end time by less than one Δt.
    assert!(sum.simulated_time_s >= 0.06 && sum.simulated_time_s < 0.06 + sum.global.dt_max);
    let j = summary(&out);
    assert_eq!(j["status"]["state"], "completed");
    assert_eq!(j["solver_version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(j["scene"]["name"], "quick_wave");
    assert_eq!(j["scene_hash"], mps_cases::run::scene_hash(&s));
    assert!(
        j["scene"]["numerics"]["time_step"]["max_dt"]
            .as_f64()
            .unwrap()
            > 0.0
    );
    assert_eq!(j["steps"].as_u64().unwrap() as usize, sum.steps);

    // Series: a row at 0, at the sampling times, and at the end.
    let g = rows(&out.join("global.csv"), &GLOBAL_HEADER);
    assert_eq!(g[0][0], 0.0);
    assert!(g.len() >= 4, "{g:?}");
    assert_eq!(g.last().unwrap()[0], sum.simulated_time_s);
    let crest = rows(
        &out.join("crest.csv"),
        &["time_s", "crest_x_m", "crest_height_m"],
    );
    assert_eq!(crest.len(), g.len());
    // The crest starts at x0 = 1.5 m and moves right; its height is that
    // of the lattice tops (rows l0 = 0.05 m apart), within l0 of H = 0.2 m.
    assert!(
        (crest[0][1] - 1.5).abs() < 0.5 * 0.05 && (crest[0][2] - 0.2).abs() < 0.05,
        "{crest:?}"
    );
    assert!(crest.last().unwrap()[1] > crest[0][1], "{crest:?}");
    rows(
        &out.join("runup.csv"),
        &["time_s", "runup_m", "max_runup_m"],
    );
    rows(&out.join("bed.csv"), &["time_s", "pressure_Pa"]);
    rows(&out.join("front.csv"), &["time_s", "front_x_m"]);
    rows(
        &out.join("force.csv"),
        &["time_s", "force_N/m", "smoothed_N/m", "max_force_N/m"],
    );
    for t in ["0.0200", "0.0600"] {
        let prof = rows(&out.join(format!("profile_t{t}.csv")), &["x_m", "eta_m"]);
        // One row per lattice column holding fluid (59 at the start; a
        // column can empty while its particles cross a bin boundary).
        assert!(prof.len() >= 50 && prof.len() <= 59, "{}", prof.len());
        assert!(prof.windows(2).all(|w| w[0][0] < w[1][0]), "sorted by x");
    }
    assert!(out.join("particles.pvd").exists());
    assert!(out.join("particles_000000.vtp").exists());

    // Figures at listed times.
    let probes = j["probes"].as_array().unwrap();
    let at = probes[0]["at"].as_array().unwrap();
    assert_eq!(at.len(), 2);
    assert_eq!(at[0]["time"], 0.0);
    assert_eq!(at[1]["time"], 0.03);
    let x = at[1]["x"].as_f64().unwrap();
    // c = sqrt(g (h + H)) ≈ 2.2 m/s: about 7 cm in 0.03 s.
    assert!(x > 1.5 && x < 1.65, "{x}");
    assert_eq!(probes[1]["at"].as_array().unwrap().len(), 2);
    assert!(probes[2]["max_m"].as_f64().is_some());
    let avg = &probes[3]["average"];
    assert!(
        (avg["covered"].as_f64().unwrap() - 0.04).abs() < 1e-9,
        "{avg}"
    );
    assert!(avg["mean_pa"].as_f64().unwrap() > 0.0);
    assert_eq!(probes[4]["at"][0]["time"], 0.03);
    // The gauge under the crest's start reads the wave's height within a
    // spacing, as the crest does.
    assert_eq!(probes[5]["kind"], "gauge");
    let gauges = probes[5]["gauges"].as_array().unwrap();
    assert_eq!(gauges.len(), 3);
    let under = gauges[1]["max_eta"].as_f64().unwrap();
    assert!((under - 0.2).abs() < 0.05, "{under}");
    // The wall force's reference is ρ g h² / 2 at h = 0.3 m; the wave's tail
    // raises the water at the right wall, so the maximum is a positive force.
    assert_eq!(probes[6]["kind"], "wall_force");
    let hydrostatic = probes[6]["hydrostatic_n_per_m"].as_f64().unwrap();
    assert!(
        (hydrostatic - 0.5 * 1000.0 * 9.81 * 0.09).abs() < 1e-9,
        "{hydrostatic}"
    );
    assert!(probes[6]["max_n_per_m"].as_f64().unwrap() > 0.0);
    let ratio = probes[6]["max_over_hydrostatic"].as_f64().unwrap();
    let max = probes[6]["max_n_per_m"].as_f64().unwrap();
    assert!((ratio - max / hydrostatic).abs() < 1e-12);
    // The lattice's staircase starts the wave low (method §6): its fitted
    // height is below H = 0.2 m, by less than a spacing.
    assert_eq!(probes[7]["kind"], "wave_fit");
    let fit = &probes[7]["at"][0];
    assert_eq!(fit["time"], 0.0);
    let a = fit["height"].as_f64().unwrap();
    assert!(a < 0.2 && a > 0.2 - 0.05, "{fit}");
}

#[test]
fn the_wave_fit_reads_the_initial_wave_of_stretched_columns() {
    // Columns stretched to h + η(x) (the default) put the top row on the
    // wave, so the fit at t = 0 recovers H = 0.2 m, x0 = 1.5 m and the
    // first-order width k = sqrt(4 h³ / (3 H)) = 0.4243 m from the
    // interpolated surface.
    let dir = tempfile::tempdir().unwrap();
    let s = scene(&[
        "fluid.initial.columns=\"stretched\"",
        "fluid.initial.profile=\"first_order\"",
    ]);
    let out = run(
        &s,
        RunOptions {
            out_dir: Some(dir.path().to_path_buf()),
            max_steps: Some(1),
            ..Default::default()
        },
    )
    .unwrap();
    let Some(ProbeRecord::WaveFit { samples, .. }) = out.probe("fit") else {
        panic!("no wave fit");
    };
    let f = samples[0];
    assert_eq!(f.time, 0.0);
    let k = (4.0f64 * 0.027 / 0.6).sqrt();
    assert!((f.height / 0.2 - 1.0).abs() < 0.02, "{f:?}");
    assert!((f.x - 1.5).abs() < 0.1 * 0.05, "{f:?}");
    assert!((f.width / k - 1.0).abs() < 0.03, "{f:?}");
}

#[test]
fn the_typed_series_are_the_csv_rows_and_an_observer_sees_every_step() {
    let dir = tempfile::tempdir().unwrap();
    let s = scene(&[]);
    let plain = run(
        &s,
        RunOptions {
            out_dir: Some(dir.path().join("plain")),
            ..Default::default()
        },
    )
    .unwrap();
    let mut steps = Vec::new();
    let mut bed = Vec::new();
    let mut force = Vec::new();
    let mut observer = |sim: &Simulation, rec: &StepRecord| {
        assert_eq!(sim.time(), rec.time);
        steps.push(rec.step);
        // The scene's pressure probe "bed", read from the particles.
        let at = Vec2::new(1.5, 0.0);
        bed.push(pressure_at(
            &sim.particles,
            at,
            2.5 * 0.05,
            PressureEstimator::LinearFit,
        ));
        // The scene's wall-force probe "force", on the right wall at x = 3.0.
        force.push(wall_force(&sim.particles, 3.0, 0.05));
    };
    let out = dir.path().join("observed");
    let observed = run(
        &s,
        RunOptions {
            out_dir: Some(out.clone()),
            observer: Some(&mut observer),
            ..Default::default()
        },
    )
    .unwrap();
    // Observing changes nothing, and sees every accepted step once.
    assert_eq!(plain.global, observed.global);
    assert_eq!(plain.probes, observed.probes);
    assert_eq!(plain.summary.probes, observed.summary.probes);
    assert_eq!(steps, (1..=observed.summary.steps).collect::<Vec<_>>());

    // The typed series are the CSV rows, bit for bit.
    let g = rows(&out.join("global.csv"), &GLOBAL_HEADER);
    let typed: Vec<Vec<f64>> = observed
        .global
        .iter()
        .map(|r| {
            vec![
                r.time,
                r.dt,
                r.courant,
                r.ppe_iterations as f64,
                r.counts.fluid as f64,
                r.surface as f64,
                r.max_speed,
                r.kinetic_energy,
                r.potential_energy,
            ]
        })
        .collect();
    assert_eq!(g, typed);
    let names: Vec<&str> = observed.probes.iter().map(|p| p.name()).collect();
    assert_eq!(
        names,
        ["crest", "profile", "runup", "bed", "front", "gauges", "force", "fit"]
    );
    for record in &observed.probes {
        let name = record.name();
        let csv = |header: &[&str]| rows(&out.join(format!("{name}.csv")), header);
        match record {
            ProbeRecord::Crest { samples, .. } => {
                let typed: Vec<Vec<f64>> = samples
                    .iter()
                    .map(|c| vec![c.time, c.x, c.height])
                    .collect();
                assert_eq!(csv(&["time_s", "crest_x_m", "crest_height_m"]), typed);
            }
            ProbeRecord::Runup { samples, .. } => {
                let typed: Vec<Vec<f64>> = samples
                    .iter()
                    .map(|r| vec![r.time, r.runup, r.max_runup])
                    .collect();
                assert_eq!(csv(&["time_s", "runup_m", "max_runup_m"]), typed);
            }
            ProbeRecord::Pressure { samples, .. } => {
                let typed: Vec<Vec<f64>> =
                    samples.iter().map(|p| vec![p.time, p.pressure]).collect();
                assert_eq!(csv(&["time_s", "pressure_Pa"]), typed);
                // The last row is the last step's state, as the observer saw it.
                assert_eq!(samples.last().map(|p| p.pressure), *bed.last().unwrap());
            }
            ProbeRecord::SurgeFront { samples, .. } => {
                let typed: Vec<Vec<f64>> = samples.iter().map(|f| vec![f.time, f.x]).collect();
                assert_eq!(csv(&["time_s", "front_x_m"]), typed);
            }
            ProbeRecord::Gauge { samples, .. } => {
                let typed: Vec<Vec<f64>> = samples
                    .iter()
                    .map(|g| [vec![g.time], g.eta.clone()].concat())
                    .collect();
                assert_eq!(csv(&["time_s", "eta_1_m", "eta_2_m", "eta_3_m"]), typed);
            }
            ProbeRecord::WallForce { samples, .. } => {
                let typed: Vec<Vec<f64>> = samples
                    .iter()
                    .map(|f| vec![f.time, f.force, f.smoothed, f.max_force])
                    .collect();
                assert_eq!(
                    csv(&["time_s", "force_N/m", "smoothed_N/m", "max_force_N/m"]),
                    typed
                );
                // Without a smoothing time the smoothed force is the force.
                assert!(samples.iter().all(|f| f.smoothed == f.force));
                // The last row is the last step's state, as the observer saw it.
                assert_eq!(samples.last().map(|f| f.force), force.last().copied());
            }
            ProbeRecord::WaveFit { samples, .. } => {
                let typed: Vec<Vec<f64>> = samples
                    .iter()
                    .map(|w| vec![w.time, w.x, w.height, w.width, w.rms])
                    .collect();
                assert_eq!(
                    csv(&["time_s", "x0_m", "height_m", "width_m", "rms_residual_m"]),
                    typed
                );
            }
            ProbeRecord::Profile { profiles, .. } => {
                let times: Vec<f64> = profiles.iter().map(|p| p.time).collect();
                assert_eq!(times, [0.02, 0.06]);
                for p in profiles {
                    let file = out.join(format!("{name}_t{:.4}.csv", p.time));
                    let typed: Vec<Vec<f64>> = p.points.iter().map(|s| vec![s.x, s.eta]).collect();
                    assert_eq!(rows(&file, &["x_m", "eta_m"]), typed);
                }
            }
        }
    }
    assert!(observed.probe("bed").is_some() && observed.probe("nope").is_none());
}

#[test]
fn a_step_limit_stops_early() {
    let dir = tempfile::tempdir().unwrap();
    let sum = run(
        &scene(&[]),
        RunOptions {
            out_dir: Some(dir.path().to_path_buf()),
            max_steps: Some(2),
            progress: None,
            observer: None,
        },
    )
    .unwrap()
    .summary;
    assert_eq!(sum.steps, 2);
    let j = summary(dir.path());
    assert_eq!(j["status"]["state"], "step_limit");
}

#[test]
fn a_failed_run_leaves_a_valid_summary_and_csvs() {
    let dir = tempfile::tempdir().unwrap();
    // A huge fixed Δt with a low Courant limit: the first step fails.
    let s = scene(&[r#"numerics.time_step={kind="fixed", dt=0.01, max_courant=0.05}"#]);
    let warnings = s.validate().unwrap();
    assert!(
        !warnings.is_empty(),
        "validation warns that this run will stop"
    );
    let err = run(
        &s,
        RunOptions {
            out_dir: Some(dir.path().to_path_buf()),
            ..Default::default()
        },
    )
    .unwrap_err();
    let RunError::Step { source, .. } = &err else {
        panic!("expected a step error, got {err:?}");
    };
    assert!(
        matches!(source, StepError::CourantExceeded { step: 1, .. }),
        "{source:?}"
    );
    let msg = err.to_string();
    assert!(
        msg.contains("step 1") && msg.contains("quick_wave"),
        "{msg}"
    );
    let j = summary(dir.path());
    assert_eq!(j["status"]["state"], "stopped");
    assert_eq!(j["status"]["step"], 1);
    assert!(j["status"]["message"].as_str().unwrap().contains("Courant"));
    // Steps completed without error, and the time before the failed one.
    assert_eq!(j["steps"], 0);
    assert_eq!(j["simulated_time_s"], 0.0);
    assert!(j["warnings"].as_array().unwrap().len() == warnings.len());
    // The series hold their t = 0 row and parse.
    let crest = rows(
        &dir.path().join("crest.csv"),
        &["time_s", "crest_x_m", "crest_height_m"],
    );
    assert_eq!(crest.len(), 1);
    assert_eq!(crest[0][0], 0.0);
    rows(&dir.path().join("global.csv"), &GLOBAL_HEADER);
    // The state at the failure is kept for diagnosis.
    assert!(dir.path().join("failure.vtp").exists());
    let files: Vec<&str> = j["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap())
        .collect();
    assert!(
        files.contains(&"failure.vtp") && files.contains(&"crest.csv"),
        "{files:?}"
    );
}

#[test]
fn a_particle_leaving_the_domain_names_it() {
    // No head room and walls barely above the crest: a wave that runs up
    // the right wall leaves the box. Use a dam break for a fast, sure exit.
    let text = r#"
name = "spill"
[domain]
width = 0.6
wall_height = 0.45
headroom = 0.0
[fluid]
depth = 0.0
initial = { kind = "dam_break", column_width = 0.2, column_height = 0.4 }
[numerics]
particle_spacing = 0.04
end_time = 2.0
"#;
    let s = Scene::from_toml_str(text).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let err = run(
        &s,
        RunOptions {
            out_dir: Some(dir.path().to_path_buf()),
            ..Default::default()
        },
    )
    .unwrap_err();
    match &err {
        RunError::Step {
            source: StepError::LeftDomain { particle, .. },
            ..
        } => {
            let j = summary(dir.path());
            assert_eq!(
                j["status"]["particle"].as_u64().unwrap() as usize,
                *particle
            );
        }
        other => panic!("expected LeftDomain, got {other:?}"),
    }
}

#[test]
fn an_invalid_scene_does_not_run() {
    let dir = tempfile::tempdir().unwrap();
    let err = run(
        &scene(&["numerics.end_time=0"]),
        RunOptions {
            out_dir: Some(dir.path().to_path_buf()),
            ..Default::default()
        },
    )
    .unwrap_err();
    assert!(matches!(err, RunError::Scene(_)), "{err:?}");
    assert!(err.to_string().contains("numerics.end_time"));
}

#[test]
fn a_stored_run_reads_back_equal_and_only_for_its_build_and_scene() {
    use mps_cases::run::scene_hash;
    use mps_cases::stored::{load, store, StoredRun, FILE, SOURCE_FINGERPRINT};
    let dir = tempfile::tempdir().unwrap();
    let s = scene(&[]);
    let output = run(
        &s,
        RunOptions {
            out_dir: Some(dir.path().to_path_buf()),
            ..Default::default()
        },
    )
    .unwrap();
    // Every probe kind, NaN-free or not, reads back bit for bit.
    assert_eq!(output.probes.len(), 8);
    let hash = scene_hash(&s);
    let stored = StoredRun {
        fingerprint: SOURCE_FINGERPRINT.to_string(),
        scene_hash: hash.clone(),
        output,
        error: None,
        wall_s: 1.5,
    };
    store(dir.path(), &stored).unwrap();
    assert_eq!(load(dir.path(), &hash), Some(stored.clone()));
    // Another scene, another build, a changed byte: not reused.
    let other = scene_hash(&scene(&["numerics.end_time=0.04"]));
    assert_ne!(other, hash);
    assert_eq!(load(dir.path(), &other), None);
    let foreign = StoredRun {
        fingerprint: "fnv1a64:0000000000000000".into(),
        ..stored.clone()
    };
    store(dir.path(), &foreign).unwrap();
    assert_eq!(load(dir.path(), &hash), None);
    store(dir.path(), &stored).unwrap();
    let path = dir.path().join(FILE);
    let mut bytes = std::fs::read(&path).unwrap();
    let k = bytes.len() / 2;
    bytes[k] ^= 1;
    std::fs::write(&path, &bytes).unwrap();
    assert_eq!(load(dir.path(), &hash), None);
    std::fs::write(&path, &bytes[..k]).unwrap();
    assert_eq!(load(dir.path(), &hash), None);
}
