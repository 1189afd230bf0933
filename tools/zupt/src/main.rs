//! `zupt`: direct double integration and zero-velocity-update integration per task.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use imutraj_zupt::detectors::{Detector, Params};
use imutraj_zupt::{Method, Options, ZvSource, rts};

/// Integrate `acc_free` (from orient) over each task: `vel_ddi`, `pos_ddi` by direct
/// double integration (cumulative trapezoid, like MATLAB cumtrapz) and `vel_zupt`,
/// `pos_zupt` with zero-velocity updates (velocity integrated only inside dynamic phases,
/// zero in static ones, the residual at each phase's end removed linearly unless `--plain`).
///
/// Zero velocity comes from `phase` (dynamos-segment: 0 = static) or, when the stream has
/// no `phase`, from a Skog et al. 2010 detector on `acc` and `gyr`. A task with a gap is
/// not integrated: its fields are null. Outside tasks the four fields are null. See
/// docs/zupt.md.
#[derive(Parser)]
#[command(version)]
struct Args {
    /// Input stream (default: standard input).
    input: Option<PathBuf>,
    /// Where zero velocity comes from: `auto` uses `phase` when the stream has it.
    #[arg(long, value_enum, default_value_t = ZvSource::Auto)]
    zero_velocity: ZvSource,
    /// The thesis's plain ZUPT: keep the residual velocity at each interval's end instead of
    /// removing it linearly over the interval (the default removes it).
    #[arg(long)]
    plain: bool,
    /// Remove the residual velocity linearly over each dynamic interval: the default; kept
    /// as a no-op for scripts that pass it.
    #[arg(long, conflicts_with = "plain")]
    linear: bool,
    /// Zero-velocity detector (Skog et al. 2010).
    #[arg(long, value_enum, default_value_t = Detector::Shoe)]
    detector: Detector,
    /// Detector window W, samples (centred).
    #[arg(long, default_value_t = 11)]
    window: usize,
    /// Detector threshold γ (zero velocity where the statistic is below it).
    #[arg(long, default_value_t = 3.0)]
    threshold: f64,
    /// Detector accelerometer noise σ_a, m/s².
    #[arg(long, default_value_t = 0.05)]
    sigma_a: f64,
    /// Detector gyroscope noise σ_ω, rad/s.
    #[arg(long, default_value_t = 0.01)]
    sigma_g: f64,
    /// Gravity for the SHOE and MAG detectors, m/s².
    #[arg(long, default_value_t = imutraj_core::schema::G)]
    g: f64,
    /// A time step longer than this counts as a gap (like `gap: true`), s. Default: the
    /// shared rule, a step longer than 3 nominal steps (docs/schema.md, "Time gaps").
    #[arg(long, value_name = "SECONDS")]
    max_dt: Option<f64>,
    /// Largest task held in memory, in samples; a longer task is skipped and named, its
    /// fields null (a stream without `task` is one task).
    #[arg(long, default_value_t = imutraj_zupt::MAX_TASK_SAMPLES)]
    max_task_samples: usize,
    /// Integrate through samples flagged `sat: true` (sensor at full scale). By default a
    /// task with a saturated sample is skipped and named, like a task with a gap.
    #[arg(long)]
    allow_saturated: bool,
    /// Write a JSON report (per-task residual velocity, skipped tasks) to this file.
    #[arg(long)]
    report: Option<PathBuf>,
    /// `rts` also writes `vel_rts`, `pos_rts`: a zero-velocity-aided error-state Kalman
    /// filter on `acc`, `gyr` from orient's `q`, smoothed (Rauch–Tung–Striebel) over each
    /// task. The `--rts-*` flags set its noise (defaults: the bluebuddy sensor, docs/zupt.md).
    #[arg(long, value_enum, default_value_t = Method::Zupt)]
    method: Method,
    /// Accelerometer noise density, m/s²/√Hz [default: 200 µg/√Hz = 0.00196].
    #[arg(long, value_name = "M_S2_RTHZ")]
    rts_acc_noise: Option<f64>,
    /// Gyroscope noise density, rad/s/√Hz [default: 4e-4; the sensor's 7 mdps/√Hz = 1.22e-4
    /// raised on the tuning split, docs/zupt.md].
    #[arg(long, value_name = "RAD_S_RTHZ")]
    rts_gyr_noise: Option<f64>,
    /// Accelerometer bias random walk, m/s²/√s [default: 1.3e-4].
    #[arg(long, value_name = "M_S2_RTS")]
    rts_acc_bias_walk: Option<f64>,
    /// Gyroscope bias random walk, rad/s/√s [default: 4e-4 dps/√s = 7.0e-6].
    #[arg(long, value_name = "RAD_S_RTS")]
    rts_gyr_bias_walk: Option<f64>,
    /// Initial accelerometer bias σ, m/s² [default: 3 mg = 0.0294].
    #[arg(long, value_name = "M_S2")]
    rts_acc_bias: Option<f64>,
    /// Initial gyroscope bias σ, rad/s [default: 0.3 dps = 0.00524].
    #[arg(long, value_name = "RAD_S")]
    rts_gyr_bias: Option<f64>,
    /// Initial tilt σ, rad [default: 0.01].
    #[arg(long, value_name = "RAD")]
    rts_tilt: Option<f64>,
    /// Zero-velocity observation σ, m/s [default: 0.005].
    #[arg(long, value_name = "M_S")]
    rts_zv: Option<f64>,
    /// Gravity-direction observation σ in static samples, m/s² [default: 0.05].
    #[arg(long, value_name = "M_S2")]
    rts_gravity: Option<f64>,
    /// Zero-angular-rate observation σ in static samples, rad/s [default: 0.01].
    #[arg(long, value_name = "RAD_S")]
    rts_rate: Option<f64>,
    /// Do not observe the gravity direction.
    #[arg(long)]
    rts_no_gravity: bool,
    /// Do not observe zero angular rate.
    #[arg(long)]
    rts_no_rate: bool,
    /// Gravity, m/s² [default: the mean ‖acc‖ over the task's static samples].
    #[arg(long, value_name = "M_S2")]
    rts_g: Option<f64>,
}

/// The smoother's parameters: each flag given replaces its default.
fn rts_params(a: &Args) -> rts::Params {
    let d = rts::Params::default();
    rts::Params {
        acc_noise: a.rts_acc_noise.unwrap_or(d.acc_noise),
        gyr_noise: a.rts_gyr_noise.unwrap_or(d.gyr_noise),
        acc_bias_walk: a.rts_acc_bias_walk.unwrap_or(d.acc_bias_walk),
        gyr_bias_walk: a.rts_gyr_bias_walk.unwrap_or(d.gyr_bias_walk),
        acc_bias_sigma: a.rts_acc_bias.unwrap_or(d.acc_bias_sigma),
        gyr_bias_sigma: a.rts_gyr_bias.unwrap_or(d.gyr_bias_sigma),
        tilt_sigma: a.rts_tilt.unwrap_or(d.tilt_sigma),
        zv_sigma: a.rts_zv.unwrap_or(d.zv_sigma),
        gravity_sigma: if a.rts_no_gravity { None } else { a.rts_gravity.or(d.gravity_sigma) },
        rate_sigma: if a.rts_no_rate { None } else { a.rts_rate.or(d.rate_sigma) },
        g: a.rts_g.or(d.g),
        ..d
    }
}

fn main() -> ExitCode {
    let a = Args::parse();
    let rts = rts_params(&a);
    let opt = Options {
        zv: a.zero_velocity,
        detector: Params {
            kind: a.detector,
            window: a.window,
            threshold: a.threshold,
            sigma_a: a.sigma_a,
            sigma_g: a.sigma_g,
            g: a.g,
        },
        // `--linear` is the default (issue 18); only `--plain` turns it off.
        linear: !a.plain,
        max_dt: a.max_dt,
        max_task_samples: a.max_task_samples,
        allow_saturated: a.allow_saturated,
        report: a.report,
        method: a.method,
        rts,
    };
    let mut warn = |w: &str| eprintln!("zupt: {w}");
    imutraj_core::cli::run("zupt", || imutraj_zupt::tool::run(a.input.as_deref(), &opt, &mut warn).map(drop))
}
