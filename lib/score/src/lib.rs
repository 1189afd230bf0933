//! `score`: errors of estimated trajectories against a reference, their aggregation over
//! tasks, subjects and trials, the tables of the thesis (Table 2.1, Table 3.1), the
//! statistics the study used, and the figures. `docs/score.md` describes the tool.

pub mod aggregate;
pub mod errors;
pub mod imu_check;
pub mod outcomes;
pub mod residual;
pub mod segments;
pub mod slides;
pub mod stats;
pub mod table;
pub mod tool;

#[cfg(test)]
mod tests;
