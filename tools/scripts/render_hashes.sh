#!/usr/bin/env bash
# Render every demo behaviour at every quality tier (and one odd output rate) with
# automation and triggers that exercise it, and print one SHA-256 per render.
# Used to prove that a refactor leaves output bit-identical:
#   tools/scripts/render_hashes.sh path/to/animaudio > before.txt   (on the old tree)
#   tools/scripts/render_hashes.sh path/to/animaudio > after.txt    (on the new tree)
#   diff before.txt after.txt
set -euo pipefail
bin=${1:?usage: render_hashes.sh ANIMAUDIO_BINARY}
cd "$(dirname "$0")/../.."
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
args_for() {
    case $1 in
        car_engine) echo "--seconds 8 --param rpm=0:900,3:7200,5:2500,8:6000 --param load=0:1,2:0,4:1,6:0.3" ;;
        explosion) echo "--seconds 6 --trigger 0.2:1.0 --trigger hit@3.5:0.4 --param distance=0.2" ;;
        glass_shatter) echo "--seconds 4 --trigger 0.1:0.9 --trigger 2.2:0.3" ;;
        footsteps) echo "--seconds 12 --param speed=0:0,1:1.4,8:3,11:0 --param surface=0:gravel,4:wood,8:metal --trigger step@0.3" ;;
        machine_gun) echo "--seconds 4 --trigger fire@0.2 --trigger fire@1.4:0 --trigger fire@2.5 --trigger fire@2.8:0 --trigger single@3.3" ;;
        forest) echo "--seconds 10 --param activity=0..1 --param wind=0:0.8,5:0.1" ;;
        rain) echo "--seconds 10 --param intensity=0..1" ;;
        *) echo "--seconds 6" ;;
    esac
}
for f in behaviors/*.toml; do
    name=$(basename "$f" .toml)
    for q in draft game reference; do
        for rate in 48000 44100; do
            [ "$rate" = 44100 ] && [ "$q" != game ] && continue
            # shellcheck disable=SC2046
            "$bin" render "$f" -o "$out/$name-$q-$rate.wav" --quality "$q" --rate "$rate" --seed 7 $(args_for "$name") >/dev/null 2>&1 \
                || { echo "$name $q $rate FAILED"; continue; }
            echo "$name $q $rate $(sha256sum "$out/$name-$q-$rate.wav" | cut -d' ' -f1)"
        done
    done
done
