//! `imu-import`: an IMU recording (CSV, gaitmap CSV, imucal CSV, BROAD .mat) as an imutraj
//! IMU stream on standard output.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;

/// Convert an IMU recording to an NDJSON stream on stdout: one sample per line,
/// {"t": s from the first sample, "acc": m/s², "gyr": rad/s, "mag": µT (if present),
/// "pose": calibration region (if known)}.
///
/// Formats (picked from the content, then the extension): generic CSV, gaitmap CSV (two
/// header rows sensor/axis), imucal calibration CSV (region column `part`), BROAD .mat.
#[derive(Parser)]
#[command(version)]
struct Args {
    /// The file to import.
    file: PathBuf,
    /// Force the format: csv, gaitmap, imucal, broad-mat, apdm-h5, cwa, c3d (analog IMU channels).
    #[arg(long)]
    format: Option<String>,
    /// Column roles: in column order (t,acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z,mag_x,...; `_`
    /// skips one; also index, pose) or by header name (acc_x=AccX,acc_y=AccY,...).
    #[arg(long, value_name = "LIST")]
    columns: Option<String>,
    /// Name of the time column.
    #[arg(long, value_name = "NAME")]
    time: Option<String>,
    /// Unit of the time column: s, ms, us, ns.
    #[arg(long, value_name = "UNIT")]
    time_unit: Option<String>,
    /// Sampling rate in Hz, when the file has no time column.
    #[arg(long, value_name = "HZ")]
    rate: Option<f64>,
    /// Accelerometer unit: m/s2, g (x 9.81), counts (written unconverted).
    #[arg(long, value_name = "UNIT")]
    acc_unit: Option<String>,
    /// Gyroscope unit: rad/s, dps, counts. Default rad/s (gaitmap, imucal: dps).
    #[arg(long, value_name = "UNIT")]
    gyr_unit: Option<String>,
    /// Magnetometer unit: uT, gauss, counts.
    #[arg(long, value_name = "UNIT")]
    mag_unit: Option<String>,
    /// Calibration regions as imucal's session list JSON {"x_p": {"start": 540, "end":
    /// 1271}, ...} (0-based rows, end exclusive): rows inside get `pose` (x+, x-, ..., rot_x).
    #[arg(long, value_name = "FILE")]
    regions: Option<PathBuf>,
    /// gaitmap: the sensor to read (left_sensor, right_sensor); APDM .h5: case id or label.
    #[arg(long)]
    sensor: Option<String>,
    /// .mat: the recording to read when the file holds a struct (array) of them: its path
    /// (data(2), S.R2G_01), its `name` field, or its 1-based index in the listing.
    #[arg(long, value_name = "NAME")]
    record: Option<String>,
}

fn main() -> ExitCode {
    let a = Args::parse();
    imutraj_core::cli::run("imu-import", || {
        let o = imutraj_import::ImuOptions {
            file: a.file,
            format: a.format.as_deref().map(str::parse).transpose()?,
            columns: a.columns,
            time: a.time,
            time_unit: a.time_unit,
            rate: a.rate,
            acc_unit: a.acc_unit,
            gyr_unit: a.gyr_unit,
            mag_unit: a.mag_unit,
            regions: a.regions,
            sensor: a.sensor,
            record: a.record,
        };
        imutraj_import::tool::imu_import(&o, &mut imutraj_core::cli::stdout_writer())
    })
}
