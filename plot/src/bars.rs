//! Grouped bars: one group per category (an object), one bar per series (a policy) in it.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::header::{self, Swatch};
use crate::output::Figure;
use crate::style::{self, font};
use crate::ticks;

/// Bars over named groups, the group names under them, a legend of the series, and optionally a
/// grey band behind some groups (with its own legend entry: "unseen objects").
pub struct Bars {
    title: String,
    x_axis: String,
    y_axis: String,
    groups: Vec<String>,
    y_range: (f64, f64),
    size: (u32, u32),
    series: Vec<(String, Vec<Option<f64>>)>,
    band: Option<(String, Vec<bool>)>,
}

impl Bars {
    pub fn new(
        title: impl Into<String>,
        x_axis: impl Into<String>,
        y_axis: impl Into<String>,
        groups: Vec<String>,
    ) -> Self {
        Self {
            title: title.into(),
            x_axis: x_axis.into(),
            y_axis: y_axis.into(),
            groups,
            y_range: (0.0, 1.0),
            size: (1100, 520),
            series: Vec::new(),
            band: None,
        }
    }

    /// One value per group (`None`: no bar there).
    pub fn series(mut self, name: impl Into<String>, values: Vec<Option<f64>>) -> Self {
        self.series.push((name.into(), values));
        self
    }

    /// A grey band behind the groups marked `true`, named in the legend.
    pub fn band(mut self, name: impl Into<String>, groups: Vec<bool>) -> Self {
        self.band = Some((name.into(), groups));
        self
    }

    pub fn y_range(mut self, lo: f64, hi: f64) -> Self {
        self.y_range = (lo, hi);
        self
    }

    pub fn size(mut self, width: u32, height: u32) -> Self {
        self.size = (width, height);
        self
    }
}

impl Figure for Bars {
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
        let n = self.groups.len().max(1) as f64;
        let (y0, y1) = self.y_range;
        let mut legend: Vec<(String, Swatch)> =
            self.band.iter().map(|(name, _)| (name.clone(), Swatch::Block(style::BAND))).collect();
        legend.extend(
            self.series
                .iter()
                .enumerate()
                .map(|(s, (n, _))| (n.clone(), Swatch::Block(style::colour(s)))),
        );
        let area = header::draw(root, &self.title, &legend)?;
        let mut chart = ChartBuilder::on(&area)
            .margin(14)
            .x_label_area_size(64)
            .y_label_area_size(84)
            .build_cartesian_2d(0.0..n, y0..y1)?;
        let y_span = y1 - y0;
        style::axes(&mut chart.configure_mesh())
            .disable_x_mesh()
            .x_labels(0)
            .x_desc(&self.x_axis)
            .y_desc(&self.y_axis)
            .y_labels(6)
            .y_label_formatter(&|v| ticks::label(*v, y_span))
            .draw()?;

        if let Some((_, marked)) = &self.band {
            let bands = marked.iter().enumerate().filter(|(_, m)| **m).map(|(g, _)| {
                Rectangle::new([(g as f64, y0), (g as f64 + 1.0, y1)], style::BAND.filled())
            });
            chart.draw_series(bands)?;
        }
        let k = self.series.len().max(1) as f64;
        let width = 0.8 / k;
        for (s, (_, values)) in self.series.iter().enumerate() {
            let colour = style::colour(s);
            let bars = values.iter().enumerate().filter_map(|(g, v)| {
                let left = g as f64 + 0.1 + s as f64 * width;
                v.map(|v| {
                    Rectangle::new(
                        [(left, y0), (left + width * 0.9, v.clamp(y0, y1))],
                        colour.filled(),
                    )
                })
            });
            chart.draw_series(bars)?;
        }

        // The group names under their bars, in the band above the axis name.
        let under = font(style::TICK).color(&style::TEXT).pos(Pos::new(HPos::Center, VPos::Top));
        for (g, name) in self.groups.iter().enumerate() {
            let (x, y) = chart.backend_coord(&(g as f64 + 0.5, y0));
            root.draw(&Text::new(name.clone(), (x, y + 6), under.clone()))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bars_name_their_groups_series_and_band() {
        let groups: Vec<String> = (1..=20).map(|i| i.to_string()).collect();
        let bars = Bars::new("Success rate per object", "object", "success rate (%)", groups)
            .y_range(0.0, 100.0)
            .band("unseen objects", (1..=20).map(|i| i >= 9).collect())
            .series("heuristic", (0..20).map(|i| Some(i as f64 * 5.0)).collect())
            .series("SAC", (0..20).map(|i| (i % 2 == 0).then_some(50.0)).collect());
        let expected = [
            "Success rate per object",
            "success rate (%)",
            "object",
            "heuristic",
            "SAC",
            "unseen objects",
            "1",
            "20",
            "100",
        ];
        assert_eq!(crate::missing_words(&bars, &expected).unwrap(), Vec::<String>::new());
    }
}
