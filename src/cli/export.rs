//! `animaudio export`: behaviours (and scenes) into one bundle per platform.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};

use animaudio::export::{export, ExportOptions};
use animaudio::platform::Platform;

#[derive(clap::Args)]
pub(crate) struct ExportArgs {
    /// Behaviour files (.toml), or scene files (their emitters' behaviours are
    /// exported with them, each once, and the scene is packed too).
    #[arg(required = true)]
    behaviours: Vec<PathBuf>,
    /// Platform profile: pc, ps2, xbox, gamecube, mobile, the stem of a file in
    /// --platforms, or `all` (every one, each into its own folder under -o).
    #[arg(long)]
    platform: String,
    /// Output folder (it receives animaudio.bundle; with --platform all, one
    /// folder per platform inside it).
    #[arg(short, long)]
    output: PathBuf,
    /// Also write every clip in its platform's own format (.vag, .dsp, Xbox, IMA
    /// or PCM WAV) under loose/.
    #[arg(long)]
    loose: bool,
    /// Folder of platform profile files (NAME.toml; one named like a built-in
    /// profile replaces it).
    #[arg(long, default_value = "platforms")]
    platforms: PathBuf,
    /// Encoding threads (default: one per core).
    #[arg(long, default_value_t = 0)]
    threads: usize,
}

pub(crate) fn run(a: &ExportArgs) -> Result<ExitCode> {
    let (platforms, per_folder) = if a.platform == "all" {
        (Platform::all(&a.platforms)?, true)
    } else {
        (vec![Platform::find(&a.platform, &a.platforms)?], false)
    };
    let opts = ExportOptions {
        loose: a.loose,
        threads: a.threads,
        ..ExportOptions::default()
    };
    // A bar only where someone watches.
    let bar = std::io::stderr().is_terminal().then(|| {
        let b = indicatif::ProgressBar::new(0);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{prefix:>9} [{bar:40}] {pos}/{len} clips {eta}",
            )
            .expect("static template")
            .progress_chars("=> "),
        );
        b
    });
    let progress = |platform: &str, done: usize, total: usize| {
        if let Some(b) = &bar {
            if done == 0 {
                b.set_prefix(platform.to_owned());
                b.set_length(total as u64);
            }
            b.set_position(done as u64);
        }
    };
    for p in &platforms {
        let dir = if per_folder {
            a.output.join(&p.name)
        } else {
            a.output.clone()
        };
        let report = export(&a.behaviours, p, &dir, &opts, &progress)
            .with_context(|| format!("export for {}", p.name))?;
        let state = if report.written {
            "written"
        } else {
            "up to date"
        };
        let line = format!(
            "{}: {} ({state}), {} clips, {} of {} bytes ({:.1}%)",
            p.name,
            report.bundle.display(),
            report.clips,
            report.memory_bytes,
            report.usable_bytes,
            100.0 * report.memory_bytes as f64 / report.usable_bytes.max(1) as f64
        );
        match &bar {
            Some(b) => b.println(line),
            None => println!("{line}"),
        }
        for d in &report.degraded {
            println!("  degraded: {d}");
        }
        if a.loose {
            println!("  loose files written: {}", report.loose_written);
        }
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    Ok(ExitCode::SUCCESS)
}
