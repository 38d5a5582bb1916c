//! A v1 data page's header, in Thrift's compact protocol.

use parquet::errors::ParquetError;

use super::levels::varint;

/// A data page's header (Thrift compact protocol), as arrow-rs's page writer serialises it for a
/// v1 page of this writer's encodings without statistics: written here so that the compressed
/// page goes to the file as it came from zstd, not copied behind its header first.
pub(super) fn data_page_header(
    uncompressed: usize,
    compressed: usize,
    num_values: usize,
) -> Result<Vec<u8>, ParquetError> {
    let int = |n: usize, what: &str| {
        i32::try_from(n).map_err(|_| ParquetError::General(format!("page {what} overflow: {n}")))
    };
    let (uncompressed, compressed, num_values) = (
        int(uncompressed, "uncompressed size")?,
        int(compressed, "compressed size")?,
        int(num_values, "value count")?,
    );
    // Field headers: the field id's delta from the one before (high nibble) and the type (low):
    // 5 an i32, 12 a struct; 0 ends a struct.
    const I32_NEXT: u8 = 0x15;
    const STRUCT_AFTER_NEXT: u8 = 0x2c;
    let mut out = Vec::with_capacity(32);
    // An i32 field, the next id, zigzag varint.
    let i32_field = |out: &mut Vec<u8>, v: i32| {
        out.push(I32_NEXT);
        varint(((v << 1) ^ (v >> 31)) as u32 as u64, out);
    };
    // PageHeader: 1 type, 2 uncompressed_page_size, 3 compressed_page_size, (4 crc left out),
    // 5 data_page_header.
    i32_field(&mut out, PAGE_TYPE_DATA_PAGE);
    i32_field(&mut out, uncompressed);
    i32_field(&mut out, compressed);
    out.push(STRUCT_AFTER_NEXT);
    // DataPageHeader: 1 num_values, 2 encoding, 3 definition and 4 repetition level encodings.
    i32_field(&mut out, num_values);
    i32_field(&mut out, ENCODING_BYTE_STREAM_SPLIT);
    i32_field(&mut out, ENCODING_RLE);
    i32_field(&mut out, ENCODING_RLE);
    out.extend([0, 0]);
    Ok(out)
}

/// parquet.thrift's numbers for the page type and encodings the header names.
const PAGE_TYPE_DATA_PAGE: i32 = 0;
const ENCODING_RLE: i32 = 3;
const ENCODING_BYTE_STREAM_SPLIT: i32 = 9;

#[cfg(test)]
mod tests {
    /// The page headers written here are the bytes arrow-rs's page writer serialises for the same
    /// v1 data page, at sizes whose varints take one to five bytes.
    #[test]
    fn data_page_headers_match_arrow_rs() {
        use parquet::basic::Encoding;
        use parquet::column::page::{CompressedPage, Page, PageWriter};
        use parquet::file::writer::{SerializedPageWriter, TrackedWrite};
        for (uncompressed, compressed, values) in [
            (0, 0, 0),
            (1, 1, 1),
            (63, 64, 65),
            (1 << 20, 300_123, 262_144),
            (i32::MAX as usize, 1 << 20, i32::MAX as usize),
        ] {
            let data = vec![0u8; compressed];
            let page = Page::DataPage {
                buf: bytes::Bytes::from(data),
                num_values: values as u32,
                encoding: Encoding::BYTE_STREAM_SPLIT,
                def_level_encoding: Encoding::RLE,
                rep_level_encoding: Encoding::RLE,
                statistics: None,
            };
            let mut sink = TrackedWrite::new(Vec::new());
            SerializedPageWriter::new(&mut sink)
                .write_page(CompressedPage::new(page, uncompressed))
                .unwrap();
            let written = sink.into_inner().unwrap();
            let ours = super::data_page_header(uncompressed, compressed, values).unwrap();
            assert_eq!(
                ours,
                written[..written.len() - compressed],
                "{uncompressed} {compressed} {values}"
            );
        }
        assert!(super::data_page_header(i32::MAX as usize + 1, 1, 1).is_err());
    }
}
