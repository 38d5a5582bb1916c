//! taxel-plot: every picture taxel writes, with its words. A title that says what is shown and of
//! what, axis names with their units, tick values, a legend when there is more than one series,
//! and names under bars: a picture opened on its own (a file browser, a slide) reads without the
//! report beside it. One style ([`style`]) and one font that ships with the crate (DejaVu Sans,
//! `fonts/LICENSE`), so no system font is needed; PNG for reports, SVG where a viewer renders
//! the text (and where tests read it).
//!
//! ```
//! use taxel_plot::{Chart, Mark};
//!
//! let chart = Chart::new("Critic loss of run sac-0", "gradient step", "critic loss")
//!     .series(None, Mark::Line, vec![(0.0, 1.0), (100.0, 0.4), (200.0, 0.3)]);
//! let missing = taxel_plot::missing_words(&chart, &["Critic loss of run sac-0", "gradient step"])?;
//! assert!(missing.is_empty());
//! let dir = tempfile::tempdir().unwrap();
//! taxel_plot::png(&chart, &dir.path().join("critic_loss.png"))?;
//! # Ok::<(), taxel_plot::Error>(())
//! ```

mod bars;
mod chart;
mod error;
mod header;
mod output;
mod strip;
pub mod style;
mod ticks;

pub use bars::Bars;
pub use chart::{Chart, Mark};
pub use error::Error;
pub use output::{missing_words, png, svg, svg_words, write_rgb_png, Figure};
pub use strip::{Strip, Tile};
