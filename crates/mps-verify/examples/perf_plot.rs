//! The performance summaries and plots of `reports/performance.md`:
//!
//! ```text
//! # medians and N^α fits of still-water profile_step runs; --csv writes the
//! # 1-thread medians that `plot` draws
//! cargo run --release -p mps-verify --example perf_plot -- scaling \
//!     --csv reports/perf_scaling.csv reports/perf-data/amg-*.txt reports/perf-data/jac-*.txt
//! cargo run --release -p mps-verify --example perf_plot -- plot \
//!     reports/perf_scaling.csv reports/perf_scaling.png reports/perf_iterations.png
//! # medians over repeated criterion baselines and profile_step runs
//! cargo run --release -p mps-verify --example perf_plot -- summary \
//!     --criterion target/criterion --rounds 5,6,7,8,9 [--max-other-load 0.25] profile-*.txt
//! ```
//!
//! Profile files are the outputs of mps-core's `examples/profile_step.rs`:
//! a line naming the solver and its preconditioner, then a Markdown table
//! (size, threads, particles, fluid, unknowns, ms/step, CPU ms/step,
//! µs/particle-step, the phase shares neighbours, predict, ppe_assembly,
//! ppe_solve, correct, other, iterations/solve (max), other load, setup,
//! next_dt).

use clap::{Parser, Subcommand};
use mps_verify::metrics::{median, polyfit, power_law_exponent};
use mps_verify::plot::{line_chart, Axes, Series};
use mps_verify::report::{fmt_f, fmt_g};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Performance summaries and plots for reports/performance.md.
#[derive(Parser)]
#[command(about)]
struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Medians and N^α fits of still-water profile_step runs (the table and
    /// the fits of the scaling section).
    Scaling {
        /// Also write the 1-thread medians (series, particles, ms per step,
        /// iterations) for `plot`.
        #[arg(long)]
        csv: Option<PathBuf>,
        /// profile_step outputs.
        #[arg(required = true)]
        files: Vec<PathBuf>,
    },
    /// Draws ms per step and PCG iterations against particles (log–log)
    /// from the CSV of `scaling --csv`, with the least-squares line of each series.
    Plot {
        /// CSV with columns series,particles,ms_per_step,iterations.
        csv: PathBuf,
        /// PNG of the time per step.
        time_png: PathBuf,
        /// PNG of the iterations per solve.
        iterations_png: PathBuf,
    },
    /// Medians over repeated criterion baselines (`rRtT`) and profile_step runs.
    Summary {
        /// criterion's output directory.
        #[arg(long, default_value = "target/criterion")]
        criterion: PathBuf,
        /// Rounds R of the baselines `rRtT`, comma-separated.
        #[arg(long, default_value = "1")]
        rounds: String,
        /// Leave out profile rows whose "other load (cores)" is at least this.
        #[arg(long, default_value_t = 0.25)]
        max_other_load: f64,
        /// profile_step outputs.
        profiles: Vec<PathBuf>,
    },
}

fn main() -> anyhow::Result<()> {
    match Args::parse().command {
        Command::Scaling { csv, files } => scaling(&files, csv.as_deref()),
        Command::Plot {
            csv,
            time_png,
            iterations_png,
        } => plot(&csv, &time_png, &iterations_png),
        Command::Summary {
            criterion,
            rounds,
            max_other_load,
            profiles,
        } => {
            if criterion.is_dir() {
                criterion_summary(&criterion, &rounds)?;
            }
            if !profiles.is_empty() {
                profile_summary(&profiles, max_other_load)?;
            }
            Ok(())
        }
    }
}

/// Sizes of the scaling runs, in table order.
const ORDER: [&str; 7] = ["2k", "10k", "50k", "100k", "200k", "500k", "1m"];

/// The cells of a table row of a profile_step output (no outer bars).
fn cells(line: &str) -> Vec<String> {
    line.trim()
        .trim_matches('|')
        .split('|')
        .map(|c| c.trim().to_string())
        .collect()
}

/// Cell `k` of a row as a number.
fn num(row: &[String], k: usize) -> anyhow::Result<f64> {
    row[k]
        .parse()
        .map_err(|e| anyhow::anyhow!("cell {k} `{}`: {e}", row[k]))
}

/// The mean iterations per solve: the first word of "9.3 (10)".
fn iterations(row: &[String]) -> anyhow::Result<f64> {
    let first = row[14].split_whitespace().next().unwrap_or("");
    first
        .parse()
        .map_err(|e| anyhow::anyhow!("iterations `{}`: {e}", row[14]))
}

/// Cell `k` of every row as numbers.
fn column(rows: &[Vec<String>], k: usize) -> anyhow::Result<Vec<f64>> {
    rows.iter().map(|r| num(r, k)).collect()
}

/// Median of cell `k` over rows.
fn med(rows: &[Vec<String>], k: usize) -> anyhow::Result<f64> {
    Ok(median(&column(rows, k)?)?)
}

/// Smallest and largest value.
fn min_max(v: &[f64]) -> (f64, f64) {
    (
        v.iter().copied().fold(f64::INFINITY, f64::min),
        v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    )
}

/// The preconditioner named on a solver line ("preconditioner: Jacobi }").
fn preconditioner(line: &str) -> Option<String> {
    let rest = &line[line.find("preconditioner: ")? + "preconditioner: ".len()..];
    let name: String = rest
        .chars()
        .take_while(|c| c.is_alphanumeric() || *c == '_')
        .collect();
    (!name.is_empty()).then_some(name)
}

/// Medians of one (preconditioner, size, threads).
struct Median {
    particles: f64,
    ms: f64,
    iterations: f64,
}

/// Rows of profile_step tables by (preconditioner, size index, threads).
type Runs = BTreeMap<(String, usize, usize), Vec<Vec<String>>>;
/// Medians by (preconditioner, size index, threads).
type Medians = BTreeMap<(String, usize, usize), Median>;

fn scaling(files: &[PathBuf], csv: Option<&Path>) -> anyhow::Result<()> {
    let runs = read_runs(files)?;
    let meds = scaling_table(&runs)?;
    println!();
    scaling_fits(&meds)?;
    speed_ups(&meds);
    if let Some(csv) = csv {
        write_medians(&meds, csv)?;
    }
    Ok(())
}

/// The table rows of every file, under the preconditioner its solver line names.
fn read_runs(files: &[PathBuf]) -> anyhow::Result<Runs> {
    let mut runs = Runs::new();
    for f in files {
        let mut pre = None;
        for line in std::fs::read_to_string(f)?.lines() {
            if let Some(p) = preconditioner(line) {
                pre = Some(p);
            }
            let c = cells(line);
            let size = ORDER.iter().position(|s| *s == c[0]);
            if let (Some(pre), Some(size), true) = (&pre, size, c.len() >= 16) {
                let threads: usize = c[1].parse()?;
                runs.entry((pre.clone(), size, threads))
                    .or_default()
                    .push(c);
            }
        }
    }
    Ok(runs)
}

/// Prints the table of medians and returns them.
fn scaling_table(runs: &Runs) -> anyhow::Result<Medians> {
    println!("| preconditioner | size | threads | particles | unknowns | ms/step, median [range] | µs/particle-step | PPE solve % | AMG setup % | iterations/solve | other load [range] | runs |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut meds = Medians::new();
    for ((pre, size, threads), rs) in runs {
        let ms = column(rs, 5)?;
        let n = num(&rs[0], 2)?;
        let m = median(&ms)?;
        let it = median(
            &rs.iter()
                .map(|r| iterations(r))
                .collect::<anyhow::Result<Vec<_>>>()?,
        )?;
        let load = column(rs, 15)?;
        let setup = if rs[0].len() > 16 { med(rs, 16)? } else { 0.0 };
        let solve = med(rs, 11)?;
        let ((ms_lo, ms_hi), (load_lo, load_hi)) = (min_max(&ms), min_max(&load));
        println!(
            "| {pre} | {} | {threads} | {n} | {} | {} [{}–{}] | {:.2} | {solve:.1} | {setup:.1} | {it:.1} | {:.2} [{load_lo:.2}–{load_hi:.2}] | {} |",
            ORDER[*size],
            rs[0][4],
            fmt_g(m, 4),
            fmt_g(ms_lo, 4),
            fmt_g(ms_hi, 4),
            1e3 * m / n,
            median(&load)?,
            rs.len()
        );
        meds.insert(
            (pre.clone(), *size, *threads),
            Median {
                particles: n,
                ms: m,
                iterations: it,
            },
        );
    }
    Ok(meds)
}

/// Prints the N^α fits of time per step and iterations over the sizes
/// above 2k on 1 thread, and the local slopes.
fn scaling_fits(meds: &Medians) -> anyhow::Result<()> {
    let pres: Vec<String> = {
        let mut p: Vec<String> = meds.keys().map(|k| k.0.clone()).collect();
        p.dedup();
        p
    };
    for pre in &pres {
        let sel: Vec<(&str, &Median)> = (1..ORDER.len())
            .filter_map(|s| meds.get(&(pre.clone(), s, 1)).map(|q| (ORDER[s], q)))
            .collect();
        if sel.len() >= 2 {
            let pts: Vec<(f64, f64)> = sel.iter().map(|(_, q)| (q.particles, q.ms)).collect();
            let its: Vec<(f64, f64)> = sel
                .iter()
                .map(|(_, q)| (q.particles, q.iterations))
                .collect();
            let local = sel
                .windows(2)
                .map(|w| {
                    let a = power_law_exponent(&[
                        (w[0].1.particles, w[0].1.ms),
                        (w[1].1.particles, w[1].1.ms),
                    ])?;
                    Ok(format!("{}→{} {a:.2}", w[0].0, w[1].0))
                })
                .collect::<anyhow::Result<Vec<_>>>()?
                .join(", ");
            println!(
                "{pre}, 1 thread, {}–{}: time/step ∝ N^{:.2}, iterations ∝ N^{:.2}; local slopes: {local}",
                sel[0].0,
                sel[sel.len() - 1].0,
                power_law_exponent(&pts)?,
                power_law_exponent(&its)?
            );
        }
    }
    Ok(())
}

/// Prints the 2-thread speed-ups.
fn speed_ups(meds: &Medians) {
    // Sizes by name, as the table of speed-ups always listed them.
    let mut by_name: Vec<(&(String, usize, usize), &Median)> = meds.iter().collect();
    by_name.sort_by(|a, b| (&a.0 .0, ORDER[a.0 .1], a.0 .2).cmp(&(&b.0 .0, ORDER[b.0 .1], b.0 .2)));
    for ((pre, s, t), q) in by_name {
        if let (1, Some(two)) = (*t, meds.get(&(pre.clone(), *s, 2))) {
            println!(
                "{pre} {}: 2-thread speed-up {:.2}×",
                ORDER[*s],
                q.ms / two.ms
            );
        }
    }
}

/// Writes the 1-thread medians above 2k for `plot`.
fn write_medians(meds: &Medians, csv: &Path) -> anyhow::Result<()> {
    let mut rows: Vec<(&(String, usize, usize), &Median)> =
        meds.iter().filter(|(k, _)| k.2 == 1 && k.1 != 0).collect();
    rows.sort_by(|a, b| {
        a.0 .0
            .cmp(&b.0 .0)
            .then(a.1.particles.total_cmp(&b.1.particles))
    });
    let mut out = String::from("series,particles,ms_per_step,iterations\n");
    for ((pre, ..), q) in rows {
        out.push_str(&format!(
            "{pre},{},{},{}\n",
            q.particles,
            fmt_g(q.ms, 6),
            fmt_g(q.iterations, 4)
        ));
    }
    std::fs::write(csv, out)?;
    Ok(())
}

/// (α, ln c) of the least-squares line ln y = ln c + α ln x.
fn fit(points: &[(f64, f64)]) -> anyhow::Result<(f64, f64)> {
    let (lx, ly): (Vec<f64>, Vec<f64>) = points.iter().map(|&(x, y)| (x.ln(), y.ln())).unzip();
    let c = polyfit(&lx, &ly, 1)?;
    Ok((c[1], c[0]))
}

fn plot(csv: &Path, time_png: &Path, iter_png: &Path) -> anyhow::Result<()> {
    let mut rows: BTreeMap<String, Vec<(f64, f64, f64)>> = BTreeMap::new();
    for line in std::fs::read_to_string(csv)?.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        anyhow::ensure!(f.len() == 4, "bad line {line:?}");
        rows.entry(f[0].to_string()).or_default().push((
            f[1].parse()?,
            f[2].parse()?,
            f[3].parse()?,
        ));
    }
    let mut time = Vec::new();
    let mut iters = Vec::new();
    for (name, pts) in &rows {
        let t: Vec<(f64, f64)> = pts.iter().map(|&(n, ms, _)| (n, ms)).collect();
        let (a, b) = fit(&t)?;
        let (lo, hi) = (t[0].0, t[t.len() - 1].0);
        time.push(Series::line_and_points(name.clone(), t.clone()));
        time.push(Series::line(
            format!("{name}: fit N^{a:.2}"),
            vec![(lo, (b + a * lo.ln()).exp()), (hi, (b + a * hi.ln()).exp())],
        ));
        iters.push(Series::line_and_points(
            name.clone(),
            pts.iter().map(|&(n, _, it)| (n, it)).collect(),
        ));
    }
    line_chart(
        time_png,
        "Still-water tank: wall time per step (1 thread)",
        "particles N (walls and dummies included)",
        "ms per step",
        &time,
        Axes::log_log(),
    )?;
    line_chart(
        iter_png,
        "Still-water tank: PCG iterations per solve (to 1e-8)",
        "particles N",
        "iterations per solve",
        &iters,
        Axes::log_log(),
    )?;
    Ok(())
}

/// Sizes of the criterion benchmarks and their particle counts.
const SIZES: [&str; 3] = ["2k", "10k", "50k"];
const SIZE_PARTICLES: [f64; 3] = [2064.0, 10115.0, 50018.0];
/// The benchmarks of mps-core's `benches/step.rs`; `{s}` is the size.
const BENCHES: [&str; 7] = [
    "neighbours/{s}",
    "ppe_assembly/{s}",
    "ppe_solve/pcg_cold_{s}",
    "ppe_solve/pcg_warm_{s}",
    "ppe_solve/pcg_cold_outside_pool_{s}",
    "ppe_solve/cholesky_{s}",
    "step/{s}",
];

/// criterion's median (ms) and throughput (elements) of `bench` in each
/// baseline `r{R}t{threads}` that exists.
fn baselines(
    dir: &Path,
    rounds: &str,
    bench: &str,
    threads: usize,
) -> anyhow::Result<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    for r in rounds.split(',') {
        let d = dir.join(bench).join(format!("r{r}t{threads}"));
        if d.join("estimates.json").exists() {
            let est: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(d.join("estimates.json"))?)?;
            let b: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(d.join("benchmark.json"))?)?;
            let ms = est["median"]["point_estimate"].as_f64().unwrap_or(f64::NAN) / 1e6;
            let n = b["throughput"]["Elements"].as_f64().unwrap_or(f64::NAN);
            out.push((ms, n));
        }
    }
    Ok(out)
}

fn criterion_summary(dir: &Path, rounds: &str) -> anyhow::Result<()> {
    let mut m: BTreeMap<(String, usize), f64> = BTreeMap::new();
    println!("## criterion (median over baselines r{{{rounds}}}tT of criterion's median)\n");
    println!("| benchmark | particles | 1 thread ms [range] | 2 threads ms [range] | µs/particle 1 t | µs/particle 2 t | speed-up |");
    println!("|---|---|---|---|---|---|---|");
    for s in SIZES {
        for b in BENCHES {
            let name = b.replace("{s}", s);
            let (r1, r2) = (
                baselines(dir, rounds, &name, 1)?,
                baselines(dir, rounds, &name, 2)?,
            );
            if r1.is_empty() && r2.is_empty() {
                continue;
            }
            let n = if r1.is_empty() { r2[0].1 } else { r1[0].1 };
            let mut cell = Vec::new();
            for r in [&r1, &r2] {
                let v: Vec<f64> = r.iter().map(|x| x.0).collect();
                if v.is_empty() {
                    cell.push((f64::NAN, "–".to_string()));
                } else {
                    let med = median(&v)?;
                    let (lo, hi) = min_max(&v);
                    cell.push((
                        med,
                        format!("{} [{}–{}]", fmt_g(med, 3), fmt_g(lo, 3), fmt_g(hi, 3)),
                    ));
                }
            }
            m.insert((name.clone(), 1), cell[0].0);
            m.insert((name.clone(), 2), cell[1].0);
            println!(
                "| {} | {n} | {} | {} | {} | {} | {} |",
                name.replace(&format!("_{s}"), &format!("/{s}")),
                cell[0].1,
                cell[1].1,
                fmt_g(1e3 * cell[0].0 / n, 3),
                fmt_g(1e3 * cell[1].0 / n, 3),
                fmt_f(cell[0].0 / cell[1].0, 2)
            );
        }
    }
    println!("\n| size | Cholesky / PCG (cold), 1 t | 2 t | PCG warm / cold, 1 t | 2 t | outside pool / on a worker, 1 t | 2 t |");
    println!("|---|---|---|---|---|---|---|");
    for s in SIZES {
        let g = |b: &str, t: usize| {
            m.get(&(format!("ppe_solve/{b}_{s}"), t))
                .copied()
                .unwrap_or(f64::NAN)
        };
        let ratio = |a: &str, b: &str, t: usize| fmt_f(g(a, t) / g(b, t), 2);
        println!(
            "| {s} | {} | {} | {} | {} | {} | {} |",
            ratio("cholesky", "pcg_cold", 1),
            ratio("cholesky", "pcg_cold", 2),
            ratio("pcg_warm", "pcg_cold", 1),
            ratio("pcg_warm", "pcg_cold", 2),
            ratio("pcg_cold_outside_pool", "pcg_cold", 1),
            ratio("pcg_cold_outside_pool", "pcg_cold", 2)
        );
    }
    println!();
    for b in BENCHES {
        for t in [1, 2] {
            let pts: Vec<(f64, f64)> = SIZES
                .iter()
                .zip(SIZE_PARTICLES)
                .filter_map(|(s, n)| m.get(&(b.replace("{s}", s), t)).map(|&y| (n, y)))
                .filter(|(_, y)| *y != 0.0 && !y.is_nan())
                .collect();
            if pts.len() == 3 {
                println!(
                    "α({}, {t} t) = {:.2}",
                    b.replace("{s}", "N"),
                    power_law_exponent(&pts)?
                );
            }
        }
    }
    println!();
    Ok(())
}

/// Medians of one (size, threads) of the profile summary.
struct ProfileMedian {
    particles: f64,
    ms: f64,
    solve_ms: f64,
    iterations: f64,
}

fn profile_summary(files: &[PathBuf], max_other_load: f64) -> anyhow::Result<()> {
    let sizes: Vec<&str> = SIZES.iter().copied().chain(["200k"]).collect();
    let mut rows: BTreeMap<(usize, usize), Vec<Vec<String>>> = BTreeMap::new();
    for f in files {
        for line in std::fs::read_to_string(f)?.lines() {
            let c = cells(line);
            if let (Some(size), true) = (sizes.iter().position(|s| *s == c[0]), c.len() >= 16) {
                if num(&c, 15)? < max_other_load {
                    rows.entry((size, c[1].parse()?)).or_default().push(c);
                }
            }
        }
    }
    println!("## profile_step (median over runs with other load < {max_other_load:?} cores)\n");
    println!("| size | threads | particles | fluid | PPE unknowns | ms/step [range] | µs/particle-step | neighbours % | predict % | ppe_assembly % | ppe_solve % | correct % | other % | iterations/solve (max) | ns per unknown per PCG iteration | runs |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut p: BTreeMap<(usize, usize), ProfileMedian> = BTreeMap::new();
    for (si, s) in sizes.iter().enumerate() {
        for t in [1, 2] {
            let Some(rs) = rows.get(&(si, t)) else {
                continue;
            };
            let ms = column(rs, 5)?;
            let (lo, hi) = min_max(&ms);
            let it = iterations(&rs[0])?;
            let unknowns = num(&rs[0], 4)?;
            let particles = num(&rs[0], 2)?;
            let step = med(rs, 5)?;
            let solve_ms = step * med(rs, 11)? / 100.0;
            println!(
                "| {s} | {t} | {} | {} | {unknowns} | {} [{}–{}] | {:.2} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {} | {:.1} | {} |",
                rs[0][2],
                rs[0][3],
                fmt_g(step, 3),
                fmt_g(lo, 3),
                fmt_g(hi, 3),
                1e3 * step / particles,
                med(rs, 8)?,
                med(rs, 9)?,
                med(rs, 10)?,
                med(rs, 11)?,
                med(rs, 12)?,
                med(rs, 13)?,
                rs[0][14],
                1e6 * solve_ms / it / unknowns,
                rs.len()
            );
            p.insert(
                (si, t),
                ProfileMedian {
                    particles,
                    ms: step,
                    solve_ms,
                    iterations: it,
                },
            );
        }
    }
    println!();
    for t in [1, 2] {
        let sel: Vec<&ProfileMedian> = (0..SIZES.len()).filter_map(|s| p.get(&(s, t))).collect();
        if sel.len() == 3 {
            let alpha = |f: &dyn Fn(&ProfileMedian) -> f64| {
                power_law_exponent(&sel.iter().map(|q| (q.particles, f(q))).collect::<Vec<_>>())
            };
            println!(
                "{t} thread(s), 2k–50k: time/step α = {:.2}, PPE solve α = {:.2}, rest of the step α = {:.2}, iterations α = {:.2}",
                alpha(&|q| q.ms)?,
                alpha(&|q| q.solve_ms)?,
                alpha(&|q| q.ms - q.solve_ms)?,
                alpha(&|q| q.iterations)?
            );
        }
    }
    for (si, s) in sizes.iter().enumerate() {
        if let (Some(a), Some(b)) = (p.get(&(si, 1)), p.get(&(si, 2))) {
            println!(
                "{s}: 2-thread speed-up {:.2} (step), {:.2} (PPE solve), {:.2} (rest)",
                a.ms / b.ms,
                a.solve_ms / b.solve_ms,
                (a.ms - a.solve_ms) / (b.ms - b.solve_ms)
            );
        }
    }
    Ok(())
}
