use super::*;

const TIERS: [Interpolation; 4] = [
    Interpolation::Nearest,
    Interpolation::Linear,
    Interpolation::Cubic,
    Interpolation::Sinc,
];

/// SplitMix64: a tiny deterministic generator, enough for test inputs.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next_u64() % n
    }
    /// Uniform in `[-1, 1)`.
    fn signed(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 23) as f32 - 1.0
    }
}

/// Every kernel family this CPU can run, the reference first.
fn families() -> Vec<Isa> {
    Isa::supported().collect()
}

fn with_isa(kind: Interpolation, isa: Isa) -> Interpolator {
    Interpolator {
        isa,
        ..Interpolator::new(kind)
    }
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// Random spans, lengths and ramps: every family equals the scalar reference bit for bit.
#[test]
fn simd_kernels_match_scalar_reference_bit_for_bit() {
    let fams = families();
    let mut rng = Rng(0x5eed);
    let max_frames = 200u64;
    let src_len = 2 * PAD + (max_frames as usize + 2) * MAX_RATE as usize + 16;
    let src: Vec<f32> = (0..src_len).map(|_| rng.signed()).collect();
    let lo = (0.3 * FRAC_ONE as f64) as u64;
    let hi = (MAX_RATE * FRAC_ONE as f64) as u64;
    let mut compared = 0;
    for trial in 0..3000 {
        let kind = TIERS[trial % 4];
        let step = match trial % 10 {
            0 => FRAC_ONE,
            1 => hi as u32,
            2 => lo as u32,
            _ => (lo + rng.below(hi - lo + 1)) as u32,
        };
        let span = Span {
            start: PAD + rng.below(8) as usize,
            frac: rng.below(u64::from(FRAC_ONE)) as u32,
            step,
        };
        // The contract: frac + frames·step fits in u32 (≤ 1023 samples at rate 8).
        let fit = (u64::from(u32::MAX) - u64::from(span.frac)) / u64::from(step);
        let frames = rng.below(max_frames.min(fit) + 1) as usize;
        let gl = Slope {
            start: rng.signed(),
            step: rng.signed() * 0.01,
        };
        let gr = Slope {
            start: rng.signed(),
            step: rng.signed() * 0.01,
        };
        // Every third trial gets a source cut right after the last sample the tier
        // reads, so the kernels' end-of-source handling is exercised.
        let src: &[f32] = if trial % 3 == 0 && frames > 0 {
            let last = u64::from(span.frac) + (frames as u64 - 1) * u64::from(step);
            let (_, after) = with_isa(kind, Isa::Scalar).reach(step);
            &src[..span.start + (last >> FRAC_BITS) as usize + after + 1]
        } else {
            &src
        };
        let init: Vec<f32> = (0..frames).map(|_| rng.signed()).collect();
        let mut want_mono = init.clone();
        let (mut want_l, mut want_r) = (init.clone(), init.clone());
        let reference = with_isa(kind, Isa::Scalar);
        reference.mix(src, span, gl, &mut want_mono);
        reference.mix_pan(src, span, gl, gr, &mut want_l, &mut want_r);
        for &isa in &fams[1..] {
            let it = with_isa(kind, isa);
            let mut mono = init.clone();
            let (mut l, mut r) = (init.clone(), init.clone());
            it.mix(src, span, gl, &mut mono);
            it.mix_pan(src, span, gl, gr, &mut l, &mut r);
            let ctx = format!("{kind:?} {isa:?} {span:?} frames {frames}");
            assert_eq!(bits(&mono), bits(&want_mono), "mix: {ctx}");
            assert_eq!(bits(&l), bits(&want_l), "mix_pan left: {ctx}");
            assert_eq!(bits(&r), bits(&want_r), "mix_pan right: {ctx}");
            compared += 1;
        }
    }
    if fams.len() > 1 {
        assert!(compared > 0);
    }
}

/// Plays a sine of `freq` cycles per source sample at `rate` and returns
/// (output, exact expected output). Renders in 64-frame calls, advancing the span.
fn play_sine(kind: Interpolation, freq: f64, rate: f64, frames: usize) -> (Vec<f32>, Vec<f64>) {
    let step = (rate * f64::from(FRAC_ONE)).round() as u32;
    let src_len = 2 * PAD + (frames as f64 * rate) as usize + 8;
    let src: Vec<f32> = (0..src_len)
        .map(|n| (std::f64::consts::TAU * freq * n as f64).sin() as f32)
        .collect();
    let it = Interpolator::new(kind);
    let mut out = vec![0.0f32; frames];
    let mut pos: u64 = (PAD as u64) << FRAC_BITS; // absolute fixed-point position
    let unit = Slope {
        start: 1.0,
        step: 0.0,
    };
    for block in out.chunks_mut(64) {
        let span = Span {
            start: (pos >> FRAC_BITS) as usize,
            frac: (pos & u64::from(FRAC_ONE - 1)) as u32,
            step,
        };
        it.mix(&src, span, unit, block);
        pos += block.len() as u64 * u64::from(step);
    }
    let exact = (0..frames)
        .map(|k| {
            let x = (((PAD as u64) << FRAC_BITS) + k as u64 * u64::from(step)) as f64
                / f64::from(FRAC_ONE);
            (std::f64::consts::TAU * freq * x).sin()
        })
        .collect();
    (out, exact)
}

fn snr_db(got: &[f32], want: &[f64]) -> f64 {
    let (mut sig, mut err) = (0.0f64, 0.0f64);
    for (&g, &w) in got.iter().zip(want) {
        sig += w * w;
        err += (f64::from(g) - w).powi(2);
    }
    10.0 * (sig / err.max(1e-300)).log10()
}

/// SNR of a pitch-shifted sine against the exact sine, per tier. Floors are a few dB
/// under what was measured (printed with `--nocapture`).
#[test]
fn pitch_shifted_sine_snr_meets_tier_floor() {
    // Measured (0.99 / 1.5): nearest 14.9 / 19.1, linear 40.9 / 41.2, cubic 68.3 / 75.9,
    // sinc 107.8 / 115.2 dB.
    let floors = [
        (Interpolation::Nearest, 12.0),
        (Interpolation::Linear, 37.0),
        (Interpolation::Cubic, 64.0),
        (Interpolation::Sinc, 100.0),
    ];
    for (kind, floor) in floors {
        for rate in [0.99, 1.5] {
            let (got, want) = play_sine(kind, 0.05, rate, 4096);
            let snr = snr_db(&got, &want);
            println!("{kind:?} rate {rate}: SNR {snr:.1} dB (floor {floor})");
            assert!(
                snr > floor,
                "{kind:?} rate {rate}: SNR {snr:.1} dB ≤ {floor}"
            );
        }
    }
}

/// A sine at 0.4 fs played at rate 2 would land at 0.8 fs and alias to 0.2 fs: the
/// band-limited sinc must remove it (≥ 60 dB down).
#[test]
fn sinc_band_limits_when_pitching_up() {
    let (got, _) = play_sine(Interpolation::Sinc, 0.4, 2.0, 4096);
    let rms = (got.iter().map(|&x| f64::from(x).powi(2)).sum::<f64>() / got.len() as f64).sqrt();
    let level_db = 20.0 * (rms / std::f64::consts::FRAC_1_SQRT_2).log10();
    println!("sinc 0.4 fs at rate 2: {level_db:.1} dB");
    assert!(level_db < -60.0, "alias only {level_db:.1} dB down");
    // Cubic does not band-limit: the same tone comes through loudly (sanity check).
    let (cub, _) = play_sine(Interpolation::Cubic, 0.4, 2.0, 4096);
    let peak = cub.iter().fold(0.0f32, |m, &x| m.max(x.abs()));
    assert!(peak > 0.1);
}

#[test]
fn integer_positions_reproduce_the_source() {
    let src: Vec<f32> = (0..2 * PAD + 64).map(|n| (n as f32 * 0.37).sin()).collect();
    let span = Span {
        start: PAD,
        frac: 0,
        step: FRAC_ONE,
    };
    let unit = Slope {
        start: 1.0,
        step: 0.0,
    };
    for kind in TIERS {
        let mut out = vec![0.0f32; 64];
        Interpolator::new(kind).mix(&src, span, unit, &mut out);
        let tol = if kind == Interpolation::Sinc {
            1e-4
        } else {
            0.0
        };
        for (k, &o) in out.iter().enumerate() {
            assert!((o - src[PAD + k]).abs() <= tol, "{kind:?} frame {k}: {o}");
        }
    }
}

#[test]
fn gain_ramp_is_applied_and_mixed_in() {
    let src = vec![1.0f32; 2 * PAD + 32];
    let span = Span {
        start: PAD,
        frac: 12345,
        step: FRAC_ONE / 3,
    };
    let mut out = vec![0.5f32; 20];
    let it = Interpolator::new(Interpolation::Linear);
    it.mix(
        &src,
        span,
        Slope {
            start: 0.0,
            step: 0.25,
        },
        &mut out,
    );
    for (k, &o) in out.iter().enumerate() {
        assert_eq!(o, 0.5 + k as f32 * 0.25);
    }
}

fn out_of_range_cases(kind: Interpolation) -> Vec<(Span, usize)> {
    let span = |start, step| Span {
        start,
        frac: 0,
        step,
    };
    let mut v = vec![
        // Starts past the end of the source.
        (span(300, FRAC_ONE), 4),
        // Runs off the end.
        (span(100, 8 * FRAC_ONE), 64),
        // Positions overflow u32.
        (span(10, 8 * FRAC_ONE), 1 << 8),
    ];
    if matches!(kind, Interpolation::Cubic | Interpolation::Sinc) {
        // These read before the position: starting at 0 is out of range.
        v.push((span(0, FRAC_ONE), 16));
    }
    v
}

/// In release builds an out-of-range span mixes nothing and does not panic.
#[cfg(not(debug_assertions))]
#[test]
fn out_of_range_spans_mix_nothing() {
    let src = vec![1.0f32; 200];
    for kind in TIERS {
        for isa in families() {
            let it = with_isa(kind, isa);
            for (span, frames) in out_of_range_cases(kind) {
                let g = Slope {
                    start: 1.0,
                    step: 0.0,
                };
                let mut out = vec![0.25f32; frames];
                let (mut l, mut r) = (out.clone(), out.clone());
                it.mix(&src, span, g, &mut out);
                it.mix_pan(&src, span, g, g, &mut l, &mut r);
                assert!(out.iter().chain(&l).chain(&r).all(|&x| x == 0.25));
            }
        }
    }
}

/// In debug builds the same caller bug trips an assertion (each case, each entry point).
#[cfg(debug_assertions)]
#[test]
fn out_of_range_spans_assert_in_debug() {
    let src = vec![1.0f32; 200];
    let g = Slope {
        start: 1.0,
        step: 0.0,
    };
    for kind in TIERS {
        for (span, frames) in out_of_range_cases(kind) {
            let it = Interpolator::new(kind);
            let r = std::panic::catch_unwind(|| it.mix(&src, span, g, &mut vec![0.0; frames]));
            assert!(r.is_err(), "{kind:?} {span:?}: mix did not assert");
            let r = std::panic::catch_unwind(|| {
                it.mix_pan(
                    &src,
                    span,
                    g,
                    g,
                    &mut vec![0.0; frames],
                    &mut vec![0.0; frames],
                )
            });
            assert!(r.is_err(), "{kind:?} {span:?}: mix_pan did not assert");
        }
    }
}

#[test]
fn sinc_width_follows_rate() {
    assert_eq!(SincParams::new(FRAC_ONE / 2).half, 16);
    assert_eq!(SincParams::new(FRAC_ONE).half, 16);
    // Just above 1: the first band (r = 2^(1/8)), 16 r ≈ 17.5 taps either side.
    assert_eq!(SincParams::new(FRAC_ONE + 1).half, 20);
    assert_eq!(SincParams::new(FRAC_ONE + 1).band, 0);
    // A band's own step is in that band; one more is in the next.
    assert_eq!(SincParams::new(2 * FRAC_ONE).half, 32);
    assert_eq!(SincParams::new(2 * FRAC_ONE).band, 7);
    assert_eq!(SincParams::new(2 * FRAC_ONE + 1).band, 8);
    assert_eq!(SincParams::new(2 * FRAC_ONE + 1).half, 36);
    assert_eq!(SincParams::new(8 * FRAC_ONE).half, 128);
    assert_eq!(SincParams::new(u32::MAX).band, sinc::BANDS - 1);
    assert!(SincParams::new(8 * FRAC_ONE).half as usize <= PAD);
    // Every band covers its kernel's reach, 16 r_b either side.
    for (b, &s) in sinc::BAND_STEPS.iter().enumerate() {
        let sp = SincParams::new(s);
        assert_eq!(sp.band, b);
        assert!(f64::from(sp.half) >= 16.0 * f64::from(s) / f64::from(FRAC_ONE));
        assert!(sp.taps().is_multiple_of(8));
    }
}

/// Each band table has unit DC gain at every phase tried, its last row is its first
/// shifted by one tap (phase 1 = the next sample at phase 0), and taps past the
/// kernel's reach are exactly 0.
#[test]
fn band_tables_have_unit_dc_gain_and_continue_across_samples() {
    let t = sinc::SincTable::get();
    assert_eq!(t.bands().len(), sinc::BANDS);
    for (b, &s) in sinc::BAND_STEPS.iter().enumerate() {
        let sp = SincParams::new(s);
        let taps = sp.taps();
        let rows = &t.bands()[b].rows;
        let phases = rows.len() / taps - 1;
        assert_eq!(phases, 1 << (FRAC_BITS - sp.shift), "band {b}");
        for ph in [0, 1, phases / 3, phases / 2, phases - 1, phases] {
            let row = &rows[ph * taps..][..taps];
            let dc: f64 = row.iter().map(|&w| f64::from(w)).sum();
            assert!((dc - 1.0).abs() < 1e-4, "band {b} phase {ph}: DC gain {dc}");
        }
        let (first, last) = (&rows[..taps], &rows[phases * taps..]);
        assert_eq!(&first[..taps - 1], &last[1..], "band {b}");
        // Tap 0 is j = 1 - half; at phase 0 its distance is half - 1 ≥ 16 r_b only in
        // the bands that round the width up, where the weight must be exactly 0.
        let reach = 16.0 * f64::from(s) / f64::from(FRAC_ONE);
        if f64::from(sp.half - 1) >= reach {
            assert_eq!(first[0], 0.0, "band {b}");
        }
    }
}

/// Above rate 1, at a rate between two bands: a tone well inside the pass band comes
/// through at unit gain, and one that would alias is removed.
#[test]
fn sinc_between_bands_passes_low_tones_and_stops_aliases() {
    let rms = |v: &[f32]| {
        (v.iter().map(|&x| f64::from(x).powi(2)).sum::<f64>() / v.len() as f64).sqrt()
    };
    let db = |v: &[f32]| 20.0 * (rms(v) / std::f64::consts::FRAC_1_SQRT_2).log10();
    for rate in [1.03, 1.2, 1.3, 2.6, 5.0] {
        // 0.2 / rate_b of the source rate is below the band's flat region (0.35 / r_b).
        let pass = 0.2 / (rate * 1.1);
        let (got, _) = play_sine(Interpolation::Sinc, pass, rate, 4096);
        let level = db(&got[256..got.len() - 256]);
        println!("sinc rate {rate}: tone {pass:.4} at {level:.4} dB");
        assert!(level.abs() < 0.01, "rate {rate}: pass-band tone at {level:.4} dB");
        // Lands at 1.1 × the output Nyquist: would alias to 0.45 fs. (Only a source
        // tone, below 0.5, for rates above 1.1; the kernel stops it from 0.55 / r_b.)
        if rate < 1.1 {
            continue;
        }
        let stop = 0.55 / rate;
        let (got, _) = play_sine(Interpolation::Sinc, stop, rate, 4096);
        let level = db(&got[256..got.len() - 256]);
        println!("sinc rate {rate}: alias of {stop:.4} at {level:.1} dB");
        assert!(level < -60.0, "rate {rate}: alias only {level:.1} dB down");
    }
}

#[test]
fn interpolators_share_one_table_and_stay_copy() {
    let a = Interpolator::new(Interpolation::Sinc);
    let b = a; // Copy
    let c = Interpolator::new(Interpolation::Cubic);
    assert!(std::ptr::eq(a.table, b.table));
    assert!(std::ptr::eq(a.table, c.table));
    assert_eq!(
        Interpolator::with_backend(Interpolation::Sinc, "scalar").map(|i| i.backend()),
        Some("scalar")
    );
    assert!(Interpolator::with_backend(Interpolation::Sinc, "neon-ish").is_none());
}

/// The table is the kernel it claims: unit DC gain at every phase (rates ≤ 1), and the
/// polyphase rows equal the 1-D table points they were taken from.
#[test]
fn sinc_table_has_unit_dc_gain() {
    let t = sinc::SincTable::get();
    for ph in [0usize, 1, 300, 512, 1023] {
        let row = &t.poly[ph * sinc::TAPS..][..sinc::TAPS];
        let dc: f64 = row.iter().map(|&w| f64::from(w)).sum();
        assert!((dc - 1.0).abs() < 1e-4, "phase {ph}: DC gain {dc}");
    }
    assert_eq!(t.poly[15], t.k[0]); // phase 0, tap j = 0: the kernel's centre
}

/// `mix_pan_many` on every family equals `mix_pan` voice after voice on the scalar
/// reference, bit for bit: batches mixing windowed voices, gathering rates (above the
/// windows' reach) and voices at the very end of their source (the per-voice fallback).
#[test]
fn batched_voices_match_the_reference_voice_by_voice() {
    let fams = families();
    let mut rng = Rng(0xba7c4);
    let frames = MANY_FRAMES;
    let src_len = 2 * PAD + (frames + 2) * MAX_RATE as usize + 16;
    let src: Vec<f32> = (0..src_len).map(|_| rng.signed()).collect();
    let lo = (0.3 * FRAC_ONE as f64) as u64;
    let hi = (MAX_RATE * FRAC_ONE as f64) as u64;
    let mut compared = 0;
    for trial in 0..400 {
        let kind = TIERS[trial % 4];
        let count = rng.below(20) as usize;
        let voices: Vec<PanVoice<'_>> = (0..count)
            .map(|v| {
                let step = match (trial + v) % 5 {
                    0 => FRAC_ONE,
                    1 => hi as u32,
                    _ => (lo + rng.below(hi - lo + 1)) as u32,
                };
                let span = Span {
                    start: PAD + rng.below(8) as usize,
                    frac: rng.below(u64::from(FRAC_ONE)) as u32,
                    step,
                };
                // Every fourth voice: the source ends right after its last read.
                let src: &[f32] = if v % 4 == 3 {
                    let last = u64::from(span.frac) + (frames as u64 - 1) * u64::from(step);
                    let (_, after) = with_isa(kind, Isa::Scalar).reach(step);
                    &src[..span.start + (last >> FRAC_BITS) as usize + after + 1]
                } else {
                    &src
                };
                let mut slope = || Slope {
                    start: rng.signed(),
                    step: rng.signed() * 0.01,
                };
                PanVoice {
                    src,
                    span,
                    gains: [slope(), slope()],
                }
            })
            .collect();
        let init: Vec<f32> = (0..2 * frames).map(|_| rng.signed()).collect();
        let (mut want_l, mut want_r) = (init[..frames].to_vec(), init[frames..].to_vec());
        let reference = with_isa(kind, Isa::Scalar);
        for v in &voices {
            reference.mix_pan(v.src, v.span, v.gains[0], v.gains[1], &mut want_l, &mut want_r);
        }
        for &isa in &fams {
            let it = with_isa(kind, isa);
            let mut l: [f32; MANY_FRAMES] = init[..frames].try_into().unwrap();
            let mut r: [f32; MANY_FRAMES] = init[frames..].try_into().unwrap();
            it.mix_pan_many(&voices, &mut l, &mut r);
            let ctx = format!("{kind:?} {isa:?} trial {trial}, {count} voices");
            assert_eq!(bits(&l), bits(&want_l), "left: {ctx}");
            assert_eq!(bits(&r), bits(&want_r), "right: {ctx}");
            compared += 1;
        }
    }
    assert!(compared >= 400);
}

/// Sinc at the edges of every rate band (its lowest and highest step) and of the rate ≤ 1
/// table: every family equals the reference bit for bit, in calls of whole blocks of
/// eight frames, with a tail, and shorter than a block — each band's row length has its
/// own compiled loop on AVX2, which the random rates of the test above may miss.
#[test]
fn sinc_every_band_matches_the_reference() {
    let fams = families();
    let mut rng = Rng(0xb4d5);
    let src_len = 2 * PAD + 80 * MAX_RATE as usize + 16;
    let src: Vec<f32> = (0..src_len).map(|_| rng.signed()).collect();
    let mut steps = vec![FRAC_ONE / 3, FRAC_ONE - 1, FRAC_ONE];
    for (b, &s) in sinc::BAND_STEPS.iter().enumerate() {
        let lowest = if b == 0 {
            FRAC_ONE + 1
        } else {
            sinc::BAND_STEPS[b - 1] + 1
        };
        steps.extend([lowest, s]);
    }
    let reference = with_isa(Interpolation::Sinc, Isa::Scalar);
    let mut compared = 0;
    for &step in &steps {
        for frames in [5usize, 64, 67] {
            let span = Span {
                start: PAD + rng.below(8) as usize,
                frac: rng.below(u64::from(FRAC_ONE)) as u32,
                step,
            };
            let gains = [0, 1].map(|_| Slope {
                start: rng.signed(),
                step: rng.signed() * 0.01,
            });
            let init: Vec<f32> = (0..frames).map(|_| rng.signed()).collect();
            let (mut want_l, mut want_r) = (init.clone(), init.clone());
            reference.mix_pan(&src, span, gains[0], gains[1], &mut want_l, &mut want_r);
            for &isa in &fams[1..] {
                let it = with_isa(Interpolation::Sinc, isa);
                let (mut l, mut r) = (init.clone(), init.clone());
                it.mix_pan(&src, span, gains[0], gains[1], &mut l, &mut r);
                let ctx = format!("{isa:?} step {step} frames {frames}");
                assert_eq!(bits(&l), bits(&want_l), "left: {ctx}");
                assert_eq!(bits(&r), bits(&want_r), "right: {ctx}");
                compared += 1;
            }
        }
    }
    if fams.len() > 1 {
        assert_eq!(compared, 3 * steps.len() * (fams.len() - 1));
    }
}
