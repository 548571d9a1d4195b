//! Weight functions w(r) and the lattice constants n0 and λ
//! (`docs/method.md` §2.2–2.3).

use serde::{Deserialize, Serialize};

/// The weight function of the MPS operators.
///
/// Both kernels are zero at and beyond the radius of influence r_e.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Kernel {
    /// The paper's quartic spline, q = r / r_e:
    /// w = 1 − 6q² + 8q³ − 3q⁴ for q ≤ 1, else 0 (method §2.2). Finite at r = 0.
    #[default]
    QuarticSpline,
    /// The classic kernel w = r_e / r − 1 for r < r_e, else 0.
    ///
    /// References: Koshizuka, S. & Oka, Y. (1996), Nucl. Sci. Eng. 123.
    Koshizuka1996,
}

/// Distances below this fraction of r_e are clamped before evaluating
/// [`Kernel::Koshizuka1996`], whose value diverges at r = 0; two particles
/// that coincide then get a large but finite weight, and the collision model
/// separates them.
pub const MIN_DISTANCE_FRACTION: f64 = 1e-3;

impl Kernel {
    /// w(r) for radius of influence `re` (both in m; w is dimensionless).
    #[inline]
    pub fn weight(self, r: f64, re: f64) -> f64 {
        if r >= re {
            return 0.0;
        }
        match self {
            Kernel::QuarticSpline => {
                let q = r / re;
                let q2 = q * q;
                1.0 - 6.0 * q2 + 8.0 * q2 * q - 3.0 * q2 * q2
            }
            Kernel::Koshizuka1996 => re / r.max(MIN_DISTANCE_FRACTION * re) - 1.0,
        }
    }

    /// w(√r2): the value of [`Kernel::weight`] at distance √`r2`, without
    /// the square root for the pairs clearly beyond `re` (most of a
    /// neighbour list's skin, and of the wider radius's pairs).
    #[inline]
    pub fn weight_sq(self, r2: f64, re: f64) -> f64 {
        // The margin leaves the decision at r = r_e itself to `weight`.
        if r2 > re * re * (1.0 + 1e-12) {
            return 0.0;
        }
        self.weight(r2.sqrt(), re)
    }
}

/// Radii of influence, as multiples of the initial spacing l0.
///
/// Number density and gradient use `number_density`; the Laplacian (viscosity
/// and PPE) uses `laplacian`. Defaults: 3.1 l0 for both, a mid-range choice for
/// the quartic spline (whose weight at r ≥ 0.75 r_e is tiny, so it needs a
/// wider support than the classic kernel's 2.1 l0 / 4.0 l0).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Radii {
    /// r_e of number density and gradient, in units of l0. Default 3.1.
    #[serde(default = "default_re")]
    pub number_density: f64,
    /// r_e of the Laplacian, in units of l0. Default 3.1.
    #[serde(default = "default_re")]
    pub laplacian: f64,
}

fn default_re() -> f64 {
    3.1
}

impl Default for Radii {
    fn default() -> Self {
        Self {
            number_density: default_re(),
            laplacian: default_re(),
        }
    }
}

/// Reference constants of a kernel on the initial square lattice (method §2.3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LatticeConstants {
    /// Initial particle spacing l0, m.
    pub l0: f64,
    /// r_e of number density and gradient, m.
    pub re_n: f64,
    /// r_e of the Laplacian, m.
    pub re_lap: f64,
    /// n0 = Σ_{j≠i} w(|r_ij|, re_n) for an interior lattice particle.
    pub n0: f64,
    /// n0 with the Laplacian radius: Σ_{j≠i} w(|r_ij|, re_lap).
    pub n0_lap: f64,
    /// λ = Σ |r_ij|² w_ij / Σ w_ij with the Laplacian radius, m².
    pub lambda: f64,
}

impl LatticeConstants {
    /// Direct sums over an interior particle of the square lattice of spacing `l0`.
    pub fn new(kernel: Kernel, l0: f64, radii: Radii) -> Self {
        let re_n = radii.number_density * l0;
        let re_lap = radii.laplacian * l0;
        let (n0, _) = lattice_sums(kernel, l0, re_n);
        let (n0_lap, r2w) = lattice_sums(kernel, l0, re_lap);
        Self {
            l0,
            re_n,
            re_lap,
            n0,
            n0_lap,
            lambda: r2w / n0_lap,
        }
    }

    /// The largest radius of influence, m (the neighbour search radius).
    pub fn re_max(&self) -> f64 {
        self.re_n.max(self.re_lap)
    }
}

/// (Σ w, Σ r² w) over the square lattice of spacing `l0` around the origin.
fn lattice_sums(kernel: Kernel, l0: f64, re: f64) -> (f64, f64) {
    let reach = (re / l0).ceil() as i64 + 1;
    let (mut sw, mut sr2w) = (0.0, 0.0);
    for ix in -reach..=reach {
        for iy in -reach..=reach {
            if ix == 0 && iy == 0 {
                continue;
            }
            let r2 = ((ix * ix + iy * iy) as f64) * l0 * l0;
            let w = kernel.weight_sq(r2, re);
            sw += w;
            sr2w += r2 * w;
        }
    }
    (sw, sr2w)
}
