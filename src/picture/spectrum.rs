//! Short-time spectra: a Hann-windowed magnitude in dB over the crate's one FFT
//! (`dsp::fft`, re-exported here). Public with `internals`, so tests measure
//! spectra with the FFT the pictures and the crossfader's `auto` law use.

pub use crate::dsp::fft::fft;

/// Magnitudes in dBFS (a full-scale sine reads about 0 dB) of the first
/// `frame.len() / 2` bins of a Hann-windowed frame (length a power of two).
pub fn magnitude_db(frame: &[f32]) -> Vec<f64> {
    let n = frame.len();
    let mut re: Vec<f64> = frame
        .iter()
        .enumerate()
        .map(|(i, &x)| {
            let w = 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / n as f64).cos();
            f64::from(x) * w
        })
        .collect();
    let mut im = vec![0.0; n];
    fft(&mut re, &mut im);
    // A Hann window's coherent gain is 1/2: a unit sine peaks at n/4.
    let scale = 4.0 / n as f64;
    (0..n / 2)
        .map(|k| 20.0 * ((re[k].hypot(im[k]) * scale).max(1e-12)).log10())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sine_peaks_in_its_bin_at_full_scale() {
        let n = 1024;
        let frame: Vec<f32> = (0..n)
            .map(|i| (2.0 * std::f64::consts::PI * 64.0 * i as f64 / n as f64).sin() as f32)
            .collect();
        let db = magnitude_db(&frame);
        let peak = (0..db.len())
            .max_by(|&a, &b| db[a].total_cmp(&db[b]))
            .unwrap();
        assert_eq!(peak, 64);
        assert!(db[64].abs() < 0.1, "{}", db[64]);
        assert!(db[200] < -100.0, "{}", db[200]);
    }
}
