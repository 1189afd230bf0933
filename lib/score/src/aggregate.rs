//! Aggregation of per-task errors by subject, trial or task number: mean and sample
//! standard deviation (n − 1, MATLAB `std`) over the tasks of each group, per method and
//! axis, plus the pooled group `all`. The final-displacement error is aggregated as its
//! absolute value (a signed mean would let errors of opposite sign cancel).

use serde::Serialize;
use serde_json::Value;

use super::errors::{AXES, Label, Method, TaskRow};
use super::stats::{mean, std};

/// What to group the tasks by.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum By {
    Subject,
    Trial,
    Task,
}

impl By {
    pub fn name(self) -> &'static str {
        match self {
            By::Subject => "subject",
            By::Trial => "trial",
            By::Task => "task",
        }
    }

    /// Parse `subject`, `trial` or `task`.
    pub fn parse(s: &str) -> Option<By> {
        match s {
            "subject" => Some(By::Subject),
            "trial" => Some(By::Trial),
            "task" => Some(By::Task),
            _ => None,
        }
    }

    fn label(self, r: &TaskRow) -> Label {
        match self {
            By::Subject => r.subject.clone(),
            By::Trial => r.trial.clone(),
            By::Task => Label(Some(Value::from(r.task))),
        }
    }
}

/// Mean ± std of one method on one axis over the tasks of one group.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    pub row: &'static str,
    /// `subject`, `trial`, `task` or `all`.
    pub by: &'static str,
    /// The group's label (`null` for `all`).
    pub group: Label,
    pub method: String,
    pub axis: &'static str,
    pub n_tasks: usize,
    pub mae_cm_mean: Option<f64>,
    pub mae_cm_std: Option<f64>,
    /// Over the tasks whose range of motion on the axis is not zero.
    pub mae_pct_mean: Option<f64>,
    pub mae_pct_std: Option<f64>,
    pub final_abs_cm_mean: Option<f64>,
    pub final_abs_cm_std: Option<f64>,
    pub final_pct_mean: Option<f64>,
    pub final_pct_std: Option<f64>,
}

fn summary(by: &'static str, group: Label, method: &str, axis: &'static str, rows: &[&TaskRow]) -> Summary {
    let mae: Vec<f64> = rows.iter().map(|r| r.mae_cm).collect();
    let pct: Vec<f64> = rows.iter().filter_map(|r| r.mae_pct).collect();
    let fin: Vec<f64> = rows.iter().map(|r| r.final_cm.abs()).collect();
    let fpct: Vec<f64> = rows.iter().filter_map(|r| r.final_pct).collect();
    Summary {
        row: "summary",
        by,
        group,
        method: method.to_owned(),
        axis,
        n_tasks: rows.len(),
        mae_cm_mean: mean(&mae),
        mae_cm_std: std(&mae),
        mae_pct_mean: mean(&pct),
        mae_pct_std: std(&pct),
        final_abs_cm_mean: mean(&fin),
        final_abs_cm_std: std(&fin),
        final_pct_mean: mean(&fpct),
        final_pct_std: std(&fpct),
    }
}

/// Groups of `by` (sorted: integers numerically, then strings, then unlabelled), each
/// with every method × axis, followed by the pooled `all` rows. With `by = None` only the
/// `all` rows.
pub fn aggregate(rows: &[TaskRow], methods: &[Method], by: Option<By>) -> Vec<Summary> {
    let mut out = Vec::new();
    if let Some(b) = by {
        let mut groups: Vec<Label> = Vec::new();
        for r in rows {
            let l = b.label(r);
            if !groups.contains(&l) {
                groups.push(l);
            }
        }
        groups.sort_by_key(|l| l.sort_key());
        for g in groups {
            for m in methods {
                for axis in AXES {
                    let sel: Vec<&TaskRow> = rows
                        .iter()
                        .filter(|r| r.method == m.field && r.axis == axis && b.label(r) == g)
                        .collect();
                    out.push(summary(b.name(), g.clone(), &m.field, axis, &sel));
                }
            }
        }
    }
    for m in methods {
        for axis in AXES {
            let sel: Vec<&TaskRow> = rows.iter().filter(|r| r.method == m.field && r.axis == axis).collect();
            out.push(summary("all", Label(None), &m.field, axis, &sel));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(subject: i64, task: i64, axis: &'static str, mae_cm: f64, rom_m: f64, final_cm: f64) -> TaskRow {
        TaskRow {
            row: "task".into(),
            input: "in".into(),
            subject: Label(Some(Value::from(subject))),
            trial: Label(Some(Value::from(1))),
            task,
            reference: "ref_task".into(),
            method: "pos_zupt".into(),
            axis: axis.into(),
            n: 10,
            n_ref_null: 0,
            t_start: 0.0,
            t_end: 1.0,
            mae_m: mae_cm / 100.0,
            mae_cm,
            rom_m,
            mae_pct: (rom_m > 0.0).then(|| mae_cm / (rom_m * 100.0) * 100.0),
            final_m: final_cm / 100.0,
            final_cm,
            final_pct: (rom_m > 0.0).then(|| final_cm.abs() / (rom_m * 100.0) * 100.0),
        }
    }

    #[test]
    fn groups_and_pooled_rows() {
        let rows = vec![
            row(2, 1, "x", 1.0, 0.1, -2.0),
            row(2, 2, "x", 3.0, 0.1, 2.0),
            row(1, 1, "x", 5.0, 0.0, 1.0),
            row(1, 2, "x", 7.0, 0.2, -1.0),
        ];
        let m = [Method::parse("pos_zupt").unwrap()];
        let s = aggregate(&rows, &m, Some(By::Subject));
        let x: Vec<&Summary> = s.iter().filter(|r| r.axis == "x").collect();
        assert_eq!(x.len(), 3);
        assert_eq!((x[0].group.text(), x[1].group.text(), x[2].by), ("1".into(), "2".into(), "all"));
        // subject 1: mae 5, 7 → mean 6, std √2; pct only where the range is not zero: 7/20
        assert_eq!(x[0].mae_cm_mean, Some(6.0));
        assert!((x[0].mae_cm_std.unwrap() - 2f64.sqrt()).abs() < 1e-12);
        assert!((x[0].mae_pct_mean.unwrap() - 35.0).abs() < 1e-12);
        assert_eq!(x[0].mae_pct_std, None);
        // subject 2: |final| = 2, 2 → mean 2, std 0 (signs do not cancel)
        assert_eq!((x[1].final_abs_cm_mean, x[1].final_abs_cm_std), (Some(2.0), Some(0.0)));
        // all: mae 1,3,5,7 → mean 4, std 2.5819888974716112 (numpy std ddof=1)
        assert_eq!(x[2].n_tasks, 4);
        assert!((x[2].mae_cm_std.unwrap() - 2.581_988_897_471_611).abs() < 1e-12);
        // y has no rows: zero tasks, no mean, but the row is there
        let y = s.iter().find(|r| r.axis == "y" && r.by == "all").unwrap();
        assert_eq!((y.n_tasks, y.mae_cm_mean), (0, None));
        let t = aggregate(&rows, &m, Some(By::Task));
        assert_eq!(t.iter().filter(|r| r.axis == "x" && r.by == "task").count(), 2);
    }
}
