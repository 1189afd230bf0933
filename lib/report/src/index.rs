//! The cohort index page: one row per recording, linking its report.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::load::{Recording, label};
use crate::{Options, error_cells, esc, fig, flags, get, num, page_head};

/// Path of `target` relative to the directory `from` (both made absolute), for links.
pub fn relative(target: &Path, from: &Path) -> PathBuf {
    let abs = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let (t, f) = (abs(target), abs(from));
    let tc: Vec<_> = t.components().collect();
    let fc: Vec<_> = f.components().collect();
    let common = tc.iter().zip(&fc).take_while(|(a, b)| a == b).count();
    let mut p = PathBuf::new();
    for _ in common..fc.len() {
        p.push("..");
    }
    for c in &tc[common..] {
        p.push(c);
    }
    p
}

/// The cohort index: one row per recording with a link to its report, its per-method
/// ‖·‖ error and what was flagged or skipped. `out` is the index file (links are relative to
/// its directory).
pub fn render_index(recs: &[Recording], out: &Path, o: &Options) -> String {
    let title = o.title.clone().unwrap_or_else(|| "imutraj cohort index".into());
    let mut h = String::new();
    page_head(&mut h, &title, o);
    let mut methods: Vec<String> = Vec::new();
    for r in recs {
        for m in &r.methods {
            if !methods.contains(m) {
                methods.push(m.clone());
            }
        }
    }
    let base = out.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let _ = writeln!(
        h,
        "<p>{} recordings. Cells: mean absolute error ‖·‖ (cm) over the recording's tasks, and % of ROM.</p>",
        recs.len()
    );
    h.push_str("<table><tr><th>recording</th><th>subject</th><th>trial</th><th>delay (s)</th><th>correlation</th><th>tasks</th>");
    for m in &methods {
        let _ = write!(
            h,
            "<th><span class=\"sw\" style=\"background:{}\"></span>{}</th>",
            fig::css(fig::colour(m)),
            esc(&label(m))
        );
    }
    h.push_str("<th>flagged / skipped</th></tr>\n");
    for r in recs {
        let link = relative(&r.dir.join("report.html"), base);
        let cells = error_cells(r);
        let al = r.reports.get("align");
        let tasks = r
            .reports
            .get("segment")
            .and_then(|s| s.get("tasks"))
            .and_then(Value::as_array)
            .map(|a| a.len().to_string())
            .unwrap_or("–".into());
        let _ = write!(
            h,
            "<tr><td><a href=\"{}\">{}</a></td><td>{}</td><td>{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td>",
            esc(&link.to_string_lossy()),
            esc(&r.name),
            esc(r.subject.as_deref().unwrap_or("–")),
            esc(r.trial.as_deref().unwrap_or("–")),
            num(get(al, &["delay_s"]), 3),
            num(get(al, &["peak_correlation"]), 3),
            tasks
        );
        for m in &methods {
            let c = cells.iter().find(|(f, _)| f == m).and_then(|(_, c)| c[3]);
            match c {
                Some(c) => {
                    let _ = write!(h, "<td class=\"n\">{:.2} ({:.1} %)</td>", c.mean_cm, c.pct);
                }
                None => h.push_str("<td class=\"n\">–</td>"),
            }
        }
        let fl = flags(r);
        if fl.is_empty() {
            h.push_str("<td class=\"ok\">none</td></tr>\n");
        } else {
            let mut stages: Vec<String> = Vec::new();
            for (s, _, w) in &fl {
                let k = format!("{s}: {}", w.split(':').next().unwrap_or(w));
                if !stages.contains(&k) {
                    stages.push(k);
                }
            }
            let _ = writeln!(h, "<td class=\"bad\">{} ({})</td></tr>", fl.len(), esc(&stages.join("; ")));
        }
    }
    h.push_str("</table>\n<footer>Written by imutraj-report index.</footer>\n</body></html>\n");
    h
}
