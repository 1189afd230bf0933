//! Per-sample series of `f64` kept on disk instead of in memory (bounded memory on long
//! recordings, issue 10).
//!
//! - [`SpillWriter`]: append samples to a temporary file (`f64` little-endian, 8 bytes a
//!   sample, written through a 64 kB buffer); [`SpillWriter::finish`] gives a [`Spill`].
//! - [`Spill`]: the samples for reading (a cached block of [`BLOCK`] samples for random
//!   access, [`Spill::iter`] for one forward pass) and for rewriting in place; the file is
//!   removed when the `Spill` (or the writer, if never finished) is dropped.
//! - [`Series`]: what the segmentation reads Ω and `t` through, implemented by a `Spill`, by
//!   an in-memory `[f64]`, and by [`Window`] (a sub-range of another series).
//!
//! Memory: one block (32 kB) per open spill, whatever its length.

use std::cell::RefCell;
use std::fs::{File, OpenOptions};
use std::io::{BufReader, BufWriter, Read, Seek, SeekFrom, Write};
use std::sync::atomic::{AtomicUsize, Ordering};

use crate::cli::TempFile;
use crate::error::{Error, Result};

/// Samples in a cached block of a [`Spill`].
pub const BLOCK: usize = 4096;

/// Read-only indexed access to a series of samples.
pub trait Series {
    /// Number of samples.
    fn len(&self) -> usize;
    /// Sample `i` (`i < len()`; out of range is an error, never a panic).
    fn get(&self, i: usize) -> Result<f64>;
    /// Call `f(i, x[i])` for every `i` in `lo..hi` (clipped to the length), in order.
    fn scan(&self, lo: usize, hi: usize, f: &mut dyn FnMut(usize, f64)) -> Result<()> {
        for i in lo..hi.min(self.len()) {
            f(i, self.get(i)?);
        }
        Ok(())
    }
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

fn out_of_range(i: usize, n: usize) -> Error {
    Error::data(format!("sample index {i} out of range (series of {n} samples)"))
}

impl Series for [f64] {
    fn len(&self) -> usize {
        <[f64]>::len(self)
    }
    fn get(&self, i: usize) -> Result<f64> {
        <[f64]>::get(self, i).copied().ok_or_else(|| out_of_range(i, self.len()))
    }
    fn scan(&self, lo: usize, hi: usize, f: &mut dyn FnMut(usize, f64)) -> Result<()> {
        let hi = hi.min(self.len());
        for (k, &v) in self.get(lo.min(hi)..hi).into_iter().flatten().enumerate() {
            f(lo + k, v);
        }
        Ok(())
    }
}

/// Samples `lo..lo + len` of another series, re-indexed from 0.
pub struct Window<'a, S: Series + ?Sized> {
    pub inner: &'a S,
    pub lo: usize,
    pub len: usize,
}

impl<S: Series + ?Sized> Series for Window<'_, S> {
    fn len(&self) -> usize {
        self.len
    }
    fn get(&self, i: usize) -> Result<f64> {
        if i >= self.len {
            return Err(out_of_range(i, self.len));
        }
        self.inner.get(self.lo + i)
    }
    fn scan(&self, lo: usize, hi: usize, f: &mut dyn FnMut(usize, f64)) -> Result<()> {
        let hi = hi.min(self.len);
        let base = self.lo;
        self.inner.scan(base + lo.min(hi), base + hi, &mut |i, v| f(i - base, v))
    }
}

/// A distinct name for every spill of the process (the temporary file names add the pid and
/// the time).
fn spill_prefix(name: &str) -> String {
    static COUNT: AtomicUsize = AtomicUsize::new(0);
    format!("{name}-spill{}", COUNT.fetch_add(1, Ordering::Relaxed))
}

/// Appends samples to a temporary file.
pub struct SpillWriter {
    file: TempFile,
    w: BufWriter<File>,
    n: usize,
}

impl SpillWriter {
    /// A new empty spill in the system's temporary directory (`$TMPDIR`), its file name
    /// starting with `name`.
    pub fn new(name: &str) -> Result<SpillWriter> {
        let (file, w) = TempFile::create(&spill_prefix(name))?;
        Ok(SpillWriter { file, w, n: 0 })
    }

    fn io(&self, e: std::io::Error) -> Error {
        Error::io(self.file.path().display().to_string(), &e)
    }

    pub fn push(&mut self, v: f64) -> Result<()> {
        self.w.write_all(&v.to_le_bytes()).map_err(|e| self.io(e))?;
        self.n += 1;
        Ok(())
    }

    /// The temporary file.
    pub fn path(&self) -> &std::path::Path {
        self.file.path()
    }

    /// Samples written so far.
    pub fn len(&self) -> usize {
        self.n
    }

    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Flush and reopen the file for reading (and rewriting).
    pub fn finish(mut self) -> Result<Spill> {
        self.w.flush().map_err(|e| self.io(e))?;
        let SpillWriter { file, w, n } = self;
        drop(w);
        let f = OpenOptions::new()
            .read(true)
            .write(true)
            .open(file.path())
            .map_err(|e| Error::io(file.path().display().to_string(), &e))?;
        Ok(Spill {
            file,
            f: RefCell::new(f),
            n,
            cache: RefCell::new(Cache { start: usize::MAX, v: Vec::new() }),
            scratch: RefCell::new(Vec::new()),
        })
    }
}

struct Cache {
    /// Index of the first cached sample (`usize::MAX`: nothing cached).
    start: usize,
    v: Vec<f64>,
}

/// A finished spill: `n` samples on disk.
pub struct Spill {
    file: TempFile,
    f: RefCell<File>,
    n: usize,
    cache: RefCell<Cache>,
    /// Bytes of the last read or write (kept to avoid an allocation a block).
    scratch: RefCell<Vec<u8>>,
}

impl Spill {
    fn io(&self, e: std::io::Error) -> Error {
        Error::io(self.file.path().display().to_string(), &e)
    }

    /// The temporary file.
    pub fn path(&self) -> &std::path::Path {
        self.file.path()
    }

    /// Read samples `lo..lo + out.len()` into `out`.
    pub fn read(&self, lo: usize, out: &mut [f64]) -> Result<()> {
        if lo + out.len() > self.n {
            return Err(out_of_range(lo + out.len(), self.n));
        }
        let mut bytes = self.scratch.borrow_mut();
        bytes.resize(8 * out.len(), 0);
        let mut f = self.f.borrow_mut();
        f.seek(SeekFrom::Start(8 * lo as u64)).map_err(|e| self.io(e))?;
        f.read_exact(&mut bytes).map_err(|e| self.io(e))?;
        for (o, b) in out.iter_mut().zip(bytes.chunks_exact(8)) {
            let mut a = [0u8; 8];
            a.copy_from_slice(b);
            *o = f64::from_le_bytes(a);
        }
        Ok(())
    }

    /// Overwrite samples `lo..lo + v.len()` with `v`.
    pub fn write(&mut self, lo: usize, v: &[f64]) -> Result<()> {
        if lo + v.len() > self.n {
            return Err(out_of_range(lo + v.len(), self.n));
        }
        self.cache.get_mut().start = usize::MAX;
        let bytes = self.scratch.get_mut();
        bytes.clear();
        bytes.extend(v.iter().flat_map(|x| x.to_le_bytes()));
        let f = self.f.get_mut();
        let r = f.seek(SeekFrom::Start(8 * lo as u64)).and_then(|_| f.write_all(bytes));
        r.map_err(|e| self.io(e))
    }

    /// One forward pass over every sample (its own file handle and 64 kB buffer).
    pub fn iter(&self) -> Result<SpillIter> {
        let name = self.file.path().display().to_string();
        let f = File::open(self.file.path()).map_err(|e| Error::io(name.clone(), &e))?;
        Ok(SpillIter { r: BufReader::with_capacity(1 << 16, f), left: self.n, name })
    }

    /// Load the block holding sample `i` into the cache.
    fn load(&self, i: usize) -> Result<()> {
        let start = i / BLOCK * BLOCK;
        if self.cache.borrow().start == start {
            return Ok(());
        }
        let mut c = self.cache.borrow_mut();
        c.v.resize(BLOCK.min(self.n - start), 0.0);
        c.start = usize::MAX;
        self.read(start, &mut c.v)?;
        c.start = start;
        Ok(())
    }
}

impl Series for Spill {
    fn len(&self) -> usize {
        self.n
    }
    fn get(&self, i: usize) -> Result<f64> {
        if i >= self.n {
            return Err(out_of_range(i, self.n));
        }
        self.load(i)?;
        let c = self.cache.borrow();
        c.v.as_slice().get(i - c.start).copied().ok_or_else(|| out_of_range(i, self.n))
    }
    /// Reads `lo..hi` a block at a time into its own buffer (the cache is left alone, and
    /// `f` may call `get` on the same spill).
    fn scan(&self, lo: usize, hi: usize, f: &mut dyn FnMut(usize, f64)) -> Result<()> {
        let hi = hi.min(self.n);
        let mut buf = vec![0.0; BLOCK.min(hi.saturating_sub(lo))];
        let mut i = lo;
        while i < hi {
            let b = &mut buf[..BLOCK.min(hi - i)];
            self.read(i, b)?;
            for (k, &v) in b.iter().enumerate() {
                f(i + k, v);
            }
            i += b.len();
        }
        Ok(())
    }
}

/// A forward pass over a [`Spill`]: yields every sample in order.
pub struct SpillIter {
    r: BufReader<File>,
    left: usize,
    name: String,
}

impl SpillIter {
    /// Samples not yet read.
    pub fn remaining(&self) -> usize {
        self.left
    }
}

impl Iterator for SpillIter {
    type Item = Result<f64>;
    fn next(&mut self) -> Option<Result<f64>> {
        if self.left == 0 {
            return None;
        }
        self.left -= 1;
        let mut a = [0u8; 8];
        Some(
            self.r
                .read_exact(&mut a)
                .map(|_| f64::from_le_bytes(a))
                .map_err(|e| Error::io(self.name.clone(), &e)),
        )
    }
    fn size_hint(&self) -> (usize, Option<usize>) {
        (self.left, Some(self.left))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn write_read_rewrite_and_remove() {
        let mut w = SpillWriter::new("imutraj-test").unwrap();
        let n = 3 * BLOCK + 17;
        let x: Vec<f64> = (0..n).map(|i| (i as f64).sin() * 1e3 + 0.1).collect();
        for &v in &x {
            w.push(v).unwrap();
        }
        assert_eq!(w.len(), n);
        let mut s = w.finish().unwrap();
        let path = s.file.path().to_owned();
        assert!(path.exists());
        // Random access in any order, across blocks, bit for bit.
        for i in [0, n - 1, BLOCK, BLOCK - 1, 5, 2 * BLOCK + 3, 1] {
            assert_eq!(s.get(i).unwrap().to_bits(), x[i].to_bits());
        }
        assert!(s.get(n).is_err());
        let got: Vec<f64> = s.iter().unwrap().map(|v| v.unwrap()).collect();
        assert_eq!(got, x);
        let mut seen = Vec::new();
        s.scan(BLOCK - 2, 2 * BLOCK + 5, &mut |i, v| seen.push((i, v))).unwrap();
        assert_eq!(seen.len(), BLOCK + 7);
        assert!(seen.iter().all(|&(i, v)| v == x[i]));
        // A window re-indexes; the in-memory series agrees with the spill.
        let win = Window { inner: &s, lo: 10, len: 100 };
        let mem = Window { inner: &x[..], lo: 10, len: 100 };
        assert_eq!(win.get(0).unwrap(), x[10]);
        assert!(win.get(100).is_err());
        let (mut a, mut b) = (Vec::new(), Vec::new());
        win.scan(3, 1000, &mut |i, v| a.push((i, v))).unwrap();
        mem.scan(3, 1000, &mut |i, v| b.push((i, v))).unwrap();
        assert_eq!(a, b);
        assert_eq!(a.len(), 97);
        // Rewriting in place (the cache does not keep the old values).
        s.write(BLOCK - 1, &[7.0, 8.0]).unwrap();
        assert_eq!((s.get(BLOCK - 1).unwrap(), s.get(BLOCK).unwrap()), (7.0, 8.0));
        assert!(s.write(n - 1, &[1.0, 2.0]).is_err());
        drop(s);
        assert!(!path.exists());
    }
}
