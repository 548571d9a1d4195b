//! A test fixture shared by the PPE and multigrid tests: a still-water tank
//! with jittered fluid particles, its neighbour list and surface flags.

use mps_core::geometry::{dummy_layers_for, still_water_tank};
use mps_core::{Kernel, Kind, LatticeConstants, NeighbourList, Operators, Particles, Radii, Vec2};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Particles, operators and neighbour list of a test tank.
pub struct Setup {
    /// The particles, number density and surface flags set.
    pub p: Particles,
    /// Operators for the kernel and radii of the tank.
    pub ops: Operators,
    /// Neighbour list (no skin) of the particles.
    pub nb: NeighbourList,
}

/// A still-water tank `width` × `depth` (walls `wall_height` high, spacing
/// `l0`) with its fluid particles perturbed by ±`jitter` l0 (random, from
/// `seed`), number densities, and surface flags by β = 0.97.
#[allow(clippy::too_many_arguments)]
pub fn jittered_tank(
    (width, depth, wall_height): (f64, f64, f64),
    l0: f64,
    kernel: Kernel,
    radii: Radii,
    jitter: f64,
    seed: u64,
) -> Setup {
    let mut p = still_water_tank(width, depth, wall_height, l0, dummy_layers_for(3.1));
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for i in 0..p.len() {
        if p.kind[i] == Kind::Fluid && jitter > 0.0 {
            p.pos[i] += Vec2::new(
                rng.random_range(-jitter..jitter),
                rng.random_range(-jitter..jitter),
            ) * l0;
        }
    }
    let ops = Operators::new(kernel, LatticeConstants::new(kernel, l0, radii));
    let mut nb = NeighbourList::new(ops.lattice.re_max(), 0.0);
    nb.build(&p.pos);
    for i in 0..p.len() {
        p.number_density[i] = ops.number_density(i, &p.pos, nb.of(i));
        p.surface[i] = p.number_density[i] < 0.97 * ops.lattice.n0;
    }
    Setup { p, ops, nb }
}
