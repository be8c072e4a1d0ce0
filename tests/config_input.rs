//! Bad configuration and bad touchdown input: a clear error naming what is wrong, no panic.

mod common;

use lunar_dust::config::{ConfigError, LandingConfig, TouchdownConfig};
use lunar_dust::predict::Touchdown;
use proptest::prelude::*;

fn key_of(e: ConfigError) -> String {
    match e {
        ConfigError::Invalid { key, .. } => key,
        other => panic!("expected an out-of-range error, got: {other}"),
    }
}

#[test]
fn the_shipped_configs_parse_and_validate() {
    for f in ["config/paper_disc.yaml", "tests/data/small_bed.yaml"] {
        let c = LandingConfig::load(std::path::Path::new(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert!(c.gravity_mps2 > 1.0);
    }
    let paper = LandingConfig::load(std::path::Path::new("config/paper_disc.yaml")).unwrap();
    assert_eq!(paper.gravity_mps2, 1.68);
    assert_eq!(paper.lander.disc_diameter_m, 0.15);
    assert_eq!(paper.lander.material.density_kg_per_m3, 25_000.0);
    assert_eq!(paper.touchdown.speed_mps, 2.0);
    // Defaults: lunar gravity, the paper's dust.
    let d = LandingConfig::default();
    assert_eq!(d.gravity_mps2, 1.62);
    assert_eq!(d.dust.normal_stiffness_n_per_m, 1e5);
    assert_eq!(d.dust.friction_coefficient, 0.3);
}

#[test]
fn the_calibrated_landing_is_the_paper_s_with_the_fitted_contact_law() {
    let path = std::path::Path::new("config/calibrated_lab.yaml");
    let fitted = LandingConfig::load(path).unwrap_or_else(|e| panic!("{e}"));
    let paper = LandingConfig::load(std::path::Path::new("config/paper_disc.yaml")).unwrap();
    // Everything but the dust's contact law is the paper's landing.
    assert_eq!(
        LandingConfig {
            dust: paper.dust.clone(),
            ..fitted.clone()
        },
        paper
    );
    // The contact law is the one its header (written by `calibrate`) names.
    let text = std::fs::read_to_string(path).unwrap();
    let d = &fitted.dust;
    let named = format!(
        "mu = {}, mu_r = {} (",
        d.friction_coefficient, d.rolling_friction_coefficient
    );
    assert!(
        text.contains(&named),
        "the header does not name {named}: {text}"
    );
    assert!(text.contains(&format!("kn = ks = {:.3e} N/m", d.normal_stiffness_n_per_m)));
    assert_eq!(d.normal_stiffness_n_per_m, d.tangential_stiffness_n_per_m);
    assert!(text.contains("with the physical membrane"), "{text}");
}

#[test]
fn unknown_keys_are_refused_with_their_name_and_place() {
    let e = LandingConfig::from_yaml("bed:\n  fine:\n    r1_minimum_m: 0.002\n", "test.yaml")
        .unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, ConfigError::Parse { .. }), "{msg}");
    assert!(
        msg.contains("test.yaml") && msg.contains("r1_minimum_m"),
        "{msg}"
    );
    let e = LandingConfig::from_yaml("gravity: 1.62\n", "g.yaml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("gravity"), "{e}");
}

#[test]
fn malformed_yaml_and_wrong_types_are_refused() {
    for bad in [
        "bed: [1, 2",
        "gravity_mps2: fast\n",
        "dust:\n  friction_coefficient: {a: 1}\n",
        "\u{0}",
    ] {
        let e = LandingConfig::from_yaml(bad, "bad.yaml").unwrap_err();
        assert!(e.to_string().contains("bad.yaml"), "{e}");
    }
    let missing = LandingConfig::load(std::path::Path::new("/nonexistent/x.yaml")).unwrap_err();
    assert!(matches!(missing, ConfigError::Io { .. }));
}

#[test]
fn out_of_range_values_name_their_key() {
    let cases = [
        ("gravity_mps2: -1.0\n", "gravity_mps2"),
        (
            "dust:\n  normal_stiffness_n_per_m: 0\n",
            "dust.normal_stiffness_n_per_m",
        ),
        (
            "dust:\n  normal_damping_ratio: 1.0\n",
            "dust.normal_damping_ratio",
        ),
        ("bed:\n  fine:\n    r1_min_m: -0.001\n", "bed.fine.r1_min_m"),
        (
            "bed:\n  fine:\n    r1_min_m: 0.004\n    r1_max_m: 0.003\n",
            "bed.fine.r1_max_m",
        ),
        ("bed:\n  fine:\n    shapes: []\n", "bed.fine.shapes"),
        (
            "bed:\n  width_lander_diameters: 0.5\n",
            "bed.width_lander_diameters",
        ),
        (
            "lander:\n  sphere_diameter_m: 0.5\n",
            "lander.sphere_diameter_m",
        ),
        (
            "lander:\n  material:\n    density_kg_per_m3: .nan\n",
            "lander.material.density_kg_per_m3",
        ),
        ("touchdown:\n  speed_mps: 50\n", "touchdown.speed_mps"),
        (
            "prediction:\n  sample_interval_s: 0\n",
            "prediction.sample_interval_s",
        ),
        ("numerics:\n  threads: 0\n", "numerics.threads"),
        ("dust:\n  name: lander\n", "dust.name"),
        (
            "dust:\n  friction_coefficient: -0.1\n",
            "dust.friction_coefficient",
        ),
        (
            "numerics:\n  sleep:\n    enabled: true\n    sleep_speed_mps: 0.1\n    sleep_after_s: 0.02\n    wake_speed_mps: 0.01\n    wake_overlap_fraction: 0.01\n",
            "numerics.sleep.wake_speed_mps",
        ),
    ];
    for (yaml, key) in cases {
        let e = LandingConfig::from_yaml(yaml, "t.yaml").unwrap_err();
        assert_eq!(key_of(e), key, "for {yaml:?}");
    }
}

#[test]
fn materials_are_named_by_their_role() {
    // Unnamed in the file, named by the key; a partial lander material keeps its role's name.
    let c = LandingConfig::from_yaml("lander:\n  material:\n    friction_coefficient: 0.5\n", "t")
        .unwrap();
    assert_eq!(c.dust.name, "dust");
    assert_eq!(c.lander.material.name, "lander");
    assert_eq!(c.lander.material.friction_coefficient, 0.5);
    // The written form (with names) reads back the same.
    let text = serde_saphyr::to_string(&c).unwrap();
    assert_eq!(LandingConfig::from_yaml(&text, "back").unwrap(), c);
}

fn limits() -> TouchdownConfig {
    TouchdownConfig::default()
}

#[test]
fn bad_touchdowns_are_refused_with_a_clear_reason() {
    let ok = Touchdown::from_speed_angle(2.0, 15.0, 0.0, common::LEVEL);
    ok.validate(&limits()).unwrap();
    let cases: Vec<(Touchdown, &str, &str)> = vec![
        (
            Touchdown::from_speed_angle(f64::NAN, 0.0, 0.0, common::LEVEL),
            "touchdown.velocity_mps",
            "NaN",
        ),
        (
            Touchdown::from_speed_angle(0.0, 0.0, 0.0, common::LEVEL),
            "touchdown.speed_mps",
            "> 0",
        ),
        (
            Touchdown::from_speed_angle(-2.0, 0.0, 0.0, common::LEVEL),
            "touchdown.velocity_mps",
            "downwards",
        ),
        (
            Touchdown::from_speed_angle(40.0, 0.0, 0.0, common::LEVEL),
            "touchdown.speed_mps",
            "max_speed",
        ),
        (
            Touchdown::from_speed_angle(2.0, 120.0, 0.0, common::LEVEL),
            "touchdown.velocity_mps",
            "downwards",
        ),
        (
            Touchdown::from_speed_angle(2.0, 75.0, 0.0, common::LEVEL),
            "touchdown.angle_deg",
            "max_angle",
        ),
        (
            Touchdown::from_speed_angle(2.0, 0.0, 0.0, [0.0, 0.0, 0.0, 0.0]),
            "touchdown.attitude_wxyz",
            "zero quaternion",
        ),
        (
            Touchdown::from_speed_angle(2.0, 0.0, 0.0, [f64::INFINITY, 0.0, 0.0, 0.0]),
            "touchdown.attitude_wxyz",
            "finite",
        ),
        // 60° tilt about x: beyond the 30° default limit.
        (
            Touchdown::from_speed_angle(2.0, 0.0, 0.0, [0.866, 0.5, 0.0, 0.0]),
            "touchdown.attitude_wxyz",
            "tilt",
        ),
    ];
    for (td, key, why) in cases {
        match td.validate(&limits()) {
            Err(ConfigError::Invalid {
                key: k,
                requirement,
                value,
            }) => {
                assert_eq!(k, key, "{td:?}");
                assert!(
                    requirement.contains(why) || value.contains(why),
                    "{k}: {requirement} ({value}) lacks {why:?}"
                );
            }
            other => panic!("{td:?}: expected a refusal, got {other:?}"),
        }
    }
    // A velocity given directly, pointing up.
    let up = Touchdown {
        velocity_mps: lunar_dust::dem::Vec3::new(0.0, 0.0, 1.0),
        attitude_wxyz: common::LEVEL,
    };
    assert_eq!(
        key_of(up.validate(&limits()).unwrap_err()),
        "touchdown.velocity_mps"
    );
}

proptest! {
    /// Whatever numbers arrive (a ROS message, a command line), validation answers without
    /// panicking, and accepts only finite, descending, in-range touchdowns.
    #[test]
    fn validation_never_panics(vx in prop::num::f64::ANY, vy in prop::num::f64::ANY, vz in prop::num::f64::ANY,
                               q in prop::array::uniform4(prop::num::f64::ANY)) {
        let td = Touchdown { velocity_mps: lunar_dust::dem::Vec3::new(vx, vy, vz), attitude_wxyz: q };
        if td.validate(&limits()).is_ok() {
            prop_assert!(vz < 0.0 && td.speed_mps() <= limits().max_speed_mps && td.speed_mps() > 0.0);
            prop_assert!(td.tilt_deg() <= limits().max_tilt_deg + 1e-6);
        }
    }
}
