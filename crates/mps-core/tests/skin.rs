//! The neighbour-list skin changes the cost only (docs/method.md §2.1):
//! every operator tests the distance itself, and the dummies' owners are
//! taken within the lists' search radius (§4.3), so a run gives the same
//! bits at any skin, although its lists are rebuilt at other steps.

use mps_core::geometry::{dummy_layers_for, still_water_tank};
use mps_core::{Kind, Particles, Simulation, SolverConfig, Vec2};

const WIDTH: f64 = 0.6;
const DEPTH: f64 = 0.2;
const L0: f64 = 0.02;

/// Still water set sloshing, u = 0.4 cos(π x / W) m/s, so that particles
/// move and the lists go stale.
fn sloshing() -> Particles {
    let mut p = still_water_tank(WIDTH, DEPTH, 0.4, L0, dummy_layers_for(3.1));
    for i in 0..p.len() {
        if p.kind[i] == Kind::Fluid {
            p.vel[i] = Vec2::new(0.4 * (std::f64::consts::PI * p.pos[i].x / WIDTH).cos(), 0.0);
        }
    }
    p
}

/// The state after `steps` steps with skin `skin` (l0), and the steps in
/// which the lists were rebuilt.
fn run(mut cfg: SolverConfig, skin: f64, steps: usize) -> (Vec<u64>, usize) {
    cfg.skin = skin;
    let mut sim = Simulation::new(sloshing(), cfg).expect("valid config");
    let mut built_at = sim.neighbours().built_at().to_vec();
    let mut rebuilds = 0;
    for _ in 0..steps {
        sim.step().expect("the step succeeds");
        if sim.neighbours().built_at() != built_at.as_slice() {
            rebuilds += 1;
            built_at = sim.neighbours().built_at().to_vec();
        }
    }
    (sim.particles.state_bits(), rebuilds)
}

fn same_bits_at_any_skin(cfg: impl Fn() -> SolverConfig) {
    let dt = 0.1 * L0 / (9.81 * DEPTH).sqrt();
    let steps = 30;
    let at = |skin: f64| {
        let mut c = cfg();
        c.time_step = mps_core::TimeStep::Fixed {
            dt,
            max_courant: 0.5,
        };
        run(c, skin, steps)
    };
    let (thin, thin_rebuilds) = at(0.2);
    let (wide, wide_rebuilds) = at(1.2);
    // Otherwise the comparison would not cover lists built at other steps.
    assert!(
        thin_rebuilds > wide_rebuilds,
        "rebuilt in {thin_rebuilds} steps at skin 0.2, {wide_rebuilds} at 1.2"
    );
    assert!(thin == wide, "skins 0.2 and 1.2 l0 give other bits");
}

#[test]
fn the_default_scheme_gives_the_same_bits_at_any_skin() {
    same_bits_at_any_skin(|| SolverConfig::water(L0, 1e-3));
}

#[test]
fn the_paper_scheme_gives_the_same_bits_at_any_skin() {
    same_bits_at_any_skin(|| {
        let mut cfg = SolverConfig::water(L0, 1e-3);
        cfg.method = cfg.method.with_paper_scheme();
        cfg
    });
}
