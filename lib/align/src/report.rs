//! The `--report` of `vicon-align` ([`Report`]) and its parts.

use serde::Serialize;

use super::{drift, gaps, pairing};

/// Frames left out of the output because the IMU does not cover them.
#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct Dropped {
    pub frames: usize,
    /// Mocap times of the first and last dropped frame (null when none).
    pub t_first: Option<f64>,
    pub t_last: Option<f64>,
}

impl Dropped {
    pub(crate) fn add(&mut self, t: f64) {
        self.frames += 1;
        self.t_first.get_or_insert(t);
        self.t_last = Some(t);
    }
}

/// One gap in the IMU clock.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ClockGap {
    /// IMU time of the last sample before the gap, and the same instant on the mocap clock.
    pub t_imu: f64,
    pub t_mocap: f64,
    /// Interval between the samples around the gap (s).
    pub dt_s: f64,
}

/// What the markers needed.
#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct MarkerReport {
    /// Per marker (cluster and origin): gaps filled and left.
    pub gaps: std::collections::BTreeMap<String, gaps::FillStats>,
    /// Frames dropped (null) because a valid run between long gaps was too short to filter.
    pub frames_too_short: usize,
    pub max_gap_frames: usize,
}

/// The `--report` file.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// Time to add to IMU timestamps (after the drift factor) to put them on the mocap
    /// clock: `t_mocap = t_imu · (1 + drift_ppm·1e-6) + delay_s`.
    pub delay_s: f64,
    pub drift_ppm: f64,
    pub drift_estimated: bool,
    /// Lowest peak correlation over the final windows.
    pub peak_correlation: f64,
    pub wide_search: drift::WideSearch,
    pub windows: Vec<drift::WindowFit>,
    /// Whether the mocap is this IMU's trial: the angular velocities over the whole overlap
    /// ([`crate::pairing`]).
    pub pairing: pairing::Pairing,
    /// `--mount`: the IMU-to-cluster rotation applied to `ref_q` and `ref_gyr` (`[w, x, y, z]`,
    /// cluster-frame vectors into the sensor frame), or null (not asked, or not determined).
    pub mount_q: Option<[f64; 4]>,
    pub mocap_source: &'static str,
    pub mocap_rate_hz: f64,
    pub imu_rate_hz: f64,
    pub filter: Option<FilterReport>,
    pub markers: Option<MarkerReport>,
    /// Mocap frames read, written (those the IMU covers) and left out before / after.
    pub frames_in: usize,
    pub frames_out: usize,
    pub dropped_before: Dropped,
    pub dropped_after: Dropped,
    /// Frames without a reference pose (`ref_q` null) among those written.
    pub frames_without_ref: usize,
    pub imu_records_in: usize,
    /// IMU gaps (dropped packets): threshold, count, the first 100, and the written frames
    /// that fall inside one (`gap: true`).
    pub imu_gap_threshold_s: f64,
    pub imu_gaps: usize,
    pub imu_gap_list: Vec<ClockGap>,
    pub gap_frames: usize,
    /// Written frames with `sat: true`.
    pub sat_frames: usize,
}

#[derive(Debug, Clone, Serialize)]
pub struct FilterReport {
    pub kind: &'static str,
    pub order: usize,
    pub cutoff_hz: f64,
    /// forward-backward (filtfilt): order doubles, magnitude squared, no phase lag.
    pub effective_order: usize,
}
