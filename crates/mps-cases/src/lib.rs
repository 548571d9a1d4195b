//! # mps-cases
//!
//! Scenes described by TOML files ([`scene`]) with the solitary-wave
//! initial condition ([`solitary`]), probes that reduce the particle state
//! to observables ([`probe`]), a driver that runs a scene, writes CSV
//! series, VTK snapshots and `summary.json` and returns the series in memory
//! ([`run`]), and the writers they use ([`output`]). The `mps` command
//! (`src/bin/mps.rs`) runs or checks any scene file.
#![deny(missing_docs)]

pub mod checkpoint;
pub mod output;
pub mod probe;
pub mod run;
pub mod scene;
pub mod solitary;
pub mod stored;
pub mod study;

pub use scene::{Scene, SceneError, Warning};
