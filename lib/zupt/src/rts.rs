//! Offline smoother (`zupt --method rts`, issue 18 item 3): a zero-velocity-aided
//! error-state Kalman filter over one task, smoothed with Rauch–Tung–Striebel.
//!
//! Why: plain ZUPT and its linear de-drift treat each dynamic interval alone and only
//! remove velocity; a filter sees the whole task, learns the gyroscope and accelerometer
//! biases and the tilt in the static samples, and the smoother lets every static sample
//! correct the samples before it as well as after it.
//!
//! Over 600 lines because the forward filter and the backward pass share private buffers
//! and F's blocks, and the `--rts-*` flags sit beside the parameters they set.
//!
//! **Model** (Solà 2017, "Quaternion kinematics for the error-state Kalman filter",
//! arXiv:1711.02508, §5 error-state kinematics with the *global* angular error of §7; equation
//! numbers not re-checked in this session, so sections are cited). The nominal state
//! integrates the calibrated sensor-frame `acc` and `gyr` from orient's `q` at the task's first
//! sample (S → T) with the nominal biases `b̂_a`, `b̂_g`:
//!
//! ```text
//! q_k = q_{k−1} ⊗ Exp(Δt ((ω_{k−1} + ω_k)/2 − b̂_g))   u_k = R(q_k)(a_k − b̂_a)
//! v_k = v_{k−1} + Δt ((u_{k−1} + u_k)/2 − g e_z)      p_k = p_{k−1} + Δt (v_{k−1} + v_k)/2
//! ```
//!
//! (trapezoid, the integration `vel_ddi`/`vel_zupt` use). Closed loop (the default): after
//! the updates of a static sample the estimate is injected into the nominal state and the
//! error reset (Solà §6.2–6.3), so the linearisation follows the corrected attitude. Open loop
//! (never corrected during the forward pass, as in Simón Colomar, Nilsson & Händel 2012,
//! "Smoothing for ZUPT-aided INSs", and gaitmap's `RtsKalman`) is kept for the peer test: on
//! 20 s chapter-3 tasks with a 0.8 °/s residual gyroscope bias its nominal tilt reached 16°
//! and the linearisation failed. The error state `δx = [δp, δv, δθ, δb_a, δb_g]` (15) is
//! *true − nominal*, with `R_true = Exp(δθ) R̂` (global frame) and `b_true = b̂ + δb`.
//! Linearising
//! `R_true (a − b_a)` = `R̂a + [δθ]× R̂a − R̂ δb_a` gives (Solà §5.3.3 with §7):
//!
//! ```text
//! δp_k = δp_{k−1} + Δt δv_{k−1}
//! δv_k = δv_{k−1} − Δt [ū]× δθ_{k−1} − Δt R̄ δb_a      ū = (u_{k−1} + u_k)/2, R̄ = R(q_{k−1})
//! δθ_k = δθ_{k−1} − Δt R̄ δb_g
//! δb_k = δb_{k−1}
//! ```
//!
//! with process noise (continuous densities, Solà §5.4.3 in density form)
//! `Q = diag(0, N_a² Δt I, N_g² Δt I, σ_ba² Δt I, σ_bg² Δt I)`: `N_a`, `N_g` the noise densities
//! (velocity and angle random walk), `σ_ba`, `σ_bg` the bias random walks.
//!
//! **Observations**, in every static sample (`phase == 0` or the detector's zero velocity,
//! and the task's last sample in phase mode, where the task ends at rest), as scalar updates
//! (Skog et al. 2010 / OpenShoe for the zero velocity):
//!
//! - zero velocity: `0 = v̂ + δv + n`, `H = [0 I 0 0 0]`;
//! - gravity direction (inclination pseudo-measurement): at rest `a = R_trueᵀ g e_z + b_a + n`;
//!   with `R_trueᵀ = R̂ᵀ(I − [δθ]×)` the innovation is `a − R̂ᵀ g e_z` and
//!   `H = [0 0 R̂ᵀ[g e_z]× I 0]`;
//! - zero angular rate: `ω = b_g + n`, `H = [0 0 0 0 I]`.
//!
//! The forward filter stores the updated covariances `P_{k|k}`, the error states (in closed
//! loop the injected corrections), F's blocks and,
//! per scalar update, its gain, row and weighted innovation. **Smoothing** is the RTS smoother
//! (Rauch, Tung & Striebel 1965, AIAA J. 3(8)) in Bierman's modified Bryson–Frazier form
//! (Bierman 1977, "Factorization methods for discrete sequential estimation", ch. X), which gives
//! the same smoothed means without inverting `P_{k|k−1}` at each sample:
//!
//! ```text
//! λ̂_N = 0;  x_{k|N} = x_{k|k} − P_{k|k} λ̂_k
//! per scalar update j of sample k (last first):  λ ← −hⱼᵀ νⱼ/sⱼ + (I − kⱼhⱼ)ᵀ λ
//! λ̂_{k−1} = F_kᵀ λ
//! ```
//!
//! (`rts_tests.rs` checks it against the textbook RTS recursion with the explicit inverse).
//! In closed loop `x_{k|k}` is 0 (relative to the injected nominal) and `λ` is unchanged. The
//! outputs are `v̂ + δv_{k|N}` and the smoothed position *state* `p̂ + δp_{k|N}`, and the
//! smoothed orientation `Exp(δθ_{k|N}) R̂` (the sign follows from the error definition above;
//! gaitmap 2.6 applies `Exp(+δθ)` to an error defined the other way round, see docs/zupt.md).

use nalgebra::{Matrix3, SMatrix, SVector, UnitQuaternion, Vector3};

type Mat15 = SMatrix<f64, 15, 15>;
type Vec15 = SVector<f64, 15>;

const P: usize = 0;
const V: usize = 3;
const TH: usize = 6;
const BA: usize = 9;
const BG: usize = 12;

/// How the nominal state is integrated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scheme {
    /// Trapezoid over samples k−1 and k (the default; the integration of `vel_zupt`).
    Trapezoid,
    /// gaitmap's `simple_navigation_equations`: `q_k = q_{k−1} ⊗ Exp(Δt ω_k)`, `u_k = R(q_k) a_k`,
    /// `v_k = v_{k−1} + Δt (u_k − g)`, `p_k = p_{k−1} + Δt v_{k−1} + Δt²(u_k − g)/2`, and its
    /// `F` (`δv` from `−Δt [u_k]×`). For the peer comparison only.
    Euler,
}

/// Noise and switches of the smoother. Defaults: the `bluebuddy` sensor model
/// (docs/imu-sim.md, "The bluebuddy preset") and docs/zupt.md's choices.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Params {
    /// Accelerometer noise density N_a, m/s²/√Hz (velocity random walk).
    pub acc_noise: f64,
    /// Gyroscope noise density N_g, rad/s/√Hz (angle random walk).
    pub gyr_noise: f64,
    /// Accelerometer bias random walk, m/s²/√s.
    pub acc_bias_walk: f64,
    /// Gyroscope bias random walk, rad/s/√s.
    pub gyr_bias_walk: f64,
    /// Initial accelerometer bias σ, m/s².
    pub acc_bias_sigma: f64,
    /// Initial gyroscope bias σ, rad/s.
    pub gyr_bias_sigma: f64,
    /// Initial tilt σ (about the task frame's x and y), rad.
    pub tilt_sigma: f64,
    /// Initial heading σ (about z), rad: 0 by default, the task frame's x is defined by the
    /// sensor at the task's first sample.
    pub heading_sigma: f64,
    /// Initial velocity σ, m/s (a task starts at rest).
    pub vel_sigma: f64,
    /// Zero-velocity observation σ, m/s.
    pub zv_sigma: f64,
    /// Gravity-direction observation σ, m/s² (`None`: not used).
    pub gravity_sigma: Option<f64>,
    /// Zero-angular-rate observation σ, rad/s (`None`: not used).
    pub rate_sigma: Option<f64>,
    /// Gravity, m/s²; `None`: the mean ‖acc‖ over the task's static samples (9.81 without any).
    pub g: Option<f64>,
    /// Zero height in static samples, σ in m (gaitmap's `level_walking`; `None`: not used).
    pub height_sigma: Option<f64>,
    pub scheme: Scheme,
    /// Inject the estimate into the nominal state after each static sample and reset the
    /// error (closed loop, the default); `false`: open loop, as gaitmap.
    pub closed_loop: bool,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            // 200 µg/√Hz (docs/imu-sim.md, bluebuddy white noise).
            acc_noise: 200e-6 * crate::G,
            // bluebuddy's 7 mdps/√Hz = 1.22e-4 rad/s/√Hz, raised to 4e-4 on the tuning split
            // (docs/zupt.md): it also stands for the gyroscope's scale and axis errors, which
            // the 15 states do not model.
            gyr_noise: 4e-4,
            // 1.3e-4 m/s²/√s and 4e-4 dps/√s (bluebuddy bias random walks).
            acc_bias_walk: 1.3e-4,
            gyr_bias_walk: 4e-4_f64.to_radians(),
            // bluebuddy turn-on bias N(0, 3 mg) and N(0, 0.3 dps) per axis: the calibration
            // session's bias differs from the recording's by that much.
            acc_bias_sigma: 3e-3 * crate::G,
            gyr_bias_sigma: 0.3_f64.to_radians(),
            // orient's tilt at the task's first sample: ≈ 3 mg of bias is 0.003 rad; 0.01 rad
            // leaves room for motion in its static window (docs/zupt.md).
            tilt_sigma: 0.01,
            heading_sigma: 0.0,
            vel_sigma: 1e-3,
            // Tuning split (docs/zupt.md): 5 mm/s, the hand at a labelled rest is not still.
            zv_sigma: 0.005,
            gravity_sigma: Some(0.05),
            rate_sigma: Some(0.01),
            g: None,
            height_sigma: None,
            scheme: Scheme::Trapezoid,
            closed_loop: true,
        }
    }
}

impl Params {
    /// The flags' names of the values that must be finite and ≥ 0 (σ > 0 for observations).
    pub fn check(&self) -> Result<(), String> {
        for (v, name) in [
            (self.acc_noise, "--rts-acc-noise"),
            (self.gyr_noise, "--rts-gyr-noise"),
            (self.acc_bias_walk, "--rts-acc-bias-walk"),
            (self.gyr_bias_walk, "--rts-gyr-bias-walk"),
            (self.acc_bias_sigma, "--rts-acc-bias"),
            (self.gyr_bias_sigma, "--rts-gyr-bias"),
            (self.tilt_sigma, "--rts-tilt"),
            (self.heading_sigma, "--rts-heading"),
            (self.vel_sigma, "--rts-vel0"),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(format!("{name} must be >= 0, got {v}"));
            }
        }
        for (v, name) in [
            (Some(self.zv_sigma), "--rts-zv"),
            (self.gravity_sigma, "--rts-gravity"),
            (self.rate_sigma, "--rts-rate"),
            (self.g, "--rts-g"),
            (self.height_sigma, "height σ"),
        ] {
            if let Some(v) = v
                && !(v > 0.0 && v.is_finite())
            {
                return Err(format!("{name} must be > 0, got {v}"));
            }
        }
        Ok(())
    }
}

/// The `--rts-*` flags of `zupt` (flattened into its arguments); each flag given replaces
/// its default in [`Params`].
#[cfg(feature = "clap")]
#[derive(Debug, Clone, clap::Args)]
pub struct Flags {
    /// Accelerometer noise density, m/s²/√Hz [default: 200 µg/√Hz = 0.00196].
    #[arg(long, value_name = "M_S2_RTHZ")]
    pub rts_acc_noise: Option<f64>,
    /// Gyroscope noise density, rad/s/√Hz [default: 4e-4; the sensor's 7 mdps/√Hz = 1.22e-4
    /// raised on the tuning split, docs/zupt.md].
    #[arg(long, value_name = "RAD_S_RTHZ")]
    pub rts_gyr_noise: Option<f64>,
    /// Accelerometer bias random walk, m/s²/√s [default: 1.3e-4].
    #[arg(long, value_name = "M_S2_RTS")]
    pub rts_acc_bias_walk: Option<f64>,
    /// Gyroscope bias random walk, rad/s/√s [default: 4e-4 dps/√s = 7.0e-6].
    #[arg(long, value_name = "RAD_S_RTS")]
    pub rts_gyr_bias_walk: Option<f64>,
    /// Initial accelerometer bias σ, m/s² [default: 3 mg = 0.0294].
    #[arg(long, value_name = "M_S2")]
    pub rts_acc_bias: Option<f64>,
    /// Initial gyroscope bias σ, rad/s [default: 0.3 dps = 0.00524].
    #[arg(long, value_name = "RAD_S")]
    pub rts_gyr_bias: Option<f64>,
    /// Initial tilt σ, rad [default: 0.01].
    #[arg(long, value_name = "RAD")]
    pub rts_tilt: Option<f64>,
    /// Zero-velocity observation σ, m/s [default: 0.005].
    #[arg(long, value_name = "M_S")]
    pub rts_zv: Option<f64>,
    /// Gravity-direction observation σ in static samples, m/s² [default: 0.05].
    #[arg(long, value_name = "M_S2")]
    pub rts_gravity: Option<f64>,
    /// Zero-angular-rate observation σ in static samples, rad/s [default: 0.01].
    #[arg(long, value_name = "RAD_S")]
    pub rts_rate: Option<f64>,
    /// Do not observe the gravity direction.
    #[arg(long)]
    pub rts_no_gravity: bool,
    /// Do not observe zero angular rate.
    #[arg(long)]
    pub rts_no_rate: bool,
    /// Gravity, m/s² [default: the mean ‖acc‖ over the task's static samples].
    #[arg(long, value_name = "M_S2")]
    pub rts_g: Option<f64>,
}

#[cfg(feature = "clap")]
impl Flags {
    /// The smoother's parameters: each flag given replaces its default.
    pub fn params(&self) -> Params {
        let d = Params::default();
        Params {
            acc_noise: self.rts_acc_noise.unwrap_or(d.acc_noise),
            gyr_noise: self.rts_gyr_noise.unwrap_or(d.gyr_noise),
            acc_bias_walk: self.rts_acc_bias_walk.unwrap_or(d.acc_bias_walk),
            gyr_bias_walk: self.rts_gyr_bias_walk.unwrap_or(d.gyr_bias_walk),
            acc_bias_sigma: self.rts_acc_bias.unwrap_or(d.acc_bias_sigma),
            gyr_bias_sigma: self.rts_gyr_bias.unwrap_or(d.gyr_bias_sigma),
            tilt_sigma: self.rts_tilt.unwrap_or(d.tilt_sigma),
            zv_sigma: self.rts_zv.unwrap_or(d.zv_sigma),
            gravity_sigma: if self.rts_no_gravity { None } else { self.rts_gravity.or(d.gravity_sigma) },
            rate_sigma: if self.rts_no_rate { None } else { self.rts_rate.or(d.rate_sigma) },
            g: self.rts_g.or(d.g),
            ..d
        }
    }
}

/// One task's input: sample times (s), calibrated sensor-frame `acc` (m/s²) and `gyr`
/// (rad/s), the static samples, the attitude at the first sample (S → T).
pub struct Input<'a> {
    pub t: &'a [f64],
    pub acc: &'a [[f64; 3]],
    pub gyr: &'a [[f64; 3]],
    pub zero: &'a [bool],
    pub q0: UnitQuaternion<f64>,
    /// The last sample is at rest (a task ends at the offset of its phase 4).
    pub end_at_rest: bool,
}

/// Smoothed trajectory of one task.
#[derive(Debug, Clone, Default)]
pub struct Output {
    /// Velocity, m/s, task frame.
    pub vel: Vec<[f64; 3]>,
    /// Position (the smoothed position state), m, task frame.
    pub pos: Vec<[f64; 3]>,
    /// Smoothed attitude S → T.
    pub q: Vec<UnitQuaternion<f64>>,
    /// Smoothed accelerometer and gyroscope biases at the first sample, m/s², rad/s.
    pub acc_bias: [f64; 3],
    pub gyr_bias: [f64; 3],
    /// Gravity used, m/s².
    pub g: f64,
    /// Samples with observations.
    pub updates: usize,
}

/// A scalar update kept for the backward pass: row `h`, gain `k`, `ν/s`.
#[derive(Clone, Copy)]
struct Upd {
    h: Vec15,
    k: Vec15,
    w: f64,
}

/// The smoother's buffers, reused from task to task (bounded by the longest task).
#[derive(Default)]
pub struct Smoother {
    q: Vec<UnitQuaternion<f64>>,
    v: Vec<Vector3<f64>>,
    p: Vec<Vector3<f64>>,
    x: Vec<Vec15>,
    cov: Vec<Mat15>,
    /// F of the step into sample k + 1.
    blk: Vec<Blocks>,
    upd: Vec<Upd>,
    /// Index of sample k's first update in `upd` (k + 1: one past its last).
    first_upd: Vec<u32>,
}

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// The non-identity blocks of `F_k = I + A`: `A_pv = Δt I`, `A_vθ`, `A_va`, `A_θg`.
struct Blocks {
    dt: f64,
    vth: Matrix3<f64>,
    va: Matrix3<f64>,
    thg: Matrix3<f64>,
}

impl Blocks {
    fn new(dt: f64, ubar: &Vector3<f64>, rbar: &Matrix3<f64>) -> Blocks {
        Blocks { dt, vth: -skew(ubar) * dt, va: -rbar * dt, thg: -rbar * dt }
    }

    /// `P ← F P Fᵀ`, using that A is zero outside four 3×3 blocks (Solà §5.4: `F_x P F_xᵀ`).
    fn propagate(&self, pm: &mut Mat15) {
        // M = A P: rows p, v, θ only.
        let mut m = SMatrix::<f64, 9, 15>::zeros();
        m.fixed_view_mut::<3, 15>(0, 0).copy_from(&(pm.fixed_view::<3, 15>(V, 0) * self.dt));
        m.fixed_view_mut::<3, 15>(3, 0)
            .copy_from(&(self.vth * pm.fixed_view::<3, 15>(TH, 0) + self.va * pm.fixed_view::<3, 15>(BA, 0)));
        m.fixed_view_mut::<3, 15>(6, 0).copy_from(&(self.thg * pm.fixed_view::<3, 15>(BG, 0)));
        // M Aᵀ: rows and columns p, v, θ.
        let mut mat = SMatrix::<f64, 9, 9>::zeros();
        mat.fixed_view_mut::<9, 3>(0, 0).copy_from(&(m.fixed_view::<9, 3>(0, V) * self.dt));
        mat.fixed_view_mut::<9, 3>(0, 3).copy_from(
            &(m.fixed_view::<9, 3>(0, TH) * self.vth.transpose()
                + m.fixed_view::<9, 3>(0, BA) * self.va.transpose()),
        );
        mat.fixed_view_mut::<9, 3>(0, 6).copy_from(&(m.fixed_view::<9, 3>(0, BG) * self.thg.transpose()));
        // P + M + Mᵀ + M Aᵀ.
        let mut top = pm.fixed_view_mut::<9, 15>(0, 0);
        top += m;
        let mut left = pm.fixed_view_mut::<15, 9>(0, 0);
        left += m.transpose();
        let mut core = pm.fixed_view_mut::<9, 9>(0, 0);
        core += mat;
    }

    /// `x ← F x`.
    fn apply(&self, x: &mut Vec15) {
        let dv = x.fixed_rows::<3>(V).into_owned();
        let dth = x.fixed_rows::<3>(TH).into_owned();
        let dba = x.fixed_rows::<3>(BA).into_owned();
        let dbg = x.fixed_rows::<3>(BG).into_owned();
        let mut r = x.fixed_rows_mut::<3>(P);
        r += dv * self.dt;
        let mut r = x.fixed_rows_mut::<3>(V);
        r += self.vth * dth + self.va * dba;
        let mut r = x.fixed_rows_mut::<3>(TH);
        r += self.thg * dbg;
    }

    /// `λ ← Fᵀ λ`.
    fn apply_t(&self, l: &mut Vec15) {
        let lp = l.fixed_rows::<3>(P).into_owned();
        let lv = l.fixed_rows::<3>(V).into_owned();
        let lth = l.fixed_rows::<3>(TH).into_owned();
        let mut r = l.fixed_rows_mut::<3>(V);
        r += lp * self.dt;
        let mut r = l.fixed_rows_mut::<3>(TH);
        r += self.vth.transpose() * lv;
        let mut r = l.fixed_rows_mut::<3>(BA);
        r += self.va.transpose() * lv;
        let mut r = l.fixed_rows_mut::<3>(BG);
        r += self.thg.transpose() * lth;
    }
}

/// Process noise added at one step of `dt` seconds (diagonal).
fn add_q(pm: &mut Mat15, prm: &Params, dt: f64) {
    let d = [
        (V, prm.acc_noise * prm.acc_noise * dt),
        (TH, prm.gyr_noise * prm.gyr_noise * dt),
        (BA, prm.acc_bias_walk * prm.acc_bias_walk * dt),
        (BG, prm.gyr_bias_walk * prm.gyr_bias_walk * dt),
    ];
    for (b, q) in d {
        for i in b..b + 3 {
            pm[(i, i)] += q;
        }
    }
}

fn v3(a: &[f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

impl Smoother {
    pub fn new() -> Smoother {
        Smoother::default()
    }

    /// One scalar update: `y` the innovation of the nominal state (measurement minus its
    /// prediction from the nominal), `h` the row, `r2` the noise variance (Solà §6.1).
    fn update(&mut self, x: &mut Vec15, pm: &mut Mat15, h: Vec15, y: f64, r2: f64) {
        // P hᵀ from h's non-zero entries only (one for a zero-velocity or rate row, four for
        // a gravity row).
        let mut ph = Vec15::zeros();
        for (j, &hj) in h.iter().enumerate() {
            if hj != 0.0 {
                ph.axpy(hj, &pm.column(j), 1.0);
            }
        }
        let s = h.dot(&ph) + r2;
        if !(s > 0.0 && s.is_finite()) {
            return;
        }
        let nu = y - h.dot(x);
        let k = ph / s;
        *x += k * nu;
        // P ← P − K S Kᵀ = P − (Ph)(Ph)ᵀ/s.
        pm.ger(-1.0 / s, &ph, &ph, 1.0);
        self.upd.push(Upd { h, k, w: nu / s });
    }

    /// Smooth one task. Lengths: `t`, `acc`, `gyr`, `zero` the same (the shortest is used).
    pub fn run(&mut self, prm: &Params, inp: &Input<'_>) -> Output {
        let n = inp.t.len().min(inp.acc.len()).min(inp.gyr.len()).min(inp.zero.len());
        let mut out = Output::default();
        if n == 0 {
            return out;
        }
        let t = inp.t;
        let acc: Vec<Vector3<f64>> = inp.acc[..n].iter().map(v3).collect();
        let gyr: Vec<Vector3<f64>> = inp.gyr[..n].iter().map(v3).collect();
        let zero = |k: usize| inp.zero[k] || (inp.end_at_rest && k + 1 == n && k > 0);
        let g = prm.g.unwrap_or_else(|| {
            let (s, c) =
                (0..n).filter(|&k| zero(k)).fold((0.0, 0usize), |(s, c), k| (s + acc[k].norm(), c + 1));
            if c > 0 { s / c as f64 } else { crate::G }
        });
        let gz = Vector3::new(0.0, 0.0, g);
        self.x.clear();
        self.q.clear();
        self.blk.clear();
        self.v.clear();
        self.p.clear();
        self.cov.clear();
        self.upd.clear();
        self.first_upd.clear();

        // ---- forward: nominal integration and the error-state filter.
        let mut q = inp.q0;
        let mut v = Vector3::zeros();
        let mut p = Vector3::zeros();
        // Nominal biases: 0, and in closed loop the injected estimates.
        let mut ba = Vector3::zeros();
        let mut bg = Vector3::zeros();
        let mut x = Vec15::zeros();
        let mut pm = Mat15::zeros();
        for (b, s) in [(V, prm.vel_sigma), (BA, prm.acc_bias_sigma), (BG, prm.gyr_bias_sigma)] {
            for i in b..b + 3 {
                pm[(i, i)] = s * s;
            }
        }
        pm[(TH, TH)] = prm.tilt_sigma * prm.tilt_sigma;
        pm[(TH + 1, TH + 1)] = prm.tilt_sigma * prm.tilt_sigma;
        pm[(TH + 2, TH + 2)] = prm.heading_sigma * prm.heading_sigma;
        let mut u_prev = q * acc[0];
        for k in 0..n {
            if k > 0 {
                let dt = t[k] - t[k - 1];
                let (qn, un, vn, pn) = match prm.scheme {
                    Scheme::Trapezoid => {
                        let w = 0.5 * (gyr[k - 1] + gyr[k]) - bg;
                        let qn = q * UnitQuaternion::from_scaled_axis(dt * w);
                        let un = qn * (acc[k] - ba);
                        let vn = v + dt * (0.5 * (u_prev + un) - gz);
                        (qn, un, vn, p + 0.5 * dt * (v + vn))
                    }
                    Scheme::Euler => {
                        let qn = q * UnitQuaternion::from_scaled_axis(dt * (gyr[k] - bg));
                        let un = qn * (acc[k] - ba);
                        let f = un - gz;
                        (qn, un, v + dt * f, p + dt * v + 0.5 * dt * dt * f)
                    }
                };
                (q, v, p) = (qn, vn, pn);
                // F of this step from the nominal it was integrated with (u_{k−1}, q_{k−1}
                // after their injection, u_k, q_k before this sample's).
                let bl = match prm.scheme {
                    Scheme::Trapezoid => Blocks::new(
                        dt,
                        &(0.5 * (u_prev + un)),
                        &self.q[k - 1].to_rotation_matrix().into_inner(),
                    ),
                    Scheme::Euler => Blocks::new(dt, &un, &q.to_rotation_matrix().into_inner()),
                };
                bl.apply(&mut x);
                bl.propagate(&mut pm);
                add_q(&mut pm, prm, dt);
                self.blk.push(bl);
                u_prev = un;
            }
            self.first_upd.push(self.upd.len() as u32);
            if zero(k) {
                out.updates += 1;
                let mut e = Vec15::zeros();
                for i in 0..3 {
                    e.fill(0.0);
                    e[V + i] = 1.0;
                    self.update(&mut x, &mut pm, e, -v[i], prm.zv_sigma * prm.zv_sigma);
                }
                if let Some(s) = prm.gravity_sigma {
                    let rt = q.to_rotation_matrix().into_inner().transpose();
                    let pred = rt * gz + ba;
                    let hth = rt * skew(&gz);
                    for i in 0..3 {
                        e.fill(0.0);
                        for j in 0..3 {
                            e[TH + j] = hth[(i, j)];
                        }
                        e[BA + i] = 1.0;
                        self.update(&mut x, &mut pm, e, acc[k][i] - pred[i], s * s);
                    }
                }
                if let Some(s) = prm.rate_sigma {
                    for i in 0..3 {
                        e.fill(0.0);
                        e[BG + i] = 1.0;
                        self.update(&mut x, &mut pm, e, gyr[k][i] - bg[i], s * s);
                    }
                }
                if let Some(s) = prm.height_sigma {
                    e.fill(0.0);
                    e[P + 2] = 1.0;
                    self.update(&mut x, &mut pm, e, -p[2], s * s);
                }
                pm = 0.5 * (pm + pm.transpose());
                if prm.closed_loop {
                    // Injection and reset (Solà §6.2–6.3; the reset Jacobian G = I + [δθ/2]×
                    // is taken as I, first order): the nominal takes the estimate, the error
                    // mean is 0 again, and the next step is integrated from the corrected state.
                    p += x.fixed_rows::<3>(P);
                    v += x.fixed_rows::<3>(V);
                    q = UnitQuaternion::from_scaled_axis(x.fixed_rows::<3>(TH).into_owned()) * q;
                    ba += x.fixed_rows::<3>(BA);
                    bg += x.fixed_rows::<3>(BG);
                    u_prev = q * (acc[k] - ba);
                    self.x.push(x);
                    x = Vec15::zeros();
                }
            }
            if k == 0 {
                out.acc_bias = ba.into();
                out.gyr_bias = bg.into();
            }
            if !prm.closed_loop || !zero(k) {
                self.x.push(x);
            }
            self.q.push(q);
            self.v.push(v);
            self.p.push(p);
            self.cov.push(pm);
        }
        self.first_upd.push(self.upd.len() as u32);

        // ---- backward: modified Bryson–Frazier form of the RTS smoother (module docs).
        out.vel = vec![[0.0; 3]; n];
        out.pos = vec![[0.0; 3]; n];
        out.q = vec![UnitQuaternion::identity(); n];
        let mut lam = Vec15::zeros();
        for k in (0..n).rev() {
            // The error mean of the stored nominal: the filter's in open loop, 0 after an
            // injection (`self.x` then holds what was injected, for the tests).
            let xk = if prm.closed_loop && zero(k) { Vec15::zeros() } else { self.x[k] };
            let xs = xk - self.cov[k] * lam;
            let vk = self.v[k] + xs.fixed_rows::<3>(V);
            let pk = self.p[k] + xs.fixed_rows::<3>(P);
            out.vel[k] = [vk.x, vk.y, vk.z];
            out.pos[k] = [pk.x, pk.y, pk.z];
            out.q[k] = UnitQuaternion::from_scaled_axis(xs.fixed_rows::<3>(TH).into_owned()) * self.q[k];
            if k == 0 {
                for i in 0..3 {
                    out.acc_bias[i] += xs[BA + i];
                    out.gyr_bias[i] += xs[BG + i];
                }
            }
            for j in (self.first_upd[k] as usize..self.first_upd[k + 1] as usize).rev() {
                let u = &self.upd[j];
                let kl = u.k.dot(&lam);
                lam += -u.w * u.h - kl * u.h;
            }
            if k > 0 {
                self.blk[k - 1].apply_t(&mut lam);
            }
        }
        out.g = g;
        out
    }
}

#[cfg(test)]
#[path = "rts_tests.rs"]
mod tests;
