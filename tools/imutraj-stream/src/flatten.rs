//! Flattening a record into named scalar cells, the shape a CSV row or a MATLAB column
//! needs.
//!
//! A field's JSON text (as the shared reader kept it, [`imutraj_core::stream::Record::raw`])
//! is walked here rather than parsed with serde_json, so that a number comes out as the
//! exact text it had in the input (`2.50` stays `2.50`, `1e-3` stays `1e-3`): an export
//! must not round or reformat what a tool wrote. The text was already validated as JSON
//! by the reader, so the walker only has to find the tokens; it still fails cleanly (never
//! panics) on text that is not JSON.
//!
//! Names (docs/imutraj-stream.md "Columns"): a top-level scalar keeps its key; an array
//! of 3 elements gets the suffixes `_x _y _z` (the schema's vectors); an array of 4 under a
//! name that is `q` or ends in `_q` gets `_w _x _y _z` (the schema's `[w, x, y, z]`
//! quaternions, docs/schema.md "Quaternions"); any other array `_1 … _n`; an object member
//! `_<key>` (so `markers.O` gives `markers_O_x …`). Nesting repeats the rule.

/// One scalar value of a flattened record.
#[derive(Debug, Clone, PartialEq)]
pub enum Leaf<'a> {
    /// A number, as its exact text in the input.
    Num(&'a str),
    Bool(bool),
    /// A string, unescaped.
    Str(String),
    /// `null`: the cell of `name` is empty, but `null` in place of a vector or an object
    /// makes no column of its own when its members have columns (see [`crate::columns`]).
    Null,
}

/// Calls `out(name, leaf)` for every scalar of the value `raw` (JSON text) of field `key`,
/// in the order of the text.
pub fn leaves<'a>(
    key: &str,
    raw: &'a str,
    out: &mut dyn FnMut(&str, Leaf<'a>) -> Result<(), String>,
) -> Result<(), String> {
    let mut name = key.to_owned();
    let mut w = Walker { s: raw, b: raw.as_bytes(), i: 0 };
    w.ws();
    w.value(&mut name, out)?;
    w.ws();
    if w.i != w.b.len() {
        return Err(w.bad());
    }
    Ok(())
}

/// The suffix of element `i` (0-based) of an array of `n` elements under `name`.
fn suffix(name: &str, i: usize, n: usize) -> String {
    const XYZ: [&str; 3] = ["x", "y", "z"];
    const WXYZ: [&str; 4] = ["w", "x", "y", "z"];
    let quat = name == "q" || name.ends_with("_q");
    match (n, XYZ.get(i), WXYZ.get(i)) {
        (3, Some(s), _) => (*s).to_owned(),
        (4, _, Some(s)) if quat => (*s).to_owned(),
        _ => (i + 1).to_string(),
    }
}

struct Walker<'a> {
    s: &'a str,
    b: &'a [u8],
    i: usize,
}

impl<'a> Walker<'a> {
    fn bad(&self) -> String {
        format!("not JSON at byte {} of a field", self.i + 1)
    }
    fn peek(&self) -> Option<u8> {
        self.b.get(self.i).copied()
    }
    fn ws(&mut self) {
        while matches!(self.peek(), Some(b' ' | b'\t' | b'\n' | b'\r')) {
            self.i += 1;
        }
    }
    fn eat(&mut self, c: u8) -> Result<(), String> {
        if self.peek() == Some(c) {
            self.i += 1;
            Ok(())
        } else {
            Err(self.bad())
        }
    }
    /// A string token (at `"`), unescaped.
    fn string(&mut self) -> Result<String, String> {
        let start = self.i;
        self.eat(b'"')?;
        loop {
            match self.peek() {
                None => return Err(self.bad()),
                Some(b'"') => break,
                Some(b'\\') => self.i += 2,
                Some(_) => self.i += 1,
            }
        }
        self.i += 1;
        let tok = self.s.get(start..self.i).ok_or_else(|| self.bad())?;
        serde_json::from_str::<String>(tok).map_err(|e| format!("bad string in a field: {e}"))
    }
    /// Skip one value; its end.
    fn skip(&mut self) -> Result<(), String> {
        match self.peek() {
            Some(b'"') => self.string().map(drop),
            Some(b'[' | b'{') => {
                let mut depth = 0usize;
                loop {
                    match self.peek() {
                        None => return Err(self.bad()),
                        Some(b'"') => {
                            self.string()?;
                            continue;
                        }
                        Some(b'[' | b'{') => depth += 1,
                        Some(b']' | b'}') => {
                            depth -= 1;
                            if depth == 0 {
                                self.i += 1;
                                return Ok(());
                            }
                        }
                        Some(_) => {}
                    }
                    self.i += 1;
                }
            }
            _ => self.scalar().map(drop),
        }
    }
    /// A number or literal.
    fn scalar(&mut self) -> Result<Leaf<'a>, String> {
        let start = self.i;
        while matches!(self.peek(), Some(b'-' | b'+' | b'.' | b'e' | b'E' | b'0'..=b'9' | b'a'..=b'z')) {
            self.i += 1;
        }
        match self.s.get(start..self.i) {
            Some("true") => Ok(Leaf::Bool(true)),
            Some("false") => Ok(Leaf::Bool(false)),
            Some("null") => Ok(Leaf::Null),
            Some(t) if t.starts_with(|c: char| c == '-' || c.is_ascii_digit()) => Ok(Leaf::Num(t)),
            _ => Err(format!("not JSON at byte {} of a field", start + 1)),
        }
    }
    fn value(
        &mut self,
        name: &mut String,
        out: &mut dyn FnMut(&str, Leaf<'a>) -> Result<(), String>,
    ) -> Result<(), String> {
        let base = name.len();
        match self.peek() {
            Some(b'"') => {
                let s = self.string()?;
                out(name, Leaf::Str(s))
            }
            Some(b'[') => {
                // Element spans first: the suffixes depend on the array's length.
                self.i += 1;
                let mut spans = Vec::new();
                self.ws();
                if self.peek() == Some(b']') {
                    self.i += 1;
                    return Ok(());
                }
                loop {
                    self.ws();
                    let s = self.i;
                    self.skip()?;
                    spans.push(s);
                    self.ws();
                    match self.peek() {
                        Some(b',') => self.i += 1,
                        Some(b']') => break,
                        _ => return Err(self.bad()),
                    }
                }
                let end = self.i + 1;
                let n = spans.len();
                for (k, &s) in spans.iter().enumerate() {
                    let sfx = suffix(&name[..base], k, n);
                    name.push('_');
                    name.push_str(&sfx);
                    self.i = s;
                    self.value(name, out)?;
                    name.truncate(base);
                }
                self.i = end;
                Ok(())
            }
            Some(b'{') => {
                self.i += 1;
                self.ws();
                if self.peek() == Some(b'}') {
                    self.i += 1;
                    return Ok(());
                }
                loop {
                    self.ws();
                    let k = self.string()?;
                    self.ws();
                    self.eat(b':')?;
                    self.ws();
                    name.push('_');
                    name.push_str(&k);
                    self.value(name, out)?;
                    name.truncate(base);
                    self.ws();
                    match self.peek() {
                        Some(b',') => self.i += 1,
                        Some(b'}') => {
                            self.i += 1;
                            return Ok(());
                        }
                        _ => return Err(self.bad()),
                    }
                }
            }
            _ => {
                let leaf = self.scalar()?;
                out(name, leaf)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flat(key: &str, raw: &str) -> Vec<(String, Leaf<'static>)> {
        let raw: &'static str = Box::leak(raw.to_owned().into_boxed_str());
        let mut v = Vec::new();
        leaves(key, raw, &mut |n, l| {
            v.push((n.to_owned(), l));
            Ok(())
        })
        .unwrap();
        v
    }

    fn names<'a>(v: &'a [(String, Leaf<'static>)]) -> Vec<&'a str> {
        v.iter().map(|(n, _)| n.as_str()).collect()
    }

    #[test]
    fn vectors_get_xyz_and_keep_their_number_text() {
        let v = flat("pos_opt", "[0.10, -2.50e-3,1E+2]");
        assert_eq!(names(&v), ["pos_opt_x", "pos_opt_y", "pos_opt_z"]);
        assert_eq!(v[0].1, Leaf::Num("0.10"));
        assert_eq!(v[1].1, Leaf::Num("-2.50e-3"));
        assert_eq!(v[2].1, Leaf::Num("1E+2"));
    }

    #[test]
    fn quaternions_get_wxyz_only_under_a_quaternion_name() {
        assert_eq!(names(&flat("q", "[1,0,0,0]")), ["q_w", "q_x", "q_y", "q_z"]);
        assert_eq!(names(&flat("ref_q", "[1,0,0,0]")), ["ref_q_w", "ref_q_x", "ref_q_y", "ref_q_z"]);
        // Four elements under another name, or a "q" that is not a whole word: numbered.
        assert_eq!(names(&flat("sq", "[1,0,0,0]")), ["sq_1", "sq_2", "sq_3", "sq_4"]);
        assert_eq!(names(&flat("a", "[5,6]")), ["a_1", "a_2"]);
        assert!(flat("empty", "[]").is_empty());
    }

    #[test]
    fn nulls_nested_objects_and_strings() {
        let v = flat("markers", r#"{"O":[1,2,3],"X":null,"odd key":{"n":[true,false]}}"#);
        assert_eq!(
            names(&v),
            [
                "markers_O_x",
                "markers_O_y",
                "markers_O_z",
                "markers_X",
                "markers_odd key_n_1",
                "markers_odd key_n_2"
            ]
        );
        assert_eq!(v[3].1, Leaf::Null);
        assert_eq!(v[4].1, Leaf::Bool(true));
        let s = flat("note", r#""a, \"b\"\nc \u00e9""#);
        assert_eq!(s, [("note".to_owned(), Leaf::Str("a, \"b\"\nc é".to_owned()))]);
        // Brackets inside strings do not confuse the element count.
        assert_eq!(names(&flat("w", r#"["]",{"k":"}"},3]"#)), ["w_x", "w_y_k", "w_z"]);
    }

    #[test]
    fn text_that_is_not_json_is_an_error() {
        for bad in ["[1,2", "{\"a\" 1}", "nope", "\"open", "[1]]"] {
            assert!(leaves("f", bad, &mut |_, _| Ok(())).is_err(), "{bad}");
        }
    }
}
