//! Validation harness (not part of the method): build trajopt inputs from a known truth,
//! and score the outputs against it.
//!
//! - [`synth_task`]: a drinking task in the task frame from subject measurements, with
//!   per-task variation of where the bottle and mouth are and of the timing, and three
//!   shapes: `model` (straight min-jerk transitions, what the reference assumes), `curved`
//!   (arched paths: the wrist lifts over the table when reaching, the bottle travels on an
//!   arc, asymmetric velocity profiles) and `creeping` (curved, plus slow drift during every
//!   pause and a small tremor).
//! - [`synth_zupt`]: a ZUPT-like estimate from a true trajectory: the true acceleration
//!   (second differences) plus a per-task bias, a bias random walk, white noise and a scale
//!   error, integrated with the velocity reset to zero at each dynamic phase's onset and
//!   (optionally) linearly de-drifted to zero at its offset; zero velocity in static samples.
//! - [`from_truth`]: the same from an `imu-sim` `truth.ndjson` (true positions turned into
//!   the task frame), for the simulator's cohort before the real pipeline exists.
//! - [`eval`]: mean absolute error per axis in cm and in % of the task's range of motion.
// Index loops mirror the equations (rows, columns, samples) more clearly than iterators.
#![allow(clippy::needless_range_loop)]

use std::collections::BTreeMap;
use std::path::Path;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal, Uniform};
use serde::Serialize;

use imutraj_core::cli;
use imutraj_core::error::{Error, Result};
use imutraj_core::schema;
use imutraj_core::stream::Record;
use imutraj_trajopt::reference::{Subject, min_jerk};

/// Shape of the synthetic movements.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Shape {
    Model,
    Curved,
    Creeping,
}

/// IMU error model of the synthetic ZUPT (m/s², task frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Noise {
    /// Standard deviation of the per-task constant bias, per axis.
    pub bias: [f64; 3],
    /// Bias random walk, m/s² per √s.
    pub bias_rw: f64,
    /// White noise standard deviation per sample.
    pub white: f64,
    /// Standard deviation of the scale error (fraction).
    pub scale: f64,
    /// Standard deviation of the amplitude of a gravity leak that changes within each
    /// dynamic phase (the orientation error changes as the wrist turns), per axis.
    pub leak: [f64; 3],
    /// Remove the linear velocity drift so v = 0 at each phase offset.
    pub dedrift: bool,
}

impl Noise {
    /// "typical": what a well-calibrated consumer IMU leaves after orientation estimation
    /// (a tilt error of 0.1–0.3° leaks 0.02–0.05 m/s² of gravity into x and y).
    pub fn typical() -> Noise {
        Noise {
            bias: [0.04, 0.04, 0.015],
            bias_rw: 0.03,
            white: 0.05,
            scale: 0.01,
            leak: [0.45, 0.12, 0.15],
            dedrift: true,
        }
    }
}

fn g(rng: &mut ChaCha8Rng, sd: f64) -> f64 {
    Normal::new(0.0, sd).map(|d| d.sample(rng)).unwrap_or(0.0)
}

fn u(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    Uniform::new(lo, hi).map(|d| d.sample(rng)).unwrap_or(lo)
}

/// Random subject measurements in plausible ranges.
pub fn synth_subject(rng: &mut ChaCha8Rng, id: i64) -> Subject {
    let h1 = u(rng, 0.25, 0.40);
    Subject {
        subject: Some(id.into()),
        h1,
        h2: u(rng, 0.05, 0.18),
        h3: u(rng, 0.25, 0.40),
        x_drink: Some(u(rng, 0.3, 0.7) * h1),
        y_bottle: None,
    }
}

/// One synthetic task: times (from 0), true positions (task frame) and phase labels.
/// `pause_scale` stretches the pauses (1 for ~8–12 s tasks).
pub fn synth_task(
    rng: &mut ChaCha8Rng,
    s: &Subject,
    shape: Shape,
    rate: f64,
    pause_scale: f64,
) -> (Vec<f64>, Vec<[f64; 3]>, Vec<u8>) {
    let lv = s.levels();
    let jit = |rng: &mut ChaCha8Rng, p: [f64; 3], sd: [f64; 3]| -> [f64; 3] {
        std::array::from_fn(|a| p[a] + g(rng, sd[a]))
    };
    let bottle = jit(rng, lv[1], [0.015, 0.015, 0.003]);
    let mouth = jit(rng, lv[2], [0.015, 0.015, 0.01]);
    let back = jit(rng, bottle, [0.008, 0.008, 0.002]);
    let home = jit(rng, [0.0; 3], [0.01, 0.01, 0.002]);
    let levels = [[0.0; 3], bottle, mouth, back, home];
    let dur: Vec<f64> = (0..4).map(|_| u(rng, 0.8, 1.5)).collect();
    let pauses =
        [u(rng, 0.3, 0.9) * pause_scale, u(rng, 1.0, 3.0) * pause_scale, u(rng, 0.3, 0.9) * pause_scale];
    // Curvature: lift over the table (z arc) when reaching/returning, forward arc (x) when
    // bringing the bottle up; asymmetric velocity (τ^γ warps); per-task amplitudes.
    let curved = shape != Shape::Model;
    let arc: Vec<[f64; 3]> = (0..4)
        .map(|k| {
            if !curved {
                return [0.0; 3];
            }
            match k {
                0 | 3 => [0.0, g(rng, 0.01), u(rng, 0.02, 0.06)],
                _ => [u(rng, 0.02, 0.06), g(rng, 0.01), 0.0],
            }
        })
        .collect();
    let gamma: Vec<f64> = (0..4).map(|_| if curved { u(rng, 0.75, 1.33) } else { 1.0 }).collect();
    let creep: Vec<[f64; 3]> = (0..3)
        .map(|_| if shape == Shape::Creeping { std::array::from_fn(|_| g(rng, 0.01)) } else { [0.0; 3] })
        .collect();
    let tremor = if shape == Shape::Creeping { 0.001 } else { 0.0 };
    let tremor_f = u(rng, 4.0, 7.0);
    let tremor_ph = u(rng, 0.0, std::f64::consts::TAU);
    // Segments: phase1, pause1, phase2, pause2, phase3, pause3, phase4.
    let mut t = Vec::new();
    let mut pos = Vec::new();
    let mut lab = Vec::new();
    let h = 1.0 / rate;
    let mut t0 = 0.0;
    let mut cur = levels[0];
    for seg in 0..7 {
        let dynamic = seg % 2 == 0;
        let k = seg / 2;
        let len = if dynamic { dur[k] } else { pauses[k] };
        let m = (len * rate).round().max(2.0) as usize;
        let start = cur;
        let first = if seg == 0 { 0 } else { 1 };
        for j in first..=m {
            let tau = j as f64 / m as f64;
            let p: [f64; 3] = if dynamic {
                let target = levels[k + 1];
                let s = min_jerk(tau.powf(gamma[k]));
                let bump = (std::f64::consts::PI * s).sin();
                std::array::from_fn(|a| start[a] + (target[a] - start[a]) * s + arc[k][a] * bump)
            } else {
                std::array::from_fn(|a| start[a] + creep[k][a] * min_jerk(tau))
            };
            let ti = t0 + j as f64 * h;
            let tr = tremor * (2.0 * std::f64::consts::PI * tremor_f * ti + tremor_ph).sin();
            t.push(ti);
            pos.push([p[0] + tr, p[1], p[2] + tr * 0.5]);
            lab.push(if dynamic { (k + 1) as u8 } else { 0 });
            if j == m {
                cur = p;
            }
        }
        t0 += m as f64 * h;
        // The first sample of a pause is the phase's last; keep the dynamic label there.
    }
    // The tremor must vanish at the start so the task frame origin is the start.
    let p0 = pos[0];
    for p in pos.iter_mut() {
        for a in 0..3 {
            p[a] -= p0[a];
        }
    }
    (t, pos, lab)
}

/// A ZUPT-like estimate of `pos` (see the module doc).
pub fn synth_zupt(
    rng: &mut ChaCha8Rng,
    pos: &[[f64; 3]],
    labels: &[u8],
    h: f64,
    noise: &Noise,
) -> Vec<[f64; 3]> {
    let n = pos.len();
    let mut acc = vec![[0.0; 3]; n];
    for i in 1..n.saturating_sub(1) {
        for a in 0..3 {
            acc[i][a] = (pos[i + 1][a] - 2.0 * pos[i][a] + pos[i - 1][a]) / (h * h);
        }
    }
    let mut bias: [f64; 3] = std::array::from_fn(|a| g(rng, noise.bias[a]));
    let scale: [f64; 3] = std::array::from_fn(|_| 1.0 + g(rng, noise.scale));
    // Gravity leak: within each dynamic phase, A·sin(πτ) + B·sin(2πτ) per axis.
    let mut leak = vec![[0.0; 3]; n];
    let mut i = 0;
    while i < n {
        let l = labels[i];
        let mut off = i;
        while off + 1 < n && labels[off + 1] == l {
            off += 1;
        }
        if l != 0 && off > i {
            let amp: [[f64; 2]; 3] =
                std::array::from_fn(|a| [g(rng, noise.leak[a]), g(rng, 0.5 * noise.leak[a])]);
            for (j, lk) in leak.iter_mut().enumerate().take(off + 1).skip(i) {
                let tau = (j - i) as f64 / (off - i) as f64;
                let (s1, s2) = ((std::f64::consts::PI * tau).sin(), (2.0 * std::f64::consts::PI * tau).sin());
                *lk = std::array::from_fn(|a| amp[a][0] * s1 + amp[a][1] * s2);
            }
        }
        i = off + 1;
    }
    let meas: Vec<[f64; 3]> = acc
        .iter()
        .zip(&leak)
        .map(|(a, lk)| {
            for b in bias.iter_mut() {
                *b += g(rng, noise.bias_rw * h.sqrt());
            }
            std::array::from_fn(|k| a[k] * scale[k] + bias[k] + lk[k] + g(rng, noise.white))
        })
        .collect();
    let mut vel = vec![[0.0; 3]; n];
    let mut i = 0;
    while i < n {
        if labels[i] == 0 {
            i += 1;
            continue;
        }
        let l = labels[i];
        let on = i;
        let mut off = i;
        while off + 1 < n && labels[off + 1] == l {
            off += 1;
        }
        for j in on + 1..=off {
            for a in 0..3 {
                vel[j][a] = vel[j - 1][a] + 0.5 * (meas[j - 1][a] + meas[j][a]) * h;
            }
        }
        if noise.dedrift && off > on {
            let end = vel[off];
            for j in on..=off {
                let f = (j - on) as f64 / (off - on) as f64;
                for a in 0..3 {
                    vel[j][a] -= end[a] * f;
                }
            }
        } else {
            vel[off] = [0.0; 3];
        }
        i = off + 1;
    }
    let mut out = vec![[0.0; 3]; n];
    for j in 1..n {
        for a in 0..3 {
            out[j][a] = out[j - 1][a] + 0.5 * (vel[j - 1][a] + vel[j][a]) * h;
        }
    }
    out
}

/// Write a synthetic cohort: `DIR/sNN_tM/input.ndjson` (t, subject, trial, task, phase,
/// ref_task = truth, pos_zupt) and `DIR/sNN_tM/subject_true.json`; `tasks` tasks per
/// recording separated by 2 s of rest (task and phase null).
#[allow(clippy::too_many_arguments)]
pub fn synth_cohort(
    dir: &Path,
    seed: u64,
    subjects: usize,
    trials: usize,
    tasks: usize,
    shape: Shape,
    noise: &Noise,
    pause_scale: f64,
) -> Result<()> {
    let rate = 100.0;
    let h = 1.0 / rate;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for si in 1..=subjects {
        let subj = synth_subject(&mut rng, si as i64);
        for tr in 1..=trials {
            let sub = dir.join(format!("s{si:02}_t{tr}"));
            std::fs::create_dir_all(&sub).map_err(|e| Error::io(sub.display().to_string(), &e))?;
            cli::write_json(&sub.join("subject_true.json"), &subj)?;
            let mut w = cli::file_writer(&sub.join("input.ndjson"))?;
            let mut t_off = 0.0;
            let rest =
                |w: &mut imutraj_core::stream::Writer<_>, t0: f64, n: usize, p: [f64; 3]| -> Result<f64> {
                    for j in 0..n {
                        let mut r = Record::new();
                        r.set(schema::T, &round6(t0 + j as f64 * h));
                        r.set(schema::SUBJECT, &si);
                        r.set(schema::TRIAL, &tr);
                        r.set_raw(schema::TASK, "null");
                        r.set_raw(schema::PHASE, "null");
                        r.set(schema::REF_TASK, &p);
                        w.write(&r)?;
                    }
                    Ok(t0 + n as f64 * h)
                };
            for k in 1..=tasks {
                t_off = rest(&mut w, t_off, 200, [0.0; 3])?;
                let (t, pos, lab) = synth_task(&mut rng, &subj, shape, rate, pause_scale);
                let z = synth_zupt(&mut rng, &pos, &lab, h, noise);
                for i in 0..t.len() {
                    let mut r = Record::new();
                    r.set(schema::T, &round6(t_off + t[i]));
                    r.set(schema::SUBJECT, &si);
                    r.set(schema::TRIAL, &tr);
                    r.set(schema::TASK, &k);
                    r.set(schema::PHASE, &lab[i]);
                    r.set(schema::REF_TASK, &round6a(pos[i]));
                    r.set(schema::POS_ZUPT, &round6a(z[i]));
                    w.write(&r)?;
                }
                t_off += t.len() as f64 * h;
            }
            rest(&mut w, t_off, 200, [0.0; 3])?;
            w.flush()?;
        }
    }
    Ok(())
}

fn round6(x: f64) -> f64 {
    (x * 1e6).round() / 1e6
}
fn round6a(p: [f64; 3]) -> [f64; 3] {
    p.map(|x| (x * 1e7).round() / 1e7)
}

/// From an imu-sim `truth.ndjson`: add `ref_task` (true position in the task frame of each
/// task) and a synthetic `pos_zupt`; pass the labels through. Samples outside tasks get no
/// new fields.
pub fn from_truth(input: Option<&Path>, seed: u64, noise: &Noise) -> Result<()> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut w = cli::stdout_writer();
    let cell = std::cell::RefCell::new(&mut w);
    imutraj_trajopt::for_each_task(
        input,
        imutraj_trajopt::Config::default().max_task_samples,
        |name, _k, recs| {
            let mut pos = Vec::with_capacity(recs.len());
            let mut lab = Vec::with_capacity(recs.len());
            let mut t = Vec::with_capacity(recs.len());
            for r in recs.iter() {
                let at = |m: String| Error::data_at(name, r.line_no, m);
                pos.push(r.vec3(schema::TRUE_POS).map_err(at)?);
                t.push(r.f64(schema::T).map_err(at)?);
                lab.push(r.get::<u8>(schema::PHASE).map_err(at)?.unwrap_or(0));
            }
            let q0 = recs[0].quat(schema::TRUE_Q).map_err(|m| Error::data_at(name, recs[0].line_no, m))?;
            let rq = imutraj_math::rot::quat(q0);
            let xs = rq * nalgebra::Vector3::new(1.0, 0.0, 0.0);
            let hx = nalgebra::Vector3::new(xs.x, xs.y, 0.0);
            let xt = if hx.norm() > 1e-9 { hx.normalize() } else { nalgebra::Vector3::x() };
            let zt = nalgebra::Vector3::z();
            let yt = zt.cross(&xt);
            let p0 = nalgebra::Vector3::from(pos[0]);
            let task: Vec<[f64; 3]> = pos
                .iter()
                .map(|p| {
                    let d = nalgebra::Vector3::from(*p) - p0;
                    [xt.dot(&d), yt.dot(&d), zt.dot(&d)]
                })
                .collect();
            let h = if t.len() > 1 { (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64 } else { 0.01 };
            let z = synth_zupt(&mut rng, &task, &lab, h, noise);
            let mut w = cell.borrow_mut();
            for (i, r) in recs.iter_mut().enumerate() {
                r.set(schema::REF_TASK, &task[i]);
                r.set(schema::POS_ZUPT, &z[i]);
                w.write(r)?;
            }
            Ok(())
        },
        |r| cell.borrow_mut().write(&r),
    )?;
    w.flush()
}

/// Mean absolute errors of one estimate, per axis.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Mae {
    pub cm: [f64; 3],
    pub pct_rom: [f64; 3],
}

/// The evaluation table: per subject and overall, for each field.
#[derive(Debug, Clone, Serialize)]
pub struct Table {
    pub fields: Vec<String>,
    pub tasks: usize,
    pub skipped: usize,
    /// subject label → field → errors (means over that subject's tasks).
    pub per_subject: BTreeMap<String, BTreeMap<String, Mae>>,
    /// field → errors (means over all tasks).
    pub overall: BTreeMap<String, Mae>,
}

/// Score `fields` against `truth_field` over every task of the inputs. Per task and axis,
/// MAE = mean |est − truth| over the task's samples and RoM = max − min of the truth on that
/// axis; the table averages tasks (per subject, and over all tasks).
pub fn eval(inputs: &[std::path::PathBuf], truth_field: &str, fields: &[String]) -> Result<Table> {
    let mut sums: BTreeMap<String, BTreeMap<String, (Mae, usize)>> = BTreeMap::new();
    let mut all: BTreeMap<String, (Mae, usize)> = BTreeMap::new();
    let (mut tasks, mut skipped) = (0usize, 0usize);
    let paths: Vec<Option<&Path>> =
        if inputs.is_empty() { vec![None] } else { inputs.iter().map(|p| Some(p.as_path())).collect() };
    for p in paths {
        imutraj_trajopt::for_each_task(
            p,
            imutraj_trajopt::Config::default().max_task_samples,
            |name, _k, recs| {
                let subject = recs[0].raw(schema::SUBJECT).unwrap_or("null").to_owned();
                let mut truth = Vec::with_capacity(recs.len());
                for r in recs.iter() {
                    truth.push(r.vec3_opt(truth_field).map_err(|m| Error::data_at(name, r.line_no, m))?);
                }
                let mut rows: Vec<(String, Mae)> = Vec::new();
                for f in fields {
                    let mut est = Vec::with_capacity(recs.len());
                    for r in recs.iter() {
                        est.push(r.vec3_opt(f).map_err(|m| Error::data_at(name, r.line_no, m))?);
                    }
                    let mut m = Mae::default();
                    for a in 0..3 {
                        let (mut s, mut c, mut lo, mut hi) = (0.0, 0usize, f64::INFINITY, f64::NEG_INFINITY);
                        for (tv, ev) in truth.iter().zip(&est) {
                            if let Some(tv) = tv {
                                lo = lo.min(tv[a]);
                                hi = hi.max(tv[a]);
                                if let Some(ev) = ev {
                                    s += (ev[a] - tv[a]).abs();
                                    c += 1;
                                }
                            }
                        }
                        if c == 0 {
                            skipped += 1; // a skipped task (null fields)
                            return Ok(());
                        }
                        m.cm[a] = 100.0 * s / c as f64;
                        m.pct_rom[a] = 100.0 * (s / c as f64) / (hi - lo).max(1e-9);
                    }
                    rows.push((f.clone(), m));
                }
                tasks += 1;
                for (f, m) in rows {
                    for tgt in [
                        sums.entry(subject.clone()).or_default().entry(f.clone()).or_default(),
                        all.entry(f).or_default(),
                    ] {
                        for a in 0..3 {
                            tgt.0.cm[a] += m.cm[a];
                            tgt.0.pct_rom[a] += m.pct_rom[a];
                        }
                        tgt.1 += 1;
                    }
                }
                Ok(())
            },
            |_| Ok(()),
        )?;
    }
    let mean = |(m, n): &(Mae, usize)| Mae {
        cm: m.cm.map(|x| x / *n as f64),
        pct_rom: m.pct_rom.map(|x| x / *n as f64),
    };
    let per_subject = sums
        .iter()
        .map(|(s, fs)| (s.clone(), fs.iter().map(|(f, v)| (f.clone(), mean(v))).collect()))
        .collect();
    let overall = all.iter().map(|(f, v)| (f.clone(), mean(v))).collect();
    Ok(Table { fields: fields.to_vec(), tasks, skipped, per_subject, overall })
}

/// The table as text (one row per subject and field, then the overall rows).
pub fn format_table(t: &Table) -> String {
    let mut s = String::new();
    s.push_str(&format!(
        "{:<10} {:<10} {:>7} {:>7} {:>7}   {:>6} {:>6} {:>6}\n",
        "subject", "field", "x cm", "y cm", "z cm", "x %", "y %", "z %"
    ));
    let mut row = |subj: &str, f: &str, m: &Mae| {
        s.push_str(&format!(
            "{:<10} {:<10} {:>7.2} {:>7.2} {:>7.2}   {:>6.1} {:>6.1} {:>6.1}\n",
            subj, f, m.cm[0], m.cm[1], m.cm[2], m.pct_rom[0], m.pct_rom[1], m.pct_rom[2]
        ));
    };
    for (subj, fs) in &t.per_subject {
        for f in &t.fields {
            if let Some(m) = fs.get(f) {
                row(subj, f, m);
            }
        }
    }
    for f in &t.fields {
        if let Some(m) = t.overall.get(f) {
            row("all", f, m);
        }
    }
    s
}

/// Whether `best` has a lower error than every other field on every axis, in cm and in %,
/// for every subject and overall. Returns the violations.
pub fn violations(t: &Table, best: &str) -> Vec<String> {
    let mut v = Vec::new();
    let mut check = |who: &str, fs: &BTreeMap<String, Mae>| {
        let Some(b) = fs.get(best) else { return };
        for (f, m) in fs {
            if f == best {
                continue;
            }
            for a in 0..3 {
                if b.cm[a] >= m.cm[a] || b.pct_rom[a] >= m.pct_rom[a] {
                    v.push(format!(
                        "{who}: {best} {:.2} cm / {:.1} % not below {f} {:.2} cm / {:.1} % on {}",
                        b.cm[a],
                        b.pct_rom[a],
                        m.cm[a],
                        m.pct_rom[a],
                        ["x", "y", "z"][a]
                    ));
                }
            }
        }
    };
    for (s, fs) in &t.per_subject {
        check(s, fs);
    }
    check("all", &t.overall);
    v
}
