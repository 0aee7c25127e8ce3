//! The corpus of malformed inputs in `tests/data/malformed/`: each case must make the binary
//! exit with a failure status (not a signal, not a panic) and one clear message that names the
//! file and the line, byte or entry that is wrong; no output file or folder may appear, and the
//! inputs must be left byte for byte as they were.
//!
//! Every scenario case is run through both `rotorvib check` and `rotorvib run`, which must agree.
//! The first comment line of each case's file says what is wrong with it. Inputs from the
//! fuzzers' corpora (`tests/data/malformed/fuzz/<target>/`) are read here too: each must give
//! `Ok` or a typed error naming the file, never a panic.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rotorvib"))
}

fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/malformed")
}

/// Every file under `dir` with its bytes.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            // Not followed: a link to a device or a named pipe is recorded, not read.
            let t = std::fs::symlink_metadata(&p).unwrap().file_type();
            if t.is_dir() {
                stack.push(p);
            } else if t.is_file() {
                out.insert(p.clone(), std::fs::read(&p).unwrap());
            } else if t.is_symlink() {
                let target = std::fs::read_link(&p).unwrap();
                out.insert(
                    p.clone(),
                    target.to_string_lossy().into_owned().into_bytes(),
                );
            } else {
                out.insert(p.clone(), b"(special file)".to_vec());
            }
        }
    }
    out
}

/// Runs the binary in an empty working folder and checks the failure contract. Returns stderr.
fn expect_failure(args: &[String], needles: &[&str], outputs: &[&Path], work: &Path) -> String {
    let o = bin().args(args).current_dir(work).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(
        o.status.code(),
        Some(1),
        "rotorvib {args:?} must fail with status 1, got {:?}:\n{err}",
        o.status
    );
    assert!(
        !err.contains("panicked"),
        "rotorvib {args:?} panicked:\n{err}"
    );
    for n in needles {
        assert!(
            err.contains(n),
            "rotorvib {args:?}: expected `{n}` in the message:\n{err}"
        );
    }
    // One message: one `error:` line (a validation error lists its problems below it).
    assert_eq!(
        err.matches("error:").count(),
        1,
        "rotorvib {args:?}: one message expected:\n{err}"
    );
    for out in outputs {
        assert!(
            !out.exists(),
            "rotorvib {args:?} wrote {} on failure",
            out.display()
        );
    }
    let left: Vec<_> = std::fs::read_dir(work).unwrap().flatten().collect();
    assert!(
        left.is_empty(),
        "rotorvib {args:?} left files in its working folder: {left:?}"
    );
    err
}

fn s(p: &Path) -> String {
    p.to_string_lossy().into_owned()
}

/// A scenario case: its folder under the corpus and the pieces the message must contain.
struct Case {
    dir: &'static str,
    needles: &'static [&'static str],
}

const SCENARIO_CASES: &[Case] = &[
    // Matrix files named by a scenario: the message names the scenario's key (file:line:column)
    // and the matrix file with its line, record or byte.
    Case {
        dir: "mm-truncated",
        needles: &[
            "scenario.toml:8:5: plant.a:",
            "mm-truncated/A.mtx: line 51: file ends after 47 of 100 entries",
            "1 problem",
        ],
    },
    Case {
        dir: "mm-bad-banner",
        needles: &[
            "mm-bad-banner/A.mtx: line 1: unsupported format `arrey`",
            "1 problem",
        ],
    },
    Case {
        dir: "mm-nan",
        needles: &[
            "scenario.toml:9:5: plant.b:",
            "mm-nan/B.mtx: line 9: non-finite value `NaN`",
            "1 problem",
        ],
    },
    Case {
        dir: "mm-inf",
        needles: &[
            "scenario.toml:10:5: plant.c:",
            "mm-inf/C.mtx: line 21: non-finite value `-inf`",
            "1 problem",
        ],
    },
    Case {
        dir: "mm-nonsquare",
        needles: &[
            "scenario.toml:8:5:",
            "matrix A is 10x9, expected square",
            "1 problem",
        ],
    },
    Case {
        dir: "mm-mismatched",
        needles: &[
            "scenario.toml:9:5:",
            "matrix B is 9x5, expected 10 rows",
            "1 problem",
        ],
    },
    Case {
        dir: "mm-empty",
        needles: &["mm-empty/A.mtx: line 1: the file is empty", "1 problem"],
    },
    Case {
        dir: "mm-missing",
        needles: &[
            "scenario.toml:9:5: plant.b: cannot read",
            "nothere.mtx",
            "1 problem",
        ],
    },
    Case {
        dir: "op4-ascii-truncated",
        needles: &[
            "op4-ascii-truncated/plant.op4: line 5, matrix `KAA`: file ends",
            "1 problem",
        ],
    },
    Case {
        dir: "op4-ascii-nan",
        needles: &[
            "op4-ascii-nan/plant.op4: line 5, matrix `KAA`: non-finite value `NaN`",
            "1 problem",
        ],
    },
    Case {
        dir: "op4-unknown-name",
        needles: &[
            "no matrix named `A` (the file holds: KAA, ZC, GAP)",
            "1 problem",
        ],
    },
    Case {
        dir: "op4-binary-truncated",
        needles: &[
            "op4-binary-truncated/plant.op4: record 3 (byte 68), matrix `KAA`: file ends",
            "1 problem",
        ],
    },
    // A broken MAT-file is reported once per variable read from it (A, B, C, D): see
    // `each_fault_is_reported_once` below.
    Case {
        dir: "mat-truncated",
        needles: &[
            "scenario.toml:8:7: plant.mat:",
            "mat-truncated/plant.mat: data element 2, byte 280:",
        ],
    },
    Case {
        dir: "mat-bad-header",
        needles: &[
            "scenario.toml:8:7: plant.mat:",
            "mat-bad-header/plant.mat: byte 126:",
            "endian indicator `XX`",
        ],
    },
    // Values in the scenario itself: the message names the scenario's line and the entry.
    Case {
        dir: "one-blade",
        needles: &[
            "scenario.toml:4:10: rotor.blades is 1: a rotor has 2 to 64 blades",
            "1 problem",
        ],
    },
    Case {
        dir: "unknown-load-channel",
        needles: &[
            "scenario.toml:23:23: load case 'vertical': no plant input named 'hub.fx'",
            "1 problem",
        ],
    },
    // A duplicated channel is reported twice (once by the plant, once by the list): see
    // `each_fault_is_reported_once`.
    Case {
        dir: "duplicate-output",
        needles: &["scenario.toml:18:66: output channel 'roof.az' is listed twice"],
    },
    Case {
        dir: "duplicate-load-case",
        needles: &[
            "scenario.toml:28:8: load case 'vertical' is defined twice",
            "1 problem",
        ],
    },
    Case {
        dir: "nan-amplitude",
        needles: &[
            "scenario.toml:23:45: amplitude must be finite and non-negative, got NaN",
            "1 problem",
        ],
    },
    Case {
        dir: "inf-rpm",
        needles: &[
            "scenario.toml:5:7: rotor.rpm must be a positive finite number, got inf",
            "1 problem",
        ],
    },
    Case {
        dir: "zero-length-range",
        needles: &[
            "scenario.toml:27:11: analysis 'h': freq_hz must be [lo, hi] with 0 <= lo < hi",
            "1 problem",
        ],
    },
    Case {
        dir: "negative-mass",
        needles: &[
            "scenario.toml:31:22: device 'absorber': params.mass_kg is -20: it must be positive",
            "1 problem",
        ],
    },
    Case {
        dir: "negative-stiffness",
        needles: &[
            "scenario.toml:31:61: device 'strut': params.spring_stiffness_n_per_m is -60000: it must be positive",
            "1 problem",
        ],
    },
    Case {
        dir: "device-unknown-channel",
        needles: &[
            "scenario.toml:30:25: device 'absorber': no plant output named 'seat.ax'",
            "1 problem",
        ],
    },
    Case {
        dir: "device-set-twice",
        needles: &[
            "scenario.toml:34:24: device set 'twice': 'absorber' is listed twice",
            "1 problem",
        ],
    },
    // Syntax: parsing stops at the first error, with line and column.
    Case {
        dir: "unknown-key",
        needles: &["scenario.toml:6:1: unknown field `blade_count`"],
    },
    Case {
        dir: "unterminated-string",
        needles: &["scenario.toml:22:17: invalid basic string"],
    },
    // A broken structure plant: reported at the scenario's `structure` key with the structure
    // file's own place; the load case's force is then unknown too (documented in
    // docs/scenario-format.md), hence two problems.
    Case {
        dir: "structure-plant-unknown-node",
        needles: &[
            "scenario.toml:8:13: plant.structure:",
            "structure-unknown-node/structure.toml:13:21: bushing 2 refers to node 3, which is not defined",
            "2 problems",
        ],
    },
];

#[test]
fn every_malformed_scenario_fails_with_one_message_and_writes_nothing() {
    let before = snapshot(&corpus());
    for case in SCENARIO_CASES {
        let scenario = corpus().join(case.dir).join("scenario.toml");
        assert!(scenario.is_file(), "{} missing", scenario.display());
        let work = tempfile::tempdir().unwrap();
        let out = work.path().join("results");
        let default_out = corpus().join(case.dir).join("results");
        let e1 = expect_failure(
            &["check".into(), s(&scenario)],
            case.needles,
            &[&default_out],
            work.path(),
        );
        let e2 = expect_failure(
            &["run".into(), s(&scenario), "--out".into(), s(&out)],
            case.needles,
            &[&out, &default_out],
            work.path(),
        );
        assert_eq!(e1, e2, "check and run disagree on {}", case.dir);
    }
    assert_eq!(before, snapshot(&corpus()), "an input file was modified");
}

/// One fault, one problem: today a broken MAT-file is reported once per variable the plant reads
/// from it (four times), and a duplicated output channel twice (by the plant's constructor and by
/// the channel list). Both are in rotorvib-assembly's validation (report of issue 9).
#[test]
fn each_fault_is_reported_once() {
    for dir in ["mat-truncated", "mat-bad-header", "duplicate-output"] {
        let scenario = corpus().join(dir).join("scenario.toml");
        let work = tempfile::tempdir().unwrap();
        expect_failure(
            &["check".into(), s(&scenario)],
            &["1 problem"],
            &[],
            work.path(),
        );
    }
}

#[test]
fn malformed_structures_fail_in_rotorvib_modes() {
    let before = snapshot(&corpus());
    for (dir, needles) in [
        (
            "structure-negative-stiffness",
            &[
                "structure-negative-stiffness/structure.toml:12:30: bushing 1: k entry 1 (tx) is negative, got -20000",
                "1 problem",
            ][..],
        ),
        (
            "structure-negative-mass",
            &[
                "structure-negative-mass/structure.toml:15:78: mass 2: mass_kg must be non-negative and finite, got -1",
                "1 problem",
            ],
        ),
        (
            "structure-unknown-node",
            &[
                "structure-unknown-node/structure.toml:13:21: bushing 2 refers to node 3, which is not defined",
                "1 problem",
            ],
        ),
    ] {
        let file = corpus().join(dir).join("structure.toml");
        let work = tempfile::tempdir().unwrap();
        let out = work.path().join("modes.csv");
        expect_failure(
            &[
                "modes".into(),
                s(&file),
                "--cb-modes".into(),
                "0,1".into(),
                "--out".into(),
                s(&out),
            ],
            needles,
            &[&out],
            work.path(),
        );
    }
    assert_eq!(before, snapshot(&corpus()), "an input file was modified");
}

#[test]
fn malformed_matrices_fail_in_rotorvib_frf() {
    let before = snapshot(&corpus());
    let plant = corpus().join("plant");
    let base = |a: PathBuf, c: PathBuf, d: PathBuf, out: &Path| -> Vec<String> {
        vec![
            "frf".into(),
            "--a".into(),
            s(&a),
            "--b".into(),
            s(&plant.join("B.mtx")),
            "--c".into(),
            s(&c),
            "--d".into(),
            s(&d),
            "--freq-hz".into(),
            "1,10,5".into(),
            "--out".into(),
            s(out),
        ]
    };
    let work = tempfile::tempdir().unwrap();
    let out = work.path().join("frf.csv");
    expect_failure(
        &base(
            plant.join("A.mtx"),
            plant.join("C.mtx"),
            corpus().join("frf-nan-d/D.mtx"),
            &out,
        ),
        &["frf-nan-d/D.mtx: line 6: non-finite value `nan`"],
        &[&out],
        work.path(),
    );
    expect_failure(
        &base(
            plant.join("A.mtx"),
            corpus().join("frf-truncated-c/C.mtx"),
            plant.join("D.mtx"),
            &out,
        ),
        &["frf-truncated-c/C.mtx: line 31: file ends after 27 of 50 entries"],
        &[&out],
        work.path(),
    );
    expect_failure(
        &base(
            corpus().join("mm-nonsquare/A.mtx"),
            plant.join("C.mtx"),
            plant.join("D.mtx"),
            &out,
        ),
        &["mm-nonsquare/A.mtx", "10x9"],
        &[&out],
        work.path(),
    );
    assert_eq!(before, snapshot(&corpus()), "an input file was modified");
}

/// Inputs from the fuzzers' corpora (docs/fuzzing.md), replayed through the library readers:
/// each must give `Ok` or an error naming the file, without a panic. A crash reproducer found
/// by a future fuzzing run goes into the same folders, after its fix.
#[test]
fn fuzz_inputs_are_errors_not_panics() {
    let root = corpus().join("fuzz");
    let mut n = 0;
    for (target, read) in [
        ("matrix_market", read_mm as fn(&Path) -> Option<String>),
        ("op4", read_op4),
        ("mat", read_mat),
    ] {
        for e in std::fs::read_dir(root.join(target)).unwrap().flatten() {
            let p = e.path();
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            let result = std::panic::catch_unwind(|| read(&p));
            let msg = result.unwrap_or_else(|_| panic!("{target}/{name} panics"));
            if let Some(msg) = msg {
                assert!(msg.contains(&name), "{target}/{name}: {msg}");
            }
            n += 1;
        }
    }
    // The scenario target parses its input as `<repository>/fuzz-scenario.toml`, so that the
    // relative paths of its seeds reach the example plant: replay them the same way.
    let as_file = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz-scenario.toml");
    for e in std::fs::read_dir(root.join("scenario")).unwrap().flatten() {
        let p = e.path();
        let text = std::fs::read_to_string(&p).unwrap();
        let result = std::panic::catch_unwind(|| rotorvib_assembly::load_scenario(&as_file, &text));
        match result {
            Ok(Ok(_)) => {}
            Ok(Err(e)) => {
                let msg = e.to_string();
                assert!(msg.contains("fuzz-scenario.toml"), "{}: {msg}", p.display());
            }
            Err(_) => panic!("{} panics", p.display()),
        }
        n += 1;
    }
    assert!(n >= 20, "only {n} fuzz inputs under {}", root.display());
}

fn read_mm(p: &Path) -> Option<String> {
    rotorvib_io::read_matrix_market_full(p)
        .err()
        .map(|e| e.to_string())
}

fn read_op4(p: &Path) -> Option<String> {
    rotorvib_io::read_op4_full(p).err().map(|e| e.to_string())
}

fn read_mat(p: &Path) -> Option<String> {
    match rotorvib_io::read_mat(p) {
        Ok(vars) => vars
            .iter()
            .find_map(|v| rotorvib_io::read_mat_matrix(p, &v.name).err())
            .map(|e| e.to_string()),
        Err(e) => Some(e.to_string()),
    }
}

// ---------------------------------------------------------------------------------------------
// Hostile inputs: files that claim sizes they do not hold, devices, pipes, bad encodings. Each
// runs under a 1 GiB address-space limit (`ulimit -v`) and must fail with one message naming
// the file and place within 20 s, leaving its inputs as they were and writing nothing.
// ---------------------------------------------------------------------------------------------

/// `rotorvib ARGS` under a 1 GiB address-space limit in `work`: (status, stderr, seconds).
#[cfg(unix)]
fn run_bounded(args: &[String], work: &Path) -> (Option<i32>, String, f64) {
    let t = std::time::Instant::now();
    let o = Command::new("sh")
        .arg("-c")
        .arg("ulimit -v 1048576 && exec \"$0\" \"$@\"")
        .arg(env!("CARGO_BIN_EXE_rotorvib"))
        .args(args)
        .current_dir(work)
        .output()
        .unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
        t.elapsed().as_secs_f64(),
    )
}

/// A scenario of the corpus plant whose matrix `which` (`a` or `b`) is the file `name`.
#[cfg(unix)]
fn hostile_scenario(dir: &Path, which: &str, name: &str) -> PathBuf {
    let plant = corpus().join("plant");
    let text = std::fs::read_to_string(corpus().join("mm-nan/scenario.toml")).unwrap();
    let abs = |m: &str| format!("\"{}\"", plant.join(m).display());
    let mut text = text
        .replace("\"../plant/A.mtx\"", &abs("A.mtx"))
        .replace("\"B.mtx\"", &abs("B.mtx"))
        .replace("\"../plant/C.mtx\"", &abs("C.mtx"));
    let old = if which == "a" {
        abs("A.mtx")
    } else {
        abs("B.mtx")
    };
    text = text.replace(&old, &format!("\"{name}\""));
    let p = dir.join("scenario.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// Checks the failure contract of a hostile case under the memory limit, for `check` and `run`.
#[cfg(unix)]
fn expect_bounded(dir: &Path, scenario: &Path, needles: &[&str]) {
    let before = snapshot(dir);
    let work = tempfile::tempdir().unwrap();
    for cmd in ["check", "run"] {
        let (code, err, secs) = run_bounded(&[cmd.into(), s(scenario)], work.path());
        assert_eq!(
            code,
            Some(1),
            "rotorvib {cmd} {scenario:?}: {code:?}\n{err}"
        );
        assert!(!err.contains("panicked"), "{err}");
        assert!(secs < 20.0, "rotorvib {cmd} took {secs} s");
        assert_eq!(err.matches("error:").count(), 1, "{err}");
        for n in needles {
            assert!(err.contains(n), "rotorvib {cmd}: expected `{n}` in:\n{err}");
        }
        // An operating-system error is said once.
        for os in ["(os error", "not a regular file"] {
            assert!(err.matches(os).count() <= 1, "said twice:\n{err}");
        }
        let left: Vec<_> = std::fs::read_dir(work.path()).unwrap().flatten().collect();
        assert!(left.is_empty(), "rotorvib {cmd} wrote {left:?}");
    }
    assert_eq!(snapshot(dir), before, "the inputs changed");
}

#[cfg(unix)]
#[test]
fn a_device_a_pipe_or_a_folder_read_as_a_matrix_is_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    std::os::unix::fs::symlink("/dev/zero", dir.path().join("B.mtx")).unwrap();
    let sc = hostile_scenario(dir.path(), "b", "B.mtx");
    expect_bounded(
        dir.path(),
        &sc,
        &["B.mtx: it is a character device, not a regular file"],
    );

    let dir = tempfile::tempdir().unwrap();
    let st = Command::new("mkfifo")
        .arg(dir.path().join("B.mtx"))
        .status()
        .unwrap();
    assert!(st.success());
    let sc = hostile_scenario(dir.path(), "b", "B.mtx");
    expect_bounded(dir.path(), &sc, &["B.mtx: it is a named pipe (FIFO)"]);

    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("B.mtx")).unwrap();
    let sc = hostile_scenario(dir.path(), "b", "B.mtx");
    expect_bounded(
        dir.path(),
        &sc,
        &["B.mtx: it is a folder, not a regular file"],
    );
}

#[cfg(unix)]
#[test]
fn declared_sizes_are_checked_before_allocation() {
    // A 60-byte header declaring a 16384 × 16384 matrix (2 GiB dense).
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("A.mtx"),
        "%%MatrixMarket matrix coordinate real general\n16384 16384 0\n",
    )
    .unwrap();
    let sc = hostile_scenario(dir.path(), "a", "A.mtx");
    expect_bounded(
        dir.path(),
        &sc,
        &["A.mtx: matrix is 16384×16384, too large to read densely"],
    );

    // A MAT-file whose compressed element declares 3 GiB: refused before it is inflated.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("plant.mat"), mat_declaring(0xC000_0000)).unwrap();
    let sc = dir.path().join("scenario.toml");
    let text = std::fs::read_to_string(corpus().join("mat-truncated/scenario.toml")).unwrap();
    std::fs::write(&sc, text).unwrap();
    expect_bounded(
        dir.path(),
        &sc,
        &[
            "plant.mat: data element 1, byte 128:",
            "more than the memory budget",
        ],
    );

    // An OP4 value format whose field width overflows the field positions.
    let dir = tempfile::tempdir().unwrap();
    let op4 = std::fs::read_to_string(corpus().join("op4-ascii-nan/plant.op4")).unwrap();
    std::fs::write(
        dir.path().join("plant.op4"),
        op4.replacen("1P,3E23.16", "1P,2E9223372036854775808", 1),
    )
    .unwrap();
    let text = std::fs::read_to_string(corpus().join("op4-ascii-nan/scenario.toml"))
        .unwrap()
        .replace(
            "\"../plant/",
            &format!("\"{}/", corpus().join("plant").display()),
        );
    let sc = dir.path().join("scenario.toml");
    std::fs::write(&sc, text).unwrap();
    expect_bounded(
        dir.path(),
        &sc,
        &[
            "plant.op4: line 1, matrix `KAA`: unsupported value format",
            "1P,2E9223372036854775808",
        ],
    );
}

/// A Level 5 MAT-file of one compressed element whose inflated tag declares an miMATRIX of
/// `n` bytes (the zlib stream is one stored block: the 8-byte tag only).
#[cfg(unix)]
fn mat_declaring(n: u32) -> Vec<u8> {
    let mut tag = Vec::new();
    tag.extend_from_slice(&14u32.to_le_bytes()); // miMATRIX
    tag.extend_from_slice(&n.to_le_bytes());
    let mut z = vec![0x78, 0x01, 0x01, 8, 0, !8u8, 0xFF];
    z.extend_from_slice(&tag);
    let (mut a, mut b) = (1u32, 0u32);
    for &x in &tag {
        a = (a + x as u32) % 65521;
        b = (b + a) % 65521;
    }
    z.extend_from_slice(&((b << 16) | a).to_be_bytes());
    let mut out = vec![b' '; 116];
    out[..10].copy_from_slice(b"MATLAB 5.0");
    out.extend_from_slice(&[0; 8]);
    out.extend_from_slice(&0x0100u16.to_le_bytes());
    out.extend_from_slice(b"IM");
    out.extend_from_slice(&15u32.to_le_bytes()); // miCOMPRESSED
    out.extend_from_slice(&(z.len() as u32).to_le_bytes());
    out.extend_from_slice(&z);
    out
}

#[cfg(unix)]
#[test]
fn encodings_are_named_with_their_place() {
    let plant = corpus().join("plant");
    let a = std::fs::read(plant.join("A.mtx")).unwrap();
    // A byte-order mark before the banner.
    let dir = tempfile::tempdir().unwrap();
    let mut bom = vec![0xEF, 0xBB, 0xBF];
    bom.extend_from_slice(&a);
    std::fs::write(dir.path().join("A.mtx"), bom).unwrap();
    let sc = hostile_scenario(dir.path(), "a", "A.mtx");
    expect_bounded(
        dir.path(),
        &sc,
        &["A.mtx: line 1: the file starts with a UTF-8 byte-order mark"],
    );
    // A Latin-1 byte in a comment on line 2.
    let dir = tempfile::tempdir().unwrap();
    let text = String::from_utf8(a).unwrap();
    let (banner, rest) = text.split_once('\n').unwrap();
    let mut bytes = format!("{banner}\n% M").into_bytes();
    let at = bytes.len();
    bytes.push(0xFC);
    bytes.extend_from_slice(b"ller\n");
    bytes.extend_from_slice(rest.as_bytes());
    std::fs::write(dir.path().join("A.mtx"), bytes).unwrap();
    let sc = hostile_scenario(dir.path(), "a", "A.mtx");
    let needle = format!("A.mtx: line 2: byte {at} (0xFC) is not valid UTF-8");
    expect_bounded(dir.path(), &sc, &[&needle]);
    // The scenario itself with a bad byte.
    let dir = tempfile::tempdir().unwrap();
    let sc = hostile_scenario(dir.path(), "a", &plant.join("A.mtx").to_string_lossy());
    let mut t = std::fs::read(&sc).unwrap();
    t.extend_from_slice(b"# caf\xE9\n");
    std::fs::write(&sc, &t).unwrap();
    let n_lines = t.iter().filter(|&&c| c == b'\n').count();
    let needle = format!("scenario.toml: line {n_lines}: byte {} (0xE9)", t.len() - 2);
    expect_bounded(dir.path(), &sc, &[&needle]);
}

#[cfg(unix)]
#[test]
fn sizes_asked_for_on_the_command_line_or_in_a_scenario_are_bounded() {
    let dir = tempfile::tempdir().unwrap();
    let sc = hostile_scenario(
        dir.path(),
        "a",
        &corpus().join("plant/A.mtx").to_string_lossy(),
    );
    let text = std::fs::read_to_string(&sc).unwrap();
    let line = text.lines().count() + 6;
    std::fs::write(
        &sc,
        format!("{text}\n[[analyses]]\nname = \"s\"\nkind = \"sweep\"\nfreq_hz = [1.0, 100.0]\npoints = 1000000\n"),
    )
    .unwrap();
    let needle =
        format!("scenario.toml:{line}:10: analysis 's': points must be between 2 and 100000");
    expect_bounded(dir.path(), &sc, &[&needle]);

    let work = tempfile::tempdir().unwrap();
    let sc = corpus().join("../../../scenarios/example-plant.toml");
    let (code, err, _) = run_bounded(
        &["run".into(), s(&sc), "--threads".into(), "1000000".into()],
        work.path(),
    );
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("--threads 1000000: at most 1024 worker threads"),
        "{err}"
    );
    assert_eq!(std::fs::read_dir(work.path()).unwrap().count(), 0);
}

// ---------------------------------------------------------------------------------------------
// Faults `check` used to pass and `run` failed on late (or not at all): each is refused by both
// at its own line, once, under the memory limit, with nothing written.
// ---------------------------------------------------------------------------------------------

/// The example scenario with its data files named absolutely, edited by `edit`, in a fresh
/// folder: (folder, scenario path, text).
#[cfg(unix)]
fn example_edited(edit: impl Fn(String) -> String) -> (tempfile::TempDir, PathBuf, String) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let text = std::fs::read_to_string(root.join("example-plant.toml"))
        .unwrap()
        .replace(
            "\"data/example-plant/",
            &format!("\"{}/", root.join("data/example-plant").display()),
        );
    let text = edit(text);
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("scenario.toml");
    std::fs::write(&p, &text).unwrap();
    (dir, p, text)
}

/// The 1-based line of the first line of `text` that contains `needle`.
fn line_of(text: &str, needle: &str) -> usize {
    text.lines()
        .position(|l| l.contains(needle))
        .unwrap_or_else(|| panic!("`{needle}` not in the scenario"))
        + 1
}

/// The example scenario without its analyses, so that cases add their own.
#[cfg(unix)]
fn without_analyses(t: String) -> String {
    t.split("[[analyses]]").next().unwrap().to_string()
}

#[cfg(unix)]
#[test]
fn names_that_become_file_names_are_checked_at_their_line() {
    for (bad, shown, problem) in [
        ("a/b", "a/b", "contains the path separator `/`"),
        ("..", "..", "starts with a dot"),
        (
            "nul\\u0000byte",
            "nul\\0byte",
            "contains the control character U+0000",
        ),
        (
            "tab\\tname",
            "tab\\tname",
            "contains the control character U+0009",
        ),
    ] {
        let (dir, sc, text) =
            example_edited(|t| t.replace("name = \"vertical-hub\"", &format!("name = \"{bad}\"")));
        let line = line_of(&text, &format!("name = \"{bad}\""));
        let needle = format!("scenario.toml:{line}:8: load case name '{shown}' {problem}");
        expect_bounded(dir.path(), &sc, &[&needle, "1 problem"]);
    }
    let long = "v".repeat(300);
    let (dir, sc, text) =
        example_edited(|t| t.replace("name = \"nb-response\"", &format!("name = \"{long}\"")));
    let line = line_of(&text, &long);
    let needle = format!(
        "scenario.toml:{line}:8: analysis name 'vvvvvvvvvvvvvvvvvvvvvvvvvvvvvvvv… (300 bytes)' is 300 bytes long"
    );
    expect_bounded(dir.path(), &sc, &[&needle, "1 problem"]);
    let (dir, sc, text) = example_edited(|t| t.replace("name = \"msa+davi\"", "name = \"x/y\""));
    let line = line_of(&text, "name = \"x/y\"");
    let needle = format!("scenario.toml:{line}:8: device set name 'x/y'");
    expect_bounded(dir.path(), &sc, &[&needle, "1 problem"]);
}

#[cfg(unix)]
#[test]
fn two_analyses_writing_one_file_are_refused_with_both_lines() {
    // `a` on load case `b-c` and `a-b` on load case `c` would both write `a-b-c.svg`.
    let (dir, sc, text) = example_edited(|t| {
        without_analyses(t).replace("name = \"vertical-hub\"", "name = \"b-c\"")
            + "[[load_cases]]\nname = \"c\"\nforces = [{ channel = \"hub.fz\", amplitude = 10.0 }]\n\n\
               [[analyses]]\nname = \"a\"\nkind = \"harmonic\"\nload_cases = [\"b-c\"]\n\n\
               [[analyses]]\nname = \"a-b\"\nkind = \"harmonic\"\nload_cases = [\"c\"]\n"
    });
    let first = line_of(&text, "name = \"a\"");
    let second = line_of(&text, "name = \"a-b\"");
    let needle = format!(
        "scenario.toml:{second}:8: analysis 'a-b' on load case 'c' and analysis 'a' on load case 'b-c' (line {first}) would both write 'a-b-c.svg'"
    );
    expect_bounded(dir.path(), &sc, &[&needle, "1 problem"]);
}

#[cfg(unix)]
#[test]
fn a_device_parameter_is_reported_at_its_own_key_or_value_once() {
    // A misspelt key: at the key, with the key it was meant to be, and no second error about
    // the key now missing, the set or the tuning that name the device.
    let (dir, sc, text) =
        example_edited(|t| t.replace("beater_mass_kg = 5.0", "beater_mass_g = 5.0"));
    let line = line_of(&text, "beater_mass_g");
    let col = text
        .lines()
        .nth(line - 1)
        .unwrap()
        .find("beater_mass_g")
        .unwrap()
        + 1;
    let needle = format!(
        "scenario.toml:{line}:{col}: device 'msa': the msa preset has no parameter 'beater_mass_g' (did you mean 'beater_mass_kg'?)"
    );
    expect_bounded(dir.path(), &sc, &[&needle, "1 problem"]);
    // A negative value and a NaN: at the value.
    for (value, message) in [
        (
            "-5.0",
            "device 'msa': params.beater_mass_kg is -5: it must be positive",
        ),
        (
            "nan",
            "device 'msa': params.beater_mass_kg must be a finite number, got NaN",
        ),
        (
            "1e300",
            "device 'msa': params.beater_mass_kg is 1e300: beyond any physical value",
        ),
    ] {
        let (dir, sc, text) = example_edited(|t| {
            t.replace("beater_mass_kg = 5.0", &format!("beater_mass_kg = {value}"))
        });
        let line = line_of(&text, &format!("beater_mass_kg = {value}"));
        let col = text.lines().nth(line - 1).unwrap().find(value).unwrap() + 1;
        let needle = format!("scenario.toml:{line}:{col}: {message}");
        expect_bounded(dir.path(), &sc, &[&needle, "1 problem"]);
    }
    // The largest double as a stiffness: its realization would overflow to -inf.
    let (dir, sc, text) = example_edited(|t| t.replace("61590.0", "1.7976931348623157e308"));
    let line = line_of(&text, "1.7976931348623157e308");
    let col = text.lines().nth(line - 1).unwrap().find("1.797").unwrap() + 1;
    let needle = format!(
        "scenario.toml:{line}:{col}: device 'msa': params.spring_stiffness_n_per_m is 1.7976931348623157e308: beyond any physical value"
    );
    expect_bounded(dir.path(), &sc, &[&needle, "1 problem"]);
    // A key given twice is named.
    let (dir, sc, text) =
        example_edited(|t| t.replace("lever_ratio = 4.0", "lever_ratio = 4.0, lever_ratio = 3.0"));
    let line = line_of(&text, "lever_ratio = 3.0");
    let needle = format!("scenario.toml:{line}:");
    expect_bounded(dir.path(), &sc, &[&needle, "duplicate key `lever_ratio`"]);
}

#[cfg(unix)]
#[test]
fn a_tuning_that_would_start_outside_its_bounds_is_refused_at_check() {
    let (dir, sc, text) = example_edited(|t| t.replace("lower = 2.0e4", "lower = 7.0e4"));
    let line = line_of(&text, "lower = 7.0e4");
    let col = text
        .lines()
        .nth(line - 1)
        .unwrap()
        .find("\"spring_stiffness")
        .unwrap()
        + 1;
    let needle = format!(
        "scenario.toml:{line}:{col}: analysis 'msa-tuning': the search would start from msa.spring_stiffness_n_per_m = 61590 (the device's value), outside the bounds [70000, 200000]"
    );
    expect_bounded(dir.path(), &sc, &[&needle, "1 problem"]);
}

#[cfg(unix)]
#[test]
fn a_sweep_from_zero_on_a_rigid_body_pole_is_refused_at_check() {
    // The example plant floats freely (two rigid-body poles at 0).
    let (dir, sc, text) = example_edited(|t| {
        t.replace(
            "freq_hz = [1.0, 100.0]",
            "freq_hz = [0.0, 100.0]\nlog = false",
        )
    });
    let line = line_of(&text, "freq_hz = [0.0, 100.0]");
    let needle = format!(
        "scenario.toml:{line}:11: analysis 'floor-sweep': the sweep starts at 0 Hz, where the plant has 2 poles (rigid-body modes, below 0.01 Hz)"
    );
    expect_bounded(dir.path(), &sc, &[&needle, "1 problem"]);
}

#[cfg(unix)]
#[test]
fn a_data_file_of_the_run_inside_the_output_folder_is_refused() {
    // The scenario outside, its matrices in the folder named as --out (with --force, which
    // lifts only the refusal of a folder that is not a result folder).
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("m");
    std::fs::create_dir(&data).unwrap();
    for f in ["A.mtx", "B.mtx", "C.mtx", "D.mtx"] {
        std::fs::copy(root.join("data/example-plant").join(f), data.join(f)).unwrap();
    }
    let text = std::fs::read_to_string(root.join("example-plant.toml"))
        .unwrap()
        .replace("\"data/example-plant/", "\"m/");
    let sc = dir.path().join("scenario.toml");
    std::fs::write(&sc, text).unwrap();
    let before = snapshot(dir.path());
    let work = tempfile::tempdir().unwrap();
    let (code, err, secs) = run_bounded(
        &[
            "run".into(),
            s(&sc),
            "--out".into(),
            s(&data),
            "--force".into(),
        ],
        work.path(),
    );
    assert_eq!(code, Some(1), "{err}");
    assert!(secs < 20.0);
    assert_eq!(err.matches("error:").count(), 1, "{err}");
    assert!(
        err.contains("A.mtx is an input of this run and lies inside the output folder"),
        "{err}"
    );
    assert_eq!(snapshot(dir.path()), before, "the inputs changed");
    assert_eq!(std::fs::read_dir(work.path()).unwrap().count(), 0);
}

#[cfg(unix)]
#[test]
fn frf_grids_and_threads_are_bounded() {
    let plant = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/data/example-plant");
    let work = tempfile::tempdir().unwrap();
    let out = work.path().join("g.csv");
    let args = |extra: &[&str]| -> Vec<String> {
        let mut v: Vec<String> = vec!["frf".into()];
        for (k, f) in [
            ("--a", "A.mtx"),
            ("--b", "B.mtx"),
            ("--c", "C.mtx"),
            ("--d", "D.mtx"),
        ] {
            v.push(k.into());
            v.push(s(&plant.join(f)));
        }
        v.push("--out".into());
        v.push(s(&out));
        v.extend(extra.iter().map(|x| x.to_string()));
        v
    };
    for (extra, needle) in [
        (
            &["--freq-hz", "1,10,1000000000"][..],
            "--freq-hz: 1000000000 frequency points asked for; at most 100000 are allowed",
        ),
        (
            &["--freq-hz", "1,10,5", "--threads", "1000000"][..],
            "--threads 1000000: at most 1024 worker threads",
        ),
    ] {
        let (code, err, secs) = run_bounded(&args(extra), work.path());
        assert_eq!(code, Some(1), "{err}");
        assert!(secs < 20.0);
        assert!(err.contains(needle), "{err}");
        assert_eq!(std::fs::read_dir(work.path()).unwrap().count(), 0);
    }
    // Standard output closed by its reader: a quiet end with status 0, the table complete.
    let quoted: Vec<String> = args(&["--freq-hz", "1,10,50"])
        .iter()
        .map(|a| format!("'{a}'"))
        .collect();
    let o = Command::new("bash")
        .arg("-c")
        .arg(format!(
            "'{}' {} | true; echo \"${{PIPESTATUS[0]}}\"",
            env!("CARGO_BIN_EXE_rotorvib"),
            quoted.join(" ")
        ))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(String::from_utf8_lossy(&o.stdout).trim(), "0", "{err}");
    assert!(!err.contains("panicked"), "{err}");
    let rows = std::fs::read_to_string(&out).unwrap().lines().count();
    assert!(rows > 50, "{rows} rows");
}

// ---------------------------------------------------------------------------------------------
// Numbers in messages print in their shortest form, and every count a scenario declares is held
// to a stated budget at its own line.
// ---------------------------------------------------------------------------------------------

/// The column (1-based) of `needle` in line `line` of `text`.
fn col_of(text: &str, line: usize, needle: &str) -> usize {
    text.lines().nth(line - 1).unwrap().find(needle).unwrap() + 1
}

#[cfg(unix)]
#[test]
fn numbers_in_messages_take_their_shortest_form() {
    for (from, to, at, message) in [
        (
            "amplitude = 1255.0",
            "amplitude = -1e300",
            "-1e300",
            "amplitude must be finite and non-negative, got -1e300",
        ),
        (
            "freq_hz = [1.0, 100.0]",
            "freq_hz = [1e300, 1.0]",
            "[1e300",
            "analysis 'floor-sweep': freq_hz must be [lo, hi] with 0 <= lo < hi (Hz), got [1e300, 1]",
        ),
        (
            "speed_band_percent = 5.0",
            "speed_band_percent = 1e300",
            "1e300",
            "analysis 'rotor-speed': speed_band_percent must lie in (0, 100), got 1e300",
        ),
        (
            "lower = 2.0e4",
            "lower = 3.0e300",
            "3.0e300",
            "analysis 'msa-tuning': bounds [3e300, 200000] must be finite with lower < upper",
        ),
    ] {
        let (dir, sc, text) = example_edited(|t| t.replace(from, to));
        let line = line_of(&text, to);
        let needle = format!(
            "scenario.toml:{line}:{}: {message}",
            col_of(&text, line, at)
        );
        expect_bounded(dir.path(), &sc, &[&needle]);
        // No number spelt out in full (1e300 has 301 digits).
        let (_, err, _) = run_bounded(&["check".into(), s(&sc)], dir.path());
        assert!(!err.contains("0000000000"), "a number in full:\n{err}");
    }
}

#[cfg(unix)]
#[test]
fn counts_a_scenario_declares_are_held_to_their_budget() {
    // A robust tuning of two variables: rotor speeds × load cases × (starts + 1) × 20 000
    // evaluations may not exceed 10⁸ closed-loop solves. 400 speeds and 8 starts are 7.2·10⁷;
    // 600 are 1.08·10⁸.
    let robust = |samples: usize| {
        move |t: String| {
            without_analyses(t)
                + &format!(
                    "[[analyses]]\nname = \"rt\"\nkind = \"robust-tune\"\ndevice_set = \"msa\"\n\
                     starts = 8\nsamples = {samples}\n\
                     tune = [{{ device = \"msa\", parameter = \"spring_stiffness_n_per_m\", lower = 2.0e4, upper = 2.0e5 }}, \
                     {{ device = \"msa\", parameter = \"beater_mass_kg\", lower = 1.0, upper = 10.0 }}]\n"
                )
        }
    };
    let (dir, sc, _) = example_edited(robust(400));
    let (code, err, _) = run_bounded(&["check".into(), s(&sc)], dir.path());
    assert_eq!(code, Some(0), "within the budget:\n{err}");
    let (dir, sc, text) = example_edited(robust(600));
    let line = line_of(&text, "samples = 600");
    let needle = format!(
        "scenario.toml:{line}:11: analysis 'rt': 600 rotor speeds × 1 load case × 9 searches (8 starts and a confirming one) × 20000 evaluations = 108000000 closed-loop solves in the worst case, more than the budget of 100000000"
    );
    expect_bounded(dir.path(), &sc, &[&needle, "1 problem"]);

    // A sweep's table: points × configurations × load cases × outputs rows, at most 2·10⁶.
    // 100 000 points × 4 configurations × 1 load case × 2 outputs = 8·10⁵ pass; with all five
    // outputs and a second load case, 4·10⁶ do not.
    let (dir, sc, _) = example_edited(|t| t.replace("points = 400", "points = 100000"));
    let (code, err, _) = run_bounded(&["check".into(), s(&sc)], dir.path());
    assert_eq!(code, Some(0), "within the budget:\n{err}");
    let (dir, sc, text) = example_edited(|t| {
        t.replace("points = 400", "points = 100000")
            .replace(
                "outputs = [\"cockpit.az\", \"seat.az\"]",
                "outputs = [\"gearbox.az\", \"roof.az\", \"cockpit.az\", \"cabin.az\", \"seat.az\"]",
            )
            .replace(
                "[[sensors]]\nchannel = \"cockpit.az\"",
                "[[load_cases]]\nname = \"roof\"\nforces = [{ channel = \"roof.fz\", amplitude = 100.0 }]\n\n[[sensors]]\nchannel = \"cockpit.az\"",
            )
    });
    let line = line_of(&text, "points = 100000");
    let needle = format!(
        "scenario.toml:{line}:10: analysis 'floor-sweep': 100000 points × 4 configurations × 2 load cases × 5 outputs = 4000000 table rows, more than the budget of 2000000"
    );
    expect_bounded(dir.path(), &sc, &[&needle, "1 problem"]);
}

#[cfg(unix)]
#[test]
fn a_folder_named_as_the_scenario_is_one_message_that_says_so_once() {
    let dir = tempfile::tempdir().unwrap();
    let sc = dir.path().join("scenario.toml");
    std::fs::create_dir(&sc).unwrap();
    let work = tempfile::tempdir().unwrap();
    for cmd in ["check", "run"] {
        let (code, err, secs) = run_bounded(&[cmd.into(), s(&sc)], work.path());
        assert_eq!(code, Some(1), "rotorvib {cmd}: {err}");
        assert!(secs < 20.0);
        assert!(!err.contains("panicked"), "{err}");
        assert_eq!(err.matches("error:").count(), 1, "{err}");
        assert!(err.contains("scenario.toml"), "{err}");
        for os in ["(os error", "Is a directory", "is a folder"] {
            assert!(err.matches(os).count() <= 1, "said twice:\n{err}");
        }
        assert_eq!(std::fs::read_dir(work.path()).unwrap().count(), 0);
    }
}
