//! taxel-ingest: recordings (MCAP, ROS1 bags, rosbag2 directories, simulator logs) into topic
//! tables: every message decoded from the definition embedded in the file itself, written
//! losslessly as one Parquet table per topic.

pub mod container;
pub mod decode;
pub mod error;
pub mod ingest;
pub mod inspect;
pub mod mcap;
pub mod msgdef;
pub mod pipeline;
pub mod recording;
pub mod rosbag1;
pub mod rosbag2;
pub mod build;
pub mod sim;
pub mod tables;

pub use error::Error;
