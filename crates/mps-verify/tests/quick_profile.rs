//! The quick profile of the validation suite: it must write every page, its
//! physics must stay within measured bounds, and its headline numbers are
//! pinned as a snapshot (rounded to 2–4 significant digits, see
//! `Headlines`), so a change in the physics shows up as a reviewed diff
//! (`cargo insta review`).

use mps_verify::suite::{run_all, Profile, Suite};

#[test]
fn quick_profile_writes_every_page_and_pins_its_numbers() {
    let root = std::env::temp_dir().join(format!("mps-verify-quick-{}", std::process::id()));
    // Two runs at once, as on the two cores of CI: the planned runs go
    // through the parallel executor, and the snapshot below shows they give
    // the numbers of the runs one after another.
    let mut suite = Suite::new(
        Profile::quick(),
        root.join("reports"),
        root.join("runs"),
        Box::new(|s| eprintln!("{s}")),
        2,
    );
    let h = run_all(&mut suite).expect("the quick suite runs");
    for page in [
        "index.md",
        "solitary.md",
        "runup.md",
        "still_water.md",
        "convergence.md",
        "speed_accuracy.md",
        "stability.md",
        "dam_break.md",
        "scheme.md",
    ] {
        let text = std::fs::read_to_string(suite.reports.join(page))
            .unwrap_or_else(|e| panic!("{page}: {e}"));
        // A non-finite number formats as "NaN", "inf" or "—" (report::sig).
        assert!(
            !text.contains("NaN") && !text.contains("inf "),
            "{page} shows a non-finite number"
        );
    }
    for png in [
        "runup.png",
        "still_water_profile.png",
        "speed_accuracy.png",
        "solitary_profiles_channel_inviscid.png",
        "dam_break.png",
    ] {
        assert!(
            std::fs::metadata(suite.reports.join(png))
                .map(|m| m.len() > 10_000)
                .unwrap_or(false),
            "{png}"
        );
    }
    let get = |k: &str| {
        h.get(k)
            .unwrap_or_else(|| panic!("headline `{k}` missing or not a number:\n{}", h.render()))
    };

    // Physics at the quick profile, with bounds measured when the suite was
    // written (the measured figures in brackets).
    // Crest position at t = 1 s, inviscid, l0 = 0.05 m: within 3 % of the
    // distance travelled [+0.6 % with the paper's scheme, −2.7 % with the
    // default].
    assert!(get("solitary.channel_inviscid.crest_position_error_t1").abs() < 0.03);
    // Crest height at t = 1 s within 10 % of H [+3 %, paper's; +2.2 %].
    assert!(get("solitary.channel_inviscid.crest_height_error_t1").abs() < 0.10);
    // Run-up of the paper's scheme in the long tank at l0 = 0.05 m against
    // the laboratory points within its grid: RMSE below 0.15 h [0.116 h].
    // The default scheme's (`runup.rmse_h`, 0.199 h at this spacing, 4
    // particles per H at H/h = 0.41: its jet falls short at the highest
    // waves) is pinned by the snapshot, not bounded: the full profile
    // measures it at l0 = 0.025 m.
    assert!(
        get("runup.long_paper.rmse_h") < 0.15,
        "run-up RMSE {}",
        get("runup.long_paper.rmse_h")
    );
    // Still water at h/l0 = 10 keeps the hydrostatic bottom pressure within
    // 10 % [−1.9 % default scheme, +5.5 % mixed source] and every particle.
    assert!((get("still.default.bottom_pressure_ratio") - 1.0).abs() < 0.10);
    assert!((get("still.mixed.bottom_pressure_ratio") - 1.0).abs() < 0.10);
    assert!(h.render().contains("still.default.fluid_kept: 190/190"));
    // No result file of the stability matrix holds a NaN.
    assert_eq!(get("stability.files_with_nan"), 0.0);
    // The dam break at l0 = L/10 completes, and its surge front is within
    // 0.3 L of Martin & Moyce's: a coarse sanity bound set at twice the
    // RMSE measured with the paper's approximate projection (0.151 L, bias
    // +0.137 L, 13 points; the default scheme: 0.094 L, bias −0.005 L).
    // Its front reaches the right wall at T = 3.25, after 14 of the 15
    // measured times (the paper's at T = 3.0, after 13); the snapshot below
    // pins the values themselves.
    assert!(h.render().contains("dam_break.status: completed"));
    assert!(get("dam_break.front_rmse_z") < 0.3);
    assert_eq!(get("dam_break.front_points"), 14.0);

    // The consistent scheme's errors fall over the scheme page's three
    // spacings (h/l0 = 10, 14, 20): the still-water bed pressure against
    // ρ g h [2.79, 2.07, 1.17 %] and the wave's height at 1 s against H
    // [0.51, 0.26, 0.18 %]. The celerity's does not [+1.16, +1.23, +1.15 %
    // of sqrt(g (h + H))], so it is pinned by the snapshot, not asserted
    // (method §7.7).
    for quantity in ["still_pressure", "crest_height"] {
        let error = |k: usize| (get(&format!("scheme.consistent.{quantity}.value{k}")) - 1.0).abs();
        assert!(
            error(0) > error(1) && error(1) > error(2),
            "{quantity}: errors {} {} {}",
            error(0),
            error(1),
            error(2)
        );
    }

    insta::assert_snapshot!("quick_headlines", h.render());
    let _ = std::fs::remove_dir_all(&root);
}
