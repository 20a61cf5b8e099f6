#!/usr/bin/env python3
"""Distinct 4 KiB pages and cache lines a World step touches, per vehicle.

Runs `phui stress` under valgrind's lackey (every data access traced), splits the trace
into steps at the first instruction of phui::World::step, and counts the distinct data
pages and 64-byte lines of each step. Two vehicle counts give the per-vehicle share as
their difference. The machine side of the same question is `build/bench_memory` (how many
pages this machine's TLB holds); docs/performance.md §2, session 10, has both, and
session 11 the by-object table (and why the lines, not the pages, are what costs).

    tools/pages_per_step.py                      # build/phui, 8 and 24 vehicles
    tools/pages_per_step.py --vehicles 8 24 --duration 0.03 --skip 5
    tools/pages_per_step.py --by-object 8        # one run: lines and pages per object
    tools/pages_per_step.py --by-pass 8          # one run: each object's lines in each pass

--by-object N runs N vehicles once and attributes each access to the vehicle object it
falls in (`phui stress --memory-map`, i.e. World::vehicle_memory): per object, the lines,
distinct bytes and pages it contributes per vehicle-step and which of its lines a step
touches (bytes well below 64 per line: data that packing would put on fewer lines).

--by-pass N counts each object's distinct lines in each pass of a step (pre-update, the
Bullet step, post-update): what a step fetches when a pass's lines are gone from the core's
caches by the next pass, as at 1000 vehicles.

Slow (lackey is ~100x slower than native, and every access passes through this script):
about a minute for 8 vehicles, a few for 24. Needs valgrind and nm (binutils), and a phui
built for baseline x86-64: Debian bookworm's valgrind (3.19) stops at AVX instructions an
x86-64-v3 build has (`cmake -S . -B build-x86-64 -DPHUI_ARCH=x86-64`, then
`--phui build-x86-64/phui`).
"""
import argparse
import bisect
import collections
import os
import struct
import subprocess
import sys
import tempfile

VALGRIND_PIE_BASE = 0x108000  # where valgrind (amd64) loads a position-independent executable


def symbol_address(binary, name, kinds):
    """(phui binary, demangled symbol name, nm symbol kinds such as "Tt") => its address as
    valgrind runs the binary."""
    out = subprocess.run(["nm", "-C", binary], check=True, capture_output=True, text=True).stdout
    addr = None
    for line in out.splitlines():
        parts = line.split(" ", 2)
        if len(parts) == 3 and parts[1] in kinds and parts[2] == name:
            addr = int(parts[0], 16)
    if addr is None:
        sys.exit(f"{os.path.basename(sys.argv[0])}: {binary}: no symbol {name} (a stripped binary?)")
    with open(binary, "rb") as f:
        header = f.read(18)
    e_type = struct.unpack_from("<H", header, 16)[0]
    return addr + (VALGRIND_PIE_BASE if e_type == 3 else 0)  # ET_DYN: PIE


def require_baseline_build(binary, tool):
    """(phui binary, this tool's name) => returns when valgrind can run it; else exits
    naming the build to use (phui's usage line says what it was built for)."""
    usage = subprocess.run([binary, "--help"], capture_output=True, text=True).stdout.splitlines()
    if usage and "built for x86-64-v" in usage[0]:
        sys.exit(f"{tool}: {binary} is {usage[0].split('(')[-1].rstrip(')')}: valgrind 3.19 cannot decode all "
                 f"of its AVX instructions; build one with -DPHUI_ARCH=x86-64 (cmake -S . -B build-x86-64 "
                 f"-DPHUI_ARCH=x86-64 && cmake --build build-x86-64 --target phui) and pass it with --phui")


def step_entry(binary):
    """(phui binary) => the address of phui::World::step() as valgrind runs it."""
    return symbol_address(binary, "phui::World::step()", "Tt")


def trace_steps(binary, entry, vehicles, duration, skip, extra_args=(), passes=None):
    """(binary, World::step's address, vehicle count, seconds, steps to skip, more phui
    stress arguments, optionally {function address: pass name}) => for each counted step,
    the data accesses it made in order (a list of (kind, address, bytes), kind one of
    lackey's L, S, M; with passes, (kind, address, bytes, pass): the pass whose function
    was entered last, "step" before the first)."""
    marker = "I  %08x," % entry
    pass_of = {"I  %08x," % a: name for a, name in (passes or {}).items()}
    current = "step"
    trace_r, trace_w = os.pipe()  # valgrind writes its log (the trace) here, not to stderr
    cmd = ["valgrind", "--tool=lackey", "--trace-mem=yes", f"--log-fd={trace_w}", binary, "stress", "-n",
           str(vehicles), "--duration", str(duration), "--threads", "1", "--profile-every", "0", "--quiet",
           *extra_args]
    proc = subprocess.Popen(cmd, pass_fds=(trace_w,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(trace_w)
    trace = os.fdopen(trace_r, "r", buffering=1 << 20)
    step = -1
    addresses = []
    for line in trace:
        if line[0] == "I":
            if line.startswith(marker):
                if step >= skip:
                    yield addresses
                step += 1
                addresses = []
                current = "step"
            elif pass_of:
                current = pass_of.get(line[:line.find(",") + 1], current)
            continue
        if step < skip or len(line) < 4 or line[1] not in "LSM":
            continue
        comma = line.find(",", 3)
        if comma < 0:
            continue
        access = (line[1], int(line[3:comma], 16), int(line[comma + 1:]))
        addresses.append(access + (current,) if passes else access)
    trace.close()
    if proc.wait() != 0:
        sys.exit(f"pages_per_step: valgrind exited with {proc.returncode} for {vehicles} vehicles")


def measure(binary, entry, vehicles, duration, skip):
    """(binary, World::step's address, vehicle count, seconds, steps to skip) =>
    (steps counted, mean pages per step, mean lines per step)."""
    counts = []
    for addresses in trace_steps(binary, entry, vehicles, duration, skip):
        counts.append((len({a >> 12 for _, a, _ in addresses}), len({a >> 6 for _, a, _ in addresses})))
    if not counts:
        sys.exit(f"pages_per_step: no complete step after skipping {skip} ({vehicles} vehicles, {duration} s)")
    n = len(counts)
    return n, sum(c[0] for c in counts) / n, sum(c[1] for c in counts) / n


def read_memory_map(path):
    """(phui stress --memory-map file) => [(address, bytes, object, vehicle)] by address."""
    regions = []
    with open(path) as f:
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            vehicle, name, address, size = line.split()
            regions.append((int(address, 16), int(size), name, int(vehicle)))
    regions.sort()
    return regions


def region_of(regions, starts, address):
    """(regions from read_memory_map, their start addresses, an address) => the region
    (address, bytes, object, vehicle) that holds it, or None."""
    i = bisect.bisect_right(starts, address) - 1
    return regions[i] if i >= 0 and address < regions[i][0] + regions[i][1] else None


def by_object(binary, entry, vehicles, duration, skip):
    """(binary, World::step's address, vehicle count, seconds, steps to skip) => prints,
    per vehicle object, the lines and pages it adds per vehicle-step and its hot lines."""
    with tempfile.TemporaryDirectory() as tmp:
        map_path = os.path.join(tmp, "memory-map.txt")
        regions = None
        steps = 0
        lines_of = collections.Counter()  # object => lines touched, summed over steps
        bytes_of = collections.Counter()  # object => distinct bytes touched, summed over steps
        pages_of = collections.Counter()  # object => (vehicle, page) pairs, summed over steps
        vehicle_pages = other_pages = 0
        touched = collections.defaultdict(collections.Counter)  # object => line offset => steps
        for addresses in trace_steps(binary, entry, vehicles, duration, skip, ("--memory-map", map_path)):
            if regions is None:  # written before the first step
                regions = read_memory_map(map_path)
                starts = [r[0] for r in regions]
            step_lines, step_pages = collections.defaultdict(set), collections.defaultdict(set)
            step_bytes = collections.defaultdict(set)
            in_vehicles, elsewhere = set(), set()
            for _, a, size in addresses:
                region = region_of(regions, starts, a)
                if region:
                    start, _, name, v = region
                    step_lines[name].add((v, (a - start) >> 6))
                    step_pages[name].add((v, a >> 12))
                    step_bytes[name].update((v, a + k) for k in range(size))
                    in_vehicles.add(a >> 12)
                else:
                    elsewhere.add(a >> 12)
            steps += 1
            for name, ls in step_lines.items():
                lines_of[name] += len(ls)
                for offset in {o for _, o in ls}:
                    touched[name][offset] += 1
            for name, ps in step_pages.items():
                pages_of[name] += len(ps)
            for name, bs in step_bytes.items():
                bytes_of[name] += len(bs)
            vehicle_pages += len(in_vehicles)
            other_pages += len(elsewhere - in_vehicles)
    if not steps:
        sys.exit(f"pages_per_step: no complete step after skipping {skip} ({vehicles} vehicles, {duration} s)")
    per = steps * vehicles
    print(f"{vehicles} vehicles, {steps} steps: the vehicles' objects {vehicle_pages / per:.2f} pages, "
          f"{sum(lines_of.values()) / per:.1f} lines and {sum(bytes_of.values()) / per:.0f} distinct bytes "
          f"(= {sum(bytes_of.values()) / per / 64:.1f} lines' worth) per vehicle-step; "
          f"{other_pages / steps:.0f} other pages per step")
    print(f"{'object':18s} {'lines':>6s} {'bytes':>6s} {'pages':>6s}  lines touched in at least half of the steps (offset/64 B)")
    sizes = {r[2]: r[1] for r in regions}
    for name in sorted(lines_of, key=lambda k: -lines_of[k]):
        hot = sorted(o for o, c in touched[name].items() if c >= steps / 2)
        print(f"{name:18s} {lines_of[name] / per:6.1f} {bytes_of[name] / per:6.0f} {pages_of[name] / per:6.2f}  "
              f"{compress(hot)} of {(sizes[name] + 63) // 64}")


# the passes of a World step over the vehicles, by the function that starts each
PASSES = (("pre-update", "phui::World::pre_update()"),
          ("bullet", "phui::PooledDynamicsWorld::stepSimulation(double, int, double)"),
          ("post-update", "phui::World::post_update()"))


def by_pass(binary, entry, vehicles, duration, skip):
    """(binary, World::step's address, vehicle count, seconds, steps to skip) => prints,
    per vehicle object, the distinct lines each pass of a step touches, per vehicle-step.
    Their sum is what the step fetches when no line survives from one pass to the next
    (1000 vehicles: a pass's lines are out of the core's L2 before the next pass)."""
    passes = {symbol_address(binary, name, "Tt"): label for label, name in PASSES}
    labels = [label for label, _ in PASSES]
    with tempfile.TemporaryDirectory() as tmp:
        map_path = os.path.join(tmp, "memory-map.txt")
        regions = None
        steps = 0
        lines_of = collections.Counter()  # (pass, object) => lines touched, summed over steps
        for accesses in trace_steps(binary, entry, vehicles, duration, skip, ("--memory-map", map_path), passes):
            if regions is None:
                regions = read_memory_map(map_path)
                starts = [r[0] for r in regions]
            step_lines = collections.defaultdict(set)
            for _, a, _, label in accesses:
                region = region_of(regions, starts, a)
                if region:
                    step_lines[(label, region[2])].add((region[3], (a - region[0]) >> 6))
            steps += 1
            for key, ls in step_lines.items():
                lines_of[key] += len(ls)
    if not steps:
        sys.exit(f"pages_per_step: no complete step after skipping {skip} ({vehicles} vehicles, {duration} s)")
    per = steps * vehicles
    objects = sorted({o for _, o in lines_of}, key=lambda o: -sum(v for (_, oo), v in lines_of.items() if oo == o))
    print(f"{vehicles} vehicles, {steps} steps: distinct lines per vehicle-step in each pass of the step")
    print(f"{'object':18s}" + "".join(f"{label:>12s}" for label in labels) + f"{'all passes':>12s}")
    for o in objects + ["all"]:
        row = [sum(v for (p, oo), v in lines_of.items() if p == label and (o == "all" or oo == o)) / per
               for label in labels]
        print(f"{o:18s}" + "".join(f"{x:12.1f}" for x in row) + f"{sum(row):12.1f}")


def compress(offsets):
    """[0, 1, 2, 5, 7, 8] => '0-2 5 7-8'."""
    out, run = [], []
    for o in offsets:
        if run and o == run[-1] + 1:
            run.append(o)
            continue
        if run:
            out.append(f"{run[0]}-{run[-1]}" if len(run) > 1 else str(run[0]))
        run = [o]
    if run:
        out.append(f"{run[0]}-{run[-1]}" if len(run) > 1 else str(run[0]))
    return " ".join(out) if out else "-"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--phui", default="build/phui", help="the phui binary (not stripped)")
    ap.add_argument("--vehicles", type=int, nargs=2, default=[8, 24], metavar=("N1", "N2"))
    ap.add_argument("--duration", type=float, default=0.03, help="simulated seconds per run")
    ap.add_argument("--skip", type=int, default=5, help="first steps not counted")
    ap.add_argument("--by-object", type=int, metavar="N", help="one run of N vehicles, attributed to objects")
    ap.add_argument("--by-pass", type=int, metavar="N", help="one run of N vehicles: each object's lines per pass")
    args = ap.parse_args()
    require_baseline_build(args.phui, "pages_per_step")
    entry = step_entry(args.phui)
    if args.by_pass is not None:
        if args.by_pass < 1:
            sys.exit("pages_per_step: --by-pass: need at least 1 vehicle")
        by_pass(args.phui, entry, args.by_pass, args.duration, args.skip)
        return
    if args.by_object is not None:
        if args.by_object < 1:
            sys.exit("pages_per_step: --by-object: need at least 1 vehicle")
        by_object(args.phui, entry, args.by_object, args.duration, args.skip)
        return
    n1, n2 = args.vehicles
    if not 0 < n1 < n2:
        sys.exit("pages_per_step: --vehicles: need 0 < N1 < N2")
    rows = []
    for n in (n1, n2):
        steps, p, l = measure(args.phui, entry, n, args.duration, args.skip)
        rows.append((n, steps, p, l))
        print(f"{n:6d} vehicles: {steps} steps, {p:8.1f} pages / step, {l:9.1f} lines / step", flush=True)
    (_, _, p1, l1), (_, _, p2, l2) = rows
    print(f"per vehicle-step: {(p2 - p1) / (n2 - n1):.2f} pages, {(l2 - l1) / (n2 - n1):.1f} lines "
          f"(shared: {p1 - n1 * (p2 - p1) / (n2 - n1):.0f} pages)")


if __name__ == "__main__":
    main()
