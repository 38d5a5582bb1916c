//! The focused-training merge of seed 000 (section IV-A): replay buffers recorded on different
//! object sets are concatenated into one dataset that a single model is trained on offline.
//! With a mix, episodes are sampled so that each source contributes a share of the frames (seed
//! 001 retrains its autoencoder on 40 % old and 60 % new data).

use std::path::{Path, PathBuf};

use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use serde_json::json;

use crate::copy::{copy_episode, writer_like};
use crate::error::Error;
use crate::reader::Dataset;
use crate::writer::Written;

pub struct Source {
    pub tag: String,
    pub path: PathBuf,
}

fn pair(text: &str) -> Result<(&str, &str), Error> {
    text.split_once('=').ok_or_else(|| Error::Pair { text: text.to_owned() })
}

/// The sources of `taxel merge`: every input named by its directory, then each `NAME=PATH` tag
/// names the first untagged input with that path, or adds the path as a new input. Two sources
/// of one name are refused.
pub fn sources(inputs: &[PathBuf], tags: &[String]) -> Result<Vec<Source>, Error> {
    let mut sources: Vec<Source> = inputs
        .iter()
        .map(|p| Source {
            tag: p
                .file_name()
                .map_or_else(|| p.display().to_string(), |n| n.to_string_lossy().into_owned()),
            path: p.clone(),
        })
        .collect();
    let mut tagged = vec![false; sources.len()];
    for t in tags {
        let (name, path) = pair(t)?;
        let path = PathBuf::from(path);
        match sources.iter().zip(&tagged).position(|(s, &done)| s.path == path && !done) {
            Some(i) => {
                sources[i].tag = name.to_owned();
                tagged[i] = true;
            }
            None => {
                sources.push(Source { tag: name.to_owned(), path });
                tagged.push(true);
            }
        }
    }
    for (i, s) in sources.iter().enumerate() {
        if sources[..i].iter().any(|o| o.tag == s.tag) {
            return Err(Error::DuplicateTag { tag: s.tag.clone() });
        }
    }
    Ok(sources)
}

/// `--mix NAME=P,...` as (tag, share) pairs; none when no shares are given.
pub fn parse_mix(shares: &[String]) -> Result<Option<Vec<(String, f64)>>, Error> {
    if shares.is_empty() {
        return Ok(None);
    }
    let parsed = shares
        .iter()
        .map(|m| {
            let (tag, p) = pair(m)?;
            let share = p
                .parse::<f64>()
                .map_err(|_| Error::MixNumber { tag: tag.to_owned(), text: p.to_owned() })?;
            Ok((tag.to_owned(), share))
        })
        .collect::<Result<_, Error>>()?;
    Ok(Some(parsed))
}

#[derive(Default)]
pub struct MergeOptions {
    /// Share of the output frames per source tag; shares must sum to 1.
    pub mix: Option<Vec<(String, f64)>>,
    /// Output frames wanted with a mix (default: as many as the smallest share allows).
    pub frames: Option<u64>,
    pub seed: u64,
}

#[derive(Debug, Serialize)]
pub struct SourceCount {
    pub tag: String,
    pub path: String,
    pub episodes: u64,
    pub frames: u64,
    pub episodes_available: u64,
    pub frames_available: u64,
}

#[derive(Debug, Serialize)]
pub struct MergeReport {
    #[serde(flatten)]
    pub written: Written,
    pub sources: Vec<SourceCount>,
}

/// Refuses inputs a learner could not train on together, naming the first difference.
pub fn check_compatible(a: (&str, &Dataset), b: (&str, &Dataset)) -> Result<(), Error> {
    let ((ta, da), (tb, db)) = (a, b);
    let refuse = |difference: String| {
        Err(Error::Incompatible { first: ta.to_owned(), second: tb.to_owned(), difference })
    };
    if da.info.fps != db.info.fps {
        return refuse(format!("fps {} vs {}", da.info.fps, db.info.fps));
    }
    let (fa, fb) = (da.info.user_features(), db.info.user_features());
    for (name, f) in &fa {
        let Some(g) = fb.get(name) else {
            return refuse(format!("feature {name} is in {ta} but not in {tb}"));
        };
        if f.dtype != g.dtype {
            return refuse(format!(
                "feature {name} is {:?} in {ta} but {:?} in {tb}",
                f.dtype, g.dtype
            ));
        }
        if f.shape != g.shape {
            return refuse(format!(
                "feature {name} has shape {:?} in {ta} but {:?} in {tb}",
                f.shape, g.shape
            ));
        }
        if name == crate::meta::ACTION && f.names != g.names {
            return refuse(format!(
                "the action spaces differ: names {} in {ta} but {} in {tb}",
                f.names, g.names
            ));
        }
    }
    if let Some(name) = fb.keys().find(|n| !fa.contains_key(*n)) {
        return refuse(format!("feature {name} is in {tb} but not in {ta}"));
    }
    Ok(())
}

/// Which episodes of a source to take so that they hold about `target` frames: a seeded shuffle,
/// taken greedily while they fit, then the one remaining episode that brings the total closest.
fn sample_episodes(ds: &Dataset, target: u64, rng: &mut ChaCha8Rng) -> Vec<u64> {
    let mut order: Vec<u64> = (0..ds.episodes.len() as u64).collect();
    order.shuffle(rng);
    let (mut taken, mut rest, mut total) = (Vec::new(), Vec::new(), 0u64);
    for e in order {
        let len = ds.episodes[e as usize].length;
        if total + len <= target {
            total += len;
            taken.push(e);
        } else {
            rest.push(e);
        }
    }
    let gap = target - total;
    if let Some(&best) = rest.iter().min_by_key(|&&e| ds.episodes[e as usize].length.abs_diff(gap))
    {
        if ds.episodes[best as usize].length.abs_diff(gap) < gap {
            taken.push(best);
        }
    }
    taken.sort_unstable();
    taken
}

pub fn merge(
    sources: &[Source],
    out: &Path,
    options: &MergeOptions,
    on_episode: &mut dyn FnMut(u64, u64),
) -> Result<MergeReport, Error> {
    if sources.len() < 2 && options.mix.is_none() {
        return Err(Error::MergeInputs);
    }
    if options.mix.is_none() && options.frames.is_some() {
        return Err(Error::FramesWithoutMix);
    }
    let datasets: Vec<Dataset> =
        sources.iter().map(|s| Dataset::open(&s.path)).collect::<Result<_, _>>()?;
    for (s, d) in sources.iter().zip(&datasets).skip(1) {
        check_compatible((&sources[0].tag, &datasets[0]), (&s.tag, d))?;
    }
    let selection: Vec<Vec<u64>> = match &options.mix {
        None => datasets.iter().map(|d| (0..d.episodes.len() as u64).collect()).collect(),
        Some(mix) => mix_selection(sources, &datasets, mix, options)?,
    };
    let total: u64 = selection.iter().map(|s| s.len() as u64).sum();
    let mut writer = writer_like(&datasets[0], out, datasets[0].info.user_features(), true)?;
    let mut counts = Vec::new();
    let mut done = 0;
    for ((source, ds), episodes) in sources.iter().zip(&datasets).zip(&selection) {
        let mut frames = 0;
        for &e in episodes {
            frames += copy_episode(ds, e, None, &mut writer, Some(&source.tag))?;
            done += 1;
            on_episode(done, total);
        }
        counts.push(SourceCount {
            tag: source.tag.clone(),
            path: source.path.display().to_string(),
            episodes: episodes.len() as u64,
            frames,
            episodes_available: ds.info.total_episodes,
            frames_available: ds.info.total_frames,
        });
    }
    writer.set_provenance("merge", json!({
        "sources": counts,
        "mix": options.mix.as_ref().map(|m| m.iter().map(|(t, p)| (t.clone(), json!(p))).collect::<serde_json::Map<_, _>>()),
        "frames_requested": options.frames,
        "seed": options.seed,
        "inputs_provenance": datasets.iter().map(|d| d.provenance()).collect::<Vec<_>>(),
    }));
    let written = writer.finish()?;
    Ok(MergeReport { written, sources: counts })
}

fn mix_selection(
    sources: &[Source],
    datasets: &[Dataset],
    mix: &[(String, f64)],
    options: &MergeOptions,
) -> Result<Vec<Vec<u64>>, Error> {
    let sum: f64 = mix.iter().map(|(_, p)| p).sum();
    if (sum - 1.0).abs() > 1e-6 || mix.iter().any(|(_, p)| *p < 0.0) {
        return Err(Error::MixShares { sum });
    }
    let share = |tag: &str| mix.iter().find(|(t, _)| t == tag).map(|(_, p)| *p);
    if let Some((t, _)) = mix.iter().find(|(t, _)| !sources.iter().any(|s| &s.tag == t)) {
        return Err(Error::MixSource {
            tag: t.clone(),
            sources: sources.iter().map(|s| s.tag.clone()).collect(),
        });
    }
    let feasible = sources
        .iter()
        .zip(datasets)
        .filter_map(|(s, d)| {
            share(&s.tag).filter(|p| *p > 0.0).map(|p| d.info.total_frames as f64 / p)
        })
        .fold(f64::INFINITY, f64::min);
    let frames = options.frames.unwrap_or(feasible.floor() as u64);
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
    sources
        .iter()
        .zip(datasets)
        .map(|(s, d)| {
            let target = (share(&s.tag).unwrap_or(0.0) * frames as f64).round() as u64;
            if target > d.info.total_frames {
                return Err(Error::MixShare {
                    tag: s.tag.clone(),
                    available: d.info.total_frames,
                    frames,
                    wanted: target,
                });
            }
            Ok(sample_episodes(d, target, &mut rng))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tags_name_inputs_or_add_them() {
        let inputs = [PathBuf::from("runs/a"), PathBuf::from("runs/b")];
        let s = sources(&inputs, &["cuboid=runs/b".into(), "cylinder=runs/c".into()]).unwrap();
        let got: Vec<(&str, &str)> =
            s.iter().map(|s| (s.tag.as_str(), s.path.to_str().unwrap())).collect();
        assert_eq!(got, vec![("a", "runs/a"), ("cuboid", "runs/b"), ("cylinder", "runs/c")]);
        // The same path twice: each tag names the next untagged copy.
        let twice = [PathBuf::from("x/d"), PathBuf::from("x/d")];
        let s = sources(&twice, &["one=x/d".into(), "two=x/d".into()]).unwrap();
        assert_eq!(s.iter().map(|s| s.tag.as_str()).collect::<Vec<_>>(), vec!["one", "two"]);
        assert!(matches!(sources(&twice, &[]), Err(Error::DuplicateTag { .. })));
        assert!(matches!(sources(&inputs, &["cuboid".into()]), Err(Error::Pair { .. })));
        assert_eq!(
            parse_mix(&["a=0.4".into(), "b=0.6".into()]).unwrap(),
            Some(vec![("a".into(), 0.4), ("b".into(), 0.6)])
        );
        assert!(matches!(parse_mix(&["a=lots".into()]), Err(Error::MixNumber { .. })));
        assert_eq!(parse_mix(&[]).unwrap(), None);
    }
}
