//! The build spec (TOML): output rate and clock, observation features with their field paths and
//! resampling, the action and its alignment, how episodes are cut and named, rewards and the
//! done/truncated rules. The whole spec is stored in the dataset's meta/taxel.json.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
pub use taxel_features::reward::RewardSpec;

use crate::Error;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BuildSpec {
    /// Frames per second of the output.
    pub fps: u32,
    /// `log_time`, or the field path of a header stamp (`header.stamp`) on every topic read.
    #[serde(default = "log_time")]
    pub clock: String,
    /// Recordings or `taxel ingest` outputs; the command line may add more.
    #[serde(default)]
    pub inputs: Vec<PathBuf>,
    pub episodes: Episodes,
    /// Where an episode's first tick is: at its start (`episode-start`; a feature without a sample
    /// by then is stale), or at the first time every feature and the action have one
    /// (`all-present`, the default; the delay is reported).
    #[serde(default)]
    pub first_tick: FirstTick,
    #[serde(default)]
    pub task: Task,
    #[serde(default)]
    pub observation: Vec<FeatureSpec>,
    pub action: Option<ActionSpec>,
    pub reward: Option<RewardSpec>,
    #[serde(default)]
    pub done: DoneSpec,
}

fn log_time() -> String {
    "log_time".into()
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "by", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Episodes {
    /// Start/end messages on an event topic (`/episode`: "episode_start 0", "episode_end 0");
    /// `start` and `end` are prefixes of the message text.
    Markers {
        topic: String,
        #[serde(default = "data")]
        field: String,
        start: String,
        end: String,
        /// An episode whose end marker never comes: `error`, `drop`, or `end` at the recording's end.
        #[serde(default)]
        unterminated: Unterminated,
    },
    /// A new episode wherever `topic` is silent for more than `gap` seconds.
    Gap { topic: String, gap: f64 },
    /// One episode per input file, over the time `topic` covers.
    File { topic: String },
}

fn data() -> String {
    "data".into()
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FirstTick {
    EpisodeStart,
    #[default]
    AllPresent,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Unterminated {
    #[default]
    Error,
    Drop,
    End,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub enum Task {
    /// The input file's name.
    #[default]
    FileName,
    /// The same text for every episode.
    Text(String),
    /// The text after the start marker's prefix (`episode_start push cuboid` → `push cuboid`).
    Marker,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Resample {
    /// The last sample at or before the tick: never a later one.
    #[default]
    Hold,
    /// Between the samples around the tick: uses the future, for offline analysis only.
    Linear,
    /// The closest sample, before or after.
    Nearest,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Stale {
    /// A sample older than max_age (or none before the tick) stops the build.
    #[default]
    Error,
    /// The frame keeps the last value and `<name>.valid` is false.
    Mask,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Dtype {
    #[default]
    Float32,
    Float64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FeatureSpec {
    /// The dataset column, `observation.<name>`.
    pub name: String,
    pub topic: String,
    pub field: String,
    #[serde(default)]
    pub dtype: Dtype,
    #[serde(default)]
    pub resample: Resample,
    /// Seconds after which a held sample is stale (default: no limit).
    pub max_age: Option<f64>,
    #[serde(default)]
    pub stale: Stale,
    /// An encoding computed on the topic's own samples before resampling, for encodings whose
    /// meaning depends on the sample rate; the feature then has a `<name>.valid` column.
    pub encode: Option<Encode>,
}

/// Encodings of a topic's samples at the sensor's rate.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "encoding", rename_all = "snake_case", deny_unknown_fields)]
pub enum Encode {
    /// μ_FFT of seed 000 (III-B-1) over the sum of the field's values (the taxels' shear x):
    /// the mean |X_k| / N of the bins above `cutoff_hz` over the last `window` samples. The rate is
    /// measured from the topic's times; `rate_hz`, when given, must agree with it within 5 %.
    FftSlip {
        #[serde(default = "slip_window")]
        window: usize,
        #[serde(default = "slip_cutoff")]
        cutoff_hz: f64,
        rate_hz: Option<f64>,
    },
}

fn slip_window() -> usize {
    taxel_features::slip::SlipParams::default().window
}

fn slip_cutoff() -> f64 {
    taxel_features::slip::SlipParams::default().cutoff_hz
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Align {
    /// The action in force at the tick (published at or before it, held until the next one).
    #[default]
    Hold,
    /// The first action published at or after the tick: what the policy did after seeing it.
    Next,
    /// One frame per action message, at its time, the observations held from before it: for
    /// policies that decide at irregular times (a primitive that runs for several control
    /// periods); `fps` is then nominal.
    Each,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActionSpec {
    pub topic: String,
    pub field: String,
    #[serde(default)]
    pub align: Align,
    pub max_age: Option<f64>,
}

/// When an episode ends early: terminal rules (goal reached, sensor limit) and the time limit.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DoneSpec {
    /// Seconds after the episode's start at which it is truncated (seed 000: 60 s).
    pub time_limit: Option<f64>,
    /// Terminal when any of these holds on a frame.
    #[serde(default)]
    pub terminal: Vec<Threshold>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Threshold {
    /// A column of the frame (its largest value is compared).
    pub column: String,
    pub above: Option<f64>,
    pub below: Option<f64>,
}

impl BuildSpec {
    pub fn read(path: &Path) -> Result<Self, Error> {
        let text = std::fs::read_to_string(path).map_err(|e| taxel_datasets::Error::io(path, e))?;
        let spec: Self = toml::from_str(&text)
            .map_err(|source| Error::Spec { path: path.to_owned(), source })?;
        if spec.fps == 0 {
            return Err(Error::ZeroFps { path: path.to_owned() });
        }
        Ok(spec)
    }

    /// Every topic the spec reads: the episode topic, the observations' and the action's.
    pub fn topics(&self) -> Vec<String> {
        let episodes = match &self.episodes {
            Episodes::Markers { topic, .. }
            | Episodes::Gap { topic, .. }
            | Episodes::File { topic } => topic,
        };
        let mut topics = vec![episodes.clone()];
        for t in
            self.observation.iter().map(|f| &f.topic).chain(self.action.iter().map(|a| &a.topic))
        {
            if !topics.contains(t) {
                topics.push(t.clone());
            }
        }
        topics
    }
}
