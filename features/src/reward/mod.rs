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
use taxel_datasets::columns::ColumnPart;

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
    #[serde(rename = "cluttered-manoeuvre", alias = "seed001")]
    ClutteredManoeuvre {
        pressure: String,
        distance: String,
        #[serde(default = "one")]
        rho1: f64,
        #[serde(default = "one")]
        rho2: f64,
    },
    /// Seed 004, eq. 3.1: r = c_R θ̇_y − c_L |z_b − z_d| with c_R = 0.51, c_L = 0.49 and, as the
    /// thesis works (Table 2.1), heights in mm: z_b the ball centre's height above the ground,
    /// z_d = 60 mm (25 mm above the resting centre at 35 mm); `curriculum` 1–5 (Table 3.2)
    /// switches the coefficients at the middle episode.
    #[serde(rename = "in-hand-ball", alias = "seed004")]
    InHandBall {
        /// θ̇_y in rad/s.
        angular_velocity: String,
        /// The ball centre's height, in units of `1 / mm_per_unit` mm from `height_reference`.
        height: String,
        #[serde(default = "c_r")]
        c_r: f64,
        #[serde(default = "c_l")]
        c_l: f64,
        /// z_d in mm above the ground.
        #[serde(default = "z_d_mm")]
        z_d: f64,
        /// Millimetres per unit of `height` (1000 for metres, as MuJoCo logs it).
        #[serde(default = "mm_per_unit")]
        mm_per_unit: f64,
        #[serde(default)]
        height_reference: HeightReference,
        /// The resting ball centre's height above the ground, mm (the 70 mm ball's radius).
        #[serde(default = "rest_height_mm")]
        rest_height_mm: f64,
        curriculum: Option<u8>,
    },
    /// Seed 000, eq. 1–4: r = r_t + r_o + r_f + r_g + r_p with r_t = −0.1 per step, r_o = 5.0 ·
    /// the object's forward displacement this step, r_f from the maximum normal force
    /// (f_n^l = 0.2 N, f_n^h = 1.5 N, r_f^h = −10), r_g = 2.0 · d_g once the displacement reaches
    /// d_g (20 mm, +1 mm per success up to 50 mm), r_p = −10 when a backward adjustment failed.
    #[serde(rename = "retrieval", alias = "seed000")]
    Retrieval {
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
        /// The curriculum on terminal goals: d_g grows by 1 mm after each success, up to d_g^h
        /// (50 mm); set it to `d_g` for the ablation without the curriculum (IV-D).
        #[serde(default = "d_g_high")]
        goal_curriculum_max: f64,
        /// Millimetres per unit of `object_position` (1000 for metres).
        #[serde(default = "mm_per_unit")]
        mm_per_unit: f64,
        /// The backward-adjust primitive: the action component a_p (index). A step with a_p > 0
        /// is charged r_t for each step of `step_mm` (α_{a,x}) that moves of a_x alone would take
        /// to back off a_p · `primitive_mm` (α_{a,p}) and come forward again (Fig. 4's steps 2
        /// and 3; the re-centring of step 1 and a longer re-approach are unknown from the action,
        /// so a recording that knows them gives `charged_steps`).
        primitive_index: Option<usize>,
        #[serde(default = "primitive_mm")]
        primitive_mm: f64,
        #[serde(default = "step_mm")]
        step_mm: f64,
        /// A column with the control steps each step took as a_x/a_y moves (the simulator's
        /// `observation.step_cost[0]`), read at frame t+1 like the rest of the step's outcome;
        /// it replaces the charge computed from `primitive_index`.
        charged_steps: Option<String>,
        /// A column, read at frame t+1, that is nonzero when the step's primitive failed to
        /// re-establish contact: r_p.
        primitive_failed: Option<String>,
        #[serde(default = "r_p")]
        r_p: f64,
    },
}

/// What seed 004's `height` column is measured from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum HeightReference {
    /// The ground: the thesis's z_b.
    #[default]
    Ground,
    /// The resting ball centre: the lift (`rest_height_mm` is added).
    Rest,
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

/// The control steps seed 000 charges r_t for (III-B-2): one, or for a backward adjustment
/// (a_p > 0) the steps of `step_mm` that a_x alone would take to back off a_p · `primitive_mm`
/// and return.
pub fn primitive_charge(a_p: f64, primitive_mm: f64, step_mm: f64) -> f64 {
    if a_p > 0.0 {
        (2.0 * (a_p * primitive_mm / step_mm).ceil()).max(1.0)
    } else {
        1.0
    }
}

/// Seed 000's eq. 3: r_f from the largest normal force of the pad.
pub fn retrieval_force_term(f_max: f64, f_low: f64, f_high: f64, r_f_high: f64) -> f64 {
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
fn z_d_mm() -> f64 {
    60.0
}
fn rest_height_mm() -> f64 {
    35.0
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
fn d_g_high() -> f64 {
    table_i::D_G_HIGH_MM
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
    #[error("episode {episode}: {column} spans {min_mm:.1} to {max_mm:.1} mm above the ground (mm_per_unit = {mm_per_unit}, height_reference = {reference:?}), but seed 004's ball centre rests at {rest_mm} mm, and a centre below half of that or above 1 m is not the ball's: the units or the reference are not the column's")]
    HeightRange {
        episode: usize,
        column: String,
        min_mm: f64,
        max_mm: f64,
        mm_per_unit: f64,
        reference: HeightReference,
        rest_mm: f64,
    },
    #[error("in-hand-ball curriculum {curriculum}: Table 3.2 has curricula 1 to 5")]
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
    let parsed: WithReward = toml::from_str(&text)
        .map_err(|source| RewardError::Spec { path: path.to_owned(), source })?;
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

fn column<'a>(
    ep: &'a Frames,
    name: &str,
    episode: usize,
) -> Result<(&'a [f64], usize), RewardError> {
    ep.get(name).map(|(v, w)| (v.as_slice(), *w)).ok_or_else(|| RewardError::NoColumn {
        episode,
        column: name.to_owned(),
        columns: ep.keys().cloned().collect(),
    })
}

/// The one value per frame a preset reads: a one-value column, or one element of a vector
/// column (`observation.ball_pos[2]`, a [`ColumnPart`] of one value).
fn scalar(ep: &Frames, name: &str, episode: usize) -> Result<Vec<f64>, RewardError> {
    match (ColumnPart::parse(name), ep.get(name)) {
        (_, Some((v, 1))) => Ok(v.clone()),
        (Some(part), None) => match column(ep, part.column, episode)? {
            (v, w) if part.values(w).is_some_and(|r| r.len() == 1) => {
                Ok(v.chunks(w).map(|row| row[part.start]).collect())
            }
            (_, width) => Err(RewardError::Element {
                episode,
                column: part.column.to_owned(),
                index: part.start,
                width,
            }),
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
            RewardSpec::Expression { expr } => Some(
                expr::parse(expr)
                    .map_err(|problem| RewardError::Expression { expr: expr.clone(), problem })?,
            ),
            _ => None,
        };
        let halves = match spec {
            RewardSpec::InHandBall { curriculum: Some(c), .. } => Some(curriculum(*c)?),
            _ => None,
        };
        let goal = match spec {
            RewardSpec::Retrieval { d_g, .. } => *d_g,
            _ => 0.0,
        };
        Ok(Self { spec: spec.clone(), expr, goal, halves })
    }

    pub fn spec(&self) -> &RewardSpec {
        &self.spec
    }

    /// The rewards of steps `0..steps` of episode `e` of `n_episodes` (in order), whose frames
    /// are `ep`. Seed 000's preset stops at the step that reaches the goal.
    pub fn episode(
        &mut self,
        ep: &Frames,
        steps: usize,
        e: usize,
        n_episodes: usize,
    ) -> Result<EpisodeReward, RewardError> {
        let n = ep.values().next().map_or(0, |(v, w)| v.len() / (*w).max(1));
        let steps = steps.min(n);
        let next = |t: usize| if t + 1 < n { t + 1 } else { t };
        let rewards = match &self.spec {
            RewardSpec::Expression { expr: text } => {
                let parsed = self.expr.as_ref().expect("parsed in new");
                (0..steps)
                    .map(|t| parsed.eval(ep, t, next(t)))
                    .collect::<Result<Vec<f64>, _>>()
                    .map_err(|problem| RewardError::Evaluation {
                        episode: e,
                        expr: text.clone(),
                        problem,
                    })?
            }
            RewardSpec::ClutteredManoeuvre { pressure, distance, rho1, rho2 } => {
                let (p, pw) = column(ep, pressure, e)?;
                let (d, dw) = column(ep, distance, e)?;
                let sq = |x: &[f64]| x.iter().map(|v| v * v).sum::<f64>();
                (0..steps)
                    .map(|t| -(rho1 * sq(row(p, pw, next(t))) + rho2 * sq(row(d, dw, next(t)))))
                    .collect()
            }
            RewardSpec::InHandBall {
                angular_velocity,
                height,
                c_r,
                c_l,
                z_d,
                mm_per_unit,
                height_reference,
                rest_height_mm,
                ..
            } => {
                let av = scalar(ep, angular_velocity, e)?;
                let offset = match height_reference {
                    HeightReference::Ground => 0.0,
                    HeightReference::Rest => *rest_height_mm,
                };
                let z: Vec<f64> =
                    scalar(ep, height, e)?.iter().map(|h| h * mm_per_unit + offset).collect();
                let (min_mm, max_mm) =
                    z.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                        (lo.min(v), hi.max(v))
                    });
                // Half the radius below rest is more than a soft contact sinks; 1 m is five palms up.
                if !z.is_empty()
                    && (min_mm < rest_height_mm / 2.0
                        || max_mm > 1000.0
                        || !min_mm.is_finite()
                        || !max_mm.is_finite())
                {
                    return Err(RewardError::HeightRange {
                        episode: e,
                        column: height.clone(),
                        min_mm,
                        max_mm,
                        mm_per_unit: *mm_per_unit,
                        reference: *height_reference,
                        rest_mm: *rest_height_mm,
                    });
                }
                let (rot, lift) = match self.halves {
                    Some(h) => h[usize::from(e >= n_episodes.div_ceil(2))],
                    None => (true, true),
                };
                let (cr, cl) = (if rot { *c_r } else { 0.0 }, if lift { *c_l } else { 0.0 });
                (0..steps).map(|t| cr * av[next(t)] - cl * (z[next(t)] - z_d).abs()).collect()
            }
            RewardSpec::Retrieval { .. } => return self.retrieval(ep, steps, e, n),
        };
        Ok(EpisodeReward { rewards, goal_at: None })
    }

    fn retrieval(
        &mut self,
        ep: &Frames,
        steps: usize,
        e: usize,
        n: usize,
    ) -> Result<EpisodeReward, RewardError> {
        let RewardSpec::Retrieval {
            object_position,
            normal_force,
            r_t,
            k_o,
            f_low,
            f_high,
            r_f_high,
            k_g,
            goal_curriculum_max,
            mm_per_unit,
            primitive_index,
            primitive_mm,
            step_mm,
            charged_steps,
            primitive_failed,
            r_p,
            ..
        } = &self.spec
        else {
            unreachable!("called for the retrieval preset")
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
        let charged_column = charged_steps.as_ref().map(|c| scalar(ep, c, e)).transpose()?;
        let next = |t: usize| if t + 1 < n { t + 1 } else { t };
        let Some(&x0) = x.first() else {
            return Ok(EpisodeReward { rewards: Vec::new(), goal_at: None });
        };
        let mut r = Vec::with_capacity(steps);
        for t in 0..steps {
            let s = next(t);
            let charged = match (&charged_column, action) {
                (Some(c), _) => c[s],
                (None, Some((a, aw, i))) => {
                    primitive_charge(row(a, aw, t)[i], *primitive_mm, *step_mm)
                }
                (None, None) => 1.0,
            };
            let d_o = (x[s] - x[t]) * mm_per_unit;
            let f_max = row(f, fw, s).iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let r_f = retrieval_force_term(f_max, *f_low, *f_high, *r_f_high);
            let mut total = r_t * charged + k_o * d_o + r_f;
            if failed.is_some_and(|c| c[s] != 0.0) {
                total += r_p;
            }
            if (x[s] - x0) * mm_per_unit >= self.goal {
                total += k_g * self.goal;
                r.push(total);
                self.goal = (self.goal + 1.0).min(goal_curriculum_max.max(self.goal));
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
        let s = spec("preset = \"retrieval\"\nobject_position = \"x\"\nnormal_force = \"f\"\ngoal_curriculum_max = 21.0\n");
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

    /// The presets' first names, after the seeds' folders, still read.
    #[test]
    fn the_folder_names_are_aliases() {
        let cases = [
            ("seed000", "retrieval", "object_position = \"x\"\nnormal_force = \"f\""),
            ("seed001", "cluttered-manoeuvre", "pressure = \"p\"\ndistance = \"d\""),
            ("seed004", "in-hand-ball", "angular_velocity = \"w\"\nheight = \"z\""),
        ];
        for (old, new, columns) in cases {
            let parsed = spec(&format!("preset = \"{old}\"\n{columns}\n"));
            assert_eq!(parsed, spec(&format!("preset = \"{new}\"\n{columns}\n")));
            assert!(
                toml::to_string(&parsed).unwrap().starts_with(&format!("preset = \"{new}\"")),
                "written by its new name"
            );
        }
    }

    /// A preset named with only its columns has Table I's constants, the curriculum on terminal
    /// goals up to d_g^h = 50 mm included (III-B-3).
    #[test]
    fn seed000_defaults_are_table_i() {
        let s = spec("preset = \"retrieval\"\nobject_position = \"x\"\nnormal_force = \"f\"\n");
        let RewardSpec::Retrieval {
            r_t,
            k_o,
            f_low,
            f_high,
            r_f_high,
            k_g,
            d_g,
            goal_curriculum_max,
            r_p,
            primitive_mm,
            step_mm,
            ..
        } = s.clone()
        else {
            unreachable!()
        };
        assert_eq!(
            (r_t, k_o, f_low, f_high, r_f_high, k_g, r_p),
            (-0.1, 5.0, 0.2, 1.5, -10.0, 2.0, -10.0)
        );
        assert_eq!((d_g, goal_curriculum_max, primitive_mm, step_mm), (20.0, 50.0, 30.0, 0.5));
        // 40 episodes that each reach their goal at once: d_g climbs 20, 21, …, 50 and stays there.
        let mut reward = Reward::new(&s).unwrap();
        let ep = frames(&[("x", vec![0.0, 0.1]), ("f", vec![0.0; 2])]);
        let goals: Vec<f64> = (0..40)
            .map(|e| reward.episode(&ep, 2, e, 40).unwrap().rewards[0] - (-0.1 + 5.0 * 100.0))
            .collect();
        for (e, g) in goals.iter().enumerate() {
            assert!((g - 2.0 * (20.0 + e as f64).min(50.0)).abs() < 1e-9, "episode {e}: r_g {g}");
        }
    }

    /// III-B-2: a backward adjustment is charged the steps a_x alone would take. a_p = 0.5 backs
    /// off 15 mm, 30 steps of 0.5 mm, and comes forward the same: r_t · 60; a recording that
    /// knows the steps taken (`charged_steps`) is charged those, and r_p = −10 where it failed.
    #[test]
    fn seed000_charges_the_primitive_as_the_moves_it_replaces() {
        let with = |extra: &str| {
            spec(&format!("preset = \"retrieval\"\nobject_position = \"x\"\nnormal_force = \"f\"\nprimitive_index = 2\n{extra}"))
        };
        let mut ep = frames(&[
            ("x", vec![0.0, 0.0, 0.0]),
            ("f", vec![0.0; 3]),
            ("cost", vec![1.0, 73.0, 1.0]),
            ("failed", vec![0.0, 1.0, 0.0]),
        ]);
        ep.insert("action".into(), (vec![0.3, 0.0, 0.5, 0.3, 0.0, -1.0, 0.0, 0.0, 0.0], 3));
        let r = Reward::new(&with("")).unwrap().episode(&ep, 2, 0, 1).unwrap().rewards;
        assert!((r[0] - (-0.1 * 60.0)).abs() < 1e-9 && (r[1] - -0.1).abs() < 1e-9, "{r:?}");
        assert_eq!(primitive_charge(0.01, 30.0, 0.5), 2.0, "a part of a step is a step");
        let r = Reward::new(&with("charged_steps = \"cost\"\nprimitive_failed = \"failed\"\n"))
            .unwrap()
            .episode(&ep, 2, 0, 1)
            .unwrap()
            .rewards;
        assert!(
            (r[0] - (-0.1 * 73.0 - 10.0)).abs() < 1e-9 && (r[1] - -0.1).abs() < 1e-9,
            "the outcome is read at frame t+1: {r:?}"
        );
    }

    /// Eq. 3.1 with Table 2.1 in mm: the ball centre at z_d = 60 mm costs nothing, at rest (35 mm)
    /// 0.49 · 25; the band's edges [18.75, 31.25] mm above rest cost 0.49 · 6.25. A height in mm
    /// read as metres, or a lift read from the ground, is refused.
    #[test]
    fn seed004_heights_are_the_theses_millimetres() {
        let s = spec("preset = \"in-hand-ball\"\nangular_velocity = \"w\"\nheight = \"z\"\n");
        let ep = frames(&[
            ("w", vec![0.0; 5]),
            ("z", vec![0.060, 0.060, 0.035, 0.035 + 0.01875, 0.035 + 0.03125]),
        ]);
        let r = Reward::new(&s).unwrap().episode(&ep, 4, 0, 1).unwrap().rewards;
        let want = [0.0, -0.49 * 25.0, -0.49 * 6.25, -0.49 * 6.25];
        assert!(r.iter().zip(want).all(|(g, w)| (g - w).abs() < 1e-9), "{r:?}");
        let mm = spec("preset = \"in-hand-ball\"\nangular_velocity = \"w\"\nheight = \"z\"\nmm_per_unit = 1.0\n");
        let in_mm = frames(&[("w", vec![0.0; 2]), ("z", vec![35.0, 60.0])]);
        assert!(
            (Reward::new(&mm).unwrap().episode(&in_mm, 1, 0, 1).unwrap().rewards[0]).abs() < 1e-12
        );
        let err = Reward::new(&s).unwrap().episode(&in_mm, 1, 0, 1).unwrap_err();
        assert!(
            matches!(err, RewardError::HeightRange { .. })
                && err.to_string().contains("60000.0 mm"),
            "{err}"
        );
        let lift = frames(&[("w", vec![0.0; 2]), ("z", vec![0.0, 0.025])]);
        assert!(matches!(
            Reward::new(&s).unwrap().episode(&lift, 1, 0, 1),
            Err(RewardError::HeightRange { .. })
        ));
        let rest = spec("preset = \"in-hand-ball\"\nangular_velocity = \"w\"\nheight = \"z\"\nheight_reference = \"rest\"\n");
        assert!(
            (Reward::new(&rest).unwrap().episode(&lift, 1, 0, 1).unwrap().rewards[0]).abs() < 1e-12,
            "25 mm of lift is z_d"
        );
    }

    /// Seed 004, curriculum 2 [R | R+L]: the first half of the episodes rewards rotation only.
    #[test]
    fn seed004_curriculum_switches_at_the_middle_episode() {
        let s = spec(
            "preset = \"in-hand-ball\"\nangular_velocity = \"w\"\nheight = \"z\"\ncurriculum = 2\n",
        );
        let ep = frames(&[("w", vec![1.0, 1.0]), ("z", vec![0.035, 0.035])]);
        let r = |e| Reward::new(&s).unwrap().episode(&ep, 2, e, 4).unwrap().rewards[0];
        assert!((r(0) - 0.51).abs() < 1e-12 && (r(1) - 0.51).abs() < 1e-12);
        assert!((r(2) - (0.51 - 0.49 * 25.0)).abs() < 1e-12, "35 mm is 25 mm below z_d = 60 mm");
        let six = spec(
            "preset = \"in-hand-ball\"\nangular_velocity = \"w\"\nheight = \"z\"\ncurriculum = 6\n",
        );
        assert!(matches!(Reward::new(&six), Err(RewardError::Curriculum { curriculum: 6 })));
    }

    /// Columns a preset reads one value of must hold one (an empty or a vector column used to
    /// be indexed at [0]), and a missing column is named.
    #[test]
    fn preset_columns_of_the_wrong_width_are_errors_not_panics() {
        let s = spec("preset = \"in-hand-ball\"\nangular_velocity = \"w\"\nheight = \"z\"\n");
        let mut wide = frames(&[("z", vec![0.060, 0.060])]);
        wide.insert("w".into(), (vec![1.0, 2.0, 3.0, 4.0], 2));
        assert!(matches!(
            Reward::new(&s).unwrap().episode(&wide, 2, 0, 1),
            Err(RewardError::Width { width: 2, .. })
        ));
        // One element of a vector column: w[1] is 2 then 4; the reward of step 0 reads frame 1.
        let element =
            spec("preset = \"in-hand-ball\"\nangular_velocity = \"w[1]\"\nheight = \"z\"\n");
        let r = Reward::new(&element).unwrap().episode(&wide, 2, 0, 1).unwrap();
        assert!((r.rewards[0] - 0.51 * 4.0).abs() < 1e-12, "{:?}", r.rewards);
        let past = spec("preset = \"in-hand-ball\"\nangular_velocity = \"w[2]\"\nheight = \"z\"\n");
        assert!(matches!(
            Reward::new(&past).unwrap().episode(&wide, 2, 0, 1),
            Err(RewardError::Element { index: 2, width: 2, .. })
        ));
        let mut empty = frames(&[("z", vec![0.060, 0.060])]);
        empty.insert("w".into(), (Vec::new(), 0));
        assert!(matches!(
            Reward::new(&s).unwrap().episode(&empty, 2, 0, 1),
            Err(RewardError::Width { width: 0, .. })
        ));
        let s0 = spec("preset = \"retrieval\"\nobject_position = \"x\"\nnormal_force = \"f\"\nprimitive_index = 2\n");
        let mut ep = frames(&[("x", vec![0.0, 0.001]), ("f", vec![0.0, 0.0])]);
        ep.insert("action".into(), (vec![0.0; 4], 2));
        assert!(matches!(
            Reward::new(&s0).unwrap().episode(&ep, 2, 0, 1),
            Err(RewardError::PrimitiveIndex { index: 2, width: 2, .. })
        ));
        let missing = frames(&[("x", vec![0.0])]);
        assert!(matches!(
            Reward::new(&s0).unwrap().episode(&missing, 1, 0, 1),
            Err(RewardError::NoColumn { .. })
        ));
    }
}
