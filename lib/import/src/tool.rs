//! The bodies of `mocap-import` and `imu-import`: pick the format, read the file with its
//! reader module, write the stream.

use std::fs::File;
use std::io::{BufReader, Read, Write};
use std::path::Path;

use imutraj_core::error::{Error, Result};
use imutraj_core::stream::{Record, Writer};

use crate::csv::Lines;
use crate::imu_csv::{self, CsvOptions, ImuCsv, Layout, Regions, Unit};
use crate::markers::MarkerSet;
use crate::nexus_csv::MarkerCsv;
use crate::{ImuFormat, ImuOptions, MocapFormat, MocapOptions, Sniffed, c3d, mat, sniff};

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

/// Farthest a marker can be from the origin of a motion-capture volume, m: the largest
/// volumes are tens of metres across. Beyond it a C3D coordinate is a corrupted value (the
/// format has no checksum) or a wrong unit, warned about, not refused.
pub const MAX_MARKER_DISTANCE_M: f64 = 100.0;

/// `mocap-import`: the file as a mocap stream on `out`; warnings to stderr.
pub fn mocap_import<W: Write>(o: &MocapOptions, out: &mut Writer<W>) -> Result<()> {
    mocap_import_with(o, out, &mut |m| eprintln!("mocap-import: {m}"))
}

/// The marker names of a mocap file, sorted (`mocap-import --list`): what `--markers` and
/// `vicon-align --cluster` can name. Read from the first frame written, so only as much of
/// the file as that frame needs is converted.
pub fn list_markers(o: &MocapOptions) -> Result<Vec<String>> {
    /// Keeps the first line, then refuses more (the import stops as on a closed pipe).
    struct FirstLine(Vec<u8>);
    impl Write for FirstLine {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            if self.0.contains(&b'\n') {
                return Err(std::io::ErrorKind::BrokenPipe.into());
            }
            self.0.extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }
    let mut sink = FirstLine(Vec::new());
    let res = {
        let mut w = Writer::new(&mut sink, "<list>");
        mocap_import_with(o, &mut w, &mut |_| {}).and_then(|()| w.flush())
    };
    match res {
        Err(e) if e.kind != imutraj_core::error::Kind::BrokenPipe => return Err(e),
        _ => {}
    }
    let name = o.file.display().to_string();
    let line = sink.0.split(|&b| b == b'\n').next().unwrap_or_default();
    if line.is_empty() {
        return Err(Error::data_in(name, "no frame to list markers from"));
    }
    let v: serde_json::Value = serde_json::from_slice(line)
        .map_err(|e| Error::data_in(name.clone(), format!("first frame: {e}")))?;
    let Some(m) = v.get("markers").and_then(|m| m.as_object()) else {
        return Err(Error::data_in(
            name,
            "its frames carry no `markers` (a rigid-body pose or analog file?)",
        ));
    };
    Ok(m.keys().cloned().collect())
}

/// [`mocap_import`] with its warnings (each a line without the tool's name) to `warn`.
pub fn mocap_import_with<W: Write>(
    o: &MocapOptions,
    out: &mut Writer<W>,
    warn: &mut dyn FnMut(&str),
) -> Result<()> {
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
    if o.record.is_some() && format != MocapFormat::BroadMat {
        return Err(Error::usage("--record applies to .mat files only"));
    }
    if (o.analog || o.rotations || o.body.is_some()) && format != MocapFormat::C3d {
        return Err(Error::usage("--analog, --rotations and --body apply to C3D files only"));
    }
    let mut rec_buf = Vec::with_capacity(1024);
    let mut pts = Vec::new();
    match format {
        MocapFormat::C3d => {
            let f = File::open(path).map_err(|e| Error::io(name.clone(), &e))?;
            let mut r = c3d::Reader::new(BufReader::with_capacity(1 << 16, f))
                .map_err(|m| Error::data_in(name.clone(), m))?;
            let info = r.info().clone();
            if o.analog {
                return match &info.analog {
                    Ok(Some(a)) => c3d::streams::write_analog(&mut r, a, &name, out, warn),
                    Ok(None) => {
                        Err(Error::data_in(name, "the file holds no analog channels (header word 3 is 0)"))
                    }
                    Err(m) => Err(Error::data_in(name, m.clone())),
                };
            }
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
            if o.rotations || o.body.is_some() {
                return match &info.rotation {
                    Ok(Some(ri)) => {
                        c3d::streams::write_rotations(&mut r, ri, k, o.body.as_deref(), &name, out)
                    }
                    Ok(None) => {
                        Err(Error::data_in(name, "the file has no ROTATION group (no rigid-body poses)"))
                    }
                    Err(m) => Err(Error::data_in(name, m.clone())),
                };
            }
            if info.n_points == 0 {
                let mut has = Vec::new();
                if let Ok(Some(a)) = &info.analog {
                    has.push(format!("{} analog channels: --analog", a.channels));
                }
                if let Ok(Some(ri)) = &info.rotation
                    && ri.used > 0
                {
                    has.push(format!("{} rigid bodies: --rotations", ri.used));
                }
                let hint =
                    if has.is_empty() { String::new() } else { format!("; it has {}", has.join(", ")) };
                return Err(Error::data_in(
                    name,
                    format!(
                        "the file holds no 3-D points (header word 2 is 0), no marker frames to write{hint}"
                    ),
                ));
            }
            if let Some(h) = info.header_frames {
                warn(&format!(
                    "{name}: warning: the header counts {h} frames, POINT:FRAMES {} and the file holds {0}: read {0} (as ezc3d does)",
                    info.n_frames
                ));
            }
            let set = MarkerSet::new(&info.labels, o.keep_prefix, o.markers.as_deref())?;
            let (mut absurd, mut farthest) = (0usize, 0.0f64);
            while r.next_frame(&mut pts).map_err(|m| Error::data_in(name.clone(), m))? {
                let t = (r.frame_index() - 1) as f64 / info.rate;
                for (j, &i) in set.src.iter().enumerate() {
                    let Some(v) = pts.get(i).copied().flatten() else { continue };
                    let d = v.iter().map(|c| (c / k) * (c / k)).sum::<f64>().sqrt();
                    if d > MAX_MARKER_DISTANCE_M {
                        if absurd == 0 {
                            warn(&format!(
                                "{name}: warning: frame {}: marker `{}` is {d:.3e} m from the origin \
                                 (more than {MAX_MARKER_DISTANCE_M} m: a corrupted file, C3D has no checksum, or a wrong unit?)",
                                r.frame_index(),
                                set.names[j]
                            ));
                        }
                        absurd += 1;
                        farthest = farthest.max(d);
                    }
                }
                write_markers(out, t, &set, &pts, k, &mut rec_buf)?;
            }
            if absurd > 1 {
                warn(&format!(
                    "{name}: warning: {absurd} marker positions are more than {MAX_MARKER_DISTANCE_M} m from the origin \
                     (the farthest {farthest:.3e} m); written as read"
                ));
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
            let mut m = mat::Mat::open(path)?;
            m.select(o.record.as_deref())?;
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

/// `imu-import`: the file as an IMU stream on `out`.
pub fn imu_import<W: Write>(o: &ImuOptions, out: &mut Writer<W>) -> Result<()> {
    let path = o.file.as_path();
    let name = path.display().to_string();
    let head = if o.format.is_none() { head_of(path)? } else { Vec::new() };
    let vendor = match o.format {
        Some(_) => None,
        None => {
            crate::imu_vendor::sniff(&head).transpose().map_err(|m| Error::usage(format!("{name}: {m}")))?
        }
    };
    let format = match (o.format, vendor) {
        (Some(f), _) => f,
        (None, Some(v)) => ImuFormat::Vendor(v),
        (None, None) => match sniff(&head, path) {
            Sniffed::Gaitmap => ImuFormat::Gaitmap,
            Sniffed::Imucal => ImuFormat::Imucal,
            Sniffed::Mat => ImuFormat::BroadMat,
            Sniffed::Hdf5 => ImuFormat::ApdmH5,
            Sniffed::Cwa => ImuFormat::Cwa,
            Sniffed::C3d => ImuFormat::C3dAnalog,
            Sniffed::Csv => ImuFormat::Csv,
            s => {
                return Err(Error::data_in(
                    name,
                    format!(
                        "cannot tell the IMU format{}: pass --format ({})",
                        match s {
                            Sniffed::Nexus | Sniffed::MarkerCsv =>
                                " (this looks like a mocap file: use mocap-import)",
                            _ => "",
                        },
                        ImuFormat::NAMES.join(", ")
                    ),
                ));
            }
        },
    };
    if o.record.is_some() && format != ImuFormat::BroadMat {
        return Err(Error::usage("--record applies to .mat files only"));
    }
    if format == ImuFormat::BroadMat {
        return broad_imu(o, &name, out);
    }
    if format == ImuFormat::ApdmH5 {
        return crate::binary_imu::apdm(o, &name, out);
    }
    if format == ImuFormat::Cwa {
        return crate::binary_imu::cwa(o, &name, out);
    }
    if format == ImuFormat::C3dAnalog {
        return crate::binary_imu::c3d_analog(o, &name, out);
    }
    let regions = match &o.regions {
        Some(p) => {
            let v: serde_json::Value = imutraj_core::cli::read_json(p)?;
            Some(Regions::from_json(&p.display().to_string(), &v)?)
        }
        None => None,
    };
    let time_div = match (o.time_unit.as_deref(), o.tick_rate) {
        (Some("ticks"), Some(r)) if r.is_finite() && r > 0.0 => r,
        (Some("ticks"), Some(r)) => return Err(Error::usage(format!("--tick-rate must be > 0 Hz, got {r}"))),
        (Some("ticks"), None) => return Err(Error::usage("--time-unit ticks needs --tick-rate HZ")),
        (_, Some(_)) => return Err(Error::usage("--tick-rate applies to --time-unit ticks only")),
        (None, None) => 0.0,
        (Some(u), None) => Unit::parse_time(u)
            .ok_or_else(|| Error::usage(format!("--time-unit: unknown unit `{u}` (s, ms, us, ns, ticks)")))?,
    };
    let delimiter = match o.delimiter.as_deref() {
        None | Some("auto") => None,
        Some("tab") | Some("\\t") | Some("\t") => Some('\t'),
        Some(d) if d.chars().count() == 1 => d.chars().next(),
        Some(d) => return Err(Error::usage(format!("--delimiter: `{d}` (auto, ',', ';', tab)"))),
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
        delimiter,
        decimal_comma: o.decimal_comma,
        comment: o.comment.clone(),
        skip_rows: o.skip_rows,
        header_row: o.header_row,
        units_row: o.units_row,
        gyro_only: o.gyro_only,
    };
    if o.sensor.is_some()
        && format != ImuFormat::Gaitmap
        && format != ImuFormat::ApdmH5
        && format != ImuFormat::Vendor(crate::imu_vendor::Vendor::NexusDevices)
    {
        return Err(Error::usage("--sensor applies to gaitmap, APDM and nexus-devices files only"));
    }
    let layout = match format {
        ImuFormat::Gaitmap => Layout::Gaitmap,
        ImuFormat::Imucal => Layout::Imucal,
        ImuFormat::Vendor(v) => Layout::Vendor(v),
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
    for w in r.take_warnings() {
        eprintln!("imu-import: {w}");
    }
    out.flush()
}

fn write_sample<W: Write>(out: &mut Writer<W>, s: &imu_csv::Sample) -> Result<()> {
    let mut r = Record::new();
    r.set("t", &s.t);
    if let Some(a) = &s.acc {
        r.set("acc", a);
    }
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
    if o.delimiter.is_some()
        || o.decimal_comma
        || o.comment.is_some()
        || o.skip_rows > 0
        || o.header_row.is_some()
        || o.units_row.is_some()
        || o.tick_rate.is_some()
        || o.gyro_only
    {
        return Err(Error::usage(
            "--delimiter, --decimal-comma, --comment, --skip-rows, --header-row, --units-row, --tick-rate and --gyro-only apply to CSV files only",
        ));
    }
    let mut m = mat::Mat::open(&o.file)?;
    m.select(o.record.as_deref())?;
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
