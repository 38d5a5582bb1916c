//! taxel-ingest: recordings (MCAP, ROS1 bags, rosbag2 directories) into topic tables, every
//! message decoded from the definition embedded in the file itself and written losslessly as
//! one Parquet table per topic, with the typed reader of those tables ([`tables::reader`]); and
//! simulator logs (Minari, D4RL, NumPy) straight into datasets ([`simlog`]).

pub mod container;
pub mod decode;
mod decompress;
pub mod error;
pub mod ingest;
pub mod inspect;
pub mod mcap;
pub mod msgdef;
pub mod msglib;
pub mod pipeline;
pub mod recording;
pub mod rosbag1;
pub mod rosbag2;
pub mod simlog;
pub mod sqlite_pages;
pub mod tables;

pub use error::Error;
