//! The process-wide registry of temporary outputs, and cancellation.
//!
//! Every temporary file or folder is registered while it exists, and every [`ResultWriter`]
//! (crate::ResultWriter) counts itself as active from its start to the end of its commit.
//! Operations that must not be split by a cancellation (creating a temporary, putting the
//! results in place) run under the registry's lock.

use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

/// What a cancellation must clean up.
#[derive(Debug)]
pub(crate) struct Registry {
    /// Temporary files and folders.
    pub(crate) temps: Vec<PathBuf>,
    /// Result writers between `begin` and the end of their commit; they report a cancellation
    /// themselves.
    pub(crate) writers: usize,
    /// The last destination whose new results were put in place.
    pub(crate) committed: Option<PathBuf>,
}

static REGISTRY: Mutex<Registry> = Mutex::new(Registry {
    temps: Vec::new(),
    writers: 0,
    committed: None,
});

/// Locks the registry; a poisoned lock (a panic elsewhere) is still usable for clean-up.
pub(crate) fn registry() -> MutexGuard<'static, Registry> {
    REGISTRY.lock().unwrap_or_else(|e| e.into_inner())
}

impl Registry {
    pub(crate) fn track(&mut self, path: &Path) {
        self.temps.push(path.to_path_buf());
    }

    pub(crate) fn untrack(&mut self, path: &Path) {
        self.temps.retain(|p| p != path);
    }
}

/// Whether a cancellation was requested (and not reset since): the request of
/// [`rotorvib_assembly::cancel`], which stops the analyses too.
pub fn is_cancelled() -> bool {
    rotorvib_assembly::cancel::is_requested()
}

/// Clears a cancellation request, so that the next run computes and its writer writes (a
/// binding whose user interrupted one run and starts another).
pub fn reset_cancel() {
    rotorvib_assembly::cancel::reset();
}

/// The registry held after [`request_cancel`] removed every temporary: until it is dropped no
/// writer can create a temporary or commit. A caller about to exit keeps it until the end.
#[derive(Debug)]
pub struct Cleanup {
    guard: MutexGuard<'static, Registry>,
    /// How many temporary files and folders were removed.
    pub removed: usize,
}

impl Cleanup {
    /// The destination whose new results were put in place before the cancellation, if any
    /// (the results are then the new ones, complete).
    pub fn committed(&self) -> Option<&Path> {
        self.guard.committed.as_deref()
    }
}

/// Requests cancellation: every analysis in flight stops at its next check
/// ([`rotorvib_assembly::cancel`]), every active [`crate::ResultWriter`] returns
/// [`crate::Error::Cancelled`] at its next file and removes its temporary folder.
///
/// When no writer is active (the caller is still computing, or writes single files with
/// [`crate::AtomicFile`]), nothing would report the cancellation: the registered temporaries are
/// then removed here and the registry stays locked in the returned [`Cleanup`], so that nothing
/// new is created or committed while the caller ends. With an active writer, `None`: the writer
/// reports it. A commit in progress is waited for (it is not split).
pub fn request_cancel() -> Option<Cleanup> {
    rotorvib_assembly::cancel::request();
    let guard = registry();
    if guard.writers > 0 {
        return None;
    }
    let removed = guard.temps.len();
    for p in &guard.temps {
        remove_path(p);
    }
    Some(Cleanup { guard, removed })
}

/// Removes a file or a folder (and its content). A folder is first renamed to a fresh name, so
/// that a writer still running on another thread cannot recreate files under its old path.
pub(crate) fn remove_path(path: &Path) {
    match std::fs::symlink_metadata(path) {
        Ok(m) if m.is_dir() => {
            let trash = trash_name(path);
            let target = if std::fs::rename(path, &trash).is_ok() {
                trash
            } else {
                path.to_path_buf()
            };
            for _ in 0..5 {
                if std::fs::remove_dir_all(&target).is_ok() || !target.exists() {
                    break;
                }
            }
        }
        Ok(_) => {
            let _ = std::fs::remove_file(path);
        }
        Err(_) => {}
    }
}

/// `.NAME.rotorvib-tmp-<pid>` → `.NAME.rotorvib-removing-<pid>` (a name the stale-temporary
/// sweep recognises too).
fn trash_name(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let base = match name.rfind(".rotorvib-") {
        Some(k) => name[..k].to_string(),
        None => format!(".{name}"),
    };
    path.with_file_name(format!("{base}.rotorvib-removing-{}", std::process::id()))
}

/// Whether a process of this pid runs (unknown: assumed to run, so nothing of it is removed).
pub(crate) fn process_alive(pid: u32) -> bool {
    if pid == std::process::id() {
        return true;
    }
    let proc_root = Path::new("/proc");
    if !proc_root.join("self").exists() {
        return true;
    }
    match std::fs::read_to_string(proc_root.join(pid.to_string()).join("stat")) {
        // A zombie has ended; it only waits to be reaped.
        Ok(stat) => !stat
            .rsplit(')')
            .next()
            .is_some_and(|rest| rest.trim_start().starts_with('Z')),
        Err(_) => false,
    }
}

/// The pid of a temporary name `<prefix>.rotorvib-<what>-<pid>` (`what` one of `tmp`,
/// `removing`, `old`), if `name` is one for `prefix`.
pub(crate) fn temp_pid(name: &str, prefix: &str) -> Option<u32> {
    let rest = name.strip_prefix(prefix)?.strip_prefix(".rotorvib-")?;
    let (what, pid) = rest.rsplit_once('-')?;
    if !matches!(what, "tmp" | "removing" | "old") {
        return None;
    }
    pid.parse().ok()
}

/// Removes, in `dir`, the temporaries `<prefix>.rotorvib-{tmp,removing,old}-<pid>` of processes
/// that no longer run. Returns how many were removed.
pub(crate) fn remove_stale(dir: &Path, prefix: &str) -> usize {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    let mut n = 0;
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if let Some(pid) = temp_pid(&name, prefix)
            && !process_alive(pid)
        {
            remove_path(&e.path());
            n += 1;
        }
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn temporary_names_give_their_pid() {
        assert_eq!(temp_pid(".res.rotorvib-tmp-123", ".res"), Some(123));
        assert_eq!(temp_pid(".res.rotorvib-old-7", ".res"), Some(7));
        assert_eq!(temp_pid(".res.rotorvib-removing-9", ".res"), Some(9));
        assert_eq!(temp_pid(".res.rotorvib-lock", ".res"), None);
        assert_eq!(temp_pid(".other.rotorvib-tmp-123", ".res"), None);
        assert_eq!(temp_pid(".res.rotorvib-tmp-x", ".res"), None);
        assert_eq!(temp_pid("res", ".res"), None);
    }

    #[test]
    fn this_process_runs_and_a_free_pid_does_not() {
        assert!(process_alive(std::process::id()));
        // Linux pids stay below 2^22.
        if Path::new("/proc/self").exists() {
            assert!(!process_alive(u32::MAX - 1));
        }
    }
}
