//! The [`Writer`] and what it writes: a record as one line, its unchanged fields copied
//! from its line in as few pieces as its [`State`] allows.

use std::io::Write;

use serde::Serialize;

use super::record::{Field, Record, State, Text};
use crate::error::{Error, Result};

/// Writes records as NDJSON; a closed pipe surfaces as [`crate::error::Kind::BrokenPipe`].
pub struct Writer<W: Write> {
    out: W,
    buf: Vec<u8>,
    name: String,
    count: usize,
}

impl<W: Write> Writer<W> {
    pub fn new(out: W, name: impl Into<String>) -> Self {
        Writer { out, buf: Vec::with_capacity(1 << 16), name: name.into(), count: 0 }
    }

    /// Records written so far.
    pub fn count(&self) -> usize {
        self.count
    }

    fn maybe_flush(&mut self) -> Result<()> {
        if self.buf.len() >= 1 << 16 {
            self.out.write_all(&self.buf).map_err(|e| Error::io(self.name.clone(), &e))?;
            self.buf.clear();
        }
        Ok(())
    }

    pub fn write(&mut self, rec: &Record) -> Result<()> {
        rec.write_to(&mut self.buf);
        self.count += 1;
        self.maybe_flush()
    }

    /// Write any serialisable value as one line (summary rows, reports as NDJSON).
    pub fn write_value<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<()> {
        serde_json::to_writer(&mut self.buf, v).map_err(|e| Error::data(e.to_string()))?;
        self.buf.push(b'\n');
        self.count += 1;
        self.maybe_flush()
    }

    pub fn flush(&mut self) -> Result<()> {
        self.out.write_all(&self.buf).map_err(|e| Error::io(self.name.clone(), &e))?;
        self.buf.clear();
        self.out.flush().map_err(|e| Error::io(self.name.clone(), &e))
    }
}

impl<W: Write> Drop for Writer<W> {
    fn drop(&mut self) {
        let _ = self.out.write_all(&self.buf);
        let _ = self.out.flush();
    }
}

impl Record {
    fn write_field(&self, f: &Field, out: &mut Vec<u8>) {
        // A field of a compact line is `"key":value` there already, in one piece.
        if self.compact
            && let (Text::Line(k), Text::Line(v)) = (&f.key, &f.value)
            && let Some(text) = k.start.checked_sub(1).and_then(|s| self.line.as_bytes().get(s..v.end))
        {
            out.extend_from_slice(text);
            return;
        }
        if f.key_is_json {
            out.extend_from_slice(self.bytes(&f.key));
        } else {
            out.push(b'"');
            out.extend_from_slice(self.bytes(&f.key));
            out.push(b'"');
        }
        out.push(b':');
        out.extend_from_slice(self.bytes(&f.value));
    }

    /// Append this record as one JSON line to `out`.
    pub fn write_to(&self, out: &mut Vec<u8>) {
        let line = self.line.trim();
        match self.state {
            State::Unchanged { .. } if !line.is_empty() => {
                out.extend_from_slice(line.as_bytes());
                out.push(b'\n');
                return;
            }
            // Fields only appended to a compact line: the line up to its closing brace, then
            // the new fields (the same bytes as rebuilding it field by field).
            State::Appended { tail: true } if self.compact && line.len() >= 2 => {
                out.extend_from_slice(&line.as_bytes()[..line.len() - 1]);
                out.extend_from_slice(&self.own);
                out.extend_from_slice(b"}\n");
                return;
            }
            State::Appended { .. } if self.compact && line.len() >= 2 => {
                out.extend_from_slice(&line.as_bytes()[..line.len() - 1]);
                for (i, f) in self.fields.iter().enumerate().skip(self.n_line) {
                    if i > 0 {
                        out.push(b',');
                    }
                    self.write_field(f, out);
                }
                out.extend_from_slice(b"}\n");
                return;
            }
            _ => {}
        }
        out.push(b'{');
        let mut i = 0;
        while let Some(f) = self.fields.get(i) {
            if i > 0 {
                out.push(b',');
            }
            i += 1;
            // Unchanged fields of a compact line that follow each other there (the next key
            // starts after `,"`) are one piece of it.
            if self.compact
                && let (Text::Line(k), Text::Line(v)) = (&f.key, &f.value)
                && let Some(start) = k.start.checked_sub(1)
            {
                let mut end = v.end;
                while let Some(g) = self.fields.get(i)
                    && let (Text::Line(k), Text::Line(v)) = (&g.key, &g.value)
                    && k.start == end + 2
                {
                    end = v.end;
                    i += 1;
                }
                if let Some(text) = self.line.as_bytes().get(start..end) {
                    out.extend_from_slice(text);
                    continue;
                }
            }
            self.write_field(f, out);
        }
        out.extend_from_slice(b"}\n");
    }

    /// The record as one JSON line (without newline).
    pub fn to_json_line(&self) -> String {
        let mut v = Vec::new();
        self.write_to(&mut v);
        v.pop();
        String::from_utf8(v).unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stream::read;

    #[test]
    fn writer_counts_and_flushes() {
        let mut out = Vec::new();
        {
            let mut w = Writer::new(&mut out, "<stdout>");
            for r in read("{\"t\":0}\n{\"t\":1}\n").unwrap() {
                w.write(&r).unwrap();
            }
            assert_eq!(w.count(), 2);
            w.flush().unwrap();
        }
        assert_eq!(String::from_utf8(out).unwrap(), "{\"t\":0}\n{\"t\":1}\n");
    }
}
