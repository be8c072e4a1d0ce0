//! The soil, the erosion law and the plume configurations, against independent expectations
//! (closed forms, the sources' own numbers).

use nalgebra::{Unit, UnitQuaternion, Vector3};

use super::config::{APOLLO_LM_YAML, CHANGE4_YAML, PlumeConfig};
use super::erosion::{energy_flux_w_per_m2, mean_molecular_speed_m_per_s, rate_kg_per_m2_s};
use super::soil::Soil;

fn apollo() -> PlumeConfig {
    PlumeConfig::from_yaml(APOLLO_LM_YAML, "apollo").unwrap()
}

fn tilted(deg: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Unit::new_normalize(Vector3::x()), deg.to_radians())
}

#[test]
fn the_size_distribution_is_carrier_s_mean_curve() {
    let s = Soil::default();
    // The fit's median, and its percent finer read off the fitted curve at 20 um and 1 mm
    // (the log-normal of mean ln(d / mm) = -2.649, sigma 1.786: 24.0 % and 93.1 %).
    assert!((s.mass_fraction_finer(70.7e-6) - 0.5).abs() < 1e-3);
    assert!((s.mass_fraction_finer(20e-6) - 0.240).abs() < 2e-3);
    assert!((s.mass_fraction_finer(1e-3) - 0.931).abs() < 2e-3);
    let all = s.size_classes_covering_all();
    let total: f64 = all.iter().map(|c| c.mass_fraction).sum();
    assert!((total - 1.0).abs() < 1e-12, "{total}");
    let inner: f64 = s.size_classes().iter().map(|c| c.mass_fraction).sum();
    assert!((inner - (s.mass_fraction_finer(1e-3) - s.mass_fraction_finer(1e-6))).abs() < 1e-12);
}

#[test]
fn the_bulk_density_profile_and_its_integral_agree() {
    let s = Soil::default();
    // Lunar Sourcebook: 1.30 g/cm^3 at the surface, 1.92 deep.
    assert!((s.bulk_density_kg_per_m3(0.0) - 1920.0 * 0.122 / 0.18).abs() < 1e-9);
    assert!((s.bulk_density_kg_per_m3(0.0) - 1301.3).abs() < 0.1);
    assert!(s.bulk_density_kg_per_m3(10.0) > 1900.0);
    // The areal mass is the integral of the density (midpoint rule, 1e5 steps).
    for depth in [0.001, 0.007, 0.05, 0.5] {
        let n = 100_000;
        let dz = depth / n as f64;
        let num: f64 = (0..n)
            .map(|i| s.bulk_density_kg_per_m3((i as f64 + 0.5) * dz) * dz)
            .sum();
        let m = s.areal_mass_kg_per_m2(depth);
        assert!((m - num).abs() < 1e-8 * m, "{depth}: {m} vs {num}");
        assert!((s.depth_of_areal_mass_m(m) - depth).abs() < 1e-12 * depth.max(1.0));
    }
}

#[test]
fn metzger_s_rate_by_hand() {
    let s = Soil::default();
    let g = 1.62;
    // Below and at the threshold, nothing.
    assert_eq!(rate_kg_per_m2_s(&s, 0.0, 0.0, g), 0.0);
    assert_eq!(rate_kg_per_m2_s(&s, 0.123, 0.0, g), 0.0);
    // At E = 1 W/m^2 on the surface: 1301.3 * 0.0029 * 0.877 / (1301.3 * 1.62 * 267e-6 + 0.289).
    let rho = 1920.0 * 0.122 / 0.18;
    let expected = rho * 0.0029 * (1.0 - 0.123) / (rho * g * 1.5 * 178e-6 + 0.289);
    let got = rate_kg_per_m2_s(&s, 1.0, 0.0, g);
    assert!(
        (got - expected).abs() < 1e-12 * expected,
        "{got} vs {expected}"
    );
    assert!((got - 3.885).abs() < 1e-3, "{got}");
    // The rate rises with the energy flux, and with the density at depth.
    assert!(rate_kg_per_m2_s(&s, 2.0, 0.0, g) > got);
    assert!(rate_kg_per_m2_s(&s, 1.0, 0.05, g) > got);
    // E = 3 tau^2 / (rho vbar); vbar = sqrt(8 R T / pi).
    let vbar = mean_molecular_speed_m_per_s(403.6, 500.0);
    assert!((vbar - (8.0f64 * 403.6 * 500.0 / std::f64::consts::PI).sqrt()).abs() < 1e-9);
    let e = energy_flux_w_per_m2(0.5, 1e-4, vbar, f64::INFINITY);
    assert!((e - 3.0 * 0.25 / (1e-4 * vbar)).abs() < 1e-9 * e);
    assert_eq!(energy_flux_w_per_m2(0.5, 0.0, vbar, f64::INFINITY), 0.0);
    // Capped: the sublayer at the edge speed, rho u_e^2 vbar / 12.
    let capped = energy_flux_w_per_m2(0.5, 1e-4, vbar, 1.0);
    assert!((capped - 1e-4 * vbar / 12.0).abs() < 1e-12 * capped);
}

#[test]
fn the_configurations_parse_and_bad_keys_are_named() {
    let cfg = apollo();
    // The lunar weight near touchdown: 7 300 kg at 1.62 m/s^2.
    assert!((cfg.hover_thrust_n() - 11_826.0).abs() < 1e-9);
    let tilt = 20.0f64.to_radians();
    let engines = cfg.engines(10.0, 11_826.0, &tilted(20.0));
    assert_eq!(engines.len(), 1);
    assert_eq!(engines[0].thrust_n, 11_826.0);
    assert!((engines[0].position_m - nalgebra::Vector3::new(0.0, 0.0, 10.0)).norm() < 1e-12);
    assert!(
        (engines[0].axis.z + tilt.cos()).abs() < 1e-12,
        "{:?}",
        engines[0].axis
    );
    let ce4 = PlumeConfig::from_yaml(CHANGE4_YAML, "ce4").unwrap();
    assert!((ce4.hover_thrust_n() - 1944.0).abs() < 1e-9);
    // The configuration names a bad key.
    let bad = APOLLO_LM_YAML.replace("exit_mach: 4.36", "exit_mach: 0.5");
    let e = PlumeConfig::from_yaml(&bad, "bad.yaml")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("lander.engines[0].exit_mach") && e.contains("bad.yaml"),
        "{e}"
    );
    for (from, to, key) in [
        (
            "launch_heights: 8",
            "launch_heights: 0",
            "ejecta.launch_heights",
        ),
        (
            "capture_radius_m: 100",
            "capture_radius_m: -1",
            "ejecta.capture_radius_m",
        ),
    ] {
        let bad = APOLLO_LM_YAML.replace(from, to);
        let e = PlumeConfig::from_yaml(&bad, "bad.yaml")
            .unwrap_err()
            .to_string();
        assert!(e.contains(key), "{e}");
    }
    let e = PlumeConfig::from_yaml("gravity_mps2: 1.62\nlander: 3\n", "x.yaml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("x.yaml"), "{e}");
}
