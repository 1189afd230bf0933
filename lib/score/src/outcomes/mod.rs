//! Clinical outcomes of the drinking task per task and per phase (project issue 21 item 2),
//! from any position field of a trajectories stream, so that the IMU estimates and the mocap
//! reference are described by the same numbers and can be compared (`agreement`).
//!
//! Segments: the whole task (`phase` null in the row: from the first to the last sample of
//! its dynamic phases 1–4, the drinking task's total movement time; the whole task when the
//! stream has no phases) and each phase 1–4 (reach, to mouth, return bottle, return hand;
//! docs/schema.md `phase`) from its first to its last sample. The kinematics are computed
//! once per task ([`kinematics`]) and then cut, so the phases carry no filter edge effects.
//!
//! Outcomes of one segment and where each is defined: movement time, peak and mean speed,
//! time to peak speed ([`speed`]), movement units ([`movement_units`]), SPARC ([`sparc`]),
//! log dimensionless jerk ([`ldlj`]), path length and range of motion ([`path`]).
//! `docs/outcomes.md` lists them with their citations.

pub mod agreement;
pub mod kinematics;
pub mod ldlj;
pub mod movement_units;
pub mod path;
pub mod sparc;
pub mod speed;
mod stream;
pub mod tool;

#[cfg(test)]
mod tests;

use serde::{Deserialize, Serialize};

pub use stream::{OutcomeOptions, Source, read_outcomes};

/// One row: the outcomes of one task × segment × source (the schema agreed in
/// /work/notes/outcomes-schema.md, docs/schema.md "Outcomes rows"). Non-finite values are
/// `null`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OutcomeRow {
    pub recording: String,
    pub task: i64,
    /// 1–4, or `None` for the whole task.
    pub phase: Option<i64>,
    /// `ref` for the reference, else the method's label.
    pub source: String,
    /// The stream field the positions came from.
    pub field: String,
    pub movement_time_s: Option<f64>,
    pub peak_speed_m_s: Option<f64>,
    pub mean_speed_m_s: Option<f64>,
    pub time_to_peak_pct: Option<f64>,
    pub movement_units: Option<u64>,
    pub sparc: Option<f64>,
    pub ldlj: Option<f64>,
    pub path_length_m: Option<f64>,
    pub rom_m: Option<[Option<f64>; 3]>,
}

/// Outcomes of one segment (NaN where undefined).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcomes {
    pub movement_time_s: f64,
    pub peak_speed_m_s: f64,
    pub mean_speed_m_s: f64,
    pub time_to_peak_pct: f64,
    pub movement_units: f64,
    pub sparc: f64,
    pub ldlj: f64,
    pub path_length_m: f64,
    pub rom_m: [f64; 3],
}

impl Outcomes {
    pub const NAN: Outcomes = Outcomes {
        movement_time_s: f64::NAN,
        peak_speed_m_s: f64::NAN,
        mean_speed_m_s: f64::NAN,
        time_to_peak_pct: f64::NAN,
        movement_units: f64::NAN,
        sparc: f64::NAN,
        ldlj: f64::NAN,
        path_length_m: f64::NAN,
        rom_m: [f64::NAN; 3],
    };
}

/// Names of the scalar outcomes in row order, with their units (for tables and figures).
pub const SCALARS: [(&str, &str); 11] = [
    ("movement_time_s", "s"),
    ("peak_speed_m_s", "m/s"),
    ("mean_speed_m_s", "m/s"),
    ("time_to_peak_pct", "%"),
    ("movement_units", "–"),
    ("sparc", "–"),
    ("ldlj", "–"),
    ("path_length_m", "m"),
    ("rom_x_m", "m"),
    ("rom_y_m", "m"),
    ("rom_z_m", "m"),
];

impl OutcomeRow {
    /// The value of a [`SCALARS`] name.
    pub fn get(&self, name: &str) -> Option<f64> {
        let rom = |k: usize| self.rom_m.and_then(|r| r[k]);
        match name {
            "movement_time_s" => self.movement_time_s,
            "peak_speed_m_s" => self.peak_speed_m_s,
            "mean_speed_m_s" => self.mean_speed_m_s,
            "time_to_peak_pct" => self.time_to_peak_pct,
            "movement_units" => self.movement_units.map(|n| n as f64),
            "sparc" => self.sparc,
            "ldlj" => self.ldlj,
            "path_length_m" => self.path_length_m,
            "rom_x_m" => rom(0),
            "rom_y_m" => rom(1),
            "rom_z_m" => rom(2),
            _ => None,
        }
    }

    /// CSV header (rom_m flattened).
    pub const CSV_HEADER: &'static str = "recording,task,phase,source,field,movement_time_s,peak_speed_m_s,\
mean_speed_m_s,time_to_peak_pct,movement_units,sparc,ldlj,path_length_m,rom_x_m,rom_y_m,rom_z_m";

    /// One CSV line (empty cells for null; text quoted when it needs to be).
    pub fn csv(&self) -> String {
        let num = |v: Option<f64>| v.map(|x| format!("{x}")).unwrap_or_default();
        let text = |s: &str| {
            if s.contains([',', '"', '\n']) {
                format!("\"{}\"", s.replace('"', "\"\""))
            } else {
                s.to_owned()
            }
        };
        let mut cells = vec![
            text(&self.recording),
            self.task.to_string(),
            self.phase.map(|p| p.to_string()).unwrap_or_default(),
            text(&self.source),
            text(&self.field),
        ];
        for (name, _) in SCALARS {
            cells.push(num(self.get(name)));
        }
        cells.join(",")
    }
}

fn fin(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

impl Outcomes {
    pub fn row(
        &self,
        recording: &str,
        task: i64,
        phase: Option<i64>,
        source: &str,
        field: &str,
    ) -> OutcomeRow {
        OutcomeRow {
            recording: recording.to_owned(),
            task,
            phase,
            source: source.to_owned(),
            field: field.to_owned(),
            movement_time_s: fin(self.movement_time_s),
            peak_speed_m_s: fin(self.peak_speed_m_s),
            mean_speed_m_s: fin(self.mean_speed_m_s),
            time_to_peak_pct: fin(self.time_to_peak_pct),
            movement_units: fin(self.movement_units).map(|n| n.round() as u64),
            sparc: fin(self.sparc),
            ldlj: fin(self.ldlj),
            path_length_m: fin(self.path_length_m),
            rom_m: Some(self.rom_m.map(fin)),
        }
    }
}

/// Outcomes of the samples `range` of a task's kinematics.
pub fn segment_outcomes(k: &kinematics::Kinematics, range: std::ops::Range<usize>) -> Outcomes {
    if range.len() < 2 {
        return Outcomes::NAN;
    }
    let t = &k.t[range.clone()];
    let s = &k.speed[range.clone()];
    let (peak, _) = speed::peak(s);
    Outcomes {
        movement_time_s: speed::movement_time_s(t),
        peak_speed_m_s: peak,
        mean_speed_m_s: speed::mean_speed_m_s(t, s),
        time_to_peak_pct: speed::time_to_peak_pct(t, s),
        movement_units: movement_units::movement_units(t, s) as f64,
        sparc: sparc::sparc(s, 1.0 / kinematics::median_dt(t)),
        ldlj: ldlj::ldlj(t, &k.jerk[range.clone()], peak),
        path_length_m: path::path_length_m(&k.pos_f[range.clone()]),
        rom_m: path::rom_m(&k.pos[range]),
    }
}

/// The segments of a task: `(None, whole-task range)` then `(Some(k), range of phase k)` for
/// k = 1..4 (an empty range when the phase is absent).
pub fn segments(phase: &[Option<i64>]) -> Vec<(Option<i64>, std::ops::Range<usize>)> {
    let span = |pred: &dyn Fn(i64) -> bool| {
        let first = phase.iter().position(|p| p.is_some_and(pred));
        let last = phase.iter().rposition(|p| p.is_some_and(pred));
        match (first, last) {
            (Some(a), Some(b)) => a..b + 1,
            _ => 0..0,
        }
    };
    let dynamic = span(&|p| (1..=4).contains(&p));
    let whole = if dynamic.is_empty() { 0..phase.len() } else { dynamic };
    let mut out = vec![(None, whole)];
    for k in 1..=4 {
        out.push((Some(k), span(&|p| p == k)));
    }
    out
}
