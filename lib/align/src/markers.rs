//! The wanted markers of one mocap frame's `markers` object, and the `[n, n, n]` fast path
//! of the IMU's vectors.
//!
//! A scanner of its own beside `imutraj_core::stream`'s, because mocap files carry many
//! markers a frame of which vicon-align wants three or four: this one skips the others
//! unparsed and reads the wanted ones in one scan, without building a record. Going through
//! the core's public record API instead (`Record::parse` of the object, then `raw`/`vec3`
//! per marker, and `Record::vec3` for the IMU's vectors) cost 16 % more CPU time on
//! `bench/align.sh`'s input (issue 22: best of 4, 2.84 s against 2.44 s), over the 3 %
//! allowed. It never decides an error: anything outside its narrow syntax goes to the
//! record parser or serde_json, which give the message.

use imutraj_core::stream::Record;

/// Whether a marker's key was present in a frame, and its position (null = occluded).
type MarkerSeen = (bool, Option<[f64; 3]>);

/// The wanted markers of one `markers` object: (present, position) per name, in the order
/// of `names`; other markers are skipped unparsed.
pub(crate) fn parse_markers(raw: &str, names: &[String]) -> std::result::Result<Vec<MarkerSeen>, String> {
    // Fast path: the object through the record scanner, each wanted marker `null` or three
    // finite numbers; anything else (and every error) goes through serde_json below.
    if raw == "null" {
        return Ok(vec![(false, None); names.len()]);
    }
    if let Some(v) = parse_markers_flat(raw, names) {
        return Ok(v);
    }
    if raw.starts_with('{')
        && let Ok(obj) = Record::parse(raw.to_owned())
    {
        let mut out = Vec::with_capacity(names.len());
        for n in names {
            match obj.raw(n) {
                None => out.push((false, None)),
                Some("null") => out.push((true, None)),
                Some(_) => match obj.vec3(n) {
                    Ok(v) => out.push((true, Some(v))),
                    Err(_) => break,
                },
            }
        }
        if out.len() == names.len() {
            return Ok(out);
        }
    }
    parse_markers_serde(raw, names)
}

/// The common case in one scan, without building a record: a flat object whose members
/// are `"name": [n, n, n]` or `"name": null` (keys without escapes, numbers in strict JSON
/// syntax, each wanted name at most once, other members `null` or a flat array). Anything
/// else is `None` and goes the general way, so this path never decides an error.
fn parse_markers_flat(raw: &str, names: &[String]) -> Option<Vec<MarkerSeen>> {
    let b = raw.as_bytes();
    let ws = |i: &mut usize| skip_ws(b, i);
    let mut i = 0;
    ws(&mut i);
    if b.get(i) != Some(&b'{') {
        return None;
    }
    i += 1;
    ws(&mut i);
    let mut out = vec![(false, None); names.len()];
    if b.get(i) == Some(&b'}') {
        i += 1;
    } else {
        loop {
            if b.get(i) != Some(&b'"') {
                return None;
            }
            let ks = i + 1;
            let ke = ks + b.get(ks..)?.iter().position(|&c| c == b'"' || c == b'\\' || c < 0x20)?;
            if b.get(ke) != Some(&b'"') {
                return None;
            }
            let key = raw.get(ks..ke)?;
            i = ke + 1;
            ws(&mut i);
            if b.get(i) != Some(&b':') {
                return None;
            }
            i += 1;
            ws(&mut i);
            let slot = names.iter().position(|n| n == key);
            if slot.is_some_and(|k| out[k].0) {
                return None;
            }
            let val = if b.get(i..i + 4) == Some(b"null") {
                i += 4;
                None
            } else if b.get(i) == Some(&b'[') {
                i += 1;
                match slot {
                    Some(_) => Some(three_numbers(b, &mut i)?),
                    None => {
                        skip_flat_array(b, &mut i)?;
                        None
                    }
                }
            } else {
                return None;
            };
            if let Some(k) = slot {
                out[k] = (true, val);
            }
            ws(&mut i);
            match b.get(i) {
                Some(b',') => {
                    i += 1;
                    ws(&mut i);
                }
                Some(b'}') => {
                    i += 1;
                    break;
                }
                _ => return None,
            }
        }
    }
    ws(&mut i);
    (i == b.len()).then_some(out)
}

/// A field's text `[n,n,n]` (JSON numbers, finite) as [`Record::vec3`] reads it, in one
/// scan; `None` = anything else (then `Record::vec3` decides, with its error message).
pub(crate) fn vec3_text(raw: &str) -> Option<[f64; 3]> {
    let b = raw.as_bytes();
    if b.first() != Some(&b'[') {
        return None;
    }
    let mut i = 1;
    let v = three_numbers(b, &mut i)?;
    (i == b.len()).then_some(v)
}

fn skip_ws(b: &[u8], i: &mut usize) {
    while b.get(*i).is_some_and(|c| matches!(c, b' ' | b'\t' | b'\n' | b'\r')) {
        *i += 1;
    }
}

/// After `[`: `n, n, n]` (JSON numbers, finite); `i` ends after the `]`.
fn three_numbers(b: &[u8], i: &mut usize) -> Option<[f64; 3]> {
    let mut v = [0.0; 3];
    for (k, x) in v.iter_mut().enumerate() {
        skip_ws(b, i);
        *x = imutraj_core::number::json_number(b, i)?;
        skip_ws(b, i);
        let want = if k < 2 { b',' } else { b']' };
        if b.get(*i) != Some(&want) {
            return None;
        }
        *i += 1;
    }
    Some(v)
}

/// After `[`: a flat array of numbers and `null`/`true`/`false`; `i` ends after the `]`.
fn skip_flat_array(b: &[u8], i: &mut usize) -> Option<()> {
    skip_ws(b, i);
    if b.get(*i) == Some(&b']') {
        *i += 1;
        return Some(());
    }
    loop {
        skip_ws(b, i);
        if let Some(w) =
            [&b"null"[..], b"true", b"false"].into_iter().find(|w| b.get(*i..*i + w.len()) == Some(*w))
        {
            *i += w.len();
        } else {
            imutraj_core::number::json_number(b, i)?;
        }
        skip_ws(b, i);
        match b.get(*i) {
            Some(b',') => *i += 1,
            Some(b']') => {
                *i += 1;
                return Some(());
            }
            _ => return None,
        }
    }
}

/// The general way, through serde_json (the error messages of every malformed object).
fn parse_markers_serde(raw: &str, names: &[String]) -> std::result::Result<Vec<MarkerSeen>, String> {
    use serde::de::{DeserializeSeed, Deserializer, IgnoredAny, MapAccess, Visitor};
    struct KeyIdx<'a>(&'a [String]);
    impl<'de> DeserializeSeed<'de> for KeyIdx<'_> {
        type Value = Option<usize>;
        fn deserialize<D: Deserializer<'de>>(self, d: D) -> std::result::Result<Option<usize>, D::Error> {
            d.deserialize_str(self)
        }
    }
    impl<'de> Visitor<'de> for KeyIdx<'_> {
        type Value = Option<usize>;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("a marker name")
        }
        fn visit_str<E: serde::de::Error>(self, v: &str) -> std::result::Result<Option<usize>, E> {
            Ok(self.0.iter().position(|n| n == v))
        }
    }
    struct Markers<'a>(&'a [String]);
    impl<'de> Visitor<'de> for Markers<'_> {
        type Value = Vec<MarkerSeen>;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("an object of markers")
        }
        fn visit_unit<E: serde::de::Error>(self) -> std::result::Result<Self::Value, E> {
            Ok(vec![(false, None); self.0.len()])
        }
        fn visit_map<A: MapAccess<'de>>(self, mut m: A) -> std::result::Result<Self::Value, A::Error> {
            let mut out = vec![(false, None); self.0.len()];
            while let Some(k) = m.next_key_seed(KeyIdx(self.0))? {
                match k {
                    Some(i) => out[i] = (true, m.next_value::<Option<[f64; 3]>>()?),
                    None => {
                        m.next_value::<IgnoredAny>()?;
                    }
                }
            }
            Ok(out)
        }
    }
    let mut de = serde_json::Deserializer::from_str(raw);
    let v = de.deserialize_any(Markers(names)).map_err(|e| {
        let s = e.to_string();
        s.rsplit_once(" at line ").map(|(m, _)| m.to_owned()).unwrap_or(s)
    })?;
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn markers_fast_path_agrees_with_serde() {
        let names: Vec<String> = ["O", "X", "Y"].iter().map(|s| s.to_string()).collect();
        for raw in [
            r#"{"O":[1,2,3],"X":null,"Z":[1],"Y":[0.5,-1e-3,2E2]}"#,
            r#"{"O":[1,2,3]}"#,
            r#"{"O":[1,2],"X":null}"#,
            r#"{"O":"a"}"#,
            r#"{"O":[1,2,3],"O":[4,5,6]}"#,
            r#"{"O":[1e999,2,3]}"#,
            r#"{ "O" : [1, 2, 3] , "X":[1,2,3],"Y":[1,2,3]}"#,
            r#"{"OA":[1,2,3],"X":[1,2,3]}"#,
            "null",
            "[1,2,3]",
            "{}",
            " { } ",
            r#"{"O":[01,2,3]}"#,
            r#"{"O":[1.,2,3]}"#,
            r#"{"O":[1,2,3],}"#,
            r#"{"O":[1,2,3] "X":null}"#,
            r#"{"O":[-0.5e-3,2E+2,0.25e1],"X":null,"Y":[1,2,3]}"#,
            r#"{"O":[1,2,3,4]}"#,
            r#"{"O":[1,,3]}"#,
            r#"{"O":[-,2,3]}"#,
            r#"{"O":[1e,2,3]}"#,
            r#"{"O":[.5,2,3]}"#,
            r#"{"O\u0041":[1,2,3]}"#,
            r#"{"Z":[[1]],"O":[1,2,3]}"#,
            r#"{"Z":{"a":1},"O":[1,2,3]}"#,
            r#"{"Z":[1,"a"],"O":[1,2,3]}"#,
            r#"{"Z":[],"O":[1,2,3]}"#,
            r#"{"Z":[1,,2],"O":[1,2,3]}"#,
            r#"{"Z":[1, null,true ,false],"O":[1,2,3]}"#,
            r#"{"Z":[ ],"O":[1,2,3]}"#,
            r#"{"O":null,"O":[1,2,3]}"#,
            r#"{"O":nul}"#,
            r#"{"O":[1,2,3]}x"#,
            r#"{"O":[1,2,3]"#,
            r#"{"O":[1,2,3"#,
            "{\"O\":[1,2,3]}\u{00e9}",
        ] {
            let serde = parse_markers_serde(raw, &names);
            assert_eq!(parse_markers(raw, &names), serde, "{raw}");
            // The one-scan path either agrees with serde or declines.
            if let Some(v) = parse_markers_flat(raw, &names) {
                assert_eq!(Ok(v), serde, "flat: {raw}");
            }
        }
        assert!(parse_markers_flat(r#"{"O":[1,2,3],"X":null,"Y":[4,5,6],"A":[7,8,9]}"#, &names).is_some());
    }
}
