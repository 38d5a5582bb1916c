//! A table's Parquet file with its column chunks encoded on the pool's workers: each leaf column
//! of the row group in progress has its own writer, so the leaves of every table encode (levels,
//! pages, compression) side by side while only appending the finished chunks is sequential.

use std::fs::File;
use std::ops::Range;

use std::sync::Arc;

use arrow::array::{Array, ArrayRef, AsArray, FixedSizeListArray, ListArray, RecordBatch, StructArray};
use arrow::datatypes::{DataType, FieldRef, Fields, SchemaRef};
use parquet::arrow::arrow_writer::{compute_leaves, ArrowColumnChunk, ArrowColumnWriter, ArrowRowGroupWriterFactory};
use parquet::arrow::ArrowWriter;
use parquet::errors::ParquetError;
use parquet::file::properties::WriterProperties;
use parquet::file::writer::SerializedFileWriter;
use rayon::prelude::*;

pub struct TableFile {
    file: SerializedFileWriter<File>,
    factory: ArrowRowGroupWriterFactory,
    fields: Vec<FieldRef>,
    /// The leaf columns each top-level field has, in order.
    leaf_ranges: Vec<Range<usize>>,
    /// The row group in progress, a writer per leaf column; None between row groups.
    columns: Option<Vec<ArrowColumnWriter>>,
}

/// Rows leveled at once: bounds the levels held per worker.
const PIECE_ROWS: usize = 4096;

impl TableFile {
    pub fn create(f: File, schema: SchemaRef, properties: WriterProperties) -> Result<Self, ParquetError> {
        // The ArrowWriter adds the Arrow schema to the footer exactly as readers expect it.
        let (file, factory) = ArrowWriter::try_new(f, schema.clone(), Some(properties))?.into_serialized_writer()?;
        let descr = file.schema_descr();
        let roots: Vec<usize> = (0..descr.num_columns()).map(|leaf| descr.get_column_root_idx(leaf)).collect();
        let leaf_ranges = (0..schema.fields().len())
            .map(|field| roots.iter().position(|&r| r == field).map_or(0..0, |first| first..first + roots.iter().filter(|&&r| r == field).count()))
            .collect();
        Ok(Self { file, factory, fields: schema.fields().iter().cloned().collect(), leaf_ranges, columns: None })
    }

    /// Bytes the row group in progress holds once encoded (as `ArrowWriter::in_progress_size`).
    pub fn in_progress_size(&self) -> usize {
        self.columns.iter().flatten().map(|c| c.get_estimated_total_bytes()).sum()
    }

    fn open_row_group(&mut self) -> Result<(), ParquetError> {
        if self.columns.is_none() {
            let index = self.file.flushed_row_groups().len();
            self.columns = Some(self.factory.create_column_writers(index)?);
        }
        Ok(())
    }

    /// Finishes the row group in progress: its chunks were closed in parallel by [`close_all`].
    fn append_chunks(&mut self, chunks: Vec<ArrowColumnChunk>) -> Result<(), ParquetError> {
        let mut row_group = self.file.next_row_group()?;
        for chunk in chunks {
            chunk.append_to_row_group(&mut row_group)?;
        }
        row_group.close()?;
        Ok(())
    }

    pub fn close(mut self) -> Result<(), ParquetError> {
        if let Some(columns) = self.columns.take() {
            let chunks = columns.into_iter().map(ArrowColumnWriter::close).collect::<Result<Vec<_>, _>>()?;
            self.append_chunks(chunks)?;
        }
        self.file.close()?;
        Ok(())
    }
}

/// Encodes each file's batches into its row group in progress. Every leaf column is a task of
/// its own: its levels depend only on the fields above it, so it is cut out of its column,
/// leveled a piece of rows at a time and written, in the batches' order.
pub fn write_all(files: &mut [(&mut TableFile, Vec<RecordBatch>)]) -> Result<(), ParquetError> {
    let mut work = Vec::new();
    for (f, batches) in files.iter_mut() {
        f.open_row_group()?;
        let TableFile { fields, leaf_ranges, columns, .. } = &mut **f;
        for (leaf, writer) in columns.as_mut().expect("opened above").iter_mut().enumerate() {
            let field = leaf_ranges.iter().position(|r| r.contains(&leaf)).expect("every leaf belongs to a field");
            work.push((writer, &fields[field], field, leaf - leaf_ranges[field].start, &*batches));
        }
    }
    work.into_par_iter().try_for_each(|(writer, field_ref, field, offset, batches)| {
        for batch in batches {
            let (path, column) = leaf_path(field_ref, batch.column(field), offset)?;
            for start in (0..batch.num_rows()).step_by(PIECE_ROWS) {
                let piece = column.slice(start, PIECE_ROWS.min(batch.num_rows() - start));
                for leaf in compute_leaves(&path, &piece)? {
                    writer.write(&leaf)?;
                }
            }
        }
        Ok(())
    })
}

fn leaf_count(data_type: &DataType) -> usize {
    match data_type {
        DataType::Struct(children) => children.iter().map(|c| leaf_count(c.data_type())).sum(),
        DataType::List(item) | DataType::FixedSizeList(item, _) => leaf_count(item.data_type()),
        _ => 1,
    }
}

/// The column with only the way down to its `leaf`-th leaf: structs keep the one child on the way,
/// lists and fixed-size lists keep their offsets and nulls, so the leaf's levels are unchanged.
fn leaf_path(field: &FieldRef, array: &ArrayRef, leaf: usize) -> Result<(FieldRef, ArrayRef), ParquetError> {
    let (data_type, array): (DataType, ArrayRef) = match field.data_type() {
        DataType::Struct(children) => {
            let s = array.as_struct();
            let mut first = 0;
            let mut found = None;
            for (i, child) in children.iter().enumerate() {
                let n = leaf_count(child.data_type());
                if leaf < first + n {
                    found = Some(leaf_path(child, s.column(i), leaf - first)?);
                    break;
                }
                first += n;
            }
            let (child, values) = found.ok_or_else(|| ParquetError::General(format!("{} has no leaf {leaf}", field.name())))?;
            let fields = Fields::from(vec![child]);
            (DataType::Struct(fields.clone()), Arc::new(StructArray::try_new_with_length(fields, vec![values], s.nulls().cloned(), s.len())?))
        }
        DataType::List(item) => {
            let l = array.as_list::<i32>();
            let (item, values) = leaf_path(item, l.values(), leaf)?;
            (DataType::List(item.clone()), Arc::new(ListArray::try_new(item, l.offsets().clone(), values, l.nulls().cloned())?))
        }
        DataType::FixedSizeList(item, n) => {
            let l = array.as_fixed_size_list();
            let (item, values) = leaf_path(item, l.values(), leaf)?;
            (DataType::FixedSizeList(item.clone(), *n), Arc::new(FixedSizeListArray::try_new(item, *n, values, l.nulls().cloned())?))
        }
        _ => return Ok((field.clone(), array.clone())),
    };
    Ok((Arc::new(field.as_ref().clone().with_data_type(data_type)), array))
}

/// Closes the row groups in progress of these files, their column chunks in parallel.
pub fn close_row_groups(files: &mut [&mut TableFile]) -> Result<(), ParquetError> {
    let closing: Vec<(usize, Vec<ArrowColumnWriter>)> = files.iter_mut().enumerate().filter_map(|(i, f)| f.columns.take().map(|c| (i, c))).collect();
    let flat: Vec<(usize, ArrowColumnWriter)> = closing.into_iter().flat_map(|(i, cs)| cs.into_iter().map(move |c| (i, c))).collect();
    let chunks: Vec<(usize, ArrowColumnChunk)> = flat.into_par_iter().map(|(i, c)| c.close().map(|chunk| (i, chunk))).collect::<Result<_, _>>()?;
    let mut by_file: Vec<Vec<ArrowColumnChunk>> = (0..files.len()).map(|_| Vec::new()).collect();
    for (i, chunk) in chunks {
        by_file[i].push(chunk);
    }
    for (f, chunks) in files.iter_mut().zip(by_file) {
        if !chunks.is_empty() {
            f.append_chunks(chunks)?;
        }
    }
    Ok(())
}
