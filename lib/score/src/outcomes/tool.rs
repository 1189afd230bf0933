//! Flags and bodies of `score outcomes` and `score agreement` (option structs with
//! `clap::Args` under the `clap` feature, like [`crate::tool`]); the figure of `score
//! agreement --plot` is drawn by `imutraj_plot::bland_altman`, which calls [`agreement_rows`].

use std::io::Write;
use std::path::PathBuf;

use super::agreement::{Agreement, agreement, markdown};
use super::{OutcomeOptions, OutcomeRow, read_outcomes};
use crate::errors::Method;
use imutraj_core::cli;
use imutraj_core::error::{Error, Result};

/// Output format of `score outcomes`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum OutcomesFormat {
    Ndjson,
    Csv,
}

/// Flags of `score outcomes`.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct OutcomesArgs {
    /// Reference position field (task frame, m), e.g. `ref_task`; its rows have source `ref`.
    #[cfg_attr(feature = "clap", arg(long = "ref", value_name = "FIELD", required = true))]
    pub reference: String,
    /// Estimated position field, repeatable; `LABEL=FIELD` names it (the rows' `source`).
    #[cfg_attr(feature = "clap", arg(long, value_name = "FIELD"))]
    pub est: Vec<String>,
    /// `recording` of the rows (default: the input's name); only with one input.
    #[cfg_attr(feature = "clap", arg(long, value_name = "NAME"))]
    pub recording: Option<String>,
    /// Output: NDJSON rows, or CSV with `rom_m` flattened to rom_x_m, rom_y_m, rom_z_m.
    #[cfg_attr(feature = "clap", arg(long, value_enum, default_value = "ndjson"))]
    pub format: OutcomesFormat,
    /// Trajectories streams (default: standard input).
    pub inputs: Vec<PathBuf>,
}

/// Which segment `score agreement` compares.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Segment {
    /// Whole tasks (rows with `phase` null).
    Task,
    #[cfg_attr(feature = "clap", value(name = "1"))]
    P1,
    #[cfg_attr(feature = "clap", value(name = "2"))]
    P2,
    #[cfg_attr(feature = "clap", value(name = "3"))]
    P3,
    #[cfg_attr(feature = "clap", value(name = "4"))]
    P4,
}

impl Segment {
    pub fn phase(self) -> Option<i64> {
        match self {
            Segment::Task => None,
            Segment::P1 => Some(1),
            Segment::P2 => Some(2),
            Segment::P3 => Some(3),
            Segment::P4 => Some(4),
        }
    }
}

/// Output format of `score agreement`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum AgreementFormat {
    Table,
    Ndjson,
}

/// Flags of `score agreement`.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct AgreementArgs {
    /// Segment compared: whole tasks or one phase.
    #[cfg_attr(feature = "clap", arg(long, value_enum, default_value = "task"))]
    pub phase: Segment,
    /// Methods (row `source`) to compare with `ref`, repeatable (default: every one).
    #[cfg_attr(feature = "clap", arg(long, value_name = "LABEL"))]
    pub method: Vec<String>,
    /// Output: a Markdown table or one NDJSON row per outcome and method.
    #[cfg_attr(feature = "clap", arg(long, value_enum, default_value = "table"))]
    pub format: AgreementFormat,
    /// Also draw the Bland–Altman figure here (SVG, or PNG when the name ends in .png).
    #[cfg_attr(feature = "clap", arg(long, value_name = "FILE"))]
    pub plot: Option<PathBuf>,
    /// Outcomes drawn in the figure, repeatable (default: movement time, peak speed, time to
    /// peak, movement units, SPARC, LDLJ, path length).
    #[cfg_attr(feature = "clap", arg(long, value_name = "NAME"))]
    pub outcome: Vec<String>,
    /// Line under the title of the table and the figure, e.g. "synthesised from real kinematics".
    #[cfg_attr(feature = "clap", arg(long, value_name = "TEXT"))]
    pub subtitle: Option<String>,
    /// Outcome rows written by `score outcomes` (default: standard input).
    pub inputs: Vec<PathBuf>,
}

/// `score outcomes`: outcome rows of every task and phase of every input; warnings to `diag`.
pub fn outcomes(a: &OutcomesArgs, diag: &mut dyn FnMut(&str)) -> Result<()> {
    let methods: Vec<Method> =
        a.est.iter().map(|e| Method::parse(e).map_err(Error::usage)).collect::<Result<_>>()?;
    if a.recording.is_some() && a.inputs.len() > 1 {
        return Err(Error::usage("--recording names one input; give one input per run"));
    }
    let opts = OutcomeOptions::new(&a.reference, &methods, a.recording.clone());
    let inputs: Vec<Option<&std::path::Path>> =
        if a.inputs.is_empty() { vec![None] } else { a.inputs.iter().map(|p| Some(p.as_path())).collect() };
    let mut rows = Vec::new();
    for p in inputs {
        rows.extend(read_outcomes(p, &opts, diag)?);
    }
    match a.format {
        OutcomesFormat::Ndjson => {
            let mut w = cli::stdout_writer();
            for r in &rows {
                w.write_value(r)?;
            }
            w.flush()
        }
        OutcomesFormat::Csv => {
            let mut s = String::with_capacity(rows.len() * 120);
            s.push_str(OutcomeRow::CSV_HEADER);
            s.push('\n');
            for r in &rows {
                s.push_str(&r.csv());
                s.push('\n');
            }
            let mut out = std::io::stdout().lock();
            out.write_all(s.as_bytes()).map_err(|e| Error::io(cli::STDOUT, &e))?;
            out.flush().map_err(|e| Error::io(cli::STDOUT, &e))
        }
    }
}

/// Read outcome rows (NDJSON written by `score outcomes`) from the inputs.
pub fn read_rows(inputs: &[PathBuf]) -> Result<Vec<OutcomeRow>> {
    let stdin = [PathBuf::from("-")];
    let inputs: &[PathBuf] = if inputs.is_empty() { &stdin } else { inputs };
    let mut rows = Vec::new();
    for path in inputs {
        let (name, r) = cli::open_input(Some(path))?;
        let mut r = imutraj_core::stream::Reader::new(r, name.clone()).require_increasing_t(false);
        while let Some(rec) = r.next_record()? {
            let row: OutcomeRow = serde_json::from_str(&rec.to_json_line()).map_err(|e| {
                Error::data_at(
                    name.clone(),
                    rec.line_no,
                    format!("{e} (expected rows written by `score outcomes`)"),
                )
            })?;
            rows.push(row);
        }
    }
    if rows.is_empty() {
        return Err(Error::data("no outcome rows in the input"));
    }
    Ok(rows)
}

/// The rows of the inputs kept by `--method`, and their agreement on the chosen segment.
pub fn agreement_rows(a: &AgreementArgs) -> Result<(Vec<OutcomeRow>, Vec<Agreement>)> {
    let mut rows = read_rows(&a.inputs)?;
    if !a.method.is_empty() {
        for m in &a.method {
            if !rows.iter().any(|r| &r.source == m) {
                return Err(Error::usage(format!("--method `{m}`: no row has this source")));
            }
        }
        rows.retain(|r| r.source == "ref" || a.method.contains(&r.source));
    }
    if !rows.iter().any(|r| r.source == "ref") {
        return Err(Error::data("no row has source `ref`: nothing to compare with"));
    }
    let ag = agreement(&rows, a.phase.phase());
    Ok((rows, ag))
}

/// Write the agreement table or rows to standard output.
pub fn write_agreement(a: &AgreementArgs, ag: &[Agreement]) -> Result<()> {
    match a.format {
        AgreementFormat::Table => {
            let text = markdown(ag, a.subtitle.as_deref());
            let mut out = std::io::stdout().lock();
            out.write_all(text.as_bytes()).map_err(|e| Error::io(cli::STDOUT, &e))?;
            out.flush().map_err(|e| Error::io(cli::STDOUT, &e))
        }
        AgreementFormat::Ndjson => {
            let mut w = cli::stdout_writer();
            for r in ag {
                w.write_value(r)?;
            }
            w.flush()
        }
    }
}
