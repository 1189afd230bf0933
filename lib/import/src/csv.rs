//! Streaming reader of comma-separated text for the CSV importers: one line at a time
//! through one buffer (memory bounded by the longest line), exact 1-based line numbers,
//! a UTF-8 byte-order mark on the first line dropped, CRLF accepted, lines longer than
//! [`MAX_LINE`] refused instead of growing without bound.
//!
//! [`Lines::terminated`] says whether the last line read ended with a newline. The data
//! readers refuse an unterminated data row: a file cut inside its last number (`12.34`
//! cut to `12.3`) still parses, so the missing line end is the only sign that the row is
//! not whole. Every real export (Vicon Nexus, gaitmap, imucal) ends its rows with a newline.
//!
//! Fields are split on commas (or another delimiter, [`split_on`]); a field in double quotes may contain commas and doubled
//! quotes (RFC 4180), which is all that pandas, MATLAB and Vicon Nexus write. Quoted
//! fields spanning lines are not supported (no numeric export writes them).

use std::io::BufRead;

use imutraj_core::error::{Error, Result};
use imutraj_core::lines;

/// Longest accepted line (bytes).
pub const MAX_LINE: usize = 16 << 20;

/// Reads lines of a text file with their numbers.
pub struct Lines<R> {
    src: R,
    name: String,
    line_no: usize,
    buf: Vec<u8>,
    text: String,
    max_line: usize,
    pending: bool,
    terminated: bool,
}

impl<R: BufRead> Lines<R> {
    pub fn new(src: R, name: impl Into<String>) -> Self {
        Lines {
            src,
            name: name.into(),
            line_no: 0,
            buf: Vec::with_capacity(4096),
            text: String::new(),
            max_line: MAX_LINE,
            pending: false,
            terminated: true,
        }
    }

    /// Longest accepted line in bytes (tests use small limits).
    pub fn max_line(mut self, n: usize) -> Self {
        self.max_line = n;
        self
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    /// 1-based number of the last line read.
    pub fn line_no(&self) -> usize {
        self.line_no
    }

    /// Whether the last line read ended with a newline (`false` only for a last line cut
    /// short, or a file whose writer left the newline off).
    pub fn terminated(&self) -> bool {
        self.terminated
    }

    /// An error at the current line.
    pub fn err(&self, msg: impl Into<String>) -> Error {
        Error::data_at(self.name.clone(), self.line_no, msg)
    }

    /// Keep the current line to be returned again by the next call of [`Lines::next_line`].
    pub fn push_back(&mut self) {
        self.pending = true;
    }

    /// The next line without its line end, `None` at end of input.
    pub fn next_line(&mut self) -> Result<Option<&str>> {
        if self.pending {
            self.pending = false;
            return Ok(Some(&self.text));
        }
        self.buf.clear();
        // The stream reader's splitter, so CSV and NDJSON lines end at the same bytes.
        let limit = self.max_line + 1;
        let n = lines::read_line(&mut self.src, &mut self.buf, limit)
            .map_err(|e| Error::io(self.name.clone(), &e))?;
        if n == 0 {
            return Ok(None);
        }
        self.line_no += 1;
        self.terminated = self.buf.last() == Some(&b'\n');
        if self.terminated {
            self.buf.pop();
        } else if n == limit {
            return Err(self.err(format!("line longer than {} bytes", self.max_line)));
        }
        if self.buf.last() == Some(&b'\r') {
            self.buf.pop();
        }
        let mut start = 0;
        if self.line_no == 1 && self.buf.starts_with(&[0xEF, 0xBB, 0xBF]) {
            start = 3;
        }
        match std::str::from_utf8(&self.buf[start..]) {
            Ok(s) => {
                self.text.clear();
                self.text.push_str(s);
                Ok(Some(&self.text))
            }
            Err(e) => Err(self.err(format!("not UTF-8 text (byte {})", e.valid_up_to() + start + 1))),
        }
    }
}

/// Split one CSV line into `out` (cleared first). Unquoted fields are trimmed of blanks.
pub fn split<'a>(line: &'a str, out: &mut Vec<std::borrow::Cow<'a, str>>) {
    split_on(line, ',', out)
}

/// [`split`] on another delimiter (`;` or tab, as European-locale and vendor exports write).
pub fn split_on<'a>(line: &'a str, delim: char, out: &mut Vec<std::borrow::Cow<'a, str>>) {
    use std::borrow::Cow;
    out.clear();
    if !line.contains('"') {
        out.extend(line.split(delim).map(|f| Cow::Borrowed(f.trim())));
        return;
    }
    let mut field = String::new();
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', false) if field.trim().is_empty() => {
                field.clear();
                quoted = true;
            }
            ('"', true) => {
                if chars.peek() == Some(&'"') {
                    chars.next();
                    field.push('"');
                } else {
                    quoted = false;
                }
            }
            (c, false) if c == delim => {
                out.push(Cow::Owned(field.trim().to_string()));
                field.clear();
            }
            (c, _) => field.push(c),
        }
    }
    out.push(Cow::Owned(if quoted { field } else { field.trim().to_string() }));
}

/// Parse a number cell; empty cells are `None`. `NaN` (any case) is `Some(NaN)`.
pub fn number(cell: &str) -> std::result::Result<Option<f64>, String> {
    let c = cell.trim();
    if c.is_empty() {
        return Ok(None);
    }
    c.parse::<f64>().map(Some).map_err(|_| format!("`{}` is not a number", short(c)))
}

/// A cell quoted in an error message, cut to 40 characters.
pub fn short(s: &str) -> String {
    let mut out: String = s.chars().take(40).collect();
    if s.chars().count() > 40 {
        out.push('…');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lines(text: &[u8]) -> Vec<String> {
        let mut l = Lines::new(text, "x.csv");
        let mut v = Vec::new();
        while let Some(s) = l.next_line().unwrap() {
            v.push(s.to_string());
        }
        v
    }

    #[test]
    fn bom_crlf_and_last_line() {
        assert_eq!(lines(b"\xEF\xBB\xBFTrajectories\r\n100\r\nlast"), ["Trajectories", "100", "last"]);
        assert_eq!(lines(b"a\n\nb\n"), ["a", "", "b"]);
    }

    #[test]
    fn terminated_says_whether_the_line_ended() {
        let mut l = Lines::new(&b"a\r\nb"[..], "x.csv");
        assert_eq!(l.next_line().unwrap(), Some("a"));
        assert!(l.terminated());
        assert_eq!(l.next_line().unwrap(), Some("b"));
        assert!(!l.terminated());
        l.push_back();
        assert_eq!(l.next_line().unwrap(), Some("b"));
        assert!(!l.terminated());
    }

    #[test]
    fn long_line_is_an_error() {
        let mut l = Lines::new(&b"short\n0123456789abc\n"[..], "x.csv").max_line(8);
        assert_eq!(l.next_line().unwrap(), Some("short"));
        assert_eq!(l.next_line().unwrap_err().to_string(), "x.csv:2: line longer than 8 bytes");
    }

    #[test]
    fn not_utf8() {
        let mut l = Lines::new(&b"ok\n\xff\n"[..], "x.csv");
        l.next_line().unwrap();
        assert_eq!(l.next_line().unwrap_err().to_string(), "x.csv:2: not UTF-8 text (byte 1)");
    }

    #[test]
    fn split_quotes() {
        let mut v = Vec::new();
        split("a, b ,,\"c,d\",\"e\"\"f\"", &mut v);
        assert_eq!(v, ["a", "b", "", "c,d", "e\"f"]);
        split("", &mut v);
        assert_eq!(v, [""]);
        split_on("1,5;\"a;b\";", ';', &mut v);
        assert_eq!(v, ["1,5", "a;b", ""]);
        split_on(" 1\t2 \t", '\t', &mut v);
        assert_eq!(v, ["1", "2", ""]);
    }

    #[test]
    fn numbers() {
        assert_eq!(number(" 1.5 ").unwrap(), Some(1.5));
        assert_eq!(number("").unwrap(), None);
        assert!(number("NaN").unwrap().unwrap().is_nan());
        assert_eq!(number("1,2").unwrap_err(), "`1,2` is not a number");
    }
}
