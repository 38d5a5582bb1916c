//! The Arrow layout of JSON messages from their JSON Schema (`jsonschema` schema encoding):
//! objects become structs with the properties in declared order, arrays lists, integers int64,
//! numbers float64, base64 strings binary.

use serde_json::Value;

use super::layout::FieldLayout;
use super::SchemaError;
use crate::msgdef::Primitive;

const MAX_DEPTH: usize = 64;

pub fn layout(schema_text: &str) -> Result<FieldLayout, SchemaError> {
    let schema: Value = serde_json::from_str(schema_text).map_err(SchemaError::NotJson)?;
    let root = node(&schema, "the schema", 0)?;
    match root {
        FieldLayout::Struct(_) => Ok(root),
        _ => Err(SchemaError::JsonTopLevel),
    }
}

fn node(v: &Value, path: &str, depth: usize) -> Result<FieldLayout, SchemaError> {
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
            FieldLayout::Struct(fields)
        }
        "array" => {
            let items = v.get("items").ok_or_else(|| missing("\"items\""))?;
            FieldLayout::List(Box::new(node(items, &format!("{path}[]"), depth + 1)?))
        }
        "integer" => FieldLayout::Prim(Primitive::Int64),
        "number" => FieldLayout::Prim(Primitive::Float64),
        "boolean" => FieldLayout::Prim(Primitive::Bool),
        "string" if v.get("contentEncoding").and_then(Value::as_str) == Some("base64") => {
            FieldLayout::Bytes
        }
        "string" => FieldLayout::String,
        other => return Err(SchemaError::JsonType { path: path.to_owned(), ty: other.to_owned() }),
    })
}
