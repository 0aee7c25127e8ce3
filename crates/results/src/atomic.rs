//! [`AtomicFile`]: one file written under a temporary name beside its destination and renamed
//! into place.

use crate::registry::{registry, remove_stale};
use crate::{Error, Result};
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

/// A file written under the temporary name `.NAME.rotorvib-tmp-<pid>` beside its destination
/// and renamed into place by [`AtomicFile::commit`]; dropped without a commit, it removes the
/// temporary file. The temporary is registered for [`crate::request_cancel`], and stale
/// temporaries of the same destination left by ended processes are removed on creation.
#[derive(Debug)]
pub struct AtomicFile {
    tmp: PathBuf,
    dest: PathBuf,
    file: Option<std::io::BufWriter<fs::File>>,
}

impl AtomicFile {
    /// Creates the temporary file (and the destination's folder, if missing).
    ///
    /// # Errors
    /// [`Error::Cancelled`] after [`crate::request_cancel`]; [`Error::Os`] when the folder or
    /// the file cannot be created (or the destination is a folder).
    pub fn create(dest: &Path) -> Result<Self> {
        let dir = dest
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        fs::create_dir_all(dir).map_err(Error::os("create the folder", dir))?;
        let name = dest
            .file_name()
            .ok_or_else(|| Error::BadName {
                name: dest.display().to_string(),
                reason: "not a file name".into(),
            })?
            .to_string_lossy()
            .into_owned();
        if fs::metadata(dest).is_ok_and(|m| m.is_dir()) {
            return Err(Error::Os {
                what: "write",
                path: dest.to_path_buf(),
                error: std::io::Error::new(std::io::ErrorKind::IsADirectory, "it is a folder"),
            });
        }
        remove_stale(dir, &format!(".{name}"));
        let tmp = dir.join(format!(".{name}.rotorvib-tmp-{}", std::process::id()));
        let mut reg = registry();
        if crate::is_cancelled() {
            return Err(Error::Cancelled);
        }
        let file = fs::File::create(&tmp).map_err(Error::os("create", &tmp))?;
        reg.track(&tmp);
        drop(reg);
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
    ///
    /// # Errors
    /// [`Error::Cancelled`] after [`crate::request_cancel`]; [`Error::Os`].
    pub fn commit(mut self) -> Result<()> {
        let written = {
            let w = self.file.as_mut().expect("the file is open until commit");
            w.flush().and_then(|()| w.get_ref().sync_all())
        };
        written.map_err(Error::os("write", &self.tmp))?;
        let mut reg = registry();
        if crate::is_cancelled() {
            return Err(Error::Cancelled);
        }
        // Closed here; from now on Drop has nothing to remove.
        self.file = None;
        let moved = fs::rename(&self.tmp, &self.dest);
        if moved.is_err() {
            let _ = fs::remove_file(&self.tmp);
        }
        reg.untrack(&self.tmp);
        drop(reg);
        moved.map_err(Error::os("move into place", &self.dest))
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.file.is_some() {
            self.file = None;
            let mut reg = registry();
            let _ = fs::remove_file(&self.tmp);
            reg.untrack(&self.tmp);
        }
    }
}
