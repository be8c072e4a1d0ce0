//! Bonds (springs that carry tension), collision groups and the cylindrical mould: the pieces
//! of the triaxial membrane, each against its analytic expectation.

mod common;
use common::*;
use lunar_dust::dem::{BodyInit, BondParams, NormalDashpot, Vec3, Wall, World};

fn bond(k: f64, beta: f64) -> BondParams {
    BondParams {
        normal_stiffness_n_per_m: k,
        shear_stiffness_n_per_m: k,
        damping_ratio: beta,
    }
}

#[test]
fn a_bonded_pair_oscillates_at_the_spring_frequency_and_conserves_energy() {
    // Two equal spheres 3 mm apart (not touching), bonded with k = 100 N/m, no damping; b
    // leaves at v0 along the bond: the stretch is (v0/ω)·sin(ωt), ω = sqrt(k/m_eff).
    let mut w = world(0.01, Vec3::zeros(), NormalDashpot::NoTension);
    let m = w.add_material(material(0.0, 0.0, 0.0)).unwrap();
    let a = w.add_sphere(R, m, BodyInit::at(Vec3::zeros())).unwrap();
    let v0 = 0.01;
    let mut init = BodyInit::at(Vec3::new(3e-3, 0.0, 0.0));
    init.velocity_mps = Vec3::new(v0, 0.0, 0.0);
    let b = w.add_sphere(R, m, init).unwrap();
    let k = 100.0;
    w.add_bond(a, b, bond(k, 0.0)).unwrap();
    w.prepare().unwrap();
    let omega = (k / (0.5 * sphere_mass())).sqrt();
    let period = std::f64::consts::TAU / omega;
    let dt = w.dt_s();
    let steps = (period / dt).round() as u64;
    let mut max_stretch: f64 = 0.0;
    let mut min_stretch: f64 = 0.0;
    for _ in 0..steps {
        w.step().unwrap();
        let s = (w.position(b) - w.position(a)).norm() - 3e-3;
        max_stretch = max_stretch.max(s);
        min_stretch = min_stretch.min(s);
    }
    let amplitude = v0 / omega;
    println!("stretch {max_stretch:.4e} / {min_stretch:.4e}, expected +-{amplitude:.4e}");
    assert!((max_stretch - amplitude).abs() < 1e-3 * amplitude);
    // The bond pulls back in tension as hard as it pushes in compression.
    assert!((min_stretch + amplitude).abs() < 1e-3 * amplitude);
    // After one period the relative velocity is back to v0, the kinetic energy with it.
    let (ke, _) = w.kinetic_energy();
    let ke0 = 0.5 * sphere_mass() * v0 * v0;
    println!("KE after one period {ke:.6e}, initially {ke0:.6e}");
    assert!((ke - ke0).abs() < 1e-3 * ke0, "KE {ke} vs {ke0}");
    // Momentum is conserved exactly by an equal and opposite pair.
    let p = (w.velocity(a) + w.velocity(b)) * sphere_mass();
    assert!((p.x - sphere_mass() * v0).abs() < 1e-12 * sphere_mass() * v0);
}

#[test]
fn a_damped_bond_holds_a_hanging_sphere_at_the_static_stretch() {
    // A prescribed (fixed) sphere holding a free one 3 mm below it by a damped bond under
    // gravity: at rest the bond stretches by m·g/k.
    let g = 9.81;
    let mut w = world(0.05, Vec3::new(0.0, 0.0, -g), NormalDashpot::NoTension);
    let m = w.add_material(material(0.7, 0.7, 0.3)).unwrap();
    let mut fixed = BodyInit::at(Vec3::new(0.0, 0.0, 0.01));
    fixed.motion = lunar_dust::dem::Motion::Prescribed;
    let top = w.add_sphere(R, m, fixed).unwrap();
    let hanging = w
        .add_sphere(R, m, BodyInit::at(Vec3::new(0.0, 0.0, 0.007)))
        .unwrap();
    let k = 50.0;
    w.add_bond(top, hanging, bond(k, 0.7)).unwrap();
    w.prepare().unwrap();
    w.run((0.3 / w.dt_s()) as u64).unwrap();
    let stretch = 3e-3 - (w.position(top) - w.position(hanging)).norm();
    let expect = -sphere_mass() * g / k;
    println!("stretch {stretch:.6e} m, expected {expect:.6e} m");
    assert!((stretch - expect).abs() < 1e-4 * expect.abs());
    assert!((w.bond_force(hanging).z - sphere_mass() * g).abs() < 1e-6);
    assert!(w.contact_force(hanging).norm() < 1e-12);
}

#[test]
fn spheres_of_one_collision_group_pass_through_each_other() {
    let run = |group_b: u32| -> f64 {
        let mut w = world(0.05, Vec3::zeros(), NormalDashpot::NoTension);
        let m = w.add_material(material(0.7, 0.7, 0.3)).unwrap();
        let mut ia = BodyInit::at(Vec3::zeros());
        ia.collision_group = 7;
        let mut ib = BodyInit::at(Vec3::new(1.5e-3, 0.0, 0.0));
        ib.collision_group = group_b;
        w.add_sphere(R, m, ia).unwrap();
        let b = w.add_sphere(R, m, ib).unwrap();
        w.prepare().unwrap();
        w.run(100).unwrap();
        w.velocity(b).x
    };
    // Same group: overlapping by half a radius, no force.
    assert_eq!(run(7), 0.0);
    // Another group, or none: they repel.
    assert!(run(8) > 0.0);
    assert!(run(0) > 0.0);
}

#[test]
fn a_sphere_pushed_into_the_cylinder_wall_rests_at_the_static_overlap() {
    let mut w = world(0.05, Vec3::zeros(), NormalDashpot::NoTension);
    let m = w.add_material(material(0.7, 0.7, 0.3)).unwrap();
    let radius = 0.02;
    w.add_wall(Wall::z_cylinder(
        "mould",
        Vec3::new(0.0, 0.0, 0.0),
        radius,
        m,
    ))
    .unwrap();
    // A sphere inside, pushed outwards along (1, 1)/sqrt 2 by 1 N.
    let dir = Vec3::new(1.0, 1.0, 0.0).normalize();
    let s = w
        .add_sphere(R, m, BodyInit::at(dir * (radius - 2.0 * R)))
        .unwrap();
    let f = 1.0;
    w.set_applied_force(s, dir * f).unwrap();
    w.prepare().unwrap();
    w.run((0.2 / w.dt_s()) as u64).unwrap();
    let rho = w.position(s).xy().norm();
    let expect = radius - R + f / KN;
    println!("rest at rho = {rho:.9} m, expected {expect:.9} m");
    assert!((rho - expect).abs() < 1e-9);
    assert!((w.wall_force(0) - dir * f).norm() < 1e-6);
    // The wall pushes towards the axis only: no vertical or tangential part.
    assert!(w.position(s).z.abs() < 1e-12);
}

#[test]
fn a_bonded_world_checkpoints_and_continues_bit_for_bit() {
    let build = || -> World {
        let mut w = world(0.05, Vec3::new(0.0, 0.0, -1.62), NormalDashpot::NoTension);
        let m = w.add_material(material(0.7, 0.7, 0.3)).unwrap();
        w.add_wall(Wall::plane("floor", Vec3::zeros(), Vec3::z(), m))
            .unwrap();
        // A chain of five overlapping bonded spheres falling onto the floor, tilted.
        let mut ids = Vec::new();
        for i in 0..5 {
            let mut init = BodyInit::at(Vec3::new(1.5e-3 * i as f64, 0.0, 3e-3 + 1e-3 * i as f64));
            init.collision_group = 1;
            ids.push(w.add_sphere(R, m, init).unwrap());
        }
        for p in ids.windows(2) {
            w.add_bond(p[0], p[1], bond(200.0, 0.5)).unwrap();
        }
        w
    };
    let mut a = build();
    a.run(2000).unwrap();
    let bytes = a.checkpoint_bytes(42).unwrap();
    let mut b = World::from_checkpoint_bytes(&bytes, Some(42), "test").unwrap();
    assert_eq!(b.bonds().len(), 4);
    a.run(3000).unwrap();
    b.run(3000).unwrap();
    for i in 0..5 {
        let id = lunar_dust::dem::BodyId(i);
        assert_eq!(a.position(id), b.position(id));
    }
    // The chain landed and holds together: every bond near its rest length.
    for i in 0..4 {
        let d = (a.position(lunar_dust::dem::BodyId(i + 1))
            - a.position(lunar_dust::dem::BodyId(i)))
        .norm();
        let rest = a.bonds().rest_length_m[i as usize];
        assert!((d - rest).abs() < 0.05 * rest, "bond {i}: {d} vs {rest}");
    }
}

#[test]
fn bad_bonds_are_refused_naming_the_problem() {
    let mut w = world(0.05, Vec3::zeros(), NormalDashpot::NoTension);
    let m = w.add_material(material(0.7, 0.7, 0.3)).unwrap();
    let a = w.add_sphere(R, m, BodyInit::at(Vec3::zeros())).unwrap();
    let b = w
        .add_sphere(R, m, BodyInit::at(Vec3::new(3e-3, 0.0, 0.0)))
        .unwrap();
    let e = w.add_bond(a, b, bond(-1.0, 0.1)).unwrap_err().to_string();
    assert!(e.contains("normal_stiffness_n_per_m"), "{e}");
    let e = w.add_bond(a, b, bond(1.0, 1.0)).unwrap_err().to_string();
    assert!(e.contains("damping_ratio"), "{e}");
    let e = w.add_bond(a, a, bond(1.0, 0.1)).unwrap_err().to_string();
    assert!(e.contains("itself"), "{e}");
    let e = w
        .add_bond(a, lunar_dust::dem::BodyId(99), bond(1.0, 0.1))
        .unwrap_err()
        .to_string();
    assert!(e.contains("unknown body 99"), "{e}");
    // A clump of two spheres is not a membrane particle.
    let clump = lunar_dust::dem::ScaledClump::from_spheres(
        &[(Vec3::zeros(), R), (Vec3::new(R, 0.0, 0.0), R)],
        RHO,
    )
    .0;
    let c = w
        .add_body(&clump, m, BodyInit::at(Vec3::new(0.0, 0.01, 0.0)))
        .unwrap();
    let e = w.add_bond(a, c, bond(1.0, 0.1)).unwrap_err().to_string();
    assert!(e.contains("not a one-sphere body"), "{e}");
    // A world with bonds cannot sleep.
    w.add_bond(a, b, bond(1.0, 0.1)).unwrap();
    let mut p = w.params().clone();
    p.sleep.enabled = true;
    w.set_params(p).unwrap();
    let e = w.prepare().unwrap_err().to_string();
    assert!(e.contains("bonds"), "{e}");
}

#[test]
fn a_stiff_bonded_sheet_is_stable_at_the_default_step() {
    // A 12 x 12 sheet of spheres 2.5 mm apart (not touching), each bonded to its four
    // neighbours by bonds ten times stiffer than the contacts, so that the bonds set the step;
    // every sphere starts with a random velocity and spin. The default step must keep the
    // sheet's energy bounded, undamped and at the membrane's damping ratio 0.7. The fastest
    // mode is a shear mode of the bond points that turns neighbouring spheres against each
    // other (its inverse mass counts both spheres' translation and rotation at the bond
    // points, 3.5 times the normal mode's), and at β = 0.7 the bond's dashpot, set with the
    // translational mass, over-damps that mode, which lowers the scheme's limit further.
    for beta in [0.0, 0.7] {
        let (dt, e0, e_max) = bonded_sheet_energy(beta);
        // Undamped and frictionless, the kinetic energy trades with the bonds' elastic energy
        // (on average half each); an unstable mode grows by orders of magnitude.
        println!(
            "beta {beta}: dt {dt:.3e} s; kinetic energy at most {e_max:.3e} J, initially {e0:.3e} J"
        );
        assert!(
            e_max < 2.0 * e0,
            "beta {beta}: kinetic energy grew from {e0:.3e} to {e_max:.3e} J"
        );
    }
}

/// The bonded sheet of [`a_stiff_bonded_sheet_is_stable_at_the_default_step`] run for 20 000
/// steps: (step, initial kinetic energy, largest kinetic energy seen), s and J.
fn bonded_sheet_energy(beta: f64) -> (f64, f64, f64) {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let mut w = World::new(lunar_dust::dem::WorldParams {
        gravity_mps2: Vec3::zeros(),
        ..Default::default()
    })
    .unwrap();
    let m = w.add_material(material(0.0, 0.0, 0.0)).unwrap();
    let n = 12;
    let mut ids = Vec::new();
    for i in 0..n * n {
        let mut init = BodyInit::at(Vec3::new((i % n) as f64, (i / n) as f64, 0.0) * 2.5e-3);
        let mut r = || rng.random::<f64>() - 0.5;
        init.velocity_mps = Vec3::new(r(), r(), r()) * 1e-3;
        init.angular_velocity_radps = Vec3::new(r(), r(), r());
        ids.push(w.add_sphere(R, m, init).unwrap());
    }
    for i in 0..n * n {
        if i % n + 1 < n {
            w.add_bond(ids[i], ids[i + 1], bond(10.0 * KN, beta))
                .unwrap();
        }
        if i + n < n * n {
            w.add_bond(ids[i], ids[i + n], bond(10.0 * KN, beta))
                .unwrap();
        }
    }
    w.prepare().unwrap();
    let (ke0, re0) = w.kinetic_energy();
    let mut e_max: f64 = 0.0;
    for _ in 0..200 {
        if w.run(100).is_err() {
            return (w.dt_s(), ke0 + re0, f64::INFINITY);
        }
        let (ke, re) = w.kinetic_energy();
        e_max = e_max.max(ke + re);
    }
    (w.dt_s(), ke0 + re0, e_max)
}
