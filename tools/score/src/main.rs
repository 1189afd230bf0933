//! `score`: errors of estimated trajectories against the mocap reference, their
//! aggregation, the thesis's tables, statistics and figures.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand, ValueEnum};
use imutraj_plot::{self as plot, boxplot::BoxMetric, task::TaskSelect, task::check_out};
use imutraj_score::aggregate::By;
use imutraj_score::errors::Method;
use imutraj_score::slides::{AutoFrom, SlideOptions};
use imutraj_score::table::Metric;
use imutraj_score::tool::{self, Format, ScoreArgs};

/// Score estimated trajectories against a reference, per task, axis and method.
///
/// Reads NDJSON sample streams (files, or standard input) that carry the reference and the
/// estimates in the task frame and a `task` label, and writes one NDJSON row per task, axis
/// and method (mean absolute error in m and cm, range of motion of the reference, error as
/// % of it, final-displacement error), or aggregates them (`--by`), or prints a Markdown
/// table laid out like the thesis's Table 3.1 (`--format table`). Tasks that cannot be
/// scored are reported as `skipped` rows with the reason; excluded ones as `excluded` rows.
#[derive(Parser)]
#[command(version, args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    cmd: Option<Cmd>,
    #[command(flatten)]
    score: ScoreFlags,
}

#[derive(Args)]
struct ScoreFlags {
    /// Reference position field (task frame, m), e.g. `ref_task`.
    #[arg(long = "ref", value_name = "FIELD")]
    reference: Option<String>,
    /// Estimated position field to score, repeatable; `LABEL=FIELD` names it in tables.
    #[arg(long, value_name = "FIELD")]
    est: Vec<String>,
    /// Aggregate the tasks by subject, trial or task number (mean ± std), plus `all`.
    #[arg(long, value_enum)]
    by: Option<ByArg>,
    /// Output: NDJSON rows, or a Markdown table (Table 3.1 layout).
    #[arg(long, value_enum, default_value = "ndjson")]
    format: FormatArg,
    /// Error shown in the table: mean absolute error, or absolute final-displacement error.
    #[arg(long, value_enum, default_value = "mae")]
    metric: MetricArg,
    /// Leave out tasks matching KEY=VALUE[,KEY=VALUE] (KEY: subject, trial, task); repeatable.
    #[arg(long, value_name = "RULE")]
    exclude: Vec<String>,
    /// Why the excluded data are left out (once for all rules, or once per rule); printed in the table.
    #[arg(long, value_name = "TEXT")]
    exclude_why: Vec<String>,
    /// Inputs are rows written by an earlier `score` run (to aggregate recordings scored in parallel).
    #[arg(long)]
    from_rows: bool,
    /// Input streams (default: standard input).
    inputs: Vec<PathBuf>,
}

#[derive(Subcommand)]
enum Cmd {
    /// Chapter 2: per-slide final displacement against mocap, per direction, with the
    /// Lilliefors test on both distributions and the paired t-test (Table 2.1).
    Slides(SlidesFlags),
    /// A segmentation against the true segments: start and end errors of every labelled
    /// segment (slide, task), in samples of the truth.
    Segments(SegmentsFlags),
    /// Figures (SVG, or PNG when the output name ends in .png).
    #[command(subcommand)]
    Plot(PlotCmd),
}

#[derive(Args)]
struct SegmentsFlags {
    /// The truth stream of each input (`imu-sim`'s truth.ndjson), once per input, in order.
    #[arg(long, value_name = "FILE", required = true)]
    truth: Vec<PathBuf>,
    /// Label field of the inputs.
    #[arg(long, default_value = "movement")]
    field: String,
    /// Label field of the truth.
    #[arg(long, default_value = "task")]
    truth_field: String,
    /// Name of each input in the table (default: the file name).
    #[arg(long, allow_hyphen_values = true)]
    name: Vec<String>,
    /// The inputs are on the IMU clock: vicon-align's report (delay_s, drift_ppm) of each
    /// input, once per input; errors are then counted in the input's own samples.
    #[arg(long, value_name = "FILE")]
    clock: Vec<PathBuf>,
    /// Output: one NDJSON summary per input (with every segment) or a Markdown table.
    #[arg(long, value_enum, default_value = "ndjson")]
    format: FormatArg,
    /// Segmented streams, one per truth.
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
}

fn segments(s: SegmentsFlags) -> imutraj_core::error::Result<()> {
    use imutraj_score::segments::{SegmentOptions, compare, markdown};
    if s.truth.len() != s.inputs.len() {
        return Err(imutraj_core::error::Error::usage(format!(
            "{} inputs but {} --truth files: give one truth per input",
            s.inputs.len(),
            s.truth.len()
        )));
    }
    if !s.clock.is_empty() && s.clock.len() != s.inputs.len() {
        return Err(imutraj_core::error::Error::usage("give one --clock per input, or none"));
    }
    let mut out = Vec::new();
    for (i, (input, truth)) in s.inputs.iter().zip(&s.truth).enumerate() {
        let opt = SegmentOptions {
            truth: truth.clone(),
            field: s.field.clone(),
            truth_field: s.truth_field.clone(),
            clock: s.clock.get(i).cloned(),
        };
        let name = s.name.get(i).cloned().unwrap_or_else(|| input.display().to_string());
        out.push((name, compare(Some(input), &opt)?));
    }
    let mut w = imutraj_core::cli::stdout_writer();
    match s.format {
        FormatArg::Table => {
            use std::io::Write;
            let text = markdown(&out);
            w.flush()?;
            std::io::stdout()
                .write_all(text.as_bytes())
                .map_err(|e| imutraj_core::error::Error::io("<stdout>", &e))?;
        }
        FormatArg::Ndjson => {
            for (_, r) in &out {
                w.write_value(r)?;
            }
            w.flush()?;
        }
    }
    Ok(())
}

#[derive(Subcommand)]
enum PlotCmd {
    /// Reference and estimated positions of one task, per axis, in cm (thesis fig. 3.17).
    Task {
        #[command(flatten)]
        task: TaskArgs,
        /// Reference position field (task frame, m).
        #[arg(long = "ref", value_name = "FIELD", default_value = "ref_task")]
        reference: String,
        /// Estimated position field, repeatable; `LABEL=FIELD` names it in the legend.
        #[arg(long, value_name = "FIELD", required = true)]
        est: Vec<String>,
    },
    /// Velocity profiles of one task, mocap (differentiated reference) against estimates (fig. 3.24).
    Velocity {
        #[command(flatten)]
        task: TaskArgs,
        /// Reference position field, differentiated by central differences.
        #[arg(long = "ref", value_name = "FIELD", default_value = "ref_task")]
        reference: String,
        /// Use this reference velocity field (m/s) instead of differentiating `--ref`.
        #[arg(long, value_name = "FIELD")]
        ref_vel: Option<String>,
        /// Estimated velocity field, repeatable (e.g. `vel_zupt`).
        #[arg(long, value_name = "FIELD", required = true)]
        est: Vec<String>,
    },
    /// Per-subject boxplots of the per-task errors, per axis and method (figs. 3.18–3.23),
    /// from the rows `score` writes without --by.
    Errors {
        /// Methods to show (default: every method in the rows); `LABEL=FIELD` renames.
        #[arg(long, value_name = "FIELD")]
        est: Vec<String>,
        /// Value per task: mean absolute error in cm or % of the range of motion, or |final error| in cm.
        #[arg(long, value_enum, default_value = "mae-cm")]
        metric: BoxMetricArg,
        /// Output figure (.svg or .png).
        #[arg(short, long)]
        out: PathBuf,
        /// `score` row files (default: standard input).
        inputs: Vec<PathBuf>,
    },
    /// Chapter 2: displacement norm of every slide, IMU against mocap, one panel per run.
    Slides {
        #[command(flatten)]
        slides: SlidePlotArgs,
    },
    /// Chapter 2: error of the slide displacement norm (IMU − mocap) over time, one panel per run.
    SlideErrors {
        #[command(flatten)]
        slides: SlidePlotArgs,
    },
    /// Chapter 2: the slide template with its chosen start and end points.
    Template {
        /// Field of the template value in each record (besides `t`).
        #[arg(long, default_value = "norm")]
        field: String,
        /// A point on the template, `NAME=SECONDS`; repeatable (e.g. `--point start=-0.42`).
        #[arg(long, value_name = "NAME=SECONDS")]
        point: Vec<String>,
        /// Label of the value axis.
        #[arg(long, default_value = "acceleration norm (m/s²)")]
        y_label: String,
        /// Output figure (.svg or .png).
        #[arg(short, long)]
        out: PathBuf,
        /// Template stream: one record per sample with `t` and the value field (default: standard input).
        input: Option<PathBuf>,
    },
}

#[derive(Args)]
struct TaskArgs {
    /// Task number (the `task` field).
    #[arg(long)]
    task: i64,
    /// Subject label (the `subject` field); default: the first task with that number.
    #[arg(long)]
    subject: Option<String>,
    /// Trial label (the `trial` field).
    #[arg(long)]
    trial: Option<String>,
    /// Output figure (.svg or .png).
    #[arg(short, long)]
    out: PathBuf,
    /// Input streams (default: standard input).
    inputs: Vec<PathBuf>,
}

#[derive(Args)]
struct SlidePlotArgs {
    /// Reference (mocap) position field, m.
    #[arg(long = "ref", value_name = "FIELD", default_value = "ref_pos")]
    reference: String,
    /// Estimated position field, m.
    #[arg(long, value_name = "FIELD", default_value = "pos_zupt")]
    est: String,
    /// Field that numbers the slides (`task` for the simulator's truth).
    #[arg(long, value_name = "FIELD", default_value = "movement")]
    slide_field: String,
    /// Panel title per input, in order (default: the file names), e.g. `+x`.
    #[arg(long, allow_hyphen_values = true)]
    name: Vec<String>,
    /// Output figure (.svg or .png).
    #[arg(short, long)]
    out: PathBuf,
    /// Slide streams, one per run.
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
}

#[derive(Clone, Copy, ValueEnum)]
enum BoxMetricArg {
    MaeCm,
    MaePct,
    FinalCm,
}

#[derive(Args)]
struct SlidesFlags {
    /// Reference (mocap) position field, m, e.g. `ref_pos`.
    #[arg(long = "ref", value_name = "FIELD")]
    reference: String,
    /// Estimated position field, m, e.g. `pos_zupt`.
    #[arg(long, value_name = "FIELD")]
    est: String,
    /// Slide direction (`+x`, `-x`, `x_pos`, …): once for all inputs or once per input;
    /// without it, each slide's direction is the largest component of its displacement (see --auto-from).
    #[arg(long, value_name = "DIR", allow_hyphen_values = true)]
    direction: Vec<String>,
    /// Displacement the automatic direction uses: the estimate (sensor axes) or the reference (lab axes).
    #[arg(long, value_enum, default_value = "est")]
    auto_from: AutoFromArg,
    /// Field that numbers the slides (`task` for the simulator's truth).
    #[arg(long, value_name = "FIELD", default_value = "movement")]
    slide_field: String,
    /// Significance level of the tests.
    #[arg(long, default_value_t = 0.05)]
    alpha: f64,
    /// Output: NDJSON rows (slides, skipped, per-direction summaries) or a Markdown table.
    #[arg(long, value_enum, default_value = "ndjson")]
    format: FormatArg,
    /// Input streams, one per run (default: standard input).
    inputs: Vec<PathBuf>,
}

#[derive(Clone, Copy, ValueEnum)]
enum AutoFromArg {
    Est,
    Ref,
}

#[derive(Clone, Copy, ValueEnum)]
enum ByArg {
    Subject,
    Trial,
    Task,
}

#[derive(Clone, Copy, ValueEnum)]
enum FormatArg {
    Ndjson,
    Table,
}

#[derive(Clone, Copy, ValueEnum)]
enum MetricArg {
    Mae,
    Final,
}

fn format(f: FormatArg) -> Format {
    match f {
        FormatArg::Ndjson => Format::Ndjson,
        FormatArg::Table => Format::Table,
    }
}

fn methods(est: &[String]) -> imutraj_core::Result<Vec<Method>> {
    est.iter().map(|e| Method::parse(e).map_err(imutraj_core::Error::usage)).collect()
}

fn select(t: &TaskArgs) -> TaskSelect {
    TaskSelect { subject: t.subject.clone(), trial: t.trial.clone(), task: t.task }
}

fn plot(p: PlotCmd) -> imutraj_core::Result<()> {
    match p {
        PlotCmd::Task { task, reference, est } => {
            check_out(&task.out)?;
            plot::task::plot_task(
                &task.inputs,
                &plot::task::TaskPlot {
                    reference,
                    methods: methods(&est)?,
                    select: select(&task),
                    out: task.out.clone(),
                },
            )
        }
        PlotCmd::Velocity { task, reference, ref_vel, est } => {
            check_out(&task.out)?;
            plot::task::plot_velocity(
                &task.inputs,
                &plot::task::VelocityPlot {
                    reference,
                    ref_vel,
                    methods: methods(&est)?,
                    select: select(&task),
                    out: task.out.clone(),
                },
            )
        }
        PlotCmd::Errors { est, metric, out, inputs } => {
            check_out(&out)?;
            let metric = match metric {
                BoxMetricArg::MaeCm => BoxMetric::MaeCm,
                BoxMetricArg::MaePct => BoxMetric::MaePct,
                BoxMetricArg::FinalCm => BoxMetric::FinalCm,
            };
            plot::boxplot::plot_errors(
                &inputs,
                &plot::boxplot::ErrorsPlot { methods: methods(&est)?, metric, out },
            )
        }
        PlotCmd::Slides { slides: s } => slide_plot(s, false),
        PlotCmd::SlideErrors { slides: s } => slide_plot(s, true),
        PlotCmd::Template { field, point, y_label, out, input } => {
            check_out(&out)?;
            plot::slides::plot_template(
                input.as_deref(),
                &plot::slides::TemplatePlot { field, points: point, y_label, out },
            )
        }
    }
}

fn slide_plot(s: SlidePlotArgs, error: bool) -> imutraj_core::Result<()> {
    check_out(&s.out)?;
    plot::slides::plot_slides(
        &s.inputs,
        &plot::slides::SlidesPlot {
            reference: s.reference,
            estimate: s.est,
            slide_field: s.slide_field,
            names: s.name,
            error,
            out: s.out,
        },
    )
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    imutraj_core::cli::run("score", || match cli.cmd {
        Some(Cmd::Slides(s)) => tool::slides(
            &s.inputs,
            &SlideOptions {
                reference: s.reference,
                estimate: s.est,
                directions: s.direction,
                auto_from: match s.auto_from {
                    AutoFromArg::Est => AutoFrom::Est,
                    AutoFromArg::Ref => AutoFrom::Ref,
                },
                slide_field: s.slide_field,
                alpha: s.alpha,
            },
            format(s.format),
        ),
        Some(Cmd::Segments(s)) => segments(s),
        Some(Cmd::Plot(p)) => plot(p),
        None => {
            let f = cli.score;
            tool::score(&ScoreArgs {
                inputs: f.inputs,
                reference: f.reference,
                est: f.est,
                by: f.by.map(|b| match b {
                    ByArg::Subject => By::Subject,
                    ByArg::Trial => By::Trial,
                    ByArg::Task => By::Task,
                }),
                format: format(f.format),
                metric: match f.metric {
                    MetricArg::Mae => Metric::Mae,
                    MetricArg::Final => Metric::Final,
                },
                exclude: f.exclude,
                exclude_why: f.exclude_why,
                from_rows: f.from_rows,
            })
        }
    })
}
