#!/usr/bin/env bash
# Perception acceptance: every shipped scenario with --map perceived, seeds 1 and 2, the default
# controller and estimator; prints a Markdown table (completed, collisions, precision, recall,
# simulated and wall time) for docs/PERCEPTION.md.
#   scripts/perception_acceptance.sh [BUILD_DIR] [OUT_DIR] [JOBS]
set -euo pipefail
cd "$(dirname "$0")/.."
build="${1:-build}"
out="${2:-perception-acceptance}"
jobs="${3:-2}"
mkdir -p "$out"
for sc in config/scenarios/*.yaml; do
  for seed in 1 2; do echo "$sc $seed"; done
done | xargs -P "$jobs" -n 2 sh -c '
  n=$(basename "$0" .yaml); d="'"$out"'/${n}_$1"
  [ -f "$d/summary.json" ] || "'"$build"'/app/vcm" sim --scenario "$0" --map perceived --seed "$1" \
      --out "$d" --quiet > /dev/null'
python3 - "$out" <<'PY'
import json, os, sys
out = sys.argv[1]
f = lambda v: "`null`" if v is None else "%.3f" % v
print("| scenario | seed | completed | collisions | precision | recall | simulated s | wall s | x real time |")
print("|---|---|---|---|---|---|---|---|---|")
for d in sorted(os.listdir(out)):
    p = os.path.join(out, d, "summary.json")
    if not os.path.exists(p):
        continue
    j = json.load(open(p))
    print("| %s | %d | %s | %d | %s | %s | %.1f | %.1f | %.1f |" % (
        j["scenario"], j["seed"], "yes" if j["completed"] else "no: " + j["reason"], j["collisions"],
        f(j["perception_precision"]), f(j["perception_recall"]), j["sim_time_s"], j["wall_time_s"],
        j["sim_time_s"] / j["wall_time_s"]))
PY
