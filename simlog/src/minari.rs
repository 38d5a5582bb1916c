//! Minari datasets (`metadata.json` + `data/`): the HDF5 backend (`main_data.hdf5`, a group
//! `episode_{id}` each) and the Arrow/Parquet backend (`data/{id}/part-*.arrow|.parquet`, N+1
//! rows with the step columns zero-padded). Spaces in `metadata.json` name and shape the columns.

use std::fs::File;
use std::path::{Path, PathBuf};

use arrow::array::{Array, ArrayRef, AsArray, RecordBatch};
use arrow::datatypes::{DataType, Field};
use serde_json::Value;

use super::episode::{self, EpisodeLog, Imported, LogArray, LogSource, Values};
use super::h5;
use super::space::{Leaf, Space, Step};
use super::SimOptions;
use crate::Error;

/// The `data/` directory of a Minari dataset given its dataset directory, its `data/` directory,
/// its `metadata.json` or its `main_data.hdf5`.
pub fn locate(src: &Path) -> Option<PathBuf> {
    let candidates =
        [src.join("data"), src.to_owned(), src.parent().map(Path::to_owned).unwrap_or_default()];
    candidates
        .into_iter()
        .find(|d| d.join("metadata.json").is_file() && (src.is_dir() || src.starts_with(d)))
}

struct Meta {
    path: PathBuf,
    json: Value,
    data_format: String,
    observation: Vec<Leaf>,
    action: Vec<Leaf>,
}

fn space_of(meta: &Value, path: &Path, key: &str) -> Result<(Space, Value), Error> {
    let raw = meta.get(key).ok_or_else(|| Error::array(path, key, "missing"))?;
    // Minari stores each space as a JSON document inside a string.
    let v: Value = match raw {
        Value::String(s) => serde_json::from_str(&quote_non_finite(s))
            .map_err(|e| Error::array(path, key, format!("not a serialised space: {e}")))?,
        other => other.clone(),
    };
    Ok((Space::parse(&v, path, key)?, v))
}

/// Python's json writes unbounded Box limits as bare `Infinity`, `-Infinity` and `NaN`, which
/// JSON does not have; they are kept as strings.
fn quote_non_finite(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let (mut in_string, mut escaped) = (false, false);
    let mut rest = s;
    while let Some(c) = rest.chars().next() {
        if !in_string {
            if let Some(word) =
                ["-Infinity", "Infinity", "NaN"].into_iter().find(|w| rest.starts_with(w))
            {
                out.push('"');
                out.push_str(word);
                out.push('"');
                rest = &rest[word.len()..];
                continue;
            }
        }
        match c {
            '"' if !escaped => in_string = !in_string,
            _ => {}
        }
        escaped = in_string && c == '\\' && !escaped;
        out.push(c);
        rest = &rest[c.len_utf8()..];
    }
    out
}

fn read_meta(data: &Path) -> Result<Meta, Error> {
    let path = data.join("metadata.json");
    let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
    let mut json: Value = serde_json::from_str(&text)
        .map_err(|e| Error::malformed(&path, 0, "Minari's metadata.json", e.to_string()))?;
    let (obs, obs_json) = space_of(&json, &path, "observation_space")?;
    let (act, act_json) = space_of(&json, &path, "action_space")?;
    let data_format = json.get("data_format").and_then(Value::as_str).unwrap_or("hdf5").to_owned();
    json["observation_space"] = obs_json;
    json["action_space"] = act_json;
    if let Some(Value::String(s)) = json.get("env_spec") {
        json["env_spec"] =
            serde_json::from_str(&quote_non_finite(s)).unwrap_or(Value::String(s.clone()));
    }
    Ok(Meta { path, json, data_format, observation: obs.leaves(), action: act.leaves() })
}

pub fn import(data: &Path, out: &Path, opts: &SimOptions) -> Result<Imported, Error> {
    let meta = read_meta(data)?;
    let task = opts.task.clone().unwrap_or_else(|| {
        meta.json.get("dataset_id").and_then(Value::as_str).unwrap_or("simulation").to_owned()
    });
    let (format, episodes): (String, Box<dyn Iterator<Item = Result<EpisodeLog, Error>>>) =
        match meta.data_format.as_str() {
            "hdf5" => {
                let file = data.join("main_data.hdf5");
                let h = h5::open(&file)?;
                let mut ids: Vec<u64> = h
                    .member_names()
                    .map_err(|e| Error::array(&file, "/", e.to_string()))?
                    .iter()
                    .filter_map(|n| n.strip_prefix("episode_")?.parse().ok())
                    .collect();
                ids.sort_unstable();
                let meta = &meta;
                (
                    "minari-hdf5".into(),
                    Box::new(ids.into_iter().map(move |id| hdf5_episode(&file, &h, id, meta))),
                )
            }
            "arrow" | "parquet" => {
                let mut ids: Vec<(u64, PathBuf)> = std::fs::read_dir(data)
                    .map_err(|e| Error::io(data, e))?
                    .filter_map(|e| e.ok())
                    .filter_map(|e| Some((e.file_name().to_str()?.parse().ok()?, e.path())))
                    .collect();
                ids.sort_unstable();
                let ext = meta.data_format.clone();
                let meta = &meta;
                (
                    format!("minari-{ext}"),
                    Box::new(
                        ids.into_iter().map(move |(id, dir)| arrow_episode(&dir, id, &ext, meta)),
                    ),
                )
            }
            other => {
                return Err(Error::array(
                    &meta.path,
                    "data_format",
                    format!("{other:?}, expected hdf5, arrow or parquet"),
                ))
            }
        };
    let notes = vec![format!("Minari keeps N+1 observations per episode: the last frame of each episode is its final observation")];
    let src = LogSource {
        path: data,
        format: &format.clone(),
        task: &task,
        fps: opts.fps,
        provenance: serde_json::json!({"minari": &meta.json}),
        notes,
    };
    episode::write(out, src, episodes)
}

fn check_final_observation(
    file: &Path,
    place: &str,
    obs: &LogArray,
    steps: usize,
) -> Result<(), Error> {
    if obs.rows != steps + 1 {
        return Err(Error::array(file, place, format!("{} observations for {steps} actions; Minari stores one observation more than actions (N+1)", obs.rows)));
    }
    Ok(())
}

fn hdf5_episode(file: &Path, h: &hdf5::File, id: u64, meta: &Meta) -> Result<EpisodeLog, Error> {
    let name = format!("episode_{id}");
    let g = h.group(&name).map_err(|e| Error::array(file, &name, e.to_string()))?;
    let mut log = EpisodeLog::default();
    let read_space = |leaves: &[Leaf],
                      member: &str,
                      base: &str,
                      prefix: &str,
                      log: &mut EpisodeLog|
     -> Result<(), Error> {
        for leaf in leaves {
            let path = if leaf.path.is_empty() {
                member.to_owned()
            } else {
                format!("{member}/{}", leaf.hdf5_path())
            };
            let ds = h5::dataset(file, &g, &path)?;
            log.insert(
                leaf.column(base, prefix),
                format!("{name}/{path}"),
                h5::read(file, &ds, None)?,
            );
        }
        Ok(())
    };
    read_space(&meta.observation, "observations", "observation.state", "observation", &mut log)?;
    read_space(&meta.action, "actions", "action", "action", &mut log)?;
    for (member, column) in [
        ("rewards", "next.reward"),
        ("terminations", "next.done"),
        ("truncations", "next.truncated"),
    ] {
        let ds = h5::dataset(file, &g, member)?;
        log.insert(column, format!("{name}/{member}"), h5::read(file, &ds, None)?);
    }
    let steps = log.columns["next.reward"].1.rows;
    for (column, (source, a)) in &log.columns {
        if column.starts_with("observation") {
            check_final_observation(file, source, a, steps)?;
        }
    }
    if h5::has(&g, "infos") {
        let infos = g
            .group("infos")
            .map_err(|e| Error::array(file, format!("{name}/infos"), e.to_string()))?;
        for (path, ds) in h5::datasets_below(file, &infos)? {
            log.insert(
                format!("info.{}", path.replace('/', ".")),
                format!("{name}/infos/{path}"),
                h5::read(file, &ds, None)?,
            );
        }
    }
    Ok(log)
}

fn read_episode_batches(dir: &Path, ext: &str) -> Result<RecordBatch, Error> {
    let mut parts: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == ext))
        .collect();
    parts.sort();
    let mut batches = Vec::new();
    for p in &parts {
        let f = File::open(p).map_err(|e| Error::io(p, e))?;
        let bad = |e: String| Error::malformed(p, 0, format!("a Minari {ext} episode file"), e);
        if ext == "arrow" {
            let r =
                arrow::ipc::reader::FileReader::try_new(f, None).map_err(|e| bad(e.to_string()))?;
            for b in r {
                batches.push(b.map_err(|e| bad(e.to_string()))?);
            }
        } else {
            let r = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(f)
                .and_then(|b| b.build())
                .map_err(|e| bad(e.to_string()))?;
            for b in r {
                batches.push(b.map_err(|e| bad(e.to_string()))?);
            }
        }
    }
    let schema = batches
        .first()
        .map(|b| b.schema())
        .ok_or_else(|| Error::array(dir, format!("part-*.{ext}"), "no episode file"))?;
    arrow::compute::concat_batches(&schema, &batches)
        .map_err(|e| Error::array(dir, format!("part-*.{ext}"), e.to_string()))
}

/// The values of a flat Arrow array in its own dtype.
fn flat_values(a: &dyn Array) -> Option<Values> {
    use arrow::datatypes::*;
    Some(match a.data_type() {
        DataType::Float32 => Values::F32(a.as_primitive::<Float32Type>().values().to_vec()),
        DataType::Float64 => Values::F64(a.as_primitive::<Float64Type>().values().to_vec()),
        DataType::Int64 => Values::I64(a.as_primitive::<Int64Type>().values().to_vec()),
        DataType::Int32 => {
            Values::I64(a.as_primitive::<Int32Type>().values().iter().map(|&v| v as i64).collect())
        }
        DataType::Int16 => {
            Values::I64(a.as_primitive::<Int16Type>().values().iter().map(|&v| v as i64).collect())
        }
        DataType::Int8 => {
            Values::I64(a.as_primitive::<Int8Type>().values().iter().map(|&v| v as i64).collect())
        }
        DataType::UInt32 => {
            Values::I64(a.as_primitive::<UInt32Type>().values().iter().map(|&v| v as i64).collect())
        }
        DataType::UInt16 => {
            Values::I64(a.as_primitive::<UInt16Type>().values().iter().map(|&v| v as i64).collect())
        }
        DataType::UInt8 => {
            Values::I64(a.as_primitive::<UInt8Type>().values().iter().map(|&v| v as i64).collect())
        }
        DataType::Boolean => Values::Bool(a.as_boolean().iter().map(|v| v == Some(true)).collect()),
        _ => return None,
    })
}

/// One row-per-step Arrow column (fixed-size lists of numbers, or numbers) with per-row `shape`.
fn column_array(
    file: &Path,
    place: &str,
    a: &ArrayRef,
    shape: Vec<usize>,
) -> Result<LogArray, Error> {
    let bad = |p: String| Error::array(file, place, p);
    let (values, width) = match a.data_type() {
        DataType::FixedSizeList(_, n) => {
            let l = a.as_fixed_size_list();
            (l.values().slice(l.offset() * *n as usize, l.len() * *n as usize), *n as usize)
        }
        DataType::Binary | DataType::LargeBinary => return Err(bad("JPEG-encoded images, which taxel does not decode; write the dataset with jpeg_encoding=False".into())),
        _ => (a.clone(), 1),
    };
    if values.null_count() > 0 {
        return Err(bad(format!("{} null values", values.null_count())));
    }
    let values = flat_values(values.as_ref()).ok_or_else(|| {
        bad(format!("values of type {}, expected numbers or booleans", a.data_type()))
    })?;
    if shape.iter().product::<usize>().max(1) != width {
        return Err(bad(format!(
            "{width} values per row, the space's shape {shape:?} holds {}",
            shape.iter().product::<usize>()
        )));
    }
    let mut dims = vec![a.len()];
    dims.extend(shape);
    Ok(LogArray::new(values, &dims))
}

fn struct_child(file: &Path, place: &str, a: &ArrayRef, step: &Step) -> Result<ArrayRef, Error> {
    let key = match step {
        Step::Key(k) => k.clone(),
        Step::Index(i) => i.to_string(),
    };
    let s = a.as_struct_opt().ok_or_else(|| {
        Error::array(
            file,
            place,
            format!("a {} column, expected a struct for a Dict or Tuple space", a.data_type()),
        )
    })?;
    s.column_by_name(&key)
        .cloned()
        .ok_or_else(|| Error::array(file, format!("{place}.{key}"), "missing"))
}

/// Infos: nested structs of columns, each field's `shape` metadata giving its per-row shape.
fn info_columns(
    file: &Path,
    prefix: &str,
    a: &ArrayRef,
    field: Option<&Field>,
    out: &mut Vec<(String, LogArray)>,
) -> Result<(), Error> {
    if let Some(s) = a.as_struct_opt() {
        for (f, child) in s.fields().iter().zip(s.columns()) {
            info_columns(file, &format!("{prefix}.{}", f.name()), child, Some(f), out)?;
        }
        return Ok(());
    }
    let shape = match field.and_then(|f| f.metadata().get("shape")) {
        Some(s) if !s.is_empty() => s
            .split(',')
            .map(|d| d.trim().parse::<usize>())
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| Error::array(file, prefix, format!("bad shape metadata {s:?}: {e}")))?,
        _ => match a.data_type() {
            DataType::FixedSizeList(_, n) if *n > 1 => vec![*n as usize],
            _ => vec![],
        },
    };
    out.push((prefix.to_owned(), column_array(file, prefix, a, shape)?));
    Ok(())
}

fn arrow_episode(dir: &Path, id: u64, ext: &str, meta: &Meta) -> Result<EpisodeLog, Error> {
    let batch = read_episode_batches(dir, ext)?;
    let rows = batch.num_rows();
    if rows < 2 {
        return Err(Error::array(
            dir,
            "observations",
            format!("{rows} rows; an episode holds at least one step and its final observation"),
        ));
    }
    let steps = rows - 1;
    let column = |name: &str| {
        batch.column_by_name(name).cloned().ok_or_else(|| Error::array(dir, name, "missing"))
    };
    let mut log = EpisodeLog::default();
    let ep = format!("episode {id}");
    for (leaves, member, base, prefix, n) in [
        (&meta.observation, "observations", "observation.state", "observation", rows),
        (&meta.action, "actions", "action", "action", steps),
    ] {
        let top = column(member)?;
        for leaf in leaves.iter() {
            let mut a = top.clone();
            let mut place = member.to_owned();
            for s in &leaf.path {
                a = struct_child(dir, &place, &a, s)?;
                place = leaf.column(member, member);
            }
            let arr = column_array(dir, &place, &a.slice(0, n), leaf.space.shape())?;
            log.insert(leaf.column(base, prefix), format!("{ep}/{place}"), arr);
        }
    }
    for (member, col) in [
        ("rewards", "next.reward"),
        ("terminations", "next.done"),
        ("truncations", "next.truncated"),
    ] {
        let a = column(member)?;
        log.insert(
            col,
            format!("{ep}/{member}"),
            column_array(dir, member, &a.slice(0, steps), vec![])?,
        );
    }
    if let Some(infos) = batch.column_by_name("infos") {
        let mut out = Vec::new();
        info_columns(dir, "info", infos, None, &mut out)?;
        for (c, a) in out {
            log.insert(c.clone(), format!("{ep}/{}", c.replacen("info", "infos", 1)), a);
        }
    }
    Ok(log)
}
