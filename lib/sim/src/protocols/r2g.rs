//! `r2g`: the reach-to-grasp drinking protocol of the thesis's chapter 3.
//!
//! Per recording: 8 s rest, the alignment wave (pronation/supination about the forearm),
//! 8 s rest, then K drinking tasks of four minimum-jerk phases (1 reach & grasp the bottle,
//! 2 bring it to the mouth, 3 return the bottle, 4 return the hand) with ≈4 s static
//! between phases and 8–12 s rest between tasks, then 5 s rest.
//!
//! Targets are set in each task's frame (origin at the wrist at the task's start, x the
//! horizontal direction of the sensor's x axis there, z up): the bottle at `[h1, 0, 0]`,
//! the mouth at `[0, h2, h3]` (each repetition jittered by about 1 cm). The sensor sits on
//! the dorsal wrist, x along the forearm towards the hand, z out of the back of the wrist,
//! so at rest x points horizontally at the bottle within a few degrees.

use nalgebra::{UnitQuaternion, Vector3};
use rand::{Rng, RngExt};
use serde_json::{Value, json};

use crate::motion::{Builder, Fun, Labels, Timeline, Turn};
use crate::sensor::{gauss, rng, unif};

const DEG: f64 = std::f64::consts::PI / 180.0;

/// One simulated subject: anthropometrics (task frame, m) and habits.
#[derive(Debug, Clone)]
pub struct Subject {
    pub id: u32,
    /// Bottle distance along x.
    pub h1: f64,
    /// Lateral shift to the mouth along y.
    pub h2: f64,
    /// Mouth height along z.
    pub h3: f64,
    /// Movement-duration factor (1 = the cohort's mean speed; > 1 slower).
    pub slowness: f64,
    /// Creeps slowly at phase boundaries instead of holding still.
    pub creep: bool,
    /// Lab heading of the bottle direction (rad) and the wrist's rest position in the lab.
    pub heading: f64,
    pub rest: Vector3<f64>,
}

impl Subject {
    pub fn draw(seed: u64, id: u32, creepers: &[u32]) -> Subject {
        let mut r = rng(seed, "r2g-subject", u64::from(id), 0);
        Subject {
            id,
            h1: unif(&mut r, 0.25, 0.40),
            h2: unif(&mut r, 0.10, 0.22),
            h3: unif(&mut r, 0.30, 0.45),
            slowness: unif(&mut r, 0.8, 1.25),
            creep: creepers.contains(&id),
            heading: unif(&mut r, -std::f64::consts::PI, std::f64::consts::PI),
            rest: Vector3::new(unif(&mut r, -0.3, 0.3), unif(&mut r, -0.3, 0.3), unif(&mut r, 0.76, 0.80)),
        }
    }

    pub fn json(&self) -> Value {
        json!({"subject": self.id, "h1": self.h1, "h2": self.h2, "h3": self.h3})
    }
}

fn rz(a: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), a)
}
fn ry(a: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::y_axis(), a)
}
fn rx(a: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), a)
}

fn jitter<R: Rng>(r: &mut R, sxy: f64, sz: f64) -> Vector3<f64> {
    Vector3::new(sxy * gauss(r), sxy * gauss(r), sz * gauss(r))
}

fn random_unit<R: Rng>(r: &mut R) -> Vector3<f64> {
    loop {
        let v = Vector3::new(gauss(r), gauss(r), gauss(r));
        if v.norm() > 1e-3 {
            return v.normalize();
        }
    }
}

/// A static part inside a task: a hold, or for a creeping subject a slow drift.
fn static_part<R: Rng>(b: &mut Builder, r: &mut R, dur: f64, creep: bool, labels: Labels) {
    if creep {
        let d = random_unit(r) * unif(r, 0.008, 0.02);
        let axis = random_unit(r);
        let angle = unif(r, 1.0, 4.0) * DEG;
        let turn = Some(Turn { axis: nalgebra::Unit::new_normalize(axis), angle, fun: Fun::MinJerk });
        b.push(dur, vec![(d, Fun::MinJerk)], turn, Labels { moving: false, movement: None, ..labels });
    } else {
        b.hold(dur, labels);
    }
}

/// Timeline and the protocol's meta.json keys of one recording.
pub fn build(seed: u64, subj: &Subject, trial: u32, tasks: u32) -> (Timeline, Value) {
    let mut r = rng(seed, "r2g-trial", u64::from(subj.id), u64::from(trial));
    let q_rest = rz(subj.heading + unif(&mut r, -2.0, 2.0) * DEG)
        * ry(unif(&mut r, -3.0, 3.0) * DEG)
        * rx(unif(&mut r, -5.0, 5.0) * DEG);
    let mut b = Builder::new(subj.rest, q_rest);
    let none = Labels::default();
    b.hold(8.0, none);

    // Alignment wave: pronation/supination about the forearm (sensor x).
    let freq = unif(&mut r, 1.2, 1.6);
    let cycles = 4.0;
    let m = b.next_movement();
    let wave = b.push(
        cycles / freq,
        Vec::new(),
        Some(Turn {
            axis: Vector3::x_axis(),
            angle: unif(&mut r, 35.0, 45.0) * DEG,
            fun: Fun::Wave { freq_hz: freq },
        }),
        Labels { moving: true, movement: Some(m), ..none },
    );
    b.hold(8.0, none);

    let base = [1.2, 1.4, 1.3, 1.1];
    let mut task_meta = Vec::new();
    for k in 1..=tasks {
        let frame = b.start_task(k);
        let to_lab_v = |v: Vector3<f64>| frame.rot() * v;
        let lab_q = |q: UnitQuaternion<f64>| frame.rot() * q;
        let grasp_roll = unif(&mut r, 65.0, 85.0) * DEG;
        let q_grasp = rz(unif(&mut r, -12.0, 4.0) * DEG) * ry(unif(&mut r, -6.0, 4.0) * DEG) * rx(grasp_roll);
        let q_mouth = rz(unif(&mut r, 35.0, 55.0) * DEG)
            * ry(-unif(&mut r, 50.0, 70.0) * DEG)
            * rx(grasp_roll + unif(&mut r, 20.0, 35.0) * DEG);
        let q_grasp2 = q_grasp * rz(gauss(&mut r) * 2.0 * DEG) * rx(gauss(&mut r) * 3.0 * DEG);
        let q_rest2 = rz(unif(&mut r, -3.0, 3.0) * DEG)
            * ry(unif(&mut r, -3.0, 3.0) * DEG)
            * rx(unif(&mut r, -5.0, 5.0) * DEG);
        let bottle = Vector3::new(subj.h1, 0.0, 0.0) + jitter(&mut r, 0.01, 0.005);
        let mouth = Vector3::new(0.0, subj.h2, subj.h3) + jitter(&mut r, 0.01, 0.01);
        let bottle2 = bottle + jitter(&mut r, 0.008, 0.003);
        let home = jitter(&mut r, 0.01, 0.003);
        let targets = [(bottle, q_grasp), (mouth, q_mouth), (bottle2, q_grasp2), (home, q_rest2)];
        let bumps = [
            Vector3::new(0.0, unif(&mut r, -0.02, 0.01), unif(&mut r, 0.03, 0.06)),
            Vector3::new(unif(&mut r, -0.05, -0.01), unif(&mut r, 0.0, 0.03), unif(&mut r, 0.0, 0.03)),
            Vector3::new(unif(&mut r, 0.0, 0.04), unif(&mut r, -0.02, 0.01), unif(&mut r, 0.01, 0.04)),
            Vector3::new(0.0, unif(&mut r, -0.01, 0.01), unif(&mut r, 0.02, 0.04)),
        ];
        // An extra sub-movement in one of the three static parts of some tasks.
        let extra_slot = if r.random::<f64>() < 0.15 { Some(r.random_range(0..3usize)) } else { None };
        let mut phases = Vec::new();
        let mut extras = Vec::new();
        let in_task = Labels { task: Some(k), phase: Some(0), moving: false, movement: None, pose: None };
        for (p, ((target, q_t), bump)) in targets.iter().zip(bumps.iter()).enumerate() {
            let dur = base[p] * subj.slowness * unif(&mut r, 0.85, 1.15);
            let m = b.next_movement();
            let span = b.move_to(
                dur,
                frame.to_lab(target),
                lab_q(*q_t),
                to_lab_v(*bump),
                Labels {
                    task: Some(k),
                    phase: Some(p as u8 + 1),
                    moving: true,
                    movement: Some(m),
                    pose: None,
                },
            );
            phases.push(span);
            if p == 3 {
                break;
            }
            let rest = unif(&mut r, 3.5, 4.5);
            if extra_slot == Some(p) {
                let before = unif(&mut r, 0.8, 1.5);
                let dur_x = unif(&mut r, 0.5, 0.9);
                b.hold(before, in_task);
                let m = b.next_movement();
                let d = to_lab_v(random_unit(&mut r) * unif(&mut r, 0.02, 0.04));
                let axis = random_unit(&mut r);
                let span = b.excursion(
                    dur_x,
                    d,
                    axis,
                    unif(&mut r, 5.0, 12.0) * DEG,
                    Labels { moving: true, movement: Some(m), ..in_task },
                );
                extras.push(span);
                b.hold((rest - before - dur_x).max(1.0), in_task);
            } else {
                static_part(&mut b, &mut r, rest, subj.creep, in_task);
            }
        }
        task_meta.push(json!({
            "task": k,
            "phases": phases,
            "extra": extras,
            "frame": {"origin": [frame.origin[0], frame.origin[1], frame.origin[2]], "yaw_rad": frame.yaw},
            "targets_task_frame": {
                "bottle": [bottle[0], bottle[1], bottle[2]],
                "mouth": [mouth[0], mouth[1], mouth[2]],
                "bottle_return": [bottle2[0], bottle2[1], bottle2[2]],
                "hand_return": [home[0], home[1], home[2]],
            },
        }));
        let rest = if k == tasks { 5.0 } else { unif(&mut r, 8.0, 12.0) };
        b.hold(rest, none);
    }
    let meta = json!({
        "anthropometrics": {"h1": subj.h1, "h2": subj.h2, "h3": subj.h3,
            "note": "task frame: bottle at [h1,0,0], mouth at [0,h2,h3]"},
        "creep": subj.creep,
        "slowness": subj.slowness,
        "alignment_wave": wave,
        "tasks": task_meta,
    });
    (b.tl, meta)
}
