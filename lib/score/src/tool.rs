//! Bodies of the `score` subcommands (flags are parsed in `tools/score`).

use std::io::Write;
use std::path::PathBuf;

use super::aggregate::{By, aggregate};
use super::errors::{
    Excluded, Exclusion, Method, ScoreOptions, Scored, Skipped, TaskKey, TaskRow, score_inputs,
};
use super::slides::{self, SlideOptions};
use super::table::{self, Metric};
use imutraj_core::cli;
use imutraj_core::error::{Error, Result};

/// Output format of `score` and `score slides`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Ndjson,
    Table,
}

/// Flags of the main `score` run.
#[derive(Debug, Clone)]
pub struct ScoreArgs {
    pub inputs: Vec<PathBuf>,
    pub reference: Option<String>,
    pub est: Vec<String>,
    pub by: Option<By>,
    pub format: Format,
    pub metric: Metric,
    pub exclude: Vec<String>,
    pub exclude_why: Vec<String>,
    /// Inputs are `score` NDJSON rows rather than sample streams.
    pub from_rows: bool,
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

/// `score`: per-task errors, their aggregation and the Table 3.1 layout.
pub fn score(a: &ScoreArgs) -> Result<()> {
    let methods: Vec<Method> =
        a.est.iter().map(|e| Method::parse(e).map_err(Error::usage)).collect::<Result<_>>()?;
    let excl = exclusions(&a.exclude, &a.exclude_why)?;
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
        let opts = ScoreOptions { reference: reference.clone(), methods: methods.clone(), exclusions: excl };
        let s = score_inputs(&a.inputs, &opts)?;
        if s.tasks == 0 {
            return Err(Error::data(format!(
                "no sample carries a non-null `task` label ({} records read): segment the stream first (dynamos-segment)",
                s.records
            )));
        }
        (s, methods, reference)
    };
    if !scored.skipped.is_empty() {
        eprintln!(
            "score: skipped {} (task, method) pair{} that could not be scored (see the `skipped` rows or the table's Skipped line)",
            scored.skipped.len(),
            if scored.skipped.len() == 1 { "" } else { "s" }
        );
    }
    let mut w = cli::stdout_writer();
    match a.format {
        Format::Ndjson => {
            if a.by.is_some() {
                for s in aggregate(&scored.rows, &methods, a.by) {
                    w.write_value(&s)?;
                }
            } else {
                for r in &scored.rows {
                    w.write_value(r)?;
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
            let sums = aggregate(&scored.rows, &methods, a.by);
            let text = table::markdown(&scored, &sums, &methods, a.by, a.metric, &reference);
            write_text(&text)
        }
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
                    if !keep(&row.method) {
                        continue;
                    }
                    let key = TaskKey {
                        input: row.input.clone(),
                        subject: row.subject.clone(),
                        trial: row.trial.clone(),
                        task: row.task,
                    };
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

/// `score slides`: per-slide final displacement, Table 2.1 and the tests.
pub fn slides(inputs: &[PathBuf], opts: &SlideOptions, format: Format) -> Result<()> {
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
        eprintln!("score: skipped {} movement {}: {}", k.input, k.movement, k.reason);
    }
    for r in &s.summaries {
        for (what, l) in [("mocap", &r.lillie_ref), ("IMU", &r.lillie_est)] {
            if let Some(c) = l.as_ref().and_then(|l| l.p_clip) {
                eprintln!("score: warning: {} Lilliefors ({what}): {}", r.direction, c.warning());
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
