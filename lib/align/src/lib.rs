//! `vicon-align`: bring a calibrated IMU stream onto the mocap clock and attach the
//! mocap reference pose (`ref_pos`, `ref_q`) and rate (`ref_gyr`) to every mocap frame.
//!
//! Steps (docs/vicon-align.md has the equations and decisions):
//! 1. mocap: markers → short gaps filled ([`gaps`]) → zero-phase Butterworth
//!    ([`imutraj_math::filter::Lowpass`]) → cluster frame per frame ([`cluster`]); or a rigid-body
//!    pose (`ref_q`, `ref_pos`) used as it is.
//! 2. angular velocity from consecutive frames ([`angvel`], Chardonnens et al. 2012).
//! 3. IMU clock gaps (dropped packets) found ([`gaps::clock_gaps`]).
//! 4. delay and drift from the cross-correlation of the angular-rate norms ([`drift`],
//!    [`xcorr`]).
//! 5. the IMU resampled (linear, [`resample`]) at every mocap frame inside the overlap.
//!
//! Memory (docs/vicon-align.md, "Memory"): bounded, whatever the recording's length. The
//! IMU is read twice (the file again, or a verbatim copy of stdin); per-sample `[t, gyr]`
//! and every per-frame mocap array live in temporary binary files ([`imutraj_core::spill`]); the
//! marker gap filling and the zero-phase filter stream over them ([`gaps::GapFiller`],
//! [`runs`]) with the same bits as the whole-array code; the clock search reads only
//! its windows; pass 2 holds two IMU records.

// `!(x > 0.0)` is deliberate throughout: a NaN must fail every such check.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod angvel;
pub mod cluster;
pub mod drift;
pub mod gaps;
pub mod mocap;
pub mod resample;
pub mod runs;
pub mod xcorr;

use std::fs::File;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};

use serde::Serialize;

use imutraj_core::cli;
use imutraj_core::error::{Error, Result};
use imutraj_core::schema;
use imutraj_core::spill::{Spill, SpillWriter};
use imutraj_core::stream::{Reader, Record, Writer};
use imutraj_math::median::MedianDt;
use mocap::Mocap;

/// Settings of one run (the flags of `vicon-align`).
#[derive(Debug, Clone)]
pub struct Options {
    /// Mocap stream: `markers` per frame, or a rigid-body `ref_q` (+ `ref_pos`).
    pub mocap: PathBuf,
    /// JSON report path.
    pub report: Option<PathBuf>,
    /// Correlation window (s).
    pub window_s: f64,
    /// Cluster marker names O, X, Y.
    pub cluster: [String; 3],
    /// Marker whose position is `ref_pos` (default: the cluster's O).
    pub origin: Option<String>,
    /// Butterworth cut-off (Hz, 0 = no filter) and order (before the forward-backward pass).
    pub cutoff_hz: f64,
    pub order: usize,
    /// Longest marker occlusion filled (s).
    pub max_gap_s: f64,
    /// Largest |delay| searched (s).
    pub max_lag_s: f64,
    /// Estimate clock drift when the overlap is long enough.
    pub drift: bool,
    /// Weakest accepted peak correlation, and the largest accepted rival peak as a
    /// fraction of the best.
    pub min_peak: f64,
    pub max_second: f64,
    /// An IMU interval longer than this many median intervals is a gap (dropped packets).
    pub gap_factor: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            mocap: PathBuf::new(),
            report: None,
            window_s: 120.0,
            cluster: ["O".into(), "X".into(), "Y".into()],
            origin: None,
            cutoff_hz: 6.0,
            order: 2,
            max_gap_s: 0.1,
            max_lag_s: 600.0,
            drift: true,
            min_peak: 0.5,
            max_second: 0.95,
            gap_factor: 1.5,
        }
    }
}

/// Frames left out of the output because the IMU does not cover them.
#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct Dropped {
    pub frames: usize,
    /// Mocap times of the first and last dropped frame (null when none).
    pub t_first: Option<f64>,
    pub t_last: Option<f64>,
}

impl Dropped {
    fn add(&mut self, t: f64) {
        self.frames += 1;
        self.t_first.get_or_insert(t);
        self.t_last = Some(t);
    }
}

/// One gap in the IMU clock.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ClockGap {
    /// IMU time of the last sample before the gap, and the same instant on the mocap clock.
    pub t_imu: f64,
    pub t_mocap: f64,
    /// Interval between the samples around the gap (s).
    pub dt_s: f64,
}

/// What the markers needed.
#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct MarkerReport {
    /// Per marker (cluster and origin): gaps filled and left.
    pub gaps: std::collections::BTreeMap<String, gaps::FillStats>,
    /// Frames dropped (null) because a valid run between long gaps was too short to filter.
    pub frames_too_short: usize,
    pub max_gap_frames: usize,
}

/// The `--report` file.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// Time to add to IMU timestamps (after the drift factor) to put them on the mocap
    /// clock: `t_mocap = t_imu · (1 + drift_ppm·1e-6) + delay_s`.
    pub delay_s: f64,
    pub drift_ppm: f64,
    pub drift_estimated: bool,
    /// Lowest peak correlation over the final windows.
    pub peak_correlation: f64,
    pub wide_search: drift::WideSearch,
    pub windows: Vec<drift::WindowFit>,
    pub mocap_source: &'static str,
    pub mocap_rate_hz: f64,
    pub imu_rate_hz: f64,
    pub filter: Option<FilterReport>,
    pub markers: Option<MarkerReport>,
    /// Mocap frames read, written (those the IMU covers) and left out before / after.
    pub frames_in: usize,
    pub frames_out: usize,
    pub dropped_before: Dropped,
    pub dropped_after: Dropped,
    /// Frames without a reference pose (`ref_q` null) among those written.
    pub frames_without_ref: usize,
    pub imu_records_in: usize,
    /// IMU gaps (dropped packets): threshold, count, the first 100, and the written frames
    /// that fall inside one (`gap: true`).
    pub imu_gap_threshold_s: f64,
    pub imu_gaps: usize,
    pub imu_gap_list: Vec<ClockGap>,
    pub gap_frames: usize,
    /// Written frames with `sat: true`.
    pub sat_frames: usize,
}

#[derive(Debug, Clone, Serialize)]
pub struct FilterReport {
    pub kind: &'static str,
    pub order: usize,
    pub cutoff_hz: f64,
    /// forward-backward (filtfilt): order doubles, magnitude squared, no phase lag.
    pub effective_order: usize,
}

pub(crate) fn marker_names(opts: &Options) -> Vec<String> {
    let mut names: Vec<String> = opts.cluster.to_vec();
    if let Some(o) = opts.origin.as_ref().filter(|o| !names.contains(o)) {
        names.push(o.clone());
    }
    names
}

/// Whether a marker's key was present in a frame, and its position (null = occluded).
type MarkerSeen = (bool, Option<[f64; 3]>);

/// The wanted markers of one `markers` object: (present, position) per name, in the order
/// of `names`; other markers are skipped unparsed.
pub(crate) fn parse_markers(raw: &str, names: &[String]) -> std::result::Result<Vec<MarkerSeen>, String> {
    // Fast path: the object through the record scanner, each wanted marker `null` or three
    // finite numbers; anything else (and every error) goes through serde_json below.
    if raw == "null" {
        return Ok(vec![(false, None); names.len()]);
    }
    if let Some(v) = parse_markers_flat(raw, names) {
        return Ok(v);
    }
    if raw.starts_with('{')
        && let Ok(obj) = Record::parse(raw.to_owned())
    {
        let mut out = Vec::with_capacity(names.len());
        for n in names {
            match obj.raw(n) {
                None => out.push((false, None)),
                Some("null") => out.push((true, None)),
                Some(_) => match obj.vec3(n) {
                    Ok(v) => out.push((true, Some(v))),
                    Err(_) => break,
                },
            }
        }
        if out.len() == names.len() {
            return Ok(out);
        }
    }
    parse_markers_serde(raw, names)
}

/// The common case in one scan, without building a record: a flat object whose members
/// are `"name": [n, n, n]` or `"name": null` (keys without escapes, numbers in strict JSON
/// syntax, each wanted name at most once, other members `null` or a flat array). Anything
/// else is `None` and goes the general way, so this path never decides an error.
fn parse_markers_flat(raw: &str, names: &[String]) -> Option<Vec<MarkerSeen>> {
    let b = raw.as_bytes();
    let ws = |i: &mut usize| skip_ws(b, i);
    let mut i = 0;
    ws(&mut i);
    if b.get(i) != Some(&b'{') {
        return None;
    }
    i += 1;
    ws(&mut i);
    let mut out = vec![(false, None); names.len()];
    if b.get(i) == Some(&b'}') {
        i += 1;
    } else {
        loop {
            if b.get(i) != Some(&b'"') {
                return None;
            }
            let ks = i + 1;
            let ke = ks + b.get(ks..)?.iter().position(|&c| c == b'"' || c == b'\\' || c < 0x20)?;
            if b.get(ke) != Some(&b'"') {
                return None;
            }
            let key = raw.get(ks..ke)?;
            i = ke + 1;
            ws(&mut i);
            if b.get(i) != Some(&b':') {
                return None;
            }
            i += 1;
            ws(&mut i);
            let slot = names.iter().position(|n| n == key);
            if slot.is_some_and(|k| out[k].0) {
                return None;
            }
            let val = if b.get(i..i + 4) == Some(b"null") {
                i += 4;
                None
            } else if b.get(i) == Some(&b'[') {
                i += 1;
                match slot {
                    Some(_) => Some(three_numbers(b, &mut i)?),
                    None => {
                        skip_flat_array(b, &mut i)?;
                        None
                    }
                }
            } else {
                return None;
            };
            if let Some(k) = slot {
                out[k] = (true, val);
            }
            ws(&mut i);
            match b.get(i) {
                Some(b',') => {
                    i += 1;
                    ws(&mut i);
                }
                Some(b'}') => {
                    i += 1;
                    break;
                }
                _ => return None,
            }
        }
    }
    ws(&mut i);
    (i == b.len()).then_some(out)
}

/// A field's text `[n,n,n]` (JSON numbers, finite) as [`Record::vec3`] reads it, in one
/// scan; `None` = anything else (then `Record::vec3` decides, with its error message).
fn vec3_text(raw: &str) -> Option<[f64; 3]> {
    let b = raw.as_bytes();
    if b.first() != Some(&b'[') {
        return None;
    }
    let mut i = 1;
    let v = three_numbers(b, &mut i)?;
    (i == b.len()).then_some(v)
}

fn skip_ws(b: &[u8], i: &mut usize) {
    while b.get(*i).is_some_and(|c| matches!(c, b' ' | b'\t' | b'\n' | b'\r')) {
        *i += 1;
    }
}

/// After `[`: `n, n, n]` (JSON numbers, finite); `i` ends after the `]`.
fn three_numbers(b: &[u8], i: &mut usize) -> Option<[f64; 3]> {
    let mut v = [0.0; 3];
    for (k, x) in v.iter_mut().enumerate() {
        skip_ws(b, i);
        *x = imutraj_core::number::json_number(b, i)?;
        skip_ws(b, i);
        let want = if k < 2 { b',' } else { b']' };
        if b.get(*i) != Some(&want) {
            return None;
        }
        *i += 1;
    }
    Some(v)
}

/// After `[`: a flat array of numbers and `null`/`true`/`false`; `i` ends after the `]`.
fn skip_flat_array(b: &[u8], i: &mut usize) -> Option<()> {
    skip_ws(b, i);
    if b.get(*i) == Some(&b']') {
        *i += 1;
        return Some(());
    }
    loop {
        skip_ws(b, i);
        if let Some(w) =
            [&b"null"[..], b"true", b"false"].into_iter().find(|w| b.get(*i..*i + w.len()) == Some(*w))
        {
            *i += w.len();
        } else {
            imutraj_core::number::json_number(b, i)?;
        }
        skip_ws(b, i);
        match b.get(*i) {
            Some(b',') => *i += 1,
            Some(b']') => {
                *i += 1;
                return Some(());
            }
            _ => return None,
        }
    }
}

/// Exact powers of ten as `f64` (10²² is the largest that is exact).
fn parse_markers_serde(raw: &str, names: &[String]) -> std::result::Result<Vec<MarkerSeen>, String> {
    use serde::de::{DeserializeSeed, Deserializer, IgnoredAny, MapAccess, Visitor};
    struct KeyIdx<'a>(&'a [String]);
    impl<'de> DeserializeSeed<'de> for KeyIdx<'_> {
        type Value = Option<usize>;
        fn deserialize<D: Deserializer<'de>>(self, d: D) -> std::result::Result<Option<usize>, D::Error> {
            d.deserialize_str(self)
        }
    }
    impl<'de> Visitor<'de> for KeyIdx<'_> {
        type Value = Option<usize>;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("a marker name")
        }
        fn visit_str<E: serde::de::Error>(self, v: &str) -> std::result::Result<Option<usize>, E> {
            Ok(self.0.iter().position(|n| n == v))
        }
    }
    struct Markers<'a>(&'a [String]);
    impl<'de> Visitor<'de> for Markers<'_> {
        type Value = Vec<MarkerSeen>;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("an object of markers")
        }
        fn visit_unit<E: serde::de::Error>(self) -> std::result::Result<Self::Value, E> {
            Ok(vec![(false, None); self.0.len()])
        }
        fn visit_map<A: MapAccess<'de>>(self, mut m: A) -> std::result::Result<Self::Value, A::Error> {
            let mut out = vec![(false, None); self.0.len()];
            while let Some(k) = m.next_key_seed(KeyIdx(self.0))? {
                match k {
                    Some(i) => out[i] = (true, m.next_value::<Option<[f64; 3]>>()?),
                    None => {
                        m.next_value::<IgnoredAny>()?;
                    }
                }
            }
            Ok(out)
        }
    }
    let mut de = serde_json::Deserializer::from_str(raw);
    let v = de.deserialize_any(Markers(names)).map_err(|e| {
        let s = e.to_string();
        s.rsplit_once(" at line ").map(|(m, _)| m.to_owned()).unwrap_or(s)
    })?;
    Ok(v)
}

/// One IMU record read back in pass 2 with the fields vicon-align interpolates.
struct ImuRec {
    rec: Record,
    t: f64,
    acc: Option<[f64; 3]>,
    gyr: [f64; 3],
    mag: Option<[f64; 3]>,
    sat: Option<bool>,
}

fn lerp(a: [f64; 3], b: [f64; 3], w: f64) -> [f64; 3] {
    [a[0] + w * (b[0] - a[0]), a[1] + w * (b[1] - a[1]), a[2] + w * (b[2] - a[2])]
}

/// Where pass 2 reads the IMU records again: the input file, or a temporary copy of stdin.
enum Source {
    File(PathBuf),
    Copy(cli::TempFile),
}

/// IMU pass 1 output: `[t, gyr]` of every sample on disk, the count and span, the first
/// digit of the median interval, input lines and the source of pass 2.
struct Pass1 {
    g: Spill,
    n: usize,
    t_first: f64,
    t_last: f64,
    median: MedianDt,
    lines: cli::LineMap,
    source: Source,
}

fn read_imu<R: BufRead>(imu: &mut Reader<R>, reread: Option<&Path>) -> Result<Pass1> {
    let (source, mut copy) = match reread {
        Some(p) => (Source::File(p.to_owned()), None),
        None => {
            let (f, w) = cli::TempFile::create("vicon-align")?;
            (Source::Copy(f), Some(w))
        }
    };
    let copy_name = match &source {
        Source::Copy(f) => f.path().display().to_string(),
        Source::File(p) => p.display().to_string(),
    };
    let mut g = SpillWriter::create("vicon-align-imu", 4)?;
    let mut median = MedianDt::default();
    let (mut t_first, mut t_last) = (f64::NAN, f64::NAN);
    let mut lines = cli::LineMap::default();
    let mut buf = Vec::with_capacity(1 << 17);
    while let Some(rec) = imu.next_record()? {
        let gy = match rec.raw(schema::GYR).and_then(vec3_text) {
            Some(v) => v,
            None => rec.vec3(schema::GYR).map_err(|m| imu.err(m))?,
        };
        let t = rec.f64(schema::T).map_err(|m| imu.err(m))?;
        if g.is_empty() {
            t_first = t;
        } else {
            median.push(t - t_last);
        }
        t_last = t;
        lines.push(g.len(), rec.line_no);
        g.push(&[t, gy[0], gy[1], gy[2]])?;
        if let Some(w) = &mut copy {
            rec.write_to(&mut buf);
            if buf.len() >= 1 << 16 {
                w.write_all(&buf).map_err(|e| Error::io(copy_name.clone(), &e))?;
                buf.clear();
            }
        }
        imu.recycle(rec);
    }
    if let Some(mut w) = copy {
        w.write_all(&buf).map_err(|e| Error::io(copy_name.clone(), &e))?;
        w.flush().map_err(|e| Error::io(copy_name.clone(), &e))?;
    }
    let n = g.len();
    Ok(Pass1 { g: g.finish()?, n, t_first, t_last, median, lines, source })
}

/// The clock search's view of the spills: mocap frames by index, the IMU by time (a
/// binary search in `[t, gyr]`, then the samples around the searched range only).
struct OnDisk<'a> {
    mocap: &'a Mocap,
    g: &'a Spill,
    t_first: f64,
    t_last: f64,
    gap_thr: f64,
}

impl OnDisk<'_> {
    /// First index `j` with `t[j] > x` (`len` when none).
    fn upper_bound(&self, x: f64) -> Result<usize> {
        let (mut lo, mut hi) = (0usize, self.g.len());
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            if self.g.value(mid, 0)? <= x {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        Ok(lo)
    }
}

impl drift::ClockData for OnDisk<'_> {
    fn mocap_len(&self) -> usize {
        self.mocap.n
    }
    fn h(&self) -> f64 {
        self.mocap.h
    }
    fn mocap_t(&self, i: usize) -> Result<f64> {
        self.mocap.t.value(i, 0)
    }
    fn mocap_norm(&self, i0: usize, i1: usize) -> Result<Vec<f64>> {
        Ok(self.mocap.frames(i0, i1)?.iter().map(|f| f.gyr.map(angvel::norm3).unwrap_or(f64::NAN)).collect())
    }
    fn imu_len(&self) -> usize {
        self.g.len()
    }
    fn imu_span(&self) -> (f64, f64) {
        (self.t_first, self.t_last)
    }
    fn imu_gyr(&self, grid: &[f64]) -> Result<Vec<[f64; 3]>> {
        let n = self.g.len();
        let (Some(&g0), Some(&g1)) = (grid.first(), grid.last()) else { return Ok(Vec::new()) };
        if n < 2 {
            return Ok(vec![[f64::NAN; 3]; grid.len()]);
        }
        // Samples s..=e with t[s] ≤ g0 (or s = 0) and t[e] > g1 (or e = n − 1): inside, the
        // bracketing pair of every query is the one the whole recording gives.
        let s = self.upper_bound(g0)?.saturating_sub(1);
        let e = self.upper_bound(g1)?.min(n - 1).max(s + 1);
        let raw = self.g.read_range(s, e + 1)?;
        let t: Vec<f64> = raw.chunks_exact(4).map(|r| r[0]).collect();
        let gy: Vec<[f64; 3]> = raw.chunks_exact(4).map(|r| [r[1], r[2], r[3]]).collect();
        let gap: Vec<bool> = t.windows(2).map(|w| w[1] - w[0] > self.gap_thr).collect();
        Ok(resample::interp3(&t, &gy, &gap, grid.iter().copied()))
    }
}

/// Run the tool on an IMU stream (`imu_input`, `None` = stdin), writing to stdout.
pub fn run(opts: &Options, imu_input: Option<&Path>) -> Result<()> {
    let reader = cli::reader(imu_input)?;
    let mut w = cli::stdout_writer();
    let report = align_with(opts, reader, cli::rereadable(imu_input), &mut w)?;
    w.flush()?;
    if let Some(p) = &opts.report {
        cli::write_json(p, &report)?;
    }
    Ok(())
}

fn check_options(o: &Options) -> Result<()> {
    let pos = |v: f64, what: &str| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(Error::usage(format!("{what} must be a positive number, got {v}")))
        }
    };
    pos(o.window_s, "--window")?;
    pos(o.max_lag_s, "--max-lag")?;
    pos(o.gap_factor, "--gap-factor")?;
    if !(o.max_gap_s.is_finite() && o.max_gap_s >= 0.0) {
        return Err(Error::usage(format!("--max-gap must be ≥ 0 s, got {}", o.max_gap_s)));
    }
    if !(o.cutoff_hz.is_finite() && o.cutoff_hz >= 0.0) {
        return Err(Error::usage(format!("--cutoff must be ≥ 0 Hz (0 = no filter), got {}", o.cutoff_hz)));
    }
    if !(o.min_peak > 0.0 && o.min_peak <= 1.0) {
        return Err(Error::usage(format!("--min-peak must be in (0, 1], got {}", o.min_peak)));
    }
    if !(o.max_second > 0.0 && o.max_second <= 1.0) {
        return Err(Error::usage(format!("--max-second must be in (0, 1], got {}", o.max_second)));
    }
    Ok(())
}

/// Align an IMU stream with the mocap file of `opts`; returns the report.
pub fn align<R: BufRead, W: Write>(opts: &Options, imu: Reader<R>, out: &mut Writer<W>) -> Result<Report> {
    align_with(opts, imu, None, out)
}

/// [`align`], reading the IMU records a second time from `reread` (the IMU input's path, a
/// regular file) or, when `None`, from a temporary copy made in pass 1.
pub fn align_with<R: BufRead, W: Write>(
    opts: &Options,
    mut imu: Reader<R>,
    reread: Option<&Path>,
    out: &mut Writer<W>,
) -> Result<Report> {
    check_options(opts)?;
    // The mocap file is read and turned into reference frames on disk on a second thread
    // while this one reads the IMU (pass 1: times and gyroscope to a spill, records copied
    // verbatim to a temporary file unless the input is a file that can be read again).
    let (mocap, pass1) = std::thread::scope(|sc| {
        let h = sc.spawn(|| mocap::read_mocap(opts));
        let p1 = read_imu(&mut imu, reread);
        let m = h.join().unwrap_or_else(|_| Err(Error::data("internal error: the mocap reader panicked")));
        (m, p1)
    });
    let mocap = mocap?;
    let Pass1 { g, n: n_imu, t_first, t_last, median, lines, source } = pass1?;
    let imu_name = imu.name().to_owned();
    let (src_path, src_name) = match &source {
        Source::File(p) => (p.as_path(), imu_name.clone()),
        Source::Copy(f) => (f.path(), f.path().display().to_string()),
    };
    if n_imu < 3 {
        return Err(Error::data_in(imu_name, format!("{n_imu} IMU samples: at least 3 are needed")));
    }
    let imu_dt = median.finish(|f| g.each_step(f))?.unwrap_or(0.0);
    let gap_thr = opts.gap_factor * imu_dt;
    // Clock.
    let st = drift::Settings {
        window_s: opts.window_s,
        max_lag_s: opts.max_lag_s,
        drift: opts.drift,
        min_peak: opts.min_peak,
        max_second: opts.max_second,
    };
    let fit = {
        let data = OnDisk { mocap: &mocap, g: &g, t_first, t_last, gap_thr };
        drift::estimate(&data, mocap.lowpass.as_ref(), &st).map_err(|e| e.in_input(imu_name.clone()))?
    };
    let m = fit.mapping;
    // IMU clock gaps: the count and the first 100.
    let (mut n_gaps, mut imu_gap_list) = (0usize, Vec::new());
    {
        let mut r = g.forward()?;
        let mut prev: Option<f64> = None;
        while let Some(v) = r.next_rec()? {
            if let Some(p) = prev
                && v[0] - p > gap_thr
            {
                n_gaps += 1;
                if imu_gap_list.len() < 100 {
                    imu_gap_list.push(ClockGap { t_imu: p, t_mocap: m.to_mocap(p), dt_s: v[0] - p });
                }
            }
            prev = Some(v[0]);
        }
    }
    // Pass 2: one record per mocap frame the IMU covers; the IMU records are read in order
    // (two at a time), the reference frames from `B`.
    let f = File::open(src_path).map_err(|e| Error::io(src_name.clone(), &e))?;
    let mut src = cli::Lines::new(BufReader::with_capacity(1 << 16, f), src_name);
    let mut g_fwd = g.forward()?;
    let mut next_idx = 0usize; // index of the next record in the source
    let mut win: std::collections::VecDeque<ImuRec> = std::collections::VecDeque::with_capacity(3);
    let changed = || Error::data_in(imu_name.clone(), "the input changed while it was being read");
    // `spare`: the record of a sample left behind, whose buffers the next one is read into.
    let mut read_next = |src: &mut cli::Lines<BufReader<File>>, spare: Option<ImuRec>| -> Result<ImuRec> {
        let ln = lines.line_of(next_idx);
        next_idx += 1;
        let t_pass1 = g_fwd.next_rec()?.map(|r| r[0]);
        let at = |m: String| Error::data_at(imu_name.clone(), ln, m);
        let Some(line) = src.next_line()? else { return Err(changed()) };
        let text = std::str::from_utf8(line).map_err(|_| changed())?;
        let rec = Record::reparse(spare.map(|s| s.rec).unwrap_or_default(), text).map_err(|_| changed())?;
        // The same record as in pass 1 (a file rewritten in between is an error).
        let t = rec.f64(schema::T).ok();
        if t.map(f64::to_bits) != t_pass1.map(f64::to_bits) {
            return Err(changed());
        }
        let opt3 = |key: &str| match rec.raw(key) {
            None | Some("null") => Ok(None),
            Some(raw) => match vec3_text(raw) {
                Some(v) => Ok(Some(v)),
                None => rec.vec3_opt(key).map_err(at),
            },
        };
        // Checked in this order: acc, gyr, mag, sat.
        let acc = opt3(schema::ACC)?;
        let gyr = match rec.raw(schema::GYR).and_then(vec3_text) {
            Some(v) => v,
            None => rec.vec3(schema::GYR).map_err(at)?,
        };
        let mag = opt3(schema::MAG)?;
        Ok(ImuRec {
            t: t.unwrap_or(f64::NAN),
            acc,
            gyr,
            mag,
            sat: rec.bool_opt(schema::SAT).map_err(at)?,
            rec,
        })
    };
    let (mut before, mut after) = (Dropped::default(), Dropped::default());
    let (mut gap_frames, mut sat_frames, mut no_ref) = (0usize, 0usize, 0usize);
    let mut tr = mocap.t.forward()?;
    let mut br = mocap.b.backward()?;
    // Index of win[0] (the sample j of the bracketing pair j, j + 1).
    let mut j = 0usize;
    // The output record, its buffers reused from frame to frame.
    let mut out_rec = Record::new();
    while let (Some(tv), Some(bv)) = (tr.next_rec()?, br.next_rec()?) {
        let tm = tv[0];
        let fr = mocap::Frame::decode(bv);
        let tau = m.to_imu(tm);
        // `resample::locate` on the whole recording: the last j with t[j] ≤ τ (at most
        // n − 2), None outside [t_first, t_last].
        if !(tau >= t_first && tau <= t_last) {
            if tau < t_first {
                before.add(tm)
            } else {
                after.add(tm)
            }
            continue;
        }
        while win.len() < 2 {
            win.push_back(read_next(&mut src, None)?);
        }
        while j + 2 < n_imu && win[1].t <= tau {
            let old = win.pop_front();
            j += 1;
            win.push_back(read_next(&mut src, old)?);
        }
        let (a, b) = (&win[0], &win[1]);
        let wgt = ((tau - a.t) / (b.t - a.t)).clamp(0.0, 1.0);
        let base = if wgt < 0.5 { a } else { b };
        let rec = &mut out_rec;
        rec.clone_from(&base.rec);
        rec.set_f64(schema::T, tm);
        match (a.acc, b.acc) {
            (Some(x), Some(y)) => rec.set_f64s(schema::ACC, &lerp(x, y, wgt)),
            _ if rec.has(schema::ACC) => rec.set_raw(schema::ACC, "null"),
            _ => {}
        }
        rec.set_f64s(schema::GYR, &lerp(a.gyr, b.gyr, wgt));
        match (a.mag, b.mag) {
            (Some(x), Some(y)) => rec.set_f64s(schema::MAG, &lerp(x, y, wgt)),
            _ if rec.has(schema::MAG) => rec.set_raw(schema::MAG, "null"),
            _ => {}
        }
        if a.sat.is_some() || b.sat.is_some() {
            let s = a.sat.unwrap_or(false) || b.sat.unwrap_or(false);
            sat_frames += s as usize;
            rec.set_raw(schema::SAT, if s { "true" } else { "false" });
        }
        let gap = b.t - a.t > gap_thr && wgt > 0.0 && wgt < 1.0;
        gap_frames += gap as usize;
        rec.set_raw(schema::GAP, if gap { "true" } else { "false" });
        rec.set_f64s_opt(schema::REF_POS, fr.pos.as_ref().map(|v| &v[..]));
        no_ref += fr.q.is_none() as usize;
        rec.set_f64s_opt(schema::REF_Q, fr.q.as_ref().map(|v| &v[..]));
        rec.set_f64s_opt(schema::REF_GYR, fr.gyr.as_ref().map(|v| &v[..]));
        out.write(rec)?;
    }
    let frames_out = mocap.n - before.frames - after.frames;
    let peak = fit.windows.iter().map(|w| w.peak_correlation).fold(f64::INFINITY, f64::min);
    Ok(Report {
        delay_s: m.delay,
        drift_ppm: m.eps * 1e6,
        drift_estimated: fit.drift_estimated,
        peak_correlation: if peak.is_finite() { peak } else { fit.wide.peak_correlation },
        wide_search: fit.wide,
        windows: fit.windows,
        mocap_source: mocap.source,
        mocap_rate_hz: 1.0 / mocap.h,
        imu_rate_hz: 1.0 / imu_dt,
        filter: mocap.filter,
        markers: mocap.markers,
        frames_in: mocap.n,
        frames_out,
        dropped_before: before,
        dropped_after: after,
        frames_without_ref: no_ref,
        imu_records_in: n_imu,
        imu_gap_threshold_s: gap_thr,
        imu_gaps: n_gaps,
        imu_gap_list,
        gap_frames,
        sat_frames,
    })
}

#[cfg(test)]
pub(crate) mod testgen;

#[cfg(test)]
mod tests {
    use super::testgen::Gen;
    use super::*;

    /// Run `align` on in-memory streams; the mocap goes through a temporary file.
    pub(crate) fn run_on(opts: &Options, imu: &str, mocap: &str, tag: &str) -> Result<(Report, Vec<Record>)> {
        let path = std::env::temp_dir().join(format!("vicon-align-test-{}-{tag}.ndjson", std::process::id()));
        std::fs::write(&path, mocap).unwrap();
        let mut o = opts.clone();
        o.mocap = path.clone();
        let mut out = Vec::new();
        let res = {
            let mut w = Writer::new(&mut out, "<out>");
            let r = align(&o, Reader::new(imu.as_bytes(), "imu"), &mut w);
            w.flush().unwrap();
            r
        };
        let _ = std::fs::remove_file(&path);
        let rep = res?;
        let recs = Reader::new(out.as_slice(), "out").read_all().unwrap();
        Ok((rep, recs))
    }

    #[test]
    fn recovers_delay_and_drift_of_a_long_recording() {
        // 300 s, IMU at 102.4 Hz on a clock 80 ppm fast with a 1.7034 s delay, occlusions and
        // a dropped-packet burst.
        let g = Gen {
            duration_s: 300.0,
            delay_s: 1.7034,
            drift_ppm: 80.0,
            drop_imu: vec![(5000, 5012)],
            occlude_x: vec![(1000, 1005), (2000, 2100)],
            ..Gen::default()
        };
        let rec = g.make();
        let (rep, out) = run_on(&Options::default(), &rec.imu, &rec.mocap, "long").unwrap();
        eprintln!("delay {} s, drift {} ppm, r {}", rep.delay_s, rep.drift_ppm, rep.peak_correlation);
        assert!(rep.drift_estimated);
        assert!((rep.delay_s - 1.7034).abs() <= 2e-3, "delay {}", rep.delay_s);
        assert!((rep.drift_ppm - 80.0).abs() <= 20.0, "drift {}", rep.drift_ppm);
        assert!(rep.peak_correlation > 0.9, "{rep:?}");
        // Records: exactly the mocap frames the IMU covers. The IMU spans mocap times
        // [1.7034, …]; the 171 frames 0.00–1.70 s before it are dropped.
        assert_eq!(rep.frames_out, out.len());
        assert_eq!(rep.frames_in, 30000);
        assert_eq!(rep.dropped_before.frames, 171);
        assert_eq!(rep.dropped_before.t_last, Some(1.7));
        assert_eq!(rep.frames_out + rep.dropped_before.frames + rep.dropped_after.frames, rep.frames_in);
        // The dropped packets: one gap of 13 intervals, flagged on the frames inside it.
        assert_eq!(rep.imu_gaps, 1);
        let gap_len = 13.0 / 102.4;
        assert!((rep.imu_gap_list[0].dt_s - gap_len).abs() < 1e-5);
        let flagged = out.iter().filter(|r| r.get::<bool>("gap").unwrap() == Some(true)).count();
        assert_eq!(flagged, rep.gap_frames);
        assert!((flagged as f64 - gap_len * 100.0).abs() <= 1.0, "{flagged}");
        // Occlusions: 5 frames filled, 100 left null (> 0.1 s).
        let m = rep.markers.as_ref().unwrap();
        assert_eq!(
            m.gaps["X"],
            gaps::FillStats { gaps_filled: 1, frames_filled: 5, gaps_left: 1, frames_left: 100 }
        );
        assert_eq!(rep.frames_without_ref, 100);
        // Reference pose and rate against the truth; interpolated gyr against the reference.
        let mut worst_q: f64 = 0.0;
        for r in &out {
            let t = r.f64("t").unwrap();
            let i = (t * 100.0).round() as usize;
            if let Some(q) = r.quat_opt("ref_q").unwrap() {
                worst_q = worst_q.max(imutraj_math::rot::quat(q).angle_to(&rec.q[i]));
            } else {
                assert!((2000..2100).contains(&i), "null ref_q at frame {i}");
                // O stays visible: its position is real data, only the frame is unknown.
                assert!(r.raw("ref_gyr") == Some("null") && r.raw("ref_pos") != Some("null"));
            }
            // Labels and unknown fields come from the nearest IMU sample.
            assert_eq!(r.raw("subject"), Some("3"));
            assert!(r.has("k") && r.has("acc"));
        }
        assert!(worst_q.to_degrees() < 1.0, "worst ref_q error {} deg", worst_q.to_degrees());
    }

    #[test]
    fn markers_fast_path_agrees_with_serde() {
        let names: Vec<String> = ["O", "X", "Y"].iter().map(|s| s.to_string()).collect();
        for raw in [
            r#"{"O":[1,2,3],"X":null,"Z":[1],"Y":[0.5,-1e-3,2E2]}"#,
            r#"{"O":[1,2,3]}"#,
            r#"{"O":[1,2],"X":null}"#,
            r#"{"O":"a"}"#,
            r#"{"O":[1,2,3],"O":[4,5,6]}"#,
            r#"{"O":[1e999,2,3]}"#,
            r#"{ "O" : [1, 2, 3] , "X":[1,2,3],"Y":[1,2,3]}"#,
            r#"{"OA":[1,2,3],"X":[1,2,3]}"#,
            "null",
            "[1,2,3]",
            "{}",
            " { } ",
            r#"{"O":[01,2,3]}"#,
            r#"{"O":[1.,2,3]}"#,
            r#"{"O":[1,2,3],}"#,
            r#"{"O":[1,2,3] "X":null}"#,
            r#"{"O":[-0.5e-3,2E+2,0.25e1],"X":null,"Y":[1,2,3]}"#,
            r#"{"O":[1,2,3,4]}"#,
            r#"{"O":[1,,3]}"#,
            r#"{"O":[-,2,3]}"#,
            r#"{"O":[1e,2,3]}"#,
            r#"{"O":[.5,2,3]}"#,
            r#"{"O\u0041":[1,2,3]}"#,
            r#"{"Z":[[1]],"O":[1,2,3]}"#,
            r#"{"Z":{"a":1},"O":[1,2,3]}"#,
            r#"{"Z":[1,"a"],"O":[1,2,3]}"#,
            r#"{"Z":[],"O":[1,2,3]}"#,
            r#"{"Z":[1,,2],"O":[1,2,3]}"#,
            r#"{"Z":[1, null,true ,false],"O":[1,2,3]}"#,
            r#"{"Z":[ ],"O":[1,2,3]}"#,
            r#"{"O":null,"O":[1,2,3]}"#,
            r#"{"O":nul}"#,
            r#"{"O":[1,2,3]}x"#,
            r#"{"O":[1,2,3]"#,
            r#"{"O":[1,2,3"#,
            "{\"O\":[1,2,3]}\u{00e9}",
        ] {
            let serde = parse_markers_serde(raw, &names);
            assert_eq!(parse_markers(raw, &names), serde, "{raw}");
            // The one-scan path either agrees with serde or declines.
            if let Some(v) = parse_markers_flat(raw, &names) {
                assert_eq!(Ok(v), serde, "flat: {raw}");
            }
        }
        assert!(parse_markers_flat(r#"{"O":[1,2,3],"X":null,"Y":[4,5,6],"A":[7,8,9]}"#, &names).is_some());
    }

    #[test]
    fn short_recording_gives_delay_only() {
        let g = Gen { duration_s: 40.0, delay_s: -0.537, imu_hz: 128.0, ..Gen::default() };
        let rec = g.make();
        let (rep, out) = run_on(&Options::default(), &rec.imu, &rec.mocap, "short").unwrap();
        assert!(!rep.drift_estimated);
        assert_eq!(rep.drift_ppm, 0.0);
        assert!((rep.delay_s + 0.537).abs() <= 2e-3, "delay {}", rep.delay_s);
        // The IMU covers mocap [−0.537, 39.455]: the frames after it are dropped.
        assert_eq!(rep.dropped_before.frames, 0);
        assert_eq!(rep.dropped_after.frames, 54);
        assert_eq!(out.len(), 3946);
        // t on the mocap grid, strictly increasing.
        assert_eq!(out[0].f64("t").unwrap(), 0.0);
        assert_eq!(out[3945].f64("t").unwrap(), 39.45);
    }

    #[test]
    fn unrelated_streams_are_an_error_not_a_guess() {
        let a = Gen { duration_s: 60.0, motion_seed: 1, ..Gen::default() }.make();
        let b = Gen { duration_s: 60.0, motion_seed: 2, ..Gen::default() }.make();
        let e = run_on(&Options::default(), &a.imu, &b.mocap, "unrelated").unwrap_err();
        assert!(e.to_string().contains("no clear delay") || e.to_string().contains("ambiguous"), "{e}");
        assert_eq!(e.exit_code(), 1);
    }

    #[test]
    fn periodic_motion_is_ambiguous() {
        let g = Gen { duration_s: 60.0, periodic: true, delay_s: 0.3, ..Gen::default() };
        let rec = g.make();
        let e = run_on(&Options::default(), &rec.imu, &rec.mocap, "periodic").unwrap_err();
        assert!(e.to_string().contains("ambiguous delay"), "{e}");
    }

    #[test]
    fn imu_fields_are_interpolated_and_labels_come_from_the_nearest_sample() {
        let g = Gen { duration_s: 30.0, delay_s: 0.25, imu_hz: 64.0, ..Gen::default() };
        let rec = g.make();
        // Mark sample 700 saturated; its neighbours carry `sat: false`.
        let imu: String = rec
            .imu
            .lines()
            .enumerate()
            .map(|(k, l)| match k {
                699..=701 => format!("{},\"sat\":{}}}\n", &l[..l.len() - 1], k == 700),
                _ => format!("{l}\n"),
            })
            .collect();
        let (rep, out) = run_on(&Options::default(), &imu, &rec.mocap, "interp").unwrap();
        let src = Reader::new(imu.as_bytes(), "imu").read_all().unwrap();
        let ti: Vec<f64> = src.iter().map(|r| r.f64("t").unwrap()).collect();
        let m = drift::Mapping { eps: rep.drift_ppm * 1e-6, delay: rep.delay_s };
        let mut sat = 0;
        for r in &out {
            let tau = m.to_imu(r.f64("t").unwrap());
            let j = ti.partition_point(|&x| x <= tau) - 1;
            let j = j.min(ti.len() - 2);
            let w = (tau - ti[j]) / (ti[j + 1] - ti[j]);
            for key in ["acc", "gyr"] {
                let (a, b) = (src[j].vec3(key).unwrap(), src[j + 1].vec3(key).unwrap());
                let got = r.vec3(key).unwrap();
                for c in 0..3 {
                    assert!((got[c] - (a[c] + w * (b[c] - a[c]))).abs() < 1e-12, "{key} at {tau}");
                }
            }
            let near = if w < 0.5 { j } else { j + 1 };
            assert_eq!(r.raw("k"), src[near].raw("k"));
            assert_eq!(r.raw("trial"), Some("1"));
            // sat: the OR of the two samples, written only where either has the field.
            match r.get::<bool>("sat").unwrap() {
                Some(true) => {
                    sat += 1;
                    assert!(j == 699 || j == 700);
                }
                Some(false) => assert!(j == 698 || j == 701),
                None => assert!(!(698..=701).contains(&j)),
            }
            assert_eq!(r.raw("gap"), Some("false"));
        }
        assert_eq!(sat, rep.sat_frames);
        assert!(sat >= 2, "{sat}");
        // Field order: the IMU record's own fields first, in their order, then the new ones.
        let keys: Vec<String> = out[0].keys().collect();
        assert_eq!(keys, ["t", "acc", "gyr", "subject", "trial", "k", "gap", "ref_pos", "ref_q", "ref_gyr"]);
    }

    fn fixture(name: &str) -> String {
        let p = format!("{}/../../testdata/align/{name}", env!("CARGO_MANIFEST_DIR"));
        std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{p}: {e}"))
    }

    /// The IMU stream with `shift` subtracted from every `t` (the IMU clock runs `shift`
    /// behind, so the delay to find is `shift`).
    fn shifted(imu: &str, shift: f64) -> String {
        let mut s = String::new();
        for mut r in Reader::new(imu.as_bytes(), "imu").read_all().unwrap() {
            let t = r.f64("t").unwrap();
            r.set("t", &(t - shift));
            s.push_str(&r.to_json_line());
            s.push('\n');
        }
        s
    }

    #[test]
    fn broad_trial_shifted_by_known_amounts() {
        // BROAD trial 21 (already synchronised by its authors; testdata/align/PROVENANCE.md),
        // 100 Hz: the shift must come back within one sample (10 ms).
        let (imu, mocap) = (fixture("broad21_imu.ndjson"), fixture("broad21_mocap.ndjson"));
        let (base, _) = run_on(&Options::default(), &imu, &mocap, "broad0").unwrap();
        assert_eq!(base.mocap_source, "rigid_body");
        assert!(base.delay_s.abs() <= 0.01, "unshifted delay {}", base.delay_s);
        for shift in [0.5, 1.234, -2.0] {
            let (rep, out) = run_on(&Options::default(), &shifted(&imu, shift), &mocap, "broad").unwrap();
            eprintln!("shift {shift}: delay {} r {}", rep.delay_s, rep.peak_correlation);
            assert!((rep.delay_s - shift).abs() <= 0.01, "shift {shift}: delay {}", rep.delay_s);
            assert!(rep.peak_correlation > 0.95);
            assert_eq!(out.len(), rep.frames_out);
        }
    }

    #[test]
    fn gaitmap_foot_markers_lag_zero() {
        // gaitmap sample, left foot: IMU 204.8 Hz, markers 100 Hz (heel, toe, 5th metatarsal
        // as O, X, Y); recorded in sync, so the lag is 0 ± 10 ms.
        let o = Options { cluster: ["L_FCC".into(), "L_TOE".into(), "L_FM5".into()], ..Options::default() };
        let (rep, out) =
            run_on(&o, &fixture("gaitmap_imu.ndjson"), &fixture("gaitmap_mocap.ndjson"), "gaitmap").unwrap();
        eprintln!(
            "gaitmap: delay {} r {} second {:?}",
            rep.delay_s, rep.peak_correlation, rep.wide_search.second_peak_correlation
        );
        assert!(rep.delay_s.abs() <= 0.01, "delay {}", rep.delay_s);
        assert!(rep.peak_correlation > 0.9);
        assert!((rep.imu_rate_hz - 204.8).abs() < 1e-6);
        assert_eq!(rep.frames_in, 2000);
        assert_eq!(out.len(), rep.frames_out);
        // Shifted by 0.3 s, the shift comes back too.
        let (rep, _) = run_on(
            &o,
            &shifted(&fixture("gaitmap_imu.ndjson"), 0.3),
            &fixture("gaitmap_mocap.ndjson"),
            "gaitmap2",
        )
        .unwrap();
        assert!((rep.delay_s - 0.3).abs() <= 0.01, "delay {}", rep.delay_s);
    }

    /// One imu-sim r2g recording (`tasks` drinking tasks) on the raw, uncalibrated IMU: the
    /// delay within 2 ms and the drift within 20 ppm of meta.json's clock.
    fn check_sim(noise: imutraj_sim::Noise, seed: u64, tasks: u32) {
        let dir =
            std::env::temp_dir().join(format!("vicon-align-sim-{}-{seed}-{noise:?}", std::process::id()));
        let c = imutraj_sim::Common { out: dir.clone(), seed, noise };
        let o = imutraj_sim::R2g { subjects: 2, trials: 1, tasks, only: Some((2, 1)), creepers: vec![] };
        imutraj_sim::r2g(&c, &o).unwrap();
        let rec = imutraj_sim::r2g_dir(&dir, 2, 1);
        let imu = std::fs::read_to_string(rec.join("imu.ndjson")).unwrap();
        let mocap = std::fs::read_to_string(rec.join("mocap.ndjson")).unwrap();
        let meta: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(rec.join("meta.json")).unwrap()).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        let (d, ppm) =
            (meta["clock"]["delay_s"].as_f64().unwrap(), meta["clock"]["drift_ppm"].as_f64().unwrap());
        let (rep, out) = run_on(&Options::default(), &imu, &mocap, &format!("sim{seed}")).unwrap();
        eprintln!(
            "imu-sim {noise:?} seed {seed}: delay {:.5} (true {d:.5}) drift {:.2} (true {ppm:.2}) r {:.3} span {:.0} s",
            rep.delay_s,
            rep.drift_ppm,
            rep.peak_correlation,
            out.len() as f64 / 100.0
        );
        assert!(rep.drift_estimated);
        assert!((rep.delay_s - d).abs() <= 2e-3, "delay {} vs {d}", rep.delay_s);
        assert!((rep.drift_ppm - ppm).abs() <= 20.0, "drift {} vs {ppm}", rep.drift_ppm);
        assert_eq!(out.len(), rep.frames_out);
    }

    #[test]
    fn imu_sim_typical() {
        check_sim(imutraj_sim::Noise::Typical, 11, 6);
    }

    #[test]
    fn imu_sim_harsh() {
        check_sim(imutraj_sim::Noise::Harsh, 12, 6);
    }

    #[test]
    fn a_jump_in_imu_time_is_an_error_not_an_allocation() {
        let g = Gen { duration_s: 20.0, ..Gen::default() };
        let rec = g.make();
        let mut imu = rec.imu.clone();
        imu.push_str("{\"t\":1e9,\"gyr\":[0,0,0]}\n");
        let o = Options { max_lag_s: 1e12, ..Options::default() };
        let e = run_on(&o, &imu, &rec.mocap, "jump").unwrap_err();
        assert!(e.to_string().contains("spans more than"), "{e}");
    }
}
