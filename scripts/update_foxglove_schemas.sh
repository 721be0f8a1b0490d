#!/bin/sh
# Writes config/mcap/foxglove.NAME.json, the JSON Schemas that `--record` puts in its MCAP files,
# from Foxglove's published package (@foxglove/schemas, pinned in test/ocu/package-lock.json;
# `npm ci` there first). The MCAP test checks the files against the package.
set -e
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root/test/ocu"
node -e '
const s = require("@foxglove/schemas/jsonschema");
const fs = require("fs");
for (const n of ["LocationFix", "FrameTransform", "RawImage", "CompressedImage", "Log", "PointCloud", "Grid", "PosesInFrame"]) {
  fs.writeFileSync(process.argv[1] + "/foxglove." + n + ".json", JSON.stringify(s[n], null, 2) + "\n");
}' "$root/config/mcap"
