#!/usr/bin/env python3
"""Writes DIR/report.html for a `vcm trial` folder: self-contained (plots embedded as PNG).

Reads DIR/trial.json, results.csv, stats.json, scenarios/*.json and each run's log.csv.
Needs python3-matplotlib (Debian). Usage: trial_report.py DIR
"""
import base64
import csv
import html
import io
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Circle, Polygon  # noqa: E402

# Metrics shown as box plots: key, label.
BOX_METRICS = [
    ("cross_track_rms_m", "cross-track rms [m]"),
    ("cross_track_max_m", "cross-track max [m]"),
    ("heading_rms_deg", "heading rms [deg]"),
    ("speed_rms_mps", "speed rms [m/s]"),
    ("speed_ratio_mean", "speed / setpoint, mean"),
    ("min_clearance_m", "min clearance [m]"),
    ("est_position_rms_m", "estimate position rms [m]"),
    ("sim_time_s", "mission time [s]"),
    ("ctrl_ms_p99", "control step p99 [ms]"),
]
SOIL_COLOURS = {
    "mud": "#8d6e63", "clay": "#bcaaa4", "heavy_clay": "#a1887f", "dry_sand": "#fff59d",
    "sandy_loam": "#e6d8ad", "grass": "#c5e1a5", "gravel": "#cfd8dc", "asphalt": "#90a4ae",
    "snow": "#eceff1",
}
COLOURS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b"]


def label_of(row):
    return row["controller"] + (":" + row["solver"] if row.get("solver") else "")


def num(v):
    try:
        x = float(v)
        return x if math.isfinite(x) else None
    except (TypeError, ValueError):
        return None


def png(fig):
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")
    plt.close(fig)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def read_log(path, columns):
    out = {c: [] for c in columns}
    try:
        with open(path, newline="") as f:
            for row in csv.DictReader(f):
                for c in columns:
                    v = num(row.get(c))
                    if v is not None:
                        out[c].append(v)
    except OSError:
        pass
    return out


def trajectory_plot(scen, runs, colour_of):
    fig, ax = plt.subplots(figsize=(8, 8 * scen["size_m"][1] / max(scen["size_m"][0], 1)))
    w, h = scen["size_m"]
    ax.add_patch(Polygon([[0, 0], [w, 0], [w, h], [0, h]], closed=True,
                         color=SOIL_COLOURS.get(scen["default_soil"], "#eeeeee"), zorder=0))
    for r in scen["regions"]:
        ax.add_patch(Polygon(r["polygon"], closed=True, color=SOIL_COLOURS.get(r["soil"], "#dddddd"),
                             zorder=1))
    for hill in scen["hills"]:
        ax.add_patch(Circle((hill["x"], hill["y"]), hill["radius_m"], fill=False, ls=":", color="#6d4c41",
                            zorder=2))
    for c in scen["circles"]:
        ax.add_patch(Circle((c["x"], c["y"]), c["radius_m"], color="#2e7d32", zorder=3))
    for p in scen["polygons"]:
        ax.add_patch(Polygon(p, closed=True, color="#424242", zorder=3))
    for m in scen["moving"]:
        xs = [q[0] for q in m["path"]] + ([m["path"][0][0]] if m["loop"] else [])
        ys = [q[1] for q in m["path"]] + ([m["path"][0][1]] if m["loop"] else [])
        ax.plot(xs, ys, ls="--", color="#e65100", lw=1, zorder=3)
    ref = [scen["start"]] + scen["waypoints"]
    ax.plot([p[0] for p in ref], [p[1] for p in ref], color="black", lw=0.8, ls="--", zorder=4,
            label="reference")
    ax.scatter([p[0] for p in scen["waypoints"]], [p[1] for p in scen["waypoints"]], marker="x",
               color="black", zorder=5)
    shown = set()
    for run in runs:
        log = read_log(run["log"], ["x", "y"])
        if not log["x"]:
            continue
        lab = run["label"]
        ax.plot(log["x"], log["y"], color=colour_of[lab], lw=1.6 if lab not in shown else 0.7,
                alpha=0.9 if lab not in shown else 0.5, zorder=6,
                label=lab if lab not in shown else None)
        shown.add(lab)
    ax.set_xlim(0, w)
    ax.set_ylim(0, h)
    ax.set_aspect("equal")
    ax.set_xlabel("x east [m]")
    ax.set_ylabel("y north [m]")
    ax.set_title(scen["name"])
    ax.legend(loc="best", fontsize=8)
    return png(fig)


def box_plot(metric, title, rows, labels, colour_of):
    data, names = [], []
    for lab in labels:
        vals = [num(r.get(metric)) for r in rows if label_of(r) == lab]
        vals = [v for v in vals if v is not None]
        if vals:
            data.append(vals)
            names.append(lab)
    if not data:
        return None
    fig, ax = plt.subplots(figsize=(5, 3.2))
    bp = ax.boxplot(data, labels=names, patch_artist=True)
    for patch, lab in zip(bp["boxes"], names):
        patch.set_facecolor(colour_of[lab])
        patch.set_alpha(0.5)
    ax.set_title(title)
    ax.grid(axis="y", alpha=0.3)
    return png(fig)


def timing_histogram(runs, labels, colour_of):
    fig, ax = plt.subplots(figsize=(7, 3.5))
    any_data = False
    for lab in labels:
        ms = []
        for run in runs:
            if run["label"] == lab:
                ms += [v for v in read_log(run["log"], ["ctrl_ms"])["ctrl_ms"] if v > 0]
        if ms:
            any_data = True
            lo, hi = max(min(ms), 1e-5), max(ms)
            if hi <= lo:
                hi = lo * 10
            bins = [lo * (hi / lo) ** (i / 40) for i in range(41)]
            ax.hist(ms, bins=bins, histtype="step", lw=1.5, color=colour_of[lab],
                    label=f"{lab} (n={len(ms)})")
    if not any_data:
        plt.close(fig)
        return None
    ax.set_xscale("log")
    ax.set_xlabel("control step time [ms]")
    ax.set_ylabel("steps")
    ax.legend(fontsize=8)
    ax.set_title("Control step (solve) times")
    return png(fig)


def bench_section(d, img):
    """Google Benchmark JSON files in DIR/bench/ (vcm trial --bench-json): a table and a plot."""
    bdir = os.path.join(d, "bench")
    if not os.path.isdir(bdir):
        return []
    out = ["<h2>Solver and component timings (Google Benchmark)</h2>"]
    for name in sorted(os.listdir(bdir)):
        if not name.endswith(".json"):
            continue
        with open(os.path.join(bdir, name)) as f:
            data = json.load(f)
        ctx = data.get("context", {})
        rows = [b for b in data.get("benchmarks", [])
                if b.get("run_type", "iteration") == "iteration" or b.get("aggregate_name") == "median"]
        if not rows:
            continue
        out.append(f"<h3>{html.escape(name)}</h3><p>{html.escape(str(ctx.get('date', '')))}, "
                   f"{ctx.get('num_cpus', '?')} CPUs at {ctx.get('mhz_per_cpu', '?')} MHz</p>")
        out.append("<table><tr><th>benchmark</th><th>real time</th><th>CPU time</th><th>unit</th>"
                   "<th>iterations</th><th>counters</th></tr>")
        names, times = [], []
        for b in rows:
            counters = {k: v for k, v in b.items() if k not in (
                "name", "run_name", "run_type", "repetitions", "repetition_index", "threads",
                "iterations", "real_time", "cpu_time", "time_unit", "family_index",
                "per_family_instance_index", "aggregate_name", "aggregate_unit", "label",
                "error_occurred", "error_message")}
            ctr = ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                            for k, v in counters.items())
            out.append(f"<tr><td>{html.escape(b['name'])}</td><td>{b.get('real_time', 0):.4g}</td>"
                       f"<td>{b.get('cpu_time', 0):.4g}</td><td>{b.get('time_unit', '')}</td>"
                       f"<td>{b.get('iterations', '')}</td><td>{html.escape(ctr)}</td></tr>")
            scale = {"ns": 1e-6, "us": 1e-3, "ms": 1.0, "s": 1e3}.get(b.get("time_unit", "ns"), 1e-6)
            names.append(b["name"])
            times.append(b.get("real_time", 0) * scale)
        out.append("</table>")
        fig, ax = plt.subplots(figsize=(7, 0.3 * len(names) + 1.2))
        ax.barh(range(len(names)), times, color="#1f77b4")
        ax.set_yticks(range(len(names)))
        ax.set_yticklabels(names, fontsize=7)
        ax.set_xscale("log")
        ax.set_xlabel("real time [ms]")
        ax.invert_yaxis()
        out.append(img(png(fig), "timings " + name))
    return out


def fmt(v, digits=3):
    if v is None:
        return "n/a"
    return f"{v:.{digits}f}"


def main(d):
    with open(os.path.join(d, "trial.json")) as f:
        plan = json.load(f)
    with open(os.path.join(d, "results.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    with open(os.path.join(d, "stats.json")) as f:
        stats = json.load(f)
    labels = plan["controllers"]
    colour_of = {lab: COLOURS[i % len(COLOURS)] for i, lab in enumerate(labels)}
    runs = [{"label": r["label"], "scenario": r["scenario"], "seed": r["seed"],
             "log": os.path.join(d, r["dir"], "log.csv")} for r in plan["runs"]]
    scenarios = []
    for r in plan["runs"]:
        if r["scenario"] not in scenarios:
            scenarios.append(r["scenario"])

    parts = []
    images = 0

    def img(src, alt):
        nonlocal images
        images += 1
        return f'<img src="{src}" alt="{html.escape(alt)}">'

    n_ok = sum(1 for r in rows if r["completed"] == "true")
    parts.append(f"<h1>vcm trial report</h1><p>{len(rows)} runs: {len(scenarios)} scenarios x "
                 f"{len(labels)} controllers x seeds; {n_ok} completed, {len(rows) - n_ok} not. "
                 f"Baseline of the comparisons: <b>{html.escape(str(stats.get('baseline')))}</b>.</p>")

    # Means per scenario and controller.
    parts.append("<h2>Means per scenario</h2><table><tr><th>scenario</th><th>controller</th>"
                 "<th>runs</th><th>completed</th><th>cross-track rms [m]</th><th>heading rms [deg]</th>"
                 "<th>speed rms [m/s]</th><th>speed / setpoint</th><th>mission time [s]</th>"
                 "<th>collisions</th><th>ctrl p99 [ms]</th></tr>")
    for s in scenarios:
        for lab in labels:
            sel = [r for r in rows if r["scenario"] == s and label_of(r) == lab]
            if not sel:
                continue

            def mean(key):
                vals = [num(r.get(key)) for r in sel]
                vals = [v for v in vals if v is not None]
                return sum(vals) / len(vals) if vals else None

            done = sum(1 for r in sel if r["completed"] == "true")
            parts.append(f"<tr><td>{html.escape(s)}</td><td>{html.escape(lab)}</td><td>{len(sel)}</td>"
                         f"<td>{done}</td><td>{fmt(mean('cross_track_rms_m'))}</td>"
                         f"<td>{fmt(mean('heading_rms_deg'), 2)}</td><td>{fmt(mean('speed_rms_mps'))}</td>"
                         f"<td>{fmt(mean('speed_ratio_mean'))}</td><td>{fmt(mean('sim_time_s'), 1)}</td>"
                         f"<td>{fmt(mean('collisions'), 1)}</td><td>{fmt(mean('ctrl_ms_p99'), 4)}</td></tr>")
    parts.append("</table>")

    # Paired comparisons.
    parts.append("<h2>Paired comparisons against the baseline</h2><p>Pairs are the same scenario and "
                 "seed. Difference = controller minus baseline; 95 % percentile bootstrap interval of "
                 "the mean difference (10000 resamples); win rate = share of pairs where the controller "
                 "is strictly better. Green: the interval excludes 0 on the better side; red: on the "
                 "worse side.</p>")
    for cmp in stats["comparisons"]:
        parts.append(f"<h3>{html.escape(cmp['controller'])} vs {html.escape(str(stats['baseline']))}</h3>"
                     "<table><tr><th>metric</th><th>better</th><th>n</th><th>baseline mean</th>"
                     "<th>mean</th><th>mean difference</th><th>95 % interval</th><th>win rate</th></tr>")
        for key, m in cmp["metrics"].items():
            lo, hi = m["ci95"]
            lower_better = m["better"] == "lower"
            cls = ""
            if (lower_better and hi < 0) or (not lower_better and lo > 0):
                cls = ' class="good"'
            elif (lower_better and lo > 0) or (not lower_better and hi < 0):
                cls = ' class="bad"'
            parts.append(f"<tr{cls}><td>{key}</td><td>{m['better']}</td><td>{m['n']}</td>"
                         f"<td>{fmt(m['mean_baseline'], 4)}</td><td>{fmt(m['mean'], 4)}</td>"
                         f"<td>{fmt(m['mean_diff'], 4)}</td><td>[{fmt(lo, 4)}, {fmt(hi, 4)}]</td>"
                         f"<td>{100 * m['win_rate']:.0f} %</td></tr>")
        parts.append("</table>")

    parts.append("<h2>Trajectories</h2><p>First seed of each controller bold, the others thin; "
                 "dashed black: the reference; green: trees; grey: buildings; orange dashed: paths of "
                 "moving obstacles; dotted: hills.</p>")
    for s in scenarios:
        path = os.path.join(d, "scenarios", s + ".json")
        if not os.path.exists(path):
            continue
        with open(path) as f:
            scen = json.load(f)
        parts.append(img(trajectory_plot(scen, [r for r in runs if r["scenario"] == s], colour_of),
                         "trajectories " + s))

    parts.append("<h2>Metrics per controller</h2><div class=\"grid\">")
    for key, title in BOX_METRICS:
        src = box_plot(key, title, rows, labels, colour_of)
        if src:
            parts.append(img(src, title))
    parts.append("</div>")

    src = timing_histogram(runs, labels, colour_of)
    if src:
        parts.append("<h2>Solve times</h2>" + img(src, "control step times"))

    parts += bench_section(d, img)

    failed = [r for r in rows if r["completed"] != "true"]
    parts.append(f"<h2>Runs that did not complete ({len(failed)})</h2>")
    if failed:
        parts.append("<table><tr><th>scenario</th><th>controller</th><th>seed</th><th>reason</th>"
                     "<th>run</th></tr>")
        for r in failed:
            parts.append(f"<tr><td>{html.escape(r['scenario'])}</td><td>{html.escape(label_of(r))}</td>"
                         f"<td>{r['seed']}</td><td>{html.escape(r['reason'])}</td>"
                         f"<td>{html.escape(r['run_dir'])}</td></tr>")
        parts.append("</table>")
    else:
        parts.append("<p>None.</p>")

    page = ("<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>vcm trial report</title><style>"
            "body{font-family:sans-serif;margin:2em;max-width:1200px}table{border-collapse:collapse;"
            "margin:1em 0}td,th{border:1px solid #ccc;padding:3px 8px;font-size:13px;text-align:right}"
            "td:first-child,th:first-child{text-align:left}tr.good{background:#e8f5e9}"
            "tr.bad{background:#ffebee}.grid img{width:48%}img{max-width:100%}</style></head><body>"
            + "\n".join(parts)
            + f'<div id="image-check" data-total="{images}"></div>'
            "<script>window.addEventListener('load',function(){var im=document.images,n=0;"
            "for(var i=0;i<im.length;i++){if(im[i].complete&&im[i].naturalWidth>0)n++;}"
            "var c=document.getElementById('image-check');c.setAttribute('data-loaded',n);"
            "c.textContent='images loaded: '+n+' of '+im.length;});</script></body></html>\n")
    with open(os.path.join(d, "report.html"), "w") as f:
        f.write(page)
    print(f"wrote {os.path.join(d, 'report.html')} with {images} plots")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: trial_report.py TRIAL_DIR")
    main(sys.argv[1])
