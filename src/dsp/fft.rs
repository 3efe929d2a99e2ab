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
