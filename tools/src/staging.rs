//! A directory of output files written whole or not at all ([`Staging`]).
//!
//! Before anything is computed, the destination is checked: its parent must exist, and where
//! it exists, each of the files the program writes must be absent or a regular file;
//! otherwise the run is refused naming the file at fault. Everything is then written into a
//! hidden staging directory (beside the destination when it does not exist, inside it when
//! it does, so that every rename stays on one file system) and swapped in whole at the end:
//! the staging directory is renamed to the destination, or the files it replaces are moved
//! aside, the new ones moved in, and on any failure the old ones put back. Other files in
//! the destination are left alone. On a failure or an interruption (SIGINT, SIGTERM; see
//! [`interrupt`](crate::interrupt)) the staging directory is removed and the destination is
//! as it was.
//!
//! A single file ([`StagedFile`], a shard's partial result) is staged the same way: a hidden
//! file `.<name>.<random>.tmp` beside it, renamed onto it when it is whole.

use crate::interrupt::Pending;
use std::path::{Path, PathBuf};

/// A file or directory that cannot be written, and why.
#[derive(Debug, thiserror::Error)]
#[error("cannot write `{}`: {source}", path.display())]
pub struct StageError {
    /// The file or directory at fault.
    pub path: PathBuf,
    /// The operating system's reason.
    #[source]
    pub source: std::io::Error,
}

/// The files of one run, staged in a hidden directory and swapped into the destination
/// whole (module docs).
#[derive(Debug)]
pub struct Staging {
    /// `None` once committed.
    dir: Option<tempfile::TempDir>,
    dest: PathBuf,
    /// The names a run may write.
    names: &'static [&'static str],
    files: Vec<String>,
}

impl Drop for Staging {
    fn drop(&mut self) {
        // abandoned (an error on the way): remove the directory, then forget it
        if let Some(dir) = self.dir.take() {
            let path = dir.path().to_path_buf();
            let mut pending = Pending::lock();
            drop(dir);
            pending.remove(&path);
        }
    }
}

fn write_error(path: PathBuf) -> impl Fn(std::io::Error) -> StageError {
    move |source| StageError {
        path: path.clone(),
        source,
    }
}

/// Refuse a destination where one of `names` exists and is not a regular file (it could not
/// be replaced, or replacing it would destroy what it is), naming it.
fn preflight(dest: &Path, names: &[&str]) -> Result<(), StageError> {
    for name in names {
        let path = dest.join(name);
        if let Ok(m) = std::fs::symlink_metadata(&path)
            && !m.is_file()
        {
            let what = if m.is_dir() {
                "a directory"
            } else if m.file_type().is_symlink() {
                "a symbolic link"
            } else {
                "not a regular file"
            };
            return Err(write_error(path)(std::io::Error::other(format!(
                "it is {what}, so it would not be replaced; move it away first"
            ))));
        }
    }
    Ok(())
}

impl Staging {
    /// Stage the files `names` for `dest`: its parent must be an existing directory, `dest`
    /// must not be anything but a directory, and no file of `names` in it anything but a
    /// regular file.
    ///
    /// # Errors
    /// [`StageError`] naming `dest` or the file at fault.
    pub fn create(dest: &Path, names: &'static [&'static str]) -> Result<Self, StageError> {
        let err = write_error(dest.to_path_buf());
        let exists = match std::fs::metadata(dest) {
            Ok(m) if m.is_dir() => true,
            Ok(_) => return Err(err(std::io::Error::other("exists and is not a directory"))),
            Err(_) => false,
        };
        let parent = match dest.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        if !parent.is_dir() {
            return Err(err(std::io::Error::other(format!(
                "parent directory `{}` does not exist or is not a directory",
                parent.display()
            ))));
        }
        if exists {
            preflight(dest, names)?;
        }
        let name = dest
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "output".to_owned());
        let prefix = format!(".{name}.");
        let mut builder = tempfile::Builder::new();
        builder.prefix(&prefix).suffix(".tmp");
        let mut pending = Pending::lock();
        let dir = if exists {
            builder.tempdir_in(dest)
        } else {
            builder.tempdir_in(parent)
        }
        .map_err(err)?;
        pending.add(dir.path());
        Ok(Self {
            dir: Some(dir),
            dest: dest.to_path_buf(),
            names,
            files: Vec::new(),
        })
    }

    /// Write one file into the staging directory.
    ///
    /// # Errors
    /// [`StageError`] naming the file in the destination.
    pub fn write(&mut self, name: &str, contents: &str) -> Result<(), StageError> {
        self.write_with(name, |f| f.write_all(contents.as_bytes()))
    }

    /// Write one file into the staging directory through `fill`, buffered.
    ///
    /// # Errors
    /// [`StageError`] naming the file in the destination.
    pub fn write_with(
        &mut self,
        name: &str,
        fill: impl FnOnce(&mut dyn std::io::Write) -> std::io::Result<()>,
    ) -> Result<(), StageError> {
        debug_assert!(self.names.contains(&name), "{name} is not staged");
        let path = self.staged().join(name);
        let err = write_error(self.dest.join(name));
        let file = std::fs::File::create(&path).map_err(&err)?;
        let mut w = std::io::BufWriter::new(file);
        fill(&mut w).map_err(&err)?;
        std::io::Write::flush(&mut w).map_err(&err)?;
        self.files.push(name.to_owned());
        Ok(())
    }

    /// The staging directory.
    fn staged(&self) -> &Path {
        self.dir.as_ref().map_or(Path::new(""), |d| d.path())
    }

    /// The names written so far, in order.
    pub fn files(&self) -> &[String] {
        &self.files
    }

    /// Swap the staged files into the destination whole: rename the staging directory when
    /// the destination does not exist; else move the files it replaces aside, move the new
    /// ones in, and on a failure put everything back.
    ///
    /// # Errors
    /// [`StageError`] naming the file at fault; the destination is as it was and the
    /// staging directory is removed.
    pub fn commit(mut self) -> Result<PathBuf, StageError> {
        let mut pending = Pending::lock();
        let staged = self.staged().to_path_buf();
        let result = self.swap(&staged);
        if let Some(dir) = self.dir.take() {
            if matches!(result, Ok(true)) {
                // renamed into place: nothing left to remove
                let _ = dir.keep();
            } else {
                drop(dir);
            }
        }
        pending.remove(&staged);
        result.map(|_| self.dest.clone())
    }

    /// The swap of [`Staging::commit`]; `true` when the staging directory became the
    /// destination.
    fn swap(&self, staged: &Path) -> Result<bool, StageError> {
        let dest = &self.dest;
        if !dest.exists() {
            #[cfg(unix)]
            {
                use std::os::unix::fs::PermissionsExt;
                // a temporary directory is private (0o700); the result should not be
                std::fs::set_permissions(staged, std::fs::Permissions::from_mode(0o755))
                    .map_err(write_error(dest.clone()))?;
            }
            match std::fs::rename(staged, dest) {
                Ok(()) => return Ok(true),
                // created meanwhile: swap file by file below
                Err(_) if dest.is_dir() => {}
                Err(e) => return Err(write_error(dest.clone())(e)),
            }
        }
        // the staging directory is then inside `dest` (or beside it if `dest` was created
        // meanwhile; a rename across file systems fails and is rolled back)
        preflight(dest, self.names)?;
        let aside = staged.join(".replaced");
        std::fs::create_dir(&aside).map_err(write_error(dest.clone()))?;
        let mut moved_aside = Vec::new();
        let mut moved_in = Vec::new();
        let mut outcome = Ok(());
        for name in &self.files {
            let target = dest.join(name);
            if target.exists() {
                if let Err(e) = std::fs::rename(&target, aside.join(name)) {
                    outcome = Err(write_error(target)(e));
                    break;
                }
                moved_aside.push(name);
            }
        }
        if outcome.is_ok() {
            for name in &self.files {
                if let Err(e) = std::fs::rename(staged.join(name), dest.join(name)) {
                    outcome = Err(write_error(dest.join(name))(e));
                    break;
                }
                moved_in.push(name);
            }
        }
        if outcome.is_err() {
            for name in moved_in {
                let _ = std::fs::rename(dest.join(name), staged.join(name));
            }
            for name in moved_aside {
                let _ = std::fs::rename(aside.join(name), dest.join(name));
            }
        }
        outcome.map(|()| false)
    }
}

/// One file written whole or not at all (module docs): checked and staged before anything
/// is computed, renamed onto its destination by [`StagedFile::commit`]. Dropped uncommitted
/// (an error on the way) or interrupted, the staging file is removed and the destination is
/// as it was; a run killed outright leaves at most its hidden staging file, never a
/// destination half written.
#[derive(Debug)]
pub struct StagedFile {
    /// `None` once committed.
    file: Option<tempfile::NamedTempFile>,
    dest: PathBuf,
}

impl Drop for StagedFile {
    fn drop(&mut self) {
        // abandoned: remove the file, then forget it
        if let Some(file) = self.file.take() {
            let path = file.path().to_path_buf();
            let mut pending = Pending::lock();
            drop(file);
            pending.remove(&path);
        }
    }
}

impl StagedFile {
    /// Stage a file for `dest`: its directory must exist and `dest` must be absent or a
    /// regular file.
    ///
    /// # Errors
    /// [`StageError`] naming `dest`.
    pub fn create(dest: &Path) -> Result<Self, StageError> {
        let err = write_error(dest.to_path_buf());
        if let Ok(m) = std::fs::metadata(dest)
            && !m.is_file()
        {
            let what = if m.is_dir() {
                "a directory"
            } else {
                "not a regular file"
            };
            return Err(err(std::io::Error::other(format!(
                "it is {what}, expected a file"
            ))));
        }
        let dir = match dest.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        let name = dest
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "output".to_owned());
        let prefix = format!(".{name}.");
        let mut builder = tempfile::Builder::new();
        builder.prefix(&prefix).suffix(".tmp");
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            // a temporary file is private (0o600); the result should not be
            builder.permissions(std::fs::Permissions::from_mode(0o644));
        }
        let mut pending = Pending::lock();
        let file = builder.tempfile_in(dir).map_err(err)?;
        pending.add(file.path());
        Ok(Self {
            file: Some(file),
            dest: dest.to_path_buf(),
        })
    }

    /// Write `contents`, sync and rename the file onto the destination.
    ///
    /// # Errors
    /// [`StageError`] naming the destination; it is as it was and the staging file removed.
    pub fn commit(mut self, contents: &str) -> Result<(), StageError> {
        use std::io::Write as _;
        let err = write_error(self.dest.clone());
        let Some(file) = self.file.as_mut() else {
            return Ok(());
        };
        file.write_all(contents.as_bytes()).map_err(&err)?;
        file.as_file().sync_all().map_err(&err)?;
        let Some(file) = self.file.take() else {
            return Ok(());
        };
        let mut pending = Pending::lock();
        let staged = file.path().to_path_buf();
        let result = file.persist(&self.dest);
        pending.remove(&staged);
        // a failed rename hands the file back; dropping it removes it
        result.map(drop).map_err(|e| err(e.error))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const FILES: &[&str] = &["summary.md", "summary.json"];

    #[test]
    fn staging_moves_files_into_place() {
        let root = tempfile::tempdir().unwrap();
        let dest = root.path().join("out");
        let mut s = Staging::create(&dest, FILES).unwrap();
        s.write("summary.md", "1").unwrap();
        assert!(!dest.exists());
        s.commit().unwrap();
        assert_eq!(
            std::fs::read_to_string(dest.join("summary.md")).unwrap(),
            "1"
        );
        // into an existing directory: replace summary.md, keep other files
        std::fs::write(dest.join("keep.txt"), "k").unwrap();
        let mut s = Staging::create(&dest, FILES).unwrap();
        s.write_with("summary.md", |w| w.write_all(b"2")).unwrap();
        s.commit().unwrap();
        assert_eq!(
            std::fs::read_to_string(dest.join("summary.md")).unwrap(),
            "2"
        );
        assert!(dest.join("keep.txt").exists());
        assert_eq!(std::fs::read_dir(&dest).unwrap().count(), 2);
        // nothing but the destination is left in the parent
        assert_eq!(std::fs::read_dir(root.path()).unwrap().count(), 1);
        // an abandoned staging leaves nothing
        let mut s = Staging::create(&root.path().join("other"), FILES).unwrap();
        s.write("summary.json", "3").unwrap();
        let staged = s.staged().to_path_buf();
        assert!(Pending::lock().contains(&staged));
        drop(s);
        assert_eq!(std::fs::read_dir(root.path()).unwrap().count(), 1);
        assert!(!Pending::lock().contains(&staged));
        // a file in the way, a missing parent
        std::fs::write(root.path().join("file"), "").unwrap();
        assert!(Staging::create(&root.path().join("file"), FILES).is_err());
        assert!(Staging::create(&root.path().join("no/such/dir"), FILES).is_err());
    }

    #[test]
    fn a_destination_that_cannot_take_a_file_is_refused_before_writing() {
        let root = tempfile::tempdir().unwrap();
        let dest = root.path().join("out");
        std::fs::create_dir_all(dest.join("summary.json")).unwrap();
        std::fs::write(dest.join("summary.md"), "old").unwrap();
        let e = Staging::create(&dest, FILES).unwrap_err().to_string();
        assert!(e.contains("summary.json") && e.contains("directory"), "{e}");
        assert_eq!(std::fs::read_dir(&dest).unwrap().count(), 2);
        // the same found at commit time: nothing is replaced
        std::fs::remove_dir(dest.join("summary.json")).unwrap();
        let mut s = Staging::create(&dest, FILES).unwrap();
        s.write("summary.md", "new").unwrap();
        s.write("summary.json", "new").unwrap();
        std::fs::create_dir(dest.join("summary.json")).unwrap();
        let e = s.commit().unwrap_err().to_string();
        assert!(e.contains("summary.json"), "{e}");
        assert_eq!(
            std::fs::read_to_string(dest.join("summary.md")).unwrap(),
            "old"
        );
        assert_eq!(std::fs::read_dir(&dest).unwrap().count(), 2);
    }

    #[test]
    fn a_staged_file_appears_whole_or_not_at_all() {
        let root = tempfile::tempdir().unwrap();
        let dest = root.path().join("part.json");
        let f = StagedFile::create(&dest).unwrap();
        let staged = f.file.as_ref().unwrap().path().to_path_buf();
        assert!(Pending::lock().contains(&staged));
        assert!(!dest.exists());
        f.commit("{}\n").unwrap();
        assert_eq!(std::fs::read_to_string(&dest).unwrap(), "{}\n");
        assert!(!Pending::lock().contains(&staged));
        // replaced whole; abandoned, the old file stays and nothing is left beside it
        StagedFile::create(&dest).unwrap().commit("2").unwrap();
        assert_eq!(std::fs::read_to_string(&dest).unwrap(), "2");
        let f = StagedFile::create(&dest).unwrap();
        let staged = f.file.as_ref().unwrap().path().to_path_buf();
        drop(f);
        assert!(!Pending::lock().contains(&staged));
        assert_eq!(std::fs::read_to_string(&dest).unwrap(), "2");
        assert_eq!(std::fs::read_dir(root.path()).unwrap().count(), 1);
        // a directory in the way, a missing directory
        let e = StagedFile::create(root.path()).unwrap_err().to_string();
        assert!(e.contains("a directory"), "{e}");
        assert!(StagedFile::create(&root.path().join("no/such/part.json")).is_err());
    }
}
