//! Studies from Python: the samples of a study computed here in chunks (so that Ctrl-C stops a
//! local study at the next chunk) or elsewhere (a Dask cluster, `rotorvib/_dask.py`), and the
//! workers' side, a prepared [`StudyPlan`] that evaluates ranges of samples into JSON rows.
//!
//! Rows travel as JSON written by serde_json and read back with its `float_roundtrip` parser:
//! every `f64` comes back to its bits, so the table built from rows computed elsewhere is the
//! table of a local run.

use crate::errors;
use crate::scenario::{
    Destination, Failure, Reporter, RunResult, check_threads, load_model, pool, run_watched,
    tables_to_py,
};
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use rotorvib_assembly::run::{RunError, RunOutput, run_with_studies};
use rotorvib_assembly::study::{StudyPlan, StudyRow, StudyRunner, study_plan};
use rotorvib_assembly::{Model, RunOptions};
use rotorvib_ss::Parallelism;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

/// A study prepared once and evaluated chunk by chunk (a Dask worker keeps one per study):
/// `rotorvib._rotorvib.StudyPlan(path, study)`.
#[pyclass(name = "StudyPlan", module = "rotorvib", frozen)]
#[derive(Debug)]
pub struct PyStudyPlan {
    plan: StudyPlan,
}

fn run_error(path: &std::path::Path, e: &RunError) -> PyErr {
    errors::plain("RunError", format!("{}: {e}", path.display()))
}

#[pymethods]
impl PyStudyPlan {
    /// StudyPlan(path, study): loads the scenario and prepares its study `study` (the tune
    /// analyses before it run first, as in a run). Raises ScenarioError or RunError.
    #[new]
    fn new(py: Python<'_>, path: PathBuf, study: &str) -> PyResult<Self> {
        let model = py.detach(|| load_model(&path))?;
        let plan = py
            .detach(|| study_plan(&model, study))
            .map_err(|e| run_error(&path, &e))?;
        Ok(PyStudyPlan { plan })
    }

    /// The study's name.
    #[getter]
    fn name(&self) -> String {
        self.plan.name().to_string()
    }

    /// The number of samples.
    #[getter]
    fn samples(&self) -> usize {
        self.plan.samples()
    }

    /// The drawn quantities (the table's value columns).
    #[getter]
    fn parameter_names(&self) -> Vec<String> {
        self.plan.parameter_names()
    }

    /// rows_json(start, end, threads) -> bytes: the rows of samples start..end, computed on
    /// `threads` threads with the GIL released, as JSON.
    fn rows_json<'py>(
        &self,
        py: Python<'py>,
        start: usize,
        end: usize,
        threads: usize,
    ) -> PyResult<Bound<'py, PyBytes>> {
        let plan = &self.plan;
        let rows = py
            .detach(|| plan.run_samples(start..end, threads))
            .map_err(|e| errors::plain("RunError", e.to_string()))?;
        let json =
            serde_json::to_vec(&rows).map_err(|e| errors::plain("RunError", e.to_string()))?;
        Ok(PyBytes::new(py, &json))
    }
}

/// The flag a study's row source polls: set when the caller abandoned the run (Ctrl-C).
#[pyclass(name = "CancelFlag", module = "rotorvib", frozen)]
#[derive(Debug)]
pub struct PyCancelFlag {
    flag: Arc<AtomicBool>,
}

#[pymethods]
impl PyCancelFlag {
    /// Whether the run was abandoned.
    fn is_set(&self) -> bool {
        self.flag.load(Ordering::SeqCst)
    }
}

/// The samples of a local study: they stop at the next sample once the run is cancelled.
fn local_rows(plan: &StudyPlan) -> Result<Vec<StudyRow>, RunError> {
    plan.run_samples(0..plan.samples(), rayon::current_num_threads().max(1))
}

fn options(threads: Option<usize>) -> RunOptions {
    RunOptions {
        parallelism: if threads == Some(1) {
            Parallelism::Sequential
        } else {
            Parallelism::Rayon
        },
    }
}

/// Every analysis of `model`, the studies' rows from `rows`, on the run's pool.
fn compute(
    model: &Model,
    threads: Option<usize>,
    reporter: &Reporter,
    rows: &(dyn Fn(&StudyPlan) -> Result<Vec<StudyRow>, RunError> + Sync),
) -> Result<RunOutput, Failure> {
    let pool = pool(threads)?;
    pool.install(|| {
        run_with_studies(
            model,
            &options(threads),
            &|p| reporter.progress(p),
            &StudyRunner {
                rows,
                studies_only: false,
            },
        )
    })
    .map_err(|e| Failure::Run(format!("{}: {e}", model.file.display())))
}

/// _run(path, out=None, threads=None, force=False, progress=None) -> (summary JSON, tables,
/// folder)
///
/// Runs every analysis of the scenario and writes the result folder as `rotorvib run` does;
/// `progress(stage, name, index, count)` is called as each analysis starts and when the
/// folder is written (see `run_watched`).
#[pyfunction]
#[pyo3(signature = (path, out=None, threads=None, force=false, progress=None))]
pub fn run_local(
    py: Python<'_>,
    path: PathBuf,
    out: Option<PathBuf>,
    threads: Option<usize>,
    force: bool,
    progress: Option<Py<PyAny>>,
) -> PyResult<RunResult> {
    check_threads(threads)?;
    let model = py.detach(|| load_model(&path))?;
    let dest = Destination::new(&model, &path, out, force)?;
    let folder = dest.dest.clone();
    let output = run_watched(py, dest, progress, move |_, reporter| {
        compute(&model, threads, reporter, &local_rows)
    })?;
    let json = serde_json::to_string(&output.summary)
        .map_err(|e| errors::plain("RunError", e.to_string()))?;
    Ok((json, tables_to_py(py, &output)?, folder))
}

/// run_with_rows(path, out, threads, force, rows, progress=None) -> (summary JSON, tables,
/// folder)
///
/// As `run_local`, with the rows of each study from the Python callable
/// `rows(study_name, samples, cancel_flag) -> list[bytes]` (JSON row lists in index order,
/// together covering every sample once): the Dask client's gathering of its workers' chunks.
/// An exception of `rows` (a worker's VersionMismatchError, KeyboardInterrupt) is raised as
/// it is.
#[pyfunction]
#[pyo3(signature = (path, out, threads, force, rows, progress=None))]
pub fn run_with_rows(
    py: Python<'_>,
    path: PathBuf,
    out: Option<PathBuf>,
    threads: Option<usize>,
    force: bool,
    rows: Py<PyAny>,
    progress: Option<Py<PyAny>>,
) -> PyResult<RunResult> {
    check_threads(threads)?;
    let model = py.detach(|| load_model(&path))?;
    let dest = Destination::new(&model, &path, out, force)?;
    let folder = dest.dest.clone();
    let output = run_watched(py, dest, progress, move |abandoned, reporter| {
        let raised: Mutex<Option<PyErr>> = Mutex::new(None);
        let source = |plan: &StudyPlan| -> Result<Vec<StudyRow>, RunError> {
            let got = Python::attach(|py| -> PyResult<Vec<StudyRow>> {
                let flag = PyCancelFlag {
                    flag: Arc::clone(&abandoned),
                };
                let chunks: Vec<Vec<u8>> = rows
                    .call1(py, (plan.name(), plan.samples(), flag))?
                    .extract(py)?;
                let mut all = Vec::with_capacity(plan.samples());
                for c in chunks {
                    let part: Vec<StudyRow> = serde_json::from_slice(&c).map_err(|e| {
                        errors::plain("RunError", format!("a worker's rows do not read: {e}"))
                    })?;
                    all.extend(part);
                }
                Ok(all)
            });
            got.map_err(|e| {
                let reason = e.to_string();
                *raised.lock().unwrap_or_else(|p| p.into_inner()) = Some(e);
                RunError::Study {
                    analysis: plan.name().to_string(),
                    reason,
                }
            })
        };
        let result = compute(&model, threads, reporter, &source);
        match raised.into_inner().unwrap_or_else(|p| p.into_inner()) {
            Some(e) => Err(Failure::Py(e)),
            None => result,
        }
    })?;
    let json = serde_json::to_string(&output.summary)
        .map_err(|e| errors::plain("RunError", e.to_string()))?;
    Ok((json, tables_to_py(py, &output)?, folder))
}
