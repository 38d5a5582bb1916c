"""Writes rosbag2 bags with rosbags' own writer in the variants the fixtures lack: zstd
compression per message and per file, for sqlite3 and MCAP storage, and a truth file per bag
decoded back by rosbags' reader (conventions of tests/fixtures/README.md).

usage: write_rosbag2_variants.py OUT_DIR
"""
import json
import sys
from pathlib import Path

from rosbags.rosbag2 import Reader, Writer
from rosbags.rosbag2.writer import CompressionFormat, CompressionMode, StoragePlugin
from rosbags.typesys import Stores, get_typestore

out = Path(sys.argv[1])
store = get_typestore(Stores.ROS2_HUMBLE)
String = store.types["std_msgs/msg/String"]
Vector3 = store.types["geometry_msgs/msg/Vector3"]

variants = {
    "sqlite_message_zstd": (StoragePlugin.SQLITE3, CompressionMode.MESSAGE),
    "sqlite_file_zstd": (StoragePlugin.SQLITE3, CompressionMode.FILE),
    "mcap_file_zstd": (StoragePlugin.MCAP, CompressionMode.FILE),
}
for name, (storage, mode) in variants.items():
    path = out / name
    w = Writer(path, version=9, storage_plugin=storage)
    w.set_compression(mode, CompressionFormat.ZSTD)
    with w:
        text = w.add_connection("/note", "std_msgs/msg/String", typestore=store)
        vec = w.add_connection("/force", "geometry_msgs/msg/Vector3", typestore=store)
        for i in range(50):
            t = 1_717_171_717_000_000_000 + i * 10_000_000
            w.write(vec, t, store.serialize_cdr(Vector3(x=i * 0.5, y=-1.0 / (i + 1), z=1e-300 * i), "geometry_msgs/msg/Vector3"))
            if i % 10 == 0:
                w.write(text, t + 1, store.serialize_cdr(String(data=f"note {i} ✓"), "std_msgs/msg/String"))
    topics = {}
    with Reader(path) as r:
        for conn, t, raw in r.messages():
            msg = store.deserialize_cdr(raw, conn.msgtype)
            body = {"data": msg.data} if conn.msgtype.endswith("String") else {"x": msg.x, "y": msg.y, "z": msg.z}
            topics.setdefault(conn.topic, {"topic": conn.topic, "message_type": conn.msgtype, "messages": []})["messages"].append({"log_time": t, "message": body})
    for t in topics.values():
        t["message_count"] = len(t["messages"])
    (out / f"{name}.truth.json").write_text(json.dumps({"message_count": sum(t["message_count"] for t in topics.values()), "topics": list(topics.values())}, ensure_ascii=False))
print("ok")
