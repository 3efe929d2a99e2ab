//! `animaudio edit`: change one field of a behaviour or patch, keeping the file's
//! comments and layout; refused (file untouched) when the result would be invalid.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};

use animaudio::author::{edit_source, unified_diff, write_atomic, AuthorError, Edit, FileKind};

pub(crate) const AFTER_HELP: &str = "\
Edits (paths as diagnostics write them; entries count from 0):
  set PATH VALUE              set crossfader.law equal-gain
                              set parameters.rpm.max 8000
                              set crossfader.layer[2].gain_db -3
  add TABLE KEY=VALUE...      add layer clip=engine_on_8000 key=8000 set=on
  remove TABLE N              remove layer 3
  remove PATH                 remove crossfader.filter_q
  param add NAME --min A --max B --default C [--smoothing-ms S] [--values a,b]
                              param add speed --min 0 --max 4 --default 1
  param remove NAME

Examples:
  animaudio edit behaviors/car_engine.toml set crossfader.law equal-gain
  animaudio edit --dry-run behaviors/car_engine.toml remove layer 3";

#[derive(clap::Args)]
#[command(after_help = AFTER_HELP)]
pub(crate) struct EditArgs {
    /// Print the change as a diff; leave the file as it is.
    #[arg(long)]
    dry_run: bool,
    /// The behaviour or patch file.
    file: PathBuf,
    /// The edit (see below).
    #[arg(
        required = true,
        trailing_var_arg = true,
        allow_hyphen_values = true,
        value_name = "EDIT"
    )]
    words: Vec<String>,
}

pub(crate) fn run(a: &EditArgs) -> Result<ExitCode> {
    let mut dry_run = a.dry_run;
    let words: Vec<&str> = a
        .words
        .iter()
        .map(String::as_str)
        .filter(|w| {
            let flag = *w == "--dry-run";
            dry_run |= flag;
            !flag
        })
        .collect();
    let edit = Edit::parse(&words)?;
    let source = animaudio::read_source(&a.file)
        .with_context(|| format!("{}: cannot read", a.file.display()))?;
    let kind = FileKind::of(&source);
    let text = match edit_source(&source, &a.file, kind, &[edit]) {
        Ok(t) => t,
        Err(AuthorError::Invalid(d)) => {
            for d in &d {
                eprintln!("{d}");
            }
            eprintln!(
                "edit refused: it would make {} invalid; the file is unchanged",
                a.file.display()
            );
            return Ok(ExitCode::FAILURE);
        }
        Err(e) => return Err(e.into()),
    };
    if text == source {
        eprintln!("{}: no change", a.file.display());
    }
    if dry_run {
        print!(
            "{}",
            unified_diff(&source, &text, &a.file.display().to_string())
        );
        return Ok(ExitCode::SUCCESS);
    }
    if text != source {
        write_atomic(&a.file, &text)?;
    }
    Ok(ExitCode::SUCCESS)
}
