//! `zupt`: direct double integration and zero-velocity-update integration of `acc_free`
//! over each task. `docs/zupt.md` describes the method, the flags and every decision.

pub mod detectors;
pub mod integrate;
pub mod rest_motion;
pub mod rts;
pub mod tool;
pub mod velocity;

#[cfg(test)]
mod tests;

use std::path::PathBuf;

use serde::Serialize;

use imutraj_core::error::{Error, Result};
use imutraj_core::schema;

use detectors::{Detector, Params};

pub use tool::{process, run};

/// Gravity of the defaults, m/s².
pub(crate) const G: f64 = schema::G;

/// `--method rts`: smoothed velocity, m/s, task frame.
pub const VEL_RTS: &str = "vel_rts";
/// `--method rts`: smoothed position, m, task frame.
pub const POS_RTS: &str = "pos_rts";

/// What `zupt` adds beside direct integration and ZUPT.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Method {
    /// ZUPT integration only (the four fields).
    #[cfg_attr(feature = "clap", value(help = None::<&str>))]
    Zupt,
    /// Also the RTS smoother's `vel_rts`, `pos_rts` ([`rts`]).
    #[cfg_attr(feature = "clap", value(help = None::<&str>))]
    Rts,
}

/// Where the zero-velocity samples come from.
///
/// `zupt --help` describes the values in the flag's own help, so the variants carry no clap
/// help of their own.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum ZvSource {
    /// `phase` when the stream has it, otherwise the detector.
    #[cfg_attr(feature = "clap", value(help = None::<&str>))]
    Auto,
    /// Labels: `phase == 0` (or null) is at rest.
    #[cfg_attr(feature = "clap", value(help = None::<&str>))]
    Phase,
    /// Skog detector on `acc` and `gyr`.
    #[cfg_attr(feature = "clap", value(help = None::<&str>))]
    Detector,
}

#[derive(Debug, Clone)]
pub struct Options {
    pub zv: ZvSource,
    pub detector: Params,
    /// Remove the residual velocity linearly over each dynamic interval (default `true`;
    /// `false` is the thesis's plain ZUPT, `zupt --plain`).
    pub linear: bool,
    /// A time step longer than this is a gap (as `gap: true`), s; `None`: the shared rule
    /// ([`imutraj_core::gap`]: more than 3 nominal steps).
    pub max_dt: Option<f64>,
    /// Largest number of records of a task held in memory; a longer task is skipped and named.
    pub max_task_samples: usize,
    /// Integrate through samples flagged `sat: true` (by default their task is skipped).
    pub allow_saturated: bool,
    /// A task whose residual velocity at a dynamic interval's end exceeds this (m/s) is
    /// named as doubtful ([`DEFAULT_MAX_RESIDUAL_MPS`]; infinity: never).
    pub max_residual: f64,
    /// A task whose velocity change beside a phase bound exceeds this (m/s) is named as
    /// doubtful ([`DEFAULT_MAX_REST_MOTION_MPS`]; infinity: never).
    pub max_rest_motion: f64,
    /// Static time beside each bound over which the velocity change is measured, s.
    pub rest_window: f64,
    pub report: Option<PathBuf>,
    /// `rts`: also run the smoother ([`rts`]) and write `vel_rts`, `pos_rts`.
    pub method: Method,
    pub rts: rts::Params,
}

/// Default `--max-residual`, m/s: above the largest residual of any task of the chapter-3
/// tuning participants (0.064 m/s, ADL001/003/004, docs/zupt.md "Residual check").
pub const DEFAULT_MAX_RESIDUAL_MPS: f64 = 0.08;

/// Default `--max-rest-motion`, m/s (docs/zupt.md "Residual check").
pub const DEFAULT_MAX_REST_MOTION_MPS: f64 = 0.02;
/// Default `--rest-window`, s.
pub const DEFAULT_REST_WINDOW_S: f64 = 0.5;

/// Default `--max-task-samples` (shared with orient).
pub use imutraj_core::taskgroup::MAX_TASK_SAMPLES;

impl Default for Options {
    fn default() -> Self {
        Options {
            zv: ZvSource::Auto,
            detector: Params {
                // Wrist values (docs/zupt.md): OpenShoe's foot-mounted W = 3, σ_a = 0.01,
                // σ_ω = 0.1 °/s, γ = 3e4 flag most of a reach as static at 100 Hz.
                kind: Detector::Shoe,
                window: 11,
                threshold: 3.0,
                sigma_a: 0.05,
                sigma_g: 0.01,
                g: schema::G,
            },
            // Issue 18: the linear de-drift is the default (docs/zupt.md).
            linear: true,
            max_dt: None,
            max_task_samples: MAX_TASK_SAMPLES,
            allow_saturated: false,
            max_residual: DEFAULT_MAX_RESIDUAL_MPS,
            max_rest_motion: DEFAULT_MAX_REST_MOTION_MPS,
            rest_window: DEFAULT_REST_WINDOW_S,
            report: None,
            method: Method::Zupt,
            rts: rts::Params::default(),
        }
    }
}

impl Options {
    pub(crate) fn check(&self) -> Result<()> {
        let p = &self.detector;
        for (v, name) in [
            (p.threshold, "--threshold"),
            (p.sigma_a, "--sigma-a"),
            (p.sigma_g, "--sigma-g"),
            (p.g, "--g"),
            (self.max_dt.unwrap_or(1.0), "--max-dt"),
            (if self.max_residual == f64::INFINITY { 1.0 } else { self.max_residual }, "--max-residual"),
            (
                if self.max_rest_motion == f64::INFINITY { 1.0 } else { self.max_rest_motion },
                "--max-rest-motion",
            ),
            (self.rest_window, "--rest-window"),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(Error::usage(format!("{name} must be > 0, got {v}")));
            }
        }
        if self.max_task_samples == 0 {
            return Err(Error::usage("--max-task-samples must be >= 1"));
        }
        if p.window == 0 {
            return Err(Error::usage("--window must be >= 1 sample"));
        }
        self.rts.check().map_err(Error::usage)?;
        Ok(())
    }
}

/// Per-task entry of the report.
#[derive(Debug, Clone, Serialize)]
pub struct TaskReport {
    pub task: Option<i64>,
    pub first_line: usize,
    pub t_start: f64,
    pub t_end: f64,
    pub samples: usize,
    /// `phase` or the detector's name.
    pub zero_velocity_from: &'static str,
    pub zero_velocity_samples: usize,
    pub dynamic_intervals: usize,
    /// Largest residual velocity norm at the end of a dynamic interval, m/s.
    pub max_residual_velocity: Option<f64>,
    /// Time of the interval end where `max_residual_velocity` was reached, s.
    pub max_residual_t: Option<f64>,
    /// Largest velocity change over the static samples next to a phase bound (up to
    /// `--rest-window` s), m/s: the hand's speed at the bound ([`rest_motion`]).
    pub rest_motion: Option<f64>,
    /// Time of that bound, s.
    pub rest_motion_t: Option<f64>,
    /// `rest_motion` exceeds `--max-rest-motion` or `max_residual_velocity` exceeds
    /// `--max-residual`: the zero-velocity assumption, the
    /// phases or the orientation failed in this task (issue 18 item 5; thesis §3.5's subject 6).
    pub doubtful: bool,
    /// Intervals that run to the end with no zero-velocity sample after them.
    pub open_intervals: usize,
    /// Position at the task's last sample, m, task frame.
    pub pos_ddi_end: Option<[f64; 3]>,
    pub pos_zupt_end: Option<[f64; 3]>,
    /// Samples of the task flagged `sat: true` (counted also with `--allow-saturated`).
    pub saturated_samples: usize,
    /// Why the task was not integrated (its fields are null), or null.
    pub skipped: Option<String>,
    /// `--method rts` only: the smoother's estimates.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rts: Option<RtsReport>,
}

/// The smoother's per-task estimates (`--method rts`).
#[derive(Debug, Clone, Serialize)]
pub struct RtsReport {
    /// Smoothed accelerometer bias at the first sample, m/s², sensor frame.
    pub acc_bias: [f64; 3],
    /// Smoothed gyroscope bias at the first sample, rad/s, sensor frame.
    pub gyr_bias: [f64; 3],
    /// Gravity used, m/s².
    pub g: f64,
    /// Samples with observations (static samples, and the last in phase mode); 0: the
    /// task's `vel_rts`, `pos_rts` are null.
    pub updates: usize,
    /// Position at the task's last sample, m, task frame.
    pub pos_rts_end: [f64; 3],
}

#[derive(Debug, Clone, Serialize)]
pub struct Report {
    pub tool: &'static str,
    pub zero_velocity: &'static str,
    /// `linear` (the default) or `plain` (`--plain`, the thesis's ZUPT).
    pub zupt: &'static str,
    pub linear_drift_removal: bool,
    /// `zupt` or `rts`.
    pub method: &'static str,
    /// `--allow-saturated`: saturated samples were integrated like any other.
    pub allow_saturated: bool,
    /// `--max-residual`, m/s (null: infinite, not judged).
    pub max_residual_velocity_limit: Option<f64>,
    /// `--max-rest-motion`, m/s (null: infinite, not judged).
    pub rest_motion_limit: Option<f64>,
    /// `--rest-window`, s.
    pub rest_window_s: f64,
    /// Tasks whose `doubtful` is true.
    pub doubtful_tasks: Vec<Option<i64>>,
    pub records: usize,
    /// Records outside tasks (their fields are null).
    pub records_outside_tasks: usize,
    pub tasks: Vec<TaskReport>,
    pub skipped_tasks: Vec<Option<i64>>,
}
