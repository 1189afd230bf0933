//! Agreement of each method's outcomes with the reference's over a cohort of outcome rows:
//! Bland & Altman 1986 (Lancet 327(8476):307, "Statistical methods for assessing agreement
//! between two methods of clinical measurement"): for the pairs (IMU, mocap) of one outcome
//! on the same recording, task and segment, the differences dᵢ = IMU − mocap give the bias
//! d̄ = mean dᵢ and the 95 % limits of agreement d̄ ± 1.96 s_d, s_d the sample standard
//! deviation (n − 1). Pairs with a null on either side are left out and counted.

use std::collections::BTreeMap;

use serde::Serialize;

use super::{OutcomeRow, SCALARS};

/// Agreement of one outcome and method.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Agreement {
    pub outcome: String,
    pub unit: String,
    pub method: String,
    /// Segment: `None` for whole tasks, else the phase.
    pub phase: Option<i64>,
    /// Pairs compared, and pairs with a null on either side.
    pub n: usize,
    pub n_null: usize,
    pub ref_mean: Option<f64>,
    pub method_mean: Option<f64>,
    pub bias: Option<f64>,
    pub sd: Option<f64>,
    pub loa_low: Option<f64>,
    pub loa_high: Option<f64>,
}

/// The (mocap, method) pairs of one outcome for one method and segment.
pub fn pairs(
    rows: &[OutcomeRow],
    method: &str,
    phase: Option<i64>,
    outcome: &str,
) -> (Vec<(f64, f64)>, usize) {
    let key = |r: &OutcomeRow| (r.recording.clone(), r.task);
    let refs: BTreeMap<_, &OutcomeRow> =
        rows.iter().filter(|r| r.source == "ref" && r.phase == phase).map(|r| (key(r), r)).collect();
    let mut out = Vec::new();
    let mut nulls = 0;
    for r in rows.iter().filter(|r| r.source == method && r.phase == phase) {
        let Some(rf) = refs.get(&key(r)) else { continue };
        match (rf.get(outcome), r.get(outcome)) {
            (Some(a), Some(b)) => out.push((a, b)),
            _ => nulls += 1,
        }
    }
    (out, nulls)
}

fn mean(v: impl Iterator<Item = f64> + Clone) -> Option<f64> {
    let n = v.clone().count();
    (n > 0).then(|| v.sum::<f64>() / n as f64)
}

/// Bland–Altman bias, SD and limits of the differences b − a of `pairs` (a, b).
pub fn bland_altman(pairs: &[(f64, f64)]) -> (Option<f64>, Option<f64>, Option<f64>, Option<f64>) {
    let d = pairs.iter().map(|(a, b)| b - a);
    let bias = mean(d.clone());
    let sd = match bias {
        Some(m) if pairs.len() > 1 => {
            Some((d.map(|x| (x - m).powi(2)).sum::<f64>() / (pairs.len() - 1) as f64).sqrt())
        }
        _ => None,
    };
    let loa = |s: f64| bias.zip(sd).map(|(m, sd)| m + s * 1.96 * sd);
    (bias, sd, loa(-1.0), loa(1.0))
}

/// Methods of the rows in first-seen order (every source but `ref`).
pub fn methods(rows: &[OutcomeRow]) -> Vec<String> {
    let mut m: Vec<String> = Vec::new();
    for r in rows {
        if r.source != "ref" && !m.contains(&r.source) {
            m.push(r.source.clone());
        }
    }
    m
}

/// Agreement of every outcome and method on the segment `phase`.
pub fn agreement(rows: &[OutcomeRow], phase: Option<i64>) -> Vec<Agreement> {
    let mut out = Vec::new();
    for (outcome, unit) in SCALARS {
        for m in methods(rows) {
            let (p, n_null) = pairs(rows, &m, phase, outcome);
            let (bias, sd, loa_low, loa_high) = bland_altman(&p);
            out.push(Agreement {
                outcome: outcome.to_owned(),
                unit: unit.to_owned(),
                method: m.clone(),
                phase,
                n: p.len(),
                n_null,
                ref_mean: mean(p.iter().map(|x| x.0)),
                method_mean: mean(p.iter().map(|x| x.1)),
                bias,
                sd,
                loa_low,
                loa_high,
            });
        }
    }
    out
}

/// 3 significant decimals below 10, fewer above; never `-0.000`; a true minus sign.
fn f(v: Option<f64>) -> String {
    let s = match v {
        Some(x) if x.abs() >= 100.0 => format!("{x:.0}"),
        Some(x) if x.abs() >= 10.0 => format!("{x:.1}"),
        Some(x) => format!("{x:.3}"),
        None => return "–".into(),
    };
    let s = if s.trim_start_matches('-').chars().all(|c| c == '0' || c == '.') {
        s.trim_start_matches('-').to_owned()
    } else {
        s
    };
    s.replace('-', "−")
}

/// Markdown table of [`agreement`] rows.
pub fn markdown(a: &[Agreement], subtitle: Option<&str>) -> String {
    let seg = match a.first().and_then(|x| x.phase) {
        None => "whole tasks".to_owned(),
        Some(k) => format!("phase {k}"),
    };
    let mut s = format!(
        "Agreement of the outcomes with the mocap reference ({seg}): Bland–Altman bias (method − mocap) and 95 % limits of agreement (bias ± 1.96 SD){}.\n\n",
        subtitle.map(|t| format!("; {t}")).unwrap_or_default()
    );
    s.push_str("| outcome | unit | method | n | mocap mean | method mean | bias | 95 % LoA |\n");
    s.push_str("|---|---|---|--:|--:|--:|--:|--:|\n");
    for r in a {
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} to {} |\n",
            r.outcome,
            r.unit,
            r.method,
            r.n,
            f(r.ref_mean),
            f(r.method_mean),
            f(r.bias),
            f(r.loa_low),
            f(r.loa_high)
        ));
    }
    s
}
