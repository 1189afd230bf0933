//! `imutraj-stream`: check, count or copy a stream with the shared reader and writer.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Check, count or copy an imutraj NDJSON stream (one sample per line).
#[derive(Parser)]
#[command(version)]
struct Args {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Parse every record and write it back unchanged (the identity filter).
    Cat {
        /// Input stream (default: standard input).
        input: Option<PathBuf>,
    },
    /// Print the number of records and the time span.
    Count {
        /// Input stream (default: standard input).
        input: Option<PathBuf>,
    },
}

fn main() -> ExitCode {
    let args = Args::parse();
    imutraj_core::cli::run("imutraj-stream", || match args.cmd {
        Cmd::Cat { input } => imutraj_core::stream_tool::cat(input.as_deref()),
        Cmd::Count { input } => imutraj_core::stream_tool::count(input.as_deref()),
    })
}
