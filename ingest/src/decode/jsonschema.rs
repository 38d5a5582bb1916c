//! The Arrow layout of JSON messages from their JSON Schema (`jsonschema` schema encoding):
//! objects become structs with the properties in declared order, arrays lists, integers int64,
//! numbers float64, base64 strings binary.

use serde_json::Value;

use super::layout::Layout;
use crate::msgdef::Primitive;

pub fn layout(schema_text: &str) -> Result<Layout, String> {
    let schema: Value = serde_json::from_str(schema_text).map_err(|e| format!("the JSON Schema is not JSON: {e}"))?;
    let root = node(&schema, "the schema", 0)?;
    match root {
        Layout::Struct(_) => Ok(root),
        _ => Err("the top level of a JSON message schema must be an object".into()),
    }
}

fn node(v: &Value, path: &str, depth: usize) -> Result<Layout, String> {
    if depth > 64 {
        return Err(format!("{path} nests deeper than 64 levels"));
    }
    let ty = v.get("type").and_then(Value::as_str).ok_or_else(|| format!("{path} has no single \"type\""))?;
    Ok(match ty {
        "object" => {
            let props = v.get("properties").and_then(Value::as_object).ok_or_else(|| format!("{path} is an object without \"properties\""))?;
            let fields = props
                .iter()
                .map(|(name, p)| Ok((name.clone(), node(p, &format!("{path}.{name}"), depth + 1)?)))
                .collect::<Result<Vec<_>, String>>()?;
            Layout::Struct(fields)
        }
        "array" => {
            let items = v.get("items").ok_or_else(|| format!("{path} is an array without \"items\""))?;
            Layout::List(Box::new(node(items, &format!("{path}[]"), depth + 1)?))
        }
        "integer" => Layout::Prim(Primitive::Int64),
        "number" => Layout::Prim(Primitive::Float64),
        "boolean" => Layout::Prim(Primitive::Bool),
        "string" if v.get("contentEncoding").and_then(Value::as_str) == Some("base64") => Layout::Bytes,
        "string" => Layout::String,
        other => return Err(format!("{path} has type {other:?}, which taxel does not map to a column")),
    })
}
