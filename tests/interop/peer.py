#!/usr/bin/env python3
"""Interop test peer: a Cyclone DDS (Python) stand-in for a ROS 2 user of the dust node.

It speaks plain DDS with ROS 2 naming (topic `rt/<name>`, type `pkg::msg::dds_::Name_`) and
classic XCDR1 little-endian payloads, exactly as a ROS 2 node on rmw_cyclonedds would:

* writes `rt/lander/velocity` (geometry_msgs/TwistStamped) and `rt/lander/attitude`
  (geometry_msgs/QuaternionStamped): reliable, volatile, keep last 10;
* reads `rt/dust/prediction` (lunar_dust_msgs/DustPrediction) and `rt/dust/height_histogram`
  (lunar_dust_msgs/HeightHistogram): reliable, transient local, keep last 1;
* reads `rt/dust/status` (lunar_dust_msgs/PredictorStatus: refusals, runs started, failures):
  reliable, volatile, keep last 10;
* reads `rt/dust/markers` (visualization_msgs/MarkerArray) and `rt/tf_static`
  (tf2_msgs/TFMessage): reliable, transient local, keep last 1 (tf2's static listener QoS).

Usage (always inside a loopback-only network namespace, see README/report):

    python3 peer.py --domain N --vx 0 --vy 0 --vz -2.0 --qw 1 --qx 0 --qy 0 --qz 0 \
        --count K --period-s 0.2 --wait-s T [--bad nan|up|zeroquat]

Stdout: exactly one JSON line
    {"predictions": [...], "histograms": [...], "statuses": [...], "markers": [...],
     "tf_static": [...],
     "first_publish_wall_s": float|null, "first_prediction_wall_s": float|null}
(each prediction and status also carries "received_wall_s", when it arrived)
with every field of every received sample (nested dicts, sequences as lists). Non-finite
floats (NaN, +-inf) are written as null so the line is strict JSON.
Exit code: 0 if at least one DustPrediction was received, 3 if not. Logs go to stderr.

Requires `python3 -m pip install cyclonedds==11.0.1`. When CYCLONEDDS_URI is unset it points
it at cyclonedds-loopback.xml next to this file (lo only, no multicast, unicast peer
127.0.0.1, participant index auto).
"""


import argparse
import dataclasses
import json
import math
import os
import sys
import time
from dataclasses import field
from typing import Any, List

_HERE = os.path.dirname(os.path.abspath(__file__))
# Must be in the environment before the first DomainParticipant is created.
os.environ.setdefault(
    "CYCLONEDDS_URI", "file://" + os.path.join(_HERE, "cyclonedds-loopback.xml")
)

from cyclonedds.core import Policy, Qos  # noqa: E402
from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.internal import InvalidSample  # noqa: E402
from cyclonedds.idl import IdlStruct  # noqa: E402
from cyclonedds.idl.annotations import final  # noqa: E402
from cyclonedds.idl.types import float32, float64, int32, sequence, uint8, uint32, uint64  # noqa: E402
from cyclonedds.pub import DataWriter, Publisher  # noqa: E402
from cyclonedds.sub import DataReader, Subscriber  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402
from cyclonedds.util import duration  # noqa: E402


def log(*args: Any) -> None:
    print("[peer]", *args, file=sys.stderr, flush=True)


# ---------------------------------------------------------------------------------------------
# ROS 2 message types, DDS naming. All @final (ROS 2 IDL structs are final), which makes the
# Python binding's native representation XCDR1; the writers additionally pin XCDR1 through the
# DataRepresentation QoS. Field order is the .msg order.
# ---------------------------------------------------------------------------------------------


@final
@dataclasses.dataclass
class Time_(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32 = 0
    nanosec: uint32 = 0


@final
@dataclasses.dataclass
class Clock_(IdlStruct, typename="rosgraph_msgs::msg::dds_::Clock_"):
    clock: Time_ = field(default_factory=Time_)


@final
@dataclasses.dataclass
class Header_(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time_ = field(default_factory=Time_)
    frame_id: str = ""


@final
@dataclasses.dataclass
class Vector3_(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@final
@dataclasses.dataclass
class Quaternion_(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0
    w: float64 = 1.0


@final
@dataclasses.dataclass
class Twist_(IdlStruct, typename="geometry_msgs::msg::dds_::Twist_"):
    linear: Vector3_ = field(default_factory=Vector3_)
    angular: Vector3_ = field(default_factory=Vector3_)


@final
@dataclasses.dataclass
class TwistStamped_(IdlStruct, typename="geometry_msgs::msg::dds_::TwistStamped_"):
    header: Header_ = field(default_factory=Header_)
    twist: Twist_ = field(default_factory=Twist_)


@final
@dataclasses.dataclass
class QuaternionStamped_(IdlStruct, typename="geometry_msgs::msg::dds_::QuaternionStamped_"):
    header: Header_ = field(default_factory=Header_)
    quaternion: Quaternion_ = field(default_factory=Quaternion_)


# visualization_msgs/MarkerArray as Humble and Jazzy define it (with textures, embedded meshes).
@final
@dataclasses.dataclass
class Point_(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@final
@dataclasses.dataclass
class Pose_(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point_ = field(default_factory=Point_)
    orientation: Quaternion_ = field(default_factory=Quaternion_)


@final
@dataclasses.dataclass
class ColorRGBA_(IdlStruct, typename="std_msgs::msg::dds_::ColorRGBA_"):
    r: float32 = 0.0
    g: float32 = 0.0
    b: float32 = 0.0
    a: float32 = 0.0


@final
@dataclasses.dataclass
class Duration_(IdlStruct, typename="builtin_interfaces::msg::dds_::Duration_"):
    sec: int32 = 0
    nanosec: uint32 = 0


@final
@dataclasses.dataclass
class CompressedImage_(IdlStruct, typename="sensor_msgs::msg::dds_::CompressedImage_"):
    header: Header_ = field(default_factory=Header_)
    format: str = ""
    data: sequence[uint8] = field(default_factory=list)


@final
@dataclasses.dataclass
class UVCoordinate_(IdlStruct, typename="visualization_msgs::msg::dds_::UVCoordinate_"):
    u: float32 = 0.0
    v: float32 = 0.0


@final
@dataclasses.dataclass
class MeshFile_(IdlStruct, typename="visualization_msgs::msg::dds_::MeshFile_"):
    filename: str = ""
    data: sequence[uint8] = field(default_factory=list)


@final
@dataclasses.dataclass
class Marker_(IdlStruct, typename="visualization_msgs::msg::dds_::Marker_"):
    header: Header_ = field(default_factory=Header_)
    ns: str = ""
    id: int32 = 0
    type: int32 = 0
    action: int32 = 0
    pose: Pose_ = field(default_factory=Pose_)
    scale: Vector3_ = field(default_factory=Vector3_)
    color: ColorRGBA_ = field(default_factory=ColorRGBA_)
    lifetime: Duration_ = field(default_factory=Duration_)
    frame_locked: bool = False
    points: sequence[Point_] = field(default_factory=list)
    colors: sequence[ColorRGBA_] = field(default_factory=list)
    texture_resource: str = ""
    texture: CompressedImage_ = field(default_factory=CompressedImage_)
    uv_coordinates: sequence[UVCoordinate_] = field(default_factory=list)
    text: str = ""
    mesh_resource: str = ""
    mesh_file: MeshFile_ = field(default_factory=MeshFile_)
    mesh_use_embedded_materials: bool = False


@final
@dataclasses.dataclass
class MarkerArray_(IdlStruct, typename="visualization_msgs::msg::dds_::MarkerArray_"):
    markers: sequence[Marker_] = field(default_factory=list)


@final
@dataclasses.dataclass
class Transform_(IdlStruct, typename="geometry_msgs::msg::dds_::Transform_"):
    translation: Vector3_ = field(default_factory=Vector3_)
    rotation: Quaternion_ = field(default_factory=Quaternion_)


@final
@dataclasses.dataclass
class TransformStamped_(IdlStruct, typename="geometry_msgs::msg::dds_::TransformStamped_"):
    header: Header_ = field(default_factory=Header_)
    child_frame_id: str = ""
    transform: Transform_ = field(default_factory=Transform_)


@final
@dataclasses.dataclass
class TFMessage_(IdlStruct, typename="tf2_msgs::msg::dds_::TFMessage_"):
    transforms: sequence[TransformStamped_] = field(default_factory=list)


@final
@dataclasses.dataclass
class HeightHistogram_(IdlStruct, typename="lunar_dust_msgs::msg::dds_::HeightHistogram_"):
    header: Header_ = field(default_factory=Header_)
    time_s: float64 = 0.0
    bin_edges_m: sequence[float64] = field(default_factory=list)
    counts: sequence[uint32] = field(default_factory=list)


@final
@dataclasses.dataclass
class DustPrediction_(IdlStruct, typename="lunar_dust_msgs::msg::dds_::DustPrediction_"):
    header: Header_ = field(default_factory=Header_)
    touchdown_velocity: Vector3_ = field(default_factory=Vector3_)
    attitude: Quaternion_ = field(default_factory=Quaternion_)
    status: uint8 = 0
    message: str = ""
    max_height_m: float64 = 0.0
    max_height_time_s: float64 = 0.0
    peak_levitated_count: uint32 = 0
    peak_time_s: float64 = 0.0
    scale_height_m: float64 = 0.0
    time_s: sequence[float64] = field(default_factory=list)
    levitated_count: sequence[uint32] = field(default_factory=list)
    max_height_series_m: sequence[float64] = field(default_factory=list)
    mean_vz_mps: sequence[float64] = field(default_factory=list)
    snapshots: sequence[HeightHistogram_] = field(default_factory=list)
    grains_total: uint32 = 0
    wall_time_s: float64 = 0.0
    cloud_top_at_peak_m: float64 = 0.0
    cloud_top_series_m: sequence[float64] = field(default_factory=list)
    flight_time_s: float64 = 0.0
    source: uint8 = 0
    max_height_m_stddev: float64 = 0.0
    peak_levitated_count_stddev: float64 = 0.0
    scale_height_m_stddev: float64 = 0.0
    cloud_top_at_peak_m_stddev: float64 = 0.0


@final
@dataclasses.dataclass
class PredictorStatus_(IdlStruct, typename="lunar_dust_msgs::msg::dds_::PredictorStatus_"):
    header: Header_ = field(default_factory=Header_)
    status: uint8 = 0
    kind: str = ""
    message: str = ""
    touchdown_velocity: Vector3_ = field(default_factory=Vector3_)
    attitude: Quaternion_ = field(default_factory=Quaternion_)


@final
@dataclasses.dataclass
class KeyValue_(IdlStruct, typename="diagnostic_msgs::msg::dds_::KeyValue_"):
    key: str = ""
    value: str = ""


@final
@dataclasses.dataclass
class DiagnosticStatus_(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticStatus_"):
    level: uint8 = 0  # `byte` in the .msg: one octet, as uint8
    name: str = ""
    message: str = ""
    hardware_id: str = ""
    values: sequence[KeyValue_] = field(default_factory=list)


@final
@dataclasses.dataclass
class DiagnosticArray_(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticArray_"):
    header: Header_ = field(default_factory=Header_)
    status: sequence[DiagnosticStatus_] = field(default_factory=list)


STATUS_OK = 0
STATUS_REJECTED_INPUT = 1
STATUS_FAILED = 2
STATUS_PREDICTING = 3
SOURCE_DEM = 0
SOURCE_ATLAS = 1
# PredictorStatus.status
REJECTED_INPUT = 1
FAILED = 2
PREDICTING = 3

@final
@dataclasses.dataclass
class Range_(IdlStruct, typename="sensor_msgs::msg::dds_::Range_"):
    """sensor_msgs/Range as Jazzy defines it (with `variance`)."""
    header: Header_ = field(default_factory=Header_)
    radiation_type: uint8 = 0
    field_of_view: float32 = 0.0
    min_range: float32 = 0.0
    max_range: float32 = 0.0
    range: float32 = 0.0
    variance: float32 = 0.0


@final
@dataclasses.dataclass
class Wrench_(IdlStruct, typename="geometry_msgs::msg::dds_::Wrench_"):
    force: Vector3_ = field(default_factory=Vector3_)
    torque: Vector3_ = field(default_factory=Vector3_)


@final
@dataclasses.dataclass
class WrenchStamped_(IdlStruct, typename="geometry_msgs::msg::dds_::WrenchStamped_"):
    header: Header_ = field(default_factory=Header_)
    wrench: Wrench_ = field(default_factory=Wrench_)


@final
@dataclasses.dataclass
class PlumePrediction_(IdlStruct, typename="lunar_dust_msgs::msg::dds_::PlumePrediction_"):
    """lunar_dust_msgs/PlumePrediction, from msg/msg/PlumePrediction.msg."""
    header: Header_ = field(default_factory=Header_)
    state: uint8 = 0
    nozzle_altitude_m: float64 = 0.0
    thrust_n: float64 = 0.0
    attitude: Quaternion_ = field(default_factory=Quaternion_)
    surface_force_n: float64 = 0.0
    stagnation_pressure_pa: float64 = 0.0
    peak_shear_stress_pa: float64 = 0.0
    erosion_rate_kg_per_s: float64 = 0.0
    eroded_mass_kg: float64 = 0.0
    onset_altitude_m: float64 = 0.0
    ejecta_escaped_fraction: float64 = 0.0
    ejecta_angle_median_deg: float64 = 0.0
    ejecta_angle_p90_deg: float64 = 0.0
    ejecta_max_speed_mps: float64 = 0.0
    diameters_um: sequence[float64] = field(default_factory=list)
    ejecta_speed_mps: sequence[float64] = field(default_factory=list)
    ejecta_range_m: sequence[float64] = field(default_factory=list)
    capture_radius_m: float64 = 0.0
    height_band_edges_m: sequence[float64] = field(default_factory=list)
    grains_per_height_band: sequence[float64] = field(default_factory=list)


@final
@dataclasses.dataclass
class CraterPrediction_(IdlStruct, typename="lunar_dust_msgs::msg::dds_::CraterPrediction_"):
    """lunar_dust_msgs/CraterPrediction, from msg/msg/CraterPrediction.msg."""
    header: Header_ = field(default_factory=Header_)
    touchdown_velocity: Vector3_ = field(default_factory=Vector3_)
    attitude: Quaternion_ = field(default_factory=Quaternion_)
    source: uint8 = 0
    descent_instants: uint32 = 0
    cutoff_altitude_m: float64 = 0.0
    start_altitude_m: float64 = 0.0
    contact_time_s: float64 = 0.0
    blown_time_s: float64 = 0.0
    contact_speed_mps: float64 = 0.0
    crater_depth_m: float64 = 0.0
    crater_centre_depth_m: float64 = 0.0
    crater_radius_m: float64 = 0.0
    crater_depth_m_stddev: float64 = 0.0
    crater_radius_m_stddev: float64 = 0.0
    crater_reaches_edge: bool = False
    bed_width_m: float64 = 0.0
    grains_total: uint32 = 0
    grains_handed_off: uint32 = 0
    handoff_angle_median_deg: float64 = 0.0
    handoff_speed_median_mps: float64 = 0.0
    time_s: sequence[float64] = field(default_factory=list)
    nozzle_altitude_m: sequence[float64] = field(default_factory=list)
    crater_depth_series_m: sequence[float64] = field(default_factory=list)
    crater_radius_series_m: sequence[float64] = field(default_factory=list)
    grains_handed_off_series: sequence[uint32] = field(default_factory=list)
    ring_radius_m: sequence[float64] = field(default_factory=list)
    crater_profile_m: sequence[float64] = field(default_factory=list)
    peak_levitated_count_unblown: uint32 = 0
    max_height_m_unblown: float64 = 0.0
    cloud_top_at_peak_m_unblown: float64 = 0.0
    wall_time_s: float64 = 0.0


TOPIC_VELOCITY = "rt/lander/velocity"
TOPIC_ATTITUDE = "rt/lander/attitude"
TOPIC_PREDICTION = "rt/dust/prediction"
TOPIC_HISTOGRAM = "rt/dust/height_histogram"
TOPIC_STATUS = "rt/dust/status"
TOPIC_DIAGNOSTICS = "rt/diagnostics"
TOPIC_ALTITUDE = "rt/lander/altitude"
TOPIC_THRUST = "rt/lander/thrust"
TOPIC_PLUME = "rt/dust/plume"

# Writers emit XCDR1 only (what ROS 2 sends and expects). Readers accept XCDR1 and XCDR2.
XCDR1_ONLY = Policy.DataRepresentation(use_cdrv0_representation=True)
XCDR1_OR_2 = Policy.DataRepresentation(
    use_cdrv0_representation=True, use_xcdrv2_representation=True
)


def _durability(name: str):
    return {
        "volatile": Policy.Durability.Volatile,
        "transient_local": Policy.Durability.TransientLocal,
    }[name]


def input_qos(durability: str = "volatile") -> Qos:
    """QoS of the lander inputs: reliable, volatile, keep last 10 (XCDR1)."""
    return Qos(
        Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100)),
        _durability(durability),
        Policy.History.KeepLast(10),
        XCDR1_ONLY,
    )


def output_reader_qos(durability: str = "transient_local") -> Qos:
    """QoS of the readers of the node's outputs: reliable, transient local, keep last 1."""
    return Qos(
        Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100)),
        _durability(durability),
        Policy.History.KeepLast(1),
        XCDR1_OR_2,
    )


def status_reader_qos() -> Qos:
    """QoS of the status reader: reliable, volatile, keep last 10 (as the node offers)."""
    return Qos(
        Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100)),
        Policy.Durability.Volatile,
        Policy.History.KeepLast(10),
        XCDR1_OR_2,
    )


def to_jsonable(obj: Any) -> Any:
    """Dataclass -> dict (nested), lists kept, non-finite floats -> None (strict JSON)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_jsonable(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, (bytes, bytearray)):
        return list(obj)
    return obj


# With --sim-time-s T0 the peer plays a simulated clock (as `ros2 bag play --clock` does): it
# publishes rosgraph_msgs/Clock on /clock, T0 plus the wall time since it started, and stamps
# its inputs with that time.
SIM_T0_NS = None
SIM_START_NS = time.time_ns()


def stamp_now() -> Time_:
    ns = time.time_ns()
    if SIM_T0_NS is not None:
        ns = SIM_T0_NS + (ns - SIM_START_NS)
    return Time_(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def parse_args(argv: List[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--domain", type=int, default=0)
    p.add_argument("--velocity-topic", default="/lander/velocity",
                   help="ROS name the velocity is published on")
    p.add_argument("--attitude-topic", default="/lander/attitude",
                   help="ROS name the attitude is published on")
    p.add_argument("--service", default=None,
                   help="call this ~/predict service (its full name) instead of publishing inputs")
    p.add_argument("--requests", default="[]", help="the service requests, a JSON list")
    p.add_argument("--sim-time-s", type=float, default=None,
                   help="play a simulated clock on /clock from this time (s since the epoch)")
    p.add_argument("--dust-ns", default="",
                   help="namespace of the node's dust/* outputs (e.g. /lander_a)")
    p.add_argument("--vx", type=float, default=0.0)
    p.add_argument("--vy", type=float, default=0.0)
    p.add_argument("--vz", type=float, default=-2.0)
    p.add_argument("--qw", type=float, default=1.0)
    p.add_argument("--qx", type=float, default=0.0)
    p.add_argument("--qy", type=float, default=0.0)
    p.add_argument("--qz", type=float, default=0.0)
    p.add_argument("--count", type=int, default=5, help="how many times to publish the inputs")
    p.add_argument("--min-predictions", type=int, default=1,
                   help="after publishing, wait (until --wait-s) for this many predictions")
    p.add_argument("--ramp-vz-mps-per-s", type=float, default=0.0,
                   help="change vz by this much per second of publishing (a descent that speeds up)")
    p.add_argument("--period-s", type=float, default=0.2, help="seconds between publications")
    p.add_argument(
        "--wait-s",
        type=float,
        default=30.0,
        help="overall deadline, counted from the first publication",
    )
    p.add_argument(
        "--bad",
        choices=["nan", "up", "zeroquat"],
        default=None,
        help="nan: linear.z = NaN; up: linear.z = +|vz| (+2 if vz is 0); zeroquat: q = (0,0,0,0)",
    )
    p.add_argument(
        "--match-timeout-s",
        type=float,
        default=5.0,
        help="how long to wait for the node's readers to match the writers before publishing "
        "(volatile samples written before matching are lost); publishing starts anyway after it",
    )
    p.add_argument(
        "--wait-ready-s",
        type=float,
        default=0.0,
        help="first wait (at most this long) for the node's diagnostics to report its predictor "
        "OK (bed loaded), so that no input arrives while it loads (default: do not wait)",
    )
    p.add_argument(
        "--frame-id", default="surface", help="header.frame_id of the inputs (default surface)"
    )
    p.add_argument(
        "--reader-durability",
        choices=["transient_local", "volatile"],
        default="transient_local",
        help="durability of the prediction/histogram readers (default transient_local)",
    )
    p.add_argument(
        "--writer-durability",
        choices=["volatile", "transient_local"],
        default="volatile",
        help="durability of the velocity/attitude writers (default volatile)",
    )
    return p.parse_args(argv)


# The ~/predict service (lunar_dust_msgs/srv/Predict) as an rmw_cyclonedds client calls it:
# requests on rq/<name>Request, replies on rr/<name>Reply, each payload led by rmw_cyclonedds's
# 16-byte request header (the client GUID's second half, the sequence number), which the server
# echoes so the client can pair a reply with its request.
@final
@dataclasses.dataclass
class Predict_Request_(IdlStruct, typename="lunar_dust_msgs::srv::dds_::Predict_Request_"):
    client_guid_half: uint64 = 0
    sequence_high: int32 = 0
    sequence_low: uint32 = 0
    touchdown_velocity: Vector3_ = field(default_factory=Vector3_)
    attitude: Quaternion_ = field(default_factory=Quaternion_)
    use_dem: bool = False


@final
@dataclasses.dataclass
class Predict_Response_(IdlStruct, typename="lunar_dust_msgs::srv::dds_::Predict_Response_"):
    client_guid_half: uint64 = 0
    sequence_high: int32 = 0
    sequence_low: uint32 = 0
    accepted: bool = False
    message: str = ""
    prediction: DustPrediction_ = field(default_factory=DustPrediction_)


def call_service(args: argparse.Namespace) -> int:
    """Sends each request of --requests (a JSON list of {vx, vy, vz, qw, qx, qy, qz, use_dem})
    to the service --service, in turn, and prints {"replies": [...]} (each with the sequence
    number it answered and the wall time it took)."""
    dp = DomainParticipant(args.domain)
    pub, sub = Publisher(dp), Subscriber(dp)
    qos = Qos(Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100)),
              Policy.Durability.Volatile, Policy.History.KeepLast(10), XCDR1_ONLY)
    rqos = Qos(Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100)),
               Policy.Durability.Volatile, Policy.History.KeepLast(10), XCDR1_OR_2)
    w = DataWriter(pub, Topic(dp, "rq" + args.service + "Request", Predict_Request_), qos=qos)
    r = DataReader(sub, Topic(dp, "rr" + args.service + "Reply", Predict_Response_), qos=rqos)
    deadline = time.monotonic() + args.match_timeout_s
    while (w.get_publication_matched_status().current_count == 0
           or r.get_subscription_matched_status().current_count == 0):
        if time.monotonic() > deadline:
            log("service not matched")
            sys.stdout.write(json.dumps({"replies": [], "matched": False}) + "\n")
            return 3
        time.sleep(0.02)
    replies = []
    guid = 0x1122334455667788
    for seq, q in enumerate(json.loads(args.requests), start=1):
        req = Predict_Request_(
            client_guid_half=guid, sequence_high=0, sequence_low=seq,
            touchdown_velocity=Vector3_(q.get("vx", 0.0), q.get("vy", 0.0), q.get("vz", -2.0)),
            attitude=Quaternion_(q.get("qx", 0.0), q.get("qy", 0.0), q.get("qz", 0.0), q.get("qw", 1.0)),
            use_dem=bool(q.get("use_dem", False)),
        )
        t0 = time.time()
        w.write(req)
        end = time.monotonic() + args.wait_s
        got = None
        while got is None and time.monotonic() < end:
            for s in r.take(N=16):
                if isinstance(s, InvalidSample):
                    continue
                if s.client_guid_half == guid and s.sequence_low == seq:
                    got = s
            time.sleep(0.01)
        if got is None:
            log(f"no reply to request {seq}")
            break
        d = to_jsonable(got)
        d["wall_s"] = time.time() - t0
        replies.append(d)
        log(f"reply {seq}: accepted={got.accepted} message={got.message!r}")
    sys.stdout.write(json.dumps({"replies": replies, "matched": True}, allow_nan=False) + "\n")
    sys.stdout.flush()
    return 0


def main(argv: List[str]) -> int:
    args = parse_args(argv)
    if args.service:
        return call_service(args)
    global SIM_T0_NS
    if args.sim_time_s is not None:
        SIM_T0_NS = int(args.sim_time_s * 1e9)

    vx, vy, vz = args.vx, args.vy, args.vz
    qx, qy, qz, qw = args.qx, args.qy, args.qz, args.qw
    if args.bad == "nan":
        vz = float("nan")
    elif args.bad == "up":
        vz = abs(vz) if vz != 0.0 else 2.0
    elif args.bad == "zeroquat":
        qx = qy = qz = qw = 0.0

    log(f"CYCLONEDDS_URI={os.environ.get('CYCLONEDDS_URI')}")
    log(f"domain {args.domain}; v=({vx}, {vy}, {vz}) q(xyzw)=({qx}, {qy}, {qz}, {qw}); bad={args.bad}")

    dp = DomainParticipant(args.domain)
    pub = Publisher(dp)
    sub = Subscriber(dp)

    t_vel = Topic(dp, "rt" + args.velocity_topic, TwistStamped_)
    t_att = Topic(dp, "rt" + args.attitude_topic, QuaternionStamped_)
    t_pred = Topic(dp, "rt" + args.dust_ns + TOPIC_PREDICTION[2:], DustPrediction_)
    t_hist = Topic(dp, "rt" + args.dust_ns + TOPIC_HISTOGRAM[2:], HeightHistogram_)
    t_status = Topic(dp, "rt" + args.dust_ns + TOPIC_STATUS[2:], PredictorStatus_)

    w_vel = DataWriter(pub, t_vel, qos=input_qos(args.writer_durability))
    w_att = DataWriter(pub, t_att, qos=input_qos(args.writer_durability))
    w_clock = None
    if args.sim_time_s is not None:
        # rclcpp's ClockQoS: best effort, keep last 1.
        w_clock = DataWriter(pub, Topic(dp, "rt/clock", Clock_), qos=Qos(
            Policy.Reliability.BestEffort, Policy.History.KeepLast(1), XCDR1_ONLY))
    r_pred = DataReader(sub, t_pred, qos=output_reader_qos(args.reader_durability))
    r_hist = DataReader(sub, t_hist, qos=output_reader_qos(args.reader_durability))
    t_markers = Topic(dp, "rt" + args.dust_ns + "/dust/markers", MarkerArray_)
    r_markers = DataReader(sub, t_markers, qos=output_reader_qos(args.reader_durability))
    markers = []
    t_tf = Topic(dp, "rt/tf_static", TFMessage_)
    r_tf = DataReader(sub, t_tf, qos=output_reader_qos("transient_local"))
    tf_static = []
    r_status = DataReader(sub, t_status, qos=status_reader_qos())

    predictions: List[Any] = []
    histograms: List[Any] = []
    statuses: List[Any] = []
    first_prediction_wall_s = None

    def poll() -> None:
        nonlocal first_prediction_wall_s
        for s in r_pred.take(N=64):
            if isinstance(s, InvalidSample):  # instance state change (e.g. writer gone), no data
                continue
            if first_prediction_wall_s is None:
                first_prediction_wall_s = time.time()
            d = to_jsonable(s)
            d["received_wall_s"] = time.time()
            predictions.append(d)
            log(f"prediction: status={s.status} message={s.message!r} "
                f"max_height_m={s.max_height_m} series={len(s.time_s)} snapshots={len(s.snapshots)}")
        for s in r_hist.take(N=64):
            if isinstance(s, InvalidSample):
                continue
            histograms.append(to_jsonable(s))
            log(f"histogram: time_s={s.time_s} bins={len(s.counts)}")
        for s in r_markers.take(N=64):
            if isinstance(s, InvalidSample):
                continue
            markers.append(to_jsonable(s))
        for s in r_tf.take(N=64):
            if isinstance(s, InvalidSample):
                continue
            tf_static.append(to_jsonable(s))
            log("tf_static: " + ", ".join(
                f"{t.header.frame_id} -> {t.child_frame_id}" for t in s.transforms))
        for s in r_status.take(N=64):
            if isinstance(s, InvalidSample):
                continue
            d = to_jsonable(s)
            d["received_wall_s"] = time.time()
            statuses.append(d)
            log(f"status: status={s.status} kind={s.kind!r} message={s.message!r}")

    if args.wait_ready_s > 0:
        t_diag = Topic(dp, TOPIC_DIAGNOSTICS, DiagnosticArray_)
        r_diag = DataReader(sub, t_diag, qos=status_reader_qos())
        t0 = time.monotonic()
        ready = False
        while not ready and time.monotonic() - t0 < args.wait_ready_s:
            for d in r_diag.take(N=16):
                if isinstance(d, InvalidSample):
                    continue
                ready |= any(s.name.endswith(": predictor") and s.level == 0 for s in d.status)
            time.sleep(0.05)
        log(f"node ready: {ready} after {time.monotonic() - t0:.2f} s")

    # Wait (bounded) until the node's input readers match, so the volatile samples are not lost.
    t0 = time.monotonic()
    while time.monotonic() - t0 < args.match_timeout_s:
        poll()
        nv = w_vel.get_publication_matched_status().current_count
        na = w_att.get_publication_matched_status().current_count
        if nv > 0 and na > 0:
            log(f"writers matched after {time.monotonic() - t0:.2f} s (velocity {nv}, attitude {na})")
            break
        time.sleep(0.02)
    else:
        log(f"warning: writers not matched after {args.match_timeout_s} s; publishing anyway")

    first_publish_wall_s = None
    published = 0
    next_pub = time.monotonic()
    # The deadline counts from the first publication (or from now, with --count 0).
    deadline = None if args.count > 0 else next_pub + args.wait_s
    while True:
        now = time.monotonic()
        if published < args.count and now >= next_pub:
            if w_clock is not None:
                w_clock.write(Clock_(clock=stamp_now()))
            header = Header_(stamp=stamp_now(), frame_id=args.frame_id)
            vz_now = vz + args.ramp_vz_mps_per_s * (published * args.period_s)
            w_vel.write(TwistStamped_(
                header=header,
                twist=Twist_(linear=Vector3_(vx, vy, vz_now), angular=Vector3_(0.0, 0.0, 0.0)),
            ))
            w_att.write(QuaternionStamped_(header=header, quaternion=Quaternion_(qx, qy, qz, qw)))
            if first_publish_wall_s is None:
                first_publish_wall_s = time.time()
                deadline = now + args.wait_s
            published += 1
            next_pub += args.period_s
            if published <= 10 or published % 500 == 0:
                log(f"published inputs #{published}")
        poll()
        if len(predictions) >= args.min_predictions and histograms and published >= args.count:
            break
        if deadline is not None and time.monotonic() >= deadline:
            if published < args.count:
                log(f"deadline reached after {published} of {args.count} publications")
            break
        time.sleep(0.01)
    poll()

    # Diagnostics for QoS / discovery trouble.
    for name, ent, inc in (
        ("velocity writer", w_vel, w_vel.get_offered_incompatible_qos_status()),
        ("attitude writer", w_att, w_att.get_offered_incompatible_qos_status()),
        ("prediction reader", r_pred, r_pred.get_requested_incompatible_qos_status()),
        ("histogram reader", r_hist, r_hist.get_requested_incompatible_qos_status()),
        ("status reader", r_status, r_status.get_requested_incompatible_qos_status()),
    ):
        if inc.total_count:
            log(f"{name}: INCOMPATIBLE QoS with {inc.total_count} remote endpoint(s), "
                f"last policy id {inc.last_policy_id}")
    log(f"matched: prediction writers {r_pred.get_subscription_matched_status().current_count}, "
        f"histogram writers {r_hist.get_subscription_matched_status().current_count}")
    log(f"received {len(predictions)} prediction(s), {len(histograms)} histogram(s), "
        f"{len(statuses)} status(es)")

    out = {
        "predictions": predictions,
        "histograms": histograms,
        "statuses": statuses,
        "markers": markers,
        "tf_static": tf_static,
        "first_publish_wall_s": first_publish_wall_s,
        "first_prediction_wall_s": first_prediction_wall_s,
    }
    sys.stdout.write(json.dumps(out, allow_nan=False) + "\n")
    sys.stdout.flush()
    return 0 if predictions else 3


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
