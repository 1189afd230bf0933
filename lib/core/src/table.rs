//! One Markdown table writer for every tool that prints a table (`score`'s Table 3.1 and
//! Table 2.1 layouts, `score segments`), so they share one layout: `| a | b |` rows, a
//! `|---|--:|` rule, cells written as given (a caller escapes a `|` inside a cell as `\|`).

/// Alignment of a column, as the rule under the header states it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Align {
    /// `---`: the renderer's default (left).
    Left,
    /// `--:`: numbers.
    Right,
}

/// A Markdown table: a header, one alignment per column, rows of cells.
#[derive(Debug, Clone, Default)]
pub struct Table {
    header: Vec<String>,
    align: Vec<Align>,
    rows: Vec<Vec<String>>,
}

impl Table {
    /// A table with these columns (header text, alignment) and no rows.
    pub fn new<S: Into<String>>(columns: impl IntoIterator<Item = (S, Align)>) -> Table {
        let (header, align) = columns.into_iter().map(|(h, a)| (h.into(), a)).unzip();
        Table { header, align, rows: Vec::new() }
    }

    /// Append one row (one cell per column).
    pub fn row(&mut self, cells: Vec<String>) {
        self.rows.push(cells);
    }

    /// The table as Markdown, every line ending in `\n`.
    pub fn render(&self) -> String {
        let line = |cells: &[String]| format!("| {} |\n", cells.join(" | "));
        let mut s = line(&self.header);
        for a in &self.align {
            s.push_str(match a {
                Align::Left => "|---",
                Align::Right => "|--:",
            });
        }
        s.push_str("|\n");
        for r in &self.rows {
            s.push_str(&line(r));
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_rule_and_rows() {
        let mut t = Table::new([("name", Align::Left), ("n", Align::Right)]);
        assert_eq!(t.render(), "| name | n |\n|---|--:|\n");
        t.row(vec!["a".into(), "1".into()]);
        t.row(vec![String::new(), "2".into()]);
        assert_eq!(t.render(), "| name | n |\n|---|--:|\n| a | 1 |\n|  | 2 |\n");
    }
}
