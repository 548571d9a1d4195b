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
    for want in ["dam_break", "runup_wall", "solitary_channel", "still_water"] {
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
