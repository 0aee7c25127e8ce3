//! What the binary adds to the result writer of `rotorvib-results`: the signal handler, the
//! exit statuses, standard output that a closed pipe ends quietly, the `--threads` rule and
//! the error message.
//!
//! Every termination signal (SIGINT from Ctrl-C, SIGTERM, SIGHUP; the console control events on
//! Windows) runs [`on_signal`] on the handler's thread: it requests cancellation from the writer.
//! A result writer that is active reports it ([`rotorvib_results::Error::Cancelled`]) at its
//! next file after removing its temporary folder, and `main` exits with status 130; when none
//! is active (the command is still computing, or writes one file), the handler removes the
//! registered temporaries itself and exits with status 130.

use anyhow::{Result, bail};
use std::io::Write;

/// A file written by a temporary name and renamed into place ([`rotorvib_results::AtomicFile`]),
/// with the binary's error type.
#[derive(Debug)]
pub struct AtomicFile(rotorvib_results::AtomicFile);

impl AtomicFile {
    /// Creates the temporary file beside `dest`.
    pub fn create(dest: &std::path::Path) -> Result<Self> {
        Ok(AtomicFile(rotorvib_results::AtomicFile::create(dest)?))
    }

    /// The writer.
    pub fn writer(&mut self) -> &mut std::io::BufWriter<std::fs::File> {
        self.0.writer()
    }

    /// Puts the file in place.
    pub fn commit(self) -> Result<()> {
        Ok(self.0.commit()?)
    }
}

/// Exit status of an interrupted command (128 + SIGINT, as shells report it).
pub const INTERRUPTED_STATUS: i32 = 130;

/// The most worker threads `--threads` may ask for.
pub const MAX_THREADS: usize = 1024;

/// Installs the signal handler (once, at start-up).
pub fn install_signal_handler() -> Result<()> {
    ctrlc::set_handler(on_signal)
        .map_err(|e| anyhow::anyhow!("cannot install the signal handler ({e})"))
}

fn on_signal() {
    let Some(cleanup) = rotorvib_results::request_cancel() else {
        // The active writer reports the cancellation and main exits.
        return;
    };
    match cleanup.committed() {
        Some(dest) => eprintln!(
            "error: interrupted after the new results were put in place in {}",
            dest.display()
        ),
        None => {
            eprintln!("error: interrupted; no output written, earlier results left as they were")
        }
    }
    // The registry stays locked until the process ends: nothing new is created or committed.
    std::process::exit(INTERRUPTED_STATUS);
}

/// Standard output closed by its reader (`rotorvib list | head -1`): the command ends quietly.
#[derive(Debug, thiserror::Error)]
#[error("standard output was closed")]
pub struct ClosedPipe;

/// Writes `text` to standard output (locked, flushed). A closed pipe gives [`ClosedPipe`],
/// which `main` turns into a quiet exit; no write to standard output can panic.
pub fn print(text: &str) -> Result<()> {
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Err(ClosedPipe.into()),
        Err(e) => Err(anyhow::anyhow!("cannot write to standard output: {e}")),
    }
}

/// The worker-thread count of a `--threads` option: all cores by default, else 1 to
/// [`MAX_THREADS`].
pub fn threads(arg: Option<usize>) -> Result<usize> {
    match arg {
        None => Ok(std::thread::available_parallelism().map_or(1, |n| n.get())),
        Some(0) => bail!("--threads must be at least 1"),
        Some(n) if n > MAX_THREADS => bail!(
            "--threads {n}: at most {MAX_THREADS} worker threads (this machine has {} cores)",
            std::thread::available_parallelism().map_or(1, |n| n.get())
        ),
        Some(n) => Ok(n),
    }
}

/// The message of an error and its causes, each said once: a cause whose text the message
/// already holds (an operating-system error quoted by its context) is not repeated.
pub fn message(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if out.contains(&text) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&text);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_os_error_quoted_by_its_context_is_said_once() {
        let os = std::io::Error::from_raw_os_error(21);
        let text = os.to_string();
        let e = anyhow::Error::new(os).context(format!("cannot read x: {text}"));
        assert_eq!(message(&e), format!("cannot read x: {text}"));
        let e = anyhow::anyhow!("inner").context("outer");
        assert_eq!(message(&e), "outer: inner");
    }

    #[test]
    fn thread_counts_are_bounded() {
        assert!(threads(Some(0)).is_err());
        assert!(threads(Some(MAX_THREADS + 1)).is_err());
        assert_eq!(threads(Some(3)).unwrap(), 3);
        assert!(threads(None).unwrap() >= 1);
    }
}
