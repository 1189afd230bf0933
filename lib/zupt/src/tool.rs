//! The body of `zupt`: read a stream, buffer each task, integrate it, write it and the
//! report. A skipped task is named to the caller's `diag` sink when it ends, so the
//! warning precedes a later error as it did on stderr.

use std::path::Path;

use imutraj_core::cli;
use imutraj_core::error::{Error, Result};
use imutraj_core::gap::{Gap, StepClock};
use imutraj_core::schema;
use imutraj_core::stream::{Reader, Record, Writer};
use imutraj_core::taskgroup::{self, Tasks};

use crate::detectors::{self, Detector};
use crate::{
    Method, Options, Report, RtsReport, TaskReport, ZvSource, integrate, rest_motion, rts, velocity,
};

fn detector_name(k: Detector) -> &'static str {
    match k {
        Detector::Shoe => "shoe",
        Detector::Are => "are",
        Detector::Mv => "mv",
        Detector::Mag => "mag",
    }
}

const FIELDS: [&str; 6] =
    [schema::VEL_DDI, schema::POS_DDI, schema::VEL_ZUPT, schema::POS_ZUPT, crate::VEL_RTS, crate::POS_RTS];

/// The fields written as `null`: the four, and with `--method rts` the smoother's two.
fn null_fields(rec: &mut Record, rts: bool) {
    for f in &FIELDS[..if rts { 6 } else { 4 }] {
        rec.set_raw(f, "null");
    }
}

/// One buffered sample of a task.
struct Item {
    rec: Record,
    t: f64,
    acc_free: Option<[f64; 3]>,
    zero: bool,
    acc: [f64; 3],
    gyr: [f64; 3],
}

struct Task {
    label: Option<i64>,
    /// `q` at the task's first sample (`--method rts`; null: `acc_free` is null too).
    q0: Option<[f64; 4]>,
    items: Vec<Item>,
    /// First cause not to integrate (a gap or a saturated sample): line and why.
    refuse: Option<(usize, String)>,
    /// First null `acc_free` (line, why): a consequence, reported only when no cause is
    /// found (orient nulls a whole task whose later sample is saturated or after a gap).
    null_acc: Option<(usize, String)>,
    saturated: usize,
    /// Records of the task (held or, after an overflow, written through).
    samples: usize,
    first_line: usize,
    t_start: f64,
    t_end: f64,
    /// More than `--max-task-samples` records: the held ones were written with null fields,
    /// the rest go straight through, null.
    overflow: bool,
}

impl Task {
    /// `capacity`: the length of the last task (tasks of a recording are alike), so the
    /// samples are not moved as the buffer grows.
    fn new(label: Option<i64>, capacity: usize) -> Task {
        Task {
            label,
            q0: None,
            items: Vec::with_capacity(capacity),
            refuse: None,
            null_acc: None,
            saturated: 0,
            samples: 0,
            first_line: 0,
            t_start: f64::NAN,
            t_end: f64::NAN,
            overflow: false,
        }
    }

    /// Whether the sample at `line` stops the integration of the task (docs/zupt.md,
    /// "Gaps, saturation and nulls"); the first cause is kept.
    #[allow(clippy::too_many_arguments)]
    fn check(
        &mut self,
        opt: &Options,
        line: usize,
        t: f64,
        long: Option<Gap>,
        gap: bool,
        sat: bool,
        null: bool,
    ) {
        self.saturated += usize::from(sat);
        let first = self.samples == 0;
        if first {
            (self.first_line, self.t_start) = (line, t);
        }
        self.samples += 1;
        self.t_end = t;
        if self.refuse.is_none() {
            if !first && gap {
                self.refuse = Some((
                    line,
                    format!("gap in the IMU clock at t = {t} s (line {line}): not integrated across it"),
                ));
            } else if let Some(g) = long.filter(|_| !first) {
                self.refuse =
                    Some((line, format!("{g} at t = {t} s (line {line}): not integrated across it")));
            } else if sat && !opt.allow_saturated {
                self.refuse = Some((
                    line,
                    format!(
                        "saturated sample at t = {t} s (line {line}): the sensor was at its full-scale range, \
                         its acceleration is clipped (--allow-saturated integrates through it)"
                    ),
                ));
            }
        }
        if self.null_acc.is_none() && null {
            self.null_acc = Some((
                line,
                format!("acc_free is null at t = {t} s (line {line}): orient could not compute it"),
            ));
        }
    }
}

struct Run<'a, W: std::io::Write> {
    opt: &'a Options,
    /// Where warnings go (the tool's stderr).
    diag: &'a mut dyn FnMut(&str),
    input: String,
    out: Writer<W>,
    report: Report,
    use_detector: bool,
    /// `None` until the first record says whether the stream has tasks.
    tasks_mode: Option<bool>,
    /// The shared gap rule over every record's `t`.
    clock: StepClock,
    /// Time of the record [`Tasks::label`] just read, s, for [`Tasks::add`].
    t: f64,
    /// The length of the last task, the capacity of the next one.
    last_len: usize,
    /// `--method rts`.
    rts: bool,
    smoother: rts::Smoother,
}

impl<W: std::io::Write> Run<'_, W> {
    fn flush_task(&mut self, task: Task, spent: &mut Vec<Record>) -> Result<()> {
        let Task {
            label,
            q0,
            items,
            refuse,
            null_acc,
            saturated,
            samples,
            first_line,
            t_start,
            t_end,
            overflow,
        } = task;
        let task_overflow = overflow;
        if samples == 0 {
            return Ok(());
        }
        let mut rep = TaskReport {
            task: label,
            first_line,
            t_start,
            t_end,
            samples,
            zero_velocity_from: if self.use_detector {
                detector_name(self.opt.detector.kind)
            } else {
                "phase"
            },
            zero_velocity_samples: 0,
            dynamic_intervals: 0,
            max_residual_velocity: None,
            max_residual_t: None,
            rest_motion: None,
            rest_motion_t: None,
            doubtful: false,
            open_intervals: 0,
            pos_ddi_end: None,
            pos_zupt_end: None,
            saturated_samples: saturated,
            skipped: None,
            rts: None,
        };
        if let Some((line, why)) = refuse.or(null_acc) {
            let name = label.map_or("the stream (one task)".to_owned(), |k| format!("task {k}"));
            if !task_overflow {
                (self.diag)(&format!("{}:{line}: {name} skipped: {why}", self.input));
            }
            rep.skipped = Some(why);
            for mut it in items {
                null_fields(&mut it.rec, self.rts);
                self.out.write(&it.rec)?;
                spent.push(it.rec);
            }
            self.report.skipped_tasks.push(label);
            self.report.tasks.push(rep);
            return Ok(());
        }
        let t: Vec<f64> = items.iter().map(|i| i.t).collect();
        let a: Vec<[f64; 3]> = items.iter().map(|i| i.acc_free.unwrap_or([0.0; 3])).collect();
        let zero: Vec<bool> = if self.use_detector {
            let acc: Vec<[f64; 3]> = items.iter().map(|i| i.acc).collect();
            let gyr: Vec<[f64; 3]> = items.iter().map(|i| i.gyr).collect();
            detectors::detect(&self.opt.detector, &acc, &gyr)
        } else {
            items.iter().map(|i| i.zero).collect()
        };
        let vel_ddi = integrate::cumtrapz(&t, &a);
        let pos_ddi = integrate::cumtrapz(&t, &vel_ddi);
        // A task ends at rest (offset of its phase 4); a stream cut by the detector may not.
        let z = velocity::velocity(&t, &a, &zero, self.opt.linear, !self.use_detector);
        let pos_zupt = integrate::cumtrapz(&t, &z.vel);
        rep.zero_velocity_samples = zero.iter().filter(|&&b| b).count();
        rep.dynamic_intervals = z.intervals;
        rep.max_residual_velocity = (z.intervals > z.open_intervals).then_some(z.max_residual);
        if rep.max_residual_velocity.is_some() {
            rep.max_residual_t = t.get(z.max_residual_at).copied();
        }
        let rm = rest_motion::rest_motion(&t, &a, &zero, self.opt.rest_window);
        if rm.bounds > 0 {
            (rep.rest_motion, rep.rest_motion_t) = (Some(rm.max_mps), t.get(rm.at).copied());
        }
        let line_of = |k: usize| items.get(k).map_or(first_line, |i| i.rec.line_no);
        // The first reason found names the task (docs/zupt.md, "Residual check").
        let why = if let (Some(v), Some(at)) = (rep.rest_motion, rep.rest_motion_t)
            && v > self.opt.max_rest_motion
        {
            Some((
                line_of(rm.at),
                format!(
                    "velocity changes by {v:.3} m/s in the static samples beside the phase bound at t = {at} s \
                     (--max-rest-motion {} m/s): the hand still moved where the phases say it rests",
                    self.opt.max_rest_motion
                ),
            ))
        } else if let (Some(r), Some(at)) = (rep.max_residual_velocity, rep.max_residual_t)
            && r > self.opt.max_residual
        {
            Some((
                line_of(z.max_residual_at),
                format!(
                    "residual velocity {r:.3} m/s at the end of a dynamic phase (t = {at} s) exceeds \
                     --max-residual {} m/s: the orientation drifted or the phases are misplaced",
                    self.opt.max_residual
                ),
            ))
        } else {
            None
        };
        if let Some((line, why)) = why {
            rep.doubtful = true;
            self.report.doubtful_tasks.push(label);
            let name = label.map_or("the stream (one task)".to_owned(), |k| format!("task {k}"));
            (self.diag)(&format!(
                "{}:{line}: {name}: doubtful: {why} (docs/zupt.md, \"Residual check\")",
                self.input
            ));
        }
        rep.open_intervals = z.open_intervals;
        rep.pos_ddi_end = pos_ddi.last().copied();
        rep.pos_zupt_end = pos_zupt.last().copied();
        let smooth = if self.rts {
            let acc: Vec<[f64; 3]> = items.iter().map(|i| i.acc).collect();
            let gyr: Vec<[f64; 3]> = items.iter().map(|i| i.gyr).collect();
            let [w, x, y, zq] = q0.unwrap_or([1.0, 0.0, 0.0, 0.0]);
            let q0 = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, zq));
            let inp =
                rts::Input { t: &t, acc: &acc, gyr: &gyr, zero: &zero, q0, end_at_rest: !self.use_detector };
            let o = self.smoother.run(&self.opt.rts, &inp);
            rep.rts = Some(RtsReport {
                acc_bias: o.acc_bias,
                gyr_bias: o.gyr_bias,
                g: o.g,
                updates: o.updates,
                pos_rts_end: o.pos.last().copied().unwrap_or([0.0; 3]),
            });
            Some(o)
        } else {
            None
        };
        for (i, mut it) in items.into_iter().enumerate() {
            it.rec.set_f64s_pos0(schema::VEL_DDI, &vel_ddi[i]);
            it.rec.set_f64s_pos0(schema::POS_DDI, &pos_ddi[i]);
            it.rec.set_f64s_pos0(schema::VEL_ZUPT, &z.vel[i]);
            it.rec.set_f64s_pos0(schema::POS_ZUPT, &pos_zupt[i]);
            if let Some(o) = &smooth {
                // A task without one zero-velocity sample has nothing to observe: its
                // smoothed fields would be free inertial navigation (metres of drift), so null.
                if o.updates > 0 {
                    it.rec.set_f64s_pos0(crate::VEL_RTS, &o.vel[i]);
                    it.rec.set_f64s_pos0(crate::POS_RTS, &o.pos[i]);
                } else {
                    it.rec.set_raw(crate::VEL_RTS, "null");
                    it.rec.set_raw(crate::POS_RTS, "null");
                }
            }
            self.out.write(&it.rec)?;
            spent.push(it.rec);
        }
        self.report.tasks.push(rep);
        Ok(())
    }
}

/// Run `zupt` on a stream: `input` (`None` = stdin) to stdout, the report also to
/// `--report` (a failed run writes none); warnings to `diag`.
pub fn run(input: Option<&Path>, opt: &Options, diag: &mut dyn FnMut(&str)) -> Result<Report> {
    cli::filter(input, opt.report.as_deref(), |r, w| process(r, w, opt, diag))
}

/// The body of [`run`] on any reader and writer; returns the report.
pub fn process<R: std::io::BufRead, W: std::io::Write>(
    reader: &mut Reader<R>,
    out: Writer<W>,
    opt: &Options,
    diag: &mut dyn FnMut(&str),
) -> Result<Report> {
    opt.check()?;
    let mut run = Run {
        opt,
        diag,
        input: reader.name().to_owned(),
        out,
        report: Report {
            tool: "zupt",
            zero_velocity: "phase",
            zupt: if opt.linear { "linear" } else { "plain" },
            linear_drift_removal: opt.linear,
            method: if opt.method == Method::Rts { "rts" } else { "zupt" },
            allow_saturated: opt.allow_saturated,
            max_residual_velocity_limit: opt.max_residual.is_finite().then_some(opt.max_residual),
            rest_motion_limit: opt.max_rest_motion.is_finite().then_some(opt.max_rest_motion),
            rest_window_s: opt.rest_window,
            doubtful_tasks: Vec::new(),
            records: 0,
            records_outside_tasks: 0,
            tasks: Vec::new(),
            skipped_tasks: Vec::new(),
        },
        use_detector: false,
        tasks_mode: None,
        clock: StepClock::new(opt.max_dt),
        t: 0.0,
        last_len: 0,
        rts: opt.method == Method::Rts,
        smoother: rts::Smoother::new(),
    };
    taskgroup::run(reader, &mut run)?;
    run.out.flush()?;
    Ok(run.report)
}

impl<W: std::io::Write> Tasks for Run<'_, W> {
    type Group = Task;

    #[inline]
    fn label(&mut self, rec: &Record) -> Result<Option<Option<i64>>> {
        self.report.records += 1;
        let at = |m: String| Error::data_at(&self.input, rec.line_no, m);
        if self.tasks_mode.is_none() {
            self.tasks_mode = Some(rec.has(schema::TASK));
            let has_phase = rec.has(schema::PHASE);
            self.use_detector = match self.opt.zv {
                ZvSource::Auto => !has_phase,
                ZvSource::Phase => false,
                ZvSource::Detector => true,
            };
            if self.opt.zv == ZvSource::Phase && !has_phase {
                return Err(at("--zero-velocity phase needs a `phase` field (from dynamos-segment)".into()));
            }
            self.report.zero_velocity =
                if self.use_detector { detector_name(self.opt.detector.kind) } else { "phase" };
        }
        self.t = rec.f64(schema::T).map_err(at)?;
        if self.tasks_mode == Some(true) {
            Ok(rec.i64_opt(schema::TASK).map_err(at)?.map(Some))
        } else {
            Ok(Some(None))
        }
    }

    fn open(&mut self, label: Option<i64>) -> Task {
        Task::new(label, self.last_len)
    }

    #[inline]
    fn add(&mut self, task: Option<&mut Task>, mut rec: Record, spent: &mut Vec<Record>) -> Result<()> {
        let (opt, t, line) = (self.opt, self.t, rec.line_no);
        let at = |m: String| Error::data_at(&self.input, line, m);
        // Checked on every record, inside tasks or not: a stream that never went through
        // orient is an error, not a silently null output.
        if !rec.has(schema::ACC_FREE) {
            return Err(at("missing field `acc_free` (run orient first)".into()));
        }
        let acc_free = rec.vec3_opt(schema::ACC_FREE).map_err(at)?;
        let long = self.clock.next(t);
        let Some(task) = task else {
            null_fields(&mut rec, self.rts);
            self.report.records_outside_tasks += 1;
            self.out.write(&rec)?;
            spent.push(rec);
            return Ok(());
        };
        let gap = rec.bool_opt(schema::GAP).map_err(at)?.unwrap_or(false);
        let sat = rec.bool_opt(schema::SAT).map_err(at)?.unwrap_or(false);
        task.check(opt, line, t, long, gap, sat, acc_free.is_none());
        if !task.overflow && task.items.len() >= opt.max_task_samples {
            task.overflow = true;
            let why = format!(
                "more than {} samples at t = {t} s (line {line}) (--max-task-samples; zupt holds a task's \
                 records in memory until its end)",
                opt.max_task_samples
            );
            let name = task.label.map_or("the stream (one task)".to_owned(), |k| format!("task {k}"));
            let (at, why) = task.refuse.get_or_insert((line, why));
            (self.diag)(&format!("{}:{at}: {name} skipped: {why}", self.input));
            for mut it in task.items.drain(..) {
                null_fields(&mut it.rec, self.rts);
                self.out.write(&it.rec)?;
                spent.push(it.rec);
            }
        }
        if task.overflow {
            null_fields(&mut rec, self.rts);
            self.out.write(&rec)?;
            spent.push(rec);
            return Ok(());
        }
        if self.rts && task.items.is_empty() {
            if !rec.has(schema::Q) {
                return Err(at("missing field `q` (--method rts needs orient's attitude)".into()));
            }
            task.q0 = rec.quat_opt(schema::Q).map_err(at)?;
        }
        let (zero, acc, gyr) = if self.use_detector {
            (false, rec.vec3(schema::ACC).map_err(at)?, rec.vec3(schema::GYR).map_err(at)?)
        } else if self.rts {
            let phase = rec.i64_opt(schema::PHASE).map_err(at)?;
            if let Some(p) = phase
                && !(0..=4).contains(&p)
            {
                return Err(at(format!("field `phase` must be 0..4 or null, got {p}")));
            }
            (phase.unwrap_or(0) == 0, rec.vec3(schema::ACC).map_err(at)?, rec.vec3(schema::GYR).map_err(at)?)
        } else {
            let phase = rec.i64_opt(schema::PHASE).map_err(at)?;
            if let Some(p) = phase
                && !(0..=4).contains(&p)
            {
                return Err(at(format!("field `phase` must be 0..4 or null, got {p}")));
            }
            (phase.unwrap_or(0) == 0, [0.0; 3], [0.0; 3])
        };
        task.items.push(Item { rec, t, acc_free, zero, acc, gyr });
        Ok(())
    }

    fn close(&mut self, task: Task, spent: &mut Vec<Record>) -> Result<()> {
        self.last_len = task.items.len().min(self.opt.max_task_samples);
        self.flush_task(task, spent)
    }
}
