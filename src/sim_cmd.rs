//! `taxel sim`: the MuJoCo simulator's objects, and episodes recorded as MCAP.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use taxel_env::EnvOptions;
use taxel_sim::objects::{Shape, CATALOGUE};
use taxel_sim::record::{record, RecordOptions};
use taxel_sim::retrieval::{Options, Retrieval};

use crate::output::Printer;

#[derive(Subcommand)]
pub enum SimCommand {
    /// The objects of seed 000's experiments (Obj-1..20) as the simulator models them.
    Objects {
        /// Also write each object's scene as MJCF (obj-01.xml ...) into this folder, for
        /// MuJoCo's own viewer (`python -m mujoco.viewer --mjcf obj-18.xml`).
        #[arg(long)]
        mjcf: Option<PathBuf>,
    },
    /// Run a policy in the retrieval task and record its episodes as MCAP (ROS 2 messages),
    /// for `taxel ingest` and `taxel build` (examples/retrieval_build.toml).
    Record(RecordArgs),
}

#[derive(Args)]
pub struct RecordArgs {
    /// Object ids, e.g. 1-4 (cuboids), 5-8 (cylinders), 9-20 (the unseen test set).
    #[arg(long, default_value = "1-4")]
    pub objects: String,
    /// Further environment settings, KEY=VALUE: goal=curriculum|MM, primitive=on|off, noise=on|off.
    #[arg(long = "env-option", value_name = "KEY=VALUE")]
    pub env_options: Vec<String>,
    /// heuristic (the planner of IV-B), random, or a run directory written by `taxel train`.
    #[arg(long, default_value = "heuristic")]
    pub policy: String,
    /// Probability of a uniformly random action at each decision.
    #[arg(long, default_value_t = 0.0)]
    pub epsilon: f64,
    /// σ of Gaussian noise on the policy's actions (clipped to [-1, 1]).
    #[arg(long, default_value_t = 0.0)]
    pub noise: f64,
    #[arg(long, default_value_t = 10)]
    pub episodes: usize,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(command: SimCommand, out: &Printer) -> Result<()> {
    match command {
        SimCommand::Objects { mjcf } => {
            if let Some(dir) = &mjcf {
                std::fs::create_dir_all(dir)
                    .with_context(|| format!("creating {}", dir.display()))?;
                for o in CATALOGUE.iter() {
                    let path = dir.join(format!("obj-{:02}.xml", o.id));
                    taxel_datasets::output::write_file(
                        &path,
                        taxel_sim::scene::mjcf(
                            o,
                            taxel_sim::scene::PAD_FACE_M + 0.005 + o.half_length(),
                            0.0,
                            0.0,
                        )
                        .as_bytes(),
                    )?;
                }
            }
            let rows: Vec<_> = CATALOGUE
                .iter()
                .map(|o| serde_json::json!({"id": o.id, "name": o.name, "kind": o.kind(), "shape": format!("{:?}", o.shape), "mass_kg": o.mass_kg, "friction": o.friction, "set": if o.id <= 8 { "train" } else { "test" }}))
                .collect();
            out.print(&rows, |_| {
                CATALOGUE
                    .iter()
                    .map(|o| {
                        let shape = match o.shape {
                            Shape::Cuboid { x, y, z } => {
                                format!("cuboid {:.0}×{:.0}×{:.0} mm", x * 1e3, y * 1e3, z * 1e3)
                            }
                            Shape::LyingCylinder { radius, length } => format!(
                                "lying cylinder r {:.0} mm, {:.0} mm long",
                                radius * 1e3,
                                length * 1e3
                            ),
                            Shape::UprightCylinder { radius, height } => format!(
                                "upright cylinder r {:.0} mm, {:.0} mm tall",
                                radius * 1e3,
                                height * 1e3
                            ),
                            Shape::Sphere { radius } => format!("sphere r {:.0} mm", radius * 1e3),
                            Shape::Mug { radius, height, .. } => format!(
                                "mug r {:.0} mm, {:.0} mm tall, handle",
                                radius * 1e3,
                                height * 1e3
                            ),
                        };
                        format!(
                            "Obj-{:<2} {:<5} {:<24} {shape}, {:.2} kg, μ {:.2}",
                            o.id,
                            if o.id <= 8 { "train" } else { "test" },
                            o.name,
                            o.mass_kg,
                            o.friction
                        )
                    })
                    .collect::<Vec<_>>()
                    .join("\n")
            })
        }
        SimCommand::Record(a) => record_cmd(a, out),
    }
}

fn record_cmd(a: RecordArgs, out: &Printer) -> Result<()> {
    let mut settings = EnvOptions::parse(&a.env_options)?;
    settings.set("objects", a.objects.clone());
    let mut env = Retrieval::new(Options::parse(&settings)?)?;
    let mut policy = crate::rl_cmd::behaviour(
        &crate::environments(),
        &a.policy,
        "retrieval",
        &env,
        &settings,
        a.seed,
    )?;
    let bar = crate::progress::bar(a.episodes as u64, "recording episodes", false);
    let options =
        RecordOptions { episodes: a.episodes, seed: a.seed, epsilon: a.epsilon, noise: a.noise };
    let recorded = record(&mut env, policy.as_mut(), &options, &a.out, |_| bar.inc(1))
        .with_context(|| format!("recording into {}", a.out.display()))?;
    bar.finish_and_clear();
    let successes = recorded.episodes.iter().filter(|e| e.success).count();
    let goals = recorded.episodes.iter().filter(|e| e.goal_reached).count();
    let summary = serde_json::json!({
        "path": recorded.path,
        "messages": recorded.messages,
        "episodes": recorded.episodes.iter().map(|e| serde_json::json!({"object_id": e.object_id, "decisions": e.decisions, "duration_s": e.duration_s, "advance_mm": e.advance_mm, "return": e.return_, "goal_reached": e.goal_reached, "success": e.success})).collect::<Vec<_>>(),
    });
    out.print(&summary, |_| {
        format!(
            "wrote {} ({} episodes, {} messages) of {}; goal reached in {goals}, retrieved (100 mm in 60 s) in {successes}",
            recorded.path.display(),
            recorded.episodes.len(),
            recorded.messages,
            policy.describe()
        )
    })
}
