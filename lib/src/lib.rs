//! imutraj: single-IMU trajectory reconstruction of upper-limb functional tasks, validated
//! against optical motion capture.
//!
//! Every algorithm lives here; the binaries in `tools/` only parse flags and call into
//! these modules. Streams are NDJSON (one sample per line, SI units, `docs/schema.md`).

pub mod cli;
pub mod error;
pub mod filter;
pub mod median;
pub mod number;
pub mod rot;
pub mod schema;
pub mod spill;
pub mod stream;

pub mod align;
pub mod calib;
pub mod import;
pub mod orient;
pub mod score;
pub mod segment;
pub mod sim;
pub mod trajopt;
pub mod zupt;

pub use error::{Error, Result};
pub use stream::{Reader, Record, Writer};
