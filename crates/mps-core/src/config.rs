//! Physics and numerics options of the solver: every method choice is an enum.

use crate::kernel::{Kernel, Radii};
use crate::operators::GradientForm;
use crate::ppe::{LinearSolver, Projection, SourceTerm};
use crate::Vec2;
use serde::{Deserialize, Serialize};

/// Kinematic viscosity model (SPEC §1: ν_t ∇²u).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Viscosity {
    /// Inviscid: no viscous term is computed at all.
    #[default]
    None,
    /// Laminar ν, m²/s (water at 20 °C: 1.0e-6).
    Laminar {
        /// ν, m²/s.
        nu: f64,
    },
    /// Laminar ν plus a constant eddy viscosity ν_t, m²/s (the paper's model;
    /// ν_t = 0.002 m²/s for its channel case).
    ConstantEddy {
        /// Laminar ν, m²/s. Default 1.0e-6.
        #[serde(default = "water_nu")]
        nu: f64,
        /// Eddy ν_t, m²/s.
        nu_t: f64,
    },
}

fn water_nu() -> f64 {
    1.0e-6
}

impl Viscosity {
    /// The total kinematic viscosity ν + ν_t, m²/s.
    pub fn total(&self) -> f64 {
        match *self {
            Viscosity::None => 0.0,
            Viscosity::Laminar { nu } => nu,
            Viscosity::ConstantEddy { nu, nu_t } => nu + nu_t,
        }
    }
}

/// Inter-particle collision model (SPEC §3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Collision {
    /// No collision step.
    None,
    /// Fluid particles closer than `distance` l0 that approach each other
    /// exchange momentum with restitution `restitution` (walls are fixed).
    ///
    /// References: Koshizuka, S., Nobe, A. & Oka, Y. (1998), Int. J. Numer.
    /// Meth. Fluids 26, 751–769.
    Koshizuka1998 {
        /// Collision distance, in units of l0. Default 0.5.
        #[serde(default = "default_collision_distance")]
        distance: f64,
        /// Coefficient of restitution, 0–1. Default 0.2.
        #[serde(default = "default_restitution")]
        restitution: f64,
    },
}

impl Default for Collision {
    /// [`Collision::Koshizuka1998`] with distance 0.5 l0 and restitution 0.2.
    fn default() -> Self {
        Collision::Koshizuka1998 {
            distance: default_collision_distance(),
            restitution: default_restitution(),
        }
    }
}

fn default_collision_distance() -> f64 {
    0.5
}
fn default_restitution() -> f64 {
    0.2
}

impl Collision {
    /// (distance in l0, restitution), or None when disabled.
    pub fn parameters(&self) -> Option<(f64, f64)> {
        match *self {
            Collision::None => None,
            Collision::Koshizuka1998 {
                distance,
                restitution,
            } => Some((distance, restitution)),
        }
    }
}

/// How Δt is chosen (SPEC §3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum TimeStep {
    /// Δt = min(Cr l0 / V_max, max_dt, c l0² / ν), V_max the fastest fluid
    /// particle at the start of the step.
    Adaptive {
        /// Target Courant number Cr = Δt V_max / l0. Default 0.1.
        #[serde(default = "default_courant")]
        courant: f64,
        /// Upper bound of Δt, s (used while the fluid is at rest).
        max_dt: f64,
        /// Viscous coefficient c of Δt ≤ c l0² / ν. Default 0.125.
        #[serde(default = "default_viscous_number")]
        viscous_number: f64,
    },
    /// A constant Δt, s; the step fails when the Courant number of the new
    /// velocities exceeds `max_courant`.
    Fixed {
        /// Δt, s.
        dt: f64,
        /// Courant number at which the run stops with an error. Default 0.5.
        #[serde(default = "default_max_courant")]
        max_courant: f64,
    },
}

fn default_courant() -> f64 {
    0.1
}
fn default_viscous_number() -> f64 {
    0.125
}
fn default_max_courant() -> f64 {
    0.5
}

/// Options of the pressure solve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PpeOptions {
    /// Right-hand side. Default [`SourceTerm::NumberDensity`] (SPEC §3).
    #[serde(default)]
    pub source: SourceTerm,
    /// Linear solver. Default CG preconditioned by smoothed-aggregation
    /// multigrid, tolerance 1e-8.
    #[serde(default)]
    pub solver: LinearSolver,
    /// Set negative pressures to zero after the solve (the usual MPS
    /// choice: negative pressure pulls particles into clumps). Default true.
    #[serde(default = "yes")]
    pub clamp_negative: bool,
    /// Relaxation factor applied to the density term of the source,
    /// dimensionless, in (0, 1]; 1 is SPEC §3 as written. Default 1.
    #[serde(default = "one")]
    pub relaxation: f64,
    /// Artificial compressibility α, Pa⁻¹ (Ikeda et al. 2001): the PPE
    /// becomes ∇²p − (ρ/Δt²) α p = S. Default 0.
    #[serde(default)]
    pub compressibility: f64,
    /// Approximate (SPEC §3) or exact projection. Default approximate. The
    /// exact one needs the mixed source, `clamp_negative = false`, no
    /// compressibility and no gradient correction; it does not use
    /// [`SolverConfig::gradient`].
    #[serde(default)]
    pub projection: Projection,
}

fn one() -> f64 {
    1.0
}

impl Default for PpeOptions {
    /// The same values as the serde defaults: SPEC §3's source, multigrid-PCG
    /// at 1e-8, negative pressures clamped, relaxation 1, no compressibility.
    fn default() -> Self {
        Self {
            source: SourceTerm::default(),
            solver: LinearSolver::default(),
            clamp_negative: true,
            relaxation: 1.0,
            compressibility: 0.0,
            projection: Projection::Approximate,
        }
    }
}

fn yes() -> bool {
    true
}

/// An axis-aligned box, m: a fluid particle outside it stops the run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bounds {
    /// Lower-left corner (x, y), m.
    pub min: [f64; 2],
    /// Upper-right corner (x, y), m.
    pub max: [f64; 2],
}

impl Bounds {
    /// Whether `p` is inside (boundary included).
    pub fn contains(&self, p: &Vec2) -> bool {
        p.x >= self.min[0] && p.x <= self.max[0] && p.y >= self.min[1] && p.y <= self.max[1]
    }
}

/// The inner faces of a rectangular tank's wall rows (x = `left`, x =
/// `right`, y = `bed`, m), which fluid particles may not cross.
///
/// Wall particles sit l0 apart, so a fast particle can slip between two of
/// them, and once behind the wall row the wall pressure pushes it further
/// out. This applies the collision rule of [`Collision::Koshizuka1998`] to
/// the continuous face as well: a fluid particle closer than `distance` l0
/// to a face and moving towards it has its normal velocity reversed with
/// `restitution`, and one found behind the face is put back at `distance`.
/// Each such correction is counted in the step record (`wall_contacts`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TankWalls {
    /// x of the left wall row, m.
    pub left: f64,
    /// x of the right wall row, m.
    pub right: f64,
    /// y of the bed's wall row, m.
    pub bed: f64,
    /// Contact distance, in units of l0. Default 0.5 (as the collision model).
    #[serde(default = "default_collision_distance")]
    pub distance: f64,
    /// Coefficient of restitution, 0–1. Default 0.2 (as the collision model).
    #[serde(default = "default_restitution")]
    pub restitution: f64,
}

impl TankWalls {
    /// Faces at `left`, `right` and `bed` with the collision model's defaults.
    pub fn new(left: f64, right: f64, bed: f64) -> Self {
        Self {
            left,
            right,
            bed,
            distance: default_collision_distance(),
            restitution: default_restitution(),
        }
    }
}

/// Everything the time step needs besides the particles.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SolverConfig {
    /// Initial particle spacing l0, m.
    pub l0: f64,
    /// Fluid density ρ, kg/m³.
    pub density: f64,
    /// Gravity g, m/s², acting in −y.
    pub gravity: f64,
    /// Weight function.
    pub kernel: Kernel,
    /// Radii of influence in units of l0.
    pub radii: Radii,
    /// Viscosity model.
    pub viscosity: Viscosity,
    /// Free-surface threshold β: n* < β n0 is surface. Default 0.97.
    pub surface_beta: f64,
    /// Collision model.
    pub collision: Collision,
    /// Time-step rule.
    pub time_step: TimeStep,
    /// Pressure solve.
    pub ppe: PpeOptions,
    /// Pressure-gradient form (default: minimum-value, SPEC §2).
    pub gradient: GradientForm,
    /// Multiply the pressure gradient by the inverse moment matrix, so that
    /// it is exact for linear fields at the free surface too (Khayyer &
    /// Gotoh 2011). Default false (SPEC §2 as written).
    #[serde(default)]
    pub gradient_correction: bool,
    /// Fluid particles must stay inside; None disables the check.
    pub bounds: Option<Bounds>,
    /// Tank faces that fluid may not cross; None: only the wall particles
    /// keep the fluid in. Default None.
    #[serde(default)]
    pub walls: Option<TankWalls>,
    /// Neighbour-list skin, in units of l0: lists are rebuilt once a particle
    /// has moved half of it. Default 0.2.
    pub skin: f64,
}

impl SolverConfig {
    /// Defaults for spacing `l0` (m) and a maximum time step `max_dt` (s):
    /// water (ρ = 1000 kg/m³, g = 9.81 m/s²), quartic spline, r_e = 3.1 l0,
    /// inviscid, β = 0.97, Koshizuka (1998) collision, Cr = 0.1, multigrid-PCG.
    pub fn water(l0: f64, max_dt: f64) -> Self {
        Self {
            l0,
            density: 1000.0,
            gravity: 9.81,
            kernel: Kernel::QuarticSpline,
            radii: Radii::default(),
            viscosity: Viscosity::None,
            surface_beta: 0.97,
            collision: Collision::default(),
            time_step: TimeStep::Adaptive {
                courant: default_courant(),
                max_dt,
                viscous_number: default_viscous_number(),
            },
            ppe: PpeOptions::default(),
            gradient: GradientForm::MinimumValue,
            gradient_correction: false,
            bounds: None,
            walls: None,
            skin: 0.2,
        }
    }

    /// Checks every value; the message names the field and what to change.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let positive = |name: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(ConfigError::new(
                    name,
                    format!("must be finite and > 0, got {v}"),
                ))
            }
        };
        positive("particle spacing l0", self.l0)?;
        positive("density", self.density)?;
        if !(self.gravity.is_finite() && self.gravity >= 0.0) {
            return Err(ConfigError::new(
                "gravity",
                format!("must be finite and >= 0, got {}", self.gravity),
            ));
        }
        for (name, v) in [
            ("radii.number_density", self.radii.number_density),
            ("radii.laplacian", self.radii.laplacian),
        ] {
            if !(v.is_finite() && v > 1.0) {
                return Err(ConfigError::new(
                    name,
                    format!("must exceed 1 (in units of l0) so a particle has neighbours, got {v}"),
                ));
            }
        }
        if !(self.surface_beta.is_finite() && (0.0..1.0).contains(&self.surface_beta)) {
            return Err(ConfigError::new(
                "surface_beta",
                format!("must be in [0, 1), got {}", self.surface_beta),
            ));
        }
        if self.viscosity.total() < 0.0 || !self.viscosity.total().is_finite() {
            return Err(ConfigError::new(
                "viscosity",
                "ν and ν_t must be finite and >= 0".into(),
            ));
        }
        if let Some((d, e)) = self.collision.parameters() {
            if !(d > 0.0 && d < 1.0) {
                return Err(ConfigError::new(
                    "collision.distance",
                    format!("must be in (0, 1) l0, got {d}"),
                ));
            }
            if !(0.0..=1.0).contains(&e) {
                return Err(ConfigError::new(
                    "collision.restitution",
                    format!("must be in [0, 1], got {e}"),
                ));
            }
        }
        match self.time_step {
            TimeStep::Adaptive {
                courant,
                max_dt,
                viscous_number,
            } => {
                positive("time_step.courant", courant)?;
                positive("time_step.max_dt", max_dt)?;
                positive("time_step.viscous_number", viscous_number)?;
            }
            TimeStep::Fixed { dt, max_courant } => {
                positive("time_step.dt", dt)?;
                positive("time_step.max_courant", max_courant)?;
            }
        }
        if let LinearSolver::ConjugateGradient {
            tolerance,
            max_iterations,
            ..
        } = self.ppe.solver
        {
            if !(tolerance > 0.0 && tolerance < 1.0) {
                return Err(ConfigError::new(
                    "ppe.solver.tolerance",
                    format!("must be in (0, 1), got {tolerance}"),
                ));
            }
            if max_iterations == 0 {
                return Err(ConfigError::new(
                    "ppe.solver.max_iterations",
                    "must be >= 1".into(),
                ));
            }
        }
        if !(self.ppe.relaxation > 0.0 && self.ppe.relaxation <= 1.0) {
            return Err(ConfigError::new(
                "ppe.relaxation",
                format!("must be in (0, 1], got {}", self.ppe.relaxation),
            ));
        }
        if !(self.ppe.compressibility.is_finite() && self.ppe.compressibility >= 0.0) {
            return Err(ConfigError::new(
                "ppe.compressibility",
                format!(
                    "must be finite and >= 0 Pa⁻¹, got {}",
                    self.ppe.compressibility
                ),
            ));
        }
        if let SourceTerm::Mixed { gamma } = self.ppe.source {
            if !(gamma.is_finite() && gamma >= 0.0) {
                return Err(ConfigError::new(
                    "ppe.source.gamma",
                    format!("must be finite and >= 0, got {gamma}"),
                ));
            }
        }
        if let Projection::Exact { stabilisation } = self.ppe.projection {
            if !(stabilisation > 0.0 && stabilisation <= 1.0) {
                return Err(ConfigError::new(
                    "ppe.projection.stabilisation",
                    format!("must be in (0, 1], got {stabilisation}; 0.05 is the default"),
                ));
            }
            let needs = |field: &'static str, what: &str| {
                Err(ConfigError::new(
                    field,
                    format!("the exact projection needs {what}"),
                ))
            };
            if !matches!(self.ppe.source, SourceTerm::Mixed { .. }) {
                return needs(
                    "ppe.source",
                    "the divergence source: set ppe.source = { kind = \"mixed\", gamma = 0.2 }",
                );
            }
            if self.ppe.clamp_negative {
                return needs(
                    "ppe.clamp_negative",
                    "negative pressures kept (a clamp undoes the projection): set it to false",
                );
            }
            if self.gradient_correction {
                return needs(
                    "gradient_correction",
                    "the uncorrected symmetric gradient (the adjoint of the divergence): set it to false",
                );
            }
            if self.ppe.compressibility != 0.0 {
                return needs("ppe.compressibility", "compressibility = 0");
            }
        }
        if let Some(w) = self.walls {
            if !(w.left.is_finite() && w.right.is_finite() && w.bed.is_finite() && w.left < w.right)
            {
                return Err(ConfigError::new(
                    "walls",
                    format!(
                        "need finite faces with left < right, got left {} m, right {} m, bed {} m",
                        w.left, w.right, w.bed
                    ),
                ));
            }
            if !(w.distance.is_finite() && w.distance > 0.0 && w.distance < 1.0) {
                return Err(ConfigError::new(
                    "walls.distance",
                    format!("must be in (0, 1) (units of l0), got {}", w.distance),
                ));
            }
            if !(0.0..=1.0).contains(&w.restitution) {
                return Err(ConfigError::new(
                    "walls.restitution",
                    format!("must be in [0, 1], got {}", w.restitution),
                ));
            }
        }
        if !(self.skin.is_finite() && self.skin >= 0.0) {
            return Err(ConfigError::new(
                "skin",
                format!("must be finite and >= 0, got {}", self.skin),
            ));
        }
        Ok(())
    }
}

/// An invalid solver option.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid solver option `{field}`: {message}")]
pub struct ConfigError {
    /// The option.
    pub field: &'static str,
    /// What is wrong and what to change.
    pub message: String,
}

impl ConfigError {
    fn new(field: &'static str, message: String) -> Self {
        Self { field, message }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ppe_defaults_agree_between_rust_and_toml() {
        let from_toml: PpeOptions = toml_like_empty();
        assert_eq!(PpeOptions::default(), from_toml);
    }

    #[test]
    fn exact_projection_refuses_what_would_undo_it() {
        let mut cfg = SolverConfig::water(0.01, 1e-3);
        cfg.ppe.projection = Projection::exact();
        let field = |cfg: &SolverConfig| cfg.validate().map_err(|e| e.field);
        assert_eq!(field(&cfg), Err("ppe.source"));
        cfg.ppe.source = SourceTerm::Mixed { gamma: 0.2 };
        assert_eq!(field(&cfg), Err("ppe.clamp_negative"));
        cfg.ppe.clamp_negative = false;
        assert_eq!(field(&cfg), Ok(()));
        cfg.gradient_correction = true;
        assert_eq!(field(&cfg), Err("gradient_correction"));
        cfg.gradient_correction = false;
        cfg.ppe.projection = Projection::Exact { stabilisation: 0.0 };
        assert_eq!(field(&cfg), Err("ppe.projection.stabilisation"));
    }

    /// Deserialises an empty table through serde's defaults.
    fn toml_like_empty() -> PpeOptions {
        serde::Deserialize::deserialize(serde::de::value::MapDeserializer::<
            std::iter::Empty<(String, String)>,
            serde::de::value::Error,
        >::new(std::iter::empty()))
        .expect("an empty table takes every default")
    }
}
