//! `export SCENE`: a scene brings the behaviours its emitters play (each once) and
//! is packed with them; compiled from the bundle, it renders like the scene from
//! its source files within the codec's SNR; the command line plays it from the
//! bundle, and `inspect` lists it.

use animaudio::bundle::Bundle;
use animaudio::platform::Platform;
use animaudio::scene::{render, CompiledScene, Scene, SceneRenderOptions};
use animaudio::CompileOptions;

use super::super::util::{self, TempDir};
use super::render::{snr, worst_clip_snr};
use super::{export_to, fixture_behaviours};

/// Four emitters over three behaviours (the burst twice), in a folder of its own so
/// that its behaviours are found relative to it; every algorithm but the cycle.
const YARD: &str = r#"
name = "yard"
[effects.distance]
model = "inverse-clamped"
reference_m = 1.0
max_m = 60.0
[effects.pan]
[effects.reverb]
rt60_s = 0.6
predelay_ms = 5.0
[[emitter]]
name = "drone"
behaviour = "../crossfader.toml"
effects = ["distance", "pan"]
position = [2.0, 0.0, -3.0]
params = { rpm = 2500.0 }
[[emitter]]
name = "left"
behaviour = "../burst.toml"
effects = ["distance", "pan", "reverb"]
position = [-3.0, 0.0, -1.0]
[[emitter.trigger]]
at_s = 0.1
[[emitter]]
name = "right"
behaviour = "../burst.toml"
effects = ["distance", "pan"]
position = [3.0, 0.0, -1.0]
seed = 99
[[emitter.trigger]]
at_s = 0.6
intensity = 0.7
[[emitter]]
name = "bed"
behaviour = "../flow.toml"
effects = ["reverb"]
"#;

fn write_yard(dir: &TempDir) -> std::path::PathBuf {
    std::fs::create_dir_all(dir.path("scenes")).unwrap();
    let path = dir.path("scenes/yard.toml");
    std::fs::write(&path, YARD).unwrap();
    path
}

fn render_s(scene: &CompiledScene, seconds: f64) -> Vec<f32> {
    let mut out = Vec::new();
    render(
        scene,
        &SceneRenderOptions::seconds(seconds),
        &mut out,
        &mut |_, _| {},
    )
    .unwrap();
    out
}

#[test]
fn a_scene_exports_its_behaviours_once_and_renders_from_the_bundle_like_its_source() {
    let dir = TempDir::new("export-scene");
    let behaviours = fixture_behaviours(&dir);
    let scene_path = write_yard(&dir);
    // The scene, and one of its behaviours given by itself too (another spelling
    // of the same file): it is exported once.
    let burst = behaviours
        .iter()
        .find(|p| p.ends_with("burst.toml"))
        .unwrap();
    let platform = Platform::builtin("ps2").unwrap();
    export_to(&dir, &[scene_path.clone(), burst.clone()], &platform);
    let bundle = Bundle::open(dir.path("out/animaudio.bundle")).unwrap();
    let names: Vec<&str> = bundle
        .behaviours()
        .iter()
        .map(|b| b.name.as_str())
        .collect();
    assert_eq!(
        names,
        ["burst", "crossfader", "flow"],
        "each behaviour once"
    );
    let [yard] = bundle.scenes() else {
        panic!("{:?}", bundle.scenes())
    };
    assert_eq!(yard.name, "yard");
    let plays: Vec<&str> = yard.behaviours.iter().map(|&b| names[b as usize]).collect();
    assert_eq!(plays, ["crossfader", "burst", "burst", "flow"]);

    let options = CompileOptions {
        sample_rate: f64::from(platform.rate),
        ..CompileOptions::default()
    };
    let source = Scene::load(&scene_path)
        .and_then(|s| s.compile(&options))
        .unwrap_or_else(|e| panic!("{e}"));
    let from_bundle =
        CompiledScene::from_bundle(&bundle, "yard", &options).unwrap_or_else(|e| panic!("{e}"));
    let a = render_s(&source, 1.5);
    let b = render_s(&from_bundle, 1.5);
    assert_eq!(a.len(), b.len());
    assert!(util::rms(&a) > 1e-3, "the source render is silent");
    let codec_snr = worst_clip_snr(&bundle, &dir.0);
    let s = snr(&b, &a);
    println!("ps2 scene: codec SNR ≥ {codec_snr:.1} dB, scene render {s:.1} dB");
    assert!(
        s >= codec_snr.min(90.0) - 3.0,
        "the scene from the bundle has {s:.1} dB SNR against the source render; its clips' codec SNR is {codec_snr:.1} dB"
    );
    // Not merely alike: the bundle's render is its own (ADPCM), not the source's.
    assert!(
        !util::identical(&a, &b),
        "the bundle's scene rendered the source files"
    );

    let e = CompiledScene::from_bundle(&bundle, "street", &options)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("animaudio.bundle: no scene \"street\" in the bundle (it holds yard)"),
        "{e}"
    );
    assert!(
        bundle.describe().contains("scene     yard"),
        "{}",
        bundle.describe()
    );
}

#[test]
fn render_and_inspect_play_a_bundled_scene() {
    let dir = TempDir::new("export-scene-cli");
    fixture_behaviours(&dir);
    let scene_path = write_yard(&dir);
    let out = dir.path("out");
    let run = |args: &[&std::ffi::OsStr]| {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_animaudio"))
            .args(args)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{:?}: {}",
            args,
            String::from_utf8_lossy(&o.stderr)
        );
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    run(&[
        "export".as_ref(),
        scene_path.as_os_str(),
        "--platform".as_ref(),
        "mobile".as_ref(),
        "-o".as_ref(),
        out.as_os_str(),
    ]);
    let bundle = out.join("animaudio.bundle");
    let listing = run(&["inspect".as_ref(), bundle.as_os_str()]);
    assert!(
        listing.contains("scene     yard") && listing.contains("4 emitters"),
        "{listing}"
    );
    // Without --pick, the bundle's only scene plays (it holds three behaviours).
    let wav = dir.path("yard.wav");
    run(&[
        "render".as_ref(),
        bundle.as_os_str(),
        "-o".as_ref(),
        wav.as_os_str(),
        "--seconds".as_ref(),
        "1".as_ref(),
        "--rate".as_ref(),
        "24000".as_ref(),
    ]);
    let rendered = animaudio::clip::load_wav(&wav).unwrap();
    assert_eq!(rendered.channels.len(), 2);
    assert_eq!(rendered.frames(), 24_000);
    assert!(util::rms(&rendered.channels[0]) > 1e-3, "silent");
    // --pick still reaches a behaviour of the same bundle.
    run(&[
        "render".as_ref(),
        bundle.as_os_str(),
        "--pick".as_ref(),
        "flow".as_ref(),
        "-o".as_ref(),
        dir.path("flow.wav").as_os_str(),
        "--seconds".as_ref(),
        "0.5".as_ref(),
    ]);
}
