//! The simulation and its fractional-step time step (`docs/method.md` §3),
//! as named stages: predict (viscosity, gravity) → collide and tank faces →
//! number density and surface → PPE assembly and solve → correct → check.

use crate::config::{ConfigError, IntoValidConfig, SolverConfig, TimeStep};
use crate::kernel::LatticeConstants;
use crate::neighbours::NeighbourList;
use crate::operators::Operators;
use crate::particles::{Kind, Particles};
use crate::ppe::{PpeError, PpeInfo, PpeInput, PpeSystem};
use crate::Vec2;
use rayon::prelude::*;
use std::time::{Duration, Instant};

mod state;
pub use state::SimulationState;

/// What one step did: the figures every run records in its per-step log.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepRecord {
    /// Step number, from 1.
    pub step: usize,
    /// Time at the end of the step, s.
    pub time: f64,
    /// Δt, s.
    pub dt: f64,
    /// Courant number Δt V_max / l0 with V_max of the new velocities.
    pub courant: f64,
    /// Largest fluid speed at the end of the step, m/s.
    pub max_speed: f64,
    /// PPE unknowns.
    pub ppe_unknowns: usize,
    /// PPE iterations (0 for a direct solve).
    pub ppe_iterations: usize,
    /// PPE relative residual.
    pub ppe_residual: f64,
    /// Groups without a free surface whose pressure was pinned.
    pub ppe_pinned_groups: usize,
    /// Fluid particles.
    pub fluid: usize,
    /// Fluid particles flagged as free surface.
    pub surface: usize,
    /// Fluid particles that the tank faces ([`crate::config::TankWalls`])
    /// stopped or put back in this step.
    pub wall_contacts: usize,
    /// Kinetic energy Σ ½ m |u|² of the fluid, J per metre of depth.
    pub kinetic_energy: f64,
    /// Potential energy Σ m g y of the fluid, J per metre of depth.
    pub potential_energy: f64,
    /// Wall-clock time of each stage.
    pub timing: StageTimes,
}

/// Wall-clock time of the stages of one step (for benchmarks, not physics).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StageTimes {
    /// Neighbour-list updates.
    pub neighbours: Duration,
    /// Predictor and collision.
    pub predict: Duration,
    /// Number density, surface detection and PPE assembly.
    pub ppe_assembly: Duration,
    /// The linear solve (including `ppe_setup`).
    pub ppe_solve: Duration,
    /// The preconditioner setup inside `ppe_solve` (the multigrid
    /// hierarchy; zero for Jacobi). Not added again by [`StageTimes::total`].
    pub ppe_setup: Duration,
    /// Gradient correction and checks.
    pub correct: Duration,
}

impl StageTimes {
    /// Sum of the stages.
    pub fn total(&self) -> Duration {
        self.neighbours + self.predict + self.ppe_assembly + self.ppe_solve + self.correct
    }
}

impl std::ops::AddAssign for StageTimes {
    /// Stage by stage (totals over steps).
    fn add_assign(&mut self, o: Self) {
        self.neighbours += o.neighbours;
        self.predict += o.predict;
        self.ppe_assembly += o.ppe_assembly;
        self.ppe_solve += o.ppe_solve;
        self.ppe_setup += o.ppe_setup;
        self.correct += o.correct;
    }
}

/// Why a step failed. The particle state is left as it was at the failure,
/// so the caller can write it out for diagnosis; [`Simulation::steps`] and
/// [`Simulation::time`] still count only the completed steps.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StepError {
    /// A value became NaN or infinite.
    #[error("step {step}: {quantity} of particle {particle} is not finite ({value}); reduce the time step (Courant number) or refine the spacing")]
    NonFinite {
        /// Step number.
        step: usize,
        /// Particle index.
        particle: usize,
        /// Which field.
        quantity: &'static str,
        /// The value (a NaN or ±inf, or its first non-finite component).
        value: f64,
    },
    /// A fluid particle left the domain bounds.
    #[error("step {step}: fluid particle {particle} left the domain at ({x:.4}, {y:.4}) m; enlarge the domain or check walls and the time step")]
    LeftDomain {
        /// Step number.
        step: usize,
        /// Particle index.
        particle: usize,
        /// Position x, m.
        x: f64,
        /// Position y, m.
        y: f64,
    },
    /// The Courant number exceeded the limit of a fixed time step.
    #[error("step {step}: Courant number {courant:.3} exceeds the limit {limit} of the fixed time step Δt = {dt:e} s; reduce Δt or use the adaptive time step")]
    CourantExceeded {
        /// Step number.
        step: usize,
        /// Courant number reached.
        courant: f64,
        /// Its limit.
        limit: f64,
        /// Δt, s.
        dt: f64,
    },
    /// The pressure solve failed.
    #[error("step {step}: {source}")]
    Ppe {
        /// Step number.
        step: usize,
        /// What the solver said.
        source: PpeError,
    },
}

/// A running simulation: particles, options, and the reusable workspace.
#[derive(Debug, Clone)]
pub struct Simulation {
    /// The particle state.
    pub particles: Particles,
    config: SolverConfig,
    ops: Operators,
    time: f64,
    step: usize,
    neighbours: NeighbourList,
    ppe: PpeSystem,
    scratch: Vec<Vec2>,
    /// The shifts of the step (§3.8); `scratch` holds the velocity change.
    shift_buffer: Vec<Vec2>,
    start_number_density: Vec<f64>,
    /// The number density where the last step's shift left the particles,
    /// and those positions (empty when not computed): the next step's n^k,
    /// unless the particles have moved since.
    end_number_density: Vec<f64>,
    end_number_density_at: Vec<Vec2>,
    /// The compression-only term's reference of each particle (§4.4);
    /// empty for the lattice's n0.
    reference_number_density: Vec<f64>,
    /// The reference at the start of the run, which the shifts' part
    /// relaxes back to (§4.4); empty unless it relaxes (a rate > 0).
    start_reference_number_density: Vec<f64>,
    initial_projection_removed: Option<f64>,
}

/// n_i of every particle at `pos` into `out` (one per particle).
fn number_density_into(ops: &Operators, nb: &NeighbourList, pos: &[Vec2], out: &mut [f64]) {
    out.par_iter_mut()
        .enumerate()
        .for_each(|(i, n)| *n = ops.number_density(i, pos, nb.of(i)));
}

impl Simulation {
    /// A simulation of `particles` with `config` (validated here unless it
    /// is a [`crate::ValidConfig`]).
    pub fn new(particles: Particles, config: impl IntoValidConfig) -> Result<Self, ConfigError> {
        let config = config.into_valid()?.into_inner();
        let lattice = LatticeConstants::new(config.kernel, config.l0, config.radii);
        let ops = Operators::new(config.kernel, lattice);
        let neighbours = NeighbourList::new(lattice.re_max(), config.skin * config.l0);
        let ppe = PpeSystem::new(&config);
        let mut sim = Self {
            particles,
            config,
            ops,
            time: 0.0,
            step: 0,
            neighbours,
            ppe,
            scratch: Vec::new(),
            shift_buffer: Vec::new(),
            start_number_density: Vec::new(),
            end_number_density: Vec::new(),
            end_number_density_at: Vec::new(),
            reference_number_density: Vec::new(),
            start_reference_number_density: Vec::new(),
            initial_projection_removed: None,
        };
        sim.neighbours.build(&sim.particles.pos);
        sim.update_number_density();
        sim.reference_number_density = sim.initial_reference();
        if sim.reference_relaxation() > 0.0 {
            sim.start_reference_number_density = sim.reference_number_density.clone();
        }
        Ok(sim)
    }

    /// max(n0, n_i(0)) of every particle for
    /// [`crate::config::ppe::DensityReference::Initial`], else empty (§4.4).
    fn initial_reference(&self) -> Vec<f64> {
        use crate::config::ppe::{DensityReference, Projection};
        let Projection::Exact {
            density_reference: DensityReference::Initial | DensityReference::InitialAndShifts,
            ..
        } = self.config.ppe.projection
        else {
            return Vec::new();
        };
        let n0 = self.ops.lattice.n0;
        self.particles
            .number_density
            .iter()
            .map(|&n| n.max(n0))
            .collect()
    }

    /// The rate, 1/s, at which the shifts' part of the reference relaxes
    /// (§4.4); 0 when it does not.
    pub(crate) fn reference_relaxation(&self) -> f64 {
        self.config.ppe.projection.reference_relaxation()
    }

    /// The options.
    pub fn config(&self) -> &SolverConfig {
        &self.config
    }

    /// The operator weights (kernel, n0, λ).
    pub fn operators(&self) -> &Operators {
        &self.ops
    }

    /// The neighbour lists (valid within their skin).
    pub fn neighbours(&self) -> &NeighbourList {
        &self.neighbours
    }

    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Steps done.
    pub fn steps(&self) -> usize {
        self.step
    }

    /// Mass of one particle per metre of depth, ρ l0², kg/m.
    pub fn particle_mass(&self) -> f64 {
        self.config.density * self.config.l0 * self.config.l0
    }

    /// (kinetic, potential) energy of the fluid, J per metre of depth.
    pub fn energy(&self) -> (f64, f64) {
        let m = self.particle_mass();
        let g = self.config.gravity;
        let p = &self.particles;
        p.fluid_indices().fold((0.0, 0.0), |(k, u), i| {
            (
                k + 0.5 * m * p.vel[i].norm_squared(),
                u + m * g * p.pos[i].y,
            )
        })
    }

    fn max_fluid_speed(&self) -> f64 {
        let p = &self.particles;
        p.vel
            .par_iter()
            .zip(p.kind.par_iter())
            .filter(|(_, &k)| k == Kind::Fluid)
            .map(|(v, _)| v.norm())
            .reduce(|| 0.0, f64::max)
    }

    /// Δt of the next step (`docs/method.md` §3.6: Cr = Δt V_max / l0 ≤ Cr_target, viscous limit).
    pub fn next_dt(&self) -> f64 {
        match self.config.time_step {
            TimeStep::Fixed { dt, .. } => dt,
            TimeStep::Adaptive {
                courant,
                max_dt,
                viscous_number,
            } => {
                let l0 = self.config.l0;
                let mut dt = max_dt.expect("validated: the adaptive step has max_dt");
                let v = self.max_fluid_speed();
                if v > 0.0 {
                    dt = dt.min(courant * l0 / v);
                }
                let nu = self.config.viscosity.total();
                if nu > 0.0 {
                    dt = dt.min(viscous_number * l0 * l0 / nu);
                }
                dt
            }
        }
    }

    /// Number density of every particle at the current positions.
    fn update_number_density(&mut self) {
        let p = &mut self.particles;
        number_density_into(&self.ops, &self.neighbours, &p.pos, &mut p.number_density);
    }

    /// Advances one step of Δt from [`Simulation::next_dt`].
    pub fn step(&mut self) -> Result<StepRecord, StepError> {
        // Run the whole step on a pool worker: the many short parallel loops
        // (PCG vector updates) then split work locally instead of each one
        // waking the pool from outside.
        rayon::scope(|_| self.step_on_worker())
    }

    /// The stages of one step (`docs/method.md` §3), each timed in `timing`.
    fn step_on_worker(&mut self) -> Result<StepRecord, StepError> {
        let step = self.step + 1;
        let mut timing = StageTimes::default();
        if self.step == 0 && self.config.initial_projection {
            let t = Instant::now();
            self.project_velocity()
                .map_err(|source| StepError::Ppe { step, source })?;
            timing.ppe_solve += t.elapsed();
        }
        let dt = self.next_dt();
        self.predict(dt, &mut timing);
        self.check_finite(step)?;
        let wall_contacts = self.collide_and_contain(dt, &mut timing);
        self.detect_surface(&mut timing);
        self.assemble_ppe(dt, self.config.gravity, &mut timing);
        let info = self.solve_ppe(step, &mut timing)?;
        let t = Instant::now();
        self.correct(dt);
        self.shift(dt);
        let (max_speed, courant) = self.check(step, dt)?;
        // Only a step that passed every check counts.
        self.step = step;
        self.time += dt;
        let record = self.record(dt, max_speed, courant, &info, wall_contacts);
        timing.correct += t.elapsed();
        Ok(StepRecord { timing, ..record })
    }

    /// Kinetic energy that the initial projection removed, J/m (None until
    /// it has run, and without it).
    pub fn initial_projection_removed(&self) -> Option<f64> {
        self.initial_projection_removed
    }

    /// Projects u onto the discretely divergence-free fields (§6) with the
    /// exact projection's D and G, with neither gravity nor the density
    /// term, the particles left where they are; returns the kinetic energy
    /// removed, J/m. The first step calls it when
    /// [`crate::Method::initial_projection`] is set. The pressure is left
    /// as it was (this solve's is not a physical one).
    ///
    /// # Panics
    /// Without the exact projection (configuration validation refuses
    /// `initial_projection` without it).
    pub fn project_velocity(&mut self) -> Result<f64, PpeError> {
        assert!(
            self.config.ppe.is_exact(),
            "the velocity projection needs the exact projection"
        );
        let before = self.energy().0;
        let mut timing = StageTimes::default();
        self.detect_surface(&mut timing);
        let dt = self.next_dt();
        let n = self.particles.len();
        // n^k = 0 everywhere: the compression-only term (§4.4) vanishes; the
        // physical pressure (the next solve's warm start) is kept aside.
        let start = std::mem::replace(&mut self.start_number_density, vec![0.0; n]);
        let pressure = std::mem::replace(&mut self.particles.pressure, vec![0.0; n]);
        self.assemble_ppe(dt, 0.0, &mut timing);
        self.start_number_density = start;
        let solved = self
            .ppe
            .get_mut()
            .solve(&self.config.ppe.solver, &mut self.particles.pressure);
        if solved.is_ok() {
            self.velocity_change(dt);
        }
        self.particles.pressure = pressure;
        solved?;
        let du = &self.scratch;
        self.particles
            .vel
            .par_iter_mut()
            .zip(du.par_iter())
            .for_each(|(v, d)| *v += *d);
        let removed = before - self.energy().0;
        self.initial_projection_removed = Some(removed);
        Ok(removed)
    }

    /// The explicit predictor (§3.1): u* = u + Δt (ν ∇²u + g),
    /// r* = r + Δt u*; with the mixed source, n^k at r^n first.
    fn predict(&mut self, dt: f64, timing: &mut StageTimes) {
        let cfg = self.config;
        let n = self.particles.len();
        let nu = cfg.viscosity.total();
        let mixed = matches!(cfg.ppe.source, crate::ppe::SourceTerm::Mixed { .. });
        let t = Instant::now();
        if nu > 0.0 || mixed {
            self.neighbours.update(&self.particles.pos);
        }
        timing.neighbours += t.elapsed();
        if mixed {
            // n^k at r^n for the density term of the mixed source: the
            // last shift's, if nothing has moved the particles since.
            let t = Instant::now();
            if !self.end_number_density_at.is_empty()
                && self.end_number_density_at == self.particles.pos
            {
                std::mem::swap(
                    &mut self.particles.number_density,
                    &mut self.end_number_density,
                );
            } else {
                self.update_number_density();
            }
            // The particles keep the last start's values until n* (as
            // without the cache); the end buffer is free again.
            self.end_number_density_at.clear();
            std::mem::swap(
                &mut self.start_number_density,
                &mut self.particles.number_density,
            );
            self.particles.number_density.resize(n, 0.0);
            timing.ppe_assembly += t.elapsed();
        }
        let t = Instant::now();
        let ops = &self.ops;
        let nb = &self.neighbours;
        let p = &mut self.particles;
        let (pos, vel, kind) = (&p.pos, &p.vel, &p.kind);
        self.scratch.clear();
        self.scratch.resize(n, Vec2::zeros());
        let gravity = Vec2::new(0.0, -cfg.gravity);
        self.scratch.par_iter_mut().enumerate().for_each(|(i, a)| {
            if kind[i] == Kind::Fluid {
                *a = gravity;
                if nu > 0.0 {
                    // Walls and dummies carry u = 0: no slip.
                    *a += ops.laplacian_vec(i, vel, pos, nb.of(i), |_| true) * nu;
                }
            }
        });
        let acc = &self.scratch;
        p.vel
            .par_iter_mut()
            .zip(p.pos.par_iter_mut())
            .zip(p.kind.par_iter())
            .enumerate()
            .for_each(|(i, ((v, r), &k))| {
                if k == Kind::Fluid {
                    *v += acc[i] * dt;
                    *r += *v * dt;
                }
            });
        timing.predict += t.elapsed();
    }

    /// Collision at r* (Koshizuka et al. 1998) and the tank faces
    /// ([`crate::config::TankWalls`]), §3.5; returns the tank faces' contacts.
    fn collide_and_contain(&mut self, dt: f64, timing: &mut StageTimes) -> usize {
        let cfg = self.config;
        if let Some((distance, restitution)) = cfg.collision.parameters() {
            let t = Instant::now();
            self.neighbours.update(&self.particles.pos);
            timing.neighbours += t.elapsed();
            let t = Instant::now();
            self.collide(distance * cfg.l0, restitution, dt);
            timing.predict += t.elapsed();
        }
        let t = Instant::now();
        let wall_contacts = match cfg.walls {
            Some(w) => self.contain(&w, dt),
            None => 0,
        };
        timing.predict += t.elapsed();
        wall_contacts
    }

    /// Number density n* at r* and the free-surface flags n* < β n0 (§3.2).
    fn detect_surface(&mut self, timing: &mut StageTimes) {
        let t = Instant::now();
        self.neighbours.update(&self.particles.pos);
        timing.neighbours += t.elapsed();
        let t = Instant::now();
        self.update_number_density();
        let threshold = self.config.surface_beta * self.ops.lattice.n0;
        let p = &mut self.particles;
        let nd = &p.number_density;
        p.surface
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, s)| *s = nd[i] < threshold);
        timing.ppe_assembly += t.elapsed();
    }

    /// Assembles the pressure equation of the projection (§3.3, §4).
    fn assemble_ppe(&mut self, dt: f64, gravity: f64, timing: &mut StageTimes) {
        let t = Instant::now();
        let cfg = &self.config;
        let p = &self.particles;
        let input = PpeInput {
            pos: &p.pos,
            vel: &p.vel,
            kind: &p.kind,
            surface: &p.surface,
            number_density: &p.number_density,
            gravity,
            start_number_density: &self.start_number_density,
            neighbours: &self.neighbours,
            ops: &self.ops,
            density: cfg.density,
            dt,
            reference_number_density: &self.reference_number_density,
        };
        self.ppe.get_mut().assemble(&input);
        timing.ppe_assembly += t.elapsed();
    }

    /// Solves for the pressure, warm-started from the last one, and clamps
    /// negative pressures if asked to (§3.3).
    fn solve_ppe(&mut self, step: usize, timing: &mut StageTimes) -> Result<PpeInfo, StepError> {
        let t = Instant::now();
        let ppe = &self.config.ppe;
        let info = self
            .ppe
            .get_mut()
            .solve(&ppe.solver, &mut self.particles.pressure)
            .map_err(|source| StepError::Ppe { step, source })?;
        if ppe.clamp_negative {
            self.particles
                .pressure
                .par_iter_mut()
                .for_each(|p| *p = p.max(0.0));
        }
        timing.ppe_solve += t.elapsed();
        timing.ppe_setup += self.ppe.get().assembly().system.last_setup_time();
        Ok(info)
    }

    /// The correction (§3.4): u′ = −(Δt/ρ) ∇p with the projection's
    /// gradient, u += u′, r += Δt u′.
    fn correct(&mut self, dt: f64) {
        self.velocity_change(dt);
        let du = &self.scratch;
        let p = &mut self.particles;
        p.vel
            .par_iter_mut()
            .zip(p.pos.par_iter_mut())
            .enumerate()
            .for_each(|(i, (v, r))| {
                *v += du[i];
                *r += du[i] * dt;
            });
    }

    /// Particle shifting at r^{n+1} (§3.8), if enabled.
    fn shift(&mut self, dt: f64) {
        let shifting = self.config.shifting;
        let Some((coefficient, max_shift)) = shifting.parameters() else {
            return;
        };
        self.neighbours.update(&self.particles.pos);
        let threshold = self.config.surface_beta * self.ops.lattice.n0;
        let (l0, vel) = (self.config.l0, &self.particles.vel);
        let advective = matches!(shifting, crate::config::Shifting::Advective { .. });
        crate::shifting::shifts(
            &self.particles,
            &self.neighbours,
            &self.ops,
            l0,
            |i| if advective { vel[i].norm() * dt } else { l0 },
            coefficient,
            max_shift,
            threshold,
            &mut self.shift_buffer,
        );
        let follow = matches!(
            self.config.ppe.projection,
            crate::config::ppe::Projection::Exact {
                density_reference: crate::config::ppe::DensityReference::InitialAndShifts,
                ..
            }
        ) && !self.reference_number_density.is_empty();
        if follow {
            // reference −= n before the shift, += n after it (§4.4).
            self.add_number_density_to_reference(-1.0);
        }
        crate::shifting::apply(
            &mut self.particles,
            &self.neighbours,
            &self.ops,
            &self.shift_buffer,
            &mut self.scratch,
        );
        if follow {
            self.neighbours.update(&self.particles.pos);
            self.add_end_number_density_to_reference();
            self.relax_reference(dt);
        }
    }

    /// reference_i → start_i + (reference_i − start_i) exp(−rate Δt) at the
    /// fluid particles (§4.4): the shifts' part decays, so the reference
    /// cannot wander far from the start's over many steps.
    fn relax_reference(&mut self, dt: f64) {
        let rate = self.reference_relaxation();
        if rate == 0.0 {
            return;
        }
        let keep = (-rate * dt).exp();
        let (start, kind) = (&self.start_reference_number_density, &self.particles.kind);
        self.reference_number_density
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, r)| {
                if kind[i] == Kind::Fluid {
                    *r = start[i] + (*r - start[i]) * keep;
                }
            });
    }

    /// reference_i += n_i at the positions after the shift, fluid particles
    /// only (§4.4); with the mixed source, n of every particle is kept as
    /// the next step's n^k (the same bits [`Simulation::predict`] would
    /// compute there).
    fn add_end_number_density_to_reference(&mut self) {
        if !matches!(self.config.ppe.source, crate::ppe::SourceTerm::Mixed { .. }) {
            self.add_number_density_to_reference(1.0);
            return;
        }
        let p = &self.particles;
        self.end_number_density.resize(p.len(), 0.0);
        number_density_into(
            &self.ops,
            &self.neighbours,
            &p.pos,
            &mut self.end_number_density,
        );
        self.end_number_density_at.clear();
        self.end_number_density_at.extend_from_slice(&p.pos);
        let end = &self.end_number_density;
        self.reference_number_density
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, r)| {
                if p.kind[i] == Kind::Fluid {
                    *r += end[i];
                }
            });
    }

    /// reference_i += sign · n_i at the current positions, fluid particles
    /// only (§4.4, `DensityReference::InitialAndShifts`).
    fn add_number_density_to_reference(&mut self, sign: f64) {
        let (ops, nb, p) = (&self.ops, &self.neighbours, &self.particles);
        self.reference_number_density
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, r)| {
                if p.kind[i] == Kind::Fluid {
                    *r += sign * ops.number_density(i, &p.pos, nb.of(i));
                }
            });
    }

    /// `scratch` = −(Δt/ρ) ∇p of the last solve at every particle, with
    /// the projection's gradient (zero where it has none).
    fn velocity_change(&mut self, dt: f64) {
        self.scratch.clear();
        self.scratch.resize(self.particles.len(), Vec2::zeros());
        self.ppe.get().velocity_correction(
            &self.particles,
            &self.neighbours,
            &self.ops,
            -dt / self.config.density,
            &mut self.scratch,
        );
    }

    /// The stop conditions (§3.7) and the Courant limit of a fixed Δt
    /// (§3.6); returns the largest fluid speed and the Courant number.
    fn check(&self, step: usize, dt: f64) -> Result<(f64, f64), StepError> {
        self.check_finite(step)?;
        self.check_bounds(step)?;
        let max_speed = self.max_fluid_speed();
        let courant = dt * max_speed / self.config.l0;
        if let TimeStep::Fixed { max_courant, .. } = self.config.time_step {
            if courant > max_courant {
                return Err(StepError::CourantExceeded {
                    step,
                    courant,
                    limit: max_courant,
                    dt,
                });
            }
        }
        Ok((max_speed, courant))
    }

    /// The record of the step just completed (its timing left empty).
    fn record(
        &self,
        dt: f64,
        max_speed: f64,
        courant: f64,
        info: &PpeInfo,
        wall_contacts: usize,
    ) -> StepRecord {
        let (kinetic_energy, potential_energy) = self.energy();
        let p = &self.particles;
        let fluid = p.count(Kind::Fluid);
        let surface = p.surface_count();
        StepRecord {
            step: self.step,
            time: self.time,
            dt,
            courant,
            max_speed,
            ppe_unknowns: info.unknowns,
            ppe_iterations: info.iterations,
            ppe_residual: info.residual,
            ppe_pinned_groups: info.pinned_groups,
            fluid,
            surface,
            wall_contacts,
            kinetic_energy,
            potential_energy,
            timing: StageTimes::default(),
        }
    }

    /// Keeps fluid particles on the inner side of the tank faces
    /// ([`crate::config::TankWalls`]); returns how many it corrected.
    fn contain(&mut self, w: &crate::config::TankWalls, dt: f64) -> usize {
        let d = w.distance * self.config.l0;
        let e = w.restitution;
        let p = &mut self.particles;
        p.pos
            .par_iter_mut()
            .zip(p.vel.par_iter_mut())
            .zip(p.kind.par_iter())
            .map(|((r, v), &k)| {
                if k != Kind::Fluid {
                    return 0;
                }
                let mut hit = false;
                // (coordinate, face, inward normal sign) for x-left, x-right, bed.
                for (axis, face, sign) in [(0, w.left, 1.0), (0, w.right, -1.0), (1, w.bed, 1.0)] {
                    let gap = sign * (r[axis] - face);
                    let vn = sign * v[axis];
                    if gap < d && vn < 0.0 {
                        // Reverse the approach as a collision with a fixed wall
                        // would, and move the particle as the new velocity does
                        // over this step (as in `collide`).
                        let dv = -(1.0 + e) * vn * sign;
                        v[axis] += dv;
                        r[axis] += dv * dt;
                        hit = true;
                    }
                    if sign * (r[axis] - face) < 0.0 {
                        r[axis] = face + sign * d;
                        hit = true;
                    }
                }
                usize::from(hit)
            })
            .sum()
    }

    /// Momentum exchange of approaching close pairs; walls are fixed
    /// (infinite mass). Each particle's new velocity is computed from the
    /// old ones, so the result does not depend on the order.
    fn collide(&mut self, distance: f64, restitution: f64, dt: f64) {
        let nb = &self.neighbours;
        let p = &mut self.particles;
        let (pos, vel, kind) = (&p.pos, &p.vel, &p.kind);
        let d2 = distance * distance;
        self.scratch
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, out)| {
                *out = vel[i];
                if kind[i] != Kind::Fluid {
                    return;
                }
                for &j in nb.of(i) {
                    let j = j as usize;
                    let rij = pos[j] - pos[i];
                    let r2 = rij.norm_squared();
                    if r2 >= d2 || r2 == 0.0 {
                        continue;
                    }
                    let e = rij / r2.sqrt();
                    let approach = (vel[i] - vel[j]).dot(&e);
                    if approach > 0.0 {
                        // Equal masses share the impulse; a fixed wall takes it all.
                        let share = if kind[j] == Kind::Fluid { 0.5 } else { 1.0 };
                        *out -= e * ((1.0 + restitution) * share * approach);
                    }
                }
            });
        let new = &self.scratch;
        p.pos
            .par_iter_mut()
            .zip(p.vel.par_iter_mut())
            .enumerate()
            .for_each(|(i, (r, v))| {
                *r += (new[i] - *v) * dt;
                *v = new[i];
            });
    }

    fn check_finite(&self, step: usize) -> Result<(), StepError> {
        let p = &self.particles;
        let bad = (0..p.len()).into_par_iter().find_first(|&i| {
            !(p.pos[i].x.is_finite()
                && p.pos[i].y.is_finite()
                && p.vel[i].x.is_finite()
                && p.vel[i].y.is_finite()
                && p.pressure[i].is_finite())
        });
        match bad {
            None => Ok(()),
            Some(i) => {
                let (quantity, value) = if !p.pos[i].iter().all(|v| v.is_finite()) {
                    (
                        "position",
                        p.pos[i]
                            .iter()
                            .copied()
                            .find(|v| !v.is_finite())
                            .unwrap_or(f64::NAN),
                    )
                } else if !p.vel[i].iter().all(|v| v.is_finite()) {
                    (
                        "velocity",
                        p.vel[i]
                            .iter()
                            .copied()
                            .find(|v| !v.is_finite())
                            .unwrap_or(f64::NAN),
                    )
                } else {
                    ("pressure", p.pressure[i])
                };
                Err(StepError::NonFinite {
                    step,
                    particle: i,
                    quantity,
                    value,
                })
            }
        }
    }

    fn check_bounds(&self, step: usize) -> Result<(), StepError> {
        let Some(b) = self.config.bounds else {
            return Ok(());
        };
        let p = &self.particles;
        match (0..p.len())
            .into_par_iter()
            .find_first(|&i| p.kind[i] == Kind::Fluid && !b.contains(&p.pos[i]))
        {
            None => Ok(()),
            Some(i) => Err(StepError::LeftDomain {
                step,
                particle: i,
                x: p.pos[i].x,
                y: p.pos[i].y,
            }),
        }
    }
}
