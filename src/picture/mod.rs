//! Pictures of sound, for people: a render's spectrogram and waveform with a lane
//! per automated parameter and a mark at each trigger ([`RenderPicture`], which
//! watches a render stream by as a [`Sink`] wrapper, [`Picturing`]), a clip's
//! spectrogram ([`clip_picture`]), and the crossfade gain of every layer of a
//! crossfader over its driving parameter ([`crossfade_picture`]).
//!
//! Pictures are plain RGB rasters ([`Image`]); encoding them (PNG) is the caller's
//! business, so the library needs no image or font crate. They carry no text: the
//! layout is fixed and documented instead (top to bottom: spectrogram, log
//! frequency from [`LOWEST_HZ`] at the bottom to Nyquist at the top, −100 to 0 dBFS
//! dark to bright; waveform; one lane per automated parameter, in the order given,
//! its range bottom to top).
//!
//! A render's picture costs memory per column, not per second: each column keeps
//! one analysis window and the waveform's extremes, so an hour draws like a minute.

mod raster;
internal! { mod spectrum; }

pub use raster::{heat, Image, Rgb};

use crate::clip::Clip;
use crate::param::{Automation, ParamSpec};
use crate::program::Program;
use crate::render::{RenderOptions, Sink, SinkError};

/// Analysis window of the spectrogram, frames.
pub const WINDOW: usize = 1024;
/// Height of the spectrogram, pixels.
pub const SPECTROGRAM_HEIGHT: usize = 240;
/// Height of the waveform, pixels.
pub const WAVEFORM_HEIGHT: usize = 100;
/// Height of one parameter lane, pixels.
pub const LANE_HEIGHT: usize = 48;
/// Space between panels, pixels.
pub const GAP: usize = 4;
/// The colour of a parameter lane's line.
pub const LANE_COLOUR: Rgb = [90, 230, 130];
/// The colour of a trigger mark.
pub const MARK_COLOUR: Rgb = [255, 60, 60];

const BACKGROUND: Rgb = [18, 18, 22];
const PANEL: Rgb = [32, 32, 38];
const WAVE: Rgb = [120, 180, 255];
const AXIS: Rgb = [70, 70, 80];
/// Spectrogram range: −100 dBFS (dark) to 0 dBFS (bright).
const FLOOR_DB: f64 = -100.0;
/// The spectrogram's lowest frequency (its bottom row), Hz.
pub const LOWEST_HZ: f64 = 20.0;

/// Spectrogram and waveform columns of a mono signal of known length, fed block
/// by block.
#[derive(Debug, Clone)]
struct Analysis {
    rate: f64,
    total: u64,
    width: usize,
    /// First frame of each column's analysis window.
    starts: Vec<u64>,
    windows: Vec<Vec<f32>>,
    /// Per column: (min, max) of the waveform.
    extremes: Vec<(f32, f32)>,
    seen: u64,
    first: usize,
}

impl Analysis {
    fn new(rate: f64, total: u64, width: usize) -> Self {
        let width = width.max(1);
        let n = WINDOW as u64;
        let starts = (0..width)
            .map(|x| {
                let centre = (x as u64 * 2 + 1) * total / (2 * width as u64);
                centre.saturating_sub(n / 2).min(total.saturating_sub(n))
            })
            .collect();
        Self {
            rate,
            total,
            width,
            starts,
            windows: vec![Vec::new(); width],
            extremes: vec![(0.0, 0.0); width],
            seen: 0,
            first: 0,
        }
    }

    fn push(&mut self, mono: &[f32]) {
        let f0 = self.seen;
        let f1 = f0 + mono.len() as u64;
        let n = WINDOW as u64;
        while self.first < self.width && self.starts[self.first] + n <= f0 {
            self.first += 1;
        }
        for x in self.first..self.width {
            let s = self.starts[x];
            if s >= f1 {
                break;
            }
            let a = s.max(f0);
            let b = (s + n).min(f1);
            if a < b {
                self.windows[x].extend_from_slice(&mono[(a - f0) as usize..(b - f0) as usize]);
            }
        }
        if self.total > 0 {
            let width = self.width as u64;
            for (i, &m) in mono.iter().enumerate() {
                let f = f0 + i as u64;
                let x =
                    ((f * width).checked_div(self.total).unwrap_or(0) as usize).min(self.width - 1);
                let e = &mut self.extremes[x];
                e.0 = e.0.min(m);
                e.1 = e.1.max(m);
            }
        }
        self.seen = f1;
    }

    fn draw_spectrogram(&self, img: &mut Image, top: usize) {
        // Rows on a log-frequency scale from LOWEST_HZ (bottom) to Nyquist (top),
        // as fractions of Nyquist: bin k of n/2 is at k / (n/2) of it.
        let bins = WINDOW / 2;
        let low = (LOWEST_HZ / (self.rate / 2.0)).clamp(1e-4, 0.5);
        let edge = |r: usize| -> usize {
            let u = r as f64 / SPECTROGRAM_HEIGHT as f64;
            ((low.powf(1.0 - u) * bins as f64).floor() as usize).min(bins - 1)
        };
        for (x, w) in self.windows.iter().enumerate() {
            let mut frame = w.clone();
            frame.resize(WINDOW, 0.0);
            let db = spectrum::magnitude_db(&frame);
            for row in 0..SPECTROGRAM_HEIGHT {
                // Row 0 is the top. Each row takes the loudest of its bins.
                let r = SPECTROGRAM_HEIGHT - 1 - row;
                let lo = edge(r);
                let hi = edge(r + 1).max(lo + 1).min(bins);
                let v = db[lo..hi].iter().copied().fold(f64::NEG_INFINITY, f64::max);
                let t = (v - FLOOR_DB) / -FLOOR_DB;
                img.set(x as i64, (top + row) as i64, heat(t));
            }
        }
    }

    fn draw_waveform(&self, img: &mut Image, top: usize) {
        let h = WAVEFORM_HEIGHT as f64;
        img.fill(
            0,
            top as i64,
            self.width as i64,
            (top + WAVEFORM_HEIGHT) as i64,
            PANEL,
        );
        let mid = top as i64 + WAVEFORM_HEIGHT as i64 / 2;
        img.hline(mid, 0, self.width as i64, AXIS);
        let y = |v: f32| {
            top as i64 + ((1.0 - f64::from(v.clamp(-1.0, 1.0))) * 0.5 * (h - 1.0)).round() as i64
        };
        for (x, &(lo, hi)) in self.extremes.iter().enumerate() {
            if hi > lo {
                img.vline(x as i64, y(hi), y(lo), WAVE);
            }
        }
    }
}

fn mono(interleaved: &[f32], channels: usize) -> Vec<f32> {
    interleaved
        .chunks_exact(channels.max(1))
        .map(|f| f.iter().sum::<f32>() / f.len() as f32)
        .collect()
}

/// The picture of one render, built as its blocks go by (see [`Picturing`]).
#[derive(Debug, Clone)]
pub struct RenderPicture {
    analysis: Analysis,
    seconds: f64,
    lanes: Vec<(ParamSpec, Automation)>,
    triggers: Vec<f64>,
}

impl RenderPicture {
    /// A picture `width` pixels wide of the render of `program` with `opts` at
    /// `rate` Hz (stereo): a lane for each of `opts.automation`, in order, and a
    /// mark at each of `opts.triggers`.
    pub fn new(program: &Program, opts: &RenderOptions, rate: u32, width: usize) -> Self {
        let total = (opts.seconds * f64::from(rate)).round().max(0.0) as u64;
        let lanes = opts
            .automation
            .iter()
            .filter_map(|(name, a)| {
                let spec = program.params().iter().find(|(n, _)| n == name)?.1.clone();
                Some((spec, a.clone()))
            })
            .collect();
        Self {
            analysis: Analysis::new(f64::from(rate), total, width),
            seconds: opts.seconds,
            lanes,
            triggers: opts.triggers.iter().map(|t| t.seconds).collect(),
        }
    }

    /// Take the next block of interleaved stereo.
    pub fn push(&mut self, interleaved: &[f32]) {
        self.analysis.push(&mono(interleaved, 2));
    }

    /// The picture (of what has been pushed so far).
    pub fn image(&self) -> Image {
        let w = self.analysis.width;
        let height =
            SPECTROGRAM_HEIGHT + GAP + WAVEFORM_HEIGHT + self.lanes.len() * (GAP + LANE_HEIGHT);
        let mut img = Image::new(w, height, BACKGROUND);
        self.analysis.draw_spectrogram(&mut img, 0);
        let wave_top = SPECTROGRAM_HEIGHT + GAP;
        self.analysis.draw_waveform(&mut img, wave_top);
        let x_of = |t: f64| ((t / self.seconds) * w as f64).floor() as i64;
        for (i, (spec, a)) in self.lanes.iter().enumerate() {
            let top = wave_top + WAVEFORM_HEIGHT + GAP + i * (GAP + LANE_HEIGHT);
            img.fill(0, top as i64, w as i64, (top + LANE_HEIGHT) as i64, PANEL);
            let mut prev: Option<i64> = None;
            for x in 0..w {
                let t = (x as f64 + 0.5) / w as f64 * self.seconds;
                let v = spec.clamp(a.value_at(t, self.seconds));
                let u = (v - spec.min) / (spec.max - spec.min);
                let y = top as i64 + ((1.0 - u) * (LANE_HEIGHT - 1) as f64).round() as i64;
                img.vline(x as i64, prev.unwrap_or(y), y, LANE_COLOUR);
                prev = Some(y);
            }
        }
        for &t in &self.triggers {
            let x = x_of(t).min(w as i64 - 1);
            img.vline(x, 0, 7, MARK_COLOUR);
            img.vline(x, wave_top as i64, height as i64 - 1, MARK_COLOUR);
        }
        img
    }
}

/// A [`Sink`] that passes every block on to `inner` and draws it into `picture`.
pub struct Picturing<'a> {
    /// Where the audio goes.
    pub inner: &'a mut dyn Sink,
    /// The picture being drawn.
    pub picture: RenderPicture,
}

impl Sink for Picturing<'_> {
    fn write(&mut self, interleaved: &[f32]) -> Result<(), SinkError> {
        self.picture.push(interleaved);
        self.inner.write(interleaved)
    }

    fn finish(&mut self) -> Result<(), SinkError> {
        self.inner.finish()
    }
}

/// A clip's spectrogram over its waveform, `width` pixels wide.
pub fn clip_picture(clip: &Clip, width: usize) -> Image {
    let frames = clip.frames();
    let mut a = Analysis::new(clip.sample_rate, frames as u64, width);
    let n = clip.channels.len().max(1) as f32;
    let mix: Vec<f32> = (0..frames)
        .map(|i| clip.channels.iter().map(|c| c[i]).sum::<f32>() / n)
        .collect();
    a.push(&mix);
    let mut img = Image::new(
        a.width,
        SPECTROGRAM_HEIGHT + GAP + WAVEFORM_HEIGHT,
        BACKGROUND,
    );
    a.draw_spectrogram(&mut img, 0);
    a.draw_waveform(&mut img, SPECTROGRAM_HEIGHT + GAP);
    img
}

/// Height of one set's panel in [`crossfade_picture`], pixels.
pub const CROSSFADE_HEIGHT: usize = 200;

/// A distinct colour for curve `i`.
pub fn palette(i: usize) -> Rgb {
    let h = (i as f64 * 0.618_033_988_75).fract() * 6.0;
    let x = 1.0 - (h % 2.0 - 1.0).abs();
    let (r, g, b) = match h as u32 {
        0 => (1.0, x, 0.0),
        1 => (x, 1.0, 0.0),
        2 => (0.0, 1.0, x),
        3 => (0.0, x, 1.0),
        4 => (x, 0.0, 1.0),
        _ => (1.0, 0.0, x),
    };
    let c = |v: f64| (90.0 + v * 165.0) as u8;
    [c(r), c(g), c(b)]
}

/// The crossfade gain of every layer of a crossfader over its driving parameter's
/// range (left to right), one panel per set (in key order), gain 0 at the bottom
/// of a panel and the largest gain at its top; a faint line at each layer's key.
/// `None` for algorithms without layers.
pub fn crossfade_picture(program: &Program, width: usize) -> Option<Image> {
    let spec = program.drive()?;
    let width = width.max(2);
    let columns: Vec<_> = (0..width)
        .map(|x| {
            let v = spec.min + (spec.max - spec.min) * x as f64 / (width - 1) as f64;
            program.layer_gains(v)
        })
        .collect();
    let first = columns.first()?;
    let mut sets: Vec<&str> = Vec::new();
    for g in first {
        if !sets.contains(&g.set.as_str()) {
            sets.push(&g.set);
        }
    }
    let top_gain = columns.iter().flatten().map(|g| g.gain).fold(1.0, f64::max);
    let height = sets.len() * (CROSSFADE_HEIGHT + GAP) - GAP;
    let mut img = Image::new(width, height, BACKGROUND);
    for (si, set) in sets.iter().enumerate() {
        let top = (si * (CROSSFADE_HEIGHT + GAP)) as i64;
        img.fill(0, top, width as i64, top + CROSSFADE_HEIGHT as i64, PANEL);
        let y =
            |g: f64| top + ((1.0 - g / top_gain) * (CROSSFADE_HEIGHT - 1) as f64).round() as i64;
        for (li, g) in first.iter().enumerate().filter(|(_, g)| g.set == *set) {
            let kx =
                ((g.key - spec.min) / (spec.max - spec.min) * (width - 1) as f64).round() as i64;
            img.vline(kx, top, top + CROSSFADE_HEIGHT as i64 - 1, AXIS);
            let mut prev = None;
            for (x, col) in columns.iter().enumerate() {
                let yy = y(col[li].gain);
                img.vline(x as i64, prev.unwrap_or(yy), yy, palette(li));
                prev = Some(yy);
            }
        }
    }
    Some(img)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn analysis_windows_fill_from_blocks_of_any_size() {
        let signal: Vec<f32> = (0..10_000).map(|i| (i as f32 * 0.01).sin()).collect();
        let mut whole = Analysis::new(48_000.0, 10_000, 50);
        whole.push(&signal);
        let mut pieces = Analysis::new(48_000.0, 10_000, 50);
        for c in signal.chunks(37) {
            pieces.push(c);
        }
        assert_eq!(whole.windows, pieces.windows);
        assert!(whole.windows.iter().all(|w| w.len() == WINDOW));
        assert_eq!(whole.extremes, pieces.extremes);
    }
}
