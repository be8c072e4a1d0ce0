#!/usr/bin/env python3
"""Reads a ROS 2 MCAP with third-party readers and prints what they see, as JSON.

Python `mcap` (the reference reader) with `mcap-ros2-support` decodes every message by the
bag's own schema text; nothing of lunar-dust is used. The Rust tests compare the output with
what they wrote.

usage: read_bag.py FILE.mcap [--stream]   (--stream: the non-seeking reader, for files with
no summary, e.g. after a kill -9)
"""
import json
import sys

from mcap.reader import NonSeekingReader, make_reader
from mcap.records import Chunk, Header
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory


def plain(v):
    """A decoded ROS message (or value) as JSON-able data (a NaN, which JSON lacks, as the
    string "NaN")."""
    if isinstance(v, float) and v != v:
        return "NaN"
    if isinstance(v, (list, tuple)):
        return [plain(x) for x in v]
    if isinstance(v, (bytes, bytearray)):
        return list(v)
    if hasattr(v, "__slots__"):
        return {k: plain(getattr(v, k)) for k in v.__slots__}
    return v


def main():
    path = sys.argv[1]
    stream = "--stream" in sys.argv
    out = {"topics": {}, "chunk_compression": [], "errors": []}
    with open(path, "rb") as f:
        compressions = set()
        try:
            for rec in StreamReader(f, skip_magic=False, emit_chunks=True).records:
                if isinstance(rec, Chunk):
                    compressions.add(rec.compression)
                elif isinstance(rec, Header):
                    out["profile"] = rec.profile
                    out["library"] = rec.library
        except Exception as e:  # a truncated file ends in an error after its chunks
            out["errors"].append(f"stream: {type(e).__name__}: {e}")
        out["chunk_compression"] = sorted(compressions)
        f.seek(0)
        if stream:
            reader = NonSeekingReader(f, decoder_factories=[DecoderFactory()])
        else:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
        if not stream:  # a non-seeking reader allows one pass only
            summary = reader.get_summary()
            out["summary"] = summary is not None
            if summary is not None:
                out["statistics_message_count"] = summary.statistics.message_count
                out["channels"] = {
                    c.topic: {
                        "schema": summary.schemas[c.schema_id].name,
                        "schema_encoding": summary.schemas[c.schema_id].encoding,
                        "message_encoding": c.message_encoding,
                        "metadata": dict(c.metadata),
                    }
                    for c in summary.channels.values()
                }
            out["metadata"] = [
                {"name": m.name, "metadata": dict(m.metadata)} for m in reader.iter_metadata()
            ]
        try:
            # File order (log-time order would hold every message back until the end, which a
            # cut file never reaches).
            for schema, channel, message, decoded in reader.iter_decoded_messages(
                log_time_order=not stream
            ):
                t = out["topics"].setdefault(
                    channel.topic, {"schema": schema.name, "count": 0, "messages": []}
                )
                t["count"] += 1
                t["messages"].append(
                    {
                        "log_time": message.log_time,
                        "publish_time": message.publish_time,
                        "value": plain(decoded),
                    }
                )
        except Exception as e:
            out["errors"].append(f"decode: {type(e).__name__}: {e}")
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main()
