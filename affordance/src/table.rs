//! `taxel auroc`: the AUROC and ROC curve of any table of scores and labels, CSV or Parquet.

use std::fs::File;
use std::path::Path;
use std::sync::Arc;

use arrow::array::{Array, ArrayRef, AsArray, RecordBatch};
use arrow::compute::cast;
use arrow::datatypes::DataType;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use serde::Serialize;

use crate::auroc::{counts_and_roc, Roc};
use crate::error::{Error, TableProblem};

#[derive(Debug, Serialize)]
pub struct TableAuroc {
    pub auroc: f64,
    pub positives: u64,
    pub negatives: u64,
    pub roc: Roc,
}

fn batches(path: &Path) -> Result<Vec<RecordBatch>, TableProblem> {
    let read = |e: &dyn std::fmt::Display| TableProblem::Read(e.to_string());
    let file = File::open(path).map_err(|e| read(&e))?;
    if path.extension().and_then(|e| e.to_str()) == Some("csv") {
        let (schema, _) = arrow::csv::reader::Format::default()
            .with_header(true)
            .infer_schema(File::open(path).map_err(|e| read(&e))?, None)
            .map_err(|e| read(&e))?;
        let reader = arrow::csv::ReaderBuilder::new(Arc::new(schema))
            .with_header(true)
            .build(file)
            .map_err(|e| read(&e))?;
        reader.collect::<Result<_, _>>().map_err(|e| read(&e))
    } else {
        let reader = ParquetRecordBatchReaderBuilder::try_new(file)
            .map_err(|e| read(&e))?
            .build()
            .map_err(|e| read(&e))?;
        reader.collect::<Result<_, _>>().map_err(|e| read(&e))
    }
}

fn column(batches: &[RecordBatch], name: &str) -> Result<Vec<ArrayRef>, TableProblem> {
    batches
        .iter()
        .map(|b| {
            b.column_by_name(name).cloned().ok_or_else(|| TableProblem::NoColumn {
                column: name.to_owned(),
                columns: b.schema().fields().iter().map(|f| f.name().clone()).collect(),
            })
        })
        .collect()
}

/// The AUROC of column `score` against column `label` of a CSV or Parquet file.
pub fn auroc_of_table(path: &Path, score: &str, label: &str) -> Result<TableAuroc, Error> {
    let at = |problem| Error::Table { path: path.to_owned(), problem };
    let all = batches(path).map_err(at)?;
    let (mut scores, mut labels) = (Vec::new(), Vec::new());
    for array in column(&all, score).map_err(at)? {
        let f = cast(&array, &DataType::Float64).map_err(|_| {
            at(TableProblem::NotNumbers {
                column: score.to_owned(),
                dtype: array.data_type().clone(),
            })
        })?;
        let f = f.as_primitive::<arrow::datatypes::Float64Type>();
        if let Some(row) = (0..f.len()).find(|&r| f.is_null(r)) {
            return Err(at(TableProblem::Null {
                column: score.to_owned(),
                row: scores.len() + row,
            }));
        }
        scores.extend(f.values().iter().copied());
    }
    for array in column(&all, label).map_err(at)? {
        let base = labels.len();
        let f = cast(&array, &DataType::Float64).map_err(|_| {
            at(TableProblem::NotNumbers {
                column: label.to_owned(),
                dtype: array.data_type().clone(),
            })
        })?;
        let f = f.as_primitive::<arrow::datatypes::Float64Type>();
        for r in 0..f.len() {
            match (f.is_null(r), f.value(r)) {
                (true, _) => {
                    return Err(at(TableProblem::Null { column: label.to_owned(), row: base + r }))
                }
                (false, 1.0) => labels.push(true),
                (false, 0.0) => labels.push(false),
                (false, v) => {
                    return Err(at(TableProblem::Label {
                        column: label.to_owned(),
                        row: base + r,
                        value: v.to_string(),
                    }))
                }
            }
        }
    }
    let (c, roc) = counts_and_roc(&scores, &labels)?;
    Ok(TableAuroc { auroc: c.auroc(), positives: c.positives, negatives: c.negatives, roc })
}
