//! The approximate projection (`docs/method.md` §3.3–3.4).
//!
//! For every fluid or wall particle i not on the free surface,
//! <∇²p>_i = S_i. With the Laplacian of §2.4 and the sign flipped this is
//! the symmetric system
//!
//! ```text
//!   Σ_j w_ij (p_i − p_j) = −S_i / f,     f = 2d / (λ n0)
//!   A_ii = Σ_j w_ij (fluid and wall j),  A_ij = −w_ij (j unknown)
//! ```
//!
//! Surface particles (p = 0) are removed from the unknowns and only add to
//! A_ii, so A is diagonally dominant; it is positive definite when every
//! connected group of unknowns touches the surface. A group that does not (a
//! droplet whose particles all look interior, or a sealed box) has its
//! pressure fixed by pinning its lowest-index particle to p = 0 (§5).

use super::{divergence, Assembly, PpeInput, PressureProjection, SourceTerm};
use crate::config::PpeOptions;
use crate::neighbours::{par_fill_rows, NeighbourList};
use crate::operators::{GradientForm, Operators};
use crate::particles::{Kind, Particles};
use crate::Vec2;
use rayon::prelude::*;

/// The approximate projection: its options, its last assembly and its
/// scratch, kept between steps.
#[derive(Debug, Clone)]
pub struct ApproximateProjection {
    /// The last assembly.
    pub assembly: Assembly,
    source: SourceTerm,
    relaxation: f64,
    compressibility: f64,
    gradient: GradientForm,
    gradient_correction: bool,
    /// A_ii − Σ_j |A_ij| of each unknown: its coupling to fixed pressures
    /// (surface neighbours, compressibility).
    dirichlet: Vec<f64>,
    counts: Vec<usize>,
}

impl ApproximateProjection {
    /// The projection with source `source`, the relaxation of its density
    /// term, the artificial compressibility α (Pa⁻¹, adds −(ρ/Δt²) α p to
    /// the left side), and the gradient of the correction (`form`, with the
    /// moment-matrix correction if `corrected`).
    pub fn new(
        source: SourceTerm,
        relaxation: f64,
        compressibility: f64,
        form: GradientForm,
        corrected: bool,
    ) -> Self {
        Self {
            assembly: Assembly::default(),
            source,
            relaxation,
            compressibility,
            gradient: form,
            gradient_correction: corrected,
            dirichlet: Vec::new(),
            counts: Vec::new(),
        }
    }

    /// Number of unknowns of the last assembly.
    pub fn unknowns(&self) -> usize {
        self.assembly.unknowns()
    }

    /// Sets A to the negative Laplacian over the unknowns, plus the
    /// artificial compressibility on the diagonal.
    fn laplacian_matrix(&mut self, inp: &PpeInput<'_>) {
        let ops = inp.ops;
        let (pos, nb) = (inp.pos, inp.neighbours);
        let Assembly {
            system,
            particle_of,
            unknown_of,
            ..
        } = &mut self.assembly;
        let m = particle_of.len();
        // Row lengths: the diagonal plus the unknown neighbours inside r_e.
        let a = &mut system.matrix;
        a.row_ptr.clear();
        a.row_ptr.resize(m + 1, 0);
        self.counts.clear();
        self.counts.resize(m, 0);
        self.counts.par_iter_mut().enumerate().for_each(|(u, c)| {
            let i = particle_of[u] as usize;
            let k = nb
                .of(i)
                .iter()
                .filter(|&&j| {
                    let j = j as usize;
                    // The same test as the fill below: an unknown with w > 0.
                    unknown_of[j] != u32::MAX
                        && ops.weight_lap_sq((pos[j] - pos[i]).norm_squared()) > 0.0
                })
                .count();
            *c = k + 1;
        });
        for u in 0..m {
            a.row_ptr[u + 1] = a.row_ptr[u] + self.counts[u];
        }
        let nnz = a.row_ptr[m];
        a.cols.clear();
        a.cols.reserve(nnz + nnz / 16);
        a.cols.resize(nnz, 0);
        a.vals.clear();
        a.vals.reserve(nnz + nnz / 16);
        a.vals.resize(nnz, 0.0);

        // Artificial compressibility on the diagonal (Ikeda et al. 2001); it
        // also grounds a group with no free surface.
        let compressible =
            self.compressibility * inp.density / (inp.dt * inp.dt * ops.laplacian_factor());
        // Rows filled in parallel; the diagonal goes in its sorted place
        // (unknowns are numbered in particle order, neighbour lists are sorted).
        let (particle_of, unknown_of) = (&*particle_of, &*unknown_of);
        par_fill_rows(
            &a.row_ptr,
            (&mut a.cols[..], &mut a.vals[..]),
            |u, (cols, vals)| {
                let i = particle_of[u] as usize;
                let mut diag = 0.0;
                let mut k = 0;
                let mut diag_at = None;
                for &j in nb.of(i) {
                    let j = j as usize;
                    if !inp.kind[j].has_pressure() {
                        continue;
                    }
                    let w = ops.weight_lap_sq((pos[j] - pos[i]).norm_squared());
                    if w <= 0.0 {
                        continue;
                    }
                    diag += w;
                    if unknown_of[j] != u32::MAX {
                        if diag_at.is_none() && j > i {
                            diag_at = Some(k);
                            k += 1;
                        }
                        cols[k] = unknown_of[j];
                        vals[k] = -w;
                        k += 1;
                    }
                }
                let d = diag_at.unwrap_or(k);
                cols[d] = u as u32;
                vals[d] = diag + compressible;
            },
        );
    }

    /// The diagonal of A and the Dirichlet coupling A_ii − Σ_j |A_ij| of
    /// each row.
    fn diagonal_and_dirichlet(&mut self) {
        let sys = &mut self.assembly.system;
        let m = sys.matrix.n();
        sys.diag.clear();
        sys.diag.resize(m, 0.0);
        self.dirichlet.clear();
        self.dirichlet.resize(m, 0.0);
        let a = &sys.matrix;
        sys.diag
            .par_iter_mut()
            .zip(self.dirichlet.par_iter_mut())
            .enumerate()
            .for_each(|(u, (d, dw))| {
                let mut off = 0.0;
                for (c, v) in a.entries(u) {
                    if c == u {
                        *d = v;
                    } else {
                        off -= v;
                    }
                }
                *dw = *d - off;
            });
    }

    /// b = −S / f at every unknown, S the source term (§3.3).
    fn source_term(&mut self, inp: &PpeInput<'_>) {
        let ops = inp.ops;
        let (pos, nb) = (inp.pos, inp.neighbours);
        let lat = ops.lattice;
        let f = ops.laplacian_factor();
        let (rho, dt) = (inp.density, inp.dt);
        let (source, relaxation) = (self.source, self.relaxation);
        let Assembly {
            system,
            particle_of,
            ..
        } = &mut self.assembly;
        system.rhs.clear();
        system.rhs.resize(particle_of.len(), 0.0);
        system.rhs.par_iter_mut().enumerate().for_each(|(u, b)| {
            let i = particle_of[u] as usize;
            let compression = |n: f64| relaxation * (n - lat.n0) / lat.n0;
            let source = match source {
                SourceTerm::NumberDensity => {
                    -(rho / (dt * dt)) * compression(inp.number_density[i])
                }
                SourceTerm::Mixed { gamma } => {
                    (rho / dt) * divergence(i, inp.vel, pos, nb.of(i), ops)
                        - gamma * (rho / (dt * dt)) * compression(inp.start_number_density[i])
                }
            };
            *b = -source / f;
        });
    }
}

impl Default for ApproximateProjection {
    /// The default options of [`PpeOptions`] and [`GradientForm`]: the
    /// number-density source, relaxation 1, no compressibility, the
    /// minimum-value gradient without correction.
    fn default() -> Self {
        let ppe = PpeOptions::paper();
        Self::new(
            ppe.source,
            ppe.relaxation,
            ppe.compressibility,
            GradientForm::default(),
            false,
        )
    }
}

impl PressureProjection for ApproximateProjection {
    /// Assembles A and b (§3.3): unknowns, Laplacian, source, pinning.
    fn assemble(&mut self, inp: &PpeInput<'_>) {
        // Dummies carry no pressure here (§2.1).
        let (kind, surface) = (inp.kind, inp.surface);
        self.assembly
            .number_unknowns(inp.pos.len(), |i| kind[i].has_pressure() && !surface[i]);
        self.laplacian_matrix(inp);
        self.diagonal_and_dirichlet();
        self.source_term(inp);
        let Assembly {
            system, pinning, ..
        } = &mut self.assembly;
        pinning.pin(system, &self.dirichlet);
    }

    fn assembly(&self) -> &Assembly {
        &self.assembly
    }

    fn assembly_mut(&mut self) -> &mut Assembly {
        &mut self.assembly
    }

    /// Dummies carry no pressure in this projection (§2.1).
    fn extend_to_dummies(&self, _pressure: &mut [f64]) {}

    /// The gradient of [`crate::Method::gradient`] (§3.4) over the
    /// fluid and wall neighbours.
    fn velocity_correction(
        &self,
        particles: &Particles,
        neighbours: &NeighbourList,
        ops: &Operators,
        scale: f64,
        out: &mut [Vec2],
    ) {
        let (pos, pressure, kind) = (&particles.pos, &particles.pressure, &particles.kind);
        let (form, corrected) = (self.gradient, self.gradient_correction);
        out.par_iter_mut().enumerate().for_each(|(i, du)| {
            *du = if kind[i] == Kind::Fluid {
                // Dummies carry no pressure (§2.1): they take no part.
                let value = |j: usize| kind[j].has_pressure().then(|| pressure[j]);
                ops.gradient(i, pos, neighbours.of(i), form, corrected, value) * scale
            } else {
                Vec2::zeros()
            };
        });
    }
}
