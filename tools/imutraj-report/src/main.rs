//! `imutraj-report`: the HTML report of a recording and the index page of a cohort.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use imutraj_core::error::Error;
use imutraj_report_html::{Options, load, render_index, render_recording, write};

/// Self-contained HTML pages of what `scripts/reconstruct.sh` wrote: one per recording
/// (metadata and alignment, segmentation, per-task trajectories and speed against mocap,
/// errors in cm and % ROM, what was flagged or skipped, clinical outcomes) and one index per
/// cohort. Figures are inlined as SVG; the pages need no network and no JavaScript. See
/// docs/report.md.
#[derive(Parser)]
#[command(version)]
struct Args {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// The report of one recording directory (align.json, segment.json, ..., scores.ndjson,
    /// trajectories.ndjson, optional outcomes.ndjson).
    Recording {
        /// Recording directory written by scripts/reconstruct.sh.
        dir: PathBuf,
        /// Output HTML file (default: standard output).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Page title (default: "imutraj report: DIRNAME").
        #[arg(long)]
        title: Option<String>,
        /// Line under the title and on every figure, e.g. "synthesised from real kinematics"
        /// or "simulated".
        #[arg(long)]
        subtitle: Option<String>,
    },
    /// A cohort index: one row per recording, linking its DIR/report.html, with its
    /// per-method error and what was flagged or skipped.
    Index {
        /// Recording directories.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Output HTML file (links are relative to its directory).
        #[arg(long)]
        out: PathBuf,
        /// Page title (default: "imutraj cohort index").
        #[arg(long)]
        title: Option<String>,
        /// Line under the title, e.g. "synthesised from real kinematics".
        #[arg(long)]
        subtitle: Option<String>,
    },
}

fn main() -> ExitCode {
    let args = Args::parse();
    imutraj_core::cli::run("imutraj-report", || match args.cmd {
        Cmd::Recording { dir, out, title, subtitle } => {
            let rec = load::load(&dir)?;
            write(out.as_deref(), &render_recording(&rec, &Options { title, subtitle }))
        }
        Cmd::Index { dirs, out, title, subtitle } => {
            let recs = dirs.iter().map(|d| load::load_summary(d)).collect::<Result<Vec<_>, Error>>()?;
            write(Some(&out), &render_index(&recs, &out, &Options { title, subtitle }))
        }
    })
}
