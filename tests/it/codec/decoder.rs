//! The streaming `Decoder` as a caller drives it: in pieces of any size, into a
//! buffer smaller than asked for, sought back to the start, and at a loop's end
//! resuming with the history each console's hardware resumes with.

use std::f64::consts::TAU;

use animaudio::clip::LoopPoints;
use animaudio::codec::{self, Codec, Decoder, EncodeOptions, Encoded};

const RATE: u32 = 48_000;

fn tone(frames: usize, hz: f64, amp: f64) -> Vec<f32> {
    (0..frames)
        .map(|i| (amp * (TAU * hz * i as f64 / f64::from(RATE)).sin()) as f32)
        .collect()
}

fn encode(codec: Codec, channels: &[&[f32]], lp: Option<LoopPoints>) -> Encoded {
    codec::encode(codec, channels, RATE, lp, &EncodeOptions::default()).unwrap()
}

fn decoder(enc: &Encoded) -> Decoder {
    Decoder::new(
        enc.codec,
        enc.channels,
        enc.frames,
        enc.loop_points,
        &enc.extra,
    )
    .unwrap()
}

/// `n` frames from a fresh decoder, as i16, in one call.
fn decode_i16(enc: &Encoded, data: &[u8], n: usize) -> Vec<i16> {
    let mut out = vec![0i16; n * usize::from(enc.channels)];
    let got = decoder(enc).decode_i16(data, &mut out, n);
    out.truncate(got * usize::from(enc.channels));
    out
}

#[test]
fn pieces_of_any_size_decode_the_same_samples_and_the_position_follows() {
    let (l, r) = (tone(1000, 440.0, 0.5), tone(1000, 1250.0, 0.3));
    for codec in Codec::ALL {
        let enc = encode(codec, &[&l, &r], None);
        let whole = decode_i16(&enc, &enc.data, enc.frames + 50);
        assert_eq!(
            whole.len(),
            2 * enc.frames,
            "{codec}: a one-shot ends at its end"
        );
        let mut dec = decoder(&enc);
        assert_eq!(dec.frames(), enc.frames, "{codec}");
        let mut pieces = Vec::new();
        let mut buf = [0f32; 2 * 64];
        for size in [1, 7, 64, 13].into_iter().cycle() {
            let before = dec.position();
            let got = dec.decode(&enc.data, &mut buf, size);
            assert_eq!(got, size.min(enc.frames - before), "{codec} at {before}");
            assert_eq!(dec.position(), before + got, "{codec}");
            pieces.extend_from_slice(&buf[..2 * got]);
            if got < size {
                break;
            }
        }
        assert_eq!(dec.position(), enc.frames, "{codec}");
        assert_eq!(
            dec.decode(&enc.data, &mut buf, 64),
            0,
            "{codec}: nothing after the end"
        );
        // The same samples, left and right in place, as i16 / 32768.
        assert_eq!(pieces.len(), whole.len(), "{codec}");
        for (i, (&f, &s)) in pieces.iter().zip(&whole).enumerate() {
            assert_eq!(f, f32::from(s) / 32768.0, "{codec}: sample {i}");
        }
        // And they are the tones (left 440 Hz, right 1250 Hz, not swapped).
        let err = |ch: usize, x: &[f32]| {
            (0..enc.frames)
                .map(|k| (f64::from(pieces[2 * k + ch]) - f64::from(x[k])).powi(2))
                .sum::<f64>()
                / enc.frames as f64
        };
        assert!(
            err(0, &l) < 1e-3 && err(1, &r) < 1e-3,
            "{codec}: {} {}",
            err(0, &l),
            err(1, &r)
        );
    }
}

#[test]
fn a_buffer_smaller_than_asked_for_is_filled_and_no_more() {
    let (l, r) = (tone(500, 440.0, 0.5), tone(500, 880.0, 0.5));
    for codec in Codec::ALL {
        let enc = encode(codec, &[&l, &r], None);
        let full = decode_i16(&enc, &enc.data, 10);
        // Ten whole frames and one odd sample: ask for 100 frames.
        let mut out = [7.0f32; 21];
        let mut dec = decoder(&enc);
        assert_eq!(dec.decode(&enc.data, &mut out, 100), 10, "{codec}");
        assert_eq!(dec.position(), 10, "{codec}");
        assert_eq!(out[20], 7.0, "{codec}: the odd sample is left alone");
        for (i, (&f, &s)) in out[..20].iter().zip(&full).enumerate() {
            assert_eq!(f, f32::from(s) / 32768.0, "{codec}: sample {i}");
        }
        let mut out = [7i16; 21];
        let mut dec = decoder(&enc);
        assert_eq!(dec.decode_i16(&enc.data, &mut out, 100), 10, "{codec}");
        assert_eq!(&out[..20], &full[..], "{codec}");
        assert_eq!(out[20], 7, "{codec}");
    }
}

#[test]
fn seek_start_replays_from_the_first_frame() {
    let x = tone(900, 660.0, 0.6);
    for codec in Codec::ALL {
        let enc = encode(codec, &[&x], None);
        let mut dec = decoder(&enc);
        let mut first = vec![0i16; 300];
        let mut again = vec![0i16; 300];
        assert_eq!(dec.decode_i16(&enc.data, &mut first, 300), 300);
        dec.seek_start();
        assert_eq!(dec.position(), 0, "{codec}");
        assert_eq!(dec.decode_i16(&enc.data, &mut again, 300), 300);
        assert_eq!(first, again, "{codec}");
    }
}

/// DSP-ADPCM frame: 14 samples in 8 bytes (mono payloads are frames back to back).
const DSP_FRAME: (usize, usize) = (14, 8);

#[test]
fn a_dsp_stream_cut_at_a_frame_starts_from_its_header_history() {
    // A stream that starts mid-way (a streamed music file's later block) carries the
    // two samples before it in its header; the decoder must start from them.
    let x = tone(1400, 523.0, 0.7);
    let enc = encode(Codec::DspAdpcm, &[&x], None);
    let full = decode_i16(&enc, &enc.data, enc.frames);
    let k = 10 * DSP_FRAME.0;
    let cut = Encoded {
        frames: enc.frames - k,
        data: enc.data[10 * DSP_FRAME.1..].to_vec(),
        ..enc.clone()
    };
    let mut without = cut.clone();
    without.extra.dsp[0].pred_scale = u16::from(cut.data[0]);
    let mut with = without.clone();
    with.extra.dsp[0].hist = [full[k - 1], full[k - 2]];
    assert_eq!(decode_i16(&with, &with.data, with.frames), &full[k..]);
    // The history is what makes it right: from silence the cut starts elsewhere.
    assert_ne!(decode_i16(&without, &without.data, 14), &full[k..k + 14]);
}

#[test]
fn at_the_loop_end_dsp_resumes_with_the_headers_loop_history() {
    // The loop is the whole clip and the header's loop history is the clip's last
    // two samples (a seamless stream context), not the silence it starts from: the
    // second pass must be decoded as if it started from that history.
    let x = tone(1400, 523.0, 0.7);
    let lp = LoopPoints {
        start: 0,
        end: 1400,
    };
    let mut enc = encode(Codec::DspAdpcm, &[&x], Some(lp));
    let n = enc.frames;
    let once = decode_i16(&enc, &enc.data, n);
    enc.extra.dsp[0].loop_hist = [once[n - 1], once[n - 2]];
    let twice = decode_i16(&enc, &enc.data, 2 * n);
    let mut from_history = enc.clone();
    from_history.loop_points = None;
    from_history.extra.dsp[0].hist = enc.extra.dsp[0].loop_hist;
    let expected = decode_i16(&from_history, &enc.data, n);
    assert_ne!(
        expected, once,
        "the loop history changes what the clip decodes to"
    );
    assert_eq!(&twice[..n], &once[..]);
    assert_eq!(&twice[n..], &expected[..]);
}

/// PS-ADPCM frame: 28 samples in 16 bytes (mono payloads are frames back to back).
const PS_FRAME: (usize, usize) = (28, 16);

#[test]
fn a_ps_adpcm_loop_runs_on_from_the_loop_ends_history() {
    // The SPU jumps to the loop start keeping the history it has at the loop end, so
    // playing the loop twice sounds exactly like a one-shot holding its frames twice.
    let x = tone(1500, 523.0, 0.7);
    let lp = LoopPoints {
        start: 10 * PS_FRAME.0,
        end: 50 * PS_FRAME.0,
    };
    let enc = encode(Codec::PsAdpcm, &[&x], Some(lp));
    assert_eq!(enc.loop_points, Some(lp), "on the frame grid already");
    let bytes = |frame: usize| frame / PS_FRAME.0 * PS_FRAME.1;
    let mut doubled = enc.data[..bytes(lp.end)].to_vec();
    doubled.extend_from_slice(&enc.data[bytes(lp.start)..bytes(lp.end)]);
    let one_shot = Encoded {
        frames: lp.end + lp.len(),
        loop_points: None,
        data: doubled,
        ..enc.clone()
    };
    let expected = decode_i16(&one_shot, &one_shot.data, one_shot.frames);
    let looped = decode_i16(&enc, &enc.data, lp.end + lp.len());
    assert_eq!(looped, expected);
    // The history differs from the loop start's, so a decoder that restored the
    // loop start's state would be noticed.
    assert_ne!(&expected[lp.end..], &expected[lp.start..lp.end]);
}
