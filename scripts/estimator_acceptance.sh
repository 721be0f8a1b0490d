#!/usr/bin/env bash
# Estimator acceptance on generated ground: `vcm scenarios generate` N scenarios (default 30) from
# a seed, `vcm sim` on each with --estimator slip and noslip (the default controller, rule, and
# --map truth), then a Markdown table per scenario and a summary (scripts/estimator_acceptance.py):
# drift at the end of each outage as % of the distance driven in it, position rms through the
# outages, est_slip_rms outside full-brake stops. Runs already done in OUT_DIR are kept.
#   scripts/estimator_acceptance.sh BUILD_DIR OUT_DIR [--count N] [--seed S] [--jobs J]
#                                   [--controller pid|rule|mpc] [--map truth|perceived]
#                                   [--slip-args "ARGS"]   (extra `vcm sim` arguments of the
#                                   slip runs, e.g. "--laser-odometry")
set -euo pipefail
if [ $# -lt 2 ]; then
  sed -n '2,8p' "$0" >&2
  exit 2
fi
build="$1"
out="$2"
shift 2
count=30 seed=1 jobs=2 controller=rule map=truth slip_args=""
while [ $# -gt 0 ]; do
  case "$1" in
    --count) count="$2"; shift 2 ;;
    --seed) seed="$2"; shift 2 ;;
    --jobs) jobs="$2"; shift 2 ;;
    --controller) controller="$2"; shift 2 ;;
    --map) map="$2"; shift 2 ;;
    --slip-args) slip_args="$2"; shift 2 ;;
    *) echo "estimator_acceptance.sh: unknown argument '$1'" >&2; exit 2 ;;
  esac
done
vcm="$build/app/vcm"
[ -x "$vcm" ] || { echo "estimator_acceptance.sh: no $vcm (build the vcm target)" >&2; exit 2; }
here="$(cd "$(dirname "$0")" && pwd)"
mkdir -p "$out/runs"
start=$(date +%s)
"$vcm" scenarios generate --count "$count" --seed "$seed" --out "$out/scenarios" >&2
for f in "$out"/scenarios/gen_"$seed"_*.yaml; do
  for e in slip noslip; do echo "$f $e"; done
done > "$out/jobs.txt"
run_one='f="$0"; e="$1"; n=$(basename "$f" .yaml); d="'"$out"'/runs/$n-$e"
  extra=""; [ "$e" = slip ] && extra="'"$slip_args"'"
  [ -f "$d/summary.json" ] || nice "'"$vcm"'" sim --scenario "$f" --estimator "$e" \
    --controller "'"$controller"'" --map "'"$map"'" --out "$d" --quiet $extra'
if command -v parallel > /dev/null 2>&1; then
  parallel -j "$jobs" --colsep ' ' -q sh -c "$run_one" {1} {2} < "$out/jobs.txt"
else
  xargs -P "$jobs" -n 2 sh -c "$run_one" < "$out/jobs.txt"
fi
end=$(date +%s)
echo "estimator_acceptance.sh: $(wc -l < "$out/jobs.txt") runs in $((end - start)) s" \
  "(--jobs $jobs, --controller $controller, --map $map, slip: $slip_args)" >&2
python3 "$here/estimator_acceptance.py" "$out" --seed "$seed" | tee "$out/report.md"
