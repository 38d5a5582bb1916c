//! The ROS 2 messages a recording carries, serialised as CDR (little-endian, XCDR1 with its
//! 4-byte encapsulation header; every primitive aligned to its size from the header's end), and
//! their `ros2msg` schema texts as rosbag2 and mcap-ros2-support write them.

/// A CDR payload under construction.
pub struct Cdr {
    buf: Vec<u8>,
}

const HEADER: [u8; 4] = [0, 1, 0, 0];

impl Cdr {
    pub fn new() -> Self {
        Self { buf: HEADER.to_vec() }
    }

    fn align(&mut self, n: usize) {
        while !(self.buf.len() - HEADER.len()).is_multiple_of(n) {
            self.buf.push(0);
        }
    }

    pub fn u8(&mut self, v: u8) -> &mut Self {
        self.buf.push(v);
        self
    }

    pub fn u16(&mut self, v: u16) -> &mut Self {
        self.align(2);
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }

    pub fn u32(&mut self, v: u32) -> &mut Self {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }

    pub fn i32(&mut self, v: i32) -> &mut Self {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }

    pub fn f32(&mut self, v: f32) -> &mut Self {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }

    pub fn f64(&mut self, v: f64) -> &mut Self {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }

    /// Length with the terminating NUL, the bytes, the NUL.
    pub fn string(&mut self, s: &str) -> &mut Self {
        self.u32(s.len() as u32 + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
        self
    }

    /// `builtin_interfaces/Time` from nanoseconds since the epoch.
    pub fn time(&mut self, ns: u64) -> &mut Self {
        self.i32((ns / 1_000_000_000) as i32).u32((ns % 1_000_000_000) as u32)
    }

    pub fn finish(&mut self) -> Vec<u8> {
        std::mem::replace(&mut self.buf, HEADER.to_vec())
    }
}

impl Default for Cdr {
    fn default() -> Self {
        Self::new()
    }
}

const SEPARATOR: &str =
    "================================================================================\n";

pub fn string() -> (&'static str, String) {
    ("std_msgs/msg/String", "string data\n".into())
}

pub fn pose_stamped() -> (&'static str, String) {
    (
        "geometry_msgs/msg/PoseStamped",
        format!(
            "std_msgs/Header header\ngeometry_msgs/Pose pose\n{SEPARATOR}MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n{SEPARATOR}MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n{SEPARATOR}MSG: geometry_msgs/Pose\ngeometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n{SEPARATOR}MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n{SEPARATOR}MSG: geometry_msgs/Quaternion\nfloat64 x\nfloat64 y\nfloat64 z\nfloat64 w\n"
        ),
    )
}

pub fn float32_multi_array() -> (&'static str, String) {
    (
        "std_msgs/msg/Float32MultiArray",
        format!("std_msgs/MultiArrayLayout layout\nfloat32[] data\n{SEPARATOR}MSG: std_msgs/MultiArrayLayout\nstd_msgs/MultiArrayDimension[] dim\nuint32 data_offset\n{SEPARATOR}MSG: std_msgs/MultiArrayDimension\nstring label\nuint32 size\nuint32 stride\n"),
    )
}

/// The message of XELA's ROS 2 server (`xela_server_ros`), one `SensorFull` per patch.
pub fn xela_sens_stream() -> (&'static str, String) {
    (
        "xela_server_ros/msg/SensStream",
        format!(
            "xela_server_ros/SensorFull[] sensors\n{SEPARATOR}MSG: xela_server_ros/SensorFull\nfloat64 time\nstring model\nuint8 sensor_pos\nxela_server_ros/Taxel[] taxels\nxela_server_ros/Forces[] forces\nfloat32[] temps\n{SEPARATOR}MSG: xela_server_ros/Taxel\nuint16 x\nuint16 y\nuint16 z\n{SEPARATOR}MSG: xela_server_ros/Forces\nfloat32 x\nfloat32 y\nfloat32 z\n"
        ),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bytes rosbags' serializer gives for `std_msgs/msg/String("hi")` and a header stamp.
    #[test]
    fn strings_and_alignment_follow_xcdr1() {
        assert_eq!(Cdr::new().string("hi").finish(), [0, 1, 0, 0, 3, 0, 0, 0, b'h', b'i', 0]);
        // u8 then f64: seven bytes of padding, counted from after the header.
        assert_eq!(Cdr::new().u8(1).f64(0.0).finish().len(), 4 + 8 + 8);
        assert_eq!(
            Cdr::new().time(1_500_000_002).finish(),
            [0, 1, 0, 0, 1, 0, 0, 0, 2, 0x65, 0xcd, 0x1d]
        );
    }
}
