//! taxel-ingest: recordings (MCAP, ROS1 bags, rosbag2 directories) into topic tables, every
//! message decoded from the definition embedded in the file itself and written losslessly as
//! one Parquet table per topic through taxel-topics, which owns that output's contract and its
//! typed reader. Simulator logs are taxel-simlog's.
//!
//! ```no_run
//! use std::path::{Path, PathBuf};
//! use taxel_ingest::ingest::{ingest, IngestOptions};
//! use taxel_topics::reader::TopicTables;
//!
//! let options = IngestOptions { topics: None, recover: false, jobs: 2, msg_path: None };
//! let out = Path::new("out/topics/run");
//! let recording = ingest(&[PathBuf::from("run.mcap")], out, &options, &mut |_, _| {})?;
//! println!("{} messages", recording.message_count);
//! for topic in TopicTables::open(out)?.topics() {
//!     println!("{topic}");
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod error;
pub mod limits;
// Containers: the records of each file format.
mod decompress;
pub mod sqlite_pages;
pub mod container;
// Message definitions, from the file or a library of them.
pub mod msgdef;
pub mod msglib;
pub mod rosbag1;
pub mod rosbag2;
pub mod mcap;
// Messages into columns, columns into topic tables.
pub mod decode;
pub mod tables;
pub mod pipeline;
pub mod ingest;
pub mod inspect;

pub use error::{Damage, Error};
