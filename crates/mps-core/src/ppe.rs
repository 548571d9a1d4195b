//! The pressure Poisson equation (SPEC §3, step 3): assembly and solve.
//!
//! For every fluid or wall particle i not on the free surface,
//! <∇²p>_i = S_i. With the Laplacian of SPEC §2 and the sign flipped this is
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
//! pressure fixed by pinning its lowest-index particle to p = 0.
//!
//! [`Projection::Exact`] solves GᵀG p = b instead, G = −Dᵀ the adjoint of
//! the divergence; see there.

use crate::neighbours::{par_fill_rows, NeighbourList, BLOCK};
use crate::operators::{Operators, DIM};
use crate::particles::Kind;
use crate::Vec2;
use rayon::prelude::*;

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

/// A sparse symmetric matrix in compressed-row form.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CsrMatrix {
    /// Row offsets, length n + 1.
    pub row_ptr: Vec<usize>,
    /// (column, value) pairs, columns ascending within each row.
    pub entries: Vec<(u32, f64)>,
}

impl CsrMatrix {
    /// Number of rows.
    pub fn n(&self) -> usize {
        self.row_ptr.len().saturating_sub(1)
    }

    /// The (column, value) entries of row `i`.
    #[inline]
    pub fn row(&self, i: usize) -> &[(u32, f64)] {
        &self.entries[self.row_ptr[i]..self.row_ptr[i + 1]]
    }

    /// (A x)_i, summed in column order.
    #[inline]
    pub fn row_dot(&self, i: usize, x: &[f64]) -> f64 {
        self.row(i).iter().map(|&(c, v)| v * x[c as usize]).sum()
    }

    /// y = A x, rows in parallel (each row sums in a fixed order).
    pub fn mul_vec(&self, x: &[f64], y: &mut [f64]) {
        y.par_chunks_mut(BLOCK).enumerate().for_each(|(b, out)| {
            for (k, yi) in out.iter_mut().enumerate() {
                *yi = self.row_dot(b * BLOCK + k, x);
            }
        });
    }
}

/// The assembled PPE and the scratch of its solvers, kept between steps.
#[derive(Debug, Clone, Default)]
pub struct PpeSystem {
    /// A, over the unknowns.
    pub matrix: CsrMatrix,
    /// Right-hand side b.
    pub rhs: Vec<f64>,
    /// Particle index of each unknown.
    pub particle_of: Vec<u32>,
    /// Unknown index of each particle, or `u32::MAX`.
    pub unknown_of: Vec<u32>,
    /// A_ii − Σ_j |A_ij| of each unknown: its coupling to fixed pressures
    /// (surface neighbours, compressibility).
    dirichlet: Vec<f64>,
    diag: Vec<f64>,
    counts: Vec<usize>,
    pinned: Vec<u32>,
    x: Vec<f64>,
    r: Vec<f64>,
    z: Vec<f64>,
    p: Vec<f64>,
    q: Vec<f64>,
    partial: Vec<f64>,
    partial_pairs: Vec<(f64, f64)>,
    grounded: Vec<bool>,
    stack: Vec<u32>,
    amg: crate::amg::Hierarchy,
    setup_time: std::time::Duration,
    /// [`Projection::Exact`]: the wall particle of each dummy (or u32::MAX),
    /// the rows and columns of Ĝ, and the rows of ĜᵀĜ.
    owner: Vec<u32>,
    g_rows: Vec<Vec<(u32, Vec2)>>,
    g_cols: Vec<Vec<(u32, Vec2)>>,
    known: Vec<Vec2>,
    hydrostatic_offset: Vec<f64>,
    minv: Vec<nalgebra::Matrix2<f64>>,
    gradient_scale: f64,
    rows: Vec<Vec<(u32, f64)>>,
}

/// Inputs of one assembly.
#[derive(Debug, Clone, Copy)]
pub struct PpeInput<'a> {
    /// Positions r*, m.
    pub pos: &'a [Vec2],
    /// Velocities u*, m/s (used by [`SourceTerm::Mixed`]).
    pub vel: &'a [Vec2],
    /// Kinds.
    pub kind: &'a [Kind],
    /// Free-surface flags (p = 0).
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
    /// dummies in [`Projection::Exact`]).
    pub gravity: f64,
    /// Time step Δt, s.
    pub dt: f64,
    /// The source term.
    pub source: SourceTerm,
    /// Relaxation factor of the density term, dimensionless (1 = SPEC §3 as written).
    pub relaxation: f64,
    /// Artificial compressibility α, Pa⁻¹: adds −(ρ/Δt²) α p to the left side
    /// ([`Projection::Approximate`] only).
    pub compressibility: f64,
    /// Approximate (SPEC §3) or exact projection.
    pub projection: Projection,
}

impl PpeSystem {
    /// An empty system.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of unknowns of the last assembly.
    pub fn unknowns(&self) -> usize {
        self.particle_of.len()
    }

    /// Assembles A and b from the particles (SPEC §3, step 3).
    ///
    /// With [`Projection::Exact`], the system of that projection instead
    /// (its density term takes γ of [`SourceTerm::Mixed`], and γ = 1 with
    /// [`SourceTerm::NumberDensity`], which [`crate::SolverConfig`] refuses).
    pub fn assemble(&mut self, inp: &PpeInput<'_>) {
        if let Projection::Exact { stabilisation } = inp.projection {
            let gamma = match inp.source {
                SourceTerm::Mixed { gamma } => gamma,
                SourceTerm::NumberDensity => 1.0,
            };
            return self.assemble_exact(inp, gamma, stabilisation);
        }
        let n = inp.pos.len();
        // Dummies carry no pressure here (SPEC §2).
        self.owner.clear();
        let is_unknown = |i: usize| inp.kind[i].has_pressure() && !inp.surface[i];
        self.unknown_of.clear();
        self.unknown_of.resize(n, u32::MAX);
        self.particle_of.clear();
        for i in 0..n {
            if is_unknown(i) {
                self.unknown_of[i] = self.particle_of.len() as u32;
                self.particle_of.push(i as u32);
            }
        }
        let m = self.particle_of.len();
        let ops = inp.ops;
        let (pos, nb) = (inp.pos, inp.neighbours);
        let unknown_of = &self.unknown_of;
        let particle_of = &self.particle_of;

        // Row lengths: the diagonal plus the unknown neighbours inside r_e.
        let a = &mut self.matrix;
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
                    unknown_of[j] != u32::MAX && ops.weight_lap((pos[j] - pos[i]).norm()) > 0.0
                })
                .count();
            *c = k + 1;
        });
        for u in 0..m {
            a.row_ptr[u + 1] = a.row_ptr[u] + self.counts[u];
        }
        a.entries.clear();
        a.entries.reserve(a.row_ptr[m] + a.row_ptr[m] / 16);
        a.entries.resize(a.row_ptr[m], (0, 0.0));

        // Artificial compressibility on the diagonal (Ikeda et al. 2001); it
        // also grounds a group with no free surface.
        let compressible =
            inp.compressibility * inp.density / (inp.dt * inp.dt * ops.laplacian_factor());
        // Rows filled in parallel; the diagonal goes in its sorted place
        // (unknowns are numbered in particle order, neighbour lists are sorted).
        par_fill_rows(&a.row_ptr, &mut a.entries, |u, row| {
            let i = particle_of[u] as usize;
            let mut diag = 0.0;
            let mut k = 0;
            let mut diag_at = None;
            for &j in nb.of(i) {
                let j = j as usize;
                if !inp.kind[j].has_pressure() {
                    continue;
                }
                let w = ops.weight_lap((pos[j] - pos[i]).norm());
                if w <= 0.0 {
                    continue;
                }
                diag += w;
                if unknown_of[j] != u32::MAX {
                    if diag_at.is_none() && j > i {
                        diag_at = Some(k);
                        k += 1;
                    }
                    row[k] = (unknown_of[j], -w);
                    k += 1;
                }
            }
            let d = diag_at.unwrap_or(k);
            row[d] = (u as u32, diag + compressible);
        });

        // Diagonal, Dirichlet coupling and right-hand side.
        self.diag.clear();
        self.diag.resize(m, 0.0);
        self.dirichlet.clear();
        self.dirichlet.resize(m, 0.0);
        self.rhs.clear();
        self.rhs.resize(m, 0.0);
        let a = &self.matrix;
        let lat = ops.lattice;
        let f = ops.laplacian_factor();
        let rho = inp.density;
        let dt = inp.dt;
        self.diag
            .par_iter_mut()
            .zip(self.dirichlet.par_iter_mut())
            .zip(self.rhs.par_iter_mut())
            .enumerate()
            .for_each(|(u, ((d, dw), b))| {
                let i = particle_of[u] as usize;
                let (s, e) = (a.row_ptr[u], a.row_ptr[u + 1]);
                let mut off = 0.0;
                for &(c, v) in &a.entries[s..e] {
                    if c as usize == u {
                        *d = v;
                    } else {
                        off -= v;
                    }
                }
                *dw = *d - off;
                let compression = |n: f64| inp.relaxation * (n - lat.n0) / lat.n0;
                let source = match inp.source {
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
        self.pin_ungrounded_groups();
    }

    /// Assembles A = ĜᵀĜ + ε K and b of [`Projection::Exact`], Ĝ = G n0 / d.
    ///
    /// Ĝ maps the unknown pressures to the gradients at the fluid particles:
    /// row i holds M_j⁻¹ a_ij for each neighbour j with pressure and
    /// M_i⁻¹ Σ_j a_ij (every neighbour) for i itself. A dummy's
    /// entries go to its wall particle's column, and its offset ρ g Δy to the
    /// known part Ĥ. The right-hand side is the divergence the correction
    /// u′ = −(Δt/ρ) G p must have, times (ρ/Δt)(n0/d)², minus ĜᵀĤ, since
    /// D u′ = (Δt/ρ) GᵀG p with D = −Gᵀ: −D u* + γ max(0, n^k − n0)/(n0 Δt).
    /// The divergence of a wall particle includes that of its dummies.
    fn assemble_exact(&mut self, inp: &PpeInput<'_>, gamma: f64, stabilisation: f64) {
        let n = inp.pos.len();
        let ops = inp.ops;
        let (pos, nb, kind) = (inp.pos, inp.neighbours, inp.kind);
        let re = ops.lattice.re_n;
        // a_ij = r_ij w_ij / |r_ij|², None outside r_e and for coincident pairs.
        let a = |i: usize, j: usize| -> Option<Vec2> {
            let rij = pos[j] - pos[i];
            let r2 = rij.norm_squared();
            let w = ops.kernel.weight(r2.sqrt(), re);
            (w > 0.0 && r2 > 0.0).then(|| rij * (w / r2))
        };
        // The wall particle whose pressure each dummy takes (nearest, lowest
        // index on a tie).
        self.owner.clear();
        self.owner.resize(n, u32::MAX);
        self.owner.par_iter_mut().enumerate().for_each(|(d, o)| {
            if kind[d] != Kind::Dummy {
                return;
            }
            let mut best = f64::INFINITY;
            for &j in nb.of(d) {
                let r2 = (pos[j as usize] - pos[d]).norm_squared();
                if kind[j as usize] == Kind::Wall && r2 < best {
                    best = r2;
                    *o = j;
                }
            }
            // A dry wall particle has p = 0, and so have its dummies.
            if *o != u32::MAX && inp.surface[*o as usize] {
                *o = u32::MAX;
            }
        });
        let owner = &self.owner;
        // p_d = p_wall + h_d, h_d = ρ g (y_wall − y_d): the hydrostatic
        // extrapolation, so that a hydrostatic field is one the gradient of
        // the fluid next to the walls sees whole.
        let (rho, g) = (inp.density, inp.gravity);
        self.hydrostatic_offset.clear();
        self.hydrostatic_offset.extend((0..n).map(|d| {
            if owner[d] == u32::MAX {
                0.0
            } else {
                rho * g * (pos[owner[d] as usize].y - pos[d].y)
            }
        }));
        let hydro = &self.hydrostatic_offset;
        let offset = |d: usize| hydro[d];
        // The particle whose unknown p_j stands for: itself, a dummy's
        // wall, or none (free surface, a dummy without a wall).
        let column = |j: usize| match kind[j] {
            Kind::Fluid => Some(j as u32),
            // A wall particle short of number density (n* < β n0: above the
            // waterline or at it) is dry: p = 0 there, as in the approximate
            // projection. As a node, its D u = 0 would also stop the fluid
            // from sliding up along the wall.
            Kind::Wall => (!inp.surface[j]).then_some(j as u32),
            Kind::Dummy => (owner[j] != u32::MAX).then_some(owner[j]),
        };
        // M_i⁻¹ of each fluid particle (identity elsewhere, or where M_i is
        // nearly singular): the correction that makes D exact for linear
        // velocity fields on a one-sided neighbourhood.
        self.minv.clear();
        self.minv.resize(n, nalgebra::Matrix2::identity());
        self.minv.par_iter_mut().enumerate().for_each(|(i, mi)| {
            if kind[i] != Kind::Fluid {
                return;
            }
            let mut m = nalgebra::Matrix2::<f64>::zeros();
            for &j in nb.of(i) {
                let j = j as usize;
                if let Some(aij) = a(i, j) {
                    m += aij * (pos[j] - pos[i]).transpose();
                }
            }
            let m = m * (DIM / ops.lattice.n0);
            if m.determinant() > crate::operators::CORRECTION_MIN_DET {
                if let Some(inv) = m.try_inverse() {
                    *mi = inv;
                }
            }
        });
        let minv = &self.minv;
        // Rows of Ĝ by particle column: (column, vector), merged; and the
        // known part Ĥ_i = Σ_d h_d a_id of each gradient.
        self.g_rows.resize_with(n, Vec::new);
        self.g_rows.truncate(n);
        self.known.clear();
        self.known.resize(n, Vec2::zeros());
        self.g_rows
            .par_iter_mut()
            .zip(self.known.par_iter_mut())
            .enumerate()
            .for_each(|(i, (row, h))| {
                row.clear();
                if kind[i] != Kind::Fluid {
                    return;
                }
                let mut own = Vec2::zeros();
                for &j in nb.of(i) {
                    let j = j as usize;
                    if let Some(aij) = a(i, j) {
                        own += aij;
                        if let Some(c) = column(j) {
                            let gij = minv[j] * aij;
                            row.push((c, gij));
                            if kind[j] == Kind::Dummy {
                                *h += gij * offset(j);
                            }
                        }
                    }
                }
                if let Some(c) = column(i) {
                    row.push((c, minv[i] * own));
                }
                merge_sorted(row, |x, y| *x += y);
                // A zero entry (own = 0 on a symmetric neighbourhood) is no
                // coupling; an isolated particle then has no column and keeps p = 0.
                row.retain(|e| e.1 != Vec2::zeros());
            });
        // Unknowns: the columns that some gradient uses, in particle order.
        self.unknown_of.clear();
        self.unknown_of.resize(n, u32::MAX);
        for row in &self.g_rows {
            for &(c, _) in row {
                self.unknown_of[c as usize] = 0;
            }
        }
        self.particle_of.clear();
        for k in 0..n {
            if self.unknown_of[k] == 0 {
                self.unknown_of[k] = self.particle_of.len() as u32;
                self.particle_of.push(k as u32);
            }
        }
        let m = self.particle_of.len();
        // Columns of Ĝ: for each unknown, the fluid rows that use it, in
        // ascending row order.
        self.g_cols.resize_with(m, Vec::new);
        self.g_cols.truncate(m);
        self.g_cols.iter_mut().for_each(Vec::clear);
        for (i, row) in self.g_rows.iter_mut().enumerate() {
            for e in row.iter_mut() {
                e.0 = self.unknown_of[e.0 as usize];
                self.g_cols[e.0 as usize].push((i as u32, e.1));
            }
        }
        // Row u of ĜᵀĜ: Σ over the rows i using u of g_iu · g_il.
        let (g_rows, g_cols) = (&self.g_rows, &self.g_cols);
        self.rows.resize_with(m, Vec::new);
        self.rows.truncate(m);
        // ε K, K the graph Laplacian of the Laplacian weights among the
        // unknowns, scaled as ĜᵀĜ for smooth fields.
        let stab = stabilisation * 2.0 * ops.lattice.n0 / (DIM * ops.lattice.lambda);
        let unknown_of = &self.unknown_of;
        let particle_of = &self.particle_of;
        self.rows.par_iter_mut().enumerate().for_each(|(u, row)| {
            row.clear();
            SLOTS.with(|slots| {
                let mut slot = slots.borrow_mut();
                if slot.len() < m {
                    slot.resize(m, u32::MAX);
                }
                // Sum into the row in visiting order, each column at the slot
                // of its first contribution (the same bits at any thread count).
                let mut add = |l: u32, v: f64| match slot[l as usize] {
                    u32::MAX => {
                        slot[l as usize] = row.len() as u32;
                        row.push((l, v));
                    }
                    at => row[at as usize].1 += v,
                };
                for &(i, giu) in &g_cols[u] {
                    for &(l, gil) in &g_rows[i as usize] {
                        add(l, giu.dot(&gil));
                    }
                }
                if stab > 0.0 {
                    let k = particle_of[u] as usize;
                    let mut diag = 0.0;
                    for &v in nb.of(k) {
                        let v = v as usize;
                        if unknown_of[v] != u32::MAX {
                            let w = ops.weight_lap((pos[v] - pos[k]).norm());
                            if w > 0.0 {
                                add(unknown_of[v], -stab * w);
                                diag += stab * w;
                            }
                        }
                    }
                    add(u as u32, diag);
                }
                for e in row.iter() {
                    slot[e.0 as usize] = u32::MAX;
                }
            });
            // Columns are unique now: any sort gives the same order.
            row.sort_unstable_by_key(|e| e.0);
        });
        let a_mat = &mut self.matrix;
        a_mat.row_ptr.clear();
        a_mat.row_ptr.push(0);
        a_mat.entries.clear();
        for row in &self.rows {
            a_mat.entries.extend_from_slice(row);
            a_mat.row_ptr.push(a_mat.entries.len());
        }
        let lat = ops.lattice;
        let dt = inp.dt;
        let c = DIM / lat.n0;
        self.gradient_scale = c;
        let a_mat = &self.matrix;
        self.diag.clear();
        self.diag.extend((0..m).map(|u| {
            a_mat
                .row(u)
                .iter()
                .find(|e| e.0 as usize == u)
                .map_or(0.0, |e| e.1)
        }));
        self.dirichlet.clear();
        self.dirichlet.resize(m, 0.0);
        // b_u = (ρ/Δt)(n0/d)² target_u − (ĜᵀĤ)_u.
        let known = &self.known;
        self.rhs.resize(m, 0.0);
        self.rhs.par_iter_mut().enumerate().for_each(|(u, b)| {
            *b = -g_cols[u]
                .iter()
                .map(|&(i, giu)| giu.dot(&known[i as usize]))
                .sum::<f64>();
        });
        // −D u* of each particle, added to its column's unknown.
        let compression = |n: f64| inp.relaxation * (n - lat.n0) / (lat.n0 * dt);
        for (k, &kind_k) in kind.iter().enumerate() {
            let Some(col) = column(k) else { continue };
            let u = self.unknown_of[col as usize];
            if u == u32::MAX {
                continue;
            }
            let mut target = 0.0;
            for &j in nb.of(k) {
                if let Some(akj) = a(k, j as usize) {
                    target -= (inp.vel[j as usize] - inp.vel[k]).dot(&(minv[k] * akj));
                }
            }
            target *= c;
            // The density term at fluid particles only: a wall particle's
            // number density is short wherever the fluid is, by design.
            if col as usize == k && kind_k == Kind::Fluid {
                target += gamma * compression(inp.start_number_density[k]).max(0.0);
            }
            self.rhs[u as usize] += (rho / dt) * target / (c * c);
        }
        // No pinning: a group with a free surface or a wall has no null space
        // to remove, since a constant pressure then moves the particles whose
        // neighbourhood is one-sided. (A sealed, perfectly regular box would
        // leave GᵀG singular; CG then stops with an error.)
        self.pinned.clear();
    }

    /// G p at every fluid particle after a solve of [`Projection::Exact`]:
    /// the operator of that solve, (d/n0)(Ĝ p + Ĥ), written to `out`
    /// (zero for other particles).
    pub fn exact_gradient(&self, out: &mut [Vec2]) {
        let c = self.gradient_scale;
        let (x, rows, known) = (&self.x, &self.g_rows, &self.known);
        out.par_iter_mut().enumerate().for_each(|(i, g)| {
            *g = match rows.get(i) {
                Some(row) if !row.is_empty() || known[i] != Vec2::zeros() => {
                    (row.iter()
                        .map(|&(u, giu)| giu * x[u as usize])
                        .sum::<Vec2>()
                        + known[i])
                        * c
                }
                _ => Vec2::zeros(),
            };
        });
    }

    /// D̃ u = −Gᵀ u at every unknown of the last [`Projection::Exact`]
    /// assembly (a wall's includes its dummies'), for velocities `vel` of
    /// the fluid particles: the divergence that projection drives to zero.
    pub fn exact_divergence(&self, vel: &[Vec2], out: &mut Vec<f64>) {
        let c = self.gradient_scale;
        out.clear();
        out.extend(self.g_cols.iter().map(|col| {
            -c * col
                .iter()
                .map(|&(i, giu)| giu.dot(&vel[i as usize]))
                .sum::<f64>()
        }));
    }

    /// Gives every dummy particle the pressure of its wall particle plus
    /// ρ g Δy (after a solve of [`Projection::Exact`]; no-op otherwise).
    fn extend_to_dummies(&self, pressure: &mut [f64]) {
        for (d, &o) in self.owner.iter().enumerate() {
            if o != u32::MAX {
                pressure[d] = pressure[o as usize] + self.hydrostatic_offset[d];
            }
        }
    }

    /// Pins one particle of every group of unknowns that has no Dirichlet
    /// coupling, so that A stays positive definite.
    fn pin_ungrounded_groups(&mut self) {
        let m = self.unknowns();
        let a = &mut self.matrix;
        self.grounded.clear();
        self.grounded.resize(m, false);
        self.stack.clear();
        // Relative threshold: a coupling below round-off of the diagonal is none.
        for u in 0..m {
            if self.dirichlet[u] > 1e-12 * self.diag[u] {
                self.grounded[u] = true;
                self.stack.push(u as u32);
            }
        }
        flood(a, &mut self.grounded, &mut self.stack);
        self.pinned.clear();
        for u in 0..m {
            if self.grounded[u] {
                continue;
            }
            // Mark u's whole group first, then pin u: identity row and
            // column, p_u = 0.
            self.grounded[u] = true;
            self.stack.push(u as u32);
            flood(a, &mut self.grounded, &mut self.stack);
            self.pinned.push(u as u32);
            for k in a.row_ptr[u]..a.row_ptr[u + 1] {
                let c = a.entries[k].0 as usize;
                if c == u {
                    a.entries[k].1 = 1.0;
                } else {
                    a.entries[k].1 = 0.0;
                    for e in &mut a.entries[a.row_ptr[c]..a.row_ptr[c + 1]] {
                        if e.0 as usize == u {
                            e.1 = 0.0;
                        }
                    }
                }
            }
            self.diag[u] = 1.0;
            self.rhs[u] = 0.0;
        }
    }

    /// Solves A p = b. `pressure` holds the initial guess for each particle
    /// on entry (warm start) and the solution on exit; surface particles get 0.
    pub fn solve(
        &mut self,
        solver: &LinearSolver,
        pressure: &mut [f64],
    ) -> Result<PpeInfo, PpeError> {
        let m = self.unknowns();
        if let Some(u) = self.rhs.iter().position(|b| !b.is_finite()) {
            return Err(PpeError::Breakdown(format!(
                "the source term of particle {} is not finite (coincident particles or a blow-up)",
                self.particle_of[u]
            )));
        }
        if let Some(u) = self.diag.iter().position(|d| !(d.is_finite() && *d > 0.0)) {
            return Err(PpeError::Breakdown(format!(
                "the row of particle {} has diagonal {:e}",
                self.particle_of[u], self.diag[u]
            )));
        }
        self.x.clear();
        self.x
            .extend(self.particle_of.iter().map(|&i| pressure[i as usize]));
        if let Some(u) = self.x.iter().position(|x| !x.is_finite()) {
            return Err(PpeError::Breakdown(format!(
                "the initial pressure of particle {} is not finite",
                self.particle_of[u]
            )));
        }
        for &u in &self.pinned {
            self.x[u as usize] = 0.0;
        }
        let mut info = PpeInfo {
            unknowns: m,
            pinned_groups: self.pinned.len(),
            ..PpeInfo::default()
        };
        if m > 0 {
            match *solver {
                LinearSolver::ConjugateGradient {
                    tolerance,
                    max_iterations,
                    preconditioner,
                } => {
                    let (it, res) = self.pcg(tolerance, max_iterations, preconditioner)?;
                    info.iterations = it;
                    info.residual = res;
                }
                LinearSolver::Cholesky => {
                    self.cholesky()?;
                    info.residual = self.relative_residual();
                }
            }
        }
        pressure.iter_mut().for_each(|p| *p = 0.0);
        for (u, &i) in self.particle_of.iter().enumerate() {
            pressure[i as usize] = self.x[u];
        }
        self.extend_to_dummies(pressure);
        Ok(info)
    }

    /// ‖b − A x‖ / ‖b‖ of the current solution.
    fn relative_residual(&mut self) -> f64 {
        let m = self.unknowns();
        self.q.resize(m, 0.0);
        self.matrix.mul_vec(&self.x, &mut self.q);
        for u in 0..m {
            self.q[u] = self.rhs[u] - self.q[u];
        }
        let bn = dot(&self.rhs, &self.rhs, &mut self.partial).sqrt();
        let rn = dot(&self.q, &self.q, &mut self.partial).sqrt();
        if bn > 0.0 {
            rn / bn
        } else {
            rn
        }
    }

    /// Wall time of the last preconditioner setup (the multigrid hierarchy;
    /// zero for Jacobi), part of the solve time.
    pub fn last_setup_time(&self) -> std::time::Duration {
        self.setup_time
    }

    /// (unknowns, nonzeros) of each multigrid level of the last setup
    /// (empty unless [`Preconditioner::SmoothedAggregation`] was used).
    pub fn multigrid_levels(&self) -> Vec<(usize, usize)> {
        self.amg.shape(&self.matrix)
    }

    /// z = M⁻¹ r for the assembled matrix (sets the preconditioner up
    /// first): for tests of the preconditioner's symmetry.
    pub fn apply_preconditioner(
        &mut self,
        pre: Preconditioner,
        r: &[f64],
        z: &mut [f64],
    ) -> Result<(), PpeError> {
        match pre {
            Preconditioner::Jacobi => {
                for ((zi, ri), di) in z.iter_mut().zip(r).zip(&self.diag) {
                    *zi = ri / di;
                }
            }
            Preconditioner::SmoothedAggregation => {
                self.amg.setup(&self.matrix, &self.diag)?;
                self.amg.apply(&self.matrix, r, z);
            }
        }
        Ok(())
    }

    /// Preconditioned conjugate gradient from the guess in `x`.
    fn pcg(
        &mut self,
        tol: f64,
        max_it: usize,
        pre: Preconditioner,
    ) -> Result<(usize, f64), PpeError> {
        let m = self.unknowns();
        let t = std::time::Instant::now();
        if pre == Preconditioner::SmoothedAggregation {
            self.amg.setup(&self.matrix, &self.diag)?;
        }
        self.setup_time = t.elapsed();
        let (a, b) = (&self.matrix, &self.rhs);
        let (x, r, z, p, q) = (
            &mut self.x,
            &mut self.r,
            &mut self.z,
            &mut self.p,
            &mut self.q,
        );
        for v in [&mut *r, &mut *z, &mut *p, &mut *q] {
            v.clear();
            v.resize(m, 0.0);
        }
        let partial = &mut self.partial;
        let bnorm = dot(b, b, partial).sqrt();
        if bnorm == 0.0 {
            x.iter_mut().for_each(|v| *v = 0.0);
            return Ok((0, 0.0));
        }
        a.mul_vec(x, q);
        r.par_iter_mut()
            .zip(b.par_iter().zip(q.par_iter()))
            .for_each(|(ri, (bi, qi))| *ri = bi - qi);
        let diag = &self.diag;
        let amg = &mut self.amg;
        let mut precondition = |r: &[f64], z: &mut [f64]| match pre {
            Preconditioner::Jacobi => {
                z.par_iter_mut()
                    .zip(r.par_iter().zip(diag.par_iter()))
                    .for_each(|(zi, (ri, di))| *zi = ri / di);
            }
            Preconditioner::SmoothedAggregation => amg.apply(a, r, z),
        };
        precondition(r, z);
        p.copy_from_slice(z);
        let mut rz = dot(r, z, partial);
        let mut res = dot(r, r, partial).sqrt() / bnorm;
        let mut it = 0;
        // Each iteration is three passes over the unknowns for Jacobi
        // (q = A p with p·q; x, r, z with r·r and r·z; p), plus the V-cycle
        // and r·z for multigrid. Partial sums are over fixed blocks of rows,
        // added in order: the same bits at any thread count.
        let pairs = &mut self.partial_pairs;
        while res > tol {
            if it >= max_it {
                return Err(PpeError::NotConverged {
                    iterations: it,
                    residual: res,
                    tolerance: tol,
                });
            }
            q.par_chunks_mut(BLOCK)
                .enumerate()
                .map(|(bk, out)| {
                    let mut s = 0.0;
                    for (k, qi) in out.iter_mut().enumerate() {
                        let i = bk * BLOCK + k;
                        let v = a.row_dot(i, p);
                        *qi = v;
                        s += p[i] * v;
                    }
                    s
                })
                .collect_into_vec(partial);
            let pq: f64 = partial.iter().sum();
            if pq.is_nan() || pq <= 0.0 || !rz.is_finite() {
                return Err(PpeError::Breakdown(format!(
                    "conjugate gradient: p·Ap = {pq:e} at iteration {it} (matrix not positive definite or non-finite input)"
                )));
            }
            let alpha = rz / pq;
            let jacobi = pre == Preconditioner::Jacobi;
            x.par_chunks_mut(BLOCK)
                .zip(r.par_chunks_mut(BLOCK))
                .zip(z.par_chunks_mut(BLOCK))
                .enumerate()
                .map(|(bk, ((xs, rs), zs))| {
                    let (mut rr, mut rzb) = (0.0, 0.0);
                    let o = bk * BLOCK;
                    for k in 0..xs.len() {
                        xs[k] += alpha * p[o + k];
                        let ri = rs[k] - alpha * q[o + k];
                        rs[k] = ri;
                        rr += ri * ri;
                        if jacobi {
                            let zi = ri / diag[o + k];
                            zs[k] = zi;
                            rzb += ri * zi;
                        }
                    }
                    (rr, rzb)
                })
                .collect_into_vec(pairs);
            let rr: f64 = pairs.iter().map(|e| e.0).sum();
            let rz_new = if jacobi {
                pairs.iter().map(|e| e.1).sum()
            } else {
                precondition(r, z);
                dot(r, z, partial)
            };
            let beta = rz_new / rz;
            rz = rz_new;
            p.par_iter_mut()
                .zip(z.par_iter())
                .for_each(|(pi, zi)| *pi = zi + beta * *pi);
            res = rr.sqrt() / bnorm;
            it += 1;
        }
        Ok((it, res))
    }

    /// Sparse Cholesky (faer, sequential so results do not depend on threads).
    fn cholesky(&mut self) -> Result<(), PpeError> {
        use faer::linalg::solvers::Solve;
        use faer::sparse::linalg::solvers::{Llt, SymbolicLlt};
        use faer::sparse::{SparseColMat, Triplet};
        let m = self.unknowns();
        let a = &self.matrix;
        let mut trips = Vec::with_capacity(a.entries.len() / 2 + m);
        for u in 0..m {
            for &(c, v) in a.row(u) {
                let c = c as usize;
                if c == u || (c > u && v != 0.0) {
                    // Row-major upper = column-major lower of the symmetric A.
                    trips.push(Triplet::new(c, u, v));
                }
            }
        }
        let brk = |e: &dyn std::fmt::Debug| PpeError::Breakdown(format!("Cholesky: {e:?}"));
        let mat =
            SparseColMat::<usize, f64>::try_new_from_triplets(m, m, &trips).map_err(|e| brk(&e))?;
        faer::set_global_parallelism(faer::Par::Seq);
        let sym = SymbolicLlt::try_new(mat.symbolic(), faer::Side::Lower).map_err(|e| brk(&e))?;
        let llt = Llt::try_new_with_symbolic(sym, mat.as_ref(), faer::Side::Lower)
            .map_err(|e| brk(&e))?;
        let mut rhs = faer::Mat::<f64>::from_fn(m, 1, |i, _| self.rhs[i]);
        llt.solve_in_place(rhs.as_mut());
        for u in 0..m {
            self.x[u] = rhs[(u, 0)];
        }
        Ok(())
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
        let w = ops.kernel.weight(r2.sqrt(), re);
        if w > 0.0 && r2 > 0.0 {
            s += (vel[j] - vel[i]).dot(&rij) * w / r2;
        }
    }
    s * DIM / ops.lattice.n0
}

thread_local! {
    /// Per-thread map from a column to its place in the row being assembled
    /// (u32::MAX: not yet in it), reset after every row.
    static SLOTS: std::cell::RefCell<Vec<u32>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Sorts `row` by column (stably) and folds entries of equal columns with
/// `add`, in their original order: the same bits at any thread count.
fn merge_sorted<T: Copy>(row: &mut Vec<(u32, T)>, add: impl Fn(&mut T, T)) {
    row.sort_by_key(|e| e.0);
    let mut w = 0;
    for r in 0..row.len() {
        if w > 0 && row[w - 1].0 == row[r].0 {
            let v = row[r].1;
            add(&mut row[w - 1].1, v);
        } else {
            row[w] = row[r];
            w += 1;
        }
    }
    row.truncate(w);
}

/// Marks every unknown connected to one on `stack` through nonzero
/// off-diagonal entries.
fn flood(a: &CsrMatrix, mark: &mut [bool], stack: &mut Vec<u32>) {
    while let Some(u) = stack.pop() {
        let u = u as usize;
        for &(c, v) in a.row(u) {
            let c = c as usize;
            if !mark[c] && v != 0.0 {
                mark[c] = true;
                stack.push(c as u32);
            }
        }
    }
}

/// x·y summed over fixed chunks, then the chunk sums in order: the same
/// bits at any thread count.
fn dot(x: &[f64], y: &[f64], partial: &mut Vec<f64>) -> f64 {
    const CHUNK: usize = 4096;
    x.par_chunks(CHUNK)
        .zip(y.par_chunks(CHUNK))
        .map(|(a, b)| a.iter().zip(b).map(|(u, v)| u * v).sum::<f64>())
        .collect_into_vec(partial);
    partial.iter().sum()
}
