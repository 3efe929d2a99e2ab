# Sourced by queue.sh: the cargo-mutants test arguments for each file of src/
# (docs/mutants.md, "Tests per file").
IT="--cargo-arg=--test=it"
BOTH="--cargo-arg=--lib --cargo-arg=--test=it"
filters() {
  case "$1" in
    src/codec/container.rs) echo "$BOTH -- -- codec:: export::cli" ;;
    src/codec/*) echo "$BOTH -- -- codec::" ;;
    src/bundle/checksum.rs) echo "$BOTH -- -- bundle::checksum export::corrupt" ;;
    src/bundle/*) echo "$IT -- -- export::corrupt export::reexport export::stream export::scene capi::bundle" ;;
    # The tracer's only caller is the threaded export's timeline test.
    src/export/trace.rs) echo "$IT -- -- export::threads" ;;
    src/export/*) echo "$IT -- -- export::budget export::cli export::reexport export::corrupt export::scene export::render export::loose" ;;
    src/scene/bands.rs|src/scene/reverb.rs|src/scene/space.rs) echo "$BOTH -- -- scene::" ;;
    src/scene/*) echo "$IT -- -- scene::" ;;
    src/capi/control.rs|src/capi/guard.rs) echo "$BOTH -- -- capi::" ;;
    src/capi/*) echo "$IT -- -- capi::" ;;
    src/dsp/limiter.rs) echo "$BOTH -- -- limiter::disabled limiter::under_the limiter::output_does limiter::the_gain limiter::settings limiter::reset dsp::limiter" ;;
    src/render/*) echo "$IT -- -- sound:: params:: engine::timing engine::rank engine::the_engine_is_bit_identical_to_the_offline_render" ;;
    src/engine/voices.rs) echo "$BOTH -- -- engine::" ;;
    src/engine/*) echo "$IT -- -- engine::" ;;
    src/clip/encoded.rs|src/clip/reader.rs) echo "$BOTH -- -- clip:: wav:: resample:: export::stream" ;;
    # The two long streaming tests (corrupt payloads, long loops with random seeks)
    # take 60-300 s at load 10-14: kept for the streamed clip's files only.
    src/clip/*) echo "$BOTH -- -- clip:: wav:: resample:: export::stream --skip export::stream::corrupt_payloads --skip export::stream::long_loops" ;;
    src/program.rs) echo "$IT -- -- algorithms:: sound::" ;;
    src/behavior/crossfader/*) echo "$BOTH -- -- crossfader" ;;
    src/behavior/particles/*) echo "$BOTH -- -- particles" ;;
    src/behavior/flow/*) echo "$IT -- -- algorithms::flow" ;;
    src/behavior/burst/*) echo "$IT -- -- algorithms::burst" ;;
    src/behavior/cycle/*) echo "$IT -- -- algorithms::cycle" ;;
    src/behavior/compile.rs) echo "$IT -- -- algorithms:: hostile:: diagnostics:: wav::a_looped_wav" ;;
    # The algorithm trait's defaults (hold_trigger) act in the engine's stop path.
    src/behavior/algorithm.rs) echo "$IT -- -- algorithms:: hostile:: diagnostics:: engine::" ;;
    src/behavior/*) echo "$IT -- -- algorithms:: hostile:: diagnostics::" ;;
    src/param/*) echo "$BOTH -- -- param" ;;
    # The modules behind `internal! { mod … }` (stop 25: invisible to cargo-mutants
    # unless expand_internal.py writes the macro out in the scratch tree).
    src/synth/resonator/*) echo "$IT -- -- synth::modal synth::friction synth::stochastic synth::blast synth::stability" ;;
    src/synth/waveguide.rs) echo "$IT -- -- synth::combustion synth::blast" ;;
    src/synth/modal/*) echo "$IT -- -- synth::modal synth::contact" ;;
    src/synth/mass_spring/*) echo "$IT -- -- synth::mass_spring" ;;
    src/synth/patch.rs|src/synth/mod.rs|src/synth/field.rs|src/synth/filters.rs) echo "$IT -- -- synth::patch synth::settings synth::stability synth::alloc" ;;
    # A preset's fields are pinned byte for byte by the banks made from it.
    src/synth/stochastic.rs) echo "$IT -- -- synth::stochastic banks::committed" ;;
    src/synth/*) f=$(basename "$1" .rs); echo "$IT -- -- synth::$f" ;;
    src/author/*) echo "$BOTH -- -- author" ;;
    src/picture/*) echo "$BOTH -- -- picture cli::author" ;;
    # The live output (`play`'s `live` module, `reload.rs`) is built only with the
    # `playback` feature; its tests are the playback binary's (cpal into ALSA's file
    # plugin), as in CI.
    src/cli/play.rs|src/cli/reload.rs|src/playback/*) echo "--cargo-arg=--features=playback --cargo-arg=--test=playback $IT -- -- cli::play cli::author devices:: live::" ;;
    # The command line's tests live beside what each command does (stop 26: four
    # mutants missed under `cli::` alone were caught by these): `inspect`'s loudness
    # line (sound::inspect_prints_loudness), `synth`'s clipping warning (hostile::),
    # `--ceiling`/`--no-limiter` (limiter::render), a bundle's scene (export::scene).
    src/cli/*|src/main.rs) echo "$IT -- -- cli:: export::cli export::scene scene::cli sound::inspect limiter::render hostile::" ;;
    src/quality.rs) echo "$IT -- -- sound:: synth::settings" ;;
    src/interp/*) echo "$BOTH -- -- interp resample:: sound::" ;;
    src/dsp/*) echo "$BOTH -- -- dsp:: sound::" ;;
    # Its callers: the crossfader (alignment, `auto` law) and, since stop 24, the
    # export's encoder (`par_map_costliest_first`), which the crossfader filter missed.
    src/parallel.rs) echo "$BOTH -- -- crossfader export::threads" ;;
    src/sink/*) echo "$IT -- -- cli::render cli::atomic hostile::" ;;
    *) echo "$IT" ;;
  esac
}
