//! Measurement code shared by the benchmark binaries and the accuracy report
//! (`report`): what each component's tiers cost and how far they are from their
//! reference.

pub mod interp;
pub mod mass_spring;
pub mod synth;
