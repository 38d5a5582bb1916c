//! The benchmark recording: a 100 Hz XELA-like tactile stream, 100 Hz F/T, 50 Hz poses and 60 s
//! episode markers, written as a zstd MCAP (ROS1 encoding, the mcap crate's writer), an lz4 ROS1
//! bag and a rosbag2 `.db3` (CDR). Message bytes, the bag's records and the database rows are
//! laid out by small writers here: this measures speed; the correctness tests use recordings
//! made by the reference tools. Used by the ingest benchmark and (`#[path]`) the build benchmark.
#![allow(dead_code)]

pub mod session;

use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::Path;

const SENS_STREAM: &str = "SensorFull[] sensors\n================================================================================\nMSG: xela_server_ros/SensorFull\nfloat64 time\nstring model\nuint8 sensor_pos\nTaxel[] taxels\nForces[] forces\nfloat32[] temps\n================================================================================\nMSG: xela_server_ros/Taxel\nuint16 x\nuint16 y\nuint16 z\n================================================================================\nMSG: xela_server_ros/Forces\nfloat32 x\nfloat32 y\nfloat32 z\n";
const WRENCH: &str = "Header header\ngeometry_msgs/Wrench wrench\n================================================================================\nMSG: std_msgs/Header\nuint32 seq\ntime stamp\nstring frame_id\n================================================================================\nMSG: geometry_msgs/Wrench\ngeometry_msgs/Vector3 force\ngeometry_msgs/Vector3 torque\n================================================================================\nMSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n";
const POSE: &str = "Header header\ngeometry_msgs/Pose pose\n================================================================================\nMSG: std_msgs/Header\nuint32 seq\ntime stamp\nstring frame_id\n================================================================================\nMSG: geometry_msgs/Pose\ngeometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n================================================================================\nMSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n================================================================================\nMSG: geometry_msgs/Quaternion\nfloat64 x\nfloat64 y\nfloat64 z\nfloat64 w\n";

pub fn kb(key: &str) -> u64 {
    let s = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    s.lines()
        .find_map(|l| l.strip_prefix(key))
        .and_then(|v| v.split_whitespace().next()?.parse().ok())
        .unwrap_or(0)
}

struct Rng(u64);
impl Rng {
    fn f(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
}

fn header(b: &mut Vec<u8>, seq: u32, t: u64, frame: &str) {
    b.extend_from_slice(&seq.to_le_bytes());
    b.extend_from_slice(&((t / 1_000_000_000) as u32).to_le_bytes());
    b.extend_from_slice(&((t % 1_000_000_000) as u32).to_le_bytes());
    b.extend_from_slice(&(frame.len() as u32).to_le_bytes());
    b.extend_from_slice(frame.as_bytes());
}

/// One tick of the recording: (topic index, log time, ROS1 bytes, CDR bytes).
struct Tick {
    messages: Vec<(usize, u64, Vec<u8>, Vec<u8>)>,
}

/// ROS1 bytes to CDR: the three message types here are converted field by field.
struct Cdr(Vec<u8>);
impl Cdr {
    fn new() -> Self {
        Cdr(vec![0, 1, 0, 0])
    }
    fn align(&mut self, n: usize) {
        while (self.0.len() - 4) % n != 0 {
            self.0.push(0);
        }
    }
    fn u32(&mut self, v: u32) {
        self.align(4);
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.align(8);
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f32(&mut self, v: f32) {
        self.align(4);
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u16(&mut self, v: u16) {
        self.align(2);
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn string(&mut self, s: &str) {
        self.u32(s.len() as u32 + 1);
        self.0.extend_from_slice(s.as_bytes());
        self.0.push(0);
    }
    fn stamp(&mut self, t: u64) {
        self.u32((t / 1_000_000_000) as u32);
        self.u32((t % 1_000_000_000) as u32);
    }
}

fn ticks(target_bytes: u64) -> impl Iterator<Item = Tick> {
    let mut rng = Rng(0x5eed);
    let (mut written, mut tick) = (0u64, 0u32);
    let t0 = 1_717_171_717_000_000_000u64;
    std::iter::from_fn(move || {
        if written >= target_bytes {
            return None;
        }
        let t = t0 + tick as u64 * 10_000_000;
        let mut out = Tick { messages: Vec::with_capacity(3) };
        let (mut b, mut c) = (Vec::with_capacity(512), Cdr::new());
        b.extend_from_slice(&1u32.to_le_bytes());
        c.u32(1);
        b.extend_from_slice(&(t as f64 / 1e9).to_le_bytes());
        c.f64(t as f64 / 1e9);
        b.extend_from_slice(&6u32.to_le_bytes());
        b.extend_from_slice(b"uSPa44");
        c.string("uSPa44");
        b.push(1);
        c.0.push(1);
        b.extend_from_slice(&16u32.to_le_bytes());
        c.u32(16);
        for _ in 0..48 {
            let v = 30000 + (rng.f() * 9000.0) as u16;
            b.extend_from_slice(&v.to_le_bytes());
            c.u16(v);
        }
        for values in [48, 16] {
            b.extend_from_slice(&(values as u32 / if values == 48 { 3 } else { 1 }).to_le_bytes());
            c.u32(values as u32 / if values == 48 { 3 } else { 1 });
            for _ in 0..values {
                let v = if values == 48 { rng.f() * 2.0 - 1.0 } else { 29.3 + rng.f() };
                b.extend_from_slice(&v.to_le_bytes());
                c.f32(v);
            }
        }
        out.messages.push((0, t + 500_000, b, c.0));
        let stamped = |seq: u32, stamp: u64, frame: &str, n: usize, rng: &mut Rng| {
            let (mut b, mut c) = (Vec::with_capacity(128), Cdr::new());
            header(&mut b, seq, stamp, frame);
            c.stamp(stamp);
            c.string(frame);
            for _ in 0..n {
                let v = rng.f() as f64;
                b.extend_from_slice(&v.to_le_bytes());
                c.f64(v);
            }
            (b, c.0)
        };
        let (b, c) = stamped(tick, t + 3_000_000, "ft_sensor_link", 6, &mut rng);
        out.messages.push((1, t + 3_300_000, b, c));
        if tick % 2 == 0 {
            let (b, c) = stamped(tick / 2, t + 1_000_000, "base_link", 7, &mut rng);
            out.messages.push((2, t + 1_200_000, b, c));
        }
        written += out.messages.iter().map(|m| m.2.len() as u64).sum::<u64>();
        tick += 1;
        Some(out)
    })
}

const TOPICS: [(&str, &str); 3] = [
    ("/xServTopic", "xela_server_ros/SensStream"),
    ("/ft_sensor/wrench", "geometry_msgs/WrenchStamped"),
    ("/ee_pose", "geometry_msgs/PoseStamped"),
];
const ROS1_DEFS: [&str; 3] = [SENS_STREAM, WRENCH, POSE];

fn ros2_definition(i: usize) -> String {
    // The ROS2 Header has no seq and a builtin_interfaces/Time stamp.
    ROS1_DEFS[i].replace("uint32 seq\ntime stamp", "builtin_interfaces/Time stamp")
}

fn ros2_type(i: usize) -> String {
    let (pkg, name) = TOPICS[i].1.split_once('/').unwrap();
    format!("{pkg}/msg/{name}")
}

/// A ROS1 bag v2.0 with lz4 chunks of about 1 MiB and its index.
pub fn generate_bag(path: &Path, target_bytes: u64) {
    use std::io::{Seek, SeekFrom, Write};
    let connection = |out: &mut Vec<u8>, i: usize| {
        let mut data = Vec::new();
        field(&mut data, "topic", TOPICS[i].0.as_bytes());
        field(&mut data, "type", TOPICS[i].1.as_bytes());
        field(&mut data, "md5sum", b"*");
        field(&mut data, "message_definition", ROS1_DEFS[i].as_bytes());
        record(
            out,
            &[
                ("op", vec![7]),
                ("conn", (i as u32).to_le_bytes().to_vec()),
                ("topic", TOPICS[i].0.as_bytes().to_vec()),
            ],
            &data,
        );
    };
    let mut f = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    f.write_all(b"#ROSBAG V2.0\n").unwrap();
    let header_pos = f.stream_position().unwrap();
    f.write_all(&bag_header(0, 3, 0)).unwrap();
    let mut chunk_infos: Vec<ChunkInfo> = Vec::new();
    let mut chunk = Vec::new();
    let mut counts = [0u32; 3];
    let (mut start, mut end) = (u64::MAX, 0u64);
    let mut flush = |f: &mut std::io::BufWriter<std::fs::File>,
                     chunk: &mut Vec<u8>,
                     counts: &mut [u32; 3],
                     start: &mut u64,
                     end: &mut u64| {
        let pos = f.stream_position().unwrap();
        let mut rec = Vec::new();
        chunk_record(&mut rec, chunk);
        f.write_all(&rec).unwrap();
        let counts_of = counts.iter().enumerate().map(|(i, &c)| (i as u32, c)).collect();
        chunk_infos.push(ChunkInfo { pos, start: *start, end: *end, counts: counts_of });
        chunk.clear();
        *counts = [0; 3];
        *start = u64::MAX;
        *end = 0;
    };
    for tick in ticks(target_bytes) {
        for (topic, t, ros1, _) in tick.messages {
            if counts.iter().sum::<u32>() == 0 {
                for i in 0..3 {
                    connection(&mut chunk, i);
                }
            }
            record(
                &mut chunk,
                &[
                    ("op", vec![2]),
                    ("conn", (topic as u32).to_le_bytes().to_vec()),
                    ("time", time(t)),
                ],
                &ros1,
            );
            counts[topic] += 1;
            start = start.min(t);
            end = end.max(t);
        }
        if chunk.len() >= 1 << 20 {
            flush(&mut f, &mut chunk, &mut counts, &mut start, &mut end);
        }
    }
    if !chunk.is_empty() {
        flush(&mut f, &mut chunk, &mut counts, &mut start, &mut end);
    }
    let index_pos = f.stream_position().unwrap();
    let mut index = Vec::new();
    for i in 0..3 {
        connection(&mut index, i);
    }
    chunk_info_records(&mut index, &chunk_infos);
    f.write_all(&index).unwrap();
    f.seek(SeekFrom::Start(header_pos)).unwrap();
    f.write_all(&bag_header(index_pos, 3, chunk_infos.len() as u32)).unwrap();
    f.flush().unwrap();
}

/// A rosbag2 `.db3` (schema of rosbag2 with message_definitions) holding the CDR messages.
pub fn generate_db3(path: &Path, target_bytes: u64) {
    let mut conn = rusqlite::Connection::open(path).unwrap();
    conn.execute_batch(
        "PRAGMA journal_mode=OFF; PRAGMA synchronous=OFF;
         CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL, type_description_hash TEXT NOT NULL);
         CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, timestamp INTEGER NOT NULL, data BLOB NOT NULL);
         CREATE TABLE message_definitions(id INTEGER PRIMARY KEY, topic_type TEXT NOT NULL, encoding TEXT NOT NULL, encoded_message_definition TEXT NOT NULL, type_description_hash TEXT NOT NULL);",
    )
    .unwrap();
    for (i, (topic, _)) in TOPICS.iter().enumerate() {
        conn.execute(
            "INSERT INTO topics VALUES (?1, ?2, ?3, 'cdr', '', '')",
            rusqlite::params![i as i64 + 1, topic, ros2_type(i)],
        )
        .unwrap();
        conn.execute(
            "INSERT INTO message_definitions VALUES (?1, ?2, 'ros2msg', ?3, '')",
            rusqlite::params![i as i64 + 1, ros2_type(i), ros2_definition(i)],
        )
        .unwrap();
    }
    let tx = conn.transaction().unwrap();
    {
        let mut st = tx
            .prepare("INSERT INTO messages(topic_id, timestamp, data) VALUES (?1, ?2, ?3)")
            .unwrap();
        for tick in ticks(target_bytes) {
            for (topic, t, _, cdr) in tick.messages {
                st.execute(rusqlite::params![topic as i64 + 1, t as i64, cdr]).unwrap();
            }
        }
    }
    tx.commit().unwrap();
}

/// A bag record's header field: its length, `name=`, the value.
fn field(out: &mut Vec<u8>, name: &str, value: &[u8]) {
    out.extend_from_slice(&((name.len() + 1 + value.len()) as u32).to_le_bytes());
    out.extend_from_slice(name.as_bytes());
    out.push(b'=');
    out.extend_from_slice(value);
}

/// A bag record: its header's length and fields, its data's length and bytes.
fn record(out: &mut Vec<u8>, header: &[(&str, Vec<u8>)], data: &[u8]) {
    let mut h = Vec::new();
    for (k, v) in header {
        field(&mut h, k, v);
    }
    out.extend_from_slice(&(h.len() as u32).to_le_bytes());
    out.extend_from_slice(&h);
    out.extend_from_slice(&(data.len() as u32).to_le_bytes());
    out.extend_from_slice(data);
}

/// A ROS1 time: seconds and nanoseconds, u32 each.
fn time(t: u64) -> Vec<u8> {
    [((t / 1_000_000_000) as u32).to_le_bytes(), ((t % 1_000_000_000) as u32).to_le_bytes()]
        .concat()
}

/// The bag header record, padded to 4096 bytes so that it can be rewritten in place once the
/// index position and the chunk count are known.
fn bag_header(index_pos: u64, connections: u32, chunks: u32) -> Vec<u8> {
    let fields = [
        ("op", vec![3u8]),
        ("index_pos", index_pos.to_le_bytes().to_vec()),
        ("conn_count", connections.to_le_bytes().to_vec()),
        ("chunk_count", chunks.to_le_bytes().to_vec()),
    ];
    let header_len: usize = fields.iter().map(|(k, v)| 4 + k.len() + 1 + v.len()).sum();
    let mut out = Vec::new();
    record(&mut out, &fields, &vec![b' '; 4096 - 4 - header_len - 4]);
    out
}

/// A chunk record (op 5) holding `data` compressed as roslz4 writes it.
fn chunk_record(out: &mut Vec<u8>, data: &[u8]) {
    record(
        out,
        &[
            ("op", vec![5]),
            ("compression", b"lz4".to_vec()),
            ("size", (data.len() as u32).to_le_bytes().to_vec()),
        ],
        &roslz4(data),
    );
}

/// A chunk info record's fields: where the chunk starts, its time range, and its messages per
/// connection.
struct ChunkInfo {
    pos: u64,
    start: u64,
    end: u64,
    counts: Vec<(u32, u32)>,
}

/// The index's chunk info records (op 6), one per chunk.
fn chunk_info_records(out: &mut Vec<u8>, infos: &[ChunkInfo]) {
    for ChunkInfo { pos, start, end, counts } in infos {
        let data: Vec<u8> = counts
            .iter()
            .flat_map(|(conn, count)| [conn.to_le_bytes(), count.to_le_bytes()].concat())
            .collect();
        record(
            out,
            &[
                ("op", vec![6]),
                ("ver", 1u32.to_le_bytes().to_vec()),
                ("chunk_pos", pos.to_le_bytes().to_vec()),
                ("start_time", time(*start)),
                ("end_time", time(*end)),
                ("count", (counts.len() as u32).to_le_bytes().to_vec()),
            ],
            &data,
        );
    }
}

/// A bag chunk's bytes compressed as roslz4 writes them: independent blocks, a content checksum,
/// no block checksums.
fn roslz4(chunk: &[u8]) -> Vec<u8> {
    use std::io::Write;
    let mut enc = lz4::EncoderBuilder::new()
        .block_mode(lz4::BlockMode::Independent)
        .block_checksum(lz4::liblz4::BlockChecksum::NoBlockChecksum)
        .checksum(lz4::ContentChecksum::ChecksumEnabled)
        .build(Vec::new())
        .unwrap();
    enc.write_all(chunk).unwrap();
    let (compressed, r) = enc.finish();
    r.unwrap();
    compressed
}

/// The mcap crate's writer of a zstd MCAP at `path`, with the rest of `options`.
fn zstd_mcap(path: &Path, options: mcap::WriteOptions) -> mcap::Writer<BufWriter<std::fs::File>> {
    let f = BufWriter::new(std::fs::File::create(path).unwrap());
    options.compression(Some(mcap::Compression::Zstd)).create(f).unwrap()
}

pub fn generate(path: &Path, target_bytes: u64) -> u64 {
    let options = mcap::WriteOptions::new().profile("ros1").chunk_size(Some(1 << 20));
    let mut w = zstd_mcap(path, options);
    let meta = BTreeMap::new();
    let s1 = w.add_schema("xela_server_ros/SensStream", "ros1msg", SENS_STREAM.as_bytes()).unwrap();
    let s2 = w.add_schema("geometry_msgs/WrenchStamped", "ros1msg", WRENCH.as_bytes()).unwrap();
    let s3 = w.add_schema("geometry_msgs/PoseStamped", "ros1msg", POSE.as_bytes()).unwrap();
    let c1 = w.add_channel(s1, "/xServTopic", "ros1", &meta).unwrap();
    let c2 = w.add_channel(s2, "/ft_sensor/wrench", "ros1", &meta).unwrap();
    let c3 = w.add_channel(s3, "/ee_pose", "ros1", &meta).unwrap();
    let channels = [c1, c2, c3];
    // Episode markers as a lab records them: a 60 s episode every minute.
    let s4 = w.add_schema("std_msgs/String", "ros1msg", b"string data").unwrap();
    let c4 = w.add_channel(s4, "/episode", "ros1", &meta).unwrap();
    let marker =
        |text: String| [(text.len() as u32).to_le_bytes().to_vec(), text.into_bytes()].concat();
    let (mut episode, mut open, mut next_start) = (0u64, None::<u64>, 0u64);
    let mut written = 0;
    for tick in ticks(target_bytes) {
        if let Some(&(_, t, _, _)) = tick.messages.first() {
            let at = |t: u64| mcap::records::MessageHeader {
                channel_id: c4,
                sequence: 0,
                log_time: t,
                publish_time: t,
            };
            if open.is_some_and(|s| t >= s + 59_950_000_000) {
                w.write_to_known_channel(&at(t), &marker(format!("episode_end {episode}")))
                    .unwrap();
                open = None;
                episode += 1;
            }
            if open.is_none() && t >= next_start {
                w.write_to_known_channel(&at(t), &marker(format!("episode_start {episode}")))
                    .unwrap();
                open = Some(t);
                next_start = t + 60_000_000_000;
            }
        }
        for (topic, t, ros1, _) in tick.messages {
            let header = mcap::records::MessageHeader {
                channel_id: channels[topic],
                sequence: 0,
                log_time: t,
                publish_time: t,
            };
            w.write_to_known_channel(&header, &ros1).unwrap();
            written += ros1.len() as u64;
        }
    }
    w.finish().unwrap();
    written
}
