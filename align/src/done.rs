//! How a built episode ends: terminal rules cut it where a column crosses a threshold, the
//! reward (one implementation with `taxel relabel`: `taxel_features::reward`) may end it at a
//! goal, and an episode that ends on neither is truncated at its last frame.

use taxel_features::reward::{Frames, Reward};

use crate::spec::BuildSpec;
use crate::Error;

/// Rewards (when the spec has one), next.done and next.truncated of one episode.
pub struct Flags {
    pub reward: Option<Vec<f64>>,
    pub done: Vec<bool>,
    pub truncated: Vec<bool>,
}

/// Episode `e` of `n_episodes` (in build order), its frames `ep`.
pub fn episode_flags(
    spec: &BuildSpec,
    reward: Option<&mut Reward>,
    ep: &Frames,
    e: usize,
    n_episodes: usize,
    notes: &mut Vec<String>,
) -> Result<Flags, Error> {
    let n = ep.values().next().map_or(0, |(v, w)| v.len() / (*w).max(1));
    // Terminal rules: when one holds on frame k, the step k−1 → k ended the episode: frame
    // k−1 is its last, terminal, and its reward reads frame k.
    let mut end = n;
    for th in &spec.done.terminal {
        let (v, w) = ep.get(&th.column).ok_or_else(|| Error::DoneColumn {
            episode: e,
            column: th.column.clone(),
            columns: ep.keys().cloned().collect(),
        })?;
        for t in 0..end {
            let m = v[t * w..(t + 1) * w].iter().copied().fold(f64::NEG_INFINITY, f64::max);
            if th.above.is_some_and(|a| m > a) || th.below.is_some_and(|b| m < b) {
                end = t;
                break;
            }
        }
    }
    if end == 0 {
        notes.push(format!(
            "episode {e}: a terminal rule holds on its first frame: it has no step and is left out"
        ));
    }
    let mut done = vec![false; n];
    let rewards = match reward {
        Some(r) => {
            let r = r.episode(ep, end, e, n_episodes)?;
            if let Some(t) = r.goal_at {
                end = t + 1;
                done[t] = true;
            }
            Some(r.rewards)
        }
        None => None,
    };
    done.truncate(end);
    if end < n && end > 0 {
        done[end - 1] = true;
        notes.push(format!("episode {e}: terminal at frame {} (a done rule or the goal): the {} frames after it are dropped", end - 1, n - end));
    }
    let reward = rewards.map(|mut r| {
        r.truncate(end);
        r
    });
    let mut truncated = vec![false; end];
    if end > 0 && !done[end - 1] {
        truncated[end - 1] = true;
    }
    Ok(Flags { reward, done, truncated })
}
