//! Pictures side by side, each with its caption above it: an affordance query's image, its
//! predicted maps and the ground-truth regions.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::output::Figure;
use crate::style::{self, font};

/// One picture of a strip: RGB rows of `width` pixels.
pub struct Tile {
    /// One or two lines (split at '\n').
    pub caption: String,
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<u8>,
}

/// Tiles in a row under a title, each drawn `scale` times its size, and a line of notes under
/// them (what the marks on the pictures mean).
pub struct Strip {
    title: String,
    note: String,
    scale: u32,
    tiles: Vec<Tile>,
}

const GAP: u32 = 10;
const TITLE_BAND: u32 = 44;
const CAPTION_LINE: u32 = 20;
const NOTE_BAND: u32 = 34;

impl Strip {
    pub fn new(title: impl Into<String>, note: impl Into<String>, scale: u32) -> Self {
        Self { title: title.into(), note: note.into(), scale: scale.max(1), tiles: Vec::new() }
    }

    pub fn tile(mut self, tile: Tile) -> Self {
        self.tiles.push(tile);
        self
    }

    fn caption_lines(&self) -> u32 {
        self.tiles.iter().map(|t| t.caption.lines().count() as u32).max().unwrap_or(0)
    }
}

impl Figure for Strip {
    fn size(&self) -> (u32, u32) {
        let width = self.tiles.iter().map(|t| t.width * self.scale + GAP).sum::<u32>() + GAP;
        let tallest = self.tiles.iter().map(|t| t.height * self.scale).max().unwrap_or(0);
        let words = crate::header::text_width(&self.note, style::CAPTION)
            .max(crate::header::text_width(&self.title, style::TITLE)) as u32
            + 2 * GAP;
        (width.max(words), TITLE_BAND + self.caption_lines() * CAPTION_LINE + tallest + NOTE_BAND)
    }

    fn title(&self) -> &str {
        &self.title
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        let (width, height) = self.size();
        let centred = |size| font(size).color(&style::TEXT).pos(Pos::new(HPos::Center, VPos::Top));
        root.draw(&Text::new(self.title.clone(), (width as i32 / 2, 10), centred(style::TITLE)))?;
        let top = (TITLE_BAND + self.caption_lines() * CAPTION_LINE) as i32;
        let mut left = GAP as i32;
        for tile in &self.tiles {
            let w = (tile.width * self.scale) as i32;
            for (line, text) in tile.caption.lines().enumerate() {
                let y = TITLE_BAND as i32 + line as i32 * CAPTION_LINE as i32;
                root.draw(&Text::new(text.to_owned(), (left + w / 2, y), centred(style::CAPTION)))?;
            }
            let s = self.scale as i32;
            for (i, px) in tile.rgb.chunks_exact(3).enumerate() {
                let (u, v) = ((i as u32 % tile.width) as i32, (i as u32 / tile.width) as i32);
                let colour = RGBColor(px[0], px[1], px[2]);
                let at = (left + u * s, top + v * s);
                root.draw(&Rectangle::new([at, (at.0 + s, at.1 + s)], colour.filled()))?;
            }
            left += w + GAP as i32;
        }
        let note = font(style::CAPTION).color(&style::TEXT).pos(Pos::new(HPos::Left, VPos::Top));
        root.draw(&Text::new(
            self.note.clone(),
            (GAP as i32, height as i32 - NOTE_BAND as i32 + 8),
            note,
        ))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_tile_has_its_caption_and_the_strip_its_title_and_note() {
        let tile = |caption: &str| Tile {
            caption: caption.into(),
            width: 4,
            height: 4,
            rgb: vec![90; 48],
        };
        let strip = Strip::new("Maps of object 3", "green: a success", 2)
            .tile(tile("image"))
            .tile(tile("grasp\npredicted"));
        let expected = ["Maps of object 3", "image", "grasp", "predicted", "green: a success"];
        assert_eq!(crate::missing_words(&strip, &expected).unwrap(), Vec::<String>::new());
        let dir = tempfile::tempdir().unwrap();
        crate::png(&strip, &dir.path().join("strip.png")).unwrap();
    }
}
