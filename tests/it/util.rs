//! Shared helpers for the integration tests: temporary directories, fixture WAVs and
//! measurements of what a listener would hear.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use animaudio::{Behavior, CompileOptions, Program};

/// A directory removed when dropped.
pub struct TempDir(pub PathBuf);

impl TempDir {
    pub fn new(tag: &str) -> Self {
        static N: AtomicUsize = AtomicUsize::new(0);
        let p = std::env::temp_dir().join(format!(
            "animaudio-test-{tag}-{}-{}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).expect("create temp dir");
        Self(p)
    }

    pub fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Write a mono 32-bit float WAV.
pub fn write_mono(path: &Path, data: &[f32], rate: u32) {
    let spec = hound::WavSpec {
        channels: 1,
        sample_rate: rate,
        bits_per_sample: 32,
        sample_format: hound::SampleFormat::Float,
    };
    let mut w = hound::WavWriter::create(path, spec).expect("create wav");
    for &s in data {
        w.write_sample(s).expect("write");
    }
    w.finalize().expect("finalize");
}

/// A sine of `cycles` whole periods over `frames` frames.
pub fn sine_loop(frames: usize, cycles: usize, amp: f32) -> Vec<f32> {
    (0..frames)
        .map(|n| {
            amp * (2.0 * std::f64::consts::PI * (cycles * n) as f64 / frames as f64).sin() as f32
        })
        .collect()
}

/// Deterministic white noise in ±amp (xorshift; tests need no quality beyond that).
pub fn noise(frames: usize, seed: u64, amp: f32) -> Vec<f32> {
    let mut x = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    (0..frames)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            amp * ((x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0) as f32
        })
        .collect()
}

/// The committed synth patches, `samples/synth/*.toml`, in name order.
pub fn patches() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("samples/synth");
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("samples/synth exists")
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    v.sort();
    v
}

/// Run the `animaudio` binary with `args`, from the repository root.
pub fn animaudio(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_animaudio"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run animaudio")
}

/// Compile the behaviour `toml` written into `dir` as `name.toml`.
pub fn compile(dir: &TempDir, name: &str, toml: &str, config: &CompileOptions) -> Program {
    let path = dir.path(&format!("{name}.toml"));
    std::fs::write(&path, toml).expect("write behaviour");
    let b = Behavior::load(&path).unwrap_or_else(|e| panic!("{e}"));
    Program::compile(&b, config).unwrap_or_else(|e| panic!("{e}"))
}

/// What loading and compiling the behaviour at `path` refuses: every diagnostic of
/// the first step that fails, as the author reads it (none when it compiles).
pub fn refusals(path: &Path, config: &CompileOptions) -> Vec<String> {
    match Behavior::load(path) {
        Err(e) => e.diagnostics(),
        Ok(b) => match Program::compile(&b, config) {
            Err(e) => e.diagnostics(),
            Ok(_) => Vec::new(),
        },
    }
    .iter()
    .map(ToString::to_string)
    .collect()
}

/// One channel of interleaved stereo.
pub fn channel(x: &[f32], ch: usize) -> Vec<f32> {
    x.iter().skip(ch).step_by(2).copied().collect()
}

/// Root-mean-square.
pub fn rms(x: &[f32]) -> f64 {
    (x.iter().map(|&s| f64::from(s) * f64::from(s)).sum::<f64>() / x.len().max(1) as f64).sqrt()
}

/// Energy of `x − reference` relative to the reference's, in dB (how far a tier
/// is from the reference tier, sample by sample).
pub fn error_db(x: &[f32], reference: &[f32]) -> f64 {
    let e: f64 = x
        .iter()
        .zip(reference)
        .map(|(a, b)| f64::from(a - b).powi(2))
        .sum();
    let r: f64 = reference.iter().map(|&b| f64::from(b).powi(2)).sum();
    10.0 * (e / r).max(1e-30).log10()
}

/// Largest absolute sample.
pub fn peak(x: &[f32]) -> f32 {
    x.iter().fold(0.0f32, |m, s| m.max(s.abs()))
}

/// The same length and the same samples, bit for bit.
pub fn identical(a: &[f32], b: &[f32]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// Largest absolute sample-to-sample difference.
pub fn max_jump(x: &[f32]) -> f32 {
    x.windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .fold(0.0, f32::max)
}

/// Times of the rising zero crossings of `x`, in frames, linearly interpolated
/// between the samples either side.
pub fn zero_crossings(x: &[f32]) -> Vec<f64> {
    let mut crossings = Vec::new();
    for (i, w) in x.windows(2).enumerate() {
        if w[0] <= 0.0 && w[1] > 0.0 {
            crossings.push(i as f64 + f64::from(w[0] / (w[0] - w[1])));
        }
    }
    crossings
}

/// Frequency of a steady tone from its rising zero crossings (linearly
/// interpolated), averaged over the whole signal.
pub fn frequency(x: &[f32], rate: f64) -> f64 {
    let crossings = zero_crossings(x);
    assert!(crossings.len() > 2, "no tone found");
    let periods = (crossings.len() - 1) as f64;
    rate * periods / (crossings[crossings.len() - 1] - crossings[0])
}

/// Brightness as the RMS frequency (square root of the second spectral moment),
/// from the power of the first difference: E[Δx²] = E[x²]·4·sin²(πf/fs) for a tone.
pub fn rms_frequency(x: &[f32], rate: f64) -> f64 {
    let p: f64 = x.iter().map(|&s| f64::from(s).powi(2)).sum();
    let d: f64 = x.windows(2).map(|w| f64::from(w[1] - w[0]).powi(2)).sum();
    rate / std::f64::consts::PI * ((d / p).sqrt() / 2.0).min(1.0).asin()
}

pub fn db(x: f64) -> f64 {
    20.0 * x.max(1e-30).log10()
}

/// Indices of the non-zero samples (the onsets of one-sample click particles).
pub fn onsets(x: &[f32]) -> Vec<usize> {
    x.iter()
        .enumerate()
        .filter(|(_, &s)| s != 0.0)
        .map(|(i, _)| i)
        .collect()
}

/// Write a one-sample click of amplitude `amp` (a particle whose onset is exact).
pub fn write_click(path: &Path, amp: f32, rate: u32) {
    write_mono(path, &[amp], rate);
}

/// Render `frames` frames of `inst` in blocks of `block` frames (interleaved stereo).
pub fn render_blocks(inst: &mut animaudio::Instance, frames: usize, block: usize) -> Vec<f32> {
    let mut out = vec![0.0f32; 2 * frames];
    for chunk in out.chunks_mut(2 * block) {
        inst.process(chunk);
    }
    out
}

/// Assert that rendering in blocks of 1, 7, 64 and 512 frames gives identical
/// output, and that `reset()` reproduces it. `setup` fires the triggers and sets
/// the parameters of a fresh (or reset) instance.
pub fn check_block_invariance(
    program: &Program,
    seed: u64,
    frames: usize,
    setup: &dyn Fn(&mut animaudio::Instance),
) {
    let mut reference = program.instance(seed);
    setup(&mut reference);
    let want = render_blocks(&mut reference, frames, 64);
    assert!(want.iter().any(|&s| s != 0.0), "the render is silent");
    for block in [1, 7, 64, 512] {
        let mut inst = program.instance(seed);
        setup(&mut inst);
        let got = render_blocks(&mut inst, frames, block);
        assert!(
            identical(&got, &want),
            "blocks of {block} frames differ from blocks of 64"
        );
    }
    reference.reset();
    setup(&mut reference);
    let again = render_blocks(&mut reference, frames, 64);
    assert!(
        identical(&again, &want),
        "reset() does not reproduce the first render"
    );
}

/// A parameter change a caller makes during a render: at frame `at`, `param` to
/// `value` (through its smoothing).
#[derive(Clone, Copy, Debug)]
pub struct Move {
    pub at: usize,
    pub param: animaudio::ParamId,
    pub value: f64,
}

/// Render `frames` frames in blocks of `block`, making each of `moves` (in frame
/// order) when the render reaches its frame: the block in progress is cut there,
/// so every block size makes the change at the same frame.
pub fn render_moving(
    inst: &mut animaudio::Instance,
    frames: usize,
    block: usize,
    moves: &[Move],
) -> Vec<f32> {
    let mut out = vec![0.0f32; 2 * frames];
    let (mut done, mut next) = (0, 0);
    while done < frames {
        while next < moves.len() && moves[next].at <= done {
            inst.set_param(moves[next].param, moves[next].value)
                .unwrap();
            next += 1;
        }
        let until = moves.get(next).map_or(frames, |m| m.at.min(frames));
        let n = block.min(until - done);
        inst.process(&mut out[2 * done..2 * (done + n)]);
        done += n;
    }
    out
}

/// As [`check_block_invariance`], with parameters moving during the render: the
/// smoothing then runs while blocks of 1, 7, 64 and 512 frames are asked for, so
/// smoothing that ticked per call instead of per control period would differ.
/// Also asserts that the moves are heard (the output differs without them).
pub fn check_block_invariance_moving(
    program: &Program,
    seed: u64,
    frames: usize,
    setup: &dyn Fn(&mut animaudio::Instance),
    moves: &[Move],
) {
    let mut reference = program.instance(seed);
    setup(&mut reference);
    let want = render_moving(&mut reference, frames, 64, moves);
    assert!(want.iter().any(|&s| s != 0.0), "the render is silent");
    let mut still = program.instance(seed);
    setup(&mut still);
    let unmoved = render_moving(&mut still, frames, 64, &[]);
    assert!(!identical(&want, &unmoved), "the moves change nothing");
    for block in [1, 7, 64, 512] {
        let mut inst = program.instance(seed);
        setup(&mut inst);
        let got = render_moving(&mut inst, frames, block, moves);
        assert!(
            identical(&got, &want),
            "blocks of {block} frames with parameters moving differ from blocks of 64"
        );
    }
}

/// xorshift64*: a small seeded stream, so a failing case can be replayed.
pub struct Rng(pub u64);

impl Rng {
    /// The next 64 bits.
    pub fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// A whole number below `n` (0 when `n` is 0).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}
