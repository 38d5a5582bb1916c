//! The JSON codec: JSON messages (MCAP's `json` encoding with a JSON Schema) into the same column
//! builders the wire codec fills.

use base64::Engine;
use serde_json::Value;

use super::column::{Column, StructColumn};
use super::layout::FieldLayout;
use super::{DecodeError, JsonProblem};

impl StructColumn {
    /// Appends one JSON message: an object holding the fields.
    pub fn decode_json(&mut self, v: &Value) -> Result<(), DecodeError> {
        decode_json_fields(&self.fields, &mut self.leaves.iter_mut(), v)?;
        self.len += 1;
        Ok(())
    }
}

impl Column {
    /// Appends one value from a JSON message (field values as JSON Schema declared them).
    pub fn decode_json(&mut self, v: &Value) -> Result<(), DecodeError> {
        let mismatch =
            |want: &'static str| DecodeError::json(JsonProblem::Expected { want, found: kind(v) });
        match self {
            Self::Bool(b) => b.push(v.as_bool().ok_or_else(|| mismatch("a boolean"))?),
            Self::I64(b) => b.push(v.as_i64().ok_or_else(|| mismatch("an integer"))?),
            Self::F64(b) => b.push(json_number(v).ok_or_else(|| mismatch("a number"))?),
            Self::Utf8(b, _) => b.push(v.as_str().ok_or_else(|| mismatch("a string"))?.as_bytes()),
            Self::Bytes(b) => {
                let s = v.as_str().ok_or_else(|| mismatch("a base64 string"))?;
                let bytes = base64::engine::general_purpose::STANDARD
                    .decode(s)
                    .map_err(|e| DecodeError::json(JsonProblem::Base64(e)))?;
                b.push(&bytes);
            }
            Self::Struct(s) => s.decode_json(v)?,
            Self::List { child, offsets, .. } => {
                let items = v.as_array().ok_or_else(|| mismatch("an array"))?;
                for (i, item) in items.iter().enumerate() {
                    child.decode_json(item).map_err(|e| e.within(&format!("[{i}]")))?;
                }
                let last = *offsets.last().expect("starts with 0");
                offsets.push(last + items.len() as i32);
            }
            _ => return Err(DecodeError::json(JsonProblem::Unsupported)),
        }
        Ok(())
    }
}

/// A JSON object's values for `fields` into their leaves, nested objects for nested structs.
fn decode_json_fields(
    fields: &[(String, FieldLayout)],
    leaves: &mut std::slice::IterMut<Column>,
    v: &Value,
) -> Result<(), DecodeError> {
    let obj = v.as_object().ok_or_else(|| {
        DecodeError::json(JsonProblem::Expected { want: "an object", found: kind(v) })
    })?;
    for (name, layout) in fields {
        let value = obj
            .get(name)
            .ok_or_else(|| DecodeError::json(JsonProblem::Missing { field: name.clone() }))?;
        let decoded = match layout {
            FieldLayout::Struct(inner) if layout.has_columns() => {
                decode_json_fields(inner, leaves, value)
            }
            _ => leaves.next().expect("a leaf for every field").decode_json(value),
        };
        decoded.map_err(|e| e.within(&format!(".{name}")))?;
    }
    Ok(())
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

/// JSON numbers, and the strings JSON encoders use for non-finite floats.
fn json_number(v: &Value) -> Option<f64> {
    match v {
        Value::Number(n) => n.as_f64(),
        Value::String(s) => match s.as_str() {
            "NaN" => Some(f64::NAN),
            "Infinity" => Some(f64::INFINITY),
            "-Infinity" => Some(f64::NEG_INFINITY),
            _ => None,
        },
        _ => None,
    }
}
