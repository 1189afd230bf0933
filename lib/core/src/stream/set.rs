//! The setters of a [`Record`]: a set value is written once, as JSON text, into the
//! record's own buffer, and the field points at it; a replaced field keeps its place and a
//! new one goes last. Floats are written with `zmij`, the formatter serde_json uses, so
//! the bytes are serde_json's without a serializer in between.

use serde::Serialize;

use super::record::{Field, Record, State, Text, key_bit, key_tag};

/// First allocation of a record's buffer of set values, bytes: four 3-vectors of
/// shortest-round-trip floats (≈ 60 bytes each) without a second allocation.
const OWN_CAPACITY: usize = 512;

impl Record {
    /// Where a setter writes `key`'s value: the field's index when it exists, and the
    /// start of the value in `own`. A new field of a record whose set values are its tail
    /// ([`State`]'s `tail`) is written there as `,"key":` first.
    #[inline(always)]
    fn begin(&mut self, key: &'static str) -> (Option<usize>, usize) {
        if self.own.capacity() == 0 {
            self.own.reserve(OWN_CAPACITY);
        }
        let i = self.find(key);
        match (i, &mut self.state) {
            (None, State::Unchanged { tail: true } | State::Appended { tail: true }) => {
                self.own.extend_from_slice(b",\"");
                self.own.extend_from_slice(key.as_bytes());
                self.own.extend_from_slice(b"\":");
            }
            // A value set before is replaced: `own` is no longer the tail.
            (Some(i), State::Appended { tail }) if i >= self.n_line => *tail = false,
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
        match i {
            Some(i) => {
                if i < self.n_line {
                    self.state = State::Rebuilt;
                }
                if let Some(f) = self.fields.get_mut(i) {
                    f.value = value;
                }
            }
            None => {
                if let State::Unchanged { tail } = self.state {
                    self.state = State::Appended { tail };
                }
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
            self.state = State::Rebuilt;
            self.t = None;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_values_become_null() {
        let mut r = Record::new();
        r.set("t", &1.0);
        r.set("x", &[f64::NAN, 1.0, f64::INFINITY]);
        assert_eq!(r.to_json_line(), r#"{"t":1.0,"x":[null,1.0,null]}"#);
    }

    #[test]
    fn remove_drops_a_field() {
        let mut r = Record::parse(r#"{"t":1,"old":2,"z":3}"#.into()).unwrap();
        r.remove("old");
        assert_eq!(r.to_json_line(), r#"{"t":1,"z":3}"#);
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

    proptest::proptest! {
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
            if matches!(rec.state, State::Unchanged { .. }) {
                proptest::prop_assert_eq!(got, line.trim());
            }
        }
    }
}
