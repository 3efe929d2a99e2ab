//! A game embedding animaudio: a 60 Hz game loop drives a car accelerating
//! through its gears (rpm rising, dropping at each shift, load off during the
//! shift and when the driver lifts), a character's footsteps, and the ambience —
//! only through the public API: `Engine` on the game thread, `Renderer` on the
//! audio side.
//!
//! Without a sound device (the default) it renders the audio to a WAV file:
//!
//! ```text
//! cargo run --release --example game_loop -- [--seconds 20] [-o game_loop.wav]
//! ```
//!
//! With the `playback` feature it plays live through the default output device:
//!
//! ```text
//! cargo run --release --features playback --example game_loop -- --live
//! ```
//!
//! A behaviour whose bank is not there (the demo banks are generated separately)
//! is skipped with a message; the rest plays.

use std::path::{Path, PathBuf};

use animaudio::engine::{
    Engine, EngineSettings, InstanceHandle, ProgramId, Renderer, StartOptions, StopMode,
};
use animaudio::{Behavior, CompileOptions, ParamId, Program, Quality};

const RATE: f64 = 48_000.0;
const GAME_HZ: f64 = 60.0;

/// Load and compile a behaviour, or say why it is skipped.
fn load(engine: &mut Engine, root: &Path, name: &str, priority: u8) -> Option<ProgramId> {
    let path = root.join("behaviors").join(format!("{name}.toml"));
    let config = CompileOptions {
        sample_rate: RATE,
        quality: Quality::Game,
    };
    let program = Behavior::load(&path).and_then(|b| Program::compile(&b, &config));
    match program {
        Ok(p) => Some(
            engine
                .load(p, priority)
                .expect("compiled at the engine's rate"),
        ),
        Err(e) => {
            let first = e.to_string().lines().next().unwrap_or_default().to_owned();
            eprintln!("skipping {name}: {first}");
            None
        }
    }
}

/// The car: a throttle, a gearbox and an engine speed.
struct Car {
    speed: f64, // m/s
    gear: usize,
    shift_timer: f64,
    throttle: bool,
}

const RATIOS: [f64; 5] = [440.0, 260.0, 180.0, 135.0, 110.0]; // rpm per m/s

impl Car {
    fn rpm(&self) -> f64 {
        (self.speed * RATIOS[self.gear]).clamp(850.0, 7000.0)
    }

    /// One game frame of `dt` seconds; the driver lifts after `lift_at` seconds.
    fn step(&mut self, t: f64, dt: f64, lift_at: f64) {
        self.throttle = t < lift_at && self.shift_timer <= 0.0;
        if self.shift_timer > 0.0 {
            self.shift_timer -= dt;
        }
        let accel = if self.throttle {
            4.5 / (1.0 + 0.6 * self.gear as f64)
        } else {
            -1.5
        };
        self.speed = (self.speed + accel * dt).max(0.0);
        if self.throttle && self.rpm() > 6200.0 && self.gear + 1 < RATIOS.len() {
            self.gear += 1; // the rpm drops with the new ratio
            self.shift_timer = 0.25; // clutch in: load off
        }
        if !self.throttle && t >= lift_at && self.rpm() < 2000.0 && self.gear > 0 {
            self.gear -= 1;
        }
    }
}

struct Sounds {
    car: Option<(InstanceHandle, ParamId, ParamId)>,
    steps: Option<(InstanceHandle, ParamId, Option<ParamId>)>,
    ambience: Vec<(InstanceHandle, ParamId)>,
}

fn start(engine: &mut Engine, root: &Path) -> Sounds {
    let mut sounds = Sounds {
        car: None,
        steps: None,
        ambience: Vec::new(),
    };
    if let Some(id) = load(engine, root, "car_engine", 10) {
        let p = engine.program(id);
        let (rpm, load) = (p.param_id("rpm").unwrap(), p.param_id("load").unwrap());
        let h = engine.start(id, StartOptions::default()).unwrap();
        sounds.car = Some((h, rpm, load));
    }
    if let Some(id) = load(engine, root, "footsteps", 8) {
        let p = engine.program(id);
        let speed = p.param_id("speed").unwrap();
        let surface = p.param_id("surface").ok();
        let opts = StartOptions {
            gain: 0.8,
            ..StartOptions::default()
        };
        sounds.steps = Some((engine.start(id, opts).unwrap(), speed, surface));
    }
    for (name, param) in [("forest", "activity"), ("rain", "intensity")] {
        if let Some(id) = load(engine, root, name, 1) {
            let p = engine.program(id).param_id(param).unwrap();
            let opts = StartOptions {
                gain: 0.5,
                fade_in_s: 2.0,
                ..StartOptions::default()
            };
            sounds.ambience.push((engine.start(id, opts).unwrap(), p));
        }
    }
    sounds
}

/// One game frame: move the world, then tell the engine (ramping over the frame).
fn game_frame(engine: &mut Engine, s: &Sounds, car: &mut Car, t: f64, seconds: f64) {
    let dt = 1.0 / GAME_HZ;
    car.step(t, dt, seconds * 0.7);
    if let Some((h, rpm, load)) = s.car {
        let _ = engine.set_param(h, rpm, car.rpm(), dt);
        let _ = engine.set_param(h, load, if car.throttle { 1.0 } else { 0.0 }, 0.05);
    }
    if let Some((h, speed, surface)) = s.steps {
        // The character walks, jogs for a while, then stops; gravel, then wood.
        let v = match t {
            t if t < 1.0 => 0.0,
            t if t < seconds * 0.4 => 1.4,
            t if t < seconds * 0.6 => 3.0,
            t if t < seconds * 0.8 => 1.2,
            _ => 0.0,
        };
        let _ = engine.set_param(h, speed, v, 0.0);
        if let Some(surface) = surface {
            let _ = engine.set_param(h, surface, if t < seconds / 2.0 { 0.0 } else { 2.0 }, 0.0);
        }
    }
    for &(h, p) in &s.ambience {
        // Rain and birds swell and settle over the scene.
        let v = 0.3 + 0.5 * (std::f64::consts::PI * t / seconds).sin();
        let _ = engine.set_param(h, p, v, dt);
    }
    for event in engine.update() {
        println!("{t:6.2} s  {event:?}");
    }
}

fn report(t: f64, car: &Car) {
    println!(
        "{t:6.2} s  gear {}  {:5.0} rpm  {:5.1} km/h  {}",
        car.gear + 1,
        car.rpm(),
        car.speed * 3.6,
        if car.throttle { "on throttle" } else { "off" }
    );
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let value = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let seconds: f64 = value("--seconds").map_or(Ok(20.0), |s| s.parse())?;
    let output = PathBuf::from(value("-o").unwrap_or_else(|| "game_loop.wav".to_owned()));
    let live = args.iter().any(|a| a == "--live");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));

    let (mut engine, renderer) = Engine::new(EngineSettings {
        sample_rate: RATE,
        max_instances: 64,
        max_voices: 32,
        ..EngineSettings::default()
    });
    let sounds = start(&mut engine, root);
    let mut car = Car {
        speed: 0.0,
        gear: 0,
        shift_timer: 0.0,
        throttle: true,
    };
    let frames = (seconds * GAME_HZ) as usize;
    if live {
        return play_live(engine, renderer, sounds, car, frames, seconds);
    }
    // No device: the "audio thread" is this loop, pulling 256-frame blocks to keep
    // up with game time, exactly as a device callback would.
    let mut renderer = renderer;
    let mut audio = Vec::new();
    let mut block = vec![0.0f32; 2 * 256];
    for f in 0..frames {
        let t = f as f64 / GAME_HZ;
        game_frame(&mut engine, &sounds, &mut car, t, seconds);
        if f % 60 == 0 {
            report(t, &car);
        }
        let due = ((f + 1) as f64 / GAME_HZ * RATE) as usize;
        while audio.len() / 2 < due {
            renderer.process(&mut block);
            audio.extend_from_slice(&block);
        }
    }
    stop_all(&mut engine, &sounds);
    for _ in 0..(RATE as usize / 256) {
        renderer.process(&mut block);
        audio.extend_from_slice(&block);
    }
    engine.update().for_each(drop);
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

fn stop_all(engine: &mut Engine, s: &Sounds) {
    let handles = s
        .car
        .map(|c| c.0)
        .into_iter()
        .chain(s.steps.map(|c| c.0))
        .chain(s.ambience.iter().map(|a| a.0));
    for h in handles {
        let _ = engine.stop(h, StopMode::Fade(0.5));
    }
}

#[cfg(feature = "playback")]
fn play_live(
    mut engine: Engine,
    renderer: Renderer,
    sounds: Sounds,
    mut car: Car,
    frames: usize,
    seconds: f64,
) -> Result<(), Box<dyn std::error::Error>> {
    use animaudio::playback::{Output, OutputSettings};
    use std::time::{Duration, Instant};

    let output = Output::start(renderer, OutputSettings::default())?;
    println!("playing on {} ({})", output.device(), output.describe());
    let start = Instant::now();
    for f in 0..frames {
        let t = f as f64 / GAME_HZ;
        game_frame(&mut engine, &sounds, &mut car, t, seconds);
        if f % 60 == 0 {
            report(t, &car);
        }
        if let Some(e) = output.error() {
            return Err(format!("the audio device failed: {e}").into());
        }
        // Sleep until the next game frame.
        let next = start + Duration::from_secs_f64((f + 1) as f64 / GAME_HZ);
        if let Some(wait) = next.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
    }
    stop_all(&mut engine, &sounds);
    std::thread::sleep(Duration::from_millis(600));
    Ok(())
}

#[cfg(not(feature = "playback"))]
fn play_live(
    _: Engine,
    _: Renderer,
    _: Sounds,
    _: Car,
    _: usize,
    _: f64,
) -> Result<(), Box<dyn std::error::Error>> {
    Err("--live needs the `playback` feature: \
         cargo run --release --features playback --example game_loop -- --live"
        .into())
}
