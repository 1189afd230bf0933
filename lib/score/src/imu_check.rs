//! The IMU's own verdict on each task, carried from `zupt --report` into the score rows
//! (issue 18 item 5): `zupt` names a task `doubtful` when the hand still moved beside a
//! phase bound or the velocity left at a phase's end is too large (docs/zupt.md, "Residual
//! check"). The mocap's verdict (the reference speed outside the phases, [`super::residual`])
//! is only available where there is mocap; this one is there on every patient recording, so
//! the table names the tasks it doubts beside their errors instead of leaving them out.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use serde::{Deserialize, Serialize};

use imutraj_core::error::{Error, Result};

/// The fields `score --zupt-report` appends to a task row; absent without the flag.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct ImuCheck {
    /// zupt named the task doubtful.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub imu_doubtful: Option<bool>,
    /// zupt's largest residual velocity at a dynamic phase's end, m/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub imu_residual_mps: Option<f64>,
    /// zupt's largest velocity change in the static samples beside a phase bound, m/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub imu_rest_motion_mps: Option<f64>,
}

#[derive(Deserialize)]
struct ZuptTask {
    task: Option<i64>,
    #[serde(default)]
    doubtful: bool,
    max_residual_velocity: Option<f64>,
    #[serde(default)]
    rest_motion: Option<f64>,
}

#[derive(Deserialize)]
struct ZuptReport {
    tool: String,
    tasks: Vec<ZuptTask>,
}

/// Per task label, zupt's verdict, read from a `zupt --report` file.
pub fn read(path: &Path) -> Result<BTreeMap<i64, ImuCheck>> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| Error::data(format!("{name}: {e}")))?;
    let rep: ZuptReport = serde_json::from_str(&text).map_err(|e| {
        Error::data(format!("{name}: not a zupt report ({e}); --zupt-report takes `zupt --report` files"))
    })?;
    if rep.tool != "zupt" {
        return Err(Error::data(format!("{name}: a report of `{}`, not of zupt (--zupt-report)", rep.tool)));
    }
    Ok(rep
        .tasks
        .into_iter()
        .filter_map(|t| {
            let c = ImuCheck {
                imu_doubtful: Some(t.doubtful),
                imu_residual_mps: t.max_residual_velocity,
                imu_rest_motion_mps: t.rest_motion,
            };
            t.task.map(|k| (k, c))
        })
        .collect())
}

/// The table's line: how many tasks zupt doubts, and which, with their residual.
pub fn section(checks: &[(String, i64, ImuCheck)]) -> String {
    let judged: Vec<_> = checks.iter().filter(|c| c.2.imu_doubtful.is_some()).collect();
    if judged.is_empty() {
        return String::new();
    }
    let doubtful: Vec<String> = judged
        .iter()
        .filter(|c| c.2.imu_doubtful == Some(true))
        .map(|(input, task, c)| {
            let r = c.imu_residual_mps.map_or("–".into(), |v| format!("{v:.3}"));
            let m = c.imu_rest_motion_mps.map_or("–".into(), |v| format!("{v:.3}"));
            format!("{} task {task} ({r} / {m} m/s)", short(input))
        })
        .collect();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\nIMU check (zupt --report, no mocap): {} of {} tasks doubtful{}{}.",
        doubtful.len(),
        judged.len(),
        if doubtful.is_empty() { "" } else { " (residual / rest motion): " },
        doubtful.join(", ")
    );
    s
}

/// The recording's directory name when the input is `…/NAME/trajectories.ndjson`.
fn short(input: &str) -> &str {
    let p = Path::new(input);
    p.parent().and_then(|d| d.file_name()).and_then(|n| n.to_str()).unwrap_or(input)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_a_zupt_report_and_lists_the_doubtful() {
        let dir = std::env::temp_dir().join(format!("imu_check_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("zupt.json");
        std::fs::write(
            &f,
            r#"{"tool":"zupt","tasks":[{"task":1,"doubtful":false,"max_residual_velocity":0.01,"rest_motion":0.004},
               {"task":2,"doubtful":true,"max_residual_velocity":0.12,"rest_motion":0.005},
               {"task":null,"doubtful":true,"max_residual_velocity":null}]}"#,
        )
        .unwrap();
        let m = read(&f).unwrap();
        assert_eq!(m.len(), 2);
        assert_eq!(m[&2].imu_doubtful, Some(true));
        assert_eq!(m[&1].imu_residual_mps, Some(0.01));
        let rows: Vec<_> = m.iter().map(|(k, c)| ("r/S1/trajectories.ndjson".to_string(), *k, *c)).collect();
        let s = section(&rows);
        assert!(s.contains("1 of 2 tasks doubtful"), "{s}");
        assert!(s.contains("S1 task 2 (0.120 / 0.005 m/s)"), "{s}");
        std::fs::write(&f, r#"{"tool":"orient","tasks":[]}"#).unwrap();
        assert!(read(&f).unwrap_err().to_string().contains("not of zupt"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
