//! The speed–accuracy trade: for each setting, wall time and particle-steps
//! against the run-up error (vs the laboratory point at H/h =
//! [`runup::STUDY_RATIO`]) and the crest-position error at t = 1 s (vs
//! theory); the Pareto fronts of `docs/method.md` §9.
//!
//! [`compute`] runs the settings and returns a [`TradeoffResult`];
//! [`render`] writes `speed_accuracy.md` and its plot from it.

use super::runup::{self, STUDY_RATIO};
use super::scheme::{PAPER_SOLVER, PAPER_START};
use super::{scenes, solitary, Headlines, PageSummary, Profile, RunSpec, Suite};
use crate::metrics::pareto_front;
use crate::plot::{self, Axes, LegendPosition, Series};
use crate::reference::RunupData;
use crate::report::{pct, sig, Table};
use mps_cases::Scene;

/// Tolerances of the recommended setting: crest position within 1 % of the
/// distance travelled, run-up within 0.1 h of the laboratory point.
pub const CREST_TOLERANCE: f64 = 0.01;
/// See [`CREST_TOLERANCE`].
pub const RUNUP_TOLERANCE: f64 = 0.1;

struct Setting {
    label: String,
    description: String,
    spacing: f64,
    extra: Vec<String>,
}

/// One measured setting.
#[derive(Debug, Clone)]
pub struct Measured {
    /// Label.
    pub label: String,
    /// Description.
    pub description: String,
    /// Wall time of both runs, s.
    pub wall_s: f64,
    /// Particle-steps of both runs.
    pub particle_steps: f64,
    /// |R/h − laboratory R/h| at H/h = [`STUDY_RATIO`], in h.
    pub runup_error: Option<f64>,
    /// |crest position error| / (c t) at t = 1 s.
    pub crest_error: Option<f64>,
}

fn settings(p: &Profile) -> Vec<Setting> {
    let mut v: Vec<Setting> = p
        .tradeoff_spacings
        .iter()
        .map(|&s| Setting {
            label: format!("l0={}", sig(s, 3)),
            description: format!("spacing {} m, defaults", sig(s, 3)),
            spacing: s,
            extra: vec![],
        })
        .collect();
    let b = p.tradeoff_base;
    let mut add = |label: &str, description: &str, extra: &[&str]| {
        v.push(Setting {
            label: label.into(),
            description: format!("spacing {} m, {description}", sig(b, 3)),
            spacing: b,
            extra: extra.iter().map(|s| s.to_string()).collect(),
        })
    };
    add(
        "classic",
        "classic kernel r_e/r − 1, r_e = 2.1 l0 (n, ∇) and 3.1 l0 (∇²)",
        &[
            "numerics.kernel=\"koshizuka1996\"",
            "numerics.radii={number_density=2.1,laplacian=3.1}",
        ],
    );
    add(
        "Cr=0.2",
        "Courant number 0.2",
        &["numerics.time_step={kind=\"adaptive\",courant=0.2}"],
    );
    add(
        "tol=1e-4",
        "PPE tolerance 1e-4",
        &["numerics.ppe.solver={kind=\"conjugate_gradient\",tolerance=1e-4}"],
    );
    let paper: Vec<&str> = PAPER_SOLVER.iter().chain(&PAPER_START).copied().collect();
    add(
        "paper",
        "the paper's scheme and start (docs/method.md §3.3, §6)",
        &paper,
    );
    if p.name == "full" {
        add(
            "re=2.5",
            "r_e = 2.5 l0",
            &["numerics.radii={number_density=2.5,laplacian=2.5}"],
        );
        add(
            "re=4.0",
            "r_e = 4.0 l0",
            &["numerics.radii={number_density=4.0,laplacian=4.0}"],
        );
        add(
            "Cr=0.05",
            "Courant number 0.05",
            &["numerics.time_step={kind=\"adaptive\",courant=0.05}"],
        );
        add(
            "tol=1e-6",
            "PPE tolerance 1e-6",
            &["numerics.ppe.solver={kind=\"conjugate_gradient\",tolerance=1e-6}"],
        );
    }
    v
}

/// The figures of the speed–accuracy page.
#[derive(Debug, Clone)]
pub struct TradeoffResult {
    /// Laboratory R/h at [`STUDY_RATIO`].
    pub lab_runup: f64,
    /// Every setting, in the order run.
    pub measured: Vec<Measured>,
    /// Indices into `measured` of the Pareto front (wall time, run-up error).
    pub front_runup: Vec<usize>,
    /// Indices into `measured` of the Pareto front (wall time, crest error).
    pub front_crest: Vec<usize>,
    /// Index of the cheapest setting (particle-steps) within both tolerances.
    pub recommended: Option<usize>,
}

/// Whether a setting is within [`CREST_TOLERANCE`] and [`RUNUP_TOLERANCE`].
pub fn within_tolerances(m: &Measured) -> bool {
    m.crest_error.is_some_and(|e| e <= CREST_TOLERANCE)
        && m.runup_error.is_some_and(|e| e <= RUNUP_TOLERANCE)
}

/// Index of the setting with the fewest particle-steps among those within
/// both tolerances.
pub fn cheapest_within_tolerances(measured: &[Measured]) -> Option<usize> {
    measured
        .iter()
        .enumerate()
        .filter(|(_, m)| within_tolerances(m))
        .min_by(|a, b| a.1.particle_steps.total_cmp(&b.1.particle_steps))
        .map(|(k, _)| k)
}

/// Pareto front of (wall time, `error`); a missing error is never on it.
pub fn front(measured: &[Measured], error: impl Fn(&Measured) -> Option<f64>) -> Vec<usize> {
    let pts: Vec<(f64, f64)> = measured
        .iter()
        .map(|m| (m.wall_s, error(m).unwrap_or(f64::NAN)))
        .collect();
    pareto_front(&pts)
}

/// The two runs of setting `k`: the run-up at [`STUDY_RATIO`] and the channel.
fn specs_of(k: usize, s: &Setting) -> anyhow::Result<[RunSpec; 2]> {
    let mut ru = runup::Tank::Long.overrides(STUDY_RATIO, s.spacing, runup::Scheme::Default)?;
    ru.extend(s.extra.iter().cloned());
    let mut ch = vec![format!("numerics.particle_spacing={}", s.spacing)];
    ch.extend(s.extra.iter().cloned());
    Ok([
        RunSpec::new(format!("trade_{k:02}_runup"), scenes::RUNUP_LONG, ru),
        RunSpec::new(format!("trade_{k:02}_channel"), scenes::CHANNEL, ch),
    ])
}

/// The page's runs, setting by setting.
pub fn plan(p: &Profile) -> anyhow::Result<Vec<RunSpec>> {
    let mut specs = Vec::new();
    for (k, s) in settings(p).iter().enumerate() {
        specs.extend(specs_of(k, s)?);
    }
    Ok(specs)
}

/// Runs every setting.
pub fn compute(suite: &mut Suite) -> anyhow::Result<TradeoffResult> {
    let scene = Scene::from_toml_str_with(scenes::CHANNEL, &[], None)?;
    let lab_runup = RunupData::embedded().single_at(STUDY_RATIO)?;
    let mut measured = Vec::new();
    for (k, s) in settings(&suite.profile).into_iter().enumerate() {
        let [runup_spec, channel_spec] = specs_of(k, &s)?;
        let a = suite.run_spec(&runup_spec)?;
        let c = suite.run_spec(&channel_spec)?;
        let runup_error = runup::max_runup(&a).ok().map(|r| (r - lab_runup).abs());
        let crest_error = solitary::crest_errors(&c, &scene).ok().map(|e| e.0.abs());
        measured.push(Measured {
            label: s.label,
            description: s.description,
            wall_s: a.wall_s + c.wall_s,
            particle_steps: a.particle_steps().unwrap_or(f64::NAN)
                + c.particle_steps().unwrap_or(f64::NAN),
            runup_error,
            crest_error,
        });
    }
    Ok(TradeoffResult {
        lab_runup,
        front_crest: front(&measured, |m| m.crest_error),
        front_runup: front(&measured, |m| m.runup_error),
        recommended: cheapest_within_tolerances(&measured),
        measured,
    })
}

/// The recommendation sentence.
fn recommendation(r: &TradeoffResult) -> String {
    match r.recommended.map(|k| &r.measured[k]) {
        Some(m) => format!(
            "The cheapest setting that meets crest position within {} and run-up within {RUNUP_TOLERANCE} h: **{}** ({} particle-steps, {} s here).",
            pct(CREST_TOLERANCE, 0).trim_start_matches('+'),
            m.description,
            sig(m.particle_steps, 3),
            sig(m.wall_s, 3)
        ),
        None => format!(
            "No setting tried meets both crest position within {} and run-up within {RUNUP_TOLERANCE} h.",
            pct(CREST_TOLERANCE, 0).trim_start_matches('+')
        ),
    }
}

/// Writes `speed_accuracy.md` and `speed_accuracy.png`; adds the headlines.
pub fn render(r: &TradeoffResult, suite: &Suite, h: &mut Headlines) -> anyhow::Result<PageSummary> {
    let mut t = Table::new(&[
        "setting",
        "wall time (s)",
        "particle-steps",
        "µs / particle-step",
        "run-up error (h)",
        "crest error / (c t)",
        "Pareto",
    ]);
    for (k, m) in r.measured.iter().enumerate() {
        let mut marks = Vec::new();
        if r.front_runup.contains(&k) {
            marks.push("run-up");
        }
        if r.front_crest.contains(&k) {
            marks.push("crest");
        }
        t.row(&[
            m.description.clone(),
            sig(m.wall_s, 3),
            sig(m.particle_steps, 3),
            sig(m.wall_s * 1e6 / m.particle_steps, 3),
            m.runup_error.map_or("stopped".into(), |e| sig(e, 3)),
            m.crest_error.map_or("stopped".into(), |e| {
                pct(e, 2).trim_start_matches('+').to_string()
            }),
            marks.join(", "),
        ]);
        h.text(
            &format!("tradeoff.{}.errors", m.label),
            format!(
                "runup {} crest {}",
                m.runup_error.map_or("stopped".into(), |e| sig(e, 2)),
                m.crest_error.map_or("stopped".into(), |e| sig(e, 2))
            ),
        );
    }
    let recommendation = recommendation(r);
    h.text(
        "tradeoff.recommended",
        r.recommended
            .map_or("none".to_string(), |k| r.measured[k].label.clone()),
    );
    let mut page = String::from(
        "# The speed–accuracy trade

",
    );
    page.push_str(&format!(
        "**Compared:** each setting runs the run-up case at H/h = {STUDY_RATIO} in the long tank (docs/method.md §7.5; error: |R/h − {}|, the laboratory point, in h) \
         and the channel case (error: |crest position − (x0 + c t)| / (c t) at t = 1 s). Cost: wall time of both runs on this \
         machine (noisy, shared, 2 cores) and particle-steps (all particles × steps: machine-independent). The Pareto \
         columns mark the settings no other setting beats in both wall time and that error (docs/method.md §9). Everything not named is at \
         its default (the consistent scheme of docs/method.md §7.7, quartic spline, r_e = 3.1 l0, Courant 0.1, PPE tolerance 1e-8).\n\n{}\n{recommendation}\n\n",
        r.lab_runup,
        t.render()
    ));
    plot_tradeoff(r, suite)?;
    page.push_str("![error against cost](speed_accuracy.png)\n");
    crate::report::write_page(&suite.page("speed_accuracy.md"), &page)?;
    Ok(PageSummary {
        file: "speed_accuracy.md",
        title: "The speed–accuracy trade",
        lines: vec![recommendation],
    })
}

/// `speed_accuracy.png`: both errors against wall time with their fronts.
fn plot_tradeoff(r: &TradeoffResult, suite: &Suite) -> anyhow::Result<()> {
    let measured = &r.measured;
    let series = |f: &dyn Fn(&Measured) -> Option<f64>, name: &str| -> Series {
        Series::points(
            name,
            measured
                .iter()
                .filter_map(|m| f(m).map(|e| (m.wall_s, e.max(1e-5))))
                .collect(),
        )
    };
    let front_line = |idx: &[usize], f: &dyn Fn(&Measured) -> Option<f64>, name: &str| -> Series {
        Series::line(
            name,
            idx.iter()
                .filter_map(|&k| f(&measured[k]).map(|e| (measured[k].wall_s, e.max(1e-5))))
                .collect(),
        )
    };
    plot::line_chart(
        &suite.page("speed_accuracy.png"),
        "Error against cost",
        "wall time of the two runs (s)",
        "error",
        &[
            series(&|m| m.runup_error, "run-up error (h)"),
            front_line(&r.front_runup, &|m| m.runup_error, "Pareto front, run-up"),
            series(&|m| m.crest_error, "crest error / (c t)"),
            front_line(&r.front_crest, &|m| m.crest_error, "Pareto front, crest"),
        ],
        Axes::log_log().with_legend(LegendPosition::UpperRight),
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn setting(
        label: &str,
        wall_s: f64,
        steps: f64,
        runup: Option<f64>,
        crest: Option<f64>,
    ) -> Measured {
        Measured {
            label: label.into(),
            description: label.into(),
            wall_s,
            particle_steps: steps,
            runup_error: runup,
            crest_error: crest,
        }
    }

    #[test]
    fn the_cheapest_setting_within_both_tolerances_is_recommended() {
        let m = [
            setting("coarse", 1.0, 10.0, Some(0.2), Some(0.005)),
            setting("fine", 4.0, 40.0, Some(0.05), Some(0.005)),
            setting("medium", 2.0, 20.0, Some(0.05), Some(0.008)),
            setting("stopped", 0.5, 5.0, None, Some(0.001)),
        ];
        assert_eq!(cheapest_within_tolerances(&m), Some(2));
        assert_eq!(cheapest_within_tolerances(&m[..1]), None);
    }

    #[test]
    fn a_stopped_setting_is_never_on_a_front() {
        let m = [
            setting("a", 1.0, 10.0, Some(0.2), Some(0.01)),
            setting("b", 2.0, 20.0, Some(0.1), Some(0.02)),
            setting("c", 0.5, 5.0, None, Some(0.03)),
        ];
        assert_eq!(front(&m, |m| m.runup_error), vec![0, 1]);
        assert_eq!(front(&m, |m| m.crest_error), vec![2, 0]);
    }
}
