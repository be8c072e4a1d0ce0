#!/usr/bin/env python3
"""Plays a recorded descent to the node as `ros2 bag play --clock` does, from Cyclone DDS.

Reads the bag with Foxglove's MCAP reader and ROS 2 decoder (`mcap`, `mcap-ros2-support`),
and publishes, at the bag's pace, its velocity, attitude, altitude and thrust messages (ROS 2
naming, XCDR1, reliable, volatile, keep last 10) and the bag's time on `/clock`
(rosgraph_msgs/Clock, best effort, keep last 1, as rclcpp's ClockQoS): at each instant of
the bag, 10 ms before its messages, so the node's clock reads the log time when they arrive;
after the last message every 10 ms for --tail-s (a due prediction then starts, as in the
replay). Collects the node's DustPrediction, PredictorStatus and PlumePrediction.

Usage (inside a loopback-only network namespace):

    python3 play_bag.py --domain N --bag BAG.mcap [--tail-s 2] [--wait-ready-s 60]

Stdout: one JSON line {"predictions": [...], "statuses": [...], "plumes": [...], "played": n}.
"""

import argparse
import json
import os
import sys
import time
from typing import Any, List

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import peer  # noqa: E402  (sets CYCLONEDDS_URI before any participant)
from peer import (  # noqa: E402
    Clock_, DataReader, DataWriter, DiagnosticArray_, DomainParticipant, Header_,
    CraterPrediction_, InvalidSample, PlumePrediction_, Policy, Publisher, Qos, Quaternion_, QuaternionStamped_,
    Range_, Subscriber, Time_, Topic, Twist_, TwistStamped_, Vector3_, Wrench_, WrenchStamped_,
    XCDR1_ONLY, DustPrediction_, PredictorStatus_, input_qos, log, output_reader_qos,
    status_reader_qos, to_jsonable,
)

from mcap.reader import make_reader  # noqa: E402
from mcap_ros2.decoder import DecoderFactory  # noqa: E402


def header(h: Any) -> Header_:
    return Header_(stamp=Time_(sec=h.stamp.sec, nanosec=h.stamp.nanosec), frame_id=h.frame_id)


def convert(schema: str, m: Any):
    if schema == "geometry_msgs/msg/TwistStamped":
        l, a = m.twist.linear, m.twist.angular
        return TwistStamped_(header=header(m.header), twist=Twist_(
            linear=Vector3_(l.x, l.y, l.z), angular=Vector3_(a.x, a.y, a.z)))
    if schema == "geometry_msgs/msg/QuaternionStamped":
        q = m.quaternion
        return QuaternionStamped_(header=header(m.header), quaternion=Quaternion_(q.x, q.y, q.z, q.w))
    if schema == "sensor_msgs/msg/Range":
        return Range_(header=header(m.header), radiation_type=m.radiation_type,
                      field_of_view=m.field_of_view, min_range=m.min_range,
                      max_range=m.max_range, range=m.range,
                      variance=getattr(m, "variance", 0.0))
    if schema == "geometry_msgs/msg/WrenchStamped":
        f, t = m.wrench.force, m.wrench.torque
        return WrenchStamped_(header=header(m.header), wrench=Wrench_(
            force=Vector3_(f.x, f.y, f.z), torque=Vector3_(t.x, t.y, t.z)))
    return None


def clock(ns: int) -> Clock_:
    return Clock_(clock=Time_(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000))


def main(argv: List[str]) -> int:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--domain", type=int, default=0)
    p.add_argument("--bag", required=True)
    p.add_argument("--tail-s", type=float, default=2.0)
    p.add_argument("--tick-s", type=float, default=0.01)
    p.add_argument("--settle-s", type=float, default=0.01,
                   help="pause between an instant's /clock and its messages, s")
    p.add_argument("--wait-ready-s", type=float, default=60.0)
    args = p.parse_args(argv)

    messages = []
    with open(args.bag, "rb") as f:
        for schema, channel, message, decoded in make_reader(
                f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            m = convert(schema.name, decoded)
            if m is not None:
                messages.append((message.log_time, channel.topic, m))
    messages.sort(key=lambda x: x[0])
    topics = sorted({t for _, t, _ in messages})
    log(f"{len(messages)} messages on {topics}")

    dp = DomainParticipant(args.domain)
    pub, sub = Publisher(dp), Subscriber(dp)
    types = {"/lander/velocity": TwistStamped_, "/lander/attitude": QuaternionStamped_,
             "/lander/altitude": Range_, "/lander/thrust": WrenchStamped_}
    writers = {t: DataWriter(pub, Topic(dp, "rt" + t, types[t]), qos=input_qos()) for t in topics}
    w_clock = DataWriter(pub, Topic(dp, "rt/clock", Clock_), qos=Qos(
        Policy.Reliability.BestEffort, Policy.History.KeepLast(1), XCDR1_ONLY))
    r_pred = DataReader(sub, Topic(dp, "rt/dust/prediction", DustPrediction_),
                        qos=output_reader_qos("transient_local"))
    r_status = DataReader(sub, Topic(dp, "rt/dust/status", PredictorStatus_),
                          qos=status_reader_qos())
    r_diag = DataReader(sub, Topic(dp, "rt/diagnostics", DiagnosticArray_),
                        qos=status_reader_qos())
    r_plume = DataReader(sub, Topic(dp, "rt/dust/plume", PlumePrediction_),
                         qos=output_reader_qos("transient_local"))
    r_crater = DataReader(sub, Topic(dp, "rt/dust/crater", CraterPrediction_),
                          qos=output_reader_qos("transient_local"))
    predictions: List[Any] = []
    statuses: List[Any] = []
    plumes: List[Any] = []
    craters: List[Any] = []

    def poll() -> None:
        for s in r_pred.take(N=64):
            if not isinstance(s, InvalidSample):
                predictions.append(to_jsonable(s))
        for s in r_status.take(N=64):
            if not isinstance(s, InvalidSample):
                statuses.append(to_jsonable(s))
        for s in r_plume.take(N=64):
            if not isinstance(s, InvalidSample):
                plumes.append(to_jsonable(s))
        for s in r_crater.take(N=64):
            if not isinstance(s, InvalidSample):
                craters.append(to_jsonable(s))

    # The node ready (its atlas loaded: the predictor's diagnostic OK) and every reader matched.
    t0 = time.monotonic()
    ready = False
    while time.monotonic() - t0 < args.wait_ready_s:
        for d in r_diag.take(N=16):
            if not isinstance(d, InvalidSample):
                ready |= any(s.name.endswith(": predictor") and s.level == 0 for s in d.status)
        matched = all(w.get_publication_matched_status().current_count > 0
                      for w in list(writers.values()) + [w_clock])
        if ready and matched:
            break
        time.sleep(0.05)
    log(f"node ready {ready}, readers matched after {time.monotonic() - t0:.2f} s")
    time.sleep(0.5)

    first_ns, last_ns = messages[0][0], messages[-1][0]
    start = time.monotonic()
    bag_now = lambda: first_ns + int((time.monotonic() - start) * 1e9)  # noqa: E731
    clock_ns = 0

    def tick_until(deadline_ns: int) -> None:
        """Ticks the clock every tick_s until the bag's time reaches deadline_ns (exclusive)."""
        nonlocal clock_ns
        while True:
            now = bag_now()
            if now >= deadline_ns:
                return
            t = max(clock_ns, min(now, deadline_ns - 1))
            if t > clock_ns:
                clock_ns = t
                w_clock.write(clock(t))
            poll()
            time.sleep(min(args.tick_s, max(0.0, (deadline_ns - now) / 1e9)))

    def wait_until(deadline_ns: int) -> None:
        while bag_now() < deadline_ns:
            poll()
            time.sleep(min(0.01, max(0.0, (deadline_ns - bag_now()) / 1e9)))

    # Each instant of the bag: its time on /clock, a pause (so the node reads it before the
    # inputs), then its messages in the bag's order.
    i = 0
    while i < len(messages):
        log_ns = messages[i][0]
        wait_until(log_ns)
        clock_ns = max(clock_ns, log_ns)
        w_clock.write(clock(clock_ns))
        time.sleep(args.settle_s)
        while i < len(messages) and messages[i][0] == log_ns:
            writers[messages[i][1]].write(messages[i][2])
            i += 1
    tick_until(last_ns + int(args.tail_s * 1e9))
    end = time.monotonic() + 1.0
    while time.monotonic() < end:
        poll()
        time.sleep(0.02)
    log(f"played {len(messages)} messages in {time.monotonic() - start:.2f} s; "
        f"{len(predictions)} predictions, {len(statuses)} statuses")
    sys.stdout.write(json.dumps({"predictions": predictions, "statuses": statuses,
                                 "plumes": plumes, "craters": craters,
                                 "played": len(messages)},
                                allow_nan=False) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
