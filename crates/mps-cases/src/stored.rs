//! A finished run's typed output, stored beside its CSV files as
//! [`FILE`] so that a suite can be resumed without running it again
//! (`mps-verify --resume`, `docs/method.md` §7).
//!
//! The file holds the source fingerprint of the build that wrote it
//! ([`SOURCE_FINGERPRINT`]: a hash of the solver's sources), the scene's
//! hash, and the output in the checkpoint's binary encoding, floats bit
//! for bit, all under an FNV-1a hash of the bytes. [`load`] gives it back
//! only to the same build for the same scene, so a resumed suite reads
//! exactly what running the scene again would give.

use std::fs;
use std::io;
use std::path::Path;

use crate::checkpoint::{persist_fields, Decoder, Encoder};
use crate::run::{fnv1a64, RunOutput};

/// The file's name in the run's output directory.
pub const FILE: &str = "output.bin";

/// The hash of the solver's sources this build was made from (set by the
/// crate's build script).
pub const SOURCE_FINGERPRINT: &str = env!("MPS_SOURCE_FINGERPRINT");

/// First bytes of the file.
const MAGIC: &[u8; 8] = b"MPSRUN1\n";

/// What a run left: its output (a run refused before its first step has
/// none and is not stored), why it stopped if it did, and its wall time.
#[derive(Debug, Clone, PartialEq)]
pub struct StoredRun {
    /// [`SOURCE_FINGERPRINT`] of the build that ran it.
    pub fingerprint: String,
    /// The scene's hash ([`crate::run::scene_hash`]).
    pub scene_hash: String,
    /// The summary and series, complete or up to the failed step.
    pub output: RunOutput,
    /// Why the run stopped, if it did.
    pub error: Option<String>,
    /// Wall-clock time of the run, s.
    pub wall_s: f64,
}

persist_fields!(StoredRun {
    fingerprint,
    scene_hash,
    output,
    error,
    wall_s
});

/// Writes `run` to `dir`/[`FILE`], through a temporary file renamed into
/// place, so a reader never sees half a file.
pub fn store(dir: &Path, run: &StoredRun) -> io::Result<()> {
    let mut e = Encoder::new();
    e.put(run);
    let payload = e.into_bytes();
    let mut bytes = Vec::with_capacity(payload.len() + 16);
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&fnv1a64(&payload).to_le_bytes());
    bytes.extend_from_slice(&payload);
    let tmp = dir.join(format!("{FILE}.tmp"));
    fs::write(&tmp, &bytes)?;
    fs::rename(&tmp, dir.join(FILE))
}

/// The run stored in `dir` if this build stored it for the scene with
/// `scene_hash`; None if there is none, it is another build's or another
/// scene's, or it does not decode (a file cut short or changed).
pub fn load(dir: &Path, scene_hash: &str) -> Option<StoredRun> {
    let bytes = fs::read(dir.join(FILE)).ok()?;
    let rest = bytes.strip_prefix(MAGIC.as_slice())?;
    let (hash, payload) = rest.split_at_checked(8)?;
    if u64::from_le_bytes(hash.try_into().ok()?) != fnv1a64(payload) {
        return None;
    }
    let mut d = Decoder::new(payload);
    let run: StoredRun = d.get().ok()?;
    d.finish().ok()?;
    (run.fingerprint == SOURCE_FINGERPRINT && run.scene_hash == scene_hash).then_some(run)
}
