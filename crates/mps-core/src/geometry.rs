//! Particle lattices for rectangular tanks: fluid, wall and dummy layers.
//!
//! Coordinates: the bed's wall row is y = 0, the left wall's column x = 0,
//! the right wall's x = width. Fluid sits on the lattice x = i l0, y = k l0
//! (i, k ≥ 1), so the first fluid row is one spacing above the wall row and
//! a still-water depth h puts the top row at y = h.

use crate::particles::{Kind, Particles};
use crate::Vec2;

/// A rectangular tank with a wall layer and `dummy_layers` dummy layers
/// outside it on the bed and both sides.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tank {
    /// Inner width (wall row to wall row), m; rounded to a multiple of l0.
    pub width: f64,
    /// Height of the side walls above the bed, m.
    pub wall_height: f64,
    /// Particle spacing l0, m.
    pub l0: f64,
    /// Dummy layers behind the wall layer.
    pub dummy_layers: usize,
}

/// Dummy layers needed behind a wall so that a wall particle has a full
/// neighbourhood: every lattice distance k l0 < r_e is filled.
pub fn dummy_layers_for(re_over_l0: f64) -> usize {
    ((re_over_l0 - 1e-9).ceil() as usize)
        .saturating_sub(1)
        .max(1)
}

impl Tank {
    /// Number of spacings across the tank.
    pub fn columns(&self) -> usize {
        (self.width / self.l0).round() as usize
    }

    /// Appends the wall and dummy particles.
    pub fn add_walls(&self, p: &mut Particles) {
        let l0 = self.l0;
        let nx = self.columns() as i64;
        let ny = (self.wall_height / l0).round() as i64;
        let m = self.dummy_layers as i64;
        for k in -m..=ny {
            for i in -m..=nx + m {
                let inside = i > 0 && i < nx && k > 0;
                if inside {
                    continue;
                }
                let kind = if (k == 0 && (0..=nx).contains(&i)) || (k >= 0 && (i == 0 || i == nx)) {
                    Kind::Wall
                } else {
                    Kind::Dummy
                };
                p.push(Vec2::new(i as f64 * l0, k as f64 * l0), Vec2::zeros(), kind);
            }
        }
    }

    /// Appends fluid particles on the lattice for x_min ≤ x ≤ x_max inside
    /// the tank and 0 < y ≤ surface(x), with velocity `velocity(x, y)`.
    pub fn add_fluid(
        &self,
        p: &mut Particles,
        x_min: f64,
        x_max: f64,
        surface: impl Fn(f64) -> f64,
        velocity: impl Fn(f64, f64) -> Vec2,
    ) {
        self.fill(ColumnFill::Lattice, p, x_min, x_max, surface, velocity);
    }

    /// Appends fluid particles in the lattice's columns for
    /// x_min ≤ x ≤ x_max inside the tank, up to `surface(x)` as `fill`
    /// places them, with velocity `velocity(x, y)`.
    pub fn fill(
        &self,
        fill: ColumnFill,
        p: &mut Particles,
        x_min: f64,
        x_max: f64,
        surface: impl Fn(f64) -> f64,
        velocity: impl Fn(f64, f64) -> Vec2,
    ) {
        let l0 = self.l0;
        let eps = 1e-9 * l0;
        // Volume-matched columns: the volume so far, in particles, and the
        // particles placed so far.
        let (mut volume, mut placed) = (0.0, 0usize);
        for i in 1..self.columns() {
            let x = i as f64 * l0;
            if x < x_min - eps || x > x_max + eps {
                continue;
            }
            let top = surface(x);
            let (rows, dy) = match fill {
                ColumnFill::VolumeMatched => {
                    // Rounding the running total, not each column, keeps
                    // the rounding errors from adding up (method §6).
                    volume += cell_area(&surface, x - 0.5 * l0, x + 0.5 * l0) / (l0 * l0);
                    let total = (volume.round().max(0.0) as usize).max(placed);
                    let rows = total - placed;
                    placed = total;
                    even_rows(top, rows, l0)
                }
                _ => fill.rows(top, l0),
            };
            for k in 1..=rows {
                let y = k as f64 * dy;
                p.push(Vec2::new(x, y), velocity(x, y), Kind::Fluid);
            }
        }
    }
}

/// How a column of fluid is filled up to its surface (`docs/method.md` §6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ColumnFill {
    /// The square lattice: rows at y = k l0 ≤ top, so a sloping surface
    /// becomes a staircase up to l0 below it. The paper's.
    Lattice,
    /// round(top / l0) rows spaced evenly, the top row at the surface: the
    /// vertical spacing is within l0 / (2 round(top / l0)) of l0. The
    /// default (the consistent scheme's start, method §6).
    #[default]
    Stretched,
    /// Rows spaced evenly with the top row at the surface, as `Stretched`,
    /// but as many as keep the running total of particles the nearest whole
    /// number to the fluid's area so far over l0²: any run of columns holds
    /// its area to within one particle, where rounding each column can err
    /// by half a particle the same way over a whole crest.
    VolumeMatched,
}

/// `rows` rows spaced evenly up to `top`: (rows, vertical spacing).
fn even_rows(top: f64, rows: usize, l0: f64) -> (usize, f64) {
    (rows, if rows > 0 { top / rows as f64 } else { l0 })
}

/// ∫ surface(x) dx over [a, b] by Simpson's rule on 8 panels, m².
fn cell_area(surface: &impl Fn(f64) -> f64, a: f64, b: f64) -> f64 {
    const PANELS: usize = 8;
    let h = (b - a) / PANELS as f64;
    let inner: f64 = (1..PANELS)
        .map(|k| surface(a + k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 })
        .sum();
    (surface(a) + inner + surface(b)) * h / 3.0
}

impl ColumnFill {
    /// (number of rows, vertical spacing) of a column whose surface is at
    /// `top`, alone; a volume-matched column also depends on those before it
    /// (`Tank::fill`), and alone is a stretched one.
    pub fn rows(self, top: f64, l0: f64) -> (usize, f64) {
        match self {
            ColumnFill::Lattice => ((top / l0 + 1e-9).floor().max(0.0) as usize, l0),
            ColumnFill::Stretched | ColumnFill::VolumeMatched => {
                even_rows(top, (top / l0).round().max(0.0) as usize, l0)
            }
        }
    }
}

/// A still-water tank: `width` × `depth` water, walls `wall_height` high.
pub fn still_water_tank(
    width: f64,
    depth: f64,
    wall_height: f64,
    l0: f64,
    dummy_layers: usize,
) -> Particles {
    let tank = Tank {
        width,
        wall_height,
        l0,
        dummy_layers,
    };
    let mut p = Particles::new();
    tank.add_fluid(&mut p, 0.0, width, |_| depth, |_, _| Vec2::zeros());
    tank.add_walls(&mut p);
    p
}

#[cfg(test)]
mod tests {
    use super::{ColumnFill, Tank};
    use crate::particles::Particles;
    use crate::Vec2;

    #[test]
    fn a_stretched_column_ends_at_its_surface_and_keeps_its_spacing_near_l0() {
        let l0 = 0.05;
        for top in [0.5, 0.5 + 0.2 * 0.3, 0.5 + 0.2, 0.52, 0.574, 0.576] {
            let (rows, dy) = ColumnFill::Stretched.rows(top, l0);
            assert!(((rows as f64) * dy - top).abs() < 1e-12, "top {top}");
            assert!(
                (dy - l0).abs() <= l0 / (2.0 * rows as f64) + 1e-12,
                "top {top}: dy {dy}"
            );
        }
        // Still water is the lattice itself.
        assert_eq!(ColumnFill::Stretched.rows(0.5, l0), (10, 0.05));
        assert_eq!(ColumnFill::Lattice.rows(0.5, l0), (10, 0.05));
        // The lattice stops at or below the surface.
        assert_eq!(ColumnFill::Lattice.rows(0.574, l0), (11, 0.05));
    }

    #[test]
    fn volume_matched_columns_hold_the_area_of_any_run_to_one_particle() {
        let tank = Tank {
            width: 4.0,
            wall_height: 1.0,
            l0: 0.025,
            dummy_layers: 2,
        };
        // A solitary-wave-like hump whose crest plateau is 0.4 of a particle
        // above a whole number of rows (26.6 l0): rounding each column puts
        // 27 in every one of them.
        let surface = |x: f64| 0.5 + 0.165 / ((x - 2.0) / 0.9).cosh().powi(2);
        let fill = |fill, surface: &dyn Fn(f64) -> f64| {
            let mut p = Particles::new();
            tank.fill(fill, &mut p, 0.0, 4.0, surface, |_, _| Vec2::zeros());
            p
        };
        let columns = |f| {
            let mut rows = std::collections::BTreeMap::<i64, (usize, f64)>::new();
            for q in &fill(f, &surface).pos {
                let e = rows.entry((q.x / 0.025).round() as i64).or_default();
                e.0 += 1;
                e.1 = e.1.max(q.y);
            }
            rows
        };
        let matched = columns(ColumnFill::VolumeMatched);
        let (mut area, mut count, mut worst) = (0.0, 0usize, 0.0f64);
        let mut worst_stretched = 0.0f64;
        let (mut count_stretched, stretched) = (0usize, columns(ColumnFill::Stretched));
        for (&i, &(rows, top)) in &matched {
            let x = i as f64 * 0.025;
            // The top row is at the surface.
            assert!((top - surface(x)).abs() < 1e-12, "column {i}: {top}");
            area += super::cell_area(&surface, x - 0.0125, x + 0.0125);
            count += rows;
            count_stretched += stretched[&i].0;
            worst = worst.max((count as f64 - area / 0.025f64.powi(2)).abs());
            worst_stretched =
                worst_stretched.max((count_stretched as f64 - area / 0.025f64.powi(2)).abs());
        }
        assert!(worst <= 0.5 + 1e-9, "{worst}");
        // Rounding each column drifts by several particles over the crest
        // (3.6 here).
        assert!(worst_stretched > 2.0, "{worst_stretched}");
        // Still water is the lattice itself.
        let (a, b) = (
            fill(ColumnFill::VolumeMatched, &|_| 0.5),
            fill(ColumnFill::Lattice, &|_| 0.5),
        );
        assert_eq!(a.pos, b.pos);
    }
}
