//! The game loop of `examples/c/car.c`, through the Rust API: the same car, the
//! same commands at the same times, the same 256-frame blocks. It is the reference
//! the C example is checked against:
//!
//! ```text
//! cargo run --release --example car_gears -- [-o car_rust.wav] [--compare car_c.wav]
//!     [--bundle animaudio.bundle]
//! ```
//!
//! With `--bundle`, the car is the `car_engine` behaviour of that bundle (as
//! `car --bundle` plays it) instead of `behaviors/car_engine.toml`.
//!
//! With `--compare`, it reads the C example's WAV and fails unless every sample is
//! bit-identical to its own render (`.ci/run` does this).

use std::path::Path;

use animaudio::bundle::Bundle;
use animaudio::engine::{Engine, EngineSettings, Event, StartOptions, StopMode};
use animaudio::{Behavior, CompileOptions, Program, Quality};

const RATE: f64 = 48_000.0;
const GAME_HZ: usize = 60;
const SECONDS: usize = 10;
const LIFT_AT: f64 = 8.5;
const BLOCK: usize = 256;
const RATIOS: [f64; 5] = [440.0, 260.0, 180.0, 135.0, 110.0]; // rpm per m/s

/// The car of car.c, operation for operation (so that the floating-point results
/// agree).
struct Car {
    speed: f64,
    gear: usize,
    shift_timer: f64,
    throttle: bool,
}

impl Car {
    fn rpm(&self) -> f64 {
        // As car.c's comparisons: below 850, 850; above 7000, 7000.
        (self.speed * RATIOS[self.gear]).clamp(850.0, 7000.0)
    }

    fn step(&mut self, t: f64, dt: f64) {
        self.throttle = t < LIFT_AT && self.shift_timer <= 0.0;
        if self.shift_timer > 0.0 {
            self.shift_timer -= dt;
        }
        let accel = if self.throttle {
            9.0 / (1.0 + 0.4 * self.gear as f64)
        } else {
            -1.5
        };
        let speed = self.speed + accel * dt;
        self.speed = if speed < 0.0 { 0.0 } else { speed };
        if self.throttle && self.rpm() > 6200.0 && self.gear + 1 < RATIOS.len() {
            self.gear += 1;
            self.shift_timer = 0.25;
        }
        if !self.throttle && t >= LIFT_AT && self.rpm() < 2000.0 && self.gear > 0 {
            self.gear -= 1;
        }
    }
}

fn render(root: &Path, bundle: Option<&str>) -> Result<Vec<f32>, Box<dyn std::error::Error>> {
    let (mut engine, mut renderer) = Engine::new(EngineSettings {
        sample_rate: RATE,
        max_instances: 16,
        max_voices: 8,
        ..EngineSettings::default()
    });
    let options = CompileOptions {
        sample_rate: RATE,
        quality: Quality::Game,
    };
    let program = match bundle {
        // At the engine's rate, as the C interface compiles it.
        Some(path) => Bundle::open(path)?.program_at("car_engine", options.quality, RATE)?,
        None => {
            let behavior = Behavior::load(root.join("behaviors/car_engine.toml"))?;
            Program::compile(&behavior, &options)?
        }
    };
    let id = engine.load(program, 10)?;
    let (rpm, load) = {
        let p = engine.program(id);
        (p.param_id("rpm")?, p.param_id("load")?)
    };
    let h = engine.start(
        id,
        StartOptions {
            seed: Some(7),
            ..StartOptions::default()
        },
    )?;
    let mut car = Car {
        speed: 0.0,
        gear: 0,
        shift_timer: 0.0,
        throttle: true,
    };
    let mut audio: Vec<f32> = Vec::new();
    let mut block = vec![0.0f32; 2 * BLOCK];
    let dt = 1.0 / GAME_HZ as f64;
    for f in 0..SECONDS * GAME_HZ {
        let t = f as f64 / GAME_HZ as f64;
        car.step(t, dt);
        engine.set_param(h, rpm, car.rpm(), dt)?;
        engine.set_param(h, load, if car.throttle { 1.0 } else { 0.0 }, 0.05)?;
        engine.update().for_each(drop);
        let due = (f + 1) * (RATE as usize / GAME_HZ);
        while audio.len() / 2 < due {
            renderer.process(&mut block);
            audio.extend_from_slice(&block);
        }
    }
    engine.stop(h, StopMode::Fade(0.5))?;
    for _ in 0..RATE as usize / BLOCK {
        renderer.process(&mut block);
        audio.extend_from_slice(&block);
    }
    let finished = engine
        .update()
        .any(|e| matches!(e, Event::Finished(x) if x == h));
    if !finished {
        return Err("the car's instance did not finish after its fade".into());
    }
    Ok(audio)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let value = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1))
    };
    let audio = render(
        Path::new(env!("CARGO_MANIFEST_DIR")),
        value("--bundle").map(String::as_str),
    )?;
    if let Some(out) = value("-o") {
        animaudio::sink::write_wav(
            Path::new(out),
            &audio,
            2,
            RATE as u32,
            animaudio::sink::SampleFormat::Float32,
        )?;
        println!("wrote {out}");
    }
    if let Some(other) = value("--compare") {
        let mut reader = hound::WavReader::open(other)?;
        let spec = reader.spec();
        if spec.channels != 2 || spec.sample_rate != RATE as u32 {
            return Err(format!("{other}: {spec:?}, expected stereo at {RATE} Hz").into());
        }
        let theirs: Vec<f32> = reader.samples::<f32>().collect::<Result<_, _>>()?;
        if theirs.len() != audio.len() {
            return Err(format!(
                "{other}: {} samples, the Rust render has {}",
                theirs.len(),
                audio.len()
            )
            .into());
        }
        if let Some(i) = (0..audio.len()).find(|&i| audio[i].to_bits() != theirs[i].to_bits()) {
            return Err(format!(
                "{other}: sample {i} (frame {}) is {}, the Rust render's is {}",
                i / 2,
                theirs[i],
                audio[i]
            )
            .into());
        }
        let peak = audio.iter().fold(0.0f32, |m, s| m.max(s.abs()));
        println!(
            "{other}: bit-identical to the Rust render ({} samples, {:.2} s, peak {peak:.3})",
            audio.len(),
            audio.len() as f64 / 2.0 / RATE
        );
    }
    Ok(())
}
