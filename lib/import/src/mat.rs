//! MATLAB v5 `.mat` files: the BROAD benchmark layout (Laidig et al. 2021, *Data* 6(7):72)
//! — `imu_acc`, `imu_gyr`, `imu_mag` (N×3), `opt_quat` (N×4, `[w,x,y,z]`, sensor → ENU),
//! `opt_pos` (N×3, m), `movement` (N×1 flag) and `sampling_rate` (Hz) as top-level
//! variables — and the same signals inside structs: a struct, a struct array or nested
//! structs of recordings, each with its own `sampling_rate` or an enclosing one (the
//! DynAMoS authors keep one struct per recording; see [`Mat::select`], `--record`).
//!
//! Parsed by our own bounds-checked reader (`mat/v5.rs`, which says why not `matfile` or
//! `matrw`). MATLAB stores arrays **column-major**: element `k` of an N×C array is row
//! `k mod N`, column `k div N`. A C×N array (samples along the rows) is accepted too.
//! Before parsing, the top-level element tags are walked so that a truncated file gets a
//! precise message, and every compressed element is inflated here (crate `libflate`), the
//! corrupted stream named by its byte offset in our message.

use imutraj_core::error::{Error, Result};

mod v5;

pub use v5::Node;

/// A loaded `.mat` file, looked at through one recording (see [`Mat::select`]): the
/// top-level variables, or the fields of one struct (array element) of the file.
pub struct Mat {
    name: String,
    /// Top-level variables, in file order.
    vars: Vec<(String, Node)>,
    /// The variables of the selected recording (the top level until [`Mat::select`]).
    scope: Vec<(String, Node)>,
    /// Path of the selected recording (`data(2)`, `S.R2G_01`), empty for the top level.
    record: String,
}

/// Names a variable of the BROAD layout may have elsewhere, matched without case: the
/// DynAMoS authors' and other labs' structs name the same signals shorter.
fn aliases(var: &str) -> &'static [&'static str] {
    match var {
        "sampling_rate" => &["sampling_rate", "fs", "sample_rate", "sampling_frequency", "samplingrate"],
        "imu_acc" => &["imu_acc", "acc", "accelerometer", "accel"],
        "imu_gyr" => &["imu_gyr", "gyr", "gyro", "gyroscope"],
        "imu_mag" => &["imu_mag", "mag", "magnetometer"],
        "opt_quat" => &["opt_quat", "quat"],
        "opt_pos" => &["opt_pos", "pos"],
        "movement" => &["movement"],
        _ => &[],
    }
}

/// A recording found in the file: its path, an optional `name` field, its variables.
struct Found {
    path: String,
    label: Option<String>,
    vars: Vec<(String, Node)>,
}

/// Whether a set of variables holds a signal (a numeric array with both sizes above 1, or
/// a vector longer than 1 — a gyro-only recording has one N×3 array).
fn has_signal(vars: &[(String, Node)]) -> bool {
    vars.iter().any(|(_, n)| matches!(n, Node::Num { data, .. } if data.len() > 1))
}

fn rate_of(vars: &[(String, Node)]) -> Option<&(String, Node)> {
    vars.iter().find(|(k, n)| {
        matches!(n, Node::Num { data, .. } if data.len() == 1)
            && aliases("sampling_rate").iter().any(|a| a.eq_ignore_ascii_case(k))
    })
}

/// Walk the tree: every struct element holding a signal, with a sampling rate of its own
/// or of an enclosing struct, is a recording. `rate` is the nearest enclosing rate.
fn find(
    path: &str,
    vars: &[(String, Node)],
    rate: Option<&(String, Node)>,
    depth: usize,
    out: &mut Vec<Found>,
) {
    let rate = rate_of(vars).or(rate);
    if let Some(r) = rate
        && has_signal(vars)
    {
        let mut v = vars.to_vec();
        if rate_of(&v).is_none() {
            v.push(("sampling_rate".into(), r.1.clone()));
        }
        let label = vars.iter().find_map(|(k, n)| match n {
            Node::Char { text, .. } if ["name", "label", "id"].iter().any(|a| a.eq_ignore_ascii_case(k)) => {
                Some(text.trim().to_string())
            }
            _ => None,
        });
        out.push(Found { path: path.to_string(), label, vars: v });
    }
    if depth >= v5::MAX_DEPTH {
        return;
    }
    for (k, n) in vars {
        let Node::Struct { fields, elems, .. } = n else { continue };
        let p = if path.is_empty() { k.clone() } else { format!("{path}.{k}") };
        for (i, e) in elems.iter().enumerate() {
            let sub: Vec<(String, Node)> = fields.iter().cloned().zip(e.iter().cloned()).collect();
            let p = if elems.len() == 1 { p.clone() } else { format!("{p}({})", i + 1) };
            find(&p, &sub, rate, depth + 1, out);
        }
    }
}

/// `name (3×1 struct: fields acc, gyr, fs)` for messages.
fn listing(vars: &[(String, Node)]) -> String {
    vars.iter()
        .map(|(k, n)| match n {
            Node::Struct { fields, .. } => format!("{k} ({}: fields {})", n.describe(), fields.join(", ")),
            _ => format!("{k} ({})", n.describe()),
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// Numeric array data widened to f64 (storage order kept).
#[cfg(test)]
fn to_f64(d: &matfile::NumericData) -> Vec<f64> {
    use matfile::NumericData as N;
    match d {
        N::Double { real, .. } => real.clone(),
        N::Single { real, .. } => real.iter().map(|&x| x as f64).collect(),
        N::Int8 { real, .. } => real.iter().map(|&x| x as f64).collect(),
        N::UInt8 { real, .. } => real.iter().map(|&x| x as f64).collect(),
        N::Int16 { real, .. } => real.iter().map(|&x| x as f64).collect(),
        N::UInt16 { real, .. } => real.iter().map(|&x| x as f64).collect(),
        N::Int32 { real, .. } => real.iter().map(|&x| x as f64).collect(),
        N::UInt32 { real, .. } => real.iter().map(|&x| x as f64).collect(),
        N::Int64 { real, .. } => real.iter().map(|&x| x as f64).collect(),
        N::UInt64 { real, .. } => real.iter().map(|&x| x as f64).collect(),
    }
}

/// Check the 128-byte header and that every top-level element fits in the file.
pub fn check_structure(bytes: &[u8]) -> std::result::Result<(), String> {
    if bytes.len() < 128 || !bytes.starts_with(b"MATLAB 5.0 MAT-file") {
        return Err("not a MATLAB v5 .mat file (no `MATLAB 5.0 MAT-file` header); v7.3 (HDF5) files are not supported".into());
    }
    let le = match &bytes[126..128] {
        b"IM" => true,
        b"MI" => false,
        _ => return Err("bad .mat header: endian indicator is neither IM nor MI".into()),
    };
    let u32_at = |i: usize| -> Option<u32> {
        let b: [u8; 4] = bytes.get(i..i + 4)?.try_into().ok()?;
        Some(if le { u32::from_le_bytes(b) } else { u32::from_be_bytes(b) })
    };
    let mut pos = 128usize;
    while pos < bytes.len() {
        let (Some(ty), Some(size)) = (u32_at(pos), u32_at(pos + 4)) else {
            return Err(format!("truncated .mat file: element tag at byte {pos} is cut off"));
        };
        let size = size as usize;
        let end = pos.checked_add(8).and_then(|p| p.checked_add(size));
        match end {
            Some(e) if e <= bytes.len() => {}
            _ => {
                return Err(format!(
                    "truncated .mat file: element at byte {pos} (type {ty}) needs {size} bytes, {} are left",
                    bytes.len() - (pos + 8).min(bytes.len())
                ));
            }
        }
        // Uncompressed elements are padded to 8 bytes; compressed ones (type 15) are not.
        let padded = if ty == 15 { size } else { size.div_ceil(8) * 8 };
        pos += 8 + padded;
    }
    Ok(())
}

/// miMATRIX and miCOMPRESSED, the two element types of a MAT-file's top level.
const MI_MATRIX: u32 = 14;
const MI_COMPRESSED: u32 = 15;

/// The file with every compressed top-level element inflated (a checked structure, see
/// [`check_structure`]). Top-level elements of other types hold no array and are left out
/// (the MAT-file format puts only arrays at the top level).
pub fn uncompressed(bytes: &[u8]) -> std::result::Result<Vec<u8>, String> {
    use std::io::Read;
    check_structure(bytes)?;
    let le = &bytes[126..128] == b"IM";
    let u32_of = |b: &[u8], i: usize| -> Option<u32> {
        let b: [u8; 4] = b.get(i..i + 4)?.try_into().ok()?;
        Some(if le { u32::from_le_bytes(b) } else { u32::from_be_bytes(b) })
    };
    let mut out = bytes[..128].to_vec();
    let mut pos = 128usize;
    while let (Some(ty), Some(size)) = (u32_of(bytes, pos), u32_of(bytes, pos + 4)) {
        let size = size as usize;
        let body = &bytes[pos + 8..pos + 8 + size];
        match ty {
            MI_MATRIX => {
                out.extend_from_slice(&bytes[pos..pos + 8 + size]);
                out.resize(out.len().div_ceil(8) * 8, 0);
            }
            MI_COMPRESSED => {
                let mut inner = Vec::new();
                libflate::zlib::Decoder::new(body).and_then(|mut d| d.read_to_end(&mut inner)).map_err(
                    |e| {
                        format!(
                            "corrupted .mat file: the compressed element at byte {pos} does not inflate ({e})"
                        )
                    },
                )?;
                let (Some(ity), Some(isize)) = (u32_of(&inner, 0), u32_of(&inner, 4)) else {
                    return Err(format!(
                        "corrupted .mat file: the compressed element at byte {pos} inflates to {} bytes, too few for an element tag",
                        inner.len()
                    ));
                };
                if ity != MI_MATRIX {
                    return Err(format!(
                        "corrupted .mat file: the compressed element at byte {pos} holds an element of type {ity}, not a matrix ({MI_MATRIX})"
                    ));
                }
                if (isize as usize).checked_add(8).is_none_or(|e| e > inner.len()) {
                    return Err(format!(
                        "corrupted .mat file: the compressed element at byte {pos} holds a matrix of {isize} bytes, {} are inflated",
                        inner.len() - 8
                    ));
                }
                out.extend_from_slice(&inner[..8 + isize as usize]);
                out.resize(out.len().div_ceil(8) * 8, 0);
            }
            _ => {}
        }
        pos += 8 + if ty == MI_COMPRESSED { size } else { size.div_ceil(8) * 8 };
    }
    Ok(out)
}

impl Mat {
    /// Parse a `.mat` file held in memory; `name` is used in messages.
    pub fn parse(name: &str, bytes: &[u8]) -> Result<Mat> {
        let bytes = uncompressed(bytes).map_err(|m| Error::data_in(name, m))?;
        let vars = v5::variables(&bytes).map_err(|m| Error::data_in(name, m))?;
        Ok(Mat { name: name.to_string(), scope: vars.clone(), vars, record: String::new() })
    }

    /// Read a `.mat` file.
    pub fn open(path: &std::path::Path) -> Result<Mat> {
        let name = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|e| Error::io(name.clone(), &e))?;
        Mat::parse(&name, &bytes)
    }

    /// Pick the recording to read. A recording is the top level or a struct (array
    /// element) holding a signal and a `sampling_rate` (its own or an enclosing struct's).
    /// `record` is its path (`data(2)`, `S.R2G_01`), its `name` field, or its 1-based
    /// index in the listing; without it the top level is used when it is a recording, else
    /// the only recording; several are refused with their listing.
    pub fn select(&mut self, record: Option<&str>) -> Result<()> {
        let mut found = Vec::new();
        find("", &self.vars, None, 0, &mut found);
        let bad = |m: String| Error::data_in(self.name.clone(), m);
        let list = |found: &[Found]| {
            found
                .iter()
                .enumerate()
                .map(|(i, f)| match &f.label {
                    Some(l) => format!("{} {} (name `{l}`)", i + 1, f.path),
                    None => format!("{} {}", i + 1, if f.path.is_empty() { "(top level)" } else { &f.path }),
                })
                .collect::<Vec<_>>()
                .join(", ")
        };
        let pick = match record {
            None if found.first().is_some_and(|f| f.path.is_empty()) => 0,
            None if found.len() == 1 => 0,
            None if found.is_empty() => {
                return Err(bad(format!(
                    "no recording: no numeric variable `sampling_rate` beside a signal (it has: {})",
                    listing(&self.vars)
                )));
            }
            None => {
                return Err(bad(format!(
                    "{} recordings, pick one with --record NAME or INDEX: {}",
                    found.len(),
                    list(&found)
                )));
            }
            Some(r) => {
                let by_index = r.parse::<usize>().ok().filter(|&i| i >= 1 && i <= found.len()).map(|i| i - 1);
                match by_index
                    .or_else(|| found.iter().position(|f| f.path == r || f.label.as_deref() == Some(r)))
                {
                    Some(i) => i,
                    None if found.is_empty() => {
                        return Err(bad(format!(
                            "--record {r}: the file holds no recording (it has: {})",
                            listing(&self.vars)
                        )));
                    }
                    None => {
                        return Err(bad(format!(
                            "--record {r}: no such recording (it has: {})",
                            list(&found)
                        )));
                    }
                }
            }
        };
        let f = found.swap_remove(pick);
        self.scope = f.vars;
        self.record = f.path;
        Ok(())
    }

    /// Path of the selected recording (empty: the top level).
    pub fn record(&self) -> &str {
        &self.record
    }

    fn lookup(&self, var: &str) -> Option<&Node> {
        let names = aliases(var);
        self.scope
            .iter()
            .find(|(k, _)| k == var)
            .or_else(|| self.scope.iter().find(|(k, _)| names.iter().any(|a| a.eq_ignore_ascii_case(k))))
            .map(|(_, n)| n)
    }

    /// Whether the recording has a numeric array `var` (or one of its aliases).
    pub fn has(&self, var: &str) -> bool {
        matches!(self.lookup(var), Some(Node::Num { .. }))
    }

    /// Names of the recording's variables.
    pub fn names(&self) -> Vec<String> {
        self.scope.iter().map(|(k, _)| k.clone()).collect()
    }

    /// A scalar.
    pub fn scalar(&self, var: &str) -> Result<f64> {
        let (_, d) = self.array(var)?;
        match d {
            [x] => Ok(*x),
            _ => Err(Error::data_in(
                self.name.clone(),
                format!("`{var}` should be a scalar, has {} elements", d.len()),
            )),
        }
    }

    fn where_(&self) -> String {
        if self.record.is_empty() { String::new() } else { format!(" in `{}`", self.record) }
    }

    fn array(&self, var: &str) -> Result<(&[usize], &[f64])> {
        match self.lookup(var) {
            Some(Node::Num { dims, data, .. }) => Ok((dims, data)),
            Some(n) => Err(Error::data_in(
                self.name.clone(),
                format!("`{var}`{} is a {}, not a numeric array", self.where_(), n.describe()),
            )),
            None => Err(Error::data_in(
                self.name.clone(),
                format!("no numeric variable `{var}`{} (it has: {})", self.where_(), listing(&self.scope)),
            )),
        }
    }

    /// An N×C array as rows (`C` columns), from column-major storage; a C×N array is
    /// transposed. `n` checks the row count when given.
    pub fn rows(&self, var: &str, c: usize, n: Option<usize>) -> Result<Vec<Vec<f64>>> {
        let (size, d) = self.array(var)?;
        let bad = |m: String| Error::data_in(self.name.clone(), m);
        if size.len() != 2 {
            return Err(bad(format!("`{var}` has {} dimensions, expected 2", size.len())));
        }
        let (r0, c0) = (size[0], size[1]);
        let rows: Vec<Vec<f64>> = if c0 == c && r0.checked_mul(c0) == Some(d.len()) {
            // N×C, column-major: element (i, j) at j·N + i.
            (0..r0).map(|i| (0..c).map(|j| d[j * r0 + i]).collect()).collect()
        } else if r0 == c && r0.checked_mul(c0) == Some(d.len()) {
            // C×N: element (j, i) at i·C + j.
            (0..c0).map(|i| (0..c).map(|j| d[i * c + j]).collect()).collect()
        } else {
            return Err(bad(format!("`{var}` is {r0}×{c0}, expected N×{c}")));
        };
        if let Some(n) = n
            && rows.len() != n
        {
            return Err(bad(format!("`{var}` has {} rows, the other arrays {n}", rows.len())));
        }
        Ok(rows)
    }
}

/// The BROAD `movement` flag as the schema's `movement` index: the k-th run of non-zero
/// flags is movement k (1-based), zero flags are `None`.
pub fn movement_index(flags: &[f64]) -> Vec<Option<u32>> {
    let mut k = 0u32;
    let mut prev = false;
    flags
        .iter()
        .map(|&f| {
            let on = f != 0.0 && !f.is_nan();
            if on && !prev {
                k += 1;
            }
            prev = on;
            on.then_some(k)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn movement_runs_are_numbered() {
        assert_eq!(movement_index(&[0.0, 1.0, 1.0, 0.0, 1.0]), [None, Some(1), Some(1), None, Some(2)]);
    }

    fn excerpt() -> Vec<u8> {
        let p = concat!(env!("CARGO_MANIFEST_DIR"), "/../../testdata/import/broad/broad14_excerpt.mat");
        std::fs::read(p).unwrap()
    }

    #[test]
    fn inflated_file_holds_the_same_arrays() {
        let b = excerpt();
        let direct = matfile::MatFile::parse(&b[..]).unwrap();
        let ours = Mat::parse("x.mat", &b).unwrap();
        // matfile drops the struct `info` (the reason for our reader); every numeric array
        // it reads is ours too, in the same order, with the same bits.
        let numeric: Vec<String> = ours.names().into_iter().filter(|k| ours.has(k)).collect();
        assert_eq!(numeric, direct.arrays().iter().map(|a| a.name().to_string()).collect::<Vec<_>>());
        assert!(ours.names().contains(&"info".to_string()));
        for a in direct.arrays() {
            let bits = |d: &matfile::NumericData| to_f64(d).iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            let mine: Vec<u64> = ours.array(a.name()).unwrap().1.iter().map(|x| x.to_bits()).collect();
            assert_eq!(bits(a.data()), mine, "{}", a.name());
            assert_eq!(a.size(), ours.array(a.name()).unwrap().0, "{}", a.name());
        }
    }

    #[test]
    fn corrupted_compressed_element_is_named() {
        let mut b = excerpt();
        b[200] ^= 0x5a;
        let e = Mat::parse("x.mat", &b).err().unwrap().to_string();
        assert!(
            e.starts_with(
                "x.mat: corrupted .mat file: the compressed element at byte 128 does not inflate ("
            ),
            "{e}"
        );
    }

    #[test]
    fn structure_errors() {
        assert!(check_structure(b"hello").unwrap_err().starts_with("not a MATLAB v5"));
        let mut b = vec![b' '; 128];
        b[..19].copy_from_slice(b"MATLAB 5.0 MAT-file");
        b[126] = b'I';
        b[127] = b'M';
        assert!(check_structure(&b).is_ok());
        b.extend_from_slice(&15u32.to_le_bytes());
        b.extend_from_slice(&100u32.to_le_bytes());
        b.extend_from_slice(&[0; 10]);
        assert_eq!(
            check_structure(&b).unwrap_err(),
            "truncated .mat file: element at byte 128 (type 15) needs 100 bytes, 10 are left"
        );
    }
}

#[cfg(test)]
mod struct_tests;
