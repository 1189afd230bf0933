//! The column set of a stream: pass 1 of `to-csv` and `to-mat`.
//!
//! Columns are the flattened names ([`crate::flatten`]) of every record, grouped by the
//! top-level field they come from, the fields in the order they are first seen and the
//! columns of a field in the order they are first seen. Only names and kinds are kept, so
//! the pass runs in memory bounded by the number of columns, not of records.

use std::collections::HashMap;

use crate::flatten::{self, Leaf};
use imutraj_core::stream::Record;

/// What the values of a column are, the widest seen: a column with any string is text.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Kind {
    /// Only `null` (or absent).
    Empty,
    Bool,
    Num,
    Text,
}

#[derive(Debug, Clone)]
pub struct Column {
    pub name: String,
    /// Index of its top-level field in [`Columns::fields`].
    pub field: usize,
    pub kind: Kind,
    /// Made only by a `null` (a vector or object that was `null` here): dropped when the
    /// field has other columns under this name.
    null_only: bool,
}

/// Pass 1's result: every column seen.
#[derive(Debug, Default)]
pub struct Columns {
    pub fields: Vec<String>,
    field_index: HashMap<String, usize>,
    /// Columns of each field, in first-seen order.
    by_field: Vec<Vec<usize>>,
    cols: Vec<Column>,
    index: HashMap<String, usize>,
    /// Record number that last set each column (a name given twice by one record).
    stamp: Vec<usize>,
    records: usize,
}

impl Columns {
    /// Add the columns of one record.
    pub fn add(&mut self, rec: &Record) -> Result<(), String> {
        self.records += 1;
        let stamp = self.records;
        for key in rec.keys() {
            let raw = rec.raw(&key).unwrap_or("null");
            let field = match self.field_index.get(&key) {
                Some(&f) => f,
                None => {
                    self.fields.push(key.clone());
                    self.by_field.push(Vec::new());
                    self.field_index.insert(key.clone(), self.fields.len() - 1);
                    self.fields.len() - 1
                }
            };
            flatten::leaves(&key, raw, &mut |name, leaf| {
                let kind = match leaf {
                    Leaf::Null => Kind::Empty,
                    Leaf::Bool(_) => Kind::Bool,
                    Leaf::Num(_) => Kind::Num,
                    Leaf::Str(_) => Kind::Text,
                };
                let c = match self.index.get(name) {
                    Some(&c) => c,
                    None => {
                        let c = self.cols.len();
                        self.cols.push(Column { name: name.to_owned(), field, kind, null_only: true });
                        self.stamp.push(0);
                        self.by_field[field].push(c);
                        self.index.insert(name.to_owned(), c);
                        c
                    }
                };
                if self.stamp[c] == stamp {
                    return Err(format!("two values of this record give the column `{name}`"));
                }
                self.stamp[c] = stamp;
                let col = &mut self.cols[c];
                col.kind = col.kind.max(kind);
                col.null_only &= kind == Kind::Empty;
                Ok(())
            })
            .map_err(|m| format!("field `{key}`: {m}"))?;
        }
        Ok(())
    }

    /// Records added.
    pub fn records(&self) -> usize {
        self.records
    }

    /// The columns to write, in order: every field's (or those `select` names, in its order:
    /// an entry is a top-level field, all its columns, or one column's full name). A column
    /// seen only as `null` is kept unless another column of its field starts with its name
    /// and `_` (a vector `null` in some records). An entry that matches nothing is `Err`.
    pub fn ordered(&self, select: Option<&[String]>) -> Result<Vec<Column>, String> {
        let keep = |c: &Column| {
            !c.null_only
                || !self.by_field[c.field].iter().any(|&o| {
                    let o = &self.cols[o];
                    !o.null_only
                        && o.name.len() > c.name.len() + 1
                        && o.name.starts_with(&format!("{}_", c.name))
                })
        };
        let all: Vec<usize> =
            self.by_field.iter().flatten().copied().filter(|&c| keep(&self.cols[c])).collect();
        let Some(select) = select else {
            return Ok(all.into_iter().map(|c| self.cols[c].clone()).collect());
        };
        let mut out: Vec<usize> = Vec::new();
        for want in select {
            let hit: Vec<usize> = all
                .iter()
                .copied()
                .filter(|&c| self.cols[c].name == *want || self.fields[self.cols[c].field] == *want)
                .collect();
            if hit.is_empty() {
                return Err(format!("--fields: `{want}` is neither a field nor a column of the stream"));
            }
            out.extend(hit.into_iter().filter(|c| !out.contains(c)).collect::<Vec<_>>());
        }
        Ok(out.into_iter().map(|c| self.cols[c].clone()).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cols(lines: &[&str], select: Option<&[String]>) -> Result<Vec<(String, Kind)>, String> {
        let mut c = Columns::default();
        for l in lines {
            c.add(&Record::parse((*l).to_owned()).map_err(|e| e.to_string())?)?;
        }
        Ok(c.ordered(select)?.into_iter().map(|c| (c.name, c.kind)).collect())
    }

    #[test]
    fn union_in_first_seen_order_grouped_by_field() {
        let got = cols(
            &[
                r#"{"t":0,"ref_pos":null,"markers":{"O":[1,2,3]},"note":null}"#,
                r#"{"t":1,"ref_pos":[1,2,3],"markers":{"O":null,"X":[4,5,6]},"extra":true}"#,
                r#"{"t":2,"note":"s","extra":1}"#,
            ],
            None,
        )
        .unwrap();
        let names: Vec<&str> = got.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(
            names,
            [
                "t",
                "ref_pos_x",
                "ref_pos_y",
                "ref_pos_z",
                "markers_O_x",
                "markers_O_y",
                "markers_O_z",
                "markers_X_x",
                "markers_X_y",
                "markers_X_z",
                "note",
                "extra"
            ]
        );
        assert_eq!(got[10].1, Kind::Text);
        assert_eq!(got[11].1, Kind::Num);
    }

    #[test]
    fn a_field_null_everywhere_keeps_one_empty_column() {
        let got = cols(&[r#"{"t":0,"q":null}"#, r#"{"t":1,"q":null}"#], None).unwrap();
        assert_eq!(got, [("t".to_owned(), Kind::Num), ("q".to_owned(), Kind::Empty)]);
    }

    #[test]
    fn fields_select_fields_and_columns_in_their_order() {
        let lines = [r#"{"t":0,"pos_opt":[1,2,3],"q":[1,0,0,0]}"#];
        let sel = ["q".to_owned(), "pos_opt_z".to_owned(), "t".to_owned()];
        let got = cols(&lines, Some(&sel)).unwrap();
        let names: Vec<&str> = got.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["q_w", "q_x", "q_y", "q_z", "pos_opt_z", "t"]);
        let err = cols(&lines, Some(&["nope".to_owned()])).unwrap_err();
        assert!(err.contains("`nope` is neither"), "{err}");
    }

    #[test]
    fn two_values_giving_one_name_are_an_error() {
        let err = cols(&[r#"{"t":0,"a":[1,2,3],"a_x":5}"#], None).unwrap_err();
        assert!(err.contains("column `a_x`"), "{err}");
    }
}
