//! The wall-force probe (`docs/method.md` §8): the horizontal force of the
//! water on a tank wall, per metre of depth, from the pressures of the
//! wall's own particles, and its maximum over every step.

use mps_core::{Kind, Particles};
use serde::{Deserialize, Serialize};

use super::{Context, Frame, Outputs, Probe, ProbeRecord, ProbeSummary, Recorded, Row};
use crate::output::OutputError;
use crate::scene::{Scene, WallSide};

/// Horizontal force of the water on the wall whose column is x = `wall_x`,
/// N per metre of depth, positive pushing the wall outward:
/// F = Σ p_k l0 over the `Kind::Wall` particles of that column
/// (|x − wall_x| < l0/2) above the bed row (y > l0/2). A wall particle of
/// row k ≥ 1 stands for the face segment ((k − ½) l0, (k + ½) l0) (the
/// midpoint rule, `docs/method.md` §8); the corner particle of row 0
/// belongs to the bed, and dummies carry no solved pressure. The pressures
/// are those the solver left (the approximate projection clamps negatives
/// to 0 by default).
pub fn wall_force(p: &Particles, wall_x: f64, l0: f64) -> f64 {
    (0..p.len())
        .filter(|&i| {
            p.kind[i] == Kind::Wall
                && (p.pos[i].x - wall_x).abs() < 0.5 * l0
                && p.pos[i].y > 0.5 * l0
        })
        .map(|i| p.pressure[i] * l0)
        .sum()
}

/// The hydrostatic force ρ g h² / 2 on a wall (N/m) of water at rest `h`
/// deep: what [`wall_force`] gives exactly for the lattice pressures
/// p = ρ g (h + l0/2 − y) when h is a multiple of l0.
pub fn hydrostatic_force(rho_g: f64, h: f64) -> f64 {
    0.5 * rho_g * h * h
}

/// One row of a wall-force series.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallForceSample {
    /// Time, s.
    pub time: f64,
    /// Force on the wall, N/m.
    pub force: f64,
    /// Largest force of every step so far, N/m.
    pub max_force: f64,
}

impl Row for WallForceSample {
    fn values(&self) -> Vec<f64> {
        vec![self.time, self.force, self.max_force]
    }
}

/// A wall-force probe (`kind = "wall_force"`): the horizontal force of the
/// water on a tank wall ([`wall_force`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallForceSpec {
    /// Probe name (required).
    pub name: String,
    /// Which wall (required): `"left"` or `"right"`.
    pub wall: WallSide,
}

/// The wall-force probe: `NAME.csv` (time, F, max F) and the maximum over
/// every step.
pub(super) struct WallForceProbe {
    name: String,
    wall: WallSide,
    wall_x: f64,
    l0: f64,
    /// ρ g h² / 2 at the still level, N/m.
    hydrostatic: f64,
    series: Recorded<WallForceSample>,
    /// (time, F) of the largest force so far.
    max: Option<(f64, f64)>,
}

impl WallForceProbe {
    /// The probe of `spec` on the wall of `scene`: creates `NAME.csv`.
    pub(super) fn new(
        spec: &WallForceSpec,
        scene: &Scene,
        ctx: &Context,
        out: &mut Outputs<'_>,
    ) -> Result<Self, OutputError> {
        let WallForceSpec { name, wall } = spec;
        let wall_x = scene.wall_x(*wall);
        let side = match wall {
            WallSide::Left => "left",
            WallSide::Right => "right",
        };
        let writer = out.series(
            &format!("{name}.csv"),
            &[
                &ctx.head,
                &format!(
                    "horizontal force of the water on the {side} wall (x = {wall_x} m) per metre of depth, positive outward: sum of p l0 over the wall particles of the column above the bed row (pressures as solved); max_force over every step so far"
                ),
            ],
            &[("time", "s"), ("force", "N/m"), ("max_force", "N/m")],
        )?;
        Ok(Self {
            name: name.to_owned(),
            wall: *wall,
            wall_x,
            l0: ctx.l0,
            hydrostatic: hydrostatic_force(ctx.rho_g, ctx.still_level),
            series: Recorded::new(writer),
            max: None,
        })
    }

    /// The force of the frame, folded into the maximum.
    fn update(&mut self, frame: &Frame<'_>) -> f64 {
        let f = wall_force(frame.particles(), self.wall_x, self.l0);
        if self.max.is_none_or(|m| f > m.1) {
            self.max = Some((frame.time(), f));
        }
        f
    }
}

impl Probe for WallForceProbe {
    fn after_step(
        &mut self,
        frame: &mut Frame<'_>,
        _t0: f64,
        _out: &mut Outputs<'_>,
    ) -> Result<(), OutputError> {
        self.update(frame);
        Ok(())
    }

    fn sample(&mut self, frame: &mut Frame<'_>) -> Result<(), OutputError> {
        let force = self.update(frame);
        let max_force = self.max.map_or(force, |m| m.1);
        self.series.push(WallForceSample {
            time: frame.time(),
            force,
            max_force,
        })
    }

    fn summary(&self) -> ProbeSummary {
        ProbeSummary::WallForce {
            name: self.name.clone(),
            wall: self.wall,
            max_n_per_m: self.max.map(|m| m.1),
            time_of_max: self.max.map(|m| m.0),
            hydrostatic_n_per_m: self.hydrostatic,
            max_over_hydrostatic: self
                .max
                .filter(|_| self.hydrostatic > 0.0)
                .map(|m| m.1 / self.hydrostatic),
            last: self.series.last().map(|s| s.force),
        }
    }

    fn into_record(self: Box<Self>) -> ProbeRecord {
        ProbeRecord::WallForce {
            name: self.name,
            samples: self.series.into_rows(),
        }
    }
}
