//! A unit's bytes decompressed straight into a buffer of the size its container states, each
//! worker keeping its decompression contexts from unit to unit: creating one per chunk (and
//! zeroing its tables and buffers) and streaming through a reader's buffers cost more than a
//! tenth of an lz4 bag's ingest.

use std::cell::RefCell;
use std::io::{Error, ErrorKind};

use lz4::liblz4::{
    LZ4FDecompressOptions, LZ4FDecompressionContext, LZ4F_createDecompressionContext,
    LZ4F_decompress, LZ4F_freeDecompressionContext, LZ4F_getErrorName, LZ4F_isError, LZ4F_VERSION,
};

thread_local! {
    static ZSTD: RefCell<Option<zstd::bulk::Decompressor<'static>>> = const { RefCell::new(None) };
    static LZ4: RefCell<Option<Lz4Context>> = const { RefCell::new(None) };
}

/// A zstd frame of at most `size` bytes.
pub fn zstd(data: &[u8], size: usize) -> Result<Vec<u8>, Error> {
    ZSTD.with_borrow_mut(|context| {
        let decompressor = match context {
            Some(d) => d,
            None => context.insert(zstd::bulk::Decompressor::new()?),
        };
        decompressor.decompress(data, size)
    })
}

struct Lz4Context(LZ4FDecompressionContext);

impl Drop for Lz4Context {
    fn drop(&mut self) {
        // SAFETY: the context was created by LZ4F_createDecompressionContext and is freed once.
        unsafe { LZ4F_freeDecompressionContext(LZ4FDecompressionContext(self.0 .0)) };
    }
}

fn lz4_check(code: usize) -> Result<usize, Error> {
    // SAFETY: LZ4F_getErrorName returns a static NUL-terminated string for any code.
    if unsafe { LZ4F_isError(code) } != 0 {
        let name = unsafe { std::ffi::CStr::from_ptr(LZ4F_getErrorName(code)) };
        return Err(Error::new(ErrorKind::InvalidData, name.to_string_lossy().into_owned()));
    }
    Ok(code)
}

/// One LZ4 frame (ROS1 bags' and MCAP's lz4) of at most `size` bytes; what follows the frame is
/// not read. Shorter output (a frame cut short) is for the caller to compare with the size.
pub fn lz4_frame(data: &[u8], size: usize) -> Result<Vec<u8>, Error> {
    LZ4.with_borrow_mut(|slot| {
        let context = match slot {
            Some(c) => c,
            None => {
                let mut raw = LZ4FDecompressionContext(std::ptr::null_mut());
                // SAFETY: the call fills `raw` with a new context or returns an error code.
                lz4_check(unsafe { LZ4F_createDecompressionContext(&mut raw, LZ4F_VERSION) })?;
                slot.insert(Lz4Context(raw))
            }
        };
        let result = lz4_into(context, data, size);
        if !matches!(result, Ok((_, true))) {
            // A context left inside a frame (failed or cut short) would read the next one wrong.
            *slot = None;
        }
        result.map(|(out, _)| out)
    })
}

/// An LZ4 frame's magic number, and the bits of its flag byte that say which checksums it holds.
const LZ4_MAGIC: [u8; 4] = 0x184D2204u32.to_le_bytes();
const LZ4_BLOCK_CHECKSUMS: u8 = 0x10;
const LZ4_CONTENT_CHECKSUM: u8 = 0x04;

/// Whether a frame's content checksum (XXH32 of all its content) is left to [`lz4_into`] rather
/// than to liblz4, and whether the frame has one. liblz4's XXH32, compiled for the x86-64
/// baseline, is vectorised with SSE2's slow 32-bit multiplies: much slower than twox-hash's, and
/// most of a roslz4 chunk's decompression (measured: docs/benchmarks.md). Block checksums (roslz4
/// and most MCAP writers write none) are left to liblz4, since skipping checksums skips them too.
fn content_checksum_here(data: &[u8]) -> (bool, bool) {
    match data {
        [m0, m1, m2, m3, flags, ..]
            if [*m0, *m1, *m2, *m3] == LZ4_MAGIC && flags & LZ4_BLOCK_CHECKSUMS == 0 =>
        {
            (true, flags & LZ4_CONTENT_CHECKSUM != 0)
        }
        _ => (false, false),
    }
}

/// The frame's bytes, and whether the frame ended.
fn lz4_into(context: &Lz4Context, data: &[u8], size: usize) -> Result<(Vec<u8>, bool), Error> {
    let mut out: Vec<u8> = Vec::with_capacity(size);
    let (here, has_checksum) = content_checksum_here(data);
    // The output stays where it is until the frame ends: no copy through the context's buffers.
    // `reserved[0]` is liblz4's `skipChecksums` (lz4 1.9.4 on; the binding predates it).
    let options = LZ4FDecompressOptions { stable_dst: 1, reserved: [here as u32, 0, 0] };
    let (mut written, mut read, mut hint) = (0, 0, 1);
    while hint != 0 {
        let (mut dst, mut src) = (size - written, data.len() - read);
        // SAFETY: dst and src describe the unwritten capacity of `out` and the unread part of
        // `data`; LZ4F writes at most `dst` bytes and reports what it wrote and read.
        hint = lz4_check(unsafe {
            LZ4F_decompress(
                LZ4FDecompressionContext(context.0 .0),
                out.as_mut_ptr().add(written),
                &mut dst,
                data.as_ptr().add(read),
                &mut src,
                &options,
            )
        })?;
        written += dst;
        read += src;
        if dst == 0 && src == 0 {
            if read < data.len() {
                return Err(Error::new(
                    ErrorKind::InvalidData,
                    format!("the frame holds more than the {size} bytes stated"),
                ));
            }
            if written == size {
                // Every byte is there, but not the end mark and checksum that vouch for them.
                return Err(Error::new(
                    ErrorKind::InvalidData,
                    "the frame is cut short before its end mark",
                ));
            }
            // Cut short inside the content: the caller finds fewer bytes than stated.
            break;
        }
    }
    // SAFETY: LZ4F wrote the first `written` bytes.
    unsafe { out.set_len(written) };
    if hint == 0 && has_checksum {
        // The frame ended: its last four bytes, after the end mark, are the checksum.
        let stored = u32::from_le_bytes(data[read - 4..read].try_into().expect("4 bytes"));
        if twox_hash::XxHash32::oneshot(0, &out) != stored {
            return Err(Error::new(
                ErrorKind::InvalidData,
                "the frame's content does not match its checksum",
            ));
        }
    }
    Ok((out, hint == 0))
}

#[cfg(test)]
mod tests {
    use std::io::Write;

    use super::*;

    /// A frame as the lz4 crate's encoder writes it with these options.
    fn encode(
        data: &[u8],
        mode: lz4::BlockMode,
        blocks: lz4::liblz4::BlockChecksum,
        content: lz4::ContentChecksum,
    ) -> Vec<u8> {
        let mut encoder = lz4::EncoderBuilder::new()
            .block_mode(mode)
            .block_checksum(blocks)
            .checksum(content)
            .build(Vec::new())
            .unwrap();
        encoder.write_all(data).unwrap();
        let (out, result) = encoder.finish();
        result.unwrap();
        out
    }

    /// A frame as roslz4 writes a ROS1 bag's chunks: independent blocks, a content checksum and
    /// no block checksums (the flag byte 0x64 of rosbag.js's `example-lz4.bag`).
    fn frame(data: &[u8]) -> Vec<u8> {
        let frame = encode(
            data,
            lz4::BlockMode::Independent,
            lz4::liblz4::BlockChecksum::NoBlockChecksum,
            lz4::ContentChecksum::ChecksumEnabled,
        );
        assert_eq!(frame[4], 0x64, "the flags roslz4 writes");
        frame
    }

    /// A frame as the lz4 crate writes one by default: linked blocks, each with its checksum, and
    /// a content checksum.
    fn linked_frame(data: &[u8]) -> Vec<u8> {
        encode(
            data,
            lz4::BlockMode::Linked,
            lz4::liblz4::BlockChecksum::BlockChecksumEnabled,
            lz4::ContentChecksum::ChecksumEnabled,
        )
    }

    fn sample(n: usize) -> Vec<u8> {
        (0..n).map(|i| (i * 7 % 251) as u8 ^ (i >> 10) as u8).collect()
    }

    /// Bytes that LZ4 cannot compress, so that a frame's blocks hold them as they are.
    fn noise(n: usize) -> Vec<u8> {
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        (0..n)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                x as u8
            })
            .collect()
    }

    #[test]
    fn lz4_frames_decompress_whole_and_the_context_is_reused() {
        // Larger than one 64 KiB block, so that linked blocks refer to earlier ones.
        for n in [0, 1, 1000, 300_000] {
            let data = sample(n);
            assert_eq!(lz4_frame(&frame(&data), n).unwrap(), data, "{n} bytes");
            assert_eq!(lz4_frame(&linked_frame(&data), n).unwrap(), data, "{n} bytes, linked");
        }
    }

    #[test]
    fn lz4_frames_that_do_not_fit_the_stated_size_are_errors_and_the_next_frame_still_reads() {
        let data = sample(200_000);
        let whole = frame(&data);
        let err = lz4_frame(&whole, 100_000).unwrap_err();
        assert!(err.to_string().contains("more than the 100000 bytes"), "{err}");
        // Cut short: what there is, for the caller to compare with the size it was told.
        let cut = lz4_frame(&whole[..whole.len() / 2], data.len()).unwrap();
        assert!(cut.len() < data.len() && data.starts_with(&cut));
        // Cut after the content, before the end mark and checksum.
        let err = lz4_frame(&whole[..whole.len() - 8], data.len()).unwrap_err();
        assert!(err.to_string().contains("before its end mark"), "{err}");
        let mut damaged = whole.clone();
        damaged[whole.len() / 2] ^= 0xff;
        assert!(lz4_frame(&damaged, data.len()).is_err(), "the content checksum fails");
        assert_eq!(lz4_frame(&whole, data.len()).unwrap(), data);
    }

    #[test]
    fn a_changed_byte_is_caught_by_the_content_checksum() {
        let data = noise(100_000);
        // A byte of the first block, stored as it is: the frame still decompresses, to other bytes.
        let mut damaged = frame(&data);
        damaged[1000] ^= 0x01;
        let err = lz4_frame(&damaged, data.len()).unwrap_err();
        assert!(err.to_string().contains("does not match its checksum"), "{err}");
        // Without a content checksum nothing vouches for the bytes (python-lz4's and the MCAP
        // writers' default).
        let unchecked = encode(
            &data,
            lz4::BlockMode::Independent,
            lz4::liblz4::BlockChecksum::NoBlockChecksum,
            lz4::ContentChecksum::NoChecksum,
        );
        assert_eq!(lz4_frame(&unchecked, data.len()).unwrap(), data);
        let mut damaged = unchecked.clone();
        damaged[1000] ^= 0x01;
        assert_ne!(lz4_frame(&damaged, data.len()).unwrap(), data);
    }

    #[test]
    fn frames_with_block_checksums_are_checked_by_liblz4() {
        let data = noise(200_000);
        let whole = linked_frame(&data);
        let mut damaged = whole.clone();
        damaged[1000] ^= 0x01;
        let err = lz4_frame(&damaged, data.len()).unwrap_err();
        assert!(err.to_string().contains("blockChecksum"), "{err}");
        assert_eq!(
            lz4_frame(&whole, data.len()).unwrap(),
            data,
            "the context is fresh after an error"
        );
    }

    #[test]
    fn zstd_frames_decompress_with_one_context_per_thread() {
        for n in [0, 5000, 300_000] {
            let data = sample(n);
            let compressed = zstd::bulk::compress(&data, 3).unwrap();
            assert_eq!(zstd(&compressed, n).unwrap(), data);
        }
        let compressed = zstd::bulk::compress(&sample(5000), 3).unwrap();
        assert!(zstd(&compressed, 4000).is_err(), "more than the stated size");
    }
}
