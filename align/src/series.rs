//! One feature (or the action) resampled onto the output ticks: the last sample at or before a
//! tick (`hold`, never a later one), the closest (`nearest`), or between the two around it
//! (`linear`, which uses the future); samples older than `max_age` are stale. An encoded feature
//! (`encode`) is computed on every sample of its topic first, at the topic's own rate.

use std::path::Path;

use taxel_features::slip::{SlipParams, SourceSlip};

use crate::input::{Cursor, Input};
use crate::source_encoder::SourceEncoder;
use crate::spec::{BuildSpec, Encode, FeatureSpec, Resample, Stale};
use crate::{Error, Staleness};

/// The encoder feature `f` asks for, at the rate its topic is sampled in `input`.
fn open_encoder(
    input: &Input,
    spec: &BuildSpec,
    f: &FeatureSpec,
    encode: Encode,
) -> Result<SourceEncoder, Error> {
    let Encode::FftSlip { window, cutoff_hz, rate_hz } = encode;
    let times = input.first_times(&f.topic, &spec.clock)?;
    let measured = measured_rate(&times).ok_or_else(|| Error::NoRate {
        input: input.source.clone(),
        topic: f.topic.clone(),
        samples: times.len(),
    })?;
    if let Some(stated) = rate_hz {
        if (measured - stated).abs() > 0.05 * stated {
            return Err(Error::EncodeRate {
                input: input.source.clone(),
                topic: f.topic.clone(),
                measured,
                stated,
            });
        }
    }
    let params = SlipParams { window, rate_hz: rate_hz.unwrap_or(measured), cutoff_hz };
    let slip = SourceSlip::new(params).map_err(|source| Error::Encode {
        input: input.source.clone(),
        feature: f.name.clone(),
        source,
    })?;
    Ok(SourceEncoder::new(slip))
}

/// The median interval between successive samples, as a rate in Hz; none without two distinct times.
fn measured_rate(times: &[i64]) -> Option<f64> {
    let mut gaps: Vec<i64> = times.windows(2).map(|w| w[1] - w[0]).filter(|&g| g > 0).collect();
    if gaps.is_empty() {
        return None;
    }
    let mid = gaps.len() / 2;
    let (_, median, _) = gaps.select_nth_unstable(mid);
    Some(1e9 / *median as f64)
}

pub struct Series {
    pub name: String,
    pub cursor: Cursor,
    pub width: usize,
    resample: Resample,
    max_age_ns: Option<i64>,
    pub stale: Stale,
    /// Computed at the source by an encoder: the cursor's samples are (value, defined).
    pub encoded: bool,
    /// The last value given, held through masked frames.
    last: Option<Vec<f64>>,
}

impl Series {
    pub fn open(input: &Input, spec: &BuildSpec, f: &FeatureSpec) -> Result<Self, Error> {
        let mut cursor = input.cursor(&f.topic, &f.field, &spec.clock)?;
        if let Some(encode) = f.encode {
            cursor.encode_with(open_encoder(input, spec, f, encode)?);
        }
        // An empty topic says so here, encoded or not; an encoded feature is its value alone.
        let width = cursor.width()?;
        let width = if f.encode.is_some() { 1 } else { width };
        Ok(Self {
            name: f.name.clone(),
            cursor,
            width,
            resample: f.resample,
            max_age_ns: f.max_age.map(|a| (a * 1e9) as i64),
            stale: f.stale,
            encoded: f.encode.is_some(),
            last: None,
        })
    }

    /// Whether the feature has a `.valid` column: masked staleness or an encoding's warm-up.
    pub fn flagged(&self) -> bool {
        self.stale == Stale::Mask || self.encoded
    }

    /// The value at `tick` and the age of the sample(s) it came from; none when no sample
    /// qualifies (nothing at or before the tick for hold, nothing on one side for linear).
    fn sample(&mut self, tick: i64) -> Result<Option<(Vec<f64>, i64)>, Error> {
        self.cursor.advance_to(tick)?;
        let prev = self.cursor.prev().cloned();
        Ok(match self.resample {
            Resample::Hold => prev.map(|(t, v)| (v, tick - t)),
            Resample::Nearest => match (prev, self.cursor.peek()?) {
                (Some((tb, _)), Some(tn)) if tn - tick < tick - tb => {
                    Some((self.cursor.next_values().to_vec(), tn - tick))
                }
                (Some((tb, v)), _) => Some((v, tick - tb)),
                (None, Some(tn)) => Some((self.cursor.next_values().to_vec(), tn - tick)),
                (None, None) => None,
            },
            Resample::Linear => match prev {
                Some((tb, v)) if tb == tick => Some((v, 0)),
                Some((tb, vb)) => match self.cursor.peek()? {
                    Some(tn) => {
                        let w = (tick - tb) as f64 / (tn - tb) as f64;
                        let vn = self.cursor.next_values();
                        Some((
                            vb.iter().zip(vn).map(|(a, b)| a + (b - a) * w).collect(),
                            (tick - tb).max(tn - tick),
                        ))
                    }
                    None => None,
                },
                None => None,
            },
        })
    }

    /// Values at `ticks`, row-major, and per tick whether they were fresh.
    pub fn at(&mut self, ticks: &[i64], input: &Path) -> Result<(Vec<f64>, Vec<bool>), Error> {
        let w = self.width;
        let mut out = vec![0.0; ticks.len() * w];
        let mut valid = vec![true; ticks.len()];
        for (k, &tick) in ticks.iter().enumerate() {
            let picked = self.sample(tick)?;
            let age = picked.as_ref().map(|p| p.1);
            match picked.filter(|p| self.max_age_ns.is_none_or(|m| p.1 <= m)) {
                Some((mut v, _)) => {
                    if self.encoded {
                        // Interpolated flags are 1 only where both samples were defined.
                        valid[k] = v[1] == 1.0;
                        v.truncate(1);
                    }
                    out[k * w..(k + 1) * w].copy_from_slice(&v);
                    self.last = Some(v);
                }
                None => {
                    if self.stale == Stale::Error {
                        let why = match age {
                            None => Staleness::NoSample,
                            Some(a) => Staleness::Old { age_s: a as f64 / 1e9 },
                        };
                        return Err(Error::Stale {
                            input: input.to_owned(),
                            feature: self.name.clone(),
                            tick,
                            why,
                        });
                    }
                    valid[k] = false;
                    if let Some(v) = &self.last {
                        out[k * w..(k + 1) * w].copy_from_slice(v);
                    }
                }
            }
        }
        Ok((out, valid))
    }
}
