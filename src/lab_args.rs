//! The arguments of the commands that `taxel-lab` runs: the learners, their evaluation, the
//! affordance networks, the simulators and the main job. They live here, in the half of the CLI
//! that links neither libtorch nor MuJoCo, so that `taxel --help` lists every command; defaults
//! that mirror a library's are checked against it by taxel-lab's tests.

use std::path::PathBuf;

use clap::{Args, Subcommand};

/// libtorch's threads, on every command that runs networks.
#[derive(Args, Clone, Copy, Debug, Default)]
pub struct ThreadArgs {
    /// Threads of the network kernels (default: OMP_NUM_THREADS if set, else the cores this
    /// process may use by its CPU affinity and cgroup quota; more than those is lowered to them).
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
}

/// `taxel doctor`: what libtorch this build runs on and with how many threads.
#[derive(Args)]
pub struct DoctorArgs {
    #[command(flatten)]
    pub threads: ThreadArgs,
}

#[derive(Args)]
pub struct TrainArgs {
    /// dqn, sac, cql (DQN+CQL for discrete actions, SAC+CQL(H) for continuous), iql, td3bc
    /// (both continuous), rbfq or bc.
    pub algorithm: String,
    #[arg(long)]
    pub dataset: Option<PathBuf>,
    /// The run directory: config.toml, metrics.csv, checkpoints/, policy.*, plots/.
    #[arg(long)]
    pub out: PathBuf,
    /// A TOML file of training settings (every key optional; see the README).
    #[arg(long)]
    pub config: Option<PathBuf>,
    #[arg(long)]
    pub steps: Option<u64>,
    #[arg(long)]
    pub seed: Option<u64>,
    /// Several seeds, e.g. 0,1,2: one run per seed in OUT/seed-S/ and OUT/seeds.json with each
    /// metric's mean ± SD over them.
    #[arg(long, value_delimiter = ',', conflicts_with_all = ["seed", "resume", "env"])]
    pub seeds: Option<Vec<u64>>,
    /// Observation columns, side by side (default observation.state).
    #[arg(long, value_delimiter = ',')]
    pub observation: Option<Vec<String>>,
    #[arg(long)]
    pub action: Option<String>,
    #[arg(long, default_value = "cpu")]
    pub device: String,
    /// Continue the run in --out from its newest checkpoint (with its saved config; --steps may extend it).
    #[arg(long)]
    pub resume: bool,
    /// Train online in this environment instead of from a dataset: --steps environment steps,
    /// one gradient step each after the warm-up; the replay buffer is kept in RUN/replay/.
    #[arg(long, requires = "online", conflicts_with_all = ["dataset", "resume"])]
    pub env: Option<String>,
    /// Environment settings for --env, KEY=VALUE (repeatable).
    #[arg(long = "env-option", value_name = "KEY=VALUE", requires = "env")]
    pub env_options: Vec<String>,
    /// Learn while acting (needs --env).
    #[arg(long, requires = "env")]
    pub online: bool,
    /// Online: steps of uniformly random actions before learning starts.
    #[arg(long, default_value_t = 1_000, requires = "online")]
    pub warmup: u64,
    /// Online: ε-greedy exploration of discrete learners.
    #[arg(long, default_value_t = 0.1, requires = "online")]
    pub epsilon: f64,
    /// Fitting steps of the offline evaluation after training (FQE, default 25000 or the config's
    /// fqe_steps); 0 leaves FQE out.
    #[arg(long)]
    pub fqe_steps: Option<u64>,
    /// (Also the config's `threads` key; the flag wins.)
    #[command(flatten)]
    pub threads: ThreadArgs,
}

#[derive(Args)]
pub struct EvalArgs {
    /// A run directory written by `taxel train`.
    pub run: PathBuf,
    /// Run the policy in an environment (cartpole, pendulum, or another registered one); without
    /// it, print the offline metrics of the run.
    #[arg(long)]
    pub env: Option<String>,
    /// Environment settings, KEY=VALUE (repeatable).
    #[arg(long = "env-option", value_name = "KEY=VALUE")]
    pub env_options: Vec<String>,
    #[arg(long, default_value_t = 20)]
    pub episodes: usize,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[command(flatten)]
    pub threads: ThreadArgs,
}

/// The environment's settings and the behaviour that acts in it, as `collect` and `sim record`
/// take them.
#[derive(Args)]
pub struct BehaviourArgs {
    /// Environment settings, KEY=VALUE (repeatable).
    #[arg(long = "env-option", value_name = "KEY=VALUE")]
    pub env_options: Vec<String>,
    /// random, a controller of the environment (heuristic: CartPole's PD on the pole angle,
    /// Pendulum's energy swing-up, the retrieval planner of seed 000's IV-B) or a run directory
    /// written by `taxel train`.
    #[arg(long, default_value = "heuristic")]
    pub policy: String,
    /// Probability of a uniformly random action at each step (decision).
    #[arg(long, default_value_t = 0.0)]
    pub epsilon: f64,
    /// σ of Gaussian noise on continuous actions (clipped to the action space).
    #[arg(long, default_value_t = 0.0)]
    pub noise: f64,
    /// (For a policy that is a trained network.)
    #[command(flatten)]
    pub threads: ThreadArgs,
}

#[derive(Args)]
pub struct CollectArgs {
    /// cartpole, pendulum, or another registered environment.
    #[arg(long)]
    pub env: String,
    #[command(flatten)]
    pub behaviour: BehaviourArgs,
    #[arg(long, default_value_t = 10_000)]
    pub steps: usize,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Subcommand)]
pub enum AffordanceCommand {
    /// Generate the test bed of seed 003's setting: building-block objects with hidden masses.
    Synth(SynthArgs),
    /// A lab's explorations (one folder per trial) into an exploration dataset.
    Import(ImportArgs),
    /// Five-fold cross-validation of tAGN, AGN and DAP: AUROC mean ± SD, ROC curves, maps.
    Cv(CvArgs),
    /// The DQN-guided search for a manipulation point against map-only planners (Table IV).
    Search(SearchArgs),
}

#[derive(Args)]
pub struct SynthArgs {
    #[arg(long)]
    pub out: PathBuf,
    /// Object instances (shapes in turn); each is explored in its three mass configurations.
    #[arg(long, default_value_t = 30)]
    pub objects: usize,
    /// Explorations per object and configuration.
    #[arg(long, default_value_t = 12)]
    pub explorations: usize,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

#[derive(Args)]
pub struct ImportArgs {
    /// A folder of trial folders (image.png and record.json or record.csv each).
    pub dir: PathBuf,
    #[arg(long)]
    pub out: PathBuf,
}

/// The affordance network's training settings (defaults sized for a CPU).
#[derive(Args)]
pub struct NetworkArgs {
    #[arg(long, default_value_t = 20)]
    pub epochs: usize,
    /// Channels of the tiled vectors (the paper's 64).
    #[arg(long, default_value_t = 8)]
    pub width: i64,
    /// λ of eq. 1: the attention loss's weight.
    #[arg(long, default_value_t = 1.0)]
    pub attention_weight: f64,
    /// Adam's learning rate (the paper's 5e-4).
    #[arg(long, default_value_t = 5e-4)]
    pub lr: f64,
    /// Random horizontal and vertical flips of the visual inputs.
    #[arg(long)]
    pub flips: bool,
    /// auto (a GPU when one works), cpu or cuda.
    #[arg(long, default_value = "auto")]
    pub device: String,
    #[command(flatten)]
    pub threads: ThreadArgs,
}

#[derive(Args)]
pub struct CvArgs {
    #[arg(long)]
    pub dataset: PathBuf,
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long, value_delimiter = ',', default_value = "tagn,agn,dap")]
    pub models: Vec<String>,
    /// Numbers of previous explorations to evaluate with.
    #[arg(long, value_delimiter = ',', default_value = "1,2,5")]
    pub explorations: Vec<usize>,
    #[arg(long, default_value_t = 5)]
    pub folds: usize,
    /// seen (mass configurations held out) or unseen (whole shapes held out).
    #[arg(long, default_value = "seen")]
    pub protocol: String,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[command(flatten)]
    pub network: NetworkArgs,
}

#[derive(Args)]
pub struct SearchArgs {
    /// A dataset from `taxel affordance synth` (the search explores its objects).
    #[arg(long)]
    pub dataset: PathBuf,
    #[arg(long)]
    pub out: PathBuf,
    /// The network whose maps the search starts from.
    #[arg(long, default_value = "tagn")]
    pub model: String,
    /// grasp or push_translate (or push_cw, push_ccw).
    #[arg(long, default_value = "grasp")]
    pub affordance: String,
    /// Previous explorations behind each map.
    #[arg(long, default_value_t = 1)]
    pub explorations: usize,
    /// Explorations a search may make.
    #[arg(long, default_value_t = 10)]
    pub budget: usize,
    /// Transitions of logged random searches the DQN learns from.
    #[arg(long, default_value_t = 20_000)]
    pub logged_steps: usize,
    /// The DQN's gradient steps.
    #[arg(long, default_value_t = 6_000)]
    pub steps: u64,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[command(flatten)]
    pub network: NetworkArgs,
}

#[derive(Args)]
pub struct AurocArgs {
    /// A CSV (with a header) or Parquet file.
    #[arg(long)]
    pub input: PathBuf,
    /// The column of scores (higher: more likely positive).
    #[arg(long)]
    pub score: String,
    /// The column of labels (true/false or 1/0).
    #[arg(long)]
    pub label: String,
}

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
    /// Environment settings and the policy that acts; the retrieval task's settings are
    /// goal=curriculum|MM, primitive=on|off, noise=on|off.
    #[command(flatten)]
    pub behaviour: BehaviourArgs,
    #[arg(long, default_value_t = 10)]
    pub episodes: usize,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Args)]
pub struct DemoArgs {
    /// Where everything goes; REPORT.md is written there.
    #[arg(long, default_value = "runs/demo")]
    pub out: PathBuf,
    /// The same steps, small (for CI).
    #[arg(long)]
    pub quick: bool,
    /// Also the ablations of IV-C (no backward adjustment) and IV-D (no curriculum on goals).
    #[arg(long)]
    pub ablations: bool,
    /// Leave out seed 003's affordance cross-validation.
    #[arg(long)]
    pub no_affordance: bool,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Hidden layers of the offline learners (default 64,64; the seed's are 256,256).
    #[arg(long, value_delimiter = ',')]
    pub hidden: Option<Vec<i64>>,
    /// Gradient steps of SAC+CQL (the slowest learner, most of all at 256,256).
    #[arg(long)]
    pub cql_steps: Option<u64>,
    #[command(flatten)]
    pub threads: ThreadArgs,
}
