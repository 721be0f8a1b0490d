#!/usr/bin/env bash
# The long soak: `vcm drive` against `vcm vehicle` on a looping mission with link faults every
# 20 s (test/wire/test_soak.cpp), for SOAK_S seconds (default 1800), then a plot of memory and
# descriptors over time. CI runs the same test for 120 s.
#   scripts/soak.sh [BUILD_DIR] [OUT_DIR]    (defaults: build, docs/soak)
# The test puts its harness (its fault proxy, the vehicle it starts) at SCHED_FIFO 20 where it may.
set -euo pipefail
cd "$(dirname "$0")/.."
build="${1:-build}"
out="${2:-docs/soak}"
mkdir -p "$out"
# The plot is made whatever the test says (a failed run is the one to look at); the exit code is
# the test's.
rc=0
VCM_SOAK_S="${SOAK_S:-1800}" VCM_SOAK_OUT="$out" "$build/test/test_wire" \
  --gtest_filter='WireTest.SoakOnALoopWithLinkFaultsLeaksNothingAndEndsCleanly' || rc=$?
[ -f "$out/soak.csv" ] || exit "$rc"
py=python3; [ -x /usr/bin/python3 ] && py=/usr/bin/python3  # Debian's, with matplotlib
"$py" - "$out" <<'PY'
import csv, sys
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
out = sys.argv[1]
rows = list(csv.DictReader(open(f"{out}/soak.csv")))
t = [float(r["t"]) / 60 for r in rows]
fig, ax = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
for key, label in [("vehicle_rss_kb", "vcm vehicle"), ("drive_rss_kb", "vcm drive")]:
    ax[0].plot(t, [float(r[key]) / 1024 for r in rows], label=label)
for key, label in [("vehicle_fds", "vcm vehicle"), ("drive_fds", "vcm drive")]:
    ax[1].plot(t, [int(r[key]) for r in rows], label=label)
for r in rows:
    if r["fault"].startswith("loss on"):
        for a in ax:
            a.axvline(float(r["t"]) / 60, color="0.85", lw=0.8, zorder=0)
ax[0].set_ylabel("resident memory [MiB]")
ax[1].set_ylabel("open descriptors")
ax[1].set_xlabel("wall time [min] (grey: a spell of injected frame loss)")
ax[0].legend()
fig.tight_layout()
fig.savefig(f"{out}/soak.png", dpi=90)
print(f"{out}/soak.png")
PY
exit "$rc"
