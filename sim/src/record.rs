//! Episodes recorded as a lab's robot would record them: one MCAP file (the `mcap` crate's
//! writer, zstd chunks) of ROS 2 CDR messages with `ros2msg` schemas, so that `taxel ingest` and
//! `taxel build` read them as they read any recording (`examples/retrieval_build.toml`).
//!
//! | topic | type | rate |
//! |---|---|---|
//! | `/xServTopic` | `xela_server_ros/msg/SensStream` (one uSPa44: raw values and calibrated forces, N) | 100 Hz |
//! | `/tool_pose` | `geometry_msgs/msg/PoseStamped` (the stick's tip, frame `stage`) | 100 Hz |
//! | `/object_pose` | `geometry_msgs/msg/PoseStamped` (the tracked object, the paper's OptiTrack) | 100 Hz |
//! | `/policy/observation` | `std_msgs/msg/Float32MultiArray` (what the policy saw: s = [f_n, f_x, μ_FFT], computed at 100 Hz) | per decision |
//! | `/policy/action` | `std_msgs/msg/Float32MultiArray` ([a_x, a_y, a_p], 1 ms after the observation it answers) | per decision |
//! | `/episode` | `std_msgs/msg/String` (`episode_start retrieve Obj-N <kind>: <name>`, `episode_end <outcome>`) | per episode |
//!
//! A decision that runs the backward adjustment lasts several control periods, so actions are
//! not on a fixed grid: the bundled build spec makes one frame per action (`align = "each"`).
//! After the last step the policy's answer to the final observation is published too (a
//! controller computes it before the episode manager stops it), so that the final state is a
//! frame of the dataset.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use taxel_env::{episode_seed, Action, ActionSpace, Env, Policy};
use taxel_storage::{Existing, Staged};

use crate::cdr::{self, Cdr};
use crate::retrieval::{info, Retrieval, Sample};

/// Log time of the first episode's start: 2026-01-01T00:00:00Z, so that recordings are
/// reproducible byte for byte.
const EPOCH_NS: u64 = 1_767_225_600_000_000_000;
/// Pause between episodes (the robot resets the scene).
const GAP_NS: u64 = 2_000_000_000;
/// The action follows the observation it answers by this much.
const LATENCY_NS: u64 = 1_000_000;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{path}: writing the MCAP recording: {source}")]
    Mcap { path: PathBuf, source: mcap::McapError },
    #[error(transparent)]
    Output(#[from] taxel_datasets::Error),
    /// Staged outputs: the target exists, or the output cannot be written.
    #[error(transparent)]
    Storage(#[from] taxel_storage::Error),
    #[error(transparent)]
    Env(#[from] taxel_env::Error),
}

/// How episodes are recorded.
#[derive(Clone, Debug)]
pub struct RecordOptions {
    pub episodes: usize,
    pub seed: u64,
    /// The chance of a uniformly random action instead of the policy's at each decision.
    pub epsilon: f64,
    /// σ of Gaussian noise added to every component of the policy's actions (then clipped to
    /// [−1, 1]): exploration around the behaviour rather than anywhere.
    pub noise: f64,
}

/// One recorded episode.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeSummary {
    pub object_id: u8,
    pub decisions: usize,
    pub duration_s: f64,
    pub advance_mm: f64,
    pub return_: f64,
    pub success: bool,
    /// The episode reached its terminal goal d_g.
    pub goal_reached: bool,
}

pub struct Recorded {
    pub path: PathBuf,
    pub episodes: Vec<EpisodeSummary>,
    pub messages: u64,
}

struct Channels {
    tactile: u16,
    tool: u16,
    object: u16,
    observation: u16,
    action: u16,
    /// What each decision cost: [control steps charged r_t, whether the adjustment failed].
    step: u16,
    episode: u16,
}

struct McapOut<'a> {
    writer: mcap::Writer<BufWriter<File>>,
    path: &'a Path,
    sequence: BTreeMap<u16, u32>,
    messages: u64,
}

impl McapOut<'_> {
    fn put(&mut self, channel: u16, time_ns: u64, data: &[u8]) -> Result<(), Error> {
        let sequence = self.sequence.entry(channel).or_default();
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: *sequence,
            log_time: time_ns,
            publish_time: time_ns,
        };
        *sequence += 1;
        self.messages += 1;
        self.writer
            .write_to_known_channel(&header, data)
            .map_err(|source| Error::Mcap { path: self.path.to_owned(), source })
    }

    fn channel(&mut self, topic: &str, (name, text): (&str, String)) -> Result<u16, Error> {
        let path = self.path.to_owned();
        let wrap = |source| Error::Mcap { path: path.clone(), source };
        let schema = self.writer.add_schema(name, "ros2msg", text.as_bytes()).map_err(wrap)?;
        self.writer.add_channel(schema, topic, "cdr", &BTreeMap::new()).map_err(wrap)
    }
}

fn pose(cdr: &mut Cdr, stamp_ns: u64, position: [f64; 3], orientation_wxyz: [f64; 4]) -> Vec<u8> {
    let [w, x, y, z] = orientation_wxyz;
    cdr.time(stamp_ns)
        .string("stage")
        .f64(position[0])
        .f64(position[1])
        .f64(position[2])
        .f64(x)
        .f64(y)
        .f64(z)
        .f64(w)
        .finish()
}

/// The pad's sample as XELA's server publishes it: raw 16-bit values (a linear stand-in for
/// the magnetometer counts, 32768 at rest, 1000 counts per newton) and the calibrated forces.
fn sens_stream(cdr: &mut Cdr, stamp_ns: u64, s: &Sample) -> Vec<u8> {
    cdr.u32(1).f64(stamp_ns as f64 / 1e9).string("uSPa44").u8(1);
    cdr.u32(crate::pad::TAXELS as u32);
    for t in s.tactile.chunks_exact(3) {
        for v in t {
            cdr.u16((32768.0 + 1000.0 * v).round().clamp(0.0, 65535.0) as u16);
        }
    }
    cdr.u32(crate::pad::TAXELS as u32);
    for v in &s.tactile {
        cdr.f32(*v as f32);
    }
    cdr.u32(0).finish()
}

const STEP_LABEL: &str = "charged_steps,primitive_failed";

fn float32_array(cdr: &mut Cdr, label: &str, values: &[f32]) -> Vec<u8> {
    cdr.u32(1).string(label).u32(values.len() as u32).u32(values.len() as u32).u32(0);
    cdr.u32(values.len() as u32);
    for v in values {
        cdr.f32(*v);
    }
    cdr.finish()
}

fn write_samples(
    out: &mut McapOut,
    ch: &Channels,
    cdr: &mut Cdr,
    start_ns: u64,
    samples: &[Sample],
) -> Result<(), Error> {
    for s in samples {
        let t = start_ns + (s.time_s * 1e9).round() as u64;
        out.put(ch.tactile, t, &sens_stream(cdr, t, s))?;
        // The pad faces +x: its frame is the stage's turned by +90° about z then +90° about x.
        out.put(
            ch.tool,
            t,
            &pose(cdr, t, [s.tool[0], s.tool[1], crate::scene::PAD_HEIGHT_M], [0.5, 0.5, 0.5, 0.5]),
        )?;
        out.put(ch.object, t, &pose(cdr, t, s.object_position, s.object_orientation))?;
    }
    Ok(())
}

/// Records `options.episodes` episodes of `policy` (ε-greedy with uniform actions, Gaussian noise
/// on the policy's own) into `path`
/// (written under a temporary name, renamed when complete). `progress` hears each episode.
pub fn record(
    env: &mut Retrieval,
    policy: &mut dyn Policy,
    options: &RecordOptions,
    path: &Path,
    mut progress: impl FnMut(&EpisodeSummary),
) -> Result<Recorded, Error> {
    let staged = Staged::file(path, Existing::Replace)?;
    let file =
        File::create(staged.path()).map_err(|e| taxel_datasets::Error::io(staged.path(), e))?;
    let writer = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .profile("ros2")
        .library(concat!("taxel-sim/", env!("CARGO_PKG_VERSION")))
        .create(BufWriter::new(file))
        .map_err(|source| Error::Mcap { path: path.to_owned(), source })?;
    let mut out = McapOut { writer, path, sequence: BTreeMap::new(), messages: 0 };
    let ch = Channels {
        tactile: out.channel("/xServTopic", cdr::xela_sens_stream())?,
        tool: out.channel("/tool_pose", cdr::pose_stamped())?,
        object: out.channel("/object_pose", cdr::pose_stamped())?,
        observation: out.channel("/policy/observation", cdr::float32_multi_array())?,
        action: out.channel("/policy/action", cdr::float32_multi_array())?,
        step: out.channel("/policy/step", cdr::float32_multi_array())?,
        episode: out.channel("/episode", cdr::string())?,
    };
    let space = env.action_space();
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
    let mut cdr = Cdr::new();
    let mut start_ns = EPOCH_NS;
    let mut episodes = Vec::with_capacity(options.episodes);
    for e in 0..options.episodes {
        let mut observation = env.reset(episode_seed(options.seed, e as u64));
        policy.reset();
        write_samples(&mut out, &ch, &mut cdr, start_ns, env.samples())?;
        let object = *env.object();
        let first_ns =
            start_ns + (env.samples().last().map_or(0.0, |s| s.time_s) * 1e9).round() as u64;
        out.put(
            ch.episode,
            first_ns,
            &cdr.string(&format!(
                "episode_start retrieve Obj-{} {}: {}",
                object.id,
                object.kind(),
                object.name
            ))
            .finish(),
        )?;
        // Nothing charged before the first decision: the first frame has every topic.
        out.put(ch.step, first_ns, &float32_array(&mut cdr, STEP_LABEL, &[0.0, 0.0]))?;
        // The policy's input, then its answer 1 ms later.
        let mut decide = |out: &mut McapOut,
                          cdr: &mut Cdr,
                          observation: &[f32],
                          at_ns: u64,
                          rng: &mut ChaCha8Rng|
         -> Result<Action, Error> {
            out.put(
                ch.observation,
                at_ns,
                &float32_array(cdr, "f_n[4],f_x[4],mu_fft", observation),
            )?;
            let action = if rng.random::<f64>() < options.epsilon {
                space.sample(rng)
            } else {
                match policy.act(observation)? {
                    Action::Continuous(a) if options.noise > 0.0 => Action::Continuous(
                        a.iter()
                            .map(|&v| {
                                (v as f64 + options.noise * crate::pad::normal(rng))
                                    .clamp(-1.0, 1.0) as f32
                            })
                            .collect(),
                    ),
                    a => a,
                }
            };
            out.put(
                ch.action,
                at_ns + LATENCY_NS,
                &float32_array(cdr, "a_x,a_y,a_p", &ActionSpace::to_values(&action)),
            )?;
            Ok(action)
        };
        let (mut decisions, mut return_, mut last_ns) = (0, 0.0, first_ns);
        let summary = loop {
            let action = decide(&mut out, &mut cdr, &observation, last_ns, &mut rng)?;
            let step = env.step(&action)?;
            decisions += 1;
            return_ += step.reward;
            write_samples(&mut out, &ch, &mut cdr, start_ns, env.samples())?;
            last_ns = start_ns + (step.info[info::TIME_S] * 1e9).round() as u64;
            out.put(
                ch.step,
                last_ns,
                &float32_array(
                    &mut cdr,
                    STEP_LABEL,
                    &[
                        step.info[info::CHARGED_STEPS] as f32,
                        step.info[info::PRIMITIVE_FAILED] as f32,
                    ],
                ),
            )?;
            observation = step.observation;
            if step.terminated || step.truncated || decisions >= env.max_episode_steps() {
                let success = step.info[info::SUCCESS] == 1.0;
                let outcome = if success {
                    "success"
                } else if step.terminated {
                    "goal"
                } else {
                    "timeout"
                };
                decide(&mut out, &mut cdr, &observation, last_ns, &mut rng)?;
                out.put(
                    ch.episode,
                    last_ns + 2 * LATENCY_NS,
                    &cdr.string(&format!("episode_end {outcome}")).finish(),
                )?;
                break EpisodeSummary {
                    object_id: object.id,
                    decisions,
                    duration_s: step.info[info::TIME_S],
                    advance_mm: step.info[info::ADVANCE_MM],
                    return_,
                    success,
                    goal_reached: step.terminated,
                };
            }
        };
        progress(&summary);
        start_ns = last_ns + GAP_NS;
        episodes.push(summary);
    }
    out.writer.finish().map_err(|source| Error::Mcap { path: path.to_owned(), source })?;
    let messages = out.messages;
    out.writer
        .into_inner()
        .into_inner()
        .map_err(|e| taxel_datasets::Error::io(staged.path(), e.into_error()))?;
    staged.commit()?;
    Ok(Recorded { path: path.to_owned(), episodes, messages })
}
