#!/usr/bin/env python3
"""Plots a quadsim sweep (DIR/sweep_points.csv): a metric against one key,
or a heat map over two keys with the failure boundary (where the failure
rate crosses one half), into DIR/plots/.

    tools/plot_sweep.py DIR [--metric rmse_y_mean_m]

Exit 2 on a missing or malformed file or an unknown metric; 1 when
matplotlib is missing (tools/setup.sh installs python3-matplotlib)."""
import csv
import os
import sys


def fail(msg, code=2):
    print(f"plot_sweep: {msg}", file=sys.stderr)
    sys.exit(code)


def main(argv):
    args = [a for a in argv[1:]]
    if not args or args[0] in ("-h", "--help"):
        print(__doc__.strip())
        return 0 if args else 2
    run, metric = args[0], "rmse_y_mean_m"
    if len(args) == 3 and args[1] == "--metric":
        metric = args[2]
    elif len(args) != 1:
        fail("usage: plot_sweep.py DIR [--metric NAME]")
    path = os.path.join(run, "sweep_points.csv")
    try:
        rows = list(csv.DictReader(open(path)))
    except OSError as e:
        fail(f"{path}: {e.strerror}")
    if not rows:
        fail(f"{path}: no points")
    fields = list(rows[0].keys())
    if "runs" not in fields or metric not in fields:
        fail(f"{path}: no column '{metric}' (columns: {', '.join(fields)})")
    keys = fields[1:fields.index("runs")]
    try:
        values = {k: [float(r[k]) for r in rows] for k in keys + [metric, "failure_rate"]}
    except ValueError as e:
        fail(f"{path}: {e}")
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        fail("matplotlib is missing (tools/setup.sh installs python3-matplotlib)", 1)
    os.makedirs(os.path.join(run, "plots"), exist_ok=True)
    out = os.path.join(run, "plots", f"sweep_{metric}.png")
    fig, ax = plt.subplots(figsize=(7, 4.5))
    if len(keys) == 1:
        k = keys[0]
        order = sorted(range(len(rows)), key=lambda i: values[k][i])
        ax.plot([values[k][i] for i in order], [values[metric][i] for i in order], "o-", label=metric)
        failed = [i for i in order if values["failure_rate"][i] > 0]
        if failed:
            ax.plot([values[k][i] for i in failed], [values[metric][i] for i in failed], "rx", ms=10, label="runs failed")
        ax.set_xlabel(k)
        ax.set_ylabel(metric)
        ax.legend()
    else:
        kx, ky = keys[0], keys[1]
        sc = ax.scatter(values[kx], values[ky], c=values[metric], cmap="viridis", s=120)
        fig.colorbar(sc, ax=ax, label=metric)
        xs, ys = sorted(set(values[kx])), sorted(set(values[ky]))
        if len(xs) * len(ys) == len(rows) and len(xs) > 1 and len(ys) > 1:  # a grid: the failure boundary
            grid = [[0.0] * len(xs) for _ in ys]
            for i in range(len(rows)):
                grid[ys.index(values[ky][i])][xs.index(values[kx][i])] = values["failure_rate"][i]
            if min(min(g) for g in grid) < 0.5 <= max(max(g) for g in grid):
                ax.contour(xs, ys, grid, levels=[0.5], colors="red")
        for i in range(len(rows)):
            if values["failure_rate"][i] > 0:
                ax.plot(values[kx][i], values[ky][i], "rx", ms=12)
        for axis, vals in ((ax.set_xlim, values[kx]), (ax.set_ylim, values[ky])):
            lo, hi = min(vals), max(vals)
            pad = 0.08 * (hi - lo) if hi > lo else 0.5 * max(abs(lo), 1.0)
            axis(lo - pad, hi + pad)
        ax.set_xlabel(kx)
        ax.set_ylabel(ky)
        if len(keys) > 2:
            ax.set_title(f"the first two of {len(keys)} keys")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(f"plot_sweep: wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
