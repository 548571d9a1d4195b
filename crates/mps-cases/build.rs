//! Sets `MPS_SOURCE_FINGERPRINT`: an FNV-1a hash of the solver's sources
//! (mps-core's and this crate's `src/` and manifests, and the workspace's
//! `Cargo.lock`), so that a stored run (`src/stored.rs`) is reused only by
//! the build that made it.

use std::fs;
use std::path::{Path, PathBuf};

fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            files(&path, out);
        } else {
            out.push(path);
        }
    }
}

fn main() {
    let here = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets it"));
    // Names relative to the workspace root, so the hash does not depend on
    // where the checkout is.
    let root = here
        .parent()
        .and_then(Path::parent)
        .expect("the crate sits in <workspace>/crates/")
        .to_path_buf();
    let (cases, core) = (root.join("crates/mps-cases"), root.join("crates/mps-core"));
    let inputs = [
        cases.join("src"),
        cases.join("Cargo.toml"),
        core.join("src"),
        core.join("Cargo.toml"),
        root.join("Cargo.lock"),
    ];
    let mut all = Vec::new();
    for input in &inputs {
        println!("cargo:rerun-if-changed={}", input.display());
        if input.is_dir() {
            files(input, &mut all);
        } else if input.exists() {
            all.push(input.clone());
        }
    }
    all.sort();
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut feed = |bytes: &[u8]| {
        for &b in bytes {
            h ^= b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    for path in &all {
        let name = path.strip_prefix(&root).unwrap_or(path);
        feed(name.to_string_lossy().as_bytes());
        feed(&fs::read(path).unwrap_or_default());
    }
    println!("cargo:rustc-env=MPS_SOURCE_FINGERPRINT=fnv1a64:{h:016x}");
}
