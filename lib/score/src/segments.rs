//! `score segments`: a segmentation against the true segments (the simulator's truth).
//!
//! Both streams number their segments (slides, tasks): a segment is the set of samples
//! with the same non-null label. Segments are paired by label; the errors are
//! start_est − start_true and end_est − end_true (first and last sample), in seconds and
//! in samples of the truth's median interval. A label present on one side only is listed.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Serialize;

use imutraj_core::cli;
use imutraj_core::error::{Error, Result};
use imutraj_core::schema;
use imutraj_math::median;

#[derive(Debug, Clone)]
pub struct SegmentOptions {
    pub truth: PathBuf,
    /// Label field of the input (default `movement`) and of the truth (default `task`).
    pub field: String,
    pub truth_field: String,
    /// The input is on the IMU clock: map its `t` onto the truth's (mocap) clock with this
    /// vicon-align report (`t_mocap = t·(1 + drift_ppm·1e-6) + delay_s`) and count errors in
    /// the input's own samples.
    pub clock: Option<PathBuf>,
}

#[derive(Debug, Serialize)]
pub struct SegmentRow {
    pub label: i64,
    pub start_err_s: f64,
    pub end_err_s: f64,
    pub start_err_samples: f64,
    pub end_err_samples: f64,
}

#[derive(Debug, Serialize)]
pub struct SegmentSummary {
    pub input: String,
    pub segments_est: usize,
    pub segments_true: usize,
    pub paired: usize,
    pub only_est: Vec<i64>,
    pub only_true: Vec<i64>,
    pub sample_interval_s: f64,
    pub start_err_samples: [f64; 2],
    pub end_err_samples: [f64; 2],
    pub max_abs_err_samples: f64,
    pub rows: Vec<SegmentRow>,
}

/// First and last `t` of every labelled segment.
fn spans(path: Option<&Path>, field: &str, map: (f64, f64)) -> Result<(BTreeMap<i64, [f64; 2]>, f64)> {
    let mut r = cli::reader(path)?;
    let mut m: BTreeMap<i64, [f64; 2]> = BTreeMap::new();
    let mut steps = Vec::new();
    let mut last = None;
    while let Some(rec) = r.next_record()? {
        let t = rec.f64(schema::T).map_err(|e| r.err(e))? * map.0 + map.1;
        if let Some(p) = last {
            steps.push(t - p);
        }
        last = Some(t);
        if let Some(k) = rec.get::<i64>(field).map_err(|e| r.err(e))? {
            m.entry(k).and_modify(|s| s[1] = t).or_insert([t, t]);
        }
    }
    let dt = median::upper(&mut steps).unwrap_or(f64::NAN);
    Ok((m, dt))
}

pub fn compare(input: Option<&Path>, opt: &SegmentOptions) -> Result<SegmentSummary> {
    let map = match &opt.clock {
        Some(path) => {
            let v: serde_json::Value = cli::read_json(path)?;
            let name = path.display().to_string();
            let num = |k: &str| {
                v.get(k)
                    .and_then(|x| x.as_f64())
                    .ok_or_else(|| Error::data_in(&name, format!("no number `{k}`")))
            };
            (1.0 + num("drift_ppm")? * 1e-6, num("delay_s")?)
        }
        None => (1.0, 0.0),
    };
    let (est, dt_est) = spans(input, &opt.field, map)?;
    let (tru, dt_true) = spans(Some(&opt.truth), &opt.truth_field, (1.0, 0.0))?;
    let dt = if opt.clock.is_some() { dt_est } else { dt_true };
    if tru.is_empty() {
        return Err(Error::data_in(
            opt.truth.display().to_string(),
            format!("no sample has a `{}` label", opt.truth_field),
        ));
    }
    let mut rows = Vec::new();
    for (k, e) in &est {
        if let Some(t) = tru.get(k) {
            let (ds, de) = (e[0] - t[0], e[1] - t[1]);
            rows.push(SegmentRow {
                label: *k,
                start_err_s: ds,
                end_err_s: de,
                start_err_samples: (ds / dt * 1e6).round() / 1e6,
                end_err_samples: (de / dt * 1e6).round() / 1e6,
            });
        }
    }
    let range = |f: &dyn Fn(&SegmentRow) -> f64| {
        rows.iter().map(f).fold([f64::INFINITY, f64::NEG_INFINITY], |a, x| [a[0].min(x), a[1].max(x)])
    };
    let s = range(&|r| r.start_err_samples);
    let e = range(&|r| r.end_err_samples);
    Ok(SegmentSummary {
        input: input.map_or("<stdin>".into(), |p| p.display().to_string()),
        segments_est: est.len(),
        segments_true: tru.len(),
        paired: rows.len(),
        only_est: est.keys().filter(|k| !tru.contains_key(k)).copied().collect(),
        only_true: tru.keys().filter(|k| !est.contains_key(k)).copied().collect(),
        sample_interval_s: dt,
        start_err_samples: s,
        end_err_samples: e,
        max_abs_err_samples: [s[0], s[1], e[0], e[1]].iter().fold(0.0f64, |m, x| m.max(x.abs())),
        rows,
    })
}

/// One Markdown row per input: segments found/true, error ranges in samples.
pub fn markdown(rows: &[(String, SegmentSummary)]) -> String {
    use imutraj_core::table::{Align::*, Table};
    let mut t = Table::new([
        ("run", Left),
        ("segments found", Right),
        ("true", Right),
        ("paired", Right),
        ("start error (samples)", Right),
        ("end error (samples)", Right),
        ("max \\|error\\| (samples)", Right),
    ]);
    for (name, r) in rows {
        t.row(vec![
            name.clone(),
            r.segments_est.to_string(),
            r.segments_true.to_string(),
            r.paired.to_string(),
            format!("{:+.0} … {:+.0}", r.start_err_samples[0], r.start_err_samples[1]),
            format!("{:+.0} … {:+.0}", r.end_err_samples[0], r.end_err_samples[1]),
            format!("{:.0}", r.max_abs_err_samples),
        ]);
    }
    t.render()
}
