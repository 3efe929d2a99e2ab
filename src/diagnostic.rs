//! Diagnostics: what is wrong with a behaviour or patch file, where (file, line) and
//! in which field.

use std::fmt;
use std::path::{Path, PathBuf};

/// The largest text input read (behaviour, patch, scene, platform profile): far
/// above any real one (the demo scene is 5 KB), far below what would exhaust memory.
pub const MAX_SOURCE_BYTES: u64 = 16 << 20;

/// Read a text input file: a regular file of at most [`MAX_SOURCE_BYTES`]. A device
/// or a FIFO is refused before it is read (`behaviour = "/dev/zero"` in a scene was
/// read until memory ran out; a FIFO blocks forever); a directory is left for the
/// read to refuse, with the system's message.
///
/// # Errors
/// The I/O error; `InvalidInput` for a path that is not a regular file or
/// directory, `InvalidData` for a file over the limit.
pub fn read_source(path: &Path) -> std::io::Result<String> {
    use std::io::{Error, ErrorKind, Read as _};
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() && !meta.is_dir() {
        return Err(Error::new(
            ErrorKind::InvalidInput,
            "not a regular file (a device, FIFO or socket)",
        ));
    }
    let file = std::fs::File::open(path)?;
    let mut text = String::new();
    // `take`: a file that grows while it is read still stops at the limit.
    file.take(MAX_SOURCE_BYTES + 1).read_to_string(&mut text)?;
    if text.len() as u64 > MAX_SOURCE_BYTES {
        return Err(Error::new(
            ErrorKind::InvalidData,
            format!(
                "larger than the {} MiB a text input may be",
                MAX_SOURCE_BYTES >> 20
            ),
        ));
    }
    Ok(text)
}

/// One step of a path to a field: a table key or an array index.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Seg {
    /// A key in a table.
    Key(String),
    /// An index into an array.
    Index(usize),
}

/// A path to a field, e.g. `crossfader.layer[3].key`.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct FieldPath(pub Vec<Seg>);

impl FieldPath {
    /// The path of a top-level key.
    pub fn key(k: &str) -> Self {
        Self(vec![Seg::Key(k.to_owned())])
    }

    /// This path extended by a key.
    pub fn k(&self, k: &str) -> Self {
        let mut p = self.clone();
        p.0.push(Seg::Key(k.to_owned()));
        p
    }

    /// This path extended by an index.
    pub fn i(&self, i: usize) -> Self {
        let mut p = self.clone();
        p.0.push(Seg::Index(i));
        p
    }

    /// This path extended by a relative path written as text (`strike.position`,
    /// `modes[3].ratio`), the form in which models name their fields. Space around
    /// a dot or a bracket is not part of a key, as in TOML (`parameters . rpm`).
    pub fn join(&self, rel: &str) -> Self {
        let mut p = self.clone();
        for part in rel.split('.').map(str::trim).filter(|s| !s.is_empty()) {
            let (key, rest) = part.split_once('[').unwrap_or((part, ""));
            let key = key.trim();
            if !key.is_empty() {
                p.0.push(Seg::Key(key.to_owned()));
            }
            for idx in rest.split('[') {
                if let Ok(i) = idx.trim().trim_end_matches(']').trim().parse() {
                    p.0.push(Seg::Index(i));
                }
            }
        }
        p
    }
}

impl fmt::Display for FieldPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (n, seg) in self.0.iter().enumerate() {
            match seg {
                Seg::Key(k) if n == 0 => write!(f, "{k}")?,
                Seg::Key(k) => write!(f, ".{k}")?,
                Seg::Index(i) => write!(f, "[{i}]")?,
            }
        }
        Ok(())
    }
}

/// One problem in a behaviour or patch file.
///
/// Displayed as `file:line: field: message`, then `--> file:line:col`, the
/// offending line with a caret under the spot and, for a misspelt key or value,
/// "did you mean …?".
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Diagnostic {
    /// The file.
    pub file: PathBuf,
    /// 1-based line of the field, when known.
    pub line: Option<usize>,
    /// The field, e.g. `crossfader.layer[3].key` (empty for the file as a whole).
    pub field: String,
    /// What is wrong, in words.
    pub message: String,
    /// 1-based column (in characters) of the spot on its line, when known.
    pub column: Option<usize>,
    /// The offending line and a caret line under the spot, ready to print (empty
    /// when the spot is not known).
    pub excerpt: String,
    /// A suggestion, e.g. "did you mean `smoothing_ms`?".
    pub help: Option<String>,
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        if !self.field.is_empty() {
            write!(f, ": {}", self.field)?;
        }
        write!(f, ": {}", self.message)?;
        if let (Some(line), Some(col)) = (self.line, self.column) {
            let pad = " ".repeat(line.to_string().len());
            write!(f, "\n{pad}--> {}:{line}:{col}", self.file.display())?;
        }
        if !self.excerpt.is_empty() {
            write!(f, "\n{}", self.excerpt.trim_end())?;
        }
        if let Some(help) = &self.help {
            write!(f, "\n  = {help}")?;
        }
        Ok(())
    }
}

/// The candidate closest to `word` by edit distance, if it is close enough to be a
/// likely misspelling ("did you mean `smoothing_ms`?").
pub(crate) fn did_you_mean<'c>(
    word: &str,
    candidates: impl IntoIterator<Item = &'c str>,
) -> Option<String> {
    let limit = (word.chars().count() / 3).max(1);
    candidates
        .into_iter()
        .filter(|c| *c != word)
        .map(|c| (edit_distance(word, c), c))
        .filter(|(d, _)| *d <= limit)
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| format!("did you mean `{c}`?"))
}

/// Levenshtein distance, by characters (adjacent swaps count 1).
fn edit_distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().collect();
    let b: Vec<char> = b.chars().collect();
    let mut prev2: Vec<usize> = Vec::new();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for i in 1..=a.len() {
        let mut cur = vec![i; b.len() + 1];
        for j in 1..=b.len() {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            cur[j] = (prev[j] + 1).min(cur[j - 1] + 1).min(prev[j - 1] + cost);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                cur[j] = cur[j].min(prev2[j - 2] + 1);
            }
        }
        prev2 = std::mem::replace(&mut prev, cur);
    }
    prev[b.len()]
}

/// The words in backticks in a serde message (`unknown field `x`, expected one of
/// `a`, `b``): the first is what was written, the rest what was expected.
fn backticked(message: &str) -> Vec<&str> {
    message.split('`').skip(1).step_by(2).collect()
}

/// The name a file gives itself, else its file stem, else `fallback`.
pub(crate) fn name_or_stem(name: Option<&String>, path: &Path, fallback: &str) -> String {
    name.cloned().unwrap_or_else(|| {
        path.file_stem()
            .map_or_else(|| fallback.to_owned(), |s| s.to_string_lossy().into_owned())
    })
}

/// Collects diagnostics for one file, resolving field paths to line numbers.
pub(crate) struct Report<'a> {
    file: &'a Path,
    source: &'a str,
    doc: Option<toml_edit::Document<&'a str>>,
    /// Byte offsets of the source's newlines, so that a line number is a binary
    /// search: a file with thousands of problems (2,000 duplicated emitters in a
    /// 500 KB scene) took seconds to report when each line was counted from the top.
    newlines: Vec<usize>,
    pub(crate) diagnostics: Vec<Diagnostic>,
}

impl<'a> Report<'a> {
    pub(crate) fn new(file: &'a Path, source: &'a str) -> Self {
        Self {
            file,
            source,
            doc: toml_edit::Document::parse(source).ok(),
            newlines: source.match_indices('\n').map(|(i, _)| i).collect(),
            diagnostics: Vec::new(),
        }
    }

    /// The source deserialized as `T`. A parse error is recorded, located and with
    /// a did-you-mean, and gives `None`: every TOML file the crate reads (behaviours,
    /// patches, scenes, platform profiles) goes through here.
    pub(crate) fn parse<T: serde::de::DeserializeOwned>(&mut self) -> Option<T> {
        match toml::from_str(self.source) {
            Ok(v) => Some(v),
            Err(e) => {
                self.parse_error(&e);
                None
            }
        }
    }

    /// `value` when nothing was reported, else every problem found.
    pub(crate) fn finish<T>(self, value: T) -> Result<T, Vec<Diagnostic>> {
        if self.diagnostics.is_empty() {
            Ok(value)
        } else {
            Err(self.diagnostics)
        }
    }

    /// Line of a byte offset in the source.
    pub(crate) fn line_of(&self, offset: usize) -> usize {
        self.newlines.partition_point(|&n| n < offset) + 1
    }

    /// Where `path` is written: its value's span when the whole path is found and
    /// is a value, else the key span of it or of its nearest ancestor that is.
    fn span_of_path(&self, path: &FieldPath) -> Option<std::ops::Range<usize>> {
        let doc = self.doc.as_ref()?;
        let mut node = Node::Item(doc.as_item());
        let mut best = None;
        let mut whole = true;
        for seg in &path.0 {
            let Some((next, span)) = node.child(seg) else {
                whole = false;
                break;
            };
            best = span.or(best);
            node = next;
        }
        let value = match node {
            Node::Item(i) => i.as_value().and_then(toml_edit::Value::span),
            Node::Value(v) => v.span(),
            Node::Table(_) => None,
        };
        if whole && !path.0.is_empty() {
            value.or(best)
        } else {
            best
        }
    }

    /// Column (1-based, in characters) of `offset` and an excerpt: the line and a
    /// caret under `span` (clamped to the line).
    fn excerpt(&self, span: std::ops::Range<usize>) -> (usize, String) {
        let start = span.start.min(self.source.len());
        let line_start = self.source[..start].rfind('\n').map_or(0, |i| i + 1);
        let line_end = self.source[start..]
            .find('\n')
            .map_or(self.source.len(), |i| start + i);
        let text = self.source[line_start..line_end].trim_end_matches('\r');
        let col = self.source[line_start..start].chars().count() + 1;
        let end = span.end.clamp(start, line_end);
        let width = self.source[start..end].chars().count().max(1);
        let n = self.line_of(start).to_string();
        let pad = " ".repeat(n.len());
        let lead: String = self.source[line_start..start]
            .chars()
            .map(|c| if c == '\t' { '\t' } else { ' ' })
            .collect();
        (
            col,
            format!("{pad} |\n{n} | {text}\n{pad} | {lead}{}", "^".repeat(width)),
        )
    }

    fn push(
        &mut self,
        span: Option<std::ops::Range<usize>>,
        field: String,
        message: String,
        help: Option<String>,
    ) {
        let line = span.as_ref().map(|s| self.line_of(s.start));
        // A span over the whole file (a field missing at the top) marks no spot.
        let whole =
            |s: &std::ops::Range<usize>| s.start == 0 && s.end >= self.source.trim_end().len();
        let (column, excerpt) = match span.filter(|s| !whole(s)) {
            Some(s) => {
                let (c, e) = self.excerpt(s);
                (Some(c), e)
            }
            None => (None, String::new()),
        };
        self.diagnostics.push(Diagnostic {
            file: self.file.to_owned(),
            line,
            field,
            message,
            column,
            excerpt,
            help,
        });
    }

    /// Record a problem with the field at `path`.
    pub(crate) fn error(&mut self, path: &FieldPath, message: impl Into<String>) {
        self.error_help(path, message, None);
    }

    /// Record a problem with the field at `path`, with a suggestion.
    pub(crate) fn error_help(
        &mut self,
        path: &FieldPath,
        message: impl Into<String>,
        help: Option<String>,
    ) {
        let span = self.span_of_path(path);
        self.push(span, path.to_string(), message.into(), help);
    }

    /// Record a parse or type error, at its line and, where the span falls in a
    /// field, naming that field (`modal.strike.position: invalid type …`).
    ///
    /// A misspelt key or value gets "did you mean …?", and a shape mistake (an
    /// array of tables where one table belongs, or the other way round) is told in
    /// the file's terms: which brackets to write.
    pub(crate) fn parse_error(&mut self, e: &toml::de::Error) {
        let mut span = e.span();
        let message = e.message().trim().to_owned();
        // A missing field is reported at the table that lacks it (its header, its
        // `{`, or the top of the file), not at a field: name the missing one.
        if let Some(name) = backticked(&message)
            .first()
            .filter(|_| message.starts_with("missing field"))
        {
            let table = span.as_ref().and_then(|s| self.table_at(s.start));
            if table.is_none() {
                // The top level: no line of the file is the place.
                span = None;
            }
            let field = table.unwrap_or_default().join(name).to_string();
            self.push(span, field, plain(&message), None);
            return;
        }
        let path = span.as_ref().and_then(|s| {
            let doc = self.doc.as_ref()?;
            path_at(Node::Item(doc.as_item()), s.start, &FieldPath::default())
        });
        let field = path.as_ref().map(ToString::to_string).unwrap_or_default();
        let mut help = None;
        if message.starts_with("unknown field") || message.starts_with("unknown variant") {
            if let Some((word, expected)) = backticked(&message).split_first() {
                help = did_you_mean(word, expected.iter().copied());
            }
        }
        let message = match path.as_ref().and_then(|p| self.shape(p, &message)) {
            Some(m) => m,
            None => match span
                .as_ref()
                .and_then(|s| self.header_shape(s.start, &message))
            {
                Some(m) => m,
                None => plain(&message),
            },
        };
        self.push(span, field, message, help);
    }

    /// The table whose header (`[a.b]`, `[[a.b]]`) or inline `{` starts at `offset`;
    /// `None` for the top level.
    fn table_at(&self, offset: usize) -> Option<FieldPath> {
        let doc = self.doc.as_ref()?;
        table_path(Node::Item(doc.as_item()), offset, &FieldPath::default())
    }

    /// A shape mistake reported at a table header (`[[crossfader]]` where a table
    /// belongs; `[crossfader.layer]` twice where a list belongs).
    fn header_shape(&self, offset: usize, message: &str) -> Option<String> {
        let start = self.source[..offset.min(self.source.len())]
            .rfind('\n')
            .map_or(0, |i| i + 1);
        let line = self.source[start..].lines().next()?.trim();
        let line = line.split('#').next()?.trim();
        if let Some(name) = line.strip_prefix("[[").and_then(|l| l.strip_suffix("]]")) {
            if message.starts_with("invalid type") {
                let name = name.trim();
                return Some(format!(
                    "`[[{name}]]` makes a list of tables, but {name} is one table: \
                     write `[{name}]` (single brackets), once"
                ));
            }
        } else if let Some(name) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
            let name = name.trim();
            if message.contains("expected a sequence") || message.contains("expected an array") {
                return Some(format!(
                    "`[{name}]` is one table, but {name} is a list: write `[[{name}]]` \
                     (double brackets) before each entry"
                ));
            }
            if message.contains("duplicate key") {
                return Some(format!(
                    "`[{name}]` appears twice; a table is written once — if {name} is a \
                     list, write `[[{name}]]` (double brackets) before each entry"
                ));
            }
        }
        None
    }

    /// A shape mistake in the file's own terms, if `message` is one.
    fn shape(&self, path: &FieldPath, message: &str) -> Option<String> {
        let doc = self.doc.as_ref()?;
        let mut node = Node::Item(doc.as_item());
        for seg in &path.0 {
            node = node.child(seg)?.0;
        }
        let wants_table = message.contains("expected struct") || message.contains("expected a map");
        let wants_list =
            message.contains("expected a sequence") || message.contains("expected an array");
        let name = path.to_string();
        match node {
            Node::Item(toml_edit::Item::ArrayOfTables(_)) if wants_table => Some(format!(
                "`[[{name}]]` makes a list of tables, but {name} is one table: \
                 write `[{name}]` (single brackets), once"
            )),
            Node::Item(toml_edit::Item::Table(_)) if wants_list => Some(format!(
                "`[{name}]` is one table, but {name} is a list: write `[[{name}]]` \
                 (double brackets) before each entry"
            )),
            Node::Item(i) if wants_table && i.is_array() => Some(format!(
                "{name} is written as an array, but it is a table: `[{name}]` with its \
                 fields below, or `{{ key = value, … }}`"
            )),
            Node::Item(i) if wants_list && i.is_inline_table() => Some(format!(
                "{name} is written as a table, but it is a list: `[...]`, or `[[{name}]]` \
                 before each entry"
            )),
            _ => None,
        }
    }

    /// Record a problem at a known byte offset (from a parser error).
    #[allow(dead_code)] // parse_error has its own path now; kept for other callers
    pub(crate) fn error_at(
        &mut self,
        offset: Option<usize>,
        field: String,
        message: impl Into<String>,
    ) {
        self.push(offset.map(|o| o..o + 1), field, message.into(), None);
    }
}

/// serde's names for TOML's shapes, in TOML's words.
fn plain(message: &str) -> String {
    let mut m = message.to_owned();
    if let Some(i) = m.find("expected struct ") {
        let end = m[i + 16..]
            .find(|c: char| !c.is_alphanumeric() && c != '_')
            .map_or(m.len(), |j| i + 16 + j);
        m.replace_range(i..end, "expected a table");
    }
    m.replace("expected a sequence", "expected an array")
        .replace("invalid type: sequence", "invalid type: array")
        .replace("invalid type: map", "invalid type: table")
}

/// The table (a `[header]` table, an entry of a `[[list]]`, or an inline table) whose
/// span starts at `offset`.
fn table_path(node: Node<'_>, offset: usize, at: &FieldPath) -> Option<FieldPath> {
    let starts = |span: Span| span.is_some_and(|s| s.start == offset);
    let t = node.table_like()?;
    for (k, item) in t.iter() {
        let here = at.k(k);
        let found = match item {
            toml_edit::Item::Table(table) if starts(table.span()) => Some(here),
            toml_edit::Item::ArrayOfTables(a) => a.iter().enumerate().find_map(|(i, table)| {
                if starts(table.span()) {
                    Some(here.i(i))
                } else {
                    table_path(Node::Table(table), offset, &here.i(i))
                }
            }),
            toml_edit::Item::Value(v) => value_table_path(v, offset, &here),
            _ => table_path(Node::Item(item), offset, &here),
        };
        if found.is_some() {
            return found;
        }
    }
    None
}

/// [`table_path`] inside a value: an inline table, or an array holding them.
fn value_table_path(v: &toml_edit::Value, offset: usize, at: &FieldPath) -> Option<FieldPath> {
    if v.as_inline_table().is_some() && v.span().is_some_and(|s| s.start == offset) {
        return Some(at.clone());
    }
    if let Some(arr) = v.as_array() {
        return arr
            .iter()
            .enumerate()
            .find_map(|(i, v)| value_table_path(v, offset, &at.i(i)));
    }
    table_path(Node::Value(v), offset, at)
}

/// The deepest field whose key or value span holds `offset`.
fn path_at(node: Node<'_>, offset: usize, at: &FieldPath) -> Option<FieldPath> {
    let holds =
        |span: Span| span.is_some_and(|s| s.start <= offset && offset < s.end.max(s.start + 1));
    if let Some(t) = node.table_like() {
        for (k, _) in t.iter() {
            let (key, item) = t.get_key_value(k)?;
            let here = at.k(k);
            if let Some(deeper) = path_at(Node::Item(item), offset, &here) {
                return Some(deeper);
            }
            let value_span = item.as_value().and_then(toml_edit::Value::span);
            if holds(key.span()) || holds(value_span) {
                return Some(here);
            }
        }
        return None;
    }
    match node {
        Node::Item(toml_edit::Item::ArrayOfTables(a)) => a
            .iter()
            .enumerate()
            .find_map(|(i, t)| path_at(Node::Table(t), offset, &at.i(i))),
        Node::Item(item) => {
            let arr = item.as_array()?;
            array_path(arr, offset, at)
        }
        Node::Value(v) => array_path(v.as_array()?, offset, at),
        Node::Table(_) => None,
    }
}

fn array_path(arr: &toml_edit::Array, offset: usize, at: &FieldPath) -> Option<FieldPath> {
    arr.iter().enumerate().find_map(|(i, v)| {
        let here = at.i(i);
        path_at(Node::Value(v), offset, &here)
            .or_else(|| v.span().filter(|s| s.contains(&offset)).map(|_| here))
    })
}

/// A place in a parsed TOML document, whichever of toml_edit's three types holds it.
enum Node<'d> {
    Item(&'d toml_edit::Item),
    Value(&'d toml_edit::Value),
    Table(&'d toml_edit::Table),
}

type Span = Option<std::ops::Range<usize>>;

impl<'d> Node<'d> {
    fn table_like(&self) -> Option<&'d dyn toml_edit::TableLike> {
        match *self {
            Node::Item(i) => i.as_table_like(),
            Node::Value(v) => v.as_inline_table().map(|t| t as &dyn toml_edit::TableLike),
            Node::Table(t) => Some(t),
        }
    }

    fn child(&self, seg: &Seg) -> Option<(Node<'d>, Span)> {
        match seg {
            Seg::Key(k) => {
                let (key, item) = self.table_like()?.get_key_value(k)?;
                Some((Node::Item(item), key.span()))
            }
            Seg::Index(i) => match *self {
                Node::Item(toml_edit::Item::ArrayOfTables(a)) => {
                    let t = a.get(*i)?;
                    Some((Node::Table(t), t.span()))
                }
                Node::Item(item) => {
                    let v = item.as_array()?.get(*i)?;
                    Some((Node::Value(v), v.span()))
                }
                Node::Value(v) => {
                    let v = v.as_array()?.get(*i)?;
                    Some((Node::Value(v), v.span()))
                }
                Node::Table(_) => None,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{FieldPath, Report};

    #[test]
    fn a_line_number_counts_the_newlines_before_its_offset() {
        let source = "a = 1\n\n[b]\r\nc = \"é\"\n\nlast";
        let report = Report::new(std::path::Path::new("t.toml"), source);
        for offset in
            (0..=source.len() + 3).filter(|&o| o > source.len() || source.is_char_boundary(o))
        {
            let counted = source[..offset.min(source.len())].matches('\n').count() + 1;
            assert_eq!(report.line_of(offset), counted, "offset {offset}");
        }
    }

    #[test]
    fn a_joined_path_ignores_space_around_dots_and_brackets() {
        let p = FieldPath::key("patch");
        assert_eq!(p.join("modes[3].ratio").to_string(), "patch.modes[3].ratio");
        assert_eq!(
            p.join(" modes [ 3 ] . ratio ").to_string(),
            "patch.modes[3].ratio"
        );
        assert_eq!(
            p.join("parameters . rpm").to_string(),
            "patch.parameters.rpm"
        );
        assert_eq!(p.join("").to_string(), "patch");
    }
}
