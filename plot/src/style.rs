//! The one style of every picture: sizes of the text, the series colours, the greys.

use plotters::chart::MeshStyle;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::{DrawingBackend, WHITE};
use plotters::style::{FontDesc, FontStyle, IntoFont, RGBColor};

/// The family the bundled font is registered under.
pub const FAMILY: &str = "sans-serif";
// Sizes as the drawing library takes them (it draws them at about 0.8 of this in pixels): big
// enough for a reader at a glance, and for OCR.
pub const TITLE: f64 = 28.0;
pub const AXIS_NAME: f64 = 22.0;
pub const TICK: f64 = 19.0;
pub const LEGEND: f64 = 19.0;
pub const CAPTION: f64 = 19.0;

/// Series colours in order (Tableau 10's first eight: told apart in print and by most colour-blind
/// readers), then grey.
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];
pub const GREY: RGBColor = RGBColor(128, 128, 128);
pub const GRID: RGBColor = RGBColor(228, 228, 228);
pub const BAND: RGBColor = RGBColor(236, 236, 236);
pub const TEXT: RGBColor = RGBColor(20, 20, 20);

/// The axes' text and grid in the one style (every chart is on two f64 axes).
pub fn axes<'m, 'a, 'b, DB: DrawingBackend>(
    mesh: &'m mut MeshStyle<'a, 'b, RangedCoordf64, RangedCoordf64, DB>,
) -> &'m mut MeshStyle<'a, 'b, RangedCoordf64, RangedCoordf64, DB> {
    mesh.label_style(font(TICK).color(&TEXT))
        .axis_desc_style(font(AXIS_NAME).color(&TEXT))
        .bold_line_style(GRID)
        .light_line_style(WHITE)
}

/// The `i`-th series colour.
pub fn colour(i: usize) -> RGBColor {
    PALETTE.get(i).copied().unwrap_or(GREY)
}

/// The bundled font at `size` pixels.
pub fn font(size: f64) -> FontDesc<'static> {
    register();
    (FAMILY, size).into_font()
}

/// DejaVu Sans as the drawing library's sans-serif, once per process.
fn register() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        const DEJAVU_SANS: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");
        if plotters::style::register_font(FAMILY, FontStyle::Normal, DEJAVU_SANS).is_err() {
            unreachable!("the bundled font parses");
        }
    });
}
