//! The pressure probe (`docs/method.md` §8): the pressure at a point from
//! the fluid and wall particles around it, and its time average.

use mps_core::{Kernel, Particles, Vec2};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use super::grid::CellGrid;
use super::{cramer, Context, Frame, Outputs, Probe, ProbeRecord, ProbeSummary, Recorded, Row};
use crate::checkpoint::{persist_fields, Decoder, Encoder, RestoreError};
use crate::output::OutputError;
use crate::scene::{ProbeCheck, SceneError};

/// The pressure-carrying particles (fluid and wall; dummies are left out)
/// in a [`CellGrid`], to find those near a point without scanning every
/// particle.
#[derive(Debug, Clone)]
pub struct PressureField<'a> {
    particles: &'a Particles,
    grid: CellGrid,
}

impl<'a> PressureField<'a> {
    /// The particles of `p` with a pressure, in cells of size `cell` (m, > 0).
    pub fn new(p: &'a Particles, cell: f64) -> Self {
        let idx: Vec<usize> = (0..p.len()).filter(|&i| p.kind[i].has_pressure()).collect();
        Self {
            particles: p,
            grid: CellGrid::new(&p.pos, &idx, cell),
        }
    }

    /// Pressure at `point` (Pa) from the particles within `radius` (m),
    /// weighted by the quartic spline w(r) = 1 − 6q² + 8q³ − 3q⁴,
    /// q = r / radius (`docs/method.md` §2.2).
    ///
    /// - [`PressureEstimator::KernelAverage`]: Σ w_j p_j / Σ w_j.
    /// - [`PressureEstimator::LinearFit`]: the weighted least-squares plane
    ///   p ≈ a + b (x − x_p) + c (y − y_p); returns a. Falls back to the
    ///   kernel average when the neighbourhood cannot fix a plane (fewer
    ///   than three non-collinear particles).
    ///
    /// None when no particle is within `radius`.
    pub fn at(&self, point: Vec2, radius: f64, estimator: PressureEstimator) -> Option<f64> {
        let p = self.particles;
        // Moments of w, w·dx, w·dy (dx, dy scaled by the radius).
        let mut m = Matrix3::<f64>::zeros();
        let mut rhs = Vector3::<f64>::zeros();
        for i in self.grid.near(&p.pos, point, radius) {
            let d = p.pos[i] - point;
            let w = Kernel::QuarticSpline.weight(d.norm_squared().sqrt(), radius);
            let basis = [1.0, d.x / radius, d.y / radius];
            for a in 0..3 {
                rhs[a] += w * basis[a] * p.pressure[i];
                for b in 0..3 {
                    m[(a, b)] += w * basis[a] * basis[b];
                }
            }
        }
        let sum_w = m[(0, 0)];
        if sum_w <= 0.0 {
            return None;
        }
        let average = rhs[0] / sum_w;
        match estimator {
            PressureEstimator::KernelAverage => Some(average),
            PressureEstimator::LinearFit => {
                let det = m.determinant();
                if det.abs() <= 1e-9 * sum_w * sum_w * sum_w {
                    return Some(average);
                }
                Some(cramer(&m, &rhs, det, 0))
            }
        }
    }
}

/// Pressure at `point` (Pa) from the fluid and wall particles of `p` within
/// `radius` (m): [`PressureField::at`] on a field built for this one point.
pub fn pressure_at(
    p: &Particles,
    point: Vec2,
    radius: f64,
    estimator: PressureEstimator,
) -> Option<f64> {
    PressureField::new(p, radius).at(point, radius, estimator)
}

/// A pressure average over a time window.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PressureAverage {
    /// Window start, s.
    pub from: f64,
    /// Window end, s.
    pub to: f64,
    /// Time covered by steps with a value (less than to − from if the run
    /// stopped early), s.
    pub covered: f64,
    /// Δt-weighted mean pressure, Pa.
    pub mean_pa: f64,
    /// mean_pa / hydrostatic_pa (when the hydrostatic pressure is > 0).
    pub over_hydrostatic: Option<f64>,
}

/// One row of a pressure series.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PressureSample {
    /// Time, s.
    pub time: f64,
    /// Pressure, Pa.
    pub pressure: f64,
}

persist_fields!(PressureSample { time, pressure });
persist_fields!(PressureAverage {
    from,
    to,
    covered,
    mean_pa,
    over_hydrostatic
});

impl Row for PressureSample {
    fn values(&self) -> Vec<f64> {
        vec![self.time, self.pressure]
    }
}

/// How a pressure probe estimates p at its point from nearby particles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum PressureEstimator {
    /// Σ w_j p_j / Σ w_j (quartic spline weight of radius `radius`).
    /// Biased by the pressure gradient when the neighbourhood is one-sided
    /// (a point on the bed sees only the water above it).
    #[default]
    KernelAverage,
    /// Weighted least-squares fit p ≈ a + b (x − x_p) + c (y − y_p) with the
    /// same weights; the estimate is a. Exact for a linear (e.g.
    /// hydrostatic) field even on a one-sided neighbourhood.
    LinearFit,
}

/// A pressure probe (`kind = "pressure"`): the pressure at a point
/// ([`pressure_at`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PressureSpec {
    /// Probe name (required).
    pub name: String,
    /// The point (x, y), m (required), inside the tank.
    pub point: [f64; 2],
    /// Radius of the weight, in units of l0. Default 2.5.
    #[serde(default = "default_radius")]
    pub radius: f64,
    /// Estimator. Default `"kernel_average"`.
    #[serde(default)]
    pub estimator: PressureEstimator,
    /// Time window [from, to], s, over which the summary averages the
    /// pressure (every step, weighted by Δt). Default: no average.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub average: Option<[f64; 2]>,
}

fn default_radius() -> f64 {
    2.5
}

impl PressureSpec {
    /// Refuses a point outside the tank, a radius below one spacing and an
    /// averaging window outside the run.
    pub(crate) fn check(&self, at: &ProbeCheck<'_>) -> Result<(), SceneError> {
        let PressureSpec {
            point,
            radius,
            average,
            ..
        } = self;
        let scene = at.scene;
        let end = scene.numerics.end_time;
        let (w, top) = (scene.right_wall_x(), scene.domain.wall_height);
        if !(point.iter().all(|c| c.is_finite())
            && (0.0..=w).contains(&point[0])
            && (0.0..=top).contains(&point[1]))
        {
            return Err(at.error(
                "point",
                format!(
                    "({}, {}) m is outside the tank 0..{w:.3} × 0..{top} m",
                    point[0], point[1]
                ),
            ));
        }
        if !(radius.is_finite() && *radius >= 1.0) {
            return Err(at.error(
                "radius",
                format!("must be >= 1 (units of l0) to reach any particle, got {radius}"),
            ));
        }
        if let Some([a, b]) = *average {
            if !(a.is_finite() && b.is_finite() && 0.0 <= a && a < b && b <= end) {
                return Err(at.error(
                    "average",
                    format!("[{a}, {b}] s must satisfy 0 <= from < to <= end_time = {end} s"),
                ));
            }
        }
        Ok(())
    }
}

/// The pressure probe: `NAME.csv` (time, p) and the Δt-weighted mean over
/// its window.
pub(super) struct PressureProbe {
    name: String,
    point: [f64; 2],
    /// Radius of the weight, m.
    radius: f64,
    estimator: PressureEstimator,
    window: Option<[f64; 2]>,
    hydrostatic: f64,
    series: Recorded<PressureSample>,
    /// (Σ p Δt, Σ Δt) inside the averaging window.
    sum: (f64, f64),
}

impl PressureProbe {
    /// The probe of `spec`: creates `NAME.csv`.
    pub(super) fn new(
        spec: &PressureSpec,
        ctx: &Context,
        out: &mut Outputs<'_>,
    ) -> Result<Self, OutputError> {
        let PressureSpec {
            name,
            point,
            radius,
            estimator,
            average: window,
        } = spec;
        let (point, radius, estimator, window) = (*point, *radius, *estimator, *window);
        let writer = out.series(
            &format!("{name}.csv"),
            &[
                &ctx.head,
                &format!(
                    "pressure at ({}, {}) m: {} of fluid and wall particles within {radius} l0 (quartic spline weight)",
                    point[0],
                    point[1],
                    match estimator {
                        PressureEstimator::KernelAverage => "kernel-weighted average",
                        PressureEstimator::LinearFit => "weighted least-squares linear fit",
                    }
                ),
            ],
            &[("time", "s"), ("pressure", "Pa")],
        )?;
        Ok(Self {
            name: name.to_owned(),
            point,
            radius: radius * ctx.l0,
            estimator,
            window,
            hydrostatic: ctx.rho_g * (ctx.still_level - point[1]).max(0.0),
            series: Recorded::new(writer),
            sum: (0.0, 0.0),
        })
    }

    fn value(&self, frame: &mut Frame<'_>) -> Option<f64> {
        let point = Vec2::new(self.point[0], self.point[1]);
        frame
            .pressure_field()
            .at(point, self.radius, self.estimator)
    }
}

impl Probe for PressureProbe {
    fn after_step(
        &mut self,
        frame: &mut Frame<'_>,
        t0: f64,
        _out: &mut Outputs<'_>,
    ) -> Result<(), OutputError> {
        let Some([from, to]) = self.window else {
            return Ok(());
        };
        // Steps ending inside the window, weighted by the part of Δt
        // inside it.
        let t = frame.time();
        let w = (t.min(to) - t0.max(from)).max(0.0);
        if w > 0.0 && t > from {
            if let Some(v) = self.value(frame) {
                self.sum.0 += v * w;
                self.sum.1 += w;
            }
        }
        Ok(())
    }

    fn sample(&mut self, frame: &mut Frame<'_>) -> Result<(), OutputError> {
        match self.value(frame) {
            Some(pressure) => self.series.push(PressureSample {
                time: frame.time(),
                pressure,
            }),
            None => Ok(()),
        }
    }

    fn summary(&self) -> ProbeSummary {
        let hydrostatic = self.hydrostatic;
        let average = self.window.map(|[from, to]| {
            let (sum, covered) = self.sum;
            let mean = if covered > 0.0 { sum / covered } else { 0.0 };
            PressureAverage {
                from,
                to,
                covered,
                mean_pa: mean,
                over_hydrostatic: (hydrostatic > 0.0 && covered > 0.0).then(|| mean / hydrostatic),
            }
        });
        ProbeSummary::Pressure {
            name: self.name.clone(),
            point: self.point,
            hydrostatic_pa: hydrostatic,
            last_pa: self.series.last().map(|s| s.pressure),
            average,
        }
    }

    fn save(&self, e: &mut Encoder) {
        self.series.save(e);
        e.put(&self.sum);
    }

    fn restore(&mut self, d: &mut Decoder<'_>) -> Result<(), RestoreError> {
        self.series.restore(d)?;
        self.sum = d.get()?;
        Ok(())
    }

    fn into_record(self: Box<Self>) -> ProbeRecord {
        ProbeRecord::Pressure {
            name: self.name,
            samples: self.series.into_rows(),
        }
    }
}
