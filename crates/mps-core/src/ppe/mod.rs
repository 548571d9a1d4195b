//! The pressure Poisson equation (`docs/method.md` §3.3 and §4): the two
//! projections behind one interface, [`PressureProjection`].
//!
//! - [`ApproximateProjection`] (§3.3): the MPS Laplacian of the pressure
//!   equals the source, p = 0 on the particles flagged as free surface.
//! - [`ExactProjection`] (§4): GᵀG p = b with G = −Dᵀ the adjoint of the
//!   moment-corrected divergence, so that the correction is the orthogonal
//!   projection of u*.
//!
//! Each assembles a [`LinearSystem`] over its unknowns ([`Assembly`]), which
//! the solvers of [`crate::linsolve`] solve, and says how the pressure moves
//! the particles ([`PressureProjection::velocity_correction`]). Which one a
//! simulation uses is chosen once, in [`PpeSystem::new`].

mod approximate;
mod block_rows;
mod exact;

pub use approximate::ApproximateProjection;
pub use exact::ExactProjection;

use crate::config::SolverConfig;
use crate::linsolve::{copy_into, room, LinearSystem, Pinning, SolveError};
use crate::neighbours::NeighbourList;
use crate::operators::{Operators, DIM};
use crate::particles::{Kind, Particles};
use crate::Vec2;

pub use crate::config::ppe::{LinearSolver, Preconditioner, Projection, SourceTerm};

/// What a solve did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PpeInfo {
    /// Number of unknowns (fluid and wall particles off the surface).
    pub unknowns: usize,
    /// Iterations (0 for Cholesky or a zero right-hand side).
    pub iterations: usize,
    /// Final relative residual ‖b − A p‖ / ‖b‖.
    pub residual: f64,
    /// Groups of unknowns without a surface particle, pinned to p = 0.
    pub pinned_groups: usize,
}

/// A failed pressure solve.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PpeError {
    /// CG reached its iteration cap.
    #[error("PPE did not converge: relative residual {residual:.3e} after {iterations} iterations (tolerance {tolerance:.1e}); raise numerics.ppe max_iterations, loosen the tolerance, or reduce the time step")]
    NotConverged {
        /// Iterations done.
        iterations: usize,
        /// Relative residual reached.
        residual: f64,
        /// Tolerance asked for.
        tolerance: f64,
    },
    /// The factorisation or the iteration broke down (matrix not SPD or non-finite values).
    #[error("PPE solver broke down: {0}")]
    Breakdown(String),
}

impl From<SolveError> for PpeError {
    fn from(e: SolveError) -> Self {
        match e {
            SolveError::NotConverged {
                iterations,
                residual,
                tolerance,
            } => PpeError::NotConverged {
                iterations,
                residual,
                tolerance,
            },
            SolveError::Breakdown(what) => PpeError::Breakdown(what),
        }
    }
}

/// The particle state one assembly reads. The options (source, relaxation,
/// compressibility, stabilisation) belong to the projection, given when it
/// is made.
#[derive(Debug, Clone, Copy)]
pub struct PpeInput<'a> {
    /// Positions r*, m.
    pub pos: &'a [Vec2],
    /// Velocities u*, m/s (used by the divergence sources).
    pub vel: &'a [Vec2],
    /// Kinds.
    pub kind: &'a [Kind],
    /// Free-surface flags (p = 0 in the approximate projection; dry wall
    /// particles in the exact one).
    pub surface: &'a [bool],
    /// Number density n* at r*.
    pub number_density: &'a [f64],
    /// Number density n^k at the start of the step (used by [`SourceTerm::Mixed`]).
    pub start_number_density: &'a [f64],
    /// Neighbour lists valid at r*.
    pub neighbours: &'a NeighbourList,
    /// The operator weights.
    pub ops: &'a Operators,
    /// Density ρ, kg/m³.
    pub density: f64,
    /// Gravity g, m/s², acting in −y (hydrostatic extrapolation to the
    /// dummies in [`ExactProjection`]).
    pub gravity: f64,
    /// Time step Δt, s.
    pub dt: f64,
    /// Per particle, the number density above which the exact projection's
    /// density term counts a compression (§4.4); empty: n0 for every one.
    pub reference_number_density: &'a [f64],
}

/// Parallelism of a Cholesky solve: sequential, so that results do not
/// depend on the thread count.
const CHOLESKY_PARALLELISM: faer::Par = faer::Par::Seq;

/// An assembled system over its unknowns: which particle each unknown is,
/// the linear system, and the unknowns pinned to p = 0.
#[derive(Debug, Clone, Default)]
pub struct Assembly {
    /// A, b and the solution over the unknowns, with the solvers' buffers.
    pub system: LinearSystem,
    /// Particle index of each unknown.
    pub particle_of: Vec<u32>,
    /// Unknown index of each particle, or `u32::MAX`.
    pub unknown_of: Vec<u32>,
    /// Groups without a fixed pressure and the unknown pinned in each.
    pub pinning: Pinning,
    /// [`Assembly::unknown_of`] of the last solve, kept when the multigrid
    /// hierarchy is reused across solves.
    last_unknown_of: Vec<u32>,
}

impl Assembly {
    /// [`Assembly::unknown_of`] of the last solve, which the next one's
    /// unknowns are matched to while the multigrid hierarchy is reused
    /// across solves (empty otherwise): part of a checkpoint.
    pub fn last_unknown_of(&self) -> &[u32] {
        &self.last_unknown_of
    }

    /// Restores [`Assembly::last_unknown_of`] from a checkpoint.
    pub fn restore_last_unknown_of(&mut self, last: &[u32]) {
        copy_into(&mut self.last_unknown_of, last);
    }

    /// Number of unknowns of the last assembly.
    pub fn unknowns(&self) -> usize {
        self.particle_of.len()
    }

    /// Numbers the particles for which `is_unknown` holds, in particle order.
    fn number_unknowns(&mut self, n: usize, is_unknown: impl Fn(usize) -> bool) {
        self.unknown_of.clear();
        self.unknown_of.resize(n, u32::MAX);
        self.particle_of.clear();
        for i in 0..n {
            if is_unknown(i) {
                self.unknown_of[i] = self.particle_of.len() as u32;
                self.particle_of.push(i as u32);
            }
        }
    }

    /// Solves A p = b. `pressure` holds the initial guess for each particle
    /// on entry (warm start) and the solution on exit; every particle that
    /// is not an unknown gets 0.
    pub fn solve(
        &mut self,
        solver: &LinearSolver,
        pressure: &mut [f64],
    ) -> Result<PpeInfo, PpeError> {
        let m = self.unknowns();
        let sys = &mut self.system;
        let particle = |u: usize| self.particle_of[u];
        if let Some(u) = sys.rhs.iter().position(|b| !b.is_finite()) {
            return Err(PpeError::Breakdown(format!(
                "the source term of particle {} is not finite (coincident particles or a blow-up)",
                particle(u)
            )));
        }
        if let Some(u) = sys.diag.iter().position(|d| !(d.is_finite() && *d > 0.0)) {
            return Err(PpeError::Breakdown(format!(
                "the row of particle {} has diagonal {:e}",
                particle(u),
                sys.diag[u]
            )));
        }
        sys.x.clear();
        sys.x
            .extend(self.particle_of.iter().map(|&i| pressure[i as usize]));
        if let Some(u) = sys.x.iter().position(|x| !x.is_finite()) {
            return Err(PpeError::Breakdown(format!(
                "the initial pressure of particle {} is not finite",
                particle(u)
            )));
        }
        for &u in &self.pinning.pinned {
            sys.x[u as usize] = 0.0;
        }
        let mut info = PpeInfo {
            unknowns: m,
            pinned_groups: self.pinning.pinned.len(),
            ..PpeInfo::default()
        };
        // A reused hierarchy follows the unknowns by particle (method §5).
        sys.previous_unknown.clear();
        if let LinearSolver::ConjugateGradient {
            multigrid_reuse: 2..,
            ..
        } = solver
        {
            let last = &self.last_unknown_of;
            room(&mut sys.previous_unknown, m);
            sys.previous_unknown.extend(
                self.particle_of
                    .iter()
                    .map(|&i| last.get(i as usize).copied().unwrap_or(u32::MAX)),
            );
            copy_into(&mut self.last_unknown_of, &self.unknown_of);
        }
        if m > 0 {
            let stats = sys.solve(solver, CHOLESKY_PARALLELISM)?;
            info.iterations = stats.iterations;
            info.residual = stats.residual;
        }
        pressure.iter_mut().for_each(|p| *p = 0.0);
        for (u, &i) in self.particle_of.iter().enumerate() {
            pressure[i as usize] = sys.x[u];
        }
        Ok(info)
    }
}

/// One way of solving for the pressure and correcting the velocity: the
/// interface the time step sees (`docs/method.md` §3.3–3.4 and §4).
pub trait PressureProjection {
    /// Assembles A and b from the particles.
    fn assemble(&mut self, inp: &PpeInput<'_>);

    /// The last assembly.
    fn assembly(&self) -> &Assembly;

    /// The last assembly, to solve it.
    fn assembly_mut(&mut self) -> &mut Assembly;

    /// Gives the particles that are not unknowns but carry pressure their
    /// value after a solve (the dummies of the exact projection).
    fn extend_to_dummies(&self, pressure: &mut [f64]);

    /// `out_i` = `scale` (∇p)_i at every fluid particle, with the gradient
    /// this projection corrects with, and zero for the other particles.
    fn velocity_correction(
        &self,
        particles: &Particles,
        neighbours: &NeighbourList,
        ops: &Operators,
        scale: f64,
        out: &mut [Vec2],
    );

    /// Solves the last assembly and extends the pressure to the dummies.
    /// `pressure` holds the initial guess on entry and the solution on exit.
    fn solve(&mut self, solver: &LinearSolver, pressure: &mut [f64]) -> Result<PpeInfo, PpeError> {
        let info = self.assembly_mut().solve(solver, pressure)?;
        self.extend_to_dummies(pressure);
        Ok(info)
    }
}

/// The projection of a simulation, chosen once from the options.
// One per simulation, made once and never moved on the step's path: the
// size of the exact projection's buffers' headers does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum PpeSystem {
    /// [`Projection::Approximate`].
    Approximate(ApproximateProjection),
    /// [`Projection::Exact`].
    Exact(ExactProjection),
}

impl PpeSystem {
    /// The projection `cfg.ppe.projection` with the options of `cfg`
    /// (validated: the exact projection comes with the mixed source).
    pub fn new(cfg: &SolverConfig) -> Self {
        let ppe = &cfg.ppe;
        match (ppe.projection, ppe.source) {
            (Projection::Approximate, source) => {
                PpeSystem::Approximate(ApproximateProjection::new(
                    source,
                    ppe.relaxation,
                    ppe.compressibility,
                    cfg.gradient,
                    cfg.gradient_correction,
                ))
            }
            (
                Projection::Exact {
                    stabilisation,
                    density_excess,
                    stabilisation_operator,
                    ..
                },
                SourceTerm::Mixed { gamma },
            ) => PpeSystem::Exact(
                ExactProjection::new(stabilisation, gamma, ppe.relaxation)
                    .with_density_excess(density_excess)
                    .with_stabilisation_operator(stabilisation_operator),
            ),
            (Projection::Exact { .. }, SourceTerm::NumberDensity) => {
                unreachable!(
                    "SolverConfig::validate refuses the exact projection without the mixed source"
                )
            }
        }
    }

    /// The projection itself.
    pub fn get(&self) -> &dyn PressureProjection {
        match self {
            PpeSystem::Approximate(p) => p,
            PpeSystem::Exact(p) => p,
        }
    }

    /// The projection itself, to assemble and solve.
    pub fn get_mut(&mut self) -> &mut dyn PressureProjection {
        match self {
            PpeSystem::Approximate(p) => p,
            PpeSystem::Exact(p) => p,
        }
    }
}

/// <∇·u>_i = (d / n0) Σ_{j≠i} (u_j − u_i)·r_ij w_ij / |r_ij|² (number-density radius).
pub fn divergence(i: usize, vel: &[Vec2], pos: &[Vec2], nbrs: &[u32], ops: &Operators) -> f64 {
    let re = ops.lattice.re_n;
    let mut s = 0.0;
    for &j in nbrs {
        let j = j as usize;
        let rij = pos[j] - pos[i];
        let r2 = rij.norm_squared();
        let w = ops.kernel.weight_sq(r2, re);
        if w > 0.0 && r2 > 0.0 {
            s += (vel[j] - vel[i]).dot(&rij) * w / r2;
        }
    }
    s * DIM / ops.lattice.n0
}
