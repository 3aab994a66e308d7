//! Interrupted runs leave nothing behind: the temporary files and directories in flight are
//! kept in one registry ([`Pending`]), and on SIGINT, SIGTERM or SIGHUP a watcher thread
//! ([`install`]) removes them and then ends the process as the signal would have (so the
//! shell sees the signal).
//!
//! A path is registered, and renamed into place, while the registry is locked
//! ([`Pending::lock`]), so an interruption finds either the temporary path (and removes it)
//! or the finished output (and leaves it).
//!
//! A long computation that can stop early with a useful result (the layout placement) asks
//! for the first SIGINT to be a request instead ([`Interrupts::soft`]): that SIGINT sets a
//! flag the computation polls, and the next one (or SIGTERM, SIGHUP) ends the process as
//! above.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, MutexGuard};

/// Whether the next SIGINT only sets [`CANCEL`].
static SOFT: AtomicBool = AtomicBool::new(false);
/// Set by a SIGINT while interrupts are soft.
static CANCEL: AtomicBool = AtomicBool::new(false);

/// The mode of SIGINT for the computation in flight.
#[derive(Debug)]
pub struct Interrupts;

impl Interrupts {
    /// Make the next SIGINT a request to stop: it sets the returned flag (and interrupts are
    /// hard again, so a second SIGINT ends the process). Call [`Interrupts::hard`] when the
    /// computation is over.
    pub fn soft() -> &'static AtomicBool {
        CANCEL.store(false, Ordering::SeqCst);
        SOFT.store(true, Ordering::SeqCst);
        &CANCEL
    }

    /// SIGINT ends the process again (removing the temporary paths).
    pub fn hard() {
        SOFT.store(false, Ordering::SeqCst);
    }
}

/// The registry of temporary files and directories to remove on an interruption.
#[derive(Debug)]
pub struct Pending(Vec<PathBuf>);

static PENDING: Mutex<Pending> = Mutex::new(Pending(Vec::new()));

impl Pending {
    /// Lock the registry (a poisoned lock is still usable: it only holds paths).
    pub fn lock() -> MutexGuard<'static, Pending> {
        PENDING.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Remove `path` (a file, or a directory with everything in it) on an interruption.
    pub fn add(&mut self, path: &Path) {
        self.0.push(path.to_path_buf());
    }

    /// Forget `path` (renamed into place, or already removed).
    pub fn remove(&mut self, path: &Path) {
        self.0.retain(|p| p != path);
    }

    /// Whether `path` is registered.
    pub fn contains(&self, path: &Path) -> bool {
        self.0.iter().any(|p| p == path)
    }

    fn remove_all(&mut self) {
        for p in self.0.drain(..) {
            if p.is_dir() {
                let _ = std::fs::remove_dir_all(&p);
            } else {
                let _ = std::fs::remove_file(&p);
            }
        }
    }
}

/// Start the watcher thread (once, at start-up). Without signal support (not Unix) this
/// does nothing.
pub fn install() {
    #[cfg(unix)]
    {
        use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
        use signal_hook::iterator::Signals;
        let Ok(mut signals) = Signals::new([SIGINT, SIGTERM, SIGHUP]) else {
            return;
        };
        std::thread::spawn(move || {
            for signal in signals.forever() {
                if signal == SIGINT && SOFT.swap(false, Ordering::SeqCst) {
                    CANCEL.store(true, Ordering::SeqCst);
                    continue;
                }
                let mut pending = Pending::lock();
                pending.remove_all();
                // end as the signal would have; exit in case the default action is ignored
                let _ = signal_hook::low_level::emulate_default_handler(signal);
                std::process::exit(128 + signal);
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_registry_forgets_what_it_is_told_to() {
        let a = Path::new("/nonexistent/leverarm-tools-a");
        let mut p = Pending::lock();
        p.add(a);
        assert!(p.contains(a));
        p.remove(a);
        assert!(!p.contains(a));
    }
}
