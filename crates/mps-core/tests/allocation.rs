//! A steady-state step allocates nothing: every buffer lives in the
//! simulation's workspace and is reused.

use mps_core::geometry::{dummy_layers_for, still_water_tank};
use mps_core::ppe::Preconditioner;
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

#[test]
fn steady_steps_do_not_allocate() {
    let l0 = 0.5 / 12.0;
    let cases = [
        (SourceTerm::NumberDensity, None),
        (SourceTerm::Mixed { gamma: 0.2 }, None),
        (SourceTerm::NumberDensity, Some(Preconditioner::Jacobi)),
        (
            SourceTerm::NumberDensity,
            Some(Preconditioner::SmoothedAggregation),
        ),
        (
            SourceTerm::Mixed { gamma: 0.2 },
            Some(Preconditioner::SmoothedAggregation),
        ),
    ];
    // None: the default solver.
    for (source, preconditioner) in cases {
        let mut cfg = SolverConfig::water(l0, 0.1 * l0 / (9.81f64 * 0.5).sqrt());
        cfg.ppe.source = source;
        if let Some(pre) = preconditioner {
            cfg.ppe.solver = LinearSolver::ConjugateGradient {
                tolerance: 1e-8,
                max_iterations: 10_000,
                preconditioner: pre,
            };
        }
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
        println!("{source:?} {preconditioner:?}: {during} allocations in 50 steady steps");
        assert_eq!(
            during, 0,
            "{source:?} {preconditioner:?}: {during} allocations in 50 steps"
        );
    }
}
