#!/usr/bin/env python3
"""One row of scripts/wire_acceptance.sh: the run in process (DIR/sim/log.csv) against the run
over the wire (DIR/veh/vehicle.csv, DIR/drv/drive.json), cross-track against the mission polyline
(start, then the waypoints) from the truth, until the goal is reached."""
import csv
import json
import math
import sys

import yaml


def polyline(scenario):
    with open(scenario) as f:
        sc = yaml.safe_load(f)
    start = sc.get("start", {})
    pts = [(start.get("x", 0.0), start.get("y", 0.0))] + [tuple(w) for w in sc["mission"]["waypoints"]]
    return pts


def dist_to_polyline(p, pts):
    best = math.inf
    for a, b in zip(pts, pts[1:]):
        ax, ay = a
        bx, by = b
        dx, dy = bx - ax, by - ay
        L2 = dx * dx + dy * dy
        u = 0.0 if L2 == 0 else max(0.0, min(1.0, ((p[0] - ax) * dx + (p[1] - ay) * dy) / L2))
        best = min(best, math.hypot(p[0] - ax - u * dx, p[1] - ay - u * dy))
    return best


def xt_rms(path, pts, every):
    s2, n = 0.0, 0
    with open(path) as f:
        for i, row in enumerate(csv.DictReader(f)):
            if i % every == 0:
                d = dist_to_polyline((float(row["x"]), float(row["y"])), pts)
                s2 += d * d
                n += 1
            if "goal reached" in row.get("event", ""):
                break
    return math.sqrt(s2 / n) if n else float("nan")


def main():
    scenario, d, name, ctrl = sys.argv[1:5]
    pts = polyline(scenario)
    sim = json.load(open(f"{d}/sim/summary.json"))
    veh = json.load(open(f"{d}/veh/summary.json"))
    drv = json.load(open(f"{d}/drv/drive.json"))
    xs = xt_rms(f"{d}/sim/log.csv", pts, 1)  # 50 ms rows
    xw = xt_rms(f"{d}/veh/vehicle.csv", pts, 5)  # 10 ms rows: every fifth
    diff = (xw - xs) / xs * 100.0 if xs > 0 else float("nan")
    print(f"| {name} | {ctrl} | {sim['completed']} | {veh['completed']} | {xs:.3f} | {xw:.3f} | "
          f"{diff:+.1f} % | {veh['watchdog_trips']} | {veh['frames_rejected']} | "
          f"{drv['loop_period_ms_p50']:.2f} / {drv['loop_period_ms_p99']:.2f} / "
          f"{drv['loop_period_ms_max']:.2f} | {drv['deadline_misses']} |")


if __name__ == "__main__":
    main()
