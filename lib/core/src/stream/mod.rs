//! NDJSON stream I/O shared by every tool.
//!
//! Why not `ndjson-stream` (the crate the owner named)? Version 0.1 has no `BufRead`
//! reader, reports every error as line 1 and silently drops an unterminated last line
//! unless told not to. A blocking filter needs exact line numbers and must never lose a
//! record, so this module splits lines itself ([`crate::lines`], the newline found with
//! `memchr`) and parses them with a strict scanner, falling back to `serde_json`.
//!
//! A [`Record`] keeps the original text of every field it was read with. A tool parses
//! only the fields it needs, adds or replaces its own, and the [`Writer`] writes the
//! untouched fields back byte for byte and in their original order; new fields go at the
//! end in the order they were first set. That is the pass-through contract of
//! `docs/schema.md`, and it is also what makes an identity filter run near `cat` speed.
//!
//! One concern a file: the record model and field lookup (`record`), the fast scanner
//! (`scan`) and the serde_json parse it falls back to (`fallback`), the typed getters
//! (`get`) and setters (`set`), the [`Reader`] (`reader`) and the [`Writer`] with the
//! record's serialisation (`writer`).

mod fallback;
mod get;
mod reader;
mod record;
mod scan;
mod set;
mod writer;

pub use reader::{DEFAULT_MAX_LINE, Reader};
pub use record::Record;
pub use writer::Writer;

/// The records of `s` as a [`Reader`] named `in` reads them (the tests' input).
#[cfg(test)]
fn read(s: &str) -> crate::error::Result<Vec<Record>> {
    Reader::new(s.as_bytes(), "in").read_all()
}
