//! taxel-ingest: recordings (MCAP, ROS1 bags, rosbag2 directories, simulator logs) into topic
//! tables, and topic tables into aligned datasets.

pub mod error;

pub use error::Error;
