//! Continuous-time rigid-body motion with analytic derivatives.
//!
//! A recording is a [`Timeline`]: consecutive [`Segment`]s, each a pose at its start plus
//! scalar time functions ([`Fun`]) with exact first and second derivatives. Position is
//! `p(t) = p0 + Σ cᵢ·fᵢ(t)` and orientation `q(t) = q0 ⊗ R(a, θ·g(t))` (one body-frame axis
//! `a` per segment), so the true velocity, acceleration and body angular velocity
//! `ω = a·θ·g'(t)` are exact, not differentiated numerically. That is what makes the
//! simulator's sensors consistent with its truth to rounding error.
//!
//! Movement profiles:
//! - minimum jerk, `s(τ) = 10τ³ − 15τ⁴ + 6τ⁵` (Flash & Hogan 1985, J. Neurosci. 5(7), eq. 2 with
//!   zero boundary velocity and acceleration);
//! - a curved path adds `h·4s(1−s)` (an apex offset `h` at the half-way point, zero velocity
//!   and acceleration at both ends);
//! - the alignment wave `sin²(πτ)·sin(2πf·u)`;
//! - a cart slide: constant acceleration, then a damped oscillation after the collision.

use nalgebra::{Unit, UnitQuaternion, Vector3};

/// True kinematic state at one instant. `acc` and `vel` are in the lab frame; `q` rotates
/// sensor-frame vectors into the lab frame; `omega` is the angular velocity in the sensor frame.
#[derive(Debug, Clone, Copy)]
pub struct Kin {
    pub pos: Vector3<f64>,
    pub vel: Vector3<f64>,
    pub acc: Vector3<f64>,
    pub q: UnitQuaternion<f64>,
    pub omega: Vector3<f64>,
}

/// Protocol labels of one instant (truth), shared meaning with dynamos-segment.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Labels {
    pub task: Option<u32>,
    pub phase: Option<u8>,
    pub moving: bool,
    pub movement: Option<u32>,
    pub pose: Option<&'static str>,
}

/// A scalar function of the local time `u = t − t0` in `[0, dur]`, with its derivatives.
#[derive(Debug, Clone, Copy)]
pub enum Fun {
    /// Minimum-jerk rise 0 → 1 over `dur`.
    MinJerk,
    /// `4s(1−s)` of the minimum-jerk `s`: 0 → 1 (at half time) → 0.
    Bump,
    /// `sin²(πτ)·sin(2πf·u)`: a windowed oscillation that starts and ends at rest.
    Wave { freq_hz: f64 },
    /// Cart slide along a unit direction: constant acceleration `a` for `ta` seconds, then
    /// (collision) a damped oscillation `v/ω_d·e^{−ζω_n s}·sin(ω_d s)` about the end stop,
    /// `v = a·ta`, `s = u − ta`. Value in metres.
    Slide { accel: f64, t_acc: f64, wn: f64, zeta: f64 },
}

/// Value and first two time derivatives of a [`Fun`] at `u ∈ [0, dur]`.
pub fn fun_eval(f: Fun, u: f64, dur: f64) -> (f64, f64, f64) {
    let u = u.clamp(0.0, dur);
    match f {
        Fun::MinJerk => min_jerk(u / dur, dur),
        Fun::Bump => {
            let (s, s1, s2) = min_jerk(u / dur, dur);
            (4.0 * s * (1.0 - s), 4.0 * (1.0 - 2.0 * s) * s1, 4.0 * (1.0 - 2.0 * s) * s2 - 8.0 * s1 * s1)
        }
        Fun::Wave { freq_hz } => {
            let pi = std::f64::consts::PI;
            let tau = u / dur;
            let w = 0.5 * (1.0 - (2.0 * pi * tau).cos());
            let w1 = pi * (2.0 * pi * tau).sin() / dur;
            let w2 = 2.0 * pi * pi * (2.0 * pi * tau).cos() / (dur * dur);
            let om = 2.0 * pi * freq_hz;
            let (g, g1, g2) = ((om * u).sin(), om * (om * u).cos(), -om * om * (om * u).sin());
            (w * g, w1 * g + w * g1, w2 * g + 2.0 * w1 * g1 + w * g2)
        }
        Fun::Slide { accel, t_acc, wn, zeta } => {
            if u <= t_acc {
                (0.5 * accel * u * u, accel * u, accel)
            } else {
                let v = accel * t_acc;
                let l = 0.5 * accel * t_acc * t_acc;
                let s = u - t_acc;
                let wd = wn * (1.0 - zeta * zeta).sqrt();
                let sig = zeta * wn;
                let e = (-sig * s).exp();
                let (sn, cs) = (wd * s).sin_cos();
                let x = v / wd * e * sn;
                let x1 = v * e * (cs - sig / wd * sn);
                let x2 = v * e * (-2.0 * sig * cs + (sig * sig / wd - wd) * sn);
                (l + x, x1, x2)
            }
        }
    }
}

fn min_jerk(tau: f64, dur: f64) -> (f64, f64, f64) {
    let t2 = tau * tau;
    let t3 = t2 * tau;
    (
        t3 * (10.0 - 15.0 * tau + 6.0 * t2),
        30.0 * t2 * (1.0 - 2.0 * tau + t2) / dur,
        60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2) / (dur * dur),
    )
}

/// Rotation part of a segment: about a fixed sensor-frame axis by `angle·g(u)`.
#[derive(Debug, Clone, Copy)]
pub struct Turn {
    pub axis: Unit<Vector3<f64>>,
    pub angle: f64,
    pub fun: Fun,
}

/// One piece of motion on `[t0, t0 + dur]`.
#[derive(Debug, Clone)]
pub struct Segment {
    pub t0: f64,
    pub dur: f64,
    pub p0: Vector3<f64>,
    pub q0: UnitQuaternion<f64>,
    pub terms: Vec<(Vector3<f64>, Fun)>,
    pub turn: Option<Turn>,
    pub labels: Labels,
    /// Absolute time after which the segment's motion goes on unlabelled (static labels):
    /// a slide's ring-down after it has decayed below detection. `INFINITY` = whole segment.
    pub labels_until: f64,
}

impl Segment {
    pub fn t1(&self) -> f64 {
        self.t0 + self.dur
    }

    /// State at absolute time `t` (clamped into the segment).
    pub fn eval(&self, t: f64) -> Kin {
        let u = (t - self.t0).clamp(0.0, self.dur);
        let (mut pos, mut vel, mut acc) = (self.p0, Vector3::zeros(), Vector3::zeros());
        for (c, f) in &self.terms {
            let (v, d1, d2) = fun_eval(*f, u, self.dur);
            pos += c * v;
            vel += c * d1;
            acc += c * d2;
        }
        let (q, omega) = match &self.turn {
            Some(turn) => {
                let (g, g1, _) = fun_eval(turn.fun, u, self.dur);
                let r = UnitQuaternion::from_axis_angle(&turn.axis, turn.angle * g);
                (self.q0 * r, turn.axis.into_inner() * (turn.angle * g1))
            }
            None => (self.q0, Vector3::zeros()),
        };
        Kin { pos, vel, acc, q, omega }
    }
}

/// The frame of one task (contract of BRIEF/schema): origin at the position at the task's
/// start, z up, x the horizontal direction of the sensor's x axis at the start.
#[derive(Debug, Clone, Copy)]
pub struct TaskFrame {
    pub task: u32,
    pub origin: Vector3<f64>,
    /// Heading of the task x axis in the lab (rad, about lab z from lab x).
    pub yaw: f64,
}

impl TaskFrame {
    /// Lab-frame point → task frame.
    pub fn to_task(&self, p: &Vector3<f64>) -> Vector3<f64> {
        let d = p - self.origin;
        let (s, c) = self.yaw.sin_cos();
        Vector3::new(c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2])
    }
    /// Task-frame point → lab frame.
    pub fn to_lab(&self, p: &Vector3<f64>) -> Vector3<f64> {
        let (s, c) = self.yaw.sin_cos();
        self.origin + Vector3::new(c * p[0] - s * p[1], s * p[0] + c * p[1], p[2])
    }
    /// Rotation task → lab.
    pub fn rot(&self) -> UnitQuaternion<f64> {
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), self.yaw)
    }
}

/// Horizontal heading of the sensor x axis (rad).
pub fn heading(q: &UnitQuaternion<f64>) -> f64 {
    let x = q * Vector3::x();
    x[1].atan2(x[0])
}

/// A whole recording's motion, on the mocap clock, starting at `t = 0`.
#[derive(Debug, Clone, Default)]
pub struct Timeline {
    pub segs: Vec<Segment>,
    pub frames: Vec<TaskFrame>,
}

impl Timeline {
    pub fn end(&self) -> f64 {
        self.segs.last().map(|s| s.t1()).unwrap_or(0.0)
    }

    fn index(&self, t: f64) -> usize {
        // First segment whose end is >= t.
        let i = self.segs.partition_point(|s| s.t1() < t);
        i.min(self.segs.len().saturating_sub(1))
    }

    /// State at time `t`; before the start and after the end the body rests in its first /
    /// last pose (the builder starts and ends every timeline with a hold).
    pub fn eval(&self, t: f64) -> Option<Kin> {
        let seg = self.segs.get(self.index(t))?;
        let mut k = seg.eval(t);
        if t < seg.t0 || t > seg.t1() {
            k.vel = Vector3::zeros();
            k.acc = Vector3::zeros();
            k.omega = Vector3::zeros();
        }
        Some(k)
    }

    /// Truth labels at time `t` (none outside the timeline).
    pub fn labels(&self, t: f64) -> Labels {
        if t < 0.0 || t > self.end() {
            return Labels::default();
        }
        match self.segs.get(self.index(t)) {
            Some(s) if t > s.labels_until => Labels::default(),
            Some(s) => s.labels,
            None => Labels::default(),
        }
    }

    pub fn frame(&self, task: u32) -> Option<&TaskFrame> {
        self.frames.iter().find(|f| f.task == task)
    }
}

/// Builds a timeline piece by piece from the current pose.
#[derive(Debug, Clone)]
pub struct Builder {
    pub t: f64,
    pub p: Vector3<f64>,
    pub q: UnitQuaternion<f64>,
    pub tl: Timeline,
    movements: u32,
}

impl Builder {
    pub fn new(p: Vector3<f64>, q: UnitQuaternion<f64>) -> Self {
        Builder { t: 0.0, p, q, tl: Timeline::default(), movements: 0 }
    }

    /// Next movement number (1-based) for a new dynamic segment.
    pub fn next_movement(&mut self) -> u32 {
        self.movements += 1;
        self.movements
    }

    /// Start a task at the current pose: records its task frame.
    pub fn start_task(&mut self, task: u32) -> TaskFrame {
        let f = TaskFrame { task, origin: self.p, yaw: heading(&self.q) };
        self.tl.frames.push(f);
        f
    }

    /// Append a segment; returns its `[t0, t1]` and advances the current pose.
    pub fn push(
        &mut self,
        dur: f64,
        terms: Vec<(Vector3<f64>, Fun)>,
        turn: Option<Turn>,
        labels: Labels,
    ) -> [f64; 2] {
        let seg = Segment {
            t0: self.t,
            dur: dur.max(1e-6),
            p0: self.p,
            q0: self.q,
            terms,
            turn,
            labels,
            labels_until: f64::INFINITY,
        };
        let end = seg.eval(seg.t1());
        let span = [seg.t0, seg.t1()];
        self.t = seg.t1();
        self.p = end.pos;
        self.q = end.q;
        self.tl.segs.push(seg);
        span
    }

    /// Like [`Builder::push`], but the labels end `labelled` seconds into the segment; the
    /// rest of its motion carries static labels.
    pub fn push_labelled(
        &mut self,
        dur: f64,
        labelled: f64,
        terms: Vec<(Vector3<f64>, Fun)>,
        labels: Labels,
    ) -> [f64; 2] {
        let span = self.push(dur, terms, None, labels);
        if let Some(seg) = self.tl.segs.last_mut() {
            seg.labels_until = span[0] + labelled.min(dur);
        }
        span
    }

    /// Rest for `dur` seconds.
    pub fn hold(&mut self, dur: f64, labels: Labels) -> [f64; 2] {
        self.push(dur, Vec::new(), None, Labels { moving: false, movement: None, ..labels })
    }

    /// Minimum-jerk move to `p1`, `q1` along a path bent by `bump` (apex offset, m), the
    /// orientation following the geodesic from the current one.
    pub fn move_to(
        &mut self,
        dur: f64,
        p1: Vector3<f64>,
        q1: UnitQuaternion<f64>,
        bump: Vector3<f64>,
        labels: Labels,
    ) -> [f64; 2] {
        let mut terms = vec![(p1 - self.p, Fun::MinJerk)];
        if bump.norm() > 0.0 {
            terms.push((bump, Fun::Bump));
        }
        let turn = geodesic(&self.q, &q1, Fun::MinJerk);
        self.push(dur, terms, turn, labels)
    }

    /// Out-and-back excursion (an extra sub-movement or creep that returns): displacement
    /// `d` and rotation `angle` about body `axis` at half time, back at the end.
    pub fn excursion(
        &mut self,
        dur: f64,
        d: Vector3<f64>,
        axis: Vector3<f64>,
        angle: f64,
        labels: Labels,
    ) -> [f64; 2] {
        let turn = Unit::try_new(axis, 1e-12).map(|axis| Turn { axis, angle, fun: Fun::Bump });
        self.push(dur, vec![(d, Fun::Bump)], turn, labels)
    }
}

/// The body-frame rotation from `q0` to `q1` as a [`Turn`] (None when equal).
pub fn geodesic(q0: &UnitQuaternion<f64>, q1: &UnitQuaternion<f64>, fun: Fun) -> Option<Turn> {
    let rel = q0.inverse() * q1;
    rel.axis_angle().map(|(axis, angle)| Turn { axis, angle, fun })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Central differences of each profile's value and first derivative against the
    /// analytic derivatives (step 1e-5 s: truncation ~1e-10 · f''', rounding ~1e-11 / 1e-5).
    #[test]
    fn analytic_derivatives_match_finite_differences() {
        let funs = [
            (Fun::MinJerk, 1.3),
            (Fun::Bump, 0.9),
            (Fun::Wave { freq_hz: 1.4 }, 3.0),
            (Fun::Slide { accel: 2.1, t_acc: 0.37, wn: 90.0, zeta: 0.15 }, 1.5),
        ];
        let h = 1e-5;
        for (f, dur) in funs {
            for i in 1..200 {
                let u = dur * i as f64 / 200.0;
                if let Fun::Slide { t_acc, .. } = f
                    && (u - t_acc).abs() < 2.0 * h
                {
                    continue;
                }
                let (_, d1, d2) = fun_eval(f, u, dur);
                let (a, a1, _) = fun_eval(f, u - h, dur);
                let (b, b1, _) = fun_eval(f, u + h, dur);
                let fd1 = (b - a) / (2.0 * h);
                let fd2 = (b1 - a1) / (2.0 * h);
                let scale = 1.0 + d2.abs();
                assert!((fd1 - d1).abs() < 1e-6 * scale, "{f:?} u={u}: d1 {d1} vs {fd1}");
                assert!(
                    (fd2 - d2).abs() < 1e-5 * (1.0 + d2.abs() * 1e-2 + 100.0),
                    "{f:?} u={u}: d2 {d2} vs {fd2}"
                );
            }
        }
    }

    #[test]
    fn min_jerk_boundaries() {
        let (s0, v0, a0) = fun_eval(Fun::MinJerk, 0.0, 2.0);
        let (s1, v1, a1) = fun_eval(Fun::MinJerk, 2.0, 2.0);
        assert_eq!((s0, v0, a0), (0.0, 0.0, 0.0));
        assert!((s1 - 1.0).abs() < 1e-15 && v1.abs() < 1e-15 && a1.abs() < 1e-14);
        // Peak velocity of a minimum-jerk move is 1.875·D/T (Flash & Hogan 1985).
        let (_, vm, _) = fun_eval(Fun::MinJerk, 1.0, 2.0);
        assert!((vm - 1.875 / 2.0).abs() < 1e-15);
        let (b, _, _) = fun_eval(Fun::Bump, 1.0, 2.0);
        assert!((b - 1.0).abs() < 1e-15);
    }

    #[test]
    fn task_frame_round_trip() {
        let f = TaskFrame { task: 1, origin: Vector3::new(0.1, 0.2, 0.8), yaw: 0.7 };
        let p = Vector3::new(0.3, -0.4, 1.0);
        assert!((f.to_lab(&f.to_task(&p)) - p).norm() < 1e-15);
        let x_lab = f.rot() * Vector3::x();
        assert!((f.to_task(&(f.origin + x_lab)) - Vector3::x()).norm() < 1e-15);
    }
}
