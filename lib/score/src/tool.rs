//! Bodies of the `score` subcommands and their flags as option structs (`clap::Args` with
//! the `clap` feature, so `tools/score` only maps them to subcommands). Warnings go to the
//! `diag` sink the caller passes (the tool's stderr), never straight to stderr.

use std::io::Write;
use std::path::PathBuf;

use serde::Serialize;

use super::aggregate::{By, Pct, aggregate};
use super::errors::{
    Excluded, Exclusion, Method, ScoreOptions, Scored, Skipped, TaskKey, TaskRow, score_inputs,
};
use super::imu_check::{self, ImuCheck};
use super::residual::{self, Recording, ResidualOptions, RowResidual, TaskResidual};
use super::slides::{self, SlideOptions};
use super::table::{self, Metric};
use imutraj_core::cli;
use imutraj_core::error::{Error, Result};

/// Output format of `score`, `score slides` and `score segments`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Format {
    Ndjson,
    Table,
}

/// Flags of the main `score` run (the doc lines are `--help`).
#[derive(Debug, Clone)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct ScoreArgs {
    /// Reference position field (task frame, m), e.g. `ref_task`.
    #[cfg_attr(feature = "clap", arg(long = "ref", value_name = "FIELD"))]
    pub reference: Option<String>,
    /// Estimated position field to score, repeatable; `LABEL=FIELD` names it in tables.
    #[cfg_attr(feature = "clap", arg(long, value_name = "FIELD"))]
    pub est: Vec<String>,
    /// Aggregate the tasks by subject, trial or task number (mean ± std), plus `all`.
    #[cfg_attr(feature = "clap", arg(long, value_enum))]
    pub by: Option<By>,
    /// Output: NDJSON rows, or a Markdown table (Table 3.1 layout).
    #[cfg_attr(feature = "clap", arg(long, value_enum, default_value = "ndjson"))]
    pub format: Format,
    /// Error shown in the table: mean absolute error, or absolute final-displacement error.
    #[cfg_attr(feature = "clap", arg(long, value_enum, default_value = "mae"))]
    pub metric: Metric,
    /// % of the range of motion: `subject` (thesis §3.4: per subject, mean error / mean ROM,
    /// mean ± std over subjects) or `per-task` (mean ± std over tasks of error / ROM).
    #[cfg_attr(feature = "clap", arg(long, value_enum, default_value = "subject"))]
    pub pct: Pct,
    /// Window of static samples outside each dynamic phase where the reference speed is
    /// measured, seconds from the phase's onset (before) and offset (after): START,END.
    #[cfg_attr(feature = "clap", arg(long, value_name = "START,END", default_value = "0.3,1.0"))]
    pub residual_window: String,
    /// Flag recordings whose residual speed at phase boundaries exceeds this (m/s).
    #[cfg_attr(feature = "clap", arg(long, value_name = "M_PER_S", default_value_t = residual::DEFAULT_MAX_MPS))]
    pub residual_max: f64,
    /// Do not print the table again without the flagged recordings.
    #[cfg_attr(feature = "clap", arg(long))]
    pub no_residual_table: bool,
    /// Leave out tasks matching KEY=VALUE[,KEY=VALUE] (KEY: subject, trial, task); repeatable.
    #[cfg_attr(feature = "clap", arg(long, value_name = "RULE"))]
    pub exclude: Vec<String>,
    /// Why the excluded data are left out (once for all rules, or once per rule); printed in the table.
    #[cfg_attr(feature = "clap", arg(long, value_name = "TEXT"))]
    pub exclude_why: Vec<String>,
    /// zupt's report of each input, in input order (`zupt --report`): its verdict on every
    /// task (`imu_doubtful`, `imu_residual_mps`, `imu_rest_motion_mps`) joins the task rows,
    /// and the table names the doubtful tasks.
    #[cfg_attr(feature = "clap", arg(long, value_name = "FILE"))]
    pub zupt_report: Vec<PathBuf>,
    /// Inputs are rows written by an earlier `score` run (to aggregate recordings scored in parallel).
    #[cfg_attr(feature = "clap", arg(long))]
    pub from_rows: bool,
    /// Input streams (default: standard input).
    pub inputs: Vec<PathBuf>,
}

/// Flags of `score slides`: the [`SlideOptions`], the output format and the inputs.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct SlidesArgs {
    #[cfg_attr(feature = "clap", command(flatten))]
    pub opts: SlideOptions,
    /// Output: NDJSON rows (slides, skipped, per-direction summaries) or a Markdown table.
    #[cfg_attr(feature = "clap", arg(long, value_enum, default_value = "ndjson"))]
    pub format: Format,
    /// Input streams, one per run (default: standard input).
    pub inputs: Vec<PathBuf>,
}

/// Flags of `score segments`.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct SegmentsArgs {
    /// The truth stream of each input (`imu-sim`'s truth.ndjson), once per input, in order.
    #[cfg_attr(feature = "clap", arg(long, value_name = "FILE", required = true))]
    pub truth: Vec<PathBuf>,
    /// Label field of the inputs.
    #[cfg_attr(feature = "clap", arg(long, default_value = "movement"))]
    pub field: String,
    /// Label field of the truth.
    #[cfg_attr(feature = "clap", arg(long, default_value = "task"))]
    pub truth_field: String,
    /// Name of each input in the table (default: the file name).
    #[cfg_attr(feature = "clap", arg(long, allow_hyphen_values = true))]
    pub name: Vec<String>,
    /// The inputs are on the IMU clock: vicon-align's report (delay_s, drift_ppm) of each
    /// input, once per input; errors are then counted in the input's own samples.
    #[cfg_attr(feature = "clap", arg(long, value_name = "FILE"))]
    pub clock: Vec<PathBuf>,
    /// Output: one NDJSON summary per input (with every segment) or a Markdown table.
    #[cfg_attr(feature = "clap", arg(long, value_enum, default_value = "ndjson"))]
    pub format: Format,
    /// Segmented streams, one per truth.
    #[cfg_attr(feature = "clap", arg(required = true))]
    pub inputs: Vec<PathBuf>,
}

/// `score segments`: start and end errors of every labelled segment against the truth.
pub fn segments(s: &SegmentsArgs) -> Result<()> {
    use super::segments::{SegmentOptions, compare, markdown};
    if s.truth.len() != s.inputs.len() {
        return Err(Error::usage(format!(
            "{} inputs but {} --truth files: give one truth per input",
            s.inputs.len(),
            s.truth.len()
        )));
    }
    if !s.clock.is_empty() && s.clock.len() != s.inputs.len() {
        return Err(Error::usage("give one --clock per input, or none"));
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
    let mut w = cli::stdout_writer();
    match s.format {
        Format::Table => {
            let text = markdown(&out);
            w.flush()?;
            std::io::stdout().write_all(text.as_bytes()).map_err(|e| Error::io("<stdout>", &e))?;
        }
        Format::Ndjson => {
            for (_, r) in &out {
                w.write_value(r)?;
            }
            w.flush()?;
        }
    }
    Ok(())
}

fn exclusions(rules: &[String], why: &[String]) -> Result<Vec<Exclusion>> {
    if rules.is_empty() {
        if !why.is_empty() {
            return Err(Error::usage("--exclude-why without --exclude"));
        }
        return Ok(Vec::new());
    }
    if why.is_empty() {
        return Err(Error::usage("--exclude needs --exclude-why \"…\": say why the data are left out"));
    }
    if why.len() != 1 && why.len() != rules.len() {
        return Err(Error::usage(format!(
            "--exclude-why given {} times for {} --exclude rules: give it once (for all) or once per rule",
            why.len(),
            rules.len()
        )));
    }
    rules
        .iter()
        .enumerate()
        .map(|(i, r)| {
            Exclusion::parse(r, if why.len() == 1 { &why[0] } else { &why[i] }).map_err(Error::usage)
        })
        .collect()
}

/// `score`: per-task errors, their aggregation and the Table 3.1 layout; the count of
/// pairs that could not be scored goes to `diag`.
pub fn score(a: &ScoreArgs, diag: &mut dyn FnMut(&str)) -> Result<()> {
    let methods: Vec<Method> =
        a.est.iter().map(|e| Method::parse(e).map_err(Error::usage)).collect::<Result<_>>()?;
    let excl = exclusions(&a.exclude, &a.exclude_why)?;
    let ropt = ResidualOptions {
        window_s: ResidualOptions::parse_window(&a.residual_window).map_err(Error::usage)?,
        max_mps: a.residual_max,
    };
    if !(ropt.max_mps.is_finite() && ropt.max_mps >= 0.0) {
        return Err(Error::usage(format!(
            "--residual-max must be a speed ≥ 0 in m/s (got {})",
            a.residual_max
        )));
    }
    let (scored, methods, reference) = if a.from_rows {
        let s = read_rows(&a.inputs, &methods, &excl)?;
        let methods = if methods.is_empty() {
            let mut m: Vec<Method> = Vec::new();
            for r in &s.rows {
                if !m.iter().any(|x| x.field == r.method) {
                    m.push(Method::parse(&r.method).map_err(Error::usage)?);
                }
            }
            m
        } else {
            methods
        };
        let reference = a
            .reference
            .clone()
            .or_else(|| s.rows.first().map(|r| r.reference.clone()))
            .unwrap_or_else(|| "reference".into());
        (s, methods, reference)
    } else {
        let reference = a
            .reference
            .clone()
            .ok_or_else(|| Error::usage("--ref FIELD is required (e.g. --ref ref_task)"))?;
        if methods.is_empty() {
            return Err(Error::usage("give at least one --est FIELD (e.g. --est pos_zupt)"));
        }
        let opts = ScoreOptions {
            reference: reference.clone(),
            methods: methods.clone(),
            exclusions: excl,
            residual_window_s: ropt.window_s,
        };
        if !a.zupt_report.is_empty() && a.zupt_report.len() != a.inputs.len() {
            return Err(Error::usage(format!(
                "{} inputs but {} --zupt-report files: give one report per input, in order",
                a.inputs.len(),
                a.zupt_report.len()
            )));
        }
        let mut s = score_inputs(&a.inputs, &opts)?;
        for (input, rep) in a.inputs.iter().zip(&a.zupt_report) {
            let name = input.display().to_string();
            s.imu_checks.extend(imu_check::read(rep)?.into_iter().map(|(k, c)| (name.clone(), k, c)));
        }
        if s.tasks == 0 {
            return Err(Error::data(format!(
                "no sample carries a non-null `task` label ({} records read): segment the stream first (dynamos-segment)",
                s.records
            )));
        }
        if let Some((flag, field)) = s.field_never_seen(&opts) {
            return Err(Error::data(format!(
                "no record of the {} task{} has a field `{field}` ({flag} {field}): misspelled, or the wrong stream?",
                s.tasks,
                if s.tasks == 1 { "" } else { "s" }
            )));
        }
        (s, methods, reference)
    };
    if !scored.skipped.is_empty() {
        diag(&format!(
            "skipped {} (task, method) pair{} that could not be scored (see the `skipped` rows or the table's Skipped line)",
            scored.skipped.len(),
            if scored.skipped.len() == 1 { "" } else { "s" }
        ));
    }
    let recs = residual::recordings(&scored.residuals, ropt.max_mps);
    let mut w = cli::stdout_writer();
    match a.format {
        Format::Ndjson => {
            if a.by.is_some() {
                for s in aggregate(&scored.rows, &methods, a.by, a.pct) {
                    w.write_value(&s)?;
                }
            } else {
                for r in &scored.rows {
                    w.write_value(&with_residual(r, &scored.residuals, &recs, &scored.imu_checks))?;
                }
            }
            for s in &scored.skipped {
                w.write_value(s)?;
            }
            for x in &scored.excluded {
                w.write_value(x)?;
            }
            w.flush()
        }
        Format::Table => {
            let sums = aggregate(&scored.rows, &methods, a.by, a.pct);
            let mut text = table::markdown(&scored, &sums, &methods, a.by, a.metric, &reference, a.pct);
            text.push_str(&table::residual_section(
                &scored,
                &recs,
                &methods,
                a.by,
                a.metric,
                a.pct,
                ropt.max_mps,
                !a.no_residual_table,
            ));
            text.push_str(&imu_check::section(&scored.imu_checks));
            write_text(&text)
        }
    }
}

/// A task row as written: its fields, then the residual speed of its task and recording.
#[derive(Serialize)]
struct RowOut<'a> {
    #[serde(flatten)]
    row: &'a TaskRow,
    #[serde(flatten)]
    residual: RowResidual,
    #[serde(flatten)]
    imu: ImuCheck,
}

fn with_residual<'a>(
    r: &'a TaskRow,
    tasks: &[TaskResidual],
    recs: &[Recording],
    imu: &[(String, i64, ImuCheck)],
) -> RowOut<'a> {
    let task = tasks.iter().find(|x| {
        x.key.input == r.input && x.key.subject == r.subject && x.key.trial == r.trial && x.key.task == r.task
    });
    let rec = recs.iter().find(|x| x.is(&r.input, &r.subject, &r.trial));
    RowOut {
        row: r,
        residual: RowResidual {
            residual_task_mps: task.and_then(|x| x.speed_mps),
            residual_mps: rec.and_then(|x| x.speed_mps),
            residual_flag: rec.is_some_and(|x| x.flagged),
        },
        imu: imu.iter().find(|x| x.0 == r.input && x.1 == r.task).map(|x| x.2).unwrap_or_default(),
    }
}

fn write_text(text: &str) -> Result<()> {
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes()).map_err(|e| Error::io(cli::STDOUT, &e))?;
    out.flush().map_err(|e| Error::io(cli::STDOUT, &e))
}

/// Read `score` rows (task, skipped, excluded) written by an earlier run.
fn read_rows(inputs: &[PathBuf], methods: &[Method], excl: &[Exclusion]) -> Result<Scored> {
    let mut s = Scored::default();
    let stdin = [PathBuf::from("-")];
    let inputs: &[PathBuf] = if inputs.is_empty() { &stdin } else { inputs };
    for path in inputs {
        let (name, r) = cli::open_input(Some(path))?;
        let mut r = imutraj_core::stream::Reader::new(r, name.clone()).require_increasing_t(false);
        while let Some(rec) = r.next_record()? {
            let line = rec.line_no;
            let at = |m: String| Error::data_at(name.clone(), line, m);
            let kind: String =
                rec.req("row").map_err(|e| at(format!("{e} (expected rows written by `score`)")))?;
            let json = rec.to_json_line();
            let keep = |m: &str| methods.is_empty() || methods.iter().any(|x| x.field == m);
            match kind.as_str() {
                "task" => {
                    let row: TaskRow = serde_json::from_str(&json).map_err(|e| at(e.to_string()))?;
                    let res: RowResidual = serde_json::from_str(&json).map_err(|e| at(e.to_string()))?;
                    let imu: ImuCheck = serde_json::from_str(&json).map_err(|e| at(e.to_string()))?;
                    if !keep(&row.method) {
                        continue;
                    }
                    let key = TaskKey {
                        input: row.input.clone(),
                        subject: row.subject.clone(),
                        trial: row.trial.clone(),
                        task: row.task,
                    };
                    // One residual per task (every method and axis row repeats it).
                    if !s.residuals.iter().any(|x| x.key == key) && !excl.iter().any(|x| x.matches(&key)) {
                        s.residuals.push(TaskResidual { key: key.clone(), speed_mps: res.residual_task_mps });
                        if imu.imu_doubtful.is_some() {
                            s.imu_checks.push((key.input.clone(), key.task, imu));
                        }
                    }
                    if let Some(x) = excl.iter().find(|x| x.matches(&key)) {
                        let dup = s.excluded.iter().any(|e| {
                            e.input == key.input
                                && e.subject == key.subject
                                && e.trial == key.trial
                                && e.task == key.task
                        });
                        if !dup {
                            s.excluded.push(Excluded {
                                row: "excluded".into(),
                                input: key.input,
                                subject: key.subject,
                                trial: key.trial,
                                task: key.task,
                                rule: x.rule.clone(),
                                why: x.why.clone(),
                            });
                        }
                        continue;
                    }
                    s.rows.push(row);
                }
                "skipped" => {
                    let k: Skipped = serde_json::from_str(&json).map_err(|e| at(e.to_string()))?;
                    if keep(&k.method) {
                        s.skipped.push(k);
                    }
                }
                "excluded" => s.excluded.push(serde_json::from_str(&json).map_err(|e| at(e.to_string()))?),
                other => {
                    return Err(at(format!(
                        "row `{other}` cannot be re-aggregated (only `task`, `skipped` and `excluded` rows of `score` without --by)"
                    )));
                }
            }
        }
    }
    if s.rows.is_empty() && s.skipped.is_empty() && s.excluded.is_empty() {
        return Err(Error::data("no `score` rows in the input"));
    }
    Ok(s)
}

/// `score slides`: per-slide final displacement, Table 2.1 and the tests; skipped slides and
/// clipped Lilliefors p go to `diag`.
pub fn slides(a: &SlidesArgs, diag: &mut dyn FnMut(&str)) -> Result<()> {
    let (inputs, opts, format) = (&a.inputs, &a.opts, a.format);
    if !(opts.alpha > 0.001 - 1e-12 && opts.alpha <= 0.5) {
        return Err(Error::usage(format!("--alpha must be in [0.001, 0.5] (got {})", opts.alpha)));
    }
    let s = slides::score_slides(inputs, opts)?;
    if s.rows.is_empty() && s.skipped.is_empty() {
        return Err(Error::data(format!(
            "no sample carries a non-null `{}` label: segment the slides first",
            opts.slide_field
        )));
    }
    for k in &s.skipped {
        diag(&format!("skipped {} movement {}: {}", k.input, k.movement, k.reason));
    }
    for r in &s.summaries {
        for (what, l) in [("mocap", &r.lillie_ref), ("IMU", &r.lillie_est)] {
            if let Some(c) = l.as_ref().and_then(|l| l.p_clip) {
                diag(&format!("warning: {} Lilliefors ({what}): {}", r.direction, c.warning()));
            }
        }
    }
    match format {
        Format::Ndjson => {
            let mut w = cli::stdout_writer();
            for r in &s.rows {
                w.write_value(r)?;
            }
            for k in &s.skipped {
                w.write_value(k)?;
            }
            for r in &s.summaries {
                w.write_value(r)?;
            }
            w.flush()
        }
        Format::Table => write_text(&slides::markdown(&s, opts)),
    }
}
