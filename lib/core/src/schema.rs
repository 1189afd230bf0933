//! Field names of the stream schema. `docs/schema.md` is the description of each field
//! (meaning, unit, frame, which tool owns it); these constants keep the code and the
//! document in step, and a test checks that every name here appears there.

/// Time, s (strictly increasing within a stream).
pub const T: &str = "t";
/// Specific force, m/s², sensor frame (+9.81 on the up axis at rest).
pub const ACC: &str = "acc";
/// Angular velocity, rad/s, sensor frame.
pub const GYR: &str = "gyr";
/// Magnetic field, µT, sensor frame (optional).
pub const MAG: &str = "mag";
/// Subject label (integer or string), passed through for aggregation.
pub const SUBJECT: &str = "subject";
/// Trial label (integer or string), passed through for aggregation.
pub const TRIAL: &str = "trial";
/// Calibration pose label (`x+ … z-`, `rot_x … rot_z`).
pub const POSE: &str = "pose";
/// Mocap markers: `{name: [x,y,z] m | null}`.
pub const MARKERS: &str = "markers";
/// vicon-align: reference (mocap) position of the cluster origin, m, lab frame.
pub const REF_POS: &str = "ref_pos";
/// vicon-align: reference orientation sensor → lab.
pub const REF_Q: &str = "ref_q";
/// vicon-align: reference angular velocity from the mocap pose, rad/s, sensor frame.
pub const REF_GYR: &str = "ref_gyr";
/// imu-calibrate apply / vicon-align: a sample at the sensor's full-scale range.
pub const SAT: &str = "sat";
/// vicon-align: the IMU clock had a gap before this sample (dropped packets).
pub const GAP: &str = "gap";
/// dynamos-segment: the wrist is moving.
pub const MOVING: &str = "moving";
/// dynamos-segment: 1-based movement index, or null when static.
pub const MOVEMENT: &str = "movement";
/// dynamos-segment: 1-based task index, or null between tasks.
pub const TASK: &str = "task";
/// dynamos-segment: 1..=4 inside a task's dynamic phases, 0 in its static parts.
pub const PHASE: &str = "phase";
/// orient: orientation sensor → task frame.
pub const Q: &str = "q";
/// orient: acceleration in the task frame with gravity removed, m/s².
pub const ACC_FREE: &str = "acc_free";
/// orient: reference position in the task frame from the mocap pose alone, m.
pub const REF_TASK: &str = "ref_task";
/// zupt: velocity by direct double integration, m/s, task frame.
pub const VEL_DDI: &str = "vel_ddi";
/// zupt: position by direct double integration, m, task frame.
pub const POS_DDI: &str = "pos_ddi";
/// zupt: velocity with zero-velocity updates, m/s, task frame.
pub const VEL_ZUPT: &str = "vel_zupt";
/// zupt: position with zero-velocity updates, m, task frame.
pub const POS_ZUPT: &str = "pos_zupt";
/// trajopt: minimum-jerk reference trajectory from body measurements, m, task frame.
pub const POS_MJ: &str = "pos_mj";
/// trajopt: optimised trajectory, m, task frame.
pub const POS_OPT: &str = "pos_opt";
/// imu-sim truth: true sensor position, m, lab frame.
pub const TRUE_POS: &str = "true_pos";
/// imu-sim truth: true sensor velocity, m/s, lab frame.
pub const TRUE_VEL: &str = "true_vel";
/// imu-sim truth: true orientation sensor → lab.
pub const TRUE_Q: &str = "true_q";

/// imu-sim truth: true sensor position in the current task's frame, m.
pub const TRUE_TASK: &str = "true_task";

/// Every field name above, for the documentation check.
pub const ALL: &[&str] = &[
    T, ACC, GYR, MAG, SUBJECT, TRIAL, POSE, MARKERS, REF_POS, REF_Q, REF_GYR, SAT, GAP, MOVING, MOVEMENT,
    TASK, PHASE, Q, ACC_FREE, REF_TASK, VEL_DDI, POS_DDI, VEL_ZUPT, POS_ZUPT, POS_MJ, POS_OPT, TRUE_POS,
    TRUE_VEL, TRUE_Q, TRUE_TASK,
];

/// Standard gravity used by the simulator and by `--gravity model`, m/s².
pub const G: f64 = 9.81;

#[cfg(test)]
mod tests {
    #[test]
    fn every_field_is_documented() {
        let doc = include_str!("../../../docs/schema.md");
        for f in super::ALL {
            assert!(doc.contains(&format!("`{f}`")), "docs/schema.md does not describe `{f}`");
        }
    }
}
