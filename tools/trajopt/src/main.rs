//! `trajopt`: refine each task's ZUPT trajectory by minimising a cost built from what a
//! drinking movement looks like (`docs/trajopt.md`).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args as ClapArgs, Parser, Subcommand, ValueEnum};
use imutraj_trajopt::costs::{Ends, Kind, Norm, Term};
use imutraj_trajopt::model::Model;
use imutraj_trajopt::{self as trajopt, Config, Solver, Weighting, harness};

/// Refine the ZUPT trajectory of every drinking task: minimum-jerk reference from three body
/// measurements, then an exact (or L-BFGS) minimisation of symmetry, smoothness and distance
/// terms with the trajectory ending where it started.
///
/// Without a subcommand: read the stream (`task`, `phase`, `pos_zupt`), write it back with
/// `pos_mj` (the reference) and `pos_opt` (the optimum) on every task sample.
#[derive(Parser)]
#[command(version, args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
struct Args {
    #[command(subcommand)]
    cmd: Option<Cmd>,
    #[command(flatten)]
    run: RunArgs,
}

#[derive(Subcommand)]
enum Cmd {
    /// Every cost functional of two fields per task and axis, as NDJSON.
    Costs {
        /// Input stream (default: standard input).
        input: Option<PathBuf>,
        /// First field (e.g. the mocap `ref_task`).
        #[arg(long, default_value = "ref_task")]
        a: String,
        /// Second field (e.g. `pos_zupt`).
        #[arg(long, default_value = "pos_zupt")]
        b: String,
        /// Subject file: adds the distance of each field to the reference.
        #[arg(long)]
        subject: Option<PathBuf>,
        /// ρ(r) = r² (l2) or |r| (l1).
        #[arg(long, value_enum, default_value = "l2")]
        norm: NormArg,
    },
    /// Per-subject means of the mocap displacement at the phase ends: h1, h2, h3, x_drink.
    Measure {
        /// Input streams, e.g. every trial of one subject (default: standard input).
        inputs: Vec<PathBuf>,
        /// Field to measure.
        #[arg(long, default_value = "ref_task")]
        field: String,
    },
    /// Validation aid: write a synthetic cohort (truth as `ref_task`, a ZUPT-like `pos_zupt`).
    Synth {
        /// Output directory (one `sNN_tM/input.ndjson` per recording).
        #[arg(long)]
        out: PathBuf,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long, default_value_t = 11)]
        subjects: usize,
        #[arg(long, default_value_t = 3)]
        trials: usize,
        #[arg(long, default_value_t = 25)]
        tasks: usize,
        /// Movement shape: the reference model, curved paths, or curved and creeping.
        #[arg(long, value_enum, default_value = "curved")]
        shape: ShapeArg,
        /// Stretch every pause by this factor (longer tasks).
        #[arg(long, default_value_t = 1.0)]
        pause_scale: f64,
        /// Integrate without removing the linear velocity drift of each phase.
        #[arg(long)]
        no_dedrift: bool,
        /// Multiply the IMU error model (biases, random walk, noise, scale error).
        #[arg(long, default_value_t = 1.0)]
        noise_scale: f64,
    },
    /// Validation aid: imu-sim `truth.ndjson` → `ref_task` (task frame) and a ZUPT-like `pos_zupt`.
    FromTruth {
        /// Input stream (default: standard input).
        input: Option<PathBuf>,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Multiply the IMU error model.
        #[arg(long, default_value_t = 1.0)]
        noise_scale: f64,
    },
    /// Validation aid: mean absolute error per subject and axis, in cm and % of range of motion.
    Eval {
        /// Input streams (default: standard input).
        inputs: Vec<PathBuf>,
        /// Field holding the truth.
        #[arg(long, default_value = "ref_task")]
        truth: String,
        /// Fields to score, comma-separated.
        #[arg(long, value_delimiter = ',', default_value = "pos_zupt,pos_mj,pos_opt")]
        fields: Vec<String>,
        /// Write the table as JSON here too.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Exit 1 unless this field beats every other on every axis, per subject and overall.
        #[arg(long)]
        require_best: Option<String>,
    },
}

#[derive(ClapArgs)]
struct RunArgs {
    /// Input stream with `task`, `phase` and `pos_zupt` (default: standard input).
    input: Option<PathBuf>,
    /// Subject file: {"subject", "h1", "h2", "h3", optional "x_drink"} in metres.
    #[arg(long, required = true)]
    subject: Option<PathBuf>,
    /// Minimiser: exact (quadratic form, direct solve) or lbfgs.
    #[arg(long, value_enum, default_value = "exact")]
    solver: SolverArg,
    /// End constraint: pinned (starts at the task-frame origin and ends where it started),
    /// closed (ends where it started, start free), free.
    #[arg(long, value_enum, default_value = "pinned")]
    ends: EndsArg,
    /// Weighting of the reference and ZUPT-velocity terms along the task: model (error
    /// model: level priors and drift variance; their --w-… are multipliers) or fixed (h × weight).
    #[arg(long, value_enum, default_value = "model")]
    weighting: WeightingArg,
    /// Error model: σ of a static level of the reference, m.
    #[arg(long, default_value_t = Model::default().level_sd)]
    level_sd: f64,
    /// Error model: σ of the reference over a dynamic phase, m.
    #[arg(long, default_value_t = Model::default().transition_sd)]
    transition_sd: f64,
    /// Error model: σ of the velocity of a hand at rest, m/s.
    #[arg(long, default_value_t = Model::default().still_sd)]
    still_sd: f64,
    /// Error model: precision scale of the ZUPT tie (2 = Brownian-bridge drift).
    #[arg(long, default_value_t = Model::default().zupt_gain)]
    zupt_gain: f64,
    /// Keep the ZUPT's velocity drift (do not remove it linearly over each interval).
    #[arg(long)]
    no_dedrift: bool,
    /// Weight of the per-phase symmetry (thesis eq. 3.1), 1/(m²·s).
    #[arg(long, default_value_t = trajopt::default_weight(Kind::Symmetry))]
    w_symmetry: f64,
    /// Weight of the coupled symmetry over the whole task (eq. 3.2), 1/(m²·s).
    #[arg(long, default_value_t = trajopt::default_weight(Kind::CoupledSymmetry))]
    w_coupled_symmetry: f64,
    /// Weight of the jerk (eq. 3.3), s⁵/m².
    #[arg(long, default_value_t = trajopt::default_weight(Kind::Jerk))]
    w_jerk: f64,
    /// Weight of the energy ∫v² (eq. 3.4), s/m².
    #[arg(long, default_value_t = trajopt::default_weight(Kind::Energy))]
    w_energy: f64,
    /// Weight of the smoothness ∫a² (eq. 3.5), s³/m².
    #[arg(long, default_value_t = trajopt::default_weight(Kind::Smoothness))]
    w_smoothness: f64,
    /// Weight of the distance to the minimum-jerk reference, 1/(m²·s).
    #[arg(long, default_value_t = trajopt::default_weight(Kind::Reference))]
    w_reference: f64,
    /// Weight of the distance to the ZUPT estimate, 1/(m²·s).
    #[arg(long, default_value_t = trajopt::default_weight(Kind::Zupt))]
    w_zupt: f64,
    /// Weight of the distance to the ZUPT velocity ∫|d(p − p_zupt)/dt|², s/m².
    #[arg(long, default_value_t = trajopt::default_weight(Kind::ZuptVelocity))]
    w_zupt_velocity: f64,
    /// Terms to take in L1 (|r|) instead of L2, comma-separated (needs --solver lbfgs).
    #[arg(long, value_delimiter = ',', value_enum)]
    l1: Vec<TermArg>,
    /// Drift-weighted tie (with --weighting fixed), m: scale the ZUPT terms of an axis by
    /// s²/(s² + e²), e² the mean square of the ZUPT's closure and bottle-return mismatches
    /// there; 0 = off.
    #[arg(long, default_value_t = 0.0)]
    drift_scale: f64,
    /// Field with the estimate to refine.
    #[arg(long, default_value = "pos_zupt")]
    field: String,
    /// L-BFGS: hard cap on iterations per axis.
    #[arg(long, default_value_t = 20_000)]
    max_iters: u64,
    /// Write a per-task JSON report (solve time, costs, skipped tasks) here.
    #[arg(long)]
    report: Option<PathBuf>,
    /// Largest task, in samples (memory bound).
    #[arg(long, default_value_t = 2_000_000)]
    max_task_samples: usize,
    /// Solve tasks with samples flagged `sat: true` (sensor at full scale). By default such
    /// a task is skipped and named, like a task with a gap.
    #[arg(long)]
    allow_saturated: bool,
}

#[derive(Clone, Copy, ValueEnum)]
enum SolverArg {
    Exact,
    Lbfgs,
}
#[derive(Clone, Copy, ValueEnum)]
enum EndsArg {
    Closed,
    Pinned,
    Free,
}
#[derive(Clone, Copy, ValueEnum, PartialEq)]
enum WeightingArg {
    Model,
    Fixed,
}
#[derive(Clone, Copy, ValueEnum)]
enum NormArg {
    L2,
    L1,
}
#[derive(Clone, Copy, ValueEnum, PartialEq)]
enum TermArg {
    Symmetry,
    CoupledSymmetry,
    Jerk,
    Energy,
    Smoothness,
    Reference,
    Zupt,
    ZuptVelocity,
}
#[derive(Clone, Copy, ValueEnum)]
enum ShapeArg {
    Model,
    Curved,
    Creeping,
}

fn config(a: &RunArgs) -> Result<Config, imutraj_core::Error> {
    let w = [
        (Kind::Symmetry, a.w_symmetry, TermArg::Symmetry),
        (Kind::CoupledSymmetry, a.w_coupled_symmetry, TermArg::CoupledSymmetry),
        (Kind::Jerk, a.w_jerk, TermArg::Jerk),
        (Kind::Energy, a.w_energy, TermArg::Energy),
        (Kind::Smoothness, a.w_smoothness, TermArg::Smoothness),
        (Kind::Reference, a.w_reference, TermArg::Reference),
        (Kind::Zupt, a.w_zupt, TermArg::Zupt),
        (Kind::ZuptVelocity, a.w_zupt_velocity, TermArg::ZuptVelocity),
    ];
    let mut terms = Vec::new();
    for (kind, weight, arg) in w {
        if !(weight.is_finite() && weight >= 0.0) {
            return Err(imutraj_core::Error::usage(format!(
                "--w-{} must be a finite number ≥ 0",
                kind.name().replace('_', "-")
            )));
        }
        let norm = if a.l1.contains(&arg) { Norm::L1 } else { Norm::L2 };
        terms.push(Term { kind, weight, norm });
    }
    let mut cfg = Config {
        terms,
        ends: match a.ends {
            EndsArg::Closed => Ends::Closed,
            EndsArg::Pinned => Ends::Pinned,
            EndsArg::Free => Ends::Free,
        },
        solver: match a.solver {
            SolverArg::Exact => Solver::Exact,
            SolverArg::Lbfgs => Solver::Lbfgs,
        },
        zupt_field: a.field.clone(),
        max_task_samples: a.max_task_samples,
        allow_saturated: a.allow_saturated,
        ..Config::default()
    };
    cfg.lbfgs.max_iters = a.max_iters;
    if !(a.drift_scale.is_finite() && a.drift_scale >= 0.0) {
        return Err(imutraj_core::Error::usage("--drift-scale must be a finite number ≥ 0"));
    }
    if a.drift_scale > 0.0 && a.weighting == WeightingArg::Model {
        return Err(imutraj_core::Error::usage(
            "--drift-scale weights a fixed tie; it needs --weighting fixed (the error model estimates the drift itself)",
        ));
    }
    cfg.drift_scale = (a.drift_scale > 0.0).then_some(a.drift_scale);
    cfg.dedrift = !a.no_dedrift;
    cfg.weighting = match a.weighting {
        WeightingArg::Fixed => Weighting::Fixed,
        WeightingArg::Model => {
            for (name, v) in [
                ("--level-sd", a.level_sd),
                ("--transition-sd", a.transition_sd),
                ("--still-sd", a.still_sd),
                ("--zupt-gain", a.zupt_gain),
            ] {
                if !(v.is_finite() && v > 0.0) {
                    return Err(imutraj_core::Error::usage(format!("{name} must be a finite number > 0")));
                }
            }
            Weighting::Model(Model {
                level_sd: a.level_sd,
                transition_sd: a.transition_sd,
                still_sd: a.still_sd,
                zupt_gain: a.zupt_gain,
                ..Model::default()
            })
        }
    };
    Ok(cfg)
}

fn noise(scale: f64, dedrift: bool) -> harness::Noise {
    let mut n = harness::Noise::typical();
    n.bias = n.bias.map(|b| b * scale);
    n.bias_rw *= scale;
    n.white *= scale;
    n.scale *= scale;
    n.leak = n.leak.map(|b| b * scale);
    n.dedrift = dedrift;
    n
}

fn main() -> ExitCode {
    let args = Args::parse();
    imutraj_core::cli::run("trajopt", || match args.cmd {
        None => {
            let a = &args.run;
            let cfg = config(a)?;
            let subject = a
                .subject
                .as_deref()
                .ok_or_else(|| imutraj_core::Error::usage("--subject FILE is required"))?;
            trajopt::run(a.input.as_deref(), subject, &cfg, a.report.as_deref())
        }
        Some(Cmd::Costs { input, a, b, subject, norm }) => trajopt::costs_mode(
            input.as_deref(),
            &a,
            &b,
            subject.as_deref(),
            match norm {
                NormArg::L2 => Norm::L2,
                NormArg::L1 => Norm::L1,
            },
        ),
        Some(Cmd::Measure { inputs, field }) => trajopt::measure::measure(&inputs, &field),
        Some(Cmd::Synth {
            out,
            seed,
            subjects,
            trials,
            tasks,
            shape,
            pause_scale,
            no_dedrift,
            noise_scale,
        }) => {
            let shape = match shape {
                ShapeArg::Model => harness::Shape::Model,
                ShapeArg::Curved => harness::Shape::Curved,
                ShapeArg::Creeping => harness::Shape::Creeping,
            };
            harness::synth_cohort(
                &out,
                seed,
                subjects,
                trials,
                tasks,
                shape,
                &noise(noise_scale, !no_dedrift),
                pause_scale,
            )
        }
        Some(Cmd::FromTruth { input, seed, noise_scale }) => {
            harness::from_truth(input.as_deref(), seed, &noise(noise_scale, true))
        }
        Some(Cmd::Eval { inputs, truth, fields, json, require_best }) => {
            let t = harness::eval(&inputs, &truth, &fields)?;
            print!("{}", harness::format_table(&t));
            println!("tasks scored: {}, skipped: {}", t.tasks, t.skipped);
            if let Some(p) = json {
                imutraj_core::cli::write_json(&p, &t)?;
            }
            if let Some(best) = require_best {
                let v = harness::violations(&t, &best);
                if !v.is_empty() {
                    return Err(imutraj_core::Error::data(format!(
                        "{} is not best everywhere:\n{}",
                        best,
                        v.join("\n")
                    )));
                }
                println!(
                    "{best} has the lowest error on every axis, per subject and overall, in cm and in %"
                );
            }
            Ok(())
        }
    })
}
