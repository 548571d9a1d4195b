//! The dam break, timed: the geometry most public MPS codes
//! ship. Tank 1.0 m wide, walls 0.6 m high; a water column 0.25 m wide and
//! 0.5 m high against the left wall; spacings 0.025, 0.0125 and 0.005 m with
//! fixed Δt 1.0, 0.5 and 0.2 ms (`TimeStep::Fixed`); end time 0.3 s; the
//! classic kernel (`Kernel::Koshizuka1996`) with r_e = 3.1 l0 for the
//! Laplacian and 2.1 l0 for number density and gradient. Everything else is
//! `SolverConfig::water` (Koshizuka collision, inviscid), CG to 1e-8.
//!
//! ```text
//! cargo run --release -p mps-core --example dam_break -- \
//!     [--spacings 0.025,0.0125,0.005] [--preconditioner jacobi|amg|both] \
//!     [--threads 1] [--end 0.3] [--scheme paper|consistent|both] [--multigrid-reuse 8] \
//!     [--skins 0.2]
//! ```
//!
//! `--scheme consistent` (the default) is `Method::with_consistent_scheme`,
//! the solver's default (the exact projection with advective shifting,
//! `docs/method.md` §7.7); `paper` is `Method::with_paper_scheme` (the
//! approximate projection, number-density source, negative pressures
//! clamped, `docs/method.md` §3.3). `--multigrid-reuse N` builds the AMG
//! hierarchy once every N solves (`multigrid_reuse`, `docs/method.md` §5).
//! `--skins` runs each case once per neighbour-list skin (in l0; the lists
//! are rebuilt once a particle has moved half of it, `docs/method.md` §2.1):
//! the skin changes the cost only, so every skin prints the same state hash.
//!
//! Prints one table row per run: particles (walls and dummies included),
//! steps done, µs per particle-step (wall time of `Simulation::step` ÷
//! particles × steps), the PPE solve's share of it (and the AMG setup's
//! share), the steps in which the neighbour lists were rebuilt (at least
//! once), iterations per solve, the other load on the machine, and how the
//! run ended (a step error is printed, not hidden), and a hash of the final
//! state's bits (equal hashes: the same results, bit for bit).

mod support;
use clap::{Parser, ValueEnum};
use mps_core::geometry::{dummy_layers_for, Tank};
use mps_core::ppe::Preconditioner;
use mps_core::{
    Bounds, Kernel, LinearSolver, Particles, Radii, Simulation, SolverConfig, TimeStep, Vec2,
};
use std::time::{Duration, Instant};
use support::{machine_busy_time, process_cpu_time, state_hash};

/// The dam-break particles and solver options at spacing `l0` with Δt `dt`.
fn dam_break(l0: f64, dt: f64, choice: Choice) -> Simulation {
    let Choice {
        pre,
        scheme,
        reuse,
        skin,
    } = choice;
    let radii = Radii {
        number_density: 2.1,
        laplacian: 3.1,
    };
    let mut cfg = SolverConfig::water(l0, dt);
    cfg.kernel = Kernel::Koshizuka1996;
    cfg.radii = radii;
    cfg.time_step = TimeStep::Fixed {
        dt,
        max_courant: 0.5,
    };
    cfg.ppe.solver = LinearSolver::ConjugateGradient {
        tolerance: 1e-8,
        max_iterations: 10_000,
        preconditioner: pre,
        multigrid_reuse: reuse,
    };
    // The water starts at rest: the initial projection has nothing to do.
    cfg.method = match scheme {
        Scheme::Paper => cfg.method.with_paper_scheme(),
        _ => cfg.method.with_consistent_scheme(),
    };
    cfg.skin = skin;
    cfg.bounds = Some(Bounds {
        min: [-0.1, -0.1],
        max: [1.1, 2.0],
    });
    let tank = Tank {
        width: 1.0,
        wall_height: 0.6,
        l0,
        dummy_layers: dummy_layers_for(radii.laplacian.max(radii.number_density)),
    };
    let mut p = Particles::new();
    tank.add_fluid(&mut p, 0.0, 0.25, |_| 0.5, |_, _| Vec2::zeros());
    tank.add_walls(&mut p);
    Simulation::new(p, cfg).expect("valid config")
}

struct Row {
    l0: f64,
    pre: Preconditioner,
    scheme: Scheme,
    skin: f64,
    particles: usize,
    fluid: usize,
    steps: usize,
    rebuild_steps: usize,
    wall: Duration,
    stages: mps_core::StageTimes,
    iterations: usize,
    max_iterations: usize,
    others: Option<Duration>,
    outcome: String,
    hash: u64,
}

/// The run's solver choices.
#[derive(Clone, Copy)]
struct Choice {
    pre: Preconditioner,
    scheme: Scheme,
    reuse: usize,
    /// Neighbour-list skin, in l0.
    skin: f64,
}

fn run(l0: f64, dt: f64, end: f64, choice: Choice, threads: usize) -> Row {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool");
    pool.install(|| {
        let mut sim = dam_break(l0, dt, choice);
        let mut row = Row {
            l0,
            pre: choice.pre,
            scheme: choice.scheme,
            skin: choice.skin,
            particles: sim.particles.len(),
            fluid: sim.particles.count(mps_core::Kind::Fluid),
            steps: 0,
            rebuild_steps: 0,
            wall: Duration::ZERO,
            stages: mps_core::StageTimes::default(),
            iterations: 0,
            max_iterations: 0,
            others: None,
            outcome: "completed".into(),
            hash: 0,
        };
        let n_steps = (end / dt).round() as usize;
        let (cpu0, busy0) = (process_cpu_time(), machine_busy_time());
        // Where the lists were last built, compared after each step, untimed.
        let mut built_at = sim.neighbours().built_at().to_vec();
        for _ in 0..n_steps {
            let t = Instant::now();
            match sim.step() {
                Ok(rec) => {
                    row.wall += t.elapsed();
                    if sim.neighbours().built_at() != built_at.as_slice() {
                        row.rebuild_steps += 1;
                        built_at.clear();
                        built_at.extend_from_slice(sim.neighbours().built_at());
                    }
                    row.steps += 1;
                    row.stages += rec.timing;
                    row.iterations += rec.ppe_iterations;
                    row.max_iterations = row.max_iterations.max(rec.ppe_iterations);
                }
                Err(e) => {
                    row.outcome = format!("stopped at t = {:.4} s: {e}", sim.time());
                    break;
                }
            }
        }
        row.hash = state_hash(&sim.particles);
        row.others = machine_busy_time()
            .zip(busy0)
            .zip(process_cpu_time().zip(cpu0))
            .map(|((b, a), (c1, c0))| b.saturating_sub(a).saturating_sub(c1.saturating_sub(c0)));
        row
    })
}

/// The preconditioners of `--preconditioner`.
#[derive(Clone, Copy, ValueEnum)]
enum PreconditionerArg {
    /// Jacobi (diagonal).
    Jacobi,
    /// Smoothed-aggregation multigrid.
    Amg,
    /// Both, one after the other.
    Both,
}

/// The schemes of `--scheme`.
#[derive(Clone, Copy, PartialEq, Debug, ValueEnum)]
enum Scheme {
    /// The approximate projection with the number-density source (the paper's).
    Paper,
    /// The exact projection with advective shifting (the solver's default).
    Consistent,
    /// Both, one after the other.
    Both,
}

/// Times the dam break (see the module docs).
#[derive(Parser)]
struct Args {
    /// Particle spacings l0, m.
    #[arg(long, value_delimiter = ',', default_value = "0.025,0.0125,0.005")]
    spacings: Vec<f64>,
    /// CG preconditioner.
    #[arg(long, value_enum, default_value = "both")]
    preconditioner: PreconditionerArg,
    /// Threads.
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// End time, s.
    #[arg(long, default_value_t = 0.3)]
    end: f64,
    /// Scheme.
    #[arg(long, value_enum, default_value = "consistent")]
    scheme: Scheme,
    /// Solves per build of the AMG hierarchy (1: rebuilt every solve).
    #[arg(long, default_value_t = mps_core::config::ppe::DEFAULT_MULTIGRID_REUSE)]
    multigrid_reuse: usize,
    /// Neighbour-list skins, in l0 (default: the solver's).
    #[arg(long, value_delimiter = ',')]
    skins: Option<Vec<f64>>,
}

fn main() {
    let args = Args::parse();
    let (spacings, threads, end) = (args.spacings, args.threads, args.end);
    let pres = match args.preconditioner {
        PreconditionerArg::Jacobi => vec![Preconditioner::Jacobi],
        PreconditionerArg::Amg => vec![Preconditioner::SmoothedAggregation],
        PreconditionerArg::Both => {
            vec![Preconditioner::Jacobi, Preconditioner::SmoothedAggregation]
        }
    };
    let schemes = match args.scheme {
        Scheme::Both => vec![Scheme::Paper, Scheme::Consistent],
        s => vec![s],
    };
    let reuse = args.multigrid_reuse;
    let skins = args
        .skins
        .unwrap_or_else(|| vec![mps_core::Method::default().skin]);
    // The solver's own check of the option, before any run starts.
    for &skin in &skins {
        let method = mps_core::Method {
            skin,
            ..SolverConfig::water(1.0, 1.0).method
        };
        if let Err(e) = method.validate() {
            eprintln!("--skins: {e}");
            std::process::exit(2);
        }
    }
    println!(
        "dam break, {threads} thread(s), end time {end} s, multigrid hierarchy built every {reuse} solve(s)"
    );
    println!(
        "| spacing m | Δt ms | scheme | preconditioner | particles | fluid | steps | µs/particle-step | \
         ms/step | PPE solve % | AMG setup % | neighbours % | predict % | ppe_assembly % | correct % | \
         skin l0 | steps rebuilding lists | iterations/solve (max) | other load (cores) | outcome | state hash |"
    );
    println!(
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for &l0 in &spacings {
        // The pairs (l0, Δt) timed: 0.025 → 1.0 ms, 0.0125 → 0.5 ms, 0.005 → 0.2 ms.
        let dt = 0.04 * l0;
        for ((&scheme, &pre), &skin) in schemes
            .iter()
            .flat_map(|s| pres.iter().map(move |p| (s, p)))
            .flat_map(|sp| skins.iter().map(move |k| (sp, k)))
        {
            let choice = Choice {
                pre,
                scheme,
                reuse,
                skin,
            };
            let r = run(l0, dt, end, choice, threads);
            let w = r.wall.as_secs_f64();
            println!(
                "| {} | {:.2} | {:?} | {:?} | {} | {} | {} | {:.2} | {:.2} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {} | {} | {:.1} ({}) | {:.2} | {} | {:016x} |",
                r.l0,
                dt * 1e3,
                r.scheme,
                r.pre,
                r.particles,
                r.fluid,
                r.steps,
                w * 1e6 / (r.steps.max(1) * r.particles) as f64,
                w * 1e3 / r.steps.max(1) as f64,
                100.0 * r.stages.ppe_solve.as_secs_f64() / w,
                100.0 * r.stages.ppe_setup.as_secs_f64() / w,
                100.0 * r.stages.neighbours.as_secs_f64() / w,
                100.0 * r.stages.predict.as_secs_f64() / w,
                100.0 * r.stages.ppe_assembly.as_secs_f64() / w,
                100.0 * r.stages.correct.as_secs_f64() / w,
                r.skin,
                r.rebuild_steps,
                r.iterations as f64 / r.steps.max(1) as f64,
                r.max_iterations,
                r.others.map_or(f64::NAN, |o| o.as_secs_f64() / w),
                r.outcome,
                r.hash,
            );
        }
    }
}
