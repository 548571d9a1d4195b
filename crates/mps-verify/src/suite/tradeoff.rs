//! The speed–accuracy trade: for each setting, wall time and particle-steps
//! against the run-up error (vs the laboratory point at H/h = 0.41) and the
//! crest-position error at t = 1 s (vs theory).

use super::{runup, scenes, solitary, Headlines, PageSummary, Suite};
use crate::metrics::pareto_front;
use crate::plot::{self, Axes, LegendPosition, Series};
use crate::report::{pct, sig, Table};
use mps_cases::Scene;

/// Tolerances of the recommended setting: crest position within 1 % of the
/// distance travelled, run-up within 0.1 h of the laboratory point.
pub const CREST_TOLERANCE: f64 = 0.01;
/// See [`CREST_TOLERANCE`].
pub const RUNUP_TOLERANCE: f64 = 0.1;
/// Laboratory R/h at H/h = 0.41 (data/runup_vertical_wall_experiments.csv).
pub const LAB_RUNUP_041: f64 = 1.02;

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
    /// |R/h − 1.02|, in h.
    pub runup_error: Option<f64>,
    /// |crest position error| / (c t) at t = 1 s.
    pub crest_error: Option<f64>,
}

fn settings(suite: &Suite) -> Vec<Setting> {
    let p = &suite.profile;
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
    add(
        "mixed source",
        "mixed PPE source, γ = 0.2 (Tanaka & Masunaga 2010)",
        &["numerics.ppe.source={kind=\"mixed\",gamma=0.2}"],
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

/// Runs every setting, writes `speed_accuracy.md`.
pub fn run(suite: &mut Suite, h: &mut Headlines) -> anyhow::Result<PageSummary> {
    let scene = Scene::from_toml_str_with(scenes::CHANNEL, &[], None)?;
    let mut measured = Vec::new();
    for (k, s) in settings(suite).into_iter().enumerate() {
        let mut ru = runup::overrides(0.41, s.spacing);
        ru.extend(s.extra.iter().cloned());
        let a = suite.run(&format!("trade_{k:02}_runup"), scenes::RUNUP, &ru)?;
        let mut ch = vec![format!("numerics.particle_spacing={}", s.spacing)];
        ch.extend(s.extra.iter().cloned());
        let c = suite.run(&format!("trade_{k:02}_channel"), scenes::CHANNEL, &ch)?;
        let runup_error = runup::max_runup(&a).ok().map(|r| (r - LAB_RUNUP_041).abs());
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
    let front = |f: &dyn Fn(&Measured) -> Option<f64>| -> Vec<usize> {
        let pts: Vec<(f64, f64)> = measured
            .iter()
            .map(|m| (m.wall_s, f(m).unwrap_or(f64::NAN)))
            .collect();
        pareto_front(&pts)
    };
    let front_crest = front(&|m| m.crest_error);
    let front_runup = front(&|m| m.runup_error);
    let mut t = Table::new(&[
        "setting",
        "wall time (s)",
        "particle-steps",
        "µs / particle-step",
        "run-up error (h)",
        "crest error / (c t)",
        "Pareto",
    ]);
    for (k, m) in measured.iter().enumerate() {
        let mut marks = Vec::new();
        if front_runup.contains(&k) {
            marks.push("run-up");
        }
        if front_crest.contains(&k) {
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
    let ok = |m: &Measured| {
        m.crest_error.is_some_and(|e| e <= CREST_TOLERANCE)
            && m.runup_error.is_some_and(|e| e <= RUNUP_TOLERANCE)
    };
    let best = measured
        .iter()
        .filter(|m| ok(m))
        .min_by(|a, b| a.particle_steps.total_cmp(&b.particle_steps));
    let recommendation = match best {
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
    };
    h.text(
        "tradeoff.recommended",
        best.map_or("none".to_string(), |m| m.label.clone()),
    );
    let mut page = String::from("# The speed–accuracy trade\n\n");
    page.push_str(&format!(
        "**Compared:** each setting runs the run-up case at H/h = 0.41 (error: |R/h − {LAB_RUNUP_041}|, the laboratory point, in h) \
         and the channel case (error: |crest position − (x0 + c t)| / (c t) at t = 1 s). Cost: wall time of both runs on this \
         machine (noisy, shared, 2 cores) and particle-steps (all particles × steps: machine-independent). The Pareto \
         columns mark the settings no other setting beats in both wall time and that error. Everything not named is at \
         its default (quartic spline, r_e = 3.1 l0, Courant 0.1, PPE tolerance 1e-8, SPEC §3's number-density source).\n\n{}\n{recommendation}\n\n",
        t.render()
    ));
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
            front_line(&front_runup, &|m| m.runup_error, "Pareto front, run-up"),
            series(&|m| m.crest_error, "crest error / (c t)"),
            front_line(&front_crest, &|m| m.crest_error, "Pareto front, crest"),
        ],
        Axes::log_log().with_legend(LegendPosition::UpperRight),
    )?;
    page.push_str("![error against cost](speed_accuracy.png)\n");
    crate::report::write_page(&suite.page("speed_accuracy.md"), &page)?;
    Ok(PageSummary {
        file: "speed_accuracy.md",
        title: "The speed–accuracy trade",
        lines: vec![recommendation],
    })
}
