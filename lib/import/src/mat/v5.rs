//! A bounds-checked reader of MATLAB v5 `miMATRIX` elements into a tree: numeric,
//! logical and char arrays, structs, struct arrays and cells (nested to any depth up to
//! [`MAX_DEPTH`]).
//!
//! Why our own: crate `matfile` 0.5 reads numeric arrays only and silently drops structs
//! (so a struct of recordings showed as a file with no variables), and crate `matrw` 0.1,
//! which reads structs, indexes and unwraps inside its parser (183 `unwrap`/`expect`/slice
//! sites in `src/parser`) where a corrupted file must give a message, not a panic. The
//! layout is the MathWorks *MAT-File Format* (R2024a), chapter 1 "Level 5 MAT-File
//! Format": a data element is an 8-byte tag (`u32 type`, `u32 bytes`) and its data padded
//! to 8 bytes, or the *small data element* form (bytes in the upper 16 bits of the first
//! word, type in the lower, up to 4 data bytes in the second word). A `miMATRIX` holds, in
//! order: array flags (`miUINT32` ×2, class in the low byte), dimensions (`miINT32`), name
//! (`miINT8`), then per class: numeric — real part (any numeric storage type, widened) and
//! an imaginary part when the complex flag (0x0800) is set; char — the characters
//! (`miUINT16`, `miUTF8` or `miUINT8`); struct / object — the field name length
//! (`miINT32`), the names (`miINT8`, NUL-padded to that length) and then, for every
//! element in column-major order, one `miMATRIX` per field; cell — one `miMATRIX` per
//! element. Compressed top-level elements are inflated before (see `super::uncompressed`).

/// Deepest nesting of structs / cells read; deeper input is refused (no recursion bomb).
pub const MAX_DEPTH: usize = 32;

/// One MATLAB array.
#[derive(Debug, Clone, PartialEq)]
pub enum Node {
    /// Numeric or logical array, widened to f64, column-major (imaginary part dropped).
    Num { dims: Vec<usize>, data: Vec<f64>, class: &'static str },
    /// Char array as one string (rows concatenated column-major; 1×N is the usual text).
    Char { dims: Vec<usize>, text: String },
    /// Struct (array): field names and, per element (column-major), one node per field.
    Struct { dims: Vec<usize>, fields: Vec<String>, elems: Vec<Vec<Node>> },
    /// Cell array, per element one node.
    Cell { dims: Vec<usize>, elems: Vec<Node> },
    /// A class read but not represented (sparse, function handle, opaque object).
    Other { dims: Vec<usize>, class: u8 },
}

impl Node {
    pub fn dims(&self) -> &[usize] {
        match self {
            Node::Num { dims, .. }
            | Node::Char { dims, .. }
            | Node::Struct { dims, .. }
            | Node::Cell { dims, .. }
            | Node::Other { dims, .. } => dims,
        }
    }

    /// `3×4 double`, `1×1 struct`, … for messages.
    pub fn describe(&self) -> String {
        let d = self.dims().iter().map(|d| d.to_string()).collect::<Vec<_>>().join("×");
        let c = match self {
            Node::Num { class, .. } => class,
            Node::Char { .. } => "char",
            Node::Struct { .. } => "struct",
            Node::Cell { .. } => "cell",
            Node::Other { class, .. } => match class {
                3 => "object",
                5 => "sparse",
                16 => "function handle",
                _ => "array of an unsupported class",
            },
        };
        format!("{d} {c}")
    }
}

/// A parse error: what is wrong and at which byte of the (inflated) element stream.
pub type Error = String;

const MI_INT8: u32 = 1;
const MI_UINT8: u32 = 2;
const MI_INT16: u32 = 3;
const MI_UINT16: u32 = 4;
const MI_INT32: u32 = 5;
const MI_UINT32: u32 = 6;
const MI_SINGLE: u32 = 7;
const MI_DOUBLE: u32 = 9;
const MI_INT64: u32 = 12;
const MI_UINT64: u32 = 13;
const MI_MATRIX: u32 = 14;
const MI_UTF8: u32 = 16;
const MI_UTF16: u32 = 17;

struct Cur<'a> {
    b: &'a [u8],
    le: bool,
    /// Offset of `b[0]` in the inflated file, for messages.
    base: usize,
}

/// One data element: its type, its data bytes and the position after it.
struct Elem<'a> {
    ty: u32,
    data: &'a [u8],
    next: usize,
}

impl<'a> Cur<'a> {
    fn u32_at(&self, i: usize) -> Result<u32, Error> {
        let s = i.checked_add(4).and_then(|e| self.b.get(i..e)).ok_or_else(|| {
            format!("corrupted .mat file: a data element tag at byte {} is cut off", self.base + i)
        })?;
        let a = [s[0], s[1], s[2], s[3]];
        Ok(if self.le { u32::from_le_bytes(a) } else { u32::from_be_bytes(a) })
    }

    fn elem(&self, pos: usize) -> Result<Elem<'a>, Error> {
        let w = self.u32_at(pos)?;
        if w >> 16 != 0 {
            // Small data element: bytes in the upper half, type in the lower, data in word 2.
            let n = (w >> 16) as usize;
            if n > 4 {
                return Err(format!(
                    "corrupted .mat file: small data element at byte {} claims {n} bytes (at most 4)",
                    self.base + pos
                ));
            }
            let data = self.b.get(pos + 4..pos + 4 + n).ok_or_else(|| {
                format!("corrupted .mat file: small data element at byte {} is cut off", self.base + pos)
            })?;
            return Ok(Elem { ty: w & 0xffff, data, next: pos + 8 });
        }
        let n = self.u32_at(pos + 4)? as usize;
        let start = pos + 8;
        let data = start.checked_add(n).and_then(|e| self.b.get(start..e)).ok_or_else(|| {
            format!(
                "corrupted .mat file: data element at byte {} (type {w}) needs {n} bytes, {} are left",
                self.base + pos,
                self.b.len().saturating_sub(start)
            )
        })?;
        Ok(Elem { ty: w, data, next: start + n.div_ceil(8) * 8 })
    }

    fn words<const N: usize>(&self, d: &[u8]) -> Vec<[u8; N]> {
        d.chunks_exact(N)
            .map(|c| {
                let mut a = [0u8; N];
                a.copy_from_slice(c);
                if !self.le {
                    a.reverse();
                }
                a
            })
            .collect()
    }

    /// Numeric data of any storage type widened to f64.
    fn numbers(&self, e: &Elem, at: usize) -> Result<Vec<f64>, Error> {
        let d = e.data;
        Ok(match e.ty {
            MI_INT8 => d.iter().map(|&x| x as i8 as f64).collect(),
            MI_UINT8 => d.iter().map(|&x| x as f64).collect(),
            MI_INT16 => self.words::<2>(d).into_iter().map(|a| i16::from_le_bytes(a) as f64).collect(),
            MI_UINT16 => self.words::<2>(d).into_iter().map(|a| u16::from_le_bytes(a) as f64).collect(),
            MI_INT32 => self.words::<4>(d).into_iter().map(|a| i32::from_le_bytes(a) as f64).collect(),
            MI_UINT32 => self.words::<4>(d).into_iter().map(|a| u32::from_le_bytes(a) as f64).collect(),
            MI_SINGLE => self.words::<4>(d).into_iter().map(|a| f32::from_le_bytes(a) as f64).collect(),
            MI_DOUBLE => self.words::<8>(d).into_iter().map(f64::from_le_bytes).collect(),
            MI_INT64 => self.words::<8>(d).into_iter().map(|a| i64::from_le_bytes(a) as f64).collect(),
            MI_UINT64 => self.words::<8>(d).into_iter().map(|a| u64::from_le_bytes(a) as f64).collect(),
            t => {
                return Err(format!(
                    "corrupted .mat file: numeric data at byte {} has type {t}, not a numeric type",
                    self.base + at
                ));
            }
        })
    }
}

const NUMERIC: [(u8, &str); 10] = [
    (6, "double"),
    (7, "single"),
    (8, "int8"),
    (9, "uint8"),
    (10, "int16"),
    (11, "uint16"),
    (12, "int32"),
    (13, "uint32"),
    (14, "int64"),
    (15, "uint64"),
];

/// Parse the body (the data of a `miMATRIX` tag) into a name and a node.
fn matrix(c: &Cur, depth: usize) -> Result<(String, Node), Error> {
    if depth > MAX_DEPTH {
        return Err(format!("corrupted .mat file: arrays nested deeper than {MAX_DEPTH} at byte {}", c.base));
    }
    if c.b.is_empty() {
        // An empty miMATRIX stands for `[]` (a struct field with no value).
        return Ok((String::new(), Node::Num { dims: vec![0, 0], data: vec![], class: "double" }));
    }
    let flags = c.elem(0)?;
    if flags.ty != MI_UINT32 || flags.data.len() < 8 {
        return Err(format!("corrupted .mat file: array flags at byte {} are not 2 uint32", c.base));
    }
    let fw = c.words::<4>(&flags.data[..4])[0];
    let fw = u32::from_le_bytes(fw);
    let class = (fw & 0xff) as u8;
    let logical = fw & 0x0200 != 0;
    let complex = fw & 0x0800 != 0;
    let de = c.elem(flags.next)?;
    if de.ty != MI_INT32 {
        return Err(format!("corrupted .mat file: dimensions at byte {} are not int32", c.base + flags.next));
    }
    let dims: Vec<usize> = c
        .words::<4>(de.data)
        .into_iter()
        .map(i32::from_le_bytes)
        .map(|d| {
            usize::try_from(d).map_err(|_| format!("corrupted .mat file: dimension {d} at byte {}", c.base))
        })
        .collect::<Result<_, _>>()?;
    let count = dims.iter().try_fold(1usize, |a, &d| a.checked_mul(d));
    // Every element needs at least one byte of the stream: a bound on what may be allocated.
    let count = count.filter(|&n| n <= c.b.len().max(1) * 8).ok_or_else(|| {
        format!("corrupted .mat file: dimensions {dims:?} at byte {} exceed the file", c.base)
    })?;
    let ne = c.elem(de.next)?;
    let name = String::from_utf8_lossy(ne.data).trim_end_matches('\0').to_string();
    let mut pos = ne.next;
    let node = if let Some(&(_, cname)) = NUMERIC.iter().find(|(k, _)| *k == class) {
        let re = c.elem(pos)?;
        let data = c.numbers(&re, pos)?;
        if data.len() != count {
            return Err(format!(
                "corrupted .mat file: the array{} at byte {} is {} ({count} values) but stores {}",
                if name.is_empty() { String::new() } else { format!(" `{name}`") },
                c.base,
                dims.iter().map(|d| d.to_string()).collect::<Vec<_>>().join("×"),
                data.len()
            ));
        }
        if complex {
            c.elem(re.next)?;
        }
        Node::Num { dims, data, class: if logical { "logical" } else { cname } }
    } else if class == 4 {
        let e = c.elem(pos)?;
        let text = match e.ty {
            MI_UTF8 | MI_UINT8 | MI_INT8 => String::from_utf8_lossy(e.data).into_owned(),
            MI_UINT16 | MI_UTF16 => {
                let u: Vec<u16> = c.words::<2>(e.data).into_iter().map(u16::from_le_bytes).collect();
                String::from_utf16_lossy(&u)
            }
            t => return Err(format!("corrupted .mat file: char data of `{name}` has type {t}")),
        };
        Node::Char { dims, text }
    } else if class == 2 || class == 3 {
        if class == 3 {
            // Object: the class name comes first; read as the struct it is.
            pos = c.elem(pos)?.next;
        }
        let le = c.elem(pos)?;
        let flen = c.numbers(&le, pos)?.first().copied().unwrap_or(0.0) as usize;
        let fe = c.elem(le.next)?;
        if flen == 0 && !fe.data.is_empty() {
            return Err(format!("corrupted .mat file: struct `{name}` has field name length 0"));
        }
        let fields: Vec<String> = if flen == 0 {
            vec![]
        } else {
            fe.data
                .chunks(flen)
                .map(|f| String::from_utf8_lossy(f).trim_end_matches('\0').to_string())
                .collect()
        };
        pos = fe.next;
        let mut elems = Vec::with_capacity(count.min(1 << 16));
        for _ in 0..count {
            let mut row = Vec::with_capacity(fields.len());
            for _ in &fields {
                let (n, next) = sub_matrix(c, pos, depth)?;
                row.push(n);
                pos = next;
            }
            elems.push(row);
        }
        if class == 3 { Node::Other { dims, class } } else { Node::Struct { dims, fields, elems } }
    } else if class == 1 {
        let mut elems = Vec::with_capacity(count.min(1 << 16));
        for _ in 0..count {
            let (n, next) = sub_matrix(c, pos, depth)?;
            elems.push(n);
            pos = next;
        }
        Node::Cell { dims, elems }
    } else {
        Node::Other { dims, class }
    };
    Ok((name, node))
}

/// A `miMATRIX` sub-element at `pos` of `c`: the node and the position after it.
fn sub_matrix(c: &Cur, pos: usize, depth: usize) -> Result<(Node, usize), Error> {
    let e = c.elem(pos)?;
    if e.ty != MI_MATRIX {
        return Err(format!(
            "corrupted .mat file: element at byte {} has type {}, expected a matrix ({MI_MATRIX})",
            c.base + pos,
            e.ty
        ));
    }
    let inner = Cur { b: e.data, le: c.le, base: c.base + pos + 8 };
    Ok((matrix(&inner, depth + 1)?.1, e.next))
}

/// The top-level variables of an inflated file (128-byte header, then `miMATRIX` elements;
/// see `super::uncompressed`), in file order.
pub fn variables(bytes: &[u8]) -> Result<Vec<(String, Node)>, Error> {
    let le = bytes.get(126..128) == Some(b"IM");
    let c = Cur { b: bytes, le, base: 0 };
    let mut pos = 128usize;
    let mut out = Vec::new();
    while pos < bytes.len() {
        let e = c.elem(pos)?;
        if e.ty == MI_MATRIX {
            let inner = Cur { b: e.data, le, base: pos + 8 };
            out.push(matrix(&inner, 0)?);
        }
        pos = e.next;
    }
    Ok(out)
}
