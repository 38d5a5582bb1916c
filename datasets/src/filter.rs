//! Keeping the episodes (or frames) of a dataset for which a SQL predicate holds.

use std::path::Path;

use serde::Serialize;
use serde_json::json;

use crate::copy::{copy_episode, writer_like};
use crate::error::Error;
use crate::query::matching_frames;
use crate::reader::Dataset;
use crate::writer::Written;

#[derive(Debug, Serialize)]
pub struct FilterReport {
    #[serde(flatten)]
    pub written: Written,
    pub episodes_in: u64,
    pub frames_in: u64,
}

/// Without `frames_only`, an episode is kept whole when the predicate holds for any of its frames;
/// with it, only matching frames are kept, re-numbered within their episodes.
pub fn filter(
    ds: &Dataset,
    predicate: &str,
    frames_only: bool,
    out: &Path,
    on_episode: &mut dyn FnMut(u64, u64),
) -> Result<FilterReport, Error> {
    let matching = matching_frames(ds, predicate)?;
    let sources = ds.episodes.iter().any(|e| e.source.is_some());
    let mut writer = writer_like(ds, out, ds.info.user_features(), sources)?;
    let mut m = matching.iter().peekable();
    for ep in &ds.episodes {
        let mut keep = vec![false; ep.length as usize];
        let mut any = false;
        while let Some(&&i) = m.peek() {
            if i >= ep.to {
                break;
            }
            keep[(i - ep.from) as usize] = true;
            any = true;
            m.next();
        }
        if any {
            copy_episode(
                ds,
                ep.index,
                frames_only.then_some(keep.as_slice()),
                &mut writer,
                ep.source.as_deref(),
            )?;
        }
        on_episode(ep.index + 1, ds.info.total_episodes);
    }
    writer.set_provenance(
        "filter",
        json!({
            "input": ds.root.display().to_string(),
            "predicate": predicate,
            "frames_only": frames_only,
            "input_provenance": ds.provenance(),
        }),
    );
    let written = writer.finish()?;
    Ok(FilterReport {
        written,
        episodes_in: ds.info.total_episodes,
        frames_in: ds.info.total_frames,
    })
}
