//! k-fold assignment of episodes: stratified by a label so every fold sees each class, grouped so
//! that one group (an object, say) never spans folds, for "unseen object" evaluation.

use std::collections::BTreeMap;

use arrow::array::{Array, AsArray};
use arrow::compute::cast;
use arrow::datatypes::DataType;
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::Error;
use crate::reader::Dataset;
use taxel_storage::write_file;

#[derive(Clone, Debug, Default)]
pub struct SplitOptions {
    pub folds: usize,
    pub stratify: Option<String>,
    pub group: Option<String>,
    pub seed: u64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct KFold {
    pub folds: usize,
    pub seed: u64,
    pub stratify: Option<String>,
    pub group: Option<String>,
    /// The fold of each episode, by episode index.
    pub assignment: Vec<usize>,
}

impl KFold {
    /// Episodes of fold `k` (the test fold) and of all others (the training folds).
    pub fn test_train(&self, k: usize) -> (Vec<u64>, Vec<u64>) {
        let (test, train): (Vec<_>, Vec<_>) =
            (0..self.assignment.len() as u64).partition(|&e| self.assignment[e as usize] == k);
        (test, train)
    }
}

/// One value per episode of `column`: `task` and `source` come from the episodes metadata, any
/// other name from a scalar frame column that must be constant within each episode.
pub fn episode_values(ds: &Dataset, column: &str) -> Result<Vec<String>, Error> {
    match column {
        "task" => return Ok(ds.episodes.iter().map(|e| e.tasks.join(";")).collect()),
        "source" if ds.episodes.iter().any(|e| e.source.is_some()) => {
            return Ok(ds.episodes.iter().map(|e| e.source.clone().unwrap_or_default()).collect())
        }
        _ => {}
    }
    let feature = ds.info.feature(column).ok_or_else(|| ds.no_such_column(column))?;
    if feature.shape != [1] {
        return Err(Error::NotScalar { column: column.to_owned(), shape: feature.shape.clone() });
    }
    let mut out = Vec::with_capacity(ds.episodes.len());
    for ep in &ds.episodes {
        let batch = ds.read_episode(ep.index, Some(&[column]))?;
        let values =
            cast(batch.column(0), &DataType::Utf8).map_err(|e| cast_error(ds, column, e))?;
        let values = values.as_string::<i32>();
        let first = if values.is_valid(0) { values.value(0) } else { "" };
        if let Some(r) = (0..values.len()).find(|&r| values.value(r) != first) {
            return Err(Error::LabelChanges {
                column: column.to_owned(),
                episode: ep.index,
                first: first.to_owned(),
                other: values.value(r).to_owned(),
                frame: r,
            });
        }
        out.push(first.to_owned());
    }
    Ok(out)
}

/// One label per frame: the frame's task string for `task`, else a scalar column as text.
pub fn frame_labels(ds: &Dataset, column: &str) -> Result<Vec<String>, Error> {
    let mut out = Vec::with_capacity(ds.info.total_frames as usize);
    if column == "task" {
        let t = ds.load_f32(&["task_index"])?;
        out.extend(t.data.iter().map(|&i| ds.tasks[i as usize].clone()));
        return Ok(out);
    }
    for ep in &ds.episodes {
        let batch = ds.read_episode(ep.index, Some(&[column]))?;
        let values =
            cast(batch.column(0), &DataType::Utf8).map_err(|e| cast_error(ds, column, e))?;
        out.extend(values.as_string::<i32>().iter().map(|v| v.unwrap_or("").to_owned()));
    }
    Ok(out)
}

pub fn kfold(ds: &Dataset, options: &SplitOptions) -> Result<KFold, Error> {
    let n = ds.episodes.len();
    let k = options.folds;
    if k < 2 {
        return Err(Error::Folds { folds: k });
    }
    let labels = match &options.stratify {
        Some(c) => episode_values(ds, c)?,
        None => vec![String::new(); n],
    };
    let groups: Vec<String> = match &options.group {
        Some(c) => episode_values(ds, c)?,
        None => (0..n).map(|e| e.to_string()).collect(),
    };
    let mut members: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
    for (e, g) in groups.iter().enumerate() {
        members.entry(g.as_str()).or_default().push(e);
    }
    if members.len() < k {
        return Err(Error::Groups { folds: k, groups: members.len() });
    }
    let mut order: Vec<Vec<usize>> = members.into_values().collect();
    order.shuffle(&mut ChaCha8Rng::seed_from_u64(options.seed));
    order.sort_by_key(|g| std::cmp::Reverse(g.len()));

    // Greedy: each group (largest first) goes to the fold where its labels are rarest so far,
    // ties broken by the fold's size; with singleton groups this balances every class to ±1.
    let mut label_counts: Vec<BTreeMap<&str, usize>> = vec![BTreeMap::new(); k];
    let mut sizes = vec![0usize; k];
    let mut assignment = vec![0usize; n];
    for group in &order {
        let fold = (0..k)
            .min_by_key(|&f| {
                let rarity: usize = group
                    .iter()
                    .map(|&e| label_counts[f].get(labels[e].as_str()).copied().unwrap_or(0))
                    .sum();
                (rarity, sizes[f], f)
            })
            .expect("k >= 2");
        for &e in group {
            assignment[e] = fold;
            *label_counts[fold].entry(labels[e].as_str()).or_default() += 1;
        }
        sizes[fold] += group.len();
    }
    Ok(KFold {
        folds: k,
        seed: options.seed,
        stratify: options.stratify.clone(),
        group: options.group.clone(),
        assignment,
    })
}

/// Stores the split in `meta/taxel.json` under `splits.kfold` (written to a temporary file and
/// renamed, so a failure leaves the old metadata).
pub fn save_kfold(ds: &Dataset, split: &KFold) -> Result<(), Error> {
    let path = ds.root.join("meta/taxel.json");
    let mut taxel = ds.provenance().unwrap_or_else(|| serde_json::json!({}));
    let obj =
        taxel.as_object_mut().ok_or_else(|| Error::invalid(&path, "expected a JSON object"))?;
    let splits = obj.entry("splits").or_insert_with(|| serde_json::json!({}));
    splits["kfold"] = serde_json::to_value(split).expect("split serialises");
    Ok(write_file(
        &path,
        (serde_json::to_string_pretty(&taxel).expect("JSON serialises") + "\n").as_bytes(),
    )?)
}

/// The split saved by [`save_kfold`], if any.
pub fn load_kfold(ds: &Dataset) -> Option<KFold> {
    serde_json::from_value(ds.provenance()?.get("splits")?.get("kfold")?.clone()).ok()
}

fn cast_error(ds: &Dataset, column: &str, e: arrow::error::ArrowError) -> Error {
    Error::Column { path: ds.root.clone(), column: column.to_owned(), problem: e.into() }
}
