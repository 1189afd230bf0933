//! Marker naming and the `markers` field: which source markers go out, under which name.
//!
//! - Labels `Subject:MARKER` (Vicon Nexus, OptiTrack Motive) lose their `Subject:` prefix
//!   unless `keep_prefix` (so `ADL001:RLAR1` becomes `RLAR1`); stripping that makes two
//!   labels equal is refused with a hint to keep the prefixes.
//! - An empty label becomes `P<n>` (1-based point number); a label that repeats in the
//!   file gets `~2`, `~3` … so that no marker is lost.
//! - `--markers O=RLAR1,X=RLAR2,…` selects and renames, in the order given; an item without
//!   `=` selects a marker under its own name. Source names may be given with or without
//!   their prefix.

use imutraj_core::error::{Error, Result};

/// Output marker names and where each comes from in the source's point list.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerSet {
    /// Output names, in output order.
    pub names: Vec<String>,
    /// Index into the source's points for each output name.
    pub src: Vec<usize>,
    /// JSON text `"name":` for each output name.
    keys: Vec<String>,
}

/// Name without a `Subject:` prefix (text after the last colon).
pub fn strip_prefix(label: &str) -> &str {
    label.rsplit_once(':').map(|(_, m)| m).unwrap_or(label)
}

impl MarkerSet {
    /// Build from the source labels (one per point) and the `--markers` spec.
    pub fn new(labels: &[String], keep_prefix: bool, spec: Option<&str>) -> Result<MarkerSet> {
        let mut display: Vec<String> = Vec::with_capacity(labels.len());
        for (i, l) in labels.iter().enumerate() {
            let base = if l.trim().is_empty() {
                format!("P{}", i + 1)
            } else if keep_prefix {
                l.trim().to_string()
            } else {
                strip_prefix(l.trim()).to_string()
            };
            if !keep_prefix
                && let Some(j) = labels[..i].iter().position(|o| {
                    !o.trim().is_empty() && o.trim() != l.trim() && strip_prefix(o.trim()) == base
                })
            {
                return Err(Error::usage(format!(
                    "labels `{}` and `{}` are both `{base}` without their prefix: use --keep-prefix",
                    labels[j].trim(),
                    l.trim()
                )));
            }
            let mut name = base.clone();
            let mut k = 2;
            while display.contains(&name) {
                name = format!("{base}~{k}");
                k += 1;
            }
            display.push(name);
        }
        let (names, src) = match spec {
            None => (display.clone(), (0..display.len()).collect()),
            Some(spec) => {
                let mut names = Vec::new();
                let mut src = Vec::new();
                for item in spec.split(',').map(str::trim).filter(|s| !s.is_empty()) {
                    let (new, old) = match item.split_once('=') {
                        Some((n, o)) => (n.trim(), o.trim()),
                        None => (item, item),
                    };
                    if new.is_empty() || old.is_empty() {
                        return Err(Error::usage(format!("--markers: `{item}` is not NEW=OLD or NAME")));
                    }
                    let idx = display
                        .iter()
                        .position(|d| d == old)
                        .or_else(|| labels.iter().position(|l| l.trim() == old))
                        .ok_or_else(|| {
                            let mut have = display[..display.len().min(12)].join(", ");
                            if display.len() > 12 {
                                have.push_str(&format!(", … {} in all", display.len()));
                            }
                            Error::usage(format!("--markers: no marker `{old}` in the file (it has: {have})"))
                        })?;
                    if names.iter().any(|n| n == new) {
                        return Err(Error::usage(format!("--markers: output name `{new}` given twice")));
                    }
                    names.push(new.to_string());
                    src.push(idx);
                }
                if names.is_empty() {
                    return Err(Error::usage("--markers: no marker named"));
                }
                (names, src)
            }
        };
        let keys = names
            .iter()
            .map(|n| format!("{}:", serde_json::to_string(n).unwrap_or_else(|_| "\"?\"".into())))
            .collect();
        Ok(MarkerSet { names, src, keys })
    }

    /// The `markers` object for one frame as JSON text into `buf` (cleared first):
    /// source values (source units) divided by `per_metre` (units per metre), `null` when
    /// absent or not finite.
    pub fn json(&self, vals: &[Option<[f64; 3]>], per_metre: f64, buf: &mut Vec<u8>) {
        buf.clear();
        buf.push(b'{');
        for (k, (key, &i)) in self.keys.iter().zip(&self.src).enumerate() {
            if k > 0 {
                buf.push(b',');
            }
            buf.extend_from_slice(key.as_bytes());
            match vals.get(i).copied().flatten() {
                Some(v) if v.iter().all(|x| x.is_finite()) => {
                    let m = [v[0] / per_metre, v[1] / per_metre, v[2] / per_metre];
                    if serde_json::to_writer(&mut *buf, &m).is_err() {
                        buf.extend_from_slice(b"null");
                    }
                }
                _ => buf.extend_from_slice(b"null"),
            }
        }
        buf.push(b'}');
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(v: &[&str]) -> Vec<String> {
        v.iter().map(|x| x.to_string()).collect()
    }

    #[test]
    fn prefixes_stripped_or_kept() {
        let l = s(&["ADL001:RLAR1", "ADL001:RLAR2", "", "X"]);
        assert_eq!(MarkerSet::new(&l, false, None).unwrap().names, ["RLAR1", "RLAR2", "P3", "X"]);
        assert_eq!(
            MarkerSet::new(&l, true, None).unwrap().names,
            ["ADL001:RLAR1", "ADL001:RLAR2", "P3", "X"]
        );
    }

    #[test]
    fn clash_after_stripping_is_refused() {
        let l = s(&["A:HEAD", "B:HEAD"]);
        let e = MarkerSet::new(&l, false, None).unwrap_err();
        assert_eq!(
            e.to_string(),
            "labels `A:HEAD` and `B:HEAD` are both `HEAD` without their prefix: use --keep-prefix"
        );
        assert_eq!(MarkerSet::new(&l, true, None).unwrap().names, ["A:HEAD", "B:HEAD"]);
    }

    #[test]
    fn repeated_labels_kept_apart() {
        let l = s(&["M", "M", "M"]);
        assert_eq!(MarkerSet::new(&l, false, None).unwrap().names, ["M", "M~2", "M~3"]);
    }

    #[test]
    fn rename_and_select() {
        let l = s(&["S:RLAR1", "S:RLAR2", "S:RLAR3"]);
        let m = MarkerSet::new(&l, false, Some("O=RLAR1,X=S:RLAR3,RLAR2")).unwrap();
        assert_eq!(m.names, ["O", "X", "RLAR2"]);
        assert_eq!(m.src, [0, 2, 1]);
        let mut buf = Vec::new();
        m.json(&[Some([1000.0, 0.0, -500.0]), None, Some([1.0, f64::NAN, 2.0])], 1000.0, &mut buf);
        assert_eq!(String::from_utf8(buf).unwrap(), r#"{"O":[1.0,0.0,-0.5],"X":null,"RLAR2":null}"#);
        let e = MarkerSet::new(&l, false, Some("O=RLAR9")).unwrap_err();
        assert_eq!(e.to_string(), "--markers: no marker `RLAR9` in the file (it has: RLAR1, RLAR2, RLAR3)");
        assert!(MarkerSet::new(&l, false, Some("O=RLAR1,O=RLAR2")).is_err());
        assert!(MarkerSet::new(&l, false, Some("=RLAR1")).is_err());
    }
}
