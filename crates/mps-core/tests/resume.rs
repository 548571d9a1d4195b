//! A simulation restored from its state ([`Simulation::from_state`]) steps
//! on bit for bit as the original, for both projections (and the exact one
//! with shifting and the initial projection, and with a multigrid hierarchy
//! kept across solves); leaving out the multigrid's cached estimates or its
//! kept hierarchy would not.

use mps_core::geometry::{dummy_layers_for, still_water_tank};
use mps_core::linsolve::MultigridCache;
use mps_core::{Kind, Particles, Projection, Simulation, SolverConfig, SourceTerm, Vec2};

const WIDTH: f64 = 1.0;
const DEPTH: f64 = 0.3;
const L0: f64 = 0.02;

/// The exact projection with advective shifting, the initial projection
/// and the density term measured from the start's own number density and
/// the shifts' changes of it (docs/method.md §3.8, §4.4, §6; [`sloshing`]
/// starts denser than the lattice, so that reference is part of the state),
/// relaxing at the default rate.
fn config_consistent() -> SolverConfig {
    config_relaxed(None)
}

/// [`config_consistent`] with the shifts' part of the reference relaxing at
/// `rate` (method §4.4; None: the default rate).
fn config_relaxed(rate: Option<f64>) -> SolverConfig {
    let mut cfg = config(true);
    cfg.ppe.projection = Projection::Exact {
        stabilisation: 0.05,
        density_reference: mps_core::config::ppe::DensityReference::InitialAndShifts,
        reference_relaxation: rate,
        density_excess: Default::default(),
        stabilisation_operator: Default::default(),
    };
    cfg.shifting = mps_core::Shifting::Advective {
        coefficient: 1.0,
        max_shift: 0.05,
    };
    cfg.initial_projection = true;
    cfg
}

fn config(exact: bool) -> SolverConfig {
    let mut cfg = SolverConfig::water(L0, 0.1 * L0 / (9.81 * DEPTH).sqrt());
    cfg.method = cfg.method.with_paper_scheme();
    cfg.ppe.source = SourceTerm::Mixed { gamma: 0.2 };
    if exact {
        cfg.ppe.projection = Projection::exact();
        cfg.ppe.clamp_negative = false;
    }
    cfg
}

/// Still water squeezed to 98 % of its height and set sloshing:
/// u = 0.3 cos(π x / W) m/s, so particles move and the neighbour list is
/// rebuilt along the way.
fn sloshing() -> Particles {
    let mut p = still_water_tank(WIDTH, DEPTH, 0.6, L0, dummy_layers_for(3.1));
    for i in 0..p.len() {
        if p.kind[i] == Kind::Fluid {
            p.pos[i].y *= 0.98;
            p.vel[i] = Vec2::new(0.3 * (std::f64::consts::PI * p.pos[i].x / WIDTH).cos(), 0.0);
        }
    }
    p
}

fn steps(sim: &mut Simulation, n: usize) {
    for _ in 0..n {
        sim.step().expect("the step succeeds");
    }
}

fn restored_steps_on_bit_for_bit(config: impl Fn() -> SolverConfig) {
    let mut whole = Simulation::new(sloshing(), config()).unwrap();
    // 23 setups: not a multiple of the multigrid's refresh period.
    steps(&mut whole, 23);
    let state = whole.state();
    let mut resumed = Simulation::from_state(state.clone(), config()).unwrap();
    assert_eq!(resumed.state(), state);
    assert_eq!(resumed.steps(), 23);
    steps(&mut whole, 20);
    steps(&mut resumed, 20);
    assert_eq!(resumed.time().to_bits(), whole.time().to_bits());
    assert!(resumed.particles.state_bits() == whole.particles.state_bits());
    assert!(
        whole.state().multigrid.spectral_radii.len() > 1,
        "a multigrid hierarchy"
    );

    // Without the cached spectral radii the smoother, and so the solution
    // to the solver's tolerance, differs: the cache is part of the state.
    let mut forgetful = Simulation::from_state(
        mps_core::SimulationState {
            multigrid: MultigridCache::default(),
            ..state
        },
        config(),
    )
    .unwrap();
    steps(&mut forgetful, 20);
    assert!(forgetful.particles.state_bits() != whole.particles.state_bits());
}

/// [`config_consistent`] with the multigrid hierarchy kept for 8 solves.
fn config_kept_hierarchy() -> SolverConfig {
    let mut cfg = config_consistent();
    cfg.ppe.solver = mps_core::LinearSolver::ConjugateGradient {
        tolerance: 1e-8,
        max_iterations: 10_000,
        preconditioner: mps_core::Preconditioner::SmoothedAggregation,
        multigrid_reuse: 8,
    };
    cfg
}

/// A hierarchy kept across solves is part of the state. Taken `at` steps
/// into [`sloshing`] with its velocity scaled to `amplitude` m/s, between
/// two builds, with the build's unknowns throughout (`same_unknowns`) or
/// followed by particle: restored, the steps repeat the original's bits;
/// restored without it (the hierarchy built again at the first solve) or
/// without the unknowns it follows, they do not.
fn kept_hierarchy_restored(amplitude: f64, at: usize, same_unknowns: bool) {
    let mut particles = sloshing();
    particles.vel.iter_mut().for_each(|v| *v *= amplitude / 0.3);
    let mut whole = Simulation::new(particles, config_kept_hierarchy()).unwrap();
    steps(&mut whole, at);
    let state = whole.state();
    let kept = state.multigrid.kept.as_ref().expect("a kept hierarchy");
    assert!(
        (1..7).contains(&kept.age),
        "taken between two builds: age {}",
        kept.age
    );
    assert_eq!(kept.same_unknowns, same_unknowns);
    assert_eq!(state.last_unknown_of.len(), state.particles.len());
    let mut resumed = Simulation::from_state(state.clone(), config_kept_hierarchy()).unwrap();
    assert_eq!(resumed.state(), state);
    steps(&mut whole, 20);
    steps(&mut resumed, 20);
    assert!(resumed.particles.state_bits() == whole.particles.state_bits());
    assert_eq!(resumed.state(), whole.state());

    let rebuilt = mps_core::SimulationState {
        multigrid: MultigridCache {
            kept: None,
            ..state.multigrid.clone()
        },
        ..state.clone()
    };
    let unmatched = mps_core::SimulationState {
        last_unknown_of: Vec::new(),
        ..state
    };
    for other in [rebuilt, unmatched] {
        let mut resumed = Simulation::from_state(other, config_kept_hierarchy()).unwrap();
        steps(&mut resumed, 20);
        assert!(resumed.particles.state_bits() != whole.particles.state_bits());
    }
}

#[test]
fn a_restored_simulation_with_a_kept_hierarchy_on_its_build_unknowns_steps_on_bit_for_bit() {
    kept_hierarchy_restored(0.3, 20, true);
}

#[test]
fn a_restored_simulation_with_a_kept_hierarchy_following_its_unknowns_steps_on_bit_for_bit() {
    kept_hierarchy_restored(1.0, 29, false);
}

#[test]
fn a_restored_simulation_of_the_approximate_projection_steps_on_bit_for_bit() {
    restored_steps_on_bit_for_bit(|| config(false));
}

#[test]
fn a_restored_simulation_of_the_exact_projection_steps_on_bit_for_bit() {
    restored_steps_on_bit_for_bit(|| config(true));
}

#[test]
fn a_restored_simulation_of_the_exact_projection_with_shifting_steps_on_bit_for_bit() {
    restored_steps_on_bit_for_bit(config_consistent);
}

#[test]
fn a_restored_simulation_whose_reference_relaxes_steps_on_bit_for_bit() {
    restored_steps_on_bit_for_bit(|| config_relaxed(Some(20.0)));
}

/// A state without the start's reference cannot relax towards it: named,
/// not a panic at the first step.
#[test]
fn a_state_of_a_run_that_did_not_relax_is_refused_by_a_relaxing_config() {
    let mut sim = Simulation::new(sloshing(), config_relaxed(Some(0.0))).unwrap();
    steps(&mut sim, 2);
    let Err(err) = Simulation::from_state(sim.state(), config_relaxed(Some(20.0))) else {
        panic!("a state without start references is refused");
    };
    assert_eq!(err.field, "ppe.projection.reference_relaxation");
    assert!(err.message.contains("does not relax"), "{}", err.message);
}
