//! The state of a [`Simulation`] that later steps depend on, for a
//! checkpoint (`docs/method.md` §8.4): restored into a simulation with the
//! same options, it steps on bit for bit as the original would have.
//!
//! Besides the particles, time and step count, three things carry over
//! from one step to the next:
//!
//! - the neighbour list, valid within its skin of the positions it was
//!   built at: a list rebuilt from those positions is the same list, and it
//!   goes stale at the same step;
//! - the number density at the start of the step (the mixed source term),
//!   and the density term's reference from the start of the run;
//! - the multigrid's spectral-radius estimates, reused between refreshes,
//!   and a hierarchy kept across solves with the PPE unknowns of the last
//!   solve, which the next one's are matched to ([`MultigridCache`]).
//!
//! Everything else (the PPE matrix, its unknowns, the solvers' buffers) is
//! rebuilt from these by every step; the warm start of the pressure solve
//! is the particles' pressure.

use super::Simulation;
use crate::config::{ConfigError, IntoValidConfig};
use crate::linsolve::MultigridCache;
use crate::particles::Particles;
use crate::Vec2;

/// Everything of a [`Simulation`] but its options that later steps read:
/// the particles, time and step count, the positions of the last
/// neighbour-list build (a list rebuilt from them is the same list), the
/// number density at the start of the step, and what the multigrid
/// carries between solves. Every step rebuilds the rest (PPE matrix,
/// unknowns, solver buffers); the pressure solve's warm start is the
/// particles' pressure.
#[derive(Debug, Clone, PartialEq)]
pub struct SimulationState {
    /// The particles, every field.
    pub particles: Particles,
    /// Simulated time, s.
    pub time: f64,
    /// Steps done.
    pub steps: usize,
    /// Positions of the last neighbour-list build, m.
    pub neighbours_built_at: Vec<Vec2>,
    /// Number density at the start of the last step (empty unless the
    /// source term is mixed).
    pub start_number_density: Vec<f64>,
    /// The density term's reference of each particle, from the start of the
    /// run (empty unless the projection asks for it, method §4.4).
    pub reference_number_density: Vec<f64>,
    /// That reference at the start of the run (empty unless it relaxes,
    /// method §4.4).
    pub start_reference_number_density: Vec<f64>,
    /// What the multigrid preconditioner carries between solves.
    pub multigrid: MultigridCache,
    /// The PPE unknown of each particle at the last solve (`u32::MAX`:
    /// none), while a kept multigrid hierarchy follows its unknowns by
    /// particle (docs/method.md §5); empty otherwise.
    pub last_unknown_of: Vec<u32>,
    /// Kinetic energy the initial projection removed, J/m, once it has run.
    pub initial_projection_removed: Option<f64>,
}

impl Simulation {
    /// The state to continue from ([`Simulation::from_state`]).
    pub fn state(&self) -> SimulationState {
        SimulationState {
            particles: self.particles.clone(),
            time: self.time,
            steps: self.step,
            neighbours_built_at: self.neighbours.built_at().to_vec(),
            start_number_density: self.start_number_density.clone(),
            reference_number_density: self.reference_number_density.clone(),
            start_reference_number_density: self.start_reference_number_density.clone(),
            multigrid: self.ppe.get().assembly().system.multigrid_cache(),
            last_unknown_of: self.ppe.get().assembly().last_unknown_of().to_vec(),
            initial_projection_removed: self.initial_projection_removed,
        }
    }

    /// The simulation that `state` was taken from, with `config` (the
    /// options it ran with).
    pub fn from_state(
        state: SimulationState,
        config: impl IntoValidConfig,
    ) -> Result<Self, ConfigError> {
        let mut sim = Self::new(Particles::new(), config)?;
        sim.neighbours.build(&state.neighbours_built_at);
        sim.particles = state.particles;
        sim.time = state.time;
        sim.step = state.steps;
        sim.start_number_density = state.start_number_density;
        sim.reference_number_density = state.reference_number_density;
        sim.start_reference_number_density = state.start_reference_number_density;
        let n = sim.reference_number_density.len();
        if sim.reference_relaxation() > 0.0 && sim.start_reference_number_density.len() != n {
            return Err(ConfigError::new(
                "ppe.projection.reference_relaxation",
                format!(
                    "the state holds {} start references for {n} particles: it was taken from \
                     a run whose reference does not relax; continue it with the rate it ran with",
                    sim.start_reference_number_density.len()
                ),
            ));
        }
        sim.initial_projection_removed = state.initial_projection_removed;
        let assembly = sim.ppe.get_mut().assembly_mut();
        assembly.system.restore_multigrid_cache(&state.multigrid);
        assembly.restore_last_unknown_of(&state.last_unknown_of);
        Ok(sim)
    }
}
