//! Options of the pressure solve (`docs/method.md` §3.3, §4, §5): the
//! source, the projection, the linear solver, and their checks.

use super::ConfigError;
use serde::{Deserialize, Serialize};

/// The right-hand side S of the PPE.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum SourceTerm {
    /// S = −(ρ / Δt²)(n* − n0) / n0 (`docs/method.md` §3.3; Koshizuka & Oka
    /// 1996): the paper's.
    NumberDensity,
    /// S = (ρ / Δt) ∇·u* − γ (ρ / Δt²)(n^k − n0) / n0: the velocity
    /// divergence at r*, plus a weighted density term with the number
    /// density n^k at the start of the step that corrects the drift of n.
    ///
    /// References: Tanaka, M. & Masunaga, T. (2010), J. Comput. Phys. 229;
    /// Kondo, M. & Koshizuka, S. (2011), Int. J. Numer. Meth. Fluids 65.
    Mixed {
        /// γ, dimensionless, typically 0.01–0.05.
        gamma: f64,
    },
}

/// Which operator the pressure solve inverts, and where p = 0 is imposed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Projection {
    /// Method §3.3: the MPS Laplacian of §2.4, p = 0 on the particles flagged
    /// as free surface, and the gradient form of
    /// [`crate::config::Method::gradient`] in the correction. The Laplacian is
    /// not the divergence of that gradient, so the projection is approximate,
    /// and a lattice of still water is not at rest in it: its top rows fall
    /// (reports/still_water.md). The paper's.
    Approximate,
    /// The divergence D of §2.4 (method §4.1), corrected to be exact for linear
    /// velocity fields, and its negative adjoint G = −Dᵀ:
    ///
    /// ```text
    ///   (D u)_i = (d/n0) Σ_j (u_j − u_i)·M_i⁻¹ a_ij,   a_ij = r_ij w_ij / |r_ij|²
    ///   (G p)_i = (d/n0) Σ_j (p_i M_i⁻¹ + p_j M_j⁻¹) a_ij
    /// ```
    ///
    /// M_i = (d/n0) Σ_j a_ij r_ijᵀ the moment matrix of a fluid particle (the
    /// identity on the full lattice, where this is the plain divergence and
    /// [`crate::GradientForm::Symmetric`]; the identity for walls and dummies
    /// and where M_i is nearly singular). The PPE is GᵀG p = b for every
    /// fluid particle and every wall particle within reach of the fluid, G is
    /// the correction, and the correction is then the least-squares
    /// (orthogonal) projection of u* in the particle-mass inner product, which
    /// never adds kinetic energy. Without M_i⁻¹, D of a divergence-free linear
    /// field is not zero on the one-sided neighbourhood of the free surface,
    /// and the projection takes energy out of a moving wave at every step.
    ///
    /// - Free surface: no fluid particle is flagged. In G a missing neighbour acts
    ///   as one with p_j = −p_i, so p = 0 holds half a spacing beyond the
    ///   outermost particles, where the surface is.
    /// - Walls: D u = 0 at a wet wall particle (n* ≥ β n0) keeps the fluid
    ///   out; each of its dummies takes its pressure plus ρ g Δy, so a
    ///   hydrostatic field is whole next to the walls. Dry wall particles
    ///   (above or at the waterline) and their dummies have p = 0.
    /// - Source: the divergence of u*, and γ ρ max(0, n^k − n0)/(n0 Δt²) of
    ///   [`SourceTerm::Mixed`] at the fluid particles, which pushes
    ///   compressed particles apart but never pulls the surface in.
    /// - `stabilisation` ε adds ε K, K the graph Laplacian of the Laplacian
    ///   weights, scaled as GᵀG: G has near-null modes that alternate from
    ///   one particle row or column to the next, and without ε K they grow as
    ///   the particles move (in still water, from round-off to 0.5 J/m
    ///   within 0.4 s). The correction then leaves a divergence of order
    ///   ε K p instead of 0 (tests/ppe.rs measures it), and still removes
    ///   energy: with q = (Δt/ρ) p, ‖u‖² falls by ‖G q‖² + 2 qᵀ(ε K) q.
    ///
    /// Negative pressures are kept (`clamp_negative` must be false): a clamp
    /// would undo the projection. A has the wider stencil of neighbours of
    /// neighbours (radius 2 r_e); a step costs 1.6–2.8 times one of
    /// [`Projection::Approximate`] in moving scenes and about 4 times in
    /// still water (reports/still_water.md, reports/performance.md).
    ///
    /// References: Cummins, S. J. & Rudman, M. (1999), J. Comput. Phys. 152,
    /// 584–607 (exact and approximate projections for particle methods).
    Exact {
        /// ε, dimensionless, in (0, 1]. Default 0.05.
        #[serde(default = "default_stabilisation")]
        stabilisation: f64,
        /// The number density the compression-only term measures a
        /// compression from (method §4.4). Default `"initial_and_shifts"`.
        #[serde(default)]
        density_reference: DensityReference,
        /// Rate, 1/s, at which the shifts' part of the
        /// `"initial_and_shifts"` reference decays back to the start's
        /// (method §4.4): bounds how far the reference can wander. 0 never.
        /// Unset: [`DEFAULT_REFERENCE_RELAXATION`] with that reference, 0
        /// with the others ([`Projection::reference_relaxation`]); a
        /// resolved scene writes the rate out.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        reference_relaxation: Option<f64>,
        /// Which excess over that reference the term expands (method §4.4).
        /// Default each particle's own.
        #[serde(default)]
        density_excess: DensityExcess,
        /// The operator of the stabilisation term (method §4.5). Default
        /// the graph Laplacian.
        #[serde(default)]
        stabilisation_operator: StabilisationOperator,
    },
}

/// The operator of the exact projection's stabilisation term (method §4.5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum StabilisationOperator {
    /// ε L, L the graph Laplacian of the Laplacian weights among the
    /// unknowns, scaled like GᵀG for smooth fields. On a one-sided
    /// neighbourhood (the surface rows, the bed's wall row) L of a linear
    /// pressure field is not zero.
    #[default]
    Laplacian,
    /// ε s n0 RᵀR, (R p)_u = p_u minus the weighted least-squares linear fit
    /// of its neighbours' pressures, at r_u: zero for every linear pressure
    /// field, one-sided neighbourhoods included.
    LinearResidual,
}

/// The excess of number density the exact projection's compression-only
/// term (method §4.4) answers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DensityExcess {
    /// Each particle's own n^k − reference.
    #[default]
    Particle,
    /// The kernel-weighted mean of the excess over the particle and its
    /// fluid neighbours with full support. Shifting moves particles by a
    /// fraction of a spacing and leaves the number density a little higher
    /// here and lower there; expanding every local excess (and never
    /// contracting) turns that into volume. The mean sees the drift of
    /// the whole neighbourhood, not the particle-scale rearrangement.
    Smoothed,
}

/// What the exact projection's compression-only density term (method §4.4)
/// counts as compressed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DensityReference {
    /// n^k > n0, the lattice's number density.
    Lattice,
    /// n^k > max(n0, n_i(0)), n_i(0) the particle's number density at the
    /// start of the run: a start that is denser than the lattice in places
    /// (columns of rounded row counts, method §6) is not expanded into a
    /// wave taller than the one it describes.
    Initial,
    /// As [`DensityReference::Initial`], plus every change of the
    /// particle's number density that shifting (method §3.8) made: a shift
    /// only moves the points the fields are sampled at, so the density it
    /// leaves is not a compression to answer. The default: the one of the
    /// three that holds the solitary wave's height within 0.5 % at every
    /// spacing tried (method §7.7).
    #[default]
    InitialAndShifts,
}

fn default_stabilisation() -> f64 {
    0.05
}

/// The rate, 1/s, at which the `"initial_and_shifts"` reference relaxes
/// unless set (method §4.4). Chosen over 0 and 1/s on the figures of §7.7:
/// the only one of the three whose wave height has an observed order.
pub const DEFAULT_REFERENCE_RELAXATION: f64 = 4.0;

impl Projection {
    /// [`Projection::Exact`] with the default ε.
    pub fn exact() -> Self {
        Projection::Exact {
            stabilisation: default_stabilisation(),
            density_reference: DensityReference::default(),
            reference_relaxation: None,
            density_excess: DensityExcess::default(),
            stabilisation_operator: StabilisationOperator::default(),
        }
    }

    /// The rate, 1/s, at which the shifts' part of the density reference
    /// relaxes (method §4.4): the set one, else
    /// [`DEFAULT_REFERENCE_RELAXATION`] with `"initial_and_shifts"`; 0 for
    /// the approximate projection and the other references.
    pub fn reference_relaxation(&self) -> f64 {
        match *self {
            Projection::Exact {
                reference_relaxation: Some(rate),
                ..
            } => rate,
            Projection::Exact {
                density_reference: DensityReference::InitialAndShifts,
                reference_relaxation: None,
                ..
            } => DEFAULT_REFERENCE_RELAXATION,
            _ => 0.0,
        }
    }

    /// The projection with its relaxation rate written out, as a run
    /// records it.
    pub fn resolved(mut self) -> Self {
        let rate = self.reference_relaxation();
        if let Projection::Exact {
            reference_relaxation,
            ..
        } = &mut self
        {
            *reference_relaxation = Some(rate);
        }
        self
    }
}

/// The preconditioner of the conjugate-gradient solver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Preconditioner {
    /// Diagonal scaling. Iterations grow like N^0.5 (reports/performance.md).
    Jacobi,
    /// One V(1,1) cycle of smoothed-aggregation algebraic multigrid
    /// (Vaněk, Mandel & Brezina 1996), rebuilt for every solve; see
    /// `linsolve/amg.rs`. Iterations stay about flat as N grows. The default: faster
    /// than Jacobi from 2 k particles up (reports/performance.md).
    #[default]
    SmoothedAggregation,
}

/// The linear solver of the PPE.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum LinearSolver {
    /// Preconditioned conjugate gradient, warm-started from the previous
    /// pressure; converged when ‖b − A p‖ ≤ tolerance ‖b‖.
    ConjugateGradient {
        /// Relative residual tolerance. Default 1e-8.
        #[serde(default = "default_tolerance")]
        tolerance: f64,
        /// Iteration cap; reaching it is a [`crate::ppe::PpeError::NotConverged`]. Default 10 000.
        #[serde(default = "default_max_iterations")]
        max_iterations: usize,
        /// Default smoothed aggregation.
        #[serde(default)]
        preconditioner: Preconditioner,
        /// The multigrid hierarchy is built from one solve's matrix and used
        /// by this many solves in all, its unknowns followed by particle
        /// (method §5); CG still solves each step's own matrix to
        /// `tolerance`. 1 rebuilds it for every solve. Default
        /// [`DEFAULT_MULTIGRID_REUSE`]. A checkpoint holds the kept
        /// hierarchy, so a resumed run repeats the unbroken run's bits.
        #[serde(default = "default_multigrid_reuse")]
        multigrid_reuse: usize,
    },
    /// Sparse Cholesky factorisation (faer), exact up to round-off.
    Cholesky,
}

fn default_tolerance() -> f64 {
    1e-8
}
fn default_max_iterations() -> usize {
    10_000
}
/// Solves per build of the multigrid hierarchy by default
/// (`multigrid_reuse`): on the dam break of reports/performance.md, 8 took
/// the setup's share of a step from 18 % to 9 % at the same iterations per
/// solve; 16 and 32 saved little more (9 % and 8 %) for 4–9 % more
/// iterations (docs/method.md §5).
pub const DEFAULT_MULTIGRID_REUSE: usize = 8;

fn default_multigrid_reuse() -> usize {
    DEFAULT_MULTIGRID_REUSE
}

impl Default for LinearSolver {
    fn default() -> Self {
        LinearSolver::ConjugateGradient {
            tolerance: default_tolerance(),
            max_iterations: default_max_iterations(),
            preconditioner: Preconditioner::SmoothedAggregation,
            multigrid_reuse: default_multigrid_reuse(),
        }
    }
}

impl SourceTerm {
    /// Checks γ of the mixed source.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if let SourceTerm::Mixed { gamma } = *self {
            if !(gamma.is_finite() && gamma >= 0.0) {
                return Err(ConfigError::new(
                    "gamma",
                    format!("must be finite and >= 0, got {gamma}"),
                ));
            }
        }
        Ok(())
    }
}

impl Projection {
    /// Checks ε and the reference's relaxation of the exact projection.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let Projection::Exact {
            stabilisation,
            density_reference,
            reference_relaxation,
            ..
        } = *self
        else {
            return Ok(());
        };
        if !(stabilisation > 0.0 && stabilisation <= 1.0) {
            return Err(ConfigError::new(
                "stabilisation",
                format!("must be in (0, 1], got {stabilisation}; 0.05 is the default"),
            ));
        }
        let Some(rate) = reference_relaxation else {
            return Ok(());
        };
        if !(rate.is_finite() && rate >= 0.0) {
            return Err(ConfigError::new(
                "reference_relaxation",
                format!("must be finite and >= 0 (1/s), got {rate}"),
            ));
        }
        if rate > 0.0 && density_reference != DensityReference::InitialAndShifts {
            return Err(ConfigError::new(
                "reference_relaxation",
                format!(
                    "relaxes the shifts' part of the \"initial_and_shifts\" reference; \
                     with density_reference = \"{}\" leave it unset or set it to 0",
                    format!("{density_reference:?}").to_lowercase()
                ),
            ));
        }
        Ok(())
    }
}

impl LinearSolver {
    /// Checks the tolerance, iteration cap and multigrid reuse of CG.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if let LinearSolver::ConjugateGradient {
            tolerance,
            max_iterations,
            multigrid_reuse,
            ..
        } = *self
        {
            if multigrid_reuse == 0 {
                return Err(ConfigError::new(
                    "multigrid_reuse",
                    "must be >= 1 (1 rebuilds the hierarchy for every solve)".into(),
                ));
            }
            if !(tolerance > 0.0 && tolerance < 1.0) {
                return Err(ConfigError::new(
                    "tolerance",
                    format!("must be in (0, 1), got {tolerance}"),
                ));
            }
            if max_iterations == 0 {
                return Err(ConfigError::new("max_iterations", "must be >= 1".into()));
            }
        }
        Ok(())
    }
}

/// Options of the pressure solve. A field left out of the `ppe` table takes
/// its value from [`PpeOptions::default`], the consistent scheme's
/// (method §7.7); [`PpeOptions::paper`] is the paper's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PpeOptions {
    /// Right-hand side. Default the mixed source with γ = 0.2 (method §4.4).
    pub source: SourceTerm,
    /// Linear solver. Default CG preconditioned by smoothed-aggregation
    /// multigrid, tolerance 1e-8.
    pub solver: LinearSolver,
    /// Set negative pressures to zero after the solve (the usual MPS
    /// choice with the approximate projection: negative pressure pulls
    /// particles into clumps). Default false (the exact projection needs it).
    pub clamp_negative: bool,
    /// Relaxation factor applied to the density term of the source,
    /// dimensionless, in (0, 1]; 1 is method §3.3 as written. Default 1.
    pub relaxation: f64,
    /// Artificial compressibility α, Pa⁻¹ (Ikeda et al. 2001): the PPE
    /// becomes ∇²p − (ρ/Δt²) α p = S. Default 0.
    pub compressibility: f64,
    /// Approximate (method §3) or exact projection (method §4). Default
    /// [`Projection::exact`]. The exact one needs the mixed source,
    /// `clamp_negative = false`, no compressibility and no gradient
    /// correction; it does not use [`crate::config::Method::gradient`].
    pub projection: Projection,
}

impl Default for PpeOptions {
    /// The consistent scheme's solve (method §4, §7.7): the exact projection
    /// with its defaults, the mixed source γ = 0.2, negative pressures
    /// kept, multigrid-PCG at 1e-8, relaxation 1, no compressibility.
    fn default() -> Self {
        Self {
            source: SourceTerm::Mixed { gamma: 0.2 },
            solver: LinearSolver::default(),
            clamp_negative: false,
            relaxation: 1.0,
            compressibility: 0.0,
            projection: Projection::exact(),
        }
    }
}

impl PpeOptions {
    /// The paper's solve (method §3.3): the approximate projection, the
    /// number-density source, negative pressures clamped; the solver as
    /// [`PpeOptions::default`].
    pub fn paper() -> Self {
        Self {
            source: SourceTerm::NumberDensity,
            clamp_negative: true,
            projection: Projection::Approximate,
            ..Self::default()
        }
    }

    /// Checks every option, and that the exact projection gets what it
    /// needs (method §4); field names are relative to the `ppe` table.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.solver.validate().map_err(|e| e.within("solver"))?;
        if !(self.relaxation > 0.0 && self.relaxation <= 1.0) {
            return Err(ConfigError::new(
                "relaxation",
                format!("must be in (0, 1], got {}", self.relaxation),
            ));
        }
        if !(self.compressibility.is_finite() && self.compressibility >= 0.0) {
            return Err(ConfigError::new(
                "compressibility",
                format!("must be finite and >= 0 Pa⁻¹, got {}", self.compressibility),
            ));
        }
        self.source.validate().map_err(|e| e.within("source"))?;
        self.projection
            .validate()
            .map_err(|e| e.within("projection"))?;
        if self.is_exact() {
            if !matches!(self.source, SourceTerm::Mixed { .. }) {
                return Err(exact_needs(
                    "source",
                    "the divergence source: set ppe.source = { kind = \"mixed\", gamma = 0.2 }",
                ));
            }
            if self.clamp_negative {
                return Err(exact_needs(
                    "clamp_negative",
                    "negative pressures kept (a clamp undoes the projection): set it to false",
                ));
            }
            if self.compressibility != 0.0 {
                return Err(exact_needs("compressibility", "compressibility = 0"));
            }
        }
        Ok(())
    }

    /// Whether the projection is [`Projection::Exact`].
    pub fn is_exact(&self) -> bool {
        matches!(self.projection, Projection::Exact { .. })
    }
}

/// The error of an option that the exact projection cannot work with.
pub(super) fn exact_needs(field: &str, what: &str) -> ConfigError {
    ConfigError::new(field, format!("the exact projection needs {what}"))
}
