//! Sensor, clock and mocap models, and the seeded random draws of their parameters.
//!
//! IMU model (the one `imu-calibrate` inverts; `docs/imu-sim.md` lists the sources):
//! - `acc_raw = M_a·f + b_a + n_a`, `f = Rᵀ(a − g)` the true specific force in the sensor
//!   frame (`g = [0, 0, −9.81]` m/s² in the lab), `M_a = K_a·V_a` (diagonal scale times a
//!   matrix whose rows are the unit sensitivity axes: Stančin & Tomažič 2014, Sensors 14(8),
//!   eq. 1–3 with `K·V`);
//! - `gyr_raw = M_g·ω + b_g(t) + n_g`, `b_g` a random walk from its turn-on value;
//! - `mag = Rᵀ·B_lab + hard_iron + n_m`;
//! - each axis quantised to 16 bits over its full-scale range and clipped there.

use nalgebra::{Matrix3, Vector3};
use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha12Rng;
use rand_distr::StandardNormal;
use serde_json::{Value, json};

use imutraj_core::schema::G;

/// Noise presets of `--noise` (the `value(help)` lines are their one-line `--help`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Noise {
    /// An ideal sensor: no bias, unit matrices, no noise, no quantisation, exact markers
    /// without gaps. The clock relation (delay, drift) is kept: it is a property of the
    /// set-up, not noise.
    #[cfg_attr(feature = "clap", value(help = "Ideal sensor and mocap (the clock offset and drift remain)"))]
    None,
    /// A typical LSM9DS1-class sensor and a well set-up Vicon.
    #[cfg_attr(feature = "clap", value(help = "A typical LSM9DS1-class sensor and Vicon"))]
    Typical,
    /// Worst-case datasheet offsets, larger scale/misalignment errors, three times the
    /// noise, more and longer occlusions.
    #[cfg_attr(feature = "clap", value(help = "Worst-case offsets, 3x errors and noise, more occlusions"))]
    Harsh,
}

impl Noise {
    pub fn parse(s: &str) -> Option<Noise> {
        match s {
            "none" => Some(Noise::None),
            "typical" => Some(Noise::Typical),
            "harsh" => Some(Noise::Harsh),
            _ => None,
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Noise::None => "none",
            Noise::Typical => "typical",
            Noise::Harsh => "harsh",
        }
    }
}

/// A reproducible random stream for one purpose: the same `(seed, tag, a, b)` always
/// gives the same numbers, and different purposes never share draws (so adding a feature
/// to one protocol does not change another's sensor).
pub fn rng(seed: u64, tag: &str, a: u64, b: u64) -> ChaCha12Rng {
    // FNV-1a of the tag, then SplitMix64 mixing of every part into a 256-bit key.
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for byte in tag.bytes() {
        h ^= u64::from(byte);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    let mut state = seed ^ h.rotate_left(17) ^ a.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ b.rotate_left(41);
    let mut key = [0u8; 32];
    for chunk in key.chunks_mut(8) {
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        chunk.copy_from_slice(&z.to_le_bytes());
    }
    ChaCha12Rng::from_seed(key)
}

/// Standard normal draw.
pub fn gauss<R: Rng>(r: &mut R) -> f64 {
    r.sample::<f64, _>(StandardNormal)
}

/// Uniform draw in `[lo, hi)`.
pub fn unif<R: Rng>(r: &mut R, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * r.random::<f64>()
}

fn gauss3<R: Rng>(r: &mut R) -> Vector3<f64> {
    Vector3::new(gauss(r), gauss(r), gauss(r))
}

/// Datasheet-level constants (LSM9DS1, ST DocID025715 Rev 3, Table 3; see docs/imu-sim.md).
pub mod datasheet {
    /// Accelerometer full scale used, g.
    pub const ACC_FS_G: f64 = 16.0;
    /// Gyroscope full scale used, dps.
    pub const GYR_FS_DPS: f64 = 2000.0;
    /// Typical zero-g offset at ±16 g (LA_TyOff), mg.
    pub const ACC_OFFSET_MG: f64 = 90.0;
    /// Typical zero-rate level at ±2000 dps (G_TyOff), dps.
    pub const GYR_OFFSET_DPS: f64 = 30.0;
    /// Accelerometer noise density, µg/√Hz (ST LSM6DS3-class figure; the LSM9DS1 sheet has none).
    pub const ACC_NOISE_UG_RTHZ: f64 = 90.0;
    /// Gyroscope rate-noise density, mdps/√Hz (same source).
    pub const GYR_NOISE_MDPS_RTHZ: f64 = 7.0;
}

/// One 3-axis channel: `raw = M·x + b + σ·n`, quantised with step `lsb` and clipped at
/// `±range`.
#[derive(Debug, Clone)]
pub struct Channel {
    pub matrix: Matrix3<f64>,
    pub bias: Vector3<f64>,
    /// White-noise standard deviation per sample and axis.
    pub sigma: f64,
    /// Quantisation step (0: none).
    pub lsb: f64,
    /// Full-scale range (values are clipped to ±range; infinite: none).
    pub range: f64,
}

impl Channel {
    fn ideal() -> Self {
        Channel {
            matrix: Matrix3::identity(),
            bias: Vector3::zeros(),
            sigma: 0.0,
            lsb: 0.0,
            range: f64::INFINITY,
        }
    }

    /// Measured value of the true `x` with bias `b` and noise draws `n`.
    pub fn measure(&self, x: &Vector3<f64>, b: &Vector3<f64>, n: &Vector3<f64>) -> (Vector3<f64>, bool) {
        let mut v = self.matrix * x + b + n * self.sigma;
        let mut sat = false;
        for k in 0..3 {
            let mut c = v[k];
            if self.lsb > 0.0 {
                c = (c / self.lsb).round() * self.lsb;
            }
            if c > self.range {
                c = self.range;
                sat = true;
            } else if c < -self.range {
                c = -self.range;
                sat = true;
            }
            v[k] = c;
        }
        (v, sat)
    }

    fn meta(&self) -> Value {
        let m = &self.matrix;
        json!({
            "bias": [self.bias[0], self.bias[1], self.bias[2]],
            "matrix": [[m[(0,0)], m[(0,1)], m[(0,2)]], [m[(1,0)], m[(1,1)], m[(1,2)]], [m[(2,0)], m[(2,1)], m[(2,2)]]],
            "noise_sigma": self.sigma,
            "lsb": self.lsb,
            "range": if self.range.is_finite() { json!(self.range) } else { Value::Null },
        })
    }
}

/// The IMU of one `--seed` and `--noise`: identical in every protocol.
#[derive(Debug, Clone)]
pub struct Sensor {
    pub noise: Noise,
    pub rate_hz: f64,
    pub acc: Channel,
    pub gyr: Channel,
    /// Gyroscope bias random walk, rad/s/√s.
    pub gyr_bias_rw: f64,
    pub mag: Channel,
    pub field_lab: Vector3<f64>,
    /// Clock drift of this sensor's oscillator, ppm.
    pub drift_ppm: f64,
}

/// IMU output rate, Hz (the thesis's sensor).
pub const IMU_RATE_HZ: f64 = 115.0;
/// Mocap rate, Hz.
pub const MOCAP_RATE_HZ: f64 = 100.0;

/// Scale K·misalignment V with per-axis scale error σ_k and axis tilt σ_v (rad).
fn scale_misalign<R: Rng>(r: &mut R, sk: f64, sv: f64) -> Matrix3<f64> {
    let mut m = Matrix3::zeros();
    for i in 0..3 {
        let k = 1.0 + sk * gauss(r);
        let mut axis = Vector3::zeros();
        axis[i] = 1.0;
        let tilt = gauss3(r) * sv;
        let mut a = axis + tilt - axis * axis.dot(&tilt);
        a /= a.norm();
        for j in 0..3 {
            m[(i, j)] = k * a[j];
        }
    }
    m
}

impl Sensor {
    pub fn new(seed: u64, noise: Noise) -> Sensor {
        let mut r = rng(seed, "sensor", 0, 0);
        let deg = std::f64::consts::PI / 180.0;
        // Drawn first and for every preset so the clock does not depend on the noise.
        let drift_mag = unif(&mut r, 10.0, 60.0);
        let drift_ppm = if r.random::<bool>() { drift_mag } else { -drift_mag };
        let heading = unif(&mut r, 0.0, 2.0 * std::f64::consts::PI);
        let field_lab = Vector3::new(21.0 * heading.cos(), 21.0 * heading.sin(), -44.0);
        let bw = IMU_RATE_HZ / 2.0;
        let (level, noise_f) = match noise {
            Noise::None => (0.0, 0.0),
            Noise::Typical => (1.0, 1.0),
            Noise::Harsh => (3.0, 3.0),
        };
        if noise == Noise::None {
            return Sensor {
                noise,
                rate_hz: IMU_RATE_HZ,
                acc: Channel::ideal(),
                gyr: Channel::ideal(),
                gyr_bias_rw: 0.0,
                mag: Channel::ideal(),
                field_lab,
                drift_ppm,
            };
        }
        let acc_range = datasheet::ACC_FS_G * G;
        let gyr_range = datasheet::GYR_FS_DPS * deg;
        // Offsets: typical draws uniformly within a third of the datasheet's typical
        // offset (calibrated parts after soldering); harsh within the full typical value.
        let off_frac = if noise == Noise::Harsh { 1.0 } else { 1.0 / 3.0 };
        let acc_b =
            Vector3::from_fn(|_, _| unif(&mut r, -1.0, 1.0) * off_frac * datasheet::ACC_OFFSET_MG * 1e-3 * G);
        let gyr_b = Vector3::from_fn(|_, _| {
            unif(&mut r, -1.0, 1.0) * off_frac * 0.1 * datasheet::GYR_OFFSET_DPS * deg
        });
        let acc_m = scale_misalign(&mut r, 0.01 * level, 0.5 * deg * level);
        let gyr_m = scale_misalign(&mut r, 0.01 * level, 0.5 * deg * level);
        let hard = gauss3(&mut r) * 8.0 * level;
        Sensor {
            noise,
            rate_hz: IMU_RATE_HZ,
            acc: Channel {
                matrix: acc_m,
                bias: acc_b,
                sigma: noise_f * datasheet::ACC_NOISE_UG_RTHZ * 1e-6 * G * bw.sqrt(),
                lsb: acc_range / 32768.0,
                range: acc_range,
            },
            gyr: Channel {
                matrix: gyr_m,
                bias: gyr_b,
                sigma: noise_f * datasheet::GYR_NOISE_MDPS_RTHZ * 1e-3 * deg * bw.sqrt(),
                lsb: gyr_range / 32768.0,
                range: gyr_range,
            },
            gyr_bias_rw: 2e-5 * level,
            mag: Channel {
                matrix: Matrix3::identity(),
                bias: hard,
                sigma: 0.1 * noise_f,
                // ±4 gauss full scale, 0.14 mgauss/LSB = 0.014 µT (Table 3, M_GN).
                lsb: 0.014,
                range: 400.0,
            },
            field_lab,
            drift_ppm,
        }
    }

    /// The `acc`, `gyr`, `mag` and `clock.drift_ppm` part of meta.json.
    pub fn meta(&self) -> Value {
        let mut acc = self.acc.meta();
        acc["unit"] = json!("m/s^2");
        let mut gyr = self.gyr.meta();
        gyr["unit"] = json!("rad/s");
        gyr["bias_random_walk"] = json!(self.gyr_bias_rw);
        gyr["bias_note"] =
            json!("bias at t_imu = 0; it then follows a random walk (bias_random_walk rad/s/sqrt(s))");
        json!({
            "acc": acc,
            "gyr": gyr,
            "mag": {
                "field_lab": [self.field_lab[0], self.field_lab[1], self.field_lab[2]],
                "hard_iron": [self.mag.bias[0], self.mag.bias[1], self.mag.bias[2]],
                "noise_sigma": self.mag.sigma,
                "lsb": self.mag.lsb,
                "unit": "uT",
            },
        })
    }
}

/// Relation of the IMU clock to the mocap clock:
/// `t_mocap = t_imu·(1 + drift_ppm·1e-6) + delay_s`.
#[derive(Debug, Clone, Copy)]
pub struct Clock {
    pub delay_s: f64,
    pub drift_ppm: f64,
}

impl Clock {
    pub fn to_mocap(&self, t_imu: f64) -> f64 {
        t_imu * (1.0 + self.drift_ppm * 1e-6) + self.delay_s
    }
    pub fn to_imu(&self, t_mocap: f64) -> f64 {
        (t_mocap - self.delay_s) / (1.0 + self.drift_ppm * 1e-6)
    }
    /// A recording's clock: the sensor's drift, a start offset of 0.5–4 s of either sign.
    pub fn draw<R: Rng>(r: &mut R, sensor: &Sensor) -> Clock {
        let mag = unif(r, 0.5, 4.0);
        let delay_s = if r.random::<bool>() { mag } else { -mag };
        Clock { delay_s, drift_ppm: sensor.drift_ppm }
    }
    pub fn meta(&self) -> Value {
        json!({"delay_s": self.delay_s, "drift_ppm": self.drift_ppm,
               "relation": "t_mocap = t_imu * (1 + drift_ppm * 1e-6) + delay_s"})
    }
}

/// Marker names of the cluster, in output order.
pub const MARKERS: [&str; 4] = ["O", "X", "Y", "A"];

/// The rigid marker cluster and the mocap's errors for one recording.
#[derive(Debug, Clone)]
pub struct Mocap {
    /// Marker positions in the sensor frame, m (O at the sensor origin; X−O along x, Y−O along y).
    pub cluster: [Vector3<f64>; 4],
    /// Marker noise standard deviation per coordinate, m.
    pub sigma: f64,
    /// Occlusion gaps: (marker index, start, end) on the mocap clock.
    pub gaps: Vec<(usize, f64, f64)>,
}

impl Mocap {
    /// Cluster geometry and occlusions for a recording of `dur` seconds.
    pub fn draw<R: Rng>(r: &mut R, noise: Noise, dur: f64) -> Mocap {
        let cluster = [
            Vector3::zeros(),
            Vector3::new(0.05, 0.0, 0.0),
            Vector3::new(0.0, 0.04, 0.0),
            Vector3::new(0.03, 0.025, 0.015),
        ];
        let (sigma, per_min, max_len) = match noise {
            Noise::None => (0.0, 0.0, 0.0),
            Noise::Typical => (0.2e-3, 1.0, 0.3),
            Noise::Harsh => (0.5e-3, 4.0, 1.0),
        };
        let mut gaps = Vec::new();
        if per_min > 0.0 {
            for m in 0..4 {
                // Poisson process of gap starts, `per_min` per minute per marker.
                let mut t = 0.0;
                loop {
                    let u: f64 = r.random::<f64>().max(1e-12);
                    t += -u.ln() * 60.0 / per_min;
                    if t >= dur {
                        break;
                    }
                    let len = unif(r, 0.02, max_len);
                    gaps.push((m, t, t + len));
                    t += len;
                }
            }
        }
        gaps.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
        Mocap { cluster, sigma, gaps }
    }

    pub fn occluded(&self, marker: usize, t: f64) -> bool {
        self.gaps.iter().any(|&(m, a, b)| m == marker && t >= a && t < b)
    }

    pub fn meta(&self) -> Value {
        let c: Vec<Value> = self.cluster.iter().map(|v| json!([v[0], v[1], v[2]])).collect();
        json!({
            "cluster_sensor_frame": {"O": c[0], "X": c[1], "Y": c[2], "A": c[3]},
            "noise_sigma_m": self.sigma,
            "gaps": self.gaps.iter().map(|&(m, a, b)| json!({"marker": MARKERS[m], "start": a, "end": b})).collect::<Vec<_>>(),
        })
    }
}

/// Gaussian 3-vector of unit variance (for callers drawing noise per sample).
pub fn noise3<R: Rng>(r: &mut R) -> Vector3<f64> {
    gauss3(r)
}
