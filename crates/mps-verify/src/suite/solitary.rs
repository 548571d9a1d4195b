//! SPEC §5.1: the solitary wave in a 7.5 m channel, inviscid and with
//! ν_t = 0.002 m²/s, both initial velocities of SPEC §4: crest position and
//! height against theory, free-surface profiles, the pressure field at 0.81 s.

use super::{scenes, Headlines, Outcome, PageSummary, Suite};
use crate::plot::{self, Axes, Series};
use crate::report::{pct, sig, Table};
use crate::theory;
use anyhow::Context as _;
use mps_cases::run::ProbeSummary;
use mps_cases::scene::InitialCondition;
use mps_cases::solitary::SolitaryWave;
use mps_cases::Scene;
use mps_core::{Kind, Simulation};

/// The times of SPEC §5.1, s.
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

/// Crest (time, x, height) at the listed times of the run's crest probe.
pub fn crest_track(o: &Outcome) -> anyhow::Result<Vec<(f64, f64, f64)>> {
    let s = o.completed()?;
    s.probes
        .iter()
        .find_map(|p| match p {
            ProbeSummary::Crest { at, .. } => {
                Some(at.iter().map(|c| (c.time, c.x, c.height)).collect())
            }
            _ => None,
        })
        .context("no crest probe")
}

/// Errors at t = 1 s: (crest position error relative to the distance
/// travelled c t, crest height error relative to H).
pub fn crest_errors(o: &Outcome, scene: &Scene) -> anyhow::Result<(f64, f64)> {
    let (h, hh, x0, g) = wave_of(scene)?;
    let c = theory::celerity(g, h, hh);
    let (t, x, height) = *crest_track(o)?
        .iter()
        .find(|(t, ..)| (*t - 1.0).abs() < 1e-9)
        .context("no crest at t = 1 s")?;
    Ok((((x - x0) - c * t) / (c * t), (height - hh) / hh))
}

/// Time window of the celerity fit, s.
pub const FIT_WINDOW: (f64, f64) = (0.2, 1.0);

/// Celerity from a least-squares line through the crest track x(t) in
/// [`FIT_WINDOW`] (the crest probe's CSV, every sampled step), m/s.
pub fn fitted_celerity(o: &Outcome) -> anyhow::Result<f64> {
    let cols = super::read_columns(&o.dir.join("crest.csv"), &["time_s", "crest_x_m"])?;
    let (ts, xs): (Vec<f64>, Vec<f64>) = cols[0]
        .iter()
        .zip(&cols[1])
        .filter(|(t, x)| **t >= FIT_WINDOW.0 && **t <= FIT_WINDOW.1 && x.is_finite())
        .map(|(t, x)| (*t, *x))
        .unzip();
    let line = crate::metrics::polyfit(&ts, &xs, 1)?;
    Ok(line[1])
}

struct Variant {
    label: &'static str,
    title: &'static str,
    overrides: Vec<String>,
}

/// Runs the case, writes `solitary.md`.
pub fn run(suite: &mut Suite, h: &mut Headlines) -> anyhow::Result<PageSummary> {
    let spacing = suite.profile.channel_spacing;
    let eddy = "numerics.viscosity={kind=\"constant_eddy\",nu_t=0.002}".to_string();
    let mass = "fluid.initial.velocity=\"mass_consistent\"".to_string();
    let variants = [
        Variant {
            label: "channel_inviscid",
            title: "inviscid, paper's velocity",
            overrides: vec![],
        },
        Variant {
            label: "channel_eddy",
            title: "ν_t = 0.002 m²/s, paper's velocity",
            overrides: vec![eddy.clone()],
        },
        Variant {
            label: "channel_inviscid_mass",
            title: "inviscid, mass-consistent velocity",
            overrides: vec![mass.clone()],
        },
        Variant {
            label: "channel_eddy_mass",
            title: "ν_t = 0.002 m²/s, mass-consistent velocity",
            overrides: vec![eddy, mass],
        },
    ];
    let mut page = String::from("# Solitary wave in a channel (SPEC §5.1)\n\n");
    let base_scene = Scene::from_toml_str_with(
        scenes::CHANNEL,
        &[format!("numerics.particle_spacing={spacing}")],
        None,
    )?;
    let (depth, height, x0, g) = wave_of(&base_scene)?;
    let c = theory::celerity(g, depth, height);
    page.push_str(&format!(
        "**Compared:** crest position and height of the simulated wave at t = 0.24, 0.51, 0.75, 1.0 s against the \
         non-dissipative theory of SPEC §4: the crest moves at c = sqrt(g (h + H)) = {} m/s and keeps its height H. \
         The crest is the vertex of a least-squares parabola through the tops of the lattice columns near the highest \
         point (sub-spacing, `mps_cases::probe::crest_fit`).\n\n\
         **Settings:** channel 7.5 m, h = {depth} m, H = {height} m (H/h = {}), crest at x0 = {x0} m, spacing l0 = {} m \
         (h/l0 = {}), quartic spline, r_e = 3.1 l0, Courant number 0.1, SPEC §3's number-density PPE source, collision 0.5 l0. \
         Position errors are given relative to the distance travelled c t, so they measure the celerity.\n\n",
        sig(c, 4),
        sig(height / depth, 2),
        sig(spacing, 3),
        sig(depth / spacing, 3),
    ));

    let mut summary_lines = Vec::new();
    let mut outcomes = Vec::new();
    for v in &variants {
        let mut ov = vec![format!("numerics.particle_spacing={spacing}")];
        ov.extend(v.overrides.iter().cloned());
        let scene = Scene::from_toml_str_with(scenes::CHANNEL, &ov, None)?;
        let o = suite.run(v.label, scenes::CHANNEL, &ov)?;
        outcomes.push((v, scene, o));
    }

    let mut celerities: Vec<(&str, f64, f64)> = Vec::new();
    let mut table = Table::new(&[
        "run",
        "t (s)",
        "crest x (m)",
        "theory x0 + c t (m)",
        "position error / (c t)",
        "crest height (m)",
        "height error / H",
    ]);
    for (v, scene, o) in &outcomes {
        let track = match crest_track(o) {
            Ok(t) => t,
            Err(e) => {
                table.row(&[v.title, "—", "—", "—", &format!("stopped: {e}"), "—", "—"]);
                continue;
            }
        };
        let (h0, hh, x0, g) = wave_of(scene)?;
        let c = theory::celerity(g, h0, hh);
        for &(t, x, ht) in track.iter().filter(|(t, ..)| *t > 0.0) {
            let xt = x0 + c * t;
            table.row(&[
                v.title.to_string(),
                sig(t, 3),
                sig(x, 4),
                sig(xt, 4),
                pct((x - x0 - c * t) / (c * t), 2),
                sig(ht, 3),
                pct((ht - hh) / hh, 1),
            ]);
        }
        let (ex, eh) = crest_errors(o, scene)?;
        let fitted = fitted_celerity(o)?;
        celerities.push((v.title, fitted, c));
        h.num(
            &format!("solitary.{}.celerity_error", v.label),
            fitted / c - 1.0,
            3,
        );
        h.num(
            &format!("solitary.{}.crest_position_error_t1", v.label),
            ex,
            3,
        );
        h.num(
            &format!("solitary.{}.crest_height_error_t1", v.label),
            eh,
            3,
        );
        summary_lines.push(format!(
            "{}: at t = 1 s the crest position is off by {} of the distance travelled, its height by {} of H.",
            v.title,
            pct(ex, 2),
            pct(eh, 1)
        ));
    }
    page.push_str("## Crest against theory\n\n");
    page.push_str(&table.render());
    let mut ct = Table::new(&[
        "run",
        "fitted celerity (m/s)",
        "theory sqrt(g (h + H)) (m/s)",
        "error",
    ]);
    for (title, fitted, c) in &celerities {
        ct.row(&[
            title.to_string(),
            sig(*fitted, 4),
            sig(*c, 4),
            pct(fitted / c - 1.0, 2),
        ]);
    }
    page.push_str(&format!(
        "\nThe crest position at one instant jumps by up to a spacing as the ragged surface changes which column is \
         highest; the celerity fitted by least squares to the crest track x(t) over {FIT_WINDOW:?} s (every sampled step) is \
         the steadier measure:\n\n{}\n",
        ct.render()
    ));

    // Profiles at the four times, with the theoretical profile.
    page.push_str("\n## Free-surface profiles\n\nDots: tops of the lattice columns of the simulated fluid (η above still water); lines: the theoretical solitary wave at x0 + c t with height H.\n\n");
    for (v, scene, o) in outcomes.iter().take(2) {
        if o.summary.is_none() {
            continue;
        }
        let (h0, hh, x0, g) = wave_of(scene)?;
        let c = theory::celerity(g, h0, hh);
        let mut series = Vec::new();
        for &t in &TIMES {
            let path = o.dir.join(format!("profile_t{t:.4}.csv"));
            let cols = super::read_columns(&path, &["x_m", "eta_m"])?;
            let pts: Vec<(f64, f64)> = cols[0]
                .iter()
                .copied()
                .zip(cols[1].iter().copied())
                .collect();
            series.push(Series::points(format!("MPS t = {t} s"), pts));
            let theory: Vec<(f64, f64)> = (0..=300)
                .map(|k| {
                    let x = 7.5 * k as f64 / 300.0;
                    let wave = SolitaryWave {
                        depth: h0,
                        height: hh,
                        crest_x: x0 + c * t,
                    };
                    (x, wave.eta(x))
                })
                .collect();
            series.push(Series::line(format!("theory t = {t} s"), theory));
        }
        let file = format!("solitary_profiles_{}.png", v.label);
        plot::line_chart(
            &suite.page(&file),
            &format!("Solitary wave, {}", v.title),
            "x (m)",
            "η (m)",
            &series,
            Axes::linear().with_y_range(-0.06, 0.3),
        )?;
        page.push_str(&format!("![profiles, {}]({file})\n\n", v.title));
    }

    // Pressure field at t = 0.81 s.
    page.push_str("## Pressure field at t = 0.81 s\n\nParticles coloured by pressure (fluid and wall particles). SPEC §5.1 expects, with eddy viscosity, pressure rising smoothly in layers from the surface to the bottom with a high-pressure zone under the crest, and a noisy field without it.\n\n");
    for (v, scene, _) in outcomes.iter().take(2) {
        let file = format!("solitary_pressure_{}.png", v.label);
        match pressure_field(scene, 0.81, &suite.page(&file), v.title) {
            Ok(noise) => page.push_str(&format!(
                "![pressure, {}]({file})\n\nRoughness of the pressure field ({}): RMS difference between each fluid particle's pressure and the mean of its neighbours, {} Pa ({} of ρ g h).\n\n",
                v.title, v.title, sig(noise, 3), pct(noise / (1000.0 * 9.81 * depth), 1)
            )),
            Err(e) => page.push_str(&format!("Pressure field of {} not drawn: {e}\n\n", v.title)),
        }
    }
    // Velocity option: what the choice changes.
    page.push_str("## The initial velocity (SPEC §4)\n\nThe paper's u = (η/h) sqrt(g h) is larger than the mass-consistent u = c η/(h + η) by sqrt(1 + H/h) at the crest (");
    page.push_str(&pct((1.0 + height / depth).sqrt() - 1.0, 0));
    page.push_str(" here). The rows of the table above with \"mass-consistent velocity\" show what the choice changes for the crest.\n\n");
    page.push_str(&format!(
        "Data: theory only (SPEC §4). Runs: `{}` (CSV, summary.json per run).\n",
        suite.work.display()
    ));
    crate::report::write_page(&suite.page("solitary.md"), &page)?;
    Ok(PageSummary {
        file: "solitary.md",
        title: "Solitary wave in a channel (SPEC §5.1)",
        lines: summary_lines,
    })
}

/// Steps the scene to `time`, draws its pressure field, returns the RMS
/// deviation of fluid pressures from their neighbours' mean (Pa).
fn pressure_field(
    scene: &Scene,
    time: f64,
    path: &std::path::Path,
    title: &str,
) -> anyhow::Result<f64> {
    let (particles, cfg) = scene.build()?;
    let mut sim = Simulation::new(particles, cfg)?;
    while sim.time() < time {
        sim.step()?;
    }
    let p = &sim.particles;
    let idx: Vec<usize> = (0..p.len())
        .filter(|&i| p.kind[i] != Kind::Dummy && p.pos[i].x > -1e-9)
        .collect();
    let xs: Vec<f64> = idx.iter().map(|&i| p.pos[i].x).collect();
    let ys: Vec<f64> = idx.iter().map(|&i| p.pos[i].y).collect();
    let ps: Vec<f64> = idx.iter().map(|&i| p.pressure[i]).collect();
    plot::particle_field(
        path,
        &format!("Pressure at t = {:.2} s, {title}", sim.time()),
        &xs,
        &ys,
        &ps,
        "p (Pa)",
        true,
    )?;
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
    Ok((s2 / n.max(1) as f64).sqrt())
}
