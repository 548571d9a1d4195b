//! The solitary-wave fit (`docs/method.md` §8.5): height, position and
//! width of the sech² wave that best fits the free surface.
//!
//! A particle surface carries a column-to-column noise of about 2 % of H.
//! The crest tracker reads it, since it fits a parabola to the few columns
//! at the top. The fit here reads the whole wave, some 5 k / l0 columns, so
//! the noise averages out of its height and position.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use super::crest::crest_fit;
use super::listed::{lerp, Interpolate};
use super::tracker::{Measure, Tracker};
use super::{Context, Frame, Outputs, ProbeRecord, ProbeSummary, Recorded, Row, SurfacePoint};
use crate::checkpoint::persist_fields;
use crate::output::OutputError;
use crate::scene::{ProbeCheck, SceneError, SurfaceMethod};

/// acosh(√2): sech²(ξ) = 1/2 at ξ = ±acosh(√2), so k = half-width at half
/// height / acosh(√2).
const HALF_HEIGHT_XI: f64 = 0.881_373_587_019_543;

/// The solitary wave η = A sech²((x − x0) / k) fitted to a surface.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WaveFit {
    /// Crest position x0, m.
    pub x: f64,
    /// Height A above still water, m.
    pub height: f64,
    /// Width k, m.
    pub width: f64,
    /// Root-mean-square residual of the fit over its window, m.
    pub rms: f64,
}

impl Interpolate for WaveFit {
    fn interpolate(before: Self, after: Self, s: f64) -> Self {
        WaveFit {
            x: lerp(before.x, after.x, s),
            height: lerp(before.height, after.height, s),
            width: lerp(before.width, after.width, s),
            rms: lerp(before.rms, after.rms, s),
        }
    }
}

/// A fitted wave at one time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WaveFitAt {
    /// Time, s.
    pub time: f64,
    /// Crest position x0, m.
    pub x: f64,
    /// Height A above still water, m.
    pub height: f64,
    /// Width k, m.
    pub width: f64,
    /// Root-mean-square residual over the window, m.
    pub rms: f64,
}

persist_fields!(WaveFitAt {
    time,
    x,
    height,
    width,
    rms
});

impl Row for WaveFitAt {
    fn values(&self) -> Vec<f64> {
        vec![self.time, self.x, self.height, self.width, self.rms]
    }
}

/// The least-squares fit of η = A sech²((x − x0) / k) to the columns of
/// `profile` within `reach` k of x0 (method §8.5).
///
/// The start is the crest of [`crest_fit`] (3-column window) and the width
/// at half height. Levenberg–Marquardt then minimises the squared residual
/// over the window; the window is re-centred on the result and the fit
/// repeated until the window no longer changes (at most 8 times).
///
/// The level far from the crest is taken as still water: the fit has no
/// offset. None when the profile has no crest above still water, no column
/// below half its height on either side (no width to start from), fewer
/// than five columns in the window, or when the fit does not settle.
pub fn sech2_fit(profile: &[SurfacePoint], l0: f64, reach: f64) -> Option<WaveFit> {
    let top = crest_fit(profile, l0, 3)?;
    if top.height <= 0.0 || !top.height.is_finite() {
        return None;
    }
    let mut p = [
        top.height,
        top.x,
        half_height_width(profile, top.x, top.height)?,
    ];
    let mut window: Option<(usize, usize)> = None;
    for _ in 0..8 {
        let w = fit_window(profile, p[1], reach * p[2])?;
        if window == Some(w) {
            return Some(WaveFit {
                x: p[1],
                height: p[0],
                width: p[2],
                rms: (cost(&profile[w.0..w.1], p) / (w.1 - w.0) as f64).sqrt(),
            });
        }
        window = Some(w);
        p = levenberg_marquardt(&profile[w.0..w.1], p)?;
    }
    None
}

/// The half-width at half height of the crest (`x0`, `height`), divided by
/// acosh(√2): the width k of a sech² wave. The mean of the two sides that
/// cross half height (linearly interpolated between columns).
fn half_height_width(profile: &[SurfacePoint], x0: f64, height: f64) -> Option<f64> {
    let half = 0.5 * height;
    let centre = profile.partition_point(|q| q.x < x0);
    let crossing = |a: &SurfacePoint, b: &SurfacePoint| {
        // a above half height, b below.
        let s = (a.eta - half) / (a.eta - b.eta);
        (lerp(a.x, b.x, s) - x0).abs()
    };
    let right = (centre..profile.len().saturating_sub(1))
        .find(|&j| profile[j].eta >= half && profile[j + 1].eta < half)
        .map(|j| crossing(&profile[j], &profile[j + 1]));
    let left = (1..centre.min(profile.len()))
        .rev()
        .find(|&j| profile[j].eta >= half && profile[j - 1].eta < half)
        .map(|j| crossing(&profile[j], &profile[j - 1]));
    let hw = match (left, right) {
        (Some(a), Some(b)) => 0.5 * (a + b),
        (a, b) => a.or(b)?,
    };
    (hw > 0.0).then_some(hw / HALF_HEIGHT_XI)
}

/// The index range of the columns within `half` of `x0`, if it holds at
/// least five.
fn fit_window(profile: &[SurfacePoint], x0: f64, half: f64) -> Option<(usize, usize)> {
    let lo = profile.partition_point(|q| q.x < x0 - half);
    let hi = profile.partition_point(|q| q.x <= x0 + half);
    (hi >= lo + 5).then_some((lo, hi))
}

/// Σ (η − A sech²((x − x0)/k))² over `points`, for p = (A, x0, k).
fn cost(points: &[SurfacePoint], p: [f64; 3]) -> f64 {
    points
        .iter()
        .map(|q| {
            let s = sech2((q.x - p[1]) / p[2]);
            (q.eta - p[0] * s).powi(2)
        })
        .sum()
}

fn sech2(xi: f64) -> f64 {
    let c = xi.cosh();
    1.0 / (c * c)
}

/// Levenberg–Marquardt on (A, x0, k) over `points` from `p`, to a relative
/// step of 1e-12 (at most 200 iterations); None if it does not settle or
/// leaves k ≤ 0.
fn levenberg_marquardt(points: &[SurfacePoint], mut p: [f64; 3]) -> Option<[f64; 3]> {
    let mut f = cost(points, p);
    let mut lambda = 1e-3;
    for _ in 0..200 {
        // Normal equations Jᵀ J δ = Jᵀ r of the model m = A s, s = sech² ξ,
        // ξ = (x − x0)/k: ∂m/∂A = s, ∂m/∂x0 = 2 A s tanh ξ / k,
        // ∂m/∂k = 2 A s ξ tanh ξ / k.
        let mut jtj = Matrix3::<f64>::zeros();
        let mut jtr = Vector3::<f64>::zeros();
        for q in points {
            let xi = (q.x - p[1]) / p[2];
            let s = sech2(xi);
            let t = 2.0 * p[0] * s * xi.tanh() / p[2];
            let j = Vector3::new(s, t, t * xi);
            jtj += j * j.transpose();
            jtr += j * (q.eta - p[0] * s);
        }
        let mut accepted = false;
        while lambda < 1e12 {
            let mut m = jtj;
            for a in 0..3 {
                m[(a, a)] *= 1.0 + lambda;
            }
            let Some(step) = m.cholesky().map(|c| c.solve(&jtr)) else {
                lambda *= 10.0;
                continue;
            };
            let trial = [p[0] + step[0], p[1] + step[1], p[2] + step[2]];
            let ft = if trial[2] > 0.0 {
                cost(points, trial)
            } else {
                f64::INFINITY
            };
            if ft <= f {
                let small = step[0].abs() <= 1e-12 * trial[0].abs()
                    && step[1].abs() <= 1e-12 * trial[2]
                    && step[2].abs() <= 1e-12 * trial[2];
                p = trial;
                f = ft;
                lambda = (lambda / 10.0).max(1e-12);
                if small {
                    return Some(p);
                }
                accepted = true;
                break;
            }
            lambda *= 10.0;
        }
        if !accepted {
            // No step lowers the cost: p is the minimum to round-off.
            return (p[2] > 0.0 && p.iter().all(|v| v.is_finite())).then_some(p);
        }
    }
    None
}

/// The wave-fit probe's measure: [`sech2_fit`] on the surface it reads.
pub(super) struct Sech2Fit {
    l0: f64,
    reach: f64,
    surface: SurfaceMethod,
}

/// A wave-fit probe (`kind = "wave_fit"`): height, position and width of
/// the sech² wave fitted to the surface ([`sech2_fit`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WaveFitSpec {
    /// Probe name (required): the file stem of its CSV.
    pub name: String,
    /// Half-width of the fit window, in units of the fitted width k.
    /// Default 2.5, where sech² has fallen to 2.7 % of the height.
    #[serde(default = "default_reach")]
    pub reach: f64,
    /// Times, s, at which the summary reports the fit (interpolated
    /// between the two steps around each time). Default none.
    #[serde(default)]
    pub times: Vec<f64>,
    /// How the surface is read. Default `"fluid_fraction"`: the
    /// interpolated η(x) at the lattice columns.
    #[serde(default)]
    pub surface: SurfaceMethod,
}

fn default_reach() -> f64 {
    2.5
}

impl WaveFitSpec {
    /// The probe's own checks: a window reaching past the crest's shoulder.
    pub(crate) fn check(&self, at: &ProbeCheck<'_>) -> Result<(), SceneError> {
        if !(self.reach.is_finite() && self.reach >= 1.0) {
            return Err(at.error(
                "reach",
                format!(
                    "{} is too narrow: give at least 1 (the window's half-width in wave widths k; default 2.5)",
                    self.reach
                ),
            ));
        }
        Ok(())
    }
}

/// The wave-fit probe of `spec`: `NAME.csv` (time, x0, height, width, rms)
/// and the fit at listed times.
pub(super) fn probe(
    spec: &WaveFitSpec,
    ctx: &Context,
    out: &mut Outputs<'_>,
) -> Result<Tracker<Sech2Fit>, OutputError> {
    let writer = out.series(
        &format!("{}.csv", spec.name),
        &[
            &ctx.head,
            &format!("wave fit: least-squares eta = A sech^2((x - x0)/k) over the columns within {} k of x0 (probe::sech2_fit)", spec.reach),
            &spec.surface.note(ctx),
        ],
        &[
            ("time", "s"),
            ("x0", "m"),
            ("height", "m"),
            ("width", "m"),
            ("rms_residual", "m"),
        ],
    )?;
    let fit = Sech2Fit {
        l0: ctx.l0,
        reach: spec.reach,
        surface: spec.surface,
    };
    Ok(Tracker::new(
        &spec.name,
        &spec.times,
        fit,
        Recorded::new(writer),
    ))
}

impl Measure for Sech2Fit {
    type Value = WaveFit;
    type Row = WaveFitAt;

    fn measure(&self, frame: &mut Frame<'_>) -> Option<WaveFit> {
        sech2_fit(&self.surface.profile(frame), self.l0, self.reach)
    }

    fn row(time: f64, w: WaveFit) -> WaveFitAt {
        WaveFitAt {
            time,
            x: w.x,
            height: w.height,
            width: w.width,
            rms: w.rms,
        }
    }

    fn summary(name: String, at: Vec<WaveFitAt>, last: Option<WaveFitAt>) -> ProbeSummary {
        ProbeSummary::WaveFit { name, at, last }
    }

    fn record(name: String, samples: Vec<WaveFitAt>) -> ProbeRecord {
        ProbeRecord::WaveFit { name, samples }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sech² wave of height `a`, centre `x0` and width `k` on columns
    /// x = i l0, i = 1..n, plus `noise(i)`.
    fn wave(
        n: usize,
        l0: f64,
        a: f64,
        x0: f64,
        k: f64,
        noise: impl Fn(usize) -> f64,
    ) -> Vec<SurfacePoint> {
        (1..=n)
            .map(|i| {
                let x = i as f64 * l0;
                SurfacePoint {
                    x,
                    eta: a * sech2((x - x0) / k) + noise(i),
                }
            })
            .collect()
    }

    /// Deterministic noise uniform in [−amp, amp] (a 64-bit LCG).
    fn noise(amp: f64) -> impl Fn(usize) -> f64 {
        move |i| {
            let mut s = (i as u64)
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            s ^= s >> 33;
            s = s.wrapping_mul(0xff51afd7ed558ccd);
            s ^= s >> 33;
            amp * (2.0 * (s as f64 / u64::MAX as f64) - 1.0)
        }
    }

    #[test]
    fn an_exact_wave_is_recovered_off_the_columns() {
        // Crest between columns, Serre's width at H/h = 0.4, h = 0.5 m.
        let (l0, a, x0, k) = (0.025, 0.2, 3.3123, 1.0801);
        let prof = wave(440, l0, a, x0, k, |_| 0.0);
        let f = sech2_fit(&prof, l0, 2.5).expect("a fit");
        assert!((f.height - a).abs() < 1e-9 * a, "{f:?}");
        assert!((f.x - x0).abs() < 1e-9, "{f:?}");
        assert!((f.width - k).abs() < 1e-9 * k, "{f:?}");
        assert!(f.rms < 1e-10 * a, "{f:?}");
    }

    #[test]
    fn surface_noise_averages_out_of_the_fit_but_not_of_the_crest() {
        // ±4 % of H column noise (rms 2.3 %), as on a particle surface.
        let (l0, a, x0, k) = (0.025, 0.2, 3.3123, 1.0801);
        let prof = wave(440, l0, a, x0, k, noise(0.04 * a));
        let f = sech2_fit(&prof, l0, 2.5).expect("a fit");
        let crest = crest_fit(&prof, l0, 3).expect("a crest");
        assert!((f.height / a - 1.0).abs() < 0.005, "{f:?}");
        assert!((f.x - x0).abs() < 0.2 * l0, "{f:?}");
        assert!((f.width / k - 1.0).abs() < 0.01, "{f:?}");
        // The residual is the noise: rms of U(−b, b) is b/√3.
        let rms = 0.04 * a / 3f64.sqrt();
        assert!((f.rms / rms - 1.0).abs() < 0.2, "{f:?} against {rms}");
        // The crest tracker reads a few columns, so it keeps more noise.
        assert!(
            (crest.height - a).abs() > 2.0 * (f.height - a).abs(),
            "crest {crest:?}, fit {f:?}"
        );
    }

    #[test]
    fn a_wave_cut_by_a_wall_is_fitted_from_the_side_left() {
        let (l0, a, k) = (0.05, 0.15, 0.8);
        // Columns stop at x = 4.0 m; the crest is at 3.9 m, so the right
        // half of the wave is missing.
        let prof = wave(80, l0, a, 3.9, k, |_| 0.0);
        let f = sech2_fit(&prof, l0, 2.5).expect("a fit");
        assert!((f.height - a).abs() < 1e-8 * a, "{f:?}");
        assert!((f.width - k).abs() < 1e-8 * k, "{f:?}");
    }

    #[test]
    fn no_wave_gives_no_fit() {
        assert_eq!(sech2_fit(&[], 0.1, 2.5), None);
        let below: Vec<_> = (1..50)
            .map(|i| SurfacePoint {
                x: i as f64 * 0.1,
                eta: -0.01,
            })
            .collect();
        assert_eq!(sech2_fit(&below, 0.1, 2.5), None);
        // A level rise with no fall on either side: no width to start from.
        let step: Vec<_> = (1..50)
            .map(|i| SurfacePoint {
                x: i as f64 * 0.1,
                eta: 0.05,
            })
            .collect();
        assert_eq!(sech2_fit(&step, 0.1, 2.5), None);
    }
}
