//! Temporary binary files of fixed-width `f64` records (little endian), so vicon-align's
//! per-sample and per-frame arrays live on disk (in the page cache) instead of in the
//! process: written once in order, then read forward, backward or by index range. Each
//! file is removed when its [`Spill`] is dropped.

use std::fs::File;
use std::io::{BufWriter, Read, Seek, SeekFrom, Write};

use crate::cli::TempFile;
use crate::error::{Error, Result};

/// Records per block read by the readers (the buffer is `width × 8 × BLOCK` bytes).
const BLOCK: usize = 4096;

/// A spill being written.
pub struct SpillWriter {
    tmp: TempFile,
    w: BufWriter<File>,
    width: usize,
    n: usize,
    buf: Vec<u8>,
}

/// A finished spill: `len()` records of `width()` values.
pub struct Spill {
    tmp: TempFile,
    width: usize,
    n: usize,
}

fn io_err(tmp: &TempFile, e: &std::io::Error) -> Error {
    Error::io(tmp.path().display().to_string(), e)
}

impl SpillWriter {
    pub fn create(prefix: &str, width: usize) -> Result<SpillWriter> {
        let (tmp, w) = TempFile::create(prefix)?;
        Ok(SpillWriter { tmp, w, width: width.max(1), n: 0, buf: Vec::with_capacity(1 << 16) })
    }

    /// Append one record (its first `width` values; missing ones are NaN).
    pub fn push(&mut self, rec: &[f64]) -> Result<()> {
        for &v in rec.iter().take(self.width) {
            self.buf.extend_from_slice(&v.to_le_bytes());
        }
        for _ in rec.len()..self.width {
            self.buf.extend_from_slice(&f64::NAN.to_le_bytes());
        }
        self.n += 1;
        if self.buf.len() >= 1 << 16 {
            self.w.write_all(&self.buf).map_err(|e| io_err(&self.tmp, &e))?;
            self.buf.clear();
        }
        Ok(())
    }

    pub fn len(&self) -> usize {
        self.n
    }

    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    pub fn finish(mut self) -> Result<Spill> {
        self.w.write_all(&self.buf).map_err(|e| io_err(&self.tmp, &e))?;
        self.w.flush().map_err(|e| io_err(&self.tmp, &e))?;
        Ok(Spill { tmp: self.tmp, width: self.width, n: self.n })
    }
}

fn decode(bytes: &[u8], out: &mut Vec<f64>) {
    out.clear();
    out.extend(bytes.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8]))));
}

impl Spill {
    pub fn len(&self) -> usize {
        self.n
    }

    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    pub fn width(&self) -> usize {
        self.width
    }

    fn open(&self) -> Result<File> {
        File::open(self.tmp.path()).map_err(|e| io_err(&self.tmp, &e))
    }

    /// Records `i0..i1` (clamped to the file), flattened.
    pub fn read_range(&self, i0: usize, i1: usize) -> Result<Vec<f64>> {
        let i1 = i1.min(self.n);
        let mut out = Vec::new();
        if i0 >= i1 {
            return Ok(out);
        }
        let mut f = self.open()?;
        f.seek(SeekFrom::Start((i0 * self.width * 8) as u64)).map_err(|e| io_err(&self.tmp, &e))?;
        let mut bytes = vec![0u8; (i1 - i0) * self.width * 8];
        f.read_exact(&mut bytes).map_err(|e| io_err(&self.tmp, &e))?;
        decode(&bytes, &mut out);
        Ok(out)
    }

    /// Value `k` of record `i` (NaN outside the file).
    pub fn value(&self, i: usize, k: usize) -> Result<f64> {
        if i >= self.n || k >= self.width {
            return Ok(f64::NAN);
        }
        let mut f = self.open()?;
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
            decode(&self.bytes, &mut self.block);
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
            decode(&self.bytes, &mut self.block);
            self.at = self.end - start;
            self.end = start;
        }
        self.at -= 1;
        Ok(self.block.get(self.at * w..(self.at + 1) * w))
    }
}

/// `f64` → `u64` with the same order as `f64::total_cmp`.
/// Call `f` on every step `t[i + 1] − t[i]` of the first column of `t` (the times of a
/// spill of samples): a pass of [`crate::median::MedianDt::finish`].
pub fn each_step(t: &Spill, f: &mut dyn FnMut(f64)) -> Result<()> {
    let mut r = t.forward()?;
    let mut prev: Option<f64> = None;
    while let Some(v) = r.next_rec()? {
        if let Some(p) = prev.replace(v[0]) {
            f(v[0] - p);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_come_back_forward_backward_and_by_range() {
        let mut w = SpillWriter::create("vicon-align-test-spill", 3).unwrap();
        let n = 3 * BLOCK + 17;
        for i in 0..n {
            w.push(&[i as f64, -(i as f64), f64::NAN]).unwrap();
        }
        let s = w.finish().unwrap();
        assert_eq!(s.len(), n);
        let mut f = s.forward().unwrap();
        let mut i = 0;
        while let Some(r) = f.next_rec().unwrap() {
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
        assert_eq!(s.value(5, 1).unwrap(), -5.0);
        assert!(s.value(n, 0).unwrap().is_nan());
    }
}
