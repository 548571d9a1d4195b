//! The solitary wave in the 11 m channel (`docs/method.md` §7.2), inviscid
//! and with ν_t = 0.002 m²/s, with the solver's default scheme and with the
//! paper's (§3.3, its start of §6): crest position and height against
//! theory, free-surface profiles, the pressure field at 0.81 s.
//!
//! [`compute`] runs the four variants, taking the pressure snapshot
//! ([`pressure_snapshot`]) of two of them during the run, and returns a
//! [`SolitaryResult`]; [`render`] writes `solitary.md` and its plots from it.

use super::{scenes, solitary_long, Headlines, Outcome, PageSummary, RunSpec, Suite};
use crate::plot::{self, Axes, Series};
use crate::report::{pct, sig, Table};
use crate::theory;
use anyhow::Context as _;
use mps_cases::probe::{ProfileSample, SurfacePoint};
use mps_cases::run::{ProbeRecord, ProbeSummary};
use mps_cases::scene::{InitialCondition, SolitaryProfile};
use mps_cases::solitary::SolitaryWave;
use mps_cases::Scene;
use mps_core::{Kind, Simulation, StepRecord};

/// The times of the profiles and the crest table (docs/method.md §7.2), s.
pub const TIMES: [f64; 4] = [0.24, 0.51, 0.75, 1.0];

/// Geometry of a solitary-wave scene: (h, H, x0, g).
pub fn wave_of(scene: &Scene) -> anyhow::Result<(f64, f64, f64, f64)> {
    match scene.fluid.initial {
        InitialCondition::SolitaryWave {
            height, crest_x, ..
        } => Ok((scene.fluid.depth, height, crest_x, scene.fluid.gravity)),
        _ => anyhow::bail!("scene `{}` is not a solitary wave", scene.name),
    }
}

/// The crest probe of the scenes: the interpolated surface (docs/method.md §8).
pub const CREST: &str = "crest";
/// The former single-particle reading on the same runs.
pub const CREST_PARTICLE: &str = "crest_particle";
/// The sech² fit of the whole wave on the same runs (docs/method.md §8.5).
pub const FIT: &str = "wave_fit";

/// Crest (time, x, height) at the listed times of the crest or wave-fit
/// probe `probe` (for a fit: x0 and A).
pub fn crest_track_of(o: &Outcome, probe: &str) -> anyhow::Result<Vec<(f64, f64, f64)>> {
    o.completed()?
        .summary
        .probes
        .iter()
        .find_map(|p| match p {
            ProbeSummary::Crest { name, at, .. } if name == probe => {
                Some(at.iter().map(|c| (c.time, c.x, c.height)).collect())
            }
            ProbeSummary::WaveFit { name, at, .. } if name == probe => {
                Some(at.iter().map(|w| (w.time, w.x, w.height)).collect())
            }
            _ => None,
        })
        .with_context(|| format!("no crest or wave-fit probe `{probe}`"))
}

/// Crest (time, x, height) at the listed times of the run's crest probe ([`CREST`]).
pub fn crest_track(o: &Outcome) -> anyhow::Result<Vec<(f64, f64, f64)>> {
    crest_track_of(o, CREST)
}

/// Errors at t = 1 s of [`CREST`]: (crest position error relative to the
/// distance travelled c t, crest height error relative to H).
pub fn crest_errors(o: &Outcome, scene: &Scene) -> anyhow::Result<(f64, f64)> {
    crest_errors_of(o, scene, CREST)
}

/// [`crest_errors`] of the crest or wave-fit probe `probe`.
pub fn crest_errors_of(o: &Outcome, scene: &Scene, probe: &str) -> anyhow::Result<(f64, f64)> {
    let (h, hh, x0, g) = wave_of(scene)?;
    let c = theory::celerity(g, h, hh);
    let (t, x, height) = *crest_track_of(o, probe)?
        .iter()
        .find(|(t, ..)| (*t - 1.0).abs() < 1e-9)
        .context("no crest at t = 1 s")?;
    Ok((((x - x0) - c * t) / (c * t), (height - hh) / hh))
}

/// Time window of the celerity fit, s.
pub const FIT_WINDOW: (f64, f64) = (0.2, 1.0);

/// Celerity from a least-squares line through the crest track x(t) in
/// [`FIT_WINDOW`] (the crest probe's series, every sampled step), m/s.
pub fn fitted_celerity(o: &Outcome) -> anyhow::Result<f64> {
    fitted_celerity_over(o, CREST, FIT_WINDOW)
}

/// The celerity of the crest or wave-fit probe `probe`: a least-squares
/// line through its x(t) series over the time window `window`, s; m/s.
pub fn fitted_celerity_over(o: &Outcome, probe: &str, window: (f64, f64)) -> anyhow::Result<f64> {
    let track: Vec<(f64, f64)> = match o.completed()?.probe(probe) {
        Some(ProbeRecord::Crest { samples, .. }) => samples.iter().map(|c| (c.time, c.x)).collect(),
        Some(ProbeRecord::WaveFit { samples, .. }) => {
            samples.iter().map(|w| (w.time, w.x)).collect()
        }
        _ => anyhow::bail!("run `{}` has no crest or wave-fit probe `{probe}`", o.label),
    };
    let (ts, xs): (Vec<f64>, Vec<f64>) = track
        .into_iter()
        .filter(|(t, x)| *t >= window.0 && *t <= window.1 && x.is_finite())
        .unzip();
    let line = crate::metrics::polyfit(&ts, &xs, 1)?;
    Ok(line[1])
}

/// One run of the channel case: its name and settings.
struct Variant {
    label: &'static str,
    title: &'static str,
    overrides: Vec<String>,
}

/// The four runs: inviscid or eddy viscosity, the default scheme or the
/// paper's with its start.
fn variants() -> [Variant; 4] {
    let eddy = "numerics.viscosity={kind=\"constant_eddy\",nu_t=0.002}".to_string();
    let paper = super::scheme::paper();
    let paper_eddy = paper.iter().cloned().chain([eddy.clone()]).collect();
    [
        Variant {
            label: "channel_inviscid",
            title: "inviscid, default scheme",
            overrides: vec![],
        },
        Variant {
            label: "channel_eddy",
            title: "ν_t = 0.002 m²/s, default scheme",
            overrides: vec![eddy],
        },
        Variant {
            label: "channel_paper_inviscid",
            title: "inviscid, paper's scheme",
            overrides: paper,
        },
        Variant {
            label: "channel_paper_eddy",
            title: "ν_t = 0.002 m²/s, paper's scheme",
            overrides: paper_eddy,
        },
    ]
}

impl Variant {
    /// The run of this variant at `spacing`.
    fn spec(&self, spacing: f64) -> RunSpec {
        let mut ov = vec![format!("numerics.particle_spacing={spacing}")];
        ov.extend(self.overrides.iter().cloned());
        RunSpec::new(self.label, scenes::CHANNEL, ov)
    }
}

/// How many of the [`variants`], the first, are observed for the pressure
/// snapshot and the profiles.
const OBSERVED: usize = 2;

/// The page's runs that need no observer: the variants after the
/// [`OBSERVED`] ones, and the long channel's.
pub fn plan(profile: &super::Profile) -> Vec<RunSpec> {
    let mut specs: Vec<RunSpec> = variants()
        .iter()
        .skip(OBSERVED)
        .map(|v| v.spec(profile.channel_spacing))
        .collect();
    specs.extend(solitary_long::plan(profile));
    specs
}

/// The solitary wave of a scene: h, H, x0 and its celerity c.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wave {
    /// Still-water depth h, m.
    pub depth: f64,
    /// Wave height H, m.
    pub height: f64,
    /// Crest position at t = 0, m.
    pub x0: f64,
    /// Celerity sqrt(g (h + H)), m/s.
    pub celerity: f64,
    /// The width of the sech² profile the scene starts.
    pub profile: SolitaryProfile,
    /// The channel's length, wall to wall, m.
    pub channel: f64,
}

impl Wave {
    /// The wave of a solitary-wave scene.
    pub fn of(scene: &Scene) -> anyhow::Result<Self> {
        let (depth, height, x0, g) = wave_of(scene)?;
        let profile = scene.solitary().map(|(w, _)| w.profile).unwrap_or_default();
        Ok(Self {
            depth,
            height,
            x0,
            celerity: theory::celerity(g, depth, height),
            profile,
            channel: scene.domain.width,
        })
    }

    /// The sech² wave with its crest at x0 + c t.
    pub fn at(&self, t: f64) -> SolitaryWave {
        SolitaryWave {
            depth: self.depth,
            height: self.height,
            crest_x: self.x0 + self.celerity * t,
            profile: self.profile,
        }
    }
}

/// What one channel run gave.
#[derive(Debug, Clone)]
pub struct ChannelRun {
    /// Run label.
    pub label: &'static str,
    /// What the run is.
    pub title: &'static str,
    /// Its wave.
    pub wave: Wave,
    /// Crest (t, x, height) at the probe's times, or why there is none.
    pub track: Result<Vec<(f64, f64, f64)>, String>,
    /// Crest position error / (c t) and height error / H at t = 1 s, and
    /// the fitted celerity (m/s), for a run with a crest track.
    pub figures: Option<CrestFigures>,
    /// Free-surface profiles at [`TIMES`], for the first two runs if they
    /// completed.
    pub profiles: Vec<Profile>,
}

/// A free-surface profile: (t, points (x, η)).
pub type Profile = (f64, Vec<(f64, f64)>);

/// Crest figures of a run with a crest track.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CrestFigures {
    /// Crest position error at t = 1 s relative to c t.
    pub position_error: f64,
    /// Crest height error at t = 1 s relative to H.
    pub height_error: f64,
    /// Celerity fitted to the crest track over [`FIT_WINDOW`], m/s.
    pub fitted_celerity: f64,
    /// Position and height errors at t = 1 s read by [`CREST_PARTICLE`]
    /// on the same run.
    pub particle_errors: Option<(f64, f64)>,
    /// The sech² fit ([`FIT`]) on the same run, if it gave one at t = 1 s.
    pub fit: Option<FitFigures>,
}

/// What the sech² fit of a run gives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitFigures {
    /// x0 error at t = 1 s relative to c t.
    pub position_error: f64,
    /// A at t = 1 s / H − 1.
    pub height_error: f64,
    /// Celerity of x0 over [`FIT_WINDOW`], m/s.
    pub celerity: f64,
}

impl FitFigures {
    /// The fit figures of a completed run of `scene`.
    pub fn of(o: &Outcome, scene: &Scene) -> anyhow::Result<Self> {
        let (position_error, height_error) = crest_errors_of(o, scene, FIT)?;
        Ok(Self {
            position_error,
            height_error,
            celerity: fitted_celerity_over(o, FIT, FIT_WINDOW)?,
        })
    }
}

/// The pressure field of a run at one instant.
#[derive(Debug, Clone)]
pub struct PressureSnapshot {
    /// Time reached, s.
    pub time: f64,
    /// x, y and p of every fluid and wall particle.
    pub xs: Vec<f64>,
    /// See `xs`.
    pub ys: Vec<f64>,
    /// See `xs`.
    pub ps: Vec<f64>,
    /// RMS deviation of fluid pressures from their neighbours' mean, Pa.
    pub roughness: f64,
}

/// The figures of the solitary page.
#[derive(Debug, Clone)]
pub struct SolitaryResult {
    /// Particle spacing, m.
    pub spacing: f64,
    /// The wave of the base scene.
    pub wave: Wave,
    /// The four runs.
    pub runs: Vec<ChannelRun>,
    /// Pressure snapshots at [`PRESSURE_TIME`] of the first two runs.
    pub pressure: Vec<Result<PressureSnapshot, String>>,
    /// The run folders, relative to the workspace root when inside it.
    pub runs_dir: String,
    /// The long channel (docs/method.md §7.6).
    pub long: solitary_long::LongChannelResult,
}

/// Time of the pressure snapshots, s.
pub const PRESSURE_TIME: f64 = 0.81;

/// Runs the four variants, taking the pressure snapshot of the first two at
/// [`PRESSURE_TIME`] during the run.
pub fn compute(suite: &mut Suite) -> anyhow::Result<SolitaryResult> {
    let spacing = suite.profile.channel_spacing;
    let base_scene = Scene::from_toml_str_with(
        scenes::CHANNEL,
        &[format!("numerics.particle_spacing={spacing}")],
        None,
    )?;
    let wave = Wave::of(&base_scene)?;
    let mut runs = Vec::new();
    let mut pressure = Vec::new();
    for (k, v) in variants().into_iter().enumerate() {
        let spec = v.spec(spacing);
        let ov = &spec.overrides;
        let scene = Scene::from_toml_str_with(spec.base, ov, None)?;
        let wave = Wave::of(&scene)?;
        let o = if k < OBSERVED {
            let mut snapshot = None;
            let mut observe = |sim: &Simulation, _: &StepRecord| {
                // The first accepted step reaching the time.
                if snapshot.is_none() && sim.time() >= PRESSURE_TIME {
                    snapshot = Some(pressure_snapshot(sim));
                }
            };
            let o = suite.run_observed(&spec.label, spec.base, ov, &mut observe)?;
            pressure.push(snapshot.ok_or_else(|| {
                format!(
                    "run `{}` stopped before t = {PRESSURE_TIME} s: {}",
                    o.label,
                    o.error
                        .as_deref()
                        .map_or(String::new(), super::without_workspace_root)
                )
            }));
            o
        } else {
            suite.run_spec(&spec)?
        };
        let track = crest_track(&o).map_err(|e| e.to_string());
        let figures = match track {
            Ok(_) => {
                let (position_error, height_error) = crest_errors(&o, &scene)?;
                Some(CrestFigures {
                    position_error,
                    height_error,
                    fitted_celerity: fitted_celerity(&o)?,
                    particle_errors: crest_errors_of(&o, &scene, CREST_PARTICLE).ok(),
                    fit: FitFigures::of(&o, &scene).ok(),
                })
            }
            Err(_) => None,
        };
        let profiles = if k < OBSERVED && o.summary().is_some() {
            profiles(&o)?
        } else {
            vec![]
        };
        runs.push(ChannelRun {
            label: v.label,
            title: v.title,
            wave,
            track,
            figures,
            profiles,
        });
    }
    Ok(SolitaryResult {
        spacing,
        wave,
        runs,
        pressure,
        runs_dir: super::workspace_relative(&suite.work),
        long: solitary_long::compute(suite)?,
    })
}

/// The free surface that the probe `profile` of a completed run wrote at
/// t = `t` s.
pub(super) fn profile_at(o: &Outcome, t: f64) -> anyhow::Result<&ProfileSample> {
    let Some(ProbeRecord::Profile { profiles, .. }) = o.completed()?.probe("profile") else {
        anyhow::bail!("run `{}` has no profile probe `profile`", o.label);
    };
    profiles
        .iter()
        .find(|p| (p.time - t).abs() < 1e-9)
        .with_context(|| format!("run `{}` has no profile at t = {t} s", o.label))
}

/// The fluid's area above the still level, ∫η dx over the columns of the
/// profile at `t` (one column per l0, docs/method.md §8.1), m² per metre:
/// in a closed tank its change is the water the scheme gained or lost.
pub(super) fn area_above_still(o: &Outcome, scene: &Scene, t: f64) -> anyhow::Result<f64> {
    Ok(column_area(
        &profile_at(o, t)?.points,
        scene.numerics.particle_spacing,
    ))
}

/// ∫η dx of columns `l0` apart: each column's η times its width.
fn column_area(points: &[SurfacePoint], l0: f64) -> f64 {
    points.iter().map(|pt| pt.eta).sum::<f64>() * l0
}

/// The run's free-surface profiles at [`TIMES`]: (t, (x, η) points).
fn profiles(o: &Outcome) -> anyhow::Result<Vec<Profile>> {
    TIMES
        .iter()
        .map(|&t| {
            let at = profile_at(o, t)?;
            Ok((t, at.points.iter().map(|pt| (pt.x, pt.eta)).collect()))
        })
        .collect()
}

/// The theoretical profile η(x) over the channel with the crest at
/// x0 + c t.
fn theory_profile(w: &Wave, t: f64) -> Vec<(f64, f64)> {
    (0..=300)
        .map(|k| {
            let x = w.channel * k as f64 / 300.0;
            (x, w.at(t).eta(x))
        })
        .collect()
}

/// Writes `solitary.md` and its plots; adds the headlines.
pub fn render(r: &SolitaryResult, suite: &Suite, h: &mut Headlines) -> anyhow::Result<PageSummary> {
    let w = &r.wave;
    let mut page = String::from("# Solitary wave in a channel (docs/method.md §7.2)\n\n");
    page.push_str(&format!(
        "**Compared:** crest position and height of the simulated wave at t = 0.24, 0.51, 0.75, 1.0 s against the \
         non-dissipative theory of docs/method.md §6: the crest moves at c = sqrt(g (h + H)) = {} m/s and keeps its height H. \
         The crest is read from the interpolated free surface (the fluid fraction of the main body crossing 1/2 on vertical \
         lines, its highest point refined to sub-spacing, docs/method.md §8).\n\n\
         **Settings:** channel {} m, h = {} m, H = {} m (H/h = {}), crest at x0 = {} m, spacing l0 = {} m \
         (h/l0 = {}), quartic spline, r_e = 3.1 l0, Courant number 0.1, collision 0.5 l0. \
         **Schemes:** the solver's default, the consistent scheme of docs/method.md §7.7 (the exact projection with shifting, \
         Serre's wave on stretched columns with its divergence-free velocity), and the paper's (the approximate projection with \
         the number-density PPE source of docs/method.md §3.3, the first-order wave on the lattice with u = (η/h) sqrt(g h)); \
         each run is compared with the wave it starts. \
         Position errors are given relative to the distance travelled c t, so they measure the celerity.\n\n",
        sig(w.celerity, 4),
        sig(w.channel, 3),
        w.depth,
        w.height,
        sig(w.height / w.depth, 2),
        w.x0,
        sig(r.spacing, 3),
        sig(w.depth / r.spacing, 3),
    ));
    let mut summary_lines = crest_headlines(&r.runs, h);
    page.push_str("## The two crest probes on the same runs\n\n");
    page.push_str(&probes_table(&r.runs));
    page.push_str("\n## Crest against theory\n\n");
    page.push_str(&crest_table(&r.runs));
    page.push_str(&format!(
        "\nThe crest position at one instant jumps by up to a spacing as the ragged surface changes which column is \
         highest; the celerity fitted by least squares to the crest track x(t) over {FIT_WINDOW:?} s (every sampled step) is \
         the steadier measure:\n\n{}\n",
        celerity_table(&r.runs)
    ));
    page.push_str("\n## Free-surface profiles\n\nDots: the simulated free surface on each lattice column (η above still water, the interpolated surface of docs/method.md §8); lines: the theoretical solitary wave at x0 + c t with height H.\n\n");
    for run in r.runs.iter().take(2).filter(|run| !run.profiles.is_empty()) {
        let file = format!("solitary_profiles_{}.png", run.label);
        plot_profiles(run, &suite.page(&file))?;
        page.push_str(&format!("![profiles, {}]({file})\n\n", run.title));
    }
    page.push_str("## Pressure field at t = 0.81 s\n\nParticles coloured by pressure (fluid and wall particles). docs/method.md §7.2 expects, with eddy viscosity, pressure rising smoothly in layers from the surface to the bottom with a high-pressure zone under the crest, and a noisy field without it.\n\n");
    page.push_str(&pressure_section(r, suite));
    let (long_section, long_lines) = solitary_long::section(&r.long, suite, h)?;
    page.push_str(&long_section);
    summary_lines.extend(long_lines);
    page.push_str("## The initial velocity (docs/method.md §6)\n\nThe paper's u = (η/h) sqrt(g h) is larger than the mass-consistent u = c η/(h + η) by sqrt(1 + H/h) at the crest (");
    page.push_str(&pct((1.0 + w.height / w.depth).sqrt() - 1.0, 0));
    page.push_str(" here); the default scheme starts the divergence-free field with the mass-consistent u. The rows of the tables above with \"paper's scheme\" show the paper's scheme with its start.\n\n");
    page.push_str(&format!(
        "Data: theory only (docs/method.md §6). Runs: `{}` (CSV, summary.json per run).\n",
        r.runs_dir
    ));
    crate::report::write_page(&suite.page("solitary.md"), &page)?;
    Ok(PageSummary {
        file: "solitary.md",
        title: "Solitary wave in a channel (docs/method.md §7.2)",
        lines: summary_lines,
    })
}

/// Adds each run's crest headlines; returns its index line.
fn crest_headlines(runs: &[ChannelRun], h: &mut Headlines) -> Vec<String> {
    let mut summary_lines = Vec::new();
    for run in runs {
        let Some(f) = &run.figures else { continue };
        let c = run.wave.celerity;
        h.num(
            &format!("solitary.{}.celerity_error", run.label),
            f.fitted_celerity / c - 1.0,
            3,
        );
        h.num(
            &format!("solitary.{}.crest_position_error_t1", run.label),
            f.position_error,
            3,
        );
        h.num(
            &format!("solitary.{}.crest_height_error_t1", run.label),
            f.height_error,
            3,
        );
        if let Some(fit) = &f.fit {
            h.num(
                &format!("solitary.{}.fit_celerity_error", run.label),
                fit.celerity / c - 1.0,
                3,
            );
            h.num(
                &format!("solitary.{}.fit_height_error_t1", run.label),
                fit.height_error,
                3,
            );
        }
        summary_lines.push(format!(
            "{}: at t = 1 s the crest position is off by {} of the distance travelled, its height by {} of H{}.",
            run.title,
            pct(f.position_error, 2),
            pct(f.height_error, 1),
            f.fit.map_or(String::new(), |fit| format!(
                " (sech² fit: {} and {})",
                pct(fit.position_error, 2),
                pct(fit.height_error, 1)
            ))
        ));
    }
    summary_lines
}

/// The pressure pictures and their roughness (Markdown); a snapshot that
/// failed, or a picture that could not be drawn, is said so.
fn pressure_section(r: &SolitaryResult, suite: &Suite) -> String {
    let mut page = String::new();
    for (run, snap) in r.runs.iter().zip(&r.pressure) {
        let file = format!("solitary_pressure_{}.png", run.label);
        let drawn = snap
            .as_ref()
            .map_err(|e| anyhow::anyhow!("{e}"))
            .and_then(|s| plot_pressure(s, &suite.page(&file), run.title).map(|()| s.roughness));
        match drawn {
            Ok(noise) => page.push_str(&format!(
                "![pressure, {}]({file})\n\nRoughness of the pressure field ({}): RMS difference between each fluid particle's pressure and the mean of its neighbours, {} Pa ({} of ρ g h).\n\n",
                run.title, run.title, sig(noise, 3), pct(noise / (1000.0 * 9.81 * r.wave.depth), 1)
            )),
            Err(e) => page.push_str(&format!("Pressure field of {} not drawn: {e}\n\n", run.title)),
        }
    }
    page
}

/// Crest errors at t = 1 s read by the two crest probes and the sech² fit
/// on the same runs (Markdown).
fn probes_table(runs: &[ChannelRun]) -> String {
    let mut t = Table::new(&[
        "run",
        "position error / (c t), interpolated surface",
        "highest particle",
        "sech² fit",
        "height error / H, interpolated surface",
        "highest particle",
        "sech² fit",
    ]);
    let dash = || "—".to_string();
    for run in runs {
        let Some(f) = &run.figures else { continue };
        let (pp, ph) = f
            .particle_errors
            .map_or((dash(), dash()), |(p, h)| (pct(p, 2), pct(h, 1)));
        let (fp, fh) = f.fit.map_or((dash(), dash()), |w| {
            (pct(w.position_error, 2), pct(w.height_error, 1))
        });
        t.row(&[
            run.title.to_string(),
            pct(f.position_error, 2),
            pp,
            fp,
            pct(f.height_error, 1),
            ph,
            fh,
        ]);
    }
    format!(
        "The crest at t = 1 s read three ways on the same runs: from the interpolated free surface (fluid fraction crossing 1/2, the \
         default, docs/method.md §8), by the former reading, the parabola through the tops of the lattice columns \
         (surface = \"particle_top\"), and as the height A and position x0 of the sech² wave fitted to the whole interpolated \
         surface (`kind = \"wave_fit\"`, docs/method.md §8.5). The first two read the top few columns, so they carry the \
         surface's column-to-column noise; the fit reads some 5 k / l0 columns. Below this table the page uses the \
         interpolated surface's crest.\n\n{}",
        t.render()
    )
}

/// The fitted celerities against theory (Markdown).
fn celerity_table(runs: &[ChannelRun]) -> String {
    let mut ct = Table::new(&[
        "run",
        "crest-track celerity (m/s)",
        "error",
        "sech² fit's x0 celerity (m/s)",
        "error",
        "theory sqrt(g (h + H)) (m/s)",
    ]);
    for run in runs {
        if let Some(f) = &run.figures {
            let c = run.wave.celerity;
            let (fc, fe) = f.fit.map_or(("—".to_string(), "—".to_string()), |w| {
                (sig(w.celerity, 4), pct(w.celerity / c - 1.0, 2))
            });
            ct.row(&[
                run.title.to_string(),
                sig(f.fitted_celerity, 4),
                pct(f.fitted_celerity / c - 1.0, 2),
                fc,
                fe,
                sig(c, 4),
            ]);
        }
    }
    ct.render()
}

/// The crest table: every sampled time of every run against theory.
fn crest_table(runs: &[ChannelRun]) -> String {
    let mut table = Table::new(&[
        "run",
        "t (s)",
        "crest x (m)",
        "theory x0 + c t (m)",
        "position error / (c t)",
        "crest height (m)",
        "height error / H",
    ]);
    for run in runs {
        let track = match &run.track {
            Ok(t) => t,
            Err(e) => {
                table.row(&[run.title, "—", "—", "—", &format!("stopped: {e}"), "—", "—"]);
                continue;
            }
        };
        let Wave {
            height: hh,
            x0,
            celerity: c,
            ..
        } = run.wave;
        for &(t, x, ht) in track.iter().filter(|(t, ..)| *t > 0.0) {
            let xt = x0 + c * t;
            table.row(&[
                run.title.to_string(),
                sig(t, 3),
                sig(x, 4),
                sig(xt, 4),
                pct((x - x0 - c * t) / (c * t), 2),
                sig(ht, 3),
                pct((ht - hh) / hh, 1),
            ]);
        }
    }
    table.render()
}

/// The profiles of a run beside the theoretical wave.
fn plot_profiles(run: &ChannelRun, path: &std::path::Path) -> anyhow::Result<()> {
    let mut series = Vec::new();
    for (t, pts) in &run.profiles {
        series.push(Series::points(format!("MPS t = {t} s"), pts.clone()));
        series.push(Series::line(
            format!("theory t = {t} s"),
            theory_profile(&run.wave, *t),
        ));
    }
    plot::line_chart(
        path,
        &format!("Solitary wave, {}", run.title),
        "x (m)",
        "η (m)",
        &series,
        Axes::linear().with_y_range(-0.06, 0.3),
    )?;
    Ok(())
}

/// Draws a pressure snapshot.
fn plot_pressure(s: &PressureSnapshot, path: &std::path::Path, title: &str) -> anyhow::Result<()> {
    plot::particle_field(
        path,
        &format!("Pressure at t = {:.2} s, {title}", s.time),
        &s.xs,
        &s.ys,
        &s.ps,
        "p (Pa)",
        true,
    )?;
    Ok(())
}

/// The pressure field of the simulation's current state, with the RMS
/// deviation of fluid pressures from their neighbours' mean (Pa).
pub fn pressure_snapshot(sim: &Simulation) -> PressureSnapshot {
    let p = &sim.particles;
    let idx: Vec<usize> = (0..p.len())
        .filter(|&i| p.kind[i] != Kind::Dummy && p.pos[i].x > -1e-9)
        .collect();
    let xs: Vec<f64> = idx.iter().map(|&i| p.pos[i].x).collect();
    let ys: Vec<f64> = idx.iter().map(|&i| p.pos[i].y).collect();
    let ps: Vec<f64> = idx.iter().map(|&i| p.pressure[i]).collect();
    // Roughness: pressure minus the mean over neighbours within 1.5 l0.
    let nb = sim.neighbours();
    let l0 = sim.config().l0;
    let (mut s2, mut n) = (0.0, 0usize);
    for i in p.fluid_indices() {
        let near: Vec<f64> = nb
            .of(i)
            .iter()
            .map(|&j| j as usize)
            .filter(|&j| p.kind[j] == Kind::Fluid && (p.pos[j] - p.pos[i]).norm() < 1.5 * l0)
            .map(|j| p.pressure[j])
            .collect();
        if near.len() >= 3 && !p.surface[i] {
            let mean = near.iter().sum::<f64>() / near.len() as f64;
            s2 += (p.pressure[i] - mean).powi(2);
            n += 1;
        }
    }
    PressureSnapshot {
        time: sim.time(),
        xs,
        ys,
        ps,
        roughness: (s2 / n.max(1) as f64).sqrt(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The column sum of a sampled sech² is its integral 2 H L (Serre's
    /// width; the tails beyond ±10 L hold 4e-9 of it), and a column
    /// shifted down by δ over the width W takes δ W off.
    #[test]
    fn the_column_area_of_a_sampled_wave_is_its_integral() {
        let wave = SolitaryWave {
            profile: SolitaryProfile::Serre,
            ..SolitaryWave::first_order(0.5, 0.2, 0.0)
        };
        let l = wave.length_scale();
        let l0 = 0.025;
        let n = (10.0 * l / l0).ceil() as i64;
        let mut points: Vec<SurfacePoint> = (-n..=n)
            .map(|i| {
                let x = i as f64 * l0;
                SurfacePoint {
                    x,
                    eta: wave.eta(x),
                }
            })
            .collect();
        let exact = 2.0 * wave.height * l;
        let area = column_area(&points, l0);
        assert!((area / exact - 1.0).abs() < 1e-6, "{area} vs {exact}");
        for p in &mut points {
            p.eta -= 0.001;
        }
        let width = points.len() as f64 * l0;
        let lowered = column_area(&points, l0);
        assert!((area - lowered - 0.001 * width).abs() < 1e-12, "{lowered}");
    }

    #[test]
    fn the_theoretical_profile_peaks_at_the_moved_crest() {
        let w = Wave {
            depth: 0.5,
            height: 0.2,
            x0: 2.0,
            celerity: 2.5,
            profile: SolitaryProfile::FirstOrder,
            channel: 7.5,
        };
        // At t = 0.5 s the crest is at 3.25 m = 7.5 × 130/300.
        let p = theory_profile(&w, 0.5);
        assert_eq!(p.len(), 301);
        let top = p
            .iter()
            .copied()
            .fold((0.0, f64::MIN), |a, b| if b.1 > a.1 { b } else { a });
        assert!(
            (top.0 - 3.25).abs() < 1e-12 && (top.1 - 0.2).abs() < 1e-12,
            "{top:?}"
        );
    }
}
