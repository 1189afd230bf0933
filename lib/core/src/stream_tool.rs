//! Bodies of the `imutraj-stream` subcommands: the shared reader and writer with nothing
//! in between, the speed any tool's I/O can reach.

use std::path::Path;

use crate::cli;
use crate::error::Result;

/// Identity filter: parse and validate every record, write it back.
pub fn cat(input: Option<&Path>) -> Result<()> {
    let mut r = cli::reader(input)?;
    let mut w = cli::stdout_writer();
    while let Some(rec) = r.next_record()? {
        w.write(&rec)?;
        r.recycle(rec);
    }
    w.flush()
}

/// Print `{"records":N,"t_first":…,"t_last":…}`.
pub fn count(input: Option<&Path>) -> Result<()> {
    let mut r = cli::reader(input)?;
    let (mut n, mut first, mut last) = (0usize, None, None);
    while let Some(rec) = r.next_record()? {
        let t = rec.f64("t").ok();
        first = first.or(t);
        last = t;
        n += 1;
    }
    let mut w = cli::stdout_writer();
    w.write_value(&serde_json::json!({"records": n, "t_first": first, "t_last": last}))?;
    w.flush()
}
