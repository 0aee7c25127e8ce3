//! The docs show what the program does. Every `rotorvib` command in a fenced block of docs/
//! (written `rotorvib …` or `cargo run --release -- …`, an optional `$ ` prompt before it):
//!
//! - in a block whose info string is `sh` (runnable), runs as shown with the built binary and
//!   exits 0; it runs in a copy of the repository's scenarios/ so that nothing it writes lands in
//!   the repository;
//! - in any other block (`sh norun`: benchmarks, fuzzing, peer scripts, cluster examples; `text`
//!   or no info: usage lines with placeholders), is checked for syntax: its subcommand exists and
//!   every `--flag` it shows is one that `rotorvib <sub> --help` lists.
//!
//! The tables of docs/examples.md copied from a run of scenarios/generic-5-blade.toml are
//! compared with a fresh run's summary.json (PI to the two decimals shown, the added mass); every
//! table of docs/cli.md is compared with the program: an option table with its subcommand's
//! `--help`, and the `rotorvib frf` example's output (its plant line, the kernel chosen and every
//! peak row shown, as text) with the same command's fresh output.
//! Nothing compares timings: the shown commands' output is not compared as text.

use std::path::{Path, PathBuf};
use std::process::Command;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rotorvib"))
}

struct Shown {
    file: String,
    line: usize,
    runnable: bool,
    args: Vec<String>,
}

/// Every rotorvib command in a fenced block of docs/*.md.
fn shown_commands() -> Vec<Shown> {
    let mut out = Vec::new();
    let mut files: Vec<PathBuf> = std::fs::read_dir(repo().join("docs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    files.sort();
    for path in files {
        let text = std::fs::read_to_string(&path).unwrap();
        let mut info: Option<String> = None;
        for (i, line) in text.lines().enumerate() {
            if let Some(rest) = line.trim_start().strip_prefix("```") {
                info = match info {
                    None => Some(rest.trim().to_string()),
                    Some(_) => None,
                };
                continue;
            }
            let Some(info) = &info else { continue };
            let l = line.trim();
            let l = l.strip_prefix("$ ").unwrap_or(l);
            let l = l.split(" #").next().unwrap().trim();
            let rest = if let Some(r) = l.strip_prefix("rotorvib ") {
                r
            } else if let Some(r) = l.strip_prefix("cargo run --release -- ") {
                r
            } else {
                continue;
            };
            // A diagram's `rotorvib (crates/cli)` is no command: a subcommand is a lower-case word.
            let sub = rest.split_whitespace().next().unwrap_or("");
            if sub.is_empty() || !sub.chars().all(|c| c.is_ascii_lowercase() || c == '-') {
                continue;
            }
            let words: Vec<&str> = info.split_whitespace().collect();
            out.push(Shown {
                file: path.file_name().unwrap().to_string_lossy().into_owned(),
                line: i + 1,
                runnable: words.first() == Some(&"sh") && !words.contains(&"norun"),
                args: rest.split_whitespace().map(String::from).collect(),
            });
        }
    }
    out
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let target = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &target);
        } else {
            std::fs::copy(e.path(), &target).unwrap();
        }
    }
}

#[test]
fn every_command_in_the_docs_parses_and_the_runnable_ones_run() {
    let shown = shown_commands();
    assert!(
        shown.iter().filter(|s| s.runnable).count() >= 2,
        "the docs show runnable commands"
    );
    let work = tempfile::tempdir().unwrap();
    copy_dir(&repo().join("scenarios"), &work.path().join("scenarios"));
    let mut bad = Vec::new();
    for s in &shown {
        let place = format!("docs/{}:{}", s.file, s.line);
        let sub = &s.args[0];
        let help = bin().args([sub.as_str(), "--help"]).output().unwrap();
        if !help.status.success() {
            bad.push(format!("{place}: no subcommand '{sub}'"));
            continue;
        }
        let help = String::from_utf8_lossy(&help.stdout).into_owned();
        for flag in s.args.iter().filter(|a| a.starts_with("--")) {
            let name = flag.split('=').next().unwrap().trim_end_matches(']');
            if !help.contains(name) {
                bad.push(format!("{place}: '{sub}' has no flag {name}"));
            }
        }
        if s.runnable {
            let o = bin()
                .args(&s.args)
                .current_dir(work.path())
                .output()
                .unwrap();
            if !o.status.success() {
                bad.push(format!(
                    "{place}: `rotorvib {}` failed: {}",
                    s.args.join(" "),
                    String::from_utf8_lossy(&o.stderr)
                ));
            }
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

/// The rows `| set | J | J₀ | PI | added mass | … |` of the tables that follow `heading`.
fn table_rows(text: &str, after: &str) -> Vec<Vec<String>> {
    let start = text.find(after).expect("the table's heading");
    let mut rows = Vec::new();
    let mut in_table = false;
    for line in text[start..].lines() {
        if line.starts_with("| set | J") {
            in_table = true;
            continue;
        }
        if in_table {
            if !line.starts_with('|') {
                break;
            }
            if line.starts_with("|---") {
                continue;
            }
            rows.push(
                line.trim_matches('|')
                    .split('|')
                    .map(|c| c.trim().to_string())
                    .collect(),
            );
        }
    }
    rows
}

#[test]
fn the_example_tables_match_a_fresh_run() {
    let work = tempfile::tempdir().unwrap();
    let out = work.path().join("out");
    let o = bin()
        .arg("run")
        .arg(repo().join("scenarios/generic-5-blade.toml"))
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let records = summary["analyses"]
        .as_array()
        .unwrap()
        .iter()
        .find(|a| a["name"] == "nb-response")
        .unwrap()["records"]
        .as_array()
        .unwrap()
        .clone();
    let text = std::fs::read_to_string(repo().join("docs/examples.md")).unwrap();
    let msa = "msa1+msa2+msa3+msa4";
    let sets = [
        ("MSA", msa.to_string()),
        ("DAVI", "davi".to_string()),
        ("MVA", "mva".to_string()),
        ("MSA+MVA", format!("{msa}+mva")),
    ];
    let mut checked = 0;
    let tables = [
        ("vertical", "**Vertical hub force**"),
        ("in-plane", "**In-plane hub force**"),
    ];
    for (case, heading) in tables {
        for row in table_rows(&text, heading) {
            let (_, devices) = sets
                .iter()
                .find(|(n, _)| *n == row[0])
                .expect("a known set");
            let r = records
                .iter()
                .find(|r| {
                    r["load_case"] == case
                        && r["devices"]
                            .as_array()
                            .unwrap()
                            .iter()
                            .map(|d| d.as_str().unwrap())
                            .collect::<Vec<_>>()
                            .join("+")
                            == *devices
                })
                .unwrap_or_else(|| panic!("no record {case} / {devices}"));
            let pi = format!("{:+.2} %", r["pi_percent"].as_f64().unwrap()).replace("+-", "-");
            let pi_doc = row[3].replace('−', "-");
            assert_eq!(pi_doc, pi, "docs/examples.md {case} {}: PI", row[0]);
            let mass = format!("{:.2} kg", r["added_mass_kg"].as_f64().unwrap());
            assert_eq!(
                row[4], mass,
                "docs/examples.md {case} {}: added mass",
                row[0]
            );
            checked += 1;
        }
    }
    assert_eq!(checked, 8, "both tables of four sets were compared");
}

/// The `rotorvib frf` example of docs/cli.md: its command (with its `\` continuation lines) and
/// the rows of the peak table it shows, `output input peak at_hz`.
fn cli_frf_example(text: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let start = text
        .find("$ rotorvib frf ")
        .expect("docs/cli.md shows a frf run");
    let mut command = String::new();
    let mut lines = text[start..].lines();
    for line in lines.by_ref() {
        let l = line.trim().strip_prefix("$ ").unwrap_or(line.trim());
        match l.strip_suffix('\\') {
            Some(head) => {
                command.push_str(head);
                command.push(' ');
            }
            None => {
                command.push_str(l);
                break;
            }
        }
    }
    let mut rows = Vec::new();
    let mut in_table = false;
    for line in lines {
        if line.starts_with("```") {
            break;
        }
        if line.starts_with("output ") && line.contains("peak |G|") {
            in_table = true;
            continue;
        }
        if in_table {
            rows.push(line.split_whitespace().map(String::from).collect());
        }
    }
    let args = command
        .split_whitespace()
        .skip(1) // `rotorvib`
        .map(String::from)
        .collect();
    (args, rows)
}

#[test]
fn the_frf_peak_table_of_the_cli_guide_matches_a_fresh_run() {
    let text = std::fs::read_to_string(repo().join("docs/cli.md")).unwrap();
    let (mut args, rows) = cli_frf_example(&text);
    assert!(!rows.is_empty(), "docs/cli.md shows peak rows");
    // Same command, its output file in a temporary folder instead of results/.
    let work = tempfile::tempdir().unwrap();
    let at = args.iter().position(|a| a == "--out").expect("--out shown");
    args[at + 1] = work.path().join("frf.csv").to_string_lossy().into_owned();
    let o = bin().args(&args).current_dir(repo()).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    // The first output line (the plant's size, the frequency count).
    let block = &text[text.find("$ rotorvib frf ").unwrap()..];
    let line = |text: &str, prefix: &str| {
        text.lines()
            .find(|l| l.starts_with(prefix))
            .unwrap_or_else(|| panic!("no '{prefix}' line in:\n{text}"))
            .to_string()
    };
    assert_eq!(
        line(block, "plant: "),
        line(&stdout, "plant: "),
        "docs/cli.md frf plant line"
    );
    // The kernel line: the chosen kernel, its check, the count of channels without a response.
    let path_of = |t: &str| {
        t.lines()
            .find(|l| l.starts_with("path: "))
            .map(String::from)
    };
    let shown = path_of(&text[text.find("$ rotorvib frf ").unwrap()..]);
    assert!(
        shown.is_some(),
        "docs/cli.md shows the path line of the frf run"
    );
    assert_eq!(shown, path_of(&stdout), "docs/cli.md frf path line");
    for row in &rows {
        let fresh: Vec<&str> = stdout
            .lines()
            .map(|l| l.split_whitespace().collect::<Vec<_>>())
            .find(|w| w.len() == row.len() && w[0] == row[0] && w[1] == row[1])
            .unwrap_or_else(|| panic!("no peak row {} / {} in:\n{stdout}", row[0], row[1]));
        assert_eq!(
            fresh, *row,
            "docs/cli.md frf peak row {} / {}",
            row[0], row[1]
        );
    }
}

/// The long flags `rotorvib SUB --help` lists (`--help` and `--version` left out).
fn help_flags(sub: &str) -> Vec<String> {
    let o = bin().args([sub, "--help"]).output().unwrap();
    assert!(o.status.success(), "rotorvib {sub} --help");
    let mut flags: Vec<String> = String::from_utf8_lossy(&o.stdout)
        .split_whitespace()
        .filter_map(|w| w.strip_prefix("--"))
        .map(|w| {
            let n: String = w
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '-')
                .collect();
            format!("--{n}")
        })
        .filter(|f| f != "--help" && f != "--version" && f.len() > 2)
        .collect();
    flags.sort();
    flags.dedup();
    flags
}

/// Every pipe table of docs/cli.md with the `rotorvib SUB` section it stands in.
fn cli_tables(text: &str) -> Vec<(String, usize, Vec<Vec<String>>)> {
    let mut out: Vec<(String, usize, Vec<Vec<String>>)> = Vec::new();
    let mut section = String::new();
    let mut in_table = false;
    for (i, line) in text.lines().enumerate() {
        if let Some(h) = line.strip_prefix("## ") {
            section = h
                .split('`')
                .nth(1)
                .and_then(|c| c.strip_prefix("rotorvib "))
                .unwrap_or("")
                .to_string();
        }
        if !line.starts_with('|') {
            in_table = false;
            continue;
        }
        let cells: Vec<String> = line
            .trim()
            .trim_matches('|')
            .split('|')
            .map(|c| c.trim().to_string())
            .collect();
        if !in_table {
            out.push((section.clone(), i + 1, vec![cells]));
            in_table = true;
        } else if !cells[0].starts_with("---") {
            out.last_mut().unwrap().2.push(cells);
        }
    }
    out
}

/// Every table of docs/cli.md is compared with the program: an option table (first header
/// cell `option`) lists exactly the long flags of its section's subcommand, each once. A table
/// of another kind fails the test until it is given a comparison here, so no table can drift
/// unseen. The `rotorvib frf` example's output block is compared by the test beside.
#[test]
fn every_table_of_the_cli_guide_matches_the_program() {
    let text = std::fs::read_to_string(repo().join("docs/cli.md")).unwrap();
    let tables = cli_tables(&text);
    assert!(!tables.is_empty(), "docs/cli.md has tables");
    let mut bad = Vec::new();
    for (sub, line, rows) in &tables {
        let place = format!("docs/cli.md:{line}");
        if rows[0][0] != "option" {
            bad.push(format!(
                "{place}: a table with the header '{}' that no comparison covers",
                rows[0].join(" | ")
            ));
            continue;
        }
        let mut shown: Vec<String> = rows[1..]
            .iter()
            .flat_map(|r| {
                r[0].split(',')
                    .filter_map(|c| {
                        let c = c.trim().trim_matches('`');
                        c.starts_with("--")
                            .then(|| c.split_whitespace().next().unwrap().to_string())
                    })
                    .collect::<Vec<_>>()
            })
            .collect();
        shown.sort();
        let before = shown.len();
        shown.dedup();
        if shown.len() != before {
            bad.push(format!("{place}: a flag is listed twice"));
        }
        let program = help_flags(sub);
        for f in program.iter().filter(|f| !shown.contains(f)) {
            bad.push(format!(
                "{place}: `rotorvib {sub}` has {f}, the table does not list it"
            ));
        }
        for f in shown.iter().filter(|f| !program.contains(f)) {
            bad.push(format!(
                "{place}: the table lists {f}, `rotorvib {sub}` has no such flag"
            ));
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}
