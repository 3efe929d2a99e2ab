#!/usr/bin/env bash
# MUT: the scratch directory holding tree/ (git archive + target/debug), list.txt, out/.
MUT=${MUT:-/tmp/mut}
# Run each sampled mutant (sample TSV: file, n, index, name) in the scratch tree.
source "$(dirname "$0")/filters.sh"
tsv=$1; tag=$2
cd ${MUT}/tree
while IFS=$'\t' read -r f n i name; do
  [ -e ${MUT}/STOP ] && break
  re=$(printf '%s' "$name" | sed -e 's/[][\\.^$*+?(){}|]/\\&/g')
  slug=$(echo "$f" | tr '/.' '__')-$i
  args=$(filters "$f")
  echo "$(date +%T) start $name" >> ${MUT}/queue_$tag.log
  eval cargo mutants --in-place --baseline=skip --timeout 150 --build-timeout 600 -f "'$f'" --re "'^$re\$'" -o ${MUT}/out/$tag-$slug $args > ${MUT}/out/$tag-$slug.log 2>&1
  grep -E '^(MISSED|CAUGHT|TIMEOUT|UNVIABLE|ok)|mutants? tested|Found' ${MUT}/out/$tag-$slug.log | tr '\n' ' ' >> ${MUT}/queue_$tag.log
  echo >> ${MUT}/queue_$tag.log
done < "$tsv"
echo "$(date +%T) queue done" >> ${MUT}/queue_$tag.log
