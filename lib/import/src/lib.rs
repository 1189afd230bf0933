//! Importers: real recordings (C3D, Vicon Nexus CSV, BROAD .mat, gaitmap and imucal CSV,
//! generic and vendor IMU CSV) into the stream schema of `docs/schema.md`.
//!
//! `mocap-import FILE` writes `{"t", "markers": {name: [x,y,z] m | null}}` per frame (or
//! `ref_q`/`ref_pos` for rigid-body pose files); `imu-import FILE` writes
//! `{"t", "acc", "gyr", "mag"?, "pose"?}` per sample. `t` is in seconds from the file's
//! first frame. See `docs/mocap-import.md` and `docs/imu-import.md`.

pub mod apdm;
pub mod binary_imu;
pub mod c3d;
pub mod csv;
pub mod cwa;
pub mod imu_csv;
pub mod imu_vendor;
pub mod markers;
pub mod mat;
pub mod nexus_csv;
pub mod tool;

use std::path::{Path, PathBuf};

use imutraj_core::error::{Error, Result};

pub use tool::{imu_import, mocap_import};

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
    /// A vendor CSV export (`imu_vendor`).
    Vendor(imu_vendor::Vendor),
    ApdmH5,
    Cwa,
    C3dAnalog,
}

/// `--format` of the tool: the error is a usage error naming the known formats.
impl std::str::FromStr for ImuFormat {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        Self::parse(s)
    }
}

impl ImuFormat {
    pub const NAMES: &'static [&'static str] = &[
        "csv",
        "gaitmap",
        "imucal",
        "broad-mat",
        "xsens",
        "xsens-dot",
        "shimmer",
        "blue-trident",
        "nexus-devices",
        "apdm-h5",
        "cwa",
        "c3d",
    ];

    pub fn parse(s: &str) -> Result<Self> {
        use imu_vendor::Vendor;
        Ok(match s {
            "csv" => ImuFormat::Csv,
            "xsens" | "xsens-mt" => ImuFormat::Vendor(Vendor::Xsens),
            "xsens-dot" => ImuFormat::Vendor(Vendor::XsensDot),
            "shimmer" => ImuFormat::Vendor(Vendor::Shimmer),
            "blue-trident" | "capture-u" => ImuFormat::Vendor(Vendor::BlueTrident),
            "nexus-devices" => ImuFormat::Vendor(Vendor::NexusDevices),
            "gaitmap" => ImuFormat::Gaitmap,
            "imucal" => ImuFormat::Imucal,
            "broad-mat" | "mat" => ImuFormat::BroadMat,
            "apdm-h5" | "apdm" | "h5" => ImuFormat::ApdmH5,
            "cwa" | "axivity" => ImuFormat::Cwa,
            "c3d" | "c3d-analog" => ImuFormat::C3dAnalog,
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
    Hdf5,
    Cwa,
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
    if head.starts_with(b"\x89HDF\r\n\x1a\n") {
        return Sniffed::Hdf5;
    }
    // Axivity: `MD` and the header packet length 1020.
    if head.starts_with(b"MD\xfc\x03") {
        return Sniffed::Cwa;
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

/// Flags of `mocap-import`.
#[derive(Debug, Clone, Default)]
pub struct MocapOptions {
    pub file: PathBuf,
    pub format: Option<MocapFormat>,
    pub markers: Option<String>,
    pub keep_prefix: bool,
    pub units: Option<String>,
    pub rate: Option<f64>,
    /// `.mat`: the recording to read (path, `name` field or 1-based index).
    pub record: Option<String>,
    /// C3D: write the analog channels instead of the markers.
    pub analog: bool,
    /// C3D: write the ROTATION group's rigid-body poses instead of the markers.
    pub rotations: bool,
    /// C3D: write one rigid body of the ROTATION group as `ref_pos` / `ref_q`.
    pub body: Option<String>,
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
    /// CSV delimiter: `auto` (or `None`), `,`, `;`, `tab`.
    pub delimiter: Option<String>,
    pub decimal_comma: bool,
    pub comment: Option<String>,
    pub skip_rows: usize,
    pub header_row: Option<usize>,
    pub units_row: Option<usize>,
    /// Ticks per second for `--time-unit ticks`.
    pub tick_rate: Option<f64>,
    pub gyro_only: bool,
    /// `.mat`: the recording to read (path, `name` field or 1-based index).
    pub record: Option<String>,
}

#[cfg(test)]
mod tests;

#[cfg(test)]
mod mutation_tests;

/// Test helper: `n` mutated copies of `bytes` (xorshift from `seed`: up to 8 bytes replaced,
/// one copy in four also truncated), each given to `f`; the importers' "never a panic" tests.
#[cfg(test)]
pub(crate) fn for_each_mutation(bytes: &[u8], mut seed: u64, n: usize, mut f: impl FnMut(&[u8])) {
    let mut rnd = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    };
    for _ in 0..n {
        let mut m = bytes.to_vec();
        for _ in 0..1 + rnd() % 8 {
            let i = (rnd() as usize) % m.len();
            m[i] = rnd() as u8;
        }
        if rnd() % 4 == 0 {
            let c = (rnd() as usize) % m.len();
            m.truncate(c);
        }
        f(&m);
    }
}
