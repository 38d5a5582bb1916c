//! `taxel affordance import`: a lab's explorations as they usually sit on disk (one folder per
//! trial, as Where2Act and VPG keep them) into an exploration dataset.
//!
//! ```text
//! DIR/<trial>/image.png      the top-down picture before acting, RGB, 88 × 88
//! DIR/<trial>/record.json    {"object_id": 3, "shape": "T", "config": 1, "order": 0,
//!                             "point": [u, v], "action": "grasp", "success": true,
//!                             "tactile": [192 values] | "tactile_readings": [[96], [96], [96]],
//!                             "ft": [fx, fy, fz, tx, ty, tz], "why": "..."}
//!   (or record.csv: a header line of the same keys and one line of values; lists as numbers
//!    separated by spaces)
//! DIR/<trial>/region_object.png, region_grasp.png, region_push_translate.png,
//!   region_push_cw.png, region_push_ccw.png   optional ground-truth masks (grey, 88 × 88)
//! ```
//!
//! Trials are grouped into episodes by (object_id, config) and ordered by `order` (else by folder
//! name). `tactile_readings` are three successive readings, turned into their temporal
//! difference; `why` is optional. Every problem names the trial and the field.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Serialize;
use serde_json::Value;
use taxel_datasets::Written;

use crate::error::{Error, TrialProblem};
use crate::exploration::{
    self, ActionType, Exploration, ObjectEpisode, Regions, PADS, SIDE, TACTILE,
};
use crate::image::decode_square_png;

#[derive(Debug, Serialize)]
pub struct Imported {
    pub written: Written,
    pub trials: usize,
    pub episodes: usize,
    pub with_regions: bool,
}

fn problem(trial: &Path, field: &str, problem: TrialProblem) -> Error {
    Error::Trial { trial: trial.to_owned(), field: field.to_owned(), problem }
}

/// A record.csv as JSON: its header's keys with the one line's values (numbers, lists of
/// numbers separated by spaces, true/false, or text).
fn csv_record(text: &str) -> Result<serde_json::Map<String, Value>, String> {
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let (header, values) = (
        lines.next().ok_or("an empty file")?,
        lines.next().ok_or("a header without a line of values")?,
    );
    let (keys, cells): (Vec<&str>, Vec<&str>) =
        (header.split(',').map(str::trim).collect(), values.split(',').map(str::trim).collect());
    if keys.len() != cells.len() {
        return Err(format!("{} keys and {} values", keys.len(), cells.len()));
    }
    Ok(keys
        .into_iter()
        .zip(cells)
        .map(|(k, c)| {
            let numbers: Option<Vec<f64>> = c.split_whitespace().map(|x| x.parse().ok()).collect();
            let v = match (c, numbers) {
                ("true", _) => Value::Bool(true),
                ("false", _) => Value::Bool(false),
                (_, Some(n))
                    if n.len() == 1 && !k.contains("point") && !matches!(k, "tactile" | "ft") =>
                {
                    serde_json::json!(n[0])
                }
                (_, Some(n)) if !n.is_empty() => serde_json::json!(n),
                _ => Value::String(c.to_owned()),
            };
            (k.to_owned(), v)
        })
        .collect())
}

fn numbers(
    trial: &Path,
    record: &serde_json::Map<String, Value>,
    field: &str,
    expected: usize,
) -> Result<Vec<f32>, Error> {
    let v = record.get(field).ok_or_else(|| problem(trial, field, TrialProblem::Missing))?;
    let list = v.as_array().ok_or_else(|| {
        problem(
            trial,
            field,
            TrialProblem::Type { expected: "a list of numbers", found: v.to_string() },
        )
    })?;
    let values: Option<Vec<f32>> = list.iter().map(|x| x.as_f64().map(|f| f as f32)).collect();
    let values = values.ok_or_else(|| {
        problem(trial, field, TrialProblem::Type { expected: "numbers", found: v.to_string() })
    })?;
    if values.len() != expected {
        return Err(problem(trial, field, TrialProblem::Length { found: values.len(), expected }));
    }
    Ok(values)
}

fn mask(trial: &Path, name: &str) -> Result<Option<Vec<bool>>, Error> {
    let file = trial.join(format!("{name}.png"));
    if !file.is_file() {
        return Ok(None);
    }
    let bytes = std::fs::read(&file).map_err(|e| problem(trial, name, TrialProblem::Io(e)))?;
    let grey = decode_square_png(&bytes, SIDE, 1)
        .map_err(|e| problem(trial, name, TrialProblem::Image(e)))?;
    Ok(Some(grey.into_iter().map(|p| p > 127).collect()))
}

/// One trial: (object id, config, shape, order, the exploration, its masks).
type Trial = (i64, i64, String, f64, Exploration, Option<Regions>);

fn trial(dir: &Path) -> Result<Trial, Error> {
    let (json, csv) = (dir.join("record.json"), dir.join("record.csv"));
    let record: serde_json::Map<String, Value> = if json.is_file() {
        let text = std::fs::read_to_string(&json)
            .map_err(|e| problem(dir, "record.json", TrialProblem::Io(e)))?;
        match serde_json::from_str(&text) {
            Ok(Value::Object(m)) => m,
            Ok(other) => {
                return Err(problem(
                    dir,
                    "record.json",
                    TrialProblem::Type { expected: "an object", found: other.to_string() },
                ))
            }
            Err(e) => return Err(problem(dir, "record.json", TrialProblem::Json(e.to_string()))),
        }
    } else if csv.is_file() {
        let text = std::fs::read_to_string(&csv)
            .map_err(|e| problem(dir, "record.csv", TrialProblem::Io(e)))?;
        csv_record(&text).map_err(|e| problem(dir, "record.csv", TrialProblem::Csv(e)))?
    } else {
        return Err(problem(dir, "record.json", TrialProblem::Missing));
    };
    let int = |field: &str| -> Result<i64, Error> {
        let v = record.get(field).ok_or_else(|| problem(dir, field, TrialProblem::Missing))?;
        v.as_i64().or_else(|| v.as_f64().filter(|f| f.fract() == 0.0).map(|f| f as i64)).ok_or_else(
            || {
                problem(
                    dir,
                    field,
                    TrialProblem::Type { expected: "an integer", found: v.to_string() },
                )
            },
        )
    };
    let (object_id, config) = (int("object_id")?, int("config")?);
    let text = |field: &str| {
        record.get(field).map(|v| v.as_str().map(str::to_owned).unwrap_or_else(|| v.to_string()))
    };
    let shape = text("shape").ok_or_else(|| problem(dir, "shape", TrialProblem::Missing))?;
    let action_name =
        text("action").ok_or_else(|| problem(dir, "action", TrialProblem::Missing))?;
    let action = ActionType::parse(&action_name)
        .ok_or_else(|| problem(dir, "action", TrialProblem::Action(action_name.clone())))?;
    let success = match record.get("success") {
        Some(Value::Bool(b)) => *b,
        Some(v) if v.as_f64() == Some(0.0) || v.as_f64() == Some(1.0) => v.as_f64() == Some(1.0),
        Some(v) => {
            return Err(problem(
                dir,
                "success",
                TrialProblem::Type { expected: "true or false", found: v.to_string() },
            ))
        }
        None => return Err(problem(dir, "success", TrialProblem::Missing)),
    };
    let point = numbers(dir, &record, "point", 2)?;
    let tactile = if record.contains_key("tactile") || !record.contains_key("tactile_readings") {
        numbers(dir, &record, "tactile", TACTILE)?
    } else {
        let readings = record
            .get("tactile_readings")
            .and_then(Value::as_array)
            .filter(|r| r.len() == 3)
            .ok_or_else(|| {
                problem(
                    dir,
                    "tactile_readings",
                    TrialProblem::Length {
                        found: record["tactile_readings"].as_array().map_or(0, Vec::len),
                        expected: 3,
                    },
                )
            })?;
        let mut r = Vec::with_capacity(3);
        for (k, reading) in readings.iter().enumerate() {
            let mut m = serde_json::Map::new();
            m.insert("reading".into(), reading.clone());
            r.push(numbers(dir, &m, "reading", PADS).map_err(|_| {
                problem(
                    dir,
                    &format!("tactile_readings[{k}]"),
                    TrialProblem::Length {
                        found: reading.as_array().map_or(0, Vec::len),
                        expected: PADS,
                    },
                )
            })?);
        }
        r[2].iter()
            .zip(&r[1])
            .map(|(a, b)| a - b)
            .chain(r[1].iter().zip(&r[0]).map(|(a, b)| a - b))
            .collect()
    };
    let ft: [f32; 6] = numbers(dir, &record, "ft", 6)?.try_into().expect("six values");
    let order = record.get("order").and_then(Value::as_f64).unwrap_or(f64::NAN);
    let image_file = dir.join("image.png");
    let bytes =
        std::fs::read(&image_file).map_err(|e| problem(dir, "image.png", TrialProblem::Io(e)))?;
    let image = decode_square_png(&bytes, SIDE, 3)
        .map_err(|e| problem(dir, "image.png", TrialProblem::Image(e)))?;
    let why = text("why").unwrap_or_default();
    let masks = (
        mask(dir, "region_object")?,
        ActionType::ALL
            .iter()
            .map(|a| mask(dir, &format!("region_{}", a.name())))
            .collect::<Result<Vec<_>, _>>()?,
    );
    let regions = match masks {
        (Some(object), affordances) if affordances.iter().all(Option::is_some) => Some(Regions {
            object,
            affordances: affordances
                .into_iter()
                .map(|m| m.expect("checked"))
                .collect::<Vec<_>>()
                .try_into()
                .expect("four masks"),
        }),
        _ => None,
    };
    Ok((
        object_id,
        config,
        shape,
        order,
        Exploration { image, point: [point[0], point[1]], action, tactile, ft, success, why },
        regions,
    ))
}

pub fn import(dir: &Path, out: &Path) -> Result<Imported, Error> {
    let read = std::fs::read_dir(dir).map_err(|e| taxel_datasets::Error::io(dir, e))?;
    let mut trials: Vec<PathBuf> =
        read.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.is_dir()).collect();
    trials.sort();
    if trials.is_empty() {
        return Err(Error::NoTrials { dir: dir.to_owned() });
    }
    // Per (object, configuration): the shape, the explorations in order, the regions.
    type Trials = (String, Vec<(f64, usize, Exploration)>, Option<Regions>);
    let mut episodes: BTreeMap<(i64, i64), Trials> = BTreeMap::new();
    for (k, t) in trials.iter().enumerate() {
        let (object, config, shape, order, x, regions) = trial(t)?;
        let entry = episodes.entry((object, config)).or_insert_with(|| (shape, Vec::new(), None));
        entry.1.push((order, k, x));
        if regions.is_some() {
            entry.2 = regions;
        }
    }
    let n_trials = trials.len();
    let episodes: Vec<ObjectEpisode> = episodes
        .into_iter()
        .map(|((object_id, config), (shape, mut xs, regions))| {
            xs.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            ObjectEpisode {
                object_id,
                shape,
                config,
                explorations: xs.into_iter().map(|(_, _, x)| x).collect(),
                regions,
            }
        })
        .collect();
    let with_regions = episodes.iter().all(|e| e.regions.is_some());
    let written = exploration::write(
        out,
        &episodes,
        &format!(
            "imported from {}",
            dir.file_name()
                .map_or_else(|| dir.display().to_string(), |n| n.to_string_lossy().into_owned())
        ),
        vec![(
            "import",
            serde_json::json!({"from": dir.display().to_string(), "trials": n_trials}),
        )],
    )?;
    Ok(Imported { written, trials: n_trials, episodes: episodes.len(), with_regions })
}
