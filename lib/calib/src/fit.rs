//! Fitting a calibration from a session of six static poses and three known rotations.
//!
//! Two methods, same data:
//!
//! * [`fit_stancin`]: Stančin & Tomažič (2014), "Time- and computation-efficient calibration
//!   of MEMS 3D accelerometers and gyroscopes", Sensors 14:14885 (doi 10.3390/s140814885), as
//!   the thesis writes it in eqs. 2.1–2.5: model `q_s = K·V·q + q_0`, bias from the six static
//!   means, K·V from their ± differences and from the known rotation angles.
//! * [`fit_ferraris`]: Ferraris, Grimaldi & Parvis (1995), "Procedure for effortless in-field
//!   calibration of three-axial rate gyro and accelerometers", Sensors and Materials 7:311, as
//!   implemented by imucal 2.x (`FerrarisCalibration.compute`), number for number. Equation
//!   numbers below are the ones imucal's comments give for the paper.

use std::ops::Range;

use nalgebra::{Matrix3, Matrix4, Vector3, Vector4};
use serde_json::Value;

use super::model::{
    ImucalFile, ImutrajFile, MagCal, PoseCounts, Quality, SINGULAR_RCOND, SensorCal, Unit, rcond, split_kv,
};
use imutraj_core::error::{Error, Result};
use imutraj_core::schema::G;

/// The nine regions of a calibration session.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Pose {
    XP,
    XN,
    YP,
    YN,
    ZP,
    ZN,
    RotX,
    RotY,
    RotZ,
}

impl Pose {
    pub const ALL: [Pose; 9] =
        [Pose::XP, Pose::XN, Pose::YP, Pose::YN, Pose::ZP, Pose::ZN, Pose::RotX, Pose::RotY, Pose::RotZ];
    /// Static poses, in the order (+x, −x, +y, −y, +z, −z).
    pub const STATIC: [Pose; 6] = [Pose::XP, Pose::XN, Pose::YP, Pose::YN, Pose::ZP, Pose::ZN];

    /// The `pose` label of the stream schema.
    pub fn name(self) -> &'static str {
        ["x+", "x-", "y+", "y-", "z+", "z-", "rot_x", "rot_y", "rot_z"][self as usize]
    }

    /// imucal's section name.
    pub fn imucal_name(self) -> &'static str {
        ["x_p", "x_a", "y_p", "y_a", "z_p", "z_a", "x_rot", "y_rot", "z_rot"][self as usize]
    }

    /// Either spelling.
    pub fn parse(s: &str) -> Option<Pose> {
        Pose::ALL.into_iter().find(|p| p.name() == s || p.imucal_name() == s)
    }
}

/// The samples of a session (raw, in the units the caller states).
#[derive(Debug, Clone, Default)]
pub struct Session {
    pub t: Vec<f64>,
    pub acc: Vec<Vector3<f64>>,
    pub gyr: Vec<Vector3<f64>>,
    pub mag: Vec<Option<Vector3<f64>>>,
}

impl Session {
    pub fn len(&self) -> usize {
        self.acc.len()
    }

    pub fn is_empty(&self) -> bool {
        self.acc.is_empty()
    }
}

/// Sample ranges (0-based positions, end exclusive) of each pose; a pose may have several.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Regions(pub [Vec<Range<usize>>; 9]);

impl Regions {
    /// Contiguous runs of equal labels.
    pub fn from_labels(labels: &[Option<Pose>]) -> Regions {
        let mut r = Regions::default();
        let mut i = 0;
        while i < labels.len() {
            let mut j = i + 1;
            while j < labels.len() && labels[j] == labels[i] {
                j += 1;
            }
            if let Some(p) = labels[i] {
                r.0[p as usize].push(i..j);
            }
            i = j;
        }
        r
    }

    /// A regions file: `{name: [start, end]}` or imucal's `{name: {"start":…, "end":…}}`, names
    /// `x+ … rot_z` or imucal's `x_p … z_rot`; positions 0-based, end exclusive (imucal's
    /// `iloc[start:end]`), checked against the `n` samples of the session.
    pub fn from_json(v: &Value, n: usize, path: &str) -> Result<Regions> {
        let obj = v
            .as_object()
            .ok_or_else(|| Error::data_in(path, "regions must be a JSON object {name: [start, end]}"))?;
        let mut r = Regions::default();
        for (name, range) in obj {
            let pose = Pose::parse(name).ok_or_else(|| {
                Error::data_in(path, format!("unknown region `{name}` (expected x+ x- y+ y- z+ z- rot_x rot_y rot_z or imucal's x_p … z_rot)"))
            })?;
            let se = match range {
                Value::Array(a) if a.len() == 2 => (a[0].as_u64(), a[1].as_u64()),
                Value::Object(o) => {
                    (o.get("start").and_then(Value::as_u64), o.get("end").and_then(Value::as_u64))
                }
                _ => (None, None),
            };
            let (Some(s), Some(e)) = se else {
                return Err(Error::data_in(
                    path,
                    format!(
                        "region `{name}` must be [start, end] or {{\"start\": …, \"end\": …}} with sample numbers ≥ 0"
                    ),
                ));
            };
            let (s, e) = (s as usize, e as usize);
            if s >= e {
                return Err(Error::data_in(
                    path,
                    format!("region `{name}` [{s}, {e}) is empty (end is exclusive)"),
                ));
            }
            if e > n {
                return Err(Error::data_in(
                    path,
                    format!("region `{name}` [{s}, {e}) ends after the {n} samples of the session"),
                ));
            }
            r.0[pose as usize].push(s..e);
        }
        Ok(r)
    }

    fn of(&self, p: Pose) -> &[Range<usize>] {
        &self.0[p as usize]
    }

    fn count(&self, p: Pose) -> usize {
        self.of(p).iter().map(|r| r.len()).sum()
    }

    /// Error naming every pose without samples.
    pub fn require_all(&self) -> Result<()> {
        let missing: Vec<&str> =
            Pose::ALL.iter().filter(|p| self.count(**p) == 0).map(|p| p.name()).collect();
        if missing.is_empty() {
            Ok(())
        } else {
            Err(Error::data(format!(
                "no samples for pose {} (label samples with `pose` or give --regions FILE)",
                missing.join(" ")
            )))
        }
    }

    fn samples(&self) -> PoseCounts {
        let c = |p| self.count(p);
        PoseCounts {
            xp: c(Pose::XP),
            xn: c(Pose::XN),
            yp: c(Pose::YP),
            yn: c(Pose::YN),
            zp: c(Pose::ZP),
            zn: c(Pose::ZN),
            rot_x: c(Pose::RotX),
            rot_y: c(Pose::RotY),
            rot_z: c(Pose::RotZ),
        }
    }
}

fn mean(x: &[Vector3<f64>], ranges: &[Range<usize>]) -> Vector3<f64> {
    let mut s = Vector3::zeros();
    let mut n = 0usize;
    for r in ranges {
        for v in &x[r.clone()] {
            s += v;
        }
        n += r.len();
    }
    if n > 0 { s / n as f64 } else { s }
}

/// How to turn the rotation regions into angles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Integration {
    /// Σ ω / rate over the samples (imucal's `np.sum(...) / sampling_rate_hz`).
    Rate(f64),
    /// Trapezoid over the timestamps of each contiguous run.
    Timestamps,
}

fn integrate(
    s: &Session,
    ranges: &[Range<usize>],
    f: &dyn Fn(usize) -> Vector3<f64>,
    how: Integration,
) -> Vector3<f64> {
    let mut sum = Vector3::zeros();
    for r in ranges {
        match how {
            Integration::Rate(hz) => {
                let mut part = Vector3::zeros();
                for k in r.clone() {
                    part += f(k);
                }
                sum += part / hz;
            }
            Integration::Timestamps => {
                for k in r.start..r.end.saturating_sub(1) {
                    sum += (f(k) + f(k + 1)) * (0.5 * (s.t[k + 1] - s.t[k]));
                }
            }
        }
    }
    sum
}

/// Sampling rate from the timestamps of the whole session, (n − 1)/(t_last − t_first).
pub fn rate_from_t(t: &[f64]) -> Option<f64> {
    let (first, last) = (t.first()?, t.last()?);
    let span = last - first;
    (t.len() >= 2 && span > 0.0).then(|| (t.len() - 1) as f64 / span)
}

fn axis(i: usize) -> char {
    ['x', 'y', 'z'][i]
}

/// Warnings about a fitted matrix whose diagonal says the labels or the angle sign are wrong.
fn sign_warnings(acc: &Matrix3<f64>, gyr: &Matrix3<f64>, angle_deg: f64) -> Vec<String> {
    let mut w = Vec::new();
    for i in 0..3 {
        if acc[(i, i)] < 0.0 {
            w.push(format!(
                "the {0} accelerometer reads less in pose {0}+ than in {0}- (matrix[{i}][{i}] = {1:.4}): are the {0}+/{0}- labels swapped?",
                axis(i),
                acc[(i, i)]
            ));
        }
        if gyr[(i, i)] < 0.0 {
            w.push(format!(
                "the {0} gyroscope turned against --angle {angle_deg} in rot_{0} (matrix[{i}][{i}] = {1:.4}): +angle is a rotation the +{0} gyro reads positive; was the rotation done the other way?",
                axis(i),
                gyr[(i, i)]
            ));
        }
    }
    w
}

fn check_invertible(m: &Matrix3<f64>, what: &str) -> Result<Matrix3<f64>> {
    if rcond(m) < SINGULAR_RCOND {
        return Err(Error::data(format!(
            "the fitted {what} matrix is singular or not finite: the poses do not span three axes"
        )));
    }
    m.try_inverse().ok_or_else(|| Error::data(format!("the fitted {what} matrix is singular")))
}

/// Options shared by both methods.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitOptions {
    /// Known rotation angle of each `rot_*` region, deg; positive when the gyroscope of that
    /// axis reads positive (right-hand rule about the +axis).
    pub angle_deg: f64,
    pub integration: Integration,
    /// Gravity, m/s² (imucal's `grav`).
    pub gravity: f64,
    /// How `stancin` estimates the accelerometer bias (ferraris always uses imucal's).
    pub acc_bias: AccBias,
}

/// Accelerometer bias estimate of the `stancin` method.
/// The `value(help)` lines are the one-line summaries `imu-calibrate fit --help` shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum AccBias {
    /// The thesis formula a₀ = (A_s+ + A_s−)·i/6: every component of the six means. A pose
    /// tilted by δ moves it by ≈ g·δ/6 (first order).
    #[default]
    #[cfg_attr(
        feature = "clap",
        value(help = "The thesis formula: mean of the six static means (sensitive to pose tilt, ≈ g·δ/6)")
    )]
    SixMean,
    /// Starting from a₀, the b that makes every calibrated static mean have norm g,
    /// min Σ_p (‖(K·V)⁻¹(ā_p − b)‖ − g)² by Gauss–Newton: a tilt changes no norm, so this is
    /// insensitive to pose tilt to second order (like imucal's on-axis b_a).
    #[cfg_attr(
        feature = "clap",
        value(help = "Refined so every calibrated static mean has norm g (insensitive to pose tilt)")
    )]
    Norm,
}

impl AccBias {
    pub fn name(self) -> &'static str {
        match self {
            AccBias::SixMean => "six-mean",
            AccBias::Norm => "norm",
        }
    }
}

/// Gauss–Newton for the bias b with ‖A·(m_p − b)‖ = g at every static pose mean m_p.
pub fn refine_bias_norm(means: &[Vector3<f64>], a: &Matrix3<f64>, b0: Vector3<f64>, g: f64) -> Vector3<f64> {
    let ata = a.transpose() * a;
    let mut b = b0;
    for _ in 0..50 {
        let mut jtj = Matrix3::zeros();
        let mut jtr = Vector3::zeros();
        for m in means {
            let d = m - b;
            let n = (a * d).norm();
            if n.is_nan() || n <= 0.0 {
                return b0;
            }
            // r = ‖A(m − b)‖ − g,  ∂r/∂b = −(AᵀA(m − b))ᵀ / ‖A(m − b)‖
            let j = -(ata * d) / n;
            jtj += j * j.transpose();
            jtr += j * (n - g);
        }
        let Some(step) = jtj.try_inverse().map(|inv| -(inv * jtr)) else { return b0 };
        b += step;
        if !b.iter().all(|x| x.is_finite()) {
            return b0;
        }
        if step.norm() <= 1e-13 * (1.0 + b.norm()) {
            break;
        }
    }
    b
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            angle_deg: 360.0,
            integration: Integration::Timestamps,
            gravity: G,
            acc_bias: AccBias::SixMean,
        }
    }
}

/// Stančin & Tomažič (2014) on an SI session (m/s², rad/s, µT). Returns the file and warnings.
pub fn fit_stancin(s: &Session, r: &Regions, opt: &FitOptions) -> Result<(ImutrajFile, Vec<String>)> {
    r.require_all()?;
    let g = opt.gravity;
    // Mean of each static pose: A_s+ columns (x+, y+, z+) and A_s− columns (x−, y−, z−).
    let acc_means: Vec<Vector3<f64>> = Pose::STATIC.iter().map(|p| mean(&s.acc, r.of(*p))).collect();
    let gyr_means: Vec<Vector3<f64>> = Pose::STATIC.iter().map(|p| mean(&s.gyr, r.of(*p))).collect();
    let a_plus = Matrix3::from_columns(&[acc_means[0], acc_means[2], acc_means[4]]);
    let a_minus = Matrix3::from_columns(&[acc_means[1], acc_means[3], acc_means[5]]);
    // Thesis eqs. 2.1–2.5: a_0 = (A_s+ + A_s−)·i / 6, i = [1 1 1]ᵀ (every component of all six means).
    let a0 = (a_plus + a_minus) * Vector3::repeat(1.0) / 6.0;
    // K·V = (A_s+ − A_s−) / (2g): column i is the response to +1 g on axis i.
    let kv_a = (a_plus - a_minus) / (2.0 * g);
    let kv_a_inv = check_invertible(&kv_a, "accelerometer K·V")?;
    let a0 = match opt.acc_bias {
        AccBias::SixMean => a0,
        AccBias::Norm => refine_bias_norm(&acc_means, &kv_a_inv, a0, g),
    };

    // Gyroscope bias: mean of the six static means (each pose weighs the same, as in a_0).
    let w0 = gyr_means.iter().sum::<Vector3<f64>>() / 6.0;
    // Column i of the gyroscope K·V = ∫(ω_s − ω_0)dt over rotation i / θ.
    let theta = opt.angle_deg.to_radians();
    let cols: Vec<Vector3<f64>> = [Pose::RotX, Pose::RotY, Pose::RotZ]
        .iter()
        .map(|p| integrate(s, r.of(*p), &|k| s.gyr[k] - w0, opt.integration) / theta)
        .collect();
    let kv_g = Matrix3::from_columns(&cols);
    check_invertible(&kv_g, "gyroscope K·V")?;

    // Diagnostics.
    let mut norm_err: f64 = 0.0;
    let (mut acc_ss, mut gyr_ss, mut n_static) = (0.0, 0.0, 0usize);
    for (k, p) in Pose::STATIC.iter().enumerate() {
        let mean_cal = kv_a_inv * (acc_means[k] - a0);
        norm_err = norm_err.max((mean_cal.norm() - g).abs());
        for range in r.of(*p) {
            for i in range.clone() {
                acc_ss += (kv_a_inv * (s.acc[i] - acc_means[k])).norm_squared();
                gyr_ss += (s.gyr[i] - w0).norm_squared();
                n_static += 1;
            }
        }
    }
    let n_static = n_static.max(1) as f64;
    let quality = Quality {
        acc_static_norm_error_max: norm_err,
        acc_static_noise_rms: (acc_ss / n_static).sqrt(),
        gyr_static_noise_rms: (gyr_ss / n_static).sqrt(),
    };
    let mut warnings = sign_warnings(&kv_a, &kv_g, opt.angle_deg);
    let mag = match fit_hard_iron(s) {
        Ok(m) => m,
        Err(w) => {
            warnings.push(w);
            None
        }
    };
    let file = ImutrajFile {
        format: crate::model::IMUTRAJ_FORMAT,
        format_version: 1,
        method: "stancin",
        gravity: g,
        angle_deg: opt.angle_deg,
        acc_bias: opt.acc_bias.name(),
        from_unit: None,
        acc: SensorCal::new(&a0, &kv_a),
        gyr: SensorCal::new(&w0, &kv_g),
        mag,
        samples: r.samples(),
        quality,
    };
    Ok((file, warnings))
}

/// Hard-iron offset: the centre of the sphere the raw magnetometer samples lie on, by linear
/// least squares on ‖m‖² = 2·c·m + d (d = r² − ‖c‖²). `Ok(None)` when there is no `mag`;
/// `Err(warning)` when the samples do not constrain a sphere.
pub fn fit_hard_iron(s: &Session) -> std::result::Result<Option<MagCal>, String> {
    let pts: Vec<Vector3<f64>> = s.mag.iter().flatten().copied().collect();
    if pts.is_empty() {
        return Ok(None);
    }
    let mut ata = Matrix4::zeros();
    let mut atb = Vector4::zeros();
    for m in &pts {
        let row = Vector4::new(2.0 * m[0], 2.0 * m[1], 2.0 * m[2], 1.0);
        ata += row * row.transpose();
        atb += row * m.norm_squared();
    }
    let sv = ata.singular_values();
    let spans = sv.min() > 1e-9 * sv.max();
    if pts.len() < 10 || !spans {
        return Err(format!(
            "the {} magnetometer samples do not span enough directions to fit a hard-iron offset; no `mag` calibration written",
            pts.len()
        ));
    }
    let Some(x) = ata.try_inverse().map(|inv| inv * atb) else {
        return Err("magnetometer sphere fit failed; no `mag` calibration written".into());
    };
    let c = Vector3::new(x[0], x[1], x[2]);
    let r2 = x[3] + c.norm_squared();
    if r2 <= 0.0 || !r2.is_finite() {
        return Err("magnetometer sphere fit gave no real radius; no `mag` calibration written".into());
    }
    let r = r2.sqrt();
    let rms = (pts.iter().map(|m| ((m - c).norm() - r).powi(2)).sum::<f64>() / pts.len() as f64).sqrt();
    Ok(Some(MagCal { hard_iron: [c[0], c[1], c[2]], field_ut: r, rms_residual_ut: rms, samples: pts.len() }))
}

/// Ferraris et al. (1995) as imucal 2.x computes it. `s` is in the units `from_acc`,
/// `from_gyr` (imucal records them in the file; the angle is in degrees so the gyroscope
/// output unit is deg/s). `comment` goes into the file's `comment`.
pub fn fit_ferraris(
    s: &Session,
    r: &Regions,
    opt: &FitOptions,
    from_acc: Unit,
    from_gyr: Unit,
    comment: Option<String>,
) -> Result<(ImucalFile, Vec<String>)> {
    r.require_all()?;
    let g = opt.gravity;
    let m = |p: Pose| mean(&s.acc, r.of(p));
    let mg = |p: Pose| mean(&s.gyr, r.of(p));
    // Ferraris eq. 19–23 (imucal's U_a_p, U_a_n: one column per pose).
    let u_p = Matrix3::from_columns(&[m(Pose::XP), m(Pose::YP), m(Pose::ZP)]);
    let u_n = Matrix3::from_columns(&[m(Pose::XN), m(Pose::YN), m(Pose::ZN)]);
    // Eq. 20: b_a = diag((U_p + U_n)/2), only the on-axis component of each pose pair.
    let b_a = Vector3::from_fn(|i, _| (u_p[(i, i)] + u_n[(i, i)]) / 2.0);
    // Eq. 21–23: U_d = U_p − U_n; K_a = diag(√diag(U_d·U_dᵀ)) / 2g; R_a = K_a⁻¹ U_d / 2g.
    let u_d = u_p - u_n;
    let (k_a, r_a) = split_kv(&(u_d / (2.0 * g)));
    let k_a = Matrix3::from_diagonal(&k_a);
    let acc_inv = check_invertible(&(k_a * r_a), "accelerometer K_a·R_a")?;

    // Gyroscope bias: mean of every static sample (imucal stacks the six regions).
    let mut b_g = Vector3::zeros();
    let mut n = 0usize;
    for p in Pose::STATIC {
        for range in r.of(p) {
            for v in &s.gyr[range.clone()] {
                b_g += v;
            }
            n += range.len();
        }
    }
    let b_g = b_g / n as f64;
    // Eq. 9: K_ga = (U_g_p − U_g_a) / 2g.
    let ug_p = Matrix3::from_columns(&[mg(Pose::XP), mg(Pose::YP), mg(Pose::ZP)]);
    let ug_n = Matrix3::from_columns(&[mg(Pose::XN), mg(Pose::YN), mg(Pose::ZN)]);
    let k_ga = (ug_p - ug_n) / (2.0 * g);

    // Eq. 13–15: integrate the gyroscope of each rotation after removing b_g and K_ga·acc_cal.
    let rate = match opt.integration {
        Integration::Rate(hz) => hz,
        Integration::Timestamps => rate_from_t(&s.t).ok_or_else(|| {
            Error::data("cannot tell the sampling rate from t (fewer than two samples); give --rate")
        })?,
    };
    let cor = |k: usize| s.gyr[k] - (k_ga * (acc_inv * (s.acc[k] - b_a)) + b_g);
    let w_s = Matrix3::from_columns(
        &[Pose::RotX, Pose::RotY, Pose::RotZ].map(|p| integrate(s, r.of(p), &cor, Integration::Rate(rate))),
    );
    // Eq. 15 and 12: W_s · (angle·I)⁻¹ = K_g·R_g, K_g = row norms.
    let multiplied = w_s / opt.angle_deg;
    let (k_g, r_g) = split_kv(&multiplied);
    let k_g = Matrix3::from_diagonal(&k_g);
    check_invertible(&(k_g * r_g), "gyroscope K_g·R_g")?;
    let warnings = sign_warnings(&(k_a * r_a), &(k_g * r_g), opt.angle_deg);
    let file = ImucalFile::new(&k_a, &r_a, &b_a, &k_g, &r_g, &k_ga, &b_g, from_acc, from_gyr, comment);
    Ok((file, warnings))
}

#[cfg(test)]
mod tests;
