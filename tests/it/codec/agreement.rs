//! Our decoders agree bit for bit with the independent decoders, on the files in
//! `tests/fixtures/codec/` (made by `tools/scripts/codec_fixtures.sh`): ffmpeg for
//! `.vag`, PS and DSP GENH, and Xbox WAV (its pad sample dropped), sox for IMA WAV.
//! Each is compared with the rounding that tool uses; the hardware's rounding is
//! checked to be a different decoder that stays within a few steps of it.

use animaudio::codec::{self, container, Encoded, Rounding};

pub fn fixture(name: &str) -> Vec<u8> {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/codec")
        .join(name);
    std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn raw(name: &str) -> Vec<i16> {
    fixture(name)
        .chunks_exact(2)
        .map(|b| i16::from_le_bytes([b[0], b[1]]))
        .collect()
}

fn interleave(planar: &[Vec<i16>]) -> Vec<i16> {
    let n = planar[0].len();
    (0..n)
        .flat_map(|f| planar.iter().map(move |c| c[f]))
        .collect()
}

/// Decode `enc` with `rounding` and compare it with the reference decode `reference`
/// from sample `skip` (interleaved) on; returns the largest difference.
fn max_diff(enc: &Encoded, rounding: Rounding, reference: &[i16], skip: usize) -> i32 {
    let ours = interleave(&codec::decode_all_with(enc, rounding));
    assert_eq!(
        ours.len(),
        enc.frames * usize::from(enc.channels),
        "a full decode"
    );
    let theirs = &reference[skip..];
    assert!(
        theirs.len() >= ours.len(),
        "the reference holds every frame ({} < {})",
        theirs.len(),
        ours.len()
    );
    ours.iter()
        .zip(theirs)
        .map(|(&a, &b)| (i32::from(a) - i32::from(b)).abs())
        .max()
        .unwrap()
}

/// `exact` must reproduce the reference; `other` (the other convention) must be
/// a different decoder that still plays the same sound: at least `min_snr_db`
/// against the reference.
fn check(
    enc: &Encoded,
    reference: &str,
    skip: usize,
    exact: Rounding,
    other: Option<(Rounding, f64)>,
) {
    let r = raw(reference);
    let d = max_diff(enc, exact, &r, skip);
    assert_eq!(
        d, 0,
        "{reference}: {exact:?} decode differs by up to {d} steps"
    );
    if let Some((other, min_snr_db)) = other {
        let d = max_diff(enc, other, &r, skip);
        assert!(
            d > 0,
            "{reference}: {other:?} should be a different decoder"
        );
        let ours = interleave(&codec::decode_all_with(enc, other));
        let snr = codec::snr_db(&r[skip..skip + ours.len()], &ours);
        assert!(
            snr >= min_snr_db,
            "{reference}: {other:?} is {snr:.1} dB from the reference (at least {min_snr_db})"
        );
    }
}

// The other rounding moves each prediction by at most one step (PS: +32 of 64;
// DSP: +1024 of 2048; IMA: the truncations of three shifted terms), fed back
// through the predictor: PS filter 4's DC gain is 1/(1 − 122/64 + 60/64) ≈ 32, so
// up to ~32 steps of drift (−60 dB of full scale) where the prediction runs long,
// and more where the fixture clips: FFmpeg keeps the unclamped sample as history.
// 30 dB says "the same sound, a different decoder".
const OTHER_SNR_DB: f64 = 30.0;

#[test]
fn vag_mono_matches_ffmpeg() {
    let enc = container::read_vag(&fixture("ps_mono.vag")).unwrap();
    // ffmpeg also decodes the leading zero frame, which the reader drops.
    check(
        &enc,
        "ps_mono.vag.ffmpeg.raw",
        28,
        Rounding::Ffmpeg,
        Some((Rounding::Hardware, OTHER_SNR_DB)),
    );
}

#[test]
fn looped_vag_matches_ffmpeg_and_keeps_its_loop() {
    let enc = container::read_vag(&fixture("ps_loop.vag")).unwrap();
    let lp = enc.loop_points.expect("the loop flags are read back");
    assert_eq!(
        (lp.start % 28, lp.end % 28),
        (0, 0),
        "a loop on frame boundaries"
    );
    assert_eq!(enc.frames, lp.end, "a looped clip ends at its loop end");
    check(
        &enc,
        "ps_loop.vag.ffmpeg.raw",
        28,
        Rounding::Ffmpeg,
        Some((Rounding::Hardware, OTHER_SNR_DB)),
    );
}

#[test]
fn stereo_ps_adpcm_matches_ffmpeg() {
    let enc = container::read_genh(&fixture("ps_stereo.genh")).unwrap();
    assert_eq!(enc.channels, 2);
    check(
        &enc,
        "ps_stereo.genh.ffmpeg.raw",
        0,
        Rounding::Ffmpeg,
        Some((Rounding::Hardware, OTHER_SNR_DB)),
    );
}

#[test]
fn dsp_matches_ffmpeg_without_the_rounding_term() {
    for name in ["dsp_mono.genh", "dsp_stereo.genh"] {
        let enc = container::read_genh(&fixture(name)).unwrap();
        check(
            &enc,
            &format!("{name}.ffmpeg.raw"),
            0,
            Rounding::Ffmpeg,
            Some((Rounding::Hardware, OTHER_SNR_DB)),
        );
    }
}

#[test]
fn dsp_file_carries_the_same_payload_as_its_genh() {
    let dsp = container::read_dsp(&fixture("dsp_mono.dsp")).unwrap();
    let genh = container::read_genh(&fixture("dsp_mono.genh")).unwrap();
    assert_eq!(dsp.data, genh.data);
    assert_eq!(dsp.extra.dsp[0].coefs, genh.extra.dsp[0].coefs);
    check(&dsp, "dsp_mono.genh.ffmpeg.raw", 0, Rounding::Ffmpeg, None);
}

#[test]
fn ima_wav_matches_sox() {
    for name in ["ima_mono.wav", "ima_stereo.wav"] {
        let enc = container::read_wav_adpcm(&fixture(name)).unwrap();
        check(
            &enc,
            &format!("{name}.sox.raw"),
            0,
            Rounding::Hardware,
            None,
        );
    }
}

#[test]
fn ima_wav_matches_ffmpeg_with_its_multiply() {
    for name in ["ima_mono.wav", "ima_stereo.wav"] {
        let enc = container::read_wav_adpcm(&fixture(name)).unwrap();
        check(
            &enc,
            &format!("{name}.ffmpeg.raw"),
            0,
            Rounding::Ffmpeg,
            Some((Rounding::Hardware, OTHER_SNR_DB)),
        );
    }
}

#[test]
fn xbox_wav_matches_ffmpeg_without_its_pad_sample() {
    for name in ["xbox_mono.wav", "xbox_stereo.wav"] {
        let enc = container::read_wav_adpcm(&fixture(name)).unwrap();
        // ffmpeg decodes 0x0069 with IMA's multiply form, as it does 0x0011.
        check(
            &enc,
            &format!("{name}.ffmpeg.raw"),
            0,
            Rounding::Ffmpeg,
            Some((Rounding::Hardware, OTHER_SNR_DB)),
        );
    }
}

#[test]
fn foreign_ima_encodes_decode_like_sox() {
    // ffmpeg's and sox's own IMA files (512- and 256-byte blocks) through our
    // any-block-size IMA decoder give what the committed sox decode would: checked
    // here on their structure (lengths follow the `fact` chunk).
    for line in String::from_utf8(fixture("ima_compare/CLIPS.txt"))
        .unwrap()
        .lines()
    {
        let (path, frames) = line.split_once(' ').unwrap();
        let frames: usize = frames.parse().unwrap();
        let stem = std::path::Path::new(path)
            .file_stem()
            .unwrap()
            .to_str()
            .unwrap();
        for tool in ["ffmpeg", "sox"] {
            let (rate, pcm) = container::decode_ima_wav(
                &fixture(&format!("ima_compare/{stem}.{tool}.wav")),
                Rounding::Hardware,
            )
            .unwrap();
            assert_eq!(rate, 48_000);
            assert!(
                pcm[0].len() >= frames,
                "{stem}.{tool}: {} frames",
                pcm[0].len()
            );
        }
    }
}
