//! # mps-core
//!
//! The 2D Moving Particle Semi-implicit (MPS) method of `SPEC.md` §1–3:
//! kernels, neighbour search, number density, gradient and Laplacian
//! operators, and the projection step (explicit viscosity + gravity,
//! implicit pressure Poisson equation, correction).
//!
//! Conventions (symbols, units, signs) are fixed in `docs/conventions.md`.
#![deny(missing_docs)]

pub mod particles;

/// A 2D vector, x horizontal, y up (m, m/s, ...).
pub type Vec2 = nalgebra::Vector2<f64>;

pub use particles::{Kind, Particles};
