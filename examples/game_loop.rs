//! A game embedding animaudio's scenes: a 60 Hz game loop plays the street of
//! `scenes/street.toml` and moves its world through the public API — `Engine` on
//! the game thread, `Renderer` on the audio side.
//!
//! - The car is driven by the game: it comes down the street at 30 m/s and passes
//!   the listener (you hear the Doppler drop), its speed driving the engine's rpm
//!   through the scene's binding.
//! - Someone walks past; their speed drives the footsteps.
//! - Rain falls all around (a bed, not positioned).
//! - The game fires a gunshot in the reverberant yard across the street, and
//!   later an explosion behind the buildings, which the game un-occludes as the
//!   listener steps out from behind a wall.
//!
//! Without a sound device (the default) it renders the audio to a WAV file:
//!
//! ```text
//! cargo run --release --example game_loop -- [--seconds 14] [-o game_loop.wav]
//! ```
//!
//! With the `playback` feature it plays live through the default output device:
//!
//! ```text
//! cargo run --release --features playback --example game_loop -- --live
//! ```

use std::path::{Path, PathBuf};

use animaudio::engine::{Engine, EngineSettings, Renderer};
use animaudio::scene::{
    occlusion::Occlusion, CompiledScene, EmitterId, Listener, Scene, SceneCommand, Vec3,
};
use animaudio::{CompileOptions, Quality};

const RATE: f64 = 48_000.0;
const GAME_HZ: f64 = 60.0;

/// What the game moves.
struct World {
    car: EmitterId,
    walker: EmitterId,
    shot: EmitterId,
    blast: EmitterId,
    fire: animaudio::TriggerId,
    hit: animaudio::TriggerId,
}

fn world(scene: &CompiledScene) -> World {
    let id = |n: &str| scene.emitter_id(n).expect("the street has it");
    let (shot, blast) = (id("shot"), id("blast"));
    World {
        car: id("car"),
        walker: id("steps"),
        shot,
        blast,
        fire: scene.program(shot).trigger_id("fire").expect("machine gun"),
        hit: scene.program(blast).trigger_id("hit").expect("explosion"),
    }
}

/// One game frame at time `t`: move the car, the walker and the listener, fire
/// what is due (sample-accurately, stamped with the renderer frame it belongs to).
fn game_frame(engine: &mut Engine, w: &World, t: f64) {
    let dt = 1.0 / GAME_HZ;
    // The car: 30 m/s along the street, 6 m in front of the listener, passing at 5 s.
    let v = 30.0;
    let car = Vec3::new(-150.0 + v * t, 0.5, -6.0);
    let _ = engine.move_emitter(w.car, car, Vec3::new(v, 0.0, 0.0));
    // The walker: 1.4 m/s along the pavement, stopping at 9 s.
    let walk = if t < 9.0 { 1.4 } else { 0.0 };
    let at = Vec3::new(-6.0 + 1.4 * t.min(9.0), 0.0, -2.0);
    let _ = engine.move_emitter(w.walker, at, Vec3::new(walk, 0.0, 0.0));
    // The listener turns a little towards the car as it passes.
    let look = (car.x / 40.0).clamp(-0.5, 0.5);
    let _ = engine.set_listener(Listener {
        position: Vec3::new(0.0, 1.7, 0.0),
        forward: Vec3::new(look, 0.0, -1.0),
        ..Listener::default()
    });
    let frame = |s: f64| (s * RATE) as u64;
    let due = |s: f64| t <= s && s < t + dt;
    if due(8.0) {
        // One shot: press and release the trigger.
        let _ = engine.scene_at(
            SceneCommand::Trigger {
                emitter: w.shot,
                trigger: w.fire,
                intensity: 1.0,
            },
            frame(8.0),
        );
        let _ = engine.scene_at(
            SceneCommand::Trigger {
                emitter: w.shot,
                trigger: w.fire,
                intensity: 0.0,
            },
            frame(8.02),
        );
        println!("{t:6.2} s  gunshot in the yard");
    }
    if due(10.0) {
        let _ = engine.scene_at(
            SceneCommand::Trigger {
                emitter: w.blast,
                trigger: w.hit,
                intensity: 1.0,
            },
            frame(10.0),
        );
        println!("{t:6.2} s  explosion behind the buildings");
    }
    if due(11.5) {
        // The listener steps out from behind the wall: the blast's rumble opens up.
        let _ = engine.set_occlusion(
            w.blast,
            Occlusion {
                gain_db: -2.0,
                cutoff_hz: 6000.0,
            },
        );
        println!("{t:6.2} s  out from behind the wall");
    }
    for event in engine.update() {
        println!("{t:6.2} s  {event:?}");
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let value = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let seconds: f64 = value("--seconds").map_or(Ok(14.0), |s| s.parse())?;
    let output = PathBuf::from(value("-o").unwrap_or_else(|| "game_loop.wav".to_owned()));
    let live = args.iter().any(|a| a == "--live");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));

    let options = CompileOptions {
        sample_rate: RATE,
        quality: Quality::Game,
    };
    let scene = Scene::load(root.join("scenes/street.toml"))?.compile(&options)?;
    print!("{}", scene.describe());
    let w = world(&scene);
    let (mut engine, renderer) = Engine::new(EngineSettings {
        sample_rate: RATE,
        ..EngineSettings::default()
    });
    engine.play_scene(&scene)?;
    let frames = (seconds * GAME_HZ) as usize;
    if live {
        return play_live(engine, renderer, &w, frames);
    }
    // No device: the "audio thread" is this loop, pulling 256-frame blocks to keep
    // up with game time, exactly as a device callback would.
    let mut renderer = renderer;
    let mut audio = Vec::new();
    let mut block = vec![0.0f32; 2 * 256];
    for f in 0..frames {
        let t = f as f64 / GAME_HZ;
        game_frame(&mut engine, &w, t);
        let due = ((f + 1) as f64 / GAME_HZ * RATE) as usize;
        while audio.len() / 2 < due {
            renderer.process(&mut block);
            audio.extend_from_slice(&block);
        }
    }
    animaudio::sink::write_wav(
        &output,
        &audio,
        2,
        RATE as u32,
        animaudio::sink::SampleFormat::Pcm16,
    )?;
    let s = engine.stats();
    println!(
        "wrote {} ({:.1} s); {} commands applied, {} refused",
        output.display(),
        audio.len() as f64 / 2.0 / RATE,
        s.commands_applied,
        s.commands_refused
    );
    Ok(())
}

#[cfg(feature = "playback")]
fn play_live(
    mut engine: Engine,
    renderer: Renderer,
    w: &World,
    frames: usize,
) -> Result<(), Box<dyn std::error::Error>> {
    use animaudio::playback::{Output, OutputSettings};
    use std::time::{Duration, Instant};

    let output = Output::start(renderer, OutputSettings::default())?;
    println!("playing on {} ({})", output.device(), output.describe());
    let start = Instant::now();
    for f in 0..frames {
        game_frame(&mut engine, w, f as f64 / GAME_HZ);
        if let Some(e) = output.error() {
            return Err(format!("the audio device failed: {e}").into());
        }
        let next = start + Duration::from_secs_f64((f + 1) as f64 / GAME_HZ);
        if let Some(wait) = next.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
    }
    let _ = engine.set_master_gain(0.0, 0.5);
    std::thread::sleep(Duration::from_millis(600));
    Ok(())
}

#[cfg(not(feature = "playback"))]
fn play_live(
    _: Engine,
    _: Renderer,
    _: &World,
    _: usize,
) -> Result<(), Box<dyn std::error::Error>> {
    Err("--live needs the `playback` feature: \
         cargo run --release --features playback --example game_loop -- --live"
        .into())
}
