//! `rotorvib run`, `rotorvib check` and `rotorvib list`: TOML scenarios.

use anyhow::{Context, Result, bail};
use clap::Args;
use rotorvib_assembly::{ANALYSIS_KINDS, Model, RunOptions, load_scenario, run as run_model};
use rotorvib_ss::Parallelism;
use std::fs;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The file that marks a folder as rotorvib results; only such folders are replaced.
pub const MARKER: &str = ".rotorvib-results";

/// Arguments of `rotorvib run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The scenario file.
    scenario: PathBuf,
    /// Result folder (default: results/<scenario name>/).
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
    load_scenario(path, &text).map_err(|e| anyhow::anyhow!("{e}"))
}

/// `rotorvib check`.
pub fn check(args: &CheckArgs) -> Result<()> {
    let model = load(&args.scenario)?;
    println!(
        "{}: ok — plant {} states, {} inputs, {} outputs; {} load cases, {} sensors, {} analyses; N_b/rev = {:.3} Hz",
        args.scenario.display(),
        model.plant.n_states(),
        model.plant.n_inputs(),
        model.plant.n_outputs(),
        model.load_cases.len(),
        model.sensors.len(),
        model.analyses.len(),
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
    for (k, what) in ANALYSIS_KINDS {
        println!("  {k:<10} {what}");
    }
    Ok(())
}

/// Moves `tmp` into place as `dest`, replacing a previous result folder.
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
        fs::rename(dest, &old)
            .with_context(|| format!("cannot move the previous {} aside", dest.display()))?;
        if let Err(e) = fs::rename(tmp, dest) {
            // Put the previous results back.
            let _ = fs::rename(&old, dest);
            return Err(e)
                .with_context(|| format!("cannot move the results into {}", dest.display()));
        }
        fs::remove_dir_all(&old)
            .with_context(|| format!("cannot remove the previous results {}", old.display()))?;
    } else {
        fs::rename(tmp, dest)
            .with_context(|| format!("cannot move the results into {}", dest.display()))?;
    }
    Ok(())
}

/// A temporary folder removed on drop unless it was moved away.
struct TempDir(PathBuf);

impl Drop for TempDir {
    fn drop(&mut self) {
        if self.0.exists() {
            let _ = fs::remove_dir_all(&self.0);
        }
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
    let output = pool
        .install(|| run_model(&model, &opts))
        .map_err(|e| anyhow::anyhow!("{}: {e}", args.scenario.display()))?;

    let parent = dest
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    fs::create_dir_all(parent).with_context(|| format!("cannot create {}", parent.display()))?;
    let tmp = TempDir(parent.join(format!(
        ".{}.rotorvib-tmp-{}",
        dest.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default(),
        std::process::id()
    )));
    if tmp.0.exists() {
        fs::remove_dir_all(&tmp.0).ok();
    }
    fs::create_dir_all(&tmp.0).with_context(|| format!("cannot create {}", tmp.0.display()))?;
    let json =
        serde_json::to_string_pretty(&output.summary).context("cannot serialise the summary")?;
    fs::write(tmp.0.join("summary.json"), json + "\n").context("cannot write summary.json")?;
    for (name, table) in &output.tables {
        rotorvib_io::write_csv(tmp.0.join(name), table)?;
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
    for l in &output.lines {
        println!("  {l}");
    }
    println!(
        "wrote {} ({} tables) in {:.2} s",
        dest.display(),
        output.tables.len(),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}
