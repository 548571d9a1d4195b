//! Still water in a 1.0 m tank, 0.5 m deep: prints, every 0.25 s, the
//! bottom pressure against ρ g h, the kinetic energy of the spurious
//! currents and the solver's figures.
//!
//! `cargo run --release -p mps-core --example still_water -- [--per-depth 20] [--end 2]`

use clap::Parser;
use mps_core::geometry::{dummy_layers_for, still_water_tank};
use mps_core::{Kind, Simulation, SolverConfig, SourceTerm};

/// Runs still water (see the module docs).
#[derive(Parser)]
struct Args {
    /// Resolution: still-water depth over the spacing, h/l0.
    #[arg(long, default_value_t = 20.0)]
    per_depth: f64,
    /// End time, s.
    #[arg(long, default_value_t = 2.0)]
    end: f64,
}

fn main() {
    let args = Args::parse();
    let (per_depth, end) = (args.per_depth, args.end);
    let (width, depth) = (1.0, 0.5);
    let l0 = depth / per_depth;
    let mut cfg = SolverConfig::water(l0, 0.1 * l0 / (9.81 * depth).sqrt());
    cfg.method = cfg.method.with_paper_scheme();
    cfg.ppe.source = SourceTerm::Mixed { gamma: 0.2 };
    let layers = dummy_layers_for(cfg.radii.number_density.max(cfg.radii.laplacian));
    let p = still_water_tank(width, depth, 1.4 * depth, l0, layers);
    let bottom: Vec<usize> = (0..p.len())
        .filter(|&i| {
            p.kind[i] == Kind::Wall
                && p.pos[i].y == 0.0
                && (p.pos[i].x - 0.5 * width).abs() < 0.25 * width
        })
        .collect();
    let mut sim = Simulation::new(p, cfg).expect("valid configuration");
    let rho_g_h = cfg.density * cfg.gravity * depth;
    println!(
        "still water: {} particles ({} fluid), l0 = {l0} m, quartic spline, r_e = 3.1 l0, mixed PPE source (γ = 0.2)",
        sim.particles.len(),
        sim.particles.count(Kind::Fluid)
    );
    let start = std::time::Instant::now();
    let mut next = 0.25;
    while sim.time() < end {
        let rec = sim.step().unwrap_or_else(|e| {
            eprintln!("error: {e}");
            std::process::exit(1)
        });
        if sim.time() >= next {
            next += 0.25;
            let pb = bottom
                .iter()
                .map(|&i| sim.particles.pressure[i])
                .sum::<f64>()
                / bottom.len() as f64;
            println!(
                "t {:5.2} s  p_bottom/ρgh {:.4}  Ek {:.3e} J/m  V_max {:.3} m/s  Δt {:.2e} s  PPE {} it  surface {}",
                rec.time, pb / rho_g_h, rec.kinetic_energy, rec.max_speed, rec.dt, rec.ppe_iterations, rec.surface
            );
        }
    }
    let wall = start.elapsed();
    println!(
        "{} steps in {:.2?}: {:.2} µs per particle-step",
        sim.steps(),
        wall,
        wall.as_secs_f64() * 1e6 / (sim.steps() * sim.particles.len()) as f64
    );
}
