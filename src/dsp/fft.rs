//! The crate's one FFT: pictures draw spectra with it, and the crossfader's `auto`
//! law measures its layers' band powers with it at compile time.

/// An FFT of one length with its twiddle factors computed once: a caller that
/// transforms many frames (Welch's method over a whole loop) pays the `sin_cos`
/// once per length, not once per frame.
pub struct Fft {
    n: usize,
    /// Each stage's twiddles in turn (stage of span `len`: `len / 2` of them).
    twiddles: Vec<(f64, f64)>,
}

impl Fft {
    /// The plan for length `n` (a power of two).
    pub fn new(n: usize) -> Self {
        debug_assert!(n.is_power_of_two(), "FFT length {n} is not a power of two");
        let mut twiddles = Vec::with_capacity(n);
        let mut len = 2;
        while len <= n {
            let ang = -2.0 * std::f64::consts::PI / len as f64;
            twiddles.extend((0..len / 2).map(|k| (ang * k as f64).sin_cos()));
            len <<= 1;
        }
        Self { n, twiddles }
    }

    /// In-place complex FFT of `re`/`im` (each of the plan's length).
    pub fn run(&self, re: &mut [f64], im: &mut [f64]) {
        let n = self.n;
        debug_assert!(
            re.len() == n && im.len() == n,
            "FFT buffers are not {n} long"
        );
        let mut j = 0;
        for i in 1..n {
            let mut bit = n >> 1;
            while j & bit != 0 {
                j ^= bit;
                bit >>= 1;
            }
            j |= bit;
            if i < j {
                re.swap(i, j);
                im.swap(i, j);
            }
        }
        let mut len = 2;
        let mut at = 0;
        while len <= n {
            let twiddles = &self.twiddles[at..at + len / 2];
            for start in (0..n).step_by(len) {
                for (k, &(s, c)) in twiddles.iter().enumerate() {
                    let (a, b) = (start + k, start + k + len / 2);
                    let tr = re[b] * c - im[b] * s;
                    let ti = re[b] * s + im[b] * c;
                    re[b] = re[a] - tr;
                    im[b] = im[a] - ti;
                    re[a] += tr;
                    im[a] += ti;
                }
            }
            at += len / 2;
            len <<= 1;
        }
    }
}

/// In-place complex FFT of `re`/`im` (length a power of two).
pub fn fft(re: &mut [f64], im: &mut [f64]) {
    Fft::new(re.len()).run(re, im);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The transform is the DFT `X[k] = Σ x[n]·e^(−2πi·kn/N)` (the sign the band
    /// analysis and the pictures read frequencies by), computed term by term, for
    /// every length from 1 to 512 on a complex input with no symmetry (a real or
    /// symmetric one would hide a wrong sign in the imaginary parts).
    #[test]
    fn it_is_the_dft_term_by_term() {
        for bits in 0..=9 {
            let n = 1usize << bits;
            let x: Vec<(f64, f64)> = (0..n)
                .map(|i| {
                    let t = i as f64;
                    (
                        (0.7 * t + 0.3).sin() + 0.1 * t / n as f64,
                        (1.3 * t).cos() - 0.2,
                    )
                })
                .collect();
            let (mut re, mut im): (Vec<f64>, Vec<f64>) = x.iter().copied().unzip();
            Fft::new(n).run(&mut re, &mut im);
            let mut worst = 0.0f64;
            for k in 0..n {
                let (mut sr, mut si) = (0.0, 0.0);
                for (j, &(a, b)) in x.iter().enumerate() {
                    let ang = -2.0 * std::f64::consts::PI * ((k * j) % n) as f64 / n as f64;
                    let (s, c) = ang.sin_cos();
                    sr += a * c - b * s;
                    si += a * s + b * c;
                }
                worst = worst.max((re[k] - sr).hypot(im[k] - si));
            }
            assert!(
                worst < 1e-10 * n as f64,
                "n = {n}: off the DFT by {worst:e}"
            );
        }
    }

    /// A complex exponential at bin 5 of 64 is all in bin 5 (magnitude N), and
    /// `fft` is the plan's transform.
    #[test]
    fn a_tone_on_a_bin_lands_in_that_bin() {
        let n = 64;
        let w = 2.0 * std::f64::consts::PI * 5.0 / n as f64;
        let mut re: Vec<f64> = (0..n).map(|i| (w * i as f64).cos()).collect();
        let mut im: Vec<f64> = (0..n).map(|i| (w * i as f64).sin()).collect();
        fft(&mut re, &mut im);
        for k in 0..n {
            let mag = re[k].hypot(im[k]);
            let want = if k == 5 { n as f64 } else { 0.0 };
            assert!(
                (mag - want).abs() < 1e-9,
                "bin {k}: |X| = {mag}, want {want}"
            );
        }
    }
}
