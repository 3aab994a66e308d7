//! The CSV behind each figure: a header and rows of numbers (shortest round-trip form,
//! [`Num`]), text, or empty cells, written through `csv::Writer` (text is quoted when it
//! needs it).

use leverarm_tools::Num;

/// One cell of a [`Table`].
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// A number, written so that it parses back to the same `f64`; a non-finite number is
    /// written as an empty cell.
    Num(f64),
    /// Text (quoted when it holds a comma, quote or newline).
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
        let mut w = csv::WriterBuilder::new().from_writer(Vec::new());
        // writing to memory cannot fail
        let _ = w.write_record(&self.header);
        for row in &self.rows {
            for c in row {
                let cell = match c {
                    Cell::Num(v) if v.is_finite() => Num(*v).to_string(),
                    Cell::Num(_) | Cell::Empty => String::new(),
                    Cell::Text(t) => t.clone(),
                };
                let _ = w.write_field(cell);
            }
            let _ = w.write_record(None::<&[u8]>);
        }
        let bytes = w.into_inner().unwrap_or_default();
        String::from_utf8(bytes).unwrap_or_default()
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

    #[test]
    fn text_with_commas_and_quotes_round_trips() {
        let mut t = Table::new(["name", "v"]);
        t.push(vec!["a, \"b\"\nc".into(), 1.5.into()]);
        let csv = t.to_csv();
        let mut r = csv::Reader::from_reader(csv.as_bytes());
        let rec = r.records().next().unwrap().unwrap();
        assert_eq!((&rec[0], &rec[1]), ("a, \"b\"\nc", "1.5"));
    }
}
