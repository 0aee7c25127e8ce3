//! `rotorvib run`, `rotorvib check` and `rotorvib list`: TOML scenarios.
//!
//! The results are written by the result writer of `rotorvib-results` (atomic folder, manifest
//! marker, lock); this module loads the scenario, checks the destination before computing,
//! computes, and prints.

use crate::output;
use crate::report::{counted, report_lines};
use anyhow::{Context, Result, anyhow};
use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rotorvib_assembly::run::{Progress, run_with_progress};
use rotorvib_assembly::{ANALYSIS_KINDS, Model, RunOptions, load_scenario};
use rotorvib_results::{ResultWriter, WriteOptions, write_run};
use rotorvib_ss::Parallelism;
use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// The default scenario, built into the binary so that `rotorvib run` works from any folder.
const DEFAULT_SCENARIO: &str = include_str!("../../scenarios/generic-5-blade.toml");
/// The structure the default scenario names (`generic-5-blade/airframe.toml`).
const DEFAULT_AIRFRAME: &str = include_str!("../../scenarios/generic-5-blade/airframe.toml");

/// Arguments of `rotorvib run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The scenario file (default: the built-in generic 5-blade helicopter,
    /// scenarios/generic-5-blade.toml).
    scenario: Option<PathBuf>,
    /// Result folder (default: the folder results/NAME/, NAME being the scenario name).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Worker threads (default: all cores; at most 1024); results do not depend on it.
    #[arg(long, value_name = "N")]
    threads: Option<usize>,
    /// Write into DIR even if it is not a rotorvib result folder (files of the outputs' names
    /// are replaced, other files kept).
    #[arg(long)]
    force: bool,
    /// Compute slice K of N of the samples of every study analysis and write a shard folder
    /// (the other analyses run in shard 1 only); `rotorvib merge` combines the N shards.
    #[arg(long, value_name = "K/N")]
    shard: Option<crate::shard::Shard>,
}

/// Arguments of `rotorvib check`.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// The scenario file (default: the built-in generic 5-blade helicopter).
    scenario: Option<PathBuf>,
}

fn load(path: &Path) -> Result<Model> {
    let text = rotorvib_io::read_text(path)?;
    Ok(load_scenario(path, &text)?)
}

/// The scenario named by the arguments, or the built-in one; with its label and input files.
fn load_arg(path: Option<&Path>) -> Result<(Model, String, Vec<PathBuf>)> {
    match path {
        Some(p) => {
            let model = load(p)?;
            // The scenario and every data file it reads: none may lie in the result folder.
            let inputs = std::iter::once(p.to_path_buf())
                .chain(model.data_files.iter().cloned())
                .collect();
            Ok((model, p.display().to_string(), inputs))
        }
        None => {
            // Loaded from a private temporary copy: every file is read by the loader.
            let dir = tempfile::tempdir().context("cannot create a temporary folder")?;
            let scenario = dir.path().join("generic-5-blade.toml");
            std::fs::create_dir(dir.path().join("generic-5-blade"))
                .and_then(|()| std::fs::write(&scenario, DEFAULT_SCENARIO))
                .and_then(|()| {
                    std::fs::write(
                        dir.path().join("generic-5-blade/airframe.toml"),
                        DEFAULT_AIRFRAME,
                    )
                })
                .context("cannot write the built-in scenario to a temporary folder")?;
            let model = load(&scenario)?;
            Ok((model, "built-in generic-5-blade.toml".into(), Vec::new()))
        }
    }
}

/// `rotorvib check`.
pub fn check(args: &CheckArgs) -> Result<()> {
    let (model, label, _) = load_arg(args.scenario.as_deref())?;
    output::print(&format!(
        "{label}: ok — plant {}, {}, {}; {}, {}, {}; N_b/rev = {:.3} Hz\n",
        counted(model.plant.n_states(), "state", "states"),
        counted(model.plant.n_inputs(), "input", "inputs"),
        counted(model.plant.n_outputs(), "output", "outputs"),
        counted(model.load_cases.len(), "load case", "load cases"),
        counted(model.sensors.len(), "sensor", "sensors"),
        counted(model.analyses.len(), "analysis", "analyses"),
        model.rotor.nb_per_rev_hz()
    ))
}

/// `rotorvib list`.
pub fn list() -> Result<()> {
    let mut s = String::from("device presets:\n");
    for p in rotorvib_assembly::devices::presets() {
        let params: Vec<String> = p
            .parameters
            .iter()
            .map(|q| {
                let given = match q.presence {
                    rotorvib_assembly::devices::Presence::Required => "required".to_string(),
                    rotorvib_assembly::devices::Presence::Default(v) => format!("default {v}"),
                    rotorvib_assembly::devices::Presence::EitherOr(other) => format!("or {other}"),
                };
                format!("{} [{}, {given}]", q.name, q.unit)
            })
            .collect();
        let terminals = if p.terminals.is_empty() {
            "given by the scenario".to_string()
        } else {
            p.terminals.join(", ")
        };
        let _ = writeln!(
            s,
            "  {:<16} {} ({}); terminals [{terminals}]; {}",
            p.name,
            p.summary,
            p.role.name(),
            if params.is_empty() {
                "no parameters".to_string()
            } else {
                params.join(", ")
            }
        );
    }
    s.push_str("\nanalyses:\n");
    for k in ANALYSIS_KINDS {
        let _ = writeln!(s, "  {:<10} {}", k.name, k.help);
    }
    output::print(&s)
}

/// The writer's refusals that `--force` lifts, with that hint.
pub(crate) fn force_hint(e: rotorvib_results::Error) -> anyhow::Error {
    match e {
        rotorvib_results::Error::NotResultFolder { .. }
        | rotorvib_results::Error::Foreign { .. } => {
            anyhow!("{e} (use --force to write into it anyway; files of other names are kept)")
        }
        e => e.into(),
    }
}

/// `rotorvib run`.
pub fn run(args: &RunArgs) -> Result<()> {
    let t0 = Instant::now();
    let threads = output::threads(args.threads)?;
    let (model, label, inputs) = load_arg(args.scenario.as_deref())?;
    let dest = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new("results").join(&model.name));
    let wopts = WriteOptions {
        force: args.force,
        inputs,
        title: format!(
            "rotorvib {} results of scenario '{}'",
            env!("CARGO_PKG_VERSION"),
            model.name
        ),
    };
    if let Some(shard) = args.shard {
        let text = match &args.scenario {
            Some(p) => rotorvib_io::read_text(p)?,
            None => DEFAULT_SCENARIO.to_string(),
        };
        let s = crate::shard::run_shard(&model, &text, shard, threads, &dest, wopts)
            .map_err(|e| anyhow!("{label}: {}", output::message(&e)))?;
        return output::print(&s);
    }
    // Refused before anything is computed (and checked again under the lock).
    ResultWriter::precheck(&dest, &wopts).map_err(force_hint)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start the thread pool")?;
    let opts = RunOptions {
        parallelism: if threads == 1 {
            Parallelism::Sequential
        } else {
            Parallelism::Rayon
        },
    };
    let bar = RunProgress::new(t0);
    let output = pool
        .install(|| run_with_progress(&model, &opts, &|p| bar.report(p)))
        .map_err(|e| anyhow!("{label}: {e}"));
    bar.finish();
    let output = output?;

    let mut writer = ResultWriter::begin(&dest, wopts, &|| {
        eprintln!(
            "waiting: another rotorvib run is writing {}",
            dest.display()
        )
    })
    .map_err(force_hint)?;
    let written = write_run(&mut writer, &output)?;
    writer.commit().map_err(force_hint)?;

    let mut s = format!(
        "scenario '{}': N_b/rev = {:.3} Hz ({} blades, {:.3} rad/s); plant {} states\n",
        model.name,
        model.rotor.nb_per_rev_hz(),
        model.rotor.blades,
        model.rotor.omega_rad_s,
        model.plant.n_states()
    );
    let _ = writeln!(
        s,
        "wrote {} ({}, {}, {}) in {:.2} s",
        dest.display(),
        counted(written.tables, "table", "tables"),
        counted(written.plots.len(), "plot", "plots"),
        counted(written.uff_files, "UFF file", "UFF files"),
        t0.elapsed().as_secs_f64()
    );
    // The summary table last, so that a terminal ends with it.
    for l in report_lines(&output.report) {
        let _ = writeln!(s, "  {l}");
    }
    output::print(&s)
}

/// A progress bar on stderr, shown only when stderr is a terminal and the run has lasted more
/// than a second (tests and CI, whose stderr is a pipe, never see escape codes).
struct RunProgress {
    bar: ProgressBar,
    start: Instant,
    terminal: bool,
    shown: AtomicBool,
}

impl RunProgress {
    fn new(start: Instant) -> Self {
        let bar = ProgressBar::with_draw_target(Some(1), ProgressDrawTarget::hidden());
        if let Ok(style) =
            ProgressStyle::with_template("{msg:30} [{bar:30}] {pos}/{len} {elapsed_precise}")
        {
            bar.set_style(style.progress_chars("=> "));
        }
        Self {
            bar,
            start,
            terminal: std::io::stderr().is_terminal(),
            shown: AtomicBool::new(false),
        }
    }

    fn report(&self, p: Progress<'_>) {
        match p {
            Progress::Analysis {
                index,
                count,
                name,
                steps,
            } => {
                self.bar.set_length(steps);
                self.bar.set_position(0);
                self.bar
                    .set_message(format!("[{}/{count}] {name}", index + 1));
            }
            Progress::Step { n } => self.bar.inc(n),
        }
        if self.terminal
            && self.start.elapsed() > Duration::from_secs(1)
            && !self.shown.swap(true, Ordering::Relaxed)
        {
            self.bar.set_draw_target(ProgressDrawTarget::stderr());
            self.bar.enable_steady_tick(Duration::from_millis(200));
        }
    }

    fn finish(&self) {
        self.bar.finish_and_clear();
    }
}
