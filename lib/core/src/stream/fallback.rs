//! The serde_json parse of a line: the reference the scanner is tested against, and the
//! path of every line the scanner does not take (escaped keys, whitespace, invalid JSON),
//! so every error message is serde_json's. Map entries borrow from the line; a duplicate
//! key is an error, as serde_json's own structs make it.

use std::ops::Range;

use serde::de::{self, MapAccess, Visitor};
use serde::{Deserialize, Deserializer};
use serde_json::value::RawValue;

use super::record::{Field, Record, Text, key_tag};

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

/// [`Record::parse`] through serde_json alone.
pub(super) fn parse(line: String) -> std::result::Result<Record, String> {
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

/// serde_json messages end with " at line 1 column N": our lines are records, so keep the
/// column only.
pub(super) fn json_msg(e: serde_json::Error) -> String {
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
