#!/usr/bin/env python3
"""Fleet benchmark: the cost of each vehicle, per deployment.

For each deployment (vehicle.deployment components: a process per component;
process: one quad-vehicle process per vehicle) and N in its sizes (--vehicles,
default 1,2,3; --process-vehicles, default 1,2,3,4,6), each discovery of
--discovery (SIMPLE, and Fast DDS's discovery server: up.sh
--discovery-server), --repeats times: deploy/up.sh --vehicles N flies a
hover; once every vehicle flies, a --seconds window measures each
vehicle's CPU (% of one core, all its processes, the control processes
apart from the recorder and the probe), RSS (per process and per vehicle), the machine's UDP datagrams per second (data and discovery: the
default transport is UDP on loopback); from the logs, the time from a
vehicle's first process start to its plant's first command (discovery and
matching of the whole loop); after down.sh, quad-report's summaries: each
vehicle's software-attributed deadline misses (over its whole flight, and in
the window from its recorded health) and sense-to-actuate p99; quad-fleet's
CPU and RSS (the fleet's separation failsafe, one process). Then
quadsim --vehicles N --jobs 1 for N = 1, 10, 100 (median wall time of 3).
Reads /proc in this process (no process starts while the fleet flies).
Prints a table and writes --json FILE (default bench_fleet.json;
docs/results/fleet.md: tools/gen_results.py --fleet FILE).
"""
import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CLK_TCK = os.sysconf("SC_CLK_TCK")


def fail(msg):
    print(f"bench_fleet: {msg}", file=sys.stderr)
    sys.exit(1)


def pids_of(vdir):
    out = {}
    pdir = os.path.join(vdir, "pids")
    for f in sorted(os.listdir(pdir)):
        with open(os.path.join(pdir, f)) as fh:
            out[f[:-4]] = int(fh.read().strip())
    return out


def cpu_ticks(pid):
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return int(fields[11]) + int(fields[12])  # utime + stime


def rss_kb(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return 0


def udp_datagrams():
    with open("/proc/net/snmp") as f:
        rows = [l.split() for l in f if l.startswith("Udp:")]
    head, vals = rows[0], rows[1]
    return int(vals[head.index("InDatagrams")])


def wall_of_log_line(line, day):
    m = re.match(r"\[(\d\d):(\d\d):(\d\d)\.(\d{3})\]", line)
    if not m:
        return None
    h, mi, s, ms = map(int, m.groups())
    return day + h * 3600 + mi * 60 + s + ms / 1000.0


def plant_log(vdir):
    """The log with the plant's lines: its own process's, or its vehicle process's."""
    own = os.path.join(vdir, "logs", "plant.log")
    return own if os.path.exists(own) else os.path.join(vdir, "logs", "vehicle.log")


def loop_closed_s(vdir):
    """Seconds from the vehicle's first process start to its plant's first command; None if not seen."""
    starts = []
    with open(os.path.join(vdir, "supervisor.jsonl")) as f:
        for line in f:
            e = json.loads(line)
            if e.get("event") == "start":
                starts.append(e["wall_time"])
    if not starts:
        return None
    t0 = min(starts)
    lt = time.localtime(t0)
    day = time.mktime((lt.tm_year, lt.tm_mon, lt.tm_mday, 0, 0, 0, 0, 0, -1))
    with open(plant_log(vdir)) as f:
        for line in f:
            if "first actuator command" in line:
                w = wall_of_log_line(line, day)
                return None if w is None else w - t0
    return None


def sim_offset_s(vdir):
    """Wall time minus the vehicle's sim time, from its recorder's progress lines (median); None if none."""
    offs = []
    log = os.path.join(vdir, "logs", "recorder.log")
    if not os.path.exists(log):  # the recorder a thread of the vehicle process
        log = os.path.join(vdir, "logs", "vehicle.log")
    with open(log) as f:
        for line in f:
            m = re.search(r"\[recorder\] \[info\] sim\s+([\d.]+) s", line)
            if not m:
                continue
            lt = time.localtime()
            w = wall_of_log_line(line, time.mktime((lt.tm_year, lt.tm_mon, lt.tm_mday, 0, 0, 0, 0, 0, -1)))
            if w is not None:
                offs.append(w - float(m.group(1)))
    return statistics.median(offs) if offs else None


def window_misses(vdir, wall0, wall1):
    """Software-attributed deadline misses of every component between two wall times (quad-report's
    data/health.csv: cumulative counts per health sample, at rates.health_hz), or None without the data."""
    off, path = sim_offset_s(vdir), os.path.join(vdir, "data", "health.csv")
    if off is None or not os.path.exists(path):
        return None
    sim0, sim1 = wall0 - off, wall1 - off
    at0, at1 = {}, {}
    with open(path) as f:
        head = f.readline().strip().split(",")
        ti, ii, mi = head.index("sim_time"), head.index("instance"), head.index("deadline_missed_software")
        for line in f:
            r = line.strip().split(",")
            t, inst, n = float(r[ti]), r[ii], int(r[mi])
            if t <= sim0:
                at0[inst] = n
            if t <= sim1:
                at1[inst] = n
    return sum(n - at0.get(inst, 0) for inst, n in at1.items())


def wait_flying(vdirs, timeout_s):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if all(os.path.exists(plant_log(v)) and "first actuator command" in open(plant_log(v)).read() for v in vdirs):
            return True
        time.sleep(0.5)
    return False


def fly(n, seconds, work, domain, discovery, deployment, sets=()):
    out = os.path.join(work, f"fleet{n}_{discovery}_{deployment}")
    duration = seconds + 20 + 3 * n
    subprocess.run([os.path.join(ROOT, "deploy", "up.sh"), "--vehicles", str(n), "--scenario", "hover", "--duration", str(duration),
                    "--out", out, "--domain", str(domain), "--set", f"scenario.window_s=[6,{duration}]",
                    "--set", f"vehicle.deployment={deployment}"] +
                   (["--discovery-server"] if discovery == "server" else []) + [x for kv in sets for x in ("--set", kv)],
                   check=True, stdout=subprocess.DEVNULL)
    try:
        names = open(os.path.join(out, "fleet")).read().split()
        vdirs = [os.path.join(out, "vehicles", v) for v in names]
        if not wait_flying(vdirs, 60):
            fail(f"{n} vehicles: not every plant got its first command within 60 s")
        time.sleep(3)
        pids = {v: pids_of(d) for v, d in zip(names, vdirs)}
        monitor = pids_of(out).get("fleet")  # quad-fleet, the separation failsafe (a fleet of 2 or more)
        if monitor and not os.path.exists(f"/proc/{monitor}"):
            fail(f"{n} vehicles: quad-fleet (pid {monitor}) is not running: {out}/logs/fleet.log")
        t0, w0, u0 = time.monotonic(), time.time(), udp_datagrams()
        c0 = {v: {c: cpu_ticks(p) for c, p in ps.items()} for v, ps in pids.items()}
        m0 = cpu_ticks(monitor) if monitor else 0
        time.sleep(seconds)
        t1, w1, u1 = time.monotonic(), time.time(), udp_datagrams()
        c1 = {v: {c: cpu_ticks(p) for c, p in ps.items()} for v, ps in pids.items()}
        m1 = cpu_ticks(monitor) if monitor else 0
        rss = {v: {c: rss_kb(p) / 1024.0 for c, p in ps.items()} for v, ps in pids.items()}
        monitor_rss = rss_kb(monitor) / 1024.0 if monitor else None
    finally:
        subprocess.run([os.path.join(ROOT, "deploy", "down.sh"), out], stdout=subprocess.DEVNULL, check=False)
    subprocess.run([os.path.join(os.environ.get("BUILD_DIR", os.path.join(ROOT, "build")), "quad-report"), out, "--no-plots"],
                   stdout=subprocess.DEVNULL, check=False)
    wall = t1 - t0
    vehicles = []
    for v, d in zip(names, vdirs):
        cpu = {c: 100.0 * (c1[v][c] - c0[v][c]) / CLK_TCK / wall for c in c0[v]}
        with open(os.path.join(d, "summary.json")) as f:
            s = json.load(f)
        # A component whose health never reached the recorder (its housekeeping
        # thread starved on a saturated CPU) has no figures: None, not 0.
        timing = s.get("timing", {})
        complete = all(c in timing for c in ("plant", "sensors", "observer", "attitude", "position", "trajectory"))
        misses = sum(t.get("deadline_missed_software", 0) for t in timing.values()) if complete else None
        vehicles.append({"name": v, "cpu_percent": sum(cpu.values()),
                         "cpu_percent_control": sum(x for c, x in cpu.items() if c not in ("recorder", "probe")),
                         "cpu_by_process_percent": cpu, "rss_by_process_mb": rss[v],
                         "rss_control_mb": sum(x for c, x in rss[v].items() if c not in ("recorder", "probe")),
                         "rss_mb": sum(rss[v].values()), "rss_max_process_mb": max(rss[v].values()),
                         "rss_max_process": max(rss[v], key=rss[v].get),
                         "start_to_first_command_s": loop_closed_s(d), "software_misses": misses,
                         "software_misses_window": window_misses(d, w0, w1) if complete else None,
                         "e2e_p99_us": (s.get("e2e_latency_us") or {}).get("p99"), "verdict": s.get("verdict"),
                         "health_missing": sorted(c for c in ("plant", "sensors", "observer", "attitude", "position", "trajectory")
                                                  if c not in timing)})
    fleet_monitor = {"cpu_percent": 100.0 * (m1 - m0) / CLK_TCK / wall, "rss_mb": monitor_rss} if monitor else None
    return {"vehicles": n, "discovery": discovery, "deployment": deployment, "window_s": wall, "udp_datagrams_per_s": (u1 - u0) / wall,
            "per_vehicle": vehicles, "fleet_monitor": fleet_monitor}


def quadsim_speed(build, n):
    walls = []
    for _ in range(3):
        t = time.monotonic()
        subprocess.run([os.path.join(build, "quadsim"), "--vehicles", str(n), "--jobs", "1", "--quiet"], check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        walls.append(time.monotonic() - t)
    wall = statistics.median(walls)
    return {"vehicles": n, "sim_s": 50.0, "wall_s": wall, "realtime_factor": 50.0 / wall}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=int, default=15, help="measurement window once every vehicle flies [s] (>= 5)")
    ap.add_argument("--vehicles", default="1,2,3", help="fleet sizes with a process per component, e.g. 1,2,3")
    ap.add_argument("--process-vehicles", default="1,2,3,4,6,8", help="fleet sizes with a process per vehicle")
    ap.add_argument("--discovery", default="simple,server", help="simple, server or both")
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--json", default="bench_fleet.json")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="a profile key for every vehicle (repeatable)")
    ap.add_argument("--keep", metavar="DIR", help="keep the flights' run folders in DIR (default: removed)")
    a = ap.parse_args()
    try:
        sizes = {"components": [int(x) for x in a.vehicles.split(",") if x],
                 "process": [int(x) for x in a.process_vehicles.split(",") if x]}
    except ValueError:
        ap.error("--vehicles and --process-vehicles expect counts, e.g. 1,2,3")
    discoveries = a.discovery.split(",")
    if a.seconds < 5 or a.repeats < 1 or any(n < 1 or n > 8 for ns in sizes.values() for n in ns):
        ap.error("--seconds >= 5, --repeats >= 1, fleet sizes 1-8")
    if not discoveries or any(d not in ("simple", "server") for d in discoveries):
        ap.error("--discovery: simple, server or simple,server")
    subprocess.run([os.path.join(ROOT, "tools", "setup.sh")], check=True)
    subprocess.run([os.path.join(ROOT, "tools", "build.sh")], check=True, stdout=subprocess.DEVNULL)
    build = os.environ.get("BUILD_DIR", os.path.join(ROOT, "build"))
    flights = []
    with tempfile.TemporaryDirectory(prefix="bench_fleet.") as tmp:
        work = os.path.abspath(a.keep) if a.keep else tmp
        for r in range(a.repeats):
            for deployment, ns in sizes.items():
                for discovery in discoveries:
                    for n in ns:
                        print(f"bench_fleet: round {r + 1}/{a.repeats}: {n} vehicle(s), deployment {deployment}, {discovery} discovery, "
                              f"{a.seconds} s window", flush=True)
                        f = fly(n, a.seconds, os.path.join(work, f"r{r}"), 40 + os.getpid() % 100, discovery, deployment, a.set)
                        f["round"] = r
                        flights.append(f)
    speed = [quadsim_speed(build, n) for n in (1, 10, 100)]
    print(f"{'N':>3} {'vehicle':>8} {'cpu %':>7} {'ctl cpu %':>9} {'rss MB':>7} {'ctl rss MB':>10} {'max proc MB':>11} {'to 1st cmd s':>12} "
          f"{'sw misses':>9} {'e2e p99 us':>10}")
    for f in flights:
        for v in f["per_vehicle"]:
            print(f"{f['vehicles']:>3} {v['name']:>8} {v['cpu_percent']:7.1f} {v['cpu_percent_control']:9.1f} {v['rss_mb']:7.0f} {v['rss_control_mb']:10.0f} "
                  f"{v['rss_max_process_mb']:11.0f} {v['start_to_first_command_s'] or float('nan'):12.2f} "
                  f"{v['software_misses'] if v['software_misses'] is not None else '-':>9} "
                  f"{v['e2e_p99_us'] or float('nan'):10.0f}")
        print(f"    UDP datagrams/s with {f['vehicles']} vehicle(s), {f['deployment']}, {f['discovery']} discovery: {f['udp_datagrams_per_s']:.0f}")
    for s in speed:
        print(f"quadsim --vehicles {s['vehicles']} --jobs 1: 50 s in {s['wall_s']:.3f} s wall, {s['realtime_factor']:.1f}x real time")
    with open(a.json, "w") as f:
        json.dump({"seconds": a.seconds, "repeats": a.repeats, "sizes": sizes, "discovery": discoveries, "sets": a.set, "flights": flights,
                   "quadsim": speed}, f, indent=1)
        f.write("\n")
    print(f"bench_fleet: wrote {a.json}")


if __name__ == "__main__":
    main()
