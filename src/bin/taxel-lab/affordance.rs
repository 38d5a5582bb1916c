//! `taxel affordance ...` (seed 003's visuo-tactile affordances) and `taxel auroc`.

use anyhow::{Context, Result};
use taxel_affordance::cv::{cross_validate, CvOptions, Predictor, Protocol};
use taxel_affordance::exploration::ActionType;
use taxel_affordance::import::import;
use taxel_affordance::nets::Model;
use taxel_affordance::search::{search, SearchOptions};
use taxel_affordance::synth::{synth, SynthOptions};
use taxel_affordance::table::auroc_of_table;
use taxel_affordance::train::TrainOptions;
use taxel_datasets::Dataset;
use taxel_torch::DeviceChoice;

use taxel::lab_args::{AffordanceCommand, AurocArgs, NetworkArgs};
use taxel::output::Printer;
use taxel::progress::bar;

fn train_options(network: &NetworkArgs, seed: u64) -> TrainOptions {
    TrainOptions {
        epochs: network.epochs,
        width: network.width,
        lr: network.lr,
        attention_weight: network.attention_weight,
        flips: network.flips,
        seed,
        ..Default::default()
    }
}

fn model(name: &str) -> Result<Model> {
    Model::parse(name)
        .ok_or_else(|| taxel_affordance::Error::UnknownModel { name: name.to_owned() }.into())
}

fn predictor(name: &str) -> Result<Predictor> {
    Predictor::parse(name)
        .ok_or_else(|| taxel_affordance::Error::UnknownModel { name: name.to_owned() }.into())
}

fn open(path: &std::path::Path) -> Result<Dataset> {
    Dataset::open(path).with_context(|| format!("opening dataset {}", path.display()))
}

pub fn run(command: AffordanceCommand, out: &Printer) -> Result<()> {
    match command {
        AffordanceCommand::Synth(a) => {
            let opts =
                SynthOptions { objects: a.objects, explorations: a.explorations, seed: a.seed };
            let s =
                synth(&a.out, &opts).with_context(|| format!("generating {}", a.out.display()))?;
            out.print(&s, |s| {
                let mut t = format!(
                    "wrote {}: {} episodes (objects × 3 mass configurations), {} explorations\n",
                    s.written.path.display(),
                    s.written.episodes,
                    s.written.frames
                );
                for (action, tried, succeeded) in &s.base_rates {
                    t += &format!(
                        "  {action:<15} {succeeded:>5} of {tried:>5} succeeded ({:.1} %)\n",
                        100.0 * *succeeded as f64 / (*tried).max(1) as f64
                    );
                }
                t.trim_end().to_owned()
            })
        }
        AffordanceCommand::Import(a) => {
            let i =
                import(&a.dir, &a.out).with_context(|| format!("importing {}", a.dir.display()))?;
            out.print(&i, |i| {
                format!(
                    "wrote {}: {} trials as {} episodes, {} frames; ground-truth regions: {}",
                    i.written.path.display(),
                    i.trials,
                    i.episodes,
                    i.written.frames,
                    if i.with_regions { "yes" } else { "no (AUROC at the executed points only)" }
                )
            })
        }
        AffordanceCommand::Cv(a) => {
            let ds = open(&a.dataset)?;
            let opts = CvOptions {
                models: a.models.iter().map(|m| predictor(m)).collect::<Result<_>>()?,
                explorations: a.explorations.clone(),
                folds: a.folds,
                protocol: a.protocol.parse::<Protocol>()?,
                seed: a.seed,
                train: train_options(&a.network, a.seed),
            };
            let device = a.network.device.parse::<DeviceChoice>()?.resolve()?;
            let pb = bar((opts.folds * opts.models.len()) as u64, "cross-validating", false);
            let report = cross_validate(&ds, &opts, &a.out, device, &mut |done, _, what| {
                pb.set_position(done as u64);
                pb.set_message(what.to_owned());
            })
            .with_context(|| format!("cross-validating on {}", a.dataset.display()))?;
            pb.finish_and_clear();
            for thin in &report.thin_folds {
                tracing::warn!("a thin fold: {thin}");
            }
            out.print(&report, |r| {
                format!(
                    "{}\nfolds, models, ROC curves and maps in {}",
                    r.markdown.trim_end(),
                    r.run.display()
                )
            })
        }
        AffordanceCommand::Search(a) => {
            let ds = open(&a.dataset)?;
            let affordance = ActionType::parse(&a.affordance).ok_or_else(|| {
                anyhow::anyhow!(
                    "no affordance {:?} (grasp, push_translate, push_cw, push_ccw)",
                    a.affordance
                )
            })?;
            let opts = SearchOptions {
                model: model(&a.model)?,
                affordance,
                explorations: a.explorations,
                budget: a.budget,
                logged_steps: a.logged_steps,
                train_steps: a.steps,
                seed: a.seed,
                network: train_options(&a.network, a.seed),
            };
            let device = a.network.device.parse::<DeviceChoice>()?.resolve()?;
            let pb = bar(4, "searching", false);
            let report = search(&ds, &opts, &a.out, device, &mut |what| {
                pb.inc(1);
                pb.set_message(what.to_owned());
            })
            .with_context(|| format!("the search on {}", a.dataset.display()))?;
            pb.finish_and_clear();
            out.print(&report, |r| {
                format!(
                    "{}\nthe affordance network, logged searches, DQN run and report in {}",
                    r.markdown.trim_end(),
                    r.run.display()
                )
            })
        }
    }
}

pub fn auroc(a: AurocArgs, out: &Printer) -> Result<()> {
    let r = auroc_of_table(&a.input, &a.score, &a.label)?;
    out.print(&r, |r| {
        format!(
            "AUROC {:.6} ({} positives, {} negatives; {} ROC points)",
            r.auroc,
            r.positives,
            r.negatives,
            r.roc.fpr.len()
        )
    })
}

#[cfg(test)]
mod tests {
    use clap::Parser;
    use taxel::cli::{Cli, Command};
    use taxel::lab_args::AffordanceCommand;

    use super::*;

    fn parse(args: &[&str]) -> AffordanceCommand {
        match Cli::parse_from([&["taxel", "affordance"], args].concat()).command {
            Command::Affordance(c) => c,
            _ => unreachable!("an affordance command"),
        }
    }

    /// The arguments' defaults are written out (the CLI's half without libtorch cannot call the
    /// library's `Default`s); they must stay the library's.
    #[test]
    fn the_defaults_are_the_librarys() {
        let AffordanceCommand::Synth(s) = parse(&["synth", "--out", "x"]) else { unreachable!() };
        let d = SynthOptions::default();
        assert_eq!((s.objects, s.explorations), (d.objects, d.explorations));
        let AffordanceCommand::Search(s) = parse(&["search", "--dataset", "d", "--out", "x"])
        else {
            unreachable!()
        };
        let d = SearchOptions::default();
        assert_eq!(
            (s.explorations, s.budget, s.logged_steps, s.steps),
            (d.explorations, d.budget, d.logged_steps, d.train_steps)
        );
        let (n, t) = (train_options(&s.network, 0), TrainOptions::default());
        assert_eq!(
            (n.epochs, n.width, n.attention_weight, n.lr),
            (t.epochs, t.width, t.attention_weight, t.lr)
        );
    }
}
