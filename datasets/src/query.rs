//! SQL over a dataset with polars: tables `frames` (every data file), `episodes` (the episodes
//! metadata, per-episode stats included) and `tasks`.

use std::path::{Path, PathBuf};

use polars::prelude::*;
use polars::sql::SQLContext;

use crate::error::{io_err, Error};
use crate::reader::Dataset;

fn scan(paths: &[PathBuf]) -> Result<LazyFrame, Error> {
    let paths: Vec<PlRefPath> = paths.iter().map(|p| PlRefPath::new(p.to_string_lossy().as_ref())).collect();
    Ok(LazyFrame::scan_parquet_files(paths.into_iter().collect(), ScanArgsParquet::default())?)
}

/// The `frames` table with each frame's `task` string and its episode's `source` (when recorded)
/// joined in, so that predicates can name them.
fn frames_with_context(ds: &Dataset) -> Result<LazyFrame, Error> {
    let files: Vec<PathBuf> = ds.files.iter().map(|f| f.path.clone()).collect();
    let tasks = df!(
        "task_index" => (0..ds.tasks.len() as i64).collect::<Vec<_>>(),
        "task" => ds.tasks.clone(),
    )?
    .lazy();
    let mut frames = scan(&files)?.join(tasks, [col("task_index")], [col("task_index")], JoinArgs::new(JoinType::Left));
    if ds.episodes.iter().any(|e| e.source.is_some()) {
        let sources = df!(
            "episode_index" => ds.episodes.iter().map(|e| e.index as i64).collect::<Vec<_>>(),
            "source" => ds.episodes.iter().map(|e| e.source.clone()).collect::<Vec<_>>(),
        )?
        .lazy();
        frames = frames.join(sources, [col("episode_index")], [col("episode_index")], JoinArgs::new(JoinType::Left));
    }
    Ok(frames)
}

fn context(ds: &Dataset) -> Result<SQLContext, Error> {
    let ctx = SQLContext::new();
    ctx.register("frames", frames_with_context(ds)?);
    let episodes_dir = ds.root.join("meta/episodes");
    let mut episode_files = Vec::new();
    for chunk in std::fs::read_dir(&episodes_dir).map_err(|e| io_err(&episodes_dir, e))?.flatten() {
        for f in std::fs::read_dir(chunk.path()).map_err(|e| io_err(&chunk.path(), e))?.flatten() {
            episode_files.push(f.path());
        }
    }
    episode_files.sort();
    ctx.register("episodes", scan(&episode_files)?);
    ctx.register("tasks", df!("task_index" => (0..ds.tasks.len() as i64).collect::<Vec<_>>(), "task" => ds.tasks.clone())?.lazy());
    Ok(ctx)
}

/// Runs a SQL query. Column names with dots are quoted: `SELECT "next.reward" FROM frames`.
pub fn query(ds: &Dataset, sql: &str) -> Result<DataFrame, Error> {
    let mut ctx = context(ds)?;
    Ok(ctx.execute(sql)?.collect()?)
}

/// The global frame indices and episodes for which a SQL predicate over `frames` holds.
pub fn matching_frames(ds: &Dataset, predicate: &str) -> Result<Vec<u64>, Error> {
    let df = query(ds, &format!("SELECT \"index\" FROM frames WHERE {predicate}"))?;
    let idx = df.column("index")?.i64()?;
    let mut out: Vec<u64> = idx.into_no_null_iter().map(|v| v as u64).collect();
    out.sort_unstable();
    Ok(out)
}

/// Writes a query result as Parquet or CSV, chosen by the file extension.
pub fn write_table(df: &mut DataFrame, out: &Path) -> Result<(), Error> {
    let tmp = out.with_extension("taxel-partial");
    let file = std::fs::File::create(&tmp).map_err(|e| io_err(&tmp, e))?;
    let result = match out.extension().and_then(|e| e.to_str()) {
        Some("parquet") => ParquetWriter::new(file).finish(df).map(|_| ()),
        Some("csv") => {
            if let Some(c) = df.columns().iter().find(|c| c.dtype().is_nested()) {
                let _ = std::fs::remove_file(&tmp);
                return Err(Error::CsvList { path: out.to_owned(), column: c.name().to_string() });
            }
            CsvWriter::new(file).finish(df)
        }
        _ => {
            let _ = std::fs::remove_file(&tmp);
            return Err(Error::QueryOutput { path: out.to_owned() });
        }
    };
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(e.into());
    }
    std::fs::rename(&tmp, out).map_err(|e| io_err(out, e))
}

/// The rows of a result as a JSON array of objects.
pub fn to_json(df: &mut DataFrame) -> Result<String, Error> {
    let mut buf = Vec::new();
    JsonWriter::new(&mut buf).with_json_format(JsonFormat::Json).finish(df)?;
    Ok(String::from_utf8_lossy(&buf).into_owned())
}
