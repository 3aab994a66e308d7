//! Shared I/O and option handling of the subcommands, for every subcommand to build on.
//!
//! * **Layouts** — [`LayoutArgs`] (flatten it into a subcommand's `Args`) gives
//!   `--layout FILE | --preset P --arm L`; [`LayoutArgs::source`] turns it into a
//!   [`LayoutSource`] and [`load_layout`] into a validated [`Layout`]. Files are JSON or TOML
//!   ([`parse_layout`]), errors name the file and the parser's line and column.
//! * **Design options** — [`DesignArgs`] gives `--mode` and `--accel-noise` and designs or
//!   analyses an estimator for a layout.
//! * **CSV input** — [`CsvReader`] finds columns by name ([`CsvReader::columns`]) and parses
//!   each needed cell as a finite `f64`, with errors that name the line (the header is line 1)
//!   and the column.
//! * **Output** — [`Output`] writes to a temporary file in the destination's directory and
//!   renames it into place only on [`Output::finish`]; without a path it buffers and prints to
//!   stdout on `finish`. Dropping it unfinished leaves nothing behind.
//! * **Numbers** — [`Num`] formats an `f64` in its shortest round-trip form.
//! * **Option values** — [`parse_positive`], [`parse_non_negative`], [`parse_vec3`] for clap's
//!   `value_parser`; vector options take `x,y,z` (see [`parse_vec3`] for negative values).

use crate::CliError;
use leverarm::Mode;
use leverarm::array::{Layout, Preset};
use leverarm::solve::{AccelNoise, Design, DesignOptions, Observability};
use nalgebra::Vector3;
use std::fmt;
use std::fs::File;
use std::io::{BufWriter, Read, Write};
use std::path::{Path, PathBuf};

// ------------------------------------------------------------------------------------------
// option value parsers
// ------------------------------------------------------------------------------------------

/// Parse a finite number; the message says what is wrong with `s`.
fn parse_finite(s: &str) -> Result<f64, String> {
    let t = s.trim();
    if t.is_empty() {
        return Err("empty value, expected a number".to_owned());
    }
    let v: f64 = t
        .parse()
        .map_err(|_| format!("cannot parse `{t}` as a number"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!(
            "`{t}` is not finite (NaN and infinities are not allowed)"
        ))
    }
}

/// clap value parser: a finite, strictly positive number (`--arm`, `--accel-noise`, `--dt`).
///
/// # Errors
/// A message saying why `s` is not one; clap prefixes it with the option's name.
pub fn parse_positive(s: &str) -> Result<f64, String> {
    let v = parse_finite(s)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(format!("must be finite and positive, got {}", s.trim()))
    }
}

/// clap value parser: a finite, non-negative number (e.g. `--gyro-noise`).
///
/// # Errors
/// A message saying why `s` is not one.
pub fn parse_non_negative(s: &str) -> Result<f64, String> {
    let v = parse_finite(s)?;
    if v >= 0.0 {
        Ok(v)
    } else {
        Err(format!("must be finite and non-negative, got {}", s.trim()))
    }
}

/// clap value parser: a 3-vector `x,y,z` of finite numbers (spaces around the commas are
/// allowed), e.g. `--omega 0.1,0.2,0.3`.
///
/// A value that starts with `-` is accepted in both forms, `--omega=-1,2,3` and
/// `--omega -1,2,3`, when the argument is declared with `allow_hyphen_values = true` (as
/// every vector option of this CLI is); the `=` form always works.
///
/// # Errors
/// A message naming the component (`x`, `y` or `z`) at fault, or the component count.
pub fn parse_vec3(s: &str) -> Result<Vector3<f64>, String> {
    let parts: Vec<&str> = s.split(',').collect();
    if parts.len() != 3 {
        return Err(format!(
            "expected 3 comma-separated components x,y,z, found {}",
            parts.len()
        ));
    }
    let mut v = Vector3::zeros();
    for (k, (name, part)) in ["x", "y", "z"].iter().zip(&parts).enumerate() {
        v[k] = parse_finite(part).map_err(|e| format!("component {name}: {e}"))?;
    }
    Ok(v)
}

/// clap value parser for a preset name (`config1`, `config2`, `tetrahedron`).
///
/// # Errors
/// The library's message listing the valid names.
pub fn parse_preset(s: &str) -> Result<Preset, String> {
    s.trim().parse::<Preset>().map_err(|e| e.to_string())
}

// ------------------------------------------------------------------------------------------
// layouts
// ------------------------------------------------------------------------------------------

/// The layout options `--layout FILE | --preset P --arm L` (exactly one of `--layout` and
/// `--preset`; `--arm` goes with `--preset`). Flatten into a subcommand's `Args` with
/// `#[command(flatten)]`.
#[derive(Debug, Clone, clap::Args)]
#[group(skip)]
#[command(group(
    clap::ArgGroup::new("layout_source")
        .args(["layout", "preset"])
        .required(true)
        .multiple(false)
))]
pub struct LayoutArgs {
    /// Layout file, JSON (.json) or TOML (.toml); other names are tried as JSON, then TOML.
    /// Shape: `{"accelerometers":[{"position":[x,y,z],"axis":[ux,uy,uz],"noise_std":σ},…]}`
    /// (position in m, axis any non-zero length, noise_std optional, m/s²).
    #[arg(long, value_name = "FILE")]
    pub layout: Option<PathBuf>,
    /// Preset layout: config1, config2 or tetrahedron (needs --arm).
    #[arg(long, value_name = "P", value_parser = parse_preset, requires = "arm")]
    pub preset: Option<Preset>,
    /// Inner lever arm of the preset, m (finite, positive).
    #[arg(
        long,
        value_name = "L",
        value_parser = parse_positive,
        allow_hyphen_values = true,
        requires = "preset",
        conflicts_with = "layout"
    )]
    pub arm: Option<f64>,
}

/// Where a layout comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum LayoutSource {
    /// A JSON or TOML file.
    File(PathBuf),
    /// A preset of the given inner lever arm (m).
    Preset {
        /// Which preset.
        preset: Preset,
        /// Inner lever arm, m.
        arm: f64,
    },
}

impl LayoutArgs {
    /// The source these options name.
    ///
    /// # Errors
    /// [`CliError::Option`] when neither or both are given, or `--preset` lacks `--arm`
    /// (clap already rejects these; this guards hand-built values).
    pub fn source(&self) -> Result<LayoutSource, CliError> {
        match (&self.layout, self.preset, self.arm) {
            (Some(path), None, None) => Ok(LayoutSource::File(path.clone())),
            (None, Some(preset), Some(arm)) => Ok(LayoutSource::Preset { preset, arm }),
            (None, Some(_), None) => Err(CliError::Option {
                option: "--arm",
                message: "required with --preset".to_owned(),
            }),
            (None, None, _) => Err(CliError::Option {
                option: "--layout",
                message: "give either --layout FILE or --preset P --arm L".to_owned(),
            }),
            (Some(_), _, _) => Err(CliError::Option {
                option: "--layout",
                message: "cannot be combined with --preset or --arm".to_owned(),
            }),
        }
    }

    /// Shorthand for `load_layout(&self.source()?)`.
    ///
    /// # Errors
    /// See [`LayoutArgs::source`] and [`load_layout`].
    pub fn load(&self) -> Result<Layout, CliError> {
        load_layout(&self.source()?)
    }
}

/// The text formats of a layout file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LayoutFormat {
    /// JSON.
    Json,
    /// TOML.
    Toml,
}

impl LayoutFormat {
    /// The format a file name's extension names (`.json`, `.toml`, case-insensitive).
    pub fn from_path(path: &Path) -> Option<Self> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "json" => Some(Self::Json),
            "toml" => Some(Self::Toml),
            _ => None,
        }
    }

    fn name(self) -> &'static str {
        match self {
            Self::Json => "JSON",
            Self::Toml => "TOML",
        }
    }
}

/// Load and validate the layout `source` names.
///
/// # Errors
/// [`CliError::Read`] for a file that cannot be read, [`CliError::LayoutFile`] for one that
/// does not parse or validate (see [`parse_layout`]), [`CliError::Layout`] for a preset with a
/// bad lever arm.
pub fn load_layout(source: &LayoutSource) -> Result<Layout, CliError> {
    match source {
        LayoutSource::Preset { preset, arm } => Ok(preset.layout(*arm)?),
        LayoutSource::File(path) => {
            let text = std::fs::read_to_string(path).map_err(|source| CliError::Read {
                what: "layout file",
                path: path.clone(),
                source,
            })?;
            parse_layout(path, &text)
        }
    }
}

/// Parse the text of layout file `path`: by its extension (`.json`, `.toml`), or, for any
/// other name, as JSON and then as TOML (a failure of both is reported as the JSON error when
/// the text starts with `{`, as the TOML error otherwise). The layout is validated on
/// deserialisation (non-empty, finite, non-zero axes, valid noise, no duplicates).
///
/// # Errors
/// [`CliError::LayoutFile`] naming the file, the format, and the parser's 1-based line and
/// column where it knows them.
pub fn parse_layout(path: &Path, text: &str) -> Result<Layout, CliError> {
    let parse = |format| match format {
        LayoutFormat::Json => serde_json::from_str::<Layout>(text).map_err(|e| json_error(path, e)),
        LayoutFormat::Toml => toml::from_str::<Layout>(text).map_err(|e| toml_error(path, text, e)),
    };
    match LayoutFormat::from_path(path) {
        Some(format) => parse(format),
        None => {
            let json = parse(LayoutFormat::Json);
            if json.is_ok() {
                return json;
            }
            let toml = parse(LayoutFormat::Toml);
            if toml.is_ok() || !text.trim_start().starts_with('{') {
                toml
            } else {
                json
            }
        }
    }
}

fn json_error(path: &Path, e: serde_json::Error) -> CliError {
    let (line, column) = (e.line(), e.column());
    let full = e.to_string();
    let suffix = format!(" at line {line} column {column}");
    let message = full.strip_suffix(&suffix).unwrap_or(&full).to_owned();
    CliError::LayoutFile {
        path: path.to_path_buf(),
        read_as: read_as(path, LayoutFormat::Json),
        line: (line > 0).then_some(line),
        column: (line > 0).then_some(column),
        message,
    }
}

fn toml_error(path: &Path, text: &str, e: toml::de::Error) -> CliError {
    let (line, column) = match e.span() {
        Some(span) => {
            let (l, c) = line_column(text, span.start);
            (Some(l), Some(c))
        }
        None => (None, None),
    };
    CliError::LayoutFile {
        path: path.to_path_buf(),
        read_as: read_as(path, LayoutFormat::Toml),
        line,
        column,
        message: e.message().trim().to_owned(),
    }
}

/// The format to name in a message: only when the extension did not say.
fn read_as(path: &Path, format: LayoutFormat) -> Option<&'static str> {
    match LayoutFormat::from_path(path) {
        Some(_) => None,
        None => Some(format.name()),
    }
}

/// 1-based line and column (in characters) of byte `offset` of `text`.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = text.get(..offset).unwrap_or(text);
    let line = before.matches('\n').count() + 1;
    let start = before.rfind('\n').map_or(0, |i| i + 1);
    let column = before[start..].chars().count() + 1;
    (line, column)
}

// ------------------------------------------------------------------------------------------
// design options
// ------------------------------------------------------------------------------------------

/// The estimator mode as a command-line value (`gyro-free`, `gyro-aided`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum ModeArg {
    /// Accelerometers only; f and the centripetal terms are nuisance parameters.
    #[default]
    GyroFree,
    /// The gyro's ω removes the centripetal terms; f and ω̇ are estimated.
    GyroAided,
}

impl From<ModeArg> for Mode {
    fn from(m: ModeArg) -> Self {
        match m {
            ModeArg::GyroFree => Mode::GyroFree,
            ModeArg::GyroAided => Mode::GyroAided,
        }
    }
}

/// `--mode` and `--accel-noise`: how to design the estimator. Flatten with
/// `#[command(flatten)]`.
#[derive(Debug, Clone, clap::Args)]
pub struct DesignArgs {
    /// Estimator mode.
    #[arg(long, value_enum, default_value_t = ModeArg::GyroFree)]
    pub mode: ModeArg,
    /// Accelerometer white-noise std, m/s², for sensors without their own `noise_std`
    /// (default 1e-4 g = 9.80665e-4).
    #[arg(long, value_name = "SIGMA", value_parser = parse_positive, allow_hyphen_values = true)]
    pub accel_noise: Option<f64>,
}

impl DesignArgs {
    /// The library mode.
    pub fn mode(&self) -> Mode {
        self.mode.into()
    }

    /// The noise model: `--accel-noise` (or 1e-4 g) for every sensor without its own
    /// `noise_std`; a sensor's own value wins.
    pub fn noise(&self) -> AccelNoise {
        AccelNoise::Default(self.accel_noise.unwrap_or(AccelNoise::PAPER_DEFAULT_STD))
    }

    /// Design the estimator of `layout` (default rank tolerance).
    ///
    /// # Errors
    /// [`CliError::Solve`], e.g. [`leverarm::SolveError::NotIdentifiable`] (its message suggests
    /// gyro-aided mode when gyro-free fails).
    pub fn design(&self, layout: &Layout) -> Result<Design, CliError> {
        Ok(Design::new(
            layout,
            &self.noise(),
            self.mode(),
            &DesignOptions::default(),
        )?)
    }

    /// Analyse `layout` without designing: identifiability is an answer here.
    ///
    /// # Errors
    /// [`CliError::Solve`] for an unusable noise model or a failed factorisation.
    pub fn analyse(&self, layout: &Layout) -> Result<Observability, CliError> {
        Ok(Design::analyse(
            layout,
            &self.noise(),
            self.mode(),
            &DesignOptions::default(),
        )?)
    }
}

/// The column names `a1` … `aN` of the readings of a layout of `n` sensors.
pub fn reading_columns(n: usize) -> Vec<String> {
    (1..=n).map(|i| format!("a{i}")).collect()
}

// ------------------------------------------------------------------------------------------
// CSV input
// ------------------------------------------------------------------------------------------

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

    /// `true` for an empty set.
    #[allow(dead_code)] // shared API, for subcommands to come
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// The names, in the order asked for.
    #[allow(dead_code)] // shared API, for subcommands to come
    pub fn names(&self) -> &[String] {
        &self.names
    }
}

/// A CSV input with a header row, read record by record. Columns are found by their
/// (trimmed) header names; other columns are ignored. Every record must have as many fields
/// as the header; blank lines and a trailing newline are ignored.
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
    reader: csv::Reader<LineCounter<R>>,
    header: Vec<String>,
    record: csv::StringRecord,
    line: u64,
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
    /// [`CliError::Csv`] for an empty input, an unreadable header, or an empty column name.
    pub fn from_reader(path: impl Into<PathBuf>, reader: R) -> Result<Self, CliError> {
        let counter = LineCounter {
            inner: reader,
            offset: 0,
            newlines: std::collections::VecDeque::new(),
            passed: 0,
        };
        let reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .trim(csv::Trim::All)
            .from_reader(counter);
        let mut this = Self {
            path: path.into(),
            reader,
            header: Vec::new(),
            record: csv::StringRecord::new(),
            line: 1,
        };
        if !this.read_next()? {
            return Err(this.error(None, None, "empty input, expected a header row".to_owned()));
        }
        this.header = this.record.iter().map(str::to_owned).collect();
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

    /// Read one record and set `self.line` to the line it starts on.
    fn read_next(&mut self) -> Result<bool, CliError> {
        let result = self.reader.read_record(&mut self.record);
        // the byte before the reader's position is the record's last one (its terminator, or
        // its last character at the end of the input)
        let end = self.reader.position().byte();
        let last = self.reader.get_mut().line_of(end.saturating_sub(1));
        match result {
            Ok(false) => Ok(false),
            Ok(true) => {
                let inner = self.record.as_slice().matches('\n').count() as u64;
                self.line = last.saturating_sub(inner).max(1);
                Ok(true)
            }
            Err(e) => Err(self.csv_error(last, e)),
        }
    }

    fn csv_error(&self, line: u64, e: csv::Error) -> CliError {
        if let csv::ErrorKind::Utf8 { err, .. } = e.kind() {
            let column = self
                .header
                .get(err.field())
                .cloned()
                .unwrap_or_else(|| format!("field {}", err.field() + 1));
            return self.error(Some(line), Some(column), "invalid UTF-8".to_owned());
        }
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

    /// The header's column names (trimmed), in file order.
    #[allow(dead_code)] // shared API, for subcommands to come
    pub fn header(&self) -> &[String] {
        &self.header
    }

    /// The input's name as given.
    #[allow(dead_code)] // shared API, for subcommands to come
    pub fn path(&self) -> &Path {
        &self.path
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
        let mut fields = Vec::with_capacity(names.len());
        let mut missing = Vec::new();
        for name in names {
            let name = name.as_ref();
            let mut hits = self
                .header
                .iter()
                .enumerate()
                .filter(|(_, h)| *h == name)
                .map(|(k, _)| k);
            match (hits.next(), hits.next()) {
                (Some(k), None) => fields.push(k),
                (Some(a), Some(b)) => {
                    return Err(CliError::Csv {
                        path: self.path.clone(),
                        line: Some(1),
                        column: Some(name.to_owned()),
                        message: format!(
                            "column appears more than once in the header (fields {} and {})",
                            a + 1,
                            b + 1
                        ),
                    });
                }
                (None, _) => missing.push(name),
            }
        }
        if !missing.is_empty() {
            let plural = if missing.len() == 1 { "" } else { "s" };
            return Err(CliError::Csv {
                path: self.path.clone(),
                line: Some(1),
                column: None,
                message: format!(
                    "missing column{plural} {} in the header (found: {})",
                    missing.join(", "),
                    self.header.join(", ")
                ),
            });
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
    /// [`CliError::Csv`] naming the line for a wrong field count or invalid UTF-8;
    /// [`CliError::Read`] for an I/O error.
    pub fn next_record(&mut self) -> Result<bool, CliError> {
        if !self.read_next()? {
            return Ok(false);
        }
        if self.record.len() != self.header.len() {
            return Err(CliError::Csv {
                path: self.path.clone(),
                line: Some(self.line),
                column: None,
                message: format!(
                    "expected {} fields as in the header, found {}",
                    self.header.len(),
                    self.record.len()
                ),
            });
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
    /// [`CliError::Csv`] naming the line and column of an empty, unparsable or non-finite
    /// cell, or `out` of the wrong length.
    pub fn parse(&self, columns: &Columns, out: &mut [f64]) -> Result<(), CliError> {
        if out.len() != columns.len() {
            return Err(CliError::Csv {
                path: self.path.clone(),
                line: Some(self.line),
                column: None,
                message: format!(
                    "internal: {} cells requested into {} slots",
                    columns.len(),
                    out.len()
                ),
            });
        }
        for ((o, &field), name) in out.iter_mut().zip(&columns.fields).zip(&columns.names) {
            let cell = self.record.get(field).unwrap_or("");
            *o = parse_finite(cell).map_err(|message| CliError::Csv {
                path: self.path.clone(),
                line: Some(self.line),
                column: Some(name.clone()),
                message,
            })?;
        }
        Ok(())
    }

    /// Read every remaining record's `columns` into one row-major buffer (`columns.len()`
    /// values per record), validating everything before returning.
    ///
    /// # Errors
    /// As [`CsvReader::next_record`] and [`CsvReader::parse`].
    #[allow(dead_code)] // shared API, for subcommands to come
    pub fn read_all(&mut self, columns: &Columns) -> Result<Vec<f64>, CliError> {
        let mut out = Vec::new();
        let mut row = vec![0.0; columns.len()];
        while self.next_record()? {
            self.parse(columns, &mut row)?;
            out.extend_from_slice(&row);
        }
        Ok(out)
    }
}

// ------------------------------------------------------------------------------------------
// output
// ------------------------------------------------------------------------------------------

enum Sink {
    File(BufWriter<tempfile::NamedTempFile>),
    Stdout(Vec<u8>),
}

/// Write one CSV row of numbers (shortest round-trip form, [`Num`]) and a newline.
///
/// # Errors
/// The writer's I/O error (map it with [`Output::error`]).
pub fn write_row<W: Write>(out: &mut W, values: &[f64]) -> std::io::Result<()> {
    for (i, v) in values.iter().enumerate() {
        if i > 0 {
            out.write_all(b",")?;
        }
        write!(out, "{}", Num(*v))?;
    }
    out.write_all(b"\n")
}

/// An output that appears all at once or not at all.
///
/// With a path, everything is written to a temporary file in the same directory, which
/// [`Output::finish`] syncs and renames onto the path; without one, it is buffered in memory
/// and written to stdout by `finish`. Dropping an unfinished `Output` (e.g. on an error)
/// deletes the temporary file: no output file, and no partial one, is left behind, and an
/// existing file at the path is untouched.
pub struct Output {
    path: Option<PathBuf>,
    sink: Sink,
}

impl fmt::Debug for Output {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Output").field("path", &self.path).finish()
    }
}

impl Output {
    /// An output to `path`, or to stdout for `None`.
    ///
    /// # Errors
    /// [`CliError::Write`] when the temporary file cannot be created (e.g. the directory does
    /// not exist).
    pub fn create(path: Option<&Path>) -> Result<Self, CliError> {
        let Some(path) = path else {
            return Ok(Self {
                path: None,
                sink: Sink::Stdout(Vec::new()),
            });
        };
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let mut builder = tempfile::Builder::new();
        let prefix = format!(".{name}.");
        builder.prefix(&prefix).suffix(".tmp");
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            // like a plain File::create: 0o666 less the umask (tempfile's default is 0o600)
            builder.permissions(std::fs::Permissions::from_mode(0o666));
        }
        let file = builder.tempfile_in(dir).map_err(|source| CliError::Write {
            path: Some(path.to_path_buf()),
            source,
        })?;
        Ok(Self {
            path: Some(path.to_path_buf()),
            sink: Sink::File(BufWriter::new(file)),
        })
    }

    /// The destination, `None` for stdout.
    #[allow(dead_code)] // shared API, for subcommands to come
    pub fn path(&self) -> Option<&Path> {
        self.path.as_deref()
    }

    /// The [`CliError::Write`] of an I/O error on this output.
    pub fn error(&self, source: std::io::Error) -> CliError {
        CliError::Write {
            path: self.path.clone(),
            source,
        }
    }

    /// Write formatted text (for `write!`-like use without mapping the error by hand).
    ///
    /// # Errors
    /// [`CliError::Write`].
    pub fn emit(&mut self, args: fmt::Arguments<'_>) -> Result<(), CliError> {
        self.write_fmt(args).map_err(|e| self.error(e))
    }

    /// Make the output appear: flush, sync and rename the temporary file onto the path, or
    /// write the buffer to stdout.
    ///
    /// # Errors
    /// [`CliError::Write`]; the temporary file is removed.
    pub fn finish(self) -> Result<(), CliError> {
        let Output { path, sink } = self;
        let err = |source| CliError::Write {
            path: path.clone(),
            source,
        };
        match sink {
            Sink::Stdout(buf) => {
                let mut out = std::io::stdout().lock();
                out.write_all(&buf).map_err(err)?;
                out.flush().map_err(err)
            }
            Sink::File(w) => {
                let file = w.into_inner().map_err(|e| err(e.into_error()))?;
                file.as_file().sync_all().map_err(err)?;
                let dest = path.as_deref().unwrap_or(Path::new(""));
                file.persist(dest).map_err(|e| err(e.error))?;
                Ok(())
            }
        }
    }
}

impl Write for Output {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match &mut self.sink {
            Sink::File(w) => w.write(buf),
            Sink::Stdout(v) => v.write(buf),
        }
    }

    fn write_all(&mut self, buf: &[u8]) -> std::io::Result<()> {
        match &mut self.sink {
            Sink::File(w) => w.write_all(buf),
            Sink::Stdout(v) => v.write_all(buf),
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        match &mut self.sink {
            Sink::File(w) => w.flush(),
            Sink::Stdout(_) => Ok(()),
        }
    }
}

// ------------------------------------------------------------------------------------------
// numbers
// ------------------------------------------------------------------------------------------

/// An `f64` displayed in its shortest form that parses back to the same bits: Rust's `{}`
/// (plain decimal) for `1e-5 ≤ |x| < 1e16` and zero, `{:e}` (e.g. `1.5e-7`) outside, so that
/// tiny and huge values stay short. Both are shortest round-trip representations; never fixed
/// decimals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Num(pub f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let x = self.0;
        let a = x.abs();
        if a == 0.0 || (1e-5..1e16).contains(&a) || !x.is_finite() {
            write!(f, "{x}")
        } else {
            write!(f, "{x:e}")
        }
    }
}

/// `Some(x)` when `x` is finite, for JSON (which has no infinity or NaN: `None` → `null`).
pub fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// A 3×3 matrix as an array of rows, for JSON.
pub fn rows(m: &nalgebra::Matrix3<f64>) -> [[f64; 3]; 3] {
    [0, 1, 2].map(|r| [m[(r, 0)], m[(r, 1)], m[(r, 2)]])
}

/// A 3-vector as an array, for JSON.
pub fn arr3(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

// ------------------------------------------------------------------------------------------
// JSON
// ------------------------------------------------------------------------------------------

/// Pretty JSON with arrays of numbers on one line (`"wdot_std": [0.1, 0.2, 0.3]`) and objects
/// indented by two spaces. Numbers are serde_json's shortest round-trip form; non-finite
/// numbers become `null` (JSON has none), so map them to `None` first ([`finite`]) when that
/// matters.
///
/// # Errors
/// [`CliError::Compute`] if `value` cannot be serialised.
pub fn to_json<T: serde::Serialize + ?Sized>(value: &T) -> Result<String, CliError> {
    let mut buf = Vec::new();
    let mut ser = serde_json::Serializer::with_formatter(&mut buf, InlineArrays::default());
    value
        .serialize(&mut ser)
        .map_err(|e| CliError::Compute(format!("cannot serialise JSON: {e}")))?;
    String::from_utf8(buf).map_err(|e| CliError::Compute(format!("JSON is not UTF-8: {e}")))
}

/// serde_json formatter of [`to_json`]: arrays inline unless they hold objects, objects one
/// key per line, two-space indents.
#[derive(Debug, Default)]
struct InlineArrays {
    /// The open containers, innermost last.
    frames: Vec<Frame>,
}

#[derive(Debug, Clone, Copy)]
struct Frame {
    /// An object (else an array).
    object: bool,
    /// Object: has a key yet. Array: holds objects, so it is written one element per line.
    broken: bool,
}

impl InlineArrays {
    fn newline<W: ?Sized + Write>(&self, w: &mut W) -> std::io::Result<()> {
        w.write_all(b"\n")?;
        for _ in self.frames.iter().filter(|f| f.object || f.broken) {
            w.write_all(b"  ")?;
        }
        Ok(())
    }
}

impl serde_json::ser::Formatter for InlineArrays {
    fn begin_array<W: ?Sized + Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        self.frames.push(Frame {
            object: false,
            broken: false,
        });
        w.write_all(b"[")
    }

    fn end_array<W: ?Sized + Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        if self.frames.pop().is_some_and(|f| f.broken) {
            self.newline(w)?;
        }
        w.write_all(b"]")
    }

    fn begin_array_value<W: ?Sized + Write>(
        &mut self,
        w: &mut W,
        first: bool,
    ) -> std::io::Result<()> {
        match (first, self.frames.last()) {
            (true, _) => Ok(()),
            (false, Some(f)) if f.broken => w.write_all(b","),
            (false, _) => w.write_all(b", "),
        }
    }

    fn end_array_value<W: ?Sized + Write>(&mut self, _w: &mut W) -> std::io::Result<()> {
        Ok(())
    }

    fn begin_object<W: ?Sized + Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        if let Some(f) = self.frames.last_mut()
            && !f.object
        {
            f.broken = true;
            self.newline(w)?;
        }
        self.frames.push(Frame {
            object: true,
            broken: false,
        });
        w.write_all(b"{")
    }

    fn end_object<W: ?Sized + Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        if self.frames.pop().is_some_and(|f| f.broken) {
            self.newline(w)?;
        }
        w.write_all(b"}")
    }

    fn begin_object_key<W: ?Sized + Write>(
        &mut self,
        w: &mut W,
        first: bool,
    ) -> std::io::Result<()> {
        if !first {
            w.write_all(b",")?;
        }
        if let Some(f) = self.frames.last_mut() {
            f.broken = true;
        }
        self.newline(w)
    }

    fn begin_object_value<W: ?Sized + Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        w.write_all(b": ")
    }

    fn end_object_value<W: ?Sized + Write>(&mut self, _w: &mut W) -> std::io::Result<()> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn num_round_trips_and_is_short() {
        for x in [
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.1,
            1.0 / 3.0,
            0.013869_f64,
            1e-5,
            9.99999e-6,
            1e-300,
            5e-324,
            f64::MIN_POSITIVE,
            1e16,
            123456789012345.67,
            f64::MAX,
            -2.5e-12,
            std::f64::consts::PI * 1e20,
        ] {
            let s = Num(x).to_string();
            let back: f64 = s.parse().unwrap();
            assert_eq!(back.to_bits(), x.to_bits(), "{x} -> {s}");
            assert!(s.len() <= 25, "{s}");
        }
        assert_eq!(Num(0.05).to_string(), "0.05");
        assert_eq!(Num(1e-7).to_string(), "1e-7");
        assert_eq!(Num(2.0).to_string(), "2");
    }

    #[test]
    fn json_has_inline_arrays_and_round_trips() {
        #[derive(serde::Serialize)]
        struct T {
            a: [[f64; 2]; 2],
            b: Option<f64>,
            c: Vec<[f64; 3]>,
            d: Vec<L>,
            e: f64,
        }
        #[derive(serde::Serialize)]
        struct L {
            x: u8,
        }
        let t = T {
            a: [[1.0, -2.5e-20], [0.1, 3.0]],
            b: None,
            c: vec![],
            d: vec![L { x: 1 }],
            e: 1.0 / 3.0,
        };
        let s = to_json(&t).unwrap();
        assert_eq!(
            s,
            "{\n  \"a\": [[1.0, -2.5e-20], [0.1, 3.0]],\n  \"b\": null,\n  \"c\": [],\n  \"d\": [\n    {\n      \"x\": 1\n    }\n  ],\n  \"e\": 0.3333333333333333\n}"
        );
        let v: serde_json::Value = serde_json::from_str(&s).unwrap();
        assert_eq!(v["e"].as_f64().unwrap(), 1.0 / 3.0);
        let l = leverarm::array::config1(0.05).unwrap();
        let back: Layout = serde_json::from_str(&to_json(&l).unwrap()).unwrap();
        assert_eq!(back, l);
    }

    #[test]
    fn vec3_parser() {
        assert_eq!(parse_vec3("-1,2,3").unwrap(), Vector3::new(-1.0, 2.0, 3.0));
        assert_eq!(
            parse_vec3(" 1e-3 , -2 ,0").unwrap(),
            Vector3::new(1e-3, -2.0, 0.0)
        );
        let e = parse_vec3("1,2").unwrap_err();
        assert!(e.contains("found 2"), "{e}");
        let e = parse_vec3("1,x,3").unwrap_err();
        assert!(e.starts_with("component y: cannot parse `x`"), "{e}");
        let e = parse_vec3("1,2,nan").unwrap_err();
        assert!(
            e.starts_with("component z:") && e.contains("not finite"),
            "{e}"
        );
        assert!(parse_vec3("1,2,3,4").is_err());
        assert!(
            parse_vec3("1,,3")
                .unwrap_err()
                .contains("component y: empty")
        );
    }

    #[test]
    fn scalar_parsers() {
        assert_eq!(parse_positive("0.05").unwrap(), 0.05);
        for bad in ["0", "-1", "nan", "inf", "", "x", "-0"] {
            assert!(parse_positive(bad).is_err(), "{bad}");
        }
        assert_eq!(parse_non_negative("0").unwrap(), 0.0);
        assert!(parse_non_negative("-1e-9").is_err());
        assert_eq!(parse_preset("config2").unwrap(), Preset::Config2);
        assert!(parse_preset("config3").unwrap_err().contains("config3"));
    }

    fn reader(text: &str) -> CsvReader<&[u8]> {
        CsvReader::from_reader("in.csv", text.as_bytes()).unwrap()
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
        let all = r.read_all(&c);
        assert_eq!(all.unwrap(), vec![1.0, 2.0]);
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
            let e = r.read_all(&c).unwrap_err().to_string();
            assert!(e.contains(&format!("line {line},")), "{text:?}: {e}");
        }
    }

    #[test]
    fn layout_parse_errors_have_positions() {
        let e = parse_layout(
            Path::new("l.json"),
            "{\"accelerometers\": [\n  {\"position\": [0,0]}]}",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.starts_with("layout file `l.json`, line 2, column "),
            "{e}"
        );
        assert!(!e.contains(" at line "), "{e}");
        let e = parse_layout(
            Path::new("l.toml"),
            "[[accelerometers]]\nposition = [0, 0, 0]\naxis = [1, 0, x]\n",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.starts_with("layout file `l.toml`, line 3, column "),
            "{e}"
        );
        assert!(!e.contains('\n'), "{e}");
        // unknown extension: JSON then TOML
        let l = leverarm::array::config1(0.05).unwrap();
        let toml_text = toml::to_string(&l).unwrap();
        let json_text = serde_json::to_string(&l).unwrap();
        assert_eq!(parse_layout(Path::new("l.txt"), &toml_text).unwrap(), l);
        assert_eq!(parse_layout(Path::new("l"), &json_text).unwrap(), l);
        let e = parse_layout(Path::new("l.txt"), "{ nope")
            .unwrap_err()
            .to_string();
        assert!(e.contains("(read as JSON)"), "{e}");
        let e = parse_layout(Path::new("l.txt"), "nope = ")
            .unwrap_err()
            .to_string();
        assert!(e.contains("(read as TOML)"), "{e}");
    }

    #[test]
    fn line_column_counts_chars() {
        assert_eq!(line_column("ab\ncdé f", 0), (1, 1));
        assert_eq!(line_column("ab\ncdé f", 3), (2, 1));
        assert_eq!(line_column("ab\ncdé f", 7), (2, 4));
    }

    #[test]
    fn output_is_atomic() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.csv");
        let mut o = Output::create(Some(&path)).unwrap();
        o.emit(format_args!("partial")).unwrap();
        drop(o);
        assert!(!path.exists());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
        let mut o = Output::create(Some(&path)).unwrap();
        o.emit(format_args!("done\n")).unwrap();
        o.finish().unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "done\n");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
        let missing_dir = dir.path().join("nope").join("out.csv");
        let e = Output::create(Some(&missing_dir)).unwrap_err().to_string();
        assert!(e.contains("out.csv"), "{e}");
    }
}
