//! Export and bundles, as a game and a sound designer see them: a render from a
//! bundle sounds like the render from source within its codec's SNR on every
//! platform; an over-budget export says what is largest and what would fit (or
//! what it degraded); a damaged bundle is refused with a message naming it and
//! what is wrong; re-exporting unchanged inputs touches nothing; the command line
//! writes every platform and `inspect` lists a bundle's budget per behaviour; a
//! scene exports with its behaviours and plays from the bundle.

mod budget;
mod cli;
mod corrupt;
mod fuzz;
mod loose;
mod reexport;
mod render;
mod scene;
mod stream;
mod threads;

use std::path::PathBuf;

use animaudio::export::{export, ExportOptions, ExportReport};
use animaudio::platform::Platform;

use super::fixtures;
use super::util::TempDir;

/// The fixture behaviours (crossfader, burst, flow, cycle over small clips) written
/// into `dir`: their paths.
pub fn fixture_behaviours(dir: &TempDir) -> Vec<PathBuf> {
    fixtures::write_behaviours(dir)
}

/// Export `behaviours` for `platform` into `dir/out`.
pub fn export_to(dir: &TempDir, behaviours: &[PathBuf], platform: &Platform) -> ExportReport {
    export(
        behaviours,
        platform,
        &dir.path("out"),
        &ExportOptions::default(),
        &|_, _, _| {},
    )
    .unwrap_or_else(|e| panic!("{e}"))
}
