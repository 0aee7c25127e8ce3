//! The result-folder writer of rotorvib, shared by the `rotorvib` binary and the language
//! bindings built on the library.
//!
//! A run's results (`summary.json`, one CSV table per analysis, SVG plots, UFF files) are written
//! so that the user's files are never lost and a reader never sees half a result:
//!
//! - **Atomic folder.** [`ResultWriter`] writes every file into a temporary folder
//!   `.NAME.rotorvib-tmp-<pid>` beside the destination `NAME`, and [`ResultWriter::commit`] puts
//!   them in place: a new folder is one rename; an existing result folder gets each new file by
//!   a rename over the old one, then loses the files of the previous run that the new run did
//!   not write. A failed, cancelled or dropped writer removes its temporary folder.
//! - **Manifest marker.** The file `.rotorvib-results` marks a result folder and lists the
//!   files the program wrote there. Only the files it lists are ever replaced or removed; any
//!   other file in the folder is left alone, and a new output whose name is taken by such a file
//!   is refused. A folder without the marker is never written into, unless it is empty or
//!   [`WriteOptions::force`] is set (then files of the same names are replaced, others kept).
//! - **Inputs.** An input of the run (the scenario, a matrix file it names) inside the
//!   destination is refused: a later run would replace what the user keeps there.
//! - **Lock.** An advisory lock on the file `.NAME.rotorvib-lock` beside the destination
//!   ([`std::fs::File::lock`]) is held from [`ResultWriter::begin`] to the end of the commit:
//!   concurrent runs into one folder wait for each other and each leaves a complete result; the
//!   last one to commit is what the folder holds.
//! - **Stale temporaries.** Temporary folders and files of processes that no longer run (the
//!   pid in their name names no live process; a `kill -9`) are removed by the next writer of
//!   the same destination.
//! - **Cancellation.** [`request_cancel`] (called from a signal handler, or by a binding when
//!   its user interrupts) makes a writer return [`Error::Cancelled`] at its next file, after
//!   which it removes its temporary folder; the library never exits the process. For callers
//!   that cannot wait for that (a computation that cannot be interrupted), [`request_cancel`]
//!   removes every registered temporary itself and keeps the writers from starting or
//!   committing until the process ends.
//!
//! [`write_run`] writes a whole [`rotorvib_assembly::run::RunOutput`]; [`AtomicFile`] writes
//! one file by a temporary name and a rename (the single-file commands).
#![deny(missing_docs)]

mod atomic;
mod folder;
mod histogram;
mod lock;
mod plots;
mod registry;
mod run;

pub use atomic::AtomicFile;
pub use folder::{MARKER, ResultWriter, WriteOptions, check_file_name, read_manifest};
pub use histogram::{study_histogram, study_plot_title};
pub use plots::{harmonic_chart, sensor_order, sweep_chart, wants_log_scale};
pub use registry::{Cleanup, is_cancelled, request_cancel, reset_cancel};
pub use run::{Written, uff_records, write_run};

use std::path::PathBuf;

/// Every failure of the writer. Each names the path concerned; an operating-system error is
/// said once (it is part of the message and not repeated as a source).
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The caller asked for cancellation ([`request_cancel`]); nothing was written, the previous
    /// results are as they were.
    #[error("cancelled; no output written")]
    Cancelled,
    /// The destination exists and is not a folder.
    #[error("{} exists and is not a folder; not replaced", path.display())]
    NotAFolder {
        /// The destination.
        path: PathBuf,
    },
    /// The destination is a folder of other files without the marker.
    #[error(
        "{} exists, is not empty and is not a rotorvib result folder (no {MARKER}); not touched",
        path.display()
    )]
    NotResultFolder {
        /// The destination.
        path: PathBuf,
    },
    /// An input of the run lies inside the destination.
    #[error(
        "{} is an input of this run and lies inside the output folder {}: write the results elsewhere (--out)",
        input.display(),
        dest.display()
    )]
    InputInside {
        /// The input file.
        input: PathBuf,
        /// The destination.
        dest: PathBuf,
    },
    /// A file of the destination that the program did not write has the name of a new output.
    #[error(
        "{} was not written by rotorvib (it is not in the folder's {MARKER} list); not replaced",
        path.display()
    )]
    Foreign {
        /// The file.
        path: PathBuf,
    },
    /// An output name that cannot be a file name of the result folder.
    #[error("output name `{}`: {reason}", name.escape_debug())]
    BadName {
        /// The name.
        name: String,
        /// What is wrong with it.
        reason: String,
    },
    /// Two outputs of one run with the same file name.
    #[error("two outputs of this run are both named `{name}`; one would replace the other")]
    Duplicate {
        /// The name.
        name: String,
    },
    /// An operating-system error.
    #[error("cannot {what} {}: {error}", path.display())]
    Os {
        /// What was being done (`create`, `write`, `lock`...).
        what: &'static str,
        /// The path.
        path: PathBuf,
        /// The error (not a `source`: its text is in the message).
        error: std::io::Error,
    },
    /// A CSV or UFF writer's error.
    #[error("{0}")]
    Io(rotorvib_io::IoError),
    /// A plot that could not be drawn.
    #[error("cannot draw the plot {name}: {reason}")]
    Plot {
        /// The plot's file name.
        name: String,
        /// Why.
        reason: String,
    },
    /// The summary could not be serialised.
    #[error("cannot serialise the summary: {0}")]
    Json(String),
}

impl Error {
    pub(crate) fn os(
        what: &'static str,
        path: impl Into<PathBuf>,
    ) -> impl FnOnce(std::io::Error) -> Error {
        let path = path.into();
        move |error| Error::Os { what, path, error }
    }
}

/// Result alias of the crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;
