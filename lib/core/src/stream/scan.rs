//! The fast path of [`super::Record::parse`]: a strict scanner for the usual shape of a record, a
//! JSON object whose keys have no escape sequence. It accepts only text that serde_json
//! accepts too, with the same fields; anything else (escapes, deep nesting, long numbers,
//! duplicate keys, invalid JSON) returns `None` and serde_json parses the line, so every
//! error message stays serde_json's.

use super::record::{Field, Text, key_bit, key_tag};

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
/// [`key_tag`] and [`key_bit`]: the records of a stream share their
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
/// The second value is the key filter of the fields ([`key_bit`]).
pub(super) fn object(line: &str, fields: &mut Vec<Field>) -> Option<(bool, u64)> {
    LAYOUT.with_borrow_mut(|layout| object_with(line, fields, layout))
}

fn object_with(line: &str, fields: &mut Vec<Field>, layout: &mut Layout) -> Option<(bool, u64)> {
    let mut s = S { b: line.as_bytes(), i: 0 };
    s.ws();
    s.eat(b'{')?;
    let mut compact = !s.ws();
    // Keys seen, by their [`key_bit`]: only a repeat is compared in full.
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
                    let (tag, bit) = (key_tag(key), key_bit(key));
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stream::Record;
    use crate::stream::fallback;
    use crate::stream::get::fix_len_msg;

    /// The scanner and serde_json agree: same fields and values, same output after a field
    /// is appended or replaced, same typed values and errors.
    fn same_as_serde(line: &str) {
        let slow = fallback::parse(line.to_owned());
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
                    assert_eq!(digits(&b, start), naive(&b, start), "byte {c} at {pos} from {start}");
                }
            }
        }
        assert_eq!(digits(b"", 0), 0);
        assert_eq!(digits(b"12", 2), 2);
    }
}
