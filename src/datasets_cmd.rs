//! `taxel info|stats|query|merge|filter|split`: the dataset commands.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;
use taxel_datasets::merge::MergeOptions;
use taxel_datasets::split::SplitOptions;
use taxel_datasets::Dataset;

use crate::output::Printer;
use crate::progress;

fn open(path: &Path) -> Result<Dataset> {
    Dataset::open(path).with_context(|| format!("opening dataset {}", path.display()))
}

#[derive(Args)]
pub struct InfoArgs {
    /// Dataset directory (LeRobot v3.0 layout).
    pub dataset: PathBuf,
}

pub fn info(args: InfoArgs, out: &Printer) -> Result<()> {
    let ds = open(&args.dataset)?;
    out.print(&ds.summary(), |s| {
        let mut t = format!(
            "{}\n  LeRobot {} dataset, robot {}\n  {} episodes, {} frames at {} fps ({:.1} s), episode length {}..{} (mean {:.1})\n  {} data files, {:.2} MB on disk\n",
            s.path,
            s.codebase_version,
            s.robot_type.as_deref().unwrap_or("unknown"),
            s.episodes,
            s.frames,
            s.fps,
            s.duration_s,
            s.episode_length.min,
            s.episode_length.max,
            s.episode_length.mean,
            s.data_files,
            s.size_bytes as f64 / 1e6
        );
        t += "features:\n";
        for f in &s.features {
            let names = if f.names.is_null() { String::new() } else { format!("  {}", f.names) };
            t += &format!("  {:<28} {:<8} {:?}{names}\n", f.name, format!("{:?}", f.dtype).to_lowercase(), f.shape);
        }
        t += &format!("tasks ({}):\n", s.tasks.len());
        for (i, task) in s.tasks.iter().enumerate() {
            t += &format!("  {i}: {task}\n");
        }
        if !s.sources.is_empty() {
            t += &format!("sources: {}\n", s.sources.join(", "));
        }
        t.trim_end().to_owned()
    })
}

#[derive(Args)]
pub struct StatsArgs {
    pub dataset: PathBuf,
    /// Only these features (comma-separated).
    #[arg(long, value_delimiter = ',')]
    pub features: Vec<String>,
    /// Compute the statistics again from the data instead of reading meta/stats.json.
    #[arg(long)]
    pub recompute: bool,
    /// With --recompute: replace meta/stats.json with the new statistics.
    #[arg(long, requires = "recompute")]
    pub write: bool,
}

pub fn stats(args: StatsArgs, out: &Printer) -> Result<()> {
    let ds = open(&args.dataset)?;
    let all = if args.recompute {
        let fresh = ds.recompute_stats()?;
        if args.write {
            ds.save_stats(&fresh)?;
        }
        fresh.finish()
    } else {
        ds.stats()?
    };
    let stats: Vec<_> = all
        .into_iter()
        .filter(|(n, _)| args.features.is_empty() || args.features.contains(n))
        .collect();
    let json: serde_json::Map<String, serde_json::Value> = stats
        .iter()
        .map(|(n, s)| {
            (n.clone(), s.to_json(ds.info.features[n].dtype == taxel_datasets::Dtype::Image))
        })
        .collect();
    out.print(&json, |_| {
        let mut t = format!(
            "{:<32} {:>10} {:>12} {:>12} {:>12} {:>12} {:>12}\n",
            "feature[dim]", "count", "min", "max", "mean", "std", "median"
        );
        for (name, s) in &stats {
            for d in 0..s.mean.len() {
                let label = if s.mean.len() == 1 { name.clone() } else { format!("{name}[{d}]") };
                t += &format!(
                    "{label:<32} {:>10} {:>12.5} {:>12.5} {:>12.5} {:>12.5} {:>12.5}\n",
                    s.count,
                    s.min[d],
                    s.max[d],
                    s.mean[d],
                    s.std[d],
                    s.quantiles[2].get(d).copied().unwrap_or(f64::NAN)
                );
            }
        }
        t.trim_end().to_owned()
    })
}

#[derive(Args)]
pub struct QueryArgs {
    pub dataset: PathBuf,
    /// SQL over the tables `frames`, `episodes` and `tasks`; quote dotted names: "next.reward".
    #[arg(long)]
    pub sql: String,
    /// Write the result to FILE.parquet or FILE.csv instead of printing it.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub fn query(args: QueryArgs, out: &Printer) -> Result<()> {
    let ds = open(&args.dataset)?;
    let mut df = taxel_datasets::query::query(&ds, &args.sql)
        .with_context(|| format!("running {:?}", args.sql))?;
    if let Some(path) = &args.out {
        taxel_datasets::query::write_table(&mut df, path)?;
        return out.print(
            &serde_json::json!({"out": path, "rows": df.height(), "columns": df.width()}),
            |_| {
                format!("wrote {} rows x {} columns to {}", df.height(), df.width(), path.display())
            },
        );
    }
    if out.json() {
        out.text(&taxel_datasets::query::to_json(&mut df)?);
        return Ok(());
    }
    out.text(&df.to_string());
    Ok(())
}

#[derive(Args)]
pub struct MergeArgs {
    /// Datasets to merge, in order (named by their directory unless --tag names them).
    pub inputs: Vec<PathBuf>,
    #[arg(long)]
    pub out: PathBuf,
    /// Name a source: NAME=PATH (the PATH joins the inputs if it is not among them).
    #[arg(long = "tag", value_name = "NAME=PATH")]
    pub tags: Vec<String>,
    /// Shares of the output frames per source: NAME=P,NAME=P (summing to 1).
    #[arg(long, value_delimiter = ',', value_name = "NAME=P")]
    pub mix: Vec<String>,
    /// Output frames wanted with --mix (default: as many as the smallest share allows).
    #[arg(long)]
    pub frames: Option<u64>,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

pub fn merge(args: MergeArgs, out: &Printer) -> Result<()> {
    let sources = taxel_datasets::merge::sources(&args.inputs, &args.tags)?;
    let mix = taxel_datasets::merge::parse_mix(&args.mix)?;
    let options = MergeOptions { mix, frames: args.frames, seed: args.seed };
    let bar = progress::bar(0, "merging episodes", false);
    let report =
        taxel_datasets::merge::merge(&sources, &args.out, &options, &mut |done, total| {
            bar.set_length(total);
            bar.set_position(done);
        })?;
    bar.finish_and_clear();
    out.print(&report, |r| {
        let mut t = format!(
            "wrote {}: {} episodes, {} frames, {} tasks\n",
            r.written.path.display(),
            r.written.episodes,
            r.written.frames,
            r.written.tasks
        );
        for s in &r.sources {
            let share = 100.0 * s.frames as f64 / r.written.frames.max(1) as f64;
            t += &format!(
                "  {:<16} {:>6} of {:>6} episodes, {:>8} frames ({share:.1} %)  {}\n",
                s.tag, s.episodes, s.episodes_available, s.frames, s.path
            );
        }
        t.trim_end().to_owned()
    })
}

#[derive(Args)]
pub struct FilterArgs {
    pub dataset: PathBuf,
    /// SQL predicate over frame columns (plus `task` and, after a merge, `source`).
    #[arg(long = "where")]
    pub predicate: String,
    /// Keep only the matching frames instead of whole episodes with any match.
    #[arg(long)]
    pub frames: bool,
    #[arg(long)]
    pub out: PathBuf,
}

pub fn filter(args: FilterArgs, out: &Printer) -> Result<()> {
    let ds = open(&args.dataset)?;
    let bar = progress::bar(ds.info.total_episodes, "filtering episodes", false);
    let report = taxel_datasets::filter::filter(
        &ds,
        &args.predicate,
        args.frames,
        &args.out,
        &mut |done, _| bar.set_position(done),
    )?;
    bar.finish_and_clear();
    out.print(&report, |r| {
        format!(
            "wrote {}: kept {} of {} episodes, {} of {} frames",
            r.written.path.display(),
            r.written.episodes,
            r.episodes_in,
            r.written.frames,
            r.frames_in
        )
    })
}

#[derive(Args)]
pub struct SplitArgs {
    pub dataset: PathBuf,
    #[arg(long, default_value_t = 5)]
    pub folds: usize,
    /// Balance the folds on this per-episode label (a scalar frame column, `task` or `source`).
    #[arg(long)]
    pub stratify: Option<String>,
    /// Keep each value of this column inside one fold (e.g. the object, for unseen-object tests).
    #[arg(long)]
    pub group: Option<String>,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

pub fn split(args: SplitArgs, out: &Printer) -> Result<()> {
    let ds = open(&args.dataset)?;
    let options = SplitOptions {
        folds: args.folds,
        stratify: args.stratify.clone(),
        group: args.group.clone(),
        seed: args.seed,
    };
    let split = taxel_datasets::split::kfold(&ds, &options)?;
    taxel_datasets::split::save_kfold(&ds, &split)?;
    let labels = match &args.stratify {
        Some(c) => Some(taxel_datasets::split::episode_values(&ds, c)?),
        None => None,
    };
    out.print(&split, |s| {
        let mut t = format!(
            "{} folds over {} episodes, saved in {}/meta/taxel.json\n",
            s.folds,
            s.assignment.len(),
            ds.root.display()
        );
        for k in 0..s.folds {
            let (test, _) = s.test_train(k);
            let frames: u64 = test.iter().map(|&e| ds.episodes[e as usize].length).sum();
            t += &format!("  fold {k}: {:>5} episodes, {:>8} frames", test.len(), frames);
            if let Some(labels) = &labels {
                let mut counts = std::collections::BTreeMap::<&str, usize>::new();
                for &e in &test {
                    *counts.entry(labels[e as usize].as_str()).or_default() += 1;
                }
                t += &format!(
                    "  {}",
                    counts.iter().map(|(l, c)| format!("{l}: {c}")).collect::<Vec<_>>().join(", ")
                );
            }
            t += "\n";
        }
        t.trim_end().to_owned()
    })
}
