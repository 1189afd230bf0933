//! The mocap side of vicon-align in bounded memory: the stream is parsed once into
//! temporary binary files ([`imutraj_core::spill`]), then turned into one reference record per
//! frame (`ref_pos`, `ref_q`, `ref_gyr`) on disk, read back in order by pass 2 and by index
//! range by the clock search.
//!
//! Markers: parse → `T` (times) + `R` (raw marker positions); the median frame interval
//! (exact, [`imutraj_math::median::MedianDt`]) gives the rate, the grid check, the longest filled
//! gap and the filter design; `R` read forward → gap filling ([`super::gaps::GapFiller`]) →
//! forward filter pass ([`super::runs::ForwardRun`], one spill per marker); those
//! spills read backward → backward filter pass → cluster frame → angular velocity
//! ([`super::angvel::Reverse`]) → `B`, written from the last frame to the first.
//! Rigid body: parse → `T` + `R` (`ref_q`, `ref_pos`); `R` read backward → rate → `B`.
//! Each frame's result is computed with the same arithmetic as the whole-array code, so
//! the output has the same bits.

use super::runs::{BackwardRun, ForwardRun};
use super::{FilterReport, MarkerReport, Options, angvel, cluster, gaps, marker_names, parse_markers};
use imutraj_core::cli;
use imutraj_core::error::{Error, Result};
use imutraj_core::schema;
use imutraj_core::spill::{Spill, SpillWriter};
use imutraj_math::filter::Lowpass;
use imutraj_math::filter::zerophase::Design;
use imutraj_math::median::MedianDt;

/// Width of the `B` records: `[mask, pos × 3, q (w, x, y, z) × 4, gyr × 3]`, mask bits
/// 1 = pos, 2 = q, 4 = gyr.
pub const B_WIDTH: usize = 11;

/// One frame's reference.
#[derive(Debug, Clone, Copy, Default)]
pub struct Frame {
    pub pos: Option<[f64; 3]>,
    pub q: Option<[f64; 4]>,
    pub gyr: Option<[f64; 3]>,
}

impl Frame {
    pub fn decode(r: &[f64]) -> Frame {
        let m = r.first().copied().unwrap_or(0.0) as u32;
        let v = |k: usize| r.get(k).copied().unwrap_or(f64::NAN);
        Frame {
            pos: (m & 1 != 0).then(|| [v(1), v(2), v(3)]),
            q: (m & 2 != 0).then(|| [v(4), v(5), v(6), v(7)]),
            gyr: (m & 4 != 0).then(|| [v(8), v(9), v(10)]),
        }
    }

    fn encode(&self) -> [f64; B_WIDTH] {
        let mut r = [0.0; B_WIDTH];
        let mut m = 0u32;
        if let Some(p) = self.pos {
            m |= 1;
            r[1..4].copy_from_slice(&p);
        }
        if let Some(q) = self.q {
            m |= 2;
            r[4..8].copy_from_slice(&q);
        }
        if let Some(g) = self.gyr {
            m |= 4;
            r[8..11].copy_from_slice(&g);
        }
        r[0] = m as f64;
        r
    }
}

/// The mocap reference on disk.
pub struct Mocap {
    pub n: usize,
    pub h: f64,
    /// Frame times, frame order.
    pub t: Spill,
    /// Per frame [`Frame`], from the last frame to the first (record `n − 1 − i` is frame `i`).
    pub b: Spill,
    pub source: &'static str,
    pub markers: Option<MarkerReport>,
    pub filter: Option<FilterReport>,
    pub lowpass: Option<Lowpass>,
}

impl Mocap {
    /// Frames `i0..i1` in order.
    pub fn frames(&self, i0: usize, i1: usize) -> Result<Vec<Frame>> {
        let i1 = i1.min(self.n);
        if i0 >= i1 {
            return Ok(Vec::new());
        }
        let raw = self.b.read_range(self.n - i1, self.n - i0)?;
        Ok(raw.chunks_exact(B_WIDTH).rev().map(Frame::decode).collect())
    }
}

pub fn read_mocap(opts: &Options) -> Result<Mocap> {
    let mut rd = cli::reader(Some(&opts.mocap))?;
    let name = rd.name().to_owned();
    let names = marker_names(opts);
    let mut tw = SpillWriter::create("vicon-align-mocap-t", 1)?;
    let mut rw: Option<SpillWriter> = None;
    let mut rigid: Option<bool> = None;
    let mut seen = vec![false; names.len()];
    let mut lines = cli::LineMap::default();
    let mut med = MedianDt::default();
    let mut t_prev = f64::NAN;
    let mut rec_buf: Vec<f64> = Vec::with_capacity(2 + 3 * names.len());
    while let Some(rec) = rd.next_record()? {
        let line = rec.line_no;
        let is_rigid = match rigid {
            Some(r) => r,
            None => {
                let r = if rec.has(schema::REF_Q) {
                    true
                } else if rec.has(schema::MARKERS) {
                    false
                } else {
                    return Err(
                        rd.err("a mocap frame needs `markers` (cluster markers) or a rigid-body `ref_q`")
                    );
                };
                rigid = Some(r);
                let width = if r { 8 } else { 1 + 3 * names.len() };
                rw = Some(SpillWriter::create("vicon-align-mocap-raw", width)?);
                r
            }
        };
        let t = rec.f64(schema::T).map_err(|m| rd.err(m))?;
        if !tw.is_empty() {
            med.push(t - t_prev);
        }
        t_prev = t;
        lines.push(tw.len(), line);
        tw.push(&[t])?;
        rec_buf.clear();
        if is_rigid {
            if !rec.has(schema::REF_Q) {
                return Err(rd.err("missing field `ref_q` (the first frame has a rigid-body pose)"));
            }
            let qq = rec.quat_opt(schema::REF_Q).map_err(|m| rd.err(m))?;
            if let Some(a) = qq {
                let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2] + a[3] * a[3]).sqrt();
                if !(n > 0.5 && n < 1.5) {
                    return Err(rd.err(format!("`ref_q` has norm {n}, not a unit quaternion")));
                }
            }
            let pos = rec.vec3_opt(schema::REF_POS).map_err(|m| rd.err(m))?;
            let mask = qq.is_some() as u32 | (pos.is_some() as u32) << 1;
            rec_buf.push(mask as f64);
            rec_buf.extend_from_slice(&qq.unwrap_or([0.0; 4]));
            rec_buf.extend_from_slice(&pos.unwrap_or([0.0; 3]));
        } else {
            let raw = rec.raw(schema::MARKERS).unwrap_or("null");
            let mk = parse_markers(raw, &names).map_err(|m| {
                rd.err(format!("field `markers` must map names to [x,y,z] in metres or null ({m})"))
            })?;
            let mut mask = 0u32;
            rec_buf.push(0.0);
            for (k, (present, v)) in mk.into_iter().enumerate() {
                seen[k] |= present;
                mask |= (v.is_some() as u32) << k;
                rec_buf.extend_from_slice(&v.unwrap_or([0.0; 3]));
            }
            rec_buf[0] = mask as f64;
        }
        if let Some(w) = &mut rw {
            w.push(&rec_buf)?;
        }
        rd.recycle(rec);
    }
    let n = tw.len();
    if n < 3 {
        return Err(Error::data_in(name, format!("{n} mocap frames: at least 3 are needed")));
    }
    let t = tw.finish()?;
    let raw = match rw {
        Some(w) => w.finish()?,
        None => return Err(Error::data_in(name, "no mocap frames")),
    };
    // The median interval (three more passes over the times), then the grid check.
    let h = med.finish(|f| t.each_step(f))?.unwrap_or(0.0);
    {
        let mut r = t.forward()?;
        let mut prev: Option<f64> = None;
        let mut k = 0usize;
        while let Some(v) = r.next_rec()? {
            if let Some(p) = prev {
                let dt = v[0] - p;
                if (dt - h).abs() > 0.01 * h {
                    return Err(Error::data_at(
                        name,
                        lines.line_of(k),
                        format!(
                            "mocap frame interval {dt} s differs from the median {h} s by more than 1 % \
                             (vicon-align needs a regular frame grid; dropped frames must be null, not missing)"
                        ),
                    ));
                }
            }
            prev = Some(v[0]);
            k += 1;
        }
    }
    let fs = 1.0 / h;
    if rigid == Some(true) {
        let b = rigid_frames(&t, &raw)?;
        return Ok(Mocap { n, h, t, b, source: "rigid_body", markers: None, filter: None, lowpass: None });
    }
    for (k, nm) in names.iter().enumerate() {
        if !seen[k] {
            return Err(Error::data_in(
                name,
                format!("marker `{nm}` is in no frame (set the cluster markers with --cluster O,X,Y)"),
            ));
        }
    }
    let lowpass =
        if opts.cutoff_hz > 0.0 { Some(Lowpass::butter(opts.order, opts.cutoff_hz, fs)?) } else { None };
    let design = lowpass.as_ref().map(Design::new);
    let max_gap = (opts.max_gap_s * fs + 1e-9).floor().max(0.0) as usize;
    let mut rep = MarkerReport { max_gap_frames: max_gap, ..Default::default() };
    let oi = opts.origin.as_ref().and_then(|o| names.iter().position(|n| n == o)).unwrap_or(0);
    let (b, with_pose, mut sizes) =
        marker_frames(&t, raw, names.len(), max_gap, design.as_ref(), oi, &names, &mut rep)?;
    if let Some(size) = imutraj_math::median::matlab(&mut sizes)
        && size > MAX_CLUSTER_M
    {
        return Err(Error::data_in(
            name,
            format!(
                "the cluster markers {} are {size:.1} m apart (median): a marker cluster spans a few \
                 centimetres, so these coordinates look like millimetres written as metres (mocap-import \
                 converts lab files to metres)",
                names[..3].join(", ")
            ),
        ));
    }
    if with_pose == 0 {
        return Err(Error::data_in(
            name,
            format!("no frame has all three cluster markers {} visible", names[..3].join(", ")),
        ));
    }
    let filter = lowpass.as_ref().map(|lp| FilterReport {
        kind: "butterworth low-pass, zero-phase (sosfiltfilt)",
        order: lp.order(),
        cutoff_hz: lp.cutoff_hz(),
        effective_order: 2 * lp.order(),
    });
    Ok(Mocap { n, h, t, b, source: "markers", markers: Some(rep), filter, lowpass })
}

/// Rigid body: the pose as it is, the rate from it; `B` from the last frame.
fn rigid_frames(t: &Spill, raw: &Spill) -> Result<Spill> {
    let mut bw = SpillWriter::create("vicon-align-mocap-ref", B_WIDTH)?;
    let mut tr = t.backward()?;
    let mut rr = raw.backward()?;
    let mut rate = angvel::Reverse::default();
    // Frames wait one step for their rate.
    let mut waiting: Option<Frame> = None;
    while let (Some(tv), Some(r)) = (tr.next_rec()?, rr.next_rec()?) {
        let m = r[0] as u32;
        let q = (m & 1 != 0).then(|| imutraj_math::rot::quat([r[1], r[2], r[3], r[4]]));
        let pos = (m & 2 != 0).then(|| [r[5], r[6], r[7]]);
        if let Some(g) = rate.push(tv[0], q)
            && let Some(mut f) = waiting.take()
        {
            f.gyr = g;
            bw.push(&f.encode())?;
        }
        waiting = Some(Frame { pos, q: q.map(|q| imutraj_math::rot::arr(&q)), gyr: None });
    }
    if let (Some(g), Some(mut f)) = (rate.finish(), waiting.take()) {
        f.gyr = g;
        bw.push(&f.encode())?;
    }
    bw.finish()
}

/// Largest plausible cluster size, m: the longer of |X − O| and |Y − O|, median over the
/// frames. A forearm cluster spans 5–15 cm and even a large rigid body well under a metre;
/// millimetres written as metres make it tens of metres (project issue 19, item 6).
pub const MAX_CLUSTER_M: f64 = 2.0;
/// Frames whose cluster size enters the median (bounded memory; the first ones with a pose).
const SIZE_FRAMES: usize = 10_000;

/// Markers: gaps filled, filtered (forward pass to per-marker spills, backward pass while
/// `B` is written), cluster frame and rate. Returns `B`, the number of frames with a pose
/// and the cluster size (m, [`MAX_CLUSTER_M`]) of up to [`SIZE_FRAMES`] of them.
#[allow(clippy::too_many_arguments)]
fn marker_frames(
    t: &Spill,
    raw: Spill,
    nm: usize,
    max_gap: usize,
    design: Option<&Design>,
    oi: usize,
    names: &[String],
    rep: &mut MarkerReport,
) -> Result<(Spill, usize, Vec<f64>)> {
    // Forward: gap filling, then the forward filter pass (or the filled values as they
    // are), one spill per marker.
    let identity = Design::identity();
    let d = design.unwrap_or(&identity);
    let mut fill: Vec<gaps::GapFiller> = (0..nm).map(|_| gaps::GapFiller::new(max_gap)).collect();
    let mut fwd: Vec<ForwardRun> =
        (0..nm).map(|k| ForwardRun::new(d, &format!("vicon-align-marker{k}"))).collect::<Result<_>>()?;
    {
        let mut rr = raw.forward()?;
        while let Some(r) = rr.next_rec()? {
            let m = r[0] as u32;
            for k in 0..nm {
                let v = (m >> k & 1 != 0).then(|| [r[1 + 3 * k], r[2 + 3 * k], r[3 + 3 * k]]);
                fill[k].push(v);
                while let Some(v) = fill[k].pop() {
                    fwd[k].push(v)?;
                }
            }
        }
    }
    drop(raw);
    let mut spills = Vec::with_capacity(nm);
    for (k, (mut f, w)) in fill.into_iter().zip(fwd).enumerate() {
        f.finish();
        let mut w = w;
        while let Some(v) = f.pop() {
            w.push(v)?;
        }
        rep.gaps.insert(names[k].clone(), f.stats);
        let (frames, ends, short) = w.finish()?;
        if design.is_some() {
            rep.frames_too_short += short;
        }
        spills.push((frames, ends));
    }
    // Backward: filtered markers → cluster frame → rate, from the last frame.
    let mut back: Vec<BackwardRun> =
        spills.iter().map(|(f, e)| BackwardRun::new(d, f, e)).collect::<Result<_>>()?;
    let mut bw = SpillWriter::create("vicon-align-mocap-ref", B_WIDTH)?;
    let mut tr = t.backward()?;
    let mut rate = angvel::Reverse::default();
    let mut waiting: Option<Frame> = None;
    let mut with_pose = 0usize;
    let mut sizes = Vec::new();
    let mut p = vec![None; nm];
    while let Some(tv) = tr.next_rec()? {
        for (k, b) in back.iter_mut().enumerate() {
            p[k] = b.next_value()?;
        }
        let q = match (p[0], p[1], p[2]) {
            (Some(o), Some(x), Some(y)) => {
                if sizes.len() < SIZE_FRAMES {
                    let d = |a: [f64; 3]| {
                        ((a[0] - o[0]).powi(2) + (a[1] - o[1]).powi(2) + (a[2] - o[2]).powi(2)).sqrt()
                    };
                    sizes.push(d(x).max(d(y)));
                }
                cluster::quat(o, x, y)
            }
            _ => None,
        };
        with_pose += q.is_some() as usize;
        if let Some(g) = rate.push(tv[0], q)
            && let Some(mut f) = waiting.take()
        {
            f.gyr = g;
            bw.push(&f.encode())?;
        }
        waiting = Some(Frame { pos: p[oi], q: q.map(|q| imutraj_math::rot::arr(&q)), gyr: None });
    }
    if let (Some(g), Some(mut f)) = (rate.finish(), waiting.take()) {
        f.gyr = g;
        bw.push(&f.encode())?;
    }
    Ok((bw.finish()?, with_pose, sizes))
}
