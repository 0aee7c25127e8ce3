//! [`ResultWriter`]: a result folder written into a temporary folder and put in place by
//! [`ResultWriter::commit`] (see the crate documentation for the rules).

use crate::lock::FolderLock;
use crate::registry::{self, registry, remove_path, remove_stale};
use crate::{Error, Result};
use std::collections::BTreeSet;
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The file that marks a folder as rotorvib results and lists the files the program wrote.
pub const MARKER: &str = ".rotorvib-results";

/// The longest output file name, in bytes (file systems allow 255; the temporary and plot
/// names add to a name).
const MAX_NAME_BYTES: usize = 200;

/// How a [`ResultWriter`] may treat its destination.
#[derive(Debug, Clone, Default)]
pub struct WriteOptions {
    /// Write into a folder that is not a result folder (files of the outputs' names are
    /// replaced, other files kept).
    pub force: bool,
    /// The run's input files (the scenario, the data files it names): none may lie inside the
    /// destination.
    pub inputs: Vec<PathBuf>,
    /// The first line of the marker (e.g. `rotorvib 0.1.0 results of scenario 'x'`).
    pub title: String,
}

/// The first line of a marker, then one file name a line (see [`read_manifest`]).
const MANIFEST_HEADER: &str =
    "# files written by rotorvib; only these are replaced or removed by a later run:";

/// The files a result folder's marker lists, or `None` when `dir` has no marker. A marker of an
/// earlier version (one title line, no list) lists nothing.
pub fn read_manifest(dir: &Path) -> Result<Option<BTreeSet<String>>> {
    let path = dir.join(MARKER);
    match fs::read_to_string(&path) {
        Ok(text) => Ok(Some(
            text.lines()
                .skip(1)
                .filter(|l| !l.starts_with('#') && !l.is_empty())
                .filter(|l| check_file_name(l).is_ok())
                .map(str::to_string)
                .collect(),
        )),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(Error::os("read", path)(e)),
    }
}

/// Checks that `name` can be the name of one file of a result folder: not empty, at most 200
/// bytes, no path separator, no `..`/`.` name, no NUL or control character, not a name the
/// writer keeps for itself (the marker, temporaries).
pub fn check_file_name(name: &str) -> std::result::Result<(), String> {
    if name.is_empty() {
        return Err("an empty name".into());
    }
    if name.len() > MAX_NAME_BYTES {
        return Err(format!(
            "{} bytes long, more than the {MAX_NAME_BYTES} a file name may take",
            name.len()
        ));
    }
    if name == "." || name == ".." {
        return Err("not a file name".into());
    }
    if let Some(c) = name.chars().find(|c| matches!(c, '/' | '\\')) {
        return Err(format!("contains the path separator `{c}`"));
    }
    if let Some(c) = name.chars().find(|c| c.is_control()) {
        return Err(format!("contains the control character {:?}", c));
    }
    if name == MARKER || name.contains(".rotorvib-") {
        return Err("a name the result writer keeps for itself".into());
    }
    Ok(())
}

/// A result folder being written: files go into a temporary folder (see [`Self::path`]) and
/// [`Self::commit`] puts them in place. Dropped without a commit (an error, a cancellation), it
/// removes the temporary folder and leaves the destination as it was.
#[derive(Debug)]
pub struct ResultWriter {
    dest: PathBuf,
    tmp: PathBuf,
    names: Vec<String>,
    opts: WriteOptions,
    lock: Option<FolderLock>,
    active: bool,
}

/// `dest`'s parent folder ("." for a bare name) and its file name.
fn split(dest: &Path) -> Result<(PathBuf, String)> {
    let name = dest
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .ok_or_else(|| Error::BadName {
            name: dest.display().to_string(),
            reason: "the output folder must end with a folder name".into(),
        })?;
    let parent = dest
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
        .to_path_buf();
    Ok((parent, name))
}

impl ResultWriter {
    /// Checks the destination (before anything is computed or written: the checks are repeated
    /// under the lock by [`Self::begin`]): it must be absent, an empty folder, a result folder,
    /// or any folder with `force`; no input may lie inside it.
    pub fn precheck(dest: &Path, opts: &WriteOptions) -> Result<()> {
        split(dest)?;
        let meta = match fs::metadata(dest) {
            Ok(m) => m,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
            Err(e) => return Err(Error::os("inspect", dest)(e)),
        };
        if !meta.is_dir() {
            return Err(Error::NotAFolder {
                path: dest.to_path_buf(),
            });
        }
        let canon = fs::canonicalize(dest).map_err(Error::os("inspect", dest))?;
        for input in &opts.inputs {
            if let Ok(c) = fs::canonicalize(input)
                && c.starts_with(&canon)
            {
                return Err(Error::InputInside {
                    input: input.clone(),
                    dest: dest.to_path_buf(),
                });
            }
        }
        if !opts.force && read_manifest(dest)?.is_none() {
            let mut entries = fs::read_dir(dest).map_err(Error::os("list", dest))?;
            if entries.next().is_some() {
                return Err(Error::NotResultFolder {
                    path: dest.to_path_buf(),
                });
            }
        }
        Ok(())
    }

    /// Starts writing the results for `dest`: takes the destination's lock (calling `on_wait`
    /// once if another run holds it, then waiting), repeats [`Self::precheck`], removes stale
    /// temporaries of ended processes and creates the temporary folder.
    ///
    /// # Errors
    /// [`Error::Cancelled`] after [`crate::request_cancel`]; the errors of [`Self::precheck`];
    /// [`Error::Os`] when the folders cannot be created.
    pub fn begin(dest: &Path, opts: WriteOptions, on_wait: &dyn Fn()) -> Result<Self> {
        Self::precheck(dest, &opts)?;
        let (parent, name) = split(dest)?;
        fs::create_dir_all(&parent).map_err(Error::os("create the folder", &parent))?;
        let lock = FolderLock::acquire(&parent.join(format!(".{name}.rotorvib-lock")), on_wait)?;
        // The folder may have changed while another run held the lock.
        Self::precheck(dest, &opts)?;
        remove_stale(&parent, &format!(".{name}"));
        let tmp = parent.join(format!(".{name}.rotorvib-tmp-{}", std::process::id()));
        let mut reg = registry();
        if registry::is_cancelled() {
            return Err(Error::Cancelled);
        }
        remove_path(&tmp);
        fs::create_dir(&tmp).map_err(Error::os("create the folder", &tmp))?;
        reg.track(&tmp);
        reg.writers += 1;
        drop(reg);
        Ok(ResultWriter {
            dest: dest.to_path_buf(),
            tmp,
            names: Vec::new(),
            opts,
            lock: Some(lock),
            active: true,
        })
    }

    /// The destination.
    pub fn dest(&self) -> &Path {
        &self.dest
    }

    /// Registers the output `name` and returns the temporary path to write it at.
    ///
    /// # Errors
    /// [`Error::Cancelled`] after [`crate::request_cancel`]; [`Error::BadName`] for a name that
    /// cannot be a file of the folder ([`check_file_name`]); [`Error::Duplicate`] for a name
    /// given twice.
    pub fn path(&mut self, name: &str) -> Result<PathBuf> {
        if registry::is_cancelled() {
            return Err(Error::Cancelled);
        }
        check_file_name(name).map_err(|reason| Error::BadName {
            name: name.to_string(),
            reason,
        })?;
        if self.names.iter().any(|n| n == name) {
            return Err(Error::Duplicate {
                name: name.to_string(),
            });
        }
        self.names.push(name.to_string());
        Ok(self.tmp.join(name))
    }

    /// Writes the output `name` with `bytes`.
    ///
    /// # Errors
    /// As [`Self::path`], and [`Error::Os`].
    pub fn write(&mut self, name: &str, bytes: &[u8]) -> Result<()> {
        let p = self.path(name)?;
        fs::write(&p, bytes).map_err(Error::os("write", p))
    }

    /// The names written so far, in order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    fn marker_text(&self, names: &BTreeSet<&str>) -> String {
        let mut s = format!(
            "{}\n{MANIFEST_HEADER}\n",
            self.opts.title.replace('\n', " ")
        );
        for n in names {
            s.push_str(n);
            s.push('\n');
        }
        s
    }

    /// Writes a marker listing `names` into `dir`, by a temporary name and a rename.
    fn put_marker(&self, dir: &Path, names: &BTreeSet<&str>) -> Result<()> {
        let tmp = dir.join(format!(
            ".rotorvib-results.rotorvib-tmp-{}",
            std::process::id()
        ));
        let mut f = fs::File::create(&tmp).map_err(Error::os("create", &tmp))?;
        f.write_all(self.marker_text(names).as_bytes())
            .map_err(Error::os("write", &tmp))?;
        drop(f);
        fs::rename(&tmp, dir.join(MARKER)).map_err(|e| {
            let _ = fs::remove_file(&tmp);
            Error::os("write", dir.join(MARKER))(e)
        })
    }

    /// Puts the results in place and releases the lock.
    ///
    /// A destination that does not exist, or is an empty folder, becomes the temporary folder
    /// by one rename. In a result folder (or any folder with `force`), each output replaces
    /// the file of its name, then the files the previous marker listed and this run did not
    /// write are removed, and the marker is rewritten; a file of an output's name that the
    /// marker does not list is refused before anything moves (unless `force`). The moves run
    /// under the registry's lock, so a cancellation sees the previous results or the new ones.
    ///
    /// # Errors
    /// [`Error::Cancelled`] if a cancellation came before the moves began; [`Error::Foreign`];
    /// [`Error::Os`]. On an error before the moves the destination is as it was.
    pub fn commit(mut self) -> Result<()> {
        let names: BTreeSet<&str> = self.names.iter().map(String::as_str).collect();
        let mut reg = registry();
        if registry::is_cancelled() {
            return Err(Error::Cancelled);
        }
        let existing = match fs::metadata(&self.dest) {
            Ok(m) if m.is_dir() => true,
            Ok(_) => {
                return Err(Error::NotAFolder {
                    path: self.dest.clone(),
                });
            }
            Err(_) => false,
        };
        let old = if existing {
            read_manifest(&self.dest)?
        } else {
            None
        };
        let empty = existing
            && fs::read_dir(&self.dest)
                .map_err(Error::os("list", &self.dest))?
                .next()
                .is_none();
        if !existing || empty {
            self.put_marker(&self.tmp.clone(), &names)?;
            fs::rename(&self.tmp, &self.dest)
                .map_err(Error::os("move the results into", &self.dest))?;
        } else {
            if old.is_none() && !self.opts.force {
                return Err(Error::NotResultFolder {
                    path: self.dest.clone(),
                });
            }
            let old = old.unwrap_or_default();
            if !self.opts.force {
                for n in &names {
                    let p = self.dest.join(n);
                    if !old.contains(*n) && fs::symlink_metadata(&p).is_ok() {
                        return Err(Error::Foreign { path: p });
                    }
                }
            }
            // A process killed during the moves leaves a marker listing every file it may
            // have written, old and new: the next run removes or replaces them all.
            let mut union: BTreeSet<&str> = names.clone();
            union.extend(old.iter().map(String::as_str));
            self.put_marker(&self.dest, &union)?;
            for n in &names {
                let to = self.dest.join(n);
                if fs::symlink_metadata(&to).is_ok_and(|m| m.is_dir()) {
                    return Err(Error::Foreign { path: to });
                }
                fs::rename(self.tmp.join(n), &to).map_err(Error::os("move into place", &to))?;
            }
            for n in old.iter().filter(|n| !names.contains(n.as_str())) {
                let p = self.dest.join(n);
                match fs::symlink_metadata(&p) {
                    Ok(m) if !m.is_dir() => {
                        fs::remove_file(&p).map_err(Error::os("remove the old result", &p))?
                    }
                    _ => {}
                }
            }
            self.put_marker(&self.dest, &names)?;
            let _ = fs::remove_dir(&self.tmp);
        }
        reg.untrack(&self.tmp);
        reg.writers -= 1;
        reg.committed = Some(self.dest.clone());
        self.active = false;
        drop(reg);
        self.lock = None;
        Ok(())
    }
}

impl Drop for ResultWriter {
    fn drop(&mut self) {
        let mut reg = registry();
        if self.active {
            remove_path(&self.tmp);
            reg.untrack(&self.tmp);
            reg.writers -= 1;
            self.active = false;
        }
        drop(reg);
        self.lock = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_names_are_checked() {
        assert!(check_file_name("nb-response.csv").is_ok());
        assert!(check_file_name("a/b.svg").is_err());
        assert!(check_file_name("..").is_err());
        assert!(check_file_name("a\0b").is_err());
        assert!(check_file_name(&"x".repeat(201)).is_err());
        assert!(check_file_name(&"x".repeat(200)).is_ok());
        assert!(check_file_name(MARKER).is_err());
    }
}
