//! CSV input: [`CsvReader`] finds columns by name in the header and parses each needed cell
//! as a finite `f64`, with errors that name the line (the header is line 1) and the column.
//!
//! The reader is strict about the file and lenient about what it does not use:
//!
//! * a quoted field that is never closed is an error naming the line and column where its
//!   quote opens (the csv crate would otherwise read the rest of the file as one cell and
//!   drop every row after it); every record must have as many fields as the header;
//! * cells are bytes until they are used: invalid UTF-8 in a column the command does not
//!   read is not an error, in one it reads it is.
//!
//! The end of the input is found with an end mark ([`EndMark`]): after the last byte of the
//! file the reader sees `\n`, a record of its own, `\n`. A record that runs into the mark
//! began with an unterminated quote.

use crate::error::CliError;
use crate::options::parse_finite;
use crate::text::{list, quote};
use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};

/// What follows the input: it ends an unquoted last line, and is a record of its own unless
/// an open quote swallows it.
const END_MARK: &[u8] = b"\n\0leverarm: end of input\0\n";
/// The one field of the end mark's record.
const END_FIELD: &[u8] = b"\0leverarm: end of input\0";

/// A set of columns of a [`CsvReader`], found by name in its header.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Columns {
    names: Vec<String>,
    fields: Vec<usize>,
}

impl Columns {
    /// Number of columns.
    pub fn len(&self) -> usize {
        self.names.len()
    }
}

/// A CSV input with a header row, read record by record. Columns are found by their
/// header names (surrounding spaces trimmed); other columns are ignored and never decoded. Every record must
/// have as many fields as the header; blank lines and a trailing newline are ignored.
///
/// ```ignore
/// let mut csv = CsvReader::open(path)?;
/// let accel = csv.columns(&reading_columns(n))?;     // error names every missing column
/// let time = csv.optional_columns(&["t"])?;           // Option<Columns>
/// let mut a = vec![0.0; accel.len()];
/// while csv.next_record()? {
///     csv.parse(&accel, &mut a)?;                     // error names line and column
/// }
/// ```
#[derive(Debug)]
pub struct CsvReader<R> {
    path: PathBuf,
    reader: csv::Reader<LineCounter<EndMark<R>>>,
    header: Vec<String>,
    record: csv::ByteRecord,
    line: u64,
}

/// The input followed by [`END_MARK`]; counts the input's newlines.
#[derive(Debug)]
struct EndMark<R> {
    inner: R,
    /// Newlines in the input read so far.
    newlines: u64,
    /// The input has ended (and `len` is its length).
    ended: bool,
    /// Bytes of the mark given out.
    marked: usize,
}

impl<R: Read> Read for EndMark<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        if !self.ended {
            let n = self.inner.read(buf)?;
            if n > 0 || buf.is_empty() {
                self.newlines += buf[..n].iter().filter(|&&b| b == b'\n').count() as u64;
                return Ok(n);
            }
            self.ended = true;
        }
        let rest = &END_MARK[self.marked..];
        let n = rest.len().min(buf.len());
        buf[..n].copy_from_slice(&rest[..n]);
        self.marked += n;
        Ok(n)
    }
}

/// A reader that remembers where the newlines are, so that a record's line number is exact
/// even after blank lines (which the csv crate skips without counting them in the record's
/// position). Only the newlines beyond the last query are kept (the csv read-ahead window).
#[derive(Debug)]
struct LineCounter<R> {
    inner: R,
    offset: u64,
    newlines: std::collections::VecDeque<u64>,
    passed: u64,
}

impl<R: Read> Read for LineCounter<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        for (i, &b) in buf[..n].iter().enumerate() {
            if b == b'\n' {
                self.newlines.push_back(self.offset + i as u64);
            }
        }
        self.offset += n as u64;
        Ok(n)
    }
}

impl<R> LineCounter<R> {
    /// 1-based line of byte `at`; calls must not go backwards.
    fn line_of(&mut self, at: u64) -> u64 {
        while self.newlines.front().is_some_and(|&o| o < at) {
            self.newlines.pop_front();
            self.passed += 1;
        }
        self.passed + 1
    }
}

impl CsvReader<File> {
    /// Open `path` and read its header.
    ///
    /// # Errors
    /// [`CliError::Read`] when it cannot be opened; see [`CsvReader::from_reader`].
    pub fn open(path: &Path) -> Result<Self, CliError> {
        let file = File::open(path).map_err(|source| CliError::Read {
            what: "input CSV",
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_reader(path, file)
    }
}

impl<R: Read> CsvReader<R> {
    /// Read the header of `reader`; `path` names the input in messages.
    ///
    /// # Errors
    /// [`CliError::Csv`] for an empty input, a malformed header, or an empty column name.
    pub fn from_reader(path: impl Into<PathBuf>, reader: R) -> Result<Self, CliError> {
        let counter = LineCounter {
            inner: EndMark {
                inner: reader,
                newlines: 0,
                ended: false,
                marked: 0,
            },
            offset: 0,
            newlines: std::collections::VecDeque::new(),
            passed: 0,
        };
        let reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .from_reader(counter);
        let mut this = Self {
            path: path.into(),
            reader,
            header: Vec::new(),
            record: csv::ByteRecord::new(),
            line: 1,
        };
        if !this.read_next()? {
            return Err(this.error(None, None, "empty input, expected a header row".to_owned()));
        }
        this.header = this
            .record
            .iter()
            .map(|f| String::from_utf8_lossy(f).trim().to_owned())
            .collect();
        if let Some(k) = this.header.iter().position(String::is_empty) {
            let line = this.line;
            return Err(this.error(
                Some(line),
                None,
                format!("header field {} has an empty name", k + 1),
            ));
        }
        Ok(this)
    }

    fn error(&self, line: Option<u64>, column: Option<String>, message: String) -> CliError {
        CliError::Csv {
            path: self.path.clone(),
            line,
            column,
            message,
        }
    }

    /// The name of field `k` for a message: its header name, or `field k+1` (in the header
    /// itself, or beyond it).
    fn field_name(&self, k: usize) -> String {
        self.header
            .get(k)
            .map_or_else(|| format!("field {}", k + 1), |h| quote(h))
    }

    /// Read one record and set `self.line` to the line it starts on; `false` at the end.
    fn read_next(&mut self) -> Result<bool, CliError> {
        let result = self.reader.read_byte_record(&mut self.record);
        // the byte before the reader's position is the record's last one (its terminator, or
        // its last character at the end of the input)
        let end = self.reader.position().byte();
        let last = self.reader.get_mut().line_of(end.saturating_sub(1));
        match result {
            Ok(false) => Ok(false),
            Ok(true) => {
                let inner = self
                    .record
                    .as_slice()
                    .iter()
                    .filter(|&&b| b == b'\n')
                    .count() as u64;
                self.line = last.saturating_sub(inner).max(1);
                self.check_end(last)
            }
            Err(e) => Err(self.csv_error(last, e)),
        }
    }

    /// After a record that ends on line `last`: `false` for the end mark's own record, an
    /// error for a record that ran into the mark. The input's last line is `newlines + 1`.
    fn check_end(&self, last: u64) -> Result<bool, CliError> {
        let mark = &self.reader.get_ref().inner;
        if !mark.ended {
            return Ok(true);
        }
        if self.record.len() == 1 && self.record.get(0) == Some(END_FIELD) {
            return Ok(false);
        }
        if last <= mark.newlines + 1 {
            // a record inside the input (the mark's first newline may end it)
            return Ok(true);
        }
        // the mark is inside the last field: its quote was never closed. The record holds
        // every newline from its first line to the end of the mark (the input's, then the
        // mark's two), so it starts on line `newlines + 2 + 1 - (its newlines)`.
        let newlines = |f: &[u8]| f.iter().filter(|&&b| b == b'\n').count() as u64;
        let inner: u64 = self.record.iter().map(newlines).sum();
        let start = (mark.newlines + 3).saturating_sub(inner).max(1);
        let k = self.record.len().saturating_sub(1);
        let before: u64 = (0..k)
            .filter_map(|i| self.record.get(i))
            .map(newlines)
            .sum();
        Err(self.error(
            Some(start + before),
            Some(self.field_name(k)),
            "unterminated quoted field: its opening quote is never closed".to_owned(),
        ))
    }

    fn csv_error(&self, line: u64, e: csv::Error) -> CliError {
        let message = e.to_string();
        match e.into_kind() {
            csv::ErrorKind::Io(source) => CliError::Read {
                what: "input CSV",
                path: self.path.clone(),
                source,
            },
            _ => self.error(Some(line), None, message),
        }
    }

    /// Whether the header has a column `name`.
    pub fn has(&self, name: &str) -> bool {
        self.header.iter().any(|h| h == name)
    }

    /// Find the columns `names` in the header.
    ///
    /// # Errors
    /// [`CliError::Csv`] naming every missing column, or a needed column that appears more
    /// than once.
    pub fn columns<S: AsRef<str>>(&self, names: &[S]) -> Result<Columns, CliError> {
        // one pass over the header: the first two fields of each name (a lookup per name
        // would make a wide input's set-up quadratic in its column count)
        let mut index: std::collections::HashMap<&str, (usize, Option<usize>)> =
            std::collections::HashMap::with_capacity(self.header.len());
        for (k, h) in self.header.iter().enumerate() {
            index
                .entry(h.as_str())
                .and_modify(|e| {
                    e.1.get_or_insert(k);
                })
                .or_insert((k, None));
        }
        let mut fields = Vec::with_capacity(names.len());
        let mut missing = Vec::new();
        for name in names {
            let name = name.as_ref();
            match index
                .get(name)
                .copied()
                .map_or((None, None), |(a, b)| (Some(a), b))
            {
                (Some(k), None) => fields.push(k),
                (Some(a), Some(b)) => {
                    return Err(self.error(
                        Some(1),
                        Some(name.to_owned()),
                        format!(
                            "column appears more than once in the header (fields {} and {})",
                            a + 1,
                            b + 1
                        ),
                    ));
                }
                (None, _) => missing.push(name),
            }
        }
        if !missing.is_empty() {
            let plural = if missing.len() == 1 { "" } else { "s" };
            return Err(self.error(
                Some(1),
                None,
                format!(
                    "missing column{plural} {} in the header (found: {})",
                    list(&missing),
                    list(&self.header)
                ),
            ));
        }
        Ok(Columns {
            names: names.iter().map(|n| n.as_ref().to_owned()).collect(),
            fields,
        })
    }

    /// The columns `names` if the header has all of them, `None` if it has none of them.
    ///
    /// # Errors
    /// [`CliError::Csv`] when only some are present (naming the missing ones).
    pub fn optional_columns<S: AsRef<str>>(
        &self,
        names: &[S],
    ) -> Result<Option<Columns>, CliError> {
        if names.iter().any(|n| self.has(n.as_ref())) {
            self.columns(names).map(Some)
        } else {
            Ok(None)
        }
    }

    /// Advance to the next record; `false` at the end of the input. The record must have as
    /// many fields as the header.
    ///
    /// # Errors
    /// [`CliError::Csv`] naming the line for a wrong field count, and the line and column of
    /// an unterminated quote; [`CliError::Read`] for an I/O error.
    pub fn next_record(&mut self) -> Result<bool, CliError> {
        if !self.read_next()? {
            return Ok(false);
        }
        if self.record.len() != self.header.len() {
            return Err(self.error(
                Some(self.line),
                None,
                format!(
                    "expected {} fields as in the header, found {}",
                    self.header.len(),
                    self.record.len()
                ),
            ));
        }
        Ok(true)
    }

    /// The 1-based line of the current record (1 before the first record: the header).
    pub fn line(&self) -> u64 {
        self.line
    }

    /// Parse the cells of `columns` of the current record into `out`, as finite numbers.
    /// Allocation-free on success.
    ///
    /// # Errors
    /// [`CliError::Csv`] naming the line and column of an empty, non-UTF-8, unparsable or
    /// non-finite cell, or `out` of the wrong length.
    pub fn parse(&self, columns: &Columns, out: &mut [f64]) -> Result<(), CliError> {
        if out.len() != columns.len() {
            return Err(self.error(
                Some(self.line),
                None,
                format!(
                    "internal: {} cells requested into {} slots",
                    columns.len(),
                    out.len()
                ),
            ));
        }
        for ((o, &field), name) in out.iter_mut().zip(&columns.fields).zip(&columns.names) {
            let bytes = self.record.get(field).unwrap_or(b"");
            let at = |message| self.error(Some(self.line), Some(name.clone()), message);
            let cell = std::str::from_utf8(bytes)
                .map_err(|_| at("invalid UTF-8 (expected a number)".to_owned()))?;
            *o = parse_finite(cell).map_err(at)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reader(text: &str) -> CsvReader<&[u8]> {
        CsvReader::from_reader("in.csv", text.as_bytes()).unwrap()
    }

    /// Every remaining record's `columns`, row-major.
    fn read_all<R: Read>(r: &mut CsvReader<R>, columns: &Columns) -> Result<Vec<f64>, CliError> {
        let mut out = Vec::new();
        let mut row = vec![0.0; columns.len()];
        while r.next_record()? {
            r.parse(columns, &mut row)?;
            out.extend_from_slice(&row);
        }
        Ok(out)
    }

    #[test]
    fn csv_finds_columns_by_name() {
        let mut r = reader(" t , junk,a2,a1\n0, x ,2.5, -1\n1,y,3,4\n");
        assert!(r.has("t") && !r.has("a3"));
        let cols = r.columns(&["a1", "a2"]).unwrap();
        let t = r.optional_columns(&["t"]).unwrap().unwrap();
        assert!(r.optional_columns(&["wx", "wy", "wz"]).unwrap().is_none());
        let mut v = [0.0; 2];
        let mut tv = [0.0];
        assert!(r.next_record().unwrap());
        assert_eq!(r.line(), 2);
        r.parse(&cols, &mut v).unwrap();
        r.parse(&t, &mut tv).unwrap();
        assert_eq!((v, tv), ([-1.0, 2.5], [0.0]));
        assert!(r.next_record().unwrap());
        r.parse(&cols, &mut v).unwrap();
        assert_eq!(v, [4.0, 3.0]);
        assert!(!r.next_record().unwrap());
        assert!(!r.next_record().unwrap());
    }

    #[test]
    fn csv_errors_name_line_and_column() {
        let r = reader("a1,a2\n1,2\n");
        let e = r
            .columns(&["a1", "a2", "a3", "a4"])
            .unwrap_err()
            .to_string();
        assert!(e.contains("missing columns a3, a4"), "{e}");
        let e = reader("wx,wy\n").optional_columns(&["wx", "wy", "wz"]);
        assert!(e.unwrap_err().to_string().contains("missing column wz"));
        let e = reader("a1,a1\n").columns(&["a1"]).unwrap_err().to_string();
        assert!(e.contains("more than once"), "{e}");

        let mut r = reader("a1,a2\n1,2\n3\n");
        assert!(r.next_record().unwrap());
        let e = r.next_record().unwrap_err().to_string();
        assert_eq!(
            e,
            "in.csv, line 3: expected 2 fields as in the header, found 1"
        );

        for (cell, what) in [
            ("abc", "cannot parse `abc`"),
            ("NaN", "not finite"),
            ("inf", "not finite"),
            ("1e999", "not finite"),
            ("", "empty value"),
        ] {
            let text = format!("a1,a2\n1,2\n3,{cell}\n");
            let mut r = reader(&text);
            let cols = r.columns(&["a1", "a2"]).unwrap();
            let mut v = [0.0; 2];
            r.next_record().unwrap();
            r.parse(&cols, &mut v).unwrap();
            r.next_record().unwrap();
            let e = r.parse(&cols, &mut v).unwrap_err().to_string();
            assert!(e.starts_with("in.csv, line 3, column `a2`: "), "{e}");
            assert!(e.contains(what), "{e}");
        }
        assert!(CsvReader::from_reader("e.csv", &b""[..]).is_err());
        assert!(CsvReader::from_reader("e.csv", &b"a1,,a2\n"[..]).is_err());
    }

    #[test]
    fn csv_skips_blank_lines_and_counts_them() {
        let mut r = reader("a1\n1\n\n2\n\n");
        let c = r.columns(&["a1"]).unwrap();
        assert_eq!(read_all(&mut r, &c).unwrap(), vec![1.0, 2.0]);
        // the line of a bad value, after blank lines, with or without a final newline, CRLF,
        // and after a quoted field spanning two lines
        for (text, line) in [
            ("a1\n1\n\nx\n", 4),
            ("a1\n1\n\nx", 4),
            ("a1\n\n\n1\n\n\n\nx", 8),
            ("a1\r\n1\r\n\r\nx\r\n", 4),
            ("a1,b\n1,\"two\nlines\"\nx,3\n", 4),
            ("a1,b\n1,2\nx,\"two\nlines\"\n", 3),
        ] {
            let mut r = reader(text);
            let c = r.columns(&["a1"]).unwrap();
            let e = read_all(&mut r, &c).unwrap_err().to_string();
            assert!(e.contains(&format!("line {line},")), "{text:?}: {e}");
        }
    }

    #[test]
    fn unterminated_quotes_are_errors_where_they_open() {
        for (text, at) in [
            ("a1,b\n1,x\n2,\"y\n3,z\n", "line 3, column `b`"),
            ("a1,b\n1,x\n2,\"y", "line 3, column `b`"),
            ("a1,b\n1,\"p\nq\"\n2,\"y\n\n3,z\n", "line 4, column `b`"),
            (
                "a1,b\n1,\"two\nlines\",\"oops\n",
                "line 3, column `field 3`",
            ),
        ] {
            let e = CsvReader::from_reader("in.csv", text.as_bytes())
                .and_then(|mut r| {
                    let c = r.columns(&["a1"])?;
                    read_all(&mut r, &c)
                })
                .unwrap_err()
                .to_string();
            assert!(
                e.contains(at) && e.contains("unterminated"),
                "{text:?}: {e}"
            );
        }
        let e = CsvReader::from_reader("in.csv", &b"a1,\"b\n1,2\n"[..])
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 1, column `field 2`"), "{e}");
        // a lone quote on the last line
        let mut r = reader("a1\n1\n\"");
        let c = r.columns(&["a1"]).unwrap();
        let e = read_all(&mut r, &c).unwrap_err().to_string();
        assert!(e.contains("line 3, column `a1`: unterminated"), "{e}");
        // closed quotes, quotes at the very end, doubled quotes
        let mut r = reader("a1,b\n1,\"x\"\n2,\"a \"\"q\"\" \nz\"");
        let c = r.columns(&["a1"]).unwrap();
        assert_eq!(read_all(&mut r, &c).unwrap(), vec![1.0, 2.0]);
    }

    #[test]
    fn only_used_cells_must_be_utf8() {
        let mut r = CsvReader::from_reader("in.csv", &b"a1,b\n1,\xff\xfe\n"[..]).unwrap();
        let c = r.columns(&["a1"]).unwrap();
        assert_eq!(read_all(&mut r, &c).unwrap(), vec![1.0]);
        let mut r = CsvReader::from_reader("in.csv", &b"a1,b\n1,2\n\xff,3\n"[..]).unwrap();
        let c = r.columns(&["a1"]).unwrap();
        let e = read_all(&mut r, &c).unwrap_err().to_string();
        assert!(
            e.starts_with("in.csv, line 3, column `a1`: invalid UTF-8"),
            "{e}"
        );
    }

    #[test]
    fn messages_are_bounded() {
        let header: Vec<String> = (0..100_000).map(|i| format!("c{i}")).collect();
        let text = header.join(",") + "\n";
        let e = reader(&text).columns(&["a1"]).unwrap_err().to_string();
        assert!(e.len() < 200, "{e}");
        let text = format!("a1\n{}\n", "9".repeat(2_000_000));
        let mut r = reader(&text);
        let c = r.columns(&["a1"]).unwrap();
        let e = read_all(&mut r, &c).unwrap_err().to_string();
        assert!(e.len() < 200, "{e}");
    }
}
