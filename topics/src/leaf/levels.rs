//! Repetition and definition levels: where a leaf's values start for a row, by the lists'
//! offsets, and the levels of a page as Parquet's RLE / bit-packed hybrid (RLE runs only).

/// A list level of the column as written: where each list's items are in the next array.
pub(super) enum Lists<'a> {
    Offsets(&'a [i32]),
    Fixed(usize),
}

impl Lists<'_> {
    /// Where the items of list `i` start in the next array (`i` up to the number of lists: the end).
    fn start(&self, i: usize) -> usize {
        match self {
            Lists::Offsets(o) => o[i] as usize,
            Lists::Fixed(n) => i * n,
        }
    }

    pub(super) fn items(&self, i: usize) -> (usize, usize) {
        (self.start(i), self.start(i + 1))
    }
}

/// Where the leaf values of rows from `row` on start.
pub(super) fn leaf_start(lists: &[Lists], row: usize) -> usize {
    lists.iter().fold(row, |i, l| l.start(i))
}

/// The levels of one page, Parquet's RLE / bit-packed hybrid written as RLE runs only, each run
/// as the lists' offsets give it (a list's first level, then the rest of its items, a run each).
/// Bit-packing short runs (in groups of 8, topped up from the next run) cost much of the ingest's
/// work (measured: docs/benchmarks.md); at two bytes a run, a list of 4 or more items takes no
/// more bytes than at two bits a level, and zstd folds the repeating runs of shorter ones.
pub(super) struct Levels {
    out: Vec<u8>,
    run_value: u8,
    run_len: usize,
}

impl Levels {
    pub(super) fn new() -> Self {
        Self { out: Vec::new(), run_value: 0, run_len: 0 }
    }

    #[inline(always)]
    pub(super) fn push(&mut self, value: u8, count: usize) {
        if count == 0 {
            return;
        }
        if value == self.run_value {
            self.run_len += count;
        } else {
            self.end_run();
            self.run_value = value;
            self.run_len = count;
        }
    }

    fn end_run(&mut self) {
        if self.run_len > 0 {
            varint((self.run_len << 1) as u64, &mut self.out);
            // Levels fit one byte at any bit width up to 8.
            self.out.push(self.run_value);
            self.run_len = 0;
        }
    }

    pub(super) fn len(&self) -> usize {
        self.out.len() + 2
    }

    /// The levels, with their 4-byte length as a v1 data page holds them, appended to `page`;
    /// ready for the next page.
    pub(super) fn finish_into(&mut self, page: &mut Vec<u8>) {
        self.end_run();
        page.extend_from_slice(&(self.out.len() as u32).to_le_bytes());
        page.extend_from_slice(&self.out);
        self.out.clear();
    }
}

pub(super) fn varint(mut v: u64, out: &mut Vec<u8>) {
    while v >= 0x80 {
        out.push(v as u8 | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A scalar reader of Parquet's RLE / bit-packed hybrid at bit width ≤ 8 (RLE runs only, as
    /// written here): the 4-byte length, then per run a ULEB128 header `count << 1` and the value.
    fn decode(page: &[u8]) -> Vec<u8> {
        let len = u32::from_le_bytes(page[..4].try_into().unwrap()) as usize;
        let (mut bytes, mut out) = (&page[4..4 + len], Vec::new());
        while !bytes.is_empty() {
            let (mut header, mut shift) = (0u64, 0);
            loop {
                let b = bytes[0];
                bytes = &bytes[1..];
                header |= u64::from(b & 0x7f) << shift;
                shift += 7;
                if b < 0x80 {
                    break;
                }
            }
            assert_eq!(header & 1, 0, "an RLE run");
            out.extend(std::iter::repeat_n(bytes[0], (header >> 1) as usize));
            bytes = &bytes[1..];
        }
        out
    }

    #[test]
    fn levels_read_back_as_pushed_and_varints_are_uleb128() {
        let mut levels = Levels::new();
        let mut expected = Vec::new();
        for (value, count) in [(1u8, 3usize), (1, 2), (0, 0), (2, 1), (0, 200), (1, 70_000)] {
            levels.push(value, count);
            expected.extend(std::iter::repeat_n(value, count));
        }
        let mut page = vec![0xee];
        levels.finish_into(&mut page);
        assert_eq!(decode(&page[1..]), expected);
        // Ready for the next page, with nothing carried over.
        levels.push(3, 2);
        let mut next = Vec::new();
        levels.finish_into(&mut next);
        assert_eq!(decode(&next), vec![3, 3]);

        for (v, bytes) in [(0u64, vec![0u8]), (127, vec![0x7f]), (300, vec![0xac, 0x02])] {
            let mut out = Vec::new();
            varint(v, &mut out);
            assert_eq!(out, bytes, "{v}");
        }
    }
}
