//! IMU samples from CSV files: generic (one header row or none), gaitmap (two header rows
//! `sensor` / `axis`), imucal calibration sessions (a `part` region column), and vendor
//! exports whose columns, units and clocks [`crate::imu_vendor`] resolves.
//!
//! Over 600 lines because every dialect below shares the one row loop of [`ImuCsv`] and its
//! unit and column tables; the tables (`Unit`, `ColumnMap`) are the part that could move out.
//!
//! Lab files come in many dialects, so the table reader takes: a delimiter (`,` `;` tab,
//! or found from a `sep=X` first line or the header row), decimal commas, comment lines,
//! skipped preamble rows, a units row (each column's unit string, refused when unknown with
//! the list of known ones), tick clocks with a given tick rate, and gyroscope-only files.
//!
//! Columns are found by their header names (case and `_`/space/`-` ignored:
//! `acc_x`, `AccX`, `ax`, `gyr_x`, `gyro_x`, `gx`, `mag_x`, `mx`, `t`, `time`, `timestamp`,
//! `samples`/`n_samples`/`index` for a sample index, `part`/`region`/`pose` for a
//! calibration region) or given by `--columns` (see [`ColumnSpec`]).
//!
//! Time: a time column (`--time NAME`, unit `--time-unit`) gives `t = time − first time`;
//! otherwise a sample-index column or the row number with `--rate` gives
//! `t = (index − first index) / rate`.
//!
//! A file cut short is refused, never imported as far as it goes: a data row without its
//! newline (the cut may fall inside the last number, which still parses), a data row with
//! fewer cells than the header row has columns, and a header with no data row after it
//! are errors naming the line. gaitmap, imucal and pandas write every cell of every row
//! and end each row with a newline.

use std::borrow::Cow;
use std::io::BufRead;

use super::csv::{Lines, number, short, split_on};
use imutraj_core::error::{Error, Result};
use imutraj_core::schema::G;

/// Physical unit of a CSV channel and its factor to the stream's SI unit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Unit {
    /// Factor to SI.
    Scale(f64),
    /// Raw sensor counts, written unconverted (imu-calibrate's matrix takes them to SI).
    Counts,
}

impl Unit {
    pub fn factor(self) -> f64 {
        match self {
            Unit::Scale(k) => k,
            Unit::Counts => 1.0,
        }
    }

    /// Unit strings as vendors write them: case, blanks and `^` ignored (`m/(s^2)` = `m/s2`).
    fn norm(s: &str) -> String {
        s.trim().to_lowercase().chars().filter(|c| !matches!(c, ' ' | '^' | '(' | ')')).collect()
    }

    /// Known accelerometer unit strings (for error messages).
    pub const ACC_KNOWN: &'static str = "m/s2, m/s^2, m/(s^2), m/s/s, mm/s2, g, mg, counts";
    /// Known gyroscope unit strings.
    pub const GYR_KNOWN: &'static str = "rad/s, deg/s, dps, °/s, counts";
    /// Known magnetometer unit strings.
    pub const MAG_KNOWN: &'static str =
        "uT, µT, microT, nT, gauss, mgauss, local_flux (= gauss), a.u. (Xsens, × 40 µT), counts";

    /// Accelerometer unit, `None` when unknown. `g` is × 9.81, the project's gravity
    /// (`schema::G`); `m/s/s` is Capture.U's spelling, `m/(s^2)` Shimmer's.
    pub fn parse_acc(s: &str) -> Option<Unit> {
        Some(match Self::norm(s).as_str() {
            "m/s2" | "mps2" | "m/s²" | "m/s/s" | "ms-2" => Unit::Scale(1.0),
            "mm/s2" | "mm/s²" => Unit::Scale(1e-3),
            "g" => Unit::Scale(G),
            "mg" => Unit::Scale(G * 1e-3),
            "counts" | "raw" => Unit::Counts,
            _ => return None,
        })
    }

    /// Gyroscope unit, `None` when unknown.
    pub fn parse_gyr(s: &str) -> Option<Unit> {
        Some(match Self::norm(s).as_str() {
            "rad/s" | "rads" | "rad/sec" => Unit::Scale(1.0),
            "dps" | "deg/s" | "°/s" | "degrees/s" | "deg/sec" => Unit::Scale(std::f64::consts::PI / 180.0),
            "counts" | "raw" => Unit::Counts,
            _ => return None,
        })
    }

    /// Magnetometer unit, `None` when unknown. Shimmer's `local_flux` is gauss (its default
    /// calibration is in LSB/gauss); Xsens' arbitrary unit is normalised to the field at
    /// Xsens' calibration lab, "approximately 40 uT" (Xsens DOT User Manual XD0502P,
    /// Table 9 footnote): only the field's direction matters downstream (orient normalises).
    pub fn parse_mag(s: &str) -> Option<Unit> {
        Some(match Self::norm(s).as_str() {
            "ut" | "µt" | "μt" | "microt" | "microtesla" => Unit::Scale(1.0),
            "nt" => Unit::Scale(1e-3),
            "gauss" | "g" | "ga" | "local_flux" => Unit::Scale(100.0),
            "mgauss" | "mga" | "mg" => Unit::Scale(0.1),
            "a.u." | "au" | "a.u" => Unit::Scale(XSENS_AU_UT),
            "counts" | "raw" => Unit::Counts,
            _ => return None,
        })
    }

    /// Time unit as units per second (`ticks` has no fixed rate: `None`).
    pub fn parse_time(s: &str) -> Option<f64> {
        Some(match Self::norm(s).as_str() {
            "s" | "sec" | "secs" | "seconds" => 1.0,
            "ms" | "msec" | "msecs" | "milliseconds" => 1e3,
            "us" | "µs" | "μs" | "microsec" | "microseconds" => 1e6,
            "ns" => 1e9,
            _ => return None,
        })
    }

    /// `--acc-unit`: g, m/s2, counts, ….
    pub fn acc(s: &str) -> std::result::Result<Unit, String> {
        Self::parse_acc(s).ok_or_else(|| format!("--acc-unit: unknown unit `{s}` (g, m/s2 or counts)"))
    }

    /// `--gyr-unit`: rad/s, dps (also deg/s), counts.
    pub fn gyr(s: &str) -> std::result::Result<Unit, String> {
        Self::parse_gyr(s).ok_or_else(|| format!("--gyr-unit: unknown unit `{s}` (dps, rad/s or counts)"))
    }

    /// `--mag-unit`: uT (also µT), gauss (× 100), counts.
    pub fn mag(s: &str) -> std::result::Result<Unit, String> {
        Self::parse_mag(s).ok_or_else(|| format!("--mag-unit: unknown unit `{s}` (uT, gauss or counts)"))
    }
}

/// µT per Xsens arbitrary magnetometer unit (see [`Unit::parse_mag`]).
pub const XSENS_AU_UT: f64 = 40.0;

/// Channel roles a column can have.
const ROLES: &[&str] = &[
    "t", "index", "counter", "acc_x", "acc_y", "acc_z", "gyr_x", "gyr_y", "gyr_z", "mag_x", "mag_y", "mag_z",
    "pose", "_",
];

/// Role of a header name, by the usual spellings.
pub(crate) fn role_of(header: &str) -> Option<&'static str> {
    let h: String = header
        .chars()
        .filter(|c| !matches!(c, '_' | ' ' | '-' | '.'))
        .collect::<String>()
        .to_ascii_lowercase();
    let axis = |p: &[&str]| -> Option<usize> {
        for pre in p {
            if let Some(rest) = h.strip_prefix(pre) {
                return match rest {
                    "x" => Some(0),
                    "y" => Some(1),
                    "z" => Some(2),
                    _ => None,
                };
            }
        }
        None
    };
    if let Some(a) = axis(&["accelerometer", "accel", "acc", "a"]) {
        return Some(["acc_x", "acc_y", "acc_z"][a]);
    }
    if let Some(a) = axis(&["gyroscope", "gyro", "gyr", "g"]) {
        return Some(["gyr_x", "gyr_y", "gyr_z"][a]);
    }
    if let Some(a) = axis(&["magnetometer", "mag", "m"]) {
        return Some(["mag_x", "mag_y", "mag_z"][a]);
    }
    match h.as_str() {
        "t" | "time" | "times" | "timestamp" | "timestamps" => Some("t"),
        "samples" | "nsamples" | "sample" | "index" | "sampleindex" => Some("index"),
        "part" | "region" | "pose" => Some("pose"),
        _ => None,
    }
}

/// Where each channel is in a row.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ColumnMap {
    pub t: Option<usize>,
    pub index: Option<usize>,
    /// A packet counter checked for gaps (Xsens `PacketCounter`), not a clock.
    pub counter: Option<usize>,
    /// `None` for a gyroscope-only import (`--gyro-only`).
    pub acc: Option<[usize; 3]>,
    pub gyr: [usize; 3],
    pub mag: Option<[usize; 3]>,
    pub pose: Option<usize>,
}

impl ColumnMap {
    /// (column, role) of every mapped channel column and the time column.
    pub fn roles(&self) -> Vec<(usize, &'static str)> {
        let mut v = Vec::new();
        if let Some(j) = self.t {
            v.push((j, "t"));
        }
        let mut three = |c: Option<[usize; 3]>, r: [&'static str; 3]| {
            if let Some(c) = c {
                v.extend(c.iter().copied().zip(r));
            }
        };
        three(self.acc, ["acc_x", "acc_y", "acc_z"]);
        three(Some(self.gyr), ["gyr_x", "gyr_y", "gyr_z"]);
        three(self.mag, ["mag_x", "mag_y", "mag_z"]);
        v
    }
}

/// `--columns`: either roles in column order (`t,acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z`,
/// `_` skips a column) or `role=HEADER` pairs naming columns of the header row.
pub struct ColumnSpec<'a>(pub &'a str);

pub(crate) fn build_map(
    found: &[(&'static str, usize)],
    what: &str,
    need_acc: bool,
) -> std::result::Result<ColumnMap, String> {
    let get = |r: &str| found.iter().find(|(k, _)| *k == r).map(|&(_, j)| j);
    for (i, (r, _)) in found.iter().enumerate() {
        if *r != "_" && found[..i].iter().any(|(k, _)| k == r) {
            return Err(format!("{what}: two columns are `{r}`"));
        }
    }
    let three = |p: &str| -> std::result::Result<Option<[usize; 3]>, String> {
        let v: Vec<Option<usize>> = ["x", "y", "z"].iter().map(|a| get(&format!("{p}_{a}"))).collect();
        match (v[0], v[1], v[2]) {
            (Some(x), Some(y), Some(z)) => Ok(Some([x, y, z])),
            (None, None, None) => Ok(None),
            _ => Err(format!("{what}: `{p}` needs all three of {p}_x, {p}_y, {p}_z")),
        }
    };
    let gyr = three("gyr")?;
    let acc = match three("acc")? {
        Some(a) if need_acc => Some(a),
        Some(_) => None,
        None if need_acc => {
            let hint = if gyr.is_some() { " (a gyroscope-only file: pass --gyro-only)" } else { "" };
            return Err(format!("{what}: no acc_x, acc_y, acc_z columns{hint}"));
        }
        None => None,
    };
    let gyr = gyr.ok_or_else(|| format!("{what}: no gyr_x, gyr_y, gyr_z columns"))?;
    Ok(ColumnMap {
        t: get("t"),
        index: get("index"),
        counter: get("counter"),
        acc,
        gyr,
        mag: three("mag")?,
        pose: get("pose"),
    })
}

impl ColumnSpec<'_> {
    /// Resolve against the header names (`None` when the file has no header row).
    pub fn resolve(
        &self,
        header: Option<&[String]>,
        need_acc: bool,
    ) -> std::result::Result<ColumnMap, String> {
        let items: Vec<&str> = self.0.split(',').map(str::trim).collect();
        let mut found = Vec::new();
        if items.iter().any(|i| i.contains('=')) {
            let header = header.ok_or("--columns role=NAME needs a header row")?;
            for it in items.iter().filter(|i| !i.is_empty()) {
                let (role, name) = it
                    .split_once('=')
                    .ok_or_else(|| format!("--columns: mix of `role` and `role=NAME` items (`{it}`)"))?;
                let role = ROLES.iter().find(|r| **r == role.trim()).ok_or_else(|| {
                    format!("--columns: unknown role `{}` (one of {})", role.trim(), ROLES.join(" "))
                })?;
                let j = header.iter().position(|h| h == name.trim()).ok_or_else(|| {
                    format!(
                        "--columns: no column `{}` in the header ({})",
                        name.trim(),
                        short(&header.join(","))
                    )
                })?;
                found.push((*role, j));
            }
        } else {
            for (j, it) in items.iter().enumerate() {
                let role = ROLES
                    .iter()
                    .find(|r| *r == it)
                    .ok_or_else(|| format!("--columns: unknown role `{it}` (one of {})", ROLES.join(" ")))?;
                found.push((*role, j));
            }
        }
        build_map(&found, "--columns", need_acc)
    }
}

/// Map header names to roles automatically.
pub fn auto_map(header: &[String], need_acc: bool) -> std::result::Result<ColumnMap, String> {
    let found: Vec<(&'static str, usize)> =
        header.iter().enumerate().filter_map(|(j, h)| role_of(h).map(|r| (r, j))).collect();
    build_map(&found, "header", need_acc).map_err(|e| format!("{e}; name the columns with --columns"))
}

/// Calibration region name (`x_p`, `x_a`, `x_rot` as imucal writes them, or the pose
/// labels themselves) to the `pose` label.
pub fn region_to_pose(region: &str) -> Option<&'static str> {
    Some(match region.trim() {
        "x_p" | "x+" => "x+",
        "x_a" | "x-" => "x-",
        "y_p" | "y+" => "y+",
        "y_a" | "y-" => "y-",
        "z_p" | "z+" => "z+",
        "z_a" | "z-" => "z-",
        "x_rot" | "rot_x" => "rot_x",
        "y_rot" | "rot_y" => "rot_y",
        "z_rot" | "rot_z" => "rot_z",
        _ => return None,
    })
}

/// Regions as row ranges (0-based data-row positions, end exclusive, as imucal's
/// `iloc[start:end]`), sorted, checked not to overlap.
#[derive(Debug, Clone, Default)]
pub struct Regions(pub Vec<(usize, usize, &'static str)>);

impl Regions {
    /// From imucal's session list JSON `{"x_p": {"start": 540, "end": 1271}, …}`.
    pub fn from_json(name: &str, v: &serde_json::Value) -> Result<Regions> {
        let bad = |m: String| Error::data_in(name, m);
        let obj = v.as_object().ok_or_else(|| bad("expected an object {region: {start, end}}".into()))?;
        let mut out = Vec::new();
        for (k, r) in obj {
            let pose = region_to_pose(k).ok_or_else(|| {
                bad(format!("unknown region `{k}` (x_p, x_a, y_p, y_a, z_p, z_a, x_rot, y_rot, z_rot)"))
            })?;
            let get = |f: &str| {
                r.get(f)
                    .and_then(|x| x.as_u64())
                    .ok_or_else(|| bad(format!("region `{k}`: `{f}` must be a non-negative integer")))
            };
            let (s, e) = (get("start")? as usize, get("end")? as usize);
            if e <= s {
                return Err(bad(format!("region `{k}`: end {e} is not after start {s}")));
            }
            out.push((s, e, pose));
        }
        out.sort();
        for w in out.windows(2) {
            if w[1].0 < w[0].1 {
                return Err(bad(format!("regions `{}` and `{}` overlap", w[0].2, w[1].2)));
            }
        }
        Ok(Regions(out))
    }

    /// Pose of data row `i` (0-based), if inside a region.
    pub fn pose(&self, i: usize) -> Option<&'static str> {
        self.0.iter().find(|(s, e, _)| (*s..*e).contains(&i)).map(|r| r.2)
    }
}

/// Layout of an IMU CSV.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// One header row (or none with positional `--columns`).
    Generic,
    /// gaitmap: `sensor,…` and `axis,…` header rows, first column the sample index.
    Gaitmap,
    /// imucal: header with a `part` region column and/or a `samples` index column.
    Imucal,
    /// A vendor export: see [`crate::imu_vendor`].
    Vendor(Vendor),
}

pub use crate::imu_vendor::Vendor;

/// Options of the CSV importers.
#[derive(Debug, Clone, Default)]
pub struct CsvOptions {
    pub columns: Option<String>,
    /// Name of the time column (overrides detection).
    pub time: Option<String>,
    /// Units of the time column per second (1 for s, 1000 for ms, the tick rate for ticks);
    /// 0 = not given (s, or the unit the file states).
    pub time_div: f64,
    pub rate: Option<f64>,
    pub acc: Option<Unit>,
    pub gyr: Option<Unit>,
    pub mag: Option<Unit>,
    pub regions: Option<Regions>,
    /// gaitmap sensor (or Nexus device) to read.
    pub sensor: Option<String>,
    /// Field delimiter (`None`: a `sep=` first line, else guessed from the header row).
    pub delimiter: Option<char>,
    /// Numbers written with a decimal comma (`9,81`).
    pub decimal_comma: bool,
    /// Lines starting with this prefix are skipped wherever they are.
    pub comment: Option<String>,
    /// Lines skipped before anything is read.
    pub skip_rows: usize,
    /// 1-based line of the header row (the lines before it are skipped).
    pub header_row: Option<usize>,
    /// 1-based line of a units row (after the header row): units of the columns.
    pub units_row: Option<usize>,
    /// Accept a file with no accelerometer columns (and write no `acc`).
    pub gyro_only: bool,
}

/// One IMU sample, SI units (or counts).
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    pub t: f64,
    /// `None` for a gyroscope-only import.
    pub acc: Option<[f64; 3]>,
    pub gyr: [f64; 3],
    pub mag: Option<[f64; 3]>,
    pub pose: Option<&'static str>,
    /// 1-based line in the file.
    pub line: usize,
    /// Sort key (sample index) for imucal files.
    key: f64,
}

/// Undo the wrap-around of a device counter or tick clock: a raw value below the previous
/// one adds the modulus. `xsens` picks 2^16 when the previous value fits 16 bits (MTw
/// `PacketCounter`, "wraps at 65535", MTw Awinda User Manual) and 2^32 otherwise (Xsens
/// DOT `PacketCounter` and `SampleTimeFine`, "wraps at 0xFFFFFFFF", DOT User Manual §4.2.5).
#[derive(Debug, Clone, Default)]
struct Unwrap {
    prev: Option<f64>,
    offset: f64,
    modulus: Option<f64>,
    xsens: bool,
    wraps: usize,
}

impl Unwrap {
    fn push(&mut self, raw: f64) -> f64 {
        if let Some(p) = self.prev
            && raw < p
        {
            let m = match (self.modulus, self.xsens) {
                (Some(m), _) => Some(m),
                (None, true) if p < 65536.0 => Some(65536.0),
                (None, true) => Some(4294967296.0),
                (None, false) => None,
            };
            if let Some(m) = m {
                self.offset += m;
                self.wraps += 1;
            }
        }
        self.prev = Some(raw);
        raw + self.offset
    }
}

/// Streaming IMU CSV reader.
pub struct ImuCsv<R> {
    lines: Lines<R>,
    layout: Layout,
    map: ColumnMap,
    acc_k: [f64; 3],
    gyr_k: [f64; 3],
    mag_k: [f64; 3],
    time_div: f64,
    rate: Option<f64>,
    regions: Option<Regions>,
    row: usize,
    first: Option<f64>,
    last_t: Option<f64>,
    units_checked: bool,
    acc_given: bool,
    gyr_given: bool,
    cells: Vec<String>,
    /// Columns of the header row (`None` without one): a data row must have as many cells.
    width: Option<usize>,
    delim: char,
    decimal_comma: bool,
    comment: Option<String>,
    /// The data end at a blank line (a Nexus `Devices` block).
    stop_at_blank: bool,
    done: bool,
    /// Xsens: time from `SampleTimeFine`, or from `PacketCounter` when that is empty.
    xsens_clock: bool,
    clock: Unwrap,
    counter: Unwrap,
    last_counter: Option<f64>,
    gaps: usize,
    missing: f64,
    warnings: Vec<String>,
}

fn cells_on(line: &str, delim: char) -> Vec<String> {
    let mut v: Vec<Cow<str>> = Vec::new();
    split_on(line, delim, &mut v);
    v.into_iter().map(|c| c.into_owned()).collect()
}

fn cells_of(line: &str) -> Vec<String> {
    cells_on(line, ',')
}

/// Parse a cell as a number, with `,` as the decimal mark when `decimal_comma`.
fn number_dc(cell: &str, decimal_comma: bool) -> std::result::Result<Option<f64>, String> {
    if decimal_comma && cell.contains(',') {
        number(&cell.replace(',', ".")).map_err(|_| format!("`{}` is not a number", short(cell.trim())))
    } else {
        number(cell)
    }
}

/// The delimiter of a header line: a tab if it has one, else `;` when it has more `;`
/// than `,`, else `,`.
pub fn guess_delimiter(header: &str) -> char {
    if header.contains('\t') {
        '\t'
    } else if header.matches(';').count() > header.matches(',').count() {
        ';'
    } else {
        ','
    }
}

/// A `sep=X` first line (Excel's convention, written by Shimmer Consensys): its delimiter.
pub fn sep_line(line: &str) -> Option<char> {
    let l = line.trim();
    let l = l.strip_prefix('"').and_then(|l| l.strip_suffix('"')).unwrap_or(l);
    let rest = l.strip_prefix("sep=")?;
    let mut c = rest.chars();
    match (c.next(), c.next()) {
        (Some(d), None) => Some(d),
        (None, None) if line.contains('\t') => Some('\t'),
        _ => None,
    }
}

/// The header rows of a table layout, read by [`read_table_head`].
pub(crate) struct TableHead {
    pub header: Option<Vec<String>>,
    pub header_line: usize,
    pub units: Option<Vec<String>>,
    pub units_line: usize,
    pub delim: char,
    /// Comment lines before the header (Xsens states its rate there).
    pub comments: Vec<String>,
}

/// Skip rows and comments, find the delimiter, read the header (and units) row.
fn read_table_head<R: BufRead>(
    lines: &mut Lines<R>,
    o: &CsvOptions,
    comment: Option<&str>,
    units_follow: bool,
    header_starts: Option<&str>,
) -> Result<TableHead> {
    let name = lines.name().to_string();
    if o.header_row.is_some() && o.skip_rows > 0 {
        return Err(Error::usage("give either --header-row or --skip-rows, not both"));
    }
    let skip = match o.header_row {
        Some(0) => return Err(Error::usage("--header-row counts lines from 1")),
        Some(n) => n - 1,
        None => o.skip_rows,
    };
    for _ in 0..skip {
        if lines.next_line()?.is_none() {
            return Err(Error::data_in(name, format!("the file has fewer than {} lines", skip + 1)));
        }
    }
    let mut comments = Vec::new();
    let mut sep = None;
    let head_line = loop {
        let Some(l) = lines.next_line()? else {
            if let Some(h) = header_starts
                && !comments.is_empty()
            {
                return Err(Error::data_in(name, format!("no header row starting with `{h}`")));
            }
            return Err(Error::data_in(name, "empty file (no header or data row)"));
        };
        if o.header_row.is_none() {
            if let Some(c) = comment
                && l.trim_start().starts_with(c)
            {
                comments.push(l.to_string());
                continue;
            }
            if l.trim().is_empty() {
                continue;
            }
            if sep.is_none()
                && comments.is_empty()
                && let Some(d) = sep_line(l)
            {
                sep = Some(d);
                continue;
            }
            if let Some(h) = header_starts
                && !l.trim_start().starts_with(h)
            {
                comments.push(l.to_string()); // metadata before the header
                continue;
            }
        }
        break l.to_string();
    };
    let header_line = lines.line_no();
    let delim = o.delimiter.or(sep).unwrap_or_else(|| guess_delimiter(&head_line));
    if o.decimal_comma && delim == ',' {
        return Err(Error::usage(format!(
            "{name}: --decimal-comma needs a delimiter other than `,` (the header row looks comma-separated): pass --delimiter ';' or --delimiter tab"
        )));
    }
    let cells = cells_on(&head_line, delim);
    let numeric = cells.iter().all(|c| c.is_empty() || number_dc(c, o.decimal_comma).is_ok());
    let header = if numeric && o.header_row.is_none() {
        lines.push_back();
        None
    } else {
        Some(cells)
    };
    let units_at = match (o.units_row, units_follow) {
        (Some(n), _) if n <= header_line => {
            return Err(Error::usage(format!(
                "--units-row {n}: the units row must come after the header row (line {header_line})"
            )));
        }
        (Some(n), _) => Some(n),
        (None, true) => Some(header_line + 1),
        (None, false) => None,
    };
    let mut units = None;
    let mut units_line = 0;
    if let Some(n) = units_at {
        if header.is_none() {
            return Err(Error::usage("a units row needs a header row"));
        }
        let mut l = None;
        while lines.line_no() < n {
            let at = lines.line_no() + 1;
            match lines.next_line()? {
                None => {
                    return Err(Error::data_in(
                        name,
                        format!("the file ends before its units row (line {n})"),
                    ));
                }
                Some(s) if at == n => l = Some(s.to_string()),
                Some(_) => {}
            }
        }
        units = Some(cells_on(l.as_deref().unwrap_or(""), delim));
        units_line = n;
    }
    Ok(TableHead { header, header_line, units, units_line, delim, comments })
}

/// Per-axis factors to SI and the time divisor, from the flags and the file's units.
struct Factors {
    acc: [f64; 3],
    gyr: [f64; 3],
    mag: [f64; 3],
    time_div: f64,
    acc_file: bool,
    gyr_file: bool,
}

impl Factors {
    /// The unit `u` the file states for a column of `role`; a flag given for that channel
    /// wins over the file. Unknown units are refused with the list of known ones.
    fn apply(&mut self, role: &str, u: &str, o: &CsvOptions) -> std::result::Result<(), String> {
        let axis = |r: &str| match r.as_bytes().last() {
            Some(b'x') => 0,
            Some(b'y') => 1,
            _ => 2,
        };
        if let Some(r) = role.strip_prefix("acc_") {
            let k = Unit::parse_acc(u).ok_or_else(|| {
                format!("unknown accelerometer unit `{}` (known: {})", short(u), Unit::ACC_KNOWN)
            })?;
            if o.acc.is_none() {
                self.acc[axis(r)] = k.factor();
                self.acc_file = true;
            }
        } else if let Some(r) = role.strip_prefix("gyr_") {
            let k = Unit::parse_gyr(u).ok_or_else(|| {
                format!("unknown gyroscope unit `{}` (known: {})", short(u), Unit::GYR_KNOWN)
            })?;
            if o.gyr.is_none() {
                self.gyr[axis(r)] = k.factor();
                self.gyr_file = true;
            }
        } else if let Some(r) = role.strip_prefix("mag_") {
            let k = Unit::parse_mag(u).ok_or_else(|| {
                format!("unknown magnetometer unit `{}` (known: {})", short(u), Unit::MAG_KNOWN)
            })?;
            if o.mag.is_none() {
                self.mag[axis(r)] = k.factor();
            }
        } else if role == "t" && o.time_div <= 0.0 {
            if Unit::norm(u) == "ticks" {
                return Err("time unit `ticks`: pass --time-unit ticks --tick-rate HZ".into());
            }
            self.time_div = Unit::parse_time(u).ok_or_else(|| {
                format!("unknown time unit `{}` (known: s, ms, mSecs, us, ns, ticks)", short(u))
            })?;
        }
        Ok(())
    }
}

/// At most this many counter gaps are reported one by one; then a summary.
const MAX_GAP_WARNINGS: usize = 5;

impl<R: BufRead> ImuCsv<R> {
    /// Read the header rows and resolve the columns.
    pub fn new(mut lines: Lines<R>, layout: Layout, o: &CsvOptions) -> Result<Self> {
        let name = lines.name().to_string();
        let usage_at = |m: String| Error::usage(format!("{name}: {m}"));
        let width;
        let mut delim = ',';
        let mut units_of: Vec<(usize, &'static str)> = Vec::new();
        let mut file_units: Option<(Vec<String>, usize)> = None;
        let mut file_rate = None;
        let mut vendor_units = crate::imu_vendor::Units::default();
        let mut stop_at_blank = false;
        let mut header_line = 1;
        let need_acc = !o.gyro_only;
        let mut map = match layout {
            Layout::Gaitmap => {
                let first =
                    lines.next_line()?.ok_or_else(|| Error::data_in(name.clone(), "empty file"))?.to_string();
                let first_cells = cells_of(&first);
                width = Some(first_cells.len());
                let axis_line = lines
                    .next_line()?
                    .ok_or_else(|| Error::data_in(name.clone(), "file ends inside its two header rows"))?
                    .to_string();
                let axes = cells_of(&axis_line);
                if first_cells.first().is_none_or(|c| c != "sensor")
                    || axes.first().is_none_or(|c| c != "axis")
                {
                    return Err(Error::data_at(
                        name.clone(),
                        1,
                        "expected gaitmap's header rows `sensor,…` and `axis,…`",
                    ));
                }
                let mut sensors: Vec<&str> = first_cells[1..].iter().map(|s| s.as_str()).collect();
                sensors.dedup();
                let mut uniq: Vec<&str> = Vec::new();
                for s in sensors {
                    if !uniq.contains(&s) {
                        uniq.push(s);
                    }
                }
                let sensor = match (&o.sensor, uniq.as_slice()) {
                    (Some(s), _) if uniq.contains(&s.as_str()) => s.clone(),
                    (Some(s), _) => {
                        let m = format!(
                            "the sensor row has no sensor `{s}` (--sensor); it has: {}",
                            uniq.join(", ")
                        );
                        return Err(Error::data_at(name.clone(), 1, m)); // the header (corrupted?), exit 1
                    }
                    (None, [one]) => one.to_string(),
                    (None, _) => {
                        return Err(usage_at(format!(
                            "the file holds several sensors: choose one with --sensor ({})",
                            uniq.join(", ")
                        )));
                    }
                };
                let mut found: Vec<(&'static str, usize)> = vec![("index", 0)];
                for (j, (s, a)) in first_cells.iter().zip(&axes).enumerate().skip(1) {
                    if *s == sensor
                        && let Some(r) = role_of(a)
                    {
                        found.push((r, j));
                    }
                }
                build_map(&found, &format!("sensor `{sensor}`"), need_acc)
                    .map_err(|m| Error::data_in(name.clone(), m))?
            }
            Layout::Vendor(Vendor::NexusDevices) => {
                let d = crate::imu_vendor::nexus_devices_head(&mut lines, o)?;
                width = Some(d.width);
                header_line = d.header_line;
                file_rate = Some(d.rate);
                file_units = Some((d.units, d.units_line));
                units_of = d.map.roles();
                stop_at_blank = true;
                d.map
            }
            _ => {
                let (comment, units_follow, starts) = match layout {
                    Layout::Vendor(v) => {
                        (v.comment().or(o.comment.as_deref()), v.units_row_follows(), v.header_starts())
                    }
                    _ => (o.comment.as_deref(), false, None),
                };
                let head = read_table_head(&mut lines, o, comment, units_follow, starts)?;
                delim = head.delim;
                header_line = head.header_line;
                let header = head.header.as_deref();
                width = header.map(|h| h.len());
                let mut map = match (&o.columns, layout, header) {
                    (Some(spec), _, _) => ColumnSpec(spec).resolve(header, need_acc).map_err(Error::usage)?,
                    (None, Layout::Vendor(v), Some(h)) => {
                        let r = crate::imu_vendor::map_columns(v, h, need_acc)
                            .map_err(|m| Error::data_at(name.clone(), head.header_line, m))?;
                        vendor_units = r.units;
                        file_rate = crate::imu_vendor::rate_from_comments(&head.comments);
                        r.map
                    }
                    (None, _, Some(h)) => auto_map(h, need_acc)
                        .map_err(|m| Error::data_at(name.clone(), head.header_line, m))?,
                    (None, _, None) => {
                        return Err(Error::usage(format!(
                            "{name}: no header row: name the columns with --columns"
                        )));
                    }
                };
                if let Some(tn) = &o.time {
                    let h = header.ok_or_else(|| Error::usage("--time NAME needs a header row"))?;
                    map.t = Some(
                        h.iter()
                            .position(|c| c == tn)
                            .ok_or_else(|| usage_at(format!("--time: no column `{tn}`")))?,
                    );
                }
                if let Some(u) = head.units {
                    units_of = map.roles();
                    file_units = Some((u, head.units_line));
                }
                map
            }
        };
        let vendor = matches!(layout, Layout::Vendor(_));
        if vendor && o.rate.is_some() && map.t.is_some() {
            // A vendor export's own clock is replaced by the sample count at --rate.
            map.t = None;
            if layout != Layout::Vendor(Vendor::Xsens) && layout != Layout::Vendor(Vendor::XsensDot) {
                map.index = None;
            }
        }
        let rate = o.rate.or(file_rate);
        if !vendor && map.t.is_some() && o.rate.is_some() {
            return Err(Error::usage("give either a time column or --rate, not both"));
        }
        let xsens_clock = matches!(layout, Layout::Vendor(Vendor::Xsens | Vendor::XsensDot));
        if map.t.is_none() && rate.is_none() {
            let hint = match layout {
                Layout::Gaitmap => " (gaitmap's example data: 204.8)",
                Layout::Imucal => {
                    " (imucal's annotated_session.csv: 204.8, example_ferraris_session.csv: 102.4)"
                }
                _ => "",
            };
            return Err(usage_at(format!(
                "the file has no time column: pass --rate HZ{hint} or --time NAME"
            )));
        }
        if let Some(r) = rate
            && !(r.is_finite() && r > 0.0)
        {
            return Err(Error::usage(format!("--rate must be > 0 Hz, got {r}")));
        }
        let (dacc, dgyr, dmag) = match layout {
            // gaitmap and imucal write m/s² and deg/s.
            Layout::Gaitmap | Layout::Imucal => {
                (Unit::Scale(1.0), Unit::parse_gyr("dps").unwrap_or(Unit::Counts), Unit::Scale(1.0))
            }
            Layout::Vendor(v) => v.default_units(),
            Layout::Generic => (Unit::Scale(1.0), Unit::Scale(1.0), Unit::Scale(1.0)),
        };
        // Units: the flag, else the file's units row or header, else the layout's default.
        let mut k = Factors {
            acc: [o.acc.unwrap_or(dacc).factor(); 3],
            gyr: [o.gyr.unwrap_or(dgyr).factor(); 3],
            mag: [o.mag.unwrap_or(dmag).factor(); 3],
            time_div: if o.time_div > 0.0 { o.time_div } else { 1.0 },
            acc_file: false,
            gyr_file: false,
        };
        for (role, u, col) in &vendor_units.0 {
            k.apply(role, u, o)
                .map_err(|m| Error::data_at(name.clone(), header_line, format!("column `{col}`: {m}")))?;
        }
        if let Some((cells, line)) = &file_units {
            for (j, role) in &units_of {
                let u = cells.get(*j).map(|s| s.trim()).unwrap_or("");
                if u.is_empty() {
                    if vendor && *role != "t" {
                        return Err(Error::data_at(
                            name.clone(),
                            *line,
                            format!("column {} (`{role}`) has no unit in the units row", j + 1),
                        ));
                    }
                    continue;
                }
                k.apply(role, u, o).map_err(|m| {
                    Error::data_at(name.clone(), *line, format!("column {} (`{role}`): {m}", j + 1))
                })?;
            }
        }
        let Factors { acc: acc_k, gyr: gyr_k, mag: mag_k, mut time_div, acc_file, gyr_file } = k;
        let mut clock = Unwrap::default();
        if xsens_clock {
            clock.xsens = true;
        }
        if xsens_clock && map.t.is_some() {
            time_div = 1e6; // SampleTimeFine: µs ticks of a 1 MHz clock
            clock.modulus = Some(4294967296.0);
        }
        Ok(ImuCsv {
            lines,
            layout,
            acc_k,
            gyr_k,
            mag_k,
            acc_given: o.acc.is_some() || acc_file,
            gyr_given: o.gyr.is_some() || gyr_file,
            map,
            time_div,
            rate,
            regions: o.regions.clone(),
            row: 0,
            first: None,
            last_t: None,
            units_checked: false,
            cells: Vec::new(),
            width,
            delim,
            decimal_comma: o.decimal_comma,
            comment: match layout {
                Layout::Vendor(v) => v.comment().map(str::to_string).or(o.comment.clone()),
                _ => o.comment.clone(),
            },
            stop_at_blank,
            done: false,
            xsens_clock,
            clock,
            counter: Unwrap { xsens: true, ..Default::default() },
            last_counter: None,
            gaps: 0,
            missing: 0.0,
            warnings: Vec::new(),
        })
    }

    /// Warnings so far (each a line without the tool's name), drained.
    pub fn take_warnings(&mut self) -> Vec<String> {
        std::mem::take(&mut self.warnings)
    }

    /// Summary of the counter gaps, once the file is read.
    fn finish(&mut self) {
        if self.gaps > MAX_GAP_WARNINGS {
            self.warnings.push(format!(
                "{}: warning: {} gaps in PacketCounter, {} samples missing in all (kept as time gaps)",
                self.lines.name(),
                self.gaps,
                self.missing
            ));
        }
    }

    /// The next sample in file order (`t` checked to increase unless `check_t` is off).
    fn next_raw(&mut self, check_t: bool) -> Result<Option<Sample>> {
        if self.done {
            return Ok(None);
        }
        let line = loop {
            match self.lines.next_line()? {
                None if self.row == 0 => {
                    return Err(Error::data_at(
                        self.lines.name().to_string(),
                        self.lines.line_no() + 1,
                        "no data rows after the header",
                    ));
                }
                None => {
                    self.done = true;
                    self.finish();
                    return Ok(None);
                }
                Some(l) if l.trim().is_empty() => {
                    if self.stop_at_blank {
                        if self.row == 0 {
                            return Err(Error::data_at(
                                self.lines.name().to_string(),
                                self.lines.line_no(),
                                "no data rows after the header",
                            ));
                        }
                        self.done = true;
                        self.finish();
                        return Ok(None);
                    }
                    continue;
                }
                Some(l) if self.comment.as_deref().is_some_and(|c| l.trim_start().starts_with(c)) => continue,
                Some(l) => break l,
            }
        };
        self.cells = cells_on(line, self.delim);
        let line_no = self.lines.line_no();
        let name = self.lines.name().to_string();
        let err = |m: String| Error::data_at(name.clone(), line_no, m);
        if !self.lines.terminated() {
            return Err(err("the file ends inside this row (no newline after it): cut short?".into()));
        }
        if let Some(w) = self.width
            && self.cells.len() < w
        {
            return Err(err(format!("row has {} cells, the header has {w} columns", self.cells.len())));
        }
        if self.xsens_clock
            && self.row == 0
            && let Some(j) = self.map.t
            && self.cells.get(j).is_none_or(|c| c.is_empty() || c.eq_ignore_ascii_case("nan"))
        {
            // MT Manager leaves SampleTimeFine empty (or writes NaN, MT Manager 2022) when it
            // was not recorded: time from PacketCounter at the file's update rate.
            match (self.map.index, self.rate) {
                (Some(_), Some(_)) => {
                    self.map.t = None;
                    self.clock = Unwrap { xsens: true, ..Default::default() };
                }
                _ => {
                    // A missing flag, not bad data: exit 2 like the other "pass --rate".
                    return Err(Error::usage(format!(
                        "{name}:{line_no}: SampleTimeFine is empty (or NaN) and the file states no update rate: pass --rate HZ (the sensor's output rate)"
                    )));
                }
            }
        }
        let cells = &self.cells;
        let dc = self.decimal_comma;
        let num = |j: usize, what: &str| -> Result<f64> {
            let c = cells.get(j).map(|s| s.as_str()).unwrap_or("");
            match number_dc(c, dc) {
                Ok(Some(x)) if x.is_finite() => Ok(x),
                Ok(Some(_)) => Err(err(format!("{what} is not finite (`{}`)", short(c)))),
                Ok(None) => Err(err(format!("{what} is empty (column {})", j + 1))),
                Err(m) => Err(err(format!("{what}: {m}"))),
            }
        };
        let m = &self.map;
        let v3 = |c: [usize; 3], p: &str, k: [f64; 3]| -> Result<[f64; 3]> {
            Ok([
                num(c[0], &format!("{p}_x"))? * k[0],
                num(c[1], &format!("{p}_y"))? * k[1],
                num(c[2], &format!("{p}_z"))? * k[2],
            ])
        };
        let acc = match m.acc {
            Some(c) => Some(v3(c, "acc", self.acc_k)?),
            None => None,
        };
        let gyr = v3(m.gyr, "gyr", self.gyr_k)?;
        let mag = match m.mag {
            Some(c) => Some(v3(c, "mag", self.mag_k)?),
            None => None,
        };
        if !self.units_checked {
            self.units_checked = true;
            if let Some(acc) = acc {
                let n = (acc[0] * acc[0] + acc[1] * acc[1] + acc[2] * acc[2]).sqrt();
                if !self.acc_given && n > 10.0 * G {
                    return Err(err(format!(
                        "|acc| = {n:.0} in the first sample: these look like raw counts, not m/s²; pass --acc-unit counts (or g, m/s2){}",
                        if self.gyr_given { "" } else { " and --gyr-unit" }
                    )));
                }
            }
        }
        let counter_raw = match m.counter {
            Some(j) => Some(num(j, "PacketCounter")?),
            None => None,
        };
        // t = (raw − first raw) / div: division by the exact count of units per second
        // (1000 for ms, the rate for an index) is correctly rounded, a product is not.
        let (key, div) = match (m.t, m.index) {
            (Some(j), _) => (num(j, "time")?, self.time_div),
            (None, Some(j)) => (num(j, "sample index")?, self.rate.unwrap_or(1.0)),
            (None, None) => (self.row as f64, self.rate.unwrap_or(1.0)),
        };
        let key =
            if self.xsens_clock && (m.t.is_some() || m.index.is_some()) { self.clock.push(key) } else { key };
        let first = *self.first.get_or_insert(key);
        let t = (key - first) / div;
        if let Some(raw) = counter_raw {
            let c = self.counter.push(raw);
            if let Some(p) = self.last_counter
                && c - p > 1.0
            {
                self.gaps += 1;
                self.missing += c - p - 1.0;
                if self.gaps <= MAX_GAP_WARNINGS {
                    let gap = self
                        .last_t
                        .map(|lt| format!(", kept as a {:.6} s time gap", t - lt))
                        .unwrap_or_default();
                    self.warnings.push(format!(
                        "{name}:{line_no}: warning: PacketCounter jumps to {raw}: {} samples missing{gap} (not renumbered)",
                        c - p - 1.0
                    ));
                }
            }
            self.last_counter = Some(c);
        }
        if check_t {
            if let Some(prev) = self.last_t
                && t <= prev
            {
                let what = if t == prev { "repeats" } else { "goes back from" };
                let hint = if self.layout == Layout::Vendor(Vendor::Shimmer) {
                    " (a Unix timestamp is the host's clock at ms resolution: pass --rate HZ to time samples by their count)"
                } else {
                    ""
                };
                return Err(err(format!("time t = {t} s {what} the previous sample's {prev} s{hint}")));
            }
            self.last_t = Some(t);
        }
        let pose = match m.pose {
            Some(j) => {
                let c = self.cells.get(j).map(|s| s.as_str()).unwrap_or("");
                if c.is_empty() {
                    None
                } else {
                    Some(region_to_pose(c).ok_or_else(|| {
                        err(format!("unknown region `{}` (x_p, x_a, …, x_rot, …)", short(c)))
                    })?)
                }
            }
            None => self.regions.as_ref().and_then(|r| r.pose(self.row)),
        };
        self.row += 1;
        Ok(Some(Sample { t, acc, gyr, mag, pose, line: line_no, key }))
    }

    /// The next sample; `t` must strictly increase.
    pub fn next_sample(&mut self) -> Result<Option<Sample>> {
        self.next_raw(true)
    }

    /// Every sample sorted by the sample index (imucal's annotated sessions list their
    /// regions one after another, not in time order); a repeated index is an error.
    pub fn read_sorted(&mut self) -> Result<Vec<Sample>> {
        let mut v = Vec::new();
        while let Some(s) = self.next_raw(false)? {
            v.push(s);
        }
        v.sort_by(|a, b| a.key.total_cmp(&b.key));
        // Time from the earliest sample, not from the file's first row.
        let div = if self.map.t.is_some() { self.time_div } else { self.rate.unwrap_or(1.0) };
        let k0 = v.first().map(|s| s.key).unwrap_or(0.0);
        for s in &mut v {
            s.t = (s.key - k0) / div;
        }
        for w in v.windows(2) {
            if w[1].key == w[0].key {
                return Err(Error::data_at(
                    self.lines.name().to_string(),
                    w[1].line,
                    format!("sample index {} repeats (also on line {})", w[1].key, w[0].line),
                ));
            }
        }
        Ok(v)
    }

    pub fn layout(&self) -> Layout {
        self.layout
    }

    pub fn has_mag(&self) -> bool {
        self.map.mag.is_some()
    }
}

#[cfg(test)]
mod tests;
