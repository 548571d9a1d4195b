//! The solitary wave in the long channel (`docs/method.md` §7.6): crest
//! height against distance travelled (height loss per wavelength), the
//! celerity from the gauges' arrival times and from the crest tracker, and
//! their round-off spread over [`SOLVER_VARIANTS`] (§9).
//!
//! [`compute`] runs the channel and its variants; [`section`] writes the
//! part of `solitary.md` and its plot.

use super::solitary::{crest_track, fitted_celerity_over, Wave, CREST, FIT};
use super::{scenes, Headlines, Outcome, Profile, RunSpec, Suite, SOLVER_VARIANTS};
use crate::metrics::polyfit;
use crate::plot::{self, Axes, LegendPosition, Series};
use crate::report::{pct, sig, Table};
use mps_cases::run::ProbeRecord;
use mps_cases::scene::TAIL_FRACTION;
use mps_cases::Scene;

/// The gauge probe of `solitary_long.toml`.
pub const GAUGES: &str = "gauges";
/// Start of the fits (crest height and crest-track celerity), s: after the
/// first adjustment of the initial condition, as [`super::solitary::FIT_WINDOW`].
pub const FIT_START: f64 = 0.2;

/// What one run of the long channel gave.
#[derive(Debug, Clone, PartialEq)]
pub struct LongRun {
    /// Crest (t, x, height) at the crest probe's times.
    pub track: Vec<(f64, f64, f64)>,
    /// Crest (distance travelled x − x0, height) at every sampled step from [`FIT_START`].
    pub heights: Vec<(f64, f64)>,
    /// Crest at the end of the run: (t, x, height).
    pub last: (f64, f64, f64),
    /// (gauge x, highest η, time of the highest η) of every gauge.
    pub gauges: Vec<(f64, f64, f64)>,
    /// Least-squares slope of gauge x against arrival time, m/s.
    pub gauge_celerity: f64,
    /// Least-squares slope of the crest track x(t) from [`FIT_START`] to the end, m/s.
    pub crest_celerity: f64,
    /// Least-squares slope of crest height against distance travelled,
    /// times the wavelength, over H: the height lost per wavelength
    /// (negative: a loss), a fraction of H.
    pub height_change_per_wavelength: f64,
    /// The sech² fit's height A (docs/method.md §8.5) against distance
    /// travelled x0 − x0(0), at every sampled step from [`FIT_START`].
    pub fit_heights: Vec<(f64, f64)>,
    /// The same line through [`LongRun::fit_heights`]: the fitted height
    /// lost per wavelength, a fraction of H (None without a fit).
    pub fit_height_change_per_wavelength: Option<f64>,
}

/// The figures of the long channel.
#[derive(Debug, Clone, PartialEq)]
pub struct LongChannelResult {
    /// Particle spacing, m.
    pub spacing: f64,
    /// The wave.
    pub wave: Wave,
    /// The wavelength 2 d, d the distance at which η falls to 1 % of H, m.
    pub wavelength: f64,
    /// The default run, or why it gave nothing.
    pub run: Result<LongRun, String>,
    /// The runs with the first `Profile::long_channel_variants` of
    /// [`SOLVER_VARIANTS`]: (variant name, run or why it gave nothing).
    pub variants: Vec<(&'static str, Result<LongRun, String>)>,
}

/// Spread (max − min) of one figure over the default run and the variants,
/// if all of them gave it.
fn spread_of(r: &LongChannelResult, figure: impl Fn(&LongRun) -> f64) -> Option<f64> {
    let runs = std::iter::once(&r.run).chain(r.variants.iter().map(|v| &v.1));
    let row: Vec<Option<f64>> = runs.map(|x| x.as_ref().ok().map(&figure)).collect();
    crate::metrics::spread(&row)
}

impl LongChannelResult {
    /// Spreads over the ensemble: (end crest height / H, end crest x in m,
    /// gauge celerity / c), if every member completed.
    pub fn spreads(&self) -> Option<(f64, f64, f64)> {
        if self.variants.is_empty() {
            return None;
        }
        let (hh, c) = (self.wave.height, self.wave.celerity);
        Some((
            spread_of(self, |r| r.last.2 / hh)?,
            spread_of(self, |r| r.last.1)?,
            spread_of(self, |r| r.gauge_celerity / c)?,
        ))
    }
}

/// The figures of a completed long-channel run.
pub fn long_run(o: &Outcome, wave: &Wave, wavelength: f64) -> anyhow::Result<LongRun> {
    let out = o.completed()?;
    let Some(ProbeRecord::Gauge { maxima, .. }) = out.probe(GAUGES) else {
        anyhow::bail!("run `{}` has no gauge probe `{GAUGES}`", o.label);
    };
    let Some(ProbeRecord::Crest { samples, .. }) = out.probe(CREST) else {
        anyhow::bail!("run `{}` has no crest probe `{CREST}`", o.label);
    };
    let gauges: Vec<(f64, f64, f64)> = maxima
        .iter()
        .map(|g| (g.x, g.max_eta, g.time_of_max))
        .collect();
    let (ts, xs): (Vec<f64>, Vec<f64>) = gauges.iter().map(|g| (g.2, g.0)).unzip();
    let gauge_celerity = polyfit(&ts, &xs, 1)?[1];
    let end = samples.last().map_or(0.0, |c| c.time);
    let crest_celerity = fitted_celerity_over(o, CREST, (FIT_START, end))?;
    let heights: Vec<(f64, f64)> = samples
        .iter()
        .filter(|c| c.time >= FIT_START && c.x.is_finite() && c.height.is_finite())
        .map(|c| (c.x - wave.x0, c.height))
        .collect();
    let (ds, hs): (Vec<f64>, Vec<f64>) = heights.iter().copied().unzip();
    let slope = polyfit(&ds, &hs, 1)?[1];
    let last = samples
        .last()
        .map(|c| (c.time, c.x, c.height))
        .ok_or_else(|| anyhow::anyhow!("run `{}` recorded no crest", o.label))?;
    let fit_heights: Vec<(f64, f64)> = match out.probe(FIT) {
        Some(ProbeRecord::WaveFit { samples, .. }) => samples
            .iter()
            .filter(|w| w.time >= FIT_START)
            .map(|w| (w.x - wave.x0, w.height))
            .collect(),
        _ => vec![],
    };
    let (fd, fh): (Vec<f64>, Vec<f64>) = fit_heights.iter().copied().unzip();
    let fit_slope = polyfit(&fd, &fh, 1).ok().map(|c| c[1]);
    Ok(LongRun {
        track: crest_track(o)?,
        heights,
        last,
        gauges,
        gauge_celerity,
        crest_celerity,
        height_change_per_wavelength: slope * wavelength / wave.height,
        fit_height_change_per_wavelength: fit_slope.map(|s| s * wavelength / wave.height),
        fit_heights,
    })
}

/// The long channel's runs: the run, then one per solver variant repeated.
pub fn plan(profile: &Profile) -> Vec<RunSpec> {
    let ov = vec![format!(
        "numerics.particle_spacing={}",
        profile.long_channel_spacing
    )];
    let run = RunSpec::new("channel_long", scenes::CHANNEL_LONG, ov);
    let variants = SOLVER_VARIANTS
        .iter()
        .take(profile.long_channel_variants)
        .map(|(_, tag, set)| run.with_solver_variant(tag, set));
    std::iter::once(run.clone()).chain(variants).collect()
}

/// Runs the long channel and its solver variants.
pub fn compute(suite: &mut Suite) -> anyhow::Result<LongChannelResult> {
    let spacing = suite.profile.long_channel_spacing;
    let specs = plan(&suite.profile);
    let scene = Scene::from_toml_str_with(specs[0].base, &specs[0].overrides, None)?;
    let wave = Wave::of(&scene)?;
    let wavelength = 2.0 * wave.at(0.0).tail_distance(TAIL_FRACTION);
    let one = |suite: &mut Suite, spec: &RunSpec| -> anyhow::Result<_> {
        let o = suite.run_spec(spec)?;
        Ok(long_run(&o, &wave, wavelength).map_err(|e| e.to_string()))
    };
    let run = one(suite, &specs[0])?;
    let mut variants = Vec::new();
    for ((name, ..), spec) in SOLVER_VARIANTS.iter().zip(&specs[1..]) {
        variants.push((*name, one(suite, spec)?));
    }
    Ok(LongChannelResult {
        spacing,
        wave,
        wavelength,
        run,
        variants,
    })
}

/// The long-channel section of `solitary.md` and its index lines; writes
/// `solitary_long_height.png` and adds the headlines.
pub fn section(
    r: &LongChannelResult,
    suite: &Suite,
    h: &mut Headlines,
) -> anyhow::Result<(String, Vec<String>)> {
    let w = &r.wave;
    let mut page = format!(
        "## The long channel (docs/method.md §7.6)\n\n\
         `solitary_long.toml`: h = {} m, H = {} m, the crest at x0 = {} m with the whole wave inside (η ≤ 1 % of H at both walls), spacing {} m \
         (h/l0 = {}), inviscid. Wavelength 2 d = {} m (d: the distance at which η falls to 1 % of H). Gauges at fixed x read η(t) from the \
         interpolated surface; the time of each gauge's highest water is the crest's arrival (docs/method.md §8).\n\n",
        w.depth,
        w.height,
        w.x0,
        sig(r.spacing, 3),
        sig(w.depth / r.spacing, 3),
        sig(r.wavelength, 4),
    );
    let mut lines = Vec::new();
    let run = match &r.run {
        Ok(run) => run,
        Err(e) => {
            page.push_str(&format!("The run gave nothing: {e}\n\n"));
            lines.push(format!("Long channel: no figures ({e})."));
            return Ok((page, lines));
        }
    };
    let c = w.celerity;
    let mut t = Table::new(&[
        "t (s)",
        "crest x (m)",
        "distance travelled (m)",
        "wavelengths",
        "crest height (m)",
        "height / H",
    ]);
    for &(time, x, height) in run.track.iter().chain(std::iter::once(&run.last)) {
        t.row(&[
            sig(time, 3),
            sig(x, 4),
            sig(x - w.x0, 3),
            sig((x - w.x0) / r.wavelength, 2),
            sig(height, 3),
            sig(height / w.height, 3),
        ]);
    }
    page.push_str("### Crest height against distance travelled\n\n");
    page.push_str(&t.render());
    page.push_str(&format!(
        "\nLeast-squares line through the crest height against distance travelled (every sampled step from t = {FIT_START} s): \
         **{} of H per wavelength** (negative: a loss; theory 0). The same line through the height A of the sech² wave fitted \
         to the whole surface (docs/method.md §8.5), which does not read the surface's column noise at the crest: {}.\n\n",
        pct(run.height_change_per_wavelength, 2),
        run.fit_height_change_per_wavelength
            .map_or("no fit".to_string(), |v| format!("**{} of H per wavelength**", pct(v, 2)))
    ));
    let file = "solitary_long_height.png";
    let per_h = |pts: Vec<(f64, f64)>| -> Vec<(f64, f64)> {
        pts.into_iter().map(|(d, y)| (d, y / w.height)).collect()
    };
    plot::line_chart(
        &suite.page(file),
        "Crest height in the long channel",
        "distance travelled (m)",
        "crest height / H",
        &[
            Series::points(
                "crest tracker, every sampled step",
                per_h(run.heights.clone()),
            ),
            Series::points("sech² fit's A", per_h(run.fit_heights.clone())),
            Series::points(
                "gauges: highest η",
                per_h(run.gauges.iter().map(|g| (g.0 - w.x0, g.1)).collect()),
            ),
        ],
        Axes::linear()
            .with_y_range(0.0, 1.3)
            .with_legend(LegendPosition::LowerLeft),
    )?;
    page.push_str(&format!("![crest height against distance]({file})\n\n"));
    let mut gt = Table::new(&[
        "gauge x (m)",
        "highest η (m)",
        "arrival t (s)",
        "nominal (x − x0) / c (s)",
    ]);
    for &(x, eta, time) in &run.gauges {
        gt.row(&[sig(x, 3), sig(eta, 3), sig(time, 4), sig((x - w.x0) / c, 4)]);
    }
    page.push_str("### Celerity from the gauges\n\n");
    page.push_str(&gt.render());
    page.push_str(&format!(
        "\nLeast-squares slope of gauge x against arrival time: **{} m/s**, {} from c = sqrt(g (h + H)) = {} m/s; \
         the crest tracker's line x(t) from t = {FIT_START} s to the end: {} m/s ({}).\n\n",
        sig(run.gauge_celerity, 4),
        pct(run.gauge_celerity / c - 1.0, 2),
        sig(c, 4),
        sig(run.crest_celerity, 4),
        pct(run.crest_celerity / c - 1.0, 2),
    ));
    h.num(
        "solitary.long.gauge_celerity_error",
        run.gauge_celerity / c - 1.0,
        3,
    );
    h.num(
        "solitary.long.crest_celerity_error",
        run.crest_celerity / c - 1.0,
        3,
    );
    h.num(
        "solitary.long.height_change_per_wavelength",
        run.height_change_per_wavelength,
        3,
    );
    if let Some(v) = run.fit_height_change_per_wavelength {
        h.num("solitary.long.fit_height_change_per_wavelength", v, 3);
    }
    lines.push(format!(
        "Long channel ({} wavelengths): celerity from the gauges {} from sqrt(g (h + H)) (crest tracker {}); crest height {} of H per wavelength (sech² fit: {}).",
        sig((run.last.1 - w.x0) / r.wavelength, 2),
        pct(run.gauge_celerity / c - 1.0, 2),
        pct(run.crest_celerity / c - 1.0, 2),
        pct(run.height_change_per_wavelength, 2),
        run.fit_height_change_per_wavelength
            .map_or("none".to_string(), |v| pct(v, 2)),
    ));
    page.push_str(&ensemble_section(r, h, &mut lines));
    Ok((page, lines))
}

/// The round-off table of the long channel; adds the spread headlines and line.
fn ensemble_section(r: &LongChannelResult, h: &mut Headlines, lines: &mut Vec<String>) -> String {
    if r.variants.is_empty() {
        return String::new();
    }
    let (hh, c) = (r.wave.height, r.wave.celerity);
    let mut t = Table::new(&[
        "PPE solver",
        "end t (s)",
        "end crest x (m)",
        "end crest height / H",
        "gauge celerity (m/s)",
    ]);
    let members = std::iter::once(("AMG-PCG, 1e-8 (default)", &r.run))
        .chain(r.variants.iter().map(|(n, run)| (*n, run)));
    for (name, run) in members {
        match run {
            Ok(run) => t.row(&[
                name.to_string(),
                sig(run.last.0, 4),
                sig(run.last.1, 4),
                sig(run.last.2 / hh, 3),
                sig(run.gauge_celerity, 4),
            ]),
            Err(e) => t.row(&[name, "—", "—", "—", &format!("stopped: {e}")]),
        }
    }
    let mut page = format!(
        "### Round-off error bar\n\nThe same channel with the PPE solved differently, each to a relative residual of 1e-8 or tighter \
         (the variants of the run-up page, docs/method.md §9).\n\n{}\n",
        t.render()
    );
    match r.spreads() {
        Some((height, x, celerity)) => {
            h.num("solitary.long.spread.end_crest_height", height, 2);
            h.num("solitary.long.spread.end_crest_x_m", x, 2);
            h.num("solitary.long.spread.gauge_celerity", celerity, 2);
            page.push_str(&format!(
                "Spread (max − min) over {} runs: end crest height {} of H, end crest position {} m ({} l0), gauge celerity {} of c ({} m/s).\n\n",
                r.variants.len() + 1,
                pct(height, 1).trim_start_matches('+'),
                sig(x, 2),
                sig(x / r.spacing, 2),
                pct(celerity, 2).trim_start_matches('+'),
                sig(celerity * c, 2),
            ));
            lines.push(format!(
                "Long channel round-off spread ({} runs): end crest height {} of H, end crest position {} m, gauge celerity {} of c.",
                r.variants.len() + 1,
                pct(height, 1).trim_start_matches('+'),
                sig(x, 2),
                pct(celerity, 2).trim_start_matches('+'),
            ));
        }
        None => page.push_str("No spread: a run of the ensemble gave no figures.\n\n"),
    }
    page
}

#[cfg(test)]
mod tests {
    use super::*;

    fn result(members: [Option<(f64, f64, f64)>; 3]) -> LongChannelResult {
        let run = |m: Option<(f64, f64, f64)>| {
            m.map(|(height, x, celerity)| LongRun {
                track: vec![],
                heights: vec![],
                last: (4.4, x, height),
                gauges: vec![],
                gauge_celerity: celerity,
                crest_celerity: celerity,
                height_change_per_wavelength: 0.0,
                fit_heights: vec![],
                fit_height_change_per_wavelength: None,
            })
            .ok_or_else(|| "stopped".to_string())
        };
        LongChannelResult {
            spacing: 0.05,
            wave: Wave {
                depth: 0.5,
                height: 0.2,
                x0: 2.75,
                celerity: 2.5,
                profile: mps_cases::scene::SolitaryProfile::FirstOrder,
                channel: 17.5,
            },
            wavelength: 5.0,
            run: run(members[0]),
            variants: vec![("a", run(members[1])), ("b", run(members[2]))],
        }
    }

    #[test]
    fn spreads_are_max_minus_min_relative_to_h_and_c() {
        let r = result([
            Some((0.2, 14.0, 2.5)),
            Some((0.18, 14.25, 2.25)),
            Some((0.19, 13.75, 2.5)),
        ]);
        let (height, x, celerity) = r.spreads().unwrap();
        assert!((height - 0.1).abs() < 1e-12, "{height}");
        assert_eq!(x, 0.5);
        assert!((celerity - 0.1).abs() < 1e-12, "{celerity}");
    }

    #[test]
    fn no_spread_when_a_member_stopped() {
        let r = result([Some((0.2, 14.0, 2.5)), None, Some((0.19, 13.75, 2.5))]);
        assert_eq!(r.spreads(), None);
    }
}
