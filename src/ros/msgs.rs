//! The ROS 2 messages the node reads and writes, as serde structs whose field order is the
//! `.msg` order (ROS 2's CDR serialization is the fields in order, see
//! `docs/ros2-mcap.md#message-payloads-cdr`). `lunar_dust_msgs` mirrors `msg/msg/*.msg`; a test
//! decodes the Rust serialization with a decoder driven by those files, so the two cannot drift.

use serde::{Deserialize, Serialize};

/// `builtin_interfaces/msg/Time`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Time {
    /// Seconds since the epoch.
    pub sec: i32,
    /// Nanoseconds within the second.
    pub nanosec: u32,
}

impl Time {
    /// From seconds since the epoch (floor to the nanosecond).
    pub fn from_secs_f64(t: f64) -> Self {
        let sec = t.floor();
        let nanosec = ((t - sec) * 1e9).floor().clamp(0.0, 999_999_999.0) as u32;
        Time {
            sec: sec.clamp(i32::MIN as f64, i32::MAX as f64) as i32,
            nanosec,
        }
    }

    /// Seconds since the epoch.
    pub fn as_secs_f64(&self) -> f64 {
        self.sec as f64 + self.nanosec as f64 * 1e-9
    }

    /// Wall-clock now.
    pub fn now() -> Self {
        let d = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap_or_default();
        Time {
            sec: d.as_secs().min(i32::MAX as u64) as i32,
            nanosec: d.subsec_nanos(),
        }
    }
}

/// `rosgraph_msgs/msg/Clock`: the simulated time (`/clock`, read with `use_sim_time`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Clock {
    /// The current time.
    pub clock: Time,
}

/// `std_msgs/msg/Header`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// Stamp.
    pub stamp: Time,
    /// Frame.
    pub frame_id: String,
}

/// `geometry_msgs/msg/Vector3`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

/// `geometry_msgs/msg/Quaternion` (x, y, z, w order, as in ROS).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

/// `geometry_msgs/msg/Twist`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    /// Linear velocity, m/s.
    pub linear: Vector3,
    /// Angular velocity, rad/s.
    pub angular: Vector3,
}

/// `geometry_msgs/msg/TwistStamped`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TwistStamped {
    /// Header.
    pub header: Header,
    /// Twist.
    pub twist: Twist,
}

/// `geometry_msgs/msg/Wrench`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Wrench {
    /// Force, N.
    pub force: Vector3,
    /// Torque, N m.
    pub torque: Vector3,
}

/// `geometry_msgs/msg/WrenchStamped`: the engine's thrust as the force it exerts on the lander,
/// in the lander's body frame (`+z` up through the lander for an engine firing downward).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct WrenchStamped {
    /// Header.
    pub header: Header,
    /// Wrench.
    pub wrench: Wrench,
}

/// `geometry_msgs/msg/QuaternionStamped`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct QuaternionStamped {
    /// Header.
    pub header: Header,
    /// Orientation.
    pub quaternion: Quaternion,
}

/// `sensor_msgs/msg/Range`. Jazzy appended `variance`; a Humble build has the fields up to
/// `range` ([`RangeWithoutVariance`] reads those payloads in a Jazzy build).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Range {
    /// Header.
    pub header: Header,
    /// ULTRASOUND = 0, INFRARED = 1.
    pub radiation_type: u8,
    /// rad.
    pub field_of_view: f32,
    /// m.
    pub min_range: f32,
    /// m.
    pub max_range: f32,
    /// Height above the surface, m.
    pub range: f32,
    /// Variance of `range`, m² (0: unknown). Jazzy and later.
    #[cfg(not(feature = "humble"))]
    pub variance: f32,
}

/// `sensor_msgs/msg/Range` as Humble (and earlier) define it.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RangeWithoutVariance {
    /// Header.
    pub header: Header,
    /// ULTRASOUND = 0, INFRARED = 1.
    pub radiation_type: u8,
    /// rad.
    pub field_of_view: f32,
    /// m.
    pub min_range: f32,
    /// m.
    pub max_range: f32,
    /// m.
    pub range: f32,
}

impl From<RangeWithoutVariance> for Range {
    fn from(r: RangeWithoutVariance) -> Self {
        Range {
            header: r.header,
            radiation_type: r.radiation_type,
            field_of_view: r.field_of_view,
            min_range: r.min_range,
            max_range: r.max_range,
            range: r.range,
            ..Default::default()
        }
    }
}

/// `diagnostic_msgs/msg/KeyValue`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct KeyValue {
    /// Key.
    pub key: String,
    /// Value.
    pub value: String,
}

/// `diagnostic_msgs/msg/DiagnosticStatus`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    /// OK = 0, WARN = 1, ERROR = 2, STALE = 3.
    pub level: u8,
    /// Name.
    pub name: String,
    /// Message.
    pub message: String,
    /// Hardware id.
    pub hardware_id: String,
    /// Values.
    pub values: Vec<KeyValue>,
}

impl DiagnosticStatus {
    /// Level OK.
    pub const OK: u8 = 0;
    /// Level WARN.
    pub const WARN: u8 = 1;
    /// Level ERROR.
    pub const ERROR: u8 = 2;
    /// Level STALE: the task's information is out of date (say, no input for a while).
    pub const STALE: u8 = 3;
}

/// `diagnostic_msgs/msg/DiagnosticArray`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticArray {
    /// Header.
    pub header: Header,
    /// Status entries.
    pub status: Vec<DiagnosticStatus>,
}

/// `lunar_dust_msgs/msg/HeightHistogram`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct HeightHistogram {
    /// Stamp of the input it answers; frame: the surface frame.
    pub header: Header,
    /// Seconds after first lander-surface contact.
    pub time_s: f64,
    /// Band edges, ascending, one more than `counts`, m (height of a grain's lowest point
    /// above the undisturbed surface).
    pub bin_edges_m: Vec<f64>,
    /// Levitated grains per band.
    pub counts: Vec<u32>,
}

/// `lunar_dust_msgs/msg/DustPrediction`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DustPrediction {
    /// Stamp of the newest input used; frame: the surface frame.
    pub header: Header,
    /// Touchdown velocity used, m/s, surface frame.
    pub touchdown_velocity: Vector3,
    /// Attitude used.
    pub attitude: Quaternion,
    /// [`DustPrediction::STATUS_OK`]: the node publishes valid answers only (refusals, runs
    /// started and failures go to [`PredictorStatus`]); the other values stay in the contract.
    pub status: u8,
    /// A note (say, why the DEM answered).
    pub message: String,
    /// m.
    pub max_height_m: f64,
    /// s.
    pub max_height_time_s: f64,
    /// Grains.
    pub peak_levitated_count: u32,
    /// s.
    pub peak_time_s: f64,
    /// H of the fit N(h) ~ exp(−h/H) at peak count, m.
    pub scale_height_m: f64,
    /// Sample times of the three series, s.
    pub time_s: Vec<f64>,
    /// Grains.
    pub levitated_count: Vec<u32>,
    /// m.
    pub max_height_series_m: Vec<f64>,
    /// m/s.
    pub mean_vz_mps: Vec<f64>,
    /// Snapshots; the last one is at peak count.
    pub snapshots: Vec<HeightHistogram>,
    /// Grains in the bed.
    pub grains_total: u32,
    /// Input to answer, s.
    pub wall_time_s: f64,
    /// Cloud top at peak count (95 % of the levitated grains below it), m.
    pub cloud_top_at_peak_m: f64,
    /// Cloud top at each sample, m.
    pub cloud_top_series_m: Vec<f64>,
    /// First levitated grain to the dust being back down, s.
    pub flight_time_s: f64,
    /// [`DustPrediction::SOURCE_DEM`] or [`DustPrediction::SOURCE_ATLAS`].
    pub source: u8,
    /// Standard deviation of `max_height_m` (an atlas answer; NaN for a DEM run), m.
    pub max_height_m_stddev: f64,
    /// Standard deviation of `peak_levitated_count`, grains.
    pub peak_levitated_count_stddev: f64,
    /// Standard deviation of `scale_height_m`, m.
    pub scale_height_m_stddev: f64,
    /// Standard deviation of `cloud_top_at_peak_m`, m.
    pub cloud_top_at_peak_m_stddev: f64,
}

impl DustPrediction {
    /// The prediction ran.
    pub const STATUS_OK: u8 = 0;
    /// The input was refused (kept in the contract; the node reports refusals in
    /// [`PredictorStatus`] instead).
    pub const STATUS_REJECTED_INPUT: u8 = 1;
    /// The prediction failed (kept in the contract; see [`PredictorStatus::FAILED`]).
    pub const STATUS_FAILED: u8 = 2;
    /// A prediction is running (kept in the contract; see [`PredictorStatus::PREDICTING`]).
    pub const STATUS_PREDICTING: u8 = 3;
    /// The answer is a DEM run.
    pub const SOURCE_DEM: u8 = 0;
    /// The answer is interpolated in the atlas.
    pub const SOURCE_ATLAS: u8 = 1;
}

/// `lunar_dust_msgs/msg/PredictorStatus`: what the predictor does about a touchdown when it has
/// no valid answer for it (an input refused, a DEM run started, a prediction failed).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PredictorStatus {
    /// Stamp of the input concerned (for a run, the newest input used); frame: the surface frame.
    pub header: Header,
    /// [`PredictorStatus::REJECTED_INPUT`], [`PredictorStatus::FAILED`] or
    /// [`PredictorStatus::PREDICTING`].
    pub status: u8,
    /// The kind of refusal or failure, a snake_case token (`stamp_in_future`, ...).
    pub kind: String,
    /// In words.
    pub message: String,
    /// The velocity concerned, m/s, surface frame (as received for a refusal, as used for a run).
    pub touchdown_velocity: Vector3,
    /// The attitude concerned.
    pub attitude: Quaternion,
}

impl PredictorStatus {
    /// An input was refused; `kind` and `message` say why.
    pub const REJECTED_INPUT: u8 = 1;
    /// A prediction failed; `message` says why.
    pub const FAILED: u8 = 2;
    /// A DEM run started for this touchdown; its answer follows on the prediction topic.
    pub const PREDICTING: u8 = 3;
}

/// `lunar_dust_msgs/msg/PlumePrediction`: the engine plume's steady state at one instant of a
/// powered descent, and the soil eroded so far (`msg/msg/PlumePrediction.msg`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PlumePrediction {
    /// Stamp of the thrust message; frame: the surface frame.
    pub header: Header,
    /// [`PlumePrediction::ENGINE_OFF`], [`PlumePrediction::ERODING`] or
    /// [`PlumePrediction::NOT_ERODING`].
    pub state: u8,
    /// Height of the nozzle exit, m.
    pub nozzle_altitude_m: f64,
    /// Thrust, N.
    pub thrust_n: f64,
    /// Body to surface frame, as used.
    pub attitude: Quaternion,
    /// The wall pressure integrated over the surface, N.
    pub surface_force_n: f64,
    /// Peak wall pressure, Pa.
    pub stagnation_pressure_pa: f64,
    /// Peak wall shear stress, Pa.
    pub peak_shear_stress_pa: f64,
    /// Eroded mass per second, kg/s.
    pub erosion_rate_kg_per_s: f64,
    /// Mass eroded since the first answer, kg.
    pub eroded_mass_kg: f64,
    /// Onset altitude of erosion at this thrust and attitude, m (NaN: none from 0.1 m up).
    pub onset_altitude_m: f64,
    /// Share of the eroded mass that leaves the gas.
    pub ejecta_escaped_fraction: f64,
    /// Mass-weighted median launch angle, degrees (NaN without ejecta).
    pub ejecta_angle_median_deg: f64,
    /// Its 90th percentile, degrees.
    pub ejecta_angle_p90_deg: f64,
    /// Fastest parcel, m/s.
    pub ejecta_max_speed_mps: f64,
    /// The soil's size classes, micrometres.
    pub diameters_um: Vec<f64>,
    /// Median launch speed per diameter, m/s (NaN where none leaves the gas).
    pub ejecta_speed_mps: Vec<f64>,
    /// Median range per diameter, m.
    pub ejecta_range_m: Vec<f64>,
    /// The cloud is counted within this distance of the point under the nozzle, m.
    pub capture_radius_m: f64,
    /// Edges of the cloud's height bands, m.
    pub height_band_edges_m: Vec<f64>,
    /// Grains aloft per height band (steady state).
    pub grains_per_height_band: Vec<f64>,
}

impl PlumePrediction {
    /// The engine is off (thrust 0): nothing is blown.
    pub const ENGINE_OFF: u8 = 0;
    /// The plume erodes the surface.
    pub const ERODING: u8 = 1;
    /// The engine fires above the onset of erosion: nothing is blown.
    pub const NOT_ERODING: u8 = 2;
}

/// `lunar_dust_msgs/msg/CraterPrediction`: the crater the exhaust dug in the DEM bed before one
/// DEM touchdown on the blown-bed path (`msg/msg/CraterPrediction.msg`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CraterPrediction {
    /// The touchdown's [`DustPrediction`] header.
    pub header: Header,
    /// As both touchdowns used, m/s.
    pub touchdown_velocity: Vector3,
    /// As both touchdowns used.
    pub attitude: Quaternion,
    /// [`CraterPrediction::SOURCE_DEM`] or [`CraterPrediction::SOURCE_ATLAS`].
    pub source: u8,
    /// Thrust instants of the descent so far.
    pub descent_instants: u32,
    /// Nozzle-exit altitude of the engine's cut (the newest powered instant's), m.
    pub cutoff_altitude_m: f64,
    /// Nozzle-exit altitude where the gas began to act on the bed, m.
    pub start_altitude_m: f64,
    /// The footpads' contact, s on the descent's clock.
    pub contact_time_s: f64,
    /// How long the gas acted before contact, s.
    pub blown_time_s: f64,
    /// The footpads' speed at contact, m/s.
    pub contact_speed_mps: f64,
    /// Crater depth at contact (its deepest ring), m.
    pub crater_depth_m: f64,
    /// Depth under the nozzle at contact, m.
    pub crater_centre_depth_m: f64,
    /// Crater radius at contact, m.
    pub crater_radius_m: f64,
    /// An atlas answer's standard deviation of the depth, m (NaN for a DEM run).
    pub crater_depth_m_stddev: f64,
    /// An atlas answer's standard deviation of the radius, m (NaN for a DEM run).
    pub crater_radius_m_stddev: f64,
    /// The crater reaches the bed's edge (its radius is a lower bound).
    pub crater_reaches_edge: bool,
    /// The bed's inner width, m.
    pub bed_width_m: f64,
    /// Grains in the bed.
    pub grains_total: u32,
    /// Grains handed to the tracers.
    pub grains_handed_off: u32,
    /// Their median launch angle, degrees (NaN: none).
    pub handoff_angle_median_deg: f64,
    /// Their median launch speed, m/s (NaN: none).
    pub handoff_speed_median_mps: f64,
    /// The bed's sample times, s on the descent's clock.
    pub time_s: Vec<f64>,
    /// Nozzle-exit altitude at each sample, m.
    pub nozzle_altitude_m: Vec<f64>,
    /// Crater depth at each sample, m.
    pub crater_depth_series_m: Vec<f64>,
    /// Crater radius at each sample, m.
    pub crater_radius_series_m: Vec<f64>,
    /// Grains handed off by each sample.
    pub grains_handed_off_series: Vec<u32>,
    /// The rings' mid-radii, m.
    pub ring_radius_m: Vec<f64>,
    /// Each ring's lowering at contact, m.
    pub crater_profile_m: Vec<f64>,
    /// Peak levitated count of the same touchdown on the un-blown bed.
    pub peak_levitated_count_unblown: u32,
    /// Its highest grain, m.
    pub max_height_m_unblown: f64,
    /// Its cloud top at peak count, m.
    pub cloud_top_at_peak_m_unblown: f64,
    /// The blowing and both touchdowns, s.
    pub wall_time_s: f64,
}

impl CraterPrediction {
    /// Blown in the DEM.
    pub const SOURCE_DEM: u8 = 0;
    /// Interpolated in a blown-bed atlas.
    pub const SOURCE_ATLAS: u8 = 1;
}

/// The standard deviations of an atlas answer's headline figures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stddevs {
    /// Of `max_height_m`, m.
    pub max_height_m: f64,
    /// Of `peak_levitated_count`, grains.
    pub peak_levitated_count: f64,
    /// Of `scale_height_m`, m.
    pub scale_height_m: f64,
    /// Of `cloud_top_at_peak_m`, m.
    pub cloud_top_at_peak_m: f64,
}

impl Stddevs {
    /// A DEM run: one realization, no spread measured.
    pub const UNKNOWN: Stddevs = Stddevs {
        max_height_m: f64::NAN,
        peak_levitated_count: f64::NAN,
        scale_height_m: f64::NAN,
        cloud_top_at_peak_m: f64::NAN,
    };
}

impl HeightHistogram {
    /// From a prediction's histogram, stamped with `header`.
    pub fn from_histogram(h: &crate::stats::Histogram, header: &Header) -> Self {
        let mut edges: Vec<f64> = h.band_bottom_m.clone();
        edges.push(h.band_bottom_m.last().map_or(h.band_m, |b| b + h.band_m));
        HeightHistogram {
            header: header.clone(),
            time_s: h.time_s,
            bin_edges_m: edges,
            counts: h
                .count
                .iter()
                .map(|&c| c.min(u32::MAX as usize) as u32)
                .collect(),
        }
    }
}

impl DustPrediction {
    /// The message of a finished prediction from `source`, with the standard deviations of
    /// its headline figures (see [`Stddevs::UNKNOWN`] for a DEM run).
    pub fn from_prediction(
        p: &crate::predict::Prediction,
        header: Header,
        velocity: Vector3,
        attitude: Quaternion,
        source: u8,
        sd: Stddevs,
    ) -> Self {
        let count = |c: usize| c.min(u32::MAX as usize) as u32;
        DustPrediction {
            touchdown_velocity: velocity,
            attitude,
            status: Self::STATUS_OK,
            message: String::new(),
            max_height_m: p.max_height_m,
            max_height_time_s: p.max_height_time_s,
            peak_levitated_count: count(p.peak_levitated_count),
            peak_time_s: p.peak_time_s,
            scale_height_m: p.scale_height_m,
            time_s: p.time_s.clone(),
            levitated_count: p.levitated_count.iter().map(|&c| count(c)).collect(),
            max_height_series_m: p.max_height_series_m.clone(),
            mean_vz_mps: p.mean_vz_mps.clone(),
            snapshots: p
                .snapshots
                .iter()
                .map(|h| HeightHistogram::from_histogram(h, &header))
                .collect(),
            grains_total: count(p.grains_total),
            wall_time_s: p.wall_time_s,
            cloud_top_at_peak_m: p.cloud_top_at_peak_m,
            cloud_top_series_m: p.cloud_top_series_m.clone(),
            flight_time_s: p.flight_time_s,
            source,
            max_height_m_stddev: sd.max_height_m,
            peak_levitated_count_stddev: sd.peak_levitated_count,
            scale_height_m_stddev: sd.scale_height_m,
            cloud_top_at_peak_m_stddev: sd.cloud_top_at_peak_m,
            header,
        }
    }
}

/// `geometry_msgs/msg/Point`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Point {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// z, m.
    pub z: f64,
}

/// `geometry_msgs/msg/Pose`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Position.
    pub position: Point,
    /// Orientation.
    pub orientation: Quaternion,
}

/// `std_msgs/msg/ColorRGBA`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ColorRgba {
    /// Red, 0 to 1.
    pub r: f32,
    /// Green, 0 to 1.
    pub g: f32,
    /// Blue, 0 to 1.
    pub b: f32,
    /// Opacity, 0 to 1.
    pub a: f32,
}

/// `builtin_interfaces/msg/Duration`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RosDuration {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds within the second.
    pub nanosec: u32,
}

/// `sensor_msgs/msg/CompressedImage` (a marker's embedded texture; left empty here).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CompressedImage {
    /// Header.
    pub header: Header,
    /// `jpeg` or `png`.
    pub format: String,
    /// The image.
    pub data: Vec<u8>,
}

/// `visualization_msgs/msg/UVCoordinate`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct UvCoordinate {
    /// u, 0 to 1.
    pub u: f32,
    /// v, 0 to 1.
    pub v: f32,
}

/// `visualization_msgs/msg/MeshFile` (a marker's embedded mesh; left empty here).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MeshFile {
    /// File name (its extension names the format).
    pub filename: String,
    /// The file's bytes.
    pub data: Vec<u8>,
}

/// `visualization_msgs/msg/Marker`, as Humble and Jazzy define it (with the texture and
/// embedded-mesh fields).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Marker {
    /// Header: the frame the pose is in.
    pub header: Header,
    /// Namespace: with `id`, the marker's key.
    pub ns: String,
    /// Id within the namespace.
    pub id: i32,
    /// Shape (`CYLINDER`, `TEXT_VIEW_FACING`, ...).
    #[serde(rename = "type")]
    pub type_: i32,
    /// `ADD`, `DELETE` or `DELETEALL`.
    pub action: i32,
    /// Pose in the header's frame.
    pub pose: Pose,
    /// Size, m (a text's height in `z`).
    pub scale: Vector3,
    /// Colour.
    pub color: ColorRgba,
    /// How long it stays (0: until replaced).
    pub lifetime: RosDuration,
    /// Re-transformed every frame.
    pub frame_locked: bool,
    /// Points (line and list types).
    pub points: Vec<Point>,
    /// Per-point colours.
    pub colors: Vec<ColorRgba>,
    /// Texture URI.
    pub texture_resource: String,
    /// Embedded texture.
    pub texture: CompressedImage,
    /// Texture coordinates.
    pub uv_coordinates: Vec<UvCoordinate>,
    /// Text (`TEXT_VIEW_FACING`).
    pub text: String,
    /// Mesh URI.
    pub mesh_resource: String,
    /// Embedded mesh.
    pub mesh_file: MeshFile,
    /// Use the mesh's own materials.
    pub mesh_use_embedded_materials: bool,
}

impl Marker {
    /// A cylinder along z.
    pub const CYLINDER: i32 = 3;
    /// Text that always faces the camera.
    pub const TEXT_VIEW_FACING: i32 = 9;
    /// Add or replace.
    pub const ADD: i32 = 0;
    /// Delete every marker of the topic.
    pub const DELETEALL: i32 = 3;
}

/// `visualization_msgs/msg/MarkerArray`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MarkerArray {
    /// The markers, applied in order.
    pub markers: Vec<Marker>,
}

/// `geometry_msgs/msg/Transform`: where a child frame is in its parent (a point `p` of the
/// child is `rotation · p + translation` in the parent).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    /// The child's origin in the parent, m.
    pub translation: Vector3,
    /// The child's axes in the parent.
    pub rotation: Quaternion,
}

/// `geometry_msgs/msg/TransformStamped`: `header.frame_id` is the parent frame.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TransformStamped {
    /// Stamp, and the parent frame.
    pub header: Header,
    /// The child frame.
    pub child_frame_id: String,
    /// The child in the parent.
    pub transform: Transform,
}

/// `tf2_msgs/msg/TFMessage` (`/tf`, `/tf_static`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TfMessage {
    /// The transforms.
    pub transforms: Vec<TransformStamped>,
}

/// `lunar_dust_msgs/srv/Predict` request (`msg/srv/Predict.srv`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PredictRequest {
    /// m/s, surface frame.
    pub touchdown_velocity: Vector3,
    /// The disc's attitude.
    pub attitude: Quaternion,
    /// Run the DEM even where the atlas answers.
    pub use_dem: bool,
}

/// `lunar_dust_msgs/srv/Predict` response.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PredictResponse {
    /// False: refused (see `message`).
    pub accepted: bool,
    /// Why refused, or a note.
    pub message: String,
    /// The answer.
    pub prediction: DustPrediction,
}

/// `lunar_dust_msgs/action/PredictTouchdown` goal (`msg/action/PredictTouchdown.action`): the
/// fields of the `Predict` request.
pub type PredictTouchdownGoal = PredictRequest;

/// `lunar_dust_msgs/action/PredictTouchdown` result: the fields of the `Predict` response.
pub type PredictTouchdownResult = PredictResponse;

/// `lunar_dust_msgs/action/PredictTouchdown` feedback: how far the DEM run is.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PredictTouchdownFeedback {
    /// Simulated time so far, s after the first contact.
    pub simulated_time_s: f64,
    /// The run's simulated horizon, s.
    pub horizon_s: f64,
    /// Grains levitated now.
    pub levitated_count: u32,
    /// The most levitated so far.
    pub peak_levitated_count: u32,
    /// Since the run started, s.
    pub wall_time_s: f64,
}

/// `rcl_interfaces/msg/ParameterValue`: `type` (`rcl_interfaces/msg/ParameterType`) says
/// which field holds the value.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ParameterValue {
    /// 0 not set, 1 bool, 2 integer, 3 double, 4 string, 5 byte array, 6 bool array, 7
    /// integer array, 8 double array, 9 string array.
    pub type_: u8,
    /// Type 1.
    pub bool_value: bool,
    /// Type 2.
    pub integer_value: i64,
    /// Type 3.
    pub double_value: f64,
    /// Type 4.
    pub string_value: String,
    /// Type 5.
    pub byte_array_value: Vec<u8>,
    /// Type 6.
    pub bool_array_value: Vec<bool>,
    /// Type 7.
    pub integer_array_value: Vec<i64>,
    /// Type 8.
    pub double_array_value: Vec<f64>,
    /// Type 9.
    pub string_array_value: Vec<String>,
}

/// `rcl_interfaces/msg/Parameter`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Parameter {
    /// Its name.
    pub name: String,
    /// Its value.
    pub value: ParameterValue,
}

/// `rcl_interfaces/msg/ParameterEvent` (`/parameter_events`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ParameterEvent {
    /// When.
    pub stamp: Time,
    /// The node's fully qualified name.
    pub node: String,
    /// Declared.
    pub new_parameters: Vec<Parameter>,
    /// Changed.
    pub changed_parameters: Vec<Parameter>,
    /// Undeclared.
    pub deleted_parameters: Vec<Parameter>,
}
