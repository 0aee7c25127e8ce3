//! The advisory lock of a destination: the file `.NAME.rotorvib-lock` beside it, locked with
//! [`std::fs::File::lock`] (`flock` on unix, `LockFileEx` on Windows).
//!
//! The lock file is removed by its holder before it unlocks, so that no file is left behind.
//! A process that opened the file before the removal and then obtains the lock holds a lock on
//! a file that no longer has that name; it sees so (the name now names another file, or none)
//! and starts over with the current file.

use crate::{Error, Result};
use std::fs::{File, OpenOptions};
use std::path::{Path, PathBuf};

/// A held lock; released (and its file removed) on drop.
#[derive(Debug)]
pub(crate) struct FolderLock {
    file: Option<File>,
    path: PathBuf,
}

impl FolderLock {
    /// Takes the lock at `path`, calling `on_wait` once if another process holds it and waiting
    /// for it.
    pub(crate) fn acquire(path: &Path, on_wait: &dyn Fn()) -> Result<Self> {
        let mut told = false;
        loop {
            let file = OpenOptions::new()
                .create(true)
                .truncate(false)
                .write(true)
                .open(path)
                .map_err(Error::os("create the lock file", path))?;
            match file.try_lock() {
                Ok(()) => {}
                Err(std::fs::TryLockError::WouldBlock) => {
                    if !told {
                        on_wait();
                        told = true;
                    }
                    file.lock().map_err(Error::os("lock", path))?;
                }
                Err(std::fs::TryLockError::Error(e)) => {
                    return Err(Error::os("lock", path)(e));
                }
            }
            if same_file(&file, path) {
                return Ok(FolderLock {
                    file: Some(file),
                    path: path.to_path_buf(),
                });
            }
            // The holder removed the file after we opened it: lock the current one.
        }
    }
}

#[cfg(unix)]
fn same_file(file: &File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (file.metadata(), std::fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

#[cfg(not(unix))]
fn same_file(_file: &File, _path: &Path) -> bool {
    // The lock file is not removed on other systems (see Drop), so it is always the same.
    true
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        // Removed while still locked: a waiter then sees that its file is gone and starts over.
        #[cfg(unix)]
        let _ = std::fs::remove_file(&self.path);
        if let Some(f) = self.file.take() {
            let _ = f.unlock();
        }
    }
}
