//! How large a run is, estimated from the scene's geometry before any
//! particle is built, and the guard that refuses a run the machine cannot
//! hold (`docs/method.md` §7).

use super::{InitialCondition, Scene, SceneError};
use mps_core::{Projection, TimeStep};

/// Memory of a run per particle, bytes, by projection: measured on
/// `runup_wall` at 48.7 k particles (peak resident set 1.6 KB per particle
/// with the approximate projection, 7.1 KB with the exact one), rounded up.
const BYTES_PER_PARTICLE_APPROXIMATE: f64 = 2048.0;
/// See [`BYTES_PER_PARTICLE_APPROXIMATE`].
const BYTES_PER_PARTICLE_EXACT: f64 = 8192.0;
/// Memory of a run that does not grow with its particles, bytes.
const BASE_BYTES: f64 = 16.0 * 1024.0 * 1024.0;

/// The size of a scene's run, estimated from its geometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SizeEstimate {
    /// Fluid particles (from the initial water's area over l0²).
    pub fluid: f64,
    /// Wall and dummy particles (counted exactly from the lattice).
    pub boundary: f64,
    /// Peak memory of the run, bytes.
    pub bytes: f64,
    /// Time steps: end time over the largest Δt, a lower bound for an
    /// adaptive step (whose steps are at most that long).
    pub steps: f64,
}

impl SizeEstimate {
    /// All particles.
    pub fn particles(&self) -> f64 {
        self.fluid + self.boundary
    }

    /// Particles × steps: the cost of the run.
    pub fn particle_steps(&self) -> f64 {
        self.particles() * self.steps
    }

    /// Refuses a run whose estimated memory exceeds `available` bytes.
    pub fn fits(&self, available: f64, file: &str) -> Result<(), SceneError> {
        if self.bytes <= available {
            return Ok(());
        }
        let shrink = (self.bytes / available).sqrt();
        Err(SceneError::Invalid {
            file: file.to_owned(),
            key: "numerics.particle_spacing".into(),
            message: format!(
                "this run would need about {:.3e} particles and {} of memory, but {} is available: raise the spacing about {shrink:.1}-fold (or shrink the domain)",
                self.particles(),
                gib(self.bytes),
                gib(available)
            ),
        })
    }
}

/// `bytes` in GiB, for messages.
pub fn gib(bytes: f64) -> String {
    format!("{:.2} GiB", bytes / (1024.0 * 1024.0 * 1024.0))
}

impl Scene {
    /// The size of this scene's run, without building it: the fluid from
    /// the area of the initial water, the walls and dummies from the
    /// lattice of [`Scene::tank`], the memory at the measured bytes per
    /// particle of the projection.
    pub fn size_estimate(&self) -> SizeEstimate {
        let l0 = self.spacing();
        let width = self.domain.width;
        let h = self.fluid.depth;
        let area = match self.fluid.initial {
            InitialCondition::StillWater => width * h,
            InitialCondition::SolitaryWave {
                height, crest_x, ..
            } => {
                // ∫₀^W H sech²((x − x0) / k) dx = H k [tanh((W − x0)/k) + tanh(x0/k)].
                let k = self.solitary().expect("a solitary wave").0.length_scale();
                width * h + height * k * (((width - crest_x) / k).tanh() + (crest_x / k).tanh())
            }
            InitialCondition::DamBreak {
                column_width,
                column_height,
            } => column_width * column_height + (width - column_width).max(0.0) * h,
        };
        let fluid = area / (l0 * l0);
        // The lattice of `Tank::add_walls`: (nx + 1 + 2m) (ny + 1 + m)
        // points, less the (nx − 1) ny inside the tank.
        let (nx, ny) = ((width / l0).round(), (self.domain.wall_height / l0).round());
        let m = self.dummy_layers() as f64;
        let boundary = (nx + 1.0 + 2.0 * m) * (ny + 1.0 + m) - (nx - 1.0).max(0.0) * ny;
        let per = match self.numerics.method.ppe.projection {
            Projection::Approximate => BYTES_PER_PARTICLE_APPROXIMATE,
            Projection::Exact { .. } => BYTES_PER_PARTICLE_EXACT,
        };
        let dt = match self.numerics.method.time_step {
            TimeStep::Fixed { dt, .. } => Some(dt),
            TimeStep::Adaptive { .. } => self.max_dt(),
        };
        SizeEstimate {
            fluid,
            boundary,
            bytes: BASE_BYTES + per * (fluid + boundary),
            steps: dt.map_or(0.0, |dt| (self.numerics.end_time / dt).ceil()),
        }
    }
}

/// The memory available to a new process, bytes: `MemAvailable` of
/// `/proc/meminfo`. None where that cannot be read (the guard is then off).
pub fn available_memory() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024.0)
}
