//! taxel-demo: the main job (`taxel demo`), seed 000's loop end to end on the MuJoCo simulator,
//! then seed 003's affordance cross-validation, written up as `REPORT.md` with its plots.
//!
//! 1. Experience on the cuboids (Obj-1..4) and the cylinders (Obj-5..8), recorded as MCAP as a
//!    robot would record it. The seed trains SAC online on the robot; on CPU cores online SAC
//!    in the simulator is too slow for the demo's budget (the backward adjustments of an
//!    exploring policy are long; measured: docs/benchmarks.md), so the behaviour is the
//!    heuristic planner with ε-random decisions.
//! 2. `ingest` and `build` (the bundled `examples/retrieval_build.toml`): two datasets with the
//!    seed-000 observation and reward.
//! 3. `merge` (focused training), then SAC, SAC+CQL and behaviour cloning (the baseline of what
//!    the data holds) trained offline on the merged buffer, with no simulator interaction.
//! 4. Every policy and the heuristic on the training objects and the twelve unseen ones: Table II.
//! 5. Optionally the ablation of IV-C (no backward adjustment) and IV-D (no curriculum: the
//!    environment steps to the first goal of online SAC).
//! 6. The affordance networks under five-fold cross-validation on the synthetic test bed.
//!
//! ```no_run
//! use std::path::Path;
//! use taxel_demo::{run, DemoOptions};
//!
//! let options = DemoOptions::quick(Path::new("out/demo"));
//! let report = run(&options, &mut |step| eprintln!("{step}"))?;
//! println!("{} ({:.0} s)", report.report.display(), report.seconds);
//! # Ok::<(), taxel_demo::Error>(())
//! ```

mod error;
mod options;
mod results;
mod report;
mod job;

pub use error::Error;
pub use job::{run, BUILD_SPEC};
pub use options::DemoOptions;
pub use results::{CurriculumAblation, DemoReport, Evaluation, SetResult, TrainedPolicy, Trials};
