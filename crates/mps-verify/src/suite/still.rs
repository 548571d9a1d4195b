//! Still water (`docs/method.md` §7.1): pressure against depth beside
//! ρ g z, the bottom-pressure error and its time history, the pressure
//! noise, and the spurious kinetic energy.
//!
//! [`compute`] runs the PPE variants ([`still_water`] watches every step of
//! the run, [`StillRecorder`], to read the bed's pressures) and returns a
//! [`StillResult`]; [`render`] writes `still_water.md` and its plots.

use super::{scenes, Headlines, PageSummary, Suite};
use crate::plot::{self, Axes, LegendPosition, Series};
use crate::report::{pct, sig, Table};
use anyhow::Context as _;
use mps_cases::run::ProbeSummary;
use mps_cases::Scene;
use mps_core::{Kind, Simulation, StepRecord};

/// Figures of one still-water run.
#[derive(Debug, Clone)]
pub struct StillFigures {
    /// Mean bottom pressure over the second half / ρ g h.
    pub bottom_ratio: f64,
    /// Standard deviation of the bottom pressure over the second half / ρ g h.
    pub noise: f64,
    /// Mean kinetic energy over each quarter of the run, J/m.
    pub kinetic_quarters: [f64; 4],
    /// Largest rise of any fluid particle above h over the second half, in l0.
    pub surface_rise: f64,
    /// Mean elevation of the interpolated surface at the end, over the
    /// lattice columns of the middle half of the tank, in l0: measured from
    /// the still level the probes use (docs/method.md §8.1: the lattice's
    /// top row + l0/2, h + l0/2 here), so the lattice at rest reads 0.
    pub mean_surface: f64,
    /// Fluid particles at the start and the end.
    pub fluid: (usize, usize),
    /// Steps, wall time (s), particles.
    pub cost: (usize, f64, usize),
    /// (t, bottom pressure / ρ g h) every step.
    pub history: Vec<(f64, f64)>,
    /// (t, kinetic energy) every step.
    pub kinetic: Vec<(f64, f64)>,
    /// (depth below h, pressure / ρ g h at the end) of every fluid and wall particle.
    pub profile: Vec<(f64, f64)>,
}

/// The schemes compared: (label, headline tag, scene overrides).
pub const VARIANTS: [(&str, &str, &[&str]); 3] = [
    (
        "paper's scheme: approximate projection, number-density source, docs/method.md §3.3",
        "paper",
        &super::scheme::PAPER_SOLVER,
    ),
    (
        "approximate projection, mixed source γ = 0.2",
        "mixed",
        &[
            "numerics.ppe={source={kind=\"mixed\",gamma=0.2},projection={kind=\"approximate\"},clamp_negative=true}",
            "numerics.shifting={kind=\"none\"}",
            "numerics.initial_projection=false",
        ],
    ),
    (
        "consistent scheme (the default): exact projection, mixed source γ = 0.2, shifting",
        "default",
        &[],
    ),
];

/// Mean and (population) standard deviation of the values.
pub fn mean_and_std(values: &[f64]) -> (f64, f64) {
    let mean = values.iter().sum::<f64>() / values.len() as f64;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / values.len() as f64;
    (mean, var.sqrt())
}

/// Mean of the values of (t, value) pairs with `from` <= t < `to`; 0 for none.
pub fn window_mean(series: &[(f64, f64)], from: f64, to: f64) -> f64 {
    let v: Vec<f64> = series
        .iter()
        .filter(|(t, _)| *t >= from && *t < to)
        .map(|x| x.1)
        .collect();
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

/// Mean of `series` (t, value) over each quarter of a run that ends at
/// `end` s (the last one includes t = `end`).
pub fn quarters(series: &[(f64, f64)], end: f64) -> [f64; 4] {
    std::array::from_fn(|k| {
        let to = if k == 3 {
            end * (1.0 + 1e-9)
        } else {
            (k + 1) as f64 * end / 4.0
        };
        window_mean(series, k as f64 * end / 4.0, to)
    })
}

/// Figures of a run of the wide shallow tank (`still_water_shallow.toml`,
/// docs/method.md §7.1), read from its probes and `global.csv`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShallowFigures {
    /// h / l0.
    pub per_depth: f64,
    /// Mean kinetic energy over each quarter of the run, J/m.
    pub kinetic_quarters: [f64; 4],
    /// 10⁻⁴ ρ g h² W / 2, J/m: the bound the still-water check holds the
    /// kinetic energy to.
    pub kinetic_bound: f64,
    /// Bed pressure at mid-tank over the second half (the linear-fit
    /// probe) / ρ g h.
    pub bottom_ratio: f64,
    /// Mean elevation of the interpolated surface at the end over the
    /// lattice columns of the middle half, in l0, from the level at rest
    /// (as [`StillFigures::mean_surface`]).
    pub mean_surface: f64,
    /// Wall time per particle-step, µs.
    pub cost_us: f64,
}

/// The wide shallow tank's run at h / l0 = `per_depth` to `end` s: its
/// probes' windows follow the end (the pressure over the second half, the
/// profile at the end).
pub fn shallow_spec(per_depth: f64, end: f64) -> anyhow::Result<super::RunSpec> {
    let depth = Scene::from_toml_str_with(scenes::STILL_SHALLOW, &[], None)?
        .fluid
        .depth;
    let window = format!("[{}, {end}]", 0.5 * end);
    Ok(super::RunSpec::new(
        format!("still_shallow_{per_depth:.0}"),
        scenes::STILL_SHALLOW,
        vec![
            format!("numerics.particle_spacing={}", depth / per_depth),
            format!("numerics.end_time={end}"),
            format!("probes.0.average={window}"),
            format!("probes.1.average={window}"),
            format!("probes.2.times=[{end}]"),
            "output.snapshot_interval=0".to_string(),
        ],
    ))
}

/// Runs the wide shallow tank at h / l0 = `per_depth` to `end` s.
pub fn shallow_water(
    suite: &mut Suite,
    per_depth: f64,
    end: f64,
) -> anyhow::Result<ShallowFigures> {
    let spec = shallow_spec(per_depth, end)?;
    let scene = Scene::from_toml_str_with(spec.base, &spec.overrides, None)?;
    let o = suite.run_spec(&spec)?;
    let out = o.completed()?;
    let (h, w, l0) = (
        scene.fluid.depth,
        scene.domain.width,
        scene.numerics.particle_spacing,
    );
    let kinetic: Vec<(f64, f64)> = out
        .global
        .iter()
        .map(|g| (g.time, g.kinetic_energy))
        .collect();
    let bottom_ratio = out
        .summary
        .probes
        .iter()
        .find_map(|p| match p {
            ProbeSummary::Pressure {
                name,
                average: Some(a),
                ..
            } if name == "bottom_pressure_fit" => a.over_hydrostatic,
            _ => None,
        })
        .context("no time-averaged bed pressure from probe `bottom_pressure_fit`")?;
    let middle: Vec<f64> = super::solitary::profile_at(&o, end)?
        .points
        .iter()
        .filter(|pt| (pt.x - 0.5 * w).abs() <= 0.25 * w)
        .map(|pt| pt.eta)
        .collect();
    anyhow::ensure!(!middle.is_empty(), "no surface columns in the middle half");
    let steps = o.particle_steps().context("no particle-steps")?;
    Ok(ShallowFigures {
        per_depth,
        kinetic_quarters: quarters(&kinetic, end),
        kinetic_bound: 1e-4 * scene.fluid.density * scene.fluid.gravity * h * h * w / 2.0,
        bottom_ratio,
        mean_surface: middle.iter().sum::<f64>() / middle.len() as f64 / l0,
        cost_us: o.wall_s / steps * 1e6,
    })
}

/// What [`still_water`] reads from the simulation after every step.
pub struct StillRecorder {
    /// Bed wall particles in the middle half of the tank.
    bottom: Vec<usize>,
    /// ρ g h, Pa.
    rho_g_h: f64,
    /// Still-water depth h, m.
    depth: f64,
    /// Tank width, particle spacing and the level the interpolated surface
    /// reads at rest (the lattice's top row + l0/2), m.
    width: f64,
    spacing: f64,
    rest_level: f64,
    /// End time of the run, s.
    end: f64,
    /// (t, mean bed pressure / ρ g h) after every step.
    history: Vec<(f64, f64)>,
    /// (t, kinetic energy in J/m) after every step.
    kinetic: Vec<(f64, f64)>,
    /// Largest rise of a fluid particle above h over the second half, m.
    rise: f64,
    /// Fluid particles and the (depth, p / ρ g h) profile after the last step.
    last: Option<(usize, Vec<(f64, f64)>)>,
    /// The mean surface elevation after the last step, m.
    end_surface: f64,
}

impl StillRecorder {
    /// Records the step `rec` that left the simulation `sim`.
    pub fn observe(&mut self, sim: &Simulation, rec: &StepRecord) {
        let p = &sim.particles;
        let pb = self.bottom.iter().map(|&i| p.pressure[i]).sum::<f64>() / self.bottom.len() as f64;
        self.history.push((rec.time, pb / self.rho_g_h));
        self.kinetic.push((rec.time, rec.kinetic_energy));
        if rec.time >= 0.5 * self.end {
            let depth = self.depth;
            self.rise = p
                .fluid_indices()
                .map(|i| p.pos[i].y - depth)
                .fold(self.rise, f64::max);
        }
        // The run stops after the first step reaching the end time.
        if sim.time() >= self.end {
            let profile = (0..p.len())
                .filter(|&i| p.kind[i] != Kind::Dummy && p.pos[i].y < self.depth + 1e-9)
                .map(|i| (self.depth - p.pos[i].y, p.pressure[i] / self.rho_g_h))
                .collect();
            self.last = Some((p.count(Kind::Fluid), profile));
            self.end_surface = self.mean_surface(p);
        }
    }
}

impl StillRecorder {
    /// Mean over the lattice columns of the middle half of the tank of the
    /// interpolated surface's elevation above its level at rest, m (NaN
    /// where a column is dry).
    fn mean_surface(&self, p: &mps_core::Particles) -> f64 {
        let l0 = self.spacing;
        let body = mps_cases::probe::main_body(p, l0);
        let phi = mps_cases::probe::FluidFraction::new(p, &body, l0);
        let columns = (self.width / l0).round() as i64;
        let eta: Vec<f64> = (0..=columns)
            .map(|i| i as f64 * l0)
            .filter(|x| (x - 0.5 * self.width).abs() <= 0.25 * self.width)
            .map(|x| phi.surface_at(x).map_or(f64::NAN, |y| y - self.rest_level))
            .collect();
        eta.iter().sum::<f64>() / eta.len() as f64
    }
}

/// Runs still water at h/l0 = `per_depth` to `end` s with scene overrides
/// `extra` as the suite's run `label`.
pub fn still_water(
    suite: &mut Suite,
    label: &str,
    per_depth: f64,
    end: f64,
    extra: &[&str],
) -> anyhow::Result<StillFigures> {
    let spacing = 0.5 / per_depth;
    let mut ov = vec![
        format!("numerics.particle_spacing={spacing}"),
        format!("numerics.end_time={end}"),
        // The page plots the CSV series, not the particles.
        "output.snapshot_interval=0".to_string(),
    ];
    ov.extend(extra.iter().map(|e| e.to_string()));
    let scene = Scene::from_toml_str_with(scenes::STILL, &ov, None)?;
    let depth = scene.fluid.depth;
    let width = scene.domain.width;
    let (particles, cfg) = scene.build()?;
    let rho_g_h = cfg.density * cfg.gravity * depth;
    let bottom: Vec<usize> = (0..particles.len())
        .filter(|&i| {
            particles.kind[i] == Kind::Wall
                && particles.pos[i].y.abs() < 1e-9
                && (particles.pos[i].x - 0.5 * width).abs() < 0.25 * width
        })
        .collect();
    anyhow::ensure!(
        !bottom.is_empty(),
        "no bed wall particles in the middle of the tank"
    );
    let fluid0 = particles.count(Kind::Fluid);
    let n = particles.len();
    let mut recorder = StillRecorder {
        bottom,
        rho_g_h,
        depth,
        width,
        spacing,
        rest_level: scene.still_level() + 0.5 * spacing,
        end,
        history: Vec::new(),
        kinetic: Vec::new(),
        rise: 0.0,
        last: None,
        end_surface: f64::NAN,
    };
    let o = suite.run_observed(label, scenes::STILL, &ov, &mut |sim, rec| {
        recorder.observe(sim, rec)
    })?;
    let steps = o.completed()?.summary.steps;
    let StillRecorder {
        history,
        kinetic,
        rise,
        last,
        end_surface,
        ..
    } = recorder;
    let (fluid_end, profile) = last.context("the run ended before its end time")?;
    let window: Vec<f64> = history
        .iter()
        .filter(|(t, _)| *t >= 0.5 * end)
        .map(|x| x.1)
        .collect();
    let (mean, std) = mean_and_std(&window);
    Ok(StillFigures {
        bottom_ratio: mean,
        noise: std,
        kinetic_quarters: quarters(&kinetic, end),
        surface_rise: rise / spacing,
        mean_surface: end_surface / spacing,
        fluid: (fluid0, fluid_end),
        cost: (steps, o.wall_s, n),
        history,
        kinetic,
        profile,
    })
}

/// What the page explains about the spurious kinetic energy and the exact
/// projection (measured once, see the tests it names).
const NOTES: &str = "\n**Kinetic energy, approximate projection (docs/method.md §3):** the spurious currents live in the top rows of \
    particles. Free-surface particles get only about half of the support of a full neighbourhood from the MPS \
    gradient, and the second row is flagged as surface too (n = 0.947 n0 < β n0 with the quartic spline at \
    r_e = 3.1 l0), so a lattice at rest is not at rest: in its first step the top rows fall, an rms spurious \
    acceleration of 2.8 m/s² over the fluid (test `a_lattice_of_still_water_is_held_up_by_the_exact_projection`). \
    The top row then sinks 0.2–0.35 l0 and loses particles to the second row, and particles that cross the \
    surface threshold switch between p = 0 and a solved pressure. Measured on 4 s runs: the \
    energy grows with the length of the free surface, does not change when Δt is halved, and keeps growing \
    with each variant tried — β = 0.9, r_e = 2.1 l0, the corrected gradient, Fickian particle shifting, \
    collision at 0.8 l0, ν_t up to 0.01 m²/s with the mixed source.\n\n\
    **Exact projection (docs/method.md §4):** the PPE is GᵀG p = b with G = −Dᵀ the adjoint of the MPS divergence (corrected by \
    the moment matrix so that it is exact for linear velocity fields at the surface), so the correction is an \
    orthogonal projection and never adds kinetic energy (tests `symmetric_gradient_is_the_negative_adjoint_of_the_\
    divergence`, `exact_projection_removes_the_divergence_and_never_adds_energy`, \
    `exact_projection_divergence_is_exact_for_linear_fields_at_the_surface`). No fluid particle is flagged as \
    surface: in G a missing neighbour acts as one at −p_i, which puts p = 0 about half a spacing above the top \
    row: a straight-line fit of the fluid pressure (h/l0 = 20, t = 4 s) has p = 0 at h + 0.41 l0 and a slope \
    1.2 % above ρ g. The bed's wall row reads 4.4 % below that line (its pressures are fitted to the fluid's \
    gradients, not extrapolated), hence the −1.2 % above. A lattice at rest starts with 0.49 m/s² of spurious acceleration instead of 2.8, what the stabilisation ε K \
    (which keeps the alternating null modes of G from growing) leaves. Measured on the other scenes with the \
    same settings (the exact projection alone: the default with `--set 'numerics.shifting={kind=\"none\"}' \
    --set numerics.initial_projection=false` and the paper's start of the wave; measured before the \
    consistent scheme became the default; one thread, the machine not quiet, so the cost ratios are \
    rough):\n\n\
    | scene | paper's (approximate, docs/method.md §3.3 source) | exact projection |\n\
    |---|---|---|\n\
    | solitary channel, H/h = 0.4: crest at t = 1 s (theory x = 5.12 m, H = 0.2 m) | x = 4.939 m, H = 0.190 m | x = 5.081 m, H = 0.187 m |\n\
    | solitary channel: total energy change over 1 s | +47 J/m (−34 to +47 on the way) | −20 J/m (−22 in the first step) |\n\
    | run-up, H/h = 0.3: R/h | 0.615 | 0.605 |\n\
    | run-up: total energy change over 1.8 s | +9 J/m (−19 to +55 on the way) | −29 J/m (−22 in the first step) |\n\
    | dam break (0.0073 m): surge front at t = 0.2 s | 0.422 m | 0.407 m |\n\
    | wall time per step, exact / paper's | 1 | 1.6× (channel), 2.1× (run-up), 2.8× (dam break) |\n\n\
    The first step of the exact projection removes the part of the initial solitary-wave velocity field that \
    is not discretely divergence-free (12 % of its kinetic energy in the run-up tank); after that the energy \
    changes little. It costs 1.6–2.8 times as much per step in these scenes (about 4 times in still \
    water, reports/performance.md). With shifting and the solitary wave's initial state of docs/method.md \
    §6 it is the solver's default (§7.7).\n\n";

/// The figures of the still-water page.
#[derive(Debug, Clone)]
pub struct StillResult {
    /// h / l0.
    pub per_depth: f64,
    /// End time, s.
    pub end: f64,
    /// (variant name, figures) in the order of [`VARIANTS`].
    pub figures: Vec<(&'static str, StillFigures)>,
}

/// Runs every variant of [`VARIANTS`].
pub fn compute(suite: &mut Suite) -> anyhow::Result<StillResult> {
    let (per_depth, end) = (suite.profile.still_per_depth, suite.profile.still_end);
    let mut figures = Vec::new();
    for (name, tag, extra) in VARIANTS {
        (suite.log)(&format!(
            "[{}] still water h/l0 = {per_depth}, {end} s, {name}",
            suite.profile.name
        ));
        let label = format!("still_{tag}");
        figures.push((name, still_water(suite, &label, per_depth, end, extra)?));
    }
    Ok(StillResult {
        per_depth,
        end,
        figures,
    })
}

/// Writes `still_water.md` and its plots; adds the headlines.
pub fn render(r: &StillResult, suite: &Suite, h: &mut Headlines) -> anyhow::Result<PageSummary> {
    let (per_depth, end) = (r.per_depth, r.end);
    let mut page = String::from("# Still water\n\n");
    page.push_str(&format!(
        "**Compared:** pressure against depth with the hydrostatic ρ g z; the bottom pressure (mean over the bed's wall \
         particles in the middle half of the tank) against ρ g h, averaged over the second half of the run; its noise \
         (standard deviation over that window, relative to ρ g h), which is what users of particle codes complain about \
         most; and the kinetic energy of the spurious currents, which should decay in still water. Three schemes \
         are compared: the paper's (the approximate projection with the number-density source of docs/method.md §3.3), the \
         approximate projection with the mixed source of Tanaka & Masunaga (2010) with γ = 0.2, and the solver's default, the \
         consistent scheme of docs/method.md §7.7 (the exact projection of §4 with that mixed source, ε = 0.05, and advective \
         shifting, §3.8).\n\n\
         **Settings:** tank 1.0 m, h = 0.5 m, h/l0 = {per_depth}, end time {end} s, inviscid (ν = 0), quartic spline \
         r_e = 3.1 l0, Courant 0.1 (Δt_max from sqrt(g h)), collision 0.5 l0.\n\n"
    ));
    page.push_str(&figures_table(&r.figures));
    page.push_str(NOTES);
    plot_still(r, suite)?;
    page.push_str("![pressure against depth](still_water_profile.png)\n\n![bottom pressure](still_water_history.png)\n\n![kinetic energy](still_water_energy.png)\n");
    crate::report::write_page(&suite.page("still_water.md"), &page)?;
    let mut lines = Vec::new();
    for (k, (name, f)) in r.figures.iter().enumerate() {
        let tag = VARIANTS[k].1;
        h.num(
            &format!("still.{tag}.bottom_pressure_ratio"),
            f.bottom_ratio,
            4,
        );
        h.num(&format!("still.{tag}.noise"), f.noise, 2);
        h.num(&format!("still.{tag}.kinetic_q3"), f.kinetic_quarters[2], 2);
        h.num(&format!("still.{tag}.kinetic_q4"), f.kinetic_quarters[3], 2);
        h.text(
            &format!("still.{tag}.fluid_kept"),
            format!("{}/{}", f.fluid.1, f.fluid.0),
        );
        let decays = f.kinetic_quarters[3] < f.kinetic_quarters[2];
        lines.push(format!(
            "{name}: bottom pressure {} of ρ g h (error {}), noise {} of ρ g h; kinetic energy {} ({} → {} J/m); {} of {} particles kept.",
            sig(f.bottom_ratio, 4),
            pct(f.bottom_ratio - 1.0, 2),
            pct(f.noise, 1).trim_start_matches('+'),
            if decays { "decays" } else { "does not decay" },
            sig(f.kinetic_quarters[2], 3),
            sig(f.kinetic_quarters[3], 3),
            f.fluid.1,
            f.fluid.0
        ));
    }
    Ok(PageSummary {
        file: "still_water.md",
        title: "Still water",
        lines,
    })
}

/// The table of figures, one column per variant (Markdown).
fn figures_table(figures: &[(&str, StillFigures)]) -> String {
    let mut header = vec!["figure"];
    header.extend(VARIANTS.iter().map(|v| v.0));
    let mut t = Table::new(&header);
    let row = |t: &mut Table, name: &str, f: &dyn Fn(&StillFigures) -> String| {
        let mut cells = vec![name.to_string()];
        cells.extend(figures.iter().map(|x| f(&x.1)));
        t.row(&cells);
    };
    row(
        &mut t,
        "bottom pressure / ρ g h (mean, second half)",
        &|f| sig(f.bottom_ratio, 4),
    );
    row(&mut t, "bottom-pressure error", &|f| {
        pct(f.bottom_ratio - 1.0, 2)
    });
    row(&mut t, "bottom-pressure noise (std / ρ g h)", &|f| {
        pct(f.noise, 2).trim_start_matches('+').to_string()
    });
    row(
        &mut t,
        "largest rise of a fluid particle above h (second half)",
        &|f| format!("{} l0", sig(f.surface_rise, 2)),
    );
    row(
        &mut t,
        "mean elevation of the interpolated surface at the end (middle half of the tank; 0 at rest)",
        &|f| format!("{:+.3} l0", f.mean_surface),
    );
    row(&mut t, "fluid particles, start → end", &|f| {
        format!("{} → {}", f.fluid.0, f.fluid.1)
    });
    row(
        &mut t,
        "kinetic energy, mean of 3rd → 4th quarter (J/m)",
        &|f| {
            format!(
                "{} → {}",
                sig(f.kinetic_quarters[2], 3),
                sig(f.kinetic_quarters[3], 3)
            )
        },
    );
    row(&mut t, "steps, particles, wall time", &|f| {
        format!("{}, {}, {} s", f.cost.0, f.cost.2, sig(f.cost.1, 3))
    });
    t.render()
}

/// The profile, bottom-pressure and kinetic-energy plots.
fn plot_still(r: &StillResult, suite: &Suite) -> anyhow::Result<()> {
    let f = &r.figures[0].1;
    plot::line_chart(
        &suite.page("still_water_profile.png"),
        "Still water: pressure against depth at the end (paper's scheme)",
        "depth below the still-water level (m)",
        "p / (ρ g h)",
        &[
            Series::points("MPS (fluid and wall particles)", f.profile.clone()),
            Series::line("hydrostatic ρ g z", vec![(0.0, 0.0), (0.5, 1.0)]),
        ],
        Axes::linear().with_legend(LegendPosition::UpperLeft),
    )?;
    plot::line_chart(
        &suite.page("still_water_history.png"),
        "Still water: bottom pressure",
        "t (s)",
        "p_bottom / (ρ g h)",
        &r.figures
            .iter()
            .map(|(name, f)| Series::line(*name, f.history.clone()))
            .chain([Series::line("ρ g h", vec![(0.0, 1.0), (r.end, 1.0)])])
            .collect::<Vec<_>>(),
        Axes::linear(),
    )?;
    plot::line_chart(
        &suite.page("still_water_energy.png"),
        "Still water: kinetic energy of the spurious currents",
        "t (s)",
        "kinetic energy (J/m)",
        &r.figures
            .iter()
            .map(|(name, f)| Series::line(*name, f.kinetic.clone()))
            .collect::<Vec<_>>(),
        Axes::linear(),
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_std_of_known_values() {
        assert_eq!(mean_and_std(&[1.0, 3.0, 1.0, 3.0]), (2.0, 1.0));
    }

    #[test]
    fn window_mean_is_half_open_and_zero_when_empty() {
        let s = [(0.0, 1.0), (1.0, 2.0), (2.0, 4.0), (3.0, 8.0)];
        assert_eq!(window_mean(&s, 1.0, 3.0), 3.0);
        assert_eq!(window_mean(&s, 5.0, 6.0), 0.0);
    }
}
