#!/usr/bin/env python3
"""For every run of a `vcm trial` folder that did not complete: the first waypoint the truth did
not reach, how close the truth and the estimate came to it, and the estimate's error and 1-sigma
at the estimate's closest pass. It tells a controller that passed wide (both far) from an estimate
that was off (the estimate close, the truth far). Markdown on stdout.

Usage: missed_waypoints.py TRIAL_DIR   (reads TRIAL_DIR/scenarios/NAME.json, the waypoints the
trial wrote for its report, and runs/NAME/*/seed-*/{summary.json,log.csv}). Standard library only.
"""
import csv
import glob
import json
import math
import os
import sys


def main(trial):
    print("| run | waypoint | truth's closest [m] | estimate's closest [m] | estimate's error there [m] "
          "| 1-sigma [m] |")
    print("|---|---|---|---|---|---|")
    for sf in sorted(glob.glob(os.path.join(trial, "runs", "*", "*", "seed-*", "summary.json"))):
        with open(sf) as f:
            s = json.load(f)
        if s["completed"]:
            continue
        name = s["scenario"]
        path = os.path.join(trial, "scenarios", name + ".json")
        if not os.path.exists(path):
            print("%s: no %s" % (name, path), file=sys.stderr)
            continue
        with open(path) as f:
            waypoints = json.load(f).get("waypoints") or []
        k = s["waypoints_reached"]
        if k >= len(waypoints):
            continue
        wx, wy = waypoints[k]
        with open(os.path.join(os.path.dirname(sf), "log.csv"), newline="") as f:
            rows = list(csv.DictReader(f))
        if not rows:
            continue
        dist = lambda r, a, b: math.hypot(float(r[a]) - wx, float(r[b]) - wy)
        bt = min(rows, key=lambda r: dist(r, "x", "y"))
        be = min(rows, key=lambda r: dist(r, "est_x", "est_y"))
        err = math.hypot(float(be["est_x"]) - float(be["x"]), float(be["est_y"]) - float(be["y"]))
        label = s["solver"] or s["controller"]
        print("| %s seed %d, %s | %d of %d | %.2f | %.2f | %.2f | %s |" % (
            name, s["seed"], label, k + 1, s["waypoints_total"], dist(bt, "x", "y"),
            dist(be, "est_x", "est_y"), err, be.get("est_sigma", "")))


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
