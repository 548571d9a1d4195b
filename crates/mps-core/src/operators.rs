//! The MPS operators of `docs/method.md` §2.4 as pure functions over a neighbour list.
//!
//! r_ij = r_j − r_i, i the target and j the neighbour (docs/conventions.md).
//! `include(j)` selects which neighbours take part (e.g. the pressure
//! operators skip dummy particles, whose pressure is not solved).

use crate::kernel::{Kernel, LatticeConstants};
use crate::Vec2;

/// Spatial dimension d.
pub const DIM: f64 = 2.0;

/// Smallest determinant of the normalised moment matrix for which the
/// corrected gradient inverts it (1 on the full lattice; a particle with
/// neighbours on one line only has 0).
pub const CORRECTION_MIN_DET: f64 = 0.05;

/// C = M̂⁻¹ for the normalised moment matrix M̂ = (d/n0) Σ w r_ij r_ijᵀ / |r_ij|²
/// (the identity on the full lattice), or None where M̂ is nearly singular
/// (det M̂ ≤ [`CORRECTION_MIN_DET`]) and the plain operator is kept.
#[inline]
pub(crate) fn moment_correction(m: nalgebra::Matrix2<f64>) -> Option<nalgebra::Matrix2<f64>> {
    if m.determinant() > CORRECTION_MIN_DET {
        m.try_inverse()
    } else {
        None
    }
}

/// The operator weights: kernel, radii, n0 and λ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Operators {
    /// The weight function.
    pub kernel: Kernel,
    /// n0, λ and the radii on the initial lattice.
    pub lattice: LatticeConstants,
}

/// How the gradient subtracts the target value (method §2.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum GradientForm {
    /// Σ (φ_j − φ_i) r_ij w / |r_ij|²: exact for linear fields on a lattice.
    Plain,
    /// Σ (φ_j − φ̂_i) r_ij w / |r_ij|², φ̂_i = min(φ_i, min_j φ_j): only
    /// repulsive forces, the stabilising form of Koshizuka & Oka (1996).
    #[default]
    MinimumValue,
    /// Σ (φ_j + φ_i) r_ij w / |r_ij|²: the negative adjoint of the
    /// divergence of method §2.4 (the exact projection,
    /// [`crate::ppe::Projection::Exact`], uses its moment-corrected form,
    /// built in the PPE assembly). Not exact for linear fields where
    /// the neighbourhood is truncated: there (φ_i Σ r_ij w / |r_ij|²) pushes
    /// particles away from their crowded side.
    Symmetric,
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
            .map(|&j| {
                self.kernel
                    .weight_sq((pos[j as usize] - pi).norm_squared(), re)
            })
            .sum()
    }

    /// φ̂_i = min(φ_i, min over neighbours inside r_e of φ_j); `value(j)`
    /// gives φ_j, or None for a neighbour that does not take part.
    #[inline]
    pub fn local_minimum(
        &self,
        i: usize,
        pos: &[Vec2],
        nbrs: &[u32],
        value: impl Fn(usize) -> Option<f64>,
    ) -> f64 {
        let re2 = self.lattice.re_n * self.lattice.re_n;
        let own = value(i).expect("the target particle has a value");
        nbrs.iter()
            .map(|&j| j as usize)
            .filter(|&j| (pos[j] - pos[i]).norm_squared() < re2)
            .filter_map(&value)
            .fold(own, f64::min)
    }

    /// <∇φ>_i = (d / n0) Σ_{j≠i} (φ_j − φ_i′) r_ij w_ij / |r_ij|², with φ_i′ = φ_i
    /// or φ̂_i according to `form` (method §2.4, gradient). `value(j)` gives φ_j
    /// (None: j does not take part, e.g. a dummy particle). Coincident pairs (r_ij = 0) have no direction and are
    /// skipped.
    ///
    /// With `corrected`, the sum is multiplied by the inverse of
    /// (d/n0) Σ w r_ij r_ijᵀ / |r_ij|², which makes it exact for linear fields
    /// on any neighbourhood that is not degenerate (References: Khayyer, A. &
    /// Gotoh, H. (2011), J. Comput. Phys. 230, 3093–3118).
    #[inline]
    pub fn gradient(
        &self,
        i: usize,
        pos: &[Vec2],
        nbrs: &[u32],
        form: GradientForm,
        corrected: bool,
        value: impl Fn(usize) -> Option<f64>,
    ) -> Vec2 {
        let re = self.lattice.re_n;
        let pi = pos[i];
        // φ_j − base, or φ_j + base for the symmetric form.
        let (base, sign) = match form {
            GradientForm::Plain => (value(i).expect("the target particle has a value"), -1.0),
            GradientForm::MinimumValue => (self.local_minimum(i, pos, nbrs, &value), -1.0),
            GradientForm::Symmetric => (value(i).expect("the target particle has a value"), 1.0),
        };
        let mut g = Vec2::zeros();
        // M = Σ w r_ij r_ijᵀ / |r_ij|², for the corrected gradient.
        let mut m = nalgebra::Matrix2::<f64>::zeros();
        for &j in nbrs {
            let j = j as usize;
            let Some(vj) = value(j) else { continue };
            let rij = pos[j] - pi;
            let r2 = rij.norm_squared();
            let w = self.kernel.weight_sq(r2, re);
            if w > 0.0 && r2 > 0.0 {
                g += rij * ((vj + sign * base) * w / r2);
                if corrected {
                    m += rij * rij.transpose() * (w / r2);
                }
            }
        }
        let scale = DIM / self.lattice.n0;
        if corrected {
            // C = (d/n0 · M)⁻¹ is the identity on the full lattice; it restores
            // exactness for linear fields where the neighbourhood is truncated
            // (free surface). Nearly degenerate neighbourhoods keep C = I.
            if let Some(c) = moment_correction(m * scale) {
                return c * g * scale;
            }
        }
        g * scale
    }

    /// The corrected [`GradientForm::Plain`] gradients of both components
    /// of a vector field, (∇u_x, ∇u_y), in one pass over the neighbours:
    /// the bits of two calls of [`Operators::gradient`] with `corrected`,
    /// at half the kernel evaluations. `value(j)` gives u_j (None: j does
    /// not take part).
    #[inline]
    pub fn corrected_gradient_vec(
        &self,
        i: usize,
        pos: &[Vec2],
        nbrs: &[u32],
        value: impl Fn(usize) -> Option<Vec2>,
    ) -> (Vec2, Vec2) {
        let re = self.lattice.re_n;
        let pi = pos[i];
        let base = value(i).expect("the target particle has a value");
        let (mut gx, mut gy) = (Vec2::zeros(), Vec2::zeros());
        let mut m = nalgebra::Matrix2::<f64>::zeros();
        for &j in nbrs {
            let j = j as usize;
            let Some(vj) = value(j) else { continue };
            let rij = pos[j] - pi;
            let r2 = rij.norm_squared();
            let w = self.kernel.weight_sq(r2, re);
            if w > 0.0 && r2 > 0.0 {
                // As in `gradient`: (φ_j + sign φ_i) w / r² with sign = −1, which is φ_j − φ_i bit for bit.
                gx += rij * ((vj.x - base.x) * w / r2);
                gy += rij * ((vj.y - base.y) * w / r2);
                m += rij * rij.transpose() * (w / r2);
            }
        }
        let scale = DIM / self.lattice.n0;
        match moment_correction(m * scale) {
            Some(c) => (c * gx * scale, c * gy * scale),
            None => (gx * scale, gy * scale),
        }
    }

    /// <∇²φ>_i = (2d / (λ n0)) Σ_{j≠i} (φ_j − φ_i) w_ij with the Laplacian
    /// radius (method §2.4, Laplacian).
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
            .map(|j| (field[j] - field[i]) * self.weight_lap_sq((pos[j] - pi).norm_squared()))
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
                s += (field[j] - field[i]) * self.weight_lap_sq((pos[j] - pi).norm_squared());
            }
        }
        s * self.laplacian_factor()
    }

    /// w(r) with the Laplacian radius.
    #[inline]
    pub fn weight_lap(&self, r: f64) -> f64 {
        self.kernel.weight(r, self.lattice.re_lap)
    }

    /// w(√r2) with the Laplacian radius ([`Kernel::weight_sq`]).
    #[inline]
    pub fn weight_lap_sq(&self, r2: f64) -> f64 {
        self.kernel.weight_sq(r2, self.lattice.re_lap)
    }

    /// 2d / (λ n0_lap), m⁻².
    #[inline]
    pub fn laplacian_factor(&self) -> f64 {
        2.0 * DIM / (self.lattice.lambda * self.lattice.n0_lap)
    }
}
