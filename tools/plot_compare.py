#!/usr/bin/python3
"""Plots a quad-replay --in-process comparison (its --csv FILE): each field
recorded against replayed, and their difference, into FILE's folder as
compare_<field group>.png (rotor speeds, wrenches; or the setpoint's groups)."""
import csv
import os
import sys

if len(sys.argv) != 2 or sys.argv[1] in ("-h", "--help"):
    print(__doc__)
    sys.exit(0 if len(sys.argv) == 2 else 2)
try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    print("plot_compare.py: matplotlib is missing (Debian python3-matplotlib; tools/setup.sh installs it)", file=sys.stderr)
    sys.exit(2)
path = sys.argv[1]
try:
    rows = list(csv.DictReader(open(path)))
except OSError as e:
    print(f"plot_compare.py: {e}", file=sys.stderr)
    sys.exit(2)
if not rows:
    print(f"plot_compare.py: '{path}' has no rows", file=sys.stderr)
    sys.exit(2)
t = [float(r["t"]) for r in rows]
fields = [k[: -len("_recorded")] for k in rows[0] if k.endswith("_recorded")]
groups = {}
for f in fields:
    groups.setdefault(f.split("[")[0], []).append(f)
for group, names in groups.items():
    fig, axes = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True)
    for f in names:
        rec = [float(r[f + "_recorded"]) for r in rows]
        rep = [float(r[f + "_replayed"]) for r in rows]
        axes[0].plot(t, rec, lw=1.2, label=f"{f} recorded")
        axes[0].plot(t, rep, lw=0.8, ls="--", label=f"{f} replayed")
        axes[1].plot(t, [b - a for a, b in zip(rec, rep)], lw=0.8, label=f)
    axes[0].set_title(f"{group}: recorded and replayed")
    axes[1].set_title("replayed - recorded")
    axes[1].set_xlabel("sim time [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6, ncol=4)
    fig.tight_layout()
    out = os.path.join(os.path.dirname(os.path.abspath(path)), f"compare_{group}.png")
    fig.savefig(out, dpi=90)
    plt.close(fig)
    print("wrote", out)
