//! `--loose` stereo clips: `.vag` and `.dsp` hold one channel each, so a stereo clip
//! becomes `<clip>.L.<ext>` and `<clip>.R.<ext>`, each a whole mono file of its own
//! side that the platform's tools (and `codec::container`) read back.

use std::path::{Path, PathBuf};

use animaudio::bundle::Bundle;
use animaudio::codec::{self, container, CodecExtra, Encoded};
use animaudio::export::{export, ExportOptions};
use animaudio::platform::Platform;

use super::fixture_behaviours;
use crate::util::{self, TempDir};

pub(super) fn files_ending(dir: &Path, end: &str, found: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            files_ending(&p, end, found);
        } else if p.to_string_lossy().ends_with(end) {
            found.push(p);
        }
    }
}

#[test]
fn a_stereo_clip_is_two_mono_files_one_per_side() {
    let dir = TempDir::new("export-loose-stereo");
    let behaviours = fixture_behaviours(&dir);
    // The crossfader's `low` layer made stereo: 200 Hz left, 600 Hz right.
    let (left, right) = (
        util::sine_loop(4800, 20, 0.3),
        util::sine_loop(4800, 60, 0.3),
    );
    let spec = hound::WavSpec {
        channels: 2,
        sample_rate: 48_000,
        bits_per_sample: 32,
        sample_format: hound::SampleFormat::Float,
    };
    let mut w = hound::WavWriter::create(dir.path("low.wav"), spec).unwrap();
    for (l, r) in left.iter().zip(&right) {
        w.write_sample(*l).unwrap();
        w.write_sample(*r).unwrap();
    }
    w.finalize().unwrap();
    for (platform, ext) in [("ps2", "vag"), ("gamecube", "dsp")] {
        let p = Platform::builtin(platform).unwrap();
        let out = dir.path(platform);
        let opts = ExportOptions {
            loose: true,
            ..ExportOptions::default()
        };
        export(&behaviours, &p, &out, &opts, &|_, _, _| {}).unwrap_or_else(|e| panic!("{e}"));
        let mut lefts = Vec::new();
        files_ending(&out.join("loose"), &format!(".L.{ext}"), &mut lefts);
        assert_eq!(lefts.len(), 1, "{platform}: {lefts:?}");
        let l_path = &lefts[0];
        let r_path = PathBuf::from(l_path.to_string_lossy().replace(".L.", ".R."));
        let read = |path: &Path| {
            let bytes = std::fs::read(path).unwrap();
            match ext {
                "vag" => container::read_vag(&bytes),
                _ => container::read_dsp(&bytes),
            }
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        };
        let (l, r) = (read(l_path), read(&r_path));
        // The stereo clip as the bundle holds it, decoded: each loose file is its side.
        let bundle = Bundle::open(out.join("animaudio.bundle")).unwrap();
        let clip = bundle.clips().iter().find(|c| c.channels == 2).unwrap();
        let stereo = Encoded {
            codec: clip.codec,
            channels: 2,
            rate: clip.rate,
            frames: clip.frames,
            loop_points: clip.loop_points,
            data: bundle.payload(clip).to_vec(),
            extra: CodecExtra::from_bytes(clip.codec, 2, &clip.extra).unwrap(),
        };
        let sides = codec::decode_all_i16(&stereo);
        assert_eq!(
            codec::decode_all_i16(&l),
            [sides[0].clone()],
            "{platform}: L"
        );
        assert_eq!(
            codec::decode_all_i16(&r),
            [sides[1].clone()],
            "{platform}: R"
        );
        let rate = f64::from(p.rate);
        for (side, enc, hz) in [("L", &l, 200.0), ("R", &r, 600.0)] {
            assert_eq!(enc.channels, 1, "{platform} {side}");
            // At least the clip, at the platform's rate (a loop may be stretched
            // onto the codec's frame grid by under half a frame).
            let frames = (4800.0 * rate / 48_000.0) as usize;
            assert!(
                enc.frames + 28 >= frames && enc.frames <= frames + 28,
                "{platform} {side}: {} frames, the clip has {frames}",
                enc.frames
            );
            let x: Vec<f32> = codec::decode_all(enc).remove(0);
            let f = util::frequency(&x, rate);
            assert!(
                (f / hz - 1.0).abs() < 0.01,
                "{platform} {side}: {f:.1} Hz, the {side} channel is {hz} Hz"
            );
        }
    }
}
