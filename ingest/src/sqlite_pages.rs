//! The rows of a rowid table read straight from an SQLite database file's b-tree pages (the format
//! of sqlite.org/fileformat2.html, stable since 2004). Read through SQLite, a `.db3` bag's message
//! rows pass one at a time through one cursor on the reading thread, which bounds the ingest at
//! little more than one core however many workers wait (measured: docs/benchmarks.md); read as
//! pages, the reading thread only copies the table's leaf pages into units and the workers take
//! their rows apart in parallel. SQLite still reads the small tables, applies write-ahead logs and
//! checks the schema.

use std::collections::VecDeque;
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::ops::Range;
use std::os::unix::fs::FileExt;
use std::path::Path;

use crate::error::Error;
pub use crate::error::PageError;

const TABLE_LEAF: u8 = 13;
const TABLE_INTERIOR: u8 = 5;
/// SQLite's own bound on a b-tree's depth (`BTCURSOR_MAX_DEPTH`): deeper is damage.
const MAX_DEPTH: u8 = 20;
/// The most pages a database can have.
const MAX_PAGES: u64 = 4_294_967_294;

/// The page size a database header declares (1 meaning 65536), or the field's value.
pub fn page_size(header: &[u8; 100]) -> Result<usize, u16> {
    match u16::from_be_bytes([header[16], header[17]]) {
        1 => Ok(65536),
        n if n >= 512 && n.is_power_of_two() => Ok(n as usize),
        n => Err(n),
    }
}

/// A database file opened for reading its pages from any thread.
#[derive(Debug)]
pub struct PageFile {
    file: File,
    page_size: usize,
    /// The page size less the bytes each page reserves at its end (for extensions such as
    /// checksums): the size the cell layout is computed from.
    usable: usize,
    count: u32,
    /// Whether text values are UTF-8 (the header's text encoding 1; 2 and 3 are UTF-16).
    utf8: bool,
}

impl PageFile {
    pub fn open(path: &Path) -> Result<Self, Error> {
        let file = File::open(path).map_err(|e| Error::io(path, e))?;
        let mut header = [0u8; 100];
        file.read_exact_at(&mut header, 0).map_err(|e| Error::io(path, e))?;
        if !header.starts_with(b"SQLite format 3\0") {
            return Err(Error::WrongMagic {
                path: path.to_owned(),
                format: "an SQLite database",
                magic: "SQLite format 3\\0",
                head: header[..8].to_vec(),
            });
        }
        let page_size =
            page_size(&header).map_err(|found| Error::PageSize { path: path.to_owned(), found })?;
        let usable = page_size - header[20] as usize;
        if usable < 480 {
            return Err(Error::malformed(
                path,
                20,
                "reserved bytes that leave 480 of a page usable",
                header[20].to_string(),
            ));
        }
        let len = file.metadata().map_err(|e| Error::io(path, e))?.len();
        let count = (len / page_size as u64).min(MAX_PAGES) as u32;
        let utf8 =
            !matches!(u32::from_be_bytes(header[56..60].try_into().expect("4 bytes")), 2 | 3);
        Ok(Self { file, page_size, usable, count, utf8 })
    }

    pub fn page_size(&self) -> usize {
        self.page_size
    }

    /// The most payload the file's pages can hold: what all its rows' payloads together cannot
    /// exceed, unless overflow chains are shared or loop.
    pub fn capacity(&self) -> u64 {
        self.count as u64 * self.usable as u64
    }

    /// The file byte page `page` starts at.
    pub fn offset(&self, page: u32) -> u64 {
        (page as u64).saturating_sub(1) * self.page_size as u64
    }

    /// A page number read at byte `at` of page `from`, if the file holds that page.
    fn number(&self, raw: u32, from: u32, at: usize) -> Result<u32, PageError> {
        if raw == 0 || raw > self.count {
            return Err(self.error(
                from,
                at,
                "the number of a page the file holds",
                format!("page {raw} of a file of {} pages", self.count),
            ));
        }
        Ok(raw)
    }

    fn error(
        &self,
        page: u32,
        at: usize,
        expected: &'static str,
        found: impl Into<String>,
    ) -> PageError {
        PageError { page, offset: self.offset(page) + at as u64, expected, found: found.into() }
    }

    fn check_held(&self, first: u32, pages: usize) -> Result<(), PageError> {
        let last = first as u64 + pages as u64 - 1;
        if first == 0 || last > self.count as u64 {
            return Err(self.error(
                first.max(1),
                0,
                "a page the file holds",
                format!("page {last} of a file of {} pages", self.count),
            ));
        }
        Ok(())
    }

    /// Reads `out.len() / page_size` consecutive pages from `first` on, at their place: any
    /// thread may read so at the same time.
    fn read(&self, first: u32, out: &mut [u8]) -> Result<(), PageError> {
        self.check_held(first, out.len() / self.page_size)?;
        self.file
            .read_exact_at(out, self.offset(first))
            .map_err(|e| self.error(first, 0, "a readable page", e.to_string()))
    }

    /// A handle for [`PageFile::append`]: its position is its own (the positional reads leave it
    /// alone).
    pub fn stream(&self) -> std::io::Result<File> {
        self.file.try_clone()
    }

    /// Appends the pages `run` to `out` through `stream`: read into `out`'s spare room by the
    /// standard library, which does not zero it first (zeroing was a third of the reading
    /// thread's time).
    pub fn append(
        &self,
        stream: &mut File,
        run: Range<u32>,
        out: &mut Vec<u8>,
    ) -> Result<(), PageError> {
        self.check_held(run.start, run.len())?;
        let len = run.len() as u64 * self.page_size as u64;
        let failed = |e: std::io::Error| self.error(run.start, 0, "a readable page", e.to_string());
        stream.seek(SeekFrom::Start(self.offset(run.start))).map_err(failed)?;
        let got = stream.take(len).read_to_end(out).map_err(failed)?;
        if got as u64 != len {
            return Err(self.error(run.start, got, "a page the file holds", "the file's end"));
        }
        Ok(())
    }

    fn page(&self, number: u32) -> Result<Vec<u8>, PageError> {
        let mut page = vec![0; self.page_size];
        self.read(number, &mut page)?;
        Ok(page)
    }

    /// A leaf cell at page byte `at`: its rowid and where its payload lies.
    fn cell(&self, page: u32, bytes: &[u8], at: usize) -> Result<Cell, PageError> {
        let end_of_page = || self.error(page, at, "a cell that ends on its page", "the page's end");
        let (size, n) = varint(&bytes[at..self.usable]).ok_or_else(end_of_page)?;
        let (rowid, m) = varint(&bytes[at + n..self.usable]).ok_or_else(end_of_page)?;
        let start = at + n + m;
        if size > self.capacity() {
            return Err(self.error(
                page,
                at,
                "a payload that fits in the file",
                format!("{size} bytes"),
            ));
        }
        let local = self.local_size(size);
        let overflow = local < size as usize;
        let end = start + local + if overflow { 4 } else { 0 };
        if end > self.usable {
            return Err(self.error(
                page,
                at,
                "a cell that ends on its page",
                format!("{size} bytes of payload from page byte {start}"),
            ));
        }
        let next = if overflow {
            self.number(
                u32::from_be_bytes(bytes[end - 4..end].try_into().expect("4 bytes")),
                page,
                end - 4,
            )?
        } else {
            0
        };
        Ok(Cell { rowid: rowid as i64, size, local: start..start + local, next })
    }

    /// The largest payload a table leaf page keeps whole (the file format's rule, section 1.6).
    fn max_local(&self) -> u64 {
        self.usable as u64 - 35
    }

    /// The bytes of a payload of `size` kept on a table leaf page, the rest going to overflow
    /// pages (the file format's rule, section 1.6).
    fn local_size(&self, size: u64) -> usize {
        let u = self.usable as u64;
        let max_local = self.max_local();
        if size <= max_local {
            return size as usize;
        }
        let min_local = (u - 12) * 32 / 255 - 23;
        let k = min_local + (size - min_local) % (u - 4);
        (if k <= max_local { k } else { min_local }) as usize
    }

    /// Appends a payload's overflow part, `size` bytes from page `next` on, to `out`.
    fn overflow(&self, mut next: u32, mut size: usize, out: &mut Vec<u8>) -> Result<(), PageError> {
        let mut page = vec![0; self.page_size];
        let mut pages = 0u32;
        while size > 0 {
            pages += 1;
            if pages > self.count {
                return Err(self.error(
                    next,
                    0,
                    "an overflow chain that ends",
                    "a chain longer than the file",
                ));
            }
            self.read(next, &mut page)?;
            let take = size.min(self.usable - 4);
            out.extend_from_slice(&page[4..4 + take]);
            size -= take;
            if size > 0 {
                next = self.number(
                    u32::from_be_bytes(page[..4].try_into().expect("4 bytes")),
                    next,
                    0,
                )?;
            }
        }
        Ok(())
    }
}

/// A table leaf cell: the payload's size, its part on the page, and the first overflow page
/// holding the rest (0 when none).
struct Cell {
    rowid: i64,
    size: u64,
    local: Range<usize>,
    next: u32,
}

/// An SQLite varint: one to nine bytes, big-endian groups of seven bits, the ninth byte whole.
#[inline]
fn varint(bytes: &[u8]) -> Option<(u64, usize)> {
    match bytes.first() {
        Some(&b) if b < 0x80 => Some((b as u64, 1)),
        _ => long_varint(bytes),
    }
}

fn long_varint(bytes: &[u8]) -> Option<(u64, usize)> {
    let mut value = 0u64;
    for (i, &b) in bytes.iter().enumerate().take(9) {
        if i == 8 {
            return Some(((value << 8) | b as u64, 9));
        }
        value = (value << 7) | (b & 0x7f) as u64;
        if b & 0x80 == 0 {
            return Some((value, i + 1));
        }
    }
    None
}

/// The leaf pages of one table's b-tree in key order, found by reading its interior pages (and,
/// once, the first page at each depth, to learn at which depth the leaves are: all are at one).
pub struct Leaves {
    pages: std::sync::Arc<PageFile>,
    /// Interior pages still to open and their depth, the next one last.
    interior: Vec<(u32, u8)>,
    leaves: VecDeque<u32>,
    leaf_depth: Option<u8>,
    /// Pages the walk has met: a page named twice is a loop or damage, not more rows.
    seen: Vec<u64>,
}

impl Leaves {
    pub fn new(pages: std::sync::Arc<PageFile>, root: u32) -> Self {
        let seen = vec![0; pages.count as usize / 64 + 1];
        Self { pages, interior: vec![(root, 0)], leaves: VecDeque::new(), leaf_depth: None, seen }
    }

    /// The next leaf page, and up to `most - 1` leaves that follow it in the file too (a table
    /// written in key order keeps its leaves in runs, read with one call each).
    pub fn next_run(&mut self, most: usize) -> Result<Option<Range<u32>>, PageError> {
        while self.leaves.is_empty() {
            let Some((page, depth)) = self.interior.pop() else { return Ok(None) };
            self.open(page, depth)?;
        }
        let first = self.leaves.pop_front().expect("a leaf");
        let mut end = first + 1;
        while ((end - first) as usize) < most && self.leaves.front() == Some(&end) {
            self.leaves.pop_front();
            end += 1;
        }
        Ok(Some(first..end))
    }

    /// Gives back the leaves of a run that a unit had no room for: the next run starts with them.
    pub fn put_back(&mut self, run: Range<u32>) {
        for page in run.rev() {
            self.leaves.push_front(page);
        }
    }

    fn meet(&mut self, page: u32, from: u32) -> Result<(), PageError> {
        let (word, bit) = (page as usize / 64, 1u64 << (page % 64));
        if self.seen[word] & bit != 0 {
            return Err(self.pages.error(
                from,
                0,
                "a b-tree whose pages one parent each names",
                format!("page {page} named again (a loop or damage)"),
            ));
        }
        self.seen[word] |= bit;
        Ok(())
    }

    /// Reads an interior page (or a root that is a leaf) at `depth` and queues its children.
    fn open(&mut self, number: u32, depth: u8) -> Result<(), PageError> {
        if depth == 0 {
            self.pages.number(number, number, 0)?;
            self.meet(number, number)?;
        }
        let page = self.pages.page(number)?;
        if depth == 0 && page[0] == TABLE_LEAF {
            self.leaf_depth = Some(0);
            self.leaves.push_back(number);
            return Ok(());
        }
        let children = self.children(number, &page)?;
        // Interior pages are queued only above the leaves' depth, so their children are at most
        // at it.
        let leaf_depth = match self.leaf_depth {
            Some(d) => d,
            None => *self.leaf_depth.insert(self.find_leaf_depth(children[0], depth + 1)?),
        };
        for &child in &children {
            self.meet(child, number)?;
        }
        if depth + 1 == leaf_depth {
            self.leaves.extend(children);
        } else {
            self.interior.extend(children.into_iter().rev().map(|c| (c, depth + 1)));
        }
        Ok(())
    }

    /// The depth of the leaves: that of the first leaf below `page`, which is at `depth`.
    fn find_leaf_depth(&self, mut page: u32, mut depth: u8) -> Result<u8, PageError> {
        loop {
            if depth >= MAX_DEPTH {
                return Err(self.pages.error(
                    page,
                    0,
                    "a b-tree of at most 20 levels",
                    format!("page {page} at level {} (or a loop of first children)", depth + 1),
                ));
            }
            let bytes = self.pages.page(page)?;
            if bytes[0] == TABLE_LEAF {
                return Ok(depth);
            }
            page = self.children(page, &bytes)?[0];
            depth += 1;
        }
    }

    /// An interior page's children in key order (the right-most last), each a page the file
    /// holds.
    fn children(&self, number: u32, page: &[u8]) -> Result<Vec<u32>, PageError> {
        let pages = &self.pages;
        if page[0] != TABLE_INTERIOR {
            return Err(pages.error(
                number,
                0,
                "an interior page of a rowid table (type 5)",
                format!("page type {}", page[0]),
            ));
        }
        let cells = u16::from_be_bytes([page[3], page[4]]) as usize;
        if 12 + 2 * cells > pages.usable {
            return Err(pages.error(
                number,
                3,
                "a cell count that fits the page",
                cells.to_string(),
            ));
        }
        let mut children = Vec::with_capacity(cells + 1);
        for i in 0..cells {
            let pointer = 12 + 2 * i;
            let cell = u16::from_be_bytes([page[pointer], page[pointer + 1]]) as usize;
            if cell + 4 > pages.usable {
                return Err(pages.error(
                    number,
                    pointer,
                    "a cell pointer within the page",
                    cell.to_string(),
                ));
            }
            children.push(pages.number(
                u32::from_be_bytes(page[cell..cell + 4].try_into().expect("4 bytes")),
                number,
                cell,
            )?);
        }
        children.push(pages.number(
            u32::from_be_bytes(page[8..12].try_into().expect("4 bytes")),
            number,
            8,
        )?);
        Ok(children)
    }
}

/// Where a messages row's fields sit in its record: the table's column positions.
#[derive(Clone, Copy, Debug)]
pub struct MessageColumns {
    pub topic: usize,
    pub time: usize,
    pub data: usize,
}

/// One row of a messages table: its topic, time, and where its data lies in the unit.
#[derive(Debug)]
pub struct Row {
    pub topic: i64,
    pub time: i64,
    pub data: Range<usize>,
}

/// The payload bytes of the cells of leaf page `number` that overflow to other pages: what taking
/// its rows apart appends to its unit (their payloads, assembled whole), which the reading
/// thread counts to size units (a cell whose size says it may overflow is parsed whole twice,
/// here and on a worker; the others only their size here). A page that
/// is not a well-formed leaf counts as far as its cells can be found; the rows' reader says what
/// is wrong.
pub fn overflowing_bytes(pages: &PageFile, number: u32, page: &[u8]) -> u64 {
    let mut bytes = 0;
    // Cell by cell as the rows are read: a damaged cell is skipped, the cells after it counted.
    let _ = cells(pages, number, page, |at| {
        // Most payloads stay on their page, which their size alone says: the cell is parsed
        // whole (its rowid, its bounds, its overflow page) only when it may overflow.
        let may_overflow =
            varint(&page[at..pages.usable]).is_some_and(|(size, _)| size > pages.max_local());
        if let Some(cell) = may_overflow
            .then(|| pages.cell(number, page, at).ok())
            .flatten()
            .filter(|c| c.next != 0)
        {
            bytes += cell.size;
        }
        Ok(())
    });
    bytes
}

/// Calls `each` with the page offset of every cell of a table leaf page.
fn cells(
    pages: &PageFile,
    number: u32,
    page: &[u8],
    mut each: impl FnMut(usize) -> Result<(), PageError>,
) -> Result<(), PageError> {
    if page[0] != TABLE_LEAF {
        return Err(pages.error(
            number,
            0,
            "a leaf page of a rowid table (type 13)",
            format!("page type {}", page[0]),
        ));
    }
    let count = u16::from_be_bytes([page[3], page[4]]) as usize;
    if 8 + 2 * count > pages.usable {
        return Err(pages.error(number, 3, "a cell count that fits the page", count.to_string()));
    }
    for i in 0..count {
        let at = u16::from_be_bytes([page[8 + 2 * i], page[9 + 2 * i]]) as usize;
        if at < 8 + 2 * count || at >= pages.usable {
            return Err(pages.error(
                number,
                8 + 2 * i,
                "a cell pointer within the page's cell area",
                at.to_string(),
            ));
        }
        each(at)?;
    }
    Ok(())
}

/// Damage met taking a unit's rows apart: a row (one lost), or a page from the damage on.
#[derive(Debug)]
pub struct Damage {
    pub error: PageError,
    /// The rows it cost, where known.
    pub rows: Option<u64>,
}

/// The rows of `unit`, the leaf pages `numbers` one after another, in key order, and the damage
/// that cost some of them: a row that cannot be read is lost alone, a page whose cells cannot be
/// found from there on. Data on a page is referred to where it lies; a row that overflows to
/// other pages has its whole payload assembled after the pages, its data referred to there.
pub fn rows(
    pages: &PageFile,
    numbers: &[u32],
    unit: &mut Vec<u8>,
    columns: MessageColumns,
) -> (Vec<Row>, Vec<Damage>) {
    let leaf_bytes = unit.len();
    let mut overflowed = Vec::new();
    let (mut rows, mut damage) = (Vec::new(), Vec::new());
    for (i, (page, &number)) in unit.chunks_exact(pages.page_size).zip(numbers).enumerate() {
        let base = i * pages.page_size;
        let mut row = |at: usize| -> Result<Row, PageError> {
            let cell = pages.cell(number, page, at)?;
            // Where the payload starts in the unit as it will be, and the payload.
            let (start, payload) = if cell.next == 0 {
                (base + cell.local.start, &page[cell.local.clone()])
            } else {
                let start = overflowed.len();
                overflowed.extend_from_slice(&page[cell.local.clone()]);
                let chain = pages.overflow(
                    cell.next,
                    cell.size as usize - cell.local.len(),
                    &mut overflowed,
                );
                if let Err(e) = chain {
                    overflowed.truncate(start);
                    return Err(PageError {
                        found: format!(
                            "{} (in the overflow of row {} on leaf page {number})",
                            e.found, cell.rowid
                        ),
                        ..e
                    });
                }
                (leaf_bytes + start, &overflowed[start..])
            };
            let fields = match record(payload, columns, pages.utf8) {
                Ok(fields) => fields,
                Err((expected, found)) => {
                    if cell.next != 0 {
                        overflowed.truncate(start - leaf_bytes);
                    }
                    return Err(pages.error(
                        number,
                        at,
                        expected,
                        format!("{found} (row {})", cell.rowid),
                    ));
                }
            };
            Ok(Row {
                topic: fields.topic,
                time: fields.time,
                data: start + fields.data.start..start + fields.data.end,
            })
        };
        let found = cells(pages, number, page, |at| {
            match row(at) {
                Ok(r) => rows.push(r),
                Err(error) => damage.push(Damage { error, rows: Some(1) }),
            }
            Ok(())
        });
        if let Err(error) = found {
            damage.push(Damage { error, rows: None });
        }
    }
    unit.extend_from_slice(&overflowed);
    (rows, damage)
}

struct Fields {
    topic: i64,
    time: i64,
    data: Range<usize>,
}

/// A record's topic, time and data (section 2.1 of the format: a header of serial types, then
/// the values one after another).
fn record(
    payload: &[u8],
    columns: MessageColumns,
    utf8: bool,
) -> Result<Fields, (&'static str, String)> {
    let cut = || ("a record as long as its header says", format!("{} bytes", payload.len()));
    let (header_len, mut at) = varint(payload).ok_or_else(cut)?;
    let header_len = usize::try_from(header_len).map_err(|_| cut())?;
    if header_len > payload.len() {
        return Err(cut());
    }
    let mut body = header_len;
    let (mut topic, mut time, mut data) = (None, None, None);
    let mut column = 0;
    while at < header_len {
        let (serial, n) = varint(&payload[at..header_len]).ok_or_else(cut)?;
        at += n;
        let len = match serial {
            0 | 8 | 9 => 0,
            1..=4 => serial as usize,
            5 => 6,
            6 | 7 => 8,
            10 | 11 => {
                return Err(("a serial type of the file format", format!("reserved type {serial}")))
            }
            _ => ((serial - 12) / 2) as usize,
        };
        let value = body..body.checked_add(len).filter(|&e| e <= payload.len()).ok_or_else(cut)?;
        if column == columns.topic || column == columns.time {
            let int = integer(serial, &payload[value.clone()]).ok_or_else(|| {
                ("an integer topic_id and timestamp", format!("serial type {serial}"))
            })?;
            if column == columns.topic {
                topic = Some(int)
            } else {
                time = Some(int)
            }
        } else if column == columns.data {
            // Text is taken as its bytes where they are UTF-8, as a blob holding them would be.
            if serial < 12 || (serial % 2 == 1 && !utf8) {
                return Err((
                    "message data as a blob (or UTF-8 text)",
                    format!(
                        "serial type {serial} in a database of {} text",
                        if utf8 { "UTF-8" } else { "UTF-16" }
                    ),
                ));
            }
            data = Some(value.clone());
        }
        body = value.end;
        column += 1;
    }
    match (topic, time, data) {
        (Some(topic), Some(time), Some(data)) => Ok(Fields { topic, time, data }),
        _ => Err((
            "a topic_id, timestamp and data in every row",
            format!("a record of {column} columns"),
        )),
    }
}

fn integer(serial: u64, bytes: &[u8]) -> Option<i64> {
    match serial {
        8 => Some(0),
        9 => Some(1),
        1..=6 => {
            let mut wide = [if bytes[0] & 0x80 != 0 { 0xff } else { 0 }; 8];
            wide[8 - bytes.len()..].copy_from_slice(bytes);
            Some(i64::from_be_bytes(wide))
        }
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rusqlite::types::ValueRef;
    use std::path::PathBuf;
    use std::sync::Arc;

    type Rows = Vec<(i64, i64, Vec<u8>)>;

    /// The rows as SQLite reads them.
    fn sqlite_rows(path: &Path) -> Rows {
        let conn = rusqlite::Connection::open(path).unwrap();
        let mut st =
            conn.prepare("SELECT topic_id, timestamp, data FROM messages ORDER BY id").unwrap();
        let rows = st.query_map([], |r| {
            let data = match r.get_ref(2)? {
                ValueRef::Blob(b) | ValueRef::Text(b) => b.to_vec(),
                other => panic!("data {other:?}"),
            };
            Ok((r.get(0)?, r.get(1)?, data))
        });
        rows.unwrap().map(Result::unwrap).collect()
    }

    /// The rows as this module reads them, in units of `per_unit` runs of at most `run` pages;
    /// checks that a unit grows by no more than its overflowing bytes.
    fn page_rows(path: &Path, run: usize, per_unit: usize) -> Result<Rows, PageError> {
        let (rows, damage) = read_units(path, run, per_unit)?;
        damage.into_iter().next().map_or(Ok(rows), |d| Err(d.error))
    }

    /// The rows read as [`page_rows`] reads them, and the damage that cost some.
    fn read_units(
        path: &Path,
        run: usize,
        per_unit: usize,
    ) -> Result<(Rows, Vec<Damage>), PageError> {
        let conn = rusqlite::Connection::open(path).unwrap();
        let root: u32 = conn
            .query_row("SELECT rootpage FROM sqlite_master WHERE name = 'messages'", [], |r| {
                r.get(0)
            })
            .unwrap();
        let names: Vec<String> = conn
            .prepare("SELECT name FROM pragma_table_info('messages') ORDER BY cid")
            .unwrap()
            .query_map([], |r| r.get(0))
            .unwrap()
            .map(Result::unwrap)
            .collect();
        let column = |n: &str| names.iter().position(|c| c == n).unwrap();
        let columns = MessageColumns {
            topic: column("topic_id"),
            time: column("timestamp"),
            data: column("data"),
        };
        let pages = Arc::new(PageFile::open(path).unwrap());
        let (mut stream, mut leaves, mut out, mut lost) =
            (pages.stream().unwrap(), Leaves::new(pages.clone(), root), Vec::new(), Vec::new());
        let mut done = false;
        while !done {
            let (mut unit, mut numbers, mut overflowing) = (Vec::new(), Vec::new(), 0);
            for _ in 0..per_unit {
                let Some(r) = leaves.next_run(run)? else {
                    done = true;
                    break;
                };
                assert!(r.len() <= run);
                let at = unit.len();
                pages.append(&mut stream, r.clone(), &mut unit)?;
                overflowing += r
                    .clone()
                    .zip(unit[at..].chunks_exact(pages.page_size()))
                    .map(|(n, page)| overflowing_bytes(&pages, n, page))
                    .sum::<u64>();
                numbers.extend(r);
            }
            let leaf_bytes = unit.len();
            let (rows, damage) = rows(&pages, &numbers, &mut unit, columns);
            assert!((unit.len() - leaf_bytes) as u64 <= overflowing);
            out.extend(rows.into_iter().map(|r| (r.topic, r.time, unit[r.data].to_vec())));
            lost.extend(damage);
        }
        Ok((out, lost))
    }

    /// A messages table SQLite writes with `pragmas`, its columns in the order `columns`:
    /// sizes from empty to several overflow pages, integers of every serial type, text data,
    /// rows deleted and inserted again (leaves out of file order, free pages reused).
    fn database(dir: &Path, name: &str, pragmas: &str, columns: &str, rows: usize) -> PathBuf {
        let path = dir.join(name);
        let mut conn = rusqlite::Connection::open(&path).unwrap();
        conn.execute_batch(&format!("{pragmas}; CREATE TABLE messages({columns});")).unwrap();
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let ints = [
            0i64,
            1,
            -1,
            127,
            -128,
            300,
            40_000,
            -8_388_608,
            2_000_000_000,
            1 << 40,
            -(1 << 47),
            i64::MAX,
            i64::MIN,
        ];
        let sizes = [0usize, 1, 200, 470, 480, 1000, 4000, 4100, 9000, 70_000, 300_000];
        let mut insert = |conn: &mut rusqlite::Connection, n: usize| {
            let tx = conn.transaction().unwrap();
            for i in 0..n {
                let r = next();
                let size =
                    if i % 50 == 0 { sizes[r as usize % sizes.len()] } else { (r % 700) as usize };
                let data: Vec<u8> = (0..size).map(|k| (k as u64 ^ r) as u8).collect();
                let (topic, time) = (ints[i % ints.len()], ints[(r >> 8) as usize % ints.len()]);
                if i % 97 == 0 {
                    let text: String = data.iter().map(|b| char::from(b'a' + b % 26)).collect();
                    tx.execute(
                        "INSERT INTO messages (topic_id, timestamp, data) VALUES (?1, ?2, ?3)",
                        rusqlite::params![topic, time, text],
                    )
                    .unwrap();
                } else {
                    tx.execute(
                        "INSERT INTO messages (topic_id, timestamp, data) VALUES (?1, ?2, ?3)",
                        rusqlite::params![topic, time, data],
                    )
                    .unwrap();
                }
            }
            tx.commit().unwrap();
        };
        insert(&mut conn, rows);
        conn.execute("DELETE FROM messages WHERE id % 7 = 3 OR (id > 100 AND id < 400)", [])
            .unwrap();
        insert(&mut conn, rows / 3);
        // Rowids of nine-byte varints, and below the others.
        for id in [-1, i64::MIN, i64::MAX] {
            conn.execute(
                "INSERT INTO messages (id, topic_id, timestamp, data) VALUES (?1, 7, ?1, x'0102')",
                [id],
            )
            .unwrap();
        }
        path
    }

    /// Rewrites a database with `n` bytes reserved at the end of every page (as checksum
    /// extensions do), through SQLite's own file control and VACUUM.
    fn reserve_bytes(path: &Path, n: i32) {
        let conn = rusqlite::Connection::open(path).unwrap();
        let mut n = n;
        // SAFETY: an open connection's handle, a NUL-terminated schema name, and the int this
        // opcode reads and writes.
        let rc = unsafe {
            rusqlite::ffi::sqlite3_file_control(
                conn.handle(),
                c"main".as_ptr(),
                rusqlite::ffi::SQLITE_FCNTL_RESERVE_BYTES,
                (&mut n as *mut i32).cast(),
            )
        };
        assert_eq!(rc, 0);
        conn.execute_batch("VACUUM").unwrap();
    }

    const ROSBAG2: &str = "id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, timestamp INTEGER NOT NULL, data BLOB NOT NULL";

    #[test]
    fn rows_read_from_pages_are_the_rows_sqlite_reads() {
        let dir = tempfile::tempdir().unwrap();
        let reserved =
            database(dir.path(), "reserved.db3", "PRAGMA page_size = 1024", ROSBAG2, 3000);
        reserve_bytes(&reserved, 40);
        assert_eq!(std::fs::read(&reserved).unwrap()[20], 40, "SQLite reserved the bytes");
        let empty = dir.path().join("empty.db3");
        rusqlite::Connection::open(&empty)
            .unwrap()
            .execute_batch(&format!("CREATE TABLE messages({ROSBAG2})"))
            .unwrap();
        let cases = [
            database(dir.path(), "small_pages.db3", "PRAGMA page_size = 512", ROSBAG2, 6000),
            database(dir.path(), "default.db3", "", ROSBAG2, 6000),
            database(dir.path(), "large_pages.db3", "PRAGMA page_size = 65536", ROSBAG2, 3000),
            database(
                dir.path(),
                "pointer_maps.db3",
                "PRAGMA page_size = 1024; PRAGMA auto_vacuum = FULL",
                ROSBAG2,
                3000,
            ),
            database(
                dir.path(),
                "other_order.db3",
                "",
                "data BLOB, timestamp INTEGER, id INTEGER PRIMARY KEY, topic_id INTEGER",
                3000,
            ),
            database(dir.path(), "leaf_root.db3", "", ROSBAG2, 2),
            reserved,
            empty,
        ];
        for db in &cases {
            let expected = sqlite_rows(db);
            for (run, per_unit) in [(1, 1), (3, 2), (1000, 4)] {
                let got = page_rows(db, run, per_unit).unwrap();
                assert!(
                    got == expected,
                    "{}: runs of {run} pages, {per_unit} a unit: {} rows, SQLite {}",
                    db.display(),
                    got.len(),
                    expected.len()
                );
            }
        }
        let utf16 = database(dir.path(), "utf16.db3", "PRAGMA encoding = 'UTF-16le'", ROSBAG2, 300);
        let err = page_rows(&utf16, 1000, 1).unwrap_err();
        assert!(
            err.to_string().contains("serial type") && err.to_string().contains("UTF-16 text"),
            "{err}"
        );
    }

    #[test]
    fn damage_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let db = database(dir.path(), "d.db3", "PRAGMA page_size = 512", ROSBAG2, 3000);
        let good = std::fs::read(&db).unwrap();
        let pages = Arc::new(PageFile::open(&db).unwrap());
        let conn = rusqlite::Connection::open(&db).unwrap();
        let root: u32 = conn
            .query_row("SELECT rootpage FROM sqlite_master WHERE name = 'messages'", [], |r| {
                r.get(0)
            })
            .unwrap();
        drop(conn);
        let leaf = Leaves::new(pages.clone(), root).next_run(1).unwrap().unwrap().start;
        let damaged = |change: &dyn Fn(&mut Vec<u8>)| {
            let mut bytes = good.clone();
            change(&mut bytes);
            std::fs::write(&db, &bytes).unwrap();
            page_rows(&db, 1, 1).unwrap_err()
        };
        let (leaf_at, root_at) = (pages.offset(leaf) as usize, pages.offset(root) as usize);
        let err = damaged(&|b| b[leaf_at + 8..leaf_at + 10].copy_from_slice(&600u16.to_be_bytes()));
        assert_eq!((err.page, err.offset), (leaf, leaf_at as u64 + 8), "{err}");
        assert!(
            err.to_string().contains("a cell pointer within the page's cell area, found 600"),
            "{err}"
        );
        // A payload size of nine 0xff bytes.
        let first_cell = u16::from_be_bytes([good[leaf_at + 8], good[leaf_at + 9]]) as usize;
        let err = damaged(&|b| b[leaf_at + first_cell..leaf_at + first_cell + 9].fill(0xff));
        assert!(err.to_string().contains("a payload that fits in the file"), "{err}");
        // A row's overflow chain cut after its first page: the error names the row.
        let (mut walk, mut chain) = (Leaves::new(pages.clone(), root), None);
        while chain.is_none() {
            let page_number = walk.next_run(1).unwrap().unwrap().start;
            let page = pages.page(page_number).unwrap();
            let _ = cells(&pages, page_number, &page, |at| {
                let cell = pages.cell(page_number, &page, at)?;
                if cell.next != 0 && cell.size as usize - cell.local.len() > pages.usable - 4 {
                    chain.get_or_insert((cell.next, cell.rowid));
                }
                Ok(())
            });
        }
        let (first_overflow, rowid) = chain.unwrap();
        let overflow_at = pages.offset(first_overflow) as usize;
        let err = damaged(&|b| b[overflow_at..overflow_at + 4].fill(0));
        assert!(
            err.to_string().contains(&format!(
                "found page 0 of a file of {} pages (in the overflow of row {rowid} on leaf page",
                pages.count
            )),
            "{err}"
        );
        // The root's right-most child is the root itself: a loop, found before a row is read twice.
        let err = damaged(&|b| b[root_at + 8..root_at + 12].copy_from_slice(&root.to_be_bytes()));
        assert!(err.to_string().contains(&format!("page {root} named again")), "{err}");
        // A child that is page 0, past the file's end, or the largest number.
        let child_cell = u16::from_be_bytes([good[root_at + 12], good[root_at + 13]]) as usize;
        for bad in [0, pages.count + 1, u32::MAX] {
            let err = damaged(&|b| {
                b[root_at + child_cell..root_at + child_cell + 4]
                    .copy_from_slice(&bad.to_be_bytes())
            });
            assert!(
                err.to_string().contains(&format!(
                    "the number of a page the file holds, found page {bad} of a file of"
                )),
                "{err}"
            );
            // A root page the schema names outside the file.
            let err = Leaves::new(pages.clone(), bad).next_run(1).unwrap_err();
            assert!(err.to_string().contains(&format!("found page {bad} of a file of")), "{err}");
        }
    }

    /// A row whose record is damaged is lost alone: the rows beside it, overflowing ones among
    /// them, are read as SQLite reads them.
    #[test]
    fn a_damaged_row_is_lost_alone() {
        let dir = tempfile::tempdir().unwrap();
        let db = database(dir.path(), "row.db3", "PRAGMA page_size = 512", ROSBAG2, 1500);
        let conn = rusqlite::Connection::open(&db).unwrap();
        let root: u32 = conn
            .query_row("SELECT rootpage FROM sqlite_master WHERE name = 'messages'", [], |r| {
                r.get(0)
            })
            .unwrap();
        let ids: Vec<i64> = conn
            .prepare("SELECT id FROM messages ORDER BY id")
            .unwrap()
            .query_map([], |r| r.get(0))
            .unwrap()
            .map(Result::unwrap)
            .collect();
        drop(conn);
        let expected = sqlite_rows(&db);
        let pages = Arc::new(PageFile::open(&db).unwrap());
        // A row kept whole on its leaf, in the middle of the table.
        let mut walk = Leaves::new(pages.clone(), root);
        let leaves: Vec<u32> =
            std::iter::from_fn(|| walk.next_run(1).unwrap()).map(|r| r.start).collect();
        let (leaf, cell) = leaves[leaves.len() / 2..]
            .iter()
            .find_map(|&leaf| {
                let page = pages.page(leaf).unwrap();
                let at = u16::from_be_bytes([page[8], page[9]]) as usize;
                let cell = pages.cell(leaf, &page, at).unwrap();
                (cell.next == 0).then_some((leaf, (at, cell)))
            })
            .unwrap();
        let (at, cell) = cell;
        let mut bytes = std::fs::read(&db).unwrap();
        // The record's first serial type (the id's NULL) made the reserved 10.
        bytes[pages.offset(leaf) as usize + cell.local.start + 1] = 10;
        std::fs::write(&db, &bytes).unwrap();
        let (got, lost) = read_units(&db, 1000, 8).unwrap();
        assert_eq!(lost.len(), 1);
        assert_eq!(
            (lost[0].error.page, lost[0].error.offset, lost[0].rows),
            (leaf, pages.offset(leaf) + at as u64, Some(1))
        );
        let gone = ids.iter().position(|&id| id == cell.rowid).unwrap();
        let mut kept = expected;
        kept.remove(gone);
        assert!(got == kept, "{} rows, {} expected", got.len(), kept.len());
        assert!(
            kept.iter().any(|(_, _, data)| data.len() > 5000),
            "overflowing rows are among them"
        );
    }

    /// Damage anywhere in the table's pages is an error or other rows, never a panic.
    #[test]
    fn random_damage_never_panics() {
        let dir = tempfile::tempdir().unwrap();
        let db = database(dir.path(), "r.db3", "PRAGMA page_size = 512", ROSBAG2, 1500);
        let good = std::fs::read(&db).unwrap();
        let mut state = 0x2545_F491_4F6C_DD1Du64;
        for _ in 0..300 {
            let mut bytes = good.clone();
            for _ in 0..6 {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                let at = 512 + (state >> 20) as usize % (bytes.len() - 512);
                bytes[at] = (state >> 8) as u8;
            }
            std::fs::write(&db, &bytes).unwrap();
            let _ = page_rows(&db, 7, 2);
        }
    }
}
