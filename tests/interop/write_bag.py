#!/usr/bin/env python3
"""Writes a recorded descent with third-party writers, for the replay tests.

  write_bag.py mcap-ros2 FILE.mcap   Foxglove's mcap-ros2-support writer: one zstd-chunked file
  write_bag.py rosbags DIR           rosbags' rosbag2 writer (storage MCAP): a bag directory

Topics: /nav/velocity (geometry_msgs/msg/TwistStamped), /nav/attitude
(geometry_msgs/msg/QuaternionStamped) and /nav/status (std_msgs/msg/String, not an input), 20 Hz
for 2 s, a constant descent at vz = -2.0 m/s, level attitude, stamps from 1.8e9 s. The .msg
texts below are ROS 2's own, typed here independently of lunar-dust.
"""
import sys

T0_NS = 1_800_000_000 * 1_000_000_000
RATE_HZ = 20
N = 40
VZ = -2.0

TWIST_STAMPED = """std_msgs/Header header
Twist twist
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
================================================================================
MSG: geometry_msgs/Twist
Vector3  linear
Vector3  angular
================================================================================
MSG: geometry_msgs/Vector3
float64 x
float64 y
float64 z
"""

QUATERNION_STAMPED = """std_msgs/Header header
Quaternion quaternion
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
================================================================================
MSG: geometry_msgs/Quaternion
float64 x 0
float64 y 0
float64 z 0
float64 w 1
"""


def samples():
    for k in range(N):
        t = T0_NS + k * 1_000_000_000 // RATE_HZ
        stamp = {"sec": t // 1_000_000_000, "nanosec": t % 1_000_000_000}
        header = {"stamp": stamp, "frame_id": "surface"}
        vel = {"header": header, "twist": {"linear": {"x": 0.0, "y": 0.0, "z": VZ},
                                           "angular": {"x": 0.0, "y": 0.0, "z": 0.0}}}
        att = {"header": header, "quaternion": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}
        yield t, vel, att, {"data": f"sample {k}"}


def with_mcap_ros2(path):
    from mcap_ros2.writer import Writer

    with open(path, "wb") as f:
        w = Writer(f)
        s_vel = w.register_msgdef("geometry_msgs/msg/TwistStamped", TWIST_STAMPED)
        s_att = w.register_msgdef("geometry_msgs/msg/QuaternionStamped", QUATERNION_STAMPED)
        s_str = w.register_msgdef("std_msgs/msg/String", "string data\n")
        for t, vel, att, status in samples():
            w.write_message("/nav/attitude", s_att, att, log_time=t, publish_time=t)
            w.write_message("/nav/velocity", s_vel, vel, log_time=t, publish_time=t)
            w.write_message("/nav/status", s_str, status, log_time=t, publish_time=t)
        w.finish()


def with_rosbags(path):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    Time = ts.types["builtin_interfaces/msg/Time"]
    Header = ts.types["std_msgs/msg/Header"]
    Vector3 = ts.types["geometry_msgs/msg/Vector3"]
    Twist = ts.types["geometry_msgs/msg/Twist"]
    TwistStamped = ts.types["geometry_msgs/msg/TwistStamped"]
    Quaternion = ts.types["geometry_msgs/msg/Quaternion"]
    QuaternionStamped = ts.types["geometry_msgs/msg/QuaternionStamped"]
    String = ts.types["std_msgs/msg/String"]
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c_vel = w.add_connection("/nav/velocity", TwistStamped.__msgtype__, typestore=ts)
        c_att = w.add_connection("/nav/attitude", QuaternionStamped.__msgtype__, typestore=ts)
        c_str = w.add_connection("/nav/status", String.__msgtype__, typestore=ts)
        for t, vel, att, status in samples():
            h = Header(stamp=Time(**vel["header"]["stamp"]), frame_id="surface")
            lin = Vector3(**vel["twist"]["linear"])
            ang = Vector3(**vel["twist"]["angular"])
            v = TwistStamped(header=h, twist=Twist(linear=lin, angular=ang))
            q = QuaternionStamped(header=h, quaternion=Quaternion(**att["quaternion"]))
            w.write(c_att, t, ts.serialize_cdr(q, QuaternionStamped.__msgtype__))
            w.write(c_vel, t, ts.serialize_cdr(v, TwistStamped.__msgtype__))
            w.write(c_str, t, ts.serialize_cdr(String(data=status["data"]), String.__msgtype__))


if __name__ == "__main__":
    kind, out = sys.argv[1], sys.argv[2]
    {"mcap-ros2": with_mcap_ros2, "rosbags": with_rosbags}[kind](out)
