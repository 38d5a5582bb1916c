//! The pages' zstd compression.

thread_local! {
    /// Each worker's zstd context, kept from page to page (creating one per page zeroes its tables).
    static ZSTD: std::cell::RefCell<Option<(i32, zstd::bulk::Compressor<'static>)>> = const { std::cell::RefCell::new(None) };
}

/// The hash table of zstd's match finder, 2^8 entries instead of level 1's 2^13 for a page of
/// over 256 KiB: a byte-split page's streams repeat at short distances (sign and exponent bytes,
/// high bytes), which a small table finds as well, and it stays in the L1 cache: compression is
/// faster and the pages no larger (measured with `zstd -b1 --zstd=hlog=8`: docs/benchmarks.md).
/// Readers see ordinary zstd frames.
const ZSTD_HASH_LOG: u32 = 8;

pub(super) fn zstd_compress(data: &[u8], level: i32) -> std::io::Result<Vec<u8>> {
    ZSTD.with_borrow_mut(|slot| {
        let compressor = match slot {
            Some((l, c)) if *l == level => c,
            _ => {
                let mut compressor = zstd::bulk::Compressor::new(level)?;
                compressor.set_parameter(zstd::stream::raw::CParameter::HashLog(ZSTD_HASH_LOG))?;
                &mut slot.insert((level, compressor)).1
            }
        };
        compressor.compress(data)
    })
}
