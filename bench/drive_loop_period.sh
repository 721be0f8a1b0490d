#!/usr/bin/env bash
# The control loop period of `vcm drive` against `vcm vehicle` over a five-minute looping mission
# (bench/scenarios/loop_5min.yaml), with the other core idle and then loaded by stress-ng (the
# control thread pins itself to the last CPU; the load runs on CPU 0). Prints a Markdown table.
#   bench/drive_loop_period.sh [BUILD_DIR] [OUT_DIR] [CONTROLLER]
set -euo pipefail
cd "$(dirname "$0")/.."
build="${1:-build}"
out="${2:-drive-loop-period}"
ctrl="${3:-rule}"
vcm="$build/app/vcm"
sc=bench/scenarios/loop_5min.yaml
command -v stress-ng > /dev/null || { echo "stress-ng is needed (apt-get install stress-ng)" >&2; exit 2; }
mkdir -p "$out"
echo "| load | controller | steps | period p50 [ms] | p99 [ms] | max [ms] | deadline misses | step p99 [ms] | mission | realtime |"
echo "|---|---|---|---|---|---|---|---|---|---|"
port=47950
for load in idle loaded; do
  d="$out/$load"
  rm -rf "$d"
  spid=""
  if [ "$load" = loaded ]; then
    stress-ng --cpu 1 --taskset 0 --timeout 900s --quiet &
    spid=$!
  fi
  "$vcm" vehicle --scenario "$sc" --listen "127.0.0.1:$port" --out "$d/veh" --no-cameras --quiet &
  vpid=$!
  sleep 0.5
  "$vcm" drive --vehicle "127.0.0.1:$port" --mission "$sc" --controller "$ctrl" --map none \
    --out "$d/drv" --quiet &
  dpid=$!
  wait "$vpid" || true
  for _ in $(seq 100); do kill -0 "$dpid" 2> /dev/null || break; sleep 0.1; done
  kill -TERM "$dpid" 2> /dev/null || true
  wait "$dpid" || true
  [ -n "$spid" ] && kill "$spid" 2> /dev/null || true
  python3 - "$d" "$load" "$ctrl" <<'PY'
import json, sys
d, load, ctrl = sys.argv[1:4]
j = json.load(open(f"{d}/drv/drive.json"))
v = json.load(open(f"{d}/veh/summary.json"))
print(f"| {load} | {ctrl} | {j['steps']} | {j['loop_period_ms_p50']:.3f} | {j['loop_period_ms_p99']:.3f} | "
      f"{j['loop_period_ms_max']:.3f} | {j['deadline_misses']} | {j['step_ms_p99']:.3f} | "
      f"{'completed' if v['completed'] else v['reason']} | {j['realtime']} |")
PY
  port=$((port + 4))
done
