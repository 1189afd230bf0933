//! The typed getters of a [`Record`]: numbers, 3-vectors and quaternions parsed straight
//! from the field's text ([`crate::number`]), anything else, and every error, through
//! serde_json so the values and messages are serde_json's.

use serde::de::DeserializeOwned;

use super::fallback::json_msg;
use super::record::Record;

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
        self.array(key)
    }

    /// Optional 3-vector (`None` when absent or null).
    pub fn vec3_opt(&self, key: &str) -> std::result::Result<Option<[f64; 3]>, String> {
        self.array_opt(key)
    }

    /// Required quaternion `[w,x,y,z]`.
    pub fn quat(&self, key: &str) -> std::result::Result<[f64; 4], String> {
        self.array(key)
    }

    /// Optional quaternion `[w,x,y,z]`.
    pub fn quat_opt(&self, key: &str) -> std::result::Result<Option<[f64; 4]>, String> {
        self.array_opt(key)
    }

    /// Required array of `N` numbers.
    fn array<const N: usize>(&self, key: &str) -> std::result::Result<[f64; N], String>
    where
        [f64; N]: DeserializeOwned,
    {
        if let Some(v) = self.raw(key).and_then(nums::<N>) {
            return Ok(v);
        }
        self.req::<[f64; N]>(key).map_err(|e| fix_len_msg(e, key, N))
    }

    /// Optional array of `N` numbers (`None` when absent or null).
    fn array_opt<const N: usize>(&self, key: &str) -> std::result::Result<Option<[f64; N]>, String>
    where
        [f64; N]: DeserializeOwned,
    {
        match self.raw(key) {
            None | Some("null") => return Ok(None),
            Some(raw) => {
                if let Some(v) = nums::<N>(raw) {
                    return Ok(Some(v));
                }
            }
        }
        self.get::<[f64; N]>(key).map_err(|e| fix_len_msg(e, key, N))
    }
}

pub(super) fn fix_len_msg(e: String, key: &str, n: usize) -> String {
    if e.contains("invalid length") || e.contains("trailing characters") || e.contains("expected") {
        format!("field `{key}` must be an array of {n} numbers")
    } else {
        e
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stream::read;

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
    fn the_checked_time_follows_set_and_remove() {
        let mut r = read("{\"t\":0.5,\"x\":1}\n").unwrap().remove(0);
        assert_eq!(r.f64("t").unwrap(), 0.5);
        r.set("t", &2.0);
        assert_eq!(r.f64("t").unwrap(), 2.0);
        r.remove("t");
        assert_eq!(r.f64("t").unwrap_err(), "missing field `t`");
    }
}
