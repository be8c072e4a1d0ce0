#!/usr/bin/env python3
"""Reads a rosbag2 bag directory (metadata.yaml beside its .mcap) with rosbags' rosbag2 Reader
and prints what it sees, as JSON: the metadata (start, duration, counts, distribution), each
connection (topic, type, count, type hash, offered QoS) and the messages it reads per topic.
Nothing of lunar-dust is used; the Rust tests compare the output with what they wrote.

usage: read_bag_dir.py DIR

A bag rosbags cannot open prints {"error": "..."} (exit status 0), so that a test can check
the reason.
"""
import json
import sys

from rosbags.rosbag2 import Reader


def main():
    path = sys.argv[1]
    try:
        with Reader(path) as r:
            out = {
                "start_time": r.start_time,
                "end_time": r.end_time,
                "duration": r.duration,
                "message_count": r.message_count,
                "ros_distro": r.ros_distro,
                "compression_mode": r.compression_mode,
                "files": [f["path"] for f in r.storage.files] if hasattr(r.storage, "files") else [],
                "connections": [
                    {
                        "topic": c.topic,
                        "msgtype": c.msgtype,
                        "msgcount": c.msgcount,
                        "digest": c.digest,
                        "serialization_format": c.ext.serialization_format,
                        "qos": [
                            {
                                "history": q.history.name.lower(),
                                "depth": q.depth,
                                "reliability": q.reliability.name.lower(),
                                "durability": q.durability.name.lower(),
                            }
                            for q in c.ext.offered_qos_profiles
                        ],
                    }
                    for c in r.connections
                ],
                "read": {},
            }
            for conn, _timestamp, _data in r.messages():
                out["read"][conn.topic] = out["read"].get(conn.topic, 0) + 1
    except Exception as e:  # reported, not raised: the test checks the reason
        out = {"error": f"{type(e).__name__}: {e}"}
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main()
