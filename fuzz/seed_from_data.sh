#!/usr/bin/env bash
# Builds extra fuzz seeds from the real test data (../shared/data) in a folder outside the
# repository, one subfolder per target; nothing of the data is kept in the repository.
#   fuzz/seed_from_data.sh DATA_DIR [OUT_DIR]      (OUT_DIR default: /tmp/vcm-fuzz-seeds)
# Then: build-fuzz/fuzz/fuzz_nmea fuzz/corpus/nmea OUT_DIR/nmea ...
# Small pieces rather than whole files: NMEA logs and the JSON lines of their .chk files cut at
# line ends into 4 KB chunks, MovingAI maps cropped to 24 x 24 cells (and their first ten
# problems), ASCII PCD clouds cut to 40 points, the smaller binary_compressed clouds as they are.
set -euo pipefail
data="${1:?usage: fuzz/seed_from_data.sh DATA_DIR [OUT_DIR]}"
out="${2:-/tmp/vcm-fuzz-seeds}"
mkdir -p "$out/nmea" "$out/movingai" "$out/pcd"

for f in "$data"/nmea/*.log; do
  [ -e "$f" ] || continue
  split -C 4096 -d -a 3 "$f" "$out/nmea/$(basename "$f" .log)."
done

# gpsd's JSON reports of the same logs (their .chk files), in 4 KB pieces.
mkdir -p "$out/gpsd_json"
for f in "$data"/nmea/*.log.chk; do
  [ -e "$f" ] || continue
  grep -a '^{' "$f" | split -C 4096 -d -a 3 - "$out/gpsd_json/$(basename "$f" .log.chk)."
done

for f in "$data"/movingai/*.map; do
  [ -e "$f" ] || continue
  b=$(basename "$f" .map)
  awk 'NR <= 4 { if ($1 == "height" || $1 == "width") print $1, 24; else print; next }
       NR <= 28 { print substr($0, 1, 24) }' "$f" > "$out/movingai/$b.map"
  [ -e "$f.scen" ] && head -n 11 "$f.scen" > "$out/movingai/$b.scen"
done

for f in "$data"/pcd/*.pcd; do
  [ -e "$f" ] || continue
  b=$(basename "$f" .pcd)
  if grep -aq '^DATA ascii' "$f"; then
    awk 'BEGIN { n = 40 } /^WIDTH/ { print "WIDTH", n; next } /^HEIGHT/ { print "HEIGHT 1"; next }
         /^POINTS/ { print "POINTS", n; next } { print } /^DATA/ { body = 1 }
         body && ++k > n { exit }' "$f" > "$out/pcd/$b.pcd"
  elif [ "$(stat -c %s "$f")" -le 70000 ]; then
    cp "$f" "$out/pcd/$b.pcd"
  fi
done
echo "seeds in $out: $(find "$out" -type f | wc -l) files, $(du -sh "$out" | cut -f1)"
