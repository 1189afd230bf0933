//! `vicon-align`: bring a calibrated IMU stream onto the mocap clock and attach the
//! mocap reference pose (`ref_pos`, `ref_q`) and rate (`ref_gyr`) to every mocap frame.
//!
//! Steps (docs/vicon-align.md has the equations and decisions):
//! 1. mocap: markers → short gaps filled ([`gaps`]) → zero-phase Butterworth
//!    ([`imutraj_math::filter::Lowpass`]) → cluster frame per frame ([`cluster`]); or a rigid-body
//!    pose (`ref_q`, `ref_pos`) used as it is.
//! 2. angular velocity from consecutive frames ([`angvel`], Chardonnens et al. 2012).
//! 3. IMU clock gaps (dropped packets) found ([`imutraj_math::gap::GapRule`]).
//! 4. delay and drift from the cross-correlation of the angular-rate norms ([`drift`],
//!    [`xcorr`]).
//! 5. the IMU resampled (linear, [`resample`]) at every mocap frame inside the overlap.
//!
//! Memory (docs/vicon-align.md, "Memory"): bounded, whatever the recording's length. The
//! IMU is read twice (the file again, or a verbatim copy of stdin); per-sample `[t, gyr]`
//! and every per-frame mocap array live in temporary binary files ([`imutraj_core::spill`]); the
//! marker gap filling and the zero-phase filter stream over them ([`gaps::GapFiller`],
//! [`runs`]) with the same bits as the whole-array code; the clock search reads only
//! its windows; pass 2 holds two IMU records.
//!
//! The tool body is [`tool::run`] ([`Options`] in, [`Report`] out); its steps are the
//! functions of [`tool`] and `pass2`; the IMU's two passes are [`imutraj_core::twopass`].

// `!(x > 0.0)` is deliberate throughout: a NaN must fail every such check.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod angvel;
pub mod cluster;
pub mod drift;
pub mod gaps;
mod markers;
pub mod mocap;
mod ondisk;
pub mod options;
pub mod pairing;
mod pass2;
pub mod report;
pub mod resample;
pub mod runs;
pub mod tool;
pub mod xcorr;

pub(crate) use markers::parse_markers;
pub use options::Options;
pub(crate) use options::marker_names;
pub use report::{ClockGap, Dropped, FilterReport, MarkerReport, Report};
pub use tool::{align, align_with, run};

#[cfg(test)]
pub(crate) mod testgen;

#[cfg(test)]
mod tests;
