//! The medians of every stage, each with its stated convention, so that no stage grows a
//! copy of its own:
//! - [`upper`] / [`step`]: the element of rank ⌊n/2⌋ in `f64::total_cmp` order (the upper
//!   median for an even count) — the sampling interval of a clock (vicon-align,
//!   dynamos-segment's sampling rate, slide-segment's grid, score's segment comparison,
//!   the simulator's mocap frames); [`MedianDt`] is the same in bounded memory.
//! - [`matlab`] / [`matlab_counts`]: MATLAB's `median` (the mean of the two middle values
//!   for an even count) — where the thesis's code relies on it (DynAMoS movement durations,
//!   the task split, the slide template's levels).
//!
//! The two are kept apart on purpose: the interval of a clock must be one of its intervals
//! (bit for bit), a duration threshold follows the published MATLAB.
//!
//! [`MedianDt`], the streaming one: a radix select on the order-preserving bits of each
//! interval, 16 bits per pass, with an exact table for the few distinct intervals of
//! fixed-decimal timestamps. vicon-align (IMU and mocap clocks) and dynamos-segment
//! (sampling rate) use it on their spills.

use imutraj_core::error::Result;

/// The element of rank ⌊n/2⌋ (0-based) of `v` in `f64::total_cmp` order: the middle one
/// for an odd count, the upper of the two middle ones for an even count; `None` when empty.
/// `v` is reordered.
pub fn upper(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let mid = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(mid, f64::total_cmp);
    Some(*m)
}

/// The [`upper`] median of the steps `t[i + 1] − t[i]` (s when `t` is in s); `None` with
/// fewer than two samples.
pub fn step(t: &[f64]) -> Option<f64> {
    upper(&mut t.windows(2).map(|w| w[1] - w[0]).collect::<Vec<f64>>())
}

/// MATLAB's `median` of `v`: sorted by `f64::total_cmp`, the middle element for an odd
/// count, the mean of the two middle ones for an even count; `None` when empty. `v` is
/// reordered.
pub fn matlab(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    Some(if v.len() % 2 == 1 { v[m] } else { 0.5 * (v[m - 1] + v[m]) })
}

/// MATLAB's `median` of counts (durations in samples) already sorted ascending: the middle
/// one, or the mean of the two middle ones (summed as integers, exact); `None` when empty.
pub fn matlab_sorted_counts(d: &[usize]) -> Option<f64> {
    let n = d.len();
    match n {
        0 => None,
        _ if n % 2 == 1 => Some(d[n / 2] as f64),
        _ => Some((d[n / 2 - 1] + d[n / 2]) as f64 / 2.0),
    }
}

/// [`matlab_sorted_counts`] of counts in any order (`d` is sorted).
pub fn matlab_counts(d: &mut [usize]) -> Option<f64> {
    d.sort_unstable();
    matlab_sorted_counts(d)
}

fn key(x: f64) -> u64 {
    let b = x.to_bits();
    if b >> 63 == 1 { !b } else { b | (1 << 63) }
}

fn unkey(k: u64) -> f64 {
    f64::from_bits(if k >> 63 == 1 { k & !(1 << 63) } else { !k })
}

/// Exact median of a stream of sample intervals (the element of rank ⌊n/2⌋ in ascending
/// order, as [`upper`]): the first 16-bit digit is counted while the stream is read
/// ([`MedianDt::push`]), the other three in further passes over the intervals
/// ([`MedianDt::finish`]). Memory: one table of 2¹⁶ counts.
///
/// Timestamps written with a fixed number of decimals give only a handful of distinct
/// intervals: up to [`DISTINCT`] of them are also counted exactly in a small hash table, and
/// then the median comes from that table without further passes.
pub struct MedianDt {
    counts: Vec<u64>,
    n: usize,
    /// Open addressing: `(key, count)`, count 0 = empty; `None` once more than
    /// [`DISTINCT`] distinct intervals were seen.
    table: Option<Vec<(u64, u64)>>,
    distinct: usize,
}

/// Most distinct intervals counted exactly (the table has twice as many slots).
pub const DISTINCT: usize = 1024;

impl Default for MedianDt {
    fn default() -> Self {
        MedianDt { counts: vec![0; 1 << 16], n: 0, table: Some(vec![(0, 0); 2 * DISTINCT]), distinct: 0 }
    }
}

impl MedianDt {
    pub fn push(&mut self, dt: f64) {
        let k = key(dt);
        self.counts[(k >> 48) as usize] += 1;
        self.n += 1;
        let mut full = false;
        if let Some(tab) = &mut self.table {
            let mask = tab.len() - 1;
            let mut i = (k.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 40) as usize & mask;
            loop {
                let slot = &mut tab[i];
                if slot.1 == 0 {
                    if self.distinct == DISTINCT {
                        full = true;
                    } else {
                        *slot = (k, 1);
                        self.distinct += 1;
                    }
                    break;
                }
                if slot.0 == k {
                    slot.1 += 1;
                    break;
                }
                i = (i + 1) & mask;
            }
        }
        if full {
            self.table = None;
        }
    }

    /// The median, `None` without intervals. `pass(f)` must call `f` on every interval
    /// again, in any order (it is called three times).
    pub fn finish(mut self, mut pass: impl FnMut(&mut dyn FnMut(f64)) -> Result<()>) -> Result<Option<f64>> {
        if self.n == 0 {
            return Ok(None);
        }
        let mut rank = (self.n / 2) as u64;
        if let Some(tab) = &self.table {
            let mut v: Vec<(u64, u64)> = tab.iter().copied().filter(|e| e.1 > 0).collect();
            v.sort_unstable();
            for (k, c) in v {
                if rank < c {
                    return Ok(Some(unkey(k)));
                }
                rank -= c;
            }
        }
        let mut prefix = 0u64;
        for digit in 0..4u32 {
            if digit > 0 {
                self.counts.iter_mut().for_each(|c| *c = 0);
                let shift = 64 - 16 * digit; // bits of the known prefix
                let low = shift - 16;
                let counts = &mut self.counts;
                pass(&mut |dt| {
                    let k = key(dt);
                    if k >> shift == prefix {
                        counts[((k >> low) & 0xffff) as usize] += 1;
                    }
                })?;
            }
            let mut d = 0usize;
            while d < (1 << 16) - 1 && rank >= self.counts[d] {
                rank -= self.counts[d];
                d += 1;
            }
            prefix = (prefix << 16) | d as u64;
        }
        Ok(Some(unkey(prefix)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_two_conventions() {
        assert_eq!(upper(&mut [3.0, 1.0, 2.0, 4.0]), Some(3.0));
        assert_eq!(matlab(&mut [3.0, 1.0, 2.0, 4.0]), Some(2.5));
        assert_eq!(matlab(&mut [3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(upper(&mut []), None);
        assert_eq!(matlab_counts(&mut [4, 1, 3, 2]), Some(2.5));
        assert_eq!(matlab_counts(&mut []), None);
        assert_eq!(step(&[0.0, 0.01, 0.02, 0.05]), Some(0.01));
        assert_eq!(step(&[0.0]), None);
    }

    #[test]
    fn median_matches_select_nth() {
        // Intervals with equal values, values differing in the last bit only, and a spread.
        let mut v: Vec<f64> = (0..2001).map(|i| 0.01 + (i % 7) as f64 * f64::EPSILON * 0.01).collect();
        v.extend((0..500).map(|i| 0.5 + i as f64));
        v.extend([1e-300, 3e300, 0.0099999, 0.0100001]);
        // More distinct values than the exact table holds: the radix passes.
        v.extend((0..3000).map(|i| 0.01 * (1.0 + 1e-6 * ((i * 7919) % 3001) as f64)));
        for len in [1, 2, 3, 10, 2505, v.len()] {
            let x = &v[..len];
            let mut m = MedianDt::default();
            x.iter().for_each(|&d| m.push(d));
            let got = m
                .finish(|f| {
                    x.iter().for_each(|&d| f(d));
                    Ok(())
                })
                .unwrap()
                .unwrap();
            let mut s = x.to_vec();
            let mid = s.len() / 2;
            let (_, want, _) = s.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
            assert_eq!(got.to_bits(), want.to_bits(), "len {len}");
        }
        assert_eq!(MedianDt::default().finish(|_| Ok(())).unwrap(), None);
    }
}
