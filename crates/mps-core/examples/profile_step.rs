//! Profile of the full time step on still-water tanks of ~2 k, 10 k, 50 k
//! (and optionally 200 k) particles, on 1 and 2 threads: µs per
//! particle-step, the share of each stage of `StepRecord::timing`, PPE
//! iterations per solve, and the fitted exponents of time per step ∝ N^α and
//! iterations ∝ N^α. Used for `reports/performance.md`.
//!
//! ```text
//! cargo run --release -p mps-core --example profile_step -- \
//!     [--sizes 2k,10k,50k] [--threads 1,2] [--steps 200] [--settle 20] \
//!     [--solver pcg|cholesky] [--preconditioner jacobi|amg] [--tolerance 1e-8] \
//!     [--projection approximate|mixed|exact|default] [--multigrid-reuse 1]
//! ```
//!
//! Every tank is 2:1 (width = 2 × depth), walls 1.2 × depth high, with the
//! dummy layers `dummy_layers_for(r_e)` and `SolverConfig::water` with the
//! paper's scheme (`Method::with_paper_scheme`: quartic spline, r_e = 3.1 l0,
//! no shifting, CG at 1e-8 with the default multigrid
//! preconditioner unless `--preconditioner jacobi`, warm start). The first
//! `--settle` steps from the initial lattice are run but not measured.
//! `--solver`, `--preconditioner` and `--tolerance` change only
//! `cfg.ppe.solver` (`amg` = `Preconditioner::SmoothedAggregation`).
//! `--projection mixed` (or `approximate`) is the approximate projection with the mixed source
//! (γ = 0.2), `exact` the exact projection with that source
//! (`ppe::Projection::Exact`, negative pressures kept): the pair compares the
//! two projections at the same source. `default` is the solver's default,
//! the consistent scheme (`Method::default()`, `docs/method.md` §7.7: the
//! exact projection with the mixed source and advective shifting, which is
//! nearly idle in still water since it scales with |u| Δt).
//! Sizes: 2k, 10k, 50k, 100k, 200k, 500k, 1m.

mod support;
use clap::{Parser, ValueEnum};
use mps_core::geometry::{dummy_layers_for, still_water_tank};
use mps_core::ppe::{Preconditioner, Projection};
use mps_core::{Kind, LinearSolver, Simulation, SolverConfig, SourceTerm, StageTimes};
use std::time::{Duration, Instant};
use support::{machine_busy_time, process_cpu_time};

/// Tank depth in spacings for each named size (total particles, walls and
/// dummies included: 2 064, 10 115, 50 018, 100 480, 199 892, ~500 k, ~1 M).
const SIZES: [(&str, usize); 7] = [
    ("2k", 28),
    ("10k", 67),
    ("50k", 154),
    ("100k", 220),
    ("200k", 312),
    ("500k", 495),
    ("1m", 700),
];

/// A settled-from-rest still-water simulation with `per_depth` spacings of depth.
fn tank(per_depth: usize, pr: Protocol) -> Simulation {
    let depth = 0.5;
    let l0 = depth / per_depth as f64;
    let mut cfg = SolverConfig::water(l0, 0.1 * l0 / (9.81 * depth).sqrt());
    match pr.scheme {
        Scheme::Paper => cfg.method = cfg.method.with_paper_scheme(),
        Scheme::PaperWith(projection) => {
            cfg.method = cfg.method.with_paper_scheme();
            cfg.ppe.source = SourceTerm::Mixed { gamma: 0.2 };
            cfg.ppe.projection = projection;
            cfg.ppe.clamp_negative = projection == Projection::Approximate;
        }
        Scheme::Default => {}
    }
    cfg.ppe.solver = pr.solver;
    let layers = dummy_layers_for(cfg.radii.number_density.max(cfg.radii.laplacian));
    let p = still_water_tank(2.0 * depth, depth, 1.2 * depth, l0, layers);
    Simulation::new(p, cfg).expect("valid config")
}

struct Row {
    size: &'static str,
    threads: usize,
    particles: usize,
    fluid: usize,
    unknowns: usize,
    steps: usize,
    wall: Duration,
    /// CPU time of the process over the measured steps (all threads), if known.
    cpu: Option<Duration>,
    /// CPU time every other process took meanwhile (from `/proc/stat`).
    others: Option<Duration>,
    stages: StageTimes,
    iterations: usize,
    max_iterations: usize,
    /// Time of one extra `next_dt` call per step (its `max_fluid_speed`
    /// pass is what a cached maximum speed would save).
    next_dt: Duration,
}

impl Row {
    fn us_per_particle_step(&self) -> f64 {
        self.wall.as_secs_f64() * 1e6 / (self.steps * self.particles) as f64
    }
    fn ms_per_step(&self) -> f64 {
        self.wall.as_secs_f64() * 1e3 / self.steps as f64
    }
    fn mean_iterations(&self) -> f64 {
        self.iterations as f64 / self.steps as f64
    }
    /// CPU ms per step (all threads); on one thread, ms/step minus the time
    /// the process waited for a core.
    fn cpu_ms_per_step(&self) -> f64 {
        self.cpu
            .map(|c| c.as_secs_f64() * 1e3 / self.steps as f64)
            .unwrap_or(f64::NAN)
    }
    /// Cores' worth of CPU that other processes used during the run.
    fn other_load(&self) -> f64 {
        self.others
            .map(|c| c.as_secs_f64() / self.wall.as_secs_f64())
            .unwrap_or(f64::NAN)
    }
    fn share(&self, d: Duration) -> f64 {
        100.0 * d.as_secs_f64() / self.wall.as_secs_f64()
    }
}

/// What to run: steps, settling steps and the PPE solver.
#[derive(Clone, Copy)]
struct Protocol {
    settle: usize,
    steps: usize,
    solver: LinearSolver,
    scheme: Scheme,
}

/// The scheme of a run.
#[derive(Debug, Clone, Copy)]
enum Scheme {
    /// The paper's (the number-density source of `docs/method.md` §3.3).
    Paper,
    /// The paper's with this projection and the mixed source.
    PaperWith(Projection),
    /// The solver's default (`Method::default()`).
    Default,
}

fn run(size: &'static str, per_depth: usize, threads: usize, pr: Protocol) -> Row {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool");
    pool.install(|| {
        let mut sim = tank(per_depth, pr);
        for _ in 0..pr.settle {
            sim.step().expect("settling step");
        }
        let mut row = Row {
            size,
            threads,
            particles: sim.particles.len(),
            fluid: sim.particles.count(Kind::Fluid),
            unknowns: 0,
            steps: pr.steps,
            wall: Duration::ZERO,
            cpu: None,
            others: None,
            stages: StageTimes::default(),
            iterations: 0,
            max_iterations: 0,
            next_dt: Duration::ZERO,
        };
        let (cpu0, busy0) = (process_cpu_time(), machine_busy_time());
        for _ in 0..pr.steps {
            let t = Instant::now();
            std::hint::black_box(sim.next_dt());
            row.next_dt += t.elapsed();
            let t = Instant::now();
            let rec = sim.step().expect("step");
            row.wall += t.elapsed();
            row.stages += rec.timing;
            row.iterations += rec.ppe_iterations;
            row.max_iterations = row.max_iterations.max(rec.ppe_iterations);
            row.unknowns = rec.ppe_unknowns;
        }
        row.cpu = process_cpu_time()
            .zip(cpu0)
            .map(|(b, a)| b.saturating_sub(a));
        row.others = machine_busy_time()
            .zip(busy0)
            .zip(row.cpu)
            .map(|((b, a), own)| b.saturating_sub(a).saturating_sub(own));
        row
    })
}

/// Least-squares slope of ln y against ln x.
fn slope(points: &[(f64, f64)]) -> f64 {
    let n = points.len() as f64;
    let (lx, ly): (Vec<f64>, Vec<f64>) = points.iter().map(|&(x, y)| (x.ln(), y.ln())).unzip();
    let mx = lx.iter().sum::<f64>() / n;
    let my = ly.iter().sum::<f64>() / n;
    let sxy: f64 = lx.iter().zip(&ly).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = lx.iter().map(|x| (x - mx) * (x - mx)).sum();
    sxy / sxx
}

/// The linear solver of `--solver`.
#[derive(Clone, Copy, ValueEnum)]
enum SolverArg {
    /// Preconditioned conjugate gradient.
    Pcg,
    /// faer's sparse Cholesky.
    Cholesky,
}

/// The preconditioner of `--preconditioner`.
#[derive(Clone, Copy, ValueEnum)]
enum PreconditionerArg {
    /// Jacobi (diagonal).
    Jacobi,
    /// Smoothed-aggregation multigrid.
    #[value(alias = "smoothed_aggregation")]
    Amg,
}

/// The projection of `--projection`.
#[derive(Clone, Copy, ValueEnum)]
enum ProjectionArg {
    /// The approximate projection with the mixed source.
    #[value(alias = "approximate")]
    Mixed,
    /// The exact projection with the mixed source.
    Exact,
    /// The solver's default, the consistent scheme.
    Default,
}

/// Profiles the time step on still-water tanks (see the module docs).
#[derive(Parser)]
struct Args {
    /// Tank sizes: 2k, 10k, 50k, 100k, 200k, 500k, 1m.
    #[arg(long, value_delimiter = ',', default_value = "2k,10k,50k")]
    sizes: Vec<String>,
    /// Thread counts.
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    threads: Vec<usize>,
    /// Measured steps.
    #[arg(long, default_value_t = 200)]
    steps: usize,
    /// Steps run before measuring.
    #[arg(long, default_value_t = 20)]
    settle: usize,
    /// Linear solver.
    #[arg(long, value_enum, default_value = "pcg")]
    solver: SolverArg,
    /// CG preconditioner.
    #[arg(long, value_enum, default_value = "amg")]
    preconditioner: PreconditionerArg,
    /// CG relative tolerance (default: the solver's).
    #[arg(long)]
    tolerance: Option<f64>,
    /// Solves per build of the AMG hierarchy (default: the solver's).
    #[arg(long)]
    multigrid_reuse: Option<usize>,
    /// Projection (default: the paper's scheme, number-density source).
    #[arg(long, value_enum)]
    projection: Option<ProjectionArg>,
}

fn main() {
    let args = Args::parse();
    let pr = protocol(&args);
    println!(
        "solver {:?}, scheme {:?}, {} settling steps, {} measured steps",
        pr.solver, pr.scheme, pr.settle, pr.steps
    );
    let rows = table(&args.sizes, &args.threads, pr);
    print_fits(&rows, &args.threads);
    print_speed_ups(&rows);
}

/// The measurement protocol the arguments ask for.
fn protocol(args: &Args) -> Protocol {
    let mut pr = Protocol {
        settle: args.settle,
        steps: args.steps,
        solver: LinearSolver::default(),
        scheme: match args.projection {
            None => Scheme::Paper,
            Some(ProjectionArg::Mixed) => Scheme::PaperWith(Projection::Approximate),
            Some(ProjectionArg::Exact) => Scheme::PaperWith(Projection::exact()),
            Some(ProjectionArg::Default) => Scheme::Default,
        },
    };
    let preconditioner = match args.preconditioner {
        PreconditionerArg::Jacobi => Preconditioner::Jacobi,
        PreconditionerArg::Amg => Preconditioner::SmoothedAggregation,
    };
    if let SolverArg::Cholesky = args.solver {
        pr.solver = LinearSolver::Cholesky;
    } else if let LinearSolver::ConjugateGradient {
        tolerance: tol,
        preconditioner: pre,
        multigrid_reuse,
        ..
    } = &mut pr.solver
    {
        *pre = preconditioner;
        if let Some(r) = args.multigrid_reuse {
            *multigrid_reuse = r;
        }
        if let Some(t) = args.tolerance {
            *tol = t;
        }
    }
    pr
}

/// Runs every size at every thread count, printing a table row per run.
fn table(sizes: &[String], threads: &[usize], pr: Protocol) -> Vec<Row> {
    println!(
        "| size | threads | particles | fluid | unknowns | ms/step | CPU ms/step | µs/particle-step | \
         neighbours % | predict % | ppe_assembly % | ppe_solve % | correct % | other % | \
         iterations/solve (max) | other load (cores) | setup % | next_dt % |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut rows = Vec::new();
    for s in sizes {
        let &(name, per_depth) = SIZES
            .iter()
            .find(|(n, _)| n == s)
            .unwrap_or_else(|| panic!("size {s} is not one of {SIZES:?}"));
        for &t in threads {
            let r = run(name, per_depth, t, pr);
            let st = &r.stages;
            let other = r.wall.saturating_sub(st.total());
            println!(
                "| {} | {} | {} | {} | {} | {:.2} | {:.2} | {:.2} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} ({}) | {:.2} | {:.1} | {:.3} |",
                r.size,
                r.threads,
                r.particles,
                r.fluid,
                r.unknowns,
                r.ms_per_step(),
                r.cpu_ms_per_step(),
                r.us_per_particle_step(),
                r.share(st.neighbours),
                r.share(st.predict),
                r.share(st.ppe_assembly),
                r.share(st.ppe_solve),
                r.share(st.correct),
                r.share(other),
                r.mean_iterations(),
                r.max_iterations,
                r.other_load(),
                r.share(st.ppe_setup),
                r.share(r.next_dt),
            );
            rows.push(r);
        }
    }

    rows
}

/// The N^α fits of time per step, PPE solve, the rest, and iterations.
fn print_fits(rows: &[Row], threads: &[usize]) {
    println!();
    for &t in threads {
        let sel: Vec<&Row> = rows.iter().filter(|r| r.threads == t).collect();
        if sel.len() < 2 {
            continue;
        }
        let time: Vec<(f64, f64)> = sel
            .iter()
            .map(|r| (r.particles as f64, r.ms_per_step()))
            .collect();
        let solve: Vec<(f64, f64)> = sel
            .iter()
            .map(|r| (r.particles as f64, r.stages.ppe_solve.as_secs_f64()))
            .collect();
        let rest: Vec<(f64, f64)> = sel
            .iter()
            .map(|r| {
                let s = r.wall.saturating_sub(r.stages.ppe_solve);
                (r.particles as f64, s.as_secs_f64())
            })
            .collect();
        let iters: Vec<(f64, f64)> = sel
            .iter()
            .map(|r| (r.particles as f64, r.mean_iterations().max(1e-9)))
            .collect();
        println!(
            "threads {t}: time/step ∝ N^{:.2}; PPE solve ∝ N^{:.2}; rest of the step ∝ N^{:.2}; \
             iterations/solve ∝ N^{:.2} (least squares over {} sizes)",
            slope(&time),
            slope(&solve),
            slope(&rest),
            slope(&iters),
            sel.len()
        );
    }
}

/// The 2-thread speed-up of each size run at 1 and 2 threads.
fn print_speed_ups(rows: &[Row]) {
    for pair in rows.chunks(2) {
        if let [a, b] = pair {
            if a.size == b.size && a.threads == 1 && b.threads == 2 {
                println!(
                    "{}: 2-thread speed-up {:.2}× (whole step), PPE solve {:.2}×",
                    a.size,
                    a.wall.as_secs_f64() / b.wall.as_secs_f64(),
                    a.stages.ppe_solve.as_secs_f64() / b.stages.ppe_solve.as_secs_f64()
                );
            }
        }
    }
}
