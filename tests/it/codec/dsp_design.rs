//! DSP-ADPCM's coefficient design: the eight predictor pairs a GameCube decoder
//! reads from the header are least-squares predictors of the clip's frames, so the
//! noise a listener hears is the 4-bit quantiser's on what prediction leaves.

use animaudio::codec::{self, Codec, EncodeOptions};

/// One second of `x[n] = c1·x[n−1] + c2·x[n−2] + e[n]`, e uniform noise of ±`amp`
/// (a noise-driven resonance: poles at radius √−c2).
fn ar2(c1: f64, c2: f64, amp: f64, seed: u64) -> Vec<f32> {
    let mut state = seed;
    let (mut x1, mut x2) = (0.0f64, 0.0f64);
    (0..48_000)
        .map(|_| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let e = amp * (2.0 * (state >> 11) as f64 / (1u64 << 53) as f64 - 1.0);
            let x = c1 * x1 + c2 * x2 + e;
            (x2, x1) = (x1, x);
            x as f32
        })
        .collect()
}

#[test]
fn the_noise_is_the_quantisers_on_what_prediction_leaves() {
    // Noise-driven resonances, from a sharp 500 Hz one to a broad one at 6 kHz. Their
    // generating predictor leaves only the driving noise, a prediction gain
    // `G = (1 − c2) / ((1 + c2)·((1 − c2)² − c1²))` (the AR(2) variance over the
    // noise's). A 16-level quantiser with its scale fitted per 14-sample frame then
    // adds ~20 dB (an optimal uniform 16-level quantiser of a Gaussian gives 20.2 dB):
    // measured 22.3–23.4 dB above G here. A design that misses the predictor (c2
    // pinned at the stability limit ±0.998, say) leaves 16–19 dB; the bound is 21.
    for (r, f, amp) in [
        (0.99f64, 500.0f64, 0.004),
        (0.95, 1000.0, 0.017),
        (0.8, 3000.0, 0.1),
        (0.3, 6000.0, 0.3),
    ] {
        let theta = std::f64::consts::TAU * f / 48_000.0;
        let (c1, c2) = (2.0 * r * theta.cos(), -r * r);
        let x = ar2(c1, c2, amp, 5);
        assert!(x.iter().all(|v| v.abs() < 1.0), "r {r} {f} Hz clips");
        let enc = codec::encode(
            Codec::DspAdpcm,
            &[&x],
            48_000,
            None,
            &EncodeOptions::default(),
        )
        .unwrap();
        let pcm: Vec<i16> = x
            .iter()
            .map(|v| (v * 32768.0).round().clamp(-32768.0, 32767.0) as i16)
            .collect();
        let snr = codec::snr_db(&pcm, &codec::decode_all_i16(&enc)[0]);
        let gain_db = 10.0 * ((1.0 - c2) / ((1.0 + c2) * ((1.0 - c2).powi(2) - c1 * c1))).log10();
        assert!(
            snr >= gain_db + 21.0,
            "r {r} {f} Hz: SNR {snr:.2} dB over a prediction gain of {gain_db:.2} dB; header pairs {:?}",
            enc.extra.dsp[0].coefs
        );
    }
}
