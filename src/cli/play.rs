//! `animaudio play`: live playback through the engine and cpal, driven by typed
//! commands on standard input.

use super::args::ScenarioArgs;

/// Command help, shared by `--help` and the `help` command.
pub(crate) const COMMANDS: &str = "\
While it plays, type commands on standard input, one per line:
  NAME VALUE [RAMP_S]        set a parameter (rpm 4000; rpm 6000 2 ramps over 2 s);
                             a switch takes its value names (surface gravel)
  trigger [NAME] [INTENSITY] fire a trigger (default: the first one, intensity 1)
  release [NAME]             intensity 0: releases a held trigger
  gain DB                    master gain in dB (0 is unity)
  show                       print the current values
  help                       this list
  quit                       fade out and exit (so does the end of the input, or Ctrl-D)
Saving the behaviour file (or a clip of its bank) reloads it, crossfading to the new
version; a file with errors prints them, and the old version plays on.";

#[derive(clap::Args)]
#[command(after_help = format!("{COMMANDS}\n\n{}", super::examples::PLAY))]
pub(crate) struct PlayArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Stop after this many seconds (default: when told to quit; ramps then
    /// last 10 s).
    #[arg(long, allow_negative_numbers = true)]
    seconds: Option<f64>,
    /// Frames per device callback (default: the device's choice).
    #[arg(long)]
    buffer: Option<u32>,
    /// Do not reload the behaviour when it (or one of its clips) changes on disk.
    #[arg(long)]
    no_reload: bool,
}

#[cfg(not(feature = "playback"))]
pub(crate) fn run(_a: &PlayArgs) -> anyhow::Result<std::process::ExitCode> {
    eprintln!(
        "animaudio was built without live playback.\n\
         Rebuild it with the `playback` feature:\n    \
         cargo install --path . --features playback\n\
         or run it from the source tree:\n    \
         cargo run --release --features playback -- play BEHAVIOUR\n\
         On Linux the feature needs the ALSA headers and pkg-config \
         (Debian/Ubuntu: apt-get install libasound2-dev pkg-config).\n\
         `animaudio render` writes the same sound to a WAV file without a device."
    );
    Ok(std::process::ExitCode::from(2))
}

#[cfg(feature = "playback")]
pub(crate) use live::run;

#[cfg(feature = "playback")]
mod live {
    use std::io::{BufRead, Write};
    use std::process::ExitCode;
    use std::sync::mpsc;
    use std::time::{Duration, Instant};

    use anyhow::{bail, Result};

    use animaudio::author::crossfade_to;
    use animaudio::engine::{Engine, EngineSettings, Event, StartOptions, StopMode};
    use animaudio::playback::{default_output, send_cues, Output, OutputSettings};
    use animaudio::{InstanceHandle, ParamId, Program, Scenario, TriggerId};

    use super::{PlayArgs, COMMANDS};

    /// Current values as the user sees them.
    fn show(program: &Program, values: &[f64], t: f64, master_db: f64) -> String {
        let mut s = String::new();
        for ((name, spec), v) in program.params().iter().zip(values) {
            match spec.values.get(*v as usize).filter(|_| spec.is_switch()) {
                Some(n) => s += &format!("{name}={n} "),
                None => s += &format!("{name}={v:.6} "),
            }
        }
        format!(
            "{}| gain {master_db:+.1} dB | {t:.1} s",
            s.trim_end().replace(".000000", "") + " "
        )
    }

    /// A trigger's id and name (`None`: the behaviour's first).
    fn trigger_named(program: &Program, name: Option<&str>) -> Result<(TriggerId, String)> {
        let name = match name {
            Some(n) => n.to_owned(),
            None => match program.triggers().first() {
                Some(first) => first.clone(),
                None => bail!("behaviour {} has no triggers", program.name()),
            },
        };
        Ok((program.trigger_id(&name)?, name))
    }

    /// A parameter's id and its index in `program.params()`.
    fn param_named(program: &Program, name: &str) -> Result<(ParamId, usize)> {
        let id = program.param_id(name)?;
        let i = program
            .params()
            .iter()
            .position(|(n, _)| n == name)
            .expect("param_id found it");
        Ok((id, i))
    }

    /// Update the shown values of automated parameters to time `t`.
    fn follow(
        program: &Program,
        scenario: &Scenario,
        automated: &[usize],
        values: &mut [f64],
        t: f64,
    ) {
        for ((_, v), &i) in scenario.values_at(t).zip(automated) {
            values[i] = program.params()[i].1.clamp(v);
        }
    }

    enum Line {
        Param(ParamId, usize, f64, f64),
        Trigger(TriggerId, String, f64),
        Gain(f64),
        Show,
        Help,
        Quit,
    }

    fn parse(program: &Program, line: &str) -> Result<Option<Line>> {
        let words: Vec<&str> = line
            .split(|c: char| c.is_whitespace() || c == '=')
            .filter(|w| !w.is_empty())
            .collect();
        let num = |w: &str, what: &str| -> Result<f64> {
            match w.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => bail!("{what} {w:?} is not a finite number"),
            }
        };
        Ok(Some(match words.as_slice() {
            [] => return Ok(None),
            ["quit" | "q" | "exit" | "stop"] => Line::Quit,
            ["show"] => Line::Show,
            ["help" | "?"] => Line::Help,
            ["gain", db] => Line::Gain(num(db, "gain")?),
            ["trigger" | "t", rest @ ..] => {
                let (name, intensity) = match rest {
                    [] => (None, 1.0),
                    [x] => match x.parse::<f64>() {
                        Ok(i) => (None, i),
                        Err(_) => (Some(*x), 1.0),
                    },
                    [n, i] => (Some(*n), num(i, "intensity")?),
                    _ => bail!("usage: trigger [NAME] [INTENSITY]"),
                };
                if !(0.0..=1.0).contains(&intensity) {
                    bail!("the intensity must be within 0..=1");
                }
                let (id, name) = trigger_named(program, name)?;
                Line::Trigger(id, name, intensity)
            }
            ["release", rest @ ..] if rest.len() <= 1 => {
                let (id, name) = trigger_named(program, rest.first().copied())?;
                Line::Trigger(id, name, 0.0)
            }
            [name, value, ramp @ ..] if ramp.len() <= 1 => {
                let (id, i) = param_named(program, name)?;
                let spec = &program.params()[i].1;
                let v = match spec.value_of(value) {
                    Some(v) => v,
                    None => num(value, "value")?,
                };
                let ramp = match ramp.first() {
                    Some(r) => num(r, "ramp")?.max(0.0),
                    None => 0.0,
                };
                Line::Param(id, i, spec.clamp(v), ramp)
            }
            _ => bail!("unknown command {line:?} (type `help`)"),
        }))
    }

    /// What a reload swaps in: the program, its scenario (cues up to `frames`
    /// plus the look-ahead already sent), which parameters it automates, the values
    /// shown, and the playing instance.
    type Swapped = (Program, Scenario, Vec<usize>, Vec<f64>, InstanceHandle);

    /// Crossfade from the playing instance `h` of `old` to a new instance of `new`
    /// that starts where the old one is: the same parameter values (by name), the
    /// rest of the scenario.
    #[allow(clippy::too_many_arguments)]
    fn swap(
        a: &PlayArgs,
        engine: &mut Engine,
        h: InstanceHandle,
        old: &Program,
        values: &[f64],
        new: Program,
        frames: u64,
        duration: f64,
    ) -> Result<Swapped> {
        let rate = new.options().sample_rate;
        let opts = a
            .scenario
            .options(&new, duration, a.scenario.parse_triggers()?)?;
        let mut scenario = Scenario::new(&new, &opts)?;
        // What the old instance was already sent is not sent again.
        while scenario.next_cue(frames + rate as u64 / 10).is_some() {}
        let automated: Vec<usize> = opts
            .automation
            .iter()
            .map(|(n, _)| param_named(&new, n).map(|(_, i)| i))
            .collect::<Result<_>>()?;
        let mut now: Vec<f64> = new
            .params()
            .iter()
            .map(|(name, spec)| {
                old.params()
                    .iter()
                    .position(|(n, _)| n == name)
                    .map_or(spec.default, |i| spec.clamp(values[i]))
            })
            .collect();
        follow(&new, &scenario, &automated, &mut now, frames as f64 / rate);
        let params = new
            .params()
            .iter()
            .zip(&now)
            .map(|((name, _), &v)| Ok((new.param_id(name)?, v)))
            .collect::<Result<_>>()?;
        let start = StartOptions {
            seed: Some(opts.seed),
            params,
            ..StartOptions::default()
        };
        let (_, h) = crossfade_to(engine, h, new.clone(), start, crate::cli::reload::FADE_S)?;
        Ok((new, scenario, automated, now, h))
    }

    pub(crate) fn run(a: &PlayArgs) -> Result<ExitCode> {
        if a.scenario.is_scene() {
            return play_scene(a);
        }
        let limiter = a.scenario.limiter()?;
        let (device, rate) = default_output()?;
        // A bundle is not edited in place: nothing to watch.
        let watch = (!a.no_reload && !crate::cli::is_bundle(&a.scenario.behaviour)).then(|| {
            let options = animaudio::CompileOptions {
                sample_rate: f64::from(rate),
                quality: a.scenario.quality.into(),
            };
            crate::cli::reload::watch(a.scenario.behaviour.clone(), options)
        });
        let mut program = a.scenario.compile(rate)?;
        let triggers = a.scenario.parse_triggers()?;
        let duration = a.seconds.unwrap_or(10.0);
        let opts = a.scenario.options(&program, duration, triggers)?;
        let mut scenario = Scenario::new(&program, &opts)?;
        // Where each automated parameter sits in `program.params()`, for `show`.
        let mut automated: Vec<usize> = opts
            .automation
            .iter()
            .map(|(n, _)| param_named(&program, n).map(|(_, i)| i))
            .collect::<Result<_>>()?;

        let (mut engine, renderer) = Engine::new(EngineSettings {
            sample_rate: f64::from(rate),
            max_instances: 4,
            max_voices: 4,
            limiter,
            ..EngineSettings::default()
        });
        let id = engine.load(program.clone(), 0)?;
        let mut values: Vec<f64> = program.params().iter().map(|(_, s)| s.default).collect();
        follow(&program, &scenario, &automated, &mut values, 0.0);
        let mut h = engine.start(
            id,
            StartOptions {
                seed: Some(opts.seed),
                params: scenario.initial_values().collect(),
                ..StartOptions::default()
            },
        )?;
        let output = Output::start(
            renderer,
            OutputSettings {
                buffer_frames: a.buffer,
                max_frames: None,
            },
        )?;
        let interactive = std::io::IsTerminal::is_terminal(&std::io::stdin());
        eprintln!(
            "playing {} on {device} ({}){}",
            program.name(),
            output.describe(),
            if interactive {
                "; type `help` for commands, `quit` to stop"
            } else {
                ""
            }
        );
        let mut master_db = 0.0;
        println!("{}", show(&program, &values, 0.0, master_db));

        // Standard input on its own thread; the loop below never blocks on it.
        let (tx, rx) = mpsc::channel::<Option<String>>();
        std::thread::spawn(move || {
            for line in std::io::stdin().lock().lines() {
                match line {
                    Ok(l) => {
                        if tx.send(Some(l)).is_err() {
                            return;
                        }
                    }
                    Err(_) => break,
                }
            }
            let _ = tx.send(None);
        });

        let reloads = watch.map(|w| crate::cli::reload::spawn(w, &program));

        let start = Instant::now();
        let mut status = ExitCode::SUCCESS;
        // The control loop: 60 Hz, like a game's.
        loop {
            let frames = output.frames_played();
            let t = frames as f64 / f64::from(rate);
            if let Some(e) = output.error() {
                eprintln!("error: the audio device failed ({e}); stopping");
                status = ExitCode::FAILURE;
                break;
            }
            if a.seconds.is_some_and(|s| t >= s) {
                break;
            }
            if frames == 0 && start.elapsed() > Duration::from_secs(5) {
                eprintln!("error: the audio device plays nothing (no callback in 5 s); stopping");
                status = ExitCode::FAILURE;
                break;
            }
            // The scenario's cues go 100 ms ahead of the device, stamped with
            // their frames, so they land where an offline render puts them.
            follow(&program, &scenario, &automated, &mut values, t);
            if let Err(e) = send_cues(&mut engine, h, &mut scenario, frames + u64::from(rate) / 10)
            {
                eprintln!("error: {e}");
            }
            let mut quit = false;
            while let Ok(line) = rx.try_recv() {
                let Some(line) = line else {
                    // End of input: quit, unless a duration was given.
                    quit = a.seconds.is_none();
                    break;
                };
                match parse(&program, line.trim()) {
                    Ok(None) => {}
                    Ok(Some(Line::Quit)) => quit = true,
                    Ok(Some(Line::Help)) => println!("{COMMANDS}"),
                    Ok(Some(Line::Show)) => println!("{}", show(&program, &values, t, master_db)),
                    Ok(Some(Line::Param(p, i, v, ramp))) => match engine.set_param(h, p, v, ramp) {
                        Ok(()) => {
                            values[i] = v;
                            println!("{}", show(&program, &values, t, master_db));
                        }
                        Err(e) => eprintln!("{e}"),
                    },
                    Ok(Some(Line::Trigger(tid, name, i))) => match engine.trigger(h, tid, i) {
                        Ok(()) => println!("trigger {name} {i}"),
                        Err(e) => eprintln!("{e}"),
                    },
                    Ok(Some(Line::Gain(db))) => {
                        match engine.set_master_gain(10f64.powf(db / 20.0) as f32, 0.05) {
                            Ok(()) => {
                                master_db = db;
                                println!("{}", show(&program, &values, t, master_db));
                            }
                            Err(e) => eprintln!("{e}"),
                        }
                    }
                    Err(e) => eprintln!("{e:#}"),
                }
                let _ = std::io::stdout().flush();
            }
            if quit {
                break;
            }
            while let Some(result) = reloads.as_ref().and_then(|r| r.try_recv().ok()) {
                let behaviour = a.scenario.behaviour.display();
                let swapped = result.map_err(|e| anyhow::anyhow!("{e}")).and_then(|new| {
                    swap(a, &mut engine, h, &program, &values, new, frames, duration)
                });
                match swapped {
                    Ok(s) => {
                        (program, scenario, automated, values, h) = s;
                        eprintln!("reloaded {behaviour}");
                    }
                    Err(e) => {
                        eprintln!("{e:#}");
                        eprintln!("reload: {behaviour} has errors; the old version plays on");
                    }
                }
                let _ = std::io::stderr().flush();
            }
            engine.update().for_each(drop);
            std::thread::sleep(Duration::from_millis(16));
        }
        // Fade out, and give the device a moment to play the fade.
        if engine.stop(h, StopMode::Fade(0.05)).is_ok() && output.error().is_none() {
            let until = Instant::now() + Duration::from_millis(500);
            'wait: while Instant::now() < until {
                for e in engine.update() {
                    if e == Event::Finished(h) {
                        break 'wait;
                    }
                }
                std::thread::sleep(Duration::from_millis(10));
            }
        }
        if output.glitches() > 0 {
            eprintln!(
                "note: the audio device reported {} underruns or overruns (audible glitches; the machine may be loaded)",
                output.glitches()
            );
        }
        drop(output);
        Ok(status)
    }

    // ───────────── SCENE: `play scenes/street.toml` ─────────────

    /// Play a scene as its file says, until `--seconds`, `quit` or the end of input.
    fn play_scene(a: &PlayArgs) -> Result<ExitCode> {
        let limiter = a.scenario.limiter()?;
        let (device, rate) = default_output()?;
        let options = animaudio::CompileOptions {
            sample_rate: f64::from(rate),
            quality: a.scenario.quality.into(),
        };
        let scene = a.scenario.compile_scene(&options)?;
        let (mut engine, renderer) = Engine::new(EngineSettings {
            sample_rate: f64::from(rate),
            limiter,
            ..EngineSettings::default()
        });
        engine.play_scene(&scene)?;
        let output = Output::start(
            renderer,
            OutputSettings {
                buffer_frames: a.buffer,
                max_frames: None,
            },
        )?;
        eprintln!(
            "playing scene {} on {device} ({}); `quit` or Ctrl-D stops",
            scene.name(),
            output.describe()
        );
        let (tx, rx) = mpsc::channel::<Option<String>>();
        std::thread::spawn(move || {
            for line in std::io::stdin()
                .lock()
                .lines()
                .map_while(std::result::Result::ok)
            {
                if tx.send(Some(line)).is_err() {
                    return;
                }
            }
            let _ = tx.send(None);
        });
        let mut status = ExitCode::SUCCESS;
        loop {
            let t = output.frames_played() as f64 / f64::from(rate);
            if let Some(e) = output.error() {
                eprintln!("error: the audio device failed ({e}); stopping");
                status = ExitCode::FAILURE;
                break;
            }
            if a.seconds.is_some_and(|s| t >= s) {
                break;
            }
            match rx.try_recv() {
                Ok(Some(l)) if l.trim() == "quit" => break,
                Ok(None) if a.seconds.is_none() => break,
                _ => {}
            }
            engine.update().for_each(drop);
            std::thread::sleep(Duration::from_millis(16));
        }
        let _ = engine.set_master_gain(0.0, 0.05);
        std::thread::sleep(Duration::from_millis(100));
        if output.glitches() > 0 {
            eprintln!(
                "note: the audio device reported {} underruns or overruns (audible glitches; the machine may be loaded)",
                output.glitches()
            );
        }
        drop(output);
        Ok(status)
    }
}
