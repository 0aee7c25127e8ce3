//! Library errors as the Python exception classes of `rotorvib/errors.py`.
//!
//! The classes live in Python (so that each can also derive from the built-in class a caller
//! expects: `ScenarioError(RotorvibError, ValueError)`, `ResultFolderError(RotorvibError,
//! OSError)`); this module builds an instance with the library's message and the fields that
//! say where the problem is (file, line, column; matrix, row, column; path).

use pyo3::IntoPyObjectExt;
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError};
use pyo3::prelude::*;
use rotorvib_assembly::ScenarioError;
use rotorvib_ss::SsError;
use std::path::Path;

/// An exception of class `class` (a name in `rotorvib.errors`) with `message`, and then the
/// attributes `attrs` set on it. Falls back to `RuntimeError` if the module cannot be imported
/// (a broken installation), so that the message is never lost.
pub(crate) fn make(class: &str, message: &str, attrs: Vec<(&str, Py<PyAny>)>) -> PyErr {
    Python::attach(|py| {
        let built = (|| -> PyResult<Bound<'_, PyAny>> {
            let cls = py.import("rotorvib.errors")?.getattr(class)?;
            let exc = cls.call1((message,))?;
            for (k, v) in attrs {
                exc.setattr(k, v)?;
            }
            Ok(exc)
        })();
        match built {
            Ok(exc) => PyErr::from_value(exc),
            Err(e) => PyRuntimeError::new_err(format!(
                "{message} (and rotorvib.errors.{class} could not be raised: {e})"
            )),
        }
    })
}

fn obj<'py, T: IntoPyObjectExt<'py>>(py: Python<'py>, v: T) -> Py<PyAny> {
    v.into_py_any(py).unwrap_or_else(|_| py.None())
}

/// A scenario that does not parse or validate: `ScenarioError` with `file`, `line` and `col` of
/// the first problem and `problems`, a list of `(file, line, col, message)` for every one
/// (`line` and `col` None where the problem has no place).
pub(crate) fn scenario(e: &ScenarioError) -> PyErr {
    Python::attach(|py| {
        let problems: Vec<(String, Option<usize>, Option<usize>, String)> = match e {
            ScenarioError::Syntax {
                file,
                line,
                col,
                message,
            } => vec![(
                file.display().to_string(),
                Some(*line),
                Some(*col),
                message.clone(),
            )],
            ScenarioError::Invalid { file, items } => items
                .iter()
                .map(|d| {
                    (
                        file.display().to_string(),
                        d.place.map(|p| p.line),
                        d.place.map(|p| p.col),
                        d.message.clone(),
                    )
                })
                .collect(),
        };
        let first = problems.first().cloned();
        let file = match e {
            ScenarioError::Syntax { file, .. } | ScenarioError::Invalid { file, .. } => {
                file.display().to_string()
            }
        };
        make(
            "ScenarioError",
            e.to_string().trim_end(),
            vec![
                ("file", obj(py, file)),
                ("line", obj(py, first.as_ref().and_then(|p| p.1))),
                ("col", obj(py, first.as_ref().and_then(|p| p.2))),
                ("problems", obj(py, problems)),
            ],
        )
    })
}

/// A file that cannot be read before parsing (missing, not UTF-8): `ScenarioError` naming it.
pub(crate) fn unreadable(path: &Path, reason: &str) -> PyErr {
    Python::attach(|py| {
        let file = path.display().to_string();
        make(
            "ScenarioError",
            &format!("{file}: {reason}"),
            vec![
                ("file", obj(py, file.clone())),
                ("line", py.None()),
                ("col", py.None()),
                (
                    "problems",
                    obj(py, vec![(file, None::<usize>, None::<usize>, reason)]),
                ),
            ],
        )
    })
}

/// A state-space error: `StateSpaceError`, with `matrix`, `row` and `col` (1-based) for a
/// non-finite entry and `matrix` for a wrong shape; `FrequencyError` for a frequency on a pole
/// or not finite (with `omega_rad_s`), and for an ill-posed loop.
pub(crate) fn ss(e: &SsError) -> PyErr {
    Python::attach(|py| {
        let msg = e.to_string();
        match e {
            SsError::NonFinite { name, row, col, .. } => make(
                "StateSpaceError",
                &msg,
                vec![
                    ("matrix", obj(py, *name)),
                    ("row", obj(py, *row)),
                    ("col", obj(py, *col)),
                ],
            ),
            SsError::Dimension { name, .. } => {
                make("StateSpaceError", &msg, vec![("matrix", obj(py, *name))])
            }
            SsError::PoleOnAxis { omega_rad_s, .. }
            | SsError::BadFrequency { omega_rad_s }
            | SsError::IllPosedLoop { omega_rad_s, .. } => make(
                "FrequencyError",
                &msg,
                vec![("omega_rad_s", obj(py, *omega_rad_s))],
            ),
            _ => make("StateSpaceError", &msg, Vec::new()),
        }
    })
}

/// A failure of the result-folder writer: `KeyboardInterrupt` for a cancellation, else
/// `ResultFolderError` (an `OSError`) with the message naming the path.
pub(crate) fn results(e: &rotorvib_results::Error) -> PyErr {
    match e {
        rotorvib_results::Error::Cancelled => {
            PyKeyboardInterrupt::new_err("cancelled; no output written")
        }
        e => make("ResultFolderError", &e.to_string(), Vec::new()),
    }
}

/// `class` with a plain message.
pub(crate) fn plain(class: &str, message: impl AsRef<str>) -> PyErr {
    make(class, message.as_ref(), Vec::new())
}
