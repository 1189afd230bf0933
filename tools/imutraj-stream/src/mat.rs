//! A writer of MATLAB level-5 MAT-files (the format `load` reads by default; `save -v6`
//! writes the same, `-v7` adds compression), just the element types `to-mat` needs:
//! double column vectors and cell arrays of character rows (UTF-8).
//!
//! Why not a crate: `matfile` (which lib/import uses to read) only reads, and `matrw`
//! (0.1.x, one author, new) was not worth a dependency for ~100 lines. Spec: The
//! MathWorks, *MAT-File Format* (matfile_format.pdf), chapter 1 "Level 5 MAT-File Format";
//! the sections are cited beside the code. Everything is written little-endian
//! (indicator `IM`), uncompressed, every data element padded to 8 bytes.

use std::io::Write;

/// Data types of the data element tag (spec: "Data Element Format", its table of MAT-file
/// data types).
const MI_INT8: u32 = 1;
const MI_INT32: u32 = 5;
const MI_UINT32: u32 = 6;
const MI_DOUBLE: u32 = 9;
const MI_MATRIX: u32 = 14;
const MI_UTF8: u32 = 16;

/// Array classes (spec: "Array Flags Subelement", its table of MATLAB array types and
/// classes).
const MX_CELL_CLASS: u32 = 1;
const MX_CHAR_CLASS: u32 = 4;
const MX_DOUBLE_CLASS: u32 = 6;

/// Longest MATLAB variable name (`namelengthmax`).
pub const MAX_NAME: usize = 63;

fn pad8(n: usize) -> usize {
    n.div_ceil(8) * 8
}

/// The 128-byte header (spec: "MAT-File Header Format"): 116 bytes of text starting with
/// `MATLAB 5.0 MAT-file` (padded with spaces; no date, so the same input gives the same
/// bytes), 8 bytes of subsystem data offset (zeros: none), version 0x0100, and the
/// endian indicator `MI` written as a native 16-bit value (bytes `IM` when little-endian).
pub fn header() -> [u8; 128] {
    let mut h = [b' '; 128];
    let text = b"MATLAB 5.0 MAT-file, written by imutraj-stream to-mat (one variable per column)";
    h[..text.len()].copy_from_slice(text);
    h[116..124].fill(0);
    h[124..126].copy_from_slice(&0x0100u16.to_le_bytes());
    h[126..128].copy_from_slice(b"IM");
    h
}

/// A data element: tag (type, byte count) then the data padded to 8 bytes (spec: "Data
/// Element Format"; the small data element format is never used, MATLAB reads both).
fn element(out: &mut Vec<u8>, ty: u32, data: &[u8]) {
    tag(out, ty, data.len());
    out.extend_from_slice(data);
    out.resize(out.len() + pad8(data.len()) - data.len(), 0);
}

fn tag(out: &mut Vec<u8>, ty: u32, n: usize) {
    out.extend_from_slice(&ty.to_le_bytes());
    out.extend_from_slice(&(n as u32).to_le_bytes());
}

/// The subelements every array starts with (spec: "Numeric Array and Character Array Data
/// Element Formats"): array flags (miUINT32 ×2: class in the low byte, no complex/global/logical flag
/// bits; nzmax unused), dimensions (miINT32 ×2) and the name (miINT8; empty for a cell's
/// elements).
fn array_head(out: &mut Vec<u8>, class: u32, rows: usize, cols: usize, name: &str) {
    let mut flags = [0u8; 8];
    flags[..4].copy_from_slice(&class.to_le_bytes());
    element(out, MI_UINT32, &flags);
    let mut dims = [0u8; 8];
    dims[..4].copy_from_slice(&(rows as i32).to_le_bytes());
    dims[4..].copy_from_slice(&(cols as i32).to_le_bytes());
    element(out, MI_INT32, &dims);
    element(out, MI_INT8, name.as_bytes());
}

/// Largest number of rows a variable can have here: dimensions are int32 and the byte
/// count of an element uint32 (doubles: 8 bytes a row).
pub const MAX_ROWS: usize = (u32::MAX as usize - 256) / 8;

/// An N×1 double array named `name` (spec: "Numeric Array and Character Array Data Element
/// Formats": flags, dims,
/// name, then the real part as miDOUBLE in column-major order).
pub fn write_doubles(out: &mut impl Write, name: &str, v: &[f64]) -> std::io::Result<()> {
    let mut head = Vec::with_capacity(64 + name.len());
    array_head(&mut head, MX_DOUBLE_CLASS, v.len(), 1, name);
    tag(&mut head, MI_DOUBLE, v.len() * 8);
    let mut outer = Vec::with_capacity(8);
    tag(&mut outer, MI_MATRIX, head.len() + v.len() * 8);
    out.write_all(&outer)?;
    out.write_all(&head)?;
    // Written in chunks: a long column is not copied whole.
    let mut buf = Vec::with_capacity(8 * 4096);
    for chunk in v.chunks(4096) {
        buf.clear();
        for x in chunk {
            buf.extend_from_slice(&x.to_le_bytes());
        }
        out.write_all(&buf)?;
    }
    Ok(())
}

/// A 1×len char array, or 0×0 for an empty string, with an empty name: one element of a
/// cell array. The text is miUTF8 (spec: "Data Element Format", type 16, Unicode UTF-8
/// encoded character data), what SciPy's `savemat` writes and MATLAB reads; `len` counts Unicode scalar
/// values (SciPy's rule; MATLAB counts UTF-16 units, which differs only outside the BMP).
/// Not miUINT16: SciPy's `loadmat` decodes that with the system codec by default and
/// mangles any non-ASCII text.
fn char_row(out: &mut Vec<u8>, s: &str) {
    let mut body = Vec::with_capacity(64 + s.len());
    let n = s.chars().count();
    let (r, c) = if n == 0 { (0, 0) } else { (1, n) };
    array_head(&mut body, MX_CHAR_CLASS, r, c, "");
    element(&mut body, MI_UTF8, s.as_bytes());
    element(out, MI_MATRIX, &body);
}

/// An N×1 cell array of char rows named `name` (spec: the cell array data element format: flags,
/// dims, name, then each cell as a miMATRIX element, in column-major order). Text too long
/// for the uint32 byte count of one element is an error.
pub fn write_strings(out: &mut impl Write, name: &str, v: &[String]) -> std::io::Result<()> {
    let mut body = Vec::new();
    array_head(&mut body, MX_CELL_CLASS, v.len(), 1, name);
    for s in v {
        char_row(&mut body, s);
    }
    if u32::try_from(body.len()).is_err() {
        return Err(std::io::Error::other(format!("`{name}` holds more than 4 GiB of text")));
    }
    let mut outer = Vec::with_capacity(8);
    tag(&mut outer, MI_MATRIX, body.len());
    out.write_all(&outer)?;
    out.write_all(&body)
}

/// `name` as a MATLAB variable name: letters, digits and `_`, starting with a letter, at
/// most [`MAX_NAME`] characters; anything else replaced by `_`, a leading non-letter
/// prefixed with `x`.
pub fn var_name(name: &str) -> String {
    let mut s: String =
        name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '_' { c } else { '_' }).collect();
    if !s.starts_with(|c: char| c.is_ascii_alphabetic()) {
        s.insert(0, 'x');
    }
    s.truncate(MAX_NAME);
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_matlab_identifiers() {
        assert_eq!(var_name("pos_opt_x"), "pos_opt_x");
        assert_eq!(var_name("markers_odd key_n"), "markers_odd_key_n");
        assert_eq!(var_name("_1"), "x_1");
        assert_eq!(var_name("é"), "x_");
        assert_eq!(var_name(&"a".repeat(80)).len(), 63);
    }

    #[test]
    fn a_double_column_has_the_spec_layout() {
        let mut out = Vec::new();
        write_doubles(&mut out, "t", &[1.5, f64::NAN]).unwrap();
        // Tag: miMATRIX, 16 flags + 16 dims + 16 name ("t" padded) + 8 tag + 16 data = 72.
        assert_eq!(&out[..8], &[14, 0, 0, 0, 72, 0, 0, 0]);
        assert_eq!(out.len(), 80);
        // Flags: miUINT32, 8 bytes, class 6 (double).
        assert_eq!(&out[8..20], &[6, 0, 0, 0, 8, 0, 0, 0, 6, 0, 0, 0]);
        // Dims 2×1, name "t".
        assert_eq!(&out[24..40], &[5, 0, 0, 0, 8, 0, 0, 0, 2, 0, 0, 0, 1, 0, 0, 0]);
        assert_eq!(&out[40..49], &[1, 0, 0, 0, 1, 0, 0, 0, b't']);
        assert_eq!(&out[56..64], &[9, 0, 0, 0, 16, 0, 0, 0]);
        assert_eq!(f64::from_le_bytes(out[64..72].try_into().unwrap()), 1.5);
        assert!(f64::from_le_bytes(out[72..80].try_into().unwrap()).is_nan());
        assert_eq!(out.len() % 8, 0);
    }
}
