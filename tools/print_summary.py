#!/usr/bin/env python3
"""Readable summary of a run's summary.json (docs/recording.md#summaryjson)."""
import json
import sys


def main(path):
    try:
        with open(path) as f:
            s = json.load(f)
    except (OSError, ValueError) as e:
        print(f"print_summary: cannot read {path}: {e}", file=sys.stderr)
        return 1
    t = s.get("tracking", {})
    print(f"\n== {s.get('scenario')} / {s.get('controller')} ({s.get('form')}, {s.get('mode')}), "
          f"window {s.get('window_s')} s, verdict: {s.get('verdict')}")
    r = t.get("rmse_m", {})
    mx = t.get("max_m", {})
    print("tracking RMSE  x %.2f  y %.2f  z %.2f mm   (max %.1f %.1f %.1f mm)" % (
        1e3 * r.get("x", 0), 1e3 * r.get("y", 0), 1e3 * r.get("z", 0),
        1e3 * mx.get("x", 0), 1e3 * mx.get("y", 0), 1e3 * mx.get("z", 0)))
    a = t.get("rmse_rad", {})
    print("attitude RMSE  phi %.2f  theta %.2f  psi %.2f mrad" % (
        1e3 * a.get("phi", 0), 1e3 * a.get("theta", 0), 1e3 * a.get("psi", 0)))
    o = s.get("observer", {}).get("rmse", {})
    print("observer RMSE  " + "  ".join(f"{k} {v:.3f}" for k, v in o.items()))
    timing = s.get("timing", {})
    if timing:
        print("\n%-12s %9s %10s %10s %10s %8s %9s" % ("component", "rate_Hz", "perr_p50", "perr_p99", "perr_max", "overrun", "dl_missed"))
        for name, v in timing.items():
            pe = v.get("period_error_us", {})
            print("%-12s %9.1f %8.0f us %8.0f us %8.0f us %8d %9d" % (
                name, v.get("rate_hz", 0), pe.get("p50", 0), pe.get("p99", 0), pe.get("max", 0),
                v.get("overruns", 0), v.get("deadline_missed", 0)))
    lat = s.get("latency_us", {})
    if lat:
        print("\n%-40s %9s %9s %9s %8s" % ("topic (worst reader)", "p50_us", "p99_us", "max_us", "count"))
        for name, v in lat.items():
            print("%-40s %9.0f %9.0f %9.0f %8d" % (name, v.get("p50", 0), v.get("p99", 0), v.get("max", 0), v.get("count", 0)))
    e2e = s.get("e2e_latency_us")
    if e2e:
        print("\nsense -> actuate (plant)                 p50 %.0f us  p99 %.0f us  max %.0f us" % (e2e["p50"], e2e["p99"], e2e["max"]))
    rec = s.get("recorder", {})
    if rec:
        def counts(v):
            early = v.get("missed_at_start", 0)
            return f"{v['received']} (lost {v['lost']}" + (f", {early} before the recorder matched)" if early else ")")
        print("\nrecorded: " + ", ".join(f"{k.split('/')[-1]} {counts(v)}" for k, v in rec.items()))
    for e in s.get("events", []):
        print("event: " + e)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else "summary.json"))
