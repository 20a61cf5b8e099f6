#!/bin/sh
# check_prefetch_emitted.sh OBJECT: every phui::probe::hint_* function in OBJECT (from
# prefetch_probe.cpp) has at least one prefetch instruction; else names those without.
set -eu
obj=$1
out=$(objdump -d --no-show-raw-insn -C "$obj" | awk '
  /^[0-9a-f]+ <.*>:$/ { fn = $0; sub(/^[0-9a-f]+ </, "", fn); sub(/>:$/, "", fn) }
  fn ~ /phui::probe::hint_/ { seen[fn] = 1; if ($0 ~ /prefetch/) hits[fn]++ }
  END { for (f in seen) print (hits[f] > 0 ? "ok " : "MISSING ") f }')
echo "$out"
[ -n "$out" ] || { echo "no phui::probe::hint_* functions in $obj" >&2; exit 1; }
if echo "$out" | grep -q '^MISSING'; then
  echo "cache hints deleted by the compiler (see vehicles/prefetch.hpp, prefetch_line)" >&2
  exit 1
fi
