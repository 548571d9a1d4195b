//! Benchmarks of the stages of the MPS step on still-water tanks of about
//! 2 k, 10 k and 50 k particles (walls and dummies included):
//!
//! - `neighbours/<size>`: `NeighbourList::build` on the settled positions;
//! - `ppe_assembly/<size>`: `ApproximateProjection::assemble` with the settled n* and
//!   surface flags;
//! - `ppe_solve/{pcg_cold,pcg_warm,cholesky}/<size>`: its `solve` with
//!   the Jacobi-PCG from p = 0 and from the pressure of the step
//!   before, and with `LinearSolver::Cholesky`;
//! - `ppe_solve/{amg_cold,amg_warm}/<size>`: the same with
//!   `Preconditioner::SmoothedAggregation` (hierarchy setup included, as in
//!   a step);
//! - `ppe_assembly_exact/<size>`: `ExactProjection::assemble` (GᵀG + ε K
//!   and its right-hand side, `docs/method.md` §4.2) on the same input;
//! - `csr_product/{four_rows,one_row}/<size>`: A x with the A that
//!   `ExactProjection::assemble` builds there, by
//!   `CsrMatrix::rows_dot_interleaved` (four rows side by side) and by one
//!   `row_dot` per row (the same bits), on the calling thread: where the two
//!   cross sets `linsolve::csr::INTERLEAVED_MAX_ENTRIES`;
//! - `step/<size>`, `step_amg/<size>`: one full `Simulation::step` with
//!   Jacobi and with AMG, each iteration on a fresh clone of the settled
//!   simulation (the clone is not timed);
//! - `step_consistent/<size>`: the same with
//!   `Method::with_consistent_scheme` (exact projection, advective shifting),
//!   from the same settled particles (its first step, so the initial
//!   projection's solve is timed as well).
//!
//! Every stage runs on a rayon worker (`rayon::scope`), as inside
//! `Simulation::step`; `ppe_solve/pcg_cold_outside_pool/{2k,10k}` calls the
//! solve from the main thread instead, to show what that costs.
//!
//! Throughput is per particle, so criterion prints particles per second.
//! Each tank is 2:1, walls 1.2 × depth high, `SolverConfig::water` with the
//! paper's scheme (`Method::with_paper_scheme`, Jacobi-PCG),
//! settled for `SETTLE` steps from the initial lattice. Fixtures are built
//! lazily, so a filter (`cargo bench --bench step -- step/2k`) only settles
//! the tanks it needs.
//!
//! ```text
//! RAYON_NUM_THREADS=1 cargo bench -p mps-core --bench step -- --save-baseline t1
//! RAYON_NUM_THREADS=2 cargo bench -p mps-core --bench step -- --save-baseline t2
//! ```

use criterion::measurement::WallTime;
use criterion::{
    criterion_group, criterion_main, BatchSize, BenchmarkGroup, Criterion, SamplingMode, Throughput,
};
use mps_core::geometry::{dummy_layers_for, still_water_tank};
use mps_core::ppe::{ApproximateProjection, PpeInput, PpeSystem, Preconditioner};
use mps_core::{LinearSolver, NeighbourList, PressureProjection, Simulation, SolverConfig};
use std::hint::black_box;
use std::sync::OnceLock;
use std::time::Duration;

/// Tank depth in spacings for each size: 2 064, 10 115 and 50 018 particles.
const SIZES: [(&str, usize); 3] = [("2k", 28), ("10k", 67), ("50k", 154)];

/// Steps run from the initial lattice before anything is measured.
const SETTLE: usize = 30;

struct Fixture {
    /// The settled simulation.
    sim: Simulation,
    /// Pressure after the step before the last one (the warm start of the
    /// system assembled from the last step's state).
    previous_pressure: Vec<f64>,
    /// Δt of the next step, s.
    dt: f64,
}

impl Fixture {
    fn new(name: &str, per_depth: usize) -> Self {
        let depth = 0.5;
        let l0 = depth / per_depth as f64;
        let mut cfg = SolverConfig::water(l0, 0.1 * l0 / (9.81 * depth).sqrt());
        cfg.method = cfg.method.with_paper_scheme();
        cfg.ppe.solver = JACOBI;
        let layers = dummy_layers_for(cfg.radii.number_density.max(cfg.radii.laplacian));
        let p = still_water_tank(2.0 * depth, depth, 1.2 * depth, l0, layers);
        let mut sim = Simulation::new(p, cfg).expect("valid config");
        for _ in 1..SETTLE {
            sim.step().expect("settling step");
        }
        let previous_pressure = sim.particles.pressure.clone();
        let rec = sim.step().expect("settling step");
        let dt = sim.next_dt();
        let fx = Self {
            sim,
            previous_pressure,
            dt,
        };
        let mut sys = fx.system();
        let pcg = JACOBI;
        let cold = sys.solve(&pcg, &mut fx.zeros()).expect("cold solve");
        let warm = sys
            .solve(&pcg, &mut fx.previous_pressure.clone())
            .expect("warm solve");
        eprintln!(
            "fixture {name}: {} particles, {} unknowns, {} neighbour entries; \
             last settling step {} iterations; PCG cold {} / warm {} iterations",
            fx.sim.particles.len(),
            cold.unknowns,
            fx.sim.neighbours().indices.len(),
            rec.ppe_iterations,
            cold.iterations,
            warm.iterations,
        );
        fx
    }

    fn input(&self) -> PpeInput<'_> {
        let p = &self.sim.particles;
        let cfg = self.sim.config();
        PpeInput {
            pos: &p.pos,
            vel: &p.vel,
            kind: &p.kind,
            surface: &p.surface,
            number_density: &p.number_density,
            gravity: 9.81,
            // Only read by the mixed source; the default source ignores it.
            start_number_density: &p.number_density,
            neighbours: self.sim.neighbours(),
            ops: self.sim.operators(),
            density: cfg.density,
            dt: self.dt,
            reference_number_density: &[],
        }
    }

    /// The approximate projection with the fixture's options, not assembled.
    fn projection(&self) -> ApproximateProjection {
        let cfg = self.sim.config();
        ApproximateProjection::new(
            cfg.ppe.source,
            cfg.ppe.relaxation,
            cfg.ppe.compressibility,
            cfg.gradient,
            cfg.gradient_correction,
        )
    }

    fn system(&self) -> ApproximateProjection {
        let mut sys = self.projection();
        sys.assemble(&self.input());
        sys
    }

    fn zeros(&self) -> Vec<f64> {
        vec![0.0; self.sim.particles.len()]
    }
}

/// Runs `f` on a worker of the global rayon pool, as `Simulation::step`
/// runs its stages, so that the parallel loops inside are not each injected
/// into the pool from outside (which costs a thread wake-up per loop).
fn on_pool<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    rayon::scope(|_| f())
}

/// Jacobi-PCG at 1e-8 (the solver the fixtures settle with).
const JACOBI: LinearSolver = LinearSolver::ConjugateGradient {
    tolerance: 1e-8,
    max_iterations: 10_000,
    preconditioner: Preconditioner::Jacobi,
    multigrid_reuse: 1,
};

/// AMG-PCG at 1e-8.
const AMG: LinearSolver = LinearSolver::ConjugateGradient {
    tolerance: 1e-8,
    max_iterations: 10_000,
    preconditioner: Preconditioner::SmoothedAggregation,
    multigrid_reuse: 1,
};

static FIXTURES: [OnceLock<Fixture>; 3] = [OnceLock::new(), OnceLock::new(), OnceLock::new()];

fn fixture(k: usize) -> &'static Fixture {
    FIXTURES[k].get_or_init(|| Fixture::new(SIZES[k].0, SIZES[k].1))
}

/// Particle counts without building anything (for `Throughput`), from the
/// same lattice rule as `still_water_tank`.
fn particles_of(per_depth: usize) -> u64 {
    let depth = 0.5;
    let l0 = depth / per_depth as f64;
    let layers = dummy_layers_for(SolverConfig::water(l0, 1.0).radii.laplacian);
    still_water_tank(2.0 * depth, depth, 1.2 * depth, l0, layers).len() as u64
}

/// A group with small samples (10) and short times, so the whole bench
/// runs in a few minutes; `flat` for the stages that take milliseconds.
fn configure<'a>(c: &'a mut Criterion, name: &str, flat: bool) -> BenchmarkGroup<'a, WallTime> {
    let mut g = c.benchmark_group(name);
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    if flat {
        g.sampling_mode(SamplingMode::Flat);
    }
    g
}

fn neighbours(c: &mut Criterion) {
    let mut g = configure(c, "neighbours", false);
    for (k, &(name, per_depth)) in SIZES.iter().enumerate() {
        g.throughput(Throughput::Elements(particles_of(per_depth)));
        g.bench_function(name, |b| {
            let fx = fixture(k);
            let pos = &fx.sim.particles.pos;
            let cfg = fx.sim.config();
            let mut nb = NeighbourList::new(fx.sim.neighbours().radius(), cfg.skin * cfg.l0);
            b.iter(|| on_pool(|| nb.build(black_box(pos))));
        });
    }
    g.finish();
}

/// The group `group`: the assembly of the projection of the fixture's
/// options changed by `tweak`, on the settled input.
fn assembly_group(c: &mut Criterion, group: &str, tweak: fn(&mut SolverConfig)) {
    let mut g = configure(c, group, false);
    for (k, &(name, per_depth)) in SIZES.iter().enumerate() {
        g.throughput(Throughput::Elements(particles_of(per_depth)));
        g.bench_function(name, |b| {
            let fx = fixture(k);
            let input = fx.input();
            let mut cfg = *fx.sim.config();
            tweak(&mut cfg);
            let mut sys = PpeSystem::new(&cfg);
            b.iter(|| on_pool(|| sys.get_mut().assemble(black_box(&input))));
        });
    }
    g.finish();
}

fn ppe_assembly(c: &mut Criterion) {
    assembly_group(c, "ppe_assembly", |_| {});
    assembly_group(c, "ppe_assembly_exact", |cfg| {
        cfg.method = cfg.method.with_consistent_scheme();
    });
}

fn csr_product(c: &mut Criterion) {
    let mut g = configure(c, "csr_product", false);
    for (k, &(name, per_depth)) in SIZES.iter().enumerate() {
        g.throughput(Throughput::Elements(particles_of(per_depth)));
        // The consistent scheme's A, built once per size when first needed.
        let matrix = OnceLock::new();
        let a = || {
            matrix.get_or_init(|| {
                let fx = fixture(k);
                let mut cfg = *fx.sim.config();
                cfg.method = cfg.method.with_consistent_scheme();
                let mut sys = PpeSystem::new(&cfg);
                on_pool(|| sys.get_mut().assemble(&fx.input()));
                sys.get_mut().assembly().system.matrix.clone()
            })
        };
        g.bench_function(format!("four_rows/{name}"), |b| {
            let a = a();
            let x: Vec<f64> = (0..a.n()).map(|i| (i as f64).sin()).collect();
            let mut y = vec![0.0; a.n()];
            b.iter(|| a.rows_dot_interleaved(0, black_box(&x), &mut y));
        });
        g.bench_function(format!("one_row/{name}"), |b| {
            let a = a();
            let x: Vec<f64> = (0..a.n()).map(|i| (i as f64).sin()).collect();
            let mut y = vec![0.0; a.n()];
            b.iter(|| {
                for (i, yi) in y.iter_mut().enumerate() {
                    *yi = a.row_dot(i, black_box(&x));
                }
            });
        });
    }
    g.finish();
}

fn ppe_solve(c: &mut Criterion) {
    let mut g = configure(c, "ppe_solve", true);
    let pcg = JACOBI;
    for (k, &(name, per_depth)) in SIZES.iter().enumerate() {
        g.throughput(Throughput::Elements(particles_of(per_depth)));
        g.bench_function(format!("amg_cold/{name}"), |b| {
            let fx = fixture(k);
            let mut sys = fx.system();
            b.iter_batched_ref(
                || fx.zeros(),
                |p| on_pool(|| sys.solve(&AMG, p).expect("solve")),
                BatchSize::PerIteration,
            );
        });
        g.bench_function(format!("amg_warm/{name}"), |b| {
            let fx = fixture(k);
            let mut sys = fx.system();
            b.iter_batched_ref(
                || fx.previous_pressure.clone(),
                |p| on_pool(|| sys.solve(&AMG, p).expect("solve")),
                BatchSize::PerIteration,
            );
        });
        g.bench_function(format!("pcg_cold/{name}"), |b| {
            let fx = fixture(k);
            let mut sys = fx.system();
            b.iter_batched_ref(
                || fx.zeros(),
                |p| on_pool(|| sys.solve(&pcg, p).expect("solve")),
                BatchSize::PerIteration,
            );
        });
        g.bench_function(format!("pcg_warm/{name}"), |b| {
            let fx = fixture(k);
            let mut sys = fx.system();
            b.iter_batched_ref(
                || fx.previous_pressure.clone(),
                |p| on_pool(|| sys.solve(&pcg, p).expect("solve")),
                BatchSize::PerIteration,
            );
        });
        if k < 2 {
            // The same solve called from the main thread, as a library user
            // would: each of PCG's parallel loops is then injected into the
            // pool from outside.
            g.bench_function(format!("pcg_cold_outside_pool/{name}"), |b| {
                let fx = fixture(k);
                let mut sys = fx.system();
                b.iter_batched_ref(
                    || fx.zeros(),
                    |p| sys.solve(&pcg, p).expect("solve"),
                    BatchSize::PerIteration,
                );
            });
        }
        g.bench_function(format!("cholesky/{name}"), |b| {
            let fx = fixture(k);
            let mut sys = fx.system();
            b.iter_batched_ref(
                || fx.zeros(),
                |p| on_pool(|| sys.solve(&LinearSolver::Cholesky, p).expect("solve")),
                BatchSize::PerIteration,
            );
        });
    }
    g.finish();
}

fn step(c: &mut Criterion) {
    let mut g = configure(c, "step", true);
    for (k, &(name, per_depth)) in SIZES.iter().enumerate() {
        g.throughput(Throughput::Elements(particles_of(per_depth)));
        g.bench_function(name, |b| {
            let fx = fixture(k);
            b.iter_batched_ref(
                || fx.sim.clone(),
                |sim| sim.step().expect("step"),
                BatchSize::PerIteration,
            );
        });
    }
    g.finish();
    step_group(c, "step_amg", |_| {});
    step_group(c, "step_consistent", |cfg| {
        cfg.method = cfg.method.with_consistent_scheme();
    });
}

/// The group `group`: one step of a new simulation of the settled
/// particles with AMG and the fixture's options changed by `tweak`.
fn step_group(c: &mut Criterion, group: &str, tweak: fn(&mut SolverConfig)) {
    let mut g = configure(c, group, true);
    for (k, &(name, per_depth)) in SIZES.iter().enumerate() {
        g.throughput(Throughput::Elements(particles_of(per_depth)));
        g.bench_function(name, |b| {
            let fx = fixture(k);
            let mut cfg = *fx.sim.config();
            cfg.ppe.solver = AMG;
            tweak(&mut cfg);
            b.iter_batched_ref(
                || Simulation::new(fx.sim.particles.clone(), cfg).expect("valid config"),
                |sim| sim.step().expect("step"),
                BatchSize::PerIteration,
            );
        });
    }
    g.finish();
}

criterion_group!(
    benches,
    neighbours,
    ppe_assembly,
    csr_product,
    ppe_solve,
    step
);
criterion_main!(benches);
