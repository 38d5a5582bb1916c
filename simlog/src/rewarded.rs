//! `taxel ingest-sim --reward`: a simulator log imported as a dataset, its rewards then computed
//! by a reward spec: the same presets and curricula `taxel build` applies to recordings (seed
//! 004's logs come from a simulator, not a recording).

use std::path::Path;

use serde::Serialize;
use taxel_datasets::Dataset;
use taxel_features::reward::relabel::{relabel, Relabelled};
use taxel_features::reward::RewardSpec;
use taxel_storage::{Existing, Staged};

use crate::{import, Error, Imported, SimOptions};

#[derive(Debug, Serialize)]
pub struct SimImport {
    #[serde(flatten)]
    pub imported: Imported,
    /// The rewards' pass, when a reward spec was given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub relabelled: Option<Relabelled>,
}

/// Imports the log at `src` into `out`, with rewards from `reward` when given.
pub fn import_rewarded(
    src: &Path,
    out: &Path,
    opts: &SimOptions,
    reward: Option<&RewardSpec>,
) -> Result<SimImport, Error> {
    let Some(spec) = reward else {
        return Ok(SimImport { imported: import(src, out, opts)?, relabelled: None });
    };
    // The log's own rewards are imported beside the output first, then replaced.
    let scratch = Staged::dir(out, Existing::Refuse)?;
    let imported = import(src, &scratch.path().join("imported"), opts)?;
    let ds = Dataset::open(&imported.written.path)?;
    let relabelled = relabel(&ds, spec, out)?;
    Ok(SimImport { imported, relabelled: Some(relabelled) })
}
