//! The observables on hand-built particle sets.

use super::*;
use crate::scene::PressureEstimator;
use mps_core::{Kind, StepRecord, Vec2};

const L0: f64 = 0.1;

fn push(p: &mut Particles, x: f64, y: f64, kind: Kind) -> usize {
    p.push(Vec2::new(x, y), Vec2::zeros(), kind);
    p.len() - 1
}

/// Columns i = 1..=n filled on the lattice up to `top(x)`.
fn filled(n: i64, top: impl Fn(f64) -> f64) -> Particles {
    let mut p = Particles::new();
    for i in 1..=n {
        let x = i as f64 * L0;
        let mut k = 1;
        while k as f64 * L0 <= top(x) + 1e-9 {
            push(&mut p, x, k as f64 * L0, Kind::Fluid);
            k += 1;
        }
    }
    p
}

#[test]
fn main_body_is_the_largest_connected_group() {
    let mut p = filled(10, |_| 0.5);
    let body_len = p.len();
    // A droplet of two particles 3 l0 above the surface, and a wall
    // particle (never part of a body).
    let d1 = push(&mut p, 0.5, 0.8, Kind::Fluid);
    let d2 = push(&mut p, 0.6, 0.8, Kind::Fluid);
    push(&mut p, 0.0, 0.0, Kind::Wall);
    let groups = fluid_groups(&p, MAIN_BODY_LINK * L0);
    assert_eq!(groups.len(), 2);
    assert_eq!(groups[0].len(), body_len);
    assert_eq!(groups[1], vec![d1, d2]);
    let body = main_body(&p, L0);
    assert_eq!(body, (0..body_len).collect::<Vec<_>>());
    // A gap of two missing columns splits the body.
    let mut q = filled(3, |_| 0.3);
    for k in 1..=3 {
        push(&mut q, 0.6, k as f64 * L0, Kind::Fluid);
    }
    assert_eq!(fluid_groups(&q, MAIN_BODY_LINK * L0).len(), 2);
    assert!(main_body(&Particles::new(), L0).is_empty());
}

#[test]
fn profile_is_the_top_of_each_column_above_still_water() {
    let p = filled(5, |x| 0.3 + if x > 0.25 { 0.2 } else { 0.0 });
    let prof = surface_profile(&p, &fluid(&p), L0, 0.3);
    assert_eq!(prof.len(), 5);
    for (k, s) in prof.iter().enumerate() {
        assert!((s.x - (k + 1) as f64 * L0).abs() < 1e-12);
        let want = if s.x > 0.25 { 0.2 } else { 0.0 };
        assert!((s.eta - want).abs() < 1e-9, "{s:?}");
    }
}

#[test]
fn crest_recovers_the_vertex_of_a_parabola_between_columns() {
    // Tops on the parabola η = 0.3 − 2 (x − 0.537)², sampled at x = i l0.
    let (x0, a, b) = (0.537, 0.3, 2.0);
    let prof: Vec<SurfacePoint> = (1..10)
        .map(|i| {
            let x = i as f64 * L0;
            SurfacePoint {
                x,
                eta: a - b * (x - x0) * (x - x0),
            }
        })
        .collect();
    let c = crest(&prof, L0).unwrap();
    assert!((c.x - x0).abs() < 1e-12, "{c:?}");
    assert!((c.height - a).abs() < 1e-12, "{c:?}");
    // At the edge of the profile, or with a missing neighbour column,
    // the top column is returned.
    let edge = crest(&prof[..2], L0).unwrap();
    assert_eq!(edge.x, prof[1].x);
    let gappy = vec![prof[3], prof[4], prof[6]];
    assert_eq!(crest(&gappy, L0).unwrap().x, prof[4].x);
    assert!(crest(&[], L0).is_none());
}

#[test]
fn crest_of_a_particle_wave() {
    // A solitary-like bump on the lattice: the tops are quantised to
    // rows, so the crest is a plateau; its middle is within half a
    // spacing of the true crest and its height within one spacing.
    let p = filled(40, |x| 1.0 + 0.5 / ((x - 2.03) / 0.6).cosh().powi(2));
    let prof = surface_profile(&p, &main_body(&p, L0), L0, 1.0);
    let c = crest(&prof, L0).unwrap();
    assert!((c.x - 2.03).abs() < 0.5 * L0, "{c:?}");
    assert!((c.height - 0.5).abs() <= L0 + 1e-9, "{c:?}");
    // A plateau of three columns: its middle.
    let flat: Vec<SurfacePoint> = [0.1, 0.3, 0.3, 0.3, 0.2]
        .iter()
        .enumerate()
        .map(|(i, &eta)| SurfacePoint {
            x: i as f64 * L0,
            eta,
        })
        .collect();
    let c = crest(&flat, L0).unwrap();
    assert!((c.x - 2.0 * L0).abs() < 1e-12 && c.height == 0.3, "{c:?}");
}

#[test]
fn crest_fit_is_exact_for_a_parabola_and_robust_to_noise() {
    let (x0, a, b) = (2.537, 0.3, 0.5);
    let clean: Vec<SurfacePoint> = (1..50)
        .map(|i| {
            let x = i as f64 * L0;
            SurfacePoint {
                x,
                eta: (a - b * (x - x0) * (x - x0)).max(0.0),
            }
        })
        .collect();
    for w in [1, 3] {
        let c = crest_fit(&clean, L0, w).unwrap();
        assert!(
            (c.x - x0).abs() < 1e-9 && (c.height - a).abs() < 1e-9,
            "{w}: {c:?}"
        );
    }
    // Ragged: ±5 mm pseudo-random noise, and a spike 1 m from the
    // crest higher than the crest (a particle thrown up but linked).
    let mut noisy = clean.clone();
    let mut seed: u64 = 12345;
    for p in noisy.iter_mut() {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        p.eta += 0.01 * ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5);
    }
    noisy[34].eta += 0.32;
    let plain = crest(&noisy, L0).unwrap();
    assert!(
        (plain.x - x0).abs() > 0.2,
        "the 3-point rule follows the spike: {plain:?}"
    );
    let c = crest_fit(&noisy, L0, 3).unwrap();
    assert!((c.x - x0).abs() < 0.5 * L0, "{c:?}");
    assert!((c.height - a).abs() < 0.01, "{c:?}");
    assert_eq!(crest_fit(&noisy, L0, 0), Some(plain));
    // A flat crest of 13 equal columns (a quantised lattice top): its middle.
    let flat: Vec<SurfacePoint> = (0..40)
        .map(|i| SurfacePoint {
            x: i as f64 * L0,
            eta: if (10..23).contains(&i) { 0.2 } else { 0.1 },
        })
        .collect();
    let c = crest_fit(&flat, L0, 3).unwrap();
    assert!(
        (c.x - 1.6).abs() < 1e-9 && (c.height - 0.2).abs() < 1e-9,
        "{c:?}"
    );
    assert!(crest_fit(&[], L0, 3).is_none());
}

#[test]
fn runup_is_the_highest_particle_next_to_the_wall() {
    // Water 0.5 deep, tank wall at x = 1.0 (columns 1..=9 are fluid),
    // the column next to the wall raised to 0.8.
    let mut p = filled(9, |x| if x > 0.85 { 0.8 } else { 0.5 });
    // A droplet high above the wall: not in the main body.
    push(&mut p, 0.9, 1.5, Kind::Fluid);
    let body = main_body(&p, L0);
    let r = runup(&p, &body, 1.0, 1.5 * L0, 0.5).unwrap();
    assert!((r - 0.3).abs() < 1e-9, "{r}");
    let all = runup(&p, &fluid(&p), 1.0, 1.5 * L0, 0.5).unwrap();
    assert!((all - 1.0).abs() < 1e-9, "{all}");
    let left = runup(&p, &body, 0.0, 1.5 * L0, 0.5).unwrap();
    assert!(left.abs() < 1e-9, "{left}");
    assert!(runup(&p, &body, 5.0, 1.5 * L0, 0.5).is_none());
}

/// Fluid above a bed wall row, with the hydrostatic p = ρ g (h − y).
fn hydrostatic(h: f64) -> Particles {
    let mut p = Particles::new();
    for i in 0..=20 {
        let x = i as f64 * L0;
        push(&mut p, x, 0.0, Kind::Wall);
        push(&mut p, x, -L0, Kind::Dummy);
        let mut k = 1;
        while k as f64 * L0 <= h + 1e-9 {
            push(&mut p, x, k as f64 * L0, Kind::Fluid);
            k += 1;
        }
    }
    for i in 0..p.len() {
        p.pressure[i] = 1000.0 * 9.81 * (h - p.pos[i].y);
    }
    p
}

#[test]
fn pressure_probe_on_a_hydrostatic_field() {
    let h = 1.0;
    let p = hydrostatic(h);
    let exact = |y: f64| 1000.0 * 9.81 * (h - y);
    let r = 2.5 * L0;
    // Inside the water the neighbourhood is symmetric: both estimators
    // are exact for the linear field.
    for est in [
        PressureEstimator::KernelAverage,
        PressureEstimator::LinearFit,
    ] {
        let v = pressure_at(&p, Vec2::new(1.0, 0.5), r, est).unwrap();
        assert!((v - exact(0.5)).abs() < 1e-6, "{est:?}: {v}");
    }
    // On the bed only the water above is seen (dummies are skipped):
    // the average reads low, the linear fit is exact.
    let avg = pressure_at(&p, Vec2::new(1.0, 0.0), r, PressureEstimator::KernelAverage).unwrap();
    let fit = pressure_at(&p, Vec2::new(1.0, 0.0), r, PressureEstimator::LinearFit).unwrap();
    assert!((fit - exact(0.0)).abs() < 1e-6, "{fit}");
    assert!(
        avg < exact(0.0) - 100.0 && avg > exact(0.0) - 1000.0 * 9.81 * r,
        "{avg}"
    );
    assert!(pressure_at(&p, Vec2::new(10.0, 10.0), r, PressureEstimator::LinearFit).is_none());
    // One particle only: the fit falls back to the average.
    let mut one = Particles::new();
    push(&mut one, 0.0, 0.0, Kind::Fluid);
    one.pressure[0] = 7.0;
    let v = pressure_at(&one, Vec2::new(0.01, 0.0), r, PressureEstimator::LinearFit);
    assert_eq!(v, Some(7.0));
}

#[test]
fn surge_front_ignores_detached_particles() {
    let mut p = filled(10, |x| if x < 0.45 { 0.6 } else { 0.1 });
    push(&mut p, 2.0, 0.1, Kind::Fluid);
    let body = main_body(&p, L0);
    assert!((surge_front(&p, &body).unwrap() - 1.0).abs() < 1e-12);
    assert!((surge_front(&p, &fluid(&p)).unwrap() - 2.0).abs() < 1e-12);
    assert!(surge_front(&p, &[]).is_none());
}

#[test]
fn energy_counts_and_global() {
    let mut p = Particles::new();
    push(&mut p, 0.0, 2.0, Kind::Fluid);
    push(&mut p, 1.0, 0.0, Kind::Fluid);
    push(&mut p, 1.0, -1.0, Kind::Wall);
    push(&mut p, 1.0, -2.0, Kind::Dummy);
    p.vel[1] = Vec2::new(3.0, 4.0);
    p.surface[0] = true;
    let (k, u) = energy(&p, 2.0, 10.0);
    assert!((k - 25.0).abs() < 1e-12 && (u - 40.0).abs() < 1e-12);
    let c = counts(&p);
    assert_eq!((c.fluid, c.wall, c.dummy), (2, 1, 1));
    let rec = StepRecord {
        dt: 1e-3,
        courant: 0.05,
        ppe_iterations: 12,
        ..Default::default()
    };
    let g = global(&p, 0.5, 2.0, 10.0, Some(&rec));
    assert_eq!(g.surface, 1);
    assert_eq!(g.ppe_iterations, 12);
    assert!((g.max_speed - 5.0).abs() < 1e-12);
    let g0 = global(&p, 0.0, 2.0, 10.0, None);
    assert_eq!((g0.dt, g0.ppe_iterations), (0.0, 0));
}

#[test]
fn pressure_does_not_depend_on_the_cell_size_of_the_field() {
    // A disordered hydrostatic field: the particles near a point, and the
    // order they are summed in, must not depend on the grid.
    let mut p = hydrostatic(1.0);
    let mut seed: u64 = 7;
    for i in 0..p.len() {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let jitter = (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
        p.pos[i] += Vec2::new(0.3 * L0 * jitter, -0.2 * L0 * jitter);
        p.pressure[i] += 50.0 * jitter;
    }
    let r = 2.5 * L0;
    for est in [
        PressureEstimator::KernelAverage,
        PressureEstimator::LinearFit,
    ] {
        for point in [
            Vec2::new(1.03, 0.0),
            Vec2::new(0.5, 0.47),
            Vec2::new(-0.1, 0.2),
        ] {
            let want = pressure_at(&p, point, r, est);
            assert!(want.is_some());
            for cell in [0.3 * r, L0, 3.0 * r] {
                let got = PressureField::new(&p, cell).at(point, r, est);
                assert_eq!(
                    got.map(f64::to_bits),
                    want.map(f64::to_bits),
                    "{est:?} {point:?} {cell}"
                );
            }
        }
    }
}

/// A tank of `Tank` lattice particles with still water `h` deep.
fn tank_with_water(h: f64) -> (mps_core::geometry::Tank, Particles) {
    let tank = mps_core::geometry::Tank {
        width: 1.0,
        wall_height: 0.8,
        l0: 0.025,
        dummy_layers: 2,
    };
    let mut p = Particles::new();
    tank.add_fluid(&mut p, 0.0, tank.width, |_| h, |_, _| Vec2::zeros());
    tank.add_walls(&mut p);
    (tank, p)
}

#[test]
fn wall_force_of_lattice_hydrostatics_is_rho_g_h2_over_2() {
    // p = ρ g (h + l0/2 − y), clamped at 0 above the lattice surface
    // h + l0/2: the midpoint rule over the wall's segments is exact.
    let (rho_g, h) = (1000.0 * 9.81, 0.5);
    let (tank, mut p) = tank_with_water(h);
    let l0 = tank.l0;
    for i in 0..p.len() {
        p.pressure[i] = (rho_g * (h + 0.5 * l0 - p.pos[i].y)).max(0.0);
    }
    let exact = 0.5 * rho_g * h * h;
    assert_eq!(hydrostatic_force(rho_g, h), exact);
    for wall_x in [0.0, tank.width] {
        let f = wall_force(&p, wall_x, l0);
        assert!(
            ((f - exact) / exact).abs() < 1e-12,
            "{wall_x}: {f} vs {exact}"
        );
    }
}

#[test]
fn wall_force_integrates_a_linear_pressure_exactly_and_reads_only_that_wall() {
    let (tank, mut p) = tank_with_water(0.5);
    let (l0, right) = (tank.l0, tank.width);
    // A linear pressure a + b y on the right wall's column; everything else
    // (fluid next to it, its corner on the bed row, the dummies behind it,
    // the bed and the left wall) carries a large pressure that must not count.
    let (a, b) = (3000.0, -2500.0);
    let mut top: f64 = 0.0;
    for i in 0..p.len() {
        let at = p.pos[i];
        let on_wall = p.kind[i] == Kind::Wall && (at.x - right).abs() < 1e-9 && at.y > 0.5 * l0;
        p.pressure[i] = if on_wall {
            top = top.max(at.y);
            a + b * at.y
        } else {
            1.0e6
        };
    }
    // The segments cover the wall face from l0/2 to the top row + l0/2.
    let (y1, y2) = (0.5 * l0, top + 0.5 * l0);
    let exact = a * (y2 - y1) + 0.5 * b * (y2 * y2 - y1 * y1);
    let f = wall_force(&p, right, l0);
    assert!(((f - exact) / exact).abs() < 1e-12, "{f} vs {exact}");
    // The left wall reads only its own column: 1e6 Pa on each of its rows.
    let rows = (tank.wall_height / l0).round();
    let left = wall_force(&p, 0.0, l0);
    assert!((left - 1.0e6 * rows * l0).abs() < 1e-6, "{left}");
    assert_eq!(wall_force(&p, 0.5, l0), 0.0, "no wall mid-tank");
}
