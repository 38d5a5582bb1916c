//! Comparing topic tables with the fixtures' truth files (decoded by the reference libraries).
#![allow(dead_code)]

use std::fs::File;
use std::path::Path;

use arrow::array::{Array, AsArray, RecordBatch};
use arrow::datatypes::{
    DataType, Float32Type, Float64Type, Int16Type, Int32Type, Int64Type, Int8Type, UInt16Type,
    UInt32Type, UInt64Type, UInt8Type,
};
use base64::Engine;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use serde_json::Value;

// `tests/fixtures/` and the folders of `../shared/fixtures/`, for the tests that `use common::*`.
#[allow(unused_imports)] // each test file uses its own part of this module
pub use taxel_test_support::{fixtures, load_json, shared};

pub fn read_table(path: &Path) -> RecordBatch {
    let f = File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let builder = ParquetRecordBatchReaderBuilder::try_new(f).unwrap();
    let schema = builder.schema().clone();
    let batches: Vec<RecordBatch> = builder.build().unwrap().map(Result::unwrap).collect();
    arrow::compute::concat_batches(&schema, &batches).unwrap()
}

fn truth_ns(v: &Value) -> Option<i64> {
    let o = v.as_object()?;
    let (s, n) = match (o.get("sec"), o.get("nanosec"), o.get("secs"), o.get("nsecs")) {
        (Some(s), Some(n), _, _) | (_, _, Some(s), Some(n)) => (s.as_i64()?, n.as_i64()?),
        _ => return None,
    };
    Some(s * 1_000_000_000 + n)
}

fn float_of(v: &Value) -> Option<f64> {
    match v {
        Value::Number(n) => n.as_f64(),
        Value::String(s) if s == "NaN" => Some(f64::NAN),
        Value::String(s) if s == "Infinity" => Some(f64::INFINITY),
        Value::String(s) if s == "-Infinity" => Some(f64::NEG_INFINITY),
        _ => None,
    }
}

/// Checks row `row` of `array` against a truth value, following the truth conventions of
/// tests/fixtures/README.md (section 3).
pub fn compare(array: &dyn Array, row: usize, expected: &Value, path: &str) -> Result<(), String> {
    let fail = |got: String| Err(format!("{path}: got {got}, truth {expected}"));
    macro_rules! int {
        ($t:ty) => {{
            let got = array.as_primitive::<$t>().value(row);
            let want = expected
                .as_i64()
                .map(|v| v as i128)
                .or_else(|| expected.as_u64().map(|v| v as i128));
            if want != Some(got as i128) {
                return fail(got.to_string());
            }
        }};
    }
    match array.data_type() {
        DataType::Boolean => {
            let got = array.as_boolean().value(row);
            if expected.as_bool() != Some(got) && expected.as_u64() != Some(got as u64) {
                return fail(got.to_string());
            }
        }
        DataType::Int8 => int!(Int8Type),
        DataType::Int16 => int!(Int16Type),
        DataType::Int32 => int!(Int32Type),
        DataType::Int64 => int!(Int64Type),
        DataType::UInt8 => int!(UInt8Type),
        DataType::UInt16 => int!(UInt16Type),
        DataType::UInt32 => int!(UInt32Type),
        DataType::UInt64 => int!(UInt64Type),
        DataType::Float32 => {
            let got = array.as_primitive::<Float32Type>().value(row);
            let want = float_of(expected).map(|v| v as f32);
            if !want.is_some_and(|w| w.to_bits() == got.to_bits() || (w.is_nan() && got.is_nan())) {
                return fail(got.to_string());
            }
        }
        DataType::Float64 => {
            let got = array.as_primitive::<Float64Type>().value(row);
            if !float_of(expected)
                .is_some_and(|w| w.to_bits() == got.to_bits() || (w.is_nan() && got.is_nan()))
            {
                return fail(got.to_string());
            }
        }
        DataType::Utf8 => {
            let got = array.as_string::<i32>().value(row);
            if expected.as_str() != Some(got) {
                return fail(format!("{got:?}"));
            }
        }
        DataType::Binary | DataType::FixedSizeBinary(_) => {
            let got = match array.data_type() {
                DataType::Binary => array.as_binary::<i32>().value(row),
                _ => array.as_fixed_size_binary().value(row),
            };
            let b64 = base64::engine::general_purpose::STANDARD.encode(got);
            if expected.as_str() != Some(b64.as_str()) {
                return fail(format!("{} bytes", got.len()));
            }
        }
        DataType::Timestamp(_, _) | DataType::Duration(_) => {
            let got = match array.data_type() {
                DataType::Timestamp(_, _) => {
                    array.as_primitive::<arrow::datatypes::TimestampNanosecondType>().value(row)
                }
                _ => array.as_primitive::<arrow::datatypes::DurationNanosecondType>().value(row),
            };
            if truth_ns(expected) != Some(got) {
                return fail(format!("{got} ns"));
            }
        }
        DataType::Struct(fields) => {
            let s = array.as_struct();
            let obj = expected
                .as_object()
                .ok_or_else(|| format!("{path}: truth is not an object: {expected}"))?;
            if obj.len() != fields.len() {
                let names: Vec<&str> = fields.iter().map(|f| f.name().as_str()).collect();
                return Err(format!(
                    "{path}: fields {names:?}, truth has {:?}",
                    obj.keys().collect::<Vec<_>>()
                ));
            }
            for (i, f) in fields.iter().enumerate() {
                let v = obj
                    .get(f.name())
                    .ok_or_else(|| format!("{path}.{}: not in the truth", f.name()))?;
                compare(s.column(i).as_ref(), row, v, &format!("{path}.{}", f.name()))?;
            }
        }
        DataType::List(_) | DataType::FixedSizeList(_, _) => {
            let items = match array.data_type() {
                DataType::List(_) => array.as_list::<i32>().value(row),
                _ => array.as_fixed_size_list().value(row),
            };
            let want = expected
                .as_array()
                .ok_or_else(|| format!("{path}: truth is not an array: {expected}"))?;
            if want.len() != items.len() {
                return fail(format!("{} items", items.len()));
            }
            for (i, w) in want.iter().enumerate() {
                compare(items.as_ref(), i, w, &format!("{path}[{i}]"))?;
            }
        }
        other => return Err(format!("{path}: unexpected column type {other}")),
    }
    Ok(())
}

/// Every truth message of `truth_topic` (in order) against the rows of `table`.
pub fn compare_topic(
    table: &RecordBatch,
    truth_topic: &Value,
    only: Option<&[i64]>,
) -> Result<usize, String> {
    let messages: Vec<&Value> = truth_topic["messages"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|m| only.is_none_or(|o| o.contains(&m["log_time"].as_i64().unwrap())))
        .collect();
    let topic = truth_topic["topic"].as_str().unwrap();
    if table.num_rows() != messages.len() {
        return Err(format!(
            "{topic}: {} rows, truth has {} messages",
            table.num_rows(),
            messages.len()
        ));
    }
    let schema = table.schema();
    let log = table
        .column_by_name("log_time")
        .unwrap()
        .as_primitive::<arrow::datatypes::TimestampNanosecondType>();
    let publish = table
        .column_by_name("publish_time")
        .map(|c| c.as_primitive::<arrow::datatypes::TimestampNanosecondType>().clone());
    let field_columns: Vec<usize> = (0..schema.fields().len())
        .filter(|&i| !matches!(schema.field(i).name().as_str(), "log_time" | "publish_time"))
        .collect();
    for (row, m) in messages.iter().enumerate() {
        let at = |what: String| format!("{topic} message {row}: {what}");
        if Some(log.value(row)) != m["log_time"].as_i64() {
            return Err(at(format!("log_time {} vs {}", log.value(row), m["log_time"])));
        }
        if let (Some(p), Some(want)) = (&publish, m.get("publish_time")) {
            if Some(p.value(row)) != want.as_i64() {
                return Err(at(format!("publish_time {} vs {want}", p.value(row))));
            }
        }
        let msg = m["message"].as_object().unwrap();
        if msg.len() != field_columns.len() {
            return Err(at(format!(
                "{} field columns, the truth message has {} fields",
                field_columns.len(),
                msg.len()
            )));
        }
        for &c in &field_columns {
            let name = schema.field(c).name();
            let v = msg
                .get(name)
                .ok_or_else(|| at(format!("column {name} is not a field of the truth message")))?;
            compare(table.column(c).as_ref(), row, v, &format!("{topic}[{row}].{name}"))
                .map_err(at)?;
        }
    }
    Ok(messages.len())
}

/// The table of `topic` in an ingest output.
pub fn table_of(out: &Path, topic: &str) -> RecordBatch {
    let rec = load_json(&out.join("recording.json"));
    let t = rec["tables"]
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["topic"] == topic)
        .unwrap_or_else(|| panic!("no table for {topic}"));
    read_table(&out.join(t["file"].as_str().unwrap()))
}
