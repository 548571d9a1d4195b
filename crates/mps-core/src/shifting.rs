//! Particle shifting (`docs/method.md` §3.8): after the correction, every
//! fluid particle moves a small distance away from its crowded side, so the
//! distribution stays close to the regular lattice the operators are exact
//! on; near the free surface it moves only along the surface. The velocity
//! is carried to the new position by a first-order Taylor step.
//!
//! After Lind, Xu, Stansby & Rogers (2012), J. Comput. Phys. 231, 1499–1523,
//! and Khayyer, Gotoh & Shimizu (2017), J. Comput. Phys. 332, 236–256: the
//! shift comes from a short-range sum over the nearest neighbours, the
//! surface normal from the kernel-weighted centre of the wide neighbourhood
//! (the same short sum would leave nothing tangential at the surface).

use crate::config::ConfigError;
use crate::neighbours::NeighbourList;
use crate::operators::Operators;
use crate::particles::{Kind, Particles};
use crate::Vec2;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Radius of the short-range sum of the shift, in units of l0: the 8
/// nearest lattice neighbours (at l0 and √2 l0), so that only the outermost
/// row of the fluid has a one-sided set.
pub const SHIFT_RADIUS: f64 = 1.5;

/// Whether and how particles are shifted (method §3.8).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Shifting {
    /// No shifting: particles move with the flow only.
    #[default]
    None,
    /// δr_i = −A l0 Σ_{|r_ij| < 1.5 l0} (l0/|r_ij|)² e_ij, tangential only at
    /// surface particles, at most `max_shift` l0 per step; u_i += (δr_i·∇)u_i.
    Fickian {
        /// A, dimensionless. Default 0.02.
        #[serde(default = "default_coefficient")]
        coefficient: f64,
        /// Largest shift per step, in units of l0. Default 0.05.
        #[serde(default = "default_max_shift")]
        max_shift: f64,
    },
    /// As [`Shifting::Fickian`] with l0 replaced by the distance the
    /// particle moves in the step, |u_i| Δt (Skillen, Lind, Stansby &
    /// Rogers 2013, Comput. Methods Appl. Mech. Engrg. 265, 163–173): a
    /// fluid at rest is not shifted.
    Advective {
        /// A, dimensionless. Default 0.1, chosen by measurement with the
        /// solitary-wave start of method §6 (method §3.8).
        #[serde(default = "default_advective_coefficient")]
        coefficient: f64,
        /// Largest shift per step, in units of l0. Default 0.05.
        #[serde(default = "default_max_shift")]
        max_shift: f64,
    },
}

/// Method §3.8: with Serre's start, 0.1 lifts the wave's fitted height by
/// 0–1.9 % at h/l0 = 10–40 where 0.25 lifts it by 0.5–3.6 %, and keeps the
/// run-up jet whole where no shifting does not.
fn default_advective_coefficient() -> f64 {
    0.1
}

fn default_coefficient() -> f64 {
    0.02
}
fn default_max_shift() -> f64 {
    0.05
}

impl Shifting {
    /// [`Shifting::Advective`] with its default coefficient and cap.
    pub fn advective() -> Self {
        Shifting::Advective {
            coefficient: default_advective_coefficient(),
            max_shift: default_max_shift(),
        }
    }

    /// Checks A in (0, 1] and the cap in (0, 0.5].
    pub fn validate(&self) -> Result<(), ConfigError> {
        if let Some((coefficient, max_shift)) = self.parameters() {
            let limit = match self {
                Shifting::Advective { .. } => 10.0,
                _ => 1.0,
            };
            if !(coefficient.is_finite() && coefficient > 0.0 && coefficient <= limit) {
                return Err(ConfigError::new(
                    "coefficient",
                    format!("must be in (0, {limit}], got {coefficient}"),
                ));
            }
            if !(max_shift.is_finite() && max_shift > 0.0 && max_shift <= 0.5) {
                return Err(ConfigError::new(
                    "max_shift",
                    format!("must be in (0, 0.5] (units of l0), got {max_shift}"),
                ));
            }
        }
        Ok(())
    }

    /// (A, cap in l0), or None without shifting.
    pub fn parameters(&self) -> Option<(f64, f64)> {
        match *self {
            Shifting::None => None,
            Shifting::Fickian {
                coefficient,
                max_shift,
            }
            | Shifting::Advective {
                coefficient,
                max_shift,
            } => Some((coefficient, max_shift)),
        }
    }
}

/// The shift of every fluid particle (zero for the others) into `out`;
/// `scale(i)` is the length that multiplies A: l0, or |u_i| Δt.
///
/// `surface_threshold` is β n0: a particle whose number density at the
/// current positions is below it keeps only the component of its shift
/// along the surface, whose normal points to the kernel-weighted centre of
/// its neighbours (radius r_e,n).
#[allow(clippy::too_many_arguments)]
pub fn shifts(
    particles: &Particles,
    nb: &NeighbourList,
    ops: &Operators,
    l0: f64,
    scale: impl Fn(usize) -> f64 + Sync,
    coefficient: f64,
    max_shift: f64,
    surface_threshold: f64,
    out: &mut Vec<Vec2>,
) {
    let (pos, kind) = (&particles.pos, &particles.kind);
    let rs2 = (SHIFT_RADIUS * l0).powi(2);
    let re = ops.lattice.re_n;
    let cap = max_shift * l0;
    out.clear();
    out.resize(pos.len(), Vec2::zeros());
    out.par_iter_mut().enumerate().for_each(|(i, d)| {
        if kind[i] != Kind::Fluid {
            return;
        }
        let pi = pos[i];
        let mut near = Vec2::zeros();
        let mut wide = Vec2::zeros();
        let mut n = 0.0;
        for &j in nb.of(i) {
            let rij = pos[j as usize] - pi;
            let r2 = rij.norm_squared();
            if r2 == 0.0 {
                continue;
            }
            let w = ops.kernel.weight_sq(r2, re);
            n += w;
            wide += rij * w;
            if r2 < rs2 {
                // (l0/r)² e = l0² r_ij / r³.
                near += rij * (l0 * l0 / (r2 * r2.sqrt()));
            }
        }
        let mut shift = -near * (coefficient * scale(i));
        if n < surface_threshold {
            // `wide`, the direction of the neighbours' weighted centre,
            // points into the fluid: keep the tangential part only.
            let norm = wide.norm();
            if norm > 0.0 {
                let normal = wide / norm;
                shift -= normal * shift.dot(&normal);
            }
        }
        let len = shift.norm();
        *d = if len > cap {
            shift * (cap / len)
        } else {
            shift
        };
    });
}

/// Moves every fluid particle by its shift and carries its velocity along
/// by u += (δr·∇)u, the moment-corrected gradient over the fluid neighbours
/// at the positions before the shift. `du` is a work buffer (its contents
/// are replaced), so that a step allocates nothing.
pub fn apply(
    particles: &mut Particles,
    nb: &NeighbourList,
    ops: &Operators,
    shift: &[Vec2],
    du: &mut Vec<Vec2>,
) {
    let p = &*particles;
    let (pos, vel, kind) = (&p.pos, &p.vel, &p.kind);
    let fluid = |j: usize| kind[j] == Kind::Fluid;
    du.clear();
    du.resize(pos.len(), Vec2::zeros());
    du.par_iter_mut().enumerate().for_each(|(i, d)| {
        if kind[i] != Kind::Fluid || shift[i] == Vec2::zeros() {
            return;
        }
        let (gx, gy) = ops.corrected_gradient_vec(i, pos, nb.of(i), |j| fluid(j).then(|| vel[j]));
        *d = Vec2::new(gx.dot(&shift[i]), gy.dot(&shift[i]));
    });
    particles
        .pos
        .par_iter_mut()
        .zip(particles.vel.par_iter_mut())
        .enumerate()
        .for_each(|(i, (r, v))| {
            *r += shift[i];
            *v += du[i];
        });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::{Kernel, LatticeConstants, Radii};

    const L0: f64 = 0.01;
    const A: f64 = 0.02;
    const CAP: f64 = 0.05;

    /// A block of fluid, `cols` × `rows` on the lattice (rows from y = 0
    /// up), and its operators and neighbour lists.
    fn block(cols: i64, rows: i64) -> (Particles, Operators) {
        let mut p = Particles::new();
        for iy in 0..rows {
            for ix in 0..cols {
                p.push(
                    Vec2::new(ix as f64 * L0, iy as f64 * L0),
                    Vec2::zeros(),
                    Kind::Fluid,
                );
            }
        }
        let lattice = LatticeConstants::new(Kernel::QuarticSpline, L0, Radii::default());
        (p, Operators::new(Kernel::QuarticSpline, lattice))
    }

    fn shifts_of(p: &Particles, ops: &Operators) -> (Vec<Vec2>, NeighbourList) {
        let mut nb = NeighbourList::new(ops.lattice.re_max(), 0.0);
        nb.build(&p.pos);
        let mut out = Vec::new();
        shifts(
            p,
            &nb,
            ops,
            L0,
            |_| L0,
            A,
            CAP,
            0.97 * ops.lattice.n0,
            &mut out,
        );
        (out, nb)
    }

    fn index(cols: i64, ix: i64, iy: i64) -> usize {
        (iy * cols + ix) as usize
    }

    #[test]
    fn a_regular_lattice_is_not_shifted_inside_or_at_its_flat_top() {
        let (cols, rows) = (21, 12);
        let (p, ops) = block(cols, rows);
        let (d, _) = shifts_of(&p, &ops);
        // Columns away from the block's sides: a full neighbourhood below
        // the top row, and the top row itself, whose shift is all normal.
        for iy in 4..rows {
            for ix in 5..cols - 5 {
                let s = d[index(cols, ix, iy)].norm();
                assert!(s < 1e-12 * L0, "({ix}, {iy}): {s:e}");
            }
        }
    }

    #[test]
    fn a_displaced_particle_is_moved_back_towards_its_lattice_site() {
        let (cols, rows) = (21, 21);
        let (mut p, ops) = block(cols, rows);
        let i = index(cols, 10, 10);
        let offset = Vec2::new(0.1, 0.05) * L0;
        p.pos[i] += offset;
        let (d, _) = shifts_of(&p, &ops);
        let back = -d[i].dot(&offset) / offset.norm();
        assert!(back > 0.0, "shift {:?} does not oppose {:?}", d[i], offset);
        // Mostly along the displacement, and not past the site.
        assert!(back > 0.8 * d[i].norm(), "{:?}", d[i]);
        assert!(d[i].norm() < offset.norm(), "{:?}", d[i]);
    }

    #[test]
    fn a_surface_particle_moves_only_along_the_surface() {
        let (cols, rows) = (21, 12);
        let (mut p, ops) = block(cols, rows);
        let i = index(cols, 10, rows - 1);
        p.pos[i].x += 0.2 * L0;
        let (d, _) = shifts_of(&p, &ops);
        assert!(d[i].x < 0.0, "{:?}", d[i]);
        // The weighted centre of a flat top's neighbours lies about 1.3 l0
        // below it, tilted by the particle's own 0.2 l0 offset: a normal
        // about 0.15 rad off vertical, so the shift keeps at most that
        // fraction of normal motion, and never upwards.
        assert!(d[i].y <= 0.0, "{:?}", d[i]);
        assert!(d[i].y.abs() < 0.15 * d[i].x.abs(), "{:?}", d[i]);
    }

    #[test]
    fn the_advective_form_leaves_water_at_rest_where_it_is() {
        let (cols, rows) = (21, 21);
        let (mut p, ops) = block(cols, rows);
        p.pos[index(cols, 10, 10)].x += 0.2 * L0;
        let mut nb = NeighbourList::new(ops.lattice.re_max(), 0.0);
        nb.build(&p.pos);
        let mut out = Vec::new();
        // |u| Δt = 0 for every particle.
        shifts(
            &p,
            &nb,
            &ops,
            L0,
            |_| 0.0,
            1.0,
            CAP,
            0.97 * ops.lattice.n0,
            &mut out,
        );
        assert!(out.iter().all(|d| *d == Vec2::zeros()));
    }

    #[test]
    fn the_shift_is_capped() {
        let (cols, rows) = (21, 21);
        let (mut p, ops) = block(cols, rows);
        let i = index(cols, 10, 10);
        p.pos[i].x += 0.8 * L0;
        let (d, _) = shifts_of(&p, &ops);
        assert!((d[i].norm() - CAP * L0).abs() < 1e-12 * L0, "{:?}", d[i]);
    }

    #[test]
    fn the_taylor_step_carries_a_linear_velocity_field_exactly() {
        let (cols, rows) = (21, 21);
        let (mut p, ops) = block(cols, rows);
        let field = |r: Vec2| Vec2::new(0.3 + 2.0 * r.x - 1.5 * r.y, -0.2 + 0.7 * r.x - 2.0 * r.y);
        for (k, r) in p.pos.iter_mut().enumerate() {
            // A deterministic jitter, so that the gradient needs its moment
            // correction.
            let a = (k as f64 * 0.7).sin();
            let b = (k as f64 * 1.3).cos();
            *r += Vec2::new(a, b) * (0.1 * L0);
        }
        p.vel = p.pos.iter().map(|&r| field(r)).collect();
        let (d, nb) = shifts_of(&p, &ops);
        let i = index(cols, 10, 10);
        assert!(d[i].norm() > 1e-4 * L0, "{:?}", d[i]);
        apply(&mut p, &nb, &ops, &d, &mut Vec::new());
        for k in [index(cols, 10, 10), index(cols, 5, 14), index(cols, 0, 0)] {
            let err = (p.vel[k] - field(p.pos[k])).norm();
            assert!(err < 1e-9, "particle {k}: {err:e}");
        }
    }

    #[test]
    fn bad_options_name_the_field() {
        let bad = Shifting::Fickian {
            coefficient: 0.0,
            max_shift: 0.05,
        };
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .contains("coefficient"));
        let bad = Shifting::Fickian {
            coefficient: 0.02,
            max_shift: 0.6,
        };
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .contains("max_shift"));
    }
}
