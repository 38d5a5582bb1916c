//! `taxel affordance cv`: five-fold cross-validation of the affordance networks as seed 003
//! reports them (Tables I–III): AUROC, mean ± SD over the folds, per model, affordance and
//! number of previous explorations, under two protocols: "seen" (every shape in training, its
//! mass configurations held out: folds stratified by shape) and "unseen" (whole shapes held out:
//! folds grouped by shape). The folds come from `taxel_datasets::split` and are written into the
//! run, so a result can be reproduced and compared.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;
use taxel_datasets::split::{kfold, SplitOptions};
use taxel_datasets::Dataset;
use taxel_offline_rl::seeds::Spread;
use tch::Device;

use crate::auroc::{auroc, roc_curve};
use crate::exploration::{self, ActionType, ObjectEpisode, SIDE};
use crate::nets::Model;
use crate::plots::{self, ModelRoc};
use crate::reference::{Fitted, Reference};
use crate::train::{train, TrainOptions};
use crate::Error;

/// What a cell's maps come from: a network trained on the fold, or a reference fitted to it.
/// Serialised as its name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(untagged)]
pub enum Predictor {
    Network(Model),
    Reference(Reference),
}

impl Predictor {
    pub fn name(self) -> &'static str {
        match self {
            Self::Network(m) => m.name(),
            Self::Reference(r) => r.name(),
        }
    }

    pub fn label(self) -> &'static str {
        match self {
            Self::Network(m) => m.label(),
            Self::Reference(r) => r.label(),
        }
    }

    /// A network's name (`tagn`, `agn`, `dap`) or a reference's (`knn-vision`, `knn-touch`).
    pub fn parse(s: &str) -> Option<Self> {
        Model::parse(s).map(Self::Network).or_else(|| Reference::parse(s).map(Self::Reference))
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Protocol {
    Seen,
    Unseen,
}

impl Protocol {
    pub fn name(self) -> &'static str {
        match self {
            Self::Seen => "seen",
            Self::Unseen => "unseen",
        }
    }
}

impl std::str::FromStr for Protocol {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self, Error> {
        match s {
            "seen" => Ok(Self::Seen),
            "unseen" => Ok(Self::Unseen),
            other => Err(Error::Protocol { name: other.to_owned() }),
        }
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct CvOptions {
    pub models: Vec<Predictor>,
    /// Numbers of previous explorations to evaluate with.
    pub explorations: Vec<usize>,
    pub folds: usize,
    pub protocol: Protocol,
    pub seed: u64,
    pub train: TrainOptions,
}

/// One cell of the table: a model, an affordance, a number of previous explorations.
#[derive(Clone, Debug, Serialize)]
pub struct Cell {
    pub model: Predictor,
    pub affordance: ActionType,
    pub explorations: usize,
    /// AUROC of the maps' values at the held-out queries' executed points, per fold (none where
    /// the fold's queries of this affordance hold a single class).
    pub per_fold: Vec<Option<f64>>,
    /// The held-out queries of this affordance that succeeded and that failed, per fold.
    pub positives: Vec<usize>,
    pub negatives: Vec<usize>,
    pub mean: Option<f64>,
    /// The sample standard deviation over the folds that have a value (n − 1 in the denominator).
    pub sd: Option<f64>,
    /// AUROC over every candidate pixel of the held-out queries' ground-truth regions, mean ± SD
    /// over folds (datasets with regions only).
    pub map_mean: Option<f64>,
    pub map_sd: Option<f64>,
}

#[derive(Debug, Serialize)]
pub struct CvReport {
    pub run: PathBuf,
    pub protocol: Protocol,
    pub folds: usize,
    pub seed: u64,
    /// Fold of each episode, by episode index.
    pub assignment: Vec<usize>,
    pub cells: Vec<Cell>,
    /// The folds whose held-out queries of an affordance hold fewer than [`THIN_FOLD`] successes
    /// or failures: a handful of points decide their AUROC (none where a class is missing).
    pub thin_folds: Vec<ThinFold>,
    pub markdown: String,
}

/// Fewer successes or failures than this in a fold's held-out queries of an affordance make the
/// fold thin (its AUROC moves by a tenth or more with one query).
pub const THIN_FOLD: usize = 5;

#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct ThinFold {
    pub affordance: ActionType,
    pub explorations: usize,
    pub fold: usize,
    pub positives: usize,
    pub negatives: usize,
}

impl std::fmt::Display for ThinFold {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} with {} exploration{}, fold {}: {} successes and {} failures held out",
            self.affordance.name(),
            self.explorations,
            if self.explorations == 1 { "" } else { "s" },
            self.fold,
            self.positives,
            self.negatives
        )
    }
}

/// A predictor as one fold made it.
enum FoldFit {
    Network(Box<crate::train::Trained>),
    Reference(Fitted),
}

impl FoldFit {
    fn predict(&self, episodes: &[&ObjectEpisode], n: usize) -> Vec<(usize, usize, Vec<f32>)> {
        match self {
            Self::Network(t) => t.predict(episodes, n),
            Self::Reference(r) => r.predict(episodes, n),
        }
    }
}

/// Mean and sample SD over the folds that have a value (none without one).
fn mean_sd(values: &[f64]) -> (Option<f64>, Option<f64>) {
    if values.is_empty() {
        return (None, None);
    }
    let spread = Spread::of(values);
    (Some(spread.mean), spread.sd)
}

/// Runs the cross-validation into `run`; `progress(done, total, what)` hears of each training.
pub fn cross_validate(
    ds: &Dataset,
    opts: &CvOptions,
    run: &Path,
    device: Device,
    progress: &mut dyn FnMut(usize, usize, &str),
) -> Result<CvReport, Error> {
    opts.train.check()?;
    let episodes = exploration::load(ds)?;
    let split = SplitOptions {
        folds: opts.folds,
        stratify: (opts.protocol == Protocol::Seen).then(|| exploration::SHAPE.to_owned()),
        group: (opts.protocol == Protocol::Unseen).then(|| exploration::SHAPE.to_owned()),
        seed: opts.seed,
    };
    let kf = kfold(ds, &split)?;
    std::fs::create_dir_all(run).map_err(|e| Error::from(taxel_datasets::Error::io(run, e)))?;
    taxel_storage::write_file(
        &run.join("folds.json"),
        serde_json::to_string_pretty(&kf).expect("folds serialise").as_bytes(),
    )?;
    // Per (model, affordance, n): per fold the point AUROC and the map AUROC, and pooled scores.
    type Key = (Predictor, ActionType, usize);
    type CellKey = (usize, usize, usize);
    type FoldAurocs = (Vec<Option<f64>>, Vec<f64>, Vec<(usize, usize)>);
    let mut per_fold: std::collections::BTreeMap<CellKey, FoldAurocs> = Default::default();
    let mut pooled: std::collections::BTreeMap<CellKey, (Vec<f64>, Vec<bool>)> = Default::default();
    let key =
        |(m, a, n): Key| (opts.models.iter().position(|x| *x == m).unwrap_or(0), a.index(), n);
    for fold in 0..opts.folds {
        let (test, training) = kf.test_train(fold);
        let train_eps: Vec<&ObjectEpisode> =
            training.iter().map(|&e| &episodes[e as usize]).collect();
        let test_eps: Vec<&ObjectEpisode> = test.iter().map(|&e| &episodes[e as usize]).collect();
        for (m, &model) in opts.models.iter().enumerate() {
            progress(
                fold * opts.models.len() + m,
                opts.folds * opts.models.len(),
                &format!("fold {} of {}: {}", fold + 1, opts.folds, model.name()),
            );
            let dir = run.join(model.name()).join(format!("fold-{fold}"));
            let fitted = match model {
                Predictor::Network(net) => {
                    let trained = train(
                        &train_eps,
                        net,
                        &TrainOptions { seed: opts.train.seed + fold as u64, ..opts.train.clone() },
                        device,
                        &dir,
                        &mut |_, _| {},
                    )?;
                    trained.export(&dir)?;
                    FoldFit::Network(Box::new(trained))
                }
                Predictor::Reference(r) => FoldFit::Reference(Fitted::fit(&train_eps, r)),
            };
            for &n in &opts.explorations {
                let predictions = fitted.predict(&test_eps, n);
                for a in ActionType::ALL {
                    let (mut scores, mut labels) = (Vec::new(), Vec::new());
                    let (mut map_scores, mut map_labels) = (Vec::new(), Vec::new());
                    for (e, q, maps) in &predictions {
                        let x = &test_eps[*e].explorations[*q];
                        let plane = &maps[a.index() * SIDE * SIDE..(a.index() + 1) * SIDE * SIDE];
                        if x.action == a {
                            scores.push(
                                plane[(x.point[1] as usize).min(SIDE - 1) * SIDE
                                    + (x.point[0] as usize).min(SIDE - 1)]
                                    as f64,
                            );
                            labels.push(x.success);
                        }
                        if let (Some(regions), true) = (&test_eps[*e].regions, x.action == a) {
                            for i in regions.candidates(a) {
                                map_scores.push(plane[i] as f64);
                                map_labels.push(regions.affordances[a.index()][i]);
                            }
                        }
                    }
                    let k = key((model, a, n));
                    let entry = per_fold.entry(k).or_default();
                    entry.0.push(auroc(&scores, &labels).ok());
                    if let Ok(v) = auroc(&map_scores, &map_labels) {
                        entry.1.push(v);
                    }
                    let successes = labels.iter().filter(|&&l| l).count();
                    entry.2.push((successes, labels.len() - successes));
                    let p = pooled.entry(k).or_default();
                    p.0.extend(scores);
                    p.1.extend(labels);
                }
            }
            if let (0, true, FoldFit::Network(trained)) = (fold, model == opts.models[0], &fitted) {
                plots::sample_maps(
                    &test_eps,
                    trained,
                    opts.explorations.iter().copied().max().unwrap_or(1),
                    &run.join("maps"),
                )?;
            }
        }
    }
    let mut cells = Vec::new();
    for &model in &opts.models {
        for a in ActionType::ALL {
            for &n in &opts.explorations {
                let (points, maps, counts) =
                    per_fold.remove(&key((model, a, n))).unwrap_or_default();
                let (mean, sd) = mean_sd(&points.iter().flatten().copied().collect::<Vec<_>>());
                let (map_mean, map_sd) = mean_sd(&maps);
                let (positives, negatives) = counts.into_iter().unzip();
                cells.push(Cell {
                    model,
                    affordance: a,
                    explorations: n,
                    per_fold: points,
                    positives,
                    negatives,
                    mean,
                    sd,
                    map_mean,
                    map_sd,
                });
            }
        }
    }
    let thin_folds = thin_folds(&cells, opts.models[0]);
    let n_max = opts.explorations.iter().copied().max().unwrap_or(1);
    for a in ActionType::ALL {
        let curves: Vec<ModelRoc> = opts
            .models
            .iter()
            .filter_map(|&model| {
                let (scores, labels) = pooled.get(&key((model, a, n_max)))?;
                let roc = roc_curve(scores, labels).ok()?;
                Some(ModelRoc { model, roc, auroc: auroc(scores, labels).ok()? })
            })
            .collect();
        let chart = plots::roc_chart(&curves, a, opts.protocol, n_max, opts.folds);
        let path = run.join("roc").join(format!("{}-n{n_max}.png", a.name()));
        taxel_plot::png(&chart, &path)?;
    }
    let markdown = table(&cells, opts) + &thin_note(&thin_folds);
    taxel_storage::write_file(&run.join("report.md"), markdown.as_bytes())?;
    let report = CvReport {
        run: run.to_owned(),
        protocol: opts.protocol,
        folds: opts.folds,
        seed: opts.seed,
        assignment: kf.assignment.clone(),
        cells,
        thin_folds,
        markdown,
    };
    taxel_storage::write_file(
        &run.join("report.json"),
        serde_json::to_string_pretty(&report).expect("the report serialises").as_bytes(),
    )?;
    Ok(report)
}

/// The thin folds of every affordance that any fold holds: the held-out queries are the same for every model,
/// so `model`'s cells tell them.
fn thin_folds(cells: &[Cell], model: Predictor) -> Vec<ThinFold> {
    let mut thin = Vec::new();
    let tried = |c: &&Cell| c.positives.iter().chain(&c.negatives).any(|&k| k > 0);
    for c in cells.iter().filter(|c| c.model == model).filter(tried) {
        for (fold, (&positives, &negatives)) in c.positives.iter().zip(&c.negatives).enumerate() {
            if positives.min(negatives) < THIN_FOLD {
                let explorations = c.explorations;
                thin.push(ThinFold {
                    affordance: c.affordance,
                    explorations,
                    fold,
                    positives,
                    negatives,
                });
            }
        }
    }
    thin
}

fn thin_note(thin: &[ThinFold]) -> String {
    if thin.is_empty() {
        return String::new();
    }
    let mut t = format!(
        "\nThin folds (fewer than {THIN_FOLD} successes or failures held out, so a handful of \
         points decide their AUROC; \"–\" where a class is missing):\n"
    );
    for f in thin {
        let _ = writeln!(t, "- {f}");
    }
    t
}

/// A table like seed 003's: a row per model and affordance, a column per number of explorations.
fn table(cells: &[Cell], opts: &CvOptions) -> String {
    let mut t = format!("AUROC, mean ± SD over {} folds (sample SD), {:?} protocol; the map AUROC over the ground-truth regions in brackets\n\n", opts.folds, opts.protocol);
    t += "| model | affordance |";
    for n in &opts.explorations {
        let _ = write!(t, " {n} exploration{} |", if *n == 1 { "" } else { "s" });
    }
    t += "\n|---|---|";
    t += &"---|".repeat(opts.explorations.len());
    t += "\n";
    let fmt = |m: Option<f64>, s: Option<f64>| match (m, s) {
        (Some(m), Some(s)) => format!("{m:.3} ± {s:.3}"),
        (Some(m), None) => format!("{m:.3}"),
        _ => "–".to_owned(),
    };
    for &model in &opts.models {
        for a in ActionType::ALL {
            let _ = write!(t, "| {} | {} |", model.name(), a.name());
            for &n in &opts.explorations {
                if let Some(c) = cells
                    .iter()
                    .find(|c| c.model == model && c.affordance == a && c.explorations == n)
                {
                    let _ = write!(t, " {} [{}] |", fmt(c.mean, c.sd), fmt(c.map_mean, c.map_sd));
                }
            }
            t += "\n";
        }
    }
    t
}
