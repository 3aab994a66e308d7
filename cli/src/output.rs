//! Output that never destroys data: [`Output`] and the CSV writer on it, [`CsvOut`].
//!
//! * **A regular file** (or a link to one) is written to a temporary file in the target's
//!   directory, registered for removal on an interruption ([`leverarm_tools::interrupt`]), and renamed
//!   onto the target only by [`Output::finish`], with the permissions (and, where allowed,
//!   the owner) of the file it replaces; a link stays a link. Dropping an unfinished
//!   `Output` removes the temporary file and leaves an existing file untouched.
//! * **A file that is not regular** (a FIFO, a character device such as `/dev/null`) cannot
//!   be replaced atomically and must not be replaced at all: it is opened and written as the
//!   rows come.
//! * **stdout** is buffered and written by `finish`, so a failed command prints nothing.
//!
//! Before anything is written, an output that is the same file as one of the command's
//! inputs (by any spelling, symbolic or hard link) is refused naming both options, and a
//! directory or a dangling link is refused. [`check_space`] refuses an output that would not
//! fit on its file system.

use crate::error::CliError;
use leverarm_tools::Num;
use leverarm_tools::interrupt::Pending;
use std::fmt::Write as _;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// An input of the command, for the same-file check of [`Output::create`].
#[derive(Debug, Clone, Copy)]
pub struct Input<'a> {
    /// Its option, with dashes (`--input`, `--layout`).
    pub option: &'static str,
    /// Its path.
    pub path: &'a Path,
}

enum Sink {
    /// A temporary file to rename onto `target`.
    Temp {
        file: BufWriter<tempfile::NamedTempFile>,
        target: PathBuf,
    },
    /// A non-regular file, written directly.
    Stream(BufWriter<File>),
    /// stdout, buffered until `finish`.
    Stdout(Vec<u8>),
}

/// An output that appears all at once or not at all (a regular file or stdout), or is
/// streamed (a FIFO or device); see the module docs.
pub struct Output {
    path: Option<PathBuf>,
    sink: Sink,
}

impl std::fmt::Debug for Output {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Output").field("path", &self.path).finish()
    }
}

/// Whether `a` and `b` are the same existing regular file (by device and inode, whatever
/// the spelling or links). Only regular files are compared: opening a FIFO to compare it
/// would block or steal its data.
fn same_regular_file(a: &Path, b: &Path) -> bool {
    let regular = |p: &Path| std::fs::metadata(p).is_ok_and(|m| m.is_file());
    regular(a) && regular(b) && same_file::is_same_file(a, b).unwrap_or(false)
}

impl Output {
    /// An output to stdout.
    pub fn stdout() -> Self {
        Self {
            path: None,
            sink: Sink::Stdout(Vec::new()),
        }
    }

    /// An output to `path` (`option` names it in messages), or to stdout for `None`.
    ///
    /// # Errors
    /// See [`Output::create`].
    pub fn create_or_stdout(
        option: &'static str,
        path: Option<&Path>,
        inputs: &[Input<'_>],
    ) -> Result<Self, CliError> {
        match path {
            Some(p) => Self::create(option, p, inputs),
            None => Ok(Self::stdout()),
        }
    }

    /// An output to `path`, given as `option`, that must not be any of `inputs`.
    ///
    /// # Errors
    /// [`CliError::option`] for an output that is one of the inputs, a directory or a
    /// dangling link; [`CliError::Write`] when the temporary file cannot be created (e.g. the
    /// directory does not exist) or the non-regular file cannot be opened.
    pub fn create(
        option: &'static str,
        path: &Path,
        inputs: &[Input<'_>],
    ) -> Result<Self, CliError> {
        for input in inputs {
            if same_regular_file(path, input.path) {
                return Err(CliError::option(
                    option,
                    format!(
                        "`{}` is the same file as {} `{}`; writing it would destroy the input \
                         (choose another output)",
                        path.display(),
                        input.option,
                        input.path.display()
                    ),
                ));
            }
        }
        let write_error = |source| CliError::Write {
            path: Some(path.to_path_buf()),
            source,
        };
        let target = match std::fs::metadata(path) {
            Ok(m) if m.is_dir() => {
                return Err(CliError::option(
                    option,
                    format!("`{}` is a directory, expected a file", path.display()),
                ));
            }
            Ok(m) if !m.is_file() => {
                // a FIFO, a device, a socket: write to it, never replace it
                let file = std::fs::OpenOptions::new()
                    .write(true)
                    .open(path)
                    .map_err(write_error)?;
                return Ok(Self {
                    path: Some(path.to_path_buf()),
                    sink: Sink::Stream(BufWriter::new(file)),
                });
            }
            // a regular file, or a link to one: replace the file, keep the link
            Ok(_) => std::fs::canonicalize(path).map_err(write_error)?,
            Err(_) if std::fs::symlink_metadata(path).is_ok() => {
                return Err(CliError::option(
                    option,
                    format!("`{}` is a symbolic link to a missing file", path.display()),
                ));
            }
            Err(_) => path.to_path_buf(),
        };
        let dir = match target.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        let name = target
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
        let file = {
            // registered before an interruption can see it
            let mut pending = Pending::lock();
            let file = builder.tempfile_in(dir).map_err(write_error)?;
            pending.add(file.path());
            file
        };
        Ok(Self {
            path: Some(path.to_path_buf()),
            sink: Sink::Temp {
                file: BufWriter::new(file),
                target,
            },
        })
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
    pub fn emit(&mut self, args: std::fmt::Arguments<'_>) -> Result<(), CliError> {
        self.write_fmt(args).map_err(|e| self.error(e))
    }

    /// Make the output appear: flush, sync and rename the temporary file onto the target
    /// (with the replaced file's permissions), flush a streamed file, or write the buffer to
    /// stdout.
    ///
    /// # Errors
    /// [`CliError::Write`]; the temporary file is removed.
    pub fn finish(mut self) -> Result<(), CliError> {
        let path = self.path.take();
        let err = |source| CliError::Write {
            path: path.clone(),
            source,
        };
        match std::mem::replace(&mut self.sink, Sink::Stdout(Vec::new())) {
            Sink::Stdout(buf) => {
                let mut out = std::io::stdout().lock();
                out.write_all(&buf).map_err(err)?;
                out.flush().map_err(err)
            }
            Sink::Stream(mut w) => w.flush().map_err(err),
            Sink::Temp { file, target } => {
                let file = file.into_inner().map_err(|e| err(e.into_error()))?;
                keep_metadata(file.as_file(), &target);
                file.as_file().sync_all().map_err(err)?;
                let mut pending = Pending::lock();
                let temp = file.path().to_path_buf();
                let result = file.persist(&target).map_err(|e| err(e.error));
                pending.remove(&temp);
                result.map(|_| ())
            }
        }
    }
}

impl Drop for Output {
    fn drop(&mut self) {
        // an unfinished output: remove the temporary file, then forget it
        if let Sink::Temp { file, .. } = std::mem::replace(&mut self.sink, Sink::Stdout(Vec::new()))
        {
            let path = file.get_ref().path().to_path_buf();
            let mut pending = Pending::lock();
            drop(file);
            pending.remove(&path);
        }
    }
}

/// Give the new file the permissions and (where allowed) owner of the file it replaces.
fn keep_metadata(file: &File, target: &Path) {
    let Ok(old) = std::fs::metadata(target) else {
        return;
    };
    let _ = file.set_permissions(old.permissions());
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        let _ = std::os::unix::fs::fchown(file, Some(old.uid()), Some(old.gid()));
    }
}

impl Write for Output {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match &mut self.sink {
            Sink::Temp { file, .. } => file.write(buf),
            Sink::Stream(w) => w.write(buf),
            Sink::Stdout(v) => v.write(buf),
        }
    }

    fn write_all(&mut self, buf: &[u8]) -> std::io::Result<()> {
        match &mut self.sink {
            Sink::Temp { file, .. } => file.write_all(buf),
            Sink::Stream(w) => w.write_all(buf),
            Sink::Stdout(v) => v.write_all(buf),
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        match &mut self.sink {
            Sink::Temp { file, .. } => file.flush(),
            Sink::Stream(w) => w.flush(),
            Sink::Stdout(_) => Ok(()),
        }
    }
}

/// A byte count for messages: `1.6 TB`, `320 MB`, `12 kB` (decimal units).
pub fn bytes(n: f64) -> String {
    const UNITS: [&str; 6] = ["bytes", "kB", "MB", "GB", "TB", "PB"];
    let mut v = n;
    let mut u = 0;
    while v >= 1000.0 && u + 1 < UNITS.len() {
        v /= 1000.0;
        u += 1;
    }
    if u == 0 {
        format!("{v:.0} {}", UNITS[0])
    } else {
        format!("{v:.1} {}", UNITS[u])
    }
}

/// Refuse, naming `option`, an output to `path` of about `needed` bytes (`what` says how
/// that is counted) when the file system it would be written to has less space free. A path
/// that is not a regular file (or not yet one) is not checked: a FIFO or device does not
/// store what it is given.
///
/// # Errors
/// [`CliError::option`] with the size needed and the space free.
pub fn check_space(
    option: &'static str,
    path: &Path,
    needed: f64,
    what: &str,
) -> Result<(), CliError> {
    if std::fs::metadata(path).is_ok_and(|m| !m.is_file()) {
        return Ok(());
    }
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let Some(free) = free_space(dir) else {
        return Ok(());
    };
    if needed > free as f64 {
        return Err(CliError::option(
            option,
            format!(
                "the output would need about {} ({what}), but `{}` has {} free",
                bytes(needed),
                dir.display(),
                bytes(free as f64)
            ),
        ));
    }
    Ok(())
}

/// Bytes available to an unprivileged user on the file system of `dir`.
fn free_space(dir: &Path) -> Option<u64> {
    #[cfg(unix)]
    {
        let s = rustix::fs::statvfs(dir).ok()?;
        Some(s.f_bavail.saturating_mul(s.f_frsize))
    }
    #[cfg(not(unix))]
    {
        let _ = dir;
        None
    }
}

/// A CSV output through `csv::Writer`: a header, then rows of numbers in shortest
/// round-trip form ([`Num`]) and optional text cells (quoted when they need it). A
/// non-finite number is never written: [`CsvOut::row`] refuses it, naming the column.
pub struct CsvOut {
    writer: csv::Writer<Output>,
    header: Vec<String>,
    cell: String,
    rows: u64,
}

impl std::fmt::Debug for CsvOut {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CsvOut")
            .field("header", &self.header)
            .field("rows", &self.rows)
            .finish()
    }
}

impl CsvOut {
    /// Start `out` with the header `names`.
    ///
    /// # Errors
    /// [`CliError::Write`].
    pub fn new<S: AsRef<str>>(out: Output, names: &[S]) -> Result<Self, CliError> {
        let header: Vec<String> = names.iter().map(|n| n.as_ref().to_owned()).collect();
        let mut writer = csv::WriterBuilder::new().from_writer(out);
        writer
            .write_record(&header)
            .map_err(|e| csv_write_error(writer.get_ref(), e))?;
        Ok(Self {
            writer,
            header,
            cell: String::new(),
            rows: 0,
        })
    }

    /// Write one row: `numbers` in the first columns, then `text` cells.
    ///
    /// # Errors
    /// [`CliError::compute`] for a non-finite number (nothing of the row is written),
    /// [`CliError::Write`].
    pub fn row(&mut self, numbers: &[f64], text: &[&str]) -> Result<(), CliError> {
        if let Some(k) = numbers.iter().position(|v| !v.is_finite()) {
            let column = self.header.get(k).map_or("?", String::as_str);
            return Err(CliError::compute(format!(
                "output row {}, column `{column}`: the value {} is not finite; nothing \
                 was written",
                self.rows + 1,
                numbers[k]
            )));
        }
        for v in numbers {
            self.cell.clear();
            let _ = write!(self.cell, "{}", Num(*v));
            self.writer
                .write_field(self.cell.as_bytes())
                .map_err(|e| csv_write_error(self.writer.get_ref(), e))?;
        }
        for t in text {
            self.writer
                .write_field(t)
                .map_err(|e| csv_write_error(self.writer.get_ref(), e))?;
        }
        self.writer
            .write_record(None::<&[u8]>)
            .map_err(|e| csv_write_error(self.writer.get_ref(), e))?;
        self.rows += 1;
        Ok(())
    }

    /// Flush and finish the output ([`Output::finish`]).
    ///
    /// # Errors
    /// [`CliError::Write`].
    pub fn finish(self) -> Result<(), CliError> {
        let out = self.writer.into_inner().map_err(|e| {
            let source = std::io::Error::other(e.error().to_string());
            e.into_inner().get_ref().error(source)
        })?;
        out.finish()
    }
}

fn csv_write_error(out: &Output, e: csv::Error) -> CliError {
    match e.into_kind() {
        csv::ErrorKind::Io(source) => out.error(source),
        other => out.error(std::io::Error::other(format!("{other:?}"))),
    }
}

/// Whether two output paths name the same file (existing or not): same directory, same name.
pub fn same_target(a: &Path, b: &Path) -> bool {
    let resolve = |p: &Path| {
        let dir = match p.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        std::fs::canonicalize(dir)
            .ok()
            .zip(p.file_name())
            .map(|(d, n)| d.join(n))
    };
    match (resolve(a), resolve(b)) {
        (Some(x), Some(y)) => x == y,
        _ => a == b,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn output_is_atomic() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.csv");
        let mut o = Output::create("--output", &path, &[]).unwrap();
        o.emit(format_args!("partial")).unwrap();
        drop(o);
        assert!(!path.exists());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
        let mut o = Output::create("--output", &path, &[]).unwrap();
        o.emit(format_args!("done\n")).unwrap();
        o.finish().unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "done\n");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
        let missing_dir = dir.path().join("nope").join("out.csv");
        let e = Output::create("--output", &missing_dir, &[])
            .unwrap_err()
            .to_string();
        assert!(e.contains("out.csv"), "{e}");
    }

    #[test]
    fn an_input_is_never_an_output() {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("in.csv");
        std::fs::write(&input, "keep").unwrap();
        let spelled = dir.path().join(".").join("in.csv");
        let e = Output::create(
            "--output",
            &spelled,
            &[Input {
                option: "--input",
                path: &input,
            }],
        )
        .unwrap_err()
        .to_string();
        assert!(e.starts_with("--output: ") && e.contains("--input"), "{e}");
        assert_eq!(std::fs::read_to_string(&input).unwrap(), "keep");
    }

    #[test]
    fn csv_rows_are_quoted_and_finite() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.csv");
        let out = Output::create("--output", &path, &[]).unwrap();
        let mut csv = CsvOut::new(out, &["a", "b", "note"]).unwrap();
        csv.row(&[0.1, 1e-7], &["x, \"y\""]).unwrap();
        let e = csv.row(&[1.0, f64::NAN], &["z"]).unwrap_err().to_string();
        assert!(e.contains("row 2, column `b`"), "{e}");
        csv.finish().unwrap();
        assert_eq!(
            std::fs::read_to_string(&path).unwrap(),
            "a,b,note\n0.1,1e-7,\"x, \"\"y\"\"\"\n"
        );
        assert_eq!(bytes(1.58e12), "1.6 TB");
        assert_eq!(bytes(12.0), "12 bytes");
    }
}
