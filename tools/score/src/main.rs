//! `score`: errors of estimated trajectories against the mocap reference, their
//! aggregation, the thesis's tables, statistics and figures. The flags are the option
//! structs of `imutraj_score::tool` and, for the figures, `imutraj_plot::tool`.

use std::process::ExitCode;

use clap::{Parser, Subcommand};
use imutraj_plot::bland_altman;
use imutraj_plot::tool::{self as plot, PlotCommand};
use imutraj_score::outcomes::tool as outcomes;
use imutraj_score::tool;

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
    score: tool::ScoreArgs,
}

#[derive(Subcommand)]
enum Cmd {
    /// Chapter 2: per-slide final displacement against mocap, per direction, with the
    /// Lilliefors test on both distributions and the paired t-test (Table 2.1).
    Slides(tool::SlidesArgs),
    /// A segmentation against the true segments: start and end errors of every labelled
    /// segment (slide, task), in samples of the truth.
    Segments(tool::SegmentsArgs),
    /// Clinical outcomes of the drinking task per task and phase (movement time, peak and
    /// mean speed, time to peak, movement units, SPARC, log dimensionless jerk, path length,
    /// range of motion) of the reference and of every estimate; docs/outcomes.md.
    Outcomes(outcomes::OutcomesArgs),
    /// Bland–Altman agreement of the estimates' outcomes with the reference's over many
    /// `score outcomes` rows: bias and 95 % limits of agreement, table and figure.
    Agreement(outcomes::AgreementArgs),
    /// Figures (SVG, or PNG when the output name ends in .png).
    #[command(subcommand)]
    Plot(PlotCommand),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    imutraj_core::cli::run("score", || {
        let diag = &mut |w: &str| eprintln!("score: {w}");
        match &cli.cmd {
            Some(Cmd::Slides(s)) => tool::slides(s, diag),
            Some(Cmd::Segments(s)) => tool::segments(s),
            Some(Cmd::Outcomes(o)) => outcomes::outcomes(o, diag),
            Some(Cmd::Agreement(a)) => bland_altman::agreement(a),
            Some(Cmd::Plot(p)) => plot::plot(p),
            None => tool::score(&cli.score, diag),
        }
    })
}
