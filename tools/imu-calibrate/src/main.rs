//! `imu-calibrate`: fit an accelerometer/gyroscope calibration from a six-pose, three-rotation
//! session, and apply it to a stream.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use imutraj_calib::AccBias;
use imutraj_calib::tool::{self, ApplyArgs, FitArgs, Method};

/// Calibrate an IMU: fit a calibration from a calibration session, apply it to a stream
/// (NDJSON, SI units; see docs/imu-calibrate.md)
#[derive(Parser)]
#[command(version)]
struct Args {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Fit a calibration from a session labelled with `pose` (x+ x- y+ y- z+ z- static,
    /// rot_x rot_y rot_z known rotations) or cut by --regions
    Fit {
        /// Calibration session (default: standard input)
        input: Option<PathBuf>,
        /// Calibration method
        #[arg(long, value_enum, default_value = "stancin")]
        method: Method,
        /// JSON file of sample ranges {name: [start, end]} (0-based, end exclusive; imucal's
        /// {name: {"start":…,"end":…}} too; names x+ … rot_z or x_p … z_rot) instead of `pose`
        #[arg(long, value_name = "FILE")]
        regions: Option<PathBuf>,
        /// Known angle of each rotation, degrees; positive when the gyroscope of the rotated
        /// axis reads positive (right-hand rule about +axis). imucal's default is -360
        #[arg(long, value_name = "DEG", default_value_t = 360.0, allow_negative_numbers = true)]
        angle: f64,
        /// Sampling rate used to integrate the rotations as Σω/rate (imucal's
        /// sampling_rate_hz); default: trapezoid over `t` (stancin), (n-1)/(t_last-t_first) (ferraris)
        #[arg(long, value_name = "HZ", allow_negative_numbers = true)]
        rate: Option<f64>,
        /// Accelerometer bias of the stancin method (ferraris always uses imucal's on-axis b_a)
        #[arg(long, value_enum, default_value = "six-mean")]
        acc_bias: AccBias,
        /// The session is in raw sensor counts (`imu-import --acc-unit counts --gyr-unit
        /// counts`): the calibration maps counts to m/s² and rad/s, and `apply` then takes a
        /// stream in the same counts
        #[arg(long)]
        raw: bool,
        /// Calibration file to write
        #[arg(long, value_name = "FILE")]
        out: PathBuf,
    },
    /// Calibrate `acc` and `gyr` (and `mag` when the file has a hard-iron offset) of a stream
    Apply {
        /// Input stream (default: standard input)
        input: Option<PathBuf>,
        /// Calibration file: imutraj (fit --method stancin, imu-sim meta.json), imucal 2.x or 1.x
        #[arg(long, value_name = "FILE")]
        cal: PathBuf,
        /// Accelerometer full-scale range, g: adds `sat` to every sample
        #[arg(long, value_name = "G", allow_negative_numbers = true)]
        full_scale_acc: Option<f64>,
        /// Gyroscope full-scale range, deg/s: adds `sat` to every sample
        #[arg(long, value_name = "DPS", allow_negative_numbers = true)]
        full_scale_gyr: Option<f64>,
        /// Write a JSON report (records, saturated samples per axis)
        #[arg(long, value_name = "FILE")]
        report: Option<PathBuf>,
    },
}

fn main() -> ExitCode {
    let args = Args::parse();
    let mut warn = |w: &str| eprintln!("imu-calibrate: warning: {w}");
    imutraj_core::cli::run("imu-calibrate", || match args.cmd {
        Cmd::Fit { input, method, regions, angle, rate, acc_bias, raw, out } => {
            let opt = FitArgs { method, regions, angle_deg: angle, rate_hz: rate, acc_bias, raw, out };
            tool::fit(input.as_deref(), &opt, &mut warn)
        }
        Cmd::Apply { input, cal, full_scale_acc, full_scale_gyr, report } => {
            let opt = ApplyArgs {
                cal,
                full_scale_acc_g: full_scale_acc,
                full_scale_gyr_dps: full_scale_gyr,
                report,
            };
            tool::apply(input.as_deref(), &opt).map(drop)
        }
    })
}
