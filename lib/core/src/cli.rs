//! The shared `main` of every tool: run the tool's library function, print errors in the
//! one documented shape, map them to exit statuses, and end quietly on a closed pipe.
//! Flag parsing stays in each tool's `main.rs` (clap); this module has no clap.

use std::fs::File;
use std::io::{BufRead, BufReader, BufWriter, Write};
use std::path::Path;
use std::process::ExitCode;

use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::error::{Error, Kind, Result};
use crate::stream::{Reader, Writer};

pub use crate::lines::{LineMap, Lines};
pub use crate::temp::TempFile;

/// Name error messages use for standard input.
pub const STDIN: &str = "<stdin>";
/// Name error messages use for standard output.
pub const STDOUT: &str = "<stdout>";

/// Run a tool body and turn its result into an exit status.
///
/// `tool: <input>:<line>: <what>` on stderr and status 1 for bad data, 2 for bad usage;
/// status 0 and no message when stdout was closed by the reader. A panic (a bug, never
/// expected on any input) is reported in the same shape with status 101.
pub fn run(tool: &'static str, body: impl FnOnce() -> Result<()>) -> ExitCode {
    std::panic::set_hook(Box::new(move |info| {
        let msg = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_default();
        let loc = info.location().map(|l| format!(" at {}:{}", l.file(), l.line())).unwrap_or_default();
        eprintln!("{tool}: internal error (a bug, please report it): {msg}{loc}");
    }));
    crate::progress::start(tool);
    let result = body();
    crate::progress::clear();
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.kind == Kind::BrokenPipe => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{tool}: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}

/// Display name of an input path (`-` or none is standard input).
pub fn input_name(path: Option<&Path>) -> String {
    match path {
        None => STDIN.to_owned(),
        Some(p) if p.as_os_str() == "-" => STDIN.to_owned(),
        Some(p) => p.display().to_string(),
    }
}

/// Open an input for buffered reading; `None` or `-` is standard input.
pub fn open_input(path: Option<&Path>) -> Result<(String, Box<dyn BufRead + Send>)> {
    let name = input_name(path);
    match path {
        Some(p) if p.as_os_str() != "-" => {
            let f = File::open(p).map_err(|e| Error::io(name.clone(), &e))?;
            Ok((name, Box::new(BufReader::with_capacity(1 << 16, f))))
        }
        _ => Ok((name, Box::new(BufReader::with_capacity(1 << 16, std::io::stdin())))),
    }
}

/// A record reader on a path or standard input.
pub fn reader(path: Option<&Path>) -> Result<Reader<Box<dyn BufRead + Send>>> {
    let (name, r) = open_input(path)?;
    Ok(Reader::new(r, name))
}

/// A record writer on standard output.
pub fn stdout_writer() -> Writer<BufWriter<std::io::StdoutLock<'static>>> {
    Writer::new(BufWriter::with_capacity(1 << 16, std::io::stdout().lock()), STDOUT)
}

/// A record writer on a file (created or truncated).
pub fn file_writer(path: &Path) -> Result<Writer<BufWriter<File>>> {
    let name = path.display().to_string();
    let f = File::create(path).map_err(|e| Error::io(name.clone(), &e))?;
    Ok(Writer::new(BufWriter::new(f), name))
}

/// Read a JSON parameter file (calibration, subject measurements, regions).
pub fn read_json<T: DeserializeOwned>(path: &Path) -> Result<T> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(name.clone(), &e))?;
    serde_json::from_str(&text).map_err(|e| {
        let msg = e.to_string();
        let msg = msg.rsplit_once(" at line ").map(|(m, _)| m.to_owned()).unwrap_or(msg);
        Error::data_at(name, e.line(), msg)
    })
}

/// Run a stream filter: `input` (`None` = stdin) through `process` to stdout, then its
/// report to `report` when one is asked for (a failed run writes no report); the report is
/// also returned to the caller.
pub fn filter<T: Serialize>(
    input: Option<&Path>,
    report: Option<&Path>,
    process: impl FnOnce(
        &mut Reader<Box<dyn BufRead + Send>>,
        Writer<BufWriter<std::io::StdoutLock<'static>>>,
    ) -> Result<T>,
) -> Result<T> {
    let mut reader = reader(input)?;
    let rep = process(&mut reader, stdout_writer())?;
    if let Some(path) = report {
        write_json(path, &rep)?;
    }
    Ok(rep)
}

/// Write a JSON report, pretty-printed with a final newline; same value, same bytes.
pub fn write_json<T: Serialize + ?Sized>(path: &Path, value: &T) -> Result<()> {
    let name = path.display().to_string();
    let mut text = serde_json::to_string_pretty(value).map_err(|e| Error::data(e.to_string()))?;
    text.push('\n');
    let mut f = File::create(path).map_err(|e| Error::io(name.clone(), &e))?;
    f.write_all(text.as_bytes()).map_err(|e| Error::io(name, &e))
}

/// The path of an input that can be read a second time: a regular file (not `-`, not a
/// pipe or a process substitution).
pub fn rereadable(path: Option<&Path>) -> Option<&Path> {
    path.filter(|p| p.as_os_str() != "-" && std::fs::metadata(p).is_ok_and(|m| m.is_file()))
}
