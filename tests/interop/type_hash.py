#!/usr/bin/env python3
"""Prints REP 2011 type hashes (RIHS01) computed by rosbags, as JSON {type: hash}.

  type_hash.py TYPE...   e.g. geometry_msgs/msg/TwistStamped lunar_dust_msgs/msg/DustPrediction

Standard types come from rosbags' ROS 2 Jazzy type store; lunar_dust_msgs types are parsed
from msg/msg/*.msg (this repository's interface package).
"""
import json
import os
import sys

from rosbags.typesys import Stores, get_types_from_msg, get_typestore

HERE = os.path.dirname(os.path.abspath(__file__))
MSG_DIR = os.path.join(HERE, "..", "..", "msg", "msg")

ts = get_typestore(Stores.ROS2_JAZZY)
ours = {}
for name in sorted(os.listdir(MSG_DIR)):
    if name.endswith(".msg"):
        with open(os.path.join(MSG_DIR, name)) as f:
            ours.update(get_types_from_msg(f.read(), f"lunar_dust_msgs/msg/{name[:-4]}"))
ts.register(ours)
json.dump({t: ts.hash_rihs01(t) for t in sys.argv[1:]}, sys.stdout)
