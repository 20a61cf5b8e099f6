#!/usr/bin/env python3
"""Distinct 4 KiB pages and cache lines a World step touches, per vehicle.

Runs `phui stress` under valgrind's lackey (every data access traced), splits the trace
into steps at the first instruction of phui::World::step, and counts the distinct data
pages and 64-byte lines of each step. Two vehicle counts give the per-vehicle share as
their difference. The machine side of the same question is `build/bench_memory` (how many
pages this machine's TLB holds); docs/performance.md §2, session 10, has both.

    tools/pages_per_step.py                      # build/phui, 8 and 24 vehicles
    tools/pages_per_step.py --vehicles 8 24 --duration 0.03 --skip 5

Slow (lackey is ~100x slower than native, and every access passes through this script):
about a minute for 8 vehicles, a few for 24. Needs valgrind and nm (binutils).
"""
import argparse
import os
import struct
import subprocess
import sys

VALGRIND_PIE_BASE = 0x108000  # where valgrind (amd64) loads a position-independent executable


def step_entry(binary):
    """(phui binary) => the address of phui::World::step() as valgrind runs it."""
    out = subprocess.run(["nm", "-C", binary], check=True, capture_output=True, text=True).stdout
    addr = None
    for line in out.splitlines():
        parts = line.split(" ", 2)
        if len(parts) == 3 and parts[1] in "Tt" and parts[2] == "phui::World::step()":
            addr = int(parts[0], 16)
    if addr is None:
        sys.exit(f"pages_per_step: {binary}: no symbol phui::World::step() (a stripped binary?)")
    with open(binary, "rb") as f:
        header = f.read(18)
    e_type = struct.unpack_from("<H", header, 16)[0]
    return addr + (VALGRIND_PIE_BASE if e_type == 3 else 0)  # ET_DYN: PIE


def measure(binary, entry, vehicles, duration, skip):
    """(binary, World::step's address, vehicle count, seconds, steps to skip) =>
    (steps counted, mean pages per step, mean lines per step)."""
    marker = "I  %08x," % entry
    trace_r, trace_w = os.pipe()  # valgrind writes its log (the trace) here, not to stderr
    cmd = ["valgrind", "--tool=lackey", "--trace-mem=yes", f"--log-fd={trace_w}", binary, "stress", "-n",
           str(vehicles), "--duration", str(duration), "--threads", "1", "--profile-every", "0", "--quiet"]
    proc = subprocess.Popen(cmd, pass_fds=(trace_w,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(trace_w)
    trace = os.fdopen(trace_r, "r", buffering=1 << 20)
    step = -1
    pages, lines = set(), set()
    counts = []
    for line in trace:
        if line[0] == "I":
            if line.startswith(marker):
                if step >= skip:
                    counts.append((len(pages), len(lines)))
                step += 1
                pages, lines = set(), set()
            continue
        if step < skip or len(line) < 4 or line[1] not in "LSM":
            continue
        comma = line.find(",", 3)
        if comma < 0:
            continue
        a = int(line[3:comma], 16)
        pages.add(a >> 12)
        lines.add(a >> 6)
    trace.close()
    if proc.wait() != 0:
        sys.exit(f"pages_per_step: valgrind exited with {proc.returncode} for {vehicles} vehicles")
    if not counts:
        sys.exit(f"pages_per_step: no complete step after skipping {skip} ({vehicles} vehicles, {duration} s)")
    n = len(counts)
    return n, sum(c[0] for c in counts) / n, sum(c[1] for c in counts) / n


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--phui", default="build/phui", help="the phui binary (not stripped)")
    ap.add_argument("--vehicles", type=int, nargs=2, default=[8, 24], metavar=("N1", "N2"))
    ap.add_argument("--duration", type=float, default=0.03, help="simulated seconds per run")
    ap.add_argument("--skip", type=int, default=5, help="first steps not counted")
    args = ap.parse_args()
    n1, n2 = args.vehicles
    if not 0 < n1 < n2:
        sys.exit("pages_per_step: --vehicles: need 0 < N1 < N2")
    entry = step_entry(args.phui)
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
