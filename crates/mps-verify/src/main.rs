//! `cargo run --release -p mps-verify [-- --quick] [--jobs N] [--reports DIR] [--resume] [--pages P,Q] [--plan]`:
//! runs the validation suite and writes the reports.

use clap::Parser;
use mps_verify::suite::{plan_pages, run_pages, workspace_root, Page, Profile, Suite};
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
    /// List the planned runs, longest first, with their estimated
    /// particles, steps and particle-steps (`mps check`'s estimate), and
    /// exit without running anything. Runs observed during their steps
    /// run after these and are not listed.
    #[arg(long)]
    plan: bool,
    /// Only these pages (file stems, comma-separated: solitary, runup,
    /// still_water, convergence, speed_accuracy, stability, dam_break,
    /// scheme), with the pages they read (convergence reads runup,
    /// stability reads convergence). The index keeps the other pages'
    /// sections as they were. Default: every page.
    #[arg(long, value_delimiter = ',')]
    pages: Vec<String>,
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
    let pages = if args.pages.is_empty() {
        Page::ALL.to_vec()
    } else {
        args.pages
            .iter()
            .map(|p| Page::parse(p))
            .collect::<anyhow::Result<Vec<_>>>()?
    };
    if args.plan {
        print!("{}", plan_table(&suite, &pages)?);
        return Ok(());
    }
    let h = run_pages(&mut suite, &pages)?;
    println!("{}", h.render());
    println!("reports written to {}", reports.display());
    Ok(())
}

/// The `--plan` listing: one row per planned run, then the total.
fn plan_table(suite: &Suite, pages: &[Page]) -> anyhow::Result<String> {
    let runs = suite.planned(&plan_pages(&suite.profile, pages)?)?;
    let mut s = format!(
        "# profile {}: {} planned runs, longest first (sizes estimated from each scene; steps are end time over the largest Δt, a lower bound)\n",
        suite.profile.name,
        runs.len()
    );
    s.push_str("label\tparticles\tsteps\tparticle_steps\n");
    let mut total = 0.0;
    for (label, size) in &runs {
        match size {
            Some(e) => {
                total += e.particle_steps();
                s.push_str(&format!(
                    "{label}\t{:.0}\t{:.0}\t{:.3e}\n",
                    e.particles(),
                    e.steps,
                    e.particle_steps()
                ));
            }
            None => s.push_str(&format!(
                "{label}\t-\t-\t- (the scene does not load: refused when it runs)\n"
            )),
        }
    }
    s.push_str(&format!("# total {total:.3e} particle-steps\n"));
    Ok(s)
}
