//! Patch files: variations, `vary`, loops, errors and the `synth` command.

use std::path::{Path, PathBuf};

use animaudio::synth::{ModelKind, Patch, PatchError, Rendered, SynthOptions};

use crate::util::{animaudio, patches, TempDir};

/// A committed one-shot patch (the first in name order whose model renders one
/// take per variation), as text with its path.
fn one_shot() -> (String, PathBuf) {
    for p in patches() {
        let patch = Patch::load(&p).unwrap_or_else(|e| panic!("{e}"));
        if patch.file.model != ModelKind::Combustion && patch.file.loop_crossfade.is_none() {
            return (std::fs::read_to_string(&p).expect("readable"), p);
        }
    }
    panic!("no one-shot patch under samples/synth");
}

/// The text with top-level `key = value` set.
fn set_top(source: &str, key: &str, value: toml::Value) -> String {
    let mut doc: toml::Table = source.parse().expect("parses");
    doc.insert(key.to_owned(), value);
    toml::to_string(&doc).expect("serialises")
}

fn render(text: &str, path: &Path, variations: u32, seed: u64) -> Vec<Rendered> {
    let patch = Patch::parse(text, path).unwrap_or_else(|e| panic!("{e}"));
    let opts = SynthOptions {
        variations: Some(variations),
        seed: Some(seed),
        quality: Some(animaudio::Quality::Draft),
        model_level: false,
    };
    patch.render(&opts).unwrap_or_else(|e| panic!("{e}"))
}

/// Shortened, and without the patch's own `vary` (tests set their own).
fn short(text: &str) -> String {
    let mut doc: toml::Table = set_top(text, "seconds", toml::Value::Float(0.2))
        .parse()
        .expect("parses");
    doc.remove("vary");
    toml::to_string(&doc).expect("serialises")
}

#[test]
fn variations_are_numbered_distinct_and_deterministic() {
    let (text, path) = one_shot();
    let text = short(&text);
    let a = render(&text, &path, 3, 5);
    let b = render(&text, &path, 3, 5);
    assert_eq!(a, b, "same seed, same clips");
    let patch = Patch::parse(&text, &path).unwrap();
    let stems: Vec<&str> = a.iter().map(|r| r.stem.as_str()).collect();
    let want: Vec<String> = (1..=3).map(|i| format!("{}_{i:02}", patch.name)).collect();
    assert_eq!(stems, want);
    for i in 0..3 {
        for j in i + 1..3 {
            assert_ne!(a[i].clip, a[j].clip, "variations {i} and {j} are identical");
        }
    }
    let c = render(&text, &path, 3, 6);
    assert_ne!(a[0].clip, c[0].clip, "another seed, other clips");
    // Variation k does not depend on how many variations are rendered.
    let single = render(&text, &path, 2, 5);
    assert_eq!(single[1].clip, a[1].clip);
}

#[test]
fn vary_draws_only_the_setting_and_leaves_the_model_noise_alone() {
    let (text, path) = one_shot();
    let text = short(&text);
    let patch = Patch::parse(&text, &path).unwrap();
    let field = patch
        .fields()
        .into_iter()
        .find(|f| f.min < f.value && f.value < f.max && f.value.fract() != 0.0)
        .expect("a continuous setting");
    let vary = |lo: f64, hi: f64| {
        let mut doc: toml::Table = text.parse().unwrap();
        let mut t = toml::Table::new();
        t.insert(
            field.name.clone(),
            toml::Value::Array(vec![lo.into(), hi.into()]),
        );
        doc.insert("vary".into(), toml::Value::Table(t));
        toml::to_string(&doc).unwrap()
    };
    let plain = render(&text, &path, 2, 9);
    // A degenerate range draws the written value: bit-identical to no vary at all.
    let same = render(&vary(field.value, field.value), &path, 2, 9);
    assert_eq!(plain, same);
    let lo = field.min + 0.1 * (field.value - field.min);
    let varied = render(&vary(lo, field.value), &path, 2, 9);
    assert_ne!(
        plain[0].clip, varied[0].clip,
        "varying {} changed nothing",
        field.name
    );
    // A range reaching outside the field's own range is refused, naming vary.<field>.
    let bad = vary(field.min - (field.max - field.min) - 1.0, field.value);
    match Patch::parse(&bad, &path) {
        Err(PatchError::Invalid(d)) => assert!(
            d.iter()
                .any(|d| d.field.starts_with("vary") && d.line.is_some()),
            "{d:?}"
        ),
        other => panic!("out-of-range vary accepted: {other:?}"),
    }
}

#[test]
fn loop_crossfade_makes_a_seamless_whole_clip_loop() {
    let (text, path) = one_shot();
    let text = set_top(&short(&text), "loop_crossfade", toml::Value::Float(0.05));
    let r = render(&text, &path, 1, 3);
    let clip = &r[0].clip;
    let lp = clip.loop_points.expect("a loop");
    assert_eq!((lp.start, lp.end), (0, clip.frames()));
    assert_eq!(
        clip.frames(),
        9600,
        "0.2 s at 48 kHz, the crossfade folded in"
    );
}

fn error_of(text: &str) -> Vec<animaudio::Diagnostic> {
    match Patch::parse(text, Path::new("p.toml")) {
        Err(PatchError::Invalid(d)) => d,
        other => panic!("accepted: {other:?}"),
    }
}

#[test]
fn bad_patches_name_file_line_and_field() {
    let d = error_of("model = \"banjo\"\n");
    assert_eq!(d[0].line, Some(1));
    assert_eq!(d[0].field, "model", "{d:?}");
    let (text, _) = one_shot();
    let d = error_of(&set_top(&text, "variations", toml::Value::Integer(0)));
    assert!(
        d.iter()
            .any(|d| d.field == "variations" && d.line.is_some()),
        "{d:?}"
    );
    let d = error_of(&set_top(&text, "seconds", toml::Value::Float(f64::NAN)));
    assert!(d.iter().any(|d| d.field == "seconds"), "{d:?}");
    let d = error_of(&set_top(&text, "colour", toml::Value::Float(1.0)));
    assert!(d[0].message.contains("colour"), "{d:?}");
    let d = error_of("model = \"wind\"\n");
    assert!(d[0].message.contains("[wind]"), "{d:?}");
    assert!(d[0].to_string().starts_with("p.toml:1: model:"), "{}", d[0]);
    match Patch::load("no/such/patch.toml") {
        Err(e @ PatchError::Read { .. }) => assert!(e.to_string().contains("no/such/patch.toml")),
        other => panic!("{other:?}"),
    }
}

#[test]
fn synth_command_writes_numbered_variations_and_inspect_lists_units() {
    let (text, path) = one_shot();
    let dir = TempDir::new("synth-cli");
    let patch_path = dir.path("p.toml");
    std::fs::write(&patch_path, short(&text)).unwrap();
    let out = dir.path("clip.wav");
    let o = animaudio(&[
        "synth",
        patch_path.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--variations",
        "3",
        "--seed",
        "4",
        "--quality",
        "draft",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for i in 1..=3 {
        let f = dir.path(&format!("clip_{i:02}.wav"));
        let clip = animaudio::clip::load_wav(&f).unwrap_or_else(|e| panic!("{e}"));
        assert!(clip.peak() > 0.0);
    }
    let o = animaudio(&["inspect", path.to_str().unwrap()]);
    assert!(o.status.success());
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(s.contains("settings ["), "{s}");
    let bad = dir.path("bad.toml");
    std::fs::write(&bad, set_top(&text, "variations", toml::Value::Integer(0))).unwrap();
    let o = animaudio(&["validate", bad.to_str().unwrap()]);
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("bad.toml:") && e.contains("variations"), "{e}");
}
