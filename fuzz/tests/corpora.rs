//! Every saved input of every fuzz target, replayed: the seeds (`corpus/TARGET/`, made from the
//! project's own fixtures by `scripts/fuzz-seeds.py`) and each input that once crashed, hung or
//! over-allocated (`regressions/TARGET/`, named after what it found). CI runs this in seconds;
//! `make fuzz` runs the targets themselves.

use std::path::Path;

fn replay(target: &str, body: fn(&[u8])) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut inputs = 0;
    for folder in ["corpus", "regressions"] {
        let dir = root.join(folder).join(target);
        let Ok(entries) = std::fs::read_dir(&dir) else { continue };
        for entry in entries {
            let path = entry.unwrap().path();
            let bytes = std::fs::read(&path).unwrap();
            let replayed = std::panic::catch_unwind(|| body(&bytes));
            assert!(replayed.is_ok(), "{target}: {} fails again", path.display());
            inputs += 1;
        }
    }
    assert!(inputs > 0, "{target} has no saved inputs");
}

#[test]
fn mcap() {
    replay("mcap", taxel_fuzz::mcap);
}

#[test]
fn rosbag1() {
    replay("rosbag1", taxel_fuzz::rosbag1);
}

#[test]
fn db3() {
    replay("db3", taxel_fuzz::db3);
}

#[test]
fn msgdef() {
    replay("msgdef", taxel_fuzz::msgdef);
}

#[test]
fn decode() {
    replay("decode", taxel_fuzz::decode);
}

#[test]
fn npz() {
    replay("npz", taxel_fuzz::npz);
}

#[test]
fn mcap_roundtrip() {
    replay("mcap_roundtrip", taxel_fuzz::mcap_roundtrip);
}

/// The decoder's seeds get past their definitions: every one decodes messages.
#[test]
fn the_decode_seeds_reach_the_decoder() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("corpus/decode");
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let decoded = taxel_fuzz::decoded(&std::fs::read(&path).unwrap());
        assert!(decoded > 0, "{}: no message decodes", path.display());
    }
}
