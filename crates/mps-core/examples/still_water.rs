//! Still water in a 1.0 m tank, 0.5 m deep: prints the bottom pressure
//! against ρ g h as the water settles.
//!
//! `cargo run --release -p mps-core --example still_water -- [h/l0] [end time s]`

use mps_core::geometry::{dummy_layers_for, still_water_tank};
use mps_core::{Kind, Simulation, SolverConfig};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let per_depth: f64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(20.0);
    let end: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(2.0);
    let (width, depth) = (1.0, 0.5);
    let l0 = depth / per_depth;
    let mut cfg = SolverConfig::water(l0, 0.1 * l0 / (9.81 * depth).sqrt());
    if let Some(k) = args.get(3) {
        cfg.kernel = if k == "classic" {
            mps_core::Kernel::Koshizuka1996
        } else {
            mps_core::Kernel::QuarticSpline
        };
    }
    if let Some(r) = args.get(4) {
        cfg.ppe.relaxation = r.parse().unwrap();
    }
    if let Some(r) = args.get(5) {
        cfg.ppe.compressibility = r.parse().unwrap();
    }
    if let Some(r) = args.get(6) {
        cfg.radii.number_density = r.parse().unwrap();
    }
    if let Some(r) = args.get(7) {
        cfg.radii.laplacian = r.parse().unwrap();
    }
    if let Some(r) = args.get(8).filter(|s| *s != "none") {
        cfg.ppe.source = mps_core::SourceTerm::Mixed {
            gamma: r.parse().unwrap(),
        };
    }
    if args.get(9).map(|s| s == "cmps").unwrap_or(false) {
        cfg.gradient = mps_core::GradientForm::Khayyer2008;
    }
    if let Some(r) = args.get(10) {
        if let mps_core::TimeStep::Adaptive { max_dt, .. } = &mut cfg.time_step {
            *max_dt *= r.parse::<f64>().unwrap();
        }
    }
    if let Some(r) = args.get(11) {
        cfg.surface_beta = r.parse().unwrap();
    }
    if std::env::var("EXCL").is_ok() {
        cfg.dummy_pressure = mps_core::DummyPressure::Excluded;
    }
    if std::env::var("NOCOL").is_ok() {
        cfg.collision = mps_core::Collision::None;
    }
    if std::env::var("NOCLAMP").is_ok() {
        cfg.ppe.clamp_negative = false;
    }
    let layers = dummy_layers_for(cfg.radii.number_density.max(cfg.radii.laplacian));
    let wh: f64 = std::env::var("WH")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1.4);
    let p = still_water_tank(width, depth, depth * wh, l0, layers);
    let bottom: Vec<usize> = (0..p.len())
        .filter(|&i| {
            p.kind[i] == Kind::Wall
                && p.pos[i].y.abs() < 1e-9
                && p.pos[i].x > 0.25 * width
                && p.pos[i].x < 0.75 * width
        })
        .collect();
    let mut sim = Simulation::new(p, cfg).expect("valid config");
    let rho_g_h = cfg.density * cfg.gravity * depth;
    println!(
        "particles {} fluid {} l0 {l0}",
        sim.particles.len(),
        sim.particles.count(Kind::Fluid)
    );
    let mut next = 0.0;
    let t0 = std::time::Instant::now();
    while sim.time() < end {
        let rec = match sim.step() {
            Ok(r) => r,
            Err(e) => {
                eprintln!("error: {e}");
                std::process::exit(1);
            }
        };
        if sim.time() >= next {
            next += 0.25;
            let pb: f64 = bottom
                .iter()
                .map(|&i| sim.particles.pressure[i])
                .sum::<f64>()
                / bottom.len() as f64;
            let ymax = sim
                .particles
                .fluid_indices()
                .map(|i| sim.particles.pos[i].y)
                .fold(f64::MIN, f64::max);
            let (imax, _) = sim
                .particles
                .fluid_indices()
                .map(|i| (i, sim.particles.vel[i].norm()))
                .fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
            print!(
                "at ({:.3},{:.3}) n/n0 {:.3} s {} | ",
                sim.particles.pos[imax].x,
                sim.particles.pos[imax].y,
                sim.particles.number_density[imax] / sim.operators().lattice.n0,
                sim.particles.surface[imax]
            );
            if std::env::var("TOP").is_ok() {
                let mut v: Vec<(usize, f64)> = sim
                    .particles
                    .fluid_indices()
                    .map(|i| (i, sim.particles.vel[i].norm()))
                    .collect();
                v.sort_by(|a, b| b.1.partial_cmp(&a.1).unwrap());
                for &(i, s) in v.iter().take(8) {
                    let p = &sim.particles;
                    println!(
                        "   v {:.3} at ({:.3},{:.3}) n/n0 {:.3} surf {} p {:.0}",
                        s,
                        p.pos[i].x,
                        p.pos[i].y,
                        p.number_density[i] / sim.operators().lattice.n0,
                        p.surface[i],
                        p.pressure[i]
                    );
                }
            }
            println!(
                "t {:.3} dt {:.2e} Cr {:.3} vmax {:.3e} it {} surf {} Ek {:.3e} p_b/ρgh {:.4} ymax {:.4}",
                rec.time, rec.dt, rec.courant, rec.max_speed, rec.ppe_iterations, rec.surface, rec.kinetic_energy, pb / rho_g_h, ymax
            );
        }
    }
    println!("steps {} wall {:.2?}", sim.steps(), t0.elapsed());
}
