//! What the tests of taxel's crates share, so that each does not rebuild it: the workspace root
//! (found from this crate's own folder, so the paths are the same from any crate's tests), the
//! fixtures under `tests/fixtures/`, the other projects' recordings read in place from
//! `../shared/fixtures/`, and the Python of the test venv (`make setup`). Dev-only: never
//! published, and used only under `[dev-dependencies]`.

use std::path::{Path, PathBuf};

/// The workspace root: the folder above this crate's own.
pub fn root() -> PathBuf {
    // `CARGO_MANIFEST_DIR/..` normalised: the parent of `test-support/`.
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("test-support is inside the workspace")
        .to_path_buf()
}

/// The workspace's fixtures, `tests/fixtures/`.
pub fn fixtures() -> PathBuf {
    root().join("tests/fixtures")
}

/// A folder of `../shared/fixtures/` (recordings that belong to other projects, read in place and
/// never copied here). A clone without `../shared` skips the test and says why; CI sets
/// `TAXEL_REQUIRE_SHARED=1`, so there a missing folder fails instead.
pub fn shared(sub: &str) -> Option<PathBuf> {
    let dir = root().join("../shared/fixtures").join(sub);
    if dir.exists() {
        return Some(dir);
    }
    if std::env::var_os("TAXEL_REQUIRE_SHARED").is_some() {
        panic!("{} is missing and TAXEL_REQUIRE_SHARED is set", dir.display());
    }
    eprintln!(
        "skipped: {} is not here (these files belong to other projects and are read from \
         ../shared in place)",
        dir.display()
    );
    None
}

/// The test venv's Python, `.venv/bin/python`; panics, saying how to make it, where it is missing.
pub fn python() -> PathBuf {
    let p = root().join(".venv/bin/python");
    assert!(
        p.exists(),
        "{} is missing: run `make setup` (the README's test command does)",
        p.display()
    );
    p
}

/// A JSON file (a truth file, a dataset's metadata), or a panic naming it.
pub fn load_json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}
