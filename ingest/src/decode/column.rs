//! Typed Arrow builders shaped like a [`Layout`], filled straight from the wire (no intermediate
//! value tree), one message at a time.

use std::sync::Arc;

use arrow::array::{
    ArrayRef, BinaryBuilder, BooleanBuilder, DurationNanosecondBuilder, FixedSizeBinaryBuilder, FixedSizeListArray,
    Float32Builder, Float64Builder, Int16Builder, Int32Builder, Int64Builder, Int8Builder, ListArray, StringBuilder,
    StructArray, TimestampNanosecondBuilder, UInt16Builder, UInt32Builder, UInt64Builder, UInt8Builder,
};
use arrow::buffer::OffsetBuffer;
use arrow::datatypes::Field;
use base64::Engine;
use serde_json::Value;

use super::layout::{struct_fields, Layout};
use super::wire::Reader;
use super::{DecodeError, JsonProblem};
use crate::msgdef::Primitive;

pub enum Column {
    Bool(BooleanBuilder),
    I8(Int8Builder),
    U8(UInt8Builder),
    I16(Int16Builder),
    U16(UInt16Builder),
    I32(Int32Builder),
    U32(UInt32Builder),
    I64(Int64Builder),
    U64(UInt64Builder),
    F32(Float32Builder),
    F64(Float64Builder),
    Utf8(StringBuilder, bool),
    Bytes(BinaryBuilder),
    FixedBytes(FixedSizeBinaryBuilder, usize),
    Time(TimestampNanosecondBuilder),
    Duration(DurationNanosecondBuilder),
    Struct(StructColumn),
    List(Box<Column>, Vec<i32>, Layout),
    Fixed(Box<Column>, usize, Layout),
    /// A field made only of messages without fields: read from the wire, no column.
    Skip(Layout),
}

/// The fields of a message, side by side.
pub struct StructColumn {
    pub names: Vec<String>,
    pub layouts: Vec<Layout>,
    pub children: Vec<Column>,
    pub len: usize,
}

impl StructColumn {
    pub fn new(fields: &[(String, Layout)]) -> Self {
        Self {
            names: fields.iter().map(|(n, _)| n.clone()).collect(),
            layouts: fields.iter().map(|(_, l)| l.clone()).collect(),
            children: fields.iter().map(|(_, l)| Column::new(l)).collect(),
            len: 0,
        }
    }

    pub fn decode(&mut self, r: &mut Reader) -> Result<(), DecodeError> {
        for (child, name) in self.children.iter_mut().zip(&self.names) {
            // The innermost field that failed names the error.
            child.decode(r).map_err(|e| match e {
                DecodeError::Wire(problem) => DecodeError::Field { field: name.clone(), problem },
                named => named,
            })?;
        }
        self.len += 1;
        Ok(())
    }

    pub fn decode_json(&mut self, v: &Value) -> Result<(), DecodeError> {
        let obj = v.as_object().ok_or_else(|| DecodeError::json(JsonProblem::Expected { want: "an object", found: kind(v) }))?;
        for (child, name) in self.children.iter_mut().zip(&self.names) {
            let value = obj.get(name).ok_or_else(|| DecodeError::json(JsonProblem::Missing { field: name.clone() }))?;
            child.decode_json(value).map_err(|e| e.within(&format!(".{name}")))?;
        }
        self.len += 1;
        Ok(())
    }

    /// The columns, in field order (fields without columns left out).
    pub fn finish_columns(&mut self) -> Vec<ArrayRef> {
        self.len = 0;
        self.children.iter_mut().filter(|c| !matches!(c, Column::Skip(_))).map(Column::finish).collect()
    }

    fn finish(&mut self) -> ArrayRef {
        let fields: Vec<(String, Layout)> = self.names.iter().cloned().zip(self.layouts.iter().cloned()).collect();
        let len = self.len;
        let columns = self.finish_columns();
        Arc::new(StructArray::try_new_with_length(struct_fields(&fields), columns, None, len).expect("children match their fields"))
    }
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

/// Appends `n` primitives from a raw block in the wire's byte order.
macro_rules! extend_block {
    ($b:expr, $t:ty, $bytes:expr, $big:expr) => {{
        const N: usize = std::mem::size_of::<$t>();
        for c in $bytes.chunks_exact(N) {
            let a: [u8; N] = c.try_into().expect("N bytes");
            $b.append_value(if $big { <$t>::from_be_bytes(a) } else { <$t>::from_le_bytes(a) });
        }
    }};
}

impl Column {
    pub fn new(layout: &Layout) -> Self {
        if !layout.has_columns() {
            return Self::Skip(layout.clone());
        }
        match layout {
            Layout::Prim(p) => match p {
                Primitive::Bool => Self::Bool(BooleanBuilder::new()),
                Primitive::Int8 => Self::I8(Int8Builder::new()),
                Primitive::UInt8 => Self::U8(UInt8Builder::new()),
                Primitive::Int16 => Self::I16(Int16Builder::new()),
                Primitive::UInt16 => Self::U16(UInt16Builder::new()),
                Primitive::Int32 => Self::I32(Int32Builder::new()),
                Primitive::UInt32 => Self::U32(UInt32Builder::new()),
                Primitive::Int64 => Self::I64(Int64Builder::new()),
                Primitive::UInt64 => Self::U64(UInt64Builder::new()),
                Primitive::Float32 => Self::F32(Float32Builder::new()),
                Primitive::Float64 => Self::F64(Float64Builder::new()),
            },
            Layout::String => Self::Utf8(StringBuilder::new(), false),
            Layout::WString => Self::Utf8(StringBuilder::new(), true),
            Layout::Bytes => Self::Bytes(BinaryBuilder::new()),
            Layout::FixedBytes(n) => Self::FixedBytes(FixedSizeBinaryBuilder::new(*n as i32), *n),
            Layout::Time => Self::Time(TimestampNanosecondBuilder::new().with_timezone("UTC")),
            Layout::Duration => Self::Duration(DurationNanosecondBuilder::new()),
            Layout::Struct(fields) => Self::Struct(StructColumn::new(fields)),
            Layout::List(item) => Self::List(Box::new(Column::new(item)), vec![0], (**item).clone()),
            Layout::Fixed(item, n) => Self::Fixed(Box::new(Column::new(item)), *n, (**item).clone()),
            Layout::Empty => unreachable!("an empty message has no column"),
        }
    }

    /// Reads one value of this column's type from the wire.
    pub fn decode(&mut self, r: &mut Reader) -> Result<(), DecodeError> {
        match self {
            Self::Bool(b) => b.append_value(r.u8()? != 0),
            Self::I8(b) => b.append_value(r.i8()?),
            Self::U8(b) => b.append_value(r.u8()?),
            Self::I16(b) => b.append_value(r.i16()?),
            Self::U16(b) => b.append_value(r.u16()?),
            Self::I32(b) => b.append_value(r.i32()?),
            Self::U32(b) => b.append_value(r.u32()?),
            Self::I64(b) => b.append_value(r.i64()?),
            Self::U64(b) => b.append_value(r.u64()?),
            Self::F32(b) => b.append_value(r.f32()?),
            Self::F64(b) => b.append_value(r.f64()?),
            Self::Utf8(b, false) => b.append_value(r.string()?),
            Self::Utf8(b, true) => b.append_value(r.wstring()?),
            Self::Bytes(b) => {
                let n = r.seq_len(1)?;
                b.append_value(r.take(n)?);
            }
            Self::FixedBytes(b, n) => b.append_value(r.take(*n)?).expect("take gives the builder's width"),
            Self::Time(b) => b.append_value(r.time()?),
            Self::Duration(b) => b.append_value(r.duration()?),
            Self::Struct(s) => s.decode(r)?,
            Self::List(child, offsets, item) => {
                let n = r.seq_len(min_wire_size(item))?;
                child.decode_many(r, n)?;
                let last = *offsets.last().expect("starts with 0");
                offsets.push(last + n as i32);
            }
            Self::Fixed(child, n, _) => child.decode_many(r, *n)?,
            Self::Skip(layout) => skip(layout, r)?,
        }
        Ok(())
    }

    /// `n` values in a row: primitive arrays are read as one block.
    fn decode_many(&mut self, r: &mut Reader, n: usize) -> Result<(), DecodeError> {
        macro_rules! block {
            ($b:expr, $t:ty) => {{
                let (bytes, big) = r.prim_block(n, std::mem::size_of::<$t>())?;
                extend_block!($b, $t, bytes, big);
            }};
        }
        match self {
            Self::I8(b) => block!(b, i8),
            Self::U8(b) => block!(b, u8),
            Self::I16(b) => block!(b, i16),
            Self::U16(b) => block!(b, u16),
            Self::I32(b) => block!(b, i32),
            Self::U32(b) => block!(b, u32),
            Self::I64(b) => block!(b, i64),
            Self::U64(b) => block!(b, u64),
            Self::F32(b) => block!(b, f32),
            Self::F64(b) => block!(b, f64),
            other => {
                for _ in 0..n {
                    other.decode(r)?;
                }
            }
        }
        Ok(())
    }

    /// Appends one value from a JSON message (field values as JSON Schema declared them).
    pub fn decode_json(&mut self, v: &Value) -> Result<(), DecodeError> {
        let mismatch = |want: &'static str| DecodeError::json(JsonProblem::Expected { want, found: kind(v) });
        match self {
            Self::Bool(b) => b.append_value(v.as_bool().ok_or_else(|| mismatch("a boolean"))?),
            Self::I64(b) => b.append_value(v.as_i64().ok_or_else(|| mismatch("an integer"))?),
            Self::F64(b) => b.append_value(json_number(v).ok_or_else(|| mismatch("a number"))?),
            Self::Utf8(b, _) => b.append_value(v.as_str().ok_or_else(|| mismatch("a string"))?),
            Self::Bytes(b) => {
                let s = v.as_str().ok_or_else(|| mismatch("a base64 string"))?;
                let bytes = base64::engine::general_purpose::STANDARD.decode(s).map_err(|e| DecodeError::json(JsonProblem::Base64(e)))?;
                b.append_value(bytes);
            }
            Self::Struct(s) => s.decode_json(v)?,
            Self::List(child, offsets, _) => {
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

    pub fn finish(&mut self) -> ArrayRef {
        match self {
            Self::Bool(b) => Arc::new(b.finish()),
            Self::I8(b) => Arc::new(b.finish()),
            Self::U8(b) => Arc::new(b.finish()),
            Self::I16(b) => Arc::new(b.finish()),
            Self::U16(b) => Arc::new(b.finish()),
            Self::I32(b) => Arc::new(b.finish()),
            Self::U32(b) => Arc::new(b.finish()),
            Self::I64(b) => Arc::new(b.finish()),
            Self::U64(b) => Arc::new(b.finish()),
            Self::F32(b) => Arc::new(b.finish()),
            Self::F64(b) => Arc::new(b.finish()),
            Self::Utf8(b, _) => Arc::new(b.finish()),
            Self::Bytes(b) => Arc::new(b.finish()),
            Self::FixedBytes(b, _) => Arc::new(b.finish()),
            Self::Time(b) => Arc::new(b.finish()),
            Self::Duration(b) => Arc::new(b.finish()),
            Self::Struct(s) => s.finish(),
            Self::List(child, offsets, item) => {
                let values = child.finish();
                let offsets = OffsetBuffer::new(std::mem::replace(offsets, vec![0]).into());
                let field = Arc::new(Field::new("item", item.data_type(), false));
                Arc::new(ListArray::try_new(field, offsets, values, None).expect("offsets match values"))
            }
            Self::Fixed(child, n, item) => {
                let values = child.finish();
                let field = Arc::new(Field::new("item", item.data_type(), false));
                Arc::new(FixedSizeListArray::try_new(field, *n as i32, values, None).expect("n values per row"))
            }
            Self::Skip(_) => unreachable!("fields without columns are not finished"),
        }
    }
}

/// Reads past a value made only of messages without fields: their CDR dummy bytes and the
/// sequence counts around them.
fn skip(layout: &Layout, r: &mut Reader) -> Result<(), DecodeError> {
    match layout {
        Layout::Empty => r.empty_message()?,
        Layout::Struct(fields) => {
            for (_, l) in fields {
                skip(l, r)?;
            }
        }
        Layout::List(item) => {
            let n = r.seq_len(min_wire_size(item))?;
            for _ in 0..n {
                skip(item, r)?;
            }
        }
        Layout::Fixed(item, n) => {
            for _ in 0..*n {
                skip(item, r)?;
            }
        }
        _ => unreachable!("only layouts without columns are skipped"),
    }
    Ok(())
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

/// The fewest wire bytes one element can take, to bound a sequence count by the bytes left.
fn min_wire_size(l: &Layout) -> usize {
    match l {
        Layout::Prim(p) => p.size(),
        Layout::String | Layout::WString | Layout::Bytes => 4,
        Layout::FixedBytes(n) => *n,
        Layout::Time | Layout::Duration => 8,
        Layout::Struct(_) => 0,
        Layout::List(_) => 4,
        Layout::Fixed(item, n) => n * min_wire_size(item),
        Layout::Empty => 0,
    }
}
