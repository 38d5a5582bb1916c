//! The build spec (TOML): output rate and clock, observation features with their field paths and
//! resampling, the action and its alignment, how episodes are cut and named, rewards and the
//! done/truncated rules. The whole spec is stored in the dataset's meta/taxel.json.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::Error;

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
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Align {
    /// The action in force at the tick (published at or before it, held until the next one).
    #[default]
    Hold,
    /// The first action published at or after the tick: what the policy did after seeing it.
    Next,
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

/// Rewards as presets of the seeds, every constant overridable, or an expression.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "preset", rename_all = "lowercase", deny_unknown_fields)]
pub enum RewardSpec {
    /// An expression over the frame columns (see `build::expr`), e.g.
    /// `"-0.1 + 5 * 1000 * (observation.x - prev(observation.x))"`.
    Expression { expr: String },
    /// Seed 001, eq. 5: r = −(ρ1 ‖p_dc‖² + ρ2 ‖d‖²) over a pressure and a distance column.
    Seed001 {
        pressure: String,
        distance: String,
        #[serde(default = "one")]
        rho1: f64,
        #[serde(default = "one")]
        rho2: f64,
    },
    /// Seed 004, eq. 3.1: r = c_R θ̇_y − c_L |z − z_d| (c_R = 0.51, c_L = 0.49, z_d = 25 mm);
    /// `curriculum` 1–5 (Table 3.2) switches the coefficients at the middle episode.
    Seed004 {
        angular_velocity: String,
        height: String,
        #[serde(default = "c_r")]
        c_r: f64,
        #[serde(default = "c_l")]
        c_l: f64,
        #[serde(default = "z_d")]
        z_d: f64,
        curriculum: Option<u8>,
    },
    /// Seed 000, eq. 1–4: r = r_t + r_o + r_f + r_g with r_t = −0.1 per step, r_o = 5.0 · the
    /// object's forward displacement this step, r_f from the maximum normal force (f_n^l = 0.2 N,
    /// f_n^h = 1.5 N, r_f^h = −10), r_g = 2.0 · d_g once the displacement reaches d_g.
    Seed000 {
        /// The object's position along the push direction (a one-value column).
        object_position: String,
        /// The tactile normal forces (the maximum over the row is used).
        normal_force: String,
        #[serde(default = "r_t")]
        r_t: f64,
        #[serde(default = "k_o")]
        k_o: f64,
        #[serde(default = "f_low")]
        f_low: f64,
        #[serde(default = "f_high")]
        f_high: f64,
        #[serde(default = "r_f_high")]
        r_f_high: f64,
        #[serde(default = "k_g")]
        k_g: f64,
        /// d_g in mm: the forward displacement from the episode's start that reaches the goal.
        #[serde(default = "d_g")]
        d_g: f64,
        /// The curriculum on terminal goals: d_g grows by 1 mm after each success, up to this.
        goal_curriculum_max: Option<f64>,
        /// Millimetres per unit of `object_position` (1000 for metres).
        #[serde(default = "mm_per_unit")]
        mm_per_unit: f64,
        /// The backward-adjust primitive: the action component a_p (index), charged r_t for each
        /// step a move of `step_mm` would need to cover a_p · `primitive_mm`.
        primitive_index: Option<usize>,
        #[serde(default = "primitive_mm")]
        primitive_mm: f64,
        #[serde(default = "step_mm")]
        step_mm: f64,
        /// A column that is nonzero when a primitive failed to re-establish contact: r_p.
        primitive_failed: Option<String>,
        #[serde(default = "r_p")]
        r_p: f64,
    },
}

fn one() -> f64 {
    1.0
}
fn c_r() -> f64 {
    0.51
}
fn c_l() -> f64 {
    0.49
}
fn z_d() -> f64 {
    0.025
}
fn r_t() -> f64 {
    -0.1
}
fn k_o() -> f64 {
    5.0
}
fn f_low() -> f64 {
    0.2
}
fn f_high() -> f64 {
    1.5
}
fn r_f_high() -> f64 {
    -10.0
}
fn k_g() -> f64 {
    2.0
}
fn d_g() -> f64 {
    20.0
}
fn mm_per_unit() -> f64 {
    1000.0
}
fn primitive_mm() -> f64 {
    30.0
}
fn step_mm() -> f64 {
    0.5
}
fn r_p() -> f64 {
    -10.0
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
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let spec: Self = toml::from_str(&text).map_err(|e| Error::malformed(path, e.span().map_or(0, |s| s.start as u64), "a build spec (TOML)", e.message().to_owned()))?;
        if spec.fps == 0 {
            return Err(Error::malformed(path, 0, "fps > 0", "fps = 0"));
        }
        Ok(spec)
    }
}
