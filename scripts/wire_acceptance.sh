#!/usr/bin/env bash
# The same missions in process (`vcm sim --map truth`) and over the wire (`vcm vehicle` +
# `vcm drive --map <the vehicle's prior map>`), same seed: prints a Markdown table of completion
# and cross-track against the mission polyline, both computed from the truth in the logs by
# scripts/wire_compare.py. The wire runs in real time (about two minutes per mission).
#   scripts/wire_acceptance.sh [BUILD_DIR] [OUT_DIR] [SCENARIOS...]
set -euo pipefail
cd "$(dirname "$0")/.."
build="${1:-build}"
out="${2:-wire-acceptance}"
shift 2 || true
scenarios=("$@")
[ ${#scenarios[@]} -eq 0 ] && scenarios=(config/scenarios/default.yaml config/scenarios/straight_at_speed.yaml)
controllers=(${CONTROLLERS:-rule mpc})
seeds=(${SEEDS:-scenario})  # SEEDS="1 2 3": those seeds instead of each scenario's own
vcm="$build/app/vcm"
port="${PORT:-47900}"
mkdir -p "$out"
echo "| scenario | controller | sim completed | wire completed | sim xt rms [m] | wire xt rms [m] | difference | watchdog trips | frames rejected | loop p50 / p99 / max [ms] | deadline misses |"
echo "|---|---|---|---|---|---|---|---|---|---|---|"
for sc in "${scenarios[@]}"; do
  name=$(basename "$sc" .yaml)
  for c in "${controllers[@]}"; do
   for seed in "${seeds[@]}"; do
    seedopt=()
    tag="$name-$c"
    if [ "$seed" != scenario ]; then seedopt=(--seed "$seed"); tag="$name-$c-s$seed"; fi
    d="$out/$tag"
    rm -rf "$d"
    mkdir -p "$d"
    "$vcm" sim --scenario "$sc" --controller "$c" --map truth "${seedopt[@]}" --out "$d/sim" --quiet
    "$vcm" vehicle --scenario "$sc" "${seedopt[@]}" --listen "127.0.0.1:$port" --out "$d/veh" --no-cameras --quiet &
    vpid=$!
    for _ in $(seq 100); do [ -f "$d/veh/prior_map.yaml" ] && break; sleep 0.05; done
    "$vcm" drive --vehicle "127.0.0.1:$port" --mission "$sc" --controller "$c" \
      --map "$d/veh/prior_map.yaml" --out "$d/drv" --quiet &
    dpid=$!
    wait "$vpid" || true
    # The vehicle has ended: a module that has not (the mission failed, it holds) is told to.
    for _ in $(seq 100); do kill -0 "$dpid" 2> /dev/null || break; sleep 0.1; done
    kill -TERM "$dpid" 2> /dev/null || true
    wait "$dpid" || true
    python3 scripts/wire_compare.py "$sc" "$d" "$tag" "$c"
    port=$((port + 4))
   done
  done
done
