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
    /// The fields' sizes when every one is a fixed-size number: a run of such structs (a list of
    /// taxels, of 3-vectors) is read as one block and scattered into the columns.
    packed: Option<Vec<usize>>,
    /// Each field's place in a packed struct, reused from run to run.
    offsets: Vec<usize>,
}

impl StructColumn {
    pub fn new(fields: &[(String, Layout)]) -> Self {
        Self {
            names: fields.iter().map(|(n, _)| n.clone()).collect(),
            layouts: fields.iter().map(|(_, l)| l.clone()).collect(),
            children: fields.iter().map(|(_, l)| Column::new(l)).collect(),
            len: 0,
            packed: fields.iter().map(|(_, l)| if let Layout::Prim(p) = l { Some(p.size()) } else { None }).collect::<Option<Vec<_>>>().filter(|s| !s.is_empty()),
            offsets: Vec::new(),
        }
    }

    /// Reads `n` structs in a row as one block when they are packed; false when they are not (or
    /// the block does not fit) and nothing was read.
    fn decode_packed(&mut self, r: &mut Reader, n: usize) -> bool {
        let Some(sizes) = &self.packed else { return false };
        let Some((block, stride, big)) = r.packed_block(sizes, n, &mut self.offsets) else { return false };
        for (child, &offset) in self.children.iter_mut().zip(&self.offsets) {
            child.gather(block, stride, offset, big);
        }
        self.len += n;
        true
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

    /// `n` values in a row: numbers, and structs of numbers, are read as one block.
    fn decode_many(&mut self, r: &mut Reader, n: usize) -> Result<(), DecodeError> {
        if let Some(size) = self.number_size() {
            let (bytes, big) = r.prim_block(n, size)?;
            self.gather(bytes, size, 0, big);
            return Ok(());
        }
        if let Self::Struct(s) = self {
            if n > 0 && s.decode_packed(r, n) {
                return Ok(());
            }
        }
        for _ in 0..n {
            self.decode(r)?;
        }
        Ok(())
    }

    /// The wire size of a number column's values; None for other columns.
    fn number_size(&self) -> Option<usize> {
        Some(match self {
            Self::Bool(_) | Self::I8(_) | Self::U8(_) => 1,
            Self::I16(_) | Self::U16(_) => 2,
            Self::I32(_) | Self::U32(_) | Self::F32(_) => 4,
            Self::I64(_) | Self::U64(_) | Self::F64(_) => 8,
            _ => return None,
        })
    }

    /// Appends the value at `offset` of every `stride`-byte element of `block` (a run of numbers,
    /// `stride` their size, or one field of a run of structs): a number column.
    fn gather(&mut self, block: &[u8], stride: usize, offset: usize, big: bool) {
        macro_rules! gather {
            ($b:expr, $t:ty) => {{
                const N: usize = std::mem::size_of::<$t>();
                // Stated once, so that the compiler drops the bounds check from every value.
                assert!(offset + N <= stride, "a field of {N} bytes at {offset} lies inside a {stride}-byte element");
                let at = |s: &[u8]| -> [u8; N] { s[offset..offset + N].try_into().expect("N bytes") };
                let values = block.chunks_exact(stride);
                // SAFETY: `chunks_exact` knows its exact length, as the builder requires; one
                // reservation and a loop without checks instead of a push per value.
                unsafe {
                    if big {
                        $b.append_trusted_len_iter(values.map(|s| <$t>::from_be_bytes(at(s))));
                    } else {
                        $b.append_trusted_len_iter(values.map(|s| <$t>::from_le_bytes(at(s))));
                    }
                }
            }};
        }
        match self {
            Self::Bool(b) => block.chunks_exact(stride).for_each(|s| b.append_value(s[offset] != 0)),
            Self::I8(b) => gather!(b, i8),
            Self::U8(b) => gather!(b, u8),
            Self::I16(b) => gather!(b, i16),
            Self::U16(b) => gather!(b, u16),
            Self::I32(b) => gather!(b, i32),
            Self::U32(b) => gather!(b, u32),
            Self::I64(b) => gather!(b, i64),
            Self::U64(b) => gather!(b, u64),
            Self::F32(b) => gather!(b, f32),
            Self::F64(b) => gather!(b, f64),
            _ => unreachable!("packed structs hold only fixed-size numbers"),
        }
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

#[cfg(test)]
mod tests {
    use arrow::array::{Array, AsArray};
    use arrow::datatypes::{Float64Type, UInt16Type, UInt32Type, UInt8Type};

    use super::super::Codec;

    const DEF: &str = "Taxel[] taxels\nVec3[] vectors\nMixed[] mixed\n================================================================================\nMSG: p/Taxel\nuint16 x\nuint16 y\nuint16 z\n================================================================================\nMSG: p/Vec3\nfloat64 x\nfloat64 y\nfloat64 z\n================================================================================\nMSG: p/Mixed\nuint8 a\nuint32 b\n";

    /// The three lists' columns after decoding one message.
    fn decode(encoding: &str, schema_encoding: &str, bytes: &[u8]) -> Vec<arrow::array::ArrayRef> {
        let codec = Codec::compile("p/Msg", schema_encoding, DEF.as_bytes(), encoding).codec;
        let mut rows = codec.new_rows();
        codec.decode(bytes, &mut rows).unwrap();
        rows.finish_columns()
    }

    fn field<'a>(list: &'a arrow::array::ArrayRef, i: usize) -> &'a arrow::array::ArrayRef {
        list.as_list::<i32>().values().as_struct().column(i)
    }

    /// Little-endian CDR as a writer lays it out: members aligned to their size from the end of
    /// the header, the first struct of a run aligned to its first member.
    #[test]
    fn runs_of_number_structs_read_as_blocks_match_their_cdr_layout() {
        let mut b = vec![0, 1, 0, 0];
        b.extend(2u32.to_le_bytes());
        for v in [1u16, 2, 3, 4, 5, 6] {
            b.extend(v.to_le_bytes());
        }
        // Offset 16: the count, then 4 bytes of padding before the first float64 at 24.
        b.extend(1u32.to_le_bytes());
        b.extend([0; 4]);
        for v in [0.5f64, -1.5, 2.25] {
            b.extend(v.to_le_bytes());
        }
        b.extend(2u32.to_le_bytes());
        for (a, v) in [(7u8, 70000u32), (8, 80000)] {
            b.push(a);
            b.extend([0; 3]);
            b.extend(v.to_le_bytes());
        }
        let cols = decode("cdr", "ros2msg", &b);
        assert_eq!(field(&cols[0], 1).as_primitive::<UInt16Type>().values(), &[2, 5]);
        assert_eq!(field(&cols[0], 2).as_primitive::<UInt16Type>().values(), &[3, 6]);
        assert_eq!(field(&cols[1], 2).as_primitive::<Float64Type>().values(), &[2.25]);
        assert_eq!(field(&cols[2], 0).as_primitive::<UInt8Type>().values(), &[7, 8]);
        assert_eq!(field(&cols[2], 1).as_primitive::<UInt32Type>().values(), &[70000, 80000]);
    }

    /// ROS1 packs members without padding.
    #[test]
    fn runs_of_number_structs_read_as_blocks_match_their_ros1_layout() {
        let mut b = Vec::new();
        b.extend(1u32.to_le_bytes());
        for v in [9u16, 10, 11] {
            b.extend(v.to_le_bytes());
        }
        b.extend(0u32.to_le_bytes());
        b.extend(2u32.to_le_bytes());
        for (a, v) in [(1u8, 5u32), (2, 6)] {
            b.push(a);
            b.extend(v.to_le_bytes());
        }
        let cols = decode("ros1", "ros1msg", &b);
        assert_eq!(field(&cols[0], 2).as_primitive::<UInt16Type>().values(), &[11]);
        assert_eq!(cols[1].len(), 1);
        assert_eq!(field(&cols[1], 0).len(), 0);
        assert_eq!(field(&cols[2], 1).as_primitive::<UInt32Type>().values(), &[5, 6]);
    }

    /// A run that the message ends inside is reported field by field, as without blocks.
    #[test]
    fn a_cut_run_names_the_field_it_ends_in() {
        let mut b = Vec::new();
        b.extend(2u32.to_le_bytes());
        for v in [1u16, 2, 3, 4] {
            b.extend(v.to_le_bytes());
        }
        let codec = Codec::compile("p/Msg", "ros1msg", DEF.as_bytes(), "ros1").codec;
        let mut rows = codec.new_rows();
        let e = codec.decode(&b, &mut rows).unwrap_err().to_string();
        assert_eq!(e, "field y: message ends after 12 bytes, 2 more were needed at byte 12");
    }
}
