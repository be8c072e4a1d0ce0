//! The plume on the DEM bed: the threshold at which the gas moves one exposed grain against
//! its closed forms, the engine-off run against today's touchdown to the bit, the grains'
//! bookkeeping, and the crater's trends with cut-off altitude and thrust.

mod common;

use lunar_dust::config::LandingConfig;
use lunar_dust::dem::{BodyInit, Motion, ScaledClump, Vec3, Wall, World, WorldParams};
use lunar_dust::plume::config::{CHANGE4_YAML, PlumeConfig};
use lunar_dust::plume::descent::{ConstantSpeedDescent, DescentSample};
use lunar_dust::plume::drag::{DragLaw, Sphere, drag_force_n};
use lunar_dust::plume::gas::{GasState, UniformGas};
use lunar_dust::predict::blown::{blow_bed, predict_blown};
use lunar_dust::predict::{Overrides, Predictor};
use lunar_dust::scenario::plume_bed::{
    BedFrame, GasOnBed, SurfaceMap, apply_load, volume_diameter_m,
};

const G: f64 = 1.62;

/// A uniform stream along +x of the exhaust's gas at `speed_mps`.
fn stream(speed_mps: f64) -> UniformGas {
    UniformGas(GasState {
        density_kg_per_m3: 1e-3,
        velocity_m_per_s: Vec3::new(speed_mps, 0.0, 0.0),
        temperature_k: 300.0,
        pressure_pa: 1e-3 * 400.0 * 300.0,
        gamma: 1.2,
        gas_constant_j_per_kg_k: 400.0,
        viscosity_pa_s: 1.5e-5,
    })
}

/// The stream speed at which the drag on a sphere of `d_m` at rest is `force_n`, by bisection.
fn speed_for_force(d_m: f64, force_n: f64) -> f64 {
    let sphere = Sphere {
        diameter_m: d_m,
        temperature_k: 300.0,
    };
    let f = |u: f64| {
        drag_force_n(DragLaw::Loth2008, &stream(u).0, &sphere, Vec3::zeros())
            .unwrap()
            .norm()
    };
    let (mut lo, mut hi) = (0.0, 1.0);
    while f(hi) < force_n {
        hi *= 2.0;
    }
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if f(mid) < force_n { lo = mid } else { hi = mid }
    }
    0.5 * (lo + hi)
}

/// Runs `world` for `time_s` under the stream's load on its free bodies (updated every
/// millisecond, as the bed's coupling does), returning how far body 0 moved.
fn run_in_stream(world: &mut World, speed_mps: f64, layer_m: f64, time_s: f64) -> f64 {
    let gas = stream(speed_mps);
    let load = GasOnBed {
        field: &gas,
        pressure: None,
        frame: BedFrame::new(1.0, 0.0, 0.0, 1.0),
        layer_m,
        grain_density_kg_per_m3: common::RHO,
        grain_temperature_k: 300.0,
    };
    let grain = world.bodies().id[0];
    let start = world.position(grain);
    let retired = vec![false; world.body_count()];
    let per = (1e-3 / world.dt_s()).round() as u64;
    let mut t = 0.0;
    while t < time_s {
        let map = SurfaceMap::of(world, 1.0, layer_m, |_| true);
        apply_load(world, Some(&load), &map, &retired, 0.0, G).unwrap();
        world.run(per).unwrap();
        t += per as f64 * world.dt_s();
    }
    (world.position(grain) - start).norm()
}

fn world() -> World {
    World::new(WorldParams {
        gravity_mps2: Vec3::new(0.0, 0.0, -G),
        ..WorldParams::default()
    })
    .unwrap()
}

/// A sphere resting in the pocket of four fixed spheres (a square, half-side `s`) pivots out
/// over the downstream pair when the drag exceeds `W tan(phi)`, `phi` the angle from the
/// vertical of the line from the grain's centre to that pair's axis; below it, it stays.
#[test]
fn a_grain_in_a_pocket_pivots_out_at_w_tan_phi() {
    let r: f64 = 0.005;
    let s = 0.8 * r;
    let build = || {
        let mut w = world();
        let m = w.add_material(common::material(0.7, 0.7, 0.3)).unwrap();
        let zc = (4.0 * r * r - 2.0 * s * s).sqrt();
        let c = Vec3::new(0.5, 0.5, r);
        w.add_sphere(r, m, BodyInit::at(c + Vec3::new(0.0, 0.0, zc + 1e-6)))
            .unwrap();
        for (dx, dy) in [(-s, -s), (s, -s), (-s, s), (s, s)] {
            let mut init = BodyInit::at(c + Vec3::new(dx, dy, 0.0));
            init.motion = Motion::Prescribed;
            w.add_sphere(r, m, init).unwrap();
        }
        w.prepare().unwrap();
        // Settle under gravity.
        w.run((0.05 / w.dt_s()) as u64).unwrap();
        w
    };
    let w = build();
    let grain = w.bodies().id[0];
    let h = w.position(grain).z - r;
    let tan_phi = s / h;
    let weight = w.mass(grain) * G;
    let d = volume_diameter_m(w.mass(grain), common::RHO);
    assert!(
        (d - 2.0 * r).abs() < 1e-12,
        "the grain's volume diameter {d}"
    );
    let threshold = weight * tan_phi;
    for (fraction, moves) in [(0.9, false), (1.1, true)] {
        let mut w = build();
        let u = speed_for_force(2.0 * r, fraction * threshold);
        let moved = run_in_stream(&mut w, u, 2.0 * r, 0.3);
        if moves {
            assert!(
                moved > r,
                "at {fraction} W tan(phi) the grain moved only {moved:.2e} m"
            );
        } else {
            assert!(
                moved < 1e-3 * r,
                "at {fraction} W tan(phi) the grain moved {moved:.2e} m"
            );
        }
    }
}

/// A flat grain of three touching spheres on a plane slides when the drag exceeds Coulomb's
/// `mu W` (it would tip only past 0.58 W), and the slide then accelerates at
/// `(F - mu W) / m`; below `mu W` it stays put.
#[test]
fn a_flat_grain_slides_at_mu_w_and_accelerates_as_coulomb_says() {
    let r = 0.005;
    let mu = 0.3;
    let build = || {
        let mut w = world();
        let m = w.add_material(common::material(0.7, 0.7, 0.3)).unwrap();
        w.add_wall(Wall::plane("floor", Vec3::zeros(), Vec3::z(), m))
            .unwrap();
        // An edge across the stream, at the front.
        let spheres = [
            (Vec3::new(0.0, -r, 0.0), r),
            (Vec3::new(0.0, r, 0.0), r),
            (Vec3::new(-3f64.sqrt() * r, 0.0, 0.0), r),
        ];
        let (clump, com) = ScaledClump::from_spheres(&spheres, common::RHO);
        let at = Vec3::new(0.5, 0.5, r + 1e-7) + com;
        w.add_body(&clump, m, BodyInit::at(at)).unwrap();
        w.prepare().unwrap();
        w.run((0.05 / w.dt_s()) as u64).unwrap();
        w
    };
    let w = build();
    let grain = w.bodies().id[0];
    let mass = w.mass(grain);
    let weight = mass * G;
    let d = volume_diameter_m(mass, common::RHO);
    // Below: stays (the tangential spring's creep only, nanometres).
    let mut w0 = build();
    let u = speed_for_force(d, 0.9 * mu * weight);
    let moved = run_in_stream(&mut w0, u, 4.0 * r, 0.3);
    assert!(
        moved < 1e-3 * r,
        "at 0.9 mu W the grain moved {moved:.2e} m"
    );
    // Above: slides, at the Coulomb acceleration (drag nearly constant at this slip).
    let mut w1 = build();
    let f = 1.5 * mu * weight;
    let u = speed_for_force(d, f);
    let t = 0.3;
    let moved = run_in_stream(&mut w1, u, 4.0 * r, t);
    let expected = 0.5 * (f - mu * weight) / mass * t * t;
    assert!(
        (moved - expected).abs() < 0.1 * expected,
        "slid {moved:.4e} m in {t} s, Coulomb gives {expected:.4e} m"
    );
}

fn small_bed() -> Predictor {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/small_bed.yaml");
    Predictor::new(
        LandingConfig::load(std::path::Path::new(path)).unwrap(),
        &mut |_| {},
    )
    .unwrap()
}

fn change4() -> PlumeConfig {
    PlumeConfig::from_yaml(CHANGE4_YAML, "change4").unwrap()
}

/// A constant-speed descent of Chang'e-4 at `thrust_factor` times its hover thrust, from
/// 2.5 m to `cutoff_m`.
fn descent(cfg: &PlumeConfig, cutoff_m: f64, thrust_factor: f64) -> Vec<DescentSample> {
    ConstantSpeedDescent {
        start_altitude_m: 2.5,
        cutoff_altitude_m: cutoff_m,
        speed_mps: 1.9,
        thrust_n: thrust_factor * cfg.hover_thrust_n(),
        step_s: 0.05,
    }
    .samples()
    .unwrap()
}

/// With the engine off all the way down, the blown-bed run's touchdown is today's landing
/// prediction to the bit (the bed stepped through the descent, handed over by checkpoint at
/// the settled bed's clock), and so is its un-blown touchdown.
#[test]
fn with_the_engine_off_the_touchdown_is_the_landing_prediction_to_the_bit() {
    let predictor = small_bed();
    let mut cfg = change4();
    cfg.bed.start_altitude_m = Some(1.5);
    let samples: Vec<DescentSample> = descent(&cfg, 0.6, 1.0)
        .into_iter()
        .map(|s| DescentSample { thrust_n: 0.0, ..s })
        .collect();
    let b = predict_blown(&predictor, &cfg, &samples, &mut |_| {}).unwrap();
    assert!(
        b.blown_time_s > 0.4,
        "the bed was stepped {} s",
        b.blown_time_s
    );
    assert_eq!(b.grains_handed_off, 0);
    let today = predictor
        .predict(&b.touchdown_input, &Overrides::default(), &mut |_| {})
        .unwrap();
    let strip = |p: &lunar_dust::predict::Prediction| {
        let mut v = serde_json::to_value(p).unwrap();
        let m = v.as_object_mut().unwrap();
        m.remove("wall_time_s");
        m.remove("phases");
        v
    };
    assert_eq!(strip(&b.touchdown), strip(&today));
    assert_eq!(strip(&b.touchdown_unblown), strip(&today));
    assert!(today.peak_levitated_count > 0);
}

/// Every grain of the bed is, at every sample, either in the DEM's domain (counted from its
/// position) or among those handed to the tracers; with a low ceiling some are handed off.
#[test]
fn grains_in_the_bed_plus_handed_off_are_the_bed_s_grains_at_every_sample() {
    let predictor = small_bed();
    let mut cfg = change4();
    cfg.bed.start_altitude_m = Some(1.2);
    cfg.bed.ceiling_m = Some(0.01);
    let samples = descent(&cfg, 0.6, 1.5);
    let b = run_blow(&predictor, &cfg, &samples);
    assert!(b.samples.len() > 10);
    for s in &b.samples {
        assert_eq!(
            s.grains_in_bed + s.grains_handed_off,
            b.grains,
            "at {} s: {} in the bed, {} handed off",
            s.time_s,
            s.grains_in_bed,
            s.grains_handed_off
        );
    }
    assert!(
        !b.handoffs.is_empty(),
        "no grain left the domain under the ceiling"
    );
    for h in &b.handoffs {
        assert!(h.flight.range_m.is_finite() && h.diameter_m > 0.0);
    }
}

fn run_blow(
    predictor: &Predictor,
    cfg: &PlumeConfig,
    samples: &[DescentSample],
) -> lunar_dust::scenario::plume_bed::Blowing {
    let mut world = predictor.bed_world(&Overrides::default()).unwrap();
    blow_bed(predictor, &mut world, cfg, samples, &mut |_, _, _| {}).unwrap()
}

/// The crater under the nozzle deepens as the engine is cut lower and as the thrust rises.
#[test]
fn the_crater_deepens_with_a_lower_cut_off_and_a_higher_thrust() {
    let predictor = small_bed();
    let mut cfg = change4();
    cfg.bed.start_altitude_m = Some(1.6);
    let depth = |cutoff: f64, thrust: f64| {
        let b = run_blow(&predictor, &cfg, &descent(&cfg, cutoff, thrust));
        (b.crater.depth_m, b.crater.radius_m)
    };
    let high = depth(1.2, 1.5);
    let low = depth(0.6, 1.5);
    let weak = depth(0.6, 1.0);
    assert!(
        low.0 > high.0,
        "cut at 0.6 m: {:.4} m deep; at 1.2 m: {:.4} m",
        low.0,
        high.0
    );
    assert!(
        low.0 > weak.0,
        "1.5 x hover: {:.4} m deep; 1.0 x: {:.4} m",
        low.0,
        weak.0
    );
    eprintln!(
        "crater (depth, radius), m: cut at 1.2 m {high:?}, at 0.6 m {low:?}, hover thrust {weak:?}"
    );
}
