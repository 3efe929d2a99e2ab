//! `edit`: changes to a behaviour or patch on its [`toml_edit`] document, so that
//! comments, ordering and formatting survive and only the edited value changes.

use std::path::Path;

use toml_edit::{ArrayOfTables, DocumentMut, Item, Table, TableLike, Value};

use super::{check, AuthorError};
use crate::behavior::{FieldPath, Seg};

/// What kind of file is edited: it decides how the result is checked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileKind {
    /// A behaviour (`algorithm = …`).
    Behaviour,
    /// A synthesis patch (`model = …`).
    Patch,
}

impl FileKind {
    /// What `source` is: a patch names a `model` and no `algorithm`.
    pub fn of(source: &str) -> Self {
        match source.parse::<DocumentMut>() {
            Ok(d) if d.contains_key("model") && !d.contains_key("algorithm") => FileKind::Patch,
            _ => FileKind::Behaviour,
        }
    }
}

/// One edit.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Edit {
    /// `set PATH VALUE`: give a field a value (`crossfader.law equal-gain`,
    /// `crossfader.layer[2].key 2500`). VALUE is read as TOML (`4000`, `true`,
    /// `[0.5, 2.0]`), and as a string when it is not TOML (`equal-gain`).
    Set {
        /// The field, as diagnostics write it.
        path: String,
        /// The value, as typed.
        value: String,
    },
    /// `add TABLE KEY=VALUE …`: append an entry to an array of tables (`layer` is
    /// short for the algorithm's: `crossfader.layer`).
    Add {
        /// The array of tables.
        table: String,
        /// Its fields, in order.
        fields: Vec<(String, String)>,
    },
    /// `remove TABLE N` (entry N, from 0, of an array of tables) or `remove PATH`
    /// (a field).
    Remove {
        /// The array of tables, or the field.
        path: String,
        /// The entry to remove, for an array of tables.
        index: Option<usize>,
    },
    /// `param add NAME --min A --max B --default C [--smoothing-ms S] [--values a,b]`.
    ParamAdd {
        /// The parameter.
        name: String,
        /// Lowest value.
        min: f64,
        /// Highest value.
        max: f64,
        /// Value before the game sets one.
        default: f64,
        /// Smoothing, ms.
        smoothing_ms: Option<f64>,
        /// A switch's value names.
        values: Vec<String>,
    },
    /// `param remove NAME`.
    ParamRemove {
        /// The parameter.
        name: String,
    },
}

/// The edits `edit` understands, for help and errors.
pub const EDIT_USAGE: &str = "  set PATH VALUE              set a field: set crossfader.law equal-gain
  add TABLE KEY=VALUE...      append to an array of tables: add layer clip=engine_on_8000 key=8000 set=on
  remove TABLE N              remove entry N (from 0): remove layer 3
  remove PATH                 remove a field: remove crossfader.filter_q
  param add NAME --min A --max B --default C [--smoothing-ms S] [--values a,b,c]
  param remove NAME";

fn bad(msg: impl Into<String>) -> AuthorError {
    AuthorError::Edit(msg.into())
}

fn number(what: &str, w: Option<&&str>) -> Result<f64, AuthorError> {
    let w = w.ok_or_else(|| bad(format!("{what} needs a number")))?;
    match w.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(bad(format!("{what}: {w:?} is not a finite number"))),
    }
}

impl Edit {
    /// Parse an edit from its words (`["set", "crossfader.law", "equal-gain"]`).
    ///
    /// # Errors
    /// [`AuthorError::Edit`] saying what was expected.
    pub fn parse(words: &[&str]) -> Result<Self, AuthorError> {
        let usage = || {
            bad(format!(
                "unknown edit {:?}; the edits are:\n{EDIT_USAGE}",
                words.join(" ")
            ))
        };
        Ok(match words {
            ["set", path, value] => Edit::Set {
                path: (*path).to_owned(),
                value: (*value).to_owned(),
            },
            ["set", path, rest @ ..] if !rest.is_empty() => Edit::Set {
                path: (*path).to_owned(),
                value: rest.join(" "),
            },
            ["add", table, fields @ ..] if !fields.is_empty() => Edit::Add {
                table: (*table).to_owned(),
                fields: fields
                    .iter()
                    .map(|f| {
                        f.split_once('=')
                            .map(|(k, v)| (k.trim().to_owned(), v.trim().to_owned()))
                            .ok_or_else(|| bad(format!("add: {f:?} is not KEY=VALUE")))
                    })
                    .collect::<Result<_, _>>()?,
            },
            ["remove", path] => Edit::Remove {
                path: (*path).to_owned(),
                index: None,
            },
            ["remove", table, n] => Edit::Remove {
                path: (*table).to_owned(),
                index: Some(n.parse().map_err(|_| {
                    bad(format!("remove: {n:?} is not an entry number (0, 1, 2 …)"))
                })?),
            },
            ["param", "remove", name] => Edit::ParamRemove {
                name: (*name).to_owned(),
            },
            ["param", "add", name, opts @ ..] => {
                let (mut min, mut max, mut default, mut smoothing, mut values) =
                    (None, None, None, None, Vec::new());
                let mut it = opts.iter();
                while let Some(o) = it.next() {
                    let (flag, inline) = match o.split_once('=') {
                        Some((f, v)) => (f, Some(v)),
                        None => (*o, None),
                    };
                    let mut arg = || inline.or_else(|| it.next().copied());
                    match flag {
                        "--min" => min = Some(number("--min", arg().as_ref())?),
                        "--max" => max = Some(number("--max", arg().as_ref())?),
                        "--default" => default = Some(number("--default", arg().as_ref())?),
                        "--smoothing-ms" | "--smoothing_ms" => {
                            smoothing = Some(number("--smoothing-ms", arg().as_ref())?);
                        }
                        "--values" => {
                            values = arg()
                                .ok_or_else(|| bad("--values needs a,b,c"))?
                                .split(',')
                                .map(|v| v.trim().to_owned())
                                .collect();
                        }
                        _ => {
                            return Err(bad(format!(
                                "param add: unknown option {o:?}\n{EDIT_USAGE}"
                            )))
                        }
                    }
                }
                if !values.is_empty() {
                    min = min.or(Some(0.0));
                    max = max.or(Some((values.len() - 1) as f64));
                    default = default.or(Some(0.0));
                }
                let need = |v: Option<f64>, f: &str| {
                    v.ok_or_else(|| bad(format!("param add {name}: needs {f}")))
                };
                let min = need(min, "--min")?;
                Edit::ParamAdd {
                    name: (*name).to_owned(),
                    min,
                    max: need(max, "--max")?,
                    default: default.unwrap_or(min),
                    smoothing_ms: smoothing,
                    values,
                }
            }
            _ => return Err(usage()),
        })
    }
}

/// Apply `edits` to `source` (the file at `path`) and check the result.
///
/// # Errors
/// [`AuthorError::Edit`] when an edit cannot be carried out (no such field, the
/// file does not parse), [`AuthorError::Invalid`] with the validation's
/// diagnostics when the result would be invalid.
pub fn edit_source(
    source: &str,
    path: &Path,
    kind: FileKind,
    edits: &[Edit],
) -> Result<String, AuthorError> {
    let mut doc: DocumentMut = source.parse().map_err(|e: toml_edit::TomlError| {
        bad(format!(
            "{}: does not parse, so it cannot be edited: {e}",
            path.display()
        ))
    })?;
    for e in edits {
        apply(&mut doc, e)?;
    }
    let text = doc.to_string();
    check(&text, path, kind)?;
    Ok(text)
}

/// A path as written (`crossfader.layer[3].key`, or `crossfader.layer.3.key`).
fn segments(path: &str) -> Result<Vec<Seg>, AuthorError> {
    let p = FieldPath::default().join(path);
    let mut segs = Vec::new();
    for s in p.0 {
        match s {
            Seg::Key(k) => match k.parse::<usize>() {
                Ok(i) if !segs.is_empty() => segs.push(Seg::Index(i)),
                _ => segs.push(Seg::Key(k)),
            },
            i => segs.push(i),
        }
    }
    if segs.is_empty() {
        return Err(bad(format!("{path:?} names no field")));
    }
    Ok(segs)
}

/// `law` → `crossfader.law` when the document has no top-level `law` but its
/// algorithm's table has one (or, for a table name, the algorithm's table is
/// where arrays of tables live).
fn resolve(doc: &DocumentMut, path: &str, table: bool) -> Result<Vec<Seg>, AuthorError> {
    let segs = segments(path)?;
    let Some(Seg::Key(first)) = segs.first() else {
        return Ok(segs);
    };
    if doc.contains_key(first) {
        return Ok(segs);
    }
    let algo = doc.get("algorithm").and_then(Item::as_str).or_else(|| {
        doc.get("model").and_then(Item::as_str).map(|m| {
            if m == "mass-spring" {
                "mass_spring"
            } else {
                m
            }
        })
    });
    if let Some(a) = algo {
        let known = doc
            .get(a)
            .and_then(Item::as_table_like)
            .is_some_and(|t| t.contains_key(first));
        if known || table {
            let mut v = vec![Seg::Key(a.to_owned())];
            v.extend(segs);
            return Ok(v);
        }
    }
    Ok(segs)
}

fn show(segs: &[Seg]) -> String {
    FieldPath(segs.to_vec()).to_string()
}

enum Place<'a> {
    Item(&'a mut Item),
    Table(&'a mut Table),
    Value(&'a mut Value),
}

impl<'a> Place<'a> {
    fn table_like(self) -> Option<&'a mut dyn TableLike> {
        match self {
            Place::Item(i) => i.as_table_like_mut(),
            Place::Table(t) => Some(t),
            Place::Value(v) => v.as_inline_table_mut().map(|t| t as &mut dyn TableLike),
        }
    }

    fn child(self, seg: &Seg) -> Option<Place<'a>> {
        match seg {
            Seg::Key(k) => self.table_like()?.get_mut(k).map(Place::Item),
            Seg::Index(i) => match self {
                Place::Item(Item::ArrayOfTables(a)) => a.get_mut(*i).map(Place::Table),
                Place::Item(Item::Value(v)) | Place::Value(v) => {
                    v.as_array_mut()?.get_mut(*i).map(Place::Value)
                }
                _ => None,
            },
        }
    }
}

/// The place at `segs` (all of them must exist).
fn walk<'a>(doc: &'a mut DocumentMut, segs: &[Seg]) -> Result<Place<'a>, AuthorError> {
    let mut place = Place::Item(doc.as_item_mut());
    for (n, seg) in segs.iter().enumerate() {
        place = place
            .child(seg)
            .ok_or_else(|| bad(format!("{}: no such field", show(&segs[..=n]))))?;
    }
    Ok(place)
}

/// VALUE as typed: TOML, or a string when it is not.
fn parse_value(text: &str) -> Value {
    match text.trim().parse::<Value>() {
        Ok(v) => v.decorated("", ""),
        Err(_) => Value::from(text),
    }
}

/// An integer where a float was (`key = 1000.0` set to `8000`) stays a float.
fn coerce(new: Value, like: Option<&Value>) -> Value {
    match (new, like) {
        (Value::Integer(i), Some(Value::Float(_))) => Value::from(*i.value() as f64),
        (v, _) => v,
    }
}

fn apply(doc: &mut DocumentMut, edit: &Edit) -> Result<(), AuthorError> {
    match edit {
        Edit::Set { path, value } => {
            let segs = resolve(doc, path, false)?;
            let (last, parent) = segs.split_last().expect("segments are never empty");
            let at = show(&segs);
            let place = walk(doc, parent)?;
            let new = parse_value(value);
            match last {
                Seg::Key(k) => {
                    let t = place
                        .table_like()
                        .ok_or_else(|| bad(format!("{}: not a table", show(parent))))?;
                    match t.get_mut(k) {
                        Some(Item::Value(old)) => {
                            let mut v = coerce(new, Some(old));
                            *v.decor_mut() = old.decor().clone();
                            *old = v;
                        }
                        Some(Item::None) | None => {
                            t.insert(k, Item::Value(new));
                        }
                        Some(_) => {
                            return Err(bad(format!("{at}: is a table; set one of its fields")))
                        }
                    }
                }
                Seg::Index(i) => {
                    let arr = match place {
                        Place::Item(Item::Value(v)) | Place::Value(v) => v.as_array_mut(),
                        _ => None,
                    }
                    .ok_or_else(|| bad(format!("{}: not an array", show(parent))))?;
                    let len = arr.len();
                    let old = arr
                        .get_mut(*i)
                        .ok_or_else(|| bad(format!("{at}: the array has {len} entries")))?;
                    let mut v = coerce(new, Some(old));
                    *v.decor_mut() = old.decor().clone();
                    *old = v;
                }
            }
        }
        Edit::Add { table, fields } => {
            let segs = resolve(doc, table, true)?;
            let at = show(&segs);
            let (last, parent) = segs.split_last().expect("segments are never empty");
            let Seg::Key(key) = last else {
                return Err(bad(format!("{at}: add appends to an array of tables")));
            };
            let after = last_position(doc.as_item());
            let t = walk(doc, parent)?
                .table_like()
                .ok_or_else(|| bad(format!("{}: not a table", show(parent))))?;
            let item = t
                .entry(key)
                .or_insert(Item::ArrayOfTables(ArrayOfTables::new()));
            let aot = item
                .as_array_of_tables_mut()
                .ok_or_else(|| bad(format!("{at}: not an array of tables ([[{at}]])")))?;
            let mut entry = Table::new();
            for (k, v) in fields {
                let like = aot.iter().find_map(|t| t.get(k).and_then(Item::as_value));
                entry.insert(k, Item::Value(coerce(parse_value(v), like)));
            }
            entry.decor_mut().set_prefix("\n");
            let pos = aot.iter().filter_map(Table::position).max();
            aot.push(entry);
            // Right after the last entry, before whatever follows it.
            let pos = pos.unwrap_or(after) + 1;
            shift_positions(doc.as_item_mut(), pos);
            if let Some(t) = walk(doc, &segs)?
                .into_aot()
                .and_then(|a| a.iter_mut().last())
            {
                t.set_position(Some(pos));
            }
        }
        Edit::Remove { path, index } => {
            let segs = resolve(doc, path, index.is_some())?;
            let at = show(&segs);
            let (last, parent) = segs.split_last().expect("segments are never empty");
            match index {
                Some(i) => {
                    let aot = walk(doc, &segs)?
                        .into_aot()
                        .ok_or_else(|| bad(format!("{at}: not an array of tables")))?;
                    if *i >= aot.len() {
                        return Err(bad(format!(
                            "{at}: there is no entry {i} (it has {}, numbered from 0)",
                            aot.len()
                        )));
                    }
                    aot.remove(*i);
                }
                None => {
                    let Seg::Key(k) = last else {
                        return Err(bad(format!(
                            "{at}: to remove an entry, write `remove TABLE N`"
                        )));
                    };
                    let t = walk(doc, parent)?
                        .table_like()
                        .ok_or_else(|| bad(format!("{}: not a table", show(parent))))?;
                    if t.remove(k).is_none() {
                        return Err(bad(format!("{at}: no such field")));
                    }
                }
            }
        }
        Edit::ParamAdd {
            name,
            min,
            max,
            default,
            smoothing_ms,
            values,
        } => {
            let after = doc
                .get("parameters")
                .and_then(Item::as_table)
                .and_then(|p| {
                    p.iter()
                        .filter_map(|(_, i)| i.as_table().and_then(Table::position))
                        .max()
                        .or(p.position())
                })
                .unwrap_or(0);
            let params = doc.entry("parameters").or_insert_with(|| {
                let mut t = Table::new();
                t.set_implicit(true);
                Item::Table(t)
            });
            let params = params
                .as_table_mut()
                .ok_or_else(|| bad("parameters: not a table"))?;
            if params.contains_key(name) {
                return Err(bad(format!(
                    "parameters.{name}: already exists (use `set parameters.{name}.max …`)"
                )));
            }
            let mut t = Table::new();
            t.insert("min", toml_edit::value(*min));
            t.insert("max", toml_edit::value(*max));
            t.insert("default", toml_edit::value(*default));
            if let Some(s) = smoothing_ms {
                t.insert("smoothing_ms", toml_edit::value(*s));
            }
            if !values.is_empty() {
                let arr: toml_edit::Array = values.iter().map(String::as_str).collect();
                t.insert("values", toml_edit::value(arr));
            }
            t.decor_mut().set_prefix("\n");
            params.insert(name, Item::Table(t));
            let pos = after + 1;
            shift_positions(doc.as_item_mut(), pos);
            if let Some(Item::Table(t)) = doc["parameters"]
                .as_table_mut()
                .and_then(|p| p.get_mut(name))
            {
                t.set_position(Some(pos));
            }
        }
        Edit::ParamRemove { name } => {
            let removed = doc
                .get_mut("parameters")
                .and_then(Item::as_table_like_mut)
                .and_then(|p| p.remove(name));
            if removed.is_none() {
                return Err(bad(format!("parameters.{name}: no such parameter")));
            }
        }
    }
    Ok(())
}

impl<'a> Place<'a> {
    fn into_aot(self) -> Option<&'a mut ArrayOfTables> {
        match self {
            Place::Item(Item::ArrayOfTables(a)) => Some(a),
            _ => None,
        }
    }
}

/// The largest table position in the document.
fn last_position(item: &Item) -> isize {
    let mut best = 0;
    visit(item, &mut |t| best = best.max(t.position().unwrap_or(0)));
    best
}

fn visit(item: &Item, f: &mut dyn FnMut(&Table)) {
    match item {
        Item::Table(t) => {
            f(t);
            for (_, i) in t.iter() {
                visit(i, f);
            }
        }
        Item::ArrayOfTables(a) => {
            for t in a.iter() {
                f(t);
                for (_, i) in t.iter() {
                    visit(i, f);
                }
            }
        }
        _ => {}
    }
}

/// Make room at `pos`: every table at or after it moves one down.
fn shift_positions(item: &mut Item, pos: isize) {
    fn table(t: &mut Table, pos: isize) {
        if let Some(p) = t.position().filter(|&p| p >= pos) {
            t.set_position(Some(p + 1));
        }
        for (_, i) in t.iter_mut() {
            shift_positions(i, pos);
        }
    }
    match item {
        Item::Table(t) => table(t, pos),
        Item::ArrayOfTables(a) => {
            for t in a.iter_mut() {
                table(t, pos);
            }
        }
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SRC: &str = "\
# top
name = \"x\" # the name
algorithm = \"crossfader\"

[parameters.rpm]
min = 800.0
max = 7000.0   # rev limit
default = 800.0

[crossfader]
drive = \"rpm\"
law = \"auto\"  # measured

[[crossfader.layer]]
clip = \"a\"
key = 1000.0

[[crossfader.layer]]
clip = \"b\"
key = 2000.0

# routes follow
[[crossfader.route]]
parameter = \"rpm\"
";

    fn run(words: &[&str]) -> String {
        let mut doc: DocumentMut = SRC.parse().unwrap();
        apply(&mut doc, &Edit::parse(words).unwrap()).unwrap();
        doc.to_string()
    }

    #[test]
    fn set_changes_only_the_value() {
        let out = run(&["set", "crossfader.law", "equal-gain"]);
        assert_eq!(out, SRC.replace("law = \"auto\"", "law = \"equal-gain\""));
        let out = run(&["set", "parameters.rpm.max", "8000"]);
        assert_eq!(out, SRC.replace("max = 7000.0", "max = 8000.0"));
        let out = run(&["set", "crossfader.layer[1].key", "2500"]);
        assert_eq!(out, SRC.replace("key = 2000.0", "key = 2500.0"));
        let out = run(&["set", "law", "equal-power"]);
        assert!(out.contains("law = \"equal-power\"  # measured"), "{out}");
    }

    #[test]
    fn add_goes_after_the_last_entry() {
        let out = run(&["add", "layer", "clip=c", "key=3000"]);
        let c = out.find("clip = \"c\"").expect(&out);
        assert!(
            c > out.find("clip = \"b\"").unwrap() && c < out.find("# routes").unwrap(),
            "{out}"
        );
        assert!(out.contains("key = 3000.0"), "{out}");
    }

    #[test]
    fn remove_and_params() {
        let out = run(&["remove", "layer", "0"]);
        assert!(
            !out.contains("clip = \"a\"") && out.contains("clip = \"b\""),
            "{out}"
        );
        let out = run(&[
            "param",
            "add",
            "speed",
            "--min",
            "0",
            "--max",
            "4",
            "--default",
            "1",
        ]);
        let s = out.find("[parameters.speed]").expect(&out);
        assert!(s < out.find("[crossfader]").unwrap(), "{out}");
        assert!(
            out.starts_with(&SRC[..SRC.find("[crossfader]").unwrap() - 1]),
            "{out}"
        );
        let mut doc: DocumentMut = SRC.parse().unwrap();
        assert!(apply(
            &mut doc,
            &Edit::parse(&["set", "crossfader.nope.x", "1"]).unwrap()
        )
        .is_err());
        assert!(apply(&mut doc, &Edit::parse(&["remove", "layer", "9"]).unwrap()).is_err());
    }
}
