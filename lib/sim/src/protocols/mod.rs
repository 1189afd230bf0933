//! The three protocols of the study: each builds a [`Timeline`](super::motion::Timeline)
//! and the protocol's meta.json keys from a seed.

pub mod bench;
pub mod calib;
pub mod r2g;
