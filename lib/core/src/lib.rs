//! imutraj-core: the I/O layer under every stage of the pipeline.
//!
//! A stream is NDJSON, one sample per line, SI units (`docs/schema.md`). This crate owns the
//! record model and its reader and writer (`stream`), the number formatting and parsing they
//! share (`number`), the field names and constants of the schema (`schema`), the error type
//! with its `input:line` shape and exit statuses (`error`), the line splitter under the
//! reader and second passes (`lines`), temporary files (`temp`), an input read twice in
//! bounded memory (`twopass`), spill files of numbers (`spill`), Markdown tables (`table`), the time-gap rule (`gap`),
//! the shared `main` of every tool (`cli`), the driver of tools that work a task at a time
//! (`taskgroup`) and the `imutraj-stream` subcommands (`stream_tool`). It knows no
//! algorithm: the stage crates depend on it, never the other way round. Inside it the
//! modules depend one way: error ← number ← lines, temp ← stream, twopass ← spill ← cli ←
//! taskgroup, stream_tool.

pub mod cli;
pub mod error;
pub mod gap;
pub mod lines;
pub mod number;
pub mod progress;
pub mod schema;
pub mod spill;
pub mod stream;
pub mod stream_tool;
pub mod strict_json;
pub mod table;
pub mod taskgroup;
pub mod temp;
pub mod twopass;

pub use error::{Error, Result};
pub use stream::{Reader, Record, Writer};
