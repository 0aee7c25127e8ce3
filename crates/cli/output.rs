//! Writing outputs so that a failed or interrupted command leaves nothing behind.
//!
//! Every temporary output (a file written beside its destination, a result folder being
//! filled) is registered in [`PENDING`] while it exists. An interrupt (Ctrl-C: SIGINT on unix,
//! the console control event on Windows) runs [`on_interrupt`] on the handler's thread: it
//! removes the registered temporaries, puts back previous results that were moved aside, and
//! exits with status 130. Renames that must not be split (moving the previous results aside
//! and the new ones into place) run under the same lock, so an interrupt sees either the old
//! state or the new one.

use anyhow::{Context, Result};
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

/// Exit status of an interrupted command (128 + SIGINT, as shells report it).
pub const INTERRUPTED_STATUS: i32 = 130;

/// What an interrupt must clean up.
#[derive(Debug)]
pub struct Pending {
    /// Temporary files and folders, removed on an interrupt.
    temps: Vec<PathBuf>,
    /// Previous results moved aside: `(aside, dest)`. On an interrupt they go back to `dest`
    /// unless the new results are already there, in which case they are removed.
    aside: Option<(PathBuf, PathBuf)>,
}

/// The registry of temporary outputs (see the module documentation).
pub static PENDING: Mutex<Pending> = Mutex::new(Pending {
    temps: Vec::new(),
    aside: None,
});

/// Locks [`PENDING`]; a poisoned lock (a panic elsewhere) is still usable for clean-up.
pub fn pending() -> MutexGuard<'static, Pending> {
    PENDING.lock().unwrap_or_else(|e| e.into_inner())
}

impl Pending {
    /// Registers a temporary file or folder.
    pub fn track(&mut self, path: &Path) {
        self.temps.push(path.to_path_buf());
    }

    /// Forgets a temporary (it was renamed into place or removed).
    pub fn untrack(&mut self, path: &Path) {
        self.temps.retain(|p| p != path);
    }

    /// Records that the previous results `dest` now sit at `aside`, or clears the record.
    pub fn set_aside(&mut self, aside: Option<(PathBuf, PathBuf)>) {
        self.aside = aside;
    }
}

/// Removes a file or a folder. A folder is first renamed to a fresh name, so that a writer
/// still running on another thread cannot recreate files under its old path, then removed
/// (retried, in case a file was created in it between the listing and the removal).
fn remove_path(path: &Path) {
    if path.is_dir() {
        let trash = path.with_extension(format!("removing-{}", std::process::id()));
        let target = if fs::rename(path, &trash).is_ok() {
            trash
        } else {
            path.to_path_buf()
        };
        for _ in 0..5 {
            if fs::remove_dir_all(&target).is_ok() || !target.exists() {
                break;
            }
        }
    } else {
        let _ = fs::remove_file(path);
    }
}

/// Installs the interrupt handler (once, at start-up).
pub fn install_interrupt_handler() -> Result<()> {
    ctrlc::set_handler(on_interrupt).context("cannot install the Ctrl-C handler")
}

/// The interrupt handler: clean up under the lock (waiting for a rename in progress), then exit
/// with [`INTERRUPTED_STATUS`]. The lock is kept until the process ends, so the command's own
/// threads cannot register or rename anything after the clean-up.
fn on_interrupt() {
    let guard = pending();
    for p in &guard.temps {
        remove_path(p);
    }
    let mut restored = None;
    if let Some((aside, dest)) = &guard.aside {
        if dest.exists() {
            remove_path(aside);
        } else if fs::rename(aside, dest).is_ok() {
            restored = Some(dest.clone());
        }
    }
    match restored {
        Some(dest) => eprintln!(
            "error: interrupted; no output written, the previous results in {} are back in place",
            dest.display()
        ),
        None => eprintln!("error: interrupted; no output written, temporary files removed"),
    }
    std::process::exit(INTERRUPTED_STATUS);
}

/// A file written under a temporary name beside its destination and renamed into place by
/// [`AtomicFile::commit`]; dropped without a commit, it removes the temporary file.
pub struct AtomicFile {
    tmp: PathBuf,
    dest: PathBuf,
    file: Option<std::io::BufWriter<fs::File>>,
}

impl AtomicFile {
    /// Creates the temporary file (and the destination's folder, if missing).
    pub fn create(dest: &Path) -> Result<Self> {
        let dir = dest
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        fs::create_dir_all(dir)
            .with_context(|| format!("cannot create the folder {}", dir.display()))?;
        let name = dest
            .file_name()
            .with_context(|| format!("{} is not a file name", dest.display()))?
            .to_string_lossy()
            .into_owned();
        let tmp = dir.join(format!(".{name}.rotorvib-tmp-{}", std::process::id()));
        let mut pending = pending();
        let file =
            fs::File::create(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
        pending.track(&tmp);
        drop(pending);
        Ok(AtomicFile {
            tmp,
            dest: dest.to_path_buf(),
            file: Some(std::io::BufWriter::new(file)),
        })
    }

    /// The writer.
    pub fn writer(&mut self) -> &mut std::io::BufWriter<fs::File> {
        self.file.as_mut().expect("the file is open until commit")
    }

    /// Flushes, syncs and renames the file into place; on failure the temporary file is removed.
    pub fn commit(mut self) -> Result<()> {
        let written = {
            let w = self.file.as_mut().expect("the file is open until commit");
            w.flush().and_then(|()| w.get_ref().sync_all())
        };
        written.with_context(|| format!("cannot write {}", self.tmp.display()))?;
        // Closed here; from now on Drop has nothing to remove.
        self.file = None;
        let mut pending = pending();
        let moved = fs::rename(&self.tmp, &self.dest);
        if moved.is_err() {
            let _ = fs::remove_file(&self.tmp);
        }
        pending.untrack(&self.tmp);
        drop(pending);
        moved.with_context(|| format!("cannot move {} into place", self.dest.display()))?;
        Ok(())
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.file.is_some() {
            self.file = None;
            let mut pending = pending();
            let _ = fs::remove_file(&self.tmp);
            pending.untrack(&self.tmp);
        }
    }
}
