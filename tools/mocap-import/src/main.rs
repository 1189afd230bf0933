//! `mocap-import`: a motion-capture file (C3D, Vicon Nexus CSV, marker CSV, BROAD .mat) as
//! an imutraj mocap stream on standard output.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;

/// Convert a motion-capture file to an NDJSON mocap stream on stdout: one frame per line,
/// {"t": s from the first frame, "markers": {name: [x,y,z] in m, or null when not seen}}.
///
/// Formats (picked from the content, then the extension): C3D (Intel, DEC and SGI/MIPS;
/// integer and float), Vicon Nexus CSV export (Trajectories block), marker CSV with two
/// header rows (gaitmap), BROAD .mat rigid-body pose (writes ref_q, ref_pos, movement).
#[derive(Parser)]
#[command(version)]
struct Args {
    /// The file to import.
    file: PathBuf,
    /// Force the format: c3d, nexus-csv, marker-csv, broad-mat.
    #[arg(long)]
    format: Option<String>,
    /// Select and rename markers, in this order: NEW=OLD[,NEW=OLD|NAME...], e.g.
    /// O=RLAR1,X=RLAR2,Y=RLAR4,A=RLAR3. OLD may carry its Subject: prefix or not.
    #[arg(long, value_name = "MAP")]
    markers: Option<String>,
    /// Keep Subject: prefixes of labels (default: `ADL001:RLAR1` becomes `RLAR1`).
    #[arg(long)]
    keep_prefix: bool,
    /// Length unit of the stored coordinates (mm, cm, m), overriding the file's own.
    #[arg(long)]
    units: Option<String>,
    /// Frame rate in Hz, for marker CSVs that do not store it.
    #[arg(long, value_name = "HZ")]
    rate: Option<f64>,
    /// .mat: the recording to read when the file holds a struct (array) of them: its path
    /// (data(2), S.R2G_01), its `name` field, or its 1-based index in the listing.
    #[arg(long, value_name = "NAME")]
    record: Option<String>,
    /// C3D: write the analog channels (force plates, EMG, IMU) instead of the markers, one
    /// record per analog sample: {"t", "analog": {LABEL: value}}, value = (raw - OFFSET) x
    /// SCALE x GEN_SCALE, in SI for known ANALOG:UNITS (mV -> V, Nmm -> N m, g -> m/s², ...).
    #[arg(long)]
    analog: bool,
    /// C3D: write the ROTATION group (rigid-body poses, e.g. Theia3D) instead of the
    /// markers: {"t", "bodies": {LABEL: {"pos": [x,y,z] m, "q": [w,x,y,z]} | null}}.
    #[arg(long, conflicts_with = "analog")]
    rotations: bool,
    /// C3D: write one rigid body of the ROTATION group as ref_pos (m) / ref_q.
    #[arg(long, value_name = "NAME", conflicts_with = "analog")]
    body: Option<String>,
    /// List the file's marker names (one per line, sorted) instead of converting it: the
    /// names `--markers` and `vicon-align --cluster` take.
    #[arg(long, conflicts_with_all = ["analog", "rotations", "body"])]
    list: bool,
}

fn main() -> ExitCode {
    let a = Args::parse();
    imutraj_core::cli::run("mocap-import", || {
        let o = imutraj_import::MocapOptions {
            file: a.file,
            format: a.format.as_deref().map(str::parse).transpose()?,
            markers: a.markers,
            keep_prefix: a.keep_prefix,
            units: a.units,
            rate: a.rate,
            record: a.record,
            analog: a.analog,
            rotations: a.rotations,
            body: a.body,
        };
        if a.list {
            let mut w = std::io::stdout().lock();
            for m in imutraj_import::tool::list_markers(&o)? {
                writeln!(w, "{m}").map_err(|e| imutraj_core::Error::io("<stdout>", &e))?;
            }
            return Ok(());
        }
        imutraj_import::tool::mocap_import(&o, &mut imutraj_core::cli::stdout_writer())
    })
}
