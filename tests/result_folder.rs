//! The result folder of `rotorvib run` under concurrency, closed pipes and user files: the
//! program replaces or removes only the files its marker lists, refuses an output folder that
//! holds an input of the run, leaves exactly one complete result when runs race, and ends
//! quietly when its standard output is closed.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rotorvib"))
}

fn example() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/example-plant.toml")
}

fn s(p: &Path) -> String {
    p.to_string_lossy().into_owned()
}

fn names(dir: &Path) -> BTreeSet<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect()
}

/// The files the marker of `dir` lists.
fn manifest(dir: &Path) -> BTreeSet<String> {
    std::fs::read_to_string(dir.join(".rotorvib-results"))
        .unwrap()
        .lines()
        .skip(1)
        .filter(|l| !l.starts_with('#') && !l.is_empty())
        .map(str::to_string)
        .collect()
}

/// A complete result of the example: the marker lists exactly the files present (besides
/// itself and `extra`), summary.json parses and names the scenario, every table has its rows.
fn assert_complete(dir: &Path, extra: &[&str]) {
    let listed = manifest(dir);
    let mut present = names(dir);
    present.remove(".rotorvib-results");
    for e in extra {
        present.remove(*e);
    }
    assert_eq!(
        present, listed,
        "the marker does not list the folder's files"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["scenario"], "example-plant");
    let tables = summary["analyses"].as_array().unwrap();
    for a in tables {
        let t = a["table"].as_str().unwrap();
        let text = std::fs::read_to_string(dir.join(t)).unwrap();
        assert!(text.lines().count() > 1, "{t} has no rows");
    }
}

#[test]
fn runs_racing_into_one_folder_leave_one_complete_result_and_nothing_else() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("res");
    for round in 0..100 {
        let children: Vec<_> = (0..12)
            .map(|_| {
                bin()
                    .args(["run", &s(&example()), "--out", &s(&out), "--threads", "1"])
                    .stdout(Stdio::null())
                    .stderr(Stdio::piped())
                    .spawn()
                    .unwrap()
            })
            .collect();
        for c in children {
            let o = c.wait_with_output().unwrap();
            let err = String::from_utf8_lossy(&o.stderr);
            // A run waits for the one writing; none fails.
            assert!(o.status.success(), "round {round}: {:?}\n{err}", o.status);
            assert!(!err.contains("error"), "round {round}: {err}");
        }
        assert_eq!(
            names(dir.path()),
            BTreeSet::from(["res".to_string()]),
            "round {round}: leftovers"
        );
        assert_complete(&out, &[]);
    }
}

#[test]
fn only_the_files_the_marker_lists_are_replaced_or_removed() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("res");
    let ok = |args: &[&str]| {
        let o = bin().args(args).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    ok(&["run", &s(&example()), "--out", &s(&out)]);
    assert_complete(&out, &[]);
    // The user's own file in a result folder survives every later run.
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    ok(&["run", &s(&example()), "--out", &s(&out)]);
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine"
    );
    assert_complete(&out, &["notes.txt"]);
    // A file of an output's name that the marker does not list is refused, not replaced.
    let listed = manifest(&out);
    let mut marker = std::fs::read_to_string(out.join(".rotorvib-results")).unwrap();
    marker = marker.replace("poles.csv\n", "");
    std::fs::write(out.join(".rotorvib-results"), &marker).unwrap();
    std::fs::write(out.join("poles.csv"), "my poles").unwrap();
    let o = bin()
        .args(["run", &s(&example()), "--out", &s(&out)])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("poles.csv was not written by rotorvib"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_to_string(out.join("poles.csv")).unwrap(),
        "my poles"
    );
    assert!(listed.contains("poles.csv"));
    assert_eq!(names(dir.path()), BTreeSet::from(["res".to_string()]));
}

#[test]
fn an_output_folder_holding_an_input_of_the_run_is_refused() {
    // The case: a result folder that also holds the scenario and its matrices.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("work");
    std::fs::create_dir(&out).unwrap();
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let data = out.join("data/example-plant");
    std::fs::create_dir_all(&data).unwrap();
    for m in ["A.mtx", "B.mtx", "C.mtx", "D.mtx"] {
        std::fs::copy(src.join("data/example-plant").join(m), data.join(m)).unwrap();
    }
    let scenario = out.join("example-plant.toml");
    std::fs::copy(src.join("example-plant.toml"), &scenario).unwrap();
    std::fs::write(out.join(".rotorvib-results"), "rotorvib 0.1.0 results\n").unwrap();
    let before: Vec<(PathBuf, Vec<u8>)> = ["example-plant.toml", "data/example-plant/A.mtx"]
        .iter()
        .map(|p| (out.join(p), std::fs::read(out.join(p)).unwrap()))
        .collect();
    let o = bin()
        .args(["run", &s(&scenario), "--out", &s(&out)])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("is an input of this run and lies inside the output folder"),
        "{err}"
    );
    for (p, bytes) in before {
        assert_eq!(std::fs::read(&p).unwrap(), bytes, "{p:?} changed");
    }
    assert!(!out.join("summary.json").exists());
}

#[cfg(unix)]
#[test]
fn a_closed_pipe_ends_the_command_quietly_and_leaves_complete_results() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("res");
    let cmd = format!(
        "\"{}\" run \"{}\" --out \"{}\" | head -1 >/dev/null; echo \"${{PIPESTATUS[0]}}\"",
        env!("CARGO_BIN_EXE_rotorvib"),
        example().display(),
        out.display()
    );
    let o = Command::new("bash").args(["-c", &cmd]).output().unwrap();
    let status = String::from_utf8_lossy(&o.stdout).trim().to_string();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(status == "0" || status == "141", "status {status}: {err}");
    assert!(!err.contains("panicked") && !err.contains("error"), "{err}");
    assert_complete(&out, &[]);
    let cmd = format!(
        "\"{}\" list | true; echo \"${{PIPESTATUS[0]}}\"",
        env!("CARGO_BIN_EXE_rotorvib")
    );
    let o = Command::new("bash").args(["-c", &cmd]).output().unwrap();
    let status = String::from_utf8_lossy(&o.stdout).trim().to_string();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(status == "0" || status == "141", "status {status}: {err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn run_without_a_path_runs_the_built_in_scenario_from_any_folder() {
    let dir = tempfile::tempdir().unwrap();
    let o = bin()
        .args(["check"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(text.contains("built-in generic-5-blade.toml: ok"), "{text}");
    let o = bin()
        .args(["run", "--threads", "2"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let res = dir.path().join("results/generic-5-blade");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(res.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["scenario"], "generic-5-blade");
    // The same numbers as the scenario file of the repository gives.
    let o2 = bin()
        .args(["run", "--threads", "2", "--out", "from-file"])
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/generic-5-blade.toml"))
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(
        o2.status.success(),
        "{}",
        String::from_utf8_lossy(&o2.stderr)
    );
    let a = std::fs::read_to_string(res.join("nb-response.csv")).ok();
    let b = std::fs::read_to_string(dir.path().join("from-file/nb-response.csv")).ok();
    assert_eq!(a, b);
    assert_eq!(manifest(&res), manifest(&dir.path().join("from-file")));
}
