//! Scene files: defaults, overrides, validation errors and warnings, build.

use mps_cases::scene::{InitialCondition, SolitaryProfile, SolitaryVelocity, COURANT_LIMIT};
use mps_cases::{Scene, SceneError};
use mps_core::geometry::ColumnFill;
use mps_core::{Kind, Method, SourceTerm, TimeStep, Viscosity};

/// A small solitary-wave scene that validates without warnings; tests change
/// it with overrides.
const BASE: &str = r#"
name = "test"

[domain]
width = 6.0
wall_height = 1.0

[fluid]
depth = 0.4
initial = { kind = "solitary_wave", height = 0.12, crest_x = 3.0 }

[numerics]
particle_spacing = 0.02
end_time = 0.5
"#;

fn base() -> Scene {
    Scene::from_toml_str(BASE).expect("base scene parses")
}

fn with(sets: &[&str]) -> Scene {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Scene::from_toml_str_with(BASE, &sets, None).expect("overrides apply")
}

/// The validation error of a scene: (key, message).
fn invalid(scene: &Scene) -> (String, String) {
    match scene.validate() {
        Err(SceneError::Invalid { key, message, .. }) => (key, message),
        other => panic!("expected a validation error, got {other:?}"),
    }
}

#[test]
fn defaults_are_filled_in() {
    let s = base();
    assert_eq!(s.fluid.density, 1000.0);
    assert_eq!(s.fluid.gravity, 9.81);
    assert_eq!(s.numerics.method.surface_beta, 0.97);
    // The consistent scheme's start (docs/method.md §6, §7.7).
    assert!(matches!(
        s.fluid.initial,
        InitialCondition::SolitaryWave {
            velocity: SolitaryVelocity::DivergenceFree,
            profile: SolitaryProfile::Serre,
            columns: ColumnFill::Stretched,
            ..
        }
    ));
    assert_eq!(s.numerics.method.viscosity, Viscosity::None);
    // The method defaults are mps-core's: the consistent scheme.
    assert_eq!(
        s.numerics.method,
        Method {
            time_step: s.numerics.method.time_step,
            ..Method::default()
        }
    );
    assert!(!s.numerics.method.ppe.clamp_negative);
    assert!(s.numerics.method.ppe.is_exact() && s.numerics.method.initial_projection);
    assert_eq!(s.numerics.method.ppe.relaxation, 1.0);
    assert_eq!(
        s.numerics.method.ppe.source,
        SourceTerm::Mixed { gamma: 0.2 }
    );
    assert_eq!(s.output.sample_interval, 0.01);
    assert_eq!(s.output_dir(), std::path::Path::new("out/test"));
    // Δt_max = Cr l0 / sqrt(g (h + H)).
    let want = 0.1 * 0.02 / (9.81f64 * 0.52).sqrt();
    assert!((s.max_dt().unwrap() - want).abs() < 1e-15);
    let cfg = s.solver_config();
    match cfg.time_step {
        TimeStep::Adaptive {
            courant, max_dt, ..
        } => {
            assert_eq!(courant, 0.1);
            assert!((max_dt.unwrap() - want).abs() < 1e-15);
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(s.validate().unwrap(), vec![]);
}

#[test]
fn resolved_scene_round_trips_through_toml() {
    let s = base().resolved();
    let back = Scene::from_toml_str(&s.to_toml()).unwrap();
    assert_eq!(back, s);
    // And its hash is deterministic.
    assert_eq!(
        mps_cases::run::scene_hash(&s),
        mps_cases::run::scene_hash(&back)
    );
}

/// A resolved scene states the density reference's relaxation rate it runs
/// with (method §4.4), set or not.
#[test]
fn a_resolved_scene_writes_out_the_reference_relaxation() {
    let rate = mps_core::Projection::exact().reference_relaxation();
    assert!(rate > 0.0);
    let line = format!("reference_relaxation = {rate:?}");
    let s = base();
    assert!(!s.to_toml().contains("reference_relaxation"));
    assert!(
        s.resolved().to_toml().contains(&line),
        "{}",
        s.resolved().to_toml()
    );
    let set = Scene::from_toml_str_with(
        BASE,
        &["numerics.ppe.projection={kind=\"exact\",density_reference=\"lattice\"}".into()],
        None,
    )
    .unwrap();
    assert!(set
        .resolved()
        .to_toml()
        .contains("reference_relaxation = 0.0"));
}

#[test]
fn unknown_keys_are_errors_naming_the_key() {
    for (text, key) in [
        (format!("{BASE}\nspeed = 3\n"), "speed"),
        (
            BASE.replace("end_time = 0.5", "end_time = 0.5\ncourant = 0.2"),
            "courant",
        ),
        (
            BASE.replace("crest_x = 3.0", "crest_x = 3.0, heigth = 1"),
            "heigth",
        ),
        // Inside mps-core's tagged enums too.
        (
            BASE.replace(
                "end_time = 0.5",
                "end_time = 0.5\nviscosity = { kind = \"laminar\", nu = 1e-6, nu_t = 0.002 }",
            ),
            "nu_t",
        ),
        // A unit variant with a stray field: serde ignores it, the scene
        // check does not.
        (
            BASE.replace(
                "end_time = 0.5",
                "end_time = 0.5\nppe = { source = { kind = \"number_density\", gamma = 0.2 } }",
            ),
            "numerics.ppe.source.gamma",
        ),
    ] {
        let err = Scene::from_toml_str(&text).unwrap_err().to_string();
        assert!(err.contains(key), "{err}");
        assert!(err.contains("<string>"), "{err}");
    }
}

#[test]
fn overrides_set_dotted_keys() {
    let s = with(&["numerics.particle_spacing=0.01"]);
    assert_eq!(s.spacing(), 0.01);
    // A nested field absent from the file (defaults filled in first).
    let s = with(&["numerics.radii.laplacian=4.0"]);
    assert_eq!(s.numerics.method.radii.laplacian, 4.0);
    assert_eq!(s.numerics.method.radii.number_density, 3.1);
    // An inline table switches a tagged enum.
    let s = with(&[r#"numerics.viscosity={ kind = "constant_eddy", nu_t = 0.002 }"#]);
    assert_eq!(
        s.numerics.method.viscosity,
        Viscosity::ConstantEddy {
            nu: 1e-6,
            nu_t: 0.002
        }
    );
    // A bare word is a string; an integer is accepted for a float.
    let s = with(&["numerics.kernel=koshizuka1996", "domain.width=5"]);
    assert_eq!(s.numerics.method.kernel, mps_core::Kernel::Koshizuka1996);
    assert_eq!(s.domain.width, 5.0);
    // Switching the wave velocity and the time-step rule.
    let s = with(&[
        "fluid.initial.velocity=mass_consistent",
        r#"numerics.time_step={kind="fixed", dt=1e-4}"#,
    ]);
    assert!(matches!(
        s.fluid.initial,
        InitialCondition::SolitaryWave {
            velocity: SolitaryVelocity::MassConsistent,
            ..
        }
    ));
    assert_eq!(
        s.numerics.method.time_step,
        TimeStep::Fixed {
            dt: 1e-4,
            max_courant: 0.5
        }
    );
}

#[test]
fn overrides_index_probe_lists() {
    let text =
        format!("{BASE}\n[[probes]]\nkind = \"pressure\"\nname = \"p\"\npoint = [1.0, 0.0]\n");
    let mut s = Scene::from_toml_str(&text).unwrap();
    s.apply_override("probes.0.radius=3").unwrap();
    match &s.probes[0] {
        mps_cases::scene::ProbeSpec::Pressure(p) => assert_eq!(p.radius, 3.0),
        other => panic!("{other:?}"),
    }
    // The form error messages name a probe's keys in works as well.
    s.apply_override("probes[0].radius=2.5").unwrap();
    match &s.probes[0] {
        mps_cases::scene::ProbeSpec::Pressure(p) => assert_eq!(p.radius, 2.5),
        other => panic!("{other:?}"),
    }
    for spec in [
        "probes[0.radius=3",
        "probes]0[.radius=3",
        "probes[[0]].radius=3",
    ] {
        let err = s.apply_override(spec).unwrap_err().to_string();
        assert!(err.contains("unmatched bracket"), "{spec}: {err}");
    }
    let err = s
        .apply_override("probes.4.radius=3")
        .unwrap_err()
        .to_string();
    assert!(err.contains("out of range"), "{err}");
    let err = s
        .apply_override("probes.x.radius=3")
        .unwrap_err()
        .to_string();
    assert!(err.contains("is a list"), "{err}");
}

#[test]
fn bad_overrides_are_errors_naming_the_key() {
    let mut s = base();
    let before = s.clone();
    for (spec, needle) in [
        ("numerics.particle_spacin=0.01", "particle_spacin"),
        ("numerics.ppe.source.gama=0.1", "gama"),
        ("numerics.particle_spacing.x=1", "numerics.particle_spacing"),
        ("numerics.particle_spacing", "KEY=VALUE"),
        ("=3", "key"),
        ("numerics.end_time=[1, ", "not a TOML value"),
        ("numerics.end_time=\"soon\"", "end_time"),
    ] {
        let err = s.apply_override(spec).unwrap_err();
        assert!(matches!(err, SceneError::Override { .. }), "{err:?}");
        let msg = err.to_string();
        assert!(msg.contains(needle), "{spec}: {msg}");
        assert!(msg.contains(spec.split('=').next().unwrap()), "{msg}");
        assert_eq!(s, before, "a failed override leaves the scene unchanged");
    }
}

#[test]
fn scene_files_with_a_misspelt_or_mistyped_method_key_are_refused_by_name() {
    let misspelt = BASE.replace("[numerics]\n", "[numerics]\nsurfce_beta = 0.9\n");
    let msg = Scene::from_toml_str(&misspelt).unwrap_err().to_string();
    assert!(msg.contains("numerics.surfce_beta"), "{msg}");
    assert!(msg.contains("did you mean `surface_beta`"), "{msg}");
    let mistyped = BASE.replace("[numerics]\n", "[numerics]\nsurface_beta = \"x\"\n");
    let msg = Scene::from_toml_str(&mistyped).unwrap_err().to_string();
    assert!(msg.contains("numerics.surface_beta"), "{msg}");
    assert!(msg.contains("expected f64"), "{msg}");
}

#[test]
fn an_override_can_supply_a_missing_field() {
    let text = BASE.replace("end_time = 0.5\n", "");
    assert!(Scene::from_toml_str(&text).is_err());
    let s = Scene::from_toml_str_with(&text, &["numerics.end_time=0.25".into()], None).unwrap();
    assert_eq!(s.numerics.end_time, 0.25);
}

#[test]
fn errors_name_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.toml");
    std::fs::write(&path, BASE.replace("depth = 0.4", "depth = -0.4")).unwrap();
    let s = Scene::load(&path).unwrap();
    let err = s.validate().unwrap_err().to_string();
    assert!(err.contains("bad.toml"), "{err}");
    assert!(err.contains("fluid.depth"), "{err}");
    let err = Scene::load(dir.path().join("missing.toml")).unwrap_err();
    assert!(matches!(err, SceneError::Io { .. }));
    assert!(err.to_string().contains("missing.toml"));
    std::fs::write(&path, "name = ").unwrap();
    let err = Scene::load(&path).unwrap_err().to_string();
    assert!(err.contains("bad.toml"), "{err}");
}

#[test]
fn non_positive_depth_and_spacing_are_errors() {
    for v in ["0", "-0.1"] {
        let (key, msg) = invalid(&with(&[&format!("fluid.depth={v}")]));
        assert_eq!(key, "fluid.depth");
        assert!(msg.contains("> 0"), "{msg}");
        let (key, _) = invalid(&with(&[&format!("numerics.particle_spacing={v}")]));
        assert_eq!(key, "numerics.particle_spacing");
    }
    let (key, _) = invalid(&with(&["numerics.particle_spacing=nan"]));
    assert_eq!(key, "numerics.particle_spacing");
}

#[test]
fn end_time_must_be_positive() {
    for v in ["0", "-1"] {
        let (key, msg) = invalid(&with(&[&format!("numerics.end_time={v}")]));
        assert_eq!(key, "numerics.end_time");
        assert!(msg.contains("> 0"), "{msg}");
    }
}

#[test]
fn a_wave_that_does_not_fit_is_an_error() {
    for x0 in ["0.2", "5.9", "-1", "10"] {
        let (key, msg) = invalid(&with(&[&format!("fluid.initial.crest_x={x0}")]));
        assert_eq!(key, "fluid.initial.crest_x");
        assert!(msg.contains("does not fit"), "{msg}");
        assert!(msg.contains("put the crest between"), "{msg}");
    }
    // A tank shorter than the wave's upper half.
    let (key, msg) = invalid(&with(&["domain.width=1.0", "fluid.initial.crest_x=0.5"]));
    assert_eq!(key, "fluid.initial.crest_x");
    assert!(msg.contains("widen domain.width"), "{msg}");
}

#[test]
fn a_truncated_wave_is_a_warning() {
    let w = with(&["fluid.initial.crest_x=1.0"]).validate().unwrap();
    assert_eq!(w.len(), 1, "{w:?}");
    assert_eq!(w[0].key, "fluid.initial.crest_x");
    assert!(w[0].message.contains("truncated"), "{}", w[0].message);
}

#[test]
fn a_spacing_too_coarse_for_the_wave_says_how_many_particles_it_gets() {
    // H = 0.12 m at l0 = 0.04 m: 3 particles per wave height.
    let (key, msg) = invalid(&with(&["numerics.particle_spacing=0.04"]));
    assert_eq!(key, "numerics.particle_spacing");
    assert!(msg.contains("3.00 particles per wave height"), "{msg}");
    assert!(msg.contains("at most 0.0300 m"), "{msg}");
    // Too coarse for the depth.
    let (key, msg) = invalid(&with(&["numerics.particle_spacing=0.2"]));
    assert_eq!(key, "numerics.particle_spacing");
    assert!(msg.contains("2.0 particles"), "{msg}");
}

#[test]
fn courant_above_the_limit_is_an_error_and_above_the_recommendation_a_warning() {
    let (key, msg) = invalid(&with(&["numerics.time_step.courant=0.8"]));
    assert_eq!(key, "numerics.time_step.courant");
    assert!(
        msg.contains(&format!("stability limit {COURANT_LIMIT}")),
        "{msg}"
    );
    let w = with(&["numerics.time_step.courant=0.3"])
        .validate()
        .unwrap();
    assert_eq!(w.len(), 1, "{w:?}");
    assert_eq!(w[0].key, "numerics.time_step.courant");
    let (key, _) = invalid(&with(&[
        r#"numerics.time_step={kind="fixed", dt=1e-4, max_courant=0.9}"#,
    ]));
    assert_eq!(key, "numerics.time_step.max_courant");
    // A fixed Δt that will exceed its own limit: a warning.
    let w = with(&[r#"numerics.time_step={kind="fixed", dt=0.01, max_courant=0.1}"#])
        .validate()
        .unwrap();
    assert!(w.iter().any(|w| w.key == "numerics.time_step.dt"), "{w:?}");
}

#[test]
fn breaking_waves_are_a_warning_not_an_error() {
    // H/h = 0.32 / 0.4 = 0.8 > 0.78.
    let w = with(&["fluid.initial.height=0.32", "domain.wall_height=1.5"])
        .validate()
        .unwrap();
    assert_eq!(w.len(), 1, "{w:?}");
    assert_eq!(w[0].key, "fluid.initial.height");
    assert!(
        w[0].message.contains("breaking limit 0.78"),
        "{}",
        w[0].message
    );
}

#[test]
fn walls_lower_than_the_water_are_an_error() {
    let (key, msg) = invalid(&with(&["domain.wall_height=0.5"]));
    assert_eq!(key, "domain.wall_height");
    assert!(msg.contains("0.5200"), "{msg}");
}

#[test]
fn dam_break_columns_must_fit_and_be_resolved() {
    let dam = |sets: &[&str]| {
        let mut all = vec![
            "fluid.depth=0",
            r#"fluid.initial={kind="dam_break", column_width=1.0, column_height=0.5}"#,
        ];
        all.extend_from_slice(sets);
        with(&all)
    };
    assert_eq!(dam(&[]).validate().unwrap(), vec![]);
    let (key, msg) = invalid(&dam(&["fluid.initial.column_width=6.0"]));
    assert_eq!(key, "fluid.initial.column_width");
    assert!(msg.contains("does not fit"), "{msg}");
    let (key, msg) = invalid(&dam(&["fluid.initial.column_height=0.06"]));
    assert_eq!(key, "numerics.particle_spacing");
    assert!(msg.contains("3.0 particles"), "{msg}");
    let (key, _) = invalid(&dam(&["fluid.depth=0.6"]));
    assert_eq!(key, "fluid.depth");
    // A dry bed is only allowed for a dam break.
    let (key, _) = invalid(&with(&[
        "fluid.depth=0",
        r#"fluid.initial={kind="still_water"}"#,
    ]));
    assert_eq!(key, "fluid.depth");
}

#[test]
fn probe_settings_are_checked() {
    let probe = |p: &str| {
        let mut s = base();
        s.apply_override(&format!("probes=[{p}]")).unwrap();
        s
    };
    let (key, msg) = invalid(&probe(r#"{kind="crest", name="c", times=[0.1, 0.9]}"#));
    assert_eq!(key, "probes[0].times");
    assert!(msg.contains("0.9"), "{msg}");
    let s = probe(r#"{kind="crest", name="c"}, {kind="surge_front", name="c"}"#);
    let (key, msg) = invalid(&s);
    assert_eq!(key, "probes[1].name");
    assert!(msg.contains("distinct"), "{msg}");
    let (key, _) = invalid(&probe(r#"{kind="crest", name="a b"}"#));
    assert_eq!(key, "probes[0].name");
    let (key, _) = invalid(&probe(r#"{kind="profile", name="p", times=[]}"#));
    assert_eq!(key, "probes[0].times");
    let (key, _) = invalid(&probe(r#"{kind="pressure", name="p", point=[7.0, 0.0]}"#));
    assert_eq!(key, "probes[0].point");
    let (key, _) = invalid(&probe(
        r#"{kind="pressure", name="p", point=[1.0, 0.0], average=[0.4, 0.2]}"#,
    ));
    assert_eq!(key, "probes[0].average");
    let (key, _) = invalid(&probe(
        r#"{kind="wall_force", name="w", wall="left", from=0.5}"#,
    ));
    assert_eq!(key, "probes[0].from");
    let (key, _) = invalid(&probe(
        r#"{kind="wall_force", name="w", wall="left", smoothing=-0.1}"#,
    ));
    assert_eq!(key, "probes[0].smoothing");
    let (key, msg) = invalid(&probe(r#"{kind="wave_fit", name="w", reach=0.5}"#));
    assert_eq!(key, "probes[0].reach");
    assert!(msg.contains("0.5") && msg.contains("at least 1"), "{msg}");
    let (key, _) = invalid(&probe(r#"{kind="gauge", name="g", x=[]}"#));
    assert_eq!(key, "probes[0].x");
    // A gauge must stand in the water, between the walls' inner faces.
    let (key, msg) = invalid(&probe(r#"{kind="gauge", name="g", x=[0.5, 6.0]}"#));
    assert_eq!(key, "probes[0].x");
    assert!(msg.contains("6 m"), "{msg}");
    let s = probe(
        r#"{kind="pressure", name="p", point=[1.0, 0.0], average=[0.2, 0.4]}, {kind="runup", name="r", wall="right"}, {kind="profile", name="q", times=[0.5]}, {kind="gauge", name="g", x=[0.01, 5.99]}, {kind="wave_fit", name="w"}"#,
    );
    assert_eq!(s.validate().unwrap(), vec![]);
}

#[test]
fn output_intervals_must_not_be_negative() {
    let (key, _) = invalid(&with(&["output.sample_interval=-0.1"]));
    assert_eq!(key, "output.sample_interval");
    let (key, _) = invalid(&with(&["output.snapshot_interval=-1"]));
    assert_eq!(key, "output.snapshot_interval");
}

#[test]
fn core_option_errors_are_reported_under_numerics() {
    let (key, msg) = invalid(&with(&["numerics.surface_beta=1.5"]));
    assert_eq!(key, "numerics.surface_beta");
    assert!(msg.contains("[0, 1)"), "{msg}");
}

#[test]
fn still_water_builds_the_lattice() {
    let s = with(&[r#"fluid.initial={kind="still_water"}"#]);
    let (p, cfg) = s.build().unwrap();
    // 299 interior columns × 20 rows.
    assert_eq!(p.count(Kind::Fluid), 299 * 20);
    let top = p
        .fluid_indices()
        .map(|i| p.pos[i].y)
        .fold(f64::MIN, f64::max);
    assert!((top - 0.4).abs() < 1e-12);
    assert!(p
        .fluid_indices()
        .all(|i| p.vel[i] == mps_core::Vec2::zeros()));
    let b = cfg.bounds.unwrap();
    assert!(
        p.pos.iter().all(|r| b.contains(r)),
        "every particle starts inside the bounds"
    );
    assert!(b.max[1] >= 2.0 - 1e-12, "head room above the 1 m walls");
    assert_eq!(cfg.l0, 0.02);
}

#[test]
fn solitary_wave_velocities_follow_the_chosen_profile() {
    let (h, big_h, g, x0): (f64, f64, f64, f64) = (0.4, 0.12, 9.81, 3.0);
    let c = (g * (h + big_h)).sqrt();
    let first_order = (4.0 * h.powi(3) / (3.0 * big_h)).sqrt();
    let serre = (4.0 * h * h * (h + big_h) / (3.0 * big_h)).sqrt();
    for (field, k, set) in [
        (
            SolitaryVelocity::Paper,
            first_order,
            &[
                "fluid.initial.velocity=paper",
                "fluid.initial.profile=first_order",
            ][..],
        ),
        (
            SolitaryVelocity::MassConsistent,
            first_order,
            &[
                "fluid.initial.velocity=mass_consistent",
                "fluid.initial.profile=first_order",
            ][..],
        ),
        (
            SolitaryVelocity::DivergenceFree,
            serre,
            &[
                "fluid.initial.velocity=divergence_free",
                "fluid.initial.profile=serre",
            ][..],
        ),
    ] {
        let (p, _) = with(set).build().unwrap();
        for i in p.fluid_indices() {
            let (x, y) = (p.pos[i].x, p.pos[i].y);
            let s = ((x - x0) / k).cosh().powi(-2);
            let eta = big_h * s;
            let (u, v) = match field {
                SolitaryVelocity::Paper => (eta / h * (g * h).sqrt(), 0.0),
                SolitaryVelocity::MassConsistent => (c * eta / (h + eta), 0.0),
                SolitaryVelocity::DivergenceFree => {
                    let deta = -2.0 * eta * ((x - x0) / k).tanh() / k;
                    (c * eta / (h + eta), -y * c * h * deta / (h + eta).powi(2))
                }
            };
            assert!((p.vel[i].x - u).abs() < 1e-12, "{field:?}");
            assert!((p.vel[i].y - v).abs() < 1e-12, "{field:?}");
            assert!(p.pos[i].y <= h + eta + 1e-9);
        }
        // The crest column reaches h + H.
        let top = p
            .fluid_indices()
            .map(|i| p.pos[i].y)
            .fold(f64::MIN, f64::max);
        assert!((top - (h + big_h)).abs() < 1e-9, "{top}");
    }
}

#[test]
fn the_third_order_start_is_eulers_wave_with_its_celerity() {
    // docs/method.md §6, written out here from the formulas: H/h = 0.3.
    let (h, big_h, g, x0): (f64, f64, f64, f64) = (0.4, 0.12, 9.81, 3.0);
    let e = big_h / h;
    let alpha = (0.75 * e).sqrt() * (1.0 - 0.625 * e + 71.0 / 128.0 * e * e) / h;
    let c = (g * h).sqrt() * (1.0 + e / 2.0 - 0.15 * e * e + 3.0 / 56.0 * e.powi(3));
    let eta = |x: f64| {
        let s2 = ((x - x0) * alpha).cosh().powi(-2);
        let t2 = 1.0 - s2;
        h * (e * s2 - 0.75 * e * e * s2 * t2
            + e.powi(3) * (0.625 * s2 * t2 - 1.2625 * s2 * s2 * t2))
    };
    let (p, _) = with(&["fluid.initial.profile=third_order"])
        .build()
        .unwrap();
    let mut top = f64::MIN;
    for i in p.fluid_indices() {
        let (x, y) = (p.pos[i].x, p.pos[i].y);
        assert!(y <= h + eta(x) + 1e-9, "({x}, {y}) above the surface");
        // The divergence-free velocity with this wave's celerity.
        assert!((p.vel[i].x - c * eta(x) / (h + eta(x))).abs() < 1e-12);
        top = top.max(y);
    }
    assert!((top - (h + big_h)).abs() < 1e-9, "{top}");
    // Lower flanks than Serre's wave: less water in the tank.
    let (serre, _) = base().build().unwrap();
    assert!(p.fluid_indices().count() < serre.fluid_indices().count());
}

#[test]
fn dam_break_builds_the_column() {
    let s = with(&[
        "fluid.depth=0",
        r#"fluid.initial={kind="dam_break", column_width=0.4, column_height=0.6}"#,
    ]);
    let (p, _) = s.build().unwrap();
    assert_eq!(p.count(Kind::Fluid), 20 * 30);
    let xmax = p
        .fluid_indices()
        .map(|i| p.pos[i].x)
        .fold(f64::MIN, f64::max);
    assert!((xmax - 0.4).abs() < 1e-12);
    // A wet bed adds water beyond the column, without duplicates.
    let s = with(&[
        "fluid.depth=0.1",
        r#"fluid.initial={kind="dam_break", column_width=0.4, column_height=0.6}"#,
    ]);
    let (p, _) = s.build().unwrap();
    assert_eq!(p.count(Kind::Fluid), 20 * 30 + (299 - 20) * 5);
}

#[test]
fn a_depth_off_the_lattice_is_a_warning_and_sets_the_still_level() {
    let s = with(&["numerics.particle_spacing=0.015"]);
    let w = s.validate().unwrap();
    assert!(w.iter().any(|w| w.key == "fluid.depth"), "{w:?}");
    assert!((s.still_level() - 0.39).abs() < 1e-12);
}

#[test]
fn tank_faces_are_on_by_default_at_the_wall_rows_and_can_be_switched_off() {
    let s = base();
    assert!(s.numerics.wall_faces);
    let w = s.solver_config().walls.expect("tank faces on by default");
    assert_eq!((w.left, w.bed), (0.0, 0.0));
    assert!((w.right - s.right_wall_x()).abs() < 1e-12);
    assert!((w.right - 6.0).abs() < 1e-9);
    let off = with(&["numerics.wall_faces=false"]);
    assert_eq!(off.solver_config().walls, None);
}

/// One probe table of each kind, every optional field given.
const ALL_PROBES: &str = r#"
[[probes]]
kind = "crest"
name = "c"
window = 2
times = [0.25]
surface = "particle_top"
[[probes]]
kind = "runup"
name = "r"
wall = "right"
band = 2.0
surface = "particle_top"
[[probes]]
kind = "profile"
name = "p"
times = [0.25]
surface = "fluid_fraction"
[[probes]]
kind = "gauge"
name = "g"
x = [0.5, 1.0]
surface = "particle_top"
[[probes]]
kind = "pressure"
name = "bed"
point = [1.0, 0.0]
radius = 3.0
estimator = "linear_fit"
average = [0.1, 0.4]
[[probes]]
kind = "surge_front"
name = "f"
times = [0.25]
[[probes]]
kind = "wall_force"
name = "w"
wall = "left"
from = 0.1
smoothing = 0.02
"#;

#[test]
fn probe_tables_serialise_as_written_with_the_kind_tag() {
    let text = format!("{BASE}{ALL_PROBES}");
    let input: toml::Table = toml::from_str(&text).unwrap();
    let s = Scene::from_toml_str(&text).unwrap();
    let written = toml::Table::try_from(&s).unwrap();
    assert_eq!(written["probes"], input["probes"]);
}

#[test]
fn unknown_probe_kinds_keys_and_walls_are_errors_naming_them() {
    for (table, named) in [
        ("kind = \"wave_gauge\"\nname = \"g\"", "wave_gauge"),
        ("kind = \"crest\"\nname = \"c\"\nwindoww = 3", "windoww"),
        (
            "kind = \"runup\"\nname = \"r\"\nwall = \"left\"\nradius = 2",
            "radius",
        ),
        (
            "kind = \"profile\"\nname = \"p\"\ntimes = [0.1]\nwindow = 2",
            "window",
        ),
        (
            "kind = \"pressure\"\nname = \"p\"\npoint = [1.0, 0.1]\nband = 2",
            "band",
        ),
        (
            "kind = \"surge_front\"\nname = \"f\"\nwall = \"left\"",
            "wall",
        ),
        ("kind = \"runup\"\nname = \"r\"\nwall = \"top\"", "top"),
        (
            "kind = \"crest\"\nname = \"c\"\nsurface = \"shepard\"",
            "shepard",
        ),
        (
            "kind = \"gauge\"\nname = \"g\"\nposition = [0.5]",
            "position",
        ),
        (
            "kind = \"wall_force\"\nname = \"w\"\nwall = \"right\"\nband = 2",
            "band",
        ),
    ] {
        let text = format!("{BASE}\n[[probes]]\n{table}\n");
        let err = Scene::from_toml_str(&text).unwrap_err().to_string();
        assert!(err.contains(named), "{err}");
    }
    // A wall force on a wall that does not exist says which walls do; one
    // without a wall says the field is missing.
    let bad = format!("{BASE}\n[[probes]]\nkind = \"wall_force\"\nname = \"w\"\nwall = \"top\"\n");
    let err = Scene::from_toml_str(&bad).unwrap_err().to_string();
    assert!(
        err.contains("top") && err.contains("left") && err.contains("right"),
        "{err}"
    );
    let none = format!("{BASE}\n[[probes]]\nkind = \"wall_force\"\nname = \"w\"\n");
    let err = Scene::from_toml_str(&none).unwrap_err().to_string();
    assert!(err.contains("wall"), "{err}");
    // An override of a probe's unknown key is refused by name as well.
    let mut s = Scene::from_toml_str(&format!("{BASE}{ALL_PROBES}")).unwrap();
    let err = s
        .apply_override("probes.0.windoww=3")
        .unwrap_err()
        .to_string();
    assert!(err.contains("windoww"), "{err}");
}

#[test]
fn a_spacing_too_fine_for_the_machine_is_refused_before_any_particle_is_built() {
    let s = with(&["numerics.particle_spacing=1e-6"]);
    let est = s.size_estimate();
    // 6 m × 0.4 m of still water and the wave's volume inside the tank,
    // H k (tanh(3 m / k) + tanh(3 m / k)), Serre's k = sqrt(4 h² (h + H) /
    // (3 H)) (the default profile), at 1e-6 m.
    let k = (4.0 * 0.4f64.powi(2) * (0.4 + 0.12) / (3.0 * 0.12)).sqrt();
    let want = (6.0 * 0.4 + 2.0 * 0.12 * k * (3.0 / k).tanh()) / 1e-12;
    assert!((est.fluid - want).abs() < 1e-9 * want, "{est:?}");
    match est.fits(1024.0_f64.powi(3), "test") {
        Err(SceneError::Invalid { key, message, .. }) => {
            assert_eq!(key, "numerics.particle_spacing");
            assert!(
                message.contains("particles") && message.contains("1.00 GiB is available"),
                "{message}"
            );
        }
        other => panic!("expected a refusal, got {other:?}"),
    }
    // The shipped spacing fits in a gigabyte.
    assert!(base()
        .size_estimate()
        .fits(1024.0_f64.powi(3), "test")
        .is_ok());
    // prepare() refuses it on this machine without building the lattice
    // (which would take terabytes).
    if mps_cases::scene::available_memory().is_some() {
        let err = s.prepare().expect_err("refused");
        assert!(
            err.to_string().contains("numerics.particle_spacing"),
            "{err}"
        );
    }
}

#[test]
fn volume_matched_columns_hold_the_waves_water_to_one_particle() {
    // The fluid spans the columns' cells, l0/2 ≤ x ≤ width − l0/2.
    let (h, big_h, x0, l0, width): (f64, f64, f64, f64, f64) = (0.4, 0.12, 3.0, 0.02, 6.0);
    for profile in ["first_order", "serre"] {
        let k = if profile == "serre" {
            (4.0 * h * h * (h + big_h) / (3.0 * big_h)).sqrt()
        } else {
            (4.0 * h.powi(3) / (3.0 * big_h)).sqrt()
        };
        // ∫ (h + H sech²((x − x0)/k)) dx in closed form.
        let (a, b) = (0.5 * l0, width - 0.5 * l0);
        let area = h * (b - a) + big_h * k * (((b - x0) / k).tanh() - ((a - x0) / k).tanh());
        let count = |columns: &str| {
            let (p, _) = with(&[
                &format!("fluid.initial.columns={columns}"),
                &format!("fluid.initial.profile={profile}"),
            ])
            .build()
            .unwrap();
            p.fluid_indices().count() as f64
        };
        let exact = area / (l0 * l0);
        let matched = count("volume_matched");
        assert!(
            (matched - exact).abs() <= 0.5 + 1e-6,
            "{profile}: {matched} for {exact}"
        );
        // The lattice's staircase holds less water: about half a row under
        // the wave.
        assert!(count("lattice") < exact - 10.0, "{profile}");
    }
}
