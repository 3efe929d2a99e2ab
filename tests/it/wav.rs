//! WAV loading: every supported encoding decodes to the exact expected f32 values,
//! every bad input comes back as its error variant naming the file, and no input
//! panics. Test files are written by hand (so that broken ones can be made) and,
//! for a cross-check against an independent writer, by hound.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use animaudio::clip::{load_wav, read_wav, Clip, LoopPoints, WavError};

// ---------------------------------------------------------------------------
// Hand-written RIFF files

/// One RIFF chunk: id, little-endian size, payload, pad byte if the size is odd.
fn chunk(id: &[u8; 4], body: &[u8]) -> Vec<u8> {
    let mut out = id.to_vec();
    out.extend_from_slice(&(body.len() as u32).to_le_bytes());
    out.extend_from_slice(body);
    if body.len() % 2 == 1 {
        out.push(0);
    }
    out
}

/// `RIFF <size> WAVE` followed by the chunks.
fn riff(chunks: &[Vec<u8>]) -> Vec<u8> {
    let body: Vec<u8> = chunks.concat();
    let mut out = b"RIFF".to_vec();
    out.extend_from_slice(&(body.len() as u32 + 4).to_le_bytes());
    out.extend_from_slice(b"WAVE");
    out.extend_from_slice(&body);
    out
}

const PCM: u16 = 1;
const FLOAT: u16 = 3;

/// A 16-byte `WAVEFORMATEX` body with consistent block align and byte rate.
fn fmt(tag: u16, channels: u16, rate: u32, bits: u16) -> Vec<u8> {
    let align = channels * bits / 8;
    fmt_raw(tag, channels, rate, align, bits)
}

/// A 16-byte `fmt ` body with every field given.
fn fmt_raw(tag: u16, channels: u16, rate: u32, align: u16, bits: u16) -> Vec<u8> {
    let mut b = Vec::new();
    b.extend_from_slice(&tag.to_le_bytes());
    b.extend_from_slice(&channels.to_le_bytes());
    b.extend_from_slice(&rate.to_le_bytes());
    b.extend_from_slice(&(rate * u32::from(align)).to_le_bytes());
    b.extend_from_slice(&align.to_le_bytes());
    b.extend_from_slice(&bits.to_le_bytes());
    b
}

/// A 40-byte `WAVEFORMATEXTENSIBLE` body whose sub-format GUID is derived from `sub_tag`.
fn fmt_extensible(sub_tag: u16, channels: u16, rate: u32, bits: u16, valid: u16) -> Vec<u8> {
    let mut b = fmt(0xFFFE, channels, rate, bits);
    b.extend_from_slice(&22u16.to_le_bytes()); // cbSize
    b.extend_from_slice(&valid.to_le_bytes());
    b.extend_from_slice(&3u32.to_le_bytes()); // front left | front right
    b.extend_from_slice(&sub_tag.to_le_bytes());
    b.extend_from_slice(&[
        0x00, 0x00, 0x00, 0x00, 0x10, 0x00, 0x80, 0x00, 0x00, 0xAA, 0x00, 0x38, 0x9B, 0x71,
    ]);
    b
}

/// A `smpl` body with one forward loop over frames `start..=end_inclusive`.
fn smpl(start: u32, end_inclusive: u32) -> Vec<u8> {
    let mut b = Vec::new();
    // manufacturer, product, sample period (ns), unity note, pitch fraction,
    // SMPTE format, SMPTE offset, loop count, sampler data size.
    for v in [0u32, 0, 20_833, 60, 0, 0, 0, 1, 0] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    // identifier, type (0 = forward), start, end, fraction, play count (0 = forever).
    for v in [0u32, 0, start, end_inclusive, 0, 0] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b
}

/// A sample value in a given encoding, with the f32 the loader must produce.
#[derive(Clone, Copy)]
enum Sample {
    U8(u8),
    I16(i16),
    I24(i32),
    I32(i32),
    F32(f32),
    F64(f64),
}

impl Sample {
    fn bytes(self) -> Vec<u8> {
        match self {
            Sample::U8(v) => vec![v],
            Sample::I16(v) => v.to_le_bytes().to_vec(),
            Sample::I24(v) => v.to_le_bytes()[..3].to_vec(),
            Sample::I32(v) => v.to_le_bytes().to_vec(),
            Sample::F32(v) => v.to_le_bytes().to_vec(),
            Sample::F64(v) => v.to_le_bytes().to_vec(),
        }
    }

    /// Integers scaled by 1 / 2^(bits − 1), 8-bit offset by 128.
    fn expected(self) -> f32 {
        match self {
            Sample::U8(v) => (f64::from(v) - 128.0) as f32 / 128.0,
            Sample::I16(v) => (f64::from(v) / 32_768.0) as f32,
            Sample::I24(v) => (f64::from(v) / 8_388_608.0) as f32,
            Sample::I32(v) => (f64::from(v) / 2_147_483_648.0) as f32,
            Sample::F32(v) => v,
            Sample::F64(v) => v as f32,
        }
    }
}

/// Interleave planar samples into a data chunk body.
fn interleave(channels: &[Vec<Sample>]) -> Vec<u8> {
    let frames = channels[0].len();
    (0..frames)
        .flat_map(|i| channels.iter().flat_map(move |c| c[i].bytes()))
        .collect()
}

/// Per encoding: tag, bits, and a ramp of awkward values (full scale both ways,
/// ±1 LSB, zero).
fn test_signals() -> Vec<(&'static str, u16, u16, Vec<Sample>)> {
    vec![
        (
            "u8",
            PCM,
            8,
            [0u8, 1, 64, 127, 128, 129, 192, 255]
                .map(Sample::U8)
                .to_vec(),
        ),
        (
            "i16",
            PCM,
            16,
            [i16::MIN, -12_345, -1, 0, 1, 16_384, 30_001, i16::MAX]
                .map(Sample::I16)
                .to_vec(),
        ),
        (
            "i24",
            PCM,
            24,
            [
                -8_388_608, -1_234_567, -1, 0, 1, 4_194_304, 7_654_321, 8_388_607,
            ]
            .map(Sample::I24)
            .to_vec(),
        ),
        (
            "i32",
            PCM,
            32,
            [
                i32::MIN,
                -123_456_789,
                -1,
                0,
                1,
                1 << 30,
                987_654_321,
                i32::MAX,
            ]
            .map(Sample::I32)
            .to_vec(),
        ),
        (
            "f32",
            FLOAT,
            32,
            [-1.0f32, -0.5, -1e-7, 0.0, 0.123_456_79, 0.25, 0.999, 1.0]
                .map(Sample::F32)
                .to_vec(),
        ),
        (
            "f64",
            FLOAT,
            64,
            [-1.0f64, -0.3, -1e-12, 0.0, 0.1, 0.25, 0.7, 1.0]
                .map(Sample::F64)
                .to_vec(),
        ),
    ]
}

fn expected(channels: &[Vec<Sample>]) -> Vec<Vec<f32>> {
    channels
        .iter()
        .map(|c| c.iter().map(|s| s.expected()).collect())
        .collect()
}

fn p(name: &str) -> PathBuf {
    PathBuf::from(format!("samples/{name}.wav"))
}

/// A unique temp file that is removed when dropped.
struct TempWav(PathBuf);

impl TempWav {
    fn new(label: &str, bytes: &[u8]) -> Self {
        static NEXT: AtomicUsize = AtomicUsize::new(0);
        let n = NEXT.fetch_add(1, Ordering::Relaxed);
        let path = std::env::temp_dir().join(format!(
            "animaudio-wav-test-{}-{n}-{label}.wav",
            std::process::id()
        ));
        std::fs::write(&path, bytes).expect("write temp wav");
        TempWav(path)
    }
}

impl Drop for TempWav {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

// ---------------------------------------------------------------------------
// Formats that load

#[test]
fn every_encoding_round_trips_exactly_mono_and_stereo_at_two_rates() {
    for (label, tag, bits, ramp) in test_signals() {
        let reversed: Vec<Sample> = ramp.iter().rev().copied().collect();
        for channels in [vec![ramp.clone()], vec![ramp.clone(), reversed]] {
            for rate in [22_050u32, 96_000] {
                let n_ch = channels.len() as u16;
                let bytes = riff(&[
                    chunk(b"fmt ", &fmt(tag, n_ch, rate, bits)),
                    chunk(b"data", &interleave(&channels)),
                ]);
                let what = format!("{label} {n_ch} ch {rate} Hz");
                let clip = read_wav(&bytes, &p("tone")).unwrap_or_else(|e| panic!("{what}: {e}"));
                assert_eq!(clip.channels, expected(&channels), "{what}");
                assert_eq!(clip.sample_rate, f64::from(rate), "{what}");
                assert_eq!(clip.name, "tone");
                assert_eq!(clip.loop_points, None);
            }
        }
    }
}

#[test]
fn integer_scaling_hits_the_documented_values() {
    let cases: [(Sample, f32); 6] = [
        (Sample::U8(0), -1.0),
        (Sample::U8(128), 0.0),
        (Sample::I16(-32_768), -1.0),
        (Sample::I16(16_384), 0.5),
        (Sample::I24(-8_388_608), -1.0),
        (Sample::I32(i32::MIN), -1.0),
    ];
    for (s, want) in cases {
        assert_eq!(s.expected(), want);
    }
}

#[test]
fn extensible_24_bit_stereo_and_float_load() {
    let left: Vec<Sample> = [-8_388_608, -5, 0, 5, 8_388_607].map(Sample::I24).to_vec();
    let right: Vec<Sample> = [1, 2, 3, -4, -5].map(Sample::I24).to_vec();
    let ch = vec![left, right];
    let bytes = riff(&[
        chunk(b"fmt ", &fmt_extensible(PCM, 2, 48_000, 24, 24)),
        chunk(b"data", &interleave(&ch)),
    ]);
    let clip = read_wav(&bytes, &p("ext24")).unwrap();
    assert_eq!(clip.channels, expected(&ch));
    assert_eq!(clip.sample_rate, 48_000.0);

    // 20 valid bits in a 24-bit container: low bits zero, same scaling.
    let ch20 = vec![[-8_388_608, 16, 8_388_592].map(Sample::I24).to_vec()];
    let bytes = riff(&[
        chunk(b"fmt ", &fmt_extensible(PCM, 1, 48_000, 24, 20)),
        chunk(b"data", &interleave(&ch20)),
    ]);
    assert_eq!(
        read_wav(&bytes, &p("ext20")).unwrap().channels,
        expected(&ch20)
    );

    let f: Vec<Sample> = [-1.0f32, 0.5, 0.0].map(Sample::F32).to_vec();
    let ch = vec![f.clone(), f];
    let bytes = riff(&[
        chunk(b"fmt ", &fmt_extensible(FLOAT, 2, 44_100, 32, 32)),
        chunk(b"data", &interleave(&ch)),
    ]);
    let clip = read_wav(&bytes, &p("extf")).unwrap();
    assert_eq!(clip.channels, expected(&ch));
}

#[test]
fn extra_chunks_odd_sizes_and_trailing_chunks_are_skipped() {
    let ch = vec![[1i16, -2, 3].map(Sample::I16).to_vec()];
    let bytes = riff(&[
        chunk(b"LIST", b"INFOISFT\x05\x00\x00\x00test\x00"), // odd size: pad byte follows
        chunk(b"fmt ", &fmt(PCM, 1, 44_100, 16)),
        chunk(b"fact", &3u32.to_le_bytes()),
        chunk(b"junk", b"abc"),
        chunk(b"data", &interleave(&ch)),
        chunk(b"cue ", &0u32.to_le_bytes()),
    ]);
    assert_eq!(bytes.len() % 2, 0);
    let clip = read_wav(&bytes, &p("chunky")).unwrap();
    assert_eq!(clip.channels, expected(&ch));

    // A RIFF size left at 0 by a streaming writer still loads.
    let mut streamed = bytes.clone();
    streamed[4..8].copy_from_slice(&0u32.to_le_bytes());
    assert_eq!(
        read_wav(&streamed, &p("streamed")).unwrap().channels,
        expected(&ch)
    );

    // Junk after the RIFF form that does not parse as a chunk is ignored.
    let mut trailing = bytes;
    trailing.extend_from_slice(b"JUNK\xff\xff\xff\x7fxx");
    assert_eq!(
        read_wav(&trailing, &p("trailing")).unwrap().channels,
        expected(&ch)
    );
}

#[test]
fn smpl_chunk_gives_the_loop_points() {
    let ramp: Vec<Sample> = (0..100).map(|i| Sample::I16(i * 100)).collect();
    let data = chunk(b"data", &interleave(&[ramp.clone(), ramp]));
    // smpl after data, as most samplers write it.
    let bytes = riff(&[
        chunk(b"fmt ", &fmt(PCM, 2, 44_100, 16)),
        data.clone(),
        chunk(b"smpl", &smpl(10, 89)),
    ]);
    let clip = read_wav(&bytes, &p("looped")).unwrap();
    assert_eq!(clip.loop_points, Some(LoopPoints { start: 10, end: 90 }));
    // A loop that ends on the last frame.
    let bytes = riff(&[
        chunk(b"smpl", &smpl(0, 99)),
        chunk(b"fmt ", &fmt(PCM, 2, 44_100, 16)),
        data.clone(),
    ]);
    let clip = read_wav(&bytes, &p("looped")).unwrap();
    assert_eq!(clip.loop_points, Some(LoopPoints { start: 0, end: 100 }));
    // A smpl chunk with no loops (just a unity note) means no loop.
    let mut no_loops = smpl(0, 0);
    no_loops.truncate(36);
    no_loops[28..32].copy_from_slice(&0u32.to_le_bytes());
    let bytes = riff(&[
        chunk(b"fmt ", &fmt(PCM, 2, 44_100, 16)),
        data,
        chunk(b"smpl", &no_loops),
    ]);
    assert_eq!(read_wav(&bytes, &p("unlooped")).unwrap().loop_points, None);
}

#[test]
fn load_wav_reads_files_and_names_clips_after_the_stem() {
    let ch = vec![[0i16, 100, -100].map(Sample::I16).to_vec()];
    let bytes = riff(&[
        chunk(b"fmt ", &fmt(PCM, 1, 22_050, 16)),
        chunk(b"data", &interleave(&ch)),
    ]);
    let file = TempWav::new("on_3000", &bytes);
    let clip = load_wav(&file.0).unwrap();
    let stem = file.0.file_stem().unwrap().to_string_lossy().into_owned();
    assert!(stem.ends_with("on_3000"));
    assert_eq!(clip.name, stem);
    assert_eq!(clip.channels, expected(&ch));
}

/// Files written by hound, an independent implementation, decode to what hound reads back.
#[test]
fn files_written_by_hound_match_hounds_own_reading() {
    for (bits, format) in [
        (8, hound::SampleFormat::Int),
        (16, hound::SampleFormat::Int),
        (24, hound::SampleFormat::Int),
        (32, hound::SampleFormat::Int),
        (32, hound::SampleFormat::Float),
    ] {
        for channels in [1u16, 2] {
            let spec = hound::WavSpec {
                channels,
                sample_rate: 96_000,
                bits_per_sample: bits,
                sample_format: format,
            };
            let file = TempWav::new(&format!("hound{bits}"), &[]);
            {
                let mut w = hound::WavWriter::create(&file.0, spec).unwrap();
                for i in 0..200i64 {
                    let x = ((i * 7919) % 201 - 100) as f64 / 100.0; // −1..=1, scrambled
                    match format {
                        hound::SampleFormat::Float => w.write_sample(x as f32).unwrap(),
                        hound::SampleFormat::Int => {
                            let full = (1i64 << (bits - 1)) as f64;
                            let v = (x * full).clamp(-full, full - 1.0) as i32;
                            w.write_sample(v).unwrap()
                        }
                    }
                }
                w.finalize().unwrap();
            }
            let clip = load_wav(&file.0).unwrap();
            let mut r = hound::WavReader::open(&file.0).unwrap();
            let interleaved: Vec<f32> = match format {
                hound::SampleFormat::Float => r.samples::<f32>().map(Result::unwrap).collect(),
                hound::SampleFormat::Int => {
                    let full = (1i64 << (bits - 1)) as f64;
                    // hound reads 8-bit as signed (already offset by 128).
                    r.samples::<i32>()
                        .map(|s| (f64::from(s.unwrap()) / full) as f32)
                        .collect()
                }
            };
            let n = usize::from(channels);
            for (c, got) in clip.channels.iter().enumerate() {
                let want: Vec<f32> = interleaved.iter().skip(c).step_by(n).copied().collect();
                assert_eq!(
                    got, &want,
                    "{bits}-bit {format:?} {channels} ch, channel {c}"
                );
            }
            assert_eq!(clip.frames(), 200 / n);
        }
    }
}

// ---------------------------------------------------------------------------
// Inputs that do not load

/// A small valid file to break.
fn valid_file() -> Vec<u8> {
    let ramp: Vec<Sample> = (0..50).map(|i| Sample::I16(i * 300 - 7000)).collect();
    riff(&[
        chunk(b"LIST", b"INFOIART\x03\x00\x00\x00me\x00"),
        chunk(b"fmt ", &fmt(PCM, 2, 48_000, 16)),
        chunk(b"fact", &50u32.to_le_bytes()),
        chunk(b"data", &interleave(&[ramp.clone(), ramp])),
        chunk(b"smpl", &smpl(5, 44)),
    ])
}

/// Assert the error's message starts with the file it is about.
fn names_file(e: &WavError, path: &Path) {
    let msg = e.to_string();
    assert!(
        msg.starts_with(&path.display().to_string()),
        "message does not start with the file: {msg}"
    );
}

fn wav_with_fmt(fmt_body: Vec<u8>, data: Vec<u8>) -> Vec<u8> {
    riff(&[chunk(b"fmt ", &fmt_body), chunk(b"data", &data)])
}

/// Decode `bytes` as `samples/<name>.wav`, expecting an error that names the file.
fn err(name: &str, bytes: &[u8]) -> WavError {
    let path = p(name);
    let e = read_wav(bytes, &path).expect_err(name);
    names_file(&e, &path);
    e
}

#[test]
fn missing_file_is_not_found() {
    let path = std::env::temp_dir().join("animaudio-wav-test-does-not-exist.wav");
    let e = load_wav(&path).unwrap_err();
    assert!(matches!(e, WavError::NotFound { .. }), "{e:?}");
    names_file(&e, &path);
}

#[test]
fn a_directory_is_not_a_regular_file() {
    // Refused before it is opened (as devices and FIFOs are: see hostile.rs).
    let dir = std::env::temp_dir();
    let e = load_wav(&dir).unwrap_err();
    assert!(matches!(e, WavError::NotAFile { .. }), "{e:?}");
    names_file(&e, &dir);
}

#[test]
fn empty_file_and_garbage_are_not_wav() {
    let file = TempWav::new("empty", &[]);
    let e = load_wav(&file.0).unwrap_err();
    assert!(matches!(e, WavError::NotWav { .. }), "{e:?}");
    names_file(&e, &file.0);

    let garbage: Vec<u8> = (0..1000u32).map(|i| (i * 37 % 251) as u8).collect();
    assert!(matches!(err("garbage", &garbage), WavError::NotWav { .. }));
    assert!(matches!(
        err("text", b"hello, world"),
        WavError::NotWav { .. }
    ));
    let mut not_wave = valid_file();
    not_wave[8..12].copy_from_slice(b"AVI ");
    assert!(matches!(err("avi", &not_wave), WavError::NotWav { .. }));
}

#[test]
fn truncated_header_is_malformed() {
    for n in [1, 4, 7, 11] {
        let e = err("short", &valid_file()[..n]);
        assert!(matches!(e, WavError::Malformed { .. }), "{n}: {e:?}");
    }
    // RIFF header complete, fmt chunk cut short.
    let file = valid_file();
    let fmt_at = 12 + 8 + 15 + 1; // after the (odd-sized, padded) LIST chunk
    assert_eq!(&file[fmt_at..fmt_at + 4], b"fmt ");
    let e = err("short", &file[..fmt_at + 8 + 10]);
    assert!(matches!(e, WavError::Malformed { .. }), "{e:?}");
    // A fmt chunk shorter than 16 bytes.
    let e = err("tiny-fmt", &wav_with_fmt(vec![1, 0, 1, 0], vec![0, 0]));
    assert!(matches!(e, WavError::Malformed { .. }), "{e:?}");
    // No fmt chunk at all, no data chunk at all.
    let e = err("no-fmt", &riff(&[chunk(b"data", &[0, 0])]));
    assert!(e.to_string().contains("no fmt chunk"), "{e}");
    let e = err("no-data", &riff(&[chunk(b"fmt ", &fmt(PCM, 1, 8000, 16))]));
    assert!(e.to_string().contains("no data chunk"), "{e}");
}

#[test]
fn truncated_data_chunk_is_malformed_with_sizes() {
    let mut bytes = riff(&[
        chunk(b"fmt ", &fmt(PCM, 2, 48_000, 16)),
        chunk(b"data", &vec![0u8; 9600]),
    ]);
    bytes.truncate(bytes.len() - 8400);
    let e = err("cut", &bytes);
    assert!(matches!(e, WavError::Malformed { .. }), "{e:?}");
    assert_eq!(
        e.to_string(),
        "samples/cut.wav: truncated data chunk (expected 9600 bytes, found 1200)"
    );
}

#[test]
fn chunk_size_past_eof_is_malformed() {
    let mut bytes = valid_file();
    // The LIST chunk claims 4 GB.
    bytes[16..20].copy_from_slice(&u32::MAX.to_le_bytes());
    let e = err("huge-list", &bytes);
    assert!(matches!(e, WavError::Malformed { .. }), "{e:?}");
    assert!(e.to_string().contains("'LIST'"), "{e}");
}

#[test]
fn zero_length_data_is_empty() {
    let e = err("silent", &wav_with_fmt(fmt(PCM, 1, 44_100, 16), vec![]));
    assert!(matches!(e, WavError::Empty { .. }), "{e:?}");
}

#[test]
fn unsupported_encodings_and_layouts() {
    // IMA ADPCM: 4 bits, 256-byte blocks, 2 extra bytes (samples per block).
    let mut ima = fmt_raw(0x0011, 1, 22_050, 256, 4);
    ima.extend_from_slice(&[2, 0, 0xF9, 0x01]);
    let e = err("ima", &wav_with_fmt(ima, vec![0; 256]));
    assert!(matches!(e, WavError::Unsupported { .. }), "{e:?}");
    assert!(
        e.to_string().contains("format tag 0x0011 (IMA ADPCM)"),
        "{e}"
    );

    let e = err(
        "octo",
        &wav_with_fmt(fmt(PCM, 8, 48_000, 16), vec![0; 16 * 10]),
    );
    assert!(matches!(e, WavError::Unsupported { .. }), "{e:?}");
    assert!(e.to_string().contains("8 channels"), "{e}");

    let e = err(
        "twelve",
        &wav_with_fmt(fmt_raw(PCM, 1, 8000, 2, 12), vec![0; 20]),
    );
    assert!(matches!(e, WavError::Unsupported { .. }), "{e:?}");
    assert!(e.to_string().contains("12-bit"), "{e}");

    let e = err("f16", &wav_with_fmt(fmt(FLOAT, 1, 8000, 16), vec![0; 20]));
    assert!(matches!(e, WavError::Unsupported { .. }), "{e:?}");

    // Extensible with a sub-format that is not PCM or float (here: A-law).
    let e = err(
        "alaw",
        &wav_with_fmt(fmt_extensible(6, 1, 8000, 8, 8), vec![0; 8]),
    );
    assert!(matches!(e, WavError::Unsupported { .. }), "{e:?}");
    // Extensible with a GUID that is not derived from a format tag at all.
    let mut odd = fmt_extensible(PCM, 1, 8000, 16, 16);
    odd[39] ^= 0xFF;
    let e = err("guid", &wav_with_fmt(odd, vec![0; 8]));
    assert!(matches!(e, WavError::Unsupported { .. }), "{e:?}");

    let mut rifx = valid_file();
    rifx[3] = b'X';
    assert!(matches!(err("rifx", &rifx), WavError::Unsupported { .. }));
}

#[test]
fn inconsistent_headers_are_malformed() {
    let cases: Vec<(&str, Vec<u8>, Vec<u8>)> = vec![
        ("zero-ch", fmt_raw(PCM, 0, 8000, 2, 16), vec![0; 8]),
        ("zero-rate", fmt_raw(PCM, 1, 0, 2, 16), vec![0; 8]),
        ("zero-bits", fmt_raw(PCM, 1, 8000, 2, 0), vec![0; 8]),
        ("align", fmt_raw(PCM, 2, 8000, 2, 16), vec![0; 8]),
        ("partial-frame", fmt(PCM, 2, 8000, 16), vec![0; 10]),
        (
            "valid-bits",
            fmt_extensible(PCM, 1, 8000, 16, 20),
            vec![0; 8],
        ),
        ("short-ext", fmt(0xFFFE, 1, 8000, 16), vec![0; 8]),
        (
            "nan",
            fmt(FLOAT, 1, 8000, 32),
            [0.0f32, f32::NAN]
                .iter()
                .flat_map(|v| v.to_le_bytes())
                .collect(),
        ),
    ];
    for (name, f, data) in cases {
        let e = err(name, &wav_with_fmt(f, data));
        assert!(matches!(e, WavError::Malformed { .. }), "{name}: {e:?}");
    }
}

#[test]
fn bad_smpl_loops_are_malformed() {
    let data = interleave(&[vec![Sample::I16(0); 100]]);
    for (name, body) in [
        ("backwards", smpl(50, 40)),
        ("past-end", smpl(10, 100)),
        ("way-past-end", smpl(10, u32::MAX)),
        ("truncated", smpl(10, 20)[..40].to_vec()),
        ("short", vec![0; 20]),
    ] {
        let bytes = riff(&[
            chunk(b"fmt ", &fmt(PCM, 1, 8000, 16)),
            chunk(b"data", &data),
            chunk(b"smpl", &body),
        ]);
        let e = err(name, &bytes);
        assert!(matches!(e, WavError::Malformed { .. }), "{name}: {e:?}");
        assert!(e.to_string().contains("smpl"), "{name}: {e}");
    }
    let bytes = riff(&[
        chunk(b"fmt ", &fmt(PCM, 1, 8000, 16)),
        chunk(b"data", &data),
        chunk(b"smpl", &smpl(50, 40)),
    ]);
    assert!(err("backwards", &bytes).to_string().contains("smpl loop"));
}

/// Whatever the bytes, the result is a clip that keeps the `Clip` invariants or an error.
fn check_no_panic(bytes: &[u8]) {
    let path = p("fuzz");
    match std::panic::catch_unwind(|| read_wav(bytes, &path)) {
        Err(_) => panic!("read_wav panicked on {} bytes: {bytes:02x?}", bytes.len()),
        Ok(Ok(clip)) => check_invariants(&clip),
        Ok(Err(e)) => names_file(&e, &path),
    }
}

fn check_invariants(clip: &Clip) {
    assert!(matches!(clip.channels.len(), 1 | 2));
    let frames = clip.frames();
    assert!(frames > 0);
    assert!(clip.channels.iter().all(|c| c.len() == frames));
    assert!(clip.sample_rate > 0.0);
    assert!(clip.channels.iter().flatten().all(|s| s.is_finite()));
    if let Some(lp) = clip.loop_points {
        assert!(lp.start < lp.end && lp.end <= frames);
    }
}

#[test]
fn no_input_panics_truncations_and_byte_flips() {
    let file = valid_file();
    check_invariants(&read_wav(&file, &p("valid")).unwrap());
    for n in 0..file.len() {
        check_no_panic(&file[..n]);
    }
    // Every byte of the headers (everything before the samples, and the smpl chunk
    // after them) with several bit patterns.
    let data_at = file.windows(4).position(|w| w == b"data").unwrap() + 8;
    let smpl_at = file.windows(4).position(|w| w == b"smpl").unwrap();
    let header_bytes = (0..data_at).chain(smpl_at..file.len());
    for i in header_bytes {
        for mask in [0x01u8, 0x02, 0x10, 0x80, 0xFF] {
            let mut bad = file.clone();
            bad[i] ^= mask;
            check_no_panic(&bad);
        }
        for value in [0x00u8, 0xFF, 0x7F] {
            let mut bad = file.clone();
            bad[i] = value;
            check_no_panic(&bad);
        }
    }
    // The extensible and float paths too.
    let ext = wav_with_fmt(fmt_extensible(FLOAT, 2, 8000, 32, 32), vec![0; 64]);
    for i in 0..ext.len() {
        for mask in [0x01u8, 0x80, 0xFF] {
            let mut bad = ext.clone();
            bad[i] ^= mask;
            check_no_panic(&bad);
        }
    }
}

/// `Clip::interleaved` is what a caller hands to a WAV writer or a sound card: frame
/// by frame, the channels in order (`L R L R …`), every sample once. Distinct
/// values per channel and frame, so a sample out of place or lost shows.
#[test]
fn a_clip_interleaves_frame_by_frame_channels_in_order() {
    for channels in 1..=3usize {
        let frames = 5usize;
        let clip = Clip {
            name: "c".to_owned(),
            sample_rate: 48_000.0,
            channels: (0..channels)
                .map(|c| (0..frames).map(|i| (10 * i + c) as f32).collect())
                .collect(),
            loop_points: None,
        };
        let want: Vec<f32> = (0..frames)
            .flat_map(|i| (0..channels).map(move |c| (10 * i + c) as f32))
            .collect();
        assert_eq!(clip.interleaved(), want, "{channels} channel(s)");
    }
}

/// A clip whose WAV carries a loop (`smpl`) but that a behaviour plays as a
/// one-shot (a burst's particle) plays once and ends: the loop is dropped, not
/// followed, so the hit does not ring on as a drone.
#[test]
fn a_looped_wav_played_as_a_one_shot_plays_once() {
    let dir = crate::util::TempDir::new("wav-one-shot-loop");
    let frames = 4800u32;
    let data: Vec<u8> = (0..frames)
        .flat_map(|i| (((i as f32 * 0.05).sin() * 12_000.0) as i16).to_le_bytes())
        .collect();
    let file = riff(&[
        chunk(b"fmt ", &fmt(PCM, 1, 48_000, 16)),
        chunk(b"data", &data),
        chunk(b"smpl", &smpl(0, frames - 1)),
    ]);
    std::fs::write(dir.path("looped.wav"), file).unwrap();
    let toml = "algorithm = \"burst\"\nbank = \".\"\n[burst]\n\
                count = { to = [1.0, 1.0] }\nduration_ms = { to = [0.0, 0.0] }\n\
                [burst.pool]\nclips = [\"looped\"]\n";
    let config = animaudio::CompileOptions {
        sample_rate: 48_000.0,
        quality: animaudio::Quality::Game,
    };
    let program = crate::util::compile(&dir, "one", toml, &config);
    let hit = program.trigger_id("hit").unwrap();
    let mut inst = program.instance(1);
    inst.trigger_at(hit, 0, 1.0).unwrap();
    let out = crate::util::render_blocks(&mut inst, 4 * 4800, 256);
    assert!(
        crate::util::rms(&out[..2 * 4800]) > 0.05,
        "the hit is heard"
    );
    // Once through (0.1 s), and silent well before a second time round would end
    // (slack for where the particle starts and for its smoothing).
    let tail = &out[2 * 2 * 4800..];
    let last = tail.iter().rposition(|&s| s != 0.0);
    assert!(
        last.is_none(),
        "sound at frame {}, two clip lengths on",
        last.unwrap_or(0) / 2 + 2 * 4800
    );
}
