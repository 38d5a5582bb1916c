//! The MLP autoencoder of seed 001 (III-A, eq. 1–3): k → l → p → l → k with logistic activations
//! everywhere, inputs min-max scaled to [0, 1], mean squared error. The paper trained it with
//! scaled conjugate gradients in MATLAB; taxel uses Adam with minibatches and early stopping on a
//! held-out split (seeded). Goodness of fit is eq. 14: per sample R² = 1 − ‖x − x'‖² / ‖x − x̄‖²
//! with x̄ the mean of the sample's channels, averaged over samples; per channel R² as usual.

use std::path::Path;

use serde::{Deserialize, Serialize};
use taxel_storage::{write_file, Existing, Staged};
use tch::nn::{self, Module, OptimizerConfig};
use tch::{Device, Kind, Tensor};

use crate::Error;
use taxel_torch::mlp::{Activation, Mlp, MlpSpec};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AeConfig {
    pub hidden: i64,
    pub latent: i64,
    pub max_epochs: usize,
    pub batch_size: i64,
    pub learning_rate: f64,
    pub test_fraction: f64,
    /// Epochs without a better test loss before training stops.
    pub patience: usize,
    pub seed: i64,
}

impl Default for AeConfig {
    fn default() -> Self {
        Self {
            hidden: 10,
            latent: 5,
            max_epochs: 500,
            batch_size: 128,
            learning_rate: 1e-2,
            test_fraction: 0.2,
            patience: 30,
            seed: 0,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainingRecord {
    pub optimizer: String,
    pub epochs: usize,
    pub best_epoch: usize,
    pub train_samples: usize,
    pub test_samples: usize,
    pub train_loss: f64,
    pub test_loss: f64,
    pub r2_train: f64,
    pub r2_test: f64,
    pub r2_test_per_channel: Vec<f64>,
}

/// `ae.json`: everything needed to rebuild and apply the autoencoder.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AeMeta {
    pub input: String,
    pub inputs: i64,
    pub encoder: MlpSpec,
    pub decoder: MlpSpec,
    /// Min-max scaling of the inputs: x_scaled = (x − min) / (max − min).
    pub min: Vec<f32>,
    pub max: Vec<f32>,
    pub config: AeConfig,
    pub record: Option<TrainingRecord>,
}

pub struct Autoencoder {
    pub meta: AeMeta,
    vs: nn::VarStore,
    encoder: Mlp,
    decoder: Mlp,
}

fn specs(k: i64, l: i64, p: i64) -> (MlpSpec, MlpSpec) {
    let logistic = |sizes| MlpSpec {
        sizes,
        hidden_activation: Activation::Sigmoid,
        output_activation: Activation::Sigmoid,
    };
    (logistic(vec![k, l, p]), logistic(vec![p, l, k]))
}

/// Eq. 14 per sample, averaged; and the usual per-channel R².
pub fn goodness_of_fit(x: &Tensor, y: &Tensor) -> (f64, Vec<f64>) {
    let res = (x - y).square();
    let dev = (x - x.mean_dim(1, true, Kind::Float)).square();
    let ratio: Tensor = res.sum_dim_intlist(1, false, Kind::Float)
        / dev.sum_dim_intlist(1, false, Kind::Float).clamp_min(1e-12);
    let per_sample: Tensor = ratio.neg() + 1.0;
    let col_dev = (x - x.mean_dim(0, true, Kind::Float))
        .square()
        .sum_dim_intlist(0, false, Kind::Float)
        .clamp_min(1e-12);
    let per_channel: Tensor = (res.sum_dim_intlist(0, false, Kind::Float) / col_dev).neg() + 1.0;
    (
        per_sample.mean(Kind::Float).double_value(&[]),
        Vec::<f64>::try_from(per_channel.to_kind(Kind::Double).to_device(Device::Cpu))
            .unwrap_or_default(),
    )
}

impl Autoencoder {
    fn build(meta: AeMeta, device: Device) -> Self {
        let vs = nn::VarStore::new(device);
        let encoder = Mlp::new(&(vs.root() / "encoder"), meta.encoder.clone());
        let decoder = Mlp::new(&(vs.root() / "decoder"), meta.decoder.clone());
        Self { meta, vs, encoder, decoder }
    }

    fn device(&self) -> Device {
        self.vs.device()
    }

    /// Min-max scaling, on the autoencoder's device.
    fn scale(&self, x: &Tensor) -> Tensor {
        let min = Tensor::from_slice(&self.meta.min).to_device(self.device());
        let range =
            (Tensor::from_slice(&self.meta.max).to_device(self.device()) - &min).clamp_min(1e-12);
        (x.to_device(self.device()) - min) / range
    }

    /// Trains on `rows` samples of `k` values (row-major) of column `input`, on `device`.
    pub fn train(
        input: &str,
        data: &[f32],
        k: usize,
        config: AeConfig,
        device: Device,
    ) -> Result<Self, Error> {
        let n = data.len() / k.max(1);
        if n < 10 || k == 0 {
            return Err(Error::TooFewSamples { samples: n, width: k });
        }
        // Held for the whole run: every epoch's shuffle draws from libtorch too.
        let _seeded = taxel_torch::seeded(config.seed as u64);
        let all = Tensor::from_slice(data).view([n as i64, k as i64]);
        let order = Tensor::randperm(n as i64, (Kind::Int64, Device::Cpu));
        let n_test = ((n as f64 * config.test_fraction).round() as i64).clamp(1, n as i64 - 1);
        let test_raw = all.index_select(0, &order.narrow(0, 0, n_test));
        let train_raw = all.index_select(0, &order.narrow(0, n_test, n as i64 - n_test));
        let min: Vec<f32> =
            Vec::try_from(train_raw.amin(0, false)).map_err(|e| Error::torch("min", e))?;
        let max: Vec<f32> =
            Vec::try_from(train_raw.amax(0, false)).map_err(|e| Error::torch("max", e))?;
        let (encoder, decoder) = specs(k as i64, config.hidden, config.latent);
        let mut ae = Self::build(
            AeMeta {
                input: input.to_owned(),
                inputs: k as i64,
                encoder,
                decoder,
                min,
                max,
                config: config.clone(),
                record: None,
            },
            device,
        );
        let (train, test) = (ae.scale(&train_raw), ae.scale(&test_raw));
        let mut opt = nn::Adam::default()
            .build(&ae.vs, config.learning_rate)
            .map_err(|e| Error::torch("Adam", e))?;
        let mut best = (f64::INFINITY, 0usize);
        let mut best_vs = nn::VarStore::new(device);
        let _ = Mlp::new(&(best_vs.root() / "encoder"), ae.meta.encoder.clone());
        let _ = Mlp::new(&(best_vs.root() / "decoder"), ae.meta.decoder.clone());
        let n_train = train.size()[0];
        let mut epochs = 0;
        for epoch in 0..config.max_epochs {
            epochs = epoch + 1;
            let perm = Tensor::randperm(n_train, (Kind::Int64, device));
            let mut start = 0;
            while start < n_train {
                taxel_torch::follow_free_cores();
                let len = config.batch_size.min(n_train - start);
                let batch = train.index_select(0, &perm.narrow(0, start, len));
                let loss = ae.reconstruct_scaled(&batch).mse_loss(&batch, tch::Reduction::Mean);
                opt.backward_step(&loss);
                start += len;
            }
            let test_loss = tch::no_grad(|| {
                ae.reconstruct_scaled(&test).mse_loss(&test, tch::Reduction::Mean).double_value(&[])
            });
            if !test_loss.is_finite() {
                return Err(Error::Diverged { epoch, loss: test_loss });
            }
            if test_loss < best.0 {
                best = (test_loss, epoch + 1);
                best_vs.copy(&ae.vs).map_err(|e| Error::torch("keeping the best weights", e))?;
            } else if epoch + 1 - best.1 >= config.patience {
                break;
            }
        }
        ae.vs.copy(&best_vs).map_err(|e| Error::torch("restoring the best weights", e))?;
        let (train_loss, test_loss, r2_train, (r2_test, per_channel)) = tch::no_grad(|| {
            let (rt, re) = (ae.reconstruct_scaled(&train), ae.reconstruct_scaled(&test));
            (
                rt.mse_loss(&train, tch::Reduction::Mean).double_value(&[]),
                re.mse_loss(&test, tch::Reduction::Mean).double_value(&[]),
                goodness_of_fit(&train, &rt).0,
                goodness_of_fit(&test, &re),
            )
        });
        ae.meta.record = Some(TrainingRecord {
            optimizer: format!(
                "Adam, learning rate {}, batch {} (the paper used scaled conjugate gradients)",
                config.learning_rate, config.batch_size
            ),
            epochs,
            best_epoch: best.1,
            train_samples: n_train as usize,
            test_samples: n_test as usize,
            train_loss,
            test_loss,
            r2_train,
            r2_test,
            r2_test_per_channel: per_channel,
        });
        Ok(ae)
    }

    fn reconstruct_scaled(&self, x: &Tensor) -> Tensor {
        self.decoder.forward(&self.encoder.forward(x))
    }

    /// Latent codes z of raw inputs (`k` values per row).
    pub fn encode(&self, data: &[f32]) -> Vec<f32> {
        let k = self.meta.inputs;
        let x = Tensor::from_slice(data).view([-1, k]);
        let z = tch::no_grad(|| self.encoder.forward(&self.scale(&x)));
        Vec::try_from(z.flatten(0, -1).to_device(Device::Cpu)).unwrap_or_default()
    }

    /// R² (eq. 14, averaged) and per channel on raw inputs, in the scaled space the net works in.
    pub fn evaluate(&self, data: &[f32]) -> (f64, Vec<f64>) {
        let x = self.scale(&Tensor::from_slice(data).view([-1, self.meta.inputs]));
        tch::no_grad(|| goodness_of_fit(&x, &self.reconstruct_scaled(&x)))
    }

    /// Writes `ae.safetensors` and then `ae.json` into `dir` (created), each staged and renamed.
    pub fn save(&self, dir: &Path) -> Result<(), Error> {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        let weights = Staged::file(&dir.join("ae.safetensors"), Existing::Replace)?;
        self.vs
            .save(weights.path())
            .map_err(|e| Error::torch(format!("saving {}", dir.display()), e))?;
        weights.commit()?;
        let json = serde_json::to_string_pretty(&self.meta).expect("metadata serialises");
        Ok(write_file(&dir.join("ae.json"), (json + "\n").as_bytes())?)
    }

    pub fn load(dir: &Path, device: Device) -> Result<Self, Error> {
        let path = dir.join("ae.json");
        let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
        let meta: AeMeta = serde_json::from_str(&text)
            .map_err(|source| Error::AeMeta { path: path.clone(), source })?;
        let mut ae = Self::build(meta, device);
        ae.vs
            .load(dir.join("ae.safetensors"))
            .map_err(|e| Error::torch(format!("loading {}", dir.display()), e))?;
        Ok(ae)
    }
}

/// `taxel features ae train`: trains on every frame of column `input` of `ds` and saves to `dir`.
pub fn train_on_dataset(
    ds: &taxel_datasets::Dataset,
    input: &str,
    config: AeConfig,
    device: Device,
    dir: &Path,
) -> Result<Autoencoder, Error> {
    let x = ds.load_f32(&[input])?;
    let ae = Autoencoder::train(input, &x.data, x.width, config, device)?;
    ae.save(dir)?;
    Ok(ae)
}

/// `taxel features ae encode`: `out` = `ds` plus `observation.latent`, the codes of the column the
/// autoencoder was trained on.
pub fn encode_dataset(
    ae: &Autoencoder,
    ds: &taxel_datasets::Dataset,
    out: &Path,
) -> Result<taxel_datasets::Written, Error> {
    let input = ae.meta.input.clone();
    let k = ae.meta.inputs as usize;
    let new = [(
        "observation.latent".to_owned(),
        ae.meta.encoder.sizes.last().copied().unwrap_or(0) as usize,
        false,
    )];
    let provenance =
        vec![("autoencoder", serde_json::to_value(&ae.meta).expect("metadata serialises"))];
    taxel_datasets::copy::write_with_columns::<Error>(ds, out, &new, provenance, |batch| {
        let x = taxel_datasets::copy::column_f32(batch, &input, k)?;
        Ok(std::collections::HashMap::from([("observation.latent".to_owned(), ae.encode(&x))]))
    })
}

/// `taxel features ae report`: goodness of fit on a dataset and, with `png`, a picture of the
/// latent space (first two principal components) coloured by `label` (a scalar column or `task`).
#[derive(Debug, Serialize)]
pub struct AeReport {
    pub input: String,
    pub frames: usize,
    /// Eq. 14, the mean over samples.
    pub r2: f64,
    pub r2_per_channel: Vec<f64>,
    pub png: Option<std::path::PathBuf>,
    /// The colour of each label in the picture.
    pub legend: Vec<(String, [u8; 3])>,
}

pub fn report(
    ae: &Autoencoder,
    ds: &taxel_datasets::Dataset,
    png: Option<&Path>,
    label: &str,
) -> Result<AeReport, Error> {
    let x = ds.load_f32(&[&ae.meta.input])?;
    let (r2, r2_per_channel) = ae.evaluate(&x.data);
    let legend = match png {
        Some(png) => {
            let labels = taxel_datasets::split::frame_labels(ds, label)?;
            let points =
                crate::latent_plot::pca_2d(&ae.encode(&x.data), ae.meta.config.latent as usize)?;
            let subject =
                format!("{}, coloured by {label}", taxel_torch::curves::name_of(&ds.root));
            let (chart, legend) = crate::latent_plot::scatter(&points, &labels, &subject);
            taxel_plot::png(&chart, png)?;
            legend
        }
        None => Vec::new(),
    };
    Ok(AeReport {
        input: ae.meta.input.clone(),
        frames: x.rows,
        r2,
        r2_per_channel,
        png: png.map(Path::to_owned),
        legend,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 19 channels driven by 5 latent factors through a fixed random mixing, plus small noise.
    fn synthetic(n: usize, seed: i64) -> Vec<f32> {
        let _seeded = taxel_torch::seeded(seed as u64);
        let z = Tensor::rand([n as i64, 5], (Kind::Float, Device::Cpu));
        tch::manual_seed(1234);
        let w = Tensor::rand([5, 19], (Kind::Float, Device::Cpu)) * 2.0 - 1.0;
        let offsets = Tensor::rand([1, 19], (Kind::Float, Device::Cpu)) * 4.0;
        tch::manual_seed(seed + 1);
        let x = z.matmul(&w)
            + offsets
            + Tensor::randn([n as i64, 19], (Kind::Float, Device::Cpu)) * 0.01;
        Vec::try_from(x.flatten(0, -1)).unwrap()
    }

    #[test]
    fn learns_five_dimensional_structure_and_round_trips() {
        taxel_torch::set_threads(1);
        let data = synthetic(4000, 3);
        let ae = Autoencoder::train(
            "x",
            &data,
            19,
            AeConfig { max_epochs: 300, ..Default::default() },
            Device::Cpu,
        )
        .unwrap();
        let rec = ae.meta.record.clone().unwrap();
        assert!(rec.r2_test >= 0.95, "held-out R² {} (train {})", rec.r2_test, rec.r2_train);
        let fresh = synthetic(1000, 99);
        let (r2, per_channel) = ae.evaluate(&fresh);
        println!("autoencoder 19 → 10 → 5: R² train {:.4}, held-out {:.4}, new samples {r2:.4} (best epoch {} of {})", rec.r2_train, rec.r2_test, rec.best_epoch, rec.epochs);
        assert!(r2 >= 0.95, "R² on new samples {r2}; per channel {per_channel:?}");
        let dir = tempfile::tempdir().unwrap();
        ae.save(dir.path()).unwrap();
        let back = Autoencoder::load(dir.path(), Device::Cpu).unwrap();
        assert_eq!(back.encode(&fresh[..19 * 10]), ae.encode(&fresh[..19 * 10]));
        assert_eq!(back.meta, ae.meta);
    }

    #[test]
    fn goodness_of_fit_follows_eq_14() {
        let x = Tensor::from_slice(&[1.0f32, 2.0, 3.0, 0.0, 0.0, 3.0]).view([2, 3]);
        let y = Tensor::from_slice(&[1.0f32, 2.0, 4.0, 0.0, 1.0, 3.0]).view([2, 3]);
        // Sample 1: SS_res 1, SS_tot 2 → 0.5. Sample 2: SS_res 1, SS_tot 6 → 5/6.
        let (r2, _) = goodness_of_fit(&x, &y);
        assert!((r2 - (0.5 + 5.0 / 6.0) / 2.0).abs() < 1e-6, "{r2}");
    }
}
