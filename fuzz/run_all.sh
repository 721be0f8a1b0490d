#!/usr/bin/env bash
# Fuzzes every target for a while (libFuzzer binaries of a VCM_BUILD_FUZZ build) and prints one
# summary line per target from libFuzzer's final report.
#   fuzz/run_all.sh BUILD_DIR [SECONDS] [SEED_DIR] [TARGET...]
# New inputs go to BUILD_DIR/fuzz-corpus/<target>/ (the kept corpus fuzz/corpus/<target>/ is only
# read), crashes to BUILD_DIR/fuzz-artifacts/<target>/, logs to BUILD_DIR/fuzz-logs/<target>.log.
# SEED_DIR: extra seeds from fuzz/seed_from_data.sh ("" for none).
set -euo pipefail
build="${1:?usage: fuzz/run_all.sh BUILD_DIR [SECONDS] [SEED_DIR] [TARGET...]}"
secs="${2:-60}"
seeds="${3:-}"
shift $(($# < 3 ? $# : 3))
src="$(cd "$(dirname "$0")" && pwd)"
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  for d in "$src"/corpus/*/; do targets+=("$(basename "$d")"); done
fi
status=0
for t in "${targets[@]}"; do
  bin="$build/fuzz/fuzz_$t"
  [ -x "$bin" ] || { echo "$t: $bin not built" >&2; status=1; continue; }
  mkdir -p "$build/fuzz-corpus/$t" "$build/fuzz-artifacts/$t" "$build/fuzz-logs"
  dirs=("$build/fuzz-corpus/$t" "$src/corpus/$t")
  [ -d "$src/regressions/$t" ] && dirs+=("$src/regressions/$t")
  [ -n "$seeds" ] && [ -d "$seeds/$t" ] && dirs+=("$seeds/$t")
  log="$build/fuzz-logs/$t.log"
  rc=0
  "$bin" -max_total_time="$secs" -rss_limit_mb=2048 -timeout=10 -print_final_stats=1 \
    -artifact_prefix="$build/fuzz-artifacts/$t/" "${dirs[@]}" > "$log" 2>&1 || rc=$?
  last=$(grep -E '^#[0-9]+[[:space:]]+(DONE|pulse|NEW|REDUCE|INITED)' "$log" | tail -1 | tr '\t' ' ' || true)
  eps=$(grep -o 'stat::average_exec_per_sec: *[0-9]*' "$log" | grep -o '[0-9]*$' || true)
  echo "$t: rc=$rc execs/s=${eps:-?} $last corpus=$(find "$build/fuzz-corpus/$t" -type f | wc -l)"
  [ "$rc" -eq 0 ] || status=1
done
exit $status
