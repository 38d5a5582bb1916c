//! Schema-driven message decoding: a codec is compiled once per (schema, encoding) and decodes
//! each message straight into the Arrow builders of its table.

pub mod column;
pub mod jsonschema;
pub mod layout;
pub mod wire;

use std::sync::Arc;

use column::StructColumn;
use layout::Layout;
use wire::Reader;

use crate::msgdef::{self, Dialect};

/// How a channel's messages become table rows.
#[derive(Clone, Debug)]
pub enum Codec {
    Ros1(Arc<Layout>),
    Cdr(Arc<Layout>),
    Json(Arc<Layout>),
    /// Kept as bytes in a `data` column; the reason says why.
    Raw { reason: String },
}

/// A compiled codec and what compiling it noticed.
pub struct Compiled {
    pub codec: Codec,
    pub warnings: Vec<String>,
}

impl Codec {
    /// Compiles the codec for a schema (name, encoding, text) and a message encoding. Encodings
    /// taxel cannot decode give a raw codec, never an error.
    pub fn compile(schema_name: &str, schema_encoding: &str, schema: &[u8], message_encoding: &str) -> Compiled {
        let raw = |reason: String| Compiled { codec: Codec::Raw { reason }, warnings: Vec::new() };
        let text = match std::str::from_utf8(schema) {
            Ok(t) => t,
            Err(_) if matches!(schema_encoding, "ros1msg" | "ros2msg" | "jsonschema") => {
                return raw(format!("the {schema_encoding} schema {schema_name} is not UTF-8 text"))
            }
            Err(_) => "",
        };
        let ros = |dialect| -> Result<Compiled, String> {
            let defs = msgdef::parse(schema_name, text, dialect)?;
            let mut dropped = Vec::new();
            let layout = Arc::new(Layout::from_definitions(&defs, &mut dropped)?);
            let warnings = dropped.into_iter().map(|f| format!("field {f} is a message without fields and has no column")).collect();
            let codec = if dialect == Dialect::Ros1 { Codec::Ros1(layout) } else { Codec::Cdr(layout) };
            Ok(Compiled { codec, warnings })
        };
        let compiled = match (schema_encoding, message_encoding) {
            ("ros1msg", "ros1") => ros(Dialect::Ros1),
            ("ros2msg", "cdr") => ros(Dialect::Ros2),
            ("jsonschema", "json") => jsonschema::layout(text).map(|l| Compiled { codec: Codec::Json(Arc::new(l)), warnings: Vec::new() }),
            ("", "json") => Err("JSON messages without a schema".to_owned()),
            (s, m) => Err(format!("taxel does not decode {m} messages with {} schemas", if s.is_empty() { "no" } else { s })),
        };
        compiled.unwrap_or_else(|e| raw(format!("{schema_name}: {e}")))
    }

    /// The Arrow layout of the message part of the table.
    pub fn layout(&self) -> Layout {
        match self {
            Codec::Ros1(l) | Codec::Cdr(l) | Codec::Json(l) => (**l).clone(),
            Codec::Raw { .. } => Layout::Struct(vec![("data".into(), Layout::Bytes)]),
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
            Layout::Struct(fields) => StructColumn::new(&fields),
            _ => unreachable!("message layouts are structs"),
        }
    }

    /// Decodes one message into `rows`. A failure can leave some builders one value longer than
    /// others: the caller rebuilds its rows without the failed message (see `chunk::TableRows`).
    pub fn decode(&self, data: &[u8], rows: &mut StructColumn) -> Result<(), String> {
        match self {
            Codec::Ros1(_) => {
                let mut r = Reader::ros1(data);
                rows.decode(&mut r)?;
                trailing(&r)
            }
            Codec::Cdr(_) => {
                let mut r = Reader::cdr(data)?;
                rows.decode(&mut r)
            }
            Codec::Json(_) => {
                let v: serde_json::Value = serde_json::from_slice(data).map_err(|e| format!("not JSON: {e}"))?;
                rows.decode_json(&v)
            }
            Codec::Raw { .. } => {
                if let column::Column::Bytes(b) = &mut rows.children[0] {
                    b.append_value(data);
                }
                rows.len += 1;
                Ok(())
            }
        }
    }
}

/// ROS1 messages fill their bytes exactly; bytes left over mean the definition does not match.
fn trailing(r: &Reader) -> Result<(), String> {
    match r.remaining() {
        0 => Ok(()),
        n => Err(format!("{n} bytes left over after the last field (the definition does not match the data)")),
    }
}
