//! Particles binned in square cells, for the probes' point queries: the
//! particles within a radius of a point without scanning every particle.

use mps_core::Vec2;

/// A subset of particles binned in square cells. Within a cell, indices
/// are ascending.
#[derive(Debug, Clone)]
pub struct CellGrid {
    cell: f64,
    /// Lower-left corner of the grid, m.
    origin: Vec2,
    nx: usize,
    ny: usize,
    /// Particles of cell c: `sorted[start[c]..start[c + 1]]`.
    start: Vec<usize>,
    sorted: Vec<usize>,
}

impl CellGrid {
    /// The particles `members` (ascending indices into `pos`) in cells of
    /// size `cell` (m, > 0).
    pub fn new(pos: &[Vec2], members: &[usize], cell: f64) -> Self {
        let mut origin = Vec2::new(f64::INFINITY, f64::INFINITY);
        let mut top = Vec2::new(f64::NEG_INFINITY, f64::NEG_INFINITY);
        for &i in members {
            origin = origin.inf(&pos[i]);
            top = top.sup(&pos[i]);
        }
        let extent = |lo: f64, hi: f64| {
            if hi >= lo {
                ((hi - lo) / cell) as usize + 1
            } else {
                1
            }
        };
        let (nx, ny) = (extent(origin.x, top.x), extent(origin.y, top.y));
        let mut grid = Self {
            cell,
            origin,
            nx,
            ny,
            start: vec![0; nx * ny + 1],
            sorted: vec![0; members.len()],
        };
        // Counting sort into cells, stable: indices stay ascending.
        let cells: Vec<usize> = members
            .iter()
            .map(|&i| {
                let (cx, cy) = grid.cell_of(pos[i]);
                cy as usize * nx + cx as usize
            })
            .collect();
        for &c in &cells {
            grid.start[c + 1] += 1;
        }
        for c in 0..nx * ny {
            grid.start[c + 1] += grid.start[c];
        }
        let mut fill = grid.start.clone();
        for (&i, &c) in members.iter().zip(&cells) {
            grid.sorted[fill[c]] = i;
            fill[c] += 1;
        }
        grid
    }

    /// The cell holding `x`, clamped to the grid.
    fn cell_of(&self, x: Vec2) -> (i64, i64) {
        let c = |v: f64, lo: f64, n: usize| {
            (((v - lo) / self.cell).floor() as i64).clamp(0, n as i64 - 1)
        };
        (
            c(x.x, self.origin.x, self.nx),
            c(x.y, self.origin.y, self.ny),
        )
    }

    /// The members in the cells that cover the box [lo, hi] (m), cell by
    /// cell: a superset of those inside it.
    fn candidates(&self, lo: Vec2, hi: Vec2) -> impl Iterator<Item = usize> + '_ {
        let (x0, y0) = self.cell_of(lo);
        let (x1, y1) = self.cell_of(hi);
        (y0..=y1)
            .flat_map(move |cy| (x0..=x1).map(move |cx| cy as usize * self.nx + cx as usize))
            .flat_map(move |c| {
                self.sorted[self.start[c]..self.start[c + 1]]
                    .iter()
                    .copied()
            })
    }

    /// The members within `radius` (strictly) of `point`, ascending.
    pub fn near(&self, pos: &[Vec2], point: Vec2, radius: f64) -> Vec<usize> {
        let reach = Vec2::new(radius, radius);
        let r2max = radius * radius;
        let mut out: Vec<usize> = self
            .candidates(point - reach, point + reach)
            .filter(|&i| (pos[i] - point).norm_squared() < r2max)
            .collect();
        // Sum in particle order, as a scan of every particle would.
        out.sort_unstable();
        out
    }

    /// The members with |x − `x`| < `half_width`, ascending: the vertical
    /// strip around a line.
    pub fn strip(&self, pos: &[Vec2], x: f64, half_width: f64) -> Vec<usize> {
        let lo = Vec2::new(x - half_width, self.origin.y);
        let hi = Vec2::new(x + half_width, self.origin.y + self.ny as f64 * self.cell);
        let mut out: Vec<usize> = self
            .candidates(lo, hi)
            .filter(|&i| (pos[i].x - x).abs() < half_width)
            .collect();
        out.sort_unstable();
        out
    }
}
