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
pub fn parse_toml<T: serde::de::DeserializeOwned>(text: &str) -> Result<T, (Place, String)> {
    toml::from_str(text).map_err(|e: toml::de::Error| {
        let place = e
            .span()
            .map(|s| LineIndex::new(text).place(s.start))
            .unwrap_or(Place { line: 1, col: 1 });
        (place, e.message().trim().to_string())
    })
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

impl fmt::Display for Place {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}", self.line, self.col)
    }
}
