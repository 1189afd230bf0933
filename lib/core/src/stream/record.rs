//! The record model: a line, the fields found in it, the values set since, and the
//! [`State`] that says how the record differs from its line (which decides how it is
//! written). Field lookup lives here too, as every getter and setter starts with it.

use std::ops::Range;

use super::{fallback, scan};

/// Where the text of a key or value lives.
#[derive(Debug, Clone)]
pub(super) enum Text {
    /// A range of the original line.
    Line(Range<usize>),
    /// A range of the record's own buffer of values set by the tool.
    Own(Range<usize>),
    /// A static key set by the tool.
    Static(&'static str),
}

#[derive(Debug, Clone)]
pub(super) struct Field {
    /// Key text, unescaped when it came from the line without escapes; `None` key text is
    /// stored escaped-JSON in `Own` when the original had escape sequences.
    pub(super) key: Text,
    /// Whether `key` is already JSON-escaped text including its quotes.
    pub(super) key_is_json: bool,
    /// [`key_tag`] of the key, or 0 for an escaped key (compared in full).
    pub(super) tag: u32,
    pub(super) value: Text,
}

/// A key's length and first and last bytes, never 0: most lookups of a present key compare
/// one word per field before the one whose key they compare in full.
#[inline(always)]
pub(super) fn key_tag(key: &[u8]) -> u32 {
    let first = u32::from(key.first().copied().unwrap_or(0));
    let last = u32::from(key.last().copied().unwrap_or(0));
    (1 << 31) | ((key.len() as u32 & 0x7fff) << 16) | (first << 8) | last
}

/// How a record differs from the line it was read from, which decides how it is written
/// ([`Record::write_to`]). `tail`: `own` is exactly `,"key":value` of each field added, in
/// order, so the record is its line up to the closing brace, then `own` (true for a compact
/// line with fields until a value set by the tool is replaced).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum State {
    /// Nothing set or removed: written as its line (a record made by a tool, with no line,
    /// field by field).
    Unchanged { tail: bool },
    /// New fields only appended to those of the line (fields `n_line..`): the line up to
    /// its closing brace, then the new fields, when the line is compact.
    Appended { tail: bool },
    /// A field of the line replaced, or a field removed: written field by field.
    Rebuilt,
}

impl Default for State {
    fn default() -> Self {
        State::Unchanged { tail: false }
    }
}

/// One stream sample: a JSON object whose fields keep their original text and order.
#[derive(Debug, Default)]
pub struct Record {
    pub(super) line: String,
    /// Text of the values (and escaped keys) set by the tool; always UTF-8 (serde_json
    /// output or `&str`), kept as bytes so a `set` appends without re-validating it.
    pub(super) own: Vec<u8>,
    pub(super) fields: Vec<Field>,
    /// 1-based line number in the input it was read from (0 for records made by a tool).
    pub line_no: usize,
    /// Fields that came from the line (the first `n_line` of `fields`).
    pub(super) n_line: usize,
    /// The line is `{"k":v,...}` with no whitespace between its top-level tokens and no
    /// escaped key: rebuilding it from its fields gives the same bytes.
    pub(super) compact: bool,
    pub(super) state: State,
    /// `t` as the reader checked it (`f64("t")` of the unchanged record), so it is parsed once.
    pub(super) t: Option<f64>,
    /// A one-word filter of the keys present ([`key_bit`] of each, all bits when a key was
    /// escaped): a lookup of an absent key, as every new field's `set` is, stops here.
    pub(super) key_bits: u64,
}

impl Clone for Record {
    fn clone(&self) -> Self {
        let mut r = Record::default();
        r.clone_from(self);
        r
    }

    /// A copy into this record's buffers: a tool that writes one record per output sample
    /// from a few input ones (vicon-align) allocates nothing per sample.
    fn clone_from(&mut self, src: &Self) {
        // Every field named, so a new one cannot be forgotten here.
        let Record { line, own, fields, line_no, n_line, compact, state, t, key_bits } = src;
        self.line.clone_from(line);
        self.own.clone_from(own);
        self.fields.clone_from(fields);
        (self.line_no, self.n_line, self.compact) = (*line_no, *n_line, *compact);
        (self.state, self.t, self.key_bits) = (*state, *t, *key_bits);
    }
}

/// A key's bit in [`Record::key_bits`]: a 6-bit hash of its length and first, middle and
/// last bytes (the fields of a zupt or vicon-align stream all have bits of their own).
#[inline(always)]
pub(super) fn key_bit(key: &[u8]) -> u64 {
    let at = |i: usize| key.get(i).map_or(0, |&c| usize::from(c));
    let h = key.len().wrapping_mul(0x9E37)
        ^ at(key.len().wrapping_sub(1)).wrapping_mul(0x85EB)
        ^ at(0).wrapping_mul(0xC2B2)
        ^ at(key.len() / 2).wrapping_mul(0x27D4);
    1u64 << ((h >> 7) & 63)
}

impl Record {
    /// An empty record (a tool that creates samples rather than transforming them).
    pub fn new() -> Self {
        Record::default()
    }

    /// Parse one line (without its newline). The error message names what is wrong; the
    /// caller adds input and line.
    pub fn parse(line: String) -> std::result::Result<Record, String> {
        Self::parse_with(line, Vec::with_capacity(16), Vec::new())
    }

    /// [`Record::parse`] of `line` into the buffers of `spare`, a record no longer needed
    /// (a tool that reads lines itself then allocates nothing per record).
    pub fn reparse(spare: Record, line: &str) -> std::result::Result<Record, String> {
        let (mut text, fields, own) = spare.into_buffers();
        text.push_str(line);
        Self::parse_with(text, fields, own)
    }

    /// The record's line, fields and set values, emptied, for another record to use.
    pub(super) fn into_buffers(self) -> (String, Vec<Field>, Vec<u8>) {
        let Record { mut line, mut fields, mut own, .. } = self;
        line.clear();
        fields.clear();
        own.clear();
        (line, fields, own)
    }

    /// [`Record::parse`] into the (empty) buffers of a record no longer needed.
    pub(super) fn parse_with(
        line: String,
        mut fields: Vec<Field>,
        own: Vec<u8>,
    ) -> std::result::Result<Record, String> {
        if let Some((compact, key_bits)) = scan::object(&line, &mut fields) {
            let n_line = fields.len();
            let state = State::Unchanged { tail: compact && n_line > 0 };
            return Ok(Record { line, own, fields, n_line, compact, key_bits, state, ..Record::default() });
        }
        fallback::parse(line)
    }

    #[inline]
    pub(super) fn bytes<'s>(&'s self, t: &'s Text) -> &'s [u8] {
        match t {
            Text::Line(r) => self.line.as_bytes().get(r.clone()).unwrap_or_default(),
            Text::Own(r) => self.own.get(r.clone()).unwrap_or_default(),
            Text::Static(s) => s.as_bytes(),
        }
    }

    #[inline]
    pub(super) fn text<'s>(&'s self, t: &'s Text) -> &'s str {
        match t {
            Text::Line(r) => self.line.get(r.clone()).unwrap_or_default(),
            // `own` is only ever written with UTF-8 text.
            Text::Own(r) => {
                self.own.get(r.clone()).and_then(|b| std::str::from_utf8(b).ok()).unwrap_or_default()
            }
            Text::Static(s) => s,
        }
    }

    fn key_eq(&self, f: &Field, key: &str) -> bool {
        if f.key_is_json {
            serde_json::from_str::<String>(self.text(&f.key)).is_ok_and(|k| k == key)
        } else {
            self.bytes(&f.key) == key.as_bytes()
        }
    }

    #[inline(always)]
    fn key_matches(&self, f: &Field, key: &str, tag: u32) -> bool {
        (f.tag == tag || f.tag == 0)
            && match &f.key {
                Text::Line(r) => self.line.as_bytes().get(r.clone()) == Some(key.as_bytes()),
                Text::Static(s) => *s == key,
                Text::Own(_) => self.key_eq(f, key),
            }
    }

    #[inline(always)]
    pub(super) fn find(&self, key: &str) -> Option<usize> {
        let kb = key.as_bytes();
        let bit = key_bit(kb);
        if self.key_bits & bit == 0 {
            return None;
        }
        let tag = key_tag(kb);
        // A plain scan: the tag is one compare a field, and a record has about a dozen. A
        // hint of where each key was in the last record saved under 2 % of zupt's
        // instructions and nothing elsewhere, not worth a thread-local.
        self.fields.iter().position(|f| self.key_matches(f, key, tag))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn passes_fields_through_verbatim_and_in_order() {
        let line = r#"{"t":0.5,"zeta":{"a":[1,2.50]},"acc":[0,0,9.81],"k\"ey":"x"}"#;
        let mut r = Record::parse(line.to_owned()).unwrap();
        assert_eq!(r.to_json_line(), line);
        r.set("q", &[1.0, 0.0, 0.0, 0.0]);
        r.set("acc", &[1.0, 2.0, 3.0]);
        assert_eq!(
            r.to_json_line(),
            r#"{"t":0.5,"zeta":{"a":[1,2.50]},"acc":[1.0,2.0,3.0],"k\"ey":"x","q":[1.0,0.0,0.0,0.0]}"#
        );
        assert_eq!(r.get::<String>("k\"ey").unwrap().as_deref(), Some("x"));
        assert_eq!(r.keys().collect::<Vec<_>>(), vec!["t", "zeta", "acc", "k\"ey", "q"]);
    }
}
