//! `animaudio new`: a commented behaviour from a folder of clips, or a patch.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::Subcommand;

use animaudio::author::{new_behavior, new_patch, write_new, NewBehavior};
use animaudio::behavior::AlgorithmKind;

#[derive(clap::Args)]
pub(crate) struct Common {
    /// The behaviour's name: the file is DIR/NAME.toml.
    name: String,
    /// A folder of WAV clips to build it from. The names say what they are:
    /// engine_on_3000.wav is a layer keyed 3000 in set `on`, gravel_03.wav a clip
    /// of group `gravel` (a pool, or a switch value; a burst's groups named `body`
    /// and `tail` take those roles); loops come from smpl chunks.
    /// Without it, a commented skeleton to fill in.
    #[arg(long, value_name = "DIR")]
    clips: Option<PathBuf>,
    /// The folder to write to.
    #[arg(long, default_value = "behaviors")]
    dir: PathBuf,
    /// Overwrite an existing file.
    #[arg(long)]
    force: bool,
    /// Print the file instead of writing it.
    #[arg(long)]
    print: bool,
}

const EXAMPLES: &str = "\
Examples:
  animaudio new crossfader engine --clips samples/car_engine
  animaudio new cycle steps --clips samples/footsteps
  animaudio new burst glass            (a commented skeleton)
  animaudio new patch modal bell       (samples/synth/bell.toml)

A scene is written by hand (scenes/street.toml is one; `animaudio schema scene`
gives its fields for an editor);
`animaudio validate` and `animaudio inspect` check it.";

#[derive(Subcommand)]
pub(crate) enum NewCommand {
    /// A crossfader: looped layers keyed on a parameter (engines, wind, crowds).
    #[command(after_help = EXAMPLES)]
    Crossfader(Common),
    /// A burst: one-shots of many particles (explosions, shattering glass).
    #[command(after_help = EXAMPLES)]
    Burst(Common),
    /// A flow: particles arriving at random (forests, rain, cities).
    #[command(after_help = EXAMPLES)]
    Flow(Common),
    /// A cycle: events at a rate (footsteps, gunfire), a set per surface.
    #[command(after_help = EXAMPLES)]
    Cycle(Common),
    /// A physical-modelling patch with its model's defaults, each commented.
    #[command(after_help = EXAMPLES)]
    Patch {
        /// modal, string, mass-spring, stochastic, friction, wind, combustion,
        /// blast or bird.
        model: String,
        /// The patch's name: the file is DIR/NAME.toml.
        name: String,
        /// The folder to write to.
        #[arg(long, default_value = "samples/synth")]
        dir: PathBuf,
        /// Overwrite an existing file.
        #[arg(long)]
        force: bool,
        /// Print the file instead of writing it.
        #[arg(long)]
        print: bool,
    },
}

fn done(path: &std::path::Path, text: &str, force: bool, print: bool) -> Result<ExitCode> {
    if print {
        print!("{text}");
    } else {
        write_new(path, text, force)?;
        eprintln!("wrote {}", path.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// A name becomes a file name: a plain word, no folders.
fn plain(name: &str) -> Result<()> {
    let ok = !name.is_empty()
        && name != "."
        && name != ".."
        && !name.contains(['/', '\\'])
        && !name.chars().any(char::is_control);
    if !ok {
        anyhow::bail!("NAME {name:?} must be a plain name (no folders; use --dir for where)");
    }
    Ok(())
}

pub(crate) fn run(cmd: &NewCommand) -> Result<ExitCode> {
    let (algorithm, c) = match cmd {
        NewCommand::Crossfader(c) => (AlgorithmKind::Crossfader, c),
        NewCommand::Burst(c) => (AlgorithmKind::Burst, c),
        NewCommand::Flow(c) => (AlgorithmKind::Flow, c),
        NewCommand::Cycle(c) => (AlgorithmKind::Cycle, c),
        NewCommand::Patch {
            model,
            name,
            dir,
            force,
            print,
        } => {
            plain(name)?;
            let path = dir.join(format!("{name}.toml"));
            let text = new_patch(model, name, &path)?;
            return done(&path, &text, *force, *print);
        }
    };
    plain(&c.name)?;
    let path = c.dir.join(format!("{}.toml", c.name));
    if path.exists() && !c.force && !c.print {
        anyhow::bail!(
            "{}: already exists (choose another name, or pass --force)",
            path.display()
        );
    }
    // The check resolves the bank from the file's folder, so the folder must exist.
    if !c.print {
        std::fs::create_dir_all(&c.dir).map_err(|e| anyhow::anyhow!("{}: {e}", c.dir.display()))?;
    }
    let text = new_behavior(&NewBehavior {
        algorithm,
        name: c.name.clone(),
        path: path.clone(),
        clips: c.clips.clone(),
    })?;
    done(&path, &text, c.force, c.print)
}
