//! The one rule for a time gap (dropped packets), shared by vicon-align (IMU clock gaps,
//! `gap: true` on the frames inside one) and dynamos-segment (`time_gaps` in its report).
//!
//! A gap is a step between two consecutive samples longer than a factor times the median
//! step ([`crate::median::upper`] of the steps): `t[i + 1] − t[i] > factor · median`. The
//! factor is the stage's own (vicon-align `--gap-factor`, 1.5; dynamos-segment 3).

/// The gap threshold of one stream: `factor · median_step_s` (s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GapRule {
    /// Steps strictly longer than this are gaps (s).
    pub threshold_s: f64,
}

impl GapRule {
    /// The rule for a stream whose median step is `median_step_s` (s).
    pub fn new(factor: f64, median_step_s: f64) -> Self {
        GapRule { threshold_s: factor * median_step_s }
    }

    /// Whether a step of `dt_s` (s) between consecutive samples is a gap (a NaN is not).
    pub fn is_gap(&self, dt_s: f64) -> bool {
        dt_s > self.threshold_s
    }

    /// Indices `j` whose following step `t[j + 1] − t[j]` is a gap.
    pub fn gaps(&self, t: &[f64]) -> Vec<usize> {
        t.windows(2).enumerate().filter(|(_, w)| self.is_gap(w[1] - w[0])).map(|(j, _)| j).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_longer_than_the_factor_is_a_gap() {
        let r = GapRule::new(1.5, 0.01);
        assert!(!r.is_gap(0.015) && r.is_gap(0.0151) && !r.is_gap(f64::NAN));
        assert_eq!(r.gaps(&[0.0, 0.01, 0.05, 0.06]), vec![1]);
    }
}
