//! `fuzz`: seeded, in-process fuzzing of everything a user or a game can hand
//! animaudio — behaviours, patches, WAV files, scenes, platform profiles and
//! bundles — mutated from the committed ones.
//!
//! ```text
//! cargo run --release -p animaudio-tools --bin fuzz -- --cases 10000 --seed 1          (CI)
//! cargo run --release -p animaudio-tools --bin fuzz -- --cases 1000000 --seed 2        (long)
//! cargo run --release -p animaudio-tools --bin fuzz -- --only wav --cases 100000
//! cargo run --release -p animaudio-tools --bin fuzz -- --only scene --cases 100000
//! ```
//!
//! Each case mutates one committed input (TOML values: NaN, ±inf, 0, −1,
//! subnormals, 1e308, huge counts, wrong types, deleted and duplicated keys and
//! elements; text: truncation and flipped bytes; WAV bytes: truncation, flipped
//! bytes, oversized chunk lengths, odd rates and formats) and runs it through
//! `fuzz_case` (parse → validate → compile → render of 4096 frames) inside
//! `catch_unwind`. Scenes (`scenes/street.toml` and the small ones below) go
//! through parse → compile → 2048 frames of the running scene; platform profiles
//! (`platforms/*.toml`) through parse → clip targets → an export of two demo
//! behaviours → open → render; bundles (exported in-process from those two over
//! the short mirror bank, for `pc` and the big-endian `gamecube`) are mutated as
//! bytes — truncated, bit-flipped, huge counts and lengths, and both of those again
//! behind recomputed checksums, so they reach the field checks — then opened,
//! compiled and rendered. A refusal must name the file (every diagnostic for scenes
//! and profiles, the message's start for bundles). Failures:
//!
//! * a **panic** — caught; the input is saved and the run goes on;
//! * a **hang** — a watchdog gives each case 10 s;
//! * a **memory bomb** — the allocator refuses (aborts on) any single request
//!   above 1 GiB.
//!
//! Before each case its input is written to `target/fuzz/current.<kind>`, so a hang
//! or an abort leaves it behind; failures are saved under `tests/fuzz/` as
//! `<kind>-<seed>-<case>.<ext>`, where the reproducer test (`tests/it/fuzz.rs`)
//! runs every one of them. Exit status 1 when anything failed.

use std::alloc::{GlobalAlloc, Layout, System};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use animaudio::clip::{encode_wav, read_wav, SampleFormat};
use animaudio_tools::fuzz_case::{self, Outcome};
use toml::Value;

/// Largest single allocation a case may make.
const MAX_ALLOC: usize = 1 << 30;

struct Limited;

// SAFETY: forwards to the system allocator; refusing a request (null) is allowed.
unsafe impl GlobalAlloc for Limited {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if layout.size() > MAX_ALLOC {
            return std::ptr::null_mut();
        }
        // SAFETY: same layout contract as ours.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `System.alloc` with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if new_size > MAX_ALLOC {
            return std::ptr::null_mut();
        }
        // SAFETY: as `GlobalAlloc::realloc` requires of us.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOC: Limited = Limited;

/// SplitMix64: small, seeded, no dependency.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
    fn chance(&mut self, per_cent: u64) -> bool {
        self.next() % 100 < per_cent
    }
}

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Kind {
    Behaviour,
    Patch,
    Wav,
    Scene,
    Platform,
    Bundle,
}

impl Kind {
    fn name(self) -> &'static str {
        match self {
            Kind::Behaviour => "behaviour",
            Kind::Patch => "patch",
            Kind::Wav => "wav",
            Kind::Scene => "scene",
            Kind::Platform => "platform",
            Kind::Bundle => "bundle",
        }
    }
    fn ext(self) -> &'static str {
        match self {
            Kind::Wav => "wav",
            Kind::Bundle => "bundle",
            _ => "toml",
        }
    }
}

// ───────────────────────────── TOML mutation ─────────────────────────────

fn hostile_value(rng: &mut Rng, old: &Value) -> Value {
    // A number mostly stays a number (so the case gets past the parser and reaches
    // validation, compile and render); one time in four anything goes.
    let numeric = matches!(old, Value::Float(_) | Value::Integer(_)) && !rng.chance(25);
    let floats = [
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        0.0,
        -0.0,
        -1.0,
        1.0,
        5e-324,
        1e-320,
        f64::MIN_POSITIVE,
        1e-12,
        1e308,
        -1e308,
        1e30,
        1e9,
        65_536.0,
        0.5,
        2.0,
        -1e-9,
    ];
    let ints = [
        0,
        -1,
        1,
        2,
        i64::MAX,
        i64::MIN,
        1_000_000_000,
        1 << 32,
        65_535,
        1_000_000,
        999,
        1000,
        1025,
        100_000,
    ];
    match if numeric { rng.below(6) } else { rng.below(10) } {
        0..=3 => Value::Float(floats[rng.below(floats.len())]),
        4..=5 => Value::Integer(ints[rng.below(ints.len())]),
        6 => match rng.below(5) {
            0 => Value::String("junk".into()),
            1 => Value::String(String::new()),
            2 => Value::String("../../etc/passwd".into()),
            3 => Value::String("/dev/zero".into()),
            _ => Value::String("x".repeat(300)),
        },
        7 => Value::Boolean(rng.chance(50)),
        8 => match old {
            // Longer, shorter or emptied arrays.
            Value::Array(a) => {
                let mut a = a.clone();
                match rng.below(3) {
                    0 => a.push(Value::Float(99.0)),
                    1 => {
                        a.pop();
                    }
                    _ => a.clear(),
                }
                Value::Array(a)
            }
            _ => Value::Array(vec![Value::Float(-0.2), Value::Float(99.0)]),
        },
        _ => Value::Table(toml::Table::new()),
    }
}

/// Every path to a value in the document (keys and indices).
fn paths(v: &Value, at: &mut Vec<Seg>, out: &mut Vec<Vec<Seg>>) {
    out.push(at.clone());
    match v {
        Value::Table(t) => {
            for (k, x) in t {
                at.push(Seg::Key(k.clone()));
                paths(x, at, out);
                at.pop();
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                at.push(Seg::Index(i));
                paths(x, at, out);
                at.pop();
            }
        }
        _ => {}
    }
}

#[derive(Clone)]
enum Seg {
    Key(String),
    Index(usize),
}

fn get_mut<'v>(v: &'v mut Value, path: &[Seg]) -> Option<&'v mut Value> {
    let mut v = v;
    for s in path {
        v = match (s, v) {
            (Seg::Key(k), Value::Table(t)) => t.get_mut(k)?,
            (Seg::Index(i), Value::Array(a)) => a.get_mut(*i)?,
            _ => return None,
        };
    }
    Some(v)
}

fn mutate_toml(rng: &mut Rng, source: &str) -> String {
    let Ok(mut doc) = source.parse::<toml::Table>().map(Value::Table) else {
        return source.to_owned();
    };
    let n = match rng.below(10) {
        0..=6 => 1,
        7..=8 => 2,
        _ => 3,
    };
    for _ in 0..n {
        let mut all = Vec::new();
        paths(&doc, &mut Vec::new(), &mut all);
        let path = all[rng.below(all.len())].clone();
        if path.is_empty() {
            continue;
        }
        let (parent_path, last) = path.split_at(path.len() - 1);
        let Some(parent) = get_mut(&mut doc, parent_path) else {
            continue;
        };
        match (rng.below(10), parent, &last[0]) {
            // Delete the key or element.
            (0, Value::Table(t), Seg::Key(k)) => {
                t.remove(k);
            }
            (0, Value::Array(a), Seg::Index(i)) => {
                a.remove(*i);
            }
            // Duplicate an element (a layer, a clip, an rpm), many times over.
            (1, Value::Array(a), Seg::Index(i)) => {
                let x = a[*i].clone();
                let n = if rng.chance(10) { 2000 } else { 1 };
                for _ in 0..n {
                    a.push(x.clone());
                }
            }
            // Copy the value under a new or an existing key.
            (1, Value::Table(t), Seg::Key(k)) => {
                let x = t[k].clone();
                let keys: Vec<String> = t.keys().cloned().collect();
                let other = keys[rng.below(keys.len())].clone();
                t.insert(
                    if rng.chance(50) {
                        other
                    } else {
                        format!("{k}_")
                    },
                    x,
                );
            }
            (_, Value::Table(t), Seg::Key(k)) => {
                let new = hostile_value(rng, &t[k]);
                t.insert(k.clone(), new);
            }
            (_, Value::Array(a), Seg::Index(i)) => {
                a[*i] = hostile_value(rng, &a[*i]);
            }
            _ => {}
        }
    }
    let mut text = toml::to_string(&doc).unwrap_or_else(|_| source.to_owned());
    // Now and then, damage the text itself.
    if rng.chance(10) {
        let mut bytes = text.into_bytes();
        match rng.below(3) {
            0 => bytes.truncate(rng.below(bytes.len() + 1)),
            1 => {
                for _ in 0..1 + rng.below(4) {
                    let i = rng.below(bytes.len());
                    if let Some(b) = bytes.get_mut(i) {
                        *b ^= 1 << rng.below(8);
                    }
                }
            }
            _ => {
                let i = rng.below(bytes.len());
                bytes.insert(i, b'[');
            }
        }
        text = String::from_utf8_lossy(&bytes).into_owned();
    }
    text
}

// ───────────────────────────── WAV mutation ─────────────────────────────

fn mutate_wav(rng: &mut Rng, seed: &[u8]) -> Vec<u8> {
    let mut b = seed.to_vec();
    let put32 = |b: &mut Vec<u8>, at: usize, v: u32| {
        if at + 4 <= b.len() {
            b[at..at + 4].copy_from_slice(&v.to_le_bytes());
        }
    };
    let put16 = |b: &mut Vec<u8>, at: usize, v: u16| {
        if at + 2 <= b.len() {
            b[at..at + 2].copy_from_slice(&v.to_le_bytes());
        }
    };
    for _ in 0..1 + rng.below(3) {
        match rng.below(9) {
            0 => b.truncate(rng.below(b.len() + 1)),
            1 => {
                for _ in 0..1 + rng.below(8) {
                    let i = rng.below(b.len());
                    if let Some(x) = b.get_mut(i) {
                        *x ^= 1 << rng.below(8);
                    }
                }
            }
            // An oversized or odd chunk length, at a chunk header or anywhere.
            2 => {
                let at = if rng.chance(50) {
                    4
                } else {
                    16 + 24 * rng.below(2)
                };
                let v = [u32::MAX, 0, 1, 0x7FFF_FFFF, b.len() as u32 * 2][rng.below(5)];
                put32(&mut b, at, v);
            }
            3 => {
                let at = rng.below(b.len().max(4));
                put32(&mut b, at & !1, [u32::MAX, 0, 3, 1 << 31][rng.below(4)]);
            }
            // Sample rate (fmt offset 24 in a canonical header).
            4 => put32(
                &mut b,
                24,
                [0, 1, 2, 999, 1000, 768_000, 768_001, u32::MAX][rng.below(8)],
            ),
            // Channels, block align, bits.
            5 => put16(&mut b, 22, [0, 1, 2, 3, 6, u16::MAX][rng.below(6)]),
            6 => put16(&mut b, 32, [0, 1, 2, 3, 4, 6, 8, u16::MAX][rng.below(8)]),
            7 => put16(&mut b, 34, [0, 8, 12, 16, 24, 32, 64][rng.below(7)]),
            // Format tag: PCM, float, extensible, compressed.
            _ => put16(&mut b, 20, [1, 3, 0xFFFE, 2, 0x55][rng.below(5)]),
        }
    }
    b
}

// ───────────────────────────── bundle mutation ─────────────────────────────

/// CRC-32 (IEEE 802.3, reflected polynomial 0xEDB88320), bit by bit: the bundle
/// format's checksum (`src/bundle/format.rs`), recomputed here so a mutation can
/// hide behind valid checksums.
fn crc32(bytes: &[u8]) -> u32 {
    let mut c = !0u32;
    for &x in bytes {
        c ^= u32::from(x);
        for _ in 0..8 {
            c = (c >> 1) ^ (0xEDB8_8320 & (c & 1).wrapping_neg());
        }
    }
    !c
}

/// Mutate a bundle's bytes. Header layout (`src/bundle/format.rs`): byte 4 the
/// byte order, 24..32 the index length, 56..60 the index CRC, 60..64 the header
/// CRC; the index starts at 64.
fn mutate_bundle(rng: &mut Rng, seed: &[u8]) -> Vec<u8> {
    let mut b = seed.to_vec();
    let big = b[4] == 1;
    let word = |v: u32| {
        if big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        }
    };
    let len: [u8; 8] = b[24..32].try_into().expect("a header");
    let index_len = if big {
        u64::from_be_bytes(len)
    } else {
        u64::from_le_bytes(len)
    } as usize;
    let index = 64..64 + index_len;
    let mut reseal = false;
    for _ in 0..1 + rng.below(3) {
        match rng.below(8) {
            0 => b.truncate(rng.below(b.len() + 1)),
            1 => {
                for _ in 0..1 + rng.below(8) {
                    let i = rng.below(b.len());
                    if let Some(x) = b.get_mut(i) {
                        *x ^= 1 << rng.below(8);
                    }
                }
            }
            // Index bytes changed, then hidden behind valid checksums.
            2 => {
                for _ in 0..1 + rng.below(4) {
                    let i = index.start + rng.below(index_len);
                    if let Some(x) = b.get_mut(i) {
                        *x ^= 1 << rng.below(8);
                    }
                }
                reseal = true;
            }
            // A hostile count, length, rate or offset in the index (at any byte, so
            // it lands on some field), resealed.
            3 | 4 => {
                let i = index.start + rng.below(index_len.saturating_sub(4));
                let v = [
                    u32::MAX,
                    0x7FFF_FFFF,
                    0x8000_0000,
                    1 << 20,
                    65_537,
                    4097,
                    0,
                    1,
                    2,
                ][rng.below(9)];
                if i + 4 <= b.len() {
                    b[i..i + 4].copy_from_slice(&word(v));
                }
                reseal = true;
            }
            // A header field (sizes, offsets, order, version), resealed.
            5 => {
                let i = 4 + rng.below(52);
                if i < b.len() {
                    b[i] = [0, 1, 0xFF, 0x80, rng.next() as u8][rng.below(5)];
                }
                reseal = true;
            }
            // Bytes appended or the data section cut.
            6 => b.extend(std::iter::repeat_n(0u8, 1 + rng.below(64))),
            _ => {
                let at = index.end + rng.below(b.len().saturating_sub(index.end).max(1));
                b.truncate(at);
                reseal = true;
            }
        }
    }
    if reseal && b.len() >= 64 + index_len {
        let ic = crc32(&b[index.clone()]);
        b[56..60].copy_from_slice(&word(ic));
        let hc = crc32(&b[..60]);
        b[60..64].copy_from_slice(&word(hc));
    }
    b
}

/// The demo behaviours the bundles are exported from (few, short clips).
const BUNDLE_BEHAVIOURS: [&str; 2] = ["machine_gun", "rain"];

/// A bundle exported in-process for the built-in platform `name`, from
/// [`BUNDLE_BEHAVIOURS`] over the short mirror bank (and a scene over them).
fn seed_bundle(root: &Path, work: &Path, name: &str, behaviours: &[PathBuf]) -> Vec<u8> {
    let _ = root;
    let platform = animaudio::platform::Platform::builtin(name).expect("a built-in platform");
    let out = work.join(format!("seed-{name}"));
    animaudio::export::export(
        behaviours,
        &platform,
        &out,
        &animaudio::export::ExportOptions::default(),
        &|_, _, _| {},
    )
    .unwrap_or_else(|e| panic!("exporting the seed bundle for {name}: {e}"));
    std::fs::read(out.join("animaudio.bundle")).expect("the exported bundle")
}

// ───────────────────────────── scene seeds ─────────────────────────────

/// Small scenes beside `scenes/street.toml`: each feature on its own, short
/// enough that its triggers and paths act within the frames a case renders.
const SMALL_SCENES: [&str; 3] = [
    r#"
[listener]
position = [0.0, 0.0, 0.0]
[effects.distance]
[effects.pan]
[[emitter]]
name = "shot"
behaviour = "../behaviors/machine_gun.toml"
effects = ["distance", "pan"]
position = [2.0, 0.0, -3.0]
[[emitter.trigger]]
at_s = 0.0
name = "fire"
intensity = 1.0
[[emitter.trigger]]
at_s = 0.02
name = "fire"
intensity = 0.0
"#,
    r#"
[effects.doppler]
[effects.air]
[effects.occlusion]
[master]
max_voices = 2
[[emitter]]
name = "car"
behaviour = "../behaviors/car_engine.toml"
effects = ["doppler", "air", "occlusion"]
path = [[0.0, -10.0, 0.0, -1.0], [0.02, 10.0, 0.0, -1.0]]
occlusion = { gain_db = -6.0, cutoff_hz = 1000.0 }
[[emitter.bind]]
from = "speed"
param = "rpm"
range = [0.0, 30.0]
to = [800.0, 4200.0]
[[emitter]]
name = "rain"
behaviour = "../behaviors/rain.toml"
params = { intensity = 0.5 }
"#,
    r#"
[effects.reverb]
rt60_s = 0.5
[[emitter]]
name = "blast"
behaviour = "../behaviors/explosion.toml"
effects = ["reverb"]
reverb_send_db = 0.0
velocity = [1.0, 0.0, 0.0]
position = [0.0, 0.0, -5.0]
[[emitter.trigger]]
at_s = 0.0
name = "hit"
intensity = 1.0
"#,
];

// ───────────────────────────── corpus ─────────────────────────────

fn toml_files(dir: &Path) -> Vec<(PathBuf, String)> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .map(|r| {
            r.flatten()
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|x| x == "toml"))
                .filter_map(|p| std::fs::read_to_string(&p).ok().map(|s| (p, s)))
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

fn wav_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(r) = std::fs::read_dir(dir) else {
        return;
    };
    let mut entries: Vec<_> = r.flatten().map(|e| e.path()).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            wav_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "wav") {
            out.push(p);
        }
    }
}

/// A short copy of a committed WAV: its first `frames` frames, re-encoded (at
/// `rate` when given).
fn shorten(
    bytes: &[u8],
    path: &Path,
    frames: usize,
    format: SampleFormat,
    rate: Option<u32>,
) -> Option<Vec<u8>> {
    let clip = read_wav(bytes, path).ok()?;
    let n = clip.frames().min(frames);
    let mut inter = Vec::with_capacity(n * clip.channels.len());
    for i in 0..n {
        for ch in &clip.channels {
            inter.push(ch[i]);
        }
    }
    encode_wav(
        &inter,
        clip.channels.len() as u16,
        rate.unwrap_or(clip.sample_rate.round() as u32),
        format,
    )
    .ok()
}

/// The mirror of `samples/` the fuzzed behaviours draw on: every committed clip
/// cut to its first 1024 frames and labelled 48 kHz (the rate most cases compile
/// at), so a compile costs microseconds, not the seconds of resampling and
/// aligning the real banks.
fn mirror(root: &Path, work: &Path) -> Vec<Vec<u8>> {
    let mut wavs = Vec::new();
    wav_files(&root.join("samples"), &mut wavs);
    let mut seeds = Vec::new();
    for (i, p) in wavs.iter().enumerate() {
        let Ok(bytes) = std::fs::read(p) else {
            continue;
        };
        let rel = p.strip_prefix(root).unwrap_or(p);
        let format = if i % 2 == 0 {
            SampleFormat::Pcm16
        } else {
            SampleFormat::Float32
        };
        if let Some(short) = shorten(&bytes, p, 1024, SampleFormat::Pcm16, Some(48_000)) {
            let dest = work.join(rel);
            let _ = std::fs::create_dir_all(dest.parent().expect("in samples/"));
            let _ = std::fs::write(&dest, &short);
        }
        if i % 4 == 0 {
            if let Some(s) = shorten(&bytes, p, 600, format, None) {
                seeds.push(s);
            }
        }
    }
    seeds
}

// ───────────────────────────── driver ─────────────────────────────

struct Args {
    cases: u64,
    seed: u64,
    only: Option<Kind>,
}

fn args() -> Result<Args, String> {
    let mut a = Args {
        cases: 10_000,
        seed: 1,
        only: None,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or(format!("{flag} needs a value"));
        match flag.as_str() {
            "--cases" => a.cases = value()?.parse().map_err(|e| format!("--cases: {e}"))?,
            "--seed" => a.seed = value()?.parse().map_err(|e| format!("--seed: {e}"))?,
            "--only" => {
                a.only = Some(match value()?.as_str() {
                    "behaviour" | "behavior" => Kind::Behaviour,
                    "patch" => Kind::Patch,
                    "wav" => Kind::Wav,
                    "scene" => Kind::Scene,
                    "platform" => Kind::Platform,
                    "bundle" => Kind::Bundle,
                    other => {
                        return Err(format!(
                            "--only {other}: behaviour, patch, wav, scene, platform or bundle"
                        ))
                    }
                })
            }
            "-h" | "--help" => {
                return Err(
                    "usage: fuzz [--cases N] [--seed S] [--only behaviour|patch|wav|scene|platform|bundle]".into(),
                )
            }
            other => return Err(format!("unknown argument {other}")),
        }
    }
    Ok(a)
}

fn main() {
    let a = match args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let work = root.join("target/fuzz");
    let _ = std::fs::remove_dir_all(&work);
    std::fs::create_dir_all(work.join("behaviors")).expect("target/fuzz is writable");
    // The scene path anchors `../behaviors/…`, which must resolve.
    std::fs::create_dir_all(work.join("scenes")).expect("target/fuzz is writable");
    let wav_seeds = mirror(&root, &work);
    let behaviours = toml_files(&root.join("behaviors"));
    let patches = toml_files(&root.join("samples/synth"));
    // The scenes' and bundles' behaviours: the committed ones, beside the mirror.
    for (p, text) in &behaviours {
        let _ = std::fs::write(
            work.join("behaviors").join(p.file_name().expect("a file")),
            text,
        );
    }
    let mut scenes = toml_files(&root.join("scenes"));
    for (i, text) in SMALL_SCENES.iter().enumerate() {
        scenes.push((
            PathBuf::from(format!("small scene {i}")),
            (*text).to_owned(),
        ));
    }
    // An unmutated seed that does not compile would leave only the parser fuzzed.
    for (p, text) in &scenes {
        let at = work.join("scenes/seed.toml");
        if let Err(e) = animaudio::scene::Scene::parse(text, &at)
            .and_then(|s| s.compile(&animaudio::CompileOptions::default()))
        {
            eprintln!("scene seed {} does not compile:\n{e}", p.display());
            std::process::exit(2);
        }
    }
    let platforms = toml_files(&root.join("platforms"));
    let bundle_behaviours: Vec<PathBuf> = BUNDLE_BEHAVIOURS
        .iter()
        .map(|n| work.join("behaviors").join(format!("{n}.toml")))
        .collect();
    // The pc seed packs a scene too (the first small scene, over machine_gun), so
    // that mutations reach the scene table; the gamecube seed has none.
    let bundled_scene = work.join("scenes/bundled.toml");
    std::fs::write(&bundled_scene, SMALL_SCENES[0]).expect("target/fuzz is writable");
    let with_scene: Vec<PathBuf> = bundle_behaviours
        .iter()
        .cloned()
        .chain([bundled_scene])
        .collect();
    let bundles = [("pc", &with_scene), ("gamecube", &bundle_behaviours)]
        .iter()
        .map(|(name, inputs)| seed_bundle(&root, &work, name, inputs))
        .collect();
    let saved = root.join("tests/fuzz");

    // The watchdog: one case may take 10 s at most. Each kind runs on a thread of
    // its own (the machine's cores are the limit), each with its own clock.
    let kinds: Vec<Kind> = [
        Kind::Behaviour,
        Kind::Patch,
        Kind::Wav,
        Kind::Scene,
        Kind::Platform,
        Kind::Bundle,
    ]
    .into_iter()
    .filter(|k| a.only.is_none_or(|o| o == *k))
    .collect();
    let t0 = Instant::now();
    let clocks: Arc<Vec<AtomicU64>> = Arc::new(kinds.iter().map(|_| AtomicU64::new(0)).collect());
    {
        let clocks = Arc::clone(&clocks);
        let kinds = kinds.clone();
        std::thread::spawn(move || loop {
            std::thread::sleep(Duration::from_millis(500));
            for (c, kind) in clocks.iter().zip(&kinds) {
                let s = c.load(Ordering::Relaxed);
                if s != 0 && t0.elapsed().as_millis() as u64 > s + 10_000 {
                    // Which kind, so that the right one of the current.* files is saved.
                    eprintln!(
                        "HANG: a {} case ran over 10 s; its input is target/fuzz/current.{} (save it under tests/fuzz/)",
                        kind.name(),
                        kind.name()
                    );
                    std::process::exit(1);
                }
            }
        });
    }
    std::panic::set_hook(Box::new(|_| {}));
    let corpus = Arc::new(Corpus {
        behaviours,
        patches,
        wav_seeds,
        scenes,
        platforms,
        bundles,
        bundle_behaviours,
        work,
        saved,
    });
    let handles: Vec<_> = kinds
        .iter()
        .enumerate()
        .map(|(slot, &kind)| {
            let corpus = Arc::clone(&corpus);
            let clocks = Arc::clone(&clocks);
            let (cases, seed) = (a.cases, a.seed);
            std::thread::spawn(move || fuzz_kind(kind, cases, seed, &corpus, &clocks[slot], t0))
        })
        .collect();
    let failures: u64 = handles
        .into_iter()
        .map(|h| h.join().expect("a fuzz thread"))
        .sum();
    println!("total {:.1} s", t0.elapsed().as_secs_f64());
    if failures > 0 {
        eprintln!("{failures} failure(s)");
        std::process::exit(1);
    }
}

struct Corpus {
    behaviours: Vec<(PathBuf, String)>,
    patches: Vec<(PathBuf, String)>,
    wav_seeds: Vec<Vec<u8>>,
    scenes: Vec<(PathBuf, String)>,
    platforms: Vec<(PathBuf, String)>,
    bundles: Vec<Vec<u8>>,
    bundle_behaviours: Vec<PathBuf>,
    work: PathBuf,
    saved: PathBuf,
}

/// Run `cases` cases of `kind`; returns the number that failed.
fn fuzz_kind(kind: Kind, cases: u64, seed: u64, c: &Corpus, clock: &AtomicU64, t0: Instant) -> u64 {
    let k0 = Instant::now();
    let (mut refused, mut rendered, mut panicked) = (0u64, 0u64, 0u64);
    for case in 0..cases {
        let mut rng = Rng(seed ^ case.wrapping_mul(0xA24B_AED4_963E_E407) ^ ((kind as u64) << 56));
        rng.next();
        let (input, source_name): (Vec<u8>, String) = match kind {
            Kind::Behaviour => {
                let (p, s) = &c.behaviours[rng.below(c.behaviours.len())];
                (
                    mutate_toml(&mut rng, s).into_bytes(),
                    p.display().to_string(),
                )
            }
            Kind::Patch => {
                let (p, s) = &c.patches[rng.below(c.patches.len())];
                (
                    mutate_toml(&mut rng, s).into_bytes(),
                    p.display().to_string(),
                )
            }
            Kind::Wav => {
                let pick = rng.below(c.wav_seeds.len());
                (
                    mutate_wav(&mut rng, &c.wav_seeds[pick]),
                    "a committed WAV".into(),
                )
            }
            Kind::Scene => {
                let (p, s) = &c.scenes[rng.below(c.scenes.len())];
                (
                    mutate_toml(&mut rng, s).into_bytes(),
                    p.display().to_string(),
                )
            }
            Kind::Platform => {
                let (p, s) = &c.platforms[rng.below(c.platforms.len())];
                (
                    mutate_toml(&mut rng, s).into_bytes(),
                    p.display().to_string(),
                )
            }
            Kind::Bundle => {
                let pick = rng.below(c.bundles.len());
                (
                    mutate_bundle(&mut rng, &c.bundles[pick]),
                    format!("bundle {pick} (pc, gamecube)"),
                )
            }
        };
        let current = c.work.join(format!("current.{}", kind.name()));
        let _ = std::fs::write(&current, &input);
        clock.store(t0.elapsed().as_millis() as u64 + 1, Ordering::Relaxed);
        let result = catch_unwind(AssertUnwindSafe(|| run(kind, &input, c, case)));
        clock.store(0, Ordering::Relaxed);
        match result {
            Ok(Outcome::Refused) => refused += 1,
            Ok(Outcome::Rendered) => rendered += 1,
            Err(e) => {
                panicked += 1;
                let msg = e
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| e.downcast_ref::<&str>().map(|s| (*s).to_owned()))
                    .unwrap_or_default();
                let file = c
                    .saved
                    .join(format!("{}-{seed}-{case}.{}", kind.name(), kind.ext()));
                let _ = std::fs::create_dir_all(&c.saved);
                let _ = std::fs::write(&file, &input);
                eprintln!(
                    "PANIC ({msg}) on a mutation of {source_name}: saved as {}",
                    file.display()
                );
            }
        }
    }
    println!(
        "{:<9} {cases:>8} cases in {:>6.1} s: {rendered} rendered, {refused} refused, {panicked} panicked",
        kind.name(),
        k0.elapsed().as_secs_f64()
    );
    panicked
}

fn run(kind: Kind, input: &[u8], c: &Corpus, case: u64) -> Outcome {
    let work = &c.work;
    match kind {
        Kind::Behaviour => fuzz_case::behaviour(
            &String::from_utf8_lossy(input),
            &work.join("behaviors/fuzz.toml"),
            case,
        ),
        Kind::Patch => fuzz_case::patch(
            &String::from_utf8_lossy(input),
            &work.join("synth/fuzz.toml"),
        ),
        Kind::Wav => fuzz_case::wav(input, &work.join("samples"), case),
        Kind::Scene => fuzz_case::scene(
            &String::from_utf8_lossy(input),
            &work.join("scenes/fuzz.toml"),
            case,
        ),
        Kind::Platform => fuzz_case::platform(
            &String::from_utf8_lossy(input),
            &work.join("platforms/fuzz.toml"),
            &c.bundle_behaviours,
            &work.join("export"),
            case,
        ),
        Kind::Bundle => fuzz_case::bundle(input, &work.join("fuzz.bundle"), case),
    }
}
