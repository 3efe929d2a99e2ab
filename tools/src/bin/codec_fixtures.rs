//! Writes the inputs of the codec fixtures: small clips encoded by animaudio's
//! codecs as loose files, for `tools/scripts/codec_fixtures.sh` to decode with
//! ffmpeg and sox. Deterministic: the same files on every run.
//!
//! ```text
//! cargo run -p animaudio-tools --bin codec_fixtures -- DIR
//! ```

use animaudio::clip::LoopPoints;
use animaudio::codec::{self, container, Codec, EncodeOptions, Encoded};

/// Frames per fixture clip: 1500 at 48 kHz (31 ms) keeps each reference decode at
/// 3 KB per channel while still crossing IMA's first block and Xbox's 23 blocks.
const FRAMES: usize = 1500;

/// Two tones, a noise burst and a loud stretch that drives the predictors to full
/// scale (where the roundings differ most). `seed` varies the noise.
fn signal(frames: usize, seed: u64, tone_hz: f64) -> Vec<f32> {
    let mut state = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    (0..frames)
        .map(|i| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let noise = (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
            let t = i as f64 / 48_000.0;
            let tone = 0.35 * (std::f64::consts::TAU * tone_hz * t).sin()
                + 0.2 * (std::f64::consts::TAU * 3.1 * tone_hz * t).sin();
            let burst = if (400..700).contains(&i) {
                0.5 * noise
            } else {
                0.05 * noise
            };
            let loud = if (900..1100).contains(&i) { 2.2 } else { 1.0 };
            ((tone + burst) * loud).clamp(-1.0, 1.0) as f32
        })
        .collect()
}

fn enc(codec: Codec, ch: &[&[f32]], lp: Option<LoopPoints>) -> Encoded {
    codec::encode(codec, ch, 48_000, lp, &EncodeOptions::thorough()).expect("fixture encodes")
}

fn main() {
    let dir = std::path::PathBuf::from(std::env::args().nth(1).expect("usage: codec_fixtures DIR"));
    std::fs::create_dir_all(&dir).expect("create the fixture directory");
    let l = signal(FRAMES, 1, 440.0);
    let r = signal(FRAMES, 2, 660.0);
    // A loop of 11 periods of 480 Hz (1100 frames), off the 28-frame grid.
    let looped: Vec<f32> = (0..FRAMES)
        .map(|i| (0.6 * (std::f64::consts::TAU * 480.0 * i as f64 / 48_000.0).sin()) as f32)
        .collect();
    let lp = Some(LoopPoints {
        start: 250,
        end: 1350,
    });
    let write = |name: &str, bytes: Vec<u8>| {
        std::fs::write(dir.join(name), bytes).expect("write a fixture");
    };
    let w = |r: Result<Vec<u8>, codec::CodecError>| r.expect("fixture container");
    write(
        "ps_mono.vag",
        w(container::write_vag(&enc(Codec::PsAdpcm, &[&l], None))),
    );
    write(
        "ps_loop.vag",
        w(container::write_vag(&enc(Codec::PsAdpcm, &[&looped], lp))),
    );
    write(
        "ps_stereo.genh",
        w(container::write_genh(&enc(Codec::PsAdpcm, &[&l, &r], None))),
    );
    write(
        "ima_mono.wav",
        w(container::write_wav(&enc(Codec::Ima, &[&l], None))),
    );
    write(
        "ima_stereo.wav",
        w(container::write_wav(&enc(Codec::Ima, &[&l, &r], None))),
    );
    write(
        "xbox_mono.wav",
        w(container::write_wav(&enc(Codec::XboxAdpcm, &[&l], None))),
    );
    write(
        "xbox_stereo.wav",
        w(container::write_wav(&enc(
            Codec::XboxAdpcm,
            &[&l, &r],
            None,
        ))),
    );
    let dsp = enc(Codec::DspAdpcm, &[&l], None);
    write("dsp_mono.genh", w(container::write_genh(&dsp)));
    write("dsp_mono.dsp", w(container::write_dsp(&dsp)));
    write(
        "dsp_loop.dsp",
        w(container::write_dsp(&enc(Codec::DspAdpcm, &[&looped], lp))),
    );
    write(
        "dsp_stereo.genh",
        w(container::write_genh(&enc(
            Codec::DspAdpcm,
            &[&l, &r],
            None,
        ))),
    );
}
