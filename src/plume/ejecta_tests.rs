//! Invariants of the ejecta and the wall jet, against independent expectations: closed-form
//! and independently integrated trajectories, mass conservation, the gas's limiting speed, and
//! the observed launch angles and speeds.

use std::f64::consts::PI;

use nalgebra::{Unit, UnitQuaternion, Vector3};

use super::config::{APOLLO_LM_YAML, CHANGE4_YAML, PlumeConfig};
use super::drag::{DragLaw, Sphere, drag_force_n};
use super::ejecta::{GrainState, Tracker, exposed, gas_force_on_grain_n};
use super::gas::{GasField, GasState, UniformGas};
use super::steady::{PlumeInput, plume_of, steady_grid, steady_state};
use super::wall_jet::WallJet;
use crate::dem::Vec3;

fn config(yaml: &str) -> PlumeConfig {
    PlumeConfig::from_yaml(yaml, "test").unwrap()
}

fn input(cfg: &PlumeConfig, altitude_m: f64, tilt_deg: f64) -> PlumeInput {
    PlumeInput {
        altitude_m,
        thrust_n: cfg.hover_thrust_n(),
        attitude: UnitQuaternion::from_axis_angle(
            &Unit::new_normalize(Vector3::x()),
            tilt_deg.to_radians(),
        ),
    }
}

/// A thin, hot, supersonic stream: rarefied and compressible drag (Loth's first branch).
fn stream(speed_mps: f64) -> GasState {
    GasState {
        density_kg_per_m3: 2e-4,
        velocity_m_per_s: Vec3::new(speed_mps, 0.0, 0.0),
        temperature_k: 600.0,
        pressure_pa: 2e-4 * 415.7 * 600.0,
        gamma: 1.25,
        gas_constant_j_per_kg_k: 415.7,
        viscosity_pa_s: 3e-5,
    }
}

fn tracker(gas: &UniformGas, law: DragLaw, gravity_mps2: f64) -> Tracker<'_, UniformGas> {
    Tracker {
        gas,
        law,
        gravity_mps2,
        grain_density_kg_per_m3: 3100.0,
        grain_temperature_k: 300.0,
    }
}

/// Runs the tracker to `t_end` s from rest at the origin.
fn run(t: &Tracker<'_, UniformGas>, d: f64, t_end: f64) -> GrainState {
    let mut s = GrainState {
        position_m: Vec3::zeros(),
        velocity_mps: Vec3::zeros(),
    };
    let mut time = 0.0;
    while time < t_end * (1.0 - 1e-12) {
        let (next, dt) = t.step(d, &s, t_end - time, 0.5, f64::INFINITY).unwrap();
        s = next;
        time += dt;
    }
    s
}

#[test]
fn a_grain_in_a_uniform_stokes_stream_follows_the_closed_form() {
    // Stokes drag: dv/dt = (u - v) / tau + g, tau = rho_p d^2 / (18 mu). From rest:
    // v = w (1 - e^(-t/tau)), x = w (t - tau (1 - e^(-t/tau))), w = u + g tau.
    let gas = UniformGas(stream(800.0));
    let d = 20e-6;
    let tau = 3100.0 * d * d / (18.0 * 3e-5);
    let g = 1.62;
    let t = tracker(&gas, DragLaw::Stokes, g);
    for t_end in [0.1 * tau, tau, 5.0 * tau] {
        let s = run(&t, d, t_end);
        let e = (-t_end / tau).exp();
        let w = Vec3::new(800.0, 0.0, -g * tau);
        let v = w * (1.0 - e);
        let x = w * (t_end - tau * (1.0 - e));
        assert!(
            (s.velocity_mps - v).norm() < 1e-9 * v.norm(),
            "v {:?} against {v:?}",
            s.velocity_mps
        );
        assert!(
            (s.position_m - x).norm() < 1e-9 * x.norm(),
            "x {:?} against {x:?}",
            s.position_m
        );
    }
}

#[test]
fn a_grain_in_a_rarefied_supersonic_stream_follows_an_independent_integration() {
    // Loth's drag varies along the path (Re, M and Kn change as the grain speeds up): the
    // exponential steps against a classical fourth-order Runge-Kutta at a tiny fixed step.
    let state = stream(2500.0);
    let gas = UniformGas(state);
    let g = 1.62;
    for d in [2e-6, 30e-6, 300e-6] {
        let sphere = Sphere {
            diameter_m: d,
            temperature_k: 300.0,
        };
        let m = 3100.0 * PI / 6.0 * d * d * d;
        let accel = |v: Vec3| {
            drag_force_n(DragLaw::Loth2008, &state, &sphere, v).unwrap() / m
                + Vec3::new(0.0, 0.0, -g)
        };
        // The time to reach about half the stream's speed sets the span.
        let f0 = drag_force_n(DragLaw::Loth2008, &state, &sphere, Vec3::zeros()).unwrap();
        let tau = m * 2500.0 / f0.norm();
        let t_end = 2.0 * tau;
        let n = 200_000;
        let h = t_end / n as f64;
        let (mut x, mut v) = (Vec3::zeros(), Vec3::zeros());
        for _ in 0..n {
            let k1v = accel(v);
            let k1x = v;
            let k2v = accel(v + k1v * (h / 2.0));
            let k2x = v + k1v * (h / 2.0);
            let k3v = accel(v + k2v * (h / 2.0));
            let k3x = v + k2v * (h / 2.0);
            let k4v = accel(v + k3v * h);
            let k4x = v + k3v * h;
            v += (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * (h / 6.0);
            x += (k1x + k2x * 2.0 + k3x * 2.0 + k4x) * (h / 6.0);
        }
        let mut t = tracker(&gas, DragLaw::Loth2008, g);
        t.grain_temperature_k = 300.0;
        // A small fraction of the relaxation time per step: the law's variation is resolved.
        let mut s = GrainState {
            position_m: Vec3::zeros(),
            velocity_mps: Vec3::zeros(),
        };
        let mut time = 0.0;
        while time < t_end * (1.0 - 1e-12) {
            let (next, dt) = t.step(d, &s, t_end - time, 0.01, f64::INFINITY).unwrap();
            s = next;
            time += dt;
        }
        let dv = (s.velocity_mps - v).norm() / v.norm();
        let dx = (s.position_m - x).norm() / x.norm();
        assert!(dv < 2e-3 && dx < 2e-3, "d = {d}: dv {dv:e}, dx {dx:e}");
    }
}

#[test]
fn buried_grains_feel_no_gas() {
    let cfg = config(APOLLO_LM_YAML);
    let plume = plume_of(&cfg, &input(&cfg, 5.0, 0.0)).unwrap();
    let jet = WallJet::new(&plume, &steady_grid(&cfg, &plume, 5.0)).unwrap();
    let sphere = Sphere {
        diameter_m: 1e-3,
        temperature_k: 300.0,
    };
    let surface = 0.0;
    let force = |z: f64| {
        gas_force_on_grain_n(
            &jet,
            DragLaw::Loth2008,
            &sphere,
            &Vec3::new(4.0, 0.0, z),
            Vec3::zeros(),
            surface,
        )
        .unwrap()
    };
    // On the surface (centre half a diameter up) and poking out of it: the gas pushes outward.
    assert!(force(0.5e-3).x > 0.0);
    assert!(force(-0.4e-3).x > 0.0);
    assert!(exposed(&Vec3::new(0.0, 0.0, -0.4e-3), 1e-3, 0.0));
    // Its top at or below the surface: nothing.
    assert_eq!(force(-0.5e-3), Vec3::zeros());
    assert_eq!(force(-0.2), Vec3::zeros());
    // A grain under a mound of other grains, though above z = 0, is buried too.
    let under = gas_force_on_grain_n(
        &jet,
        DragLaw::Loth2008,
        &sphere,
        &Vec3::new(4.0, 0.0, 2e-3),
        Vec3::zeros(),
        5e-3,
    )
    .unwrap();
    assert_eq!(under, Vec3::zeros());
}

#[test]
fn the_wall_jet_carries_the_mass_that_fell_inside_it() {
    // The flux through a cylinder about the stagnation point, integrated over the jet's height,
    // against the free plume's flux onto the disc inside it (both integrated here afresh).
    let cfg = config(APOLLO_LM_YAML);
    let h = 5.0;
    let plume = plume_of(&cfg, &input(&cfg, h, 0.0)).unwrap();
    let grid = steady_grid(&cfg, &plume, h);
    let jet = WallJet::new(&plume, &grid).unwrap();
    for r in [0.3 * h, 0.8 * h, 1.5 * h] {
        let top = jet.thickness_m(r, 0.0);
        assert!(top > 0.0);
        let nz = 20_000;
        let through: f64 = (0..nz)
            .map(|k| {
                let z = (k as f64 + 0.5) / nz as f64 * top;
                let g = jet.gas(&Vec3::new(r, 1e-9, z));
                g.density_kg_per_m3 * g.velocity_m_per_s.norm() * top / nz as f64
            })
            .sum::<f64>()
            * 2.0
            * PI
            * r;
        let nr = 4000;
        let fell: f64 = (0..nr)
            .map(|k| {
                let rr = (k as f64 + 0.5) / nr as f64 * r;
                let g = plume.gas(&Vec3::new(rr, 0.0, 0.0));
                -g.density_kg_per_m3 * g.velocity_m_per_s.z * 2.0 * PI * rr * r / nr as f64
            })
            .sum();
        // The mass the jet carries is its density times its speed along the streamlines (the
        // model turns the flow up without speeding it: far out, where the jet lifts off, the
        // radial component is the smaller).
        assert!(
            (through / fell - 1.0).abs() < 0.05,
            "r = {r}: through {through:.4} kg/s, fell {fell:.4} kg/s"
        );
    }
}

#[test]
fn the_parcels_carry_the_eroded_mass_and_none_outruns_the_gas() {
    let cfg = config(APOLLO_LM_YAML);
    for (h, tilt) in [(3.0, 0.0), (10.0, 0.0), (6.0, 12.0)] {
        let s = steady_state(&cfg, &input(&cfg, h, tilt), false).unwrap();
        let e = s.ejecta.as_ref().expect("the plume erodes here");
        assert!(
            (e.mass_rate_kg_per_s / s.erosion_rate_kg_per_s - 1.0).abs() < 1e-9,
            "parcels {} kg/s, erosion {} kg/s",
            e.mass_rate_kg_per_s,
            s.erosion_rate_kg_per_s
        );
        let by_size: f64 = e.by_size.iter().map(|c| c.mass_rate_kg_per_s).sum();
        assert!((by_size / e.mass_rate_kg_per_s - 1.0).abs() < 1e-9);
        assert!(
            e.max_speed_mps > 0.0 && e.max_speed_mps < e.limiting_speed_mps,
            "fastest {} m/s, gas limit {} m/s",
            e.max_speed_mps,
            e.limiting_speed_mps
        );
        assert_eq!(e.truncated_parcels, 0);
        // Finer grains are faster (drag per mass goes as 1/d).
        let speeds: Vec<f64> = e
            .by_size
            .iter()
            .filter_map(|c| c.median_speed_mps)
            .collect();
        assert!(speeds.len() >= 5);
        assert!(speeds.windows(2).all(|w| w[0] > w[1]), "speeds {speeds:?}");
    }
    // Nothing erodes far above the onset: no ejecta.
    let high = steady_state(&cfg, &input(&cfg, 60.0, 0.0), false).unwrap();
    assert!(high.ejecta.is_none() && high.ejecta_angle_median_deg.is_none());
}

#[test]
fn apollo_ejecta_leave_at_the_observed_angles_and_speeds() {
    // Observed: 1-3 degrees above the horizon (Immer et al. 2011), the finest dust at
    // 300-2000 m/s; well above the surface, at 5 nozzle diameters (7.5 m) and more.
    let cfg = config(APOLLO_LM_YAML);
    for h in [7.5, 10.0, 20.0] {
        let s = steady_state(&cfg, &input(&cfg, h, 0.0), false).unwrap();
        let angle = s.ejecta_angle_median_deg.unwrap();
        assert!((1.0..=3.0).contains(&angle), "{h} m: median {angle} deg");
        let e = s.ejecta.as_ref().unwrap();
        for c in e.by_size.iter().filter(|c| c.diameter_um < 10.0) {
            let v = c.median_speed_mps.unwrap();
            assert!(
                (300.0..=2000.0).contains(&v),
                "{h} m, {} um: {v} m/s",
                c.diameter_um
            );
        }
    }
}

#[test]
fn change4_s_launch_angle_rises_as_the_nozzle_nears_the_ground() {
    let cfg = config(CHANGE4_YAML);
    let angle = |h: f64| {
        steady_state(&cfg, &input(&cfg, h, 0.0), false)
            .unwrap()
            .ejecta_angle_median_deg
            .unwrap()
    };
    let (high, low) = (angle(13.0), angle(0.6));
    assert!(low > high, "median {high} deg at 13 m, {low} deg at 0.6 m");
}

#[test]
fn the_ejecta_do_not_depend_on_the_thread_count() {
    let cfg = config(CHANGE4_YAML);
    let at = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| steady_state(&cfg, &input(&cfg, 2.0, 5.0), false).unwrap())
    };
    let (one, two) = (at(1), at(2));
    assert_eq!(one.ejecta, two.ejecta);
    assert!(one.ejecta.is_some());
}
