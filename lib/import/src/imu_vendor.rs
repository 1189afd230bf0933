//! Vendor IMU CSV exports: the column names, units and clocks of each device's own export,
//! so that a lab's files import with `--format NAME` (or detected from their first lines)
//! instead of a hand-written `--columns` list. The rows are read by [`crate::imu_csv`].
//!
//! | preset | layout | units | time |
//! |---|---|---|---|
//! | `xsens` (MT Manager export) | `//` comment lines, tab (or `,`) delimited, `PacketCounter`, `SampleTimeFine`, `Acc_X`…, `Gyr_X`…, `Mag_X`… | m/s², **rad/s**, a.u. (MTw Awinda User Manual, output table) | `SampleTimeFine` µs ticks, 32-bit wrap; when empty, `PacketCounter` / `// Update Rate:` |
//! | `xsens-dot` (Xsens DOT CSV) | `sep=,`, metadata lines (`DeviceTag:,…`, `OutputRate:,60Hz,…`), blank line, same names, comma delimited | m/s², **deg/s**, a.u. ≈ 40 µT (DOT User Manual XD0502P §4.2.2, Table 9) | `SampleTimeFine` µs, wraps at 2^32 (§4.2.5) |
//! | `shimmer` (Consensys CSV) | `"sep=X"` line, signal-name row, units row | from the units row (`m/(s^2)`, `deg/s`, `local_flux`, `mSecs`, `ms`) | `…_Timestamp_CAL` (device clock), else `…_Timestamp_Unix_CAL` |
//! | `blue-trident` (Capture.U CSV) | `unix_timestamp_microsec,time_s,ax_m/s/s,…,gx_deg/s,…` (magnetometer `mx_microT` …) | from the column names | `time_s` |
//! | `nexus-devices` (Vicon Nexus CSV `Devices` block) | `Devices`, rate, device-name row, column row, units row | from the units row | sample count / the block's rate |
//!
//! `PacketCounter` gaps are reported (`warning: PacketCounter jumps …: N samples missing`)
//! and kept as time gaps: samples are never renumbered. Xsens' magnetometer arbitrary unit
//! is normalised to the field of Xsens' calibration lab ("approximately 40 uT"), written × 40
//! µT; only the field's direction is used downstream (orient normalises it).
//!
//! Shimmer: of the calibrated (`_CAL`) columns the low-noise accelerometer (`Accel_LN`) is
//! preferred to the wide-range one (`Accel_WR`); uncalibrated (`_RAW`/`_UNCAL`) columns are
//! not read (name them with `--columns` and `--acc-unit counts` to import them).

use std::io::BufRead;

use imutraj_core::error::{Error, Result};

use crate::csv::{Lines, short, split};
use crate::imu_csv::{ColumnMap, CsvOptions, Unit, XSENS_AU_UT, build_map, role_of, sep_line};

/// A vendor's CSV export.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Vendor {
    /// Xsens MT Manager export (MTw, MTi): gyroscope rad/s.
    Xsens,
    /// Xsens DOT CSV: gyroscope deg/s.
    XsensDot,
    /// Shimmer Consensys CSV.
    Shimmer,
    /// Vicon Blue Trident, Capture.U CSV export.
    BlueTrident,
    /// IMU channels of a Vicon Nexus CSV `Devices` block.
    NexusDevices,
}

impl Vendor {
    /// Comment prefix of the export.
    pub fn comment(self) -> Option<&'static str> {
        match self {
            Vendor::Xsens | Vendor::XsensDot => Some("//"),
            _ => None,
        }
    }

    /// The header row starts with this cell: lines before it are metadata (the Xsens DOT
    /// logger writes `DeviceTag:,…`, `OutputRate:,60Hz,…`, … lines after `sep=,`).
    pub fn header_starts(self) -> Option<&'static str> {
        match self {
            Vendor::Xsens | Vendor::XsensDot => Some("PacketCounter"),
            _ => None,
        }
    }

    /// Whether a units row follows the header row.
    pub fn units_row_follows(self) -> bool {
        matches!(self, Vendor::Shimmer)
    }

    /// Default (acc, gyr, mag) units when the file states none.
    pub fn default_units(self) -> (Unit, Unit, Unit) {
        let deg = Unit::Scale(std::f64::consts::PI / 180.0);
        match self {
            Vendor::Xsens => (Unit::Scale(1.0), Unit::Scale(1.0), Unit::Scale(XSENS_AU_UT)),
            Vendor::XsensDot => (Unit::Scale(1.0), deg, Unit::Scale(XSENS_AU_UT)),
            _ => (Unit::Scale(1.0), Unit::Scale(1.0), Unit::Scale(1.0)),
        }
    }
}

/// Units stated in column names: (role, unit, column name).
#[derive(Debug, Clone, Default)]
pub struct Units(pub Vec<(&'static str, String, String)>);

/// Columns of a vendor header row.
pub struct Mapped {
    pub map: ColumnMap,
    pub units: Units,
}

/// Map a vendor's header row to channel roles.
pub fn map_columns(v: Vendor, header: &[String], need_acc: bool) -> std::result::Result<Mapped, String> {
    let mut units = Units::default();
    let mut found: Vec<(&'static str, usize)> = Vec::new();
    match v {
        Vendor::Xsens | Vendor::XsensDot => {
            for (j, h) in header.iter().enumerate() {
                let l = h.to_ascii_lowercase();
                if l == "packetcounter" {
                    found.push(("index", j));
                    found.push(("counter", j));
                } else if l == "sampletimefine" {
                    found.push(("t", j));
                } else if let Some(r) = role_of(h)
                    .filter(|r| r.starts_with("acc") || r.starts_with("gyr") || r.starts_with("mag"))
                {
                    found.push((r, j));
                }
            }
        }
        Vendor::Shimmer => {
            let mut best: Vec<(&'static str, u8, usize)> = Vec::new();
            for (j, h) in header.iter().enumerate() {
                if let Some((r, p)) = shimmer_role(h) {
                    match best.iter_mut().find(|b| b.0 == r) {
                        Some(b) if p < b.1 => *b = (r, p, j),
                        Some(_) => {}
                        None => best.push((r, p, j)),
                    }
                }
            }
            found.extend(best.iter().map(|&(r, _, j)| (r, j)));
            let has = |p: &str| found.iter().any(|(r, _)| r.starts_with(p));
            for (p, sig, flag) in [("acc", "accel", "--acc-unit"), ("gyr", "gyro", "--gyr-unit")] {
                if (p == "gyr" || need_acc) && !has(p) {
                    let raw: Vec<&String> = header
                        .iter()
                        .filter(|h| {
                            let l = h.to_ascii_lowercase();
                            l.contains(sig) && (l.ends_with("_raw") || l.ends_with("_uncal"))
                        })
                        .collect();
                    if let Some(r) = raw.first() {
                        return Err(format!(
                            "only uncalibrated {sig} columns (`{r}`): export calibrated (_CAL) data from Consensys, or name the columns with --columns and {flag} counts"
                        ));
                    }
                }
            }
        }
        Vendor::BlueTrident => {
            for (j, h) in header.iter().enumerate() {
                let Some((sig, unit)) = h.trim().split_once('_') else { continue };
                let role = match sig.to_ascii_lowercase().as_str() {
                    "time" => "t",
                    "ax" => "acc_x",
                    "ay" => "acc_y",
                    "az" => "acc_z",
                    "gx" => "gyr_x",
                    "gy" => "gyr_y",
                    "gz" => "gyr_z",
                    "mx" => "mag_x",
                    "my" => "mag_y",
                    "mz" => "mag_z",
                    _ => continue,
                };
                found.push((role, j));
                units.0.push((role, unit.to_string(), h.clone()));
            }
        }
        Vendor::NexusDevices => return Err("internal: the Devices block has its own header reader".into()),
    }
    let map = build_map(&found, "header", need_acc)?;
    Ok(Mapped { map, units })
}

/// Role and preference (lower first) of a Shimmer Consensys column: calibrated signals
/// after the device prefix (`Shimmer_40AC_Accel_LN_X_CAL` → `acc_x`).
fn shimmer_role(h: &str) -> Option<(&'static str, u8)> {
    let l = h.trim().to_ascii_lowercase();
    let base = l.strip_suffix("_cal")?;
    const T: &[(&str, &str, u8)] = &[
        ("accel_ln_x", "acc_x", 0),
        ("accel_ln_y", "acc_y", 0),
        ("accel_ln_z", "acc_z", 0),
        ("accel_wr_x", "acc_x", 1),
        ("accel_wr_y", "acc_y", 1),
        ("accel_wr_z", "acc_z", 1),
        ("accel_x", "acc_x", 2),
        ("accel_y", "acc_y", 2),
        ("accel_z", "acc_z", 2),
        ("gyro_x", "gyr_x", 0),
        ("gyro_y", "gyr_y", 0),
        ("gyro_z", "gyr_z", 0),
        ("mag_x", "mag_x", 0),
        ("mag_y", "mag_y", 0),
        ("mag_z", "mag_z", 0),
        ("timestamp", "t", 0),
        ("timestamp_unix", "t", 1),
        ("timestampsync_unix", "t", 2),
    ];
    T.iter()
        .find(|(p, _, _)| base == *p || (base.ends_with(p) && base[..base.len() - p.len()].ends_with('_')))
        .map(|&(_, r, p)| (r, p))
}

/// The rate an Xsens file states before its header: MT Manager `// Update Rate: 100.0Hz`,
/// the DOT logger `OutputRate:,60Hz,,,…`.
pub fn rate_from_comments(comments: &[String]) -> Option<f64> {
    comments.iter().find_map(|c| {
        let (_, rest) = c.split_once("Update Rate:").or_else(|| c.split_once("OutputRate:"))?;
        let v = rest.trim().trim_start_matches(',').split(',').next().unwrap_or("").trim();
        let v = v.trim_end_matches("Hz").trim_end_matches("hz").trim();
        v.parse::<f64>().ok().filter(|r| r.is_finite() && *r > 0.0)
    })
}

/// The header of a Nexus CSV `Devices` block.
pub struct DevicesHead {
    pub map: ColumnMap,
    pub width: usize,
    pub rate: f64,
    pub header_line: usize,
    pub units: Vec<String>,
    pub units_line: usize,
}

/// Channel role of a Nexus device column: `ACCX`, `Accel_X`, `GYROX`, `MagX`, or a bare
/// `X`/`Y`/`Z` under an output named `… Accelerometer` / `Gyroscope` / `Magnetometer`.
/// (A force plate's `Mx` is a moment: bare `M` is not a magnetometer here.)
fn nexus_role(column: &str, output: &str) -> Option<&'static str> {
    let c: String = column
        .chars()
        .filter(|c| !matches!(c, '_' | ' ' | '-' | '.'))
        .collect::<String>()
        .to_ascii_lowercase();
    let axis = |rest: &str| match rest {
        "x" => Some(0),
        "y" => Some(1),
        "z" => Some(2),
        _ => None,
    };
    let names = [
        (["accelerometer", "accel", "acc"], ["acc_x", "acc_y", "acc_z"]),
        (["gyroscope", "gyro", "gyr"], ["gyr_x", "gyr_y", "gyr_z"]),
        (["magnetometer", "magneto", "mag"], ["mag_x", "mag_y", "mag_z"]),
    ];
    for (pre, roles) in names {
        for p in pre {
            if let Some(a) = c.strip_prefix(p).and_then(axis) {
                return Some(roles[a]);
            }
        }
    }
    let a = axis(&c)?;
    let o = output.to_ascii_lowercase();
    if o.contains("high") {
        return None; // Blue Trident high-g accelerometer: the low-g one is the IMU's
    }
    if o.contains("accel") {
        Some(["acc_x", "acc_y", "acc_z"][a])
    } else if o.contains("gyro") || o.contains("angular") {
        Some(["gyr_x", "gyr_y", "gyr_z"][a])
    } else if o.contains("magnet") {
        Some(["mag_x", "mag_y", "mag_z"][a])
    } else {
        None
    }
}

fn cells(line: &str) -> Vec<String> {
    let mut v = Vec::new();
    split(line, &mut v);
    v.into_iter().map(|c| c.into_owned()).collect()
}

/// Read the five header lines of the `Devices` block and pick the IMU device.
pub fn nexus_devices_head<R: BufRead>(lines: &mut Lines<R>, o: &CsvOptions) -> Result<DevicesHead> {
    let name = lines.name().to_string();
    loop {
        match lines.next_line()? {
            None => {
                return Err(Error::data_in(
                    name,
                    "no `Devices` block (not a Vicon Nexus CSV export with devices?)",
                ));
            }
            Some(l) if l.split(',').next().is_some_and(|c| c.trim().eq_ignore_ascii_case("devices")) => break,
            Some(_) => {}
        }
    }
    let mut next = |what: &str| -> Result<(String, usize)> {
        match lines.next_line()? {
            Some(l) => Ok((l.to_string(), lines.line_no())),
            None => Err(Error::data_in(
                name.clone(),
                format!("the file ends inside the Devices block header ({what})"),
            )),
        }
    };
    let (rate_l, rate_no) = next("rate")?;
    let (dev_l, _) = next("device names")?;
    let (col_l, header_line) = next("column names")?;
    let (units_l, units_line) = next("units")?;
    let rate_cell = cells(&rate_l).into_iter().next().unwrap_or_default();
    let rate = match crate::csv::number(&rate_cell) {
        Ok(Some(r)) if r.is_finite() && r > 0.0 => r,
        _ => {
            return Err(Error::data_at(
                name,
                rate_no,
                format!("expected the Devices block's rate in Hz, found `{}`", short(&rate_cell)),
            ));
        }
    };
    let devs = cells(&dev_l);
    let cols = cells(&col_l);
    let units = cells(&units_l);
    // Device names stand at the first column of each device output; carry them forward.
    let mut per_col: Vec<(String, String)> = Vec::with_capacity(cols.len());
    let mut cur = (String::new(), String::new());
    for j in 0..cols.len() {
        if let Some(d) = devs.get(j).filter(|d| !d.is_empty()) {
            cur = match d.split_once(" - ") {
                Some((a, b)) => (a.trim().to_string(), b.trim().to_string()),
                None => (d.trim().to_string(), String::new()),
            };
        }
        per_col.push(cur.clone());
    }
    let mut imus: Vec<String> = Vec::new();
    for (j, c) in cols.iter().enumerate() {
        let (dev, out) = &per_col[j];
        if let Some(r) = nexus_role(c, out)
            && (r.starts_with("acc") || r.starts_with("gyr"))
            && !imus.contains(dev)
        {
            imus.push(dev.clone());
        }
    }
    let device = match (&o.sensor, imus.as_slice()) {
        (_, []) => {
            return Err(Error::data_at(
                name,
                header_line,
                "the Devices block has no IMU device (no ACCX/GYROX columns, no Accelerometer/Gyroscope output)",
            ));
        }
        (Some(s), _) if imus.contains(s) => s.clone(),
        (Some(s), _) => {
            return Err(Error::usage(format!(
                "{name}: no IMU device `{s}` (--sensor) in the Devices block; it has: {}",
                imus.join(", ")
            )));
        }
        (None, [one]) => one.clone(),
        (None, _) => {
            return Err(Error::usage(format!(
                "{name}: the Devices block holds several IMUs: choose one with --sensor ({})",
                imus.join(", ")
            )));
        }
    };
    let found: Vec<(&'static str, usize)> = cols
        .iter()
        .enumerate()
        .filter(|(j, _)| per_col[*j].0 == device)
        .filter_map(|(j, c)| nexus_role(c, &per_col[j].1).map(|r| (r, j)))
        .collect();
    let map = build_map(&found, &format!("device `{device}`"), !o.gyro_only)
        .map_err(|m| Error::data_at(name.clone(), header_line, m))?;
    Ok(DevicesHead { map, width: cols.len(), rate, header_line, units, units_line })
}

/// The vendor format a file's first bytes show, where that is unambiguous; `Some(Err)`
/// for an Xsens export whose gyroscope unit cannot be told (MT Manager or DOT).
pub fn sniff(head: &[u8]) -> Option<std::result::Result<Vendor, String>> {
    let text = head.strip_prefix(&[0xEF, 0xBB, 0xBF][..]).unwrap_or(head);
    let text = String::from_utf8_lossy(text);
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let l1 = lines.next()?.trim_end();
    if l1.split(',').next().is_some_and(|c| c.trim().eq_ignore_ascii_case("devices")) {
        return Some(Ok(Vendor::NexusDevices));
    }
    if sep_line(l1).is_some() {
        let l2 = lines.next().unwrap_or("");
        if l2.starts_with("DeviceTag:") {
            return Some(Ok(Vendor::XsensDot)); // the DOT SDK logger's first metadata line
        }
        if l2.contains("_CAL") || l2.contains("Shimmer") {
            return Some(Ok(Vendor::Shimmer));
        }
        return None;
    }
    if l1.trim_start().starts_with("//") {
        let header = std::iter::once(l1).chain(lines).find(|l| !l.trim_start().starts_with("//"))?;
        if header.contains("PacketCounter") || header.contains("Acc_X") || header.contains("Gyr_X") {
            return Some(Ok(Vendor::Xsens));
        }
        return None;
    }
    if l1.contains("ax_m/s/s") || l1.contains("gx_deg/s") {
        return Some(Ok(Vendor::BlueTrident));
    }
    if l1.starts_with("PacketCounter") && (l1.contains("Gyr_X") || l1.contains("Acc_X")) {
        return Some(Err(
            "an Xsens export without MT Manager's `//` header lines: its gyroscope unit cannot be told (MT Manager writes rad/s, Xsens DOT deg/s): pass --format xsens or --format xsens-dot".into(),
        ));
    }
    None
}

#[cfg(test)]
mod tests;
