#!/usr/bin/env python3
"""Plots and report.md for a run folder (called by quad-report).

    plot_report.py RUN_DIR DATA_DIR

Reads DATA_DIR/*.csv (written by quad-report from recording.mcap) and
RUN_DIR/summary.json; writes RUN_DIR/plots/*.png and RUN_DIR/report.md:
the paper's Figures 4-16 equivalents (paths, position/attitude vs reference,
tracking errors, control inputs, true vs estimated disturbances) plus loop
timing and latency per component/topic, with markers where a controller
swap, a failover or a failsafe happened.
"""
import csv
import json
import os
import re
import sys

from report_links import link_latency  # no plotting there: netns_test imports it
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402
import numpy as np  # noqa: E402


def load(path):
    if not os.path.exists(path):
        return None
    with open(path) as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return None
    out = {}
    for k in rows[0]:
        try:
            out[k] = np.array([float(r[k]) for r in rows])
        except ValueError:
            out[k] = [r[k] for r in rows]
    return out


def interp(t_src, v_src, t):
    return np.interp(t, t_src, v_src)


def event_marks(events):
    marks = []
    for e in events:
        m = re.search(r"t=([0-9.]+) (.*)", e)
        if m and any(w in m.group(2) for w in ("accepted", "owner", "failsafe")):
            marks.append((float(m.group(1)), m.group(2)[:40]))
    return marks


def mark(ax, marks):
    for t, label in marks:
        ax.axvline(t, color="tab:red", lw=0.8, ls="--", alpha=0.7)
    if marks:
        ax.text(0.99, 0.98, f"{len(marks)} event(s): dashed", transform=ax.transAxes, ha="right", va="top", fontsize=7, color="tab:red")


def main(run, data):
    plots = os.path.join(run, "plots")
    os.makedirs(plots, exist_ok=True)
    s = json.load(open(os.path.join(run, "summary.json")))
    ts, ref = load(os.path.join(data, "true_state.csv")), load(os.path.join(data, "reference.csv"))
    sp, cmd = load(os.path.join(data, "attitude_setpoint.csv")), load(os.path.join(data, "actuator_cmd.csv"))
    est, health = load(os.path.join(data, "disturbance_estimate.csv")), load(os.path.join(data, "health.csv"))
    marks = event_marks(s.get("events", []))
    figs = []

    def save(fig, name, caption):
        fig.tight_layout()
        fig.savefig(os.path.join(plots, name), dpi=110)
        plt.close(fig)
        figs.append((name, caption))

    if ts is not None and ref is not None:
        t = ts["sim_time"]
        rx, ry, rz = (interp(ref["sim_time"], ref[k], t) for k in ("x", "y", "z"))
        fig = plt.figure(figsize=(7, 5.5))
        ax = fig.add_subplot(projection="3d")
        ax.plot(rx, ry, rz, "k--", lw=1, label="reference")
        ax.plot(ts["x"], ts["y"], ts["z"], "tab:blue", lw=1, label="vehicle")
        ax.set_xlabel("x [m]"); ax.set_ylabel("y [m]"); ax.set_zlabel("z [m]")
        ax.set_title(f"3D path: {s['scenario']} / {s['controller']}"); ax.legend()
        save(fig, "path_3d.png", "3D path against the reference (paper Fig. 16)")
        fig, ax = plt.subplots(figsize=(6, 5.5))
        ax.plot(rx, ry, "k--", lw=1, label="reference"); ax.plot(ts["x"], ts["y"], "tab:blue", lw=1, label="vehicle")
        ax.set_xlabel("x [m]"); ax.set_ylabel("y [m]"); ax.set_aspect("equal", "datalim"); ax.grid(alpha=0.3)
        ax.set_title("x-y path"); ax.legend()
        save(fig, "path_xy.png", "x-y path (paper Fig. 9)")
        fig, axs = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
        for ax, k, r in zip(axs, ("x", "y", "z"), (rx, ry, rz)):
            ax.plot(t, r, "k--", lw=1, label=f"{k}_d"); ax.plot(t, ts[k], "tab:blue", lw=1, label=k)
            ax.set_ylabel(f"{k} [m]"); ax.grid(alpha=0.3); ax.legend(loc="upper left", fontsize=8); mark(ax, marks)
        axs[-1].set_xlabel("sim time [s]"); axs[0].set_title("Position vs reference (paper Fig. 4, 11)")
        save(fig, "position.png", "Position against the reference")
        fig, axs = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
        for ax, k, r in zip(axs, ("x", "y", "z"), (rx, ry, rz)):
            ax.plot(t, 1e3 * (ts[k] - r), "tab:blue", lw=0.8)
            ax.set_ylabel(f"e_{k} [mm]"); ax.grid(alpha=0.3); mark(ax, marks)
            w = s["window_s"]; ax.axvspan(w[0], w[1], color="0.9", zorder=-1)
        axs[-1].set_xlabel("sim time [s]"); axs[0].set_title("Tracking errors (grey: metrics window) (paper Fig. 6, 12)")
        save(fig, "tracking_error.png", "Tracking errors")
    if ts is not None and sp is not None:
        t = ts["sim_time"]
        fig, axs = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
        for ax, k in zip(axs, ("phi", "theta", "psi")):
            ax.plot(sp["sim_time"], np.degrees(sp[f"{k}_d"]), "k--", lw=1, label=f"{k}_d")
            ax.plot(t, np.degrees(ts[k]), "tab:orange", lw=0.8, label=k)
            ax.set_ylabel(f"{k} [deg]"); ax.grid(alpha=0.3); ax.legend(loc="upper left", fontsize=8); mark(ax, marks)
        axs[-1].set_xlabel("sim time [s]"); axs[0].set_title("Attitude vs command-filtered setpoint (paper Fig. 5, 14)")
        save(fig, "attitude.png", "Attitude against its setpoint")
    ekf, ekf_status = load(os.path.join(data, "estimate.csv")), load(os.path.join(data, "estimator_status.csv"))
    if ts is not None and ekf is not None and ekf_status is not None:
        # The EKF at its horizon (where its covariance holds) against the truth then, with +-3 sigma.
        # From 1 s on: the initial uncertainty (0.5 m) would set the scale.
        keep = ekf_status["horizon_time"] > ekf_status["horizon_time"][0] + 1.0
        th = ekf_status["horizon_time"][keep]
        fig, axs = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
        for ax, k in zip(axs, ("x", "y", "z")):
            err = 1e3 * (ekf_status[k][keep] - interp(ts["sim_time"], ts[k], th))
            band = 3e3 * ekf_status[f"s{k}"][keep]
            ax.fill_between(th, -band, band, color="tab:blue", alpha=0.2, lw=0, label="+-3 sigma")
            ax.plot(th, err, "tab:blue", lw=0.8, label=f"{k} estimate - truth")
            ax.set_ylabel(f"{k} [mm]"); ax.grid(alpha=0.3); ax.legend(loc="upper left", fontsize=8); mark(ax, marks)
        axs[-1].set_xlabel("sim time of the filter's horizon [s] (from 1 s after its start)")
        axs[0].set_title("Estimator: position error at the horizon and its 3-sigma band")
        save(fig, "estimator.png", "The EKF's position error against the truth, with its 3-sigma band")
    if cmd is not None:
        fig, axs = plt.subplots(4, 1, figsize=(9, 8), sharex=True)
        for ax, k, unit in zip(axs, ("u1", "uphi", "utheta", "upsi"), ("N", "N m", "N m", "N m")):
            ax.plot(cmd["sim_time"], cmd[k], "tab:green", lw=0.6); ax.set_ylabel(f"{k} [{unit}]"); ax.grid(alpha=0.3); mark(ax, marks)
        axs[-1].set_xlabel("sim time [s]"); axs[0].set_title("Control inputs, achieved after the mixer (paper Fig. 7, 15)")
        save(fig, "inputs.png", "Control inputs")
    if ts is not None and est is not None:
        fig, axs = plt.subplots(3, 2, figsize=(11, 7), sharex=True)
        for ax, k in zip(axs.T.flat, ("x", "y", "z", "phi", "theta", "psi")):
            ax.plot(ts["sim_time"], ts[f"d_{k}"], "k", lw=0.8, label="true (lumped)")
            ax.plot(est["sim_time"], est[k], "tab:red", lw=0.8, alpha=0.8, label="estimate")
            unit = "m/s^2" if k in ("x", "y", "z") else "rad/s^2"
            ax.set_ylabel(f"Delta_{k} [{unit}]"); ax.grid(alpha=0.3); mark(ax, marks)
        axs[0, 0].legend(fontsize=8); axs[-1, 0].set_xlabel("sim time [s]"); axs[-1, 1].set_xlabel("sim time [s]")
        fig.suptitle("True vs estimated disturbances (paper Fig. 8, 13)")
        save(fig, "disturbances.png", "True and estimated disturbances")
    timing = s.get("timing", {})
    if timing:
        names = list(timing)
        p50 = [timing[n]["period_error_us"]["p50"] for n in names]
        p99 = [timing[n]["period_error_us"]["p99"] for n in names]
        mx = [timing[n]["period_error_us"]["max"] for n in names]
        fig, ax = plt.subplots(figsize=(9, 4))
        xs = np.arange(len(names))
        ax.bar(xs - 0.25, p50, 0.25, label="p50"); ax.bar(xs, p99, 0.25, label="p99"); ax.bar(xs + 0.25, mx, 0.25, label="max")
        ax.set_yscale("log"); ax.set_xticks(xs, names, rotation=20); ax.set_ylabel("|period error| [us]")
        ax.set_title("Loop period error per component"); ax.legend(); ax.grid(alpha=0.3, axis="y")
        save(fig, "loop_timing.png", "Loop period error per component")
    lat = s.get("latency_us", {})
    if lat:
        names = list(lat)
        fig, ax = plt.subplots(figsize=(9, 4))
        xs = np.arange(len(names))
        ax.bar(xs - 0.2, [lat[n]["p50"] for n in names], 0.4, label="p50")
        ax.bar(xs + 0.2, [lat[n]["p99"] for n in names], 0.4, label="p99")
        ax.set_xticks(xs, [n.split("/")[-1] for n in names], rotation=20); ax.set_ylabel("one-way latency [us]")
        e2e = s.get("e2e_latency_us")
        ax.set_title("Latency per topic (worst reader)" + (f"; sense->actuate p50 {e2e['p50']:.0f} us, p99 {e2e['p99']:.0f} us" if e2e else ""))
        ax.legend(); ax.grid(alpha=0.3, axis="y")
        save(fig, "latency.png", "One-way latency per topic")
    links = link_latency(s)
    link_names = sorted({r[0] for r in links})
    if links:
        names = link_names
        colour = {n: c for n, c in zip(names, ["tab:red", "tab:blue", "tab:green", "tab:orange"])}
        fig, ax = plt.subplots(figsize=(10, 0.32 * len(links) + 1.5))
        ys = np.arange(len(links))
        for y, (link, topic, reader, st) in zip(ys, links):
            ax.barh(y, st["p99"], 0.8, color=colour[link], alpha=0.35)
            ax.barh(y, st["p50"], 0.8, color=colour[link])
        ax.set_yticks(ys, [f"{t.split('/')[-1]} -> {r}" for _, t, r, _ in links], fontsize=7)
        ax.set_xscale("log"); ax.set_xlabel("one-way latency [us] (solid p50, light p99)"); ax.grid(alpha=0.3, axis="x")
        ax.legend(handles=[Patch(color=colour[n], label=n) for n in names], fontsize=8,
                  loc="upper left", bbox_to_anchor=(1.01, 1.0))
        net = s["deployment"].get("link", {}).get("netem", "")
        ax.set_title("Latency per link" + (f" (link: {net})" if net else " (link unimpaired)"))
        save(fig, "latency_links.png", "Latency per link")
    if health is not None:
        fig, ax = plt.subplots(figsize=(9, 4))
        inst = health["instance"]
        split = "deadline_missed_software" in health
        for k, name in enumerate(sorted(set(inst))):
            idx = [i for i, n in enumerate(inst) if n == name]
            color = f"C{k % 10}"
            if split:  # our gap check, split by the machine-stall probe (docs/timing.md#attribution)
                ax.plot(health["sim_time"][idx], health["deadline_missed_software"][idx], lw=1.2, color=color, label=f"{name} software")
                ax.plot(health["sim_time"][idx], health["deadline_missed_machine"][idx], lw=1, ls="--", color=color, label=f"{name} machine")
            else:
                ax.plot(health["sim_time"][idx], health["deadline_missed"][idx], lw=1, color=color, label=name)
        ax.set_xlabel("sim time [s]"); ax.set_ylabel("deadline misses (cumulative)"); ax.grid(alpha=0.3); ax.legend(fontsize=7, ncol=2)
        m = s.get("machine")
        mark(ax, marks); ax.set_title("Deadline misses: software (solid) and machine stalls (dashed)" +
                                      (f"; probe p99 {m['stall_p99_us']:.0f} us, {m['stalls_over_2ms']} stalls >= 2 ms" if m else ""))
        save(fig, "deadlines.png", "Deadline misses per component over time")

    r, mx, a = s["tracking"]["rmse_m"], s["tracking"]["max_m"], s["tracking"]["rmse_rad"]
    lines = [f"# Run report: {s['scenario']} / {s['controller']} ({s.get('form', '')}, {s['mode']})", "",
             f"Verdict: **{s['verdict']}**; metrics window {s['window_s'][0]}-{s['window_s'][1]} s of {s['duration_s']:.1f} s.", "",
             "| | x | y | z |", "|---|---|---|---|",
             "| position RMSE [mm] | %.2f | %.2f | %.2f |" % (1e3 * r["x"], 1e3 * r["y"], 1e3 * r["z"]),
             "| position max [mm] | %.2f | %.2f | %.2f |" % (1e3 * mx["x"], 1e3 * mx["y"], 1e3 * mx["z"]), "",
             "Attitude RMSE [mrad]: phi %.2f, theta %.2f, psi %.2f. " % (1e3 * a["phi"], 1e3 * a["theta"], 1e3 * a["psi"]),
             "Observer RMSE: " + ", ".join(f"{k} {v:.3f}" for k, v in s["observer"]["rmse"].items()) + ".", ""]
    if timing:
        lines += ["| component | rate [Hz] | period error p50 / p99 / max [us] | deadline misses (DDS) | software / machine (gap check) |", "|---|---|---|---|---|"]
        for n, v in timing.items():
            pe = v["period_error_us"]
            lines.append(f"| {n} | {v['rate_hz']:.1f} | {pe['p50']:.0f} / {pe['p99']:.0f} / {pe['max']:.0f} | {v['deadline_missed']} | "
                         f"{v.get('deadline_missed_software', '-')} / {v.get('deadline_missed_machine', '-')} |")
        lines.append("")
        if s.get("machine"):
            m = s["machine"]
            lines += [f"Machine (quad-probe, 1 kHz at FIFO 99 per CPU): lateness p50 {m['stall_p50_us']:.0f} us, "
                      f"p99 {m['stall_p99_us']:.0f} us, max {m['stall_max_us']:.0f} us, {m['stalls_over_2ms']} stalls of 2 ms or more, "
                      f"{m.get('slowdowns', 0)} slowdowns (lost while on time, p99 {m.get('slowdown_lost_p99_us', 0):.0f} us), "
                      f"{m.get('kdamond_passes', 0)} kernel DAMON passes (run p99 {m.get('kdamond_pass_p99_us', 0):.0f} us).", ""]
    if s.get("e2e_latency_us"):
        e = s["e2e_latency_us"]
        lines += [f"Sense-to-actuate latency: p50 {e['p50']:.0f} us, p99 {e['p99']:.0f} us, max {e['max']:.0f} us.", ""]
    if links:
        lines += ["Latency per link (per reader and topic; the link's median p50 and worst p99):", "",
                  "| link | streams | p50 median [us] | p99 worst [us] |", "|---|---|---|---|"]
        for n in link_names:
            sel = [r[3] for r in links if r[0] == n]
            lines.append(f"| {n} | {len(sel)} | {float(np.median([x['p50'] for x in sel])):.0f} | {max(x['p99'] for x in sel):.0f} |")
        lines.append("")
    if s.get("events"):
        lines += ["Events:", ""] + [f"- {e}" for e in s["events"]] + [""]
    for name, caption in figs:
        lines += [f"## {caption}", "", f"![{caption}](plots/{name})", ""]
    open(os.path.join(run, "report.md"), "w").write("\n".join(lines))
    print(f"plot_report: {len(figs)} plots in {plots}, report {os.path.join(run, 'report.md')}")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    main(sys.argv[1], sys.argv[2])
