//! Schema-driven message decoding: a codec is compiled once per (schema, encoding) and decodes
//! each message straight into the column builders of its table. The layouts come from message
//! definitions (`layout`) or JSON Schemas (`jsonschema`); the wire codec (`wire`: ROS1 and CDR
//! bytes) and the JSON codec (`json`) fill the same builders (`column`).

pub mod layout;
pub mod jsonschema;
pub mod wire;
pub mod column;
mod json;

use std::sync::Arc;

use column::StructColumn;
use layout::FieldLayout;
use wire::{Reader, WireError};

use crate::msgdef::{self, DefinitionError, Dialect};

/// Why a schema gives no codec (its table then keeps the raw bytes, and this as the reason).
#[derive(Debug, thiserror::Error)]
pub enum SchemaError {
    #[error(transparent)]
    Definition(#[from] DefinitionError),
    #[error("{path} nests deeper than {max} levels (a recursive definition?)")]
    TooDeep { path: String, max: usize },
    #[error("the JSON Schema is not JSON: {0}")]
    NotJson(#[source] serde_json::Error),
    #[error("the top level of a JSON message schema must be an object")]
    JsonTopLevel,
    #[error("{path} has no {key}")]
    JsonKey { path: String, key: &'static str },
    #[error("{path} has type {ty:?}, which taxel does not map to a column")]
    JsonType { path: String, ty: String },
    #[error("JSON messages without a schema")]
    NoJsonSchema,
    #[error("taxel does not decode {message_encoding} messages with {} schemas", if .schema_encoding.is_empty() { "no" } else { .schema_encoding.as_str() })]
    Unsupported { message_encoding: String, schema_encoding: String },
    #[error("the messages are declared {0:?}, a serialization taxel does not decode (it decodes ros1, cdr and json)")]
    UnknownSerialization(String),
}

/// Why one message does not decode with its table's codec.
#[derive(Debug, thiserror::Error)]
pub enum DecodeError {
    /// The bytes of `field` (the innermost field that failed) are not what the definition says.
    #[error("field {field}: {problem}")]
    Field { field: String, problem: WireError },
    #[error(transparent)]
    Wire(#[from] WireError),
    #[error("{0} bytes left over after the last field (the definition does not match the data)")]
    Trailing(usize),
    #[error("not JSON: {0}")]
    NotJson(#[source] serde_json::Error),
    /// A JSON value at `path` (`.pose.position[2]`, empty at the top) that the schema does not allow.
    #[error("{}{problem}", if .path.is_empty() { String::new() } else { format!("field {}: ", .path.trim_start_matches('.')) })]
    Json { path: String, problem: JsonProblem },
}

#[derive(Debug, thiserror::Error)]
pub enum JsonProblem {
    #[error("expected {want}, found {found}")]
    Expected { want: &'static str, found: &'static str },
    #[error("field {field} is missing")]
    Missing { field: String },
    #[error("invalid base64: {0}")]
    Base64(base64::DecodeError),
    #[error("this column type does not come from JSON")]
    Unsupported,
}

impl From<WireError> for Box<DecodeError> {
    fn from(problem: WireError) -> Self {
        Box::new(DecodeError::Wire(problem))
    }
}

impl DecodeError {
    pub(crate) fn json(problem: JsonProblem) -> Self {
        Self::Json { path: String::new(), problem }
    }

    /// The same error one level further out: `segment` (`.name` or `[i]`) joins the path.
    pub(crate) fn within(self, segment: &str) -> Self {
        match self {
            Self::Json { path, problem } => {
                Self::Json { path: format!("{segment}{path}"), problem }
            }
            other => other,
        }
    }
}

/// How a channel's messages become table rows.
#[derive(Clone, Debug)]
pub enum Codec {
    Ros1(Arc<FieldLayout>),
    Cdr(Arc<FieldLayout>),
    Json(Arc<FieldLayout>),
    /// Kept as bytes in a `data` column; the reason says why.
    Raw {
        reason: String,
    },
}

/// A compiled codec and what compiling it noticed.
pub struct Compiled {
    pub codec: Codec,
    pub warnings: Vec<String>,
}

impl Codec {
    /// Compiles the codec for a schema (name, encoding, text) and a message encoding. Encodings
    /// taxel cannot decode give a raw codec, never an error.
    pub fn compile(
        schema_name: &str,
        schema_encoding: &str,
        schema: &[u8],
        message_encoding: &str,
    ) -> Compiled {
        let raw = |reason: String| Compiled { codec: Codec::Raw { reason }, warnings: Vec::new() };
        let text = match std::str::from_utf8(schema) {
            Ok(t) => t,
            Err(_) if matches!(schema_encoding, "ros1msg" | "ros2msg" | "jsonschema") => {
                return raw(format!("the {schema_encoding} schema {schema_name} is not UTF-8 text"))
            }
            Err(_) => "",
        };
        let ros = |dialect| -> Result<Compiled, SchemaError> {
            let defs = msgdef::parse(schema_name, text, dialect)?;
            let mut dropped = Vec::new();
            let layout = Arc::new(FieldLayout::from_definitions(&defs, &mut dropped)?);
            let warnings = dropped
                .into_iter()
                .map(|f| format!("field {f} holds only messages without fields and has no column"))
                .collect();
            let codec =
                if dialect == Dialect::Ros1 { Codec::Ros1(layout) } else { Codec::Cdr(layout) };
            Ok(Compiled { codec, warnings })
        };
        let compiled = match (schema_encoding, message_encoding) {
            ("ros1msg", "ros1") => ros(Dialect::Ros1),
            ("ros2msg", "cdr") => ros(Dialect::Ros2),
            ("jsonschema", "json") => jsonschema::layout(text)
                .map(|l| Compiled { codec: Codec::Json(Arc::new(l)), warnings: Vec::new() }),
            ("", "json") => Err(SchemaError::NoJsonSchema),
            (_, m) if !matches!(m, "ros1" | "cdr" | "json") => {
                Err(SchemaError::UnknownSerialization(m.to_owned()))
            }
            (s, m) => Err(SchemaError::Unsupported {
                message_encoding: m.to_owned(),
                schema_encoding: s.to_owned(),
            }),
        };
        compiled.unwrap_or_else(|e| raw(format!("{schema_name}: {e}")))
    }

    /// The Arrow layout of the message part of the table.
    pub fn layout(&self) -> FieldLayout {
        match self {
            Codec::Ros1(l) | Codec::Cdr(l) | Codec::Json(l) => (**l).clone(),
            Codec::Raw { .. } => FieldLayout::Struct(vec![("data".into(), FieldLayout::Bytes)]),
        }
    }

    pub fn raw_reason(&self) -> Option<&str> {
        match self {
            Codec::Raw { reason } => Some(reason),
            _ => None,
        }
    }

    pub fn new_rows(&self) -> StructColumn {
        match self.layout() {
            FieldLayout::Struct(fields) => StructColumn::new(&fields),
            _ => unreachable!("message layouts are structs"),
        }
    }

    /// Decodes one message into `rows`. A failure can leave some builders one value longer than
    /// others: the caller rebuilds its rows without the failed message (see `chunk::TableRows`).
    pub fn decode(&self, data: &[u8], rows: &mut StructColumn) -> Result<(), DecodeError> {
        match self {
            Codec::Ros1(_) => {
                let mut r = Reader::ros1(data);
                rows.decode(&mut r).map_err(|e| *e)?;
                trailing(r.remaining())
            }
            Codec::Cdr(_) => {
                let mut r = Reader::cdr(data)?;
                if rows.is_empty_message() && r.remaining() > 0 {
                    // A top-level message without fields still carries its dummy octet.
                    r.empty_message()?;
                }
                rows.decode(&mut r).map_err(|e| *e)?;
                trailing(r.leftover_beyond_padding())
            }
            Codec::Json(_) => {
                let v: serde_json::Value =
                    serde_json::from_slice(data).map_err(DecodeError::NotJson)?;
                rows.decode_json(&v)
            }
            Codec::Raw { .. } => {
                if let Some(column::Column::Bytes(b)) = rows.first_leaf() {
                    b.push(data);
                }
                rows.len += 1;
                Ok(())
            }
        }
    }
}

/// ROS1 messages fill their bytes exactly, CDR ones up to padding; bytes left over mean the
/// definition does not match.
fn trailing(left: usize) -> Result<(), DecodeError> {
    match left {
        0 => Ok(()),
        n => Err(DecodeError::Trailing(n)),
    }
}
