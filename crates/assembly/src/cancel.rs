//! Cancellation of a run in flight: one process-wide request, set by whoever stops the run (the
//! binary's signal handler, the Python package on Ctrl-C) and read by the analyses' loops.
//!
//! The long analyses look at it between evaluations: a tuning between objective evaluations
//! (every remaining evaluation then costs nothing and the search ends at once), a sweep at each
//! frequency, an rpm analysis at each rotor speed, a study at each sample; every analysis checks
//! it before it starts. Once seen, the run returns [`RunError::Cancelled`] naming the analysis
//! it stopped; nothing it computed is returned. The result writer of `rotorvib-results` reads
//! the same request (its `request_cancel` sets it), so one request stops computing and writing
//! alike.
//!
//! The request stays set until [`reset`]: a process that goes on after a cancelled run (a Python
//! session) clears it before the next run.

use crate::run::RunError;
use std::sync::atomic::{AtomicBool, Ordering};

static REQUESTED: AtomicBool = AtomicBool::new(false);

/// Requests that every run in flight stops at its next check.
pub fn request() {
    REQUESTED.store(true, Ordering::SeqCst);
}

/// Whether a cancellation was requested (and not reset since).
pub fn is_requested() -> bool {
    REQUESTED.load(Ordering::SeqCst)
}

/// Clears the request, so that the next run computes.
pub fn reset() {
    REQUESTED.store(false, Ordering::SeqCst);
}

/// `Err(`[`RunError::Cancelled`]`)` naming `analysis` once a cancellation was requested.
pub(crate) fn check(analysis: &str) -> Result<(), RunError> {
    if is_requested() {
        Err(RunError::Cancelled {
            analysis: analysis.to_string(),
        })
    } else {
        Ok(())
    }
}
