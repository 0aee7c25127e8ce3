//! Names that become file names: the scenario's (its result folder), each analysis' (its table,
//! its UFF file), each load case's and device set's (plots and records).
//!
//! The rule is checked once, at validation, at the name's own line, so that `rotorvib check`
//! refuses what the result writer would refuse after the computation. The names of a run's
//! output files are formed here and nowhere else: the validator checks that no two analyses
//! write the same file, and the result writer takes the same names.

use super::*;
use crate::diag::Diagnostics;
use crate::schema::ScenarioSpec;
use std::collections::HashMap;

/// The longest name, in bytes, that may become part of a file name. A plot is named
/// `<analysis>-<load case>.svg`, so two names of this length still make a file name well under
/// the 255 bytes file systems allow.
pub const MAX_NAME_BYTES: usize = 96;

/// What is wrong with `name` as (part of) a file name, or `None` when it is fine: empty, longer
/// than [`MAX_NAME_BYTES`], a path separator, a NUL or other control character, a leading dot
/// (`.`, `..`, hidden files), or the marker `.rotorvib-` the result writer keeps for itself.
pub fn file_name_problem(name: &str) -> Option<String> {
    if name.is_empty() {
        return Some("is empty".into());
    }
    if name.len() > MAX_NAME_BYTES {
        return Some(format!(
            "is {} bytes long, more than the {MAX_NAME_BYTES} a name that becomes a file name may take",
            name.len()
        ));
    }
    if let Some(c) = name.chars().find(|c| matches!(c, '/' | '\\')) {
        return Some(format!("contains the path separator `{c}`"));
    }
    if let Some(c) = name.chars().find(|c| c.is_control()) {
        return Some(format!("contains the control character U+{:04X}", c as u32));
    }
    if name.starts_with('.') {
        return Some("starts with a dot".into());
    }
    if name.contains(".rotorvib-") {
        return Some("contains `.rotorvib-`, kept for the result writer's own files".into());
    }
    None
}

/// The CSV table of analysis `analysis`.
pub fn table_file_name(analysis: &str) -> String {
    format!("{analysis}.csv")
}

/// The plot of analysis `analysis` for load case `load_case` (harmonic bar charts and sweep
/// curves).
pub fn plot_file_name(analysis: &str, load_case: &str) -> String {
    format!("{analysis}-{load_case}.svg")
}

/// The UFF-58 file of sweep analysis `analysis`.
pub fn uff_file_name(analysis: &str) -> String {
    format!("{analysis}.uff")
}

/// The summary every run writes.
pub const SUMMARY_FILE_NAME: &str = "summary.json";

/// Reports `name` at `span` when it cannot be part of a file name; `what` says which name it is
/// (`analysis name`, `load case name`, …). Returns whether it is fine.
pub(crate) fn check_name(
    d: &mut Diagnostics,
    span: &std::ops::Range<usize>,
    what: &str,
    name: &str,
) -> bool {
    match file_name_problem(name) {
        Some(problem) => {
            d.at(
                span,
                format!(
                    "{what} '{}' {problem} (it names an output file)",
                    printable(name)
                ),
            );
            false
        }
        None => true,
    }
}

/// A name as a message can show it: control characters escaped, long names cut with their
/// length stated.
pub(crate) fn printable(name: &str) -> String {
    let escaped: String = name.escape_debug().collect();
    let escaped = escaped.replace("\\'", "'").replace("\\\"", "\"");
    if escaped.chars().count() > 40 {
        let head: String = escaped.chars().take(32).collect();
        format!("{head}… ({} bytes)", name.len())
    } else {
        escaped
    }
}

/// Every output file of the analyses with the analysis (and load case) that writes it; two
/// analyses that would write the same file are reported at the later one's name with the line of
/// the earlier one.
pub(crate) fn check_output_collisions(
    spec: &ScenarioSpec,
    analyses: &[Analysis],
    loads: &[LoadCase],
    d: &mut Diagnostics,
) {
    // Where each analysis name stands in the file (the validated analyses keep the file order
    // but drop the ones that failed, so they are found by name).
    let span_of = |name: &str| {
        spec.analyses
            .iter()
            .find(|a| a.get_ref().name.get_ref() == name)
            .map(|a| a.get_ref().name.span())
    };
    let mut seen: HashMap<String, (String, Option<String>)> = HashMap::new();
    seen.insert(SUMMARY_FILE_NAME.into(), (String::new(), None));
    for a in analyses {
        let mut files = vec![(table_file_name(&a.name), None)];
        if matches!(a.kind, AnalysisKind::Harmonic | AnalysisKind::Sweep { .. }) {
            for &lc in &a.load_cases {
                let lc = &loads[lc].name;
                files.push((plot_file_name(&a.name, lc), Some(lc.clone())));
            }
        }
        if matches!(a.kind, AnalysisKind::Sweep { .. }) {
            files.push((uff_file_name(&a.name), None));
        }
        for (file, lc) in files {
            match seen.get(&file) {
                Some((other, other_lc)) if other != &a.name => {
                    let Some(span) = span_of(&a.name) else {
                        continue;
                    };
                    let line = span_of(other).map(|s| d.index().span(&s).line).unwrap_or(0);
                    let whose = |n: &str, lc: &Option<String>| match lc {
                        Some(lc) => format!("analysis '{n}' on load case '{lc}'"),
                        None => format!("analysis '{n}'"),
                    };
                    d.at(
                        &span,
                        format!(
                            "{} and {} (line {line}) would both write '{file}': rename one",
                            whose(&a.name, &lc),
                            whose(other, other_lc)
                        ),
                    );
                }
                Some(_) => {}
                None => {
                    seen.insert(file, (a.name.clone(), lc));
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_that_cannot_be_file_names_are_named() {
        assert!(file_name_problem("nb-response").is_none());
        assert!(
            file_name_problem("a/b")
                .unwrap()
                .contains("path separator `/`")
        );
        assert!(
            file_name_problem("..")
                .unwrap()
                .contains("starts with a dot")
        );
        assert!(file_name_problem("a\0b").unwrap().contains("U+0000"));
        assert!(file_name_problem("").unwrap().contains("empty"));
        let long = "x".repeat(MAX_NAME_BYTES + 1);
        assert!(file_name_problem(&long).unwrap().contains("97 bytes long"));
        assert!(file_name_problem(&"x".repeat(MAX_NAME_BYTES)).is_none());
        // The longest plot name stays within what every file system allows.
        let a = "a".repeat(MAX_NAME_BYTES);
        assert!(plot_file_name(&a, &a).len() <= 200);
    }

    #[test]
    fn printable_names_escape_control_characters_and_cut_long_ones() {
        assert_eq!(printable("a\0b"), "a\\0b");
        let p = printable(&"y".repeat(300));
        assert!(
            p.ends_with("… (300 bytes)") && p.chars().count() < 50,
            "{p}"
        );
    }
}
