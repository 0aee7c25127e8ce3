//! Diagnostics: every scenario error with its file, line and column.

use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// A place in a scenario file: 1-based line and column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub struct Place {
    /// 1-based line.
    pub line: usize,
    /// 1-based column (in characters).
    pub col: usize,
}

/// Converts byte offsets of a source text into lines and columns.
#[derive(Debug, Clone)]
pub struct LineIndex {
    starts: Vec<usize>,
    text: String,
}

impl LineIndex {
    /// Indexes `text`.
    pub fn new(text: &str) -> Self {
        let mut starts = vec![0];
        starts.extend(text.match_indices('\n').map(|(i, _)| i + 1));
        LineIndex {
            starts,
            text: text.to_string(),
        }
    }

    /// The place of byte offset `offset`.
    pub fn place(&self, offset: usize) -> Place {
        let offset = offset.min(self.text.len());
        let line = match self.starts.binary_search(&offset) {
            Ok(i) => i,
            Err(i) => i - 1,
        };
        let start = self.starts[line];
        let col = self.text[start..offset].chars().count() + 1;
        Place {
            line: line + 1,
            col,
        }
    }

    /// The place of the start of a span.
    pub fn span(&self, span: &Range<usize>) -> Place {
        self.place(span.start)
    }
}

/// One problem found in a scenario.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Diagnostic {
    /// Where, when known.
    pub place: Option<Place>,
    /// What is wrong, lower-case, naming the entry.
    pub message: String,
}

/// Collects every validation problem of a scenario, so that they are reported together.
#[derive(Debug, Clone)]
pub struct Diagnostics {
    file: PathBuf,
    index: LineIndex,
    items: Vec<Diagnostic>,
}

impl Diagnostics {
    /// An empty collection for `file` whose text is `text`.
    pub fn new(file: &Path, text: &str) -> Self {
        Diagnostics {
            file: file.to_path_buf(),
            index: LineIndex::new(text),
            items: Vec::new(),
        }
    }

    /// Records a problem at a span of the file.
    pub fn at(&mut self, span: &Range<usize>, message: impl Into<String>) {
        let place = Some(self.index.span(span));
        self.items.push(Diagnostic {
            place,
            message: message.into(),
        });
    }

    /// Records a problem without a place.
    pub fn general(&mut self, message: impl Into<String>) {
        self.items.push(Diagnostic {
            place: None,
            message: message.into(),
        });
    }

    /// True when nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// The problems, in file order (general ones last).
    pub fn into_items(mut self) -> Vec<Diagnostic> {
        self.items.sort_by_key(|d| {
            d.place.unwrap_or(Place {
                line: usize::MAX,
                col: 0,
            })
        });
        self.items
    }

    /// The file.
    pub fn file(&self) -> &Path {
        &self.file
    }

    /// The line index of the file.
    pub fn index(&self) -> &LineIndex {
        &self.index
    }
}

/// Parses a TOML document into `T`. A syntax error or an unknown key (every schema table denies
/// them) comes back with its place (line 1, column 1 when the parser gives none) and the
/// parser's message, for the caller's own error type.
///
/// The parser's words are completed where they leave the user guessing: a duplicate key is
/// named, and an unknown key gets the nearest allowed one.
pub fn parse_toml<T: serde::de::DeserializeOwned>(text: &str) -> Result<T, (Place, String)> {
    toml::from_str(text).map_err(|e: toml::de::Error| {
        let place = e
            .span()
            .map(|s| LineIndex::new(text).place(s.start))
            .unwrap_or(Place { line: 1, col: 1 });
        let mut message = e.message().trim().to_string();
        if message == "duplicate key"
            && let Some(key) = e.span().and_then(|s| text.get(s))
        {
            let key = key.trim();
            if !key.is_empty() && key.len() <= 200 {
                message = format!("duplicate key `{key}`");
            }
        }
        if let Some(hint) = unknown_field_hint(&message) {
            message.push_str(&hint);
        }
        (place, message)
    })
}

/// For serde's `unknown field `x`, expected one of `a`, `b`` (or `expected `a``): the nearest
/// allowed key, as ` (did you mean `a`?)`.
fn unknown_field_hint(message: &str) -> Option<String> {
    let rest = message.strip_prefix("unknown field `")?;
    let (word, rest) = rest.split_once('`')?;
    let allowed: Vec<&str> = rest.split('`').skip(1).step_by(2).collect();
    did_you_mean(word, &allowed).map(|m| format!(" (did you mean `{m}`?)"))
}

/// Formats diagnostics as `file:line:col: message`, one per line.
pub fn format_diagnostics(file: &Path, items: &[Diagnostic]) -> String {
    let mut out = String::new();
    for d in items {
        match d.place {
            Some(p) => out.push_str(&format!(
                "{}:{}:{}: {}\n",
                file.display(),
                p.line,
                p.col,
                d.message
            )),
            None => out.push_str(&format!("{}: {}\n", file.display(), d.message)),
        }
    }
    out
}

/// A number as messages print it, and a number as the user means it (the rules live in
/// rotorvib-ss, which every crate that words a message can reach).
pub use rotorvib_ss::{as_meant, num};

/// A TOML value as a message shows it: numbers by [`num`], other values in TOML syntax.
pub fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(f) => num(*f),
        other => other.to_string(),
    }
}

/// The candidate nearest to `word` by edit distance (insertions, deletions, substitutions), if
/// it is near enough to be a slip: at most a third of the word's length, and at most 3.
pub fn did_you_mean<'a>(word: &str, candidates: &[&'a str]) -> Option<&'a str> {
    let limit = (word.chars().count() / 3).clamp(1, 3);
    candidates
        .iter()
        .map(|c| (edit_distance(word, c), *c))
        .filter(|(d, _)| *d <= limit)
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| c)
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, &cb) in b.iter().enumerate() {
            cur[j + 1] = (prev[j] + usize::from(ca != cb))
                .min(prev[j + 1] + 1)
                .min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

impl fmt::Display for Place {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}", self.line, self.col)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parser_messages_name_the_key() {
        #[derive(serde::Deserialize, Debug)]
        #[serde(deny_unknown_fields)]
        #[allow(dead_code)]
        struct T {
            beater_mass_kg: Option<f64>,
            lever_ratio: Option<f64>,
        }
        let (p, m) = parse_toml::<T>("lever_ratio = 1\nbeater_mass_g = 2\n").unwrap_err();
        assert_eq!(p.line, 2);
        assert!(m.contains("did you mean `beater_mass_kg`?"), "{m}");
        let (p, m) = parse_toml::<T>("lever_ratio = 1\nlever_ratio = 2\n").unwrap_err();
        assert_eq!(p.line, 2);
        assert!(m.contains("duplicate key `lever_ratio`"), "{m}");
    }

    #[test]
    fn a_slip_finds_its_key() {
        let keys = ["beater_mass_kg", "spring_stiffness_n_per_m", "lever_ratio"];
        assert_eq!(did_you_mean("beater_mass_g", &keys), Some("beater_mass_kg"));
        assert_eq!(did_you_mean("lever_ration", &keys), Some("lever_ratio"));
        assert_eq!(did_you_mean("colour", &keys), None);
    }
}
