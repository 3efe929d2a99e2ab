//! A scene using every effect and every algorithm renders the same whatever the
//! block size, the same twice, and the same through the engine as offline.

use animaudio::engine::{Engine, EngineSettings};
use animaudio::scene::{occlusion::Occlusion, SceneCommand, Vec3};
use animaudio::LimiterSettings;

use super::{compile, render_s, write_fixtures};
use crate::util::{self, TempDir};

/// Every effect; one emitter per algorithm; moving, bound, triggered.
pub const EVERYTHING: &str = r#"
[listener]
position = [0.0, 0.0, 0.0]
velocity = [1.0, 0.0, 0.0]
[effects.distance]
model = "inverse-clamped"
reference_m = 1.0
max_m = 60.0
[effects.air]
[effects.occlusion]
[effects.doppler]
[effects.pan]
[effects.reverb]
rt60_s = 0.8
predelay_ms = 5.0
[[emitter]]
name = "drone"
behaviour = "crossfader.toml"
effects = ["doppler", "distance", "air", "pan", "reverb"]
path = [[0.0, -40.0, 0.0, -4.0], [2.0, 40.0, 0.0, -4.0]]
[[emitter.bind]]
from = "speed"
param = "rpm"
range = [0.0, 40.0]
to = [1000.0, 3000.0]
[[emitter]]
name = "burst"
behaviour = "burst.toml"
effects = ["distance", "occlusion", "pan", "reverb"]
position = [3.0, 0.0, 2.0]
occlusion = { gain_db = -6.0, cutoff_hz = 2000.0 }
[[emitter.trigger]]
at_s = 0.3
[[emitter.trigger]]
at_s = 1.1
intensity = 0.5
[[emitter]]
name = "rain"
behaviour = "flow.toml"
effects = ["reverb"]
reverb_send_db = -12.0
[[emitter]]
name = "steps"
behaviour = "cycle.toml"
effects = ["distance", "air", "pan"]
position = [-2.0, 0.0, 0.0]
velocity = [0.5, 0.0, 0.0]
[[emitter.trigger]]
at_s = 0.2
name = "fire"
[[emitter.trigger]]
at_s = 1.5
name = "fire"
intensity = 0.0
"#;

#[test]
fn block_sizes_do_not_change_a_scene_and_seeds_repeat() {
    let dir = TempDir::new("scene-blocks");
    write_fixtures(&dir);
    let scene = compile(&dir, "all", EVERYTHING);
    assert!(
        util::identical(&render_s(&scene, 2.0), &render_s(&scene, 2.0)),
        "two renders differ"
    );
    // The running scene itself (before the output limiter), at every block size.
    let mut want = vec![0.0f32; 2 * 96_000];
    scene.start().process(&mut want);
    assert!(util::rms(&want) > 1e-3, "silent");
    for block in [1, 7, 64, 512] {
        let mut running = scene.start();
        let mut got = vec![0.0f32; want.len()];
        for chunk in got.chunks_mut(2 * block) {
            running.process(chunk);
        }
        assert!(util::identical(&want, &got), "blocks of {block} differ");
    }
}

#[test]
fn the_engine_plays_a_scene_as_offline_and_takes_commands() {
    let dir = TempDir::new("scene-engine");
    write_fixtures(&dir);
    let scene = compile(&dir, "all", EVERYTHING);
    let want = render_s(&scene, 1.0);
    let (mut engine, mut renderer) = Engine::new(EngineSettings::default());
    engine.play_scene(&scene).unwrap();
    // The engine's output limiter delays by its lookahead; offline compensates it.
    let lag = 2 * renderer.latency_frames();
    let mut got = vec![0.0f32; want.len() + lag];
    for chunk in got.chunks_mut(2 * 300) {
        renderer.process(chunk);
    }
    let first = want.iter().zip(&got[lag..]).position(|(a, b)| a != b);
    assert!(
        first.is_none(),
        "the engine's scene differs from offline from sample {first:?} (lag {lag}, peak {})",
        util::peak(&want)
    );

    // Commands: an occluded, moved emitter sounds different from then on; a bad
    // value is refused on the game side.
    let burst = scene.emitter_id("burst").unwrap();
    engine
        .set_occlusion(
            burst,
            Occlusion {
                gain_db: -40.0,
                cutoff_hz: 300.0,
            },
        )
        .unwrap();
    engine
        .move_emitter(burst, Vec3::new(0.5, 0.0, 0.0), Vec3::ZERO)
        .unwrap();
    assert!(engine
        .scene(SceneCommand::Move {
            emitter: burst,
            position: Vec3::new(f64::NAN, 0.0, 0.0),
            velocity: Vec3::ZERO
        })
        .is_err());
    let bad = Occlusion {
        gain_db: 3.0,
        cutoff_hz: 1000.0,
    };
    assert!(engine.set_occlusion(burst, bad).is_err());
    let mut after = vec![0.0f32; 2 * 4800];
    renderer.process(&mut after);
    assert!(after.iter().any(|&s| s != 0.0));
    // Replacing the scene hands the old one back to be dropped on this thread.
    engine.play_scene(&scene).unwrap();
    renderer.process(&mut after);
    let _ = engine.update();
}

/// A parameter change sent to a scene's emitter lands on its frame, as on an
/// instance: the scene's output (one emitter, no effects) equals the emitter's own
/// instance given `set_param_at` on the same frame, bit for bit once the emitter's
/// first-period fade-in is over, at offsets across a period. (Applied at the period's start instead, it is up to 63 frames early.)
#[test]
fn a_scene_parameter_change_lands_on_its_frame() {
    let dir = TempDir::new("scene-param-frame");
    super::write_tone(&dir);
    let scene = compile(
        &dir,
        "one",
        "[[emitter]]\nname = \"tone\"\nbehaviour = \"tone.toml\"\nseed = 7\n",
    );
    let tone = scene.emitter_id("tone").unwrap();
    let program = scene.program(tone).clone();
    let rpm = program.param_id("rpm").unwrap();
    let settings = EngineSettings {
        limiter: LimiterSettings {
            enabled: false,
            ..LimiterSettings::default()
        },
        ..EngineSettings::default()
    };
    const FRAMES: usize = 2400;
    for frame in [640u64, 641, 657, 703] {
        let (mut engine, mut renderer) = Engine::new(settings);
        engine.play_scene(&scene).unwrap();
        let command = SceneCommand::SetParam {
            emitter: tone,
            param: rpm,
            value: 3000.0,
        };
        engine.scene_at(command, frame).unwrap();
        let mut got = vec![0.0f32; 2 * FRAMES];
        for chunk in got.chunks_mut(2 * 100) {
            renderer.process(chunk);
        }
        let mut inst = program.instance(7);
        inst.set_param_at(rpm, frame, 3000.0).unwrap();
        let mut want = vec![0.0f32; 2 * FRAMES];
        inst.process(&mut want);
        let mut early = program.instance(7);
        early.set_param_at(rpm, frame / 64 * 64, 3000.0).unwrap();
        let mut wrong = vec![0.0f32; 2 * FRAMES];
        early.process(&mut wrong);
        assert!(
            frame.is_multiple_of(64) || !util::identical(&want, &wrong),
            "the test cannot tell frame {frame} from its period's start"
        );
        // The scene fades an emitter in over its first period.
        let skip = 2 * 64;
        let first = want[skip..]
            .iter()
            .zip(&got[skip..])
            .position(|(a, b)| a != b)
            .map(|i| i + skip);
        assert!(
            first.is_none(),
            "change at frame {frame}: the scene differs from the instance from sample {first:?}"
        );
    }
}
