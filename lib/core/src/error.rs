//! One error type for every tool, so every message has the same shape:
//! `tool: <input>:<line>: <what is wrong>` and the exit status says whose fault it was
//! (1 bad data, 2 bad usage). A closed downstream pipe is not an error for a filter.

use std::fmt;

/// Whose fault an error is; decides the exit status.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// The input data is wrong (exit status 1).
    Data,
    /// The command line or a parameter is wrong (exit status 2).
    Usage,
    /// Reading or writing failed for another reason (exit status 1).
    Io,
    /// The reader of our stdout went away (`| head`): end quietly with status 0.
    BrokenPipe,
}

/// An error located, when possible, at an input and a 1-based line.
#[derive(Debug, Clone, PartialEq)]
pub struct Error {
    pub kind: Kind,
    /// The input the error is about (a file name, `<stdin>`), when there is one.
    pub input: Option<String>,
    /// 1-based line (record) number inside `input`, when there is one.
    pub line: Option<usize>,
    pub msg: String,
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// Bad data at `input:line`.
    pub fn data_at(input: impl Into<String>, line: usize, msg: impl Into<String>) -> Self {
        Error { kind: Kind::Data, input: Some(input.into()), line: Some(line), msg: msg.into() }
    }
    /// Bad data in a whole input (a file, a report) with no single line to blame.
    pub fn data_in(input: impl Into<String>, msg: impl Into<String>) -> Self {
        Error { kind: Kind::Data, input: Some(input.into()), line: None, msg: msg.into() }
    }
    /// Bad data with no input to name (e.g. an inconsistency found after reading).
    pub fn data(msg: impl Into<String>) -> Self {
        Error { kind: Kind::Data, input: None, line: None, msg: msg.into() }
    }
    /// Bad usage: a flag or parameter is wrong.
    pub fn usage(msg: impl Into<String>) -> Self {
        Error { kind: Kind::Usage, input: None, line: None, msg: msg.into() }
    }
    /// An I/O failure on `input` (a path or `<stdin>`/`<stdout>`).
    pub fn io(input: impl Into<String>, err: &std::io::Error) -> Self {
        if err.kind() == std::io::ErrorKind::BrokenPipe {
            return Error { kind: Kind::BrokenPipe, input: None, line: None, msg: String::new() };
        }
        Error { kind: Kind::Io, input: Some(input.into()), line: None, msg: err.to_string() }
    }
    /// Attach an input name to an error that has none yet.
    pub fn in_input(mut self, input: impl Into<String>) -> Self {
        if self.input.is_none() {
            self.input = Some(input.into());
        }
        self
    }
    /// Attach a line number to an error that has none yet.
    pub fn at_line(mut self, line: usize) -> Self {
        if self.line.is_none() {
            self.line = Some(line);
        }
        self
    }
    /// Exit status of a tool that stops on this error.
    pub fn exit_code(&self) -> u8 {
        match self.kind {
            Kind::Data | Kind::Io => 1,
            Kind::Usage => 2,
            Kind::BrokenPipe => 0,
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(input) = &self.input {
            write!(f, "{input}:")?;
            if let Some(line) = self.line {
                write!(f, "{line}:")?;
            }
            f.write_str(" ")?;
        } else if let Some(line) = self.line {
            write!(f, "line {line}: ")?;
        }
        f.write_str(&self.msg)
    }
}

impl std::error::Error for Error {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn display_has_the_documented_shape() {
        assert_eq!(
            Error::data_at("a.ndjson", 3, "missing field `t`").to_string(),
            "a.ndjson:3: missing field `t`"
        );
        assert_eq!(Error::data_in("cal.json", "singular K_a").to_string(), "cal.json: singular K_a");
        assert_eq!(Error::usage("--window must be > 0").to_string(), "--window must be > 0");
        assert_eq!(Error::data("no samples").at_line(7).to_string(), "line 7: no samples");
    }

    #[test]
    fn exit_codes() {
        assert_eq!(Error::data("x").exit_code(), 1);
        assert_eq!(Error::usage("x").exit_code(), 2);
        let pipe = std::io::Error::from(std::io::ErrorKind::BrokenPipe);
        assert_eq!(Error::io("<stdout>", &pipe).exit_code(), 0);
        let other = std::io::Error::from(std::io::ErrorKind::NotFound);
        assert_eq!(Error::io("x.json", &other).exit_code(), 1);
    }
}
