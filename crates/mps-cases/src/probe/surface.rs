//! The free surface as the probes read it (`docs/method.md` §8.1).
//!
//! The default reading is the **interpolated fluid fraction** of the main
//! body, as the wave gauges of SPH codes do: the kernel-weighted share of a
//! neighbourhood that the main body's fluid particles fill, among the part
//! of it that the walls leave open,
//!
//! φ(x) = F / (1 − S),  F = Σ_fluid V w(|x − x_j|),  S = Σ_wall,dummy V w(|x − x_j|),
//!
//! with V = l0² / ∫w dA (a particle's share of a full neighbourhood) and the
//! quartic spline w of radius [`FRACTION_RADIUS`] l0. φ = 1 inside the
//! water, also next to a wall, and 0 in the air; the surface is where φ
//! crosses [`WET_FRACTION`]. A flat lattice surface, whose top row is at y,
//! reads y + l0/2: the face of the top row's cells, as the bed's face is at
//! l0/2 and a wall's face l0/2 inside its particle column. Droplets and
//! particles thrown up are not part of the main body and do not count.
//!
//! The older reading, [`SurfaceMethod::ParticleTop`], takes the top fluid
//! particle of each lattice column (and, at a wall, the highest particle
//! within a band); one particle decides it.

use mps_core::{Kernel, Kind, Particles, Vec2};
use serde::{Deserialize, Serialize};

use super::body::{surface_profile, SurfacePoint};
use super::grid::CellGrid;
use super::runup::runup;
use super::{Context, Frame};
use crate::scene::WallSide;

/// Radius of the fluid fraction's weight, in units of l0. At 2.5 l0 the
/// lattice sum of the weights is within 0.04 % of its integral wherever the
/// point lies between particles, and a flat lattice surface reads within
/// 0.001 l0 of its cell face; one isolated particle fills at most 0.26 of a
/// neighbourhood, so it alone is never wet.
pub const FRACTION_RADIUS: f64 = 2.5;

/// The fluid fraction at the surface: half of the open neighbourhood.
pub const WET_FRACTION: f64 = 0.5;

/// Points where the walls leave less than this share of the neighbourhood
/// open are inside a wall, never wet.
const MIN_OPEN: f64 = 0.1;

/// Step of the downward search for the first wet point on a line, in l0:
/// finer than the thinnest wet layer (about one spacing).
const SEARCH_STEP: f64 = 0.25;

/// Bisection steps refining the crossing: 2⁻²⁰ of a search step.
const BISECTIONS: usize = 20;

/// How a probe reads the free surface (`surface = "..."` in a probe of
/// the scene file).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SurfaceMethod {
    /// Where the main body's interpolated fluid fraction crosses ½
    /// ([`FluidFraction`]); elevations above the still surface of the
    /// lattice, still level + l0/2. The default.
    #[default]
    FluidFraction,
    /// The top fluid particle of each lattice column of the main body, and
    /// at a wall the highest one within the probe's band; elevations above
    /// the still level of the lattice (the top row's centres).
    ParticleTop,
}

impl SurfaceMethod {
    /// The level elevations are measured from, m: still water reads 0.
    pub fn level(self, ctx: &Context) -> f64 {
        match self {
            SurfaceMethod::FluidFraction => ctx.still_level + 0.5 * ctx.l0,
            SurfaceMethod::ParticleTop => ctx.still_level,
        }
    }

    /// One line for a CSV header: what the elevations are and what they
    /// are measured from.
    pub fn note(self, ctx: &Context) -> String {
        let level = self.level(ctx);
        match self {
            SurfaceMethod::FluidFraction => format!(
                "surface: where the main body's interpolated fluid fraction crosses {WET_FRACTION} (quartic spline, radius {FRACTION_RADIUS} l0); elevations above the lattice's still surface y = {level} m (top row + l0/2)"
            ),
            SurfaceMethod::ParticleTop => format!(
                "surface: top fluid particle of each lattice column of the main body; elevations above the still-water level of the lattice, y = {level} m"
            ),
        }
    }

    /// The profile η(x) of the frame's main body, by increasing x: at the
    /// lattice columns x = i l0 that hold water.
    pub fn profile(self, frame: &mut Frame<'_>) -> Vec<SurfacePoint> {
        let ctx = frame.ctx();
        let level = self.level(ctx);
        match self {
            SurfaceMethod::FluidFraction => {
                let lines = ctx.columns();
                let f = frame.fraction();
                lines
                    .filter_map(|x| f.surface_at(x).map(|y| SurfacePoint { x, eta: y - level }))
                    .collect()
            }
            SurfaceMethod::ParticleTop => {
                let p = frame.particles();
                surface_profile(p, frame.body(), ctx.l0, level)
            }
        }
    }

    /// Elevation of the water at `wall`, m, or None when it is dry there.
    /// The fluid fraction reads it on the wall's inner face; the particle
    /// top within `band` (m) of the wall's particle column.
    pub fn at_wall(self, frame: &mut Frame<'_>, wall: WallSide, band: f64) -> Option<f64> {
        let ctx = frame.ctx();
        let level = self.level(ctx);
        match self {
            SurfaceMethod::FluidFraction => {
                let face = ctx.wall_face(wall);
                frame.fraction().surface_at(face).map(|y| y - level)
            }
            SurfaceMethod::ParticleTop => {
                let p = frame.particles();
                runup(p, frame.body(), ctx.wall_x(wall), band, level)
            }
        }
    }

    /// Elevation of the water on the vertical line `x`, m; on a dry line,
    /// that of the bed (−still level: no water above the bed).
    pub fn at_line(self, frame: &mut Frame<'_>, x: f64) -> f64 {
        let ctx = frame.ctx();
        let level = self.level(ctx);
        let dry = -ctx.still_level;
        match self {
            SurfaceMethod::FluidFraction => frame.fraction().surface_at(x).map(|y| y - level),
            SurfaceMethod::ParticleTop => {
                let p = frame.particles();
                runup(p, frame.body(), x, 0.5 * ctx.l0, level)
            }
        }
        .unwrap_or(dry)
    }
}

/// The interpolated fluid fraction of one state (see the
/// [module docs](self)).
#[derive(Debug, Clone)]
pub struct FluidFraction<'a> {
    pos: &'a [Vec2],
    fluid: CellGrid,
    solid: CellGrid,
    /// Radius of the weight, m.
    radius: f64,
    /// A particle's share of a full neighbourhood per unit weight.
    share: f64,
    /// Particle spacing, m.
    l0: f64,
}

impl<'a> FluidFraction<'a> {
    /// The fluid fraction of the fluid particles `body` of `p` (the main
    /// body) among its wall and dummy particles, at spacing `l0` (m).
    pub fn new(p: &'a Particles, body: &[usize], l0: f64) -> Self {
        let radius = FRACTION_RADIUS * l0;
        let solid: Vec<usize> = (0..p.len()).filter(|&i| p.kind[i] != Kind::Fluid).collect();
        // ∫ w dA of the quartic spline over the disc of radius r: 0.2 π r².
        let share = l0 * l0 / (0.2 * std::f64::consts::PI * radius * radius);
        Self {
            pos: &p.pos,
            fluid: CellGrid::new(&p.pos, body, radius),
            solid: CellGrid::new(&p.pos, &solid, radius),
            radius,
            share,
            l0,
        }
    }

    /// φ at `point` (0 to about 1).
    pub fn at(&self, point: Vec2) -> f64 {
        let sum = |g: &CellGrid| -> f64 {
            g.near(self.pos, point, self.radius)
                .into_iter()
                .map(|j| self.weight(point, self.pos[j]))
                .sum()
        };
        fraction(sum(&self.fluid), sum(&self.solid), self.share)
    }

    fn weight(&self, a: Vec2, b: Vec2) -> f64 {
        Kernel::QuarticSpline.weight((a - b).norm(), self.radius)
    }

    /// The surface on the vertical line `x`: the highest y (m) where φ
    /// crosses [`WET_FRACTION`], found by stepping down from above the
    /// highest fluid particle within reach and bisecting the step that
    /// crosses. None when no point of the line above the bed's face is wet.
    pub fn surface_at(&self, x: f64) -> Option<f64> {
        let r = self.radius;
        let fluid: Vec<Vec2> = self
            .fluid
            .strip(self.pos, x, r)
            .into_iter()
            .map(|j| self.pos[j])
            .collect();
        let top = fluid.iter().map(|q| q.y).max_by(f64::total_cmp)?;
        let solid: Vec<Vec2> = self
            .solid
            .strip(self.pos, x, r)
            .into_iter()
            .map(|j| self.pos[j])
            .collect();
        let phi = |y: f64| {
            let point = Vec2::new(x, y);
            let sum = |q: &[Vec2]| -> f64 { q.iter().map(|&b| self.weight(point, b)).sum() };
            fraction(sum(&fluid), sum(&solid), self.share)
        };
        // No fluid particle within r of (x, top + r): φ = 0 there.
        // The bed's face: no line is searched below it.
        let (step, bed) = (SEARCH_STEP * self.l0, 0.5 * self.l0);
        let mut dry = top + r;
        let wet = loop {
            let y = (dry - step).max(bed);
            if phi(y) >= WET_FRACTION {
                break y;
            }
            if y <= bed {
                return None;
            }
            dry = y;
        };
        let (mut lo, mut hi) = (wet, dry);
        for _ in 0..BISECTIONS {
            let mid = 0.5 * (lo + hi);
            if phi(mid) >= WET_FRACTION {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Some(0.5 * (lo + hi))
    }
}

/// φ = F / (1 − S) from the weight sums of fluid and solid particles and a
/// particle's share per unit weight; 0 where the walls leave less than
/// [`MIN_OPEN`] of the neighbourhood open.
fn fraction(fluid: f64, solid: f64, share: f64) -> f64 {
    let open = 1.0 - solid * share;
    if open < MIN_OPEN {
        0.0
    } else {
        fluid * share / open
    }
}

#[cfg(test)]
mod tests;
