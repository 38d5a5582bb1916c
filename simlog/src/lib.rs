//! taxel-simlog: simulator logs straight into datasets, without topic tables (`taxel
//! ingest-sim`): Minari datasets (HDF5 and Arrow/Parquet backends), D4RL-style HDF5 files and
//! NumPy `.npz`/`.npy` arrays. Each reader brings episodes into [`episode::EpisodeLog`]s; one
//! writer makes the frames; a reward spec may then compute the rewards anew
//! ([`import_rewarded`]). The only crate that links HDF5.
//!
//! ```no_run
//! use std::path::Path;
//! use taxel_simlog::{import, SimOptions};
//!
//! let imported = import(Path::new("hand_episodes.npz"), Path::new("hand"), &SimOptions::default())?;
//! println!("{} episodes at {} fps", imported.written.episodes, imported.fps);
//! # Ok::<(), taxel_simlog::Error>(())
//! ```

pub mod space;
pub mod episode;
mod h5;
pub mod minari;
pub mod d4rl;
pub mod npz;
mod npy_header;
mod rewarded;
mod error;

use std::path::{Path, PathBuf};

pub use episode::Imported;
pub use error::Error;
pub use rewarded::{import_rewarded, SimImport};

/// The kinds of simulator log.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SimFormat {
    Minari,
    D4rl,
    Numpy,
}

#[derive(Clone, Debug, Default)]
pub struct SimOptions {
    /// A TOML array map (NumPy logs).
    pub map: Option<PathBuf>,
    /// The task of every episode (default: Minari's dataset id, the D4RL file's name, the map's).
    pub task: Option<String>,
    /// Frames per second (default: from a time array, else 100).
    pub fps: Option<u32>,
}

/// What kind of log `src` is, from its layout and name.
pub fn detect(src: &Path) -> Result<SimFormat, Error> {
    if minari::locate(src).is_some() {
        return Ok(SimFormat::Minari);
    }
    let ext = src.extension().and_then(|e| e.to_str()).unwrap_or("");
    match ext {
        "hdf5" | "h5" | "hdf" => Ok(SimFormat::D4rl),
        "npz" | "npy" => Ok(SimFormat::Numpy),
        _ if src.is_dir() => Ok(SimFormat::Numpy),
        _ if !src.exists() => Err(Error::io(
            src,
            std::io::Error::new(std::io::ErrorKind::NotFound, "no such file or directory"),
        )),
        _ => Err(Error::NotSimLog { path: src.to_owned() }),
    }
}

/// Imports the log at `src` into a new dataset at `out`.
pub fn import(src: &Path, out: &Path, opts: &SimOptions) -> Result<Imported, Error> {
    match detect(src)? {
        SimFormat::Minari => minari::import(&minari::locate(src).expect("detected"), out, opts),
        SimFormat::D4rl => d4rl::import(src, out, opts),
        SimFormat::Numpy => npz::import(src, out, opts),
    }
}
