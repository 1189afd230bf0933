//! The export subcommands of `imutraj-stream`: a stream as CSV (`to-csv`) or as a MATLAB
//! level-5 MAT-file (`to-mat`), so results open in spreadsheets, pandas, R and MATLAB.
//! (`cat` and `count` live in `imutraj_core::stream_tool`, the reader's speed benchmark.)
//!
//! Both read the stream twice with the project's reader ([`imutraj_core::twopass`]): pass
//! 1 finds the columns ([`columns`]), pass 2 writes them. A file is opened again; standard
//! input is copied to a temporary file during pass 1. `to-csv` thereby runs in memory
//! bounded by the number of columns; `to-mat` holds the columns it writes (8 bytes a
//! numeric cell, the size of the file; MATLAB loads the whole file anyway). The naming
//! and cell rules are in docs/imutraj-stream.md.

pub mod columns;
pub mod flatten;
pub mod mat;

use std::collections::HashMap;
use std::fs::File;
use std::io::{BufRead, BufWriter, Write};
use std::path::Path;

use columns::{Column, Columns, Kind};
use flatten::Leaf;
use imutraj_core::cli;
use imutraj_core::error::{Error, Result};
use imutraj_core::stream::{Reader, Record};
use imutraj_core::twopass::{self, FirstPass, SecondPass};

/// Options of `to-csv`.
#[derive(Debug, Clone)]
pub struct CsvOptions {
    /// Fields or columns to write, in this order (all when `None`).
    pub fields: Option<Vec<String>>,
    /// Cell separator: `,`, `;` or a tab.
    pub delimiter: u8,
    /// Text of a `null` or absent value.
    pub na: String,
}

impl Default for CsvOptions {
    fn default() -> Self {
        CsvOptions { fields: None, delimiter: b',', na: String::new() }
    }
}

/// Pass 1: the columns of every record of `r`, each record kept for pass 2.
fn first_pass<R: BufRead>(r: &mut Reader<R>, reread: Option<&Path>) -> Result<(Columns, SecondPass)> {
    let mut keep = FirstPass::new(reread, "imutraj-stream-export")?;
    let mut cols = Columns::default();
    while let Some(rec) = r.next_record()? {
        cols.add(&rec).map_err(|m| r.err(m))?;
        keep.keep(&rec)?;
        r.recycle(rec);
    }
    Ok((cols, keep.finish()?))
}

/// Pass 2: `each(record)` for the records of pass 1 again, checked to be as many.
fn second_pass(
    again: &SecondPass,
    input: &str,
    n: usize,
    mut each: impl FnMut(&Record) -> Result<()>,
) -> Result<()> {
    let mut lines = again.lines(input)?;
    let mut seen = 0usize;
    let mut spare = Record::new();
    while let Some(line) = lines.next_line()? {
        let text = std::str::from_utf8(line).map_err(|_| twopass::changed(input))?;
        let rec = Record::reparse(spare, text).map_err(|_| twopass::changed(input))?;
        seen += 1;
        if seen > n {
            return Err(twopass::changed(input));
        }
        each(&rec)?;
        spare = rec;
    }
    if seen != n {
        return Err(twopass::changed(input));
    }
    Ok(())
}

/// The selected columns and a map from each flattened name to its position.
fn layout(
    cols: &Columns,
    fields: Option<&[String]>,
    input: &str,
) -> Result<(Vec<Column>, HashMap<String, usize>)> {
    let chosen = cols.ordered(fields).map_err(|m| Error::usage(format!("{input}: {m}")))?;
    let index = chosen.iter().enumerate().map(|(i, c)| (c.name.clone(), i)).collect();
    Ok((chosen, index))
}

/// Append `s` as one CSV cell (RFC 4180 §2: quoted when it holds the delimiter, a quote,
/// CR or LF, quotes doubled). `always` quotes it anyway (an empty string, so that it
/// differs from an empty cell).
pub fn push_cell(out: &mut Vec<u8>, s: &str, delimiter: u8, always: bool) {
    let needs = always || s.bytes().any(|b| b == delimiter || b == b'"' || b == b'\n' || b == b'\r');
    if !needs {
        out.extend_from_slice(s.as_bytes());
        return;
    }
    out.push(b'"');
    for b in s.bytes() {
        if b == b'"' {
            out.push(b'"');
        }
        out.push(b);
    }
    out.push(b'"');
}

/// `to-csv` on a reader: the header row, then one row a record, to `out`. `reread` is the
/// input's path when it can be opened again ([`cli::rereadable`]).
pub fn csv<R: BufRead>(
    r: &mut Reader<R>,
    reread: Option<&Path>,
    opts: &CsvOptions,
    out: &mut impl Write,
) -> Result<()> {
    let input = r.name().to_owned();
    let (cols, again) = first_pass(r, reread)?;
    let (chosen, index) = layout(&cols, opts.fields.as_deref(), &input)?;
    let io = |e: std::io::Error| Error::io(cli::STDOUT, &e);
    let d = opts.delimiter;
    let mut buf = Vec::with_capacity(1 << 16);
    if chosen.is_empty() {
        return Ok(());
    }
    for (i, c) in chosen.iter().enumerate() {
        if i > 0 {
            buf.push(d);
        }
        push_cell(&mut buf, &c.name, d, false);
    }
    buf.push(b'\n');
    // One row: each cell's text and whether it is a string (quoted when empty).
    let mut cells: Vec<Option<(String, bool)>> = vec![None; chosen.len()];
    second_pass(&again, &input, cols.records(), |rec| {
        cells.iter_mut().for_each(|c| *c = None);
        for key in rec.keys() {
            let raw = rec.raw(&key).unwrap_or("null");
            flatten::leaves(&key, raw, &mut |name, leaf| {
                if let Some(&i) = index.get(name) {
                    cells[i] = match leaf {
                        Leaf::Num(t) => Some((t.to_owned(), false)),
                        Leaf::Bool(b) => Some((b.to_string(), false)),
                        Leaf::Str(s) => Some((s, true)),
                        Leaf::Null => None,
                    };
                }
                Ok(())
            })
            .map_err(|_| twopass::changed(&input))?;
        }
        for (i, c) in cells.iter().enumerate() {
            if i > 0 {
                buf.push(d);
            }
            match c {
                Some((s, is_str)) => push_cell(&mut buf, s, d, *is_str && s.is_empty()),
                None => push_cell(&mut buf, &opts.na, d, false),
            }
        }
        buf.push(b'\n');
        if buf.len() >= 1 << 16 {
            out.write_all(&buf).map_err(io)?;
            buf.clear();
        }
        Ok(())
    })?;
    out.write_all(&buf).map_err(io)?;
    out.flush().map_err(io)
}

/// `imutraj-stream to-csv`: `input` (`None` or `-` = stdin) to standard output.
pub fn to_csv(input: Option<&Path>, opts: &CsvOptions) -> Result<()> {
    let mut r = cli::reader(input)?;
    let mut out = BufWriter::with_capacity(1 << 16, std::io::stdout().lock());
    csv(&mut r, cli::rereadable(input), opts, &mut out)
}

/// One column of a MAT-file being filled.
enum Store {
    Num(Vec<f64>),
    Text(Vec<String>),
}

/// `to-mat` on a reader: the bytes of the MAT-file.
pub fn mat<R: BufRead>(
    r: &mut Reader<R>,
    reread: Option<&Path>,
    fields: Option<&[String]>,
) -> Result<Vec<u8>> {
    let input = r.name().to_owned();
    let (cols, again) = first_pass(r, reread)?;
    let (chosen, index) = layout(&cols, fields, &input)?;
    let n = cols.records();
    if n > mat::MAX_ROWS {
        return Err(Error::data_in(
            input,
            format!("{n} records: a MAT-file variable holds at most {}", mat::MAX_ROWS),
        ));
    }
    let mut names: HashMap<String, &str> = HashMap::new();
    for c in &chosen {
        let v = mat::var_name(&c.name);
        if let Some(other) = names.insert(v.clone(), &c.name) {
            return Err(Error::data_in(
                input,
                format!("columns `{other}` and `{}` both give the MATLAB variable name `{v}`", c.name),
            ));
        }
    }
    let mut store: Vec<Store> = chosen
        .iter()
        .map(|c| match c.kind {
            Kind::Text => Store::Text(vec![String::new(); n]),
            _ => Store::Num(vec![f64::NAN; n]),
        })
        .collect();
    let mut row = 0usize;
    second_pass(&again, &input, n, |rec| {
        for key in rec.keys() {
            let raw = rec.raw(&key).unwrap_or("null");
            flatten::leaves(&key, raw, &mut |name, leaf| {
                let Some(&i) = index.get(name) else { return Ok(()) };
                match (&mut store[i], leaf) {
                    (_, Leaf::Null) => {}
                    (Store::Num(v), Leaf::Num(t)) => v[row] = t.parse::<f64>().map_err(|e| e.to_string())?,
                    (Store::Num(v), Leaf::Bool(b)) => v[row] = f64::from(u8::from(b)),
                    (Store::Text(v), Leaf::Num(t)) => v[row] = t.to_owned(),
                    (Store::Text(v), Leaf::Bool(b)) => v[row] = b.to_string(),
                    (Store::Text(v), Leaf::Str(s)) => v[row] = s,
                    (Store::Num(_), Leaf::Str(_)) => return Err("a string in a numeric column".into()),
                }
                Ok(())
            })
            .map_err(|_| twopass::changed(&input))?;
        }
        row += 1;
        Ok(())
    })?;
    let mut out = mat::header().to_vec();
    let io = |e: std::io::Error| Error::data_in(input.clone(), e.to_string());
    for (c, s) in chosen.iter().zip(&store) {
        let name = mat::var_name(&c.name);
        match s {
            Store::Num(v) => mat::write_doubles(&mut out, &name, v).map_err(io)?,
            Store::Text(v) => mat::write_strings(&mut out, &name, v).map_err(io)?,
        }
    }
    Ok(out)
}

/// `imutraj-stream to-mat`: `input` to the MAT-file `out` (written only when the whole
/// stream was read without error).
pub fn to_mat(input: Option<&Path>, out: &Path, fields: Option<&[String]>) -> Result<()> {
    let mut r = cli::reader(input)?;
    let bytes = mat(&mut r, cli::rereadable(input), fields)?;
    let name = out.display().to_string();
    let mut f = File::create(out).map_err(|e| Error::io(name.clone(), &e))?;
    f.write_all(&bytes).map_err(|e| Error::io(name, &e))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run_csv(text: &str, opts: &CsvOptions) -> Result<String> {
        let mut r = Reader::new(text.as_bytes(), "in");
        let mut out = Vec::new();
        csv(&mut r, None, opts, &mut out)?;
        Ok(String::from_utf8(out).unwrap())
    }

    #[test]
    fn cells_are_quoted_per_rfc_4180() {
        let mut b = Vec::new();
        for s in ["plain", "a,b", "say \"hi\"", "two\nlines", ""] {
            push_cell(&mut b, s, b',', false);
            b.push(b'|');
        }
        assert_eq!(String::from_utf8(b).unwrap(), "plain|\"a,b\"|\"say \"\"hi\"\"\"|\"two\nlines\"||");
        let mut b = Vec::new();
        push_cell(&mut b, "a,b", b';', false);
        push_cell(&mut b, "", b';', true);
        assert_eq!(b, b"a,b\"\"");
    }

    #[test]
    fn a_stream_becomes_a_table_with_its_exact_numbers() {
        let text = concat!(
            r#"{"t":0,"pos_opt":[0.10,-2e-3,1E+2],"q":null,"note":"a, \"b\""}"#,
            "\n",
            r#"{"t":0.5,"q":[1,0,0,0.0],"note":"","sat":true}"#,
            "\n"
        );
        let got = run_csv(text, &CsvOptions::default()).unwrap();
        assert_eq!(
            got,
            "t,pos_opt_x,pos_opt_y,pos_opt_z,q_w,q_x,q_y,q_z,note,sat\n\
             0,0.10,-2e-3,1E+2,,,,,\"a, \"\"b\"\"\",\n\
             0.5,,,,1,0,0,0.0,\"\",true\n"
        );
        let opts =
            CsvOptions { fields: Some(vec!["sat".into(), "q_z".into()]), delimiter: b'\t', na: "NA".into() };
        assert_eq!(run_csv(text, &opts).unwrap(), "sat\tq_z\nNA\tNA\ntrue\t0.0\n");
    }

    /// Round trip: every cell of the CSV, read back with a minimal RFC 4180 reader, is the
    /// JSON text (numbers) or the string of the record it came from.
    #[test]
    fn round_trip_of_a_small_stream() {
        let recs = [
            r#"{"t":1e-3,"acc":[0,-0.0,9.80665],"label":"x\"y,z","ref_q":[0.7071067811865476,0,0,-0.7071067811865475]}"#,
            r#"{"t":0.002,"acc":[1.5,2.25,-3.125],"label":"line\nbreak","ref_q":null}"#,
        ];
        let text = recs.join("\n");
        let got = run_csv(&text, &CsvOptions::default()).unwrap();
        let rows = parse_csv(&got);
        assert_eq!(
            rows[0],
            ["t", "acc_x", "acc_y", "acc_z", "label", "ref_q_w", "ref_q_x", "ref_q_y", "ref_q_z"]
        );
        for (line, row) in recs.iter().zip(&rows[1..]) {
            let v: serde_json::Value = serde_json::from_str(line).unwrap();
            assert_eq!(row[0], line[5..].split(',').next().unwrap());
            let acc = v["acc"].as_array().unwrap();
            for k in 0..3 {
                // The cell parses to the same f64 as the JSON and keeps its text (`-0.0`).
                assert_eq!(row[1 + k].parse::<f64>().unwrap().to_bits(), acc[k].as_f64().unwrap().to_bits());
            }
            assert_eq!(row[4], v["label"].as_str().unwrap());
            match v["ref_q"].as_array() {
                Some(q) => (0..4)
                    .for_each(|k| assert_eq!(row[5 + k].parse::<f64>().unwrap(), q[k].as_f64().unwrap())),
                None => assert!(row[5..].iter().all(String::is_empty)),
            }
        }
        assert_eq!(rows[1][2], "-0.0");
    }

    fn parse_csv(s: &str) -> Vec<Vec<String>> {
        let (mut rows, mut row, mut cell, mut quoted, mut it) =
            (vec![], vec![], String::new(), false, s.chars().peekable());
        while let Some(c) = it.next() {
            match (quoted, c) {
                (true, '"') if it.peek() == Some(&'"') => {
                    it.next();
                    cell.push('"');
                }
                (true, '"') => quoted = false,
                (true, c) => cell.push(c),
                (false, '"') => quoted = true,
                (false, ',') => row.push(std::mem::take(&mut cell)),
                (false, '\n') => {
                    row.push(std::mem::take(&mut cell));
                    rows.push(std::mem::take(&mut row));
                }
                (false, c) => cell.push(c),
            }
        }
        rows
    }

    #[test]
    fn an_empty_stream_writes_nothing() {
        assert_eq!(run_csv("", &CsvOptions::default()).unwrap(), "");
    }

    #[test]
    fn bad_data_is_located() {
        let e =
            run_csv("{\"t\":0}\n{\"t\":1,\"a\":[1,2,3],\"a_x\":2}\n", &CsvOptions::default()).unwrap_err();
        assert_eq!(e.to_string(), "in:2: field `a_x`: two values of this record give the column `a_x`");
        let opts = CsvOptions { fields: Some(vec!["b".into()]), ..CsvOptions::default() };
        let e = run_csv("{\"t\":0}\n", &opts).unwrap_err();
        assert_eq!(e.exit_code(), 2);
    }
}
