//! Pass 2 of `vicon-align`: one record per mocap frame the IMU covers, the IMU records read
//! again in order (two at a time) and interpolated at the frame's time on the IMU clock,
//! the reference frame attached.

use std::fs::File;
use std::io::{BufReader, Write};

use imutraj_core::cli::{LineMap, Lines};
use imutraj_core::error::{Error, Result};
use imutraj_core::schema;
use imutraj_core::spill::{Forward, Spill};
use imutraj_core::stream::{Record, Writer};
use imutraj_core::twopass::{self, SecondPass};
use imutraj_math::gap::GapRule;

use super::drift::Mapping;
use super::markers::vec3_text;
use super::mocap::{self, Mocap};
use super::report::Dropped;

/// What pass 2 needs of the IMU pass 1 read.
pub(crate) struct Imu<'a> {
    pub again: &'a SecondPass,
    /// The input's name in messages.
    pub name: &'a str,
    /// `[t, gyr]` of every sample (to check that pass 2 reads the same records).
    pub g: &'a Spill,
    pub n: usize,
    pub t_first: f64,
    pub t_last: f64,
    pub lines: &'a LineMap,
}

/// The counts of pass 2, for the report.
pub(crate) struct Frames {
    pub before: Dropped,
    pub after: Dropped,
    pub gap_frames: usize,
    pub sat_frames: usize,
    /// Frames written without a reference pose.
    pub no_ref: usize,
}

/// One IMU record read back in pass 2 with the fields vicon-align interpolates.
struct ImuRec {
    rec: Record,
    t: f64,
    acc: Option<[f64; 3]>,
    gyr: [f64; 3],
    mag: Option<[f64; 3]>,
    sat: Option<bool>,
}

fn lerp(a: [f64; 3], b: [f64; 3], w: f64) -> [f64; 3] {
    [a[0] + w * (b[0] - a[0]), a[1] + w * (b[1] - a[1]), a[2] + w * (b[2] - a[2])]
}

/// The IMU records in order, each checked against pass 1's time.
struct Again<'a> {
    imu: &'a Imu<'a>,
    src: Lines<BufReader<File>>,
    g_fwd: Forward<'a>,
    /// Index of the next record in the source.
    next_idx: usize,
}

impl Again<'_> {
    /// The next record; `spare`: the record of a sample left behind, whose buffers the next
    /// one is read into.
    fn next(&mut self, spare: Option<ImuRec>) -> Result<ImuRec> {
        let name = self.imu.name;
        let ln = self.imu.lines.line_of(self.next_idx);
        self.next_idx += 1;
        let t_pass1 = self.g_fwd.next_rec()?.map(|r| r[0]);
        let changed = || twopass::changed(name);
        let at = |m: String| Error::data_at(name.to_owned(), ln, m);
        let Some(line) = self.src.next_line()? else { return Err(changed()) };
        let text = std::str::from_utf8(line).map_err(|_| changed())?;
        let rec = Record::reparse(spare.map(|s| s.rec).unwrap_or_default(), text).map_err(|_| changed())?;
        // The same record as in pass 1 (a file rewritten in between is an error).
        let t = rec.f64(schema::T).ok();
        if t.map(f64::to_bits) != t_pass1.map(f64::to_bits) {
            return Err(changed());
        }
        let opt3 = |key: &str| match rec.raw(key) {
            None | Some("null") => Ok(None),
            Some(raw) => match vec3_text(raw) {
                Some(v) => Ok(Some(v)),
                None => rec.vec3_opt(key).map_err(at),
            },
        };
        // Checked in this order: acc, gyr, mag, sat.
        let acc = opt3(schema::ACC)?;
        let gyr = match rec.raw(schema::GYR).and_then(vec3_text) {
            Some(v) => v,
            None => rec.vec3(schema::GYR).map_err(at)?,
        };
        let mag = opt3(schema::MAG)?;
        Ok(ImuRec {
            t: t.unwrap_or(f64::NAN),
            acc,
            gyr,
            mag,
            sat: rec.bool_opt(schema::SAT).map_err(at)?,
            rec,
        })
    }
}

/// Write one record per mocap frame inside the IMU's span (on the mocap clock through `m`),
/// the IMU interpolated at it, `gap` by `rule`, the reference frame attached.
pub(crate) fn write_frames<W: Write>(
    imu: &Imu,
    mocap: &Mocap,
    m: Mapping,
    rule: GapRule,
    mount: Option<[f64; 4]>,
    out: &mut Writer<W>,
) -> Result<Frames> {
    // `g ≈ R m` (pairing.rs): R turns cluster-frame vectors into the sensor frame, so the
    // sensor's pose is ref_q ⊗ R⁻¹ and its rate R · ref_gyr.
    let mount = mount
        .map(|[w, x, y, z]| nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z)));
    let to_sensor_q = |q: [f64; 4]| -> [f64; 4] {
        let Some(r) = mount else { return q };
        let c = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]));
        let s = (c * r.inverse()).into_inner();
        [s.w, s.i, s.j, s.k]
    };
    let to_sensor_v = |v: [f64; 3]| -> [f64; 3] {
        let Some(r) = mount else { return v };
        let o = r * nalgebra::Vector3::from(v);
        [o.x, o.y, o.z]
    };
    let (n_imu, t_first, t_last) = (imu.n, imu.t_first, imu.t_last);
    let src = imu.again.lines(imu.name)?;
    let mut again = Again { imu, src, g_fwd: imu.g.forward()?, next_idx: 0 };
    let mut win: std::collections::VecDeque<ImuRec> = std::collections::VecDeque::with_capacity(3);
    let (mut before, mut after) = (Dropped::default(), Dropped::default());
    let (mut gap_frames, mut sat_frames, mut no_ref) = (0usize, 0usize, 0usize);
    let mut tr = mocap.t.forward()?;
    let mut br = mocap.b.backward()?;
    // Index of win[0] (the sample j of the bracketing pair j, j + 1).
    let mut j = 0usize;
    // The output record, its buffers reused from frame to frame.
    let mut out_rec = Record::new();
    while let (Some(tv), Some(bv)) = (tr.next_rec()?, br.next_rec()?) {
        let tm = tv[0];
        let fr = mocap::Frame::decode(bv);
        let tau = m.to_imu(tm);
        // `resample::locate` on the whole recording: the last j with t[j] ≤ τ (at most
        // n − 2), None outside [t_first, t_last].
        if !(tau >= t_first && tau <= t_last) {
            if tau < t_first {
                before.add(tm)
            } else {
                after.add(tm)
            }
            continue;
        }
        while win.len() < 2 {
            win.push_back(again.next(None)?);
        }
        while j + 2 < n_imu && win[1].t <= tau {
            let old = win.pop_front();
            j += 1;
            win.push_back(again.next(old)?);
        }
        let (a, b) = (&win[0], &win[1]);
        let wgt = ((tau - a.t) / (b.t - a.t)).clamp(0.0, 1.0);
        let base = if wgt < 0.5 { a } else { b };
        let rec = &mut out_rec;
        rec.clone_from(&base.rec);
        rec.set_f64(schema::T, tm);
        match (a.acc, b.acc) {
            (Some(x), Some(y)) => rec.set_f64s(schema::ACC, &lerp(x, y, wgt)),
            _ if rec.has(schema::ACC) => rec.set_raw(schema::ACC, "null"),
            _ => {}
        }
        rec.set_f64s(schema::GYR, &lerp(a.gyr, b.gyr, wgt));
        match (a.mag, b.mag) {
            (Some(x), Some(y)) => rec.set_f64s(schema::MAG, &lerp(x, y, wgt)),
            _ if rec.has(schema::MAG) => rec.set_raw(schema::MAG, "null"),
            _ => {}
        }
        if a.sat.is_some() || b.sat.is_some() {
            let s = a.sat.unwrap_or(false) || b.sat.unwrap_or(false);
            sat_frames += s as usize;
            rec.set_raw(schema::SAT, if s { "true" } else { "false" });
        }
        let gap = rule.is_gap(b.t - a.t) && wgt > 0.0 && wgt < 1.0;
        gap_frames += gap as usize;
        rec.set_raw(schema::GAP, if gap { "true" } else { "false" });
        rec.set_f64s_opt(schema::REF_POS, fr.pos.as_ref().map(|v| &v[..]));
        no_ref += fr.q.is_none() as usize;
        rec.set_f64s_opt(schema::REF_Q, fr.q.map(to_sensor_q).as_ref().map(|v| &v[..]));
        rec.set_f64s_opt(schema::REF_GYR, fr.gyr.map(to_sensor_v).as_ref().map(|v| &v[..]));
        out.write(rec)?;
    }
    Ok(Frames { before, after, gap_frames, sat_frames, no_ref })
}
