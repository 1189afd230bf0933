//! A small C3D reader: header, parameter section and 3-D point frames.
//!
//! Over 600 lines because the header, the parameter section and the three processor
//! encodings are one format that every stream of the file needs (points here, analog channels
//! and rotations in `c3d/streams.rs` read the same parameters).
//!
//! Why our own: crate `c3dio` 0.8 fails on real Vicon Nexus and OptiTrack Motive exports
//! (`InvalidParameterData`, `InvalidDataType`) and panics on one of them (see
//! `docs/mocap-import.md`). The format is documented by the C3D.org *User Guide*
//! (Motion Lab Systems, 2008), chapters "The C3D file format" and "3D point data":
//!
//! - The file is a sequence of 512-byte blocks (block 1 = bytes 0..512). Header byte 0 is
//!   the block number of the parameter section, byte 1 is `0x50`. Header 16-bit words
//!   (1-based numbering as in the guide): 2 = points, 3 = analog values per frame, 4/5 =
//!   first/last frame, 7–8 = POINT:SCALE (float), 9 = first data block, 11–12 = frame rate.
//! - The parameter section starts with 4 bytes; byte 3 is the processor: 84 Intel
//!   (little-endian, IEEE floats), 85 DEC (little-endian integers, VAX F floats),
//!   86 SGI/MIPS (big-endian, IEEE). The header is written in the same format.
//! - Then groups and parameters: `i8 name length` (negative = locked, 0 = end),
//!   `i8 id` (negative = group, positive = parameter of group `|id|`), name, `i16` offset
//!   of the next item counted from this word, then for parameters `i8 type` (−1 char,
//!   1 byte, 2 int16, 4 float32), `u8 dims`, the dims, the data, a description.
//! - Each frame holds, per point, X Y Z and a fourth word (camera mask in the high byte,
//!   residual in the low byte; negative = invalid), then the analog samples of that frame.
//!   A negative POINT:SCALE means the values are float32 (already in POINT:UNITS);
//!   otherwise int16 to be multiplied by POINT:SCALE.
//!
//! The reader follows the header's pointers (parameter block, data block) instead of
//! assuming positions, reads only the header and the parameter section into memory and
//! then streams frames through one frame-sized buffer.

use std::io::{Read, Seek, SeekFrom};

pub mod streams;

/// Processor (number) format of a C3D file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Processor {
    /// Little-endian integers, IEEE floats (84).
    Intel,
    /// Little-endian integers, VAX F floats (85).
    Dec,
    /// Big-endian integers and IEEE floats (86).
    Mips,
}

impl Processor {
    pub fn name(self) -> &'static str {
        match self {
            Processor::Intel => "Intel",
            Processor::Dec => "DEC",
            Processor::Mips => "MIPS/SGI",
        }
    }

    fn u16(self, b: [u8; 2]) -> u16 {
        match self {
            Processor::Mips => u16::from_be_bytes(b),
            _ => u16::from_le_bytes(b),
        }
    }

    fn i16(self, b: [u8; 2]) -> i16 {
        self.u16(b) as i16
    }

    fn f32(self, b: [u8; 4]) -> f32 {
        match self {
            Processor::Intel => f32::from_le_bytes(b),
            Processor::Mips => f32::from_be_bytes(b),
            Processor::Dec => dec_f32(b),
        }
    }
}

/// VAX F floating point as stored by DEC processors: the two 16-bit halves are swapped
/// relative to a little-endian IEEE float and the exponent bias is 128 instead of 127 with
/// the hidden bit at 0.1 rather than 1.0, so the IEEE reading of the swapped bits is four
/// times the value. Exponent 0 is zero (or a reserved operand, read as zero).
fn dec_f32(b: [u8; 4]) -> f32 {
    let bits = u32::from_le_bytes([b[2], b[3], b[0], b[1]]);
    if bits & 0x7f80_0000 == 0 {
        return 0.0;
    }
    f32::from_bits(bits) / 4.0
}

/// Value of a parameter.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// Character data as strings (one per column of a 2-D char array), trailing blanks cut.
    Chars(Vec<String>),
    /// Numeric data (bytes, int16 or float32) widened to f64, in storage order.
    Numbers(Vec<f64>),
}

/// One parameter of the parameter section.
#[derive(Debug, Clone, PartialEq)]
pub struct Param {
    /// Group name, upper case.
    pub group: String,
    /// Parameter name, upper case.
    pub name: String,
    /// Type byte as stored (−1 char, 1 byte, 2 int16, 4 float32).
    pub kind: i8,
    pub dims: Vec<usize>,
    pub value: Value,
}

/// Everything the header and parameter section say about the point data.
#[derive(Debug, Clone)]
pub struct Info {
    pub processor: Processor,
    /// POINT:SCALE (header words 7–8 when the parameter is absent); negative = float data.
    pub scale: f32,
    /// Points per frame (header word 2).
    pub n_points: usize,
    /// Number of frames.
    pub n_frames: usize,
    /// First frame number in the header (1-based by the C3D convention).
    pub first_frame: u32,
    /// Frame rate, Hz (POINT:RATE, or header words 11–12), as stored (float32).
    pub rate: f64,
    /// POINT:UNITS as stored (empty when absent).
    pub units: String,
    /// Labels of the points (POINT:LABELS then LABELS2 …), one per point, blanks cut.
    pub labels: Vec<String>,
    /// Every label stored in POINT:LABELS (may be longer than `n_points`).
    pub all_labels: Vec<String>,
    /// Analog values per frame (header word 3: channels × samples per frame).
    pub analog_per_frame: usize,
    /// ANALOG:USED (0 when absent).
    pub analog_channels: usize,
    /// ANALOG:RATE, Hz, when present.
    pub analog_rate: Option<f64>,
    /// Analog channels and their conversion (`None` when the frames hold no analog data).
    /// `Ok(None)` when the frames hold no analog data; `Err` names an inconsistent ANALOG
    /// group (only `--analog` needs it, so the markers of such a file still import).
    pub analog: Result<Option<AnalogInfo>, Error>,
    /// The ROTATION group (rigid-body poses); `Err` as for `analog`.
    pub rotation: Result<Option<RotationInfo>, Error>,
    /// Frames the header counts (ezc3d's rule), when [`Info::n_frames`] differs from it.
    pub header_frames: Option<usize>,
    /// Byte offset of the first frame.
    pub data_offset: u64,
    /// Bytes per frame.
    pub frame_bytes: usize,
    /// Every parameter, in file order.
    pub params: Vec<Param>,
}

impl Info {
    /// Float storage (negative scale).
    pub fn is_float(&self) -> bool {
        self.scale < 0.0
    }

    /// The parameter `GROUP:NAME` (case-insensitive).
    pub fn param(&self, group: &str, name: &str) -> Option<&Param> {
        self.params.iter().find(|p| p.group.eq_ignore_ascii_case(group) && p.name.eq_ignore_ascii_case(name))
    }

    /// Stored units per metre, from POINT:UNITS.
    pub fn units_per_metre(&self) -> Option<f64> {
        unit_factor(&self.units)
    }
}

/// The analog part of each frame (C3D.org User Guide, "Analog data"; ANALOG group).
///
/// A frame holds `samples_per_frame` analog samples, each one value per channel (sample
/// major). The value in the channel's unit is `(raw − OFFSET[c]) × SCALE[c] × GEN_SCALE`
/// (raw: int16, or uint16 when ANALOG:FORMAT is `UNSIGNED`; float32 in a float file), the
/// rule ezc3d applies too.
#[derive(Debug, Clone)]
pub struct AnalogInfo {
    /// Channels (header word 3 / samples per frame).
    pub channels: usize,
    /// Samples per point frame (header word 10).
    pub samples_per_frame: usize,
    /// ANALOG:RATE, or the point rate × samples per frame when absent.
    pub rate: f64,
    /// ANALOG:LABELS (LABELS2 …), one per channel (`A1`, `A2`, … where missing).
    pub labels: Vec<String>,
    /// ANALOG:SCALE per channel (1 when absent).
    pub scale: Vec<f64>,
    /// ANALOG:OFFSET per channel (0 when absent).
    pub offset: Vec<f64>,
    /// ANALOG:GEN_SCALE (1 when absent).
    pub gen_scale: f64,
    /// ANALOG:UNITS per channel (empty where absent).
    pub units: Vec<String>,
    /// ANALOG:FORMAT is `UNSIGNED`.
    pub unsigned: bool,
}

/// The ROTATION group: rigid-body poses stored after the point data (the layout ezc3d
/// reads, written by Theia3D): from block ROTATION:DATA_START, for each point frame,
/// RATIO sub-frames of USED poses, each a 4×4 homogeneous matrix as 16 float32 in
/// column-major order followed by a float32 reliability (negative: no pose).
#[derive(Debug, Clone)]
pub struct RotationInfo {
    /// ROTATION:USED.
    pub used: usize,
    /// ROTATION:RATIO (or ROTATION:RATE / point rate), sub-frames per point frame.
    pub ratio: usize,
    /// ROTATION:LABELS (`R1`, … where missing).
    pub labels: Vec<String>,
    /// Byte offset of the first pose.
    pub data_offset: u64,
}

/// Units per metre for a length unit name (`mm` 1000, `cm` 100, `m` 1); `None` when
/// unknown. Coordinates are divided by it: `x / 1000` is the correctly rounded metre value
/// of a millimetre reading, `x * 0.001` is not always.
pub fn unit_factor(units: &str) -> Option<f64> {
    match units.trim().to_ascii_lowercase().as_str() {
        "mm" | "millimeter" | "millimeters" | "millimetre" | "millimetres" => Some(1000.0),
        "cm" => Some(100.0),
        "m" | "meter" | "meters" | "metre" | "metres" => Some(1.0),
        _ => None,
    }
}

/// A C3D parse error: what is wrong (the caller adds the file name).
pub type Error = String;

/// Largest parameter section read (the format allows 255 blocks).
const MAX_PARAM_BYTES: usize = 255 * 512;

/// A C3D file opened for streaming its point frames.
pub struct Reader<R> {
    src: R,
    info: Info,
    buf: Vec<u8>,
    frame: usize,
}

fn read_exact_at<R: Read + Seek>(src: &mut R, offset: u64, buf: &mut [u8], what: &str) -> Result<(), Error> {
    src.seek(SeekFrom::Start(offset))
        .map_err(|e| format!("cannot seek to the {what} (byte {offset}): {e}"))?;
    src.read_exact(buf).map_err(|e| {
        if e.kind() == std::io::ErrorKind::UnexpectedEof {
            format!("truncated C3D: the file ends inside the {what} (byte {offset})")
        } else {
            format!("cannot read the {what}: {e}")
        }
    })
}

impl<R: Read + Seek> Reader<R> {
    /// Read the header and parameter section, check that the point data fits in the file,
    /// and position the reader at the first frame.
    pub fn new(mut src: R) -> Result<Self, Error> {
        let len = src.seek(SeekFrom::End(0)).map_err(|e| format!("cannot seek: {e}"))?;
        if len < 512 {
            return Err(format!("not a C3D file: {len} bytes, shorter than the 512-byte header"));
        }
        let mut hdr = [0u8; 512];
        read_exact_at(&mut src, 0, &mut hdr, "header")?;
        if hdr[1] != 0x50 {
            return Err(format!(
                "not a C3D file: header byte 2 is 0x{:02x}, expected 0x50 (C3D signature)",
                hdr[1]
            ));
        }
        let pblock = hdr[0] as u64;
        if pblock == 0 {
            return Err("bad C3D header: parameter block number is 0".into());
        }
        let poff = (pblock - 1) * 512;
        let mut phdr = [0u8; 4];
        read_exact_at(&mut src, poff, &mut phdr, "parameter section")?;
        let processor = match phdr[3] {
            84 => Processor::Intel,
            85 => Processor::Dec,
            86 => Processor::Mips,
            p => {
                return Err(format!(
                    "bad C3D parameter section: processor type {p} (expected 84 Intel, 85 DEC or 86 MIPS)"
                ));
            }
        };
        let p = processor;
        let w = |i: usize| p.u16([hdr[2 * i - 2], hdr[2 * i - 1]]);
        let fl = |i: usize| p.f32([hdr[2 * i - 2], hdr[2 * i - 1], hdr[2 * i], hdr[2 * i + 1]]);
        let hdr_points = w(2) as usize;
        let hdr_analog = w(3) as usize;
        let hdr_first = w(4) as u32;
        let hdr_last = w(5) as u32;
        let hdr_scale = fl(7);
        let hdr_data_block = w(9) as u64;
        let hdr_spf = w(10) as usize;
        let hdr_rate = fl(11);

        // Parameter section: as many blocks as it says, but never past the file's end.
        let nblocks = phdr[2] as usize;
        let avail = (len - poff) as usize;
        let want = if nblocks == 0 { MAX_PARAM_BYTES } else { nblocks * 512 };
        let plen = want.min(avail).min(MAX_PARAM_BYTES);
        let mut pbytes = vec![0u8; plen];
        read_exact_at(&mut src, poff, &mut pbytes, "parameter section")?;
        let params = parse_params(&pbytes, p)?;

        let find = |g: &str, n: &str| {
            params.iter().find(|q| q.group.eq_ignore_ascii_case(g) && q.name.eq_ignore_ascii_case(n))
        };
        let num = |g: &str, n: &str| match find(g, n).map(|q| &q.value) {
            Some(Value::Numbers(v)) => v.first().copied(),
            _ => None,
        };
        let chars = |g: &str, n: &str| match find(g, n).map(|q| &q.value) {
            Some(Value::Chars(v)) => Some(v.clone()),
            _ => None,
        };

        let scale = match num("POINT", "SCALE") {
            Some(s) if s.is_finite() && s != 0.0 => s as f32,
            _ => hdr_scale,
        };
        if !scale.is_finite() || scale == 0.0 {
            return Err(format!("bad C3D: POINT:SCALE is {scale}"));
        }
        let n_points = hdr_points;
        if let Some(used) = num("POINT", "USED") {
            // USED is stored as int16 but counts up to 65535.
            let used = if used < 0.0 { used + 65536.0 } else { used };
            if used as usize != n_points {
                return Err(format!(
                    "bad C3D: header says {n_points} points per frame, POINT:USED says {used}"
                ));
            }
        }
        let rate = match num("POINT", "RATE") {
            Some(r) if r.is_finite() && r > 0.0 => r as f32 as f64,
            _ => hdr_rate as f64,
        };
        if !rate.is_finite() || rate <= 0.0 {
            return Err(format!("bad C3D: frame rate is {rate} Hz"));
        }
        // Frames: header words 4–5 (16-bit) as ezc3d counts them — both 1-based, but a 0
        // is taken as "0-based by mistake" and kept (ezc3d `Header::read`), so first 0 /
        // last N is N frames, not N + 1 — or the 32-bit TRIAL:ACTUAL_*_FIELD when longer.
        let (f0, l0) = (hdr_first.saturating_sub(1), hdr_last.saturating_sub(1));
        let mut n_frames =
            if l0 >= f0 && (hdr_points > 0 || hdr_analog > 0) { (l0 - f0 + 1) as usize } else { 0 };
        let field32 = |n: &str| match find("TRIAL", n).map(|q| &q.value) {
            Some(Value::Numbers(v)) if v.len() >= 2 => {
                let lo = (v[0] as i64).rem_euclid(65536);
                let hi = (v[1] as i64).rem_euclid(65536);
                Some(lo + (hi << 16))
            }
            _ => None,
        };
        if let (Some(a), Some(b)) = (field32("ACTUAL_START_FIELD"), field32("ACTUAL_END_FIELD"))
            && b >= a
            && (b - a + 1) as usize > n_frames
            && (b - a + 1) > 65535
        {
            n_frames = (b - a + 1) as usize;
        }
        let point_frames = num("POINT", "FRAMES").map(|f| if f < 0.0 { f + 65536.0 } else { f } as usize);
        if n_frames == 0
            && let Some(f) = point_frames
        {
            n_frames = f;
        }
        let data_block = if hdr_data_block > 0 {
            hdr_data_block
        } else {
            match num("POINT", "DATA_START") {
                Some(d) if d >= 1.0 => d as u64,
                _ => return Err("bad C3D: no data start block in header or POINT:DATA_START".into()),
            }
        };
        let data_offset = (data_block - 1) * 512;
        let word = if scale < 0.0 { 4 } else { 2 };
        let frame_bytes = (n_points * 4 + hdr_analog)
            .checked_mul(word)
            .ok_or_else(|| "bad C3D: frame size overflows".to_string())?;
        let needed = (n_frames as u64)
            .checked_mul(frame_bytes as u64)
            .and_then(|b| b.checked_add(data_offset))
            .ok_or_else(|| "bad C3D: data size overflows".to_string())?;
        let mut header_frames = None;
        if needed > len {
            let have =
                if frame_bytes == 0 { 0 } else { len.saturating_sub(data_offset) / frame_bytes as u64 };
            // The header counts more frames than the file holds but POINT:FRAMES fits (an
            // Optotrak export): ezc3d reads frames until the file ends, which gives the
            // POINT:FRAMES count; a file shorter than both is truncated.
            match point_frames {
                Some(f) if f < n_frames && (f as u64) <= have => {
                    header_frames = Some(n_frames);
                    n_frames = f;
                }
                _ => {
                    return Err(format!(
                        "truncated C3D: {n_frames} frames of {frame_bytes} bytes from byte {data_offset} need {needed} bytes, the file has {len} (only {have} whole frames)"
                    ));
                }
            }
        }
        if frame_bytes == 0 && n_frames > 0 {
            return Err("bad C3D: frames hold no points and no analog data".into());
        }

        let units = chars("POINT", "UNITS").and_then(|v| v.into_iter().next()).unwrap_or_default();
        let mut all_labels = chars("POINT", "LABELS").unwrap_or_default();
        let mut k = 2;
        while all_labels.len() < n_points {
            match chars("POINT", &format!("LABELS{k}")) {
                Some(more) => all_labels.extend(more),
                None => break,
            }
            k += 1;
        }
        let labels: Vec<String> =
            (0..n_points).map(|i| all_labels.get(i).cloned().unwrap_or_default()).collect();
        let analog_channels =
            num("ANALOG", "USED").map(|u| if u < 0.0 { u + 65536.0 } else { u } as usize).unwrap_or(0);
        let analog_rate = num("ANALOG", "RATE").filter(|r| r.is_finite() && *r > 0.0);
        let analog = analog_info(&params, hdr_analog, hdr_spf, rate, analog_rate);
        let rotation = rotation_info(&params, rate);

        let info = Info {
            processor,
            scale,
            n_points,
            n_frames,
            first_frame: hdr_first,
            rate,
            units,
            labels,
            all_labels,
            analog_per_frame: hdr_analog,
            analog_channels,
            analog_rate,
            analog,
            rotation,
            header_frames,
            data_offset,
            frame_bytes,
            params,
        };
        src.seek(SeekFrom::Start(data_offset)).map_err(|e| format!("cannot seek to the point data: {e}"))?;
        Ok(Reader { src, buf: vec![0u8; frame_bytes], info, frame: 0 })
    }

    pub fn info(&self) -> &Info {
        &self.info
    }

    /// 0-based index of the next frame.
    pub fn frame_index(&self) -> usize {
        self.frame
    }

    /// Read the next frame's points into `out` (one entry per point, file units, `None`
    /// when invalid: negative residual word or a non-finite coordinate). `Ok(false)` after
    /// the last frame.
    /// A visible point (residual ≥ 0) with an infinite coordinate, or a NaN beside finite
    /// ones: C3D has no checksum, so this is how a corrupted frame shows; refused, not
    /// written as an occlusion. Three NaN are a gap (OptiTrack Motive writes them so).
    fn not_finite(&self, i: usize, v: [f64; 3]) -> Error {
        let label = self.info.labels.get(i).map(|l| l.trim()).unwrap_or("");
        format!(
            "frame {}, point {} (`{label}`): a visible marker with a non-finite coordinate [{}, {}, {}] (a corrupted file?)",
            self.frame + 1,
            i + 1,
            v[0],
            v[1],
            v[2]
        )
    }

    /// The analog samples of the frame last read by [`Reader::next_frame`], converted to the
    /// channels' units (see [`AnalogInfo`]), sample-major: `out[s · channels + c]`.
    pub fn analog(&self, a: &AnalogInfo, out: &mut Vec<f64>) {
        out.clear();
        let p = self.info.processor;
        let word = if self.info.is_float() { 4 } else { 2 };
        let b = &self.buf[self.info.n_points * 4 * word..];
        for s in 0..a.samples_per_frame {
            for c in 0..a.channels {
                let o = (s * a.channels + c) * word;
                let raw = if word == 4 {
                    p.f32([b[o], b[o + 1], b[o + 2], b[o + 3]]) as f64
                } else if a.unsigned {
                    p.u16([b[o], b[o + 1]]) as f64
                } else {
                    p.i16([b[o], b[o + 1]]) as f64
                };
                out.push((raw - a.offset[c]) * a.scale[c] * a.gen_scale);
            }
        }
    }

    /// Position the reader at the rotation data and check that it fits in the file: then
    /// [`Reader::next_pose_subframe`] reads one sub-frame at a time.
    pub fn start_rotations(&mut self, r: &RotationInfo) -> Result<(), Error> {
        let len = self.src.seek(SeekFrom::End(0)).map_err(|e| format!("cannot seek: {e}"))?;
        let need = (self.info.n_frames as u64)
            .checked_mul(r.ratio as u64)
            .and_then(|n| n.checked_mul(r.used as u64 * 68))
            .and_then(|n| n.checked_add(r.data_offset))
            .ok_or("bad C3D: rotation data size overflows")?;
        if need > len || (r.used as u64).saturating_mul(68) > len {
            return Err(format!(
                "truncated C3D: {} frames × {} sub-frames of {} poses from byte {} need {need} bytes, the file has {len}",
                self.info.n_frames, r.ratio, r.used, r.data_offset
            ));
        }
        self.src
            .seek(SeekFrom::Start(r.data_offset))
            .map_err(|e| format!("cannot seek to the rotations: {e}"))?;
        self.buf = vec![0u8; r.used * 68];
        self.frame = 0;
        Ok(())
    }

    /// The next pose sub-frame: per body the 4×4 matrix row-major (`m[4i + j]` = row i,
    /// column j; stored column-major) or `None` (reliability negative or not finite).
    /// `Ok(false)` after the last.
    pub fn next_pose_subframe(
        &mut self,
        r: &RotationInfo,
        out: &mut Vec<Option<[f64; 16]>>,
    ) -> Result<bool, Error> {
        if self.frame >= self.info.n_frames * r.ratio {
            return Ok(false);
        }
        self.src
            .read_exact(&mut self.buf)
            .map_err(|e| format!("cannot read pose sub-frame {}: {e}", self.frame + 1))?;
        out.clear();
        let p = self.info.processor;
        for k in 0..r.used {
            let g = |i: usize| {
                let o = k * 68 + 4 * i;
                p.f32([self.buf[o], self.buf[o + 1], self.buf[o + 2], self.buf[o + 3]]) as f64
            };
            let reliability = g(16);
            let mut m = [0.0; 16];
            for col in 0..4 {
                for row in 0..4 {
                    m[4 * row + col] = g(4 * col + row);
                }
            }
            let ok = reliability >= 0.0 && m.iter().all(|x| x.is_finite());
            out.push(ok.then_some(m));
        }
        self.frame += 1;
        Ok(true)
    }

    pub fn next_frame(&mut self, out: &mut Vec<Option<[f64; 3]>>) -> Result<bool, Error> {
        if self.frame >= self.info.n_frames {
            return Ok(false);
        }
        self.src.read_exact(&mut self.buf).map_err(|e| {
            if e.kind() == std::io::ErrorKind::UnexpectedEof {
                format!("truncated C3D: the file ends inside frame {}", self.frame + 1)
            } else {
                format!("cannot read frame {}: {e}", self.frame + 1)
            }
        })?;
        out.clear();
        let p = self.info.processor;
        let b = &self.buf;
        if self.info.is_float() {
            for i in 0..self.info.n_points {
                let o = i * 16;
                let g =
                    |k: usize| p.f32([b[o + 4 * k], b[o + 4 * k + 1], b[o + 4 * k + 2], b[o + 4 * k + 3]]);
                let (x, y, z, r) = (g(0), g(1), g(2), g(3));
                let all_nan = x.is_nan() && y.is_nan() && z.is_nan();
                if r >= 0.0 && !all_nan && !(x.is_finite() && y.is_finite() && z.is_finite()) {
                    return Err(self.not_finite(i, [x as f64, y as f64, z as f64]));
                }
                out.push((r >= 0.0 && !all_nan).then_some([x as f64, y as f64, z as f64]));
            }
        } else {
            let s = self.info.scale as f64;
            for i in 0..self.info.n_points {
                let o = i * 8;
                let g = |k: usize| p.i16([b[o + 2 * k], b[o + 2 * k + 1]]);
                let (x, y, z, r) = (g(0), g(1), g(2), g(3));
                let v = [x as f64 * s, y as f64 * s, z as f64 * s];
                if r >= 0 && !v.iter().all(|c| c.is_finite()) {
                    return Err(self.not_finite(i, v));
                }
                out.push((r >= 0).then_some(v));
            }
        }
        self.frame += 1;
        Ok(true)
    }
}

/// Strings of `GROUP:NAME`, then `NAME2`, `NAME3` … until `n` are found.
fn chars_n(params: &[Param], group: &str, name: &str, n: usize) -> Vec<String> {
    let get = |nm: &str| {
        params
            .iter()
            .find(|q| q.group.eq_ignore_ascii_case(group) && q.name.eq_ignore_ascii_case(nm))
            .and_then(|q| match &q.value {
                Value::Chars(v) => Some(v.clone()),
                _ => None,
            })
    };
    let mut all = get(name).unwrap_or_default();
    let mut k = 2;
    while all.len() < n {
        match get(&format!("{name}{k}")) {
            Some(more) => all.extend(more),
            None => break,
        }
        k += 1;
    }
    all
}

fn numbers(params: &[Param], group: &str, name: &str) -> Option<Vec<f64>> {
    params.iter().find(|q| q.group.eq_ignore_ascii_case(group) && q.name.eq_ignore_ascii_case(name)).and_then(
        |q| match &q.value {
            Value::Numbers(v) => Some(v.clone()),
            _ => None,
        },
    )
}

/// Per-channel values of `ANALOG:name`: `default` when absent, one value broadcast, or one
/// per channel (more are ignored, as ezc3d does).
fn per_channel(params: &[Param], name: &str, n: usize, default: f64) -> Result<Vec<f64>, Error> {
    match numbers(params, "ANALOG", name) {
        None => Ok(vec![default; n]),
        Some(v) if v.len() >= n => Ok(v[..n].to_vec()),
        Some(v) => Err(format!("bad C3D: ANALOG:{name} has {} values for {n} analog channels", v.len())),
    }
}

fn analog_info(
    params: &[Param],
    per_frame: usize,
    hdr_spf: usize,
    rate: f64,
    analog_rate: Option<f64>,
) -> Result<Option<AnalogInfo>, Error> {
    if per_frame == 0 {
        return Ok(None);
    }
    // Samples per frame: header word 10, else ANALOG:RATE / POINT:RATE.
    let spf = if hdr_spf > 0 {
        hdr_spf
    } else {
        match analog_rate.map(|a| (a / rate).round()) {
            Some(k) if k >= 1.0 && k <= per_frame as f64 => k as usize,
            _ => {
                return Err(
                    "bad C3D: no analog samples per frame (header word 10 is 0, no ANALOG:RATE)".into()
                );
            }
        }
    };
    if !per_frame.is_multiple_of(spf) {
        return Err(format!(
            "bad C3D: {per_frame} analog values per frame is not a multiple of {spf} samples per frame"
        ));
    }
    let channels = per_frame / spf;
    let mut labels = chars_n(params, "ANALOG", "LABELS", channels);
    labels.truncate(channels);
    for (i, l) in labels.iter_mut().enumerate() {
        if l.is_empty() {
            *l = format!("A{}", i + 1);
        }
    }
    while labels.len() < channels {
        labels.push(format!("A{}", labels.len() + 1));
    }
    let mut units = chars_n(params, "ANALOG", "UNITS", channels);
    units.resize(channels, String::new());
    let gen_scale = numbers(params, "ANALOG", "GEN_SCALE").and_then(|v| v.first().copied()).unwrap_or(1.0);
    let unsigned = params.iter().any(|q| {
        q.group.eq_ignore_ascii_case("ANALOG")
            && q.name.eq_ignore_ascii_case("FORMAT")
            && matches!(&q.value, Value::Chars(v) if v.first().is_some_and(|f| f.trim().eq_ignore_ascii_case("UNSIGNED")))
    });
    Ok(Some(AnalogInfo {
        channels,
        samples_per_frame: spf,
        rate: analog_rate.unwrap_or(rate * spf as f64),
        labels,
        scale: per_channel(params, "SCALE", channels, 1.0)?,
        offset: per_channel(params, "OFFSET", channels, 0.0)?,
        gen_scale,
        units,
        unsigned,
    }))
}

fn rotation_info(params: &[Param], rate: f64) -> Result<Option<RotationInfo>, Error> {
    let first = |n: &str| numbers(params, "ROTATION", n).and_then(|v| v.first().copied());
    if !params.iter().any(|q| q.group.eq_ignore_ascii_case("ROTATION")) {
        return Ok(None);
    }
    let start = first("DATA_START").ok_or("bad C3D: ROTATION:DATA_START is missing")?;
    let used = first("USED").ok_or("bad C3D: ROTATION:USED is missing")?;
    let used = if used < 0.0 { used + 65536.0 } else { used } as usize;
    let ratio = match (first("RATIO"), first("RATE")) {
        (Some(r), _) if r >= 1.0 => r as usize,
        (_, Some(r)) if r > 0.0 && (r / rate).round() >= 1.0 => (r / rate).round() as usize,
        _ => return Err("bad C3D: ROTATION:RATIO or ROTATION:RATE must be present and positive".into()),
    };
    if start < 1.0 {
        return Err(format!("bad C3D: ROTATION:DATA_START is {start}"));
    }
    let mut labels = chars_n(params, "ROTATION", "LABELS", used);
    labels.truncate(used);
    while labels.len() < used {
        labels.push(format!("R{}", labels.len() + 1));
    }
    Ok(Some(RotationInfo { used, ratio, labels, data_offset: (start as u64 - 1) * 512 }))
}

/// Bounds-checked little cursor over the parameter bytes.
struct Bytes<'a> {
    b: &'a [u8],
}

impl Bytes<'_> {
    fn get(&self, i: usize) -> Result<u8, Error> {
        self.b
            .get(i)
            .copied()
            .ok_or_else(|| format!("bad C3D parameter section: item runs past its end (byte {i})"))
    }
    fn slice(&self, i: usize, n: usize) -> Result<&[u8], Error> {
        i.checked_add(n)
            .and_then(|e| self.b.get(i..e))
            .ok_or_else(|| format!("bad C3D parameter section: item runs past its end (byte {i} + {n})"))
    }
}

fn parse_params(b: &[u8], p: Processor) -> Result<Vec<Param>, Error> {
    let bytes = Bytes { b };
    let mut groups: Vec<(i8, String)> = Vec::new();
    let mut raw: Vec<(i8, String, i8, Vec<usize>, Value)> = Vec::new();
    let mut pos = 4usize;
    // Each item moves forward, so the loop ends; the cap guards against a zero offset loop.
    for _ in 0..100_000 {
        if pos + 2 > b.len() {
            break;
        }
        let nlen = bytes.get(pos)? as i8;
        let id = bytes.get(pos + 1)? as i8;
        let nlen = nlen.unsigned_abs() as usize;
        if nlen == 0 || id == 0 {
            break;
        }
        let name_bytes = bytes.slice(pos + 2, nlen)?;
        let name = String::from_utf8_lossy(name_bytes).trim().to_ascii_uppercase();
        let off_pos = pos + 2 + nlen;
        let off = p.i16([bytes.get(off_pos)?, bytes.get(off_pos + 1)?]);
        let body = off_pos + 2;
        if id < 0 {
            // −128 has no positive counterpart in i8: not a group number a writer can make.
            let Some(gid) = id.checked_neg() else {
                return Err(format!("bad C3D parameter section: group number {id} at byte {}", pos + 2));
            };
            groups.push((gid, name));
        } else {
            let kind = bytes.get(body)? as i8;
            let ndims = bytes.get(body + 1)? as usize;
            let dims: Vec<usize> = bytes.slice(body + 2, ndims)?.iter().map(|&d| d as usize).collect();
            let size = kind.unsigned_abs() as usize;
            let count =
                dims.iter().try_fold(size, |a, &d| a.checked_mul(d)).filter(|&n| n <= b.len()).ok_or_else(
                    || format!("bad C3D parameter {name}: dimensions {dims:?} exceed the parameter section"),
                )? / size.max(1);
            if !matches!(kind, -1 | 1 | 2 | 4) {
                return Err(format!("bad C3D parameter {name}: data type {kind} (expected -1, 1, 2 or 4)"));
            }
            let data = bytes.slice(body + 2 + ndims, count * size)?;
            let value = if kind == -1 {
                let strings = if dims.len() <= 1 {
                    vec![String::from_utf8_lossy(data).trim_end_matches([' ', '\0']).to_string()]
                } else {
                    let w = dims[0].max(1);
                    data.chunks(w)
                        .map(|c| String::from_utf8_lossy(c).trim_end_matches([' ', '\0']).trim().to_string())
                        .collect()
                };
                Value::Chars(strings)
            } else {
                let nums = match kind {
                    1 => data.iter().map(|&x| x as i8 as f64).collect(),
                    2 => data.chunks_exact(2).map(|c| p.i16([c[0], c[1]]) as f64).collect(),
                    _ => data.chunks_exact(4).map(|c| p.f32([c[0], c[1], c[2], c[3]]) as f64).collect(),
                };
                Value::Numbers(nums)
            };
            raw.push((id, name, kind, dims, value));
        }
        if off == 0 {
            break;
        }
        if off < 0 {
            // A backwards offset would loop; real files never have one.
            return Err(format!("bad C3D parameter section: negative offset {off} at byte {off_pos}"));
        }
        pos = off_pos + off as usize;
    }
    Ok(raw
        .into_iter()
        .map(|(id, name, kind, dims, value)| {
            let group = groups.iter().find(|(g, _)| *g == id).map(|(_, n)| n.clone()).unwrap_or_default();
            Param { group, name, kind, dims, value }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dec_float_known_values() {
        // VAX F of 1.0: exponent 129, fraction 0 -> bytes 80 40 00 00 (word-swapped LE).
        assert_eq!(dec_f32([0x80, 0x40, 0x00, 0x00]), 1.0);
        // -0.5: exponent 128, sign set -> 00 C0 00 00.
        assert_eq!(dec_f32([0x00, 0xC0, 0x00, 0x00]), -0.5);
        assert_eq!(dec_f32([0, 0, 0, 0]), 0.0);
        // 50.0 = 0.78125 * 2^6: exponent 134 (0x86), fraction .5625 -> 0x4348 / 0x0000.
        assert_eq!(dec_f32([0x48, 0x43, 0x00, 0x00]), 50.0);
    }

    #[test]
    fn unit_names() {
        assert_eq!(unit_factor("mm"), Some(1000.0));
        assert_eq!(unit_factor(" M "), Some(1.0));
        assert_eq!(unit_factor("in"), None);
    }
}

#[cfg(test)]
pub(crate) mod reference;

#[cfg(test)]
mod analog_tests;
