//! Interrupted runs leave no staging directory: the directories in flight are kept in one
//! registry, and on SIGINT, SIGTERM or SIGHUP a watcher thread removes them and then ends
//! the process as the signal would have. A directory is registered, and its files swapped
//! into place, while the registry is locked ([`Pending::lock`]).

use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

/// The registry of staging directories to remove on an interruption.
#[derive(Debug)]
pub struct Pending(Vec<PathBuf>);

static PENDING: Mutex<Pending> = Mutex::new(Pending(Vec::new()));

impl Pending {
    /// Lock the registry (a poisoned lock is still usable: it only holds paths).
    pub fn lock() -> MutexGuard<'static, Pending> {
        PENDING.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Remove the directory `path` (and everything in it) on an interruption.
    pub fn add(&mut self, path: &Path) {
        self.0.push(path.to_path_buf());
    }

    /// Forget `path`.
    pub fn remove(&mut self, path: &Path) {
        self.0.retain(|p| p != path);
    }

    /// Whether `path` is registered.
    #[cfg(test)]
    pub fn contains(&self, path: &Path) -> bool {
        self.0.iter().any(|p| p == path)
    }

    fn remove_all(&mut self) {
        for p in self.0.drain(..) {
            let _ = std::fs::remove_dir_all(&p);
        }
    }
}

/// Start the watcher thread (once, at start-up); nothing without signal support (not Unix).
pub fn install() {
    #[cfg(unix)]
    {
        use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
        use signal_hook::iterator::Signals;
        let Ok(mut signals) = Signals::new([SIGINT, SIGTERM, SIGHUP]) else {
            return;
        };
        std::thread::spawn(move || {
            if let Some(signal) = signals.forever().next() {
                let mut pending = Pending::lock();
                pending.remove_all();
                let _ = signal_hook::low_level::emulate_default_handler(signal);
                std::process::exit(128 + signal);
            }
        });
    }
}
