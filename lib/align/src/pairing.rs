//! Is this mocap file the IMU's own trial? Evidence over the whole overlap, after the clock
//! is known (project issue 19, item 1).
//!
//! Why: the clock search correlates angular-rate *norms* in one window, and the drinking
//! protocol is repetitive: the mocap of another trial of the same cohort peaks at r =
//! 0.54–0.74, above `--min-peak` 0.5, and the whole pipe then scores every task at 8–40 cm
//! without a word. The norm hides the rotation axis; the vectors do not. Both the gyroscope
//! and the cluster's angular velocity (Chardonnens et al. 2012) are in the body frame, so
//! for the right pairing they agree sample by sample up to the fixed IMU-to-cluster
//! rotation `R` (a taped-on cluster is not parallel to the sensor), noise and the marker
//! filter; for a wrong one no rotation makes them agree.
//!
//! `R` is the orthogonal Procrustes / Kabsch solution (Kabsch 1976, Acta Cryst. A32:922;
//! the rotation part of the hand-eye problem AX = XB on angular velocities): with
//! `M = Σ g_k m_kᵀ` over the frames where both are valid (`g` the resampled gyroscope,
//! filtered like the markers, `m` the cluster's rate), `M = U S Vᵀ`,
//! `R = U diag(1, 1, det(U Vᵀ)) Vᵀ` minimises `Σ ‖g_k − R m_k‖²`. The residual follows from
//! the same sums: `Σ‖g − R m‖² = Σ‖g‖² + Σ‖m‖² − 2 tr(Rᵀ M)`. The *residual ratio*
//! `ρ = √(Σ‖g − R m‖² / ½(Σ‖g‖² + Σ‖m‖²))` is 0 for identical rates and about √2 for
//! unrelated ones (at most 2); a wrong pairing is refused when `ρ > --max-residual`. Only
//! moving frames enter ([`MOVING_RADPS`]), and ρ leaves out the 2 % of them that agree worst
//! ([`TRIM`], a second pass): 5 samples of a saturated gyroscope at 35 rad/s raised the
//! untrimmed ρ of a right pairing to 0.91. The norm correlation over those frames and the
//! angle of `R` are reported beside it.
//!
//! Memory: the overlap is read in chunks ([`CHUNK`] frames) and only the sums are kept.

use nalgebra::{Matrix3, Vector3};
use serde::Serialize;

use imutraj_core::error::{Error, Result};
use imutraj_math::filter::Lowpass;

use super::drift::{self, ClockData, Mapping};
use super::mocap::Mocap;

/// Frames read at once (a 100 Hz mocap: 100 s).
pub const CHUNK: usize = 10_000;
/// Default largest accepted residual ratio ρ. Measured (docs/vicon-align.md, "Pairing"):
/// right pairings ≤ 0.064 on the 55 simulated UE-ADL sessions, ≤ 0.15 on the simulated
/// workbench, ≤ 0.33 on the real BROAD and gaitmap recordings; the wrong pairings that pass
/// the clock search ≥ 0.93.
pub const DEFAULT_MAX_RESIDUAL: f64 = 0.6;
/// Fewer moving frames than this decides nothing.
const MIN_FRAMES: usize = 200;
/// Smallest [`Pairing::axis_spread`] at which the fitted rotation is applied (`--mount`): below
/// it the rates turn about one axis and the rotation about that axis is not determined.
pub const MIN_AXIS_SPREAD: f64 = 0.1;
/// A frame enters the sums when either rate norm reaches this, rad/s: at rest both are
/// noise (the gyroscope's white noise, the markers' jitter through the differentiation),
/// which agree with nothing and would drown a recording that mostly rests (a workbench
/// slide turns the cart by little more than the noise).
pub const MOVING_RADPS: f64 = 0.2;

/// What the overlap says about the pairing (`pairing` in the report).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Pairing {
    /// Moving frames: both rates valid and either norm ≥ 0.2 rad/s.
    pub frames: usize,
    /// Pearson correlation of the two rate norms over those frames.
    pub norm_correlation: f64,
    /// ρ = √(Σ‖g − R m‖² / ½(Σ‖g‖² + Σ‖m‖²)) with the fitted rotation `R`, over the moving
    /// frames but the 2 % with the largest residual ratio of their own ([`TRIM`]).
    pub residual_ratio: f64,
    /// ρ with `R` the identity (the cluster assumed parallel to the sensor), over every
    /// moving frame.
    pub residual_ratio_identity: f64,
    /// Fitted IMU-to-cluster rotation as a quaternion `[w, x, y, z]` (cluster-frame
    /// vectors into the sensor frame, `g ≈ R m`), and its angle, degrees.
    pub cluster_to_sensor_q: [f64; 4],
    pub rotation_deg: f64,
    /// `s₂/s₁`, the second singular value of `M` over the first: near 0 when the rates
    /// turn about one axis only (a workbench cart), and then `R` is not determined (only
    /// ρ is meaningful); about 0.3–1 for a wrist's 3-D rotations.
    pub axis_spread: f64,
    /// Whether the overlap moved enough to judge (at least 200 moving frames); when false
    /// no pairing is refused.
    pub decided: bool,
}

#[derive(Default)]
struct Sums {
    n: usize,
    m: Matrix3<f64>,
    gg: f64,
    mm: f64,
    // norms
    sa: f64,
    sb: f64,
    saa: f64,
    sbb: f64,
    sab: f64,
}

impl Sums {
    fn add(&mut self, g: [f64; 3], m: [f64; 3]) {
        let (gv, mv) = (Vector3::from(g), Vector3::from(m));
        self.n += 1;
        self.m += gv * mv.transpose();
        self.gg += gv.norm_squared();
        self.mm += mv.norm_squared();
        let (a, b) = (gv.norm(), mv.norm());
        self.sa += a;
        self.sb += b;
        self.saa += a * a;
        self.sbb += b * b;
        self.sab += a * b;
    }

    fn finish(&self) -> Pairing {
        let n = self.n as f64;
        let svd = self.m.svd(true, true);
        let mut sv = [svd.singular_values[0], svd.singular_values[1], svd.singular_values[2]];
        sv.sort_by(|a, b| b.total_cmp(a));
        let (s1, s2) = (sv[0], sv[1]);
        let (u, vt) = (svd.u.unwrap_or_else(Matrix3::identity), svd.v_t.unwrap_or_else(Matrix3::identity));
        let d = (u * vt).determinant().signum();
        let r = u * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, if d == 0.0 { 1.0 } else { d })) * vt;
        let ratio = |tr: f64| ((self.gg + self.mm - 2.0 * tr).max(0.0) / (0.5 * (self.gg + self.mm))).sqrt();
        let rot = nalgebra::UnitQuaternion::from_matrix(&r);
        let q = rot.quaternion();
        let sign = if q.w < 0.0 { -1.0 } else { 1.0 };
        let cov = self.sab - self.sa * self.sb / n;
        let var = (self.saa - self.sa * self.sa / n) * (self.sbb - self.sb * self.sb / n);
        Pairing {
            frames: self.n,
            norm_correlation: if var > 0.0 { cov / var.sqrt() } else { f64::NAN },
            residual_ratio: ratio((r.transpose() * self.m).trace()),
            residual_ratio_identity: ratio(self.m.trace()),
            cluster_to_sensor_q: [sign * q.w, sign * q.i, sign * q.j, sign * q.k],
            rotation_deg: rot.angle().to_degrees(),
            axis_spread: if s1 > 0.0 { s2 / s1 } else { 0.0 },
            decided: self.n >= MIN_FRAMES,
        }
    }
}

/// Share of the moving frames with the largest residuals left out of ρ (a saturated burst
/// or a glitch of a few samples must not decide a whole recording).
pub const TRIM: f64 = 0.02;
/// Bins of the per-frame ratio `‖g − R m‖² / ½(‖g‖² + ‖m‖²)`, which lies in [0, 4].
const BINS: usize = 400;

/// Calls `f(g, m)` for every moving frame the IMU, mapped through `mapping`, covers.
fn for_each_pair(
    data: &dyn ClockData,
    mocap: &Mocap,
    lowpass: Option<&Lowpass>,
    mapping: Mapping,
    mut f: impl FnMut([f64; 3], [f64; 3]),
) -> Result<()> {
    let (ti0, ti1) = data.imu_span();
    let (lo, hi) = (mapping.to_mocap(ti0), mapping.to_mocap(ti1));
    let mut i0 = 0;
    while i0 < mocap.n {
        let i1 = (i0 + CHUNK).min(mocap.n);
        let t: Vec<f64> = mocap.t.read_range(i0, i1)?.to_vec();
        let frames = mocap.frames(i0, i1)?;
        let grid: Vec<f64> = t.iter().map(|&x| mapping.to_imu(x.clamp(lo, hi))).collect();
        let mut g = data.imu_gyr(&grid)?;
        if let Some(lp) = lowpass {
            for c in 0..3 {
                let mut col: Vec<f64> = g.iter().map(|v| v[c]).collect();
                drift::filter_runs(&mut col, lp);
                for (v, x) in g.iter_mut().zip(col) {
                    v[c] = x;
                }
            }
        }
        for ((tk, fr), gk) in t.iter().zip(&frames).zip(&g) {
            if *tk < lo || *tk > hi {
                continue;
            }
            if let Some(m) = fr.gyr
                && m.iter().chain(gk).all(|x| x.is_finite())
                && super::angvel::norm3(m).max(super::angvel::norm3(*gk)) >= MOVING_RADPS
            {
                f(*gk, m);
            }
        }
        i0 = i1;
    }
    Ok(())
}

/// ρ without the [`TRIM`] share of frames whose own ratio is largest: per-bin sums of the
/// residual and the scale, the top bins dropped until that share is gone (bounded memory).
#[derive(Default)]
struct Trimmed {
    n: Vec<usize>,
    e: Vec<f64>,
    s: Vec<f64>,
}

impl Trimmed {
    fn add(&mut self, e: f64, s: f64) {
        if self.n.is_empty() {
            *self = Trimmed { n: vec![0; BINS], e: vec![0.0; BINS], s: vec![0.0; BINS] };
        }
        let r = if s > 0.0 { e / s } else { 0.0 };
        let k = ((r / 4.0 * BINS as f64) as usize).min(BINS - 1);
        self.n[k] += 1;
        self.e[k] += e;
        self.s[k] += s;
    }

    fn ratio(&self, total: usize) -> Option<f64> {
        let mut drop = (TRIM * total as f64).floor() as usize;
        let (mut e, mut s) = (0.0, 0.0);
        for k in (0..self.n.len()).rev() {
            if drop >= self.n[k] {
                drop -= self.n[k];
                continue;
            }
            // Part of a bin: keep its share (the bin is narrow: 0.01 in the ratio).
            let keep = (self.n[k] - drop) as f64 / self.n[k] as f64;
            drop = 0;
            e += keep * self.e[k];
            s += keep * self.s[k];
        }
        (s > 0.0).then(|| (e / s).sqrt())
    }
}

/// The evidence over every mocap frame that the IMU, mapped through `mapping`, covers: the
/// rotation from one pass over the frames, the trimmed ρ from a second.
pub(crate) fn measure(
    data: &dyn ClockData,
    mocap: &Mocap,
    lowpass: Option<&Lowpass>,
    mapping: Mapping,
) -> Result<Pairing> {
    let mut sums = Sums::default();
    for_each_pair(data, mocap, lowpass, mapping, |g, m| sums.add(g, m))?;
    let mut p = sums.finish();
    let r = quat_matrix(p.cluster_to_sensor_q);
    let mut tr = Trimmed::default();
    for_each_pair(data, mocap, lowpass, mapping, |g, m| {
        let (gv, mv) = (Vector3::from(g), Vector3::from(m));
        tr.add((gv - r * mv).norm_squared(), 0.5 * (gv.norm_squared() + mv.norm_squared()));
    })?;
    if let Some(rho) = tr.ratio(p.frames) {
        p.residual_ratio = rho;
    }
    Ok(p)
}

fn quat_matrix(q: [f64; 4]) -> Matrix3<f64> {
    let u = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]));
    *u.to_rotation_matrix().matrix()
}

/// Refuse a pairing whose rates do not agree (`max_residual` = ρ bound; infinite = never).
pub(crate) fn check(p: &Pairing, max_residual: f64) -> Result<()> {
    if p.decided && p.residual_ratio > max_residual {
        return Err(Error::data(format!(
            "the mocap does not look like this IMU's trial: after alignment their angular velocities \
             disagree (residual ratio {:.2} over {} frames with the best IMU-to-cluster rotation, above \
             --max-residual {}; norm correlation {:.2}). Check that the mocap file is this recording's; \
             --max-residual inf accepts it",
            p.residual_ratio, p.frames, max_residual, p.norm_correlation
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rot(axis: [f64; 3], deg: f64) -> Matrix3<f64> {
        *nalgebra::Rotation3::from_axis_angle(
            &nalgebra::Unit::new_normalize(Vector3::from(axis)),
            deg.to_radians(),
        )
        .matrix()
    }

    fn signal(k: usize, phase: f64) -> [f64; 3] {
        let x = k as f64 * 0.01;
        [(1.3 * x + phase).sin(), (0.7 * x).cos() * 0.8, (2.1 * x + 0.3 * phase).sin() * 0.5]
    }

    #[test]
    fn recovers_a_mounting_rotation_exactly() {
        let r = rot([0.3, -0.5, 0.8], 12.0);
        let mut s = Sums::default();
        let (mut e_id, mut gg) = (0.0, 0.0);
        for k in 0..2000 {
            let m = Vector3::from(signal(k, 0.0));
            let g = r * m;
            s.add([g.x, g.y, g.z], [m.x, m.y, m.z]);
            e_id += (g - m).norm_squared();
            gg += g.norm_squared();
        }
        let p = s.finish();
        assert!(p.residual_ratio < 1e-6, "{p:?}");
        assert!((p.rotation_deg - 12.0).abs() < 1e-6, "{p:?}");
        // The identity leaves the 12° misalignment: summed directly, sample by sample.
        assert!((p.residual_ratio_identity - (e_id / gg).sqrt()).abs() < 1e-9, "{p:?}"); // |g| = |m|: ½(Σg² + Σm²) = Σg²
        assert!(p.residual_ratio_identity > 0.1);
        // q maps cluster vectors into the sensor: q ⊗ m ⊗ q* = R m.
        let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            p.cluster_to_sensor_q[0],
            p.cluster_to_sensor_q[1],
            p.cluster_to_sensor_q[2],
            p.cluster_to_sensor_q[3],
        ));
        let m = Vector3::new(0.2, -1.0, 0.4);
        assert!((q * m - r * m).norm() < 1e-9);
        assert!(p.decided);
    }

    #[test]
    fn unrelated_rates_are_far_apart() {
        let mut s = Sums::default();
        for k in 0..5000 {
            // same kind of signal, another "trial": different phases and frequencies.
            let m = signal(k, 0.0);
            let x = k as f64 * 0.01;
            let g = [(0.9 * x + 2.0).sin(), (1.7 * x).sin() * 0.8, (0.4 * x + 1.0).cos() * 0.5];
            s.add(g, m);
        }
        let p = s.finish();
        assert!(p.residual_ratio > 0.9, "{p:?}");
        assert!(check(&p, DEFAULT_MAX_RESIDUAL).is_err());
        assert!(check(&p, f64::INFINITY).is_ok());
    }

    #[test]
    fn a_short_glitch_is_trimmed_away() {
        // 1000 agreeing frames and 10 (1 %) with a 35 rad/s spike the mocap does not see.
        let mut t = Trimmed::default();
        let mut total = 0;
        for k in 0..1010 {
            let m = Vector3::from(signal(k, 0.0));
            let g = if k % 101 == 0 { m + Vector3::new(0.0, 0.0, 35.0) } else { m * 1.01 };
            t.add((g - m).norm_squared(), 0.5 * (g.norm_squared() + m.norm_squared()));
            total += 1;
        }
        let rho = t.ratio(total).unwrap();
        assert!(rho < 0.02, "{rho}");
        // Without trimming the spikes decide: ρ far above the default bound.
        let (e, s): (f64, f64) = (t.e.iter().sum(), t.s.iter().sum());
        assert!((e / s).sqrt() > DEFAULT_MAX_RESIDUAL, "{}", (e / s).sqrt());
    }

    #[test]
    fn too_little_motion_decides_nothing() {
        let mut s = Sums::default();
        for k in 0..150 {
            let m = signal(k, 0.0);
            s.add([m[2], m[0], m[1]], m);
        }
        let p = s.finish();
        assert!(!p.decided);
        assert!(check(&p, DEFAULT_MAX_RESIDUAL).is_ok());
    }
}
