//! Convergence (`docs/method.md` §9): run-up at H/h = [`runup::STUDY_RATIO`]
//! and the crest at t = 1 s at three spacings; observed order, Richardson
//! estimate and GCI (Roache). The channel's middle spacing is repeated with
//! the [`SOLVER_VARIANTS`]: its round-off spread is the channel quantities'
//! noise, as the run-up page's is R/h's.
//!
//! [`compute`] runs the study and returns a [`ConvergenceResult`];
//! [`render`] writes `convergence.md` and its plots from it.

use super::runup::{self, RunupResult, STUDY_RATIO};
use super::{
    scenes, solitary, Headlines, Outcome, PageSummary, Profile, RunSpec, Suite, SOLVER_VARIANTS,
};
use crate::metrics::{self, GridConvergence, MetricError};
use crate::plot::{self, Axes, Series};
use crate::reference::RunupData;
use crate::report::{pct, sig, Table};
use anyhow::Context as _;
use mps_cases::Scene;

/// One observable at the three spacings and what its study gives.
#[derive(Debug, Clone, PartialEq)]
pub struct Quantity {
    /// Name (also the headline key).
    pub name: String,
    /// Unit of the values ("h", "m").
    pub unit: &'static str,
    /// Value at each spacing, coarse to fine; `None` where the run stopped.
    pub values: Vec<Option<f64>>,
    /// The study of the three values.
    pub estimate: Estimate,
}

/// What a three-grid study of one quantity gives.
#[derive(Debug, Clone, PartialEq)]
pub enum Estimate {
    /// Order, Richardson estimate and GCI.
    Converged(GridConvergence),
    /// The smaller grid difference is below the round-off spread of a run.
    BelowRoundOff {
        /// The smaller of the two grid differences.
        difference: f64,
        /// The round-off spread.
        spread: f64,
    },
    /// The study refused (oscillatory, diverging, zero difference).
    Failed(MetricError),
    /// A run stopped, so there are not three values.
    Missing,
}

/// Cost of the two runs at one spacing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cost {
    /// Spacing, m.
    pub spacing: f64,
    /// Wall time of the run-up run, s.
    pub runup_wall_s: f64,
    /// Wall time of the channel run, s.
    pub channel_wall_s: f64,
    /// Particle-steps of the run-up run, if it completed.
    pub runup_particle_steps: Option<f64>,
    /// Particle-steps of the channel run, if it completed.
    pub channel_particle_steps: Option<f64>,
}

/// The figures of the convergence page.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvergenceResult {
    /// Spacings, coarse to fine, m.
    pub spacings: Vec<f64>,
    /// Their ratios, coarse / medium and medium / fine.
    pub ratios: [f64; 2],
    /// Run-up R/h, crest x and crest height.
    pub quantities: Vec<Quantity>,
    /// Cost per spacing.
    pub costs: Vec<Cost>,
    /// Laboratory R/h at [`STUDY_RATIO`].
    pub lab_runup: f64,
    /// Theoretical crest position at t = 1 s, m.
    pub theory_x: f64,
    /// Wave height H of the channel, m.
    pub height: f64,
    /// Round-off spread of R/h at [`STUDY_RATIO`] from the run-up page, h.
    pub spread: Option<f64>,
    /// Round-off spread of the fitted crest (x0, A) at t = 1 s at the
    /// middle spacing, m.
    pub channel_spread: Option<(f64, f64)>,
    /// Spacing of the run-up page's long-tank ensemble, m.
    pub runup_spacing: f64,
    /// The channel run at the finest spacing (the stability page reports it).
    pub finest_channel: Outcome,
}

/// The study of three values (coarse to fine) on the refinement `ratios`
/// (coarse / medium, medium / fine spacing); differences below `noise` are
/// not resolved.
pub fn estimate(values: &[Option<f64>], ratios: [f64; 2], noise: Option<f64>) -> Estimate {
    let (Some(a), Some(b), Some(c)) = (values[0], values[1], values[2]) else {
        return Estimate::Missing;
    };
    let difference = (a - b).abs().min((b - c).abs());
    if noise.is_some_and(|n| difference < n) {
        return Estimate::BelowRoundOff {
            difference,
            spread: noise.unwrap_or(0.0),
        };
    }
    match metrics::grid_convergence(&[a, b, c], ratios) {
        Ok(g) => Estimate::Converged(g),
        Err(e) => Estimate::Failed(e),
    }
}

/// The study's two runs at spacing `s`: the run-up at [`STUDY_RATIO`] and
/// the channel.
fn specs_at(s: f64) -> anyhow::Result<[RunSpec; 2]> {
    let tag = format!("{:05}", (s * 1e4).round() as i64);
    Ok([
        RunSpec::new(
            format!("conv_runup_{tag}"),
            scenes::RUNUP_LONG,
            runup::Tank::Long.overrides(STUDY_RATIO, s, runup::Scheme::Default)?,
        ),
        RunSpec::new(
            format!("conv_channel_{tag}"),
            scenes::CHANNEL,
            vec![format!("numerics.particle_spacing={s}")],
        ),
    ])
}

/// The channel run at spacing `s` with each of [`SOLVER_VARIANTS`].
fn channel_variants_at(s: f64) -> anyhow::Result<Vec<RunSpec>> {
    let [_, channel] = specs_at(s)?;
    Ok(SOLVER_VARIANTS
        .iter()
        .map(|(_, tag, set)| channel.with_solver_variant(tag, set))
        .collect())
}

/// The study's runs, coarse to fine, then the middle channel's variants.
pub fn plan(p: &Profile) -> anyhow::Result<Vec<RunSpec>> {
    let mut specs = Vec::new();
    for &s in &p.convergence_spacings {
        specs.extend(specs_at(s)?);
    }
    if let Some(&s) = p.convergence_spacings.get(1) {
        specs.extend(channel_variants_at(s)?);
    }
    Ok(specs)
}

/// The fitted crest (x0, A) of a channel run at t = 1 s, m.
fn crest_at_1s(c: &Outcome) -> Option<(f64, f64)> {
    // The sech² fit of the whole wave (docs/method.md §8.5): the crest
    // probe's top columns carry the surface's noise.
    solitary::crest_track_of(c, solitary::FIT)
        .ok()
        .and_then(|t| t.into_iter().find(|(t, ..)| (*t - 1.0).abs() < 1e-9))
        .map(|c| (c.1, c.2))
}

/// Runs the study; `runup` is the run-up page's result (its round-off spread).
pub fn compute(suite: &mut Suite, runup: &RunupResult) -> anyhow::Result<ConvergenceResult> {
    let sp = suite.profile.convergence_spacings.clone();
    anyhow::ensure!(sp.len() == 3, "the convergence study needs three spacings");
    let ratios = [sp[0] / sp[1], sp[1] / sp[2]];
    let spread = runup.round_off_spread(STUDY_RATIO);
    let mut values: [Vec<Option<f64>>; 3] = Default::default();
    let mut costs = Vec::new();
    let mut finest_channel = None;
    for &s in &sp {
        let [runup_spec, channel_spec] = specs_at(s)?;
        let o = suite.run_spec(&runup_spec)?;
        values[0].push(runup::max_runup(&o).ok());
        let c = suite.run_spec(&channel_spec)?;
        let crest = crest_at_1s(&c);
        values[1].push(crest.map(|c| c.0));
        values[2].push(crest.map(|c| c.1));
        costs.push(Cost {
            spacing: s,
            runup_wall_s: o.wall_s,
            channel_wall_s: c.wall_s,
            runup_particle_steps: o.particle_steps(),
            channel_particle_steps: c.particle_steps(),
        });
        finest_channel = Some(c);
    }
    let finest_channel = finest_channel.context("no convergence spacing")?;
    // The middle channel repeated with the solver variants: its spread.
    let (mut x0s, mut heights) = (vec![values[1][1]], vec![values[2][1]]);
    for spec in channel_variants_at(sp[1])? {
        let crest = crest_at_1s(&suite.run_spec(&spec)?);
        x0s.push(crest.map(|c| c.0));
        heights.push(crest.map(|c| c.1));
    }
    let channel_spread = metrics::spread(&x0s).zip(metrics::spread(&heights));
    let names = [
        (format!("run-up R/h at H/h = {STUDY_RATIO}"), "h"),
        ("fitted crest x0 at t = 1 s (m)".to_string(), "m"),
        ("fitted height A at t = 1 s (m)".to_string(), "m"),
    ];
    // Grid differences below a run's round-off spread are noise.
    let noises = [
        spread,
        channel_spread.map(|s| s.0),
        channel_spread.map(|s| s.1),
    ];
    let quantities = names
        .into_iter()
        .zip(values)
        .zip(noises)
        .map(|(((name, unit), values), noise)| Quantity {
            estimate: estimate(&values, ratios, noise),
            name,
            unit,
            values,
        })
        .collect();
    let scene = Scene::from_toml_str_with(scenes::CHANNEL, &[], None)?;
    let (depth, height, x0, g) = solitary::wave_of(&scene)?;
    Ok(ConvergenceResult {
        spacings: sp,
        ratios,
        quantities,
        costs,
        lab_runup: RunupData::embedded().single_at(STUDY_RATIO)?,
        theory_x: x0 + crate::theory::celerity(g, depth, height),
        height,
        spread,
        channel_spread,
        runup_spacing: suite.profile.long_runup_spacing,
        finest_channel,
    })
}

/// (observed order, Richardson estimate, GCI) cells of an estimate of a
/// quantity in `unit`.
pub(crate) fn estimate_cells(e: &Estimate, unit: &str) -> (String, String, String) {
    let dash = || ("—".to_string(), "—".to_string());
    let (p, (ex, gci)) = match e {
        Estimate::BelowRoundOff { difference, spread } => (
            format!(
                "not resolved (a grid difference of {} {unit} is below the round-off spread {} {unit})",
                sig(*difference, 2),
                sig(*spread, 2)
            ),
            dash(),
        ),
        Estimate::Converged(g) => (
            sig(g.order, 3),
            (
                sig(g.extrapolated, 4),
                pct(g.gci, 2).trim_start_matches('+').to_string(),
            ),
        ),
        Estimate::Failed(MetricError::Oscillatory { .. }) => ("none (oscillatory)".into(), dash()),
        Estimate::Failed(e) => (format!("none ({e})"), dash()),
        Estimate::Missing => ("—".into(), dash()),
    };
    (p, ex, gci)
}

/// Writes `convergence.md` and its plots; adds the headlines.
pub fn render(
    r: &ConvergenceResult,
    suite: &Suite,
    h: &mut Headlines,
) -> anyhow::Result<PageSummary> {
    let sp = &r.spacings;
    let mut page = String::from("# Convergence\n\n");
    page.push_str(&format!(
        "**Compared:** the same observables at spacings {} m (ratios {}): the maximum run-up at H/h = {STUDY_RATIO} \
         in the long tank (docs/method.md §7.5; laboratory R/h = {}) and the channel wave at t = 1 s, as the position x0 and height A of the sech² wave fitted to its \
         surface (docs/method.md §8.5; theory: x0 = {} m, A = {} m). \
         Observed order p = ln((f1 − f2)/(f2 − f3)) / ln r on a constant ratio r (on two ratios, the p of Celik et al. 2008, eqs. 3–4); Richardson estimate f3 + (f3 − f2)/(r^p − 1), r the finer ratio; \
         GCI of the finest grid with Fs = 1.25 (Roache 1998; Celik et al. 2008; docs/method.md §9). The solver's default scheme (docs/method.md §7.7), otherwise as in the run-up and channel pages. \
         A single run is uncertain by its round-off spread (run-up page: R/h from three PPE solver variants in the long tank with the \
         default scheme, the runs of this study); {}\n\n",
        sp.iter().map(|s| sig(*s, 3)).collect::<Vec<_>>().join(", "),
        r.ratios.iter().map(|v| sig(*v, 3)).collect::<Vec<_>>().join(", "),
        r.lab_runup,
        sig(r.theory_x, 4),
        r.height,
        match r.spread {
            Some(n) => format!(
                "at H/h = {STUDY_RATIO} and l0 = {} m it is {} h, and an order from grid differences below it is not reported.",
                sig(r.runup_spacing, 3),
                sig(n, 2)
            ),
            None => format!("this profile does not measure it at H/h = {STUDY_RATIO}."),
        }
    ));
    match r.channel_spread {
        Some((x0, a)) => {
            h.num("convergence.channel_spread.x0_m", x0, 2);
            h.num("convergence.channel_spread.height_m", a, 2);
            page.push_str(&format!(
                "The channel at l0 = {} m, repeated with the same solver variants, spreads the fitted x0 at t = 1 s by {} m and A by {} m: \
                 grid differences of the channel below those are not resolved either.\n\n",
                sig(sp[1], 3),
                sig(x0, 2),
                sig(a, 2)
            ));
        }
        None => page.push_str(
            "The channel's round-off spread is not measured: a run of its ensemble stopped.\n\n",
        ),
    }
    let mut t = Table::new(&[
        "quantity",
        "coarse",
        "medium",
        "fine",
        "observed order",
        "Richardson estimate",
        "GCI (fine)",
    ]);
    let mut lines = Vec::new();
    for q in &r.quantities {
        let cells: Vec<String> = q
            .values
            .iter()
            .map(|v| v.map_or("stopped".into(), |v| sig(v, 4)))
            .collect();
        let (p, ex, gci) = estimate_cells(&q.estimate, q.unit);
        let name = &q.name;
        lines.push(format!(
            "{name}: observed order {p}, Richardson estimate {ex}, GCI {gci}."
        ));
        h.text(&format!("convergence.{name}.order"), p.clone());
        for (k, cell) in cells.iter().enumerate() {
            h.text(&format!("convergence.{name}.value{k}"), cell.clone());
        }
        t.row(&[
            name.clone(),
            cells[0].clone(),
            cells[1].clone(),
            cells[2].clone(),
            p,
            ex,
            gci,
        ]);
    }
    page.push_str(&t.render());
    page.push_str("\n## Cost\n\n");
    page.push_str(&cost_table(&r.costs));
    plot_studies(r, suite)?;
    page.push_str("\n![run-up convergence](convergence_runup.png)\n\n![crest convergence](convergence_crest.png)\n");
    crate::report::write_page(&suite.page("convergence.md"), &page)?;
    Ok(PageSummary {
        file: "convergence.md",
        title: "Convergence",
        lines,
    })
}

/// The cost table (Markdown).
fn cost_table(costs: &[Cost]) -> String {
    let mut c = Table::new(&[
        "spacing (m)",
        "run-up wall time (s)",
        "run-up particle-steps",
        "channel wall time (s)",
        "channel particle-steps",
    ]);
    for k in costs {
        c.row(&[
            sig(k.spacing, 3),
            sig(k.runup_wall_s, 3),
            k.runup_particle_steps.map_or("—".into(), |v| sig(v, 3)),
            sig(k.channel_wall_s, 3),
            k.channel_particle_steps.map_or("—".into(), |v| sig(v, 3)),
        ]);
    }
    c.render()
}

/// `convergence_runup.png` and `convergence_crest.png`.
fn plot_studies(r: &ConvergenceResult, suite: &Suite) -> anyhow::Result<()> {
    let sp = &r.spacings;
    let pts = |k: usize| -> Vec<(f64, f64)> {
        sp.iter()
            .zip(&r.quantities[k].values)
            .filter_map(|(s, v)| v.map(|v| (*s, v)))
            .collect()
    };
    plot::line_chart(
        &suite.page("convergence_runup.png"),
        &format!("Run-up at H/h = {STUDY_RATIO} against spacing"),
        "l0 (m)",
        "R/h",
        &[
            Series::line_and_points("MPS", pts(0)),
            Series::line(
                format!("laboratory {}", r.lab_runup),
                vec![(sp[2], r.lab_runup), (sp[0], r.lab_runup)],
            ),
        ],
        Axes::linear(),
    )?;
    plot::line_chart(
        &suite.page("convergence_crest.png"),
        "Crest position at t = 1 s against spacing",
        "l0 (m)",
        "x (m)",
        &[
            Series::line_and_points("MPS", pts(1)),
            Series::line("theory", vec![(sp[2], r.theory_x), (sp[0], r.theory_x)]),
        ],
        Axes::linear(),
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn second_order_data_converges() {
        // f(h) = 1 + h², h = 4, 2, 1.
        let e = estimate(&[Some(17.0), Some(5.0), Some(2.0)], [2.0, 2.0], None);
        let Estimate::Converged(g) = e else {
            panic!("{e:?}")
        };
        assert!((g.order - 2.0).abs() < 1e-12);
        assert!((g.extrapolated - 1.0).abs() < 1e-12);
    }

    #[test]
    fn growing_differences_are_reported_as_diverging() {
        // The quick profile's run-up values at 0.05, 0.035, 0.025 m.
        let e = estimate(
            &[Some(0.8903), Some(0.8942), Some(0.9732)],
            [0.05 / 0.035; 2],
            None,
        );
        assert!(
            matches!(e, Estimate::Failed(MetricError::Diverging { .. })),
            "{e:?}"
        );
        assert!(estimate_cells(&e, "h").0.starts_with("none (diverging"));
    }

    #[test]
    fn differences_below_the_round_off_spread_are_not_resolved() {
        let e = estimate(&[Some(1.0), Some(1.25), Some(1.375)], [2.0, 2.0], Some(0.5));
        assert_eq!(
            e,
            Estimate::BelowRoundOff {
                difference: 0.125,
                spread: 0.5
            }
        );
        let cell = estimate_cells(&e, "m").0;
        assert!(
            cell.starts_with("not resolved") && cell.ends_with("round-off spread 0.50 m)"),
            "{cell}"
        );
        // With a smaller spread the same values converge at first order.
        let e = estimate(&[Some(1.0), Some(1.25), Some(1.375)], [2.0, 2.0], Some(0.1));
        assert!(matches!(e, Estimate::Converged(g) if (g.order - 1.0).abs() < 1e-12));
    }

    #[test]
    fn a_stopped_run_or_an_oscillation_gives_no_order() {
        assert_eq!(
            estimate(&[Some(1.0), None, Some(1.0)], [2.0, 2.0], None),
            Estimate::Missing
        );
        let e = estimate(&[Some(1.0), Some(0.9), Some(0.95)], [2.0, 2.0], None);
        assert_eq!(estimate_cells(&e, "h").0, "none (oscillatory)");
    }
}
