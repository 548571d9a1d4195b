//! The smoothed-aggregation multigrid preconditioner of the PPE: it recovers a manufactured solution, its CG iteration count stays about
//! flat as N grows, the V-cycle is a symmetric positive operator (CG needs
//! an SPD preconditioner), and a simulation with it gives the same bits at
//! one and two threads.

use mps_core::geometry::{dummy_layers_for, still_water_tank};
use mps_core::linsolve::LinearSystem;
use mps_core::ppe::{ApproximateProjection, PpeInput, Preconditioner};
use mps_core::{
    Kernel, LinearSolver, Particles, PressureProjection, Radii, Simulation, SolverConfig, Vec2,
};
mod support;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use support::{jittered_tank, Setup};

const AMG: Preconditioner = Preconditioner::SmoothedAggregation;

/// A still-water tank `width` × `depth` with its fluid particles jittered
/// by ±`jitter` l0, surface flags by β = 0.97, and its assembled PPE
/// (Δt = 1 ms, number-density source).
fn system(width: f64, depth: f64, l0: f64, jitter: f64) -> (Particles, ApproximateProjection) {
    let kernel = Kernel::QuarticSpline;
    let radii = Radii {
        number_density: 3.1,
        laplacian: 3.1,
    };
    let Setup { p, ops, nb } =
        jittered_tank((width, depth, depth * 1.2), l0, kernel, radii, jitter, 5);
    let mut sys = ApproximateProjection::default();
    sys.assemble(&PpeInput {
        pos: &p.pos,
        vel: &p.vel,
        kind: &p.kind,
        surface: &p.surface,
        number_density: &p.number_density,
        gravity: 9.81,
        start_number_density: &p.number_density,
        neighbours: &nb,
        ops: &ops,
        density: 1000.0,
        dt: 1e-3,
        reference_number_density: &[],
    });
    (p, sys)
}

fn cg(tolerance: f64, preconditioner: Preconditioner) -> LinearSolver {
    cg_reused(tolerance, preconditioner, 1)
}

/// CG with the multigrid hierarchy built once every `reuse` solves.
fn cg_reused(tolerance: f64, preconditioner: Preconditioner, reuse: usize) -> LinearSolver {
    LinearSolver::ConjugateGradient {
        tolerance,
        max_iterations: 5000,
        preconditioner,
        multigrid_reuse: reuse,
    }
}

#[test]
fn manufactured_solution_is_recovered() {
    let (p, mut sys) = system(0.5, 0.3, 0.01, 0.1);
    let m = sys.unknowns();
    let p_true: Vec<f64> = sys
        .assembly
        .particle_of
        .iter()
        .map(|&i| {
            let r = p.pos[i as usize];
            9810.0 * (0.3 - r.y) + 200.0 * (7.0 * r.x).sin()
        })
        .collect();
    let mut b = vec![0.0; m];
    sys.assembly.system.matrix.mul_vec(&p_true, &mut b);
    sys.assembly.system.rhs.copy_from_slice(&b);
    let mut pressure = vec![0.0; p.len()];
    let info = sys.solve(&cg(1e-12, AMG), &mut pressure).expect("solves");
    let err = sys
        .assembly
        .particle_of
        .iter()
        .zip(&p_true)
        .map(|(&i, t)| (pressure[i as usize] - t).abs())
        .fold(0.0, f64::max);
    let levels = sys.assembly.system.multigrid_levels();
    println!(
        "{m} unknowns, levels {levels:?}, {} iterations, residual {:.1e}, max error {err:.2e} Pa",
        info.iterations, info.residual
    );
    assert!(levels.len() >= 2, "a multigrid hierarchy was built");
    assert!(err < 1e-6 * 9810.0 * 0.3, "error {err} Pa");
    assert!(info.residual < 1e-11);
}

/// Iterations to 1e-8 from zero on a jittered still-water tank at three
/// sizes (4× and 16× the unknowns of the smallest), smooth right-hand side.
/// Measured when this test was written: 9, 9 and 9 iterations at 932,
/// 3 710 and 14 955 unknowns (Jacobi: 58, 72, 79). The bound is that
/// measured ratio, 1.0, plus a margin of 0.5 for the iteration count's
/// granularity: ≤ 1.5.
#[test]
fn iterations_stay_flat_as_n_grows() {
    let mut its = Vec::new();
    for l0 in [0.02, 0.01, 0.005] {
        let (p, mut sys) = system(1.0, 0.4, l0, 0.1);
        // A smooth right-hand side (hydrostatic plus a long wave), the
        // kind of field whose error a diagonal preconditioner removes slowly.
        let p_true: Vec<f64> = sys
            .assembly
            .particle_of
            .iter()
            .map(|&i| {
                let r = p.pos[i as usize];
                9810.0 * (0.4 - r.y) + 300.0 * (3.0 * r.x).cos()
            })
            .collect();
        let mut b = vec![0.0; sys.unknowns()];
        sys.assembly.system.matrix.mul_vec(&p_true, &mut b);
        sys.assembly.system.rhs.copy_from_slice(&b);
        let mut pressure = vec![0.0; p.len()];
        let info = sys.solve(&cg(1e-8, AMG), &mut pressure).expect("solves");
        let levels = sys.assembly.system.multigrid_levels();
        pressure.iter_mut().for_each(|v| *v = 0.0);
        let jacobi = sys
            .solve(&cg(1e-8, Preconditioner::Jacobi), &mut pressure)
            .expect("solves");
        println!(
            "l0 {l0}: {} unknowns, {} iterations (Jacobi {}), levels {levels:?}",
            info.unknowns, info.iterations, jacobi.iterations
        );
        its.push(info.iterations);
    }
    assert!(
        its[2] as f64 <= 1.5 * its[0] as f64,
        "iterations {its:?} grow with N"
    );
}

#[test]
fn v_cycle_is_symmetric_and_positive() {
    let (_, mut sys) = system(1.0, 0.4, 0.01, 0.1);
    assert_symmetric_positive(&mut sys.assembly.system, 1, 9);
}

/// <M x, y> = <x, M y> to round-off and <M x, x> > 0 for three pairs of
/// random vectors (seeded by `seed`), M the V-cycle a solve with multigrid
/// reuse `reuse` would set up.
fn assert_symmetric_positive(sys: &mut LinearSystem, reuse: usize, seed: u64) {
    let m = sys.n();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut vec = || -> Vec<f64> { (0..m).map(|_| rng.random_range(-1.0..1.0)).collect() };
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    for _ in 0..3 {
        let (x, y) = (vec(), vec());
        let (mut mx, mut my) = (vec![0.0; m], vec![0.0; m]);
        sys.apply_preconditioner(AMG, reuse, &x, &mut mx).unwrap();
        sys.apply_preconditioner(AMG, reuse, &y, &mut my).unwrap();
        let (a, b) = (dot(&mx, &y), dot(&x, &my));
        let scale = dot(&mx, &mx).sqrt() * dot(&y, &y).sqrt();
        println!("<Mx, y> = {a:.15e}, <x, My> = {b:.15e}");
        assert!((a - b).abs() <= 1e-12 * scale, "{a} vs {b}");
        assert!(dot(&mx, &x) > 0.0);
    }
}

/// A hierarchy built on one tank's matrix and reused for the next one's (the
/// same tank with each particle moved by up to 0.01 l0, about a step's
/// motion, its unknowns matched by particle, and one in twenty of them taken
/// as new, so that they have no prolongator row). CG still reaches its
/// tolerance on the new matrix, and the reused cycle is symmetric and positive.
/// Its iterations stay within three of a hierarchy of its own. In this form
/// (the unknowns changed) the reuse saves about a third of a setup, some 7 %
/// of a still-water step, and an iteration costs about 2.3 %
/// (reports/performance.md), so three more is where it stops paying.
/// Measured when written: 13 against 10, at the bound.
#[test]
fn a_reused_hierarchy_preconditions_the_next_matrix() {
    let reuse = cg_reused(1e-8, AMG, 100);
    let (p, mut first) = system(1.0, 0.4, 0.01, 0.1);
    let (_, mut next) = system(1.0, 0.4, 0.01, 0.11);
    let rhs = |sys: &mut ApproximateProjection| {
        let b: Vec<f64> = sys
            .assembly
            .particle_of
            .iter()
            .map(|&i| (3.0 * p.pos[i as usize].x).cos())
            .collect();
        sys.assembly.system.rhs.copy_from_slice(&b);
    };
    rhs(&mut first);
    rhs(&mut next);
    let mut pressure = vec![0.0; p.len()];
    let own = next
        .solve(&cg(1e-8, AMG), &mut pressure)
        .expect("solves")
        .iterations;
    // The first solve builds the hierarchy; the next matrix goes into the
    // same system, which then reuses it.
    first.solve(&reuse, &mut pressure).expect("solves");
    let unknown_of = first.assembly.unknown_of.clone();
    let sys = &mut first.assembly.system;
    let new = &next.assembly.system;
    sys.matrix = new.matrix.clone();
    sys.diag = new.diag.clone();
    sys.rhs = new.rhs.clone();
    sys.x = vec![0.0; new.rhs.len()];
    sys.previous_unknown = next
        .assembly
        .particle_of
        .iter()
        .enumerate()
        .map(|(u, &i)| {
            if u % 20 == 7 {
                u32::MAX
            } else {
                unknown_of[i as usize]
            }
        })
        .collect();
    let stats = sys
        .solve(&reuse, faer::Par::Seq)
        .expect("the reused hierarchy solves");
    println!(
        "{} unknowns: {} iterations with the reused hierarchy, {own} with its own; residual {:.1e}",
        sys.n(),
        stats.iterations,
        stats.residual
    );
    assert!(stats.residual <= 1e-8);
    assert!(
        stats.iterations <= own + 3,
        "{} against {own}",
        stats.iterations
    );
    // From here on the unknowns continue themselves: the cycle stays the same.
    sys.previous_unknown = (0..sys.n() as u32).collect();
    assert_symmetric_positive(sys, 100, 11);
}

/// 40 steps of still water (1.0 × 0.5 m, l0 = 0.5/30) on `threads`
/// threads with AMG-CG at 1e-8, the hierarchy built every `reuse` solves:
/// the particles and the iterations summed.
fn still_water(threads: usize, reuse: usize) -> (Particles, usize) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let l0 = 0.5 / 30.0;
        let mut cfg = SolverConfig::water(l0, 0.1 * l0 / (9.81f64 * 0.5).sqrt());
        cfg.ppe.solver = cg_reused(1e-8, AMG, reuse);
        let p = still_water_tank(1.0, 0.5, 0.7, l0, dummy_layers_for(3.1));
        let mut sim = Simulation::new(p, cfg).unwrap();
        let mut its = 0;
        for _ in 0..40 {
            its += sim.step().unwrap().ppe_iterations;
        }
        (sim.particles, its)
    })
}

/// Still water over 40 steps with the hierarchy built every 8 solves: the
/// same bits at one and two threads, and pressures within 1e-6 ρ g h of
/// those of a hierarchy rebuilt every solve (both solve to 1e-8).
#[test]
fn a_reused_hierarchy_is_deterministic_and_agrees_with_a_rebuilt_one() {
    let ((pa, ia), (pb, ib), (pc, ic)) = (still_water(1, 8), still_water(2, 8), still_water(1, 1));
    let (a, b, c) = (pa.pressure, pb.pressure, pc.pressure);
    let bits = |v: &[f64]| v.iter().map(|p| p.to_bits()).collect::<Vec<_>>();
    let diff = a
        .iter()
        .zip(&c)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    println!("iterations in 40 steps: {ia} (reused, 1 thread), {ib} (2 threads), {ic} (rebuilt); max |Δp| {diff:.2e} Pa");
    assert_eq!(ia, ib);
    assert_eq!(bits(&a), bits(&b));
    assert!(diff < 1e-6 * 1000.0 * 9.81 * 0.5, "{diff} Pa");
}

#[test]
fn results_are_identical_at_one_and_two_threads_with_amg() {
    let ((a, ia), (b, ib)) = (still_water(1, 1), still_water(2, 1));
    println!("{} particles, {ia} / {ib} iterations in 40 steps", a.len());
    let bits = |v: &[Vec2]| {
        v.iter()
            .flat_map(|p| [p.x.to_bits(), p.y.to_bits()])
            .collect::<Vec<_>>()
    };
    assert_eq!(ia, ib);
    assert_eq!(bits(&a.pos), bits(&b.pos));
    assert_eq!(bits(&a.vel), bits(&b.vel));
    assert_eq!(
        a.pressure.iter().map(|p| p.to_bits()).collect::<Vec<_>>(),
        b.pressure.iter().map(|p| p.to_bits()).collect::<Vec<_>>()
    );
}
