//! The plots and UFF files of `rotorvib run` (docs/outputs.md): one run of the example scenario
//! into a temporary folder, then the SVG bar charts are checked against summary.json (bar count
//! and bar heights recovered from the SVG geometry) and the UFF-58 file against the sweep CSV.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The plots' first configuration colours (crates/cli/plots.rs `SET_COLOURS`), as SVG writes them.
const COLOURS: [&str; 3] = ["#1F77B4", "#D62728", "#2CA02C"];

fn run_example() -> (tempfile::TempDir, PathBuf) {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("example");
    let scenario = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios/example-plant.toml");
    let o = Command::new(env!("CARGO_BIN_EXE_rotorvib"))
        .arg("run")
        .arg(&scenario)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "rotorvib run failed:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // stderr is a pipe here: no progress bar, no escape codes.
    assert!(
        !o.stderr.contains(&0x1b) && !o.stdout.contains(&0x1b),
        "escape codes in the output of a non-terminal run"
    );
    (tmp, out)
}

/// `name="value"` of one tag.
fn attr<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let key = format!(" {name}=\"");
    let i = tag.find(&key)? + key.len();
    let j = tag[i..].find('"')?;
    Some(&tag[i..i + j])
}

/// The `<rect>` elements of an SVG: (y, height, fill) in document order.
fn rects(svg: &str) -> Vec<(f64, f64, String)> {
    svg.match_indices("<rect")
        .map(|(i, _)| {
            let end = svg[i..].find('>').unwrap();
            let tag = &svg[i..i + end];
            (
                attr(tag, "y").unwrap().parse().unwrap(),
                attr(tag, "height").unwrap().parse().unwrap(),
                attr(tag, "fill").unwrap().to_string(),
            )
        })
        .collect()
}

fn check_svg_text(svg: &str, file: &Path, words: &[&str]) {
    let head = svg.trim_start();
    assert!(
        head.starts_with("<svg") || head.starts_with("<?xml"),
        "{} does not start like an SVG document",
        file.display()
    );
    assert!(
        svg.trim_end().ends_with("</svg>"),
        "{} is cut short",
        file.display()
    );
    for w in words {
        assert!(svg.contains(w), "{} does not name `{w}`", file.display());
    }
}

/// Least-squares line h ≈ a + b·t; returns (a, b, max residual).
fn fit(t: &[f64], h: &[f64]) -> (f64, f64, f64) {
    let n = t.len() as f64;
    let (mt, mh) = (t.iter().sum::<f64>() / n, h.iter().sum::<f64>() / n);
    let sxy: f64 = t.iter().zip(h).map(|(x, y)| (x - mt) * (y - mh)).sum();
    let sxx: f64 = t.iter().map(|x| (x - mt) * (x - mt)).sum();
    let b = sxy / sxx;
    let a = mh - b * mt;
    let r = t
        .iter()
        .zip(h)
        .map(|(x, y)| (a + b * x - y).abs())
        .fold(0.0, f64::max);
    (a, b, r)
}

#[test]
fn plots_and_uff_files_match_the_summary_and_the_tables() {
    let (_tmp, out) = run_example();
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let analyses = summary["analyses"].as_array().unwrap();

    // Harmonic bar charts: one file per analysis and load case.
    let mut charts = 0;
    for a in analyses.iter().filter(|a| a["kind"] == "harmonic") {
        let records = a["records"].as_array().unwrap();
        let cases: BTreeSet<&str> = records
            .iter()
            .map(|r| r["load_case"].as_str().unwrap())
            .collect();
        for lc in cases {
            let rs: Vec<&serde_json::Value> =
                records.iter().filter(|r| r["load_case"] == lc).collect();
            let file = out.join(format!("{}-{lc}.svg", a["name"].as_str().unwrap()));
            let svg = std::fs::read_to_string(&file)
                .unwrap_or_else(|e| panic!("{}: {e}", file.display()));
            let sensors: Vec<&str> = rs[0]["sensors"]
                .as_array()
                .unwrap()
                .iter()
                .map(|s| s["channel"].as_str().unwrap())
                .collect();
            let sets: Vec<String> = rs
                .iter()
                .map(|r| {
                    let d: Vec<&str> = r["devices"]
                        .as_array()
                        .unwrap()
                        .iter()
                        .map(|d| d.as_str().unwrap())
                        .collect();
                    d.join("+")
                })
                .collect();
            let mut words: Vec<&str> = sensors.clone();
            words.extend(sets.iter().map(String::as_str));
            check_svg_text(&svg, &file, &words);
            assert!(rs.len() <= COLOURS.len(), "test covers three sets at most");

            // Every sensor of the example has axis z: the chart order is the sensor order.
            assert!(
                rs[0]["sensors"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .all(|s| s["axis"] == "z")
            );
            let all = rects(&svg);
            let mut ratios = Vec::new();
            let mut heights = Vec::new();
            let mut bottoms = Vec::new();
            for (k, r) in rs.iter().enumerate() {
                let bars: Vec<&(f64, f64, String)> =
                    all.iter().filter(|(_, _, f)| f == COLOURS[k]).collect();
                // One bar per sensor, plus the legend's swatch.
                assert_eq!(
                    bars.len(),
                    sensors.len() + 1,
                    "{}: set {}",
                    file.display(),
                    sets[k]
                );
                for (s, bar) in r["sensors"].as_array().unwrap().iter().zip(&bars) {
                    ratios.push(s["ratio"].as_f64().unwrap());
                    heights.push(bar.1);
                    bottoms.push(bar.0 + bar.1);
                }
            }
            // All bars stand on one baseline.
            let (b_lo, b_hi) = bottoms
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), b| {
                    (l.min(*b), h.max(*b))
                });
            assert!(
                b_hi - b_lo <= 1.0,
                "{}: bars on different baselines",
                file.display()
            );
            // Heights are affine in the ratio (linear axis, through zero) or in its logarithm.
            let (lo, hi) = ratios
                .iter()
                .fold((f64::INFINITY, 0.0f64), |(l, h), r| (l.min(*r), h.max(*r)));
            let log = hi / lo > 10.0;
            let t: Vec<f64> = if log {
                ratios.iter().map(|r| r.ln()).collect()
            } else {
                ratios.clone()
            };
            let (a0, b, resid) = fit(&t, &heights);
            assert!(
                b > 0.0,
                "{}: taller bars for smaller ratios",
                file.display()
            );
            assert!(
                resid <= 1.5,
                "{}: bar heights {heights:?} are not consistent with ratios {ratios:?} (residual {resid} px)",
                file.display()
            );
            if !log {
                // A linear axis starts at zero: h = b·ratio.
                assert!(
                    a0.abs() <= 1.5,
                    "{}: linear bars do not start at zero ({a0} px)",
                    file.display()
                );
            }
            charts += 1;
        }
    }
    assert_eq!(
        charts, 2,
        "the example has two harmonic analyses of one load case"
    );

    // Sweeps: the curves' SVG and the UFF-58 file.
    let sweeps: Vec<&serde_json::Value> =
        analyses.iter().filter(|a| a["kind"] == "sweep").collect();
    assert_eq!(sweeps.len(), 1);
    let name = sweeps[0]["name"].as_str().unwrap();
    let svg_file = out.join(format!("{name}-vertical-hub.svg"));
    let svg = std::fs::read_to_string(&svg_file).unwrap();
    check_svg_text(
        &svg,
        &svg_file,
        &[
            "cockpit.az",
            "seat.az",
            "nominal",
            "msa",
            "davi",
            "msa+davi",
        ],
    );

    // CSV rows keyed by (load case, devices, channel): frequency, re, im in file order.
    let mut csv_rows: BTreeMap<(String, String, String), Vec<[f64; 3]>> = BTreeMap::new();
    let mut rdr = csv::Reader::from_path(out.join(format!("{name}.csv"))).unwrap();
    for row in rdr.records() {
        let row = row.unwrap();
        let num = |i: usize| row[i].parse::<f64>().unwrap();
        csv_rows
            .entry((row[0].to_string(), row[1].to_string(), row[3].to_string()))
            .or_default()
            .push([num(2), num(4), num(5)]);
    }
    let uff = rotorvib_io::read_uff58(out.join(format!("{name}.uff"))).unwrap();
    assert_eq!(
        uff.len(),
        csv_rows.len(),
        "one UFF record per configuration, load case and channel"
    );
    let mut seen = BTreeSet::new();
    let mut worst_f = 0.0f64;
    let mut worst_v = 0.0f64;
    for rec in &uff {
        let field = |k: usize, prefix: &str| {
            rec.id_lines[k]
                .trim_end()
                .strip_prefix(prefix)
                .unwrap_or_else(|| panic!("ID line {} `{}`", k + 1, rec.id_lines[k]))
                .to_string()
        };
        let key = (
            field(3, "load case "),
            field(2, "devices "),
            field(1, "channel "),
        );
        let rows = csv_rows
            .get(&key)
            .unwrap_or_else(|| panic!("UFF record {key:?} not in the CSV"));
        assert!(seen.insert(key.clone()), "UFF record {key:?} twice");
        assert_eq!(rec.values.len(), rows.len());
        assert_eq!(rec.abscissa.units.trim(), "Hz");
        // `a/b` channels are ratios (normalize_by), dimensionless; plain `.az` ones accelerations.
        if key.2.contains('/') {
            assert_ne!(
                rec.ordinate.data_type, 12,
                "{key:?}: a ratio is not an acceleration"
            );
        } else if key.2.ends_with(".az") {
            assert_eq!(
                rec.ordinate.data_type, 12,
                "{key:?}: accelerations are type 12"
            );
            assert_eq!(rec.response_direction, rotorvib_io::UffDirection::PLUS_Z);
        }
        let scale = rows.iter().map(|r| r[1].hypot(r[2])).fold(0.0, f64::max);
        for (k, r) in rows.iter().enumerate() {
            // The abscissa has 6 significant digits (E13.5), the ordinates 13 (E20.12).
            worst_f = worst_f.max((rec.freq_hz[k] - r[0]).abs() / r[0]);
            let dv = (rec.values[k].re - r[1]).hypot(rec.values[k].im - r[2]) / scale;
            worst_v = worst_v.max(dv);
        }
    }
    assert!(
        worst_f <= 5e-6,
        "UFF frequencies off by {worst_f:e} (relative)"
    );
    assert!(
        worst_v <= 1e-11,
        "UFF values off by {worst_v:e} (relative to the curve's peak)"
    );
}
