//! Diagnostics: what is wrong with a behaviour or patch file, where (file, line) and
//! in which field.

use std::fmt;
use std::path::{Path, PathBuf};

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
    /// `modes[3].ratio`), the form in which models name their fields.
    pub fn join(&self, rel: &str) -> Self {
        let mut p = self.clone();
        for part in rel.split('.').filter(|s| !s.is_empty()) {
            let (key, rest) = part.split_once('[').unwrap_or((part, ""));
            if !key.is_empty() {
                p.0.push(Seg::Key(key.to_owned()));
            }
            for idx in rest.split('[') {
                if let Ok(i) = idx.trim_end_matches(']').parse() {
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
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Diagnostic {
    /// The file.
    pub file: PathBuf,
    /// 1-based line of the field, when known.
    pub line: Option<usize>,
    /// The field, e.g. `crossfader.layer[3].key` (empty for the file as a whole).
    pub field: String,
    /// What is wrong, in words.
    pub message: String,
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
        write!(f, ": {}", self.message)
    }
}

/// Collects diagnostics for one file, resolving field paths to line numbers.
pub(crate) struct Report<'a> {
    file: &'a Path,
    source: &'a str,
    doc: Option<toml_edit::Document<&'a str>>,
    pub(crate) diagnostics: Vec<Diagnostic>,
}

impl<'a> Report<'a> {
    pub(crate) fn new(file: &'a Path, source: &'a str) -> Self {
        Self {
            file,
            source,
            doc: toml_edit::Document::parse(source).ok(),
            diagnostics: Vec::new(),
        }
    }

    /// Line of a byte offset in the source.
    pub(crate) fn line_of(&self, offset: usize) -> usize {
        self.source[..offset.min(self.source.len())]
            .matches('\n')
            .count()
            + 1
    }

    /// Line where `path` is written, or of its nearest ancestor that is.
    fn line_of_path(&self, path: &FieldPath) -> Option<usize> {
        let doc = self.doc.as_ref()?;
        let mut node = Node::Item(doc.as_item());
        let mut best = None;
        for seg in &path.0 {
            let Some((next, span)) = node.child(seg) else {
                break;
            };
            best = span.or(best);
            node = next;
        }
        best.map(|s| self.line_of(s.start))
    }

    /// Record a problem with the field at `path`.
    pub(crate) fn error(&mut self, path: &FieldPath, message: impl Into<String>) {
        let line = self.line_of_path(path);
        self.diagnostics.push(Diagnostic {
            file: self.file.to_owned(),
            line,
            field: path.to_string(),
            message: message.into(),
        });
    }

    /// Record a parse or type error, at its line and, where the span falls in a
    /// field, naming that field (`modal.strike.position: invalid type …`).
    pub(crate) fn parse_error(&mut self, e: &toml::de::Error) {
        let offset = e.span().map(|s| s.start);
        let field = offset
            .and_then(|o| {
                let doc = self.doc.as_ref()?;
                path_at(Node::Item(doc.as_item()), o, &FieldPath::default())
            })
            .map(|p| p.to_string())
            .unwrap_or_default();
        self.error_at(offset, field, e.message().trim().to_owned());
    }

    /// Record a problem at a known byte offset (from a parser error).
    pub(crate) fn error_at(
        &mut self,
        offset: Option<usize>,
        field: String,
        message: impl Into<String>,
    ) {
        let line = offset.map(|o| self.line_of(o));
        self.diagnostics.push(Diagnostic {
            file: self.file.to_owned(),
            line,
            field,
            message: message.into(),
        });
    }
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
