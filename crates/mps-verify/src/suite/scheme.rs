//! The consistent scheme (`docs/method.md` §3.8, §4, §6): the paper's
//! approximate projection, the exact projection, and the exact projection
//! with every ingredient of a consistent scheme, in still water and in the
//! solitary-wave channel at three spacings (observed order, Richardson
//! estimate, GCI), and each ingredient taken out in turn (the ablation).
//!
//! [`compute`] runs the study and returns a [`SchemeResult`]; [`render`]
//! writes `scheme.md` from it.

use super::convergence::{estimate, estimate_cells};
use super::still::{shallow_spec, shallow_water, still_water, ShallowFigures, StillFigures};
use super::{scenes, solitary, Headlines, Outcome, PageSummary, Profile, RunSpec, Suite};
use crate::report::{pct, sig, Table};
use mps_cases::Scene;

/// The paper's solver settings (docs/method.md §3.3), as scene overrides:
/// the approximate projection, the number-density source, negative
/// pressures clamped, no shifting, no initial projection
/// (`Method::with_paper_scheme`).
pub const PAPER_SOLVER: [&str; 3] = [
    "numerics.ppe={source={kind=\"number_density\"},projection={kind=\"approximate\"},clamp_negative=true}",
    "numerics.shifting={kind=\"none\"}",
    "numerics.initial_projection=false",
];

/// The paper's start of a solitary wave (docs/method.md §6): the
/// first-order wave on the lattice with the paper's velocity.
pub const PAPER_START: [&str; 3] = [
    "fluid.initial.velocity=\"paper\"",
    "fluid.initial.profile=\"first_order\"",
    "fluid.initial.columns=\"lattice\"",
];

/// The paper's scheme and start, as overrides of a solitary-wave scene.
pub fn paper() -> Vec<String> {
    PAPER_SOLVER
        .iter()
        .chain(&PAPER_START)
        .map(|s| s.to_string())
        .collect()
}

/// The ingredients the consistent scheme, the solver's default, adds to
/// the exact projection: (name, the override that takes it out). Taking
/// one out is a row of the ablation.
pub const INGREDIENTS: [(&str, &str); 6] = [
    (
        "advective shifting (§3.8)",
        "numerics.shifting={kind=\"none\"}",
    ),
    (
        "relaxation of the density reference (§4.4)",
        "numerics.ppe.projection={kind=\"exact\",reference_relaxation=0.0}",
    ),
    (
        "initial projection (§6)",
        "numerics.initial_projection=false",
    ),
    (
        "stretched columns (§6)",
        "fluid.initial.columns=\"lattice\"",
    ),
    (
        "Serre's wave profile (§6)",
        "fluid.initial.profile=\"first_order\"",
    ),
    (
        "divergence-free velocity (§6)",
        "fluid.initial.velocity=\"paper\"",
    ),
];

/// The consistent scheme's overrides: none, it is the solver's default.
pub fn consistent() -> Vec<String> {
    Vec::new()
}

/// The schemes compared: (tag, title, overrides).
pub fn schemes() -> Vec<(&'static str, &'static str, Vec<String>)> {
    let exact: Vec<String> = INGREDIENTS.iter().map(|(_, o)| o.to_string()).collect();
    vec![
        (
            "paper",
            "approximate projection, number-density source (the paper's)",
            paper(),
        ),
        (
            "exact",
            "exact projection, mixed source γ = 0.2, without the other ingredients",
            exact,
        ),
        (
            "consistent",
            "exact projection with every ingredient (the solver default)",
            consistent(),
        ),
    ]
}

/// Still-water overrides of a scheme: the initial-state ingredients do not
/// apply to water at rest (the scene has no solitary wave to fill).
fn still_overrides(overrides: &[String]) -> Vec<&str> {
    overrides
        .iter()
        .map(String::as_str)
        .filter(|o| !o.starts_with("fluid.initial."))
        .collect()
}

/// The channel figures of one run, from the sech² fit of the whole wave
/// (docs/method.md §8.5): the crest probe reads the surface's column noise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChannelFigures {
    /// Celerity of the fit's x0 over 0.2–1 s / theory − 1.
    pub celerity_error: f64,
    /// The fit's height A at t = 1 s / H − 1.
    pub height_error: f64,
    /// Wall time per particle-step, µs.
    pub cost_us: f64,
    /// The change of the fluid's area above the still level from the
    /// first profile to the last ([`solitary::TIMES`]), over the area of
    /// the wave the scene starts (2 H L of its sech², docs/method.md §6).
    pub area_change: Option<f64>,
}

/// One scheme at every spacing.
#[derive(Debug, Clone)]
pub struct SchemeRuns {
    /// Tag (headline key).
    pub tag: &'static str,
    /// Title.
    pub title: &'static str,
    /// Still water per spacing (None where not run or stopped).
    pub still: Vec<Option<StillFigures>>,
    /// Channel per spacing (None where the run stopped).
    pub channel: Vec<Option<ChannelFigures>>,
}

/// The figures of the page.
#[derive(Debug, Clone)]
pub struct SchemeResult {
    /// Depth over spacing, coarse to fine.
    pub per_depth: Vec<f64>,
    /// End time of the still-water runs, s.
    pub still_end: f64,
    /// Every scheme at every spacing.
    pub schemes: Vec<SchemeRuns>,
    /// The ablation at the middle spacing: (row of [`ablation_rows`], figures).
    pub ablation: Vec<(&'static str, Option<ChannelFigures>)>,
    /// The wide shallow still-water tank with the default scheme at the two
    /// finer spacings, or why a run gave no figures.
    pub shallow: Vec<Result<ShallowFigures, String>>,
}

/// Channel figures of a completed run.
fn channel_figures(o: &Outcome, scene: &Scene) -> Option<ChannelFigures> {
    let fit = solitary::FitFigures::of(o, scene).ok()?;
    let wave = solitary::Wave::of(scene).ok()?;
    let steps = o.particle_steps()?;
    let [first, .., last] = solitary::TIMES;
    let area = |t| solitary::area_above_still(o, scene, t).ok();
    let wave_area = 2.0 * wave.height * wave.at(0.0).length_scale();
    Some(ChannelFigures {
        celerity_error: fit.celerity / wave.celerity - 1.0,
        height_error: fit.height_error,
        cost_us: o.wall_s / steps * 1e6,
        area_change: area(last)
            .zip(area(first))
            .map(|(a1, a0)| (a1 - a0) / wave_area),
    })
}

/// The channel run `label` at h / l0 = `per_depth` with `overrides`.
fn channel_spec(label: String, per_depth: f64, overrides: &[String]) -> RunSpec {
    // The scene's own outputs, so that a run of the default scheme is the
    // convergence page's run at the same spacing (the suite runs it once).
    let mut ov = vec![format!("numerics.particle_spacing={}", 0.5 / per_depth)];
    ov.extend(overrides.iter().cloned());
    RunSpec::new(label, scenes::CHANNEL, ov)
}

/// The channel run of scheme `tag` at h / l0 = `n`.
fn scheme_channel_spec(tag: &str, n: f64, overrides: &[String]) -> RunSpec {
    channel_spec(format!("scheme_channel_{tag}_{n:.0}"), n, overrides)
}

/// The advective shifting coefficient the consistent scheme used before
/// measurement with Serre's start chose 0.1 (docs/method.md §3.8): one of
/// the ablation's changed settings.
const FORMER_SHIFTING: &str = "numerics.shifting={kind=\"advective\",coefficient=0.25}";

/// The density reference the consistent scheme used before measurement
/// chose the one that follows the shifts (docs/method.md §4.4): one of the
/// ablation's changed settings.
const FORMER_REFERENCE: &str =
    "numerics.ppe.projection={kind=\"exact\",density_reference=\"lattice\"}";

/// The ablation's rows, (name, overrides): the consistent scheme without
/// each of [`INGREDIENTS`] in turn, then with the former shifting
/// coefficient and the former density reference.
fn ablation_rows() -> Vec<(&'static str, Vec<String>)> {
    let mut rows: Vec<(&'static str, Vec<String>)> = INGREDIENTS
        .iter()
        .map(|(name, taken)| (*name, vec![taken.to_string()]))
        .collect();
    rows.push((
        "A = 0.25 instead of 0.1 in the advective shifting (§3.8)",
        vec![FORMER_SHIFTING.to_string()],
    ));
    rows.push((
        "density term measured from the lattice's n0, not the start's and the shifts' (§4.4)",
        vec![FORMER_REFERENCE.to_string()],
    ));
    rows
}

/// The ablation's channel runs at the middle spacing, in the order of
/// [`ablation_rows`].
fn ablation_specs(per_depth: &[f64]) -> Vec<RunSpec> {
    let n = per_depth[1];
    ablation_rows()
        .into_iter()
        .enumerate()
        .map(|(k, (_, ov))| channel_spec(format!("scheme_ablation_{k}_{n:.0}"), n, &ov))
        .collect()
}

/// The study's channel runs (its still-water runs are observed, so not
/// planned): every scheme at every spacing, then the ablation.
pub fn plan(p: &Profile) -> anyhow::Result<Vec<RunSpec>> {
    let per_depth = &p.scheme_per_depth;
    anyhow::ensure!(
        per_depth.len() == 3,
        "the scheme study needs three spacings"
    );
    let mut specs = Vec::new();
    for (tag, _, overrides) in schemes() {
        for &n in per_depth {
            specs.push(scheme_channel_spec(tag, n, &overrides));
        }
    }
    specs.extend(ablation_specs(per_depth));
    for &n in &per_depth[1..] {
        specs.push(shallow_spec(n, p.scheme_still_end)?);
    }
    Ok(specs)
}

fn channel_run(suite: &mut Suite, spec: &RunSpec) -> anyhow::Result<Option<ChannelFigures>> {
    let scene = Scene::from_toml_str_with(spec.base, &spec.overrides, None)?;
    let o = suite.run_spec(spec)?;
    Ok(if o.error.is_none() {
        channel_figures(&o, &scene)
    } else {
        None
    })
}

/// Runs the study.
pub fn compute(suite: &mut Suite) -> anyhow::Result<SchemeResult> {
    let per_depth = suite.profile.scheme_per_depth.clone();
    anyhow::ensure!(
        per_depth.len() == 3,
        "the scheme study needs three spacings"
    );
    let still_end = suite.profile.scheme_still_end;
    let mut out = Vec::new();
    for (tag, title, overrides) in schemes() {
        let (mut still, mut channel) = (Vec::new(), Vec::new());
        for (k, &n) in per_depth.iter().enumerate() {
            // The finest still water only for the consistent scheme: the
            // others' figures at two spacings already show what they do.
            let s = if k < 2 || tag == "consistent" {
                let label = format!("scheme_still_{tag}_{n:.0}");
                still_water(suite, &label, n, still_end, &still_overrides(&overrides)).ok()
            } else {
                None
            };
            still.push(s);
            channel.push(channel_run(
                suite,
                &scheme_channel_spec(tag, n, &overrides),
            )?);
        }
        out.push(SchemeRuns {
            tag,
            title,
            still,
            channel,
        });
    }
    let mut ablation = Vec::new();
    for ((name, _), spec) in ablation_rows().into_iter().zip(ablation_specs(&per_depth)) {
        ablation.push((name, channel_run(suite, &spec)?));
    }
    let mut shallow = Vec::new();
    for &n in &per_depth[1..] {
        shallow.push(shallow_water(suite, n, still_end).map_err(|e| format!("h/l0 = {n:.0}: {e}")));
    }
    Ok(SchemeResult {
        per_depth,
        still_end,
        schemes: out,
        ablation,
        shallow,
    })
}

/// The wide shallow tank's table; adds its headlines.
fn shallow_section(r: &SchemeResult, h: &mut Headlines) -> String {
    let mut page = format!(
        "\n### The wide shallow tank\n\n`still_water_shallow.toml`: 1.8 m long and 0.3 m deep (6 depths), the default scheme, \
         {} s. Read from the probes: the kinetic energy of each quarter against 10⁻⁴ ρ g h² W / 2, the bed pressure at mid-tank \
         (linear fit, second half), and the mean of the interpolated surface over the middle half at the end, from its level at rest.\n\n",
        r.still_end
    );
    let mut t = Table::new(&[
        "h/l0",
        "kinetic energy, 2nd quarter (J/m)",
        "3rd quarter",
        "4th quarter",
        "10⁻⁴ ρ g h² W / 2 (J/m)",
        "bed pressure / ρ g h",
        "mean surface elevation at the end (l0)",
        "µs per particle-step",
    ]);
    let mut failures = Vec::new();
    for f in &r.shallow {
        match f {
            Ok(f) => {
                let q = f.kinetic_quarters;
                t.row(&[
                    sig(f.per_depth, 3),
                    sig(q[1], 3),
                    sig(q[2], 3),
                    sig(q[3], 3),
                    sig(f.kinetic_bound, 3),
                    sig(f.bottom_ratio, 5),
                    format!("{:+.3}", f.mean_surface),
                    sig(f.cost_us, 3),
                ]);
                let key = format!("scheme.shallow_{:.0}", f.per_depth);
                h.num(&format!("{key}.kinetic_q2"), q[1], 2);
                h.num(&format!("{key}.kinetic_q4"), q[3], 2);
                h.num(&format!("{key}.bottom_pressure"), f.bottom_ratio, 4);
                h.num(&format!("{key}.mean_surface_l0"), f.mean_surface, 2);
            }
            Err(e) => failures.push(e.clone()),
        }
    }
    page.push_str(&t.render());
    if !failures.is_empty() {
        page.push_str(&format!("\nNo figures: {}\n", failures.join("; ")));
    }
    page
}

fn cell(v: Option<f64>, f: impl Fn(f64) -> String) -> String {
    v.map_or("—".into(), f)
}

/// Writes `scheme.md`; adds the headlines.
pub fn render(r: &SchemeResult, suite: &Suite, h: &mut Headlines) -> anyhow::Result<PageSummary> {
    let n = &r.per_depth;
    let ratios = [n[1] / n[0], n[2] / n[1]];
    let mut page = format!(
        "# The consistent scheme ({} profile)\n\n\
         Three schemes (docs/method.md §3.8, §4, §6) at h/l0 = {}, {}, {}: the paper's approximate \
         projection, the exact projection, and the exact projection with six ingredients: \
         advective particle shifting (A = {}), a density term measured from the start's and the \
         shifts' number density with the shifts' part relaxing back at {} /s (docs/method.md \
         §4.4), a projection of the initial velocity, and an initial state that is the solitary \
         wave: stretched columns, Serre's sech² profile and its divergence-free velocity. The last \
         is the solver's default; this page is the evidence for it.\n\n\
         Still water: `still_water.toml` for {} s (the exact and paper schemes at the two coarser \
         spacings only). Channel: `solitary_channel.toml`, 11 m with the crest at x0 = 3.3 m, so \
         that Serre's wider wave is whole (every scheme runs it), H/h = 0.4, inviscid, 1 s. The \
         wave is \
         read by the least-squares sech² fit of the whole surface (docs/method.md §8.5), not by \
         the crest probe, which carries the surface's column noise: its x0's celerity over {:?} s \
         against sqrt(g (h + H)), and its height A at t = 1 s against H. The area change is \
         ∫η dx of the interpolated surface at 1 s minus that at 0.24 s, after the start's \
         adjustment, over the area 2 H L of the wave the scene starts: the water the scheme \
         gained (+) or lost (−) in the closed channel (docs/method.md §7.7).\n\n",
        suite.profile.name,
        sig(n[0], 3),
        sig(n[1], 3),
        sig(n[2], 3),
        sig(
            mps_core::Shifting::advective()
                .parameters()
                .map_or(0.0, |p| p.0),
            2
        ),
        sig(mps_core::Projection::exact().reference_relaxation(), 2),
        r.still_end,
        solitary::FIT_WINDOW,
    );
    page.push_str("## Still water\n\n");
    let mut t = Table::new(&[
        "scheme",
        "h/l0",
        "kinetic energy, 2nd quarter (J/m)",
        "3rd quarter",
        "4th quarter",
        "bottom pressure / ρ g h (2nd half)",
        "highest rise above h (l0)",
        "mean surface elevation at the end (l0)",
    ]);
    for s in &r.schemes {
        for (k, f) in s.still.iter().enumerate() {
            let Some(f) = f else { continue };
            t.row(&[
                s.tag.to_string(),
                sig(n[k], 3),
                sig(f.kinetic_quarters[1], 3),
                sig(f.kinetic_quarters[2], 3),
                sig(f.kinetic_quarters[3], 3),
                sig(f.bottom_ratio, 5),
                sig(f.surface_rise, 3),
                format!("{:+.3}", f.mean_surface),
            ]);
        }
    }
    page.push_str(&t.render());
    page.push_str(&shallow_section(r, h));
    page.push_str("\n## Channel\n\n");
    let mut t = Table::new(&[
        "scheme",
        "h/l0",
        "celerity error",
        "height error A / H − 1, t = 1 s",
        "area change 0.24 → 1 s / wave's area",
        "µs per particle-step",
    ]);
    for s in &r.schemes {
        for (k, f) in s.channel.iter().enumerate() {
            t.row(&[
                s.tag.to_string(),
                sig(n[k], 3),
                cell(f.map(|f| f.celerity_error), |v| pct(v, 2)),
                cell(f.map(|f| f.height_error), |v| pct(v, 2)),
                cell(f.and_then(|f| f.area_change), |v| pct(v, 2)),
                cell(f.map(|f| f.cost_us), |v| sig(v, 3)),
            ]);
        }
    }
    page.push_str(&t.render());
    page.push_str(
        "\n## Convergence\n\nObserved order, Richardson estimate and GCI of the fine grid \
         (docs/method.md §9) over the three spacings; \"—\" where a run is missing.\n\n",
    );
    let mut t = Table::new(&[
        "scheme",
        "quantity",
        "coarse",
        "medium",
        "fine",
        "observed order",
        "Richardson estimate",
        "GCI (fine)",
    ]);
    let mut lines = Vec::new();
    for s in &r.schemes {
        let quantities: [(&str, Vec<Option<f64>>); 3] = [
            (
                "still-water bottom pressure / ρ g h",
                s.still
                    .iter()
                    .map(|f| f.as_ref().map(|f| f.bottom_ratio))
                    .collect(),
            ),
            (
                "channel celerity (fitted x0) / theory",
                s.channel
                    .iter()
                    .map(|f| f.map(|f| 1.0 + f.celerity_error))
                    .collect(),
            ),
            (
                "fitted height A at t = 1 s / H",
                s.channel
                    .iter()
                    .map(|f| f.map(|f| 1.0 + f.height_error))
                    .collect(),
            ),
        ];
        for (key, (name, values)) in ["still_pressure", "celerity", "crest_height"]
            .iter()
            .zip(quantities)
        {
            let (p, ex, gci) = estimate_cells(&estimate(&values, ratios, None), "");
            let cells: Vec<String> = values.iter().map(|v| cell(*v, |v| sig(v, 4))).collect();
            for (k, c) in cells.iter().enumerate() {
                h.text(&format!("scheme.{}.{key}.value{k}", s.tag), c.clone());
            }
            h.text(&format!("scheme.{}.{key}.order", s.tag), p.clone());
            if s.tag == "consistent" {
                lines.push(format!(
                    "consistent scheme, {name}: {} / {} / {} (observed order {p})",
                    cells[0], cells[1], cells[2]
                ));
            }
            t.row(&[
                s.tag.to_string(),
                name.to_string(),
                cells[0].clone(),
                cells[1].clone(),
                cells[2].clone(),
                p,
                ex,
                gci,
            ]);
        }
    }
    page.push_str(&t.render());
    page.push_str(&format!(
        "\n## Ablation (channel, h/l0 = {})\n\nThe consistent scheme with one ingredient \
         taken out, with the shifting coefficient it used before A = 0.1 was chosen (A = 0.25, \
         chosen with the first-order start), and with the density reference it used before the \
         one that follows the shifts was chosen (the lattice's n0).\n\n",
        sig(n[1], 3)
    ));
    let mut t = Table::new(&[
        "taken out or changed",
        "celerity error",
        "height error A / H − 1, t = 1 s",
        "area change 0.24 → 1 s / wave's area",
        "µs per particle-step",
    ]);
    let all = r.schemes[2].channel[1];
    for (name, f) in
        std::iter::once(("nothing (the consistent scheme)", all)).chain(r.ablation.iter().copied())
    {
        t.row(&[
            name.to_string(),
            cell(f.map(|f| f.celerity_error), |v| pct(v, 2)),
            cell(f.map(|f| f.height_error), |v| pct(v, 2)),
            cell(f.and_then(|f| f.area_change), |v| pct(v, 2)),
            cell(f.map(|f| f.cost_us), |v| sig(v, 3)),
        ]);
    }
    for (k, (_, f)) in r.ablation.iter().enumerate() {
        h.text(
            &format!("scheme.ablation{k}.celerity_error"),
            cell(f.map(|f| f.celerity_error), |v| sig(v, 3)),
        );
        h.text(
            &format!("scheme.ablation{k}.height_error"),
            cell(f.map(|f| f.height_error), |v| sig(v, 3)),
        );
    }
    page.push_str(&t.render());
    page.push_str(
        "\nTimes per particle-step are wall time over the whole run on a shared machine: \
         ratios within one profile run, not absolute speeds (`reports/performance.md` has those).\n",
    );
    crate::report::write_page(&suite.page("scheme.md"), &page)?;
    Ok(PageSummary {
        file: "scheme.md",
        title: "The consistent scheme",
        lines,
    })
}

#[cfg(test)]
mod tests {
    use super::{scenes, schemes};
    use mps_cases::Scene;

    /// The page's schemes, as scene overrides, are the solver's
    /// `Method::with_paper_scheme` and `Method::with_consistent_scheme`
    /// (one definition, two spellings), and the consistent one is the
    /// channel scene's own.
    #[test]
    fn the_page_schemes_are_the_solvers_paper_and_consistent_schemes() {
        let [paper, _, consistent] = &schemes()[..] else {
            panic!("three schemes")
        };
        assert_eq!((paper.0, consistent.0), ("paper", "consistent"));
        let base = Scene::from_toml_str_with(scenes::CHANNEL, &[], None).unwrap();
        let method = |ov: &[String]| {
            Scene::from_toml_str_with(scenes::CHANNEL, ov, None)
                .unwrap()
                .numerics
                .method
        };
        let own = base.numerics.method;
        assert_eq!(method(&consistent.2), own.with_consistent_scheme());
        assert_eq!(own, own.with_consistent_scheme());
        assert_eq!(method(&paper.2), own.with_paper_scheme());
    }
}
