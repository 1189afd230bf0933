//! `orient`: per-task orientation (sensor → task frame) with Valenti's initial attitude
//! and Madgwick's filter, and the free acceleration in the task frame.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use imutraj_orient::fixed::FixedOptions;
use imutraj_orient::rest::Spread;
use imutraj_orient::{AccBias, Gravity, Method, Options};

/// Orientation of the sensor in each task's frame (`q`), the acceleration in that frame
/// with gravity removed (`acc_free`) and, when the stream carries the mocap pose, the
/// reference position in the same frame (`ref_task`).
///
/// Per task (field `task`; a stream without it is one task from its first sample): the
/// initial attitude from the static period before the task (Valenti et al. 2015), then
/// Madgwick's filter (2011) from the task's start to the next task. See docs/orient.md.
///
/// `--method rest-anchored` (offline, the whole task in memory): the gyroscope bias from
/// every static period the segmentation labelled (`moving: false`, not in a phase 1–4),
/// interpolated between them; the bias-corrected gyroscope integrated through the task;
/// its inclination pulled onto the mean accelerometer of each static period, the
/// correction spread over the dynamic phase between two of them.
///
/// `--method vqf | vqf-offline` (Laidig & Seel 2023, 6D; each task segment in memory): rest
/// detected from the signals, the gyroscope bias re-estimated in every rest phase, the
/// accelerometer low-pass filtered in an almost-inertial frame; `vqf-offline` runs it
/// forwards and backwards and filters with zero phase.
#[derive(Parser)]
#[command(version)]
struct Args {
    /// Input stream (default: standard input).
    input: Option<PathBuf>,
    /// Attitude estimator: `madgwick` (the thesis), `rest-anchored` (needs the fields
    /// `task`, `phase` and `moving` of dynamos-segment; holds each task in memory), `vqf`
    /// or `vqf-offline` (VQF 6D online / offline; hold each task in memory).
    #[arg(long, value_enum, default_value_t = Method::Madgwick)]
    method: Method,
    /// rest-anchored: spread each phase's end correction linearly in `time` or in the
    /// accumulated rotation `angle`.
    #[arg(long, value_enum, default_value_t = Spread::Time)]
    spread: Spread,
    /// rest-anchored: `static` estimates the accelerometer bias of each task segment from
    /// its still cores (the gravity norm seen in several orientations must be --g) and
    /// subtracts it; `none` leaves the calibrated accelerometer as it is.
    #[arg(long, value_enum, default_value_t = AccBias::Static)]
    acc_bias: AccBias,
    /// Madgwick gain β, rad/s (the thesis used 0.03).
    #[arg(long, default_value_t = 0.03)]
    beta: f64,
    /// Use the MARG form of the filter (magnetometer in the correction step).
    #[arg(long)]
    marg: bool,
    /// Ignore the magnetometer, also for the initial heading.
    #[arg(long, conflicts_with = "marg")]
    no_mag: bool,
    /// Keep the gyroscope bias (the thesis's behaviour); by default the mean gyroscope of
    /// the static period before each task is subtracted.
    #[arg(long)]
    no_gyro_bias: bool,
    /// Gravity removal: `mean` subtracts the task-frame acceleration's mean over the task
    /// (the thesis), `model` subtracts g along +z.
    #[arg(long, value_enum, default_value_t = Gravity::Mean)]
    gravity: Gravity,
    /// Gravity for `--gravity model`, m/s².
    #[arg(long, default_value_t = imutraj_core::schema::G)]
    g: f64,
    /// Static threshold on the angular velocity norm, rad/s.
    #[arg(long, default_value_t = 0.1)]
    static_gyr: f64,
    /// Longest static period used before a task (its most recent part), s.
    #[arg(long, default_value_t = 2.0)]
    static_max: f64,
    /// A time step longer than this counts as a gap (like `gap: true`), s. Default: the
    /// shared rule, a step longer than 3 nominal steps (docs/schema.md, "Time gaps").
    #[arg(long, value_name = "SECONDS")]
    max_dt: Option<f64>,
    /// Largest task held in memory, in samples; a longer task is skipped and named, its
    /// fields null (a stream without `task` is one task).
    #[arg(long, default_value_t = imutraj_orient::MAX_TASK_SAMPLES)]
    max_task_samples: usize,
    /// The sensor does not rotate (a cart on rails, thesis ch. 2): `q` is the identity and
    /// `acc_free` is `acc` minus its mean over the first SECONDS of the stream, in the
    /// sensor frame. The window must be static (‖gyr‖ < --static-gyr).
    #[arg(long, value_name = "SECONDS", conflicts_with_all = ["marg", "no_gyro_bias", "gravity"])]
    fixed_frame: Option<f64>,
    /// Integrate through samples flagged `sat: true` (sensor at full scale). By default a
    /// saturated sample stops the filter like a gap: the task is skipped and named.
    #[arg(long)]
    allow_saturated: bool,
    /// Write a JSON report (per-task initial attitude, bias, skipped tasks) to this file.
    #[arg(long)]
    report: Option<PathBuf>,
}

fn main() -> ExitCode {
    let a = Args::parse();
    if let Some(window_s) = a.fixed_frame {
        let opt = FixedOptions { window_s, static_gyr: a.static_gyr, report: a.report };
        return imutraj_core::cli::run("orient", || {
            imutraj_orient::fixed::run(a.input.as_deref(), &opt).map(drop)
        });
    }
    let opt = Options {
        method: a.method,
        spread: a.spread,
        acc_bias: a.acc_bias,
        beta: a.beta,
        marg: a.marg,
        use_mag: !a.no_mag,
        gyro_bias: !a.no_gyro_bias,
        gravity: a.gravity,
        g: a.g,
        static_gyr: a.static_gyr,
        static_max: a.static_max,
        max_dt: a.max_dt,
        max_task_samples: a.max_task_samples,
        allow_saturated: a.allow_saturated,
        report: a.report,
    };
    let mut warn = |w: &str| eprintln!("orient: {w}");
    imutraj_core::cli::run("orient", || {
        imutraj_orient::tool::run(a.input.as_deref(), &opt, &mut warn).map(drop)
    })
}
