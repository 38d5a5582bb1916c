//! Adam whose moments are ordinary tensors, so that a checkpoint holds the whole optimiser state
//! and `--resume` continues exactly where an uninterrupted run would be.

use std::path::Path;

use tch::nn::VarStore;
use tch::Tensor;

use crate::Error;

pub struct Adam {
    params: Vec<(String, Tensor)>,
    /// Every parameter is a view into `flat`, and its gradient a view into `grad`, so one step is
    /// a handful of kernels over all parameters at once instead of a handful per tensor (the
    /// per-tensor launches cost as much as a 256-256 MLP's backward pass on two CPU cores).
    flat: Tensor,
    grad: Tensor,
    m: Tensor,
    v: Tensor,
    pub lr: f64,
    /// L2 weight decay as torch's Adam applies it: λ θ added to every gradient.
    weight_decay: f64,
    beta1: f64,
    beta2: f64,
    eps: f64,
    step: i64,
}

impl Adam {
    /// Adam over every trainable variable of `vs` (β = 0.9, 0.999; ε = 1e-8, as torch's default).
    pub fn new(vs: &VarStore, lr: f64) -> Self {
        let mut params: Vec<(String, Tensor)> =
            vs.variables().into_iter().filter(|(_, t)| t.requires_grad()).collect();
        params.sort_by(|a, b| a.0.cmp(&b.0));
        let flat = flatten(&mut params);
        let grad = flat.zeros_like();
        // Defines every gradient, so that backward accumulates into it in place from now on.
        tch::with_grad(|| {
            params.iter().map(|(_, p)| (p * 0.0).sum(p.kind())).sum::<Tensor>().backward()
        });
        for ((_, p), view) in params.iter().zip(split_like(&grad, &params)) {
            p.grad().set_data(&view);
        }
        let (m, v) = (flat.zeros_like(), flat.zeros_like());
        Self {
            params,
            flat,
            grad,
            m,
            v,
            lr,
            weight_decay: 0.0,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            step: 0,
        }
    }

    /// The same optimiser with torch's `weight_decay` (seed 003's networks: 2e-4).
    pub fn with_weight_decay(mut self, weight_decay: f64) -> Self {
        self.weight_decay = weight_decay;
        self
    }

    /// All parameters, flat in name order (what [`flatten`] makes of a same-shaped target network).
    pub fn parameters(&self) -> &Tensor {
        &self.flat
    }

    /// Back-propagates `loss` and takes one step.
    pub fn minimize(&mut self, loss: &Tensor) {
        self.zero_grad();
        loss.backward();
        self.apply_gradients();
    }

    /// Clears the gradients, before a backward pass that several optimisers share (one loss
    /// over the networks of several seeds).
    pub fn zero_grad(&mut self) {
        let _ = self.grad.zero_();
    }

    /// One step on the gradients the last backward pass left. Every training step passes here, so
    /// here a run's threads follow the free cores ([`crate::follow_free_cores`]).
    pub fn apply_gradients(&mut self) {
        crate::follow_free_cores();
        self.step += 1;
        let bc1 = 1.0 - self.beta1.powi(self.step as i32);
        let bc2 = 1.0 - self.beta2.powi(self.step as i32);
        tch::no_grad(|| {
            if self.weight_decay > 0.0 {
                let _ = self.grad.g_add_(&(&self.flat * self.weight_decay));
            }
            // m ← β1 m + (1 − β1) g and v ← β2 v + (1 − β2) g², as lerps: fewer kernels.
            let _ = self.m.lerp_(&self.grad, 1.0 - self.beta1);
            let _ = self.v.lerp_(&self.grad.square(), 1.0 - self.beta2);
            // lr m̂ / (√v̂ + ε) with the corrections moved out of the per-element work:
            // (lr √bc2 / bc1) m / (√v + ε √bc2).
            let denom = self.v.sqrt().g_add_scalar_(self.eps * bc2.sqrt());
            let _ = self.flat.addcdiv_(&(&self.m * (-self.lr * bc2.sqrt() / bc1)), &denom);
        });
    }

    /// The per-parameter views of a flat state tensor, named as the parameters.
    fn views<'a>(&'a self, state: &'a Tensor) -> impl Iterator<Item = (&'a str, Tensor)> + 'a {
        self.params.iter().map(|(name, _)| name.as_str()).zip(split_like(state, &self.params))
    }

    /// The moments and the step count, for a checkpoint.
    pub fn save(&self, path: &Path) -> Result<(), Error> {
        let mut named: Vec<(String, Tensor)> = Vec::new();
        for ((name, m), (_, v)) in self.views(&self.m).zip(self.views(&self.v)) {
            named.push((format!("m.{name}"), m));
            named.push((format!("v.{name}"), v));
        }
        named.push(("step".into(), Tensor::from_slice(&[self.step])));
        Tensor::write_safetensors(&named, path)
            .map_err(|e| Error::torch(format!("writing {}", path.display()), e))
    }

    pub fn load(&mut self, path: &Path) -> Result<(), Error> {
        let named = Tensor::read_safetensors(path)
            .map_err(|e| Error::torch(format!("reading {}", path.display()), e))?;
        let get =
            |key: &str| {
                named.iter().find(|(n, _)| n == key).map(|(_, t)| t).ok_or_else(|| {
                    Error::MissingState { path: path.to_owned(), key: key.to_owned() }
                })
            };
        tch::no_grad(|| -> Result<(), Error> {
            for ((name, mut m), (_, mut v)) in self.views(&self.m).zip(self.views(&self.v)) {
                m.f_copy_(get(&format!("m.{name}"))?).map_err(|e| {
                    Error::torch(format!("reading m.{name} of {}", path.display()), e)
                })?;
                v.f_copy_(get(&format!("v.{name}"))?).map_err(|e| {
                    Error::torch(format!("reading v.{name} of {}", path.display()), e)
                })?;
            }
            Ok(())
        })?;
        self.step = get("step")?.int64_value(&[0]);
        Ok(())
    }
}

/// Makes every tensor a view into one new flat buffer, in the given order, and returns the buffer.
pub fn flatten(tensors: &mut [(String, Tensor)]) -> Tensor {
    let flat = tch::no_grad(|| {
        Tensor::cat(&tensors.iter().map(|(_, t)| t.detach().reshape([-1])).collect::<Vec<_>>(), 0)
    });
    let views: Vec<Tensor> = split_like(&flat, tensors).collect();
    for ((_, t), view) in tensors.iter_mut().zip(views) {
        t.set_data(&view);
    }
    flat
}

/// `buffer` cut into consecutive views shaped as `like`'s tensors.
fn split_like<'a>(
    buffer: &'a Tensor,
    like: &'a [(String, Tensor)],
) -> impl Iterator<Item = Tensor> + 'a {
    let mut offset = 0;
    like.iter().map(move |(_, t)| {
        let n = t.numel() as i64;
        let view = buffer.narrow(0, offset, n).view(t.size().as_slice());
        offset += n;
        view
    })
}

/// A target network's variables as one flat buffer, laid out as [`Adam::parameters`] lays out
/// its online twin's (by name), so that a Polyak step is one kernel.
pub fn flat_target(target: &VarStore, online: &Adam) -> Tensor {
    let mut vars: Vec<(String, Tensor)> = target.variables().into_iter().collect();
    vars.sort_by(|a, b| a.0.cmp(&b.0));
    let flat = flatten(&mut vars);
    assert_eq!(
        flat.size(),
        online.parameters().size(),
        "a target network shaped as its online network"
    );
    flat
}

/// θ⁻ ← τ θ + (1 − τ) θ⁻ (τ = 1: a hard copy; torch's lerp lands on its end point exactly).
pub fn polyak(target: &Tensor, online: &Tensor, tau: f64) {
    let mut target = target.shallow_clone();
    tch::no_grad(|| {
        let _ = target.lerp_(online, tau);
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::nn::{self, Module, OptimizerConfig};
    use tch::{Device, Kind};

    /// The same steps as torch's own Adam (β = 0.9, 0.999, ε = 1e-8), without and with weight
    /// decay: parameters agree to float rounding after 50 steps.
    #[test]
    fn matches_torch_adam() {
        for wd in [0.0, 0.1] {
            compare_with_torch(wd);
        }
    }

    fn compare_with_torch(wd: f64) {
        tch::set_num_threads(1);
        let make = || {
            let _seeded = crate::seeded(3);
            let vs = nn::VarStore::new(Device::Cpu);
            let l = nn::linear(vs.root() / "l", 3, 2, Default::default());
            (vs, l)
        };
        let x = Tensor::linspace(-1.0, 1.0, 30, (Kind::Float, Device::Cpu)).view([10, 3]);
        let y = x.sin().narrow(1, 0, 2) * 3.0;
        let (vs_a, la) = make();
        let (vs_b, lb) = make();
        let mut ours = Adam::new(&vs_a, 1e-2).with_weight_decay(wd);
        let mut theirs = nn::Adam { wd, ..Default::default() }.build(&vs_b, 1e-2).unwrap();
        for _ in 0..50 {
            ours.minimize(&la.forward(&x).mse_loss(&y, tch::Reduction::Mean));
            theirs.backward_step(&lb.forward(&x).mse_loss(&y, tch::Reduction::Mean));
        }
        let a = vs_a.variables();
        for (name, b) in vs_b.variables() {
            let d = (&a[&name] - &b).abs().max().double_value(&[]);
            assert!(d < 1e-5, "weight decay {wd}: {name} differs by {d}");
        }
    }

    /// Polyak steps on the flat buffers move the target network's own variables: τ = 1 copies
    /// the online weights, τ = ½ lands halfway.
    #[test]
    fn polyak_on_flat_buffers_moves_the_target_variables() {
        let make = || {
            // Under the seeding lock, so as not to draw from another test's seeded stream.
            let _seeded = crate::seeded(0);
            let vs = nn::VarStore::new(Device::Cpu);
            let l = nn::linear(vs.root() / "l", 3, 2, Default::default());
            (vs, l)
        };
        let ((online_vs, online), (target_vs, target)) = (make(), make());
        let opt = Adam::new(&online_vs, 1e-3);
        let flat = flat_target(&target_vs, &opt);
        let before = target.ws.copy();
        polyak(&flat, opt.parameters(), 0.5);
        let halfway = (&before + &online.ws) * 0.5;
        assert!(target.ws.allclose(&halfway, 1e-6, 1e-7, false));
        polyak(&flat, opt.parameters(), 1.0);
        let vars = target_vs.variables();
        for (name, v) in online_vs.variables() {
            assert_eq!(vars[&name].to_kind(Kind::Double), v.to_kind(Kind::Double), "{name}");
        }
    }
}
