#!/usr/bin/python3
"""A quadsim sweep on a Dask distributed cluster: the sweep's points are
split into shards, each a `quadsim ... --points A..B --jobs 1` run on a
worker, and merged in point order into DIR/sweep.csv and
DIR/sweep_points.csv, byte for byte what one `quadsim ... --out DIR` writes.

    tools/sweep.py --scheduler tcp://HOST:8786 [--quadsim PATH] [--shard-points K] --out DIR \\
                   -- QUADSIM_SWEEP_OPTIONS (--sweep ..., --sample, --seeds, --profile, --set ...)

Workers need the quadsim binary at PATH (and any --profile file at the same
path); a shard whose worker fails or is lost is run again (--retries, and
the scheduler's own rescheduling of a lost worker's tasks). Progress: one
line per finished shard; Dask's dashboard shows the rest.
--timing FILE writes the run's figures as JSON: the client's connect time,
the wall time, each shard's quadsim time on its worker, and Dask's overhead
per shard (workers x wall minus the shards' quadsim time, per shard).
Exit codes: 0 ok, 1 a shard failed for good, 2 bad arguments or sweep.
Debian: python3-distributed (tools/setup.sh installs it)."""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time


def run_shard(quadsim, options, first, last):
    """One shard on a worker: its sweep.csv and sweep_points.csv rows (headers apart)."""
    with tempfile.TemporaryDirectory(prefix="quad_shard_") as out:
        started = time.monotonic()
        done = subprocess.run([quadsim, *options, "--points", f"{first}..{last}", "--jobs", "1", "--out", out],
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        run_s = time.monotonic() - started
        if done.returncode != 0:
            raise RuntimeError(f"quadsim --points {first}..{last}: exit {done.returncode}: {done.stderr.strip()[:400]}")
        texts = []
        for name in ("sweep.csv", "sweep_points.csv"):
            with open(os.path.join(out, name)) as f:
                header, _, body = f.read().partition("\n")
            texts.append((header + "\n", body))
        return first, texts, run_s


def main():
    ap = argparse.ArgumentParser(prog="tools/sweep.py", description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scheduler", required=True, help="the Dask scheduler, tcp://HOST:PORT")
    ap.add_argument("--quadsim", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "build", "quadsim"),
                    help="the quadsim binary (the same path on every worker)")
    ap.add_argument("--shard-points", type=int, default=0, help="points per shard (default: about 4 shards per worker)")
    ap.add_argument("--retries", type=int, default=2, help="runs again of a failed shard")
    ap.add_argument("--timing", help="write the run's timing figures to this JSON file")
    ap.add_argument("--out", required=True, help="the folder for sweep.csv and sweep_points.csv")
    ap.add_argument("options", nargs=argparse.REMAINDER, help="-- then quadsim's sweep options")
    a = ap.parse_args()
    options = a.options[1:] if a.options[:1] == ["--"] else a.options
    if not any(o == "--sweep" for o in options):
        ap.error("give quadsim's sweep options after --, e.g. -- --sweep gains.attitude.tau1=300:700:5 --seeds 1..20")
    if any(o in ("--out", "--points", "--jobs", "--count-points") for o in options):
        ap.error("--out, --points, --jobs and --count-points are the tool's, not quadsim options to pass")
    if a.shard_points < 0 or a.retries < 0:
        ap.error("--shard-points and --retries must be >= 0")
    quadsim = os.path.abspath(a.quadsim)
    counted = subprocess.run([quadsim, *options, "--count-points"], capture_output=True, text=True)
    if counted.returncode != 0:
        print(counted.stderr.strip().split("\n")[0], file=sys.stderr)
        return 2
    points = int(counted.stdout.strip())
    try:
        from distributed import Client, as_completed
    except ImportError:
        print("sweep.py: Dask distributed is missing (Debian python3-distributed; tools/setup.sh installs it)", file=sys.stderr)
        return 2
    connect_started = time.monotonic()
    client = Client(a.scheduler, timeout=30)
    connect_s = time.monotonic() - connect_started
    workers = max(1, len(client.scheduler_info().get("workers", {})))
    per_shard = a.shard_points or max(1, -(-points // (4 * workers)))
    shards = [(s, min(s + per_shard, points) - 1) for s in range(0, points, per_shard)]
    print(f"sweep.py: {points} points in {len(shards)} shards on {workers} workers at {a.scheduler}", flush=True)
    started = time.monotonic()
    futures = [client.submit(run_shard, quadsim, options, f, l, retries=a.retries, pure=False, key=f"quad-shard-{f}-{l}")
               for f, l in shards]
    results, failed, shard_s = {}, [], []
    for n, fut in enumerate(as_completed(futures), 1):
        try:
            first, texts, run_s = fut.result()
            results[first] = texts
            shard_s.append(run_s)
            print(f"sweep.py: {n} of {len(shards)} shards done ({time.monotonic() - started:.1f} s)", flush=True)
        except Exception as e:  # a shard failed its retries: reported, the others still merge
            failed.append(str(e))
            print(f"sweep.py: a shard failed: {e}", file=sys.stderr, flush=True)
    wall_s = time.monotonic() - started
    client.close()
    overhead = (wall_s * workers - sum(shard_s)) / max(1, len(shard_s))
    print(f"sweep.py: {wall_s:.2f} s on {workers} workers (client connect {connect_s:.2f} s); "
          f"Dask's overhead {overhead * 1e3:.0f} ms per shard beside {sum(shard_s) / max(1, len(shard_s)) * 1e3:.0f} ms of quadsim")
    if a.timing:
        with open(a.timing, "w") as f:
            json.dump({"points": points, "shards": len(shards), "workers": workers, "connect_s": connect_s, "wall_s": wall_s,
                       "shard_s": shard_s, "overhead_per_shard_s": overhead}, f, indent=1)
    os.makedirs(a.out, exist_ok=True)
    for i, name in enumerate(("sweep.csv", "sweep_points.csv")):
        with open(os.path.join(a.out, name), "w") as f:
            if results:
                f.write(next(iter(results.values()))[i][0])
            for first in sorted(results):
                f.write(results[first][i][1])
    print(f"sweep.py: wrote {a.out}/sweep.csv and sweep_points.csv ({len(results)} of {len(shards)} shards)")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
