//! `rotorvib cb`: Craig–Bampton reduction of K and M given as Matrix Market or OP4 files.
//!
//! The matrices are read sparse and stay sparse: components of up to
//! [`DENSE_CB_MAX_DOFS`] DOFs are reduced by the dense path, larger ones by the sparse path
//! (Cholesky, block Lanczos, Sturm check), with a progress bar per stage on a terminal.
//! Everything is read and reduced before anything is written; the outputs are written by the
//! result writer of `rotorvib-results` into a temporary folder beside `--out` and put in place
//! only when all of them are complete (a folder not written by rotorvib is never touched).

use anyhow::{Context, Result, anyhow, bail};
use clap::{Args, ValueEnum};
use faer::Mat;
use faer::sparse::SparseColMat;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rotorvib_assembly::structure::read_dof_map_source;
use rotorvib_cms::{
    CbConfig, CbResult, CbStage, Coord, DENSE_CB_MAX_DOFS, Dof, MassProperties, ModeSelection,
    Node, SparseCbStats, SparseComponent, craig_bampton_auto, parse_boundary,
};
use rotorvib_io::{CsvCell, CsvTable, Matrix, MmSymmetry, format_matrix_market};
use rotorvib_results::{ResultWriter, WriteOptions};
use std::fmt::Write as _;
use std::fs;
use std::io::IsTerminal as _;
use std::path::{Path, PathBuf};

/// Format of the check report.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ReportFormat {
    /// check.txt, for reading.
    Text,
    /// check.csv (quantity,value), for scripts.
    Csv,
}

/// Arguments of `rotorvib cb`.
#[derive(Debug, Args)]
#[command(group(clap::ArgGroup::new("selection").required(true).multiple(false).args(["modes", "cutoff_hz"])))]
pub struct CbArgs {
    /// Stiffness matrix.
    #[arg(long = "k", value_name = "K", help = format!("Stiffness matrix: {}", rotorvib_io::matrix_source_help()))]
    k: String,
    /// Mass matrix.
    #[arg(long = "m", value_name = "M", help = format!("Mass matrix: {}", rotorvib_io::matrix_source_help()))]
    m: String,
    /// Viscous damping matrix of discrete dampers (N·s/m; NASTRAN's BAA), same rows as K and
    /// M; its reduction `TᵀCT` is written as c_reduced.mtx.
    #[arg(long = "c", value_name = "C", help = format!("Optional viscous damping matrix of the discrete dampers, same rows as K and M (written reduced as c_reduced.mtx): {}", rotorvib_io::matrix_source_help()))]
    c: Option<String>,
    /// DOF map CSV: one `grid,component` row per matrix row (component 1-6).
    #[arg(long, value_name = "MAP.csv")]
    dof_map: PathBuf,
    /// Boundary DOFs: a file of `grid components` lines (NASTRAN notation, `101 123456`), or
    /// the pairs themselves (`"101 123456, 205 123"`).
    #[arg(long, value_name = "LIST")]
    boundary: String,
    /// Number of fixed-interface modes kept.
    #[arg(long, value_name = "N")]
    modes: Option<usize>,
    /// Keep the fixed-interface modes up to this frequency, Hz.
    #[arg(long, value_name = "F")]
    cutoff_hz: Option<f64>,
    /// DOFs that get a residual vector (static correction), same notation as --boundary.
    #[arg(long, value_name = "LIST")]
    residual: Option<String>,
    /// Node coordinates CSV `id,x_m,y_m,z_m` (enables the rigid-body mass and effective mass
    /// checks).
    #[arg(long, value_name = "NODES.csv")]
    nodes: Option<PathBuf>,
    /// Rigid-body threshold of the reduced model's free-free check, Hz.
    #[arg(long, value_name = "HZ", default_value_t = 0.01)]
    rigid_threshold_hz: f64,
    /// Format of the check report.
    #[arg(long, value_enum, default_value_t = ReportFormat::Text)]
    report: ReportFormat,
    /// Output folder (replaced only if it is empty or was written by `rotorvib cb`).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
}

/// Reads a DOF list argument: a file of `grid components` lines, or the pairs inline.
fn read_dof_list(arg: &str, flag: &str) -> Result<Vec<Dof>> {
    let p = Path::new(arg);
    if p.is_file() {
        let text = fs::read_to_string(p).with_context(|| format!("cannot read {}", p.display()))?;
        parse_boundary(&text).map_err(|e| anyhow!("{}: {e}", p.display()))
    } else {
        let looks_like_path = arg.contains(['/', '\\']) || arg.ends_with(".txt");
        if looks_like_path {
            bail!(
                "{flag}: {arg} does not exist (give a file of `grid components` lines or the pairs themselves)"
            );
        }
        parse_boundary(arg).map_err(|e| match e {
            rotorvib_cms::CmsError::Parse { reason, .. } => anyhow!("{flag} `{arg}`: {reason}"),
            other => anyhow!("{flag} `{arg}`: {other}"),
        })
    }
}

/// Reads `id,x_m,y_m,z_m` rows (an optional header whose first field is `id`; `#` comments).
fn read_nodes(path: &Path) -> Result<Vec<Node>> {
    let text =
        fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut nodes = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        if nodes.is_empty() && f[0].eq_ignore_ascii_case("id") {
            continue;
        }
        let bad = |why: String| anyhow!("{}:{}: {why}", path.display(), i + 1);
        if f.len() != 4 {
            return Err(bad(format!(
                "expected 4 fields id,x_m,y_m,z_m, found {}",
                f.len()
            )));
        }
        let id: u64 = f[0]
            .parse()
            .map_err(|_| bad(format!("`{}` is not a node id", f[0])))?;
        let mut x = [0.0; 3];
        for a in 0..3 {
            x[a] = f[a + 1]
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(format!("`{}` is not a finite coordinate", f[a + 1])))?;
        }
        nodes.push(Node::new(id, x));
    }
    if nodes.is_empty() {
        bail!("{}: no nodes", path.display());
    }
    Ok(nodes)
}

/// Fails early when `out` exists and is neither empty nor a folder written by `rotorvib cb`.
/// How `cb` writes its folder: the result writer's rules (a folder written by rotorvib, an
/// empty folder or a new one; the inputs outside it).
fn write_options(args: &CbArgs) -> WriteOptions {
    let mut inputs = vec![args.dof_map.clone()];
    inputs.extend(args.nodes.clone());
    for spec in [Some(&args.k), Some(&args.m), args.c.as_ref()]
        .into_iter()
        .flatten()
    {
        // `FILE` or `FILE:NAME` (a matrix of a multi-matrix file).
        inputs.push(PathBuf::from(spec));
        if let Some((file, _)) = spec.rsplit_once(':') {
            inputs.push(PathBuf::from(file));
        }
    }
    WriteOptions {
        force: false,
        inputs,
        title: format!("rotorvib {} cb reduction", env!("CARGO_PKG_VERSION")),
    }
}

/// Writes every file into a temporary folder beside `out`, then puts them in place.
fn write_folder(args: &CbArgs, files: &[(String, String)]) -> Result<()> {
    let out = &args.out;
    let mut w = ResultWriter::begin(out, write_options(args), &|| {
        eprintln!("waiting: another rotorvib run is writing {}", out.display())
    })?;
    for (name, text) in files {
        w.write(name, text.as_bytes())?;
    }
    w.commit()?;
    Ok(())
}

fn coord_cells(c: &Coord) -> Vec<CsvCell> {
    match c {
        Coord::Physical(d) => vec![
            CsvCell::Text("dof".into()),
            CsvCell::Int(d.grid as i64),
            CsvCell::Int(i64::from(d.component)),
            CsvCell::Int(0),
        ],
        Coord::Modal(i) => vec![
            CsvCell::Text("mode".into()),
            CsvCell::Int(0),
            CsvCell::Int(0),
            CsvCell::Int(*i as i64 + 1),
        ],
        Coord::Residual(i) => vec![
            CsvCell::Text("residual".into()),
            CsvCell::Int(0),
            CsvCell::Int(0),
            CsvCell::Int(*i as i64 + 1),
        ],
    }
}

fn coords_table(coords: &[Coord]) -> CsvTable {
    let mut t = CsvTable::new(["index", "kind", "grid", "component", "number"]);
    for (i, c) in coords.iter().enumerate() {
        let mut row = vec![CsvCell::Int(i as i64 + 1)];
        row.extend(coord_cells(c));
        t.rows.push(row);
    }
    t
}

fn mtx(m: &Mat<f64>, sym: MmSymmetry, name: &Path) -> Result<String> {
    Ok(format_matrix_market(&Matrix::Real(m.clone()), sym, name)?)
}

/// `(quantity, value)` pairs of the check report.
fn check_items(cb: &CbResult, stats: Option<&SparseCbStats>) -> Vec<(String, String)> {
    let mut v: Vec<(String, String)> = Vec::new();
    let c = &cb.check;
    let rep = cb.reduced.report();
    v.push(("component_dofs".into(), cb.full_coords.len().to_string()));
    match stats {
        None => v.push((
            "solver".into(),
            format!("dense (at most {DENSE_CB_MAX_DOFS} dofs): every fixed-interface mode"),
        )),
        Some(s) => {
            v.push((
                "solver".into(),
                "sparse: AMD Cholesky of K_ii, shift-invert block Lanczos, Sturm check".into(),
            ));
            v.push(("interior_dofs".into(), s.n_interior.to_string()));
            v.push(("nnz_kii_lower".into(), s.nnz_interior.to_string()));
            v.push(("nnz_factor".into(), s.nnz_factor.to_string()));
            v.push(("lanczos_basis".into(), s.lanczos_dim.to_string()));
            v.push(("lanczos_block_solves".into(), s.lanczos_solves.to_string()));
            v.push(("sturm_shift_hz".into(), s.sturm_shift_hz.to_string()));
            v.push((
                "sturm_count".into(),
                format!(
                    "{} (modes below the shift; {} found, {} check(s))",
                    s.sturm_count,
                    cb.fixed_interface_freq_hz.len(),
                    s.sturm_checks
                ),
            ));
            v.push((
                "max_mode_residual".into(),
                format!("{:e}", s.max_mode_residual),
            ));
        }
    }
    v.push(("reduced_coords".into(), cb.reduced.n_coords().to_string()));
    v.push((
        "damping_matrix".into(),
        if cb.reduced.c().is_some() {
            "discrete dampers: C reduced as T^T C T (c_reduced.mtx)".into()
        } else {
            "none".into()
        },
    ));
    v.push(("fixed_interface_modes_kept".into(), cb.n_modes.to_string()));
    v.push((
        "residual_vectors".into(),
        cb.residual_freq_hz.len().to_string(),
    ));
    v.push(("removed_dofs".into(), join_dofs(&rep.removed)));
    v.push(("massless_dofs".into(), join_dofs(&rep.massless)));
    v.push(("k_asymmetry".into(), format!("{:e}", rep.k_asymmetry)));
    v.push(("m_asymmetry".into(), format!("{:e}", rep.m_asymmetry)));
    let opt = |x: Option<f64>| {
        x.map_or("n/a (no node coordinates)".to_string(), |x| {
            format!("{x:e}")
        })
    };
    if let Some(p) = c.ref_point_m {
        v.push(("ref_point_m".into(), format!("{} {} {}", p[0], p[1], p[2])));
    }
    let mass = |prefix: &str, m: &Option<MassProperties>, v: &mut Vec<(String, String)>| {
        if let Some(m) = m {
            v.push((format!("{prefix}_mass_kg"), m.mass_kg.to_string()));
            v.push((
                format!("{prefix}_cg_m"),
                format!("{} {} {}", m.cg_m[0], m.cg_m[1], m.cg_m[2]),
            ));
            let i = m.inertia_cg_kg_m2;
            v.push((
                format!("{prefix}_inertia_cg_kg_m2"),
                format!(
                    "{} {} {} {} {} {}",
                    i[0][0], i[1][1], i[2][2], i[0][1], i[0][2], i[1][2]
                ),
            ));
        }
    };
    mass("full", &c.full_mass, &mut v);
    mass("reduced", &c.reduced_mass, &mut v);
    v.push(("rigid_mass_rel_error".into(), opt(c.rigid_mass_rel_error)));
    v.push((
        "reduced_rigid_body_residual".into(),
        opt(c.reduced_rigid_body_residual),
    ));
    v.push((
        "reduced_rigid_modes".into(),
        c.reduced_rigid_modes.to_string(),
    ));
    v.push((
        "fixed_base_freq_hz".into(),
        c.fixed_base_freq_hz
            .iter()
            .map(|f| f.to_string())
            .collect::<Vec<_>>()
            .join(" "),
    ));
    v.push((
        "reduced_free_freq_hz".into(),
        c.reduced_free_freq_hz
            .iter()
            .map(|f| f.to_string())
            .collect::<Vec<_>>()
            .join(" "),
    ));
    for (i, n) in c.notes.iter().enumerate() {
        v.push((format!("note_{}", i + 1), n.clone()));
    }
    v
}

fn join_dofs(d: &[Dof]) -> String {
    if d.is_empty() {
        "none".into()
    } else {
        d.iter()
            .map(|x| x.to_string())
            .collect::<Vec<_>>()
            .join(" ")
    }
}

fn check_text(cb: &CbResult, stats: Option<&SparseCbStats>, args: &CbArgs) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Craig-Bampton reduction of K = {}, M = {}",
        args.k, args.m
    );
    for (k, v) in check_items(cb, stats) {
        let _ = writeln!(s, "{k:<30} {v}");
    }
    let _ = writeln!(
        s,
        "\nEffective modal mass about ref_point_m (fraction / cumulative fraction):"
    );
    let _ = writeln!(
        s,
        "{:<20} {:>12} tx ty tz rx ry rz",
        "coordinate", "freq_hz"
    );
    for r in &cb.check.effective_mass {
        let _ = write!(s, "{:<20} {:>12.6}", r.coord.to_string(), r.freq_hz);
        for j in 0..6 {
            let _ = write!(s, " {:.4}/{:.4}", r.fraction[j], r.cumulative_fraction[j]);
        }
        s.push('\n');
    }
    if cb.check.effective_mass.is_empty() {
        let _ = writeln!(s, "(none: node coordinates are needed, see --nodes)");
    }
    s
}

/// Reads a real matrix reference (rotorvib-io's `MatrixSource`: `file.mtx`, `file.op4:NAME`,
/// `file.mat:NAME`) as a sparse matrix.
fn read_sparse_source(spec: &str) -> Result<SparseColMat<usize, f64>> {
    Ok(rotorvib_io::MatrixSource::parse(spec)?.read_sparse_real()?)
}

/// One progress bar per stage of the sparse reduction, on stderr, only on a terminal.
struct StageBars {
    bar: Option<ProgressBar>,
    stage: Option<CbStage>,
    terminal: bool,
}

impl StageBars {
    fn new() -> Self {
        Self {
            bar: None,
            stage: None,
            terminal: std::io::stderr().is_terminal(),
        }
    }

    fn report(&mut self, stage: CbStage, done: usize, total: usize) {
        if !self.terminal {
            return;
        }
        if self.stage != Some(stage) {
            if let Some(b) = self.bar.take() {
                b.finish();
            }
            let b = ProgressBar::with_draw_target(Some(total as u64), ProgressDrawTarget::stderr());
            if let Ok(style) =
                ProgressStyle::with_template("{msg:18} [{bar:30}] {pos}/{len} {elapsed_precise}")
            {
                b.set_style(style.progress_chars("=> "));
            }
            b.set_message(stage.to_string());
            b.enable_steady_tick(std::time::Duration::from_millis(200));
            self.bar = Some(b);
            self.stage = Some(stage);
        }
        if let Some(b) = &self.bar {
            b.set_length(total as u64);
            b.set_position(done as u64);
        }
    }

    fn finish(&mut self) {
        if let Some(b) = self.bar.take() {
            b.finish();
        }
    }
}

/// Runs `rotorvib cb`.
///
/// # Errors
/// A bad argument or input file (named, with its line), a reduction that fails (a boundary
/// that does not hold the interior, more modes than the interior has), or an output folder
/// that cannot be written or is not ours; nothing is written then.
pub fn run(args: &CbArgs) -> Result<()> {
    ResultWriter::precheck(&args.out, &write_options(args))?;
    let modes = match (args.modes, args.cutoff_hz) {
        (Some(n), None) => ModeSelection::Count(n),
        (None, Some(f)) if f.is_finite() && f > 0.0 => ModeSelection::CutoffHz(f),
        (None, Some(f)) => bail!("--cutoff-hz must be positive and finite, got {f}"),
        _ => bail!("give --modes N or --cutoff-hz F"),
    };
    if !(args.rigid_threshold_hz.is_finite() && args.rigid_threshold_hz > 0.0) {
        bail!(
            "--rigid-threshold-hz must be positive and finite, got {}",
            args.rigid_threshold_hz
        );
    }
    let cwd = Path::new("");
    let k = read_sparse_source(&args.k).map_err(|e| anyhow!("--k: {e}"))?;
    let m = read_sparse_source(&args.m).map_err(|e| anyhow!("--m: {e}"))?;
    let c = match &args.c {
        Some(spec) => Some(read_sparse_source(spec).map_err(|e| anyhow!("--c: {e}"))?),
        None => None,
    };
    let dofs = read_dof_map_source(&args.dof_map.to_string_lossy(), cwd)
        .map_err(|e| anyhow!("--dof-map: {e}"))?;
    let boundary = read_dof_list(&args.boundary, "--boundary")?;
    if boundary.is_empty() {
        bail!("--boundary: no dofs given");
    }
    let residual_dofs = match &args.residual {
        Some(r) => read_dof_list(r, "--residual")?,
        None => Vec::new(),
    };
    let nodes = match &args.nodes {
        Some(p) => read_nodes(p)?,
        None => Vec::new(),
    };
    let cfg = CbConfig {
        boundary,
        modes,
        residual_dofs,
        rigid_threshold_hz: args.rigid_threshold_hz,
    };
    let name = args
        .k
        .rsplit(['/', '\\'])
        .next()
        .unwrap_or("component")
        .to_string();
    let reduce = || -> std::result::Result<_, rotorvib_cms::CmsError> {
        let c = SparseComponent::from_matrices_with_damping(&name, k, m, c, dofs, &nodes)?;
        let mut bars = StageBars::new();
        let r = craig_bampton_auto(&c, &cfg, &mut |stage, done, total| {
            bars.report(stage, done, total)
        });
        bars.finish();
        r
    };
    let with_c = args
        .c
        .as_ref()
        .map_or_else(String::new, |c| format!(", C = {c}"));
    let (cb, stats) = reduce()
        .map_err(|e| anyhow!("reduction of K = {}, M = {}{with_c}: {e}", args.k, args.m))?;

    let mut files: Vec<(String, String)> = Vec::new();
    let p = |n: &str| args.out.join(n);
    files.push((
        "k_reduced.mtx".into(),
        mtx(cb.reduced.k(), MmSymmetry::Symmetric, &p("k_reduced.mtx"))?,
    ));
    files.push((
        "m_reduced.mtx".into(),
        mtx(cb.reduced.m(), MmSymmetry::Symmetric, &p("m_reduced.mtx"))?,
    ));
    if let Some(c) = cb.reduced.c() {
        files.push((
            "c_reduced.mtx".into(),
            mtx(c, MmSymmetry::Symmetric, &p("c_reduced.mtx"))?,
        ));
    }
    files.push((
        "transformation.mtx".into(),
        mtx(
            &cb.transformation,
            MmSymmetry::General,
            &p("transformation.mtx"),
        )?,
    ));
    files.push((
        "reduced_coords.csv".into(),
        coords_table(cb.reduced.coords()).to_csv_string(&p("reduced_coords.csv"))?,
    ));
    files.push((
        "full_coords.csv".into(),
        coords_table(&cb.full_coords).to_csv_string(&p("full_coords.csv"))?,
    ));
    let mut freq = CsvTable::new(["index", "freq_hz", "omega_rad_s", "kept"]);
    for (i, f) in cb.fixed_interface_freq_hz.iter().enumerate() {
        freq.rows.push(vec![
            CsvCell::Int(i as i64 + 1),
            CsvCell::Real(*f),
            CsvCell::Real(2.0 * std::f64::consts::PI * f),
            CsvCell::Int(i64::from(i < cb.n_modes)),
        ]);
    }
    files.push((
        "fixed_interface_freq.csv".into(),
        freq.to_csv_string(&p("fixed_interface_freq.csv"))?,
    ));
    let mut eff = CsvTable::new([
        "coord", "freq_hz", "m_tx", "m_ty", "m_tz", "m_rx", "m_ry", "m_rz", "frac_tx", "frac_ty",
        "frac_tz", "frac_rx", "frac_ry", "frac_rz", "cum_tx", "cum_ty", "cum_tz", "cum_rx",
        "cum_ry", "cum_rz",
    ]);
    for r in &cb.check.effective_mass {
        let mut row = vec![CsvCell::Text(r.coord.to_string()), CsvCell::Real(r.freq_hz)];
        row.extend(r.effective_mass.iter().map(|x| CsvCell::Real(*x)));
        row.extend(r.fraction.iter().map(|x| CsvCell::Real(*x)));
        row.extend(r.cumulative_fraction.iter().map(|x| CsvCell::Real(*x)));
        eff.rows.push(row);
    }
    files.push((
        "effective_mass.csv".into(),
        eff.to_csv_string(&p("effective_mass.csv"))?,
    ));
    match args.report {
        ReportFormat::Text => {
            files.push(("check.txt".into(), check_text(&cb, stats.as_ref(), args)))
        }
        ReportFormat::Csv => {
            let mut t = CsvTable::new(["quantity", "value"]);
            for (k, v) in check_items(&cb, stats.as_ref()) {
                t.rows.push(vec![CsvCell::Text(k), CsvCell::Text(v)]);
            }
            files.push(("check.csv".into(), t.to_csv_string(&p("check.csv"))?));
        }
    }
    write_folder(args, &files)?;
    crate::output::print(&format!(
        "reduced {} dofs to {} ({} boundary, {} modes up to {:.6} Hz, {} residual vectors); wrote {}\n",
        cb.full_coords.len(),
        cb.reduced.n_coords(),
        cfg.boundary.len(),
        cb.n_modes,
        cb.fixed_interface_freq_hz
            .get(cb.n_modes.saturating_sub(1))
            .copied()
            .unwrap_or(0.0),
        cb.residual_freq_hz.len(),
        args.out.display()
    ))
}
