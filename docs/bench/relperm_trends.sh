#!/usr/bin/env bash
# The seed's chapter-6 trends on a sphere pack (docs/relperm.md, "Trends"): k_rw and k_rn
# against S_w, at three contact angles and at two capillary numbers. The pack: overlapping
# spheres 48³, grain radius 6 voxels, φ 0.36, seed 3, drained from x = 0 by invasion; M = 1;
# each point runs to the extrapolated steady test (tolerance 1e-3) or 20 000 steps.
# With BEREA (the 400³ Berea TIFF of ../shared/data, unzipped), the same cases run on its 80³
# corner instead of the pack, at twice the forces (its pores are smaller, so Ca is lower at a
# given force). CROP (default 80) sets the corner's edge and MAX_STEPS (default 20000) each
# point's step limit, e.g. CROP=100 MAX_STEPS=60000 for the steady corner of docs/relperm.md.
# Usage: [CROP=N] [MAX_STEPS=N] docs/bench/relperm_trends.sh OUTDIR [ROCKVOX] [BEREA]
set -euo pipefail
out=${1:?usage: relperm_trends.sh OUTDIR [ROCKVOX] [BEREA]}
rv=${2:-target/release/rockvox}
berea=${3:-}
crop=${CROP:-80}
max_steps=${MAX_STEPS:-20000}
mkdir -p "$out"
if [ -n "$berea" ]; then
  "$rv" convert "$berea" "$out/sample.tif" --crop 0:$crop,0:$crop,0:$crop --labels 0=pore,255=solid
  forces=(4e-5 2e-5 8e-5)
else
  "$rv" generate overlapping-spheres --size 48,48,48 --radius 6 --porosity 0.36 --seed 3 --voxel-size 5um -o "$out/sample.tif"
  forces=(2e-5 1e-5 4e-5)
fi
common=(--sw 0.75,0.5,0.3 --viscosity-ratio 1 --max-steps $max_steps --tol 1e-3 --precision f32)
for theta in 20 45 70; do
  "$rv" sim relperm "$out/sample.tif" "${common[@]}" --contact-angle "$theta" --force "${forces[0]}" --json -o "$out/theta$theta" > "$out/theta$theta.json"
done
"$rv" sim relperm "$out/sample.tif" "${common[@]}" --contact-angle 45 --force "${forces[1]}" --json -o "$out/force_low" > "$out/force_low.json"
"$rv" sim relperm "$out/sample.tif" "${common[@]}" --contact-angle 45 --force "${forces[2]}" --json -o "$out/force_high" > "$out/force_high.json"
python3 - "$out" <<'PY'
import json, sys
out = sys.argv[1]
print("| case | S_w | k_rw | k_rn | Ca | steps | steady |\n|---|---|---|---|---|---|---|")
# theta45 is also the middle force of the capillary-number row.
for name in ["theta20", "theta45", "theta70", "force_low", "force_high"]:
    d = json.load(open(f"{out}/{name}.json"))
    for p in d["points"]:
        print(f"| {name} | {p['s_w']:.3f} | {p['k_rw']:.4f} | {p['k_rn']:.4f} | {p['ca']:.2e} | {p['steps']} | {p['converged']} |")
PY
