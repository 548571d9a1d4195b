//! The MPS operators of SPEC §2 as pure functions over a neighbour list.
//!
//! r_ij = r_j − r_i, i the target and j the neighbour (docs/conventions.md).
//! `include(j)` selects which neighbours take part (e.g. the pressure
//! operators skip dummy particles, whose pressure is not solved).

use crate::kernel::{Kernel, LatticeConstants};
use crate::Vec2;

/// Spatial dimension d.
pub const DIM: f64 = 2.0;

/// The operator weights: kernel, radii, n0 and λ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Operators {
    /// The weight function.
    pub kernel: Kernel,
    /// n0, λ and the radii on the initial lattice.
    pub lattice: LatticeConstants,
}

/// How the gradient subtracts the target value (SPEC §2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum GradientForm {
    /// Σ (φ_j − φ_i) r_ij w / |r_ij|²: exact for linear fields on a lattice.
    Plain,
    /// Σ (φ_j − φ̂_i) r_ij w / |r_ij|², φ̂_i = min(φ_i, min_j φ_j): only
    /// repulsive forces, the stabilising form of Koshizuka & Oka (1996).
    #[default]
    MinimumValue,
    /// Σ ((φ_i + φ_j) − (φ̂_i + φ̂_j)) r_ij w / |r_ij|²: antisymmetric pair
    /// terms, so the pressure force conserves linear momentum (CMPS).
    ///
    /// References: Khayyer, A. & Gotoh, H. (2008), Coastal Eng. J. 50(2), 179–207.
    Khayyer2008,
}

impl Operators {
    /// Weights for a kernel on the lattice `lattice`.
    pub fn new(kernel: Kernel, lattice: LatticeConstants) -> Self {
        Self { kernel, lattice }
    }

    /// n_i = Σ_{j≠i} w(|r_ij|) with the number-density radius.
    #[inline]
    pub fn number_density(&self, i: usize, pos: &[Vec2], nbrs: &[u32]) -> f64 {
        let re = self.lattice.re_n;
        let pi = pos[i];
        nbrs.iter()
            .map(|&j| self.kernel.weight((pos[j as usize] - pi).norm(), re))
            .sum()
    }

    /// φ̂_i = min(φ_i, min over included neighbours inside r_e of φ_j).
    #[inline]
    pub fn local_minimum(
        &self,
        i: usize,
        field: &[f64],
        pos: &[Vec2],
        nbrs: &[u32],
        include: impl Fn(usize) -> bool,
    ) -> f64 {
        let re2 = self.lattice.re_n * self.lattice.re_n;
        nbrs.iter()
            .map(|&j| j as usize)
            .filter(|&j| include(j) && (pos[j] - pos[i]).norm_squared() < re2)
            .fold(field[i], |m, j| m.min(field[j]))
    }

    /// <∇φ>_i = (d / n0) Σ_{j≠i} (φ_j − φ_i′) r_ij w_ij / |r_ij|², with φ_i′ = φ_i
    /// or φ̂_i according to `form` (SPEC §2, gradient). `minimum` holds φ̂
    /// of every particle for [`GradientForm::Khayyer2008`] (see
    /// [`Operators::local_minimum`]); the other forms ignore it.
    /// Coincident pairs (r_ij = 0) have no direction and are skipped.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub fn gradient(
        &self,
        i: usize,
        field: &[f64],
        minimum: &[f64],
        pos: &[Vec2],
        nbrs: &[u32],
        form: GradientForm,
        include: impl Fn(usize) -> bool,
    ) -> Vec2 {
        let re = self.lattice.re_n;
        let pi = pos[i];
        let base = match form {
            GradientForm::Plain => field[i],
            GradientForm::MinimumValue => self.local_minimum(i, field, pos, nbrs, &include),
            GradientForm::Khayyer2008 => field[i] - minimum[i],
        };
        let mut g = Vec2::zeros();
        for &j in nbrs {
            let j = j as usize;
            if !include(j) {
                continue;
            }
            let rij = pos[j] - pi;
            let r2 = rij.norm_squared();
            let w = self.kernel.weight(r2.sqrt(), re);
            if w > 0.0 && r2 > 0.0 {
                let diff = match form {
                    GradientForm::Khayyer2008 => field[j] - minimum[j] + base,
                    _ => field[j] - base,
                };
                g += rij * (diff * w / r2);
            }
        }
        g * (DIM / self.lattice.n0)
    }

    /// <∇²φ>_i = (2d / (λ n0)) Σ_{j≠i} (φ_j − φ_i) w_ij with the Laplacian
    /// radius (SPEC §2, Laplacian).
    #[inline]
    pub fn laplacian(
        &self,
        i: usize,
        field: &[f64],
        pos: &[Vec2],
        nbrs: &[u32],
        include: impl Fn(usize) -> bool,
    ) -> f64 {
        let pi = pos[i];
        let s: f64 = nbrs
            .iter()
            .map(|&j| j as usize)
            .filter(|&j| include(j))
            .map(|j| (field[j] - field[i]) * self.weight_lap((pos[j] - pi).norm()))
            .sum();
        s * self.laplacian_factor()
    }

    /// The Laplacian of a vector field, component by component.
    #[inline]
    pub fn laplacian_vec(
        &self,
        i: usize,
        field: &[Vec2],
        pos: &[Vec2],
        nbrs: &[u32],
        include: impl Fn(usize) -> bool,
    ) -> Vec2 {
        let pi = pos[i];
        let mut s = Vec2::zeros();
        for &j in nbrs {
            let j = j as usize;
            if include(j) {
                s += (field[j] - field[i]) * self.weight_lap((pos[j] - pi).norm());
            }
        }
        s * self.laplacian_factor()
    }

    /// w(r) with the Laplacian radius.
    #[inline]
    pub fn weight_lap(&self, r: f64) -> f64 {
        self.kernel.weight(r, self.lattice.re_lap)
    }

    /// 2d / (λ n0_lap), m⁻².
    #[inline]
    pub fn laplacian_factor(&self) -> f64 {
        2.0 * DIM / (self.lattice.lambda * self.lattice.n0_lap)
    }
}
