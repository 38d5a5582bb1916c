//! The band above a chart: its title, then the legend as rows of swatches and names, where it
//! never hides a bar or a curve.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::style::{self, font};

/// How a legend entry shows its series.
#[derive(Clone, Copy)]
pub enum Swatch {
    Line(RGBColor),
    Dashed(RGBColor),
    Dot(RGBColor),
    Block(RGBColor),
}

const TITLE_BAND: i32 = 42;
const TITLE_LINE: i32 = 30;
const ROW: i32 = 28;
const SWATCH: i32 = 26;
const SPACE: i32 = 26;

/// Width in pixels of `text` at `size` (an estimate where the font cannot lay it out).
pub fn text_width(text: &str, size: f64) -> i32 {
    font(size).box_size(text).map_or(text.len() as i32 * size as i32 / 2, |(w, _)| w as i32)
}

/// `text` in lines no wider than `width` pixels, broken between words.
pub fn wrap(text: &str, size: f64, width: i32) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    for word in text.split(' ') {
        match lines.last_mut() {
            Some(line) if text_width(&format!("{line} {word}"), size) <= width => {
                line.push(' ');
                line.push_str(word);
            }
            _ => lines.push(word.to_owned()),
        }
    }
    lines
}

/// Draws the title and the legend at the top of `root`; returns the area left for the chart.
pub fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    legend: &[(String, Swatch)],
) -> Result<DrawingArea<DB, Shift>, DrawingAreaErrorKind<DB::ErrorType>> {
    let (width, _) = root.dim_in_pixel();
    let width = width as i32;
    let centred = font(style::TITLE).color(&style::TEXT).pos(Pos::new(HPos::Center, VPos::Top));
    let lines = wrap(title, style::TITLE, width - 24);
    for (i, line) in lines.iter().enumerate() {
        root.draw(&Text::new(
            line.clone(),
            (width / 2, 10 + i as i32 * TITLE_LINE),
            centred.clone(),
        ))?;
    }
    let title_band = TITLE_BAND + (lines.len() as i32 - 1) * TITLE_LINE;

    // Entries placed left to right, a new row when the next would not fit; each row centred.
    let entry_width = |name: &str| SWATCH + 6 + text_width(name, style::LEGEND);
    let mut rows: Vec<Vec<&(String, Swatch)>> = Vec::new();
    let mut used = i32::MAX;
    for entry in legend {
        let w = entry_width(&entry.0);
        if rows.is_empty() || used + SPACE + w > width - 40 {
            rows.push(Vec::new());
            used = -SPACE;
        }
        used += SPACE + w;
        rows.last_mut().expect("a row").push(entry);
    }
    let label = font(style::LEGEND).color(&style::TEXT).pos(Pos::new(HPos::Left, VPos::Center));
    for (r, row) in rows.iter().enumerate() {
        let total: i32 =
            row.iter().map(|e| entry_width(&e.0)).sum::<i32>() + SPACE * (row.len() as i32 - 1);
        let (mut x, y) = ((width - total) / 2, title_band + r as i32 * ROW + ROW / 2);
        for (name, swatch) in row {
            draw_swatch(root, *swatch, x, y)?;
            root.draw(&Text::new(name.clone(), (x + SWATCH + 6, y), label.clone()))?;
            x += entry_width(name) + SPACE;
        }
    }
    let top = title_band + rows.len() as i32 * ROW;
    Ok(root.split_vertically(top as u32).1)
}

fn draw_swatch<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    swatch: Swatch,
    x: i32,
    y: i32,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    match swatch {
        Swatch::Line(c) => {
            root.draw(&PathElement::new(vec![(x, y), (x + SWATCH, y)], c.stroke_width(3)))
        }
        Swatch::Dashed(c) => {
            for k in [0, 10, 20] {
                root.draw(&PathElement::new(vec![(x + k, y), (x + k + 6, y)], c.stroke_width(3)))?;
            }
            Ok(())
        }
        Swatch::Dot(c) => root.draw(&Circle::new((x + SWATCH / 2, y), 5, c.filled())),
        Swatch::Block(c) => {
            root.draw(&Rectangle::new([(x, y - 8), (x + SWATCH, y + 8)], c.filled()))?;
            root.draw(&Rectangle::new([(x, y - 8), (x + SWATCH, y + 8)], style::GREY))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_titles_break_between_words() {
        let title = "ROC, push_translate (unseen protocol, 5 explorations, 5 folds pooled)";
        let lines = wrap(title, style::TITLE, 560);
        assert!(lines.len() >= 2, "{lines:?}");
        assert_eq!(lines.join(" "), title);
        assert!(lines.iter().all(|l| text_width(l, style::TITLE) <= 560));
        assert_eq!(wrap("short", style::TITLE, 560), ["short"]);
    }
}
