//! Wave gauges (`docs/method.md` §8): the water-surface elevation η(t) at
//! fixed x, the instrument of a wave flume, and the highest water at each.

use serde::{Deserialize, Serialize};

use super::{Context, Frame, Outputs, Probe, ProbeRecord, ProbeSummary, Recorded, Row};
use crate::checkpoint::{persist_fields, Decoder, Encoder, RestoreError};
use crate::output::OutputError;
use crate::scene::{ProbeCheck, SceneError, SurfaceMethod};

/// A gauge probe (`kind = "gauge"`): η at fixed x ([`SurfaceMethod::at_line`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaugeSpec {
    /// Probe name (required).
    pub name: String,
    /// The gauges' x, m (required, at least one, between the walls' inner
    /// faces).
    pub x: Vec<f64>,
    /// How the surface is read. Default `"fluid_fraction"`.
    #[serde(default)]
    pub surface: SurfaceMethod,
}

impl GaugeSpec {
    /// Refuses an empty list and a gauge outside the water's reach.
    pub(crate) fn check(&self, at: &ProbeCheck<'_>) -> Result<(), SceneError> {
        if self.x.is_empty() {
            return Err(at.error("x", "list at least one gauge position, m".into()));
        }
        let l0 = at.scene.spacing();
        let (lo, hi) = (0.5 * l0, at.scene.right_wall_x() - 0.5 * l0);
        if let Some(x) = self
            .x
            .iter()
            .find(|x| !(x.is_finite() && (lo..=hi).contains(*x)))
        {
            return Err(at.error(
                "x",
                format!("gauge at {x} m is outside the water, {lo:.4}..{hi:.4} m between the walls' inner faces"),
            ));
        }
        Ok(())
    }
}

/// One row of a gauge series.
#[derive(Debug, Clone, PartialEq)]
pub struct GaugeSample {
    /// Time, s.
    pub time: f64,
    /// η at each gauge, m (on a dry line, −still level: the bed).
    pub eta: Vec<f64>,
}

persist_fields!(GaugeSample { time, eta });

impl Row for GaugeSample {
    fn values(&self) -> Vec<f64> {
        std::iter::once(self.time)
            .chain(self.eta.iter().copied())
            .collect()
    }
}

/// The highest water at one gauge, over every step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GaugeMax {
    /// Gauge x, m.
    pub x: f64,
    /// Largest η, m: the vertex of the parabola through the largest step
    /// value and its two neighbour steps (the step value itself at the
    /// ends of the run).
    pub max_eta: f64,
    /// Time of the maximum, s (the parabola's vertex likewise): the
    /// arrival of a crest.
    pub time_of_max: f64,
}

/// The largest value of a series, with its neighbours in time.
#[derive(Debug, Clone, Copy)]
struct Peak {
    before: Option<(f64, f64)>,
    at: (f64, f64),
    after: Option<(f64, f64)>,
}

persist_fields!(Peak { before, at, after });
persist_fields!(GaugeMax {
    x,
    max_eta,
    time_of_max
});

impl Peak {
    /// Folds the value `now` (t, η), which follows `last`, into `peak`:
    /// a larger value becomes the peak, the first value after it its right
    /// neighbour.
    fn fold(peak: &mut Option<Peak>, last: Option<(f64, f64)>, now: (f64, f64)) {
        match peak {
            Some(p) if now.1 <= p.at.1 => {
                if p.after.is_none() {
                    p.after = Some(now);
                }
            }
            _ => {
                *peak = Some(Peak {
                    before: last,
                    at: now,
                    after: None,
                })
            }
        }
    }

    /// The vertex of the parabola through the three points (the middle
    /// one without both neighbours, or when they are not below it).
    fn vertex(&self, x: f64) -> GaugeMax {
        let (t1, e1) = self.at;
        let plain = GaugeMax {
            x,
            max_eta: e1,
            time_of_max: t1,
        };
        let (Some((t0, e0)), Some((t2, e2))) = (self.before, self.after) else {
            return plain;
        };
        // Newton form: e = e1 + a (t − t1) + b (t − t1)²; the vertex is
        // inside (t0, t2) when b < 0 and the middle point is the largest.
        let (d0, d2) = (t0 - t1, t2 - t1);
        let (s0, s2) = ((e0 - e1) / d0, (e2 - e1) / d2);
        let b = (s2 - s0) / (d2 - d0);
        let a = s0 - b * d0;
        if b.is_nan() || b >= 0.0 {
            return plain;
        }
        let dt = (-a / (2.0 * b)).clamp(d0, d2);
        GaugeMax {
            x,
            max_eta: e1 + a * dt + b * dt * dt,
            time_of_max: t1 + dt,
        }
    }
}

/// The gauge probe: `NAME.csv` (time, η at each gauge) and the highest
/// water at each, tracked after every step.
pub(super) struct GaugeProbe {
    name: String,
    x: Vec<f64>,
    surface: SurfaceMethod,
    series: Recorded<GaugeSample>,
    /// Per gauge: the last step's (t, η) and the peak so far.
    last: Vec<Option<(f64, f64)>>,
    peaks: Vec<Option<Peak>>,
}

impl GaugeProbe {
    /// The probe of `spec`: creates `NAME.csv`.
    pub(super) fn new(
        spec: &GaugeSpec,
        ctx: &Context,
        out: &mut Outputs<'_>,
    ) -> Result<Self, OutputError> {
        let names: Vec<String> = (1..=spec.x.len()).map(|k| format!("eta_{k}")).collect();
        let columns: Vec<(&str, &str)> = std::iter::once(("time", "s"))
            .chain(names.iter().map(|n| (n.as_str(), "m")))
            .collect();
        let at: Vec<String> = spec
            .x
            .iter()
            .enumerate()
            .map(|(k, x)| format!("eta_{} at x = {x} m", k + 1))
            .collect();
        let writer = out.series(
            &format!("{}.csv", spec.name),
            &[
                &ctx.head,
                &format!("wave gauges: {}; a dry gauge reads the bed", at.join(", ")),
                &spec.surface.note(ctx),
            ],
            &columns,
        )?;
        let n = spec.x.len();
        Ok(Self {
            name: spec.name.clone(),
            x: spec.x.clone(),
            surface: spec.surface,
            series: Recorded::new(writer),
            last: vec![None; n],
            peaks: vec![None; n],
        })
    }

    fn eta(&self, frame: &mut Frame<'_>) -> Vec<f64> {
        self.x
            .iter()
            .map(|&x| self.surface.at_line(frame, x))
            .collect()
    }

    /// Folds the state's η into each gauge's peak.
    fn update(&mut self, frame: &mut Frame<'_>) {
        let t = frame.time();
        let eta = self.eta(frame);
        for (k, &e) in eta.iter().enumerate() {
            let now = (t, e);
            Peak::fold(&mut self.peaks[k], self.last[k], now);
            self.last[k] = Some(now);
        }
    }

    fn maxima(&self) -> Vec<GaugeMax> {
        self.x
            .iter()
            .zip(&self.peaks)
            .filter_map(|(&x, p)| p.map(|p| p.vertex(x)))
            .collect()
    }
}

impl Probe for GaugeProbe {
    fn start(&mut self, frame: &mut Frame<'_>, _out: &mut Outputs<'_>) -> Result<(), OutputError> {
        self.update(frame);
        Ok(())
    }

    fn after_step(
        &mut self,
        frame: &mut Frame<'_>,
        _t0: f64,
        _out: &mut Outputs<'_>,
    ) -> Result<(), OutputError> {
        self.update(frame);
        Ok(())
    }

    fn sample(&mut self, frame: &mut Frame<'_>) -> Result<(), OutputError> {
        let eta = self.eta(frame);
        self.series.push(GaugeSample {
            time: frame.time(),
            eta,
        })
    }

    fn summary(&self) -> ProbeSummary {
        ProbeSummary::Gauge {
            name: self.name.clone(),
            gauges: self.maxima(),
        }
    }

    fn save(&self, e: &mut Encoder) {
        self.series.save(e);
        e.put(&self.last);
        e.put(&self.peaks);
    }

    fn restore(&mut self, d: &mut Decoder<'_>) -> Result<(), RestoreError> {
        self.series.restore(d)?;
        self.last = d.get()?;
        self.peaks = d.get()?;
        Ok(())
    }

    fn into_record(self: Box<Self>) -> ProbeRecord {
        let maxima = self.maxima();
        ProbeRecord::Gauge {
            name: self.name,
            x: self.x,
            samples: self.series.into_rows(),
            maxima,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The peak of `samples` (t, η) as the probe folds them in.
    fn peak(samples: &[(f64, f64)]) -> GaugeMax {
        let mut last = None;
        let mut peak: Option<Peak> = None;
        for &now in samples {
            Peak::fold(&mut peak, last, now);
            last = Some(now);
        }
        peak.unwrap().vertex(2.0)
    }

    #[test]
    fn the_highest_water_is_the_vertex_through_uneven_steps() {
        // η = 0.3 − 2 (t − 0.517)² at uneven times.
        let eta = |t: f64| 0.3 - 2.0 * (t - 0.517) * (t - 0.517);
        let times = [0.40, 0.45, 0.49, 0.505, 0.53, 0.56, 0.6];
        let g = peak(&times.map(|t| (t, eta(t))));
        assert!((g.time_of_max - 0.517).abs() < 1e-12, "{g:?}");
        assert!((g.max_eta - 0.3).abs() < 1e-12, "{g:?}");
        // Rising to the end of the run: the last value, at its time.
        let g = peak(&[(0.0, 0.1), (0.1, 0.2), (0.2, 0.3)]);
        assert_eq!((g.time_of_max, g.max_eta), (0.2, 0.3));
    }
}
