//! The column chunk of a non-null number (taxels, forces, covariances inside lists: most of a
//! tactile recording's bytes; stamps, log times and vector components outside them), encoded here
//! instead of by arrow-rs's column writer. That writer computes each leaf's repetition and
//! definition levels value by value and run-length encodes them one at a time, a large share of an
//! MCAP ingest's work (measured: docs/benchmarks.md), and it passes every scalar through its
//! generic value encoder and statistics. Here the levels come as runs straight from the list
//! offsets, the values are byte-stream split straight from the leaf's array, and each page is
//! compressed with zstd at the properties' level (its match finder's table made smaller, see
//! [`ZSTD_HASH_LOG`]), so the file holds what arrow-rs would write for these properties once
//! decompressed (BYTE_STREAM_SPLIT, v1 data pages cut at rows, an offset index; no statistics on
//! list leaves, and on scalars the chunk's min/max and the column index of the pages' as arrow-rs
//! computes them). Leaves that fit none of this (nullable, strings, booleans, other properties)
//! keep arrow-rs's writer.
//!
//! [`ZSTD_HASH_LOG`]: compress::ZSTD_HASH_LOG

// A page's parts, in the order it is made of them.
mod levels;
mod byte_split;
mod statistics;
mod compress;
mod page_header;
mod pages;

use std::mem::MaybeUninit;
use std::ops::Range;
use std::sync::Arc;

use arrow::array::{Array, ArrayRef, AsArray};
use arrow::datatypes::{self as types, DataType, Field};
use bytes::Bytes;
use parquet::basic::{
    Compression, Encoding, EncodingMask, PageType, Type as PhysicalType, ZstdLevel,
};
use parquet::column::writer::ColumnCloseResult;
use parquet::errors::ParquetError;
use parquet::file::metadata::{ColumnChunkMetaData, OffsetIndexBuilder, PageEncodingStats};
use parquet::file::properties::{EnabledStatistics, WriterProperties, WriterVersion};
use parquet::file::statistics::{Statistics, ValueStatistics};
use parquet::schema::types::ColumnDescPtr;

use byte_split::split;
use compress::zstd_compress;
use levels::{leaf_start, Levels, Lists};
use page_header::data_page_header;
pub(crate) use pages::ColumnPages;
use statistics::{fold_values, total_order_32, total_order_64, PageExtremes, PageFold};

/// One step from a table's column down to the leaf.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Step {
    /// A struct's child, by index.
    Child(usize),
    List,
    Fixed(usize),
}

/// The leaf's Arrow type and its Parquet physical width (INT32/FLOAT: 4, INT64/DOUBLE: 8).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Leaf {
    I8,
    I16,
    I32,
    I64,
    U8,
    U16,
    U32,
    U64,
    F32,
    F64,
    /// Nanoseconds since the epoch (log times, stamps): INT64.
    Time,
}

impl Leaf {
    fn of(data_type: &DataType) -> Option<Self> {
        Some(match data_type {
            DataType::Timestamp(types::TimeUnit::Nanosecond, _) => Leaf::Time,
            DataType::Int8 => Leaf::I8,
            DataType::Int16 => Leaf::I16,
            DataType::Int32 => Leaf::I32,
            DataType::Int64 => Leaf::I64,
            DataType::UInt8 => Leaf::U8,
            DataType::UInt16 => Leaf::U16,
            DataType::UInt32 => Leaf::U32,
            DataType::UInt64 => Leaf::U64,
            DataType::Float32 => Leaf::F32,
            DataType::Float64 => Leaf::F64,
            _ => return None,
        })
    }

    /// How arrow-rs stores it: small integers widened, unsigned ones reinterpreted.
    fn physical(self) -> PhysicalType {
        match self {
            Leaf::F32 => PhysicalType::FLOAT,
            Leaf::F64 => PhysicalType::DOUBLE,
            Leaf::I64 | Leaf::U64 | Leaf::Time => PhysicalType::INT64,
            _ => PhysicalType::INT32,
        }
    }

    fn width(self) -> usize {
        match self.physical() {
            PhysicalType::INT64 | PhysicalType::DOUBLE => 8,
            _ => 4,
        }
    }

    fn is_float(self) -> bool {
        matches!(self, Leaf::F32 | Leaf::F64)
    }

    /// A value's physical bits (as [`split`] writes them) turned into a key that orders as
    /// arrow-rs compares the column's values: unsigned integers as they are, signed ones with
    /// the sign bit flipped, floats in IEEE 754 total order (-0 before +0, NaN at the ends).
    #[inline(always)]
    fn order_key(self, bits: u64) -> u64 {
        const SIGN: u64 = 1 << 63;
        match self {
            Leaf::U8 | Leaf::U16 | Leaf::U32 | Leaf::U64 => bits,
            Leaf::I8 | Leaf::I16 | Leaf::I32 => (bits as u32 as i32 as i64 as u64) ^ SIGN,
            Leaf::I64 | Leaf::Time => bits ^ SIGN,
            Leaf::F32 => (total_order_32(bits as u32 as i32) as i64 as u64) ^ SIGN,
            Leaf::F64 => (total_order_64(bits as i64) as u64) ^ SIGN,
        }
    }

    #[inline(always)]
    fn is_nan(self, bits: u64) -> bool {
        match self {
            Leaf::F32 => f32::from_bits(bits as u32).is_nan(),
            Leaf::F64 => f64::from_bits(bits).is_nan(),
            _ => false,
        }
    }

    /// The physical bits of the value with this order key (the inverse of [`Self::order_key`]).
    fn bits(self, key: u64) -> u64 {
        const SIGN: u64 = 1 << 63;
        match self {
            Leaf::U8 | Leaf::U16 | Leaf::U32 | Leaf::U64 => key,
            Leaf::I8 | Leaf::I16 | Leaf::I32 => ((key ^ SIGN) as i32) as u32 as u64,
            Leaf::I64 | Leaf::Time => key ^ SIGN,
            Leaf::F32 => total_order_32((key ^ SIGN) as i32) as u32 as u64,
            Leaf::F64 => total_order_64((key ^ SIGN) as i64) as u64,
        }
    }

    /// The physical little-endian bytes of the value with this order key.
    fn value_bytes(self, key: u64) -> Vec<u8> {
        self.bits(key).to_le_bytes()[..self.width()].to_vec()
    }

    /// The column chunk's statistics as arrow-rs writes them: no distinct count, no nulls, the
    /// NaN count for floats, the deprecated min/max fields too where the sort order is signed
    /// (`signed_order`).
    fn statistics(self, extremes: Option<(u64, u64)>, nans: u64, signed_order: bool) -> Statistics {
        macro_rules! stats {
            ($t:ty, $from:expr) => {{
                let value = |key: u64| $from(self.bits(key));
                let (min, max) = (extremes.map(|e| value(e.0)), extremes.map(|e| value(e.1)));
                let stats = ValueStatistics::<$t>::new(min, max, None, Some(0), false)
                    .with_nan_count(self.is_float().then_some(nans));
                stats.with_backwards_compatible_min_max(signed_order).into()
            }};
        }
        match self.physical() {
            PhysicalType::INT64 => stats!(i64, |bits: u64| bits as i64),
            PhysicalType::FLOAT => stats!(f32, |bits: u64| f32::from_bits(bits as u32)),
            PhysicalType::DOUBLE => stats!(f64, f64::from_bits),
            _ => stats!(i32, |bits: u64| bits as u32 as i32),
        }
    }
}

/// Calls `$f($args.., values, bits)` with a leaf array's values in `range` as their Arrow type and
/// the function giving each one's physical bits (as Parquet stores them: narrow integers widened
/// to 32 bits, floats as their IEEE bits).
macro_rules! with_leaf_values {
    ($leaf:expr, $array:expr, $range:expr, $f:ident($($arg:expr),*)) => {{
        let (array, range) = ($array, $range);
        match $leaf {
            Leaf::I8 => $f($($arg,)* &array.as_primitive::<types::Int8Type>().values()[range], |v: i8| v as i32 as u32),
            Leaf::I16 => $f($($arg,)* &array.as_primitive::<types::Int16Type>().values()[range], |v: i16| v as i32 as u32),
            Leaf::I32 => $f($($arg,)* &array.as_primitive::<types::Int32Type>().values()[range], |v: i32| v as u32),
            Leaf::I64 => $f($($arg,)* &array.as_primitive::<types::Int64Type>().values()[range], |v: i64| v as u64),
            Leaf::Time => $f($($arg,)* &array.as_primitive::<types::TimestampNanosecondType>().values()[range], |v: i64| v as u64),
            Leaf::U8 => $f($($arg,)* &array.as_primitive::<types::UInt8Type>().values()[range], |v: u8| v as u32),
            Leaf::U16 => $f($($arg,)* &array.as_primitive::<types::UInt16Type>().values()[range], |v: u16| v as u32),
            Leaf::U32 => $f($($arg,)* &array.as_primitive::<types::UInt32Type>().values()[range], |v: u32| v),
            Leaf::U64 => $f($($arg,)* &array.as_primitive::<types::UInt64Type>().values()[range], |v: u64| v),
            Leaf::F32 => $f($($arg,)* &array.as_primitive::<types::Float32Type>().values()[range], |v: f32| v.to_bits()),
            Leaf::F64 => $f($($arg,)* &array.as_primitive::<types::Float64Type>().values()[range], |v: f64| v.to_bits()),
        }
    }};
}

/// How one leaf of a table is written by taxel's writer: decided once per file.
pub struct NumberLeaf {
    descr: ColumnDescPtr,
    /// From the table's column to the leaf.
    steps: Vec<Step>,
    leaf: Leaf,
    zstd: ZstdLevel,
    page_bytes: usize,
    page_rows: usize,
    offset_index: bool,
    /// Only scalars (no levels) carry statistics: the chunk's min/max and, at `Page`, the
    /// pages' in a column index.
    statistics: EnabledStatistics,
}

impl NumberLeaf {
    /// The `leaf`-th leaf of the table's column `field`, if taxel's encoding applies: a non-null
    /// number, below non-null lists (written without statistics) or in no list at all (a
    /// scalar: a stamp, a force component, the log time, with the statistics asked for),
    /// written with zstd, byte-stream split, no dictionary, no bloom filter, v1 pages;
    /// otherwise None (arrow-rs writes it).
    pub fn for_leaf(
        field: &Field,
        leaf: usize,
        descr: ColumnDescPtr,
        properties: &WriterProperties,
    ) -> Option<Self> {
        let mut steps = Vec::new();
        let leaf_type = walk_down(field, leaf, &mut steps)?;
        let depth = steps.iter().filter(|s| !matches!(s, Step::Child(_))).count();
        let path = descr.path();
        let Compression::ZSTD(zstd) = properties.compression(path) else { return None };
        let statistics = properties.statistics_enabled(path);
        let applies = depth <= u8::MAX as usize
            && descr.max_rep_level() as usize == depth
            && descr.max_def_level() as usize == depth
            && (depth == 0 || statistics == EnabledStatistics::None)
            && properties.encoding(path) == Some(Encoding::BYTE_STREAM_SPLIT)
            && !properties.dictionary_enabled(path)
            && properties.bloom_filter_properties(path).is_none()
            && properties.writer_version() == WriterVersion::PARQUET_1_0
            && descr.physical_type() == leaf_type.physical();
        if !applies {
            return None;
        }
        let (page_bytes, page_rows) = (
            properties.column_data_page_size_limit(path),
            properties.column_data_page_row_count_limit(path).max(1),
        );
        Some(Self {
            page_bytes,
            page_rows,
            offset_index: !properties.offset_index_disabled(),
            descr,
            steps,
            leaf: leaf_type,
            zstd,
            statistics,
        })
    }

    fn has_levels(&self) -> bool {
        self.descr.max_rep_level() > 0
    }

    /// A writer for this leaf's chunk in a row group.
    pub fn writer(self: &Arc<Self>) -> NumberLeafWriter {
        NumberLeafWriter {
            plan: self.clone(),
            rep: Levels::new(),
            def: Levels::new(),
            values: Vec::new(),
            values_in_page: 0,
            levels_in_page: 0,
            rows_in_page: 0,
            body: Vec::with_capacity(self.page_bytes + self.page_bytes / 8),
            pages: ColumnPages::default(),
            offset_index: self.offset_index.then(OffsetIndexBuilder::new),
            column_index: (self.statistics == EnabledStatistics::Page)
                .then(|| PageExtremes::new(self.descr.physical_type())),
            extremes: None,
            nans: 0,
            num_values: 0,
            uncompressed: 0,
            rows: 0,
            data_pages: 0,
        }
    }
}

pub struct NumberLeafWriter {
    plan: Arc<NumberLeaf>,
    // The page in progress.
    rep: Levels,
    def: Levels,
    /// The page's values: ranges of leaf arrays, split into the page's byte streams only when
    /// it is written, straight into place (split into streams of their own first, every value
    /// was copied once more to join them).
    values: Vec<(ArrayRef, Range<usize>)>,
    values_in_page: usize,
    levels_in_page: usize,
    rows_in_page: usize,
    body: Vec<u8>,
    // The column chunk (its compressed size is the pages' bytes).
    pages: ColumnPages,
    offset_index: Option<OffsetIndexBuilder>,
    column_index: Option<PageExtremes>,
    /// The order keys of the chunk's smallest and largest values and its NaN count, when it has
    /// statistics.
    extremes: Option<(u64, u64)>,
    nans: u64,
    num_values: i64,
    uncompressed: i64,
    rows: u64,
    data_pages: i32,
}

impl NumberLeafWriter {
    /// Bytes of the chunk so far, its page in progress as it stands (before compression).
    pub fn estimated_total_bytes(&self) -> usize {
        self.pages.bytes as usize + self.estimated_page_bytes()
    }

    /// Appends every row of the table's `column`.
    pub fn write(&mut self, column: &ArrayRef) -> Result<(), ParquetError> {
        let plan = Arc::clone(&self.plan);
        let no_nulls = |array: &dyn Array| match array.null_count() {
            0 => Ok(()),
            _ => Err(ParquetError::General(format!(
                "{} holds nulls where its schema has none",
                plan.descr.path()
            ))),
        };
        // The arrays from the column down to its leaf, then the lists among them.
        let mut chain: Vec<ArrayRef> = vec![Arc::clone(column)];
        for step in &plan.steps {
            let array = chain.last().expect("the column");
            no_nulls(array)?;
            let next = match *step {
                Step::Child(i) => array.as_struct().column(i),
                Step::List => array.as_list::<i32>().values(),
                Step::Fixed(_) => array.as_fixed_size_list().values(),
            };
            chain.push(Arc::clone(next));
        }
        let values = chain.last().expect("the leaf");
        no_nulls(values)?;
        let lists: Vec<Lists> = plan
            .steps
            .iter()
            .zip(&chain)
            .filter_map(|(step, array)| match *step {
                Step::Child(_) => None,
                Step::List => Some(Lists::Offsets(array.as_list::<i32>().value_offsets())),
                Step::Fixed(n) => Some(Lists::Fixed(n)),
            })
            .collect();
        let rows = column.len();
        let mut row = 0;
        while row < rows {
            // About the rows that fill the page, by its bytes per row so far (at least one; a
            // page's first row alone, so that rows of any size keep pages near the limit).
            let current = self.estimated_page_bytes();
            let fit = match current.checked_div(self.rows_in_page) {
                Some(per_row) if per_row > 0 => {
                    (plan.page_bytes.saturating_sub(current) / per_row).max(1)
                }
                _ => 1,
            };
            let take = fit.min(plan.page_rows - self.rows_in_page).min(rows - row);
            if lists.is_empty() {
                // A scalar: a value a row, no levels.
                self.levels_in_page += take;
            } else {
                self.levels(&lists, 0, row, row + take, 0, 0);
            }
            self.push_values(values, leaf_start(&lists, row), leaf_start(&lists, row + take));
            self.rows_in_page += take;
            row += take;
            if self.estimated_page_bytes() >= plan.page_bytes || self.rows_in_page >= plan.page_rows
            {
                self.flush_page()?;
            }
        }
        Ok(())
    }

    fn estimated_page_bytes(&self) -> usize {
        let levels = if self.plan.has_levels() { self.rep.len() + self.def.len() } else { 0 };
        self.values_in_page * self.plan.leaf.width() + levels
    }

    /// The levels of lists `lo..hi` at list depth `depth` (rows at depth 0): the first gets
    /// repetition level `first_rep`, the others `rest_rep`.
    fn levels(
        &mut self,
        lists: &[Lists],
        depth: usize,
        lo: usize,
        hi: usize,
        first_rep: u8,
        rest_rep: u8,
    ) {
        let level = depth as u8 + 1;
        if depth + 1 == lists.len() {
            // The innermost lists, in one loop over their lengths.
            let mut rep = first_rep;
            match lists[depth] {
                Lists::Offsets(o) => {
                    for w in o[lo..=hi].windows(2) {
                        self.innermost_list(rep, level, (w[1] - w[0]) as usize);
                        rep = rest_rep;
                    }
                }
                Lists::Fixed(n) => {
                    for _ in lo..hi {
                        self.innermost_list(rep, level, n);
                        rep = rest_rep;
                    }
                }
            }
            return;
        }
        for i in lo..hi {
            let rep = if i == lo { first_rep } else { rest_rep };
            let (a, b) = lists[depth].items(i);
            if a == b {
                self.empty_list(rep, depth as u8);
            } else {
                self.levels(lists, depth + 1, a, b, rep, level);
            }
        }
    }

    /// The levels of an innermost list of `n` items at `level`: its first item repeats at `rep`,
    /// the rest at the list's own level.
    #[inline(always)]
    fn innermost_list(&mut self, rep: u8, level: u8, n: usize) {
        if n == 0 {
            self.empty_list(rep, level - 1);
            return;
        }
        self.rep.push(rep, 1);
        self.rep.push(level, n - 1);
        self.def.push(level, n);
        self.levels_in_page += n;
    }

    /// An empty list: one level, defined down to the list above it.
    #[inline(always)]
    fn empty_list(&mut self, rep: u8, defined: u8) {
        self.rep.push(rep, 1);
        self.def.push(defined, 1);
        self.levels_in_page += 1;
    }

    /// Adds the values `first..end` of the leaf array to the page.
    fn push_values(&mut self, values: &ArrayRef, first: usize, end: usize) {
        if first < end {
            self.values.push((Arc::clone(values), first..end));
            self.values_in_page += end - first;
        }
    }

    /// The order keys of the page's smallest and largest values and how many are NaN. As
    /// arrow-rs: NaN is left out, unless every value is NaN, when the first is both; None for a
    /// page without values.
    fn page_extremes(&self) -> Option<((u64, u64), u64)> {
        let leaf = self.plan.leaf;
        let mut fold = PageFold { min: u64::MAX, max: 0, nans: 0, first: None };
        for (values, range) in &self.values {
            with_leaf_values!(leaf, values, range.clone(), fold_values(&mut fold, leaf));
        }
        let PageFold { min, max, nans, first } = fold;
        let first = leaf.order_key(first?);
        Some((
            if (nans as usize) < self.values_in_page { (min, max) } else { (first, first) },
            nans,
        ))
    }

    /// Byte-stream splits the page's values into `streams` (as many bytes as the page's values
    /// take, not yet written: zeroing them first cost as much as the copy this saves), byte `k`
    /// of the value at `i` to `streams[k * values + i]`, every byte written once.
    fn split_values(&mut self, streams: &mut [MaybeUninit<u8>]) {
        let n = self.values_in_page;
        if n == 0 {
            return;
        }
        let mut at = 0;
        for (values, range) in self.values.drain(..) {
            let len = range.len();
            with_leaf_values!(self.plan.leaf, &values, range, split(streams, n, at));
            at += len;
        }
        assert_eq!(at, n, "the page's value ranges hold the values it counts");
        self.values_in_page = 0;
    }

    fn flush_page(&mut self) -> Result<(), ParquetError> {
        if self.levels_in_page == 0 {
            return Ok(());
        }
        if self.plan.statistics != EnabledStatistics::None {
            let page = self.page_extremes();
            if let Some(((min, max), nans)) = page {
                let leaf = self.plan.leaf;
                // As arrow-rs merges them: a NaN extreme gives way to any number, a number
                // never to NaN, two numbers (or two NaN) by order.
                let (chunk_min, chunk_max) = self.extremes.get_or_insert((min, max));
                let merge = |current: &mut u64, new: u64, better: fn(u64, u64) -> bool| match (
                    leaf.is_nan(leaf.bits(*current)),
                    leaf.is_nan(leaf.bits(new)),
                ) {
                    (false, true) => {}
                    (true, false) => *current = new,
                    _ if better(new, *current) => *current = new,
                    _ => {}
                };
                merge(chunk_min, min, |new, current| new < current);
                merge(chunk_max, max, |new, current| new > current);
                self.nans += nans;
            }
            if let Some(index) = &mut self.column_index {
                index.push(self.plan.leaf, page);
            }
        }
        let mut body = std::mem::take(&mut self.body);
        body.clear();
        if self.plan.has_levels() {
            self.rep.finish_into(&mut body);
            self.def.finish_into(&mut body);
        }
        let levels = body.len();
        let values = self.values_in_page * self.plan.leaf.width();
        body.reserve(values);
        self.split_values(&mut body.spare_capacity_mut()[..values]);
        // SAFETY: `split_values` wrote every byte of the values' streams (it checks that its
        // ranges held as many values as the page counts).
        unsafe { body.set_len(levels + values) };
        self.body = body;
        let mut compressed = zstd_compress(&self.body, self.plan.zstd.compression_level())
            .map_err(|e| ParquetError::External(Box::new(e)))?;
        // zstd's output buffer has room for the page uncompressed; the chunk keeps its pages
        // until the row group closes. Shrunk in place by the allocator (no copy): held at full
        // size, they raised the ingest's peak RSS (measured: docs/benchmarks.md).
        compressed.shrink_to_fit();
        let header = data_page_header(self.body.len(), compressed.len(), self.levels_in_page)?;
        let offset = self.pages.bytes;
        let written = header.len() + compressed.len();
        self.uncompressed += (header.len() + self.body.len()) as i64;
        // The header and the compressed page are two buffers, neither copied into the other.
        self.pages.push(Bytes::from(header));
        self.pages.push(Bytes::from(compressed));
        self.data_pages += 1;
        if let Some(index) = &mut self.offset_index {
            index.append_offset_and_size(offset as i64, written as i32);
            index.append_row_count(self.rows_in_page as i64);
        }
        self.num_values += self.levels_in_page as i64;
        self.rows += self.rows_in_page as u64;
        self.levels_in_page = 0;
        self.rows_in_page = 0;
        Ok(())
    }

    /// The finished column chunk: its bytes (offsets in its metadata count from their start) and
    /// what the row group writer needs to append it.
    pub fn close(mut self) -> Result<(ColumnPages, ColumnCloseResult), ParquetError> {
        self.flush_page()?;
        let encodings: &[Encoding] = if self.plan.has_levels() {
            &[Encoding::RLE, Encoding::BYTE_STREAM_SPLIT]
        } else {
            &[Encoding::BYTE_STREAM_SPLIT]
        };
        let mut metadata = ColumnChunkMetaData::builder(self.plan.descr.clone())
            .set_compression(Compression::ZSTD(self.plan.zstd))
            .set_encodings_mask(EncodingMask::new_from_encodings(encodings.iter()))
            .set_total_compressed_size(self.pages.bytes as i64)
            .set_total_uncompressed_size(self.uncompressed)
            .set_num_values(self.num_values)
            .set_data_page_offset(0);
        if self.data_pages > 0 {
            metadata = metadata.set_page_encoding_stats(vec![PageEncodingStats {
                page_type: PageType::DATA_PAGE,
                encoding: Encoding::BYTE_STREAM_SPLIT,
                count: self.data_pages,
            }]);
        }
        if self.plan.statistics != EnabledStatistics::None {
            let signed_order = self.plan.descr.sort_order().is_signed();
            metadata = metadata.set_statistics(self.plan.leaf.statistics(
                self.extremes,
                self.nans,
                signed_order,
            ));
        }
        let close = ColumnCloseResult {
            bytes_written: self.pages.bytes,
            rows_written: self.rows,
            metadata: metadata.build()?,
            bloom_filter: None,
            column_index: self.column_index.map(PageExtremes::build).transpose()?.flatten(),
            offset_index: self.offset_index.map(OffsetIndexBuilder::build),
        };
        Ok((self.pages, close))
    }
}

/// The types along the way to the `leaf`-th leaf of `field`, if every field on it is non-null
/// and the leaf is a number.
fn walk_down(field: &Field, leaf: usize, steps: &mut Vec<Step>) -> Option<Leaf> {
    if field.is_nullable() {
        return None;
    }
    match field.data_type() {
        DataType::Struct(children) => {
            let mut first = 0;
            for (i, child) in children.iter().enumerate() {
                let n = leaf_count(child.data_type());
                if leaf < first + n {
                    steps.push(Step::Child(i));
                    return walk_down(child, leaf - first, steps);
                }
                first += n;
            }
            None
        }
        DataType::List(item) => {
            steps.push(Step::List);
            walk_down(item, leaf, steps)
        }
        DataType::FixedSizeList(item, n) => {
            steps.push(Step::Fixed(usize::try_from(*n).ok()?));
            walk_down(item, leaf, steps)
        }
        other => Leaf::of(other),
    }
}

/// The Parquet leaf columns a field of this type becomes.
pub(super) fn leaf_count(data_type: &DataType) -> usize {
    match data_type {
        DataType::Struct(children) => children.iter().map(|c| leaf_count(c.data_type())).sum(),
        DataType::List(item)
        | DataType::LargeList(item)
        | DataType::ListView(item)
        | DataType::LargeListView(item)
        | DataType::FixedSizeList(item, _) => leaf_count(item.data_type()),
        DataType::Map(entries, _) => leaf_count(entries.data_type()),
        _ => 1,
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use arrow::array::{
        Array, ArrayRef, FixedSizeListArray, Float32Array, Float64Array, Int16Array, Int64Array,
        Int8Array, ListArray, RecordBatch, StringArray, StructArray, UInt16Array, UInt32Array,
        UInt64Array, UInt8Array,
    };
    use arrow::buffer::OffsetBuffer;
    use arrow::datatypes::{DataType, Field, Fields, Schema};
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    use parquet::file::reader::{FileReader, SerializedFileReader};

    use super::byte_split::tests::Rng;
    use crate::clock::WorkClock;
    use crate::file::{close_row_groups, write_all, TableFile};
    use crate::properties::writer_properties;

    fn list(item: ArrayRef, lens: &[usize]) -> ListArray {
        let field = Arc::new(Field::new("item", item.data_type().clone(), false));
        ListArray::new(field, OffsetBuffer::from_lengths(lens.iter().copied()), item, None)
    }

    /// Rows of every kind of list leaf: structs of numbers in lists in lists (empty ones at each
    /// depth), fixed-size lists, each integer width and sign at its extremes, floats with NaN
    /// and -0, and strings in a list and a scalar, which arrow-rs writes.
    fn batch(rng: &mut Rng, rows: usize) -> RecordBatch {
        let sensors: Vec<usize> = (0..rows).map(|_| rng.len(4, 6)).collect();
        let n_sensors: usize = sensors.iter().sum();
        let taxels: Vec<usize> = (0..n_sensors).map(|_| rng.len(16, 20)).collect();
        let n_taxels: usize = taxels.iter().sum();
        let x = UInt16Array::from_iter_values((0..n_taxels).map(|_| rng.next() as u16));
        let z = Int8Array::from_iter_values((0..n_taxels).map(|_| rng.next() as i8));
        let taxel = Fields::from(vec![
            Field::new("x", DataType::UInt16, false),
            Field::new("z", DataType::Int8, false),
        ]);
        let taxel = StructArray::new(taxel, vec![Arc::new(x), Arc::new(z)], None);
        let temps: Vec<usize> = (0..n_sensors).map(|_| rng.len(3, 5)).collect();
        let t = Float32Array::from_iter_values(
            temps.iter().flat_map(|&n| 0..n).map(|i| [f32::NAN, -0.0, 1.5e-38, f32::MAX][i % 4]),
        );
        let sensor = Fields::from(vec![
            Field::new("time", DataType::Float64, false),
            Field::new(
                "taxels",
                DataType::List(Arc::new(Field::new("item", taxel.data_type().clone(), false))),
                false,
            ),
            Field::new(
                "temps",
                DataType::List(Arc::new(Field::new("item", DataType::Float32, false))),
                false,
            ),
        ]);
        let time = Float64Array::from_iter_values((0..n_sensors).map(|i| i as f64 * 0.01));
        let sensor = StructArray::new(
            sensor,
            vec![
                Arc::new(time),
                Arc::new(list(Arc::new(taxel), &taxels)),
                Arc::new(list(Arc::new(t), &temps)),
            ],
            None,
        );
        let cov =
            Float64Array::from_iter_values((0..rows * 9).map(|_| f64::from_bits(rng.next() >> 2)));
        let cov = FixedSizeListArray::new(
            Arc::new(Field::new("item", DataType::Float64, false)),
            9,
            Arc::new(cov),
            None,
        );
        let lens: Vec<usize> = (0..rows).map(|_| rng.len(2, 7)).collect();
        let n: usize = lens.iter().sum();
        let extremes = |i: usize, values: [u64; 3]| values[i % 3];
        let u32s = UInt32Array::from_iter_values(
            (0..n).map(|i| extremes(i, [0, u32::MAX as u64, 1 << 31]) as u32),
        );
        let u64s =
            UInt64Array::from_iter_values((0..n).map(|i| extremes(i, [0, u64::MAX, 1 << 63])));
        let i64s = Int64Array::from_iter_values((0..n).map(|i| [i64::MIN, -1, i64::MAX][i % 3]));
        let i16s = Int16Array::from_iter_values((0..n).map(|i| [i16::MIN, -1, i16::MAX][i % 3]));
        let u8s = UInt8Array::from_iter_values((0..n).map(|i| [0, 255, 128][i % 3]));
        let names = StringArray::from_iter_values((0..n).map(|i| format!("s{i}")));
        // Long lists: runs of repetition levels long enough to be RLE-encoded.
        let long_lens: Vec<usize> = (0..rows).map(|_| rng.len(100, 300)).collect();
        let long =
            Float32Array::from_iter_values((0..long_lens.iter().sum::<usize>()).map(|i| i as f32));
        let columns: Vec<(&str, ArrayRef)> = vec![
            ("stamp", Arc::new(Int64Array::from_iter_values((0..rows as i64).map(|i| i * 10)))),
            ("sensors", Arc::new(list(Arc::new(sensor), &sensors))),
            ("covariance", Arc::new(cov)),
            ("u32s", Arc::new(list(Arc::new(u32s), &lens))),
            ("u64s", Arc::new(list(Arc::new(u64s), &lens))),
            ("i64s", Arc::new(list(Arc::new(i64s), &lens))),
            ("i16s", Arc::new(list(Arc::new(i16s), &lens))),
            ("u8s", Arc::new(list(Arc::new(u8s), &lens))),
            ("names", Arc::new(list(Arc::new(names), &lens))),
            ("long", Arc::new(list(Arc::new(long), &long_lens))),
        ];
        let schema = Schema::new(
            columns
                .iter()
                .map(|(name, a)| Field::new(*name, a.data_type().clone(), false))
                .collect::<Vec<_>>(),
        );
        RecordBatch::try_new(Arc::new(schema), columns.into_iter().map(|(_, a)| a).collect())
            .unwrap()
    }

    /// Pages end near the size limit whatever a row holds: a page never takes more than one row
    /// beyond it, and rows of a megabyte each get a page of their own.
    #[test]
    fn pages_stay_near_the_size_limit() {
        let floats = |per_row: usize, rows: usize| -> ArrayRef {
            let values = Float32Array::from_iter_values((0..per_row * rows).map(|i| i as f32));
            Arc::new(list(Arc::new(values), &vec![per_row; rows]))
        };
        let columns = [("big", floats(300_000, 6)), ("small", floats(1_000, 3_000))];
        for (name, column) in columns {
            let schema =
                Arc::new(Schema::new(vec![Field::new(name, column.data_type().clone(), false)]));
            let batch = RecordBatch::try_new(schema.clone(), vec![column.clone()]).unwrap();
            let properties = writer_properties(&schema);
            let limit = properties.data_page_size_limit();
            let dir = tempfile::tempdir().unwrap();
            let path = dir.path().join("t.parquet");
            let mut file = TableFile::create(
                std::fs::File::create(&path).unwrap(),
                schema.clone(),
                properties,
                WorkClock::default(),
            )
            .unwrap();
            write_all(&mut [(&mut file, vec![batch.clone()])]).unwrap();
            file.close().unwrap();
            let reader = SerializedFileReader::new(std::fs::File::open(&path).unwrap()).unwrap();
            let row_bytes = column.to_data().child_data()[0].len() / column.len() * 4;
            let pages: Vec<usize> = reader
                .get_row_group(0)
                .unwrap()
                .get_column_page_reader(0)
                .unwrap()
                .map(|p| p.unwrap().buffer().len())
                .collect();
            assert!(pages.len() > 1, "{name}: {pages:?}");
            for size in &pages {
                assert!(
                    *size <= limit + row_bytes + (64 << 10),
                    "{name}: a page of {size} bytes, limit {limit}, rows of {row_bytes}: {pages:?}"
                );
            }
            let read: Vec<RecordBatch> =
                ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(&path).unwrap())
                    .unwrap()
                    .build()
                    .unwrap()
                    .map(Result::unwrap)
                    .collect();
            assert!(
                arrow::compute::concat_batches(&schema, &read).unwrap().column(0).to_data()
                    == column.to_data(),
                "{name} differs"
            );
        }
    }

    #[test]
    fn number_leaves_read_back_as_written() {
        let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
        let whole = batch(&mut rng, 30_000);
        let schema = whole.schema();
        let properties = writer_properties(&schema);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.parquet");
        let mut file = TableFile::create(
            std::fs::File::create(&path).unwrap(),
            schema.clone(),
            properties.clone(),
            WorkClock::default(),
        )
        .unwrap();
        // Sliced batches (offsets not from 0), two encodings into one row group, then a second.
        let pieces = [
            whole.slice(0, 7),
            whole.slice(7, 12_000),
            whole.slice(12_007, 8_000),
            whole.slice(20_007, 9_993),
        ];
        write_all(&mut [(&mut file, pieces[..2].to_vec())]).unwrap();
        write_all(&mut [(&mut file, pieces[2..3].to_vec())]).unwrap();
        close_row_groups(&mut [&mut file]).unwrap();
        write_all(&mut [(&mut file, pieces[3..].to_vec())]).unwrap();
        file.close().unwrap();

        // Every number went through taxel's writer, the strings through arrow-rs's.
        let reader = SerializedFileReader::new(std::fs::File::open(&path).unwrap()).unwrap();
        let metadata = reader.metadata();
        assert_eq!(metadata.num_row_groups(), 2);
        let descr = metadata.file_metadata().schema_descr();
        for i in 0..descr.num_columns() {
            let leaf = descr.column(i);
            let fields: Vec<&Field> = schema.fields().iter().map(|f| f.as_ref()).collect();
            let field = fields[descr.get_column_root_idx(i)];
            let before = (0..i)
                .filter(|&j| descr.get_column_root_idx(j) == descr.get_column_root_idx(i))
                .count();
            let ours =
                super::NumberLeaf::for_leaf(field, before, leaf.clone(), &properties).is_some();
            assert_eq!(ours, field.name() != "names", "{}", leaf.path());
        }
        let x = (0..descr.num_columns())
            .find(|&i| {
                let column = descr.column(i);
                let parts = column.path().parts();
                parts.contains(&"taxels".to_string()) && parts.last().unwrap() == "x"
            })
            .unwrap();
        let pages = reader
            .get_row_group(0)
            .unwrap()
            .get_column_page_reader(x)
            .unwrap()
            .map(Result::unwrap)
            .filter(|p| p.is_data_page())
            .count();
        assert!(pages > 1, "taxels.x spans pages: {pages}");

        let read: Vec<RecordBatch> =
            ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(&path).unwrap())
                .unwrap()
                .build()
                .unwrap()
                .map(Result::unwrap)
                .collect();
        let read = arrow::compute::concat_batches(&read[0].schema(), &read).unwrap();
        assert_eq!(read.num_rows(), whole.num_rows());
        for (i, field) in schema.fields().iter().enumerate() {
            // Arrow compares the logical values (slices as what they show), numbers by their bits.
            assert!(
                read.column(i).to_data() == whole.column(i).to_data(),
                "{} differs",
                field.name()
            );
        }
    }

    /// Scalars written by taxel's writer carry the statistics arrow-rs's writer gives the same
    /// rows with the same page limits: the chunks' min/max (unsigned integers in unsigned order,
    /// floats in total order with -0 below +0, NaN left out and counted), every page's extremes
    /// and NaN count in the column index, and its boundary order, equal, also where pages or the
    /// whole column hold NaN alone (then NaN is the extreme); both files read back the same.
    #[test]
    fn scalar_statistics_match_arrow_rs() {
        use arrow::array::{
            Float32Array, Float64Array, Int32Array, Int64Array, TimestampNanosecondArray,
        };
        use parquet::arrow::ArrowWriter;
        use parquet::file::serialized_reader::ReadOptionsBuilder;

        let rows = 50_000;
        let mut rng = Rng(0x2545_F491_4F6C_DD1D);
        let mut r = || rng.next();
        let pick = |edges: &[i64], r: &mut dyn FnMut() -> u64| -> i64 {
            if r() % 7 == 0 {
                edges[(r() % edges.len() as u64) as usize]
            } else {
                r() as i64
            }
        };
        let i8s = Int8Array::from_iter_values(
            (0..rows).map(|_| pick(&[i8::MIN as i64, -1, 0, i8::MAX as i64], &mut r) as i8),
        );
        let i16s = Int16Array::from_iter_values(
            (0..rows).map(|_| pick(&[i16::MIN as i64, i16::MAX as i64], &mut r) as i16),
        );
        let i32s = Int32Array::from_iter_values(
            (0..rows).map(|_| pick(&[i32::MIN as i64, i32::MAX as i64], &mut r) as i32),
        );
        let i64s =
            Int64Array::from_iter_values((0..rows).map(|_| pick(&[i64::MIN, i64::MAX], &mut r)));
        // Unsigned values with the top bit set: above i32::MAX / i64::MAX only in unsigned order.
        let u8s = UInt8Array::from_iter_values((0..rows).map(|i| [3u8, 200, 128, 255][i % 4]));
        let u16s = UInt16Array::from_iter_values((0..rows).map(|_| r() as u16));
        let u32s = UInt32Array::from_iter_values((0..rows).map(|i| {
            if i % 3 == 0 {
                (1 << 31) + i as u32
            } else {
                i as u32
            }
        }));
        let u64s = UInt64Array::from_iter_values(
            (0..rows).map(|_| r() | if r() % 2 == 0 { 1 << 63 } else { 0 }),
        );
        let f32s = Float32Array::from_iter_values((0..rows).map(|i| match i % 97 {
            0 => f32::NAN,
            1 => -f32::NAN,
            2 => -0.0,
            3 => f32::NEG_INFINITY,
            _ => (r() % 2000) as f32 / 10.0 - 100.0,
        }));
        let f64s = Float64Array::from_iter_values(
            (0..rows).map(|_| f64::from_bits(r() >> 1) * if r() % 2 == 0 { -1.0 } else { 1.0 }),
        );
        let zeros =
            Float64Array::from_iter_values((0..rows).map(|i| if i % 2 == 0 { 0.0 } else { -0.0 }));
        let nans = Float64Array::from_iter_values((0..rows).map(|_| f64::NAN));
        // Pages (of 8192 rows) of NaN alone, then of -NaN alone, between pages of numbers.
        let gaps = Float32Array::from_iter_values((0..rows).map(|i| match i / 8192 {
            1 => f32::NAN,
            3 => -f32::NAN,
            _ => i as f32 - 20_000.0,
        }));
        let log_time = TimestampNanosecondArray::from_iter_values(
            (0..rows as i64).map(|i| 1_717_000_000_000_000_000 + i * 10_000_000),
        )
        .with_timezone("UTC");
        let countdown = Int64Array::from_iter_values((0..rows as i64).map(|i| 1_000_000 - i * 3));
        let point = Fields::from(vec![
            Field::new("x", DataType::Float64, false),
            Field::new("y", DataType::Float32, false),
        ]);
        let x = Float64Array::from_iter_values((0..rows).map(|_| (r() % 1000) as f64 * 1e-3));
        let y = Float32Array::from_iter_values((0..rows).map(|i| i as f32));
        let point = StructArray::new(point, vec![Arc::new(x), Arc::new(y)], None);
        let columns: Vec<(&str, ArrayRef)> = vec![
            ("log_time", Arc::new(log_time)),
            ("i8s", Arc::new(i8s)),
            ("i16s", Arc::new(i16s)),
            ("i32s", Arc::new(i32s)),
            ("i64s", Arc::new(i64s)),
            ("u8s", Arc::new(u8s)),
            ("u16s", Arc::new(u16s)),
            ("u32s", Arc::new(u32s)),
            ("u64s", Arc::new(u64s)),
            ("f32s", Arc::new(f32s)),
            ("f64s", Arc::new(f64s)),
            ("zeros", Arc::new(zeros)),
            ("countdown", Arc::new(countdown)),
            ("point", Arc::new(point)),
            ("nans", Arc::new(nans)),
            ("gaps", Arc::new(gaps)),
        ];
        let schema = Arc::new(Schema::new(
            columns
                .iter()
                .map(|(name, a)| Field::new(*name, a.data_type().clone(), false))
                .collect::<Vec<_>>(),
        ));
        let batch =
            RecordBatch::try_new(schema.clone(), columns.into_iter().map(|(_, a)| a).collect())
                .unwrap();
        // Pages of a whole number of arrow-rs's 1024-row batches, so that both cut them alike.
        let properties =
            writer_properties(&schema).into_builder().set_data_page_row_count_limit(8192).build();

        let dir = tempfile::tempdir().unwrap();
        let ours = dir.path().join("ours.parquet");
        let mut file = TableFile::create(
            std::fs::File::create(&ours).unwrap(),
            schema.clone(),
            properties.clone(),
            WorkClock::default(),
        )
        .unwrap();
        write_all(&mut [(
            &mut file,
            vec![batch.slice(0, 30_000), batch.slice(30_000, rows - 30_000)],
        )])
        .unwrap();
        file.close().unwrap();
        let theirs = dir.path().join("theirs.parquet");
        let mut writer = ArrowWriter::try_new(
            std::fs::File::create(&theirs).unwrap(),
            schema.clone(),
            Some(properties.clone()),
        )
        .unwrap();
        writer.write(&batch).unwrap();
        writer.close().unwrap();

        let open = |path: &std::path::Path| {
            SerializedFileReader::new_with_options(
                std::fs::File::open(path).unwrap(),
                ReadOptionsBuilder::new().with_page_index().build(),
            )
            .unwrap()
        };
        let (ours_reader, theirs_reader) = (open(&ours), open(&theirs));
        let (ours_meta, theirs_meta) = (ours_reader.metadata(), theirs_reader.metadata());
        assert_eq!(ours_meta.num_row_groups(), 1);
        let descr = ours_meta.file_metadata().schema_descr();
        let (ours_index, theirs_index) =
            (ours_meta.page_index_for_row_group(0), theirs_meta.page_index_for_row_group(0));
        for i in 0..descr.num_columns() {
            let path = descr.column(i).path().string();
            let field = schema.field(descr.get_column_root_idx(i));
            let before = (0..i)
                .filter(|&j| descr.get_column_root_idx(j) == descr.get_column_root_idx(i))
                .count();
            assert!(
                super::NumberLeaf::for_leaf(field, before, descr.column(i), &properties).is_some(),
                "{path} is taxel's"
            );
            let first_rows =
                |pages: &parquet::file::page_index::offset_index::OffsetIndexMetaData| {
                    pages.page_locations().iter().map(|p| p.first_row_index).collect::<Vec<_>>()
                };
            assert_eq!(
                first_rows(ours_index.offset_index(i).unwrap()),
                first_rows(theirs_index.offset_index(i).unwrap()),
                "{path}: pages cut alike"
            );
            let (stats, theirs_stats) = (
                ours_meta.row_group(0).column(i).statistics().unwrap(),
                theirs_meta.row_group(0).column(i).statistics().unwrap(),
            );
            // Debug output tells -0 from +0, which float equality does not.
            assert_eq!(
                format!("{stats:?}"),
                format!("{theirs_stats:?}"),
                "{path}: chunk statistics"
            );
            assert_eq!(stats.nan_count_opt(), theirs_stats.nan_count_opt(), "{path}: NaN count");
            assert_eq!(
                stats.min_bytes_opt(),
                theirs_stats.min_bytes_opt(),
                "{path}: the minimum's bits"
            );
            assert_eq!(
                stats.max_bytes_opt(),
                theirs_stats.max_bytes_opt(),
                "{path}: the maximum's bits"
            );
            let index =
                ours_index.column_index(i).unwrap_or_else(|| panic!("{path}: a column index"));
            assert_eq!(
                format!("{:?}", Some(index)),
                format!("{:?}", theirs_index.column_index(i)),
                "{path}: column index"
            );
        }
        let read = |path: &std::path::Path| -> Vec<RecordBatch> {
            ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(path).unwrap())
                .unwrap()
                .build()
                .unwrap()
                .map(Result::unwrap)
                .collect()
        };
        let (ours_rows, theirs_rows) = (read(&ours), read(&theirs));
        let ours_rows = arrow::compute::concat_batches(&ours_rows[0].schema(), &ours_rows).unwrap();
        let theirs_rows =
            arrow::compute::concat_batches(&theirs_rows[0].schema(), &theirs_rows).unwrap();
        for i in 0..schema.fields().len() {
            assert!(
                ours_rows.column(i).to_data() == batch.column(i).to_data(),
                "{} differs",
                schema.field(i).name()
            );
            assert!(
                theirs_rows.column(i).to_data() == batch.column(i).to_data(),
                "{} differs as arrow-rs wrote it",
                schema.field(i).name()
            );
        }
    }
}
