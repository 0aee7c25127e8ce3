//! Signal safety of `rotorvib run` (unix: signals sent with `kill`).
//!
//! A first run writes results; a second run of the same scenario into the same folder is
//! interrupted (SIGINT, SIGTERM, SIGHUP), while it computes or while its temporary result folder
//! is being written. It must exit with status 130, leave no temporary folder or lock file, and
//! leave the previous results byte for byte as they were. A run killed with SIGKILL cannot
//! clean up: the next run of the same destination removes what it left.
//!
//! The signal handler's request is the library's cancellation (`rotorvib_assembly::cancel`),
//! which the analyses read between evaluations: the last test requests it from a run in flight
//! in this process and sees the analysis stop.
#![cfg(unix)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rotorvib"))
}

fn data(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/interrupt")
        .join(name)
        .to_string_lossy()
        .into_owned()
}

/// Every file under `dir` with its bytes.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.insert(
                    p.strip_prefix(dir).unwrap().to_path_buf(),
                    std::fs::read(&p).unwrap(),
                );
            }
        }
    }
    out
}

/// Names in `parent` other than the result folder itself (temporary or set-aside folders).
fn strays(parent: &Path) -> Vec<String> {
    std::fs::read_dir(parent)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n != "results")
        .collect()
}

fn first_run(out: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let o = bin()
        .args(["run", &data("base.toml"), "--out", &out.to_string_lossy()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let snap = snapshot(out);
    assert!(snap.contains_key(Path::new("summary.json")));
    snap
}

fn spawn(scenario: &str, out: &Path) -> Child {
    bin()
        .args([
            "run",
            &data(scenario),
            "--out",
            &out.to_string_lossy(),
            "--threads",
            "1",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn signal(child: &Child, sig: &str) {
    let st = Command::new("kill")
        .args([&format!("-{sig}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success(), "kill -{sig} failed");
}

/// Waits at most `limit`; a child still running then is killed and the test fails.
fn wait(mut child: Child, limit: Duration) -> (Option<i32>, String) {
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let mut err = String::new();
            use std::io::Read;
            child
                .stderr
                .take()
                .unwrap()
                .read_to_string(&mut err)
                .unwrap();
            return (status.code(), err);
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("rotorvib did not stop within {limit:?} of the interrupt");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn an_interrupt_while_computing_leaves_the_previous_results() {
    interrupted_while_computing("INT");
}

#[test]
fn sigterm_and_sighup_are_handled_like_an_interrupt() {
    interrupted_while_computing("TERM");
    interrupted_while_computing("HUP");
    interrupted_while_writing("TERM");
    interrupted_while_writing("HUP");
}

#[test]
fn the_temporaries_of_a_killed_run_are_removed_by_the_next_run() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("results");
    first_run(&out);
    let child = spawn("large-output.toml", &out);
    assert!(wait_for_temporary(dir.path(), &child));
    signal(&child, "KILL");
    let (code, _) = wait(child, Duration::from_secs(20));
    assert_eq!(code, None, "SIGKILL ends the process without a status");
    let left = strays(dir.path());
    assert!(
        left.iter().any(|n| n.contains("rotorvib-tmp")),
        "a killed run cannot clean up: {left:?}"
    );
    let again = first_run(&out);
    assert!(again.contains_key(Path::new(".rotorvib-results")));
    assert!(strays(dir.path()).is_empty(), "{:?}", strays(dir.path()));
}

fn interrupted_while_computing(sig: &str) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("results");
    let before = first_run(&out);
    let child = spawn("long-compute.toml", &out);
    // The robust tuning takes minutes; the plant and the first analysis take well under a second.
    std::thread::sleep(Duration::from_millis(1500));
    assert!(
        child_running(&child),
        "the long run ended before it was interrupted"
    );
    signal(&child, sig);
    let (code, err) = wait(child, Duration::from_secs(20));
    assert_eq!(code, Some(130), "{err}");
    assert!(err.contains("interrupted"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(snapshot(&out), before, "the previous results changed");
    assert!(strays(dir.path()).is_empty(), "{:?}", strays(dir.path()));
}

#[test]
fn an_interrupt_while_writing_removes_the_temporary_folder() {
    interrupted_while_writing("INT");
}

/// Waits for the child's temporary result folder to appear in `parent`.
fn wait_for_temporary(parent: &Path, child: &Child) -> bool {
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(60) && child_running(child) {
        if strays(parent).iter().any(|n| n.contains("rotorvib-tmp")) {
            return true;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    false
}

fn interrupted_while_writing(sig: &str) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("results");
    let before = first_run(&out);
    let child = spawn("large-output.toml", &out);
    // Wait for the temporary result folder to appear, then interrupt at once.
    assert!(
        wait_for_temporary(dir.path(), &child),
        "the temporary result folder never appeared"
    );
    signal(&child, sig);
    let (code, err) = wait(child, Duration::from_secs(20));
    assert_eq!(code, Some(130), "SIG{sig}: {err}");
    assert!(err.contains("interrupted"), "{err}");
    assert!(strays(dir.path()).is_empty(), "{:?}", strays(dir.path()));
    let after = snapshot(&out);
    // The interrupt landed before the new results were moved into place (the writing takes
    // seconds; the rename microseconds), so the previous results are intact.
    assert_eq!(after, before, "the previous results changed");
}

fn child_running(child: &Child) -> bool {
    // A process that has exited but not been reaped is a zombie: `kill -0` still succeeds, so
    // read its state from /proc where there is one.
    let stat = std::fs::read_to_string(format!("/proc/{}/stat", child.id()));
    match stat {
        Ok(s) => !s
            .rsplit(')')
            .next()
            .is_some_and(|rest| rest.trim_start().starts_with('Z')),
        Err(_) => Command::new("kill")
            .args(["-0", &child.id().to_string()])
            .status()
            .map(|s| s.success())
            .unwrap_or(false),
    }
}

/// A robust tuning of minutes, cancelled soon after it starts, returns `RunError::Cancelled`
/// naming it within seconds (every objective evaluation left costs nothing), and the next run
/// after `reset` computes.
#[test]
fn a_cancelled_run_stops_the_analysis_in_flight() {
    use rotorvib_assembly::run::{Progress, RunError, RunOptions, run_with_progress};
    use std::sync::{Arc, Mutex};
    let path = data("long-compute.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let model = rotorvib_assembly::load_scenario(Path::new(&path), &text).unwrap();
    let requested: Arc<Mutex<Option<Instant>>> = Arc::new(Mutex::new(None));
    let opts = RunOptions {
        parallelism: rotorvib_ss::Parallelism::Sequential,
    };
    let observer = |p: Progress<'_>| {
        if let Progress::Analysis { name: "robust", .. } = p {
            let requested = Arc::clone(&requested);
            std::thread::spawn(move || {
                std::thread::sleep(Duration::from_millis(300));
                *requested.lock().unwrap() = Some(Instant::now());
                rotorvib_assembly::cancel::request();
            });
        }
    };
    let result = run_with_progress(&model, &opts, &observer);
    let stopped = Instant::now();
    let asked = requested
        .lock()
        .unwrap()
        .expect("the cancellation was requested");
    rotorvib_assembly::cancel::reset();
    match result {
        Err(RunError::Cancelled { analysis }) => assert_eq!(analysis, "robust"),
        Err(e) => panic!("expected a cancellation, got: {e}"),
        Ok(_) => panic!("the robust tuning finished: it takes minutes"),
    }
    let after = stopped.duration_since(asked);
    assert!(
        after < Duration::from_secs(30),
        "the tuning stopped {after:?} after the request"
    );
    let base = data("base.toml");
    let text = std::fs::read_to_string(&base).unwrap();
    let model = rotorvib_assembly::load_scenario(Path::new(&base), &text).unwrap();
    assert!(run_with_progress(&model, &opts, &|_| {}).is_ok());
}
