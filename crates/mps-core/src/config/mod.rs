//! Physics and numerics options of the solver: every method choice is an
//! enum, every option type checks itself, and [`ValidConfig`] is a
//! [`SolverConfig`] that passed [`SolverConfig::validate`].

pub mod ppe;
pub mod step;

use std::ops::{Deref, DerefMut};

use crate::kernel::{Kernel, Radii};
use crate::operators::GradientForm;
pub use crate::shifting::Shifting;
use serde::{Deserialize, Serialize};

pub use ppe::PpeOptions;
pub use step::{Bounds, Collision, TankWalls, TimeStep, Viscosity};

/// The method choices of a run, apart from the fluid, the spacing and the
/// domain: what a scene's `[numerics]` table chooses (it embeds this struct
/// with `#[serde(flatten)]`). Every field has a default, here and only here:
/// the consistent scheme (`docs/method.md` §7.7). [`Method::paper`] is the
/// paper's scheme, kept for reproducing it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Method {
    /// Weight function. Default `"quartic_spline"` (`docs/method.md` §2.2).
    pub kernel: Kernel,
    /// Radii of influence, in units of l0 (both fields required when the
    /// table is given). Default 3.1 and 3.1.
    pub radii: Radii,
    /// Viscosity model. Default `{ kind = "none" }` (inviscid); the paper's
    /// eddy viscosity is `{ kind = "constant_eddy", nu_t = 0.002 }` (m²/s).
    pub viscosity: Viscosity,
    /// Free-surface threshold β (n* < β n0 is surface), dimensionless.
    /// Default 0.97 (method §3.2).
    pub surface_beta: f64,
    /// Collision model. Default Koshizuka (1998), distance 0.5 l0,
    /// restitution 0.2 (method §3.5).
    pub collision: Collision,
    /// Time-step rule. Default adaptive, Cr = 0.1 (method §3.6), Δt_max
    /// left to the caller (a scene derives it), viscous coefficient 0.125.
    pub time_step: TimeStep,
    /// Pressure solve. Default [`PpeOptions::default`]: the exact
    /// projection (method §4) with the mixed source γ = 0.2, negative
    /// pressures kept, CG preconditioned by smoothed-aggregation multigrid,
    /// tolerance 1e-8.
    pub ppe: PpeOptions,
    /// Pressure-gradient form. Default `"minimum_value"` (method §2.4).
    pub gradient: GradientForm,
    /// Multiply the pressure gradient by the inverse moment matrix, so that
    /// it is exact for linear fields at the free surface too (Khayyer &
    /// Gotoh 2011). Default false (method §3.4 as written).
    pub gradient_correction: bool,
    /// Neighbour-list skin, in units of l0: lists are rebuilt once a particle
    /// has moved half of it. Default 0.2.
    pub skin: f64,
    /// Particle shifting after the correction. Default `{ kind =
    /// "advective" }` with its defaults (method §3.8).
    pub shifting: Shifting,
    /// Project the initial velocity once onto the fields the exact
    /// projection's divergence calls free of divergence, before the first
    /// step (method §6). Default true; needs the exact projection.
    pub initial_projection: bool,
}

impl Default for Method {
    /// The consistent scheme (method §7.7): quartic spline, r_e = 3.1 l0,
    /// inviscid, β = 0.97, Koshizuka (1998) collision, adaptive Δt at
    /// Cr = 0.1 (Δt_max not set), the exact projection of
    /// [`PpeOptions::default`], advective shifting, the initial projection,
    /// skin 0.2 l0.
    fn default() -> Self {
        Self {
            kernel: Kernel::QuarticSpline,
            radii: Radii::default(),
            viscosity: Viscosity::None,
            surface_beta: 0.97,
            collision: Collision::default(),
            time_step: TimeStep::default(),
            ppe: PpeOptions::default(),
            gradient: GradientForm::MinimumValue,
            gradient_correction: false,
            skin: 0.2,
            shifting: Shifting::advective(),
            initial_projection: true,
        }
    }
}

impl Method {
    /// The paper's scheme (method §3): [`Method::default`] with the
    /// approximate projection and its number-density source, negative
    /// pressures clamped ([`PpeOptions::paper`]), no shifting and no initial
    /// projection.
    pub fn paper() -> Self {
        Self::default().with_paper_scheme()
    }

    /// These choices with the paper's pressure solve, no shifting and no
    /// initial projection; the rest (kernel, radii, time step, ...) kept.
    pub fn with_paper_scheme(self) -> Self {
        Self {
            ppe: PpeOptions {
                solver: self.ppe.solver,
                ..PpeOptions::paper()
            },
            shifting: Shifting::None,
            initial_projection: false,
            ..self
        }
    }

    /// These choices with the consistent scheme's pressure solve, shifting
    /// and start, those of [`Method::default`] (`docs/method.md` §7.7): the
    /// exact projection (§4) with the mixed source γ = 0.2 and negative
    /// pressures kept, advective shifting with its defaults (§3.8), and the
    /// initial projection (§6). The rest (kernel, radii, time step, the
    /// linear solver, ...) is kept; a solitary wave's initial-state options
    /// belong to its scene.
    pub fn with_consistent_scheme(self) -> Self {
        let consistent = Self::default();
        Self {
            ppe: PpeOptions {
                solver: self.ppe.solver,
                ..consistent.ppe
            },
            shifting: consistent.shifting,
            initial_projection: consistent.initial_projection,
            ..self
        }
    }

    /// Checks every choice; the field names are those of the `[numerics]`
    /// table (`ppe.solver.tolerance`, ...).
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.radii.validate().map_err(|e| e.within("radii"))?;
        if !(self.surface_beta.is_finite() && (0.0..1.0).contains(&self.surface_beta)) {
            return Err(ConfigError::new(
                "surface_beta",
                format!("must be in [0, 1), got {}", self.surface_beta),
            ));
        }
        self.viscosity
            .validate()
            .map_err(|e| e.within("viscosity"))?;
        self.collision
            .validate()
            .map_err(|e| e.within("collision"))?;
        self.time_step
            .validate()
            .map_err(|e| e.within("time_step"))?;
        self.ppe.validate().map_err(|e| e.within("ppe"))?;
        if self.ppe.is_exact() && self.gradient_correction {
            return Err(ppe::exact_needs(
                "gradient_correction",
                "the uncorrected symmetric gradient (the adjoint of the divergence): set it to false",
            ));
        }
        if self.initial_projection && !self.ppe.is_exact() {
            return Err(ConfigError::new(
                "initial_projection",
                "needs the exact projection (ppe.projection = { kind = \"exact\" }), or set it to false".into(),
            ));
        }
        self.shifting.validate().map_err(|e| e.within("shifting"))?;
        if !(self.skin.is_finite() && self.skin >= 0.0) {
            return Err(ConfigError::new(
                "skin",
                format!("must be finite and >= 0, got {}", self.skin),
            ));
        }
        Ok(())
    }
}

impl Radii {
    /// Checks that both radii exceed 1 l0.
    pub fn validate(&self) -> Result<(), ConfigError> {
        for (name, v) in [
            ("number_density", self.number_density),
            ("laplacian", self.laplacian),
        ] {
            if !(v.is_finite() && v > 1.0) {
                return Err(ConfigError::new(
                    name,
                    format!("must exceed 1 (in units of l0) so a particle has neighbours, got {v}"),
                ));
            }
        }
        Ok(())
    }
}

/// Everything the time step needs besides the particles.
///
/// The method choices are in [`SolverConfig::method`] and read through it as
/// well (`cfg.ppe.solver` is `cfg.method.ppe.solver`: `SolverConfig`
/// dereferences to [`Method`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SolverConfig {
    /// Initial particle spacing l0, m.
    pub l0: f64,
    /// Fluid density ρ, kg/m³.
    pub density: f64,
    /// Gravity g, m/s², acting in −y.
    pub gravity: f64,
    /// Kernel, radii, viscosity, collision, time step, pressure solve, ...
    #[serde(flatten)]
    pub method: Method,
    /// Fluid particles must stay inside; None disables the check.
    pub bounds: Option<Bounds>,
    /// Tank faces that fluid may not cross; None: only the wall particles
    /// keep the fluid in. Default None.
    #[serde(default)]
    pub walls: Option<TankWalls>,
}

impl Deref for SolverConfig {
    type Target = Method;
    fn deref(&self) -> &Method {
        &self.method
    }
}

impl DerefMut for SolverConfig {
    fn deref_mut(&mut self) -> &mut Method {
        &mut self.method
    }
}

impl SolverConfig {
    /// Defaults for spacing `l0` (m) and a maximum time step `max_dt` (s):
    /// water (ρ = 1000 kg/m³, g = 9.81 m/s²) and [`Method::default`] with
    /// Δt ≤ `max_dt`.
    pub fn water(l0: f64, max_dt: f64) -> Self {
        Self {
            l0,
            density: 1000.0,
            gravity: 9.81,
            method: Method {
                time_step: TimeStep::adaptive(max_dt),
                ..Method::default()
            },
            bounds: None,
            walls: None,
        }
    }

    /// Checks every value; the message names the field and what to change.
    /// The options are copied into the [`ValidConfig`] that
    /// [`crate::Simulation::new`] takes without checking them again.
    pub fn validate(&self) -> Result<ValidConfig, ConfigError> {
        positive("l0", self.l0)?;
        positive("density", self.density)?;
        if !(self.gravity.is_finite() && self.gravity >= 0.0) {
            return Err(ConfigError::new(
                "gravity",
                format!("must be finite and >= 0, got {}", self.gravity),
            ));
        }
        self.method.validate()?;
        if let Some(b) = &self.bounds {
            b.validate().map_err(|e| e.within("bounds"))?;
        }
        if let Some(w) = &self.walls {
            w.validate().map_err(|e| e.within("walls"))?;
        }
        Ok(ValidConfig(*self))
    }
}

/// A [`SolverConfig`] that passed [`SolverConfig::validate`], the only way
/// to make one; read it through `Deref`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ValidConfig(SolverConfig);

impl ValidConfig {
    /// The options.
    pub fn into_inner(self) -> SolverConfig {
        self.0
    }
}

impl Deref for ValidConfig {
    type Target = SolverConfig;
    fn deref(&self) -> &SolverConfig {
        &self.0
    }
}

/// Options that [`crate::Simulation::new`] accepts: a [`SolverConfig`],
/// validated on the way in, or a [`ValidConfig`], which is not checked
/// again.
pub trait IntoValidConfig {
    /// The validated options, or the first invalid one.
    fn into_valid(self) -> Result<ValidConfig, ConfigError>;
}

impl IntoValidConfig for SolverConfig {
    fn into_valid(self) -> Result<ValidConfig, ConfigError> {
        self.validate()
    }
}

impl IntoValidConfig for ValidConfig {
    fn into_valid(self) -> Result<ValidConfig, ConfigError> {
        Ok(self)
    }
}

/// An invalid solver option.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid solver option `{field}`: {message}")]
pub struct ConfigError {
    /// The option, as a dotted path (`ppe.solver.tolerance`).
    pub field: String,
    /// What is wrong and what to change.
    pub message: String,
}

impl ConfigError {
    /// An error of `field` (empty: the option itself, named by
    /// [`ConfigError::within`]).
    pub fn new(field: &str, message: String) -> Self {
        Self {
            field: field.to_owned(),
            message,
        }
    }

    /// The same error one table up: `field` becomes `table.field`.
    pub fn within(mut self, table: &str) -> Self {
        self.field = if self.field.is_empty() {
            table.to_owned()
        } else {
            format!("{table}.{}", self.field)
        };
        self
    }
}

/// `Ok` if `v` is finite and > 0, else an error of `name`.
pub(crate) fn positive(name: &str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ConfigError::new(
            name,
            format!("must be finite and > 0, got {v}"),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::ppe::{DensityReference, LinearSolver, Projection, SourceTerm};
    use super::*;

    #[test]
    fn ppe_defaults_agree_between_rust_and_toml() {
        let from_toml: PpeOptions = toml_like_empty();
        assert_eq!(PpeOptions::default(), from_toml);
    }

    #[test]
    fn the_default_is_the_consistent_scheme_and_the_paper_scheme_is_a_choice() {
        let default = Method::default();
        assert_eq!(
            default,
            default.with_paper_scheme().with_consistent_scheme()
        );
        assert!(default.ppe.is_exact() && default.initial_projection);
        assert_ne!(default.shifting, Shifting::None);
        let paper = Method::paper();
        assert!(!paper.ppe.is_exact() && !paper.initial_projection);
        assert_eq!(paper.ppe.source, SourceTerm::NumberDensity);
        assert_eq!(paper.shifting, Shifting::None);
        for method in [default, paper] {
            let cfg = SolverConfig {
                method: Method {
                    time_step: TimeStep::adaptive(1e-3),
                    ..method
                },
                ..SolverConfig::water(0.01, 1e-3)
            };
            assert_eq!(cfg.validate().map(|_| ()).map_err(|e| e.field), Ok(()));
        }
    }

    #[test]
    fn exact_projection_refuses_what_would_undo_it() {
        let mut cfg = SolverConfig::water(0.01, 1e-3);
        cfg.method = cfg.method.with_paper_scheme();
        let field = |cfg: &SolverConfig| cfg.validate().map(|_| ()).map_err(|e| e.field);
        assert_eq!(field(&cfg), Ok(()));
        cfg.ppe.projection = Projection::exact();
        assert_eq!(field(&cfg), Err("ppe.source".into()));
        cfg.ppe.source = SourceTerm::Mixed { gamma: 0.2 };
        assert_eq!(field(&cfg), Err("ppe.clamp_negative".into()));
        cfg.ppe.clamp_negative = false;
        assert_eq!(field(&cfg), Ok(()));
        cfg.gradient_correction = true;
        assert_eq!(field(&cfg), Err("gradient_correction".into()));
        cfg.gradient_correction = false;
        cfg.ppe.projection = Projection::Exact {
            stabilisation: 0.0,
            density_reference: Default::default(),
            reference_relaxation: None,
            density_excess: Default::default(),
            stabilisation_operator: Default::default(),
        };
        assert_eq!(field(&cfg), Err("ppe.projection.stabilisation".into()));
        for (reference, rate) in [
            (DensityReference::InitialAndShifts, -1.0),
            (DensityReference::InitialAndShifts, f64::NAN),
            (DensityReference::Initial, 1.0),
            (DensityReference::Lattice, 1.0),
        ] {
            cfg.ppe.projection = Projection::Exact {
                stabilisation: 0.05,
                density_reference: reference,
                reference_relaxation: Some(rate),
                density_excess: Default::default(),
                stabilisation_operator: Default::default(),
            };
            assert_eq!(
                field(&cfg),
                Err("ppe.projection.reference_relaxation".into()),
                "{reference:?} at {rate} /s"
            );
        }
        // Unset, the rate is the default with the reference that follows
        // the shifts and 0 with the others, which it is not refused with.
        for (reference, rate) in [
            (
                DensityReference::InitialAndShifts,
                ppe::DEFAULT_REFERENCE_RELAXATION,
            ),
            (DensityReference::Initial, 0.0),
            (DensityReference::Lattice, 0.0),
        ] {
            cfg.ppe.projection = Projection::Exact {
                stabilisation: 0.05,
                density_reference: reference,
                reference_relaxation: None,
                density_excess: Default::default(),
                stabilisation_operator: Default::default(),
            };
            assert_eq!(field(&cfg), Ok(()), "{reference:?}");
            assert_eq!(cfg.ppe.projection.reference_relaxation(), rate);
            let resolved = cfg.ppe.projection.resolved();
            assert_eq!(resolved.reference_relaxation(), rate);
            assert!(matches!(
                resolved,
                Projection::Exact {
                    reference_relaxation: Some(_),
                    ..
                }
            ));
        }
    }

    #[test]
    fn a_multigrid_reuse_of_zero_is_refused_by_name() {
        let mut cfg = SolverConfig::water(0.01, 1e-3);
        let field = |cfg: &SolverConfig| cfg.validate().map(|_| ()).map_err(|e| e.field);
        for (reuse, want) in [
            (1, Ok(())),
            (8, Ok(())),
            (0, Err("ppe.solver.multigrid_reuse")),
        ] {
            cfg.ppe.solver = LinearSolver::ConjugateGradient {
                tolerance: 1e-8,
                max_iterations: 100,
                preconditioner: Default::default(),
                multigrid_reuse: reuse,
            };
            assert_eq!(field(&cfg), want.map_err(String::from), "reuse {reuse}");
        }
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
