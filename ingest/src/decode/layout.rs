//! A message type compiled once per schema into the Arrow shape of its table: the layout says what
//! each field becomes (DESIGN.md, "Topic tables"), and makes the typed builders that decoding
//! writes into.

use std::sync::Arc;

use arrow::datatypes::{DataType, Field, Fields, TimeUnit};

use super::SchemaError;
use crate::limits::DEFINITION_DEPTH;
use crate::msgdef::{Array, BaseType, DefinitionError, Definitions, Primitive};

#[derive(Clone, Debug, PartialEq)]
pub enum FieldLayout {
    Prim(Primitive),
    String,
    WString,
    /// `uint8[]` / `byte[]` (and JSON base64 strings).
    Bytes,
    /// `uint8[N]` / `byte[N]`.
    FixedBytes(usize),
    Time,
    Duration,
    Struct(Vec<(String, FieldLayout)>),
    List(Box<FieldLayout>),
    Fixed(Box<FieldLayout>, usize),
    /// A message without fields: no column, but CDR gives it one dummy byte (the IDL mapping's
    /// `uint8 structure_needs_at_least_one_member`), ROS1 none.
    Empty,
}

impl FieldLayout {
    /// The top-level layout of a ROS message (a struct of its fields). Fields made only of messages
    /// without fields have no column (Parquet stores no empty groups) but are still read from the
    /// wire; they are listed in `dropped`.
    pub fn from_definitions(
        defs: &Definitions,
        dropped: &mut Vec<String>,
    ) -> Result<FieldLayout, SchemaError> {
        message_layout(defs, &defs.root, "", 0, dropped)
    }

    pub fn data_type(&self) -> DataType {
        match self {
            Self::Prim(p) => prim_type(*p),
            Self::String | Self::WString => DataType::Utf8,
            Self::Bytes => DataType::Binary,
            Self::FixedBytes(n) => DataType::FixedSizeBinary(*n as i32),
            Self::Time => DataType::Timestamp(TimeUnit::Nanosecond, Some("UTC".into())),
            Self::Duration => DataType::Duration(TimeUnit::Nanosecond),
            Self::Struct(fields) => DataType::Struct(struct_fields(fields)),
            Self::List(item) => {
                DataType::List(Arc::new(Field::new("item", item.data_type(), false)))
            }
            Self::Fixed(item, n) => DataType::FixedSizeList(
                Arc::new(Field::new("item", item.data_type(), false)),
                *n as i32,
            ),
            Self::Empty => DataType::Null,
        }
    }

    /// Whether the layout gives a column: not when it is made only of messages without fields.
    pub fn has_columns(&self) -> bool {
        match self {
            Self::Empty => false,
            Self::Struct(fields) => fields.iter().any(|(_, l)| l.has_columns()),
            Self::List(item) | Self::Fixed(item, _) => item.has_columns(),
            _ => true,
        }
    }
}

/// The Arrow fields of a struct: those with columns.
pub fn struct_fields(fields: &[(String, FieldLayout)]) -> Fields {
    fields
        .iter()
        .filter(|(_, l)| l.has_columns())
        .map(|(n, l)| Field::new(n, l.data_type(), false))
        .collect()
}

pub fn prim_type(p: Primitive) -> DataType {
    match p {
        Primitive::Bool => DataType::Boolean,
        Primitive::Int8 => DataType::Int8,
        Primitive::UInt8 => DataType::UInt8,
        Primitive::Int16 => DataType::Int16,
        Primitive::UInt16 => DataType::UInt16,
        Primitive::Int32 => DataType::Int32,
        Primitive::UInt32 => DataType::UInt32,
        Primitive::Int64 => DataType::Int64,
        Primitive::UInt64 => DataType::UInt64,
        Primitive::Float32 => DataType::Float32,
        Primitive::Float64 => DataType::Float64,
    }
}

fn message_layout(
    defs: &Definitions,
    name: &str,
    path: &str,
    depth: usize,
    dropped: &mut Vec<String>,
) -> Result<FieldLayout, SchemaError> {
    if depth > DEFINITION_DEPTH {
        return Err(SchemaError::TooDeep { path: name.to_owned(), max: DEFINITION_DEPTH });
    }
    let msg = defs.messages.get(name).ok_or_else(|| {
        SchemaError::Definition(DefinitionError::Unresolved { types: vec![name.to_owned()] })
    })?;
    if msg.fields.is_empty() && depth > 0 {
        return Ok(FieldLayout::Empty);
    }
    let mut fields = Vec::with_capacity(msg.fields.len());
    for f in &msg.fields {
        let field_path =
            if path.is_empty() { f.name.clone() } else { format!("{path}.{}", f.name) };
        let base = match &f.base {
            BaseType::Primitive(Primitive::UInt8) if f.array != Array::Single => {
                fields.push((
                    f.name.clone(),
                    match f.array {
                        Array::Fixed(n) => FieldLayout::FixedBytes(n),
                        _ => FieldLayout::Bytes,
                    },
                ));
                continue;
            }
            BaseType::Primitive(p) => FieldLayout::Prim(*p),
            BaseType::String => FieldLayout::String,
            BaseType::WString => FieldLayout::WString,
            BaseType::Time => FieldLayout::Time,
            BaseType::Duration => FieldLayout::Duration,
            BaseType::Message(m) => message_layout(defs, m, &field_path, depth + 1, dropped)?,
        };
        let layout = match f.array {
            Array::Single => base,
            Array::Fixed(n) => FieldLayout::Fixed(Box::new(base), n),
            Array::Sequence { .. } => FieldLayout::List(Box::new(base)),
        };
        if !layout.has_columns() {
            dropped.push(field_path);
        }
        fields.push((f.name.clone(), layout));
    }
    Ok(FieldLayout::Struct(fields))
}
