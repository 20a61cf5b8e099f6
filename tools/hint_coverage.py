#!/usr/bin/env python3
"""Which lines of each vehicle object a World step touches without a cache hint first.

The World asks for each vehicle's lines ahead of its turn (vehicles/prefetch.hpp); a line
touched before anything asked for it in that step is a miss the hints leave uncovered
(at 1000 vehicles, where nothing of a vehicle stays in cache from one step to the next).
This runs `phui stress` built with -DPHUI_PREFETCH_TRACE, where every hint is a store to
phui::prefetch_trace_marker followed by a one-byte load of the line, under valgrind's
lackey, and counts per vehicle object (`phui stress --memory-map`) the lines whose first
access in a step was not such a hint.

    cmake -S . -B build-trace -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS=-DPHUI_PREFETCH_TRACE -DPHUI_ARCH=x86-64
    cmake --build build-trace --target phui
    tools/hint_coverage.py --phui build-trace/phui 12

Bullet's own passes hint nothing (their loops are short: the core overlaps their misses
itself); the pre-update's hint for the whole body serves them. The broadphase proxies
show up as unhinted: updateAabbs hints them with __builtin_prefetch directly, which the
trace does not see. Slow like tools/pages_per_step.py (about a minute for 12 vehicles).
"""
import argparse
import collections
import os
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from pages_per_step import (compress, read_memory_map, region_of, require_baseline_build,  # noqa: E402
                            step_entry, symbol_address, trace_steps)


def coverage(binary, vehicles, duration, skip, head, min_share):
    """(trace build of phui, vehicle count, seconds, steps to skip, vehicles at the head of
    each sweep not counted, share) => prints, per object, lines touched per vehicle-step,
    how many of those no hint asked for first, and the offsets of the lines left unhinted
    in at least that share of the vehicle-steps. The head's vehicles come up before any
    hint could ask for them (hints are for vehicles 1–3 ahead): at 1000 vehicles noise,
    at 12 not."""
    entry = step_entry(binary)
    marker = symbol_address(binary, "phui::prefetch_trace_marker", "BbudDV")
    with tempfile.TemporaryDirectory() as tmp:
        map_path = os.path.join(tmp, "memory-map.txt")
        regions = starts = None
        steps = 0
        touched = collections.Counter()   # object => lines touched, summed over steps
        unhinted = collections.Counter()  # object => of those, first touched without a hint
        cold = collections.defaultdict(collections.Counter)  # object => offset => steps unhinted
        for accesses in trace_steps(binary, entry, vehicles, duration, skip, ("--memory-map", map_path)):
            if regions is None:
                regions = read_memory_map(map_path)
                starts = [r[0] for r in regions]
            hinted, first_seen = set(), {}
            after_marker = False
            for kind, a, _ in accesses:
                if kind == "S" and a == marker:
                    after_marker = True
                    continue
                line = a >> 6
                if after_marker:  # the hint's load
                    after_marker = False
                    hinted.add(line)
                    continue
                if line not in first_seen:
                    first_seen[line] = (a, line in hinted)
            for a, was_hinted in first_seen.values():  # a: the line's first access
                region = region_of(regions, starts, a)
                if not region or region[3] < head:
                    continue
                start, _, name, _ = region
                touched[name] += 1
                if not was_hinted:
                    unhinted[name] += 1
                    cold[name][(a - start) >> 6] += 1  # offsets as pages_per_step.py's
            steps += 1
    if not steps:
        sys.exit(f"hint_coverage: no complete step after skipping {skip} ({vehicles} vehicles, {duration} s)")
    per = steps * (vehicles - head)
    print(f"{vehicles} vehicles (the first {head} not counted), {steps} steps: {sum(touched.values()) / per:.1f} lines per vehicle-step, "
          f"{sum(unhinted.values()) / per:.1f} of them touched before any hint asked for them")
    print(f"{'object':18s} {'lines':>6s} {'unhinted':>9s}  unhinted in at least {min_share:.0%} of the vehicle-steps (offset/64 B)")
    for name in sorted(touched, key=lambda k: -unhinted[k]):
        hot = sorted(o for o, c in cold[name].items() if c >= per * min_share)
        print(f"{name:18s} {touched[name] / per:6.1f} {unhinted[name] / per:9.1f}  {compress(hot)}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--phui", default="build-trace/phui", help="phui built with -DPHUI_PREFETCH_TRACE")
    ap.add_argument("--duration", type=float, default=0.03, help="simulated seconds")
    ap.add_argument("--skip", type=int, default=5, help="first steps not counted")
    ap.add_argument("--min-share", type=float, default=0.5, help="list lines unhinted in at least this share of vehicle-steps")
    ap.add_argument("--head", type=int, default=4, help="first vehicles of each sweep not counted")
    ap.add_argument("vehicles", type=int, nargs="?", default=12)
    args = ap.parse_args()
    if not 0 <= args.head < args.vehicles:
        sys.exit("hint_coverage: need 0 <= --head < vehicles")
    require_baseline_build(args.phui, "hint_coverage")
    coverage(args.phui, args.vehicles, args.duration, args.skip, args.head, args.min_share)


if __name__ == "__main__":
    main()
