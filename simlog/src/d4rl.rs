//! D4RL-style HDF5 files: flat per-step arrays (`observations`, `actions`, `rewards`, `terminals`,
//! `timeouts`, `infos/*`, optionally `next_observations`) cut into episodes after every step that
//! is terminal or timed out. Episodes are read one at a time, as row ranges.

use std::path::Path;

use super::episode::{self, EpisodeLog, Imported, LogArray, LogSource, Values};
use super::h5;
use super::SimOptions;
use crate::Error;

pub fn import(file: &Path, out: &Path, opts: &SimOptions) -> Result<Imported, Error> {
    let h = h5::open(file)?;
    let root: &hdf5::Group = &h;
    let mut arrays: Vec<(String, String, hdf5::Dataset)> = Vec::new();
    for (member, column) in
        [("observations", "observation.state"), ("actions", "action"), ("rewards", "next.reward")]
    {
        arrays.push((member.into(), column.into(), h5::dataset(file, root, member)?));
    }
    // Both flags are always written: a missing one is all false.
    let mut flags = Vec::new();
    for member in ["terminals", "timeouts"] {
        let f = match h5::has(root, member) {
            true => Some(h5::read(file, &h5::dataset(file, root, member)?, None)?.values.truthy()),
            false => None,
        };
        flags.push((member, f));
    }
    if h5::has(root, "infos") {
        let infos = h.group("infos").map_err(|e| Error::array(file, "infos", e.to_string()))?;
        for (path, ds) in h5::datasets_below(file, &infos)? {
            arrays.push((format!("infos/{path}"), format!("info.{}", path.replace('/', ".")), ds));
        }
    }
    let rows = arrays[0].2.shape().first().copied().unwrap_or(0);
    for (member, _, ds) in &arrays {
        let n = ds.shape().first().copied().unwrap_or(0);
        if n != rows {
            return Err(Error::array(file, member, format!("{n} rows, observations has {rows}")));
        }
    }
    for (member, f) in &flags {
        if let Some(f) = f.as_ref().filter(|f| f.len() != rows) {
            return Err(Error::array(
                file,
                *member,
                format!("{} rows, observations has {rows}", f.len()),
            ));
        }
    }
    let next_obs = if h5::has(root, "next_observations") {
        Some(h5::dataset(file, root, "next_observations")?)
    } else {
        None
    };
    if let Some(ds) = &next_obs {
        if ds.shape() != arrays[0].2.shape() {
            return Err(Error::array(
                file,
                "next_observations",
                format!("shape {:?}, observations has {:?}", ds.shape(), arrays[0].2.shape()),
            ));
        }
    }
    // Episodes end after each terminal or timeout step; rows after the last one form a final,
    // truncated episode (D4RL's own sequence_dataset keeps them too).
    let flag = |i: usize, t: usize| flags[i].1.as_ref().is_some_and(|f| f[t]);
    let mut ends: Vec<usize> =
        (0..rows).filter(|&t| flag(0, t) || flag(1, t)).map(|t| t + 1).collect();
    let mut notes = Vec::new();
    if ends.last() != Some(&rows) && rows > 0 {
        notes.push(format!(
            "{} rows after the last terminal or timeout form a last episode, marked truncated",
            rows - ends.last().copied().unwrap_or(0)
        ));
        ends.push(rows);
    }
    for (member, f) in &flags {
        if f.is_none() {
            notes.push(format!("no `{member}` array: taken as all false"));
        }
    }
    if next_obs.is_some() {
        notes.push("next_observations gives each episode's final observation (an extra final_observation frame)".into());
    }
    let starts: Vec<usize> = std::iter::once(0).chain(ends.iter().copied()).collect();
    let episodes = starts.into_iter().zip(ends.clone()).map(|(from, to)| {
        let mut log = EpisodeLog::default();
        for (member, column, ds) in &arrays {
            let mut a = h5::read(file, ds, Some(from..to))?;
            if let (Some(next), "observations") = (&next_obs, member.as_str()) {
                a.append(&h5::read(file, next, Some(to - 1..to))?)
                    .map_err(|e| Error::array(file, "next_observations", e))?;
            }
            log.insert(column.clone(), member.clone(), a);
        }
        let n = to - from;
        let done: Vec<bool> = (from..to).map(|t| flag(0, t)).collect();
        let trunc: Vec<bool> = (from..to).map(|t| flag(1, t)).collect();
        log.insert("next.done", "terminals", LogArray::new(Values::Bool(done), &[n]));
        log.insert("next.truncated", "timeouts", LogArray::new(Values::Bool(trunc), &[n]));
        Ok(log)
    });
    let task = opts.task.clone().unwrap_or_else(|| {
        file.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default()
    });
    let src = LogSource {
        path: file,
        format: "d4rl-hdf5",
        task: &task,
        fps: opts.fps,
        provenance: serde_json::json!({"episode_ends": ends}),
        notes,
    };
    episode::write(out, src, episodes)
}
