//! The CSV behind each figure: a header and rows of numbers (shortest round-trip form,
//! [`Num`]), text, or empty cells.

use crate::num::Num;
use std::fmt::Write;

/// One cell of a [`Table`].
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// A number, written so that it parses back to the same `f64`; a non-finite number is
    /// written as an empty cell.
    Num(f64),
    /// Text (must not contain commas, quotes or newlines; the tables here only hold names).
    Text(String),
    /// Nothing (a point the column does not have).
    Empty,
}

impl From<f64> for Cell {
    fn from(v: f64) -> Self {
        Cell::Num(v)
    }
}

impl From<Option<f64>> for Cell {
    fn from(v: Option<f64>) -> Self {
        v.map_or(Cell::Empty, Cell::Num)
    }
}

impl From<&str> for Cell {
    fn from(v: &str) -> Self {
        Cell::Text(v.to_owned())
    }
}

impl From<u64> for Cell {
    fn from(v: u64) -> Self {
        Cell::Text(v.to_string())
    }
}

/// A CSV table with a header row.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Table {
    header: Vec<String>,
    rows: Vec<Vec<Cell>>,
}

impl Table {
    /// An empty table with these column names.
    pub fn new<S: Into<String>>(header: impl IntoIterator<Item = S>) -> Self {
        Self {
            header: header.into_iter().map(Into::into).collect(),
            rows: Vec::new(),
        }
    }

    /// Append a row; it must have one cell per column (a programming error otherwise).
    pub fn push(&mut self, row: Vec<Cell>) {
        debug_assert_eq!(row.len(), self.header.len(), "one cell per column");
        self.rows.push(row);
    }

    /// Number of data rows.
    #[cfg(test)]
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// The CSV text, `\n` line ends.
    pub fn to_csv(&self) -> String {
        let mut s = self.header.join(",");
        s.push('\n');
        for row in &self.rows {
            for (i, c) in row.iter().enumerate() {
                if i > 0 {
                    s.push(',');
                }
                match c {
                    Cell::Num(v) if v.is_finite() => {
                        let _ = write!(s, "{}", Num(*v));
                    }
                    Cell::Num(_) | Cell::Empty => {}
                    Cell::Text(t) => s.push_str(t),
                }
            }
            s.push('\n');
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_round_trips_numbers_and_leaves_gaps_empty() {
        let mut t = Table::new(["a", "b", "c"]);
        t.push(vec![0.1.into(), None.into(), "x".into()]);
        t.push(vec![(1.0 / 3.0).into(), f64::NAN.into(), 7u64.into()]);
        assert_eq!(t.len(), 2);
        let csv = t.to_csv();
        assert_eq!(csv, "a,b,c\n0.1,,x\n0.3333333333333333,,7\n");
    }
}
