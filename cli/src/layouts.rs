//! The layout options `--layout FILE | --preset P --arm L` ([`LayoutArgs`]) and loading a
//! validated [`Layout`] from them: JSON or TOML files ([`parse_layout`]) with errors that
//! name the file, the parser's line and column and the sensor, and positions and noise
//! inside their physical ranges ([`crate::options::POSITION`], [`crate::options::ACCEL_STD`]
//! for an accelerometer's `noise_std`, [`crate::options::GYRO_NOISE`] for a gyro triad's).

use crate::error::CliError;
use crate::options::{ACCEL_STD, ARM, GYRO_NOISE, POSITION, parse_preset};
use crate::text::cap;
use leverarm::array::{Layout, Preset};
use leverarm_tools::Num;
use std::path::{Path, PathBuf};

/// The most characters of a parser's message about a layout file (it may quote the file).
const MAX_PARSER_MESSAGE: usize = 160;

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
    /// (position in m, within 1 km; axis any non-zero length; noise_std optional, m/s²).
    #[arg(long, value_name = "FILE")]
    pub layout: Option<PathBuf>,
    /// Preset layout: config1, config2 or tetrahedron (needs --arm).
    #[arg(long, value_name = "P", value_parser = parse_preset, requires = "arm")]
    pub preset: Option<Preset>,
    /// Inner lever arm of the preset, m, in [1e-6, 1000].
    #[arg(
        long,
        value_name = "L",
        value_parser = |s: &str| ARM.parse(s),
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

impl LayoutSource {
    /// The layout as a message names it: ``layout file `l.json` `` or `preset config1 at
    /// --arm 0.05`.
    pub fn describe(&self) -> String {
        match self {
            LayoutSource::File(p) => format!("layout file `{}`", p.display()),
            LayoutSource::Preset { preset, arm } => {
                format!("preset {preset} at --arm {}", Num(*arm))
            }
        }
    }
}

impl LayoutArgs {
    /// Whether a layout option is given.
    pub fn is_given(&self) -> bool {
        self.layout.is_some() || self.preset.is_some()
    }

    /// The source these options name.
    ///
    /// # Errors
    /// [`CliError::option`] when neither or both are given, or `--preset` lacks `--arm`
    /// (clap already rejects these; this guards hand-built values).
    pub fn source(&self) -> Result<LayoutSource, CliError> {
        match (&self.layout, self.preset, self.arm) {
            (Some(path), None, None) => Ok(LayoutSource::File(path.clone())),
            (None, Some(preset), Some(arm)) => Ok(LayoutSource::Preset { preset, arm }),
            (None, Some(_), None) => Err(CliError::option("--arm", "required with --preset")),
            (None, None, _) => Err(CliError::option(
                "--layout",
                "give either --layout FILE or --preset P --arm L",
            )),
            (Some(_), _, _) => Err(CliError::option(
                "--layout",
                "cannot be combined with --preset or --arm",
            )),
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
        LayoutSource::Preset { preset, arm } => {
            ARM.check(*arm).map_err(|m| CliError::option("--arm", m))?;
            Ok(preset.layout(*arm)?)
        }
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
/// deserialisation (non-empty, finite, non-zero axes, valid noise, no duplicates) and then
/// against the physical ranges of positions and noise.
///
/// # Errors
/// [`CliError::LayoutFile`] naming the file, the format, the parser's 1-based line and
/// column where it knows them, and the sensor (`a1` … `aN`).
pub fn parse_layout(path: &Path, text: &str) -> Result<Layout, CliError> {
    // a UTF-8 byte-order mark, as some editors write it, is not part of the layout (the CSV
    // and TOML readers skip it too)
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let parse = |format| match format {
        LayoutFormat::Json => serde_json::from_str::<Layout>(text).map_err(|e| json_error(path, e)),
        LayoutFormat::Toml => toml::from_str::<Layout>(text).map_err(|e| toml_error(path, text, e)),
    };
    let layout = match LayoutFormat::from_path(path) {
        Some(format) => parse(format),
        None => {
            let json = parse(LayoutFormat::Json);
            if json.is_ok() {
                json
            } else {
                let toml = parse(LayoutFormat::Toml);
                if toml.is_ok() || !text.trim_start().starts_with('{') {
                    toml
                } else {
                    json
                }
            }
        }
    }?;
    check_ranges(&layout).map_err(|message| CliError::LayoutFile {
        path: path.to_path_buf(),
        read_as: None,
        line: None,
        column: None,
        message,
    })?;
    Ok(layout)
}

/// Every position component within [`POSITION`], every positive noise std within
/// [`ACCEL_STD`]; the message names the sensor.
fn check_ranges(layout: &Layout) -> Result<(), String> {
    for (i, s) in layout.sensors().iter().enumerate() {
        for (name, x) in ["x", "y", "z"].iter().zip(s.position().iter()) {
            POSITION
                .check(*x)
                .map_err(|m| format!("sensor a{}: position component {name} {m}", i + 1))?;
        }
        if let Some(sigma) = s.noise_std() {
            ACCEL_STD
                .check(sigma)
                .map_err(|m| format!("sensor a{}: noise_std {m}", i + 1))?;
        }
    }
    for (j, g) in layout.gyros().iter().enumerate() {
        if let Some(sigma) = g.noise_std() {
            GYRO_NOISE
                .check(sigma)
                .map_err(|m| format!("gyro g{}: noise_std {m}", j + 1))?;
        }
    }
    Ok(())
}

fn json_error(path: &Path, e: serde_json::Error) -> CliError {
    let (line, column) = (e.line(), e.column());
    let full = e.to_string();
    let suffix = format!(" at line {line} column {column}");
    let message = full.strip_suffix(&suffix).unwrap_or(&full);
    CliError::LayoutFile {
        path: path.to_path_buf(),
        read_as: read_as(path, LayoutFormat::Json),
        line: (line > 0).then_some(line),
        column: (line > 0).then_some(column),
        message: cap(message, MAX_PARSER_MESSAGE),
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
        message: cap(e.message().trim(), MAX_PARSER_MESSAGE),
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

#[cfg(test)]
mod tests {
    use super::*;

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
    fn positions_and_noise_are_in_physical_ranges() {
        let far = r#"{"accelerometers":[{"position":[0,0,0],"axis":[1,0,0]},{"position":[0,2e3,0],"axis":[0,1,0]}]}"#;
        let e = parse_layout(Path::new("l.json"), far)
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "layout file `l.json`: sensor a2: position component y must be in [-1000, 1000] m, got 2000"
        );
        let loud = r#"{"accelerometers":[{"position":[0,0,0],"axis":[1,0,0],"noise_std":1e170}]}"#;
        let e = parse_layout(Path::new("l.json"), loud)
            .unwrap_err()
            .to_string();
        assert!(e.contains("sensor a1: noise_std must be in"), "{e}");
    }

    #[test]
    fn line_column_counts_chars() {
        assert_eq!(line_column("ab\ncdé f", 0), (1, 1));
        assert_eq!(line_column("ab\ncdé f", 3), (2, 1));
        assert_eq!(line_column("ab\ncdé f", 7), (2, 4));
    }
}
