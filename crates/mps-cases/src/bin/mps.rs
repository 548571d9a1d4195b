//! `mps`: run or check a scene file.
//!
//! ```text
//! mps run SCENE.toml [--set KEY=VALUE]... [--out DIR] [--quiet]
//! mps check SCENE.toml [--set KEY=VALUE]...
//! ```

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use mps_cases::probe;
use mps_cases::run::{self, ProbeSummary, Progress, RunOptions, Status, Summary};
use mps_cases::scene::Prepared;
use mps_cases::Scene;

/// 2D MPS solver for water waves: runs the scenes described by TOML files.
#[derive(Parser)]
#[command(name = "mps", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scene: probes to CSV, snapshots to VTK, summary.json.
    Run {
        /// The scene file.
        scene: PathBuf,
        /// Override a scene key, e.g. `--set numerics.particle_spacing=0.02`
        /// or `--set 'numerics.viscosity={kind="constant_eddy",nu_t=0.002}'`
        /// (VALUE is a TOML value; a bare word is a string). Repeatable.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Output directory (default: the scene's, `out/<name>`).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// No progress output.
        #[arg(long)]
        quiet: bool,
    },
    /// Validate a scene and print it resolved, with particle counts and
    /// warnings, without running it.
    Check {
        /// The scene file.
        scene: PathBuf,
        /// Override a scene key (as for `run`). Repeatable.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
}

fn main() -> ExitCode {
    let result = match Cli::parse().command {
        Command::Run {
            scene,
            set,
            out,
            quiet,
        } => run_scene(scene, set, out, quiet),
        Command::Check { scene, set } => check(scene, set),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // A wrong key or a missing file is the user's to fix, not a
            // program bug: the message alone, whatever RUST_BACKTRACE says.
            eprintln!("error: {}", error_message(&e));
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes, each said once: a cause whose text the
/// message already holds is left out.
fn error_message(e: &anyhow::Error) -> String {
    let mut text = e.to_string();
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !text.contains(&c) {
            text.push_str(&format!("\n  caused by: {c}"));
        }
    }
    text
}

fn load(path: &PathBuf, set: &[String]) -> Result<Scene> {
    Ok(Scene::load_with(path, set)?)
}

fn check(path: PathBuf, set: Vec<String>) -> Result<()> {
    let scene = load(&path, &set)?;
    let Prepared {
        particles,
        config,
        warnings,
        ..
    } = scene.prepare()?;
    let c = probe::counts(&particles);
    println!("# {} — resolved scene\n", path.display());
    println!("{}", scene.resolved().to_toml());
    println!(
        "# particles: {} fluid, {} wall, {} dummy ({} in all)",
        c.fluid,
        c.wall,
        c.dummy,
        particles.len()
    );
    println!(
        "# l0 = {} m, r_e = {} / {} l0 (number density / Laplacian), {} dummy layers, still-water level y = {} m",
        config.l0,
        config.radii.number_density,
        config.radii.laplacian,
        scene.dummy_layers(),
        scene.still_level()
    );
    println!("# time step: {:?}", config.time_step);
    if let Some(b) = config.bounds {
        println!(
            "# domain bounds: x {:.4}..{:.4} m, y {:.4}..{:.4} m",
            b.min[0], b.max[0], b.min[1], b.max[1]
        );
    }
    let size = scene.size_estimate();
    println!(
        "# estimated memory of a run: {} ({} available)",
        mps_cases::scene::gib(size.bytes),
        mps_cases::scene::available_memory().map_or("unknown".into(), mps_cases::scene::gib)
    );
    println!("# scene hash: {}", run::scene_hash(&scene));
    if warnings.is_empty() {
        println!("# no warnings");
    }
    for w in &warnings {
        println!("# warning: {w}");
    }
    Ok(())
}

fn run_scene(path: PathBuf, set: Vec<String>, out: Option<PathBuf>, quiet: bool) -> Result<()> {
    let scene = load(&path, &set)?;
    let prepared = scene.prepare()?;
    if !quiet {
        for w in &prepared.warnings {
            eprintln!("warning: {w}");
        }
    }
    let end = scene.numerics.end_time;
    let terminal = std::io::stderr().is_terminal();
    let bar = (!quiet && terminal).then(|| {
        let bar = ProgressBar::new(1000);
        bar.set_style(
            ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {bar:40} {percent:>3}% {msg} ETA {eta}",
            )
            .expect("valid template"),
        );
        bar.enable_steady_tick(Duration::from_millis(200));
        bar
    });
    let mut next_line = 0.0;
    let mut report = |p: &Progress| {
        if quiet {
            return;
        }
        if let Some(bar) = &bar {
            bar.set_position(((p.time / p.end_time).min(1.0) * 1000.0) as u64);
            bar.set_message(format!(
                "t = {:.4}/{} s, {} steps, Δt {:.2e} s, Cr {:.3}",
                p.time, p.end_time, p.steps, p.dt, p.courant
            ));
        } else if p.time >= next_line {
            let frac = p.time / p.end_time;
            let eta = if frac > 0.0 {
                p.elapsed.as_secs_f64() * (1.0 - frac).max(0.0) / frac
            } else {
                0.0
            };
            eprintln!(
                "{:5.1} %  t = {:.4} s  steps {}  Δt {:.2e} s  Cr {:.3}  wall {:.1} s  ETA {:.0} s",
                100.0 * frac.min(1.0),
                p.time,
                p.steps,
                p.dt,
                p.courant,
                p.elapsed.as_secs_f64(),
                eta
            );
            while next_line <= p.time {
                next_line += 0.05 * end;
            }
        }
    };
    let result = run::run_prepared(
        prepared,
        RunOptions {
            out_dir: out.clone(),
            max_steps: None,
            progress: Some(&mut report),
            observer: None,
        },
    );
    if let Some(bar) = &bar {
        bar.finish_and_clear();
    }
    let dir = out.unwrap_or_else(|| scene.output_dir());
    let summary = result
        .with_context(|| format!("running {}", path.display()))?
        .summary;
    if !quiet {
        print_summary(&summary, &dir);
    }
    Ok(())
}

fn print_summary(s: &Summary, dir: &std::path::Path) {
    let status = match &s.status {
        Status::Completed => "completed".to_owned(),
        other => format!("{other:?}"),
    };
    println!(
        "{}: {status}, {} steps to t = {:.4} s in {:.1} s wall time; {} fluid particles; outputs in {}",
        s.scene_name,
        s.steps,
        s.simulated_time_s,
        s.wall_time_s,
        s.particles.fluid,
        dir.display()
    );
    let g = &s.global;
    println!(
        "  kinetic energy {:.4e} → {:.4e} J/m (max {:.4e}), Δt {:.2e}..{:.2e} s, Cr max {:.3}, PPE iterations {} (max {} per step), wall-face contacts {}",
        g.kinetic_initial,
        g.kinetic_final,
        g.kinetic_max,
        g.dt_min,
        g.dt_max,
        g.courant_max,
        g.ppe_iterations_total,
        g.ppe_iterations_max,
        g.wall_contacts_total
    );
    for p in &s.probes {
        match p {
            ProbeSummary::Crest { name, at, last } => {
                for c in at.iter().chain(last) {
                    println!(
                        "  {name}: t = {:.4} s  crest x = {:.4} m  height = {:.4} m",
                        c.time, c.x, c.height
                    );
                }
            }
            ProbeSummary::Runup {
                name,
                max_m,
                max_over_depth,
                time_of_max,
                ..
            } => {
                if let (Some(r), Some(rh), Some(t)) = (max_m, max_over_depth, time_of_max) {
                    println!("  {name}: max run-up R = {r:.4} m, R/h = {rh:.4} at t = {t:.4} s");
                }
            }
            ProbeSummary::Profile { name, at } => {
                for a in at {
                    println!("  {name}: t = {:.4} s → {}", a.time, a.file);
                }
            }
            ProbeSummary::Pressure {
                name,
                hydrostatic_pa,
                last_pa,
                average,
                ..
            } => {
                if let Some(a) = average {
                    println!(
                        "  {name}: mean p over {}..{} s = {:.1} Pa, ρ g (h − y) = {:.1} Pa, ratio {}",
                        a.from,
                        a.to,
                        a.mean_pa,
                        hydrostatic_pa,
                        a.over_hydrostatic
                            .map_or("-".to_owned(), |r| format!("{r:.4}"))
                    );
                } else if let Some(p) = last_pa {
                    println!("  {name}: last p = {p:.1} Pa");
                }
            }
            ProbeSummary::SurgeFront { name, at, last } => {
                for f in at.iter().chain(last) {
                    println!("  {name}: t = {:.4} s  front x = {:.4} m", f.time, f.x);
                }
            }
            ProbeSummary::Gauge { name, gauges } => {
                for g in gauges {
                    println!(
                        "  {name}: x = {:.4} m  highest η = {:.4} m at t = {:.4} s",
                        g.x, g.max_eta, g.time_of_max
                    );
                }
            }
            ProbeSummary::WallForce {
                name,
                max_n_per_m,
                time_of_max,
                hydrostatic_n_per_m,
                ..
            } => {
                if let (Some(f), Some(t)) = (max_n_per_m, time_of_max) {
                    println!(
                        "  {name}: max wall force {f:.1} N/m at t = {t:.4} s (hydrostatic ρ g h²/2 = {hydrostatic_n_per_m:.1} N/m)"
                    );
                }
            }
        }
    }
}
