//! The attention-guided affordance networks of seed 003 (IV-A), in tch.
//!
//! - CQB (current query branch): the current image through a three-stage encoder to a
//!   `width` × 11 × 11 feature map, then two 3 × 3 convolutions at 11 × 11, so that a feature
//!   sees about 60 pixels around it: whether a point is near an object's centre depends on the
//!   whole object (up to 50 pixels long), which the encoder alone (about 15 pixels) does not see.
//! - PEB (previous exploration branch), per previous exploration: its image with a heat map of its
//!   point (a Gaussian, σ = 3 px) through an encoder of its own; channel attention (a squeeze and
//!   excitation over the channels) and from it a spatial attention map H (a 1 × 1 convolution and
//!   a sigmoid, 11 × 11, up-sampled to 88 × 88 for the attention loss against the exploration's
//!   ground-truth region); the attended map through an FC layer; tactile (tAGN) and F/T each
//!   through an FC layer; concatenated with the action type and merged by an FC layer into one
//!   vector per exploration.
//! - The vectors are averaged over the successful and over the failed explorations (a zero vector
//!   where there is none), and each average tiled to `width` × 11 × 11.
//! - USB: the three maps concatenated and up-sampled by three groups of a 2× transposed
//!   convolution and a 3 × 3 convolution halving the channels, then a 3 × 3 convolution to one
//!   88 × 88 map per affordance and a sigmoid.
//!
//! AGN is tAGN without the tactile input; DAP is AGN without the attention module (the attended
//! map is the encoder's map itself, and there is no attention loss). The paper tiles to 64 × 11 ×
//! 11 (`width` 64); its text does not say the encoders' channels, the attention's form or λ:
//! taxel's choices are written here and in the README.

use serde::{Deserialize, Serialize};
use taxel_torch::conv::{Encoder, Upsampler};
use tch::nn::{self, Module, ModuleT};
use tch::{Kind, Tensor};

use crate::exploration::{SIDE, TACTILE};

/// The side of the encoders' feature maps (88 / 2³).
pub const FEATURE_SIDE: i64 = 11;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Model {
    /// Vision, tactile and F/T, with attention.
    Tagn,
    /// Vision and F/T, with attention.
    Agn,
    /// Vision and F/T, without attention.
    Dap,
}

impl Model {
    pub fn name(self) -> &'static str {
        match self {
            Self::Tagn => "tagn",
            Self::Agn => "agn",
            Self::Dap => "dap",
        }
    }

    /// As the paper writes it, for titles and legends.
    pub fn label(self) -> &'static str {
        match self {
            Self::Tagn => "tAGN",
            Self::Agn => "AGN",
            Self::Dap => "DAP",
        }
    }

    pub fn parse(s: &str) -> Option<Self> {
        [Self::Tagn, Self::Agn, Self::Dap].into_iter().find(|m| m.name() == s)
    }

    pub fn tactile(self) -> bool {
        self == Self::Tagn
    }

    pub fn attention(self) -> bool {
        self != Self::Dap
    }
}

/// Previous explorations of a batch: `n` per query.
pub struct Support {
    /// [B·n, 4, 88, 88]: the image and the point's heat map.
    pub images: Tensor,
    /// [B·n, TACTILE], normalised.
    pub tactile: Tensor,
    /// [B·n, 6], normalised.
    pub ft: Tensor,
    /// [B·n, 4]: the action type, one-hot.
    pub action: Tensor,
    /// [B·n, 1]: 1 for a success.
    pub success: Tensor,
    pub n: i64,
}

pub struct AffordanceNet {
    model: Model,
    width: i64,
    query: Encoder,
    context: [nn::Conv2D; 2],
    support: Encoder,
    squeeze: Option<(nn::Linear, nn::Linear, nn::Conv2D)>,
    image_fc: nn::Linear,
    tactile_fc: Option<nn::Linear>,
    ft_fc: nn::Linear,
    merge: nn::Linear,
    up: Upsampler,
    head: nn::Conv2D,
}

impl AffordanceNet {
    pub fn new(p: &nn::Path, model: Model, width: i64) -> Self {
        let w = width;
        let enc = [w / 4, w / 2, w];
        let query = Encoder::new(&(p / "cqb"), &[3, enc[0], enc[1], enc[2]]);
        let same = nn::ConvConfig { padding: 1, ..Default::default() };
        let context = [0, 1].map(|i| nn::conv2d(p / "cqb" / format!("context{i}"), w, w, 3, same));
        let support = Encoder::new(&(p / "peb"), &[4, enc[0], enc[1], enc[2]]);
        let squeeze = model.attention().then(|| {
            let a = p / "attention";
            (
                nn::linear(&a / "fc0", w, (w / 4).max(1), Default::default()),
                nn::linear(&a / "fc1", (w / 4).max(1), w, Default::default()),
                nn::conv2d(&a / "spatial", w, 1, 1, Default::default()),
            )
        });
        let flat = w * FEATURE_SIDE * FEATURE_SIDE;
        let image_fc = nn::linear(p / "peb_fc", flat, w, Default::default());
        let tactile_fc = model
            .tactile()
            .then(|| nn::linear(p / "tactile_fc", TACTILE as i64, w, Default::default()));
        let ft_fc = nn::linear(p / "ft_fc", 6, w / 2, Default::default());
        let merged_in = w + if model.tactile() { w } else { 0 } + w / 2 + 4;
        let merge = nn::linear(p / "merge", merged_in, w, Default::default());
        let c = 3 * w;
        let up = Upsampler::new(&(p / "usb"), &[c, c / 2, c / 4, c / 8]);
        let head = nn::conv2d(
            p / "head",
            c / 8,
            4,
            3,
            nn::ConvConfig { padding: 1, ..Default::default() },
        );
        Self {
            model,
            width,
            query,
            context,
            support,
            squeeze,
            image_fc,
            tactile_fc,
            ft_fc,
            merge,
            up,
            head,
        }
    }

    pub fn model(&self) -> Model {
        self.model
    }

    /// The affordance maps of the queries, [B, 4, 88, 88] in (0, 1), and the previous
    /// explorations' attention maps, [B·n, 1, 88, 88] (none for DAP). `train` selects the batch
    /// statistics (training) or the running ones (prediction).
    pub fn forward_t(&self, query: &Tensor, s: &Support, train: bool) -> (Tensor, Option<Tensor>) {
        let b = query.size()[0];
        let (w, f) = (self.width, FEATURE_SIDE);
        let q = self
            .context
            .iter()
            .fold(self.query.forward_t(query, train), |h, c| c.forward(&h).relu());
        let feats = self.support.forward_t(&s.images, train);
        let (attended, attention) = match &self.squeeze {
            Some((fc0, fc1, spatial)) => {
                let channel = fc1
                    .forward(
                        &fc0.forward(&feats.mean_dim([2i64, 3].as_slice(), false, Kind::Float))
                            .relu(),
                    )
                    .sigmoid();
                let weighted = &feats * channel.view([-1, w, 1, 1]);
                let h = spatial.forward(&weighted).sigmoid();
                let up = h.upsample_bilinear2d([SIDE as i64, SIDE as i64], false, None, None);
                (weighted * h, Some(up))
            }
            None => (feats, None),
        };
        let mut parts = vec![self.image_fc.forward(&attended.flatten(1, -1)).relu()];
        if let Some(t) = &self.tactile_fc {
            parts.push(t.forward(&s.tactile).relu());
        }
        parts.push(self.ft_fc.forward(&s.ft).relu());
        parts.push(s.action.shallow_clone());
        let vectors = self.merge.forward(&Tensor::cat(&parts, 1)).relu().view([b, s.n, w]);
        let success = s.success.view([b, s.n, 1]);
        let mean = |mask: &Tensor| {
            (&vectors * mask).sum_dim_intlist(1, false, Kind::Float)
                / mask.sum_dim_intlist(1, false, Kind::Float).clamp_min(1.0)
        };
        let (pos, neg) = (mean(&success), mean(&(1.0 - &success)));
        let tile = |v: Tensor| v.view([b, w, 1, 1]).expand([b, w, f, f], false);
        let maps = Tensor::cat(&[q, tile(pos), tile(neg)], 1);
        (self.head.forward(&self.up.forward_t(&maps, train)).sigmoid(), attention)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::Device;

    #[test]
    fn every_model_maps_queries_and_supports_to_four_88_by_88_maps() {
        let _seeded = taxel_torch::seeded(0);
        for model in [Model::Tagn, Model::Agn, Model::Dap] {
            let vs = nn::VarStore::new(Device::Cpu);
            let net = AffordanceNet::new(&vs.root(), model, 16);
            let (b, n) = (2, 3);
            let opts = (Kind::Float, Device::Cpu);
            let s = Support {
                images: Tensor::rand([b * n, 4, 88, 88], opts),
                tactile: Tensor::rand([b * n, TACTILE as i64], opts),
                ft: Tensor::rand([b * n, 6], opts),
                action: Tensor::zeros([b * n, 4], opts),
                success: Tensor::from_slice(&[1f32, 0., 0., 1., 1., 0.]).view([b * n, 1]),
                n,
            };
            let (maps, attention) = net.forward_t(&Tensor::rand([b, 3, 88, 88], opts), &s, false);
            assert_eq!(maps.size(), vec![2, 4, 88, 88], "{model:?}");
            assert_eq!(
                attention.map(|a| a.size()),
                model.attention().then(|| vec![6, 1, 88, 88]),
                "{model:?}"
            );
            assert!(maps.min().double_value(&[]) > 0.0 && maps.max().double_value(&[]) < 1.0);
        }
    }
}
