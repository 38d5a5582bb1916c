//! How features map to Arrow columns, and typed extraction of their values.

use std::ops::Range;
use std::sync::Arc;

use arrow::array::RecordBatch;
use arrow::array::{
    Array, ArrayRef, AsArray, BooleanArray, FixedSizeListArray, Float32Array, Float64Array,
    Int32Array, Int64Array,
};
use arrow::datatypes::{
    DataType, Field, Fields, Float32Type, Float64Type, Int16Type, Int32Type, Int64Type, Int8Type,
    Schema, UInt16Type, UInt32Type, UInt64Type, UInt8Type,
};

use indexmap::IndexMap;

pub use crate::error::ColumnError;
use crate::meta::{Dtype, Feature};

/// Some values of a column, named `name[i]` (one value) or `name[start:end]` (end exclusive,
/// either bound left out): the one syntax of training columns, reward presets and policies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ColumnPart<'a> {
    pub column: &'a str,
    pub start: usize,
    /// None: to the column's end.
    pub end: Option<usize>,
}

impl<'a> ColumnPart<'a> {
    /// The part `name` names; none without a `[...]` suffix of numbers.
    pub fn parse(name: &'a str) -> Option<Self> {
        let (column, inside) = name.strip_suffix(']')?.rsplit_once('[')?;
        let bound = |b: &str| b.trim().parse::<usize>().ok();
        let (start, end) = match inside.split_once(':') {
            Some((a, b)) => (
                if a.trim().is_empty() { 0 } else { bound(a)? },
                if b.trim().is_empty() { None } else { Some(bound(b)?) },
            ),
            None => bound(inside).map(|i| (i, Some(i + 1)))?,
        };
        Some(Self { column, start, end })
    }

    /// The value range within a row of `width` values; none when it is empty or past the end.
    pub fn values(&self, width: usize) -> Option<Range<usize>> {
        let range = self.start..self.end.unwrap_or(width);
        (!range.is_empty() && range.end <= width).then_some(range)
    }
}

/// The element field of fixed-size lists, named as pyarrow names it in LeRobot's files.
fn element_field(dt: DataType) -> Arc<Field> {
    Arc::new(Field::new("element", dt, true))
}

fn scalar_type(dtype: Dtype) -> Option<DataType> {
    Some(match dtype {
        Dtype::Float32 => DataType::Float32,
        Dtype::Float64 => DataType::Float64,
        Dtype::Int64 => DataType::Int64,
        Dtype::Int32 => DataType::Int32,
        Dtype::Bool => DataType::Boolean,
        Dtype::String => DataType::Utf8,
        Dtype::Image | Dtype::Video => return None,
    })
}

pub fn image_fields() -> Fields {
    Fields::from(vec![
        Field::new("bytes", DataType::Binary, true),
        Field::new("path", DataType::Utf8, true),
    ])
}

/// The Arrow type a feature is written as: shape (1,) as a scalar column, (N,) as a fixed-size
/// list, images as `{bytes, path}` structs.
pub fn arrow_type(feature: &Feature) -> Result<DataType, ColumnError> {
    if feature.dtype == Dtype::Image {
        return Ok(DataType::Struct(image_fields()));
    }
    let scalar = scalar_type(feature.dtype).ok_or(ColumnError::Video)?;
    match feature.shape.as_slice() {
        [1] => Ok(scalar),
        [n] if feature.dtype != Dtype::String => {
            Ok(DataType::FixedSizeList(element_field(scalar), *n as i32))
        }
        shape => Err(ColumnError::Shape { dtype: feature.dtype, shape: shape.to_vec() }),
    }
}

/// Whether a column read from a file can hold this feature: list flavours and field names may
/// differ from what taxel writes.
pub fn type_matches(feature: &Feature, found: &DataType) -> bool {
    let Ok(expected) = arrow_type(feature) else { return false };
    match (&expected, found) {
        (DataType::FixedSizeList(e, _), DataType::FixedSizeList(f, _)) if feature.width() > 0 => {
            e.data_type() == f.data_type() && expected_len(found) == Some(feature.width())
        }
        (DataType::FixedSizeList(e, _), DataType::List(f) | DataType::LargeList(f)) => {
            e.data_type() == f.data_type()
        }
        (DataType::Struct(_), DataType::Struct(f)) => {
            f.iter().any(|x| x.name() == "bytes") && f.iter().any(|x| x.name() == "path")
        }
        (DataType::Utf8, DataType::LargeUtf8 | DataType::Utf8View) => true,
        _ => &expected == found,
    }
}

fn expected_len(dt: &DataType) -> Option<usize> {
    match dt {
        DataType::FixedSizeList(_, n) => Some(*n as usize),
        _ => None,
    }
}

/// Appends the values of a numeric column (scalar or list per row), as f64, row-major.
/// Lists must hold exactly `width` values per row.
pub fn append_f64(array: &dyn Array, width: usize, out: &mut Vec<f64>) -> Result<(), ColumnError> {
    append_values(array, width, &mut |v| out.push(v))
}

/// Appends the values of a numeric column as f32, the learners' element type.
pub fn append_f32(array: &dyn Array, width: usize, out: &mut Vec<f32>) -> Result<(), ColumnError> {
    append_values(array, width, &mut |v| out.push(v as f32))
}

fn append_values(
    array: &dyn Array,
    width: usize,
    push: &mut dyn FnMut(f64),
) -> Result<(), ColumnError> {
    if array.null_count() > 0 {
        return Err(ColumnError::Nulls { count: array.null_count() });
    }
    match array.data_type() {
        DataType::FixedSizeList(_, n) => {
            let list = array.as_fixed_size_list();
            if *n as usize != width {
                return Err(ColumnError::Width { found: *n as usize, expected: width });
            }
            let values = list.values().slice(list.offset() * width, list.len() * width);
            append_flat(values.as_ref(), push)
        }
        DataType::List(_) | DataType::LargeList(_) => {
            let (offsets, values): (Vec<usize>, ArrayRef) = match array.data_type() {
                DataType::List(_) => {
                    let l = array.as_list::<i32>();
                    (l.value_offsets().iter().map(|&o| o as usize).collect(), l.values().clone())
                }
                _ => {
                    let l = array.as_list::<i64>();
                    (l.value_offsets().iter().map(|&o| o as usize).collect(), l.values().clone())
                }
            };
            for (row, w) in offsets.windows(2).enumerate() {
                if w[1] - w[0] != width {
                    return Err(ColumnError::RowWidth { row, found: w[1] - w[0], expected: width });
                }
            }
            let (start, end) = (offsets[0], *offsets.last().unwrap_or(&0));
            append_flat(values.slice(start, end - start).as_ref(), push)
        }
        _ if width == 1 => append_flat(array, push),
        other => Err(ColumnError::Scalar { dtype: other.clone(), expected: width }),
    }
}

fn append_flat(array: &dyn Array, push: &mut dyn FnMut(f64)) -> Result<(), ColumnError> {
    if array.null_count() > 0 {
        return Err(ColumnError::Nulls { count: array.null_count() });
    }
    match array.data_type() {
        DataType::Float32 => {
            array.as_primitive::<Float32Type>().values().iter().for_each(|&v| push(v as f64))
        }
        DataType::Float64 => {
            array.as_primitive::<Float64Type>().values().iter().for_each(|&v| push(v))
        }
        DataType::Int64 => {
            array.as_primitive::<Int64Type>().values().iter().for_each(|&v| push(v as f64))
        }
        DataType::Int32 => {
            array.as_primitive::<Int32Type>().values().iter().for_each(|&v| push(v as f64))
        }
        DataType::Int16 => {
            array.as_primitive::<Int16Type>().values().iter().for_each(|&v| push(v as f64))
        }
        DataType::Int8 => {
            array.as_primitive::<Int8Type>().values().iter().for_each(|&v| push(v as f64))
        }
        DataType::UInt64 => {
            array.as_primitive::<UInt64Type>().values().iter().for_each(|&v| push(v as f64))
        }
        DataType::UInt32 => {
            array.as_primitive::<UInt32Type>().values().iter().for_each(|&v| push(v as f64))
        }
        DataType::UInt16 => {
            array.as_primitive::<UInt16Type>().values().iter().for_each(|&v| push(v as f64))
        }
        DataType::UInt8 => {
            array.as_primitive::<UInt8Type>().values().iter().for_each(|&v| push(v as f64))
        }
        DataType::Boolean => {
            array.as_boolean().iter().for_each(|v| push(if v == Some(true) { 1.0 } else { 0.0 }))
        }
        other => return Err(ColumnError::NotNumeric { dtype: other.clone() }),
    }
    Ok(())
}

/// Builds the column of a numeric feature from row-major f64 values.
pub fn numeric_column(feature: &Feature, values: &[f64]) -> Result<ArrayRef, ColumnError> {
    let scalar: ArrayRef = match feature.dtype {
        Dtype::Float32 => {
            Arc::new(Float32Array::from_iter_values(values.iter().map(|&v| v as f32)))
        }
        Dtype::Float64 => Arc::new(Float64Array::from_iter_values(values.iter().copied())),
        Dtype::Int64 => Arc::new(Int64Array::from_iter_values(values.iter().map(|&v| v as i64))),
        Dtype::Int32 => Arc::new(Int32Array::from_iter_values(values.iter().map(|&v| v as i32))),
        Dtype::Bool => Arc::new(BooleanArray::from_iter(values.iter().map(|&v| Some(v != 0.0)))),
        other => return Err(ColumnError::NotNumericFeature { dtype: other }),
    };
    wrap_rows(feature, scalar)
}

/// Wraps a flat value array into the feature's column shape (scalar or fixed-size list).
pub fn wrap_rows(feature: &Feature, flat: ArrayRef) -> Result<ArrayRef, ColumnError> {
    match arrow_type(feature)? {
        DataType::FixedSizeList(field, n) => {
            Ok(Arc::new(FixedSizeListArray::try_new(field, n, flat, None)?))
        }
        _ => Ok(flat),
    }
}

/// One episode's frames as a batch: every column flat (row-major values), shaped as its
/// feature in `features` says (a scalar column, or a fixed-size list per row).
pub fn frames(
    features: &IndexMap<String, Feature>,
    columns: Vec<(String, ArrayRef)>,
) -> Result<RecordBatch, crate::Error> {
    let mut fields = Vec::with_capacity(columns.len());
    let mut arrays = Vec::with_capacity(columns.len());
    for (name, flat) in columns {
        let feature =
            features.get(&name).ok_or_else(|| crate::Error::NotAFeature { name: name.clone() })?;
        let array = wrap_rows(feature, flat)
            .map_err(|problem| crate::Error::Feature { name: name.clone(), problem })?;
        fields.push(Field::new(name, array.data_type().clone(), false));
        arrays.push(array);
    }
    RecordBatch::try_new(Arc::new(Schema::new(fields)), arrays).map_err(crate::Error::Frames)
}

/// An image column (LeRobot's `{bytes, path}` struct) of PNG files, one a row.
pub fn image_column(pngs: &[Vec<u8>]) -> ArrayRef {
    let bytes: ArrayRef = Arc::new(arrow::array::BinaryArray::from_iter_values(pngs.iter()));
    let paths: ArrayRef = Arc::new(arrow::array::StringArray::new_null(pngs.len()));
    Arc::new(arrow::array::StructArray::new(image_fields(), vec![bytes, paths], None))
}

/// `pixels` (rows of `width` × `channels` bytes; 1 channel: grey, 3: RGB) as PNG bytes.
pub fn encode_png(pixels: &[u8], width: usize, height: usize, channels: usize) -> Vec<u8> {
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, width as u32, height as u32);
    enc.set_color(if channels == 1 { png::ColorType::Grayscale } else { png::ColorType::Rgb });
    enc.set_depth(png::BitDepth::Eight);
    let mut w = enc.write_header().expect("a PNG header in memory");
    w.write_image_data(pixels).expect("a PNG of the stated size in memory");
    w.finish().expect("a PNG in memory");
    out
}

/// A PNG of `channels` 8-bit channels: its pixels (rows of width × channels bytes), width and
/// height.
pub fn decode_png(
    bytes: &[u8],
    channels: usize,
) -> Result<(Vec<u8>, usize, usize), crate::ImageError> {
    use crate::ImageError;
    let mut reader =
        png::Decoder::new(std::io::Cursor::new(bytes)).read_info().map_err(ImageError::NotPng)?;
    let mut buf = vec![0; reader.output_buffer_size().ok_or(ImageError::TooLarge)?];
    let frame = reader.next_frame(&mut buf).map_err(ImageError::NotPng)?;
    let found = frame.color_type.samples();
    if frame.bit_depth != png::BitDepth::Eight || found != channels {
        return Err(ImageError::Channels { found, depth: frame.bit_depth, expected: channels });
    }
    buf.truncate(frame.buffer_size());
    Ok((buf, frame.width as usize, frame.height as usize))
}

/// The PNG bytes of row `row` of an image column.
pub fn image_bytes(array: &dyn Array, row: usize) -> Option<&[u8]> {
    let s = array.as_struct_opt()?;
    let bytes = s.column_by_name("bytes")?;
    match bytes.data_type() {
        DataType::Binary => Some(bytes.as_binary::<i32>().value(row)),
        DataType::LargeBinary => Some(bytes.as_binary::<i64>().value(row)),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn column_parts_name_values_like_python_slices() {
        let part = |s| ColumnPart::parse(s).map(|p| (p.column, p.values(14)));
        assert_eq!(part("observation.qpos[7:]"), Some(("observation.qpos", Some(7..14))));
        assert_eq!(part("observation.qpos[:3]"), Some(("observation.qpos", Some(0..3))));
        assert_eq!(part("a.b[2]"), Some(("a.b", Some(2..3))));
        assert_eq!(part("a[ 1 : 4 ]"), Some(("a", Some(1..4))));
        assert_eq!(part("a[7:15]"), Some(("a", None)), "past the end");
        assert_eq!(part("a[4:4]"), Some(("a", None)), "empty");
        assert_eq!(part("a[x]"), None);
        assert_eq!(part("observation.state"), None);
    }
}
