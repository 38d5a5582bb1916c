//! `taxel features ae ...`: seed 001's autoencoder (taxel-encoders).

use anyhow::{Context, Result};
use taxel::features_cmd::AeCommand;
use taxel::output::Printer;
use taxel_datasets::Dataset;
use taxel_encoders::{encode_dataset, report, train_on_dataset, AeConfig, Autoencoder};

fn open(path: &std::path::Path) -> Result<Dataset> {
    Dataset::open(path).with_context(|| format!("opening dataset {}", path.display()))
}

pub fn run(command: AeCommand, out: &Printer) -> Result<()> {
    match command {
        AeCommand::Train(a) => {
            let ds = open(&a.dataset)?;
            let config = AeConfig {
                hidden: a.hidden,
                latent: a.latent,
                max_epochs: a.epochs,
                seed: a.seed,
                ..Default::default()
            };
            let device: taxel_torch::DeviceChoice = a.device.parse()?;
            let ae = train_on_dataset(&ds, &a.input, config, device.resolve()?, &a.out)?;
            out.print(&ae.meta, |m| {
                let r = m.record.as_ref().expect("trained");
                format!(
                    "trained {} → {} → {} on {} ({} train / {} test samples), best epoch {} of {}\n  R² (eq. 14, mean over samples): train {:.4}, test {:.4}; test MSE {:.6}\n  saved {}/ae.safetensors and ae.json",
                    m.inputs, m.config.hidden, m.config.latent, m.input, r.train_samples, r.test_samples, r.best_epoch, r.epochs, r.r2_train, r.r2_test, r.test_loss, a.out.display()
                )
            })
        }
        AeCommand::Encode(a) => {
            let ae = Autoencoder::load(&a.ae, tch::Device::Cpu)?;
            let ds = open(&a.dataset)?;
            let written = encode_dataset(&ae, &ds, &a.out)?;
            out.print(&written, |w| {
                format!(
                    "wrote {}: {} frames with observation.latent ({} values)",
                    w.path.display(),
                    w.frames,
                    ae.meta.config.latent
                )
            })
        }
        AeCommand::Report(a) => {
            let ae = Autoencoder::load(&a.ae, tch::Device::Cpu)?;
            let ds = open(&a.dataset)?;
            let r = report(&ae, &ds, a.png.as_deref(), &a.label)?;
            out.print(&r, |r| {
                let mut t = format!(
                    "{} frames of {}: R² (eq. 14, mean over samples) {:.4}\nper channel:\n",
                    r.frames, r.input, r.r2
                );
                for (i, c) in r.r2_per_channel.iter().enumerate() {
                    t += &format!("  [{i:>2}] {c:.4}\n");
                }
                if let Some(png) = &r.png {
                    t += &format!(
                        "latent space (PCA) in {}, coloured by {}:\n",
                        png.display(),
                        a.label
                    );
                    for (l, c) in &r.legend {
                        t += &format!("  #{:02x}{:02x}{:02x} {l}\n", c[0], c[1], c[2]);
                    }
                }
                t.trim_end().to_owned()
            })
        }
    }
}
