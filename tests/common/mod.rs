//! Helpers shared by the integration tests.
#![allow(dead_code)]

use lunar_dust::config::Touchdown;
use lunar_dust::dem::{Material, NormalDashpot, TimeStep, Vec3, World, WorldParams};

/// The identity attitude `[w, x, y, z]`: the disc horizontal.
pub const LEVEL: [f64; 4] = [1.0, 0.0, 0.0, 0.0];

/// The paper's base touchdown: 2 m/s straight down, the disc level.
pub fn vertical_2mps() -> Touchdown {
    Touchdown {
        velocity_mps: Vec3::new(0.0, 0.0, -2.0),
        attitude_wxyz: LEVEL,
    }
}

/// The paper's dust (2770 kg/m³, kn = ks = 1e5 N/m, μ = 0.3, βn = βs = 0.7).
pub fn dust() -> Material {
    Material::default()
}

/// Sphere radius of the two-body tests, m.
pub const R: f64 = 1e-3;
/// Density, kg/m³.
pub const RHO: f64 = 2770.0;
/// Stiffness, N/m.
pub const KN: f64 = 1e5;

/// Mass of one test sphere, kg.
pub fn sphere_mass() -> f64 {
    RHO * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3)
}

/// A material with the given damping ratios and friction.
pub fn material(beta_n: f64, beta_s: f64, mu: f64) -> Material {
    Material {
        name: "test".into(),
        density_kg_per_m3: RHO,
        normal_stiffness_n_per_m: KN,
        tangential_stiffness_n_per_m: KN,
        friction_coefficient: mu,
        normal_damping_ratio: beta_n,
        tangential_damping_ratio: beta_s,
        rolling_friction_coefficient: 0.0,
        rolling_damping_ratio: 0.0,
    }
}

/// A world with a fixed step `dt_over_t0 · sqrt(m/kn)` (m: one test sphere).
pub fn world(dt_over_t0: f64, gravity: Vec3, law: NormalDashpot) -> World {
    let t0 = (sphere_mass() / KN).sqrt();
    World::new(WorldParams {
        gravity_mps2: gravity,
        time_step: TimeStep::Fixed(dt_over_t0 * t0),
        normal_dashpot: law,
        ..WorldParams::default()
    })
    .unwrap()
}

/// The settling box of the engine tests: `count` clumps of the paper's four shapes (equal
/// proportions, R1 0.8–1.2 mm, density 2770 kg/m³) in a 24 mm × 24 mm open box under lunar
/// gravity, βn = βs = 0.7, μ = 0.3, at the default step. The contact stiffness is 1e3 N/m
/// rather than the landing's 1e5 N/m so that the run fits in CI: the grains stay rigid (the
/// static overlap under the whole column's weight is below 0.1 % of a radius), and the step,
/// set from sqrt(m/k), is ten times longer.
pub fn settling_box(count: usize) -> World {
    use lunar_dust::dem::Wall;
    use lunar_dust::dem::shape::ShapeLibrary;
    use lunar_dust::scenario::packing::{PackingSpec, add_to_world, place};
    let mut w = World::new(WorldParams::default()).unwrap();
    let mat = w
        .add_material(Material {
            normal_stiffness_n_per_m: 1e3,
            tangential_stiffness_n_per_m: 1e3,
            ..dust()
        })
        .unwrap();
    for wall in Wall::container(Vec3::zeros(), Vec3::new(BOX, BOX, 1.0), true, mat) {
        w.add_wall(wall).unwrap();
    }
    let lib = ShapeLibrary::paper();
    let shapes: Vec<_> = lib.shapes.iter().map(|t| t.unit_shape().unwrap()).collect();
    let placements = place(&PackingSpec {
        shapes: &shapes,
        r1_range_m: (0.8e-3, 1.2e-3),
        count,
        lo_m: Vec3::zeros(),
        hi_m: Vec3::new(BOX, BOX, 0.0),
        gap_fraction: 0.02,
        seed: 11,
    })
    .unwrap();
    add_to_world(&mut w, &shapes, &placements, mat).unwrap();
    w.sort_bodies_spatially();
    w.prepare().unwrap();
    w
}

/// Side of the settling box, m.
pub const BOX: f64 = 0.024;

/// Copies the bag `src` to `dst` with the thrust (`/lander/thrust`'s `force.z`) of its `k`-th
/// thrust message (1-based) replaced by `fz`, for each `(k, fz)` of `bad`.
pub fn with_bad_thrusts(src: &std::path::Path, dst: &std::path::Path, bad: &[(usize, f64)]) {
    use lunar_dust::bag::{cdr, read::Bag, write::BagWriter, write::OfferedQos};
    use lunar_dust::ros::msgs::WrenchStamped;
    let src = Bag::open(src).unwrap();
    let mut w = BagWriter::create(dst).unwrap();
    let ids: Vec<_> = src
        .topics
        .iter()
        .map(|t| {
            w.add_topic_with_schema(&t.name, &t.ty, &t.schema_text, OfferedQos::DEFAULT, None)
                .unwrap()
        })
        .collect();
    let (thrust, _) = src.topic("/lander/thrust").unwrap();
    let mut n = 0;
    for m in &src.messages {
        let mut data = m.data.clone();
        if m.topic == thrust {
            n += 1;
            if let Some((_, fz)) = bad.iter().find(|(k, _)| *k == n) {
                let mut f: WrenchStamped = cdr::decode(&m.data).unwrap();
                f.wrench.force.z = *fz;
                data = cdr::encode(&f).unwrap();
            }
        }
        w.write(ids[m.topic], m.log_time_ns, m.publish_time_ns, &data)
            .unwrap();
    }
    w.finish().unwrap();
}

/// What the library predicts for the blown-bed job the crater message `crater` (as JSON, the
/// node's or the replay's) names, under the node configuration `node_config`: the bed blown by
/// the first `descent_instants` thrust instants of `bag` (read by `bag::thrust`, independently
/// of the node's plume path), then the touchdown of the message's velocity and attitude.
/// Returns the crater message and the touchdown's prediction, as JSON.
#[cfg(feature = "bag")]
pub fn library_crater(
    bag: &std::path::Path,
    node_config: &std::path::Path,
    crater: &serde_json::Value,
) -> (serde_json::Value, serde_json::Value) {
    use lunar_dust::bag::thrust::{ThrustTopics, descent_samples};
    use lunar_dust::ros::blown::DemJob;
    use lunar_dust::ros::input::Candidate;
    use lunar_dust::ros::msgs::{Quaternion, Time, Vector3};
    let node = lunar_dust::ros::config::NodeConfig::load(node_config).unwrap();
    let (track, _) = lunar_dust::ros::plume::load_plume_path(&node)
        .unwrap()
        .expect("a plume path");
    let landing = lunar_dust::config::LandingConfig::load(&node.predictor_config).unwrap();
    let predictor = lunar_dust::predict::Predictor::new(landing, &mut |_| {}).unwrap();
    let read = lunar_dust::bag::read::Bag::open(bag).unwrap();
    let all = descent_samples(&read, track.config(), &ThrustTopics::default()).unwrap();
    let n = crater["descent_instants"].as_u64().unwrap() as usize;
    assert!(n >= 1 && n <= all.len(), "{n} of {} instants", all.len());
    let mut samples = all[..n].to_vec();
    samples[n - 1].duration_s = 0.0;
    let f = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap();
    let (v, q) = (&crater["touchdown_velocity"], &crater["attitude"]);
    let velocity = Vector3 {
        x: f(v, "x"),
        y: f(v, "y"),
        z: f(v, "z"),
    };
    let attitude = Quaternion {
        x: f(q, "x"),
        y: f(q, "y"),
        z: f(q, "z"),
        w: f(q, "w"),
    };
    let stamp = &crater["header"]["stamp"];
    let candidate = Candidate {
        touchdown: Touchdown {
            velocity_mps: Vec3::new(velocity.x, velocity.y, velocity.z),
            attitude_wxyz: [attitude.w, attitude.x, attitude.y, attitude.z],
        },
        stamp: Time {
            sec: stamp["sec"].as_i64().unwrap() as i32,
            nanosec: stamp["nanosec"].as_u64().unwrap() as u32,
        },
        velocity,
        attitude,
    };
    let answer = DemJob::new(candidate, "", Some(samples))
        .run(
            &predictor,
            Some(track.config()),
            &node.frame_id,
            &mut |_| {},
        )
        .unwrap();
    (
        serde_json::to_value(answer.crater.expect("a crater")).unwrap(),
        serde_json::json!({
            "max_height_m": answer.prediction.max_height_m,
            "peak_levitated_count": answer.prediction.peak_levitated_count,
            "cloud_top_at_peak_m": answer.prediction.cloud_top_at_peak_m,
        }),
    )
}

/// `a` and `b` equal field for field, but for the keys `skip`; NaN is `null` on one side
/// (the peer's JSON) and `"NaN"` on the other (the bag reader's). The first difference found.
pub fn first_difference(
    a: &serde_json::Value,
    b: &serde_json::Value,
    path: &str,
    skip: &[&str],
) -> Option<String> {
    use serde_json::Value as J;
    let nan = |v: &J| v.is_null() || v.as_str() == Some("NaN");
    match (a, b) {
        (J::Object(x), J::Object(y)) => {
            for (k, v) in x {
                if skip.contains(&k.as_str()) {
                    continue;
                }
                let w = y.get(k).unwrap_or(&J::Null);
                if let Some(d) = first_difference(v, w, &format!("{path}.{k}"), skip) {
                    return Some(d);
                }
            }
            None
        }
        (J::Array(x), J::Array(y)) => {
            if x.len() != y.len() {
                return Some(format!("{path}: {} against {} items", x.len(), y.len()));
            }
            x.iter()
                .zip(y)
                .enumerate()
                .find_map(|(i, (v, w))| first_difference(v, w, &format!("{path}[{i}]"), skip))
        }
        _ if nan(a) && nan(b) => None,
        (J::Number(x), J::Number(y)) if x.as_f64() == y.as_f64() => None,
        _ if a == b => None,
        _ => Some(format!("{path}: {a} against {b}")),
    }
}

/// Every body's state as bits.
pub fn snapshot(w: &World) -> Vec<u64> {
    let b = w.bodies();
    let mut out = Vec::new();
    for i in 0..w.body_count() {
        for v in [b.com[i], b.vel[i], b.ang_mom[i]] {
            out.extend(v.iter().map(|c| c.to_bits()));
        }
        out.extend(b.orient[i].coords.iter().map(|c| c.to_bits()));
    }
    out
}
