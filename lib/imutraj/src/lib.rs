//! imutraj: single-IMU trajectory reconstruction of upper-limb functional tasks, validated
//! against optical motion capture.
//!
//! This crate only re-exports the layered crates below it, for code that wants the whole
//! library under one name (the fuzz targets, the cross-crate parser tests). The tools depend
//! on the stage crates they use, so an edit to one stage rebuilds only the tools that link it;
//! `docs/architecture.md` draws the graph. Streams are NDJSON (one sample per line, SI units,
//! `docs/schema.md`).

pub use imutraj_core::{cli, error, number, schema, spill, stream};
pub use imutraj_math::{filter, median, rot};

pub use imutraj_align as align;
pub use imutraj_calib as calib;
pub use imutraj_import as import;
pub use imutraj_orient as orient;
pub use imutraj_plot as plot;
pub use imutraj_score as score;
pub use imutraj_segment as segment;
pub use imutraj_sim as sim;
pub use imutraj_trajopt as trajopt;
pub use imutraj_zupt as zupt;

pub use imutraj_core::error::{Error, Result};
pub use imutraj_core::stream::{Reader, Record, Writer};
