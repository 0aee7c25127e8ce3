//! `rotorvib frf`: the frequency response of a state-space plant from Matrix Market files.

use crate::output::AtomicFile;
use anyhow::{Context, Result, anyhow, bail};
use clap::Args;
use faer::Mat;
use rayon::prelude::*;
use rotorvib_io::{CsvCellText, CsvWriter, Matrix};
use rotorvib_ss::{
    Channel, FrequencyResponse, FrfGrid, FrfOptions, FrfPath, Parallelism, Quantity, SsError,
    StateSpace,
};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Frequencies per block of CSV rows formatted on one thread.
const CSV_BLOCK: usize = 64;

/// A line for standard output, collected and printed at the end through
/// [`crate::output::print`], so that a closed pipe ends the command quietly.
macro_rules! out {
    ($s:expr, $($t:tt)*) => {
        let _ = writeln!($s, $($t)*);
    };
}

/// Arguments of `rotorvib frf`.
#[derive(Debug, Args)]
pub struct FrfArgs {
    /// State matrix A (n×n).
    #[arg(long = "a", value_name = "A", help = format!("State matrix A (n×n): {}", rotorvib_io::matrix_source_help()))]
    a: PathBuf,
    /// Input matrix B (n×m).
    #[arg(long = "b", value_name = "B", help = format!("Input matrix B (n×m): {}", rotorvib_io::matrix_source_help()))]
    b: PathBuf,
    /// Output matrix C (p×n).
    #[arg(long = "c", value_name = "C", help = format!("Output matrix C (p×n): {}", rotorvib_io::matrix_source_help()))]
    c: PathBuf,
    /// Feedthrough matrix D (p×m); zero when omitted.
    #[arg(long = "d", value_name = "D", help = format!("Feedthrough matrix D (p×m), zero when omitted: {}", rotorvib_io::matrix_source_help()))]
    d: Option<PathBuf>,
    /// File with one frequency ω in rad/s per line (blank lines and lines starting with # are skipped).
    #[arg(long, value_name = "FILE", conflicts_with = "freq_hz")]
    omega_file: Option<PathBuf>,
    /// Frequency grid in Hz: LO,HI,N (N points from LO to HI inclusive).
    #[arg(long, value_name = "LO,HI,N", required_unless_present = "omega_file")]
    freq_hz: Option<String>,
    /// Log-spaced grid (with --freq-hz); linear otherwise.
    #[arg(long, requires = "freq_hz")]
    log: bool,
    /// Input channel names: a comma-separated list, or a file with one name per line (default u1, u2, …).
    #[arg(long, value_name = "LIST|FILE")]
    input_names: Option<String>,
    /// Output channel names: a comma-separated list, or a file with one name per line (default y1, y2, …).
    #[arg(long, value_name = "LIST|FILE")]
    output_names: Option<String>,
    /// Worker threads for the sweep (default: all cores).
    #[arg(long, value_name = "N")]
    threads: Option<usize>,
    /// Threads of the preparation's eigendecomposition or Hessenberg reduction, at most
    /// --threads (default 1, so that the numbers never depend on the machine; 0: as many as
    /// --threads). More shortens the preparation of a large plant on an idle machine and may
    /// change the last bits of the results.
    #[arg(long, value_name = "N", default_value_t = 1)]
    prepare_threads: usize,
    /// Kernel: auto, modal, eigen, block-diagonal, hessenberg or dense-lu.
    #[arg(long, value_name = "PATH", default_value = "auto")]
    path: String,
    /// Output file: CSV (omega_rad_s,output,input,re,im), or with --format npy a NumPy array.
    #[arg(long, value_name = "frf.csv")]
    out: PathBuf,
    /// Output format: csv, or npy (complex128 array of shape (F, p, m) in OUT, and the
    /// frequencies in rad/s as a float64 vector in OUT with `.omega_rad_s.npy` for `.npy`).
    #[arg(long, value_name = "FORMAT", default_value = "csv")]
    format: String,
}

/// The files `rotorvib frf` reads, with their roles.
fn inputs_of(args: &FrfArgs) -> Vec<(&'static str, PathBuf)> {
    let mut v = vec![
        ("--a", args.a.clone()),
        ("--b", args.b.clone()),
        ("--c", args.c.clone()),
    ];
    if let Some(d) = &args.d {
        v.push(("--d", d.clone()));
    }
    if let Some(f) = &args.omega_file {
        v.push(("--omega-file", f.clone()));
    }
    for (flag, names) in [
        ("--input-names", &args.input_names),
        ("--output-names", &args.output_names),
    ] {
        if let Some(n) = names
            && !n.contains(',')
            && Path::new(n).is_file()
        {
            v.push((flag, PathBuf::from(n)));
        }
    }
    v
}

/// The canonical form of a path that may not exist yet (its folder canonicalised).
fn canonical(path: &Path) -> Option<PathBuf> {
    if let Ok(p) = path.canonicalize() {
        return Some(p);
    }
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    Some(parent.canonicalize().ok()?.join(path.file_name()?))
}

/// Refuses an output path that is one of the input files.
fn refuse_overwriting_inputs(args: &FrfArgs, outs: &[PathBuf]) -> Result<()> {
    for out in outs {
        let Some(o) = canonical(out) else { continue };
        for (flag, input) in inputs_of(args) {
            if canonical(&input).is_some_and(|i| i == o) {
                bail!(
                    "the output {} is the input file {} ({flag}): refusing to overwrite an input",
                    out.display(),
                    input.display()
                );
            }
        }
    }
    Ok(())
}

/// The frequency file written next to an `.npy` output.
fn omega_path(out: &Path) -> PathBuf {
    let name = out
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let stem = name.strip_suffix(".npy").unwrap_or(&name);
    out.with_file_name(format!("{stem}.omega_rad_s.npy"))
}

fn read_real(path: &Path, role: &str) -> Result<Mat<f64>> {
    let source = rotorvib_io::MatrixSource::parse(&path.to_string_lossy())?;
    match source.read()? {
        Matrix::Real(m) => Ok(m),
        Matrix::Complex(_) => bail!(
            "{}: the {role} matrix must be real, the file holds complex values",
            path.display()
        ),
    }
}

/// A comma-separated list, or the lines of a file when the argument names an existing file.
fn read_names(arg: &str, expected: usize, kind: &str) -> Result<Vec<String>> {
    let p = Path::new(arg);
    let names: Vec<String> = if !arg.contains(',') && p.is_file() {
        let text =
            std::fs::read_to_string(p).with_context(|| format!("cannot read {}", p.display()))?;
        text.lines()
            .map(str::trim)
            .filter(|l| !l.is_empty() && !l.starts_with('#'))
            .map(String::from)
            .collect()
    } else {
        arg.split(',').map(|s| s.trim().to_string()).collect()
    };
    if names.len() != expected {
        bail!(
            "{kind} names: {} given ({arg}), but the plant has {expected} {kind}s",
            names.len()
        );
    }
    Ok(names)
}

/// Parses `LO,HI,N` into ω in rad/s.
pub fn parse_grid(spec: &str, log: bool) -> Result<Vec<f64>> {
    let parts: Vec<&str> = spec.split(',').map(str::trim).collect();
    let [lo, hi, n] = parts[..] else {
        bail!("--freq-hz takes LO,HI,N (three comma-separated values), got '{spec}'");
    };
    let lo: f64 = lo
        .parse()
        .map_err(|_| anyhow!("--freq-hz: LO '{lo}' is not a number"))?;
    let hi: f64 = hi
        .parse()
        .map_err(|_| anyhow!("--freq-hz: HI '{hi}' is not a number"))?;
    let n: usize = n
        .parse()
        .map_err(|_| anyhow!("--freq-hz: N '{n}' is not a whole number"))?;
    if !lo.is_finite() || !hi.is_finite() || lo < 0.0 || hi < 0.0 {
        bail!(
            "--freq-hz: LO and HI must be finite and non-negative, got {} and {}",
            rotorvib_ss::num(lo),
            rotorvib_ss::num(hi)
        );
    }
    if n == 0 {
        bail!("--freq-hz: N must be at least 1");
    }
    rotorvib_ss::check_frequency_points(n, 1, 1).map_err(|e| anyhow!("--freq-hz: {e}"))?;
    if n > 1 && hi <= lo {
        bail!(
            "--freq-hz: the range {}..{} Hz is empty (HI must exceed LO for N > 1)",
            rotorvib_ss::num(lo),
            rotorvib_ss::num(hi)
        );
    }
    if log && lo <= 0.0 {
        bail!(
            "--freq-hz with --log: LO must be positive, got {}",
            rotorvib_ss::num(lo)
        );
    }
    // The points in Hz as meant (exact decimal steps), the same grid a scenario's sweep uses,
    // then ω = 2πf.
    Ok(rotorvib_ss::frequency_grid_hz(lo, hi, n, log)
        .into_iter()
        .map(|f| 2.0 * std::f64::consts::PI * f)
        .collect())
}

fn read_omega_file(path: &Path) -> Result<Vec<f64>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        let w: f64 = t
            .parse()
            .map_err(|_| anyhow!("{}:{}: '{t}' is not a number", path.display(), i + 1))?;
        if !w.is_finite() || w < 0.0 {
            bail!(
                "{}:{}: frequency {t} rad/s must be finite and non-negative",
                path.display(),
                i + 1
            );
        }
        out.push(w);
    }
    if out.is_empty() {
        bail!("{}: no frequencies in the file", path.display());
    }
    Ok(out)
}

fn describe_ss_error(e: SsError, args: &FrfArgs) -> anyhow::Error {
    let file = |name: &str| -> String {
        match name {
            "A" => args.a.display().to_string(),
            "B" => args.b.display().to_string(),
            "C" => args.c.display().to_string(),
            "D" => args
                .d
                .as_ref()
                .map(|p| p.display().to_string())
                .unwrap_or_else(|| "D".into()),
            other => other.to_string(),
        }
    };
    match &e {
        SsError::Dimension { name, .. } | SsError::NonFinite { name, .. } => {
            anyhow!("{}: {e}", file(name))
        }
        _ => anyhow!(e),
    }
}

/// Runs the command.
pub fn run(args: &FrfArgs) -> Result<()> {
    let t_start = Instant::now();
    // Everything is read and checked before anything is written.
    let path_choice = if args.path == "auto" {
        FrfOptions::auto()
    } else {
        let p = FrfPath::parse(&args.path).ok_or_else(|| {
            anyhow!(
                "--path: '{}' is not one of auto, modal, eigen, block-diagonal, hessenberg, dense-lu",
                args.path
            )
        })?;
        FrfOptions::forced(p)
    };
    crate::output::threads(args.threads)?;
    let npy = match args.format.as_str() {
        "csv" => false,
        "npy" => true,
        other => bail!("--format: '{other}' is not one of csv, npy"),
    };
    let mut outs = vec![args.out.clone()];
    if npy {
        outs.push(omega_path(&args.out));
    }
    refuse_overwriting_inputs(args, &outs)?;
    let omegas = match (&args.omega_file, &args.freq_hz) {
        (Some(f), _) => read_omega_file(f)?,
        (None, Some(spec)) => parse_grid(spec, args.log)?,
        (None, None) => bail!("give --omega-file or --freq-hz"),
    };
    let a = read_real(&args.a, "A")?;
    let b = read_real(&args.b, "B")?;
    let c = read_real(&args.c, "C")?;
    let d = match &args.d {
        Some(p) => read_real(p, "D")?,
        None => Mat::zeros(c.nrows(), b.ncols()),
    };
    // Shapes first (with default names), then the names the user gave.
    let sys = StateSpace::unnamed(a, b, c, d).map_err(|e| describe_ss_error(e, args))?;
    let (m, p) = (sys.n_inputs(), sys.n_outputs());
    let inputs = match &args.input_names {
        Some(s) => read_names(s, m, "input")?
            .into_iter()
            .map(|n| Channel::new(n, Quantity::Signal))
            .collect(),
        None => Channel::numbered("u", m, Quantity::Signal),
    };
    let outputs = match &args.output_names {
        Some(s) => read_names(s, p, "output")?
            .into_iter()
            .map(|n| Channel::new(n, Quantity::Signal))
            .collect(),
        None => Channel::numbered("y", p, Quantity::Signal),
    };
    let sys = sys.with_channels(inputs, outputs)?;

    let threads = crate::output::threads(args.threads)?;
    rotorvib_ss::check_frequency_points(omegas.len(), sys.n_outputs(), sys.n_inputs())
        .map_err(|e| anyhow!("{} frequencies: {e}", omegas.len()))?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start the thread pool")?;
    let t_read = t_start.elapsed().as_secs_f64();
    let t0 = Instant::now();
    // The preparation's reductions run on the sweep's pool, on as many threads as asked.
    let prepare_threads = match args.prepare_threads {
        0 => threads,
        k => k.min(threads),
    };
    let opts = path_choice
        .with_band(&omegas)
        .with_prepare_threads(prepare_threads);
    let frf = pool.install(|| FrequencyResponse::prepare(&sys, &opts))?;
    let t_prep = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let par = if threads == 1 {
        Parallelism::Sequential
    } else {
        Parallelism::Rayon
    };
    let grid = pool.install(|| frf.sweep(&omegas, par))?;
    let t_sweep = t1.elapsed().as_secs_f64();

    let t2 = Instant::now();
    if npy {
        write_npy(&args.out, &omega_path(&args.out), &grid)?;
    } else {
        pool.install(|| write_csv(&args.out, &sys, &grid))?;
    }
    let t_write = t2.elapsed().as_secs_f64();
    let times = Times {
        read: t_read,
        prepare: t_prep,
        sweep: t_sweep,
        threads,
    };
    let mut s = report(&sys, &frf, &grid, &times, &args.out);
    out!(s, "time: writing {:.3} ms", t_write * 1e3);
    if npy {
        out!(s, "wrote {}", omega_path(&args.out).display());
    }
    crate::output::print(&s)
}

fn write_npy(path: &Path, omega_path: &Path, grid: &FrfGrid) -> Result<()> {
    let (f, p, m) = (grid.omegas_rad_s().len(), grid.n_outputs(), grid.n_inputs());
    let mut file = AtomicFile::create(path)?;
    let mut wfile = AtomicFile::create(omega_path)?;
    rotorvib_io::write_npy_complex(
        file.writer(),
        &[f, p, m],
        grid.as_slice().iter().map(|g| (g.re, g.im)),
    )
    .map_err(|e| anyhow!("cannot write {}: {e}", path.display()))?;
    rotorvib_io::write_npy_real(wfile.writer(), &[f], grid.omegas_rad_s())
        .map_err(|e| anyhow!("cannot write {}: {e}", omega_path.display()))?;
    file.commit()?;
    wfile.commit()
}

fn write_csv(path: &Path, sys: &StateSpace, grid: &FrfGrid) -> Result<()> {
    let mut file = AtomicFile::create(path)?;
    {
        let err = |e: std::io::Error| anyhow!("cannot write {}: {e}", path.display());
        let mut w = CsvWriter::new(
            file.writer(),
            ["omega_rad_s", "output", "input", "re", "im"],
        )
        .map_err(err)?;
        // Blocks of CSV_BLOCK frequencies are formatted in parallel, a wave of them at a time
        // (bounded memory), and written in order.
        let f = grid.omegas_rad_s().len();
        let wave = CSV_BLOCK * rayon::current_num_threads().max(1) * 2;
        let mut blocks: Vec<rotorvib_io::CsvRows> = Vec::new();
        // Every name is spelled once, every frequency once for its p·m rows.
        let names = |chs: &[rotorvib_ss::Channel]| -> Vec<CsvCellText> {
            chs.iter().map(|c| CsvCellText::text(&c.name)).collect()
        };
        let (outs, inps) = (names(sys.outputs()), names(sys.inputs()));
        for start in (0..f).step_by(wave) {
            let ks: Vec<usize> = (start..(start + wave).min(f)).step_by(CSV_BLOCK).collect();
            blocks.resize_with(ks.len(), || w.block());
            blocks
                .par_iter_mut()
                .zip(ks.par_iter())
                .try_for_each(|(block, &k0)| -> std::io::Result<()> {
                    block.clear();
                    for k in k0..(k0 + CSV_BLOCK).min(f) {
                        let om = CsvCellText::real(grid.omegas_rad_s()[k])?;
                        for (i, out) in outs.iter().enumerate() {
                            for (j, inp) in inps.iter().enumerate() {
                                let g = grid.get(k, i, j);
                                block.cell(&om);
                                block.cell(out);
                                block.cell(inp);
                                block.real(g.re)?;
                                block.real(g.im)?;
                                block.end_row()?;
                            }
                        }
                    }
                    Ok(())
                })
                .map_err(err)?;
            for block in &blocks[..ks.len()] {
                w.append(block).map_err(err)?;
            }
        }
        w.finish().map_err(err)?;
    }
    file.commit()
}

/// Wall times of the command's phases, s.
struct Times {
    read: f64,
    prepare: f64,
    sweep: f64,
    threads: usize,
}

fn report(
    sys: &StateSpace,
    frf: &FrequencyResponse,
    grid: &FrfGrid,
    t: &Times,
    out: &Path,
) -> String {
    let mut s = String::new();
    let rep = frf.report();
    out!(
        s,
        "plant: {} states, {} inputs, {} outputs; {} frequencies",
        sys.n_states(),
        sys.n_inputs(),
        sys.n_outputs(),
        grid.omegas_rad_s().len()
    );
    out!(
        s,
        "path: {}",
        path_line(rep, sys.n_outputs() * sys.n_inputs())
    );
    for c in &rep.refused {
        out!(s, "  refused {}: {}", c.path.name(), check_line(c));
    }
    if let Some(why) = &rep.fallback_reason {
        out!(s, "  (left the eigen path: {why})");
    }
    out!(
        s,
        "time: preparation {:.3} ms, sweep {:.3} ms on {} thread{}; reading {:.3} ms",
        t.prepare * 1e3,
        t.sweep * 1e3,
        t.threads,
        if t.threads == 1 { "" } else { "s" },
        t.read * 1e3
    );
    let stages: Vec<String> = rep
        .stages
        .iter()
        .map(|(name, secs)| format!("{name} {:.3} ms", secs * 1e3))
        .collect();
    if !stages.is_empty() {
        out!(s, "  preparation: {}", stages.join(", "));
    }
    out!(s, "");
    out!(
        s,
        "{:<24} {:<24} {:>14} {:>12}",
        "output",
        "input",
        "peak |G|",
        "at Hz"
    );
    let nf = grid.omegas_rad_s().len();
    for (i, o) in sys.outputs().iter().enumerate() {
        for (j, u) in sys.inputs().iter().enumerate() {
            let (mut best, mut at) = (0.0f64, 0usize);
            for k in 0..nf {
                let v = grid.get(k, i, j).norm();
                if v > best {
                    best = v;
                    at = k;
                }
            }
            let f_hz = grid.omegas_rad_s()[at] / (2.0 * std::f64::consts::PI);
            out!(
                s,
                "{:<24} {:<24} {:>14.6e} {:>12.4}",
                o.name,
                u.name,
                best,
                f_hz
            );
        }
    }
    out!(s, "");
    out!(
        s,
        "wrote {} ({} rows)",
        out.display(),
        nf * sys.n_outputs() * sys.n_inputs()
    );
    s
}

/// `eigen, check error 3.1e-12 of the channel peak (tolerance 1e-9) at 9 frequencies …; 0 of
/// 180 channels have no path from their input: exact D; …` (`channels` = p·m).
fn path_line(rep: &rotorvib_ss::PrepReport, channels: usize) -> String {
    let mut line = rep.path.name().to_string();
    match &rep.check {
        Some(c) => {
            line.push_str(", ");
            line.push_str(&check_line(c));
        }
        None => line.push_str(", exact by construction (no check needed)"),
    }
    line.push_str(&format!(
        "; {} of {channels} channels have no path from their input: exact D",
        rep.zero_channels
    ));
    if let Some(k) = rep.cluster_size {
        line.push_str(&format!("; dense cluster of {k} states"));
    }
    if let Some(k) = rep.eigvec_condition {
        line.push_str(&format!("; basis condition estimate {k:.3e} (a hint only)"));
    }
    line
}

fn check_line(c: &rotorvib_ss::AccuracyCheck) -> String {
    let hz = |w: f64| w / (2.0 * std::f64::consts::PI);
    let list: Vec<String> = c
        .omegas_rad_s
        .iter()
        .map(|&w| format!("{:.4}", hz(w)))
        .collect();
    let mut s = format!(
        "check error {:.2e} of the channel peak (rounding floor {:.2e}; beyond 3 floors {:.2e}, tolerance {:.0e}; worst at {:.4} Hz) at {} frequencies [{}] Hz",
        c.error,
        c.rounding_floor,
        c.excess,
        c.tolerance,
        hz(c.worst_omega_rad_s),
        c.omegas_rad_s.len(),
        list.join(", ")
    );
    if let (Some(below), Some(after)) = (c.repaired_below_rad_s, c.error_after_repair) {
        s.push_str(&format!(
            "; repaired by one refinement step below {:.4} Hz, error after repair {after:.2e}",
            hz(below)
        ));
    }
    s
}
