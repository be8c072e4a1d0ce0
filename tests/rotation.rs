//! Free rotation of an asymmetric clump: Euler's equations in the body frame. Without torque
//! the angular momentum (world frame) and the rotational energy are constants of the motion.

mod common;

use lunar_dust::dem::shape::ShapeLibrary;
use lunar_dust::dem::{BodyInit, Material, TimeStep, Vec3, World, WorldParams};
use nalgebra::UnitQuaternion;

#[test]
fn torque_free_asymmetric_clump_keeps_angular_momentum_and_energy() {
    let mut w = World::new(WorldParams {
        gravity_mps2: Vec3::zeros(),
        time_step: TimeStep::Fixed(1e-6),
        ..WorldParams::default()
    })
    .unwrap();
    let mat = w.add_material(common::dust()).unwrap();
    // The sub-rounded template has no symmetry: three distinct principal moments.
    let lib = ShapeLibrary::paper();
    let unit = lib.get("sub-rounded").unwrap().unit_shape().unwrap();
    let i = unit.principal_inertia_per_density;
    println!("principal moments (per unit density, R1 = 1): {i:?}");
    assert!(
        i[1] - i[0] > 1e-3 * i[2] && i[2] - i[1] > 1e-3 * i[2],
        "needs three distinct moments"
    );
    let clump = unit.scaled(1e-3, common::RHO);
    let mut init = BodyInit::at(Vec3::new(0.01, 0.02, 0.03));
    init.orientation = UnitQuaternion::from_euler_angles(0.3, -0.7, 1.1);
    // Mostly about the intermediate axis: the unstable case, which tumbles.
    init.angular_velocity_radps = Vec3::new(50.0, 600.0, -30.0);
    let id = w.add_body(&clump, mat, init).unwrap();
    w.prepare().unwrap();
    let l0 = w.angular_momentum(id);
    let e0 = w.kinetic_energy().1;
    let mut worst_e: f64 = 0.0;
    let mut worst_l: f64 = 0.0;
    let w0 = w.angular_velocity(id);
    for _ in 0..100 {
        w.run(1000).unwrap();
        let l = w.angular_momentum(id);
        worst_l = worst_l.max((l - l0).norm() / l0.norm());
        worst_e = worst_e.max((w.kinetic_energy().1 - e0).abs() / e0);
    }
    let turned = (w.angular_velocity(id) - w0).norm() / w0.norm();
    println!(
        "1e5 steps: |dL|/|L| = {worst_l:.2e}, |dE|/E = {worst_e:.2e}, omega changed by {turned:.2}"
    );
    assert_eq!(w.steps(), 100_000);
    assert!(worst_l < 1e-6, "angular momentum drift {worst_l}");
    assert!(worst_e < 1e-6, "rotational energy drift {worst_e}");
    // The angular velocity is not a constant of the motion: it moved.
    assert!(turned > 0.01, "angular velocity barely changed: {turned}");
    // The centre of mass of a free body stays put.
    assert_eq!(w.position(id), Vec3::new(0.01, 0.02, 0.03));
}

/// Euler's equations for a symmetric top (I1 = I2 ≠ I3): in the body frame the angular velocity
/// precesses about the symmetry axis at Ω = (I3 − I1)/I1 · ω3 while ω3 stays constant.
#[test]
fn symmetric_top_precesses_at_the_euler_rate() {
    let mut w = World::new(WorldParams {
        gravity_mps2: Vec3::zeros(),
        time_step: TimeStep::Fixed(1e-6),
        ..WorldParams::default()
    })
    .unwrap();
    let mat = w
        .add_material(Material {
            tangential_damping_ratio: 0.0,
            rolling_friction_coefficient: 0.0,
            rolling_damping_ratio: 0.0,
            ..common::dust()
        })
        .unwrap();
    // Three equal corners at 120° about an axis: a symmetric top.
    let lib = ShapeLibrary::paper();
    let clump = lib
        .get("sub-angular")
        .unwrap()
        .unit_shape()
        .unwrap()
        .scaled(1e-3, common::RHO);
    let i = clump.principal_inertia_kg_m2;
    assert!(
        (i[0] - i[1]).abs() < 1e-4 * i[0] && (i[2] - i[0]) > 0.1 * i[0],
        "{i:?}"
    );
    let mut init = BodyInit::at(Vec3::zeros());
    let q0 = clump.body_to_template.inverse();
    init.orientation = q0; // body axes = world axes at t = 0
    let (w_perp, w3) = (80.0, 500.0);
    init.angular_velocity_radps = Vec3::new(w_perp, 0.0, w3);
    let id = w.add_body(&clump, mat, init).unwrap();
    w.prepare().unwrap();
    let body_omega = |w: &World| {
        w.orientation(id)
            .inverse_transform_vector(&w.angular_velocity(id))
    };
    let omega_euler = (i[2] - i[0]) / i[0] * w3;
    let steps = 20_000u64;
    w.run(steps).unwrap();
    let t = w.time_s();
    let wb = body_omega(&w);
    // Unwrap the precession angle from the body-frame components.
    let angle = wb.y.atan2(wb.x);
    let expected = omega_euler * t; // dω1/dt = −Ω·ω2, dω2/dt = Ω·ω1: counter-clockwise
    let wrapped = (angle - expected + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
        - std::f64::consts::PI;
    println!(
        "t = {t:.4} s: body-frame precession {angle:.5} rad, Euler {:.5} rad (mod 2pi), error {wrapped:.2e} rad",
        expected
    );
    assert!(wrapped.abs() < 1e-4, "precession off by {wrapped} rad");
    // I1 and I2 of the integrated template agree to 7e-6, so ω3 is constant to about that.
    assert!((wb.z - w3).abs() < 1e-5 * w3, "omega3 drifted: {}", wb.z);
    assert!(((wb.x * wb.x + wb.y * wb.y).sqrt() - w_perp).abs() < 1e-3 * w_perp);
}
