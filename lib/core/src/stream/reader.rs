//! The [`Reader`]: one record a line, with exact line numbers, the time `t` checked to
//! increase, and the buffers of records given back reused for the next ones.

use std::io::BufRead;

use super::record::Record;
use crate::error::{Error, Result};

/// Longest line a reader accepts by default (bytes). A longer line is an error, not an
/// unbounded allocation.
pub const DEFAULT_MAX_LINE: usize = 16 << 20;

/// Reads records from a `BufRead`, one per line, with exact line numbers.
pub struct Reader<R> {
    src: R,
    name: String,
    line_no: usize,
    buf: Vec<u8>,
    max_line: usize,
    require_t: bool,
    last_t: Option<f64>,
    /// Records given back by [`Reader::recycle`].
    spare: Vec<Record>,
}

/// Most records a [`Reader`] keeps for reuse (a zupt task is about a thousand samples).
const SPARE_RECORDS: usize = 4096;

impl<R: BufRead> Reader<R> {
    /// `name` is what error messages call this input (`<stdin>` or a path).
    pub fn new(src: R, name: impl Into<String>) -> Self {
        Reader {
            src,
            name: name.into(),
            line_no: 0,
            buf: Vec::with_capacity(512),
            max_line: DEFAULT_MAX_LINE,
            require_t: true,
            last_t: None,
            spare: Vec::new(),
        }
    }

    /// Whether each record must have a finite `t` that strictly increases (default: yes).
    pub fn require_increasing_t(mut self, yes: bool) -> Self {
        self.require_t = yes;
        self
    }

    /// Longest accepted line in bytes.
    pub fn max_line(mut self, bytes: usize) -> Self {
        self.max_line = bytes;
        self
    }

    /// The input's name as used in error messages.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// 1-based number of the last line read.
    pub fn line_no(&self) -> usize {
        self.line_no
    }

    /// An error at the current line.
    pub fn err(&self, msg: impl Into<String>) -> Error {
        Error::data_at(self.name.clone(), self.line_no, msg)
    }

    /// The next record, `None` at end of input. Blank lines are skipped (they hold no
    /// sample); an unterminated last line is read like any other.
    pub fn next_record(&mut self) -> Result<Option<Record>> {
        loop {
            self.buf.clear();
            let limit = self.max_line.saturating_add(1);
            let n = crate::lines::read_line(&mut self.src, &mut self.buf, limit)
                .map_err(|e| Error::io(self.name.clone(), &e))?;
            if n == 0 {
                return Ok(None);
            }
            self.line_no += 1;
            if self.line_no.is_multiple_of(crate::progress::TICK_LINES) {
                crate::progress::tick(&self.name, self.line_no);
            }
            if self.buf.last() == Some(&b'\n') {
                self.buf.pop();
                if self.buf.last() == Some(&b'\r') {
                    self.buf.pop();
                }
            } else if n == limit {
                return Err(self.err(format!("line longer than {} bytes", self.max_line)));
            }
            if self.buf.iter().all(|b| b.is_ascii_whitespace()) {
                continue;
            }
            // The line moves into the record; the next one is read into a fresh buffer, or
            // into the line of a record given back (whose other buffers the new one gets).
            let (next, fields, own) = match self.spare.pop() {
                Some(r) => {
                    let (line, fields, own) = r.into_buffers();
                    (line.into_bytes(), fields, own)
                }
                None => (Vec::with_capacity(n + 256), Vec::with_capacity(16), Vec::new()),
            };
            let bytes = std::mem::replace(&mut self.buf, next);
            let text = match String::from_utf8(bytes) {
                Ok(s) => s,
                Err(e) => {
                    let at = e.utf8_error().valid_up_to() + 1;
                    return Err(self.err(format!("not UTF-8 text (byte {at})")));
                }
            };
            let mut rec = Record::parse_with(text, fields, own).map_err(|m| self.err(m))?;
            rec.line_no = self.line_no;
            if self.require_t {
                let t = rec.f64("t").map_err(|m| self.err(m))?;
                rec.t = Some(t);
                if let Some(prev) = self.last_t
                    && t <= prev
                {
                    let what = if t == prev { "repeats" } else { "goes back from" };
                    return Err(self.err(format!("time t = {t} s {what} the previous sample's {prev} s")));
                }
                self.last_t = Some(t);
            }
            return Ok(Some(rec));
        }
    }

    /// Give back a record the caller is done with (written, or dropped): the next records
    /// are read into its buffers, so a tool that gives back what it reads allocates nothing
    /// per record. At most `SPARE_RECORDS` (4096) are kept.
    pub fn recycle(&mut self, rec: Record) {
        if self.spare.len() < SPARE_RECORDS {
            self.spare.push(rec);
        }
    }

    /// Read every remaining record (for tools that need a whole recording).
    pub fn read_all(&mut self) -> Result<Vec<Record>> {
        let mut v = Vec::new();
        while let Some(r) = self.next_record()? {
            v.push(r);
        }
        Ok(v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stream::read;

    #[test]
    fn errors_name_the_line() {
        let e = read("{\"t\":0}\n\n{\"t\":1}\ngarbage\n").unwrap_err();
        assert_eq!(e.line, Some(4));
        assert_eq!(e.to_string(), "in:4: invalid JSON: expected value (column 1)");
        let e = read("{\"t\":0}\n{\"t\":0}\n").unwrap_err();
        assert_eq!(e.to_string(), "in:2: time t = 0 s repeats the previous sample's 0 s");
        let e = read("{\"t\":1}\n{\"t\":0.5}\n").unwrap_err();
        assert_eq!(e.to_string(), "in:2: time t = 0.5 s goes back from the previous sample's 1 s");
        let e = read("{\"x\":1}\n").unwrap_err();
        assert_eq!(e.to_string(), "in:1: missing field `t`");
        let e = read("[1,2]\n").unwrap_err();
        assert!(e.to_string().starts_with("in:1: invalid type: sequence, expected a JSON object"), "{e}");
        let e = read("{\"t\":1,\"t\":2}\n").unwrap_err();
        assert!(e.to_string().starts_with("in:1: duplicate field `t`"), "{e}");
        let e = read("{\"t\":NaN}\n").unwrap_err();
        assert_eq!(e.line, Some(1));
        let e = read("{\"t\":1e999}\n").unwrap_err();
        assert_eq!(e.line, Some(1), "{e}");
    }

    #[test]
    fn unterminated_last_line_is_kept_and_crlf_is_accepted() {
        let v = read("{\"t\":0}\r\n{\"t\":1}").unwrap();
        assert_eq!(v.len(), 2);
        assert_eq!(v[1].line_no, 2);
        let e = read("{\"t\":0}\n{\"t\":1").unwrap_err();
        assert_eq!(e.line, Some(2));
    }

    #[test]
    fn long_lines_are_refused_not_buffered() {
        let big = format!("{{\"t\":0,\"x\":\"{}\"}}\n", "a".repeat(100));
        let e = Reader::new(big.as_bytes(), "in").max_line(50).read_all().unwrap_err();
        assert_eq!(e.to_string(), "in:1: line longer than 50 bytes");
    }

    #[test]
    fn lines_at_the_length_limit() {
        let line = "{\"t\":0}";
        let at = |max: usize| {
            Reader::new(format!("{line}\n").as_bytes(), "in").max_line(max).read_all().map(|v| v.len())
        };
        assert_eq!(at(line.len()).ok(), Some(1));
        assert_eq!(
            at(line.len() - 1).map_err(|e| e.to_string()),
            Err("in:1: line longer than 6 bytes".into())
        );
    }

    #[test]
    fn records_read_into_given_back_buffers_are_the_same_records() {
        let text = "{\"t\":1,\"a\":[1,2]}\n\n{ \"t\": 2, \"b\": {\"x\": 1} }\n{\"t\":3}\n{\"t\":4,\"a\":[1,2,3,4,5,6,7,8,9,10,11,12,13,14,15,16,17,18]}\n{\"t\":4.5,\"k\\u0041\":1}\n{\"t\":5,\"a\":}\n";
        // What a record reads as, then writes as with a field added.
        let summary = |x: &Record| {
            let mut y = x.clone();
            y.set_f64("added", 2.0);
            (x.to_json_line(), y.to_json_line(), x.line_no, x.f64("t"), x.keys().count())
        };
        let plain: Vec<_> = {
            let mut r = Reader::new(text.as_bytes(), "in");
            std::iter::from_fn(|| r.next_record().transpose()).collect()
        };
        let mut r = Reader::new(text.as_bytes(), "in");
        let mut got = Vec::new();
        while let Some(x) = r.next_record().transpose() {
            let mut x = match x {
                Ok(x) => x,
                Err(e) => {
                    got.push(Err(e));
                    break;
                }
            };
            got.push(Ok(summary(&x)));
            // A record given back with fields set, replaced and removed, and more than one.
            x.set_f64s("new", &[1.5; 20]);
            x.set_raw("t", "9");
            x.remove("a");
            r.recycle(x.clone());
            r.recycle(x);
        }
        let want: Vec<_> = plain.into_iter().map(|x| x.map(|x| summary(&x))).collect();
        assert_eq!(format!("{got:?}"), format!("{want:?}"));
        assert_eq!(got.len(), 6);
        assert!(got[5].as_ref().is_err_and(|e| e.to_string().contains("in:7")), "{:?}", got[5]);
        // The same through `reparse`.
        let mut spare = Record::parse(r#"{"zz":[1,2,3],"t":0}"#.into()).unwrap();
        spare.set_f64("q", 1.0);
        for line in [r#"{"t":1,"a":[1,2]}"#, r#"{ "t": 2 }"#, r#"{"t":1,"t":2}"#, "{"] {
            let a = Record::parse(line.into()).map(|r| r.to_json_line());
            let b = Record::reparse(spare.clone(), line).map(|r| r.to_json_line());
            assert_eq!(a, b, "{line}");
        }
    }

    proptest::proptest! {
        #[test]
        fn arbitrary_lines_never_panic(s in "\\PC{0,80}") {
            let _ = read(&s);
        }
    }
}
