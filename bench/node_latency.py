#!/usr/bin/env python3
"""Node latency: from an input's stamp to the arrival of its atlas answer, through Cyclone DDS.

A Cyclone DDS peer (ROS 2 naming, XCDR1, as a ROS 2 node on rmw_cyclonedds) publishes the
lander's attitude and velocity at --rate-hz for --seconds, the velocity's speed sweeping between
--speed-from and --speed-to (so that the touchdown keeps changing), each message stamped with
the wall clock when it is sent. It reads /dust/prediction; an answer's header stamp is that of
the newest input it used, so its latency is its arrival time minus that stamp: input to
publication plus one DDS hop each way, an upper bound of the node's own latency.

With --thrust-n F it also publishes the altitude (descending from --altitude-from-m to
--altitude-to-m and back over --sweep-s) and the engine's thrust F in the body frame, and
times the answers on /dust/plume the same way (the plume's steady state, its ejecta and its
onset altitude for that thrust and altitude).

Run it through bench/node_latency.sh, which starts the node and this peer in a loopback-only
network namespace. Prints one JSON object: the percentiles of the atlas answers' latency (ms),
counts of inputs and answers by source.
"""
import argparse
import json
import math
import os
import sys
import threading
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "interop"))
import peer  # noqa: E402  (sets CYCLONEDDS_URI to the loopback-only configuration)
from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.pub import DataWriter, Publisher  # noqa: E402
from cyclonedds.sub import DataReader, Subscriber  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402
from cyclonedds.util import duration  # noqa: E402


def percentile(xs, p):
    if not xs:
        return None
    xs = sorted(xs)
    k = min(len(xs) - 1, max(0, math.ceil(p / 100.0 * len(xs)) - 1))
    return xs[k]


def summary(xs):
    return {"p50": percentile(xs, 50), "p90": percentile(xs, 90), "p99": percentile(xs, 99),
            "max": max(xs) if xs else None}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--domain", type=int, default=0)
    ap.add_argument("--rate-hz", type=float, default=100.0)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--speed-from", type=float, default=1.2)
    ap.add_argument("--speed-to", type=float, default=2.8)
    ap.add_argument("--sweep-s", type=float, default=10.0, help="period of the speed sweep, s")
    ap.add_argument("--warmup-s", type=float, default=3.0, help="discovery time before timing")
    ap.add_argument("--thrust-n", type=float, default=None, help="also publish this thrust, N")
    ap.add_argument("--altitude-from-m", type=float, default=12.0)
    ap.add_argument("--altitude-to-m", type=float, default=1.0)
    a = ap.parse_args()

    dp = DomainParticipant(a.domain)
    pub, sub = Publisher(dp), Subscriber(dp)
    w_vel = DataWriter(pub, Topic(dp, peer.TOPIC_VELOCITY, peer.TwistStamped_), qos=peer.input_qos())
    w_att = DataWriter(pub, Topic(dp, peer.TOPIC_ATTITUDE, peer.QuaternionStamped_), qos=peer.input_qos())
    r_pred = DataReader(sub, Topic(dp, peer.TOPIC_PREDICTION, peer.DustPrediction_),
                        qos=peer.output_reader_qos("volatile"))
    plume = a.thrust_n is not None
    if plume:
        w_alt = DataWriter(pub, Topic(dp, peer.TOPIC_ALTITUDE, peer.Range_), qos=peer.input_qos())
        w_thrust = DataWriter(pub, Topic(dp, peer.TOPIC_THRUST, peer.WrenchStamped_),
                              qos=peer.input_qos())
        r_plume = DataReader(sub, Topic(dp, peer.TOPIC_PLUME, peer.PlumePrediction_),
                             qos=peer.output_reader_qos("volatile"))
    plume_latencies, plume_states = [], {}
    latencies, by_source, statuses = [], {}, {}
    stop = threading.Event()
    t_start = [None]

    def read():
        while not stop.is_set():
            for s in r_pred.take_iter(timeout=duration(milliseconds=200)):
                now = time.time()
                if isinstance(s, peer.InvalidSample):
                    continue
                statuses[s.status] = statuses.get(s.status, 0) + 1
                if s.status != peer.STATUS_OK:
                    continue
                by_source[s.source] = by_source.get(s.source, 0) + 1
                stamp = s.header.stamp.sec + 1e-9 * s.header.stamp.nanosec
                if s.source == peer.SOURCE_ATLAS and t_start[0] is not None and stamp >= t_start[0]:
                    latencies.append(1e3 * (now - stamp))
                if stop.is_set():
                    break

    def read_plume():
        while not stop.is_set():
            for s in r_plume.take_iter(timeout=duration(milliseconds=200)):
                now = time.time()
                if isinstance(s, peer.InvalidSample):
                    continue
                plume_states[s.state] = plume_states.get(s.state, 0) + 1
                stamp = s.header.stamp.sec + 1e-9 * s.header.stamp.nanosec
                if t_start[0] is not None and stamp >= t_start[0]:
                    plume_latencies.append(1e3 * (now - stamp))
                if stop.is_set():
                    break

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    if plume:
        plume_reader = threading.Thread(target=read_plume, daemon=True)
        plume_reader.start()
    period = 1.0 / a.rate_hz
    sent = 0
    t0 = time.time()
    next_t = t0
    while True:
        now = time.time()
        if now - t0 > a.warmup_s + a.seconds:
            break
        if t_start[0] is None and now - t0 >= a.warmup_s:
            t_start[0] = now
        phase = ((now - t0) % a.sweep_s) / a.sweep_s
        tri = 2 * phase if phase < 0.5 else 2 - 2 * phase
        speed = a.speed_from + (a.speed_to - a.speed_from) * tri
        st = peer.stamp_now()
        hdr = peer.Header_(stamp=st, frame_id="surface")
        w_att.write(peer.QuaternionStamped_(header=hdr, quaternion=peer.Quaternion_(0.0, 0.0, 0.0, 1.0)))
        w_vel.write(peer.TwistStamped_(header=hdr, twist=peer.Twist_(
            linear=peer.Vector3_(0.0, 0.0, -speed), angular=peer.Vector3_(0.0, 0.0, 0.0))))
        if plume:
            h = a.altitude_from_m + (a.altitude_to_m - a.altitude_from_m) * tri
            w_alt.write(peer.Range_(header=hdr, range=h))
            w_thrust.write(peer.WrenchStamped_(
                header=peer.Header_(stamp=st, frame_id="base_link"),
                wrench=peer.Wrench_(force=peer.Vector3_(0.0, 0.0, a.thrust_n))))
        if t_start[0] is not None:
            sent += 1
        next_t += period
        delay = next_t - time.time()
        if delay > 0:
            time.sleep(delay)
    time.sleep(1.0)
    stop.set()
    reader.join(timeout=2.0)
    out = {
        "rate_hz": a.rate_hz,
        "seconds": a.seconds,
        "inputs_sent": sent,
        "atlas_answers_timed": len(latencies),
        "answers_by_source": {("atlas" if k == peer.SOURCE_ATLAS else "dem"): v for k, v in by_source.items()},
        "messages_by_status": {str(k): v for k, v in statuses.items()},
        "latency_ms": summary(latencies),
    }
    if plume:
        out["plume_answers_timed"] = len(plume_latencies)
        out["plume_answers_by_state"] = {str(k): v for k, v in plume_states.items()}
        out["plume_latency_ms"] = summary(plume_latencies)
    print(json.dumps(out))
    return 0 if latencies and (plume_latencies or not plume) else 3


if __name__ == "__main__":
    sys.exit(main())
