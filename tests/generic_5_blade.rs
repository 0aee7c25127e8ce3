//! End-to-end tests of the embedded generic 5-blade helicopter (`scenarios/generic-5-blade.toml`,
//! docs/generic-helicopter.md, docs/examples.md): the model's mass and modes, the paper's
//! findings (§3.1–3.4) checked on `summary.json` and the DAVI sweep, and a golden file of the
//! key numbers.
//!
//! The scenario is run once per test binary (a `OnceLock`); every test reads that run.
//! Regenerate the golden file after an intended change with
//! `ROTORVIB_UPDATE_GOLDEN=1 cargo test --release --test generic_5_blade golden`.

use serde_json::{Value, json};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// Golden comparison: |got − want| ≤ REL·|want| + ABS.
const GOLDEN_REL: f64 = 1e-6;
const GOLDEN_ABS: f64 = 1e-9;

/// Wan–Schimmels body masses (paper Table 1), kg: the seated occupant is a fixture device,
/// not part of the structure.
const WAN_SCHIMMELS_MASS_KG: f64 = 36.0 + 5.5 + 15.0 + 4.17;

const MSA_SET: &str = "msa1+msa2+msa3+msa4";
const MSA_MVA_SET: &str = "msa1+msa2+msa3+msa4+mva";

struct Run {
    _dir: tempfile::TempDir,
    out: PathBuf,
    summary: Value,
    elapsed: Duration,
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn run() -> &'static Run {
    static RUN: OnceLock<Run> = OnceLock::new();
    RUN.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("results");
        let scenario = root().join("scenarios/generic-5-blade.toml");
        let t0 = Instant::now();
        let o = Command::new(env!("CARGO_BIN_EXE_rotorvib"))
            .arg("run")
            .arg(&scenario)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        let elapsed = t0.elapsed();
        assert!(
            o.status.success(),
            "rotorvib run generic-5-blade failed:\n{}",
            String::from_utf8_lossy(&o.stderr)
        );
        let summary =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        Run {
            _dir: dir,
            out,
            summary,
            elapsed,
        }
    })
}

fn analysis<'a>(s: &'a Value, name: &str) -> &'a Value {
    s["analyses"]
        .as_array()
        .unwrap()
        .iter()
        .find(|a| a["name"] == name)
        .unwrap_or_else(|| panic!("analysis '{name}' missing from summary.json"))
}

fn devices_label(r: &Value) -> String {
    r["devices"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| d.as_str().unwrap())
        .collect::<Vec<_>>()
        .join("+")
}

fn record<'a>(s: &'a Value, load_case: &str, devices: &str) -> &'a Value {
    analysis(s, "nb-response")["records"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["load_case"] == load_case && devices_label(r) == devices)
        .unwrap_or_else(|| panic!("no nb-response record for {load_case} / {devices}"))
}

/// (channel, axis, nominal, ratio) of every sensor of a record.
fn sensors(r: &Value) -> Vec<(String, String, f64, f64)> {
    r["sensors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| {
            (
                x["channel"].as_str().unwrap().to_string(),
                x["axis"].as_str().unwrap().to_string(),
                x["nominal"].as_f64().unwrap(),
                x["ratio"].as_f64().unwrap(),
            )
        })
        .collect()
}

/// The ten floor points (two cockpit, eight cabin), three axes each.
fn performance_channels() -> Vec<String> {
    let points = ["ckpt1", "ckpt2"]
        .into_iter()
        .map(String::from)
        .chain((1..=8).map(|i| format!("cab{i}")));
    points
        .flat_map(|p| ["x", "y", "z"].map(|a| format!("{p}.a{a}")))
        .collect()
}

/// One complex sweep value (re, im) at a frequency, Hz.
type Point = (f64, (f64, f64));

/// A sweep table keyed by (devices, channel).
type Sweep = HashMap<(String, String), Vec<Point>>;

/// The davi-sweep table: (devices, channel) → [(freq_hz, complex value)].
fn sweep() -> Sweep {
    let mut rdr = csv::Reader::from_path(run().out.join("davi-sweep.csv")).unwrap();
    let mut m: Sweep = HashMap::new();
    for rec in rdr.records() {
        let rec = rec.unwrap();
        let f: f64 = rec[2].parse().unwrap();
        let re: f64 = rec[4].parse().unwrap();
        let im: f64 = rec[5].parse().unwrap();
        m.entry((rec[1].to_string(), rec[3].to_string()))
            .or_default()
            .push((f, (re, im)));
    }
    m
}

fn cabs((a, b): (f64, f64)) -> f64 {
    a.hypot(b)
}

fn cdiv((a, b): (f64, f64), (c, d): (f64, f64)) -> (f64, f64) {
    let n = c * c + d * d;
    ((a * c + b * d) / n, (b * c - a * d) / n)
}

#[test]
fn scenario_runs_at_25_hz_well_within_a_minute() {
    let r = run();
    let rotor = &r.summary["rotor"];
    assert_eq!(rotor["blades"], 5);
    assert_eq!(rotor["nb_per_rev_hz"].as_f64().unwrap(), 25.0);
    let omega = rotor["omega_rad_s"].as_f64().unwrap();
    assert!(
        (omega - 10.0 * std::f64::consts::PI).abs() < 1e-12,
        "{omega}"
    );
    // The README promises under a minute on a 2-core machine (typically well under a second).
    assert!(r.elapsed < Duration::from_secs(60), "{:?}", r.elapsed);
    for svg in [
        "nb-response-vertical.svg",
        "nb-response-in-plane.svg",
        "davi-sweep-vertical.svg",
    ] {
        assert!(r.out.join(svg).is_file(), "{svg} not written");
    }
}

#[test]
fn total_mass_is_6400_kg_with_the_crew_and_the_cg_is_under_the_mast() {
    use rotorvib_assembly::structure::{Reduction, build_system, load_structure};
    let file = root().join("scenarios/generic-5-blade/airframe.toml");
    let text = std::fs::read_to_string(&file).unwrap();
    let s = load_structure(&file, &text).unwrap();
    let sys = build_system(&s, Reduction::Full).unwrap();
    let mass = sys
        .check()
        .mass
        .expect("node geometry gives the mass properties");
    let total = mass.mass_kg + 2.0 * WAN_SCHIMMELS_MASS_KG;
    assert!(
        (total - 6400.0).abs() < 0.01 * 6400.0,
        "structure {} kg + occupants = {total} kg, expected 6400 kg ± 1 %",
        mass.mass_kg
    );
    // Hover trim: the structure's CG lies within 0.1 m of the mast axis (x = 4.15 m, y = 0).
    let [cx, cy, _] = mass.cg_m;
    assert!((cx - 4.15).abs() < 0.1, "cg x = {cx} m");
    assert!(cy.abs() < 0.05, "cg y = {cy} m");
}

/// Modes of the full model from the result's modes table: (freq_hz, description).
fn full_modes() -> Vec<(f64, String)> {
    let mut rdr = csv::Reader::from_path(run().out.join("modes.csv")).unwrap();
    rdr.records()
        .map(|r| r.unwrap())
        .filter(|r| &r[0] == "full" && !r[3].starts_with("rigid:"))
        .map(|r| (r[2].parse().unwrap(), r[3].to_string()))
        .collect()
}

#[test]
fn airframe_modes_sit_where_the_issue_puts_them() {
    let s = &run().summary;
    let models = &analysis(s, "modes")["modes"]["models"];
    assert_eq!(models[0]["model"], "full");
    assert_eq!(
        models[0]["n_rigid"], 6,
        "a free-free helicopter has six rigid-body modes"
    );
    let modes = full_modes();
    // At least one elastic mode within ±20 % of N_b/rev.
    assert!(
        modes.iter().any(|(f, _)| (20.0..=30.0).contains(f)),
        "no elastic mode within 25 Hz ± 20 %: {modes:?}"
    );
    // First lateral (ty), vertical (tz) bending and torsion (rx) of the airframe below 25 Hz.
    for (dof, what) in [("ty", "lateral"), ("tz", "vertical"), ("rx", "torsion")] {
        let first = modes
            .iter()
            .find(|(_, d)| d.starts_with(dof) && d.contains("airframe"))
            .unwrap_or_else(|| panic!("no {what} airframe mode"));
        assert!(
            first.0 < 25.0,
            "first {what} mode at {} Hz ({})",
            first.0,
            first.1
        );
    }
}

#[test]
fn the_reduced_plant_keeps_the_full_modes_to_50_hz() {
    // Elastic poles of the nominal plant (the Craig–Bampton reduced airframe) against the full
    // model: every full mode up to 50 Hz is matched within 1.5 % (Rayleigh–Ritz: from above).
    let mut rdr = csv::Reader::from_path(run().out.join("poles.csv")).unwrap();
    let mut plant: Vec<f64> = rdr
        .records()
        .map(|r| r.unwrap())
        .filter(|r| &r[4] != "rigid-body" && r[1].parse::<f64>().unwrap() > 0.0)
        .map(|r| r[2].parse().unwrap())
        .collect();
    plant.sort_by(f64::total_cmp);
    for (i, (f, d)) in full_modes()
        .iter()
        .take_while(|(f, _)| *f < 50.0)
        .enumerate()
    {
        let p = plant[i];
        assert!(
            p >= f * (1.0 - 1e-6) && p <= f * 1.015,
            "mode {} ({d}): full {f} Hz, plant {p} Hz",
            i + 1
        );
    }
}

#[test]
fn every_configuration_is_stable() {
    let s = &run().summary;
    let records = analysis(s, "nb-response")["records"].as_array().unwrap();
    // Two load cases, each with the nominal comparison of every device set of the scenario.
    assert!(records.len() >= 2, "{} records", records.len());
    for r in records {
        assert_eq!(
            r["stability"]["stable"],
            true,
            "{} / {}",
            r["load_case"],
            devices_label(r)
        );
    }
}

#[test]
fn the_performance_sensors_are_ten_points_times_three_axes() {
    let s = &run().summary;
    let names: Vec<String> = sensors(record(s, "vertical", MSA_SET))
        .into_iter()
        .map(|x| x.0)
        .collect();
    assert_eq!(names, performance_channels());
}

/// Paper §3.1, Fig. 5: the MSA on the struts, vertical hub force.
#[test]
fn finding_msa_reduces_every_component_at_every_sensor_for_the_vertical_load() {
    let r = record(&run().summary, "vertical", MSA_SET);
    let mut vertical = Vec::new();
    let mut in_plane = Vec::new();
    for (ch, axis, _, ratio) in sensors(r) {
        assert!(ratio < 1.0, "MSA, vertical load: {ch} ratio {ratio} ≥ 1");
        if axis == "z" {
            vertical.push(ratio);
        } else {
            in_plane.push(ratio);
        }
    }
    // "with better scores in the vertical direction"
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    assert!(
        mean(&vertical) < mean(&in_plane),
        "mean vertical ratio {} vs in-plane {}",
        mean(&vertical),
        mean(&in_plane)
    );
    assert!(
        r["pi_percent"].as_f64().unwrap() < -90.0,
        "{}",
        r["pi_percent"]
    );
}

/// Paper §3.2, Figs. 9–12: the DAVI under the pilot seat.
#[test]
fn finding_davi_antiresonance_at_25_hz_seat_below_10_percent_of_the_floor() {
    let sw = sweep();
    let at = |dev: &str, ch: &str| -> Point {
        *sw[&(dev.to_string(), ch.to_string())]
            .iter()
            .min_by(|a, b| (a.0 - 25.0).abs().total_cmp(&(b.0 - 25.0).abs()))
            .unwrap()
    };
    let (f, seat) = at("davi", "seat1.az");
    let (_, floor) = at("davi", "ckpt1.az");
    assert!(
        (f - 25.0).abs() < 1e-9,
        "the sweep grid holds 25 Hz, got {f}"
    );
    let t = cabs(cdiv(seat, floor));
    // The seat support carries the plant's 2 % modal damping (docs/generic-helicopter.md).
    assert!(t <= 0.10, "DAVI: seat/floor at 25 Hz = {t}");
    let (_, seat0) = at("nominal", "seat1.az");
    let (_, floor0) = at("nominal", "ckpt1.az");
    let t0 = cabs(cdiv(seat0, floor0));
    assert!(t < 0.1 * t0, "DAVI {t} vs nominal {t0}");
}

#[test]
fn finding_davi_reduces_head_acceleration_over_25_hz_plus_minus_20_percent() {
    let sw = sweep();
    let key = |dev: &str, ch: &str| (dev.to_string(), ch.to_string());
    let ratio_ch = "pilot.head.az/ckpt1.az";
    let nominal = &sw[&key("nominal", ratio_ch)];
    let davi = &sw[&key("davi", ratio_ch)];
    let head0 = &sw[&key("nominal", "pilot.head.az")];
    let head = &sw[&key("davi", "pilot.head.az")];
    let mut in_band = 0;
    let mut raised_below = false;
    for i in 0..nominal.len() {
        let f = nominal[i].0;
        assert_eq!(f, davi[i].0);
        let (r0, r) = (cabs(nominal[i].1), cabs(davi[i].1));
        if (20.0..=30.0).contains(&f) {
            in_band += 1;
            assert!(r < r0, "head/floor at {f} Hz: DAVI {r} ≥ nominal {r0}");
            let (h0, h) = (cabs(head0[i].1), cabs(head[i].1));
            assert!(h < h0, "head at {f} Hz: DAVI {h} ≥ nominal {h0}");
        }
        if f < 20.0 && r > r0 {
            raised_below = true;
        }
    }
    assert!(in_band > 10, "{in_band} sweep points in 20–30 Hz");
    // Below the band the DAVI's lever mass raises the response (shown in docs/examples.md).
    assert!(
        raised_below,
        "the DAVI should raise head/floor somewhere below 20 Hz"
    );
}

/// Paper §3.3, Fig. 15: the MVA on the rotor head, in-plane hub force.
#[test]
fn finding_mva_reduces_the_in_plane_response_at_all_ten_sensors() {
    let r = record(&run().summary, "in-plane", "mva");
    for (ch, axis, _, ratio) in sensors(r) {
        if axis == "x" || axis == "y" {
            assert!(ratio < 1.0, "MVA, in-plane load: {ch} ratio {ratio} ≥ 1");
        }
    }
    assert!(
        r["pi_percent"].as_f64().unwrap() < -50.0,
        "{}",
        r["pi_percent"]
    );
}

/// Paper §3.4, Figs. 16–17: MSA and MVA together, vertical hub force: every component reduced.
#[test]
fn finding_msa_and_mva_reduce_every_component_for_the_vertical_load() {
    let r = record(&run().summary, "vertical", MSA_MVA_SET);
    let s = sensors(r);
    assert_eq!(s.len(), performance_channels().len());
    for (ch, _, _, ratio) in s {
        assert!(
            ratio < 1.0,
            "MSA+MVA, vertical load: {ch} ratio {ratio} ≥ 1"
        );
    }
}

/// Paper §3.4, in-plane hub force: every component reduced except one near-null channel. The
/// pilot-side cockpit floor's fore-aft acceleration (ckpt1.ax) is 1 % of the load case's largest
/// nominal amplitude: the fuselage's fore-aft motion and its yaw cancel there (ckpt2.ax, on the
/// other side, is six times larger); the devices shift that cancellation and its ratio exceeds 1.
/// docs/generic-helicopter.md reports this as the one place where the finding does not hold.
#[test]
fn finding_msa_and_mva_reduce_every_significant_component_for_the_in_plane_load() {
    let r = record(&run().summary, "in-plane", MSA_MVA_SET);
    let s = sensors(r);
    let largest = s.iter().map(|x| x.2).fold(0.0, f64::max);
    let raised: Vec<&str> = s
        .iter()
        .filter(|x| x.3 >= 1.0)
        .map(|x| x.0.as_str())
        .collect();
    assert_eq!(
        raised,
        ["ckpt1.ax"],
        "MSA+MVA, in-plane load: raised channels"
    );
    for (ch, _, nominal, ratio) in &s {
        if *ratio >= 1.0 {
            assert!(
                *nominal < 0.02 * largest,
                "{ch}: nominal {nominal} is not a near-null (largest {largest}), ratio {ratio}"
            );
        }
    }
    assert!(
        r["pi_percent"].as_f64().unwrap() < -50.0,
        "{}",
        r["pi_percent"]
    );
}

#[test]
fn the_tuned_beater_springs_start_from_eq_13_and_stay_near_it() {
    // Eq. 13 with the strut's own stiffness, k_b²/k_s + 2k_b = ω²m_b: the numerical optimum
    // differs by the deck's flexibility and the rest of the airframe, well under 1 %.
    let (ks, mb, w) = (8.0e7_f64, 5.0_f64, 50.0 * std::f64::consts::PI);
    let kb_eq13 = ks * (-1.0 + (1.0 + w * w * mb / ks).sqrt());
    let t = &analysis(&run().summary, "msa-tuning")["tuning"];
    for p in t["parameters"].as_array().unwrap() {
        let v = p["value"].as_f64().unwrap();
        assert!(
            (v / kb_eq13 - 1.0).abs() < 0.01,
            "{}: {v} vs eq. 13 {kb_eq13}",
            p["device"]
        );
    }
    let mva = &analysis(&run().summary, "mva-tuning")["tuning"]["parameters"][0];
    let k = mva["value"].as_f64().unwrap();
    let k_tuned = 20.0 * w * w;
    assert!(
        (k / k_tuned - 1.0).abs() < 0.02,
        "MVA {k} vs m ω² {k_tuned}"
    );
}

/// The four reading copies (one example each) give the main scenario's records exactly.
#[test]
fn the_per_example_scenarios_reproduce_the_main_run() {
    let main = &run().summary;
    for name in ["msa", "davi", "mva", "msa-mva"] {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("results");
        let scenario = root().join(format!("scenarios/generic-5-blade-{name}.toml"));
        let o = Command::new(env!("CARGO_BIN_EXE_rotorvib"))
            .arg("run")
            .arg(&scenario)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{}: {}",
            scenario.display(),
            String::from_utf8_lossy(&o.stderr)
        );
        let s: Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        let records = analysis(&s, "nb-response")["records"].as_array().unwrap();
        assert!(!records.is_empty(), "{name}: no records");
        for r in records {
            let lc = r["load_case"].as_str().unwrap();
            let m = record(main, lc, &devices_label(r));
            for key in ["j", "j0", "pi_percent"] {
                let (a, b) = (r[key].as_f64().unwrap(), m[key].as_f64().unwrap());
                assert!(
                    (a - b).abs() <= 1e-9 * b.abs(),
                    "{name}, {lc}, {}: {key} {a} vs main {b}",
                    devices_label(r)
                );
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Golden numbers

fn golden_of(s: &Value) -> Value {
    let records: Vec<Value> = analysis(s, "nb-response")["records"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            let ratios: serde_json::Map<String, Value> = sensors(r)
                .into_iter()
                .map(|(ch, _, _, ratio)| (ch, json!(ratio)))
                .collect();
            json!({
                "load_case": r["load_case"],
                "devices": devices_label(r),
                "j": r["j"],
                "j0": r["j0"],
                "pi_percent": r["pi_percent"],
                "ratios": ratios,
            })
        })
        .collect();
    let mut tuned = serde_json::Map::new();
    for name in ["msa-tuning", "mva-tuning"] {
        for p in analysis(s, name)["tuning"]["parameters"]
            .as_array()
            .unwrap()
        {
            let key = format!(
                "{}.{}",
                p["device"].as_str().unwrap(),
                p["name"].as_str().unwrap()
            );
            tuned.insert(key, p["value"].clone());
        }
    }
    json!({
        "scenario": "generic-5-blade",
        "tolerance": { "rel": GOLDEN_REL, "abs": GOLDEN_ABS },
        "records": records,
        "tuned": tuned,
    })
}

fn compare(path: &str, got: &Value, want: &Value, bad: &mut Vec<String>) {
    match (got, want) {
        (Value::Number(g), Value::Number(w)) => {
            let (g, w) = (g.as_f64().unwrap(), w.as_f64().unwrap());
            if (g - w).abs() > GOLDEN_REL * w.abs() + GOLDEN_ABS {
                bad.push(format!("{path}: got {g}, golden {w}"));
            }
        }
        (Value::Object(g), Value::Object(w)) => {
            for (k, wv) in w {
                match g.get(k) {
                    Some(gv) => compare(&format!("{path}.{k}"), gv, wv, bad),
                    None => bad.push(format!("{path}.{k}: missing")),
                }
            }
            for k in g.keys().filter(|k| !w.contains_key(*k)) {
                bad.push(format!("{path}.{k}: not in the golden file"));
            }
        }
        (Value::Array(g), Value::Array(w)) => {
            if g.len() != w.len() {
                bad.push(format!("{path}: {} entries, golden {}", g.len(), w.len()));
            }
            for (i, (gv, wv)) in g.iter().zip(w).enumerate() {
                compare(&format!("{path}[{i}]"), gv, wv, bad);
            }
        }
        (g, w) if g == w => {}
        (g, w) => bad.push(format!("{path}: got {g}, golden {w}")),
    }
}

#[test]
fn golden_summary_numbers() {
    let path = root().join("tests/data/golden/generic-5-blade.json");
    let got = golden_of(&run().summary);
    if std::env::var_os("ROTORVIB_UPDATE_GOLDEN").is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        let text = serde_json::to_string_pretty(&got).unwrap() + "\n";
        std::fs::write(&path, text).unwrap();
        return;
    }
    let want: Value = serde_json::from_str(
        &std::fs::read_to_string(&path)
            .unwrap_or_else(|e| panic!("{}: {e}", Path::new(&path).display())),
    )
    .unwrap();
    let mut bad = Vec::new();
    compare("golden", &got, &want, &mut bad);
    assert!(
        bad.is_empty(),
        "{} value(s) differ from {} (rel {GOLDEN_REL}, abs {GOLDEN_ABS}):\n{}",
        bad.len(),
        path.display(),
        bad.join("\n")
    );
}

/// Example 3's periodic variant: an anisotropic MVA (k_x, k_y = k₀ ∓ 5 %) on the rotor head is
/// closed by harmonic balance and judged by Floquet multipliers; the isotropic record of the same
/// analysis equals the main harmonic analysis' (the tuned value carries over).
#[test]
fn the_anisotropic_mva_variant_is_a_converged_stable_periodic_loop() {
    let s = &run().summary;
    let records = analysis(s, "mva-periodic")["records"].as_array().unwrap();
    for lc in ["vertical", "in-plane"] {
        let get = |set: &str| {
            records
                .iter()
                .find(|r| r["load_case"] == lc && devices_label(r) == set)
                .unwrap()
        };
        let (iso, aniso) = (get("mva"), get("mva-aniso"));
        assert_eq!(iso["j"], record(s, lc, "mva")["j"]);
        let hb = &aniso["harmonic_balance"];
        assert_eq!(hb["converged"], true, "{hb}");
        assert!(hb["harmonics"].as_u64().unwrap() >= 5, "{hb}");
        let st = &aniso["stability"];
        let mu = st["max_floquet_multiplier"].as_f64().unwrap();
        assert!(st["stable"] == true && mu < 1.0, "{st}");
        assert!(st["min_damping_ratio"].is_null());
        // The anisotropy is a small perturbation of the isotropic absorber at N_b/rev: the
        // response moves, but by less than the anisotropy itself.
        let (j_iso, j_an) = (iso["j"].as_f64().unwrap(), aniso["j"].as_f64().unwrap());
        let rel = (j_an - j_iso).abs() / j_iso;
        assert!(
            rel > 1e-6 && rel < 0.1,
            "{lc}: J {j_an} vs isotropic {j_iso}"
        );
    }
}
