"""Decodes a `taxel sim record` MCAP with the MCAP project's own Python reader and ROS 2 decoder
(mcap, mcap-ros2-support) and compares every message, field by field, with the topic tables that
`taxel ingest` wrote. Prints JSON: per topic the messages each side has and the mismatches.

usage: compare_sim_recording.py RECORDING.mcap TOPICS_DIR
"""
import json
import math
import sys
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def plain(value):
    """A decoded ROS 2 message as nested dicts and lists."""
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if hasattr(value, "__slots__"):
        return {k: plain(getattr(value, k)) for k in value.__slots__}
    return value


def same(a, b, path, out):
    if isinstance(a, dict):
        for k in a:
            same(a[k], b.get(k) if isinstance(b, dict) else None, f"{path}.{k}", out)
    elif isinstance(a, list):
        if not isinstance(b, list) or len(a) != len(b):
            out.append(f"{path}: {a!r} vs {b!r}")
            return
        for i, (x, y) in enumerate(zip(a, b)):
            same(x, y, f"{path}[{i}]", out)
    elif isinstance(a, float):
        if not (isinstance(b, float) and (a == b or (math.isnan(a) and math.isnan(b)))):
            out.append(f"{path}: {a!r} vs {b!r}")
    elif a != b:
        out.append(f"{path}: {a!r} vs {b!r}")


def integer_times(t):
    """The type with every timestamp as int64 nanoseconds (Python datetimes stop at µs)."""
    if pa.types.is_timestamp(t):
        return pa.int64()
    if pa.types.is_struct(t):
        return pa.struct([pa.field(f.name, integer_times(f.type), f.nullable) for f in t])
    if pa.types.is_list(t):
        return pa.list_(pa.field(t.value_field.name, integer_times(t.value_type), t.value_field.nullable))
    return t


def stamp_ns(t):
    return t["sec"] * 1_000_000_000 + t["nanosec"]


def main(recording, topics_dir):
    decoded = {}
    with open(recording, "rb") as f:
        for schema, channel, message, ros in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            decoded.setdefault(channel.topic, []).append((message.log_time, plain(ros)))
    report = {}
    for topic, messages in decoded.items():
        table = pq.read_table(Path(topics_dir) / "topics" / (topic.lstrip("/").replace("/", ".") + ".parquet"))
        table = table.cast(pa.schema([pa.field(f.name, integer_times(f.type), f.nullable) for f in table.schema]))
        rows = table.to_pylist()
        mismatches = []
        for i, ((log_time, want), row) in enumerate(zip(messages, rows)):
            got_time = row.pop("log_time")
            row.pop("publish_time", None)
            if got_time != log_time:
                mismatches.append(f"{topic}[{i}].log_time")
            # taxel writes builtin_interfaces/Time as a timestamp column.
            if "header" in want:
                stamp = row["header"]["stamp"]
                if stamp != stamp_ns(want["header"]["stamp"]):
                    mismatches.append(f"{topic}[{i}].header.stamp")
                want["header"].pop("stamp")
                row["header"].pop("stamp")
            same(want, row, f"{topic}[{i}]", mismatches)
        report[topic] = {"mcap": len(messages), "table": len(rows), "mismatches": mismatches[:5], "mismatch_count": len(mismatches)}
    print(json.dumps(report))


if __name__ == "__main__":
    main(*sys.argv[1:])
