//! How the topic tables' Parquet files are written: compression, encodings and statistics per
//! leaf, chosen for sensor data.

use arrow::datatypes::Schema;
use parquet::basic::{Compression, Encoding, Type as PhysicalType, ZstdLevel};
use parquet::file::properties::{EnabledStatistics, WriterProperties};

/// The writer settings of a topic table with `schema`.
pub fn writer_properties(schema: &Schema) -> WriterProperties {
    // Sensor values rarely repeat: dictionary pages cost time and then fall back anyway. zstd at
    // level 1 by measurement on the ingest benchmark: LZ4_RAW, snappy and no compression ingest
    // faster but write markedly more bytes (measured: docs/benchmarks.md); every Parquet reader
    // (pyarrow, polars, DuckDB) reads zstd.
    let mut builder = WriterProperties::builder()
        .set_compression(Compression::ZSTD(ZstdLevel::try_new(1).expect("level 1")))
        .set_dictionary_enabled(false);
    // Numbers byte-stream split (the bytes of each significance together) leave zstd long runs
    // of sign and exponent bytes, and of the high bytes of timestamps, counters and small
    // integers: the tables come out smaller, for floats at the same speed and for integers with
    // fewer instructions (measured: docs/benchmarks.md). pyarrow, polars and DuckDB read both, as
    // a test checks. A schema Parquet cannot hold has no leaves to set here; the writer refuses it
    // with its own error.
    if let Ok(parquet_schema) = parquet::arrow::ArrowSchemaConverter::new().convert(schema) {
        for leaf in parquet_schema.columns() {
            if matches!(
                leaf.physical_type(),
                PhysicalType::FLOAT
                    | PhysicalType::DOUBLE
                    | PhysicalType::INT32
                    | PhysicalType::INT64
            ) {
                builder =
                    builder.set_column_encoding(leaf.path().clone(), Encoding::BYTE_STREAM_SPLIT);
            }
            // Min/max let no reader skip a row group of list elements (taxels, forces: every one
            // spans the sensor's range) or of strings (frame ids, model names: every one holds the
            // same few). Left out, the writer runs fewer instructions for lists, and two string
            // comparisons a value fewer (measured: docs/benchmarks.md); numeric scalars (times,
            // stamps, ids) keep theirs, which is what row-group pruning uses.
            if leaf.max_rep_level() > 0 || leaf.physical_type() == PhysicalType::BYTE_ARRAY {
                builder = builder
                    .set_column_statistics_enabled(leaf.path().clone(), EnabledStatistics::None);
            }
        }
    }
    builder.build()
}
