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
    /// Name a task whose residual velocity at the end of a dynamic interval exceeds this,
    /// m/s: the orientation drifted or the phases are misplaced there. A warning, and
    /// `doubtful` in the report; `inf` judges no task. The default is above every task of
    /// the chapter-3 tuning participants (docs/zupt.md, "Residual check").
    #[arg(long, value_name = "M_PER_S", default_value_t = imutraj_zupt::DEFAULT_MAX_RESIDUAL_MPS)]
    max_residual: f64,
    /// Name a task whose velocity changes by more than this (m/s) inside the static samples
    /// beside a phase bound: the hand still moved where the phases say it rests (the
    /// thesis's "residual velocity before and after" the phases, §3.5). `inf`: never.
    #[arg(long, value_name = "M_PER_S", default_value_t = imutraj_zupt::DEFAULT_MAX_REST_MOTION_MPS)]
    max_rest_motion: f64,
    /// Static time beside each phase bound over which `--max-rest-motion` is measured, s.
    #[arg(long, value_name = "SECONDS", default_value_t = imutraj_zupt::DEFAULT_REST_WINDOW_S)]
    rest_window: f64,
    /// Write a JSON report (per-task residual velocity, skipped tasks) to this file.
    #[arg(long)]
    report: Option<PathBuf>,
    /// `rts` also writes `vel_rts`, `pos_rts`: a zero-velocity-aided error-state Kalman
    /// filter on `acc`, `gyr` from orient's `q`, smoothed (Rauch–Tung–Striebel) over each
    /// task. The `--rts-*` flags set its noise (defaults: the bluebuddy sensor, docs/zupt.md).
    #[arg(long, value_enum, default_value_t = Method::Zupt)]
    method: Method,
    #[command(flatten)]
    rts: rts::Flags,
}

fn main() -> ExitCode {
    let a = Args::parse();
    let rts = a.rts.params();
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
        max_residual: a.max_residual,
        max_rest_motion: a.max_rest_motion,
        rest_window: a.rest_window,
        report: a.report,
        method: a.method,
        rts,
    };
    let mut warn = |w: &str| eprintln!("zupt: {w}");
    imutraj_core::cli::run("zupt", || imutraj_zupt::tool::run(a.input.as_deref(), &opt, &mut warn).map(drop))
}
