//! The `score plot` subcommands: their flags (`clap::Subcommand` with the `clap` feature, so
//! `tools/score` only nests them under `plot`) and the bodies that check the output path
//! and draw each figure.

use std::path::PathBuf;

use super::boxplot::{self, BoxMetric};
use super::slides;
use super::task::{self, TaskSelect, check_out};
use imutraj_core::error::{Error, Result};
use imutraj_score::errors::Method;

/// Figures (SVG, or PNG when the output name ends in .png).
#[derive(Debug, Clone)]
#[cfg_attr(feature = "clap", derive(clap::Subcommand))]
pub enum PlotCommand {
    /// Reference and estimated positions of one task, per axis, in cm (thesis fig. 3.17).
    Task {
        #[cfg_attr(feature = "clap", command(flatten))]
        task: TaskArgs,
        /// Reference position field (task frame, m).
        #[cfg_attr(feature = "clap", arg(long = "ref", value_name = "FIELD", default_value = "ref_task"))]
        reference: String,
        /// Estimated position field, repeatable; `LABEL=FIELD` names it in the legend.
        #[cfg_attr(feature = "clap", arg(long, value_name = "FIELD", required = true))]
        est: Vec<String>,
    },
    /// Velocity profiles of one task, mocap (differentiated reference) against estimates (fig. 3.24).
    Velocity {
        #[cfg_attr(feature = "clap", command(flatten))]
        task: TaskArgs,
        /// Reference position field, differentiated by central differences.
        #[cfg_attr(feature = "clap", arg(long = "ref", value_name = "FIELD", default_value = "ref_task"))]
        reference: String,
        /// Use this reference velocity field (m/s) instead of differentiating `--ref`.
        #[cfg_attr(feature = "clap", arg(long, value_name = "FIELD"))]
        ref_vel: Option<String>,
        /// Estimated velocity field, repeatable (e.g. `vel_zupt`).
        #[cfg_attr(feature = "clap", arg(long, value_name = "FIELD", required = true))]
        est: Vec<String>,
    },
    /// Per-subject boxplots of the per-task errors, per axis and method (figs. 3.18–3.23),
    /// from the rows `score` writes without --by.
    Errors {
        /// Methods to show (default: every method in the rows); `LABEL=FIELD` renames.
        #[cfg_attr(feature = "clap", arg(long, value_name = "FIELD"))]
        est: Vec<String>,
        /// Value per task: mean absolute error in cm or % of the range of motion, or |final error| in cm.
        #[cfg_attr(feature = "clap", arg(long, value_enum, default_value = "mae-cm"))]
        metric: BoxMetric,
        /// Output figure (.svg or .png).
        #[cfg_attr(feature = "clap", arg(short, long))]
        out: PathBuf,
        /// Added to the title (where the data come from, e.g. "simulated").
        #[cfg_attr(feature = "clap", arg(long, value_name = "TEXT"))]
        subtitle: Option<String>,
        /// `score` row files (default: standard input).
        inputs: Vec<PathBuf>,
    },
    /// Chapter 2: displacement norm of every slide, IMU against mocap, one panel per run.
    Slides {
        #[cfg_attr(feature = "clap", command(flatten))]
        slides: SlidePlotArgs,
    },
    /// Chapter 2: error of the slide displacement norm (IMU − mocap) over time, one panel per run.
    SlideErrors {
        #[cfg_attr(feature = "clap", command(flatten))]
        slides: SlidePlotArgs,
    },
    /// Chapter 2: the slide template with its chosen start and end points.
    Template {
        /// Field of the template value in each record (besides `t`).
        #[cfg_attr(feature = "clap", arg(long, default_value = "norm"))]
        field: String,
        /// A point on the template, `NAME=SECONDS`; repeatable (e.g. `--point start=-0.42`).
        #[cfg_attr(feature = "clap", arg(long, value_name = "NAME=SECONDS"))]
        point: Vec<String>,
        /// Label of the value axis.
        #[cfg_attr(feature = "clap", arg(long, default_value = "acceleration norm (m/s²)"))]
        y_label: String,
        /// Output figure (.svg or .png).
        #[cfg_attr(feature = "clap", arg(short, long))]
        out: PathBuf,
        /// Template stream: one record per sample with `t` and the value field (default: standard input).
        input: Option<PathBuf>,
    },
}

/// Which task of which inputs a task figure shows, and where it goes.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct TaskArgs {
    /// Task number (the `task` field).
    #[cfg_attr(feature = "clap", arg(long))]
    pub task: i64,
    /// Subject label (the `subject` field); default: the first task with that number.
    #[cfg_attr(feature = "clap", arg(long))]
    pub subject: Option<String>,
    /// Trial label (the `trial` field).
    #[cfg_attr(feature = "clap", arg(long))]
    pub trial: Option<String>,
    /// Output figure (.svg or .png).
    #[cfg_attr(feature = "clap", arg(short, long))]
    pub out: PathBuf,
    /// Added to the title, e.g. "IMU synthesised from real kinematics" or "simulated"
    /// (issue 21: every figure says where its data come from).
    #[cfg_attr(feature = "clap", arg(long, value_name = "TEXT"))]
    pub subtitle: Option<String>,
    /// Input streams (default: standard input).
    pub inputs: Vec<PathBuf>,
}

/// The fields, names, output and inputs of a chapter-2 slide figure.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct SlidePlotArgs {
    /// Reference (mocap) position field, m.
    #[cfg_attr(feature = "clap", arg(long = "ref", value_name = "FIELD", default_value = "ref_pos"))]
    pub reference: String,
    /// Estimated position field, m.
    #[cfg_attr(feature = "clap", arg(long, value_name = "FIELD", default_value = "pos_zupt"))]
    pub est: String,
    /// Field that numbers the slides (`task` for the simulator's truth).
    #[cfg_attr(feature = "clap", arg(long, value_name = "FIELD", default_value = "movement"))]
    pub slide_field: String,
    /// Panel title per input, in order (default: the file names), e.g. `+x`.
    #[cfg_attr(feature = "clap", arg(long, allow_hyphen_values = true))]
    pub name: Vec<String>,
    /// Output figure (.svg or .png).
    #[cfg_attr(feature = "clap", arg(short, long))]
    pub out: PathBuf,
    /// Slide streams, one per run.
    #[cfg_attr(feature = "clap", arg(required = true))]
    pub inputs: Vec<PathBuf>,
}

fn methods(est: &[String]) -> Result<Vec<Method>> {
    est.iter().map(|e| Method::parse(e).map_err(Error::usage)).collect()
}

fn select(t: &TaskArgs) -> TaskSelect {
    TaskSelect { subject: t.subject.clone(), trial: t.trial.clone(), task: t.task }
}

/// `score plot …`: draw one figure.
pub fn plot(p: &PlotCommand) -> Result<()> {
    match p {
        PlotCommand::Task { task, reference, est } => {
            check_out(&task.out)?;
            task::plot_task(
                &task.inputs,
                &task::TaskPlot {
                    reference: reference.clone(),
                    methods: methods(est)?,
                    select: select(task),
                    out: task.out.clone(),
                    subtitle: task.subtitle.clone(),
                },
            )
        }
        PlotCommand::Velocity { task, reference, ref_vel, est } => {
            check_out(&task.out)?;
            task::plot_velocity(
                &task.inputs,
                &task::VelocityPlot {
                    reference: reference.clone(),
                    ref_vel: ref_vel.clone(),
                    methods: methods(est)?,
                    select: select(task),
                    out: task.out.clone(),
                    subtitle: task.subtitle.clone(),
                },
            )
        }
        PlotCommand::Errors { est, metric, out, subtitle, inputs } => {
            check_out(out)?;
            boxplot::plot_errors(
                inputs,
                &boxplot::ErrorsPlot {
                    methods: methods(est)?,
                    metric: *metric,
                    out: out.clone(),
                    subtitle: subtitle.clone(),
                },
            )
        }
        PlotCommand::Slides { slides: s } => slide_plot(s, false),
        PlotCommand::SlideErrors { slides: s } => slide_plot(s, true),
        PlotCommand::Template { field, point, y_label, out, input } => {
            check_out(out)?;
            slides::plot_template(
                input.as_deref(),
                &slides::TemplatePlot {
                    field: field.clone(),
                    points: point.clone(),
                    y_label: y_label.clone(),
                    out: out.clone(),
                },
            )
        }
    }
}

fn slide_plot(s: &SlidePlotArgs, error: bool) -> Result<()> {
    check_out(&s.out)?;
    slides::plot_slides(
        &s.inputs,
        &slides::SlidesPlot {
            reference: s.reference.clone(),
            estimate: s.est.clone(),
            slide_field: s.slide_field.clone(),
            names: s.name.clone(),
            error,
            out: s.out.clone(),
        },
    )
}
