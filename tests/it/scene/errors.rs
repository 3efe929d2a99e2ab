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

/// Every problem of a scene, as `line: field: message`.
fn all(dir: &TempDir, text: &str) -> Vec<String> {
    let path = dir.path("bad.toml");
    std::fs::write(&path, text).unwrap();
    let err = match Scene::load(&path) {
        Err(e) => e,
        Ok(s) => match s.compile(&CompileOptions::default()) {
            Ok(_) => return Vec::new(),
            Err(e) => e,
        },
    };
    err.diagnostics()
        .iter()
        .map(|d| format!("{}: {}: {}", d.line.unwrap_or(0), d.field, d.message))
        .collect()
}

/// `[effects.distance]` at each edge of its ranges: inside loads, one step outside
/// is refused once, naming the field and its bound (TOML writes `inf` and `nan`).
#[test]
fn distance_settings_are_refused_at_their_bounds_once_by_field() {
    let dir = TempDir::new("scene-errors-distance");
    write_tone(&dir);
    let e = "[[emitter]]\nname = \"a\"\nbehaviour = \"tone.toml\"\neffects = [\"distance\"]\n";
    let scene = |reference: &str, max: &str, rolloff: &str| {
        format!(
            "[effects.distance]\nreference_m = {reference}\nmax_m = {max}\nrolloff = {rolloff}\n{e}"
        )
    };
    for (r, m, k) in [("0.001", "1e6", "0.0"), ("1.0", "2.0", "100.0")] {
        assert_eq!(
            all(&dir, &scene(r, m, k)),
            Vec::<String>::new(),
            "{r} {m} {k}"
        );
    }
    let field = |f: &str, m: &str| {
        format!(
            "{}: effects.distance.{f}: {m}",
            2 + ["reference_m", "max_m", "rolloff"]
                .iter()
                .position(|x| *x == f)
                .unwrap()
        )
    };
    let cases = [
        (
            scene("0.0", "500.0", "1.0"),
            field("reference_m", "0 must be a finite number > 0"),
        ),
        (
            scene("-1.0", "500.0", "1.0"),
            field("reference_m", "-1 must be a finite number > 0"),
        ),
        // Not finite: refused once, not again as max_m ≤ reference_m.
        (
            scene("inf", "500.0", "1.0"),
            field("reference_m", "inf must be a finite number > 0"),
        ),
        (
            scene("nan", "500.0", "1.0"),
            field("reference_m", "NaN must be a finite number > 0"),
        ),
        (
            scene("1.0", "1000001.0", "1.0"),
            field("max_m", "1000001 must be finite and ≤ 1000000"),
        ),
        (
            scene("1.0", "inf", "1.0"),
            field("max_m", "inf must be finite and ≤ 1000000"),
        ),
        // -inf is below reference_m too, but what is wrong is that it is no distance.
        (
            scene("1.0", "-inf", "1.0"),
            field("max_m", "-inf must be finite and ≤ 1000000"),
        ),
        (
            scene("2.0", "2.0", "1.0"),
            field("max_m", "2 must be greater than reference_m (2)"),
        ),
        (
            scene("1.0", "500.0", "-0.5"),
            field("rolloff", "-0.5 must be in 0..=100"),
        ),
        (
            scene("1.0", "500.0", "100.5"),
            field("rolloff", "100.5 must be in 0..=100"),
        ),
        (
            scene("1.0", "500.0", "inf"),
            field("rolloff", "inf must be in 0..=100"),
        ),
    ];
    for (text, want) in cases {
        assert_eq!(all(&dir, &text), [want], "{text}");
    }
}

/// `[effects.doppler]` at the edges of its ranges.
#[test]
fn doppler_settings_are_refused_at_their_bounds_by_field() {
    let dir = TempDir::new("scene-errors-doppler");
    write_tone(&dir);
    let e = "[[emitter]]\nname = \"a\"\nbehaviour = \"tone.toml\"\neffects = [\"doppler\"]\n";
    let scene = |ss: &str, factor: &str| {
        format!("[effects.doppler]\nspeed_of_sound = {ss}\nfactor = {factor}\n{e}")
    };
    for (ss, factor) in [("1.0", "0.0"), ("10000.0", "10.0")] {
        assert_eq!(
            all(&dir, &scene(ss, factor)),
            Vec::<String>::new(),
            "{ss} {factor}"
        );
    }
    let cases = [
        (
            scene("0.5", "1.0"),
            "2: effects.doppler.speed_of_sound: 0.5 must be in 1..=10000 m/s",
        ),
        (
            scene("10001.0", "1.0"),
            "2: effects.doppler.speed_of_sound: 10001 must be in 1..=10000 m/s",
        ),
        (
            scene("343.3", "-0.5"),
            "3: effects.doppler.factor: -0.5 must be in 0..=10",
        ),
        (
            scene("343.3", "10.5"),
            "3: effects.doppler.factor: 10.5 must be in 0..=10",
        ),
    ];
    for (text, want) in cases {
        assert_eq!(all(&dir, &text), [want], "{text}");
    }
}
