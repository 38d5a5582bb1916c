//! Rewards of the seeds as presets over an episode's columns (every constant overridable), or an
//! expression; one implementation for every way a dataset comes to be: `taxel build` applies it to
//! episodes cut from recordings, `taxel relabel` to a dataset on disk, `taxel ingest-sim --reward`
//! to simulator logs. The reward of step t (frame t → t+1) reads frame t+1, the last frame reads
//! itself; presets with a curriculum carry their state from one episode to the next, in order.

pub mod expr;
pub mod relabel;

use std::path::{Path, PathBuf};

use indexmap::IndexMap;
use serde::{Deserialize, Serialize};

use expr::{Expr, ExprError};

/// An episode's numeric columns: name → (row-major values, values per frame).
pub type Frames = IndexMap<String, (Vec<f64>, usize)>;

/// Rewards as presets of the seeds, every constant overridable, or an expression.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "preset", rename_all = "lowercase", deny_unknown_fields)]
pub enum RewardSpec {
    /// An expression over the frame columns (see [`expr`]), e.g.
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

/// Table I of seed 000: the constants of eq. 1–4 (forces in N, distances in mm), shared by the
/// preset and the simulator's online reward.
pub mod table_i {
    pub const R_T: f64 = -0.1;
    pub const ALPHA_R_O: f64 = 5.0;
    pub const F_N_LOW: f64 = 0.2;
    pub const F_N_HIGH: f64 = 1.5;
    pub const R_F_HIGH: f64 = -10.0;
    pub const ALPHA_R_G: f64 = 2.0;
    pub const D_G_LOW_MM: f64 = 20.0;
    pub const D_G_HIGH_MM: f64 = 50.0;
    pub const R_P: f64 = -10.0;
    /// The action scaling α_a (III-C): a_x, a_y moves and the primitive's distance, in mm.
    pub const ALPHA_A_X_MM: f64 = 0.5;
    pub const ALPHA_A_Y_MM: f64 = 0.2;
    pub const ALPHA_A_P_MM: f64 = 30.0;
}

/// Seed 000's eq. 3: r_f from the largest normal force of the pad.
pub fn seed000_force_term(f_max: f64, f_low: f64, f_high: f64, r_f_high: f64) -> f64 {
    if f_max < f_low {
        0.0
    } else if f_max > f_high {
        r_f_high
    } else {
        (f_max - f_low).powi(2)
    }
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
    table_i::R_T
}
fn k_o() -> f64 {
    table_i::ALPHA_R_O
}
fn f_low() -> f64 {
    table_i::F_N_LOW
}
fn f_high() -> f64 {
    table_i::F_N_HIGH
}
fn r_f_high() -> f64 {
    table_i::R_F_HIGH
}
fn k_g() -> f64 {
    table_i::ALPHA_R_G
}
fn d_g() -> f64 {
    table_i::D_G_LOW_MM
}
fn mm_per_unit() -> f64 {
    1000.0
}
fn primitive_mm() -> f64 {
    table_i::ALPHA_A_P_MM
}
fn step_mm() -> f64 {
    table_i::ALPHA_A_X_MM
}
fn r_p() -> f64 {
    table_i::R_P
}

#[derive(Debug, thiserror::Error)]
pub enum RewardError {
    #[error("reward expression {expr:?}: {problem}")]
    Expression { expr: String, problem: ExprError },
    #[error("episode {episode}: reward expression {expr:?}: {problem}")]
    Evaluation { episode: usize, expr: String, problem: ExprError },
    #[error("episode {episode}: no column {column:?} for the reward; the frames hold {}", .columns.join(", "))]
    NoColumn { episode: usize, column: String, columns: Vec<String> },
    #[error("episode {episode}: the reward reads one value of {column}, which holds {width} (name one element: {column}[i])")]
    Width { episode: usize, column: String, width: usize },
    #[error("episode {episode}: {column}[{index}]: the column holds {width} values")]
    Element { episode: usize, column: String, index: usize, width: usize },
    #[error("episode {episode}: the primitive's action component {index} is past the {width} action values")]
    PrimitiveIndex { episode: usize, index: usize, width: usize },
    #[error("seed004 curriculum {curriculum}: Table 3.2 has curricula 1 to 5")]
    Curriculum { curriculum: u8 },
    #[error("{path}: not a reward spec")]
    Spec {
        path: PathBuf,
        #[source]
        source: toml::de::Error,
    },
    #[error("{path}: no [reward] table")]
    NoReward { path: PathBuf },
}

/// A file's `[reward]` table: a reward file of its own, or a build spec whose reward is reused.
pub fn read_spec(path: &Path) -> Result<RewardSpec, crate::Error> {
    #[derive(Deserialize)]
    struct WithReward {
        reward: Option<RewardSpec>,
    }
    let text = std::fs::read_to_string(path).map_err(|e| crate::Error::io(path, e))?;
    let parsed: WithReward = toml::from_str(&text).map_err(|source| RewardError::Spec { path: path.to_owned(), source })?;
    Ok(parsed.reward.ok_or_else(|| RewardError::NoReward { path: path.to_owned() })?)
}

/// Seed 004's curricula (Table 3.2): (first half, second half) as (rotation on, lift on).
fn curriculum(n: u8) -> Result<[(bool, bool); 2], RewardError> {
    let (r, l, rl) = ((true, false), (false, true), (true, true));
    Ok(match n {
        1 => [l, rl],
        2 => [r, rl],
        3 => [rl, rl],
        4 => [rl, r],
        5 => [rl, l],
        curriculum => return Err(RewardError::Curriculum { curriculum }),
    })
}

/// The rewards of one episode's steps.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeReward {
    pub rewards: Vec<f64>,
    /// The step that reached seed 000's goal: the episode is terminal there.
    pub goal_at: Option<usize>,
}

/// A reward spec ready to apply (its expression parsed once), with the curriculum's state.
pub struct Reward {
    spec: RewardSpec,
    expr: Option<Expr>,
    /// Seed 000's current goal distance.
    goal: f64,
    /// Seed 004's curriculum halves, checked once.
    halves: Option<[(bool, bool); 2]>,
}

fn column<'a>(ep: &'a Frames, name: &str, episode: usize) -> Result<(&'a [f64], usize), RewardError> {
    ep.get(name)
        .map(|(v, w)| (v.as_slice(), *w))
        .ok_or_else(|| RewardError::NoColumn { episode, column: name.to_owned(), columns: ep.keys().cloned().collect() })
}

/// The one value per frame a preset reads: a one-value column, or one element of a vector
/// column (`observation.ball_pos[2]`).
fn scalar(ep: &Frames, name: &str, episode: usize) -> Result<Vec<f64>, RewardError> {
    let element = name.strip_suffix(']').and_then(|n| n.rsplit_once('[')).and_then(|(c, i)| Some((c, i.trim().parse::<usize>().ok()?)));
    match (element, ep.get(name)) {
        (_, Some((v, 1))) => Ok(v.clone()),
        (Some((c, i)), None) => match column(ep, c, episode)? {
            (v, w) if i < w => Ok(v.chunks(w).map(|row| row[i]).collect()),
            (_, width) => Err(RewardError::Element { episode, column: c.to_owned(), index: i, width }),
        },
        _ => {
            let (_, width) = column(ep, name, episode)?;
            Err(RewardError::Width { episode, column: name.to_owned(), width })
        }
    }
}

fn row(v: &[f64], w: usize, t: usize) -> &[f64] {
    &v[t * w..(t + 1) * w]
}

impl Reward {
    pub fn new(spec: &RewardSpec) -> Result<Self, RewardError> {
        let expr = match spec {
            RewardSpec::Expression { expr } => Some(expr::parse(expr).map_err(|problem| RewardError::Expression { expr: expr.clone(), problem })?),
            _ => None,
        };
        let halves = match spec {
            RewardSpec::Seed004 { curriculum: Some(c), .. } => Some(curriculum(*c)?),
            _ => None,
        };
        let goal = match spec {
            RewardSpec::Seed000 { d_g, .. } => *d_g,
            _ => 0.0,
        };
        Ok(Self { spec: spec.clone(), expr, goal, halves })
    }

    pub fn spec(&self) -> &RewardSpec {
        &self.spec
    }

    /// The rewards of steps `0..steps` of episode `e` of `n_episodes` (in order), whose frames
    /// are `ep`. Seed 000's preset stops at the step that reaches the goal.
    pub fn episode(&mut self, ep: &Frames, steps: usize, e: usize, n_episodes: usize) -> Result<EpisodeReward, RewardError> {
        let n = ep.values().next().map_or(0, |(v, w)| v.len() / (*w).max(1));
        let steps = steps.min(n);
        let next = |t: usize| if t + 1 < n { t + 1 } else { t };
        let rewards = match &self.spec {
            RewardSpec::Expression { expr: text } => {
                let parsed = self.expr.as_ref().expect("parsed in new");
                (0..steps).map(|t| parsed.eval(ep, t, next(t))).collect::<Result<Vec<f64>, _>>().map_err(|problem| RewardError::Evaluation { episode: e, expr: text.clone(), problem })?
            }
            RewardSpec::Seed001 { pressure, distance, rho1, rho2 } => {
                let (p, pw) = column(ep, pressure, e)?;
                let (d, dw) = column(ep, distance, e)?;
                let sq = |x: &[f64]| x.iter().map(|v| v * v).sum::<f64>();
                (0..steps).map(|t| -(rho1 * sq(row(p, pw, next(t))) + rho2 * sq(row(d, dw, next(t))))).collect()
            }
            RewardSpec::Seed004 { angular_velocity, height, c_r, c_l, z_d, .. } => {
                let av = scalar(ep, angular_velocity, e)?;
                let z = scalar(ep, height, e)?;
                let (rot, lift) = match self.halves {
                    Some(h) => h[usize::from(e >= n_episodes.div_ceil(2))],
                    None => (true, true),
                };
                let (cr, cl) = (if rot { *c_r } else { 0.0 }, if lift { *c_l } else { 0.0 });
                (0..steps).map(|t| cr * av[next(t)] - cl * (z[next(t)] - z_d).abs()).collect()
            }
            RewardSpec::Seed000 { .. } => return self.seed000(ep, steps, e, n),
        };
        Ok(EpisodeReward { rewards, goal_at: None })
    }

    fn seed000(&mut self, ep: &Frames, steps: usize, e: usize, n: usize) -> Result<EpisodeReward, RewardError> {
        let RewardSpec::Seed000 { object_position, normal_force, r_t, k_o, f_low, f_high, r_f_high, k_g, goal_curriculum_max, mm_per_unit, primitive_index, primitive_mm, step_mm, primitive_failed, r_p, .. } = &self.spec else {
            unreachable!("called for the seed000 preset")
        };
        let x = &scalar(ep, object_position, e)?;
        let (f, fw) = column(ep, normal_force, e)?;
        let action = match primitive_index {
            Some(i) => {
                let (a, aw) = column(ep, "action", e)?;
                if *i >= aw {
                    return Err(RewardError::PrimitiveIndex { episode: e, index: *i, width: aw });
                }
                Some((a, aw, *i))
            }
            None => None,
        };
        let failed = primitive_failed.as_ref().map(|c| scalar(ep, c, e)).transpose()?;
        let failed = failed.as_deref();
        let next = |t: usize| if t + 1 < n { t + 1 } else { t };
        let Some(&x0) = x.first() else { return Ok(EpisodeReward { rewards: Vec::new(), goal_at: None }) };
        let mut r = Vec::with_capacity(steps);
        for t in 0..steps {
            let s = next(t);
            let mut charged = 1.0;
            if let Some((a, aw, i)) = action {
                let a_p = row(a, aw, t)[i];
                if a_p > 0.0 {
                    charged = (a_p * primitive_mm / step_mm).max(1.0);
                }
            }
            let d_o = (x[s] - x[t]) * mm_per_unit;
            let f_max = row(f, fw, s).iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let r_f = seed000_force_term(f_max, *f_low, *f_high, *r_f_high);
            let mut total = r_t * charged + k_o * d_o + r_f;
            if failed.is_some_and(|c| c[t] != 0.0) {
                total += r_p;
            }
            if (x[s] - x0) * mm_per_unit >= self.goal {
                total += k_g * self.goal;
                r.push(total);
                if let Some(max) = goal_curriculum_max {
                    self.goal = (self.goal + 1.0).min(*max);
                }
                return Ok(EpisodeReward { rewards: r, goal_at: Some(t) });
            }
            r.push(total);
        }
        Ok(EpisodeReward { rewards: r, goal_at: None })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(reward: &str) -> RewardSpec {
        toml::from_str(reward).unwrap()
    }

    fn frames(cols: &[(&str, Vec<f64>)]) -> Frames {
        cols.iter().map(|(n, v)| (n.to_string(), (v.clone(), 1))).collect()
    }

    /// Seed 000's curriculum on terminal goals: d_g starts at 20 mm and grows by 1 mm per success.
    #[test]
    fn seed000_goal_grows_after_each_success() {
        let s = spec("preset = \"seed000\"\nobject_position = \"x\"\nnormal_force = \"f\"\ngoal_curriculum_max = 21.0\n");
        let mut reward = Reward::new(&s).unwrap();
        // 10 mm per step: the goal of 20 mm is reached on the step into frame 2, then 21 mm on frame 3.
        let ep = frames(&[("x", vec![0.0, 0.010, 0.020, 0.030, 0.040]), ("f", vec![0.0; 5])]);
        let r1 = reward.episode(&ep, 5, 0, 3).unwrap();
        assert_eq!(r1.goal_at, Some(1));
        assert!((r1.rewards[1] - (-0.1 + 50.0 + 2.0 * 20.0)).abs() < 1e-9);
        let r2 = reward.episode(&ep, 5, 1, 3).unwrap();
        assert_eq!(r2.goal_at, Some(2), "d_g is 21 mm now");
        let r3 = reward.episode(&ep, 5, 2, 3).unwrap();
        assert_eq!(r3.goal_at, Some(2), "capped at 21 mm");
        assert!((r3.rewards[2] - (-0.1 + 50.0 + 2.0 * 21.0)).abs() < 1e-9);
    }

    /// Seed 004, curriculum 2 [R | R+L]: the first half of the episodes rewards rotation only.
    #[test]
    fn seed004_curriculum_switches_at_the_middle_episode() {
        let s = spec("preset = \"seed004\"\nangular_velocity = \"w\"\nheight = \"z\"\ncurriculum = 2\n");
        let ep = frames(&[("w", vec![1.0, 1.0]), ("z", vec![0.035, 0.035])]);
        let r = |e| Reward::new(&s).unwrap().episode(&ep, 2, e, 4).unwrap().rewards[0];
        assert!((r(0) - 0.51).abs() < 1e-12 && (r(1) - 0.51).abs() < 1e-12);
        assert!((r(2) - (0.51 - 0.49 * 0.010)).abs() < 1e-12);
        let six = spec("preset = \"seed004\"\nangular_velocity = \"w\"\nheight = \"z\"\ncurriculum = 6\n");
        assert!(matches!(Reward::new(&six), Err(RewardError::Curriculum { curriculum: 6 })));
    }

    /// Columns a preset reads one value of must hold one (an empty or a vector column used to
    /// be indexed at [0]), and a missing column is named.
    #[test]
    fn preset_columns_of_the_wrong_width_are_errors_not_panics() {
        let s = spec("preset = \"seed004\"\nangular_velocity = \"w\"\nheight = \"z\"\n");
        let mut wide = frames(&[("z", vec![0.0, 0.0])]);
        wide.insert("w".into(), (vec![1.0, 2.0, 3.0, 4.0], 2));
        assert!(matches!(Reward::new(&s).unwrap().episode(&wide, 2, 0, 1), Err(RewardError::Width { width: 2, .. })));
        // One element of a vector column: w[1] is 2 then 4; the reward of step 0 reads frame 1.
        let element = spec("preset = \"seed004\"\nangular_velocity = \"w[1]\"\nheight = \"z\"\n");
        let r = Reward::new(&element).unwrap().episode(&wide, 2, 0, 1).unwrap();
        assert!((r.rewards[0] - (0.51 * 4.0 - 0.49 * 0.025)).abs() < 1e-12, "{:?}", r.rewards);
        let past = spec("preset = \"seed004\"\nangular_velocity = \"w[2]\"\nheight = \"z\"\n");
        assert!(matches!(Reward::new(&past).unwrap().episode(&wide, 2, 0, 1), Err(RewardError::Element { index: 2, width: 2, .. })));
        let mut empty = frames(&[("z", vec![0.0, 0.0])]);
        empty.insert("w".into(), (Vec::new(), 0));
        assert!(matches!(Reward::new(&s).unwrap().episode(&empty, 2, 0, 1), Err(RewardError::Width { width: 0, .. })));
        let s0 = spec("preset = \"seed000\"\nobject_position = \"x\"\nnormal_force = \"f\"\nprimitive_index = 2\n");
        let mut ep = frames(&[("x", vec![0.0, 0.001]), ("f", vec![0.0, 0.0])]);
        ep.insert("action".into(), (vec![0.0; 4], 2));
        assert!(matches!(Reward::new(&s0).unwrap().episode(&ep, 2, 0, 1), Err(RewardError::PrimitiveIndex { index: 2, width: 2, .. })));
        let missing = frames(&[("x", vec![0.0])]);
        assert!(matches!(Reward::new(&s0).unwrap().episode(&missing, 1, 0, 1), Err(RewardError::NoColumn { .. })));
    }
}
