//! VQF 6D (`orient --method vqf | vqf-offline`): Laidig & Seel, "VQF: Highly accurate IMU
//! orientation estimation with bias estimation and magnetic disturbance rejection",
//! *Information Fusion* 91 (2023) 187–204, doi:10.1016/j.inffus.2022.10.014.
//!
//! Why here: Madgwick's filter (the thesis's, §3.3.3) removes the gyroscope bias once, from
//! the static period before the task; VQF detects rest by itself and re-estimates the bias
//! in *every* rest phase (and, weakly, during motion from the inclination corrections), and
//! low-pass filters the accelerometer in an almost-inertial frame instead of correcting
//! toward the raw specific force at each step (project issue 18, item 2).
//!
//! Why not the `vqf` crate (0.4.1): it is not a faithful port. Its gyroscope step turns
//! about the *biased* rate's axis, its gyroscope rest threshold compares rad/s with the
//! 2 °/s parameter (so the gyroscope never breaks rest), its vertical bias innovation is 0
//! instead of `−(R b)_z` (no forgetting in the unobservable direction), it is f32 only,
//! panics when a 3×3 inverse fails and has no offline variant. On BROAD trial 02 its
//! inclination RMS is 0.99° against the reference package's 0.43° (docs/orient.md, "VQF").
//! So this module implements the algorithm from the paper; the reference implementation
//! (PyPI `vqf` 2.1.2) is used only to produce the test fixture.
//!
//! The estimator, with `Ts` the sampling time and `q = q_acc ⊗ q_gyr` (sensor → earth, z up):
//!
//! 1. **Strap-down** (Algorithm 1, the gyroscope update): `q_gyr ← q_gyr ⊗ exp(½(ω − b̂) Ts)`
//!    on the bias-corrected rate `ω − b̂`.
//! 2. **Inclination correction** (the accelerometer update): the specific force is rotated
//!    into the almost-inertial frame of `q_gyr`, low-pass filtered there (second-order
//!    Butterworth with time constant `τ_acc`, cut-off `f_c = √2/(2π τ_acc)`, mean-initialised
//!    over the first `τ_acc`), rotated by `q_acc` and normalised to `a`; the shortest arc
//!    that maps `a` onto +z, `[√((a_z+1)/2), a_y/(2 q_w), −a_x/(2 q_w), 0]`, is applied on the
//!    left of `q_acc`. So the correction's time constant is `τ_acc`, not a gain per sample.
//! 3. **Rest detection**: rest when, for at least `rest_min_t`, `‖ω − LP(ω)‖ < th_gyr`,
//!    every `|LP(ω)| ≤ bias_clip` and `‖a − LP(a)‖ < th_acc` (LP: Butterworth with
//!    `rest_filter_tau`).
//! 4. **Bias estimation** (Algorithm 2): a Kalman filter on `b̂` with covariance `P` in
//!    units of (0.01 °/s)², `P ← P + V` on the diagonal while below `P0`; in rest the
//!    measurement is `LP(ω)` (`R = I`, variance `W_rest`); in motion it is the rate the
//!    inclination correction implies, `e = (−a_y/Ts + LP(R b̂)_x − (LP(R) b̂)_x,
//!    a_x/Ts + LP(R b̂)_y − (LP(R) b̂)_y, −(LP(R) b̂)_z)` with `R` the matrix of `q`,
//!    variances `W_motion, W_motion, W_motion/vertical_forgetting`. `e` and `b̂` are clipped
//!    to `±bias_clip`. Gain `K = P Rᵀ (W + R P Rᵀ)⁻¹`, `b̂ ← b̂ + K e`, `P ← P − K R P`.
//!    Noise terms from the parameters: `P0 = (100 σ_init)²`, `V = (0.1·100)² Ts/T_forget`,
//!    `W = p²/V + p` with `p = (100 σ)²` for σ = `bias_sigma_motion` and `bias_sigma_rest`.
//!
//! **Offline** ([`offline`], the paper's non-causal variant): run the online filter forwards
//! and, on the reversed stream with negated rates, backwards; fuse the two bias estimates
//! per sample by their information, `b = (P₁⁻¹ + P₂⁻¹)⁻¹ (P₁⁻¹ b₁ − P₂⁻¹ b₂)` (the backward
//! filter estimates `−b`); integrate the gyroscope with that bias; filter the inertial-frame
//! specific force forwards and backwards (zero phase) and apply the inclination correction
//! of step 2 to the filtered signal. Parameters are those of the reference implementation's
//! defaults (`VQFParams`, which the paper's evaluation uses), see [`Params`].

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

/// Parameters (the reference implementation's defaults; units as named).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Params {
    /// Time constant of the accelerometer low-pass filter τ_acc, s.
    pub tau_acc: f64,
    /// Bias estimation during motion (from the inclination correction).
    pub motion_bias: bool,
    /// Bias estimation in detected rest phases.
    pub rest_bias: bool,
    /// Initial bias uncertainty σ_init, °/s.
    pub bias_sigma_init: f64,
    /// Time in which the bias uncertainty grows from 0 to 0.1 °/s, s.
    pub bias_forgetting_time: f64,
    /// Largest bias (and bias innovation), °/s.
    pub bias_clip: f64,
    /// Converged bias uncertainty in motion, °/s.
    pub bias_sigma_motion: f64,
    /// Relative weight of the artificial zero measurement of the vertical bias in motion.
    pub bias_vertical_forgetting: f64,
    /// Converged bias uncertainty in rest, °/s.
    pub bias_sigma_rest: f64,
    /// Shortest rest phase, s.
    pub rest_min_t: f64,
    /// Time constant of the rest detection's low-pass filters, s.
    pub rest_filter_tau: f64,
    /// Rest threshold on the gyroscope deviation, °/s.
    pub rest_th_gyr: f64,
    /// Rest threshold on the accelerometer deviation, m/s².
    pub rest_th_acc: f64,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            tau_acc: 3.0,
            motion_bias: true,
            rest_bias: true,
            bias_sigma_init: 0.5,
            bias_forgetting_time: 100.0,
            bias_clip: 2.0,
            bias_sigma_motion: 0.1,
            bias_vertical_forgetting: 0.0001,
            bias_sigma_rest: 0.03,
            rest_min_t: 1.5,
            rest_filter_tau: 0.5,
            rest_th_gyr: 2.0,
            rest_th_acc: 0.5,
        }
    }
}

/// Second-order Butterworth low-pass coefficients `(b, a₁..₂)` for time constant `tau` and
/// sampling time `ts` (`f_c = √2/(2π τ)`, bilinear transform with prewarping); a
/// pass-through when `τ < Ts/2` (`f_c` above 90 % of Nyquist).
fn butter(tau: f64, ts: f64) -> ([f64; 3], [f64; 2]) {
    if tau < ts / 2.0 {
        return ([1.0, 0.0, 0.0], [0.0, 0.0]);
    }
    let s2 = std::f64::consts::SQRT_2;
    let fc = s2 / (2.0 * std::f64::consts::PI * tau);
    let c = (std::f64::consts::PI * fc * ts).tan();
    let d = c * c + s2 * c + 1.0;
    let b0 = c * c / d;
    ([b0, 2.0 * b0, b0], [2.0 * (c * c - 1.0) / d, (1.0 - s2 * c + c * c) / d])
}

/// A vector low-pass filter (direct form II transposed) whose output is the running mean of
/// its inputs for the first `tau` seconds, then starts in the steady state of that mean (so
/// no single first sample decides the start).
#[derive(Debug, Clone)]
struct Lp<const N: usize> {
    b: [f64; 3],
    a: [f64; 2],
    /// Samples of the initial mean; `None` once filtering.
    init: Option<(f64, [f64; N])>,
    tau: f64,
    ts: f64,
    z: [[f64; N]; 2],
}

// Channel i of several parallel arrays (input, state rows, output): an index reads best.
#[allow(clippy::needless_range_loop)]
impl<const N: usize> Lp<N> {
    fn new(tau: f64, ts: f64) -> Self {
        let (b, a) = butter(tau, ts);
        Lp { b, a, init: Some((0.0, [0.0; N])), tau, ts, z: [[0.0; N]; 2] }
    }

    /// The steady state of a constant input `x`.
    fn set_steady(&mut self, x: &[f64; N]) {
        for i in 0..N {
            self.z[0][i] = x[i] * (1.0 - self.b[0]);
            self.z[1][i] = x[i] * (self.b[2] - self.a[1]);
        }
        self.init = None;
    }

    fn step(&mut self, x: &[f64; N]) -> [f64; N] {
        if let Some((n, sum)) = self.init.as_mut() {
            *n += 1.0;
            let mut out = [0.0; N];
            for i in 0..N {
                sum[i] += x[i];
                out[i] = sum[i] / *n;
            }
            if *n * self.ts >= self.tau {
                self.set_steady(&out);
            }
            return out;
        }
        let mut y = [0.0; N];
        for i in 0..N {
            y[i] = self.b[0] * x[i] + self.z[0][i];
            self.z[0][i] = self.b[1] * x[i] - self.a[0] * y[i] + self.z[1][i];
            self.z[1][i] = self.b[2] * x[i] - self.a[1] * y[i];
        }
        y
    }
}

fn arr3(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// The shortest-arc rotation mapping the unit vector `a` onto +z (step 2); half a turn
/// about x when `a` is within 1e-6 of −z.
fn inclination_correction(a: &Vector3<f64>) -> UnitQuaternion<f64> {
    let qw = ((a.z + 1.0) / 2.0).max(0.0).sqrt();
    let q = if qw > 1e-6 {
        Quaternion::new(qw, 0.5 * a.y / qw, -0.5 * a.x / qw, 0.0)
    } else {
        Quaternion::new(0.0, 1.0, 0.0, 0.0)
    };
    UnitQuaternion::from_quaternion(q)
}

/// `q ⊗ exp(½ ω dt)` (step 1); unchanged for a zero rate.
fn strapdown(q: &UnitQuaternion<f64>, w: &Vector3<f64>, dt: f64) -> UnitQuaternion<f64> {
    let n = w.norm();
    if n > f64::EPSILON {
        let h = n * dt / 2.0;
        let s = h.sin() / n;
        q * UnitQuaternion::from_quaternion(Quaternion::new(h.cos(), s * w.x, s * w.y, s * w.z))
    } else {
        *q
    }
}

/// The online VQF 6D.
#[derive(Debug, Clone)]
pub struct Vqf {
    p: Params,
    ts: f64,
    acc_lp: Lp<3>,
    rest_gyr_lp: Lp<3>,
    rest_acc_lp: Lp<3>,
    r_lp: Lp<9>,
    rb_lp: Lp<2>,
    /// Kalman filter noise terms in (0.01 °/s)² (module doc, step 4).
    p0: f64,
    v: f64,
    w_motion: f64,
    w_vertical: f64,
    w_rest: f64,
    gyr_q: UnitQuaternion<f64>,
    acc_q: UnitQuaternion<f64>,
    bias: Vector3<f64>,
    bias_p: Matrix3<f64>,
    rest_t: f64,
    rest: bool,
    rest_gyr: Vector3<f64>,
}

impl Vqf {
    /// A filter for sampling time `ts` (s), starting at the identity with zero bias.
    pub fn new(p: Params, ts: f64) -> Self {
        let p0 = (p.bias_sigma_init * 100.0).powi(2);
        let v = (0.1 * 100.0f64).powi(2) * ts / p.bias_forgetting_time;
        let pm = (p.bias_sigma_motion * 100.0).powi(2);
        let w_motion = pm * pm / v + pm;
        let pr = (p.bias_sigma_rest * 100.0).powi(2);
        Vqf {
            p,
            ts,
            acc_lp: Lp::new(p.tau_acc, ts),
            rest_gyr_lp: Lp::new(p.rest_filter_tau, ts),
            rest_acc_lp: Lp::new(p.rest_filter_tau, ts),
            r_lp: Lp::new(p.tau_acc, ts),
            rb_lp: Lp::new(p.tau_acc, ts),
            p0,
            v,
            w_motion,
            w_vertical: w_motion / p.bias_vertical_forgetting.max(1e-10),
            w_rest: pr * pr / v + pr,
            gyr_q: UnitQuaternion::identity(),
            acc_q: UnitQuaternion::identity(),
            bias: Vector3::zeros(),
            bias_p: Matrix3::identity() * p0,
            rest_t: 0.0,
            rest: false,
            rest_gyr: Vector3::zeros(),
        }
    }

    /// Start from attitude `q` (sensor → earth) and bias `b` (rad/s) instead.
    pub fn with_start(mut self, q: UnitQuaternion<f64>, b: Vector3<f64>) -> Self {
        self.gyr_q = q;
        self.bias = b;
        self
    }

    /// The attitude, sensor → earth (z up).
    pub fn attitude(&self) -> UnitQuaternion<f64> {
        self.acc_q * self.gyr_q
    }

    /// The gyroscope bias estimate, rad/s.
    pub fn bias(&self) -> Vector3<f64> {
        self.bias
    }

    /// The bias covariance, (0.01 °/s)².
    pub fn bias_cov(&self) -> Matrix3<f64> {
        self.bias_p
    }

    /// Whether the last sample was in a detected rest phase.
    pub fn rest(&self) -> bool {
        self.rest
    }

    /// One sample: `gyr` rad/s, `acc` m/s², `dt` the step to integrate (s; the nominal
    /// `Ts` in the reference).
    pub fn update(&mut self, gyr: &Vector3<f64>, acc: &Vector3<f64>, dt: f64) {
        self.update_gyr(gyr, dt);
        self.update_acc(acc);
    }

    fn update_gyr(&mut self, gyr: &Vector3<f64>, dt: f64) {
        if self.p.rest_bias {
            let lp = Vector3::from(self.rest_gyr_lp.step(&arr3(gyr)));
            let dev = (gyr - lp).norm_squared();
            let clip = self.p.bias_clip.to_radians();
            if dev >= self.p.rest_th_gyr.to_radians().powi(2) || lp.amax() > clip {
                self.rest_t = 0.0;
                self.rest = false;
            }
            self.rest_gyr = lp;
        }
        self.gyr_q = strapdown(&self.gyr_q, &(gyr - self.bias), dt);
    }

    fn update_acc(&mut self, acc: &Vector3<f64>) {
        if *acc == Vector3::zeros() || !acc.iter().all(|x| x.is_finite()) {
            return;
        }
        let ts = self.ts;
        if self.p.rest_bias {
            let lp = Vector3::from(self.rest_acc_lp.step(&arr3(acc)));
            if (acc - lp).norm_squared() >= self.p.rest_th_acc.powi(2) {
                self.rest_t = 0.0;
                self.rest = false;
            } else {
                self.rest_t += ts;
                if self.rest_t >= self.p.rest_min_t {
                    self.rest = true;
                }
            }
        }
        let lp = Vector3::from(self.acc_lp.step(&arr3(&(self.gyr_q * acc))));
        let a = (self.acc_q * lp).normalize();
        if !a.iter().all(|x| x.is_finite()) {
            return;
        }
        self.acc_q = inclination_correction(&a) * self.acc_q;
        if self.p.motion_bias || self.p.rest_bias {
            self.bias_step(&a);
        }
    }

    /// Algorithm 2: the bias Kalman filter (module doc, step 4).
    fn bias_step(&mut self, a: &Vector3<f64>) {
        let clip = self.p.bias_clip.to_radians();
        let b = self.bias;
        let r = *self.attitude().to_rotation_matrix().matrix();
        let rb = r * b;
        let mut flat = [0.0; 9];
        for i in 0..3 {
            for j in 0..3 {
                flat[3 * i + j] = r[(i, j)];
            }
        }
        let rf = self.r_lp.step(&flat);
        let r_lp = Matrix3::from_row_slice(&rf);
        let rb_lp = self.rb_lp.step(&[rb.x, rb.y]);
        let meas = if self.rest && self.p.rest_bias {
            Some((self.rest_gyr - b, Matrix3::identity(), Vector3::repeat(self.w_rest)))
        } else if self.p.motion_bias {
            let pr = r_lp * b;
            Some((
                Vector3::new(-a.y / self.ts + rb_lp[0] - pr.x, a.x / self.ts + rb_lp[1] - pr.y, -pr.z),
                r_lp,
                Vector3::new(self.w_motion, self.w_motion, self.w_vertical),
            ))
        } else {
            None
        };
        for i in 0..3 {
            if self.bias_p[(i, i)] < self.p0 {
                self.bias_p[(i, i)] += self.v;
            }
        }
        let Some((e, r, w)) = meas else { return };
        let e = e.map(|x| x.clamp(-clip, clip));
        let s = Matrix3::from_diagonal(&w) + r * self.bias_p * r.transpose();
        let Some(si) = s.try_inverse() else { return };
        let k = self.bias_p * r.transpose() * si;
        self.bias = (self.bias + k * e).map(|x| x.clamp(-clip, clip));
        self.bias_p -= k * r * self.bias_p;
    }
}

/// What [`offline`] returns, per sample.
#[derive(Debug, Clone)]
pub struct Offline {
    /// Attitude sensor → earth (z up, heading arbitrary).
    pub q: Vec<UnitQuaternion<f64>>,
    /// Fused gyroscope bias, rad/s.
    pub bias: Vec<Vector3<f64>>,
    /// Rest detected forwards or backwards.
    pub rest: Vec<bool>,
}

/// The offline VQF 6D (module doc) on samples `gyr` (rad/s), `acc` (m/s²) with per-sample
/// steps `dt` (`dt[k]` the step before sample k, s) and nominal sampling time `ts` (s).
pub fn offline(gyr: &[Vector3<f64>], acc: &[Vector3<f64>], dt: &[f64], ts: f64, p: Params) -> Offline {
    let n = gyr.len().min(acc.len()).min(dt.len());
    let mut f = Vqf::new(p, ts);
    let mut bias = Vec::with_capacity(n);
    let mut info = Vec::with_capacity(n);
    let mut rest = Vec::with_capacity(n);
    for k in 0..n {
        f.update(&gyr[k], &acc[k], dt[k]);
        bias.push(f.bias());
        info.push(f.bias_cov().try_inverse());
        rest.push(f.rest());
    }
    // Backwards: time reversed, rates negated; the step into sample k is dt[k + 1].
    let mut f = Vqf::new(p, ts);
    for k in (0..n).rev() {
        f.update(&(-gyr[k]), &acc[k], dt.get(k + 1).copied().unwrap_or(ts));
        rest[k] |= f.rest();
        let (Some(i1), Some(i2)) = (info[k], f.bias_cov().try_inverse()) else { continue };
        if let Some(c) = (i1 + i2).try_inverse() {
            bias[k] = c * (i1 * bias[k] - i2 * f.bias());
        }
    }
    // Strap-down with the fused bias, from the identity.
    let mut q3 = Vec::with_capacity(n);
    let mut q = UnitQuaternion::identity();
    for k in 0..n {
        q = strapdown(&q, &(gyr[k] - bias[k]), dt[k]);
        q3.push(q);
    }
    // Zero-phase low-pass of the inertial-frame specific force.
    let mut ai: Vec<[f64; 3]> = (0..n).map(|k| arr3(&(q3[k] * acc[k]))).collect();
    let mut lp = Lp::<3>::new(p.tau_acc, ts);
    for x in ai.iter_mut() {
        *x = lp.step(x);
    }
    if let Some(last) = ai.last().copied() {
        let mut lp = Lp::<3>::new(p.tau_acc, ts);
        lp.set_steady(&last);
        for x in ai.iter_mut().rev() {
            *x = lp.step(x);
        }
    }
    // Inclination correction of the filtered signal.
    let mut acc_q = UnitQuaternion::identity();
    let q = (0..n)
        .map(|k| {
            let a = (acc_q * Vector3::from(ai[k])).normalize();
            if a.iter().all(|x| x.is_finite()) {
                acc_q = inclination_correction(&a) * acc_q;
            }
            acc_q * q3[k]
        })
        .collect();
    Offline { q, bias, rest }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Butterworth coefficients of the reference package for τ = 3 s and 0.5 s at
    /// 100 Hz (`VQF(0.01).coeffs` of PyPI `vqf` 2.1.2: accLpB/A, restGyrLpB/A).
    #[test]
    fn butterworth_coefficients_match_the_reference() {
        let (b, a) = butter(3.0, 0.01);
        let rb = [5.537088374607681e-06, 1.1074176749215362e-05, 5.537088374607681e-06];
        let ra = [-1.9933333579016177, 0.9933555062551163];
        for i in 0..3 {
            assert!((b[i] - rb[i]).abs() < 1e-18, "{b:?}");
        }
        for i in 0..2 {
            assert!((a[i] - ra[i]).abs() < 1e-14, "{a:?}");
        }
        let (b, a) = butter(0.5, 0.01);
        assert!((b[0] - 0.000196065872395716).abs() < 1e-16);
        assert!((a[0] + 1.9600051762777628).abs() < 1e-14 && (a[1] - 0.9607894397673457).abs() < 1e-14);
        // The Kalman noise terms (reference: biasP0 2500, biasV 0.01, biasMotionW 1000100,
        // biasRestW 8109, biasVerticalW 1.0001e10).
        let f = Vqf::new(Params::default(), 0.01);
        assert!((f.p0 - 2500.0).abs() < 1e-9 && (f.v - 0.01).abs() < 1e-15);
        assert!((f.w_motion - 1000100.0).abs() < 1e-6 && (f.w_rest - 8109.0).abs() < 1e-9);
        assert!((f.w_vertical / 1.0001e10 - 1.0).abs() < 1e-12);
    }

    /// A constant rate about a tilted axis with a known gyroscope bias (1.13 °/s), interleaved
    /// with rest phases: the online filter has the bias within 0.01 °/s at the end of each
    /// rest, the offline one within 0.02 °/s inside them (the converged rest uncertainty
    /// `bias_sigma_rest` is 0.03 °/s), and after the first rest the inclination stays within
    /// 0.05° of the truth while rotating (no specific force but gravity).
    #[test]
    fn constant_rate_with_bias_recovers_the_bias() {
        let ts = 0.01;
        let bias = Vector3::new(0.01, -0.015, 0.008); // rad/s ≈ 0.57, −0.86, 0.46 °/s
        let rate = Vector3::new(0.2, 0.3, -0.4);
        let mut truth = UnitQuaternion::from_euler_angles(0.3, -0.2, 0.5);
        let mut f = Vqf::new(Params::default(), ts).with_start(truth, Vector3::zeros());
        let g = Vector3::new(0.0, 0.0, 9.81);
        let mut worst_incl: f64 = 0.0;
        // 10 s rest, 10 s rotating, 10 s rest, 10 s rotating.
        for k in 0..4000 {
            let moving = (1000..2000).contains(&k) || k >= 3000;
            let w = if moving { rate } else { Vector3::zeros() };
            truth = strapdown(&truth, &w, ts);
            let acc = truth.inverse() * g;
            f.update(&(w + bias), &acc, ts);
            if k >= 1000 {
                let est = f.attitude().inverse() * Vector3::z();
                let tru = truth.inverse() * Vector3::z();
                worst_incl = worst_incl.max(est.angle(&tru).to_degrees());
            }
            if k == 999 || k == 2999 {
                assert!(f.rest(), "rest not detected at sample {k}");
                let err = (f.bias() - bias).norm().to_degrees();
                assert!(err < 0.01, "bias error {err} °/s at sample {k}");
            }
        }
        assert!(worst_incl < 0.05, "inclination error {worst_incl}°");
        // Offline: the fused bias is the true one within 0.02 °/s in the rests.
        let mut truth = UnitQuaternion::from_euler_angles(0.3, -0.2, 0.5);
        let (mut gy, mut ac) = (Vec::new(), Vec::new());
        for k in 0..4000 {
            let w = if (1000..2000).contains(&k) || k >= 3000 { rate } else { Vector3::zeros() };
            truth = strapdown(&truth, &w, ts);
            gy.push(w + bias);
            ac.push(truth.inverse() * g);
        }
        let off = offline(&gy, &ac, &vec![ts; 4000], ts, Params::default());
        for k in [200, 900, 2500, 2900] {
            let err = (off.bias[k] - bias).norm().to_degrees();
            assert!(err < 0.02, "offline bias error {err} °/s at sample {k}");
        }
    }

    fn csv(name: &str) -> Vec<Vec<f64>> {
        let path = format!("{}/../../testdata/orient/{name}", env!("CARGO_MANIFEST_DIR"));
        let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
        text.lines()
            .filter(|l| !l.starts_with('#'))
            .map(|l| l.split(',').map(|x| x.parse().unwrap_or(f64::NAN)).collect())
            .collect()
    }

    /// The reference implementation (PyPI `vqf` 2.1.2, `VQF(Ts).updateBatch` and
    /// `offlineVQF`) on 22 s of BROAD trial 14 (testdata/orient/PROVENANCE.md): the same
    /// attitude within 1e-6° and the same bias within 1e-9 rad/s at every stored row, and
    /// the same rest flags (the excerpt has 430 rest samples).
    #[test]
    fn matches_the_reference_implementation_on_broad() {
        let input = csv("vqf_broad14_input.csv");
        let refs = csv("vqf_broad14_ref.csv");
        let ts = 5.0 / (1.0 / 0.0035);
        let gyr: Vec<Vector3<f64>> = input.iter().map(|r| Vector3::new(r[0], r[1], r[2])).collect();
        let acc: Vec<Vector3<f64>> = input.iter().map(|r| Vector3::new(r[3], r[4], r[5])).collect();
        assert_eq!(gyr.len(), 1258);
        let mut f = Vqf::new(Params::default(), ts);
        let mut online = Vec::new();
        for k in 0..gyr.len() {
            f.update(&gyr[k], &acc[k], ts);
            online.push((f.attitude(), f.bias(), f.rest()));
        }
        let off = offline(&gyr, &acc, &vec![ts; gyr.len()], ts, Params::default());
        let quat = |r: &[f64]| UnitQuaternion::from_quaternion(Quaternion::new(r[0], r[1], r[2], r[3]));
        let (mut worst_q, mut worst_b, mut rests) = (0.0f64, 0.0f64, 0);
        for r in &refs {
            let k = r[0] as usize;
            let (q, b, rest) = online[k];
            worst_q = worst_q.max(q.angle_to(&quat(&r[1..5])).to_degrees());
            worst_b = worst_b.max((b - Vector3::new(r[5], r[6], r[7])).amax());
            assert_eq!(rest, r[8] == 1.0, "rest flag at row {k}");
            rests += usize::from(rest);
            worst_q = worst_q.max(off.q[k].angle_to(&quat(&r[9..13])).to_degrees());
            worst_b = worst_b.max((off.bias[k] - Vector3::new(r[13], r[14], r[15])).amax());
        }
        assert!(rests > 50, "the excerpt's rest is not exercised: {rests} rows");
        assert!(worst_q < 1e-9, "attitude differs by {worst_q}°");
        assert!(worst_b < 1e-12, "bias differs by {worst_b} rad/s");
    }
}
