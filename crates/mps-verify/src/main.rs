//! `cargo run --release -p mps-verify [-- --quick] [--jobs N] [--reports DIR] [--resume]`:
//! runs the validation suite and writes the reports.

use clap::Parser;
use mps_verify::suite::{run_all, workspace_root, Profile, Suite};
use std::path::PathBuf;

/// Runs the validation suite (docs/method.md §7–9) and writes Markdown pages and PNG plots.
#[derive(Parser)]
#[command(version, about)]
struct Args {
    /// Coarse spacings and fewer cases (about 26 minutes with `--jobs 2` on 2 cores): the profile of the tests.
    #[arg(long)]
    quick: bool,
    /// Where the pages and plots go. Default `reports/` (full) or `target/reports-quick/` (quick).
    #[arg(long)]
    reports: Option<PathBuf>,
    /// Where each run's CSVs and summary.json go. Default `target/verify-runs/<profile>/`.
    #[arg(long)]
    work: Option<PathBuf>,
    /// How many runs at once (each on ceil(cores / N) threads; the results
    /// do not depend on it). Default: the cores available.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    jobs: Option<u64>,
    /// Reuse the runs a previous suite of this same build finished in the
    /// work directory (same scene, same solver sources) instead of running
    /// them again: a suite that was stopped continues where it was. Runs
    /// observed during their steps (still water) always run.
    #[arg(long)]
    resume: bool,
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let profile = if args.quick {
        Profile::quick()
    } else {
        Profile::full()
    };
    let root = workspace_root();
    let reports = args.reports.unwrap_or_else(|| {
        if args.quick {
            root.join("target/reports-quick")
        } else {
            root.join("reports")
        }
    });
    let work = args
        .work
        .unwrap_or_else(|| root.join("target/verify-runs").join(profile.name));
    let start = std::time::Instant::now();
    let jobs = args
        .jobs
        .map_or_else(mps_cases::study::available_jobs, |n| n as usize);
    let mut suite = Suite::new(
        profile,
        reports.clone(),
        work,
        Box::new(move |s| eprintln!("{:7.1} s  {s}", start.elapsed().as_secs_f64())),
        jobs,
    );
    suite.resume = args.resume;
    let h = run_all(&mut suite)?;
    println!("{}", h.render());
    println!("reports written to {}", reports.display());
    Ok(())
}
