//! Field paths into topic-table rows: `wrench.force.{x,y,z}`, `sensors[0].forces[*].z`,
//! `pose.position` (every numeric field below), `data` (a Float32MultiArray's values). A path
//! must give the same number of values on every row: that block is the feature.

use arrow::array::{Array, ArrayRef, AsArray, UInt32Array};
use arrow::datatypes::{DataType, Fields};
use taxel_datasets::columns::ColumnError;
use taxel_topics::reader::nearest;

#[derive(Clone, Debug, PartialEq)]
pub enum Seg {
    Field(String),
    /// `{x,y,z}`: several fields side by side.
    Fields(Vec<String>),
    /// `[i]`
    Index(usize),
    /// `[*]`
    All,
}

/// Why a field path does not parse.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SyntaxError {
    #[error("{path:?}: a `{open}` without its `{close}`")]
    Unclosed { path: String, open: char, close: char },
    #[error("{path:?}: [{inside}] is not an index or *")]
    Index { path: String, inside: String },
    #[error("an empty field path")]
    Empty,
    #[error("{path:?} must start with a field name")]
    NoField { path: String },
}

pub fn parse(path: &str) -> Result<Vec<Seg>, SyntaxError> {
    let mut segs = Vec::new();
    let mut rest = path.trim();
    while !rest.is_empty() {
        if let Some(r) = rest.strip_prefix('.') {
            rest = r;
            continue;
        }
        if let Some(r) = rest.strip_prefix('[') {
            let (inside, after) = r.split_once(']').ok_or_else(|| SyntaxError::Unclosed {
                path: path.to_owned(),
                open: '[',
                close: ']',
            })?;
            segs.push(if inside.trim() == "*" {
                Seg::All
            } else {
                Seg::Index(inside.trim().parse().map_err(|_| SyntaxError::Index {
                    path: path.to_owned(),
                    inside: inside.to_owned(),
                })?)
            });
            rest = after;
        } else if let Some(r) = rest.strip_prefix('{') {
            let (inside, after) = r.split_once('}').ok_or_else(|| SyntaxError::Unclosed {
                path: path.to_owned(),
                open: '{',
                close: '}',
            })?;
            segs.push(Seg::Fields(inside.split(',').map(|f| f.trim().to_owned()).collect()));
            rest = after;
        } else {
            let end = rest.find(['.', '[', '{']).unwrap_or(rest.len());
            segs.push(Seg::Field(rest[..end].to_owned()));
            rest = &rest[end..];
        }
    }
    match segs.first() {
        None => Err(SyntaxError::Empty),
        Some(Seg::Field(_)) => Ok(segs),
        Some(_) => Err(SyntaxError::NoField { path: path.to_owned() }),
    }
}

/// Why a path does not apply to a row: where (`at`, the path up to there) and what was wrong.
#[derive(Debug, thiserror::Error)]
#[error("at `{}`: {problem}", if .at.is_empty() { "." } else { .at.as_str() })]
pub struct PathError {
    pub at: String,
    pub problem: PathProblem,
}

#[derive(Debug, thiserror::Error)]
pub enum PathProblem {
    #[error("a {dtype} value has no fields")]
    NotStruct { dtype: DataType },
    #[error("no field {name:?}; nearest: {}", .nearest.join(", "))]
    NoField { name: String, nearest: Vec<String> },
    #[error("{seg} on a {dtype} value, not a list")]
    NotList { seg: String, dtype: DataType },
    #[error("[{index}] past the end of a list of {len} in row {row}")]
    PastEnd { index: usize, len: usize, row: usize },
    #[error("lists of different lengths ({first} in row 0, {other} in row {row})")]
    Ragged { first: usize, other: usize, row: usize },
    #[error("fields with different numbers of values")]
    UnevenFields,
    #[error(transparent)]
    Values(#[from] ColumnError),
    #[error(transparent)]
    Arrow(#[from] arrow::error::ArrowError),
}

/// Values of one path: `rows × width`, row-major, as f64.
#[derive(Debug, PartialEq)]
pub struct Block {
    pub values: Vec<f64>,
    pub width: usize,
}

/// Columns of values, each holding `per_row` consecutive elements per row.
struct Partial {
    columns: Vec<ArrayRef>,
    per_row: usize,
}

fn field_names(f: &Fields) -> Vec<&str> {
    f.iter().map(|f| f.name().as_str()).collect()
}

/// Applies `segs` to the rows of `root` (a struct array of a table's columns).
pub fn extract(root: &ArrayRef, segs: &[Seg]) -> Result<Block, PathError> {
    let rows = root.len();
    let mut p = Partial { columns: vec![root.clone()], per_row: 1 };
    let mut at = String::new();
    for seg in segs {
        let mut next = Vec::new();
        let mut per_row = p.per_row;
        for col in &p.columns {
            match seg {
                Seg::Field(_) | Seg::Fields(_) => {
                    let names: Vec<&String> = match seg {
                        Seg::Field(n) => vec![n],
                        Seg::Fields(ns) => ns.iter().collect(),
                        _ => unreachable!(),
                    };
                    let s = col.as_struct_opt().ok_or_else(|| PathError {
                        at: at.clone(),
                        problem: PathProblem::NotStruct { dtype: col.data_type().clone() },
                    })?;
                    for n in names {
                        let child = s.column_by_name(n).ok_or_else(|| PathError {
                            at: at.clone(),
                            problem: PathProblem::NoField {
                                name: n.clone(),
                                nearest: nearest(n, field_names(s.fields())),
                            },
                        })?;
                        next.push(child.clone());
                    }
                }
                Seg::Index(i) => next.push(take_index(col, *i, &at)?),
                Seg::All => {
                    let (values, n) = flatten_list(col, p.per_row, &at)?;
                    per_row = p.per_row * n;
                    next.push(values);
                }
            }
        }
        at.push_str(&seg_text(seg));
        p = Partial { columns: next, per_row };
    }
    // A struct or a fixed-size list at the end: every number below it.
    let mut leaves = Vec::new();
    let mut per_row = p.per_row;
    for col in p.columns {
        let (cols, k) = leaf_columns(&col, p.per_row, &at)?;
        per_row = k;
        leaves.extend(cols);
    }
    let width = per_row * leaves.len();
    let mut values = vec![0.0; rows * width];
    for (c, leaf) in leaves.iter().enumerate() {
        let v = numbers(leaf, &at)?;
        for (e, x) in v.into_iter().enumerate() {
            let (row, k) = (e / per_row, e % per_row);
            values[row * width + k * leaves.len() + c] = x;
        }
    }
    Ok(Block { values, width })
}

fn seg_text(seg: &Seg) -> String {
    match seg {
        Seg::Field(n) => format!(".{n}"),
        Seg::Fields(ns) => format!(".{{{}}}", ns.join(",")),
        Seg::Index(i) => format!("[{i}]"),
        Seg::All => "[*]".into(),
    }
}

/// Element `i` of every list (each of the `per_row` elements of a row is a list).
fn take_index(col: &ArrayRef, i: usize, at: &str) -> Result<ArrayRef, PathError> {
    let bad = |problem| PathError { at: at.to_owned(), problem };
    let (offsets, values): (Vec<usize>, ArrayRef) = list_parts(col).ok_or_else(|| {
        bad(PathProblem::NotList { seg: format!("[{i}]"), dtype: col.data_type().clone() })
    })?;
    let mut idx = Vec::with_capacity(offsets.len() - 1);
    for (r, w) in offsets.windows(2).enumerate() {
        if i >= w[1] - w[0] {
            return Err(bad(PathProblem::PastEnd { index: i, len: w[1] - w[0], row: r }));
        }
        idx.push((w[0] + i) as u32);
    }
    arrow::compute::take(values.as_ref(), &UInt32Array::from(idx), None).map_err(|e| bad(e.into()))
}

fn list_parts(col: &ArrayRef) -> Option<(Vec<usize>, ArrayRef)> {
    match col.data_type() {
        DataType::List(_) => {
            let l = col.as_list::<i32>();
            Some((l.value_offsets().iter().map(|&o| o as usize).collect(), l.values().clone()))
        }
        DataType::LargeList(_) => {
            let l = col.as_list::<i64>();
            Some((l.value_offsets().iter().map(|&o| o as usize).collect(), l.values().clone()))
        }
        DataType::FixedSizeList(_, n) => {
            let l = col.as_fixed_size_list();
            let n = *n as usize;
            Some(((0..=l.len()).map(|r| (r + l.offset()) * n).collect(), l.values().clone()))
        }
        _ => None,
    }
}

/// The elements of every list, which must all be as long: (values, length).
fn flatten_list(col: &ArrayRef, per_row: usize, at: &str) -> Result<(ArrayRef, usize), PathError> {
    let bad = |problem| PathError { at: at.to_owned(), problem };
    let (offsets, values) = list_parts(col).ok_or_else(|| {
        bad(PathProblem::NotList { seg: "[*]".into(), dtype: col.data_type().clone() })
    })?;
    let lens: Vec<usize> = offsets.windows(2).map(|w| w[1] - w[0]).collect();
    let n = lens.first().copied().unwrap_or(0);
    if let Some((r, l)) = lens.iter().enumerate().find(|(_, &l)| l != n) {
        return Err(bad(PathProblem::Ragged { first: n, other: *l, row: r / per_row.max(1) }));
    }
    Ok((values.slice(offsets[0], offsets[offsets.len() - 1] - offsets[0]), n))
}

/// Below a struct or a list at the end of a path: its numeric leaves, depth first.
fn leaf_columns(
    col: &ArrayRef,
    per_row: usize,
    at: &str,
) -> Result<(Vec<ArrayRef>, usize), PathError> {
    match col.data_type() {
        DataType::Struct(_) => {
            let s = col.as_struct();
            let mut out = Vec::new();
            let mut k = per_row;
            for c in s.columns() {
                if matches!(
                    c.data_type(),
                    DataType::Utf8
                        | DataType::LargeUtf8
                        | DataType::Binary
                        | DataType::LargeBinary
                        | DataType::Timestamp(..)
                ) {
                    continue;
                }
                let (cols, kk) = leaf_columns(c, per_row, at)?;
                if !out.is_empty() && kk != k {
                    return Err(PathError {
                        at: at.to_owned(),
                        problem: PathProblem::UnevenFields,
                    });
                }
                k = kk;
                out.extend(cols);
            }
            Ok((out, k))
        }
        DataType::List(_) | DataType::LargeList(_) | DataType::FixedSizeList(..) => {
            let (values, n) = flatten_list(col, per_row, at)?;
            leaf_columns(&values, per_row * n, at)
        }
        _ => Ok((vec![col.clone()], per_row)),
    }
}

/// Every value of a flat numeric column as f64 (nulls refused: never silent zeros).
fn numbers(a: &ArrayRef, at: &str) -> Result<Vec<f64>, PathError> {
    let mut v = Vec::with_capacity(a.len());
    taxel_datasets::columns::append_f64(a.as_ref(), 1, &mut v)
        .map_err(|e| PathError { at: at.to_owned(), problem: e.into() })?;
    Ok(v)
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use arrow::array::{Float32Array, ListArray, StructArray};
    use arrow::datatypes::Field;

    use super::*;

    #[test]
    fn parses_fields_indices_wildcards_and_groups() {
        assert_eq!(
            parse("sensors[0].forces[*].{x, y,z}").unwrap(),
            vec![
                Seg::Field("sensors".into()),
                Seg::Index(0),
                Seg::Field("forces".into()),
                Seg::All,
                Seg::Fields(vec!["x".into(), "y".into(), "z".into()])
            ]
        );
        assert!(matches!(parse("a["), Err(SyntaxError::Unclosed { .. })));
        assert!(matches!(parse("a[x]"), Err(SyntaxError::Index { .. })));
        assert!(matches!(parse("[0].x"), Err(SyntaxError::NoField { .. })));
    }

    /// Rows of {v: [{x, y}, {x, y}]}: `v[*].{x,y}` interleaves per element, `v[1].y` picks one.
    #[test]
    fn wildcards_interleave_per_element() {
        let xs = Arc::new(Float32Array::from(vec![1.0, 2.0, 3.0, 4.0]));
        let ys = Arc::new(Float32Array::from(vec![10.0, 20.0, 30.0, 40.0]));
        let item = StructArray::from(vec![
            (Arc::new(Field::new("x", DataType::Float32, false)), xs as ArrayRef),
            (Arc::new(Field::new("y", DataType::Float32, false)), ys as ArrayRef),
        ]);
        let field = Arc::new(Field::new("item", item.data_type().clone(), false));
        let list = ListArray::new(
            field,
            arrow::buffer::OffsetBuffer::from_lengths([2, 2]),
            Arc::new(item),
            None,
        );
        let root: ArrayRef = Arc::new(StructArray::from(vec![(
            Arc::new(Field::new("v", list.data_type().clone(), false)),
            Arc::new(list) as ArrayRef,
        )]));
        let b = extract(&root, &parse("v[*].{x,y}").unwrap()).unwrap();
        assert_eq!((b.width, b.values), (4, vec![1.0, 10.0, 2.0, 20.0, 3.0, 30.0, 4.0, 40.0]));
        let b = extract(&root, &parse("v[1].y").unwrap()).unwrap();
        assert_eq!((b.width, b.values), (1, vec![20.0, 40.0]));
        let b = extract(&root, &parse("v").unwrap()).unwrap();
        assert_eq!(b.width, 4, "a list of structs at the end: every number below it");
        let e = extract(&root, &parse("v[*].w").unwrap()).unwrap_err();
        assert!(
            matches!(&e.problem, PathProblem::NoField { nearest, .. } if nearest[0] == "x"),
            "{e}"
        );
        let e = extract(&root, &parse("v[2]").unwrap()).unwrap_err();
        assert!(matches!(e.problem, PathProblem::PastEnd { index: 2, len: 2, row: 0 }), "{e}");
    }
}
