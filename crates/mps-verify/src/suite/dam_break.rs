//! Dam break on a dry bed (`docs/method.md` §7.4): the surge front against
//! Martin & Moyce (1952), Z = x/L against T = t sqrt(2 g / L), with its
//! RMSE and mean bias (§9), and the height of the residual column at the
//! left wall.
//!
//! [`compute`] runs the scene and returns a [`DamBreakResult`] (what was
//! measured before the run stopped, if it did); [`render`] writes
//! `dam_break.md` and `dam_break.png` from it.

use super::runup::{lab_errors, LabComparison};
use super::{scenes, Headlines, PageSummary, Profile, RunSpec, Suite};
use crate::metrics::interpolate_linear;
use crate::plot::{self, Axes, LegendPosition, Series};
use crate::reference::{SurgeFrontData, SURGE_FRONT_CSV};
use crate::report::{sig, Table};
use anyhow::Context as _;
use mps_cases::run::ProbeRecord;
use mps_cases::scene::InitialCondition;
use mps_cases::Scene;

/// Name of the scene's surge-front probe.
pub const FRONT_PROBE: &str = "front";
/// Name of the scene's run-up probe on the left wall (the residual column).
pub const COLUMN_PROBE: &str = "column_left";
/// T = t sqrt(2 g / L) at which the page tabulates the column height.
pub const COLUMN_TIMES: [f64; 7] = [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0];
/// The front counts as arrived at the right wall within this many spacings
/// of the wall's column (the wall-adjacent fluid column sits at l0).
pub const ARRIVAL_BAND: f64 = 1.5;

/// The dam-break geometry in the normalisation of Martin & Moyce.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Column {
    /// Initial column width L, m.
    pub width: f64,
    /// Initial column height, m (n² L).
    pub height: f64,
    /// Gravity g, m/s².
    pub gravity: f64,
    /// x of the right wall's column, m.
    pub tank: f64,
    /// Particle spacing l0, m.
    pub spacing: f64,
}

impl Column {
    /// The column of a dam-break scene.
    pub fn of(scene: &Scene) -> anyhow::Result<Self> {
        let InitialCondition::DamBreak {
            column_width,
            column_height,
        } = scene.fluid.initial
        else {
            anyhow::bail!("scene `{}` is not a dam break", scene.name);
        };
        Ok(Self {
            width: column_width,
            height: column_height,
            gravity: scene.fluid.gravity,
            tank: scene.right_wall_x(),
            spacing: scene.spacing(),
        })
    }

    /// T = t sqrt(2 g / L) of the time `t` (s): the data's n t sqrt(g / L)
    /// with n² = 2 (the scene's column, height / L = 2; [`compute`] compares
    /// no other).
    pub fn big_t(&self, t: f64) -> f64 {
        t * (2.0 * self.gravity / self.width).sqrt()
    }

    /// Z of the right wall, tank / L.
    pub fn wall_z(&self) -> f64 {
        self.tank / self.width
    }
}

/// The model front against the data.
#[derive(Debug, Clone, PartialEq)]
pub struct FrontComparison {
    /// RMSE and mean bias of Z over the compared points: (T, Z data, Z model).
    pub errors: LabComparison,
    /// The data points not compared, (T, Z, why).
    pub skipped: Vec<(f64, f64, &'static str)>,
}

/// The figures of the dam-break page.
#[derive(Debug, Clone)]
pub struct DamBreakResult {
    /// The geometry.
    pub column: Column,
    /// (T, Z) of the surge-front probe at every sampled row.
    pub front: Vec<(f64, f64)>,
    /// (T, column height / initial height) of the left-wall probe.
    pub column_height: Vec<(f64, f64)>,
    /// T at which the front first reached the right wall, if it did.
    pub arrival: Option<f64>,
    /// The comparison with the data, or why there is none.
    pub comparison: Result<FrontComparison, String>,
    /// Why the run stopped before its end time, if it did.
    pub stopped: Option<String>,
    /// Simulated time reached, s, and steps.
    pub reached: (f64, usize),
    /// Wall time of the run, s.
    pub wall_s: f64,
    /// The run folders, relative to the workspace root when inside it.
    pub runs_dir: String,
}

/// The page's run: the dam break at the profile's spacing.
pub fn plan(p: &Profile) -> Vec<RunSpec> {
    let ov = vec![
        format!("numerics.particle_spacing={}", p.dam_break_spacing),
        // The page reads the probes' series, not the particles.
        "output.snapshot_interval=0".to_string(),
    ];
    vec![RunSpec::new("dam_break", scenes::DAM_BREAK, ov)]
}

/// Runs the dam break at the profile's spacing.
pub fn compute(suite: &mut Suite) -> anyhow::Result<DamBreakResult> {
    let spec = &plan(&suite.profile)[0];
    let column = Column::of(&Scene::from_toml_str_with(
        spec.base,
        &spec.overrides,
        None,
    )?)?;
    let o = suite.run_spec(spec)?;
    let stopped = o.error.as_deref().map(super::without_workspace_root);
    let Some(output) = &o.output else {
        let why = stopped.clone().unwrap_or_default();
        return Ok(DamBreakResult {
            column,
            front: vec![],
            column_height: vec![],
            arrival: None,
            comparison: Err(format!("the run did not start: {why}")),
            stopped,
            reached: (0.0, 0),
            wall_s: o.wall_s,
            runs_dir: super::workspace_relative(&suite.work),
        });
    };
    let Some(ProbeRecord::SurgeFront { samples, .. }) = output.probe(FRONT_PROBE) else {
        anyhow::bail!("run `{}` has no surge-front probe `{FRONT_PROBE}`", o.label);
    };
    let front: Vec<(f64, f64)> = samples
        .iter()
        .map(|f| (column.big_t(f.time), f.x / column.width))
        .collect();
    let Some(ProbeRecord::Runup { samples, .. }) = output.probe(COLUMN_PROBE) else {
        anyhow::bail!("run `{}` has no run-up probe `{COLUMN_PROBE}`", o.label);
    };
    // The run-up is measured above the still level; the column's height is above the bed row.
    let level = output.summary.still_level_m;
    let column_height = samples
        .iter()
        .map(|r| (column.big_t(r.time), (r.runup + level) / column.height))
        .collect();
    let arrival = arrival(&front, &column);
    let data = SurgeFrontData::embedded();
    let n2 = column.height / column.width;
    let comparison = if (n2 - 2.0).abs() > 1e-9 {
        Err(format!(
            "the data are for a column of height 2 L, this one is {} L",
            sig(n2, 3)
        ))
    } else {
        compare_front(&front, arrival, &column, &data).map_err(|e| e.to_string())
    };
    Ok(DamBreakResult {
        column,
        front,
        column_height,
        arrival,
        comparison,
        stopped,
        reached: (output.summary.simulated_time_s, output.summary.steps),
        wall_s: o.wall_s,
        runs_dir: super::workspace_relative(&suite.work),
    })
}

/// T of the first row of `front` (T, Z) within [`ARRIVAL_BAND`] spacings of
/// the right wall's column.
pub fn arrival(front: &[(f64, f64)], column: &Column) -> Option<f64> {
    let at = (column.tank - ARRIVAL_BAND * column.spacing) / column.width;
    front.iter().find(|(_, z)| *z >= at).map(|(t, _)| *t)
}

/// The model front (T, Z) interpolated in time to each data T it covers
/// before it reaches the wall (`arrival`); data beyond the wall, beyond the
/// run or after the arrival are skipped, with the reason.
///
/// # Errors
/// No data point is covered, or the model's times do not increase.
pub fn compare_front(
    front: &[(f64, f64)],
    arrival: Option<f64>,
    column: &Column,
    data: &SurgeFrontData,
) -> anyhow::Result<FrontComparison> {
    let (ts, zs): (Vec<f64>, Vec<f64>) = front.iter().copied().unzip();
    let end = ts.last().copied().unwrap_or(f64::NEG_INFINITY);
    let mut points = Vec::new();
    let mut skipped = Vec::new();
    for p in &data.points {
        let why = if p.z >= column.wall_z() {
            Some("beyond the tank's right wall")
        } else if arrival.is_some_and(|a| p.t > a) {
            Some("after the model front reached the right wall")
        } else if p.t > end {
            Some("after the run stopped")
        } else {
            None
        };
        match why {
            Some(why) => skipped.push((p.t, p.z, why)),
            // The rows are one sample interval apart: no gap limit.
            None => points.push((p.t, p.z, interpolate_linear(&ts, &zs, p.t, f64::INFINITY)?)),
        }
    }
    anyhow::ensure!(
        !points.is_empty(),
        "no data point within the run before the front reached the wall"
    );
    Ok(FrontComparison {
        errors: lab_errors(points)?,
        skipped,
    })
}

/// Writes `dam_break.md` and `dam_break.png`; adds the headlines.
pub fn render(r: &DamBreakResult, suite: &Suite, h: &mut Headlines) -> anyhow::Result<PageSummary> {
    let data = SurgeFrontData::embedded();
    let c = &r.column;
    let mut page = String::from("# Dam break on a dry bed (docs/method.md §7.4)\n\n");
    page.push_str(&format!(
        "**Compared:** the surge front of the collapsing column, Z = x/L against T = t sqrt(2 g / L), with the \
         measurements of Martin & Moyce (1952) for a column of height 2 L; the model is interpolated in time to each \
         measured T (docs/method.md §9) and its error given as the RMSE of Z and the mean bias (model − data). \
         L = {} m, column height {} m, tank {} m (Z = {} at the right wall), spacing l0 = {} m ({} × {} particles in \
         the column), inviscid, the solver's default scheme (docs/method.md §7.7: the exact projection with the mixed \
         source γ = 0.2 and shifting; with the paper's number-density source a particle breaks through the bed, \
         docs/method.md §7.4).\n\n\
         **What the front is:** the `surge_front` probe (docs/method.md §8) gives the largest x of the main fluid body \
         (fluid particles linked closer than 1.5 l0, the largest group): particles thrown ahead of the surge and \
         detached from it do not count, and it is a particle centre, half a spacing ({} L) behind the edge of the \
         water that particle stands for. At T = 0 it reads Z = 1.\n\n",
        c.width,
        c.height,
        c.tank,
        sig(c.wall_z(), 3),
        c.spacing,
        (c.width / c.spacing).round(),
        (c.height / c.spacing).round(),
        sig(0.5 * c.spacing / c.width, 2),
    ));
    let mut lines = Vec::new();
    if let Some(why) = &r.stopped {
        page.push_str(&format!(
            "**The run stopped** at t = {} s (step {}): {why}. Everything below was measured before it.\n\n",
            sig(r.reached.0, 3),
            r.reached.1
        ));
        h.text("dam_break.status", "stopped");
        lines.push(format!(
            "The run stopped at t = {} s: {why}",
            sig(r.reached.0, 3)
        ));
    } else {
        h.text("dam_break.status", "completed");
    }
    page.push_str("## Surge front\n\n");
    match &r.comparison {
        Ok(cmp) => {
            let e = &cmp.errors;
            page.push_str(&front_table(cmp));
            page.push_str(&format!(
                "\nOver the {} compared points: RMSE of Z {} L, mean bias {:+.3} L ({}). ",
                e.points.len(),
                sig(e.rmse, 3),
                e.bias,
                if e.bias > 0.0 {
                    "the model front runs ahead of the measured one; the inviscid model has no bed friction and \
                     its column is released at once, where the laboratory barrier is lifted"
                } else {
                    "the model front lags the measured one"
                }
            ));
            h.num("dam_break.front_rmse_z", e.rmse, 3);
            h.num("dam_break.front_bias_z", e.bias, 3);
            h.num("dam_break.front_points", e.points.len() as f64, 2);
            lines.push(format!(
                "Surge front against Martin & Moyce (1952): RMSE of Z = x/L {} over {} points, mean bias {:+.3} (model − data).",
                sig(e.rmse, 3),
                e.points.len(),
                e.bias
            ));
        }
        Err(e) => {
            page.push_str(&format!("No comparison: {e}. "));
            lines.push(format!("No surge-front comparison: {e}"));
        }
    }
    match r.arrival {
        Some(t) => page.push_str(&format!(
            "The model front reaches the right wall (within {ARRIVAL_BAND} l0 of its column) at T = {}.\n\n",
            sig(t, 3)
        )),
        None => page.push_str("The model front does not reach the right wall.\n\n"),
    }
    if r.front.is_empty() {
        page.push_str("No plot: the run recorded no front.\n\n");
    } else {
        plot_front(r, &data, &suite.page("dam_break.png"))?;
        page.push_str("![surge front](dam_break.png)\n\n");
    }
    page.push_str("## Residual column at the left wall\n\n");
    page.push_str(&column_section(r));
    page.push_str(&format!(
        "Data: `{SURGE_FRONT_CSV}`, quoted from its header:\n\n{}\n\nRun: `{}/dam_break` (CSV, summary.json); {} steps, {} s of wall time.\n",
        data.source
            .iter()
            .map(|l| format!("> {l}"))
            .collect::<Vec<_>>()
            .join("\n>\n"),
        r.runs_dir,
        r.reached.1,
        sig(r.wall_s, 3)
    ));
    crate::report::write_page(&suite.page("dam_break.md"), &page)?;
    Ok(PageSummary {
        file: "dam_break.md",
        title: "Dam break on a dry bed (docs/method.md §7.4)",
        lines,
    })
}

/// The compared and the skipped data points (Markdown).
fn front_table(cmp: &FrontComparison) -> String {
    let mut t = Table::new(&["T", "Z data", "Z model", "model − data"]);
    for (bt, zd, zm) in &cmp.errors.points {
        t.row(&[
            sig(*bt, 3),
            sig(*zd, 3),
            sig(*zm, 3),
            format!("{:+.3}", zm - zd),
        ]);
    }
    for (bt, zd, why) in &cmp.skipped {
        t.row(&[
            sig(*bt, 3),
            sig(*zd, 3),
            "—".into(),
            format!("not compared: {why}"),
        ]);
    }
    t.render()
}

/// The column-height table at [`COLUMN_TIMES`] (Markdown).
fn column_section(r: &DamBreakResult) -> String {
    let mut s = format!(
        "The `column_left` run-up probe: the highest wet point of the interpolated free surface on the left \
         wall's inner face (docs/method.md §8.1), its height above the bed's face as a \
         fraction of the initial column height {} m (2 L), interpolated in time to each T. No reference data: \
         Martin & Moyce's residual heights are not in the data file, so this is the model's figure alone.\n\n",
        r.column.height
    );
    let (ts, hs): (Vec<f64>, Vec<f64>) = r.column_height.iter().copied().unzip();
    let mut t = Table::new(&["T", "t (s)", "H / (2 L)"]);
    for bt in COLUMN_TIMES {
        let t_s = bt / r.column.big_t(1.0);
        let cell = interpolate_linear(&ts, &hs, bt, f64::INFINITY)
            .map_or_else(|_| "— (not reached)".into(), |v| sig(v, 3));
        t.row(&[sig(bt, 2), sig(t_s, 3), cell]);
    }
    s.push_str(&t.render());
    s.push('\n');
    s
}

/// The model front beside the data, and the right wall.
fn plot_front(
    r: &DamBreakResult,
    data: &SurgeFrontData,
    path: &std::path::Path,
) -> anyhow::Result<()> {
    let t_max = data.points.last().map_or(4.0, |p| p.t) + 0.7;
    let model: Vec<(f64, f64)> = r
        .front
        .iter()
        .copied()
        .filter(|(t, _)| *t <= t_max)
        .collect();
    let points = data.points.iter().map(|p| (p.t, p.z)).collect();
    let wall = r.column.wall_z();
    plot::line_chart(
        path,
        &format!("Dam break: surge front, l0 = {} m", r.column.spacing),
        "T = t sqrt(2 g / L)",
        "Z = x / L",
        &[
            Series::line("MPS (main body's leading particle)", model),
            Series::points("Martin & Moyce (1952), n² = 2", points),
            Series::line("right wall", vec![(0.0, wall), (t_max, wall)]),
        ],
        Axes::linear()
            .with_x_range(0.0, t_max)
            .with_legend(LegendPosition::UpperLeft),
    )
    .context("dam_break.png")?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn column() -> Column {
        Column {
            width: 0.1,
            height: 0.2,
            gravity: 9.8,
            tank: 0.4,
            spacing: 0.01,
        }
    }

    fn data(points: &[(f64, f64)]) -> SurgeFrontData {
        let text: String = std::iter::once("T,Z\n".to_string())
            .chain(points.iter().map(|(t, z)| format!("{t},{z}\n")))
            .collect();
        SurgeFrontData::parse(&text, "t.csv").unwrap()
    }

    #[test]
    fn the_time_scale_is_that_of_martin_and_moyce() {
        // sqrt(2 g / L) = sqrt(196) = 14 /s.
        assert!((column().big_t(0.5) - 7.0).abs() < 1e-12);
        assert!((column().wall_z() - 4.0).abs() < 1e-12);
    }

    #[test]
    fn a_front_ahead_by_a_constant_has_that_rmse_and_bias() {
        // Model Z = 1 + 0.5 T + 0.1 (linear, so interpolation is exact).
        let front: Vec<(f64, f64)> = (0..=40)
            .map(|k| {
                let t = 0.1 * k as f64;
                (t, 1.1 + 0.5 * t)
            })
            .collect();
        let d = data(&[(0.45, 1.225), (1.33, 1.665), (2.5, 2.25), (3.5, 2.75)]);
        let cmp = compare_front(&front, None, &column(), &d).unwrap();
        assert_eq!(cmp.errors.points.len(), 4);
        assert!((cmp.errors.rmse - 0.1).abs() < 1e-12, "{cmp:?}");
        assert!((cmp.errors.bias - 0.1).abs() < 1e-12, "{cmp:?}");
        assert!(cmp.skipped.is_empty());
    }

    #[test]
    fn data_beyond_the_wall_the_arrival_or_the_run_are_skipped() {
        let c = column();
        // The front passes Z = 3.85 = (0.4 − 1.5 × 0.01) / 0.1 at T = 2.
        let front = vec![(0.0, 1.0), (1.0, 2.0), (2.0, 3.86), (3.0, 3.9)];
        assert_eq!(arrival(&front, &c), Some(2.0));
        let d = data(&[(0.5, 1.4), (2.5, 3.8), (2.9, 4.2)]);
        let cmp = compare_front(&front, arrival(&front, &c), &c, &d).unwrap();
        assert_eq!(cmp.errors.points, vec![(0.5, 1.4, 1.5)]);
        let why: Vec<&str> = cmp.skipped.iter().map(|s| s.2).collect();
        assert_eq!(
            why,
            [
                "after the model front reached the right wall",
                "beyond the tank's right wall"
            ]
        );
        // A run that stopped at T = 1 covers only the first point; one that
        // stopped before every point compares none.
        let short = &front[..2];
        let cmp = compare_front(short, arrival(short, &c), &c, &d).unwrap();
        assert_eq!(cmp.skipped[0], (2.5, 3.8, "after the run stopped"));
        assert!(compare_front(&front[..1], None, &c, &d).is_err());
    }
}
