//! Reading the two binary wire formats: ROS1 (little-endian, packed, u32 lengths) and CDR
//! (XCDR1 with its 4-byte encapsulation header, either byte order, members aligned to their size
//! relative to the end of the header).

pub struct Reader<'a> {
    buf: &'a [u8],
    pos: usize,
    /// The widest alignment: 1 for ROS1, which packs (every alignment mask is then 0), 8 or 4 for
    /// CDR. Kept as numbers, not as a format to match, since every field read uses them.
    max_align: usize,
    big_endian: bool,
}

/// Why a message's bytes do not hold what its definition says.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum WireError {
    #[error("{len} bytes are too short for the CDR encapsulation header")]
    Header { len: usize },
    #[error("CDR encapsulation kind 0x{kind:02x} (parameter lists or appendable types) is not supported")]
    Encapsulation { kind: u8 },
    #[error("message ends after {len} bytes, {needed} more were needed at byte {at}")]
    Truncated { len: usize, needed: usize, at: usize },
    #[error("a sequence of {count} elements does not fit in the {remaining} bytes left")]
    SequenceTooLong { count: usize, remaining: usize },
    #[error("a string is not UTF-8 ({0})")]
    Utf8(#[from] std::str::Utf8Error),
    #[error("0x{code:x} is not a character")]
    Char { code: u32 },
    #[error("an array of {count} elements of {size} bytes overflows")]
    Overflow { count: usize, size: usize },
}

pub type WireResult<T> = Result<T, WireError>;

macro_rules! read_prim {
    ($name:ident, $t:ty) => {
        #[inline]
        pub fn $name(&mut self) -> WireResult<$t> {
            const N: usize = std::mem::size_of::<$t>();
            self.align(N)?;
            let b: [u8; N] = self.take(N)?.try_into().expect("N bytes");
            Ok(if self.big_endian() { <$t>::from_be_bytes(b) } else { <$t>::from_le_bytes(b) })
        }
    };
}

impl<'a> Reader<'a> {
    pub fn ros1(buf: &'a [u8]) -> Self {
        Self { buf, pos: 0, max_align: 1, big_endian: false }
    }

    /// Reads the encapsulation header and positions after it.
    pub fn cdr(buf: &'a [u8]) -> WireResult<Self> {
        if buf.len() < 4 {
            return Err(WireError::Header { len: buf.len() });
        }
        let (big_endian, max_align) = match buf[1] {
            0x00 => (true, 8),
            0x01 => (false, 8),
            // XCDR2 plain (final) types align to at most 4 bytes.
            0x06 => (true, 4),
            0x07 => (false, 4),
            kind => return Err(WireError::Encapsulation { kind }),
        };
        Ok(Self { buf: &buf[4..], pos: 0, max_align, big_endian })
    }

    #[inline]
    fn big_endian(&self) -> bool {
        self.big_endian
    }

    /// ROS1 packs its fields; CDR aligns them.
    #[inline]
    fn is_ros1(&self) -> bool {
        self.max_align == 1
    }

    pub fn position(&self) -> usize {
        self.pos
    }

    pub fn remaining(&self) -> usize {
        self.buf.len() - self.pos
    }

    #[inline]
    pub fn align(&mut self, n: usize) -> WireResult<()> {
        // Alignments are powers of two: masks, not divisions (a division per field read).
        let pad = self.pos.wrapping_neg() & (n.min(self.max_align) - 1);
        if pad > 0 {
            self.take(pad)?;
        }
        Ok(())
    }

    #[inline]
    pub fn take(&mut self, n: usize) -> WireResult<&'a [u8]> {
        if self.remaining() < n {
            return Err(WireError::Truncated { len: self.buf.len(), needed: n, at: self.pos });
        }
        let s = &self.buf[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    read_prim!(u8, u8);
    read_prim!(i8, i8);
    read_prim!(u16, u16);
    read_prim!(i16, i16);
    read_prim!(u32, u32);
    read_prim!(i32, i32);
    read_prim!(u64, u64);
    read_prim!(i64, i64);
    read_prim!(f32, f32);
    read_prim!(f64, f64);

    /// The element count of a sequence, checked against the bytes left so a corrupt count cannot
    /// make decoding allocate without bound.
    pub fn seq_len(&mut self, min_elem_size: usize) -> WireResult<usize> {
        let n = self.u32()? as usize;
        self.bound_count(n, min_elem_size)?;
        Ok(n)
    }

    /// Refuses `count` elements of at least `min_elem_size` bytes each when the bytes left cannot
    /// hold them.
    pub fn bound_count(&self, count: usize, min_elem_size: usize) -> WireResult<()> {
        if count.saturating_mul(min_elem_size) > self.remaining() {
            return Err(WireError::SequenceTooLong { count, remaining: self.remaining() });
        }
        Ok(())
    }

    pub fn string(&mut self) -> WireResult<&'a str> {
        let n = self.u32()? as usize;
        let bytes = self.take(n)?;
        // CDR counts and writes the terminating NUL.
        let bytes = if self.is_ros1() { bytes } else { bytes.strip_suffix(&[0]).unwrap_or(bytes) };
        Ok(utf8(bytes)?)
    }

    /// Wide strings: CDR writes a count of 32-bit characters.
    pub fn wstring(&mut self) -> WireResult<String> {
        let n = self.seq_len(4)?;
        let mut s = String::with_capacity(n);
        for _ in 0..n {
            let c = self.u32()?;
            if c == 0 {
                continue;
            }
            s.push(char::from_u32(c).ok_or(WireError::Char { code: c })?);
        }
        Ok(s)
    }

    /// ROS1 `time` (u32 secs, u32 nsecs) or ROS2 `Time` (i32 sec, u32 nanosec), in nanoseconds.
    pub fn time(&mut self) -> WireResult<i64> {
        let ros1 = self.is_ros1();
        Ok(time_nanos(self.u32()?, self.u32()?, ros1))
    }

    /// ROS1 `duration` (i32, i32) or ROS2 `Duration` (i32 sec, u32 nanosec), in nanoseconds.
    pub fn duration(&mut self) -> WireResult<i64> {
        let ros1 = self.is_ros1();
        Ok(duration_nanos(self.u32()?, self.u32()?, ros1))
    }

    /// A message without fields: one dummy octet in CDR, nothing in ROS1.
    pub fn empty_message(&mut self) -> WireResult<()> {
        self.take(self.empty_message_size())?;
        Ok(())
    }

    /// The bytes a message without fields takes: CDR's dummy byte, nothing in ROS1.
    pub fn empty_message_size(&self) -> usize {
        usize::from(!self.is_ros1())
    }

    /// Bytes left after the last field that a CDR writer may add: padding up to the next multiple
    /// of 4 (rmw implementations pad the serialised message so). Anything more means the
    /// definition does not match the data.
    pub fn leftover_beyond_padding(&self) -> usize {
        let left = self.remaining();
        if !self.is_ros1() && left < 4 && self.buf.len() % 4 == 0 {
            0
        } else {
            left
        }
    }

    /// A run of `n` structs made only of primitives laid out as `run` says, as one block, its
    /// stride between structs and byte order: when the wire lays every struct out the same, always
    /// in ROS1, in CDR when the run starts aligned to the widest field and the struct's size is a
    /// multiple of it. None (nothing read) otherwise, or when the block does not fit, so that
    /// reading field by field says where it ends.
    pub fn packed_block(&mut self, run: &RunLayout, n: usize) -> Option<(&'a [u8], usize, bool)> {
        if run.size & (run.widest - 1) != 0 {
            return None;
        }
        let block = self.laid_out(run, n.checked_mul(run.size)?)?;
        Some((block, run.size, self.big_endian()))
    }

    /// Which of a [`RunLayout`]'s three alignments this message's fields follow.
    #[inline]
    pub fn alignment_rule(&self) -> AlignmentRule {
        match self.max_align {
            1 => AlignmentRule::Packed,
            8 => AlignmentRule::UpTo8,
            _ => AlignmentRule::UpTo4,
        }
    }

    /// The bytes of a run of fixed-size fields laid out as `run` says, read at once; None (nothing
    /// read) when the wire lays them out otherwise here (a CDR run that starts off its widest
    /// alignment) or they do not fit, so that reading field by field says where they end.
    #[inline]
    pub fn run(&mut self, run: &RunLayout) -> Option<Wire<'a>> {
        let bytes = self.laid_out(run, run.size)?;
        Some(Wire { bytes, big_endian: self.big_endian(), ros1: self.is_ros1() })
    }

    /// `total` bytes from where `run` starts (its first field's alignment), if the run's
    /// offsets hold there (it starts at a multiple of its widest alignment) and they fit.
    #[inline]
    fn laid_out(&mut self, run: &RunLayout, total: usize) -> Option<&'a [u8]> {
        let start = align_up(self.pos, run.first_align);
        let end = start.checked_add(total)?;
        if start & (run.widest - 1) != 0 || end > self.buf.len() {
            return None;
        }
        self.pos = end;
        Some(&self.buf[start..end])
    }

    /// `n` primitives of `size` bytes each, aligned as one would be, as raw bytes.
    pub fn prim_block(&mut self, n: usize, size: usize) -> WireResult<(&'a [u8], bool)> {
        if n > 0 {
            self.align(size)?;
        }
        let total = n.checked_mul(size).ok_or(WireError::Overflow { count: n, size })?;
        let big = self.big_endian();
        Ok((self.take(total)?, big))
    }
}

/// `pos` rounded up to a multiple of `align`, a power of two (1, 2, 4 or 8).
#[inline]
fn align_up(pos: usize, align: usize) -> usize {
    (pos + align - 1) & !(align - 1)
}

/// How a format aligns a field whose unit (a number's size; 4 for a time's two integers) is `u`:
/// ROS1 not at all, CDR to `u` up to the encapsulation's maximum of 8 or 4.
#[derive(Clone, Copy)]
pub enum AlignmentRule {
    Packed = 0,
    UpTo8 = 1,
    UpTo4 = 2,
}

impl AlignmentRule {
    const ALL: [AlignmentRule; 3] = [Self::Packed, Self::UpTo8, Self::UpTo4];

    fn align(self, unit: usize) -> usize {
        match self {
            Self::Packed => 1,
            Self::UpTo8 => unit.min(8),
            Self::UpTo4 => unit.min(4),
        }
    }
}

/// Where each of a run of fixed-size fields lies, relative to the run's start, under one
/// alignment rule: valid wherever the run starts at a multiple of its widest alignment.
pub struct RunLayout {
    pub offsets: Vec<usize>,
    size: usize,
    first_align: usize,
    widest: usize,
}

impl RunLayout {
    /// The layouts of fields of these (size, alignment unit), under each rule, by
    /// [`AlignmentRule`] index.
    pub fn all(fields: &[(usize, usize)]) -> [RunLayout; 3] {
        AlignmentRule::ALL.map(|rule| {
            let (mut offsets, mut end, mut widest) =
                (Vec::with_capacity(fields.len()), 0usize, 1usize);
            for &(size, unit) in fields {
                assert!(unit.is_power_of_two(), "alignment units are 1, 2, 4 or 8 bytes");
                let a = rule.align(unit);
                end = end.next_multiple_of(a);
                offsets.push(end);
                end += size;
                widest = widest.max(a);
            }
            RunLayout {
                offsets,
                size: end,
                first_align: fields.first().map_or(1, |&(_, unit)| rule.align(unit)),
                widest,
            }
        })
    }
}

/// A run's bytes and how to read the numbers in them.
pub struct Wire<'a> {
    pub bytes: &'a [u8],
    pub big_endian: bool,
    /// ROS1 times count unsigned seconds, ROS2 ones signed; their durations the other way round.
    pub ros1: bool,
}

impl Wire<'_> {
    fn word(&self, at: usize) -> u32 {
        let bytes: [u8; 4] = self.bytes[at..at + 4].try_into().expect("4 bytes");
        if self.big_endian {
            u32::from_be_bytes(bytes)
        } else {
            u32::from_le_bytes(bytes)
        }
    }

    /// The time at `at`, as [`Reader::time`] reads it.
    pub fn time(&self, at: usize) -> i64 {
        time_nanos(self.word(at), self.word(at + 4), self.ros1)
    }

    /// The duration at `at`, as [`Reader::duration`] reads it.
    pub fn duration(&self, at: usize) -> i64 {
        duration_nanos(self.word(at), self.word(at + 4), self.ros1)
    }
}

/// A time's nanoseconds from its two words: ROS1 seconds unsigned, ROS2 seconds signed.
fn time_nanos(sec: u32, nsec: u32, ros1: bool) -> i64 {
    let sec = if ros1 { sec as i64 } else { sec as i32 as i64 };
    sec * 1_000_000_000 + nsec as i64
}

/// A duration's nanoseconds from its two words: signed seconds; ROS1 nanoseconds signed too.
fn duration_nanos(sec: u32, nsec: u32, ros1: bool) -> i64 {
    let nsec = if ros1 { nsec as i32 as i64 } else { nsec as i64 };
    sec as i32 as i64 * 1_000_000_000 + nsec
}

/// A string's bytes as UTF-8. Short ASCII ones (frame ids, model names: most strings in a
/// recording) are checked inline; `from_utf8`'s call and set-up cost more than checking a few
/// bytes (measured: docs/benchmarks.md).
#[inline]
fn utf8(bytes: &[u8]) -> Result<&str, std::str::Utf8Error> {
    if bytes.len() <= 32 && bytes.is_ascii() {
        // SAFETY: ASCII bytes are UTF-8.
        return Ok(unsafe { std::str::from_utf8_unchecked(bytes) });
    }
    std::str::from_utf8(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strings_are_utf8_short_or_long() {
        let long = "taxel ".repeat(10);
        for text in ["", "base_link", "Zürich", "触覚センサ", long.as_str()] {
            let mut b = (text.len() as u32).to_le_bytes().to_vec();
            b.extend_from_slice(text.as_bytes());
            assert_eq!(Reader::ros1(&b).string().unwrap(), text);
        }
        let mut long_bad = vec![b'a'; 39];
        long_bad.push(0x80);
        let bad: [&[u8]; 4] = [b"\xff", b"abc\xc3", b"\xe8\xa7", &long_bad];
        for bad in bad {
            let mut b = (bad.len() as u32).to_le_bytes().to_vec();
            b.extend_from_slice(bad);
            assert!(matches!(Reader::ros1(&b).string(), Err(WireError::Utf8(_))), "{bad:?}");
        }
    }

    #[test]
    fn cdr_aligns_relative_to_the_header_and_strips_nul() {
        // LE header, u8 1, pad 3, u32 len 3 "hi\0", pad 1 to 8?  then f64 at offset 16 (8-aligned).
        let mut b = vec![0, 1, 0, 0, 7, 0, 0, 0, 3, 0, 0, 0, b'h', b'i', 0, 0, 0, 0, 0, 0];
        b.extend_from_slice(&1.5f64.to_le_bytes());
        let mut r = Reader::cdr(&b).unwrap();
        assert_eq!(r.u8().unwrap(), 7);
        assert_eq!(r.string().unwrap(), "hi");
        assert_eq!(r.f64().unwrap(), 1.5);
        assert_eq!(r.remaining(), 0);
    }

    #[test]
    fn big_endian_cdr() {
        let b = [0, 0, 0, 0, 0, 0, 1, 2];
        let mut r = Reader::cdr(&b).unwrap();
        assert_eq!(r.u32().unwrap(), 258);
    }

    #[test]
    fn corrupt_lengths_are_errors_not_allocations() {
        let b = [0xff, 0xff, 0xff, 0x7f];
        assert!(Reader::ros1(&b).seq_len(1).is_err());
        assert!(Reader::ros1(&b).string().is_err());
    }
}
