//! Gymnasium spaces as Minari serialises them in `metadata.json`: they name and shape the
//! dataset features, and say where each leaf lives in the HDF5 groups or Arrow structs.

use std::path::Path;

use serde_json::Value;

use crate::Error;

#[derive(Clone, Debug, PartialEq)]
pub enum Space {
    Box { dtype: String, shape: Vec<usize> },
    Discrete,
    MultiDiscrete { shape: Vec<usize> },
    MultiBinary { shape: Vec<usize> },
    Dict(Vec<(String, Space)>),
    Tuple(Vec<Space>),
}

/// One array of a space: its path of Dict keys / Tuple indices, and its per-step shape.
#[derive(Clone, Debug, PartialEq)]
pub struct Leaf {
    pub path: Vec<Step>,
    pub space: Space,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Step {
    Key(String),
    Index(usize),
}

impl Space {
    /// Parses a space from its Minari JSON (`which` names it in errors: "observation_space").
    pub fn parse(v: &Value, file: &Path, which: &str) -> Result<Self, Error> {
        let bad = |problem: String| Error::array(file, which, problem);
        let kind = v
            .get("type")
            .and_then(Value::as_str)
            .ok_or_else(|| bad(format!("a space without a \"type\": {v}")))?;
        let shape = || -> Result<Vec<usize>, Error> {
            serde_json::from_value(v.get("shape").cloned().unwrap_or(Value::Array(vec![])))
                .map_err(|e| bad(format!("{kind} space with a bad shape: {e}")))
        };
        Ok(match kind {
            "Box" => Space::Box { dtype: v.get("dtype").and_then(Value::as_str).unwrap_or("float32").to_owned(), shape: shape()? },
            "Discrete" => Space::Discrete,
            "MultiDiscrete" => {
                // Minari stores `nvec`, whose shape is the space's.
                let nvec = v.get("nvec").and_then(Value::as_array).map(|a| vec![a.len()]);
                Space::MultiDiscrete { shape: nvec.map_or_else(shape, Ok)? }
            }
            "MultiBinary" => Space::MultiBinary { shape: shape()? },
            "Dict" => {
                let subs = v.get("subspaces").and_then(Value::as_object).ok_or_else(|| bad("a Dict space without subspaces".into()))?;
                let mut out = Vec::new();
                for (k, s) in subs {
                    out.push((k.clone(), Space::parse(s, file, &format!("{which}.{k}"))?));
                }
                Space::Dict(out)
            }
            "Tuple" => {
                let subs = v.get("subspaces").and_then(Value::as_array).ok_or_else(|| bad("a Tuple space without subspaces".into()))?;
                let mut out = Vec::new();
                for (i, s) in subs.iter().enumerate() {
                    out.push(Space::parse(s, file, &format!("{which}.{i}"))?);
                }
                Space::Tuple(out)
            }
            other => {
                return Err(bad(format!(
                    "unknown space type {other:?} (taxel reads Box, Discrete, MultiDiscrete, MultiBinary, Dict and Tuple)"
                )))
            }
        })
    }

    /// The arrays of this space, depth first in the order of the metadata.
    pub fn leaves(&self) -> Vec<Leaf> {
        let mut out = Vec::new();
        self.collect(&mut Vec::new(), &mut out);
        out
    }

    fn collect(&self, path: &mut Vec<Step>, out: &mut Vec<Leaf>) {
        match self {
            Space::Dict(subs) => subs.iter().for_each(|(k, s)| {
                path.push(Step::Key(k.clone()));
                s.collect(path, out);
                path.pop();
            }),
            Space::Tuple(subs) => subs.iter().enumerate().for_each(|(i, s)| {
                path.push(Step::Index(i));
                s.collect(path, out);
                path.pop();
            }),
            leaf => out.push(Leaf { path: path.clone(), space: leaf.clone() }),
        }
    }

    /// The per-step shape of a leaf.
    pub fn shape(&self) -> Vec<usize> {
        match self {
            Space::Box { shape, .. }
            | Space::MultiDiscrete { shape }
            | Space::MultiBinary { shape } => shape.clone(),
            _ => vec![],
        }
    }
}

impl Leaf {
    /// The dataset column: `base` for a plain space (`observation.state`, `action`), else the
    /// base's prefix and the path (`observation.touch.0`).
    pub fn column(&self, base: &str, prefix: &str) -> String {
        if self.path.is_empty() {
            return base.to_owned();
        }
        let mut c = prefix.to_owned();
        for s in &self.path {
            c.push('.');
            match s {
                Step::Key(k) => c.push_str(k),
                Step::Index(i) => c.push_str(&i.to_string()),
            }
        }
        c
    }

    /// The HDF5 path below the episode's group member (`touch/_index_0`, as Minari writes tuples).
    pub fn hdf5_path(&self) -> String {
        self.path
            .iter()
            .map(|s| match s {
                Step::Key(k) => k.clone(),
                Step::Index(i) => format!("_index_{i}"),
            })
            .collect::<Vec<_>>()
            .join("/")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dict_of_tuple_gives_paths_columns_and_hdf5_groups() {
        let v: Value = serde_json::from_str(
            r#"{"type":"Dict","subspaces":{"pos":{"type":"Box","dtype":"float32","shape":[2]},
                "touch":{"type":"Tuple","subspaces":[{"type":"Box","dtype":"float64","shape":[3]},{"type":"Discrete","n":4}]}}}"#,
        )
        .unwrap();
        let s = Space::parse(&v, Path::new("m.json"), "observation_space").unwrap();
        let leaves = s.leaves();
        let cols: Vec<String> =
            leaves.iter().map(|l| l.column("observation.state", "observation")).collect();
        assert_eq!(cols, ["observation.pos", "observation.touch.0", "observation.touch.1"]);
        assert_eq!(leaves[2].hdf5_path(), "touch/_index_1");
        assert_eq!(leaves[1].space.shape(), vec![3]);
    }

    #[test]
    fn unknown_space_type_is_named() {
        let v: Value = serde_json::from_str(
            r#"{"type":"Dict","subspaces":{"text":{"type":"Text","max_length":8}}}"#,
        )
        .unwrap();
        let e =
            Space::parse(&v, Path::new("meta.json"), "observation_space").unwrap_err().to_string();
        assert!(
            e.contains("meta.json")
                && e.contains("observation_space.text")
                && e.contains("\"Text\""),
            "{e}"
        );
    }
}
