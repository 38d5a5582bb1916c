//! The DQN-guided search for a manipulation point (seed 003, IV-B, eq. 2–6), as an environment
//! built from the test bed's objects: the state is the target affordance's predicted map (from
//! the episode's first logged explorations), the current point and the touch of the last
//! exploration; an action picks a moving direction (8) and a step size (1 to 5 intervals of 2 px)
//! as one factorised action; the step explores the new point, rewarded 1/z on success after z
//! steps (eq. 5), else 0. A search starts where the map is highest; if that first try succeeds
//! there is nothing to search and another object is drawn.
//!
//! Planners to compare (Table IV): the map's argmax (its next-best untried point each time), a
//! random point on the object, and a policy trained offline on logged searches.

use std::path::{Path, PathBuf};

use serde::Serialize;
use taxel_datasets::split::{kfold, SplitOptions};
use taxel_datasets::Dataset;
use taxel_env::{
    Action, ActionSpace, Env, ObservationPart, ObservationSpace, Policy, RandomPolicy, Step,
};
use taxel_offline_rl::algorithm::Algorithm;
use taxel_offline_rl::collect::CollectOptions;
use taxel_offline_rl::config::TrainConfig;
use taxel_offline_rl::dqn::{DqnConfig, Heads};
use taxel_offline_rl::policy::ExportedPolicy;
use tch::Device;

use crate::exploration::{self, ActionType, ObjectEpisode, TACTILE};
use crate::nets::Model;
use crate::synth::world::{Object, SIDE};
use crate::synth::{physics, SynthOptions};
use crate::train::{train, TrainOptions, Trained};
use crate::Error;

/// Step-size interval (px).
pub const INTERVAL: i64 = 2;
/// Side of the map in the state: the 88 × 88 map averaged over 4 × 4 blocks.
pub const MAP_SIDE: usize = 22;
const DIRECTIONS: [(i64, i64); 8] =
    [(-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1)];

/// One object to search on: the object itself (for outcomes and touch) and the predicted map.
pub struct SearchObject {
    pub object: Object,
    pub offsets: Vec<f32>,
    /// The target affordance's predicted map, 88 × 88.
    pub map: Vec<f32>,
}

pub struct SearchEnv {
    objects: Vec<SearchObject>,
    affordance: ActionType,
    budget: usize,
    /// The current object, point, explorations so far and the touch's scale.
    current: usize,
    point: (i64, i64),
    steps: usize,
    tactile_scale: f32,
    rng: rand_chacha::ChaCha8Rng,
}

/// The exploration of `affordance` at (u, v) on `obj`: its success and touch.
pub fn explore(
    obj: &SearchObject,
    affordance: ActionType,
    u: usize,
    v: usize,
    rng: &mut rand_chacha::ChaCha8Rng,
) -> (bool, Vec<f32>) {
    let o = match affordance {
        ActionType::Grasp => physics::grasp(&obj.object, u, v, &obj.offsets, rng),
        push => physics::push(&obj.object, v, push, &obj.offsets, rng),
    };
    let [r0, r1, r2] = &o.readings;
    (
        o.success,
        r2.iter()
            .zip(r1)
            .map(|(a, b)| a - b)
            .chain(r1.iter().zip(r0).map(|(a, b)| a - b))
            .collect(),
    )
}

/// The map's highest point (ties: the first).
pub fn argmax(map: &[f32]) -> (i64, i64) {
    let i = map.iter().enumerate().fold(0, |best, (i, &v)| if v > map[best] { i } else { best });
    ((i % SIDE) as i64, (i / SIDE) as i64)
}

impl SearchEnv {
    pub fn new(objects: Vec<SearchObject>, affordance: ActionType, budget: usize) -> Self {
        use rand::SeedableRng;
        Self {
            objects,
            affordance,
            budget,
            current: 0,
            point: (0, 0),
            steps: 0,
            tactile_scale: 1.0,
            rng: rand_chacha::ChaCha8Rng::seed_from_u64(0),
        }
    }

    fn observation(&self, tactile: &[f32]) -> Vec<f32> {
        let map = &self.objects[self.current].map;
        let b = SIDE / MAP_SIDE;
        let mut obs = Vec::with_capacity(MAP_SIDE * MAP_SIDE + 2 + TACTILE);
        for y in 0..MAP_SIDE {
            for x in 0..MAP_SIDE {
                obs.push(
                    (0..b * b).map(|k| map[(y * b + k / b) * SIDE + x * b + k % b]).sum::<f32>()
                        / (b * b) as f32,
                );
            }
        }
        obs.extend([self.point.0 as f32 / SIDE as f32, self.point.1 as f32 / SIDE as f32]);
        obs.extend(tactile.iter().map(|t| t * self.tactile_scale));
        obs
    }
}

impl Env for SearchEnv {
    fn id(&self) -> &str {
        "affordance-search"
    }

    fn observation_space(&self) -> ObservationSpace {
        ObservationSpace::new(vec![
            ObservationPart { name: "map".into(), width: MAP_SIDE * MAP_SIDE },
            ObservationPart { name: "point".into(), width: 2 },
            ObservationPart { name: "tactile".into(), width: TACTILE },
        ])
        .expect("distinct parts")
    }

    fn action_space(&self) -> ActionSpace {
        ActionSpace::Factorised { factors: vec![8, 5] }
    }

    fn max_episode_steps(&self) -> usize {
        self.budget.saturating_sub(1).max(1)
    }

    fn fps(&self) -> u32 {
        1
    }

    /// Draws an object (by `seed`) whose map's highest point fails, and explores it there.
    fn reset(&mut self, seed: u64) -> Vec<f32> {
        use rand::{Rng, SeedableRng};
        self.rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        for _ in 0..64 {
            self.current = self.rng.random_range(0..self.objects.len());
            self.point = argmax(&self.objects[self.current].map);
            let (success, tactile) = explore(
                &self.objects[self.current],
                self.affordance,
                self.point.0 as usize,
                self.point.1 as usize,
                &mut self.rng,
            );
            if !success {
                self.steps = 0;
                return self.observation(&tactile);
            }
        }
        self.steps = 0;
        self.observation(&vec![0.0; TACTILE])
    }

    fn step(&mut self, action: &Action) -> Result<Step, taxel_env::Error> {
        self.action_space().check(self.id(), action)?;
        let Action::Discrete(a) = action else { unreachable!("checked") };
        let (dx, dy) = DIRECTIONS[a[0]];
        let size = a[1] as i64 + 1;
        let last = SIDE as i64 - 1;
        self.point = (
            (self.point.0 + dx * size * INTERVAL).clamp(0, last),
            (self.point.1 + dy * size * INTERVAL).clamp(0, last),
        );
        self.steps += 1;
        let (success, tactile) = explore(
            &self.objects[self.current],
            self.affordance,
            self.point.0 as usize,
            self.point.1 as usize,
            &mut self.rng,
        );
        // Eq. 5 with z in the denominator: the sooner, the better.
        let reward = if success { 1.0 / self.steps as f64 } else { 0.0 };
        Ok(Step {
            observation: self.observation(&tactile),
            reward,
            terminated: success,
            truncated: false,
            info: Default::default(),
        })
    }
}

/// How a planner does: the fraction of searches that succeed within k explorations, k = 1..budget.
#[derive(Clone, Debug, Serialize)]
pub struct SuccessCurve {
    pub planner: String,
    pub within: Vec<f64>,
}

/// A planner of the next point, from the current point and what the last try felt.
pub trait Planner {
    fn name(&self) -> String;
    fn start(&mut self, obj: &SearchObject);
    fn next(&mut self, obj: &SearchObject, point: (i64, i64), observation: &[f32]) -> (i64, i64);
}

/// The map's untried points in descending order (tries closer than 2 px count as tried).
pub struct MapArgmax {
    tried: Vec<(i64, i64)>,
}

impl MapArgmax {
    pub fn new() -> Self {
        Self { tried: Vec::new() }
    }
}

impl Default for MapArgmax {
    fn default() -> Self {
        Self::new()
    }
}

impl Planner for MapArgmax {
    fn name(&self) -> String {
        "map argmax".into()
    }

    fn start(&mut self, obj: &SearchObject) {
        self.tried = vec![argmax(&obj.map)];
    }

    fn next(&mut self, obj: &SearchObject, _: (i64, i64), _: &[f32]) -> (i64, i64) {
        let near = |p: (i64, i64), q: &(i64, i64)| (p.0 - q.0).abs() <= 2 && (p.1 - q.1).abs() <= 2;
        let best = (0..SIDE * SIDE)
            .map(|i| ((i % SIDE) as i64, (i / SIDE) as i64))
            .filter(|p| !self.tried.iter().any(|q| near(*p, q)))
            .max_by(|a, b| {
                obj.map[a.1 as usize * SIDE + a.0 as usize]
                    .total_cmp(&obj.map[b.1 as usize * SIDE + b.0 as usize])
            });
        let p = best.unwrap_or((0, 0));
        self.tried.push(p);
        p
    }
}

/// A random point of the object.
pub struct RandomPoint {
    rng: rand_chacha::ChaCha8Rng,
}

impl RandomPoint {
    pub fn new(seed: u64) -> Self {
        use rand::SeedableRng;
        Self { rng: rand_chacha::ChaCha8Rng::seed_from_u64(seed) }
    }
}

impl Planner for RandomPoint {
    fn name(&self) -> String {
        "random point".into()
    }

    fn start(&mut self, _: &SearchObject) {}

    fn next(&mut self, obj: &SearchObject, point: (i64, i64), _: &[f32]) -> (i64, i64) {
        use rand::Rng;
        let on: Vec<usize> =
            (0..SIDE * SIDE).filter(|&i| obj.object.covers(i % SIDE, i / SIDE)).collect();
        match on.is_empty() {
            true => point,
            false => {
                let i = on[self.rng.random_range(0..on.len())];
                ((i % SIDE) as i64, (i / SIDE) as i64)
            }
        }
    }
}

/// A policy of the environment (a trained DQN) as a planner: its (direction, size) action.
pub struct PolicyPlanner<'a> {
    pub policy: &'a mut dyn Policy,
    pub name: String,
}

impl Planner for PolicyPlanner<'_> {
    fn name(&self) -> String {
        self.name.clone()
    }

    fn start(&mut self, _: &SearchObject) {
        self.policy.reset();
    }

    fn next(&mut self, _: &SearchObject, point: (i64, i64), observation: &[f32]) -> (i64, i64) {
        let last = SIDE as i64 - 1;
        match self.policy.act(observation) {
            Ok(Action::Discrete(a)) if a.len() == 2 && a[0] < 8 => {
                let (dx, dy) = DIRECTIONS[a[0]];
                let size = a[1] as i64 + 1;
                (
                    (point.0 + dx * size * INTERVAL).clamp(0, last),
                    (point.1 + dy * size * INTERVAL).clamp(0, last),
                )
            }
            _ => point,
        }
    }
}

/// Each planner on every object: the first try at the map's highest point, then the planner's
/// points, until success or `budget` explorations.
pub fn success_curve(
    env: &mut SearchEnv,
    planner: &mut dyn Planner,
    budget: usize,
    seed: u64,
) -> SuccessCurve {
    use rand::SeedableRng;
    let mut found_at: Vec<Option<usize>> = Vec::with_capacity(env.objects.len());
    for k in 0..env.objects.len() {
        let mut rng =
            rand_chacha::ChaCha8Rng::seed_from_u64(taxel_env::episode_seed(seed, k as u64));
        env.current = k;
        let obj = &env.objects[k];
        planner.start(obj);
        let mut point = argmax(&obj.map);
        let (mut success, mut tactile) =
            explore(obj, env.affordance, point.0 as usize, point.1 as usize, &mut rng);
        let mut tries = 1;
        while !success && tries < budget {
            env.point = point;
            let observation = env.observation(&tactile);
            point = planner.next(&env.objects[k], point, &observation);
            let (s, t) = explore(
                &env.objects[k],
                env.affordance,
                point.0 as usize,
                point.1 as usize,
                &mut rng,
            );
            (success, tactile) = (s, t);
            tries += 1;
        }
        found_at.push(success.then_some(tries));
    }
    let n = found_at.len().max(1) as f64;
    let within = (1..=budget)
        .map(|k| found_at.iter().filter(|f| f.is_some_and(|t| t <= k)).count() as f64 / n)
        .collect();
    SuccessCurve { planner: planner.name(), within }
}

/// `taxel affordance search`: Table IV on the test bed.
#[derive(Clone, Debug, Serialize)]
pub struct SearchOptions {
    /// The network whose maps the search starts from.
    pub model: Model,
    /// The affordance searched for (the paper: grasping and translational pushing).
    pub affordance: ActionType,
    /// Previous explorations behind each map.
    pub explorations: usize,
    /// Explorations a search may make (the first at the map's highest point).
    pub budget: usize,
    /// Transitions of logged (random) searches to learn from.
    pub logged_steps: usize,
    /// The offline DQN's gradient steps.
    pub train_steps: u64,
    pub seed: u64,
    pub network: TrainOptions,
}

impl Default for SearchOptions {
    fn default() -> Self {
        Self {
            model: Model::Tagn,
            affordance: ActionType::Grasp,
            explorations: 1,
            budget: 10,
            logged_steps: 20_000,
            train_steps: 6_000,
            seed: 0,
            network: TrainOptions::default(),
        }
    }
}

#[derive(Debug, Serialize)]
pub struct SearchReport {
    pub run: PathBuf,
    pub options: SearchOptions,
    /// Objects (episodes) searched on: for training the DQN, and held out.
    pub training_objects: usize,
    pub test_objects: usize,
    /// Per planner, on the held-out objects: the fraction found within k = 1..budget explorations.
    pub curves: Vec<SuccessCurve>,
    pub markdown: String,
}

/// Search objects of `episodes`: each one's object rebuilt from the test bed's options and its
/// map predicted from its first `n` explorations; objects where the affordance succeeds nowhere
/// are left out (there is nothing to find).
fn search_objects(
    episodes: &[&ObjectEpisode],
    trained: &Trained,
    synth: &SynthOptions,
    affordance: ActionType,
    n: usize,
) -> Vec<SearchObject> {
    let plane = SIDE * SIDE;
    let mut maps: Vec<Option<Vec<f32>>> = vec![None; episodes.len()];
    for (e, q, m) in trained.predict(episodes, n) {
        if q == n {
            maps[e] =
                Some(m[affordance.index() * plane..(affordance.index() + 1) * plane].to_vec());
        }
    }
    episodes
        .iter()
        .zip(maps)
        .filter_map(|(ep, map)| {
            let (object, offsets, _) =
                crate::synth::instance(synth, ep.object_id as usize, ep.config as usize);
            let findable = physics::region(&object, affordance).into_iter().any(|on| on);
            findable.then_some(SearchObject { object, offsets, map: map? })
        })
        .collect()
}

fn within_table(curves: &[SuccessCurve], opts: &SearchOptions, objects: usize) -> String {
    let mut t = format!(
        "Success rate of the search for a {} point within k explorations ({} held-out objects, maps of {} from {} previous exploration{}; the first try at the map's highest point)\n\n| planner |",
        opts.affordance.name(),
        objects,
        opts.model.name(),
        opts.explorations,
        if opts.explorations == 1 { "" } else { "s" }
    );
    for k in 1..=opts.budget {
        t += &format!(" k = {k} |");
    }
    t += "\n|---|";
    t += &"---|".repeat(opts.budget);
    t += "\n";
    for c in curves {
        t += &format!("| {} |", c.planner);
        for v in &c.within {
            t += &format!(" {:.1} % |", 100.0 * v);
        }
        t += "\n";
    }
    t
}

/// Trains the affordance network on most of `ds` (a test-bed dataset), logs random searches on
/// the training objects' maps, trains a DQN with eq. 3's summed heads offline from them, and
/// compares it with the map-only planners on the held-out objects.
pub fn search(
    ds: &Dataset,
    opts: &SearchOptions,
    run: &Path,
    device: Device,
    progress: &mut dyn FnMut(&str),
) -> Result<SearchReport, Error> {
    let synth = crate::synth::options_of(ds)
        .ok_or_else(|| Error::NotSynthetic { dataset: ds.root.clone() })?;
    if opts.budget < 2 {
        return Err(Error::Budget { budget: opts.budget });
    }
    opts.network.check()?;
    let episodes = exploration::load(ds)?;
    let kf = kfold(
        ds,
        &SplitOptions {
            folds: 5,
            stratify: Some(exploration::SHAPE.to_owned()),
            group: None,
            seed: opts.seed,
        },
    )?;
    let (test, training) = kf.test_train(0);
    let pick =
        |ids: &[u64]| ids.iter().map(|&e| &episodes[e as usize]).collect::<Vec<&ObjectEpisode>>();
    let (train_eps, test_eps) = (pick(&training), pick(&test));
    std::fs::create_dir_all(run).map_err(|e| taxel_datasets::Error::io(run, e))?;
    progress(&format!("training {} for the maps", opts.model.name()));
    let trained = train(
        &train_eps,
        opts.model,
        &opts.network,
        device,
        &run.join("affordance"),
        &mut |_, _| {},
    )?;
    trained.export(&run.join("affordance"))?;
    let training_objects =
        search_objects(&train_eps, &trained, &synth, opts.affordance, opts.explorations);
    let test_objects =
        search_objects(&test_eps, &trained, &synth, opts.affordance, opts.explorations);
    if training_objects.is_empty() || test_objects.is_empty() {
        return Err(Error::NothingToSearch {
            dataset: ds.root.clone(),
            affordance: opts.affordance.name(),
        });
    }
    let (n_train, n_test) = (training_objects.len(), test_objects.len());
    progress(&format!(
        "logging {} steps of random searches on {n_train} objects",
        opts.logged_steps
    ));
    let mut env = SearchEnv::new(training_objects, opts.affordance, opts.budget);
    let logged = run.join("logged");
    let collect =
        CollectOptions { epsilon: 1.0, noise: 0.0, steps: opts.logged_steps, seed: opts.seed };
    let mut random = RandomPolicy::new(env.action_space(), opts.seed);
    taxel_offline_rl::collect::collect(&mut env, &mut random, &collect, &logged)?;
    progress(&format!("training the DQN for {} steps", opts.train_steps));
    let config = TrainConfig {
        algorithm: Algorithm::Dqn,
        dataset: logged,
        observation: ["map", "point", "tactile"].map(|p| format!("observation.{p}")).to_vec(),
        steps: opts.train_steps,
        gamma: 0.9,
        lr: 1e-3,
        hidden: vec![256, 256],
        seed: opts.seed,
        fqe_steps: 0,
        dqn: DqnConfig { heads: Heads::Sum, target_every: 500, ..Default::default() },
        ..Default::default()
    };
    let dqn_run = run.join("dqn");
    taxel_offline_rl::train::train(&config, &dqn_run, false, device, &mut ())?;
    progress("searching the held-out objects");
    let mut env = SearchEnv::new(test_objects, opts.affordance, opts.budget);
    let mut policy = ExportedPolicy::load(&dqn_run)?.in_env(&env)?;
    let mut curves = vec![success_curve(
        &mut env,
        &mut PolicyPlanner {
            policy: &mut policy,
            name: format!("DQN on {} maps (eq. 3)", opts.model.name()),
        },
        opts.budget,
        opts.seed,
    )];
    curves.push(success_curve(&mut env, &mut MapArgmax::new(), opts.budget, opts.seed));
    curves.push(success_curve(&mut env, &mut RandomPoint::new(opts.seed), opts.budget, opts.seed));
    let markdown = within_table(&curves, opts, n_test);
    taxel_storage::write_file(&run.join("report.md"), markdown.as_bytes())?;
    let report = SearchReport {
        run: run.to_owned(),
        options: opts.clone(),
        training_objects: n_train,
        test_objects: n_test,
        curves,
        markdown,
    };
    taxel_storage::write_file(
        &run.join("report.json"),
        serde_json::to_string_pretty(&report).expect("the report serialises").as_bytes(),
    )?;
    Ok(report)
}
