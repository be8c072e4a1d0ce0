//! Walls (planes, boxes, moving platens) and rigid bodies made of spheres (prescribed or free).

mod common;
use common::*;
use lunar_dust::dem::{BodyInit, Motion, NormalDashpot, ScaledClump, Vec3, Wall};

const G: f64 = 1.62;

#[test]
fn a_sphere_comes_to_rest_on_a_box_at_the_static_overlap() {
    let mut w = world(0.1, Vec3::new(0.0, 0.0, -G), NormalDashpot::NoTension);
    let m = w.add_material(material(0.7, 0.7, 0.3)).unwrap();
    // A 1 cm cube with its top at z = 5 mm; the sphere lands off-centre on the top face.
    w.add_wall(Wall::cuboid("block", Vec3::zeros(), Vec3::repeat(5e-3), m))
        .unwrap();
    let s = w
        .add_sphere(R, m, BodyInit::at(Vec3::new(2e-3, -1e-3, 8e-3)))
        .unwrap();
    w.prepare().unwrap();
    w.run((0.5 / w.dt_s()) as u64).unwrap();
    let z = w.position(s).z;
    let expect = 5e-3 + R - sphere_mass() * G / KN;
    println!("rest height {z:.9} m, expected {expect:.9} m");
    assert!((z - expect).abs() < 1e-9, "z = {z}");
    assert!(w.velocity(s).norm() < 1e-6);
    assert!((w.wall_force(0).z + sphere_mass() * G).abs() < 1e-6 * sphere_mass() * G);
}

#[test]
fn a_rising_platen_carries_a_sphere_at_its_speed() {
    let mut w = world(0.1, Vec3::new(0.0, 0.0, -G), NormalDashpot::NoTension);
    let m = w.add_material(material(0.7, 0.7, 0.3)).unwrap();
    let platen = w
        .add_wall(Wall::plane("platen", Vec3::zeros(), Vec3::z(), m))
        .unwrap();
    let s = w
        .add_sphere(
            R,
            m,
            BodyInit::at(Vec3::new(0.0, 0.0, R - sphere_mass() * G / KN)),
        )
        .unwrap();
    let v = 0.01;
    w.set_wall_velocity(platen, Vec3::new(0.0, 0.0, v)).unwrap();
    w.prepare().unwrap();
    w.run((0.2 / w.dt_s()) as u64).unwrap();
    let vz = w.velocity(s).z;
    println!(
        "sphere {vz:.6} m/s, platen {v} m/s; platen at z = {:.6}",
        v * w.time_s()
    );
    assert!((vz - v).abs() < 1e-4 * v, "sphere moves at {vz}");
    // Carried, not left behind: still resting on the platen.
    let gap = w.position(s).z - R - v * w.time_s();
    assert!(gap.abs() < 1e-6, "gap {gap}");
}

#[test]
fn a_prescribed_sphere_platen_measures_the_load_it_carries() {
    // A fixed rigid body of 9 spheres (a small platen) under a resting sphere: the reaction it
    // records is the sphere's weight.
    let mut w = world(0.1, Vec3::new(0.0, 0.0, -G), NormalDashpot::NoTension);
    let m = w.add_material(material(0.7, 0.7, 0.3)).unwrap();
    let mut spheres = Vec::new();
    for i in -1..=1 {
        for j in -1..=1 {
            spheres.push((Vec3::new(i as f64 * 1.8e-3, j as f64 * 1.8e-3, 0.0), R));
        }
    }
    let (plate, com) = ScaledClump::from_spheres(&spheres, 2770.0);
    let mut init = BodyInit::at(com);
    init.motion = Motion::Prescribed;
    init.orientation = plate.body_to_template.inverse();
    let p = w.add_body(&plate, m, init).unwrap();
    let s = w
        .add_sphere(R, m, BodyInit::at(Vec3::new(0.0, 0.0, 2.0 * R + 1e-4)))
        .unwrap();
    w.prepare().unwrap();
    w.run((0.5 / w.dt_s()) as u64).unwrap();
    let load = w.force(p).z;
    let weight = sphere_mass() * G;
    println!("platen reaction {load:.6e} N, sphere weight {weight:.6e} N");
    assert!((load + weight).abs() < 1e-6 * weight, "reaction {load}");
    assert_eq!(w.position(p), com, "a prescribed body at rest stays put");
    assert!(w.velocity(s).norm() < 1e-6);
}

#[test]
fn a_falling_disc_of_spheres_lands_flat_and_rests() {
    // A free rigid disc of 7 touching spheres (a miniature lander) dropped onto a floor.
    let mut w = world(0.1, Vec3::new(0.0, 0.0, -G), NormalDashpot::NoTension);
    let m = w.add_material(material(0.7, 0.7, 0.7)).unwrap();
    w.add_wall(Wall::plane("floor", Vec3::zeros(), Vec3::z(), m))
        .unwrap();
    let mut spheres = vec![(Vec3::new(0.0, 0.0, 5e-3), R)];
    for k in 0..6 {
        let a = k as f64 * std::f64::consts::FRAC_PI_3;
        spheres.push((Vec3::new(2.0 * R * a.cos(), 2.0 * R * a.sin(), 5e-3), R));
    }
    let (disc, com) = ScaledClump::from_spheres(&spheres, 2770.0);
    // Union of 7 non-overlapping spheres: mass is 7 sphere masses, to the integration error.
    assert!(
        (disc.mass_kg / (7.0 * sphere_mass()) - 1.0).abs() < 1e-4,
        "{}",
        disc.mass_kg
    );
    let mut init = BodyInit::at(com);
    init.orientation = disc.body_to_template.inverse();
    let d = w.add_body(&disc, m, init).unwrap();
    w.prepare().unwrap();
    w.run((0.6 / w.dt_s()) as u64).unwrap();
    let z = w.position(d).z;
    let expect = R - 7.0 * sphere_mass() * G / (7.0 * KN);
    println!("disc rests at z = {z:.9} m (expected {expect:.9} m)");
    assert!((z - expect).abs() < 1e-8, "z = {z}");
    assert!(w.velocity(d).norm() < 1e-6 && w.angular_velocity(d).norm() < 1e-3);
    assert_eq!(w.touching_wall_pairs(), 7, "all seven spheres on the floor");
}
