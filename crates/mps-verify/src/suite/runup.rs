//! Maximum run-up of a solitary wave on a vertical wall (`docs/method.md`
//! §7.3), R/h against H/h, compared with the laboratory points (RMSE in h
//! and %, §9).
//!
//! [`compute`] runs the sweep and its round-off ensemble and returns a
//! [`RunupResult`]; [`render`] writes `runup.md` and `runup.png` from it.

use super::{scenes, Headlines, Outcome, PageSummary, Suite};
use crate::metrics::{interpolate_linear, relative_rmse, rmse};
use crate::plot::{self, Axes, LegendPosition, Series};
use crate::reference::RunupData;
use crate::report::{pct, sig, Table};
use anyhow::Context as _;
use mps_cases::run::ProbeSummary;
use mps_cases::Scene;

/// The paper's range of H/h (docs/method.md §7.3).
pub const RANGE: (f64, f64) = (0.29, 0.61);
/// Largest H/h gap across which the model may be interpolated (docs/method.md §9).
pub const MAX_GAP: f64 = 0.05;
/// RMSE of the best least-squares cubic through the 16 points, in h (docs/method.md §7.3).
pub const SCATTER_FLOOR: f64 = 0.041;
/// H/h of the single-height studies (convergence, speed–accuracy,
/// stability): a laboratory point.
pub const STUDY_RATIO: f64 = 0.41;

/// Solver variants that change nothing but round-off-level detail (each
/// converges to 1e-8 or tighter): (name, label tag, override). The spread of
/// their run-ups is how much of the answer the chaotic particle motion
/// leaves undetermined, the error bar of a single run.
pub const SOLVER_VARIANTS: [(&str, &str, &str); 2] = [
    (
        "Jacobi-PCG, 1e-8",
        "jacobi",
        r#"numerics.ppe.solver={kind="conjugate_gradient",preconditioner="jacobi"}"#,
    ),
    (
        "AMG-PCG, 1e-10",
        "tol10",
        r#"numerics.ppe.solver={kind="conjugate_gradient",tolerance=1e-10}"#,
    ),
];

/// The figures of the run-up page.
#[derive(Debug, Clone)]
pub struct RunupResult {
    /// Particle spacing of the sweep, m.
    pub spacing: f64,
    /// Still-water depth h of the run-up scene, m.
    pub depth: f64,
    /// (H/h, R/h) of every completed run of the sweep.
    pub grid: Vec<(f64, f64)>,
    /// "H/h = …: reason" of every run that gave no run-up.
    pub failures: Vec<String>,
    /// Wall time of the sweep, s.
    pub wall_s: f64,
    /// The comparison with the laboratory points, or why there is none.
    pub lab: Result<LabComparison, String>,
    /// The round-off ensemble.
    pub ensemble: Ensemble,
}

/// The model interpolated to the laboratory H/h and its errors.
#[derive(Debug, Clone, PartialEq)]
pub struct LabComparison {
    /// (H/h, lab R/h, model R/h) at each laboratory point in [`RANGE`].
    pub points: Vec<(f64, f64, f64)>,
    /// RMSE of R/h, in h.
    pub rmse: f64,
    /// Relative RMSE, a fraction.
    pub relative_rmse: f64,
    /// Mean of model − lab, in h.
    pub bias: f64,
}

/// The sweep repeated with [`SOLVER_VARIANTS`] at some H/h.
#[derive(Debug, Clone, PartialEq)]
pub struct Ensemble {
    /// The H/h of the ensemble.
    pub ratios: Vec<f64>,
    /// `members[k][m]`: R/h at `ratios[k]` of member m (0: the default
    /// solver, then [`SOLVER_VARIANTS`]); `None` where the run stopped.
    pub members: Vec<Vec<Option<f64>>>,
    /// RMSE against the laboratory points of each variant whose runs cover
    /// the whole sweep: (variant name, RMSE in h).
    pub variant_rmse: Vec<(&'static str, f64)>,
}

impl Ensemble {
    /// Spread (max − min) of each row whose members all completed.
    pub fn spreads(&self) -> Vec<Option<f64>> {
        self.members.iter().map(|row| spread(row)).collect()
    }
}

impl RunupResult {
    /// Spread (max − min) of R/h at H/h = `ratio` over the default run and
    /// the [`SOLVER_VARIANTS`], if the ensemble ran there and all completed.
    pub fn round_off_spread(&self, ratio: f64) -> Option<f64> {
        let k = self
            .ensemble
            .ratios
            .iter()
            .position(|r| (r - ratio).abs() < 1e-9)?;
        spread(&self.ensemble.members[k])
    }
}

/// max − min of the values, if none is missing.
fn spread(row: &[Option<f64>]) -> Option<f64> {
    let vals: Vec<f64> = row.iter().flatten().copied().collect();
    (vals.len() == row.len()).then(|| {
        vals.iter().copied().fold(f64::MIN, f64::max)
            - vals.iter().copied().fold(f64::MAX, f64::min)
    })
}

/// Maximum run-up R/h of a completed run-up run.
pub fn max_runup(o: &Outcome) -> anyhow::Result<f64> {
    o.completed()?
        .summary
        .probes
        .iter()
        .find_map(|p| match p {
            ProbeSummary::Runup { max_over_depth, .. } => *max_over_depth,
            _ => None,
        })
        .context("no run-up maximum")
}

/// Still-water depth h of the run-up scene, m.
pub fn depth() -> anyhow::Result<f64> {
    Ok(Scene::from_toml_str_with(scenes::RUNUP, &[], None)?
        .fluid
        .depth)
}

/// Overrides of a run-up run at H/h = `ratio` and spacing `spacing`; the
/// depth h is the run-up scene's.
pub fn overrides(ratio: f64, spacing: f64) -> anyhow::Result<Vec<String>> {
    let depth = depth()?;
    Ok(vec![
        format!("fluid.initial.height={}", ratio * depth),
        format!("numerics.particle_spacing={spacing}"),
    ])
}

/// Run label of the sweep at H/h = `ratio`.
fn label(ratio: f64) -> String {
    format!("runup_{:03}", (ratio * 100.0).round() as i64)
}

/// The comparison with the laboratory points: (H/h, lab R/h, model R/h).
pub fn compare(grid: &[(f64, f64)], data: &RunupData) -> anyhow::Result<Vec<(f64, f64, f64)>> {
    let (xs, ys): (Vec<f64>, Vec<f64>) = grid.iter().copied().unzip();
    data.in_range(RANGE.0, RANGE.1)
        .iter()
        .map(|p| {
            Ok((
                p.h_over_h,
                p.r_over_h,
                interpolate_linear(&xs, &ys, p.h_over_h, MAX_GAP)?,
            ))
        })
        .collect()
}

/// RMSE, relative RMSE and mean bias of a comparison.
pub fn lab_errors(points: Vec<(f64, f64, f64)>) -> anyhow::Result<LabComparison> {
    let model: Vec<f64> = points.iter().map(|c| c.2).collect();
    let lab: Vec<f64> = points.iter().map(|c| c.1).collect();
    let rmse = rmse(&model, &lab)?;
    let relative_rmse = relative_rmse(&model, &lab)?;
    let bias = points.iter().map(|c| c.2 - c.1).sum::<f64>() / points.len() as f64;
    Ok(LabComparison {
        points,
        rmse,
        relative_rmse,
        bias,
    })
}

/// Runs the sweep and its ensemble.
pub fn compute(suite: &mut Suite) -> anyhow::Result<RunupResult> {
    let spacing = suite.profile.runup_spacing;
    let data = RunupData::embedded();
    let mut grid = Vec::new();
    let mut failures = Vec::new();
    let mut wall_s = 0.0;
    for &ratio in &suite.profile.runup_grid.clone() {
        let o = suite.run(&label(ratio), scenes::RUNUP, &overrides(ratio, spacing)?)?;
        wall_s += o.wall_s;
        match max_runup(&o) {
            Ok(r) => grid.push((ratio, r)),
            Err(e) => failures.push(format!("H/h = {ratio}: {e}")),
        }
    }
    let lab = match compare(&grid, &data) {
        Ok(points) => Ok(lab_errors(points)?),
        Err(e) => Err(e.to_string()),
    };
    let ensemble = ensemble(suite, &grid, &data)?;
    Ok(RunupResult {
        spacing,
        depth: depth()?,
        grid,
        failures,
        wall_s,
        lab,
        ensemble,
    })
}

/// Repeats the run-up at the profile's ensemble H/h with [`SOLVER_VARIANTS`].
fn ensemble(suite: &mut Suite, grid: &[(f64, f64)], data: &RunupData) -> anyhow::Result<Ensemble> {
    let spacing = suite.profile.runup_spacing;
    let ratios = suite.profile.runup_ensemble_grid.clone();
    let mut members: Vec<Vec<Option<f64>>> = Vec::new();
    for &ratio in &ratios {
        let default = grid
            .iter()
            .find(|g| (g.0 - ratio).abs() < 1e-9)
            .map(|g| g.1);
        let mut row = vec![default];
        for (_, tag, set) in SOLVER_VARIANTS {
            let mut ov = overrides(ratio, spacing)?;
            ov.push(set.to_string());
            let o = suite.run(&format!("{}_{tag}", label(ratio)), scenes::RUNUP, &ov)?;
            row.push(max_runup(&o).ok());
        }
        members.push(row);
    }
    let variant_rmse = variant_rmse(&ratios, &members, grid.len(), data)?;
    Ok(Ensemble {
        ratios,
        members,
        variant_rmse,
    })
}

/// Each variant's RMSE, where its runs cover the whole sweep (`sweep_len` H/h).
fn variant_rmse(
    ratios: &[f64],
    members: &[Vec<Option<f64>>],
    sweep_len: usize,
    data: &RunupData,
) -> anyhow::Result<Vec<(&'static str, f64)>> {
    let mut rmses = Vec::new();
    for m in 1..=SOLVER_VARIANTS.len() {
        let g: Option<Vec<(f64, f64)>> = ratios
            .iter()
            .zip(members)
            .map(|(x, row)| row[m].map(|r| (*x, r)))
            .collect();
        if let (Some(g), true) = (g, ratios.len() == sweep_len) {
            if let Ok(cmp) = compare(&g, data) {
                let model: Vec<f64> = cmp.iter().map(|c| c.2).collect();
                let lab: Vec<f64> = cmp.iter().map(|c| c.1).collect();
                rmses.push((SOLVER_VARIANTS[m - 1].0, rmse(&model, &lab)?));
            }
        }
    }
    Ok(rmses)
}

/// Writes `runup.md` and `runup.png`; adds the headlines.
pub fn render(r: &RunupResult, suite: &Suite, h: &mut Headlines) -> anyhow::Result<PageSummary> {
    let data = RunupData::embedded();
    let mut page = intro(r.spacing, r.depth, &data);
    let mut lines = Vec::new();
    if !r.failures.is_empty() {
        page.push_str(&format!(
            "**Runs that stopped:** {}\n\n",
            r.failures.join("; ")
        ));
    }
    let mut t = Table::new(&["H/h", "R/h model"]);
    for (x, rh) in &r.grid {
        t.row(&[sig(*x, 2), sig(*rh, 3)]);
    }
    page.push_str("## Model runs\n\n");
    page.push_str(&t.render());
    match &r.lab {
        Ok(c) => {
            page.push_str(&lab_section(c));
            h.num("runup.rmse_h", c.rmse, 3);
            h.num("runup.relative_rmse", c.relative_rmse, 3);
            h.num("runup.bias_h", c.bias, 3);
            lines.push(format!(
                "Run-up RMSE {} h ({} relative) over {} laboratory points, mean bias {:+.3} h; paper: 3.7 % (MPS), 1 % (SPH); data scatter floor {SCATTER_FLOOR} h.",
                sig(c.rmse, 3),
                pct(c.relative_rmse, 1).trim_start_matches('+'),
                c.points.len(),
                c.bias
            ));
        }
        Err(e) => {
            page.push_str(&format!("\nNo RMSE: {e}\n\n"));
            lines.push(format!("No run-up RMSE: {e}"));
        }
    }
    for (x, rh) in &r.grid {
        h.num(&format!("runup.r_over_h_at_{x:.2}"), *rh, 3);
    }
    let (section, ensemble_lines) = ensemble_section(&r.ensemble, h);
    page.push_str(&section);
    lines.extend(ensemble_lines);
    let lab: Vec<(f64, f64)> = data
        .points
        .iter()
        .map(|p| (p.h_over_h, p.r_over_h))
        .collect();
    plot::line_chart(
        &suite.page("runup.png"),
        "Maximum run-up on a vertical wall",
        "H/h",
        "R/h",
        &[
            Series::points("laboratory (Chan & Street 1970, Fig. 11)", lab),
            Series::line_and_points("MPS", r.grid.clone()),
        ],
        Axes::linear().with_legend(LegendPosition::UpperLeft),
    )?;
    page.push_str("![R/h against H/h](runup.png)\n\n");
    page.push_str(&format!(
        "Wall time of the sweep here: {} s ({} runs).\n",
        sig(r.wall_s, 3),
        r.grid.len() + r.failures.len()
    ));
    crate::report::write_page(&suite.page("runup.md"), &page)?;
    Ok(PageSummary {
        file: "runup.md",
        title: "Run-up on a vertical wall (docs/method.md §7.3)",
        lines,
    })
}

/// Title, what is compared and the settings.
fn intro(spacing: f64, depth: f64, data: &RunupData) -> String {
    let mut page =
        String::from("# Solitary-wave run-up on a vertical wall (docs/method.md §7.3)\n\n");
    page.push_str(&format!(
        "**Compared:** the maximum run-up R (highest fluid particle within 1.5 l0 of the right wall, above still water) \
         against the laboratory points. **Data:** `data/runup_vertical_wall_experiments.csv` — {} \
         **Metric:** the model is run on a grid of H/h and interpolated linearly to each laboratory H/h in {}–{} \
         (grid gaps ≤ {MAX_GAP}, never extrapolated); RMSE of R/h in units of h and relative RMSE in %. \
         The paper reports 3.7 % (MPS) and 1 % (SPH, Monaghan & Kos 1999); the data's own scatter floor \
         (best cubic through the 16 points) is {SCATTER_FLOOR} h (docs/method.md §7.3, §9).\n\n\
         **Settings:** tank 3 m, h = {depth} m, crest starting at x0 = 1.0 m, inviscid, paper's initial velocity, spacing {} m \
         (h/l0 = {}), quartic spline r_e = 3.1 l0, the number-density PPE source (docs/method.md §3.3), Courant 0.1. \
         Note the 3 m tank of docs/method.md §7.3 is \
         shorter than a whole solitary wave (the wave is truncated at both walls, see the scene file), which the laboratory \
         wave was not.\n\n",
        data.source.join(" "),
        RANGE.0,
        RANGE.1,
        sig(spacing, 3),
        sig(depth / spacing, 3)
    ));
    page
}

/// The table against the laboratory points and the RMSE line.
fn lab_section(c: &LabComparison) -> String {
    let mut t = Table::new(&["H/h (lab)", "R/h lab", "R/h model", "model − lab"]);
    for (x, l, m) in &c.points {
        t.row(&[sig(*x, 2), sig(*l, 3), sig(*m, 3), format!("{:+.3}", m - l)]);
    }
    format!(
        "\n## Against the laboratory points\n\n{}\n**RMSE = {} h, relative RMSE = {}** over {} points \
         (mean bias {:+.3} h). Beside: paper MPS 3.7 %, SPH 1 %, data scatter floor {SCATTER_FLOOR} h.\n\n",
        t.render(),
        sig(c.rmse, 3),
        pct(c.relative_rmse, 1).trim_start_matches('+'),
        c.points.len(),
        c.bias
    )
}

/// The round-off section of the page and its summary lines; adds the
/// ensemble headlines.
fn ensemble_section(e: &Ensemble, h: &mut Headlines) -> (String, Vec<String>) {
    let mut head = vec!["H/h", "AMG-PCG, 1e-8 (default)"];
    head.extend(SOLVER_VARIANTS.iter().map(|v| v.0));
    head.push("spread (max − min)");
    let mut t = Table::new(&head);
    let mut spreads = Vec::new();
    for ((ratio, row), spread) in e.ratios.iter().zip(&e.members).zip(e.spreads()) {
        let mut cells = vec![sig(*ratio, 2)];
        cells.extend(
            row.iter()
                .map(|v| v.map_or("stopped".into(), |v| sig(v, 3))),
        );
        cells.push(spread.map_or("—".into(), |s| sig(s, 2)));
        t.row(&cells);
        spreads.extend(spread);
    }
    let mut page = format!(
        "## Round-off error bar\n\nThe same runs with the PPE solved differently, each to a relative residual of 1e-8 or tighter, \
         so that only round-off-level detail changes. Inviscid MPS particle motion amplifies such detail, so the spread is \
         the part of R/h that one run does not determine.\n\n{}\n",
        t.render()
    );
    let mut lines = Vec::new();
    if !spreads.is_empty() {
        let max = spreads.iter().copied().fold(0.0, f64::max);
        let mean = spreads.iter().sum::<f64>() / spreads.len() as f64;
        h.num("runup.ensemble.max_spread_h", max, 2);
        h.num("runup.ensemble.mean_spread_h", mean, 2);
        page.push_str(&format!(
            "Spread of R/h: mean {} h, largest {} h over {} H/h.",
            sig(mean, 2),
            sig(max, 2),
            spreads.len()
        ));
        lines.push(format!(
            "Round-off error bar of one run-up run (3 PPE solver variants): mean spread {} h, largest {} h.",
            sig(mean, 2),
            sig(max, 2)
        ));
    }
    if !e.variant_rmse.is_empty() {
        let list: Vec<String> = e
            .variant_rmse
            .iter()
            .map(|(n, e)| format!("{n}: {} h", sig(*e, 3)))
            .collect();
        page.push_str(&format!(
            " RMSE against the laboratory points with the other solvers: {}.",
            list.join(", ")
        ));
        lines.push(format!(
            "Run-up RMSE with the other solvers: {}.",
            list.join(", ")
        ));
    }
    page.push_str("\n\n");
    (page, lines)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread_is_max_minus_min_and_needs_every_member() {
        assert_eq!(spread(&[Some(1.0), Some(0.75), Some(1.25)]), Some(0.5));
        assert_eq!(spread(&[Some(1.0), None, Some(1.25)]), None);
    }

    #[test]
    fn round_off_spread_is_found_by_ratio() {
        let r = RunupResult {
            spacing: 0.05,
            depth: 0.5,
            grid: vec![],
            failures: vec![],
            wall_s: 0.0,
            lab: Err("none".into()),
            ensemble: Ensemble {
                ratios: vec![0.33, 0.41],
                members: vec![
                    vec![Some(0.5), Some(0.5), Some(0.5)],
                    vec![Some(1.0), Some(1.5), Some(0.75)],
                ],
                variant_rmse: vec![],
            },
        };
        assert_eq!(r.round_off_spread(0.41), Some(0.75));
        assert_eq!(r.round_off_spread(0.33), Some(0.0));
        assert_eq!(r.round_off_spread(0.45), None);
    }

    #[test]
    fn lab_errors_of_a_constant_offset() {
        // The model 0.25 above the lab at 2 and 4: RMSE 0.25, relative sqrt((1/64 + 1/256)/2).
        let c = lab_errors(vec![(0.3, 2.0, 2.25), (0.4, 4.0, 4.25)]).unwrap();
        assert_eq!(c.rmse, 0.25);
        assert_eq!(c.bias, 0.25);
        assert!((c.relative_rmse - ((1.0 / 64.0 + 1.0 / 256.0) / 2.0f64).sqrt()).abs() < 1e-15);
    }

    #[test]
    fn compare_interpolates_the_model_at_each_laboratory_point() {
        let data = RunupData::parse("H_over_h,R_over_h\n0.30,0.6\n0.35,0.9\n", "t.csv").unwrap();
        let cmp = compare(&[(0.29, 0.5), (0.33, 0.7), (0.37, 1.1)], &data).unwrap();
        assert_eq!(cmp.len(), 2);
        assert!((cmp[0].2 - 0.55).abs() < 1e-12, "{cmp:?}");
        assert!((cmp[1].2 - 0.9).abs() < 1e-12, "{cmp:?}");
        // A sweep that stops short of a laboratory point refuses to extrapolate.
        assert!(compare(&[(0.29, 0.5), (0.33, 0.7)], &data).is_err());
    }

    #[test]
    fn overrides_scale_the_height_by_the_scene_depth() {
        let depth = depth().unwrap();
        let ov = overrides(0.4, 0.05).unwrap();
        assert_eq!(ov[0], format!("fluid.initial.height={}", 0.4 * depth));
        assert_eq!(ov[1], "numerics.particle_spacing=0.05");
    }
}
