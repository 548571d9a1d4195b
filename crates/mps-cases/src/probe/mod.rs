//! Probes (`docs/method.md` §8): what a run measures, one file per kind.
//!
//! Each kind is a [`Probe`]: built from its [`ProbeSpec`] by [`build`] (the
//! registry), it creates its CSV series, updates itself after every step and
//! at every sampled row, and reduces to its figures in `summary.json`
//! ([`ProbeSummary`]) and to its typed series in memory ([`ProbeRecord`]).
//! The observables themselves are pure functions of the particle state
//! ([`main_body`], [`surface_profile`], [`crest_fit`], [`runup`],
//! [`pressure_at`], [`surge_front`], [`global`], [`wall_force`],
//! [`sech2_fit`]).
//!
//! Elevations are measured above a still-water level passed in (the
//! lattice level of the scene, [`crate::Scene::still_level`]); positions are
//! in m, pressures in Pa, energies in J per metre of depth (the 2D model is
//! a slice of unit depth).

mod body;
mod crest;
mod gauge;
mod global;
mod grid;
mod listed;
mod pressure;
mod profile;
mod runup;
mod surface;
mod surge_front;
mod tracker;
mod wall_force;
mod wave_fit;

use std::path::Path;

use mps_core::Particles;
use serde::Serialize;

use crate::checkpoint::{persist_variants, Decoder, Encoder, Persist, RestoreError};
use crate::output::{OutputError, SeriesWriter};
use crate::scene::{ProbeCheck, ProbeSpec, Scene, SceneError, WallSide};

pub use body::{fluid, fluid_groups, main_body, surface_profile, SurfacePoint, MAIN_BODY_LINK};
pub use crest::{crest, crest_fit, Crest, CrestAt, CrestSpec};
pub use gauge::{GaugeMax, GaugeSample, GaugeSpec};
pub use global::{counts, energy, global, Counts, GlobalProbe, GlobalSample, GlobalSummary};
pub use grid::CellGrid;
pub use pressure::{
    pressure_at, PressureAverage, PressureEstimator, PressureField, PressureSample, PressureSpec,
};
pub use profile::{ProfileAt, ProfileSample, ProfileSpec};
pub use runup::{runup, RunupSample, RunupSpec};
pub use surface::{FluidFraction, SurfaceMethod, FRACTION_RADIUS, WET_FRACTION};
pub use surge_front::{surge_front, FrontAt, SurgeFrontSpec};
pub use wall_force::{hydrostatic_force, wall_force, WallForceSample, WallForceSpec};
pub use wave_fit::{sech2_fit, WaveFit, WaveFitAt, WaveFitSpec};

/// One probe of a run (see the [module docs](self)). The runner calls, in
/// this order: [`sample`](Self::sample) and [`start`](Self::start) at t = 0;
/// then for every step [`before_step`](Self::before_step), the step,
/// [`after_step`](Self::after_step), and [`sample`](Self::sample) when a row
/// is due; [`summary`](Self::summary) and
/// [`into_record`](Self::into_record) at the end. At a checkpoint, between
/// two steps, it calls [`save`](Self::save); a resumed run builds the probe
/// anew and calls [`restore`](Self::restore) instead of `sample` and
/// `start` at t = 0.
pub trait Probe {
    /// Listed times reached at the start of the run.
    fn start(&mut self, _frame: &mut Frame<'_>, _out: &mut Outputs<'_>) -> Result<(), OutputError> {
        Ok(())
    }

    /// Before a step from the frame's time to `end` (the solver's Δt).
    fn before_step(&mut self, _frame: &mut Frame<'_>, _end: f64) {}

    /// After an accepted step from `t0` to the frame's time.
    fn after_step(
        &mut self,
        _frame: &mut Frame<'_>,
        _t0: f64,
        _out: &mut Outputs<'_>,
    ) -> Result<(), OutputError> {
        Ok(())
    }

    /// One row of the probe's series at the frame's time.
    fn sample(&mut self, _frame: &mut Frame<'_>) -> Result<(), OutputError> {
        Ok(())
    }

    /// The probe's figures for `summary.json`.
    fn summary(&self) -> ProbeSummary;

    /// Writes the probe's state at a checkpoint between two steps:
    /// everything its later rows and its figures depend on, the rows it has
    /// recorded included (`docs/method.md` §8.4).
    fn save(&self, e: &mut Encoder);

    /// Restores the state [`save`](Self::save) wrote into a probe just built
    /// from the same spec, and rewrites the rows recorded up to then to its
    /// series, so the files equal those of the run that wrote the state.
    fn restore(&mut self, d: &mut Decoder<'_>) -> Result<(), RestoreError>;

    /// The probe's recorded series.
    fn into_record(self: Box<Self>) -> ProbeRecord;
}

/// The probe of `spec` (the registry of probe kinds): creates its CSV
/// series in `out`.
pub fn build(
    spec: &ProbeSpec,
    ctx: &Context,
    out: &mut Outputs<'_>,
) -> Result<Box<dyn Probe>, OutputError> {
    Ok(match spec {
        ProbeSpec::Crest(s) => Box::new(crest::probe(s, ctx, out)?),
        ProbeSpec::Runup(s) => Box::new(runup::RunupProbe::new(s, ctx, out)?),
        ProbeSpec::Profile(s) => Box::new(profile::ProfileProbe::new(s)),
        ProbeSpec::Gauge(s) => Box::new(gauge::GaugeProbe::new(s, ctx, out)?),
        ProbeSpec::Pressure(s) => Box::new(pressure::PressureProbe::new(s, ctx, out)?),
        ProbeSpec::SurgeFront(s) => Box::new(surge_front::probe(s, ctx, out)?),
        ProbeSpec::WallForce(s) => Box::new(wall_force::WallForceProbe::new(s, ctx, out)?),
        ProbeSpec::WaveFit(s) => Box::new(wave_fit::probe(s, ctx, out)?),
    })
}

impl ProbeSpec {
    /// The checks of the probe's own kind (those shared by every kind, its
    /// name and times, are the scene's).
    pub(crate) fn check(&self, at: &ProbeCheck<'_>) -> Result<(), SceneError> {
        match self {
            ProbeSpec::Crest(_) | ProbeSpec::SurgeFront(_) => Ok(()),
            ProbeSpec::WallForce(s) => s.check(at),
            ProbeSpec::Runup(s) => s.check(at),
            ProbeSpec::Profile(s) => s.check(at),
            ProbeSpec::Gauge(s) => s.check(at),
            ProbeSpec::Pressure(s) => s.check(at),
            ProbeSpec::WaveFit(s) => s.check(at),
        }
    }
}

/// What the probes of a scene share: its geometry and the header lines of
/// their CSV files.
#[derive(Debug, Clone)]
pub struct Context {
    /// Particle spacing l0, m.
    pub l0: f64,
    /// Still-water level of the lattice, m.
    pub still_level: f64,
    /// Still-water depth h, m.
    pub depth: f64,
    /// x of the right wall's particle column, m (the left one's is 0).
    pub right_wall_x: f64,
    /// ρ g, Pa/m.
    pub rho_g: f64,
    /// Scene name.
    pub scene_name: String,
    /// First comment line of every CSV: scene, hash, solver version.
    pub head: String,
}

impl Context {
    /// x of a wall's particle column, m.
    pub fn wall_x(&self, wall: WallSide) -> f64 {
        match wall {
            WallSide::Left => 0.0,
            WallSide::Right => self.right_wall_x,
        }
    }

    /// x of a wall's inner face, m: l0/2 from its particle column, where
    /// the cells of the first fluid column begin.
    pub fn wall_face(&self, wall: WallSide) -> f64 {
        match wall {
            WallSide::Left => 0.5 * self.l0,
            WallSide::Right => self.right_wall_x - 0.5 * self.l0,
        }
    }

    /// The lattice columns between the walls, x = i l0, m.
    pub fn columns(&self) -> impl Iterator<Item = f64> {
        let (l0, n) = (self.l0, (self.right_wall_x / self.l0).round() as i64);
        (1..n).map(move |i| i as f64 * l0)
    }

    /// The context of `scene`, whose hash is `hash`.
    pub fn new(scene: &Scene, hash: &str) -> Self {
        let still_level = scene.still_level();
        Self {
            l0: scene.spacing(),
            still_level,
            depth: scene.fluid.depth,
            right_wall_x: scene.right_wall_x(),
            rho_g: scene.fluid.density * scene.fluid.gravity,
            scene_name: scene.name.clone(),
            head: format!(
                "scene {} ({hash}), mps-cases {}",
                scene.name,
                env!("CARGO_PKG_VERSION")
            ),
        }
    }
}

/// One state of the particles as the probes see it, with the main body and
/// the pressure cells computed once and shared by all probes.
pub struct Frame<'a> {
    particles: &'a Particles,
    time: f64,
    ctx: &'a Context,
    body: Option<Vec<usize>>,
    pressure: Option<PressureField<'a>>,
    fraction: Option<FluidFraction<'a>>,
}

impl<'a> Frame<'a> {
    /// The state `particles` at `time` (s).
    pub fn new(particles: &'a Particles, time: f64, ctx: &'a Context) -> Self {
        Self {
            particles,
            time,
            ctx,
            body: None,
            pressure: None,
            fraction: None,
        }
    }

    /// The particles.
    pub fn particles(&self) -> &'a Particles {
        self.particles
    }

    /// Time of the state, s.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// What the probes share.
    pub fn ctx(&self) -> &'a Context {
        self.ctx
    }

    /// The main body ([`main_body`]).
    pub fn body(&mut self) -> &[usize] {
        let (p, l0) = (self.particles, self.ctx.l0);
        self.body.get_or_insert_with(|| main_body(p, l0))
    }

    /// The interpolated fluid fraction of the main body ([`FluidFraction`]).
    pub fn fraction(&mut self) -> &FluidFraction<'a> {
        if self.fraction.is_none() {
            let (p, l0) = (self.particles, self.ctx.l0);
            let f = FluidFraction::new(p, self.body(), l0);
            self.fraction = Some(f);
        }
        self.fraction.as_ref().expect("just set")
    }

    /// The pressure-carrying particles binned in cells of l0.
    pub fn pressure_field(&mut self) -> &PressureField<'a> {
        let (p, l0) = (self.particles, self.ctx.l0);
        self.pressure
            .get_or_insert_with(|| PressureField::new(p, l0))
    }
}

/// Where the probes write: the output directory, and the list of files
/// written (for `summary.json`).
pub struct Outputs<'a> {
    dir: &'a Path,
    files: &'a mut Vec<String>,
}

impl<'a> Outputs<'a> {
    /// Files in `dir`, recorded in `files`.
    pub fn new(dir: &'a Path, files: &'a mut Vec<String>) -> Self {
        Self { dir, files }
    }

    /// Creates the series `file` (recorded at once, so a stopped run lists
    /// it).
    pub fn series(
        &mut self,
        file: &str,
        comments: &[&str],
        columns: &[(&str, &str)],
    ) -> Result<SeriesWriter, OutputError> {
        let w = SeriesWriter::create_with_comments(self.dir.join(file), comments, columns)?;
        self.files.push(file.to_owned());
        Ok(w)
    }

    /// Writes the whole table `file` (recorded once complete).
    pub fn table(
        &mut self,
        file: &str,
        comments: &[&str],
        columns: &[(&str, &str)],
        rows: impl IntoIterator<Item = Vec<f64>>,
    ) -> Result<(), OutputError> {
        let mut w = SeriesWriter::create_with_comments(self.dir.join(file), comments, columns)?;
        for row in rows {
            w.push(&row)?;
        }
        self.files.push(file.to_owned());
        Ok(())
    }
}

/// A row of a probe series: its values in the CSV's column order.
pub trait Row {
    /// The values, one per column.
    fn values(&self) -> Vec<f64>;
}

/// A series written to CSV and kept in memory, row for row.
#[derive(Debug)]
pub struct Recorded<T> {
    writer: SeriesWriter,
    rows: Vec<T>,
}

impl<T: Row> Recorded<T> {
    /// Rows go to `writer`.
    pub fn new(writer: SeriesWriter) -> Self {
        Self {
            writer,
            rows: Vec::new(),
        }
    }

    /// Writes `row` and keeps it.
    pub fn push(&mut self, row: T) -> Result<(), OutputError> {
        self.writer.push(&row.values())?;
        self.rows.push(row);
        Ok(())
    }

    /// The last row.
    pub fn last(&self) -> Option<&T> {
        self.rows.last()
    }

    /// All rows.
    pub fn into_rows(self) -> Vec<T> {
        self.rows
    }
}

impl<T: Row + Persist> Recorded<T> {
    /// Writes the rows recorded so far (for a checkpoint).
    pub fn save(&self, e: &mut Encoder) {
        e.put(&self.rows);
    }

    /// Reads the rows [`Recorded::save`] wrote and writes them again to
    /// this (new) series.
    pub fn restore(&mut self, d: &mut Decoder<'_>) -> Result<(), RestoreError> {
        let rows: Vec<T> = d.get()?;
        for row in rows {
            self.push(row)?;
        }
        Ok(())
    }
}

/// What each probe reduces to in `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ProbeSummary {
    /// Crest tracker.
    Crest {
        /// Probe name.
        name: String,
        /// Crest at the listed times reached.
        at: Vec<CrestAt>,
        /// Crest at the end of the run.
        last: Option<CrestAt>,
    },
    /// Run-up gauge.
    Runup {
        /// Probe name.
        name: String,
        /// Which wall.
        wall: WallSide,
        /// Maximum run-up R above still water over every step, m.
        max_m: Option<f64>,
        /// R / h.
        max_over_depth: Option<f64>,
        /// Time of the maximum, s.
        time_of_max: Option<f64>,
    },
    /// Surface profiles.
    Profile {
        /// Probe name.
        name: String,
        /// The profiles written.
        at: Vec<ProfileAt>,
    },
    /// Pressure probe.
    Pressure {
        /// Probe name.
        name: String,
        /// The point, m.
        point: [f64; 2],
        /// Hydrostatic pressure ρ g (still level − y) at the point, Pa.
        hydrostatic_pa: f64,
        /// Pressure at the end of the run, Pa.
        last_pa: Option<f64>,
        /// Time average, if a window was given.
        average: Option<PressureAverage>,
    },
    /// Surge front.
    SurgeFront {
        /// Probe name.
        name: String,
        /// Front at the listed times reached.
        at: Vec<FrontAt>,
        /// Front at the end of the run.
        last: Option<FrontAt>,
    },
    /// Wave gauges.
    Gauge {
        /// Probe name.
        name: String,
        /// The highest water at each gauge, in the order of the spec.
        gauges: Vec<GaugeMax>,
    },
    /// Force of the water on a wall.
    WallForce {
        /// Probe name.
        name: String,
        /// Which wall.
        wall: WallSide,
        /// Largest force over every step, N/m.
        max_n_per_m: Option<f64>,
        /// Time of the maximum, s.
        time_of_max: Option<f64>,
        /// ρ g h² / 2 at the still level h of the lattice, N/m.
        hydrostatic_n_per_m: f64,
        /// Largest force / the hydrostatic one (absent on a dry bed).
        max_over_hydrostatic: Option<f64>,
        /// Force at the end of the run, N/m.
        last: Option<f64>,
    },
    /// Solitary-wave fit.
    WaveFit {
        /// Probe name.
        name: String,
        /// Fit at the listed times reached.
        at: Vec<WaveFitAt>,
        /// Fit at the end of the run.
        last: Option<WaveFitAt>,
    },
}

/// The series a probe recorded, typed: the rows of its CSV file(s).
#[derive(Debug, Clone, PartialEq)]
pub enum ProbeRecord {
    /// Crest tracker: the crest at every sampled row.
    Crest {
        /// Probe name.
        name: String,
        /// The rows of `NAME.csv`.
        samples: Vec<CrestAt>,
    },
    /// Run-up gauge: run-up and its running maximum at every sampled row.
    Runup {
        /// Probe name.
        name: String,
        /// The rows of `NAME.csv`.
        samples: Vec<RunupSample>,
    },
    /// Surface profiles at the listed times.
    Profile {
        /// Probe name.
        name: String,
        /// One per `NAME_tT.TTTT.csv`.
        profiles: Vec<ProfileSample>,
    },
    /// Pressure probe: the pressure at every sampled row.
    Pressure {
        /// Probe name.
        name: String,
        /// The rows of `NAME.csv`.
        samples: Vec<PressureSample>,
    },
    /// Surge front: the front at every sampled row.
    SurgeFront {
        /// Probe name.
        name: String,
        /// The rows of `NAME.csv`.
        samples: Vec<FrontAt>,
    },
    /// Wave gauges: η at every gauge at every sampled row.
    Gauge {
        /// Probe name.
        name: String,
        /// The gauges' x, m.
        x: Vec<f64>,
        /// The rows of `NAME.csv`.
        samples: Vec<GaugeSample>,
        /// The highest water at each gauge.
        maxima: Vec<GaugeMax>,
    },
    /// Wall force: the force and its running maximum at every sampled row.
    WallForce {
        /// Probe name.
        name: String,
        /// The rows of `NAME.csv`.
        samples: Vec<WallForceSample>,
    },
    /// Solitary-wave fit: the fitted wave at every sampled row.
    WaveFit {
        /// Probe name.
        name: String,
        /// The rows of `NAME.csv`.
        samples: Vec<WaveFitAt>,
    },
}

impl ProbeRecord {
    /// The probe's name.
    pub fn name(&self) -> &str {
        match self {
            ProbeRecord::Crest { name, .. }
            | ProbeRecord::Runup { name, .. }
            | ProbeRecord::Profile { name, .. }
            | ProbeRecord::Pressure { name, .. }
            | ProbeRecord::SurgeFront { name, .. }
            | ProbeRecord::Gauge { name, .. } => name,
            ProbeRecord::WallForce { name, .. } | ProbeRecord::WaveFit { name, .. } => name,
        }
    }
}

/// Component `col` of the solution of m x = r by Cramer's rule, given
/// det = det m (≠ 0): the 3×3 least-squares fits of the crest and pressure
/// probes.
pub(crate) fn cramer(
    m: &nalgebra::Matrix3<f64>,
    r: &nalgebra::Vector3<f64>,
    det: f64,
    col: usize,
) -> f64 {
    let mut mc = *m;
    mc.set_column(col, r);
    mc.determinant() / det
}

#[cfg(test)]
mod tests;

// Field by field with a variant tag first, as `persist_fields!` does for
// structs: a stored run's summary reads back equal (`crate::stored`).
persist_variants!(ProbeSummary {
    0 => Crest { name, at, last },
    1 => Runup { name, wall, max_m, max_over_depth, time_of_max },
    2 => Profile { name, at },
    3 => Pressure { name, point, hydrostatic_pa, last_pa, average },
    4 => SurgeFront { name, at, last },
    5 => Gauge { name, gauges },
    6 => WallForce {
        name,
        wall,
        max_n_per_m,
        time_of_max,
        hydrostatic_n_per_m,
        max_over_hydrostatic,
        last,
    },
    7 => WaveFit { name, at, last },
});

persist_variants!(ProbeRecord {
    0 => Crest { name, samples },
    1 => Runup { name, samples },
    2 => Profile { name, profiles },
    3 => Pressure { name, samples },
    4 => SurgeFront { name, samples },
    5 => Gauge { name, x, samples, maxima },
    6 => WallForce { name, samples },
    7 => WaveFit { name, samples },
});
