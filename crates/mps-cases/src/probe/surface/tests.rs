//! The interpolated surface on synthetic particle fields whose surface is
//! known: each fluid column's top particle sits l0/2 below it.

use super::*;
use crate::probe::{crest_fit, main_body, Context};
use mps_core::geometry::Tank;

const L0: f64 = 0.05;
/// Still-water depth: 20 rows, so the lattice's top row is at y = h.
const H: f64 = 20.0 * L0;

fn context(width: f64) -> Context {
    Context {
        l0: L0,
        still_level: H,
        depth: H,
        rho_g: 1000.0 * 9.81,
        right_wall_x: width,
        scene_name: "synthetic".into(),
        head: String::new(),
    }
}

/// A tank `columns` l0 wide (walls and 3 dummy layers, 2 l0 above the
/// highest water) whose fluid column x = i l0 reaches up to the surface
/// `surface(x)` (m): its top particle at surface − l0/2, the others l0
/// apart below it, down to the bed's face.
fn field(columns: usize, surface: impl Fn(f64) -> f64) -> Particles {
    let width = columns as f64 * L0;
    let tops: Vec<f64> = (1..columns).map(|i| surface(i as f64 * L0)).collect();
    let highest = tops.iter().copied().fold(H, f64::max);
    let mut p = Particles::new();
    Tank {
        width,
        wall_height: highest + 2.0 * L0,
        l0: L0,
        dummy_layers: 3,
    }
    .add_walls(&mut p);
    for (i, s) in (1..columns).zip(tops) {
        let mut y = s - 0.5 * L0;
        while y > 0.5 * L0 + 1e-9 {
            p.push(Vec2::new(i as f64 * L0, y), Vec2::zeros(), Kind::Fluid);
            y -= L0;
        }
    }
    p
}

/// The fluid-fraction profile of the main body.
fn profile(p: &Particles, ctx: &Context) -> Vec<SurfacePoint> {
    let mut frame = Frame::new(p, 0.0, ctx);
    SurfaceMethod::FluidFraction.profile(&mut frame)
}

/// Still level of the lattice + l0/2: where still water's surface is.
fn level() -> f64 {
    H + 0.5 * L0
}

#[test]
fn still_water_reads_zero_everywhere_and_the_fraction_is_one_inside_and_zero_above() {
    let ctx = context(40.0 * L0);
    let p = field(40, |_| level());
    let prof = profile(&p, &ctx);
    assert_eq!(prof.len(), 39, "every column holds water");
    for s in &prof {
        assert!(s.eta.abs() < 0.02 * L0, "{s:?}");
    }
    let mut frame = Frame::new(&p, 0.0, &ctx);
    for wall in [WallSide::Left, WallSide::Right] {
        let r = SurfaceMethod::FluidFraction
            .at_wall(&mut frame, wall, 1.5 * L0)
            .unwrap();
        assert!(r.abs() < 0.02 * L0, "{wall:?}: {r}");
    }
    let f = frame.fraction();
    // Inside the water, also against a wall and at the bed; none above.
    for (x, y) in [
        (20.0, 10.0),
        (0.5, 10.0),
        (39.5, 10.0),
        (20.0, 0.5),
        (0.5, 0.5),
    ] {
        let phi = f.at(Vec2::new(x * L0, y * L0));
        assert!((phi - 1.0).abs() < 0.01, "({x}, {y}) l0: {phi}");
    }
    for (x, y) in [(20.0, 23.5), (0.5, 23.5)] {
        assert_eq!(f.at(Vec2::new(x * L0, y * L0)), 0.0);
    }
}

#[test]
fn a_sloping_surface_reads_its_height_away_from_the_walls() {
    let (n, slope) = (60, 0.2);
    let ctx = context(n as f64 * L0);
    let mid = 0.5 * n as f64 * L0;
    let eta = |x: f64| slope * (x - mid);
    let p = field(n, |x| level() + eta(x));
    let prof = profile(&p, &ctx);
    assert_eq!(prof.len(), n - 1);
    // Where the weight does not reach a wall's face. Within reach, the
    // walls' share is assumed filled like the open part, which holds for
    // a level surface only: at this slope the columns next to a wall read
    // up to 0.07 l0 low (docs/method.md §8.1).
    let reach = (FRACTION_RADIUS + 0.5) * L0;
    let inner = prof
        .iter()
        .filter(|s| s.x >= reach && s.x <= n as f64 * L0 - reach);
    assert_eq!(inner.clone().count(), n - 1 - 2 * 2);
    for s in inner {
        assert!((s.eta - eta(s.x)).abs() < 0.05 * L0, "{s:?}: {}", eta(s.x));
    }
}

#[test]
fn the_crest_of_a_solitary_wave_on_a_lattice_is_found_to_a_fraction_of_a_spacing() {
    // H/h = 0.3, crest between columns.
    let n = 160;
    let ctx = context(n as f64 * L0);
    let (height, x0) = (0.3 * H, 80.37 * L0);
    let k = (3.0 * height / (4.0 * H.powi(3))).sqrt();
    let p = field(n, |x| level() + height / (k * (x - x0)).cosh().powi(2));
    let c = crest_fit(&profile(&p, &ctx), L0, 3).unwrap();
    assert!(
        (c.x - x0).abs() < 0.1 * L0,
        "crest at {} l0, wave at {} l0",
        c.x / L0,
        x0 / L0
    );
    assert!(
        (c.height - height).abs() < 0.05 * L0,
        "crest height {} l0, wave {} l0",
        c.height / L0,
        height / L0
    );
}

#[test]
fn a_drop_above_the_surface_does_not_count() {
    let ctx = context(40.0 * L0);
    let mut p = field(40, |_| level());
    // A drop of 2 × 2 particles 4 l0 above the water at x = 20 l0.
    for (dx, dy) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)] {
        let at = Vec2::new((20.0 + dx) * L0, H + (4.0 + dy) * L0);
        p.push(at, Vec2::zeros(), Kind::Fluid);
    }
    let prof = profile(&p, &ctx);
    let at_drop = prof
        .iter()
        .find(|s| (s.x - 20.0 * L0).abs() < 1e-9)
        .unwrap();
    assert!(at_drop.eta.abs() < 0.02 * L0, "{at_drop:?}");
    // Counted as water, the same drop is wet: the main body is what keeps
    // it out.
    let all: Vec<usize> = p.fluid_indices().collect();
    assert!(all.len() > main_body(&p, L0).len());
    let wet = FluidFraction::new(&p, &all, L0)
        .surface_at(20.0 * L0)
        .unwrap();
    assert!(wet - level() > 4.0 * L0, "{}", (wet - level()) / L0);
}

#[test]
fn the_runup_is_where_a_column_against_the_wall_meets_it() {
    // Still water, and the three columns next to the right wall raised by
    // 6.3 l0; a particle thrown up 3 l0 above them at the wall.
    let n = 40;
    let ctx = context(n as f64 * L0);
    let rise = 6.3 * L0;
    let mut p = field(n, |x| level() + if x > 36.5 * L0 { rise } else { 0.0 });
    p.push(
        Vec2::new(39.0 * L0, level() + rise + 3.0 * L0),
        Vec2::zeros(),
        Kind::Fluid,
    );
    let mut frame = Frame::new(&p, 0.0, &ctx);
    let r = SurfaceMethod::FluidFraction
        .at_wall(&mut frame, WallSide::Right, 1.5 * L0)
        .unwrap();
    assert!((r - rise).abs() < 0.05 * L0, "R = {} l0", r / L0);
    let left = SurfaceMethod::FluidFraction
        .at_wall(&mut frame, WallSide::Left, 1.5 * L0)
        .unwrap();
    assert!(left.abs() < 0.02 * L0, "{left}");
    // The top particle reads the column's top row, l0/2 below its surface
    // (above the lattice's still level, l0/2 below the still surface).
    let top = SurfaceMethod::ParticleTop
        .at_wall(&mut frame, WallSide::Right, 1.5 * L0)
        .unwrap();
    assert!((top - rise).abs() < 1e-9, "{top}");
}

#[test]
fn a_dry_line_reads_the_bed() {
    let ctx = context(40.0 * L0);
    // Water only in the left half.
    let p = field(40, |x| if x < 20.0 * L0 { level() } else { 0.0 });
    let mut frame = Frame::new(&p, 0.0, &ctx);
    let wet = SurfaceMethod::FluidFraction.at_line(&mut frame, 10.0 * L0);
    assert!(wet.abs() < 0.02 * L0, "{wet}");
    let dry = SurfaceMethod::FluidFraction.at_line(&mut frame, 35.0 * L0);
    assert_eq!(dry, -ctx.still_level);
}
