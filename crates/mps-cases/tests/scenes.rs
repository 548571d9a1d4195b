//! Every shipped scene file loads, validates and runs a few steps.

use std::path::PathBuf;

use mps_cases::run::{run, RunOptions};
use mps_cases::Scene;

fn scene_files() -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    files
}

#[test]
fn the_shipped_scenes_are_there() {
    let names: Vec<String> = scene_files()
        .iter()
        .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    for want in [
        "dam_break",
        "runup_wall",
        "runup_wall_long",
        "solitary_channel",
        "solitary_long",
        "still_water",
        "still_water_shallow",
    ] {
        assert!(names.iter().any(|n| n == want), "{names:?}");
    }
}

#[test]
fn every_scene_runs_a_few_steps() {
    for path in scene_files() {
        let scene = Scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
        let warnings = scene.validate().unwrap_or_else(|e| panic!("{e}"));
        for w in &warnings {
            eprintln!("{}: warning: {w}", path.display());
        }
        let stem = path.file_stem().unwrap().to_string_lossy().into_owned();
        assert_eq!(scene.name, stem, "a scene's name matches its file");
        let dir = tempfile::tempdir().unwrap();
        let sum = run(
            &scene,
            RunOptions {
                out_dir: Some(dir.path().to_path_buf()),
                max_steps: Some(3),
                progress: None,
                observer: None,
            },
        )
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .summary;
        assert_eq!(sum.steps, 3, "{}", path.display());
        assert!(dir.path().join("summary.json").exists());
        assert!(dir.path().join("global.csv").exists());
        for p in &scene.probes {
            if !matches!(p, mps_cases::scene::ProbeSpec::Profile(_)) {
                assert!(dir.path().join(format!("{}.csv", p.name())).exists());
            }
        }
    }
}

#[test]
fn the_channel_scene_takes_the_papers_eddy_viscosity_by_override() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/solitary_channel.toml");
    let s = Scene::load_with(
        &path,
        &[r#"numerics.viscosity={kind="constant_eddy",nu_t=0.002}"#.into()],
    )
    .unwrap();
    assert_eq!(s.numerics.method.viscosity.total(), 0.002 + 1e-6);
    s.validate().unwrap();
}

#[test]
fn the_long_scenes_hold_the_whole_wave() {
    // docs/method.md §7.5, §7.6: no truncation warning, and η ≤ 1 % of H at
    // both walls by the closed form sech²(k (x − x0)), k = sqrt(3 H / (4 h³)).
    for name in ["runup_wall_long", "solitary_long"] {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("scenes/{name}.toml"));
        let scene = Scene::load(&path).unwrap();
        let warnings = scene.validate().unwrap();
        assert!(warnings.is_empty(), "{name}: {warnings:?}");
        let mps_cases::scene::InitialCondition::SolitaryWave {
            height, crest_x, ..
        } = scene.fluid.initial
        else {
            panic!("{name} is not a solitary wave");
        };
        let h = scene.fluid.depth;
        let k = (3.0 * height / (4.0 * h * h * h)).sqrt();
        let tail = |dx: f64| 1.0 / (k * dx).cosh().powi(2);
        assert!(tail(crest_x) <= 0.01, "{name}: left wall");
        assert!(
            tail(scene.domain.width - crest_x) <= 0.01,
            "{name}: right wall"
        );
        if name == "solitary_long" {
            // The front tail at the end, the crest moved on at c = sqrt(g (h + H)).
            let c = (scene.fluid.gravity * (h + height)).sqrt();
            let end = crest_x + c * scene.numerics.end_time;
            assert!(tail(scene.domain.width - end) <= 0.01, "{name}: at the end");
            // At least two wavelengths 2 d, d = acosh(10) / k.
            assert!(end - crest_x >= 4.0 * 10f64.acosh() / k, "{name}: distance");
        }
    }
}

#[test]
fn the_size_estimate_counts_the_boundary_exactly_and_the_fluid_to_a_few_percent() {
    for path in scene_files() {
        let scene = Scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
        let est = scene.size_estimate();
        let (p, _) = scene.build().unwrap();
        let fluid = p.fluid_indices().count() as f64;
        let boundary = (p.len() - p.fluid_indices().count()) as f64;
        assert_eq!(est.boundary, boundary, "{}", path.display());
        // The area over l0² counts a column more than the lattice's and
        // the wave's rows to a fraction of a row each.
        let rel = (est.fluid - fluid).abs() / fluid;
        assert!(rel < 0.05, "{}: {} vs {fluid}", path.display(), est.fluid);
    }
}
