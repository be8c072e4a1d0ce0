//! The `.msg` definitions of every message the node reads or writes: the texts ROS 2 (Jazzy)
//! ships for the standard types, and `msg/msg/*.msg` for ours. They give a bag's schemas
//! (rosbag2's `ros2msg` format: the type's text, then each nested type after a line of 80 `=`
//! and `MSG: pkg/Name`) and let a reader check that a recorded topic has the type it expects.

/// `sensor_msgs/msg/Range`: Jazzy appended `variance`.
#[cfg(not(feature = "humble"))]
const RANGE_MSG: &str = "uint8 ULTRASOUND=0\nuint8 INFRARED=1\nstd_msgs/Header header\nuint8 radiation_type\nfloat32 field_of_view\nfloat32 min_range\nfloat32 max_range\nfloat32 range\nfloat32 variance\n";
#[cfg(feature = "humble")]
const RANGE_MSG: &str = "uint8 ULTRASOUND=0\nuint8 INFRARED=1\nstd_msgs/Header header\nuint8 radiation_type\nfloat32 field_of_view\nfloat32 min_range\nfloat32 max_range\nfloat32 range\n";

/// `visualization_msgs/msg/Marker` as Humble and Jazzy define it (textures, embedded meshes).
const MARKER_MSG: &str = "int32 ARROW=0\nint32 CUBE=1\nint32 SPHERE=2\nint32 CYLINDER=3\nint32 LINE_STRIP=4\nint32 LINE_LIST=5\nint32 CUBE_LIST=6\nint32 SPHERE_LIST=7\nint32 POINTS=8\nint32 TEXT_VIEW_FACING=9\nint32 MESH_RESOURCE=10\nint32 TRIANGLE_LIST=11\nint32 ARROW_STRIP=12\nint32 ADD=0\nint32 MODIFY=0\nint32 DELETE=2\nint32 DELETEALL=3\nstd_msgs/Header header\nstring ns\nint32 id\nint32 type\nint32 action\ngeometry_msgs/Pose pose\ngeometry_msgs/Vector3 scale\nstd_msgs/ColorRGBA color\nbuiltin_interfaces/Duration lifetime\nbool frame_locked\ngeometry_msgs/Point[] points\nstd_msgs/ColorRGBA[] colors\nstring texture_resource\nsensor_msgs/CompressedImage texture\nUVCoordinate[] uv_coordinates\nstring text\nstring mesh_resource\nMeshFile mesh_file\nbool mesh_use_embedded_materials\n";

/// `(pkg/Name, .msg text)` for every type used, nested ones included.
pub const DEFINITIONS: &[(&str, &str)] = &[
    ("builtin_interfaces/Time", "int32 sec\nuint32 nanosec\n"),
    (
        "std_msgs/Header",
        "builtin_interfaces/Time stamp\nstring frame_id\n",
    ),
    ("geometry_msgs/Vector3", "float64 x\nfloat64 y\nfloat64 z\n"),
    (
        "geometry_msgs/Quaternion",
        "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
    ),
    ("geometry_msgs/Twist", "Vector3 linear\nVector3 angular\n"),
    (
        "geometry_msgs/TwistStamped",
        "std_msgs/Header header\nTwist twist\n",
    ),
    (
        "geometry_msgs/QuaternionStamped",
        "std_msgs/Header header\nQuaternion quaternion\n",
    ),
    ("sensor_msgs/Range", RANGE_MSG),
    ("geometry_msgs/Wrench", "Vector3 force\nVector3 torque\n"),
    (
        "geometry_msgs/WrenchStamped",
        "std_msgs/Header header\nWrench wrench\n",
    ),
    ("diagnostic_msgs/KeyValue", "string key\nstring value\n"),
    (
        "diagnostic_msgs/DiagnosticStatus",
        "byte OK=0\nbyte WARN=1\nbyte ERROR=2\nbyte STALE=3\nbyte level\nstring name\nstring message\nstring hardware_id\nKeyValue[] values\n",
    ),
    (
        "diagnostic_msgs/DiagnosticArray",
        "std_msgs/Header header\nDiagnosticStatus[] status\n",
    ),
    ("builtin_interfaces/Duration", "int32 sec\nuint32 nanosec\n"),
    ("geometry_msgs/Point", "float64 x\nfloat64 y\nfloat64 z\n"),
    (
        "geometry_msgs/Pose",
        "Point position\nQuaternion orientation\n",
    ),
    (
        "geometry_msgs/Transform",
        "Vector3 translation\nQuaternion rotation\n",
    ),
    (
        "geometry_msgs/TransformStamped",
        "std_msgs/Header header\nstring child_frame_id\nTransform transform\n",
    ),
    (
        "tf2_msgs/TFMessage",
        "geometry_msgs/TransformStamped[] transforms\n",
    ),
    (
        "std_msgs/ColorRGBA",
        "float32 r\nfloat32 g\nfloat32 b\nfloat32 a\n",
    ),
    (
        "sensor_msgs/CompressedImage",
        "std_msgs/Header header\nstring format\nuint8[] data\n",
    ),
    ("visualization_msgs/UVCoordinate", "float32 u\nfloat32 v\n"),
    (
        "visualization_msgs/MeshFile",
        "string filename\nuint8[] data\n",
    ),
    ("visualization_msgs/Marker", MARKER_MSG),
    ("visualization_msgs/MarkerArray", "Marker[] markers\n"),
    (
        "rcl_interfaces/ParameterValue",
        "uint8 type\nbool bool_value\nint64 integer_value\nfloat64 double_value\nstring string_value\nbyte[] byte_array_value\nbool[] bool_array_value\nint64[] integer_array_value\nfloat64[] double_array_value\nstring[] string_array_value\n",
    ),
    (
        "rcl_interfaces/Parameter",
        "string name\nParameterValue value\n",
    ),
    (
        "rcl_interfaces/ParameterEvent",
        "builtin_interfaces/Time stamp\nstring node\nParameter[] new_parameters\nParameter[] changed_parameters\nParameter[] deleted_parameters\n",
    ),
    (
        "lunar_dust_msgs/HeightHistogram",
        include_str!("../../msg/msg/HeightHistogram.msg"),
    ),
    (
        "lunar_dust_msgs/DustPrediction",
        include_str!("../../msg/msg/DustPrediction.msg"),
    ),
    (
        "lunar_dust_msgs/PredictorStatus",
        include_str!("../../msg/msg/PredictorStatus.msg"),
    ),
    (
        "lunar_dust_msgs/PlumePrediction",
        include_str!("../../msg/msg/PlumePrediction.msg"),
    ),
    (
        "lunar_dust_msgs/CraterPrediction",
        include_str!("../../msg/msg/CraterPrediction.msg"),
    ),
];

/// The ROS 2 types the node uses, as `pkg/msg/Name`.
pub const TWIST_STAMPED: &str = "geometry_msgs/msg/TwistStamped";
/// Attitude input.
pub const QUATERNION_STAMPED: &str = "geometry_msgs/msg/QuaternionStamped";
/// Altitude input.
pub const RANGE: &str = "sensor_msgs/msg/Range";
/// The engine's thrust (a force on the lander in its body frame).
pub const WRENCH_STAMPED: &str = "geometry_msgs/msg/WrenchStamped";
/// Prediction output.
pub const DUST_PREDICTION: &str = "lunar_dust_msgs/msg/DustPrediction";
/// Histogram output.
pub const HEIGHT_HISTOGRAM: &str = "lunar_dust_msgs/msg/HeightHistogram";
/// Status output: refusals, runs started, failures.
pub const PREDICTOR_STATUS: &str = "lunar_dust_msgs/msg/PredictorStatus";
/// Ours: the plume's steady state.
pub const PLUME_PREDICTION: &str = "lunar_dust_msgs/msg/PlumePrediction";
/// Ours: the blown bed's crater.
pub const CRATER_PREDICTION: &str = "lunar_dust_msgs/msg/CraterPrediction";
/// Diagnostics output.
pub const DIAGNOSTIC_ARRAY: &str = "diagnostic_msgs/msg/DiagnosticArray";
/// The 3-D markers of the dust cloud.
pub const MARKER_ARRAY: &str = "visualization_msgs/msg/MarkerArray";
/// The frames (`/tf_static`).
pub const TF_MESSAGE: &str = "tf2_msgs/msg/TFMessage";
/// Parameter changes (`/parameter_events`).
pub const PARAMETER_EVENT: &str = "rcl_interfaces/msg/ParameterEvent";

const PRIMITIVES: &[&str] = &[
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string", "wstring",
];

/// `pkg/msg/Name` or `pkg/Name` to `pkg/Name`.
pub fn short_name(full: &str) -> String {
    match full.split('/').collect::<Vec<_>>().as_slice() {
        [pkg, "msg", name] => format!("{pkg}/{name}"),
        _ => full.to_string(),
    }
}

/// The `.msg` text of `ty` (`pkg/Name` or `pkg/msg/Name`).
pub fn text(ty: &str) -> Option<&'static str> {
    let short = short_name(ty);
    DEFINITIONS
        .iter()
        .find(|(n, _)| *n == short)
        .map(|(_, t)| *t)
}

/// One field of a `.msg`: its type (nested types as `pkg/Name`, array suffix kept) and name.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Field {
    /// `float64`, `float64[]`, `std_msgs/Header`, `pkg/Name[3]`, ...
    pub ty: String,
    /// Field name.
    pub name: String,
}

/// The fields of a `.msg` text (constants, comments, default values and blank lines dropped);
/// bare nested type names resolve to `pkg`.
pub fn fields(text: &str, pkg: &str) -> Vec<Field> {
    let mut out = Vec::new();
    for line in text.lines() {
        let line = line.split('#').next().unwrap_or("").trim();
        let mut words = line.split_whitespace();
        let (Some(ty), Some(name)) = (words.next(), words.next()) else {
            continue;
        };
        if name.contains('=') || words.clone().next().is_some_and(|w| w.starts_with('=')) {
            continue; // a constant
        }
        let base_end = ty.find(['[', '<']).unwrap_or(ty.len());
        let (base, suffix) = ty.split_at(base_end);
        let base = if PRIMITIVES.contains(&base) || base.contains('/') {
            base.to_string()
        } else {
            format!("{pkg}/{base}")
        };
        out.push(Field {
            ty: format!("{base}{suffix}"),
            name: name.to_string(),
        });
    }
    out
}

/// The nested (non-primitive) type of a field, as `pkg/Name`.
fn nested(f: &Field) -> Option<String> {
    let base = &f.ty[..f.ty.find(['[', '<']).unwrap_or(f.ty.len())];
    (!PRIMITIVES.contains(&base)).then(|| base.to_string())
}

/// The schema data rosbag2 writes for `ty`: its text, then every nested type (depth first, each
/// once) after a line of 80 `=` and `MSG: pkg/Name`. None if a type is unknown.
pub fn schema_text(ty: &str) -> Option<String> {
    fn visit(ty: &str, seen: &mut Vec<String>) -> Option<()> {
        let t = text(ty)?;
        let pkg = ty.split('/').next().unwrap_or("");
        for f in fields(t, pkg) {
            if let Some(n) = nested(&f) {
                if !seen.contains(&n) {
                    seen.push(n.clone());
                    visit(&n, seen)?;
                }
            }
        }
        Some(())
    }
    let short = short_name(ty);
    let mut deps = Vec::new();
    visit(&short, &mut deps)?;
    let mut out = with_newline(text(&short)?);
    for d in deps {
        out.push_str(&"=".repeat(80));
        out.push_str("\nMSG: ");
        out.push_str(&d);
        out.push('\n');
        out.push_str(&with_newline(text(&d)?));
    }
    Some(out)
}

fn with_newline(t: &str) -> String {
    let mut s = t.replace("\r\n", "\n");
    if !s.ends_with('\n') {
        s.push('\n');
    }
    s
}

/// Checks that a bag's schema for `expected` (`pkg/msg/Name`) declares the fields we decode:
/// ours first and in order (later fields, which newer distributions append, are allowed; a
/// Range may lack Jazzy's `variance`).
pub fn check_schema(expected: &str, schema_name: &str, schema_data: &str) -> Result<(), String> {
    if short_name(schema_name) != short_name(expected) {
        return Err(format!("schema is {schema_name}, expected {expected}"));
    }
    let mut ours = fields(
        text(expected).unwrap_or(""),
        expected.split('/').next().unwrap_or(""),
    );
    if short_name(expected) == "sensor_msgs/Range" {
        ours.retain(|f| f.name != "variance");
    }
    let top = schema_data
        .split('\n')
        .take_while(|l| !(l.len() >= 3 && l.trim_end().chars().all(|c| c == '=')))
        .collect::<Vec<_>>()
        .join("\n");
    let theirs = fields(&top, expected.split('/').next().unwrap_or(""));
    let norm = |f: &Field| Field {
        ty: f.ty.replace("/msg/", "/"),
        name: f.name.clone(),
    };
    for (i, o) in ours.iter().enumerate() {
        match theirs.get(i).map(norm) {
            Some(t) if t == *o => {}
            Some(t) => {
                return Err(format!(
                    "field {} of {expected} is `{} {}` in the bag, expected `{} {}`",
                    i + 1,
                    t.ty,
                    t.name,
                    o.ty,
                    o.name
                ));
            }
            None => {
                return Err(format!(
                    "the bag's {expected} has no field `{} {}`",
                    o.ty, o.name
                ));
            }
        }
    }
    Ok(())
}

/// `pkg/Name` to `pkg/msg/Name`.
fn full_name(short: &str) -> String {
    match short.split_once('/') {
        Some((pkg, name)) if !name.starts_with("msg/") => format!("{pkg}/msg/{name}"),
        _ => short.to_string(),
    }
}

/// rosidl's field type id of a primitive (`type_description_interfaces/msg/FieldType`).
fn primitive_type_id(base: &str) -> Option<u32> {
    Some(match base {
        "int8" => 2,
        "uint8" => 3,
        "int16" => 4,
        "uint16" => 5,
        "int32" => 6,
        "uint32" => 7,
        "int64" => 8,
        "uint64" => 9,
        "float32" => 10,
        "float64" => 11,
        "char" => 13,
        "bool" => 15,
        "byte" => 16,
        "string" => 17,
        "wstring" => 18,
        _ => return None,
    })
}

/// One field as REP 2011's type description JSON: `{"name": .., "type": {"type_id": ..,
/// "capacity": .., "string_capacity": .., "nested_type_name": ..}}`.
fn field_json(f: &Field) -> Option<(String, Option<String>)> {
    let (base, suffix) = f.ty.split_at(f.ty.find('[').unwrap_or(f.ty.len()));
    // Container: none 0, array [N] 48, bounded sequence [<=N] 96, sequence [] 144.
    let (increment, capacity) = match suffix {
        "" => (0, 0),
        "[]" => (144, 0),
        s if s.starts_with("[<=") => (96, s[3..s.len() - 1].parse().ok()?),
        s => (48, s[1..s.len() - 1].parse().ok()?),
    };
    let (base, string_capacity) = match base.split_once("<=") {
        Some((b, n)) => (b, n.parse::<u64>().ok()?),
        None => (base, 0),
    };
    let (id, nested) = match primitive_type_id(base) {
        // Bounded strings: 21 (string), 22 (wstring).
        Some(id) if string_capacity > 0 => (id + 4, None),
        Some(id) => (id, None),
        None => (1, Some(full_name(base))),
    };
    let json = format!(
        "{{\"name\": \"{}\", \"type\": {{\"type_id\": {}, \"capacity\": {capacity}, \"string_capacity\": {string_capacity}, \"nested_type_name\": \"{}\"}}}}",
        f.name,
        id + increment,
        nested.clone().unwrap_or_default()
    );
    Some((json, nested))
}

/// REP 2011's type hash `RIHS01_<sha256>` of `ty`, as rosbag2 (Jazzy and later) writes it in a
/// channel's `topic_type_hash`: the SHA-256 of the type description JSON (the type's fields,
/// then every referenced type sorted by name; no comments, constants or defaults), formatted
/// as Python's `json.dumps` formats it. None if a type is unknown.
pub fn rihs01(ty: &str) -> Option<String> {
    use sha2::Digest as _;
    fn describe(ty: &str, seen: &mut std::collections::BTreeMap<String, String>) -> Option<String> {
        let full = full_name(&short_name(ty));
        let short = short_name(ty);
        let pkg = short.split('/').next().unwrap_or("");
        let mut parts = Vec::new();
        for f in fields(text(&short)?, pkg) {
            let (json, nested) = field_json(&f)?;
            parts.push(json);
            if let Some(n) = nested {
                if !seen.contains_key(&n) {
                    seen.insert(n.clone(), String::new());
                    let d = describe(&n, seen)?;
                    seen.insert(n, d);
                }
            }
        }
        Some(format!(
            "{{\"type_name\": \"{full}\", \"fields\": [{}]}}",
            parts.join(", ")
        ))
    }
    let mut refs = std::collections::BTreeMap::new();
    let main = describe(ty, &mut refs)?;
    let full = full_name(&short_name(ty));
    let referenced: Vec<&String> = refs
        .iter()
        .filter(|(k, _)| **k != full)
        .map(|(_, v)| v)
        .collect();
    let json = format!(
        "{{\"type_description\": {main}, \"referenced_type_descriptions\": [{}]}}",
        referenced
            .iter()
            .map(|s| s.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    );
    let digest = sha2::Sha256::digest(json.as_bytes());
    Some(format!(
        "RIHS01_{}",
        digest
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect::<String>()
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn twist_stamped_schema_carries_every_nested_type_once() {
        let s = schema_text(TWIST_STAMPED).unwrap();
        let blocks: Vec<&str> = s.lines().filter(|l| l.starts_with("MSG: ")).collect();
        assert_eq!(
            blocks,
            [
                "MSG: std_msgs/Header",
                "MSG: builtin_interfaces/Time",
                "MSG: geometry_msgs/Twist",
                "MSG: geometry_msgs/Vector3"
            ]
        );
        assert!(s.starts_with("std_msgs/Header header\nTwist twist\n"));
        assert!(s.lines().any(|l| l == "=".repeat(80)));
    }

    #[test]
    fn prediction_schema_includes_the_histogram_and_the_standard_types() {
        let s = schema_text(DUST_PREDICTION).unwrap();
        for t in [
            "std_msgs/Header",
            "builtin_interfaces/Time",
            "geometry_msgs/Vector3",
            "geometry_msgs/Quaternion",
            "lunar_dust_msgs/HeightHistogram",
        ] {
            assert!(s.contains(&format!("\nMSG: {t}\n")), "{t} missing");
        }
    }

    #[test]
    fn type_hashes_are_those_of_ros_2_jazzy() {
        // std_msgs/msg/Header as Jazzy's `ros2 topic info --verbose` shows it.
        assert_eq!(
            rihs01("std_msgs/msg/Header").unwrap(),
            "RIHS01_f49fb3ae2cf070f793645ff749683ac6b06203e41c891e17701b1cb597ce6a01"
        );
        // The markers and the frames, as rosbags computes them for Jazzy (`type_hash.py`).
        assert_eq!(
            rihs01(MARKER_ARRAY).unwrap(),
            "RIHS01_86cb8800b6fb05b5eff1abd7a56f62a5641d3ae9a1c29e78e67e704f1d067dcf"
        );
        assert_eq!(
            rihs01(TF_MESSAGE).unwrap(),
            "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"
        );
        assert_eq!(
            rihs01(PARAMETER_EVENT).unwrap(),
            "RIHS01_043e627780fcad87a22d225bc2a037361dba713fca6a6b9f4b869a5aa0393204"
        );
        assert!(rihs01("nope/msg/Nothing").is_none());
    }

    #[test]
    fn a_schema_check_names_the_mismatch() {
        let good = schema_text(TWIST_STAMPED).unwrap();
        assert!(check_schema(TWIST_STAMPED, TWIST_STAMPED, &good).is_ok());
        let e = check_schema(TWIST_STAMPED, "geometry_msgs/msg/Twist", &good).unwrap_err();
        assert!(e.contains("expected geometry_msgs/msg/TwistStamped"), "{e}");
        let e = check_schema(
            TWIST_STAMPED,
            TWIST_STAMPED,
            "std_msgs/Header header\nfloat64 twist\n",
        )
        .unwrap_err();
        assert!(e.contains("field 2"), "{e}");
        // A newer Range with a trailing field still decodes.
        let humble = text(RANGE).unwrap().replace("float32 variance\n", "");
        assert!(check_schema(RANGE, RANGE, &humble).is_ok());
        let newer = format!("{}float32 confidence\n", text(RANGE).unwrap());
        assert!(check_schema(RANGE, RANGE, &newer).is_ok());
    }
}
