//! Scenarios from Python: `load_scenario`, `check` and the local `run`, which writes the same
//! result folder as `rotorvib run` through `rotorvib-results`.
//!
//! A run computes on a thread of its own while the calling thread, holding the GIL only for an
//! instant every 20 ms, watches for Python signals and calls the caller's `progress` callback.
//! Ctrl-C while the analyses compute cancels the run through `rotorvib_assembly::cancel`: the
//! analysis in flight stops at its next check (between a tuning's evaluations, a sweep's
//! frequencies, a study's samples), its results are dropped and nothing is written; Ctrl-C while
//! the folder is written cancels the writer, which removes its temporary folder and leaves the
//! previous results as they were. Either way the run's thread is waited for, then the caller
//! gets `KeyboardInterrupt`; the process never exits.

use crate::errors;
use crate::statespace::PyStateSpace;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rotorvib_assembly::Model;
use rotorvib_assembly::run::{Progress, RunOutput};
use rotorvib_io::CsvCell;
use rotorvib_results::{ResultWriter, WriteOptions, write_run};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, mpsc};
use std::time::Duration;

/// Reads and validates a scenario file.
pub(crate) fn load_model(path: &Path) -> PyResult<Model> {
    let text =
        rotorvib_io::read_text(path).map_err(|e| errors::unreadable(path, &e.to_string()))?;
    rotorvib_assembly::load_scenario(path, &text).map_err(|e| errors::scenario(&e))
}

/// A validated scenario (`rotorvib.load_scenario(path)`): its plant, load cases, sensors,
/// devices and analyses, read-only.
#[pyclass(name = "Scenario", module = "rotorvib", frozen)]
#[derive(Debug, Clone)]
pub struct PyScenario {
    pub(crate) model: Arc<Model>,
}

#[pymethods]
impl PyScenario {
    /// The scenario name (it names the default result folder results/NAME).
    #[getter]
    fn name(&self) -> &str {
        &self.model.name
    }
    /// The scenario file.
    #[getter]
    fn file(&self) -> PathBuf {
        self.model.file.clone()
    }
    /// The rotor: {"blades", "omega_rad_s", "nb_per_rev_hz"}.
    #[getter]
    fn rotor<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("blades", self.model.rotor.blades)?;
        d.set_item("omega_rad_s", self.model.rotor.omega_rad_s)?;
        d.set_item("nb_per_rev_hz", self.model.rotor.nb_per_rev_hz())?;
        Ok(d)
    }
    /// The nominal plant, with the scenario's channel names and quantities.
    #[getter]
    fn plant(&self) -> PyStateSpace {
        PyStateSpace::wrap(self.model.plant.clone())
    }
    /// The load cases: [{"name", "omega_rad_s", "forces": {input channel: peak phasor, N or
    /// N·m}}].
    #[getter]
    fn load_cases<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for lc in &self.model.load_cases {
            let d = PyDict::new(py);
            d.set_item("name", &lc.name)?;
            d.set_item("omega_rad_s", lc.omega_rad_s)?;
            let f = PyDict::new(py);
            for (i, v) in &lc.forces {
                f.set_item(&self.model.plant.inputs()[*i].name, *v)?;
            }
            d.set_item("forces", f)?;
            list.append(d)?;
        }
        Ok(list)
    }
    /// The performance sensors: [{"channel", "axis", "weight"}] (J = Σ weight·|z|²).
    #[getter]
    fn sensors<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for s in &self.model.sensors {
            let d = PyDict::new(py);
            d.set_item("channel", &s.name)?;
            d.set_item("axis", &s.axis)?;
            d.set_item("weight", s.weight)?;
            list.append(d)?;
        }
        Ok(list)
    }
    /// The devices: [{"name", "preset", "role", "added_mass_kg", "params": {name: SI value}}].
    #[getter]
    fn devices<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for dev in &self.model.devices {
            let d = PyDict::new(py);
            d.set_item("name", &dev.recipe.name)?;
            d.set_item("preset", &dev.recipe.preset)?;
            d.set_item(
                "role",
                match dev.role {
                    rotorvib_devices::Role::Treatment => "treatment",
                    rotorvib_devices::Role::Fixture => "fixture",
                },
            )?;
            d.set_item("added_mass_kg", dev.added_mass_kg)?;
            let p = PyDict::new(py);
            for (k, v) in &dev.recipe.params {
                p.set_item(k, *v)?;
            }
            d.set_item("params", p)?;
            list.append(d)?;
        }
        Ok(list)
    }
    /// The device sets: {set name: [device names]}.
    #[getter]
    fn device_sets<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for s in &self.model.device_sets {
            let names: Vec<&str> = s
                .members
                .iter()
                .map(|&i| self.model.devices[i].recipe.name.as_str())
                .collect();
            d.set_item(&s.name, names)?;
        }
        Ok(d)
    }
    /// The analyses in file order: [(name, kind)].
    #[getter]
    fn analyses(&self) -> Vec<(String, &'static str)> {
        self.model
            .analyses
            .iter()
            .map(|a| (a.name.clone(), a.kind.name()))
            .collect()
    }
    /// Warnings of the scenario's checks (also reported by every run).
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.model.warnings.clone()
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario('{}': {} states, {} load cases, {} sensors, {} devices, {} analyses)",
            self.model.name,
            self.model.plant.n_states(),
            self.model.load_cases.len(),
            self.model.sensors.len(),
            self.model.devices.len(),
            self.model.analyses.len()
        )
    }
}

/// load_scenario(path) -> Scenario
///
/// Parses and validates a TOML scenario (the data files it names are read relative to it).
/// Raises ScenarioError with the file, line and column of every problem.
#[pyfunction]
pub fn load_scenario(py: Python<'_>, path: PathBuf) -> PyResult<PyScenario> {
    let model = py.detach(|| load_model(&path))?;
    Ok(PyScenario {
        model: Arc::new(model),
    })
}

/// Where a run is: computing (stopped on Ctrl-C) or writing (cancelled on Ctrl-C).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    Computing,
    Writing,
}

/// What the computing thread and the watching caller share.
#[derive(Debug)]
struct Job {
    abandoned: Arc<AtomicBool>,
    phase: Mutex<Phase>,
}

/// The folder and its options, checked before anything is computed.
pub(crate) struct Destination {
    pub(crate) dest: PathBuf,
    pub(crate) opts: WriteOptions,
}

impl Destination {
    /// `out`, or results/NAME; refused before computing when the writer would refuse it.
    pub(crate) fn new(
        model: &Model,
        scenario: &Path,
        out: Option<PathBuf>,
        force: bool,
    ) -> PyResult<Self> {
        let dest = out.unwrap_or_else(|| Path::new("results").join(&model.name));
        let opts = WriteOptions {
            force,
            inputs: vec![scenario.to_path_buf()],
            title: format!(
                "rotorvib {} results of scenario '{}'",
                env!("CARGO_PKG_VERSION"),
                model.name
            ),
        };
        ResultWriter::precheck(&dest, &opts).map_err(|e| errors::results(&e))?;
        Ok(Destination { dest, opts })
    }
}

/// The failure of a run's thread, turned into an exception on the caller's side.
pub(crate) enum Failure {
    Run(String),
    Py(PyErr),
    Write(rotorvib_results::Error),
    Abandoned,
}

fn failure_to_py(f: Failure) -> PyErr {
    match f {
        Failure::Run(msg) => errors::plain("RunError", msg),
        Failure::Py(e) => e,
        Failure::Write(e) => errors::results(&e),
        Failure::Abandoned => errors::results(&rotorvib_results::Error::Cancelled),
    }
}

/// One event for the caller's `progress` callback; the run's thread waits until `_ack` is
/// dropped (with the event), that is until the callback has returned.
struct Event {
    stage: &'static str,
    name: String,
    index: usize,
    count: usize,
    _ack: mpsc::Sender<()>,
}

/// The run's side of the `progress` callback: without one, reporting costs nothing.
pub(crate) struct Reporter {
    tx: Option<mpsc::Sender<Event>>,
}

impl Reporter {
    /// Hands an event to the caller and waits until its callback returned (or the caller
    /// stopped watching).
    fn send(&self, stage: &'static str, name: &str, index: usize, count: usize) {
        let Some(tx) = &self.tx else { return };
        let (ack, done) = mpsc::channel();
        let event = Event {
            stage,
            name: name.to_string(),
            index,
            count,
            _ack: ack,
        };
        if tx.send(event).is_ok() {
            // Err once the event is dropped: the callback returned or the run was stopped.
            let _ = done.recv();
        }
    }

    /// The start of each analysis, for `run_with_studies`'s progress observer.
    pub(crate) fn progress(&self, p: Progress<'_>) {
        if let Progress::Analysis {
            index, count, name, ..
        } = p
        {
            self.send("analysis", name, index, count);
        }
    }
}

/// Writes `output` into `dest` (atomic folder, manifest marker, lock); `reporter` hears of it
/// once the temporary folder exists.
fn write_folder(
    dest: &Destination,
    output: &RunOutput,
    reporter: &Reporter,
) -> Result<(), Failure> {
    let mut writer =
        ResultWriter::begin(&dest.dest, dest.opts.clone(), &|| {}).map_err(Failure::Write)?;
    reporter.send("writing", &dest.dest.to_string_lossy(), 0, 1);
    write_run(&mut writer, output).map_err(Failure::Write)?;
    writer.commit().map_err(Failure::Write)
}

/// Runs `compute` then writes its output on a thread of its own, watching for Python signals
/// on the caller's thread (see the module docs) and calling `progress(stage, name, index,
/// count)` there: ("analysis", its name, its index, the number of analyses) as each analysis
/// starts, ("writing", the folder, 0, 1) once the temporary folder exists; the run waits for
/// each call. An exception of `progress` stops the run as Ctrl-C does and is raised.
///
/// `compute` is given the flag that turns true when the caller stopped the run (a study whose
/// rows come from elsewhere polls it) and the reporter of its analyses' starts. A stopped run
/// is also cancelled through [`rotorvib_assembly::cancel`], and waited for: the analysis in
/// flight returns at its next check, so nothing of the run computes after the exception.
pub(crate) fn run_watched<F>(
    py: Python<'_>,
    dest: Destination,
    progress: Option<Py<PyAny>>,
    compute: F,
) -> PyResult<RunOutput>
where
    F: FnOnce(Arc<AtomicBool>, &Reporter) -> Result<RunOutput, Failure> + Send + 'static,
{
    let job = Arc::new(Job {
        abandoned: Arc::new(AtomicBool::new(false)),
        phase: Mutex::new(Phase::Computing),
    });
    let (tx, rx) = match &progress {
        Some(_) => {
            let (tx, rx) = mpsc::channel();
            // In a mutex: the receiver is waited on with the GIL released (`detach` needs Sync).
            (Some(tx), Some(Mutex::new(rx)))
        }
        None => (None, None),
    };
    let reporter = Reporter { tx };
    let worker_job = Arc::clone(&job);
    let handle = std::thread::Builder::new()
        .name("rotorvib-run".into())
        .spawn(move || -> Result<RunOutput, Failure> {
            let output = compute(Arc::clone(&worker_job.abandoned), &reporter)?;
            {
                let mut phase = worker_job.phase.lock().unwrap_or_else(|e| e.into_inner());
                if worker_job.abandoned.load(Ordering::SeqCst) {
                    return Err(Failure::Abandoned);
                }
                *phase = Phase::Writing;
            }
            write_folder(&dest, &output, &reporter)?;
            Ok(output)
        })
        .map_err(|e| errors::plain("RunError", format!("cannot start the run's thread: {e}")))?;
    let tick = Duration::from_millis(20);
    loop {
        if handle.is_finished() {
            break;
        }
        let event = match &rx {
            Some(rx) => py.detach(|| {
                rx.lock()
                    .unwrap_or_else(|e| e.into_inner())
                    .recv_timeout(tick)
                    .ok()
            }),
            None => {
                py.detach(|| std::thread::sleep(tick));
                None
            }
        };
        let mut raised = None;
        if let (Some(ev), Some(cb)) = (&event, &progress)
            && let Err(e) = cb.call1(py, (ev.stage, ev.name.as_str(), ev.index, ev.count))
        {
            raised = Some(e);
        }
        let raised = match raised {
            Some(e) => Some(e),
            None => py.check_signals().err(),
        };
        let Some(interrupt) = raised else {
            // Dropping the event lets the run go on.
            drop(event);
            continue;
        };
        {
            let phase = job.phase.lock().unwrap_or_else(|e| e.into_inner());
            if *phase == Phase::Computing {
                // The run's thread sees `abandoned` before it could start writing, and its
                // analysis stops at the next check of the cancellation request.
                job.abandoned.store(true, Ordering::SeqCst);
                rotorvib_assembly::cancel::request();
            } else {
                // Writing: the writer sees the request at its next file and removes its
                // temporary folder.
                drop(rotorvib_results::request_cancel());
            }
        }
        // Release the run's thread from any event it waits on, wait for it to return, then
        // clear the request for the next run.
        drop(event);
        drop(rx);
        let _ = py.detach(|| handle.join());
        rotorvib_results::reset_cancel();
        return Err(interrupt);
    }
    match handle.join() {
        Ok(Ok(output)) => Ok(output),
        Ok(Err(f)) => Err(failure_to_py(f)),
        Err(_) => Err(errors::plain(
            "RunError",
            "the run's thread panicked; nothing was written",
        )),
    }
}

/// The rayon pool of a run: `threads` workers (default: all cores).
pub(crate) fn pool(threads: Option<usize>) -> Result<rayon::ThreadPool, Failure> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(t) = threads {
        b = b.num_threads(t);
    }
    b.build()
        .map_err(|e| Failure::Run(format!("cannot start the thread pool: {e}")))
}

/// Checks a thread count from Python.
pub(crate) fn check_threads(threads: Option<usize>) -> PyResult<()> {
    match threads {
        Some(0) => Err(errors::plain(
            "RunError",
            "threads must be at least 1 (None: all cores)",
        )),
        Some(t) if t > 1024 => Err(errors::plain(
            "RunError",
            format!("threads = {t}: at most 1024"),
        )),
        _ => Ok(()),
    }
}

/// One table for Python: its file name, its header and one column object per header entry.
pub(crate) type PyTable = (String, Vec<String>, Vec<Py<PyAny>>);

/// The summary as JSON text, the tables and the folder, for the Python layer.
pub(crate) type RunResult = (String, Vec<PyTable>, PathBuf);

/// The tables as (file name, header, columns): a column of integers becomes an int64 array, one
/// of numbers (reals, or reals and integers) a float64 array, any other a list of str (None for
/// an empty cell).
pub(crate) fn tables_to_py(py: Python<'_>, output: &RunOutput) -> PyResult<Vec<PyTable>> {
    let mut out = Vec::new();
    for (name, table) in &output.tables {
        let mut cols = Vec::new();
        for j in 0..table.header.len() {
            let cells: Vec<&CsvCell> = table.rows.iter().filter_map(|r| r.get(j)).collect();
            let ints = cells.iter().all(|c| matches!(c, CsvCell::Int(_)));
            let numeric = cells
                .iter()
                .all(|c| matches!(c, CsvCell::Real(_) | CsvCell::Int(_)));
            let col: Py<PyAny> = if ints && !cells.is_empty() {
                let v: Vec<i64> = cells
                    .iter()
                    .map(|c| match c {
                        CsvCell::Int(i) => *i,
                        _ => 0,
                    })
                    .collect();
                numpy::PyArray1::from_vec(py, v).into_any().unbind()
            } else if numeric {
                let v: Vec<f64> = cells
                    .iter()
                    .map(|c| match c {
                        CsvCell::Real(x) => *x,
                        CsvCell::Int(i) => *i as f64,
                        CsvCell::Text(_) => f64::NAN,
                    })
                    .collect();
                numpy::PyArray1::from_vec(py, v).into_any().unbind()
            } else {
                let v: Vec<Option<String>> = cells
                    .iter()
                    .map(|c| match c {
                        CsvCell::Text(s) if s.is_empty() => None,
                        CsvCell::Text(s) => Some(s.clone()),
                        CsvCell::Real(x) => Some(x.to_string()),
                        CsvCell::Int(i) => Some(i.to_string()),
                    })
                    .collect();
                PyList::new(py, v)?.into_any().unbind()
            };
            cols.push(col);
        }
        out.push((name.clone(), table.header.clone(), cols));
    }
    Ok(out)
}

/// check(path) -> dict
///
/// Loads and validates a scenario as `rotorvib check` does and returns what it found:
/// {"name", "states", "inputs", "outputs", "load_cases", "sensors", "devices", "analyses",
/// "nb_per_rev_hz", "warnings"}. Raises ScenarioError with every problem's place.
#[pyfunction]
pub fn check(py: Python<'_>, path: PathBuf) -> PyResult<Bound<'_, PyDict>> {
    let model = py.detach(|| load_model(&path))?;
    let d = PyDict::new(py);
    d.set_item("name", &model.name)?;
    d.set_item("states", model.plant.n_states())?;
    d.set_item("inputs", model.plant.n_inputs())?;
    d.set_item("outputs", model.plant.n_outputs())?;
    d.set_item("load_cases", model.load_cases.len())?;
    d.set_item("sensors", model.sensors.len())?;
    d.set_item("devices", model.devices.len())?;
    d.set_item("analyses", model.analyses.len())?;
    d.set_item("nb_per_rev_hz", model.rotor.nb_per_rev_hz())?;
    d.set_item("warnings", model.warnings.clone())?;
    Ok(d)
}
