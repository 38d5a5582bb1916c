//! A table's Parquet file with its column chunks encoded on the pool's workers: each leaf column
//! of the row group in progress has its own writer (taxel's for non-null numbers, in lists or
//! not, arrow-rs's for the rest), so the leaves of every table encode (levels, pages,
//! compression) side by side while only appending the finished chunks is sequential.

use std::fs::File;
use std::io::BufWriter;
use std::sync::Arc;

use arrow::array::{
    Array, ArrayRef, AsArray, FixedSizeListArray, ListArray, RecordBatch, StructArray,
};
use arrow::datatypes::{DataType, FieldRef, Fields, SchemaRef};
use parquet::arrow::arrow_writer::{
    compute_leaves, ArrowColumnChunk, ArrowColumnWriter, ArrowRowGroupWriterFactory,
};
use parquet::arrow::ArrowWriter;
use parquet::column::writer::ColumnCloseResult;
use parquet::errors::ParquetError;
use parquet::file::properties::WriterProperties;
use parquet::file::writer::SerializedFileWriter;
use rayon::prelude::*;

use crate::clock::WorkClock;
use crate::leaf::{leaf_count, ColumnPages, NumberLeaf, NumberLeafWriter};

/// A leaf column's writer for the row group in progress: taxel's for non-null numbers, arrow-rs's
/// for the rest.
// One per leaf, made once per row group: boxing arrow-rs's writer too would buy nothing.
#[allow(clippy::large_enum_variant)]
enum LeafWriter {
    Arrow(ArrowColumnWriter),
    Number(Box<NumberLeafWriter>),
}

enum LeafChunk {
    Arrow(ArrowColumnChunk),
    Number(ColumnPages, ColumnCloseResult),
}

impl LeafWriter {
    fn estimated_total_bytes(&self) -> usize {
        match self {
            LeafWriter::Arrow(w) => w.get_estimated_total_bytes(),
            LeafWriter::Number(w) => w.estimated_total_bytes(),
        }
    }

    fn close(self) -> Result<LeafChunk, ParquetError> {
        Ok(match self {
            LeafWriter::Arrow(w) => LeafChunk::Arrow(w.close()?),
            LeafWriter::Number(w) => {
                let (data, close) = w.close()?;
                LeafChunk::Number(data, close)
            }
        })
    }
}

pub struct TableFile {
    file: SerializedFileWriter<BufWriter<File>>,
    factory: ArrowRowGroupWriterFactory,
    fields: Vec<FieldRef>,
    /// Per leaf column: its top-level field and its place among that field's leaves.
    leaves: Vec<(usize, usize)>,
    /// Per leaf column: how taxel's writer writes it, if it does.
    number_leaves: Vec<Option<Arc<NumberLeaf>>>,
    /// The row group in progress, a writer per leaf column; None between row groups.
    columns: Option<Vec<LeafWriter>>,
    /// Worker time spent encoding, shared by every file of a table set.
    clock: WorkClock,
}

/// Rows leveled at once: bounds the levels held per worker.
const PIECE_ROWS: usize = 4096;

/// What a table file gathers before writing to the disk.
const WRITE_BUFFER_BYTES: usize = 1 << 20;

impl TableFile {
    pub fn create(
        f: File,
        schema: SchemaRef,
        properties: WriterProperties,
        clock: WorkClock,
    ) -> Result<Self, ParquetError> {
        // The ArrowWriter adds the Arrow schema to the footer exactly as readers expect it.
        let fields: Vec<FieldRef> = schema.fields().iter().cloned().collect();
        // Parquet's own buffer is 8 KiB and column chunks are copied into it in 8 KiB pieces: each
        // became a write at an unaligned offset, for which the kernel zeroed the rest of a new
        // block first (measured: docs/benchmarks.md). Gathered to a MiB, the writes are few and
        // large.
        let f = BufWriter::with_capacity(WRITE_BUFFER_BYTES, f);
        let (file, factory) =
            ArrowWriter::try_new(f, schema, Some(properties.clone()))?.into_serialized_writer()?;
        let descr = file.schema_descr();
        let mut leaves: Vec<(usize, usize)> = Vec::with_capacity(descr.num_columns());
        for leaf in 0..descr.num_columns() {
            let field = descr.get_column_root_idx(leaf);
            let before = leaves.iter().filter(|(f, _)| *f == field).count();
            leaves.push((field, before));
        }
        let number_leaves = leaves
            .iter()
            .enumerate()
            .map(|(i, &(field, offset))| {
                NumberLeaf::for_leaf(&fields[field], offset, descr.column(i), &properties)
                    .map(Arc::new)
            })
            .collect();
        Ok(Self { file, factory, fields, leaves, number_leaves, columns: None, clock })
    }

    /// Bytes the row group in progress holds once encoded (as `ArrowWriter::in_progress_size`).
    pub fn in_progress_size(&self) -> usize {
        self.columns.iter().flatten().map(LeafWriter::estimated_total_bytes).sum()
    }

    fn open_row_group(&mut self) -> Result<(), ParquetError> {
        if self.columns.is_none() {
            let index = self.file.flushed_row_groups().len();
            let writers =
                self.factory.create_column_writers(index)?.into_iter().zip(&self.number_leaves);
            self.columns = Some(
                writers
                    .map(|(arrow, number)| match number {
                        Some(number) => LeafWriter::Number(Box::new(number.writer())),
                        None => LeafWriter::Arrow(arrow),
                    })
                    .collect(),
            );
        }
        Ok(())
    }

    /// Finishes the row group in progress with its closed chunks (see [`close_row_groups`]).
    fn append_chunks(&mut self, chunks: Vec<LeafChunk>) -> Result<(), ParquetError> {
        let mut row_group = self.file.next_row_group()?;
        for chunk in chunks {
            match chunk {
                LeafChunk::Arrow(chunk) => chunk.append_to_row_group(&mut row_group)?,
                LeafChunk::Number(data, close) => row_group.append_column(&data, close)?,
            }
        }
        row_group.close()?;
        Ok(())
    }

    pub fn close(mut self) -> Result<(), ParquetError> {
        close_row_groups(&mut [&mut self]).map_err(|(_, e)| e)?;
        self.file.close()?;
        Ok(())
    }
}

/// Encodes each file's batches into its row group in progress. Every leaf column is a task of
/// its own: its levels depend only on the fields above it, so it is cut out of its column,
/// leveled a piece of rows at a time and written, in the batches' order. An error says which file
/// (its index in `files`) failed.
pub fn write_all(
    files: &mut [(&mut TableFile, Vec<RecordBatch>)],
) -> Result<(), (usize, ParquetError)> {
    let mut work = Vec::new();
    for (i, (f, batches)) in files.iter_mut().enumerate() {
        f.open_row_group().map_err(|e| (i, e))?;
        let TableFile { fields, leaves, columns, clock, .. } = &mut **f;
        for (writer, &(field, offset)) in
            columns.as_mut().expect("opened above").iter_mut().zip(leaves.iter())
        {
            work.push((i, writer, &fields[field], field, offset, &*batches, &*clock));
        }
    }
    work.into_par_iter().try_for_each(|(i, writer, field_ref, field, offset, batches, clock)| {
        let write = || -> Result<(), ParquetError> {
            let writer = match writer {
                LeafWriter::Number(number) => {
                    return batches.iter().try_for_each(|batch| number.write(batch.column(field)))
                }
                LeafWriter::Arrow(writer) => writer,
            };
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
        };
        clock.time(write).map_err(|e| (i, e))
    })
}

/// The column with only the way down to its `leaf`-th leaf: structs keep the one child on the way,
/// lists and fixed-size lists keep their offsets and nulls, so the leaf's levels are unchanged.
fn leaf_path(
    field: &FieldRef,
    array: &ArrayRef,
    leaf: usize,
) -> Result<(FieldRef, ArrayRef), ParquetError> {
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
            let (child, values) = found.ok_or_else(|| {
                ParquetError::General(format!("{} has no leaf {leaf}", field.name()))
            })?;
            let fields = Fields::from(vec![child]);
            (
                DataType::Struct(fields.clone()),
                Arc::new(StructArray::try_new_with_length(
                    fields,
                    vec![values],
                    s.nulls().cloned(),
                    s.len(),
                )?),
            )
        }
        DataType::List(item) => {
            let l = array.as_list::<i32>();
            let (item, values) = leaf_path(item, l.values(), leaf)?;
            (
                DataType::List(item.clone()),
                Arc::new(ListArray::try_new(
                    item,
                    l.offsets().clone(),
                    values,
                    l.nulls().cloned(),
                )?),
            )
        }
        DataType::FixedSizeList(item, n) => {
            let l = array.as_fixed_size_list();
            let (item, values) = leaf_path(item, l.values(), leaf)?;
            (
                DataType::FixedSizeList(item.clone(), *n),
                Arc::new(FixedSizeListArray::try_new(item, *n, values, l.nulls().cloned())?),
            )
        }
        _ => return Ok((field.clone(), array.clone())),
    };
    Ok((Arc::new(field.as_ref().clone().with_data_type(data_type)), array))
}

/// Closes the row groups in progress of these files, their column chunks in parallel and the files
/// written in parallel too. An error says which file (its index in `files`) failed.
pub fn close_row_groups(files: &mut [&mut TableFile]) -> Result<(), (usize, ParquetError)> {
    let closing: Vec<(usize, LeafWriter, &WorkClock)> = files
        .iter_mut()
        .enumerate()
        .filter_map(|(i, f)| f.columns.take().map(|c| (i, c, &f.clock)))
        .flat_map(|(i, cs, clock)| cs.into_iter().map(move |c| (i, c, clock)))
        .collect();
    let chunks: Vec<(usize, LeafChunk)> = closing
        .into_par_iter()
        .map(|(i, c, clock)| clock.time(|| c.close()).map(|chunk| (i, chunk)).map_err(|e| (i, e)))
        .collect::<Result<_, _>>()?;
    let mut by_file: Vec<Vec<LeafChunk>> = (0..files.len()).map(|_| Vec::new()).collect();
    for (i, chunk) in chunks {
        by_file[i].push(chunk);
    }
    // Each file's chunks written to it on a worker of its own: at the end of an ingest every
    // table's last row group (up to 16 MB each) is written at once.
    files
        .par_iter_mut()
        .zip(by_file)
        .enumerate()
        .filter(|(_, (_, chunks))| !chunks.is_empty())
        .try_for_each(|(i, (f, chunks))| f.append_chunks(chunks).map_err(|e| (i, e)))
}
