//! Validation of a scene: one check per table, in a fixed order, each
//! message naming the key and what to change; then the solver's own checks.

use std::collections::HashSet;

use mps_core::{ConfigError, TimeStep, ValidConfig};

use super::{
    InitialCondition, Scene, SceneError, Warning, BREAKING_LIMIT, COURANT_LIMIT,
    COURANT_RECOMMENDED, MIN_PARTICLES_PER_HEIGHT, TAIL_FRACTION,
};

impl Scene {
    /// Checks every value; returns the warnings, or the first error. Each
    /// message names the file and the key, and says what to change.
    pub fn validate(&self) -> Result<Vec<Warning>, SceneError> {
        self.checked().map(|(_, warnings)| warnings)
    }

    /// The one place a scene is checked: its own rules, then the solver's
    /// ([`SolverConfig::validate`]), whose errors are named by scene key.
    pub(super) fn checked(&self) -> Result<(ValidConfig, Vec<Warning>), SceneError> {
        let mut v = Validator {
            file: self.file_label(),
            warnings: Vec::new(),
        };
        self.check_name(&mut v)?;
        self.check_numerics(&mut v)?;
        self.check_fluid(&mut v)?;
        self.check_domain(&mut v)?;
        self.check_depth(&mut v)?;
        self.check_wall_height(&mut v)?;
        self.check_initial(&mut v)?;
        self.check_output(&mut v)?;
        self.check_time_step(&mut v)?;
        self.check_probes(&mut v)?;
        let config = self
            .solver_config()
            .validate()
            .map_err(|e| v.error(scene_key(&e), e.message))?;
        Ok((config, v.warnings))
    }

    /// `name`: a valid directory name.
    fn check_name(&self, v: &mut Validator) -> Result<(), SceneError> {
        let name_ok = !self.name.is_empty()
            && self
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'))
            && self.name != "."
            && self.name != "..";
        if !name_ok {
            return Err(v.error(
                "name",
                format!(
                    "{:?} must be non-empty and use only letters, digits, `_`, `-` and `.` (it names the output directory)",
                    self.name
                ),
            ));
        }
        Ok(())
    }

    /// `[numerics]`: the spacing and the end time.
    fn check_numerics(&self, v: &mut Validator) -> Result<(), SceneError> {
        v.positive("numerics.particle_spacing", self.spacing(), "m")?;
        v.positive("numerics.end_time", self.numerics.end_time, "s")?;
        Ok(())
    }

    /// `[fluid]`: density and gravity.
    fn check_fluid(&self, v: &mut Validator) -> Result<(), SceneError> {
        v.positive("fluid.density", self.fluid.density, "kg/m³")?;
        v.positive("fluid.gravity", self.fluid.gravity, "m/s²")?;
        Ok(())
    }

    /// `[domain]`: its sizes, and enough spacings across the tank.
    fn check_domain(&self, v: &mut Validator) -> Result<(), SceneError> {
        let l0 = self.spacing();
        v.positive("domain.width", self.domain.width, "m")?;
        v.positive("domain.wall_height", self.domain.wall_height, "m")?;
        if let Some(room) = self.domain.headroom {
            if !(room.is_finite() && room >= 0.0) {
                return Err(v.error(
                    "domain.headroom",
                    format!("must be finite and >= 0 m, got {room}"),
                ));
            }
        }
        let width = self.domain.width;
        let columns = width / l0;
        if columns < 2.0 * MIN_PARTICLES_PER_HEIGHT {
            return Err(v.error(
                "numerics.particle_spacing",
                format!(
                    "{l0} m gives only {columns:.1} spacings across the {width} m tank; use at most {:.4} m",
                    width / (2.0 * MIN_PARTICLES_PER_HEIGHT)
                ),
            ));
        }
        if (columns - columns.round()).abs() > 1e-6 {
            v.warn(
                "domain.width",
                format!(
                    "{width} m is not a multiple of the spacing {l0} m: the right wall sits at x = {:.6} m",
                    self.right_wall_x()
                ),
            );
        }
        Ok(())
    }

    /// `fluid.depth`: allowed for the initial condition, and resolved.
    fn check_depth(&self, v: &mut Validator) -> Result<(), SceneError> {
        let l0 = self.spacing();
        let h = self.fluid.depth;
        let dam = matches!(self.fluid.initial, InitialCondition::DamBreak { .. });
        if !h.is_finite() || h < 0.0 || (h == 0.0 && !dam) {
            return Err(v.error(
                "fluid.depth",
                format!("must be > 0 m (0 is allowed only for a dam break on a dry bed), got {h}"),
            ));
        }
        if h > 0.0 {
            let rows = h / l0;
            if rows < MIN_PARTICLES_PER_HEIGHT {
                return Err(v.error(
                    "numerics.particle_spacing",
                    format!(
                        "{l0} m resolves the depth {h} m with only {rows:.1} particles; use at most {:.4} m (h / {MIN_PARTICLES_PER_HEIGHT})",
                        h / MIN_PARTICLES_PER_HEIGHT
                    ),
                ));
            }
            if (rows - rows.round()).abs() > 1e-6 {
                v.warn(
                    "fluid.depth",
                    format!(
                        "{h} m is not a multiple of the spacing {l0} m ({rows:.3} rows): the still-water surface of the lattice is at y = {:.6} m, and probes measure elevations from there",
                        self.still_level()
                    ),
                );
            }
        }
        Ok(())
    }

    /// `domain.wall_height`: above the highest initial water level.
    fn check_wall_height(&self, v: &mut Validator) -> Result<(), SceneError> {
        let level = self.max_initial_level();
        if self.domain.wall_height <= level {
            return Err(v.error(
                "domain.wall_height",
                format!(
                    "{} m is not above the highest initial water level {level:.4} m; raise it (run-up needs room: for a solitary wave about h + 2.5 H)",
                    self.domain.wall_height
                ),
            ));
        }
        Ok(())
    }

    /// `fluid.initial`: the solitary wave's or the dam break's parameters.
    fn check_initial(&self, v: &mut Validator) -> Result<(), SceneError> {
        match self.fluid.initial {
            InitialCondition::StillWater => Ok(()),
            InitialCondition::SolitaryWave {
                height, crest_x, ..
            } => {
                self.check_wave_height(v, height)?;
                self.check_wave_fits(v, crest_x)?;
                self.warn_truncated_wave(v);
                Ok(())
            }
            InitialCondition::DamBreak {
                column_width,
                column_height,
            } => self.check_dam_break(v, column_width, column_height),
        }
    }

    /// The dam break's water column: positive, resolved, fitting the tank
    /// and above the wet bed.
    fn check_dam_break(
        &self,
        v: &mut Validator,
        column_width: f64,
        column_height: f64,
    ) -> Result<(), SceneError> {
        let (l0, width, h) = (self.spacing(), self.domain.width, self.fluid.depth);
        v.positive("fluid.initial.column_width", column_width, "m")?;
        v.positive("fluid.initial.column_height", column_height, "m")?;
        if column_width > width - l0 {
            return Err(v.error(
                        "fluid.initial.column_width",
                        format!(
                            "{column_width} m does not fit the {width} m tank with room to flow; make it at most {:.4} m or widen domain.width",
                            width - l0
                        ),
                    ));
        }
        for (key, size) in [
            ("fluid.initial.column_width", column_width),
            ("fluid.initial.column_height", column_height),
        ] {
            let n = size / l0;
            if n < MIN_PARTICLES_PER_HEIGHT {
                return Err(v.error(
                            "numerics.particle_spacing",
                            format!(
                                "{l0} m resolves {key} = {size} m with only {n:.1} particles; use at most {:.4} m",
                                size / MIN_PARTICLES_PER_HEIGHT
                            ),
                        ));
            }
        }
        if h >= column_height {
            return Err(v.error(
                        "fluid.depth",
                        format!(
                            "the wet-bed depth {h} m must be below the column height {column_height} m (0 for a dry bed)"
                        ),
                    ));
        }
        Ok(())
    }

    /// `[output]`: the directory and the intervals.
    fn check_output(&self, v: &mut Validator) -> Result<(), SceneError> {
        if self
            .output
            .directory
            .as_ref()
            .is_some_and(|d| d.as_os_str().is_empty())
        {
            return Err(v.error(
                "output.directory",
                "is empty; omit it for out/<name>".into(),
            ));
        }
        for (key, value) in [
            ("output.snapshot_interval", self.output.snapshot_interval),
            ("output.sample_interval", self.output.sample_interval),
            (
                "output.checkpoint_interval",
                self.output.checkpoint_interval,
            ),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(v.error(
                    key,
                    format!(
                        "must be finite and >= 0 s (0: {}), got {value}",
                        match key {
                            "output.snapshot_interval" => "no snapshots",
                            "output.checkpoint_interval" => "no checkpoints",
                            _ => "every step",
                        }
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The solitary wave's height H: positive, resolved by the spacing;
    /// above the breaking limit only a warning.
    fn check_wave_height(&self, v: &mut Validator, big_h: f64) -> Result<(), SceneError> {
        let (l0, h) = (self.spacing(), self.fluid.depth);
        v.positive("fluid.initial.height", big_h, "m")?;
        let per_height = big_h / l0;
        if per_height < MIN_PARTICLES_PER_HEIGHT {
            return Err(v.error(
                "numerics.particle_spacing",
                format!(
                    "{l0} m is too coarse for the wave height H = {big_h} m: it gets {per_height:.2} particles per wave height, at least {MIN_PARTICLES_PER_HEIGHT} are needed; use a spacing of at most {:.4} m",
                    big_h / MIN_PARTICLES_PER_HEIGHT
                ),
            ));
        }
        let ratio = big_h / h;
        if ratio > BREAKING_LIMIT {
            v.warn(
                "fluid.initial.height",
                format!(
                    "H/h = {ratio:.3} exceeds the breaking limit {BREAKING_LIMIT}: no solitary wave of permanent form exists, expect breaking"
                ),
            );
        }
        Ok(())
    }

    /// The solitary wave's crest position x0: the part above H/2 inside the
    /// tank.
    fn check_wave_fits(&self, v: &mut Validator, x0: f64) -> Result<(), SceneError> {
        let width = self.right_wall_x();
        if !x0.is_finite() {
            return Err(v.error("fluid.initial.crest_x", format!("must be finite, got {x0}")));
        }
        let (wave, _) = self.solitary().expect("a solitary wave");
        let k = wave.length_scale();
        // Half-width at η = H/2: cosh² = 2.
        let half = k * (2f64.sqrt()).acosh();
        if x0 - half < 0.0 || x0 + half > width {
            let fits = 2.0 * half <= width;
            let advice = if fits {
                format!(
                    "put the crest between {:.3} m and {:.3} m",
                    half,
                    width - half
                )
            } else {
                format!(
                    "the wave's upper half is {:.3} m wide: widen domain.width beyond that",
                    2.0 * half
                )
            };
            return Err(v.error(
                "fluid.initial.crest_x",
                format!(
                    "the wave does not fit the tank: with the crest at x0 = {x0} m the part above H/2 spans {:.3}..{:.3} m, outside 0..{width:.3} m; {advice}",
                    x0 - half,
                    x0 + half
                ),
            ));
        }
        Ok(())
    }

    /// Warns when the solitary wave's tails are cut by a wall.
    fn warn_truncated_wave(&self, v: &mut Validator) {
        let width = self.right_wall_x();
        let (wave, _) = self.solitary().expect("a solitary wave");
        let (big_h, x0) = (wave.height, wave.crest_x);
        let k = wave.length_scale();
        // Tails: warn when η at a wall exceeds TAIL_FRACTION H.
        let tail = wave.tail_distance(TAIL_FRACTION);
        let at_left = wave.eta(0.0) / big_h;
        let at_right = wave.eta(width) / big_h;
        if at_left > TAIL_FRACTION || at_right > TAIL_FRACTION {
            // ∫ sech² = k tanh: the share of the wave's excess volume inside.
            let inside = 0.5 * (((width - x0) / k).tanh() + (x0 / k).tanh());
            v.warn(
                "fluid.initial.crest_x",
                format!(
                    "the wave is truncated: η = {:.1} % of H at the left wall, {:.1} % at the right wall ({:.0} % of its volume is inside); its tails reach {} % of H {tail:.2} m from the crest, so a whole wave needs x0 in {tail:.2}..{:.2} m{}",
                    100.0 * at_left,
                    100.0 * at_right,
                    100.0 * inside,
                    100.0 * TAIL_FRACTION,
                    width - tail,
                    if 2.0 * tail > width {
                        format!(" (impossible in this {width:.2} m tank)")
                    } else {
                        String::new()
                    }
                ),
            );
        }
    }

    fn check_time_step(&self, v: &mut Validator) -> Result<(), SceneError> {
        match self.numerics.method.time_step {
            TimeStep::Adaptive {
                courant,
                max_dt,
                viscous_number,
            } => {
                v.positive("numerics.time_step.courant", courant, "")?;
                if courant > COURANT_LIMIT {
                    return Err(v.error(
                        "numerics.time_step.courant",
                        format!(
                            "Cr = {courant} is above the stability limit {COURANT_LIMIT}; use at most {COURANT_LIMIT} (docs/method.md §3.6 recommends {COURANT_RECOMMENDED})"
                        ),
                    ));
                }
                if courant > COURANT_RECOMMENDED {
                    v.warn(
                        "numerics.time_step.courant",
                        format!(
                            "Cr = {courant} is above the recommended {COURANT_RECOMMENDED} (docs/method.md §3.6); expect noisier pressure"
                        ),
                    );
                }
                if let Some(dt) = max_dt {
                    v.positive("numerics.time_step.max_dt", dt, "s")?;
                }
                v.positive("numerics.time_step.viscous_number", viscous_number, "")?;
            }
            TimeStep::Fixed { dt, max_courant } => {
                v.positive("numerics.time_step.dt", dt, "s")?;
                v.positive("numerics.time_step.max_courant", max_courant, "")?;
                if max_courant > COURANT_LIMIT {
                    return Err(v.error(
                        "numerics.time_step.max_courant",
                        format!(
                            "{max_courant} is above the stability limit {COURANT_LIMIT}; use at most {COURANT_LIMIT}"
                        ),
                    ));
                }
                let speed = self.velocity_scale();
                let estimate = dt * speed / self.spacing();
                if estimate > max_courant {
                    v.warn(
                        "numerics.time_step.dt",
                        format!(
                            "Δt = {dt} s with the velocity scale {speed:.3} m/s (free fall from the highest water level, or the initial speed) gives Cr ≈ {estimate:.3} > max_courant = {max_courant}: the run will likely stop; use Δt ≤ {:.3e} s or the adaptive step",
                            max_courant * self.spacing() / speed
                        ),
                    );
                }
            }
        }
        Ok(())
    }

    /// A velocity scale of the flow, m/s: the larger of the free-fall speed
    /// sqrt(2 g h_max) and the initial speed (for the fixed-Δt check).
    pub fn velocity_scale(&self) -> f64 {
        let fall = (2.0 * self.fluid.gravity * self.max_initial_level()).sqrt();
        let initial = match self.solitary() {
            Some((wave, field)) => {
                let crest = (wave.crest_x, wave.depth + wave.height);
                let (u, v) = wave.velocity(field, self.fluid.gravity, crest.0, crest.1);
                u.hypot(v)
            }
            None => 0.0,
        };
        fall.max(initial)
    }

    fn check_probes(&self, v: &mut Validator) -> Result<(), SceneError> {
        let mut names = HashSet::new();
        let end = self.numerics.end_time;
        for (i, probe) in self.probes.iter().enumerate() {
            let at = ProbeCheck {
                scene: self,
                v,
                index: i,
            };
            let name = probe.name();
            let ok = !name.is_empty()
                && name != "global"
                && name != "summary"
                && name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-'));
            if !ok {
                return Err(at.error(
                    "name",
                    format!(
                        "{name:?} must be non-empty, use only letters, digits, `_` and `-` (it is a file name), and not be `global` or `summary`"
                    ),
                ));
            }
            if !names.insert(name.to_owned()) {
                return Err(at.error(
                    "name",
                    format!("{name:?} is used by an earlier probe; names must be distinct (they name the CSV files)"),
                ));
            }
            for &t in probe.times() {
                if !(t.is_finite() && (0.0..=end).contains(&t)) {
                    return Err(at.error(
                        "times",
                        format!("time {t} s is outside the run 0..{end} s (numerics.end_time)"),
                    ));
                }
            }
            probe.check(&at)?;
        }
        Ok(())
    }
}

/// The scene key of a solver option: the fluid's and the spacing's have
/// their own tables, the method's are keys of `[numerics]`.
fn scene_key(e: &ConfigError) -> String {
    match e.field.as_str() {
        "l0" => "numerics.particle_spacing".into(),
        "density" | "gravity" => format!("fluid.{}", e.field),
        field if field.starts_with("walls") => "numerics.wall_faces".into(),
        field if field.starts_with("bounds") => "domain".into(),
        field => format!("numerics.{field}"),
    }
}

/// What the checks of one probe see: the scene, and the probe's place in
/// its `probes` list (which names the keys of its errors).
pub(crate) struct ProbeCheck<'a> {
    /// The scene of the probe.
    pub(crate) scene: &'a Scene,
    v: &'a Validator,
    index: usize,
}

impl ProbeCheck<'_> {
    /// The error of `field` of this probe's table, `probes[i].field`.
    pub(crate) fn error(&self, field: &str, message: String) -> SceneError {
        self.v
            .error(format!("probes[{}].{field}", self.index), message)
    }
}

/// Collects the warnings of a validation and builds its errors.
struct Validator {
    file: String,
    warnings: Vec<Warning>,
}

impl Validator {
    fn error(&self, key: impl Into<String>, message: String) -> SceneError {
        SceneError::Invalid {
            file: self.file.clone(),
            key: key.into(),
            message,
        }
    }

    fn warn(&mut self, key: &str, message: String) {
        self.warnings.push(Warning {
            key: key.into(),
            message,
        });
    }

    fn positive(&self, key: &str, value: f64, unit: &str) -> Result<(), SceneError> {
        if value.is_finite() && value > 0.0 {
            Ok(())
        } else {
            let unit = if unit.is_empty() {
                String::new()
            } else {
                format!(" {unit}")
            };
            Err(self.error(key, format!("must be finite and > 0{unit}, got {value}")))
        }
    }
}
