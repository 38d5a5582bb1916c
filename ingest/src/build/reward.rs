//! Rewards and done flags of built episodes: the seeds' reward presets over the frame columns
//! (the reward of frame t is earned by the step t → t+1, so it reads frame t+1; the last frame
//! reads itself), terminal rules that end an episode early, and truncation at the episode's end.

use indexmap::IndexMap;

use super::spec::{BuildSpec, RewardSpec};
use crate::error::Error;

type Columns = IndexMap<String, (Vec<f64>, usize)>;

fn column<'a>(ep: &'a Columns, name: &str, episode: usize) -> Result<(&'a [f64], usize), Error> {
    ep.get(name).map(|(v, w)| (v.as_slice(), *w)).ok_or_else(|| {
        let names: Vec<&str> = ep.keys().map(String::as_str).collect();
        Error::Request(format!("episode {episode}: no column {name:?} for the reward or done rules; the frames hold {}", names.join(", ")))
    })
}

fn row(v: &[f64], w: usize, t: usize) -> &[f64] {
    &v[t * w..(t + 1) * w]
}

/// Seed 004's curricula (Table 3.2): (first half, second half) as (rotation on, lift on).
fn curriculum(n: u8) -> Result<[(bool, bool); 2], Error> {
    let (r, l, rl) = ((true, false), (false, true), (true, true));
    Ok(match n {
        1 => [l, rl],
        2 => [r, rl],
        3 => [rl, rl],
        4 => [rl, r],
        5 => [rl, l],
        other => return Err(Error::Request(format!("seed004 curriculum {other}: Table 3.2 has curricula 1 to 5"))),
    })
}

/// Rewards (when the spec has one), next.done and next.truncated of one episode.
pub type EpisodeFlags = (Option<Vec<f64>>, Vec<bool>, Vec<bool>);

/// What carries from one episode to the next: seed 000's current goal distance.
pub struct Curriculum {
    goal: f64,
}

impl Curriculum {
    pub fn new(spec: &BuildSpec) -> Self {
        let goal = match &spec.reward {
            Some(RewardSpec::Seed000 { d_g, .. }) => *d_g,
            _ => 0.0,
        };
        Self { goal }
    }
}

/// Episode `e` of `n_episodes` (in build order): its rewards (when the spec has a reward),
/// next.done and next.truncated; an episode that ends on a terminal rule is cut there.
pub fn episode_flags(spec: &BuildSpec, ep: &Columns, e: usize, n_episodes: usize, state: &mut Curriculum, notes: &mut Vec<String>) -> Result<EpisodeFlags, Error> {
    let goal = &mut state.goal;
    {
        let n = ep.values().next().map_or(0, |(v, w)| v.len() / (*w).max(1));
        let mut done = vec![false; n];
        // Terminal rules: when one holds on frame k, the step k−1 → k ended the episode: frame
        // k−1 is its last, terminal, and its reward reads frame k.
        let mut end = n;
        for th in &spec.done.terminal {
            let (v, w) = column(ep, &th.column, e)?;
            for t in 0..end {
                let m = row(v, w, t).iter().copied().fold(f64::NEG_INFINITY, f64::max);
                if th.above.is_some_and(|a| m > a) || th.below.is_some_and(|b| m < b) {
                    end = t;
                    break;
                }
            }
        }
        if end == 0 {
            notes.push(format!("episode {e}: a terminal rule holds on its first frame: it has no step and is left out"));
        }
        let next = |t: usize| if t + 1 < n { t + 1 } else { t };
        let mut reward = None;
        match &spec.reward {
            None => {}
            Some(RewardSpec::Expression { expr }) => {
                let parsed = super::expr::parse(expr).map_err(|e| Error::Request(format!("reward expression {expr:?}: {e}")))?;
                let r: Result<Vec<f64>, String> = (0..end).map(|t| parsed.eval(ep, t, next(t))).collect();
                reward = Some(r.map_err(|why| Error::Request(format!("episode {e}: reward expression {expr:?}: {why}")))?);
            }
            Some(RewardSpec::Seed001 { pressure, distance, rho1, rho2 }) => {
                let (p, pw) = column(ep, pressure, e)?;
                let (d, dw) = column(ep, distance, e)?;
                let sq = |x: &[f64]| x.iter().map(|v| v * v).sum::<f64>();
                reward = Some((0..end).map(|t| -(rho1 * sq(row(p, pw, next(t))) + rho2 * sq(row(d, dw, next(t))))).collect());
            }
            Some(RewardSpec::Seed004 { angular_velocity, height, c_r, c_l, z_d, curriculum: c }) => {
                let (av, aw) = column(ep, angular_velocity, e)?;
                let (z, zw) = column(ep, height, e)?;
                let (rot, lift) = match c {
                    Some(c) => curriculum(*c)?[usize::from(e >= n_episodes.div_ceil(2))],
                    None => (true, true),
                };
                let (cr, cl) = (if rot { *c_r } else { 0.0 }, if lift { *c_l } else { 0.0 });
                reward = Some((0..end).map(|t| cr * row(av, aw, next(t))[0] - cl * (row(z, zw, next(t))[0] - z_d).abs()).collect());
            }
            Some(RewardSpec::Seed000 { object_position, normal_force, r_t, k_o, f_low, f_high, r_f_high, k_g, goal_curriculum_max, mm_per_unit, primitive_index, primitive_mm, step_mm, primitive_failed, r_p, .. }) => {
                let (x, xw) = column(ep, object_position, e)?;
                let (f, fw) = column(ep, normal_force, e)?;
                let action = primitive_index.map(|_| column(ep, "action", e)).transpose()?;
                let failed = primitive_failed.as_ref().map(|c| column(ep, c, e)).transpose()?;
                let x0 = row(x, xw, 0)[0];
                let mut r = Vec::with_capacity(end);
                let mut goal_at = None;
                for t in 0..end {
                    let s = next(t);
                    let mut steps = 1.0;
                    if let (Some(i), Some((a, aw))) = (primitive_index, action) {
                        let a_p = row(a, aw, t).get(*i).copied().unwrap_or(0.0);
                        if a_p > 0.0 {
                            steps = (a_p * primitive_mm / step_mm).max(1.0);
                        }
                    }
                    let d_o = (row(x, xw, s)[0] - row(x, xw, t)[0]) * mm_per_unit;
                    let f_max = row(f, fw, s).iter().copied().fold(f64::NEG_INFINITY, f64::max);
                    let r_f = if f_max < *f_low {
                        0.0
                    } else if f_max > *f_high {
                        *r_f_high
                    } else {
                        (f_max - f_low).powi(2)
                    };
                    let mut total = r_t * steps + k_o * d_o + r_f;
                    if let Some((c, cw)) = failed {
                        if row(c, cw, t)[0] != 0.0 {
                            total += r_p;
                        }
                    }
                    if (row(x, xw, s)[0] - x0) * mm_per_unit >= *goal {
                        total += k_g * *goal;
                        r.push(total);
                        goal_at = Some(t);
                        if let Some(max) = goal_curriculum_max {
                            *goal = (*goal + 1.0).min(*max);
                        }
                        break;
                    }
                    r.push(total);
                }
                if let Some(t) = goal_at {
                    end = t + 1;
                    done[t] = true;
                }
                reward = Some(r);
            }
        }
        done.truncate(end);
        if end < n && end > 0 {
            done[end - 1] = true;
            notes.push(format!("episode {e}: terminal at frame {} (a done rule or the goal): the {} frames after it are dropped", end - 1, n - end));
        }
        if let Some(r) = reward.as_mut() {
            r.truncate(end);
        }
        let mut trunc = vec![false; end];
        if end > 0 && !done[end - 1] {
            trunc[end - 1] = true;
        }
        Ok((reward, done, trunc))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(reward: &str) -> BuildSpec {
        toml::from_str(&format!("fps = 10\n[episodes]\nby = \"file\"\ntopic = \"/x\"\n[reward]\n{reward}")).unwrap()
    }

    fn frames(cols: &[(&str, Vec<f64>)]) -> Columns {
        cols.iter().map(|(n, v)| (n.to_string(), (v.clone(), 1))).collect()
    }

    /// Seed 000's curriculum on terminal goals: d_g starts at 20 mm and grows by 1 mm per success.
    #[test]
    fn seed000_goal_grows_after_each_success() {
        let s = spec("preset = \"seed000\"\nobject_position = \"x\"\nnormal_force = \"f\"\ngoal_curriculum_max = 21.0\n");
        let mut state = Curriculum::new(&s);
        let mut notes = Vec::new();
        // 10 mm per step: the goal of 20 mm is reached on the step into frame 2, then 21 mm on frame 3.
        let ep = frames(&[("x", vec![0.0, 0.010, 0.020, 0.030, 0.040]), ("f", vec![0.0; 5])]);
        let (r1, d1, _) = episode_flags(&s, &ep, 0, 3, &mut state, &mut notes).unwrap();
        assert_eq!(d1, vec![false, true]);
        assert!((r1.unwrap()[1] - (-0.1 + 50.0 + 2.0 * 20.0)).abs() < 1e-9);
        let (_, d2, _) = episode_flags(&s, &ep, 1, 3, &mut state, &mut notes).unwrap();
        assert_eq!(d2, vec![false, false, true], "d_g is 21 mm now");
        let (r3, d3, _) = episode_flags(&s, &ep, 2, 3, &mut state, &mut notes).unwrap();
        assert_eq!(d3.len(), 3, "capped at 21 mm");
        assert!((r3.unwrap()[2] - (-0.1 + 50.0 + 2.0 * 21.0)).abs() < 1e-9);
    }

    /// Seed 004, curriculum 2 [R | R+L]: the first half of the episodes rewards rotation only.
    #[test]
    fn seed004_curriculum_switches_at_the_middle_episode() {
        let s = spec("preset = \"seed004\"\nangular_velocity = \"w\"\nheight = \"z\"\ncurriculum = 2\n");
        let ep = frames(&[("w", vec![1.0, 1.0]), ("z", vec![0.035, 0.035])]);
        let r = |e| episode_flags(&s, &ep, e, 4, &mut Curriculum::new(&s), &mut Vec::new()).unwrap().0.unwrap()[0];
        assert!((r(0) - 0.51).abs() < 1e-12 && (r(1) - 0.51).abs() < 1e-12);
        assert!((r(2) - (0.51 - 0.49 * 0.010)).abs() < 1e-12);
        let six = spec("preset = \"seed004\"\nangular_velocity = \"w\"\nheight = \"z\"\ncurriculum = 6\n");
        assert!(episode_flags(&six, &ep, 0, 1, &mut Curriculum::new(&six), &mut Vec::new()).is_err());
    }
}
