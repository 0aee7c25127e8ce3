//! `rotorvib modes`: the normal modes of a TOML structure, full and Craig–Bampton reduced.

use crate::output::AtomicFile;
use anyhow::{Context, Result, bail};
use clap::Args;
use rotorvib_assembly::structure::{load_structure, mode_table};
use rotorvib_io::{CsvCell, CsvTable};
use std::io::Write;
use std::path::PathBuf;

/// Arguments of `rotorvib modes`.
#[derive(Debug, Args)]
pub struct ModesArgs {
    /// The structure file (TOML, see docs/structure-format.md).
    #[arg(value_name = "STRUCTURE.toml")]
    structure: PathBuf,
    /// Fixed-interface mode counts of the Craig–Bampton reductions to compare with the full
    /// model, comma-separated (e.g. 0,5,10,20,40); components with a [components.cb] table
    /// are reduced.
    #[arg(long, value_name = "N,N,...")]
    cb_modes: Option<String>,
    /// Output CSV: model,index,freq_hz,description (model = full or cb-N).
    #[arg(long, value_name = "modes.csv")]
    out: PathBuf,
}

/// Parses `--cb-modes`: non-negative integers, comma-separated, no repeats.
fn parse_counts(arg: &str) -> Result<Vec<usize>> {
    let mut out: Vec<usize> = Vec::new();
    for (i, field) in arg.split(',').enumerate() {
        let f = field.trim();
        let n: usize = f.parse().map_err(|_| {
            anyhow::anyhow!(
                "--cb-modes: entry {} `{f}` is not a mode count (a non-negative integer)",
                i + 1
            )
        })?;
        if out.contains(&n) {
            bail!("--cb-modes: the count {n} is given twice");
        }
        out.push(n);
    }
    Ok(out)
}

/// Runs `rotorvib modes`.
///
/// # Errors
/// An unreadable or invalid structure (every problem with file:line:col), a failed reduction or
/// eigenproblem, a bad `--cb-modes` list, or an unwritable output; nothing is written then.
pub fn run(args: &ModesArgs) -> Result<()> {
    let counts = match &args.cb_modes {
        Some(a) => parse_counts(a)?,
        None => Vec::new(),
    };
    let text = std::fs::read_to_string(&args.structure)
        .with_context(|| format!("cannot read {}", args.structure.display()))?;
    let model = load_structure(&args.structure, &text)?;
    let rows = mode_table(&model, &counts)?;
    let mut table = CsvTable::new(["model", "index", "freq_hz", "description"]);
    for r in &rows {
        table.rows.push(vec![
            CsvCell::Text(r.model.clone()),
            CsvCell::Int(r.index as i64),
            CsvCell::Real(r.freq_hz),
            CsvCell::Text(r.description.clone()),
        ]);
    }
    let csv = table.to_csv_string(&args.out)?;
    let mut f = AtomicFile::create(&args.out)?;
    f.writer()
        .write_all(csv.as_bytes())
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    f.commit()?;
    let n_full = rows.iter().filter(|r| r.model == "full").count();
    crate::output::print(&format!(
        "{}: {n_full} modes of the full model{}; wrote {}\n",
        model.name,
        if counts.is_empty() {
            String::new()
        } else {
            format!(
                " and of {} reduction{}",
                counts.len(),
                if counts.len() == 1 { "" } else { "s" }
            )
        },
        args.out.display()
    ))
}
