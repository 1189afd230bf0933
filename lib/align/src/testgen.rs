//! A small recording generator for the tests (until and besides imu-sim): a rigid cluster
//! with smooth non-periodic rotation and translation, seen by markers at 100 Hz on the
//! mocap clock and by a gyroscope on its own clock `t_mocap = t_imu (1 + ε) + d`.

use nalgebra::{UnitQuaternion, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

pub struct Gen {
    pub duration_s: f64,
    pub mocap_hz: f64,
    pub imu_hz: f64,
    pub delay_s: f64,
    pub drift_ppm: f64,
    pub gyr_noise: f64,
    pub marker_noise_m: f64,
    pub seed: u64,
    /// IMU samples removed (half-open index ranges `(start, end)`): dropped packets.
    pub drop_imu: Vec<(usize, usize)>,
    /// Mocap frames (half-open index ranges) where marker X is occluded.
    pub occlude_x: Vec<(usize, usize)>,
    /// Make the motion periodic (a single frequency) to provoke ambiguous peaks.
    pub periodic: bool,
    /// Motion seed, separate so a test can pair an IMU with another motion's mocap.
    pub motion_seed: u64,
}

impl Default for Gen {
    fn default() -> Self {
        Gen {
            duration_s: 60.0,
            mocap_hz: 100.0,
            imu_hz: 102.4,
            delay_s: 0.0,
            drift_ppm: 0.0,
            gyr_noise: 0.01,
            marker_noise_m: 3e-4,
            seed: 1,
            drop_imu: vec![],
            occlude_x: vec![],
            periodic: false,
            motion_seed: 7,
        }
    }
}

pub struct Recording {
    pub imu: String,
    pub mocap: String,
    /// True orientation at each mocap frame.
    pub q: Vec<UnitQuaternion<f64>>,
}

struct Motion {
    amp: [[f64; 3]; 4],
    freq: [[f64; 3]; 4],
    phase: [[f64; 3]; 4],
}

impl Motion {
    fn new(seed: u64, periodic: bool) -> Motion {
        let mut r = ChaCha8Rng::seed_from_u64(seed);
        let mut m = Motion { amp: [[0.0; 3]; 4], freq: [[0.0; 3]; 4], phase: [[0.0; 3]; 4] };
        for k in 0..4 {
            for c in 0..3 {
                m.amp[k][c] = r.random_range(0.2..0.9) / (k as f64 + 1.0);
                m.freq[k][c] = if periodic { 0.5 * (k as f64 + 1.0) } else { r.random_range(0.05..1.2) };
                m.phase[k][c] = r.random_range(0.0..std::f64::consts::TAU);
            }
        }
        m
    }
    fn q(&self, t: f64) -> UnitQuaternion<f64> {
        let mut v = Vector3::zeros();
        for k in 0..4 {
            for c in 0..3 {
                v[c] += self.amp[k][c]
                    * (2.0 * std::f64::consts::PI * self.freq[k][c] * t + self.phase[k][c]).sin();
            }
        }
        // Bursts of activity: the envelope makes the rate norm informative.
        let env = 0.6 + 0.4 * (0.13 * t).sin() * (0.071 * t + 1.0).cos();
        UnitQuaternion::from_scaled_axis(v * env)
    }
    fn pos(&self, t: f64) -> Vector3<f64> {
        Vector3::new(0.3 * (0.4 * t).sin(), 0.2 * (0.23 * t + 1.0).sin(), 1.0 + 0.1 * (0.31 * t).cos())
    }
    /// Body-frame rate by a symmetric difference of the exact orientation.
    fn omega(&self, t: f64) -> Vector3<f64> {
        let d = 1e-5;
        (self.q(t - d).inverse() * self.q(t + d)).scaled_axis() / (2.0 * d)
    }
}

fn f(x: f64) -> String {
    format!("{x:.6}")
}

impl Gen {
    pub fn make(&self) -> Recording {
        let mo = Motion::new(self.motion_seed, self.periodic);
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let gn = Normal::new(0.0, self.gyr_noise.max(1e-300)).unwrap();
        let mn = Normal::new(0.0, self.marker_noise_m.max(1e-300)).unwrap();
        let mut mocap = String::new();
        let mut qs = Vec::new();
        let nm = (self.duration_s * self.mocap_hz).round() as usize;
        for i in 0..nm {
            let t = i as f64 / self.mocap_hz;
            let q = mo.q(t);
            qs.push(q);
            let p = mo.pos(t);
            let mut mk = |v: Vector3<f64>| {
                let w = q * v + p;
                format!(
                    "[{},{},{}]",
                    f(w[0] + mn.sample(&mut rng)),
                    f(w[1] + mn.sample(&mut rng)),
                    f(w[2] + mn.sample(&mut rng))
                )
            };
            let o = mk(Vector3::zeros());
            let x = mk(Vector3::new(0.1, 0.0, 0.0));
            let y = mk(Vector3::new(0.03, 0.08, 0.0));
            let x =
                if self.occlude_x.iter().any(|&(a, b)| (a..b).contains(&i)) { "null".to_string() } else { x };
            mocap.push_str(&format!(
                "{{\"t\":{},\"markers\":{{\"O\":{o},\"X\":{x},\"Y\":{y}}},\"subject\":3}}\n",
                f(t)
            ));
        }
        // IMU: sample k at IMU time k/imu_hz, true (mocap-clock) time τ(1+ε)+d; it starts a
        // little before the mocap ends up after it so the overlap is limited by both.
        let eps = self.drift_ppm * 1e-6;
        let mut imu = String::new();
        let ni = (self.duration_s * self.imu_hz).round() as usize;
        for k in 0..ni {
            if self.drop_imu.iter().any(|&(a, b)| (a..b).contains(&k)) {
                continue;
            }
            let ti = k as f64 / self.imu_hz;
            let tm = ti * (1.0 + eps) + self.delay_s;
            let w = mo.omega(tm);
            let g = [w[0] + gn.sample(&mut rng), w[1] + gn.sample(&mut rng), w[2] + gn.sample(&mut rng)];
            let acc = mo.q(tm).inverse() * Vector3::new(0.0, 0.0, 9.81);
            imu.push_str(&format!(
                "{{\"t\":{},\"acc\":[{},{},{}],\"gyr\":[{},{},{}],\"subject\":3,\"trial\":1,\"k\":{k}}}\n",
                f(ti),
                f(acc[0]),
                f(acc[1]),
                f(acc[2]),
                f(g[0]),
                f(g[1]),
                f(g[2])
            ));
        }
        Recording { imu, mocap, q: qs }
    }
}
