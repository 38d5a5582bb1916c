//! Training an affordance network on exploration episodes (seed 003, eq. 1): the binary
//! cross-entropy of the query's map at its executed point (on the channel of its action type,
//! against its success), plus λ times the mean squared error of each previous exploration's
//! attention map against its ground-truth region (where the dataset has regions). Adam, lr 5e-4,
//! weight decay 2e-4, batch 64. One network serves every number of previous explorations: each
//! batch draws that number (1 to `max_support`) and its queries among the frames with as many
//! explorations before them.

use std::path::Path;

use rand::seq::IndexedRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use taxel_torch::checkpoint::Checkpoint;
use taxel_torch::curves::{name_of, CurveLabels};
use taxel_torch::run::RunDir;
use taxel_torch::Adam;
use tch::nn::VarStore;
use tch::{Device, Kind, Tensor};

use crate::exploration::{ActionType, ObjectEpisode, SIDE, TACTILE};
use crate::nets::{AffordanceNet, Model, Support};
use crate::Error;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainOptions {
    /// The tiled vectors' channels (the paper's 64); the encoders use width/4, /2, /1.
    pub width: i64,
    pub epochs: usize,
    pub batch_size: usize,
    pub lr: f64,
    pub weight_decay: f64,
    /// λ of eq. 1 (the paper does not give it).
    pub attention_weight: f64,
    /// The most previous explorations a query sees in training.
    pub max_support: usize,
    /// Horizontal and vertical flips of the visual inputs (images, points, maps). Off by
    /// default: a flipped scene with its touch unflipped contradicts the shear and torque signs
    /// that say where the mass is.
    pub flips: bool,
    pub seed: u64,
}

impl Default for TrainOptions {
    /// Sized to finish a five-fold run of the bundled test bed on two CPU cores in minutes; the
    /// paper's are `width = 64`, `epochs = 1000` (on a GPU).
    fn default() -> Self {
        Self {
            width: 8,
            epochs: 20,
            batch_size: 64,
            lr: 5e-4,
            weight_decay: 2e-4,
            attention_weight: 1.0,
            max_support: 5,
            flips: false,
            seed: 0,
        }
    }
}

impl TrainOptions {
    /// Refuses settings that build no network or train nothing (`Error::Setting`).
    pub fn check(&self) -> Result<(), Error> {
        let refuse =
            |setting, value: String, expected| Err(Error::Setting { setting, value, expected });
        if self.width < 4 {
            return refuse(
                "width",
                self.width.to_string(),
                "at least 4 (the encoders have width/4, width/2 and width channels)",
            );
        }
        if self.epochs == 0 {
            return refuse("epochs", "0".into(), "at least 1");
        }
        if self.batch_size == 0 {
            return refuse("batch_size", "0".into(), "at least 1");
        }
        if self.max_support == 0 {
            return refuse("max_support", "0".into(), "at least 1 previous exploration");
        }
        if !(self.lr.is_finite() && self.lr > 0.0) {
            return refuse("lr", self.lr.to_string(), "a positive learning rate");
        }
        Ok(())
    }
}

/// Mean and standard deviation of the touch inputs over the training episodes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Normaliser {
    pub tactile_mean: Vec<f32>,
    pub tactile_std: Vec<f32>,
    pub ft_mean: Vec<f32>,
    pub ft_std: Vec<f32>,
}

impl Normaliser {
    fn fit(episodes: &[&ObjectEpisode]) -> Self {
        let x: Vec<_> = episodes.iter().flat_map(|e| &e.explorations).collect();
        let moments = |get: &dyn Fn(usize) -> Vec<f32>, width: usize| {
            let n = x.len().max(1) as f64;
            let (mut mean, mut sq) = (vec![0f64; width], vec![0f64; width]);
            for i in 0..x.len() {
                for (d, v) in get(i).into_iter().enumerate() {
                    mean[d] += v as f64 / n;
                    sq[d] += (v as f64).powi(2) / n;
                }
            }
            let std = mean
                .iter()
                .zip(&sq)
                .map(|(m, s)| ((s - m * m).max(0.0).sqrt().max(1e-6)) as f32)
                .collect();
            (mean.into_iter().map(|m| m as f32).collect::<Vec<_>>(), std)
        };
        let (tactile_mean, tactile_std) = moments(&|i| x[i].tactile.clone(), TACTILE);
        let (ft_mean, ft_std) = moments(&|i| x[i].ft.to_vec(), 6);
        Self { tactile_mean, tactile_std, ft_mean, ft_std }
    }
}

/// Every exploration of a set of episodes as tensors, to index batches from.
struct Frames {
    /// [F, 4, 88, 88]: RGB in [0, 1] and the point's heat map.
    visual: Tensor,
    /// [F, TACTILE] and [F, 6], normalised.
    tactile: Tensor,
    ft: Tensor,
    /// [F, 4] one-hot, [F, 1] success.
    action: Tensor,
    success: Tensor,
    /// [F, 1, 88, 88]: the region of the exploration's affordance, and [F] whether known.
    region: Tensor,
    has_region: Tensor,
    /// Per frame: (u, v) and its action's channel.
    points: Vec<(i64, i64, i64)>,
    /// First frame of each episode, and its length.
    episodes: Vec<(usize, usize)>,
}

fn heat_map(u: f32, v: f32) -> Vec<f32> {
    let s2 = 2.0 * 3.0f32.powi(2);
    (0..SIDE * SIDE)
        .map(|i| (-(((i % SIDE) as f32 - u).powi(2) + ((i / SIDE) as f32 - v).powi(2)) / s2).exp())
        .collect()
}

impl Frames {
    fn new(episodes: &[&ObjectEpisode], norm: &Normaliser, device: Device) -> Self {
        let n: usize = episodes.iter().map(|e| e.explorations.len()).sum();
        let px = SIDE * SIDE;
        let (mut visual, mut tactile, mut ft) = (
            Vec::with_capacity(n * 4 * px),
            Vec::with_capacity(n * TACTILE),
            Vec::with_capacity(n * 6),
        );
        let (mut action, mut success, mut region, mut has_region) = (
            Vec::with_capacity(n * 4),
            Vec::with_capacity(n),
            Vec::with_capacity(n * px),
            Vec::with_capacity(n),
        );
        let (mut points, mut starts) = (Vec::with_capacity(n), Vec::with_capacity(episodes.len()));
        for ep in episodes {
            starts.push((points.len(), ep.explorations.len()));
            for x in &ep.explorations {
                for c in 0..3 {
                    visual.extend((0..px).map(|i| x.image[i * 3 + c] as f32 / 255.0));
                }
                visual.extend(heat_map(x.point[0], x.point[1]));
                tactile.extend(
                    x.tactile
                        .iter()
                        .enumerate()
                        .map(|(d, v)| (v - norm.tactile_mean[d]) / norm.tactile_std[d]),
                );
                ft.extend(
                    x.ft.iter().enumerate().map(|(d, v)| (v - norm.ft_mean[d]) / norm.ft_std[d]),
                );
                action.extend(ActionType::ALL.map(|a| if a == x.action { 1.0f32 } else { 0.0 }));
                success.push(if x.success { 1.0f32 } else { 0.0 });
                match &ep.regions {
                    Some(r) => {
                        region.extend(r.affordances[x.action.index()].iter().map(|&on| {
                            if on {
                                1.0f32
                            } else {
                                0.0
                            }
                        }));
                        has_region.push(1.0f32);
                    }
                    None => {
                        region.extend(std::iter::repeat_n(0.0f32, px));
                        has_region.push(0.0);
                    }
                }
                let clamp = |c: f32| (c.round() as i64).clamp(0, SIDE as i64 - 1);
                points.push((clamp(x.point[0]), clamp(x.point[1]), x.action.index() as i64));
            }
        }
        let t = |v: &[f32], shape: &[i64]| Tensor::from_slice(v).view(shape).to_device(device);
        let (n, s) = (n as i64, SIDE as i64);
        Self {
            visual: t(&visual, &[n, 4, s, s]),
            tactile: t(&tactile, &[n, TACTILE as i64]),
            ft: t(&ft, &[n, 6]),
            action: t(&action, &[n, 4]),
            success: t(&success, &[n, 1]),
            region: t(&region, &[n, 1, s, s]),
            has_region: t(&has_region, &[n]),
            points,
            episodes: starts,
        }
    }

    /// (query frame, its `n` previous frames) of every frame with `n` explorations before it.
    fn queries(&self, n: usize) -> Vec<(usize, Vec<usize>)> {
        self.episodes
            .iter()
            .flat_map(|&(start, len)| {
                (n..len).map(move |q| (start + q, (start + q - n..start + q).collect()))
            })
            .collect()
    }

    /// The batch of `queries`.
    fn batch(&self, queries: &[(usize, Vec<usize>)], flip: (bool, bool)) -> Batch {
        let device = self.visual.device();
        let index = |v: Vec<i64>| Tensor::from_slice(&v).to_device(device);
        let q = index(queries.iter().map(|(f, _)| *f as i64).collect());
        let s = index(queries.iter().flat_map(|(_, p)| p.iter().map(|&f| f as i64)).collect());
        let n = queries.first().map_or(0, |(_, p)| p.len()) as i64;
        let flipped = |t: Tensor| {
            let t = if flip.0 { t.flip([3]) } else { t };
            if flip.1 {
                t.flip([2])
            } else {
                t
            }
        };
        let query = flipped(self.visual.index_select(0, &q).narrow(1, 0, 3));
        let support = Support {
            images: flipped(self.visual.index_select(0, &s)),
            tactile: self.tactile.index_select(0, &s),
            ft: self.ft.index_select(0, &s),
            action: self.action.index_select(0, &s),
            success: self.success.index_select(0, &s),
            n,
        };
        let last = SIDE as i64 - 1;
        let points = queries
            .iter()
            .map(|(f, _)| {
                let (u, v, c) = self.points[*f];
                (if flip.0 { last - u } else { u }, if flip.1 { last - v } else { v }, c)
            })
            .collect();
        Batch {
            query,
            labels: self.success.index_select(0, &q).view([-1]),
            regions: flipped(self.region.index_select(0, &s)),
            known: self.has_region.index_select(0, &s).view([-1, 1, 1, 1]),
            support,
            points,
        }
    }
}

/// Inputs and targets of one batch.
struct Batch {
    /// [B, 3, 88, 88] and [B]: the query images and their successes.
    query: Tensor,
    labels: Tensor,
    support: Support,
    /// [B·n, 1, 88, 88] and [B·n, 1, 1, 1]: the support's regions and whether each is known.
    regions: Tensor,
    known: Tensor,
    /// Per query (u, v, channel).
    points: Vec<(i64, i64, i64)>,
}

/// A trained network with what it needs to run.
pub struct Trained {
    pub model: Model,
    pub options: TrainOptions,
    pub normaliser: Normaliser,
    vs: VarStore,
    net: AffordanceNet,
    opt: Adam,
}

impl Checkpoint for Trained {
    fn stores(&mut self) -> Vec<(&'static str, &mut VarStore)> {
        vec![("net", &mut self.vs)]
    }

    fn optimizers(&mut self) -> Vec<(&'static str, &mut Adam)> {
        vec![("net", &mut self.opt)]
    }
}

/// The maps' values at each query's point on its action's channel: [B].
fn at_points(maps: &Tensor, points: &[(i64, i64, i64)]) -> Tensor {
    let device = maps.device();
    let b = points.len() as i64;
    let (side, planes) = (SIDE as i64, 4 * SIDE as i64 * SIDE as i64);
    let flat: Vec<i64> = points
        .iter()
        .enumerate()
        .map(|(i, &(u, v, c))| i as i64 * planes + c * side * side + v * side + u)
        .collect();
    maps.reshape([b * planes]).index_select(0, &Tensor::from_slice(&flat).to_device(device))
}

/// Seed 003's eq. 1: the binary cross-entropy of each query's map at its executed point (on its
/// action's channel) against its success, plus λ times the mean squared error of the predicted
/// attention maps against the explorations' ground-truth regions, over the pixels of the
/// explorations whose region is known (`known` is 1 for those).
fn eq1_loss(
    maps: &Tensor,
    points: &[(i64, i64, i64)],
    labels: &Tensor,
    attention: Option<(Tensor, &Tensor, &Tensor)>,
    lambda: f64,
) -> Tensor {
    let mut loss = at_points(maps, points).clamp(1e-6, 1.0 - 1e-6).binary_cross_entropy::<Tensor>(
        labels,
        None,
        tch::Reduction::Mean,
    );
    if let Some((predicted, regions, known)) = attention {
        let squared = (predicted - regions).square() * known;
        loss += squared.sum(Kind::Float)
            / (known.sum(Kind::Float) * (SIDE * SIDE) as f64).clamp_min(1.0)
            * lambda;
    }
    loss
}

/// Trains `model` on `episodes`, logging into `run` (config, metrics.csv, the checkpoint).
pub fn train(
    episodes: &[&ObjectEpisode],
    model: Model,
    options: &TrainOptions,
    device: Device,
    run: &Path,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Trained, Error> {
    options.check()?;
    let normaliser = Normaliser::fit(episodes);
    let frames = Frames::new(episodes, &normaliser, device);
    let vs = VarStore::new(device);
    let net = {
        let _seeded = taxel_torch::seeded(options.seed);
        AffordanceNet::new(&vs.root(), model, options.width)
    };
    let opt = Adam::new(&vs, options.lr).with_weight_decay(options.weight_decay);
    let mut trained = Trained { model, options: options.clone(), normaliser, vs, net, opt };
    let dir = RunDir::new(run);
    dir.create()?;
    dir.write_config(&serde_json::json!({"model": model, "train": options}))?;
    let mut metrics = dir.metrics(0)?;
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
    // The queries with n previous explorations, for n = 1..=max_support.
    let pools: Vec<Vec<(usize, Vec<usize>)>> =
        (1..=options.max_support).map(|n| frames.queries(n)).collect();
    let per_epoch = pools.first().map_or(0, Vec::len).div_ceil(options.batch_size).max(1);
    let mut step = 0u64;
    for epoch in 0..options.epochs {
        let (mut total, mut count, mut examples) = (0.0, 0, 0usize);
        let started = std::time::Instant::now();
        for _ in 0..per_epoch {
            let pool = &pools[rng.random_range(0..options.max_support)];
            if pool.is_empty() {
                continue;
            }
            let chosen: Vec<(usize, Vec<usize>)> =
                pool.choose_multiple(&mut rng, options.batch_size).cloned().collect();
            let flip = if options.flips {
                (rng.random::<bool>(), rng.random::<bool>())
            } else {
                (false, false)
            };
            let b = frames.batch(&chosen, flip);
            let (maps, attention) = trained.net.forward_t(&b.query, &b.support, true);
            let loss = eq1_loss(
                &maps,
                &b.points,
                &b.labels,
                attention.map(|a| (a, &b.regions, &b.known)),
                options.attention_weight,
            );
            trained.opt.minimize(&loss);
            let l = loss.double_value(&[]);
            if !l.is_finite() {
                return Err(Error::Diverged { epoch, loss: l });
            }
            total += l;
            count += 1;
            step += 1;
            examples += chosen.len();
        }
        let rate = examples as f64 / started.elapsed().as_secs_f64().max(1e-9);
        metrics.push(
            epoch as u64 + 1,
            &[
                ("loss", total / count.max(1) as f64),
                ("steps", step as f64),
                ("examples_per_s", rate),
            ],
        )?;
        progress(epoch + 1, options.epochs);
    }
    dir.checkpoints().write(&mut trained, options.epochs as u64)?;
    let subject = format!("{} ({}, {} episodes)", model.label(), name_of(run), episodes.len());
    dir.plot_curves(&CurveLabels { subject: &subject, step: "epoch" })?;
    Ok(trained)
}

impl Trained {
    /// The affordance maps of each query of `episodes` with exactly `n` previous explorations:
    /// per query (episode, frame, [4 × 88 × 88] maps).
    pub fn predict(&self, episodes: &[&ObjectEpisode], n: usize) -> Vec<(usize, usize, Vec<f32>)> {
        let device = self.vs.device();
        let frames = Frames::new(episodes, &self.normaliser, device);
        let queries = frames.queries(n);
        let mut out = Vec::with_capacity(queries.len());
        for chunk in queries.chunks(32) {
            let b = frames.batch(chunk, (false, false));
            let maps = tch::no_grad(|| self.net.forward_t(&b.query, &b.support, false).0)
                .to_device(Device::Cpu);
            let values: Vec<f32> = Vec::try_from(maps.flatten(0, -1)).expect("float maps");
            let per = 4 * SIDE * SIDE;
            for (k, (f, _)) in chunk.iter().enumerate() {
                let e = frames
                    .episodes
                    .iter()
                    .rposition(|&(start, _)| start <= *f)
                    .expect("a frame of an episode");
                out.push((e, f - frames.episodes[e].0, values[k * per..(k + 1) * per].to_vec()));
            }
        }
        out
    }
}

/// `model.json` beside `model.safetensors`: what a PyTorch user needs to rebuild the network
/// (the layer names are the safetensors keys; the architecture is described in the README).
#[derive(Debug, Serialize, Deserialize)]
pub struct ModelJson {
    pub format: String,
    pub model: Model,
    pub width: i64,
    pub normaliser: Normaliser,
    pub inputs: serde_json::Value,
    pub output: String,
}

impl Trained {
    /// Writes `model.safetensors` and `model.json` into `dir`.
    pub fn export(&self, dir: &Path) -> Result<(), Error> {
        let weights: Vec<(String, Tensor)> =
            self.vs.variables().into_iter().map(|(n, t)| (n, t.to_device(Device::Cpu))).collect();
        let staged = taxel_storage::Staged::file(
            &dir.join("model.safetensors"),
            taxel_storage::Existing::Replace,
        )?;
        Tensor::write_safetensors(&weights, staged.path()).map_err(|e| {
            taxel_torch::Error::torch(format!("writing {}", staged.target().display()), e)
        })?;
        staged.commit()?;
        let json = ModelJson {
            format: "taxel-affordance/1".into(),
            model: self.model,
            width: self.options.width,
            normaliser: self.normaliser.clone(),
            inputs: serde_json::json!({
                "query": "[B, 3, 88, 88] RGB in [0, 1]",
                "support_images": "[B·n, 4, 88, 88]: RGB in [0, 1] and a Gaussian heat map (σ = 3 px) of the point",
                "support_tactile": "[B·n, 192], (x − tactile_mean) / tactile_std",
                "support_ft": "[B·n, 6], (x − ft_mean) / ft_std",
                "support_action": "[B·n, 4] one-hot: grasp, push_translate, push_cw, push_ccw",
                "support_success": "[B·n, 1]"
            }),
            output: "[B, 4, 88, 88] in (0, 1): one map per affordance, in the action order above"
                .into(),
        };
        taxel_storage::write_file(
            &dir.join("model.json"),
            serde_json::to_string_pretty(&json).expect("serialisable").as_bytes(),
        )?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Seed 003 (IV-A-5): Adam with batch 64, learning rate 0.0005, weight decay 0.0002; λ of
    /// eq. 1 is not given (1). The CPU-sized width, epochs and flips are the stated deviations.
    #[test]
    fn defaults_are_the_papers() {
        let o = TrainOptions::default();
        assert_eq!((o.batch_size, o.lr, o.weight_decay, o.attention_weight), (64, 5e-4, 2e-4, 1.0));
        assert_eq!(
            (o.width, o.epochs, o.flips),
            (8, 20, false),
            "docs/papers.md states these deviations"
        );
    }

    /// Eq. 1 on two queries: one that succeeded where its map says 0.8, one that failed where it
    /// says 0.3, and two explorations of which only the first has a known region (all ones,
    /// predicted all zeros: a squared error of 1 per pixel).
    #[test]
    fn the_loss_is_eq_1() {
        let side = SIDE as i64;
        let maps = Tensor::full([2, 4, side, side], 0.5, (Kind::Float, Device::Cpu));
        let _ = maps.get(0).get(1).get(4).get(3).fill_(0.8);
        let _ = maps.get(1).get(3).get(20).get(10).fill_(0.3);
        let labels = Tensor::from_slice(&[1.0f32, 0.0]);
        let points = [(3, 4, 1), (10, 20, 3)];
        let bce = -(0.8f64.ln() + 0.7f64.ln()) / 2.0;
        let alone = eq1_loss(&maps, &points, &labels, None, 0.5).double_value(&[]);
        assert!((alone - bce).abs() < 1e-6, "{alone} vs {bce}");
        let predicted = Tensor::zeros([2, 1, side, side], (Kind::Float, Device::Cpu));
        let regions = Tensor::ones([2, 1, side, side], (Kind::Float, Device::Cpu));
        let known = Tensor::from_slice(&[1.0f32, 0.0]).view([-1, 1, 1, 1]);
        let both = eq1_loss(&maps, &points, &labels, Some((predicted, &regions, &known)), 0.5)
            .double_value(&[]);
        assert!((both - (bce + 0.5 * 1.0)).abs() < 1e-6, "{both} vs {}", bce + 0.5);
    }
}
