//! The run folder every learner writes: `config.toml` (everything needed to run it again),
//! `metrics.csv` (one row every few steps), `checkpoints/`, and `plots/<metric>.png`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;
use serde::Serialize;
use taxel_storage::write_file;

use crate::checkpoint::Checkpoints;
use crate::curves::{curve, CurveLabels};
use crate::Error;

pub struct RunDir {
    root: PathBuf,
}

/// A metrics row: the step and each metric's value.
pub type MetricRow = (u64, Vec<(String, f64)>);

impl RunDir {
    pub fn new(root: &Path) -> Self {
        Self { root: root.to_owned() }
    }

    pub fn root(&self) -> &Path {
        &self.root
    }

    /// Whether the folder holds anything (a new run must not overwrite an old one).
    pub fn has_files(&self) -> Result<bool, Error> {
        if !self.root.exists() {
            return Ok(false);
        }
        Ok(std::fs::read_dir(&self.root).map_err(|e| Error::io(&self.root, e))?.next().is_some())
    }

    pub fn create(&self) -> Result<(), Error> {
        std::fs::create_dir_all(&self.root).map_err(|e| Error::io(&self.root, e))
    }

    pub fn config_path(&self) -> PathBuf {
        self.root.join("config.toml")
    }

    pub fn write_config<T: Serialize>(&self, config: &T) -> Result<(), Error> {
        let text = toml::to_string_pretty(config).expect("run configs are plain TOML tables");
        write_file(&self.config_path(), text.as_bytes())?;
        Ok(())
    }

    pub fn read_config<T: DeserializeOwned>(&self) -> Result<T, Error> {
        read_toml(&self.config_path())
    }

    /// `name` (e.g. `offline_eval.json`) as pretty JSON.
    pub fn write_json<T: Serialize>(&self, name: &str, value: &T) -> Result<(), Error> {
        let text = serde_json::to_string_pretty(value).expect("run records serialise");
        write_file(&self.root.join(name), text.as_bytes())?;
        Ok(())
    }

    pub fn checkpoints(&self) -> Checkpoints {
        Checkpoints::new(&self.root)
    }

    pub fn metrics_path(&self) -> PathBuf {
        self.root.join("metrics.csv")
    }

    /// The run's metrics log, keeping the rows up to `through` (a resumed run drops what came
    /// after its checkpoint).
    pub fn metrics(&self, through: u64) -> Result<MetricsLog, Error> {
        let path = self.metrics_path();
        let mut rows = read_metrics(&path)?;
        rows.retain(|(s, _)| *s <= through);
        let header = rows
            .first()
            .map(|(_, first)| first.iter().map(|(n, _)| n.clone()).collect())
            .unwrap_or_default();
        Ok(MetricsLog { path, header, rows })
    }

    /// `plots/<metric>.png` for every metric of `metrics.csv`, titled with `labels`.
    pub fn plot_curves(&self, labels: &CurveLabels) -> Result<(), Error> {
        let rows = read_metrics(&self.metrics_path())?;
        let Some((_, first)) = rows.first() else { return Ok(()) };
        let dir = self.root.join("plots");
        std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
        for (name, _) in first {
            let points: Vec<(f64, f64)> = rows
                .iter()
                .filter_map(|(s, v)| {
                    v.iter().find(|(n, _)| n == name).map(|(_, y)| (*s as f64, *y))
                })
                .filter(|p| p.1.is_finite())
                .collect();
            taxel_plot::png(&curve(name, points, labels), &dir.join(format!("{name}.png")))?;
        }
        Ok(())
    }
}

/// A TOML file as `T`.
pub fn read_toml<T: DeserializeOwned>(path: &Path) -> Result<T, Error> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    toml::from_str(&text).map_err(|source| Error::Config { path: path.to_owned(), source })
}

/// `metrics.csv`: `step,<metric>,...`; the columns are those of the first row.
pub struct MetricsLog {
    path: PathBuf,
    header: Vec<String>,
    rows: Vec<MetricRow>,
}

impl MetricsLog {
    /// Adds a row and rewrites the file (staged, so a reader never sees half a file).
    pub fn push(&mut self, step: u64, metrics: &[(&str, f64)]) -> Result<(), Error> {
        if self.header.is_empty() {
            self.header = metrics.iter().map(|(n, _)| n.to_string()).collect();
        }
        self.rows.push((step, metrics.iter().map(|(n, v)| (n.to_string(), *v)).collect()));
        let mut text = format!("step,{}\n", self.header.join(","));
        for (step, values) in &self.rows {
            let cells: Vec<String> = self
                .header
                .iter()
                .map(|h| {
                    values
                        .iter()
                        .find(|(n, _)| n == h)
                        .map_or(String::new(), |(_, v)| format!("{v}"))
                })
                .collect();
            let _ = writeln!(text, "{step},{}", cells.join(","));
        }
        write_file(&self.path, text.as_bytes())?;
        Ok(())
    }
}

/// The rows of a `metrics.csv` (none when the file does not exist).
pub fn read_metrics(path: &Path) -> Result<Vec<MetricRow>, Error> {
    let Ok(text) = std::fs::read_to_string(path) else { return Ok(Vec::new()) };
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().map(|h| h.split(',').collect()).unwrap_or_default();
    let mut rows = Vec::new();
    for (i, line) in lines.enumerate() {
        let cells: Vec<&str> = line.split(',').collect();
        let bad = || Error::Metrics { path: path.to_owned(), line: i + 2, text: line.to_owned() };
        let step = cells.first().and_then(|c| c.parse().ok()).ok_or_else(bad)?;
        let values = header
            .iter()
            .skip(1)
            .zip(cells.iter().skip(1))
            .map(|(h, c)| Ok((h.to_string(), c.parse::<f64>().map_err(|_| bad())?)))
            .collect::<Result<_, Error>>()?;
        rows.push((step, values));
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metrics_round_trip_and_resume_drops_later_rows() {
        let dir = tempfile::tempdir().unwrap();
        let run = RunDir::new(dir.path());
        let mut log = run.metrics(0).unwrap();
        log.push(10, &[("loss", 1.5), ("q", -2.0)]).unwrap();
        log.push(20, &[("loss", 0.5), ("q", -1.0)]).unwrap();
        log.push(30, &[("loss", 0.25), ("q", 0.0)]).unwrap();
        assert_eq!(
            std::fs::read_to_string(run.metrics_path()).unwrap(),
            "step,loss,q\n10,1.5,-2\n20,0.5,-1\n30,0.25,0\n"
        );
        let mut resumed = run.metrics(20).unwrap();
        resumed.push(30, &[("loss", 0.3), ("q", 0.1)]).unwrap();
        let rows = read_metrics(&run.metrics_path()).unwrap();
        assert_eq!(rows.iter().map(|r| r.0).collect::<Vec<_>>(), vec![10, 20, 30]);
        assert_eq!(rows[2].1[0], ("loss".to_owned(), 0.3));
        run.plot_curves(&CurveLabels { subject: "a test run", step: "gradient step" }).unwrap();
        assert!(
            dir.path().join("plots/loss.png").is_file() && dir.path().join("plots/q.png").is_file()
        );
        std::fs::write(run.metrics_path(), "step,loss\n10,x\n").unwrap();
        assert!(matches!(read_metrics(&run.metrics_path()), Err(Error::Metrics { line: 2, .. })));
    }
}
