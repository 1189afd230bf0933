//! Temporary files of fixed-width `f64` records ("spills"), so that the per-sample and
//! per-frame arrays of the whole-recording tools (vicon-align, dynamos-segment) live on disk
//! (in practice in the page cache) instead of in the process: memory stays bounded on a
//! recording of any length (issue 10; the 8-hour run of `bench/memory.sh`).
//!
//! - [`SpillWriter`]: append records in order to a new file in `$TMPDIR` (`width` values of
//!   8 bytes little endian a record, written through a 64 kB buffer); [`SpillWriter::finish`]
//!   gives a [`Spill`].
//! - [`Spill`]: the records for reading: [`Spill::forward`] and [`Spill::backward`] (one pass,
//!   [`BLOCK`] records at a time, each reader with its own file handle), by range
//!   ([`Spill::read`], [`Spill::read_range`]), one value ([`Spill::get`] through a cached
//!   block, [`Spill::value`] alone), and rewriting in place ([`Spill::write`]: the zero-phase filter
//!   writes its backward pass over its forward pass).
//!
//! The file is removed when the `Spill` (or the writer, if never finished) is dropped.
//! Memory: the write buffer (64 kB) while writing; one cached block (`8 · width · BLOCK`
//! bytes) once random access is used, and one block per open reader.

use std::cell::RefCell;
use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

use crate::error::{Error, Result};
use crate::temp::TempFile;

/// Records in a block of the readers and of the cache.
pub const BLOCK: usize = 4096;

/// Bytes buffered by a writer before they go to the file.
const WRITE_BUF: usize = 1 << 16;

fn io_err(tmp: &TempFile, e: &std::io::Error) -> Error {
    Error::io(tmp.path().display().to_string(), e)
}

fn out_of_range(i: usize, n: usize) -> Error {
    Error::data(format!("value index {i} out of range (spill of {n} values)"))
}

fn decode(bytes: &[u8], out: &mut [f64]) {
    for (o, c) in out.iter_mut().zip(bytes.chunks_exact(8)) {
        let mut a = [0u8; 8];
        a.copy_from_slice(c);
        *o = f64::from_le_bytes(a);
    }
}

fn decode_vec(bytes: &[u8], out: &mut Vec<f64>) {
    out.clear();
    out.extend(bytes.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8]))));
}

/// A spill being written.
pub struct SpillWriter {
    tmp: TempFile,
    w: File,
    width: usize,
    n: usize,
    /// Bytes not yet written: `buf[..pos]`.
    buf: Vec<u8>,
    pos: usize,
}

impl SpillWriter {
    /// A new empty spill of records of `width` values (at least 1) in the system's temporary
    /// directory; its file name starts with `prefix` and a counter distinct for every spill
    /// of the process (the rest is the pid and the time).
    pub fn create(prefix: &str, width: usize) -> Result<SpillWriter> {
        static COUNT: AtomicUsize = AtomicUsize::new(0);
        let (tmp, w) = TempFile::create(&format!("{prefix}-{}", COUNT.fetch_add(1, Ordering::Relaxed)))?;
        // Buffered here (`buf`), not twice.
        let w = w.into_inner().map_err(|e| io_err(&tmp, e.error()))?;
        Ok(SpillWriter { tmp, w, width: width.max(1), n: 0, buf: vec![0; WRITE_BUF], pos: 0 })
    }

    /// Append one record: its first `width` values; missing ones are NaN.
    #[inline(always)]
    pub fn push(&mut self, rec: &[f64]) -> Result<()> {
        let bytes = 8 * self.width;
        if self.pos + bytes > self.buf.len() {
            self.flush_buf()?;
            if bytes > self.buf.len() {
                self.buf.resize(bytes, 0);
            }
        }
        let dst = &mut self.buf[self.pos..self.pos + bytes];
        for (k, d) in dst.chunks_exact_mut(8).enumerate() {
            d.copy_from_slice(&rec.get(k).copied().unwrap_or(f64::NAN).to_le_bytes());
        }
        self.pos += bytes;
        self.n += 1;
        Ok(())
    }

    #[cold]
    fn flush_buf(&mut self) -> Result<()> {
        self.w.write_all(&self.buf[..self.pos]).map_err(|e| io_err(&self.tmp, &e))?;
        self.pos = 0;
        Ok(())
    }

    /// Records written so far.
    pub fn len(&self) -> usize {
        self.n
    }

    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The temporary file.
    pub fn path(&self) -> &Path {
        self.tmp.path()
    }

    /// Flush and reopen the file for reading (and rewriting).
    pub fn finish(mut self) -> Result<Spill> {
        self.flush_buf()?;
        self.w.flush().map_err(|e| io_err(&self.tmp, &e))?;
        let SpillWriter { tmp, w, width, n, .. } = self;
        drop(w);
        let f = OpenOptions::new().read(true).write(true).open(tmp.path()).map_err(|e| io_err(&tmp, &e))?;
        Ok(Spill {
            tmp,
            f: RefCell::new(f),
            width,
            n,
            cache: RefCell::new(Cache { start: usize::MAX, v: Vec::new() }),
            scratch: RefCell::new(Vec::new()),
        })
    }
}

struct Cache {
    /// Index of the first cached value (`usize::MAX`: nothing cached).
    start: usize,
    v: Vec<f64>,
}

/// A finished spill: `len()` records of `width()` values.
pub struct Spill {
    tmp: TempFile,
    /// The handle of [`Spill::read`], [`Spill::write`] and the cache.
    f: RefCell<File>,
    width: usize,
    n: usize,
    cache: RefCell<Cache>,
    /// Bytes of a block being read or written (kept to avoid an allocation a block; at most
    /// `8 · width · BLOCK`).
    scratch: RefCell<Vec<u8>>,
}

impl Spill {
    /// Records.
    pub fn len(&self) -> usize {
        self.n
    }

    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Values a record.
    pub fn width(&self) -> usize {
        self.width
    }

    /// The temporary file.
    pub fn path(&self) -> &Path {
        self.tmp.path()
    }

    fn open(&self) -> Result<File> {
        File::open(self.tmp.path()).map_err(|e| io_err(&self.tmp, &e))
    }

    /// Values `v0..v0 + out.len()` of the file (record after record) into `out`, through
    /// the scratch buffer a block at a time (so a long range costs no second copy).
    fn read_values(&self, v0: usize, out: &mut [f64]) -> Result<()> {
        let total = self.n * self.width;
        if v0 + out.len() > total {
            return Err(out_of_range(v0 + out.len(), total));
        }
        let mut bytes = self.scratch.borrow_mut();
        let mut f = self.f.borrow_mut();
        f.seek(SeekFrom::Start(8 * v0 as u64)).map_err(|e| io_err(&self.tmp, &e))?;
        for chunk in out.chunks_mut(BLOCK * self.width) {
            bytes.resize(8 * chunk.len(), 0);
            f.read_exact(&mut bytes).map_err(|e| io_err(&self.tmp, &e))?;
            decode(&bytes, chunk);
        }
        Ok(())
    }

    /// The values from the start of record `lo` into `out` (`out.len()` values: whole records
    /// when it is a multiple of the width). Beyond the end is an error.
    pub fn read(&self, lo: usize, out: &mut [f64]) -> Result<()> {
        self.read_values(lo * self.width, out)
    }

    /// Overwrite the values from the start of record `lo` with `v`. Beyond the end is an error.
    pub fn write(&mut self, lo: usize, v: &[f64]) -> Result<()> {
        let (v0, total) = (lo * self.width, self.n * self.width);
        if v0 + v.len() > total {
            return Err(out_of_range(v0 + v.len(), total));
        }
        self.cache.get_mut().start = usize::MAX;
        let (bytes, f) = (self.scratch.get_mut(), self.f.get_mut());
        f.seek(SeekFrom::Start(8 * v0 as u64)).map_err(|e| io_err(&self.tmp, &e))?;
        for chunk in v.chunks(BLOCK * self.width) {
            bytes.clear();
            bytes.extend(chunk.iter().flat_map(|x| x.to_le_bytes()));
            f.write_all(bytes).map_err(|e| io_err(&self.tmp, &e))?;
        }
        Ok(())
    }

    /// Records `i0..i1` (clamped to the file), flattened. (Through a buffer of the range's
    /// bytes, freed on return: for windows read once.)
    pub fn read_range(&self, i0: usize, i1: usize) -> Result<Vec<f64>> {
        let i1 = i1.min(self.n);
        let mut out = Vec::new();
        if i0 >= i1 {
            return Ok(out);
        }
        let mut bytes = vec![0u8; (i1 - i0) * self.width * 8];
        let mut f = self.f.borrow_mut();
        f.seek(SeekFrom::Start((i0 * self.width * 8) as u64)).map_err(|e| io_err(&self.tmp, &e))?;
        f.read_exact(&mut bytes).map_err(|e| io_err(&self.tmp, &e))?;
        decode_vec(&bytes, &mut out);
        Ok(out)
    }

    /// Value `i` of the file counted record after record (value `k` of record `r` is
    /// `r · width + k`), through the cached block; out of range is an error.
    pub fn get(&self, i: usize) -> Result<f64> {
        let total = self.n * self.width;
        if i >= total {
            return Err(out_of_range(i, total));
        }
        let block = BLOCK * self.width;
        let start = i / block * block;
        if self.cache.borrow().start != start {
            let mut c = self.cache.borrow_mut();
            c.v.resize(block.min(total - start), 0.0);
            c.start = usize::MAX;
            self.read_values(start, &mut c.v)?;
            c.start = start;
        }
        let c = self.cache.borrow();
        c.v.get(i - start).copied().ok_or_else(|| out_of_range(i, total))
    }

    /// Value `k` of record `i` (NaN outside the file), read alone (no cache: for scattered
    /// look-ups such as a binary search; [`Spill::get`] for neighbouring ones).
    pub fn value(&self, i: usize, k: usize) -> Result<f64> {
        if i >= self.n || k >= self.width {
            return Ok(f64::NAN);
        }
        let mut f = self.f.borrow_mut();
        f.seek(SeekFrom::Start(((i * self.width + k) * 8) as u64)).map_err(|e| io_err(&self.tmp, &e))?;
        let mut b = [0u8; 8];
        f.read_exact(&mut b).map_err(|e| io_err(&self.tmp, &e))?;
        Ok(f64::from_le_bytes(b))
    }

    /// Records in order.
    pub fn forward(&self) -> Result<Forward<'_>> {
        Ok(Forward { sp: self, f: self.open()?, next: 0, block: Vec::new(), at: 0, bytes: Vec::new() })
    }

    /// Records from the last to the first.
    pub fn backward(&self) -> Result<Backward<'_>> {
        Ok(Backward { sp: self, f: self.open()?, end: self.n, block: Vec::new(), at: 0, bytes: Vec::new() })
    }

    /// Call `f` on every step `x[i + 1] − x[i]` of the first value of the records (the times
    /// of a spill of samples): a pass of `imutraj_math::median::MedianDt::finish`.
    pub fn each_step(&self, f: &mut dyn FnMut(f64)) -> Result<()> {
        let mut r = self.forward()?;
        let mut prev: Option<f64> = None;
        while let Some(v) = r.next_rec()? {
            if let Some(p) = prev.replace(v[0]) {
                f(v[0] - p);
            }
        }
        Ok(())
    }
}

/// Sequential reader of a [`Spill`]: blocks of [`BLOCK`] records.
pub struct Forward<'a> {
    sp: &'a Spill,
    f: File,
    /// Records not yet loaded are `next..n`.
    next: usize,
    block: Vec<f64>,
    /// Next record of the loaded block.
    at: usize,
    bytes: Vec<u8>,
}

impl Forward<'_> {
    /// The next record, `None` after the last.
    pub fn next_rec(&mut self) -> Result<Option<&[f64]>> {
        let w = self.sp.width;
        if self.at * w >= self.block.len() {
            if self.next >= self.sp.n {
                return Ok(None);
            }
            let end = (self.next + BLOCK).min(self.sp.n);
            self.bytes.resize((end - self.next) * w * 8, 0);
            self.f.read_exact(&mut self.bytes).map_err(|e| io_err(&self.sp.tmp, &e))?;
            decode_vec(&self.bytes, &mut self.block);
            self.next = end;
            self.at = 0;
        }
        self.at += 1;
        Ok(self.block.get((self.at - 1) * w..self.at * w))
    }
}

/// Reader of a [`Spill`] from its end: blocks of [`BLOCK`] records.
pub struct Backward<'a> {
    sp: &'a Spill,
    f: File,
    /// Records not yet loaded are `0..end`.
    end: usize,
    block: Vec<f64>,
    /// Records of the loaded block not yet returned: `0..at`.
    at: usize,
    bytes: Vec<u8>,
}

impl Backward<'_> {
    /// The previous record, `None` before the first.
    pub fn next_rec(&mut self) -> Result<Option<&[f64]>> {
        let w = self.sp.width;
        if self.at == 0 {
            if self.end == 0 {
                return Ok(None);
            }
            let start = self.end.saturating_sub(BLOCK);
            let tmp = &self.sp.tmp;
            self.f.seek(SeekFrom::Start((start * w * 8) as u64)).map_err(|e| io_err(tmp, &e))?;
            self.bytes.resize((self.end - start) * w * 8, 0);
            self.f.read_exact(&mut self.bytes).map_err(|e| io_err(tmp, &e))?;
            decode_vec(&self.bytes, &mut self.block);
            self.at = self.end - start;
            self.end = start;
        }
        self.at -= 1;
        Ok(self.block.get(self.at * w..(self.at + 1) * w))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn filled(width: usize, n: usize, f: impl Fn(usize, usize) -> f64) -> Spill {
        let mut w = SpillWriter::create("imutraj-test-spill", width).unwrap();
        for i in 0..n {
            let rec: Vec<f64> = (0..width).map(|k| f(i, k)).collect();
            w.push(&rec).unwrap();
        }
        assert_eq!(w.len(), n);
        w.finish().unwrap()
    }

    #[test]
    fn records_come_back_forward_backward_and_by_range() {
        let n = 3 * BLOCK + 17;
        let mut w = SpillWriter::create("imutraj-test-spill", 3).unwrap();
        for i in 0..n {
            // A short record is padded with NaN; extra values are dropped.
            if i % 2 == 0 {
                w.push(&[i as f64, -(i as f64)]).unwrap();
            } else {
                w.push(&[i as f64, -(i as f64), f64::NAN, 99.0]).unwrap();
            }
        }
        let s = w.finish().unwrap();
        assert_eq!((s.len(), s.width()), (n, 3));
        let mut f = s.forward().unwrap();
        let mut i = 0;
        while let Some(r) = f.next_rec().unwrap() {
            assert_eq!(r.len(), 3);
            assert_eq!((r[0], r[1]), (i as f64, -(i as f64)));
            assert!(r[2].is_nan());
            i += 1;
        }
        assert_eq!(i, n);
        let mut b = s.backward().unwrap();
        while let Some(r) = b.next_rec().unwrap() {
            i -= 1;
            assert_eq!(r[0], i as f64);
        }
        assert_eq!(i, 0);
        let r = s.read_range(BLOCK - 1, BLOCK + 1).unwrap();
        assert_eq!(r.len(), 6);
        assert_eq!((r[0], r[3]), ((BLOCK - 1) as f64, BLOCK as f64));
        assert!(s.read_range(n - 1, n + 5).unwrap().len() == 3);
        assert!(s.read_range(5, 5).unwrap().is_empty());
        assert_eq!(s.value(5, 1).unwrap(), -5.0);
        assert!(s.value(n, 0).unwrap().is_nan());
        assert!(s.value(0, 3).unwrap().is_nan());
        let mut steps = Vec::new();
        s.each_step(&mut |d| steps.push(d)).unwrap();
        assert_eq!(steps.len(), n - 1);
        assert!(steps.iter().all(|&d| d == 1.0));
    }

    #[test]
    fn random_access_rewrite_and_removal() {
        let n = 3 * BLOCK + 17;
        let x: Vec<f64> = (0..n).map(|i| (i as f64).sin() * 1e3 + 0.1).collect();
        let mut s = filled(1, n, |i, _| x[i]);
        let path = s.path().to_owned();
        assert!(path.exists());
        // Any order, across blocks, bit for bit.
        for i in [0, n - 1, BLOCK, BLOCK - 1, 5, 2 * BLOCK + 3, 1] {
            assert_eq!(s.get(i).unwrap().to_bits(), x[i].to_bits());
        }
        assert!(s.get(n).is_err());
        let mut b = vec![0.0; 10];
        s.read(n - 10, &mut b).unwrap();
        assert_eq!(b, x[n - 10..]);
        assert!(s.read(n - 9, &mut b).is_err());
        // Rewriting in place (the cache does not keep the old values).
        s.write(BLOCK - 1, &[7.0, 8.0]).unwrap();
        assert_eq!((s.get(BLOCK - 1).unwrap(), s.get(BLOCK).unwrap()), (7.0, 8.0));
        assert!(s.write(n - 1, &[1.0, 2.0]).is_err());
        drop(s);
        assert!(!path.exists());
        // A writer dropped before finishing removes its file too.
        let w = SpillWriter::create("imutraj-test-spill", 2).unwrap();
        let path = w.path().to_owned();
        assert!(path.exists());
        drop(w);
        assert!(!path.exists());
    }

    #[test]
    fn wide_records_by_value_index() {
        // Values counted record after record; blocks of BLOCK records of 3 values.
        let n = BLOCK + 5;
        let mut s = filled(3, n, |i, k| (10 * i + k) as f64);
        for i in [0, 1, 2, 3, 3 * BLOCK - 1, 3 * BLOCK, 3 * n - 1] {
            assert_eq!(s.get(i).unwrap(), (10 * (i / 3) + i % 3) as f64, "value {i}");
        }
        assert!(s.get(3 * n).is_err());
        s.write(BLOCK, &[-1.0, -2.0, -3.0, -4.0]).unwrap();
        assert_eq!(s.value(BLOCK, 2).unwrap(), -3.0);
        assert_eq!(s.value(BLOCK + 1, 0).unwrap(), -4.0);
        assert_eq!(s.value(BLOCK + 1, 1).unwrap(), (10 * (BLOCK + 1) + 1) as f64);
        let mut b = vec![0.0; 6];
        s.read(BLOCK - 1, &mut b).unwrap();
        assert_eq!(b[3..], [-1.0, -2.0, -3.0]);
    }

    #[test]
    fn empty_spill() {
        let s = filled(2, 0, |_, _| 0.0);
        assert!(s.is_empty());
        assert!(s.forward().unwrap().next_rec().unwrap().is_none());
        assert!(s.backward().unwrap().next_rec().unwrap().is_none());
        assert!(s.get(0).is_err());
        assert!(s.read_range(0, 10).unwrap().is_empty());
        let mut steps = 0;
        s.each_step(&mut |_| steps += 1).unwrap();
        assert_eq!(steps, 0);
    }
}
