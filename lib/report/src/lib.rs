//! What a clinician opens (issue 21 item 1): one self-contained HTML page per recording
//! written by `scripts/reconstruct.sh`, and an index page per cohort.
//!
//! The page needs no network and no JavaScript: plain CSS, figures inlined as SVG drawn with
//! plotters and lib/plot's embedded font ([`fig`]), series decimated to what a figure can
//! show so a report stays small (about 1 MB for a 6-minute, 10-task recording). It shows the
//! recording and its alignment (vicon-align's report), the segmentation (Ω as
//! dynamos-segment computes it, Dotti et al. 2024 §2.3, with its threshold, tasks and phases),
//! the error table of `score` (mean absolute error in cm and in % of the reference's range of
//! motion, thesis §3.4), what every stage flagged or skipped and why, the clinical outcomes
//! when `outcomes.ndjson` exists, and per task the trajectories and speed of every method
//! against the mocap reference with the phases shaded.

pub mod fig;
pub mod index;
pub mod load;
pub mod summary;

pub use index::{relative, render_index};
use summary::compact;
pub use summary::{Cell, Flag, error_cells, flags, mean_std};

use std::fmt::Write as _;
use std::path::Path;

use serde_json::Value;

use imutraj_core::error::{Error, Result};
use load::{Recording, label, text};

/// Page options.
#[derive(Debug, Clone, Default)]
pub struct Options {
    /// Page title (default: "imutraj report: NAME").
    pub title: Option<String>,
    /// Line under the title, e.g. "synthesised from real kinematics"; also written on
    /// every figure.
    pub subtitle: Option<String>,
}

/// Escape text for HTML element content and attribute values.
pub fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            c => o.push(c),
        }
    }
    o
}

const CSS: &str = "body{font-family:'DejaVu Sans',Helvetica,Arial,sans-serif;margin:0 auto;max-width:1120px;\
padding:12px 20px 40px;color:#222;background:#fff;line-height:1.4}\
h1{font-size:1.6em;margin:.2em 0}h2{font-size:1.25em;border-bottom:2px solid #0072b2;margin-top:1.6em}\
h3{font-size:1.05em;margin:1.2em 0 .3em}.sub{color:#555;margin:0 0 .6em}\
.badge{display:inline-block;background:#e69f00;color:#000;border-radius:3px;padding:0 .5em;font-size:.85em;margin-left:.4em}\
table{border-collapse:collapse;margin:.4em 0 1em;font-size:.88em}th,td{border:1px solid #ccc;padding:2px 7px}\
th{background:#f2f2f2;text-align:left}td.n{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap}\
.kv td:first-child{color:#555}.ok{color:#009e73}.bad{color:#d55e00;font-weight:bold}\
figure{margin:.4em 0 1.2em}figure svg{max-width:100%;height:auto;display:block;border:1px solid #eee}\
figcaption{font-size:.85em;color:#555}.sw{display:inline-block;width:1.6em;height:.35em;vertical-align:middle;margin-right:.3em}\
nav a{margin-right:.8em}footer{margin-top:2em;font-size:.8em;color:#777}";

pub(crate) fn num(v: Option<&Value>, digits: usize) -> String {
    match v.and_then(Value::as_f64) {
        Some(x) if x.is_finite() => format!("{x:.digits$}"),
        _ => "–".into(),
    }
}

pub(crate) fn get<'a>(v: Option<&'a Value>, path: &[&str]) -> Option<&'a Value> {
    path.iter().try_fold(v?, |v, k| v.get(*k))
}

fn kv(h: &mut String, rows: &[(&str, String)]) {
    h.push_str("<table class=\"kv\">");
    for (k, v) in rows {
        let _ = write!(h, "<tr><td>{}</td><td>{}</td></tr>", esc(k), esc(v));
    }
    h.push_str("</table>\n");
}

fn figure(h: &mut String, svg: std::result::Result<String, String>, caption: &str) {
    match svg {
        Ok(s) => {
            // plotters writes an XML declaration-free <svg> element: inline it as is.
            let _ = writeln!(h, "<figure>{s}<figcaption>{}</figcaption></figure>", esc(caption));
        }
        Err(e) => {
            let _ = writeln!(h, "<p class=\"bad\">figure not drawn: {}</p>", esc(&e));
        }
    }
}

pub(crate) fn page_head(h: &mut String, title: &str, o: &Options) {
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\
<title>{}</title><style>{CSS}</style></head><body>\n<h1>{}",
        esc(title),
        esc(title)
    );
    if let Some(s) = &o.subtitle {
        let _ = write!(
            h,
            "<span class=\"badge\">{}</span></h1>\n<p class=\"sub\">Data {}.</p>\n",
            esc(s),
            esc(s)
        );
    } else {
        h.push_str("</h1>\n");
    }
}

fn caption(base: &str, o: &Options) -> String {
    match &o.subtitle {
        Some(s) => format!("{base} ({s})"),
        None => base.to_owned(),
    }
}

fn cell(c: Option<Cell>) -> (String, String) {
    match c {
        Some(c) => (format!("{:.2} ± {:.2}", c.mean_cm, c.std_cm), format!("{:.1}", c.pct)),
        None => ("–".into(), "–".into()),
    }
}

fn method_cell(m: &str) -> String {
    format!(
        "<td><span class=\"sw\" style=\"background:{}\"></span>{}</td>",
        fig::css(fig::colour(m)),
        esc(&label(m))
    )
}

/// The outcome columns of /work/notes/outcomes-schema.md (`score outcomes`): (key, header).
const OUTCOME_COLS: [(&str, &str); 9] = [
    ("movement_time_s", "movement time (s)"),
    ("peak_speed_m_s", "peak speed (m/s)"),
    ("mean_speed_m_s", "mean speed (m/s)"),
    ("time_to_peak_pct", "time to peak (%)"),
    ("movement_units", "movement units"),
    ("sparc", "SPARC"),
    ("ldlj", "LDLJ"),
    ("path_length_m", "path length (m)"),
    ("rom_m", "ROM x, y, z (cm)"),
];

fn outcomes_table(h: &mut String, rows: &[Value]) {
    h.push_str("<table><tr><th>task</th><th>phase</th><th>source</th>");
    for (_, head) in OUTCOME_COLS {
        let _ = write!(h, "<th>{}</th>", esc(head));
    }
    h.push_str("</tr>\n");
    for r in rows {
        let phase = match r.get("phase") {
            None | Some(Value::Null) => "whole task".to_owned(),
            Some(v) => text(v),
        };
        let src = r.get("source").map(text).unwrap_or_default();
        let _ = write!(
            h,
            "<tr><td class=\"n\">{}</td><td>{}</td><td>{}</td>",
            esc(&r.get("task").map(text).unwrap_or_default()),
            esc(&phase),
            esc(&src)
        );
        for (k, _) in OUTCOME_COLS {
            let v = match (k, r.get(k)) {
                ("rom_m", Some(Value::Array(a))) => a
                    .iter()
                    .map(|x| x.as_f64().map(|x| format!("{:.1}", 100.0 * x)).unwrap_or("–".into()))
                    .collect::<Vec<_>>()
                    .join(", "),
                ("movement_units", v) => num(v, 0),
                ("time_to_peak_pct", v) => num(v, 1),
                (_, v) => num(v, 3),
            };
            let _ = write!(h, "<td class=\"n\">{}</td>", esc(&v));
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</table>\n");
}

/// The report of one recording as one HTML string.
pub fn render_recording(rec: &Recording, o: &Options) -> String {
    let title = o.title.clone().unwrap_or_else(|| format!("imutraj report: {}", rec.name));
    let mut h = String::with_capacity(1 << 20);
    page_head(&mut h, &title, o);
    h.push_str(
        "<nav><a href=\"#recording\">recording</a><a href=\"#alignment\">alignment</a>\
<a href=\"#segmentation\">segmentation</a><a href=\"#errors\">errors</a><a href=\"#flags\">flagged / skipped</a>\
<a href=\"#outcomes\">clinical outcomes</a><a href=\"#tasks\">tasks</a></nav>\n",
    );

    // ------------------------------------------------------------ recording
    let al = rec.reports.get("align");
    let seg = rec.reports.get("segment");
    h.push_str("<h2 id=\"recording\">Recording</h2>\n");
    let dur = match (rec.t.first(), rec.t.last()) {
        (Some(a), Some(b)) => format!("{:.1} s", b - a),
        _ => "–".into(),
    };
    let methods: Vec<String> = rec.methods.iter().map(|m| format!("{} ({m})", label(m))).collect();
    kv(
        &mut h,
        &[
            ("directory", rec.dir.display().to_string()),
            ("subject", rec.subject.clone().unwrap_or("–".into())),
            ("trial", rec.trial.clone().unwrap_or("–".into())),
            ("samples", format!("{} ({dur})", rec.samples)),
            ("IMU rate (Hz)", num(get(al, &["imu_rate_hz"]), 2)),
            ("mocap rate (Hz)", num(get(al, &["mocap_rate_hz"]), 2)),
            ("mocap source", get(al, &["mocap_source"]).map(text).unwrap_or("–".into())),
            (
                "mocap filter",
                match get(al, &["filter"]) {
                    Some(f) => format!(
                        "{}, order {}, {} Hz",
                        get(Some(f), &["kind"]).map(text).unwrap_or_default(),
                        get(Some(f), &["order"]).map(text).unwrap_or_default(),
                        get(Some(f), &["cutoff_hz"]).map(text).unwrap_or_default()
                    ),
                    None => "–".into(),
                },
            ),
            ("tasks with samples", rec.tasks.len().to_string()),
            ("methods scored", methods.join(", ")),
        ],
    );

    // ------------------------------------------------------------ alignment
    h.push_str("<h2 id=\"alignment\">Alignment (vicon-align)</h2>\n");
    if al.is_some() {
        let decided = get(al, &["pairing", "decided"]).and_then(Value::as_bool);
        kv(
            &mut h,
            &[
                ("delay (s)", num(get(al, &["delay_s"]), 4)),
                (
                    "clock drift (ppm)",
                    format!(
                        "{}{}",
                        num(get(al, &["drift_ppm"]), 1),
                        if get(al, &["drift_estimated"]).and_then(Value::as_bool) == Some(true) {
                            " (estimated)"
                        } else {
                            ""
                        }
                    ),
                ),
                ("peak correlation", num(get(al, &["peak_correlation"]), 4)),
                (
                    "second peak (wide search)",
                    format!(
                        "{} at {} s",
                        num(get(al, &["wide_search", "second_peak_correlation"]), 4),
                        num(get(al, &["wide_search", "second_peak_offset_s"]), 3)
                    ),
                ),
                ("pairing: |ω| correlation", num(get(al, &["pairing", "norm_correlation"]), 4)),
                (
                    "pairing: residual ratio (vs identity)",
                    format!(
                        "{} ({})",
                        num(get(al, &["pairing", "residual_ratio"]), 4),
                        num(get(al, &["pairing", "residual_ratio_identity"]), 4)
                    ),
                ),
                ("pairing: cluster-to-sensor rotation (°)", num(get(al, &["pairing", "rotation_deg"]), 2)),
                (
                    "pairing check",
                    match decided {
                        Some(true) => "decided: the IMU and the mocap cluster belong together".into(),
                        Some(false) => "UNDECIDED".into(),
                        None => "–".into(),
                    },
                ),
                ("frames in / out / without reference", {
                    format!(
                        "{} / {} / {}",
                        num(get(al, &["frames_in"]), 0),
                        num(get(al, &["frames_out"]), 0),
                        num(get(al, &["frames_without_ref"]), 0)
                    )
                }),
                ("IMU gaps", num(get(al, &["imu_gaps"]), 0)),
            ],
        );
        if let Some(w) = get(al, &["windows"]).and_then(Value::as_array).filter(|w| !w.is_empty()) {
            h.push_str("<table><tr><th>window start (s)</th><th>end (s)</th><th>offset (s)</th><th>peak correlation</th></tr>\n");
            for x in w {
                let _ = writeln!(
                    h,
                    "<tr><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td></tr>",
                    num(x.get("start_s"), 2),
                    num(x.get("end_s"), 2),
                    num(x.get("offset_s"), 4),
                    num(x.get("peak_correlation"), 4)
                );
            }
            h.push_str("</table>\n");
        }
    } else {
        h.push_str("<p>No align.json.</p>\n");
    }

    // ------------------------------------------------------------ segmentation
    h.push_str("<h2 id=\"segmentation\">Segmentation (dynamos-segment)</h2>\n");
    if let Some(s) = seg {
        kv(
            &mut h,
            &[
                ("threshold (rad/s)", num(s.get("threshold_rad_s"), 4)),
                ("Ω max (rad/s)", num(s.get("omega_max_rad_s"), 3)),
                ("threshold rule", get(Some(s), &["params", "threshold"]).map(compact).unwrap_or("–".into())),
                (
                    "movements",
                    s.get("movements")
                        .and_then(Value::as_array)
                        .map(|a| a.len().to_string())
                        .unwrap_or("–".into()),
                ),
                (
                    "tasks",
                    s.get("tasks")
                        .and_then(Value::as_array)
                        .map(|a| a.len().to_string())
                        .unwrap_or("–".into()),
                ),
                (
                    "corrections made",
                    match s.get("corrections").and_then(Value::as_array) {
                        Some(a) if a.is_empty() => "none".into(),
                        Some(a) => {
                            format!("{}: {}", a.len(), a.iter().map(compact).collect::<Vec<_>>().join("; "))
                        }
                        None => "–".into(),
                    },
                ),
            ],
        );
    }
    if !rec.omega.is_empty() {
        figure(
            &mut h,
            fig::segmentation(&rec.t, &rec.omega, seg, &caption("Ω and the segmentation", o)),
            "Ω: norm of the low-pass filtered angular velocity (Dotti et al. 2024 §2.3), min–max decimated; \
red: threshold; grey bands: tasks (T1…); coloured bands: dynamic phases 1–4; magenta lines: corrections.",
        );
    }
    if let Some(tasks) = seg.and_then(|s| s.get("tasks")).and_then(Value::as_array) {
        h.push_str("<table><tr><th>task</th><th>onset (s)</th><th>offset (s)</th><th>phases: onset–offset (s)</th><th>incomplete</th></tr>\n");
        for t in tasks {
            let ph: Vec<String> = t
                .get("phases")
                .and_then(Value::as_array)
                .into_iter()
                .flatten()
                .map(|p| {
                    format!(
                        "P{} {}–{}",
                        text(&p["phase"]),
                        num(p.get("onset_s"), 2),
                        num(p.get("offset_s"), 2)
                    )
                })
                .collect();
            let _ = writeln!(
                h,
                "<tr><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td>{}</td><td>{}</td></tr>",
                esc(&t.get("task").map(text).unwrap_or_default()),
                num(t.get("onset_s"), 2),
                num(t.get("offset_s"), 2),
                esc(&ph.join(", ")),
                if t.get("incomplete").and_then(Value::as_bool) == Some(true) {
                    "<span class=\"bad\">yes</span>"
                } else {
                    "no"
                }
            );
        }
        h.push_str("</table>\n");
    }

    // ------------------------------------------------------------ errors
    h.push_str("<h2 id=\"errors\">Errors against the mocap reference (score)</h2>\n");
    let cells = error_cells(rec);
    if cells.iter().all(|(_, c)| c.iter().all(Option::is_none)) {
        h.push_str("<p>No task was scored.</p>\n");
    } else {
        h.push_str("<table><tr><th>method</th><th>n</th>");
        for a in ["x", "y", "z", "‖·‖"] {
            let _ = write!(h, "<th>{a} (cm)</th><th>{a} (% ROM)</th>");
        }
        h.push_str("</tr>\n");
        for (m, c) in &cells {
            let n = c.iter().flatten().map(|c| c.n).max().unwrap_or(0);
            let _ = write!(h, "<tr>{}<td class=\"n\">{n}</td>", method_cell(m));
            for x in c {
                let (a, b) = cell(*x);
                let _ = write!(h, "<td class=\"n\">{a}</td><td class=\"n\">{b}</td>");
            }
            h.push_str("</tr>\n");
        }
        h.push_str(
            "</table>\n<p class=\"sub\">Mean absolute error against <code>ref_task</code>: cm as mean ± std over tasks; \
% ROM as mean error / mean range of motion of the reference over the tasks · 100 (thesis §3.4).</p>\n",
        );
    }

    // ------------------------------------------------------------ flags
    h.push_str("<h2 id=\"flags\">Tasks flagged or skipped</h2>\n");
    let fl = flags(rec);
    if fl.is_empty() {
        h.push_str("<p class=\"ok\">None: every stage ran on every task without a flag.</p>\n");
    } else {
        h.push_str("<table><tr><th>stage</th><th>task</th><th>why</th></tr>\n");
        for (s, t, w) in &fl {
            let _ = writeln!(
                h,
                "<tr><td>{}</td><td class=\"n\">{}</td><td>{}</td></tr>",
                esc(s),
                t.map(|t| t.to_string()).unwrap_or("–".into()),
                esc(w)
            );
        }
        h.push_str("</table>\n");
    }

    // ------------------------------------------------------------ outcomes
    h.push_str("<h2 id=\"outcomes\">Clinical outcomes</h2>\n");
    match &rec.outcomes {
        None => h.push_str(
            "<p>No outcomes.ndjson in this recording (written by <code>score outcomes</code>).</p>\n",
        ),
        Some(rows) if rows.is_empty() => h.push_str("<p>outcomes.ndjson has no rows.</p>\n"),
        Some(rows) => {
            outcomes_table(&mut h, rows);
            h.push_str("<p class=\"sub\">Per task (whole task) and phase, from the mocap reference (<code>ref</code>) and each method.</p>\n");
        }
    }

    // ------------------------------------------------------------ tasks
    h.push_str("<h2 id=\"tasks\">Trajectories and speed per task</h2>\n");
    h.push_str(
        "<p class=\"sub\">Position in the task frame (cm) and hand speed (m/s) of the mocap reference (black) \
and every method; speed from the stage's velocity where it writes one (DDI, ZUPT, RTS), else by central \
differences of the position. Coloured bands: dynamic phases P1–P4.</p>\n",
    );
    for d in &rec.tasks {
        let _ = writeln!(h, "<h3 id=\"task{}\">Task {}</h3>", d.task, d.task);
        let base = format!("Task {}: position and speed", d.task);
        figure(
            &mut h,
            fig::task(d, &rec.methods, &caption(&base, o)),
            &format!("{base}, {} samples.", d.t.len()),
        );
    }
    let _ = write!(
        h,
        "<footer>Written by imutraj-report from {}.</footer>\n</body></html>\n",
        esc(&rec.dir.display().to_string())
    );
    h
}

/// Write `html` to `out` (`-` or none: standard output).
pub fn write(out: Option<&Path>, html: &str) -> Result<()> {
    use std::io::Write;
    match out.filter(|p| p.as_os_str() != "-") {
        Some(p) => std::fs::write(p, html).map_err(|e| Error::io(p.display().to_string(), &e)),
        None => std::io::stdout()
            .lock()
            .write_all(html.as_bytes())
            .map_err(|e| Error::io(imutraj_core::cli::STDOUT, &e)),
    }
}

#[cfg(test)]
mod tests;
