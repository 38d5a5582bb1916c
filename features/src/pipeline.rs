//! Feature pipelines: a list of encodings read from TOML, fitted on a dataset (normalisation
//! statistics), applied to a whole dataset (batch, column-wise per episode) or online one frame at
//! a time (`step`) with the same results. The fitted pipeline is saved in `meta/taxel.json`.
//!
//! ```toml
//! [[steps]]
//! encoding = "retrieval_state"     # seed 000's s = [f_n (4), f_x (4), μ_FFT]
//! input = "observation.tactile"
//! output = "observation.state9"
//!
//! [[steps]]
//! encoding = "normalize"
//! method = "zscore"                # or "minmax"
//! input = "observation.state9"
//! output = "observation.state9_z"
//! ```

use std::collections::HashMap;
use std::path::Path;

use serde::{Deserialize, Serialize};
use taxel_datasets::copy::{column_f32, write_with_columns};
use taxel_datasets::{Dataset, Written};

use crate::modality::Modality;
use crate::retrieval_state::RetrievalObservation;
use crate::slip::{FftSlip, SlipParams};
use crate::temporal::TemporalDifference;
use crate::xela::{column_features, total_shear_x, PatchLayout};
use crate::Error;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum NormMethod {
    Zscore,
    Minmax,
}

/// Per-dimension offset and scale: y = (x − offset) / scale.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NormParams {
    pub offset: Vec<f32>,
    pub scale: Vec<f32>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "encoding", rename_all = "snake_case")]
pub enum Step {
    /// Seed 000's s = [f_n (4), f_x (4), μ_FFT].
    #[serde(rename = "retrieval_state", alias = "seed000")]
    RetrievalState {
        input: String,
        output: String,
        #[serde(default)]
        layout: PatchLayout,
        #[serde(default)]
        slip: Option<SlipParams>,
    },
    XelaColumns {
        input: String,
        output: String,
        #[serde(default)]
        layout: PatchLayout,
    },
    FftSlip {
        input: String,
        output: String,
        #[serde(default)]
        slip: Option<SlipParams>,
    },
    TemporalDifference {
        input: String,
        output: String,
    },
    Modality {
        input: String,
        output: String,
        modality: Modality,
    },
    Normalize {
        input: String,
        output: String,
        method: NormMethod,
        #[serde(default)]
        params: Option<NormParams>,
    },
}

impl Step {
    fn io(&self) -> (&str, &str) {
        match self {
            Step::RetrievalState { input, output, .. }
            | Step::XelaColumns { input, output, .. }
            | Step::FftSlip { input, output, .. }
            | Step::TemporalDifference { input, output }
            | Step::Modality { input, output, .. }
            | Step::Normalize { input, output, .. } => (input, output),
        }
    }

    /// Steps whose first frames are placeholders get a `<output>.valid` flag column.
    fn flags_warmup(&self) -> bool {
        matches!(
            self,
            Step::RetrievalState { .. } | Step::FftSlip { .. } | Step::TemporalDifference { .. }
        )
    }

    /// μ_FFT's parameters at the dataset's frame rate, refused where its bins would not mean
    /// what they say (a stated rate that is not the frames', no bin above the cut-off).
    fn slip_params(&self, fps: f64) -> Result<Option<SlipParams>, Error> {
        let (Step::RetrievalState { slip, output, .. } | Step::FftSlip { slip, output, .. }) = self
        else {
            return Ok(None);
        };
        let params = match slip {
            Some(p) if (p.rate_hz - fps).abs() > 1e-9 * fps.max(1.0) => {
                return Err(Error::SlipRate { output: output.clone(), stated: p.rate_hz, fps })
            }
            Some(p) => *p,
            None => SlipParams { rate_hz: fps, ..SlipParams::default() },
        };
        params.check().map_err(|source| Error::Slip { output: output.clone(), source })?;
        Ok(Some(params))
    }
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PipelineSpec {
    pub steps: Vec<Step>,
}

impl PipelineSpec {
    pub fn from_toml(text: &str, path: &Path) -> Result<Self, Error> {
        toml::from_str(text).map_err(|source| Error::Spec { path: path.to_owned(), source })
    }
}

/// The state one step keeps between frames.
enum State {
    Retrieval(RetrievalObservation),
    Columns(PatchLayout),
    Slip(FftSlip),
    Diff(TemporalDifference),
    Modality(Modality),
    Normalize(NormParams),
}

/// A pipeline ready to run: widths resolved against a dataset's features, parameters fitted.
pub struct FeaturePipeline {
    spec: PipelineSpec,
    /// Per step, μ_FFT's checked parameters (for the steps that compute it).
    slips: Vec<Option<SlipParams>>,
    widths: HashMap<String, usize>,
    states: Vec<State>,
}

impl FeaturePipeline {
    /// Checks the steps against the input columns' widths (and earlier steps' outputs).
    pub fn new(
        spec: PipelineSpec,
        inputs: &HashMap<String, usize>,
        fps: f64,
    ) -> Result<Self, Error> {
        let mut widths = inputs.clone();
        let slips =
            spec.steps.iter().map(|step| step.slip_params(fps)).collect::<Result<Vec<_>, _>>()?;
        for step in &spec.steps {
            let (input, output) = step.io();
            let w = *widths.get(input).ok_or_else(|| {
                let mut columns: Vec<String> = widths.keys().cloned().collect();
                columns.sort();
                Error::NoInput { input: input.to_owned(), columns }
            })?;
            let out = match step {
                Step::RetrievalState { layout, .. } | Step::XelaColumns { layout, .. } => {
                    if w != layout.width() {
                        return Err(Error::PatchWidth {
                            input: input.to_owned(),
                            width: w,
                            rows: layout.rows,
                            cols: layout.cols,
                        });
                    }
                    if matches!(step, Step::RetrievalState { .. }) {
                        2 * layout.columns() + 1
                    } else {
                        2 * layout.columns()
                    }
                }
                Step::FftSlip { .. } => {
                    if w % 3 != 0 {
                        return Err(Error::NotXyz { input: input.to_owned(), width: w });
                    }
                    1
                }
                Step::TemporalDifference { .. } => 2 * w,
                Step::Modality { modality, .. } => {
                    if w % 3 != 0 {
                        return Err(Error::NotXyz { input: input.to_owned(), width: w });
                    }
                    modality.per_taxel() * w / 3
                }
                Step::Normalize { params, .. } => {
                    if let Some(p) = params {
                        if p.offset.len() != w || p.scale.len() != w {
                            return Err(Error::NormWidth {
                                input: input.to_owned(),
                                params: p.offset.len(),
                                width: w,
                            });
                        }
                    }
                    w
                }
            };
            if widths.insert(output.to_owned(), out).is_some() {
                return Err(Error::OutputTaken { output: output.to_owned() });
            }
        }
        let mut p = Self { spec, slips, widths, states: Vec::new() };
        p.reset_states();
        Ok(p)
    }

    fn reset_states(&mut self) {
        self.states = self
            .spec
            .steps
            .iter()
            .zip(&self.slips)
            .map(|(s, slip)| match s {
                Step::RetrievalState { layout, .. } => State::Retrieval(RetrievalObservation::new(
                    *layout,
                    slip.expect("μ_FFT steps have parameters"),
                )),
                Step::XelaColumns { layout, .. } => State::Columns(*layout),
                Step::FftSlip { .. } => {
                    State::Slip(FftSlip::new(slip.expect("μ_FFT steps have parameters")))
                }
                Step::TemporalDifference { input, .. } => {
                    State::Diff(TemporalDifference::new(self.widths[input]))
                }
                Step::Modality { modality, .. } => State::Modality(*modality),
                Step::Normalize { params, input, .. } => {
                    State::Normalize(params.clone().unwrap_or(NormParams {
                        offset: vec![0.0; self.widths[input]],
                        scale: vec![1.0; self.widths[input]],
                    }))
                }
            })
            .collect();
    }

    pub fn spec(&self) -> &PipelineSpec {
        &self.spec
    }

    /// The columns the pipeline adds, with their widths, in step order (flags after their value).
    pub fn outputs(&self) -> Vec<(String, usize, bool)> {
        let mut v = Vec::new();
        for s in &self.spec.steps {
            let (_, output) = s.io();
            v.push((output.to_owned(), self.widths[output], false));
            if s.flags_warmup() {
                v.push((format!("{output}.valid"), 1, true));
            }
        }
        v
    }

    /// Forgets every window and history: call at the start of each episode.
    pub fn reset(&mut self) {
        self.reset_states();
    }

    /// Applies every step to one frame: reads inputs from `frame`, inserts outputs (and `.valid`
    /// flags as 0/1) into it.
    pub fn step(&mut self, frame: &mut HashMap<String, Vec<f32>>) {
        for (step, state) in self.spec.steps.iter().zip(&mut self.states) {
            let (input, output) = step.io();
            let x = &frame[input];
            let mut out = vec![0.0f32; self.widths[output]];
            let valid = match state {
                State::Retrieval(s) => Some(s.push(x, &mut out)),
                State::Columns(layout) => {
                    let (f_n, f_x) = out.split_at_mut(layout.columns());
                    column_features(x, layout, f_n, f_x);
                    None
                }
                State::Slip(s) => {
                    let (v, full) = s.push(total_shear_x(x) as f64);
                    out[0] = v as f32;
                    Some(full)
                }
                State::Diff(d) => Some(d.push(x, &mut out)),
                State::Modality(m) => {
                    m.apply(x, &mut out);
                    None
                }
                State::Normalize(p) => {
                    for (i, v) in x.iter().enumerate() {
                        out[i] = (v - p.offset[i]) / p.scale[i];
                    }
                    None
                }
            };
            frame.insert(output.to_owned(), out);
            if let Some(v) = valid {
                frame.insert(format!("{output}.valid"), vec![if v { 1.0 } else { 0.0 }]);
            }
        }
    }

    /// Applies the pipeline to a whole episode given as row-major columns (`rows` frames), column
    /// by column: the batch path, computed independently of `step`.
    pub fn apply_episode(
        &self,
        columns: &HashMap<String, Vec<f32>>,
        rows: usize,
    ) -> HashMap<String, Vec<f32>> {
        let mut cols = columns.clone();
        for (step, slip) in self.spec.steps.iter().zip(&self.slips) {
            let (input, output) = step.io();
            let x = &cols[input];
            let w = self.widths[input];
            let ow = self.widths[output];
            let mut out = vec![0.0f32; rows * ow];
            let mut valid: Option<Vec<f32>> = None;
            let flag = |v: bool| if v { 1.0 } else { 0.0 };
            match step {
                Step::RetrievalState { layout, .. } => {
                    let c = layout.columns();
                    let series: Vec<f64> =
                        (0..rows).map(|r| total_shear_x(&x[r * w..(r + 1) * w]) as f64).collect();
                    let mu =
                        crate::slip::batch(slip.expect("μ_FFT steps have parameters"), &series);
                    for r in 0..rows {
                        let o = &mut out[r * ow..(r + 1) * ow];
                        let (f_n, rest) = o.split_at_mut(c);
                        column_features(&x[r * w..(r + 1) * w], layout, f_n, &mut rest[..c]);
                        rest[c] = mu[r].0 as f32;
                    }
                    valid = Some(mu.iter().map(|m| flag(m.1)).collect());
                }
                Step::XelaColumns { layout, .. } => {
                    for r in 0..rows {
                        let (f_n, f_x) = out[r * ow..(r + 1) * ow].split_at_mut(layout.columns());
                        column_features(&x[r * w..(r + 1) * w], layout, f_n, f_x);
                    }
                }
                Step::FftSlip { .. } => {
                    let series: Vec<f64> =
                        (0..rows).map(|r| total_shear_x(&x[r * w..(r + 1) * w]) as f64).collect();
                    let mu =
                        crate::slip::batch(slip.expect("μ_FFT steps have parameters"), &series);
                    out = mu.iter().map(|m| m.0 as f32).collect();
                    valid = Some(mu.iter().map(|m| flag(m.1)).collect());
                }
                Step::TemporalDifference { .. } => {
                    for r in 2..rows {
                        for d in 0..w {
                            out[r * ow + d] = x[r * w + d] - x[(r - 1) * w + d];
                            out[r * ow + w + d] = x[(r - 1) * w + d] - x[(r - 2) * w + d];
                        }
                    }
                    valid = Some((0..rows).map(|r| flag(r >= 2)).collect());
                }
                Step::Modality { modality, .. } => {
                    for r in 0..rows {
                        modality.apply(&x[r * w..(r + 1) * w], &mut out[r * ow..(r + 1) * ow]);
                    }
                }
                Step::Normalize { params, .. } => {
                    let p = params
                        .clone()
                        .unwrap_or(NormParams { offset: vec![0.0; w], scale: vec![1.0; w] });
                    for (i, v) in x.iter().enumerate() {
                        out[i] = (v - p.offset[i % w]) / p.scale[i % w];
                    }
                }
            }
            if let Some(v) = valid {
                cols.insert(format!("{output}.valid"), v);
            }
            cols.insert(output.to_owned(), out);
        }
        cols.retain(|k, _| !columns.contains_key(k));
        cols
    }

    /// Fits the normalisation steps that have no parameters, in order, over every frame of `ds`.
    pub fn fit(&mut self, ds: &Dataset) -> Result<(), Error> {
        for i in 0..self.spec.steps.len() {
            let Step::Normalize { input, method, params: None, .. } = &self.spec.steps[i] else {
                continue;
            };
            let (input, method) = (input.clone(), *method);
            let w = self.widths[&input];
            let (mut n, mut sum, mut sq, mut lo, mut hi) = (
                0f64,
                vec![0f64; w],
                vec![0f64; w],
                vec![f64::INFINITY; w],
                vec![f64::NEG_INFINITY; w],
            );
            self.for_each_episode(ds, |out, rows| {
                let x = &out[&input];
                for r in 0..rows {
                    n += 1.0;
                    for d in 0..w {
                        let v = x[r * w + d] as f64;
                        sum[d] += v;
                        sq[d] += v * v;
                        lo[d] = lo[d].min(v);
                        hi[d] = hi[d].max(v);
                    }
                }
            })?;
            let guard = |s: f64| if s > 1e-12 { s } else { 1.0 };
            let params = match method {
                NormMethod::Zscore => NormParams {
                    offset: sum.iter().map(|s| (s / n) as f32).collect(),
                    scale: (0..w)
                        .map(|d| guard((sq[d] / n - (sum[d] / n).powi(2)).max(0.0).sqrt()) as f32)
                        .collect(),
                },
                NormMethod::Minmax => NormParams {
                    offset: lo.iter().map(|&v| v as f32).collect(),
                    scale: (0..w).map(|d| guard(hi[d] - lo[d]) as f32).collect(),
                },
            };
            if let Step::Normalize { params: p, .. } = &mut self.spec.steps[i] {
                *p = Some(params);
            }
            self.reset_states();
        }
        Ok(())
    }

    /// The input columns the steps read from the dataset itself.
    fn dataset_inputs(&self, ds: &Dataset) -> Vec<String> {
        let mut v: Vec<String> = Vec::new();
        for s in &self.spec.steps {
            let (input, _) = s.io();
            if ds.info.feature(input).is_some() && !v.iter().any(|x| x == input) {
                v.push(input.to_owned());
            }
        }
        v
    }

    fn for_each_episode(
        &mut self,
        ds: &Dataset,
        mut f: impl FnMut(&HashMap<String, Vec<f32>>, usize),
    ) -> Result<(), Error> {
        let inputs = self.dataset_inputs(ds);
        for ep in &ds.episodes {
            let names: Vec<&str> = inputs.iter().map(String::as_str).collect();
            let batch = ds.read_episode(ep.index, Some(&names))?;
            let rows = batch.num_rows();
            let mut columns = HashMap::new();
            for name in &inputs {
                columns.insert(name.clone(), column_f32(&batch, name, self.widths[name])?);
            }
            let mut out = self.apply_episode(&columns, rows);
            out.extend(columns);
            f(&out, rows);
        }
        Ok(())
    }
}

/// Numeric columns of a dataset and their widths: what pipeline steps may read.
pub fn numeric_columns(ds: &Dataset) -> HashMap<String, usize> {
    ds.info
        .user_features()
        .into_iter()
        .filter(|(_, f)| f.dtype.is_numeric())
        .map(|(n, f)| (n, f.width()))
        .collect()
}

/// `taxel features apply`: fits the pipeline on `ds` and writes `out` = `ds` plus the pipeline's
/// columns; the fitted pipeline goes to `meta/taxel.json`.
pub fn apply(
    spec: PipelineSpec,
    ds: &Dataset,
    out: &Path,
) -> Result<(Written, PipelineSpec), Error> {
    let mut pipeline = FeaturePipeline::new(spec, &numeric_columns(ds), ds.info.fps as f64)?;
    pipeline.fit(ds)?;
    let inputs = pipeline.dataset_inputs(ds);
    let fitted = pipeline.spec().clone();
    let provenance =
        vec![("feature_pipeline", serde_json::to_value(&fitted).expect("pipeline serialises"))];
    let written = write_with_columns::<Error>(ds, out, &pipeline.outputs(), provenance, |batch| {
        let mut columns = HashMap::new();
        for name in &inputs {
            columns.insert(name.clone(), column_f32(batch, name, pipeline.widths[name])?);
        }
        Ok(pipeline.apply_episode(&columns, batch.num_rows()))
    })?;
    Ok((written, fitted))
}
