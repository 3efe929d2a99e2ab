#!/usr/bin/env bash
# Remakes tests/fixtures/codec/: small clips encoded by animaudio's codecs, their
# decodes by the independent decoders FORMATS.md names, and ffmpeg's and sox's own
# IMA encodes of a few demo clips (for the side-by-side SNR). The tests compare
# against these files, so CI needs neither tool. Needs ffmpeg 5.1 and sox 14.4
# (`apt-get install -y ffmpeg sox`). Run from the repository root:
#
#   tools/scripts/codec_fixtures.sh
#
# Decodes are raw interleaved s16le (`*.ffmpeg.raw`, `*.sox.raw`):
#   .vag, PS GENH, DSP GENH   ffmpeg (PS: truncating /64; DSP: without the +1024)
#   Xbox WAV 0x0069           ffmpeg, then every 65th frame dropped (ffmpeg decodes
#                             the pad nibble as a 65th sample per block)
#   IMA WAV 0x0011            sox (shift-and-add, the reference) and ffmpeg
set -euo pipefail

out=tests/fixtures/codec
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
rm -rf "$out"
mkdir -p "$out/ima_compare"

command -v ffmpeg >/dev/null && command -v sox >/dev/null || {
    echo "codec_fixtures.sh: needs ffmpeg and sox (apt-get install -y ffmpeg sox)" >&2
    exit 1
}
ffmpeg -version | head -1 >"$out/TOOLS.txt"
sox --version >>"$out/TOOLS.txt"

cargo run -q -p animaudio-tools --bin codec_fixtures -- "$out"

ff() { ffmpeg -v error -nostdin -y -i "$1" -f s16le -c:a pcm_s16le "$2"; }

for f in ps_mono.vag ps_loop.vag ps_stereo.genh dsp_mono.genh dsp_stereo.genh ima_mono.wav ima_stereo.wav; do
    ff "$out/$f" "$out/$f.ffmpeg.raw"
done
for f in ima_mono.wav ima_stereo.wav; do
    sox "$out/$f" -t raw -e signed-integer -b 16 "$out/$f.sox.raw"
done
# Xbox: drop the 65th frame of every block.
for f in xbox_mono.wav:1 xbox_stereo.wav:2; do
    name=${f%:*} ch=${f#*:}
    ff "$out/$name" "$tmp/x.raw"
    python3 - "$tmp/x.raw" "$out/$name.ffmpeg.raw" "$ch" <<'PY'
import sys
src, dst, ch = sys.argv[1], sys.argv[2], int(sys.argv[3])
data = open(src, "rb").read()
frame = 2 * ch
frames = [data[i:i + frame] for i in range(0, len(data), frame)]
open(dst, "wb").write(b"".join(f for k, f in enumerate(frames) if k % 65 != 64))
PY
done

# ffmpeg's and sox's IMA encoders on the first 0.2 s of one clip per kind of bank.
# `-D`: sox dithers by default (the encoder sees the input plus fresh random noise
# each run), so without it the files differ from run to run and sox scores lower
# than its encoder does; undithered, it is sox's encoder alone, the same each run.
clips="car_engine/engine_on_3000 debris/debris_01 footsteps/gravel_01 glass/break_01"
: >"$out/ima_compare/CLIPS.txt"
for c in $clips; do
    n=$(basename "$c")
    sox "samples/$c.wav" "$tmp/seg.wav" trim 0s 9600s
    ffmpeg -v error -nostdin -y -i "$tmp/seg.wav" -c:a adpcm_ima_wav -block_size 512 "$out/ima_compare/$n.ffmpeg.wav"
    sox -D "$tmp/seg.wav" -e ima-adpcm "$out/ima_compare/$n.sox.wav"
    echo "samples/$c.wav 9600" >>"$out/ima_compare/CLIPS.txt"
done
du -sh "$out"
