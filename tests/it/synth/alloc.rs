//! Every synth model's per-sample path allocates nothing: rendering twice as long
//! makes no more allocator calls than the doubling of one output buffer can
//! explain. Black-box, through `Model::render`, so it holds whatever a model's
//! running state looks like inside: an allocation per sample adds 48 000 calls a
//! second, one per block of 64 frames 750 (over the 0.2 s more rendered here: 9 600
//! and 150), where a buffer that grows by doubling
//! adds one (or two, counting the free of the old block).
//!
//! The models whose running state is public (modal, friction, stochastic, wind)
//! also have a direct `process` proof in their own modules.

use crate::alloc_guard::allocations;

use animaudio::synth::{Model, SynthRng};
use animaudio::Quality;
use rand::SeedableRng;

use animaudio::synth::{
    bird, blast, combustion, friction, mass_spring, modal, stochastic, string, wind,
};

use super::ctx;

/// Allocator calls a render may add per doubling of its length: a reallocation
/// of a growing output (and, for a model that builds one more buffer the same
/// way, a second), as alloc, realloc or dealloc.
const PER_DOUBLING: usize = 4;

/// (allocator calls, samples) of rendering `model` for `seconds` at `quality`.
fn measure(model: &dyn Model, quality: Quality, seconds: f64) -> (usize, usize) {
    let c = ctx(quality, seconds);
    let mut rng = SynthRng::seed_from_u64(5);
    let mut samples = 0;
    let n = allocations(|| {
        let takes = model.render(&c, &mut rng).expect("renders");
        samples = takes
            .iter()
            .map(|t| t.clip.channels.iter().map(Vec::len).sum::<usize>())
            .sum();
        drop(takes);
    });
    (n, samples)
}

fn check(name: &str, model: &dyn Model) {
    for q in [Quality::Draft, Quality::Game, Quality::Reference] {
        let (short, short_len) = measure(model, q, 0.2);
        let (long, long_len) = measure(model, q, 0.4);
        println!(
            "{name} {q:?}: {short} allocator calls for {short_len} samples, {long} for {long_len}"
        );
        // The longer render really renders more: a model that stops early (gone
        // silent) would prove nothing here.
        assert!(
            long_len as f64 >= 1.9 * short_len as f64,
            "{name} {q:?}: {long_len} samples vs {short_len}: not rendered to the end"
        );
        assert!(
            long <= short + PER_DOUBLING,
            "{name} {q:?}: {short} allocator calls for 0.2 s, {long} for 0.4 s: the per-sample \
             path allocates"
        );
    }
}

#[test]
fn string_voice_never_allocates() {
    let s = string::Settings {
        decay_s: 20.0,
        ..Default::default()
    };
    check("string", &s);
}

#[test]
fn bird_voice_never_allocates() {
    check("bird", &bird::Settings::default());
}

#[test]
fn blast_voice_never_allocates() {
    check("blast", &blast::Settings::default());
}

#[test]
fn mass_spring_voice_never_allocates() {
    check("mass-spring", &mass_spring::Settings::default());
}

#[test]
fn combustion_voice_never_allocates() {
    check("combustion", &combustion::Settings::default());
}

#[test]
fn stochastic_voice_never_allocates() {
    check("stochastic", &stochastic::Settings::default());
}

#[test]
fn friction_voice_never_allocates() {
    check("friction", &friction::Settings::default());
}

#[test]
fn wind_voice_never_allocates() {
    check("wind", &wind::Settings::default());
}

#[test]
fn modal_voice_never_allocates() {
    check("modal", &modal::Settings::default());
}
