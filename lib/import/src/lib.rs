//! Importers: real recordings (C3D, Vicon Nexus CSV, BROAD .mat, gaitmap and imucal CSV,
//! generic IMU CSV) into the stream schema of `docs/schema.md`.
//!
//! `mocap-import FILE` writes `{"t", "markers": {name: [x,y,z] m | null}}` per frame (or
//! `ref_q`/`ref_pos` for rigid-body pose files); `imu-import FILE` writes
//! `{"t", "acc", "gyr", "mag"?, "pose"?}` per sample. `t` is in seconds from the file's
//! first frame. See `docs/mocap-import.md` and `docs/imu-import.md`.

pub mod c3d;
pub mod csv;
pub mod imu_csv;
pub mod markers;
pub mod mat;
pub mod nexus_csv;

use std::fs::File;
use std::io::{BufReader, Read, Write};
use std::path::{Path, PathBuf};

use csv::Lines;
use imu_csv::{CsvOptions, ImuCsv, Layout, Regions, Unit};
use imutraj_core::error::{Error, Result};
use imutraj_core::stream::{Record, Writer};
use markers::MarkerSet;
use nexus_csv::MarkerCsv;

/// Formats `mocap-import` reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MocapFormat {
    C3d,
    NexusCsv,
    MarkerCsv,
    BroadMat,
}

/// `--format` of the tool: the error is a usage error naming the known formats.
impl std::str::FromStr for MocapFormat {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        Self::parse(s)
    }
}

impl MocapFormat {
    pub const NAMES: &'static [&'static str] = &["c3d", "nexus-csv", "marker-csv", "broad-mat"];

    pub fn parse(s: &str) -> Result<Self> {
        Ok(match s {
            "c3d" => MocapFormat::C3d,
            "nexus-csv" => MocapFormat::NexusCsv,
            "marker-csv" | "gaitmap-mocap" => MocapFormat::MarkerCsv,
            "broad-mat" | "mat" => MocapFormat::BroadMat,
            _ => {
                return Err(Error::usage(format!(
                    "--format: unknown format `{s}` ({})",
                    Self::NAMES.join(", ")
                )));
            }
        })
    }
}

/// Formats `imu-import` reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImuFormat {
    Csv,
    Gaitmap,
    Imucal,
    BroadMat,
}

/// `--format` of the tool: the error is a usage error naming the known formats.
impl std::str::FromStr for ImuFormat {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        Self::parse(s)
    }
}

impl ImuFormat {
    pub const NAMES: &'static [&'static str] = &["csv", "gaitmap", "imucal", "broad-mat"];

    pub fn parse(s: &str) -> Result<Self> {
        Ok(match s {
            "csv" => ImuFormat::Csv,
            "gaitmap" => ImuFormat::Gaitmap,
            "imucal" => ImuFormat::Imucal,
            "broad-mat" | "mat" => ImuFormat::BroadMat,
            _ => {
                return Err(Error::usage(format!(
                    "--format: unknown format `{s}` ({})",
                    Self::NAMES.join(", ")
                )));
            }
        })
    }
}

/// What the first bytes of a file look like.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sniffed {
    C3d,
    Mat,
    Nexus,
    Gaitmap,
    MarkerCsv,
    Imucal,
    Csv,
    Unknown,
}

/// Guess a file's format from its first bytes, then from its extension.
pub fn sniff(head: &[u8], path: &Path) -> Sniffed {
    let ext = path.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase()).unwrap_or_default();
    if head.starts_with(b"MATLAB 5.0 MAT-file") {
        return Sniffed::Mat;
    }
    if head.len() >= 2 && head[1] == 0x50 && head[0] >= 1 && (ext == "c3d" || head.len() >= 512) {
        // C3D signature; a text file never starts with a control byte before 'P'.
        if head[0] < 0x20 || ext == "c3d" {
            return Sniffed::C3d;
        }
    }
    let text = head.strip_prefix(&[0xEF, 0xBB, 0xBF][..]).unwrap_or(head);
    let text = String::from_utf8_lossy(text);
    let mut lines = text.lines();
    let l1 = lines.next().unwrap_or("").trim();
    let l2 = lines.next().unwrap_or("").trim();
    let first_cell = l1.split(',').next().unwrap_or("").trim().to_ascii_lowercase();
    if first_cell == "trajectories" || first_cell == "devices" {
        return Sniffed::Nexus;
    }
    if first_cell == "sensor" && l2.starts_with("axis,") {
        return Sniffed::Gaitmap;
    }
    if l1.starts_with(',') && l2.to_ascii_lowercase().starts_with(",x,y,z") {
        return Sniffed::MarkerCsv;
    }
    let cells: Vec<String> = l1.split(',').map(|c| c.trim().to_ascii_lowercase()).collect();
    if cells.iter().any(|c| c == "part")
        || (cells.iter().any(|c| c == "n_samples") && cells.iter().any(|c| c == "acc_x"))
    {
        return Sniffed::Imucal;
    }
    match ext.as_str() {
        "c3d" => Sniffed::C3d,
        "mat" => Sniffed::Mat,
        "csv" | "txt" | "tsv" => Sniffed::Csv,
        _ => Sniffed::Unknown,
    }
}

fn head_of(path: &Path) -> Result<Vec<u8>> {
    let name = path.display().to_string();
    let mut f = File::open(path).map_err(|e| Error::io(name.clone(), &e))?;
    let mut head = vec![0u8; 4096];
    let mut n = 0;
    while n < head.len() {
        match f.read(&mut head[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) => return Err(Error::io(name, &e)),
        }
    }
    head.truncate(n);
    Ok(head)
}

fn lines_of(path: &Path) -> Result<Lines<BufReader<File>>> {
    let name = path.display().to_string();
    let f = File::open(path).map_err(|e| Error::io(name.clone(), &e))?;
    Ok(Lines::new(BufReader::with_capacity(1 << 16, f), name))
}

/// Flags of `mocap-import`.
#[derive(Debug, Clone, Default)]
pub struct MocapOptions {
    pub file: PathBuf,
    pub format: Option<MocapFormat>,
    pub markers: Option<String>,
    pub keep_prefix: bool,
    pub units: Option<String>,
    pub rate: Option<f64>,
}

/// `mocap-import`: the file as a mocap stream on `out`.
pub fn mocap_import<W: Write>(o: &MocapOptions, out: &mut Writer<W>) -> Result<()> {
    let path = o.file.as_path();
    let name = path.display().to_string();
    let format = match o.format {
        Some(f) => f,
        None => match sniff(&head_of(path)?, path) {
            Sniffed::C3d => MocapFormat::C3d,
            Sniffed::Nexus => MocapFormat::NexusCsv,
            Sniffed::MarkerCsv => MocapFormat::MarkerCsv,
            Sniffed::Mat => MocapFormat::BroadMat,
            s => {
                return Err(Error::data_in(
                    name,
                    format!(
                        "cannot tell the mocap format{}: pass --format ({})",
                        match s {
                            Sniffed::Gaitmap | Sniffed::Imucal =>
                                " (this looks like an IMU file: use imu-import)",
                            _ => "",
                        },
                        MocapFormat::NAMES.join(", ")
                    ),
                ));
            }
        },
    };
    let mut rec_buf = Vec::with_capacity(1024);
    let mut pts = Vec::new();
    match format {
        MocapFormat::C3d => {
            let f = File::open(path).map_err(|e| Error::io(name.clone(), &e))?;
            let mut r = c3d::Reader::new(BufReader::with_capacity(1 << 16, f))
                .map_err(|m| Error::data_in(name.clone(), m))?;
            let info = r.info().clone();
            let k = match &o.units {
                Some(u) => c3d::unit_factor(u)
                    .ok_or_else(|| Error::usage(format!("--units: unknown unit `{u}` (mm, cm or m)")))?,
                None if info.units.trim().is_empty() => 1000.0,
                None => info.units_per_metre().ok_or_else(|| {
                    Error::data_in(
                        name.clone(),
                        format!("POINT:UNITS is `{}`: pass --units mm|cm|m", info.units),
                    )
                })?,
            };
            let set = MarkerSet::new(&info.labels, o.keep_prefix, o.markers.as_deref())?;
            while r.next_frame(&mut pts).map_err(|m| Error::data_in(name.clone(), m))? {
                let t = (r.frame_index() - 1) as f64 / info.rate;
                write_markers(out, t, &set, &pts, k, &mut rec_buf)?;
            }
        }
        MocapFormat::NexusCsv | MocapFormat::MarkerCsv => {
            let lines = lines_of(path)?;
            let mut r = if format == MocapFormat::NexusCsv {
                MarkerCsv::nexus(lines, o.units.as_deref())?
            } else {
                MarkerCsv::two_row_header(lines, o.rate, o.units.as_deref())?
            };
            let set = MarkerSet::new(&r.labels, o.keep_prefix, o.markers.as_deref())?;
            let k = r.units_per_metre;
            while let Some(t) = r.next_frame(&mut pts)? {
                write_markers(out, t, &set, &pts, k, &mut rec_buf)?;
            }
        }
        MocapFormat::BroadMat => {
            let m = mat::Mat::open(path)?;
            let rate = m.scalar("sampling_rate")?;
            if !(rate.is_finite() && rate > 0.0) {
                return Err(Error::data_in(name, format!("sampling_rate is {rate}")));
            }
            let q = m.rows("opt_quat", 4, None)?;
            let p = m.rows("opt_pos", 3, Some(q.len()))?;
            let mv = movement_of(&m, q.len())?;
            for (i, (q, p)) in q.iter().zip(&p).enumerate() {
                let mut r = Record::new();
                r.set("t", &(i as f64 / rate));
                let qv = q.iter().all(|x| x.is_finite()).then(|| {
                    let s = if q[0] < 0.0 { -1.0 } else { 1.0 };
                    [s * q[0], s * q[1], s * q[2], s * q[3]]
                });
                let pv = p.iter().all(|x| x.is_finite()).then(|| [p[0], p[1], p[2]]);
                r.set("ref_q", &qv);
                r.set("ref_pos", &pv);
                if let Some(mv) = &mv {
                    r.set("movement", &mv[i]);
                }
                out.write(&r)?;
            }
        }
    }
    out.flush()
}

fn movement_of(m: &mat::Mat, n: usize) -> Result<Option<Vec<Option<u32>>>> {
    if !m.has("movement") {
        return Ok(None);
    }
    let rows = m.rows("movement", 1, Some(n))?;
    let flags: Vec<f64> = rows.iter().map(|r| r[0]).collect();
    Ok(Some(mat::movement_index(&flags)))
}

fn write_markers<W: Write>(
    out: &mut Writer<W>,
    t: f64,
    set: &MarkerSet,
    pts: &[Option<[f64; 3]>],
    k: f64,
    buf: &mut Vec<u8>,
) -> Result<()> {
    let mut r = Record::new();
    r.set("t", &t);
    set.json(pts, k, buf);
    r.set_raw("markers", std::str::from_utf8(buf).unwrap_or("null"));
    out.write(&r)
}

/// Flags of `imu-import`.
#[derive(Debug, Clone, Default)]
pub struct ImuOptions {
    pub file: PathBuf,
    pub format: Option<ImuFormat>,
    pub columns: Option<String>,
    pub time: Option<String>,
    pub time_unit: Option<String>,
    pub rate: Option<f64>,
    pub acc_unit: Option<String>,
    pub gyr_unit: Option<String>,
    pub mag_unit: Option<String>,
    pub regions: Option<PathBuf>,
    pub sensor: Option<String>,
}

/// `imu-import`: the file as an IMU stream on `out`.
pub fn imu_import<W: Write>(o: &ImuOptions, out: &mut Writer<W>) -> Result<()> {
    let path = o.file.as_path();
    let name = path.display().to_string();
    let format = match o.format {
        Some(f) => f,
        None => match sniff(&head_of(path)?, path) {
            Sniffed::Gaitmap => ImuFormat::Gaitmap,
            Sniffed::Imucal => ImuFormat::Imucal,
            Sniffed::Mat => ImuFormat::BroadMat,
            Sniffed::Csv => ImuFormat::Csv,
            s => {
                return Err(Error::data_in(
                    name,
                    format!(
                        "cannot tell the IMU format{}: pass --format ({})",
                        match s {
                            Sniffed::C3d | Sniffed::Nexus | Sniffed::MarkerCsv =>
                                " (this looks like a mocap file: use mocap-import)",
                            _ => "",
                        },
                        ImuFormat::NAMES.join(", ")
                    ),
                ));
            }
        },
    };
    if format == ImuFormat::BroadMat {
        return broad_imu(o, &name, out);
    }
    let regions = match &o.regions {
        Some(p) => {
            let v: serde_json::Value = imutraj_core::cli::read_json(p)?;
            Some(Regions::from_json(&p.display().to_string(), &v)?)
        }
        None => None,
    };
    let time_div = match o.time_unit.as_deref() {
        None | Some("s") => 1.0,
        Some("ms") => 1e3,
        Some("us") | Some("µs") => 1e6,
        Some("ns") => 1e9,
        Some(u) => return Err(Error::usage(format!("--time-unit: unknown unit `{u}` (s, ms, us, ns)"))),
    };
    let unit = |s: &Option<String>,
                f: fn(&str) -> std::result::Result<Unit, String>|
     -> Result<Option<Unit>> { s.as_deref().map(f).transpose().map_err(Error::usage) };
    let co = CsvOptions {
        columns: o.columns.clone(),
        time: o.time.clone(),
        time_div,
        rate: o.rate,
        acc: unit(&o.acc_unit, Unit::acc)?,
        gyr: unit(&o.gyr_unit, Unit::gyr)?,
        mag: unit(&o.mag_unit, Unit::mag)?,
        regions,
        sensor: o.sensor.clone(),
    };
    if o.sensor.is_some() && format != ImuFormat::Gaitmap {
        return Err(Error::usage("--sensor applies to gaitmap files only"));
    }
    let layout = match format {
        ImuFormat::Gaitmap => Layout::Gaitmap,
        ImuFormat::Imucal => Layout::Imucal,
        _ => Layout::Generic,
    };
    let mut r = ImuCsv::new(lines_of(path)?, layout, &co)?;
    if layout == Layout::Imucal {
        for s in r.read_sorted()? {
            write_sample(out, &s)?;
        }
    } else {
        while let Some(s) = r.next_sample()? {
            write_sample(out, &s)?;
        }
    }
    out.flush()
}

fn write_sample<W: Write>(out: &mut Writer<W>, s: &imu_csv::Sample) -> Result<()> {
    let mut r = Record::new();
    r.set("t", &s.t);
    r.set("acc", &s.acc);
    r.set("gyr", &s.gyr);
    if let Some(m) = &s.mag {
        r.set("mag", m);
    }
    if let Some(p) = s.pose {
        r.set("pose", p);
    }
    out.write(&r)
}

fn broad_imu<W: Write>(o: &ImuOptions, name: &str, out: &mut Writer<W>) -> Result<()> {
    if o.columns.is_some()
        || o.time.is_some()
        || o.rate.is_some()
        || o.regions.is_some()
        || o.sensor.is_some()
    {
        return Err(Error::usage(
            "--columns, --time, --rate, --regions and --sensor do not apply to .mat files",
        ));
    }
    let m = mat::Mat::open(&o.file)?;
    let rate = m.scalar("sampling_rate")?;
    if !(rate.is_finite() && rate > 0.0) {
        return Err(Error::data_in(name, format!("sampling_rate is {rate}")));
    }
    let acc = m.rows("imu_acc", 3, None)?;
    let n = acc.len();
    let gyr = m.rows("imu_gyr", 3, Some(n))?;
    let mag = if m.has("imu_mag") { Some(m.rows("imu_mag", 3, Some(n))?) } else { None };
    let mv = movement_of(&m, n)?;
    let k = |u: &Option<String>, f: fn(&str) -> std::result::Result<Unit, String>| -> Result<f64> {
        Ok(u.as_deref().map(f).transpose().map_err(Error::usage)?.map(Unit::factor).unwrap_or(1.0))
    };
    let (ka, kg, km) = (k(&o.acc_unit, Unit::acc)?, k(&o.gyr_unit, Unit::gyr)?, k(&o.mag_unit, Unit::mag)?);
    for i in 0..n {
        let v3 = |rows: &[Vec<f64>], k: f64, what: &str| -> Result<[f64; 3]> {
            let r = &rows[i];
            let v = [r[0] * k, r[1] * k, r[2] * k];
            if v.iter().all(|x| x.is_finite()) {
                Ok(v)
            } else {
                Err(Error::data_in(name, format!("{what} row {} is not finite", i + 1)))
            }
        };
        let mut r = Record::new();
        r.set("t", &(i as f64 / rate));
        r.set("acc", &v3(&acc, ka, "imu_acc")?);
        r.set("gyr", &v3(&gyr, kg, "imu_gyr")?);
        if let Some(mag) = &mag {
            r.set("mag", &v3(mag, km, "imu_mag")?);
        }
        if let Some(mv) = &mv {
            r.set("movement", &mv[i]);
        }
        out.write(&r)?;
    }
    out.flush()
}

#[cfg(test)]
mod tests;

#[cfg(test)]
mod mutation_tests;
