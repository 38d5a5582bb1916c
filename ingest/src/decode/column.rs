//! Columns shaped like a [`FieldLayout`], filled straight from the wire (no intermediate value
//! tree), one message at a time (the JSON codec fills them too: `json.rs`). Plain vectors rather
//! than Arrow builders: they can be sized for a whole unit once its first message shows how much
//! a row holds, and they become Arrow buffers without a copy.

use std::sync::Arc;

use arrow::array::{
    ArrayRef, BinaryArray, BooleanArray, DurationNanosecondArray, FixedSizeBinaryArray,
    FixedSizeListArray, ListArray, PrimitiveArray, StringArray, StructArray,
    TimestampNanosecondArray,
};
use arrow::buffer::{Buffer, OffsetBuffer, ScalarBuffer};
use arrow::datatypes::{
    ArrowPrimitiveType, Field, Float32Type, Float64Type, Int16Type, Int32Type, Int64Type, Int8Type,
    UInt16Type, UInt32Type, UInt64Type, UInt8Type,
};

use super::layout::{struct_fields, FieldLayout};
use super::wire::{Reader, RunLayout, Wire};
use super::DecodeError;
use crate::msgdef::Primitive;

pub enum Column {
    Bool(Vec<bool>),
    I8(Vec<i8>),
    U8(Vec<u8>),
    I16(Vec<i16>),
    U16(Vec<u16>),
    I32(Vec<i32>),
    U32(Vec<u32>),
    I64(Vec<i64>),
    U64(Vec<u64>),
    F32(Vec<f32>),
    F64(Vec<f64>),
    /// UTF-8 strings (every value pushed is a `&str`); true for wide strings on the wire.
    Utf8(VarValues, bool),
    Bytes(VarValues),
    FixedBytes {
        values: Vec<u8>,
        width: usize,
        len: usize,
    },
    Time(Vec<i64>),
    Duration(Vec<i64>),
    Struct(StructColumn),
    /// A list's items, where each row's end, their layout, and the fewest wire bytes an item
    /// takes (at least 1: it bounds a count by the bytes left), computed once.
    List {
        child: Box<Column>,
        offsets: Vec<i32>,
        item: FieldLayout,
        min_item: usize,
    },
    /// `n` values of `item` a row; `rows` counted, as `n` may be 0 (`float32[0]`).
    Fixed {
        child: Box<Column>,
        n: usize,
        item: FieldLayout,
        rows: usize,
    },
    /// A field made only of messages without fields: read from the wire, no column.
    Skip(FieldLayout),
}

/// What reading a binary message gives: its error boxed, so that the result of every field read
/// (a call per field) fits a register.
pub type Decoded = Result<(), Box<DecodeError>>;

/// Variable-length values as Arrow lays them out: their bytes end to end, and where each ends.
pub struct VarValues {
    bytes: Vec<u8>,
    ends: Vec<i32>,
}

impl VarValues {
    fn new() -> Self {
        Self { bytes: Vec::new(), ends: vec![0] }
    }

    pub fn push(&mut self, value: &[u8]) {
        self.bytes.extend_from_slice(value);
        // The same limit as Arrow's builders: 2 GiB of values in one column of one unit.
        self.ends.push(
            i32::try_from(self.bytes.len()).expect("a unit's strings of one column fit in 2 GiB"),
        );
    }

    fn reserve(&mut self, rows: usize, more: usize) {
        reserve(&mut self.bytes, rows, more);
        reserve(&mut self.ends, rows, more);
    }

    fn take(&mut self) -> (OffsetBuffer<i32>, Buffer) {
        let ends = std::mem::replace(&mut self.ends, vec![0]);
        // SAFETY: the ends start at 0 and grow with every value pushed.
        let offsets = unsafe { OffsetBuffer::new_unchecked(ScalarBuffer::from(ends)) };
        (offsets, Buffer::from_vec(std::mem::take(&mut self.bytes)))
    }
}

/// Room for `more` rows beyond the `rows` that `v` holds now, at the same number of values a row.
fn reserve<T>(v: &mut Vec<T>, rows: usize, more: usize) {
    v.reserve(v.len() / rows * more);
}

fn primitive<T: ArrowPrimitiveType>(v: &mut Vec<T::Native>) -> ArrayRef {
    Arc::new(PrimitiveArray::<T>::new(ScalarBuffer::from(std::mem::take(v)), None))
}

/// The fields of a message, side by side. Fields that are structs themselves are dissolved into
/// their fields (the leaves) and rebuilt only when the columns are finished, so that a message is
/// read as one flat series of steps: no call per nested struct (a header, a pose's position),
/// and a run of fixed-size fields (a stamp and its sequence number, a wrench's six forces and
/// torques) checked against the bytes left once rather than field by field.
pub struct StructColumn {
    pub(super) fields: Vec<(String, FieldLayout)>,
    /// The fields that are not structs with columns, in wire order, nested structs' among them.
    pub(super) leaves: Vec<Column>,
    /// Each leaf's own field name: the innermost field that failed names the error.
    names: Vec<String>,
    steps: Vec<Step>,
    pub len: usize,
    /// The layout of the leaves when every one is a number: a list of such structs (taxels,
    /// 3-vectors) is read as one block and scattered into the columns.
    packed: Option<[RunLayout; 3]>,
}

/// One step of reading a struct from the wire.
enum Step {
    /// A leaf read on its own: a string, a list, a lone number.
    Leaf(usize),
    /// Leaves `first..` that are fixed-size numbers or times, laid out under each alignment rule.
    Run { first: usize, layouts: [RunLayout; 3] },
}

/// A leaf's (wire size, alignment unit) when it is a fixed-size number or time.
fn fixed_size(layout: &FieldLayout) -> Option<(usize, usize)> {
    match layout {
        FieldLayout::Prim(p) => Some((p.size(), p.size())),
        FieldLayout::Time | FieldLayout::Duration => Some((8, 4)),
        _ => None,
    }
}

/// The leaves of `fields`, nested structs' fields in their place.
fn flatten<'a>(fields: &'a [(String, FieldLayout)], out: &mut Vec<(&'a str, &'a FieldLayout)>) {
    for (name, layout) in fields {
        match layout {
            FieldLayout::Struct(inner) if layout.has_columns() => flatten(inner, out),
            _ => out.push((name, layout)),
        }
    }
}

impl StructColumn {
    pub fn new(fields: &[(String, FieldLayout)]) -> Self {
        let mut flat = Vec::new();
        flatten(fields, &mut flat);
        let mut steps = Vec::new();
        let mut i = 0;
        while i < flat.len() {
            let run: Vec<(usize, usize)> =
                flat[i..].iter().map_while(|(_, l)| fixed_size(l)).collect();
            if run.len() >= 2 {
                steps.push(Step::Run { first: i, layouts: RunLayout::all(&run) });
                i += run.len();
            } else {
                steps.push(Step::Leaf(i));
                i += 1;
            }
        }
        let numbers: Option<Vec<(usize, usize)>> = flat
            .iter()
            .map(
                |(_, l)| {
                    if let FieldLayout::Prim(p) = l {
                        Some((p.size(), p.size()))
                    } else {
                        None
                    }
                },
            )
            .collect();
        Self {
            fields: fields.to_vec(),
            leaves: flat.iter().map(|(_, l)| Column::new(l)).collect(),
            names: flat.iter().map(|(n, _)| n.to_string()).collect(),
            steps,
            len: 0,
            packed: numbers.filter(|n| !n.is_empty()).map(|n| RunLayout::all(&n)),
        }
    }

    /// Whether the message has no fields at all.
    pub fn is_empty_message(&self) -> bool {
        self.leaves.is_empty()
    }

    /// The first leaf: a raw table's `data`.
    pub fn first_leaf(&mut self) -> Option<&mut Column> {
        self.leaves.first_mut()
    }

    /// Makes room for `more` rows like the `rows` held now (a unit's first message shows what a
    /// row of its table holds): one allocation per column instead of a doubling series.
    pub fn reserve(&mut self, rows: usize, more: usize) {
        if rows == 0 {
            return;
        }
        for leaf in &mut self.leaves {
            leaf.reserve(rows, more);
        }
    }

    /// Reads `n` structs in a row as one block when they are packed; false when they are not (or
    /// the block does not fit) and nothing was read.
    fn decode_packed(&mut self, r: &mut Reader, n: usize) -> bool {
        let Some(layouts) = &self.packed else { return false };
        let layout = &layouts[r.alignment_rule() as usize];
        let Some((block, stride, big)) = r.packed_block(layout, n) else { return false };
        for (leaf, &offset) in self.leaves.iter_mut().zip(&layout.offsets) {
            leaf.gather(block, n, stride, offset, big);
        }
        self.len += n;
        true
    }

    pub fn decode(&mut self, r: &mut Reader) -> Decoded {
        for step in &self.steps {
            match step {
                Step::Leaf(i) => decode_leaf(&mut self.leaves[*i], &self.names[*i], r)?,
                Step::Run { first, layouts } => {
                    let layout = &layouts[r.alignment_rule() as usize];
                    let leaves = &mut self.leaves[*first..*first + layout.offsets.len()];
                    match r.run(layout) {
                        Some(wire) => leaves
                            .iter_mut()
                            .zip(&layout.offsets)
                            .for_each(|(leaf, &at)| leaf.read_at(&wire, at)),
                        // Off its alignment or cut short: field by field, which says where.
                        None => {
                            for (leaf, name) in leaves.iter_mut().zip(&self.names[*first..]) {
                                decode_leaf(leaf, name, r)?;
                            }
                        }
                    }
                }
            }
        }
        self.len += 1;
        Ok(())
    }

    /// The columns, in field order (fields without columns left out), nested structs rebuilt.
    pub fn finish_columns(&mut self) -> Vec<ArrayRef> {
        let len = std::mem::take(&mut self.len);
        finish_fields(&self.fields, &mut self.leaves.iter_mut(), len)
    }

    fn finish(&mut self) -> ArrayRef {
        let len = self.len;
        let columns = self.finish_columns();
        Arc::new(
            StructArray::try_new_with_length(struct_fields(&self.fields), columns, None, len)
                .expect("children match their fields"),
        )
    }
}

/// Reads one leaf, naming the field when the wire is what failed.
#[inline(always)]
fn decode_leaf(leaf: &mut Column, name: &str, r: &mut Reader) -> Decoded {
    leaf.decode(r).map_err(|e| match *e {
        DecodeError::Wire(problem) => {
            Box::new(DecodeError::Field { field: name.to_owned(), problem })
        }
        named => Box::new(named),
    })
}

/// The arrays of `fields` from their leaves, `len` rows, nested structs rebuilt.
fn finish_fields(
    fields: &[(String, FieldLayout)],
    leaves: &mut std::slice::IterMut<Column>,
    len: usize,
) -> Vec<ArrayRef> {
    let mut columns = Vec::with_capacity(fields.len());
    for (_, layout) in fields {
        match layout {
            FieldLayout::Struct(inner) if layout.has_columns() => {
                let children = finish_fields(inner, leaves, len);
                columns.push(Arc::new(
                    StructArray::try_new_with_length(struct_fields(inner), children, None, len)
                        .expect("children match their fields"),
                ) as ArrayRef);
            }
            _ => match leaves.next().expect("a leaf for every field") {
                Column::Skip(_) => {}
                leaf => columns.push(leaf.finish()),
            },
        }
    }
    columns
}

impl Column {
    pub fn new(layout: &FieldLayout) -> Self {
        if !layout.has_columns() {
            return Self::Skip(layout.clone());
        }
        match layout {
            FieldLayout::Prim(p) => match p {
                Primitive::Bool => Self::Bool(Vec::new()),
                Primitive::Int8 => Self::I8(Vec::new()),
                Primitive::UInt8 => Self::U8(Vec::new()),
                Primitive::Int16 => Self::I16(Vec::new()),
                Primitive::UInt16 => Self::U16(Vec::new()),
                Primitive::Int32 => Self::I32(Vec::new()),
                Primitive::UInt32 => Self::U32(Vec::new()),
                Primitive::Int64 => Self::I64(Vec::new()),
                Primitive::UInt64 => Self::U64(Vec::new()),
                Primitive::Float32 => Self::F32(Vec::new()),
                Primitive::Float64 => Self::F64(Vec::new()),
            },
            FieldLayout::String => Self::Utf8(VarValues::new(), false),
            FieldLayout::WString => Self::Utf8(VarValues::new(), true),
            FieldLayout::Bytes => Self::Bytes(VarValues::new()),
            FieldLayout::FixedBytes(n) => {
                Self::FixedBytes { values: Vec::new(), width: *n, len: 0 }
            }
            FieldLayout::Time => Self::Time(Vec::new()),
            FieldLayout::Duration => Self::Duration(Vec::new()),
            FieldLayout::Struct(fields) => Self::Struct(StructColumn::new(fields)),
            FieldLayout::List(item) => Self::List {
                child: Box::new(Column::new(item)),
                offsets: vec![0],
                item: (**item).clone(),
                min_item: min_wire_size(item).max(1),
            },
            FieldLayout::Fixed(item, n) => Self::Fixed {
                child: Box::new(Column::new(item)),
                n: *n,
                item: (**item).clone(),
                rows: 0,
            },
            FieldLayout::Empty => unreachable!("an empty message has no column"),
        }
    }

    fn reserve(&mut self, rows: usize, more: usize) {
        match self {
            Self::Bool(v) => reserve(v, rows, more),
            Self::I8(v) => reserve(v, rows, more),
            Self::U8(v) => reserve(v, rows, more),
            Self::I16(v) => reserve(v, rows, more),
            Self::U16(v) => reserve(v, rows, more),
            Self::I32(v) => reserve(v, rows, more),
            Self::U32(v) => reserve(v, rows, more),
            Self::I64(v) | Self::Time(v) | Self::Duration(v) => reserve(v, rows, more),
            Self::U64(v) => reserve(v, rows, more),
            Self::F32(v) => reserve(v, rows, more),
            Self::F64(v) => reserve(v, rows, more),
            Self::Utf8(v, _) | Self::Bytes(v) => v.reserve(rows, more),
            Self::FixedBytes { values, .. } => reserve(values, rows, more),
            Self::Struct(s) => s.reserve(rows, more),
            Self::List { child, offsets, .. } => {
                offsets.reserve((offsets.len() - 1) / rows * more);
                child.reserve(rows, more);
            }
            Self::Fixed { child, .. } => child.reserve(rows, more),
            Self::Skip(_) => {}
        }
    }

    /// Reads one value of this column's type from the wire. Numbers are read here, inlined into
    /// the loop over a struct's fields (a call per field was a tenth of decoding); the rest in
    /// `decode_other`.
    #[inline(always)]
    pub fn decode(&mut self, r: &mut Reader) -> Decoded {
        match self {
            Self::Bool(v) => v.push(r.u8()? != 0),
            Self::I8(v) => v.push(r.i8()?),
            Self::U8(v) => v.push(r.u8()?),
            Self::I16(v) => v.push(r.i16()?),
            Self::U16(v) => v.push(r.u16()?),
            Self::I32(v) => v.push(r.i32()?),
            Self::U32(v) => v.push(r.u32()?),
            Self::I64(v) => v.push(r.i64()?),
            Self::U64(v) => v.push(r.u64()?),
            Self::F32(v) => v.push(r.f32()?),
            Self::F64(v) => v.push(r.f64()?),
            Self::Time(v) => v.push(r.time()?),
            other => other.decode_other(r)?,
        }
        Ok(())
    }

    /// Appends the number or time at `at` in a run whose bytes were checked as a whole.
    #[inline(always)]
    fn read_at(&mut self, wire: &Wire, at: usize) {
        macro_rules! num {
            ($t:ty) => {{
                let bytes: [u8; std::mem::size_of::<$t>()] = wire.bytes
                    [at..at + std::mem::size_of::<$t>()]
                    .try_into()
                    .expect("the size of the number");
                if wire.big_endian {
                    <$t>::from_be_bytes(bytes)
                } else {
                    <$t>::from_le_bytes(bytes)
                }
            }};
        }
        match self {
            Self::Bool(v) => v.push(wire.bytes[at] != 0),
            Self::I8(v) => v.push(num!(i8)),
            Self::U8(v) => v.push(num!(u8)),
            Self::I16(v) => v.push(num!(i16)),
            Self::U16(v) => v.push(num!(u16)),
            Self::I32(v) => v.push(num!(i32)),
            Self::U32(v) => v.push(num!(u32)),
            Self::I64(v) => v.push(num!(i64)),
            Self::U64(v) => v.push(num!(u64)),
            Self::F32(v) => v.push(num!(f32)),
            Self::F64(v) => v.push(num!(f64)),
            Self::Time(v) => v.push(wire.time(at)),
            Self::Duration(v) => v.push(wire.duration(at)),
            _ => unreachable!("runs hold only numbers and times"),
        }
    }

    #[inline(never)]
    fn decode_other(&mut self, r: &mut Reader) -> Decoded {
        match self {
            Self::Utf8(v, false) => v.push(r.string()?.as_bytes()),
            Self::Utf8(v, true) => v.push(r.wstring()?.as_bytes()),
            Self::Bytes(v) => {
                let n = r.seq_len(1)?;
                v.push(r.take(n)?);
            }
            Self::FixedBytes { values, width, len } => {
                values.extend_from_slice(r.take(*width)?);
                *len += 1;
            }
            Self::Duration(v) => v.push(r.duration()?),
            Self::Struct(s) => s.decode(r)?,
            Self::List { child, offsets, min_item, .. } => {
                // Elements that take no bytes (`uint8[0]`) still make rows: the bytes left bound
                // their count as they bound every other's.
                let n = r.seq_len(*min_item)?;
                child.decode_many(r, n)?;
                let last = *offsets.last().expect("starts with 0");
                offsets.push(last + n as i32);
            }
            Self::Fixed { child, n, item, rows } => {
                if min_wire_size(item) == 0 {
                    r.bound_count(*n, 1)?;
                }
                child.decode_many(r, *n)?;
                *rows += 1;
            }
            Self::Skip(layout) => skip(layout, r)?,
            _ => unreachable!("numbers are read by decode"),
        }
        Ok(())
    }

    /// `n` values in a row: numbers, and structs of numbers, are read as one block; strings in
    /// one loop.
    fn decode_many(&mut self, r: &mut Reader, n: usize) -> Decoded {
        if let Some(size) = self.number_size() {
            let (bytes, big) = r.prim_block(n, size)?;
            self.gather(bytes, n, size, 0, big);
            return Ok(());
        }
        if let Self::Struct(s) = self {
            if n > 0 && s.decode_packed(r, n) {
                return Ok(());
            }
        }
        // Lists of strings (joint names, frame ids of a TF message) straight into their values:
        // not through the dispatch of every value's type.
        if let Self::Utf8(v, false) = self {
            for _ in 0..n {
                v.push(r.string()?.as_bytes());
            }
            return Ok(());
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

    /// Appends the value at `offset` of each of the `n` `stride`-byte elements of `block` (a run
    /// of numbers, `stride` their size, or one field of a run of structs): a number column.
    fn gather(&mut self, block: &[u8], n: usize, stride: usize, offset: usize, big: bool) {
        // `$bits`: the integer the value's bytes are read as; `$from` makes the value of it. The
        // byte order is chosen once, not per value.
        macro_rules! gather {
            ($v:expr, $bits:ty, $from:expr) => {
                if big {
                    gather_values($v, block, n, stride, offset, |b: $bits| {
                        $from(<$bits>::from_be(b))
                    })
                } else {
                    gather_values($v, block, n, stride, offset, |b: $bits| {
                        $from(<$bits>::from_le(b))
                    })
                }
            };
        }
        match self {
            Self::Bool(v) => v.extend(block.chunks_exact(stride).take(n).map(|s| s[offset] != 0)),
            Self::I8(v) => gather!(v, i8, |x: i8| x),
            Self::U8(v) => gather!(v, u8, |x: u8| x),
            Self::I16(v) => gather!(v, i16, |x: i16| x),
            Self::U16(v) => gather!(v, u16, |x: u16| x),
            Self::I32(v) => gather!(v, i32, |x: i32| x),
            Self::U32(v) => gather!(v, u32, |x: u32| x),
            Self::I64(v) => gather!(v, i64, |x: i64| x),
            Self::U64(v) => gather!(v, u64, |x: u64| x),
            Self::F32(v) => gather!(v, u32, f32::from_bits),
            Self::F64(v) => gather!(v, u64, f64::from_bits),
            _ => unreachable!("packed structs hold only fixed-size numbers"),
        }
    }

    pub fn finish(&mut self) -> ArrayRef {
        match self {
            Self::Bool(v) => Arc::new(BooleanArray::from(std::mem::take(v))),
            Self::I8(v) => primitive::<Int8Type>(v),
            Self::U8(v) => primitive::<UInt8Type>(v),
            Self::I16(v) => primitive::<Int16Type>(v),
            Self::U16(v) => primitive::<UInt16Type>(v),
            Self::I32(v) => primitive::<Int32Type>(v),
            Self::U32(v) => primitive::<UInt32Type>(v),
            Self::I64(v) => primitive::<Int64Type>(v),
            Self::U64(v) => primitive::<UInt64Type>(v),
            Self::F32(v) => primitive::<Float32Type>(v),
            Self::F64(v) => primitive::<Float64Type>(v),
            Self::Utf8(v, _) => {
                let (offsets, bytes) = v.take();
                // SAFETY: every value pushed was a `&str`, so each one, and all of them, are UTF-8.
                Arc::new(unsafe { StringArray::new_unchecked(offsets, bytes, None) })
            }
            Self::Bytes(v) => {
                let (offsets, bytes) = v.take();
                Arc::new(BinaryArray::new(offsets, bytes, None))
            }
            Self::FixedBytes { values, width, len } => {
                let values = Buffer::from_vec(std::mem::take(values));
                let array = FixedSizeBinaryArray::try_new_with_len(
                    *width as i32,
                    values,
                    None,
                    std::mem::take(len),
                );
                Arc::new(array.expect("width bytes a value"))
            }
            Self::Time(v) => Arc::new(
                TimestampNanosecondArray::new(ScalarBuffer::from(std::mem::take(v)), None)
                    .with_timezone("UTC"),
            ),
            Self::Duration(v) => {
                Arc::new(DurationNanosecondArray::new(ScalarBuffer::from(std::mem::take(v)), None))
            }
            Self::Struct(s) => s.finish(),
            Self::List { child, offsets, item, .. } => {
                let values = child.finish();
                let offsets = OffsetBuffer::new(std::mem::replace(offsets, vec![0]).into());
                let field = Arc::new(Field::new("item", item.data_type(), false));
                Arc::new(
                    ListArray::try_new(field, offsets, values, None).expect("offsets match values"),
                )
            }
            Self::Fixed { child, n, item, rows } => {
                let values = child.finish();
                let field = Arc::new(Field::new("item", item.data_type(), false));
                let rows = std::mem::take(rows);
                Arc::new(
                    FixedSizeListArray::try_new_with_length(field, *n as i32, values, None, rows)
                        .expect("n values per row"),
                )
            }
            Self::Skip(_) => unreachable!("fields without columns are not finished"),
        }
    }
}

/// Appends to `v` the value at `offset` of each of the `n` `stride`-byte elements of `block`,
/// read as the bits `B` and made a value by `value`.
#[inline(always)]
fn gather_values<B: Copy, V>(
    v: &mut Vec<V>,
    block: &[u8],
    n: usize,
    stride: usize,
    offset: usize,
    value: impl Fn(B) -> V,
) {
    let size = std::mem::size_of::<B>();
    // Every read below lies inside the block (`n` whole elements): checked once here, not per
    // value. (The caller's count, not the block's length over the stride: a division for every
    // run of values.)
    assert!(
        offset + size <= stride && n.checked_mul(stride).is_some_and(|b| b <= block.len()),
        "{n} elements of {stride} bytes with a field of {size} at {offset} lie inside the block"
    );
    // Written into the spare capacity with a pointer stepping by the stride: indexing as
    // `i * stride` kept the stride in memory and multiplied for every value.
    v.reserve(n);
    let len = v.len();
    let slots = &mut v.spare_capacity_mut()[..n];
    // Stepped with wrapping arithmetic: the pointer past the last value (or at `offset` of an
    // empty block) is never read.
    let mut at = block.as_ptr().wrapping_add(offset);
    for slot in slots {
        // SAFETY: value `i` is read from bytes `i * stride + offset ..+ size`, inside the block
        // as asserted; unaligned reads, as the wire packs its values.
        slot.write(value(unsafe { std::ptr::read_unaligned(at as *const B) }));
        at = at.wrapping_add(stride);
    }
    // SAFETY: the loop wrote the `n` slots after `len`.
    unsafe { v.set_len(len + n) };
}

/// Reads past a value made only of messages without fields: their CDR dummy bytes and the
/// sequence counts around them. A value that takes no bytes at all (ROS1 writes nothing for an
/// empty message) is passed over whatever its count, in no time.
fn skip(layout: &FieldLayout, r: &mut Reader) -> Decoded {
    if reads_nothing(layout, r) {
        return Ok(());
    }
    match layout {
        FieldLayout::Empty => r.empty_message()?,
        FieldLayout::Struct(fields) => {
            for (_, l) in fields {
                skip(l, r)?;
            }
        }
        FieldLayout::List(item) => {
            let n = r.seq_len(min_wire_size(item))?;
            if !reads_nothing(item, r) {
                for _ in 0..n {
                    skip(item, r)?;
                }
            }
        }
        FieldLayout::Fixed(item, n) => {
            for _ in 0..*n {
                skip(item, r)?;
            }
        }
        _ => unreachable!("only layouts without columns are skipped"),
    }
    Ok(())
}

/// Whether skipping a value of `layout` reads no byte: empty messages in ROS1 (CDR writes a
/// dummy byte for each), structs and fixed arrays of them.
fn reads_nothing(layout: &FieldLayout, r: &Reader) -> bool {
    match layout {
        FieldLayout::Empty => r.empty_message_size() == 0,
        FieldLayout::Struct(fields) => fields.iter().all(|(_, l)| reads_nothing(l, r)),
        FieldLayout::Fixed(item, n) => *n == 0 || reads_nothing(item, r),
        _ => false,
    }
}

/// The fewest wire bytes one element can take, to bound a sequence count by the bytes left.
fn min_wire_size(l: &FieldLayout) -> usize {
    match l {
        FieldLayout::Prim(p) => p.size(),
        FieldLayout::String | FieldLayout::WString | FieldLayout::Bytes => 4,
        FieldLayout::FixedBytes(n) => *n,
        FieldLayout::Time | FieldLayout::Duration => 8,
        FieldLayout::Struct(_) => 0,
        FieldLayout::List(_) => 4,
        FieldLayout::Fixed(item, n) => n.saturating_mul(min_wire_size(item)),
        FieldLayout::Empty => 0,
    }
}

#[cfg(test)]
mod tests {
    use arrow::array::{Array, AsArray};
    use arrow::datatypes::{
        DurationNanosecondType, Float64Type, Int16Type, TimestampNanosecondType, UInt16Type,
        UInt32Type, UInt8Type,
    };

    use super::super::Codec;

    const DEF: &str = "Taxel[] taxels\nVec3[] vectors\nMixed[] mixed\n================================================================================\nMSG: p/Taxel\nuint16 x\nuint16 y\nuint16 z\n================================================================================\nMSG: p/Vec3\nfloat64 x\nfloat64 y\nfloat64 z\n================================================================================\nMSG: p/Mixed\nuint8 a\nuint32 b\n";

    /// The three lists' columns after decoding one message.
    fn decode(encoding: &str, schema_encoding: &str, bytes: &[u8]) -> Vec<arrow::array::ArrayRef> {
        let codec = Codec::compile("p/Msg", schema_encoding, DEF.as_bytes(), encoding).codec;
        let mut rows = codec.new_rows();
        codec.decode(bytes, &mut rows).unwrap();
        rows.finish_columns()
    }

    fn field(list: &arrow::array::ArrayRef, i: usize) -> &arrow::array::ArrayRef {
        list.as_list::<i32>().values().as_struct().column(i)
    }

    /// CDR as a writer lays it out, little- and big-endian (headers 0, 1 and 0, 0): members
    /// aligned to their size from the end of the header, the first struct of a run aligned to its
    /// first member.
    #[test]
    fn runs_of_number_structs_read_as_blocks_match_their_cdr_layout() {
        for big in [false, true] {
            let mut b = vec![0, u8::from(!big), 0, 0];
            macro_rules! put {
                ($v:expr) => {
                    b.extend(if big { $v.to_be_bytes() } else { $v.to_le_bytes() })
                };
            }
            put!(2u32);
            for v in [1u16, 2, 3, 0x0102, 0xfffe, 6] {
                put!(v);
            }
            // Offset 16: the count, then 4 bytes of padding before the first float64 at 24.
            put!(1u32);
            b.extend([0; 4]);
            for v in [0.5f64, -1.5, 2.25] {
                put!(v);
            }
            put!(2u32);
            for (a, v) in [(7u8, 70000u32), (8, 0x0102_0304)] {
                b.push(a);
                b.extend([0; 3]);
                put!(v);
            }
            let cols = decode("cdr", "ros2msg", &b);
            assert_eq!(
                field(&cols[0], 0).as_primitive::<UInt16Type>().values(),
                &[1, 0x0102],
                "big endian: {big}"
            );
            assert_eq!(field(&cols[0], 1).as_primitive::<UInt16Type>().values(), &[2, 0xfffe]);
            assert_eq!(field(&cols[0], 2).as_primitive::<UInt16Type>().values(), &[3, 6]);
            assert_eq!(field(&cols[1], 1).as_primitive::<Float64Type>().values(), &[-1.5]);
            assert_eq!(field(&cols[1], 2).as_primitive::<Float64Type>().values(), &[2.25]);
            assert_eq!(field(&cols[2], 0).as_primitive::<UInt8Type>().values(), &[7, 8]);
            assert_eq!(
                field(&cols[2], 1).as_primitive::<UInt32Type>().values(),
                &[70000, 0x0102_0304]
            );
        }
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

    /// A message as a CDR writer lays it out: members aligned to their size (up to `max_align`)
    /// from the end of the header.
    struct CdrWriter {
        b: Vec<u8>,
        big: bool,
        max_align: usize,
    }

    impl CdrWriter {
        fn new(big: bool, max_align: usize) -> Self {
            let kind = match (big, max_align) {
                (true, 8) => 0x00,
                (false, 8) => 0x01,
                (true, _) => 0x06,
                (false, _) => 0x07,
            };
            Self { b: vec![0, kind, 0, 0], big, max_align }
        }

        fn put(&mut self, le: &[u8], be: &[u8]) {
            let a = le.len().min(self.max_align);
            while (self.b.len() - 4) % a != 0 {
                self.b.push(0);
            }
            self.b.extend_from_slice(if self.big { be } else { le });
        }
    }

    /// Consecutive fixed-size fields across nested structs (a sequence number, a time, a
    /// duration, a float64) are read as one run where the wire lays them out as the run expects,
    /// field by field where it does not (a CDR run starting off its widest alignment): the values
    /// are the ones written either way, in every byte order and alignment rule.
    #[test]
    fn runs_of_fixed_fields_read_the_values_written() {
        let ros2 = "uint8 flag\np/Stamped s\nbool ok\nint16 i\n================================================================================\nMSG: p/Stamped\nuint32 seq\nbuiltin_interfaces/Time stamp\nbuiltin_interfaces/Duration d\nfloat64 v\n";
        // The run (seq .. i) starts at byte 4 of the CDR body: off the 8-byte alignment of its
        // float64 under the 8-byte rule (read field by field), on it under the 4-byte rule.
        for (big, max_align) in [(false, 8), (true, 8), (false, 4), (true, 4)] {
            let mut w = CdrWriter::new(big, max_align);
            w.put(&[7], &[7]);
            w.put(&0xffff_fff0u32.to_le_bytes(), &0xffff_fff0u32.to_be_bytes());
            for v in [-5i32 as u32, 123, -2i32 as u32, 4_000_000_000] {
                w.put(&v.to_le_bytes(), &v.to_be_bytes());
            }
            w.put(&2.5f64.to_le_bytes(), &2.5f64.to_be_bytes());
            w.put(&[1], &[1]);
            w.put(&(-300i16).to_le_bytes(), &(-300i16).to_be_bytes());
            let codec = Codec::compile("p/Msg", "ros2msg", ros2.as_bytes(), "cdr").codec;
            let mut rows = codec.new_rows();
            codec.decode(&w.b, &mut rows).unwrap();
            let cols = rows.finish_columns();
            let s = cols[1].as_struct();
            assert_eq!(cols[0].as_primitive::<UInt8Type>().value(0), 7);
            assert_eq!(
                s.column(0).as_primitive::<UInt32Type>().value(0),
                0xffff_fff0,
                "{big} {max_align}"
            );
            assert_eq!(
                s.column(1).as_primitive::<TimestampNanosecondType>().value(0),
                -5_000_000_000 + 123
            );
            assert_eq!(
                s.column(2).as_primitive::<DurationNanosecondType>().value(0),
                -2_000_000_000 + 4_000_000_000
            );
            assert_eq!(s.column(3).as_primitive::<Float64Type>().value(0), 2.5);
            assert!(cols[2].as_boolean().value(0));
            assert_eq!(cols[3].as_primitive::<Int16Type>().value(0), -300);
        }
        // ROS1: unsigned seconds of a time, signed nanoseconds of a duration.
        let ros1 = ros2
            .replace("builtin_interfaces/Time", "time")
            .replace("builtin_interfaces/Duration", "duration");
        let mut b = vec![7];
        for v in [0xffff_fff0u32, 3_000_000_000, 9, 1, -5i32 as u32] {
            b.extend(v.to_le_bytes());
        }
        b.extend(2.5f64.to_le_bytes());
        b.push(0);
        b.extend((-300i16).to_le_bytes());
        let codec = Codec::compile("p/Msg", "ros1msg", ros1.as_bytes(), "ros1").codec;
        let mut rows = codec.new_rows();
        codec.decode(&b, &mut rows).unwrap();
        let cols = rows.finish_columns();
        let s = cols[1].as_struct();
        assert_eq!(
            s.column(1).as_primitive::<TimestampNanosecondType>().value(0),
            3_000_000_000 * 1_000_000_000 + 9
        );
        assert_eq!(
            s.column(2).as_primitive::<DurationNanosecondType>().value(0),
            1_000_000_000 - 5
        );
        assert!(!cols[2].as_boolean().value(0));
        // Cut inside the run: the field it ends in is named.
        let e = codec.decode(&b[..12], &mut codec.new_rows()).unwrap_err().to_string();
        assert_eq!(e, "field stamp: message ends after 12 bytes, 4 more were needed at byte 9");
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

    /// Values that take no bytes on the wire make decoding neither loop nor allocate without
    /// bound: a list of empty messages (nothing in ROS1) is passed over whatever its count; a
    /// list or fixed array of elements with a column but no bytes (`uint8[0]`) is bounded by
    /// the bytes left, as every other count is.
    #[test]
    fn counts_of_values_without_bytes_are_free_or_bounded() {
        use super::super::wire::WireError;
        use super::super::DecodeError;
        let sep = "=".repeat(80);
        let decode = |def: String, bytes: &[u8]| {
            let codec = Codec::compile("p/Msg", "ros1msg", def.as_bytes(), "ros1").codec;
            assert!(codec.raw_reason().is_none(), "{def}");
            let mut rows = codec.new_rows();
            codec.decode(bytes, &mut rows).map(|()| rows.finish_columns())
        };
        let mut b = u32::MAX.to_le_bytes().to_vec();
        b.extend(7i32.to_le_bytes());
        let empties = format!("std_msgs/Empty[] nothing\nint32 x\n{sep}\nMSG: std_msgs/Empty\n");
        let columns = decode(empties, &b).expect("the empty messages skipped");
        assert_eq!(columns.len(), 1);
        assert_eq!(columns[0].as_primitive::<arrow::datatypes::Int32Type>().value(0), 7);

        let zero = format!(
            "\n{sep}\nMSG: p/Zero\nuint8[0] none\nstd_msgs/Empty e\n{sep}\nMSG: std_msgs/Empty\n"
        );
        for (field, count) in
            [("p/Zero[] zeros", u32::MAX as usize), ("p/Zero[100000000] zeros", 100_000_000)]
        {
            let e = decode(format!("{field}{zero}"), &u32::MAX.to_le_bytes()).unwrap_err();
            assert!(
                matches!(
                    e,
                    DecodeError::Field { problem: WireError::SequenceTooLong { count: c, .. }, .. }
                        if c == count
                ),
                "{field}: {e}"
            );
        }
    }

    /// Lists of strings (JointState's names) read every string, short or long, ASCII or not,
    /// with CDR's NUL and alignment, and an empty list between two full ones.
    #[test]
    fn lists_of_strings_hold_every_string_written() {
        let long = "panda_joint_with_a_name_over_32_bytes";
        let rows: [&[&str]; 3] = [&["panda_joint1", "Gelenk_ä", long], &[], &["j", ""]];
        let codec =
            Codec::compile("p/Msg", "ros2msg", b"string[] name\nuint8 after\n", "cdr").codec;
        let mut columns = codec.new_rows();
        for names in rows {
            let mut b = vec![0, 1, 0, 0];
            b.extend((names.len() as u32).to_le_bytes());
            for name in names {
                while b.len() % 4 != 0 {
                    b.push(0);
                }
                b.extend((name.len() as u32 + 1).to_le_bytes());
                b.extend(name.as_bytes());
                b.push(0);
            }
            b.push(9);
            codec.decode(&b, &mut columns).unwrap();
        }
        let columns = columns.finish_columns();
        let lists = columns[0].as_list::<i32>();
        for (i, names) in rows.iter().enumerate() {
            let got = lists.value(i);
            let got: Vec<&str> = got.as_string::<i32>().iter().map(Option::unwrap).collect();
            assert_eq!(got, *names);
        }
        assert_eq!(columns[1].as_primitive::<UInt8Type>().values(), &[9, 9, 9]);
        let mut bad = vec![0, 1, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0, 0xff, 0, 9];
        assert!(codec.decode(&bad, &mut codec.new_rows()).is_err());
        bad[12] = b'a';
        assert!(codec.decode(&bad, &mut codec.new_rows()).is_ok());
    }

    /// A fixed array of no values (`float32[0]`) still has one (empty) value per message.
    #[test]
    fn fixed_arrays_of_no_values_have_a_row_per_message() {
        for (schema, encoding, header) in
            [("ros1msg", "ros1", &[][..]), ("ros2msg", "cdr", &[0, 1, 0, 0])]
        {
            let codec =
                Codec::compile("p/Msg", schema, b"float32[0] none\nint32 x\n", encoding).codec;
            let mut rows = codec.new_rows();
            for x in 0..3i32 {
                let mut b = header.to_vec();
                b.extend(x.to_le_bytes());
                codec.decode(&b, &mut rows).unwrap();
            }
            let columns = rows.finish_columns();
            assert_eq!(columns.iter().map(|c| c.len()).collect::<Vec<_>>(), [3, 3], "{encoding}");
        }
    }
}
