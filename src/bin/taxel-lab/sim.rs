//! `taxel sim`: the MuJoCo simulator's objects, and episodes recorded as MCAP.

use anyhow::{Context, Result};
use taxel_env::EnvOptions;
use taxel_sim::objects::{Shape, CATALOGUE};
use taxel_sim::record::{record, RecordOptions};
use taxel_sim::retrieval::{Options, Retrieval};

use taxel::lab_args::{RecordArgs, SimCommand};
use taxel::output::Printer;

pub fn run(command: SimCommand, out: &Printer) -> Result<()> {
    match command {
        SimCommand::Objects { mjcf } => {
            if let Some(dir) = &mjcf {
                std::fs::create_dir_all(dir)
                    .with_context(|| format!("creating {}", dir.display()))?;
                for o in CATALOGUE.iter() {
                    let path = dir.join(format!("obj-{:02}.xml", o.id));
                    taxel_storage::write_file(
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
    let b = &a.behaviour;
    let mut settings = EnvOptions::parse(&b.env_options)?;
    settings.set("objects", a.objects.clone());
    let mut env = Retrieval::new(Options::parse(&settings)?)?;
    let mut policy =
        crate::rl::behaviour(&crate::environments(), b, "retrieval", &env, &settings, a.seed)?;
    let bar = taxel::progress::bar(a.episodes as u64, "recording episodes", false);
    let options =
        RecordOptions { episodes: a.episodes, seed: a.seed, epsilon: b.epsilon, noise: b.noise };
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
