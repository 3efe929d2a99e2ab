//! Quality and speed of the export codecs.
//!
//! 1. SNR (dB) per codec on every demo bank (all WAVs under `samples/*/`, each
//!    bank's clips pooled: total signal energy over total error energy), with the
//!    default encoder settings.
//! 2. Side by side on the clips ffmpeg and sox encoded (`tests/fixtures/codec/
//!    ima_compare/`, made by `tools/scripts/codec_fixtures.sh`): our IMA encoder,
//!    greedy, default and thorough, against ffmpeg's `adpcm_ima_wav` and sox's
//!    `ima-adpcm` (all decoded with the reference arithmetic sox uses).
//! 3. PS-ADPCM: the per-frame heuristic (each filter's fitting shift ±1) against our
//!    search, greedy, default and thorough, over every demo clip.
//! 4. Encode and decode speed per codec in × real time on one core (median of
//!    several runs over all demo clips).
//!
//! ```text
//! cargo run --release -p animaudio-tools --bin bench_codecs [-- --quick]
//! ```
//! `--quick` takes every fourth clip and one timing run; `--live` prints only the
//! IMA live-range table, `--bounds` only
//! the bound tables (5.), `--quick --bounds` the cheaper rows of them.
//!
//! 5. Bounds: how far wider searches than the defaults get on the compare clips
//!    (IMA: a beam of k predictors per step index; PS-ADPCM: a beam over whole
//!    decoder paths with every header at each frame), against their speed, to
//!    tell whether a target margin exists at all.

use std::path::{Path, PathBuf};

use animaudio::clip::load_wav;
use animaudio::codec::{self, baseline, container, Codec, Decoder, EncodeOptions, Rounding};

struct Clip {
    bank: String,
    x: Vec<i16>,
    f: Vec<f32>,
}

fn quantise(x: &[f32]) -> Vec<i16> {
    x.iter()
        .map(|&s| (s * 32768.0).round().clamp(-32768.0, 32767.0) as i16)
        .collect()
}

fn load_banks(root: &Path, quick: bool) -> Vec<Clip> {
    let mut banks: Vec<PathBuf> = std::fs::read_dir(root.join("samples"))
        .expect("samples/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir() && p.file_name().is_some_and(|n| n != "synth"))
        .collect();
    banks.sort();
    let mut clips = Vec::new();
    for bank in banks {
        let mut wavs: Vec<PathBuf> = std::fs::read_dir(&bank)
            .unwrap()
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "wav"))
            .collect();
        wavs.sort();
        for (i, w) in wavs.iter().enumerate() {
            if quick && i % 4 != 0 {
                continue;
            }
            let clip = load_wav(w).expect("a demo clip");
            let f = clip.channels[0].clone();
            clips.push(Clip {
                bank: bank.file_name().unwrap().to_string_lossy().into_owned(),
                x: quantise(&f),
                f,
            });
        }
    }
    clips
}

/// Signal and error energy of one decode.
fn energies(x: &[i16], y: &[i16]) -> (f64, f64) {
    x.iter().zip(y).fold((0.0, 0.0), |(s, e), (&a, &b)| {
        let d = f64::from(a) - f64::from(b);
        (s + f64::from(a).powi(2), e + d * d)
    })
}

fn db(sig: f64, err: f64) -> f64 {
    if err == 0.0 {
        f64::INFINITY
    } else {
        10.0 * (sig / err).log10()
    }
}

fn encode(codec: Codec, f: &[f32], lookahead: usize) -> codec::Encoded {
    let opts = EncodeOptions {
        lookahead,
        ..Default::default()
    };
    codec::encode(codec, &[f], 48_000, None, &opts).expect("encodes")
}

/// CPU time of this thread, in seconds: the speed of one core even while other
/// processes share the machine.
fn cpu_seconds() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; the clock id is a constant Linux knows.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf();
    if std::env::args().any(|a| a == "--bounds") {
        bounds(&root, quick);
        return;
    }

    let clips = load_banks(&root, quick);
    if std::env::args().any(|a| a == "--live") {
        let seconds: f64 = clips.iter().map(|c| c.x.len() as f64 / 48_000.0).sum();
        live_table(
            &clips,
            &compare_clips(&root),
            if quick { 1 } else { 3 },
            seconds,
        );
        return;
    }
    let seconds: f64 = clips.iter().map(|c| c.x.len() as f64 / 48_000.0).sum();
    // The comparisons show the default setting and the thorough one.
    let default = EncodeOptions::default().lookahead;
    let thorough = EncodeOptions::thorough().lookahead;
    println!(
        "# bench_codecs: {} clips, {seconds:.1} s of audio at 48 kHz{}",
        clips.len(),
        if quick { " (--quick)" } else { "" }
    );
    println!(
        "# default lookahead {default}, thorough {thorough}; the machine is shared, compare figures within one run\n"
    );

    // 1. SNR per codec per bank.
    let codecs = [
        Codec::Ima,
        Codec::XboxAdpcm,
        Codec::PsAdpcm,
        Codec::DspAdpcm,
    ];
    println!("## SNR (dB) per bank, default settings (lookahead {default})\n");
    print!("| bank | clips |");
    for c in codecs {
        print!(" {c} |");
    }
    println!("\n|---|---|{}", "---|".repeat(codecs.len()));
    let mut banks: Vec<&str> = clips.iter().map(|c| c.bank.as_str()).collect();
    banks.dedup();
    let mut totals = vec![(0.0, 0.0); codecs.len()];
    for bank in &banks {
        let in_bank: Vec<&Clip> = clips.iter().filter(|c| c.bank == *bank).collect();
        print!("| {bank} | {} |", in_bank.len());
        for (ci, &codec) in codecs.iter().enumerate() {
            let (mut s, mut e) = (0.0, 0.0);
            for c in &in_bank {
                let y = codec::decode_all_i16(&encode(codec, &c.f, default));
                let (a, b) = energies(&c.x, &y[0]);
                s += a;
                e += b;
            }
            totals[ci].0 += s;
            totals[ci].1 += e;
            print!(" {:.2} |", db(s, e));
        }
        println!();
    }
    print!("| all | {} |", clips.len());
    for t in &totals {
        print!(" {:.2} |", db(t.0, t.1));
    }
    println!("\n");

    // 2. IMA side by side.
    println!("## IMA ADPCM side by side (first 0.2 s of each clip; SNR dB, decoded with the reference arithmetic)\n");
    println!("| clip | ffmpeg adpcm_ima_wav | sox ima-adpcm | ours greedy | ours default (lookahead {default}) | ours thorough (lookahead {thorough}) | margin of default over best tool | margin of thorough |");
    println!("|---|---|---|---|---|---|---|---|");
    for c in &compare_clips(&root) {
        let (stem, x, f) = (&c.stem, &c.x, &c.f[..]);
        let ours =
            |l: usize| codec::snr_db(x, &codec::decode_all_i16(&encode(Codec::Ima, f, l))[0]);
        let (ff, sx) = (c.ffmpeg, c.sox);
        let (g, d, th) = (ours(0), ours(default), ours(thorough));
        println!(
            "| {stem} | {ff:.2} | {sx:.2} | {g:.2} | {d:.2} | {th:.2} | {:+.2} | {:+.2} |",
            d - ff.max(sx),
            th - ff.max(sx)
        );
    }
    println!();

    // 3. PS-ADPCM: heuristic vs search.
    println!("## PS-ADPCM: per-frame heuristic vs closed-loop search (SNR dB per bank)\n");
    println!("| bank | heuristic (fitting shift ±1) | search greedy | search default (lookahead {default}) | search thorough (lookahead {thorough}) | margin of default | margin of thorough |");
    println!("|---|---|---|---|---|---|---|");
    let mut all = [(0.0, 0.0); 4];
    for bank in &banks {
        let mut acc = [(0.0, 0.0); 4];
        for c in clips.iter().filter(|c| c.bank == *bank) {
            let decs = [
                codec::decode_all_i16(&baseline::ps_adpcm_heuristic(&c.x, 48_000)),
                codec::decode_all_i16(&encode(Codec::PsAdpcm, &c.f, 0)),
                codec::decode_all_i16(&encode(Codec::PsAdpcm, &c.f, default)),
                codec::decode_all_i16(&encode(Codec::PsAdpcm, &c.f, thorough)),
            ];
            for (i, y) in decs.iter().enumerate() {
                let (a, b) = energies(&c.x, &y[0]);
                acc[i].0 += a;
                acc[i].1 += b;
                all[i].0 += a;
                all[i].1 += b;
            }
        }
        let d: Vec<f64> = acc.iter().map(|&(s, e)| db(s, e)).collect();
        println!(
            "| {bank} | {:.2} | {:.2} | {:.2} | {:.2} | {:+.2} | {:+.2} |",
            d[0],
            d[1],
            d[2],
            d[3],
            d[2] - d[0],
            d[3] - d[0]
        );
    }
    let d: Vec<f64> = all.iter().map(|&(s, e)| db(s, e)).collect();
    println!(
        "| all | {:.2} | {:.2} | {:.2} | {:.2} | {:+.2} | {:+.2} |\n",
        d[0],
        d[1],
        d[2],
        d[3],
        d[2] - d[0],
        d[3] - d[0]
    );

    // IMA trellis window: quality against speed.
    let runs = if quick { 1 } else { 3 };
    println!("## IMA trellis window: step indices kept per sample (96 = every index, the exact trellis over indices), reach below the best index; SNR margin over the better of ffmpeg/sox (least over the compare clips), SNR of every clip pooled, encode speed (× real time, one core, median of {runs} over {seconds:.1} s)\n");
    println!("| window | below | least margin over ffmpeg/sox (dB) | break_01 margin | all clips SNR (dB) | encode speed |");
    println!("|---|---|---|---|---|---|");
    let compare = compare_clips(&root);
    let mut settings: Vec<(usize, usize)> = Vec::new();
    for w in baseline::IMA_WINDOWS {
        if w == 96 {
            settings.push((w, 64));
        } else {
            for below in [1, 2, 3, w / 4] {
                if !settings.contains(&(w, below)) {
                    settings.push((w, below));
                }
            }
        }
    }
    for (w, below) in settings {
        let (least, brk, pooled, speed) = ima_row(&clips, &compare, runs, seconds, |x| {
            baseline::ima_windowed(x, 48_000, w, below)
        });
        println!(
            "| {w} | {} | {least:+.2} | {brk:+.2} | {:.2} | {speed:.0}× |",
            if w == 96 {
                "—".to_string()
            } else {
                below.to_string()
            },
            pooled
        );
    }
    println!();

    live_table(&clips, &compare, runs, seconds);

    // Lookahead sweep: quality on the compare clips against encode speed.
    println!("## Lookahead: SNR (dB, the IMA compare clips pooled) against encode speed (× real time, one core)\n");
    println!("| lookahead | ima SNR | ima speed | ps-adpcm SNR | ps-adpcm speed | dsp-adpcm SNR | dsp-adpcm speed |");
    println!("|---|---|---|---|---|---|---|");
    let segs: Vec<&[f32]> = compare.iter().map(|c| &c.f[..]).collect();
    let seg_seconds: f64 = segs.iter().map(|s| s.len() as f64 / 48_000.0).sum();
    {
        let (mut s, mut e) = (0.0, 0.0);
        let t = cpu_seconds();
        let encs: Vec<codec::Encoded> = segs
            .iter()
            .map(|f| baseline::ps_adpcm_heuristic(&quantise(f), 48_000))
            .collect();
        let speed = seg_seconds / (cpu_seconds() - t);
        for (f, enc) in segs.iter().zip(&encs) {
            let (a, b) = energies(&quantise(f), &codec::decode_all_i16(enc)[0]);
            s += a;
            e += b;
        }
        println!("| PS heuristic | | | {:.2} | {speed:.0}× | | |", db(s, e));
    }
    for l in [0, 1, 2, 4, 8, 16] {
        print!("| {l} |");
        for codec in [Codec::Ima, Codec::PsAdpcm, Codec::DspAdpcm] {
            let (mut s, mut e) = (0.0, 0.0);
            let t = cpu_seconds();
            let encs: Vec<codec::Encoded> = segs.iter().map(|f| encode(codec, f, l)).collect();
            let speed = seg_seconds / (cpu_seconds() - t);
            for (f, enc) in segs.iter().zip(&encs) {
                let (a, b) = energies(&quantise(f), &codec::decode_all_i16(enc)[0]);
                s += a;
                e += b;
            }
            print!(" {:.2} | {speed:.0}× |", db(s, e));
        }
        println!();
    }
    println!();

    bounds(&root, quick);

    // 4. Speed.
    println!("## Speed, one core (thread CPU time), × real time (median of {runs} runs over {seconds:.1} s of audio)\n");
    println!("| codec | encode greedy (lookahead 0) | encode default (lookahead {default}) | encode thorough (lookahead {thorough}) | decode (Decoder, 256-frame calls) |");
    println!("|---|---|---|---|---|");
    for codec in Codec::ALL {
        let time_enc = |l: usize| {
            median(
                (0..runs)
                    .map(|_| {
                        let t = cpu_seconds();
                        for c in &clips {
                            std::hint::black_box(encode(codec, &c.f, l));
                        }
                        seconds / (cpu_seconds() - t)
                    })
                    .collect(),
            )
        };
        let encs: Vec<codec::Encoded> =
            clips.iter().map(|c| encode(codec, &c.f, default)).collect();
        let dec = median(
            (0..runs)
                .map(|_| {
                    let mut out = vec![0.0f32; 256];
                    let t = cpu_seconds();
                    for e in &encs {
                        let mut d =
                            Decoder::new(e.codec, e.channels, e.frames, e.loop_points, &e.extra)
                                .unwrap();
                        while d.decode(&e.data, &mut out, 256) == 256 {}
                        std::hint::black_box(&out);
                    }
                    seconds / (cpu_seconds() - t)
                })
                .collect(),
        );
        println!(
            "| {codec} | {:.0}× | {:.0}× | {:.0}× | {:.0}× |",
            time_enc(0),
            time_enc(default),
            time_enc(thorough),
            dec
        );
    }
}

/// One of the compare clips (the first 0.2 s of a few demo clips) and what
/// ffmpeg's and sox's IMA encoders made of it (SNR dB, decoded with the
/// reference arithmetic).
struct CompareClip {
    stem: String,
    f: Vec<f32>,
    x: Vec<i16>,
    ffmpeg: f64,
    sox: f64,
}

impl CompareClip {
    /// The better of the two tools: the margin the issue asks for is over it.
    fn best_tool(&self) -> f64 {
        self.ffmpeg.max(self.sox)
    }
}

fn compare_clips(root: &Path) -> Vec<CompareClip> {
    let fixtures = root.join("tests/fixtures/codec/ima_compare");
    let list = std::fs::read_to_string(fixtures.join("CLIPS.txt"))
        .expect("run tools/scripts/codec_fixtures.sh");
    list.lines()
        .map(|line| {
            let (path, frames) = line.split_once(' ').unwrap();
            let frames: usize = frames.parse().unwrap();
            let f = load_wav(&root.join(path)).unwrap().channels[0][..frames].to_vec();
            let x = quantise(&f);
            let stem = Path::new(path)
                .file_stem()
                .unwrap()
                .to_string_lossy()
                .into_owned();
            let tool = |t: &str| {
                let bytes = std::fs::read(fixtures.join(format!("{stem}.{t}.wav"))).unwrap();
                let (_, y) = container::decode_ima_wav(&bytes, Rounding::Hardware).unwrap();
                codec::snr_db(&x, &y[0][..frames])
            };
            let (ffmpeg, sox) = (tool("ffmpeg"), tool("sox"));
            CompareClip {
                stem,
                f,
                x,
                ffmpeg,
                sox,
            }
        })
        .collect()
}

/// Section 5, the bounds: margin against encode speed for searches far wider
/// than the defaults, on the compare clips.
fn bounds(root: &Path, quick: bool) {
    let compare = compare_clips(root);
    let seconds: f64 = compare.iter().map(|c| c.x.len() as f64 / 48_000.0).sum();
    let names: Vec<&str> = compare.iter().map(|c| c.stem.as_str()).collect();
    println!("## Bound, IMA: beam of k predictors per step index (k = 1 is the default's exact trellis over indices); SNR margin over the better of ffmpeg/sox per compare clip, encode speed (× real time, one core, over {seconds:.1} s)\n");
    print!("| k |");
    for n in &names {
        print!(" {n} |");
    }
    println!(" least | speed |");
    println!("|---|{}---|---|", "---|".repeat(names.len()));
    let ks: &[usize] = if quick {
        &[1, 2, 4, 8]
    } else {
        &[1, 2, 4, 8, 16, 32]
    };
    for &k in ks {
        let t = cpu_seconds();
        let encs: Vec<codec::Encoded> = compare
            .iter()
            .map(|c| baseline::ima_beam(&c.x, 48_000, k))
            .collect();
        let speed = seconds / (cpu_seconds() - t);
        print!("| {k} |");
        let mut least = f64::INFINITY;
        for (c, enc) in compare.iter().zip(&encs) {
            let m = codec::snr_db(&c.x, &codec::decode_all_i16(enc)[0]) - c.best_tool();
            least = least.min(m);
            print!(" {m:+.2} |");
        }
        println!(" {least:+.2} | {speed:.1}× |");
    }
    println!();

    println!("## Bound, PS-ADPCM: beam over whole decoder paths (every header at each frame, the beam's paths per header within a frame and over all at its end, four levels a sample); SNR margin over the per-frame heuristic per compare clip and pooled, encode speed (× real time, one core, over {seconds:.1} s)\n");
    print!("| search |");
    for n in &names {
        print!(" {n} |");
    }
    println!(" pooled | speed |");
    println!("|---|{}---|---|", "---|".repeat(names.len()));
    let heur: Vec<Vec<i16>> = compare
        .iter()
        .map(|c| codec::decode_all_i16(&baseline::ps_adpcm_heuristic(&c.x, 48_000)).remove(0))
        .collect();
    let (mut hs, mut he) = (0.0, 0.0);
    for (c, y) in compare.iter().zip(&heur) {
        let (a, b) = energies(&c.x, y);
        hs += a;
        he += b;
    }
    let row = |label: String, enc: &dyn Fn(&[i16]) -> codec::Encoded| {
        let t = cpu_seconds();
        let encs: Vec<codec::Encoded> = compare.iter().map(|c| enc(&c.x)).collect();
        let speed = seconds / (cpu_seconds() - t);
        print!("| {label} |");
        let (mut s, mut e) = (0.0, 0.0);
        for ((c, y), enc) in compare.iter().zip(&heur).zip(&encs) {
            let d = codec::decode_all_i16(enc).remove(0);
            let (a, b) = energies(&c.x, &d);
            s += a;
            e += b;
            print!(
                " {:+.2} |",
                codec::snr_db(&c.x, &d) - codec::snr_db(&c.x, y)
            );
        }
        println!(" {:+.2} | {speed:.1}× |", db(s, e) - db(hs, he));
    };
    for l in [1, 2, 16] {
        row(format!("default search, lookahead {l}"), &|x: &[i16]| {
            let f: Vec<f32> = x.iter().map(|&v| f32::from(v) / 32768.0).collect();
            encode(Codec::PsAdpcm, &f, l)
        });
    }
    let beams: &[usize] = if quick { &[2, 8] } else { &[2, 8, 32] };
    for &b in beams {
        row(format!("path beam {b}"), &|x: &[i16]| {
            baseline::ps_adpcm_beam(x, 48_000, b)
        });
    }
    println!();
}

/// One row of the IMA quality-against-speed tables for an encoder: its least
/// margin over the better tool on the compare clips, its break_01 margin, the SNR
/// of every bank clip pooled, and its encode speed (× real time, median of `runs`).
fn ima_row(
    clips: &[Clip],
    compare: &[CompareClip],
    runs: usize,
    seconds: f64,
    enc: impl Fn(&[i16]) -> codec::Encoded,
) -> (f64, f64, f64, f64) {
    let (mut least, mut brk) = (f64::INFINITY, f64::NAN);
    for c in compare {
        let y = codec::decode_all_i16(&enc(&c.x));
        let m = codec::snr_db(&c.x, &y[0]) - c.best_tool();
        least = least.min(m);
        if c.stem == "break_01" {
            brk = m;
        }
    }
    let (mut s, mut e) = (0.0, 0.0);
    for c in clips {
        let y = codec::decode_all_i16(&enc(&c.x));
        let (a, b) = energies(&c.x, &y[0]);
        s += a;
        e += b;
    }
    let speed = median(
        (0..runs)
            .map(|_| {
                let t = cpu_seconds();
                for c in clips {
                    std::hint::black_box(enc(&c.x));
                }
                seconds / (cpu_seconds() - t)
            })
            .collect(),
    );
    (least, brk, db(s, e), speed)
}

/// The IMA live-range trellis at several reaches: margins on the compare clips,
/// SNR of every clip pooled, encode speed.
fn live_table(clips: &[Clip], compare: &[CompareClip], runs: usize, seconds: f64) {
    // IMA live range: quality against speed.
    println!("## IMA live-range trellis: paths within `reach` squared steps (of the best index) of the best path searched, and the `up` indices above the best whatever their error, over the narrowest window holding them (∞ = the exact trellis over indices); same columns as above\n");
    println!("| reach | up | least margin over ffmpeg/sox (dB) | break_01 margin | all clips SNR (dB) | encode speed |");
    println!("|---|---|---|---|---|---|");
    for (reach, up) in [
        (1.0f32, 0usize),
        (16.0, 0),
        (1.0, 16),
        (4.0, 16),
        (1.0, 32),
        (4.0, 88),
        (16.0, 88),
        (f32::INFINITY, 0),
    ] {
        let (least, brk, pooled, speed) = ima_row(clips, compare, runs, seconds, |x| {
            baseline::ima_live(x, 48_000, reach, up)
        });
        println!("| {reach} | {up} | {least:+.2} | {brk:+.2} | {pooled:.2} | {speed:.0}× |");
    }
    println!();
}
