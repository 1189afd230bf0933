//! The body of `orient`: read a stream, run the per-task filter, write it and the report.
//! A task's filter runs on past its own samples to the next task, so orient streams
//! through [`taskgroup::Contiguous`] rather than the grouped [`taskgroup::run`] of zupt.
//! Warnings (a task not integrated across a gap or skipped for saturation) go to the
//! caller's `diag` sink as they happen, so they precede a later error as they did on stderr.
//! `--method rest-anchored` holds every record of a task's segment (task start to the next
//! task's start) and solves it at the segment's end ([`crate::rest`]).

use std::collections::VecDeque;
use std::path::Path;

use nalgebra::{UnitQuaternion, Vector3};

use imutraj_core::cli;
use imutraj_core::error::{Error, Result};
use imutraj_core::gap::{Gap, StepClock};
use imutraj_core::schema;
use imutraj_core::stream::{Reader, Record, Writer};
use imutraj_core::taskgroup::{self, Contiguous};
use imutraj_math::rot;

use crate::madgwick::{Madgwick, Step};
use crate::rest;
use crate::static_run::{StaticRun, StaticStats};
use crate::taskframe::{self, RefFrame};
use crate::{AccBias, Gravity, Method, Options, Report, TaskReport, valenti};

mod rest_run;
mod vqf_run;

/// The fields `orient` reads from one record.
pub(crate) struct Sample {
    pub t: f64,
    pub acc: Vector3<f64>,
    pub gyr: Vector3<f64>,
    pub mag: Option<Vector3<f64>>,
    /// A gap before this sample: `gap: true` or a long step ([`Sample::long`]).
    pub gap: bool,
    /// `gap: true` (vicon-align's flag).
    pub flagged: bool,
    /// The step before this sample is a gap by the shared rule (or `--max-dt`).
    pub long: Option<Gap>,
    /// `sat: true`: an accelerometer or gyroscope axis at full scale.
    pub sat: bool,
    /// `--method rest-anchored`: the segmentation says still (`moving: false` and not in a
    /// phase 1–4); `false` for Madgwick.
    pub still: bool,
    /// `None`: no `ref_pos` field; `Some(None)`: present but null.
    ref_pos: Option<Option<Vector3<f64>>>,
    ref_q: Option<UnitQuaternion<f64>>,
}

/// Largest |acc| on an axis, m/s²: about 200 g, above the full scale of any wearable IMU
/// (the LSM9DS1 of the thesis's device: ±16 g; high-g parts: ±200 g). Issue 19, item 6.
pub const MAX_ACC: f64 = 2000.0;
/// Largest |gyr| on an axis, rad/s (dynamos-segment's bound; gyroscopes top out near
/// ±2000 °/s = 35 rad/s).
pub const MAX_GYR: f64 = 1000.0;
/// What [`MAX_ACC`] is, for the message.
pub(crate) const ACC_WHAT: &str = "m/s² (about 200 g, above any wearable IMU's full scale)";

/// A finite 3-vector within ±`max` on every axis; the message names the field, the axis, the
/// value and the likely cause.
pub(crate) fn in_range3(
    v: [f64; 3],
    key: &str,
    max: f64,
    what: &str,
) -> std::result::Result<Vector3<f64>, String> {
    if !v.iter().all(|x| x.is_finite()) {
        return Err(format!("field `{key}` is not finite"));
    }
    if let Some(a) = (0..3).find(|&a| v[a].abs() > max) {
        return Err(format!(
            "`{key}` {:e} on axis {} is beyond ±{max} {what}: a corrupted value, or not in SI units?",
            v[a],
            ["x", "y", "z"][a]
        ));
    }
    Ok(rot::v3(v))
}

/// `mag` is read only where it is used: every sample in the MARG form, otherwise the
/// static samples (the initial heading), which saves a parse per moving sample.
fn parse(rec: &Record, opt: &Options) -> std::result::Result<Sample, String> {
    let t = rec.f64(schema::T)?;
    let acc = in_range3(rec.vec3(schema::ACC)?, schema::ACC, MAX_ACC, ACC_WHAT)?;
    let gyr =
        in_range3(rec.vec3(schema::GYR)?, schema::GYR, MAX_GYR, "rad/s (above any gyroscope's full scale)")?;
    let still = if opt.method == Method::RestAnchored {
        let moving = rec.bool_opt(schema::MOVING)?.ok_or_else(|| {
            "no field `moving` (or null): --method rest-anchored needs the segmentation's labels `moving` and \
             `phase` (run dynamos-segment first)"
                .to_owned()
        })?;
        let phase = rec.i64_opt(schema::PHASE)?;
        !moving && phase.is_none_or(|p| p <= 0)
    } else {
        false
    };
    let want_mag = opt.marg || (opt.use_mag && (gyr.norm() < opt.static_gyr || still));
    let mag = if want_mag { rec.vec3_opt(schema::MAG)?.map(rot::v3) } else { None };
    let gap = rec.bool_opt(schema::GAP)?.unwrap_or(false);
    let sat = rec.bool_opt(schema::SAT)?.unwrap_or(false);
    let (ref_pos, ref_q) = if rec.has(schema::REF_POS) {
        (Some(rec.vec3_opt(schema::REF_POS)?.map(rot::v3)), rec.quat_opt(schema::REF_Q)?.map(rot::quat))
    } else {
        (None, None)
    };
    Ok(Sample { t, acc, gyr, mag, gap, flagged: gap, long: None, sat, still, ref_pos, ref_q })
}

/// A record held until its task window's mean is known.
type Held = (Record, Option<Vector3<f64>>, Option<[f64; 4]>);

struct Seg {
    label: Option<i64>,
    filter: Madgwick,
    r: UnitQuaternion<f64>,
    bias: Vector3<f64>,
    t_prev: f64,
    broken: bool,
    broken_in_window: bool,
    in_window: bool,
    /// More records than `--max-task-samples` were to be held: the held ones were written with
    /// null fields and the rest of the segment goes straight through, null.
    overflow: bool,
    /// Held records of the task window: record, task-frame acc, q.
    window: Vec<Held>,
    sum: Vector3<f64>,
    mean: Option<Vector3<f64>>,
    ref_frame: Option<RefFrame>,
    rep: TaskReport,
    /// `--method rest-anchored`: the smoother's input (the samples before the task since
    /// the start of the last static run, then the segment's up to a gap) and the held
    /// records of the segment.
    rest_in: Vec<rest::In>,
    rest_pre: usize,
    rest_held: Vec<Record>,
}

struct Run<'a, W: std::io::Write> {
    opt: &'a Options,
    /// Where warnings go (the tool's stderr).
    diag: &'a mut dyn FnMut(&str),
    input: String,
    out: Writer<W>,
    seg: Option<Seg>,
    stat: StaticRun,
    report: Report,
    /// Tasks started, to refuse one that comes back.
    order: Contiguous,
    /// Records written, to be given back to the reader (their buffers read the next ones).
    spent: Vec<Record>,
    /// `--method rest-anchored`: the samples since the start of the last static run (not
    /// across a gap or a saturated sample), the anchor before the next task.
    pre: VecDeque<rest::In>,
    /// The shared gap rule over every record's `t`.
    clock: StepClock,
}

fn null_fields(rec: &mut Record) {
    rec.set_raw(schema::Q, "null");
    rec.set_raw(schema::ACC_FREE, "null");
    if rec.has(schema::REF_POS) {
        rec.set_raw(schema::REF_TASK, "null");
    }
}

impl<W: std::io::Write> Run<'_, W> {
    fn start(&mut self, label: Option<i64>, rec: &Record, s: &Sample, st: StaticStats) -> Result<()> {
        self.finish()?;
        let opt = self.opt;
        let mut warnings = Vec::new();
        let acc0 = match st.acc {
            Some(a) => a,
            None => {
                warnings
                    .push("no static sample before the task: initial attitude from its first sample".into());
                s.acc
            }
        };
        let mag0 = if st.n > 0 { st.mag } else { s.mag };
        let (q0, heading) = match valenti::attitude(&acc0, mag0.as_ref()) {
            Some(v) => v,
            None => {
                return Err(Error::data_at(
                    &self.input,
                    rec.line_no,
                    "the accelerometer is zero at the task's start: no initial attitude",
                ));
            }
        };
        let r = match taskframe::heading_rotation(&q0) {
            Some(r) => r,
            None => {
                warnings.push(
                    "sensor x axis vertical at the task's start: task-frame heading left as Valenti's".into(),
                );
                UnitQuaternion::identity()
            }
        };
        let bias = if opt.gyro_bias { st.gyr } else { Vector3::zeros() };
        let filter = Madgwick::new(q0, opt.beta);
        let rep = TaskReport {
            task: label,
            first_line: rec.line_no,
            t_start: s.t,
            t_end: s.t,
            samples: 0,
            window_samples: 0,
            static_samples: st.n,
            static_s: st.span,
            acc_static_norm: acc0.norm(),
            gyr_bias: rot::a3(&st.gyr),
            gyr_bias_subtracted: opt.gyro_bias,
            heading_source: match heading {
                valenti::Heading::Mag => "mag",
                valenti::Heading::Zero => "zero",
            },
            heading_deg: taskframe::heading_deg(&q0),
            q0_earth: rot::arr(&q0),
            acc_mean: None,
            ref_origin_t: None,
            steps_without_acc: 0,
            steps_zero_gradient: 0,
            saturated_samples: 0,
            skipped: None,
            warnings,
            static_periods: None,
            acc_bias: None,
            vqf: None,
        };
        let rest_in =
            if opt.method == Method::RestAnchored { self.pre.iter().copied().collect() } else { Vec::new() };
        self.seg = Some(Seg {
            label,
            filter,
            r,
            bias,
            t_prev: s.t,
            broken: false,
            broken_in_window: false,
            in_window: true,
            overflow: false,
            window: Vec::new(),
            sum: Vector3::zeros(),
            mean: None,
            ref_frame: None,
            rep,
            rest_pre: rest_in.len(),
            rest_in,
            rest_held: Vec::new(),
        });
        Ok(())
    }

    /// The task window ended: subtract the mean and write the buffered records.
    fn close_window(&mut self) -> Result<()> {
        let Some(seg) = self.seg.as_mut() else { return Ok(()) };
        if !seg.in_window {
            return Ok(());
        }
        seg.in_window = false;
        if self.opt.gravity == Gravity::Mean && self.opt.method == Method::Madgwick {
            let n = seg.window.len();
            seg.mean = (!seg.broken_in_window && n > 0).then(|| seg.sum / n as f64);
            seg.rep.acc_mean = seg.mean.map(|m| rot::a3(&m));
            for (mut rec, acc_t, q) in seg.window.drain(..) {
                match q {
                    Some(q) => rec.set_f64s_pos0(schema::Q, &q),
                    None => rec.set_raw(schema::Q, "null"),
                }
                match (acc_t, seg.mean) {
                    (Some(a), Some(m)) => rec.set_f64s_pos0(schema::ACC_FREE, &rot::a3(&(a - m))),
                    _ => rec.set_raw(schema::ACC_FREE, "null"),
                }
                self.out.write(&rec)?;
                self.spent.push(rec);
            }
        }
        Ok(())
    }

    fn finish(&mut self) -> Result<()> {
        self.close_window()?;
        if let Some(mut seg) = self.seg.take() {
            if !seg.overflow {
                match self.opt.method {
                    Method::RestAnchored => self.finish_rest(&mut seg)?,
                    Method::Vqf | Method::VqfOffline => self.finish_vqf(&mut seg)?,
                    Method::Madgwick => {}
                }
            }
            if seg.rep.skipped.is_some() {
                self.report.skipped_tasks.push(seg.label);
            }
            self.report.tasks.push(seg.rep);
        }
        Ok(())
    }

    /// One record of the current segment.
    fn step(&mut self, mut rec: Record, s: &Sample, in_task: bool) -> Result<()> {
        if !in_task {
            self.close_window()?;
        }
        let opt = self.opt;
        let Some(seg) = self.seg.as_mut() else {
            null_fields(&mut rec);
            self.report.records_before_first_task += 1;
            self.out.write(&rec)?;
            self.spent.push(rec);
            return Ok(());
        };
        let first = seg.rep.samples == 0;
        seg.rep.samples += 1;
        if seg.in_window {
            seg.rep.window_samples += 1;
            seg.rep.t_end = s.t;
        }
        let dt = s.t - seg.t_prev;
        seg.t_prev = s.t;
        seg.rep.saturated_samples += usize::from(s.sat);
        let gap = !first && s.gap;
        let sat = s.sat && !opt.allow_saturated;
        if !seg.broken && (gap || sat) {
            seg.broken = true;
            seg.broken_in_window = seg.in_window;
            let what = if seg.in_window && opt.gravity == Gravity::Mean {
                "q is null from there to the next task and acc_free for the whole task"
            } else {
                "q and acc_free are null from there to the next task"
            };
            let task = seg.label.map_or("the stream".to_owned(), |k| format!("task {k}"));
            let why = if gap {
                let why = match (s.flagged, s.long) {
                    (false, Some(g)) => format!("{g} at t = {} s (line {})", s.t, rec.line_no),
                    _ => format!("gap in the IMU clock at t = {} s (line {})", s.t, rec.line_no),
                };
                (self.diag)(&format!(
                    "{}:{}: {task} not integrated across a gap: {why}; {what}",
                    self.input, rec.line_no
                ));
                why
            } else {
                // A clipped gyroscope loses the rotation beyond full scale (the heading and
                // tilt stay wrong after it); a clipped accelerometer pulls Madgwick's
                // correction towards a wrong gravity and biases the task's mean: see
                // docs/orient.md, "Saturation".
                let why = format!(
                    "saturated sample at t = {} s (line {}): the sensor was at its full-scale range, \
                     so the attitude and acc_free are wrong from there (--allow-saturated integrates through it)",
                    s.t, rec.line_no
                );
                (self.diag)(&format!("{}:{}: {task} skipped: {why}; {what}", self.input, rec.line_no));
                why
            };
            seg.rep.skipped = Some(format!("{why}: {what}"));
        }
        let rest = opt.method.holds();
        if rest && !seg.broken {
            seg.rest_in.push(rest::In { t: s.t, acc: s.acc, gyr: s.gyr, mag: s.mag, still: s.still });
        }
        let (q, acc_t) = if seg.broken || rest {
            (None, None)
        } else {
            if !first {
                let w = s.gyr - seg.bias;
                let step = match (opt.marg, s.mag) {
                    (true, Some(m)) => seg.filter.update_marg(&w, &s.acc, &m, dt),
                    _ => seg.filter.update_imu(&w, &s.acc, dt),
                };
                match step {
                    Step::Corrected => {}
                    Step::NoAcc => seg.rep.steps_without_acc += 1,
                    Step::ZeroGradient => seg.rep.steps_zero_gradient += 1,
                }
            }
            let qt = seg.r * seg.filter.attitude();
            (Some(rot::arr(&qt)), Some(qt * s.acc))
        };
        // Reference in the task frame from the mocap pose alone.
        if let Some(p) = s.ref_pos {
            if seg.ref_frame.is_none()
                && seg.in_window
                && let (Some(p), Some(q)) = (p, s.ref_q)
            {
                seg.ref_frame = Some(RefFrame::new(p, &q));
                seg.rep.ref_origin_t = Some(s.t);
                if !first {
                    seg.rep.warnings.push(format!(
                        "no mocap pose at the task's first sample: reference frame from t = {} s",
                        s.t
                    ));
                }
            }
            match (p, seg.ref_frame) {
                (Some(p), Some(f)) => rec.set_f64s_pos0(schema::REF_TASK, &rot::a3(&f.to_task(&p))),
                _ => rec.set_raw(schema::REF_TASK, "null"),
            }
        }
        let held = if rest { seg.rest_held.len() } else { seg.window.len() };
        if !seg.overflow
            && (rest || (opt.gravity == Gravity::Mean && seg.in_window))
            && held >= opt.max_task_samples
        {
            self.overflow(&rec)?;
        }
        let Some(seg) = self.seg.as_mut() else { return Ok(()) };
        let (q, acc_t) = if seg.overflow { (None, None) } else { (q, acc_t) };
        if rest && !seg.overflow {
            seg.rest_held.push(rec);
            return Ok(());
        }
        if opt.gravity == Gravity::Mean && seg.in_window && !seg.overflow {
            if let Some(a) = acc_t {
                seg.sum += a;
            }
            seg.window.push((rec, acc_t, q));
            return Ok(());
        }
        match q {
            Some(q) => rec.set_f64s_pos0(schema::Q, &q),
            None => rec.set_raw(schema::Q, "null"),
        }
        let free = acc_t.and_then(|a| match opt.gravity {
            Gravity::Model => Some(a - Vector3::new(0.0, 0.0, opt.g)),
            Gravity::Mean => seg.mean.map(|m| a - m),
        });
        match free {
            Some(f) => rec.set_f64s_pos0(schema::ACC_FREE, &rot::a3(&f)),
            None => rec.set_raw(schema::ACC_FREE, "null"),
        }
        self.out.write(&rec)?;
        self.spent.push(rec);
        Ok(())
    }
}

/// Run `orient` on a stream: `input` (`None` = stdin) to stdout, the report also to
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
    let input = reader.name().to_owned();
    let mut run = Run {
        opt,
        diag,
        input: input.clone(),
        out,
        seg: None,
        stat: StaticRun::default(),
        report: Report {
            tool: "orient",
            method: opt.method.holds().then_some(opt.method.name()),
            spread: (opt.method == Method::RestAnchored).then_some(match opt.spread {
                rest::Spread::Time => "time",
                rest::Spread::Angle => "angle",
            }),
            acc_bias: (opt.method == Method::RestAnchored).then_some(match opt.acc_bias {
                AccBias::Static => "static",
                AccBias::None => "none",
            }),
            beta: opt.beta,
            form: if opt.marg { "marg" } else { "imu" },
            gravity: match opt.gravity {
                Gravity::Mean => "mean",
                Gravity::Model => "model",
            },
            g: opt.g,
            gyro_bias: opt.gyro_bias,
            static_gyr: opt.static_gyr,
            allow_saturated: opt.allow_saturated,
            records: 0,
            records_before_first_task: 0,
            tasks: Vec::new(),
            skipped_tasks: Vec::new(),
        },
        order: Contiguous::default(),
        spent: Vec::new(),
        pre: VecDeque::new(),
        clock: StepClock::new(opt.max_dt),
    };
    // `None` until the first record says whether the stream has tasks.
    let mut tasks_mode: Option<bool> = None;
    // Stream without tasks: records of the leading static run, held until it ends.
    let mut lead: Vec<(Record, Sample)> = Vec::new();
    let mut leading = true;
    while let Some(rec) = reader.next_record()? {
        taskgroup::recycle(reader, &mut run.spent);
        run.report.records += 1;
        let mut s = parse(&rec, opt).map_err(|m| Error::data_at(&input, rec.line_no, m))?;
        s.long = run.clock.next(s.t);
        s.gap |= s.long.is_some();
        let has_tasks = *tasks_mode.get_or_insert_with(|| rec.has(schema::TASK));
        if !has_tasks && opt.method == Method::RestAnchored {
            return Err(Error::data_at(
                &input,
                rec.line_no,
                "no field `task`: --method rest-anchored needs the segmentation's labels `task`, \
                 `phase` and `moving` (run dynamos-segment first)",
            ));
        }
        if !has_tasks {
            if leading {
                let first = lead.is_empty();
                if (first || !s.gap) && run.stat.push(&s, opt, false) {
                    lead.push((rec, s));
                    continue;
                }
                leading = false;
                start_single(&mut run, &mut lead, Some((&rec, &s)))?;
            }
            run.step(rec, &s, true)?;
            continue;
        }
        let label = rec.i64_opt(schema::TASK).map_err(|m| Error::data_at(&input, rec.line_no, m))?;
        let current = run.seg.as_ref().map(|g| g.label);
        if let Some(k) = label
            && (current != Some(Some(k)) || run.seg.as_ref().is_some_and(|g| !g.in_window))
        {
            run.order.start(k, &input, rec.line_no)?;
            let st = run.stat.stats(s.t, opt.static_max);
            run.start(Some(k), &rec, &s, st)?;
        }
        run.stat.push(&s, opt, true);
        if opt.method == Method::RestAnchored {
            run.push_pre(&s);
        }
        run.step(rec, &s, label.is_some())?;
    }
    if leading && !lead.is_empty() {
        start_single(&mut run, &mut lead, None)?;
    }
    run.finish()?;
    run.out.flush()?;
    Ok(run.report)
}

/// Start the single task of a stream without `task` from its leading static run, then
/// filter the held records.
fn start_single<W: std::io::Write>(
    run: &mut Run<'_, W>,
    lead: &mut Vec<(Record, Sample)>,
    next: Option<(&Record, &Sample)>,
) -> Result<()> {
    // The leading run is either still in progress or was just completed by a moving sample.
    let st = run.stat.stats(0.0, f64::INFINITY);
    let held = std::mem::take(lead);
    match held.first() {
        Some((rec, s)) => run.start(None, rec, s, st)?,
        None => match next {
            Some((rec, s)) => run.start(None, rec, s, st)?,
            None => return Ok(()),
        },
    }
    for (rec, s) in held {
        run.step(rec, &s, true)?;
    }
    Ok(())
}
