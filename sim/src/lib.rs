//! taxel-sim: MuJoCo environments of taxel. First seed 000's tactile retrieval ([`retrieval`]):
//! a tool stick with a XELA 4×4 pad ([`pad`]) pushes one of the paper's twenty objects
//! ([`objects`]) through a gap, with the paper's hybrid action, observation and reward; its
//! heuristic planner ([`heuristic`]); and episodes recorded as MCAP of ROS 2 messages
//! ([`record`]), which `taxel ingest` and `taxel build` read as any lab recording.
//!
//! MuJoCo 3.17 comes from the PyPI wheel (`scripts/setup.sh`), linked through mujoco-rs.
//!
//! ```no_run
//! use taxel_env::{Env, Policy};
//! use taxel_sim::heuristic::Heuristic;
//! use taxel_sim::retrieval::{info, Options, Retrieval};
//!
//! let mut env = Retrieval::new(Options { objects: vec![5], ..Options::default() })?;
//! let (mut planner, mut observation) = (Heuristic, env.reset(0));
//! let last = loop {
//!     let step = env.step(&planner.act(&observation)?)?;
//!     if step.terminated || step.truncated {
//!         break step;
//!     }
//!     observation = step.observation;
//! };
//! println!("advanced {} mm", last.info[info::ADVANCE_MM]);
//! # Ok::<(), taxel_env::Error>(())
//! ```

// The scene: objects, the tactile pad, the MJCF model.
pub mod objects;
pub mod pad;
pub mod scene;
// The environment and its planner.
pub mod heuristic;
pub mod retrieval;
mod registry;
// Recording episodes as MCAP.
pub mod cdr;
pub mod record;

pub use registry::register;
