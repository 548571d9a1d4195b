//! Options of the time step's stages other than the pressure solve
//! (`docs/method.md` §3): viscosity, collision, Δt, the domain box and the
//! tank faces, each with its own check.

use super::{positive, ConfigError};
use crate::Vec2;
use serde::{Deserialize, Serialize};

/// Kinematic viscosity model (`docs/method.md` §1, §3.1: ν_t ∇²u).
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

/// Inter-particle collision model (method §3.5).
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

/// How Δt is chosen (method §3.6).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum TimeStep {
    /// Δt = min(Cr l0 / V_max, max_dt, c l0² / ν), V_max the fastest fluid
    /// particle at the start of the step.
    Adaptive {
        /// Target Courant number Cr = Δt V_max / l0. Default 0.1.
        #[serde(default = "default_courant")]
        courant: f64,
        /// Upper bound of Δt, s (used while the fluid is at rest). None
        /// only in a scene, which derives it (Cr l0 / sqrt(g h_max)); the
        /// solver needs it given.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        max_dt: Option<f64>,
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

impl Viscosity {
    /// Checks that ν and ν_t are finite and >= 0.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let total = self.total();
        if total < 0.0 || !total.is_finite() {
            return Err(ConfigError::new(
                "",
                "ν and ν_t must be finite and >= 0".into(),
            ));
        }
        Ok(())
    }
}

impl Collision {
    /// Checks the distance (in (0, 1) l0) and the restitution (in [0, 1]).
    pub fn validate(&self) -> Result<(), ConfigError> {
        if let Some((d, e)) = self.parameters() {
            if !(d > 0.0 && d < 1.0) {
                return Err(ConfigError::new(
                    "distance",
                    format!("must be in (0, 1) l0, got {d}"),
                ));
            }
            if !(0.0..=1.0).contains(&e) {
                return Err(ConfigError::new(
                    "restitution",
                    format!("must be in [0, 1], got {e}"),
                ));
            }
        }
        Ok(())
    }
}

impl Default for TimeStep {
    /// Adaptive, Cr = 0.1, Δt_max left to the scene, viscous coefficient
    /// 0.125.
    fn default() -> Self {
        TimeStep::Adaptive {
            courant: default_courant(),
            max_dt: None,
            viscous_number: default_viscous_number(),
        }
    }
}

impl TimeStep {
    /// The adaptive rule with the default Cr and viscous coefficient and
    /// Δt ≤ `max_dt` (s).
    pub fn adaptive(max_dt: f64) -> Self {
        TimeStep::Adaptive {
            courant: default_courant(),
            max_dt: Some(max_dt),
            viscous_number: default_viscous_number(),
        }
    }

    /// Checks that every number is finite and > 0, and that the adaptive
    /// rule has its Δt_max.
    pub fn validate(&self) -> Result<(), ConfigError> {
        match *self {
            TimeStep::Adaptive {
                courant,
                max_dt,
                viscous_number,
            } => {
                positive("courant", courant)?;
                let Some(max_dt) = max_dt else {
                    return Err(ConfigError::new(
                        "max_dt",
                        "must be given, s (a scene derives it as Cr l0 / sqrt(g h_max))".into(),
                    ));
                };
                positive("max_dt", max_dt)?;
                positive("viscous_number", viscous_number)
            }
            TimeStep::Fixed { dt, max_courant } => {
                positive("dt", dt)?;
                positive("max_courant", max_courant)
            }
        }
    }
}

impl Bounds {
    /// Checks that the corners are finite and `min` < `max`.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let ok = (0..2).all(|k| {
            self.min[k].is_finite() && self.max[k].is_finite() && self.min[k] < self.max[k]
        });
        if ok {
            Ok(())
        } else {
            Err(ConfigError::new(
                "",
                format!(
                    "need finite corners with min < max, got min {:?} m, max {:?} m",
                    self.min, self.max
                ),
            ))
        }
    }
}

impl TankWalls {
    /// Checks the faces (finite, left < right), the distance (in (0, 1) l0)
    /// and the restitution (in [0, 1]).
    pub fn validate(&self) -> Result<(), ConfigError> {
        let w = self;
        if !(w.left.is_finite() && w.right.is_finite() && w.bed.is_finite() && w.left < w.right) {
            return Err(ConfigError::new(
                "",
                format!(
                    "need finite faces with left < right, got left {} m, right {} m, bed {} m",
                    w.left, w.right, w.bed
                ),
            ));
        }
        if !(w.distance.is_finite() && w.distance > 0.0 && w.distance < 1.0) {
            return Err(ConfigError::new(
                "distance",
                format!("must be in (0, 1) (units of l0), got {}", w.distance),
            ));
        }
        if !(0.0..=1.0).contains(&w.restitution) {
            return Err(ConfigError::new(
                "restitution",
                format!("must be in [0, 1], got {}", w.restitution),
            ));
        }
        Ok(())
    }
}
