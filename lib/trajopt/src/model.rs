//! Error-model weighting of the reference and ZUPT terms (our addition, `docs/trajopt.md`,
//! "Error-model weighting"): with these weights the optimum of the quadratic cost is
//! approximately the maximum a-posteriori (MAP) trajectory given the reference as a prior
//! and the ZUPT velocity as a measurement.
//!
//! - **Reference as a prior on levels.** The reference's error is not white per sample: it
//!   is an offset of each static level (where exactly the bottle and the mouth were, ~1 cm)
//!   and of the transitions between them (segmentation timing, path shape). Each maximal run
//!   of static samples (and each dynamic phase) of duration T gets the per-sample weight
//!   `1 / (σ² T)`, so a constant offset δ over the run costs `δ² / σ²` whatever its length:
//!   σ = `level_sd` for static runs, `transition_sd` for dynamic phases.
//! - **De-drifted ZUPT velocity.** ZUPT integration restarts the velocity at zero after each
//!   dynamic interval; the velocity it had reached just before (r) is its drift there, since
//!   the hand is at rest. Under a random-walk velocity error that started at zero at the
//!   interval's anchor (the static sample before it), the conditional mean of the error given
//!   r is the linear ramp `r (t − t_a) / (t_e − t_a)`, which is removed (as `zupt --linear`
//!   would; a constant acceleration bias is removed exactly).
//! - **Drift variance growing inside each interval.** The remaining velocity error is a
//!   Brownian bridge of intensity q (m²/s³), variance `q T τ(1 − τ)` at the fraction τ of
//!   the interval, estimated per task and axis from the drifts r and from the closure and
//!   bottle-return mismatches (`Model::drift_intensity`). Static steps have the variance `still_sd²` (how still a
//!   hand holds). The tie on each step gets the weight `zupt_gain / variance`: for a bridge,
//!   `zupt_gain` = 2 makes the tie's precision on a phase's displacement equal to the
//!   bridge's (∫ of a bridge over T has the variance q T³ / 12).

// Index loops over samples mirror the equations more clearly than iterators.
#![allow(clippy::needless_range_loop)]

use serde::Serialize;

use super::reference::Phases;

/// Parameters of the error model (SI units).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Model {
    /// σ of a static level of the reference, m.
    pub level_sd: f64,
    /// σ of the reference over a dynamic phase (timing and path shape), m.
    pub transition_sd: f64,
    /// σ of the velocity of a hand at rest (static samples), m/s.
    pub still_sd: f64,
    /// Scale of the ZUPT tie's precision (2: consistent with a Brownian-bridge velocity error).
    pub zupt_gain: f64,
    /// Floor added to the estimated drift intensity q, m²/s³.
    pub q_floor: f64,
}

impl Default for Model {
    fn default() -> Self {
        Model { level_sd: 0.01, transition_sd: 0.03, still_sd: 0.003, zupt_gain: 2.0, q_floor: 1e-4 }
    }
}

/// Whether sample i lies inside one of the four dynamic phases.
pub fn dynamic_mask(n: usize, ph: &Phases) -> Vec<bool> {
    let mut d = vec![false; n];
    for k in 0..4 {
        for i in ph.on[k]..=ph.off[k].min(n.saturating_sub(1)) {
            d[i] = true;
        }
    }
    d
}

/// Maximal runs `(first, last, dynamic)` of samples with the same `dynamic` flag.
pub fn runs(dynamic: &[bool]) -> Vec<(usize, usize, bool)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < dynamic.len() {
        let mut j = i;
        while j + 1 < dynamic.len() && dynamic[j + 1] == dynamic[i] {
            j += 1;
        }
        out.push((i, j, dynamic[i]));
        i = j + 1;
    }
    out
}

/// One dynamic interval of the ZUPT: anchor a (last rest sample before it, or the task's
/// first sample), last dynamic sample e, drift r (velocity the integration had reached
/// before the reset, m/s) and the time it refers to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    pub a: usize,
    pub e: usize,
    pub r: f64,
    pub t_r: f64,
}

/// The dynamic intervals of one axis of the ZUPT estimate `z` on times `t`. The drift r is
/// the velocity at the last dynamic sample e: the ZUPT is the trapezoid integral of a
/// velocity that is zero at rest samples (as `zupt` and MATLAB's `cumtrapz` do), so the step
/// from e into rest is `Δt (v_e + 0) / 2` and `v_e = 2 Δz / Δt`. An interval that runs to
/// the task's last sample uses the last step's mean velocity instead.
pub fn intervals(t: &[f64], dynamic: &[bool], z: &[f64]) -> Vec<Interval> {
    runs(dynamic)
        .into_iter()
        .filter(|&(_, _, d)| d)
        .filter_map(|(s, e, _)| {
            let a = s.saturating_sub(1);
            if e < 1 || e <= a {
                return None;
            }
            let (r, t_r) = if e + 1 < z.len() && !dynamic[e + 1] {
                let dt = t[e + 1] - t[e];
                (if dt > 0.0 { 2.0 * (z[e + 1] - z[e]) / dt } else { 0.0 }, t[e])
            } else {
                let dt = t[e] - t[e - 1];
                (if dt > 0.0 { (z[e] - z[e - 1]) / dt } else { 0.0 }, 0.5 * (t[e] + t[e - 1]))
            };
            Some(Interval { a, e, r, t_r })
        })
        .collect()
}

/// The ZUPT estimate with each interval's velocity drift removed linearly: the step
/// velocities `(z[i+1] − z[i]) / Δt` lose the mean of the ramp `r (t − t_a)/(t_r − t_a)`
/// over the step's two ends (zero at rest samples), t_r the time r refers to. Starts at
/// z[0].
pub fn dedrift(t: &[f64], dynamic: &[bool], z: &[f64]) -> Vec<f64> {
    let n = z.len();
    let mut corr = vec![0.0; n.saturating_sub(1)];
    for iv in intervals(t, dynamic, z) {
        let span = iv.t_r - t[iv.a];
        if span <= 0.0 {
            continue;
        }
        let ramp = |j: usize| if dynamic[j] { iv.r * ((t[j] - t[iv.a]) / span).max(0.0) } else { 0.0 };
        for j in iv.a..=iv.e.min(n - 2) {
            corr[j] += 0.5 * (ramp(j) + ramp(j + 1));
        }
    }
    let mut out = Vec::with_capacity(n);
    out.push(z[0]);
    for j in 0..n - 1 {
        let dt = t[j + 1] - t[j];
        out.push(out[j] + (z[j + 1] - z[j]) - corr[j] * dt);
    }
    out
}

impl Model {
    /// Per-sample factor of the reference rows (multiplies the quadrature weight h).
    pub fn reference_factors(&self, h: f64, dynamic: &[bool]) -> Vec<f64> {
        let mut f = vec![0.0; dynamic.len()];
        for (s, e, d) in runs(dynamic) {
            let duration = (e - s + 1) as f64 * h;
            let sd = if d { self.transition_sd } else { self.level_sd };
            let w = 1.0 / (sd * sd * duration);
            for x in &mut f[s..=e] {
                *x = w;
            }
        }
        f
    }

    /// Estimated drift intensity q (m²/s³) of one axis, from two kinds of evidence (moment
    /// estimators, added): the drifts r at the ZUPT resets, `Σ r² / Σ (t_e − t_a)`, and the
    /// two position invariants of the tied estimate `zd` — it should end where it started
    /// (phases 1–4) and put the bottle back where it took it (phases 2–3) — whose mismatch m
    /// has the variance `q Σ T_k³/12 + σ_L²` under the bridge model (T_k the phases'
    /// durations): `max(0, m² − σ_L²) / (Σ T_k³/12)`, averaged over the two. The second kind
    /// still sees the drift of a ZUPT that was de-drifted upstream (r ≈ 0). Plus `q_floor`.
    pub fn drift_intensity(&self, t: &[f64], ph: &Phases, ivs: &[Interval], zd: &[f64]) -> f64 {
        let (mut num, mut den) = (0.0, 0.0);
        for iv in ivs {
            num += iv.r * iv.r;
            den += t[iv.e] - t[iv.a];
        }
        let q_r = if den > 0.0 { num / den } else { 0.0 };
        let n = t.len();
        let dur = |k: usize| t[(ph.off[k] + 1).min(n - 1)] - t[ph.on[k].saturating_sub(1)];
        let cube = |ks: &[usize]| ks.iter().map(|&k| dur(k).powi(3) / 12.0).sum::<f64>();
        let l2 = self.level_sd * self.level_sd;
        let est = |m: f64, c: f64| if c > 0.0 { (m * m - l2).max(0.0) / c } else { 0.0 };
        let closure = est(zd[n - 1] - zd[0], cube(&[0, 1, 2, 3]));
        let bottle = est(zd[ph.off[2]] - zd[ph.off[0]], cube(&[1, 2]));
        q_r + 0.5 * (closure + bottle) + self.q_floor
    }

    /// Per-step factor of the ZUPT-velocity rows (step i joins samples i and i+1): `z` the
    /// ZUPT estimate as given (its resets show the drift), `zd` the estimate that is tied to.
    pub fn velocity_factors(
        &self,
        t: &[f64],
        ph: &Phases,
        dynamic: &[bool],
        z: &[f64],
        zd: &[f64],
    ) -> Vec<f64> {
        let n = t.len();
        let mut var = vec![self.still_sd * self.still_sd; n.saturating_sub(1)];
        let ivs = intervals(t, dynamic, z);
        let q = self.drift_intensity(t, ph, &ivs, zd);
        for iv in &ivs {
            let end = (iv.e + 1).min(n - 1);
            let span = t[end] - t[iv.a];
            if span <= 0.0 {
                continue;
            }
            for k in iv.a..end {
                let tau = (0.5 * (t[k] + t[k + 1]) - t[iv.a]) / span;
                var[k] += q * span * tau * (1.0 - tau);
            }
        }
        var.into_iter().map(|v| self.zupt_gain / v).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels() -> (Vec<f64>, Vec<bool>) {
        // rest 0..=2, moving 3..=12, rest 13..=19 at 10 Hz.
        let t: Vec<f64> = (0..20).map(|i| i as f64 * 0.1).collect();
        let d: Vec<bool> = (0..20).map(|i| (3..=12).contains(&i)).collect();
        (t, d)
    }

    #[test]
    fn dedrift_removes_a_constant_acceleration_bias_exactly() {
        // A ZUPT of a still hand with an acceleration bias b inside the interval: the
        // velocity grows as b (t − t_a) and is reset at the rest sample 13. Built by the
        // trapezoid as the zupt tool does; the de-drifted estimate must be flat (0).
        let (t, d) = labels();
        let b = 0.4;
        let mut v = [0.0; 20];
        for i in 3..=12 {
            v[i] = b * (t[i] - t[2]);
        }
        let mut z = vec![0.0; 20];
        for i in 1..20 {
            z[i] = z[i - 1] + 0.5 * (v[i] + v[i - 1]) * 0.1;
        }
        assert!(z[19] > 0.1, "the raw ZUPT drifts: {}", z[19]);
        let iv = intervals(&t, &d, &z);
        assert_eq!(iv.len(), 1);
        assert_eq!((iv[0].a, iv[0].e), (2, 12));
        // r is the velocity at the last moving sample (t = 1.2 s): b · (1.2 − 0.2).
        assert!((iv[0].r - b).abs() < 1e-12, "{}", iv[0].r);
        let zd = dedrift(&t, &d, &z);
        let worst = zd.iter().map(|x| x.abs()).fold(0.0, f64::max);
        assert!(worst < 1e-12, "{worst}");
    }

    #[test]
    fn dedrift_keeps_a_drift_free_movement() {
        // A true movement that is at rest at its last moving sample has r = 0 and is left
        // alone: a min-jerk displacement of 0.3 m ending at sample 12.
        let (t, d) = labels();
        let s = |x: f64| {
            let x = x.clamp(0.0, 1.0);
            x * x * x * (10.0 + x * (-15.0 + 6.0 * x))
        };
        let z: Vec<f64> = t.iter().map(|&ti| 0.3 * s((ti - 0.2) / 1.0)).collect();
        let zd = dedrift(&t, &d, &z);
        let worst = z.iter().zip(&zd).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(worst < 1e-12, "{worst}");
        // The limit of the method: the same movement ending a step later, inside the next
        // rest (a segmentation that cut it early), still moves at the last moving sample, and
        // that velocity r = 2 Δz/Δt is taken for drift: the displacement loses the ramp's
        // integral r (t_r − t_a)/2 plus the half step r Δt/2 (2.8 cm here, 9 % of 0.3 m).
        let z2: Vec<f64> = t.iter().map(|&ti| 0.3 * s((ti - 0.3) / 1.0)).collect();
        let zd2 = dedrift(&t, &d, &z2);
        let r = 2.0 * 0.3 * (1.0 - s(0.9)) / 0.1;
        let want = r * (1.0 + 0.1) / 2.0;
        let moved = z2[19] - zd2[19];
        assert!((moved - want).abs() < 1e-12, "{moved} vs {want}");
    }

    #[test]
    fn reference_factors_give_each_run_the_level_precision() {
        let (_, d) = labels();
        let m = Model::default();
        let f = m.reference_factors(0.1, &d);
        // Σ h f over a run = 1/σ² whatever its length.
        let sum = |r: std::ops::RangeInclusive<usize>| r.map(|i| 0.1 * f[i]).sum::<f64>();
        assert!((sum(0..=2) - 1e4).abs() < 1e-6);
        assert!((sum(13..=19) - 1e4).abs() < 1e-6);
        assert!((sum(3..=12) - 1.0 / (0.03 * 0.03)).abs() < 1e-6);
    }

    #[test]
    fn velocity_factors_follow_the_bridge_variance() {
        let (t, d) = labels();
        let m = Model { q_floor: 0.0, ..Model::default() };
        // Drift 0.1 m/s at the end of a 1 s interval → q = 0.01 / (t[12] − t[2]) = 0.01.
        // The step 12→13 into rest is Δt (v₁₂ + 0)/2 = 0.005 m.
        let mut z = vec![0.0; 20];
        for zi in z.iter_mut().skip(13) {
            *zi = 0.005;
        }
        // Phases inside the interval; z returns to 0 and the bottle level is kept, so only
        // the resets' drift counts.
        let ph = Phases { on: [3, 5, 7, 9], off: [4, 6, 8, 12] };
        let f = m.velocity_factors(&t, &ph, &d, &z, &[0.0; 20]);
        let still = 2.0 / (0.003f64 * 0.003);
        assert!((f[0] - still).abs() < 1e-6 * still);
        assert!((f[15] - still).abs() < 1e-6 * still);
        // Middle of the interval [t_a = 0.2, t = 1.3]: step 7 (mid 0.75 s), τ = 0.5.
        let q = 0.01 / 1.0;
        let span = 1.1;
        let tau: f64 = (0.75 - 0.2) / span;
        let want = 2.0 / (0.003 * 0.003 + q * span * tau * (1.0 - tau));
        assert!((f[7] - want).abs() < 1e-9 * want, "{} vs {want}", f[7]);
        // The weight is smallest where the bridge is widest.
        assert!(f[7] < f[3] && f[7] < f[11]);
    }
}
