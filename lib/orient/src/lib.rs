//! `orient`: per-task orientation (sensor → task frame) and free acceleration.
//!
//! For each task (field `task`; a stream without that field is one task from its first
//! sample) the initial attitude comes from the static period before the task
//! ([`valenti`]), then a Madgwick filter ([`madgwick`]) runs from the task's first sample
//! to the next task's first sample, re-expressed in the task frame ([`taskframe`]).
//! `--method rest-anchored` replaces the filter with the offline smoother of [`rest`],
//! anchored on every static period the segmentation labelled.
//! `docs/orient.md` describes the method, the flags and every decision.

pub mod accbias;
pub mod fixed;
pub mod madgwick;
pub mod rest;
mod static_run;
pub mod taskframe;
pub mod tool;
pub mod valenti;
pub mod vqf;

/// An exact synthetic stream for tests (this crate's and zupt's, through the `synth` feature).
#[cfg(any(test, feature = "synth"))]
pub mod synth;
#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_rest;

use std::path::PathBuf;

use serde::Serialize;

use imutraj_core::error::{Error, Result};
use imutraj_core::schema;

pub use tool::{process, run};

/// How gravity is removed from the task-frame acceleration.
///
/// `orient --help` describes both values in the flag's own help, so the variants carry no
/// clap help of their own.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Gravity {
    /// Subtract the mean task-frame acceleration over the task window (the thesis).
    #[cfg_attr(feature = "clap", value(help = None::<&str>))]
    Mean,
    /// Subtract `g` along +z.
    #[cfg_attr(feature = "clap", value(help = None::<&str>))]
    Model,
}

/// The attitude estimator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Method {
    /// Valenti's initial attitude, then Madgwick's filter (the thesis).
    #[cfg_attr(feature = "clap", value(help = None::<&str>))]
    Madgwick,
    /// The offline smoother of [`rest`], anchored on the static labels.
    #[cfg_attr(feature = "clap", value(help = None::<&str>))]
    RestAnchored,
    /// VQF 6D, online ([`vqf::Vqf`]).
    #[cfg_attr(feature = "clap", value(help = None::<&str>))]
    Vqf,
    /// VQF 6D, offline ([`vqf::offline`]).
    #[cfg_attr(feature = "clap", value(help = None::<&str>))]
    VqfOffline,
}

impl Method {
    /// Methods that hold a task's whole segment and solve it at its end.
    pub fn holds(self) -> bool {
        !matches!(self, Method::Madgwick)
    }

    /// The name of `--method`.
    pub fn name(self) -> &'static str {
        match self {
            Method::Madgwick => "madgwick",
            Method::RestAnchored => "rest-anchored",
            Method::Vqf => "vqf",
            Method::VqfOffline => "vqf-offline",
        }
    }
}

/// `--acc-bias`: the accelerometer bias of `--method rest-anchored`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum AccBias {
    /// Estimated per task segment from its still cores ([`accbias`]) and subtracted.
    #[cfg_attr(feature = "clap", value(help = None::<&str>))]
    Static,
    /// Left in (the accelerometer as calibrated).
    #[cfg_attr(feature = "clap", value(help = None::<&str>))]
    None,
}

/// Options of `orient` (flags of the binary).
#[derive(Debug, Clone)]
pub struct Options {
    pub method: Method,
    /// How rest-anchored spreads its end-of-phase correction.
    pub spread: rest::Spread,
    /// Whether rest-anchored estimates and subtracts the accelerometer bias.
    pub acc_bias: AccBias,
    /// Madgwick β, rad/s.
    pub beta: f64,
    /// MARG form (uses the magnetometer in the filter).
    pub marg: bool,
    /// Use the magnetometer (initial heading, MARG) when present.
    pub use_mag: bool,
    /// Subtract the mean gyroscope of the static period before each task.
    pub gyro_bias: bool,
    pub gravity: Gravity,
    /// Gravity for `Gravity::Model`, m/s².
    pub g: f64,
    /// A sample is static when ‖gyr‖ is below this, rad/s.
    pub static_gyr: f64,
    /// Longest static period used before a task (the most recent part), s.
    pub static_max: f64,
    /// A time step longer than this is a gap (as `gap: true`), s; `None`: the shared rule
    /// ([`imutraj_core::gap`]: more than 3 nominal steps).
    pub max_dt: Option<f64>,
    /// Largest number of records of a task held in memory (the task window with `--gravity
    /// mean`, the segment with `--method rest-anchored`); a longer task is skipped and named.
    pub max_task_samples: usize,
    /// Integrate through samples flagged `sat: true` (by default a saturated sample stops
    /// the filter as a gap does, and is never part of a static period).
    pub allow_saturated: bool,
    pub report: Option<PathBuf>,
}

/// Default `--max-task-samples` (shared with zupt).
pub use imutraj_core::taskgroup::MAX_TASK_SAMPLES;

impl Default for Options {
    fn default() -> Self {
        Options {
            method: Method::Madgwick,
            spread: rest::Spread::Time,
            acc_bias: AccBias::Static,
            beta: 0.03,
            marg: false,
            use_mag: true,
            gyro_bias: true,
            gravity: Gravity::Mean,
            g: schema::G,
            static_gyr: 0.1,
            static_max: 2.0,
            max_dt: None,
            max_task_samples: MAX_TASK_SAMPLES,
            allow_saturated: false,
            report: None,
        }
    }
}

impl Options {
    pub(crate) fn check(&self) -> Result<()> {
        let pos = |v: f64, name: &str| {
            if v > 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err(Error::usage(format!("{name} must be > 0, got {v}")))
            }
        };
        if !(self.beta >= 0.0 && self.beta.is_finite()) {
            return Err(Error::usage(format!("--beta must be >= 0, got {}", self.beta)));
        }
        pos(self.g, "--g")?;
        pos(self.static_gyr, "--static-gyr")?;
        pos(self.static_max, "--static-max")?;
        if self.max_task_samples == 0 {
            return Err(Error::usage("--max-task-samples must be >= 1"));
        }
        self.max_dt.map_or(Ok(()), |m| pos(m, "--max-dt"))
    }
}

/// Per-task entry of the report (`docs/orient.md`).
#[derive(Debug, Clone, Serialize)]
pub struct TaskReport {
    /// Task label (`null` for a stream without `task`).
    pub task: Option<i64>,
    pub first_line: usize,
    pub t_start: f64,
    /// Last sample of the task window (the task's own samples).
    pub t_end: f64,
    /// Samples from the task's start to the next task's start.
    pub samples: usize,
    pub window_samples: usize,
    pub static_samples: usize,
    pub static_s: f64,
    pub acc_static_norm: f64,
    /// Mean gyroscope of the static period, rad/s (subtracted unless `--no-gyro-bias`).
    pub gyr_bias: [f64; 3],
    pub gyr_bias_subtracted: bool,
    /// `mag` or `zero` (Valenti's heading from the magnetometer, or none).
    pub heading_source: &'static str,
    /// Heading of the sensor x axis in the earth frame (magnetic when `mag`), degrees.
    pub heading_deg: Option<f64>,
    /// Initial attitude sensor → earth frame, `[w,x,y,z]`.
    pub q0_earth: [f64; 4],
    /// Mean task-frame acceleration over the task window (`--gravity mean`), m/s².
    pub acc_mean: Option<[f64; 3]>,
    /// Time of the sample whose mocap pose fixes the reference task frame.
    pub ref_origin_t: Option<f64>,
    pub steps_without_acc: usize,
    pub steps_zero_gradient: usize,
    /// Samples flagged `sat: true` from the task's start to the next task's start (counted
    /// also with `--allow-saturated`).
    pub saturated_samples: usize,
    /// Why the task's fields are (partly) null, or `null`.
    pub skipped: Option<String>,
    pub warnings: Vec<String>,
    /// `--method rest-anchored`: the static periods it anchored on (absent otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub static_periods: Option<Vec<StaticPeriodReport>>,
    /// `--method rest-anchored --acc-bias static`: the estimate (absent otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub acc_bias: Option<AccBiasReport>,
    /// `--method vqf | vqf-offline`: the filter's sampling time and bias (absent otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub vqf: Option<VqfReport>,
}

/// The VQF of one task segment (report).
#[derive(Debug, Clone, Serialize)]
pub struct VqfReport {
    /// Nominal sampling time (the median step of the segment), s.
    pub ts: f64,
    /// Gyroscope bias estimate at the segment's first and last sample, rad/s.
    pub bias_first: [f64; 3],
    pub bias_last: [f64; 3],
    /// Samples in a detected rest phase.
    pub rest_samples: usize,
}

/// The accelerometer bias of one task segment (`--acc-bias static`, report).
#[derive(Debug, Clone, Serialize)]
pub struct AccBiasReport {
    /// Subtracted from `acc`, m/s².
    pub bias: [f64; 3],
    /// Still cores it was estimated from.
    pub cores: usize,
    /// Posterior standard deviation along the best / worst determined direction, m/s²
    /// (0.0416 = the prior: the cores say nothing there).
    pub sigma_best: f64,
    pub sigma_worst: f64,
    /// RMS of ‖a_i − b‖ − g over the cores, m/s².
    pub residual_rms: f64,
    /// The estimate exceeded 90 mg and was scaled down to it.
    pub capped: bool,
}

/// One static period of `--method rest-anchored` (report).
#[derive(Debug, Clone, Serialize)]
pub struct StaticPeriodReport {
    pub t_start: f64,
    pub t_end: f64,
    /// ‖mean acc‖, m/s².
    pub acc_norm: f64,
    /// Mean gyroscope (the bias there), rad/s.
    pub gyr_bias: [f64; 3],
    /// Inclination correction δ at its start (0 for the first), degrees.
    pub correction_deg: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct Report {
    pub tool: &'static str,
    /// `rest-anchored`, `vqf`, `vqf-offline` (absent for Madgwick, whose report is unchanged).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub method: Option<&'static str>,
    /// `time` or `angle` (rest-anchored only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub spread: Option<&'static str>,
    /// `static` or `none` (rest-anchored only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub acc_bias: Option<&'static str>,
    pub beta: f64,
    pub form: &'static str,
    pub gravity: &'static str,
    pub g: f64,
    pub gyro_bias: bool,
    pub static_gyr: f64,
    /// `--allow-saturated`: saturated samples were integrated like any other.
    pub allow_saturated: bool,
    pub records: usize,
    /// Records before the first task (their fields are null).
    pub records_before_first_task: usize,
    pub tasks: Vec<TaskReport>,
    /// Labels of tasks with a `skipped` reason.
    pub skipped_tasks: Vec<Option<i64>>,
}
