//! Design studies (the `study` analysis, `rotorvib run --shard`, `rotorvib merge`) on the
//! two-mass chain of tests/data/scenarios/study.toml: rows independent of threads and splits,
//! the draws' distributions, structural samples against a fresh build of the changed structure,
//! re-tuning, the grid's levels, and shards merged into the folder a whole run writes.

use rotorvib_assembly::study::{StudyRow, inverse_normal_cdf, run_study_samples, study_plan};
use rotorvib_assembly::{Model, RunOptions, load_scenario};
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn scenario_path() -> PathBuf {
    root().join("tests/data/scenarios/study.toml")
}

fn model() -> Model {
    let p = scenario_path();
    load_scenario(&p, &std::fs::read_to_string(&p).unwrap()).unwrap()
}

#[test]
fn rows_do_not_depend_on_threads_or_on_the_split() {
    let m = model();
    let plan = study_plan(&m, "tolerances").unwrap();
    assert_eq!(plan.samples(), 16);
    assert_eq!(plan.analysis(), "nb");
    assert_eq!(
        plan.parameter_names(),
        [
            "device.tma.stiffness_n_per_m",
            "structure.pair.bushing.2.stiffness_factor",
            "structure.pair.mass.*.mass_factor",
            "rotor.rpm"
        ]
    );
    let whole = plan.run_samples(0..16, 1).unwrap();
    let mut split = plan.run_samples(0..5, 2).unwrap();
    split.extend(plan.run_samples(5..6, 1).unwrap());
    split.extend(run_study_samples(&m, "tolerances", 6..16, 2).unwrap());
    assert_eq!(whole, split);
    assert!(whole.iter().enumerate().all(|(i, r)| r.index == i));
    // The rows are the samples' own: no two alike.
    assert!(whole.windows(2).all(|w| w[0].j != w[1].j));
    // A range beyond the samples and zero threads are refused.
    assert!(plan.run_samples(10..17, 1).is_err());
    assert!(plan.run_samples(0..1, 0).is_err());
}

#[test]
fn latin_hypercube_puts_one_sample_in_every_stratum() {
    let m = model();
    let plan = study_plan(&m, "tolerances").unwrap();
    let n = plan.samples();
    let h = plan.header();
    let draws: Vec<Vec<f64>> = (0..n).map(|i| plan.draw(i)).collect();
    for (j, p) in h.parameters.iter().enumerate() {
        // The stratum of each draw: its CDF value times n, floored.
        let mut strata: Vec<usize> = draws
            .iter()
            .map(|d| {
                let u = match p.distribution.as_str() {
                    "uniform" => (d[j] - p.lower.unwrap()) / (p.upper.unwrap() - p.lower.unwrap()),
                    _ => normal_cdf((d[j] - p.mean.unwrap()) / p.sd.unwrap()),
                };
                (u * n as f64).floor() as usize
            })
            .collect();
        strata.sort_unstable();
        assert_eq!(strata, (0..n).collect::<Vec<_>>(), "{}", p.target);
    }
    // The absorber's stiffness is drawn around its tuned value (the tuning before the study
    // carries over): the nominal is the tuned optimum, not the scenario's 3158 N/m.
    let k = &h.parameters[0];
    assert_ne!(k.nominal, 3158.0);
    assert!((k.sd.unwrap() - 0.01 * k.nominal).abs() < 1e-12 * k.nominal);
    // The same seed draws the same samples; the draws are a function of (seed, i) only.
    let again = study_plan(&m, "tolerances").unwrap();
    assert!((0..n).all(|i| again.draw(i) == draws[i]));
}

/// Φ(x) by the bisection of Φ⁻¹ (independent of the formula's direction).
fn normal_cdf(x: f64) -> f64 {
    let (mut lo, mut hi) = (1e-300f64, 1.0 - 1e-16);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if inverse_normal_cdf(mid) < x {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn monte_carlo_draws_have_the_asked_moments() {
    // 6 samples are too few for moments: draw 4000 from a copy of the study with more samples.
    let text = std::fs::read_to_string(scenario_path())
        .unwrap()
        .replace("samples = 6\n", "samples = 4000\n");
    let m = load_scenario(&scenario_path(), &text).unwrap();
    let plan = study_plan(&m, "detuned").unwrap();
    let x: Vec<f64> = (0..4000).map(|i| plan.draw(i)[0]).collect();
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let sd = (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    // Mean 1, sd 0.05: within 4 standard errors (0.05/√n and 0.05/√(2n)).
    assert!((mean - 1.0).abs() < 4.0 * 0.05 / n.sqrt(), "mean {mean}");
    assert!((sd - 0.05).abs() < 4.0 * 0.05 / (2.0 * n).sqrt(), "sd {sd}");
}

#[test]
fn structural_samples_equal_a_fresh_build_of_the_changed_structure() {
    let m = model();
    let plan = study_plan(&m, "tolerances").unwrap();
    let rows = plan.run_samples(3..5, 1).unwrap();
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("structures")).unwrap();
    let structure =
        std::fs::read_to_string(root().join("tests/data/scenarios/structures/two_mass_study.toml"))
            .unwrap();
    let scenario = std::fs::read_to_string(scenario_path()).unwrap();
    let head = &scenario[..scenario.find("[[analyses]]").unwrap()];
    for r in &rows {
        let [k, f_bushing, f_mass, rpm] = r.values[..] else {
            panic!("four values")
        };
        // The changed structure and scenario, written out and loaded from scratch.
        let s = structure
            .replace(
                "{ id = 2, nodes = [1, 2], k = [1e4,",
                &format!("{{ id = 2, nodes = [1, 2], k = [{},", 1e4 * f_bushing),
            )
            .replace("mass_kg = 2.0", &format!("mass_kg = {}", 2.0 * f_mass))
            .replace(
                "mass_kg = 1.0 }]",
                &format!("mass_kg = {} }}]", 1.0 * f_mass),
            );
        assert_ne!(s, structure);
        std::fs::write(dir.path().join("structures/two_mass_study.toml"), s).unwrap();
        let text = head
            .replace("rpm = 300.0", &format!("rpm = {rpm}"))
            .replace(
                "stiffness_n_per_m = 3158.0",
                &format!("stiffness_n_per_m = {k}"),
            )
            + "[[analyses]]\nname = \"nb\"\nkind = \"harmonic\"\ndevice_sets = [\"tma\"]\n";
        let p = dir.path().join("fresh.toml");
        let fresh = load_scenario(&p, &text).unwrap();
        let out = rotorvib_assembly::run(
            &fresh,
            &RunOptions {
                parallelism: rotorvib_ss::Parallelism::Sequential,
            },
        )
        .unwrap();
        let rec = &out.summary.analyses[0].records.as_ref().unwrap()[0];
        for (a, b) in [(r.j, rec.j), (r.j0, rec.j0), (r.pi_percent, rec.pi_percent)] {
            assert!(
                (a - b).abs() <= 1e-12 * b.abs(),
                "sample {}: {a} vs {b}",
                r.index
            );
        }
        assert_eq!(r.stable, rec.stability.stable);
    }
}

#[test]
fn re_tuning_never_does_worse_than_the_nominal_tuning() {
    let m = model();
    let retuned = study_plan(&m, "retuned").unwrap();
    let detuned = study_plan(&m, "detuned").unwrap();
    assert_eq!(retuned.header().tuned, ["tma.stiffness_n_per_m"]);
    let a: Vec<StudyRow> = retuned.run_samples(0..6, 2).unwrap();
    let b: Vec<StudyRow> = detuned.run_samples(0..6, 2).unwrap();
    for (r, d) in a.iter().zip(&b) {
        assert_eq!(r.values, d.values);
        assert_eq!(r.j0, d.j0);
        assert!(
            r.j <= d.j * (1.0 + 1e-9),
            "sample {}: {} > {}",
            r.index,
            r.j,
            d.j
        );
    }
    // Each sample's structure has its own optimum.
    assert!(a.windows(2).all(|w| w[0].tuned != w[1].tuned));
}

#[test]
fn grid_levels_sit_at_the_quantiles_with_the_last_quantity_fastest() {
    let m = model();
    let plan = study_plan(&m, "grid").unwrap();
    assert_eq!(plan.samples(), 6);
    let damping = |k: f64| 0.2 + (k + 0.5) / 3.0 * 1.8;
    let rpm = |k: f64| 300.0 + 3.0 * inverse_normal_cdf((k + 0.5) / 2.0);
    for i in 0..6 {
        let d = plan.draw(i);
        assert!((d[0] - damping((i / 2) as f64)).abs() < 1e-12);
        assert!((d[1] - rpm((i % 2) as f64)).abs() < 1e-9);
    }
    // Φ⁻¹(1/4) = −0.674489750196082.
    assert!((plan.draw(0)[1] - (300.0 - 3.0 * 0.674_489_750_196_082)).abs() < 1e-7);
}

#[test]
fn study_keys_are_validated_with_their_place() {
    let text = std::fs::read_to_string(scenario_path()).unwrap();
    let bad = text
        .replace(
            "\"device.tma.stiffness_n_per_m\", distribution = \"normal\", relative_sd = 0.01",
            "\"device.tma.spring\", distribution = \"normal\", relative_sd = 0.01",
        )
        .replace("samples = 16", "samples = 1000000")
        .replace(
            "relative_sd = 0.05 },\n]\n\n[[analyses]]\nname = \"grid\"",
            "relative_sd = 0.5 },\n]\n\n[[analyses]]\nname = \"grid\"",
        )
        .replace("levels = 2 }", "levels = 2, lower = 1.0 }")
        .replace(
            "name = \"nb\"\nkind = \"harmonic\"\ndevice_sets = [\"tma\"]",
            "name = \"nb\"\nkind = \"harmonic\"\nseed = 3",
        )
        .replace(
            "analysis = \"nb\"\nmethod = \"grid\"",
            "analysis = \"nb\"\nmethod = \"grid\"\nsamples = 4",
        )
        .replace(
            "analysis = \"nb\"\nmethod = \"monte-carlo\"",
            "analysis = \"nope\"\nmethod = \"monte-carlo\"",
        );
    let e = load_scenario(&scenario_path(), &bad)
        .unwrap_err()
        .to_string();
    for want in [
        "device 'tma' has no parameter 'spring'",
        "samples must be between 1 and 100000, got 1000000",
        "relative_sd 0.5 is above 0.1",
        "lower belongs to a uniform distribution",
        "seed belongs to a study analysis",
        "a grid study draws the product of its levels",
        "analysis 'detuned': no analysis named 'nope'",
    ] {
        assert!(e.contains(want), "missing '{want}' in:\n{e}");
    }
    assert!(e.contains("study.toml:"), "{e}");
}

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rotorvib"))
}

fn run(args: &[&str]) -> std::process::Output {
    bin().args(args).output().unwrap()
}

fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap())
        .map(|e| {
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

#[test]
fn two_shards_merged_are_the_whole_run() {
    let t = tempfile::tempdir().unwrap();
    let sc = scenario_path();
    let sc = sc.to_str().unwrap();
    let p = |n: &str| t.path().join(n).to_string_lossy().into_owned();
    let ok = |o: std::process::Output| {
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    ok(run(&["run", sc, "--out", &p("whole"), "--threads", "2"]));
    let s1 = ok(run(&[
        "run",
        sc,
        "--shard",
        "1/2",
        "--out",
        &p("s1"),
        "--threads",
        "1",
    ]));
    assert!(s1.contains("tolerances: samples 0..8 of 16"), "{s1}");
    ok(run(&[
        "run",
        sc,
        "--shard",
        "2/2",
        "--out",
        &p("s2"),
        "--threads",
        "2",
    ]));
    // Shard 2 holds the studies only.
    let s2: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(t.path().join("s2/summary.json")).unwrap())
            .unwrap();
    assert!(
        s2["analyses"]
            .as_array()
            .unwrap()
            .iter()
            .all(|a| a["kind"] == "study")
    );
    let merged = ok(run(&["merge", "--out", &p("merged"), &p("s2"), &p("s1")]));
    assert!(merged.contains("merged 2 shards"), "{merged}");
    let (w, m) = (
        files(&t.path().join("whole")),
        files(&t.path().join("merged")),
    );
    assert_eq!(
        w.iter().map(|f| &f.0).collect::<Vec<_>>(),
        m.iter().map(|f| &f.0).collect::<Vec<_>>()
    );
    for ((name, a), (_, b)) in w.iter().zip(&m) {
        assert!(
            a == b,
            "{name} differs between the whole run and the merged shards"
        );
    }
    // Refusals: a missing shard, a shard twice, a folder that is no shard, a foreign shard.
    let err = |o: std::process::Output| {
        assert!(!o.status.success());
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let e = err(run(&["merge", "--out", &p("m2"), &p("s1")]));
    assert!(e.contains("shard 2/2 is missing"), "{e}");
    let e = err(run(&[
        "merge",
        "--out",
        &p("m2"),
        &p("s1"),
        &p("s1"),
        &p("s2"),
    ]));
    assert!(e.contains("are both shard 1/2"), "{e}");
    let e = err(run(&["merge", "--out", &p("m2"), &p("whole"), &p("s2")]));
    assert!(e.contains("is not a shard folder"), "{e}");
    let other = t.path().join("other.toml");
    std::fs::write(
        &other,
        std::fs::read_to_string(scenario_path())
            .unwrap()
            .replace("seed = 11", "seed = 12")
            .replace(
                "\"structures/",
                &format!("\"{}/tests/data/scenarios/structures/", root().display()),
            ),
    )
    .unwrap();
    ok(run(&[
        "run",
        other.to_str().unwrap(),
        "--shard",
        "2/2",
        "--out",
        &p("o2"),
    ]));
    let e = err(run(&["merge", "--out", &p("m2"), &p("s1"), &p("o2")]));
    assert!(e.contains("different run (fingerprint"), "{e}");
    assert!(!t.path().join("m2").exists());
    // More shards than samples, and a bad K/N.
    let e = err(run(&["run", sc, "--shard", "7/7", "--out", &p("x")]));
    assert!(e.contains("study 'retuned' has 6 samples"), "{e}");
    let e = err(run(&["run", sc, "--shard", "3/2", "--out", &p("x")]));
    assert!(e.contains("give K/N with 1 <= K <= N"), "{e}");
}

/// The example plant with its pilot (Wan–Schimmels, `pilot` = PILOT) and the MSA, one
/// harmonic analysis `nb` of the MSA set; `extra` appended.
fn occupant_scenario(pilot: &str, extra: &str) -> Model {
    let path = root().join("tests/data/interrupt/occupant.toml");
    let text = format!(
        r#"name = "occupant"
[rotor]
blades = 5
rpm = 300.0
[plant]
kind = "state-space"
a = "../../../scenarios/data/example-plant/A.mtx"
b = "../../../scenarios/data/example-plant/B.mtx"
c = "../../../scenarios/data/example-plant/C.mtx"
d = "../../../scenarios/data/example-plant/D.mtx"
inputs_file = "inputs.csv"
outputs_file = "outputs.csv"
[[load_cases]]
name = "vertical-hub"
forces = [{{ channel = "hub.fz", amplitude = 1255.0 }}]
[[sensors]]
channel = "cockpit.az"
[[sensors]]
channel = "seat.az"
[[devices]]
name = "pilot"
preset = "wan-schimmels"
terminals = [{{ motion = "seat.az", force = "seat.fz" }}]
{pilot}
[[devices]]
name = "msa"
preset = "msa"
terminals = [{{ motion = "gearbox.az", force = "hub.fz" }}, {{ motion = "roof.az", force = "roof.fz" }}]
params = {{ beater_mass_kg = 5.0, spring_stiffness_n_per_m = 61590.0 }}
[[device_sets]]
name = "msa"
devices = ["msa"]
[[analyses]]
name = "nb"
kind = "harmonic"
device_sets = ["msa"]
{extra}"#
    );
    load_scenario(&path, &text).unwrap()
}

/// An occupant's mass as a study variable: a grid of two masses gives, row for row, the J, J₀
/// and PI of harmonic runs of the scenario with the pilot's `body_mass_kg` set to those masses,
/// and the masses change the answer (the seat's load and the pilot's own resonance move).
#[test]
fn occupant_masses_drawn_equal_harmonic_runs_with_those_masses() {
    let m = occupant_scenario(
        "",
        r#"[[analyses]]
name = "pilots"
kind = "study"
analysis = "nb"
method = "grid"
vary = [{ target = "occupant.pilot.mass_kg", distribution = "uniform", lower = 50.0, upper = 100.0, levels = 2 }]
"#,
    );
    let rows = run_study_samples(&m, "pilots", 0..2, 1).unwrap();
    assert_eq!(rows.len(), 2);
    assert!(rows[0].values[0] < rows[1].values[0]);
    assert!((rows[0].j0 - rows[1].j0).abs() > 1e-6 * rows[0].j0);
    for r in &rows {
        let mass = r.values[0];
        assert!((50.0..=100.0).contains(&mass));
        let fixed = occupant_scenario(&format!("params = {{ body_mass_kg = {mass:?} }}"), "");
        let out = rotorvib_assembly::run(
            &fixed,
            &RunOptions {
                parallelism: rotorvib_ss::Parallelism::Sequential,
            },
        )
        .unwrap();
        let rec = &out.summary.analyses[0].records.as_ref().unwrap()[0];
        for (a, b, what) in [(r.j, rec.j, "J"), (r.j0, rec.j0, "J0")] {
            assert!((a - b).abs() <= 1e-12 * b.abs(), "{what}: {a} vs {b}");
        }
        assert!((r.pi_percent - rec.pi_percent).abs() <= 1e-12 * rec.pi_percent.abs().max(1.0));
    }
    // The target names an occupant; another device is refused with its place.
    let path = root().join("tests/data/interrupt/occupant.toml");
    let text = std::fs::read_to_string(root().join("tests/data/interrupt/base.toml")).unwrap()
        + r#"[[analyses]]
name = "bad"
kind = "study"
analysis = "nb-response"
method = "monte-carlo"
samples = 2
vary = [{ target = "occupant.msa.mass_kg", distribution = "normal", relative_sd = 0.05 }]
"#;
    let e = load_scenario(&path, &text).unwrap_err().to_string();
    assert!(
        e.contains("device 'msa' (preset 'msa') is not an occupant"),
        "{e}"
    );
}

/// The shard fingerprint covers the bytes of the matrix data files: shards of the same scenario
/// text computed from different matrices are refused by `merge`, shards of the same files merge.
#[test]
fn shards_of_different_matrix_data_are_not_merged() {
    let t = tempfile::tempdir().unwrap();
    let data = root().join("scenarios/data/example-plant");
    for d in ["one", "two"] {
        std::fs::create_dir(t.path().join(d)).unwrap();
        for f in ["A.mtx", "B.mtx", "C.mtx", "D.mtx"] {
            std::fs::copy(data.join(f), t.path().join(d).join(f)).unwrap();
        }
        for f in ["inputs.csv", "outputs.csv"] {
            let from = root().join("tests/data/interrupt").join(f);
            std::fs::copy(from, t.path().join(d).join(f)).unwrap();
        }
        std::fs::write(
            t.path().join(d).join("s.toml"),
            r#"name = "fp"
[rotor]
blades = 5
rpm = 300.0
[plant]
kind = "state-space"
a = "A.mtx"
b = "B.mtx"
c = "C.mtx"
d = "D.mtx"
inputs_file = "inputs.csv"
outputs_file = "outputs.csv"
[[load_cases]]
name = "vertical-hub"
forces = [{ channel = "hub.fz", amplitude = 1255.0 }]
[[devices]]
name = "msa"
preset = "msa"
terminals = [{ motion = "gearbox.az", force = "hub.fz" }, { motion = "roof.az", force = "roof.fz" }]
params = { beater_mass_kg = 5.0, spring_stiffness_n_per_m = 61590.0 }
[[device_sets]]
name = "msa"
devices = ["msa"]
[[analyses]]
name = "nb"
kind = "harmonic"
device_sets = ["msa"]
[[analyses]]
name = "springs"
kind = "study"
analysis = "nb"
method = "monte-carlo"
samples = 4
vary = [{ target = "device.msa.spring_stiffness_n_per_m", distribution = "normal", relative_sd = 0.01 }]
"#,
        )
        .unwrap();
    }
    // The same matrix with one more comment line: other bytes, the same numbers.
    let a = t.path().join("two/A.mtx");
    let text = std::fs::read_to_string(&a).unwrap();
    let (head, rest) = text.split_once('\n').unwrap();
    std::fs::write(&a, format!("{head}\n% changed\n{rest}")).unwrap();
    let p = |n: &str| t.path().join(n).to_string_lossy().into_owned();
    let shard = |dir: &str, k: &str, out: &str| {
        let o = run(&[
            "run",
            &p(&format!("{dir}/s.toml")),
            "--shard",
            k,
            "--out",
            &p(out),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    shard("one", "1/2", "a1");
    shard("one", "2/2", "a2");
    shard("two", "2/2", "b2");
    let o = run(&["merge", "--out", &p("m"), &p("a1"), &p("b2")]);
    assert!(
        !o.status.success(),
        "shards of different matrix files merged"
    );
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("different run (fingerprint"), "{e}");
    assert!(!t.path().join("m").exists());
    let o = run(&["merge", "--out", &p("m"), &p("a1"), &p("a2")]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// The shipped example: its structural samples (the airframe's reduction and the gearbox
/// rebuilt, the cabin's reduction reused) equal a fresh load of the changed airframe file.
#[test]
fn shipped_structural_samples_equal_a_fresh_load_of_the_changed_airframe() {
    let path = root().join("scenarios/generic-5-blade-tolerances.toml");
    let scenario = std::fs::read_to_string(&path).unwrap();
    let m = load_scenario(&path, &scenario).unwrap();
    let plan = study_plan(&m, "scatter").unwrap();
    let names = plan.parameter_names();
    assert_eq!(names.len(), 9);
    // Two structural samples on two threads equal each on one thread, bit for bit (the
    // reductions and eigenproblems run on one thread inside every sample).
    let two = plan.run_samples(0..2, 2).unwrap();
    let mut one = plan.run_samples(0..1, 1).unwrap();
    one.extend(plan.run_samples(1..2, 1).unwrap());
    assert_eq!(two, one);
    let r = &one[0];
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("generic-5-blade")).unwrap();
    let mut airframe =
        std::fs::read_to_string(root().join("scenarios/generic-5-blade/airframe.toml")).unwrap();
    let beams = r.values[8];
    airframe = airframe.replace(
        "e_pa = 71e9, g_pa = 27e9",
        &format!("e_pa = {}, g_pa = {}", 71e9 * beams, 27e9 * beams),
    );
    for (rod, feet) in [
        (1, "22, 111"),
        (2, "23, 112"),
        (3, "25, 113"),
        (4, "26, 114"),
    ] {
        let old = format!("{{ id = {rod}, nodes = [{feet}], k_n_m = 8.0e7,");
        assert!(airframe.contains(&old));
        airframe = airframe.replace(
            &old,
            &format!(
                "{{ id = {rod}, nodes = [{feet}], k_n_m = {},",
                8.0e7 * r.values[3 + rod]
            ),
        );
    }
    std::fs::write(dir.path().join("generic-5-blade/airframe.toml"), airframe).unwrap();
    // The drawn springs written into the devices, the nominal tuning and the studies dropped.
    let mut text = scenario[..scenario.find("[[analyses]]").unwrap()].to_string();
    for k in 0..4 {
        let old = format!("name = \"msa{}\"", k + 1);
        let at = text.find(&old).unwrap();
        let p = at
            + text[at..]
                .find("spring_stiffness_n_per_m = 61661.0")
                .unwrap();
        text.replace_range(
            p..p + "spring_stiffness_n_per_m = 61661.0".len(),
            &format!("spring_stiffness_n_per_m = {}", r.values[k]),
        );
    }
    text.push_str(
        "[[analyses]]\nname = \"nb\"\nkind = \"harmonic\"\nload_cases = [\"vertical\"]\ndevice_sets = [\"msa\"]\n",
    );
    let p = dir.path().join("fresh.toml");
    let fresh = load_scenario(&p, &text).unwrap();
    let out = rotorvib_assembly::run(
        &fresh,
        &RunOptions {
            parallelism: rotorvib_ss::Parallelism::Sequential,
        },
    )
    .unwrap();
    let rec = &out.summary.analyses[0].records.as_ref().unwrap()[0];
    for (a, b) in [(r.j, rec.j), (r.j0, rec.j0)] {
        assert!((a - b).abs() <= 1e-9 * b.abs(), "{a} vs {b}");
    }
    // The scatter moved J₀ away from the nominal airframe's.
    let nominal = plan.header().parameters[8].nominal;
    assert_eq!(nominal, 1.0);
    assert_ne!(beams, 1.0);
}
