//! Number of movement units of a tangential speed profile, as defined for the drinking task
//! by Alt Murphy, Willén & Sunnerhagen 2011 (Phys Ther 91(2):275, "Kinematic variables
//! quantifying upper-extremity performance after stroke during reaching and drinking from a
//! glass") and restated in Alt Murphy et al. 2021 (J NeuroEng Rehabil, doi:10.1186/s12984-021-00895-3, Table 2) and
//! Lili et al. (bio-protocol 10774557): "one movement unit was defined as a difference
//! between a local minimum and next maximum that exceeded the amplitude limit of 20 mm/s,
//! minimum time between two subsequent peaks was set to 150 ms".
//!
//! Reading of that definition used here: scan the profile; keep the lowest speed seen since
//! the last counted peak (at the start, since the segment's first sample); at every local
//! maximum (`s[i−1] < s[i] ≥ s[i+1]`) count a unit when the maximum exceeds that minimum by
//! at least [`AMPLITUDE_M_S`] and lies at least [`MIN_PEAK_GAP_S`] after the last counted
//! peak; counting resets the minimum. A single bell-shaped reach gives one unit.

/// Amplitude limit between a local minimum and the next maximum (m/s): 20 mm/s.
pub const AMPLITUDE_M_S: f64 = 0.020;
/// Shortest time between two counted peaks (s): 150 ms.
pub const MIN_PEAK_GAP_S: f64 = 0.150;

/// Number of movement units of `speed` (m/s) sampled at `t` (s).
pub fn movement_units(t: &[f64], speed: &[f64]) -> usize {
    let n = speed.len();
    if n < 3 {
        return 0;
    }
    let mut units = 0;
    let mut low = speed[0];
    let mut last_peak: Option<f64> = None;
    for i in 1..n - 1 {
        low = low.min(speed[i]);
        let is_max = speed[i] > speed[i - 1] && speed[i] >= speed[i + 1];
        if !is_max || speed[i] - low < AMPLITUDE_M_S {
            continue;
        }
        if last_peak.is_some_and(|tp| t[i] - tp < MIN_PEAK_GAP_S) {
            continue;
        }
        units += 1;
        last_peak = Some(t[i]);
        low = speed[i];
    }
    units
}
