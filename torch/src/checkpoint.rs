//! Checkpoints: every network and optimiser of a model, by name, in one directory per step.
//! A checkpoint counts once its `state.json` is in place (directories are staged and renamed),
//! the two newest are kept, and a run resumes from the newest.

use std::path::{Path, PathBuf};

use taxel_storage::{write_file, Existing, Staged};
use tch::nn::VarStore;

use crate::{Adam, Error};

/// What a checkpoint holds of a model.
pub trait Checkpoint {
    /// Every network, by name.
    fn stores(&mut self) -> Vec<(&'static str, &mut VarStore)>;
    /// Every optimiser, by name.
    fn optimizers(&mut self) -> Vec<(&'static str, &mut Adam)>;
}

/// Writes every store and optimiser of `model` into `dir` (`<name>.safetensors`,
/// `<name>.adam.safetensors`).
pub fn save(model: &mut dyn Checkpoint, dir: &Path) -> Result<(), Error> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    for (name, vs) in model.stores() {
        let p = dir.join(format!("{name}.safetensors"));
        vs.save(&p).map_err(|e| Error::torch(format!("writing {}", p.display()), e))?;
    }
    for (name, opt) in model.optimizers() {
        opt.save(&dir.join(format!("{name}.adam.safetensors")))?;
    }
    Ok(())
}

pub fn load(model: &mut dyn Checkpoint, dir: &Path) -> Result<(), Error> {
    for (name, vs) in model.stores() {
        let p = dir.join(format!("{name}.safetensors"));
        vs.load(&p).map_err(|e| Error::torch(format!("reading {}", p.display()), e))?;
    }
    for (name, opt) in model.optimizers() {
        opt.load(&dir.join(format!("{name}.adam.safetensors")))?;
    }
    Ok(())
}

/// The `checkpoints/step-N/` directories of a run.
pub struct Checkpoints {
    dir: PathBuf,
    keep: usize,
}

impl Checkpoints {
    pub fn new(run: &Path) -> Self {
        Self { dir: run.join("checkpoints"), keep: 2 }
    }

    fn step_dir(&self, step: u64) -> PathBuf {
        self.dir.join(format!("step-{step:010}"))
    }

    /// Every complete checkpoint, oldest first.
    fn complete(&self) -> Vec<(u64, PathBuf)> {
        let Ok(entries) = std::fs::read_dir(&self.dir) else { return Vec::new() };
        let mut found: Vec<(u64, PathBuf)> = entries
            .filter_map(|e| e.ok())
            .filter_map(|e| {
                Some((e.file_name().to_str()?.strip_prefix("step-")?.parse().ok()?, e.path()))
            })
            .filter(|(_, p): &(u64, PathBuf)| p.join("state.json").is_file())
            .collect();
        found.sort();
        found
    }

    /// The newest complete checkpoint.
    pub fn latest(&self) -> Option<(u64, PathBuf)> {
        self.complete().pop()
    }

    /// Saves `model` as the checkpoint of `step` and drops all but the newest ones.
    pub fn write(&self, model: &mut dyn Checkpoint, step: u64) -> Result<(), Error> {
        let staged = Staged::dir(&self.step_dir(step), Existing::Replace)?;
        save(model, staged.path())?;
        write_file(
            &staged.path().join("state.json"),
            serde_json::json!({"step": step}).to_string().as_bytes(),
        )?;
        staged.commit()?;
        let all = self.complete();
        for (_, old) in &all[..all.len().saturating_sub(self.keep)] {
            std::fs::remove_dir_all(old).map_err(|e| Error::io(old, e))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::nn;
    use tch::Device;

    struct Net {
        vs: VarStore,
        opt: Adam,
    }

    impl Checkpoint for Net {
        fn stores(&mut self) -> Vec<(&'static str, &mut VarStore)> {
            vec![("net", &mut self.vs)]
        }
        fn optimizers(&mut self) -> Vec<(&'static str, &mut Adam)> {
            vec![("net", &mut self.opt)]
        }
    }

    fn net(seed: u64) -> Net {
        let _seeded = crate::seeded(seed);
        let vs = VarStore::new(Device::Cpu);
        let _ = nn::linear(vs.root() / "l", 3, 2, Default::default());
        let opt = Adam::new(&vs, 1e-3);
        Net { vs, opt }
    }

    #[test]
    fn the_newest_two_complete_checkpoints_are_kept_and_reload() {
        let run = tempfile::tempdir().unwrap();
        let c = Checkpoints::new(run.path());
        assert!(c.latest().is_none());
        let mut a = net(1);
        for step in [10, 20, 30] {
            c.write(&mut a, step).unwrap();
        }
        // A directory without its state.json (a run killed while writing) does not count.
        std::fs::create_dir_all(run.path().join("checkpoints/step-0000000040")).unwrap();
        let kept: Vec<u64> = c.complete().iter().map(|(s, _)| *s).collect();
        assert_eq!(kept, vec![20, 30]);
        let (step, dir) = c.latest().unwrap();
        assert_eq!(step, 30);
        let mut b = net(2);
        load(&mut b, &dir).unwrap();
        let (va, vb) = (a.vs.variables(), b.vs.variables());
        for (name, t) in va {
            assert!(t.equal(&vb[&name]), "{name} differs after reloading");
        }
    }
}
