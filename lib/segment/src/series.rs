//! The scalar series the segmentation reads (Ω and `t`): [`Series`], implemented by an
//! in-memory `[f64]`, by a [`Spill`] on disk (the tool's bounded-memory path, issue 10: a
//! recording of any length costs one cached block of 32 kB per series) and by [`Window`]
//! (a sub-range of another series). The same segmentation code runs on either, with the
//! same results.

use imutraj_core::error::{Error, Result};
use imutraj_core::spill::{BLOCK, Spill};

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

/// A spill read as a series of its values, record after record (the segmentation's spills
/// have one value a record).
impl Series for Spill {
    fn len(&self) -> usize {
        Spill::len(self) * self.width()
    }
    fn get(&self, i: usize) -> Result<f64> {
        Spill::get(self, i)
    }
    /// Reads `lo..hi` a block at a time into its own buffer (the cache is left alone, and
    /// `f` may call `get` on the same spill).
    fn scan(&self, lo: usize, hi: usize, f: &mut dyn FnMut(usize, f64)) -> Result<()> {
        let (w, hi) = (self.width(), hi.min(Series::len(self)));
        if w != 1 {
            for i in lo..hi {
                f(i, Spill::get(self, i)?);
            }
            return Ok(());
        }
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

#[cfg(test)]
mod tests {
    use super::*;
    use imutraj_core::spill::SpillWriter;

    #[test]
    fn a_spill_and_a_slice_are_the_same_series() {
        let n = 3 * BLOCK + 17;
        let x: Vec<f64> = (0..n).map(|i| (i as f64).sin() * 1e3 + 0.1).collect();
        let mut w = SpillWriter::create("imutraj-test-series", 1).unwrap();
        for &v in &x {
            w.push(&[v]).unwrap();
        }
        let s = w.finish().unwrap();
        assert_eq!(Series::len(&s), n);
        // Random access in any order, across blocks, bit for bit.
        for i in [0, n - 1, BLOCK, BLOCK - 1, 5, 2 * BLOCK + 3, 1] {
            assert_eq!(Series::get(&s, i).unwrap().to_bits(), x[i].to_bits());
        }
        assert!(Series::get(&s, n).is_err());
        assert!(Series::get(&x[..], n).is_err());
        let (mut a, mut b) = (Vec::new(), Vec::new());
        s.scan(BLOCK - 2, 2 * BLOCK + 5, &mut |i, v| a.push((i, v))).unwrap();
        x[..].scan(BLOCK - 2, 2 * BLOCK + 5, &mut |i, v| b.push((i, v))).unwrap();
        assert_eq!(a.len(), BLOCK + 7);
        assert_eq!(a, b);
        assert!(a.iter().all(|&(i, v)| v == x[i]));
        // `f` may read the same spill while it is scanned.
        let mut c = 0;
        s.scan(n - 10, n + 10, &mut |i, v| c += (Series::get(&s, i - 1).unwrap() != v) as usize).unwrap();
        assert_eq!(c, 10);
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
    }

    #[test]
    fn a_wide_spill_is_the_series_of_its_values() {
        let mut w = SpillWriter::create("imutraj-test-series", 3).unwrap();
        for i in 0..10 {
            w.push(&[i as f64, 10.0 + i as f64, 20.0 + i as f64]).unwrap();
        }
        let s = w.finish().unwrap();
        assert_eq!(Series::len(&s), 30);
        assert_eq!(Series::get(&s, 4).unwrap(), 11.0);
        let mut seen = Vec::new();
        s.scan(28, 40, &mut |i, v| seen.push((i, v))).unwrap();
        assert_eq!(seen, [(28, 19.0), (29, 29.0)]);
    }
}
