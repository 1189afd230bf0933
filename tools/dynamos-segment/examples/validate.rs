//! Cohort validation of `dynamos-segment` against `imu-sim r2g` truth.
//!
//! `cargo run --release -p dynamos-segment --example validate -- DIR [--merge-rule code]
//! [--threshold otsu] [--json OUT]`: every `DIR/sNN_tM/` (or DIR itself) is segmented with
//! `--tasks K` and scored (see `imutraj_sim::segment_validate`); prints the cohort summary.

use std::path::PathBuf;
use std::process::ExitCode;

use imutraj_segment::Params;
use imutraj_sim::segment_validate::{recordings, score_recording, summarise};

fn main() -> ExitCode {
    let mut args = std::env::args().skip(1);
    let mut dir = None;
    let mut json = None;
    let mut params = Params::default();
    imutraj_core::cli::run("validate", || {
        while let Some(a) = args.next() {
            let mut val =
                || args.next().ok_or_else(|| imutraj_core::Error::usage(format!("{a} needs a value")));
            match a.as_str() {
                "--merge-rule" => params.post.rule = val()?.parse().map_err(imutraj_core::Error::usage)?,
                "--threshold" => params.threshold = val()?.parse().map_err(imutraj_core::Error::usage)?,
                "--refine" => {
                    params.refine =
                        Some(val()?.parse().map_err(|_| imutraj_core::Error::usage("--refine F"))?)
                }
                "--json" => json = Some(PathBuf::from(val()?)),
                _ => dir = Some(PathBuf::from(a)),
            }
        }
        let dir = dir.ok_or_else(|| {
            imutraj_core::Error::usage("usage: validate DIR [--merge-rule R] [--threshold T] [--json OUT]")
        })?;
        let mut scores = Vec::new();
        for rec in recordings(&dir)? {
            let s = score_recording(&rec, &params)?;
            eprintln!(
                "{}: tasks {}/{}, movements {}, erroneous {}/{}, corrected tasks {}",
                s.recording,
                s.tasks_found,
                s.tasks_true,
                s.movements_detected,
                s.erroneous,
                s.phases_true,
                s.corrected_tasks
            );
            scores.push(s);
        }
        let sum = summarise(&scores);
        println!("{}", serde_json::to_string_pretty(&sum).unwrap_or_default());
        if let Some(p) = json {
            imutraj_core::cli::write_json(&p, &serde_json::json!({"summary": sum, "recordings": scores}))?;
        }
        Ok(())
    })
}
