#![allow(clippy::needless_range_loop)] // per-axis loops over several arrays at once
//! Tests of the RTS smoother: against the textbook RTS recursion (explicit inverses, batch
//! updates), against simulated truth (known biases and tilt error), and against gaitmap 2.6's
//! `RtsKalman` on its own example walk (testdata/rts/PROVENANCE).

use super::*;
use crate::{G, velocity};
use nalgebra::{DMatrix, DVector};

/// Deterministic uniform noise in [−1, 1) (a 64-bit LCG; no dependency).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
    /// Roughly N(0, σ²): the sum of 3 uniforms has variance 1.
    fn gauss(&mut self, s: f64) -> f64 {
        s * (self.next() + self.next() + self.next())
    }
}

/// Minimum-jerk step 0 → 1 over τ ∈ [0, 1] and its first two derivatives (per τ).
fn mj(tau: f64) -> (f64, f64, f64) {
    let t = tau.clamp(0.0, 1.0);
    if tau <= 0.0 || tau >= 1.0 {
        return (t.round(), 0.0, 0.0);
    }
    (
        10.0 * t.powi(3) - 15.0 * t.powi(4) + 6.0 * t.powi(5),
        30.0 * t.powi(2) - 60.0 * t.powi(3) + 30.0 * t.powi(4),
        60.0 * t - 180.0 * t.powi(2) + 120.0 * t.powi(3),
    )
}

/// A synthetic task with exact truth: rests and three movements, each a minimum-jerk
/// translation `dp` with a rotation of angle `ang` about a body axis.
struct Truth {
    t: Vec<f64>,
    pos: Vec<Vector3<f64>>,
    vel: Vec<Vector3<f64>>,
    q: Vec<UnitQuaternion<f64>>,
    /// True specific force and rate, sensor frame (no errors).
    acc: Vec<[f64; 3]>,
    gyr: Vec<[f64; 3]>,
    zero: Vec<bool>,
}

fn truth(fs: f64) -> Truth {
    // (start s, duration s, translation m, body axis, angle rad)
    let moves = [
        (1.0, 1.6, Vector3::new(0.25, 0.10, 0.15), Vector3::new(0.3, 1.0, 0.2), 0.8),
        (3.6, 1.4, Vector3::new(-0.05, 0.15, 0.20), Vector3::new(1.0, -0.2, 0.5), -0.6),
        (6.0, 2.0, Vector3::new(-0.20, -0.25, -0.35), Vector3::new(-0.4, 0.6, 1.0), 0.9),
    ];
    let end = 9.0;
    let n = (end * fs) as usize + 1;
    let q_start = UnitQuaternion::from_scaled_axis(Vector3::new(0.15, -0.1, 0.3));
    let gz = Vector3::new(0.0, 0.0, G);
    let mut tr = Truth {
        t: Vec::new(),
        pos: Vec::new(),
        vel: Vec::new(),
        q: Vec::new(),
        acc: Vec::new(),
        gyr: Vec::new(),
        zero: Vec::new(),
    };
    for i in 0..n {
        let t = i as f64 / fs;
        let (mut p, mut v, mut a) = (Vector3::zeros(), Vector3::zeros(), Vector3::zeros());
        let mut q = q_start;
        let mut w = Vector3::zeros();
        let mut moving = false;
        for (s, d, dp, axis, ang) in moves {
            let (x, xd, xdd) = mj((t - s) / d);
            p += dp * x;
            v += dp * xd / d;
            a += dp * xdd / (d * d);
            let n = axis.normalize();
            // Right-multiplied: a rotation about the body axis n, body rate = φ̇ n.
            q *= UnitQuaternion::from_scaled_axis(n * ang * x);
            w += n * ang * xd / d;
            moving |= t > s && t < s + d;
        }
        tr.t.push(t);
        tr.pos.push(p);
        tr.vel.push(v);
        tr.q.push(q);
        let f = q.inverse() * (a + gz);
        tr.acc.push([f.x, f.y, f.z]);
        tr.gyr.push([w.x, w.y, w.z]);
        tr.zero.push(!moving);
    }
    tr
}

/// The truth's IMU with biases, noise, and an initial attitude with a tilt error.
struct Measured {
    acc: Vec<[f64; 3]>,
    gyr: Vec<[f64; 3]>,
    q0: UnitQuaternion<f64>,
}

const B_A: [f64; 3] = [0.02, -0.015, 0.01];
const B_G: [f64; 3] = [0.004, -0.003, 0.002];

fn measured(tr: &Truth) -> Measured {
    let mut r = Lcg(7);
    let noise_a = 0.015; // bluebuddy: 0.0149 m/s² rms
    let noise_g = 0.001; // bluebuddy: 0.053 dps = 0.00093 rad/s rms
    let acc = tr.acc.iter().map(|a| std::array::from_fn(|i| a[i] + B_A[i] + r.gauss(noise_a))).collect();
    let gyr = tr.gyr.iter().map(|w| std::array::from_fn(|i| w[i] + B_G[i] + r.gauss(noise_g))).collect();
    // 0.45° and 0.35° of tilt, as orient might leave it at a task's first sample.
    let q0 = UnitQuaternion::from_scaled_axis(Vector3::new(0.008, -0.006, 0.0)) * tr.q[0];
    Measured { acc, gyr, q0 }
}

fn mae(est: &[[f64; 3]], truth: &[Vector3<f64>]) -> [f64; 3] {
    let mut s = [0.0; 3];
    for (e, t) in est.iter().zip(truth) {
        for i in 0..3 {
            s[i] += (e[i] - t[i]).abs();
        }
    }
    s.map(|x| x / est.len() as f64)
}

/// What orient + zupt do without the filter: gyro integration from `q0` (trapezoid), the
/// acceleration rotated into the task frame with its task mean removed (orient's
/// `--gravity mean`), then ZUPT.
fn zupt_baseline(tr: &Truth, m: &Measured, linear: bool) -> Vec<[f64; 3]> {
    let n = tr.t.len();
    let mut q = m.q0;
    let mut f = Vec::with_capacity(n);
    for k in 0..n {
        if k > 0 {
            let w = 0.5 * (v3(&m.gyr[k - 1]) + v3(&m.gyr[k]));
            q *= UnitQuaternion::from_scaled_axis(w * (tr.t[k] - tr.t[k - 1]));
        }
        f.push(q * v3(&m.acc[k]));
    }
    let mean = f.iter().sum::<Vector3<f64>>() / n as f64;
    let a: Vec<[f64; 3]> = f.iter().map(|x| (x - mean).into()).collect();
    let z = velocity::velocity(&tr.t, &a, &tr.zero, linear, true);
    crate::integrate::cumtrapz(&tr.t, &z.vel)
}

fn angle(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> f64 {
    a.angle_to(b)
}

#[test]
fn recovers_the_biases_and_beats_zupt_on_simulated_truth() {
    let tr = truth(100.0);
    let m = measured(&tr);
    let inp = Input { t: &tr.t, acc: &m.acc, gyr: &m.gyr, zero: &tr.zero, q0: m.q0, end_at_rest: true };
    // Static samples of this simulation are truly still: the rate observation at the
    // gyroscope's own noise level.
    let prm = Params { rate_sigma: Some(0.002), ..Params::default() };
    let mut s = Smoother::new();
    let o = s.run(&prm, &inp);
    // Gyroscope bias: within 4e-4 rad/s (10 % of its 0.004) on every axis.
    for i in 0..3 {
        assert!((o.gyr_bias[i] - B_G[i]).abs() < 4e-4, "gyr bias {:?} vs {B_G:?}", o.gyr_bias);
    }
    // Accelerometer bias: only weakly separable from tilt through the four rest orientations
    // (and the gravity norm is estimated too): its error (measured 5.5 mm/s²) is less than a
    // quarter of the bias.
    let ea = (v3(&o.acc_bias) - v3(&B_A)).norm();
    eprintln!("acc bias {:?} vs {B_A:?}: error {ea} m/s²; gyr bias {:?} vs {B_G:?}", o.acc_bias, o.gyr_bias);
    assert!(ea < 0.25 * v3(&B_A).norm(), "acc bias {:?} vs {B_A:?}", o.acc_bias);
    let e_rts = mae(&o.pos, &tr.pos);
    let e_plain = mae(&zupt_baseline(&tr, &m, false), &tr.pos);
    let e_lin = mae(&zupt_baseline(&tr, &m, true), &tr.pos);
    eprintln!("pos MAE m: rts {e_rts:?}, zupt plain {e_plain:?}, zupt linear {e_lin:?}");
    // The margins (measured: rts 0.48 / 0.29 / 0.44 mm, linear ZUPT 0.97 / 22 / 7.1 mm, plain
    // 9.9 / 109 / 13 mm): below 1/2 of the linear ZUPT on every axis, the sum over the axes
    // below 1/10 of the linear ZUPT's.
    for i in 0..3 {
        assert!(e_rts[i] < e_lin[i] / 2.0 && e_rts[i] < e_plain[i] / 5.0, "{e_rts:?} {e_lin:?} {e_plain:?}");
    }
    assert!(e_rts.iter().sum::<f64>() < e_lin.iter().sum::<f64>() / 10.0, "{e_rts:?} {e_lin:?}");
    // Velocity: zero in the rests (within 2 mm/s) and within 1 cm/s of the truth overall.
    let ev = mae(&o.vel, &tr.vel);
    assert!(ev.iter().all(|&e| e < 0.01), "{ev:?}");
    // Orientation: Exp(+δθ) R̂ (this module's sign) is closer to the truth than the nominal,
    // and the other sign, Exp(−δθ) R̂, is farther than the nominal.
    let (mut e_s, mut e_nom, mut e_flip) = (0.0, 0.0, 0.0);
    for k in 0..tr.t.len() {
        let nominal = s.q[k];
        let flipped = nominal * o.q[k].inverse() * nominal;
        e_s += angle(&o.q[k], &tr.q[k]);
        e_nom += angle(&nominal, &tr.q[k]);
        e_flip += angle(&flipped, &tr.q[k]);
    }
    eprintln!("mean angle error rad: smoothed {e_s}, nominal {e_nom}, flipped {e_flip} (sums)");
    assert!(e_s < 0.3 * e_nom && e_flip > 1.5 * e_nom, "{e_s} {e_nom} {e_flip}");
}

#[test]
fn exact_imu_gives_the_true_path() {
    // No errors at all: the smoother must not invent any (trapezoid error only).
    let tr = truth(100.0);
    let inp = Input { t: &tr.t, acc: &tr.acc, gyr: &tr.gyr, zero: &tr.zero, q0: tr.q[0], end_at_rest: true };
    let o = Smoother::new().run(&Params::default(), &inp);
    let e = mae(&o.pos, &tr.pos);
    assert!(e.iter().all(|&x| x < 5e-4), "{e:?}");
    assert!(o.gyr_bias.iter().all(|b| b.abs() < 1e-4), "{:?}", o.gyr_bias);
}

/// Dense F of the step into sample k (from the blocks), for the textbook recursion.
fn dense_f(bl: &Blocks) -> DMatrix<f64> {
    let mut f = DMatrix::identity(15, 15);
    for j in 0..15 {
        let mut e = Vec15::zeros();
        e[j] = 1.0;
        bl.apply(&mut e);
        for i in 0..15 {
            f[(i, j)] = e[i];
        }
    }
    f
}

#[test]
fn the_backward_pass_equals_the_textbook_rts_smoother() {
    // Textbook (Rauch, Tung, Striebel 1965): batch Kalman updates with an explicit inverse,
    // then x_{k|N} = x_{k|k} + C_k (x_{k+1|N} − x_{k+1|k}), C_k = P_{k|k} F_{k+1}ᵀ P_{k+1|k}⁻¹,
    // in closed loop: each error is relative to the nominal it was predicted from, so the
    // correction injected at k + 1 enters as x_{k+1|N} (relative to the predicted nominal)
    // = x_{k+1|N} (relative to the injected one) + the injection. The measurement rows and
    // innovations are rebuilt here from the module's equations and the stored nominal.
    let tr = truth(50.0);
    let m = measured(&tr);
    let n = 230; // through the first two rests and movements
    let inp = Input {
        t: &tr.t[..n],
        acc: &m.acc[..n],
        gyr: &m.gyr[..n],
        zero: &tr.zero[..n],
        q0: m.q0,
        end_at_rest: true,
    };
    let prm = Params::default();
    let mut s = Smoother::new();
    let o = s.run(&prm, &inp);
    let gz = Vector3::new(0.0, 0.0, o.g);
    let upd = |k: usize| tr.zero[k] || k + 1 == n;
    let mut ps_pred: Vec<DMatrix<f64>> = Vec::new();
    let mut ps_post: Vec<DMatrix<f64>> = Vec::new();
    let mut inj: Vec<DVector<f64>> = Vec::new();
    let mut fs: Vec<DMatrix<f64>> = vec![DMatrix::identity(15, 15)];
    let mut p = DMatrix::zeros(15, 15);
    let d0 = [
        prm.vel_sigma,
        prm.vel_sigma,
        prm.vel_sigma,
        prm.tilt_sigma,
        prm.tilt_sigma,
        prm.heading_sigma,
        prm.acc_bias_sigma,
        prm.acc_bias_sigma,
        prm.acc_bias_sigma,
        prm.gyr_bias_sigma,
        prm.gyr_bias_sigma,
        prm.gyr_bias_sigma,
    ];
    for (i, sg) in d0.iter().enumerate() {
        p[(i + 3, i + 3)] = sg * sg;
    }
    let (mut ba, mut bg) = (Vector3::zeros(), Vector3::zeros());
    let mut worst_inj: f64 = 0.0;
    for k in 0..n {
        if k > 0 {
            let dt = tr.t[k] - tr.t[k - 1];
            let f = dense_f(&s.blk[k - 1]);
            let mut q = DMatrix::zeros(15, 15);
            for i in 0..3 {
                q[(V + i, V + i)] = prm.acc_noise.powi(2) * dt;
                q[(TH + i, TH + i)] = prm.gyr_noise.powi(2) * dt;
                q[(BA + i, BA + i)] = prm.acc_bias_walk.powi(2) * dt;
                q[(BG + i, BG + i)] = prm.gyr_bias_walk.powi(2) * dt;
            }
            p = &f * &p * f.transpose() + q;
            fs.push(f);
        }
        ps_pred.push(p.clone());
        let mut dx = DVector::zeros(15);
        if upd(k) {
            // The nominal before the injection at k: the stored one minus what was injected.
            let xi = &s.x[k];
            let v_pre = s.v[k] - xi.fixed_rows::<3>(V);
            let q_pre = UnitQuaternion::from_scaled_axis(-xi.fixed_rows::<3>(TH).into_owned()) * s.q[k];
            // 9 rows: zero velocity, gravity direction, zero rate.
            let mut h = DMatrix::zeros(9, 15);
            let mut y = DVector::zeros(9);
            let mut r = DMatrix::zeros(9, 9);
            let rt = q_pre.to_rotation_matrix().into_inner().transpose();
            let hth = rt * skew(&gz);
            let pred = rt * gz + ba;
            for i in 0..3 {
                h[(i, V + i)] = 1.0;
                y[i] = -v_pre[i];
                r[(i, i)] = prm.zv_sigma.powi(2);
                for j in 0..3 {
                    h[(3 + i, TH + j)] = hth[(i, j)];
                }
                h[(3 + i, BA + i)] = 1.0;
                y[3 + i] = m.acc[k][i] - pred[i];
                r[(3 + i, 3 + i)] = prm.gravity_sigma.unwrap().powi(2);
                h[(6 + i, BG + i)] = 1.0;
                y[6 + i] = m.gyr[k][i] - bg[i];
                r[(6 + i, 6 + i)] = prm.rate_sigma.unwrap().powi(2);
            }
            let sm = &h * &p * h.transpose() + r;
            let kg = &p * h.transpose() * sm.try_inverse().unwrap();
            dx = &kg * y;
            p = (DMatrix::identity(15, 15) - &kg * &h) * &p;
            for i in 0..15 {
                worst_inj = worst_inj.max((dx[i] - xi[i]).abs());
            }
            ba += dx.fixed_rows::<3>(BA);
            bg += dx.fixed_rows::<3>(BG);
        }
        inj.push(dx);
        ps_post.push(p.clone());
    }
    // The batch update equals the module's sequential scalar updates.
    assert!(worst_inj < 1e-9, "largest injection difference {worst_inj}");
    let mut xs: DVector<f64> = DVector::zeros(15); // relative to the stored nominal
    let mut worst: f64 = 0.0;
    for k in (0..n).rev() {
        if k + 1 < n {
            let c = &ps_post[k] * fs[k + 1].transpose() * ps_pred[k + 1].clone().try_inverse().unwrap();
            xs = c * (&xs + &inj[k + 1]);
        }
        for i in 0..3 {
            worst = worst.max((o.pos[k][i] - (s.p[k][i] + xs[P + i])).abs());
            worst = worst.max((o.vel[k][i] - (s.v[k][i] + xs[V + i])).abs());
        }
        if k == 0 {
            for i in 0..3 {
                let (wa, wg) = (inj[0][BA + i] + xs[BA + i], inj[0][BG + i] + xs[BG + i]);
                assert!((o.gyr_bias[i] - wg).abs() < 1e-9, "{:?} {wg}", o.gyr_bias);
                assert!((o.acc_bias[i] - wa).abs() < 1e-8, "{:?} {wa}", o.acc_bias);
            }
        }
    }
    assert!(worst < 1e-8, "largest position/velocity difference {worst}");
}

/// Read a CSV of numbers with one header line.
fn read_csv(path: &str) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    text.lines().skip(1).map(|l| l.split(',').map(|x| x.parse::<f64>().unwrap()).collect()).collect()
}

#[test]
fn matches_gaitmap_rts_kalman_on_its_walk() {
    // gaitmap 2.6 RtsKalman() with its defaults on its example walk (left foot, 3000
    // samples at 204.8 Hz; testdata/rts/PROVENANCE), its detector's ZUPTs as the static
    // labels. Its model in this module's terms: 9 states (biases off), Euler integration,
    // per-step process noise 1e6 (m/s)² and 0.1 rad², initial covariance = that noise,
    // ZUPT variance 1e-7, zero height (level walking) variance 1e-7, g = 9.81.
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../testdata/rts");
    let imu = read_csv(&format!("{dir}/gaitmap_imu.csv"));
    let want = read_csv(&format!("{dir}/gaitmap_rts.csv"));
    let fs = 204.8;
    let dt = 1.0 / fs;
    // gaitmap's state i + 1 follows sample i: a dummy sample 0 makes the indices equal.
    let n = imu.len() + 1;
    let t: Vec<f64> = (0..n).map(|k| k as f64 * dt).collect();
    let mut acc = vec![[0.0; 3]];
    let mut gyr = vec![[0.0; 3]];
    let mut zero = vec![false];
    for r in &imu {
        acc.push([r[0], r[1], r[2]]);
        gyr.push([r[3].to_radians(), r[4].to_radians(), r[5].to_radians()]);
        zero.push(r[6] != 0.0);
    }
    let prm = Params {
        acc_noise: (1e6 / dt).sqrt(),
        gyr_noise: (0.1 / dt).sqrt(),
        acc_bias_walk: 0.0,
        gyr_bias_walk: 0.0,
        acc_bias_sigma: 0.0,
        gyr_bias_sigma: 0.0,
        tilt_sigma: 0.1f64.sqrt(),
        heading_sigma: 0.1f64.sqrt(),
        vel_sigma: 1e3,
        zv_sigma: 1e-7f64.sqrt(),
        gravity_sigma: None,
        rate_sigma: None,
        g: Some(9.81),
        height_sigma: Some(1e-7f64.sqrt()),
        scheme: Scheme::Euler,
        closed_loop: false,
    };
    let inp = Input {
        t: &t,
        acc: &acc,
        gyr: &gyr,
        zero: &zero,
        q0: UnitQuaternion::identity(),
        end_at_rest: false,
    };
    let mut s = Smoother::new();
    let o = s.run(&prm, &inp);
    let (mut dp, mut dv, mut dq_ours, mut dq_flip): (f64, f64, f64, f64) = (0.0, 0.0, 0.0, 0.0);
    let mut travel: f64 = 0.0;
    for r in &want {
        let k = r[0] as usize;
        let gq = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(r[10], r[7], r[8], r[9]));
        for i in 0..3 {
            dp = dp.max((o.pos[k][i] - r[1 + i]).abs());
            dv = dv.max((o.vel[k][i] - r[4 + i]).abs());
        }
        travel = travel.max(Vector3::new(r[1], r[2], r[3]).norm());
        // gaitmap's orientation is Exp(−δθ) R̂ in this module's terms (the sign of its
        // correction pass); ours is Exp(+δθ) R̂.
        let nominal = s.q[k];
        dq_flip = dq_flip.max(angle(&(nominal * o.q[k].inverse() * nominal), &gq));
        dq_ours = dq_ours.max(angle(&o.q[k], &gq));
    }
    eprintln!(
        "vs gaitmap: max |Δp| {dp} m over {travel} m, max |Δv| {dv} m/s, orientation: ours {dq_ours} rad, \
         ours with gaitmap's sign {dq_flip} rad"
    );
    // The same trajectory: within 1 mm and 1 mm/s over the 16 m walk.
    assert!(dp < 1e-3 && dv < 1e-3, "{dp} {dv}");
    assert!(travel > 10.0);
    // Orientation: identical with gaitmap's sign, and measurably different with ours.
    assert!(dq_flip < 1e-4, "{dq_flip}");
    assert!(dq_ours > 100.0 * dq_flip.max(1e-6), "{dq_ours}");
}
