//! `dynamos-segment`: movements, drinking tasks and their four phases from a wrist IMU.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use imutraj_segment::Params;
use imutraj_segment::dynamos::Threshold;
use imutraj_segment::edges::{Edges, RestBias};
use imutraj_segment::postprocess::{MergeRule, PostParams};
use imutraj_segment::tool::{self, Options};

/// Segment a wrist IMU stream into movements (DynAMoS, Dotti et al. 2024), drinking tasks
/// and their four phases (thesis §3.3). Reads the whole recording, writes every record back
/// with `moving`, `movement`, `task` and `phase` appended.
#[derive(Parser)]
#[command(version)]
struct Args {
    /// Input stream with `t` (s) and `gyr` (rad/s) (default: standard input).
    input: Option<PathBuf>,
    /// Movement threshold on Ω: `fixed:F` (F · max Ω) or `otsu`.
    #[arg(long, default_value = "fixed:0.11", value_parser = parse_threshold)]
    threshold: Threshold,
    /// Low-pass cut-off on each gyroscope axis, Hz (4th-order Butterworth, zero-phase).
    #[arg(long, default_value_t = 1.5)]
    cutoff: f64,
    /// Movements shorter than ALPHA × median duration are merged (0 < α < 1).
    #[arg(long, default_value_t = 0.8)]
    alpha: f64,
    /// Movements longer than BETA × median duration are split (1 < β < 2).
    #[arg(long, default_value_t = 1.4)]
    beta: f64,
    /// Merge rule: `readme` (closest neighbour, then the other; merged duration in
    /// [αM, βM]) or `code` (closest only; merged duration < βM), see docs.
    #[arg(long, default_value = "readme", value_parser = parse_rule)]
    merge_rule: MergeRule,
    /// Most post-processing passes (stops earlier when a pass changes nothing).
    #[arg(long, default_value_t = 5)]
    passes: usize,
    /// Number of drinking tasks K in the recording: split at the K − 1 longest static gaps
    /// and keep four phases per task. Without it `task` and `phase` are null.
    #[arg(long)]
    tasks: Option<usize>,
    /// Activity threshold of the task split, fraction of max Ω.
    #[arg(long, default_value_t = 0.10)]
    task_threshold: f64,
    /// Move each movement's onset and offset to where Ω crosses F × that movement's own
    /// peak (an addition to DynAMoS, off by default; see docs).
    #[arg(long, value_name = "F")]
    refine: Option<f64>,
    /// Movement edges from a rest detector with hysteresis: each detected movement is
    /// widened to where Ω at --edge-cutoff falls to K × its rest floor (the median over the
    /// samples below the threshold); movements whose rest never reaches it are joined (an
    /// addition to DynAMoS, off by default; see docs).
    #[arg(long, value_name = "K")]
    rest_edges: Option<f64>,
    /// With --rest-edges: measure the edges on the gyroscope less its residual bias, the
    /// per-axis median over the rest beside each edge (0.5 s from the movements, at most
    /// 1.5 s long); the floor is then the noise, not the bias, and detected runs in which
    /// nothing moves at --edge-cutoff are dropped (an addition, off by default; see docs).
    #[arg(long, requires = "rest_edges")]
    rest_bias: bool,
    /// Low-pass cut-off of the Ω that --rest-edges reads, Hz.
    #[arg(long, value_name = "HZ", default_value_t = 5.0)]
    edge_cutoff: f64,
    /// With --rest-bias: when a task has only three phases, search the hold after its third
    /// for a fourth (the return of the hand, which can barely turn the forearm) detected at
    /// K × the de-biased noise floor, its onset within 0.5–1.5 × the task's own holds and its
    /// duration comparable with the task's phases (an addition, off by default; see docs).
    #[arg(long, value_name = "K", requires = "rest_bias")]
    phase4_search: Option<f64>,
    /// Skip DynAMoS's merge/split on the movement durations (on in the published method).
    #[arg(long)]
    no_postprocess: bool,
    /// Write a JSON report (movements, corrections, tasks and their phases) to FILE.
    #[arg(long, value_name = "FILE")]
    report: Option<PathBuf>,
    /// Label the --tasks tasks even when one spans under a quarter or over 2.5 times the
    /// others' median (a burst, or several tasks): warned, listed in the report.
    #[arg(long)]
    force_tasks: bool,
}

fn parse_threshold(s: &str) -> Result<Threshold, String> {
    s.parse()
}

fn parse_rule(s: &str) -> Result<MergeRule, String> {
    s.parse()
}

fn main() -> ExitCode {
    let a = Args::parse();
    let opts = Options {
        params: Params {
            cutoff_hz: a.cutoff,
            order: 4,
            threshold: a.threshold,
            post: PostParams { alpha: a.alpha, beta: a.beta, rule: a.merge_rule, passes: a.passes },
            tasks: a.tasks,
            task_frac: a.task_threshold,
            refine: a.refine,
            edges: a.rest_edges.map(|factor| Edges {
                factor,
                cutoff_hz: a.edge_cutoff,
                bias: a.rest_bias.then(RestBias::default),
            }),
            postprocess: !a.no_postprocess,
            phase4_search: a.phase4_search,
        },
        report: a.report,
        force_tasks: a.force_tasks,
    };
    let mut warn = |w: &str| eprintln!("dynamos-segment: warning: {w}");
    imutraj_core::cli::run("dynamos-segment", || tool::run(a.input.as_deref(), &opts, &mut warn).map(drop))
}
