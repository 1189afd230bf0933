//! `imu-sim`: simulate IMU, mocap and ground truth for the study's protocols.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand, ValueEnum};
use imutraj_sim as sim;

/// Simulate a wrist IMU, a Vicon marker cluster and the ground truth, for the calibration,
/// workbench and reach-to-grasp protocols (or from real mocap). Each recording is written as
/// imu.ndjson (IMU clock), mocap.ndjson and truth.ndjson (mocap clock) and meta.json.
#[derive(Parser)]
#[command(version)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Clone, Copy, ValueEnum)]
enum NoiseArg {
    /// Ideal sensor and mocap (the clock offset and drift remain).
    None,
    /// A typical LSM9DS1-class sensor and Vicon.
    Typical,
    /// Worst-case offsets, 3x errors and noise, more occlusions.
    Harsh,
}

#[derive(Args)]
struct CommonArgs {
    /// Output directory (created if needed).
    #[arg(long)]
    out: PathBuf,
    /// Random seed: the same seed gives the same sensor in every protocol and the same bytes.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Sensor and mocap error level.
    #[arg(long, value_enum, default_value = "typical")]
    noise: NoiseArg,
}

#[derive(Subcommand)]
enum Cmd {
    /// Six static poses and a rotation about each axis, labelled with `pose` (into DIR/).
    Calib {
        #[command(flatten)]
        common: CommonArgs,
        /// Angle of each axis rotation, degrees (negative: clockwise seen from the axis tip).
        #[arg(long, default_value_t = 360.0, allow_negative_numbers = true)]
        angle: f64,
    },
    /// Cart slides on rails, four runs into DIR/{x_pos,x_neg,y_pos,y_neg}/.
    Bench {
        #[command(flatten)]
        common: CommonArgs,
        /// Slides per run.
        #[arg(long, default_value_t = 30)]
        slides: u32,
        /// Only these runs (repeatable): x_pos, x_neg, y_pos, y_neg.
        #[arg(long)]
        run: Vec<String>,
    },
    /// Drinking tasks of a cohort, into DIR/sNN_tM/ (plus subject.json).
    R2g {
        #[command(flatten)]
        common: CommonArgs,
        /// Number of subjects.
        #[arg(long, default_value_t = 11)]
        subjects: u32,
        /// Trials per subject.
        #[arg(long, default_value_t = 3)]
        trials: u32,
        /// Drinking tasks per trial.
        #[arg(long, default_value_t = 25)]
        tasks: u32,
        /// Generate only this subject's recording (with --trial).
        #[arg(long, requires = "trial")]
        subject: Option<u32>,
        /// Generate only this trial (with --subject).
        #[arg(long, requires = "subject")]
        trial: Option<u32>,
        /// Subjects who creep slowly at phase boundaries instead of holding still.
        #[arg(long, value_delimiter = ',', default_value = "6")]
        creep: Vec<u32>,
    },
    /// Synthesise the IMU a real marker cluster carried (e.g. UE-ADL RLAR1..4), into DIR/.
    FromMocap {
        #[command(flatten)]
        common: CommonArgs,
        /// Mocap stream (NDJSON with `t` and `markers`), e.g. from mocap-import.
        #[arg(long)]
        mocap: PathBuf,
        /// The cluster's markers: O (origin, the sensor), X (along sensor x), Y (towards sensor y).
        #[arg(long, value_name = "O=NAME,X=NAME,Y=NAME")]
        markers: String,
        /// Insert static holds of this many seconds at the movement's speed minima.
        #[arg(long, value_name = "SECONDS")]
        hold: Option<f64>,
        /// Number of phases the holds cut the movement into (holds = phases - 1).
        #[arg(long, default_value_t = 4)]
        phases: usize,
        /// Static time before and after the movement, seconds.
        #[arg(long, default_value_t = 5.0)]
        rest: f64,
        /// Low-pass cut-off for the marker positions before differentiating, Hz.
        #[arg(long, default_value_t = 6.0)]
        cutoff: f64,
        /// Subject label written into the streams (an integer stays an integer).
        #[arg(long, default_value = "1")]
        subject: String,
        /// Trial label written into the streams.
        #[arg(long, default_value = "1")]
        trial: String,
    },
}

fn label(s: &str) -> serde_json::Value {
    s.parse::<u64>().map(serde_json::Value::from).unwrap_or_else(|_| serde_json::Value::from(s))
}

fn common(c: &CommonArgs) -> sim::Common {
    let noise = match c.noise {
        NoiseArg::None => sim::Noise::None,
        NoiseArg::Typical => sim::Noise::Typical,
        NoiseArg::Harsh => sim::Noise::Harsh,
    };
    sim::Common { out: c.out.clone(), seed: c.seed, noise }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    imutraj_core::cli::run("imu-sim", || {
        let (what, c, s) = match &cli.cmd {
            Cmd::Calib { common: a, angle } => {
                let c = common(a);
                let s = sim::calib(&c, *angle)?;
                ("calib", c, s)
            }
            Cmd::Bench { common: a, slides, run } => {
                let c = common(a);
                let s = sim::bench(&c, run, *slides)?;
                ("bench", c, s)
            }
            Cmd::R2g { common: a, subjects, trials, tasks, subject, trial, creep } => {
                let c = common(a);
                let only = subject.zip(*trial);
                let o = sim::R2g {
                    subjects: *subjects,
                    trials: *trials,
                    tasks: *tasks,
                    only,
                    creepers: creep.clone(),
                };
                let s = sim::r2g(&c, &o)?;
                ("r2g", c, s)
            }
            Cmd::FromMocap { common: a, mocap, markers, hold, phases, rest, cutoff, subject, trial } => {
                let c = common(a);
                let o = sim::from_mocap::Opts {
                    mocap: mocap.clone(),
                    markers: sim::from_mocap::parse_markers(markers)?,
                    hold: *hold,
                    phases: *phases,
                    rest: *rest,
                    cutoff: *cutoff,
                    subject: label(subject),
                    trial: label(trial),
                };
                let s = sim::from_mocap::run(&c, &o)?;
                ("from-mocap", c, s)
            }
        };
        println!("{}", s.line(what, &c.out));
        Ok(())
    })
}
