//! `--method rest-anchored` inside [`super::Run`]: the samples kept before a task (the
//! anchor of its first dynamic phase) and the solve-and-write of a held segment.

use nalgebra::{UnitQuaternion, Vector3};

use imutraj_core::error::{Error, Result};
use imutraj_core::schema;
use imutraj_core::stream::Record;
use imutraj_math::rot;

use super::{Run, Sample, Seg};
use crate::{AccBias, AccBiasReport, Gravity, StaticPeriodReport, accbias, rest, taskframe, valenti};

/// Longest static run kept before a task for `--method rest-anchored` (its most recent
/// part; bounds the memory of a long rest), s.
const PRE_STATIC_MAX_S: f64 = 30.0;

impl<W: std::io::Write> Run<'_, W> {
    /// `--method rest-anchored`: the sample after the ones in `pre`.
    pub(super) fn push_pre(&mut self, s: &Sample) {
        let opt = self.opt;
        let sat = s.sat && !opt.allow_saturated;
        if s.gap || sat || (s.still && self.pre.back().is_some_and(|p| !p.still)) {
            self.pre.clear();
        }
        // A moving tail longer than --static-max leaves no anchor (as for Madgwick's
        // static period), and moving samples without a static run before them are not kept.
        if !s.still
            && self
                .pre
                .iter()
                .rev()
                .take_while(|p| !p.still)
                .last()
                .is_some_and(|p| s.t - p.t > opt.static_max)
        {
            self.pre.clear();
        }
        if sat || (!s.still && self.pre.is_empty()) {
            return;
        }
        // A long rest keeps its last PRE_STATIC_MAX_S.
        while s.still && self.pre.front().is_some_and(|p| s.t - p.t > PRE_STATIC_MAX_S) {
            self.pre.pop_front();
        }
        self.pre.push_back(rest::In { t: s.t, acc: s.acc, gyr: s.gyr, mag: s.mag, still: s.still });
    }

    /// A task holds more than `--max-task-samples` records at `rec`: it is skipped and named,
    /// its held records written with null fields; the rest of its segment goes straight
    /// through, null (docs/orient.md, "Memory").
    pub(super) fn overflow(&mut self, rec: &Record) -> Result<()> {
        let opt = self.opt;
        let Some(seg) = self.seg.as_mut() else { return Ok(()) };
        seg.overflow = true;
        seg.broken_in_window |= seg.in_window;
        if !seg.broken {
            seg.broken = true;
            let task = seg.label.map_or("the stream (one task)".to_owned(), |k| format!("task {k}"));
            let why = format!(
                "more than {} samples at t = {} s (line {}) (--max-task-samples; orient holds a task's \
                 records in memory until its end)",
                opt.max_task_samples,
                rec.f64(schema::T).unwrap_or(f64::NAN),
                rec.line_no
            );
            let what = "q and acc_free are null for the task";
            (self.diag)(&format!("{}:{}: {task} skipped: {why}; {what}", self.input, rec.line_no));
            seg.rep.skipped = Some(format!("{why}: {what}"));
        }
        seg.mean = None;
        seg.rest_in.clear();
        let held: Vec<Record> =
            seg.window.drain(..).map(|(r, ..)| r).chain(std::mem::take(&mut seg.rest_held)).collect();
        for mut r in held {
            r.set_raw(schema::Q, "null");
            r.set_raw(schema::ACC_FREE, "null");
            self.out.write(&r)?;
            self.spent.push(r);
        }
        Ok(())
    }

    /// `--method rest-anchored`: solve the held segment and write it.
    pub(super) fn finish_rest(&mut self, seg: &mut Seg) -> Result<()> {
        let opt = self.opt;
        let held = std::mem::take(&mut seg.rest_held);
        let n_pre = seg.rest_pre;
        // The accelerometer bias first: everything below (anchors, acc_free) sees acc − b.
        // The still cores do not move with it (their bounds are relative to the medians).
        if opt.acc_bias == AccBias::Static {
            let e = accbias::from_segment(&seg.rest_in, opt.g);
            for x in &mut seg.rest_in {
                x.acc -= e.bias;
            }
            if e.capped {
                seg.rep
                    .warnings
                    .push(format!("accelerometer bias estimate capped at {:.3} m/s² (90 mg)", accbias::CAP));
            }
            seg.rep.acc_bias = Some(AccBiasReport {
                bias: rot::a3(&e.bias),
                cores: e.cores,
                sigma_best: e.sigma_best,
                sigma_worst: e.sigma_worst,
                residual_rms: e.residual_rms,
                capped: e.capped,
            });
        }
        let solved = match rest::solve(&seg.rest_in, opt.spread, opt.use_mag) {
            Ok(v) => v,
            Err(rest::Fail::ZeroAcc(i)) => {
                let line = held.get(i.saturating_sub(n_pre)).map_or(seg.rep.first_line, |r| r.line_no);
                return Err(Error::data_at(
                    &self.input,
                    line,
                    "the mean accelerometer of a static period is zero: no attitude",
                ));
            }
        };
        let qe = &solved.q[n_pre..];
        // Report: the first static period (the one before the task when there is one).
        if let Some(p) = solved.statics.first() {
            let sl = &seg.rest_in[p.first..=p.last];
            seg.rep.static_samples = sl.len();
            seg.rep.static_s = sl[sl.len() - 1].t - sl[0].t;
            seg.rep.acc_static_norm = p.acc.norm();
            seg.rep.gyr_bias = rot::a3(&p.bias);
            seg.rep.q0_earth = rot::arr(&solved.q[p.first]);
        } else {
            seg.rep.static_samples = 0;
            seg.rep.static_s = 0.0;
            seg.rep.warnings.push("no static period in the segment: gyroscope alone, no bias removed".into());
        }
        seg.rep.gyr_bias_subtracted = !solved.statics.is_empty();
        seg.rep.heading_source = match solved.heading {
            valenti::Heading::Mag => "mag",
            valenti::Heading::Zero => "zero",
        };
        seg.rep.static_periods = Some(
            solved
                .statics
                .iter()
                .map(|p| StaticPeriodReport {
                    t_start: seg.rest_in[p.first].t,
                    t_end: seg.rest_in[p.last].t,
                    acc_norm: p.acc.norm(),
                    gyr_bias: rot::a3(&p.bias),
                    correction_deg: p.correction_rad.to_degrees(),
                })
                .collect(),
        );
        let acc: Vec<Vector3<f64>> = seg.rest_in[n_pre..].iter().map(|x| x.acc).collect();
        self.write_segment(seg, held, qe, &acc)
    }

    /// Write a held segment with its attitude `qe` (sensor → earth, one per sample of the
    /// segment up to a gap; the rest get null) and the accelerometer `acc` it used: the task
    /// frame from the attitude at the task's first sample (docs/schema.md), `acc_free` by
    /// `--gravity`.
    pub(super) fn write_segment(
        &mut self,
        seg: &mut Seg,
        held: Vec<Record>,
        qe: &[UnitQuaternion<f64>],
        acc: &[Vector3<f64>],
    ) -> Result<()> {
        let opt = self.opt;
        let n_ok = qe.len();
        // Task frame from the attitude at the task's first sample (docs/schema.md).
        let r = match qe.first() {
            Some(q0) => {
                seg.rep.heading_deg = taskframe::heading_deg(q0);
                taskframe::heading_rotation(q0).unwrap_or_else(|| {
                    seg.rep.warnings.push(
                        "sensor x axis vertical at the task's start: task-frame heading left as Valenti's"
                            .into(),
                    );
                    UnitQuaternion::identity()
                })
            }
            None => UnitQuaternion::identity(),
        };
        let qt: Vec<UnitQuaternion<f64>> = qe.iter().map(|q| r * q).collect();
        let acc_t: Vec<Vector3<f64>> = qt.iter().zip(acc).map(|(q, a)| q * a).collect();
        let gref = match opt.gravity {
            Gravity::Model => Some(Vector3::new(0.0, 0.0, opt.g)),
            Gravity::Mean => {
                let w = seg.rep.window_samples;
                let m = (!seg.broken_in_window && n_ok >= w && w > 0)
                    .then(|| acc_t[..w].iter().sum::<Vector3<f64>>() / w as f64);
                seg.rep.acc_mean = m.map(|m| rot::a3(&m));
                m
            }
        };
        for (k, mut rec) in held.into_iter().enumerate() {
            match qt.get(k) {
                Some(q) => rec.set_f64s_pos0(schema::Q, &rot::arr(q)),
                None => rec.set_raw(schema::Q, "null"),
            }
            match (acc_t.get(k), gref) {
                (Some(a), Some(g)) => rec.set_f64s_pos0(schema::ACC_FREE, &rot::a3(&(a - g))),
                _ => rec.set_raw(schema::ACC_FREE, "null"),
            }
            self.out.write(&rec)?;
            self.spent.push(rec);
        }
        Ok(())
    }
}
