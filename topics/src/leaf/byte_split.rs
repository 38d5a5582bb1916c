//! BYTE_STREAM_SPLIT: a page's values as their physical little-endian bytes, byte `k` of every
//! value in stream `k`.

use std::mem::MaybeUninit;

/// Values split together: every stream's bytes of them are written while they are in the L1
/// cache, instead of a pass over the page's values (up to a megabyte) for each stream.
const SPLIT_BLOCK: usize = 2048;

/// Writes `values`, the page's from `at` on, each as its physical little-endian bytes: byte `k`
/// into stream `k` of `streams` (`n` bytes each, one for every value of the page). Shifted at
/// the physical width (not widened to 64 bits), so that the loops vectorise: with AVX2 where the
/// CPU has it (the build targets baseline x86-64, whose SSE2 has no byte shuffle).
pub(super) fn split<T: Copy, P: Physical>(
    streams: &mut [MaybeUninit<u8>],
    n: usize,
    at: usize,
    values: &[T],
    bits: impl Fn(T) -> P,
) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2, as just checked.
        return unsafe { split_avx2(streams, n, at, values, bits) };
    }
    split_blocks(streams, n, at, values, bits)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn split_avx2<T: Copy, P: Physical>(
    streams: &mut [MaybeUninit<u8>],
    n: usize,
    at: usize,
    values: &[T],
    bits: impl Fn(T) -> P,
) {
    split_blocks(streams, n, at, values, bits)
}

#[inline(always)]
fn split_blocks<T: Copy, P: Physical>(
    streams: &mut [MaybeUninit<u8>],
    n: usize,
    at: usize,
    values: &[T],
    bits: impl Fn(T) -> P,
) {
    for (b, block) in values.chunks(SPLIT_BLOCK).enumerate() {
        let start = at + b * SPLIT_BLOCK;
        for (k, stream) in streams.chunks_exact_mut(n).enumerate() {
            for (byte, &v) in stream[start..start + block.len()].iter_mut().zip(block) {
                byte.write(bits(v).byte(k));
            }
        }
    }
}

/// Parquet's physical integers (and the bits of its floats).
pub(super) trait Physical: Copy {
    fn byte(self, k: usize) -> u8;
    fn widen(self) -> u64;
}

impl Physical for u32 {
    #[inline(always)]
    fn byte(self, k: usize) -> u8 {
        (self >> (8 * k)) as u8
    }

    #[inline(always)]
    fn widen(self) -> u64 {
        self as u64
    }
}

impl Physical for u64 {
    #[inline(always)]
    fn byte(self, k: usize) -> u8 {
        (self >> (8 * k)) as u8
    }

    #[inline(always)]
    fn widen(self) -> u64 {
        self
    }
}

#[cfg(test)]
pub(super) mod tests {
    /// Byte-stream splitting, portable and with the CPU's vector unit where it has one, puts byte
    /// `k` of value `i` at `k * n + i`, for values written into the page from any position and
    /// runs longer than a block.
    #[test]
    fn byte_split_puts_each_byte_in_its_stream() {
        use std::mem::MaybeUninit;
        let mut rng = Rng(0x5eed);
        let values: Vec<u64> = (0..5000).map(|_| rng.next()).collect();
        let (n, at) = (values.len() + 7, 7);
        let expected: Vec<u8> = (0..8)
            .flat_map(|k| (0..n).map(move |i| (k, i)))
            .map(|(k, i)| if i < at { 0 } else { (values[i - at] >> (8 * k)) as u8 })
            .collect();
        type Split = fn(&mut [MaybeUninit<u8>], usize, usize, &[u64], fn(u64) -> u64);
        let ways: [(&str, Split); 2] = [
            ("portable", |s, n, at, v, b| super::split_blocks(s, n, at, v, b)),
            ("dispatched", |s, n, at, v, b| super::split(s, n, at, v, b)),
        ];
        for (way, split) in ways {
            let mut streams = vec![MaybeUninit::new(0u8); 8 * n];
            split(&mut streams, n, at, &values, |v| v);
            let got: Vec<u8> = streams.iter().map(|b| unsafe { b.assume_init() }).collect();
            assert!(got == expected, "{way}");
        }
    }

    /// A xorshift generator, for the tests here and the writer's (`leaf::tests`).
    pub(crate) struct Rng(pub(crate) u64);
    impl Rng {
        pub(crate) fn next(&mut self) -> u64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            self.0
        }
        /// Mostly `typical`, sometimes 0 (an empty list) or up to `most`.
        pub(crate) fn len(&mut self, typical: usize, most: usize) -> usize {
            match self.next() % 10 {
                0 => 0,
                1 => (self.next() % (most as u64 + 1)) as usize,
                _ => typical,
            }
        }
    }
}
