"""Writes MCAP files with edge values (integer limits, float32 denormals, -0.0, NaN, infinities,
unicode, empty arrays, byte blobs, nested arrays of messages) using the reference serialisers
(rosbags for ROS1 and CDR, both byte orders) and the mcap writer, and a truth file decoded back by
rosbags, in the conventions of tests/fixtures/README.md.

usage: write_edge_recordings.py OUT_DIR
"""
import base64
import json
import math
import sys

import numpy as np
from mcap.writer import Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

out = sys.argv[1]

POINT = "float64 x\nfloat32 y\n"
EDGE_BODY = """# constants are not fields
uint8 MODE_A=1
string GREETING=hello world # this is part of the string
bool flag
int8 i8
uint8 u8
int16 i16
uint16 u16
int32 i32
uint32 u32
int64 i64
uint64 u64
float32 f32
float64 f64
string text
{time} stamp
{duration} span
uint8[] blob
uint8[4] fixed_blob
float32[] f32s
float64[3] f64_fixed
float32[0] f32_none
string[] words
{point}[] points
{point}[2] pair
int64[] empty
"""

def edge_values(i):
    f32s = [1e-45, -0.0, float("nan"), float("inf"), float("-inf"), 3.4028235e38, 1.17549435e-38]
    return dict(
        flag=bool(i % 2),
        i8=[-128, 127][i % 2], u8=255, i16=-32768, u16=65535, i32=-2147483648, u32=4294967295,
        i64=-9223372036854775808 + i, u64=18446744073709551615 - i,
        f32=f32s[i % len(f32s)], f64=[5e-324, -0.0, float("nan"), 1.7976931348623157e308][i % 4],
        text=["", "tactile ✋ 触覚 🤖", "quote \" and \\ backslash"][i % 3],
        blob=bytes(range(256))[: (i * 37) % 256], fixed_blob=bytes([0, 255, i, 7]),
        f32s=f32s[: i % 8], f64_fixed=[0.1, -2.5e-300, float(i)],
        words=["a", "", "ü"][: i % 4], points=[(float(k) + 0.5, -float(k)) for k in range(i % 3)],
        pair=[(1e300, 1.5), (-0.0, float("inf"))], empty=[],
    )

def as_json(v):
    if isinstance(v, float):
        if math.isnan(v):
            return "NaN"
        if math.isinf(v):
            return "Infinity" if v > 0 else "-Infinity"
        return v
    return v

def dump(msg, fields, ros1):
    """A rosbags-decoded message as truth JSON (float32 values through numpy, exactly)."""
    out = {}
    for name in fields:
        v = getattr(msg, name)
        if name in ("blob", "fixed_blob"):
            out[name] = base64.b64encode(bytes(v)).decode()
        elif name in ("stamp", "span"):
            out[name] = {"secs": int(v.sec), "nsecs": int(v.nanosec)} if ros1 else {"sec": int(v.sec), "nanosec": int(v.nanosec)}
        elif name in ("points", "pair"):
            out[name] = [{"x": as_json(float(p.x)), "y": as_json(float(np.float32(p.y)))} for p in v]
        elif isinstance(v, np.ndarray):
            out[name] = [as_json(float(x)) for x in v.tolist()]
        elif isinstance(v, (list, tuple)):
            out[name] = [as_json(x) for x in v]
        elif isinstance(v, (np.floating, float)):
            out[name] = as_json(float(v))
        elif isinstance(v, (bool, np.bool_)):
            out[name] = bool(v)
        elif isinstance(v, (int, np.integer)):
            out[name] = int(v)
        else:
            out[name] = v
    return out

FIELDS = ["flag", "i8", "u8", "i16", "u16", "i32", "u32", "i64", "u64", "f32", "f64", "text", "stamp", "span",
          "blob", "fixed_blob", "f32s", "f64_fixed", "f32_none", "words", "points", "pair", "empty"]

def build(store_kind, ros1):
    store = get_typestore(store_kind)
    point_type = "edge_msgs/msg/Point"
    edge_type = "edge_msgs/msg/Edge"
    body = EDGE_BODY.format(time="time" if ros1 else "builtin_interfaces/Time",
                            duration="duration" if ros1 else "builtin_interfaces/Duration",
                            point="edge_msgs/Point")
    types = get_types_from_msg(POINT, point_type)
    types.update(get_types_from_msg(body, edge_type))
    store.register(types)
    Edge = store.types[edge_type]
    Point = store.types[point_type]
    Time = store.types["builtin_interfaces/msg/Time"]
    Duration = store.types["builtin_interfaces/msg/Duration"]
    sep = "=" * 80
    schema = body + f"{sep}\nMSG: edge_msgs/Point\n" + POINT
    def make(i):
        v = edge_values(i)
        return Edge(
            flag=v["flag"], i8=v["i8"], u8=v["u8"], i16=v["i16"], u16=v["u16"], i32=v["i32"], u32=v["u32"],
            i64=v["i64"], u64=v["u64"], f32=v["f32"], f64=v["f64"], text=v["text"],
            stamp=Time(sec=1717171717 + i, nanosec=999_999_999 - i), span=Duration(sec=-5 + i, nanosec=123 + i),
            blob=np.frombuffer(v["blob"], dtype=np.uint8), fixed_blob=np.frombuffer(v["fixed_blob"], dtype=np.uint8),
            f32s=np.array(v["f32s"], dtype=np.float32), f64_fixed=np.array(v["f64_fixed"], dtype=np.float64),
            f32_none=np.array([], dtype=np.float32),
            words=v["words"], points=[Point(x=x, y=y) for x, y in v["points"]], pair=[Point(x=x, y=y) for x, y in v["pair"]],
            empty=np.array([], dtype=np.int64),
        )
    return store, edge_type, schema, make

def write(path, profile, encodings):
    truth_topics = []
    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile=profile, library="taxel edge-value test (python mcap + rosbags)")
        t0 = 1717171717_000_000_000
        for k, (topic, store_kind, schema_encoding, message_encoding, serialise) in enumerate(encodings):
            ros1 = schema_encoding == "ros1msg"
            store, edge_type, schema, make = build(store_kind, ros1)
            name = "edge_msgs/Edge" if ros1 else "edge_msgs/msg/Edge"
            sid = w.register_schema(name=name, encoding=schema_encoding, data=schema.encode())
            cid = w.register_channel(topic=topic, message_encoding=message_encoding, schema_id=sid)
            messages = []
            for i in range(12):
                msg = make(i)
                data = serialise(store, msg, edge_type)
                back = store.deserialize_ros1(data, edge_type) if ros1 else store.deserialize_cdr(data, edge_type)
                log_time = t0 + 10_000_000 * (i * len(encodings) + k)
                w.add_message(channel_id=cid, log_time=log_time, publish_time=log_time - 1, sequence=i, data=data)
                messages.append({"log_time": log_time, "publish_time": log_time - 1, "message": dump(back, FIELDS, ros1)})
            truth_topics.append({"topic": topic, "message_type": name, "message_encoding": message_encoding,
                                 "message_count": len(messages), "messages": messages})
        w.finish()
    with open(path + ".truth.json", "w") as f:
        json.dump({"topics": truth_topics}, f, ensure_ascii=False)

write(f"{out}/edge_ros1.mcap", "ros1", [
    ("/edge", Stores.ROS1_NOETIC, "ros1msg", "ros1", lambda s, m, t: s.serialize_ros1(m, t)),
])
write(f"{out}/edge_ros2.mcap", "ros2", [
    ("/edge_le", Stores.ROS2_HUMBLE, "ros2msg", "cdr", lambda s, m, t: s.serialize_cdr(m, t, little_endian=True)),
    ("/edge_be", Stores.ROS2_HUMBLE, "ros2msg", "cdr", lambda s, m, t: s.serialize_cdr(m, t, little_endian=False)),
])
print("ok")
