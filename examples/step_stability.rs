//! Experiment behind the time-step docs (src/dem/timestep.rs): at which step does a dense bed
//! of clumps stop settling? Usage: `cargo run --release --example step_stability -- BETA_S FRAC...`
//! where each FRAC is a step in units of sqrt(m_min/kn).
use lunar_dust::dem::shape::ShapeLibrary;
use lunar_dust::dem::*;
use lunar_dust::scenario::packing::*;

fn build(dt: f64, kn: f64, beta_s: f64) -> World {
    let mut w = World::new(WorldParams {
        time_step: TimeStep::Fixed(dt),
        ..WorldParams::default()
    })
    .unwrap();
    let mat = w
        .add_material(Material {
            name: "dust".into(),
            density_kg_per_m3: 2770.0,
            normal_stiffness_n_per_m: kn,
            tangential_stiffness_n_per_m: kn,
            friction_coefficient: 0.3,
            normal_damping_ratio: 0.7,
            tangential_damping_ratio: beta_s,
            rolling_friction_coefficient: 0.0,
            rolling_damping_ratio: 0.0,
        })
        .unwrap();
    for wall in Wall::container(Vec3::zeros(), Vec3::new(0.02, 0.02, 1.0), true, mat) {
        w.add_wall(wall).unwrap();
    }
    let lib = ShapeLibrary::paper();
    let shapes: Vec<_> = lib.shapes.iter().map(|t| t.unit_shape().unwrap()).collect();
    let pl = place(&PackingSpec {
        shapes: &shapes,
        r1_range_m: (0.8e-3, 1.2e-3),
        count: 800,
        lo_m: Vec3::zeros(),
        hi_m: Vec3::new(0.02, 0.02, 0.0),
        gap_fraction: 0.02,
        seed: 1,
    })
    .unwrap();
    add_to_world(&mut w, &shapes, &pl, mat).unwrap();
    w.sort_bodies_spatially();
    w
}

fn main() {
    let kn = 1e3;
    let beta_s: f64 = std::env::args()
        .nth(1)
        .map(|s| s.parse().unwrap())
        .unwrap_or(0.7);
    let probe = build(1e-9, kn, beta_s);
    let est = probe.estimate_time_step();
    let m_min = probe
        .bodies()
        .mass
        .iter()
        .cloned()
        .fold(f64::INFINITY, f64::min);
    let t0 = (m_min / kn).sqrt();
    println!(
        "t0 = {t0:.3e}; bound {:.3} t0 ({}), critical {:.3} t0 ({}), default {:.3} t0",
        est.stable_bound_s / t0,
        est.bound_mode,
        est.critical_s / t0,
        est.critical_mode,
        est.default_s / t0
    );
    let fracs: Vec<f64> = std::env::args()
        .skip(2)
        .map(|s| s.parse().unwrap())
        .collect();
    for frac in fracs {
        let mut w = build(frac * t0, kn, beta_s);
        let t_end = 1.0;
        let steps = (t_end / (frac * t0)) as u64;
        let pe0 = w.potential_energy();
        let mut line = format!("dt = {frac:.3} t0:");
        let mut ok = true;
        for k in 1..=10 {
            if let Err(e) = w.run(steps / 10) {
                line += &format!(" ERR {e}");
                ok = false;
                break;
            }
            let (t, r) = w.kinetic_energy();
            let released = pe0 - w.potential_energy();
            line += &format!(" {:.1e}", (t + r) / released.max(1e-30));
            if k == 10 {
                line += &format!(" | rot/trans {:.2}", r / t.max(1e-300));
            }
        }
        let _ = ok;
        println!("{line}");
    }
}
