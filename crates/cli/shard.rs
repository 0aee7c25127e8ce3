//! `rotorvib run --shard K/N` and `rotorvib merge`: a design study split over processes of a
//! batch scheduler (a Slurm array job, docs/studies.md), and the slices combined into the
//! folder a whole run writes.
//!
//! A shard computes the contiguous slice K of N of the samples of every study of the scenario:
//! samples ⌊(K−1)·S/N⌋ to ⌊K·S/N⌋ of a study of S samples. The other analyses run in shard 1
//! only (shards 2…N still run the tune analyses before a study, whose optimum it starts from,
//! but report only their studies). A shard folder is a result folder with one more file,
//! `shard.json`: the scenario's name and fingerprint, the rotorvib version, K and N, and each
//! study's slice. `rotorvib merge` refuses shards of different scenarios, fingerprints, versions
//! or counts, a missing shard and a shard given twice; it writes the study tables from the rows
//! of all shards in order, recomputes their statistics and histograms, and copies every other
//! file of shard 1, so that the merged folder is the one a whole run writes.

use crate::output;
use anyhow::{Context, Result, anyhow, bail};
use clap::Args;
use rotorvib_assembly::run::{StudyRunner, run_with_studies};
use rotorvib_assembly::study::{StudyHeader, StudyRow, StudySummary, finish_study, study_columns};
use rotorvib_assembly::{AnalysisKind, Model, RunOptions};
use rotorvib_results::{ResultWriter, WriteOptions, write_run};
use rotorvib_ss::Parallelism;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The name of the file that marks a shard folder.
pub const SHARD_FILE: &str = "shard.json";

/// `--shard K/N`: this process computes slice K (1-based) of N.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// 1-based slice.
    pub k: usize,
    /// Number of slices.
    pub n: usize,
}

/// The most shards a study may be split into.
const MAX_SHARDS: usize = 100_000;

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("--shard '{s}': give K/N with 1 <= K <= N <= {MAX_SHARDS}, e.g. 2/8");
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let (k, n): (usize, usize) = (
            k.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if k == 0 || k > n || n > MAX_SHARDS {
            return Err(bad());
        }
        Ok(Shard { k, n })
    }
}

impl Shard {
    /// The samples of a study of `samples` this shard computes.
    pub fn slice(self, samples: usize) -> std::ops::Range<usize> {
        (self.k - 1) * samples / self.n..self.k * samples / self.n
    }
}

/// One study's slice in `shard.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct ShardStudy {
    name: String,
    samples: usize,
    start: usize,
    end: usize,
}

/// `shard.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct ShardFile {
    format: String,
    rotorvib: String,
    scenario: String,
    fingerprint: String,
    shard: usize,
    of: usize,
    studies: Vec<ShardStudy>,
}

const FORMAT: &str = "rotorvib shard 1";

/// FNV-1a, 64 bits.
fn fnv(h: &mut u64, bytes: &[u8]) {
    for &b in bytes {
        *h ^= u64::from(b);
        *h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
}

/// The scenario's fingerprint: its text, the bytes of every data file it names (matrix files,
/// channel lists, structure files and theirs, each with its length, in the order named) and the
/// plant's dimensions. Shards computed from other matrix data are refused by `merge`. Not the
/// plant's numbers: they may differ in the last bits between CPUs whose SIMD kernels differ,
/// and such shards are still one scenario's.
fn fingerprint(model: &Model, scenario_text: &str) -> Result<String> {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    fnv(&mut h, scenario_text.as_bytes());
    for file in &model.data_files {
        let bytes = std::fs::read(file)
            .with_context(|| format!("cannot read data file {}", file.display()))?;
        fnv(&mut h, &(bytes.len() as u64).to_le_bytes());
        fnv(&mut h, &bytes);
    }
    let p = &model.plant;
    for n in [p.n_states(), p.n_inputs(), p.n_outputs()] {
        fnv(&mut h, &(n as u64).to_le_bytes());
    }
    Ok(format!("{h:016x}"))
}

/// `rotorvib run SCENARIO --shard K/N --out DIR`.
pub fn run_shard(
    model: &Model,
    scenario_text: &str,
    shard: Shard,
    threads: usize,
    dest: &Path,
    wopts: WriteOptions,
) -> Result<String> {
    let t0 = Instant::now();
    let mut studies = Vec::new();
    for a in &model.analyses {
        if let AnalysisKind::Study(s) = &a.kind {
            if shard.n > s.samples {
                bail!(
                    "--shard {}/{}: study '{}' has {} samples; split it into at most that many shards",
                    shard.k,
                    shard.n,
                    a.name,
                    s.samples
                );
            }
            let r = shard.slice(s.samples);
            studies.push(ShardStudy {
                name: a.name.clone(),
                samples: s.samples,
                start: r.start,
                end: r.end,
            });
        }
    }
    if studies.is_empty() {
        bail!(
            "--shard splits the samples of study analyses, and scenario '{}' has none (run it whole)",
            model.name
        );
    }
    ResultWriter::precheck(dest, &wopts).map_err(crate::run::force_hint)?;
    let opts = RunOptions {
        parallelism: if threads == 1 {
            Parallelism::Sequential
        } else {
            Parallelism::Rayon
        },
    };
    let rows = |plan: &rotorvib_assembly::study::StudyPlan| {
        plan.run_samples(shard.slice(plan.samples()), threads)
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start the thread pool")?;
    let output = pool
        .install(|| {
            run_with_studies(
                model,
                &opts,
                &|_| {},
                &StudyRunner {
                    rows: &rows,
                    studies_only: shard.k != 1,
                },
            )
        })
        .map_err(|e| anyhow!("{e}"))?;
    let file = ShardFile {
        format: FORMAT.into(),
        rotorvib: env!("CARGO_PKG_VERSION").into(),
        scenario: model.name.clone(),
        fingerprint: fingerprint(model, scenario_text)?,
        shard: shard.k,
        of: shard.n,
        studies,
    };
    let mut writer = ResultWriter::begin(dest, wopts, &|| {
        eprintln!(
            "waiting: another rotorvib run is writing {}",
            dest.display()
        )
    })
    .map_err(crate::run::force_hint)?;
    write_run(&mut writer, &output)?;
    let json = serde_json::to_string_pretty(&file).context("cannot serialise shard.json")? + "\n";
    writer.write(SHARD_FILE, json.as_bytes())?;
    writer.commit().map_err(crate::run::force_hint)?;
    let mut s = format!(
        "scenario '{}': shard {}/{} written to {} in {:.2} s\n",
        model.name,
        shard.k,
        shard.n,
        dest.display(),
        t0.elapsed().as_secs_f64()
    );
    for st in &file.studies {
        s.push_str(&format!(
            "  {}: samples {}..{} of {}\n",
            st.name, st.start, st.end, st.samples
        ));
    }
    for l in crate::report::report_lines(&output.report) {
        s.push_str(&format!("  {l}\n"));
    }
    Ok(s)
}

/// Arguments of `rotorvib merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The merged result folder.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Write into DIR even if it is not a rotorvib result folder (files of the outputs' names
    /// are replaced, other files kept).
    #[arg(long)]
    force: bool,
    /// The shard folders (`rotorvib run --shard K/N`), all N of one scenario, in any order.
    #[arg(required = true, value_name = "SHARD")]
    shards: Vec<PathBuf>,
}

fn read_shard(dir: &Path) -> Result<ShardFile> {
    let p = dir.join(SHARD_FILE);
    let text = std::fs::read_to_string(&p).map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            anyhow!(
                "{} is not a shard folder (no {SHARD_FILE}; shards are written by rotorvib run --shard K/N)",
                dir.display()
            )
        } else {
            anyhow!("cannot read {}: {e}", p.display())
        }
    })?;
    let f: ShardFile = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a shard file", p.display()))?;
    if f.format != FORMAT {
        bail!(
            "{}: format '{}', expected '{FORMAT}'",
            p.display(),
            f.format
        );
    }
    Ok(f)
}

/// The rows of a study table written by a shard.
fn read_rows(path: &Path, header: &StudyHeader) -> Result<Vec<StudyRow>> {
    let mut r = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_path(path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let want = study_columns(header);
    let got: Vec<String> = r
        .headers()
        .with_context(|| format!("{}: no header line", path.display()))?
        .iter()
        .map(str::to_string)
        .collect();
    if got != want {
        bail!(
            "{}: the columns are not the study's ({})",
            path.display(),
            want.join(",")
        );
    }
    let np = header.parameters.len();
    let nt = header.tuned.len();
    let mut rows = Vec::new();
    for (line, rec) in r.records().enumerate() {
        let place = || format!("{}:{}", path.display(), line + 2);
        let rec = rec.with_context(place)?;
        let real = |k: usize| -> Result<f64> {
            rec[k].parse::<f64>().map_err(|_| {
                anyhow!(
                    "{}: column {}: '{}' is not a number",
                    place(),
                    want[k],
                    &rec[k]
                )
            })
        };
        let opt = |k: usize| -> Result<Option<f64>> {
            if rec[k].is_empty() {
                Ok(None)
            } else {
                real(k).map(Some)
            }
        };
        let base = 1 + np + nt;
        rows.push(StudyRow {
            index: rec[0]
                .parse()
                .map_err(|_| anyhow!("{}: sample '{}' is not an index", place(), &rec[0]))?,
            values: (1..=np).map(real).collect::<Result<_>>()?,
            tuned: (1 + np..base).map(real).collect::<Result<_>>()?,
            j: real(base)?,
            j0: real(base + 1)?,
            pi_percent: real(base + 2)?,
            worst_ratio: opt(base + 3)?,
            worst_channel: rec[base + 4].to_string(),
            stable: match &rec[base + 5] {
                "true" => true,
                "false" => false,
                other => bail!("{}: stable '{other}' is not true or false", place()),
            },
            min_damping_ratio: opt(base + 6)?,
        });
    }
    Ok(rows)
}

/// `rotorvib merge --out DIR SHARD...`.
pub fn merge(args: &MergeArgs) -> Result<()> {
    let t0 = Instant::now();
    let mut shards: Vec<(ShardFile, &PathBuf)> = Vec::new();
    for d in &args.shards {
        shards.push((read_shard(d)?, d));
    }
    let first = shards[0].0.clone();
    for (f, d) in &shards {
        for (what, a, b) in [
            ("scenario", &f.scenario, &first.scenario),
            ("fingerprint", &f.fingerprint, &first.fingerprint),
            ("rotorvib version", &f.rotorvib, &first.rotorvib),
        ] {
            if a != b {
                bail!(
                    "{} is a shard of a different run ({what} '{a}', {} has '{b}'): merge shards of one scenario",
                    d.display(),
                    shards[0].1.display()
                );
            }
        }
        if f.of != first.of {
            bail!(
                "{} is shard {}/{}, {} is of {}: merge shards of one split",
                d.display(),
                f.shard,
                f.of,
                shards[0].1.display(),
                first.of
            );
        }
    }
    shards.sort_by_key(|(f, _)| f.shard);
    for w in shards.windows(2) {
        if w[0].0.shard == w[1].0.shard {
            bail!(
                "{} and {} are both shard {}/{}: each shard once",
                w[0].1.display(),
                w[1].1.display(),
                w[0].0.shard,
                first.of
            );
        }
    }
    let missing: Vec<String> = (1..=first.of)
        .filter(|k| !shards.iter().any(|(f, _)| f.shard == *k))
        .map(|k| format!("{k}/{}", first.of))
        .collect();
    if !missing.is_empty() {
        bail!(
            "shard{} {} {} missing: give all {} shard folders",
            if missing.len() == 1 { "" } else { "s" },
            missing.join(", "),
            if missing.len() == 1 { "is" } else { "are" },
            first.of
        );
    }
    let dir1 = shards[0].1;
    let summary_path = dir1.join("summary.json");
    let text = std::fs::read_to_string(&summary_path)
        .with_context(|| format!("cannot read {}", summary_path.display()))?;
    let mut summary: serde_json::Value = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a summary", summary_path.display()))?;
    let mut owned = vec!["summary.json".to_string(), SHARD_FILE.to_string()];
    let mut tables = Vec::new();
    let mut plots = Vec::new();
    let entries = summary
        .get_mut("analyses")
        .and_then(|a| a.as_array_mut())
        .ok_or_else(|| anyhow!("{}: no analyses", summary_path.display()))?;
    for entry in entries.iter_mut() {
        if entry.get("kind").and_then(|k| k.as_str()) != Some("study") {
            continue;
        }
        let name = entry["name"].as_str().unwrap_or_default().to_string();
        let table = entry["table"].as_str().unwrap_or_default().to_string();
        let s1: StudySummary = serde_json::from_value(entry["study"].clone())
            .with_context(|| format!("{}: study '{name}'", summary_path.display()))?;
        let mut rows = Vec::new();
        for (f, d) in &shards {
            let st = f.studies.iter().find(|s| s.name == name).ok_or_else(|| {
                anyhow!("{}: shard {} has no study '{name}'", d.display(), f.shard)
            })?;
            let part = read_rows(&d.join(&table), &s1.plan)?;
            let idx: Vec<usize> = part.iter().map(|r| r.index).collect();
            if idx != (st.start..st.end).collect::<Vec<_>>() {
                bail!(
                    "{}: study '{name}' does not hold samples {}..{} as its {SHARD_FILE} says",
                    d.join(&table).display(),
                    st.start,
                    st.end
                );
            }
            rows.extend(part);
        }
        let (s, t) = finish_study(&s1.plan, &name, &rows).map_err(|e| anyhow!("{e}"))?;
        owned.push(table.clone());
        owned.push(s.plot.clone());
        entry["study"] = serde_json::to_value(&s).context("cannot serialise the study")?;
        plots.push((name, s));
        tables.push((table, t));
    }
    let json =
        serde_json::to_string_pretty(&summary).context("cannot serialise the summary")? + "\n";
    let copied: Vec<String> = rotorvib_results::read_manifest(dir1)?
        .ok_or_else(|| anyhow!("{} is not a rotorvib result folder", dir1.display()))?
        .into_iter()
        .filter(|n| !owned.contains(n))
        .collect();
    let wopts = WriteOptions {
        force: args.force,
        inputs: args.shards.clone(),
        title: format!(
            "rotorvib {} results of scenario '{}'",
            env!("CARGO_PKG_VERSION"),
            first.scenario
        ),
    };
    let mut writer = ResultWriter::begin(&args.out, wopts, &|| {
        eprintln!(
            "waiting: another rotorvib run is writing {}",
            args.out.display()
        )
    })
    .map_err(crate::run::force_hint)?;
    // In the order a whole run writes: the summary, the tables, the plots.
    writer.write("summary.json", json.as_bytes())?;
    for name in &copied {
        let bytes = std::fs::read(dir1.join(name))
            .with_context(|| format!("cannot read {}", dir1.join(name).display()))?;
        writer.write(name, &bytes)?;
    }
    for (name, t) in &tables {
        let p = writer.path(name)?;
        rotorvib_io::write_csv(p, t)?;
    }
    for (name, s) in &plots {
        let p = writer.path(&s.plot)?;
        rotorvib_results::study_histogram(&p, &rotorvib_results::study_plot_title(name, s), s)
            .map_err(|e| anyhow!("cannot draw {}: {e}", s.plot))?;
    }
    writer.commit().map_err(crate::run::force_hint)?;
    output::print(&format!(
        "merged {} shards of scenario '{}' into {} in {:.2} s\n",
        shards.len(),
        first.scenario,
        args.out.display(),
        t0.elapsed().as_secs_f64()
    ))
}
