//! Checkpoints of a run, from which `mps run --resume DIR` continues bit
//! for bit (`docs/method.md` §8.4).
//!
//! A checkpoint is one file, [`FILE`] in the output directory, replaced
//! atomically (temporary file, sync, rename) at the first step ending at or
//! after each multiple of `output.checkpoint_interval`. It holds the scene
//! (its TOML text and hash), the solver's state ([`SimulationState`]), where
//! the run loop stands ([`RunLoop`]), the files and snapshots written, and
//! every probe's state including the rows it has recorded, so a resumed run
//! rewrites each CSV series up to the checkpoint from the stored rows and
//! appends the same rows after it as the uninterrupted run.
//!
//! Layout: the magic bytes `MPSCKPT\0`, the format version, the payload's
//! length and its FNV-1a 64-bit hash (all little-endian `u64`), then the
//! payload in the encoding of [`Persist`]. A file cut short or damaged is
//! refused with [`CheckpointError::Corrupt`].

mod codec;

use std::fs;
use std::path::{Path, PathBuf};

use mps_core::linsolve::{CsrMatrix, KeptHierarchy, MultigridCache};
use mps_core::{Particles, SimulationState, StepRecord};

pub(crate) use codec::{persist_fields, persist_variants};
pub use codec::{DecodeError, Decoder, Encoder, Persist};

use crate::output::{write_atomically, OutputError};
use crate::run::fnv1a64;

/// The checkpoint's file name in the output directory.
pub const FILE: &str = "checkpoint.bin";
const MAGIC: &[u8; 8] = b"MPSCKPT\0";
/// Version of the layout; a checkpoint of another version is refused.
const FORMAT: u64 = 3;
/// Magic, format, payload length, payload hash.
const HEADER: usize = 8 + 3 * 8;

/// Where the run loop stands after the step of a checkpoint.
#[derive(Debug, Clone, PartialEq)]
pub struct RunLoop {
    /// Time of the next CSV row, s.
    pub next_sample: f64,
    /// Time of the next snapshot, s.
    pub next_snapshot: f64,
    /// Time of the next checkpoint, s.
    pub next_checkpoint: f64,
    /// Whether the last step got its row.
    pub last_sampled: bool,
    /// The record of the last step (its timing left empty).
    pub last_record: Option<StepRecord>,
}

/// Everything a resumed run needs (see the [module docs](self)).
#[derive(Debug, Clone, PartialEq)]
pub struct Checkpoint {
    /// Version of the solver that wrote it (the mps-cases crate).
    pub solver_version: String,
    /// The scene's hash ([`crate::run::scene_hash`]).
    pub scene_hash: String,
    /// The scene as TOML text.
    pub scene: String,
    /// Wall-clock time of the run up to the checkpoint, s.
    pub wall_time_s: f64,
    /// The solver's state.
    pub simulation: SimulationState,
    /// The run loop's state.
    pub run: RunLoop,
    /// Files written so far (relative to the output directory).
    pub files: Vec<String>,
    /// (time, file) of every snapshot written so far.
    pub snapshots: Vec<(f64, String)>,
    /// The state of the global probe.
    pub global: Vec<u8>,
    /// (name, state) of every probe, in the scene's order.
    pub probes: Vec<(String, Vec<u8>)>,
}

/// Why a run cannot be resumed from its directory.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// The directory has no checkpoint.
    #[error("{dir}: no checkpoint ({FILE}) to resume from: the run was started without `output.checkpoint_interval`, or stopped before its first checkpoint; run it again from the start with `mps run SCENE --out {dir} --set output.checkpoint_interval=SECONDS`", dir = dir.display())]
    Missing {
        /// The output directory.
        dir: PathBuf,
    },
    /// Reading the checkpoint failed.
    #[error("{path}: {source}", path = path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The file is not a complete checkpoint.
    #[error("{path}: not a valid checkpoint ({what}); it was cut short or damaged: delete it and run the scene again from the start", path = path.display())]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        what: String,
    },
    /// Written by another version of the solver.
    #[error("{path}: written by mps-cases {found}, this is {expected}; a run resumes bit for bit only with the solver that started it: run the scene again from the start", path = path.display())]
    Version {
        /// The file.
        path: PathBuf,
        /// Its solver version.
        found: String,
        /// This solver's version.
        expected: String,
    },
    /// The checkpoint is of another scene than the one it is checked against.
    #[error("{0}")]
    OtherScene(Box<SceneMismatch>),
    /// Rewriting the outputs up to the checkpoint failed.
    #[error(transparent)]
    Output(#[from] OutputError),
}

/// A checkpoint of one scene checked against another.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{path} is a checkpoint of scene `{found}` ({found_hash}), but {against} is scene `{expected}` ({expected_hash}); they differ in {differences}. Resume in the directory of that run, or run this scene from the start", path = path.display())]
pub struct SceneMismatch {
    /// The checkpoint.
    pub path: PathBuf,
    /// Its scene's name.
    pub found: String,
    /// Its scene's hash.
    pub found_hash: String,
    /// What it was checked against (a scene file, a summary).
    pub against: String,
    /// That scene's name.
    pub expected: String,
    /// That scene's hash.
    pub expected_hash: String,
    /// The keys that differ, dotted.
    pub differences: String,
}

/// Why a probe's state could not be restored.
#[derive(Debug, thiserror::Error)]
pub enum RestoreError {
    /// The stored state does not decode.
    #[error(transparent)]
    Decode(#[from] DecodeError),
    /// Rewriting its series failed.
    #[error(transparent)]
    Output(#[from] OutputError),
}

impl Checkpoint {
    /// The checkpoint file of the output directory `dir`.
    pub fn path(dir: &Path) -> PathBuf {
        dir.join(FILE)
    }

    /// Writes the checkpoint to `dir` atomically, replacing the last one
    /// only once the new one is complete on disk.
    pub fn write(&self, dir: &Path) -> Result<(), OutputError> {
        let mut e = Encoder::new();
        e.put(self);
        let payload = e.into_bytes();
        let path = Self::path(dir);
        write_atomically(&path, |w| {
            use std::io::Write;
            w.write_all(MAGIC)?;
            for v in [FORMAT, payload.len() as u64, fnv1a64(&payload)] {
                w.write_all(&v.to_le_bytes())?;
            }
            w.write_all(&payload)
        })?;
        // The rename itself on disk (best effort: not every file system
        // syncs a directory).
        if let Ok(d) = fs::File::open(dir) {
            let _ = d.sync_all();
        }
        Ok(())
    }

    /// Reads the checkpoint of the output directory `dir`, checking its
    /// integrity and its solver version.
    pub fn read(dir: &Path) -> Result<Self, CheckpointError> {
        let path = Self::path(dir);
        let bytes = match fs::read(&path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Err(CheckpointError::Missing {
                    dir: dir.to_path_buf(),
                })
            }
            Err(source) => return Err(CheckpointError::Io { path, source }),
        };
        let corrupt = |what: String| CheckpointError::Corrupt {
            path: path.clone(),
            what,
        };
        if bytes.len() < HEADER {
            return Err(corrupt(format!(
                "{} bytes, shorter than the {HEADER}-byte header",
                bytes.len()
            )));
        }
        if &bytes[..8] != MAGIC {
            return Err(corrupt(
                "it does not start with the checkpoint magic bytes".into(),
            ));
        }
        let word = |k: usize| u64::from_le_bytes(bytes[8 + 8 * k..16 + 8 * k].try_into().unwrap());
        let (format, len, hash) = (word(0), word(1), word(2));
        if format != FORMAT {
            return Err(corrupt(format!(
                "format version {format}, this solver reads version {FORMAT}"
            )));
        }
        let payload = &bytes[HEADER..];
        if payload.len() as u64 != len {
            return Err(corrupt(format!(
                "the payload has {} bytes, its header says {len}",
                payload.len()
            )));
        }
        if fnv1a64(payload) != hash {
            return Err(corrupt("the payload does not match its hash".into()));
        }
        let mut d = Decoder::new(payload);
        let checkpoint: Checkpoint = d
            .get()
            .and_then(|c| d.finish().map(|()| c))
            .map_err(|e| corrupt(e.to_string()))?;
        let expected = env!("CARGO_PKG_VERSION");
        if checkpoint.solver_version != expected {
            return Err(CheckpointError::Version {
                path,
                found: checkpoint.solver_version,
                expected: expected.to_owned(),
            });
        }
        if let Some(what) = inconsistency(&checkpoint.simulation) {
            return Err(corrupt(what));
        }
        Ok(checkpoint)
    }
}

/// What is inconsistent in a decoded state, if anything: every particle
/// array, and the neighbour list's positions, have one entry per particle,
/// the PPE unknowns of the last solve one per particle or none, and a kept
/// multigrid hierarchy is whole ([`KeptHierarchy::inconsistency`]).
fn inconsistency(s: &SimulationState) -> Option<String> {
    let n = s.particles.len();
    let unknowns = s.last_unknown_of.len();
    let mismatch = s
        .particles
        .mismatched_array()
        .or(Some((
            "neighbour-list position",
            s.neighbours_built_at.len(),
        )))
        .filter(|&(_, len)| len != n)
        .or(Some(("last PPE unknown", unknowns)).filter(|_| unknowns != 0 && unknowns != n));
    if let Some((what, len)) = mismatch {
        return Some(format!("{len} particle {what} values for {n} positions"));
    }
    s.multigrid
        .kept
        .as_ref()
        .and_then(KeptHierarchy::inconsistency)
}

persist_fields!(Checkpoint {
    solver_version,
    scene_hash,
    scene,
    wall_time_s,
    simulation,
    run,
    files,
    snapshots,
    global,
    probes,
});
persist_fields!(RunLoop {
    next_sample,
    next_snapshot,
    next_checkpoint,
    last_sampled,
    last_record,
});
persist_fields!(SimulationState {
    particles,
    time,
    steps,
    neighbours_built_at,
    start_number_density,
    reference_number_density,
    start_reference_number_density,
    multigrid,
    last_unknown_of,
    initial_projection_removed,
});
persist_fields!(MultigridCache {
    spectral_radii,
    setups,
    kept,
});
persist_fields!(KeptHierarchy {
    matrix,
    age,
    same_unknowns,
    of_current,
});
persist_fields!(CsrMatrix {
    row_ptr,
    cols,
    vals
});
persist_fields!(Particles {
    pos,
    vel,
    pressure,
    number_density,
    surface,
    kind,
});

impl Persist for StepRecord {
    /// Every field but the wall-clock timing.
    fn save(&self, e: &mut Encoder) {
        let r = self;
        e.put(&r.step);
        e.put(&r.time);
        e.put(&r.dt);
        e.put(&r.courant);
        e.put(&r.max_speed);
        e.put(&r.ppe_unknowns);
        e.put(&r.ppe_iterations);
        e.put(&r.ppe_residual);
        e.put(&r.ppe_pinned_groups);
        e.put(&r.fluid);
        e.put(&r.surface);
        e.put(&r.wall_contacts);
        e.put(&r.kinetic_energy);
        e.put(&r.potential_energy);
    }
    fn load(d: &mut Decoder<'_>) -> Result<Self, DecodeError> {
        // Fields are read in the order written (struct expressions evaluate
        // in source order).
        Ok(StepRecord {
            step: d.get()?,
            time: d.get()?,
            dt: d.get()?,
            courant: d.get()?,
            max_speed: d.get()?,
            ppe_unknowns: d.get()?,
            ppe_iterations: d.get()?,
            ppe_residual: d.get()?,
            ppe_pinned_groups: d.get()?,
            fluid: d.get()?,
            surface: d.get()?,
            wall_contacts: d.get()?,
            kinetic_energy: d.get()?,
            potential_energy: d.get()?,
            timing: Default::default(),
        })
    }
}

/// The dotted keys at which two scenes (as JSON values) differ, at most
/// `limit` of them named, e.g. `numerics.end_time, probes.0.x`.
pub fn scene_differences(a: &serde_json::Value, b: &serde_json::Value, limit: usize) -> String {
    fn walk(a: &serde_json::Value, b: &serde_json::Value, at: &str, out: &mut Vec<String>) {
        use serde_json::Value;
        let key = |k: &str| {
            if at.is_empty() {
                k.to_owned()
            } else {
                format!("{at}.{k}")
            }
        };
        match (a, b) {
            (Value::Object(x), Value::Object(y)) => {
                let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
                keys.sort();
                keys.dedup();
                for k in keys {
                    let null = Value::Null;
                    walk(
                        x.get(k).unwrap_or(&null),
                        y.get(k).unwrap_or(&null),
                        &key(k),
                        out,
                    );
                }
            }
            (Value::Array(x), Value::Array(y)) if x.len() == y.len() => {
                for (i, (u, v)) in x.iter().zip(y).enumerate() {
                    walk(u, v, &key(&i.to_string()), out);
                }
            }
            _ if a != b => out.push(if at.is_empty() {
                "the whole scene".into()
            } else {
                at.to_owned()
            }),
            _ => {}
        }
    }
    let mut out = Vec::new();
    walk(a, b, "", &mut out);
    let n = out.len();
    match n {
        0 => "no key (only in their hashes)".into(),
        _ if n <= limit => out.join(", "),
        _ => format!("{} and {} more", out[..limit].join(", "), n - limit),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mps_core::{Kind, Vec2};

    fn sample() -> Checkpoint {
        let mut particles = Particles::new();
        particles.push(
            Vec2::new(0.1, -0.0),
            Vec2::new(1.0 / 3.0, 2e-310),
            Kind::Fluid,
        );
        particles.push(Vec2::new(0.2, 0.0), Vec2::zeros(), Kind::Wall);
        particles.pressure[0] = f64::from_bits(0x7ff8_0000_0000_0abc);
        particles.surface[1] = true;
        Checkpoint {
            solver_version: env!("CARGO_PKG_VERSION").into(),
            scene_hash: "fnv1a64:0123456789abcdef".into(),
            scene: "name = \"x\"\n".into(),
            wall_time_s: 1.5,
            simulation: SimulationState {
                neighbours_built_at: particles.pos.clone(),
                particles,
                time: 0.1 + 0.2,
                steps: 17,
                start_number_density: vec![6.5, 7.25],
                reference_number_density: vec![7.0, 7.5],
                start_reference_number_density: vec![7.25, 7.5],
                multigrid: MultigridCache {
                    spectral_radii: vec![(1.9, 1.1), (0.0, 0.0)],
                    setups: 33,
                    kept: Some(KeptHierarchy {
                        matrix: CsrMatrix {
                            row_ptr: vec![0, 2, 3],
                            cols: vec![0, 1, 1],
                            vals: vec![4.0, -1.0, 3.5],
                        },
                        age: 3,
                        same_unknowns: false,
                        of_current: vec![1, u32::MAX, 0],
                    }),
                },
                last_unknown_of: vec![0, u32::MAX],
                initial_projection_removed: Some(15.5),
            },
            run: RunLoop {
                next_sample: 0.31,
                next_snapshot: 0.35,
                next_checkpoint: 0.4,
                last_sampled: false,
                last_record: Some(StepRecord {
                    step: 17,
                    dt: 1e-3,
                    ..StepRecord::default()
                }),
            },
            files: vec!["global.csv".into()],
            snapshots: vec![(0.0, "particles_000000.vtp".into())],
            global: vec![1, 2, 3],
            probes: vec![("front".into(), vec![])],
        }
    }

    /// Bits of every float, so that NaN payloads and −0 compare.
    fn bits(c: &Checkpoint) -> Vec<u64> {
        let p = &c.simulation.particles;
        p.pos
            .iter()
            .chain(&p.vel)
            .flat_map(|v| [v.x, v.y])
            .chain(p.pressure.iter().copied())
            .chain([c.simulation.time, c.run.next_sample])
            .map(f64::to_bits)
            .collect()
    }

    #[test]
    fn a_checkpoint_reads_back_as_written_and_leaves_no_temporary_file() {
        let dir = tempfile::tempdir().unwrap();
        let c = sample();
        c.write(dir.path()).unwrap();
        let back = Checkpoint::read(dir.path()).unwrap();
        assert_eq!(bits(&back), bits(&c));
        // Equal but for the NaN pressure, which compares unequal to itself.
        let mut a = back.clone();
        let mut b = c.clone();
        a.simulation.particles.pressure[0] = 0.0;
        b.simulation.particles.pressure[0] = 0.0;
        assert_eq!(a, b);
        let names: Vec<_> = fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, [FILE]);
    }

    #[test]
    fn a_state_with_arrays_of_different_lengths_is_corrupt() {
        let dir = tempfile::tempdir().unwrap();
        let mut c = sample();
        c.simulation.neighbours_built_at.pop();
        c.write(dir.path()).unwrap();
        let err = Checkpoint::read(dir.path()).unwrap_err().to_string();
        assert!(
            err.contains("1 particle neighbour-list position values for 2"),
            "{err}"
        );
        c.simulation.particles.kind.pop();
        c.write(dir.path()).unwrap();
        let err = Checkpoint::read(dir.path()).unwrap_err().to_string();
        assert!(err.contains("particle kind values"), "{err}");
    }

    #[test]
    fn a_state_with_a_broken_kept_hierarchy_or_unknown_map_is_corrupt() {
        let dir = tempfile::tempdir().unwrap();
        let refused = |c: &Checkpoint| {
            c.write(dir.path()).unwrap();
            Checkpoint::read(dir.path()).unwrap_err().to_string()
        };
        let mut c = sample();
        c.simulation.last_unknown_of.push(1);
        let err = refused(&c);
        assert!(
            err.contains("3 particle last PPE unknown values for 2"),
            "{err}"
        );

        fn kept(c: &mut Checkpoint) -> &mut KeptHierarchy {
            c.simulation.multigrid.kept.as_mut().unwrap()
        }
        let mut c = sample();
        kept(&mut c).matrix.cols[2] = 2;
        assert!(refused(&c).contains("row 1: columns not ascending or not below 2"));
        let mut c = sample();
        kept(&mut c).matrix.row_ptr[1] = 4;
        assert!(refused(&c).contains("row 1 ends before it starts"));
        let mut c = sample();
        kept(&mut c).of_current[1] = 2;
        assert!(refused(&c).contains("kept multigrid unknown 2 of a build with 2"));
    }

    #[test]
    fn scene_differences_name_dotted_keys() {
        let a = serde_json::json!({"numerics": {"end_time": 1.0, "dt": 2}, "probes": [{"x": 1}]});
        let b = serde_json::json!({"numerics": {"end_time": 2.0, "dt": 2}, "probes": [{"x": 2}]});
        assert_eq!(
            scene_differences(&a, &b, 6),
            "numerics.end_time, probes.0.x"
        );
        assert_eq!(scene_differences(&a, &b, 1), "numerics.end_time and 1 more");
    }
}
