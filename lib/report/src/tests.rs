//! The page from an in-memory recording whose numbers are set by hand: escaping, every
//! section, well-formed SVG, the error table against values worked out by hand, the flags.

use super::*;
use crate::load::{Recording, TaskData};
use serde_json::json;
use std::path::PathBuf;

/// Two tasks, two methods; MAE (cm) of ZUPT on x: 1 and 3 (mean 2, sample std √2),
/// ROM 0.1 and 0.3 m → % ROM = mean(0.01, 0.03) / mean(0.1, 0.3) · 100 = 10.
fn recording() -> Recording {
    let mut scores = Vec::new();
    for (task, mae_cm, rom) in [(1, 1.0, 0.1), (2, 3.0, 0.3)] {
        for m in ["pos_zupt", "pos_opt"] {
            for axis in ["x", "y", "z", "norm"] {
                let k = if m == "pos_opt" { 0.5 } else { 1.0 };
                scores.push(json!({"row":"task","subject":9,"trial":"L1","task":task,"method":m,"axis":axis,
                    "mae_cm":k*mae_cm,"mae_m":k*mae_cm/100.0,"rom_m":rom,"residual_flag":false}));
            }
        }
    }
    scores.push(json!({"row":"skipped","task":2,"method":"pos_opt","reason":"phase <script>alert(1)</script> & \"x\""}));
    let mut reports = std::collections::BTreeMap::new();
    reports.insert(
        "align".into(),
        json!({"delay_s":1.25,"drift_ppm":-40.0,"drift_estimated":true,"peak_correlation":0.99,
               "pairing":{"decided":true,"norm_correlation":0.998},"imu_rate_hz":115.0,"mocap_rate_hz":100.0}),
    );
    reports.insert(
        "segment".into(),
        json!({"threshold_rad_s":0.15,"omega_max_rad_s":2.5,"corrections":[],"incomplete_tasks":[2],
               "tasks":[{"task":1,"onset_s":1.0,"offset_s":4.0,"phases":[{"phase":1,"onset_s":1.5,"offset_s":2.5}]},
                        {"task":2,"onset_s":5.0,"offset_s":8.0,"incomplete":true,"phases":[]}]}),
    );
    reports.insert(
        "zupt".into(),
        json!({"tasks":[{"task":1,"doubtful":true,"max_residual_velocity":0.1234,"rest_motion":0.004},
                        {"task":2,"skipped":"gap in task 2"}]}),
    );
    let t: Vec<f64> = (0..1000).map(|i| i as f64 * 0.01).collect();
    let omega: Vec<f64> = t.iter().map(|t| (t * 3.0).sin().abs()).collect();
    let tasks = (1..=2)
        .map(|task| {
            let tt: Vec<f64> = (0..400).map(|i| task as f64 * 4.0 + i as f64 * 0.01).collect();
            let r: Vec<Option<[f64; 3]>> = tt.iter().map(|t| Some([0.1 * t, 0.0, 0.05 * t])).collect();
            TaskData {
                task,
                phase: tt
                    .iter()
                    .enumerate()
                    .map(|(i, _)| Some(if (100..300).contains(&i) { 1 } else { 0 }))
                    .collect(),
                pos: vec![r.clone(), r.iter().map(|v| v.map(|v| [v[0] + 0.01, v[1], v[2]])).collect()],
                vel: vec![Some(vec![Some([0.1, 0.0, 0.05]); 400]), None],
                reference: r,
                t: tt,
            }
        })
        .collect();
    Recording {
        dir: "rec/ADL009DL1".into(),
        name: "ADL009DL1".into(),
        subject: Some("9".into()),
        trial: Some("L1".into()),
        reports,
        scores,
        outcomes: None,
        methods: vec!["pos_zupt".into(), "pos_opt".into()],
        t,
        omega,
        tasks,
        samples: 1000,
        unscored: false,
    }
}

fn svgs(html: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let mut rest = html;
    while let Some(a) = rest.find("<svg") {
        let b = rest[a..].find("</svg>").expect("closed svg") + a + 6;
        out.push(&rest[a..b]);
        rest = &rest[b..];
    }
    out
}

#[test]
fn escaping() {
    assert_eq!(esc("<a href=\"x\">&'</a>"), "&lt;a href=&quot;x&quot;&gt;&amp;&#39;&lt;/a&gt;");
    let rec = recording();
    let h = render_recording(
        &rec,
        &Options { title: Some("T <b>".into()), subtitle: Some("simulated & co".into()) },
    );
    assert!(!h.contains("<script>"), "the skip reason must be escaped");
    assert!(h.contains("phase &lt;script&gt;alert(1)&lt;/script&gt; &amp; &quot;x&quot;"));
    assert!(h.contains("<title>T &lt;b&gt;</title>") && h.contains("simulated &amp; co"));
}

#[test]
fn every_section_is_present_and_the_svg_is_well_formed() {
    let rec = recording();
    let h = render_recording(&rec, &Options { subtitle: Some("simulated".into()), ..Default::default() });
    for id in
        ["recording", "alignment", "segmentation", "errors", "flags", "outcomes", "tasks", "task1", "task2"]
    {
        assert!(h.contains(&format!("id=\"{id}\"")), "section {id} missing");
    }
    assert!(h.starts_with("<!DOCTYPE html>") && h.trim_end().ends_with("</html>"));
    let figs = svgs(&h);
    assert_eq!(figs.len(), 3, "Ω figure and one per task");
    for s in &figs {
        let doc = roxmltree::Document::parse(s).expect("well-formed SVG");
        assert_eq!(doc.root_element().tag_name().name(), "svg");
        assert!(
            doc.descendants().filter(|n| n.has_tag_name("polyline") || n.has_tag_name("path")).count() > 2
        );
    }
    // Units on the axes, method names in legends, the subtitle on the figures.
    for want in
        ["Ω (rad/s)", "time (s)", "position x (cm)", "speed (m/s)", "ZUPT", "optimised", "(simulated)"]
    {
        assert!(h.contains(want), "missing {want:?}");
    }
    // The whole page in the whole-HTML parser sense: no stray `<` from data.
    assert!(h.contains("No outcomes.ndjson"));
}

#[test]
fn error_table_matches_hand_values() {
    let rec = recording();
    let cells = error_cells(&rec);
    let (m, c) = &cells[0];
    assert_eq!(m, "pos_zupt");
    let x = c[0].expect("x cell");
    assert_eq!(x.n, 2);
    assert!((x.mean_cm - 2.0).abs() < 1e-12);
    assert!((x.std_cm - 2f64.sqrt()).abs() < 1e-12);
    assert!((x.pct - 10.0).abs() < 1e-9);
    let o = cells[1].1[3].expect("optimised norm");
    assert!((o.mean_cm - 1.0).abs() < 1e-12 && (o.pct - 5.0).abs() < 1e-9);
    let h = render_recording(&rec, &Options::default());
    assert!(h.contains("2.00 ± 1.41") && h.contains(">10.0<"));
}

#[test]
fn flags_name_stage_task_and_reason() {
    let rec = recording();
    let f = flags(&rec);
    assert!(f.iter().any(|(s, t, w)| s == "zupt" && *t == Some(2) && w.contains("gap in task 2")));
    assert!(f.iter().any(|(s, t, w)| s == "zupt"
        && *t == Some(1)
        && w.contains("doubtful (IMU only): residual velocity 0.123")));
    assert!(f.iter().any(|(s, t, w)| s == "segment" && t.is_none() && w.contains("incomplete tasks")));
    assert!(f.iter().any(|(s, _, w)| s == "segment" && w.starts_with("incomplete (")));
    assert!(f.iter().any(|(s, t, w)| s == "score" && *t == Some(2) && w.starts_with("skipped optimised")));
    assert_eq!(f.len(), 5, "{f:?}");
}

#[test]
fn outcomes_rows_of_the_agreed_schema_are_tabulated() {
    let mut rec = recording();
    rec.outcomes = Some(vec![
        json!({"recording":"ADL009DL1","task":1,"phase":null,"source":"ref","field":"ref_task","movement_time_s":3.0,
               "peak_speed_m_s":0.61,"mean_speed_m_s":0.2,"time_to_peak_pct":41.5,"movement_units":2,"sparc":-1.6,
               "ldlj":-7.1,"path_length_m":0.55,"rom_m":[0.2,0.05,null]}),
        json!({"recording":"ADL009DL1","task":1,"phase":2,"source":"ZUPT","field":"pos_zupt","movement_time_s":null}),
    ]);
    let h = render_recording(&rec, &Options::default());
    assert!(h.contains("whole task") && h.contains("<td>ZUPT</td>"));
    assert!(h.contains(">0.610<") && h.contains(">41.5<") && h.contains("20.0, 5.0, –"));
    assert!(!h.contains("No outcomes.ndjson"));
}

#[test]
fn index_links_each_report_relative_to_the_index() {
    let rec = recording();
    let h = render_index(std::slice::from_ref(&rec), Path::new("rec/index.html"), &Options::default());
    assert!(h.contains("href=\"ADL009DL1/report.html\""), "{h}");
    assert!(h.contains("1.00 (5.0 %)") && h.contains("2.00 (10.0 %)"));
    assert!(h.contains("class=\"bad\">5 ("));
    assert_eq!(relative(Path::new("/a/b/c/r.html"), Path::new("/a/x")), PathBuf::from("../b/c/r.html"));
}

#[test]
fn an_unscored_recording_says_so() {
    let mut rec = recording();
    rec.scores.clear();
    rec.methods.clear();
    rec.unscored = true;
    let h = render_recording(&rec, &Options::default());
    assert!(h.contains("No task was scored.") && h.contains("not scored: no scores.ndjson"));
}
