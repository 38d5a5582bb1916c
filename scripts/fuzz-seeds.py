"""Writes the fuzz targets' seed corpora (fuzz/corpus/TARGET/) from the project's own fixtures in
tests/fixtures, small enough to mutate quickly: a few messages of each topic rewritten by the
reference writers (the mcap package, rosbags), a .db3 with most rows deleted, the definitions and
short messages of the fixtures for the decoders, NumPy archives in the layouts taxel infers, and
recipes for the round trip. Run with the test venv: `.venv/bin/python scripts/fuzz-seeds.py`.
"""

import io
import random
import shutil
import sqlite3
import struct
import sys
import tempfile
from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

ROOT = Path(__file__).resolve().parent.parent
FIXTURES = ROOT / "tests" / "fixtures"
CORPUS = ROOT / "fuzz" / "corpus"
PER_TOPIC = 3
# Messages longer than this (camera images, the XELA grid) are left out: mutations of short
# inputs run faster, and every topic kind still appears in some other fixture's seed.
LONGEST = 1024


def fixture_messages(name):
    """(schema, channel, message) of the first short messages of each topic of an MCAP fixture."""
    seen = {}
    with open(FIXTURES / "mcap" / name, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            if len(message.data) <= LONGEST and seen.setdefault(channel.topic, 0) < PER_TOPIC:
                seen[channel.topic] += 1
                yield schema, channel, message


def mcap_seeds(out):
    messages = list(fixture_messages("ros1_zstd.mcap"))
    for label, compression, chunk_size in [
        ("none", CompressionType.NONE, 4096),
        ("lz4", CompressionType.LZ4, 4096),
        ("zstd", CompressionType.ZSTD, 1 << 20),
    ]:
        buf = io.BytesIO()
        w = Writer(buf, compression=compression, chunk_size=chunk_size)
        w.start(profile="ros1", library="taxel fuzz seeds")
        schemas, channels = {}, {}
        for schema, channel, message in messages:
            if schema.id not in schemas:
                schemas[schema.id] = w.register_schema(schema.name, schema.encoding, schema.data)
            if channel.id not in channels:
                channels[channel.id] = w.register_channel(
                    channel.topic, channel.message_encoding, schemas[schema.id]
                )
            w.add_message(
                channels[channel.id],
                log_time=message.log_time,
                publish_time=message.publish_time,
                data=message.data,
                sequence=message.sequence,
            )
        w.finish()
        (out / f"ros1_{label}.mcap").write_bytes(buf.getvalue())


def rosbag1_seeds(out):
    from rosbags.rosbag1 import Reader, Writer as BagWriter

    for compression in ["bz2", "lz4", None]:
        path = Path(tempfile.mkdtemp()) / "seed.bag"
        with Reader(FIXTURES / "ros1" / "push_uncompressed.bag") as reader:
            writer = BagWriter(path)
            if compression:
                writer.set_compression(getattr(BagWriter.CompressionFormat, compression.upper()))
            writer.chunk_threshold = 2048
            with writer:
                made, count = {}, {}
                for conn, timestamp, raw in reader.messages():
                    if len(raw) > LONGEST or count.setdefault(conn.topic, 0) >= PER_TOPIC:
                        continue
                    count[conn.topic] += 1
                    if conn.id not in made:
                        made[conn.id] = writer.add_connection(
                            conn.topic,
                            conn.msgtype,
                            msgdef=conn.msgdef.data,
                            md5sum=conn.digest,
                        )
                    writer.write(made[conn.id], timestamp, raw)
        (out / f"push_{compression or 'none'}.bag").write_bytes(path.read_bytes())
        shutil.rmtree(path.parent)


def db3_seeds(out):
    tmp = Path(tempfile.mkdtemp()) / "seed.db3"
    shutil.copy(FIXTURES / "ros2" / "push_sqlite" / "push_sqlite.db3", tmp)
    db = sqlite3.connect(tmp)
    db.execute(
        "DELETE FROM messages WHERE id NOT IN "
        f"(SELECT min(id) + k FROM messages, (SELECT 0 AS k UNION SELECT 1 UNION SELECT 2) "
        "GROUP BY topic_id, k)"
    )
    db.commit()
    db.execute("VACUUM")
    db.close()
    (out / "push.db3").write_bytes(tmp.read_bytes())
    shutil.rmtree(tmp.parent)


def decoder_seeds(msgdef_out, decode_out):
    for dialect, name in [(0, "ros1_zstd.mcap"), (1, "ros2_lz4.mcap")]:
        by_schema = {}
        for schema, _, message in fixture_messages(name):
            by_schema.setdefault(schema.name, (schema, []))[1].append(message.data)
        for schema, datas in by_schema.values():
            stem = schema.name.replace("/", "_")
            named = bytes([dialect]) + schema.name.encode() + b"\n" + schema.data
            (msgdef_out / f"{dialect}_{stem}").write_bytes(named)
            short = [d for d in datas if len(d) < 256]
            if short:
                framed = b"".join(bytes([len(d)]) + d for d in short)
                seed = named + b"\0" + framed
                (decode_out / f"{dialect}_{stem}").write_bytes(seed)


def npz_seeds(out):
    rng = np.random.default_rng(0)
    steps = 12
    flat = {
        "observations": rng.standard_normal((steps, 3)).astype(np.float32),
        "actions": rng.standard_normal((steps, 2)),
        "rewards": rng.standard_normal(steps),
        "terminals": np.eye(1, steps, steps // 2 - 1, dtype=bool)[0] | np.eye(1, steps, steps - 1, dtype=bool)[0],
    }
    np.savez(out / "flat.npz", **flat)
    np.savez_compressed(out / "flat_compressed.npz", **flat)
    keys = {}
    for k in range(2):
        keys[f"ep{k}_obs"] = rng.standard_normal((5, 2))
        keys[f"ep{k}_act"] = rng.integers(0, 3, (5,), dtype=np.int64)
    np.savez(out / "keys.npz", **keys)


def roundtrip_seeds(out):
    rnd = random.Random(0)
    for options in [0, 1, 2, 4, 8, 9, 10]:
        body = bytearray([options, rnd.randrange(256)])
        for _ in range(rnd.randrange(3, 40)):
            n = rnd.randrange(0, 40)
            body += bytes([rnd.randrange(256), n]) + bytes(rnd.randrange(256) for _ in range(n))
        (out / f"options_{options}").write_bytes(bytes(body))


def main():
    folders = {t: CORPUS / t for t in ["mcap", "rosbag1", "db3", "msgdef", "decode", "npz", "mcap_roundtrip"]}
    for folder in folders.values():
        shutil.rmtree(folder, ignore_errors=True)
        folder.mkdir(parents=True)
    mcap_seeds(folders["mcap"])
    rosbag1_seeds(folders["rosbag1"])
    db3_seeds(folders["db3"])
    decoder_seeds(folders["msgdef"], folders["decode"])
    npz_seeds(folders["npz"])
    roundtrip_seeds(folders["mcap_roundtrip"])
    for name, folder in folders.items():
        files = sorted(folder.iterdir())
        size = sum(f.stat().st_size for f in files)
        print(f"{name}: {len(files)} seeds, {size} bytes", file=sys.stderr)


if __name__ == "__main__":
    main()
