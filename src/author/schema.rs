//! JSON Schemas of behaviour and patch files (feature `schema`), for editors: taplo
//! completes and checks fields against them when a file starts with
//! `#:schema ./behaviour.schema.json`.
//!
//! The behaviour schema is derived (schemars) from the very types the parser reads
//! into, serde attributes and all, so the two cannot drift apart. The patch schema
//! takes each model's table from the model's own field list (`Model::fields`: the
//! unit, range and description of every number) and its defaults; a key neither
//! lists (an optional setting off by default) is not checked there.

use serde_json::{json, Map, Value};

use super::new::{defaults, MODELS};
use crate::behavior::BehaviorFile;

/// The JSON Schema (draft 2020-12) of a behaviour file.
pub fn behaviour() -> Value {
    let mut s = serde_json::to_value(schemars::schema_for!(BehaviorFile)).unwrap_or_default();
    if let Some(o) = s.as_object_mut() {
        o.insert("title".into(), json!("animaudio behaviour"));
        o.insert(
            "description".into(),
            json!(
                "A behaviour: one algorithm, its settings, parameters and bank (behaviors/*.toml)."
            ),
        );
    }
    s
}

/// The JSON Schema (draft 2020-12) of a platform profile (`platforms/*.toml`),
/// derived from [`Platform`](crate::platform::Platform); codec fields are strings
/// (`pcm16`, `ima`, `xbox-adpcm`, `ps-adpcm`, `dsp-adpcm`).
pub fn platform() -> Value {
    let mut s =
        serde_json::to_value(schemars::schema_for!(crate::platform::Platform)).unwrap_or_default();
    let codecs: Vec<&str> = crate::codec::Codec::ALL.iter().map(|c| c.name()).collect();
    if let Some(o) = s.as_object_mut() {
        o.insert("title".into(), json!("animaudio platform profile"));
        if let Some(props) = o.get_mut("properties").and_then(Value::as_object_mut) {
            for key in ["one_shot_codec", "loop_codec"] {
                props.insert(
                    key.into(),
                    json!({"enum": codecs, "description": "Codec name."}),
                );
            }
        }
    }
    s
}

/// The JSON Schema (draft 2020-12) of a scene file, derived from the types the
/// scene parser reads into.
pub fn scene() -> Value {
    let mut s =
        serde_json::to_value(schemars::schema_for!(crate::scene::SceneFile)).unwrap_or_default();
    if let Some(o) = s.as_object_mut() {
        o.insert("title".into(), json!("animaudio scene"));
        o.insert(
            "description".into(),
            json!("A scene: a listener, emitters (behaviours placed in the world) and the effects they use (scenes/*.toml)."),
        );
    }
    s
}

/// The JSON Schema (draft 2020-12) of a synthesis patch.
pub fn patch() -> Value {
    let mut props = Map::new();
    let names: Vec<&str> = MODELS.iter().map(|(n, _)| *n).collect();
    props.insert("model".into(), json!({"description": "The model; its settings are in the table of the same name.", "enum": names}));
    props.insert(
        "name".into(),
        json!({"type": "string", "description": "Output stem; defaults to the file stem."}),
    );
    props.insert("output".into(), json!({"type": "string", "description": "Bank directory the clips are written to, relative to the patch file."}));
    props.insert("variations".into(), json!({"type": "integer", "minimum": 1, "maximum": 999, "default": 1, "description": "Number of variations rendered."}));
    props.insert("seed".into(), json!({"type": "integer", "minimum": 0, "default": 0, "description": "Seed of the variations."}));
    props.insert("seconds".into(), json!({"type": "number", "exclusiveMinimum": 0, "maximum": 600, "default": 1.0, "description": "Length of each take in seconds."}));
    props.insert(
        "sample_rate".into(),
        json!({"type": "integer", "default": 48000, "description": "Output rate in Hz."}),
    );
    props.insert("quality".into(), json!({"enum": ["draft", "game", "reference"], "default": "game", "description": "Tier used when the command line does not choose one."}));
    props.insert("peak_db".into(), json!({"type": "number", "minimum": -60, "maximum": 0, "description": "Normalise each variation's loudest sample to this level in dBFS."}));
    props.insert("loudness_lufs".into(), json!({"type": "number", "minimum": -60, "maximum": 0, "description": "Normalise each variation's integrated loudness (ITU-R BS.1770-4) to this many LUFS; peak_db is then a ceiling."}));
    props.insert("low_cut_hz".into(), json!({"type": "number", "minimum": 0, "maximum": 200, "default": 20, "description": "Second-order high-pass every take goes through, Hz (0 turns it off; say why)."}));
    props.insert("loop_crossfade".into(), json!({"type": "number", "exclusiveMinimum": 0, "description": "Make each take a seamless loop with a crossfade of this many seconds."}));
    props.insert("vary".into(), json!({"type": "object", "description": "Settings that vary per variation: setting path → [low, high].", "additionalProperties": {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2}}));
    for (name, kind) in MODELS {
        let (table, fields) = defaults(*kind);
        let mut model = Map::new();
        // The keys the defaults write, typed by their values …
        for (k, v) in &table {
            model.insert(k.clone(), typed(v));
        }
        // … and every number the model lists, with its unit, range and meaning.
        for f in &fields {
            let key = f.name.split(['.', '[']).next().unwrap_or(&f.name);
            if key != f.name {
                model
                    .entry(key.to_owned())
                    .or_insert_with(|| json!({"type": ["object", "array"]}));
                continue;
            }
            let unit = if f.unit.is_empty() {
                String::new()
            } else {
                format!(" ({})", f.unit)
            };
            model.insert(
                key.to_owned(),
                json!({"type": "number", "minimum": f.min, "maximum": f.max, "description": format!("{}{unit}", f.about)}),
            );
        }
        props.insert(
            kind.table().to_owned(),
            json!({"type": "object", "description": format!("Settings of the {name} model."), "properties": model}),
        );
    }
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "animaudio patch",
        "description": "A physical-modelling synthesis patch (samples/synth/*.toml).",
        "type": "object",
        "required": ["model"],
        "additionalProperties": false,
        "properties": props,
    })
}

/// A schema for a value of the type `v` has.
fn typed(v: &toml::Value) -> Value {
    match v {
        toml::Value::String(_) => json!({"type": "string"}),
        toml::Value::Integer(_) => json!({"type": "integer"}),
        toml::Value::Float(_) => json!({"type": "number"}),
        toml::Value::Boolean(_) => json!({"type": "boolean"}),
        toml::Value::Array(_) => json!({"type": "array"}),
        toml::Value::Table(_) => json!({"type": "object"}),
        toml::Value::Datetime(_) => json!({}),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scene_schema_names_the_effects_and_emitter_fields() {
        let s = scene().to_string();
        for word in [
            "emitter",
            "listener",
            "rt60_s",
            "max_m",
            "reverb_send_db",
            "inverse-clamped",
            "ceiling_dbtp",
        ] {
            assert!(s.contains(word), "{word} missing");
        }
    }

    #[test]
    fn behaviour_schema_names_every_table_and_field() {
        let s = behaviour().to_string();
        for word in [
            "crossfader",
            "smoothing_ms",
            "equal-gain",
            "rate_limits",
            "cluster_size",
            "no-repeat",
        ] {
            assert!(s.contains(word), "schema lacks {word}");
        }
    }

    #[test]
    fn patch_schema_knows_the_keys_of_every_committed_patch() {
        let s = patch();
        let props = s["properties"].as_object().unwrap();
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("samples/synth");
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            let t: toml::Table = std::fs::read_to_string(&p).unwrap().parse().unwrap();
            for (k, v) in &t {
                assert!(
                    props.contains_key(k),
                    "{}: {k} not in the schema",
                    p.display()
                );
                // A model's table: where the schema types a key, the file agrees.
                if let (Some(model), toml::Value::Table(t)) = (props[k].get("properties"), v) {
                    for (k2, v2) in t {
                        let Some(ty) = model.get(k2).and_then(|m| m.get("type")) else {
                            continue;
                        };
                        let want = typed(v2)["type"].clone();
                        let ok = ty == &want
                            || (want == "integer" && ty == "number")
                            || ty.as_array().is_some_and(|a| a.contains(&want));
                        assert!(
                            ok,
                            "{}: {k}.{k2} is {want}, the schema says {ty}",
                            p.display()
                        );
                    }
                }
            }
        }
    }
}
