//! The command line on scenes: render (with an emitter path from the command
//! line), inspect, schema, and a bad argument.

use crate::util::{animaudio, TempDir};

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

#[test]
fn render_inspect_and_schema_take_a_scene() {
    let dir = TempDir::new("scene-cli");
    let out = dir.path("street.wav");
    let o = out.to_str().unwrap();
    let r = animaudio(&[
        "render",
        "scenes/street.toml",
        "-o",
        o,
        "--seconds",
        "1",
        "--emitter",
        "car.position=0:-15,0.5,-4;1:15,0.5,-4",
        "--param",
        "rain.intensity=0.9",
    ]);
    assert!(r.status.success(), "{}", text(&r.stderr));
    let wav = hound::WavReader::open(&out).unwrap();
    assert_eq!((wav.spec().channels, wav.duration()), (2, 48_000));

    let bad = animaudio(&[
        "render",
        "scenes/street.toml",
        "-o",
        o,
        "--emitter",
        "bus.position=0:1,2,3",
    ]);
    assert!(!bad.status.success());
    assert!(
        text(&bad.stderr).contains("no emitter \"bus\" in scene street"),
        "{}",
        text(&bad.stderr)
    );

    let i = animaudio(&["inspect", "scenes/street.toml"]);
    assert!(i.status.success(), "{}", text(&i.stderr));
    let shown = text(&i.stdout);
    assert!(
        shown.contains("effects built            doppler, distance, air, occlusion, pan, reverb"),
        "{shown}"
    );
    assert!(shown.contains("emitter car"), "{shown}");

    let s = animaudio(&["schema", "scene"]);
    assert!(s.status.success() && text(&s.stdout).contains("reverb_send_db"));
}
