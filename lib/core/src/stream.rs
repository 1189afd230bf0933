//! NDJSON stream I/O shared by every tool.
//!
//! Why not `ndjson-stream` (the crate the owner named)? Version 0.1 has no `BufRead`
//! reader, reports every error as line 1 and silently drops an unterminated last line
//! unless told not to. A blocking filter needs exact line numbers and must never lose a
//! record, so this module reads with `BufRead::read_until` and parses with `serde_json`.
//!
//! A [`Record`] keeps the original text of every field it was read with. A tool parses
//! only the fields it needs, adds or replaces its own, and the [`Writer`] writes the
//! untouched fields back byte for byte and in their original order; new fields go at the
//! end in the order they were first set. That is the pass-through contract of
//! `docs/schema.md`, and it is also what makes an identity filter run near `cat` speed.

use std::io::{BufRead, Write};
use std::ops::Range;

use serde::de::{self, DeserializeOwned, MapAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize};
use serde_json::value::RawValue;

use crate::error::{Error, Result};

/// Longest line a reader accepts by default (bytes). A longer line is an error, not an
/// unbounded allocation.
pub const DEFAULT_MAX_LINE: usize = 16 << 20;

/// First allocation of a record's buffer of set values, bytes: four 3-vectors of
/// shortest-round-trip floats (≈ 60 bytes each) without a second allocation.
const OWN_CAPACITY: usize = 512;

/// Where the text of a key or value lives.
#[derive(Debug, Clone)]
enum Text {
    /// A range of the original line.
    Line(Range<usize>),
    /// A range of the record's own buffer of values set by the tool.
    Own(Range<usize>),
    /// A static key set by the tool.
    Static(&'static str),
}

#[derive(Debug, Clone)]
struct Field {
    /// Key text, unescaped when it came from the line without escapes; `None` key text is
    /// stored escaped-JSON in `Own` when the original had escape sequences.
    key: Text,
    /// Whether `key` is already JSON-escaped text including its quotes.
    key_is_json: bool,
    /// [`key_tag`] of the key, or 0 for an escaped key (compared in full).
    tag: u32,
    value: Text,
}

/// A key's length and first and last bytes, never 0: most lookups of a present key compare
/// one word per field before the one whose key they compare in full.
#[inline(always)]
fn key_tag(key: &[u8]) -> u32 {
    let first = u32::from(key.first().copied().unwrap_or(0));
    let last = u32::from(key.last().copied().unwrap_or(0));
    (1 << 31) | ((key.len() as u32 & 0x7fff) << 16) | (first << 8) | last
}

/// One stream sample: a JSON object whose fields keep their original text and order.
#[derive(Debug, Default)]
pub struct Record {
    line: String,
    /// Text of the values (and escaped keys) set by the tool; always UTF-8 (serde_json
    /// output or `&str`), kept as bytes so a `set` appends without re-validating it.
    own: Vec<u8>,
    fields: Vec<Field>,
    /// 1-based line number in the input it was read from (0 for records made by a tool).
    pub line_no: usize,
    modified: bool,
    /// Fields that came from the line (the first `n_line` of `fields`).
    n_line: usize,
    /// The line is `{"k":v,...}` with no whitespace between its top-level tokens and no
    /// escaped key: rebuilding it from its fields gives the same bytes.
    compact: bool,
    /// A field of the line was replaced or a field removed (otherwise new fields were only
    /// appended and the line can be written as it is up to its closing brace).
    replaced: bool,
    /// `t` as the reader checked it (`f64("t")` of the unchanged record), so it is parsed once.
    t: Option<f64>,
    /// `own` is exactly `,"key":value` of each field added to a compact line, in order: such
    /// a record is written as its line up to the closing brace, then `own` (false once a set
    /// value is replaced, and for records not read from a compact line).
    tail: bool,
    /// A one-word filter of the keys present ([`key_bit`] of each, all bits when a key was
    /// escaped): a lookup of an absent key, as every new field's `set` is, stops here.
    key_bits: u64,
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
        let Record { line, own, fields, line_no, modified, n_line, compact, replaced, t, tail, key_bits } =
            src;
        self.line.clone_from(line);
        self.own.clone_from(own);
        self.fields.clone_from(fields);
        (self.line_no, self.modified, self.n_line, self.compact) = (*line_no, *modified, *n_line, *compact);
        (self.replaced, self.t, self.tail, self.key_bits) = (*replaced, *t, *tail, *key_bits);
    }
}

thread_local! {
    /// Where the last key of each [`key_bit`] slot was found ([`Record::find`]).
    static FIELD_HINTS: [std::cell::Cell<u8>; 64] = const { [const { std::cell::Cell::new(0) }; 64] };
}

/// A key's bit in [`Record::key_bits`]: a 6-bit hash of its length and first, middle and
/// last bytes (the fields of a zupt or vicon-align stream all have bits of their own).
#[inline(always)]
fn key_bit(key: &[u8]) -> u64 {
    let at = |i: usize| key.get(i).map_or(0, |&c| usize::from(c));
    let h = key.len().wrapping_mul(0x9E37)
        ^ at(key.len().wrapping_sub(1)).wrapping_mul(0x85EB)
        ^ at(0).wrapping_mul(0xC2B2)
        ^ at(key.len() / 2).wrapping_mul(0x27D4);
    1u64 << ((h >> 7) & 63)
}

/// Map key that borrows from the line when it has no escape sequences.
enum Key<'a> {
    Borrowed(&'a str),
    Owned(String),
}

impl<'de> Deserialize<'de> for Key<'de> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Key<'de>;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a field name")
            }
            fn visit_borrowed_str<E: de::Error>(self, v: &'de str) -> std::result::Result<Key<'de>, E> {
                Ok(Key::Borrowed(v))
            }
            fn visit_str<E: de::Error>(self, v: &str) -> std::result::Result<Key<'de>, E> {
                Ok(Key::Owned(v.to_owned()))
            }
        }
        d.deserialize_str(V)
    }
}

struct Entries<'a>(Vec<(Key<'a>, &'a RawValue)>);

impl<'de> Deserialize<'de> for Entries<'de> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Entries<'de>;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a JSON object (one sample per line)")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut m: A) -> std::result::Result<Entries<'de>, A::Error> {
                let mut v: Vec<(Key<'de>, &'de RawValue)> = Vec::with_capacity(8);
                while let Some(k) = m.next_key::<Key<'de>>()? {
                    let name = match &k {
                        Key::Borrowed(s) => *s,
                        Key::Owned(s) => s.as_str(),
                    };
                    if v.iter().any(|(e, _)| match e {
                        Key::Borrowed(s) => *s == name,
                        Key::Owned(s) => s == name,
                    }) {
                        return Err(de::Error::custom(format!("duplicate field `{name}`")));
                    }
                    let raw: &'de RawValue = m.next_value()?;
                    v.push((k, raw));
                }
                Ok(Entries(v))
            }
        }
        d.deserialize_map(V)
    }
}

fn offset_in(outer: &str, inner: &str) -> Range<usize> {
    let start = inner.as_ptr() as usize - outer.as_ptr() as usize;
    start..start + inner.len()
}

/// The fast path of [`Record::parse`]: a strict scanner for the usual shape of a record, a
/// JSON object whose keys have no escape sequence. It accepts only text that serde_json
/// accepts too, with the same fields; anything else (escapes, deep nesting, long numbers,
/// duplicate keys, invalid JSON) returns `None` and serde_json parses the line, so every
/// error message stays serde_json's.
mod scan {
    use super::{Field, Text};

    /// Deepest nesting the scanner follows (serde_json allows 128; deeper goes to it).
    const MAX_DEPTH: usize = 32;
    /// Longest number token the scanner takes (longer ones may be out of range).
    const MAX_NUMBER: usize = 40;

    struct S<'a> {
        b: &'a [u8],
        i: usize,
    }

    fn is_ws(c: u8) -> bool {
        matches!(c, b' ' | b'\t' | b'\n' | b'\r')
    }

    /// The end of the run of ASCII digits of `b` that starts at `j`. Most of a stream's
    /// bytes are digits, so eight are tested at once: `x ^ 0x30…` turns a digit into
    /// 0..=9, and a byte `y` is not a digit when `y >= 10` or its top bit is set, which is
    /// the top bit of `y + 0x76` or of `y`. A carry out of a byte only happens when its own
    /// top bit is already set, and it goes to later bytes, so the first flagged byte is
    /// exact.
    #[inline]
    pub(super) fn digits(b: &[u8], mut j: usize) -> usize {
        const ONES: u64 = 0x0101_0101_0101_0101;
        while let Some(chunk) = b.get(j..j + 8) {
            let mut w = [0u8; 8];
            w.copy_from_slice(chunk);
            let y = u64::from_le_bytes(w) ^ (ONES * 0x30);
            let flagged = (y.wrapping_add(ONES * 0x76) | y) & (ONES * 0x80);
            if flagged != 0 {
                return j + (flagged.trailing_zeros() / 8) as usize;
            }
            j += 8;
        }
        j + b.get(j..).map_or(0, |r| r.iter().take_while(|c| c.is_ascii_digit()).count())
    }

    impl S<'_> {
        fn peek(&self) -> Option<u8> {
            self.b.get(self.i).copied()
        }
        /// Skip whitespace; whether there was any.
        fn ws(&mut self) -> bool {
            let s = self.i;
            while self.peek().is_some_and(is_ws) {
                self.i += 1;
            }
            self.i > s
        }
        fn eat(&mut self, c: u8) -> Option<()> {
            (self.peek() == Some(c)).then(|| self.i += 1)
        }
        /// A string without escapes or control characters; the range of its contents.
        fn string(&mut self) -> Option<(usize, usize)> {
            self.eat(b'"')?;
            let s = self.i;
            let n = self.b.get(s..)?.iter().position(|&c| c == b'"' || c == b'\\' || c < 0x20)?;
            self.i = s + n;
            self.eat(b'"')?;
            Some((s, s + n))
        }
        #[inline(always)]
        fn number(&mut self) -> Option<()> {
            let b = self.b;
            let start = self.i;
            let mut j = start + usize::from(b.get(start) == Some(&b'-'));
            match b.get(j)? {
                b'0' => j += 1,
                b'1'..=b'9' => j = digits(b, j + 1),
                _ => return None,
            }
            if b.get(j) == Some(&b'.') {
                let k = digits(b, j + 1);
                if k == j + 1 {
                    return None;
                }
                j = k;
            }
            if matches!(b.get(j), Some(b'e' | b'E')) {
                j += 1;
                if matches!(b.get(j), Some(b'+' | b'-')) {
                    j += 1;
                }
                let k = digits(b, j);
                if !(1..=2).contains(&(k - j)) {
                    return None;
                }
                j = k;
            }
            self.i = j;
            (j - start <= MAX_NUMBER).then_some(())
        }
        fn literal(&mut self, w: &[u8]) -> Option<()> {
            self.b.get(self.i..self.i + w.len()).filter(|x| *x == w)?;
            self.i += w.len();
            Some(())
        }
        /// A top-level value. Numbers and compact arrays of numbers (nearly every value of a
        /// stream) are scanned here without the recursive descent; anything else, or an
        /// array with whitespace or other elements, is rescanned by [`S::value`].
        fn field_value(&mut self) -> Option<()> {
            match self.peek()? {
                b'-' | b'0'..=b'9' => self.number(),
                b'[' if self.number_array() => Some(()),
                _ => self.value(0),
            }
        }

        /// At `[`: a compact array of numbers, `[n,n,…]`, and whether it was one (when not,
        /// nothing is consumed).
        #[inline(always)]
        fn number_array(&mut self) -> bool {
            let start = self.i;
            self.i += 1;
            loop {
                if !matches!(self.peek(), Some(b'-' | b'0'..=b'9')) || self.number().is_none() {
                    break;
                }
                match self.peek() {
                    Some(b',') => self.i += 1,
                    Some(b']') => {
                        self.i += 1;
                        return true;
                    }
                    _ => break,
                }
            }
            self.i = start;
            false
        }

        fn value(&mut self, depth: usize) -> Option<()> {
            match self.peek()? {
                b'"' => self.string().map(|_| ()),
                b'{' => {
                    if depth >= MAX_DEPTH {
                        return None;
                    }
                    self.i += 1;
                    self.ws();
                    if self.eat(b'}').is_some() {
                        return Some(());
                    }
                    loop {
                        self.string()?;
                        self.ws();
                        self.eat(b':')?;
                        self.ws();
                        self.value(depth + 1)?;
                        self.ws();
                        match self.peek()? {
                            b',' => {
                                self.i += 1;
                                self.ws();
                            }
                            b'}' => {
                                self.i += 1;
                                return Some(());
                            }
                            _ => return None,
                        }
                    }
                }
                b'[' => {
                    if self.number_array() {
                        return Some(());
                    }
                    if depth >= MAX_DEPTH {
                        return None;
                    }
                    self.i += 1;
                    self.ws();
                    if self.eat(b']').is_some() {
                        return Some(());
                    }
                    loop {
                        self.value(depth + 1)?;
                        self.ws();
                        match self.peek()? {
                            b',' => {
                                self.i += 1;
                                self.ws();
                            }
                            b']' => {
                                self.i += 1;
                                return Some(());
                            }
                            _ => return None,
                        }
                    }
                }
                b't' => self.literal(b"true"),
                b'f' => self.literal(b"false"),
                b'n' => self.literal(b"null"),
                _ => self.number(),
            }
        }
    }

    /// The keys of the last line scanned on this thread, in order, with their
    /// [`super::key_tag`] and [`super::key_bit`]: the records of a stream share their
    /// layout, so a key is most often checked with one comparison instead of a byte loop.
    #[derive(Default)]
    struct Layout {
        text: Vec<u8>,
        keys: Vec<Known>,
    }

    struct Known {
        /// End of the key in [`Layout::text`].
        end: usize,
        tag: u32,
        bit: u64,
        /// `"key"` as a little-endian word and the mask of its bytes, when it fits in eight
        /// (`t`, `acc`, `gyr`, `task`, …); mask 0 otherwise.
        word: u64,
        mask: u64,
    }

    fn word(chunk: &[u8]) -> u64 {
        let mut w = [0u8; 8];
        w[..chunk.len().min(8)].copy_from_slice(&chunk[..chunk.len().min(8)]);
        u64::from_le_bytes(w)
    }

    impl Layout {
        /// Where key `n` starts in `text`.
        fn start(&self, n: usize) -> usize {
            n.checked_sub(1).and_then(|m| self.keys.get(m)).map_or(0, |k| k.end)
        }

        /// Key `n` of the last line when the line's bytes at `i` are that key, quoted:
        /// the key's range, tag and bit. Those bytes are a string [`S::string`] accepts
        /// (the stored key has no quote, backslash or control byte) with the same range.
        #[inline]
        fn matches(&self, n: usize, b: &[u8], i: usize) -> Option<(usize, usize, u32, u64)> {
            let k = self.keys.get(n)?;
            let start = self.start(n);
            let len = k.end - start;
            let (k0, k1) = (i + 1, i + 1 + len);
            let same = match b.get(i..i + 8) {
                Some(chunk) if k.mask != 0 => word(chunk) & k.mask == k.word,
                _ => {
                    b.get(i) == Some(&b'"')
                        && b.get(k0..k1) == self.text.get(start..k.end)
                        && b.get(k1) == Some(&b'"')
                }
            };
            same.then_some((k0, k1, k.tag, k.bit))
        }

        /// Key `n` of this line is `key`: keys `n..` of the last line are forgotten.
        fn set(&mut self, n: usize, key: &[u8], tag: u32, bit: u64) {
            let start = self.start(n);
            self.keys.truncate(n);
            self.text.truncate(start);
            self.text.extend_from_slice(key);
            let (word, mask) = if key.len() + 2 <= 8 {
                let quoted = [&b"\""[..], key, b"\""].concat();
                (self::word(&quoted), u64::MAX >> (8 * (8 - quoted.len())))
            } else {
                (0, 0)
            };
            self.keys.push(Known { end: self.text.len(), tag, bit, word, mask });
        }
    }

    thread_local! {
        static LAYOUT: std::cell::RefCell<Layout> = std::cell::RefCell::new(Layout::default());
    }

    /// Fields of a one-line JSON object, and whether it is compact (no whitespace between
    /// its top-level tokens). `None`: let serde_json parse it.
    /// The second value is the key filter of the fields ([`super::key_bit`]).
    pub(super) fn object(line: &str, fields: &mut Vec<Field>) -> Option<(bool, u64)> {
        LAYOUT.with_borrow_mut(|layout| object_with(line, fields, layout))
    }

    fn object_with(line: &str, fields: &mut Vec<Field>, layout: &mut Layout) -> Option<(bool, u64)> {
        let mut s = S { b: line.as_bytes(), i: 0 };
        s.ws();
        s.eat(b'{')?;
        let mut compact = !s.ws();
        // Keys seen, by a 6-bit hash of length and last byte: only a repeat is compared.
        let mut seen = 0u64;
        if s.eat(b'}').is_none() {
            loop {
                let n = fields.len();
                let (k0, k1, tag, bit) = match layout.matches(n, s.b, s.i) {
                    Some(k) => {
                        s.i = k.1 + 1;
                        k
                    }
                    None => {
                        let (k0, k1) = s.string()?;
                        let key = &s.b[k0..k1];
                        let (tag, bit) = (super::key_tag(key), super::key_bit(key));
                        layout.set(n, key, tag, bit);
                        (k0, k1, tag, bit)
                    }
                };
                let key = &s.b[k0..k1];
                let repeat = seen & bit != 0;
                seen |= bit;
                if repeat
                    && fields.iter().any(|f| match &f.key {
                        Text::Line(r) => r.len() == key.len() && s.b.get(r.clone()) == Some(key),
                        _ => true,
                    })
                {
                    return None;
                }
                compact &= !s.ws();
                s.eat(b':')?;
                compact &= !s.ws();
                let v0 = s.i;
                s.field_value()?;
                fields.push(Field {
                    key: Text::Line(k0..k1),
                    key_is_json: false,
                    tag,
                    value: Text::Line(v0..s.i),
                });
                compact &= !s.ws();
                match s.peek()? {
                    b',' => {
                        s.i += 1;
                        compact &= !s.ws();
                    }
                    b'}' => {
                        s.i += 1;
                        break;
                    }
                    _ => return None,
                }
            }
        }
        s.ws();
        (s.i == s.b.len()).then_some((compact, seen))
    }
}

/// JSON whitespace (inside arrays of numbers).
const WS: &[char] = &[' ', '\t', '\n', '\r'];

/// A JSON number token (already validated as JSON) as `f64`, when finite. [`crate::number`]
/// gives the bits of `str::parse`, which rounds correctly as serde_json with
/// `float_roundtrip` does, and an integer token gives the same value as serde_json's
/// integer-then-`as f64` path (exactly representable, or rounded to nearest either way); a
/// non-finite result (out of range) goes to serde_json for its error message.
fn num(raw: &str) -> Option<f64> {
    crate::number::parse(raw)
}

/// `[n,n,…]` of exactly `N` JSON numbers.
fn nums<const N: usize>(raw: &str) -> Option<[f64; N]> {
    let mut rest = raw.strip_prefix('[')?.strip_suffix(']')?;
    let mut v = [0.0; N];
    for (k, x) in v.iter_mut().enumerate() {
        let end = rest.bytes().position(|c| c == b',');
        let tok = match end {
            Some(e) if k + 1 < N => &rest[..e],
            None if k + 1 == N => rest,
            _ => return None,
        };
        rest = end.map_or("", |e| &rest[e + 1..]);
        let ws = |c: Option<&u8>| matches!(c, Some(b' ' | b'\t' | b'\n' | b'\r'));
        let tok =
            if ws(tok.as_bytes().first()) || ws(tok.as_bytes().last()) { tok.trim_matches(WS) } else { tok };
        *x = num(tok)?;
    }
    Some(v)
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
    fn into_buffers(self) -> (String, Vec<Field>, Vec<u8>) {
        let Record { mut line, mut fields, mut own, .. } = self;
        line.clear();
        fields.clear();
        own.clear();
        (line, fields, own)
    }

    /// [`Record::parse`] into the (empty) buffers of a record no longer needed.
    fn parse_with(line: String, mut fields: Vec<Field>, own: Vec<u8>) -> std::result::Result<Record, String> {
        if let Some((compact, key_bits)) = scan::object(&line, &mut fields) {
            let n_line = fields.len();
            let tail = compact && n_line > 0;
            return Ok(Record { line, own, fields, n_line, compact, key_bits, tail, ..Record::default() });
        }
        Self::parse_serde(line)
    }

    /// [`Record::parse`] through serde_json alone (the reference the scanner is tested
    /// against, and the path of every line the scanner does not take).
    fn parse_serde(line: String) -> std::result::Result<Record, String> {
        let mut fields = Vec::with_capacity(16);
        let mut own = Vec::new();
        {
            let entries: Entries = serde_json::from_str(&line).map_err(json_msg)?;
            for (k, raw) in entries.0 {
                let value = Text::Line(offset_in(&line, raw.get()));
                let (key, key_is_json, tag) = match k {
                    Key::Borrowed(s) => (Text::Line(offset_in(&line, s)), false, key_tag(s.as_bytes())),
                    Key::Owned(s) => {
                        let start = own.len();
                        // Keep escaped text so it is written back as valid JSON.
                        serde_json::to_writer(&mut own, &s).map_err(|e| e.to_string())?;
                        (Text::Own(start..own.len()), true, 0)
                    }
                };
                fields.push(Field { key, key_is_json, tag, value });
            }
        }
        let n_line = fields.len();
        Ok(Record { line, own, fields, n_line, key_bits: u64::MAX, ..Record::default() })
    }

    fn bytes<'s>(&'s self, t: &'s Text) -> &'s [u8] {
        match t {
            Text::Line(r) => self.line.as_bytes().get(r.clone()).unwrap_or_default(),
            Text::Own(r) => self.own.get(r.clone()).unwrap_or_default(),
            Text::Static(s) => s.as_bytes(),
        }
    }

    fn text<'s>(&'s self, t: &'s Text) -> &'s str {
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
    fn find(&self, key: &str) -> Option<usize> {
        let kb = key.as_bytes();
        let bit = key_bit(kb);
        if self.key_bits & bit == 0 {
            return None;
        }
        let tag = key_tag(kb);
        // The records of a stream share their layout, so a key is most often where it was
        // in the last record looked at.
        let slot = bit.trailing_zeros() as usize;
        let hint = FIELD_HINTS.with(|h| h[slot].get()) as usize;
        if let Some(f) = self.fields.get(hint)
            && self.key_matches(f, key, tag)
        {
            return Some(hint);
        }
        let i = self.fields.iter().position(|f| self.key_matches(f, key, tag))?;
        if let Ok(h) = u8::try_from(i) {
            FIELD_HINTS.with(|hints| hints[slot].set(h));
        }
        Some(i)
    }

    /// Field names in order.
    pub fn keys(&self) -> impl Iterator<Item = String> + '_ {
        self.fields.iter().map(|f| {
            if f.key_is_json {
                serde_json::from_str::<String>(self.text(&f.key)).unwrap_or_default()
            } else {
                self.text(&f.key).to_owned()
            }
        })
    }

    /// Whether the field is present (even if `null`).
    pub fn has(&self, key: &str) -> bool {
        self.find(key).is_some()
    }

    /// The JSON text of a field as read or set.
    pub fn raw(&self, key: &str) -> Option<&str> {
        self.find(key).map(|i| self.text(&self.fields[i].value))
    }

    /// A field parsed as `T`; `Ok(None)` when absent or `null`.
    pub fn get<T: DeserializeOwned>(&self, key: &str) -> std::result::Result<Option<T>, String> {
        match self.raw(key) {
            None | Some("null") => Ok(None),
            Some(raw) => {
                serde_json::from_str(raw).map(Some).map_err(|e| format!("field `{key}`: {}", json_msg(e)))
            }
        }
    }

    /// A required field parsed as `T`; missing and `null` are errors.
    pub fn req<T: DeserializeOwned>(&self, key: &str) -> std::result::Result<T, String> {
        match self.raw(key) {
            None => Err(format!("missing field `{key}`")),
            Some("null") => Err(format!("field `{key}` is null")),
            Some(raw) => serde_json::from_str(raw).map_err(|e| format!("field `{key}`: {}", json_msg(e))),
        }
    }

    /// Required finite number.
    pub fn f64(&self, key: &str) -> std::result::Result<f64, String> {
        if key == "t"
            && let Some(t) = self.t
        {
            return Ok(t);
        }
        if let Some(x) = self.raw(key).and_then(num) {
            return Ok(x);
        }
        self.req::<f64>(key)
    }

    /// Optional integer (`None` when absent or null), as `get::<i64>`.
    pub fn i64_opt(&self, key: &str) -> std::result::Result<Option<i64>, String> {
        match self.raw(key) {
            None | Some("null") => Ok(None),
            // `-0` is a float to serde_json (an error for i64): only plain integers here.
            Some(raw) if !raw.starts_with("-0") && raw.bytes().all(|c| c.is_ascii_digit() || c == b'-') => {
                match raw.parse::<i64>() {
                    Ok(v) => Ok(Some(v)),
                    Err(_) => self.get::<i64>(key),
                }
            }
            Some(_) => self.get::<i64>(key),
        }
    }

    /// Optional boolean (`None` when absent or null), as `get::<bool>`.
    pub fn bool_opt(&self, key: &str) -> std::result::Result<Option<bool>, String> {
        match self.raw(key) {
            None | Some("null") => Ok(None),
            Some("true") => Ok(Some(true)),
            Some("false") => Ok(Some(false)),
            Some(_) => self.get::<bool>(key),
        }
    }

    /// Required 3-vector.
    pub fn vec3(&self, key: &str) -> std::result::Result<[f64; 3], String> {
        if let Some(v) = self.raw(key).and_then(nums::<3>) {
            return Ok(v);
        }
        self.req::<[f64; 3]>(key).map_err(|e| fix_len_msg(e, key, 3))
    }

    /// Optional 3-vector (`None` when absent or null).
    pub fn vec3_opt(&self, key: &str) -> std::result::Result<Option<[f64; 3]>, String> {
        match self.raw(key) {
            None | Some("null") => return Ok(None),
            Some(raw) => {
                if let Some(v) = nums::<3>(raw) {
                    return Ok(Some(v));
                }
            }
        }
        self.get::<[f64; 3]>(key).map_err(|e| fix_len_msg(e, key, 3))
    }

    /// Required quaternion `[w,x,y,z]`.
    pub fn quat(&self, key: &str) -> std::result::Result<[f64; 4], String> {
        if let Some(v) = self.raw(key).and_then(nums::<4>) {
            return Ok(v);
        }
        self.req::<[f64; 4]>(key).map_err(|e| fix_len_msg(e, key, 4))
    }

    /// Optional quaternion `[w,x,y,z]`.
    pub fn quat_opt(&self, key: &str) -> std::result::Result<Option<[f64; 4]>, String> {
        match self.raw(key) {
            None | Some("null") => return Ok(None),
            Some(raw) => {
                if let Some(v) = nums::<4>(raw) {
                    return Ok(Some(v));
                }
            }
        }
        self.get::<[f64; 4]>(key).map_err(|e| fix_len_msg(e, key, 4))
    }

    /// Where a setter writes `key`'s value: the field's index when it exists, and the
    /// start of the value in `own`. A new field of a record whose set values are its tail
    /// ([`Record::tail`]) is written there as `,"key":` first.
    #[inline(always)]
    fn begin(&mut self, key: &'static str) -> (Option<usize>, usize) {
        if self.own.capacity() == 0 {
            self.own.reserve(OWN_CAPACITY);
        }
        let i = self.find(key);
        match i {
            None if self.tail => {
                self.own.extend_from_slice(b",\"");
                self.own.extend_from_slice(key.as_bytes());
                self.own.extend_from_slice(b"\":");
            }
            Some(i) if i >= self.n_line => self.tail = false,
            _ => {}
        }
        (i, self.own.len())
    }

    /// Give field `i` (or a new field `key`) the value `own[start..]` (after [`Record::begin`]).
    #[inline(always)]
    fn put(&mut self, i: Option<usize>, key: &'static str, start: usize) {
        let value = Text::Own(start..self.own.len());
        if key == "t" {
            self.t = None;
        }
        self.modified = true;
        match i {
            Some(i) => {
                self.replaced |= i < self.n_line;
                if let Some(f) = self.fields.get_mut(i) {
                    f.value = value;
                }
            }
            None => {
                if self.fields.capacity() < 16 {
                    self.fields.reserve(16 - self.fields.len().min(16));
                }
                self.key_bits |= key_bit(key.as_bytes());
                let tag = key_tag(key.as_bytes());
                self.fields.push(Field { key: Text::Static(key), key_is_json: false, tag, value });
            }
        }
    }

    /// Set (add or replace) a field. A replaced field keeps its position; a new one goes
    /// last. Non-finite floats serialise as `null` (unknown), never as invalid JSON.
    pub fn set<T: Serialize + ?Sized>(&mut self, key: &'static str, value: &T) {
        let (i, start) = self.begin(key);
        // Writing into a buffer through serde_json cannot fail for our value types; if a
        // custom Serialize impl fails we store null rather than panic.
        if serde_json::to_writer(&mut self.own, value).is_err() {
            self.own.truncate(start);
            self.own.extend_from_slice(b"null");
        }
        self.put(i, key, start);
    }

    /// [`Record::set`] of a slice of floats, the hot path of every tool's output: the same
    /// bytes as serde_json writes (its own formatter, `null` for a non-finite element),
    /// without a serializer in between.
    pub fn set_f64s(&mut self, key: &'static str, v: &[f64]) {
        let (i, start) = self.begin(key);
        let mut fmt = zmij::Buffer::new();
        self.own.push(b'[');
        for (k, x) in v.iter().enumerate() {
            if k > 0 {
                self.own.push(b',');
            }
            if x.is_finite() {
                self.own.extend_from_slice(fmt.format_finite(*x).as_bytes());
            } else {
                self.own.extend_from_slice(b"null");
            }
        }
        self.own.push(b']');
        self.put(i, key, start);
    }

    /// [`Record::set_f64s`] of an array of up to 4 numbers with −0.0 written as 0.0 (same
    /// value, one spelling). A hot path of `orient` and `zupt`.
    #[inline]
    pub fn set_f64s_pos0(&mut self, key: &'static str, v: &[f64]) {
        // `x + 0.0` writes −0.0 as 0.0.
        let mut a = [0.0; 4];
        let n = v.len().min(4);
        for (d, x) in a.iter_mut().zip(v) {
            *d = x + 0.0;
        }
        self.set_f64s(key, &a[..n]);
    }

    /// [`Record::set_f64s`], or `null` for `None` (as `set` writes an `Option`).
    pub fn set_f64s_opt(&mut self, key: &'static str, v: Option<&[f64]>) {
        match v {
            Some(v) => self.set_f64s(key, v),
            None => self.set_raw(key, "null"),
        }
    }

    /// [`Record::set`] of one float: the bytes serde_json writes (`null` when not finite).
    pub fn set_f64(&mut self, key: &'static str, x: f64) {
        let (i, start) = self.begin(key);
        if x.is_finite() {
            self.own.extend_from_slice(zmij::Buffer::new().format_finite(x).as_bytes());
        } else {
            self.own.extend_from_slice(b"null");
        }
        self.put(i, key, start);
    }

    /// Set a field to raw JSON text that the caller guarantees is valid (e.g. copied from
    /// another record).
    pub fn set_raw(&mut self, key: &'static str, json: &str) {
        let (i, start) = self.begin(key);
        self.own.extend_from_slice(json.as_bytes());
        self.put(i, key, start);
    }

    /// Remove a field (for tools that own it and must not pass a stale value on).
    pub fn remove(&mut self, key: &str) {
        if let Some(i) = self.find(key) {
            self.fields.remove(i);
            if i < self.n_line {
                self.n_line -= 1;
            }
            self.modified = true;
            self.replaced = true;
            self.tail = false;
            self.t = None;
        }
    }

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
        if !self.modified && !line.is_empty() {
            out.extend_from_slice(line.as_bytes());
            out.push(b'\n');
            return;
        }
        // Fields only appended to a compact line: the line up to its closing brace, then the
        // new fields (the same bytes as rebuilding it field by field).
        if self.tail && self.compact && !self.replaced && line.len() >= 2 {
            out.extend_from_slice(&line.as_bytes()[..line.len() - 1]);
            out.extend_from_slice(&self.own);
            out.extend_from_slice(b"}\n");
            return;
        }
        if self.compact && !self.replaced && line.len() >= 2 {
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

fn fix_len_msg(e: String, key: &str, n: usize) -> String {
    if e.contains("invalid length") || e.contains("trailing characters") || e.contains("expected") {
        format!("field `{key}` must be an array of {n} numbers")
    } else {
        e
    }
}

/// serde_json messages end with " at line 1 column N": our lines are records, so keep the
/// column only.
fn json_msg(e: serde_json::Error) -> String {
    let s = e.to_string();
    let s = match s.rfind(" at line ") {
        Some(i) => format!("{} (column {})", &s[..i], e.column()),
        None => s,
    };
    match e.classify() {
        serde_json::error::Category::Syntax | serde_json::error::Category::Eof => {
            format!("invalid JSON: {s}")
        }
        _ => s,
    }
}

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
    /// per record. At most [`SPARE_RECORDS`] are kept.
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

#[cfg(test)]
mod tests {
    use super::*;

    fn read(s: &str) -> Result<Vec<Record>> {
        Reader::new(s.as_bytes(), "in").read_all()
    }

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

    #[test]
    fn typed_accessors() {
        let r = Record::parse(r#"{"t":1,"acc":[1,2,3],"mag":null,"v":[1,2]}"#.into()).unwrap();
        assert_eq!(r.f64("t").unwrap(), 1.0);
        assert_eq!(r.vec3("acc").unwrap(), [1.0, 2.0, 3.0]);
        assert_eq!(r.vec3_opt("mag").unwrap(), None);
        assert_eq!(r.vec3_opt("gyr").unwrap(), None);
        assert_eq!(r.vec3("gyr").unwrap_err(), "missing field `gyr`");
        assert_eq!(r.vec3("mag").unwrap_err(), "field `mag` is null");
        assert_eq!(r.vec3("v").unwrap_err(), "field `v` must be an array of 3 numbers");
        assert!(r.f64("acc").unwrap_err().starts_with("field `acc`: invalid type"));
    }

    #[test]
    fn non_finite_values_become_null() {
        let mut r = Record::new();
        r.set("t", &1.0);
        r.set("x", &[f64::NAN, 1.0, f64::INFINITY]);
        assert_eq!(r.to_json_line(), r#"{"t":1.0,"x":[null,1.0,null]}"#);
    }

    #[test]
    fn the_checked_time_follows_set_and_remove() {
        let mut r = read("{\"t\":0.5,\"x\":1}\n").unwrap().remove(0);
        assert_eq!(r.f64("t").unwrap(), 0.5);
        r.set("t", &2.0);
        assert_eq!(r.f64("t").unwrap(), 2.0);
        r.remove("t");
        assert_eq!(r.f64("t").unwrap_err(), "missing field `t`");
    }

    #[test]
    fn remove_drops_a_field() {
        let mut r = Record::parse(r#"{"t":1,"old":2,"z":3}"#.into()).unwrap();
        r.remove("old");
        assert_eq!(r.to_json_line(), r#"{"t":1,"z":3}"#);
    }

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

    /// The scanner and serde_json agree: same fields and values, same output after a field
    /// is appended or replaced, same typed values and errors.
    fn same_as_serde(line: &str) {
        let slow = Record::parse_serde(line.to_owned());
        let fast = Record::parse(line.to_owned());
        match (&fast, &slow) {
            (Ok(f), Ok(s)) => {
                assert_eq!(f.keys().collect::<Vec<_>>(), s.keys().collect::<Vec<_>>(), "{line}");
                assert_eq!(f.to_json_line(), s.to_json_line(), "{line}");
                for k in s.keys() {
                    assert_eq!(f.raw(&k), s.raw(&k), "{line}");
                    let (a, b) = (f.f64(&k).map(f64::to_bits), s.req::<f64>(&k).map(f64::to_bits));
                    assert_eq!(a, b, "{line} {k}");
                    assert_eq!(f.vec3_opt(&k), s.get::<[f64; 3]>(&k).map_err(|e| fix_len_msg(e, &k, 3)));
                    assert_eq!(f.vec3(&k), s.req::<[f64; 3]>(&k).map_err(|e| fix_len_msg(e, &k, 3)));
                    assert_eq!(f.quat_opt(&k), s.get::<[f64; 4]>(&k).map_err(|e| fix_len_msg(e, &k, 4)));
                    assert_eq!(f.i64_opt(&k), s.get::<i64>(&k), "{line} {k}");
                    assert_eq!(f.bool_opt(&k), s.get::<bool>(&k), "{line} {k}");
                }
                for key in ["new", "t"] {
                    let (mut f, mut s) = (f.clone(), s.clone());
                    f.set(key, &[1.5, -0.0]);
                    s.set(key, &[1.5, -0.0]);
                    f.set_raw("z", "null");
                    s.set_raw("z", "null");
                    assert_eq!(f.to_json_line(), s.to_json_line(), "{line}");
                }
            }
            (Err(f), Err(s)) => assert_eq!(f, s, "{line}"),
            _ => panic!("{line}: fast {fast:?} slow {slow:?}"),
        }
    }

    #[test]
    fn scanner_agrees_with_serde_on_edge_cases() {
        for line in [
            r#"{"t":0.5,"acc":[1,2,3],"gyr":[ 1 , -2.5e-3 ,3E2 ],"n":null,"b":true,"s":"x y"}"#,
            r#"{}"#,
            r#" { } "#,
            r#"{ "t" : 1 , "a" : [1, 2, 3] }"#,
            r#"{"t":1,"m":{"O":[1,2,3],"X":null,"Y":{"a":[]}}}"#,
            r#"{"t":1,"t":2}"#,
            r#"{"t":01}"#,
            r#"{"t":1.}"#,
            r#"{"t":-}"#,
            r#"{"t":1e999}"#,
            r#"{"t":1e-400}"#,
            r#"{"t":123456789012345678901234567890}"#,
            r#"{"t":-0,"k":-0.0,"i":-5,"j":9223372036854775808}"#,
            r#"{"t":1,"s":"a\"b"}"#,
            r#"{"k\"ey":1,"t":2}"#,
            r#"{"t":1,}"#,
            r#"{"t":1}x"#,
            r#"{"t":nul}"#,
            r#"{"t":[1,2,]}"#,
            r#"{"t":"é ü \u00e9"}"#,
            r#"{"t":1,"s":"a\tb"}"#,
            "{\"t\":1,\"s\":\"a\tb\"}",
            "{\"t\":1\t}",
            r#"{"t":[[1],2,3],"q":[1,2,3,4],"v":[1,2]}"#,
            r#"{"t":1.0e+05,"task":3,"phase":0,"gap":false,"x":1.5}"#,
            r#"[1,2]"#,
            r#"{"a":"#,
            // A key that starts as the last line's key at the same place but goes on.
            r#"{"a":1}"#,
            r#"{"ab:1,"c":2}"#,
            r#"{"a":1}"#,
            r#"{"a"}"#,
        ] {
            same_as_serde(line);
        }
        // The usual record takes the fast path and its appended-only write.
        let r = Record::parse(r#"{"t":0.5,"acc":[1,2,3],"m":{"O":null}}"#.into()).unwrap();
        assert!(r.compact && r.n_line == 3 && r.own.is_empty());
        assert!(!Record::parse(r#"{"t":0.5, "acc":[1,2,3]}"#.into()).unwrap().compact);
        let deep = format!("{{\"t\":{}1{}}}", "[".repeat(40), "]".repeat(40));
        same_as_serde(&deep);
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(3000))]
        #[test]
        fn scanner_agrees_with_serde(s in "\\{(\\\"[a-z\\\\\"]{0,3}\\\":[ ]?(-?[0-9]{1,4}(\\.[0-9]{0,3})?([eE][+-]?[0-9]{0,3})?|null|true|\\[[0-9., e-]{0,12}\\]|\\{\\}|\\\"[a-z ]{0,3}\\\")[ ]?,?){0,4}\\}[ ]?") {
            same_as_serde(&s);
        }

        #[test]
        fn scanner_agrees_with_serde_on_any_text(s in "[{}\\[\\]\\\":,0-9a-z.eE+\\- ]{0,24}") {
            same_as_serde(&s);
        }

        /// Lines whose keys share prefixes and positions with the line before (the scanner
        /// checks a key against the last line's key at the same place first).
        #[test]
        fn scanner_agrees_with_serde_line_after_line(
            lines in proptest::collection::vec(proptest::collection::vec((0..7usize, 0..3usize), 0..5), 1..6),
        ) {
            const KEYS: [&str; 7] = ["t", "ac", "acc", "a", "acc\\\"", "x\\u0041", "t2"];
            const VALUES: [&str; 3] = ["1", "[1.5,-2]", "{\"O\":[1,2,3]}"];
            for fields in lines {
                let body: Vec<String> = fields.iter().map(|&(k, v)| format!("\"{}\":{}", KEYS[k], VALUES[v])).collect();
                same_as_serde(&format!("{{{}}}", body.join(",")));
            }
        }

        #[test]
        fn arbitrary_lines_never_panic(s in "\\PC{0,80}") {
            let _ = read(&s);
        }

        #[test]
        fn numbers_round_trip_exactly(x in proptest::num::f64::NORMAL) {
            let mut r = Record::new();
            r.set("t", &x);
            let back = Record::parse(r.to_json_line()).unwrap();
            proptest::prop_assert_eq!(back.f64("t").unwrap().to_bits(), x.to_bits());
        }

        #[test]
        fn set_f64s_writes_what_serde_writes(v in proptest::collection::vec(proptest::num::f64::ANY, 0..6)) {
            let line = r#"{"t":1,"x":[0]}"#.to_owned();
            let (mut a, mut b) = (Record::parse(line.clone()).unwrap(), Record::parse(line).unwrap());
            a.set("x", v.as_slice());
            b.set_f64s("x", &v);
            a.set("y", v.as_slice());
            b.set_f64s("y", &v);
            let first = v.first().copied();
            a.set("z", &first.map(|x| [x]));
            b.set_f64s_opt("z", first.as_ref().map(std::slice::from_ref));
            a.set("t", &first.unwrap_or(f64::NAN));
            b.set_f64("t", first.unwrap_or(f64::NAN));
            proptest::prop_assert_eq!(a.to_json_line(), b.to_json_line());
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(500))]

        /// Any sequence of sets and removes on a line, against a model: the list of
        /// (key, value text) in order, written out by hand.
        #[test]
        fn sets_and_removes_write_what_the_model_writes(
            line in proptest::sample::select(vec![
                r#"{"t":1,"a":[1,2]}"#, r#"{ "t": 1, "a": [1, 2] }"#, "{}", r#"{"t":1,"a\u0062":2}"#,
                r#"{"t":1,"a":[1,2],"b":{"x":[3]},"c":null,"d":"s"}"#,
            ]),
            ops in proptest::collection::vec((0..6usize, 0..6usize, -3.0..3.0f64), 0..8),
        ) {
            const KEYS: [&str; 6] = ["t", "a", "b", "d", "new1", "new2"];
            let mut rec = Record::parse(line.to_owned()).unwrap();
            let mut model: Vec<(String, String)> = rec.keys().zip(rec.fields.iter().map(|f| rec.text(&f.value).to_owned())).collect();
            for (op, k, x) in ops {
                let key = KEYS[k];
                let text = match op {
                    0 => { rec.set_f64s(key, &[x, 1.0]); format!("[{},1.0]", zmij::Buffer::new().format_finite(x)) }
                    1 => { rec.set_f64(key, x); zmij::Buffer::new().format_finite(x).to_owned() }
                    2 => { rec.set_raw(key, "null"); "null".to_owned() }
                    3 => { rec.set(key, &(x > 0.0)); (x > 0.0).to_string() }
                    4 => { rec.remove(key); model.retain(|(m, _)| m != key); continue; }
                    _ => {
                        // A copy into a record whose buffers hold more is the same record.
                        let mut c = Record::parse(r#"{"zz":[1,2,3,4,5,6,7,8,9],"y":1,"x":2,"w":3,"v":4}"#.into()).unwrap();
                        c.set_f64s("q", &[x; 4]);
                        c.clone_from(&rec);
                        rec = c;
                        continue;
                    }
                };
                match model.iter_mut().find(|(m, _)| m == key) {
                    Some(e) => e.1 = text,
                    None => model.push((key.to_owned(), text)),
                }
            }
            let got = rec.to_json_line();
            let back = Record::parse(got.clone()).unwrap();
            let want: Vec<(String, String)> = back.keys().zip(back.fields.iter().map(|f| back.text(&f.value).to_owned())).collect();
            proptest::prop_assert_eq!(&want, &model, "{}", got);
            // A compact line stays compact, field for field.
            if rec.compact {
                let fields: Vec<String> = model.iter().map(|(k, v)| format!("\"{k}\":{v}")).collect();
                proptest::prop_assert_eq!(&got, &format!("{{{}}}", fields.join(",")));
            }
            if !rec.modified {
                proptest::prop_assert_eq!(got, line.trim());
            }
        }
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

    #[test]
    fn a_compact_line_gets_its_new_fields_appended_byte_for_byte() {
        let mut r = Record::parse(r#"{"t":1,"a":[1,2]}"#.into()).unwrap();
        r.set_f64s("b", &[0.5, f64::NAN]);
        r.set_f64("c", 2.0);
        assert_eq!(r.to_json_line(), r#"{"t":1,"a":[1,2],"b":[0.5,null],"c":2.0}"#);
        r.set_f64("b", 3.0);
        assert_eq!(r.to_json_line(), r#"{"t":1,"a":[1,2],"b":3.0,"c":2.0}"#);
    }

    #[test]
    fn digit_runs_are_found_eight_bytes_at_a_time() {
        // Every byte value at every position of a 19-byte run of digits, against the
        // byte-by-byte definition.
        let naive = |b: &[u8], j: usize| j + b[j..].iter().take_while(|c| c.is_ascii_digit()).count();
        for pos in 0..19 {
            for c in 0..=255u8 {
                let mut b = b"1234567890123456789".to_vec();
                b[pos] = c;
                for start in [0, 1, 5] {
                    assert_eq!(scan::digits(&b, start), naive(&b, start), "byte {c} at {pos} from {start}");
                }
            }
        }
        assert_eq!(scan::digits(b"", 0), 0);
        assert_eq!(scan::digits(b"12", 2), 2);
    }
}

/// Bodies of the `imutraj-stream` subcommands.
pub mod tools {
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
}
