#!/usr/bin/env bash
# MUT: the scratch directory holding tree/ (git archive + target/debug), list.txt, out/;
# TREE: another such tree (default $MUT/tree), to run more queues beside the first.
MUT=${MUT:-/tmp/mut}
# Run each sampled mutant (sample TSV: file, n, index, name) in the scratch tree.
# NEXTEST=1: the tests under cargo-nextest, stopping at the first failure (a caught
# mutant costs one failing test, not the whole filter); the filters are the same.
source "$(dirname "$0")/filters.sh"
TIMEOUT=${TIMEOUT:-150}
tsv=$1; tag=$2
cd ${TREE:-${MUT}/tree}
while IFS=$'\t' read -r f n i name; do
  [ -e ${MUT}/STOP ] && break
  re=$(printf '%s' "$name" | sed -e 's/[][\\.^$*+?(){}|]/\\&/g')
  slug=$(echo "$f" | tr '/.' '__')-$i
  # CLAIM=1: several queues (one tree each: stop 24 ran two, stop 25 three) may
  # take one list, in the same order or from either end; each mutant goes to
  # whichever queue reaches it first (mkdir is atomic, so this holds for any
  # number of queues). A re-run of a claimed mutant needs CLAIM unset.
  if [ -n "$CLAIM" ]; then
    mkdir -p ${MUT}/claim; mkdir ${MUT}/claim/$slug 2>/dev/null || continue
  fi
  args=$(filters "$f")
  if [ -n "$NEXTEST" ]; then
    args="--test-tool=nextest ${args/ -- -- / -- --max-fail=1:immediate -- }"
  fi
  echo "$(date +%T) start $name" >> ${MUT}/queue_$tag.log
  # No eval: a name may hold a quote (`Span<'a>::begin`). $args is split on spaces
  # on purpose (the filters hold no quotes or globs).
  cargo mutants --in-place --baseline=skip --timeout $TIMEOUT --build-timeout 600 -f "$f" --re "^$re\$" -o ${MUT}/out/$tag-$slug $args > ${MUT}/out/$tag-$slug.log 2>&1 < /dev/null
  grep -E '^(MISSED|CAUGHT|TIMEOUT|UNVIABLE|ok)|mutants? tested|Found' ${MUT}/out/$tag-$slug.log | tr '\n' ' ' >> ${MUT}/queue_$tag.log
  echo >> ${MUT}/queue_$tag.log
done < "$tsv"
echo "$(date +%T) queue done" >> ${MUT}/queue_$tag.log
