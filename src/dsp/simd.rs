//! The one place that knows which SIMD kernel families this CPU runs.
//!
//! The interpolators (`crate::interp`) and the resonator bank
//! (`crate::synth::resonator`) each have a scalar reference and AVX2 / AVX-512F kernels
//! that give bit-identical results. Which family runs is an [`Isa`], chosen at
//! construction: [`Isa::detect`] for the fastest this CPU supports, or
//! [`Isa::from_name`] for a named one (tests and benchmarks). The CPU is probed once
//! per process and the answer cached, so both are cheap (one relaxed atomic load).
//!
//! Names are the ones the `with_backend` constructors and `backend()` accessors use:
//! `"scalar"`, `"avx2"`, `"avx512f"`.

use std::sync::atomic::{AtomicU8, Ordering};

/// A kernel family. Ordered by capability: a CPU that runs one runs every lesser one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum Isa {
    /// The scalar reference kernels; runs everywhere.
    Scalar,
    /// AVX2 with FMA (every AVX2 CPU has it; the sinc band kernels use it): 8 f32 lanes
    /// per vector.
    #[cfg(target_arch = "x86_64")]
    Avx2,
    /// AVX-512F (with AVX2): 16 f32 lanes per vector.
    #[cfg(target_arch = "x86_64")]
    Avx512,
}

/// Every family, in capability order.
const ALL: &[Isa] = &[
    Isa::Scalar,
    #[cfg(target_arch = "x86_64")]
    Isa::Avx2,
    #[cfg(target_arch = "x86_64")]
    Isa::Avx512,
];

/// The cached result of [`probe`]: `0` until the first query, then the index in
/// [`ALL`] plus one.
static DETECTED: AtomicU8 = AtomicU8::new(0);

/// Ask the CPU which families it runs (the best one).
fn probe() -> Isa {
    #[cfg(target_arch = "x86_64")]
    {
        if is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma") {
            if is_x86_feature_detected!("avx512f") {
                return Isa::Avx512;
            }
            return Isa::Avx2;
        }
    }
    Isa::Scalar
}

impl Isa {
    /// The fastest family this CPU runs. Probes the CPU on the first call in the
    /// process; later calls read the cached answer.
    pub(crate) fn detect() -> Self {
        match DETECTED.load(Ordering::Relaxed) {
            0 => {
                // Racing first calls probe twice and store the same value: harmless.
                let isa = probe();
                let code = ALL.iter().position(|&i| i == isa).map_or(0, |p| p + 1);
                DETECTED.store(code as u8, Ordering::Relaxed);
                isa
            }
            code => ALL[usize::from(code) - 1],
        }
    }

    /// `true` if this CPU runs the family.
    pub(crate) fn is_supported(self) -> bool {
        self <= Self::detect()
    }

    /// The family named `name` (`"scalar"`, `"avx2"` or `"avx512f"`), or `None` if the
    /// name is unknown, or the family is not in this build or not on this CPU.
    pub(crate) fn from_name(name: &str) -> Option<Self> {
        ALL.iter()
            .copied()
            .find(|isa| isa.name() == name)
            .filter(|isa| isa.is_supported())
    }

    /// The family's name, as [`from_name`](Self::from_name) parses it.
    pub(crate) fn name(self) -> &'static str {
        match self {
            Isa::Scalar => "scalar",
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => "avx2",
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => "avx512f",
        }
    }

    /// Every family this CPU runs, the scalar reference first.
    #[cfg(test)]
    pub(crate) fn supported() -> impl Iterator<Item = Self> {
        ALL.iter().copied().filter(|isa| isa.is_supported())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_for_every_supported_family() {
        for isa in Isa::supported() {
            assert_eq!(Isa::from_name(isa.name()), Some(isa));
        }
        assert_eq!(Isa::from_name("scalar"), Some(Isa::Scalar));
        assert_eq!(Isa::from_name("neon-ish"), None);
        assert_eq!(Isa::from_name("AVX2"), None);
    }

    #[test]
    fn detection_is_cached_and_agrees_with_the_cpu() {
        let first = Isa::detect();
        assert_eq!(Isa::detect(), first);
        assert_eq!(first, probe());
        assert_eq!(Isa::supported().last(), Some(first));
        assert!(Isa::Scalar.is_supported());
    }
}
