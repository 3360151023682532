#!/usr/bin/env bash
# The Forchheimer resolution table of docs/flow.md: a c = 0.125 simple-cubic array at 16³, 24³
# and 32³ (halfway walls, as an image), Re 0.1–30, 8 runs each. Release build; writes fh-N/.
set -euo pipefail
R=${ROCKVOX:-target/release/rockvox}
for n in 16 24 32; do
  "$R" generate --voxel-size 10um -o "sc$n.tif" sphere-array --cell "$n" --solid-fraction 0.125 > /dev/null
  /usr/bin/time -f "cell $n: %e s, %M KB peak" "$R" sim forchheimer "sc$n.tif" --re 0.1:30 --points 8 -o "fh-$n"
done
