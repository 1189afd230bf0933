//! `imu-import`: an IMU recording (CSV, gaitmap CSV, imucal CSV, vendor CSV exports, BROAD
//! .mat) as an imutraj IMU stream on standard output.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;

/// Convert an IMU recording to an NDJSON stream on stdout: one sample per line,
/// {"t": s from the first sample, "acc": m/s², "gyr": rad/s, "mag": µT (if present),
/// "pose": calibration region (if known)}.
///
/// Formats (picked from the content, then the extension): generic CSV, gaitmap CSV (two
/// header rows sensor/axis), imucal calibration CSV (region column `part`), BROAD .mat;
/// vendor exports: xsens (MT Manager), xsens-dot, shimmer (Consensys), blue-trident
/// (Capture.U), nexus-devices (IMU of a Nexus CSV Devices block).
#[derive(Parser)]
#[command(version)]
struct Args {
    /// The file to import.
    file: PathBuf,
    /// Force the format: csv, gaitmap, imucal, broad-mat, xsens, xsens-dot, shimmer,
    /// blue-trident, nexus-devices, apdm-h5, cwa, c3d (analog IMU channels).
    #[arg(long)]
    format: Option<String>,
    /// Column roles: in column order (t,acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z,mag_x,...; `_`
    /// skips one; also index, pose) or by header name (acc_x=AccX,acc_y=AccY,...).
    #[arg(long, value_name = "LIST")]
    columns: Option<String>,
    /// Name of the time column.
    #[arg(long, value_name = "NAME")]
    time: Option<String>,
    /// Unit of the time column: s, ms, us, ns, ticks (with --tick-rate).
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
    /// gaitmap: the sensor to read (left_sensor, right_sensor); nexus-devices: the IMU device;
    /// APDM .h5: case id or label.
    #[arg(long)]
    sensor: Option<String>,
    /// Ticks per second of a time column in ticks (--time-unit ticks).
    #[arg(long, value_name = "HZ")]
    tick_rate: Option<f64>,
    /// Field delimiter: auto (a `sep=` line, else guessed from the header), ',', ';', tab.
    #[arg(long, value_name = "D")]
    delimiter: Option<String>,
    /// Numbers use a decimal comma (9,81); needs a delimiter other than ','.
    #[arg(long)]
    decimal_comma: bool,
    /// Skip lines starting with PREFIX (e.g. '#', '//').
    #[arg(long, value_name = "PREFIX")]
    comment: Option<String>,
    /// Skip the first N lines.
    #[arg(long, value_name = "N", default_value_t = 0)]
    skip_rows: usize,
    /// The header row is line N (1-based); the lines before it are skipped.
    #[arg(long, value_name = "N")]
    header_row: Option<usize>,
    /// Line N (1-based, after the header) holds the columns' units (m/s^2, g, deg/s, ms...).
    #[arg(long, value_name = "N")]
    units_row: Option<usize>,
    /// The file has no accelerometer: write `gyr` only (enough for dynamos-segment).
    #[arg(long)]
    gyro_only: bool,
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
            delimiter: a.delimiter,
            decimal_comma: a.decimal_comma,
            comment: a.comment,
            skip_rows: a.skip_rows,
            header_row: a.header_row,
            units_row: a.units_row,
            tick_rate: a.tick_rate,
            gyro_only: a.gyro_only,
            record: a.record,
        };
        imutraj_import::tool::imu_import(&o, &mut imutraj_core::cli::stdout_writer())
    })
}
