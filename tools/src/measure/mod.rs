//! Measurement code shared by the benchmark binaries and the accuracy report
//! (`report`): what each component's tiers cost and how far they are from their
//! reference.

pub mod codec;
pub mod interp;
pub mod mass_spring;
pub mod scene;
pub mod synth;

/// This thread's CPU time in seconds: time the scheduler gave to other processes on a
/// shared machine is not counted, so it is the fairer clock for a benchmark there.
pub fn thread_cpu() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes one timespec through a valid pointer.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}
