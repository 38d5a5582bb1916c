//! A column chunk's finished pages, kept as the buffers they were written to, and read back from
//! them by the row group writer.

use bytes::Bytes;
use parquet::errors::ParquetError;
use parquet::file::reader::{ChunkReader, Length};

/// A column chunk's pages, headers and data, in order: what the row group writer copies into the
/// file.
#[derive(Default)]
pub struct ColumnPages {
    pages: Vec<Bytes>,
    pub(super) bytes: u64,
}

impl ColumnPages {
    pub(super) fn push(&mut self, page: Bytes) {
        self.bytes += page.len() as u64;
        self.pages.push(page);
    }

    /// The pages' bytes from `start` on, as one sequence.
    fn from(&self, start: u64) -> impl Iterator<Item = Bytes> + '_ {
        let mut skip = start as usize;
        self.pages.iter().filter_map(move |p| {
            let cut = skip.min(p.len());
            skip -= cut;
            (cut < p.len()).then(|| p.slice(cut..))
        })
    }
}

impl Length for ColumnPages {
    fn len(&self) -> u64 {
        self.bytes
    }
}

impl ChunkReader for ColumnPages {
    type T = PagesRead;

    fn get_read(&self, start: u64) -> Result<PagesRead, ParquetError> {
        Ok(PagesRead {
            rest: self.from(start).collect::<Vec<_>>().into_iter(),
            current: Bytes::new(),
        })
    }

    fn get_bytes(&self, start: u64, length: usize) -> Result<Bytes, ParquetError> {
        let mut out = Vec::with_capacity(length);
        for page in self.from(start) {
            let n = page.len().min(length - out.len());
            out.extend_from_slice(&page[..n]);
            if out.len() == length {
                return Ok(out.into());
            }
        }
        Err(ParquetError::EOF(format!(
            "{length} bytes from {start} in a column chunk of {}",
            self.bytes
        )))
    }
}

pub struct PagesRead {
    rest: std::vec::IntoIter<Bytes>,
    current: Bytes,
}

impl std::io::Read for PagesRead {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        while self.current.is_empty() {
            match self.rest.next() {
                Some(page) => self.current = page,
                None => return Ok(0),
            }
        }
        let n = buf.len().min(self.current.len());
        buf[..n].copy_from_slice(&self.current[..n]);
        self.current = self.current.slice(n..);
        Ok(n)
    }
}
