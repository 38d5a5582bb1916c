//! The session recording: what a tactile lab records in one sitting. A XELA uSkin patch
//! (`SensStream`, 16 taxels with their forces and temperatures) at 100 Hz, a `WrenchStamped` at
//! 100 Hz, a `PoseStamped` at 50 Hz, a `sensor_msgs/JointState` of a 7-joint arm (names,
//! positions, velocities, efforts) at 100 Hz and 60 s episode markers: many small messages, as
//! users' files hold them. It is laid out as the recorders lay theirs out:
//!
//! - a rosbag2 MCAP as `ros2 bag record -s mcap` writes it: the mcap crate's writer, the `ros2`
//!   profile, `ros2msg` schemas with their dependencies, CDR messages, zstd chunks of 768 KiB
//!   (the mcap C++ writer's default) and the `rosbag2` metadata record;
//! - a rosbag2 `.db3` with rosbag2's tables (topics, messages, message_definitions);
//! - a ROS1 bag as `rosbag record --lz4` writes it: a 4 KiB bag header, chunks of 768 KiB with
//!   each connection's record at its first message, an index data record per connection after
//!   each chunk, then the connections and chunk infos.
//!
//! The messages are serialised from the ROS 1 and ROS 2 definitions below, field by field, as the
//! ROS serialisers write them (CDR aligned from the end of its header, strings with their NUL).

use std::collections::BTreeMap;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::Path;

use super::{
    bag_header, chunk_info_records, chunk_record, field, record, time, zstd_mcap, ChunkInfo,
};

/// Ticks a second: XELA, wrench and joints each tick, the pose every other.
const RATE_HZ: u64 = 100;

const SEP: &str =
    "================================================================================\n";

struct Topic {
    name: &'static str,
    ros1_type: &'static str,
    ros2_type: &'static str,
    /// The root message's fields (ROS 1 spelling: `Header`, `time`).
    fields: &'static str,
    /// The messages it uses, (ROS 1 name, ROS 1 fields).
    deps: &'static [(&'static str, &'static str)],
    /// The type's MD5 as `rosbag record` stores it (XELA's is a stand-in: no reader checks it).
    md5: &'static str,
}

const HEADER1: (&str, &str) = ("std_msgs/Header", "uint32 seq\ntime stamp\nstring frame_id\n");
const VECTOR3: (&str, &str) = ("geometry_msgs/Vector3", "float64 x\nfloat64 y\nfloat64 z\n");

const TOPICS: [Topic; 5] = [
    Topic {
        name: "/xServTopic",
        ros1_type: "xela_server_ros/SensStream",
        ros2_type: "xela_server_ros2/msg/SensStream",
        fields: "SensorFull[] sensors\n",
        deps: &[
            (
                "xela_server_ros/SensorFull",
                "float64 time\nstring model\nuint8 sensor_pos\nTaxel[] taxels\nForces[] forces\nfloat32[] temps\n",
            ),
            ("xela_server_ros/Taxel", "uint16 x\nuint16 y\nuint16 z\n"),
            ("xela_server_ros/Forces", "float32 x\nfloat32 y\nfloat32 z\n"),
        ],
        md5: "4b7ef4a6c1e3b5a9d2f8e0c7a6b5d4e3",
    },
    Topic {
        name: "/ft_sensor/wrench",
        ros1_type: "geometry_msgs/WrenchStamped",
        ros2_type: "geometry_msgs/msg/WrenchStamped",
        fields: "Header header\nWrench wrench\n",
        deps: &[
            HEADER1,
            ("geometry_msgs/Wrench", "Vector3 force\nVector3 torque\n"),
            VECTOR3,
        ],
        md5: "d78d3cb249ce23087ade7e7d0c40cfa7",
    },
    Topic {
        name: "/ee_pose",
        ros1_type: "geometry_msgs/PoseStamped",
        ros2_type: "geometry_msgs/msg/PoseStamped",
        fields: "Header header\nPose pose\n",
        deps: &[
            HEADER1,
            ("geometry_msgs/Pose", "Point position\nQuaternion orientation\n"),
            ("geometry_msgs/Point", "float64 x\nfloat64 y\nfloat64 z\n"),
            ("geometry_msgs/Quaternion", "float64 x\nfloat64 y\nfloat64 z\nfloat64 w\n"),
        ],
        md5: "d3812c3cbc69362b77dc0b19b345f8f5",
    },
    Topic {
        name: "/joint_states",
        ros1_type: "sensor_msgs/JointState",
        ros2_type: "sensor_msgs/msg/JointState",
        fields: "Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n",
        deps: &[HEADER1],
        md5: "3066dcd76a6cfaef579bd0f34173e9fd",
    },
    Topic {
        name: "/episode",
        ros1_type: "std_msgs/String",
        ros2_type: "std_msgs/msg/String",
        fields: "string data\n",
        deps: &[],
        md5: "992ce8a1687cec8c8bd883ec73ca41d1",
    },
];

const XELA: usize = 0;
const WRENCH: usize = 1;
const POSE: usize = 2;
const JOINTS: usize = 3;
const EPISODE: usize = 4;

const JOINT_NAMES: [&str; 7] = [
    "panda_joint1",
    "panda_joint2",
    "panda_joint3",
    "panda_joint4",
    "panda_joint5",
    "panda_joint6",
    "panda_joint7",
];

/// The ROS 1 definition as `rosbag record` stores it: the root's fields, then each message used.
fn ros1_definition(t: &Topic) -> String {
    let mut s = t.fields.to_owned();
    for (name, fields) in t.deps {
        s += &format!("{SEP}MSG: {name}\n{fields}");
    }
    s
}

/// The ROS 2 definition as rosbag2 stores it: ROS 2's Header (no sequence number, a
/// `builtin_interfaces/Time` stamp, its package named) and the Time message among the dependencies, the XELA
/// messages in their ROS 2 package.
fn ros2_definition(t: &Topic) -> String {
    // ROS 1 resolves a bare `Header` to std_msgs's; ROS 2 names its package.
    let ros2 = |fields: &str| {
        fields
            .replace("uint32 seq\ntime stamp\n", "builtin_interfaces/Time stamp\n")
            .replace("Header header\n", "std_msgs/Header header\n")
    };
    let mut s = ros2(t.fields);
    let mut has_header = false;
    for (name, fields) in t.deps {
        let name = name.replace("xela_server_ros/", "xela_server_ros2/");
        s += &format!("{SEP}MSG: {name}\n{}", ros2(fields));
        has_header |= name == HEADER1.0;
    }
    if has_header {
        s += &format!("{SEP}MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n");
    }
    s
}

/// One message serialised both ways.
struct Message {
    topic: usize,
    log_time: u64,
    ros1: Vec<u8>,
    cdr: Vec<u8>,
}

/// A serialiser writing ROS 1 and CDR (little-endian, XCDR1) bytes of the same values at once.
struct Both {
    ros1: Vec<u8>,
    cdr: Vec<u8>,
}

impl Both {
    fn new() -> Self {
        Self { ros1: Vec::with_capacity(512), cdr: [0, 1, 0, 0].into() }
    }
    fn align(&mut self, n: usize) {
        while (self.cdr.len() - 4) % n != 0 {
            self.cdr.push(0);
        }
    }
    fn bytes(&mut self, align: usize, le: &[u8]) {
        self.align(align);
        self.ros1.extend_from_slice(le);
        self.cdr.extend_from_slice(le);
    }
    fn u8(&mut self, v: u8) {
        self.bytes(1, &[v]);
    }
    fn u16(&mut self, v: u16) {
        self.bytes(2, &v.to_le_bytes());
    }
    fn u32(&mut self, v: u32) {
        self.bytes(4, &v.to_le_bytes());
    }
    fn f32(&mut self, v: f32) {
        self.bytes(4, &v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.bytes(8, &v.to_le_bytes());
    }
    /// ROS 1: u32 length and the bytes; CDR: the length counting a NUL, the bytes and the NUL.
    fn string(&mut self, s: &str) {
        self.ros1.extend_from_slice(&(s.len() as u32).to_le_bytes());
        self.ros1.extend_from_slice(s.as_bytes());
        self.align(4);
        self.cdr.extend_from_slice(&(s.len() as u32 + 1).to_le_bytes());
        self.cdr.extend_from_slice(s.as_bytes());
        self.cdr.push(0);
    }
    /// A `std_msgs/Header`: ROS 1 has a sequence number and unsigned seconds, ROS 2 neither.
    fn header(&mut self, seq: u32, stamp: u64, frame: &str) {
        self.ros1.extend_from_slice(&seq.to_le_bytes());
        let (sec, nsec) = ((stamp / 1_000_000_000) as u32, (stamp % 1_000_000_000) as u32);
        self.u32(sec);
        self.u32(nsec);
        self.string(frame);
    }
    fn f64s(&mut self, values: &[f64]) {
        self.u32(values.len() as u32);
        for &v in values {
            self.f64(v);
        }
    }
    fn done(self, topic: usize, log_time: u64) -> Message {
        Message { topic, log_time, ros1: self.ros1, cdr: self.cdr }
    }
}

struct Rng(u64);
impl Rng {
    fn f(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The session's messages in log-time order, `seconds` long.
fn messages(seconds: u64) -> impl Iterator<Item = Message> {
    let mut rng = Rng(0x7a5e1);
    let t0 = 1_717_171_717_000_000_000u64;
    let ticks = seconds * RATE_HZ;
    let mut q = [0.0f64, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];
    (0..ticks).flat_map(move |tick| {
        let t = t0 + tick * (1_000_000_000 / RATE_HZ);
        let mut out = Vec::with_capacity(5);
        let seq = tick as u32;
        // An episode a minute: its start at the minute, its end 59.95 s later.
        let minute = tick % (60 * RATE_HZ);
        let episode = tick / (60 * RATE_HZ);
        if minute == 0 || minute == 60 * RATE_HZ - 5 {
            let mut m = Both::new();
            let word = if minute == 0 { "episode_start" } else { "episode_end" };
            m.string(&format!("{word} {episode}"));
            out.push(m.done(EPISODE, t));
        }
        let mut m = Both::new();
        m.u32(1);
        m.f64(t as f64 / 1e9);
        m.string("uSPa44");
        m.u8(1);
        m.u32(16);
        for _ in 0..48 {
            m.u16(30000 + (rng.f() * 9000.0) as u16);
        }
        m.u32(16);
        for _ in 0..48 {
            m.f32((rng.f() * 2.0 - 1.0) as f32);
        }
        m.u32(16);
        for _ in 0..16 {
            m.f32((29.3 + rng.f()) as f32);
        }
        out.push(m.done(XELA, t + 500_000));

        let mut m = Both::new();
        m.header(seq, t + 1_000_000, "");
        m.u32(7);
        for name in JOINT_NAMES {
            m.string(name);
        }
        let mut velocity = [0.0; 7];
        for (q, v) in q.iter_mut().zip(&mut velocity) {
            *v = (rng.f() - 0.5) * 0.2;
            *q += *v / RATE_HZ as f64;
        }
        m.f64s(&q);
        m.f64s(&velocity);
        let effort: Vec<f64> = (0..7).map(|_| (rng.f() - 0.5) * 40.0).collect();
        m.f64s(&effort);
        out.push(m.done(JOINTS, t + 1_300_000));

        let mut m = Both::new();
        m.header(seq, t + 3_000_000, "ft_sensor_link");
        for _ in 0..6 {
            m.f64(rng.f() * 10.0 - 5.0);
        }
        out.push(m.done(WRENCH, t + 3_300_000));

        if tick % 2 == 0 {
            let mut m = Both::new();
            m.header(seq / 2, t + 4_000_000, "base_link");
            for _ in 0..7 {
                m.f64(rng.f());
            }
            out.push(m.done(POSE, t + 4_200_000));
        }
        out
    })
}

/// A rosbag2 MCAP of the session, as `ros2 bag record -s mcap` writes it. Messages written.
pub fn write_mcap(path: &Path, seconds: u64) -> u64 {
    let options =
        mcap::WriteOptions::new().profile("ros2").library("rosbag2").chunk_size(Some(768 * 1024));
    let mut w = zstd_mcap(path, options);
    let qos = "- history: 3\n  depth: 0\n  reliability: 1\n  durability: 2\n  deadline:\n    sec: 9223372036\n    nsec: 854775807\n  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n  liveliness: 1\n  liveliness_lease_duration:\n    sec: 9223372036\n    nsec: 854775807\n  avoid_ros_namespace_conventions: false\n";
    let channels: Vec<u16> = TOPICS
        .iter()
        .map(|t| {
            let schema =
                w.add_schema(t.ros2_type, "ros2msg", ros2_definition(t).as_bytes()).unwrap();
            let meta = BTreeMap::from([("offered_qos_profiles".to_owned(), qos.to_owned())]);
            w.add_channel(schema, t.name, "cdr", &meta).unwrap()
        })
        .collect();
    let mut sequence = [0u32; TOPICS.len()];
    let mut n = 0;
    for m in messages(seconds) {
        sequence[m.topic] += 1;
        let header = mcap::records::MessageHeader {
            channel_id: channels[m.topic],
            sequence: sequence[m.topic],
            log_time: m.log_time,
            publish_time: m.log_time,
        };
        w.write_to_known_channel(&header, &m.cdr).unwrap();
        n += 1;
    }
    let yaml = format!(
        "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n  duration:\n    nanoseconds: {}\n  message_count: {n}\n",
        seconds * 1_000_000_000
    );
    w.write_metadata(&mcap::records::Metadata {
        name: "rosbag2".into(),
        metadata: BTreeMap::from([("serialized_metadata".to_owned(), yaml)]),
    })
    .unwrap();
    w.finish().unwrap();
    n
}

/// A rosbag2 `.db3` of the session, with rosbag2's tables. Messages written.
pub fn write_db3(path: &Path, seconds: u64) -> u64 {
    let mut conn = rusqlite::Connection::open(path).unwrap();
    conn.execute_batch(
        "PRAGMA journal_mode=OFF; PRAGMA synchronous=OFF;
         CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);
         INSERT INTO schema VALUES (4, 'jazzy');
         CREATE TABLE metadata(id INTEGER PRIMARY KEY, metadata_version INTEGER NOT NULL, metadata TEXT NOT NULL);
         CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL, type_description_hash TEXT NOT NULL);
         CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, timestamp INTEGER NOT NULL, data BLOB NOT NULL);
         CREATE TABLE message_definitions(id INTEGER PRIMARY KEY, topic_type TEXT NOT NULL, encoding TEXT NOT NULL, encoded_message_definition TEXT NOT NULL, type_description_hash TEXT NOT NULL);
         CREATE INDEX timestamp_idx ON messages (timestamp ASC);",
    )
    .unwrap();
    for (i, t) in TOPICS.iter().enumerate() {
        conn.execute(
            "INSERT INTO topics VALUES (?1, ?2, ?3, 'cdr', '', '')",
            rusqlite::params![i as i64 + 1, t.name, t.ros2_type],
        )
        .unwrap();
        conn.execute(
            "INSERT INTO message_definitions VALUES (?1, ?2, 'ros2msg', ?3, '')",
            rusqlite::params![i as i64 + 1, t.ros2_type, ros2_definition(t)],
        )
        .unwrap();
    }
    let tx = conn.transaction().unwrap();
    let mut n = 0;
    {
        let mut st = tx
            .prepare("INSERT INTO messages(topic_id, timestamp, data) VALUES (?1, ?2, ?3)")
            .unwrap();
        for m in messages(seconds) {
            st.execute(rusqlite::params![m.topic as i64 + 1, m.log_time as i64, m.cdr]).unwrap();
            n += 1;
        }
    }
    tx.commit().unwrap();
    n
}

/// A ROS1 bag of the session with lz4 chunks, as `rosbag record --lz4` writes it. Messages
/// written.
pub fn write_bag(path: &Path, seconds: u64) -> u64 {
    const CHUNK: usize = 768 * 1024;
    let mut f = BufWriter::new(std::fs::File::create(path).unwrap());
    f.write_all(b"#ROSBAG V2.0\n").unwrap();
    let header_pos = f.stream_position().unwrap();
    let connections = TOPICS.len() as u32;
    f.write_all(&bag_header(0, connections, 0)).unwrap();

    struct Open {
        data: Vec<u8>,
        /// Per connection, (time, offset in the chunk) of each message.
        index: Vec<Vec<(u64, u32)>>,
        start: u64,
        end: u64,
    }
    let fresh = || Open {
        data: Vec::with_capacity(CHUNK + 4096),
        index: vec![Vec::new(); TOPICS.len()],
        start: u64::MAX,
        end: 0,
    };
    let mut chunk = fresh();
    let mut infos: Vec<ChunkInfo> = Vec::new();
    let mut flush = |f: &mut BufWriter<std::fs::File>, chunk: &mut Open| {
        let pos = f.stream_position().unwrap();
        let mut out = Vec::new();
        chunk_record(&mut out, &chunk.data);
        let mut counts = Vec::new();
        for (conn, entries) in chunk.index.iter().enumerate() {
            if entries.is_empty() {
                continue;
            }
            let data: Vec<u8> = entries
                .iter()
                .flat_map(|&(t, offset)| [time(t), offset.to_le_bytes().to_vec()].concat())
                .collect();
            record(
                &mut out,
                &[
                    ("op", vec![4]),
                    ("ver", 1u32.to_le_bytes().to_vec()),
                    ("conn", (conn as u32).to_le_bytes().to_vec()),
                    ("count", (entries.len() as u32).to_le_bytes().to_vec()),
                ],
                &data,
            );
            counts.push((conn as u32, entries.len() as u32));
        }
        f.write_all(&out).unwrap();
        infos.push(ChunkInfo { pos, start: chunk.start, end: chunk.end, counts });
        *chunk = fresh();
    };
    let mut n = 0;
    for m in messages(seconds) {
        if chunk.index[m.topic].is_empty() {
            connection(&mut chunk.data, m.topic);
        }
        let offset = chunk.data.len() as u32;
        record(
            &mut chunk.data,
            &[
                ("op", vec![2]),
                ("conn", (m.topic as u32).to_le_bytes().to_vec()),
                ("time", time(m.log_time)),
            ],
            &m.ros1,
        );
        chunk.index[m.topic].push((m.log_time, offset));
        chunk.start = chunk.start.min(m.log_time);
        chunk.end = chunk.end.max(m.log_time);
        n += 1;
        if chunk.data.len() >= CHUNK {
            flush(&mut f, &mut chunk);
        }
    }
    if !chunk.data.is_empty() {
        flush(&mut f, &mut chunk);
    }
    let index_pos = f.stream_position().unwrap();
    let mut index = Vec::new();
    for i in 0..TOPICS.len() {
        connection(&mut index, i);
    }
    chunk_info_records(&mut index, &infos);
    f.write_all(&index).unwrap();
    f.seek(SeekFrom::Start(header_pos)).unwrap();
    f.write_all(&bag_header(index_pos, connections, infos.len() as u32)).unwrap();
    f.flush().unwrap();
    n
}

/// A connection record as rosbag writes it: the topic in the header, the type, its MD5, the
/// definition, the recorder's caller id and latching in the data.
fn connection(out: &mut Vec<u8>, i: usize) {
    let t = &TOPICS[i];
    let mut data = Vec::new();
    field(&mut data, "topic", t.name.as_bytes());
    field(&mut data, "type", t.ros1_type.as_bytes());
    field(&mut data, "md5sum", t.md5.as_bytes());
    field(&mut data, "message_definition", ros1_definition(t).as_bytes());
    field(&mut data, "callerid", b"/record_1717171717");
    field(&mut data, "latching", b"0");
    record(
        out,
        &[
            ("op", vec![7]),
            ("conn", (i as u32).to_le_bytes().to_vec()),
            ("topic", t.name.as_bytes().to_vec()),
        ],
        &data,
    );
}
