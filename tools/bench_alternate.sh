#!/bin/bash
# bench_alternate.sh N REPS BINARY[:K] ... — BM_OursVsBare at N vehicles for each binary in
# turn, REPS times, then the median of each one's ratio_median (ours / bare Bullet).
# BINARY:K runs BM_OursVsBare/N/K (K = WorldDef::snapshot_every_steps, session 14 on);
# a bare BINARY runs BM_OursVsBare/N/ (binaries from before session 14 take no K).
# Alternating binaries puts a slow spell of the VM on all of them, not on one.
#   tools/bench_alternate.sh 1000 5 /tmp/old/build/bench_world build/bench_world:1 build/bench_world:10
set -euo pipefail
if [ $# -lt 3 ]; then
  echo "usage: $0 N REPS BINARY[:K] ..." >&2
  exit 2
fi
n=$1 reps=$2
shift 2
declare -A ratios
for ((r = 0; r < reps; r++)); do
  for spec in "$@"; do
    bin=${spec%%:*} k=${spec#*:}
    if [ "$k" = "$spec" ]; then filter="BM_OursVsBare/$n/"; else filter="BM_OursVsBare/$n/$k/"; fi
    ratio=$("$bin" --benchmark_filter="$filter" 2>&1 | grep -o 'ratio_median=[0-9.]*' | head -1 | cut -d= -f2)
    ratios[$spec]="${ratios[$spec]:-} ${ratio:-nan}"
  done
done
for spec in "$@"; do
  median=$(tr ' ' '\n' <<< "${ratios[$spec]}" | grep -v '^$' | sort -g | awk '{a[NR] = $1} END {print a[int((NR + 1) / 2)]}')
  echo "$spec: median $median of [${ratios[$spec]} ]"
done
