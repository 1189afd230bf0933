//! The one line splitter of the workspace: [`read_line`] under the record reader
//! ([`crate::stream::Reader`]), under [`Lines`], a second pass over a stream's lines, and
//! under the CSV importers' reader (imutraj-import), so all see the same lines; and [`LineMap`], the input line numbers of records kept.

use std::io::BufRead;

use crate::error::{Error, Result};

/// `BufRead::read_until(b'\n')` of at most `limit` bytes (as through `Read::take`), the
/// newline found with `memchr`'s SIMD search; the number of bytes appended to `buf`.
#[inline]
pub fn read_line<R: BufRead + ?Sized>(
    src: &mut R,
    buf: &mut Vec<u8>,
    limit: usize,
) -> std::io::Result<usize> {
    let mut n = 0;
    while n < limit {
        let avail = match src.fill_buf() {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(e),
        };
        if avail.is_empty() {
            break;
        }
        let window = &avail[..avail.len().min(limit - n)];
        let (take, done) = match memchr::memchr(b'\n', window) {
            Some(k) => (k + 1, true),
            None => (window.len(), false),
        };
        buf.extend_from_slice(&window[..take]);
        src.consume(take);
        n += take;
        if done {
            break;
        }
    }
    Ok(n)
}

/// Lines of a stream read a second time, as [`crate::stream::Reader`] splits them: the
/// newline (and a `\r` before it) removed, blank lines skipped, surrounding whitespace
/// trimmed (what [`crate::stream::Record::write_to`] writes for an unchanged record).
pub struct Lines<R> {
    src: R,
    name: String,
    buf: Vec<u8>,
}

impl<R: BufRead> Lines<R> {
    pub fn new(src: R, name: impl Into<String>) -> Self {
        Lines { src, name: name.into(), buf: Vec::with_capacity(1 << 10) }
    }

    /// The next non-blank line, trimmed; `None` at the end.
    pub fn next_line(&mut self) -> Result<Option<&[u8]>> {
        loop {
            self.buf.clear();
            let n = read_line(&mut self.src, &mut self.buf, usize::MAX)
                .map_err(|e| Error::io(self.name.clone(), &e))?;
            if n == 0 {
                return Ok(None);
            }
            if !self.buf.iter().all(|b| b.is_ascii_whitespace()) {
                return Ok(Some(self.buf.trim_ascii()));
            }
        }
    }
}

/// Input line numbers of a stream's records in a few bytes: a mark `(record, line)` at the
/// first record and after each skipped blank line; record `i` of the last mark `(s, l)` at or
/// before it is on line `l + i − s`.
#[derive(Debug, Clone, Default)]
pub struct LineMap {
    marks: Vec<(usize, usize)>,
}

impl LineMap {
    /// Record `i` (pushed in order, 0, 1, 2, …) is on `line`.
    pub fn push(&mut self, i: usize, line: usize) {
        if self.marks.last().is_none_or(|&(s, l)| l + (i - s) != line) {
            self.marks.push((i, line));
        }
    }

    /// Input line of record `i` (0 when unknown).
    pub fn line_of(&self, i: usize) -> usize {
        let k = self.marks.partition_point(|&(s, _)| s <= i);
        match k.checked_sub(1).and_then(|k| self.marks.get(k)) {
            Some(&(s, l)) => l + (i - s),
            None => 0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_split_across_reads_and_at_the_length_limit() {
        // `read_line` against `Read::take` + `read_until` on every limit, through buffers of
        // 1, 2, 3 and 64 bytes (a line then spans several `fill_buf` calls).
        let text = b"{\"t\":1}\r\n\n  \n{\"t\":2,\"a\":[1,2]}\n{\"t\":3}";
        for cap in [1, 2, 3, 64] {
            for limit in 1..text.len() + 2 {
                let mut a = std::io::BufReader::with_capacity(cap, &text[..]);
                let mut b = &text[..];
                loop {
                    let (mut x, mut y) = (Vec::new(), Vec::new());
                    let n = read_line(&mut a, &mut x, limit).unwrap();
                    let m = std::io::Read::take(&mut b, limit as u64).read_until(b'\n', &mut y).unwrap();
                    assert_eq!((n, &x), (m, &y), "cap {cap} limit {limit}");
                    if n == 0 {
                        break;
                    }
                }
            }
        }
    }
}
