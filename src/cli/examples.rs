//! The examples at the end of each subcommand's `--help`.

pub(crate) const RENDER: &str = "\
Examples:
  animaudio render behaviors/car_engine.toml -o engine.wav --seconds 8 \\
      --param rpm=800..7000 --param load=0:1,4:0
  animaudio render behaviors/explosion.toml -o boom.wav --seconds 3 --trigger 0.2:1 --seed 7
  animaudio render behaviors/footsteps.toml -o steps.wav --param speed=1.4 --param surface=gravel
  animaudio render behaviors/car_engine.toml -o sweep.wav --param rpm=800..7000 --png sweep.png
  animaudio render scenes/street.toml -o street.wav --seconds 12
  animaudio render scenes/street.toml -o pass.wav --seconds 4 \\
      --emitter 'car.position=0:-60,0.5,-4;4:60,0.5,-4' --param rain.intensity=0.9";

pub(crate) const PLAY: &str = "\
Examples:
  animaudio play behaviors/car_engine.toml
  animaudio play behaviors/rain.toml --seconds 30 --param intensity=0..1
  animaudio play scenes/street.toml --seconds 12";

pub(crate) const VALIDATE: &str = "\
Examples:
  animaudio validate behaviors/*.toml
  animaudio validate samples/synth/glass_break.toml";

pub(crate) const SYNTH: &str = "\
Examples:
  animaudio synth samples/synth/glass_break.toml -o glass.wav
  animaudio synth samples/synth/step_gravel.toml -o gravel.wav --variations 8 --seed 3";

pub(crate) const INSPECT: &str = "\
Examples:
  animaudio inspect samples/car_engine/engine_on_3000.wav
  animaudio inspect behaviors/car_engine.toml
  animaudio inspect samples/synth/bridge_creak.toml
  animaudio inspect behaviors/car_engine.toml --png gains.png
  animaudio inspect scenes/street.toml";

pub(crate) const EXPORT: &str = "\
Examples:
  animaudio export behaviors/*.toml --platform ps2 -o build/ps2
  animaudio export behaviors/*.toml --platform all -o build
  animaudio export behaviors/rain.toml --platform gamecube -o build/gc --loose
  animaudio inspect build/ps2/animaudio.bundle
  animaudio render build/ps2/animaudio.bundle --pick car_engine -o engine.wav --param rpm=800..7000";
