//! The Rust messages against their `.msg` definitions: each is serialized the way the node
//! sends it (ros2-client's CDR) and decoded by a decoder driven only by the `.msg` text (ours
//! from `msg/msg/`, the standard ones as ROS 2 defines them), then compared field by field by
//! name. A renamed, reordered, retyped, missing or extra field fails.

use std::collections::HashMap;

use lunar_dust::ros::msgs::*;
use ros2_client::dds::rustdds::{CDRSerializerAdapter, no_key::SerializerAdapter};
use serde_json::{Map, Value, json};

/// The standard definitions: the library's (`lunar_dust::ros::definitions`, which the bags
/// carry as schemas), themselves checked against ROS 2 Jazzy's by their type hashes computed by
/// rosbags (`tests/bag.rs`). Ours are read from `msg/msg/` here.
fn standard() -> impl Iterator<Item = &'static (&'static str, &'static str)> {
    lunar_dust::ros::definitions::DEFINITIONS
        .iter()
        .filter(|(n, _)| !n.starts_with("lunar_dust_msgs/"))
}

struct Field {
    ty: String,
    seq: bool,
    name: String,
}

/// Parses `.msg` text: `type name [default]` lines; constants (`type NAME=value`), comments
/// and blank lines skipped. Nested types are resolved against `pkg`.
fn parse(text: &str, pkg: &str) -> Vec<Field> {
    let mut out = Vec::new();
    for line in text.lines() {
        let line = line.split('#').next().unwrap().trim();
        if line.is_empty() {
            continue;
        }
        let mut parts = line.split_whitespace();
        let (ty, name) = (parts.next().unwrap(), parts.next().expect("field name"));
        if name.contains('=')
            || line
                .split_whitespace()
                .nth(1)
                .is_some_and(|_| ty.contains('='))
        {
            continue;
        }
        let (ty, seq) = match ty.strip_suffix("[]") {
            Some(t) => (t, true),
            None => (ty, false),
        };
        let ty = if is_primitive(ty) || ty.contains('/') {
            ty.to_string()
        } else {
            format!("{pkg}/{ty}")
        };
        out.push(Field {
            ty,
            seq,
            name: name.to_string(),
        });
    }
    out
}

fn is_primitive(t: &str) -> bool {
    matches!(
        t,
        "float64" | "float32" | "uint32" | "int32" | "uint8" | "byte" | "bool" | "string"
    )
}

struct Decoder<'a> {
    b: &'a [u8],
    pos: usize,
    defs: &'a HashMap<String, Vec<Field>>,
}

impl Decoder<'_> {
    fn take(&mut self, n: usize) -> &[u8] {
        self.pos = self.pos.div_ceil(n.min(8)) * n.min(8);
        let s = &self.b[self.pos..self.pos + n];
        self.pos += n;
        s
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take(4).try_into().unwrap())
    }
    fn one(&mut self, ty: &str) -> Value {
        match ty {
            "float64" => json!(f64::from_le_bytes(self.take(8).try_into().unwrap())),
            "float32" => json!(f32::from_le_bytes(self.take(4).try_into().unwrap()) as f64),
            "uint32" => json!(self.u32()),
            "int32" => json!(i32::from_le_bytes(self.take(4).try_into().unwrap())),
            "uint8" | "byte" => json!(self.take(1)[0]),
            "bool" => json!(self.take(1)[0] != 0),
            "string" => {
                let n = self.u32() as usize;
                let s = &self.b[self.pos..self.pos + n];
                self.pos += n;
                assert_eq!(s.last(), Some(&0), "string without its NUL");
                json!(std::str::from_utf8(&s[..n - 1]).unwrap())
            }
            nested => {
                let defs = self.defs;
                let fields = defs
                    .get(nested)
                    .unwrap_or_else(|| panic!("no definition of {nested}"));
                let mut m = Map::new();
                for f in fields {
                    let v = if f.seq {
                        let n = self.u32();
                        Value::Array((0..n).map(|_| self.one(&f.ty)).collect())
                    } else {
                        self.one(&f.ty)
                    };
                    m.insert(f.name.clone(), v);
                }
                Value::Object(m)
            }
        }
    }
}

/// The messages of `lunar_dust_msgs`.
const OURS: [&str; 5] = [
    "DustPrediction",
    "HeightHistogram",
    "PredictorStatus",
    "PlumePrediction",
    "CraterPrediction",
];

fn definitions() -> HashMap<String, Vec<Field>> {
    let mut defs = HashMap::new();
    for (name, text) in standard() {
        let pkg = name.split('/').next().unwrap();
        defs.insert(name.to_string(), parse(text, pkg));
    }
    for name in OURS {
        let path = format!("{}/msg/msg/{name}.msg", env!("CARGO_MANIFEST_DIR"));
        let text = std::fs::read_to_string(&path).unwrap();
        defs.insert(
            format!("lunar_dust_msgs/{name}"),
            parse(&text, "lunar_dust_msgs"),
        );
    }
    defs
}

/// Serializes `msg` as the node does, decodes it by the definition of `ty`, compares.
fn round_trip<T: serde::Serialize>(msg: &T, ty: &str) {
    round_trip_in(msg, ty, &definitions());
}

/// [`round_trip`] with the definitions `defs`.
fn round_trip_in<T: serde::Serialize>(msg: &T, ty: &str, defs: &HashMap<String, Vec<Field>>) {
    let bytes = CDRSerializerAdapter::<T>::to_bytes(msg).unwrap();
    let mut d = Decoder {
        b: &bytes,
        pos: 0,
        defs,
    };
    let decoded = d.one(ty);
    assert_eq!(
        d.pos,
        bytes.len(),
        "{ty}: trailing bytes the definition does not account for"
    );
    let rust = serde_json::to_value(msg).unwrap();
    assert_eq!(decoded, rust, "{ty}: the Rust struct and the .msg disagree");
}

fn header() -> Header {
    Header {
        stamp: Time {
            sec: 1_797_000_123,
            nanosec: 456_789,
        },
        frame_id: "surface".into(),
    }
}

#[test]
fn lunar_dust_messages_match_their_msg_files() {
    let hist = |t: f64| HeightHistogram {
        header: header(),
        time_s: t,
        bin_edges_m: vec![0.0, 0.01, 0.02, 0.03],
        counts: vec![40, 7, 1],
    };
    let p = DustPrediction {
        header: header(),
        touchdown_velocity: Vector3 {
            x: 0.25,
            y: -0.5,
            z: -2.0,
        },
        attitude: Quaternion {
            x: 0.1,
            y: 0.2,
            z: 0.3,
            w: 0.927,
        },
        status: DustPrediction::STATUS_OK,
        message: "a note".into(),
        max_height_m: 0.081,
        max_height_time_s: 0.52,
        peak_levitated_count: 1781,
        peak_time_s: 0.164,
        scale_height_m: 0.032,
        time_s: vec![0.002, 0.004, 0.006],
        levitated_count: vec![3, 17, 42],
        max_height_series_m: vec![0.001, 0.004, 0.009],
        mean_vz_mps: vec![0.3, 0.5, 0.45],
        snapshots: vec![hist(0.05), hist(0.164)],
        grains_total: 5177,
        wall_time_s: 0.0004,
        cloud_top_at_peak_m: 0.079,
        cloud_top_series_m: vec![0.002, 0.011, 0.03],
        flight_time_s: 0.87,
        source: DustPrediction::SOURCE_ATLAS,
        max_height_m_stddev: 0.2,
        peak_levitated_count_stddev: 31.5,
        scale_height_m_stddev: 0.004,
        cloud_top_at_peak_m_stddev: 0.009,
    };
    round_trip(&p, "lunar_dust_msgs/DustPrediction");
    round_trip(&hist(0.1), "lunar_dust_msgs/HeightHistogram");
    round_trip(
        &PredictorStatus {
            header: header(),
            status: PredictorStatus::REJECTED_INPUT,
            kind: "stamp_in_future".into(),
            message: "velocity: stamp 1797000153.000 s is 30.000 s in the future".into(),
            touchdown_velocity: Vector3 {
                x: 0.5,
                y: 0.0,
                z: -2.0,
            },
            attitude: Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.1,
                w: 0.995,
            },
        },
        "lunar_dust_msgs/PredictorStatus",
    );
    round_trip(
        &PlumePrediction {
            header: header(),
            state: PlumePrediction::ERODING,
            nozzle_altitude_m: 5.5,
            thrust_n: 2016.0,
            attitude: Quaternion {
                x: 0.01,
                y: 0.0,
                z: 0.0,
                w: 0.99995,
            },
            surface_force_n: 2017.0,
            stagnation_pressure_pa: 310.0,
            peak_shear_stress_pa: 2.5,
            erosion_rate_kg_per_s: 666.6,
            eroded_mass_kg: 1438.0,
            onset_altitude_m: 16.5,
            ejecta_escaped_fraction: 0.3,
            ejecta_angle_median_deg: 2.4,
            ejecta_angle_p90_deg: 9.1,
            ejecta_max_speed_mps: 1050.0,
            diameters_um: vec![1.4, 3.2],
            ejecta_speed_mps: vec![700.0, 570.0],
            ejecta_range_m: vec![30000.0, 11000.0],
            capture_radius_m: 100.0,
            height_band_edges_m: vec![0.0, 0.1, 0.2],
            grains_per_height_band: vec![1e14, 2e13],
        },
        "lunar_dust_msgs/PlumePrediction",
    );
    round_trip(
        &CraterPrediction {
            header: header(),
            touchdown_velocity: Vector3 {
                x: 0.0,
                y: 0.0,
                z: -2.0,
            },
            attitude: Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 1.0,
            },
            source: CraterPrediction::SOURCE_DEM,
            descent_instants: 133,
            cutoff_altitude_m: 0.6,
            start_altitude_m: 8.3,
            contact_time_s: 7.3,
            blown_time_s: 6.6,
            contact_speed_mps: 2.0,
            crater_depth_m: 0.0074,
            crater_centre_depth_m: 0.002,
            crater_radius_m: 0.12,
            crater_depth_m_stddev: f64::NAN,
            crater_radius_m_stddev: f64::NAN,
            crater_reaches_edge: true,
            bed_width_m: 0.3,
            grains_total: 5177,
            grains_handed_off: 619,
            handoff_angle_median_deg: 12.8,
            handoff_speed_median_mps: 0.72,
            time_s: vec![0.0, 0.02],
            nozzle_altitude_m: vec![2.0, 1.96],
            crater_depth_series_m: vec![0.0, 1e-4],
            crater_radius_series_m: vec![0.0, 0.01],
            grains_handed_off_series: vec![0, 3],
            ring_radius_m: vec![0.005, 0.015, 0.025],
            crater_profile_m: vec![0.002, 0.005, 0.0074],
            peak_levitated_count_unblown: 1753,
            max_height_m_unblown: 0.4,
            cloud_top_at_peak_m_unblown: 0.0612,
            wall_time_s: 600.0,
        },
        "lunar_dust_msgs/CraterPrediction",
    );
}

#[test]
fn standard_messages_match_their_ros_definitions() {
    round_trip(
        &TwistStamped {
            header: header(),
            twist: Twist {
                linear: Vector3 {
                    x: 1.0,
                    y: 2.0,
                    z: -3.0,
                },
                angular: Vector3 {
                    x: 0.1,
                    y: 0.2,
                    z: 0.3,
                },
            },
        },
        "geometry_msgs/TwistStamped",
    );
    round_trip(
        &QuaternionStamped {
            header: header(),
            quaternion: Quaternion {
                x: 0.5,
                y: -0.5,
                z: 0.5,
                w: 0.5,
            },
        },
        "geometry_msgs/QuaternionStamped",
    );
    round_trip(
        &Range {
            header: header(),
            radiation_type: 1,
            field_of_view: 0.5,
            min_range: 0.25,
            max_range: 20.0,
            range: 3.5,
            #[cfg(not(feature = "humble"))]
            variance: 0.0625,
        },
        "sensor_msgs/Range",
    );
    round_trip(
        &DiagnosticArray {
            header: header(),
            status: vec![DiagnosticStatus {
                level: DiagnosticStatus::WARN,
                name: "n".into(),
                message: "m".into(),
                hardware_id: "h".into(),
                values: vec![KeyValue {
                    key: "k".into(),
                    value: "v".into(),
                }],
            }],
        },
        "diagnostic_msgs/DiagnosticArray",
    );
    round_trip(
        &TfMessage {
            transforms: vec![TransformStamped {
                header: header(),
                child_frame_id: "surface_touchdown".into(),
                transform: Transform {
                    translation: Vector3 {
                        x: 1.0,
                        y: -2.0,
                        z: 3.0,
                    },
                    rotation: Quaternion {
                        x: 0.5,
                        y: 0.5,
                        z: -0.5,
                        w: 0.5,
                    },
                },
            }],
        },
        "tf2_msgs/TFMessage",
    );
    round_trip(
        &MarkerArray {
            markers: vec![Marker {
                header: header(),
                ns: "dust_snapshot_0".into(),
                id: 7,
                type_: Marker::TEXT_VIEW_FACING,
                action: Marker::ADD,
                pose: Pose {
                    position: Point {
                        x: 0.25,
                        y: 0.5,
                        z: 0.75,
                    },
                    orientation: Quaternion::default(),
                },
                scale: Vector3 {
                    x: 1.0,
                    y: 2.0,
                    z: 0.5,
                },
                color: ColorRgba {
                    r: 0.5,
                    g: 0.25,
                    b: 1.0,
                    a: 0.75,
                },
                lifetime: RosDuration { sec: 1, nanosec: 2 },
                frame_locked: true,
                points: vec![Point {
                    x: 1.0,
                    y: 2.0,
                    z: 3.0,
                }],
                colors: vec![ColorRgba::default()],
                texture_resource: "t".into(),
                texture: CompressedImage {
                    header: header(),
                    format: "png".into(),
                    data: vec![1, 2, 3],
                },
                uv_coordinates: vec![UvCoordinate { u: 0.5, v: 0.25 }],
                text: "t = 50 ms".into(),
                mesh_resource: "m".into(),
                mesh_file: MeshFile {
                    filename: "f.stl".into(),
                    data: vec![9],
                },
                mesh_use_embedded_materials: true,
            }],
        },
        "visualization_msgs/MarkerArray",
    );
}

/// The parser itself: a field added to a `.msg` would be seen.
#[test]
fn the_msg_parser_sees_every_field_and_skips_constants() {
    let f = parse(
        "uint8 A=1\nstd_msgs/Header header # c\n\nfloat64[] xs\nHeightHistogram h\n",
        "p",
    );
    let names: Vec<_> = f
        .iter()
        .map(|f| (f.ty.as_str(), f.seq, f.name.as_str()))
        .collect();
    assert_eq!(
        names,
        vec![
            ("std_msgs/Header", false, "header"),
            ("float64", true, "xs"),
            ("p/HeightHistogram", false, "h")
        ]
    );
}

/// The fields (type and name, in order) of each of our messages as the written contract
/// (`msg/README.md`) gives them.
fn contract() -> HashMap<String, Vec<(String, String)>> {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/msg/README.md")).unwrap();
    let mut out = HashMap::new();
    let mut current: Option<(String, Vec<(String, String)>)> = None;
    for line in text.lines() {
        if let Some(name) = line.strip_prefix("```msg ") {
            current = Some((name.trim().to_string(), Vec::new()));
        } else if line.starts_with("```") {
            if let Some((n, f)) = current.take() {
                out.insert(n, f);
            }
        } else if let Some((_, f)) = current.as_mut() {
            let mut w = line.split_whitespace();
            if let (Some(ty), Some(name)) = (w.next(), w.next()) {
                f.push((ty.to_string(), name.to_string()));
            }
        }
    }
    out
}

#[test]
fn the_msg_files_are_the_written_contract() {
    let contract = contract();
    for name in OURS {
        let want = contract
            .get(name)
            .unwrap_or_else(|| panic!("msg/README.md has no contract for {name}"));
        let text =
            std::fs::read_to_string(format!("{}/msg/msg/{name}.msg", env!("CARGO_MANIFEST_DIR")))
                .unwrap();
        let got: Vec<(String, String)> = text
            .lines()
            .map(|l| l.split('#').next().unwrap().trim())
            .filter(|l| !l.is_empty())
            .map(|l| {
                let mut w = l.split_whitespace();
                (w.next().unwrap().to_string(), w.next().unwrap().to_string())
            })
            .collect();
        assert_eq!(
            &got, want,
            "msg/msg/{name}.msg differs from the contract in msg/README.md"
        );
    }
}

/// The sections of an interface file (`---` between them), each parsed.
fn sections(path: &str) -> Vec<Vec<Field>> {
    let text =
        std::fs::read_to_string(format!("{}/msg/{path}", env!("CARGO_MANIFEST_DIR"))).unwrap();
    text.split("\n---\n")
        .map(|s| parse(s, "lunar_dust_msgs"))
        .collect()
}

/// Round-trips `msg` through the fields `fields` (registered as `ty`).
fn round_trip_as<T: serde::Serialize>(msg: &T, ty: &str, fields: Vec<Field>) {
    let mut defs = definitions();
    defs.insert(ty.to_string(), fields);
    round_trip_in(msg, ty, &defs);
}

/// The service and the action as `msg/srv/Predict.srv` and `msg/action/PredictTouchdown.action`
/// define them: the node's request, response and feedback structs serialize as those files
/// say, and the action's goal and result are the service's request and response.
#[test]
fn the_service_and_action_files_are_what_the_node_speaks() {
    let srv = sections("srv/Predict.srv");
    let action = sections("action/PredictTouchdown.action");
    assert_eq!((srv.len(), action.len()), (2, 3));
    let names = |f: &[Field]| {
        f.iter()
            .map(|f| (f.ty.clone(), f.name.clone(), f.seq))
            .collect::<Vec<_>>()
    };
    assert_eq!(names(&action[0]), names(&srv[0]), "goal = request");
    assert_eq!(names(&action[1]), names(&srv[1]), "result = response");
    let request = PredictRequest {
        touchdown_velocity: Vector3 {
            x: 0.1,
            y: -0.2,
            z: -1.9,
        },
        attitude: Quaternion {
            x: 0.0,
            y: 0.1,
            z: 0.0,
            w: 0.995,
        },
        use_dem: true,
    };
    let mut srv = srv.into_iter();
    round_trip_as(
        &request,
        "lunar_dust_msgs/Predict_Request",
        srv.next().unwrap(),
    );
    let response = PredictResponse {
        accepted: true,
        message: "refined".into(),
        prediction: DustPrediction {
            header: header(),
            max_height_m: 0.3,
            ..DustPrediction::default()
        },
    };
    round_trip_as(
        &response,
        "lunar_dust_msgs/Predict_Response",
        srv.next().unwrap(),
    );
    let feedback = PredictTouchdownFeedback {
        simulated_time_s: 0.25,
        horizon_s: 1.5,
        levitated_count: 120,
        peak_levitated_count: 300,
        wall_time_s: 42.0,
    };
    round_trip_as(
        &feedback,
        "lunar_dust_msgs/PredictTouchdown_Feedback",
        action.into_iter().nth(2).unwrap(),
    );
}
