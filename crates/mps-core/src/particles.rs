//! Particle state as a struct of arrays (`docs/method.md` §2.1).

use crate::Vec2;
use serde::{Deserialize, Serialize};

/// What a particle is: fluid, wall or dummy (method §2.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[repr(u8)]
pub enum Kind {
    /// Moves with the flow; takes part in every operator and in the PPE.
    Fluid = 0,
    /// On the boundary, fixed; its pressure is solved in the PPE.
    Wall = 1,
    /// Outer wall layers, fixed; they only fill the number density.
    Dummy = 2,
}

impl Kind {
    /// The numeric code written to output files (0 fluid, 1 wall, 2 dummy).
    pub fn code(self) -> u8 {
        self as u8
    }

    /// Whether this kind's pressure is an unknown of the PPE (fluid and wall).
    pub fn has_pressure(self) -> bool {
        !matches!(self, Kind::Dummy)
    }
}

/// The particle set: one slot per particle in every array.
///
/// Walls and dummies never move; their velocity stays zero.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Particles {
    /// Position r, m.
    pub pos: Vec<Vec2>,
    /// Velocity u, m/s.
    pub vel: Vec<Vec2>,
    /// Pressure p, Pa (gauge: 0 at the free surface).
    pub pressure: Vec<f64>,
    /// Particle number density n (dimensionless), as of the last step.
    pub number_density: Vec<f64>,
    /// Free-surface flag of the last step (n* < β n0).
    pub surface: Vec<bool>,
    /// Kind of each particle.
    pub kind: Vec<Kind>,
}

impl Particles {
    /// An empty set.
    pub fn new() -> Self {
        Self::default()
    }

    /// Appends one particle at rest with zero pressure.
    pub fn push(&mut self, pos: Vec2, vel: Vec2, kind: Kind) {
        self.pos.push(pos);
        self.vel.push(vel);
        self.pressure.push(0.0);
        self.number_density.push(0.0);
        self.surface.push(false);
        self.kind.push(kind);
    }

    /// Number of particles of every kind.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// Whether there are no particles.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Number of particles of one kind.
    pub fn count(&self, kind: Kind) -> usize {
        self.kind.iter().filter(|&&k| k == kind).count()
    }

    /// Indices of the fluid particles, in order.
    pub fn fluid_indices(&self) -> impl Iterator<Item = usize> + '_ {
        self.kind
            .iter()
            .enumerate()
            .filter(|(_, &k)| k == Kind::Fluid)
            .map(|(i, _)| i)
    }

    /// The first array whose length differs from that of the positions,
    /// and its length (None when every array has one entry per particle).
    pub fn mismatched_array(&self) -> Option<(&'static str, usize)> {
        let n = self.pos.len();
        [
            ("velocity", self.vel.len()),
            ("pressure", self.pressure.len()),
            ("number_density", self.number_density.len()),
            ("surface", self.surface.len()),
            ("kind", self.kind.len()),
        ]
        .into_iter()
        .find(|&(_, len)| len != n)
    }

    /// Number of fluid particles flagged as free surface.
    pub fn surface_count(&self) -> usize {
        self.kind
            .iter()
            .zip(&self.surface)
            .filter(|(&k, &s)| k == Kind::Fluid && s)
            .count()
    }

    /// The bits of every position, velocity, pressure and number density, in
    /// that order: two states with equal bits are the same state. Used to
    /// show that results do not depend on the thread count or on a resume.
    pub fn state_bits(&self) -> Vec<u64> {
        self.pos
            .iter()
            .chain(&self.vel)
            .flat_map(|v| [v.x, v.y])
            .chain(self.pressure.iter().copied())
            .chain(self.number_density.iter().copied())
            .map(f64::to_bits)
            .collect()
    }
}
