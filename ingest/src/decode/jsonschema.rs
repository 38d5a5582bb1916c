//! The Arrow layout of JSON messages from their JSON Schema (`jsonschema` schema encoding):
//! objects become structs with the properties in declared order, arrays lists, integers int64,
//! numbers float64, base64 strings binary.

use serde_json::Value;

use super::layout::Layout;
use super::SchemaError;
use crate::msgdef::Primitive;

const MAX_DEPTH: usize = 64;

pub fn layout(schema_text: &str) -> Result<Layout, SchemaError> {
    let schema: Value = serde_json::from_str(schema_text).map_err(SchemaError::NotJson)?;
    let root = node(&schema, "the schema", 0)?;
    match root {
        Layout::Struct(_) => Ok(root),
        _ => Err(SchemaError::JsonTopLevel),
    }
}

fn node(v: &Value, path: &str, depth: usize) -> Result<Layout, SchemaError> {
    if depth > MAX_DEPTH {
        return Err(SchemaError::TooDeep { path: path.to_owned(), max: MAX_DEPTH });
    }
    let missing = |key: &'static str| SchemaError::JsonKey { path: path.to_owned(), key };
    let ty = v.get("type").and_then(Value::as_str).ok_or_else(|| missing("single \"type\""))?;
    Ok(match ty {
        "object" => {
            let props = v
                .get("properties")
                .and_then(Value::as_object)
                .ok_or_else(|| missing("\"properties\""))?;
            let fields = props
                .iter()
                .map(|(name, p)| Ok((name.clone(), node(p, &format!("{path}.{name}"), depth + 1)?)))
                .collect::<Result<Vec<_>, SchemaError>>()?;
            Layout::Struct(fields)
        }
        "array" => {
            let items = v.get("items").ok_or_else(|| missing("\"items\""))?;
            Layout::List(Box::new(node(items, &format!("{path}[]"), depth + 1)?))
        }
        "integer" => Layout::Prim(Primitive::Int64),
        "number" => Layout::Prim(Primitive::Float64),
        "boolean" => Layout::Prim(Primitive::Bool),
        "string" if v.get("contentEncoding").and_then(Value::as_str) == Some("base64") => {
            Layout::Bytes
        }
        "string" => Layout::String,
        other => return Err(SchemaError::JsonType { path: path.to_owned(), ty: other.to_owned() }),
    })
}
