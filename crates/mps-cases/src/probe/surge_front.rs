//! The surge front (`docs/method.md` §8): the leading edge of the main body,
//! as in a dam break.

use mps_core::Particles;
use serde::Serialize;

use super::listed::ListedTimes;
use super::{Context, Frame, Outputs, Probe, ProbeRecord, ProbeSummary, Recorded, Row};
use crate::output::OutputError;

/// Surge front: the largest x of the particles `selection` (typically
/// [`super::main_body`], so a detached jet does not count), m. None when
/// empty.
pub fn surge_front(p: &Particles, selection: &[usize]) -> Option<f64> {
    selection.iter().map(|&i| p.pos[i].x).max_by(f64::total_cmp)
}

/// A front position at one time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FrontAt {
    /// Time, s.
    pub time: f64,
    /// Front position x, m.
    pub x: f64,
}

impl Row for FrontAt {
    fn values(&self) -> Vec<f64> {
        vec![self.time, self.x]
    }
}

fn front(frame: &mut Frame<'_>) -> Option<f64> {
    let p = frame.particles();
    surge_front(p, frame.body())
}

/// The surge-front probe: `NAME.csv` (time, front x) and the front at
/// listed times.
pub(super) struct SurgeFrontProbe {
    name: String,
    series: Recorded<FrontAt>,
    listed: ListedTimes<Option<f64>>,
    at: Vec<FrontAt>,
}

impl SurgeFrontProbe {
    pub(super) fn new(
        name: &str,
        times: &[f64],
        ctx: &Context,
        out: &mut Outputs<'_>,
    ) -> Result<Self, OutputError> {
        let writer = out.series(
            &format!("{name}.csv"),
            &[
                &ctx.head,
                "surge front: largest x of the main fluid body (fluid particles linked closer than 1.5 l0, largest group)",
            ],
            &[("time", "s"), ("front_x", "m")],
        )?;
        Ok(Self {
            name: name.to_owned(),
            series: Recorded::new(writer),
            listed: ListedTimes::new(times),
            at: Vec::new(),
        })
    }

    fn record(&mut self, values: Vec<(f64, Option<f64>)>) {
        self.at.extend(
            values
                .into_iter()
                .filter_map(|(time, x)| x.map(|x| FrontAt { time, x })),
        );
    }
}

impl Probe for SurgeFrontProbe {
    fn start(&mut self, frame: &mut Frame<'_>, _out: &mut Outputs<'_>) -> Result<(), OutputError> {
        let t = frame.time();
        let v = self.listed.reached(t, || front(frame));
        self.record(v);
        Ok(())
    }

    fn before_step(&mut self, frame: &mut Frame<'_>, end: f64) {
        self.listed.before_step(end, || front(frame));
    }

    fn after_step(
        &mut self,
        frame: &mut Frame<'_>,
        t0: f64,
        _out: &mut Outputs<'_>,
    ) -> Result<(), OutputError> {
        let t = frame.time();
        let v = self.listed.after_step(t0, t, || front(frame));
        self.record(v);
        Ok(())
    }

    fn sample(&mut self, frame: &mut Frame<'_>) -> Result<(), OutputError> {
        match front(frame) {
            Some(x) => self.series.push(FrontAt {
                time: frame.time(),
                x,
            }),
            None => Ok(()),
        }
    }

    fn summary(&self) -> ProbeSummary {
        ProbeSummary::SurgeFront {
            name: self.name.clone(),
            at: self.at.clone(),
            last: self.series.last().copied(),
        }
    }

    fn into_record(self: Box<Self>) -> ProbeRecord {
        ProbeRecord::SurgeFront {
            name: self.name,
            samples: self.series.into_rows(),
        }
    }
}
