//! Curves and points on two numeric axes: learning curves, ROC curves, latent scatters.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::header::{self, Swatch};
use crate::output::Figure;
use crate::style;
use crate::ticks;

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mark {
    Line,
    /// A grey dashed line: a reference such as chance, not a result.
    Reference,
    Dots,
}

struct Series {
    name: Option<String>,
    mark: Mark,
    points: Vec<(f64, f64)>,
}

/// A titled chart on two named axes; a legend appears as soon as a series has a name.
pub struct Chart {
    title: String,
    x_axis: String,
    y_axis: String,
    x_range: Option<(f64, f64)>,
    y_range: Option<(f64, f64)>,
    size: (u32, u32),
    series: Vec<Series>,
}

impl Chart {
    /// `title` says what and of what; the axis names carry their units ("success rate (%)").
    pub fn new(
        title: impl Into<String>,
        x_axis: impl Into<String>,
        y_axis: impl Into<String>,
    ) -> Self {
        Self {
            title: title.into(),
            x_axis: x_axis.into(),
            y_axis: y_axis.into(),
            x_range: None,
            y_range: None,
            size: (800, 480),
            series: Vec::new(),
        }
    }

    /// The series' points (non-finite ones dropped), in the next colour; named ones are listed in
    /// the legend.
    pub fn series(mut self, name: Option<&str>, mark: Mark, points: Vec<(f64, f64)>) -> Self {
        let points = points.into_iter().filter(|p| p.0.is_finite() && p.1.is_finite()).collect();
        self.series.push(Series { name: name.map(str::to_owned), mark, points });
        self
    }

    pub fn x_range(mut self, lo: f64, hi: f64) -> Self {
        self.x_range = Some((lo, hi));
        self
    }

    pub fn y_range(mut self, lo: f64, hi: f64) -> Self {
        self.y_range = Some((lo, hi));
        self
    }

    pub fn size(mut self, width: u32, height: u32) -> Self {
        self.size = (width, height);
        self
    }

    fn range(&self, fixed: Option<(f64, f64)>, axis: fn(&(f64, f64)) -> f64) -> (f64, f64) {
        fixed.unwrap_or_else(|| {
            ticks::padded(self.series.iter().flat_map(|s| s.points.iter().map(axis)))
        })
    }
}

impl Figure for Chart {
    fn size(&self) -> (u32, u32) {
        self.size
    }

    fn title(&self) -> &str {
        &self.title
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        let (x0, x1) = self.range(self.x_range, |p| p.0);
        let (y0, y1) = self.range(self.y_range, |p| p.1);
        let mut colours = 0;
        let drawn: Vec<(&Series, RGBColor)> = self
            .series
            .iter()
            .map(|s| {
                if s.mark == Mark::Reference {
                    (s, style::GREY)
                } else {
                    colours += 1;
                    (s, style::colour(colours - 1))
                }
            })
            .collect();
        let legend: Vec<(String, Swatch)> = drawn
            .iter()
            .filter_map(|(s, c)| {
                let swatch = match s.mark {
                    Mark::Line => Swatch::Line(*c),
                    Mark::Reference => Swatch::Dashed(*c),
                    Mark::Dots => Swatch::Dot(*c),
                };
                Some((s.name.clone()?, swatch))
            })
            .collect();
        let area = header::draw(root, &self.title, &legend)?;
        let mut chart = ChartBuilder::on(&area)
            .margin(14)
            .x_label_area_size(58)
            .y_label_area_size(84)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        let (x_span, y_span) = (x1 - x0, y1 - y0);
        style::axes(&mut chart.configure_mesh())
            .x_desc(&self.x_axis)
            .y_desc(&self.y_axis)
            .x_labels(6)
            .y_labels(6)
            .x_label_formatter(&|v| ticks::label(*v, x_span))
            .y_label_formatter(&|v| ticks::label(*v, y_span))
            .draw()?;

        for (s, colour) in drawn {
            let line = colour.stroke_width(2);
            match s.mark {
                Mark::Line => chart.draw_series(LineSeries::new(s.points.iter().copied(), line))?,
                Mark::Reference => chart.draw_series(DashedLineSeries::new(
                    s.points.iter().copied(),
                    8,
                    6,
                    line,
                ))?,
                Mark::Dots => chart
                    .draw_series(s.points.iter().map(|p| Circle::new(*p, 3, colour.filled())))?,
            };
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_learning_curve_has_its_title_axis_names_and_tick_values() {
        let points = (0..=30).map(|i| (i as f64 * 1000.0, 1.0 / (1.0 + i as f64))).collect();
        let chart = Chart::new("Critic loss, run sac-0", "gradient step", "critic loss").series(
            None,
            Mark::Line,
            points,
        );
        let expected = ["Critic loss, run sac-0", "gradient step", "critic loss", "10000", "20000"];
        assert_eq!(crate::missing_words(&chart, &expected).unwrap(), Vec::<String>::new());
        // One series: no legend, so nothing but those words and tick values.
        let words = crate::svg_words(&crate::svg(&chart).unwrap());
        assert!(words.iter().all(|w| expected.contains(&w.as_str()) || w.parse::<f64>().is_ok()));
    }

    #[test]
    fn named_series_make_a_legend() {
        let chart = Chart::new("ROC, grasp", "false-positive rate", "true-positive rate")
            .x_range(0.0, 1.0)
            .y_range(0.0, 1.0)
            .series(Some("chance"), Mark::Reference, vec![(0.0, 0.0), (1.0, 1.0)])
            .series(Some("tAGN (AUROC 0.81)"), Mark::Line, vec![(0.0, 0.0), (0.2, 0.7), (1.0, 1.0)])
            .series(Some("DAP (AUROC 0.55)"), Mark::Dots, vec![(0.5, 0.5)]);
        let expected = ["chance", "tAGN (AUROC 0.81)", "DAP (AUROC 0.55)", "0.2", "1"];
        assert_eq!(crate::missing_words(&chart, &expected).unwrap(), Vec::<String>::new());
    }

    #[test]
    fn flat_empty_and_non_finite_series_still_draw() {
        let chart = Chart::new("alpha", "gradient step", "alpha")
            .series(None, Mark::Line, vec![(0.0, 0.2), (1.0, 0.2), (2.0, f64::NAN)])
            .series(None, Mark::Dots, vec![]);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("plots/alpha.png");
        crate::png(&chart, &path).unwrap();
        let decoder =
            png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&path).unwrap()));
        let info = decoder.read_info().unwrap().info().clone();
        assert_eq!((info.width, info.height), (800, 480));
    }
}
