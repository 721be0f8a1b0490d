#!/usr/bin/env python3
"""Reads OUT_DIR/scenarios/index.json and OUT_DIR/runs/<scenario>-<slip|noslip>/{log.csv,
summary.json} (scripts/estimator_acceptance.sh) and prints Markdown: one row per scenario and
outage, then a summary. Standard library only.

Per outage [t0, t1): drift = position error of the estimate at the last step before t1 over the
distance the truth drove in the outage (%); rms = position error rms over its steps. slip rms =
the estimated track slips against the truth, both tracks, over |vx| > 1 m/s as the runtime's
est_slip_rms, without the steps where both brakes are at 0.95 or more (full-brake stops). An outage
in which the truth drove less than 20 m (bogged down) has no drift figure. NEES of
(x, y, yaw) from log.csv's est_var_x .. est_var_yaw, every step after the first second with a
covariance: the share inside the two-sided 95 % band of chi-square(3), [0.216, 9.348], and above
it (over-confident), through the outages and over the whole run.
"""
import csv
import json
import math
import os
import statistics
import sys


def read_log(path):
    with open(path, newline="") as f:
        r = csv.reader(f)
        head = next(r)
        col = {k: i for i, k in enumerate(head)}
        rows = []
        for v in r:
            if len(v) < len(head) - 1:
                continue
            rows.append(v)
    return col, rows


def fnum(v):
    try:
        return float(v)
    except ValueError:
        return math.nan


NEES_LO, NEES_HI = 0.2158, 9.348
# An outage in which the truth drove less than this (a vehicle bogged down) has no drift figure.
MIN_DRIFT_DISTANCE_M = 20.0
COV_COLS = ("est_var_x", "est_cov_xy", "est_cov_x_yaw", "est_var_y", "est_cov_y_yaw", "est_var_yaw")


def nees3(e, c):
    """e' P^-1 e for the symmetric 3x3 P given as (xx, xy, x_yaw, yy, y_yaw, yaw_yaw)."""
    a, b, cc, d, f, h = c
    # cofactors of [[a b cc] [b d f] [cc f h]]
    c00, c01, c02 = d * h - f * f, -(b * h - f * cc), b * f - d * cc
    c11, c12, c22 = a * h - cc * cc, -(a * f - b * cc), a * d - b * b
    det = a * c00 + b * c01 + cc * c02
    if not det > 0.0:
        return math.nan
    x, y, z = e
    q = (c00 * x * x + c11 * y * y + c22 * z * z + 2 * (c01 * x * y + c02 * x * z + c12 * y * z))
    return q / det


def analyse(run_dir, outages):
    col, rows = read_log(os.path.join(run_dir, "log.csv"))
    g = lambda v, k: fnum(v[col[k]])
    res = {"outages": []}
    # NEES: counts (steps, inside, above) in the outages and over the run
    nees = {"outage": [0, 0, 0], "all": [0, 0, 0]}
    if all(k in col for k in COV_COLS):
        for v in rows:
            t = g(v, "t")
            if t <= 1.0 or v[col["est_var_x"]] == "":
                continue
            e = (g(v, "est_x") - g(v, "x"), g(v, "est_y") - g(v, "y"),
                 math.remainder(g(v, "est_yaw") - g(v, "yaw"), 2 * math.pi))
            q = nees3(e, [g(v, k) for k in COV_COLS])
            if not math.isfinite(q):
                continue
            keys = ["all"] + (["outage"] if any(t0 <= t < t1 for t0, t1 in outages) else [])
            for k in keys:
                nees[k][0] += 1
                nees[k][1] += NEES_LO <= q <= NEES_HI
                nees[k][2] += q > NEES_HI
    for k, (n, i, a) in nees.items():
        res["nees_in_" + k] = i / n if n else math.nan
        res["nees_above_" + k] = a / n if n else math.nan
    for t0, t1 in outages:
        dist, last, err_end, sq, n, lost = 0.0, None, math.nan, 0.0, 0, False
        for v in rows:
            t = g(v, "t")
            if t < t0 or t >= t1:
                continue
            lost = lost or "estimate lost" in v[col["event"]]
            x, y, ex, ey = g(v, "x"), g(v, "y"), g(v, "est_x"), g(v, "est_y")
            if last is not None:
                dist += math.hypot(x - last[0], y - last[1])
            last = (x, y)
            if ex == 0.0 and ey == 0.0:  # no estimate (before the first fix or lost)
                continue
            e = math.hypot(ex - x, ey - y)
            err_end = e
            sq += e * e
            n += 1
        res["outages"].append({
            "dist_m": dist,
            "end_err_m": err_end,
            "drift_pct": 100.0 * err_end / dist if dist >= MIN_DRIFT_DISTANCE_M else math.nan,
            "rms_m": math.sqrt(sq / n) if n else math.nan,
            "lost": lost,
        })
    sq, n = 0.0, 0
    for v in rows:
        if abs(g(v, "vx")) <= 1.0:
            continue
        if g(v, "brake_l") >= 0.95 and g(v, "brake_r") >= 0.95:
            continue
        if g(v, "est_x") == 0.0 and g(v, "est_y") == 0.0:
            continue
        for k in ("l", "r"):
            d = g(v, "est_slip_" + k) - g(v, "slip_" + k)
            if math.isfinite(d):
                sq += d * d
                n += 1
    res["slip_rms"] = math.sqrt(sq / n) if n else math.nan
    with open(os.path.join(run_dir, "summary.json")) as f:
        res["summary"] = json.load(f)
    return res


def fmt(v, f="%.2f"):
    return "-" if v is None or not math.isfinite(v) else f % v


def stats_line(name, xs, f="%.2f"):
    xs = [x for x in xs if math.isfinite(x)]
    if not xs:
        return "| %s | - | - | - | - |" % name
    return "| %s | %s | %s | %s | %d |" % (name, f % statistics.mean(xs), f % statistics.median(xs),
                                          f % max(xs), len(xs))


def main():
    out = sys.argv[1]
    seed = sys.argv[sys.argv.index("--seed") + 1] if "--seed" in sys.argv else "?"
    with open(os.path.join(out, "scenarios", "index.json")) as f:
        index = json.load(f)
    print("| scenario | m/s | outage [s] | soils in it (predicted) | driven [m] | slip drift [%] | "
          "noslip drift [%] | slip rms [m] | noslip rms [m] | rms ratio | slip est_slip_rms | "
          "noslip est_slip_rms | lost in it (slip/noslip) | completed (slip/noslip) | "
          "slip NEES in band, outages / run [%] |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    drift = {"slip": [], "noslip": []}
    rms = {"slip": [], "noslip": []}
    ratio, slip_rms = [], {"slip": [], "noslip": []}
    nees = {"in_outage": [], "in_all": [], "above_outage": [], "above_all": []}
    lost = {"slip": 0, "noslip": 0}
    done = {"slip": 0, "noslip": 0}
    exceptions = {"slip": 0, "noslip": 0}
    n_sc = 0
    for s in index["scenarios"]:
        name = s["file"][:-5]
        outs = [(o["t0"], o["t1"]) for o in s["outages"]]
        r = {}
        for e in ("slip", "noslip"):
            d = os.path.join(out, "runs", "%s-%s" % (name, e))
            if os.path.exists(os.path.join(d, "summary.json")):
                r[e] = analyse(d, outs)
        if len(r) < 2:
            continue
        n_sc += 1
        for e in ("slip", "noslip"):
            slip_rms[e].append(r[e]["slip_rms"])
            done[e] += 1 if r[e]["summary"]["completed"] else 0
            exceptions[e] += r[e]["summary"].get("exceptions") or 0
        for k in nees:
            nees[k].append(r["slip"]["nees_" + k])
        for i, o in enumerate(s["outages"]):
            a, b = r["slip"]["outages"][i], r["noslip"]["outages"][i]
            q = a["rms_m"] / b["rms_m"] if b["rms_m"] and math.isfinite(b["rms_m"]) else math.nan
            for e, x in (("slip", a), ("noslip", b)):
                lost[e] += 1 if x["lost"] else 0
                drift[e].append(x["drift_pct"])
                rms[e].append(x["rms_m"])
            ratio.append(q)
            first = i == 0
            print("| %s | %s | %g-%g | %s | %.0f | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |" % (
                name if first else "", fmt(s["speed_mps"], "%.1f") if first else "", o["t0"],
                o["t1"], " > ".join(o["soils"]), a["dist_m"], fmt(a["drift_pct"]),
                fmt(b["drift_pct"]), fmt(a["rms_m"]), fmt(b["rms_m"]), fmt(q),
                fmt(r["slip"]["slip_rms"], "%.4f") if first else "",
                fmt(r["noslip"]["slip_rms"], "%.4f") if first else "",
                "%s/%s" % tuple("lost" if x["lost"] else "-" for x in (a, b)),
                ("%s/%s" % tuple("yes" if r[e]["summary"]["completed"] else "no"
                                 for e in ("slip", "noslip"))) if first else "",
                ("%s / %s" % (fmt(100 * r["slip"]["nees_in_outage"], "%.1f"),
                              fmt(100 * r["slip"]["nees_in_all"], "%.1f"))) if first else ""))
    print()
    print("Seed %s: %d scenarios, %d outages." % (seed, n_sc, len(ratio)))
    print()
    print("| metric | mean | median | max | n |")
    print("|---|---|---|---|---|")
    print(stats_line("slip drift at outage end [%]", drift["slip"]))
    print(stats_line("noslip drift at outage end [%]", drift["noslip"]))
    print(stats_line("slip position rms in outages [m]", rms["slip"]))
    print(stats_line("noslip position rms in outages [m]", rms["noslip"]))
    print(stats_line("rms ratio slip/noslip", ratio))
    print(stats_line("slip est_slip_rms (no full-brake stops)", slip_rms["slip"], "%.4f"))
    print(stats_line("noslip est_slip_rms (no full-brake stops)", slip_rms["noslip"], "%.4f"))
    fin = lambda xs: [x for x in xs if math.isfinite(x)]
    print()
    print("- slip drift <= 1 %%: %d of %d outages; noslip: %d of %d." % (
        sum(x <= 1.0 for x in fin(drift["slip"])), len(fin(drift["slip"])),
        sum(x <= 1.0 for x in fin(drift["noslip"])), len(fin(drift["noslip"]))))
    print("- slip rms at most half of noslip's: %d of %d outages." % (
        sum(x <= 0.5 for x in fin(ratio)), len(fin(ratio))))
    print("- slip est_slip_rms <= 0.03: %d of %d runs; noslip: %d of %d." % (
        sum(x <= 0.03 for x in fin(slip_rms["slip"])), len(fin(slip_rms["slip"])),
        sum(x <= 0.03 for x in fin(slip_rms["noslip"])), len(fin(slip_rms["noslip"]))))
    print("- completed: slip %d, noslip %d of %d; controller exceptions (summary.json, summed): "
          "slip %d, noslip %d." % (done["slip"], done["noslip"], n_sc, exceptions["slip"],
                                   exceptions["noslip"]))
    print("- the estimate declared itself lost (position 1-sigma past its limit; the vehicle holds "
          "until GNSS is back) in %d outages with slip, %d with noslip." % (lost["slip"], lost["noslip"]))
    fin_n = lambda k: fin(nees[k])
    if fin_n("in_all") and fin_n("in_outage"):
        print("- slip NEES (x, y, yaw) inside its 95 %% band: through the outages %.1f %% of the "
              "time (mean over runs; above it %.1f %%), over the runs %.1f %% (above %.1f %%); "
              "runs at 90 %% or more through the outages: %d of %d, over the run: %d of %d." % (
                  100 * statistics.mean(fin_n("in_outage")),
                  100 * statistics.mean(fin_n("above_outage")),
                  100 * statistics.mean(fin_n("in_all")), 100 * statistics.mean(fin_n("above_all")),
                  sum(x >= 0.9 for x in fin_n("in_outage")), len(fin_n("in_outage")),
                  sum(x >= 0.9 for x in fin_n("in_all")), len(fin_n("in_all"))))
    else:
        print("- NEES: not computed; these logs carry no estimate covariance.")


if __name__ == "__main__":
    main()
