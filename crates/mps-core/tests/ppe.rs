//! The PPE two ways: a manufactured solution, and the assembled matrix
//! against the Laplacian applied directly. Plus the droplet case.

use mps_core::ppe::{ApproximateProjection, ExactProjection, PpeInput};
use mps_core::{
    Kernel, Kind, LatticeConstants, LinearSolver, NeighbourList, Operators, Particles,
    PressureProjection, Radii, Vec2,
};
mod support;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use support::{jittered_tank, Setup};

/// A still-water tank 0.5 m × 0.3 m with its particles perturbed by
/// ±`jitter` l0 (fluid only) and the surface flags set by β = 0.97.
fn tank(l0: f64, jitter: f64, kernel: Kernel) -> Setup {
    let radii = Radii {
        number_density: 2.1,
        laplacian: 3.1,
    };
    jittered_tank((0.5, 0.3, 0.4), l0, kernel, radii, jitter, 11)
}

fn input<'a>(s: &'a Setup, vel: &'a [Vec2], gravity: f64, dt: f64) -> PpeInput<'a> {
    PpeInput {
        pos: &s.p.pos,
        vel,
        kind: &s.p.kind,
        surface: &s.p.surface,
        number_density: &s.p.number_density,
        gravity,
        start_number_density: &s.p.number_density,
        neighbours: &s.nb,
        ops: &s.ops,
        density: 1000.0,
        dt,
        reference_number_density: &[],
    }
}

fn assemble(s: &Setup, dt: f64) -> ApproximateProjection {
    let mut sys = ApproximateProjection::default();
    sys.assemble(&input(s, &s.p.vel, 9.81, dt));
    sys
}

const SOLVERS: [LinearSolver; 2] = [
    LinearSolver::ConjugateGradient {
        tolerance: 1e-12,
        max_iterations: 5000,
        preconditioner: mps_core::ppe::Preconditioner::Jacobi,
        multigrid_reuse: 1,
    },
    LinearSolver::Cholesky,
];

#[test]
fn matrix_is_symmetric_and_equals_the_laplacian() {
    let s = tank(0.02, 0.1, Kernel::Koshizuka1996);
    let sys = assemble(&s, 1e-3);
    let a = &sys.assembly.system.matrix;
    let m = sys.unknowns();
    assert!(m > 100);
    // One diagonal entry per row, columns strictly increasing.
    for u in 0..m {
        let (cols, _) = a.row(u);
        assert_eq!(
            cols.iter().filter(|&&c| c as usize == u).count(),
            1,
            "row {u}"
        );
        assert!(cols.windows(2).all(|w| w[0] < w[1]), "row {u} not sorted");
    }
    // Symmetry entry by entry.
    for u in 0..m {
        for (c, v) in a.entries(u) {
            let back = a.entries(c).find(|e| e.0 == u).expect("symmetric pattern");
            assert_eq!(back.1, v);
        }
    }
    // A p = −<∇²p> / f for any p that is zero on the surface.
    let mut p = vec![0.0; s.p.len()];
    for (u, &i) in sys.assembly.particle_of.iter().enumerate() {
        p[i as usize] = (u as f64 * 0.37).sin() * 100.0 + s.p.pos[i as usize].y * 50.0;
    }
    let x: Vec<f64> = sys
        .assembly
        .particle_of
        .iter()
        .map(|&i| p[i as usize])
        .collect();
    let mut ax = vec![0.0; m];
    a.mul_vec(&x, &mut ax);
    let f = s.ops.laplacian_factor();
    for (u, &i) in sys.assembly.particle_of.iter().enumerate() {
        let i = i as usize;
        let lap = s
            .ops
            .laplacian(i, &p, &s.p.pos, s.nb.of(i), |j| s.p.kind[j].has_pressure());
        assert!(
            (ax[u] + lap / f).abs() <= 1e-9 * ax[u].abs().max(1.0),
            "row {u}"
        );
    }
}

#[test]
fn manufactured_solution_is_recovered_by_every_solver() {
    let s = tank(0.02, 0.1, Kernel::QuarticSpline);
    let mut sys = assemble(&s, 1e-3);
    let m = sys.unknowns();
    // p_true: hydrostatic plus a smooth wiggle; b = A p_true.
    let p_true: Vec<f64> = sys
        .assembly
        .particle_of
        .iter()
        .map(|&i| {
            let r = s.p.pos[i as usize];
            9810.0 * (0.3 - r.y) + 200.0 * (7.0 * r.x).sin()
        })
        .collect();
    let mut b = vec![0.0; m];
    sys.assembly.system.matrix.mul_vec(&p_true, &mut b);
    sys.assembly.system.rhs.copy_from_slice(&b);
    for solver in SOLVERS {
        let mut pressure = vec![0.0; s.p.len()];
        let info = sys.solve(&solver, &mut pressure).expect("solves");
        let err = sys
            .assembly
            .particle_of
            .iter()
            .zip(&p_true)
            .map(|(&i, t)| (pressure[i as usize] - t).abs())
            .fold(0.0, f64::max);
        println!(
            "{solver:?}: {} unknowns, {} iterations, residual {:.1e}, max error {err:.2e} Pa",
            m, info.iterations, info.residual
        );
        assert!(err < 1e-6 * 9810.0 * 0.3, "{solver:?}: error {err} Pa");
        assert!(info.residual < 1e-11);
        // Surface particles stay at zero.
        for (p, &u) in pressure.iter().zip(&sys.assembly.unknown_of) {
            if u == u32::MAX {
                assert_eq!(*p, 0.0);
            }
        }
    }
}

#[test]
fn non_convergence_is_a_typed_error() {
    let s = tank(0.02, 0.0, Kernel::Koshizuka1996);
    let mut sys = assemble(&s, 1e-3);
    for r in sys.assembly.system.rhs.iter_mut() {
        *r = 1.0;
    }
    let mut pressure = vec![0.0; s.p.len()];
    let solver = LinearSolver::ConjugateGradient {
        tolerance: 1e-12,
        max_iterations: 3,
        preconditioner: mps_core::ppe::Preconditioner::Jacobi,
        multigrid_reuse: 1,
    };
    match sys.solve(&solver, &mut pressure) {
        Err(mps_core::PpeError::NotConverged {
            iterations: 3,
            residual,
            ..
        }) => assert!(residual > 1e-12),
        other => panic!("expected NotConverged, got {other:?}"),
    }
}

#[test]
fn a_droplet_without_surface_is_pinned_not_singular() {
    // A free block of fluid far from the tank, with β = 0 so that no particle
    // counts as surface: its group has no Dirichlet row.
    let l0 = 0.02;
    let mut s = tank(l0, 0.0, Kernel::Koshizuka1996);
    let first = s.p.len();
    for i in 0..6 {
        for k in 0..6 {
            s.p.push(
                Vec2::new(2.0 + i as f64 * l0, 2.0 + k as f64 * l0),
                Vec2::zeros(),
                Kind::Fluid,
            );
        }
    }
    s.nb.build(&s.p.pos);
    for i in 0..s.p.len() {
        s.p.number_density[i] = s.ops.number_density(i, &s.p.pos, s.nb.of(i));
        s.p.surface[i] = i < first && s.p.surface[i];
    }
    let mut sys = assemble(&s, 1e-3);
    for solver in SOLVERS {
        let mut pressure = vec![0.0; s.p.len()];
        let info = sys
            .solve(&solver, &mut pressure)
            .expect("a droplet must not break the solve");
        assert_eq!(info.pinned_groups, 1, "{solver:?}");
        assert!(pressure.iter().all(|p| p.is_finite()));
        // The pinned particle is the droplet's first; its pressure is zero.
        assert_eq!(
            pressure[first],
            0.0,
            "{solver:?}: {:?}",
            &pressure[first..first + 8]
        );
    }
}

#[test]
fn a_neighbour_at_the_edge_of_the_kernel_does_not_corrupt_the_matrix() {
    // Two particles a hair inside r_e where the quartic spline rounds to
    // w ≤ 0: they must not be coupled, and no row may gain an empty slot.
    let l0 = 0.02;
    let ops = Operators::new(
        Kernel::QuarticSpline,
        LatticeConstants::new(Kernel::QuarticSpline, l0, Radii::default()),
    );
    let re = ops.lattice.re_lap;
    let mut r = re;
    while !(r * r < re * re && ops.weight_lap(r) <= 0.0) {
        r = f64::from_bits(r.to_bits() - 1);
        assert!(re - r < 1e-9 * re, "no rounding case found");
    }
    let mut p = Particles::new();
    p.push(Vec2::new(0.0, 0.0), Vec2::zeros(), Kind::Fluid);
    p.push(Vec2::new(r, 0.0), Vec2::zeros(), Kind::Fluid);
    p.push(Vec2::new(r, l0), Vec2::zeros(), Kind::Fluid);
    p.surface = vec![false, false, true];
    p.number_density = vec![1.0; 3];
    let mut nb = NeighbourList::new(ops.lattice.re_max(), 0.0);
    nb.build(&p.pos);
    let s = Setup { p, ops, nb };
    let sys = assemble(&s, 1e-3);
    let a = &sys.assembly.system.matrix;
    for u in 0..sys.unknowns() {
        let row = a.row(u);
        assert_eq!(
            row.0.iter().filter(|&&c| c as usize == u).count(),
            1,
            "row {u}: {row:?}"
        );
        assert!(
            row.1.iter().all(|&v| v != 0.0),
            "row {u} has an empty slot: {row:?}"
        );
    }
}

fn assemble_exact(s: &Setup, vel: &[Vec2], eps: f64) -> ExactProjection {
    // The mixed source with γ = 0: the divergence alone.
    let mut sys = ExactProjection::new(eps, 0.0, 1.0);
    sys.assemble(&input(s, vel, 0.0, 1e-3));
    sys
}

/// The exact projection on a jittered tank with a random u* (and no gravity, so
/// that nothing but the projection acts): the corrected velocity
/// u = u* − (Δt/ρ) G p never has more kinetic energy than u*, and the part
/// of the divergence D u* that is left is the stabilisation's: it vanishes
/// with ε (rms D u / rms D u* over the unknowns).
#[test]
fn exact_projection_removes_the_divergence_and_never_adds_energy() {
    let mut s = tank(0.02, 0.1, Kernel::QuarticSpline);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for i in 0..s.p.len() {
        if s.p.kind[i] == Kind::Fluid {
            s.p.vel[i] = Vec2::new(rng.random_range(-0.1..0.1), rng.random_range(-0.1..0.1));
        }
    }
    let (rho, dt) = (1000.0, 1e-3);
    let fluid: Vec<usize> = s.p.fluid_indices().collect();
    let energy = |v: &[Vec2]| fluid.iter().map(|&i| v[i].norm_squared()).sum::<f64>();
    let rms = |v: &[f64]| (v.iter().map(|d| d * d).sum::<f64>() / v.len() as f64).sqrt();
    let e0 = energy(&s.p.vel);
    let mut left = Vec::new();
    for eps in [1e-6, 1e-3, 0.05] {
        let mut sys = assemble_exact(&s, &s.p.vel, eps);
        let mut p = vec![0.0; s.p.len()];
        sys.solve(&SOLVERS[0], &mut p)
            .expect("the exact projection solves");
        let mut g = vec![Vec2::zeros(); s.p.len()];
        sys.gradient(&mut g);
        let u: Vec<Vec2> = (0..s.p.len())
            .map(|i| s.p.vel[i] - g[i] * (dt / rho))
            .collect();
        let (mut d0, mut d1) = (Vec::new(), Vec::new());
        sys.divergence(&s.p.vel, &mut d0);
        sys.divergence(&u, &mut d1);
        let e1 = energy(&u);
        println!(
            "exact projection, ε = {eps}: |u|² / |u*|² = {:.4}, rms D u / rms D u* = {:.2e} ({} unknowns)",
            e1 / e0,
            rms(&d1) / rms(&d0),
            sys.unknowns()
        );
        assert!(e1 <= e0, "ε = {eps}: kinetic energy grew {e0:e} → {e1:e}");
        left.push((eps, rms(&d1) / rms(&d0)));
    }
    // As ε → 0 the projection removes the divergence: less than 0.1 % of it
    // is left at ε = 1e-6 (measured 3.7e-5; 1.5e-2 at 1e-3, 0.26 at 0.05).
    assert!(left[0].1 < 1e-3, "{:.2e} of the divergence left", left[0].1);
    assert!(left.windows(2).all(|w| w[0].1 < w[1].1));
}

/// The exact projection's divergence is corrected by M_i⁻¹ so that a
/// divergence-free linear velocity field has D u = 0 on the one-sided
/// neighbourhood of the free surface too (where the plain MPS divergence
/// does not vanish). Checked at the fluid particles flagged as surface
/// whose neighbourhood holds no wall or dummy particle.
#[test]
fn exact_projection_divergence_is_exact_for_linear_fields_at_the_surface() {
    let mut s = tank(0.02, 0.1, Kernel::QuarticSpline);
    for i in 0..s.p.len() {
        let r = s.p.pos[i];
        s.p.vel[i] = if s.p.kind[i] == Kind::Fluid {
            Vec2::new(0.3 * r.x + 0.2 * r.y, 0.1 * r.x - 0.3 * r.y)
        } else {
            Vec2::zeros()
        };
    }
    let sys = assemble_exact(&s, &s.p.vel, 0.05);
    let mut d = Vec::new();
    sys.divergence(&s.p.vel, &mut d);
    let (mut worst_exact, mut worst_plain, mut checked) = (0.0f64, 0.0f64, 0);
    for i in s.p.fluid_indices() {
        let clear =
            s.nb.of(i)
                .iter()
                .all(|&j| s.p.kind[j as usize] == Kind::Fluid);
        if !(s.p.surface[i] && clear) {
            continue;
        }
        checked += 1;
        let u = sys.assembly.unknown_of[i] as usize;
        worst_exact = worst_exact.max(d[u].abs());
        let plain = mps_core::ppe::divergence(i, &s.p.vel, &s.p.pos, s.nb.of(i), &s.ops);
        worst_plain = worst_plain.max(plain.abs());
    }
    println!(
        "{checked} surface particles, velocity gradient 0.3 1/s: largest |D u| {worst_exact:.2e} 1/s \
         (corrected), {worst_plain:.2e} 1/s (plain MPS divergence)"
    );
    assert!(checked > 10);
    assert!(worst_exact < 1e-12, "corrected divergence {worst_exact:e}");
}

/// Method §4.4: on particles jittered by ±0.15 l0 at rest (no gravity, so
/// the source is the density term alone), measured from their mean number
/// density, the excess is a little positive here and negative there. The
/// compression-only term of each particle's own excess sums the positive
/// parts; that of the smoothed excess sums the positive parts of
/// neighbourhood means, which a convex mean cannot make larger. Measured:
/// 0.70 of it (the noise is correlated over a spacing: a close pair raises
/// both number densities, so a 3.1 l0 mean removes only part of it).
#[test]
fn the_smoothed_density_excess_does_not_sum_the_particle_scale_noise() {
    use mps_core::config::ppe::DensityExcess;
    let s = jittered_tank(
        (0.5, 0.3, 0.4),
        0.01,
        Kernel::QuarticSpline,
        Radii::default(),
        0.15,
        11,
    );
    let rest = vec![Vec2::zeros(); s.p.len()];
    // The reference is the mean over the fluid with full support, so that
    // the excess has mean zero there (a jittered tank is 1 % denser than the
    // lattice on average, next to its walls most).
    let n0 = s.ops.lattice.n0;
    let full: Vec<f64> = (0..s.p.len())
        .filter(|&i| s.p.kind[i] == Kind::Fluid && s.p.number_density[i] > 0.97 * n0)
        .map(|i| s.p.number_density[i])
        .collect();
    let reference = vec![full.iter().sum::<f64>() / full.len() as f64; s.p.len()];
    let total = |excess: DensityExcess| {
        let mut sys = ExactProjection::new(0.05, 0.2, 1.0).with_density_excess(excess);
        sys.assemble(&PpeInput {
            reference_number_density: &reference,
            ..input(&s, &rest, 0.0, 1e-3)
        });
        let rhs = &sys.assembly.system.rhs;
        assert!(rhs.iter().all(|b| *b >= 0.0), "a compression-only term");
        rhs.iter().sum::<f64>()
    };
    let particle = total(DensityExcess::Particle);
    let smoothed = total(DensityExcess::Smoothed);
    println!(
        "sum of the density term: {particle:.4e} (particle), {smoothed:.4e} (smoothed), ratio {:.3}",
        smoothed / particle
    );
    assert!(particle > 0.0);
    assert!(smoothed < particle, "{smoothed} against {particle}");
}

/// Method §4.5: the stabilisation term S of the exact projection, read as
/// A(2ε) − A(ε) on a jittered tank, applied to a linear pressure field
/// a + b·r over the unknowns. The graph Laplacian's S p is not zero on the
/// one-sided rows (the surface, the bed's and the side walls' rows); the
/// linear residual's vanishes there too, to round-off of A's entries.
#[test]
fn the_linear_residual_stabilisation_costs_a_linear_pressure_field_nothing() {
    use mps_core::config::ppe::StabilisationOperator;
    let s = tank(0.02, 0.1, Kernel::QuarticSpline);
    let worst = |op: StabilisationOperator| {
        let assembled = |eps: f64| {
            let mut sys = ExactProjection::new(eps, 0.0, 1.0).with_stabilisation_operator(op);
            sys.assemble(&input(&s, &s.p.vel, 0.0, 1e-3));
            sys
        };
        let (a1, a2) = (assembled(0.05), assembled(0.1));
        let particle_of = &a1.assembly.particle_of;
        assert_eq!(particle_of, &a2.assembly.particle_of);
        let p: Vec<f64> = particle_of
            .iter()
            .map(|&k| {
                let r = s.p.pos[k as usize];
                3000.0 - 9810.0 * r.y + 500.0 * r.x
            })
            .collect();
        let m = p.len();
        let (mut y1, mut y2) = (vec![0.0; m], vec![0.0; m]);
        a1.assembly.system.matrix.mul_vec(&p, &mut y1);
        a2.assembly.system.matrix.mul_vec(&p, &mut y2);
        // S p against the size of A p's terms (|A| |p| by row).
        let scale = (0..m)
            .map(|u| {
                let a = &a1.assembly.system.matrix;
                a.entries(u).map(|(c, v)| (v * p[c]).abs()).sum::<f64>()
            })
            .fold(0.0f64, f64::max);
        (0..m).map(|u| (y2[u] - y1[u]).abs()).fold(0.0f64, f64::max) / scale
    };
    let (laplacian, linear) = (
        worst(StabilisationOperator::Laplacian),
        worst(StabilisationOperator::LinearResidual),
    );
    println!("largest |S p| / max |A| |p|, linear p: {laplacian:.2e} (graph Laplacian), {linear:.2e} (linear residual)");
    assert!(laplacian > 1e-3, "the graph Laplacian's S p: {laplacian:e}");
    assert!(linear < 1e-12, "the linear residual's S p: {linear:e}");
}
