#!/usr/bin/env python3
"""Compute cycles of each period by firmware phase, from a file of cycle counts (one line per
timing-pin pulse: tools/simavr/mil.c's --cycles file, or scripts/cycles' list from
tools/simavr/cycles.c) and the telemetry written in the same order (one 80-byte record per
period, the phase in byte 8; docs/firmware.md §7): mil.c's --telemetry file, cycles.c's
TELEMETRY file.

Usage: phases.py CYCLES.txt TELEMETRY.bin [BYTES_PER_PERIOD]
(default 80, the record alone; the synthetic image sends 128: the record and its fields' f32
bits, `brail_firmware::synthetic::exact`)."""
import statistics
import sys

PHASES = ["Idle", "StandUp", "Ready", "Takeoff", "Flight", "Touchdown", "Standing", "Fault"]
RECORD = 80


def main():
    cycles = [int(line) for line in open(sys.argv[1]) if line.strip().isdigit()]
    tele = open(sys.argv[2], "rb").read()
    stride = int(sys.argv[3]) if len(sys.argv) > 3 else RECORD
    cut = len(tele) % stride
    if cut:
        # The product sends its record by interrupt after the period: the run can end while
        # one is going out. That one is left out, and said so.
        print(f"  (the last record cut by the end of the run: {cut} of {stride} bytes, left out)")
        tele = tele[: len(tele) - cut]
    phases = [tele[i + 8] for i in range(0, len(tele), stride)]
    if len(cycles) == len(phases) + 1:
        # The run ended after a period's compute and before its record went out.
        cycles = cycles[:-1]
    if len(phases) != len(cycles):
        sys.exit(f"{len(cycles)} pulses but {len(phases)} records")
    by = {}
    for c, p in zip(cycles, phases):
        by.setdefault(p, []).append(c)
    for p in sorted(by):
        v = by[p]
        name = PHASES[p] if p < len(PHASES) else f"phase {p}"
        print(f"  {name:<9} periods {len(v):4d}  min {min(v)}  median {int(statistics.median(v))}"
              f"  max {max(v)} cycles")


main()
