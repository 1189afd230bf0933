//! imutraj-core: the I/O layer under every stage of the pipeline.
//!
//! A stream is NDJSON, one sample per line, SI units (`docs/schema.md`). This crate owns the
//! record model and its reader and writer (`stream`), the number formatting and parsing they
//! share (`number`), the field names and constants of the schema (`schema`), the error type
//! with its `input:line` shape and exit statuses (`error`), temporary spill files of numbers
//! (`spill`) and the shared `main` of every tool (`cli`). It knows no algorithm: the stage
//! crates depend on it, never the other way round.

pub mod cli;
pub mod error;
pub mod number;
pub mod schema;
pub mod spill;
pub mod stream;
pub mod taskgroup;

pub use error::{Error, Result};
pub use stream::{Reader, Record, Writer};
