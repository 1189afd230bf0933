//! Movement time, peak and mean hand speed and time to peak speed of one segment (the
//! drinking-task kinematics of Alt Murphy et al. 2006, J NeuroEng Rehabil 3:18, and 2011,
//! Phys Ther 91(2):275: movement time per phase, peak tangential velocity of the hand,
//! time to peak velocity as % of the phase).

/// Movement time (s): last minus first sample time of the segment.
pub fn movement_time_s(t: &[f64]) -> f64 {
    match (t.first(), t.last()) {
        (Some(a), Some(b)) if t.len() > 1 => b - a,
        _ => f64::NAN,
    }
}

/// Peak speed (m/s) and the index where it occurs (the first of equal maxima).
pub fn peak(speed: &[f64]) -> (f64, Option<usize>) {
    let mut best: (f64, Option<usize>) = (f64::NAN, None);
    for (i, &s) in speed.iter().enumerate() {
        if best.1.is_none() || s > best.0 {
            best = (s, Some(i));
        }
    }
    best
}

/// Time average of the speed (m/s): trapezoid ∫ s dt / movement time.
pub fn mean_speed_m_s(t: &[f64], speed: &[f64]) -> f64 {
    let area: f64 =
        t.windows(2).zip(speed.windows(2)).map(|(t, s)| 0.5 * (s[0] + s[1]) * (t[1] - t[0])).sum();
    area / movement_time_s(t)
}

/// Time from the segment's start to its peak speed, % of the movement time.
pub fn time_to_peak_pct(t: &[f64], speed: &[f64]) -> f64 {
    match peak(speed).1 {
        Some(i) => (t[i] - t[0]) / movement_time_s(t) * 100.0,
        None => f64::NAN,
    }
}
