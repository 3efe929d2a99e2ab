import os
MUT = os.environ.get('MUT', '/tmp/mut')
# Reproducible stratified sample (docs/mutants.md): for each file of `cargo mutants
# --list` > $MUT/list.txt (in list order), round 1 takes the mutant at 0-based index
# n//2 (one per file); round 2 the ones at n//4 and 3n//4 of files with >= 60 mutants.
# Prints file, n, index, name (tab-separated) in risk order, for queue.sh.
import collections, sys
lst = [l.rstrip('\n') for l in open(MUT + '/list.txt')]
by = collections.OrderedDict()
for l in lst:
    f = l.split(':', 1)[0]
    by.setdefault(f, []).append(l)
done = set("""src/sink/wav.rs src/engine/command.rs src/engine/event.rs src/scene/distance.rs
src/platform/mod.rs src/scene/doppler.rs src/dsp/loudness.rs src/diagnostic.rs src/bundle/format.rs
src/synth/string.rs src/synth/modal/contact.rs src/codec/decoder.rs src/scene/pan.rs""".split())
# Round 1 of stop 23 (docs/mutants.md, "This run"): not sampled again by stop 24.
done |= set("""src/bundle/checksum.rs src/bundle/mod.rs src/bundle/store.rs src/capi/bundle.rs
src/capi/control.rs src/capi/guard.rs src/capi/renderer.rs src/codec/container.rs src/codec/dsp_adpcm.rs
src/codec/frame_search.rs src/codec/ima.rs src/codec/loop_points.rs src/codec/mod.rs src/codec/pcm16.rs
src/codec/ps_adpcm.rs src/codec/resample_loop.rs src/codec/xbox.rs src/dsp/limiter.rs src/export/budget.rs
src/export/loose.rs src/export/mod.rs src/export/record.rs src/render/instance.rs src/scene/air.rs
src/scene/bands.rs src/scene/compile.rs src/scene/file.rs src/scene/mod.rs src/scene/occlusion.rs
src/scene/offline.rs src/scene/reverb.rs src/scene/running.rs src/scene/space.rs""".split())
# Round 1 of stop 24: not sampled again by the next run.
done |= set("""src/behavior/algorithm.rs src/behavior/burst/mod.rs src/behavior/compile.rs
src/behavior/crossfader/mod.rs src/behavior/cycle/mod.rs src/behavior/mod.rs src/clip/bank.rs
src/clip/encoded.rs src/clip/mod.rs src/clip/playback.rs src/clip/reader.rs src/clip/resample.rs
src/clip/wav.rs src/clip/wav_encode.rs src/dsp/filter.rs src/dsp/random.rs src/dsp/simd.rs
src/dsp/window.rs src/engine/control.rs src/engine/renderer.rs src/engine/voices.rs src/parallel.rs
src/program.rs src/render/offline.rs src/render/scenario.rs src/render/sink.rs""".split())
# Stop 25 (round 1's rest, and the internal! files it found): not sampled again;
# interp/mod.rs and codec/baseline.rs are not in it: their picks did not compile.
done |= set("""src/interp/scalar.rs src/interp/sinc.rs src/interp/x86.rs
src/synth/resonator/mod.rs src/synth/resonator/scalar.rs src/synth/resonator/x86.rs
src/synth/waveguide.rs src/picture/spectrum.rs src/export/trace.rs src/behavior/flow/mod.rs
src/behavior/crossfader/program.rs src/codec/ima/mod.rs src/codec/ima/bounds.rs src/codec/ima/trellis.rs
src/behavior/particles/mod.rs src/behavior/validate.rs src/behavior/burst/program.rs
src/behavior/burst/settings.rs src/behavior/burst/state.rs src/behavior/crossfader/align.rs
src/behavior/crossfader/bands.rs src/behavior/crossfader/settings.rs src/behavior/crossfader/state.rs
src/behavior/cycle/program.rs src/behavior/cycle/settings.rs src/behavior/cycle/state.rs
src/behavior/flow/bed.rs src/behavior/flow/program.rs src/behavior/flow/settings.rs
src/behavior/flow/state.rs src/behavior/particles/scheduler.rs src/param/mod.rs src/param/automation.rs
src/param/curve.rs src/param/exact.rs""".split())
# band_eq.rs was the run-time half of bands.rs when stop 25 sampled it (split in stop 26).
done.add("src/behavior/crossfader/band_eq.rs")
# Stop 25 after the merge (the lead): not sampled again; stochastic.rs and
# cli/schema.rs were interrupted, codec/baseline.rs and synth/mod.rs unviable.
done |= set("""src/param/smoother.rs src/synth/field.rs src/synth/filters.rs src/synth/patch.rs
src/synth/bird.rs src/synth/blast.rs src/synth/combustion.rs src/synth/friction.rs
src/synth/mass_spring/mod.rs src/synth/modal/mod.rs src/interp/mod.rs src/dsp/fft.rs src/main.rs
src/cli/validate.rs src/cli/synth.rs src/quality.rs""".split())
# Stop 26 (the lead): round 1 complete — every file with a mutant has a verdict.
done |= set("""src/codec/baseline.rs src/synth/mod.rs src/synth/stochastic.rs src/synth/wind.rs
src/synth/mass_spring/lattice.rs src/synth/mass_spring/network.rs src/synth/modal/settings.rs
src/synth/modal/shapes.rs src/synth/modal/voice.rs src/author/mod.rs src/author/diff.rs
src/author/edit.rs src/author/names.rs src/author/new.rs src/author/schema.rs src/author/watch.rs
src/picture/mod.rs src/picture/raster.rs src/cli/mod.rs src/cli/args.rs src/cli/completions.rs
src/cli/edit.rs src/cli/export.rs src/cli/inspect.rs src/cli/new.rs src/cli/play.rs src/cli/png.rs
src/cli/reload.rs src/cli/render.rs src/cli/schema.rs""".split())
# playback/mod.rs: sampled by stop 26 with the playback feature (filters.sh).
done |= {"src/playback/mod.rs"}
skip = set()
prio = ["src/codec/", "src/bundle/", "src/export/", "src/scene/", "src/capi/", "src/dsp/limiter.rs",
        "src/render/", "src/engine/", "src/clip/", "src/program.rs", "src/behavior/", "src/param/",
        "src/synth/", "src/author/", "src/picture/", "src/cli/", "src/main.rs", "src/quality.rs",
        "src/dsp/", "src/sink/"]
def rank(f):
    for i, p in enumerate(prio):
        if f.startswith(p): return i
    return len(prio)
rnd = int(sys.argv[1]) if len(sys.argv) > 1 else 1
# Round 1 is complete (stop 26): `done` is every file that had its pick. Round 2 goes
# over every file again (the two more picks of each large file).
files = sorted([f for f in by if (rnd > 1 or f not in done) and f not in skip], key=rank)
for f in files:
    ms = by[f]; n = len(ms)
    if rnd == 1:
        idx = [n // 2]
    else:
        idx = [n // 4, 3 * n // 4] if n >= 60 else []
    for i in idx:
        print(f"{f}\t{n}\t{i}\t{ms[i]}")
