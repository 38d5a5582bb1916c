//! SQL over a dataset with polars: tables `frames` (every data file), `episodes` (the episodes
//! metadata, per-episode stats included) and `tasks`.
//!
//! The files are read by a scan of taxel's own (eager Parquet reads of only the columns a query
//! names), not polars' `scan_parquet`: in polars 0.55 that runs on its streaming engine, whose
//! crates bring a cloud-storage stack (object_store, reqwest, hyper) into the build for nothing.

use std::any::Any;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use polars_core::df;
use polars_core::prelude::*;
use polars_core::schema::SchemaExt;
use polars_io::prelude::{
    CsvWriter, JsonFormat, JsonWriter, ParquetReader, ParquetWriter, SerReader, SerWriter,
};
use polars_lazy::prelude::*;
use polars_sql::SQLContext;

use crate::error::{io_err, Error};
use crate::reader::Dataset;
use taxel_storage::{Existing, Staged};

/// Parquet files of one schema read as one table, each read for the projected columns only.
struct ParquetFiles {
    paths: Vec<PathBuf>,
    schema: SchemaRef,
}

impl ParquetFiles {
    fn reader(path: &Path) -> PolarsResult<ParquetReader<std::fs::File>> {
        let file = std::fs::File::open(path)
            .map_err(|e| polars_err!(ComputeError: "{}: {e}", path.display()))?;
        Ok(ParquetReader::new(file))
    }
}

impl AnonymousScan for ParquetFiles {
    fn as_any(&self) -> &dyn Any {
        self
    }

    fn scan(&self, args: AnonymousScanArgs) -> PolarsResult<DataFrame> {
        let columns: Option<Vec<String>> =
            args.with_columns.map(|c| c.iter().map(|n| n.to_string()).collect());
        let mut out: Option<DataFrame> = None;
        for path in &self.paths {
            let df = Self::reader(path)?.with_columns(columns.clone()).finish()?;
            match &mut out {
                None => out = Some(df),
                Some(o) => {
                    o.vstack_mut_owned(df)?;
                }
            }
        }
        let mut df = out.unwrap_or_else(|| DataFrame::empty_with_schema(&self.schema));
        if let Some(n) = args.n_rows {
            df = df.head(Some(n));
        }
        Ok(df)
    }

    fn schema(&self, _infer_schema_length: Option<usize>) -> PolarsResult<SchemaRef> {
        Ok(self.schema.clone())
    }

    fn allows_projection_pushdown(&self) -> bool {
        true
    }
}

fn scan(paths: &[PathBuf]) -> Result<LazyFrame, Error> {
    let first = paths.first().ok_or_else(|| polars_err!(ComputeError: "no files to scan"))?;
    let schema =
        Arc::new(Schema::from_arrow_schema(ParquetFiles::reader(first)?.schema()?.as_ref()));
    let files = ParquetFiles { paths: paths.to_vec(), schema: schema.clone() };
    Ok(LazyFrame::anonymous_scan(
        Arc::new(files),
        ScanArgsAnonymous { schema: Some(schema), name: "taxel dataset", ..Default::default() },
    )?)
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
    let mut frames = scan(&files)?.join(
        tasks,
        [col("task_index")],
        [col("task_index")],
        JoinArgs::new(JoinType::Left),
    );
    if ds.episodes.iter().any(|e| e.source.is_some()) {
        let sources = df!(
            "episode_index" => ds.episodes.iter().map(|e| e.index as i64).collect::<Vec<_>>(),
            "source" => ds.episodes.iter().map(|e| e.source.clone()).collect::<Vec<_>>(),
        )?
        .lazy();
        frames = frames.join(
            sources,
            [col("episode_index")],
            [col("episode_index")],
            JoinArgs::new(JoinType::Left),
        );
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
    let csv = match out.extension().and_then(|e| e.to_str()) {
        Some("parquet") => false,
        Some("csv") => true,
        _ => return Err(Error::QueryOutput { path: out.to_owned() }),
    };
    if let Some(c) = df.columns().iter().find(|c| csv && c.dtype().is_nested()) {
        return Err(Error::CsvList { path: out.to_owned(), column: c.name().to_string() });
    }
    let staged = Staged::file(out, Existing::Replace)?;
    let file = std::fs::File::create(staged.path()).map_err(|e| io_err(staged.path(), e))?;
    if csv {
        CsvWriter::new(file).finish(df)?;
    } else {
        ParquetWriter::new(file).finish(df)?;
    }
    staged.commit()?;
    Ok(())
}

/// The rows of a result as a JSON array of objects.
pub fn to_json(df: &mut DataFrame) -> Result<String, Error> {
    let mut buf = Vec::new();
    JsonWriter::new(&mut buf).with_json_format(JsonFormat::Json).finish(df)?;
    Ok(String::from_utf8_lossy(&buf).into_owned())
}
