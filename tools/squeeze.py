#!/usr/bin/env python3
"""Takes most of one CPU from everything below it, in short squeezes.

An emulated host episode (docs/realtime.md#starved-inputs): this VM's host now and then
slows a vCPU 5-10x for ~30 ms (traced), so that the loops alone need more than
the CPU gives. A squeeze does the same from above: for --length-ms, at
SCHED_FIFO --priority, it busy-waits --duty of every millisecond and sleeps the
rest, on --cpu, every --every seconds. Prints one line per squeeze (its
CLOCK_MONOTONIC and wall-clock start) and exits 0 after --count squeezes, or
at SIGTERM / SIGINT.

  tools/squeeze.py --cpu 1 --every 5 --length-ms 40 --duty 0.85 --count 9
"""
import argparse
import datetime
import os
import signal
import sys
import time


def parse(argv):
    ap = argparse.ArgumentParser(prog="squeeze.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--cpu", type=int, required=True, help="the CPU to squeeze")
    ap.add_argument("--priority", type=int, default=99, help="SCHED_FIFO priority (1-99, default 99)")
    ap.add_argument("--every", type=float, default=5.0, help="seconds from one squeeze's start to the next (default 5)")
    ap.add_argument("--length-ms", type=float, default=40.0, help="each squeeze's length [ms] (default 40)")
    ap.add_argument("--duty", type=float, default=0.85, help="share of each ms taken, 0-1 (default 0.85)")
    ap.add_argument("--count", type=int, default=0, help="squeezes, then exit (default 0: until a signal)")
    ap.add_argument("--start-in", type=float, default=None, help="seconds to the first squeeze (default: --every)")
    a = ap.parse_args(argv)
    cpus = os.sched_getaffinity(0)
    if a.cpu not in cpus:
        ap.error(f"--cpu {a.cpu}: not one of this process's CPUs {sorted(cpus)}")
    if not 1 <= a.priority <= 99:
        ap.error(f"--priority {a.priority}: expected 1-99")
    if not 0.0 < a.duty < 1.0:
        ap.error(f"--duty {a.duty}: expected a share strictly between 0 and 1 (1 would hold the CPU for the whole squeeze)")
    if not 1.0 <= a.length_ms <= 1000.0:
        ap.error(f"--length-ms {a.length_ms}: expected 1-1000")
    if a.every * 1000.0 < 2 * a.length_ms:
        ap.error(f"--every {a.every}: expected at least twice the squeeze's length")
    if a.count < 0:
        ap.error(f"--count {a.count}: expected 0 or more")
    if a.start_in is not None and a.start_in < 0:
        ap.error(f"--start-in {a.start_in}: expected 0 or more")
    return a


def main(argv):
    a = parse(argv)
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    os.sched_setaffinity(0, {a.cpu})
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(a.priority))
    except PermissionError:
        print("squeeze.py: SCHED_FIFO not permitted (run as root)", file=sys.stderr)
        return 1
    ms = 1_000_000
    busy_ns = int(a.duty * ms)
    length_ns = int(a.length_ms * ms)
    start = time.monotonic_ns() + int((a.every if a.start_in is None else a.start_in) * 1e9)
    n = 0
    while not stop and (a.count == 0 or n < a.count):
        while not stop and time.monotonic_ns() < start:
            time.sleep(min(0.1, (start - time.monotonic_ns()) / 1e9))
        if stop:
            break
        n += 1
        print(f"squeeze {n} at {start / 1e9:.3f} s monotonic ({datetime.datetime.now().time()})", flush=True)
        slot = start
        while slot < start + length_ns:
            busy_to = slot + busy_ns
            while time.monotonic_ns() < busy_to:
                pass
            slot += ms
            left = slot - time.monotonic_ns()
            if left > 0:
                time.sleep(left / 1e9)
        start += int(a.every * 1e9)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
