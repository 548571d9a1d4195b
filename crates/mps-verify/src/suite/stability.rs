//! Stability at the extremes: each run completes with bounded energy and
//! no particle lost, or stops with a clear reason (`docs/method.md` §3.7);
//! never a NaN in a result.
//!
//! [`compute`] runs the matrix and returns a [`StabilityResult`];
//! [`render`] writes `stability.md` from it.

use super::runup::{self, STUDY_RATIO};
use super::{scenes, Headlines, Outcome, PageSummary, Profile, RunSpec, Suite};
use crate::report::{pct, sig, Table};
use mps_cases::probe::GlobalSample;

/// Energy figures of a run's global series (also of a stopped run).
#[derive(Debug, Clone, Copy)]
pub struct Energy {
    /// Fluid particles at the first and the last row.
    pub fluid: (f64, f64),
    /// (KE + PE) at the first and the last row, J/m.
    pub total: (f64, f64),
    /// Largest kinetic energy of any row, J/m.
    pub kinetic_max: f64,
    /// Time of the last row, s.
    pub last_time: f64,
}

impl Energy {
    /// The figures of the rows of `global.csv`; None without rows.
    pub fn of(rows: &[GlobalSample]) -> Option<Self> {
        let (first, last) = (rows.first()?, rows.last()?);
        let total = |r: &GlobalSample| r.kinetic_energy + r.potential_energy;
        Some(Energy {
            fluid: (first.counts.fluid as f64, last.counts.fluid as f64),
            total: (total(first), total(last)),
            kinetic_max: rows.iter().map(|r| r.kinetic_energy).fold(0.0, f64::max),
            last_time: last.time,
        })
    }
}

/// Whether any CSV of the run holds a NaN or an infinity (a bug if so).
pub fn has_non_finite(o: &Outcome) -> bool {
    std::fs::read_dir(&o.dir)
        .into_iter()
        .flatten()
        .flatten()
        .any(|e| {
            let p = e.path();
            p.extension().is_some_and(|x| x == "csv")
                && std::fs::read_to_string(&p).is_ok_and(|t| {
                    t.lines().filter(|l| !l.starts_with('#')).any(|l| {
                        l.split(',').any(|v| {
                            matches!(
                                v.trim().to_ascii_lowercase().as_str(),
                                "nan" | "inf" | "-inf"
                            )
                        })
                    })
                })
        })
}

/// One case of the matrix: what it is and how it is run.
pub struct Case {
    /// What the case is (a table row).
    pub name: String,
    /// Run label.
    pub label: String,
    /// Scene TOML text.
    pub base: &'static str,
    /// Scene overrides.
    pub overrides: Vec<String>,
}

/// The case of [`cases`] that is the convergence study's finest channel run.
pub const FINEST_CHANNEL: usize = 3;

/// The cases of the matrix for the suite's profile.
pub fn cases(p: &Profile) -> anyhow::Result<Vec<Case>> {
    let rs = p.runup_spacing;
    let fine = p.convergence_spacings[2];
    let mut cases: Vec<(String, &'static str, Vec<String>)> = vec![
        (
            "run-up H/h = 0.7 (above the paper's range)".into(),
            scenes::RUNUP_LONG,
            runup::Tank::Long.overrides(0.7, rs, runup::Scheme::Default)?,
        ),
        (
            "run-up H/h = 0.6 at the coarsest spacing allowed (4 particles per H)".into(),
            scenes::RUNUP_LONG,
            runup::Tank::Long.overrides(0.6, 0.075, runup::Scheme::Default)?,
        ),
        (
            "still water at h/l0 = 5 (very coarse)".into(),
            scenes::STILL,
            vec!["numerics.particle_spacing=0.1".into()],
        ),
        (
            format!("channel at the finest spacing, {} m", sig(fine, 3)),
            scenes::CHANNEL,
            vec![format!("numerics.particle_spacing={fine}")],
        ),
    ];
    for cr in [0.05, 0.3, 0.5, 0.6] {
        let mut ov = runup::Tank::Long.overrides(STUDY_RATIO, rs, runup::Scheme::Default)?;
        ov.push(format!(
            "numerics.time_step={{kind=\"adaptive\",courant={cr}}}"
        ));
        cases.push((
            format!("run-up H/h = {STUDY_RATIO}, Courant number {cr}"),
            scenes::RUNUP_LONG,
            ov,
        ));
    }
    let mut ov = runup::Tank::Long.overrides(STUDY_RATIO, rs, runup::Scheme::Default)?;
    ov.push("numerics.time_step={kind=\"fixed\",dt=0.01,max_courant=0.5}".into());
    cases.push((
        format!("run-up H/h = {STUDY_RATIO}, fixed Δt = 0.01 s"),
        scenes::RUNUP_LONG,
        ov,
    ));
    cases.push((
        format!("long still water, {} s at h/l0 = 10", p.long_still_end),
        scenes::STILL,
        vec![
            "numerics.particle_spacing=0.05".into(),
            format!("numerics.end_time={}", p.long_still_end),
        ],
    ));
    Ok(cases
        .into_iter()
        .enumerate()
        .map(|(k, (name, base, overrides))| Case {
            // The finest channel run is the convergence study's: reuse it.
            label: if k == FINEST_CHANNEL {
                format!("conv_channel_{:05}", (fine * 1e4).round() as i64)
            } else {
                format!("stab_{k:02}")
            },
            name,
            base,
            overrides,
        })
        .collect())
}

impl Case {
    /// Its run.
    pub fn spec(&self) -> RunSpec {
        RunSpec::new(self.label.clone(), self.base, self.overrides.clone())
    }
}

/// The matrix's own runs: every case but [`FINEST_CHANNEL`], which is the
/// convergence study's.
pub fn plan(p: &Profile) -> anyhow::Result<Vec<RunSpec>> {
    Ok(cases(p)?
        .iter()
        .enumerate()
        .filter(|(k, _)| *k != FINEST_CHANNEL)
        .map(|(_, c)| c.spec())
        .collect())
}

/// What one case gave.
#[derive(Debug, Clone)]
pub struct CaseResult {
    /// What the case is.
    pub name: String,
    /// Why the run stopped, if it did (paths relative to the workspace).
    pub stopped: Option<String>,
    /// Its energy figures, if the run recorded its global series.
    pub energy: Option<Energy>,
    /// Whether a result file holds a non-finite value.
    pub non_finite: bool,
    /// Wall-face contacts of a completed run.
    pub wall_contacts: Option<usize>,
}

/// The figures of the stability page.
#[derive(Debug, Clone)]
pub struct StabilityResult {
    /// Every case, in the order of [`cases`].
    pub cases: Vec<CaseResult>,
}

impl StabilityResult {
    /// (completed, stopped, with a non-finite value in a result file).
    pub fn counts(&self) -> (usize, usize, usize) {
        let stopped = self.cases.iter().filter(|c| c.stopped.is_some()).count();
        let nan = self.cases.iter().filter(|c| c.non_finite).count();
        (self.cases.len() - stopped, stopped, nan)
    }
}

/// Runs the matrix; `finest_channel` is the convergence study's channel run
/// at its finest spacing, the matrix's case [`FINEST_CHANNEL`].
pub fn compute(suite: &mut Suite, finest_channel: &Outcome) -> anyhow::Result<StabilityResult> {
    let mut out = Vec::new();
    for (k, c) in cases(&suite.profile)?.into_iter().enumerate() {
        let o = if k == FINEST_CHANNEL {
            anyhow::ensure!(
                finest_channel.label == c.label,
                "the stability matrix expects the convergence run `{}`, got `{}`",
                c.label,
                finest_channel.label
            );
            finest_channel.clone()
        } else {
            suite.run_spec(&c.spec())?
        };
        out.push(CaseResult {
            name: c.name,
            stopped: o.error.as_deref().map(super::without_workspace_root),
            energy: o.output.as_ref().and_then(|r| Energy::of(&r.global)),
            non_finite: has_non_finite(&o),
            wall_contacts: o.summary().map(|s| s.global.wall_contacts_total),
        });
    }
    Ok(StabilityResult { cases: out })
}

/// Writes `stability.md`; adds the headlines.
pub fn render(
    r: &StabilityResult,
    suite: &Suite,
    h: &mut Headlines,
) -> anyhow::Result<PageSummary> {
    let mut t = Table::new(&[
        "case",
        "outcome",
        "fluid particles start → end",
        "energy drift (KE + PE)",
        "max KE (J/m)",
        "reached t (s)",
        "wall-face contacts",
    ]);
    for (k, c) in r.cases.iter().enumerate() {
        let outcome = match &c.stopped {
            None => "completed".to_string(),
            Some(e) => format!("stopped: {e}"),
        };
        let (particles, drift, kmax, reached) = match &c.energy {
            Some(e) => (
                format!("{} → {}", e.fluid.0, e.fluid.1),
                pct((e.total.1 - e.total.0) / e.total.0, 3),
                sig(e.kinetic_max, 3),
                sig(e.last_time, 3),
            ),
            None => ("—".into(), "—".into(), "—".into(), "—".into()),
        };
        h.text(
            &format!("stability.{k:02}"),
            outcome.split(':').next().unwrap_or("").to_string(),
        );
        t.row(&[
            c.name.clone(),
            outcome.replace('|', "/"),
            particles,
            drift,
            kmax,
            reached,
            c.wall_contacts.map_or("—".into(), |n| n.to_string()),
        ]);
    }
    let (completed, stopped, nan) = r.counts();
    let mut page = String::from("# Stability at the extremes\n\n");
    page.push_str(
        "**Compared:** every run either completes — with its energy drift (change of kinetic + potential energy over \
         the run, relative to the start; gravity waves convert one into the other, dissipation lowers the sum) and its \
         particle count — or stops with the solver's or the scene validator's reason (docs/method.md §3.7). No result file may hold a non-finite value. \
         Courant numbers above 0.5 are refused by the scene validator; between 0.1 and 0.5 they run with a warning (docs/method.md §3.6). \
         Wall-face contacts: how many times, summed over the steps of a completed run, the tank faces stopped a fluid \
         particle that the wall particles alone would have let through or past (`numerics.wall_faces`, docs/method.md §3.5).\n\n",
    );
    page.push_str(&t.render());
    page.push_str(&format!(
        "\n{completed} completed, {stopped} stopped with a reason; result files holding a non-finite value: {nan}.\n"
    ));
    h.num("stability.completed", completed as f64, 3);
    h.num("stability.stopped", stopped as f64, 3);
    h.num("stability.files_with_nan", nan as f64, 3);
    crate::report::write_page(&suite.page("stability.md"), &page)?;
    Ok(PageSummary {
        file: "stability.md",
        title: "Stability at the extremes",
        lines: vec![format!("{completed} runs completed, {stopped} stopped with a reason, {nan} result files holding a non-finite value.")],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_split_completed_from_stopped_and_count_non_finite_files() {
        let case = |stopped: Option<&str>, non_finite| CaseResult {
            name: String::new(),
            stopped: stopped.map(str::to_string),
            energy: None,
            non_finite,
            wall_contacts: None,
        };
        let r = StabilityResult {
            cases: vec![
                case(None, false),
                case(Some("Courant"), false),
                case(None, true),
            ],
        };
        assert_eq!(r.counts(), (2, 1, 1));
    }

    #[test]
    fn energy_figures_take_the_first_and_last_rows_and_the_largest_kinetic_energy() {
        let row =
            |time: f64, fluid: usize, kinetic_energy: f64, potential_energy: f64| GlobalSample {
                time,
                counts: mps_cases::probe::Counts {
                    fluid,
                    ..Default::default()
                },
                surface: 0,
                kinetic_energy,
                potential_energy,
                max_speed: 0.0,
                dt: 0.0,
                courant: 0.0,
                ppe_iterations: 0,
            };
        assert!(Energy::of(&[]).is_none());
        let e = Energy::of(&[
            row(0.0, 10, 1.0, 5.0),
            row(0.5, 9, 4.0, 2.0),
            row(1.0, 8, 2.0, 3.0),
        ])
        .expect("rows");
        assert_eq!(e.fluid, (10.0, 8.0));
        assert_eq!(e.total, (6.0, 5.0));
        assert_eq!(e.kinetic_max, 4.0);
        assert_eq!(e.last_time, 1.0);
    }
}
