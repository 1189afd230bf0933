//! Log dimensionless jerk of one segment, the speed-normalised form of Balasubramanian et al.
//! 2015 (J NeuroEng Rehabil 12:112, the LDLJ of their eq. (3) with the velocity-peak
//! normalisation; Hogan & Sternad 2009, J Mot Behav 41(6):529, show the dimensionless jerk
//! is the one jerk measure invariant to amplitude and duration):
//!
//! LDLJ = −ln( (t₂ − t₁)³ / v_peak² · ∫_{t₁}^{t₂} ‖d²v/dt²‖² dt )
//!
//! with v the hand velocity vector, v_peak the peak speed and ‖d²v/dt²‖ the norm of the
//! jerk; the integral is the trapezoid rule over the segment's samples. Negative; closer to
//! 0 is smoother. For a minimum-jerk reach x(τ) = A(10τ³ − 15τ⁴ + 6τ⁵), τ = t/T:
//! v_peak = 1.875 A/T and ∫ jerk² dt = 720 A²/T⁵ (∫₀¹ 3600(1 − 6τ + 6τ²)² dτ = 720), so
//! LDLJ = −ln(720 / 1.875²) = −ln 204.8 ≈ −5.3220 whatever A and T.

/// LDLJ of a segment: times (s), jerk (m/s³), peak speed (m/s).
pub fn ldlj(t: &[f64], jerk: &[[f64; 3]], peak_speed: f64) -> f64 {
    if t.len() < 2 || peak_speed.is_nan() || peak_speed <= 0.0 {
        return f64::NAN;
    }
    let j2 = |j: &[f64; 3]| j[0] * j[0] + j[1] * j[1] + j[2] * j[2];
    let integral: f64 =
        t.windows(2).zip(jerk.windows(2)).map(|(t, j)| 0.5 * (j2(&j[0]) + j2(&j[1])) * (t[1] - t[0])).sum();
    let dur = t[t.len() - 1] - t[0];
    -(dur.powi(3) / (peak_speed * peak_speed) * integral).ln()
}
