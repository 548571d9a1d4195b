//! Maximum run-up of a solitary wave on a vertical wall (`docs/method.md`
//! §7.3), R/h against H/h, compared with the laboratory points (RMSE in h
//! and %, §9).
//!
//! Two tanks: the paper's 3 m tank (the reproduction) and the long tank of
//! §7.5 that holds the whole wave (the headline). [`compute`] runs the
//! sweeps and the round-off ensembles of the 3 m tank (paper's scheme) and
//! of the long tank (default scheme), each run read by the
//! interpolated-surface probe and the former particle-top probe, and
//! returns a [`RunupResult`]; [`render`] writes `runup.md` and `runup.png`
//! from it.

use super::{scenes, Headlines, Outcome, PageSummary, Profile, RunSpec, Suite, SOLVER_VARIANTS};
use crate::metrics::{interpolate_linear, relative_rmse, rmse, spread};
use crate::plot::{self, Axes, LegendPosition, Series};
use crate::reference::RunupData;
use crate::report::{pct, sig, Table};
use anyhow::Context as _;
use mps_cases::run::ProbeSummary;
use mps_cases::scene::TAIL_FRACTION;
use mps_cases::solitary::SolitaryWave;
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

/// The run-up probe of the scenes: the interpolated surface (docs/method.md §8).
pub const PROBE: &str = "runup_right";
/// The former single-particle reading on the same runs.
pub const PROBE_PARTICLE: &str = "runup_right_particle";
/// The wall-force probe of both run-up scenes.
pub const FORCE_PROBE: &str = "wall_force_right";
/// Time after the crest's nominal arrival at the wall that the long tank
/// runs on, s (the margin of runup_wall.toml, docs/method.md §7.5).
pub const END_MARGIN: f64 = 1.0;

/// The two tanks of the page (docs/method.md §7.3, §7.5).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tank {
    /// The paper's 3 m tank, the wave truncated (the reproduction).
    Paper,
    /// The tank that holds the whole wave, its length following H/h.
    Long,
}

/// The scheme of a run-up sweep (docs/method.md §3.8, §4, §7.7).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scheme {
    /// The scene's own, the solver's default: the consistent scheme with
    /// its initial state.
    Default,
    /// The paper's approximate projection and start, set over the scene's.
    Paper,
}

impl Scheme {
    /// The scene overrides of the scheme.
    pub fn overrides(self) -> Vec<String> {
        match self {
            Scheme::Default => super::scheme::consistent(),
            Scheme::Paper => super::scheme::paper(),
        }
    }

    /// Run-label infix.
    fn tag(self) -> &'static str {
        match self {
            Scheme::Default => "",
            Scheme::Paper => "_paper",
        }
    }

    /// What the page calls it.
    pub fn title(self) -> &'static str {
        match self {
            Scheme::Default => "default scheme",
            Scheme::Paper => "paper's scheme",
        }
    }
}

impl Tank {
    /// Scene text.
    fn scene(self) -> &'static str {
        match self {
            Tank::Paper => scenes::RUNUP,
            Tank::Long => scenes::RUNUP_LONG,
        }
    }

    /// Run-label prefix.
    fn tag(self) -> &'static str {
        match self {
            Tank::Paper => "runup",
            Tank::Long => "runup_long",
        }
    }

    /// What the page calls it.
    pub fn title(self) -> &'static str {
        match self {
            Tank::Paper => "3 m tank (the paper's, wave truncated)",
            Tank::Long => "long tank (whole wave inside)",
        }
    }

    /// Overrides of a run of `scheme` at H/h = `ratio` and spacing
    /// `spacing`.
    pub fn overrides(
        self,
        ratio: f64,
        spacing: f64,
        scheme: Scheme,
    ) -> anyhow::Result<Vec<String>> {
        let mut ov = overrides(ratio, spacing)?;
        ov.extend(scheme.overrides());
        if self == Tank::Long {
            // The tank of the wave this run starts (its height and width).
            let scene = Scene::from_toml_str_with(scenes::RUNUP_LONG, &ov, None)?;
            let (wave, _) = scene
                .solitary()
                .context("the long run-up scene starts a solitary wave")?;
            let t = LongTank::of(&wave, spacing, scene.fluid.gravity);
            ov.extend([
                format!("fluid.initial.crest_x={}", t.crest_x),
                format!("domain.width={}", t.width),
                format!("numerics.end_time={}", t.end_time),
            ]);
        }
        Ok(ov)
    }

    /// Run label of `scheme` at H/h = `ratio`.
    fn label(self, ratio: f64, scheme: Scheme) -> String {
        format!(
            "{}{}_{:03}",
            self.tag(),
            scheme.tag(),
            (ratio * 100.0).round() as i64
        )
    }

    /// The run of `scheme` at H/h = `ratio` and spacing `spacing`.
    fn spec(self, ratio: f64, spacing: f64, scheme: Scheme) -> anyhow::Result<RunSpec> {
        Ok(RunSpec::new(
            self.label(ratio, scheme),
            self.scene(),
            self.overrides(ratio, spacing, scheme)?,
        ))
    }
}

/// The run of `tank` and `scheme` at H/h = `ratio` and `spacing` with the
/// solver variant (`tag`, `set`) of [`SOLVER_VARIANTS`].
fn ensemble_spec(
    (tank, ratio, spacing, scheme): (Tank, f64, f64, Scheme),
    tag: &str,
    set: &str,
) -> anyhow::Result<RunSpec> {
    Ok(tank
        .spec(ratio, spacing, scheme)?
        .with_solver_variant(tag, set))
}

/// The page's runs: the sweeps, then the ensembles.
pub fn plan(p: &Profile) -> anyhow::Result<Vec<RunSpec>> {
    let mut specs = Vec::new();
    for (tank, grid, spacing, scheme) in sweeps(p) {
        for &ratio in grid {
            specs.push(tank.spec(ratio, spacing, scheme)?);
        }
    }
    for (tank, grid, spacing, scheme) in ensembles(p) {
        for &ratio in grid {
            for (_, tag, set) in SOLVER_VARIANTS {
                specs.push(ensemble_spec((tank, ratio, spacing, scheme), tag, set)?);
            }
        }
    }
    Ok(specs)
}

/// The page's round-off ensembles: (tank, H/h grid, spacing, scheme) of
/// the sweep each repeats with [`SOLVER_VARIANTS`]. The 3 m tank's is the
/// paper's reproduction; the long tank's is the default scheme's, the
/// error bar of the headline and of the convergence study's R/h.
fn ensembles(p: &Profile) -> [(Tank, &[f64], f64, Scheme); 2] {
    [
        (
            Tank::Paper,
            &p.runup_ensemble_grid,
            p.runup_spacing,
            Scheme::Paper,
        ),
        (
            Tank::Long,
            &p.long_runup_ensemble_grid,
            p.long_runup_spacing,
            Scheme::Default,
        ),
    ]
}

/// The page's sweeps: (tank, H/h grid, spacing, scheme).
fn sweeps(p: &Profile) -> [(Tank, &[f64], f64, Scheme); 3] {
    [
        (Tank::Paper, &p.runup_grid, p.runup_spacing, Scheme::Paper),
        (
            Tank::Long,
            &p.long_runup_grid,
            p.long_runup_spacing,
            Scheme::Default,
        ),
        (
            Tank::Long,
            &p.long_runup_grid,
            p.long_runup_spacing,
            Scheme::Paper,
        ),
    ]
}

/// The long tank at one wave height (docs/method.md §7.5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LongTank {
    /// Crest position at t = 0: the 1 % tail distance d rounded up to a
    /// spacing, m.
    pub crest_x: f64,
    /// Tank length 2 x0, m (the right wall as far beyond the crest).
    pub width: f64,
    /// End time x0 / c + [`END_MARGIN`], s.
    pub end_time: f64,
}

impl LongTank {
    /// The tank for the first-order wave of depth `h` and height `big_h`,
    /// spacing `l0`, gravity `g`.
    pub fn at(h: f64, big_h: f64, l0: f64, g: f64) -> Self {
        Self::of(&SolitaryWave::first_order(h, big_h, 0.0), l0, g)
    }

    /// The tank for `wave` (its crest position aside), spacing `l0`,
    /// gravity `g`.
    pub fn of(wave: &SolitaryWave, l0: f64, g: f64) -> Self {
        let crest_x = (wave.tail_distance(TAIL_FRACTION) / l0).ceil() * l0;
        Self {
            crest_x,
            width: 2.0 * crest_x,
            end_time: crest_x / wave.celerity(g) + END_MARGIN,
        }
    }
}

/// The figures of the run-up page.
#[derive(Debug, Clone)]
pub struct RunupResult {
    /// Still-water depth h of the run-up scenes, m.
    pub depth: f64,
    /// The 3 m tank's sweep.
    pub paper: Sweep,
    /// The long tank's sweep.
    pub long: Sweep,
    /// The long tank's sweep with the paper's scheme and start.
    pub long_paper: Sweep,
    /// The round-off ensemble of the 3 m tank (paper's scheme).
    pub ensemble: Ensemble,
    /// The round-off ensemble of the long tank (default scheme).
    pub long_ensemble: Ensemble,
}

/// One tank's sweep over H/h, read with both probes.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// Which tank.
    pub tank: Tank,
    /// Which scheme.
    pub scheme: Scheme,
    /// Particle spacing, m.
    pub spacing: f64,
    /// (H/h, R/h) of every completed run, interpolated surface ([`PROBE`]).
    pub grid: Vec<(f64, f64)>,
    /// The same runs read by [`PROBE_PARTICLE`].
    pub grid_particle: Vec<(f64, f64)>,
    /// (H/h, largest smoothed wall force / (ρ g h²/2), its time in s) of
    /// the same runs ([`FORCE_PROBE`]).
    pub forces: Vec<(f64, f64, f64)>,
    /// "H/h = …: reason" of every run that gave no run-up.
    pub failures: Vec<String>,
    /// Wall time of the sweep, s.
    pub wall_s: f64,
    /// The comparison with the laboratory points, or why there is none.
    pub lab: Result<LabComparison, String>,
    /// The same with the particle-top readings.
    pub lab_particle: Result<LabComparison, String>,
}

impl Sweep {
    /// What the page calls the sweep: its tank, and its scheme when not the
    /// default.
    pub fn title(&self) -> String {
        match self.scheme {
            Scheme::Default => self.tank.title().to_string(),
            Scheme::Paper => format!("{}, {}", self.tank.title(), self.scheme.title()),
        }
    }
}

/// The model interpolated to the laboratory H/h and its errors.
#[derive(Debug, Clone, PartialEq)]
pub struct LabComparison {
    /// (H/h, lab R/h, model R/h) at each laboratory point compared.
    pub points: Vec<(f64, f64, f64)>,
    /// RMSE of R/h, in h.
    pub rmse: f64,
    /// Relative RMSE, a fraction.
    pub relative_rmse: f64,
    /// Mean of model − lab, in h.
    pub bias: f64,
}

/// A sweep repeated with [`SOLVER_VARIANTS`] at some H/h, read with
/// both probes from the same runs.
#[derive(Debug, Clone, PartialEq)]
pub struct Ensemble {
    /// The tank of the sweep it repeats.
    pub tank: Tank,
    /// Its scheme.
    pub scheme: Scheme,
    /// Its spacing, m.
    pub spacing: f64,
    /// The H/h of the ensemble.
    pub ratios: Vec<f64>,
    /// `members[k][m]`: R/h ([`PROBE`]) at `ratios[k]` of member m (0: the
    /// default solver, then [`SOLVER_VARIANTS`]); `None` where the run stopped.
    pub members: Vec<Vec<Option<f64>>>,
    /// The same with [`PROBE_PARTICLE`].
    pub members_particle: Vec<Vec<Option<f64>>>,
    /// RMSE against the laboratory points of each variant whose runs cover
    /// the whole sweep: (variant name, RMSE in h).
    pub variant_rmse: Vec<(&'static str, f64)>,
}

impl Ensemble {
    /// What the page calls it: the tank and the scheme.
    pub fn title(&self) -> String {
        let tank = match self.tank {
            Tank::Paper => "3 m tank",
            Tank::Long => "long tank",
        };
        format!("{tank}, {}", self.scheme.title())
    }

    /// Spread (max − min) of each row whose members all completed.
    pub fn spreads(&self) -> Vec<Option<f64>> {
        self.members.iter().map(|row| spread(row)).collect()
    }

    /// The same for the particle-top readings.
    pub fn spreads_particle(&self) -> Vec<Option<f64>> {
        self.members_particle
            .iter()
            .map(|row| spread(row))
            .collect()
    }
}

impl RunupResult {
    /// Spread (max − min) of R/h ([`PROBE`]) at H/h = `ratio` over the
    /// default run and the [`SOLVER_VARIANTS`] in the long tank with the
    /// default scheme (the convergence study's runs), if that ensemble ran
    /// there and all completed.
    pub fn round_off_spread(&self, ratio: f64) -> Option<f64> {
        let e = &self.long_ensemble;
        let k = e.ratios.iter().position(|r| (r - ratio).abs() < 1e-9)?;
        spread(&e.members[k])
    }
}

/// Maximum run-up R/h of the probe `probe` of a completed run.
pub fn max_runup_of(o: &Outcome, probe: &str) -> anyhow::Result<f64> {
    o.completed()?
        .summary
        .probes
        .iter()
        .find_map(|p| match p {
            ProbeSummary::Runup {
                name,
                max_over_depth,
                ..
            } if name == probe => *max_over_depth,
            _ => None,
        })
        .with_context(|| format!("no run-up maximum from probe `{probe}`"))
}

/// (largest wall force / (ρ g h²/2), its time) of a completed run-up run
/// ([`FORCE_PROBE`]).
pub fn max_wall_force(o: &Outcome) -> anyhow::Result<(f64, f64)> {
    o.completed()?
        .summary
        .probes
        .iter()
        .find_map(|p| match p {
            ProbeSummary::WallForce {
                name,
                max_over_hydrostatic: Some(f),
                time_of_max: Some(t),
                ..
            } if name == FORCE_PROBE => Some((*f, *t)),
            _ => None,
        })
        .with_context(|| format!("no wall-force maximum from probe `{FORCE_PROBE}`"))
}

/// Maximum run-up R/h of a completed run-up run ([`PROBE`]).
pub fn max_runup(o: &Outcome) -> anyhow::Result<f64> {
    max_runup_of(o, PROBE)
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

/// The laboratory points in `range` (H/h) against the model interpolated
/// there: (H/h, lab R/h, model R/h).
pub fn compare(
    grid: &[(f64, f64)],
    data: &RunupData,
    range: (f64, f64),
) -> anyhow::Result<Vec<(f64, f64, f64)>> {
    let (xs, ys): (Vec<f64>, Vec<f64>) = grid.iter().copied().unzip();
    data.in_range(range.0, range.1)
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

/// [`RANGE`] within the span of the requested grid (a sweep that does not
/// reach [`RANGE`]'s ends is compared where it runs, never extrapolated).
pub fn compared_range(grid: &[f64]) -> (f64, f64) {
    let lo = grid.iter().copied().fold(f64::MAX, f64::min);
    let hi = grid.iter().copied().fold(f64::MIN, f64::max);
    (RANGE.0.max(lo), RANGE.1.min(hi))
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

/// The comparison of `grid` with the laboratory points in `range`, or why
/// there is none.
fn lab_comparison(
    grid: &[(f64, f64)],
    data: &RunupData,
    range: (f64, f64),
) -> anyhow::Result<Result<LabComparison, String>> {
    Ok(match compare(grid, data, range) {
        Ok(points) => Ok(lab_errors(points)?),
        Err(e) => Err(e.to_string()),
    })
}

/// Runs one tank's sweep of `scheme` over `ratios` at `spacing`.
fn sweep(
    suite: &mut Suite,
    (tank, ratios, spacing, scheme): (Tank, &[f64], f64, Scheme),
) -> anyhow::Result<Sweep> {
    let data = RunupData::embedded();
    let (mut grid, mut grid_particle, mut failures) = (Vec::new(), Vec::new(), Vec::new());
    let mut forces = Vec::new();
    let mut wall_s = 0.0;
    for &ratio in ratios {
        let o = suite.run_spec(&tank.spec(ratio, spacing, scheme)?)?;
        wall_s += o.wall_s;
        match (max_runup(&o), max_runup_of(&o, PROBE_PARTICLE)) {
            (Ok(r), Ok(rp)) => {
                grid.push((ratio, r));
                grid_particle.push((ratio, rp));
            }
            (Err(e), _) | (_, Err(e)) => failures.push(format!("H/h = {ratio}: {e}")),
        }
        if let Ok((f, t)) = max_wall_force(&o) {
            forces.push((ratio, f, t));
        }
    }
    let range = compared_range(ratios);
    Ok(Sweep {
        tank,
        scheme,
        spacing,
        lab: lab_comparison(&grid, &data, range)?,
        lab_particle: lab_comparison(&grid_particle, &data, range)?,
        grid,
        grid_particle,
        forces,
        failures,
        wall_s,
    })
}

/// Runs the sweeps and the ensembles.
pub fn compute(suite: &mut Suite) -> anyhow::Result<RunupResult> {
    let p = suite.profile.clone();
    let [paper, long, long_paper] = sweeps(&p);
    let paper = sweep(suite, paper)?;
    let long = sweep(suite, long)?;
    let long_paper = sweep(suite, long_paper)?;
    let [of_paper, of_long] = ensembles(&p);
    let ensemble = repeated(suite, &paper, of_paper.1)?;
    let long_ensemble = repeated(suite, &long, of_long.1)?;
    Ok(RunupResult {
        depth: depth()?,
        paper,
        long,
        long_paper,
        ensemble,
        long_ensemble,
    })
}

/// Repeats `sweep` at H/h = `ratios` with [`SOLVER_VARIANTS`].
fn repeated(suite: &mut Suite, sweep: &Sweep, ratios: &[f64]) -> anyhow::Result<Ensemble> {
    let data = RunupData::embedded();
    let (tank, scheme, spacing) = (sweep.tank, sweep.scheme, sweep.spacing);
    let ratios = ratios.to_vec();
    let of = |grid: &[(f64, f64)], ratio: f64| {
        grid.iter()
            .find(|g| (g.0 - ratio).abs() < 1e-9)
            .map(|g| g.1)
    };
    let (mut members, mut members_particle) = (Vec::new(), Vec::new());
    for &ratio in &ratios {
        let mut row = vec![of(&sweep.grid, ratio)];
        let mut row_particle = vec![of(&sweep.grid_particle, ratio)];
        for (_, tag, set) in SOLVER_VARIANTS {
            let o = suite.run_spec(&ensemble_spec((tank, ratio, spacing, scheme), tag, set)?)?;
            row.push(max_runup(&o).ok());
            row_particle.push(max_runup_of(&o, PROBE_PARTICLE).ok());
        }
        members.push(row);
        members_particle.push(row_particle);
    }
    let sweep_len = sweep.grid.len() + sweep.failures.len();
    let variant_rmse = variant_rmse(&ratios, &members, sweep_len, &data)?;
    Ok(Ensemble {
        tank,
        scheme,
        spacing,
        ratios,
        members,
        members_particle,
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
            if let Ok(cmp) = compare(&g, data, RANGE) {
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
    let mut page = intro(r, &data);
    let mut lines = Vec::new();
    for s in [&r.long, &r.long_paper, &r.paper] {
        if !s.failures.is_empty() {
            page.push_str(&format!(
                "**Runs that stopped ({}):** {}\n\n",
                s.title(),
                s.failures.join("; ")
            ));
        }
    }
    page.push_str("## Model runs\n\n");
    page.push_str(&runs_table(r));
    page.push_str("\n## Against the laboratory points\n\n");
    for (s, key) in [
        (&r.long, "runup"),
        (&r.long_paper, "runup.long_paper"),
        (&r.paper, "runup.paper_tank"),
    ] {
        page.push_str(&format!("### {}\n\n", s.title()));
        match &s.lab {
            Ok(c) => {
                page.push_str(&lab_section(c));
                h.num(&format!("{key}.rmse_h"), c.rmse, 3);
                h.num(&format!("{key}.relative_rmse"), c.relative_rmse, 3);
                h.num(&format!("{key}.bias_h"), c.bias, 3);
                lines.push(format!(
                    "Run-up RMSE, {}: {} h ({} relative) over {} laboratory points (H/h {}–{}), mean bias {:+.3} h; paper: 3.7 % (MPS), 1 % (SPH); data scatter floor {SCATTER_FLOOR} h.",
                    s.title(),
                    sig(c.rmse, 3),
                    pct(c.relative_rmse, 1).trim_start_matches('+'),
                    c.points.len(),
                    c.points.first().map_or(0.0, |p| p.0),
                    c.points.last().map_or(0.0, |p| p.0),
                    c.bias
                ));
            }
            Err(e) => {
                page.push_str(&format!("No RMSE: {e}\n\n"));
                lines.push(format!("No run-up RMSE, {}: {e}", s.title()));
            }
        }
    }
    for (x, rh) in &r.long.grid {
        h.num(&format!("runup.r_over_h_at_{x:.2}"), *rh, 3);
    }
    for (x, rh) in &r.long_paper.grid {
        h.num(&format!("runup.long_paper.r_over_h_at_{x:.2}"), *rh, 3);
    }
    for (x, rh) in &r.paper.grid {
        h.num(&format!("runup.paper_tank.r_over_h_at_{x:.2}"), *rh, 3);
    }
    let (section, force_line) = force_section(r, h);
    page.push_str(&section);
    lines.extend(force_line);
    let (section, probe_line) = probes_section(&r.paper, h);
    page.push_str(&section);
    lines.extend(probe_line);
    for (e, key) in [
        (&r.long_ensemble, "runup.long_ensemble"),
        (&r.ensemble, "runup.ensemble"),
    ] {
        let (section, ensemble_lines) = ensemble_section(e, key, h);
        page.push_str(&section);
        lines.extend(ensemble_lines);
    }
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
            Series::line_and_points("MPS, long tank (default scheme)", r.long.grid.clone()),
            Series::line_and_points("MPS, long tank, paper's scheme", r.long_paper.grid.clone()),
            Series::line_and_points("MPS, 3 m tank (paper's scheme)", r.paper.grid.clone()),
        ],
        Axes::linear().with_legend(LegendPosition::UpperLeft),
    )?;
    page.push_str("![R/h against H/h](runup.png)\n\n");
    page.push_str(&format!(
        "Wall time of the sweeps here: long tank {} s ({} runs), long tank with the paper's scheme {} s ({} runs), 3 m tank {} s ({} runs).\n",
        sig(r.long.wall_s, 3),
        r.long.grid.len() + r.long.failures.len(),
        sig(r.long_paper.wall_s, 3),
        r.long_paper.grid.len() + r.long_paper.failures.len(),
        sig(r.paper.wall_s, 3),
        r.paper.grid.len() + r.paper.failures.len()
    ));
    crate::report::write_page(&suite.page("runup.md"), &page)?;
    Ok(PageSummary {
        file: "runup.md",
        title: "Run-up on a vertical wall (docs/method.md §7.3, §7.5)",
        lines,
    })
}

/// Title, what is compared and the settings.
fn intro(r: &RunupResult, data: &RunupData) -> String {
    let mut page =
        String::from("# Solitary-wave run-up on a vertical wall (docs/method.md §7.3, §7.5)\n\n");
    page.push_str(&format!(
        "**Compared:** the maximum run-up R (the highest wet point of the interpolated free surface on the right wall's inner face, \
         above still water, docs/method.md §8) against the laboratory points. **Data:** `data/runup_vertical_wall_experiments.csv` — {} \
         **Metric:** the model is run on a grid of H/h and interpolated linearly to each laboratory H/h in {}–{} \
         (grid gaps ≤ {MAX_GAP}, never extrapolated; a grid that spans less is compared over its span); RMSE of R/h in units of h and relative RMSE in %. \
         The paper reports 3.7 % (MPS) and 1 % (SPH, Monaghan & Kos 1999); the data's own scatter floor \
         (best cubic through the 16 points) is {SCATTER_FLOOR} h (docs/method.md §7.3, §9).\n\n\
         **Tanks:** the long tank (docs/method.md §7.5, the headline) holds the whole wave as the laboratory flume did: the crest starts at \
         x0 = d, the distance at which η falls to 1 % of H (d = acosh(10)/k, k the width of the wave the run starts, rounded up to a spacing), the right wall is d beyond it, \
         and the run ends 1 s after the crest's nominal arrival; spacing {} m (h/l0 = {}). The paper's 3 m tank (docs/method.md §7.3, crest at x0 = 1.0 m) \
         is shorter than the wave, which is truncated at both walls; it is kept as the reproduction of the paper; spacing {} m (h/l0 = {}).\n\n\
         **Settings:** h = {} m, inviscid, quartic spline r_e = 3.1 l0, Courant 0.1. **The long tank** runs the solver's default, the consistent scheme \
         (docs/method.md §7.7: the exact projection, its shifting and its initial state: Serre's wave, whose width k⁻¹ is sqrt(1 + H/h) times the first-order one, \
         so its tank is as much longer, with the divergence-free velocity, on stretched columns), and again with **the paper's scheme**: the approximate projection with \
         the number-density PPE source (docs/method.md §3.3), the first-order wave on the lattice with the paper's initial velocity (k = sqrt(3H/(4h³))). \
         **The 3 m tank** is the paper's reproduction, with the paper's scheme and start.\n\n",
        data.source.join(" "),
        RANGE.0,
        RANGE.1,
        sig(r.long.spacing, 3),
        sig(r.depth / r.long.spacing, 3),
        sig(r.paper.spacing, 3),
        sig(r.depth / r.paper.spacing, 3),
        r.depth,
    ));
    page
}

/// R/h of every run of every sweep (interpolated surface).
fn runs_table(r: &RunupResult) -> String {
    let mut ratios: Vec<f64> = r
        .long
        .grid
        .iter()
        .chain(&r.paper.grid)
        .map(|g| g.0)
        .collect();
    ratios.sort_by(f64::total_cmp);
    ratios.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    let at = |grid: &[(f64, f64)], x: f64| {
        grid.iter()
            .find(|g| (g.0 - x).abs() < 1e-9)
            .map_or("—".to_string(), |g| sig(g.1, 3))
    };
    let mut t = Table::new(&[
        "H/h",
        "R/h long tank",
        "R/h long tank, paper's scheme",
        "R/h 3 m tank",
    ]);
    for x in ratios {
        t.row(&[
            sig(x, 2),
            at(&r.long.grid, x),
            at(&r.long_paper.grid, x),
            at(&r.paper.grid, x),
        ]);
    }
    t.render()
}

/// The wave load on the wall: the largest smoothed wall force of each run
/// in both tanks, beside the quasi-static (1 + R/h)².
fn force_section(r: &RunupResult, h: &mut Headlines) -> (String, Option<String>) {
    let mut page = String::from(
        "## Wave load on the wall\n\n\
         The horizontal force of the water on the right wall per metre of depth (the `wall_force` \
         probe, docs/method.md §8.3): the largest of its 0.02 s trailing mean from t = 0.2 s on, over \
         the hydrostatic ρ g h²/2 of still water. Beside it, (1 + R/h)², the hydrostatic force of \
         water standing still at the run-up height: a plain reference, not a theory of the peak. \
         The force of this scheme's pressures is noisy from step to step (about ±10 % of the load \
         even after the 0.02 s mean), so the largest value is an upper reading of a plateau.\n\n",
    );
    let mut t = Table::new(&[
        "tank",
        "H/h",
        "F max / (ρ g h²/2)",
        "at t (s)",
        "(1 + R/h)²",
    ]);
    for s in [&r.long, &r.paper] {
        for &(x, f, time) in &s.forces {
            let quasi = s
                .grid
                .iter()
                .find(|g| (g.0 - x).abs() < 1e-9)
                .map_or("—".to_string(), |g| sig((1.0 + g.1).powi(2), 3));
            t.row(&[
                s.tank.title().to_string(),
                sig(x, 2),
                sig(f, 3),
                sig(time, 3),
                quasi,
            ]);
        }
    }
    page.push_str(&t.render());
    page.push('\n');
    for &(x, f, _) in &r.long.forces {
        h.num(&format!("runup.wall_force_at_{x:.2}"), f, 3);
    }
    let line = r
        .long
        .forces
        .iter()
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|&(x, f, _)| {
            format!(
                "Largest wave load on the wall in the long tank: {} ρ g h²/2, at H/h = {x:.2}.",
                sig(f, 3)
            )
        });
    (page, line)
}

/// The table against the laboratory points and the RMSE line.
fn lab_section(c: &LabComparison) -> String {
    let mut t = Table::new(&["H/h (lab)", "R/h lab", "R/h model", "model − lab"]);
    for (x, l, m) in &c.points {
        t.row(&[sig(*x, 2), sig(*l, 3), sig(*m, 3), format!("{:+.3}", m - l)]);
    }
    format!(
        "{}\n**RMSE = {} h, relative RMSE = {}** over {} points \
         (mean bias {:+.3} h). Beside: paper MPS 3.7 %, SPH 1 %, data scatter floor {SCATTER_FLOOR} h.\n\n",
        t.render(),
        sig(c.rmse, 3),
        pct(c.relative_rmse, 1).trim_start_matches('+'),
        c.points.len(),
        c.bias
    )
}

/// The 3 m tank read by both probes on the same runs, once; adds the
/// particle-top RMSE headline.
fn probes_section(paper: &Sweep, h: &mut Headlines) -> (String, Option<String>) {
    let mut t = Table::new(&[
        "H/h",
        "R/h interpolated surface",
        "R/h highest particle",
        "difference",
    ]);
    for ((x, a), (_, b)) in paper.grid.iter().zip(&paper.grid_particle) {
        t.row(&[sig(*x, 2), sig(*a, 3), sig(*b, 3), format!("{:+.3}", a - b)]);
    }
    let rmse_of = |c: &Result<LabComparison, String>| {
        c.as_ref().map_or_else(
            |e| format!("none ({e})"),
            |c| format!("{} h", sig(c.rmse, 3)),
        )
    };
    let mut page = format!(
        "## The two probes on the same runs (3 m tank)\n\n\
         The interpolated surface (fluid fraction of the main body crossing 1/2, docs/method.md §8) against the former reading, the highest \
         fluid particle within 1.5 l0 of the wall (surface = \"particle_top\"), on the same runs. \
         Below this table the page uses the interpolated surface only.\n\n{}\n\
         RMSE against the laboratory points: interpolated surface {}, highest particle {}.\n\n",
        t.render(),
        rmse_of(&paper.lab),
        rmse_of(&paper.lab_particle),
    );
    let line = paper.lab_particle.as_ref().ok().map(|c| {
        h.num("runup.paper_tank.particle_top.rmse_h", c.rmse, 3);
        format!(
            "3 m tank read by the former particle-top probe on the same runs: RMSE {} h (interpolated surface: {}).",
            sig(c.rmse, 3),
            rmse_of(&paper.lab)
        )
    });
    if line.is_none() {
        page.push('\n');
    }
    (page, line)
}

/// Mean and largest of the complete spreads, if any.
fn mean_max(spreads: &[Option<f64>]) -> Option<(f64, f64)> {
    let s: Vec<f64> = spreads.iter().flatten().copied().collect();
    (!s.is_empty()).then(|| {
        (
            s.iter().sum::<f64>() / s.len() as f64,
            s.iter().copied().fold(0.0, f64::max),
        )
    })
}

/// The round-off section of the page for ensemble `e` and its summary
/// lines; adds its headlines under `key`.
fn ensemble_section(e: &Ensemble, key: &str, h: &mut Headlines) -> (String, Vec<String>) {
    if e.ratios.is_empty() {
        return (String::new(), Vec::new());
    }
    let mut head = vec!["H/h", "probe", "AMG-PCG, 1e-8 (default)"];
    head.extend(SOLVER_VARIANTS.iter().map(|v| v.0));
    head.push("spread (max − min)");
    let mut t = Table::new(&head);
    let (spreads, spreads_particle) = (e.spreads(), e.spreads_particle());
    for (k, ratio) in e.ratios.iter().enumerate() {
        for (probe, row, spread) in [
            ("interpolated", &e.members[k], spreads[k]),
            ("particle top", &e.members_particle[k], spreads_particle[k]),
        ] {
            let mut cells = vec![sig(*ratio, 2), probe.to_string()];
            cells.extend(
                row.iter()
                    .map(|v| v.map_or("stopped".into(), |v| sig(v, 3))),
            );
            cells.push(spread.map_or("—".into(), |s| sig(s, 2)));
            t.row(&cells);
        }
    }
    let mut page = format!(
        "## Round-off error bar ({}, l0 = {} m)\n\nThe same runs with the PPE solved differently, each to a relative residual of 1e-8 or tighter, \
         so that only round-off-level detail changes. Inviscid MPS particle motion amplifies such detail, so the spread is \
         the part of R/h that one run does not determine. Each run is read by both probes.\n\n{}\n",
        e.title(),
        sig(e.spacing, 3),
        t.render()
    );
    let mut lines = Vec::new();
    if let (Some((mean, max)), Some((mean_p, max_p))) =
        (mean_max(&spreads), mean_max(&spreads_particle))
    {
        h.num(&format!("{key}.max_spread_h"), max, 2);
        h.num(&format!("{key}.mean_spread_h"), mean, 2);
        h.num(&format!("{key}.particle_top.max_spread_h"), max_p, 2);
        h.num(&format!("{key}.particle_top.mean_spread_h"), mean_p, 2);
        let resolved = if max <= 0.01 {
            "at most 0.01 h everywhere: one run's R/h is determined to the digitisation uncertainty of the laboratory points, the measurement is no longer the noise"
        } else {
            "above 0.01 h somewhere: one run's R/h is not yet determined to the digitisation uncertainty of the laboratory points (±0.01 h)"
        };
        page.push_str(&format!(
            "Spread of R/h over {} H/h: interpolated surface mean {} h, largest {} h; highest particle mean {} h, largest {} h. \
             The runs are the same, so the difference of the mean spreads, {} h, is the share of the single-particle reading, \
             and what remains with the interpolated surface, {} h, is the flow's own variation. The interpolated spread is {resolved}.",
            e.ratios.len(),
            sig(mean, 2),
            sig(max, 2),
            sig(mean_p, 2),
            sig(max_p, 2),
            sig(mean_p - mean, 2),
            sig(mean, 2),
        ));
        lines.push(format!(
            "Round-off error bar of one run-up run ({} PPE solver variants, {}, {} H/h): mean spread {} h, largest {} h with the interpolated surface; {} h and {} h with the highest particle (the probe's share of the mean: {} h).",
            SOLVER_VARIANTS.len() + 1,
            e.title(),
            e.ratios.len(),
            sig(mean, 2),
            sig(max, 2),
            sig(mean_p, 2),
            sig(max_p, 2),
            sig(mean_p - mean, 2),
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
            "Run-up RMSE with the other solvers ({}): {}.",
            e.title(),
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
    fn round_off_spread_is_found_by_ratio() {
        let sweep = |tank| Sweep {
            tank,
            scheme: Scheme::Default,
            spacing: 0.05,
            grid: vec![],
            grid_particle: vec![],
            forces: vec![],
            failures: vec![],
            wall_s: 0.0,
            lab: Err("none".into()),
            lab_particle: Err("none".into()),
        };
        let members = vec![
            vec![Some(0.5), Some(0.5), Some(0.5)],
            vec![Some(1.0), Some(1.5), Some(0.75)],
        ];
        let r = RunupResult {
            depth: 0.5,
            paper: sweep(Tank::Paper),
            long: sweep(Tank::Long),
            long_paper: sweep(Tank::Long),
            ensemble: Ensemble {
                tank: Tank::Paper,
                scheme: Scheme::Paper,
                spacing: 0.05,
                ratios: vec![0.41],
                members: vec![vec![Some(0.5), Some(2.0), Some(0.5)]],
                members_particle: vec![vec![Some(0.5), Some(2.0), Some(0.5)]],
                variant_rmse: vec![],
            },
            long_ensemble: Ensemble {
                tank: Tank::Long,
                scheme: Scheme::Default,
                spacing: 0.05,
                ratios: vec![0.33, 0.41],
                members: members.clone(),
                members_particle: members,
                variant_rmse: vec![],
            },
        };
        // The long tank's ensemble (the default scheme's), not the 3 m tank's.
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
        let cmp = compare(&[(0.29, 0.5), (0.33, 0.7), (0.37, 1.1)], &data, RANGE).unwrap();
        assert_eq!(cmp.len(), 2);
        assert!((cmp[0].2 - 0.55).abs() < 1e-12, "{cmp:?}");
        assert!((cmp[1].2 - 0.9).abs() < 1e-12, "{cmp:?}");
        // A sweep that stops short of a laboratory point refuses to extrapolate.
        assert!(compare(&[(0.29, 0.5), (0.33, 0.7)], &data, RANGE).is_err());
        // Over the span of a shorter grid, only the points inside it count.
        let short = compare(
            &[(0.29, 0.5), (0.33, 0.7)],
            &data,
            compared_range(&[0.29, 0.33]),
        );
        assert_eq!(short.unwrap().len(), 1);
    }

    #[test]
    fn the_compared_range_is_the_grids_span_within_the_papers() {
        assert_eq!(compared_range(&[0.41, 0.45, 0.61]), (0.41, 0.61));
        assert_eq!(compared_range(&[0.2, 0.5, 0.7]), RANGE);
    }

    #[test]
    fn the_long_tank_holds_the_whole_wave_to_one_percent() {
        let (h, g) = (0.5, 9.81);
        for ratio in [0.29, 0.41, 0.61] {
            for l0 in [0.025, 0.05] {
                let t = LongTank::at(h, ratio * h, l0, g);
                // Closed form: η/H = sech²(k x) with k = sqrt(3 H / (4 h³)).
                let k = (3.0 * ratio * h / (4.0 * h * h * h)).sqrt();
                let tail = |x: f64| 1.0 / (k * x).cosh().powi(2);
                assert!(tail(t.crest_x) <= 0.01 && tail(t.width - t.crest_x) <= 0.01);
                // d rounded up by less than a spacing, the width a whole number of spacings.
                assert!(t.crest_x - 10f64.acosh() / k < l0 + 1e-12);
                assert!(((t.width / l0) - (t.width / l0).round()).abs() < 1e-9);
                let c = (g * h * (1.0 + ratio)).sqrt();
                assert!((t.end_time - t.crest_x / c - 1.0).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn the_long_tank_follows_the_width_of_the_wave_the_run_starts() {
        // The paper's start is the first-order wave: its runs keep the
        // tanks (and so the scene hashes) of the closed form.
        for p in [Profile::full(), Profile::quick()] {
            for &ratio in &p.long_runup_grid {
                let l0 = p.long_runup_spacing;
                let t = LongTank::at(0.5, ratio * 0.5, l0, 9.81);
                let ov = Tank::Long.overrides(ratio, l0, Scheme::Paper).unwrap();
                assert_eq!(
                    ov[ov.len() - 3..],
                    [
                        format!("fluid.initial.crest_x={}", t.crest_x),
                        format!("domain.width={}", t.width),
                        format!("numerics.end_time={}", t.end_time),
                    ],
                    "{ratio}"
                );
            }
        }
        let first = LongTank::at(0.5, 0.245, 0.025, 9.81);
        // The scene's own start, Serre's wave, is wider by sqrt(1 + H/h),
        // and so is its tank (to a spacing, both rounded up).
        let sets = vec!["fluid.initial.height=0.245".to_string()];
        let scene = Scene::from_toml_str_with(scenes::RUNUP_LONG, &sets, None).unwrap();
        let serre = LongTank::of(&scene.solitary().unwrap().0, 0.025, 9.81);
        let stretch = serre.crest_x / first.crest_x;
        assert!(
            (stretch - 1.49f64.sqrt()).abs() < 0.025 / first.crest_x,
            "{stretch}"
        );
    }

    #[test]
    fn the_long_tank_scene_validates_without_warnings_at_every_height() {
        // Both schemes: the default one starts Serre's wider wave, and its
        // tank is sized for it.
        for (ratio, scheme) in [0.29, 0.45, 0.61]
            .into_iter()
            .flat_map(|r| [(r, Scheme::Default), (r, Scheme::Paper)])
        {
            let ov = Tank::Long.overrides(ratio, 0.025, scheme).unwrap();
            let scene = Scene::from_toml_str_with(scenes::RUNUP_LONG, &ov, None).unwrap();
            assert_eq!(
                scene.validate().unwrap(),
                vec![],
                "H/h = {ratio}, {scheme:?}"
            );
        }
    }

    #[test]
    fn overrides_scale_the_height_by_the_scene_depth() {
        let depth = depth().unwrap();
        let ov = overrides(0.4, 0.05).unwrap();
        assert_eq!(ov[0], format!("fluid.initial.height={}", 0.4 * depth));
        assert_eq!(ov[1], "numerics.particle_spacing=0.05");
    }
}
