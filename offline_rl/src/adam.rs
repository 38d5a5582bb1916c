//! Adam whose moments are ordinary tensors, so that a checkpoint holds the whole optimiser state
//! and `--resume` continues exactly where an uninterrupted run would be.

use std::path::Path;

use tch::nn::VarStore;
use tch::Tensor;

use crate::error::Error;

pub struct Adam {
    params: Vec<(String, Tensor)>,
    m: Vec<Tensor>,
    v: Vec<Tensor>,
    pub lr: f64,
    beta1: f64,
    beta2: f64,
    eps: f64,
    step: i64,
}

impl Adam {
    /// Adam over every trainable variable of `vs` (β = 0.9, 0.999; ε = 1e-8, as torch's default).
    pub fn new(vs: &VarStore, lr: f64) -> Self {
        let mut params: Vec<(String, Tensor)> = vs.variables().into_iter().filter(|(_, t)| t.requires_grad()).collect();
        params.sort_by(|a, b| a.0.cmp(&b.0));
        let m = params.iter().map(|(_, p)| p.zeros_like()).collect();
        let v = params.iter().map(|(_, p)| p.zeros_like()).collect();
        Self { params, m, v, lr, beta1: 0.9, beta2: 0.999, eps: 1e-8, step: 0 }
    }

    /// Over given tensors (a learned temperature outside any var store).
    pub fn over(params: Vec<(String, Tensor)>, lr: f64) -> Self {
        let m = params.iter().map(|(_, p)| p.zeros_like()).collect();
        let v = params.iter().map(|(_, p)| p.zeros_like()).collect();
        Self { params, m, v, lr, beta1: 0.9, beta2: 0.999, eps: 1e-8, step: 0 }
    }

    /// Back-propagates `loss` and takes one step.
    pub fn minimize(&mut self, loss: &Tensor) {
        for (_, p) in &self.params {
            let mut g = p.grad();
            if g.defined() {
                let _ = g.zero_();
            }
        }
        loss.backward();
        self.step += 1;
        let bc1 = 1.0 - self.beta1.powi(self.step as i32);
        let bc2 = 1.0 - self.beta2.powi(self.step as i32);
        tch::no_grad(|| {
            for (((_, p), m), v) in self.params.iter().zip(&mut self.m).zip(&mut self.v) {
                let g = p.grad();
                if !g.defined() {
                    continue;
                }
                // m ← β1 m + (1 − β1) g and v ← β2 v + (1 − β2) g², as lerps: fewer kernels.
                let _ = m.lerp_(&g, 1.0 - self.beta1);
                let _ = v.lerp_(&g.square(), 1.0 - self.beta2);
                let denom = v.sqrt().g_div_scalar_(bc2.sqrt()).g_add_scalar_(self.eps);
                let mut p = p.shallow_clone();
                let _ = p.addcdiv_(&(&*m * (-self.lr / bc1)), &denom);
            }
        });
    }

    /// The moments and the step count, for a checkpoint.
    pub fn save(&self, path: &Path) -> Result<(), Error> {
        let mut named: Vec<(String, Tensor)> = Vec::new();
        for (((name, _), m), v) in self.params.iter().zip(&self.m).zip(&self.v) {
            named.push((format!("m.{name}"), m.shallow_clone()));
            named.push((format!("v.{name}"), v.shallow_clone()));
        }
        named.push(("step".into(), Tensor::from_slice(&[self.step])));
        Tensor::write_safetensors(&named, path).map_err(|e| Error::torch(format!("writing {}", path.display()), e))
    }

    pub fn load(&mut self, path: &Path) -> Result<(), Error> {
        let named = Tensor::read_safetensors(path).map_err(|e| Error::torch(format!("reading {}", path.display()), e))?;
        let get = |key: &str| named.iter().find(|(n, _)| n == key).map(|(_, t)| t).ok_or_else(|| Error::file(path, format!("no {key} in the optimiser state")));
        tch::no_grad(|| -> Result<(), Error> {
            for (((name, _), m), v) in self.params.iter().zip(&mut self.m).zip(&mut self.v) {
                m.copy_(get(&format!("m.{name}"))?);
                v.copy_(get(&format!("v.{name}"))?);
            }
            Ok(())
        })?;
        self.step = get("step")?.int64_value(&[0]);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::nn::{self, Module, OptimizerConfig};
    use tch::{Device, Kind};

    /// The same steps as torch's own Adam (β = 0.9, 0.999, ε = 1e-8): parameters agree to float
    /// rounding after 50 steps.
    #[test]
    fn matches_torch_adam() {
        tch::set_num_threads(1);
        let make = || {
            tch::manual_seed(3);
            let vs = nn::VarStore::new(Device::Cpu);
            let l = nn::linear(vs.root() / "l", 3, 2, Default::default());
            (vs, l)
        };
        let x = Tensor::linspace(-1.0, 1.0, 30, (Kind::Float, Device::Cpu)).view([10, 3]);
        let y = x.sin().narrow(1, 0, 2) * 3.0;
        let (vs_a, la) = make();
        let (vs_b, lb) = make();
        let mut ours = Adam::new(&vs_a, 1e-2);
        let mut theirs = nn::Adam::default().build(&vs_b, 1e-2).unwrap();
        for _ in 0..50 {
            ours.minimize(&la.forward(&x).mse_loss(&y, tch::Reduction::Mean));
            theirs.backward_step(&lb.forward(&x).mse_loss(&y, tch::Reduction::Mean));
        }
        let a = vs_a.variables();
        for (name, b) in vs_b.variables() {
            let d = (&a[&name] - &b).abs().max().double_value(&[]);
            assert!(d < 1e-5, "{name} differs by {d}");
        }
    }
}
