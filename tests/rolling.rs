//! Rolling resistance (type C of Ai et al. 2011): a sphere and a clump rolling on a plane
//! decelerate as the constant torque at the cap gives in closed form, one and two threads agree
//! to the bit, a checkpoint keeps the rolling rotation, and without rolling friction the law is
//! the paper's to the bit.

mod common;

use lunar_dust::dem::{BodyInit, Material, ScaledClump, TimeStep, Vec3, Wall, World, WorldParams};

const G: f64 = 9.81;
const R: f64 = 5e-3;

/// A world with gravity `G` down, a fixed step and a floor of `material`.
fn floor_world(material: Material, threads: usize) -> (World, lunar_dust::dem::MaterialId) {
    let mut w = World::new(WorldParams {
        gravity_mps2: Vec3::new(0.0, 0.0, -G),
        time_step: TimeStep::Fixed(2e-6),
        ..WorldParams::default()
    })
    .unwrap();
    w.set_threads(threads).unwrap();
    let m = w.add_material(material).unwrap();
    w.add_wall(Wall::plane("floor", Vec3::zeros(), Vec3::z(), m))
        .unwrap();
    (w, m)
}

fn rolling(mu_r: f64) -> Material {
    Material {
        friction_coefficient: 0.8,
        rolling_friction_coefficient: mu_r,
        rolling_damping_ratio: 0.3,
        ..common::dust()
    }
}

/// Rolls `clump` (resting on the floor at its lowest spheres, rolling along x about y at
/// `v0`) until it stops; returns the distance it rolled and the time it took.
fn roll_out(mu_r: f64, clump: &ScaledClump, v0: f64) -> (f64, f64) {
    let (mut w, m) = floor_world(rolling(mu_r), 1);
    let rest = R - clump.mass_kg * G / (clump.offsets.len() as f64 * common::KN);
    let mut init = BodyInit::at(Vec3::new(0.0, 0.0, rest));
    init.velocity_mps = Vec3::new(v0, 0.0, 0.0);
    init.angular_velocity_radps = Vec3::new(0.0, v0 / R, 0.0);
    let id = w.add_body(clump, m, init).unwrap();
    w.prepare().unwrap();
    let x0 = w.position(id).x;
    loop {
        w.run(500).unwrap();
        if w.velocity(id).x <= 0.0 || w.time_s() > 5.0 {
            break;
        }
    }
    (w.position(id).x - x0, w.time_s())
}

/// A sphere rolling without slipping under the torque cap `μr·R·m·g` decelerates at
/// `a = (5/7)·μr·g` (its inertia about the contact is `7/5·m·R²`): it stops after
/// `v0²/(2a)` in `v0/a`. The elastic wind-up takes a rotation of `m·g/(2.25·kn·μr·R)`, a few
/// microradians here, so the stop lies within a per cent of the closed form.
#[test]
fn a_rolling_sphere_stops_where_the_capped_torque_says() {
    let v0 = 0.05;
    for mu_r in [0.05, 0.2] {
        let sphere = ScaledClump::sphere(R, common::RHO);
        let (s, t) = roll_out(mu_r, &sphere, v0);
        let a = 5.0 / 7.0 * mu_r * G;
        let (s_want, t_want) = (v0 * v0 / (2.0 * a), v0 / a);
        println!("mu_r {mu_r}: {s:.5} m in {t:.4} s, closed form {s_want:.5} m in {t_want:.4} s");
        assert!((s - s_want).abs() < 0.01 * s_want, "{s} against {s_want}");
        assert!(
            (t - t_want).abs() < 0.01 * t_want + 1e-3,
            "{t} against {t_want}"
        );
    }
}

/// Two equal spheres side by side across the rolling direction (one clump, its axis along y)
/// roll as one sphere does: each contact's torque reaches the clump's body, which decelerates
/// at the same `(5/7)·μr·g`.
#[test]
fn a_clump_s_rolling_torque_reaches_its_body() {
    let v0 = 0.05;
    let mu_r = 0.2;
    let s = ScaledClump::sphere(R, common::RHO);
    let (pair, centre) = ScaledClump::from_spheres(
        &[
            (Vec3::new(0.0, -1.2 * R, 0.0), R),
            (Vec3::new(0.0, 1.2 * R, 0.0), R),
        ],
        common::RHO,
    );
    assert!(centre.norm() < 1e-12);
    let (dist, _) = roll_out(mu_r, &pair, v0);
    let (one, _) = roll_out(mu_r, &s, v0);
    let want = v0 * v0 / (2.0 * 5.0 / 7.0 * mu_r * G);
    println!("clump {dist:.5} m, sphere {one:.5} m, closed form {want:.5} m");
    assert!((dist - want).abs() < 0.01 * want, "{dist} against {want}");
}

/// The engine tests' settling box with rolling friction `mu_r`, its lower layers landed.
fn rolling_box(mu_r: f64) -> World {
    let mut w = common::settling_box(600);
    let m = Material {
        normal_stiffness_n_per_m: 1e3,
        tangential_stiffness_n_per_m: 1e3,
        rolling_friction_coefficient: mu_r,
        rolling_damping_ratio: 0.3,
        ..common::dust()
    };
    w.set_material(0, m).unwrap();
    w.prepare().unwrap();
    w.run(15_000).unwrap();
    w
}

/// With rolling friction, a settling box runs the same on one and on two threads, to the bit,
/// and from a checkpoint taken midway (which keeps every contact's rolling rotation) as it
/// would have gone on; the rolling friction changes the settling (it acts).
#[test]
fn with_rolling_friction_threads_and_checkpoints_change_nothing() {
    let base = rolling_box(0.3);
    let bytes = base.checkpoint_bytes(0).unwrap();
    let mut runs = Vec::new();
    for threads in [1, 2] {
        let mut w = World::from_checkpoint_bytes(&bytes, None, "memory").unwrap();
        w.set_threads(threads).unwrap();
        w.run(1000).unwrap();
        runs.push(common::snapshot(&w));
    }
    let differing = |a: &[u64], b: &[u64]| a.iter().zip(b).filter(|(x, y)| x != y).count();
    assert_eq!(
        differing(&runs[0], &runs[1]),
        0,
        "one and two threads differ"
    );
    let mut straight = base;
    straight.run(1000).unwrap();
    assert_eq!(
        differing(&common::snapshot(&straight), &runs[0]),
        0,
        "the checkpoint lost something"
    );
    // Rolling friction acts: the box without it differs.
    let mut plain = rolling_box(0.0);
    plain.run(1000).unwrap();
    assert!(
        differing(&common::snapshot(&plain), &runs[0]) > 0,
        "rolling friction changed nothing"
    );
}

/// Without rolling friction the force pass is the paper's law to the bit: a material whose
/// rolling damping ratio is set but whose coefficient is zero settles exactly as the default.
#[test]
fn without_rolling_friction_the_law_is_unchanged_to_the_bit() {
    let mut a = common::settling_box(300);
    a.run(3000).unwrap();
    let mut b = common::settling_box(300);
    b.set_material(
        0,
        Material {
            normal_stiffness_n_per_m: 1e3,
            tangential_stiffness_n_per_m: 1e3,
            rolling_damping_ratio: 0.3,
            ..common::dust()
        },
    )
    .unwrap();
    b.prepare().unwrap();
    b.run(3000).unwrap();
    assert!(
        common::snapshot(&a) == common::snapshot(&b),
        "the law changed"
    );
}
