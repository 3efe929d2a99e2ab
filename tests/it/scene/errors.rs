//! Bad scene files: every problem is `file:line: field: message`.

use animaudio::scene::Scene;
use animaudio::CompileOptions;

use super::write_tone;
use crate::util::TempDir;

fn first(dir: &TempDir, text: &str) -> String {
    let path = dir.path("bad.toml");
    std::fs::write(&path, text).unwrap();
    let err = match Scene::load(&path) {
        Err(e) => e,
        Ok(s) => s.compile(&CompileOptions::default()).expect_err("accepted"),
    };
    let d = &err.diagnostics()[0];
    format!(
        "{}:{}: {}: {}",
        d.file.file_name().unwrap().to_string_lossy(),
        d.line.unwrap_or(0),
        d.field,
        d.message
    )
}

#[test]
fn each_mistake_names_its_line_and_field() {
    let dir = TempDir::new("scene-errors");
    write_tone(&dir);
    let e = "[[emitter]]\nname = \"a\"\nbehaviour = \"tone.toml\"\n";
    let cases: [(String, &str); 8] = [
        (format!("{e}speeed = 3.0\n"), "bad.toml:4: emitter[0].speeed: unknown field `speeed`"),
        (format!("{e}effects = [\"air\"]\n"), "bad.toml:4: emitter[0].effects[0]: `air` is not declared: add an [effects.air] table"),
        (
            format!("[effects.distance]\nreference_m = 5.0\nmax_m = 2.0\n{e}"),
            "bad.toml:3: effects.distance.max_m: 2 must be greater than reference_m (5)",
        ),
        (
            format!("{e}path = [[0.0, 1.0, 0.0, 0.0], [0.0, 2.0, 0.0, 0.0]]\n"),
            "bad.toml:4: emitter[0].path[1]: time 0 must be after the previous key's (0)",
        ),
        (
            format!("[effects.reverb]\nrt60_s = 90.0\n{e}"),
            "bad.toml:2: effects.reverb.rt60_s: 90 must be in 0.1..=20",
        ),
        (
            format!("{e}[[emitter.bind]]\nfrom = \"speed\"\nparam = \"rpn\"\nrange = [0.0, 1.0]\nto = [1.0, 2.0]\n"),
            "bad.toml:6: emitter[0].bind[0].param: tone has no parameter \"rpn\" (it has: rpm)",
        ),
        (format!("{e}{e}"), "bad.toml:5: emitter[1].name: a second emitter named \"a\""),
        (
            format!("{e}occlusion = {{ gain_db = 6.0 }}\n"),
            "bad.toml:4: emitter[0].occlusion.gain_db: 6 must be in -120..=0",
        ),
    ];
    for (text, want) in cases {
        let got = first(&dir, &text);
        assert!(got.starts_with(want), "\n got: {got}\nwant: {want}");
    }
}
