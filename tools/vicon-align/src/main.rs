//! `vicon-align`: put a calibrated IMU stream on the mocap clock and attach the mocap
//! reference pose to every mocap frame (docs/vicon-align.md).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use imutraj_align::Options;

/// Align an IMU stream (stdin) with optical motion capture: delay and clock drift from the
/// cross-correlation of the angular-rate norms, then one record per mocap frame inside the
/// overlap with the IMU interpolated onto it and `ref_pos`, `ref_q`, `ref_gyr` attached.
#[derive(Parser)]
#[command(version)]
struct Args {
    /// Mocap stream (NDJSON): `markers` {name: [x,y,z] m or null} per frame, or a rigid-body
    /// pose `ref_q` (+ `ref_pos`) used as it is.
    #[arg(long, value_name = "FILE")]
    mocap: PathBuf,
    /// Write the alignment report (JSON) here.
    #[arg(long, value_name = "FILE")]
    report: Option<PathBuf>,
    /// Correlation window in seconds (the first one; drift uses one at each end).
    #[arg(long, default_value_t = 120.0, value_name = "S")]
    window: f64,
    /// Cluster markers O,X,Y (x = X − O, z = x × (Y − O), y = z × x).
    #[arg(long, default_value = "O,X,Y", value_name = "O,X,Y", value_delimiter = ',')]
    cluster: Vec<String>,
    /// Marker whose position is `ref_pos` [default: the cluster's O].
    #[arg(long, value_name = "MARKER")]
    origin: Option<String>,
    /// Low-pass cut-off for the markers in Hz, zero-phase (0 = no filter).
    #[arg(long, default_value_t = 6.0, value_name = "HZ")]
    cutoff: f64,
    /// Butterworth order of the designed filter (the forward-backward pass doubles it).
    #[arg(long, default_value_t = 2, value_name = "N")]
    order: usize,
    /// Longest marker occlusion filled, in seconds (cubic Hermite); longer gaps stay null.
    #[arg(long, default_value_t = 0.1, value_name = "S")]
    max_gap: f64,
    /// Largest |delay| searched, in seconds.
    #[arg(long, default_value_t = 600.0, value_name = "S")]
    max_lag: f64,
    /// Do not estimate clock drift (delay only).
    #[arg(long)]
    no_drift: bool,
    /// Weakest accepted peak correlation (below it: error).
    #[arg(long, default_value_t = 0.5, value_name = "R")]
    min_peak: f64,
    /// Error when a second correlation peak reaches this fraction of the best.
    #[arg(long, default_value_t = 0.95, value_name = "F")]
    max_second: f64,
    /// An IMU sample interval longer than this many median intervals is a gap (shorter ones,
    /// up to 5 lost BLE packets, are interpolated).
    #[arg(long, default_value_t = 6.5, value_name = "F")]
    gap_factor: f64,
    /// Refuse the mocap when, after alignment, the gyroscope and the cluster's angular
    /// velocity disagree by more than this residual ratio with the best IMU-to-cluster
    /// rotation (0 = identical, about 1.4 = unrelated; `inf` accepts any pairing).
    #[arg(long, default_value_t = imutraj_align::pairing::DEFAULT_MAX_RESIDUAL, value_name = "F")]
    max_residual: f64,
    /// Express the reference in the sensor's frame: `ref_q` and `ref_gyr` turned by the
    /// IMU-to-cluster rotation fitted from the two angular velocities (the report's
    /// `pairing.cluster_to_sensor_q`), for a cluster not taped parallel to the sensor. Applied
    /// only when the pairing is decided and the rates turn about more than one axis.
    #[arg(long)]
    mount: bool,
    /// IMU input stream [default: standard input].
    input: Option<PathBuf>,
}

fn main() -> ExitCode {
    let a = Args::parse();
    imutraj_core::cli::run("vicon-align", || {
        let [o, x, y]: [String; 3] = a
            .cluster
            .clone()
            .try_into()
            .map_err(|_| imutraj_core::Error::usage("--cluster needs three marker names O,X,Y"))?;
        let opts = Options {
            mocap: a.mocap,
            report: a.report,
            window_s: a.window,
            cluster: [o, x, y],
            origin: a.origin,
            cutoff_hz: a.cutoff,
            order: a.order,
            max_gap_s: a.max_gap,
            max_lag_s: a.max_lag,
            drift: !a.no_drift,
            min_peak: a.min_peak,
            max_second: a.max_second,
            gap_factor: a.gap_factor,
            max_residual: a.max_residual,
            mount: a.mount,
        };
        imutraj_align::run(a.input.as_deref(), &opts).map(drop)
    })
}
