#!/usr/bin/env python3
"""Self-test stand-in for the Rust dust node, to prove peer.py discovers, matches and decodes.

Subscribes to `rt/lander/velocity` and `rt/lander/attitude` (reliable, volatile, keep last 10),
and once it has one of each publishes one made-up DustPrediction_ (echoing the received
velocity and attitude, with the newest input stamp) on `rt/dust/prediction` and one
HeightHistogram_ on `rt/dust/height_histogram`, both reliable + transient local + keep last 1,
XCDR1. Then it keeps the writers alive for --linger-s seconds (transient local data is served
by a live writer only) and exits. Prints one JSON line with what it received; logs to stderr.

    python3 fake_node.py --domain N [--wait-s 30] [--linger-s 5]

Exit code 0 if it received both inputs and published, 3 if not.
"""

import argparse
import json
import os
import sys
import time

sys.dont_write_bytecode = True  # no __pycache__ from importing peer.py
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import peer  # noqa: E402  (sets CYCLONEDDS_URI default, defines the types)
from peer import (  # noqa: E402
    DustPrediction_,
    Header_,
    HeightHistogram_,
    Quaternion_,
    QuaternionStamped_,
    TwistStamped_,
    Vector3_,
)
from cyclonedds.core import Policy, Qos  # noqa: E402
from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.internal import InvalidSample  # noqa: E402
from cyclonedds.pub import DataWriter, Publisher  # noqa: E402
from cyclonedds.sub import DataReader, Subscriber  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402
from cyclonedds.util import duration  # noqa: E402


def log(*a):
    print("[fake_node]", *a, file=sys.stderr, flush=True)


def main(argv):
    p = argparse.ArgumentParser()
    p.add_argument("--domain", type=int, default=0)
    p.add_argument("--wait-s", type=float, default=30.0)
    p.add_argument("--linger-s", type=float, default=5.0)
    args = p.parse_args(argv)

    dp = DomainParticipant(args.domain)
    sub, pub = Subscriber(dp), Publisher(dp)
    in_qos = Qos(
        Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100)),
        Policy.Durability.Volatile,
        Policy.History.KeepLast(10),
        peer.XCDR1_OR_2,
    )
    out_qos = Qos(
        Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100)),
        Policy.Durability.TransientLocal,
        Policy.History.KeepLast(1),
        peer.XCDR1_ONLY,
    )
    r_vel = DataReader(sub, Topic(dp, peer.TOPIC_VELOCITY, TwistStamped_), qos=in_qos)
    r_att = DataReader(sub, Topic(dp, peer.TOPIC_ATTITUDE, QuaternionStamped_), qos=in_qos)
    w_pred = DataWriter(pub, Topic(dp, peer.TOPIC_PREDICTION, DustPrediction_), qos=out_qos)
    w_hist = DataWriter(pub, Topic(dp, peer.TOPIC_HISTOGRAM, HeightHistogram_), qos=out_qos)

    vel = att = None
    n_vel = n_att = 0
    t_end = time.monotonic() + args.wait_s
    while time.monotonic() < t_end and (vel is None or att is None):
        for s in r_vel.take(N=64):
            if isinstance(s, InvalidSample):
                continue
            vel, n_vel = s, n_vel + 1
        for s in r_att.take(N=64):
            if isinstance(s, InvalidSample):
                continue
            att, n_att = s, n_att + 1
        time.sleep(0.01)
    if vel is None or att is None:
        log(f"no inputs within {args.wait_s} s (velocity {n_vel}, attitude {n_att})")
        print(json.dumps({"velocity": None, "attitude": None}))
        return 3
    log(f"got velocity {vel}")
    log(f"got attitude {att}")

    newest = max((vel.header.stamp.sec, vel.header.stamp.nanosec),
                 (att.header.stamp.sec, att.header.stamp.nanosec))
    hist = HeightHistogram_(time_s=0.25, bin_edges_m=[0.0, 0.01, 0.02, 0.05], counts=[120, 30, 4])
    pred = DustPrediction_(
        header=Header_(stamp=peer.Time_(sec=newest[0], nanosec=newest[1]), frame_id="surface"),
        touchdown_velocity=Vector3_(vel.twist.linear.x, vel.twist.linear.y, vel.twist.linear.z),
        attitude=Quaternion_(att.quaternion.x, att.quaternion.y, att.quaternion.z, att.quaternion.w),
        status=peer.STATUS_OK,
        message="fake node",
        max_height_m=0.042,
        max_height_time_s=0.31,
        peak_levitated_count=154,
        peak_time_s=0.25,
        scale_height_m=0.0075,
        time_s=[0.0, 0.25, 0.5],
        levitated_count=[0, 154, 90],
        max_height_series_m=[0.0, 0.03, 0.042],
        mean_vz_mps=[0.0, 0.12, -0.05],
        snapshots=[hist],
    )
    w_hist.write(hist)
    w_pred.write(pred)
    log("published prediction and histogram; lingering")
    time.sleep(args.linger_s)
    print(json.dumps({"velocity_count": n_vel, "attitude_count": n_att,
                      "velocity": peer.to_jsonable(vel), "attitude": peer.to_jsonable(att)}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
