//! The `mps` command's errors: the message alone, each cause once.

use std::process::Command;

fn mps(args: &[&str]) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_mps"))
        .args(args)
        // As on a developer's machine: a user error is still not a bug.
        .env("RUST_BACKTRACE", "1")
        .output()
        .expect("mps runs");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn a_missing_file_is_one_line_without_a_backtrace() {
    let (ok, err) = mps(&["check", "no/such/scene.toml"]);
    assert!(!ok);
    assert!(err.starts_with("error: no/such/scene.toml: "), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        !err.contains("backtrace") && !err.contains("Caused by"),
        "{err}"
    );
}

#[test]
fn a_file_that_is_not_utf8_is_said_once() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.toml");
    std::fs::write(&path, [0xff, 0xfe, 0x00, 0x41]).unwrap();
    let (ok, err) = mps(&["check", path.to_str().unwrap()]);
    assert!(!ok);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(!err.contains("backtrace"), "{err}");
}

#[test]
fn a_scene_too_large_for_the_machine_is_refused_with_its_estimate() {
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/still_water.toml");
    let (ok, err) = mps(&["check", scene, "--set", "numerics.particle_spacing=1e-6"]);
    assert!(!ok);
    assert!(err.contains("particles") && err.contains("GiB"), "{err}");
    assert!(!err.contains("backtrace"), "{err}");
}
