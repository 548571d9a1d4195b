//! # mps-core
//!
//! The 2D Moving Particle Semi-implicit (MPS) method of `SPEC.md` §1–3:
//! kernels, neighbour search, number density, gradient and Laplacian
//! operators, and the projection step (explicit viscosity + gravity,
//! implicit pressure Poisson equation, correction).
//!
//! Conventions (symbols, units, signs) are fixed in `docs/conventions.md`.
#![deny(missing_docs)]

mod amg;
pub mod config;
pub mod geometry;
pub mod kernel;
pub mod neighbours;
pub mod operators;
pub mod particles;
pub mod ppe;
pub mod projection;

/// A 2D vector, x horizontal, y up (m, m/s, ...).
pub type Vec2 = nalgebra::Vector2<f64>;

pub use config::{
    Bounds, Collision, ConfigError, IntoValidConfig, Method, PpeOptions, SolverConfig, TankWalls,
    TimeStep, ValidConfig, Viscosity,
};
pub use kernel::{Kernel, LatticeConstants, Radii};
pub use neighbours::NeighbourList;
pub use operators::{GradientForm, Operators};
pub use particles::{Kind, Particles};
pub use ppe::{LinearSolver, PpeError, PpeInfo, PpeSystem, Projection, SourceTerm};
pub use projection::{Simulation, StageTimes, StepError, StepRecord};
