//! A steady-state step allocates nothing: every buffer lives in the
//! simulation's workspace and is reused.

use mps_core::config::ppe::StabilisationOperator;
use mps_core::geometry::{dummy_layers_for, still_water_tank};
use mps_core::ppe::{Preconditioner, Projection};
use mps_core::{LinearSolver, Simulation, SolverConfig, SourceTerm};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// The configurations checked: the paper's scheme with either source and
/// each preconditioner, and the default, the consistent scheme (the exact
/// projection with advective shifting and the initial projection,
/// `docs/method.md` §7.7).
fn cases() -> Vec<(&'static str, SolverConfig)> {
    let l0 = 0.5 / 12.0;
    let default = SolverConfig::water(l0, 0.1 * l0 / (9.81f64 * 0.5).sqrt());
    let mut base = default;
    base.method = base.method.with_paper_scheme();
    let with = |f: &dyn Fn(&mut SolverConfig)| {
        let mut cfg = base;
        f(&mut cfg);
        cfg
    };
    let solver = |pre| LinearSolver::ConjugateGradient {
        tolerance: 1e-8,
        max_iterations: 10_000,
        preconditioner: pre,
        multigrid_reuse: 1,
    };
    vec![
        ("paper scheme", base),
        (
            "mixed source",
            with(&|c| c.ppe.source = SourceTerm::Mixed { gamma: 0.2 }),
        ),
        (
            "Jacobi",
            with(&|c| c.ppe.solver = solver(Preconditioner::Jacobi)),
        ),
        (
            "multigrid",
            with(&|c| c.ppe.solver = solver(Preconditioner::SmoothedAggregation)),
        ),
        (
            "mixed source, multigrid",
            with(&|c| {
                c.ppe.source = SourceTerm::Mixed { gamma: 0.2 };
                c.ppe.solver = solver(Preconditioner::SmoothedAggregation);
            }),
        ),
        ("default (the consistent scheme)", default),
        ("default, multigrid hierarchy rebuilt every solve", {
            let mut cfg = default;
            cfg.ppe.solver = solver(Preconditioner::SmoothedAggregation);
            cfg
        }),
        ("default, linear-residual stabilisation", {
            let mut cfg = default;
            if let Projection::Exact {
                stabilisation_operator,
                ..
            } = &mut cfg.ppe.projection
            {
                *stabilisation_operator = StabilisationOperator::LinearResidual;
            }
            cfg
        }),
    ]
}

#[test]
fn steady_steps_do_not_allocate() {
    let l0 = 0.5 / 12.0;
    for (label, cfg) in cases() {
        let p = still_water_tank(1.0, 0.5, 0.7, l0, dummy_layers_for(3.1));
        let mut sim = Simulation::new(p, cfg).unwrap();
        for _ in 0..200 {
            sim.step().unwrap();
        }
        // Step from inside the pool: called from outside, each step is one job
        // injected into rayon's global queue, which allocates one 1.5 kB
        // block per 63 injections (rayon's amortised cost, not the solver's).
        let during = rayon::scope(|_| {
            let before = ALLOCATIONS.load(Ordering::Relaxed);
            for _ in 0..50 {
                sim.step().unwrap();
            }
            ALLOCATIONS.load(Ordering::Relaxed) - before
        });
        println!("{label}: {during} allocations in 50 steady steps");
        assert_eq!(during, 0, "{label}: {during} allocations in 50 steps");
    }
}
