//! taxel-sim: MuJoCo environments of taxel. First seed 000's tactile retrieval ([`retrieval`]):
//! a tool stick with a XELA 4×4 pad ([`pad`]) pushes one of the paper's twenty objects
//! ([`objects`]) through a gap, with the paper's hybrid action, observation and reward; its
//! heuristic planner ([`heuristic`]); and episodes recorded as MCAP of ROS 2 messages
//! ([`record`]), which `taxel ingest` and `taxel build` read as any lab recording.
//!
//! MuJoCo 3.17 comes from the PyPI wheel (`scripts/setup.sh`), linked through mujoco-rs.

pub mod cdr;
pub mod heuristic;
pub mod objects;
pub mod pad;
pub mod record;
pub mod retrieval;
pub mod scene;

/// Adds the simulator's environments to `registry`.
pub fn register(registry: &mut taxel_env::Registry) -> Result<(), taxel_env::Error> {
    registry.register(retrieval::entry())
}
