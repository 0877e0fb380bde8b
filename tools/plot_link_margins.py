#!/usr/bin/env python3
"""Plot of quadsim's link-margin study (docs/hosts-and-links.md#the-link-in-quadsim).

    plot_link_margins.py LINK_MARGINS_JSON OUT_PNG

Reads the link_margins.json that `quadsim --link-margins --out DIR` writes:
one panel per axis (delay, jitter, loss), position RMSE of every flight the
search made against the setting, per law; filled markers verdict ok, open
markers not ok; a dashed line at each law's margin.
"""
import json
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    try:
        data = json.load(open(sys.argv[1]))
    except (OSError, ValueError) as e:
        sys.exit(f"plot_link_margins.py: cannot read {sys.argv[1]}: {e}")
    axes = [("delay", "one-way delay [ms]"), ("jitter", "jitter J [ms] (delay uniform in [0, 2J])"),
            ("loss", "loss [%]")]
    laws = sorted({f["law"] for f in data["flights"]})
    colours = dict(zip(laws, ["tab:blue", "tab:orange", "tab:green", "tab:red"]))
    fig, panels = plt.subplots(1, 3, figsize=(15, 4.5))
    for panel, (axis, label) in zip(panels, axes):
        for law in laws:
            pts = sorted((f["x"], f["rmse_mm"], f["verdict"]) for f in data["flights"]
                         if f["law"] == law and f["axis"] in (axis, "none") and f["verdict"] != "no_flight")
            if not pts:
                continue
            c = colours[law]
            ok = [(x, r) for x, r, v in pts if v == "ok"]
            bad = [(x, r) for x, r, v in pts if v != "ok"]
            panel.plot([x for x, _, _ in pts], [r for _, r, _ in pts], "-", color=c, alpha=0.5, label=law)
            panel.plot([x for x, _ in ok], [r for _, r in ok], "o", color=c)
            panel.plot([x for x, _ in bad], [r for _, r in bad], "o", mfc="none", color=c)
            m = [g["margin"] for g in data["margins"] if g["law"] == law and g["axis"] == axis]
            if m:
                panel.axvline(m[0], color=c, ls="--", lw=1)
        panel.set_xlabel(label)
        panel.set_ylabel("position RMSE [mm]")
        panel.set_yscale("log")
        panel.grid(True, which="both", alpha=0.3)
        panel.set_title(f"{axis}: filled ok, open not ok, dashed margin")
    panels[0].legend()
    fig.suptitle(f"vehicle-ground link margins, {data['scenario']} ({data['form']} form, seed {data['seed']})")
    fig.tight_layout()
    fig.savefig(sys.argv[2], dpi=90)
    print(f"wrote {sys.argv[2]}")


if __name__ == "__main__":
    main()
