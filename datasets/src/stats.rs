//! Per-feature statistics in LeRobot's form (min, max, mean, std, count, q01…q99), computed while
//! writing, per episode and for the whole dataset.

use std::path::Path;

use arrow::array::RecordBatch;
use indexmap::IndexMap;
use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde_json::{json, Value};

use crate::columns::{append_f64, image_bytes};
use crate::error::Error;
use crate::meta::{Dtype, Feature, Info};

/// The quantiles LeRobot reports, with their key names.
pub const QUANTILES: [(&str, f64); 5] =
    [("q01", 0.01), ("q10", 0.10), ("q50", 0.50), ("q90", 0.90), ("q99", 0.99)];

/// Rows kept for the dataset-level quantiles: exact up to this many, a uniform reservoir beyond.
pub const DATASET_QUANTILE_ROWS: usize = 10_000;

/// Pixels per image that feed the quantile sample (min, max, mean and std use every pixel).
const PIXELS_PER_IMAGE_SAMPLE: usize = 64;

#[derive(Clone, Debug, PartialEq)]
pub struct FeatureStats {
    pub min: Vec<f64>,
    pub max: Vec<f64>,
    pub mean: Vec<f64>,
    pub std: Vec<f64>,
    /// Frames counted (LeRobot's `count`).
    pub count: u64,
    /// One vector per entry of [`QUANTILES`].
    pub quantiles: Vec<Vec<f64>>,
}

impl FeatureStats {
    /// The `stats.json` form; image statistics are per channel with shape (C, 1, 1).
    pub fn to_json(&self, image: bool) -> Value {
        let shape = |v: &[f64]| -> Value {
            if image {
                Value::Array(v.iter().map(|x| json!([[x]])).collect())
            } else {
                json!(v)
            }
        };
        let mut m = serde_json::Map::new();
        m.insert("min".into(), shape(&self.min));
        m.insert("max".into(), shape(&self.max));
        m.insert("mean".into(), shape(&self.mean));
        m.insert("std".into(), shape(&self.std));
        m.insert("count".into(), json!([self.count]));
        for ((name, _), q) in QUANTILES.iter().zip(&self.quantiles) {
            m.insert((*name).into(), shape(q));
        }
        Value::Object(m)
    }

    /// Reads one feature's entry of `stats.json` (nested image shapes are flattened).
    pub fn from_json(v: &Value) -> Option<Self> {
        let get = |k: &str| -> Option<Vec<f64>> {
            let mut out = Vec::new();
            flatten(v.get(k)?, &mut out)?;
            Some(out)
        };
        Some(Self {
            min: get("min")?,
            max: get("max")?,
            mean: get("mean")?,
            std: get("std")?,
            count: get("count").and_then(|c| c.first().copied()).unwrap_or(0.0) as u64,
            quantiles: QUANTILES.iter().map(|(k, _)| get(k).unwrap_or_default()).collect(),
        })
    }
}

fn flatten(v: &Value, out: &mut Vec<f64>) -> Option<()> {
    match v {
        Value::Array(items) => items.iter().try_for_each(|i| flatten(i, out)),
        Value::Number(n) => {
            out.push(n.as_f64()?);
            Some(())
        }
        _ => None,
    }
}

/// Streaming accumulator for one feature: Welford moments over every value, and a row sample for
/// the quantiles (every row while fewer than `quantile_rows`, a seeded uniform reservoir after).
pub struct StatsAccumulator {
    width: usize,
    frames: u64,
    values_per_dim: u64,
    min: Vec<f64>,
    max: Vec<f64>,
    mean: Vec<f64>,
    m2: Vec<f64>,
    sample: Vec<f64>,
    sample_rows_seen: u64,
    quantile_rows: usize,
    rng: ChaCha8Rng,
}

impl StatsAccumulator {
    pub fn new(width: usize, quantile_rows: usize) -> Self {
        Self {
            width,
            frames: 0,
            values_per_dim: 0,
            min: vec![f64::INFINITY; width],
            max: vec![f64::NEG_INFINITY; width],
            mean: vec![0.0; width],
            m2: vec![0.0; width],
            sample: Vec::new(),
            sample_rows_seen: 0,
            quantile_rows,
            rng: ChaCha8Rng::seed_from_u64(0x7a78_656c),
        }
    }

    /// Adds frames of a numeric feature: `rows` is row-major, `width` values per frame.
    pub fn push_frames(&mut self, rows: &[f64]) {
        for row in rows.chunks_exact(self.width) {
            self.frames += 1;
            self.push_moments(row);
            self.push_sample(row);
        }
    }

    /// Adds one image given as interleaved channels (HWC), values already scaled to [0, 1].
    pub fn push_image(&mut self, pixels: &[f64]) {
        self.frames += 1;
        let n = pixels.len() / self.width;
        for px in pixels.chunks_exact(self.width) {
            self.push_moments(px);
        }
        let stride = (n / PIXELS_PER_IMAGE_SAMPLE).max(1);
        for px in pixels.chunks_exact(self.width).step_by(stride) {
            self.push_sample(px);
        }
    }

    fn push_moments(&mut self, row: &[f64]) {
        self.values_per_dim += 1;
        let n = self.values_per_dim as f64;
        for (d, &x) in row.iter().enumerate() {
            self.min[d] = self.min[d].min(x);
            self.max[d] = self.max[d].max(x);
            let delta = x - self.mean[d];
            self.mean[d] += delta / n;
            self.m2[d] += delta * (x - self.mean[d]);
        }
    }

    fn push_sample(&mut self, row: &[f64]) {
        self.sample_rows_seen += 1;
        let kept = self.sample.len() / self.width;
        if kept < self.quantile_rows {
            self.sample.extend_from_slice(row);
        } else {
            let j = self.rng.random_range(0..self.sample_rows_seen);
            if (j as usize) < self.quantile_rows {
                let at = j as usize * self.width;
                self.sample[at..at + self.width].copy_from_slice(row);
            }
        }
    }

    pub fn finish(&self) -> FeatureStats {
        let n = self.values_per_dim as f64;
        let rows = self.sample.len() / self.width.max(1);
        let mut quantiles = vec![vec![0.0; self.width]; QUANTILES.len()];
        let mut column = Vec::with_capacity(rows);
        #[allow(clippy::needless_range_loop)] // d walks the columns of a row-major sample
        for d in 0..self.width {
            column.clear();
            column.extend(self.sample.iter().skip(d).step_by(self.width).copied());
            column.sort_by(f64::total_cmp);
            for (qi, (_, q)) in QUANTILES.iter().enumerate() {
                quantiles[qi][d] = quantile_sorted(&column, *q);
            }
        }
        let empty = self.values_per_dim == 0;
        let or_zero = |v: &[f64]| if empty { vec![0.0; self.width] } else { v.to_vec() };
        FeatureStats {
            min: or_zero(&self.min),
            max: or_zero(&self.max),
            mean: self.mean.clone(),
            std: self.m2.iter().map(|m| if n > 0.0 { (m / n).sqrt() } else { 0.0 }).collect(),
            count: self.frames,
            quantiles,
        }
    }
}

/// Values per frame that statistics are kept for: the width of a numeric feature, the channels
/// of an image, none for strings.
pub fn stats_width(f: &Feature) -> Option<usize> {
    match f.dtype {
        Dtype::Image => Some(*f.shape.last().unwrap_or(&3)),
        d if d.is_numeric() => Some(f.width()),
        _ => None,
    }
}

/// Statistics of every data column over a whole dataset, fed one episode at a time.
pub struct DatasetStats {
    features: Vec<(String, Dtype, usize)>,
    accumulators: IndexMap<String, StatsAccumulator>,
}

impl DatasetStats {
    pub fn new(info: &Info) -> Self {
        let features: Vec<(String, Dtype, usize)> = info
            .data_columns()
            .filter_map(|(n, f)| stats_width(f).map(|w| (n.clone(), f.dtype, w)))
            .collect();
        let accumulators = features
            .iter()
            .map(|(n, _, w)| (n.clone(), StatsAccumulator::new(*w, DATASET_QUANTILE_ROWS)))
            .collect();
        Self { features, accumulators }
    }

    /// Adds an episode's frames (every data column) and returns that episode's own statistics.
    /// `dataset_path` names the dataset in errors.
    pub fn push_episode(
        &mut self,
        batch: &RecordBatch,
        dataset_path: &Path,
    ) -> Result<Vec<(String, FeatureStats)>, Error> {
        let mut per_episode = Vec::with_capacity(self.features.len());
        let mut values = Vec::new();
        for (name, dtype, width) in &self.features {
            let col = batch.column_by_name(name).ok_or_else(|| Error::NoSuchColumn {
                dataset: dataset_path.to_owned(),
                column: name.clone(),
                columns: batch.schema().fields().iter().map(|f| f.name().clone()).collect(),
            })?;
            let mut episode = StatsAccumulator::new(*width, usize::MAX);
            let dataset = self.accumulators.get_mut(name).expect("an accumulator per feature");
            if *dtype == Dtype::Image {
                for row in 0..col.len() {
                    let png = image_bytes(col.as_ref(), row).unwrap_or_default();
                    let (bytes, ..) =
                        crate::columns::decode_png(png, *width).map_err(|problem| {
                            Error::Image {
                                dataset: dataset_path.to_owned(),
                                column: name.clone(),
                                row,
                                problem,
                            }
                        })?;
                    let pixels: Vec<f64> = bytes.iter().map(|&b| b as f64 / 255.0).collect();
                    episode.push_image(&pixels);
                    dataset.push_image(&pixels);
                }
            } else {
                values.clear();
                append_f64(col.as_ref(), *width, &mut values).map_err(|problem| Error::Column {
                    path: dataset_path.to_owned(),
                    column: name.clone(),
                    problem,
                })?;
                episode.push_frames(&values);
                dataset.push_frames(&values);
            }
            per_episode.push((name.clone(), episode.finish()));
        }
        Ok(per_episode)
    }

    pub fn finish(&self) -> Vec<(String, FeatureStats)> {
        self.accumulators.iter().map(|(n, a)| (n.clone(), a.finish())).collect()
    }

    /// The `meta/stats.json` document.
    pub fn to_json(&self) -> Value {
        let images: Vec<&str> =
            self.features.iter().filter(|f| f.1 == Dtype::Image).map(|f| f.0.as_str()).collect();
        Value::Object(
            self.finish()
                .into_iter()
                .map(|(n, s)| {
                    let j = s.to_json(images.contains(&n.as_str()));
                    (n, j)
                })
                .collect(),
        )
    }
}

/// numpy's default ("linear") quantile of sorted values.
pub fn quantile_sorted(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let pos = q * (sorted.len() - 1) as f64;
    let lo = pos.floor() as usize;
    let hi = pos.ceil() as usize;
    sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moments_and_quantiles_match_textbook_values() {
        // 1..=100: mean 50.5, population std sqrt((100²-1)/12), numpy q10 = 10.9, q50 = 50.5.
        let mut acc = StatsAccumulator::new(1, 1000);
        let values: Vec<f64> = (1..=100).map(f64::from).collect();
        acc.push_frames(&values);
        let s = acc.finish();
        assert_eq!((s.min[0], s.max[0], s.count), (1.0, 100.0, 100));
        assert!((s.mean[0] - 50.5).abs() < 1e-12);
        assert!((s.std[0] - ((100.0f64 * 100.0 - 1.0) / 12.0).sqrt()).abs() < 1e-9);
        assert!((s.quantiles[1][0] - 10.9).abs() < 1e-12);
        assert!((s.quantiles[2][0] - 50.5).abs() < 1e-12);
    }

    #[test]
    fn reservoir_quantiles_stay_close_on_large_inputs() {
        let mut acc = StatsAccumulator::new(2, 2000);
        let rows: Vec<f64> = (0..200_000).flat_map(|i| [i as f64 / 200_000.0, 1.0]).collect();
        acc.push_frames(&rows);
        let s = acc.finish();
        assert!((s.quantiles[2][0] - 0.5).abs() < 0.05, "median {}", s.quantiles[2][0]);
        assert_eq!(s.quantiles[4][1], 1.0);
        assert_eq!(s.count, 200_000);
    }

    #[test]
    fn json_round_trip_keeps_image_shape() {
        let mut acc = StatsAccumulator::new(3, 100);
        acc.push_image(&[0.0, 0.5, 1.0, 1.0, 0.5, 0.0]);
        let s = acc.finish();
        let j = s.to_json(true);
        assert_eq!(j["mean"], json!([[[0.5]], [[0.5]], [[0.5]]]));
        assert_eq!(FeatureStats::from_json(&j).unwrap(), s);
    }
}
