//! Live output through cpal (cargo feature `playback`; on Linux it needs
//! `libasound2-dev` and `pkg-config` to build).
//!
//! [`Output::start`] moves a [`Renderer`] into the device's callback. The callback
//! only renders, converts and counts: no allocation, lock or I/O. Stream errors are
//! recorded with a flag the control side polls ([`Output::error`]), so a device
//! that disappears ends playback with a message, never a hang or a panic.
//!
//! Live output is not a [`Sink`](crate::Sink): the device pulls on its own clock,
//! and the renderer runs inside its callback so that a command reaches the next
//! callback rather than waiting behind a ring of already-rendered audio. A
//! [`Scenario`] drives it through the engine with [`send_cues`].

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use cpal::traits::{DeviceTrait, HostTrait, StreamTrait};
use cpal::{FromSample, SizedSample};

use crate::engine::{Engine, EngineError, InstanceHandle, Renderer};
use crate::render::{Action, Scenario};

/// Why playback could not start.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlaybackError {
    /// The host has no default output device.
    #[error(
        "no audio output device found (on Linux: no ALSA default device; \
         check `aplay -L`, or that the user may open the sound card)"
    )]
    NoDevice,
    /// The device's configuration could not be read or is not usable.
    #[error("audio device {device}: {message}")]
    Config {
        /// The device's name.
        device: String,
        /// What went wrong.
        message: String,
    },
    /// The stream could not be opened or started.
    #[error("audio device {device}: cannot open an output stream: {source}")]
    Stream {
        /// The device's name.
        device: String,
        /// cpal's error.
        #[source]
        source: cpal::Error,
    },
}

/// What to ask of the device.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct OutputSettings {
    /// Frames per callback (`None`: the device's default).
    pub buffer_frames: Option<u32>,
    /// Stop rendering after this many frames and output silence (for captures).
    pub max_frames: Option<u64>,
}

/// The default output device's name and sample rate, to compile programs for it.
///
/// # Errors
/// [`PlaybackError::NoDevice`] or [`PlaybackError::Config`].
pub fn default_output() -> Result<(String, u32), PlaybackError> {
    let device = cpal::default_host()
        .default_output_device()
        .ok_or(PlaybackError::NoDevice)?;
    let name = device_name(&device);
    let config = device
        .default_output_config()
        .map_err(|e| PlaybackError::Config {
            device: name.clone(),
            message: e.to_string(),
        })?;
    Ok((name, config.sample_rate()))
}

fn device_name(device: &cpal::Device) -> String {
    device
        .description()
        .map_or_else(|_| "default".to_owned(), |d| d.to_string())
}

#[derive(Debug, Default)]
struct Shared {
    frames: AtomicU64,
    done: AtomicBool,
    failed: AtomicBool,
    message: Mutex<Option<String>>,
    /// Glitches the stream survived (underruns, overruns): counted, not fatal.
    glitches: AtomicU64,
}

/// A playing output stream; dropping it stops playback.
pub struct Output {
    _stream: cpal::Stream,
    shared: Arc<Shared>,
    device: String,
    sample_rate: u32,
    channels: u16,
    format: String,
}

impl std::fmt::Debug for Output {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Output")
            .field("device", &self.device)
            .field("sample_rate", &self.sample_rate)
            .field("channels", &self.channels)
            .finish_non_exhaustive()
    }
}

/// Largest callback handled in one render; longer callbacks are rendered in pieces.
const CHUNK: usize = 4096;

impl Output {
    /// Open the default output device at the renderer's sample rate and play.
    ///
    /// # Errors
    /// [`PlaybackError`] when there is no device or the stream cannot be opened.
    pub fn start(renderer: Renderer, settings: OutputSettings) -> Result<Output, PlaybackError> {
        let device = cpal::default_host()
            .default_output_device()
            .ok_or(PlaybackError::NoDevice)?;
        let name = device_name(&device);
        let default = device
            .default_output_config()
            .map_err(|e| PlaybackError::Config {
                device: name.clone(),
                message: e.to_string(),
            })?;
        let rate = renderer.sample_rate().round() as u32;
        let channels = default.channels().max(1);
        let config = cpal::StreamConfig {
            channels,
            sample_rate: rate,
            buffer_size: settings
                .buffer_frames
                .map_or(cpal::BufferSize::Default, cpal::BufferSize::Fixed),
        };
        let shared = Arc::new(Shared::default());
        let format = default.sample_format();
        let build = |r: Renderer| -> Result<cpal::Stream, cpal::Error> {
            match format {
                cpal::SampleFormat::I16 => stream::<i16>(&device, &config, r, &shared, settings),
                cpal::SampleFormat::I32 => stream::<i32>(&device, &config, r, &shared, settings),
                cpal::SampleFormat::U16 => stream::<u16>(&device, &config, r, &shared, settings),
                _ => stream::<f32>(&device, &config, r, &shared, settings),
            }
        };
        let s = build(renderer).map_err(|source| PlaybackError::Stream {
            device: name.clone(),
            source,
        })?;
        s.play().map_err(|source| PlaybackError::Stream {
            device: name.clone(),
            source,
        })?;
        Ok(Output {
            _stream: s,
            shared,
            device: name,
            sample_rate: rate,
            channels,
            format: format.to_string(),
        })
    }

    /// The device's name.
    pub fn device(&self) -> &str {
        &self.device
    }

    /// `"48000 Hz, 2 channels, f32"`.
    pub fn describe(&self) -> String {
        format!(
            "{} Hz, {} channels, {}",
            self.sample_rate, self.channels, self.format
        )
    }

    /// Frames handed to the device so far.
    pub fn frames_played(&self) -> u64 {
        self.shared.frames.load(Ordering::Relaxed)
    }

    /// Whether `max_frames` have been rendered (the rest is silence).
    pub fn is_done(&self) -> bool {
        self.shared.done.load(Ordering::Acquire)
    }

    /// How many underruns or overruns the stream has reported and played on through
    /// (a loaded machine, a late callback). They are audible glitches, not failures.
    pub fn glitches(&self) -> u64 {
        self.shared.glitches.load(Ordering::Acquire)
    }

    /// The stream's error, if it has failed (the device disappeared, …).
    pub fn error(&self) -> Option<String> {
        if !self.shared.failed.load(Ordering::Acquire) {
            return None;
        }
        Some(
            self.shared
                .message
                .lock()
                .ok()
                .and_then(|m| m.clone())
                .unwrap_or_else(|| "stream error".to_owned()),
        )
    }
}

fn stream<T>(
    device: &cpal::Device,
    config: &cpal::StreamConfig,
    mut renderer: Renderer,
    shared: &Arc<Shared>,
    settings: OutputSettings,
) -> Result<cpal::Stream, cpal::Error>
where
    T: SizedSample + FromSample<f32> + Send + 'static,
{
    let channels = usize::from(config.channels);
    let mut stereo = vec![0.0f32; 2 * CHUNK];
    let data = Arc::clone(shared);
    let errors = Arc::clone(shared);
    let limit = settings.max_frames.unwrap_or(u64::MAX);
    device.build_output_stream(
        *config,
        move |out: &mut [T], _: &cpal::OutputCallbackInfo| {
            // Real-time: no allocation, no lock, no I/O.
            for piece in out.chunks_mut(channels * CHUNK) {
                let frames = piece.len() / channels;
                let played = data.frames.load(Ordering::Relaxed);
                let live = limit.saturating_sub(played).min(frames as u64) as usize;
                let buf = &mut stereo[..2 * frames];
                renderer.process(&mut buf[..2 * live]);
                buf[2 * live..].fill(0.0);
                for (o, s) in piece.chunks_exact_mut(channels).zip(buf.chunks_exact(2)) {
                    if channels == 1 {
                        o[0] = T::from_sample(0.5 * (s[0] + s[1]));
                    } else {
                        o[0] = T::from_sample(s[0]);
                        o[1] = T::from_sample(s[1]);
                        for x in &mut o[2..] {
                            *x = T::from_sample(0.0);
                        }
                    }
                }
                data.frames.store(played + frames as u64, Ordering::Relaxed);
                if played + frames as u64 >= limit {
                    data.done.store(true, Ordering::Release);
                }
            }
        },
        move |e: cpal::Error| {
            // Off the data path. An underrun or overrun is a glitch the stream recovers
            // from (cpal's ALSA host re-prepares the device): count it and play on.
            // Anything else (the device went away, the stream was invalidated) ends
            // playback: record the message for the control side.
            if matches!(
                e.kind(),
                cpal::ErrorKind::Xrun
                    | cpal::ErrorKind::RealtimeDenied
                    | cpal::ErrorKind::DeviceChanged
            ) {
                errors.glitches.fetch_add(1, Ordering::AcqRel);
                return;
            }
            if let Ok(mut m) = errors.message.lock() {
                *m = Some(e.to_string());
            }
            errors.failed.store(true, Ordering::Release);
        },
        None,
    )
}

/// Send the cues of `scenario` due before renderer frame `until` to instance `h`,
/// each stamped with its frame: the live counterpart of the offline renderer's
/// [`Scenario::apply`]. Call it from the control loop with `until` a little ahead
/// of what the device has played (the cues are then in the queue before the
/// renderer reaches their frames). The instance must have been started at
/// renderer frame 0, as one started before [`Output::start`] is.
///
/// # Errors
/// [`EngineError`] for a stale handle or a full queue; the cue that failed is
/// dropped and the next call goes on after it.
pub fn send_cues(
    engine: &mut Engine,
    h: InstanceHandle,
    scenario: &mut Scenario,
    until: u64,
) -> Result<(), EngineError> {
    while let Some(cue) = scenario.next_cue(until) {
        match cue.action {
            Action::SetParam(p, v) => engine.set_param_at(h, p, v, 0.0, cue.frame)?,
            Action::Trigger(t, i) => engine.trigger_at(h, t, cue.frame, i)?,
        }
    }
    Ok(())
}
