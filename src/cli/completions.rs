//! `animaudio completions`: shell completion scripts (clap_complete).

use std::process::ExitCode;

use anyhow::Result;

pub(crate) const AFTER_HELP: &str = "\
Examples:
  animaudio completions bash > ~/.local/share/bash-completion/completions/animaudio
  animaudio completions zsh > ~/.zfunc/_animaudio
  animaudio completions fish > ~/.config/fish/completions/animaudio.fish";

pub(crate) fn run(shell: clap_complete::Shell, mut command: clap::Command) -> Result<ExitCode> {
    clap_complete::generate(shell, &mut command, "animaudio", &mut std::io::stdout());
    Ok(ExitCode::SUCCESS)
}
