//! Invalid parameters are refused when the model is built, with the parameter's name.

mod common;
use common::*;
use lunar_dust::dem::{BodyInit, DemError, Material, TimeStep, Vec3, Wall, World, WorldParams};
use proptest::prelude::*;

fn name_of(e: DemError) -> String {
    match e {
        DemError::InvalidParameter { name, .. } => name,
        other => panic!("expected InvalidParameter, got {other}"),
    }
}

fn bad_values() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(0.0),
        (-1e12f64..-1e-12),
    ]
}

proptest! {
    #[test]
    fn bad_stiffness_density_or_friction_is_named(v in bad_values(), field in 0usize..4) {
        let mut m = material(0.5, 0.5, 0.3);
        let expect = match field {
            0 => { m.normal_stiffness_n_per_m = v; "normal_stiffness_n_per_m" }
            1 => { m.tangential_stiffness_n_per_m = v; "tangential_stiffness_n_per_m" }
            2 => { m.density_kg_per_m3 = v; "density_kg_per_m3" }
            _ => {
                if v == 0.0 { return Ok(()); } // zero friction is legal
                m.friction_coefficient = v; "friction_coefficient"
            }
        };
        let mut w = World::new(WorldParams::default()).unwrap();
        let name = name_of(w.add_material(m).unwrap_err());
        prop_assert_eq!(name, format!("material[test].{expect}"));
    }

    #[test]
    fn damping_ratio_outside_zero_one_is_refused(b in prop_oneof![Just(1.0), Just(f64::NAN), 1.0f64..100.0, -100.0f64..-1e-9]) {
        let mut w = World::new(WorldParams::default()).unwrap();
        let e = w.add_material(material(b, 0.1, 0.3)).unwrap_err();
        prop_assert_eq!(name_of(e), "material[test].normal_damping_ratio");
        let e = w.add_material(material(0.1, b, 0.3)).unwrap_err();
        prop_assert_eq!(name_of(e), "material[test].tangential_damping_ratio");
    }

    #[test]
    fn bad_radius_or_state_is_refused(v in bad_values()) {
        let mut w = World::new(WorldParams::default()).unwrap();
        let m = w.add_material(material(0.5, 0.5, 0.3)).unwrap();
        prop_assert_eq!(name_of(w.add_sphere(v, m, BodyInit::at(Vec3::zeros())).unwrap_err()), "body[0].radius_m");
        if !v.is_finite() {
            let e = w.add_sphere(1e-3, m, BodyInit::at(Vec3::new(0.0, v, 0.0))).unwrap_err();
            prop_assert_eq!(name_of(e), "body[0].position_m.y");
            let mut init = BodyInit::at(Vec3::zeros());
            init.velocity_mps = Vec3::new(v, 0.0, 0.0);
            prop_assert_eq!(name_of(w.add_sphere(1e-3, m, init).unwrap_err()), "body[0].velocity_mps.x");
            let e = World::new(WorldParams { gravity_mps2: Vec3::new(0.0, 0.0, v), ..WorldParams::default() }).err().unwrap();
            prop_assert_eq!(name_of(e), "gravity_mps2.z");
        }
        let e = World::new(WorldParams { time_step: TimeStep::Fixed(v), ..WorldParams::default() }).err().unwrap();
        prop_assert_eq!(name_of(e), "time_step");
    }
}

#[test]
fn a_zero_mass_clump_and_a_bad_wall_are_refused() {
    let mut w = World::new(WorldParams::default()).unwrap();
    let m = w.add_material(material(0.5, 0.5, 0.3)).unwrap();
    let mut c = lunar_dust::dem::ScaledClump::sphere(1e-3, 2770.0);
    c.mass_kg = 0.0;
    assert_eq!(
        name_of(w.add_body(&c, m, BodyInit::at(Vec3::zeros())).unwrap_err()),
        "body[0].mass_kg"
    );
    let e = w
        .add_wall(Wall::plane(
            "floor",
            Vec3::new(f64::NAN, 0.0, 0.0),
            Vec3::z(),
            m,
        ))
        .unwrap_err();
    assert_eq!(name_of(e), "wall[floor].point_m.x");
    assert!(matches!(
        w.add_sphere(1e-3, 9, BodyInit::at(Vec3::zeros())),
        Err(DemError::InvalidModel(_))
    ));
}

/// 0.8·sqrt(m/kn) at β = 0.7 makes a binary collision gain energy (ω·dt = 1.13 > 1.04): it is
/// refused, with the bound and the default in the message; the default itself is accepted.
#[test]
fn a_step_above_the_stable_bound_is_refused() {
    let t0 = (sphere_mass() / KN).sqrt();
    let mut w = World::new(WorldParams {
        time_step: TimeStep::Fixed(0.8 * t0),
        ..WorldParams::default()
    })
    .unwrap();
    let m = w
        .add_material(Material {
            tangential_damping_ratio: 0.0,
            rolling_friction_coefficient: 0.0,
            rolling_damping_ratio: 0.0,
            ..material(0.7, 0.0, 0.3)
        })
        .unwrap();
    w.add_sphere(R, m, BodyInit::at(Vec3::zeros())).unwrap();
    match w.prepare().unwrap_err() {
        DemError::TimeStepTooLarge {
            dt_s,
            bound_s,
            default_s,
            limiting,
        } => {
            assert_eq!(dt_s, 0.8 * t0);
            // ω·dt ≤ 2(sqrt(1+β²) − β) with ω = sqrt(2·kn/m): bound = 0.7364·t0.
            let expect = 2.0 * ((1.0f64 + 0.49).sqrt() - 0.7) / 2f64.sqrt() * t0;
            assert!(
                (bound_s - expect).abs() < 1e-9 * t0,
                "{bound_s} vs {expect}"
            );
            assert!(limiting.contains("normal"), "{limiting}");
            assert!(default_s < bound_s);
        }
        e => panic!("wrong error {e}"),
    }
    let mut ok = World::new(WorldParams::default()).unwrap();
    let m = ok.add_material(material(0.7, 0.0, 0.3)).unwrap();
    ok.add_sphere(R, m, BodyInit::at(Vec3::zeros())).unwrap();
    ok.prepare().unwrap();
    assert!(ok.dt_s() > 0.1 * t0 && ok.dt_s() < 0.74 * t0);
}

#[test]
fn an_overflowing_run_reports_the_body_and_step_instead_of_carrying_infinities() {
    // A finite but absurd applied force overflows the velocity: the step fails with the body
    // and the step named, instead of silently carrying infinities into the contacts.
    let mut w = World::new(WorldParams::default()).unwrap();
    let m = w.add_material(material(0.5, 0.5, 0.3)).unwrap();
    w.add_sphere(R, m, BodyInit::at(Vec3::zeros())).unwrap();
    let b = w
        .add_sphere(R, m, BodyInit::at(Vec3::new(0.0, 0.0, 3.0 * R)))
        .unwrap();
    w.run(10).unwrap();
    w.set_applied_force(b, Vec3::new(f64::MAX, 0.0, 0.0))
        .unwrap();
    match w.run(10) {
        Err(DemError::NonFinite {
            body,
            step,
            quantity,
            ..
        }) => {
            assert_eq!(body, b.0 as usize);
            assert!(step > 10 && step <= 20, "step {step}");
            assert!(
                quantity == "velocity" || quantity == "position",
                "{quantity}"
            );
        }
        other => panic!("expected a NonFinite report, got {other:?}"),
    }
}
