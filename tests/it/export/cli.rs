//! The command line: `--platform all` writes every platform; `inspect BUNDLE` lists
//! its behaviours, clips and budget; `render BUNDLE --pick NAME` renders from it.

use animaudio::bundle::Bundle;
use animaudio::platform::BUILTIN;

use super::super::util::{animaudio, TempDir};
use super::fixture_behaviours;

fn text(o: &std::process::Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

#[test]
fn platform_all_writes_every_platform_and_inspect_lists_the_budget() {
    let dir = TempDir::new("export-cli");
    let behaviours = fixture_behaviours(&dir);
    let out = dir.path("build");
    let mut args = vec!["export".to_owned()];
    args.extend(behaviours.iter().map(|p| p.display().to_string()));
    args.extend(["--platform", "all", "-o"].map(str::to_owned));
    args.push(out.display().to_string());
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = animaudio(&args);
    assert!(o.status.success(), "{}", text(&o));
    for name in BUILTIN {
        let b = Bundle::open(out.join(name).join("animaudio.bundle")).unwrap();
        assert_eq!(b.platform().name, *name);
        assert_eq!(b.behaviours().len(), 4);
    }
    assert!(text(&o).contains("ps2: "), "{}", text(&o));
    let again = animaudio(&args);
    assert!(text(&again).contains("(up to date)"), "{}", text(&again));

    let ps2 = out.join("ps2/animaudio.bundle");
    let o = animaudio(&["inspect", ps2.to_str().unwrap()]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(t.contains("platform ps2"), "{t}");
    assert!(t.contains("of 1572864 bytes"), "the usable budget: {t}");
    for name in ["crossfader", "burst", "flow", "cycle"] {
        let line = t
            .lines()
            .find(|l| l.contains(&format!("behaviour {name} ")) && l.contains("% of the budget"))
            .unwrap_or_else(|| panic!("{name}: {t}"));
        // Host memory (payload + seek tables, decoded as it plays) is the budget's
        // bytes give or take alignment padding and the seek tables — not f32 PCM,
        // which would be about eight times the PS-ADPCM bytes.
        let number_before = |marker: &str| -> f64 {
            let head = &line[..line
                .find(marker)
                .unwrap_or_else(|| panic!("{marker}: {line}"))];
            head.split_whitespace().last().unwrap().parse().unwrap()
        };
        let budget = number_before(" bytes (");
        let host = number_before(" bytes, ");
        assert!(line.contains(&format!("host {host} bytes")), "{line}");
        assert!(
            host > 0.8 * budget && host < 1.1 * budget,
            "{name}: host {host} bytes against {budget} in the budget: {line}"
        );
    }
    assert!(t.contains("ps-adpcm"), "{t}");

    let wav = dir.path("r.wav");
    let o = animaudio(&[
        "render",
        ps2.to_str().unwrap(),
        "-o",
        wav.to_str().unwrap(),
        "--seconds",
        "0.5",
    ]);
    assert!(!o.status.success());
    assert!(
        text(&o).contains("choose one with --pick NAME"),
        "{}",
        text(&o)
    );
    let o = animaudio(&[
        "render",
        ps2.to_str().unwrap(),
        "--pick",
        "crossfader",
        "-o",
        wav.to_str().unwrap(),
        "--seconds",
        "0.5",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(wav.exists());
}

#[test]
fn an_unknown_platform_lists_the_known_ones() {
    let o = animaudio(&[
        "export",
        "behaviors/rain.toml",
        "--platform",
        "dreamcast",
        "-o",
        "/nonexistent",
    ]);
    assert!(!o.status.success());
    let t = text(&o);
    assert!(
        t.contains("unknown platform \"dreamcast\"")
            && t.contains("pc, ps2, xbox, gamecube, mobile"),
        "{t}"
    );
}

#[test]
fn the_platform_schema_knows_every_field_the_profiles_use() {
    let o = animaudio(&["schema", "platform"]);
    assert!(o.status.success(), "{}", text(&o));
    let schema: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let props = schema["properties"].as_object().unwrap();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("platforms");
    for name in BUILTIN {
        let text = std::fs::read_to_string(root.join(format!("{name}.toml"))).unwrap();
        let table: toml::Table = text.parse().unwrap();
        for key in table.keys() {
            assert!(
                props.contains_key(key),
                "{name}.toml: {key} is not in the schema"
            );
        }
    }
    let codecs = props["loop_codec"]["enum"].as_array().unwrap();
    assert!(codecs.iter().any(|c| c == "ps-adpcm"));
}

/// `--loose` on the command line reaches the exporter: every clip also as its
/// platform's standalone file (PS2: `.vag`) under `loose/`; without it, none.
#[test]
fn loose_flag_writes_standalone_clips() {
    let dir = TempDir::new("export-cli-loose");
    let behaviours = fixture_behaviours(&dir);
    for (flag, out) in [(true, dir.path("with")), (false, dir.path("without"))] {
        let mut args = vec!["export".to_owned()];
        args.extend(behaviours.iter().map(|p| p.display().to_string()));
        args.extend(["--platform", "ps2", "-o"].map(str::to_owned));
        args.push(out.display().to_string());
        if flag {
            args.push("--loose".to_owned());
        }
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = animaudio(&args);
        assert!(o.status.success(), "{}", text(&o));
        let mut vags = Vec::new();
        if out.join("loose").exists() {
            super::loose::files_ending(&out.join("loose"), ".vag", &mut vags);
        }
        assert_eq!(!vags.is_empty(), flag, "--loose {flag}: {vags:?}");
    }
}
