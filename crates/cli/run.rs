//! `rotorvib run`, `rotorvib check` and `rotorvib list`: TOML scenarios.

#[path = "plots.rs"]
mod plots;

use crate::output;
use anyhow::{Context, Result, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rotorvib_assembly::run::{Progress, SweepData, run_with_progress};
use rotorvib_assembly::{ANALYSIS_KINDS, Model, RunOptions, load_scenario};
use rotorvib_io::{FunctionType, Uff58Axis, Uff58Record, UffDirection};
use rotorvib_ss::{Parallelism, Quantity};
use std::fs;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// The file that marks a folder as rotorvib results; only such folders are replaced.
pub const MARKER: &str = ".rotorvib-results";

/// Arguments of `rotorvib run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The scenario file.
    scenario: PathBuf,
    /// Result folder (default: the folder results/NAME/, NAME being the scenario name).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Worker threads (default: all cores); results do not depend on it.
    #[arg(long, value_name = "N")]
    threads: Option<usize>,
    /// Replace DIR even if it is not a rotorvib result folder.
    #[arg(long)]
    force: bool,
}

/// Arguments of `rotorvib check`.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// The scenario file.
    scenario: PathBuf,
}

fn load(path: &Path) -> Result<Model> {
    let text =
        fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    Ok(load_scenario(path, &text)?)
}

/// `n` with its noun in the singular or the plural: "1 load case", "2 load cases".
fn counted(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

/// `rotorvib check`.
pub fn check(args: &CheckArgs) -> Result<()> {
    let model = load(&args.scenario)?;
    println!(
        "{}: ok — plant {}, {}, {}; {}, {}, {}; N_b/rev = {:.3} Hz",
        args.scenario.display(),
        counted(model.plant.n_states(), "state", "states"),
        counted(model.plant.n_inputs(), "input", "inputs"),
        counted(model.plant.n_outputs(), "output", "outputs"),
        counted(model.load_cases.len(), "load case", "load cases"),
        counted(model.sensors.len(), "sensor", "sensors"),
        counted(model.analyses.len(), "analysis", "analyses"),
        model.rotor.nb_per_rev_hz()
    );
    Ok(())
}

/// `rotorvib list`.
pub fn list() -> Result<()> {
    println!("device presets:");
    for (k, what) in rotorvib_assembly::devices::PRESETS {
        println!("  {k:<16} {what}");
    }
    println!();
    println!("analyses:");
    for k in ANALYSIS_KINDS {
        println!("  {:<10} {}", k.name, k.help);
    }
    Ok(())
}

/// Moves `tmp` into place as `dest`, replacing a previous result folder.
///
/// The two renames (the previous results aside, the new ones into place) run under the lock of
/// the interrupt registry ([`crate::output::PENDING`]), which also records where the previous
/// results are until they are removed: an interrupt at any point leaves either the previous
/// results or the new ones in `dest`, never neither.
fn replace_folder(tmp: &Path, dest: &Path, force: bool) -> Result<()> {
    if dest.exists() {
        if !dest.is_dir() {
            bail!(
                "{} exists and is not a folder; not replaced",
                dest.display()
            );
        }
        if !force && !dest.join(MARKER).is_file() {
            bail!(
                "{} exists and is not a rotorvib result folder (no {MARKER}); not touched (use --force to replace it)",
                dest.display()
            );
        }
        let old = dest.with_file_name(format!(
            ".{}.rotorvib-old-{}",
            dest.file_name()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default(),
            std::process::id()
        ));
        let mut pending = output::pending();
        fs::rename(dest, &old)
            .with_context(|| format!("cannot move the previous {} aside", dest.display()))?;
        pending.set_aside(Some((old.clone(), dest.to_path_buf())));
        if let Err(e) = fs::rename(tmp, dest) {
            // Put the previous results back.
            let _ = fs::rename(&old, dest);
            pending.set_aside(None);
            return Err(e)
                .with_context(|| format!("cannot move the results into {}", dest.display()));
        }
        pending.untrack(tmp);
        drop(pending);
        let removed = fs::remove_dir_all(&old);
        output::pending().set_aside(None);
        removed.with_context(|| format!("cannot remove the previous results {}", old.display()))?;
    } else {
        let mut pending = output::pending();
        fs::rename(tmp, dest)
            .with_context(|| format!("cannot move the results into {}", dest.display()))?;
        pending.untrack(tmp);
    }
    Ok(())
}

/// A temporary folder, registered for the interrupt handler while it exists, and removed on
/// drop unless it was moved away.
struct TempDir(PathBuf);

impl TempDir {
    /// Creates the folder (removing a stale one of the same name) and registers it.
    fn create(path: PathBuf) -> Result<Self> {
        let mut pending = output::pending();
        if path.exists() {
            fs::remove_dir_all(&path).ok();
        }
        fs::create_dir_all(&path).with_context(|| format!("cannot create {}", path.display()))?;
        pending.track(&path);
        Ok(TempDir(path))
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let mut pending = output::pending();
        if self.0.exists() {
            let _ = fs::remove_dir_all(&self.0);
        }
        pending.untrack(&self.0);
    }
}

/// `rotorvib run`.
pub fn run(args: &RunArgs) -> Result<()> {
    let t0 = Instant::now();
    let model = load(&args.scenario)?;
    if args.threads == Some(0) {
        bail!("--threads must be at least 1");
    }
    let dest = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new("results").join(&model.name));
    if dest.exists() && !args.force && !dest.join(MARKER).is_file() {
        bail!(
            "{} exists and is not a rotorvib result folder (no {MARKER}); not touched (use --force to replace it)",
            dest.display()
        );
    }
    let threads = args
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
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
        .map_err(|e| anyhow::anyhow!("{}: {e}", args.scenario.display()));
    bar.finish();
    let output = output?;

    let parent = dest
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    fs::create_dir_all(parent).with_context(|| format!("cannot create {}", parent.display()))?;
    let tmp = TempDir::create(parent.join(format!(
        ".{}.rotorvib-tmp-{}",
        dest.file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
        std::process::id()
    )))?;
    let json =
        serde_json::to_string_pretty(&output.summary).context("cannot serialise the summary")?;
    fs::write(tmp.0.join("summary.json"), json + "\n").context("cannot write summary.json")?;
    for (name, table) in &output.tables {
        rotorvib_io::write_csv(tmp.0.join(name), table)?;
    }
    let plots = plots::write_plots(&tmp.0, &output.summary, &output.sweeps)?;
    for s in &output.sweeps {
        let name = format!("{}.uff", s.analysis);
        rotorvib_io::write_uff58(tmp.0.join(&name), &uff_records(s))
            .with_context(|| format!("cannot write {name}"))?;
    }
    fs::write(
        tmp.0.join(MARKER),
        format!(
            "rotorvib {} results of scenario '{}'\n",
            env!("CARGO_PKG_VERSION"),
            model.name
        ),
    )
    .context("cannot write the result marker")?;
    replace_folder(&tmp.0, &dest, args.force)?;

    println!(
        "scenario '{}': N_b/rev = {:.3} Hz ({} blades, {:.3} rad/s); plant {} states",
        model.name,
        model.rotor.nb_per_rev_hz(),
        model.rotor.blades,
        model.rotor.omega_rad_s,
        model.plant.n_states()
    );
    println!(
        "wrote {} ({}, {}, {}) in {:.2} s",
        dest.display(),
        counted(output.tables.len(), "table", "tables"),
        counted(plots.len(), "plot", "plots"),
        counted(output.sweeps.len(), "UFF file", "UFF files"),
        t0.elapsed().as_secs_f64()
    );
    // The summary table last, so that a terminal ends with it.
    for l in &output.lines {
        println!("  {l}");
    }
    Ok(())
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

/// Keeps printable ASCII (UFF text fields), at most `max` characters.
fn ascii(s: &str, max: usize) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_graphic() || c == ' ' {
                c
            } else {
                '?'
            }
        })
        .take(max)
        .collect()
}

fn uff_ordinate(q: Quantity) -> Uff58Axis {
    let general = |label: &str, units: &str| Uff58Axis {
        data_type: 1,
        length_exp: 0,
        force_exp: 0,
        temperature_exp: 0,
        label: label.to_string(),
        units: units.to_string(),
    };
    match q {
        Quantity::Acceleration => Uff58Axis::acceleration_m_s2(),
        Quantity::Velocity => Uff58Axis::velocity_m_s(),
        Quantity::Displacement => Uff58Axis::displacement_m(),
        Quantity::Force => Uff58Axis::force_n(),
        Quantity::Moment => Uff58Axis::moment_n_m(),
        Quantity::Rotation => general("Rotation", "rad"),
        Quantity::AngularVelocity => general("Angular velocity", "rad/s"),
        Quantity::AngularAcceleration => general("Angular accel.", "rad/s^2"),
        Quantity::Signal => Uff58Axis::dimensionless(),
    }
}

fn uff_direction(axis: &str, q: Quantity) -> UffDirection {
    let rot = matches!(
        q,
        Quantity::Rotation | Quantity::AngularVelocity | Quantity::AngularAcceleration
    );
    match (axis, rot) {
        ("x", false) => UffDirection::PLUS_X,
        ("y", false) => UffDirection::PLUS_Y,
        ("z", false) => UffDirection::PLUS_Z,
        ("x", true) => UffDirection::PLUS_RX,
        ("y", true) => UffDirection::PLUS_RY,
        ("z", true) => UffDirection::PLUS_RZ,
        _ => UffDirection::SCALAR,
    }
}

/// One dataset-58 record per (configuration, load case, channel) of a sweep, in the order of
/// [`SweepData::curves`]: function type 0 (general: the response to the load case's forces, not
/// an FRF), response node = the channel's 1-based position in the sweep, reference node and
/// load-case number = the load case's 1-based position, version = the configuration's 1-based
/// position (1 = nominal); the ID lines name the analysis, channel, configuration and load case.
fn uff_records(s: &SweepData) -> Vec<Uff58Record> {
    let mut channels: Vec<&str> = Vec::new();
    let mut cases: Vec<&str> = Vec::new();
    let mut configs: Vec<&str> = Vec::new();
    for c in &s.curves {
        for (list, v) in [
            (&mut channels, &c.channel),
            (&mut cases, &c.load_case),
            (&mut configs, &c.devices),
        ] {
            if !list.contains(&v.as_str()) {
                list.push(v);
            }
        }
    }
    let pos = |list: &[&str], v: &str| list.iter().position(|x| *x == v).unwrap_or(0) + 1;
    s.curves
        .iter()
        .enumerate()
        .map(|(k, c)| {
            let lc = pos(&cases, &c.load_case);
            Uff58Record {
                id_lines: [
                    ascii(
                        &format!(
                            "{}: {} / {} / {}",
                            s.analysis, c.channel, c.devices, c.load_case
                        ),
                        80,
                    ),
                    ascii(&format!("channel {}", c.channel), 80),
                    ascii(&format!("devices {}", c.devices), 80),
                    ascii(&format!("load case {}", c.load_case), 80),
                    ascii(&format!("rotorvib {}", env!("CARGO_PKG_VERSION")), 80),
                ],
                function_type: FunctionType::General,
                function_id: k as i32 + 1,
                version: pos(&configs, &c.devices) as i32,
                load_case: lc as i32,
                response_entity: "RESP".into(),
                response_node: pos(&channels, &c.channel) as i64,
                response_direction: uff_direction(&c.axis, c.quantity),
                reference_entity: "LOAD".into(),
                reference_node: lc as i64,
                reference_direction: UffDirection::SCALAR,
                abscissa: Uff58Axis::frequency_hz(),
                ordinate: uff_ordinate(c.quantity),
                denominator: Uff58Axis::none(),
                z_axis: Uff58Axis::none(),
                z_value: 0.0,
                freq_hz: s.freq_hz.clone(),
                values: c.values.clone(),
            }
        })
        .collect()
}
