//! A run's learning curves as pictures that say what they show: the metric and the run in the
//! title, the step on the x axis, the metric's name (and unit) on the y axis.

use std::path::Path;

use taxel_plot::{Chart, Mark};

/// What a run's curves are of, for their titles and x axes.
pub struct CurveLabels<'a> {
    /// The learner, its data and the run: "SAC on retrieval-seen.parquet (run sac-0)".
    pub subject: &'a str,
    /// What one step of the metrics log counts: "gradient step", "epoch".
    pub step: &'a str,
}

/// The last part of a path (a run folder, a dataset), as titles name it.
pub fn name_of(path: &Path) -> String {
    path.file_name().unwrap_or(path.as_os_str()).to_string_lossy().into_owned()
}

/// A metric's name as a reader says it, with its unit where it has one.
pub fn metric_label(name: &str) -> String {
    match name {
        "alpha" => "entropy temperature α".into(),
        "mean_q" => "mean Q value".into(),
        "mean_v" => "mean state value V".into(),
        "td_error" => "TD error".into(),
        "cql_penalty" => "CQL penalty".into(),
        "entropy" => "policy entropy (nats)".into(),
        "examples_per_s" => "training examples per second".into(),
        "steps" => "gradient steps so far".into(),
        "env_step" => "environment steps so far".into(),
        other => other.replace('_', " "),
    }
}

/// The picture of one metric's curve.
pub fn curve(metric: &str, points: Vec<(f64, f64)>, labels: &CurveLabels) -> Chart {
    let label = metric_label(metric);
    let mut title = label.clone();
    if let Some(first) = title.get_mut(..1) {
        first.make_ascii_uppercase();
    }
    Chart::new(format!("{title} of {}", labels.subject), labels.step, label).series(
        None,
        Mark::Line,
        points,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_curve_names_its_metric_run_and_step() {
        let labels = CurveLabels { subject: "SAC on pendulum (run sac-0)", step: "gradient step" };
        let chart = curve("alpha", vec![(0.0, 1.0), (5000.0, 0.1)], &labels);
        let expected = [
            "Entropy temperature α of SAC on pendulum (run sac-0)",
            "gradient step",
            "entropy temperature α",
            "5000",
        ];
        assert_eq!(taxel_plot::missing_words(&chart, &expected).unwrap(), Vec::<String>::new());
        assert_eq!(metric_label("critic_loss"), "critic loss");
    }
}
