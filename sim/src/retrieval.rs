//! Seed 000's task in MuJoCo: retrieve an unknown object through a narrow gap by pushing it
//! along +x with a tool stick whose tip carries a XELA 4×4 pad.
//!
//! - Control at 10 Hz, physics at 2 ms, the pad sampled at 100 Hz (its own rate).
//! - Action (III-B-2) a = [a_x, a_y, a_p] ∈ [−1, 1]³: with a_p ≤ 0 the stick moves
//!   (a_x · 0.5 mm, a_y · 0.2 mm) in one control step; with a_p > 0 it runs the backward
//!   adjustment instead (see [`Retrieval::step`]).
//! - Observation (III-B-1) s = [f_n (4), f_x (4), μ_FFT] from the pad's latest sample, μ_FFT
//!   over the last 32 pad samples at 100 Hz, computed with `taxel_features`' encoder.
//! - Reward eq. 1–4 with Table I: r = r_t·(steps charged) + α_{r,o} d_o + r_f + r_g + r_p, d_o
//!   from the tracked object pose (the OptiTrack of the paper), r_g = α_{r,g} d_g when the
//!   object has advanced d_g, which ends the episode; d_g follows the curriculum on terminal
//!   goals (20 mm, +1 mm per success, up to 50 mm) unless a fixed goal is set.
//! - Success is the paper's evaluation criterion: the object advanced 100 mm within 60 s.

use std::sync::Arc;

use mujoco_rs::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use taxel_env::{Action, ActionSpace, Env, Error, Info, ObservationSpace, Step};
use taxel_features::retrieval_state::RetrievalObservation;
use taxel_features::reward::{retrieval_force_term, table_i};
use taxel_features::slip::SlipParams;
use taxel_features::xela::PatchLayout;

use crate::objects::{self, Object};
use crate::pad::{self, Noise, Pad};
use crate::scene;

pub const CONTROL_HZ: u32 = 10;
pub const PAD_HZ: u32 = 100;
/// The paper's evaluation limit (60 s) in control steps.
pub const MAX_STEPS: usize = 600;
/// The evaluation criterion: the object advanced this far (mm).
pub const SUCCESS_MM: f64 = 100.0;
const SUBSTEPS: usize = (1.0 / (CONTROL_HZ as f64 * scene::TIMESTEP_S) + 0.5) as usize;
const PAD_EVERY: usize = (1.0 / (PAD_HZ as f64 * scene::TIMESTEP_S) + 0.5) as usize;
/// How far the tool may go across the gap: the pad stays clear of the walls.
const TOOL_Y_LIMIT_M: f64 = scene::GAP_M / 2.0 - 0.015;
/// Step 3 of the adjustment gives up this far past where it started.
const REAPPROACH_SLACK_MM: f64 = 5.0;

/// Where the terminal goal d_g comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Goal {
    /// The curriculum of III-B-3: from d_g^l, +1 mm per success, up to d_g^h.
    Curriculum { low_mm: f64, high_mm: f64 },
    /// A fixed d_g (the ablation of IV-D starts at d_g^h; evaluation uses 100 mm).
    Fixed { mm: f64 },
}

impl Default for Goal {
    fn default() -> Self {
        Goal::Curriculum { low_mm: table_i::D_G_LOW_MM, high_mm: table_i::D_G_HIGH_MM }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// The objects episodes draw from (paper ids).
    pub objects: Vec<u8>,
    pub goal: Goal,
    /// Whether a_p > 0 runs the backward adjustment (the ablation of IV-C turns it off: a_p is
    /// then ignored).
    pub primitive: bool,
    pub noise: Noise,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            objects: vec![1, 2, 3, 4],
            goal: Goal::default(),
            primitive: true,
            noise: Noise::default(),
        }
    }
}

/// One pad sample and the poses at its time, as a recording stores them.
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// Simulation time since the episode's start (s).
    pub time_s: f64,
    /// 48 values, row-major taxels of (x, y, z), noise included.
    pub tactile: [f64; pad::WIDTH],
    /// The tool's (x, y) on the stage (m).
    pub tool: [f64; 2],
    /// The object's position (m) and orientation (w, x, y, z).
    pub object_position: [f64; 3],
    pub object_orientation: [f64; 4],
}

/// One object's compiled scene.
struct World {
    object: Object,
    data: MjData<Arc<MjModel>>,
    pad: Pad,
    object_joint_qpos: usize,
}

pub struct Retrieval {
    options: Options,
    worlds: Vec<Option<World>>,
    current: usize,
    encoder: RetrievalObservation,
    rng: ChaCha8Rng,
    offsets: [f64; pad::WIDTH],
    /// d_g now (mm).
    goal_mm: f64,
    tool: [f64; 2],
    start_x: f64,
    last_reading: [f64; pad::WIDTH],
    observation: Vec<f32>,
    samples: Vec<Sample>,
    ticks: usize,
}

/// What [`Retrieval`] reports in `Step::info` (besides its reward terms).
pub mod info {
    pub const OBJECT_ID: &str = "object_id";
    pub const ADVANCE_MM: &str = "advance_mm";
    pub const GOAL_MM: &str = "goal_mm";
    pub const SUCCESS: &str = "success";
    pub const PRIMITIVE_FAILED: &str = "primitive_failed";
    pub const CHARGED_STEPS: &str = "charged_steps";
    pub const TIME_S: &str = "time_s";
}

impl Retrieval {
    pub fn new(options: Options) -> Result<Self, Error> {
        if options.objects.is_empty()
            || options.objects.iter().any(|&id| objects::by_id(id).is_none())
        {
            return Err(Error::OptionValue {
                env: NAME.into(),
                option: "objects".into(),
                value: format!("{:?}", options.objects),
                expected: "object ids 1-20",
            });
        }
        let goal_mm = match options.goal {
            Goal::Curriculum { low_mm, .. } => low_mm,
            Goal::Fixed { mm } => mm,
        };
        let worlds = options.objects.iter().map(|_| None).collect();
        Ok(Self {
            options,
            worlds,
            current: 0,
            encoder: RetrievalObservation::new(
                PatchLayout::default(),
                SlipParams { window: 32, rate_hz: PAD_HZ as f64, cutoff_hz: 30.0 },
            ),
            rng: ChaCha8Rng::seed_from_u64(0),
            offsets: [0.0; pad::WIDTH],
            goal_mm,
            tool: [0.0; 2],
            start_x: 0.0,
            last_reading: [0.0; pad::WIDTH],
            observation: vec![0.0; RetrievalObservation::WIDTH],
            samples: Vec::new(),
            ticks: 0,
        })
    }

    pub fn options(&self) -> &Options {
        &self.options
    }

    /// The object of the current episode.
    pub fn object(&self) -> &Object {
        &self.world().object
    }

    /// The current terminal goal d_g (mm).
    pub fn goal_mm(&self) -> f64 {
        self.goal_mm
    }

    /// The pad samples (100 Hz) of the last `reset` or `step`, in time order.
    pub fn samples(&self) -> &[Sample] {
        &self.samples
    }

    /// The object's advance along +x since the episode's start (mm).
    pub fn advance_mm(&self) -> f64 {
        (self.world().data.qpos()[self.world().object_joint_qpos] - self.start_x) * 1000.0
    }

    fn world(&self) -> &World {
        self.worlds[self.current].as_ref().expect("reset builds the world first")
    }

    fn world_mut(&mut self) -> &mut World {
        self.worlds[self.current].as_mut().expect("reset builds the world first")
    }

    /// Compiles the scene of `object` (once per object; episodes reset its data).
    fn build(object: Object) -> World {
        let xml = scene::mjcf(&object, scene::PAD_FACE_M + 0.01 + object.half_length(), 0.0, 0.0);
        let model =
            Arc::new(MjModel::from_xml_string(&xml).unwrap_or_else(|e| {
                panic!("the scene of Obj-{} does not compile: {e}", object.id)
            }));
        let pad = Pad::find(&model, "tool", "taxel").expect("the scene has a pad");
        let joint = model
            .name_to_id(MjtObjBase::mjOBJ_JOINT, "object")
            .expect("the object has a free joint");
        let object_joint_qpos = model.jnt_qposadr()[joint] as usize;
        World { object, data: MjData::new(model), pad, object_joint_qpos }
    }

    /// Advances the physics one tick with the tool moved to `tool`; every `PAD_EVERY` ticks the
    /// pad is sampled, encoded and kept.
    fn tick(&mut self, tool: [f64; 2]) {
        self.tool = [tool[0], tool[1].clamp(-TOOL_Y_LIMIT_M, TOOL_Y_LIMIT_M)];
        let t = self.tool;
        let world = self.world_mut();
        world.data.mocap_pos_mut()[0] = [t[0], t[1], scene::PAD_HEIGHT_M];
        world.data.step();
        self.ticks += 1;
        if self.ticks.is_multiple_of(PAD_EVERY) {
            self.sample();
        }
    }

    fn sample(&mut self) {
        // After mj_step the contacts and their forces are those the step was computed with.
        let world = self.worlds[self.current].as_mut().expect("built");
        let mut reading = world.pad.read(&world.data);
        self.options.noise.apply(&mut reading, &self.offsets, &mut self.rng);
        let q = &world.data.qpos()[world.object_joint_qpos..world.object_joint_qpos + 7];
        let sample = Sample {
            time_s: world.data.time(),
            tactile: reading,
            tool: self.tool,
            object_position: [q[0], q[1], q[2]],
            object_orientation: [q[3], q[4], q[5], q[6]],
        };
        let patch: Vec<f32> = reading.iter().map(|&v| v as f32).collect();
        self.encoder.push(&patch, &mut self.observation);
        self.last_reading = reading;
        self.samples.push(sample);
    }

    /// Moves the tool by (dx, dy) mm over one control step, in even ticks.
    fn move_by(&mut self, dx_mm: f64, dy_mm: f64) {
        let from = self.tool;
        for i in 1..=SUBSTEPS {
            let f = i as f64 / SUBSTEPS as f64;
            self.tick([from[0] + f * dx_mm / 1000.0, from[1] + f * dy_mm / 1000.0]);
        }
    }

    fn f_n_max(&self) -> f64 {
        (0..pad::TAXELS).map(|k| self.last_reading[3 * k + 2]).fold(f64::NEG_INFINITY, f64::max)
    }

    /// The backward adjustment of Fig. 4 for a_p ∈ (0, 1], at the stick's full speed; returns
    /// (control steps it took as a_x/a_y moves, whether it failed to touch the object again).
    ///
    /// The paper describes its three steps only in a figure; here: step 1 re-centres the pad
    /// across the gap on where the contact was (the normal-force-weighted column, tactile only);
    /// step 2 backs off by a_p · 30 mm; step 3 advances until f_n^max > f_n^l again, for at most
    /// the distance backed off plus 5 mm: otherwise the adjustment failed (r_p).
    fn adjust(&mut self, a_p: f64) -> (f64, bool) {
        let columns: Vec<f64> = (0..pad::COLS)
            .map(|c| {
                (0..pad::ROWS)
                    .map(|r| self.last_reading[3 * (r * pad::COLS + c) + 2].max(0.0))
                    .sum()
            })
            .collect();
        let total: f64 = columns.iter().sum();
        let centre_mm = if total > table_i::F_N_LOW {
            columns
                .iter()
                .enumerate()
                .map(|(c, f)| (c as f64 - 1.5) * pad::PITCH_M * 1000.0 * f)
                .sum::<f64>()
                / total
        } else {
            0.0
        };
        let mut steps = 0.0;
        // Step 1: pad x is the stage's +y.
        let lateral_steps = (centre_mm.abs() / table_i::ALPHA_A_Y_MM).ceil();
        for _ in 0..lateral_steps as usize {
            self.move_by(0.0, centre_mm / lateral_steps);
        }
        steps += lateral_steps;
        // Step 2.
        let back_mm = a_p * table_i::ALPHA_A_P_MM;
        let back_steps = (back_mm / table_i::ALPHA_A_X_MM).ceil();
        for _ in 0..back_steps as usize {
            self.move_by(-back_mm / back_steps, 0.0);
        }
        steps += back_steps;
        // Step 3.
        let limit = ((back_mm + REAPPROACH_SLACK_MM) / table_i::ALPHA_A_X_MM).ceil() as usize;
        for _ in 0..limit {
            self.move_by(table_i::ALPHA_A_X_MM, 0.0);
            steps += 1.0;
            if self.f_n_max() > table_i::F_N_LOW {
                return (steps, false);
            }
        }
        (steps, true)
    }

    fn elapsed_s(&self) -> f64 {
        self.world().data.time()
    }
}

impl Env for Retrieval {
    fn id(&self) -> &str {
        "retrieval"
    }

    /// One part, `state` = s = [f_n (4), f_x (4), μ_FFT]: the paper's one vector, the
    /// `observation.state` column of the recordings' datasets.
    fn observation_space(&self) -> ObservationSpace {
        ObservationSpace::single("state", RetrievalObservation::WIDTH)
    }

    fn action_space(&self) -> ActionSpace {
        ActionSpace::Box { low: vec![-1.0; 3], high: vec![1.0; 3] }
    }

    fn max_episode_steps(&self) -> usize {
        MAX_STEPS
    }

    fn fps(&self) -> u32 {
        CONTROL_HZ
    }

    /// Draws the object (uniformly from the set), its start pose and the pad's offsets from
    /// `seed`; the tool starts at the origin. The first observation follows one control period
    /// of the tool at rest, so that μ_FFT's window starts filling before the first action.
    fn reset(&mut self, seed: u64) -> Vec<f32> {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        self.current = self.rng.random_range(0..self.options.objects.len());
        let object = *objects::by_id(self.options.objects[self.current]).expect("checked in new");
        let world = self.worlds[self.current].get_or_insert_with(|| Self::build(object));
        // Start 3–10 mm in front of the pad, up to 8 mm off-centre, turned up to 5°.
        let x = scene::PAD_FACE_M + self.rng.random_range(0.003..0.010) + object.half_length();
        let y = self.rng.random_range(-0.008..0.008);
        let (sin, cos) = (self.rng.random_range(-5f64..5.0).to_radians() / 2.0).sin_cos();
        world.data.reset();
        let q = world.object_joint_qpos;
        let rest_z = world.data.qpos()[q + 2];
        world.data.qpos_mut()[q..q + 7].copy_from_slice(&[x, y, rest_z, cos, 0.0, 0.0, sin]);
        self.offsets = self.options.noise.offsets(&mut self.rng);
        self.encoder.reset();
        self.tool = [0.0; 2];
        self.ticks = 0;
        self.samples.clear();
        self.start_x = x;
        self.world_mut().data.forward();
        self.move_by(0.0, 0.0);
        self.observation.clone()
    }

    fn step(&mut self, action: &Action) -> Result<Step, Error> {
        self.action_space().check(self.id(), action)?;
        let Action::Continuous(a) = action else { unreachable!("checked against a box space") };
        let (a_x, a_y, a_p) = (a[0] as f64, a[1] as f64, a[2] as f64);
        self.samples.clear();
        let before = self.advance_mm();
        let (charged, failed) = if self.options.primitive && a_p > 0.0 {
            self.adjust(a_p)
        } else {
            self.move_by(a_x * table_i::ALPHA_A_X_MM, a_y * table_i::ALPHA_A_Y_MM);
            (1.0, false)
        };
        let advance = self.advance_mm();
        let mut reward = table_i::R_T * charged
            + table_i::ALPHA_R_O * (advance - before)
            + retrieval_force_term(
                self.f_n_max(),
                table_i::F_N_LOW,
                table_i::F_N_HIGH,
                table_i::R_F_HIGH,
            );
        if failed {
            reward += table_i::R_P;
        }
        let goal = self.goal_mm;
        let reached = advance >= goal;
        if reached {
            reward += table_i::ALPHA_R_G * goal;
            if let Goal::Curriculum { high_mm, .. } = self.options.goal {
                self.goal_mm = (self.goal_mm + 1.0).min(high_mm);
            }
        }
        let success = advance >= SUCCESS_MM
            && self.elapsed_s() <= MAX_STEPS as f64 / CONTROL_HZ as f64 + 1e-9;
        let truncated = !reached && self.elapsed_s() >= MAX_STEPS as f64 / CONTROL_HZ as f64 - 1e-9;
        let mut info = Info::new();
        info.insert(info::OBJECT_ID.into(), self.object().id as f64);
        info.insert(info::ADVANCE_MM.into(), advance);
        info.insert(info::GOAL_MM.into(), goal);
        info.insert(info::SUCCESS.into(), f64::from(u8::from(success)));
        info.insert(info::PRIMITIVE_FAILED.into(), f64::from(u8::from(failed)));
        info.insert(info::CHARGED_STEPS.into(), charged);
        info.insert(info::TIME_S.into(), self.elapsed_s());
        Ok(Step {
            observation: self.observation.clone(),
            reward,
            terminated: reached,
            truncated,
            info,
        })
    }
}

const NAME: &str = "retrieval";
const KNOWN_OPTIONS: [&str; 4] = ["objects", "goal", "primitive", "noise"];

impl Options {
    /// From `--env-option` settings: `objects` (e.g. `1-4`), `goal` (`curriculum`, the default,
    /// or a fixed d_g in mm), `primitive` (`on`/`off`), `noise` (`on`/`off`).
    pub fn parse(o: &taxel_env::EnvOptions) -> Result<Self, Error> {
        o.only(NAME, &KNOWN_OPTIONS)?;
        let value = |option: &str, value: &str, expected: &'static str| Error::OptionValue {
            env: NAME.into(),
            option: option.into(),
            value: value.into(),
            expected,
        };
        let mut options = Options::default();
        if let Some(v) = o.get("objects") {
            options.objects = objects::parse_ids(v)
                .ok_or_else(|| value("objects", v, "object ids 1-20 such as 1-4 or 5,6"))?;
        }
        match o.get("goal") {
            None | Some("curriculum") => {}
            Some(v) => {
                options.goal = Goal::Fixed {
                    mm: v
                        .parse()
                        .ok()
                        .filter(|mm: &f64| *mm > 0.0)
                        .ok_or_else(|| value("goal", v, "curriculum or a distance in mm"))?,
                }
            }
        }
        let switch = |key: &str| match o.get(key) {
            None | Some("on") => Ok(true),
            Some("off") => Ok(false),
            Some(v) => Err(value(key, v, "on or off")),
        };
        options.primitive = switch("primitive")?;
        if !switch("noise")? {
            options.noise = Noise::NONE;
        }
        Ok(options)
    }
}

/// `retrieval` in the environment registry, with [`Options::parse`]'s options; the controller
/// `heuristic` is the planner of IV-B.
pub fn entry() -> taxel_env::registry::EnvEntry {
    use taxel_env::registry::{Controller, EnvEntry};
    EnvEntry {
        name: NAME,
        aliases: &["seed000", "retrieval-2023"],
        about: "seed 000's tactile retrieval in MuJoCo: push an object 100 mm through a gap with a XELA 4x4 pad",
        make: Box::new(|o| Ok(Box::new(Retrieval::new(Options::parse(o)?)?) as Box<dyn Env>)),
        controllers: vec![Controller {
            name: "heuristic",
            about: "the heuristic planner of seed 000, IV-B",
            make: Box::new(|o| {
                o.only(NAME, &KNOWN_OPTIONS)?;
                Ok(Box::new(crate::heuristic::Heuristic) as Box<dyn taxel_env::Policy>)
            }),
        }],
    }
}

#[cfg(test)]
mod tests {
    use taxel_env::Policy;

    use super::*;
    use crate::heuristic::Heuristic;

    fn env(object: u8, goal: Goal, noise: Noise) -> Retrieval {
        Retrieval::new(Options { objects: vec![object], goal, primitive: true, noise }).unwrap()
    }

    fn push() -> Action {
        Action::Continuous(vec![1.0, 0.0, -1.0])
    }

    /// Sliding a block at constant speed takes its friction force μ m g, and that is what the 16
    /// normal readings add up to: the pad measures the whole contact force, not a few taxels'.
    #[test]
    fn the_pad_reads_the_force_that_slides_the_object() {
        let object = objects::by_id(1).unwrap();
        let mut e = env(1, Goal::Fixed { mm: 100.0 }, Noise::NONE);
        e.reset(3);
        let mut totals = Vec::new();
        for step in 0..120 {
            e.step(&push()).unwrap();
            if step >= 60 {
                totals.extend(
                    e.samples()
                        .iter()
                        .map(|s| (0..pad::TAXELS).map(|k| s.tactile[3 * k + 2]).sum::<f64>()),
                );
            }
        }
        let mean = totals.iter().sum::<f64>() / totals.len() as f64;
        let friction = object.friction * object.mass_kg * 9.81;
        assert!(
            (mean - friction).abs() < 0.05 * friction,
            "Σ f_n = {mean:.4} N while sliding, μ m g = {friction:.4} N"
        );
        assert!(e.advance_mm() > 40.0, "it slid {} mm", e.advance_mm());
    }

    #[test]
    fn an_episode_is_a_function_of_its_seed() {
        let run = |seed| {
            let mut e = env(6, Goal::default(), Noise::default());
            let mut h = Heuristic;
            let mut o = e.reset(seed);
            let mut trace = vec![o.clone()];
            for _ in 0..60 {
                let s = e.step(&h.act(&o).unwrap()).unwrap();
                o = s.observation.clone();
                trace.push(o.clone());
                trace.push(vec![s.reward as f32]);
            }
            trace
        };
        assert_eq!(run(5), run(5));
        assert_ne!(run(5), run(6));
    }

    /// Every step's reward is eq. 1–4 with Table I, from the tracked advance and the pad.
    #[test]
    fn rewards_are_the_papers_terms() {
        let mut e = env(1, Goal::Fixed { mm: 8.0 }, Noise::default());
        let mut o = e.reset(1);
        let mut h = Heuristic;
        let mut before = 0.0;
        let mut reached = false;
        for _ in 0..200 {
            let s = e.step(&h.act(&o).unwrap()).unwrap();
            let f_max = s.observation[..4].iter().copied().fold(f32::MIN, f32::max) as f64;
            let r_f = if f_max < 0.2 {
                0.0
            } else if f_max > 1.5 {
                -10.0
            } else {
                (f_max - 0.2).powi(2)
            };
            let advance = s.info[info::ADVANCE_MM];
            let mut want = -0.1 * s.info[info::CHARGED_STEPS] + 5.0 * (advance - before) + r_f
                - 10.0 * s.info[info::PRIMITIVE_FAILED];
            if s.terminated {
                want += 2.0 * 8.0;
            }
            assert!((s.reward - want).abs() < 1e-4, "reward {} where eq. 1 gives {want}", s.reward);
            before = advance;
            o = s.observation;
            if s.terminated {
                assert!(advance >= 8.0);
                reached = true;
                break;
            }
        }
        assert!(reached, "the heuristic pushes a light block 8 mm");
    }

    #[test]
    fn the_goal_grows_one_millimetre_per_success_up_to_its_cap() {
        let mut e = env(1, Goal::Curriculum { low_mm: 3.0, high_mm: 4.0 }, Noise::default());
        let mut goals = Vec::new();
        for episode in 0..3 {
            e.reset(episode);
            goals.push(e.goal_mm());
            while !e.step(&push()).unwrap().terminated {}
        }
        assert_eq!(goals, vec![3.0, 4.0, 4.0]);
    }

    #[test]
    fn the_adjustment_costs_the_steps_it_moves_and_can_be_switched_off() {
        let mut e = env(5, Goal::Fixed { mm: 100.0 }, Noise::default());
        e.reset(2);
        for _ in 0..40 {
            e.step(&push()).unwrap();
        }
        let t0 = e.elapsed_s();
        let s = e.step(&Action::Continuous(vec![0.0, 0.0, 0.5])).unwrap();
        // 15 mm back is 30 steps, and at least as many to come forward again.
        assert!(s.info[info::CHARGED_STEPS] >= 60.0, "{:?}", s.info);
        assert!(
            (e.elapsed_s() - t0 - s.info[info::CHARGED_STEPS] / CONTROL_HZ as f64).abs() < 1e-6,
            "charged as the time it took"
        );
        let mut off =
            Retrieval::new(Options { objects: vec![5], primitive: false, ..Options::default() })
                .unwrap();
        off.reset(2);
        let s = off.step(&Action::Continuous(vec![0.0, 0.0, 0.5])).unwrap();
        assert_eq!(s.info[info::CHARGED_STEPS], 1.0);
    }

    /// Table II's pattern for the heuristic, five trials each: a light block goes every time; a
    /// heavy one turned off square loads one column past f_n^h, so the planner keeps releasing
    /// it and times out (it succeeds only when the block starts nearly square).
    #[test]
    fn the_heuristic_retrieves_a_light_block_and_rarely_a_heavy_one() {
        let successes = |object| {
            let mut e = env(object, Goal::Fixed { mm: SUCCESS_MM }, Noise::default());
            let mut h = Heuristic;
            (0..5)
                .filter(|&seed| {
                    let mut o = e.reset(seed);
                    loop {
                        let s = e.step(&h.act(&o).unwrap()).unwrap();
                        if s.terminated || s.truncated {
                            return s.info[info::SUCCESS] == 1.0;
                        }
                        o = s.observation;
                    }
                })
                .count()
        };
        assert_eq!(successes(1), 5);
        assert!(successes(3) <= 1);
    }

    #[test]
    fn options_come_from_the_registry() {
        let mut r = taxel_env::Registry::builtin();
        r.register(entry()).unwrap();
        let o = |pairs: &[&str]| taxel_env::EnvOptions::parse(pairs).unwrap();
        let mut e = r.make("retrieval", &o(&["objects=9-20", "goal=100", "noise=off"])).unwrap();
        assert_eq!(e.observation_space().width(), 9);
        e.reset(0);
        assert!(r.make("retrieval", &o(&["objects=0"])).is_err());
        assert!(r.make("retrieval", &o(&["goal=far"])).is_err());
        assert!(r.make("retrieval", &o(&["primitive=maybe"])).is_err());
        assert!(r.make("retrieval", &o(&["speed=2"])).is_err());
        assert!(r.controller("retrieval", "heuristic", &o(&[])).is_ok());
    }
}
