"""Reads the ingest benchmark's session recording with the reference tools: the MCAP with the
MCAP project's ROS 2 decoder, the bag with rosbags' ROS1 reader and the `.db3`'s rows with
rosbags' CDR deserialiser, every message, and prints the message counts per topic and the last
JointState and XELA values. Write the files first:

    TAXEL_BENCH_DIR=DIR TAXEL_BENCH_KEEP=1 TAXEL_BENCH_RECORDINGS=session TAXEL_BENCH_MINUTES=2 \
        cargo bench -p taxel-ingest --bench ingest
    .venv/bin/python bench/check_session_recording.py DIR/taxel-bench-session-2min
"""

import sqlite3
import sys
from collections import Counter

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag1 import Reader as Ros1Reader
from rosbags.typesys import Stores, get_typestore, get_types_from_msg

stem = sys.argv[1]

counts, last = Counter(), {}
with open(f"{stem}.mcap", "rb") as f:
    for _, channel, _, message in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
        counts[channel.topic] += 1
        last[channel.topic] = message
print("mcap", dict(counts))
joints, xela = last["/joint_states"], last["/xServTopic"].sensors[0]
print("  joints", list(joints.name), list(joints.position))
print("  xela", xela.model, [t.z for t in xela.taxels][:4], len(xela.temps))

store = get_typestore(Stores.ROS1_NOETIC)
counts = Counter()
with Ros1Reader(f"{stem}.bag") as bag:
    for c in bag.connections:
        store.register(get_types_from_msg(c.msgdef.data, c.msgtype))
    for c, _, raw in bag.messages():
        store.deserialize_ros1(raw, c.msgtype)
        counts[c.topic] += 1
print("bag", dict(counts))

store = get_typestore(Stores.ROS2_JAZZY)
db = sqlite3.connect(f"{stem}.db3")
for msgtype, definition in db.execute("SELECT topic_type, encoded_message_definition FROM message_definitions"):
    if msgtype.startswith("xela"):
        store.register(get_types_from_msg(definition, msgtype))
topics = {i: (name, msgtype) for i, name, msgtype in db.execute("SELECT id, name, type FROM topics")}
counts = Counter()
for topic, data in db.execute("SELECT topic_id, data FROM messages"):
    store.deserialize_cdr(data, topics[topic][1])
    counts[topics[topic][0]] += 1
print("db3", dict(counts))
