//! The C3D streams beside the markers: analog channels (`mocap-import --analog`) and the
//! ROTATION group's rigid-body poses (`--rotations`, `--body NAME`). Field meanings are in
//! `docs/schema.md` ("Analog stream", "Pose stream").

use std::io::{Read, Seek, Write};

use imutraj_core::error::{Error, Result};
use imutraj_core::stream::{Record, Writer};

use super::{AnalogInfo, Reader, RotationInfo};

/// SI factor and unit for an ANALOG:UNITS string: the value in the stored unit times the
/// factor is the value in the SI unit. `None` for a unit we do not know (written as stored).
pub fn si_unit(u: &str) -> Option<(f64, &'static str)> {
    let k = u.trim().replace(['·', '*', ' '], ".");
    Some(match k.as_str() {
        "V" => (1.0, "V"),
        "mV" => (1e-3, "V"),
        "uV" | "µV" | "μV" => (1e-6, "V"),
        "N" => (1.0, "N"),
        "N.m" | "Nm" => (1.0, "N·m"),
        "N.mm" | "Nmm" => (1e-3, "N·m"),
        "m" => (1.0, "m"),
        "mm" => (1e-3, "m"),
        "m/s2" | "m/s^2" | "m/s/s" => (1.0, "m/s²"),
        "g" => (imutraj_core::schema::G, "m/s²"),
        "rad/s" => (1.0, "rad/s"),
        "deg/s" | "dps" | "°/s" => (std::f64::consts::PI / 180.0, "rad/s"),
        "uT" | "µT" | "μT" => (1.0, "µT"),
        "" => return None,
        _ => return None,
    })
}

/// JSON object keys for labels, duplicates made unique with `_2`, `_3`, … (a JSON object
/// must not repeat a key).
fn unique_keys(labels: &[String]) -> Vec<String> {
    let mut seen: Vec<String> = Vec::new();
    labels
        .iter()
        .map(|l| {
            let mut k = l.trim().to_string();
            let mut i = 2;
            while seen.contains(&k) {
                k = format!("{}_{i}", l.trim());
                i += 1;
            }
            seen.push(k.clone());
            serde_json::to_string(&k).unwrap_or_else(|_| "\"?\"".into())
        })
        .collect()
}

/// `--analog`: one record per analog sample, `{"t": s, "analog": {label: value}}`, `t` =
/// sample index / ANALOG:RATE, values `(raw − OFFSET) × SCALE × GEN_SCALE` in SI where the
/// channel's unit is known (see [`si_unit`]); unknown units are written as stored and named
/// once on stderr.
pub fn write_analog<R: Read + Seek, W: Write>(
    r: &mut Reader<R>,
    a: &AnalogInfo,
    name: &str,
    out: &mut Writer<W>,
    warn: &mut dyn FnMut(&str),
) -> Result<()> {
    let keys = unique_keys(&a.labels);
    let factors: Vec<f64> = a.units.iter().map(|u| si_unit(u).map(|f| f.0).unwrap_or(1.0)).collect();
    let unknown: Vec<String> = a
        .labels
        .iter()
        .zip(&a.units)
        .filter(|(_, u)| si_unit(u).is_none())
        .map(|(l, u)| format!("{l} `{u}`"))
        .collect();
    if !unknown.is_empty() {
        warn(&format!(
            "{name}: warning: {} analog channels have a unit we do not convert, written as stored: {}",
            unknown.len(),
            unknown.join(", ")
        ));
    }
    let mut pts = Vec::new();
    let mut vals = Vec::new();
    let mut buf = Vec::with_capacity(64 * a.channels);
    let mut k = 0u64;
    while r.next_frame(&mut pts).map_err(|m| Error::data_in(name, m))? {
        r.analog(a, &mut vals);
        for s in 0..a.samples_per_frame {
            buf.clear();
            buf.push(b'{');
            for c in 0..a.channels {
                if c > 0 {
                    buf.push(b',');
                }
                buf.extend_from_slice(keys[c].as_bytes());
                buf.push(b':');
                let v = vals[s * a.channels + c] * factors[c];
                if !v.is_finite() || serde_json::to_writer(&mut buf, &v).is_err() {
                    buf.extend_from_slice(b"null");
                }
            }
            buf.push(b'}');
            let mut rec = Record::new();
            rec.set("t", &(k as f64 / a.rate));
            rec.set_raw("analog", std::str::from_utf8(&buf).unwrap_or("null"));
            out.write(&rec)?;
            k += 1;
        }
    }
    out.flush()
}

/// Unit quaternion `[w, x, y, z]` (w ≥ 0) of a rotation matrix (row-major 3×3), by
/// Shepperd's method (Shepperd 1978, *J. Guidance Control* 1(3):223): take the largest of
/// 4w², 4x², 4y², 4z² from the trace and diagonal, divide the off-diagonal sums by it.
pub fn quat_of(m: &[[f64; 3]; 3]) -> [f64; 4] {
    let t = m[0][0] + m[1][1] + m[2][2];
    let q = if t >= m[0][0].max(m[1][1]).max(m[2][2]) {
        let s = (1.0 + t).sqrt() * 2.0;
        [s / 4.0, (m[2][1] - m[1][2]) / s, (m[0][2] - m[2][0]) / s, (m[1][0] - m[0][1]) / s]
    } else if m[0][0] >= m[1][1] && m[0][0] >= m[2][2] {
        let s = (1.0 + m[0][0] - m[1][1] - m[2][2]).sqrt() * 2.0;
        [(m[2][1] - m[1][2]) / s, s / 4.0, (m[0][1] + m[1][0]) / s, (m[0][2] + m[2][0]) / s]
    } else if m[1][1] >= m[2][2] {
        let s = (1.0 + m[1][1] - m[0][0] - m[2][2]).sqrt() * 2.0;
        [(m[0][2] - m[2][0]) / s, (m[0][1] + m[1][0]) / s, s / 4.0, (m[1][2] + m[2][1]) / s]
    } else {
        let s = (1.0 + m[2][2] - m[0][0] - m[1][1]).sqrt() * 2.0;
        [(m[1][0] - m[0][1]) / s, (m[0][2] + m[2][0]) / s, (m[1][2] + m[2][1]) / s, s / 4.0]
    };
    let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    let sg = if q[0] < 0.0 { -1.0 } else { 1.0 };
    [sg * q[0] / n, sg * q[1] / n, sg * q[2] / n, sg * q[3] / n]
}

/// Position (m) and orientation of a 4×4 pose (row-major; translation in the last column,
/// in the file's POINT:UNITS, `per_metre` of them to the metre).
pub fn pose_of(m: &[f64; 16], per_metre: f64) -> ([f64; 3], [f64; 4]) {
    let r = [[m[0], m[1], m[2]], [m[4], m[5], m[6]], [m[8], m[9], m[10]]];
    ([m[3] / per_metre, m[7] / per_metre, m[11] / per_metre], quat_of(&r))
}

/// `--rotations`: one record per pose sub-frame, `{"t", "bodies": {label: {"pos": [x,y,z]
/// m, "q": [w,x,y,z]} | null}}`; with `body`, only that one as `ref_pos` / `ref_q` (the
/// rigid-body pose fields of the schema, as for BROAD files).
pub fn write_rotations<R: Read + Seek, W: Write>(
    r: &mut Reader<R>,
    ri: &RotationInfo,
    per_metre: f64,
    body: Option<&str>,
    name: &str,
    out: &mut Writer<W>,
) -> Result<()> {
    let pick = match body {
        None => None,
        Some(b) => Some(ri.labels.iter().position(|l| l.trim() == b).ok_or_else(|| {
            Error::usage(format!("--body {b}: no such rigid body (the file has: {})", ri.labels.join(", ")))
        })?),
    };
    let keys = unique_keys(&ri.labels);
    let rate = r.info().rate * ri.ratio as f64;
    r.start_rotations(ri).map_err(|m| Error::data_in(name, m))?;
    let mut poses = Vec::new();
    let mut buf = Vec::new();
    let mut k = 0u64;
    while r.next_pose_subframe(ri, &mut poses).map_err(|m| Error::data_in(name, m))? {
        let mut rec = Record::new();
        rec.set("t", &(k as f64 / rate));
        if let Some(i) = pick {
            let p = poses[i].map(|m| pose_of(&m, per_metre));
            rec.set("ref_q", &p.map(|p| p.1));
            rec.set("ref_pos", &p.map(|p| p.0));
        } else {
            buf.clear();
            buf.push(b'{');
            for (j, m) in poses.iter().enumerate() {
                if j > 0 {
                    buf.push(b',');
                }
                buf.extend_from_slice(keys[j].as_bytes());
                buf.push(b':');
                match m {
                    Some(m) => {
                        let (pos, q) = pose_of(m, per_metre);
                        let v = serde_json::json!({"pos": pos, "q": q});
                        if serde_json::to_writer(&mut buf, &v).is_err() {
                            buf.extend_from_slice(b"null");
                        }
                    }
                    None => buf.extend_from_slice(b"null"),
                }
            }
            buf.push(b'}');
            rec.set_raw("bodies", std::str::from_utf8(&buf).unwrap_or("null"));
        }
        out.write(&rec)?;
        k += 1;
    }
    out.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quaternion_of_known_rotations() {
        // 90° about z: R = [[0,-1,0],[1,0,0],[0,0,1]], q = [cos 45°, 0, 0, sin 45°].
        let q = quat_of(&[[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]);
        let h = std::f64::consts::FRAC_1_SQRT_2;
        for (a, b) in q.iter().zip([h, 0.0, 0.0, h]) {
            assert!((a - b).abs() < 1e-15, "{q:?}");
        }
        // 180° about x: trace −1, the x branch: q = [0, 1, 0, 0].
        assert_eq!(quat_of(&[[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]), [0.0, 1.0, 0.0, 0.0]);
        // 120° about (1,1,1)/√3 permutes the axes x→y→z: q = [1/2, 1/2, 1/2, 1/2].
        let q = quat_of(&[[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
        for a in q {
            assert!((a - 0.5).abs() < 1e-15, "{q:?}");
        }
    }

    #[test]
    fn units() {
        assert_eq!(si_unit("mV"), Some((1e-3, "V")));
        assert_eq!(si_unit("Nmm"), Some((1e-3, "N·m")));
        assert_eq!(si_unit("furlong"), None);
    }
}
