//! Wall containment: no fluid particle crosses a wall.
//!
//! Wall particles sit l0 apart. A fluid particle aimed at the gap between two
//! of them meets each at exactly the collision distance 0.5 l0, so the
//! collision model does not act, and a lone particle is a surface particle
//! (p = 0) on surface wall particles: nothing stops it. The tank faces
//! ([`TankWalls`]) stop it.

use mps_core::geometry::{dummy_layers_for, Tank};
use mps_core::{Bounds, Kind, Particles, Simulation, SolverConfig, TankWalls, TimeStep, Vec2};

const L0: f64 = 0.025;
const SPEED: f64 = 5.0;

/// One fluid particle 2 l0 above the bed, midway between two bed wall
/// particles, moving down at 5 m/s; returns its lowest y and the contacts.
fn fire_at_bed(walls: Option<TankWalls>) -> (f64, usize, Vec2) {
    let tank = Tank {
        width: 10.0 * L0,
        wall_height: 4.0 * L0,
        l0: L0,
        dummy_layers: dummy_layers_for(3.1),
    };
    let mut p = Particles::new();
    p.push(
        Vec2::new(5.5 * L0, 2.0 * L0),
        Vec2::new(0.0, -SPEED),
        Kind::Fluid,
    );
    tank.add_walls(&mut p);
    let mut cfg = SolverConfig::water(L0, 1e-4);
    cfg.method = cfg.method.with_paper_scheme();
    cfg.time_step = TimeStep::Fixed {
        dt: 1e-4,
        max_courant: 0.5,
    };
    cfg.bounds = Some(Bounds {
        min: [-1.0, -1.0],
        max: [1.0, 1.0],
    });
    cfg.walls = walls;
    let mut sim = Simulation::new(p, cfg).unwrap();
    let (mut lowest, mut contacts) = (f64::INFINITY, 0);
    // 0.02 s: at 5 m/s the particle would travel 4 l0, past all dummy layers.
    for _ in 0..200 {
        let rec = sim.step().unwrap();
        contacts += rec.wall_contacts;
        lowest = lowest.min(sim.particles.pos[0].y);
    }
    (lowest, contacts, sim.particles.vel[0])
}

#[test]
fn wall_particles_alone_let_a_fast_particle_through_the_gap() {
    let (lowest, contacts, _) = fire_at_bed(None);
    println!("without tank faces: lowest y = {:.2} l0", lowest / L0);
    assert_eq!(contacts, 0);
    assert!(
        lowest < 0.0,
        "the particle stayed above the bed row (y = {lowest}); the gap test no longer shows the leak"
    );
}

#[test]
fn tank_faces_stop_and_reflect_a_fast_particle() {
    let (lowest, contacts, vel) = fire_at_bed(Some(TankWalls::new(0.0, 10.0 * L0, 0.0)));
    println!(
        "with tank faces: lowest y = {:.3} l0, {contacts} contacts, final velocity ({:.3}, {:.3}) m/s",
        lowest / L0,
        vel.x,
        vel.y
    );
    assert!(contacts >= 1);
    // The bounce happens once it is within 0.5 l0 of the bed row; in the step
    // of the bounce it may first move one step's travel (0.02 l0) closer.
    assert!(lowest > 0.4 * L0, "lowest y {} l0", lowest / L0);
    // Restitution 0.2: it leaves upwards, slower than it came.
    assert!(
        vel.y > 0.0 && vel.y < SPEED,
        "velocity after the bounce {vel:?}"
    );
}

#[test]
fn tank_faces_put_back_a_particle_found_behind_them() {
    let tank = Tank {
        width: 10.0 * L0,
        wall_height: 4.0 * L0,
        l0: L0,
        dummy_layers: 1,
    };
    let mut p = Particles::new();
    // Behind the right face, at rest.
    p.push(Vec2::new(10.3 * L0, 2.0 * L0), Vec2::zeros(), Kind::Fluid);
    tank.add_walls(&mut p);
    let mut cfg = SolverConfig::water(L0, 1e-4);
    cfg.method = cfg.method.with_paper_scheme();
    cfg.gravity = 0.0;
    cfg.walls = Some(TankWalls::new(0.0, 10.0 * L0, 0.0));
    let mut sim = Simulation::new(p, cfg).unwrap();
    let rec = sim.step().unwrap();
    assert_eq!(rec.wall_contacts, 1);
    let x = sim.particles.pos[0].x;
    assert!(
        x <= 10.0 * L0 - 0.5 * L0 + 1e-12,
        "x = {} l0 after the step",
        x / L0
    );
}

#[test]
fn invalid_tank_faces_are_refused_with_the_field_named() {
    let mut cfg = SolverConfig::water(L0, 1e-4);
    cfg.walls = Some(TankWalls::new(1.0, 0.0, 0.0));
    let e = cfg.validate().unwrap_err();
    assert_eq!(e.field, "walls");
    let mut w = TankWalls::new(0.0, 1.0, 0.0);
    w.distance = 1.5;
    cfg.walls = Some(w);
    assert_eq!(cfg.validate().unwrap_err().field, "walls.distance");
}
