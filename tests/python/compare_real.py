"""Decodes a recording with readers independent of taxel and compares every message, field by
field and in order, with the topic tables `taxel ingest` wrote:

- ROS1 bags: rosbags (types from the bag's connection headers);
- MCAP files and rosbag2 bags with MCAP storage: the MCAP project's reader with mcap-ros2-support;
- sqlite3 `.db3` files: Python's sqlite3 with rosbags' CDR deserializer, types from the bag's
  message_definitions table (or rosbags' Humble type store where the bag has none; service
  events built from their `.srv` text as rosbag2 records them).

Tables taxel keeps as raw bytes are compared byte for byte with the stored message. Prints JSON:
per topic the messages each side has and the first mismatches.

usage: compare_real.py RECORDING TAXEL_OUT_DIR [--store-types]
  --store-types: decode .db3 messages with rosbags' own Humble types, not the bag's definitions
                 (for bags whose definitions are placeholders)
"""
import dataclasses
import json
import math
import sqlite3
import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq


def plain(value):
    """A decoded message (rosbags dataclass or mcap-ros2 object) as dicts, lists, numbers,
    bytes; times and durations as integer nanoseconds, uint8 arrays as bytes."""
    if dataclasses.is_dataclass(value):
        # Constants are annotated ClassVar as strings, which dataclasses does not recognise.
        fields = [f.name for f in dataclasses.fields(value) if not str(f.type).startswith("ClassVar")]
    else:
        fields = getattr(value, "__slots__", None)
    if fields is not None and not isinstance(value, (str, bytes)):
        d = {k: plain(getattr(value, k)) for k in fields if not k.startswith("__")}
        if set(d) in ({"sec", "nanosec"}, {"secs", "nsecs"}):
            s, n = (d["sec"], d["nanosec"]) if "sec" in d else (d["secs"], d["nsecs"])
            return s * 1_000_000_000 + n
        return d
    if isinstance(value, np.ndarray):
        return value.tobytes() if value.dtype == np.uint8 else value.tolist()
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, (bytearray, memoryview)):
        return bytes(value)
    return value


def empty(v):
    """A value made only of messages without fields: taxel gives it no column."""
    return v == {} or (isinstance(v, list) and all(empty(x) for x in v) and len(v) > 0) or v == []


def same(want, got, path, out):
    if len(out) >= 20:
        return
    if isinstance(want, dict):
        if not isinstance(got, dict):
            out.append(f"{path}: {want!r} vs {got!r}")
            return
        for k, v in want.items():
            if k not in got and empty(v):
                continue
            same(v, got.get(k), f"{path}.{k}", out)
    elif isinstance(want, list):
        if isinstance(got, (bytes, bytearray)):
            got = list(got)
        if not isinstance(got, list) or len(want) != len(got):
            out.append(f"{path}: {want!r} vs {got!r}")
            return
        for i, (x, y) in enumerate(zip(want, got)):
            same(x, y, f"{path}[{i}]", out)
    elif isinstance(want, float):
        if not (isinstance(got, float) and (want == got or (math.isnan(want) and math.isnan(got)))):
            out.append(f"{path}: {want!r} vs {got!r}")
    elif isinstance(want, bytes) and isinstance(got, list):
        if list(want) != got:
            out.append(f"{path}: {want!r} vs {got!r}")
    elif want != got:
        out.append(f"{path}: {want!r} vs {got!r}")


def integer_times(t):
    """The type with every timestamp and duration as int64 nanoseconds."""
    if pa.types.is_timestamp(t) or pa.types.is_duration(t):
        return pa.int64()
    if pa.types.is_struct(t):
        return pa.struct([pa.field(f.name, integer_times(f.type), f.nullable) for f in t])
    if pa.types.is_list(t):
        return pa.list_(pa.field(t.value_field.name, integer_times(t.value_type), t.value_field.nullable))
    if pa.types.is_fixed_size_list(t):
        return pa.list_(pa.field(t.value_field.name, integer_times(t.value_type), t.value_field.nullable), t.list_size)
    return t


def read_ros1(path):
    from rosbags.highlevel import AnyReader, AnyReaderError
    from rosbags.rosbag1 import Reader

    try:
        with AnyReader([Path(path)]) as reader:
            for conn, t, raw in reader.messages():
                yield conn.topic, t, bytes(raw), (lambda raw=raw, ty=conn.msgtype: reader.deserialize(raw, ty))
    except AnyReaderError:
        # rosbags refuses a connection whose definition is empty (its md5 cannot match); such a
        # type has no fields, so each message is empty.
        with Reader(Path(path)) as reader:
            for conn, t, raw in reader.messages():
                assert not conn.msgdef.data.strip() and len(raw) == 0, "only empty definitions fall back"
                yield conn.topic, t, bytes(raw), (lambda: {})


def read_mcap_files(files):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    factory = DecoderFactory()
    for f in files:
        with open(f, "rb") as stream:
            for schema, channel, message in make_reader(stream).iter_messages(log_time_order=True):
                decoder = factory.decoder_for(channel.message_encoding, schema)

                def decode(decoder=decoder, data=message.data):
                    if decoder is None:
                        raise ValueError("no decoder")
                    return decoder(data)

                yield channel.topic, message.log_time, bytes(message.data), decode


def db3_typestore(conn, store_types):
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    service_info = get_typestore(Stores.ROS2_JAZZY).fielddefs["service_msgs/msg/ServiceEventInfo"]
    store.register({"service_msgs/msg/ServiceEventInfo": service_info})
    tables = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type='table'")}
    if "message_definitions" not in tables or store_types:
        return store
    for name, encoding, text in conn.execute("SELECT topic_type, encoding, encoded_message_definition FROM message_definitions"):
        if encoding != "ros2msg" or not text.strip():
            continue
        try:
            if "/srv/" in name:
                own = text.split("=" * 80)[0]
                request, _, response = own.partition("\n---\n")
                pkg, service = name.split("/srv/")
                types = {}
                types.update(get_types_from_msg(request, f"{pkg}/srv/{service}_Request"))
                types.update(get_types_from_msg(response, f"{pkg}/srv/{service}_Response"))
                event = (
                    "service_msgs/ServiceEventInfo info\n"
                    f"{pkg}/srv/{service}_Request[<=1] request\n{pkg}/srv/{service}_Response[<=1] response\n"
                )
                types.update(get_types_from_msg(event, f"{pkg}/srv/{service}_Event"))
                store.register(types)
            else:
                store.register(get_types_from_msg(text, name))
        except Exception:  # a placeholder definition rosbags cannot take either: the store's own stays
            pass
    return store


def read_db3(path, store_types):
    conn = sqlite3.connect(f"file:{Path(path).resolve()}?immutable=1", uri=True)
    store = db3_typestore(conn, store_types)
    topics = {i: (name, ty) for i, name, ty in conn.execute("SELECT id, name, type FROM topics")}
    for topic_id, t, data in conn.execute("SELECT topic_id, timestamp, data FROM messages ORDER BY timestamp, id"):
        name, ty = topics[topic_id]
        # rosbags files a service's types under pkg/srv/msg/Name_….
        ty = ty if ty in store.fielddefs else ty.replace("/srv/", "/srv/msg/")
        yield name, t, bytes(data), (lambda data=data, ty=ty: store.deserialize_cdr(data, ty))


def messages(recording, store_types):
    p = Path(recording)
    if p.suffix == ".bag":
        return read_ros1(p)
    if p.suffix == ".mcap":
        return read_mcap_files([p])
    if p.suffix == ".db3":
        return read_db3(p, store_types)
    mcaps = sorted(p.glob("*.mcap"))
    if mcaps:
        return read_mcap_files(mcaps)
    return (m for db in sorted(p.glob("*.db3")) for m in read_db3(db, store_types))


def main(recording, out_dir, *flags):
    out_dir = Path(out_dir)
    index = json.loads((out_dir / "recording.json").read_text())
    tables = {}
    for t in index["tables"]:
        table = pq.read_table(out_dir / t["file"])
        table = table.cast(pa.schema([pa.field(f.name, integer_times(f.type), f.nullable) for f in table.schema]))
        tables.setdefault(t["topic"], []).append((t, table.to_pylist()))
    report = {"topics": {}, "messages": 0, "mismatches": 0}
    position = {}
    for topic, log_time, raw, decode in messages(recording, "--store-types" in flags):
        entry = report["topics"].setdefault(topic, {"reference": 0, "taxel": sum(len(r) for _, r in tables.get(topic, [])), "mismatches": []})
        entry["reference"] += 1
        report["messages"] += 1
        i = position.get(topic, 0)
        position[topic] = i + 1
        # One table per topic in these files.
        info, rows = tables.get(topic, [(None, [])])[0]
        if i >= len(rows):
            entry["mismatches"].append(f"[{i}]: taxel has no row")
            continue
        row = dict(rows[i])
        problems = []
        if row.pop("log_time") != log_time:
            problems.append(f"[{i}].log_time")
        row.pop("publish_time", None)
        if not info["decoded"]:
            if row["data"] != raw:
                problems.append(f"[{i}].data (raw bytes differ)")
        else:
            same(plain(decode()), row, f"[{i}]", problems)
        entry["mismatches"].extend(problems[:5])
    for topic, entry in report["topics"].items():
        if entry["reference"] != entry["taxel"]:
            entry["mismatches"].append(f"{entry['reference']} messages, taxel has {entry['taxel']}")
        entry["mismatches"] = entry["mismatches"][:10]
        report["mismatches"] += len(entry["mismatches"])
    print(json.dumps(report, indent=1, default=str))


if __name__ == "__main__":
    main(*sys.argv[1:])
