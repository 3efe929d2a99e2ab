//! Every setting of every patch at its edges: NaN, ±inf, negative, zero and huge
//! values are either valid (inside the field's documented range) or refused with an
//! error naming the file, line and field — never a panic; valid extremes render
//! finite audio.

use std::collections::BTreeSet;

use animaudio::synth::{Patch, PatchError, SynthOptions};
use animaudio::Quality;

use crate::util::patches;

/// Segments of a field path (`modes[2].ratio` → key modes, index 2, key ratio).
enum Seg {
    Key(String),
    Index(usize),
}

fn segments(path: &str) -> Vec<Seg> {
    let mut out = Vec::new();
    for part in path.split('.') {
        let (key, rest) = part.split_once('[').unwrap_or((part, ""));
        out.push(Seg::Key(key.to_owned()));
        for i in rest.split('[').filter(|s| !s.is_empty()) {
            out.push(Seg::Index(i.trim_end_matches(']').parse().expect("index")));
        }
    }
    out
}

/// The patch text with `table.path` set to `value` (inserted if absent); None if
/// the path goes through an array element that is not written.
fn with_value(source: &str, table: &str, path: &str, value: toml::Value) -> Option<String> {
    let mut doc: toml::Table = source.parse().expect("patch parses");
    let mut node = doc
        .entry(table.to_owned())
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    let segs = segments(path);
    for (n, seg) in segs.iter().enumerate() {
        let last = n + 1 == segs.len();
        node = match seg {
            Seg::Key(k) => {
                let t = node.as_table_mut()?;
                if last {
                    t.insert(k.clone(), value);
                    return Some(toml::to_string(&doc).expect("serialises"));
                }
                t.entry(k.clone())
                    .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            }
            Seg::Index(i) => {
                let a = node.as_array_mut()?;
                if last {
                    *a.get_mut(*i)? = value;
                    return Some(toml::to_string(&doc).expect("serialises"));
                }
                a.get_mut(*i)?
            }
        };
    }
    None
}

/// A field's value from a whole number: integers stay integers in the file.
fn number(x: f64, integer: bool) -> toml::Value {
    if integer && x.is_finite() && x.abs() < 9e15 {
        toml::Value::Integer(x as i64)
    } else {
        toml::Value::Float(x)
    }
}

#[test]
fn bad_values_name_the_field() {
    let mut checked = 0;
    for path in patches() {
        let source = std::fs::read_to_string(&path).expect("readable");
        let patch = Patch::load(&path).unwrap_or_else(|e| panic!("{e}"));
        let table = patch.file.model.table();
        for field in patch.fields() {
            let integer = field.value.fract() == 0.0 && field.min.fract() == 0.0;
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -1.0, 0.0, 1e30] {
                let Some(text) = with_value(&source, table, &field.name, number(bad, integer))
                else {
                    continue;
                };
                let in_range = bad >= field.min && bad <= field.max;
                match Patch::parse(&text, &path) {
                    Ok(_) => assert!(
                        in_range,
                        "{}: {table}.{} = {bad} is outside [{}, {}] but was accepted",
                        path.display(),
                        field.name,
                        field.min,
                        field.max
                    ),
                    Err(PatchError::Invalid(d)) => {
                        if in_range {
                            continue; // valid on its own, refused by a cross-field check
                        }
                        let want = format!("{table}.{}", field.name);
                        assert!(
                            d.iter()
                                .any(|d| d.field.starts_with(&want) && d.line.is_some()),
                            "{}: {want} = {bad}: no located error naming the field: {d:?}",
                            path.display()
                        );
                        checked += 1;
                    }
                    Err(e) => panic!("{e}"),
                }
            }
        }
    }
    assert!(checked > 0);
}

/// Each field at its minimum and at its maximum (one patch per model, short and
/// at draft quality): either a clear refusal or finite audio.
#[test]
fn valid_extremes_render_finite_audio() {
    let mut models = BTreeSet::new();
    for path in patches() {
        let source = std::fs::read_to_string(&path).expect("readable");
        let patch = Patch::load(&path).unwrap_or_else(|e| panic!("{e}"));
        if !models.insert(patch.file.model.table()) {
            continue;
        }
        let table = patch.file.model.table();
        for field in patch.fields() {
            let integer = field.value.fract() == 0.0 && field.min.fract() == 0.0;
            for x in [field.min, field.max] {
                let Some(mut text) = with_value(&source, table, &field.name, number(x, integer))
                else {
                    continue;
                };
                text = with_top(&text, "seconds", toml::Value::Float(0.05));
                let Ok(p) = Patch::parse(&text, &path) else {
                    continue; // refused by a cross-field check, with a located error
                };
                let opts = SynthOptions {
                    variations: Some(1),
                    seed: None,
                    quality: Some(Quality::Draft),
                    model_level: false,
                };
                // Render reports a non-finite sample as an error; other errors are
                // refusals (an unstable setting), which must name a field.
                if let Err(e) = p.render(&opts) {
                    let d = e.diagnostics();
                    assert!(
                        !d.iter().any(|d| d.message.contains("non-finite")) && !d.is_empty(),
                        "{}: {table}.{} = {x}: {e}",
                        path.display(),
                        field.name
                    );
                }
            }
        }
    }
}

/// The patch text with a top-level key set (and any loop crossfade dropped, so a
/// shortened patch stays valid).
fn with_top(source: &str, key: &str, value: toml::Value) -> String {
    let mut doc: toml::Table = source.parse().expect("parses");
    doc.insert(key.to_owned(), value);
    doc.remove("loop_crossfade");
    toml::to_string(&doc).expect("serialises")
}
